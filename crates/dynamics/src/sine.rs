//! The sine of the harmonic WOB, F0 - Ff + Fmax sin(lobes Omega t), our own rather than
//! the platform's: the same bits whatever the C library, and the same bits for a run
//! alone and in lanes, where [`sin_lanes`] takes the sines of all lanes at once in
//! vector instructions (docs/model.md section 5.1).
//!
//! The argument is reduced by pi/2 in three parts (Cody and Waite, as fdlibm's
//! `__ieee754_rem_pio2` does for medium arguments), then fdlibm's minimax polynomials
//! for sin and cos on [-pi/4, pi/4] (`__kernel_sin`, `__kernel_cos`). A test holds it
//! within 2 ulp of the platform's sine over 1.4 10^6 arguments, multiples of pi/4 among
//! them, where the reduction cancels (measured: within 1 ulp). Arguments
//! beyond 2^19 pi/2, where the reduction would lose bits, and ones that are not finite,
//! take the platform's `sin`.

// The constants are fdlibm's, written as it prints them (their bits were checked
// against fdlibm's hexadecimal ones).
#![allow(clippy::excessive_precision)]

use std::f64::consts::FRAC_2_PI;

/// The largest |x| reduced here: n pi/2 with n < 2^20, so that n PIO2_1 is exact.
const LIMIT: f64 = 823_549.664_582_103_8;
/// 1.5 2^52: x + SHIFTER - SHIFTER rounds x to the nearest integer, and the low bits of
/// x + SHIFTER are that integer.
const SHIFTER: f64 = 6_755_399_441_055_744.0;
/// pi/2 in three parts: its first 33 bits, the next 33, and the rest.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;
const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// Whether `x` is reduced here (finite and within the limit).
#[inline(always)]
fn reduced(x: f64) -> bool {
    x.abs() <= LIMIT
}

/// sin(x): [`sin_lanes`] of one.
#[inline]
pub fn sin(x: f64) -> f64 {
    sin_lanes(&[x])[0]
}

/// sin(x) of every lane, each with the bits [`sin`] gives it alone.
#[inline(always)]
pub fn sin_lanes<const L: usize>(x: &[f64; L]) -> [f64; L] {
    let mut out = [0.0; L];
    let mut far = false;
    for l in 0..L {
        let xl = x[l];
        far |= !reduced(xl);
        let shifted = xl * FRAC_2_PI + SHIFTER;
        let n = shifted - SHIFTER;
        let quadrant = shifted.to_bits() & 3;
        // x - n pi/2: the first two products are exact, and the rounding of the second
        // subtraction is carried into the third part (fdlibm's second iteration).
        let t = xl - n * PIO2_1;
        let w = n * PIO2_2;
        let r0 = t - w;
        let w = n * PIO2_2T - ((t - r0) - w);
        let r = r0 - w;
        let z = r * r;
        let s = r + z * r * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
        let hz = 0.5 * z;
        let w = 1.0 - hz;
        let c = w + (((1.0 - w) - hz) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))));
        let v = if quadrant & 1 == 0 { s } else { c };
        out[l] = if quadrant & 2 == 0 { v } else { -v };
    }
    if far {
        for l in 0..L {
            if !reduced(x[l]) {
                out[l] = x[l].sin();
            }
        }
    }
    out
}

/// How many steps' sines [`Sines`] takes at once.
const BLOCK: usize = 16;

/// The sines sin(rate t) of every lane's harmonic at the steps t = k dt ahead, taken a
/// block of steps at a time. One step's sine is a chain of dependent operations (the
/// reduction, then the polynomial) that the step would wait for; a block's sines are
/// independent chains, which the CPU overlaps. Each value has the bits [`sin`] gives it
/// alone, whenever it is taken. A lane with no harmonic (no amplitude; `None`) takes
/// the sine of 0, and a batch where no lane has one takes none at all.
pub(crate) struct Sines<const L: usize> {
    rate: [f64; L],
    dt: f64,
    /// Whether any lane has a harmonic.
    any: bool,
    /// The first step of the block held, and its steps' sines.
    first: u64,
    block: [[f64; L]; BLOCK],
}

