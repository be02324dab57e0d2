//! Distributions as quantile functions, so that every design method (Monte Carlo, Latin
//! hypercube, Sobol') draws points in the unit cube and maps them the same way, and
//! truncation to [min, max] is exact: u -> F^-1(F(min) + u (F(max) - F(min))).

use crate::error::StudyError;
use crate::params::{Base, Param};
use crate::spec::{Distribution, Study};

/// Standard normal CDF, Phi(x) = erfc(-x / sqrt 2) / 2.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x * std::f64::consts::FRAC_1_SQRT_2)
}

/// Standard normal quantile Phi^-1(p), 0 < p < 1, to round-off: the Abramowitz-Stegun
/// 26.2.23 start (error < 4.5e-4) polished by three Halley steps on erfc.
pub fn normal_quantile(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    // Work in the lower tail for accuracy: Phi(-z) = q.
    let q = p.min(1.0 - p);
    let t = (-2.0 * q.ln()).sqrt();
    let mut z = -(t
        - (2.515517 + 0.802853 * t + 0.010328 * t * t)
            / (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t));
    for _ in 0..3 {
        let density = (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
        let e = (normal_cdf(z) - q) / density;
        z -= e / (1.0 + 0.5 * z * e);
    }
    if p > 0.5 { -z } else { z }
}

/// Which probabilities a truncated normal is drawn in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tail {
    /// Through the CDF Phi (windows that reach below the mean).
    Lower,
    /// Through the survival function 1 - Phi (windows above the mean).
    Upper,
}

/// A checked distribution, ready to map u in [0, 1) to a value.
#[derive(Clone, Debug, PartialEq)]
pub enum Sampler {
    /// min + u (max - min).
    Uniform {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// mu + sigma z, or its exponential for a lognormal, with z the standard normal
    /// quantile of u within the truncation: Phi^-1(start + u width) through the CDF, or
    /// -Phi^-1(start - u width) through the survival function for a window above the
    /// mean.
    Gaussian {
        /// Location (of ln x when `log`).
        mu: f64,
        /// Scale (of ln x when `log`).
        sigma: f64,
        /// Which tail's probabilities the window is drawn in.
        tail: Tail,
        /// The CDF (lower) or survival function (upper) at the window's lower bound.
        start: f64,
        /// The window's probability.
        width: f64,
        /// The window, in the variable's own units (infinite where unbounded).
        bounds: (f64, f64),
        /// Lognormal when true.
        log: bool,
    },
    /// Triangular.
    Triangular {
        /// Lower bound.
        min: f64,
        /// Mode.
        mode: f64,
        /// Upper bound.
        max: f64,
    },
}

fn finite(x: f64, path: &str, field: &str) -> Result<f64, StudyError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(StudyError::invalid(format!("{path}.{field}"), format!("must be a finite number, got {x}")))
    }
}

fn positive(x: f64, path: &str, field: &str) -> Result<f64, StudyError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(StudyError::invalid(format!("{path}.{field}"), format!("must be > 0, got {x}")))
    }
}

fn ordered(min: f64, max: f64, path: &str) -> Result<(), StudyError> {
    if min > max {
        return Err(StudyError::invalid(
            format!("{path}.min"),
            format!("must not exceed max ({max}), got {min}"),
        ));
    }
    Ok(())
}

