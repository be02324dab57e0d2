//! `stickslip export`: a finished study's tables as CSV.

use std::path::Path;

use polars::prelude::DataFrame;

use crate::error::StudyError;
use crate::results::{ResultsDir, Table};
use crate::tables::{read_parquet, write_csv};

/// Writes every table of the finished study in `results` as CSV into `out`: runs.csv,
/// summary.csv, sensitivity.csv where there is one, and timeseries/sample-<i>.csv.
/// Only files of those names are written. Returns them.
pub fn export_csv(results: &ResultsDir, out: &Path) -> Result<Vec<std::path::PathBuf>, StudyError> {
    let mut written = Vec::new();
    let mut export = |mut df: DataFrame, to: std::path::PathBuf| -> Result<(), StudyError> {
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent).map_err(StudyError::io(parent))?;
        }
        write_csv(&mut df, &to)?;
        written.push(to);
        Ok(())
    };
    for table in Table::ALL {
        if table.always() || results.has(table) {
            export(results.read(table)?, out.join(format!("{}.csv", table.stem())))?;
        }
    }
    for (i, file) in results.series() {
        export(read_parquet(&file)?, out.join("timeseries").join(format!("sample-{i}.csv")))?;
    }
    Ok(written)
}
