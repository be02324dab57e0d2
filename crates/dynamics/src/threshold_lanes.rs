//! The threshold law's step of L bits at once (docs/model.md section 5.1): the
//! operations of [`RockTorque::step`] under that law, each lane's on its own inputs and
//! in the same order, with the three outcomes (stays or comes to rest, slips on, breaks
//! away) computed in every lane and each lane's taken by a select, not a branch, so the
//! lanes' loops compile to vector instructions and give each lane the bits of its scalar
//! step (a test below, and `tests/lanes.rs` through whole runs).

use crate::bit::{BitState, BitStep, RockTorque};
use crate::law_lanes::Outcomes;

/// The threshold law's constants of L bits side by side.
pub(crate) struct ThresholdLanes<const L: usize> {
    static_torque_nm: [f64; L],
    kinetic_arm: [f64; L],
    wall_torque_nm: [f64; L],
}

impl<const L: usize> ThresholdLanes<L> {
    /// The constants of the lanes' laws, `None` unless every lane that runs steps under
    /// the threshold law (a lane that does not run, `None`, takes zeros and is ignored).
    pub(crate) fn of(rocks: [Option<&RockTorque>; L]) -> Option<ThresholdLanes<L>> {
        let mut lanes =
            ThresholdLanes { static_torque_nm: [0.0; L], kinetic_arm: [0.0; L], wall_torque_nm: [0.0; L] };
        for (l, rock) in rocks.iter().enumerate() {
            if let Some(rock) = rock {
                let (t_min, arm, wall) = rock.threshold_constants()?;
                (lanes.static_torque_nm[l], lanes.kinetic_arm[l], lanes.wall_torque_nm[l]) =
                    (t_min, arm, wall);
            }
        }
        Some(lanes)
    }

