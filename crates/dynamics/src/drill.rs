//! A run under the RGD law (docs/model.md sections 3.1 and 5.6): the axial top boundary
//! (fixed, feed or free under the WOB), the cut surface, and each step's two
//! Gauss-Seidel passes between the axial inclusion and the torsional interval law over
//! one pair of linear solves.

use crate::bit::{BitState, BitStep, step_interval};
use crate::chain::{Chain, Discretisation};
use crate::error::{FieldName, SimError};
use crate::loads::{AppliedWob, wall_friction};
use crate::metrics::Run;
use crate::metrics::Sample;
use crate::modal::Rayleigh;
use crate::model::{AxialTop, BitLaw, Model, RgdStart};
use crate::newmark::{Field, Nodes};
use crate::rgd::{AxialBit, Branch, RgdLaw, Surface, axial_lanes};
use crate::setup::Setup;
use crate::sine::Sines;
use crate::solver::LinearSolver;
use crate::torsion::{Drive, Torsion};
use crate::window::Recorder;

/// The displacement that a steady start gives the bit, m: the perturbation whose growth a
/// stability study follows.
pub const STEADY_PERTURBATION_M: f64 = 1e-9;

/// The steady state of a chain moving rigidly at `speed` under the loads `r` (the loads
/// less the damping of that motion, per node, which must sum to zero for a free top):
/// element e carries tau_e = sum_{j >= e} r_j, and u_j = u_{j-1} + tau_j / k_j from the top,
/// held at 0 (`free_top`: node 0 free, its element of stiffness 0, and u_0 = 0).
fn steady_displacement(chain: &Chain, r: &[f64], free_top: bool) -> Vec<f64> {
    let n = chain.len();
    let mut tau = vec![0.0; n];
    let mut sum = 0.0;
    for j in (0..n).rev() {
        sum += r[j];
        tau[j] = sum;
    }
    let mut u = vec![0.0; n];
    let mut prev = 0.0;
    for j in 0..n {
        u[j] = if free_top && j == 0 { 0.0 } else { prev + tau[j] / chain.stiffness[j] };
        prev = u[j];
    }
    u
}

/// One run under the RGD law, set up: its fields, and the rest at the bit. [`run`] steps
/// it alone; `lanes` steps several with the passes shared, through the same pieces.
pub(crate) struct Drill<S> {
    /// The axial field (`None`: not integrated).
    pub axial: Option<Field<S>>,
    /// The torsional field with its drive.
    pub torsion: Torsion<S>,
    /// The law, loads, top boundary, cut surface and the state at the end of the last
    /// step.
    pub bit: RgdBit,
}

/// What a run under the RGD law keeps beside its fields.
pub(crate) struct RgdBit {
    law: RgdLaw,
    omega: f64,
    wob_applied: AppliedWob,
    top: AxialTop,
    /// The feed rate, m/s.
    feed: f64,
    /// k_1, the top element's axial stiffness.
    k_top: f64,
    /// The axial Rayleigh pair's beta.
    beta_axial: f64,
    quasi_static: bool,
    /// Whether the axial field is integrated.
    axial: bool,
    /// The axial field's bit compliance w_bit (0 without it), the torsional one, and a1.
    w_axial: f64,
    w_torsion: f64,
    a1: f64,
    surface: Surface,
    /// The bit's stick/slip state, the torque applied and the bit's axial displacement
    /// at the end of the last step, the WOB without the axial field, and the last bit
    /// angle.
    state: BitState,
    applied_torque: f64,
    x_bit: f64,
    wob: f64,
    phi_prev: f64,
    /// The last step's sample.
    sample: Sample,
    pub record: Recorder,
}

/// What the bit did in a step before the fields are corrected: the axial inclusion, the
/// torsional step and the bounds it was taken with, and the free speed.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BitPasses {
    pub ax: AxialBit,
    pub bit: BitStep,
    bounds: (f64, f64),
    pub v_free: f64,
}

