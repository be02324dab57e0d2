//! Correlated inputs (docs/study.md section 1): Spearman rank correlations between drawn
//! parameters, imposed on the unit-cube points before the quantile functions, so that
//! every marginal is unchanged. Monte Carlo and Sobol' points go through a Gaussian
//! copula, u -> Phi(L Phi^-1(u)); a Latin hypercube is reordered column by column
//! (Iman and Conover 1982), which keeps its strata.
//!
//! A Gaussian copula with Pearson correlation r has Spearman correlation
//! (6 / pi) asin(r / 2), so a target rank correlation rho is imposed as
//! r = 2 sin(pi rho / 6).

use rand::seq::SliceRandom;

use crate::dist::{normal_cdf, normal_quantile};
use crate::error::StudyError;

/// The lower Cholesky factor of the normal scores' correlation matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Copula {
    d: usize,
    /// Row-major d x d, lower triangular.
    lower: Vec<f64>,
}

/// The Pearson correlation of a Gaussian copula with Spearman correlation `rho`.
pub fn pearson_of_spearman(rho: f64) -> f64 {
    2.0 * (std::f64::consts::PI * rho / 6.0).sin()
}

/// The lower Cholesky factor of the symmetric `d` x `d` matrix `a`, or the first column
/// at which it is not positive definite.
fn cholesky(a: &[f64], d: usize) -> Result<Vec<f64>, usize> {
    let mut l = vec![0.0; d * d];
    for j in 0..d {
        let mut diagonal = a[j * d + j];
        for k in 0..j {
            diagonal -= l[j * d + k] * l[j * d + k];
        }
        // A pivot this small leaves the factor at the mercy of round-off.
        if diagonal <= 1e-10 {
            return Err(j);
        }
        let pivot = diagonal.sqrt();
        l[j * d + j] = pivot;
        for i in j + 1..d {
            let mut s = a[i * d + j];
            for k in 0..j {
                s -= l[i * d + k] * l[j * d + k];
            }
            l[i * d + j] = s / pivot;
        }
    }
    Ok(l)
}

impl Copula {
    /// The copula of `pairs` (written at `at`) between the parameters named `names`,
    /// checked: each pair names two different parameters of the design, once, with a
    /// correlation strictly between -1 and 1, and the whole matrix is positive definite.
    /// `None` when there are no pairs.
    pub fn new(
        pairs: &[(String, String, f64)],
        names: &[&str],
        at: &str,
    ) -> Result<Option<Copula>, StudyError> {
        if pairs.is_empty() {
            return Ok(None);
        }
        let d = names.len();
        let mut target = vec![0.0; d * d];
        for i in 0..d {
            target[i * d + i] = 1.0;
        }
        let mut given: Vec<(usize, usize, usize)> = Vec::new();
        for (k, (a, b, rho)) in pairs.iter().enumerate() {
            let here = format!("{at}.{k}");
            let index = |name: &str| {
                names.iter().position(|n| *n == name).ok_or_else(|| {
                    let hint = crate::words::nearest(name, names.iter().copied())
                        .map_or(String::new(), |n| format!("did you mean `{n}`? "));
                    StudyError::invalid(
                        here.clone(),
                        format!(
                            "`{name}` is not a parameter of this design; {hint}(its parameters: {})",
                            names.join(", ")
                        ),
                    )
                })
            };
            let (i, j) = (index(a)?, index(b)?);
            if i == j {
                return Err(StudyError::invalid(
                    here,
                    format!("pairs `{a}` with itself: a correlation is between two parameters"),
                ));
            }
            if !(rho.is_finite() && rho.abs() < 1.0) {
                return Err(StudyError::invalid(
                    here,
                    format!(
                        "the correlation of `{a}` and `{b}` must lie strictly between -1 and 1, got {rho}"
                    ),
                ));
            }
            if let Some(&(_, _, first)) = given.iter().find(|&&(p, q, _)| (p, q) == (i.min(j), i.max(j))) {
                return Err(StudyError::invalid(
                    here,
                    format!("the pair `{a}`, `{b}` is given twice (also at {at}.{first})"),
                ));
            }
            given.push((i.min(j), i.max(j), k));
            let r = pearson_of_spearman(*rho);
            target[i * d + j] = r;
            target[j * d + i] = r;
        }
        let lower = cholesky(&target, d).map_err(|column| {
            // The pairs among the parameters up to the one where the factorisation broke
            // down (those whose correlations cannot hold together), the strongest first.
            let mut culprits: Vec<&(usize, usize, usize)> =
                given.iter().filter(|&&(_, q, _)| q <= column).collect();
            culprits.sort_by(|x, y| pairs[y.2].2.abs().total_cmp(&pairs[x.2].2.abs()));
            let named: Vec<String> = culprits
                .iter()
                .map(|&&(_, _, k)| format!("`{}`-`{}` {} ({at}.{k})", pairs[k].0, pairs[k].1, pairs[k].2))
                .collect();
            StudyError::invalid(
                at,
                format!(
                    "these correlations cannot hold together (the matrix is not positive definite once `{}` \
                     joins): {}; weaken one of them",
                    names[column],
                    named.join(", ")
                ),
            )
        })?;
        Ok(Some(Copula { d, lower }))
    }

