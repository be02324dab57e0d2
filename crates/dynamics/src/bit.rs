//! The bit: Hertz rock contact (eqs 15-18), the rock torque laws (eqs 19-29) and the
//! scalar equations they leave at each step (MODEL.md sections 2, 3, 5).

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

    /// Solves x = x_lin - w Fc(x) for the bit's displacement (monotone: one root).
    /// `guess` (the previous step's value) only speeds it up.
    #[inline]
    pub fn solve_step(&self, x_lin: f64, w: f64, guess: f64) -> Option<f64> {
        if !x_lin.is_finite() {
            return None;
        }
        if x_lin <= 0.0 {
            return Some(x_lin);
        }
        let c = w * self.km;
        bracketed_newton(0.0, x_lin, guess, x_lin, |x| {
            let r = x.sqrt();
            (x + c * x * r - x_lin, 1.0 + 1.5 * c * r)
        })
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

/// What the bit does in one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BitStep {
    /// The torque on the bit that resists rotation at t + dt, N m.
    pub torque_nm: f64,
    /// The torque that enters the Newmark step. Equal to `torque_nm` except in a
    /// breakaway step, where it is the impulse-equivalent torque (see [`RockTorque::step`]).
    pub applied_torque_nm: f64,
    /// Whether the bit is stuck at the end of the step.
    pub stuck: bool,
    /// The bit speed at t + dt, rad/s.
    pub speed_rad_s: f64,
    /// In a breakaway step, the fraction of the step at which the holding torque
    /// reached the static threshold; `None` otherwise.
    pub breakaway_fraction: Option<f64>,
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
            BitLaw::Stribeck => {
                let drop = (self.static_arm - self.kinetic_arm) * fc;
                let e = (-v / self.stribeck_speed).exp();
                (self.wall_torque_nm + self.kinetic_arm * fc + drop * e, -drop * e / self.stribeck_speed)
            }
        }
    }

    /// The set-valued stick/slip law for one step. `v_free` is the bit speed at t + dt
    /// with no rock torque, `s` > 0 its compliance (v = v_free - s T), `was_stuck` the
    /// previous state, `hold_prev` the holding torque |T| of the previous step (when it
    /// was stuck), `fc` the contact force at t + dt.
    ///
    /// With T* = v_free / s: a stuck bit stays stuck while |T*| <= Ts, a slipping bit
    /// sticks when |T*| <= Tk(0); a bit that would have to slip backwards against a
    /// kinetic torque above |T*| cannot slip and stays stuck. Otherwise it slips with
    /// T = sign(T*) Tk(v), v in [0, |v_free|] solving v = |v_free| - s Tk(v).
    ///
    /// Breakaway (stuck -> slip) happens inside the step, at the fraction f where the
    /// holding torque, linear between `hold_prev` and |T*|, reaches Ts. Newmark's
    /// trapezoid would otherwise start the slip at the middle of every breakaway step,
    /// an O(dt) error that locks the stick-slip cycle to a whole number of steps. So
    /// in that step the torque put into Newmark is the one whose trapezoidal impulse
    /// equals the exact impulse (stuck for f dt, slipping for (1 - f) dt):
    /// T_a = |T*| - (1 - f) (Ts - Tk(0) + |T*| - Tk(v)), and the bit speed is
    /// v = s (|T*| - T_a). The caller then resets the bit's acceleration to the
    /// equation of motion with the physical torque Tk(v), as it resets it to 0 on a stick.
    /// Returns `None` if the slip equation cannot be solved.
    #[inline]
    pub fn step(&self, v_free: f64, s: f64, was_stuck: bool, hold_prev: f64, fc: f64) -> Option<BitStep> {
        let t_star = v_free / s;
        let hold = t_star.abs();
        let (tk0, _) = self.kinetic(0.0, fc);
        let ts = self.static_threshold(fc);
        let stays = if was_stuck { hold <= ts } else { hold <= tk0 };
        if stays || hold <= tk0 {
            return Some(BitStep {
                torque_nm: t_star,
                applied_torque_nm: t_star,
                stuck: true,
                speed_rad_s: 0.0,
                breakaway_fraction: None,
            });
        }
        let speed = v_free.abs();
        if !was_stuck {
            let v = match self.law {
                BitLaw::Stribeck if fc > 0.0 => bracketed_newton(0.0, speed, speed - s * tk0, speed, |v| {
                    let (tk, dtk) = self.kinetic(v, fc);
                    (v + s * tk - speed, 1.0 + s * dtk)
                })?,
                _ => speed - s * tk0,
            };
            let (tk, _) = self.kinetic(v, fc);
            return Some(BitStep {
                torque_nm: tk.copysign(t_star),
                applied_torque_nm: tk.copysign(t_star),
                stuck: false,
                speed_rad_s: v.copysign(v_free),
                breakaway_fraction: None,
            });
        }
        let f = ((ts.max(tk0) - hold_prev) / (hold - hold_prev)).clamp(0.0, 1.0);
        let late = 1.0 - f;
        // v = s (1 - f) (Ts - Tk(0) + |T*| - Tk(v)).
        let v = match self.law {
            BitLaw::Stribeck if fc > 0.0 => {
                let hi = s * late * (ts + hold).max(hold);
                bracketed_newton(0.0, hi, s * late * (hold - tk0), hi, |v| {
                    let (tk, dtk) = self.kinetic(v, fc);
                    (v - s * late * (ts - tk0 + hold - tk), 1.0 - s * late * dtk)
                })?
            }
            _ => s * late * (ts - tk0 + hold - tk0),
        };
        let (tk, _) = self.kinetic(v, fc);
        let applied = hold - v / s;
        Some(BitStep {
            torque_nm: tk.copysign(t_star),
            applied_torque_nm: applied.copysign(t_star),
            stuck: false,
            speed_rad_s: v.copysign(v_free),
            breakaway_fraction: Some(f),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_step_solves_its_equation() {
        let c = Contact { km: 7e9 };
        let (x_lin, w) = (1e-3, 2e-9);
        let x = c.solve_step(x_lin, w, 0.0).unwrap();
        assert!((x + w * c.force(x) - x_lin).abs() < 1e-15, "{x}");
        assert_eq!(c.solve_step(-2e-4, w, 1e-4), Some(-2e-4));
        // A non-finite state is a failed solve, never a panic.
        assert_eq!(c.solve_step(f64::NAN, w, 0.0), None);
        assert_eq!(c.solve_step(f64::INFINITY, w, 0.0), None);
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

    #[test]
    fn threshold_law_sticks_slips_and_resticks() {
        let law = RockTorque::of(&Model::default(), 0.0);
        let fc = 30000.0;
        // Tk = 0.5 * 0.2 * 30000 = 3000, Ts = 5400, s = 1e-3.
        let hold = law.step(5.0, 1e-3, true, 4000.0, fc).unwrap();
        assert!(hold.stuck && hold.torque_nm == 5000.0 && hold.speed_rad_s == 0.0);
        // Breakaway from 5000 to 6000 N m crosses Ts = 5400 at f = 0.4.
        let slip = law.step(6.0, 1e-3, true, 5000.0, fc).unwrap();
        assert!(!slip.stuck && (slip.torque_nm - 3000.0).abs() < 1e-9);
        assert!((slip.breakaway_fraction.unwrap() - 0.4).abs() < 1e-12);
        // v = s (1 - f) (Ts - Tk + |T*| - Tk) = 1e-3 * 0.6 * (2400 + 3000).
        assert!((slip.speed_rad_s - 3.24).abs() < 1e-12, "{slip:?}");
        assert!((slip.applied_torque_nm - (6000.0 - 3240.0)).abs() < 1e-9);
        let slipping = law.step(6.0, 1e-3, false, 0.0, fc).unwrap();
        assert!(
            (slipping.speed_rad_s - 3.0).abs() < 1e-12 && slipping.applied_torque_nm == slipping.torque_nm
        );
        let restick = law.step(-2.9, 1e-3, false, 0.0, fc).unwrap();
        assert!(restick.stuck && (restick.torque_nm + 2900.0).abs() < 1e-9);
        let back = law.step(-3.5, 1e-3, false, 0.0, fc).unwrap();
        assert!(!back.stuck && (back.torque_nm + 3000.0).abs() < 1e-9);
        assert!((back.speed_rad_s + 0.5).abs() < 1e-12);
    }

    #[test]
    fn stribeck_slip_speed_solves_its_equation() {
        let mut m = Model::default();
        m.bit.law = crate::model::BitLaw::Stribeck;
        let law = RockTorque::of(&m, 100.0);
        let fc = 30000.0;
        assert!((law.static_threshold(fc) - 5500.0).abs() < 1e-9);
        let step = law.step(8.0, 1e-3, false, 0.0, fc).unwrap();
        assert!(!step.stuck);
        let v = step.speed_rad_s;
        let (tk, _) = law.kinetic(v, fc);
        assert!((v - (8.0 - 1e-3 * tk)).abs() < 1e-12 * 8.0, "{v}");
        assert!((step.torque_nm - tk).abs() < 1e-12 * tk);
        // Breakaway: v = s (1 - f) (Ts - Tk(0) + |T*| - Tk(v)), Ts = Tk(0) for Stribeck.
        let b = law.step(8.0, 1e-3, true, 5000.0, fc).unwrap();
        let f = b.breakaway_fraction.unwrap();
        let (tk, _) = law.kinetic(b.speed_rad_s, fc);
        let want = 1e-3 * (1.0 - f) * (8000.0 - tk);
        assert!((b.speed_rad_s - want).abs() < 1e-12 * want, "{b:?}");
    }

    #[test]
    fn off_bottom_only_the_wall_resists() {
        let law = RockTorque::of(&Model::default(), 250.0);
        assert_eq!(law.static_threshold(0.0), 250.0);
        assert_eq!(law.kinetic(3.0, 0.0), (250.0, 0.0));
    }
}
