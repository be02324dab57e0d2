//! # stickslip-study
//!
//! A study is one JSON file (STUDY.md): a base model, the simulation settings, which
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
pub mod params;
pub mod runner;
pub mod sobol;
pub mod spec;
pub mod tables;

use std::path::{Path, PathBuf};
use std::time::Instant;

pub use design::Plan;
pub use error::StudyError;
pub use runner::{Outcome, run_sample, run_samples};
pub use spec::Study;

/// Reads a study file. Also accepts a `study.json` written by a run (the study is
/// taken from its `study` field), so that a result can be rerun exactly.
pub fn load(path: &Path) -> Result<Study, StudyError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        StudyError::invalid(path.display().to_string(), format!("cannot read the study file: {e}"))
    })?;
    if let Ok(serde_json::Value::Object(map)) = serde_json::from_str::<serde_json::Value>(&text) {
        if let (Some(_), Some(inner)) = (map.get("engine_version"), map.get("study")) {
            return Study::from_json(&inner.to_string());
        }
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

/// What a finished study reports.
#[derive(Clone, Debug)]
pub struct Report {
    /// Samples run.
    pub samples: u64,
    /// Samples that failed.
    pub failed: u64,
    /// The first failed sample and its reason.
    pub first_failure: Option<(u64, String)>,
    /// Where the tables are.
    pub out_dir: PathBuf,
    /// Wall time of the samples, s.
    pub wall_time_s: f64,
    /// Wall time spent writing the tables (runs, summary, study.json, time series), s.
    pub write_time_s: f64,
}

/// Makes the output directory and checks that it can be written, before any work.
pub fn prepare_output(dir: &Path) -> Result<(), StudyError> {
    let refuse = |e: std::io::Error| {
        StudyError::invalid("output.dir", format!("cannot write to {}: {e}", dir.display()))
    };
    std::fs::create_dir_all(dir).map_err(refuse)?;
    let probe = dir.join(".stickslip-write-probe");
    std::fs::write(&probe, b"").map_err(refuse)?;
    std::fs::remove_file(&probe).map_err(refuse)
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

fn table_error(path: &Path) -> impl Fn(polars::error::PolarsError) -> StudyError + '_ {
    move |source| StudyError::Table { path: path.display().to_string(), source }
}

/// Writes the tables of a finished study into `out_dir`.
pub fn write_tables(plan: &Plan, outcomes: &[Outcome], out_dir: &Path) -> Result<(), StudyError> {
    let runs_path = out_dir.join("runs.parquet");
    let mut runs = tables::runs_frame(plan, outcomes).map_err(table_error(&runs_path))?;
    let summary_path = out_dir.join("summary.parquet");
    let mut summary = tables::summary_frame(plan, &runs).map_err(table_error(&summary_path))?;
    tables::write_parquet(&mut runs, &runs_path)?;
    tables::write_parquet(&mut summary, &summary_path)?;
    let study_path = out_dir.join("study.json");
    let text = serde_json::to_string_pretty(&resolved(plan, out_dir)).expect("the study serialises");
    tables::write_atomically(&study_path, |out| {
        use std::io::Write;
        writeln!(out, "{text}")
            .map_err(|source| StudyError::Io { path: study_path.display().to_string(), source })
    })?;
    let with_series: Vec<&Outcome> = outcomes.iter().filter(|o| o.timeseries.is_some()).collect();
    if !with_series.is_empty() {
        let dir = out_dir.join("timeseries");
        std::fs::create_dir_all(&dir)
            .map_err(|source| StudyError::Io { path: dir.display().to_string(), source })?;
        for o in with_series {
            let ts = o.timeseries.as_ref().expect("filtered on it");
            tables::write_timeseries(ts, &dir.join(format!("sample-{}.parquet", o.sample)))?;
        }
    }
    Ok(())
}

/// Runs every sample of `plan` on `threads` threads (0: all cores), calling `progress`
/// after each, and writes the tables into `out_dir` (which [`prepare_output`] checked).
/// Fails with [`StudyError::AllFailed`] when every sample failed (the tables are
/// written all the same).
pub fn execute(
    plan: &Plan,
    out_dir: &Path,
    threads: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<Report, StudyError> {
    let start = Instant::now();
    let indices: Vec<u64> = (0..plan.samples()).collect();
    let outcomes = run_samples(plan, &indices, threads, progress)?;
    let wall_time_s = start.elapsed().as_secs_f64();
    let written = Instant::now();
    write_tables(plan, &outcomes, out_dir)?;
    let write_time_s = written.elapsed().as_secs_f64();
    let failures: Vec<&Outcome> = outcomes.iter().filter(|o| !o.ok()).collect();
    let first_failure =
        failures.first().map(|o| (o.sample, o.result.as_ref().err().cloned().unwrap_or_default()));
    if failures.len() == outcomes.len() {
        if let Some((sample, reason)) = first_failure {
            return Err(StudyError::AllFailed { count: outcomes.len() as u64, sample, reason });
        }
    }
    Ok(Report {
        samples: plan.samples(),
        failed: failures.len() as u64,
        first_failure,
        out_dir: out_dir.to_path_buf(),
        wall_time_s,
        write_time_s,
    })
}
