//! The log a calibration is fitted to (docs/study.md, "Calibration on a log"): `t_s` and observed
//! channels, read from a CSV or Parquet file, checked, and its summary statistics; the
//! same statistics of a simulated series taken at the log's own times.

use std::path::Path;

use stickslip_dynamics::TimeSeries;

use crate::columns;
use crate::error::StudyError;
use crate::spec::{Import, ImportedTable, Study};
use crate::words::nearest;

/// The series columns a log may hold, besides `t_s`.
pub(crate) const CHANNELS: [&str; 6] = [
    columns::SURFACE_TORQUE,
    columns::BIT_SPEED,
    columns::BIT_TORQUE,
    columns::WOB,
    columns::DRIVE_SPEED,
    columns::DRIVE_TORQUE,
];

/// The summary statistics of a channel, in order: the suffixes of their columns.
pub(crate) const STATISTICS: [&str; 8] = ["mean", "sd", "p05", "p25", "p50", "p75", "p95", "period_s"];

/// A checked log: the times after `skip_s` and the observed channels there.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Log {
    /// Times of the window's rows, s.
    pub t_s: Vec<f64>,
    /// The observed channels, in `observed` order, at those times.
    pub channels: Vec<(String, Vec<f64>)>,
    /// The last time of the log, s: where every run ends.
    pub end_s: f64,
}

/// Reads the file of `calibration.data`, if it is a path, relative to `dir` (the study
/// file's directory): only `t_s` and the observed columns are kept, into the study, so
/// that the study (and its identity) carries the data.
pub fn read_data(study: &mut Study, dir: &Path) -> Result<(), StudyError> {
    let Some(c) = study.calibration.as_mut() else { return Ok(()) };
    let Import::File(file) = &c.data else { return Ok(()) };
    let observed = c.observed.clone();
    let keep = |name: &str| name == columns::T || observed.iter().any(|o| o == name);
    let numbers = crate::datafile::read_only(&dir.join(file), file, &keep)
        .map_err(|e| StudyError::invalid("calibration.data", e))?;
    c.data = Import::Table(ImportedTable {
        file: Some(file.clone()),
        columns: numbers.columns,
        rows: numbers.rows,
        choices: Default::default(),
    });
    Ok(())
}

/// Checks the log of `table` for `observed` channels and cuts it to the window after
/// `skip_s`: `t_s` strictly increasing, from 0 or later, without gaps (no interval
/// above 1.5 times the median one); every observed channel a known series column of
/// the table.
pub(crate) fn check(table: &ImportedTable, observed: &[String], skip_s: f64) -> Result<Log, StudyError> {
    let at = "calibration.data";
    let shown = table.file.as_deref().unwrap_or("the log");
    let find = |name: &str| table.columns.iter().position(|c| c == name);
    let Some(t_col) = find(columns::T) else {
        return Err(StudyError::invalid(at, format!("{shown} has no `t_s` column (the time, s)")));
    };
    if observed.is_empty() {
        return Err(StudyError::invalid("calibration.observed", "name at least one column of the log"));
    }
    let mut picked = Vec::new();
    for (i, name) in observed.iter().enumerate() {
        let here = format!("calibration.observed.{i}");
        if !CHANNELS.contains(&name.as_str()) {
            let hint = nearest(name, CHANNELS).map(|n| format!(" (did you mean `{n}`?)")).unwrap_or_default();
            return Err(StudyError::invalid(
                here,
                format!("`{name}` is not a series column a log may hold{hint}: {}", CHANNELS.join(", ")),
            ));
        }
        if observed[..i].contains(name) {
            return Err(StudyError::invalid(here, format!("`{name}` is listed twice")));
        }
        let Some(col) = find(name) else {
            return Err(StudyError::invalid(here, format!("{shown} has no column `{name}`")));
        };
        picked.push((name.clone(), col));
    }
    let t: Vec<f64> = table.rows.iter().map(|r| r[t_col]).collect();
    if t.len() < 3 {
        return Err(StudyError::invalid(at, format!("{shown} has {} rows: give at least 3", t.len())));
    }
    if t[0] < 0.0 {
        return Err(StudyError::invalid(
            at,
            format!("row 0 of {shown}: t_s = {} is before the start from rest (t = 0)", t[0]),
        ));
    }
    for row in 1..t.len() {
        if t[row] <= t[row - 1] {
            return Err(StudyError::invalid(
                at,
                format!(
                    "row {row} of {shown}: t_s = {} does not come after the row before's {} (times must increase)",
                    t[row],
                    t[row - 1]
                ),
            ));
        }
    }
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let typical = steps[steps.len() / 2];
    for row in 1..t.len() {
        if t[row] - t[row - 1] > 1.5 * typical {
            return Err(StudyError::invalid(
                at,
                format!(
                    "rows {} to {row} of {shown}: a gap of {} s from t_s = {} (the log's interval is {typical} s): \
                     give a log without gaps",
                    row - 1,
                    t[row] - t[row - 1],
                    t[row - 1]
                ),
            ));
        }
    }
    let end_s = *t.last().expect("rows checked");
    let first = t.iter().position(|&x| x > skip_s).unwrap_or(t.len());
    if t.len() - first < 10 {
        return Err(StudyError::invalid(
            "simulation.skip_s",
            format!(
                "leaves {} rows of {shown} after {skip_s} s (it ends at {end_s} s): the statistics need at least 10",
                t.len() - first
            ),
        ));
    }
    let channels = picked
        .into_iter()
        .map(|(name, col)| (name, table.rows[first..].iter().map(|r| r[col]).collect()))
        .collect();
    Ok(Log { t_s: t[first..].to_vec(), channels, end_s })
}

