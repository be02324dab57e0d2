//! Sobol' points with the Joe-Kuo direction numbers (new-joe-kuo-6.21201, S. Joe and
//! F. Y. Kuo, SIAM J. Sci. Comput. 30, 2635-2654, 2008), in Gray-code order, computed
//! for any index directly (random access, so a sample's point depends on its index only).
//!
//! The sequence starts at the origin: points are (0, 0), (0.5, 0.5), (0.75, 0.25),
//! (0.25, 0.75), ... The study uses the zero point and shifts every coordinate by
//! 1 / (2N) for N = 2^m points, so that each one-dimensional projection is the midpoint
//! set of N equal strata and no point falls on a distribution's infinite tail.

/// Bits of each coordinate.
const BITS: usize = 32;

/// (s, a, m_1..m_s) for dimensions 2..=21 of new-joe-kuo-6.21201 (dimension 1 is the
/// van der Corput sequence).
const JOE_KUO: [(u32, u32, &[u32]); 20] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
    (5, 4, &[1, 1, 5, 5, 5]),
    (5, 7, &[1, 1, 7, 11, 19]),
    (5, 11, &[1, 1, 5, 1, 1]),
    (5, 13, &[1, 1, 1, 3, 11]),
    (5, 14, &[1, 3, 5, 5, 31]),
    (6, 1, &[1, 3, 3, 9, 7, 49]),
    (6, 13, &[1, 1, 1, 15, 21, 21]),
    (6, 16, &[1, 3, 1, 13, 27, 49]),
    (6, 19, &[1, 1, 1, 15, 7, 5]),
    (6, 22, &[1, 3, 1, 15, 13, 25]),
    (6, 25, &[1, 1, 5, 5, 19, 61]),
    (7, 1, &[1, 3, 7, 11, 23, 15, 103]),
    (7, 4, &[1, 3, 7, 13, 13, 15, 69]),
];

/// Most dimensions the generator supports.
pub const MAX_DIMENSIONS: usize = JOE_KUO.len() + 1;

/// Most points per design (the coordinates have 32 bits).
pub const MAX_POINTS: u64 = 1 << BITS;

/// Direction numbers V_k (scaled by 2^32) of each dimension.
#[derive(Clone, Debug)]
pub struct Sobol {
    directions: Vec<[u32; BITS]>,
}

impl Sobol {
    /// A generator of `dimensions` coordinates (1 to [`MAX_DIMENSIONS`]).
    pub fn new(dimensions: usize) -> Sobol {
        assert!(
            (1..=MAX_DIMENSIONS).contains(&dimensions),
            "Sobol' supports 1 to {MAX_DIMENSIONS} dimensions"
        );
        let mut directions = Vec::with_capacity(dimensions);
        let mut first = [0u32; BITS];
        for (k, v) in first.iter_mut().enumerate() {
            *v = 1 << (BITS - 1 - k);
        }
        directions.push(first);
        for &(s, a, m) in JOE_KUO.iter().take(dimensions - 1) {
            let s = s as usize;
            let mut v = [0u32; BITS];
            for k in 0..s.min(BITS) {
                v[k] = m[k] << (BITS - 1 - k);
            }
            for k in s..BITS {
                let mut x = v[k - s] ^ (v[k - s] >> s);
                for i in 1..s {
                    if (a >> (s - 1 - i)) & 1 == 1 {
                        x ^= v[k - i];
                    }
                }
                v[k] = x;
            }
            directions.push(v);
        }
        Sobol { directions }
    }

    /// Coordinate `dim` of point `index` (Gray-code order), in [0, 1).
    pub fn coordinate(&self, index: u64, dim: usize) -> f64 {
        self.bits(index, dim) as f64 / MAX_POINTS as f64
    }

    /// [`Sobol::coordinate`] as its 32 binary digits (the coordinate times 2^32).
    pub fn bits(&self, index: u64, dim: usize) -> u32 {
        let gray = index ^ (index >> 1);
        let v = &self.directions[dim];
        let mut x = 0u32;
        for (k, vk) in v.iter().enumerate() {
            if (gray >> k) & 1 == 1 {
                x ^= vk;
            }
        }
        x
    }

    /// The coordinate under the random digital shift `shift` (its binary digits XORed
    /// with the shift's), placed at the middle of its cell of width 2^-32: a randomised
    /// quasi-Monte Carlo point that keeps the net's strata (Owen 2003, "Variance with
    /// alternative scramblings of digital nets").
    pub fn shifted(&self, index: u64, dim: usize, shift: u32) -> f64 {
        ((self.bits(index, dim) ^ shift) as f64 + 0.5) / MAX_POINTS as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_points_are_joe_kuos() {
        let s = Sobol::new(3);
        let pts: Vec<(f64, f64)> = (0..4).map(|i| (s.coordinate(i, 0), s.coordinate(i, 1))).collect();
        assert_eq!(pts, vec![(0.0, 0.0), (0.5, 0.5), (0.75, 0.25), (0.25, 0.75)]);
        // Points 4..8 of the first three dimensions (s = 2, a = 1, m = 1 3 for the third).
        let next: Vec<[f64; 3]> =
            (4..8).map(|i| [s.coordinate(i, 0), s.coordinate(i, 1), s.coordinate(i, 2)]).collect();
        assert_eq!(
            next,
            vec![[0.375, 0.375, 0.625], [0.875, 0.875, 0.125], [0.625, 0.125, 0.875], [0.125, 0.625, 0.375]]
        );
    }

    #[test]
    fn every_projection_of_2m_points_is_a_permutation_of_the_strata() {
        let s = Sobol::new(MAX_DIMENSIONS);
        let n = 64u64;
        for dim in 0..MAX_DIMENSIONS {
            let mut cells: Vec<u64> = (0..n).map(|i| (s.coordinate(i, dim) * n as f64) as u64).collect();
            cells.sort_unstable();
            assert_eq!(cells, (0..n).collect::<Vec<_>>(), "dimension {dim}");
        }
    }
}