impl<S: LinearSolver> Drill<S> {
    /// Set-up (once the torsional field is): the axial field, the initial state at rest
    /// or in steady drilling, and the recorder.
    pub fn new(setup: &Setup, mut torsion: Torsion<S>) -> Result<Drill<S>, SimError> {
        let Setup { model, sim, every, d, nm } = *setup;
        let (ff, tw) = wall_friction(model, d.string_mass_kg);
        let law = RgdLaw::of(model, tw);
        let omega = model.table.speed_rad_s();
        let wob_applied = AppliedWob::of(model, ff);
        let load0 = wob_applied.load0;
        let top = model.axial.top_for(BitLaw::Rgd);
        let feed = model.axial.feed_rate_m_h / 3600.0;
        let bins = model.bit.rgd.surface_bins as usize;
        let steady = model.bit.rgd.start == RgdStart::Steady;

        // The axial field: a free top is node 0 made a degree of freedom of the half
        // element it carries; the Rayleigh pair is the fixed-top chain's.
        let axial_damping = Rayleigh::for_chain(&d.axial, model.damping.axial_ratio);
        let chain = axial_chain(model, d);
        let mut axial = if model.axial.enabled {
            Some(
                Field::<S>::new(&chain, axial_damping, nm)
                    .map_err(|source| SimError::Factor { field: FieldName::Axial, source })?,
            )
        } else {
            None
        };
        let mut drill = RgdBit {
            law,
            omega,
            wob_applied,
            top,
            feed,
            k_top: d.axial.stiffness[0],
            beta_axial: axial_damping.beta,
            quasi_static: false,
            axial: axial.is_some(),
            w_axial: 0.0,
            w_torsion: 0.0,
            a1: nm.a1,
            surface: Surface::flat(1, 1.0, 0.0),
            state: BitState { stuck: true, torque_nm: 0.0, threshold_nm: 0.0, kinetic_rest_nm: 0.0 },
            applied_torque: 0.0,
            x_bit: 0.0,
            wob: 0.0,
            phi_prev: 0.0,
            sample: Sample::at_rest(omega),
            record: Recorder::new(sim, 0, omega, None, &Sample::at_rest(omega)),
        };
        let applied = |t: f64| drill.applied(t);
        let top_load = |t: f64| drill.top_load(t);

        // The initial state.
        let mut x_bit = 0.0;
        let mut wob = applied(0.0).max(0.0);
        let (state, applied_torque, surface) = if !steady {
            // At rest on a flat bottom: the string unloaded, W = F_app(0) - Ff borne by the
            // wear flats up to a l sigma and by the cutters beyond, cut d_n = (W - W_f) / K_c
            // into the rock: an exact static equilibrium.
            torsion.start_at_rest();
            if let Some(field) = axial.as_mut() {
                field.set_consistent_acceleration(top_load(0.0), applied(0.0) - wob);
            }
            let flat = wob.min(law.flat_force);
            let depth = (wob - flat) / law.kc;
            let at = AxialBit { branch: Branch::Stuck, wob, flat, x: 0.0, depth };
            let (fwd, back) = law.bounds(&at);
            let state = BitState { stuck: true, torque_nm: 0.0, threshold_nm: fwd, kinetic_rest_nm: back };
            (state, 0.0, Surface::flat(bins, law.sector, -depth))
        } else {
            // (Validation refuses a steady start with a fixed top, or with a PI drive
            // without an integral gain.)
            // Steady drilling at Omega: the WOB, the depth of cut and the rate of
            // penetration.
            let mass: f64 = chain.mass.iter().sum();
            let drag = if model.axial.enabled { axial_damping.alpha * mass } else { 0.0 };
            let (depth, rop) = match (top, model.axial.enabled) {
                (AxialTop::Feed, true) => (2.0 * std::f64::consts::PI * feed / (law.blades * omega), feed),
                _ => {
                    // W = load0 - alpha M V(W), V linear in W beyond a l sigma.
                    let c = drag * omega * law.blades / (2.0 * std::f64::consts::PI * law.kc);
                    let w =
                        if load0 > law.flat_force { (load0 + c * law.flat_force) / (1.0 + c) } else { load0 };
                    let st = law.steady(w, omega);
                    (st.depth, st.rop)
                }
            };
            let flat = if depth > 0.0 { law.flat_force } else { wob.min(law.flat_force) };
            wob = flat + law.kc * depth;
            let at = AxialBit { branch: Branch::Down, wob, flat, x: 0.0, depth };
            let (fwd, back) = law.bounds(&at);
            // Torsion turning at Omega with the steady twist: loads -alpha Omega j_i on the
            // string's nodes (the drive's own given back), -T at the bit.
            let n = torsion.chain.len();
            let mut r = vec![-torsion.field.rayleigh().alpha * omega; n];
            for (i, ri) in r.iter_mut().enumerate() {
                // A PI drive's node 0 counts its string share only.
                *ri *= if i == 0 && torsion.drive.pi.is_some() {
                    d.top_inertia_kg_m2
                } else {
                    torsion.chain.mass[i]
                };
            }
            r[n - 1] -= fwd;
            let twist = steady_displacement(&torsion.chain, &r, false);
            let f = &mut torsion.field;
            f.set_displacement(&twist);
            f.set_velocity(0.0);
            let f_drive = torsion.load();
            torsion.field.set_consistent_acceleration(f_drive, -fwd);
            // The axial field moving at V.
            let mut x0 = 0.0;
            if let Some(field) = axial.as_mut() {
                let n = chain.len();
                let mut r: Vec<f64> = chain.mass.iter().map(|m| -axial_damping.alpha * m * rop).collect();
                r[n - 1] += applied(0.0) - wob;
                let mut u = steady_displacement(&chain, &r, top == AxialTop::Wob);
                x0 = u[n - 1];
                u[n - 1] += STEADY_PERTURBATION_M;
                field.set_displacement(&u);
                field.set_velocity(rop);
                field.set_consistent_acceleration(top_load(0.0), applied(0.0) - wob);
                x_bit = u[n - 1];
            }
            let angle = torsion.field.bit_state().0;
            let state = BitState { stuck: false, torque_nm: fwd, threshold_nm: fwd, kinetic_rest_nm: back };
            (state, fwd, Surface::helix(bins, law.sector, angle, x0, depth))
        };

        let area = std::f64::consts::PI * law.radius * law.radius;
        let (twist0, rate0) = torsion.field.bit_state();
        let depth0 = x_bit - surface.under(twist0).unwrap_or(x_bit);
        let flat0 = wob.min(law.flat_force);
        let sample = Sample {
            bit_angle_rad: twist0,
            bit_speed_rad_s: rate0 + omega,
            bit_torque_nm: applied_torque,
            drive_torque_nm: torsion.drive_torque(),
            wob_n: wob,
            bit_axial_displacement_m: x_bit,
            stuck: state.stuck,
            depth_of_cut_m: depth0,
            cutting_force_n: law.kc * depth0.max(0.0),
            wear_flat_force_n: flat0,
            hole_depth_m: surface.depth(),
            surface_wob_n: applied(0.0),
            ..Sample::at_rest(omega)
        };
        drill.record = Recorder::new(sim, every, omega, Some((area, x_bit)), &sample);
        drill.quasi_static = axial.is_none() && model.axial.quasi_static_wob;
        drill.w_axial = axial.as_ref().map_or(0.0, |f| f.bit_compliance());
        drill.w_torsion = torsion.field.bit_compliance();
        drill.surface = surface;
        (drill.state, drill.applied_torque, drill.x_bit, drill.wob) = (state, applied_torque, x_bit, wob);
        (drill.phi_prev, drill.sample) = (twist0, sample);
        Ok(Drill { axial, torsion, bit: drill })
    }
}

