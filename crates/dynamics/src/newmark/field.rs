//! One field of one run: a [`LaneField`] of one lane, with what only a scalar run has:
//! its set-up (the factor, the start state, the consistent accelerations), and the
//! step for a linear solver without a bidiagonal factor (assembly, the solver's own
//! substitutions, then the correction), which the reference solver of the tests takes.

use super::lane_field::{LaneField, Nodes};
use super::packed;
use super::passes::{backward, forward};
use super::scheme::{Ends, Newmark, Node, predictors};
use crate::chain::Chain;
use crate::modal::Rayleigh;
use crate::solver::{FactorError, LinearSolver};

/// The state a field is given before its first step (the static state, a rigid
/// rotation, a mode), from which the predictors of the first step are formed.
#[derive(Clone, Debug)]
struct Start {
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
}

/// One field of the chain under Newmark-beta: its matrices, factor and state.
///
/// The state a step carries is the predictors of the step to come at every node,
/// q~ = u~ + beta v~ (what K multiplies: the elastic force and the stiffness-proportional
/// damping) and v~; the displacement, velocity and acceleration themselves are kept for
/// node 0, node 1 and the bit, which the run reads (docs/model.md section 5.1).
#[derive(Clone)]
pub struct Field<S> {
    /// The matrices, the factor's bidiagonal form and the state: one lane.
    pub(super) lanes: LaneField<1>,
    /// The state set before the first step (set-up only; the steps carry q~ and v~).
    start: Start,
    /// Whether a step has been taken (the set-up's setters are refused after it).
    stepped: bool,
    /// Whether the solver has a bidiagonal factor, so that the passes substitute.
    fused: bool,
    solver: S,
}

impl<S: LinearSolver> Field<S> {
    /// Assembles K^ = K + a0 M + a1 C for the chain, factors it once, and solves for w.
    /// The state starts at rest.
    pub fn new(chain: &Chain, rayleigh: Rayleigh, nm: Newmark) -> Result<Self, FactorError> {
        Field::with_top_damping(chain, rayleigh, nm, 0.0)
    }

    /// [`Field::new`] with C = alpha M + beta K + `top_damping` e_0 e_0^T: a damper from
    /// node 0 to the frame (a PI drive's proportional gain, with the Rayleigh terms that
    /// must not act on the drive taken back out).
    pub fn with_top_damping(
        chain: &Chain,
        rayleigh: Rayleigh,
        nm: Newmark,
        top_damping: f64,
    ) -> Result<Self, FactorError> {
        let n = chain.len();
        let k_diag = chain.stiffness_diagonal();
        let mut k_off = chain.stiffness_off_diagonal();
        let stiff = 1.0 + nm.a1 * rayleigh.beta;
        let inertial = nm.a0 + nm.a1 * rayleigh.alpha;
        let mut diag: Vec<f64> =
            k_diag.iter().zip(&chain.mass).map(|(k, m)| stiff * k + inertial * m).collect();
        if top_damping != 0.0 {
            diag[0] += nm.a1 * top_damping;
        }
        let off: Vec<f64> = k_off.iter().map(|k| stiff * k).collect();
        let mut solver = S::factor(&diag, &off)?;
        let mut w = vec![0.0; n];
        w[n - 1] = 1.0;
        solver.solve_in_place(&mut w);
        // L_{j+1,j} = C_{j+1,j} / C_jj and 1 / D_j = (1 / C_jj)^2 from the Cholesky C.
        let (lower, inv_pivot) = match solver.bidiagonal() {
            Some((d, l)) => ((0..n).map(|j| l[j] * d[j]).collect(), (0..n).map(|j| d[j] * d[j]).collect()),
            None => (Vec::new(), Vec::new()),
        };
        k_off.push(0.0);
        let pu = [nm.dt, nm.dt * nm.dt * (0.5 - nm.beta)];
        let pv = nm.dt * (1.0 - nm.gamma);
        // u~' = u~ + dt v~ + (1 + dt a1 + pu_1 a0) y and v~' = v~ + (a1 + pv a0) y.
        let kv = nm.a1 + pv * nm.a0;
        let kq = 1.0 + nm.dt * nm.a1 + pu[1] * nm.a0 + rayleigh.beta * kv;
        let fused = lower.len() == n;
        let lanes = LaneField {
            mass: chain.mass.clone(),
            k_diag,
            k_off,
            k_top: chain.stiffness[0],
            rayleigh,
            top_damping,
            nm,
            pu,
            pv,
            kq,
            kv,
            w,
            w_top: Vec::new(),
            lower,
            inv_pivot,
            q: vec![[0.0]; n],
            vt: vec![[0.0]; n],
            x: vec![[0.0]; n],
            body: [0.0],
            ends: [Ends::default()],
        };
        let start = Start { u: vec![0.0; n], v: vec![0.0; n], a: vec![0.0; n] };
        Ok(Field { lanes, start, stepped: false, fused, solver })
    }

