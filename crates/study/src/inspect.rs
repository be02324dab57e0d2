//! `inspect`: a description of a finished study's tables: the shape of each, the summary
//! per grid point (stick-slip probability, median period and peak torque), the boundary
//! or the calibration where the study has one, and how the results were made; as plain
//! text, or (`inspect --json`) as one JSON object of the same rows.

use polars::prelude::{AnyValue, DataFrame};
use serde_json::{Value, json};

use crate::columns::{self, stat};
use crate::design::Plan;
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

/// A cell as JSON: numbers as numbers (a non-finite one, and a missing cell, as null).
fn value(df: &DataFrame, name: &str, row: usize) -> Value {
    match df.column(name).ok().and_then(|c| c.get(row).ok()) {
        None | Some(AnyValue::Null) => Value::Null,
        Some(AnyValue::Boolean(b)) => json!(b),
        Some(AnyValue::Float64(x)) => serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number),
        Some(AnyValue::Float32(x)) => {
            serde_json::Number::from_f64(f64::from(x)).map_or(Value::Null, Value::Number)
        }
        Some(AnyValue::String(s)) => json!(s),
        Some(AnyValue::StringOwned(s)) => json!(s.as_str()),
        Some(v) => match v.extract::<i64>() {
            Some(i) => json!(i),
            None => json!(v.to_string()),
        },
    }
}

/// A section of the description: a table's rows, in the columns `header` names.
struct Section {
    /// The section's name in `inspect --json`.
    key: &'static str,
    /// The line above the section in `inspect`'s text.
    title: String,
    header: Vec<String>,
    rows: Vec<usize>,
    table: DataFrame,
}

impl Section {
    fn text(&self) -> String {
        let mut out = format!("\n{}{}\n", self.title, self.header.join("\t"));
        for &row in &self.rows {
            let cells: Vec<String> = self.header.iter().map(|h| cell(&self.table, h, row)).collect();
            out += &format!("{}\n", cells.join("\t"));
        }
        out
    }

    fn json(&self) -> Value {
        let rows: Vec<Value> = self
            .rows
            .iter()
            .map(|&row| {
                let cells: serde_json::Map<String, Value> =
                    self.header.iter().map(|h| (h.clone(), value(&self.table, h, row))).collect();
                Value::Object(cells)
            })
            .collect();
        Value::Array(rows)
    }
}

/// Each final table's name, file, rows and columns, then each time series'.
fn shapes(results: &ResultsDir) -> Result<Vec<(String, std::path::PathBuf, usize, usize)>, StudyError> {
    let mut out = Vec::new();
    for table in Table::ALL.into_iter().filter(|t| results.has(*t)) {
        let df = results.read(table)?;
        out.push((format!("{}.parquet", table.stem()), results.table_path(table), df.height(), df.width()));
    }
    // Only the series a run writes; a file of the user's is not ours to read.
    for (i, file) in results.series() {
        let df = read_parquet(&file)?;
        out.push((format!("timeseries/sample-{i}.parquet"), file, df.height(), df.width()));
    }
    Ok(out)
}

/// The sections of a study of samples: the summary per grid point, and a boundary
/// study's critical value per grid point of its own grid.
fn sample_sections(results: &ResultsDir, plan: &Plan) -> Result<Vec<Section>, StudyError> {
    let summary = results.read(Table::Summary)?;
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
    let rows = (0..summary.height()).collect();
    let mut sections = vec![Section { key: "summary", title: String::new(), header, rows, table: summary }];
    if results.has(Table::BoundarySummary) {
        let critical = results.read(Table::BoundarySummary)?;
        let own = plan.own_grid().len();
        let mut header: Vec<String> = vec![columns::GRID_POINT.to_string()];
        header.extend(plan.grid[..own].iter().map(|(p, _)| p.path.clone()));
        header.push(columns::REPLICATES.to_string());
        let on_axis = plan.on_boundary_axis(columns::CRITICAL);
        header.extend(["n", "p05", "p50", "p95"].map(|s| stat(&on_axis, s)));
        header.extend(
            [
                columns::MULTIPLE_TRANSITIONS,
                columns::ALWAYS_STICK_SLIP,
                columns::NEVER_STICK_SLIP,
                columns::STICK_SLIP_ABOVE,
                columns::UNCONVERGED,
                columns::SUSPECTED_WINDOWS,
            ]
            .map(String::from),
        );
        let title =
            format!("the boundary (critical {}):\n", plan.study.boundary.as_ref().map_or("", |b| &b.axis));
        let rows = (0..critical.height()).collect();
        sections.push(Section { key: "boundary", title, header, rows, table: critical });
    }
    Ok(sections)
}

