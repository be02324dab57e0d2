//! The bit: Hertz rock contact (eqs 15-18), the rock torque laws (eqs 19-29) and the
//! scalar equations they leave at each step (docs/model.md sections 2, 3, 5).

use crate::model::{BitLaw, Model};

/// Relative tolerance of every scalar solve at the bit.
pub const SCALAR_TOLERANCE: f64 = 1e-12;

/// Root of `f` in `[lo, hi]` where f(lo) <= 0 <= f(hi), by Newton's method kept inside
/// the bracket (bisection whenever a Newton step would leave it). `f` returns the value
/// and the derivative. Converges when a step is below `SCALAR_TOLERANCE` of the root's
/// scale; `None` if it does not within 200 iterations, meets a non-finite value, or
/// is given a bracket that is not finite and ordered.
pub fn bracketed_newton(
    mut lo: f64,
    mut hi: f64,
    guess: f64,
    scale: f64,
    f: impl Fn(f64) -> (f64, f64),
) -> Option<f64> {
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return None;
    }
    let mut x = if guess.is_finite() { guess.clamp(lo, hi) } else { hi };
    let tol = SCALAR_TOLERANCE * scale.abs().max(f64::MIN_POSITIVE);
    for _ in 0..200 {
        let (fx, dfx) = f(x);
        if !fx.is_finite() || !dfx.is_finite() {
            return None;
        }
        if fx == 0.0 {
            return Some(x);
        }
        if fx < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - fx / dfx;
        let next = if dfx > 0.0 && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if (next - x).abs() <= tol || hi - lo <= tol {
            return Some(next);
        }
        x = next;
    }
    None
}

/// `x.clamp(lo, hi)` by its comparisons (the standard library's, in its order), without
/// its check that lo <= hi: the lanes compute every lane's bounds, and a lane whose
/// result is not taken may have a NaN one.
#[inline(always)]
pub(crate) fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    let x = if x < lo { lo } else { x };
    if x > hi { hi } else { x }
}

/// The axial bit equations x = x_lin - w km max(x, 0)^(3/2) of L runs at once (the
/// lanes of `lanes`, or one run), with c = w km per run, `x_lin` the bit's displacement
/// without the contact force and `guess` the last step's root. Each is solved in its
/// root s = sqrt(x), where it is the polynomial g(s) = s^2 (1 + c s) - x_lin = 0 (no
/// square root in the iteration), by Newton's method kept inside [0, sqrt(x_lin)]
/// (bisection whenever a step would leave it, as [`bracketed_newton`]) to
/// `SCALAR_TOLERANCE` of sqrt(x_lin): a step below that tolerance, or a Newton step d
/// with d^2 <= tol s, ends it, since the error after a Newton step is at most
/// g''/(2 g') d^2 < d^2 / s.
/// The runs iterate in lockstep; one that has converged keeps its root while the others
/// go on, so each run's operations are those it makes alone, and its root has the same
/// bits in any batch. Returns (x, s) per run (x = x_lin, s = 0 off bottom); `None` where
/// x_lin is not finite or the iteration meets a non-finite value or does not converge in
/// 200 steps.
#[inline(always)]
pub fn solve_steps<const L: usize>(
    c: &[f64; L],
    x_lin: &[f64; L],
    guess: &[f64; L],
) -> [Option<(f64, f64)>; L] {
    // Every lane's branches are selects (each lane loop a few vector instructions): a
    // lane's outcome is its own, whichever the others take.
    let (mut lo, mut hi, mut s, mut tol) = ([0.0; L], [0.0; L], [0.0; L], [0.0; L]);
    let (mut off_bottom, mut active, mut solved, mut root) = ([false; L], [false; L], [false; L], [0.0; L]);
    for l in 0..L {
        let finite = x_lin[l].is_finite();
        off_bottom[l] = finite & (x_lin[l] <= 0.0);
        active[l] = finite & !off_bottom[l];
        hi[l] = x_lin[l].sqrt();
        // hi is NaN in a lane that does not iterate: clamp, not f64::clamp, which panics.
        s[l] = if guess[l].is_finite() { clamp(guess[l], 0.0, hi[l]) } else { hi[l] };
        tol[l] = SCALAR_TOLERANCE * hi[l];
    }
    let mut iterations = 0;
    while active.iter().any(|&a| a) && iterations < 200 {
        iterations += 1;
        // One Newton step in every lane (a finished lane's are unused).
        for l in 0..L {
            let (x, cl) = (s[l], c[l]);
            let f = x * x * (1.0 + cl * x) - x_lin[l];
            let df = x * (2.0 + 3.0 * cl * x);
            let (lo_new, hi_new) = if f < 0.0 { (x, hi[l]) } else { (lo[l], x) };
            let step = x - f / df;
            let newton = (df > 0.0) & (step > lo_new) & (step < hi_new);
            let next = if newton { step } else { 0.5 * (lo_new + hi_new) };
            let failed = !(f.is_finite() & df.is_finite());
            let exact = f == 0.0;
            let close = ((next - x).abs() <= tol[l])
                | (hi_new - lo_new <= tol[l])
                | (newton & ((next - x) * (next - x) <= tol[l] * x));
            let done = active[l] & (failed | exact | close);
            // A failed lane ends without a root; an exact one at x, the others at next.
            root[l] = if done { if exact { x } else { next } } else { root[l] };
            solved[l] = if done { !failed } else { solved[l] };
            let on = active[l] & !done;
            (s[l], lo[l], hi[l]) = if on { (next, lo_new, hi_new) } else { (s[l], lo[l], hi[l]) };
            active[l] = on;
        }
    }
    std::array::from_fn(|l| {
        if off_bottom[l] {
            Some((x_lin[l], 0.0))
        } else if solved[l] {
            Some((root[l] * root[l], root[l]))
        } else {
            None
        }
    })
}