    /// [`RockTorque::step`] of every lane: `prev` the states at t, `v_free` the free bit
    /// speeds, `s` the compliances and `fc` the contact forces at t + dt. The threshold
    /// law has no equation to iterate, so every lane has its step.
    #[inline(always)]
    pub(crate) fn step(
        &self,
        prev: &[BitState; L],
        v_free: &[f64; L],
        s: &[f64; L],
        fc: &[f64; L],
        out: &mut [BitStep; L],
    ) {
        let (mut tk0, mut threshold) = ([0.0; L], [0.0; L]);
        for l in 0..L {
            let wall = self.wall_torque_nm[l];
            // kinetic(0, fc) and static_threshold(fc) of the threshold law (a NaN force
            // is on bottom, as there).
            let off_bottom = fc[l] <= 0.0;
            tk0[l] = if off_bottom { wall } else { wall + self.kinetic_arm[l] * fc[l] };
            let ts = if off_bottom { wall } else { wall + self.static_torque_nm[l] };
            threshold[l] = ts.max(tk0[l]);
        }
        let o = Outcomes::of(prev, v_free, s, &tk0, &threshold);
        // Slips on: v = |v_free| - s Tk(0). Breaks away: v = s (1 - f) (drive - Tk(0)).
        // Tk(v) = Tk(0) under this law.
        let v: [f64; L] = std::array::from_fn(|l| {
            if prev[l].stuck {
                s[l] * o.late[l] * (o.drive[l] - tk0[l])
            } else {
                v_free[l].abs() - s[l] * tk0[l]
            }
        });
        o.write(prev, v_free, s, &tk0, &threshold, &v, &tk0, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BitLaw, Model};

    fn rock(friction: f64, t_min: f64, wall: f64) -> RockTorque {
        let mut m = Model::default();
        m.bit.law = BitLaw::Threshold;
        m.bit.friction = friction;
        m.bit.static_torque_nm = t_min;
        RockTorque::of(&m, wall)
    }

    fn bits(b: &BitStep) -> [u64; 8] {
        let s = b.state;
        [
            s.stuck as u64,
            s.torque_nm.to_bits(),
            s.threshold_nm.to_bits(),
            s.kinetic_rest_nm.to_bits(),
            b.torque_nm.to_bits(),
            b.applied_torque_nm.to_bits(),
            b.speed_rad_s.to_bits(),
            b.breakaway_fraction.map_or(u64::MAX, f64::to_bits),
        ]
    }

    /// Every outcome of the law (holds, comes to rest from either direction, slips on,
    /// breaks away either way, off bottom, at zero speed and zero torque of either sign,
    /// non-finite inputs) in lanes of 4 and of 1 against the scalar step, bit for bit.
    #[test]
    fn threshold_steps_in_lanes_are_the_scalar_steps_bit_for_bit() {
        let rocks =
            [rock(0.5, 3000.0, 250.0), rock(0.3, 500.0, 0.0), rock(0.8, 8000.0, 1200.0), rock(0.0, 0.0, 0.0)];
        let states = [
            BitState { stuck: true, torque_nm: 0.0, threshold_nm: 3000.0, kinetic_rest_nm: 2000.0 },
            BitState { stuck: true, torque_nm: -2900.0, threshold_nm: 3100.0, kinetic_rest_nm: 2600.0 },
            BitState { stuck: true, torque_nm: 2999.0, threshold_nm: 3000.0, kinetic_rest_nm: 1500.0 },
            BitState { stuck: false, torque_nm: 2400.0, threshold_nm: 3000.0, kinetic_rest_nm: 2400.0 },
            BitState { stuck: false, torque_nm: -2400.0, threshold_nm: 3000.0, kinetic_rest_nm: 2400.0 },
            BitState { stuck: false, torque_nm: -0.0, threshold_nm: 0.0, kinetic_rest_nm: 0.0 },
            BitState { stuck: true, torque_nm: f64::NAN, threshold_nm: 10.0, kinetic_rest_nm: 5.0 },
        ];
        let speeds = [0.0, -0.0, 1e-4, -1e-4, 0.7, -0.7, 3.0, -3.0, 40.0, f64::NAN, f64::INFINITY];
        let forces = [0.0, -5.0, 1.0, 5e3, 1e5, 2.5e5, f64::NAN];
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
        let zero = rocks[0].at_rest(0.0);
        let blank = BitStep {
            state: zero,
            torque_nm: 0.0,
            applied_torque_nm: 0.0,
            speed_rad_s: 0.0,
            breakaway_fraction: None,
        };
        // Lanes of 4 take consecutive cases (different rocks side by side), then one lane.
        for chunk in cases.chunks(4).filter(|c| c.len() == 4) {
            let lanes = ThresholdLanes::<4>::of(std::array::from_fn(|l| Some(&chunk[l].1))).unwrap();
            let mut out = [blank; 4];
            lanes.step(
                &std::array::from_fn(|l| chunk[l].2),
                &std::array::from_fn(|l| chunk[l].3),
                &std::array::from_fn(|l| chunk[l].4),
                &std::array::from_fn(|l| chunk[l].5),
                &mut out,
            );
            for (l, &(r, rock, state, v, s, fc)) in chunk.iter().enumerate() {
                let alone = rock.step(&state, v, s, fc).expect("the threshold law always steps");
                assert_eq!(
                    bits(&out[l]),
                    bits(&alone),
                    "rock {r}, {state:?}, v {v}, s {s}, fc {fc}: {:?} against {alone:?}",
                    out[l]
                );
                let one = ThresholdLanes::<1>::of([Some(&rock)]).unwrap();
                let mut single = [blank];
                one.step(&[state], &[v], &[s], &[fc], &mut single);
                assert_eq!(bits(&single[0]), bits(&alone));
            }
        }
        assert!(cases.len() > 5000);
    }

    #[test]
    fn only_the_threshold_law_steps_in_these_lanes() {
        let mut m = Model::default();
        m.bit.law = BitLaw::Stribeck;
        let stribeck = RockTorque::of(&m, 0.0);
        let threshold = rock(0.5, 3000.0, 0.0);
        assert!(ThresholdLanes::<2>::of([Some(&threshold), Some(&stribeck)]).is_none());
        assert!(ThresholdLanes::<2>::of([Some(&threshold), None]).is_some());
    }
}