/// The sections of a calibration: calibration.parquet's generations, models and
/// parameters.
fn calibration_sections(results: &ResultsDir) -> Result<Vec<Section>, StudyError> {
    let summary = results.read(Table::Calibration)?;
    let kind =
        crate::tables::runs_strings(&summary, columns::KIND).map_err(StudyError::table(results.path()))?;
    let sections: [(&str, &'static str, &[&str]); 3] = [
        ("generation", "generations", &["generation", "tolerance", "acceptance_rate", "runs", "ess", "note"]),
        ("model", "models", &["generation", "model", "prior_probability", "probability"]),
        (
            "parameter",
            "parameters",
            &["model", "parameter", "prior_p05", "prior_p95", "mean", "sd", "p05", "p50", "p95", "ess"],
        ),
    ];
    Ok(sections
        .into_iter()
        .map(|(which, key, header)| Section {
            key,
            title: String::new(),
            header: header.iter().map(|h| h.to_string()).collect(),
            rows: (0..summary.height()).filter(|&r| kind[r].as_deref() == Some(which)).collect(),
            table: summary.clone(),
        })
        .collect())
}

fn sections(results: &ResultsDir, plan: &Plan) -> Result<Vec<Section>, StudyError> {
    match plan.calibration {
        Some(_) => calibration_sections(results),
        None => sample_sections(results, plan),
    }
}

/// Describes the finished study in `results`.
pub fn describe(results: &ResultsDir) -> Result<String, StudyError> {
    let plan = results.plan()?;
    // A calibration has no summary table; its four tables are always there.
    let mut out = String::new();
    for (name, _, rows, width) in shapes(results)? {
        out += &format!("{name}: {rows} rows x {width} columns\n");
    }
    for section in sections(results, &plan)? {
        out += &section.text();
    }
    if let Some(text) = results.study_json().ok().as_ref().and_then(crate::provenance::describe) {
        out += &format!("\n{text}");
    }
    Ok(out)
}

/// `inspect --json`: the description as one object: the study's name and kind, each
/// table's file, rows and columns, the rows of each section (`summary` and `boundary`,
/// or a calibration's `generations`, `models` and `parameters`) by column name, and
/// study.json's identity and provenance.
pub fn describe_json(results: &ResultsDir) -> Result<Value, StudyError> {
    let plan = results.plan()?;
    let tables: Vec<Value> = shapes(results)?
        .into_iter()
        .map(|(name, file, rows, width)| {
            json!({ "name": name, "file": file.display().to_string(), "rows": rows, "columns": width })
        })
        .collect();
    let kind = if plan.calibration.is_some() {
        "calibration"
    } else if plan.boundary.is_some() {
        "boundary"
    } else {
        "samples"
    };
    let study = results.study_json().unwrap_or(Value::Null);
    let mut out = json!({
        "study": plan.study.name,
        "kind": kind,
        "dir": results.path().display().to_string(),
        "tables": tables,
        "identity": study.get("identity").cloned().unwrap_or(Value::Null),
        "provenance": study.get("provenance").cloned().unwrap_or(Value::Null),
    });
    for section in sections(results, &plan)? {
        out[section.key] = section.json();
    }
    Ok(out)
}
