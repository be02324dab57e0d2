//! The random part of a study (docs/study.md section 1): a design drawn in the unit cube
//! (Monte Carlo, Latin hypercube, Sobol', or Saltelli's for a sensitivity study), with
//! optional rank correlations, mapped through the distributions' quantile functions; or
//! a design imported as a table of values. Replicate r of every grid point takes the
//! design's point r.

use rand::RngExt;
use rand::seq::SliceRandom;

use crate::copula::Copula;
use crate::dist::Sampler;
use crate::error::StudyError;
use crate::params::{Base, Misfit, Param};
use crate::rng::stream;
use crate::saltelli::Saltelli;
use crate::sobol::{self, Sobol};
use crate::spec::{Import, Method, Study};

/// Most values of a Latin hypercube (samples times parameters), which is drawn whole.
pub const MAX_HYPERCUBE_VALUES: u64 = 1 << 25;

/// How a random design makes its points.
#[derive(Clone, Debug)]
pub enum Design {
    /// Independent uniforms, one stream of the seed per replicate.
    MonteCarlo {
        /// The study's seed.
        seed: u64,
    },
    /// The Latin hypercube, drawn once (and reordered by the correlations): `samples`
    /// rows of unit-cube coordinates.
    LatinHypercube(Vec<f64>),
    /// Sobol' points under a random digital shift of the seed, one word per coordinate
    /// ([`digital_shift`]).
    Sobol(Sobol, Vec<u32>),
    /// Saltelli's design, for a `sensitivity` study (`samples` is then N (d + 2)).
    Saltelli(Saltelli),
    /// Values imported from a table: `samples` rows of one value per parameter.
    Imported(Vec<f64>),
}

/// The random part of a plan.
#[derive(Clone, Debug)]
pub struct RandomPlan {
    /// Parameters, in file order (of the distributions or of the imported columns).
    pub params: Vec<Param>,
    /// Their distributions (none for an imported design).
    samplers: Vec<Sampler>,
    /// The rank correlations, for a Monte Carlo or Sobol' design (a Latin hypercube is
    /// reordered when drawn).
    copula: Option<Copula>,
    /// Points of the design: replicates per grid point.
    pub samples: u64,
    /// How the points are made.
    pub design: Design,
}

impl RandomPlan {
    /// Saltelli's design, for a sensitivity study.
    pub fn saltelli(&self) -> Option<&Saltelli> {
        match &self.design {
            Design::Saltelli(s) => Some(s),
            _ => None,
        }
    }

    /// Unit-cube point of `replicate` of a drawn design: one coordinate per parameter.
    fn unit_point(&self, replicate: u64) -> Vec<f64> {
        let d = self.params.len();
        let mut u = match &self.design {
            Design::MonteCarlo { seed } => {
                let mut rng = stream(*seed, replicate);
                (0..d).map(|_| rng.random::<f64>()).collect()
            }
            Design::LatinHypercube(points) => {
                points[replicate as usize * d..(replicate as usize + 1) * d].to_vec()
            }
            Design::Sobol(s, shift) => (0..d).map(|j| s.shifted(replicate, j, shift[j])).collect(),
            Design::Saltelli(s) => s.point(replicate),
            Design::Imported(_) => unreachable!("an imported design has values, not points"),
        };
        if let Some(c) = &self.copula {
            c.correlate(&mut u);
        }
        u
    }

    /// The values of the design's parameters for `replicate`, in [`RandomPlan::params`]
    /// order.
    pub fn values(&self, replicate: u64) -> Vec<f64> {
        if let Design::Imported(values) = &self.design {
            let d = self.params.len();
            return values[replicate as usize * d..(replicate as usize + 1) * d].to_vec();
        }
        self.samplers.iter().zip(self.unit_point(replicate)).map(|(s, u)| s.quantile(u)).collect()
    }

    /// The checked random design of `study`: its `random` or `sensitivity` section, if any.
    pub fn new(study: &Study, base: &Base) -> Result<Option<RandomPlan>, StudyError> {
        match (&study.random, &study.sensitivity) {
            (None, None) => Ok(None),
            (Some(_), Some(_)) => Err(StudyError::invalid(
                "sensitivity",
                "a study has either `random` or `sensitivity`, not both (the sensitivity design is itself random)",
            )),
            (None, Some(s)) => {
                let (params, samplers, samples, saltelli) = crate::saltelli::plan(study, base, s)?;
                let design = Design::Saltelli(saltelli);
                Ok(Some(RandomPlan { params, samplers, copula: None, samples, design }))
            }
            (Some(r), None) => match &r.import {
                Some(import) => imported(study, base, r, import).map(Some),
                None => drawn_plan(study, base, r).map(Some),
            },
        }
    }
}