    /// Solves w_top = K^-1 e_0 (set-up of a drive that can saturate) and returns
    /// (w_top_0, w_0): node 0's response to a unit force at node 0, and to one at the bit
    /// (equal to the bit's response to a force at node 0, K^ being symmetric).
    pub fn solve_top_response(&mut self) -> (f64, f64) {
        let mut w_top = vec![0.0; self.len()];
        w_top[0] = 1.0;
        self.solver.solve_in_place(&mut w_top);
        self.lanes.w_top = w_top;
        (self.lanes.w_top[0], self.lanes.w[0])
    }

    /// Number of free nodes.
    pub fn len(&self) -> usize {
        self.lanes.len()
    }

    /// Index of the bit node.
    pub fn bit(&self) -> usize {
        self.lanes.bit()
    }

    /// The Rayleigh pair of this field.
    pub fn rayleigh(&self) -> Rayleigh {
        self.lanes.rayleigh
    }

    /// Puts a constant load m_i g on every node i, in every step from now on (the mass-
    /// proportional damping of a rigid rotation, when the field is integrated relative
    /// to it). Default 0.
    pub fn set_body_load(&mut self, g: f64) {
        self.lanes.body = [g];
    }

    /// Row i of the tridiagonal product K x.
    fn k_times(&self, x: &[f64], i: usize) -> f64 {
        let f = &self.lanes;
        let mut kx = f.k_diag[i] * x[i];
        if i > 0 {
            kx += f.k_off[i - 1] * x[i - 1];
        }
        if i + 1 < x.len() {
            kx += f.k_off[i] * x[i + 1];
        }
        kx
    }

    /// A set-up change of the start state, and the predictors of the first step anew.
    fn set_up(&mut self, change: impl FnOnce(&mut Start)) {
        assert!(!self.stepped, "the start state is set before the first step");
        change(&mut self.start);
        let f = &mut self.lanes;
        let n = f.len();
        for i in 0..n {
            let node = Node { u: self.start.u[i], v: self.start.v[i], a: self.start.a[i] };
            let (q, vt) = predictors(f.pu, f.pv, f.rayleigh.beta, node);
            (f.q[i], f.vt[i]) = ([q], [vt]);
            if i < 2 || i + 1 == n {
                f.ends[0].set(i, n, node);
            }
        }
    }

    /// Node `i`'s state at t, for node 0, node 1 or the bit.
    #[cfg(test)]
    fn node(&self, i: usize) -> Node {
        self.lanes.ends[0].get(i, self.len())
    }

    /// Sets the bit node's state at t, and its predictors for the step to come.
    fn set_bit(&mut self, node: Node) {
        if !self.stepped {
            let b = self.bit();
            (self.start.u[b], self.start.v[b], self.start.a[b]) = (node.u, node.v, node.a);
        }
        self.lanes.set_bit(0, node);
    }

    /// Sets every node's displacement (the static state, say).
    pub fn set_displacement(&mut self, u: &[f64]) {
        self.set_up(|s| s.u.copy_from_slice(u));
    }

    /// Sets every node's velocity to `v` (a rigid motion).
    pub fn set_velocity(&mut self, v: f64) {
        self.set_up(|s| s.v.fill(v));
    }

    /// Sets every node's velocity (a mode's, say).
    #[cfg(test)]
    pub fn set_mode_velocity(&mut self, v: &[f64]) {
        self.set_up(|s| s.v.copy_from_slice(v));
    }

    /// Sets node 0's velocity (a drive that turns with the frame while the string
    /// is at rest).
    pub fn set_top_velocity(&mut self, v: f64) {
        self.set_up(|s| s.v[0] = v);
    }

    /// Node 0's displacement and velocity.
    #[inline]
    pub fn top_state(&self) -> (f64, f64) {
        self.lanes.top_state(0)
    }

    /// The elastic force in the top string element (between node 0 and node 1; a PI
    /// drive's node 0 is the drive): k_2 (u_1 - u_0).
    #[inline]
    pub fn top_element_force(&self) -> f64 {
        let e = &self.lanes.ends[0];
        self.lanes.k_off[0] * (e.second.u - e.top.u)
    }