    /// The unit-cube point `u` correlated by the Gaussian copula, in place.
    pub fn correlate(&self, u: &mut [f64]) {
        debug_assert_eq!(u.len(), self.d);
        // Phi^-1 stays finite at a coordinate of 0 (a Monte Carlo draw can be).
        let z: Vec<f64> = u.iter().map(|&x| normal_quantile(x.max(f64::MIN_POSITIVE))).collect();
        for (i, out) in u.iter_mut().enumerate() {
            let row = &self.lower[i * self.d..i * self.d + i + 1];
            let y: f64 = row.iter().zip(&z).map(|(l, z)| l * z).sum();
            // Strictly below 1, as every design's coordinates are.
            *out = normal_cdf(y).min(1.0 - f64::EPSILON / 2.0);
        }
    }

    /// Reorders each column of the `n` x d Latin hypercube `points` (row-major) so that
    /// its ranks follow normal scores carrying the target correlation (Iman-Conover):
    /// each column keeps its values, hence its strata. `rng` permutes the scores.
    pub fn reorder(&self, points: &mut [f64], n: usize, rng: &mut impl rand::Rng) {
        let d = self.d;
        if n < 2 {
            return;
        }
        // Van der Waerden scores, independently permuted in each column.
        let scores: Vec<f64> = (0..n).map(|k| normal_quantile((k + 1) as f64 / (n + 1) as f64)).collect();
        let mut s = vec![0.0; n * d];
        for j in 0..d {
            let mut column = scores.clone();
            column.shuffle(rng);
            for (r, v) in column.into_iter().enumerate() {
                s[r * d + j] = v;
            }
        }
        // Their sample correlation (mean 0 by symmetry of the scores), factored.
        let mut c = vec![0.0; d * d];
        for r in 0..n {
            let row = &s[r * d..(r + 1) * d];
            for i in 0..d {
                for j in 0..=i {
                    c[i * d + j] += row[i] * row[j];
                }
            }
        }
        let norm: Vec<f64> = (0..d).map(|i| c[i * d + i].sqrt()).collect();
        for i in 0..d {
            for j in 0..=i {
                let v = c[i * d + j] / (norm[i] * norm[j]);
                c[i * d + j] = v;
                c[j * d + i] = v;
            }
        }
        // The random permutations are rarely near-singular; when they are, the scores are
        // used as drawn (their correlation is then imposed without removing theirs).
        let q = cholesky(&c, d).unwrap_or_else(|_| {
            let mut identity = vec![0.0; d * d];
            (0..d).for_each(|i| identity[i * d + i] = 1.0);
            identity
        });
        // t = L Q^-1 s, row by row: y solves Q y = s (forward substitution).
        let mut t = vec![0.0; n * d];
        let mut y = vec![0.0; d];
        for r in 0..n {
            for i in 0..d {
                let mut v = s[r * d + i];
                for k in 0..i {
                    v -= q[i * d + k] * y[k];
                }
                y[i] = v / q[i * d + i];
            }
            for i in 0..d {
                t[r * d + i] = (0..=i).map(|k| self.lower[i * d + k] * y[k]).sum();
            }
        }
        // Each column of the hypercube takes the rank order of its column of t.
        let mut order: Vec<usize> = (0..n).collect();
        let mut values = vec![0.0; n];
        for j in 0..d {
            for (r, v) in values.iter_mut().enumerate() {
                *v = points[r * d + j];
            }
            values.sort_by(f64::total_cmp);
            order.sort_by(|&a, &b| t[a * d + j].total_cmp(&t[b * d + j]).then(a.cmp(&b)));
            for (rank, &r) in order.iter().enumerate() {
                points[r * d + j] = values[rank];
            }
        }
    }
}