impl RgdBit {
    /// The table speed Omega, rad/s.
    #[inline]
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// The WOB the driller sets at time t, acting at the bit, except under a feed,
    /// where the block's motion sets it: what a step's pieces take as `f_app`.
    #[inline]
    pub fn applied(&self, t: f64) -> f64 {
        self.applied_with(crate::sine::sin(self.wob_applied.phase(t)))
    }

    /// The rate of the harmonic WOB's phase, whose sine [`RgdBit::applied_with`] takes
    /// ([`crate::sine::Sines`] takes them ahead); `None` where it needs none (no
    /// amplitude, or a feed).
    #[inline]
    pub fn harmonic(&self) -> Option<f64> {
        if self.top == AxialTop::Feed { None } else { self.wob_applied.harmonic() }
    }

    /// [`RgdBit::applied`] with the harmonic's sine given.
    #[inline]
    pub fn applied_with(&self, sine: f64) -> f64 {
        if self.top == AxialTop::Feed { 0.0 } else { self.wob_applied.with_sine(sine) }
    }

    /// A feed drives node 1 through the top element: k_1 x_0 plus its damping share.
    #[inline]
    fn top_load(&self, t: f64) -> f64 {
        if self.top == AxialTop::Feed {
            self.k_top * (self.feed * t + self.beta_axial * self.feed)
        } else {
            0.0
        }
    }

