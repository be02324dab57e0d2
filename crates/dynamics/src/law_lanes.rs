//! What the steps of L bits under the Hertz contact's laws share (docs/model.md section
//! 5.7): the outcome of [`crate::bit::RockTorque::step`] once a law has given each lane
//! its kinetic torque at rest Tk(0) and its threshold, and the step written out once each
//! lane's slip speed and Tk(v) are known. The operations are the scalar step's, each
//! lane's on its own inputs and in the same order, and each lane's outcome is taken by a
//! select, not a branch; `threshold_lanes` and `stribeck_lanes` add their laws' torques.

use crate::bit::{BitState, BitStep, clamp};

/// Every outcome of one step of L bits, before the slip speed: whether each sticks, its
/// holding and reported torques if it does, and the breakaway's fraction f, 1 - f and
/// drive if it breaks away.
pub(crate) struct Outcomes<const L: usize> {
    /// T* = v_free / s, the torque that stops the bit within the step, and |T*|.
    pub t_star: [f64; L],
    pub hold: [f64; L],
    pub sticks: [bool; L],
    held: [f64; L],
    reported: [f64; L],
    f: [f64; L],
    pub late: [f64; L],
    /// Te_f - Tk_f(0) + |T*|: the breakaway's v = s (1 - f) (drive - Tk(v)).
    pub drive: [f64; L],
}

impl<const L: usize> Outcomes<L> {
    /// The outcomes of the lanes' step: `prev` the states at t, `v_free` the free bit
    /// speeds, `s` the compliances, and the law's Tk(0) and threshold max(Ts, Tk(0)) at
    /// t + dt.
    #[inline(always)]
    pub(crate) fn of(
        prev: &[BitState; L],
        v_free: &[f64; L],
        s: &[f64; L],
        tk0: &[f64; L],
        threshold: &[f64; L],
    ) -> Outcomes<L> {
        let (mut t_star, mut hold, mut sticks) = ([0.0; L], [0.0; L], [false; L]);
        let (mut held, mut reported, mut f, mut late, mut drive) =
            ([0.0; L], [0.0; L], [0.0; L], [0.0; L], [0.0; L]);
        for l in 0..L {
            t_star[l] = v_free[l] / s[l];
            hold[l] = t_star[l].abs();
            let p = prev[l];
            sticks[l] =
                if p.stuck { hold[l] <= threshold[l] } else { t_star[l] * p.torque_nm.signum() <= tk0[l] };
            // Stays stuck or comes to rest.
            held[l] = clamp(t_star[l], -threshold[l], threshold[l]);
            reported[l] = if p.stuck { held[l] } else { tk0[l].copysign(p.torque_nm) };
            // Breaks away: the excess crosses zero at f.
            let (excess_prev, excess) = (p.torque_nm.abs() - p.threshold_nm, hold[l] - threshold[l]);
            f[l] = clamp(excess_prev / (excess_prev - excess), 0.0, 1.0);
            late[l] = 1.0 - f[l];
            let threshold_f = p.threshold_nm + f[l] * (threshold[l] - p.threshold_nm);
            let tk0_f = p.kinetic_rest_nm + f[l] * (tk0[l] - p.kinetic_rest_nm);
            drive[l] = threshold_f - tk0_f + hold[l];
        }
        Outcomes { t_star, hold, sticks, held, reported, f, late, drive }
    }

    /// Each lane's step into `out`, with `v` its slip speed and `tk` its Tk(v) (read
    /// only where the lane slips), and the law's Tk(0) and threshold as for
    /// [`Outcomes::of`].
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn write(
        &self,
        prev: &[BitState; L],
        v_free: &[f64; L],
        s: &[f64; L],
        tk0: &[f64; L],
        threshold: &[f64; L],
        v: &[f64; L],
        tk: &[f64; L],
        out: &mut [BitStep; L],
    ) {
        for l in 0..L {
            let (stuck, p, t_star) = (self.sticks[l], prev[l], self.t_star[l]);
            let applied = if p.stuck { self.hold[l] - v[l] / s[l] } else { tk[l] };
            let torque = if stuck { self.held[l] } else { tk[l].copysign(t_star) };
            out[l] = BitStep {
                state: BitState {
                    stuck,
                    torque_nm: torque,
                    threshold_nm: threshold[l],
                    kinetic_rest_nm: tk0[l],
                },
                torque_nm: if stuck { self.reported[l] } else { torque },
                applied_torque_nm: if stuck { t_star } else { applied * t_star.signum() },
                speed_rad_s: if stuck { 0.0 } else { v[l].copysign(v_free[l]) },
                breakaway_fraction: (!stuck && p.stuck).then_some(self.f[l]),
            };
        }
    }
}
