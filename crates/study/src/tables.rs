//! The tables of docs/study.md section 2, built and written with polars: runs.parquet
//! and timeseries/sample-<i>.parquet (summary.parquet is built in `summary`). Every file
//! is written to a temporary name and renamed into place, so a reader never sees a
//! half-written table.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use polars::prelude::*;
use stickslip_dynamics::TimeSeries;

use crate::design::Plan;
use crate::error::StudyError;
use crate::params::Param;
use crate::runner::Outcome;

fn metric<T>(outcomes: &[Outcome], f: impl Fn(&stickslip_dynamics::Metrics) -> Option<T>) -> Vec<Option<T>> {
    outcomes.iter().map(|o| o.result.as_ref().ok().and_then(&f)).collect()
}

fn column<T>(name: &str, values: Vec<T>) -> Column
where
    Series: NamedFrom<Vec<T>, [T]>,
{
    Series::new(name.into(), values).into()
}

/// A column of counts or indices, written as signed 64-bit integers (Spark reads an
/// unsigned one as decimal(20, 0)).
pub fn index_column(name: &str, values: impl IntoIterator<Item = u64>) -> Column {
    column(name, values.into_iter().map(|v| v as i64).collect::<Vec<i64>>())
}

/// Reads a column of indices or counts (signed or unsigned) as u64, nulls dropped.
pub fn read_indices(df: &DataFrame, name: &str) -> PolarsResult<Vec<u64>> {
    let c = df.column(name)?.cast(&DataType::Int64)?;
    Ok(c.i64()?.iter().flatten().map(|v| v as u64).collect())
}

/// The column of a varied parameter: Boolean for a boolean field (given as 0 or 1),
/// Int64 for an integer field, Float64 otherwise.
pub fn param_column(param: &Param, values: Vec<f64>) -> Column {
    if param.boolean {
        column(&param.path, values.iter().map(|v| *v == 1.0).collect::<Vec<bool>>())
    } else if param.integer {
        column(&param.path, values.iter().map(|v| *v as i64).collect::<Vec<i64>>())
    } else {
        column(&param.path, values)
    }
}

/// A numeric column of runs.parquet as f64 (integers converted), nulls kept.
pub fn runs_numbers(runs: &DataFrame, name: &str) -> PolarsResult<Vec<Option<f64>>> {
    let c = runs.column(name)?.cast(&DataType::Float64)?;
    Ok(c.f64()?.iter().collect())
}

/// A string column of runs.parquet, nulls kept.
pub fn runs_strings(runs: &DataFrame, name: &str) -> PolarsResult<Vec<Option<String>>> {
    Ok(runs.column(name)?.str()?.iter().map(|s| s.map(str::to_string)).collect())
}

/// The columns that say which sample a row is: `sample`, `grid_point`, `replicate`,
/// for a sensitivity study `design_block`, `design_column` and `design_row`, then one
/// column per varied parameter (`values[k]` are sample k's, in [`Plan::params`] order).
fn sample_columns(plan: &Plan, samples: &[u64], values: &[&[f64]]) -> Vec<Column> {
    let split: Vec<(u64, u64)> = samples.iter().map(|&i| plan.split(i)).collect();
    let mut columns = vec![
        index_column("sample", samples.iter().copied()),
        index_column("grid_point", split.iter().map(|s| s.0)),
        index_column("replicate", split.iter().map(|s| s.1)),
    ];
    // A sensitivity study says where each run sits in Saltelli's design.
    if let Some(saltelli) = plan.random.as_ref().and_then(|r| r.saltelli.as_ref()) {
        let at: Vec<_> = split.iter().map(|&(_, r)| saltelli.position(r)).collect();
        columns.push(column("design_block", at.iter().map(|(b, _)| b.as_str()).collect::<Vec<_>>()));
        columns.push(column(
            "design_column",
            at.iter()
                .map(|(b, _)| match b {
                    crate::design::Block::Ab(i) => Some(*i as i64),
                    _ => None,
                })
                .collect::<Vec<Option<i64>>>(),
        ));
        columns.push(index_column("design_row", at.iter().map(|(_, r)| *r)));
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
        Some(path) => write_table(&mut df, path, "--out"),
        None => CsvWriter::new(std::io::stdout().lock())
            .finish(&mut df)
            .map_err(StudyError::table(Path::new("stdout"))),
    }
}