    /// The loads of step t's passes, (top, bit) on each field: the axial field's, with
    /// the applied WOB `f_app` alone, and the torsional field's.
    #[inline]
    pub fn loads(&self, t: f64, f_app: f64, drive: &Drive) -> ((f64, f64), (f64, f64)) {
        ((self.top_load(t), f_app), (drive.load(), 0.0))
    }

    /// The bit's two Gauss-Seidel passes of step t, once the forward passes leave the
    /// bit at `x_lin`, `v_lin` (axial) and `twist_lin` with free speed `v_free`
    /// (torsion) without the bit's forces: the bit angle from the torque of the pass
    /// before (the last step's to begin with), the surface under it, the axial
    /// inclusion, then the interval law with the bounds it sets. The lanes take
    /// [`passes_lanes`], the same passes with the inclusion of all lanes at once; this
    /// one keeps the scalar inclusion, which stops at its first branch that holds.
    #[inline]
    pub fn passes(
        &self,
        t: f64,
        lin: (f64, f64),
        twist_lin: f64,
        v_free: f64,
        drive: &Drive,
    ) -> Result<BitPasses, SimError> {
        let frame = self.omega * t;
        let mut torque = self.applied_torque;
        let mut pass = None;
        for _ in 0..2 {
            let phi = frame + twist_lin - self.w_torsion * torque;
            let under = self.surface.under(phi).ok_or(SimError::StepTooLong { time_s: t })?;
            let ax = self
                .law
                .axial(lin.0, lin.1, under, self.w_axial, self.a1)
                .ok_or(SimError::NonFinite { time_s: t, field: FieldName::Axial })?;
            let bounds = self.law.bounds(&ax);
            let bit = step_interval(&self.state, v_free, drive.compliance, bounds.0, bounds.1);
            torque = bit.applied_torque_nm;
            pass = Some(BitPasses { ax, bit, bounds, v_free });
        }
        Ok(pass.expect("two passes"))
    }

    /// The bit's step of step t without the axial field: the bit sits on the steady
    /// helix under W = F0 - Ff (or the applied WOB as it varies), and advances by
    /// n d_n per revolution of new rock.
    #[inline]
    pub fn without_axial(&mut self, f_app: f64, v_free: f64, drive: &Drive) -> BitPasses {
        let law = &self.law;
        self.wob = if self.quasi_static { f_app.max(0.0) } else { self.wob_applied.load0.max(0.0) };
        let flat = self.wob.min(law.flat_force);
        let ax = AxialBit {
            branch: Branch::Down,
            wob: self.wob,
            flat,
            x: self.x_bit,
            depth: (self.wob - flat) / law.kc,
        };
        let bounds = law.bounds(&ax);
        let bit = step_interval(&self.state, v_free, drive.compliance, bounds.0, bounds.1);
        BitPasses { ax, bit, bounds, v_free }
    }