impl Distribution {
    /// Checks the parameters (`path` is where the distribution was written) and
    /// precomputes the truncation.
    pub fn sampler(&self, path: &str) -> Result<Sampler, StudyError> {
        match *self {
            Distribution::Uniform { min, max } => {
                finite(min, path, "min")?;
                finite(max, path, "max")?;
                ordered(min, max, path)?;
                Ok(Sampler::Uniform { min, max })
            }
            Distribution::Normal { mean, std, min, max } => {
                finite(mean, path, "mean")?;
                positive(std, path, "std")?;
                gaussian(mean, std, min, max, false, path)
            }
            Distribution::Lognormal { median, sigma_ln, mean, std, min, max } => {
                let (mu, sigma) = match (median, sigma_ln, mean, std) {
                    (Some(median), Some(sigma_ln), None, None) => {
                        (positive(median, path, "median")?.ln(), positive(sigma_ln, path, "sigma_ln")?)
                    }
                    (None, None, Some(mean), Some(std)) => {
                        let mean = positive(mean, path, "mean")?;
                        let std = positive(std, path, "std")?;
                        let s2 = (1.0 + (std / mean).powi(2)).ln();
                        (mean.ln() - 0.5 * s2, s2.sqrt())
                    }
                    _ => {
                        return Err(StudyError::invalid(
                            path,
                            "a lognormal takes either {median, sigma_ln} or {mean, std}",
                        ));
                    }
                };
                gaussian(mu, sigma, min, max, true, path)
            }
            Distribution::Triangular { min, mode, max } => {
                finite(min, path, "min")?;
                finite(mode, path, "mode")?;
                finite(max, path, "max")?;
                ordered(min, max, path)?;
                if !(min..=max).contains(&mode) {
                    return Err(StudyError::invalid(
                        format!("{path}.mode"),
                        format!("must lie within [min, max] = [{min}, {max}], got {mode}"),
                    ));
                }
                Ok(Sampler::Triangular { min, mode, max })
            }
        }
    }
}

fn gaussian(
    mu: f64,
    sigma: f64,
    min: Option<f64>,
    max: Option<f64>,
    log: bool,
    path: &str,
) -> Result<Sampler, StudyError> {
    if let Some(m) = min {
        finite(m, path, "min")?;
    }
    if let Some(m) = max {
        finite(m, path, "max")?;
    }
    if let (Some(a), Some(b)) = (min, max) {
        ordered(a, b, path)?;
        // min = max is that one value, as for every distribution (where the support
        // holds it: a lognormal's is above 0).
        if a == b {
            if log && a <= 0.0 {
                return Err(StudyError::invalid(
                    format!("{path}.min"),
                    format!("a lognormal's values are > 0: min = max = {a} is none of them"),
                ));
            }
            return Ok(Sampler::Uniform { min: a, max: a });
        }
    }
    // The window in standard units; a lognormal's bound at or below 0 is no bound.
    let standard = |x: f64| {
        if log { if x <= 0.0 { f64::NEG_INFINITY } else { (x.ln() - mu) / sigma } } else { (x - mu) / sigma }
    };
    let a = min.map_or(f64::NEG_INFINITY, standard);
    let b = max.map_or(f64::INFINITY, standard);
    // A window above the mean is drawn through the survival function, as SciPy's
    // truncnorm does: its probabilities are small numbers, known to full precision,
    // where 1 - (a number near 1) would keep only a few digits.
    let (tail, start, width) = if a > 0.0 {
        let (q_lo, q_hi) = (normal_cdf(-a), normal_cdf(-b));
        (Tail::Upper, q_lo, q_lo - q_hi)
    } else {
        let (p_lo, p_hi) = (normal_cdf(a), normal_cdf(b));
        (Tail::Lower, p_lo, p_hi - p_lo)
    };
    // Below the smallest normal double the quantile function has no precision left.
    if width.is_nan() || width < f64::MIN_POSITIVE {
        return Err(StudyError::invalid(
            path,
            format!(
                "the truncation [{}, {}] holds a probability of {width:e} of this distribution, \
                 too far in its tail to draw from (at least {:e} is needed)",
                min.map_or("-inf".into(), |v| v.to_string()),
                max.map_or("inf".into(), |v| v.to_string()),
                f64::MIN_POSITIVE
            ),
        ));
    }
    let bounds = (min.unwrap_or(f64::NEG_INFINITY), max.unwrap_or(f64::INFINITY));
    Ok(Sampler::Gaussian { mu, sigma, tail, start, width, bounds, log })
}