/// The rock contact: Fc = km h^(3/2), h = max(x_bit, 0) (eqs 15-18).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Hertz stiffness km, N/m^1.5.
    pub km: f64,
}

impl Contact {
    /// The contact of `model`: `bit.contact_stiffness`, or 1.9 E (R/8) sqrt(1/2) with E
    /// the bottom section's Young's modulus and R the bit radius.
    pub fn of(model: &Model) -> Contact {
        let e = model.sections.last().map_or(0.0, |s| s.youngs_modulus_pa);
        let km = model
            .bit
            .contact_stiffness
            .unwrap_or(1.9 * e * (model.bit.radius_m / 8.0) * std::f64::consts::FRAC_1_SQRT_2);
        Contact { km }
    }

    /// Contact force at bit displacement `x` (downward positive), N.
    #[inline]
    pub fn force(&self, x: f64) -> f64 {
        if x > 0.0 { self.km * x * x.sqrt() } else { 0.0 }
    }

    /// Solves x = x_lin - w Fc(x) for the bit's displacement (monotone: one root), from
    /// `guess`, the last step's root s = sqrt(max(x, 0)), which only speeds it up.
    /// Returns (x, s). [`solve_steps`] with one lane.
    #[inline]
    pub fn solve_step(&self, x_lin: f64, w: f64, guess: f64) -> Option<(f64, f64)> {
        solve_steps(&[self.coefficient(w)], &[x_lin], &[guess])[0]
    }

    /// c = w km, the coefficient of the contact equation through a chain of bit
    /// compliance `w` that [`solve_steps`] takes (one run or lanes: the same bits).
    #[inline]
    pub fn coefficient(&self, w: f64) -> f64 {
        w * self.km
    }

    /// The contact force at a root (x, s = sqrt(x)) of [`Contact::solve_step`]: km x s.
    #[inline]
    pub fn force_at(&self, (x, s): (f64, f64)) -> f64 {
        if x > 0.0 { self.km * x * s } else { 0.0 }
    }
    /// The static bit displacement under `load` through a chain of series stiffness
    /// `k_eq`: load = km x^(3/2) + k_eq x.
    pub fn solve_static(&self, load: f64, k_eq: f64) -> Option<f64> {
        if load <= 0.0 {
            return Some(load / k_eq);
        }
        // Either term alone reaches the load at or beyond the root.
        let hi = (load / k_eq).min((load / self.km).powf(2.0 / 3.0));
        bracketed_newton(0.0, hi, hi, hi, |x| {
            let r = x.sqrt();
            (self.km * x * r + k_eq * x - load, 1.5 * self.km * r + k_eq)
        })
    }
}

/// The rock and wall torque on the bit as a function of contact force and bit speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RockTorque {
    law: BitLaw,
    /// T_min, N m (threshold law).
    static_torque_nm: f64,
    /// mu_c r (threshold law: f r), m.
    kinetic_arm: f64,
    /// mu_s r, m (Stribeck).
    static_arm: f64,
    /// Stribeck speed, rad/s.
    stribeck_speed: f64,
    /// Wall torque Tw = Ff OD_bottom / 2, N m.
    wall_torque_nm: f64,
}

/// The bit's stick/slip state carried from one step to the next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BitState {
    /// Whether the bit is stuck.
    pub stuck: bool,
    /// The torque on the bit at the end of the step, signed as the rotation it resists:
    /// the holding torque while stuck, the kinetic torque (with the sign of the bit
    /// speed) while slipping, N m.
    pub torque_nm: f64,
    /// The largest holding torque a stuck bit can take, max(Ts, Tk(0)), at the end of
    /// the step, N m.
    pub threshold_nm: f64,
    /// The kinetic torque at rest Tk(0) at the end of the step, N m.
    pub kinetic_rest_nm: f64,
}

/// What the bit does in one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BitStep {
    /// The state at t + dt, to pass to the next step.
    pub state: BitState,
    /// The torque on the bit that resists rotation at t + dt, signed as the rotation it
    /// resists, N m.
    pub torque_nm: f64,
    /// The torque that enters the Newmark step. Equal to `torque_nm` except in a
    /// breakaway step, where it is the impulse-equivalent torque (see [`RockTorque::step`]).
    pub applied_torque_nm: f64,
    /// The bit speed at t + dt, rad/s.
    pub speed_rad_s: f64,
    /// In a breakaway step, the fraction of the step at which the holding torque
    /// reached the threshold; `None` otherwise.
    pub breakaway_fraction: Option<f64>,
}

