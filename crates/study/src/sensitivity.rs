//! Sobol' sensitivity indices from Saltelli's design (docs/study.md section 2):
//! sensitivity.parquet, one row per grid point, metric and parameter.
//!
//! The estimators are SALib's `sobol.analyze` (first order by Saltelli et al. 2010,
//! total by Jansen 1999, the variance from A and B together, the outputs centred
//! first); the intervals are percentile intervals of a seeded bootstrap over the N base
//! rows, so they are reproducible bit for bit. (SALib reports z times the bootstrap's
//! standard deviation instead; the two agree where the bootstrap distribution is
//! normal, and the percentile interval keeps its asymmetry where it is not.)

use polars::prelude::*;
use rand::RngExt;

use crate::columns::{self, STICK_SLIP};
use crate::design::Plan;
use crate::dist::quantile;
use crate::rng::stream;
use crate::saltelli::Block;
use crate::tables::{index_column, param_column, runs_numbers, runs_strings};

/// First-order and total indices of every parameter, with their intervals.
#[derive(Clone, Debug, PartialEq)]
pub struct Indices {
    /// S1 of each parameter.
    pub s1: Vec<f64>,
    /// (lo, hi) of each S1.
    pub s1_ci: Vec<(f64, f64)>,
    /// ST of each parameter.
    pub st: Vec<f64>,
    /// (lo, hi) of each ST.
    pub st_ci: Vec<(f64, f64)>,
    /// What the reader must know of these indices (A and B without variance, bootstrap
    /// resamples without variance), if anything.
    pub note: Option<String>,
}

/// The point estimates on rows `rows` of the (centred) outputs: S1 by Saltelli 2010,
/// mean(f_B (f_ABi - f_A)) / V, ST by Jansen 1999, mean((f_A - f_ABi)^2) / (2 V), with V
/// the variance (ddof 0) of f_A and f_B together. `None` when A and B have no variance
/// on those rows: every value of `raw` (A's and B's outputs as run, before centring) the
/// same, tested exactly, so that round-off of the centring is never divided by.
fn estimate(
    raw: (&[f64], &[f64]),
    a: &[f64],
    b: &[f64],
    ab: &[Vec<f64>],
    rows: &[usize],
) -> Option<(Vec<f64>, Vec<f64>)> {
    let first = raw.0[rows[0]];
    if rows.iter().all(|&j| raw.0[j] == first && raw.1[j] == first) {
        return None;
    }
    let n = rows.len() as f64;
    let mean = rows.iter().map(|&j| a[j] + b[j]).sum::<f64>() / (2.0 * n);
    let var = rows.iter().map(|&j| (a[j] - mean).powi(2) + (b[j] - mean).powi(2)).sum::<f64>() / (2.0 * n);
    if !(var > 0.0 && var.is_finite()) {
        return None;
    }
    let s1 =
        ab.iter().map(|abi| rows.iter().map(|&j| b[j] * (abi[j] - a[j])).sum::<f64>() / n / var).collect();
    let st = ab
        .iter()
        .map(|abi| rows.iter().map(|&j| (a[j] - abi[j]).powi(2)).sum::<f64>() / n / (2.0 * var))
        .collect();
    Some((s1, st))
}

/// The outputs centred by the mean of them all, as SALib does before estimating; `None`
/// when no output varies.
#[allow(clippy::type_complexity)]
fn centred(a: &[f64], b: &[f64], ab: &[Vec<f64>]) -> Option<(Vec<f64>, Vec<f64>, Vec<Vec<f64>>)> {
    let first = a[0];
    if a.iter().chain(b).chain(ab.iter().flatten()).all(|&y| y == first) {
        return None;
    }
    let all = (a.iter().chain(b).sum::<f64>() + ab.iter().flatten().sum::<f64>())
        / (a.len() * (ab.len() + 2)) as f64;
    let centre = |v: &[f64]| v.iter().map(|x| x - all).collect::<Vec<f64>>();
    Some((centre(a), centre(b), ab.iter().map(|v| centre(v)).collect()))
}

