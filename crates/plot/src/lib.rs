//! # stickslip-plot
//!
//! Figures of a finished study, drawn from its tables with plotters, as PNG and SVG,
//! with an embedded font (DejaVu Sans) so that PNG text works on a machine without
//! system fonts:
//!
//! - `map`: the stick-slip map over table speed (x) and the second grid axis (y),
//!   coloured by stick-slip probability (a study with random samples) or severity (a
//!   pure grid), with the stick-slip boundary as a contour at probability 1/2;
//! - `lines`: stick-slip period, peak surface torque and severity against table speed,
//!   one line per value of the second axis, the p05-p95 band shaded with random samples;
//! - `timeseries-<i>`: bit speed, bit torque, surface torque and WOB against time for
//!   every sample with a time series;
//! - `overlay`: with two to seven time series, all of them in one figure (bit speed,
//!   bit angle, bit torque, surface torque, WOB) over the first 10 s of the metrics
//!   window, one colour per sample, as the paper's Figs 2-5 overlay their cases;
//! - `histograms`: period and peak surface torque of a pure Monte-Carlo study;
//! - `sensitivity`: for a sensitivity study, S1 and ST of each parameter with their
//!   intervals against the grid's first axis, one panel per metric (bars without a grid).
//!
//! With more than two grid axes, the map and the lines average over the others.

#![warn(missing_docs)]

pub mod colormap;
pub mod contour;
pub mod figure;
pub mod hist;
pub mod lines;
pub mod map;
pub mod overlay;
pub mod report;
pub mod sensitivity;
pub mod series;

use std::path::{Path, PathBuf};

use stickslip_study::tables::{Columns, read_columns};
use stickslip_study::{Plan, StudyError};

use crate::figure::{PALETTE, render};

/// The most traces an overlay draws: one per colour of the palette.
const PALETTE_LEN: usize = PALETTE.len();
use crate::hist::Histograms;
use crate::lines::{Line, Lines, Panel};
use crate::map::Map;
use crate::overlay::{OVERLAY_COLUMNS, Overlay, Trace};
pub use crate::report::write_report;
use crate::sensitivity::Sensitivity;
use crate::series::Series;

/// Why figures could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The study's tables could not be read.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// A figure could not be drawn or written.
    #[error("drawing {path}: {message}")]
    Draw {
        /// The figure's file.
        path: String,
        /// plotters' reason.
        message: String,
    },
    /// `--metric` names no column of the summary.
    #[error("--metric: `{name}` is not a column of summary.parquet (allowed: {allowed})")]
    NoSuchMetric {
        /// The name given.
        name: String,
        /// The summary's metric columns.
        allowed: String,
    },
}

/// What to draw.
#[derive(Clone, Debug, Default)]
pub struct PlotOptions {
    /// The summary column that colours the map (a name like `severity` picks
    /// `severity_mean`). Default: stick_slip_probability with random samples, else
    /// severity_mean.
    pub metric: Option<String>,
}

/// Values of `column` at the summary rows where `x` and `y` match, averaged (over the
/// other grid axes), as a matrix `[j][i]` over sorted `ys` and `xs`.
fn matrix(summary: &Columns, x: &str, xs: &[f64], y: Option<(&str, &[f64])>, column: &str) -> Vec<Vec<f64>> {
    let values = summary.numbers(column).unwrap_or_else(|| vec![f64::NAN; summary.rows]);
    let xcol = summary.numbers(x).unwrap_or_default();
    let ycol = y.and_then(|(name, _)| summary.numbers(name));
    let ys: Vec<f64> = y.map_or(vec![0.0], |(_, v)| v.to_vec());
    let mut sum = vec![vec![0.0; xs.len()]; ys.len()];
    let mut count = vec![vec![0u32; xs.len()]; ys.len()];
    for r in 0..summary.rows {
        let i = xs.iter().position(|&v| v == xcol[r]);
        let j = match &ycol {
            Some(col) => ys.iter().position(|&v| v == col[r]),
            None => Some(0),
        };
        if let (Some(i), Some(j)) = (i, j)
            && values[r].is_finite()
        {
            sum[j][i] += values[r];
            count[j][i] += 1;
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, c)| s.iter().zip(c).map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN }).collect())
        .collect()
}

