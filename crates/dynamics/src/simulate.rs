//! One run: its input checked, the chain discretised, the torsional field set up, and
//! the run handed to its step loop: `hertz` (the threshold and Stribeck laws on the Hertz
//! contact) or `drill` (the RGD law). What the loops share lives in `error`, `loads`
//! and `metrics`, so that no loop reaches back here.

use crate::chain::discretise;
use crate::error::SimError;
use crate::metrics::Run;
use crate::model::{BitLaw, Model, Simulation};
use crate::newmark::Newmark;
use crate::setup::Setup;
use crate::solver::{LinearSolver, SparseCholesky};
use crate::torsion::Torsion;
use crate::validate::InvalidInput;

/// What to keep besides the metrics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// Keep a time series of every `n`-th step (from t = 0), or none.
    pub timeseries_every: Option<u64>,
}

/// Runs the model with the production solver (faer's sparse Cholesky).
pub fn simulate(model: &Model, sim: &Simulation, options: Options) -> Result<Run, SimError> {
    simulate_with::<SparseCholesky>(model, sim, options)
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
    run_checked::<S>(model, sim, checked(model, sim, options)?)
}

/// [`simulate_with`] of a model and simulation already checked ([`checked`] gave
/// `every`): each run is validated once on its way in.
pub(crate) fn run_checked<S: LinearSolver>(
    model: &Model,
    sim: &Simulation,
    every: u64,
) -> Result<Run, SimError> {
    let d = discretise(model, sim.elements_for(model) as usize);
    let nm = Newmark::new(sim.dt_s, model.integrator.beta, model.integrator.gamma);
    let torsion = Torsion::<S>::new(model, &d, nm)?;
    if model.bit.law == BitLaw::Rgd {
        return crate::drill::run(&Setup { model, sim, every, d: &d, nm }, torsion);
    }
    crate::hertz::run(&Setup { model, sim, every, d: &d, nm }, torsion)
}