/// The point estimates (S1, ST) that a study of the first `m` base rows gives (the
/// design is nested: they are its rows), to show whether the indices have settled.
/// `None` for fewer than 2 rows or where no output of them varies.
pub fn first_rows(a: &[f64], b: &[f64], ab: &[Vec<f64>], m: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    if m < 2 {
        return None;
    }
    let ab: Vec<Vec<f64>> = ab.iter().map(|v| v[..m].to_vec()).collect();
    let (ca, cb, cab) = centred(&a[..m], &b[..m], &ab)?;
    let rows: Vec<usize> = (0..m).collect();
    let (s1, st) = estimate((&a[..m], &b[..m]), &ca, &cb, &cab, &rows)
        .unwrap_or_else(|| (vec![0.0; ab.len()], vec![0.0; ab.len()]));
    Some((s1.iter().map(|x| x + 0.0).collect(), st.iter().map(|x| x + 0.0).collect()))
}

/// Sobol' indices of outputs `a` (f_A), `b` (f_B) and `ab[i]` (f_ABi), N values each,
/// with `bootstrap` resamples of the N rows drawn from `rng` for intervals at
/// `confidence`. `None` when no output varies. Where A and B have no variance (but some
/// AB_i run differs) the indices are 0, as SALib gives, with a note; a bootstrap
/// resample without variance in A and B counts as 0 too, and the note gives their share.
pub fn analyze(
    a: &[f64],
    b: &[f64],
    ab: &[Vec<f64>],
    bootstrap: u64,
    confidence: f64,
    rng: &mut impl rand::Rng,
) -> Option<Indices> {
    let n = a.len();
    let (ca, cb, cab) = centred(a, b, ab)?;
    let d = ab.len();
    let zeros = || (vec![0.0; d], vec![0.0; d]);
    let rows: Vec<usize> = (0..n).collect();
    let point = estimate((a, b), &ca, &cb, &cab, &rows);
    let flat = point.is_none();
    let (s1, st) = point.unwrap_or_else(zeros);
    let (mut s1_boot, mut st_boot) = (vec![Vec::new(); d], vec![Vec::new(); d]);
    let mut resample = vec![0usize; n];
    let mut without = 0u64;
    for _ in 0..bootstrap {
        for r in resample.iter_mut() {
            *r = rng.random_range(0..n);
        }
        // A resample without variance in A and B has indices 0, as the estimate does.
        let (s, t) = estimate((a, b), &ca, &cb, &cab, &resample).unwrap_or_else(|| {
            without += 1;
            zeros()
        });
        for i in 0..d {
            s1_boot[i].push(s[i]);
            st_boot[i].push(t[i]);
        }
    }
    let tail = (1.0 - confidence) / 2.0;
    // + 0.0 writes a negative zero as 0.
    let interval = |mut v: Vec<f64>, at: f64| {
        v.sort_by(f64::total_cmp);
        match (quantile(&v, tail), quantile(&v, 1.0 - tail)) {
            (Some(lo), Some(hi)) => (lo + 0.0, hi + 0.0),
            _ => (at + 0.0, at + 0.0),
        }
    };
    let mut notes = Vec::new();
    if flat {
        notes.push(
            "A and B do not vary here (the variance the indices divide by is theirs), though some AB run \
             does: the indices are 0, as SALib gives; a larger N may see the variation"
                .to_string(),
        );
    } else if without > 0 {
        notes.push(format!(
            "{without} of {bootstrap} bootstrap resamples ({:.1}%) had no variance in A and B and count as 0 in \
             the intervals",
            100.0 * without as f64 / bootstrap as f64
        ));
    }
    Some(Indices {
        s1_ci: s1_boot.into_iter().zip(&s1).map(|(v, &x)| interval(v, x)).collect(),
        st_ci: st_boot.into_iter().zip(&st).map(|(v, &x)| interval(v, x)).collect(),
        s1: s1.iter().map(|x| x + 0.0).collect(),
        st: st.iter().map(|x| x + 0.0).collect(),
        note: (!notes.is_empty()).then(|| notes.join("; ")),
    })
}

