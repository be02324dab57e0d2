//! `inspect`: a plain-text description of a finished study's tables: the shape of each,
//! the summary per grid point (stick-slip probability, median period and peak torque),
//! and how the results were made.

use polars::prelude::{AnyValue, DataFrame};

use crate::columns::{self, stat};
use crate::error::StudyError;
use crate::results::{ResultsDir, Table};
use crate::tables::read_parquet;

fn cell(df: &DataFrame, name: &str, row: usize) -> String {
    match df.column(name).ok().and_then(|c| c.get(row).ok()) {
        Some(AnyValue::Null) | None => "-".into(),
        Some(AnyValue::Float64(x)) => format!("{x:.4}"),
        Some(v) => v.to_string(),
    }
}

/// Describes the finished study in `results`.
pub fn describe(results: &ResultsDir) -> Result<String, StudyError> {
    let plan = results.plan()?;
    if plan.calibration.is_some() {
        return describe_calibration(results);
    }
    let runs = results.read(Table::Runs)?;
    let summary = results.read(Table::Summary)?;
    let mut out = String::new();
    for (table, df) in [(Table::Runs, &runs), (Table::Summary, &summary)] {
        out += &format!("{}.parquet: {} rows x {} columns\n", table.stem(), df.height(), df.width());
    }
    for table in [Table::Sensitivity, Table::Boundary, Table::BoundarySummary] {
        if results.has(table) {
            let df = results.read(table)?;
            out += &format!("{}.parquet: {} rows x {} columns\n", table.stem(), df.height(), df.width());
        }
    }
    // Only the series a run writes; a file of the user's is not ours to read.
    for (i, file) in results.series() {
        let df = read_parquet(&file)?;
        out += &format!("timeseries/sample-{i}.parquet: {} rows x {} columns\n", df.height(), df.width());
    }
    let mut header: Vec<String> = vec![columns::GRID_POINT.to_string()];
    header.extend(plan.grid.iter().map(|(p, _)| p.path.clone()));
    header.extend(
        [
            columns::SAMPLES,
            columns::FAILED_SAMPLES,
            columns::PROBABILITY,
            columns::PROBABILITY_LO,
            columns::PROBABILITY_HI,
        ]
        .map(String::from),
    );
    header.extend([columns::PERIOD, columns::PEAK_SURFACE_TORQUE, columns::SEVERITY].map(|m| stat(m, "p50")));
    out += &format!("\n{}\n", header.join("\t"));
    for row in 0..summary.height() {
        let cells: Vec<String> = header.iter().map(|h| cell(&summary, h, row)).collect();
        out += &format!("{}\n", cells.join("\t"));
    }
    // A boundary study: the critical value per grid point of the study's own grid.
    if results.has(Table::BoundarySummary) {
        let critical = results.read(Table::BoundarySummary)?;
        let own = plan.grid.len().saturating_sub(1);
        let mut header: Vec<String> = vec![columns::GRID_POINT.to_string()];
        header.extend(plan.grid[..own].iter().map(|(p, _)| p.path.clone()));
        header.push(columns::REPLICATES.to_string());
        header.extend(["n", "p05", "p50", "p95"].map(|s| stat(columns::CRITICAL, s)));
        header.extend([columns::MULTIPLE_TRANSITIONS, columns::NEVER_STICK_SLIP].map(String::from));
        out += &format!(
            "\nthe boundary (critical {}):\n{}\n",
            plan.study.boundary.as_ref().map_or("", |b| &b.axis),
            header.join("\t")
        );
        for row in 0..critical.height() {
            let cells: Vec<String> = header.iter().map(|h| cell(&critical, h, row)).collect();
            out += &format!("{}\n", cells.join("\t"));
        }
    }
    if let Some(text) = results.study_json().ok().as_ref().and_then(crate::provenance::describe) {
        out += &format!("\n{text}");
    }
    Ok(out)
}

/// Describes a finished calibration: its tables' shapes, then calibration.parquet's
/// generations, models and parameters.
fn describe_calibration(results: &ResultsDir) -> Result<String, StudyError> {
    let mut out = String::new();
    for table in [Table::Runs, Table::Posterior, Table::Calibration, Table::Predictive] {
        let df = results.read(table)?;
        out += &format!("{}.parquet: {} rows x {} columns\n", table.stem(), df.height(), df.width());
    }
    let summary = results.read(Table::Calibration)?;
    let kind =
        crate::tables::runs_strings(&summary, columns::KIND).map_err(StudyError::table(results.path()))?;
    let sections: [(&str, &[&str]); 3] = [
        ("generation", &["generation", "tolerance", "acceptance_rate", "runs", "ess", "note"]),
        ("model", &["generation", "model", "prior_probability", "probability"]),
        (
            "parameter",
            &["model", "parameter", "prior_p05", "prior_p95", "mean", "sd", "p05", "p50", "p95", "ess"],
        ),
    ];
    for (which, header) in sections {
        out += &format!("\n{}\n", header.join("\t"));
        for row in (0..summary.height()).filter(|&r| kind[r].as_deref() == Some(which)) {
            let cells: Vec<String> = header.iter().map(|h| cell(&summary, h, row)).collect();
            out += &format!("{}\n", cells.join("\t"));
        }
    }
    if let Some(text) = results.study_json().ok().as_ref().and_then(crate::provenance::describe) {
        out += &format!("\n{text}");
    }
    Ok(out)
}