/// runs.parquet: one row per sample, with the parameters, every metric, status, error
/// and wall time.
pub fn runs_frame(plan: &Plan, outcomes: &[Outcome]) -> PolarsResult<DataFrame> {
    let samples: Vec<u64> = outcomes.iter().map(|o| o.sample).collect();
    let values: Vec<&[f64]> = outcomes.iter().map(|o| o.values.as_slice()).collect();
    let mut columns = sample_columns(plan, &samples, &values);
    let regime: Vec<&str> =
        outcomes.iter().map(|o| o.result.as_ref().map_or("failed", |m| m.regime.as_str())).collect();
    columns.push(column("regime", regime));
    columns.push(column("stick_slip_period_s", metric(outcomes, |m| m.stick_slip_period_s)));
    columns.push(column("stick_slip_cycles", metric(outcomes, |m| Some(m.stick_slip_cycles as i64))));
    columns.push(column("stick_fraction", metric(outcomes, |m| Some(m.stick_fraction))));
    columns.push(column("peak_bit_torque_nm", metric(outcomes, |m| Some(m.peak_bit_torque_nm))));
    columns.push(column("peak_surface_torque_nm", metric(outcomes, |m| Some(m.peak_surface_torque_nm))));
    columns.push(column("severity", metric(outcomes, |m| Some(m.severity))));
    columns.push(column("max_bit_speed_rpm", metric(outcomes, |m| Some(m.max_bit_speed_rpm))));
    columns.push(column("min_bit_speed_rpm", metric(outcomes, |m| Some(m.min_bit_speed_rpm))));
    columns.push(column("mean_bit_speed_rpm", metric(outcomes, |m| Some(m.mean_bit_speed_rpm))));
    columns.push(column("peak_wob_n", metric(outcomes, |m| Some(m.peak_wob_n))));
    columns.push(column("min_wob_n", metric(outcomes, |m| Some(m.min_wob_n))));
    columns.push(column("bounce_fraction", metric(outcomes, |m| Some(m.bounce_fraction))));
    columns.push(column("first_slip_s", metric(outcomes, |m| m.first_slip_s)));
    columns.push(column(
        "status",
        outcomes.iter().map(|o| if o.ok() { "ok" } else { "failed" }).collect::<Vec<_>>(),
    ));
    columns.push(column(
        "error",
        outcomes.iter().map(|o| o.result.as_ref().err().map(String::as_str)).collect::<Vec<Option<&str>>>(),
    ));
    columns.push(column("wall_time_s", outcomes.iter().map(|o| o.wall_time_s).collect::<Vec<f64>>()));
    DataFrame::new(outcomes.len(), columns)
}

/// A time series as a table: t_s, table_angle_rad, bit_angle_rad, bit_speed_rpm,
/// bit_torque_nm, surface_torque_nm, wob_n, bit_axial_displacement_m, stuck.
pub fn timeseries_frame(ts: &TimeSeries) -> PolarsResult<DataFrame> {
    DataFrame::new(
        ts.len(),
        vec![
            column("t_s", ts.t_s.clone()),
            column("table_angle_rad", ts.table_angle_rad.clone()),
            column("bit_angle_rad", ts.bit_angle_rad.clone()),
            column("bit_speed_rpm", ts.bit_speed_rpm.clone()),
            column("bit_torque_nm", ts.bit_torque_nm.clone()),
            column("surface_torque_nm", ts.surface_torque_nm.clone()),
            column("wob_n", ts.wob_n.clone()),
            column("bit_axial_displacement_m", ts.bit_axial_displacement_m.clone()),
            column("stuck", ts.stuck.clone()),
        ],
    )
}