    /// Completes step `k` (at t, with applied WOB `f_app`) once the fields are corrected with the bit's forces: the
    /// axial bit held on a stuck inclusion, the drive's limit, the surface cut, the
    /// sample recorded. `axial` and `torsion` are this run's fields (its own, or its
    /// lanes). Returns whether the run is done.
    #[inline]
    pub fn finish_step(
        &mut self,
        (k, t, f_app): (u64, f64, f64),
        passes: BitPasses,
        axial: Option<&mut impl Nodes>,
        torsion: &mut impl Nodes,
        drive: &mut Drive,
    ) -> Result<bool, SimError> {
        let BitPasses { ax, bit, bounds, v_free } = passes;
        let mut surface_wob = f_app;
        if let Some(field) = axial {
            if ax.branch == Branch::Stuck {
                field.hold_bit(0.0);
            }
            let (x, v) = field.bit_state();
            if !(x.is_finite() && v.is_finite()) {
                return Err(SimError::NonFinite { time_s: t, field: FieldName::Axial });
            }
            self.x_bit = x;
            if self.top == AxialTop::Feed {
                surface_wob = field.top_force() + self.k_top * self.feed * t;
            }
        } else if self.top == AxialTop::Feed {
            surface_wob = 0.0;
        }
        let state = self.state;
        let settled = drive
            .settle(torsion, bit, v_free, t, |v, s| Some(step_interval(&state, v, s, bounds.0, bounds.1)))?;
        let bit = settled.bit;
        let (twist, twist_rate) = torsion.bit_state();
        let frame = self.omega * t;
        let phi = frame + twist;
        let law = &self.law;
        if !self.axial && phi > self.surface.max_angle() {
            self.x_bit +=
                law.blades * ax.depth * (phi - self.surface.max_angle()) / (2.0 * std::f64::consts::PI);
        }
        if !self.surface.cut(self.phi_prev, self.sample.bit_axial_displacement_m, phi, self.x_bit) {
            return Err(SimError::StepTooLong { time_s: t });
        }
        self.phi_prev = phi;
        let ((top_twist, top_rate), pipe_torque) = drive.top(torsion);
        self.sample = Sample {
            t_s: t,
            table_angle_rad: frame + top_twist,
            bit_angle_rad: phi,
            bit_speed_rad_s: twist_rate + self.omega,
            bit_torque_nm: bit.torque_nm,
            surface_torque_nm: pipe_torque,
            drive_speed_rad_s: top_rate + self.omega,
            drive_torque_nm: settled.drive_torque,
            wob_n: ax.wob,
            bit_axial_displacement_m: self.x_bit,
            stuck: bit.stuck(),
            depth_of_cut_m: ax.depth,
            cutting_force_n: ax.cutting(law),
            wear_flat_force_n: ax.flat,
            hole_depth_m: self.surface.depth(),
            axial_stuck: ax.branch == Branch::Stuck,
            surface_wob_n: surface_wob,
        };
        let done =
            self.record.step(k, &self.sample, self.state.stuck, settled.saturated, bit.breakaway_fraction);
        self.state = bit.state;
        self.applied_torque = bit.applied_torque_nm;
        Ok(done)
    }
}