    /// The force the frame puts into the top element, elastic and stiffness-proportional
    /// damping: -k_1 (u_1 + beta v_1), with the frame at rest in the field's coordinates.
    #[inline]
    pub fn top_reaction(&self) -> f64 {
        let top = self.lanes.ends[0].top;
        -self.lanes.k_top * (top.u + self.lanes.rayleigh.beta * top.v)
    }

    /// Holds the bit node at velocity `v`, without acceleration (a stuck bit moving
    /// with the frame the field is integrated in).
    pub fn hold_bit(&mut self, v: f64) {
        self.set_bit(Node { v, a: 0.0, ..self.lanes.ends[0].bit });
    }

    /// Adds `da` to the bit node's acceleration (the equation of motion's own torque
    /// in a step where the bit law's torque was an impulse equivalent).
    pub fn add_bit_acceleration(&mut self, da: f64) {
        let bit = self.lanes.ends[0].bit;
        self.set_bit(Node { a: bit.a + da, ..bit });
    }

    /// The bit node's displacement and velocity.
    #[inline]
    pub fn bit_state(&self) -> (f64, f64) {
        self.lanes.bit_state(0)
    }

    /// The force in the top element, which ties node 1 to the table: -k_1 u_1 (N or
    /// N m; the table's own displacement is the frame's zero).
    #[inline]
    pub fn top_force(&self) -> f64 {
        -self.lanes.k_top * self.lanes.ends[0].top.u
    }

    /// [`LaneField::add_response`] of the one lane.
    pub fn add_response(&mut self, g_top: f64, g_bit: f64) {
        self.lanes.add_response(0, g_top, g_bit)
    }

    /// Sets the accelerations from the equations of motion, a = M^-1 (f - C v - K u),
    /// with `f_top` on node 1, `f_bit` on the bit node and the body load on every node.
    pub fn set_consistent_acceleration(&mut self, f_top: f64, f_bit: f64) {
        let n = self.len();
        let f = &self.lanes;
        let (alpha, beta) = (f.rayleigh.alpha, f.rayleigh.beta);
        let a: Vec<f64> = (0..n)
            .map(|i| {
                let (ku, kv) = (self.k_times(&self.start.u, i), self.k_times(&self.start.v, i));
                let mut load = 0.0;
                if i == 0 {
                    load += f_top;
                }
                if i == n - 1 {
                    load += f_bit;
                }
                if i == 0 {
                    load -= f.top_damping * self.start.v[0];
                }
                (load - alpha * f.mass[i] * self.start.v[i] - beta * kv - ku) / f.mass[i] + f.body[0]
            })
            .collect();
        self.set_up(|s| s.a = a);
    }

    /// Builds the right-hand side and solves K^ x = rhs as far as the bit: returns y at
    /// the bit, its displacement beyond the predictor without the bit force
    /// ([`Field::bit_displacement_at`] and [`Field::bit_velocity_at`] turn it into the
    /// bit's displacement and velocity). [`Field::correct`] finishes the step.
    ///
    /// With a bidiagonal factor (the production solver) this is one pass over the nodes,
    /// the assembly of each row fused with the forward substitution through L D L^T,
    /// which leaves the bit's solution at the end; the back substitution is fused with
    /// the correction. Without one, the solver solves the assembled right-hand side.
    #[inline]
    pub fn predict(&mut self, f_top: f64, f_bit: f64) -> f64 {
        self.stepped = true;
        if self.fused {
            return self.lanes.predict(&[(f_top, f_bit)])[0];
        }
        self.assemble(f_top, f_bit);
        let x = self.lanes.x.as_flattened_mut();
        self.solver.solve_in_place(x);
        x[x.len() - 1]
    }

    /// [`Field::predict`] for two fields of the same chain at once, so that their
    /// dependency chains overlap: packed two to a register where they have the same
    /// number of nodes (`packed.rs`), else their passes interleaved. Returns y at the
    /// bit of each.
    #[inline]
    pub fn predict_pair(a: &mut Field<S>, fa: (f64, f64), b: &mut Field<S>, fb: (f64, f64)) -> (f64, f64) {
        (a.stepped, b.stepped) = (true, true);
        if a.fused && b.fused && packed::packs(&a.lanes, &b.lanes) {
            return packed::forward(&mut a.lanes, fa, &mut b.lanes, fb);
        }
        if a.fused && b.fused {
            let (ya, yb) = LaneField::predict_pair(&mut a.lanes, &[fa], &mut b.lanes, &[fb]);
            return (ya[0], yb[0]);
        }
        a.assemble(fa.0, fa.1);
        b.assemble(fb.0, fb.1);
        let (xa, xb) = (a.lanes.x.as_flattened_mut(), b.lanes.x.as_flattened_mut());
        a.solver.solve_pair_in_place(xa, &mut b.solver, xb);
        (xa[xa.len() - 1], xb[xb.len() - 1])
    }

