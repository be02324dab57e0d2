//! The PI top drive (docs/model.md section 2.1): its gains, the chain with the drive as
//! node 0, and the torque limit with anti-windup inside the factor-once step.
//!
//! In `pi` mode node 0 is a degree of freedom of inertia J_td + j_0 (the drive and the
//! half element it carries). The motor torque is T_m = P (w_sp - theta'_0) + I e with
//! e' = w_sp - theta'_0. Writing e = theta_ref - theta_0 with theta_ref = w_sp t - delta,
//! the unsaturated controller is exactly a spring I and a dashpot P from node 0 to a
//! frame that turns at w_sp. In the twist coordinates of the step (phi = theta - Omega t,
//! Omega = w_sp) the frame sits at -delta, so the spring is one more element of the
//! chain, the dashpot one more term of C at node 0, and the drive's load is -I delta: K^
//! stays tridiagonal and constant, and is factored once. The anti-windup offset delta
//! changes only on saturated steps, so that the controller's torque is the limit there.

use crate::chain::{Chain, Discretisation};
use crate::modal::{Rayleigh, natural_frequencies_rad_s};
use crate::model::{Model, Tuning};

/// The torsional impedance Z = J_p sqrt(G rho) of the top section, N m s/rad: the
/// torque per unit speed of a wave travelling down the pipe.
pub fn torsional_impedance(model: &Model) -> f64 {
    let s = &model.sections[0];
    s.polar_moment_m4() * (s.shear_modulus_pa * s.density_kg_m3).sqrt()
}

/// A PI drive's gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Proportional gain P, N m s/rad.
    pub proportional_nm_s: f64,
    /// Integral gain I, N m/rad.
    pub integral_nm_per_rad: f64,
}

/// The gains of `model`'s drive: the explicit ones where given, else the tuning's, with
/// `torsion` the string's torsional chain (whose lowest mode, with the top held, is the
/// soft-torque tuning's frequency).
pub fn gains(model: &Model, torsion: &Chain) -> Gains {
    let d = &model.top_drive;
    let z = torsional_impedance(model);
    let (p, i) = match d.tuning {
        Tuning::Stiff => (100.0 * z, 5.0 * d.inertia_kg_m2),
        Tuning::SoftTorque => {
            let wc = natural_frequencies_rad_s(torsion, 1)[0];
            (4.0 * z, wc * wc * d.inertia_kg_m2)
        }
    };
    Gains {
        proportional_nm_s: d.proportional_nm_s.unwrap_or(p),
        integral_nm_per_rad: d.integral_nm_per_rad.unwrap_or(i),
    }
}

/// The torsional chain with the drive as node 0: mass J_td + j_0, tied to the frame by
/// the integral spring I, then the string.
pub fn chain_with_drive(d: &Discretisation, inertia_kg_m2: f64, gains: Gains) -> Chain {
    d.torsion.with_top(inertia_kg_m2 + d.top_inertia_kg_m2, gains.integral_nm_per_rad)
}

/// The damping node 0 needs beyond the Rayleigh pair of the string: the dashpot P, less
/// what alpha M and beta K would put on the drive's inertia and the integral spring
/// (Rayleigh damping is the string's; alpha J_td Omega would be a false steady drag).
pub fn top_damping(rayleigh: Rayleigh, inertia_kg_m2: f64, gains: Gains) -> f64 {
    gains.proportional_nm_s - rayleigh.beta * gains.integral_nm_per_rad - rayleigh.alpha * inertia_kg_m2
}

/// The reflection coefficient r = (Z - C) / (Z + C) of a drive of impedance
/// C(i w) = P + I / (i w) + i w J to a torsional wave of angular frequency `w` coming up
/// a pipe of impedance `z`, as (re, im). |r| = 1 for an imposed speed (C infinite, r =
/// -1) and for a free top (C = 0, r = 1); 0 for a matched damper (C = Z).
pub fn reflection(z: f64, gains: Gains, inertia_kg_m2: f64, w: f64) -> (f64, f64) {
    // C = P + i (w J - I / w).
    let (cr, ci) = (gains.proportional_nm_s, w * inertia_kg_m2 - gains.integral_nm_per_rad / w);
    let (nr, ni) = (z - cr, -ci);
    let (dr, di) = (z + cr, ci);
    let den = dr * dr + di * di;
    ((nr * dr + ni * di) / den, (ni * dr - nr * di) / den)
}

