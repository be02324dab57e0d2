//! The tables of docs/study.md section 2, built and written with polars: runs.parquet
//! and timeseries/sample-<i>.parquet (summary.parquet is built in `summary`). Every file
//! is written to a temporary name and renamed into place, so a reader never sees a
//! half-written table.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use polars::prelude::*;
use stickslip_dynamics::TimeSeries;

use crate::columns;
use crate::error::StudyError;
use crate::params::{ColumnValues, Param};

/// A column named `name` of `values`.
pub(crate) fn column<T>(name: &str, values: Vec<T>) -> Column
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

/// The column of a varied parameter: String for a choice field (its names), Boolean for
/// a boolean field (given as 0 or 1), Int64 for an integer field, Float64 otherwise.
pub fn param_column(param: &Param, values: Vec<f64>) -> Column {
    match param.column_values(values) {
        ColumnValues::Names(names) => column(&param.path, names),
        ColumnValues::Booleans(truths) => column(&param.path, truths),
        ColumnValues::Integers(whole) => column(&param.path, whole),
        ColumnValues::Numbers(numbers) => column(&param.path, numbers),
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

/// failure with its reason.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Tally {
    pub rows: u64,
    pub failed: u64,
    pub first_failure: Option<(u64, String)>,
}

impl Tally {
    /// The tally of runs.parquet's rows (sorted by sample).
    pub(crate) fn of(runs: &DataFrame) -> PolarsResult<Tally> {
        let sample = read_indices(runs, columns::SAMPLE)?;
        let status = runs_strings(runs, columns::STATUS)?;
        let error = runs_strings(runs, columns::ERROR)?;
        let failed: Vec<usize> =
            (0..status.len()).filter(|&i| status[i].as_deref() != Some(columns::OK)).collect();
        Ok(Tally {
            rows: status.len() as u64,
            failed: failed.len() as u64,
            first_failure: failed.first().map(|&i| (sample[i], error[i].clone().unwrap_or_default())),
        })
    }
}

/// The time series of sample `sample` as a table: `sample`, then the columns of
/// [`columns::SERIES`].
pub fn timeseries_frame(ts: &TimeSeries, sample: u64) -> PolarsResult<DataFrame> {
    // First the sample, so that the files of a study read together are one table.
    let mut columns = vec![index_column(columns::SAMPLE, std::iter::repeat_n(sample, ts.len()))];
    columns.extend(columns::SERIES.iter().map(|c| match (c.get)(ts) {
        Some(values) => column(c.name, values.to_vec()),
        None => column(c.name, ts.stuck.clone()),
    }));
    DataFrame::new(ts.len(), columns)
}

/// Writes to `path` through a temporary file renamed into place: `write` fills it.
pub(crate) fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<(), StudyError>,
) -> Result<(), StudyError> {
    let (file, tmp) = temporary(path, "")?;
    let mut out = BufWriter::new(file);
    write(&mut out)?;
    out.flush().map_err(StudyError::io(&tmp))?;
    out.get_ref().sync_all().map_err(StudyError::io(&tmp))?;
    drop(out);
    std::fs::rename(&tmp, path).map_err(StudyError::io(path))
}

/// The end of every temporary file's name: `<name>.<pid>-<k>.stickslip-tmp<suffix>`.
const TEMPORARY: &str = ".stickslip-tmp";

/// A new temporary file beside `path`, for it (`suffix` ends its name, `.png` for a
/// writer that goes by the extension): a name no file has, created exclusively, so that
/// no file, a user's included, is ever overwritten by one (issue 28).
pub fn temporary(path: &Path, suffix: &str) -> Result<(File, std::path::PathBuf), StudyError> {
    static COUNT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let name = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    loop {
        let k = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = path.with_file_name(format!("{name}.{}-{k}{TEMPORARY}{suffix}", std::process::id()));
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(file) => return Ok((file, tmp)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(StudyError::io(&tmp)(e)),
        }
    }
}

