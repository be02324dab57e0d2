//! Running samples: one sample of a plan ([`run_sample`]), and many on a pool of threads
//! (rayon), each outcome sent on to the journal's writer as it is done. Samples are
//! independent: no lock and no shared allocation on the hot path.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::SyncSender;
use std::time::Instant;

use rayon::prelude::*;
use stickslip_dynamics::{Metrics, Options, TimeSeries, lane_width, simulate, simulate_batch};

use crate::design::Plan;
use crate::error::{SampleError, StudyError, panicked};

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
    pub result: Result<Metrics, SampleError>,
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

    /// The sample as `simulate` prints it and the Python package returns it: its
    /// index, grid point and replicate, the varied values by path, the status, and the
    /// metrics or the error.
    pub fn report(&self, plan: &Plan) -> serde_json::Value {
        let parameters: serde_json::Map<String, serde_json::Value> = plan
            .params()
            .iter()
            .zip(&self.values)
            .map(|(p, v)| (p.path.clone(), serde_json::json!(v)))
            .collect();
        let mut report = serde_json::json!({
            "sample": self.sample,
            "grid_point": self.grid_point,
            "replicate": self.replicate,
            "parameters": parameters,
            "status": if self.ok() { crate::columns::OK } else { crate::columns::FAILED },
        });
        match &self.result {
            Ok(metrics) => report["metrics"] = serde_json::to_value(metrics).expect("metrics serialise"),
            Err(reason) => report["error"] = serde_json::json!(reason.to_string()),
        }
        report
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
        Err(reason) => (Err(SampleError::Parameters(reason)), None),
        Ok((model, simulation)) => {
            match std::panic::catch_unwind(|| simulate(&model, &simulation, options)) {
                Ok(Ok(run)) => (Ok(run.metrics), run.timeseries),
                Ok(Err(e)) => (Err(SampleError::Simulation(e)), None),
                Err(panic) => (Err(panicked(panic)), None),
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

/// Runs the samples `indices` of `plan` (a few consecutive ones): those that keep no time
/// series, in runs of the same simulation, through `stickslip_dynamics::simulate_batch`
/// (which puts those that share a factor in SIMD lanes), the others one by one. Every
/// outcome is the one [`run_sample`] gives, bit for bit, but its wall time, which is the
/// batch's shared out.
pub fn run_samples(plan: &Plan, indices: &[u64]) -> Vec<Outcome> {
    let start = Instant::now();
    let mut out: Vec<Option<Outcome>> = indices.iter().map(|_| None).collect();
    // A run of samples with one simulation: their positions in `indices` and values,
    // and their models.
    let mut slots: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut models: Vec<stickslip_dynamics::Model> = Vec::new();
    let mut simulation: Option<stickslip_dynamics::Simulation> = None;
    let run_group = |slots: &mut Vec<(usize, Vec<f64>)>,
                     models: &mut Vec<stickslip_dynamics::Model>,
                     sim: &stickslip_dynamics::Simulation,
                     out: &mut [Option<Outcome>]| {
        let runs = std::panic::catch_unwind(|| simulate_batch(models, sim, Options::default(), lane_width()));
        let share = start.elapsed().as_secs_f64() / indices.len() as f64;
        let outcomes: Vec<(usize, Outcome)> = match runs {
            Ok(runs) => slots
                .drain(..)
                .zip(runs)
                .map(|((k, values), run)| {
                    let (grid_point, replicate) = plan.split(indices[k]);
                    let result = run.map(|run| run.metrics).map_err(SampleError::Simulation);
                    let outcome = Outcome {
                        sample: indices[k],
                        grid_point,
                        replicate,
                        values,
                        result,
                        wall_time_s: share,
                        timeseries: None,
                    };
                    (k, outcome)
                })
                .collect(),
            // A panic is a bug: run each alone to find the sample it belongs to.
            Err(_) => slots.drain(..).map(|(k, _)| (k, run_sample(plan, indices[k]))).collect(),
        };
        for (k, outcome) in outcomes {
            out[k] = Some(outcome);
        }
        models.clear();
    };
    for (k, &index) in indices.iter().enumerate() {
        let values = plan.values(index);
        match plan.model_for(&values) {
            Ok((model, sim)) if plan.timeseries.binary_search(&index).is_err() => {
                if let Some(previous) = simulation.as_ref().filter(|s| **s != sim) {
                    run_group(&mut slots, &mut models, previous, &mut out);
                }
                simulation = Some(sim);
                slots.push((k, values));
                models.push(model);
            }
            _ => out[k] = Some(run_sample(plan, index)),
        }
    }
    if let Some(sim) = &simulation {
        run_group(&mut slots, &mut models, sim, &mut out);
    }
    out.into_iter().map(|o| o.expect("every sample ran")).collect()
}

/// The threads of a pool built with 0 threads, as rayon counts them: RAYON_NUM_THREADS
/// if it is set, else one per core.
pub fn default_threads() -> usize {
    rayon::current_num_threads()
}

/// A pool of `threads` threads (0: one per core) for a study's samples.
pub(crate) fn pool(threads: usize) -> Result<rayon::ThreadPool, StudyError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| StudyError::Threads { threads, message: e.to_string() })
}

/// Runs `todo` of `plan` on `pool`, sending each outcome to `sink` and calling
/// `progress` after each. No sample starts once a failed sample has stopped the run
/// (with `fail_fast`), the writer has hung up (the journal could not be written) or
/// `cancel` is set: returns whether the run stopped early.
pub(crate) fn run_on_pool(
    pool: &rayon::ThreadPool,
    plan: &Plan,
    todo: &crate::todo::Todo,
    fail_fast: bool,
    cancel: Option<&AtomicBool>,
    sink: SyncSender<Outcome>,
    progress: &(dyn Fn() + Sync),
) -> bool {
    let stop = AtomicBool::new(false);
    // An Err ends the parallel loop as soon as it can (try_for_each short-circuits), so
    // a stop does not walk the rest of a range of 2^40 samples.
    // Samples go in batches of the lane width: consecutive ones, which share a factor
    // when they differ only in loads and bit (the replicates of a grid point).
    let width = lane_width() as u64;
    let batch = |sink: &mut SyncSender<Outcome>, indices: &[u64]| -> Result<(), ()> {
        if stop.load(Ordering::Relaxed) || cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            stop.store(true, Ordering::Relaxed);
            return Err(());
        }
        for outcome in run_samples(plan, indices) {
            if fail_fast && !outcome.ok() {
                stop.store(true, Ordering::Relaxed);
            }
            progress();
            // The writer hangs up only when it cannot write: stop at once, not after
            // every remaining sample has been computed and thrown away.
            if sink.send(outcome).is_err() {
                stop.store(true, Ordering::Relaxed);
            }
        }
        Ok(())
    };
    let _ = pool.install(|| match todo {
        crate::todo::Todo::List(list) => {
            list.par_chunks(width as usize).try_for_each_with(sink, |s, indices| batch(s, indices))
        }
        crate::todo::Todo::Range { end, shard, done, .. } => (0..end.div_ceil(width))
            .into_par_iter()
            .map(|c| {
                (c * width..((c + 1) * width).min(*end))
                    .filter(|&i| plan.in_shard(*shard, i) && !done.contains(&i))
                    .collect::<Vec<u64>>()
            })
            .filter(|indices| !indices.is_empty())
            .try_for_each_with(sink, |s, indices| batch(s, &indices)),
    });
    stop.into_inner()
}
