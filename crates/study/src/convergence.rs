//! Numerical error bars (docs/study.md section 5): chosen samples rerun at successive
//! refinements of the discretisation, and what the levels say of the study's own runs.
//!
//! For a metric with values f0 (the study's discretisation), f1 and f2 (elements x2 and
//! x4, and dt /2 and /4 when asked) at refinement ratio r = 2, as in Roache's grid
//! convergence study and ASME V&V 20:
//! - the observed order p = ln(|f0 - f1| / |f1 - f2|) / ln r, when the differences have one
//!   sign and p lies in [0.5, 6] (outside it the levels do not converge at an order);
//! - the Richardson estimate f_R = f2 + (f2 - f1) / (r^p - 1);
//! - the base run's estimated relative error (f0 - f_R) / |f_R| (against the finest level
//!   when there is no order: (f0 - f_last) / |f_last|);
//! - the base run's grid convergence index GCI = 1.25 |(f1 - f0) / f0| r^p / (r^p - 1),
//!   Roache's with a safety factor of 1.25 (null without an order).
//!
//! With more than two refinements the last three levels give the order.

use polars::prelude::*;
use rayon::prelude::*;
use stickslip_dynamics::{Elements, Metrics, Options, Simulation, simulate};

use crate::columns::{self, SUMMARISED};
use crate::design::Plan;
use crate::spec::Convergence;
use crate::tables::index_column;

/// Roache's safety factor for a three-level study.
pub const SAFETY_FACTOR: f64 = 1.25;
/// The observed orders believed: outside [0.5, 6] the differences are not converging
/// at an order (two differences of one period quantum give p near 0, and Richardson's
/// 1 / (2^p - 1) then multiplies round-off by 1e11), and the levels are read as they are.
pub const MIN_ORDER: f64 = 0.5;
/// See [`MIN_ORDER`].
pub const MAX_ORDER: f64 = 6.0;
/// Where a grid point has no sampling interval to compare with (fewer than 6 samples),
/// a discretisation error above this is warned of.
pub const WARN_WITHOUT_INTERVAL: f64 = 0.02;

/// The simulation of refinement `level` (0: the study's own) of `sim` for `model`.
pub fn refined(sim: &Simulation, model: &stickslip_dynamics::Model, level: u32, dt: bool) -> Simulation {
    let factor = 1u64 << level;
    let elements = u64::from(sim.elements_for(model)) * factor;
    Simulation {
        elements: Elements::Count(u32::try_from(elements).unwrap_or(u32::MAX)),
        dt_s: if dt { sim.dt_s / factor as f64 } else { sim.dt_s },
        ..sim.clone()
    }
}

/// What the levels of one metric say (see the module's documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    /// The observed order p.
    pub order: Option<f64>,
    /// The Richardson estimate f_R.
    pub richardson: Option<f64>,
    /// The base run's estimated relative error.
    pub error: Option<f64>,
    /// The base run's grid convergence index (relative).
    pub gci: Option<f64>,
}

/// The estimate from a metric's values at levels 0, 1, ... (`None`: undefined there).
pub fn estimate(values: &[Option<f64>]) -> Estimate {
    let Some(&Some(f0)) = values.first() else { return Estimate::default() };
    if values.len() < 2 || values.iter().any(Option::is_none) {
        return Estimate::default();
    }
    let v: Vec<f64> = values.iter().map(|x| x.unwrap()).collect();
    let last = v[v.len() - 1];
    let against_last = |reference: f64| (f0 - reference) / reference.abs();
    let mut out = Estimate { error: (last != 0.0).then(|| against_last(last)), ..Estimate::default() };
    if v.len() >= 3 {
        let (a, b, c) = (v[v.len() - 3], v[v.len() - 2], last);
        let (d1, d2) = (a - b, b - c);
        let p = (d1 / d2).abs().ln() / std::f64::consts::LN_2;
        if d1 * d2 > 0.0 && (MIN_ORDER..=MAX_ORDER).contains(&p) {
            let rp = 2f64.powf(p);
            let fr = c + (c - b) / (rp - 1.0);
            out.order = Some(p);
            out.richardson = Some(fr);
            out.error = (fr != 0.0).then(|| (f0 - fr) / fr.abs());
            let (f1, r1p) = (v[1], 2f64.powf(p));
            out.gci = (f0 != 0.0).then(|| SAFETY_FACTOR * ((f1 - f0) / f0).abs() * r1p / (r1p - 1.0));
        } else if d1 == 0.0 && d2 == 0.0 {
            out.error = Some(0.0);
            out.richardson = Some(c);
        }
    }
    out
}