impl BitStep {
    /// Whether the bit is stuck at the end of the step.
    #[inline]
    pub fn stuck(&self) -> bool {
        self.state.stuck
    }
}

impl RockTorque {
    /// The torque law of `model`, with the wall torque `wall_torque_nm` added.
    pub fn of(model: &Model, wall_torque_nm: f64) -> RockTorque {
        let r = model.bit.radius_m * model.bit.torque_arm.factor();
        RockTorque {
            law: model.bit.law,
            static_torque_nm: model.bit.static_torque_nm,
            kinetic_arm: model.bit.friction * r,
            static_arm: model.bit.static_friction * r,
            stribeck_speed: model.bit.stribeck_speed_rad_s,
            wall_torque_nm,
        }
    }

    /// Static threshold Ts at contact force `fc`: T_min (threshold) or mu_s r Fc
    /// (Stribeck) while on bottom, plus the wall torque; the wall torque alone off bottom.
    #[inline]
    pub fn static_threshold(&self, fc: f64) -> f64 {
        if fc <= 0.0 {
            return self.wall_torque_nm;
        }
        self.wall_torque_nm
            + match self.law {
                BitLaw::Threshold => self.static_torque_nm,
                BitLaw::Stribeck => self.static_arm * fc,
                BitLaw::Rgd => unreachable!("the RGD law steps with RockTorque::step_interval"),
            }
    }

    /// Kinetic torque Tk(v) at bit speed `v` >= 0 and contact force `fc`, with its
    /// derivative in v.
    #[inline]
    pub fn kinetic(&self, v: f64, fc: f64) -> (f64, f64) {
        if fc <= 0.0 {
            return (self.wall_torque_nm, 0.0);
        }
        match self.law {
            BitLaw::Threshold => (self.wall_torque_nm + self.kinetic_arm * fc, 0.0),
            BitLaw::Rgd => unreachable!("the RGD law steps with RockTorque::step_interval"),
            BitLaw::Stribeck => {
                let drop = (self.static_arm - self.kinetic_arm) * fc;
                let e = (-v / self.stribeck_speed).exp();
                (self.wall_torque_nm + self.kinetic_arm * fc + drop * e, -drop * e / self.stribeck_speed)
            }
        }
    }

    /// Tk(0), the kinetic torque at rest: [`RockTorque::kinetic`] at v = 0, whose Stribeck
    /// exponential exp(-0 / v_s) is exactly 1. The same bits (the drop times 1 is the
    /// drop), without the call to `exp` that every step of the law would make.
    #[inline]
    pub fn kinetic_at_rest(&self, fc: f64) -> f64 {
        if fc <= 0.0 {
            return self.wall_torque_nm;
        }
        match self.law {
            BitLaw::Threshold => self.wall_torque_nm + self.kinetic_arm * fc,
            BitLaw::Rgd => unreachable!("the RGD law steps with RockTorque::step_interval"),
            BitLaw::Stribeck => {
                let drop = (self.static_arm - self.kinetic_arm) * fc;
                self.wall_torque_nm + self.kinetic_arm * fc + drop
            }
        }
    }

    /// Under the Stribeck law, its constants (mu_c r, mu_s r, v_s, Tw) for
    /// [`crate::stribeck_lanes`]; `None` under the other laws.
    pub(crate) fn stribeck_constants(&self) -> Option<(f64, f64, f64, f64)> {
        (self.law == BitLaw::Stribeck).then_some((
            self.kinetic_arm,
            self.static_arm,
            self.stribeck_speed,
            self.wall_torque_nm,
        ))
    }

    /// Under the threshold law, its constants (T_min, f r, Tw) for [`crate::threshold_lanes`];
    /// `None` under the other laws.
    pub(crate) fn threshold_constants(&self) -> Option<(f64, f64, f64)> {
        (self.law == BitLaw::Threshold).then_some((
            self.static_torque_nm,
            self.kinetic_arm,
            self.wall_torque_nm,
        ))
    }

    /// The state of a bit at rest, stuck, with no holding torque yet, under contact
    /// force `fc`.
    pub fn at_rest(&self, fc: f64) -> BitState {
        let kinetic_rest_nm = self.kinetic_at_rest(fc);
        BitState {
            stuck: true,
            torque_nm: 0.0,
            threshold_nm: self.static_threshold(fc).max(kinetic_rest_nm),
            kinetic_rest_nm,
        }
    }