impl Sampler {
    /// The probability density at `x` (0 outside the support; a point mass, min = max,
    /// has density 1 at its value, so that it cancels from every ratio of densities).
    pub fn density(&self, x: f64) -> f64 {
        match *self {
            Sampler::Uniform { min, max } if min == max => f64::from(x == min),
            Sampler::Uniform { min, max } => {
                if (min..=max).contains(&x) {
                    1.0 / (max - min)
                } else {
                    0.0
                }
            }
            Sampler::Gaussian { mu, sigma, width, bounds, log, .. } => {
                if !(bounds.0..=bounds.1).contains(&x) || (log && x <= 0.0) {
                    return 0.0;
                }
                let (z, jacobian) =
                    if log { ((x.ln() - mu) / sigma, 1.0 / x) } else { ((x - mu) / sigma, 1.0) };
                (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt() / sigma * jacobian / width
            }
            Sampler::Triangular { min, mode, max } => {
                if min == max {
                    return f64::from(x == min);
                }
                if !(min..=max).contains(&x) {
                    0.0
                } else if x < mode {
                    2.0 * (x - min) / ((max - min) * (mode - min))
                } else if x > mode {
                    2.0 * (max - x) / ((max - min) * (max - mode))
                } else {
                    2.0 / (max - min)
                }
            }
        }
    }

    /// A scale of the distribution: half the width of its central 68.3% (the standard
    /// deviation of a normal), never 0 but for a point mass.
    pub fn scale(&self) -> f64 {
        0.5 * (self.quantile(0.841_344_746) - self.quantile(0.158_655_254))
    }

    /// The value at unit-cube coordinate `u` in [0, 1).
    pub fn quantile(&self, u: f64) -> f64 {
        match *self {
            Sampler::Uniform { min, max } => min + u * (max - min),
            Sampler::Gaussian { mu, sigma, tail, start, width, bounds, log } => {
                // The smallest positive double keeps the quantile finite at the ends.
                let tiny = f64::MIN_POSITIVE * f64::EPSILON;
                let z = match tail {
                    Tail::Lower => normal_quantile((start + u * width).clamp(tiny, 1.0 - f64::EPSILON / 2.0)),
                    Tail::Upper => -normal_quantile((start - u * width).max(tiny)),
                };
                let x = mu + sigma * z;
                let x = if log { x.exp() } else { x };
                // Round-off never puts a draw outside its window (min <= max is checked).
                x.max(bounds.0).min(bounds.1)
            }
            Sampler::Triangular { min, mode, max } => {
                let width = max - min;
                if width == 0.0 {
                    return min;
                }
                let split = (mode - min) / width;
                if u < split {
                    min + (u * width * (mode - min)).sqrt()
                } else {
                    max - ((1.0 - u) * width * (max - mode)).sqrt()
                }
            }
        }
    }
}

/// The drawn parameters of `parameters` (written under `at`), checked: each resolves,
/// is not an integer field and is not also a grid axis.
pub fn drawn(
    study: &Study,
    base: &Base,
    parameters: &crate::spec::OrderedMap<crate::spec::Distribution>,
    at: &str,
) -> Result<Vec<(Param, Sampler)>, StudyError> {
    let mut params = Vec::new();
    for (path, dist) in parameters.iter() {
        let here = format!("{at}.{path}");
        if study.grid.iter().any(|(g, _)| g == path) {
            return Err(StudyError::invalid(
                here,
                format!("`{path}` is also a grid axis; vary it in one place only"),
            ));
        }
        let param = base.resolve(path, at)?;
        if !param.is_continuous() {
            return Err(StudyError::invalid(
                here,
                format!(
                    "`{path}` is an integer field and cannot be drawn from a distribution; put it in `grid`"
                ),
            ));
        }
        params.push((param, dist.sampler(&here)?));
    }
    Ok(params)
}

/// The type-7 quantile (numpy's "linear") of sorted values: x[h] interpolated at
/// h = (n - 1) q. `None` for no value.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let h = (n - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_quantile_inverts_the_cdf_to_round_off() {
        for &p in &[1e-300, 1e-12, 0.001, 0.025, 0.3, 0.5, 0.7, 0.975, 0.999, 1.0 - 1e-12] {
            let z = normal_quantile(p);
            let back = normal_cdf(z);
            let err =
                if p < 0.5 { (back - p).abs() / p } else { ((1.0 - back) - (1.0 - p)).abs() / (1.0 - p) };
            assert!(err < 1e-9, "p {p}: z {z}, back {back}, err {err:e}");
        }
        assert!((normal_quantile(0.975) - 1.959963984540054).abs() < 1e-13);
        assert!(normal_quantile(0.5).abs() < 1e-15);
    }

    /// The densities integrate to 1 over their support and vanish outside it, and the
    /// lognormal's carries its Jacobian 1/x (checked by the trapezoid rule).
    #[test]
    fn densities_integrate_to_one() {
        let cases = [
            Distribution::Uniform { min: 0.3, max: 0.7 },
            Distribution::Normal { mean: 0.5, std: 0.05, min: Some(0.45), max: Some(0.7) },
            Distribution::Lognormal {
                median: Some(5400.0),
                sigma_ln: Some(0.1),
                mean: None,
                std: None,
                min: None,
                max: Some(6000.0),
            },
            Distribution::Triangular { min: 1.0, mode: 2.0, max: 4.0 },
        ];
        for d in cases {
            let s = d.sampler("p").unwrap();
            let (lo, hi) = (s.quantile(0.0) - 1.0, s.quantile(1.0 - 1e-15) + 1.0);
            let n = 400_000;
            let h = (hi - lo) / n as f64;
            let total: f64 = (0..=n).map(|i| s.density(lo + i as f64 * h) * h).sum();
            assert!((total - 1.0).abs() < 2e-3, "{d:?}: {total}");
            assert_eq!(s.density(lo - 1.0), 0.0);
        }
    }

    #[test]
    fn truncated_normal_stays_within_its_bounds() {
        let d = Distribution::Normal { mean: 0.5, std: 0.05, min: Some(0.45), max: Some(0.7) };
        let s = d.sampler("p").unwrap();
        assert!((s.quantile(0.0) - 0.45).abs() < 1e-12);
        assert!((s.quantile(1.0 - 1e-16) - 0.7).abs() < 1e-6);
        let mid = s.quantile(0.5);
        assert!(mid > 0.45 && mid < 0.7);
    }

    /// Issue 11: a window deep in the upper tail is drawn through the survival
    /// function, to 1e-12 sigma of SciPy's truncnorm.ppf at the same points (values from
    /// SciPy 1.x, `truncnorm.ppf(u, a, b)`), at 8 sigma and beyond too; its mirror image
    /// likewise. It used to be off by 4e-2 sigma at 7 sigma, and to refuse 8.3 sigma.
    #[test]
    fn deep_tails_match_scipy_truncnorm() {
        let inf = f64::INFINITY;
        let cases: [((f64, f64), [f64; 4]); 7] = [
            ((6.0, inf), [6.017085062660678, 6.111565061813439, 6.363414284520762, 7.036366493709704]),
            ((8.0, inf), [8.012963049607274, 8.084911007391545, 8.2788033416912, 8.810652760920766]),
            ((8.3, inf), [8.312508097800421, 8.381955091578632, 8.569305065990973, 9.084567898840247]),
            ((7.0, 9.0), [7.014746492023456, 7.096472643454135, 7.3157421698095115, 7.910680825431226]),
            ((-inf, -8.0), [-8.2788033416912, -8.084911007391545, -8.012963049607274, -8.00012319264935]),
            ((-1.0, 2.0), [-0.704647821094745, 0.17116391801782482, 1.2557153641502152, 1.985063085944169]),
            ((30.0, inf), [30.00350792324418, 30.023070467827313, 30.076570337034944, 30.2291304309514]),
        ];
        let (mean, std) = (3.0, 2.0);
        for ((a, b), want) in cases {
            let bound = |z: f64| z.is_finite().then_some(mean + std * z);
            let s = Distribution::Normal { mean, std, min: bound(a), max: bound(b) }.sampler("p").unwrap();
            for (u, z) in [0.1, 0.5, 0.9, 0.999].into_iter().zip(want) {
                let got = (s.quantile(u) - mean) / std;
                assert!((got - z).abs() < 1e-12, "[{a}, {b}] at u = {u}: {got} vs SciPy's {z}");
            }
            if a.is_finite() {
                let at = (s.quantile(0.0) - mean) / std;
                assert!(at >= a && at - a < 1e-12, "[{a}, {b}]: {at}");
            }
        }
    }

    /// Issue 11: a window whose probability is subnormal is refused with the field named
    /// (it used to pass and then panic in every sample); nothing in `quantile` panics.
    #[test]
    fn windows_too_far_in_the_tail_are_refused_and_nothing_panics() {
        let e = Distribution::Normal { mean: 0.0, std: 1.0, min: None, max: Some(-37.8) }
            .sampler("random.parameters.bit.friction")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("random.parameters.bit.friction: the truncation [-inf, -37.8]"), "{e}");
        assert!(
            Distribution::Normal { mean: 0.0, std: 1.0, min: Some(37.8), max: None }.sampler("p").is_err()
        );
        let s =
            Distribution::Normal { mean: 0.0, std: 1.0, min: Some(37.0), max: None }.sampler("p").unwrap();
        for u in [0.0, 0.5, 1.0 - 1e-16, 1.0] {
            let x = s.quantile(u);
            assert!(x.is_finite() && x >= 37.0, "{u}: {x}");
        }
        let s =
            Distribution::Normal { mean: 0.0, std: 1.0, min: None, max: Some(-37.0) }.sampler("p").unwrap();
        for u in [0.0, 1e-300, 0.5, 1.0 - 1e-16] {
            let x = s.quantile(u);
            assert!(x.is_finite() && x <= -37.0, "{u}: {x}");
        }
    }

    #[test]
    fn lognormal_by_mean_and_std_has_that_mean() {
        let d = Distribution::Lognormal {
            median: None,
            sigma_ln: None,
            mean: Some(10.0),
            std: Some(2.0),
            min: None,
            max: None,
        };
        let s = d.sampler("p").unwrap();
        let n = 200_000;
        let mean: f64 = (0..n).map(|i| s.quantile((i as f64 + 0.5) / n as f64)).sum::<f64>() / n as f64;
        assert!((mean - 10.0).abs() < 1e-3, "{mean}");
        let by_median = Distribution::Lognormal {
            median: Some(5400.0),
            sigma_ln: Some(0.1),
            mean: None,
            std: None,
            min: None,
            max: None,
        };
        assert!((by_median.sampler("p").unwrap().quantile(0.5) - 5400.0).abs() < 1e-9);
    }

    #[test]
    fn triangular_quantile_hits_its_mode_and_ends() {
        let s = Distribution::Triangular { min: 1.0, mode: 2.0, max: 5.0 }.sampler("p").unwrap();
        assert_eq!(s.quantile(0.0), 1.0);
        assert!((s.quantile(0.25) - 2.0).abs() < 1e-12);
        assert!((s.quantile(1.0) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn impossible_parameters_are_named() {
        let bad = |d: Distribution| d.sampler("random.parameters.bit.friction").unwrap_err().to_string();
        assert_eq!(
            bad(Distribution::Normal { mean: 0.5, std: -0.05, min: None, max: None }),
            "random.parameters.bit.friction.std: must be > 0, got -0.05"
        );
        assert!(bad(Distribution::Uniform { min: 2.0, max: 1.0 }).contains(".min: must not exceed max"));
        assert!(bad(Distribution::Triangular { min: 0.0, mode: 3.0, max: 2.0 }).contains(".mode"));
        assert!(
            bad(Distribution::Normal { mean: 0.0, std: 1.0, min: Some(40.0), max: Some(50.0) })
                .contains("too far in its tail")
        );
    }

    /// Issue 24, defect 6: min = max is the one value, for every distribution whose
    /// support holds it (a uniform took it; a normal or lognormal was refused as "too far
    /// in its tail").
    #[test]
    fn min_equal_to_max_is_that_value_for_every_distribution() {
        let cases = [
            Distribution::Uniform { min: 0.5, max: 0.5 },
            Distribution::Normal { mean: 0.4, std: 0.05, min: Some(0.5), max: Some(0.5) },
            Distribution::Normal { mean: 0.5, std: 0.05, min: Some(0.5), max: Some(0.5) },
            Distribution::Lognormal {
                median: Some(0.3),
                sigma_ln: Some(0.1),
                mean: None,
                std: None,
                min: Some(0.5),
                max: Some(0.5),
            },
            Distribution::Triangular { min: 0.5, mode: 0.5, max: 0.5 },
        ];
        for d in cases {
            let sampler = d.sampler("p").unwrap_or_else(|e| panic!("{d:?}: {e}"));
            for u in [0.0, 0.3, 0.999] {
                assert_eq!(sampler.quantile(u), 0.5, "{d:?} at {u}");
            }
        }
        let bad = Distribution::Lognormal {
            median: Some(1.0),
            sigma_ln: Some(0.1),
            mean: None,
            std: None,
            min: Some(-1.0),
            max: Some(-1.0),
        };
        let e = bad.sampler("p").unwrap_err().to_string();
        assert!(e.contains("p.min") && e.contains("> 0"), "{e}");
    }
}