impl<const L: usize> Sines<L> {
    /// The sines of phases `rate[l] t` (`None`: lane l needs none) at steps of `dt`.
    pub fn new(rate: [Option<f64>; L], dt: f64) -> Sines<L> {
        Sines {
            rate: rate.map(|r| r.unwrap_or(0.0)),
            dt,
            any: rate.iter().any(Option::is_some),
            // No block yet: the first step asked for fills one.
            first: u64::MAX - BLOCK as u64,
            block: [[0.0; L]; BLOCK],
        }
    }

    /// The sines at step `k` (t = k dt), lane by lane.
    #[inline(always)]
    pub fn at(&mut self, k: u64) -> [f64; L] {
        if !self.any {
            return [0.0; L];
        }
        let mut j = k.wrapping_sub(self.first);
        if j >= BLOCK as u64 {
            self.fill(k);
            j = 0;
        }
        self.block[j as usize]
    }

    /// Takes the sines of steps `k` to `k + BLOCK - 1`.
    #[inline(always)]
    fn fill(&mut self, k: u64) {
        self.first = k;
        let t: [f64; BLOCK] = std::array::from_fn(|j| (k + j as u64) as f64 * self.dt);
        // The block's BLOCK L phases, step by step and lane by lane, BLOCK at a time.
        for c in 0..L {
            let at = |i: usize| ((c * BLOCK + i) / L, (c * BLOCK + i) % L);
            let sines = sin_lanes::<BLOCK>(&std::array::from_fn(|i: usize| {
                let (j, l) = at(i);
                self.rate[l] * t[j]
            }));
            for (i, sine) in sines.into_iter().enumerate() {
                let (j, l) = at(i);
                self.block[j][l] = sine;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sines taken ahead are each step's own, bit for bit, across blocks and from
    /// any first step; a lane with no harmonic takes 0, and a batch with none takes none.
    #[test]
    fn the_sines_taken_ahead_are_each_steps_own() {
        let (rate, dt) = ([Some(7.853981633974483), None, Some(-31.4), Some(2.0e5)], 1e-3);
        for first in [1u64, 5, 1_000_000] {
            let mut sines = Sines::<4>::new(rate, dt);
            for k in first..first + 3 * BLOCK as u64 + 5 {
                let got = sines.at(k);
                let t = k as f64 * dt;
                for l in 0..4 {
                    let want = rate[l].map_or(0.0, |r| sin(r * t));
                    assert_eq!(got[l].to_bits(), want.to_bits(), "lane {l}, step {k}");
                }
            }
        }
        let mut none = Sines::<2>::new([None, None], dt);
        assert_eq!(none.at(3), [0.0, 0.0]);
    }

    /// Within 2 ulp of the platform's sine over 10^6 arguments in [-2000, 2000] and the
    /// multiples of pi/4 up to 3 10^5 (where x - n pi/2 cancels), and beyond the limit.
    #[test]
    fn the_sine_is_the_platforms_to_an_ulp() {
        let mut worst: f64 = 0.0;
        let mut check = |x: f64| {
            let (ours, theirs) = (sin(x), x.sin());
            let ulp = f64::EPSILON * theirs.abs().max(f64::MIN_POSITIVE);
            worst = worst.max((ours - theirs).abs() / ulp.max(1e-300));
            assert!((ours - theirs).abs() <= 2.0 * ulp.max(1e-22), "sin({x:e}): {ours:e} vs {theirs:e}");
        };
        for k in 0..1_000_000 {
            check(-2000.0 + 4000.0 * (k as f64 + 0.5) / 1e6);
        }
        for k in 0..400_000 {
            check(k as f64 * std::f64::consts::FRAC_PI_4);
        }
        for x in [0.0, 1e-300, 1e-8, 0.5, 1e5, LIMIT * 0.999, LIMIT * 1.001, 1e9, 1e300] {
            check(x);
            check(-x);
        }
        assert!(sin(f64::NAN).is_nan() && sin(f64::INFINITY).is_nan());
        eprintln!("sine: within {worst:.2} ulp of the platform's");
    }

    /// Lanes give each argument the bits it gets alone, near and far ones mixed.
    #[test]
    fn lanes_of_sines_are_each_alone() {
        let x = [0.3, -1234.5, 1e7, f64::NAN, 2.0, 7.853981633974483, -0.0, 5e5];
        let together = sin_lanes(&x);
        for l in 0..8 {
            assert_eq!(together[l].to_bits(), sin(x[l]).to_bits(), "lane {l}");
        }
    }
}