/// The drive during a run: its controller and the constants of the saturated step.
#[derive(Clone, Debug)]
pub struct PiDrive {
    p: f64,
    i: f64,
    /// The torque limit T_max, N m.
    pub torque_limit: f64,
    /// alpha J_td Omega: the load that gives back the Rayleigh drag the body load puts on
    /// the drive's own inertia.
    drag_back: f64,
    /// The anti-windup offset delta of theta_ref, rad.
    delta: f64,
    /// B = I + a1 P: the controller torque's slope against node 0's displacement.
    b: f64,
    /// 1 - B w_top_0 > 0.
    denominator: f64,
    /// Node 0's response to a unit force at the bit (and the bit's to one at node 0).
    coupling: f64,
    a1: f64,
}

/// The bit's scalar problem in a saturated step: its free speed and compliance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Saturated {
    /// The torque the motor holds, +-T_max.
    pub torque_nm: f64,
    /// The bit's free speed with the motor at the limit, rad/s.
    pub v_free: f64,
    /// The bit's speed per unit bit torque with the motor at the limit.
    pub compliance: f64,
    /// The controller's torque with neither the bit's force nor the correction.
    free_torque: f64,
}

impl PiDrive {
    /// The drive for a run: `w_top_0` and `coupling` are node 0's responses to unit
    /// forces at node 0 and at the bit ([`crate::newmark::Field::solve_top_response`]).
    pub fn new(
        gains: Gains,
        torque_limit: f64,
        drag_back: f64,
        a1: f64,
        w_top_0: f64,
        coupling: f64,
    ) -> PiDrive {
        let (p, i) = (gains.proportional_nm_s, gains.integral_nm_per_rad);
        let b = i + a1 * p;
        PiDrive { p, i, torque_limit, drag_back, delta: 0.0, b, denominator: 1.0 - b * w_top_0, coupling, a1 }
    }

    /// The load on node 0 in the next step: I theta_ref in the twist, -I delta, plus the
    /// drag given back.
    #[inline]
    pub fn load(&self) -> f64 {
        -self.i * self.delta + self.drag_back
    }

    /// The controller's torque at node 0's twist `u0` and twist rate `v0`:
    /// T_PI = I (theta_ref - theta_0) + P (w_sp - theta'_0) = -I (u0 + delta) - P v0.
    #[inline]
    pub fn torque(&self, u0: f64, v0: f64) -> f64 {
        -self.i * (u0 + self.delta) - self.p * v0
    }

    /// The saturated step's bit problem, when the unsaturated step left the controller at
    /// `torque` beyond the limit with bit force `g_bit`, and the bit's free speed and
    /// compliance were `v_free` and `s`. With the motor at T_sat the step adds a force g
    /// at node 0 so that T_PI + g = T_sat; node 0 and the bit are coupled through K^, so
    /// the bit sees v_free' = v_free + a1 c (T_sat - T_f) / D and s' = s + a1 B c^2 / D,
    /// with T_f the controller's torque without the bit's force, c = (K^-1)_{0,bit} and
    /// D = 1 - B (K^-1)_{00}: still one scalar equation.
    pub fn saturated(&self, torque: f64, g_bit: f64, v_free: f64, s: f64) -> Saturated {
        let t_sat = self.torque_limit.copysign(torque);
        let free_torque = torque + self.b * g_bit * self.coupling;
        let c = self.coupling;
        Saturated {
            torque_nm: t_sat,
            v_free: v_free + self.a1 * c * (t_sat - free_torque) / self.denominator,
            compliance: s + self.a1 * self.b * c * c / self.denominator,
            free_torque,
        }
    }

    /// The force at node 0 that holds the motor at the limit, given the bit force
    /// `g_bit` of the saturated step.
    pub fn correction(&self, sat: &Saturated, g_bit: f64) -> f64 {
        (sat.torque_nm - sat.free_torque + self.b * g_bit * self.coupling) / self.denominator
    }