    /// The set-valued stick/slip law for one step. `prev` is the state at t, `v_free`
    /// the bit speed at t + dt with no rock torque, `s` > 0 its compliance
    /// (v = v_free - s T), `fc` the contact force at t + dt.
    ///
    /// With T* = v_free / s the torque that stops the bit within the step, and the
    /// threshold Te = max(Ts, Tk(0)): a stuck bit stays stuck while |T*| <= Te. A bit
    /// slipping in direction d (+1 or -1) sticks when d T* <= Tk(0): its speed would
    /// reach zero within the step, and a bit cannot reverse without stopping (a T* of
    /// the other sign is the inertia of its deceleration, not a torque that turns it
    /// back; if the holding torque exceeds Te, the next step breaks it free the other
    /// way). A bit whose static threshold lies below
    /// its kinetic torque at rest (Tk(0) > Ts) cannot slip until the holding torque
    /// exceeds Tk(0), and then slips with no torque drop. Otherwise the bit slips with
    /// T = sign(T*) Tk(v), v in [0, |v_free|] solving v = |v_free| - s Tk(v).
    ///
    /// Breakaway (stuck -> slip) happens inside the step, at the fraction f where the
    /// excess g = |T| - Te of the holding torque over the threshold, linear between the
    /// two steps, crosses zero: f = g(t) / (g(t) - g(t + dt)). The threshold may move
    /// within the step (a Stribeck threshold under harmonic WOB, a contact lost), so it
    /// is the excess that is interpolated, not the holding torque against the
    /// end-of-step threshold. Newmark's trapezoid would otherwise start the slip at the
    /// middle of every breakaway step, an O(dt) error that locks the stick-slip cycle
    /// to a whole number of steps. So in that step the torque put into Newmark is the
    /// one whose trapezoidal impulse equals the exact impulse (stuck for f dt with the
    /// holding torque rising to Te_f, slipping for (1 - f) dt from Tk_f(0) to Tk(v),
    /// where Te_f and Tk_f(0) are the values at the breakaway instant):
    /// T_a = |T*| - (1 - f) (Te_f - Tk_f(0) + |T*| - Tk(v)), and the bit speed is
    /// v = s (|T*| - T_a). The caller then resets the bit's acceleration to the
    /// equation of motion with the physical torque Tk(v), as it resets it to 0 on a stick.
    /// Returns `None` if the slip equation cannot be solved.
    #[inline]
    pub fn step(&self, prev: &BitState, v_free: f64, s: f64, fc: f64) -> Option<BitStep> {
        let t_star = v_free / s;
        let hold = t_star.abs();
        let tk0 = self.kinetic_at_rest(fc);
        let threshold = self.static_threshold(fc).max(tk0);
        let sticks = if prev.stuck { hold <= threshold } else { t_star * prev.torque_nm.signum() <= tk0 };
        if sticks {
            // The holding torque of a stick step carries the inertia of the deceleration;
            // the next step, stuck, gives the static one. Keep it within the threshold.
            // T* itself is the reaction that stops the bit within the step (Newmark's
            // trapezoid needs it), not a torque the rock exerts: a bit that stays stuck
            // reports that bounded holding torque, and one that comes to rest the rock's
            // torque at the instant of rest, Tk(0) in its direction of slip (checks 14, 18).
            let torque_nm = t_star.clamp(-threshold, threshold);
            let reported = if prev.stuck { torque_nm } else { tk0.copysign(prev.torque_nm) };
            return Some(BitStep {
                state: BitState { stuck: true, torque_nm, threshold_nm: threshold, kinetic_rest_nm: tk0 },
                torque_nm: reported,
                applied_torque_nm: t_star,
                speed_rad_s: 0.0,
                breakaway_fraction: None,
            });
        }
        let slipping = |v: f64, tk: f64, applied: f64, fraction| BitStep {
            state: BitState {
                stuck: false,
                torque_nm: tk.copysign(t_star),
                threshold_nm: threshold,
                kinetic_rest_nm: tk0,
            },
            torque_nm: tk.copysign(t_star),
            // T_a may be negative (a breakaway early in the step): a sign, not copysign.
            applied_torque_nm: applied * t_star.signum(),
            speed_rad_s: v.copysign(v_free),
            breakaway_fraction: fraction,
        };
        let speed = v_free.abs();
        if !prev.stuck {
            let v = match self.law {
                BitLaw::Stribeck if fc > 0.0 => bracketed_newton(0.0, speed, speed - s * tk0, speed, |v| {
                    let (tk, dtk) = self.kinetic(v, fc);
                    (v + s * tk - speed, 1.0 + s * dtk)
                })?,
                _ => speed - s * tk0,
            };
            let (tk, _) = self.kinetic(v, fc);
            return Some(slipping(v, tk, tk, None));
        }
        // The excess of the holding torque over the threshold: <= 0 at t, > 0 at t + dt.
        let (excess_prev, excess) = (prev.torque_nm.abs() - prev.threshold_nm, hold - threshold);
        let f = (excess_prev / (excess_prev - excess)).clamp(0.0, 1.0);
        let late = 1.0 - f;
        let threshold_f = prev.threshold_nm + f * (threshold - prev.threshold_nm);
        let tk0_f = prev.kinetic_rest_nm + f * (tk0 - prev.kinetic_rest_nm);
        // v = s (1 - f) (Te_f - Tk_f(0) + |T*| - Tk(v)).
        let drive = threshold_f - tk0_f + hold;
        let v = match self.law {
            BitLaw::Stribeck if fc > 0.0 => {
                let hi = s * late * drive.max(hold);
                bracketed_newton(0.0, hi, s * late * (drive - tk0), hi, |v| {
                    let (tk, dtk) = self.kinetic(v, fc);
                    (v - s * late * (drive - tk), 1.0 + s * late * dtk)
                })?
            }
            _ => s * late * (drive - tk0),
        };
        let (tk, _) = self.kinetic(v, fc);
        Some(slipping(v, tk, hold - v / s, Some(f)))
    }
}