/// Uniforms for tests: `n` draws of a seeded stream.
#[cfg(test)]
fn uniforms(n: usize, seed: u64) -> Vec<f64> {
    use rand::RngExt;
    let mut rng = crate::rng::stream(seed, 0);
    (0..n).map(|_| rng.random::<f64>()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pairs(list: &[(&str, &str, f64)]) -> Vec<(String, String, f64)> {
        list.iter().map(|(a, b, r)| (a.to_string(), b.to_string(), *r)).collect()
    }

    #[test]
    fn cholesky_factors_and_finds_where_definiteness_fails() {
        let a = [4.0, 2.0, 2.0, 3.0];
        let l = cholesky(&a, 2).unwrap();
        assert_eq!(l, vec![2.0, 0.0, 1.0, 2f64.sqrt()]);
        // Three parameters each correlated 0.9 with the next but -0.9 end to end.
        let bad = [1.0, 0.9, -0.9, 0.9, 1.0, 0.9, -0.9, 0.9, 1.0];
        assert_eq!(cholesky(&bad, 3), Err(2));
    }

    #[test]
    fn bad_pairs_are_refused_with_their_place() {
        let names = ["a", "b", "c"];
        let e = |list: &[(&str, &str, f64)]| {
            Copula::new(&pairs(list), &names, "random.correlation").unwrap_err().to_string()
        };
        assert!(e(&[("a", "bb", 0.5)]).starts_with("random.correlation.0: `bb` is not a parameter"));
        assert!(e(&[("a", "a", 0.5)]).contains("with itself"));
        assert!(e(&[("a", "b", 1.0)]).contains("strictly between -1 and 1"));
        assert!(e(&[("a", "b", 0.5), ("b", "a", 0.2)]).starts_with("random.correlation.1: the pair"));
        let m = e(&[("a", "b", 0.9), ("b", "c", 0.9), ("a", "c", -0.9)]);
        assert!(m.starts_with("random.correlation: these correlations cannot hold together"), "{m}");
        assert!(m.contains("`a`-`c` -0.9 (random.correlation.2)"), "{m}");
        assert!(Copula::new(&[], &names, "x").unwrap().is_none());
    }

    #[test]
    fn the_gaussian_copula_keeps_uniform_marginals() {
        let c = Copula::new(&pairs(&[("a", "b", 0.7)]), &["a", "b"], "x").unwrap().unwrap();
        let u = uniforms(2 * 4000, 3);
        let mut first = Vec::new();
        let mut second = Vec::new();
        for p in u.chunks(2) {
            let mut p = p.to_vec();
            c.correlate(&mut p);
            assert!(p.iter().all(|&x| (0.0..1.0).contains(&x)));
            first.push(p[0]);
            second.push(p[1]);
        }
        // The first coordinate is untouched; the second stays uniform (its mean and
        // variance) while taking the correlation.
        let moved = first.iter().zip(u.chunks(2)).map(|(a, p)| (a - p[0]).abs()).fold(0.0, f64::max);
        assert!(moved < 1e-12, "the first coordinate moved by {moved}");
        let mean = second.iter().sum::<f64>() / 4000.0;
        let var = second.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 4000.0;
        assert!((mean - 0.5).abs() < 0.02 && (var - 1.0 / 12.0).abs() < 0.005, "{mean} {var}");
    }
}
