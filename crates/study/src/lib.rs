//! # stickslip-study
//!
//! A study is one JSON file (docs/study.md): a base model, the simulation settings, which
//! parameters to vary (a grid, a random design, or both crossed) and what to write.
//! [`Plan::new`] checks the whole file and expands it; [`run`] claims the results
//! directory ([`ResultsDir`]), runs every sample on a pool of threads, journals them and
//! writes runs.parquet, summary.parquet, study.json and the requested time series with
//! polars. docs/architecture.md draws the modules and who owns what.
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

mod abc;
mod boundary;
mod boundary_plan;
mod calibrate;
pub mod calibration;
pub mod columns;
pub mod convergence;
mod copula;
mod datafile;
mod design;
mod dist;
mod drilling_log;
mod error;
mod estimate;
mod export;
mod finish;
mod frames;
mod grid;
mod grow;
mod hash;
mod identity;
mod inspect;
mod journal;
mod keys;
mod lock;
mod merge;
mod overrides;
mod params;
mod parse;
mod posterior;
mod provenance;
mod random;
mod results;
mod rng;
mod run;
mod run_io;
mod runner;
mod saltelli;
mod sensitivity;
mod shard;
mod sobol;
mod spec;
mod summary;
mod tables;
mod todo;
mod words;

pub use boundary_plan::LineCounts;
pub use design::Plan;
pub use error::{Group, Held, MergeError, SampleError, StudyError, safe_in_journal};
pub use estimate::{NS_PER_ELEMENT_STEP, NS_PER_STEP, estimate_s, validation};
pub use export::export_csv;
pub use finish::{converge, discretisation_warnings};
pub use frames::write_design;
pub use grid::MAX_CHECKED_POINTS;
pub use hash::fnv1a;
pub use inspect::{describe, describe_json};
pub use merge::{Merged, merge};
pub use overrides::Override;
pub use params::{Kind, Param};
pub use provenance::{Provenance, describe as describe_provenance};
pub use results::{Mode, ResultsDir, Table, location};
pub use run::{Begin, BoundaryRuns, Progress, Ran, Report, RunConfig, Silent, run};
pub use runner::{Outcome, default_threads, run_sample};
pub use sensitivity::impossible as impossible_indices;
pub use shard::Shard;
pub use spec::{Convergence, Import, Study};
pub use tables::{
    Columns, Values, check_table_format, is_temporary_of, read_columns, temporary, write_text,
    write_timeseries,
};

use std::path::Path;

/// Reads a study file. Also accepts a `study.json` written by a run (the study is
/// taken from its `study` field), so that a result can be rerun exactly.
pub fn load(path: &Path) -> Result<Study, StudyError> {
    load_with(Some(path), &[])
}

/// Reads a study file (`-`: standard input; no path: a study of the default model
/// alone, named `default`) with `overrides` set into it (`--set`), checked as the file is.
pub fn load_with(path: Option<&Path>, overrides: &[Override]) -> Result<Study, StudyError> {
    let text = match path {
        // `-`: the study on standard input (its relative paths from the working directory).
        Some(path) if path == Path::new("-") => std::io::read_to_string(std::io::stdin()).map_err(|e| {
            StudyError::invalid("-", format!("cannot read the study from standard input: {e}"))
        })?,
        Some(path) => std::fs::read_to_string(path).map_err(|e| {
            StudyError::invalid(path.display().to_string(), format!("cannot read the study file: {e}"))
        })?,
        None => r#"{"name": "default"}"#.to_string(),
    };
    let dir = path.and_then(Path::parent).unwrap_or(Path::new(""));
    load_text(&text, dir, overrides)
}

/// Reads a study from its text (a study file's, or a run's study.json), its relative
/// paths (`random.import`, `calibration.data`, ...) taken from `dir`, with `overrides`
/// set into it: how the Python package reads a study given as a dict.
pub fn load_text(text: &str, dir: &Path, overrides: &[Override]) -> Result<Study, StudyError> {
    let text = if overrides.is_empty() { text.to_string() } else { overrides::applied(text, overrides)? };
    if let Some(study) = results::study_of_results(&text) {
        return study;
    }
    let mut study = Study::from_json(&text)?;
    random::read_import(&mut study, dir)?;
    drilling_log::read_data(&mut study, dir)?;
    posterior::read_posterior(&mut study, dir)?;
    Ok(study)
}

/// The JSON Schema of the study file, generated from the same types that parse it.
pub fn schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(Study)).expect("the schema serialises")
}

/// The resolved study as written to study.json: every default filled in, the engine
/// version and the counts, then the identity and provenance. Serialised from the types
/// themselves, so that the grid keeps the order its axes were written in.
#[derive(serde::Serialize)]
pub(crate) struct Resolved {
    pub engine_version: &'static str,
    pub samples: u64,
    pub grid_points: u64,
    pub replicates: u64,
    pub steps_per_sample: u64,
    pub study: Study,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub identity: Option<serde_json::Value>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub provenance: Option<serde_json::Value>,
}

pub(crate) fn resolved(plan: &Plan, out_dir: &Path) -> Resolved {
    let mut study = plan.study.clone();
    study.output.dir = Some(out_dir.display().to_string());
    Resolved {
        engine_version: stickslip_dynamics::VERSION,
        samples: plan.samples(),
        grid_points: plan.grid_points,
        replicates: plan.replicates,
        steps_per_sample: plan.steps_per_sample(),
        study,
        identity: None,
        provenance: None,
    }
}
