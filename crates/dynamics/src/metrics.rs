//! What a run reports (docs/model.md section 6): metrics over the window skip_s < t <= duration_s,
//! and the optional decimated time series.

use serde::{Deserialize, Serialize};

/// How the bit behaved in the metrics window.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    /// At least one stick onset (slip -> stick) in the window.
    StickSlip,
    /// Stuck at every window step.
    Stuck,
    /// No stick onset and not stuck throughout: the bit rotates (it may have broken
    /// free inside the window and never stuck again).
    Rotating,
}

impl Regime {
    /// The name used in tables: "stick_slip", "stuck" or "rotating" (a failed run has
    /// no regime; the tables say "failed").
    pub fn as_str(self) -> &'static str {
        match self {
            Regime::StickSlip => "stick_slip",
            Regime::Stuck => "stuck",
            Regime::Rotating => "rotating",
        }
    }
}

/// Every metric of docs/model.md section 6.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Stick-slip, stuck or rotating.
    pub regime: Regime,
    /// (last onset - first onset) / (onsets - 1), s; `None` with fewer than 2 onsets.
    pub stick_slip_period_s: Option<f64>,
    /// Number of stick onsets (slip -> stick steps) in the window.
    pub stick_slip_cycles: u64,
    /// Stuck steps / window steps.
    pub stick_fraction: f64,
    /// Max |T| at the bit, N m.
    pub peak_bit_torque_nm: f64,
    /// Max |kt_1 (theta_0 - theta_1)|, the torque the table delivers, N m.
    pub peak_surface_torque_nm: f64,
    /// (max bit speed - min bit speed) / (2 Omega).
    pub severity: f64,
    /// Max bit speed, rpm.
    pub max_bit_speed_rpm: f64,
    /// Min bit speed, rpm.
    pub min_bit_speed_rpm: f64,
    /// Mean bit speed, rpm.
    pub mean_bit_speed_rpm: f64,
    /// Max contact force, N.
    pub peak_wob_n: f64,
    /// Min contact force, N.
    pub min_wob_n: f64,
    /// Fraction of window steps with the bit off bottom (Fc = 0).
    pub bounce_fraction: f64,
    /// Mean drive torque, N m: the PI motor's torque, or with an imposed speed the
    /// torque the table must deliver (the top element's, elastic and damping, and the
    /// drag of the half element it carries).
    pub mean_drive_torque_nm: f64,
    /// Max |drive torque|, N m.
    pub peak_drive_torque_nm: f64,
    /// Min drive torque, N m (signed: a drive that brakes has a negative one).
    pub min_drive_torque_nm: f64,
    /// Fraction of window steps with the PI motor at its torque limit (0 when imposed).
    pub torque_saturation_fraction: f64,
    /// Mean drive speed, rpm (the table speed when imposed).
    pub mean_drive_speed_rpm: f64,
    /// Max drive speed, rpm.
    pub max_drive_speed_rpm: f64,
    /// Min drive speed, rpm.
    pub min_drive_speed_rpm: f64,
    /// Mean weight on bit W (the contact force), N.
    pub mean_wob_n: f64,
    /// Mean torque on the bit, N m.
    pub mean_bit_torque_nm: f64,
    /// Fraction of window steps with the bit turning backwards.
    pub backward_rotation_fraction: f64,
    /// Rate of penetration over the window, m/h (0 when the rock face is fixed: only the
    /// RGD law drills).
    pub rop_m_per_h: f64,
    /// Depth drilled over the whole run, m (0 when the rock face is fixed).
    pub depth_drilled_m: f64,
    /// Depth drilled per revolution of the bit over the window, m; `None` without the
    /// RGD law or without forward rotation.
    pub mean_depth_of_cut_m: Option<f64>,
    /// Mechanical specific energy at the bit, (int W dX + int T dPhi) / (pi a^2 Delta X),
    /// Pa; `None` without the RGD law or without progress.
    pub mse_bit_pa: Option<f64>,
    /// Teale's mechanical specific energy from surface quantities: (int W_s dX + int
    /// T_drive d theta_0) / (pi a^2 Delta X), with W_s the WOB the driller sets, Pa.
    pub mse_surface_pa: Option<f64>,
    /// Fraction of window steps with the bit axially at rest on the rock (RGD only).
    pub axial_stick_fraction: Option<f64>,
    /// Time of the first stick -> slip transition from t = 0, s (compare eq 23): the
    /// instant within the breakaway step at which the holding torque |T*|, interpolated
    /// linearly between the last stuck step and the breakaway step, reaches Ts.
    /// `None` if the bit never slips.
    pub first_slip_s: Option<f64>,
    /// Whether the window measured is the state the run settled into: two consecutive
    /// windows agreed within `simulation.steady.tolerance` (the search), or the two
    /// halves of a fixed window did (docs/model.md section 6.1).
    pub steady: bool,
    /// Start of the window measured, s (exclusive: the metrics cover t > this).
    pub window_start_s: f64,
    /// End of the window measured, s: the last step the metrics cover.
    pub window_end_s: f64,
}