fn sorted(values: &[f64]) -> Vec<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The sensitivity figure from sensitivity.parquet: against grid axis `x` at the first
/// value of every other axis, or bars for a study without a grid.
fn sensitivity_figure(table: &Columns, plan: &Plan, name: &str, x: Option<&str>) -> Sensitivity {
    let metric = table.strings("metric").unwrap_or(&[]);
    let parameter = table.strings("parameter").unwrap_or(&[]);
    let grid_point = table.numbers("grid_point").unwrap_or_default();
    let number = |c: &str| table.numbers(c).unwrap_or_else(|| vec![f64::NAN; table.rows]);
    let columns: Vec<Vec<f64>> =
        ["S1", "S1_lo", "S1_hi", "ST", "ST_lo", "ST_hi"].iter().map(|c| number(c)).collect();
    // The grid points on the x axis: every value of `x`, the other axes at their first.
    let points: Vec<(u64, f64)> = (0..plan.grid_points)
        .filter_map(|g| {
            let values = plan.grid_values(g);
            let mut at = None;
            for ((p, axis), v) in plan.grid.iter().zip(&values) {
                if Some(p.path.as_str()) == x {
                    at = Some(*v);
                } else if *v != axis[0] {
                    return None;
                }
            }
            Some((g, at.unwrap_or(0.0)))
        })
        .collect();
    let mut metrics: Vec<String> = Vec::new();
    let mut params: Vec<String> = Vec::new();
    for r in 0..table.rows {
        if let Some(m) = &metric[r]
            && !metrics.contains(m)
        {
            metrics.push(m.clone());
        }
        if let Some(p) = &parameter[r]
            && !params.contains(p)
        {
            params.push(p.clone());
        }
    }
    let find = |g: u64, m: &str, p: &str| {
        (0..table.rows).find(|&r| {
            grid_point[r] == g as f64 && metric[r].as_deref() == Some(m) && parameter[r].as_deref() == Some(p)
        })
    };
    let panels = metrics
        .iter()
        .map(|m| sensitivity::Panel {
            metric: m.clone(),
            parameters: params
                .iter()
                .map(|p| {
                    let pick = |c: usize| -> Vec<f64> {
                        points
                            .iter()
                            .map(|&(g, _)| find(g, m, p).map_or(f64::NAN, |r| columns[c][r]))
                            .collect()
                    };
                    sensitivity::Parameter {
                        path: p.clone(),
                        s1: sensitivity::Index { mid: pick(0), lo: pick(1), hi: pick(2) },
                        st: sensitivity::Index { mid: pick(3), lo: pick(4), hi: pick(5) },
                    }
                })
                .collect(),
        })
        .collect();
    let others = plan
        .grid
        .iter()
        .filter(|(p, _)| Some(p.path.as_str()) != x)
        .map(|(p, axis)| figure::label_with_value(&p.path, axis[0]));
    let at: Vec<String> = others.collect();
    let confidence = plan.random.as_ref().and_then(|r| r.saltelli.as_ref()).map_or(0.95, |s| s.confidence);
    Sensitivity {
        title: format!(
            "{name}: Sobol' indices S1 (dots) and ST (triangles), {:.0}% bootstrap intervals{}",
            confidence * 100.0,
            if at.is_empty() { String::new() } else { format!(", at {}", at.join(", ")) }
        ),
        x: x.map(|p| (p.to_string(), points.iter().map(|&(_, v)| v).collect())),
        panels,
    }
}

