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

mod answer;
mod colormap;
mod contour;
mod figure;
mod figures;
mod hist;
mod html;
mod lines;
mod map;
mod overlay;
mod posterior;
mod report;
mod sensitivity;
mod series;

use std::path::{Path, PathBuf};

use stickslip_study::columns::{self as col, axis_index, stat};
use stickslip_study::{Columns, Plan, ResultsDir, StudyError, Table};

use crate::figure::PALETTE;
use crate::figures::FigureDir;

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
    /// A summary column (a name like `severity` picks `severity_mean`) whose map is
    /// drawn as `map-<column>` beside the study's own map (stick_slip_probability with
    /// random samples, else severity_mean).
    pub metric: Option<String>,
}

/// A grid axis of the figures: its parameter and its values in the study's order
/// (summary rows carry the index of their value on it, `<path>_index`).
struct Axis {
    path: String,
    values: Vec<f64>,
    /// A choice field's names (its values are their indices); empty otherwise.
    names: Vec<String>,
    /// Whether the field is a switch (a boolean).
    switch: bool,
}

impl Axis {
    /// The legend or title text of value `v`: "bit law rgd", "WOB amplitude = 7500 N".
    fn label(&self, v: f64) -> String {
        match self.names.get(v as usize) {
            Some(name) if !self.names.is_empty() => figure::label_with_choice(&self.path, name),
            _ => figure::label_with_value(&self.path, v),
        }
    }

    /// The values sorted, and for each sorted position the index in study order.
    fn sorted(&self) -> (Vec<f64>, Vec<usize>) {
        let mut order: Vec<usize> = (0..self.values.len()).collect();
        order.sort_by(|&a, &b| self.values[a].total_cmp(&self.values[b]));
        (order.iter().map(|&i| self.values[i]).collect(), order)
    }
}