/// Writes `bytes` to `path` through a temporary file renamed into place.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<(), StudyError>,
) -> Result<(), StudyError> {
    let tmp =
        path.with_extension(format!("{}.tmp", path.extension().and_then(|e| e.to_str()).unwrap_or("part")));
    let file = File::create(&tmp).map_err(StudyError::io(&tmp))?;
    let mut out = BufWriter::new(file);
    write(&mut out)?;
    out.flush().map_err(StudyError::io(&tmp))?;
    out.get_ref().sync_all().map_err(StudyError::io(&tmp))?;
    drop(out);
    std::fs::rename(&tmp, path).map_err(StudyError::io(path))
}

/// Writes a table as Parquet (zstd), atomically, in the form every reader opens.
pub fn write_parquet(df: &mut DataFrame, path: &Path) -> Result<(), StudyError> {
    write_atomically(path, |out| write_compatible(df, out).map_err(StudyError::table(path)))
}

/// Parquet at polars' oldest compatibility level: strings as large UTF-8, not the
/// string views of polars' own writer (which hard-codes its newest level, and which
/// older Arrow readers refuse); plain encoding, zstd pages, full statistics. The file
/// holds the Arrow schema of that level, so polars reads it back as it was.
fn write_compatible(df: &mut DataFrame, out: impl Write) -> PolarsResult<()> {
    use polars_parquet::write::{
        CompressionOptions, Encoding, FileWriter, RowGroupIterator, StatisticsOptions, Version, WriteOptions,
    };
    df.align_chunks();
    let level = CompatLevel::oldest();
    let schema = df.schema().to_arrow(level);
    let options = WriteOptions {
        statistics: StatisticsOptions::full(),
        version: Version::V1,
        compression: CompressionOptions::Zstd(None),
        data_page_size: None,
    };
    let encodings: Vec<Vec<Encoding>> = schema.iter_values().map(|_| vec![Encoding::Plain]).collect();
    let batches: Vec<_> = df.iter_chunks(level, false).filter(|b| !b.is_empty()).collect();
    let rows: Vec<u64> = batches.iter().map(|b| b.len() as u64).collect();
    let groups = RowGroupIterator::try_new(batches.into_iter().map(Ok), &schema, options, encodings.into())?;
    let mut writer = FileWriter::try_new(out, schema, options)?;
    for (group, n) in groups.zip(rows) {
        writer.write(n, group?)?;
    }
    writer.end(None)?;
    Ok(())
}

/// Writes a table as CSV with a header row (polars' writer: strings quoted where they
/// need it, nulls empty), atomically.
pub fn write_csv(df: &mut DataFrame, path: &Path) -> Result<(), StudyError> {
    write_atomically(path, |out| CsvWriter::new(out).finish(df).map_err(StudyError::table(path)))
}

/// Writes a table as Parquet or CSV, by the file's extension (`flag` names where the
/// path was given, for the error).
pub fn write_table(df: &mut DataFrame, path: &Path, flag: &str) -> Result<(), StudyError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("parquet") => write_parquet(df, path),
        Some("csv") => write_csv(df, path),
        _ => Err(StudyError::invalid(
            flag,
            format!("{}: the file must end in .parquet or .csv", path.display()),
        )),
    }
}

/// Writes a time series as Parquet or CSV, by the file's extension.
pub fn write_timeseries(ts: &TimeSeries, path: &Path) -> Result<(), StudyError> {
    let mut df = timeseries_frame(ts).map_err(StudyError::table(path))?;
    write_table(&mut df, path, "--out")
}