/// The result of a run that completed.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// Every metric of docs/model.md section 6.
    pub metrics: Metrics,
    /// The decimated time series, when asked for.
    pub timeseries: Option<TimeSeries>,
}

/// A decimated time series, one entry per kept step (docs/model.md section 6).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimeSeries {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Table angle Omega t, rad.
    pub table_angle_rad: Vec<f64>,
    /// Bit angle, rad.
    pub bit_angle_rad: Vec<f64>,
    /// Bit speed, rpm.
    pub bit_speed_rpm: Vec<f64>,
    /// Torque on the bit (rock plus wall), N m.
    pub bit_torque_nm: Vec<f64>,
    /// Torque in the top string element, kt_1 (theta_0 - theta_1), N m.
    pub surface_torque_nm: Vec<f64>,
    /// Drive speed, rpm (the table speed when imposed).
    pub drive_speed_rpm: Vec<f64>,
    /// Drive torque, N m (section 6 of docs/model.md).
    pub drive_torque_nm: Vec<f64>,
    /// Depth of cut per blade d_n, m (0 without the RGD law; negative off bottom).
    pub depth_of_cut_m: Vec<f64>,
    /// Cutting force W_c, N (RGD; 0 otherwise).
    pub cutting_force_n: Vec<f64>,
    /// Wear-flat contact force W_f, N (RGD; 0 otherwise).
    pub wear_flat_force_n: Vec<f64>,
    /// The hole's bottom where the bit reached furthest, m (RGD; 0 otherwise).
    pub hole_depth_m: Vec<f64>,
    /// Contact force (weight on bit felt by the rock), N.
    pub wob_n: Vec<f64>,
    /// Bit axial displacement, downward positive, m (the static one when axial is off).
    pub bit_axial_displacement_m: Vec<f64>,
    /// Whether the bit is stuck.
    pub stuck: Vec<bool>,
}

/// One sampled state of the bit and table.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sample {
    pub t_s: f64,
    pub table_angle_rad: f64,
    pub bit_angle_rad: f64,
    pub bit_speed_rad_s: f64,
    pub bit_torque_nm: f64,
    pub surface_torque_nm: f64,
    pub drive_speed_rad_s: f64,
    pub drive_torque_nm: f64,
    pub wob_n: f64,
    pub bit_axial_displacement_m: f64,
    pub stuck: bool,
    /// The RGD law's state (zero without it).
    pub depth_of_cut_m: f64,
    pub cutting_force_n: f64,
    pub wear_flat_force_n: f64,
    pub hole_depth_m: f64,
    pub axial_stuck: bool,
    /// The WOB the driller sets (F_app - Ff), N.
    pub surface_wob_n: f64,
}

impl Sample {
    /// Everything at rest at t = 0, the drive at `omega`: the base that a step's sample
    /// overrides.
    pub fn at_rest(omega: f64) -> Sample {
        Sample {
            t_s: 0.0,
            table_angle_rad: 0.0,
            bit_angle_rad: 0.0,
            bit_speed_rad_s: 0.0,
            bit_torque_nm: 0.0,
            surface_torque_nm: 0.0,
            drive_speed_rad_s: omega,
            drive_torque_nm: 0.0,
            wob_n: 0.0,
            bit_axial_displacement_m: 0.0,
            stuck: true,
            depth_of_cut_m: 0.0,
            cutting_force_n: 0.0,
            wear_flat_force_n: 0.0,
            hole_depth_m: 0.0,
            axial_stuck: false,
            surface_wob_n: 0.0,
        }
    }
}