/// The runs of the refinement study: for every grid point, its first `samples`
/// replicates at every level, with what they say.
pub struct Refinement {
    /// One entry per rerun sample, in sample order.
    pub samples: Vec<Rerun>,
}

/// One sample at every level.
pub struct Rerun {
    /// The sample's index and grid point.
    pub sample: u64,
    /// Its grid point.
    pub grid_point: u64,
    /// Elements and time step of each level.
    pub settings: Vec<(u32, f64)>,
    /// Each level's metrics, or why it failed.
    pub metrics: Vec<Result<Metrics, String>>,
}

impl Rerun {
    /// Whether some level's regime differs from the base level's (a failed level counts).
    pub fn regime_changed(&self) -> bool {
        let regime = |m: &Result<Metrics, String>| m.as_ref().ok().map(|m| m.regime);
        let base = regime(&self.metrics[0]);
        self.metrics.iter().any(|m| regime(m) != base)
    }

    /// `metric`'s values at every level (its column's getter; `None` where undefined or
    /// failed).
    pub fn values(&self, metric: &str) -> Vec<Option<f64>> {
        let get = columns::METRICS.iter().find(|m| m.name == metric).map(|m| m.get);
        self.metrics.iter().map(|m| m.as_ref().ok().and_then(|m| get.and_then(|g| g(m)))).collect()
    }
}

/// Reruns the first `c.samples` replicates of every grid point of `plan` at every level
/// on `pool`. Level 0 is the study's own run; the refined levels measure the window
/// level 0 measured (a fixed window from its `window_start_s` to its `window_end_s`), so
/// that a difference between levels is the discretisation's and not the steady-state
/// search choosing another window.
pub fn refine(plan: &Plan, c: &Convergence, pool: &rayon::ThreadPool) -> Refinement {
    let levels = c.levels + 1;
    let samples: Vec<u64> = (0..plan.grid_points)
        .flat_map(|g| (0..c.samples.min(plan.replicates)).map(move |r| g * plan.replicates + r))
        .collect();
    type Level = ((u32, f64), Result<Metrics, String>);
    let run = |sample: u64, level: u32, window: Option<(f64, f64)>| -> Level {
        match plan.sample(sample) {
            Ok((model, sim)) => {
                let mut sim = refined(&sim, &model, level, c.dt);
                if let Some((start, end)) = window {
                    (sim.skip_s, sim.duration_s) = (Some(start), Some(end));
                }
                let settings = (sim.elements_for(&model), sim.dt_s);
                let result = simulate(&model, &sim, Options::default());
                (settings, result.map(|r| r.metrics).map_err(|e| e.to_string()))
            }
            Err(e) => ((0, 0.0), Err(e)),
        }
    };
    let base: Vec<Level> = pool.install(|| samples.par_iter().map(|&s| run(s, 0, None)).collect());
    let jobs: Vec<(usize, u32)> = (0..samples.len()).flat_map(|i| (1..levels).map(move |l| (i, l))).collect();
    let finer: Vec<Level> = pool.install(|| {
        jobs.par_iter()
            .map(|&(i, level)| {
                let window = base[i].1.as_ref().ok().map(|m| (m.window_start_s, m.window_end_s));
                run(samples[i], level, window)
            })
            .collect()
    });
    let mut finer = finer.into_iter();
    let samples = samples
        .iter()
        .zip(base)
        .map(|(&sample, first)| {
            let (settings, metrics) =
                std::iter::once(first).chain(finer.by_ref().take(levels as usize - 1)).unzip();
            Rerun { sample, grid_point: sample / plan.replicates, settings, metrics }
        })
        .collect();
    Refinement { samples }
}

