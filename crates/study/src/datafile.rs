//! Tables of numbers a user brings (an imported design): a CSV file with a header line,
//! or a Parquet file, read into named columns of finite numbers. A bad file is refused
//! with the row and column named: rows count from 0 in file order (the header is not a
//! row), as the replicates they become do.

use std::path::Path;

use crate::tables::{Values, read_columns};

/// Named columns of finite numbers, read row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct Numbers {
    /// Column names, in file order.
    pub columns: Vec<String>,
    /// The values, one row per line of the file, one value per column.
    pub rows: Vec<Vec<f64>>,
}

/// Reads `path` (shown in messages as `shown`): by its extension, `.csv` or `.parquet`.
pub fn read(path: &Path, shown: &str) -> Result<Numbers, String> {
    read_only(path, shown, &|_| true)
}

/// Reads the columns of `path` that `keep` names (in file order), leaving the others
/// unread, whatever they hold (a series the engine wrote has a boolean `stuck`).
pub fn read_only(path: &Path, shown: &str, keep: &dyn Fn(&str) -> bool) -> Result<Numbers, String> {
    let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let numbers = match extension.as_deref() {
        Some("csv") => {
            let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read `{shown}`: {e}"))?;
            csv(&text, keep)
        }
        Some("parquet") => parquet(path, keep),
        _ => return Err(format!("`{shown}` is neither a .csv nor a .parquet file")),
    }
    .map_err(|e| format!("`{shown}`: {e}"))?;
    if numbers.rows.is_empty() {
        return Err(format!("`{shown}` has no rows"));
    }
    Ok(numbers)
}

fn header(names: Vec<String>) -> Result<Vec<String>, String> {
    for (i, name) in names.iter().enumerate() {
        if name.is_empty() {
            return Err(format!("column {i} has no name"));
        }
        if names[..i].contains(name) {
            return Err(format!("column `{name}` is given twice"));
        }
    }
    Ok(names)
}

fn number(text: &str, row: usize, column: &str) -> Result<f64, String> {
    let text = text.trim();
    if text.is_empty() {
        return Err(format!("row {row}, column `{column}`: the value is missing"));
    }
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(format!("row {row}, column `{column}`: `{text}` is not a finite number")),
        Err(_) => Err(format!("row {row}, column `{column}`: `{text}` is not a number")),
    }
}

/// Comma-separated values: a header line of names (optionally in double quotes), then
/// one line of numbers per row. Blank lines are skipped.
fn csv(text: &str, keep: &dyn Fn(&str) -> bool) -> Result<Numbers, String> {
    let unquote = |s: &str| {
        let s = s.trim();
        s.strip_prefix('"').and_then(|s| s.strip_suffix('"')).unwrap_or(s).to_string()
    };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((_, first)) = lines.next() else {
        return Err("the file is empty: give a header line of parameter paths".to_string());
    };
    let all = header(first.trim_start_matches('\u{feff}').split(',').map(unquote).collect())?;
    let kept: Vec<bool> = all.iter().map(|c| keep(c)).collect();
    let columns: Vec<String> = all.iter().zip(&kept).filter(|(_, k)| **k).map(|(c, _)| c.clone()).collect();
    let mut rows = Vec::new();
    for (line, text) in lines {
        let row = rows.len();
        let cells: Vec<&str> = text.split(',').collect();
        if cells.len() != all.len() {
            return Err(format!(
                "row {row} (line {}) has {} values for the header's {} columns",
                line + 1,
                cells.len(),
                all.len()
            ));
        }
        rows.push(
            cells
                .iter()
                .zip(&all)
                .zip(&kept)
                .filter(|(_, k)| **k)
                .map(|((cell, name), _)| number(&unquote(cell), row, name))
                .collect::<Result<Vec<f64>, String>>()?,
        );
    }
    Ok(Numbers { columns, rows })
}

fn parquet(path: &Path, keep: &dyn Fn(&str) -> bool) -> Result<Numbers, String> {
    let table = read_columns(path).map_err(|e| {
        format!(
            "cannot be read as a table of numbers ({e}); give its columns as 32- or 64-bit integers or floats"
        )
    })?;
    let columns: Vec<String> = header(table.names.clone())?.into_iter().filter(|c| keep(c)).collect();
    let mut by_column = Vec::new();
    for name in &columns {
        match &table.columns[name] {
            Values::Numbers(v) => {
                if let Some(row) = v.iter().position(|x| !x.is_finite()) {
                    let what =
                        if v[row].is_nan() { "the value is missing (null or NaN)" } else { "not finite" };
                    return Err(format!("row {row}, column `{name}`: {what}"));
                }
                by_column.push(v.clone());
            }
            _ => return Err(format!("column `{name}` does not hold numbers")),
        }
    }
    let rows = (0..table.rows).map(|r| by_column.iter().map(|c| c[r]).collect()).collect();
    Ok(Numbers { columns, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_is_read_and_bad_cells_are_named() {
        let all = |_: &str| true;
        let n = csv("\"bit.friction\", wob.amplitude_n\n0.4,1000\n\n0.5, 2e3\n", &all).unwrap();
        assert_eq!(n.columns, ["bit.friction", "wob.amplitude_n"]);
        assert_eq!(n.rows, vec![vec![0.4, 1000.0], vec![0.5, 2000.0]]);
        let e = |t: &str| csv(t, &all).unwrap_err();
        let only_b = csv("a,b\nx,1\n", &|c: &str| c == "b").unwrap();
        assert_eq!((only_b.columns, only_b.rows), (vec!["b".to_string()], vec![vec![1.0]]));
        assert_eq!(e("a,b\n1,2\n3,x\n"), "row 1, column `b`: `x` is not a number");
        assert_eq!(e("a,b\n1,2\n3\n"), "row 1 (line 3) has 1 values for the header's 2 columns");
        assert_eq!(e("a,b\n1,\n"), "row 0, column `b`: the value is missing");
        assert_eq!(e("a,b\nnan,1\n"), "row 0, column `a`: `nan` is not a finite number");
        assert_eq!(e("a,a\n1,2\n"), "column `a` is given twice");
        assert!(e("").starts_with("the file is empty"));
    }
}
