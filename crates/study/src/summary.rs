//! summary.parquet: the statistics of every grid point, each with its count and, where
//! the sample count allows one, its 95% interval (docs/study.md section 2).
//!
//! - `stick_slip_probability` with the Wilson score interval `_lo`, `_hi`;
//! - for every summarised metric: `_n` (the samples the statistics used), `_mean`,
//!   `_std` (ddof 1), `_p05`, `_p50`, `_p95` (type 7, numpy's default "linear"), and
//!   distribution-free intervals for the median and p95 from order statistics
//!   (`_p50_lo`, `_p50_hi`, `_p95_lo`, `_p95_hi`), null where the count is too small.

use polars::prelude::*;

use crate::columns::{self, SUMMARISED, stat};
use crate::design::Plan;
use crate::dist::normal_quantile;
use crate::dist::quantile;
use crate::tables::{index_column, param_column, read_indices, runs_numbers, runs_strings};

/// The confidence of every interval in the summary.
pub const CONFIDENCE: f64 = 0.95;

/// Wilson's score interval for `k` successes in `n` trials at confidence `c`; `None`
/// for no trial.
pub fn wilson(k: u64, n: u64, c: f64) -> Option<(f64, f64)> {
    if n == 0 {
        return None;
    }
    let (k, n) = (k as f64, n as f64);
    let z = normal_quantile(0.5 + c / 2.0);
    let p = k / n;
    let z2n = z * z / n;
    let centre = (p + z2n / 2.0) / (1.0 + z2n);
    let half = z * (p * (1.0 - p) / n + z2n / (4.0 * n)).sqrt() / (1.0 + z2n);
    // At k = 0 and k = n the bounds are exactly 0 and 1; round-off must not move them.
    let lo = if k == 0.0 { 0.0 } else { (centre - half).clamp(0.0, p) };
    let hi = if k == n { 1.0 } else { (centre + half).clamp(p, 1.0) };
    Some((lo, hi))
}

/// The ranks (1-based) of the order statistics that bound the q-quantile with
/// probability at least `c`, whatever the distribution: the largest l and smallest u
/// with P(B <= l - 1) <= (1 - c) / 2 and P(B <= u - 1) >= (1 + c) / 2, B ~ Bin(n, q).
/// `None` when n is too small for such ranks within 1..n.
pub fn order_statistic_ranks(n: usize, q: f64, c: f64) -> Option<(usize, usize)> {
    if n == 0 {
        return None;
    }
    let tail = (1.0 - c) / 2.0;
    // P(B <= k) for k = 0..n-1, by the pmf's recurrence in logs (no underflow to a wrong
    // answer: terms below 1e-308 are negligible against the tail).
    let (lq, lp) = (q.ln(), (1.0 - q).ln());
    let mut log_pmf = n as f64 * lp;
    let mut cdf = 0.0;
    let mut lower = None;
    for k in 0..n {
        cdf += log_pmf.exp();
        // cdf = P(B <= k): rank l = k + 1 qualifies while it stays within the tail.
        if cdf <= tail {
            lower = Some(k + 1);
        }
        if cdf >= 1.0 - tail {
            // u = k + 1; without an l (P(B = 0) above the tail) there is no interval.
            return lower.map(|l| (l, k + 1));
        }
        log_pmf += ((n - k) as f64 / (k + 1) as f64).ln() + lq - lp;
    }
    None
}

/// Statistics of one metric at one grid point.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// Values used.
    pub n: u64,
    /// Mean.
    pub mean: Option<f64>,
    /// Standard deviation, ddof 1.
    pub std: Option<f64>,
    /// p05, p50, p95.
    pub quantiles: [Option<f64>; 3],
    /// The median's interval.
    pub p50_ci: Option<(f64, f64)>,
    /// The p95's interval.
    pub p95_ci: Option<(f64, f64)>,
}

impl Stats {
    /// The statistics of `values` (any order).
    pub fn of(mut values: Vec<f64>) -> Stats {
        values.sort_by(f64::total_cmp);
        let n = values.len();
        let mean = (n > 0).then(|| values.iter().sum::<f64>() / n as f64);
        let std = mean
            .filter(|_| n > 1)
            .map(|m| (values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64).sqrt());
        let ci =
            |q: f64| order_statistic_ranks(n, q, CONFIDENCE).map(|(l, u)| (values[l - 1], values[u - 1]));
        Stats {
            n: n as u64,
            mean,
            std,
            quantiles: [0.05, 0.5, 0.95].map(|q| quantile(&values, q)),
            p50_ci: ci(0.5),
            p95_ci: ci(0.95),
        }
    }
}