/// Values of `column` as a matrix `[j][i]` over the sorted values of `y` (one row
/// without a `y`) and `x`, each cell the mean over the summary rows at that index of
/// each axis (averaging over the other grid axes). `at_y` keeps the rows at one index
/// of `y` (study order) only.
fn matrix(summary: &Columns, x: &Axis, y: Option<&Axis>, at_y: Option<usize>, column: &str) -> Vec<Vec<f64>> {
    let values = summary.numbers(column).unwrap_or_else(|| vec![f64::NAN; summary.rows]);
    // A summary written before the index columns existed: the index of each row's
    // value among the axis's values (they are the same numbers, so they match exactly).
    let index = |axis: &Axis| {
        summary.numbers(&axis_index(&axis.path)).unwrap_or_else(|| {
            let values = summary.numbers(&axis.path).unwrap_or_else(|| vec![f64::NAN; summary.rows]);
            values
                .iter()
                .map(|v| axis.values.iter().position(|a| a == v).map_or(f64::NAN, |i| i as f64))
                .collect()
        })
    };
    let (xs, x_order) = x.sorted();
    let xi = index(x);
    let (rows, y_order, yi) = match (y, at_y) {
        (Some(axis), None) => {
            let (ys, order) = axis.sorted();
            (ys.len(), order, Some(index(axis)))
        }
        (Some(axis), Some(j)) => (1, vec![j], Some(index(axis))),
        (None, _) => (1, vec![0], None),
    };
    let mut sum = vec![vec![0.0; xs.len()]; rows];
    let mut count = vec![vec![0u32; xs.len()]; rows];
    for r in 0..summary.rows {
        let i = x_order.iter().position(|&k| k as f64 == xi[r]);
        let j = match &yi {
            Some(col) => y_order.iter().position(|&k| k as f64 == col[r]),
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

/// A calibration's figures, from posterior.parquet, calibration.parquet and
/// predictive.parquet.
fn calibration_figures(
    results: &ResultsDir,
    c: &stickslip_study::calibration::CalibrationPlan,
    name: &str,
    figures: &mut FigureDir,
) -> Result<(), PlotError> {
    use crate::posterior::{Marginals, ModelProbabilities, Pairs, Population, Predictive};
    let table = results.columns(Table::Posterior)?;
    let generation = table.numbers(col::GENERATION).unwrap_or_default();
    let weight = table.numbers(col::WEIGHT).unwrap_or_default();
    let model = table.strings(col::MODEL).unwrap_or(&[]);
    let parameters: Vec<String> = c.params.iter().map(|p| p.path.clone()).collect();
    let values: Vec<Vec<f64>> = parameters.iter().map(|p| table.numbers(p).unwrap_or_default()).collect();
    let labels: Vec<String> = c.models.iter().map(|m| m.label.clone()).collect();
    let last = generation.iter().copied().fold(0.0, f64::max) as u64;
    let population = |g: u64| {
        let rows: Vec<usize> = (0..table.rows).filter(|&r| generation[r] == g as f64).collect();
        Population {
            generation: g,
            values: values.iter().map(|v| rows.iter().map(|&r| v[r]).collect()).collect(),
            weights: rows.iter().map(|&r| weight[r]).collect(),
            models: rows
                .iter()
                .map(|&r| labels.iter().position(|l| Some(l) == model[r].as_ref()).unwrap_or(0))
                .collect(),
        }
    };
    let marginals = Marginals {
        title: format!("{name}: marginal posteriors, generation by generation"),
        parameters: parameters.clone(),
        generations: (0..=last).map(population).collect(),
    };
    figures.draw(&marginals, "posterior-marginals")?;
    let pairs = Pairs {
        title: format!("{name}: the posterior's particles, generation {last}"),
        parameters,
        models: labels.clone(),
        last: population(last),
    };
    figures.draw(&pairs, "posterior-pairs")?;
    if labels.len() > 1 {
        let summary = results.columns(Table::Calibration)?;
        let kind = summary.strings(col::KIND).unwrap_or(&[]);
        let at = summary.strings(col::MODEL).unwrap_or(&[]);
        let p = summary.numbers("probability").unwrap_or_default();
        let models = labels
            .iter()
            .map(|l| {
                let rows = (0..summary.rows)
                    .filter(|&r| kind[r].as_deref() == Some("model") && at[r].as_ref() == Some(l));
                (l.clone(), rows.map(|r| p[r]).collect())
            })
            .collect();
        figures.draw(
            &ModelProbabilities { title: format!("{name}: posterior probability of each model"), models },
            "model-probabilities",
        )?;
    }
    let table = results.columns(Table::Predictive)?;
    let source = table.strings(col::SOURCE).unwrap_or(&[]);
    let draw = table.numbers(col::DRAW).unwrap_or_default();
    let t = table.numbers(col::T).unwrap_or_default();
    let observed: Vec<usize> =
        (0..table.rows).filter(|&r| source[r].as_deref() == Some("observed")).collect();
    let mut draws: Vec<f64> = draw.iter().copied().filter(|d| d.is_finite()).collect();
    draws.dedup();
    let channels = c
        .observed_columns()
        .into_iter()
        .map(|name| {
            let v = table.numbers(&name).unwrap_or_default();
            let runs = draws
                .iter()
                .map(|&d| (0..table.rows).filter(|&r| draw[r] == d).map(|r| v[r]).collect())
                .collect();
            (name, observed.iter().map(|&r| v[r]).collect(), runs)
        })
        .collect();
    let predictive = Predictive {
        title: format!("{name}: posterior predictive check, {} draws", draws.len()),
        t_s: observed.iter().map(|&r| t[r]).collect(),
        channels,
    };
    figures.draw(&predictive, "posterior-predictive")?;
    Ok(())
}

/// The sensitivity figure from sensitivity.parquet: against grid axis `x` at the first
/// value of every other axis, or bars for a study without a grid.
fn sensitivity_figure(table: &Columns, plan: &Plan, name: &str, x: Option<&str>) -> Sensitivity {
    let metric = table.strings(col::METRIC).unwrap_or(&[]);
    let parameter = table.strings(col::PARAMETER).unwrap_or(&[]);
    let grid_point = table.numbers(col::GRID_POINT).unwrap_or_default();
    let number = |c: &str| table.numbers(c).unwrap_or_else(|| vec![f64::NAN; table.rows]);
    let columns: Vec<Vec<f64>> = col::INDICES.iter().chain(&col::SETTLING).map(|c| number(c)).collect();
    // The grid points on the x axis: every value of `x`, the other axes at their first.
    let points: Vec<(u64, f64)> = (0..plan.grid_points)
        .filter_map(|g| {
            let values = plan.grid_values(g);
            let mut at = None;
            for ((p, axis), v) in plan.grid().iter().zip(&values) {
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
                        s1: sensitivity::Index {
                            mid: pick(0),
                            lo: pick(1),
                            hi: pick(2),
                            fewer: [pick(6), pick(8)],
                        },
                        st: sensitivity::Index {
                            mid: pick(3),
                            lo: pick(4),
                            hi: pick(5),
                            fewer: [pick(7), pick(9)],
                        },
                    }
                })
                .collect(),
        })
        .collect();
    let others = plan
        .grid()
        .iter()
        .filter(|(p, _)| Some(p.path.as_str()) != x)
        .map(|(p, axis)| figure::label_with_value(&p.path, axis[0]));
    let at: Vec<String> = others.collect();
    let confidence = plan.sensitivity_confidence();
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

/// The first letter in upper case.
fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map_or_else(String::new, |c| c.to_uppercase().chain(chars).collect())
}

/// The boundary finder's critical value against the map's y axis, from
/// boundary_summary.parquet (at the first value of any other grid axis).
fn found(results: &ResultsDir, axis: &str, y: &Axis) -> Result<Option<map::Found>, PlotError> {
    if !results.has(Table::BoundarySummary) {
        return Ok(None);
    }
    let table = results.columns(Table::BoundarySummary)?;
    let Some(yi) = table.numbers(&axis_index(&y.path)) else { return Ok(None) };
    // Other axes of the study's own grid: their first value only.
    let others: Vec<Vec<f64>> = table
        .names
        .iter()
        .filter(|n| n.ends_with("_index") && **n != axis_index(&y.path))
        .filter_map(|n| table.numbers(n))
        .collect();
    let (ys, order) = y.sorted();
    let pick = |statistic: &str| -> Vec<f64> {
        let values = table
            .numbers(&stat(&col::on_axis(col::CRITICAL, axis), statistic))
            .unwrap_or_else(|| vec![f64::NAN; table.rows]);
        order
            .iter()
            .map(|&j| {
                (0..table.rows)
                    .find(|&r| yi[r] == j as f64 && others.iter().all(|o| o[r] == 0.0))
                    .map_or(f64::NAN, |r| values[r])
            })
            .collect()
    };
    Ok(Some(map::Found { ys, p50: pick("p50"), p05: pick("p05"), p95: pick("p95") }))
}

/// One figure's slice of a grid beyond its x and y axes: the summary rows at one value of
/// each other axis, the figure's name suffix and what its title adds.
struct Facet<'a> {
    stem: String,
    title: String,
    /// The whole summary, whose range each map's colour scale takes, so that the
    /// facets of a study read on one scale.
    whole: &'a Columns,
}