/// convergence.parquet: one row per rerun sample, summarised metric and level.
pub fn frame(r: &Refinement) -> PolarsResult<DataFrame> {
    let (mut gp, mut sample, mut metric, mut level) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut elements, mut dt, mut value, mut regime) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut order, mut richardson, mut error, mut gci, mut changed) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for s in &r.samples {
        let flip = s.regime_changed();
        for name in SUMMARISED {
            let values = s.values(name);
            let e = estimate(&values);
            for (l, v) in values.iter().enumerate() {
                gp.push(s.grid_point);
                sample.push(s.sample);
                metric.push(name);
                level.push(l as u64);
                elements.push(u64::from(s.settings[l].0));
                dt.push(s.settings[l].1);
                value.push(*v);
                regime.push(match &s.metrics[l] {
                    Ok(m) => m.regime.as_str(),
                    Err(_) => columns::FAILED,
                });
                order.push(e.order);
                richardson.push(e.richardson);
                error.push(e.error);
                gci.push(e.gci);
                changed.push(flip);
            }
        }
    }
    let n = gp.len();
    let col = |name: &str, v: Vec<Option<f64>>| -> Column { Series::new(name.into(), v).into() };
    DataFrame::new(
        n,
        vec![
            index_column(columns::GRID_POINT, gp),
            index_column(columns::SAMPLE, sample),
            Series::new(columns::METRIC.into(), metric).into(),
            index_column(LEVEL, level),
            index_column(ELEMENTS, elements),
            Series::new(DT.into(), dt).into(),
            col(VALUE, value),
            Series::new(columns::REGIME.into(), regime).into(),
            col(ORDER, order),
            col(RICHARDSON, richardson),
            col(ERROR, error),
            col(GCI, gci),
            Series::new(REGIME_CHANGED.into(), changed).into(),
        ],
    )
}

/// convergence.parquet's columns after grid_point, sample and metric.
pub const LEVEL: &str = "level";
/// The level's elements.
pub const ELEMENTS: &str = "elements";
/// The level's time step, s.
pub const DT: &str = "dt_s";
/// The metric's value at the level.
pub const VALUE: &str = "value";
/// The observed order.
pub const ORDER: &str = "observed_order";
/// The Richardson estimate.
pub const RICHARDSON: &str = "richardson";
/// The base run's estimated relative error.
pub const ERROR: &str = "relative_error";
/// The base run's grid convergence index.
pub const GCI: &str = "gci";
/// Whether a level's regime differs from the base's.
pub const REGIME_CHANGED: &str = "regime_changed";

/// summary.parquet's column of `metric`'s discretisation error.
pub fn error_column(metric: &str) -> String {
    format!("{metric}_discretisation_error")
}

/// The tables of a refinement study: adds (or replaces) `<metric>_discretisation_error`
/// in `summary` (the largest |estimated relative error| of the grid point's rerun
/// samples; null where none was computed), and returns convergence.parquet's frame with
/// the [`warnings`] read from the two. `run`, `merge` and `converge` write through it.
pub fn tables(
    summary: &mut DataFrame,
    r: &Refinement,
    plan: &Plan,
) -> PolarsResult<(DataFrame, Vec<String>)> {
    let groups = summary.height();
    for name in SUMMARISED {
        let mut worst: Vec<Option<f64>> = vec![None; groups];
        for s in &r.samples {
            if let Some(e) = estimate(&s.values(name)).error
                && let Some(w) = worst.get_mut(s.grid_point as usize)
            {
                *w = Some(w.map_or(e.abs(), |w: f64| w.max(e.abs())));
            }
        }
        summary.with_column(Column::from(Series::new(error_column(name).into(), worst)))?;
    }
    let table = frame(r)?;
    let said = warnings(summary, &table, plan)?;
    Ok((table, said))
}