/// A drawn design (`random` without `import`), checked.
fn drawn_plan(study: &Study, base: &Base, r: &crate::spec::Random) -> Result<RandomPlan, StudyError> {
    let Some(samples) = r.samples else {
        return Err(StudyError::invalid("random.samples", "required field is missing (or give `import`)"));
    };
    let seed = r.seed.expect("the keys' check requires a seed without `import`");
    let method = r.method();
    if samples == 0 {
        return Err(StudyError::invalid("random.samples", "must be at least 1, got 0"));
    }
    if method == Method::Sobol && !samples.is_power_of_two() {
        let below = 1u64 << (63 - samples.leading_zeros());
        return Err(StudyError::invalid(
            "random.samples",
            format!("Sobol' needs a power of two, got {}; use {} or {}", samples, below, below * 2),
        ));
    }
    // The Latin hypercube is drawn whole, before any sample runs.
    if method == Method::LatinHypercube
        && samples.saturating_mul(r.parameters.len().max(1) as u64) > MAX_HYPERCUBE_VALUES
    {
        return Err(StudyError::invalid(
            "random.samples",
            format!(
                "a Latin hypercube of {} samples in {} dimensions holds more than {MAX_HYPERCUBE_VALUES} \
                 values (its memory is drawn at once); use monte_carlo or sobol",
                samples,
                r.parameters.len()
            ),
        ));
    }
    if method == Method::Sobol && samples > sobol::MAX_POINTS {
        return Err(StudyError::invalid(
            "random.samples",
            format!("Sobol' allows at most {} points", sobol::MAX_POINTS),
        ));
    }
    if r.parameters.is_empty() {
        return Err(StudyError::invalid("random.parameters", "give at least one parameter to draw"));
    }
    if method == Method::Sobol && r.parameters.len() > sobol::MAX_DIMENSIONS {
        return Err(StudyError::invalid(
            "random.parameters",
            format!(
                "Sobol' supports at most {} parameters, got {}",
                sobol::MAX_DIMENSIONS,
                r.parameters.len()
            ),
        ));
    }
    let (params, samplers): (Vec<Param>, Vec<Sampler>) =
        crate::dist::drawn(study, base, &r.parameters, "random.parameters")?.into_iter().unzip();
    let names: Vec<&str> = params.iter().map(|p| p.path.as_str()).collect();
    let copula = Copula::new(&r.correlation, &names, "random.correlation")?;
    let d = params.len();
    let design = match method {
        Method::MonteCarlo => Design::MonteCarlo { seed },
        Method::LatinHypercube => {
            let mut points = latin_hypercube(samples, d, seed);
            if let Some(c) = &copula {
                c.reorder(&mut points, samples as usize, &mut stream(seed, CORRELATION_STREAM));
            }
            Design::LatinHypercube(points)
        }
        Method::Sobol => Design::Sobol(Sobol::new(d), digital_shift(seed, d)),
    };
    // The hypercube carries its correlations in its order; the other designs through
    // the copula at each point.
    let copula = if method == Method::LatinHypercube { None } else { copula };
    Ok(RandomPlan { params, samplers, copula, samples, design })
}

/// The stream that permutes the Iman-Conover scores (never a replicate's, a hypercube
/// dimension's or a shift's).
const CORRELATION_STREAM: u64 = u64::MAX / 3;

