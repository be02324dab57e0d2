//! Natural frequencies of a lumped chain and the Rayleigh damping they set (docs/model.md 4).
//!
//! The generalised problem K phi = w^2 M phi, K tridiagonal and M diagonal, is solved
//! for single eigenvalues by Sturm-sequence bisection on K - lambda M: O(n) per probe,
//! exact to the last few bits, no dense matrix and no allocation.

use crate::chain::Chain;

/// Number of eigenvalues of K phi = lambda M phi below `lambda`: the negative pivots of
/// the LDL^T factorisation of the tridiagonal K - lambda M (Sylvester's law of inertia).
fn count_below(diag: &[f64], off: &[f64], mass: &[f64], lambda: f64) -> usize {
    let mut count = 0;
    let mut d = 1.0;
    for i in 0..diag.len() {
        let coupling = if i == 0 { 0.0 } else { off[i - 1] * off[i - 1] / d };
        d = diag[i] - lambda * mass[i] - coupling;
        if d == 0.0 {
            // An exact zero pivot: perturb to the side that keeps the count monotone.
            d = -f64::MIN_POSITIVE;
        }
        if d < 0.0 {
            count += 1;
        }
    }
    count
}

/// The k-th smallest eigenvalue (k from 0) of K phi = lambda M phi for the chain's
/// assembled stiffness and lumped mass, by bisection to round-off.
#[cfg(test)]
fn eigenvalue(chain: &Chain, k: usize) -> f64 {
    let (diag, off) = (chain.stiffness_diagonal(), chain.stiffness_off_diagonal());
    eigenvalue_of(&diag, &off, &chain.mass, k)
}

fn eigenvalue_of(diag: &[f64], off: &[f64], mass: &[f64], k: usize) -> f64 {
    assert!(k < diag.len(), "the chain has only {} modes", diag.len());
    // Gershgorin bound on M^-1/2 K M^-1/2.
    let mut hi: f64 = 0.0;
    for i in 0..diag.len() {
        let mut row = diag[i].abs() / mass[i];
        if i > 0 {
            row += off[i - 1].abs() / (mass[i] * mass[i - 1]).sqrt();
        }
        if i + 1 < diag.len() {
            row += off[i].abs() / (mass[i] * mass[i + 1]).sqrt();
        }
        hi = hi.max(row);
    }
    let mut lo = 0.0;
    hi *= 1.0 + 1e-12;
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return mid;
        }
        if count_below(diag, off, mass, mid) > k {
            hi = mid;
        } else {
            lo = mid;
        }
    }
}

/// Natural angular frequencies w_k (rad/s) of the `count` lowest modes of the chain.
pub fn natural_frequencies_rad_s(chain: &Chain, count: usize) -> Vec<f64> {
    let (diag, off) = (chain.stiffness_diagonal(), chain.stiffness_off_diagonal());
    (0..count.min(chain.len())).map(|k| eigenvalue_of(&diag, &off, &chain.mass, k).sqrt()).collect()
}

/// Rayleigh coefficients C = alpha M + beta K.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rayleigh {
    /// Mass-proportional coefficient alpha, 1/s.
    pub alpha: f64,
    /// Stiffness-proportional coefficient beta, s.
    pub beta: f64,
}

impl Rayleigh {
    /// alpha, beta that give damping ratio `zeta` to the two lowest modes of the chain:
    /// alpha = 2 zeta w1 w2 / (w1 + w2), beta = 2 zeta / (w1 + w2); with one mode,
    /// alpha = 2 zeta w1 and beta = 0.
    pub fn for_chain(chain: &Chain, zeta: f64) -> Rayleigh {
        if zeta == 0.0 {
            return Rayleigh { alpha: 0.0, beta: 0.0 };
        }
        let w = natural_frequencies_rad_s(chain, 2);
        match w[..] {
            [w1] => Rayleigh { alpha: 2.0 * zeta * w1, beta: 0.0 },
            [w1, w2] => Rayleigh { alpha: 2.0 * zeta * w1 * w2 / (w1 + w2), beta: 2.0 * zeta / (w1 + w2) },
            _ => unreachable!("a chain has at least one mode"),
        }
    }

    /// Damping ratio this pair gives a mode of angular frequency `w`: alpha/(2w) + beta w/2.
    #[cfg(test)]
    fn ratio_at(&self, w: f64) -> f64 {
        self.alpha / (2.0 * w) + self.beta * w / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_mass_chain_matches_its_characteristic_polynomial() {
        // k = [1, 1], m = [1, 1]: K = [[2, -1], [-1, 1]], lambda = (3 -+ sqrt 5) / 2.
        let c = Chain { mass: vec![1.0, 1.0], stiffness: vec![1.0, 1.0] };
        let l0 = eigenvalue(&c, 0);
        let l1 = eigenvalue(&c, 1);
        assert!((l0 - (3.0 - 5f64.sqrt()) / 2.0).abs() < 1e-15, "{l0}");
        assert!((l1 - (3.0 + 5f64.sqrt()) / 2.0).abs() < 4e-15, "{l1}");
    }

    #[test]
    fn rayleigh_damps_the_two_lowest_modes_at_the_ratio() {
        let c = Chain { mass: vec![2.0, 1.0, 3.0, 0.5], stiffness: vec![5.0, 1.0, 2.0, 7.0] };
        let r = Rayleigh::for_chain(&c, 0.05);
        for w in natural_frequencies_rad_s(&c, 2) {
            assert!((r.ratio_at(w) - 0.05).abs() < 1e-14);
        }
        let one = Chain { mass: vec![2.0], stiffness: vec![8.0] };
        let r = Rayleigh::for_chain(&one, 0.1);
        assert_eq!(r, Rayleigh { alpha: 0.4, beta: 0.0 });
    }
}
