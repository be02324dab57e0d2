//! # stickslip-study
//!
//! A study is one JSON file (docs/study.md): a base model, the simulation settings, which
//! parameters to vary (a grid, a random design, or both crossed) and what to write.
//! [`Plan::new`] checks the whole file and expands it; [`execute`] runs every sample on
//! a pool of threads and writes runs.parquet, summary.parquet, study.json and the
//! requested time series with polars.
//!
//! Reproducibility: a sample's values depend only on the study file and the sample's
//! index. Monte Carlo replicate r draws from its own stream (Xoshiro256++ seeded from
//! the seed and r through SplitMix64), the Latin hypercube is drawn once from the seed,
//! and Sobol' points are computed from the index. So the tables are identical, bit for
//! bit, whatever the thread count.
//!
//! Every design draws points in the unit cube and maps them through the distributions'
//! quantile functions, which makes truncation exact and Latin-hypercube and Sobol'
//! stratification carry over to the parameters.

#![warn(missing_docs)]

pub mod design;
pub mod dist;
pub mod error;
pub mod execution;
pub mod identity;
mod keys;
pub mod merge;
pub mod params;
pub mod provenance;
pub mod runner;
pub mod sensitivity;
pub mod sobol;
pub mod spec;
pub mod summary;
pub mod tables;

use std::path::{Path, PathBuf};

pub use design::Plan;
pub use error::StudyError;
pub use execution::{Report, RunConfig, Start, execute, prepare, results_dir};
pub use identity::Shard;
pub use runner::{Outcome, run_sample, run_samples};
pub use spec::Study;

/// Reads a study file. Also accepts a `study.json` written by a run (the study is
/// taken from its `study` field), so that a result can be rerun exactly.
pub fn load(path: &Path) -> Result<Study, StudyError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        StudyError::invalid(path.display().to_string(), format!("cannot read the study file: {e}"))
    })?;
    if let Ok(serde_json::Value::Object(map)) = serde_json::from_str::<serde_json::Value>(&text)
        && let (Some(_), Some(inner)) = (map.get("engine_version"), map.get("study"))
    {
        return Study::from_json(&inner.to_string());
    }
    Study::from_json(&text)
}

/// The JSON Schema of the study file, generated from the same types that parse it.
pub fn schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(Study)).expect("the schema serialises")
}

/// Where a study writes: `out` if given, else `output.dir`, else `results/<name>/`.
pub fn output_dir(study: &Study, out: Option<&Path>) -> PathBuf {
    match (out, &study.output.dir) {
        (Some(dir), _) => dir.to_path_buf(),
        (None, Some(dir)) => PathBuf::from(dir),
        (None, None) => Path::new("results").join(&study.name),
    }
}

/// The resolved study as written to study.json: every default filled in, the engine
/// version and the counts.
pub fn resolved(plan: &Plan, out_dir: &Path) -> serde_json::Value {
    let mut study = plan.study.clone();
    study.output.dir = Some(out_dir.display().to_string());
    serde_json::json!({
        "engine_version": stickslip_dynamics::VERSION,
        "samples": plan.samples(),
        "grid_points": plan.grid_points,
        "replicates": plan.replicates,
        "steps_per_sample": plan.steps_per_sample(),
        "study": study,
    })
}

/// Writes the final tables of `outcomes` (every sample of `plan`) into `out_dir`, as a
/// finished run does.
pub fn write_tables(plan: &Plan, outcomes: &[Outcome], out_dir: &Path) -> Result<(), StudyError> {
    let path = out_dir.join("runs.parquet");
    let runs = tables::runs_frame(plan, outcomes).map_err(StudyError::table(&path))?;
    execution::finish(plan, runs, out_dir, &identity::Identity::of(plan, None), None).map(|_| ())
}
