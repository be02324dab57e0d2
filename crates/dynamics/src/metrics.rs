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
    /// Time of the first stick -> slip transition from t = 0, s (compare eq 23): the
    /// instant within the breakaway step at which the holding torque |T*|, interpolated
    /// linearly between the last stuck step and the breakaway step, reaches Ts.
    /// `None` if the bit never slips.
    pub first_slip_s: Option<f64>,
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
}

impl Accumulator {
    pub fn new(omega: f64) -> Accumulator {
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
        }
    }

    /// Adds one window step; `was_stuck` is the state at the step before, `saturated`
    /// whether the drive was at its torque limit.
    #[inline]
    pub fn add(&mut self, s: &Sample, was_stuck: bool, saturated: bool) {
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
    }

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
            first_slip_s,
        }
    }
}