impl TimeSeries {
    pub(crate) fn with_capacity(n: usize) -> TimeSeries {
        TimeSeries {
            t_s: Vec::with_capacity(n),
            table_angle_rad: Vec::with_capacity(n),
            bit_angle_rad: Vec::with_capacity(n),
            bit_speed_rpm: Vec::with_capacity(n),
            bit_torque_nm: Vec::with_capacity(n),
            surface_torque_nm: Vec::with_capacity(n),
            drive_speed_rpm: Vec::with_capacity(n),
            drive_torque_nm: Vec::with_capacity(n),
            depth_of_cut_m: Vec::with_capacity(n),
            cutting_force_n: Vec::with_capacity(n),
            wear_flat_force_n: Vec::with_capacity(n),
            hole_depth_m: Vec::with_capacity(n),
            wob_n: Vec::with_capacity(n),
            bit_axial_displacement_m: Vec::with_capacity(n),
            stuck: Vec::with_capacity(n),
        }
    }

    pub(crate) fn push(&mut self, s: &Sample) {
        self.t_s.push(s.t_s);
        self.table_angle_rad.push(s.table_angle_rad);
        self.bit_angle_rad.push(s.bit_angle_rad);
        self.bit_speed_rpm.push(s.bit_speed_rad_s * RPM_PER_RAD_S);
        self.bit_torque_nm.push(s.bit_torque_nm);
        self.surface_torque_nm.push(s.surface_torque_nm);
        self.drive_speed_rpm.push(s.drive_speed_rad_s * RPM_PER_RAD_S);
        self.drive_torque_nm.push(s.drive_torque_nm);
        self.depth_of_cut_m.push(s.depth_of_cut_m);
        self.cutting_force_n.push(s.cutting_force_n);
        self.wear_flat_force_n.push(s.wear_flat_force_n);
        self.hole_depth_m.push(s.hole_depth_m);
        self.wob_n.push(s.wob_n);
        self.bit_axial_displacement_m.push(s.bit_axial_displacement_m);
        self.stuck.push(s.stuck);
    }

    /// Number of kept steps.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether no step was kept.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }
}

/// rpm per rad/s, 60 / (2 pi).
pub const RPM_PER_RAD_S: f64 = 30.0 / std::f64::consts::PI;

/// Running statistics of the window; no allocation.
#[derive(Clone, Debug)]
pub(crate) struct Accumulator {
    omega: f64,
    steps: u64,
    stuck_steps: u64,
    bounce_steps: u64,
    onsets: u64,
    first_onset_s: f64,
    last_onset_s: f64,
    peak_bit_torque: f64,
    peak_surface_torque: f64,
    max_speed: f64,
    min_speed: f64,
    sum_speed: f64,
    max_wob: f64,
    min_wob: f64,
    saturated_steps: u64,
    sum_drive_torque: f64,
    max_drive_torque: f64,
    min_drive_torque: f64,
    sum_drive_speed: f64,
    max_drive_speed: f64,
    min_drive_speed: f64,
    sum_wob: f64,
    sum_bit_torque: f64,
    backward_steps: u64,
    /// The time step, s.
    dt: f64,
    /// The time of the step before the first window step, and of the last, s.
    start_s: f64,
    end_s: f64,
    /// The drilling metrics, with the RGD law.
    drilling: Option<Drilling>,
}

/// The running sums of the drilling metrics (RGD).
#[derive(Clone, Debug)]
struct Drilling {
    /// pi a^2, m2.
    area: f64,
    /// The bit's displacement at t = 0, m.
    x_start: f64,
    axial_stuck_steps: u64,
    /// The first window step's time, displacement and bit angle.
    first: Option<(f64, f64, f64)>,
    /// The previous window step.
    last: Option<Sample>,
    /// int W dX + int T dPhi, J.
    bit_work: f64,
    /// int W_s dX + int T_drive d theta_0, J.
    surface_work: f64,
}