/// Writes every table of the finished study in `dir` as CSV into `out`: runs.csv,
/// summary.csv, sensitivity.csv where there is one, and timeseries/sample-<i>.csv.
/// Only files of those names are written. Returns them.
pub fn export_csv(dir: &Path, out: &Path) -> Result<Vec<std::path::PathBuf>, StudyError> {
    let mut written = Vec::new();
    let mut export = |from: &Path, to: std::path::PathBuf| -> Result<(), StudyError> {
        let mut df = read_parquet(from)?;
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent).map_err(StudyError::io(parent))?;
        }
        write_csv(&mut df, &to)?;
        written.push(to);
        Ok(())
    };
    for name in ["runs", "summary", "sensitivity"] {
        let from = dir.join(format!("{name}.parquet"));
        if from.exists() || name != "sensitivity" {
            export(&from, out.join(format!("{name}.csv")))?;
        }
    }
    let series = dir.join("timeseries");
    let mut files: Vec<std::path::PathBuf> = match std::fs::read_dir(&series) {
        Ok(entries) => entries.flatten().map(|e| e.path()).collect(),
        Err(_) => Vec::new(),
    };
    files.sort();
    for file in files {
        let Some(stem) = file.file_name().and_then(|n| n.to_str()).and_then(|n| n.strip_suffix(".parquet"))
        else {
            continue;
        };
        if stem
            .strip_prefix("sample-")
            .is_some_and(|i| !i.is_empty() && i.chars().all(|c| c.is_ascii_digit()))
        {
            export(&file, out.join("timeseries").join(format!("{stem}.csv")))?;
        }
    }
    Ok(written)
}

/// Reads a Parquet table.
pub fn read_parquet(path: &Path) -> Result<DataFrame, StudyError> {
    let file = File::open(path).map_err(StudyError::io(path))?;
    ParquetReader::new(file).finish().map_err(StudyError::table(path))
}

fn cell(df: &DataFrame, name: &str, row: usize) -> String {
    match df.column(name).ok().and_then(|c| c.get(row).ok()) {
        Some(AnyValue::Null) | None => "-".into(),
        Some(AnyValue::Float64(x)) => format!("{x:.4}"),
        Some(v) => v.to_string(),
    }
}

/// A plain-text description of a finished study's tables: the shape of each, and the
/// summary per grid point (stick-slip probability, median period and peak torque).
pub fn describe(dir: &Path) -> Result<String, StudyError> {
    let runs = read_parquet(&dir.join("runs.parquet"))?;
    let summary = read_parquet(&dir.join("summary.parquet"))?;
    let mut out = String::new();
    for (name, df) in [("runs.parquet", &runs), ("summary.parquet", &summary)] {
        out += &format!("{name}: {} rows x {} columns\n", df.height(), df.width());
    }
    let sensitivity = dir.join("sensitivity.parquet");
    if sensitivity.exists() {
        let df = read_parquet(&sensitivity)?;
        out += &format!("sensitivity.parquet: {} rows x {} columns\n", df.height(), df.width());
    }
    let series = dir.join("timeseries");
    if let Ok(entries) = std::fs::read_dir(&series) {
        // Only the series a run writes; a file of the user's is not ours to read.
        let mut names: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| crate::execution::is_series_file(n) && !n.ends_with(".tmp"))
            .collect();
        names.sort();
        for name in names {
            let df = read_parquet(&series.join(&name))?;
            out += &format!("timeseries/{name}: {} rows x {} columns\n", df.height(), df.width());
        }
    }
    // The grid columns stand between `grid_point` and `samples` (summary.rs).
    let grid: Vec<String> = summary
        .get_column_names()
        .iter()
        .map(|c| c.to_string())
        .skip(1)
        .take_while(|c| c != "samples")
        .collect();
    let shown = [
        "samples",
        "failed",
        "stick_slip_probability",
        "stick_slip_probability_lo",
        "stick_slip_probability_hi",
        "stick_slip_period_s_p50",
        "peak_surface_torque_nm_p50",
        "severity_p50",
    ];
    let header: Vec<&str> =
        std::iter::once("grid_point").chain(grid.iter().map(String::as_str)).chain(shown).collect();
    out += &format!("\n{}\n", header.join("\t"));
    for row in 0..summary.height() {
        let cells: Vec<String> = header.iter().map(|h| cell(&summary, h, row)).collect();
        out += &format!("{}\n", cells.join("\t"));
    }
    let study: Option<serde_json::Value> =
        std::fs::read_to_string(dir.join("study.json")).ok().and_then(|t| serde_json::from_str(&t).ok());
    if let Some(text) = study.as_ref().and_then(crate::provenance::describe) {
        out += &format!("\n{text}");
    }
    Ok(out)
}

/// One column of a table as plain Rust values.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// A numeric column as f64 (nulls as NaN).
    Numbers(Vec<f64>),
    /// A string column.
    Strings(Vec<Option<String>>),
    /// A boolean column (nulls as false).
    Booleans(Vec<bool>),
}

