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

/// runs.parquet: one row per sample, with the parameters, every metric, status, error
/// and wall time.
pub fn runs_frame(plan: &Plan, outcomes: &[Outcome]) -> PolarsResult<DataFrame> {
    let mut columns = vec![
        column("sample", outcomes.iter().map(|o| o.sample).collect::<Vec<u64>>()),
        column("grid_point", outcomes.iter().map(|o| o.grid_point).collect::<Vec<u64>>()),
        column("replicate", outcomes.iter().map(|o| o.replicate).collect::<Vec<u64>>()),
    ];
    // A sensitivity study says where each run sits in Saltelli's design.
    if let Some(saltelli) = plan.random.as_ref().and_then(|r| r.saltelli.as_ref()) {
        let at: Vec<_> = outcomes.iter().map(|o| saltelli.position(o.replicate)).collect();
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
        columns.push(column("design_row", at.iter().map(|(_, r)| *r).collect::<Vec<u64>>()));
    }
    for (j, param) in plan.params().iter().enumerate() {
        columns.push(param_column(param, outcomes.iter().map(|o| o.values[j]).collect()));
    }
    let regime: Vec<&str> =
        outcomes.iter().map(|o| o.result.as_ref().map_or("failed", |m| m.regime.as_str())).collect();
    columns.push(column("regime", regime));
    columns.push(column("stick_slip_period_s", metric(outcomes, |m| m.stick_slip_period_s)));
    columns.push(column("stick_slip_cycles", metric(outcomes, |m| Some(m.stick_slip_cycles))));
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

/// Writes a table as Parquet (zstd), atomically.
pub fn write_parquet(df: &mut DataFrame, path: &Path) -> Result<(), StudyError> {
    write_atomically(path, |out| {
        ParquetWriter::new(out).finish(df).map(|_| ()).map_err(StudyError::table(path))
    })
}

/// Writes a time series as CSV with a header row, atomically.
pub fn write_timeseries_csv(ts: &TimeSeries, path: &Path) -> Result<(), StudyError> {
    write_atomically(path, |out| {
        let mut line = |text: String| writeln!(out, "{text}").map_err(StudyError::io(path));
        line("t_s,table_angle_rad,bit_angle_rad,bit_speed_rpm,bit_torque_nm,surface_torque_nm,wob_n,bit_axial_displacement_m,stuck".into())?;
        for i in 0..ts.len() {
            line(format!(
                "{},{},{},{},{},{},{},{},{}",
                ts.t_s[i],
                ts.table_angle_rad[i],
                ts.bit_angle_rad[i],
                ts.bit_speed_rpm[i],
                ts.bit_torque_nm[i],
                ts.surface_torque_nm[i],
                ts.wob_n[i],
                ts.bit_axial_displacement_m[i],
                ts.stuck[i]
            ))?;
        }
        Ok(())
    })
}

/// Writes a time series as Parquet or CSV, by the file's extension.
pub fn write_timeseries(ts: &TimeSeries, path: &Path) -> Result<(), StudyError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("parquet") => {
            let mut df = timeseries_frame(ts).map_err(StudyError::table(path))?;
            write_parquet(&mut df, path)
        }
        Some("csv") => write_timeseries_csv(ts, path),
        _ => Err(StudyError::invalid(
            "--out",
            format!("{}: the file must end in .parquet or .csv", path.display()),
        )),
    }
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
    let series = dir.join("timeseries");
    if let Ok(entries) = std::fs::read_dir(&series) {
        let mut names: Vec<String> =
            entries.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        for name in names {
            let df = read_parquet(&series.join(&name))?;
            out += &format!("timeseries/{name}: {} rows x {} columns\n", df.height(), df.width());
        }
    }
    let skip = ["grid_point", "samples", "failed", "stick_slip_probability"];
    let grid: Vec<String> = summary
        .get_column_names()
        .iter()
        .map(|c| c.to_string())
        .take_while(|c| !c.starts_with("stick_slip_period_s"))
        .filter(|c| !skip.contains(&c.as_str()))
        .collect();
    let shown = [
        "samples",
        "failed",
        "stick_slip_probability",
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