impl Accumulator {
    /// The statistics of a run at table speed `omega` with time step `dt`; `drilling` is
    /// Some((bit area, initial bit displacement)) with the RGD law.
    pub fn new(omega: f64, dt: f64, drilling: Option<(f64, f64)>) -> Accumulator {
        Accumulator {
            omega,
            steps: 0,
            stuck_steps: 0,
            bounce_steps: 0,
            onsets: 0,
            first_onset_s: 0.0,
            last_onset_s: 0.0,
            peak_bit_torque: 0.0,
            peak_surface_torque: 0.0,
            max_speed: f64::NEG_INFINITY,
            min_speed: f64::INFINITY,
            sum_speed: 0.0,
            max_wob: f64::NEG_INFINITY,
            min_wob: f64::INFINITY,
            saturated_steps: 0,
            sum_drive_torque: 0.0,
            max_drive_torque: f64::NEG_INFINITY,
            min_drive_torque: f64::INFINITY,
            sum_drive_speed: 0.0,
            max_drive_speed: f64::NEG_INFINITY,
            min_drive_speed: f64::INFINITY,
            sum_wob: 0.0,
            sum_bit_torque: 0.0,
            backward_steps: 0,
            dt,
            start_s: 0.0,
            end_s: 0.0,
            drilling: drilling.map(|(area, x_start)| Drilling {
                area,
                x_start,
                axial_stuck_steps: 0,
                first: None,
                last: None,
                bit_work: 0.0,
                surface_work: 0.0,
            }),
        }
    }

    /// Adds one window step; `was_stuck` is the state at the step before, `saturated`
    /// whether the drive was at its torque limit.
    #[inline]
    pub fn add(&mut self, s: &Sample, was_stuck: bool, saturated: bool) {
        if self.steps == 0 {
            self.start_s = s.t_s - self.dt;
        }
        self.end_s = s.t_s;
        self.steps += 1;
        if s.stuck {
            self.stuck_steps += 1;
            if !was_stuck {
                if self.onsets == 0 {
                    self.first_onset_s = s.t_s;
                }
                self.last_onset_s = s.t_s;
                self.onsets += 1;
            }
        }
        if s.wob_n <= 0.0 {
            self.bounce_steps += 1;
        }
        self.peak_bit_torque = self.peak_bit_torque.max(s.bit_torque_nm.abs());
        self.peak_surface_torque = self.peak_surface_torque.max(s.surface_torque_nm.abs());
        self.max_speed = self.max_speed.max(s.bit_speed_rad_s);
        self.min_speed = self.min_speed.min(s.bit_speed_rad_s);
        self.sum_speed += s.bit_speed_rad_s;
        self.max_wob = self.max_wob.max(s.wob_n);
        self.min_wob = self.min_wob.min(s.wob_n);
        self.saturated_steps += saturated as u64;
        self.sum_drive_torque += s.drive_torque_nm;
        self.max_drive_torque = self.max_drive_torque.max(s.drive_torque_nm);
        self.min_drive_torque = self.min_drive_torque.min(s.drive_torque_nm);
        self.sum_drive_speed += s.drive_speed_rad_s;
        self.max_drive_speed = self.max_drive_speed.max(s.drive_speed_rad_s);
        self.min_drive_speed = self.min_drive_speed.min(s.drive_speed_rad_s);
        self.sum_wob += s.wob_n;
        self.sum_bit_torque += s.bit_torque_nm;
        self.backward_steps += (s.bit_speed_rad_s < 0.0) as u64;
        if let Some(d) = self.drilling.as_mut() {
            d.add(s);
        }
    }

    /// The stick onsets so far.
    #[inline(always)]
    pub fn onsets(&self) -> u64 {
        self.onsets
    }

