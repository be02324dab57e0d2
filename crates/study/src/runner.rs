//! Running every sample of a plan on a pool of threads (rayon). Samples are independent:
//! no lock and no shared allocation on the hot path; results are collected in index
//! order at the end, so the tables do not depend on the thread count.

use std::time::Instant;

use rayon::prelude::*;
use stickslip_dynamics::{Metrics, Options, TimeSeries, simulate};

use crate::design::Plan;
use crate::error::StudyError;

/// What one sample gave.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Sample index.
    pub sample: u64,
    /// Grid point of the sample.
    pub grid_point: u64,
    /// Replicate of the random design.
    pub replicate: u64,
    /// Values of the varied parameters, in [`Plan::params`] order.
    pub values: Vec<f64>,
    /// The metrics, or why the sample failed.
    pub result: Result<Metrics, String>,
    /// Wall time of the sample, s.
    pub wall_time_s: f64,
    /// The time series, for the samples that asked for one.
    pub timeseries: Option<TimeSeries>,
}

impl Outcome {
    /// Whether the sample ran to completion.
    pub fn ok(&self) -> bool {
        self.result.is_ok()
    }
}

/// Runs sample `index` of `plan`. A sample whose values do not make a valid model, or
/// whose simulation fails, is an outcome with the reason, never a panic.
pub fn run_sample(plan: &Plan, index: u64) -> Outcome {
    let start = Instant::now();
    let (grid_point, replicate) = plan.split(index);
    let values = plan.values(index);
    let keep = plan.timeseries.binary_search(&index).is_ok();
    let options = Options { timeseries_every: keep.then_some(plan.every) };
    let (result, timeseries) = match plan.model_for(&values) {
        Err(reason) => (Err(format!("invalid parameters: {reason}")), None),
        // A bug that panics fails this sample, not the study.
        Ok((model, simulation)) => {
            match std::panic::catch_unwind(|| simulate(&model, &simulation, options)) {
                Ok(Ok(run)) => (Ok(run.metrics), run.timeseries),
                Ok(Err(e)) => (Err(e.to_string()), None),
                Err(panic) => {
                    let what = panic
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| panic.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    (Err(format!("internal error (please report it): the simulation panicked: {what}")), None)
                }
            }
        }
    };
    Outcome {
        sample: index,
        grid_point,
        replicate,
        values,
        result,
        wall_time_s: start.elapsed().as_secs_f64(),
        timeseries,
    }
}

/// The threads of a pool built with 0 threads, as rayon counts them: RAYON_NUM_THREADS
/// if it is set, else one per core.
pub fn default_threads() -> usize {
    rayon::current_num_threads()
}

/// A pool of `threads` threads (0: one per core) for a study's samples.
pub fn pool(threads: usize) -> Result<rayon::ThreadPool, StudyError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| StudyError::invalid("--threads", e.to_string()))
}

/// Runs `indices` of `plan` on `threads` threads (0: one per core), calling `progress`
/// after each sample. Outcomes come back in the order of `indices`.
pub fn run_samples(
    plan: &Plan,
    indices: &[u64],
    threads: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<Outcome>, StudyError> {
    Ok(pool(threads)?.install(|| {
        indices
            .par_iter()
            .map(|&i| {
                let outcome = run_sample(plan, i);
                progress();
                outcome
            })
            .collect()
    }))
}