    /// Builds the right-hand side for the next step in x, with `f_top` on node 1, `f_bit`
    /// on the bit and the body load on every node (loads at t + dt, the bit's nonlinear
    /// force left out): the forward pass's rows without their substitution.
    #[inline]
    pub fn assemble(&mut self, f_top: f64, f_bit: f64) {
        self.stepped = true;
        forward::<1, false>(&mut self.lanes, &[(f_top, f_bit)]);
    }

    /// Response of the bit's displacement to a unit bit force, w_bit = (K^-1)_{bit,bit}.
    pub fn bit_compliance(&self) -> f64 {
        self.lanes.w[self.bit()]
    }

    /// The bit's displacement at t + dt if it moves `y_bit` beyond its predictor.
    #[inline]
    pub fn bit_displacement_at(&self, y_bit: f64) -> f64 {
        self.lanes.bit_displacement_at(0, y_bit)
    }

    /// The bit's velocity at t + dt if it moves `y_bit` beyond its predictor.
    #[inline]
    pub fn bit_velocity_at(&self, y_bit: f64) -> f64 {
        self.lanes.bit_velocity_at(0, y_bit)
    }

    /// Bit velocity per unit bit force: v_bit = v_free + a1 w_bit g.
    pub fn bit_velocity_compliance(&self) -> f64 {
        self.lanes.nm.a1 * self.bit_compliance()
    }

    /// Completes the step with bit force `g`: y = x + g w beyond the predictors, the
    /// Newmark updates of the nodes the run reads, and the next step's predictors at
    /// every node (with a bidiagonal factor, in one backward pass fused with the back
    /// substitution).
    #[inline]
    pub fn correct(&mut self, g: f64) {
        if self.fused {
            backward::<1, true>(&mut self.lanes, &[g]);
        } else {
            backward::<1, false>(&mut self.lanes, &[g]);
        }
    }

    /// [`Field::correct`] for two fields at once, their backward passes packed or
    /// interleaved as in [`Field::predict_pair`].
    #[inline]
    pub fn correct_pair(a: &mut Field<S>, ga: f64, b: &mut Field<S>, gb: f64) {
        if a.fused && b.fused && packed::packs(&a.lanes, &b.lanes) {
            packed::backward(&mut a.lanes, ga, &mut b.lanes, gb);
            return;
        }
        if a.fused && b.fused {
            LaneField::correct_pair(&mut a.lanes, &[ga], &mut b.lanes, &[gb]);
            return;
        }
        a.correct(ga);
        b.correct(gb);
    }
}

impl<S: LinearSolver> Nodes for Field<S> {
    #[inline(always)]
    fn top_state(&self) -> (f64, f64) {
        Field::top_state(self)
    }

    #[inline(always)]
    fn top_element_force(&self) -> f64 {
        Field::top_element_force(self)
    }

    #[inline(always)]
    fn top_reaction(&self) -> f64 {
        Field::top_reaction(self)
    }

    #[inline(always)]
    fn top_force(&self) -> f64 {
        Field::top_force(self)
    }

    #[inline(always)]
    fn bit_state(&self) -> (f64, f64) {
        Field::bit_state(self)
    }

    #[inline(always)]
    fn hold_bit(&mut self, v: f64) {
        Field::hold_bit(self, v)
    }

    #[inline(always)]
    fn add_bit_acceleration(&mut self, da: f64) {
        Field::add_bit_acceleration(self, da)
    }

    fn add_response(&mut self, g_top: f64, g_bit: f64) {
        Field::add_response(self, g_top, g_bit)
    }
}