/// An imported design (`random.import`), checked: the table has been read, names
/// parameters that may vary, and nothing else in `random` draws.
fn imported(
    study: &Study,
    base: &Base,
    r: &crate::spec::Random,
    import: &Import,
) -> Result<RandomPlan, StudyError> {
    let at = "random.import";
    let Import::Table(table) = import else {
        return Err(StudyError::invalid(
            at,
            "the file has not been read: an imported design is read relative to the study file, \
             when the study is loaded from its file",
        ));
    };
    for (field, given) in [
        ("samples", r.samples.is_some()),
        ("seed", r.seed.is_some()),
        ("method", r.method.is_some()),
        ("parameters", !r.parameters.is_empty()),
        ("correlation", !r.correlation.is_empty()),
    ] {
        if given {
            return Err(StudyError::invalid(
                format!("random.{field}"),
                "an imported design brings its own values: give `import` or the drawn design, not both",
            ));
        }
    }
    let shown = table.file.as_deref().unwrap_or("the imported table");
    if let Some((field, _)) = table.choices.iter().find(|(f, _)| !table.columns.iter().any(|c| c == f)) {
        return Err(StudyError::invalid(
            format!("{at}.choices.{field}"),
            format!("`{field}` is no column of {shown}"),
        ));
    }
    if table.columns.is_empty() {
        return Err(StudyError::invalid(at, format!("{shown} has no columns")));
    }
    if table.rows.is_empty() {
        return Err(StudyError::invalid(at, format!("{shown} has no rows")));
    }
    let mut params = Vec::new();
    for (c, path) in table.columns.iter().enumerate() {
        let here = format!("{at}.columns.{c}");
        if study.grid.iter().any(|(g, _)| g == path) {
            return Err(StudyError::invalid(
                here,
                format!("column `{path}` of {shown} is also a grid axis; vary it in one place only"),
            ));
        }
        let choices = table.choices.iter().find(|(field, _)| *field == path).map(|(_, names)| names);
        let resolved = match choices {
            Some(names) => base.resolve_choice(path, at, names),
            None => base.resolve(path, at),
        };
        let param = resolved.map_err(|e| match e {
            StudyError::Invalid { message, .. } => {
                StudyError::invalid(here.clone(), format!("column `{path}` of {shown}: {message}"))
            }
            other => other,
        })?;
        if let Some(first) = params.iter().position(|p: &Param| p.same_field(&param)) {
            return Err(StudyError::invalid(
                here,
                format!(
                    "column `{path}` of {shown} names the same field as column `{}`",
                    table.columns[first]
                ),
            ));
        }
        params.push(param);
    }
    let d = params.len();
    let mut values = Vec::with_capacity(table.rows.len() * d);
    for (row, v) in table.rows.iter().enumerate() {
        if v.len() != d {
            return Err(StudyError::invalid(
                format!("{at}.rows.{row}"),
                format!("row {row} of {shown} has {} values for {d} columns", v.len()),
            ));
        }
        for ((x, p), path) in v.iter().zip(&params).zip(&table.columns) {
            let bad = if !x.is_finite() {
                Some("is not a finite number")
            } else {
                match p.setting(*x) {
                    Ok(_) => None,
                    Err(Misfit::NotBoolean) => Some("is a boolean field's: give 0 (false) or 1 (true)"),
                    Err(Misfit::NoChoice) => Some("is no index of the column's choices"),
                    Err(Misfit::NotWhole) => Some("is an integer field's: give a whole number, 0 or more"),
                    Err(Misfit::NotFinite) => Some("is not a finite number"),
                }
            };
            if let Some(why) = bad {
                return Err(StudyError::invalid(
                    format!("{at}.rows.{row}"),
                    format!("row {row}, column `{path}` of {shown}: {x} {why}"),
                ));
            }
        }
        values.extend_from_slice(v);
    }
    Ok(RandomPlan {
        params,
        samplers: Vec::new(),
        copula: None,
        samples: table.rows.len() as u64,
        design: Design::Imported(values),
    })
}

/// Reads the file of an imported design, if the study has one, relative to `dir` (the
/// study file's directory): `random.import` then holds the values, so that the study
/// (and its identity) carries them and a run can be rebuilt from its study.json.
pub fn read_import(study: &mut Study, dir: &std::path::Path) -> Result<(), StudyError> {
    let Some(random) = study.random.as_mut() else { return Ok(()) };
    let Some(Import::File(file)) = &random.import else { return Ok(()) };
    let numbers =
        crate::datafile::read(&dir.join(file), file).map_err(|e| StudyError::invalid("random.import", e))?;
    random.import = Some(Import::Table(crate::spec::ImportedTable {
        file: Some(file.clone()),
        columns: numbers.columns,
        rows: numbers.rows,
        choices: Default::default(),
    }));
    Ok(())
}

/// The random digital shift of a Sobol' design of `d` coordinates: one 32-bit word per
/// coordinate, from a stream of `seed` no other design draws from.
pub fn digital_shift(seed: u64, d: usize) -> Vec<u32> {
    let mut rng = stream(seed, u64::MAX / 2);
    (0..d).map(|_| rng.random::<u32>()).collect()
}