/// Why estimates `s1` and `st` of one parameter are impossible for exact indices, if
/// they are: an index above 1, or S1 above ST, by more than 0.05 (a few hundredths is
/// sampling noise: an output that one parameter drives alone gives 1.02). Such an estimate has not settled at N base
/// rows; the table's note and the figure say so.
pub fn impossible(s1: f64, st: f64) -> Option<String> {
    let why = if s1 > 1.05 || st > 1.05 {
        format!("an index above 1 (S1 {s1:.2}, ST {st:.2})")
    } else if s1 - st > 0.05 {
        format!("S1 {s1:.2} above ST {st:.2}")
    } else {
        return None;
    };
    Some(format!(
        "impossible for exact indices: {why}; the estimate has not settled at N base rows (see S1_N4, S1_N2): \
         give more samples"
    ))
}

/// The note of parameter `i`'s row: the indices' note and whether its estimates are
/// impossible.
pub(crate) fn row_note(x: &Indices, i: usize) -> Option<String> {
    let notes: Vec<String> = x.note.iter().cloned().chain(impossible(x.s1[i], x.st[i])).collect();
    (!notes.is_empty()).then(|| notes.join("; "))
}

/// The bootstrap's stream for grid point `g` (one per grid point, shared by its metrics).
fn bootstrap_stream(seed: u64, g: u64) -> rand::rngs::Xoshiro256PlusPlus {
    stream(seed, (u64::MAX / 4).wrapping_add(g))
}

