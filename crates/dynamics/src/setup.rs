//! What a run's step loop is set up from, the same for every loop: the model, the
//! simulation, the time series' decimation, the chain and the Newmark constants.

use crate::chain::Discretisation;
use crate::model::{Model, Simulation};
use crate::newmark::Newmark;

/// A run's input, checked, with its chain discretised (`simulate`, `lanes`).
#[derive(Clone, Copy)]
pub(crate) struct Setup<'a> {
    pub model: &'a Model,
    pub sim: &'a Simulation,
    /// Keep every `every`-th step of the time series (0: none).
    pub every: u64,
    pub d: &'a Discretisation,
    pub nm: Newmark,
}