/// Whether `name` is a temporary file of ours for the file `of` (a kill's leftover).
pub fn is_temporary_of(name: &str, of: impl Fn(&str) -> bool) -> bool {
    let Some(at) = name.find(TEMPORARY) else { return false };
    let Some((target, tag)) = name[..at].rsplit_once('.') else { return false };
    let ours = tag.split_once('-').is_some_and(|(pid, k)| {
        !pid.is_empty() && !k.is_empty() && pid.chars().chain(k.chars()).all(|c| c.is_ascii_digit())
    });
    ours && of(target)
}

/// Removes the temporary files of ours in `dir` for files that `of` accepts.
pub(crate) fn remove_temporaries(dir: &Path, of: impl Fn(&str) -> bool) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            if is_temporary_of(&e.file_name().to_string_lossy(), &of) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Writes `text` to `path` atomically (through a temporary file renamed into place).
pub fn write_text(path: &Path, text: &str) -> Result<(), StudyError> {
    write_atomically(path, |out| out.write_all(text.as_bytes()).map_err(StudyError::io(path)))
}

/// Writes `value` to `path` as pretty JSON with a final newline, atomically.
pub(crate) fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), StudyError> {
    let text = serde_json::to_string_pretty(value).expect("our JSON serialises");
    write_text(path, &format!("{text}\n"))
}

/// Writes a table as Parquet (zstd), atomically, in the form every reader opens. The
/// file is encoded in memory and then written, so that a failed write (a full disk)
/// is reported with the system's own error: polars' writer can turn it into a Thrift
/// transport error, depending on where in the file it falls.
pub fn write_parquet(df: &mut DataFrame, path: &Path) -> Result<(), StudyError> {
    let bytes = parquet_bytes(df, path)?;
    write_bytes(&bytes, path)
}

/// The Parquet file of `df` (to be written to `path`), in memory.
pub(crate) fn parquet_bytes(df: &mut DataFrame, path: &Path) -> Result<Vec<u8>, StudyError> {
    let mut bytes = Vec::new();
    write_compatible(df, &mut bytes).map_err(StudyError::table(path))?;
    Ok(bytes)
}

/// Pays, once, what the first Parquet file of a process costs beyond its own bytes:
/// polars' shared buffer of zeroes (8 MiB, written page by page when the first column
/// of nulls is encoded: about 5 ms of page faults on the virtual machines we measure
/// on) and its encoder's first allocations. The journal's writer calls it as it starts,
/// beside the samples, so that a short study does not wait for it after its last
/// sample (a boundary study of several rounds, or a process that runs several studies,
/// warms up in its first). What it encodes is thrown away; it cannot fail a study.
pub(crate) fn warm_up() {
    static WARM: std::sync::Once = std::sync::Once::new();
    WARM.call_once(|| {
        let _ = warm_up_bytes();
    });
}

/// The file the warm-up encodes: one row of one column of nulls.
fn warm_up_bytes() -> Result<Vec<u8>, StudyError> {
    let nulls: Vec<Option<f64>> = vec![None];
    let mut df =
        DataFrame::new(1, vec![column("warm-up", nulls)]).map_err(StudyError::table(Path::new("warm-up")))?;
    parquet_bytes(&mut df, Path::new("warm-up"))
}

/// Writes `bytes` to `path` atomically.
pub(crate) fn write_bytes(bytes: &[u8], path: &Path) -> Result<(), StudyError> {
    write_atomically(path, |out| out.write_all(bytes).map_err(StudyError::io(path)))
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

/// Refuses a table file whose name ends in neither .parquet nor .csv.
pub fn check_table_format(path: &Path) -> Result<(), StudyError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("parquet" | "csv") => Ok(()),
        _ => Err(StudyError::TableFormat(path.to_path_buf())),
    }
}

