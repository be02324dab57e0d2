//! The Stribeck law's step of L bits at once (docs/model.md section 5.7): the
//! operations of [`RockTorque::step`] under that law, each lane's on its own inputs and
//! in the same order. The slip equation's bracketed Newton iterations run in lockstep:
//! every lane that slips on bottom iterates until its own test stops it (its root, or
//! its failure, is then kept while the others go on, each lane's tests and updates
//! taken by selects rather than branches), so the lanes' `exp` calls are independent of
//! one another and the rest of each iteration is written as operations across the lanes. Each lane gets the bits of its scalar step (a test below, and
//! `tests/lanes.rs` through whole runs).

use crate::bit::{BitState, BitStep, RockTorque, SCALAR_TOLERANCE, clamp};
use crate::law_lanes::Outcomes;

/// The Stribeck law's constants of L bits side by side.
pub(crate) struct StribeckLanes<const L: usize> {
    kinetic_arm: [f64; L],
    static_arm: [f64; L],
    stribeck_speed: [f64; L],
    wall_torque_nm: [f64; L],
}

/// The most iterations of the slip equation, as [`crate::bit::bracketed_newton`] takes.
const ITERATIONS: usize = 200;

impl<const L: usize> StribeckLanes<L> {
    /// The constants of the lanes' laws, `None` unless every lane that runs steps under
    /// the Stribeck law (a lane that does not run, `None`, takes arms and a speed of 1 and
    /// no wall torque, and is ignored).
    pub(crate) fn of(rocks: [Option<&RockTorque>; L]) -> Option<StribeckLanes<L>> {
        let mut lanes = StribeckLanes {
            kinetic_arm: [1.0; L],
            static_arm: [1.0; L],
            stribeck_speed: [1.0; L],
            wall_torque_nm: [0.0; L],
        };
        for (l, rock) in rocks.iter().enumerate() {
            if let Some(rock) = rock {
                let (kinetic, stat, speed, wall) = rock.stribeck_constants()?;
                (
                    lanes.kinetic_arm[l],
                    lanes.static_arm[l],
                    lanes.stribeck_speed[l],
                    lanes.wall_torque_nm[l],
                ) = (kinetic, stat, speed, wall);
            }
        }
        Some(lanes)
    }

    /// [`RockTorque::step`] of every lane: `prev` the states at t, `v_free` the free bit
    /// speeds, `s` the compliances and `fc` the contact forces at t + dt. Returns whether
    /// each lane's slip equation was solved (false where its scalar step gives `None`;
    /// that lane's `out` is then not its step).
    #[inline(always)]
    pub(crate) fn step(
        &self,
        prev: &[BitState; L],
        v_free: &[f64; L],
        s: &[f64; L],
        fc: &[f64; L],
        out: &mut [BitStep; L],
    ) -> [bool; L] {
        let (mut tk0, mut threshold, mut drop) = ([0.0; L], [0.0; L], [0.0; L]);
        for l in 0..L {
            let wall = self.wall_torque_nm[l];
            // kinetic_at_rest(fc) and static_threshold(fc) of the Stribeck law (a NaN
            // force is on bottom, as there).
            let off_bottom = fc[l] <= 0.0;
            drop[l] = (self.static_arm[l] - self.kinetic_arm[l]) * fc[l];
            tk0[l] = if off_bottom { wall } else { wall + self.kinetic_arm[l] * fc[l] + drop[l] };
            let ts = if off_bottom { wall } else { wall + self.static_arm[l] * fc[l] };
            threshold[l] = ts.max(tk0[l]);
        }
        let o = Outcomes::of(prev, v_free, s, &tk0, &threshold);
        // The slip equation v + a Tk(v) = b (slipping on: v = |v_free| - s Tk(v) in
        // [0, |v_free|]) or v - a (b - Tk(v)) = 0 (breaking away: v = s (1 - f) (drive -
        // Tk(v))) in [0, hi] from `guess`, and its closed form off bottom.
        let (mut a, mut b, mut hi, mut guess, mut newton) =
            ([0.0; L], [0.0; L], [0.0; L], [0.0; L], [false; L]);
        for l in 0..L {
            let speed = v_free[l].abs();
            let away_hi = s[l] * o.late[l] * o.drive[l].max(o.hold[l]);
            (a[l], b[l], hi[l], guess[l]) = if prev[l].stuck {
                (s[l] * o.late[l], o.drive[l], away_hi, s[l] * o.late[l] * (o.drive[l] - tk0[l]))
            } else {
                (s[l], speed, speed, speed - s[l] * tk0[l])
            };
            // As the scalar step: the equation on bottom (fc > 0), its closed form off.
            newton[l] = !o.sticks[l] & (fc[l] > 0.0);
        }
        let (root, solved) = self.slip_speeds(prev, &newton, &a, &b, &hi, &guess, &drop, fc);
        let v: [f64; L] = std::array::from_fn(|l| if newton[l] { root[l] } else { guess[l] });
        // Tk(v), with the call to exp only where the lane slips on bottom (elsewhere the
        // wall torque alone, or, stuck, not read).
        let e = self.decays(&v, &newton);
        let tk: [f64; L] = std::array::from_fn(|l| {
            if fc[l] <= 0.0 { self.wall_torque_nm[l] } else { self.on_bottom(l, fc, &drop, &e) }
        });
        o.write(prev, v_free, s, &tk0, &threshold, &v, &tk, out);
        std::array::from_fn(|l| !newton[l] | solved[l])
    }