/// sensitivity.parquet of a sensitivity study (`None` for any other): runs must be
/// complete and sorted by sample.
pub fn sensitivity_frame(plan: &Plan, runs: &DataFrame) -> PolarsResult<Option<DataFrame>> {
    let Some(random) = &plan.random else { return Ok(None) };
    let Some(saltelli) = random.saltelli() else { return Ok(None) };
    let (d, n, per_point) = (saltelli.dimensions(), saltelli.rows as usize, plan.replicates as usize);
    let regime = runs_strings(runs, columns::REGIME)?;
    let status = runs_strings(runs, columns::STATUS)?;
    let positions: Vec<(Block, u64)> = (0..per_point as u64).map(|r| saltelli.position(r)).collect();

    let mut grid_point = Vec::new();
    let mut grid_values: Vec<Vec<f64>> = vec![Vec::new(); plan.grid.len()];
    let (mut metric, mut parameter, mut note) = (Vec::new(), Vec::new(), Vec::new());
    let mut values: [Vec<Option<f64>>; 6] = Default::default();
    let mut settling: [Vec<Option<f64>>; 4] = Default::default();
    let (mut rows, mut missing) = (Vec::new(), Vec::new());
    for name in &saltelli.metrics {
        let column: Vec<Option<f64>> = if name == STICK_SLIP {
            regime
                .iter()
                .zip(&status)
                .map(|(r, s)| {
                    (s.as_deref() == Some(columns::OK)).then(|| f64::from(r.as_deref() == Some(STICK_SLIP)))
                })
                .collect()
        } else {
            runs_numbers(runs, name)?
        };
        for g in 0..plan.grid_points {
            let at = &column[g as usize * per_point..(g as usize + 1) * per_point];
            let (mut a, mut b, mut ab) = (vec![0.0; n], vec![0.0; n], vec![vec![0.0; n]; d]);
            let mut absent = 0u64;
            for (r, y) in at.iter().enumerate() {
                let (block, row) = positions[r];
                let y = y.unwrap_or_else(|| {
                    absent += 1;
                    f64::NAN
                });
                match block {
                    Block::A => a[row as usize] = y,
                    Block::B => b[row as usize] = y,
                    Block::Ab(i) => ab[i][row as usize] = y,
                }
            }
            let mut rng = bootstrap_stream(saltelli.seed, g);
            let indices = if absent > 0 {
                Err(format!(
                    "{absent} of {per_point} runs have no value of {name} (failed, or undefined there): no indices"
                ))
            } else {
                analyze(&a, &b, &ab, saltelli.bootstrap, saltelli.confidence, &mut rng)
                    .ok_or_else(|| format!("{name} does not vary at this grid point: no indices"))
            };
            // The indices at N/4 and N/2 base rows (S1 then ST of each).
            let fewer: Vec<Option<(Vec<f64>, Vec<f64>)>> = [n / 4, n / 2]
                .iter()
                .map(|&m| if absent > 0 { None } else { first_rows(&a, &b, &ab, m) })
                .collect();
            let grid = plan.grid_values(g);
            for (i, param) in random.params.iter().enumerate() {
                for (k, at) in fewer.iter().enumerate() {
                    settling[2 * k].push(at.as_ref().map(|(s1, _)| s1[i]));
                    settling[2 * k + 1].push(at.as_ref().map(|(_, st)| st[i]));
                }
                grid_point.push(g);
                for (k, v) in grid.iter().enumerate() {
                    grid_values[k].push(*v);
                }
                metric.push(name.clone());
                parameter.push(param.path.clone());
                rows.push(n as u64);
                missing.push(absent);
                let row: [Option<f64>; 6] = match &indices {
                    Ok(x) => [
                        Some(x.s1[i]),
                        Some(x.s1_ci[i].0),
                        Some(x.s1_ci[i].1),
                        Some(x.st[i]),
                        Some(x.st_ci[i].0),
                        Some(x.st_ci[i].1),
                    ],
                    Err(_) => [None; 6],
                };
                for (column, v) in values.iter_mut().zip(row) {
                    column.push(v);
                }
                note.push(match &indices {
                    Ok(x) => row_note(x, i),
                    Err(e) => Some(e.clone()),
                });
            }
        }
    }
    let height = grid_point.len();
    let mut out = vec![index_column(columns::GRID_POINT, grid_point)];
    for ((param, _), v) in plan.grid.iter().zip(grid_values) {
        out.push(param_column(param, v));
    }
    out.push(Column::new(columns::METRIC.into(), metric));
    out.push(Column::new(columns::PARAMETER.into(), parameter));
    for (name, v) in columns::INDICES.iter().zip(values) {
        out.push(Column::new((*name).into(), v));
    }
    for (name, v) in columns::SETTLING.iter().zip(settling) {
        out.push(Column::new((*name).into(), v));
    }
    out.push(index_column(columns::BASE_ROWS, rows));
    out.push(index_column(columns::MISSING, missing));
    out.push(Column::new(columns::NOTE.into(), note));
    Ok(Some(DataFrame::new(height, out)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sobol::Sobol;

    /// Base matrices A, B of `n` rows in `d` dimensions from a shifted Sobol' sequence of
    /// dimension 2d (as a study draws them), mapped to `scale`.
    fn design(n: u64, d: usize, seed: u64, scale: impl Fn(f64) -> f64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let sobol = Sobol::new(2 * d);
        let mut rng = stream(seed, 1);
        let shift: Vec<f64> = (0..2 * d).map(|_| rng.random::<f64>()).collect();
        let point = |row: u64, j: usize| scale((sobol.coordinate(row, j) + shift[j]).fract());
        let a = (0..n).map(|r| (0..d).map(|j| point(r, j)).collect()).collect();
        let b = (0..n).map(|r| (0..d).map(|j| point(r, d + j)).collect()).collect();
        (a, b)
    }

    /// The outputs of `f` on A, B and every AB_i.
    fn outputs(
        a: &[Vec<f64>],
        b: &[Vec<f64>],
        f: impl Fn(&[f64]) -> f64,
    ) -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>) {
        let d = a[0].len();
        let fa = a.iter().map(|x| f(x)).collect();
        let fb = b.iter().map(|x| f(x)).collect();
        let fab = (0..d)
            .map(|i| {
                a.iter()
                    .zip(b)
                    .map(|(x, y)| {
                        let mut z = x.clone();
                        z[i] = y[i];
                        f(&z)
                    })
                    .collect()
            })
            .collect();
        (fa, fb, fab)
    }

    fn ishigami(x: &[f64]) -> f64 {
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    }

    const ISHIGAMI_S1: [f64; 3] = [0.3139, 0.4424, 0.0];
    const ISHIGAMI_ST: [f64; 3] = [0.5576, 0.4424, 0.2437];

    /// Issue 11: the Ishigami function (a = 7, b = 0.1) at N = 2^14: every index within
    /// 0.01 of its analytic value.
    #[test]
    fn ishigami_indices_at_2_to_the_14() {
        let pi = std::f64::consts::PI;
        let (a, b) = design(1 << 14, 3, 7, |u| -pi + 2.0 * pi * u);
        let (fa, fb, fab) = outputs(&a, &b, ishigami);
        let x = analyze(&fa, &fb, &fab, 100, 0.95, &mut stream(7, 2)).unwrap();
        eprintln!("Ishigami at N = 2^14: {x:?}");
        for i in 0..3 {
            assert!((x.s1[i] - ISHIGAMI_S1[i]).abs() < 0.01, "S1[{i}] = {} vs {}", x.s1[i], ISHIGAMI_S1[i]);
            assert!((x.st[i] - ISHIGAMI_ST[i]).abs() < 0.01, "ST[{i}] = {} vs {}", x.st[i], ISHIGAMI_ST[i]);
            assert!(x.s1_ci[i].0 <= x.s1[i] && x.s1[i] <= x.s1_ci[i].1, "{x:?}");
        }
    }

    /// Issue 11: over 20 seeds (design shift and bootstrap), each analytic Ishigami index
    /// lies inside its bootstrap interval for most of them (at least 15), at N = 2^10.
    #[test]
    fn ishigami_intervals_hold_the_analytic_values_for_most_seeds() {
        let pi = std::f64::consts::PI;
        let mut inside = [[0; 3]; 2];
        for seed in 0..20 {
            let (a, b) = design(1 << 10, 3, seed, |u| -pi + 2.0 * pi * u);
            let (fa, fb, fab) = outputs(&a, &b, ishigami);
            let x = analyze(&fa, &fb, &fab, 300, 0.95, &mut stream(seed, 2)).unwrap();
            for i in 0..3 {
                inside[0][i] += usize::from(x.s1_ci[i].0 <= ISHIGAMI_S1[i] && ISHIGAMI_S1[i] <= x.s1_ci[i].1);
                inside[1][i] += usize::from(x.st_ci[i].0 <= ISHIGAMI_ST[i] && ISHIGAMI_ST[i] <= x.st_ci[i].1);
            }
        }
        eprintln!("of 20 seeds, the analytic S1 and ST inside their intervals: {inside:?}");
        assert!(inside.iter().flatten().all(|&k| k >= 15), "of 20 seeds, inside: {inside:?}");
    }

    /// A linear model Y = x0 + 2 x1 + 3 x2 of independent uniforms: S1_i = ST_i =
    /// c_i^2 / sum c^2 = 1/14, 4/14, 9/14 in closed form.
    #[test]
    fn a_linear_model_has_its_closed_form_indices() {
        let (a, b) = design(1 << 12, 3, 3, |u| u);
        let (fa, fb, fab) = outputs(&a, &b, |x| x[0] + 2.0 * x[1] + 3.0 * x[2]);
        let x = analyze(&fa, &fb, &fab, 200, 0.95, &mut stream(3, 2)).unwrap();
        for (i, c) in [1.0, 4.0, 9.0].iter().enumerate() {
            assert!((x.s1[i] - c / 14.0).abs() < 0.01, "S1[{i}] = {}", x.s1[i]);
            assert!((x.st[i] - c / 14.0).abs() < 0.01, "ST[{i}] = {}", x.st[i]);
        }
        // A constant has no variance and so no indices.
        let ones = vec![1.0; 8];
        assert!(analyze(&ones, &ones, std::slice::from_ref(&ones), 10, 0.95, &mut stream(3, 2)).is_none());
    }

    /// Every metric a sensitivity study may name is a numeric column of runs.parquet
    /// (or the regime's indicator), so the two lists cannot drift apart.
    #[test]
    fn the_metrics_are_the_numeric_columns_of_runs() {
        let plan = Plan::new(
            crate::spec::Study::from_json(
                r#"{"name": "m", "simulation": {"duration_s": 2, "skip_s": 1, "elements": 2}}"#,
            )
            .unwrap(),
        )
        .unwrap();
        let runs = crate::frames::runs_frame(&plan, &[crate::runner::run_sample(&plan, 0)]).unwrap();
        let numeric: Vec<String> = runs
            .columns()
            .iter()
            .filter(|c| c.dtype().is_primitive_numeric() || c.dtype().is_bool())
            .map(|c| c.name().to_string())
            .filter(|n| !["sample", "grid_point", "replicate", "wall_time_s"].contains(&n.as_str()))
            .collect();
        let mut listed: Vec<String> = columns::METRICS.iter().map(|m| m.name.to_string()).collect();
        listed.sort();
        let mut numeric = numeric;
        numeric.sort();
        assert_eq!(listed, numeric);
    }

    /// The same seed gives the same intervals, bit for bit.
    #[test]
    fn the_bootstrap_is_reproducible() {
        let (a, b) = design(256, 2, 9, |u| u);
        let (fa, fb, fab) = outputs(&a, &b, |x| x[0] * x[0] + x[1]);
        let one = analyze(&fa, &fb, &fab, 100, 0.9, &mut stream(9, 2)).unwrap();
        let two = analyze(&fa, &fb, &fab, 100, 0.9, &mut stream(9, 2)).unwrap();
        assert_eq!(one, two);
        assert_ne!(one, analyze(&fa, &fb, &fab, 100, 0.9, &mut stream(10, 2)).unwrap());
    }

    /// Issue 26, defect 2: S1 above ST (here 20 times: AB_0 moves the output by a tenth
    /// of B's) or above 1 is impossible for exact indices; it was written without a word.
    #[test]
    fn impossible_estimates_are_flagged_in_the_note() {
        let a = vec![0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0];
        let b = vec![1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0];
        let ab0: Vec<f64> = a.iter().zip(&b).map(|(a, b)| a + 0.1 * (b - 0.625)).collect();
        let x = analyze(&a, &b, &[ab0, a.clone()], 50, 0.95, &mut stream(1, 1)).unwrap();
        assert!(x.s1[0] > x.st[0] + 0.05, "{x:?}");
        let note = row_note(&x, 0).unwrap_or_default();
        assert!(note.contains("impossible for exact indices") && note.contains("above ST"), "{note}");
        assert_eq!(row_note(&x, 1), x.note.clone(), "the other parameter's estimates are possible");
        assert!(impossible(1.33, 0.65).unwrap().contains("an index above 1 (S1 1.33, ST 0.65)"));
        assert_eq!(impossible(0.02, 0.0), None, "a few hundredths near 0 are noise");
        assert_eq!(impossible(1.02, 1.02), None, "and near 1");
    }

    /// Issue 24, defect 1: A and B without variance while an AB_i run differs. The
    /// variance the indices divide by is A's and B's, so the indices are set to 0 (as
    /// SALib does) with a note, not divided by round-off (they were about 1e34).
    #[test]
    fn a_and_b_without_variance_give_zero_indices_with_a_note() {
        let n = 32;
        let (a, b) = (vec![0.0; n], vec![0.0; n]);
        let mut ab = vec![vec![0.0; n]; 4];
        ab[2][5] = 1.0;
        let x = analyze(&a, &b, &ab, 200, 0.95, &mut stream(11, 2)).unwrap();
        assert!(x.s1.iter().chain(&x.st).all(|&v| v == 0.0), "{x:?}");
        assert!(x.s1_ci.iter().chain(&x.st_ci).all(|&(lo, hi)| lo == 0.0 && hi == 0.0), "{x:?}");
        let note = x.note.as_deref().unwrap_or("");
        assert!(note.contains("A and B do not vary"), "{note}");
    }

    /// Issue 24, defect 2: one stick-slip row among N = 32 of A: a bootstrap resample
    /// without that row has no variance. It counts, as the estimator defines it (0), and
    /// the note gives the fraction; the interval then reaches 0 (before, such resamples
    /// were dropped and the interval was [1.016, 1.049]).
    #[test]
    fn resamples_without_variance_count_and_are_told() {
        let n = 32;
        let (mut a, b) = (vec![0.0; n], vec![0.0; n]);
        a[7] = 1.0;
        let ab: Vec<Vec<f64>> = (0..4).map(|i| if i == 0 { vec![0.0; n] } else { a.clone() }).collect();
        let x = analyze(&a, &b, &ab, 1000, 0.95, &mut stream(11, 2)).unwrap();
        assert!(x.st[0] > 0.9, "{x:?}");
        assert_eq!(x.st_ci[0].0, 0.0, "{x:?}");
        let note = x.note.as_deref().unwrap_or("");
        // (1 - 1/32)^32 = 36% of resamples miss row 7.
        assert!(note.contains("bootstrap resamples") && note.contains("count as 0"), "{note}");
        let share: f64 = note.split('(').nth(1).and_then(|t| t.split('%').next()).unwrap().parse().unwrap();
        assert!((30.0..=43.0).contains(&share), "{note}");
    }
}