/// What a reader must know of a study's numerical error bars, from its summary and
/// convergence.parquet: each sample whose regime changes under refinement, and each
/// grid point and metric whose discretisation error, taken at the median, exceeds the
/// half-width of the median's interval. `run`, `merge`, `converge` and the report all
/// say these.
pub fn warnings(summary: &DataFrame, convergence: &DataFrame, plan: &Plan) -> PolarsResult<Vec<String>> {
    let at = |g: u64| {
        let parts: Vec<String> = plan
            .grid
            .iter()
            .zip(plan.grid_values(g))
            .map(|((p, _), v)| format!("{} = {v}", p.path))
            .collect();
        if parts.is_empty() {
            format!("grid point {g}")
        } else {
            format!("grid point {g} ({})", parts.join(", "))
        }
    };
    let mut out = Vec::new();
    let numbers = |name: &str| -> PolarsResult<Vec<Option<f64>>> {
        Ok(convergence.column(name)?.cast(&DataType::Float64)?.f64()?.to_vec())
    };
    let (gp, sample, level, elements) =
        (numbers(columns::GRID_POINT)?, numbers(columns::SAMPLE)?, numbers(LEVEL)?, numbers(ELEMENTS)?);
    let metric: Vec<Option<&str>> = convergence.column(columns::METRIC)?.str()?.iter().collect();
    let regime: Vec<Option<&str>> = convergence.column(columns::REGIME)?.str()?.iter().collect();
    let changed: Vec<Option<bool>> = convergence.column(REGIME_CHANGED)?.bool()?.iter().collect();
    // One metric's rows carry every level of every sample.
    let first = metric.first().copied().flatten();
    let mut i = 0;
    while i < metric.len() {
        let mut j = i + 1;
        while j < metric.len() && level[j] != Some(0.0) {
            j += 1;
        }
        if metric[i] == first && changed[i] == Some(true) {
            let regimes: Vec<&str> = (i..j).map(|k| regime[k].unwrap_or(columns::FAILED)).collect();
            let counts: Vec<String> = (i..j).map(|k| format!("{}", elements[k].unwrap_or(0.0))).collect();
            out.push(format!(
                "{}, sample {}: the regime changes under refinement ({} at {} elements): the study's \
                 discretisation does not decide it",
                at(gp[i].unwrap_or(0.0) as u64),
                sample[i].unwrap_or(0.0),
                regimes.join(", "),
                counts.join(", ")
            ));
        }
        i = j;
    }
    for name in SUMMARISED {
        let Ok(error) = summary.column(&error_column(name)) else { continue };
        let error = error.f64()?.to_vec();
        let median = summary.column(&columns::stat(name, "p50"))?.f64()?.to_vec();
        let lo = summary.column(&columns::stat(name, "p50_lo"))?.f64()?.to_vec();
        let hi = summary.column(&columns::stat(name, "p50_hi"))?.f64()?.to_vec();
        for g in 0..summary.height() {
            if let (Some(e), None) = (error[g], lo[g].zip(hi[g]))
                && e > WARN_WITHOUT_INTERVAL
            {
                out.push(format!(
                    "{}: {name}'s discretisation error is {:.2}% (too few samples for a sampling interval to \
                     set it against): refine the mesh (simulation.elements) before reading it",
                    at(g as u64),
                    100.0 * e
                ));
                continue;
            }
            if let (Some(e), Some(m), Some(l), Some(h)) = (error[g], median[g], lo[g], hi[g])
                && e > 1e-3
                && e * m.abs() > (h - l) / 2.0
            {
                out.push(format!(
                    "{}: {name}'s discretisation error ({:.2}%) exceeds the half-width of its median's \
                     interval ({} against {}): refine the mesh (simulation.elements) before reading it",
                    at(g as u64),
                    100.0 * e,
                    short(e * m.abs()),
                    short((h - l) / 2.0)
                ));
            }
        }
    }
    Ok(out)
}

/// A number for a message: three decimals, or three significant digits when small.
fn short(x: f64) -> String {
    if x.abs() >= 0.01 { format!("{x:.3}") } else { format!("{x:.3e}") }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_order_sequence_gives_its_order_and_limit() {
        // f(h) = 1 + 0.3 h^2 at h = 1, 1/2, 1/4.
        let f = |h: f64| 1.0 + 0.3 * h * h;
        let e = estimate(&[Some(f(1.0)), Some(f(0.5)), Some(f(0.25))]);
        assert!((e.order.unwrap() - 2.0).abs() < 1e-12, "{e:?}");
        assert!((e.richardson.unwrap() - 1.0).abs() < 1e-12, "{e:?}");
        assert!((e.error.unwrap() - 0.3).abs() < 1e-12, "{e:?}");
        // GCI of the base: 1.25 |f1 - f0| / |f0| * 4 / 3.
        let gci = 1.25 * ((f(0.5) - f(1.0)) / f(1.0)).abs() * 4.0 / 3.0;
        assert!((e.gci.unwrap() - gci).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn oscillating_or_missing_levels_give_no_order() {
        let e = estimate(&[Some(1.0), Some(1.2), Some(1.1)]);
        assert_eq!((e.order, e.richardson, e.gci), (None, None, None));
        assert!((e.error.unwrap() - (1.0 - 1.1) / 1.1).abs() < 1e-15);
        assert_eq!(estimate(&[Some(1.0), None, Some(1.0)]), Estimate::default());
        let two = estimate(&[Some(2.0), Some(1.0)]);
        assert_eq!((two.order, two.error), (None, Some(1.0)));
        let flat = estimate(&[Some(2.0), Some(2.0), Some(2.0)]);
        assert_eq!(flat.error, Some(0.0));
        // Two equal steps (one period quantum each, but for round-off): no order, and the
        // error is read against the finest level (it was once Richardson's 2.5e7 s).
        let quanta = estimate(&[Some(5.327000), Some(5.327333333333), Some(5.327666666666)]);
        assert_eq!((quanta.order, quanta.richardson, quanta.gci), (None, None, None));
        assert!((quanta.error.unwrap() + 1.25e-4).abs() < 1e-6, "{quanta:?}");
    }
}