/// Draws the map (with a y axis) and the lines of one facet of a grid study.
#[allow(clippy::too_many_arguments)]
fn draw_grid(
    figures: &mut FigureDir,
    results: &ResultsDir,
    summary: &Columns,
    x: &Axis,
    y: Option<&Axis>,
    options: &PlotOptions,
    random: bool,
    name: &str,
    facet: &Facet<'_>,
) -> Result<(), PlotError> {
    let name = &format!("{name}{}", facet.title);
    let (xs, _) = x.sorted();
    if let Some(y) = y {
        // The study's own map, and beside it the map of a metric asked for.
        let own = if random { col::PROBABILITY.to_string() } else { stat(col::SEVERITY, "mean") };
        let asked = match &options.metric {
            None => None,
            Some(m) if summary.numbers(m).is_some() => Some(m.clone()),
            Some(m) if summary.numbers(&stat(m, "mean")).is_some() => Some(stat(m, "mean")),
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
        let map_of = |metric: String| -> Result<Map, PlotError> {
            Ok(Map {
                // The metric and the study's heading, or the heading alone where both
                // would not fit a title line (the colour bar names the metric too).
                title: {
                    let both = format!("{}: {name}", capitalised(&figure::label(&metric)));
                    if both.chars().count() <= 80 { both } else { name.clone() }
                },
                x_path: x.path.clone(),
                y_path: y.path.clone(),
                xs: xs.clone(),
                ys: y.sorted().0,
                y_names: y
                    .sorted()
                    .1
                    .iter()
                    .map(|&j| y.names.get(j).cloned().unwrap_or_default())
                    .filter(|_| !y.names.is_empty())
                    .collect(),
                values: matrix(summary, x, Some(y), None, &metric),
                probability: matrix(summary, x, Some(y), None, col::PROBABILITY),
                found: found(results, &x.path, y)?,
                range: facet.whole.numbers(&metric).map(|v| {
                    v.iter()
                        .filter(|x| x.is_finite())
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)))
                }),
                metric,
            })
        };
        figures.draw(&map_of(own.clone())?, &format!("map{}", facet.stem))?;
        if let Some(metric) = asked.filter(|m| *m != own) {
            let stem = format!("map-{metric}{}", facet.stem);
            figures.draw(&map_of(metric)?, &stem)?;
        }
    }
    // One line per value of the second axis (in sorted order), or one line.
    let groups: Vec<(String, Option<usize>)> = match y {
        Some(y) => {
            let (ys, order) = y.sorted();
            ys.iter().zip(order).map(|(&v, j)| (y.label(v), Some(j))).collect()
        }
        None => vec![(if random { "median".to_string() } else { "value".to_string() }, None)],
    };
    let panels = [col::PERIOD, col::PEAK_SURFACE_TORQUE, col::SEVERITY]
        .iter()
        .map(|metric| {
            let lines = groups
                .iter()
                .map(|(legend, at)| {
                    // The period is drawn where at least half the runs are in
                    // stick-slip: elsewhere it is the period of a few, and a line
                    // through it would join across the change of regime.
                    let probability = matrix(summary, x, y, *at, col::PROBABILITY).remove(0);
                    let pick = |suffix: &str| {
                        let mut v = matrix(summary, x, y, *at, &stat(metric, suffix)).remove(0);
                        if *metric == col::PERIOD {
                            for (v, p) in v.iter_mut().zip(&probability) {
                                if p.is_nan() || *p < 0.5 {
                                    *v = f64::NAN;
                                }
                            }
                        }
                        v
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
    let subtitle = format!(
        "{} against {}; period where half the runs stick-slip (gap: fewer; break: a jump over 2x, another mode)",
        if random { "median and p05-p95 per grid point" } else { "each grid point" },
        figure::label(&x.path)
    );
    let lines = Lines { title: name.clone(), subtitle, x_path: x.path.clone(), panels, bands: random };
    // Lines against a switch (a boolean axis) say nothing the time series do not.
    if !x.switch {
        figures.draw(&lines, &format!("lines{}", facet.stem))?;
    }
    Ok(())
}

/// What `plot_study` drew.
#[derive(Clone, Debug, Default)]
pub struct Drawn {
    /// The files written (PNG and SVG of each figure).
    pub files: Vec<PathBuf>,
    /// Figures not drawn, and why (a file of the user's has their name).
    pub skipped: Vec<String>,
}

/// The row of sample `index` in runs.parquet.
fn runs_row(runs: &Columns, index: u64) -> Option<usize> {
    runs.numbers(col::SAMPLE).unwrap_or_default().iter().position(|&s| s == index as f64)
}

/// The window the run of `row` measured (the whole series when it has none).
fn window_of(runs: &Columns, row: Option<usize>) -> (f64, f64) {
    let (starts, ends) = (
        runs.numbers(col::WINDOW_START).unwrap_or_default(),
        runs.numbers(col::WINDOW_END).unwrap_or_default(),
    );
    row.filter(|&r| r < starts.len().min(ends.len()) && starts[r].is_finite() && ends[r].is_finite())
        .map_or((0.0, f64::INFINITY), |r| (starts[r], ends[r]))
}

/// The figure of sample `index`'s series `ts`, titled by the study's `name`, with the
/// sample's values, regime and window from its row of `runs`. A drive that moves (a PI
/// top drive) adds its speed and torque.
fn series_figure(name: &str, plan: &Plan, runs: &Columns, index: u64, ts: &Columns) -> Series {
    let row = runs_row(runs, index);
    let speed = row
        .and_then(|r| runs.numbers(col::TABLE_SPEED).map(|c| c[r]))
        .unwrap_or(plan.study.model.table.speed_rpm);
    let params: Vec<String> = plan
        .params()
        .iter()
        .filter_map(|p| {
            row.and_then(|r| match p.is_choice() {
                true => runs
                    .strings(&p.path)
                    .and_then(|c| c[r].as_deref().map(|name| figure::label_with_choice(&p.path, name))),
                false => runs
                    .numbers(&p.path)
                    .map(|c| figure::label_with_value(&p.path, (c[r] * 1e4).round() / 1e4)),
            })
        })
        .collect();
    let regime = row
        .and_then(|r| runs.strings(col::REGIME).and_then(|c| c[r].clone()))
        .map_or(String::new(), |r| format!(" ({})", r.replace('_', "-")));
    let drive_speed = ts.numbers(col::DRIVE_SPEED).unwrap_or_default();
    let (low, high) =
        drive_speed.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let drive_moves = high - low > 1e-6 * high.abs().max(1.0);
    let mut panels = vec![col::BIT_SPEED, col::BIT_TORQUE, col::SURFACE_TORQUE, col::WOB];
    if drive_moves {
        panels.extend([col::DRIVE_SPEED, col::DRIVE_TORQUE]);
    }
    Series {
        title: format!("{name}, sample {index}{regime}"),
        subtitle: if params.is_empty() {
            format!("sample {index}: the base model")
        } else {
            params.join(", ")
        },
        table_speed_rpm: speed,
        t_s: ts.numbers(col::T).unwrap_or_default(),
        stuck: ts.numbers(col::STUCK).unwrap_or_default().iter().map(|&s| s == 1.0).collect(),
        // The sample's own window, as its run measured it.
        window: window_of(runs, row),
        panels: panels.iter().map(|c| (c.to_string(), ts.numbers(c).unwrap_or_default())).collect(),
    }
}

/// A series as the columns its file holds.
fn series_columns(ts: &stickslip_dynamics::TimeSeries) -> Columns {
    let mut out = Columns { rows: ts.t_s.len(), ..Columns::default() };
    for c in stickslip_study::columns::SERIES {
        let values = match (c.get)(ts) {
            Some(v) => stickslip_study::Values::Numbers(v.to_vec()),
            None => stickslip_study::Values::Booleans(ts.stuck.clone()),
        };
        out.names.push(c.name.to_string());
        out.columns.insert(c.name.to_string(), values);
    }
    out
}

/// `plot DIR --sample I`: the time series figure of sample I, `figures/sample-I.png`
/// and `.svg`: its kept series, or (a sample of a grid or random design) its run again,
/// which gives the same series bit for bit. Drawn on request, it stays when `plot`
/// redraws the study's own figures.
pub fn plot_sample(dir: &Path, sample: u64) -> Result<Drawn, PlotError> {
    let (results, _) = ResultsDir::open(dir)?;
    let mut plan = results.plan()?;
    let runs = results.columns(Table::Runs)?;
    if runs_row(&runs, sample).is_none() {
        let last = runs.numbers(col::SAMPLE).unwrap_or_default().iter().fold(0.0_f64, |a, &b| a.max(b));
        let which = if plan.is_boundary() || plan.calibration.is_some() {
            format!(
                "its runs are numbered up to {last}, with gaps: runs.parquet's `sample` column lists them"
            )
        } else {
            format!("its samples run from 0 to {last}")
        };
        return Err(StudyError::invalid(
            "--sample",
            format!("sample {sample} is not a row of runs.parquet ({which})"),
        )
        .into());
    }
    let kept = results.series().into_iter().find(|(i, _)| *i == sample);
    let ts = match kept {
        Some((_, file)) => stickslip_study::read_columns(&file)?,
        None if plan.calibration.is_none() && !plan.is_boundary() => {
            plan.timeseries = vec![sample];
            let outcome = stickslip_study::run_sample(&plan, sample);
            match (&outcome.result, &outcome.timeseries) {
                (Ok(_), Some(ts)) => series_columns(ts),
                (Err(e), _) => {
                    return Err(
                        StudyError::invalid("--sample", format!("sample {sample} failed: {e}")).into()
                    );
                }
                (Ok(_), None) => unreachable!("a sample asked for its series keeps it"),
            }
        }
        None => {
            return Err(StudyError::invalid(
                "--sample",
                format!(
                    "sample {sample} has no kept series, and a {} run is not rerun alone: keep its series with \
                     output.timeseries",
                    if plan.calibration.is_some() { "calibration's" } else { "boundary study's" }
                ),
            )
            .into());
        }
    };
    let name = figure::heading(&plan.study.name, &plan.study.description);
    let figure = series_figure(&name, &plan, &runs, sample, &ts);
    let mut figures = FigureDir::open(results.figures_dir())?;
    figures.draw(&figure, &format!("{}{sample}", crate::figures::ON_REQUEST))?;
    Ok(Drawn { files: figures.written, skipped: figures.skipped })
}

/// `simulate --out FILE.png` (or .svg): the time series figure of the sample `outcome`
/// of `plan` ran, into `path` alone.
pub fn draw_sample(plan: &Plan, outcome: &stickslip_study::Outcome, path: &Path) -> Result<(), PlotError> {
    let Some(ts) = &outcome.timeseries else {
        return Err(StudyError::invalid("--out", "the sample kept no series to draw").into());
    };
    let metrics = outcome.result.as_ref().ok();
    let mut runs = Columns { rows: 1, ..Columns::default() };
    let mut number = |name: &str, v: f64| {
        runs.names.push(name.to_string());
        runs.columns.insert(name.to_string(), stickslip_study::Values::Numbers(vec![v]));
    };
    number(col::SAMPLE, outcome.sample as f64);
    number(col::WINDOW_START, metrics.map_or(f64::NAN, |m| m.window_start_s));
    number(col::WINDOW_END, metrics.map_or(f64::NAN, |m| m.window_end_s));
    for (p, v) in plan.params().iter().zip(&outcome.values) {
        number(&p.path, *v);
    }
    let regime =
        metrics.map(|m| serde_json::to_value(m.regime).ok().and_then(|v| v.as_str().map(String::from)));
    runs.names.push(col::REGIME.to_string());
    runs.columns.insert(col::REGIME.to_string(), stickslip_study::Values::Strings(vec![regime.flatten()]));
    let name = figure::heading(&plan.study.name, &plan.study.description);
    let figure = series_figure(&name, plan, &runs, outcome.sample, &series_columns(ts));
    let is_svg = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    let stem = path.with_extension("");
    let files = figure::render(&figure, &stem)?;
    for (tmp, final_path) in files {
        let wanted = final_path.extension().is_some_and(|e| e == if is_svg { "svg" } else { "png" });
        if wanted {
            std::fs::rename(&tmp, path).map_err(StudyError::io(path))?;
        } else {
            let _ = std::fs::remove_file(&tmp);
        }
    }
    Ok(())
}

/// Draws every figure of the study in `dir` into `dir/figures/`.
pub fn plot_study(dir: &Path, options: &PlotOptions) -> Result<Drawn, PlotError> {
    let (results, _) = ResultsDir::open(dir)?;
    let plan = results.plan()?;
    if let Some(c) = &plan.calibration {
        let mut figures = FigureDir::open(results.figures_dir())?;
        let name = figure::heading(&plan.study.name, &plan.study.description);
        calibration_figures(&results, c, &name, &mut figures)?;
        figures.remove_undrawn()?;
        return Ok(Drawn { files: figures.written, skipped: figures.skipped });
    }
    let summary = results.columns(Table::Summary)?;
    let runs = results.columns(Table::Runs)?;
    let mut figures = FigureDir::open(results.figures_dir())?;
    let random = plan.has_random_design();
    let name = &figure::heading(&plan.study.name, &plan.study.description);

    let axes: Vec<Axis> = plan
        .grid()
        .iter()
        .map(|(p, v)| Axis {
            path: p.path.clone(),
            values: v.clone(),
            names: p.choices().to_vec(),
            switch: p.is_boolean(),
        })
        .collect();
    // The boundary finder's axis is the x axis of a boundary study (its scan is the
    // grid's last axis); else table speed where it is a grid axis, else the first axis.
    let xi = plan
        .boundary_axis_index()
        .unwrap_or_else(|| axes.iter().position(|a| a.path == col::TABLE_SPEED).unwrap_or(0));
    let x = axes.get(xi);
    // The y axis (the map's rows, one line each): the other axis with the fewest values
    // (the first of those); any further axis makes a figure per value.
    let y =
        axes.iter().enumerate().filter(|&(k, _)| k != xi).min_by_key(|(_, a)| a.values.len()).map(|(_, a)| a);

    if let Some(x) = x {
        // Axes beyond x and y: a figure per combination of their values (averaging a
        // choice, or any parameter, over its values would draw no study's case).
        let others: Vec<&Axis> = axes
            .iter()
            .enumerate()
            .filter(|&(k, a)| k != xi && Some(a.path.as_str()) != y.map(|y| y.path.as_str()))
            .map(|(_, a)| a)
            .collect();
        // Where each summary row sits on each of those axes, read once.
        let index: Vec<Vec<f64>> =
            others.iter().map(|a| summary.numbers(&axis_index(&a.path)).unwrap_or_default()).collect();
        let mut combination = vec![0usize; others.len()];
        loop {
            let mut rows: Vec<usize> = (0..summary.rows).collect();
            let (mut stem, mut title) = (String::new(), String::new());
            for ((axis, index), &j) in others.iter().zip(&index).zip(&combination) {
                rows.retain(|&r| index.get(r) == Some(&(j as f64)));
                let label = axis.label(axis.values[j]);
                stem.push('-');
                let words: Vec<&str> =
                    label.split([' ', '=', '.', '/', '(', ')']).filter(|w| !w.is_empty()).collect();
                stem.push_str(&words.join("-").to_lowercase());
                title.push_str(&format!(", {label}"));
            }
            let facet = Facet { stem, title, whole: &summary };
            draw_grid(&mut figures, &results, &summary.subset(&rows), x, y, options, random, name, &facet)?;
            // The next combination, the last axis fastest.
            let Some(k) = (0..others.len()).rev().find(|&k| combination[k] + 1 < others[k].values.len())
            else {
                break;
            };
            combination[k] += 1;
            for c in &mut combination[k + 1..] {
                *c = 0;
            }
        }
    } else {
        let ok: Vec<bool> =
            runs.strings(col::STATUS).unwrap_or(&[]).iter().map(|s| s.as_deref() == Some(col::OK)).collect();
        let panel = |column: &str| {
            let values = runs.numbers(column).unwrap_or_default();
            (column.to_string(), values.iter().zip(&ok).filter(|(_, ok)| **ok).map(|(v, _)| *v).collect())
        };
        let hist = Histograms {
            title: format!("{name}: {} samples", runs.rows),
            panels: vec![panel(col::PERIOD), panel(col::PEAK_SURFACE_TORQUE)],
        };
        figures.draw(&hist, "histograms")?;
    }

    if results.has(Table::Sensitivity) {
        let figure = sensitivity_figure(
            &results.columns(Table::Sensitivity)?,
            &plan,
            name,
            x.map(|a| a.path.as_str()),
        );
        figures.draw(&figure, "sensitivity")?;
    }

    let mut first_row = None;
    let mut traces = Vec::new();
    for (index, file) in results.series() {
        let ts = stickslip_study::read_columns(&file)?;
        let row = runs_row(&runs, index);
        if traces.is_empty() {
            first_row = row;
        }
        let series = series_figure(name, &plan, &runs, index, &ts);
        traces.push(Trace {
            name: series.subtitle.clone(),
            t_s: ts.numbers(col::T).unwrap_or_default(),
            values: OVERLAY_COLUMNS.iter().map(|c| ts.numbers(c).unwrap_or_default()).collect(),
        });
        figures.draw(&series, &format!("timeseries-{index}"))?;
    }
    if (2..=PALETTE_LEN).contains(&traces.len()) {
        // Ten seconds from the start of the first sample's metrics window (or the whole
        // window if shorter).
        let first = window_of(&runs, first_row);
        let window = (first.0, (first.0 + 10.0).min(first.1));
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
        figures.draw(&overlay, "overlay")?;
    }
    figures.remove_undrawn()?;
    Ok(Drawn { files: figures.written, skipped: figures.skipped })
}