/// Writes a table as Parquet or CSV, by the file's extension.
pub fn write_table(df: &mut DataFrame, path: &Path) -> Result<(), StudyError> {
    check_table_format(path)?;
    match path.extension().and_then(|e| e.to_str()) {
        Some("csv") => write_csv(df, path),
        _ => write_parquet(df, path),
    }
}

/// Writes the time series of sample `sample` as Parquet or CSV, by the file's extension.
pub fn write_timeseries(ts: &TimeSeries, sample: u64, path: &Path) -> Result<(), StudyError> {
    let mut df = timeseries_frame(ts, sample).map_err(StudyError::table(path))?;
    write_table(&mut df, path)
}

/// The rows of `df` where `keep` is true.
pub(crate) fn keep_rows(df: &DataFrame, keep: &[bool]) -> PolarsResult<DataFrame> {
    df.filter(&BooleanChunked::from_slice("keep".into(), keep))
}

/// The rows of `runs` whose sample is below `end` (a boundary study's scan).
pub(crate) fn rows_below(runs: &DataFrame, end: u64) -> PolarsResult<DataFrame> {
    let sample = read_indices(runs, columns::SAMPLE)?;
    let mask: BooleanChunked = sample.iter().map(|&s| s < end).collect();
    runs.filter(&mask)
}

/// Reads the Parquet tables `paths` (of one schema) stacked in order, sorted by sample.
pub(crate) fn read_stacked(paths: &[std::path::PathBuf], what: &Path) -> Result<DataFrame, StudyError> {
    let mut all: Option<DataFrame> = None;
    for path in paths {
        let df = read_parquet(path)?;
        match all.as_mut() {
            None => all = Some(df),
            Some(acc) => {
                acc.vstack_mut(&df).map_err(StudyError::table(path))?;
            }
        }
    }
    let all = all.unwrap_or_default();
    all.sort([columns::SAMPLE], SortMultipleOptions::default()).map_err(StudyError::table(what))
}

/// The rows of a Parquet file, from its footer.
pub(crate) fn parquet_rows(path: &Path) -> Result<u64, StudyError> {
    let file = File::open(path).map_err(StudyError::io(path))?;
    Ok(ParquetReader::new(file).num_rows().map_err(StudyError::table(path))? as u64)
}

/// Reads the columns `names` of a Parquet table.
pub(crate) fn read_parquet_columns(path: &Path, names: &[&str]) -> Result<DataFrame, StudyError> {
    let file = File::open(path).map_err(StudyError::io(path))?;
    ParquetReader::new(file)
        .with_columns(Some(names.iter().map(|n| n.to_string()).collect()))
        .finish()
        .map_err(StudyError::table(path))
}

/// Reads a Parquet table.
pub fn read_parquet(path: &Path) -> Result<DataFrame, StudyError> {
    let file = File::open(path).map_err(StudyError::io(path))?;
    ParquetReader::new(file).finish().map_err(StudyError::table(path))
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
    /// The rows `rows` of the table, in that order.
    pub fn subset(&self, rows: &[usize]) -> Columns {
        let pick = |v: &Values| match v {
            Values::Numbers(x) => Values::Numbers(rows.iter().map(|&r| x[r]).collect()),
            Values::Strings(x) => Values::Strings(rows.iter().map(|&r| x[r].clone()).collect()),
            Values::Booleans(x) => Values::Booleans(rows.iter().map(|&r| x[r]).collect()),
        };
        Columns {
            names: self.names.clone(),
            columns: self.columns.iter().map(|(k, v)| (k.clone(), pick(v))).collect(),
            rows: rows.len(),
        }
    }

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

    /// The warm-up encodes a column of nulls (what touches polars' buffer of zeroes),
    /// and the file reads back as that.
    #[test]
    fn the_warm_up_encodes_a_column_of_nulls() {
        let bytes = warm_up_bytes().unwrap();
        let df = ParquetReader::new(std::io::Cursor::new(bytes)).finish().unwrap();
        assert_eq!(df.shape(), (1, 1));
        assert_eq!(df.column("warm-up").unwrap().null_count(), 1);
    }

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