impl Log {
    /// The statistics of the log itself, channel after channel.
    pub fn statistics(&self) -> Vec<f64> {
        self.channels.iter().flat_map(|(_, x)| statistics(&self.t_s, x)).collect()
    }

    /// A simulated series at the log's times (linear interpolation between steps),
    /// channel by channel, with `noise(channel, row)` added.
    pub fn sampled(&self, series: &TimeSeries, noise: &mut dyn FnMut(usize, usize) -> f64) -> Vec<Vec<f64>> {
        let columns: Vec<&[f64]> = self
            .channels
            .iter()
            .map(|(name, _)| {
                let column = columns::SERIES.iter().find(|c| c.name == name).expect("a checked channel");
                (column.get)(series).expect("channels are numeric")
            })
            .collect();
        let times = &series.t_s;
        let mut out: Vec<Vec<f64>> = vec![Vec::with_capacity(self.t_s.len()); columns.len()];
        let mut i = 0usize;
        for (row, &t) in self.t_s.iter().enumerate() {
            while i + 2 < times.len() && times[i + 1] < t {
                i += 1;
            }
            let (t0, t1) = (times[i], times[(i + 1).min(times.len() - 1)]);
            let f = if t1 > t0 { ((t - t0) / (t1 - t0)).clamp(0.0, 1.0) } else { 0.0 };
            for (c, column) in columns.iter().enumerate() {
                let (a, b) = (column[i], column[(i + 1).min(column.len() - 1)]);
                out[c].push(a + f * (b - a) + noise(c, row));
            }
        }
        out
    }

    /// The statistics of channels sampled at the log's times.
    pub fn statistics_of(&self, sampled: &[Vec<f64>]) -> Vec<f64> {
        sampled.iter().flat_map(|x| statistics(&self.t_s, x)).collect()
    }
}

/// A channel's summary statistics over its window ([`STATISTICS`]): mean, standard
/// deviation, the 5, 25, 50, 75 and 95% quantiles (linear between order statistics),
/// and the dominant period: the mean time between upward crossings of the mean, with a
/// hysteresis of half the standard deviation so that noise does not cross it (the
/// window's length when it is crossed fewer than twice).
pub(crate) fn statistics(t: &[f64], x: &[f64]) -> [f64; 8] {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    let mut sorted = x.to_vec();
    sorted.sort_by(f64::total_cmp);
    let q = |p: f64| crate::dist::quantile(&sorted, p).expect("a window has rows");
    let span = t[t.len() - 1] - t[0];
    let (low, high) = (mean - 0.5 * sd, mean + 0.5 * sd);
    let mut below = x[0] < low;
    let mut crossings = Vec::new();
    for (&ti, &xi) in t.iter().zip(x) {
        if below && xi > high {
            crossings.push(ti);
            below = false;
        } else if !below && xi < low {
            below = true;
        }
    }
    let period = if sd > 0.0 && crossings.len() >= 2 {
        (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
    } else {
        span
    };
    [mean, sd, q(0.05), q(0.25), q(0.5), q(0.75), q(0.95), period]
}

/// The column of statistic `s` of channel `channel` (`surface_torque_nm_p95`).
pub(crate) fn statistic_column(channel: &str, s: &str) -> String {
    format!("{channel}_{s}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(rows: Vec<Vec<f64>>) -> ImportedTable {
        ImportedTable {
            file: Some("log.csv".into()),
            columns: vec!["t_s".into(), "surface_torque_nm".into()],
            rows,
            choices: Default::default(),
        }
    }

    #[test]
    fn a_sine_has_its_period_mean_and_spread() {
        let t: Vec<f64> = (0..3200).map(|i| i as f64 * 0.005).collect();
        let x: Vec<f64> =
            t.iter().map(|t| 10.0 + 2.0 * (2.0 * std::f64::consts::PI * t / 1.6).sin()).collect();
        let s = statistics(&t, &x);
        assert!((s[0] - 10.0).abs() < 1e-2 && (s[1] - 2.0f64.sqrt()).abs() < 1e-2, "{s:?}");
        assert!((s[7] - 1.6).abs() < 1e-2, "period {}", s[7]);
        assert!((s[4] - 10.0).abs() < 0.05);
        let flat = statistics(&t, &vec![3.0; t.len()]);
        assert_eq!((flat[1], flat[7]), (0.0, t[t.len() - 1]));
    }

    #[test]
    fn bad_logs_are_refused_with_the_row_named() {
        let observed = ["surface_torque_nm".to_string()];
        let good: Vec<Vec<f64>> = (0..40).map(|i| vec![i as f64 * 0.1, 1.0]).collect();
        let log = check(&table(good.clone()), &observed, 1.0).unwrap();
        assert_eq!(log.t_s.len(), 29);
        assert!((log.end_s - 3.9).abs() < 1e-12);
        let e = |rows: Vec<Vec<f64>>, skip: f64| match check(&table(rows), &observed, skip) {
            Err(StudyError::Invalid { path, message }) => format!("{path}: {message}"),
            other => panic!("{other:?}"),
        };
        let mut back = good.clone();
        back[7][0] = 0.5;
        assert!(
            e(back, 1.0).contains("row 7 of log.csv: t_s = 0.5 does not come after"),
            "{}",
            e(good.clone(), 9.0)
        );
        let mut gap = good.clone();
        gap.remove(20);
        assert!(e(gap, 1.0).contains("rows 19 to 20 of log.csv: a gap of"));
        assert!(e(good.clone(), 3.5).starts_with("simulation.skip_s: leaves 4 rows"));
        let typo = ["surface_torque".to_string()];
        let m = match check(&table(good), &typo, 0.0) {
            Err(e) => e.to_string(),
            Ok(_) => panic!(),
        };
        assert!(m.contains("did you mean `surface_torque_nm`"), "{m}");
    }
}
