//! One run: set-up (discretise, damping, factor once, static state), the step loop, and
//! its metrics (docs/model.md sections 2-6).

use crate::bit::Contact;
use crate::chain::{Discretisation, discretise};
pub use crate::metrics::Run;
use crate::model::{BitLaw, Model, Simulation};
use crate::newmark::Newmark;
use crate::solver::{FactorError, LinearSolver, SparseCholesky};
use crate::torsion::Torsion;
use crate::validate::InvalidInput;

/// Standard gravity, m/s2 (for the wall friction, eq 13).
pub const GRAVITY_M_S2: f64 = 9.80665;

/// What to keep besides the metrics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// Keep a time series of every `n`-th step (from t = 0), or none.
    pub timeseries_every: Option<u64>,
}

/// Which field of the chain a failure happened in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldName {
    /// The axial field.
    Axial,
    /// The torsional field.
    Torsional,
}

impl std::fmt::Display for FieldName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FieldName::Axial => "axial",
            FieldName::Torsional => "torsional",
        })
    }
}

/// Why a run did not complete. A failed run never panics and never aborts a study.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The model or simulation is impossible.
    #[error("invalid input: {0}")]
    Invalid(#[from] InvalidInput),
    /// K^ could not be factored.
    #[error("{field} field: {source}")]
    Factor {
        /// The field whose matrix failed.
        field: FieldName,
        /// faer's reason.
        source: FactorError,
    },
    /// The state turned non-finite.
    #[error("the {field} state became non-finite at t = {time_s} s")]
    NonFinite {
        /// Simulated time of the step, s.
        time_s: f64,
        /// The field that went non-finite.
        field: FieldName,
    },
    /// Under the RGD law, the bit turned more than a blade sector past the cut surface
    /// in one step (the surface buffer holds one sector).
    #[error("the bit turned more than a blade sector in the step at t = {time_s} s; reduce dt_s")]
    StepTooLong {
        /// Simulated time of the step, s.
        time_s: f64,
    },
    /// The scalar equation at the bit had no solution the solver could find.
    #[error("the {field} bit equation did not converge at t = {time_s} s")]
    ScalarSolve {
        /// Simulated time of the step, s.
        time_s: f64,
        /// The field of the equation.
        field: FieldName,
    },
}

/// Runs the model with the production solver (faer's sparse Cholesky).
pub fn simulate(model: &Model, sim: &Simulation, options: Options) -> Result<Run, SimError> {
    simulate_with::<SparseCholesky>(model, sim, options)
}

/// The static axial state under F0 - Ff (docs/model.md section 5): every element carries
/// P = F0 - Ff - Fc, x_i = P sum_{e<=i} 1/ka_e, and F0 - Ff = km x_n^(3/2) + k_eq x_n.
#[derive(Clone, Debug, PartialEq)]
pub struct AxialStatic {
    /// Displacement of every free node, m (downward positive).
    pub displacement_m: Vec<f64>,
    /// Force carried by every element, N.
    pub element_force_n: f64,
    /// Contact force at the bit, N.
    pub contact_force_n: f64,
}

/// Solves the static axial state of a discretised string under `load` = F0 - Ff.
pub fn axial_static(d: &Discretisation, contact: &Contact, load: f64) -> Option<AxialStatic> {
    let k_eq = d.axial.series_stiffness();
    let x_bit = contact.solve_static(load, k_eq)?;
    let fc = contact.force(x_bit);
    let p = load - fc;
    let mut flexibility = 0.0;
    let displacement_m = d
        .axial
        .stiffness
        .iter()
        .map(|k| {
            flexibility += 1.0 / k;
            p * flexibility
        })
        .collect();
    Some(AxialStatic { displacement_m, element_force_n: p, contact_force_n: fc })
}

/// The wall friction force Ff = mu_w M g sin(inc), N, and its torque Ff OD_bottom / 2, N m.
pub fn wall_friction(model: &Model, string_mass_kg: f64) -> (f64, f64) {
    let ff =
        model.wall.friction * string_mass_kg * GRAVITY_M_S2 * model.wall.inclination_deg.to_radians().sin();
    let od = model.sections.last().map_or(0.0, |s| s.outer_diameter_m);
    (ff, ff * od / 2.0)
}

/// The applied axial force at the bit, F0 - Ff + Fmax sin(lobes Omega t) (eq 6).
#[derive(Clone, Copy, Debug)]
pub(crate) struct AppliedWob {
    /// F0 - Ff, N.
    pub load0: f64,
    fmax: f64,
    lobes: f64,
    omega: f64,
}

impl AppliedWob {
    /// The applied WOB of `model` with wall friction `ff`.
    pub fn of(model: &Model, ff: f64) -> AppliedWob {
        AppliedWob {
            load0: model.wob.static_n - ff,
            fmax: model.wob.amplitude_n,
            lobes: model.wob.lobes as f64,
            omega: model.table.speed_rad_s(),
        }
    }

    /// The force at time `t`, N.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        self.with_sine(crate::sine::sin(self.phase(t)))
    }

    /// lobes Omega t, the phase of the harmonic at time `t`.
    #[inline(always)]
    pub fn phase(&self, t: f64) -> f64 {
        self.lobes * self.omega * t
    }

    /// The force with the harmonic's sine `sine` (of [`AppliedWob::phase`]), N.
    #[inline(always)]
    pub fn with_sine(&self, sine: f64) -> f64 {
        self.load0 + self.fmax * sine
    }
}

/// Checks a run's input: the model, the simulation for it, and the options. Returns
/// the time series' decimation (0: none).
pub(crate) fn checked(model: &Model, sim: &Simulation, options: Options) -> Result<u64, SimError> {
    model.validate()?;
    sim.validate_for(model)?;
    if options.timeseries_every == Some(0) {
        return Err(InvalidInput {
            path: "timeseries.every".into(),
            message: "must be at least 1, got 0".into(),
        }
        .into());
    }
    Ok(options.timeseries_every.unwrap_or(0))
}

/// Runs the model with linear solver `S` (the dense one serves as a reference in tests).
pub fn simulate_with<S: LinearSolver>(
    model: &Model,
    sim: &Simulation,
    options: Options,
) -> Result<Run, SimError> {
    let every = checked(model, sim, options)?;
    let d = discretise(model, sim.elements_for(model) as usize);
    let nm = Newmark::new(sim.dt_s, model.integrator.beta, model.integrator.gamma);
    let torsion = Torsion::<S>::new(model, &d, nm)?;
    if model.bit.law == BitLaw::Rgd {
        return crate::drill::run(model, sim, every, &d, nm, torsion);
    }
    crate::hertz::run(model, sim, every, &d, nm, torsion)
}