/// Lanes gathered from runs' own fields.
impl<const L: usize> LaneField<L> {
    /// The lanes of `fields`, each set up as a scalar run sets it up, which must share
    /// their chain, damping, constants and factor (the first's are taken).
    pub fn new<S: LinearSolver>(fields: &[&Field<S>; L]) -> LaneField<L> {
        let t = &fields[0].lanes;
        assert!(t.lower.len() == t.q.len(), "lanes need a bidiagonal factor");
        assert!(
            fields
                .iter()
                .all(|f| f.lanes.top_damping == t.top_damping && f.lanes.w_top.len() == t.w_top.len()),
            "lanes share their top damping and top response"
        );
        let gather = |get: fn(&LaneField<1>) -> &[[f64; 1]]| -> Vec<[f64; L]> {
            (0..t.q.len()).map(|i| std::array::from_fn(|k| get(&fields[k].lanes)[i][0])).collect()
        };
        LaneField {
            mass: t.mass.clone(),
            k_diag: t.k_diag.clone(),
            k_off: t.k_off.clone(),
            k_top: t.k_top,
            rayleigh: t.rayleigh,
            top_damping: t.top_damping,
            nm: t.nm,
            pu: t.pu,
            pv: t.pv,
            kq: t.kq,
            kv: t.kv,
            w: t.w.clone(),
            w_top: t.w_top.clone(),
            lower: t.lower.clone(),
            inv_pivot: t.inv_pivot.clone(),
            q: gather(|f| &f.q),
            vt: gather(|f| &f.vt),
            x: vec![[0.0; L]; t.q.len()],
            body: std::array::from_fn(|k| fields[k].lanes.body[0]),
            ends: std::array::from_fn(|k| fields[k].lanes.ends[0]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::SparseCholesky;

    fn chain(n: usize) -> Chain {
        Chain {
            mass: (0..n).map(|i| 1.0 + 0.3 * (i as f64).cos()).collect(),
            stiffness: (0..n).map(|i| 50.0 + 10.0 * (i as f64).sin()).collect(),
        }
    }

    /// Discrete energy 1/2 v^T M v + 1/2 u^T K u (the table held at zero) of a field whose
    /// nodes are all kept (three or fewer).
    fn energy(f: &Field<SparseCholesky>) -> f64 {
        let n = f.len();
        assert!(n <= 3, "only node 0, node 1 and the bit are kept");
        let (u, v): (Vec<f64>, Vec<f64>) = (0..n).map(|i| (f.node(i).u, f.node(i).v)).unzip();
        (0..n).map(|i| 0.5 * f.lanes.mass[i] * v[i] * v[i] + 0.5 * u[i] * f.k_times(&u, i)).sum()
    }

    /// docs/model.md check 3: average acceleration conserves the discrete energy of a free,
    /// undamped vibration to round-off.
    #[test]
    fn undamped_newmark_conserves_energy_to_round_off() {
        // Three nodes, so that every node's state is one the field keeps (node 0, node 1,
        // the bit); `predictor_form_is_the_textbook_step` covers the nodes between.
        let c = chain(3);
        let none = Rayleigh { alpha: 0.0, beta: 0.0 };
        let mut f = Field::<SparseCholesky>::new(&c, none, Newmark::new(0.01, 0.25, 0.5)).unwrap();
        f.set_displacement(&(0..3).map(|i| (i as f64 * 0.7).sin()).collect::<Vec<_>>());
        f.set_consistent_acceleration(0.0, 0.0);
        let e0 = energy(&f);
        let mut worst: f64 = 0.0;
        for _ in 0..20_000 {
            f.predict(0.0, 0.0);
            f.correct(0.0);
            worst = worst.max((energy(&f) - e0).abs() / e0);
        }
        assert!(worst < 1e-12, "relative energy drift {worst:e} (tolerance 1e-12)");
    }

    /// docs/model.md check 3: the phase error of average acceleration is second order: halving
    /// dt quarters it. One mass on one spring, x(0) = 1, compared with cos(w t).
    #[test]
    fn newmark_phase_error_is_second_order() {
        let c = Chain { mass: vec![2.0], stiffness: vec![8.0] };
        let w = 2.0;
        let none = Rayleigh { alpha: 0.0, beta: 0.0 };
        let error = |dt: f64| {
            let mut f = Field::<SparseCholesky>::new(&c, none, Newmark::new(dt, 0.25, 0.5)).unwrap();
            f.set_displacement(&[1.0]);
            f.set_consistent_acceleration(0.0, 0.0);
            let steps = (20.0 / dt).round() as usize;
            let mut worst: f64 = 0.0;
            for k in 1..=steps {
                f.predict(0.0, 0.0);
                f.correct(0.0);
                worst = worst.max((f.bit_state().0 - (w * k as f64 * dt).cos()).abs());
            }
            worst
        };
        let (e1, e2, e3) = (error(0.02), error(0.01), error(0.005));
        let (r1, r2) = (e1 / e2, e2 / e3);
        assert!((3.9..4.1).contains(&r1) && (3.9..4.1).contains(&r2), "ratios {r1} {r2}");
    }

    /// The production solver with its factor hidden: the step takes the unfused path
    /// (assembly, the solver's two substitutions, then the correction: four passes).
    struct Unfused(SparseCholesky);

    impl LinearSolver for Unfused {
        fn factor(diag: &[f64], off: &[f64]) -> Result<Self, FactorError> {
            SparseCholesky::factor(diag, off).map(Unfused)
        }
        fn solve_in_place(&mut self, rhs: &mut [f64]) {
            self.0.solve_in_place(rhs)
        }
    }

    /// The fused passes (assembly with the forward substitution through L D L^T, the back
    /// substitution with the correction, two fields interleaved) solve the unfused step's
    /// system (assembly, faer's L L^T substitutions, the correction) to round-off.
    #[test]
    fn the_fused_step_solves_the_unfused_steps_system() {
        let nm = Newmark::new(1e-3, 0.25, 0.5);
        let (ca, cb) =
            (chain(9), Chain { mass: vec![3.0; 9], stiffness: (0..9).map(|i| 80.0 + i as f64).collect() });
        let r = |c: &Chain| Rayleigh::for_chain(c, 0.05);
        let mut fused = (
            Field::<SparseCholesky>::new(&ca, r(&ca), nm).unwrap(),
            Field::<SparseCholesky>::new(&cb, r(&cb), nm).unwrap(),
        );
        let mut plain = (
            Field::<Unfused>::new(&ca, r(&ca), nm).unwrap(),
            Field::<Unfused>::new(&cb, r(&cb), nm).unwrap(),
        );
        fused.0.set_body_load(-0.3);
        plain.0.set_body_load(-0.3);
        let close = |x: f64, y: f64, what: &str| {
            assert!((x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1e-3), "{what}: {x:e} vs {y:e}");
        };
        for k in 0..400 {
            let t = k as f64 * 1e-3;
            let (fa, fb) = ((0.1 * t.sin(), 2.0 * (3.0 * t).cos()), (0.0, (7.0 * t).sin()));
            let (ya, yb) = Field::predict_pair(&mut fused.0, fa, &mut fused.1, fb);
            let (za, zb) = Field::predict_pair(&mut plain.0, fa, &mut plain.1, fb);
            close(ya, za, "y_bit a");
            close(yb, zb, "y_bit b");
            let (ga, gb) = (-0.5 * ya, 0.25 * yb.cos());
            Field::correct_pair(&mut fused.0, ga, &mut fused.1, gb);
            Field::correct_pair(&mut plain.0, ga, &mut plain.1, gb);
            // And one field alone.
            let y = fused.1.predict(0.2, -0.1);
            close(y, plain.1.predict(0.2, -0.1), "y_bit alone");
            fused.1.correct(0.01 * y);
            plain.1.correct(0.01 * y);
        }
        for (f, p) in [
            (&fused.0.lanes.q, &plain.0.lanes.q),
            (&fused.0.lanes.vt, &plain.0.lanes.vt),
            (&fused.1.lanes.q, &plain.1.lanes.q),
        ] {
            f.iter().zip(p.iter()).for_each(|(x, y)| close(x[0], y[0], "predictor"));
        }
        assert!(fused.0.lanes.q.iter().any(|u| u[0] != 0.0), "the test moved nothing");
    }

    /// One run's two fields of one length step packed two to a register
    /// (`packed.rs`), and give each field's own passes' bits: the predictors, the right-
    /// hand side's solution, the ends and the bit's y, with a top damper on one field.
    #[test]
    fn the_packed_passes_give_each_fields_own_bits() {
        let nm = Newmark::new(1e-3, 0.25, 0.5);
        let (ca, cb) =
            (chain(9), Chain { mass: vec![3.0; 9], stiffness: (0..9).map(|i| 80.0 + i as f64).collect() });
        let r = |c: &Chain| Rayleigh::for_chain(c, 0.05);
        let mut packed = (
            Field::<SparseCholesky>::new(&ca, r(&ca), nm).unwrap(),
            Field::<SparseCholesky>::new(&cb, r(&cb), nm).unwrap(),
        );
        packed.0.set_body_load(-0.3);
        packed.1.lanes.top_damping = 0.7;
        let mut alone = packed.clone();
        for k in 0..400 {
            let t = k as f64 * 1e-3;
            let (fa, fb) = ((0.1 * t.sin(), 2.0 * (3.0 * t).cos()), (0.4 * t.cos(), (7.0 * t).sin()));
            let (ya, yb) = Field::predict_pair(&mut packed.0, fa, &mut packed.1, fb);
            let (za, zb) = (alone.0.predict(fa.0, fa.1), alone.1.predict(fb.0, fb.1));
            assert_eq!((ya.to_bits(), yb.to_bits()), (za.to_bits(), zb.to_bits()), "y at the bit, step {k}");
            let (ga, gb) = (-0.5 * ya, 0.25 * yb.cos());
            Field::correct_pair(&mut packed.0, ga, &mut packed.1, gb);
            alone.0.correct(ga);
            alone.1.correct(gb);
            for (p, a) in [(&packed.0, &alone.0), (&packed.1, &alone.1)] {
                let bits = |f: &Field<SparseCholesky>| {
                    let l = &f.lanes;
                    let ends = (0..f.len()).filter(|&i| i < 2 || i + 1 == f.len()).map(|i| f.node(i));
                    (
                        [&l.q, &l.vt, &l.x].map(|v| v.iter().map(|x| x[0].to_bits()).collect::<Vec<_>>()),
                        ends.map(|n| [n.u, n.v, n.a].map(f64::to_bits)).collect::<Vec<_>>(),
                    )
                };
                assert_eq!(bits(p), bits(a), "step {k}");
            }
        }
        assert!(packed.1.lanes.q.iter().any(|u| u[0] != 0.0), "the test moved nothing");
    }

    /// The predictor form of the step (the state carried as q~ and v~, docs/model.md
    /// section 5.1) is the textbook Newmark step on (u, v, a) to round-off, at every node:
    /// the same loads and bit forces through both for 2000 steps, with Rayleigh damping,
    /// a body load and a damper at node 0.
    #[test]
    fn predictor_form_is_the_textbook_step() {
        let nm = Newmark::new(1e-3, 0.25, 0.5);
        let c = chain(12);
        let ray = Rayleigh::for_chain(&c, 0.05);
        let (n, top_damping, body) = (12, 0.7, -0.4);
        let mut f = Field::<SparseCholesky>::with_top_damping(&c, ray, nm, top_damping).unwrap();
        f.set_body_load(body);
        let u0: Vec<f64> = (0..n).map(|i| 0.05 * (i as f64 * 0.9).cos()).collect();
        f.set_displacement(&u0);
        f.set_velocity(0.3);
        f.set_consistent_acceleration(0.2, -0.1);
        // The textbook step: u~, v~ from (u, v, a); K^ y = f - K u~ - C v~; u, v, a anew.
        let (mut u, mut v, mut a) = (f.start.u.clone(), f.start.v.clone(), f.start.a.clone());
        let (diag, off): (Vec<f64>, Vec<f64>) = {
            let stiff = 1.0 + nm.a1 * ray.beta;
            let inertial = nm.a0 + nm.a1 * ray.alpha;
            let mut d: Vec<f64> =
                (0..n).map(|i| stiff * f.lanes.k_diag[i] + inertial * f.lanes.mass[i]).collect();
            d[0] += nm.a1 * top_damping;
            (d, (0..n - 1).map(|i| stiff * f.lanes.k_off[i]).collect())
        };
        let mut solver = SparseCholesky::factor(&diag, &off).unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..=2000 {
            let t = k as f64 * 1e-3;
            let (f_top, f_bit) = (0.3 * (2.0 * t).sin(), -0.2 + 0.1 * (5.0 * t).cos());
            let y_bit = f.predict(f_top, f_bit);
            let g = -0.5 * (f.bit_displacement_at(y_bit) - 0.05);
            f.correct(g);
            let ut: Vec<f64> = (0..n).map(|i| u[i] + nm.dt * v[i] + f.lanes.pu[1] * a[i]).collect();
            let vt: Vec<f64> = (0..n).map(|i| v[i] + f.lanes.pv * a[i]).collect();
            let mut rhs: Vec<f64> = (0..n)
                .map(|i| {
                    f.lanes.mass[i] * body
                        - f.k_times(&ut, i)
                        - ray.alpha * f.lanes.mass[i] * vt[i]
                        - ray.beta * f.k_times(&vt, i)
                })
                .collect();
            rhs[0] += f_top - top_damping * vt[0];
            rhs[n - 1] += f_bit + g;
            solver.solve_in_place(&mut rhs);
            for i in 0..n {
                (u[i], v[i], a[i]) = (ut[i] + rhs[i], vt[i] + nm.a1 * rhs[i], nm.a0 * rhs[i]);
                let (q, vt) =
                    predictors(f.lanes.pu, f.lanes.pv, ray.beta, Node { u: u[i], v: v[i], a: a[i] });
                worst = worst.max((q - f.lanes.q[i][0]).abs() / q.abs().max(1e-3));
                worst = worst.max((vt - f.lanes.vt[i][0]).abs() / vt.abs().max(1e-3));
            }
            for i in [0, 1, n - 1] {
                let node = f.node(i);
                worst = worst.max((node.u - u[i]).abs() / u[i].abs().max(1e-3));
                worst = worst.max((node.v - v[i]).abs() / v[i].abs().max(1e-3));
                worst = worst.max((node.a - a[i]).abs() / a[i].abs().max(1e-3));
            }
        }
        eprintln!("predictor form vs textbook: largest relative difference {worst:.1e}");
        assert!(worst < 1e-9, "largest relative difference {worst:e} (tolerance 1e-9)");
        assert!(u.iter().any(|u| u.abs() > 1e-3), "the test moved nothing");
    }

    /// Two fields of different lengths (the axial field and a PI drive's torsion, which
    /// has node 0 as well) step together with the bits of each stepping alone, with
    /// top damping on the longer one. (The pair once fell back to a full solve that the
    /// fused correction then substituted a second time.)
    #[test]
    fn fields_of_different_lengths_step_together_as_alone() {
        let nm = Newmark::new(1e-3, 0.25, 0.5);
        let (ca, cb) = (chain(7), chain(8));
        let r = |c: &Chain| Rayleigh::for_chain(c, 0.05);
        let make = || {
            (
                Field::<SparseCholesky>::new(&ca, r(&ca), nm).unwrap(),
                Field::<SparseCholesky>::with_top_damping(&cb, r(&cb), nm, 3.0).unwrap(),
            )
        };
        let (mut together, mut alone) = (make(), make());
        for k in 0..300 {
            let t = k as f64 * 1e-3;
            let (fa, fb) = ((0.0, (5.0 * t).sin()), (0.3 * t.cos(), -0.2));
            let (ya, yb) = Field::predict_pair(&mut together.0, fa, &mut together.1, fb);
            let (za, zb) = (alone.0.predict(fa.0, fa.1), alone.1.predict(fb.0, fb.1));
            assert_eq!((ya.to_bits(), yb.to_bits()), (za.to_bits(), zb.to_bits()), "step {k}");
            let (ga, gb) = (-0.5 * ya, 0.25 * yb.cos());
            Field::correct_pair(&mut together.0, ga, &mut together.1, gb);
            alone.0.correct(ga);
            alone.1.correct(gb);
        }
        assert_eq!(together.0.lanes.q, alone.0.lanes.q);
        assert_eq!(together.1.lanes.q, alone.1.lanes.q);
        assert_eq!(together.1.lanes.vt, alone.1.lanes.vt);
        assert_eq!(together.1.lanes.ends, alone.1.lanes.ends);
        assert!(together.1.lanes.q.iter().any(|u| u[0] != 0.0), "the test moved nothing");
    }

    #[test]
    fn bit_condensation_matches_a_direct_solve_with_the_force() {
        let c = chain(6);
        let ray = Rayleigh { alpha: 0.1, beta: 0.002 };
        let nm = Newmark::new(1e-3, 0.25, 0.5);
        let mut a = Field::<SparseCholesky>::new(&c, ray, nm).unwrap();
        let mut b = Field::<SparseCholesky>::new(&c, ray, nm).unwrap();
        for f in [&mut a, &mut b] {
            f.set_displacement(&(0..6).map(|i| 0.01 * i as f64).collect::<Vec<_>>());
            f.set_consistent_acceleration(1.0, 0.0);
        }
        // a: the bit force -3 condensed; b: the same force put in the right-hand side.
        let y_bit = a.predict(1.0, 0.0);
        let v_pred = a.bit_velocity_at(y_bit - 3.0 * a.bit_compliance());
        a.correct(-3.0);
        b.predict(1.0, -3.0);
        b.correct(0.0);
        for i in 0..6 {
            assert!(
                (a.lanes.q[i][0] - b.lanes.q[i][0]).abs() < 1e-15
                    && (a.lanes.vt[i][0] - b.lanes.vt[i][0]).abs() < 1e-12
            );
        }
        for i in [0, 1, 5] {
            let (x, y) = (a.node(i), b.node(i));
            assert!((x.u - y.u).abs() < 1e-15 && (x.v - y.v).abs() < 1e-12, "node {i}");
        }
        assert!((v_pred - a.bit_state().1).abs() < 1e-12);
    }
}