/// [`RgdBit::passes`] of every lane at once, lane `l` with its bit `bits[l]` (`None`: a
/// lane that does not step, whose result is `None`), its forward passes' bit state
/// `lin[l]` and `twist_lin[l]`, its free speed and its drive's compliance. Each lane's
/// surface and interval law are its own; the axial inclusion of the lanes is solved at
/// once ([`axial_lanes`]). A lane that fails stops there, alone.
#[inline(always)]
pub(crate) fn passes_lanes<const L: usize>(
    bits: &[Option<&RgdBit>; L],
    t: f64,
    lin: &[(f64, f64); L],
    twist_lin: &[f64; L],
    v_free: &[f64; L],
    compliance: &[f64; L],
) -> [Option<Result<BitPasses, SimError>>; L] {
    let mut out: [Option<Result<BitPasses, SimError>>; L] = std::array::from_fn(|_| None);
    let Some(first) = bits.iter().flatten().next() else { return out };
    // A lane that does not step, or has failed, takes the first lane's law and values,
    // unused.
    let laws: [&RgdLaw; L] = std::array::from_fn(|l| &bits[l].unwrap_or(first).law);
    let w: [f64; L] = std::array::from_fn(|l| bits[l].unwrap_or(first).w_axial);
    let x_lin: [f64; L] = std::array::from_fn(|l| lin[l].0);
    let v_lin: [f64; L] = std::array::from_fn(|l| lin[l].1);
    let mut torque: [f64; L] = std::array::from_fn(|l| bits[l].map_or(0.0, |b| b.applied_torque));
    let mut live: [bool; L] = std::array::from_fn(|l| bits[l].is_some());
    for _ in 0..2 {
        // A lane that does not step reads no surface: its inclusion is not finite, and
        // keeps no branch open for the others.
        let mut under = [f64::NAN; L];
        for l in 0..L {
            let Some(bit) = bits[l].filter(|_| live[l]) else { continue };
            let frame = bit.omega * t;
            let phi = frame + twist_lin[l] - bit.w_torsion * torque[l];
            match bit.surface.under(phi) {
                Some(s) => under[l] = s,
                None => (live[l], out[l]) = (false, Some(Err(SimError::StepTooLong { time_s: t }))),
            }
        }
        let axial = axial_lanes(&laws, &x_lin, &v_lin, &under, &w, first.a1);
        for l in 0..L {
            let Some(bit) = bits[l].filter(|_| live[l]) else { continue };
            let Some(ax) = axial[l] else {
                (live[l], out[l]) =
                    (false, Some(Err(SimError::NonFinite { time_s: t, field: FieldName::Axial })));
                continue;
            };
            let bounds = bit.law.bounds(&ax);
            let step = step_interval(&bit.state, v_free[l], compliance[l], bounds.0, bounds.1);
            torque[l] = step.applied_torque_nm;
            out[l] = Some(Ok(BitPasses { ax, bit: step, bounds, v_free: v_free[l] }));
        }
    }
    out
}

/// The axial chain under the RGD law: with the top free under the WOB, node 0 is a
/// degree of freedom of the half element it carries.
pub(crate) fn axial_chain(model: &Model, d: &Discretisation) -> Chain {
    match model.axial.top_for(BitLaw::Rgd) {
        AxialTop::Wob => d.axial.with_top(d.top_mass_kg, 0.0),
        AxialTop::Fixed | AxialTop::Feed => d.axial.clone(),
    }
}

/// Runs `model` under the RGD law (called by `simulate_with` once the torsional field is
/// set up): the set-up, then each step's pair of passes, the bit, and the completion.
pub(crate) fn run<S: LinearSolver>(setup: &Setup, torsion: Torsion<S>) -> Result<Run, SimError> {
    let sim = setup.sim;
    let Drill { mut axial, mut torsion, mut bit } = Drill::new(setup, torsion)?;
    let omega = bit.omega;
    let mut sines = Sines::<1>::new([bit.harmonic()], sim.dt_s);
    for k in 1..=sim.steps() {
        let t = k as f64 * sim.dt_s;
        let f_app = bit.applied_with(sines.at(k)[0]);
        let (fa, ft) = bit.loads(t, f_app, &torsion.drive);
        let done = if let Some(field) = axial.as_mut() {
            let (y_axial, y_torsion) = Field::predict_pair(field, fa, &mut torsion.field, ft);
            let lin = (field.bit_displacement_at(y_axial), field.bit_velocity_at(y_axial));
            let twist_lin = torsion.field.bit_displacement_at(y_torsion);
            let v_free = torsion.field.bit_velocity_at(y_torsion) + omega;
            let p = bit.passes(t, lin, twist_lin, v_free, &torsion.drive)?;
            Field::correct_pair(field, -p.ax.wob, &mut torsion.field, -p.bit.applied_torque_nm);
            bit.finish_step((k, t, f_app), p, Some(field), &mut torsion.field, &mut torsion.drive)?
        } else {
            let y_torsion = torsion.field.predict(ft.0, ft.1);
            let v_free = torsion.field.bit_velocity_at(y_torsion) + omega;
            let p = bit.without_axial(f_app, v_free, &torsion.drive);
            torsion.field.correct(-p.bit.applied_torque_nm);
            bit.finish_step((k, t, f_app), p, None::<&mut Field<S>>, &mut torsion.field, &mut torsion.drive)?
        };
        if done {
            break;
        }
    }
    Ok(bit.record.finish())
}