/// Latin hypercube of `n` points in `d` dimensions: in every dimension, exactly one
/// point in each of the n strata [k/n, (k+1)/n), at a uniform position within it.
pub fn latin_hypercube(n: u64, d: usize, seed: u64) -> Vec<f64> {
    let n_us = n as usize;
    let mut out = vec![0.0; n_us * d];
    for j in 0..d {
        // Streams from u64::MAX downwards: never those of Monte Carlo replicates.
        let mut rng = stream(seed, u64::MAX - j as u64);
        let mut strata: Vec<u64> = (0..n).collect();
        strata.shuffle(&mut rng);
        for (r, &k) in strata.iter().enumerate() {
            out[r * d + j] = (k as f64 + rng.random::<f64>()) / n as f64;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use crate::design::Plan;
    use crate::dist::normal_cdf;
    use crate::spec::Study;

    fn plan(text: &str) -> Result<Plan, crate::error::StudyError> {
        Plan::new(Study::from_json(text)?)
    }

    /// Ranks 0..n of `x` (no ties in continuous draws).
    fn ranks(x: &[f64]) -> Vec<f64> {
        let mut order: Vec<usize> = (0..x.len()).collect();
        order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
        let mut r = vec![0.0; x.len()];
        for (rank, &i) in order.iter().enumerate() {
            r[i] = rank as f64;
        }
        r
    }

    fn spearman(x: &[f64], y: &[f64]) -> f64 {
        let (rx, ry) = (ranks(x), ranks(y));
        let n = x.len() as f64;
        let m = (n - 1.0) / 2.0;
        let cov: f64 = rx.iter().zip(&ry).map(|(a, b)| (a - m) * (b - m)).sum();
        let var: f64 = rx.iter().map(|a| (a - m) * (a - m)).sum();
        cov / var
    }

    /// Kolmogorov-Smirnov distance of the sample `x` from the distribution `cdf`.
    fn ks(x: &[f64], cdf: impl Fn(f64) -> f64) -> f64 {
        let mut x = x.to_vec();
        x.sort_by(f64::total_cmp);
        let n = x.len() as f64;
        x.iter()
            .enumerate()
            .map(|(i, &v)| {
                let f = cdf(v);
                (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
            })
            .fold(0.0, f64::max)
    }

    /// Issue 24: at n = 4096 every marginal passes a KS test against its own
    /// distribution and every rank correlation is within 0.02 of its target, for each
    /// design method; a Latin hypercube keeps one point in each stratum.
    #[test]
    fn correlated_designs_keep_their_marginals_and_take_their_rank_correlations() {
        let n = 4096usize;
        // KS critical value at the 1% level.
        let critical = 1.628 / (n as f64).sqrt();
        for method in ["monte_carlo", "latin_hypercube", "sobol"] {
            let p = plan(&format!(
                r#"{{"name": "x", "random": {{"samples": {n}, "seed": 5, "method": "{method}",
                    "parameters": {{
                      "bit.friction": {{"dist": "uniform", "min": 0.3, "max": 0.7}},
                      "bit.static_torque_nm": {{"dist": "lognormal", "median": 5400, "sigma_ln": 0.1}},
                      "wob.amplitude_n": {{"dist": "triangular", "min": 0, "mode": 4000, "max": 15000}},
                      "wob.static_n": {{"dist": "normal", "mean": 30000, "std": 2000}}}},
                    "correlation": [["bit.friction", "bit.static_torque_nm", 0.55],
                                    ["wob.static_n", "bit.friction", -0.3],
                                    ["wob.amplitude_n", "wob.static_n", 0.8]]}}}}"#
            ))
            .unwrap();
            let rows: Vec<Vec<f64>> = (0..n as u64).map(|i| p.values(i)).collect();
            let col = |j: usize| rows.iter().map(|r| r[j]).collect::<Vec<f64>>();
            let triangular = |x: f64| {
                let (a, c, b) = (0.0, 4000.0, 15000.0);
                if x < c {
                    (x - a).powi(2) / ((b - a) * (c - a))
                } else {
                    1.0 - (b - x).powi(2) / ((b - a) * (b - c))
                }
            };
            let distances = [
                ks(&col(0), |x| (x - 0.3) / 0.4),
                ks(&col(1), |x| normal_cdf((x.ln() - 5400f64.ln()) / 0.1)),
                ks(&col(2), triangular),
                ks(&col(3), |x| normal_cdf((x - 30000.0) / 2000.0)),
            ];
            for (j, d) in distances.iter().enumerate() {
                assert!(*d < critical, "{method}: marginal {j} KS distance {d} >= {critical}");
            }
            for (a, b, target) in [(0, 1, 0.55), (3, 0, -0.3), (2, 3, 0.8), (1, 2, 0.0)] {
                let rho = spearman(&col(a), &col(b));
                assert!(
                    (rho - target).abs() < 0.02,
                    "{method}: rank correlation of {a}, {b} = {rho}, target {target}"
                );
            }
            if method == "latin_hypercube" {
                let u = |j: usize| col(j).iter().map(|&x| (x - 0.3) / 0.4).collect::<Vec<f64>>();
                let mut strata: Vec<usize> = u(0).iter().map(|x| (x * n as f64).floor() as usize).collect();
                strata.sort_unstable();
                assert_eq!(strata, (0..n).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn correlation_is_refused_where_it_cannot_hold() {
        let e = |text: &str| plan(text).unwrap_err().to_string();
        let m = e(r#"{"name": "x", "sensitivity": {"samples": 8, "seed": 1, "metrics": ["stick_slip"],
            "parameters": {"bit.friction": {"dist": "uniform", "min": 0.3, "max": 0.7},
                           "wob.static_n": {"dist": "uniform", "min": 2e4, "max": 4e4}},
            "correlation": [["bit.friction", "wob.static_n", 0.5]]}}"#);
        assert!(m.starts_with("sensitivity.correlation: Sobol' indices assume independent inputs"), "{m}");
        let m = e(r#"{"name": "x", "random": {"samples": 8, "seed": 1,
            "parameters": {"bit.friction": {"dist": "uniform", "min": 0.3, "max": 0.7},
                           "wob.static_n": {"dist": "uniform", "min": 2e4, "max": 4e4},
                           "wob.amplitude_n": {"dist": "uniform", "min": 0, "max": 4e4}},
            "correlation": [["bit.friction", "wob.static_n", 0.9], ["wob.static_n", "wob.amplitude_n", 0.9],
                            ["bit.friction", "wob.amplitude_n", -0.9]]}}"#);
        assert!(m.starts_with("random.correlation: these correlations cannot hold together"), "{m}");
        assert!(m.contains("`bit.friction`-`wob.amplitude_n` -0.9 (random.correlation.2)"), "{m}");
    }

    /// An imported design's rows are the replicates, in file order, crossed with the
    /// grid; bad tables are refused with the row and column named.
    #[test]
    fn an_imported_design_gives_its_rows_in_order() {
        let p = plan(
            r#"{"name": "x", "grid": {"table.speed_rpm": [40, 80]},
                "random": {"import": {"columns": ["bit.friction", "simulation.elements"],
                                      "rows": [[0.4, 40], [0.5, 80], [0.6, 40]]}}}"#,
        )
        .unwrap();
        assert_eq!((p.grid_points, p.replicates), (2, 3));
        assert_eq!(p.values(4), vec![80.0, 0.5, 80.0]);
        let (m, s) = p.sample(5).unwrap();
        assert_eq!((m.bit.friction, m.table.speed_rpm), (0.6, 80.0));
        assert_eq!(s.elements_for(&m), 40);
        let e =
            |random: &str| plan(&format!(r#"{{"name": "x", "random": {random}}}"#)).unwrap_err().to_string();
        assert_eq!(
            e(
                r#"{"import": {"columns": ["bit.friction", "simulation.elements"], "rows": [[0.4, 40], [0.5, 4.5]]}}"#
            ),
            "random.import.rows.1: row 1, column `simulation.elements` of the imported table: 4.5 is an integer \
             field's: give a whole number, 0 or more"
        );
        assert!(
            e(r#"{"import": {"columns": ["bit.frixion"], "rows": [[0.4]]}}"#)
                .starts_with("random.import.columns.0: column `bit.frixion` of the imported table:")
        );
        assert!(
            e(r#"{"import": {"columns": ["bit.friction"], "rows": [[0.4, 1]]}}"#)
                .starts_with("random.import.rows.0: row 0 of the imported table has 2 values for 1 columns")
        );
        assert!(
            e(r#"{"samples": 4, "import": {"columns": ["bit.friction"], "rows": [[0.4]]}}"#)
                .starts_with("random.samples: an imported design brings its own values")
        );
        assert!(e(r#"{"import": "d.csv"}"#).starts_with("random.import: the file has not been read"));
        // A drawn design still needs its seed and samples.
        assert!(e(r#"{"samples": 4, "parameters": {}}"#).starts_with("random.seed: required"));
        assert!(e(r#"{"seed": 4, "parameters": {}}"#).starts_with("random.samples: required"));
    }
}
