//! The final tables of a complete set of runs, computed from them: the summary (with
//! the numerical error bars' columns and convergence.parquet when the study asks for
//! them), the Sobol' indices of a sensitivity study and a boundary study's two tables.
//! `run` and `merge` end in [`finish`], which hands the tables to the results directory
//! to commit; `stickslip converge` adds error bars to finished results ([`converge`]).
//! The results directory only writes what it is handed.

use std::path::Path;

use polars::prelude::DataFrame;

use crate::convergence::Refinement;
use crate::design::Plan;
use crate::error::StudyError;
use crate::identity::Identity;
use crate::results::{ResultsDir, Table};
use crate::spec::Convergence;

/// Computes the final tables of the complete `runs` and commits them in `results`:
/// runs.parquet, and but for a shard (`merge` makes the rest) convergence.parquet with
/// `refinement`, summary.parquet, sensitivity.parquet and the boundary's tables; then
/// study.json with the identity and provenance. Returns the summary's warnings for the
/// reader.
pub(crate) fn finish(
    results: &ResultsDir,
    plan: &Plan,
    mut runs: DataFrame,
    identity: &Identity,
    provenance: Option<serde_json::Value>,
    refinement: Option<&Refinement>,
) -> Result<Vec<String>, StudyError> {
    let (mut analyses, warnings) = match identity.shard {
        Some(_) => (Vec::new(), Vec::new()),
        None => analyses(results, plan, &runs, refinement)?,
    };
    let mut tables = vec![(Table::Runs, &mut runs)];
    tables.extend(analyses.iter_mut().map(|(table, df)| (*table, df)));
    results.write_final(plan, tables, identity, provenance)?;
    Ok(warnings)
}

/// Tables computed from the runs, in the order they are written.
type Analyses = Vec<(Table, DataFrame)>;

/// The tables computed from a whole study's `runs`, in the order they are written, and
/// the summary's warnings.
fn analyses(
    results: &ResultsDir,
    plan: &Plan,
    runs: &DataFrame,
    refinement: Option<&Refinement>,
) -> Result<(Analyses, Vec<String>), StudyError> {
    let path = |table: Table| results.table_path(table);
    let mut tables = Vec::new();
    let (summary, mut warnings) = summary(&path(Table::Summary), plan, runs)?;
    let summary = match refinement {
        None => summary,
        Some(r) => {
            let (summary, table, said) = converged(&path(Table::Convergence), summary, r, plan)?;
            warnings.extend(said);
            tables.push((Table::Convergence, table));
            summary
        }
    };
    tables.push((Table::Summary, summary));
    let sensitivity = crate::sensitivity::sensitivity_frame(plan, runs)
        .map_err(StudyError::table(&path(Table::Sensitivity)))?;
    tables.extend(sensitivity.map(|df| (Table::Sensitivity, df)));
    if let Some(b) = &plan.boundary {
        let (found, summary) =
            crate::boundary::frames(plan, b, runs).map_err(StudyError::table(&path(Table::Boundary)))?;
        tables.extend([(Table::Boundary, found), (Table::BoundarySummary, summary)]);
    }
    Ok((tables, warnings))
}

/// summary.parquet's frame (written to `path`) and its warnings: a boundary study's is
/// its scan's (the grid with the boundary axis), a sensitivity study's that of its
/// independent rows.
fn summary(path: &Path, plan: &Plan, runs: &DataFrame) -> Result<(DataFrame, Vec<String>), StudyError> {
    let rows = crate::frames::summarised_rows(plan, runs).map_err(StudyError::table(path))?;
    crate::summary::summary_frame(plan, &rows).map_err(StudyError::table(path))
}

/// The summary with the discretisation error columns of `refinement`, convergence.parquet's
/// frame (written to `path`) and their warnings.
fn converged(
    path: &Path,
    mut summary: DataFrame,
    refinement: &Refinement,
    plan: &Plan,
) -> Result<(DataFrame, DataFrame, Vec<String>), StudyError> {
    let (table, said) =
        crate::convergence::tables(&mut summary, refinement, plan).map_err(StudyError::table(path))?;
    Ok((summary, table, said))
}

/// Adds numerical error bars to the finished results in `dir` (`stickslip converge`):
/// reruns the samples `c` chooses at its refinements on `threads` threads, holding the
/// directory's lock, and writes convergence.parquet and the summary with its
/// `<metric>_discretisation_error` columns. The runs, the study and its identity are
/// left as they are. Returns the warnings.
pub fn converge(dir: &Path, c: &Convergence, threads: usize) -> Result<Vec<String>, StudyError> {
    let (results, identity) = ResultsDir::open_locked(dir)?;
    if identity.shard.is_some() {
        return Err(StudyError::invalid(
            "converge",
            "this is one shard's directory: converge the merged study",
        ));
    }
    let plan = results.plan()?;
    c.check(&plan.study, plan.replicates)?;
    let refinement = crate::convergence::refine(&plan, c, &crate::runner::pool(threads)?);
    // A summary converged before has its columns replaced by the new ones.
    let summary = results.read(Table::Summary)?;
    let (mut summary, mut table, warnings) =
        converged(&results.table_path(Table::Convergence), summary, &refinement, &plan)?;
    crate::tables::write_parquet(&mut table, &results.table_path(Table::Convergence))?;
    crate::tables::write_parquet(&mut summary, &results.table_path(Table::Summary))?;
    Ok(warnings)
}

/// The warnings of the finished study's numerical error bars in `results` (none without
/// convergence.parquet).
pub fn discretisation_warnings(results: &ResultsDir, plan: &Plan) -> Result<Vec<String>, StudyError> {
    if !results.has(Table::Convergence) {
        return Ok(Vec::new());
    }
    let (summary, convergence) = (results.read(Table::Summary)?, results.read(Table::Convergence)?);
    crate::convergence::warnings(&summary, &convergence, plan)
        .map_err(StudyError::table(&results.table_path(Table::Convergence)))
}