/// Readers of [`Stats`] for the statistics of `columns::STATISTICS` after `n`, in order.
pub(crate) const GETTERS: [fn(&Stats) -> Option<f64>; 9] = [
    |s| s.mean,
    |s| s.std,
    |s| s.quantiles[0],
    |s| s.quantiles[1],
    |s| s.p50_ci.map(|c| c.0),
    |s| s.p50_ci.map(|c| c.1),
    |s| s.quantiles[2],
    |s| s.p95_ci.map(|c| c.0),
    |s| s.p95_ci.map(|c| c.1),
];

/// summary.parquet, and the warnings a reader of it should see: one row per grid point
/// (runs must be sorted by sample, so that grid points are contiguous).
pub fn summary_frame(plan: &Plan, runs: &DataFrame) -> PolarsResult<(DataFrame, Vec<String>)> {
    let grid_point = read_indices(runs, columns::GRID_POINT)?;
    let status = runs_strings(runs, columns::STATUS)?;
    let regime = runs_strings(runs, columns::REGIME)?;
    let metrics: Vec<Vec<Option<f64>>> =
        SUMMARISED.iter().map(|m| runs_numbers(runs, m)).collect::<PolarsResult<_>>()?;
    let groups = plan.grid_points as usize;
    let mut bounds = vec![(0usize, 0usize); groups];
    let mut start = 0;
    for i in 1..=grid_point.len() {
        if i == grid_point.len() || grid_point[i] != grid_point[start] {
            bounds[grid_point[start] as usize] = (start, i);
            start = i;
        }
    }

    let mut samples = Vec::with_capacity(groups);
    let mut failed = Vec::with_capacity(groups);
    let (mut probability, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new());
    let mut stats: Vec<Vec<Stats>> = vec![Vec::with_capacity(groups); SUMMARISED.len()];
    let mut warnings = Vec::new();
    for (g, &(a, b)) in bounds.iter().enumerate() {
        let ok: Vec<usize> = (a..b).filter(|&i| status[i].as_deref() == Some(columns::OK)).collect();
        let stick_slip: Vec<usize> =
            ok.iter().copied().filter(|&i| regime[i].as_deref() == Some(columns::STICK_SLIP)).collect();
        samples.push((b - a) as u64);
        failed.push((b - a - ok.len()) as u64);
        let (k, n) = (stick_slip.len() as u64, ok.len() as u64);
        probability.push((n > 0).then(|| k as f64 / n as f64));
        let interval = wilson(k, n, CONFIDENCE);
        lo.push(interval.map(|i| i.0));
        hi.push(interval.map(|i| i.1));
        for (m, name) in SUMMARISED.iter().enumerate() {
            // The period over the samples in stick-slip, the others over the ok samples.
            let rows = if *name == columns::PERIOD { &stick_slip } else { &ok };
            let values: Vec<f64> = rows.iter().filter_map(|&i| metrics[m][i]).collect();
            if *name == columns::PERIOD {
                let missing = stick_slip.len() - values.len();
                if missing * 10 > stick_slip.len() {
                    let at: Vec<String> = plan
                        .grid
                        .iter()
                        .zip(plan.grid_values(g as u64))
                        .map(|((p, _), v)| format!("{} = {v}", p.path))
                        .collect();
                    warnings.push(format!(
                        "grid point {g}{}: {missing} of {} stick-slip samples have no period (fewer than two \
                         stick onsets in the metrics window); their period statistics leave them out: \
                         lengthen the window (simulation.duration_s, or simulation.steady.window_s)",
                        if at.is_empty() { String::new() } else { format!(" ({})", at.join(", ")) },
                        stick_slip.len()
                    ));
                }
            }
            stats[m].push(Stats::of(values));
        }
    }

    let mut out: Vec<Column> = vec![index_column(columns::GRID_POINT, 0..groups as u64)];
    for (a, (param, _)) in plan.grid.iter().enumerate() {
        let values: Vec<f64> = (0..groups as u64).map(|g| plan.grid_values(g)[a]).collect();
        out.push(param_column(param, values));
    }
    // Where each grid point sits on each axis, so that readers place cells by index.
    for (a, (param, _)) in plan.grid.iter().enumerate() {
        out.push(index_column(
            &columns::axis_index(&param.path),
            (0..groups as u64).map(|g| plan.grid_indices(g)[a]),
        ));
    }
    let f = |name: &str, values: Vec<Option<f64>>| Column::new(name.into(), values);
    out.push(index_column(columns::SAMPLES, samples));
    out.push(index_column(columns::FAILED_SAMPLES, failed));
    out.push(f(columns::PROBABILITY, probability));
    out.push(f(columns::PROBABILITY_LO, lo));
    out.push(f(columns::PROBABILITY_HI, hi));
    for (name, stats) in SUMMARISED.iter().zip(&stats) {
        out.push(index_column(&stat(name, columns::STATISTICS[0]), stats.iter().map(|s| s.n)));
        let getters = GETTERS;
        for (suffix, get) in columns::STATISTICS[1..].iter().zip(getters) {
            out.push(f(&stat(name, suffix), stats.iter().map(get).collect()));
        }
    }
    Ok((DataFrame::new(groups, out)?, warnings))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wilson's interval against its textbook values (Newcombe 1998, table I: 81 of
    /// 263, 15 of 148, 0 of 20, 1 of 29).
    #[test]
    fn wilson_matches_newcombe() {
        let cases = [
            ((81, 263), (0.2553, 0.3662)),
            ((15, 148), (0.0624, 0.1605)),
            ((0, 20), (0.0, 0.1611)),
            ((1, 29), (0.0061, 0.1718)),
        ];
        for ((k, n), (l, u)) in cases {
            let (a, b) = wilson(k, n, 0.95).unwrap();
            assert!((a - l).abs() < 6e-5 && (b - u).abs() < 6e-5, "{k}/{n}: ({a}, {b}) vs ({l}, {u})");
        }
        assert_eq!(wilson(3, 0, 0.95), None);
        // 8 of 16: the 0.25-0.75 of the issue narrows only to 0.28-0.72.
        let (a, b) = wilson(8, 16, 0.95).unwrap();
        assert!((a - 0.2800).abs() < 1e-4 && (b - 0.7200).abs() < 1e-4, "{a} {b}");
    }

    /// Type 7, as numpy.quantile's default "linear".
    #[test]
    fn quantiles_are_type_7() {
        let x = [1.0, 2.0, 4.0, 8.0, 16.0];
        // numpy.quantile([1, 2, 4, 8, 16], [0.05, 0.5, 0.95]) = [1.2, 4.0, 14.4].
        assert!((quantile(&x, 0.05).unwrap() - 1.2).abs() < 1e-12);
        assert_eq!(quantile(&x, 0.5), Some(4.0));
        assert!((quantile(&x, 0.95).unwrap() - 14.4).abs() < 1e-12);
        assert_eq!(quantile(&[3.0], 0.95), Some(3.0));
        assert_eq!(quantile(&[], 0.5), None);
    }

    /// The order-statistic ranks cover the quantile with at least 95% whatever the
    /// distribution (checked against the binomial sums), and need 6 samples for the
    /// median and 72 for p95.
    #[test]
    fn order_statistic_intervals_cover_and_need_enough_samples() {
        assert_eq!(order_statistic_ranks(5, 0.5, 0.95), None);
        assert!(order_statistic_ranks(6, 0.5, 0.95).is_some());
        assert_eq!(order_statistic_ranks(71, 0.95, 0.95), None);
        assert!(order_statistic_ranks(72, 0.95, 0.95).is_some());
        // The textbook median interval for n = 16: x_(4) to x_(13), coverage 0.9787.
        assert_eq!(order_statistic_ranks(16, 0.5, 0.95), Some((4, 13)));
        for (n, q) in [(6, 0.5), (16, 0.5), (100, 0.5), (1000, 0.5), (72, 0.95), (400, 0.95), (5000, 0.95)] {
            let (l, u) = order_statistic_ranks(n, q, 0.95).unwrap();
            let cdf = |k: usize| -> f64 {
                (0..=k)
                    .map(|i| {
                        let ln_c = libm::lgamma(n as f64 + 1.0)
                            - libm::lgamma(i as f64 + 1.0)
                            - libm::lgamma((n - i) as f64 + 1.0);
                        (ln_c + i as f64 * q.ln() + (n - i) as f64 * (1.0 - q).ln()).exp()
                    })
                    .sum()
            };
            let coverage = cdf(u - 1) - if l > 1 { cdf(l - 2) } else { 0.0 };
            assert!(
                coverage >= 0.95 - 1e-12 && l >= 1 && u <= n && l < u,
                "n {n} q {q}: ({l}, {u}) {coverage}"
            );
            // Equal tails, each at most 2.5%.
            assert!(
                if l > 1 { cdf(l - 2) } else { 0.0 } <= 0.025 + 1e-12 && 1.0 - cdf(u - 1) <= 0.025 + 1e-12
            );
        }
    }

    #[test]
    fn stats_of_a_sample() {
        let s = Stats::of(vec![4.0, 1.0, 3.0, 2.0]);
        assert_eq!(s.n, 4);
        assert_eq!(s.mean, Some(2.5));
        assert!((s.std.unwrap() - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(s.quantiles[1], Some(2.5));
        assert_eq!((s.p50_ci, s.p95_ci), (None, None));
        let one = Stats::of(vec![7.0]);
        assert_eq!((one.mean, one.std), (Some(7.0), None));
        assert_eq!(Stats::of(vec![]), Stats::default());
    }
}