    /// The Stribeck decay exp(-v / v_s) of each lane `which` takes (0 in the others,
    /// whose values are not read): the law's one call to `exp`.
    #[inline(always)]
    fn decays(&self, v: &[f64; L], which: &[bool; L]) -> [f64; L] {
        let mut e = [0.0; L];
        for l in 0..L {
            if which[l] {
                e[l] = (-v[l] / self.stribeck_speed[l]).exp();
            }
        }
        e
    }

    /// Lane l's kinetic torque on bottom, Tk = Tw + mu_c r Fc + drop e, with `e` its
    /// decay ([`RockTorque::kinetic`]'s operations).
    #[inline(always)]
    fn on_bottom(&self, l: usize, fc: &[f64; L], drop: &[f64; L], e: &[f64; L]) -> f64 {
        self.wall_torque_nm[l] + self.kinetic_arm[l] * fc[l] + drop[l] * e[l]
    }

    /// The slip speeds of the lanes that `iterate`: [`crate::bit::bracketed_newton`] on
    /// [0, hi] from `guess` with the scale hi, each lane's iterations its own, in
    /// lockstep. Slipping on (`prev` not stuck): f(v) = v + a Tk(v) - b; breaking away:
    /// f(v) = v - a (b - Tk(v)); f'(v) = 1 + a Tk'(v) for both. Returns the roots and
    /// whether each was found.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn slip_speeds(
        &self,
        prev: &[BitState; L],
        iterate: &[bool; L],
        a: &[f64; L],
        b: &[f64; L],
        hi: &[f64; L],
        guess: &[f64; L],
        drop: &[f64; L],
        fc: &[f64; L],
    ) -> ([f64; L], [bool; L]) {
        let (mut lo, mut hi): ([f64; L], [f64; L]) = ([0.0; L], *hi);
        let (mut x, mut tol, mut root) = ([0.0; L], [0.0; L], [0.0; L]);
        let (mut active, mut solved) = ([false; L], [false; L]);
        for l in 0..L {
            let bracket = lo[l].is_finite() & hi[l].is_finite() & (lo[l] <= hi[l]);
            active[l] = iterate[l] & bracket;
            x[l] = if guess[l].is_finite() { clamp(guess[l], lo[l], hi[l]) } else { hi[l] };
            tol[l] = SCALAR_TOLERANCE * hi[l].abs().max(f64::MIN_POSITIVE);
        }
        for _ in 0..ITERATIONS {
            if !active.iter().any(|&a| a) {
                break;
            }
            let e = self.decays(&x, &active);
            for l in 0..L {
                // kinetic(x, fc) of the Stribeck law on bottom.
                let tk = self.on_bottom(l, fc, drop, &e);
                let dtk = -drop[l] * e[l] / self.stribeck_speed[l];
                let fx = if prev[l].stuck { x[l] - a[l] * (b[l] - tk) } else { x[l] + a[l] * tk - b[l] };
                let dfx = 1.0 + a[l] * dtk;
                let finite = fx.is_finite() & dfx.is_finite();
                let zero = finite & (fx == 0.0);
                (lo[l], hi[l]) = if fx < 0.0 { (x[l], hi[l]) } else { (lo[l], x[l]) };
                let step = x[l] - fx / dfx;
                let next =
                    if (dfx > 0.0) & (step > lo[l]) & (step < hi[l]) { step } else { 0.5 * (lo[l] + hi[l]) };
                let close = ((next - x[l]).abs() <= tol[l]) | (hi[l] - lo[l] <= tol[l]);
                let done = active[l] & finite & (zero | close);
                root[l] = if done { if zero { x[l] } else { next } } else { root[l] };
                solved[l] |= done;
                active[l] &= finite & !zero & !close;
                x[l] = next;
            }
        }
        (root, solved)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BitLaw, Model};

    fn rock(friction: f64, static_friction: f64, speed: f64, wall: f64) -> RockTorque {
        let mut m = Model::default();
        m.bit.law = BitLaw::Stribeck;
        (m.bit.friction, m.bit.static_friction, m.bit.stribeck_speed_rad_s) =
            (friction, static_friction, speed);
        RockTorque::of(&m, wall)
    }

    /// A step's values to the bit, every NaN as one (the sign and payload of a NaN are
    /// not specified, and only arise from a NaN input).
    fn bits(b: &BitStep) -> [u64; 8] {
        let s = b.state;
        let bits = |x: f64| if x.is_nan() { u64::MAX - 1 } else { x.to_bits() };
        [
            s.stuck as u64,
            bits(s.torque_nm),
            bits(s.threshold_nm),
            bits(s.kinetic_rest_nm),
            bits(b.torque_nm),
            bits(b.applied_torque_nm),
            bits(b.speed_rad_s),
            b.breakaway_fraction.map_or(u64::MAX, bits),
        ]
    }

    /// Every outcome of the law (holds, comes to rest from either direction, slips on,
    /// breaks away either way, off bottom, a slip equation that cannot be solved, zero
    /// speed and torque of either sign, non-finite inputs) in lanes of 4 and of 1
    /// against the scalar step, bit for bit.
    #[test]
    fn stribeck_steps_in_lanes_are_the_scalar_steps_bit_for_bit() {
        let rocks = [
            rock(0.5, 0.8, 1.0, 250.0),
            rock(0.3, 0.31, 0.05, 0.0),
            rock(0.6, 0.4, 13.0, 1200.0),
            rock(0.0, 0.9, 1e-3, 0.0),
        ];
        let states = [
            BitState { stuck: true, torque_nm: 0.0, threshold_nm: 3000.0, kinetic_rest_nm: 2000.0 },
            BitState { stuck: true, torque_nm: -2900.0, threshold_nm: 3100.0, kinetic_rest_nm: 2600.0 },
            BitState { stuck: true, torque_nm: 2999.0, threshold_nm: 3000.0, kinetic_rest_nm: 1500.0 },
            BitState { stuck: false, torque_nm: 2400.0, threshold_nm: 3000.0, kinetic_rest_nm: 2400.0 },
            BitState { stuck: false, torque_nm: -2400.0, threshold_nm: 3000.0, kinetic_rest_nm: 2400.0 },
            BitState { stuck: false, torque_nm: -0.0, threshold_nm: 0.0, kinetic_rest_nm: 0.0 },
            BitState { stuck: true, torque_nm: f64::NAN, threshold_nm: 10.0, kinetic_rest_nm: 5.0 },
            BitState { stuck: false, torque_nm: 1e300, threshold_nm: 1e300, kinetic_rest_nm: 1e300 },
        ];
        let speeds = [0.0, -0.0, 1e-4, -1e-4, 0.7, -0.7, 3.0, -3.0, 40.0, 1e200, f64::NAN, f64::INFINITY];
        let forces = [0.0, -5.0, 1.0, 5e3, 1e5, 2.5e5, 1e305, f64::NAN];
        let compliances = [2.5e-4, 1e-3, 0.1];
        let mut cases = Vec::new();
        for (r, rock) in rocks.iter().enumerate() {
            for state in &states {
                for &v in &speeds {
                    for &fc in &forces {
                        for &s in &compliances {
                            cases.push((r, *rock, *state, v, s, fc));
                        }
                    }
                }
            }
        }
        let blank = BitStep {
            state: rocks[0].at_rest(0.0),
            torque_nm: 0.0,
            applied_torque_nm: 0.0,
            speed_rad_s: 0.0,
            breakaway_fraction: None,
        };
        // Slip equations that fail inside the iteration, with a finite bracket: under a
        // huge force the drop is so steep near v = 0 (v_s = 1e-3) that Tk'(v) overflows,
        // for a bit slipping forwards at 1 rad/s whose compliance leaves it just short of
        // sticking, so that the guess lies near 0.
        for (fc, margin) in [(1e307, 1e-6), (1e307, 1e-8), (5e306, 1e-7), (2e306, 1e-6)] {
            let rock = rocks[3];
            let tk0 = rock.kinetic_at_rest(fc);
            let state = BitState { stuck: false, torque_nm: 1.0, threshold_nm: tk0, kinetic_rest_nm: tk0 };
            let s = (1.0 - margin) / tk0;
            assert!(rock.step(&state, 1.0, s, fc).is_none(), "{fc}: the scalar step solves it");
            cases.push((3, rock, state, 1.0, s, fc));
        }
        // The lanes take the cases in a scrambled order, so that every lane of a chunk has
        // its own rock, state, speed, force and compliance.
        let n = cases.len();
        assert_eq!(n % 4, 0);
        let mut taken = vec![false; n];
        let scrambled: Vec<_> = (0..n)
            .map(|i| {
                taken[(i * 7919) % n] = true;
                cases[(i * 7919) % n]
            })
            .collect();
        assert!(taken.iter().all(|&t| t), "every case once: 7919 is prime to {n}");
        let (mut slipped, mut failed) = (0, 0);
        for chunk in scrambled.chunks(4) {
            let lanes = StribeckLanes::<4>::of(std::array::from_fn(|l| Some(&chunk[l].1))).unwrap();
            let mut out = [blank; 4];
            let ok = lanes.step(
                &std::array::from_fn(|l| chunk[l].2),
                &std::array::from_fn(|l| chunk[l].3),
                &std::array::from_fn(|l| chunk[l].4),
                &std::array::from_fn(|l| chunk[l].5),
                &mut out,
            );
            for (l, &(r, rock, state, v, s, fc)) in chunk.iter().enumerate() {
                let alone = rock.step(&state, v, s, fc);
                assert_eq!(ok[l], alone.is_some(), "rock {r}, {state:?}, v {v}, s {s}, fc {fc}");
                let one = StribeckLanes::<1>::of([Some(&rock)]).unwrap();
                let mut single = [blank];
                let ok_one = one.step(&[state], &[v], &[s], &[fc], &mut single);
                assert_eq!(ok_one[0], ok[l]);
                let Some(alone) = alone else {
                    failed += 1;
                    continue;
                };
                slipped += usize::from(!alone.stuck() && fc > 0.0);
                assert_eq!(
                    bits(&out[l]),
                    bits(&alone),
                    "rock {r}, {state:?}, v {v}, s {s}, fc {fc}: {:?} against {alone:?}",
                    out[l]
                );
                assert_eq!(bits(&single[0]), bits(&alone));
            }
        }
        assert!(n > 5000);
        // The slip equation was solved in many lanes, and failed in some (the bracket
        // and the iteration, above).
        assert!(slipped > 500 && failed > 4, "{slipped} slipped on bottom, {failed} failed");
    }

    #[test]
    fn only_the_stribeck_law_steps_in_these_lanes() {
        let mut m = Model::default();
        m.bit.law = BitLaw::Threshold;
        let threshold = RockTorque::of(&m, 0.0);
        let stribeck = rock(0.5, 0.8, 1.0, 0.0);
        assert!(StribeckLanes::<2>::of([Some(&stribeck), Some(&threshold)]).is_none());
        assert!(StribeckLanes::<2>::of([Some(&stribeck), None]).is_some());
    }
}
