//! The tables of a study's samples, built from its plan: the design (`stickslip
//! design`), runs.parquet's rows, and the rows a summary describes. The file formats
//! and columns they use are `tables`' and `columns`'.

use std::path::Path;

use polars::prelude::*;

use crate::columns::{self, Kind};
use crate::design::Plan;
use crate::error::StudyError;
use crate::runner::Outcome;
use crate::saltelli::Block;
use crate::tables::{column, index_column, param_column, rows_below, runs_strings, write_table};

/// The columns that say which sample a row is: `sample`, `grid_point`, `replicate`,
/// for a sensitivity study `design_block`, `design_column` and `design_row`, then one
/// column per varied parameter (`values[k]` are sample k's, in [`Plan::params`] order).
fn sample_columns(plan: &Plan, samples: &[u64], values: &[&[f64]]) -> Vec<Column> {
    let split: Vec<(u64, u64)> = samples.iter().map(|&i| plan.split(i)).collect();
    let mut columns = vec![
        index_column(columns::SAMPLE, samples.iter().copied()),
        index_column(columns::GRID_POINT, split.iter().map(|s| s.0)),
        index_column(columns::REPLICATE, split.iter().map(|s| s.1)),
    ];
    // A boundary study says which stage each run belongs to.
    if plan.boundary.is_some() {
        let stage: Vec<&str> = samples.iter().map(|&i| plan.stage(i).unwrap_or_default()).collect();
        columns.push(column(columns::STAGE, stage));
    }
    // A sensitivity study says where each run sits in Saltelli's design.
    if let Some(saltelli) = plan.random.as_ref().and_then(|r| r.saltelli()) {
        let at: Vec<_> = split.iter().map(|&(_, r)| saltelli.position(r)).collect();
        columns.push(column(columns::DESIGN_BLOCK, at.iter().map(|(b, _)| b.as_str()).collect::<Vec<_>>()));
        columns.push(column(
            columns::DESIGN_COLUMN,
            at.iter()
                .map(|(b, _)| match b {
                    Block::Ab(i) => Some(*i as i64),
                    _ => None,
                })
                .collect::<Vec<Option<i64>>>(),
        ));
        columns.push(index_column(columns::DESIGN_ROW, at.iter().map(|(_, r)| *r)));
    }
    for (j, param) in plan.params().iter().enumerate() {
        columns.push(param_column(param, values.iter().map(|v| v[j]).collect()));
    }
    columns
}

/// The design of a study without running it (`stickslip design`): one row per sample
/// of `samples`, with the columns of [`sample_columns`].
pub fn design_frame(plan: &Plan, samples: &[u64]) -> PolarsResult<DataFrame> {
    let values: Vec<Vec<f64>> = samples.iter().map(|&i| plan.values(i)).collect();
    let refs: Vec<&[f64]> = values.iter().map(Vec::as_slice).collect();
    DataFrame::new(samples.len(), sample_columns(plan, samples, &refs))
}

/// Writes the design of every sample of `plan` ([`design_frame`]) to `out` (.parquet
/// or .csv), or as CSV to stdout.
pub fn write_design(plan: &Plan, out: Option<&Path>) -> Result<(), StudyError> {
    let samples: Vec<u64> = (0..plan.samples()).collect();
    let mut df = design_frame(plan, &samples).map_err(StudyError::table(Path::new("the design")))?;
    match out {
        Some(path) => write_table(&mut df, path),
        None => CsvWriter::new(std::io::stdout().lock())
            .finish(&mut df)
            .map_err(StudyError::table(Path::new("stdout"))),
    }
}

/// runs.parquet: one row per sample, with the parameters, every metric of
/// [`columns::METRICS`], status, error and wall time.
pub fn runs_frame(plan: &Plan, outcomes: &[Outcome]) -> PolarsResult<DataFrame> {
    let samples: Vec<u64> = outcomes.iter().map(|o| o.sample).collect();
    let values: Vec<&[f64]> = outcomes.iter().map(|o| o.values.as_slice()).collect();
    let mut columns = sample_columns(plan, &samples, &values);
    let regime: Vec<&str> =
        outcomes.iter().map(|o| o.result.as_ref().map_or(columns::FAILED, |m| m.regime.as_str())).collect();
    columns.push(column(columns::REGIME, regime));
    for metric in &columns::METRICS {
        let values = outcomes.iter().map(|o| o.result.as_ref().ok().and_then(metric.get));
        columns.push(match metric.kind {
            Kind::Real => column(metric.name, values.collect::<Vec<Option<f64>>>()),
            Kind::Count => {
                column(metric.name, values.map(|v| v.map(|v| v as i64)).collect::<Vec<Option<i64>>>())
            }
            Kind::Flag => {
                column(metric.name, values.map(|v| v.map(|v| v != 0.0)).collect::<Vec<Option<bool>>>())
            }
        });
    }
    let status = outcomes.iter().map(|o| if o.ok() { columns::OK } else { columns::FAILED });
    columns.push(column(columns::STATUS, status.collect::<Vec<_>>()));
    let errors: Vec<Option<String>> =
        outcomes.iter().map(|o| o.result.as_ref().err().map(|e| e.to_string())).collect();
    columns.push(column(columns::ERROR, errors));
    columns.push(column(columns::WALL_TIME, outcomes.iter().map(|o| o.wall_time_s).collect::<Vec<f64>>()));
    DataFrame::new(outcomes.len(), columns)
}

/// What the status column of runs says: the rows, the failed ones, and the first
/// The rows a study's summary describes: every run, but a boundary study's scan runs
/// only (samples below `plan.samples()`), and a sensitivity study's independent rows
/// only (A and B: an AB_i row repeats A's row but for one parameter).
pub(crate) fn summarised_rows(plan: &Plan, runs: &DataFrame) -> PolarsResult<DataFrame> {
    if plan.boundary.is_some() {
        return rows_below(runs, plan.samples());
    }
    if plan.random.as_ref().is_some_and(|r| r.saltelli().is_some()) {
        let block = runs_strings(runs, columns::DESIGN_BLOCK)?;
        let mask: BooleanChunked = block
            .iter()
            .map(|b| [Block::A.as_str(), Block::B.as_str()].contains(&b.as_deref().unwrap_or("")))
            .collect();
        return runs.filter(&mask);
    }
    Ok(runs.clone())
}