    /// The window's metrics; `steady` false until the recorder says otherwise.
    pub fn finish(&self, first_slip_s: Option<f64>) -> Metrics {
        let n = self.steps as f64;
        let regime = if self.onsets > 0 {
            Regime::StickSlip
        } else if self.stuck_steps == self.steps {
            Regime::Stuck
        } else {
            Regime::Rotating
        };
        Metrics {
            regime,
            stick_slip_period_s: (self.onsets >= 2)
                .then(|| (self.last_onset_s - self.first_onset_s) / (self.onsets - 1) as f64),
            stick_slip_cycles: self.onsets,
            stick_fraction: self.stuck_steps as f64 / n,
            peak_bit_torque_nm: self.peak_bit_torque,
            peak_surface_torque_nm: self.peak_surface_torque,
            severity: (self.max_speed - self.min_speed) / (2.0 * self.omega),
            max_bit_speed_rpm: self.max_speed * RPM_PER_RAD_S,
            min_bit_speed_rpm: self.min_speed * RPM_PER_RAD_S,
            mean_bit_speed_rpm: self.sum_speed / n * RPM_PER_RAD_S,
            peak_wob_n: self.max_wob,
            min_wob_n: self.min_wob,
            bounce_fraction: self.bounce_steps as f64 / n,
            mean_drive_torque_nm: self.sum_drive_torque / n,
            peak_drive_torque_nm: self.max_drive_torque.abs().max(self.min_drive_torque.abs()),
            min_drive_torque_nm: self.min_drive_torque,
            torque_saturation_fraction: self.saturated_steps as f64 / n,
            mean_drive_speed_rpm: self.sum_drive_speed / n * RPM_PER_RAD_S,
            max_drive_speed_rpm: self.max_drive_speed * RPM_PER_RAD_S,
            min_drive_speed_rpm: self.min_drive_speed * RPM_PER_RAD_S,
            mean_wob_n: self.sum_wob / n,
            mean_bit_torque_nm: self.sum_bit_torque / n,
            backward_rotation_fraction: self.backward_steps as f64 / n,
            rop_m_per_h: self.drilling.as_ref().map_or(0.0, Drilling::rop_m_per_h),
            depth_drilled_m: self
                .drilling
                .as_ref()
                .map_or(0.0, |d| d.last.as_ref().map_or(0.0, |l| l.bit_axial_displacement_m - d.x_start)),
            mean_depth_of_cut_m: self.drilling.as_ref().and_then(Drilling::depth_per_revolution),
            mse_bit_pa: self.drilling.as_ref().and_then(|d| d.specific_energy(d.bit_work)),
            mse_surface_pa: self.drilling.as_ref().and_then(|d| d.specific_energy(d.surface_work)),
            axial_stick_fraction: self.drilling.as_ref().map(|d| d.axial_stuck_steps as f64 / n),
            first_slip_s,
            steady: false,
            window_start_s: self.start_s,
            window_end_s: self.end_s,
        }
    }
}

impl Drilling {
    fn add(&mut self, s: &Sample) {
        self.axial_stuck_steps += s.axial_stuck as u64;
        if self.first.is_none() {
            self.first = Some((s.t_s, s.bit_axial_displacement_m, s.bit_angle_rad));
        }
        if let Some(p) = &self.last {
            // Trapezoids of force against displacement and torque against angle.
            let dx = s.bit_axial_displacement_m - p.bit_axial_displacement_m;
            self.bit_work += 0.5 * (p.wob_n + s.wob_n) * dx
                + 0.5 * (p.bit_torque_nm + s.bit_torque_nm) * (s.bit_angle_rad - p.bit_angle_rad);
            self.surface_work += 0.5 * (p.surface_wob_n + s.surface_wob_n) * dx
                + 0.5 * (p.drive_torque_nm + s.drive_torque_nm) * (s.table_angle_rad - p.table_angle_rad);
        }
        self.last = Some(*s);
    }

    /// (Delta X, Delta Phi, Delta t) over the window.
    fn progress(&self) -> Option<(f64, f64, f64)> {
        let ((t0, x0, phi0), l) = (self.first?, self.last.as_ref()?);
        Some((l.bit_axial_displacement_m - x0, l.bit_angle_rad - phi0, l.t_s - t0))
    }

    fn rop_m_per_h(&self) -> f64 {
        match self.progress() {
            Some((dx, _, dt)) if dt > 0.0 => dx / dt * 3600.0,
            _ => 0.0,
        }
    }

    fn depth_per_revolution(&self) -> Option<f64> {
        let (dx, dphi, _) = self.progress()?;
        (dphi > 0.0).then(|| dx / (dphi / (2.0 * std::f64::consts::PI)))
    }

    fn specific_energy(&self, work: f64) -> Option<f64> {
        let (dx, _, _) = self.progress()?;
        (dx > 0.0).then(|| work / (self.area * dx))
    }
}