    /// Anti-windup: after a saturated step, delta such that the controller's torque at
    /// node 0's new state is the limit held (with no integral gain there is nothing to
    /// wind up).
    pub fn hold_at(&mut self, t_sat: f64, u0: f64, v0: f64) {
        if self.i > 0.0 {
            self.delta = -(t_sat + self.p * v0) / self.i - u0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::discretise;
    use crate::model::{DriveMode, TopDrive};

    fn pi(tuning: Tuning) -> Model {
        Model {
            top_drive: TopDrive { mode: DriveMode::Pi, tuning, ..TopDrive::default() },
            ..Model::default()
        }
    }

    #[test]
    fn table_1_impedance_and_the_named_tunings() {
        let m = pi(Tuning::Stiff);
        let z = torsional_impedance(&m);
        assert!((z - 403.4).abs() < 0.05, "{z}");
        let d = discretise(&m, 20);
        let stiff = gains(&m, &d.torsion);
        assert!((stiff.proportional_nm_s - 100.0 * z).abs() < 1e-9 && stiff.integral_nm_per_rad == 10000.0);
        let soft = gains(&pi(Tuning::SoftTorque), &d.torsion);
        // The lumped chain's lowest fixed-top mode, near c / 4L = 0.266 Hz.
        let wc = (soft.integral_nm_per_rad / 2000.0).sqrt();
        assert!((wc / (2.0 * std::f64::consts::PI) - 0.266).abs() < 0.001, "{wc}");
        assert!((soft.proportional_nm_s - 4.0 * z).abs() < 1e-9);
        let mut explicit = pi(Tuning::SoftTorque);
        explicit.top_drive.proportional_nm_s = Some(1.0);
        let g = gains(&explicit, &d.torsion);
        assert_eq!((g.proportional_nm_s, g.integral_nm_per_rad), (1.0, soft.integral_nm_per_rad));
    }

    /// Issue 16's reflection coefficients at the stick-slip frequency: |r| = 0.980 for the
    /// stiff tuning, 0.600 for soft torque, 0 for a matched damper.
    #[test]
    fn reflection_coefficients_of_the_tunings() {
        let d = discretise(&pi(Tuning::Stiff), 20);
        let z = torsional_impedance(&Model::default());
        let wc = 2.0 * std::f64::consts::PI * 0.266;
        let abs = |g: Gains| {
            let (re, im) = reflection(z, g, 2000.0, wc);
            (re * re + im * im).sqrt()
        };
        let stiff = gains(&pi(Tuning::Stiff), &d.torsion);
        let soft = Gains { proportional_nm_s: 4.0 * z, integral_nm_per_rad: wc * wc * 2000.0 };
        assert!((abs(stiff) - 0.980).abs() < 5e-4, "{}", abs(stiff));
        assert!((abs(soft) - 0.600).abs() < 5e-4, "{}", abs(soft));
        let matched = Gains { proportional_nm_s: z, integral_nm_per_rad: 0.0 };
        assert_eq!(reflection(z, matched, 0.0, wc), (0.0, 0.0));
        let free = Gains { proportional_nm_s: 0.0, integral_nm_per_rad: 0.0 };
        assert_eq!(reflection(z, free, 0.0, wc), (1.0, 0.0));
        // An imposed speed is the limit of an infinite damper.
        let imposed = Gains { proportional_nm_s: 1e12 * z, integral_nm_per_rad: 0.0 };
        assert!((reflection(z, imposed, 0.0, wc).0 + 1.0).abs() < 1e-11);
    }

    use crate::newmark::{Field, Newmark};
    use crate::solver::SparseCholesky;

    const NONE: Rayleigh = Rayleigh { alpha: 0.0, beta: 0.0 };

    /// A field of the string with a drive of inertia `j` and `gains` at the top (no
    /// Rayleigh damping), or held at the top (imposed) when `gains` is `None`.
    fn string(elements: usize, j: f64, gains: Option<Gains>, dt: f64) -> Field<SparseCholesky> {
        let d = discretise(&Model::default(), elements);
        let nm = Newmark::new(dt, 0.25, 0.5);
        match gains {
            None => Field::new(&d.torsion, NONE, nm).unwrap(),
            Some(g) => {
                let chain = chain_with_drive(&d, j, g);
                Field::with_top_damping(&chain, NONE, nm, top_damping(NONE, j, g)).unwrap()
            }
        }
    }

    /// docs/model.md check T1: a 1 kN m half-sine torque pulse of 0.2 s at a free bit
    /// travels up, reflects at the top and comes back after 2L/c = 1.879 s; the returning
    /// bit-speed peak over the incident one is 2r: 0 for a matched damper (P = Z, no
    /// inertia or spring), -2 for an imposed speed, +2 for a free top.
    #[test]
    fn check_t1_the_drive_reflects_a_torque_pulse_as_its_impedance_says() {
        let z = torsional_impedance(&Model::default());
        let zero = Gains { proportional_nm_s: 0.0, integral_nm_per_rad: 0.0 };
        let matched = Gains { proportional_nm_s: z, ..zero };
        let dt = 2e-4;
        let ratio = |mut f: Field<SparseCholesky>| {
            let (mut incident, mut returning) = (0.0f64, 0.0f64);
            for k in 1..=(2.4 / dt) as usize {
                let t = k as f64 * dt;
                let torque = if t < 0.2 { 1000.0 * (std::f64::consts::PI * t / 0.2).sin() } else { 0.0 };
                f.predict(0.0, torque);
                f.correct(0.0);
                let v = f.bit_state().1;
                if t < 0.4 && v.abs() > incident.abs() {
                    incident = v;
                }
                if t > 1.8 && v.abs() > returning.abs() {
                    returning = v;
                }
            }
            // The incident peak is T / Z.
            assert!((incident * z / 1000.0 - 1.0).abs() < 0.01, "incident {incident}");
            returning / incident
        };
        let r_matched = ratio(string(200, 0.0, Some(matched), dt));
        let r_imposed = ratio(string(200, 0.0, None, dt));
        let r_free = ratio(string(200, 0.0, Some(zero), dt));
        eprintln!(
            "T1: returning / incident bit speed: matched {r_matched:.4}, imposed {r_imposed:.4}, free {r_free:.4}"
        );
        assert!(r_matched.abs() <= 0.01, "matched {r_matched} (tolerance 0.01)");
        assert!((r_imposed + 2.0).abs() <= 0.04, "imposed {r_imposed} (expected -2 +- 0.04)");
        assert!((r_free - 2.0).abs() <= 0.04, "free {r_free} (expected 2 +- 0.04)");
    }

    /// Complex numbers, as much as the mode checks need.
    #[derive(Clone, Copy, Debug)]
    struct C(f64, f64);

    impl std::ops::Add for C {
        type Output = C;
        fn add(self, o: C) -> C {
            C(self.0 + o.0, self.1 + o.1)
        }
    }
    impl std::ops::Sub for C {
        type Output = C;
        fn sub(self, o: C) -> C {
            C(self.0 - o.0, self.1 - o.1)
        }
    }
    impl std::ops::Mul for C {
        type Output = C;
        fn mul(self, o: C) -> C {
            C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
        }
    }
    impl std::ops::Div for C {
        type Output = C;
        fn div(self, o: C) -> C {
            let d = o.0 * o.0 + o.1 * o.1;
            C((self.0 * o.0 + self.1 * o.1) / d, (self.1 * o.0 - self.0 * o.1) / d)
        }
    }
    impl C {
        fn r(x: f64) -> C {
            C(x, 0.0)
        }
        fn exp(self) -> C {
            let m = self.0.exp();
            C(m * self.1.cos(), m * self.1.sin())
        }
        fn abs(self) -> f64 {
            self.0.hypot(self.1)
        }
    }

    /// The root near `s` of the continuous string's characteristic equation with a drive
    /// of impedance C(s) = P + I/s + s J at the top and a free bit:
    /// e^{2 s L / c} (Z + C(s)) = Z - C(s), by Newton's method.
    fn continuous_root(g: Gains, j: f64, mut s: C) -> C {
        let m = Model::default();
        let sec = &m.sections[0];
        let tau = 2.0 * sec.length_m / (sec.shear_modulus_pa / sec.density_kg_m3).sqrt();
        let z = C::r(torsional_impedance(&m));
        let (p, i, j) = (C::r(g.proportional_nm_s), C::r(g.integral_nm_per_rad), C::r(j));
        for _ in 0..100 {
            let cs = p + i / s + s * j;
            let dc = j - i / (s * s);
            let e = (C::r(tau) * s).exp();
            let f = e * (z + cs) - (z - cs);
            let df = C::r(tau) * e * (z + cs) + e * dc + dc;
            s = s - f / df;
        }
        s
    }

    /// The root near `s` of det(s^2 M + s C + K) for the field's chain (tridiagonal, C
    /// only at node 0): Newton on the determinant, whose log-derivative the LDL^T pivot
    /// recurrence gives. Returns the root and its mode shape.
    fn discrete_root(chain: &Chain, c0: f64, mut s: C) -> (C, Vec<C>) {
        let (kd, ko) = (chain.stiffness_diagonal(), chain.stiffness_off_diagonal());
        let n = chain.len();
        let diag = |s: C, i: usize| {
            let c = if i == 0 { c0 } else { 0.0 };
            (s * s * C::r(chain.mass[i]) + s * C::r(c) + C::r(kd[i]), C::r(2.0 * chain.mass[i]) * s + C::r(c))
        };
        for _ in 0..100 {
            let (mut d, mut dd) = diag(s, 0);
            let mut log_derivative = dd / d;
            for i in 1..n {
                let (t, dt) = diag(s, i);
                let k2 = C::r(ko[i - 1] * ko[i - 1]);
                let (d_prev, dd_prev) = (d, dd);
                d = t - k2 / d_prev;
                dd = dt + k2 * dd_prev / (d_prev * d_prev);
                log_derivative = log_derivative + dd / d;
            }
            s = s - C::r(1.0) / log_derivative;
        }
        // The mode shape from the first row down.
        let mut phi = vec![C::r(1.0)];
        for i in 0..n - 1 {
            let before = if i == 0 { C::r(0.0) } else { C::r(ko[i - 1]) * phi[i - 1] };
            let next = C::r(0.0) - (before + diag(s, i).0 * phi[i]) / C::r(ko[i]);
            phi.push(next);
        }
        (s, phi)
    }

    /// docs/model.md check T2: the closed-loop modes of string and drive (20 elements, no
    /// Rayleigh damping, a free bit) against the roots of the continuous characteristic
    /// equation, to 0.5%; and Newmark's free decay of the lowest mode against its
    /// eigenvalue's real part, to 2%.
    #[test]
    fn check_t2_closed_loop_modes_match_the_continuous_string() {
        let z = torsional_impedance(&Model::default());
        let d = discretise(&Model::default(), 20);
        let j = 2000.0;
        let wc = 2.0 * std::f64::consts::PI * 0.266;
        let stiff = gains(&pi(Tuning::Stiff), &d.torsion);
        let soft = Gains { proportional_nm_s: 4.0 * z, integral_nm_per_rad: wc * wc * j };
        let matched = Gains { proportional_nm_s: z, ..soft };
        // The design notes' roots (from a prototype), which Newton refines here.
        let cases = [
            (stiff, C(-0.0106, 1.6708)),
            (soft, C(-0.1759, 1.4077)),
            (soft, C(-0.2115, 1.9214)),
            (matched, C(-0.0417, 1.3675)),
        ];
        for (g, guess) in cases {
            let exact = continuous_root(g, j, guess);
            assert!((exact - guess).abs() < 2e-4, "continuous root {exact:?} vs the notes' {guess:?}");
            let chain = chain_with_drive(&d, j, g);
            let (lumped, phi) = discrete_root(&chain, g.proportional_nm_s, exact);
            let error = (lumped - exact).abs() / exact.abs();
            eprintln!("T2: continuous {exact:?}, lumped {lumped:?}, error {error:.2e}");
            assert!(error < 0.005, "{g:?}: lumped {lumped:?} vs continuous {exact:?}, error {error:e}");

            // Free decay of that mode under Newmark: u = Re(phi), v = Re(s phi).
            let dt = 1e-3;
            let mut f = Field::<SparseCholesky>::with_top_damping(
                &chain,
                NONE,
                Newmark::new(dt, 0.25, 0.5),
                top_damping(NONE, j, g),
            )
            .unwrap();
            let u: Vec<f64> = phi.iter().map(|p| p.0).collect();
            f.set_displacement(&u);
            f.set_mode_velocity(&phi.iter().map(|p| (lumped * *p).0).collect::<Vec<_>>());
            f.set_consistent_acceleration(0.0, 0.0);
            // Successive peaks of the bit's displacement decay by e^{Re(s) pi / Im(s)}.
            let mut peaks: Vec<(f64, f64)> = Vec::new();
            let (mut prev, mut prev2) = (f.bit_state().0, f64::NAN);
            let cycles = 4.0 * std::f64::consts::PI / lumped.1;
            for k in 1..=(cycles / dt) as usize {
                f.predict(0.0, 0.0);
                f.correct(0.0);
                let x = f.bit_state().0;
                if prev.abs() > x.abs() && prev.abs() > prev2.abs() {
                    peaks.push(((k - 1) as f64 * dt, prev.abs()));
                }
                (prev2, prev) = (prev, x);
            }
            let (first, last) = (peaks[0], peaks[peaks.len() - 1]);
            let decay = (last.1 / first.1).ln() / (last.0 - first.0);
            let error = (decay - lumped.0).abs() / lumped.0.abs();
            eprintln!("T2: Newmark decay {decay:.5} vs Re(s) {:.5}, error {error:.2e}", lumped.0);
            assert!(
                peaks.len() >= 3 && error < 0.02,
                "{g:?}: decay {decay} vs Re(s) {}, error {error:e}",
                lumped.0
            );
        }
    }
}