/// The rate-independent stick/slip law of an interval: a stuck bit holds any torque in
/// [-T_back, T_fwd], a bit slipping forwards meets T_fwd and one slipping backwards
/// -T_back (the RGD law, docs/model.md section 3.1). The same steps as
/// [`RockTorque::step`] with a threshold per direction and no static/kinetic drop, so
/// that the breakaway step's exact impulse gives v = s (1 - f) (|T*| - T_e). `prev`'s
/// `threshold_nm` and `kinetic_rest_nm` carry the forward and backward bounds at t.
#[inline]
pub fn step_interval(prev: &BitState, v_free: f64, s: f64, forward: f64, backward: f64) -> BitStep {
    let t_star = v_free / s;
    let bound = |d: f64| if d > 0.0 { forward } else { backward };
    let state =
        |stuck, torque_nm| BitState { stuck, torque_nm, threshold_nm: forward, kinetic_rest_nm: backward };
    let stick = || BitStep {
        state: state(true, t_star.clamp(-backward, forward)),
        // The holding torque within its bounds, as RockTorque::step reports it.
        torque_nm: t_star.clamp(-backward, forward),
        applied_torque_nm: t_star,
        speed_rad_s: 0.0,
        breakaway_fraction: None,
    };
    if !prev.stuck {
        // Slipping in direction d: sticks when its speed would reach zero in the step.
        let d = prev.torque_nm.signum();
        let te = bound(d);
        if t_star * d <= te {
            return stick();
        }
        let v = v_free.abs() - s * te;
        return BitStep {
            state: state(false, d * te),
            torque_nm: d * te,
            applied_torque_nm: d * te,
            speed_rad_s: d * v,
            breakaway_fraction: None,
        };
    }
    if (-backward..=forward).contains(&t_star) {
        return stick();
    }
    // Breakaway in the direction of T*: the excess over that direction's bound crosses
    // zero at f.
    let d = t_star.signum();
    let (te_prev, te) = if d > 0.0 { (prev.threshold_nm, forward) } else { (prev.kinetic_rest_nm, backward) };
    let hold = t_star.abs();
    let (excess_prev, excess) = (d * prev.torque_nm - te_prev, hold - te);
    let f = (excess_prev / (excess_prev - excess)).clamp(0.0, 1.0);
    let v = s * (1.0 - f) * (hold - te);
    BitStep {
        state: state(false, d * te),
        torque_nm: d * te,
        applied_torque_nm: d * (hold - v / s),
        speed_rad_s: d * v,
        breakaway_fraction: Some(f),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The interval law: holds within [-T_back, T_fwd], breaks away forwards at T_fwd and
    /// backwards at -T_back with no torque drop, slips at the bound, resticks.
    #[test]
    fn the_interval_law_holds_breaks_away_and_slips_at_its_bounds() {
        let rest = BitState { stuck: true, torque_nm: 0.0, threshold_nm: 3000.0, kinetic_rest_nm: 800.0 };
        let s = 1e-3;
        let hold = step_interval(&rest, 2.5, s, 3000.0, 800.0);
        assert!(hold.stuck() && hold.torque_nm == 2500.0 && hold.speed_rad_s == 0.0);
        let back = step_interval(&rest, -0.7, s, 3000.0, 800.0);
        assert!(back.stuck() && (back.torque_nm + 700.0).abs() < 1e-9);
        // From 2500 to 3500 N m against 3000: f = 0.5, v = s (1 - f) (3500 - 3000).
        let held = BitState { torque_nm: 2500.0, ..rest };
        let go = step_interval(&held, 3.5, s, 3000.0, 800.0);
        assert_eq!(go.breakaway_fraction, Some(0.5));
        assert!((go.speed_rad_s - 0.25).abs() < 1e-12 && go.torque_nm == 3000.0, "{go:?}");
        assert!((go.applied_torque_nm - 3250.0).abs() < 1e-9);
        // Backwards: at -800 N m, cutters not cutting.
        let held_back = BitState { torque_nm: -700.0, ..rest };
        let rev = step_interval(&held_back, -0.9, s, 3000.0, 800.0);
        assert!(!rev.stuck() && rev.torque_nm == -800.0 && rev.speed_rad_s < 0.0, "{rev:?}");
        // Slipping forwards: T = T_fwd, v = v_free - s T_fwd; it sticks when v would
        // reach zero.
        let slipping = go.state;
        let slip = step_interval(&slipping, 8.0, s, 3000.0, 800.0);
        assert!(!slip.stuck() && (slip.speed_rad_s - 5.0).abs() < 1e-12);
        assert!(step_interval(&slipping, 2.9, s, 3000.0, 800.0).stuck());
    }

    #[test]
    fn contact_step_solves_its_equation() {
        let c = Contact { km: 7e9 };
        let (x_lin, w) = (1e-3, 2e-9);
        for guess in [0.0, 0.02, 1.0, f64::NAN] {
            let (x, s) = c.solve_step(x_lin, w, guess).unwrap();
            assert!((x + w * c.force(x) - x_lin).abs() < 1e-15, "{x}");
            assert!((x + w * c.force_at((x, s)) - x_lin).abs() < 1e-15, "{x}");
            assert_eq!(s * s, x);
        }
        assert_eq!(c.solve_step(-2e-4, w, 1e-2), Some((-2e-4, 0.0)));
        // A non-finite state is a failed solve, never a panic.
        assert_eq!(c.solve_step(f64::NAN, w, 0.0), None);
        assert_eq!(c.solve_step(f64::INFINITY, w, 0.0), None);
    }

    /// Runs solved together in lanes get the bits each gets alone, whichever lanes finish
    /// first (one off bottom, one failing, the rest with different guesses and stiffness).
    #[test]
    fn contact_steps_in_lanes_are_each_alone() {
        let c = [2e-9 * 7e9, 2e-9 * 3e9, 1e-8 * 7e9, 14.0, 5.0, 14.0];
        let x_lin = [1e-3, 4e-4, 2e-3, -1e-4, f64::NAN, 1e-3];
        let guess = [0.0316, 0.0, 0.05, 0.01, 0.0, 1.0];
        let together = solve_steps(&c, &x_lin, &guess);
        for l in 0..6 {
            let alone = solve_steps(&[c[l]], &[x_lin[l]], &[guess[l]])[0];
            assert_eq!(
                together[l].map(|(x, s)| (x.to_bits(), s.to_bits())),
                alone.map(|(x, s)| (x.to_bits(), s.to_bits()))
            );
        }
        assert!(together[4].is_none() && together[3] == Some((-1e-4, 0.0)));
    }

    #[test]
    fn static_contact_balances_the_load() {
        let c = Contact { km: 7.05e9 };
        let x = c.solve_static(30000.0, 2.6e5).unwrap();
        let total = c.force(x) + 2.6e5 * x;
        assert!((total - 30000.0).abs() < 1e-9 * 30000.0, "{total}");
    }

    #[test]
    fn default_contact_stiffness_is_eq_18() {
        let km = Contact::of(&Model::default()).km;
        let expected = 1.9 * 210e9 * 0.025 * 0.5f64.sqrt();
        assert!((km - expected).abs() < 1e-6 * expected);
    }

    /// A stuck bit holding `hold` under contact force `fc`.
    fn held(law: &RockTorque, hold: f64, fc: f64) -> BitState {
        BitState { torque_nm: hold, ..law.at_rest(fc) }
    }

    /// A bit slipping forwards (`direction` 1) or backwards (-1) under contact force `fc`.
    fn slipping(law: &RockTorque, fc: f64, direction: f64) -> BitState {
        let rest = law.at_rest(fc);
        BitState { stuck: false, torque_nm: direction * rest.kinetic_rest_nm, ..rest }
    }

    #[test]
    fn a_stuck_bit_stays_stuck_up_to_the_threshold() {
        let law = RockTorque::of(&Model::default(), 0.0);
        let fc = 30000.0;
        // Tk = 0.5 * 0.2 * 30000 = 3000, Ts = 5400, s = 1e-3.
        let hold = law.step(&held(&law, 4000.0, fc), 5.0, 1e-3, fc).unwrap();
        assert!(hold.stuck() && hold.torque_nm == 5000.0 && hold.speed_rad_s == 0.0);
        assert_eq!(hold.state.torque_nm, 5000.0);
        // Exactly at the threshold it holds; backwards too.
        let at = law.step(&held(&law, 5000.0, fc), -5.4, 1e-3, fc).unwrap();
        assert!(at.stuck() && at.torque_nm == -5400.0 && at.breakaway_fraction.is_none());
    }

    #[test]
    fn breakaway_starts_the_slip_inside_the_step() {
        let law = RockTorque::of(&Model::default(), 0.0);
        let fc = 30000.0;
        // From 5000 to 6000 N m the holding torque crosses Ts = 5400 at f = 0.4.
        let slip = law.step(&held(&law, 5000.0, fc), 6.0, 1e-3, fc).unwrap();
        assert!(!slip.stuck() && (slip.torque_nm - 3000.0).abs() < 1e-9);
        assert!((slip.breakaway_fraction.unwrap() - 0.4).abs() < 1e-12);
        // v = s (1 - f) (Ts - Tk + |T*| - Tk) = 1e-3 * 0.6 * (2400 + 3000).
        assert!((slip.speed_rad_s - 3.24).abs() < 1e-12, "{slip:?}");
        assert!((slip.applied_torque_nm - (6000.0 - 3240.0)).abs() < 1e-9);
        assert_eq!(slip.state.torque_nm, 3000.0);
        // Backwards, the mirror image.
        let back = law.step(&held(&law, 5000.0, fc), -6.0, 1e-3, fc).unwrap();
        assert_eq!(back.speed_rad_s, -slip.speed_rad_s);
        assert_eq!(back.applied_torque_nm, -slip.applied_torque_nm);
    }

    /// A breakaway early in the step needs a negative torque at its end for the
    /// trapezoid to carry the exact impulse (Ts > 2 Tk here). Its sign follows T*: it
    /// used to be copysign'd to positive, which slowed every such slip start and put
    /// the one-element check's peak torque 1.1e-4 off.
    #[test]
    fn an_early_breakaway_applies_a_torque_of_either_sign() {
        let law = RockTorque::of(&Model::default(), 0.0);
        let fc = 20000.0;
        // Tk = 2000, Ts = 5400: from 5399.9 to 5410 N m, f = 0.1 / 10.1.
        let step = law.step(&held(&law, 5399.9, fc), 5.41, 1e-3, fc).unwrap();
        let f = step.breakaway_fraction.unwrap();
        assert!((f - 0.1 / 10.1).abs() < 1e-12, "{f}");
        let v = 1e-3 * (1.0 - f) * (5400.0 - 2000.0 + 5410.0 - 2000.0);
        assert!((step.speed_rad_s - v).abs() < 1e-12, "{step:?}");
        let applied = 5410.0 - v / 1e-3;
        assert!(applied < 0.0 && (step.applied_torque_nm - applied).abs() < 1e-9, "{step:?}");
        let back = law.step(&held(&law, 5399.9, fc), -5.41, 1e-3, fc).unwrap();
        assert_eq!(back.applied_torque_nm, -step.applied_torque_nm);
        assert_eq!(back.speed_rad_s, -step.speed_rad_s);
    }

    #[test]
    fn a_slipping_bit_slips_and_resticks() {
        let law = RockTorque::of(&Model::default(), 0.0);
        let fc = 30000.0;
        let forwards = slipping(&law, fc, 1.0);
        let slip = law.step(&forwards, 6.0, 1e-3, fc).unwrap();
        assert!((slip.speed_rad_s - 3.0).abs() < 1e-12 && slip.applied_torque_nm == slip.torque_nm);
        assert!(slip.breakaway_fraction.is_none() && !slip.stuck());
        assert_eq!(slip.state.torque_nm, 3000.0);
        let restick = law.step(&forwards, 2.9, 1e-3, fc).unwrap();
        // T* = 2900 N m stops it within the step; the rock's torque at rest, Tk(0), is
        // what is reported, the holding torque what the state keeps.
        assert!(restick.stuck() && restick.applied_torque_nm == 2900.0 && restick.torque_nm == 3000.0);
        assert!((restick.state.torque_nm - 2900.0).abs() < 1e-9);
        // Slipping backwards, the mirror image.
        let backwards = slipping(&law, fc, -1.0);
        let back = law.step(&backwards, -3.5, 1e-3, fc).unwrap();
        assert!(!back.stuck() && (back.torque_nm + 3000.0).abs() < 1e-9);
        assert!((back.speed_rad_s + 0.5).abs() < 1e-12);
        assert_eq!(back.state.torque_nm, -3000.0);
        assert!(law.step(&backwards, -2.9, 1e-3, fc).unwrap().stuck());
    }

    /// A bit slipping forwards whose speed would reach zero early in the step has a T*
    /// of the other sign (the inertia of its deceleration): it sticks, it does not
    /// turn back. It used to slip backwards whenever |T*| > Tk(0), which gave the
    /// one-element check errors above 1e-4 for Ts > 2 Td.
    #[test]
    fn a_slipping_bit_sticks_rather_than_reverse_within_a_step() {
        let law = RockTorque::of(&Model::default(), 0.0);
        let fc = 30000.0;
        let step = law.step(&slipping(&law, fc, 1.0), -3.5, 1e-3, fc).unwrap();
        assert!(step.stuck() && step.speed_rad_s == 0.0 && step.state.torque_nm == -3500.0, "{step:?}");
        assert_eq!(step.applied_torque_nm, -3500.0);
        // Reported: the kinetic torque at the instant of rest, against the slip.
        assert_eq!(step.torque_nm, 3000.0);
        // The state keeps the holding torque within the threshold.
        let hard = law.step(&slipping(&law, fc, 1.0), -9.0, 1e-3, fc).unwrap();
        assert!(hard.stuck() && hard.state.torque_nm == -5400.0, "{hard:?}");
    }

    /// Issue 9: with Tk(0) > Ts the bit holds up to Tk(0), breaks away where the holding
    /// torque reaches Tk(0), and starts slipping forwards with no torque drop (the
    /// speed used to come from Ts, which kicked the bit backwards).
    #[test]
    fn kinetic_torque_above_the_static_threshold_breaks_away_forwards() {
        let law = RockTorque::of(&Model::default(), 0.0);
        let fc = 60000.0;
        // Tk(0) = 0.1 * 60000 = 6000 > Ts = 5400.
        assert_eq!(law.at_rest(fc).threshold_nm, 6000.0);
        let hold = law.step(&held(&law, 5500.0, fc), 5.9, 1e-3, fc).unwrap();
        assert!(hold.stuck() && hold.torque_nm == 5900.0);
        // From 5900 to 6400 N m the holding torque reaches Tk(0) at f = 0.2.
        let slip = law.step(&held(&law, 5900.0, fc), 6.4, 1e-3, fc).unwrap();
        let f = slip.breakaway_fraction.unwrap();
        assert!((f - 0.2).abs() < 1e-12, "{f}");
        // v = s (1 - f) (|T*| - Tk(0)) = 1e-3 * 0.8 * 400.
        assert!((slip.speed_rad_s - 0.32).abs() < 1e-12, "{slip:?}");
        assert!(slip.speed_rad_s > 0.0 && (slip.torque_nm - 6000.0).abs() < 1e-9);
    }

    /// Issue 9: a threshold that moves within the step is interpolated with the holding
    /// torque (their difference crosses zero), not held at its end-of-step value.
    #[test]
    fn a_moving_threshold_is_interpolated_with_the_holding_torque() {
        let mut m = Model::default();
        m.bit.law = crate::model::BitLaw::Stribeck;
        let law = RockTorque::of(&m, 0.0);
        // mu_s r = 0.18: Ts = 5400 at 30 kN, 5040 at 28 kN.
        let prev = held(&law, 5000.0, 30000.0);
        assert!((prev.threshold_nm - 5400.0).abs() < 1e-9);
        let step = law.step(&prev, 5.2, 1e-3, 28000.0).unwrap();
        // Excess -400 at t, 5200 - 5040 = 160 at t + dt: f = 400 / 560.
        let f = step.breakaway_fraction.unwrap();
        assert!((f - 400.0 / 560.0).abs() < 1e-12, "{f}");
        // v = s (1 - f) (Te_f - Tk_f(0) + |T*| - Tk(v)), and Te = Tk(0) for Stribeck.
        let (tk, _) = law.kinetic(step.speed_rad_s, 28000.0);
        let want = 1e-3 * (1.0 - f) * (5200.0 - tk);
        assert!((step.speed_rad_s - want).abs() < 1e-12 * want, "{step:?}");
    }

    #[test]
    fn the_kinetic_torque_at_rest_has_the_bits_of_the_law_at_zero_speed() {
        for law in [BitLaw::Threshold, BitLaw::Stribeck] {
            for (mu, mu_s, vs) in [(0.5, 0.8, 1.0), (0.3, 0.31, 0.07), (0.61, 0.6, 13.0), (0.1, 0.9, 1e-3)] {
                let mut m = Model::default();
                (m.bit.law, m.bit.friction, m.bit.static_friction, m.bit.stribeck_speed_rad_s) =
                    (law, mu, mu_s, vs);
                let rock = RockTorque::of(&m, 123.456);
                for fc in [-1.0, 0.0, 1e-300, 0.37, 98_765.432_1, 3.3e6, f64::NAN] {
                    assert_eq!(
                        rock.kinetic_at_rest(fc).to_bits(),
                        rock.kinetic(0.0, fc).0.to_bits(),
                        "{law:?} {mu} {mu_s} {vs} {fc}"
                    );
                }
            }
        }
    }

    #[test]
    fn stribeck_slip_speed_solves_its_equation() {
        let mut m = Model::default();
        m.bit.law = crate::model::BitLaw::Stribeck;
        let law = RockTorque::of(&m, 100.0);
        let fc = 30000.0;
        assert!((law.static_threshold(fc) - 5500.0).abs() < 1e-9);
        let step = law.step(&slipping(&law, fc, 1.0), 8.0, 1e-3, fc).unwrap();
        assert!(!step.stuck());
        let v = step.speed_rad_s;
        let (tk, _) = law.kinetic(v, fc);
        assert!((v - (8.0 - 1e-3 * tk)).abs() < 1e-12 * 8.0, "{v}");
        assert!((step.torque_nm - tk).abs() < 1e-12 * tk);
        // Breakaway: v = s (1 - f) (Ts - Tk(0) + |T*| - Tk(v)), Ts = Tk(0) for Stribeck.
        let b = law.step(&held(&law, 5000.0, fc), 8.0, 1e-3, fc).unwrap();
        let f = b.breakaway_fraction.unwrap();
        assert!((f - 500.0 / 3000.0).abs() < 1e-12);
        let (tk, _) = law.kinetic(b.speed_rad_s, fc);
        let want = 1e-3 * (1.0 - f) * (8000.0 - tk);
        assert!((b.speed_rad_s - want).abs() < 1e-12 * want, "{b:?}");
    }

    /// A bounce (contact lost) leaves only the wall torque: a stuck bit holding more
    /// breaks away where the falling threshold meets the holding torque.
    #[test]
    fn losing_contact_breaks_a_stuck_bit_free() {
        let law = RockTorque::of(&Model::default(), 250.0);
        let prev = held(&law, 2000.0, 30000.0);
        assert_eq!(prev.threshold_nm, 5650.0);
        let step = law.step(&prev, 2.0, 1e-3, 0.0).unwrap();
        // Excess -3650 at t, 2000 - 250 = 1750 at t + dt.
        let f = step.breakaway_fraction.unwrap();
        assert!((f - 3650.0 / 5400.0).abs() < 1e-12, "{f}");
        assert_eq!(step.torque_nm, 250.0);
        assert!(step.speed_rad_s > 0.0 && step.speed_rad_s < 2.0);
    }

    #[test]
    fn off_bottom_only_the_wall_resists() {
        let law = RockTorque::of(&Model::default(), 250.0);
        assert_eq!(law.static_threshold(0.0), 250.0);
        assert_eq!(law.kinetic(3.0, 0.0), (250.0, 0.0));
    }
}