/// A table read into plain columns, for code that should not depend on polars.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Columns {
    /// Column names, in table order.
    pub names: Vec<String>,
    /// The columns, by name.
    pub columns: std::collections::HashMap<String, Values>,
    /// Number of rows.
    pub rows: usize,
}

impl Columns {
    /// A numeric column (booleans as 0 and 1), if there is one by that name.
    pub fn numbers(&self, name: &str) -> Option<Vec<f64>> {
        match self.columns.get(name)? {
            Values::Numbers(v) => Some(v.clone()),
            Values::Booleans(v) => Some(v.iter().map(|&b| f64::from(u8::from(b))).collect()),
            Values::Strings(_) => None,
        }
    }

    /// A string column, if there is one by that name.
    pub fn strings(&self, name: &str) -> Option<&[Option<String>]> {
        match self.columns.get(name)? {
            Values::Strings(v) => Some(v),
            _ => None,
        }
    }
}

/// Reads a Parquet table into plain columns: numbers as f64, strings, booleans.
pub fn read_columns(path: &Path) -> Result<Columns, StudyError> {
    let df = read_parquet(path)?;
    let err = StudyError::table(path);
    let mut out = Columns { rows: df.height(), ..Columns::default() };
    for column in df.columns() {
        let name = column.name().to_string();
        let values = match column.dtype() {
            DataType::String => {
                Values::Strings(column.str().map_err(&err)?.iter().map(|v| v.map(str::to_string)).collect())
            }
            DataType::Boolean => {
                Values::Booleans(column.bool().map_err(&err)?.iter().map(|v| v.unwrap_or(false)).collect())
            }
            _ => {
                let cast = column.cast(&DataType::Float64).map_err(&err)?;
                Values::Numbers(cast.f64().map_err(&err)?.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
            }
        };
        out.names.push(name.clone());
        out.columns.insert(name, values);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 15: the tables are written at polars' oldest compatibility level, so the
    /// Arrow schema in the file has large UTF-8 strings (no string views, which older
    /// readers refuse) and signed 64-bit integers; polars reads the file back as written.
    #[test]
    fn parquet_files_hold_the_oldest_arrow_types() {
        use polars_parquet::arrow::read::{infer_schema, read_metadata};
        let dir = std::env::temp_dir().join(format!("stickslip-compat-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.parquet");
        let mut df = DataFrame::new(
            3,
            vec![
                index_column("sample", [0u64, 1, 2]),
                column("status", vec!["ok", "failed", "ok"]),
                column("error", vec![None, Some("bit.friction: must be >= 0, got -0.1"), None]),
                column("severity", vec![Some(0.5), None, Some(1.5)]),
                column("stuck", vec![true, false, true]),
            ],
        )
        .unwrap();
        write_parquet(&mut df, &path).unwrap();
        // The Arrow schema we write is the oldest level's: large strings, signed integers.
        let oldest = df.schema().to_arrow(CompatLevel::oldest());
        let types: Vec<String> = oldest.iter_values().map(|f| format!("{:?}", f.dtype)).collect();
        assert_eq!(types, ["Int64", "LargeUtf8", "LargeUtf8", "Float64", "Boolean"]);
        // And it is the one in the file (polars' reader turns it into views when it reads,
        // so the raw key is compared).
        let metadata = read_metadata(&mut std::fs::File::open(&path).unwrap()).unwrap();
        let stored = metadata.key_value_metadata().as_ref().unwrap();
        let arrow = stored.iter().find(|kv| kv.key == "ARROW:schema").unwrap();
        assert_eq!(arrow.value, polars_parquet::write::schema_to_metadata_key(&oldest).value);
        let newest =
            polars_parquet::write::schema_to_metadata_key(&df.schema().to_arrow(CompatLevel::newest()));
        assert_ne!(arrow.value, newest.value, "the file holds the string-view schema");
        assert_eq!(infer_schema(&metadata).unwrap().len(), 5);
        assert!(read_parquet(&path).unwrap().equals_missing(&df));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