/// Draws every figure of the study in `dir` into `dir/figures/`; returns the files.
pub fn plot_study(dir: &Path, options: &PlotOptions) -> Result<Vec<PathBuf>, PlotError> {
    let study = stickslip_study::load(&dir.join("study.json"))?;
    let plan = Plan::new(study)?;
    let summary = read_columns(&dir.join("summary.parquet"))?;
    let runs = read_columns(&dir.join("runs.parquet"))?;
    let figures = dir.join("figures");
    std::fs::create_dir_all(&figures).map_err(StudyError::io(&figures))?;
    let mut written = Vec::new();
    let random = plan.random.is_some();
    let name = &plan.study.name;

    let axes: Vec<(String, Vec<f64>)> = plan.grid.iter().map(|(p, v)| (p.path.clone(), sorted(v))).collect();
    let xi = axes.iter().position(|(p, _)| p == "table.speed_rpm").unwrap_or(0);
    let x = axes.get(xi);
    let y = axes.iter().enumerate().find(|&(k, _)| k != xi).map(|(_, a)| a);

    if let Some((x_path, xs)) = x {
        if let Some((y_path, ys)) = y {
            let metric = match &options.metric {
                None if random => "stick_slip_probability".to_string(),
                None => "severity_mean".to_string(),
                Some(m) if summary.numbers(m).is_some() => m.clone(),
                Some(m) if summary.numbers(&format!("{m}_mean")).is_some() => format!("{m}_mean"),
                Some(m) => {
                    let allowed = summary
                        .names
                        .iter()
                        .filter(|c| summary.numbers(c).is_some())
                        .cloned()
                        .collect::<Vec<_>>();
                    return Err(PlotError::NoSuchMetric { name: m.clone(), allowed: allowed.join(", ") });
                }
            };
            let map = Map {
                title: format!("{name}: {}", figure::label(&metric)),
                x_path: x_path.clone(),
                y_path: y_path.clone(),
                xs: xs.clone(),
                ys: ys.clone(),
                values: matrix(&summary, x_path, xs, Some((y_path, ys)), &metric),
                probability: matrix(&summary, x_path, xs, Some((y_path, ys)), "stick_slip_probability"),
                metric,
            };
            written.extend(render(&map, &figures.join("map"))?);
        }
        let groups: Vec<(String, Option<(&str, f64)>)> = match y {
            Some((y_path, ys)) => ys
                .iter()
                .map(|&v| (figure::label_with_value(y_path, v), Some((y_path.as_str(), v))))
                .collect(),
            None => vec![(name.clone(), None)],
        };
        let panels = ["stick_slip_period_s", "peak_surface_torque_nm", "severity"]
            .iter()
            .map(|metric| {
                let lines = groups
                    .iter()
                    .map(|(legend, at)| {
                        let pick = |suffix: &str| {
                            let column = format!("{metric}_{suffix}");
                            match at {
                                Some((y_path, v)) => {
                                    let ys = [*v];
                                    matrix(&summary, x_path, xs, Some((y_path, &ys)), &column).remove(0)
                                }
                                None => matrix(&summary, x_path, xs, None, &column).remove(0),
                            }
                        };
                        Line {
                            name: legend.clone(),
                            xs: xs.clone(),
                            mid: pick("p50"),
                            low: pick("p05"),
                            high: pick("p95"),
                        }
                    })
                    .collect();
                Panel { metric: metric.to_string(), lines }
            })
            .collect();
        let title = if random {
            format!("{name}: median and p05-p95 band against {}", figure::label(x_path))
        } else {
            format!("{name}: against {}", figure::label(x_path))
        };
        let lines = Lines { title, x_path: x_path.clone(), panels, bands: random };
        // Lines against a switch (a boolean axis) say nothing the time series do not.
        if !plan.grid[xi].0.boolean {
            written.extend(render(&lines, &figures.join("lines"))?);
        }
    } else {
        let ok: Vec<bool> =
            runs.strings("status").unwrap_or(&[]).iter().map(|s| s.as_deref() == Some("ok")).collect();
        let panel = |column: &str| {
            let values = runs.numbers(column).unwrap_or_default();
            (column.to_string(), values.iter().zip(&ok).filter(|(_, ok)| **ok).map(|(v, _)| *v).collect())
        };
        let hist = Histograms {
            title: format!("{name}: {} samples", runs.rows),
            panels: vec![panel("stick_slip_period_s"), panel("peak_surface_torque_nm")],
        };
        written.extend(render(&hist, &figures.join("histograms"))?);
    }

    let sensitivity_path = dir.join("sensitivity.parquet");
    if sensitivity_path.exists() {
        let figure =
            sensitivity_figure(&read_columns(&sensitivity_path)?, &plan, name, x.map(|(p, _)| p.as_str()));
        written.extend(render(&figure, &figures.join("sensitivity"))?);
    }

    let series_dir = dir.join("timeseries");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&series_dir)
        .map(|d| {
            d.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|e| e == "parquet")).collect()
        })
        .unwrap_or_default();
    files.sort();
    let samples = runs.numbers("sample").unwrap_or_default();
    let mut traces = Vec::new();
    for file in files {
        let Some(index) = file
            .file_stem()
            .and_then(|s| s.to_str())
            .and_then(|s| s.strip_prefix("sample-"))
            .and_then(|s| s.parse::<u64>().ok())
        else {
            continue;
        };
        let ts = read_columns(&file)?;
        let row = samples.iter().position(|&s| s == index as f64);
        let speed = row
            .and_then(|r| runs.numbers("table.speed_rpm").map(|c| c[r]))
            .unwrap_or(plan.study.model.table.speed_rpm);
        let params: Vec<String> = plan
            .params()
            .iter()
            .filter_map(|p| {
                row.and_then(|r| {
                    runs.numbers(&p.path)
                        .map(|c| figure::label_with_value(&p.path, (c[r] * 1e4).round() / 1e4))
                })
            })
            .collect();
        let regime = row
            .and_then(|r| runs.strings("regime").and_then(|c| c[r].clone()))
            .map_or(String::new(), |r| format!(" ({})", r.replace('_', "-")));
        traces.push(Trace {
            name: if params.is_empty() { format!("sample {index}") } else { params.join(", ") },
            t_s: ts.numbers("t_s").unwrap_or_default(),
            values: OVERLAY_COLUMNS.iter().map(|c| ts.numbers(c).unwrap_or_default()).collect(),
        });
        let series = Series {
            title: format!("{name}, sample {index}{regime}"),
            subtitle: if params.is_empty() { "the base model".to_string() } else { params.join(", ") },
            table_speed_rpm: speed,
            t_s: ts.numbers("t_s").unwrap_or_default(),
            panels: ["bit_speed_rpm", "bit_torque_nm", "surface_torque_nm", "wob_n"]
                .iter()
                .map(|c| (c.to_string(), ts.numbers(c).unwrap_or_default()))
                .collect(),
        };
        written.extend(render(&series, &figures.join(format!("timeseries-{index}")))?);
    }
    if (2..=PALETTE_LEN).contains(&traces.len()) {
        // Ten seconds from the start of the metrics window (or the whole run if shorter).
        let sim = &plan.study.simulation;
        let window = (sim.skip_s, (sim.skip_s + 10.0).min(sim.duration_s));
        let overlay = Overlay {
            title: format!(
                "{name}: {} time series overlaid, t = {}-{} s",
                traces.len(),
                figure::tick(window.0, 10.0),
                figure::tick(window.1, 10.0)
            ),
            window,
            panels: OVERLAY_COLUMNS.iter().map(|c| c.to_string()).collect(),
            traces,
        };
        written.extend(render(&overlay, &figures.join("overlay"))?);
    }
    Ok(written)
}
