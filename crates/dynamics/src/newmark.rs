//! Implicit Newmark-beta on one field of the chain, with the bit condensed out
//! (docs/model.md section 5).
//!
//! Each step is: build the right-hand side without the bit's nonlinear force, solve
//! K^ y = rhs with the stored factor ([`Field::predict`]), let the caller find the bit
//! force g from one scalar equation (the bit's displacement and velocity are affine in g
//! through w = K^-1 e_bit), then update every node with y + g w ([`Field::correct`]).
//!
//! The step is written in predictor form. With the predictors
//! u~ = u + dt v + dt^2 (1/2 - beta) a and v~ = v + dt (1 - gamma) a, Newmark-beta is
//! u' = u~ + y, v' = v~ + a1 y, a' = a0 y, where K^ y = f' - K u~ - C v~ and
//! K^ = K + a0 M + a1 C as usual. This is the textbook displacement form,
//! K^ u' = f' + M (a0 u + a2 v + a3 a) + C (a1 u + a4 v + a5 a), rearranged: the same
//! in exact arithmetic. In floating point the displacement form loses eps |u| a0 in
//! every new acceleration a0 (u' - u) - a2 v - a3 a, which at dt = 6.25e-5 and a bit
//! angle of tens of radians is an error of 1e-6 rad per slip, larger than the scheme's
//! own; here the acceleration is a0 y with y computed to its own precision.

use crate::chain::Chain;
use crate::modal::Rayleigh;
use crate::solver::{FactorError, LinearSolver};

/// The constants of the Newmark-beta rule for one time step (Bathe's a0..a5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Newmark {
    /// Time step, s.
    pub dt: f64,
    /// beta.
    pub beta: f64,
    /// gamma.
    pub gamma: f64,
    /// 1 / (beta dt^2).
    pub a0: f64,
    /// gamma / (beta dt).
    pub a1: f64,
    /// 1 / (beta dt).
    pub a2: f64,
    /// 1 / (2 beta) - 1.
    pub a3: f64,
    /// gamma / beta - 1.
    pub a4: f64,
    /// dt / 2 (gamma / beta - 2).
    pub a5: f64,
}

impl Newmark {
    /// The constants for step `dt` and parameters `beta`, `gamma`.
    pub fn new(dt: f64, beta: f64, gamma: f64) -> Newmark {
        Newmark {
            dt,
            beta,
            gamma,
            a0: 1.0 / (beta * dt * dt),
            a1: gamma / (beta * dt),
            a2: 1.0 / (beta * dt),
            a3: 1.0 / (2.0 * beta) - 1.0,
            a4: gamma / beta - 1.0,
            a5: dt / 2.0 * (gamma / beta - 2.0),
        }
    }
}

/// One field of the chain under Newmark-beta: its matrices, factor and state.
#[derive(Clone)]
pub struct Field<S> {
    mass: Vec<f64>,
    k_diag: Vec<f64>,
    /// K_{i,i+1}, padded with a trailing 0 so that it has one entry per node.
    k_off: Vec<f64>,
    /// Stiffness of the top element, which ties node 1 to the table.
    k_top: f64,
    rayleigh: Rayleigh,
    /// Damping of node 0 beyond the Rayleigh pair, N m s/rad (a PI drive's proportional
    /// gain, less the Rayleigh terms of the drive's own inertia and integral spring).
    top_damping: f64,
    nm: Newmark,
    /// dt and dt^2 (1/2 - beta): the displacement predictor's coefficients of v and a.
    pu: [f64; 2],
    /// dt (1 - gamma): the velocity predictor's coefficient of a.
    pv: f64,
    /// A constant load per unit mass on every node (N/kg or N m/(kg m2)): m_i g.
    body: f64,
    /// Displacement of the free nodes, m or rad.
    u: Vec<f64>,
    /// Velocity of the free nodes, m/s or rad/s.
    v: Vec<f64>,
    /// Acceleration of the free nodes, m/s2 or rad/s2.
    a: Vec<f64>,
    /// Right-hand side, then the linear solution y = K^-1 rhs: the displacement beyond
    /// the predictor without the bit force.
    x: Vec<f64>,
    /// K^-1 e_bit: the response of every node to a unit force at the bit.
    w: Vec<f64>,
    /// K^-1 e_0: the response of every node to a unit force at node 0 (solved only for a
    /// drive that can saturate; empty otherwise).
    w_top: Vec<f64>,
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
        k_off.push(0.0);
        let pu = [nm.dt, nm.dt * nm.dt * (0.5 - nm.beta)];
        let pv = nm.dt * (1.0 - nm.gamma);
        Ok(Field {
            mass: chain.mass.clone(),
            k_diag,
            k_off,
            k_top: chain.stiffness[0],
            rayleigh,
            top_damping,
            nm,
            pu,
            pv,
            body: 0.0,
            u: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            x: vec![0.0; n],
            w,
            w_top: Vec::new(),
            solver,
        })
    }

    /// Solves w_top = K^-1 e_0 (set-up of a drive that can saturate) and returns
    /// (w_top_0, w_0): node 0's response to a unit force at node 0, and to one at the bit
    /// (equal to the bit's response to a force at node 0, K^ being symmetric).
    pub fn solve_top_response(&mut self) -> (f64, f64) {
        let mut w_top = vec![0.0; self.len()];
        w_top[0] = 1.0;
        self.solver.solve_in_place(&mut w_top);
        self.w_top = w_top;
        (self.w_top[0], self.w[0])
    }

    /// Adds the response to a force `g_top` at node 0 and `g_bit` at the bit to the
    /// step just completed: y += g_top w_top + g_bit w, and the Newmark updates of y
    /// (u += y, v += a1 y, a += a0 y). A step completed with forces g is, by
    /// linearity, the step with g plus these. Needs [`Field::solve_top_response`].
    pub fn add_response(&mut self, g_top: f64, g_bit: f64) {
        assert_eq!(self.w_top.len(), self.len(), "solve_top_response comes first");
        for j in 0..self.len() {
            let y = g_top * self.w_top[j] + g_bit * self.w[j];
            self.u[j] += y;
            self.v[j] += self.nm.a1 * y;
            self.a[j] += self.nm.a0 * y;
        }
    }

    /// Number of free nodes.
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// Index of the bit node.
    pub fn bit(&self) -> usize {
        self.u.len() - 1
    }

    /// The Rayleigh pair of this field.
    pub fn rayleigh(&self) -> Rayleigh {
        self.rayleigh
    }

    /// Puts a constant load m_i g on every node i, in every step from now on (the mass-
    /// proportional damping of a rigid rotation, when the field is integrated relative
    /// to it). Default 0.
    pub fn set_body_load(&mut self, g: f64) {
        self.body = g;
    }

    /// Row i of the tridiagonal product K x. (The step's [`Field::assemble`] fuses the
    /// same product with the predictor, so that it makes one pass over the nodes.)
    #[inline]
    fn k_times(&self, x: &[f64], i: usize) -> f64 {
        let mut kx = self.k_diag[i] * x[i];
        if i > 0 {
            kx += self.k_off[i - 1] * x[i - 1];
        }
        if i + 1 < x.len() {
            kx += self.k_off[i] * x[i + 1];
        }
        kx
    }

    /// Sets every node's displacement (the static state, say).
    pub fn set_displacement(&mut self, u: &[f64]) {
        self.u.copy_from_slice(u);
    }

    /// Sets every node's velocity to `v` (a rigid motion).
    pub fn set_velocity(&mut self, v: f64) {
        self.v.fill(v);
    }

    /// Sets every node's velocity (a mode's, say).
    #[cfg(test)]
    pub fn set_mode_velocity(&mut self, v: &[f64]) {
        self.v.copy_from_slice(v);
    }

    /// Sets node 0's velocity (a drive that turns with the frame while the string
    /// is at rest).
    pub fn set_top_velocity(&mut self, v: f64) {
        self.v[0] = v;
    }

    /// Node 0's displacement and velocity.
    #[inline]
    pub fn top_state(&self) -> (f64, f64) {
        (self.u[0], self.v[0])
    }

    /// The elastic force in element `e` (1 <= e < len), which joins node e - 1 to
    /// node e: k_e (u_{e-1} - u_e).
    #[inline]
    pub fn element_force(&self, e: usize) -> f64 {
        self.k_off[e - 1] * (self.u[e] - self.u[e - 1])
    }

    /// The force the frame puts into the top element, elastic and stiffness-proportional
    /// damping: -k_1 (u_1 + beta v_1), with the frame at rest in the field's coordinates.
    #[inline]
    pub fn top_reaction(&self) -> f64 {
        -self.k_top * (self.u[0] + self.rayleigh.beta * self.v[0])
    }

    /// Holds the bit node at velocity `v`, without acceleration (a stuck bit moving
    /// with the frame the field is integrated in).
    pub fn hold_bit(&mut self, v: f64) {
        let b = self.bit();
        self.v[b] = v;
        self.a[b] = 0.0;
    }

    /// Adds `da` to the bit node's acceleration (the equation of motion's own torque
    /// in a step where the bit law's torque was an impulse equivalent).
    pub fn add_bit_acceleration(&mut self, da: f64) {
        let b = self.bit();
        self.a[b] += da;
    }

    /// The bit node's displacement and velocity.
    #[inline]
    pub fn bit_state(&self) -> (f64, f64) {
        let b = self.bit();
        (self.u[b], self.v[b])
    }

    /// The force in the top element, which ties node 1 to the table: -k_1 u_1 (N or
    /// N m; the table's own displacement is the frame's zero).
    #[inline]
    pub fn top_force(&self) -> f64 {
        -self.k_top * self.u[0]
    }

    /// Sets the accelerations from the equations of motion, a = M^-1 (f - C v - K u),
    /// with `f_top` on node 1, `f_bit` on the bit node and the body load on every node.
    pub fn set_consistent_acceleration(&mut self, f_top: f64, f_bit: f64) {
        let n = self.len();
        let (alpha, beta) = (self.rayleigh.alpha, self.rayleigh.beta);
        for i in 0..n {
            let (ku, kv) = (self.k_times(&self.u, i), self.k_times(&self.v, i));
            let mut f = 0.0;
            if i == 0 {
                f += f_top;
            }
            if i == n - 1 {
                f += f_bit;
            }
            if i == 0 {
                f -= self.top_damping * self.v[0];
            }
            self.a[i] = (f - alpha * self.mass[i] * self.v[i] - beta * kv - ku) / self.mass[i] + self.body;
        }
    }

    /// Builds the right-hand side and solves K^ x = rhs as far as the bit: returns y at
    /// the bit, its displacement beyond the predictor without the bit force
    /// ([`Field::bit_displacement_at`] and [`Field::bit_velocity_at`] turn it into the
    /// bit's displacement and velocity). [`Field::correct`] finishes the step.
    ///
    /// With a bidiagonal factor (the production solver) this is one pass over the nodes,
    /// the assembly of each row fused with the forward substitution, which leaves the
    /// bit's solution at the end; the back substitution is fused with the correction.
    /// The operations per node and their order are those of the unfused path
    /// ([`Field::assemble`], the solver's substitutions, the correction), so the bits
    /// are the same; a test checks it.
    #[inline]
    pub fn predict(&mut self, f_top: f64, f_bit: f64) -> f64 {
        if self.solver.bidiagonal().is_some() {
            return self.forward(f_top, f_bit);
        }
        self.assemble(f_top, f_bit);
        self.solver.solve_in_place(&mut self.x);
        self.x[self.x.len() - 1]
    }

    /// [`Field::predict`] for two fields of the same chain at once (their passes
    /// interleaved, so that their dependency chains overlap). Returns y at the bit of
    /// each.
    #[inline]
    pub fn predict_pair(a: &mut Field<S>, fa: (f64, f64), b: &mut Field<S>, fb: (f64, f64)) -> (f64, f64) {
        if a.solver.bidiagonal().is_some() && b.solver.bidiagonal().is_some() {
            return Field::forward_pair(a, fa, b, fb);
        }
        a.assemble(fa.0, fa.1);
        b.assemble(fb.0, fb.1);
        a.solver.solve_pair_in_place(&mut a.x, &mut b.solver, &mut b.x);
        (a.x[a.x.len() - 1], b.x[b.x.len() - 1])
    }

    /// The fused forward pass: row i of the right-hand side (as [`Field::assemble`]
    /// builds it), then at once y_i = (rhs_i - L_{i,i-1} y_{i-1}) / L_ii into x_i; at the
    /// bit the back substitution's first step, x_bit = y_bit / L_bb. Returns x_bit.
    #[inline]
    fn forward(&mut self, f_top: f64, f_bit: f64) -> f64 {
        let mut pass = Forward::new(self, f_top, f_bit, true);
        for i in 0..pass.n {
            pass.row::<true>(i);
        }
        pass.bit()
    }

    #[inline]
    fn forward_pair(a: &mut Field<S>, fa: (f64, f64), b: &mut Field<S>, fb: (f64, f64)) -> (f64, f64) {
        let mut pa = Forward::new(a, fa.0, fa.1, true);
        let mut pb = Forward::new(b, fb.0, fb.1, true);
        let shared = pa.n.min(pb.n);
        for i in 0..shared {
            pa.row::<true>(i);
            pb.row::<true>(i);
        }
        // A field with a node more (a PI drive's torsion) finishes alone.
        for i in shared..pa.n {
            pa.row::<true>(i);
        }
        for i in shared..pb.n {
            pb.row::<true>(i);
        }
        (pa.bit(), pb.bit())
    }

    /// Builds the right-hand side for the next step in x, with `f_top` on node 1, `f_bit`
    /// on the bit and the body load on every node (loads at t + dt, the bit's nonlinear
    /// force left out): the forward pass's rows without their substitution.
    #[inline]
    pub fn assemble(&mut self, f_top: f64, f_bit: f64) {
        let mut pass = Forward::new(self, f_top, f_bit, false);
        for i in 0..pass.n {
            pass.row::<false>(i);
        }
    }

    /// Response of the bit's displacement to a unit bit force, w_bit = (K^-1)_{bit,bit}.
    pub fn bit_compliance(&self) -> f64 {
        self.w[self.bit()]
    }

    /// The bit's displacement at t + dt if it moves `y_bit` beyond its predictor.
    #[inline]
    pub fn bit_displacement_at(&self, y_bit: f64) -> f64 {
        let b = self.bit();
        self.u[b] + self.pu[0] * self.v[b] + self.pu[1] * self.a[b] + y_bit
    }

    /// The bit's velocity at t + dt if it moves `y_bit` beyond its predictor.
    #[inline]
    pub fn bit_velocity_at(&self, y_bit: f64) -> f64 {
        let b = self.bit();
        self.v[b] + self.pv * self.a[b] + self.nm.a1 * y_bit
    }

    /// Bit velocity per unit bit force: v_bit = v_free + a1 w_bit g.
    pub fn bit_velocity_compliance(&self) -> f64 {
        self.nm.a1 * self.bit_compliance()
    }

    /// Completes the step with bit force `g`: y = x + g w beyond the predictors, then the
    /// Newmark updates of displacement, velocity and acceleration at every node (with a
    /// bidiagonal factor, in one backward pass fused with the back substitution).
    #[inline]
    pub fn correct(&mut self, g: f64) {
        let solve = self.solver.bidiagonal().is_some();
        let mut pass = Backward::new(self, g, solve);
        if solve {
            for j in (0..pass.n).rev() {
                pass.node::<true>(j);
            }
        } else {
            for j in 0..pass.n {
                pass.node::<false>(j);
            }
        }
    }

    /// [`Field::correct`] for two fields at once, their backward passes interleaved.
    #[inline]
    pub fn correct_pair(a: &mut Field<S>, ga: f64, b: &mut Field<S>, gb: f64) {
        if a.solver.bidiagonal().is_some() && b.solver.bidiagonal().is_some() {
            let mut pa = Backward::new(a, ga, true);
            let mut pb = Backward::new(b, gb, true);
            // From the bit up; a field with a node more starts alone.
            let shared = pa.n.min(pb.n);
            for j in (shared..pa.n).rev() {
                pa.node::<true>(j);
            }
            for j in (shared..pb.n).rev() {
                pb.node::<true>(j);
            }
            for j in (0..shared).rev() {
                pa.node::<true>(j);
                pb.node::<true>(j);
            }
            return;
        }
        a.correct(ga);
        b.correct(gb);
    }

    /// Discrete energy 1/2 v^T M v + 1/2 u^T K u (the table held at zero).
    #[cfg(test)]
    fn energy(&self) -> f64 {
        let n = self.len();
        let mut e = 0.0;
        for i in 0..n {
            e += 0.5 * self.mass[i] * self.v[i] * self.v[i] + 0.5 * self.u[i] * self.k_times(&self.u, i);
        }
        e
    }
}

/// The bidiagonal factor's (1 / L_jj, L_{j+1,j}) for a pass that will `solve`, empty
/// slices for one that will not.
#[inline(always)]
fn factor<S: LinearSolver>(solver: &S, solve: bool, n: usize) -> (&[f64], &[f64]) {
    match solver.bidiagonal() {
        Some((d, l)) if solve => (&d[..n], &l[..n]),
        _ => {
            assert!(!solve, "a pass that solves needs a bidiagonal factor");
            (&[], &[])
        }
    }
}

/// One field's forward pass: the state it reads, the factor (when the pass substitutes),
/// and what it carries from row to row.
struct Forward<'a> {
    n: usize,
    u: &'a [f64],
    v: &'a [f64],
    a: &'a [f64],
    m: &'a [f64],
    kd: &'a [f64],
    ko: &'a [f64],
    d: &'a [f64],
    l: &'a [f64],
    x: &'a mut [f64],
    p: [f64; 3],
    alpha: f64,
    beta: f64,
    g: f64,
    f_top: f64,
    f_bit: f64,
    /// q and the velocity predictor of the rows before, at and after the current.
    q_prev: f64,
    q: f64,
    vp: f64,
    ko_prev: f64,
    /// L_{i,i-1} y_{i-1}, which row i subtracts.
    carry: f64,
}

impl<'a> Forward<'a> {
    /// The pass over `f`, taking the factor when it is to `solve` (then the solver must
    /// have a bidiagonal one).
    #[inline(always)]
    fn new<S: LinearSolver>(f: &'a mut Field<S>, f_top: f64, f_bit: f64, solve: bool) -> Forward<'a> {
        let n = f.u.len();
        let (d, l) = factor(&f.solver, solve, n);
        let mut pass = Forward {
            n,
            u: &f.u[..n],
            v: &f.v[..n],
            a: &f.a[..n],
            m: &f.mass[..n],
            kd: &f.k_diag[..n],
            ko: &f.k_off[..n],
            d,
            l,
            x: &mut f.x[..n],
            p: [f.pu[0], f.pu[1], f.pv],
            alpha: f.rayleigh.alpha,
            beta: f.rayleigh.beta,
            g: f.body,
            // Node 0's own damper acts on its velocity predictor, a load of the row.
            f_top: if f.top_damping != 0.0 {
                f_top - f.top_damping * (f.v[0] + f.pv * f.a[0])
            } else {
                f_top
            },
            f_bit,
            q_prev: 0.0,
            q: 0.0,
            vp: 0.0,
            ko_prev: 0.0,
            carry: 0.0,
        };
        (pass.q, pass.vp) = pass.predict(0);
        pass
    }

    /// q = u~ + beta v~ and v~ at node i: what K multiplies (the elastic force and the
    /// stiffness-proportional damping), and what M does.
    #[inline(always)]
    fn predict(&self, i: usize) -> (f64, f64) {
        let [p1, p2, p3] = self.p;
        let vp = self.v[i] + p3 * self.a[i];
        (self.u[i] + p1 * self.v[i] + p2 * self.a[i] + self.beta * vp, vp)
    }

    /// Row i: its right-hand side, rhs = f - K (u~ + beta v~) - alpha M v~, then (with
    /// `SOLVE`) its forward substitution; x_i is the one or the other.
    #[inline(always)]
    fn row<const SOLVE: bool>(&mut self, i: usize) {
        let n = self.n;
        let (q_next, vp_next) = if i + 1 < n { self.predict(i + 1) } else { (0.0, 0.0) };
        let mut r = self.m[i] * (self.g - self.alpha * self.vp)
            - self.kd[i] * self.q
            - self.ko_prev * self.q_prev
            - self.ko[i] * q_next;
        if i == 0 {
            r += self.f_top;
        }
        if i == n - 1 {
            r += self.f_bit;
        }
        if SOLVE {
            if i > 0 {
                r -= self.carry;
            }
            let y = r * self.d[i];
            self.x[i] = y;
            self.carry = self.l[i] * y;
        } else {
            self.x[i] = r;
        }
        self.ko_prev = self.ko[i];
        self.q_prev = self.q;
        self.q = q_next;
        self.vp = vp_next;
    }

    /// The back substitution's first step, at the bit: x_bit = y_bit / L_bb.
    #[inline(always)]
    fn bit(self) -> f64 {
        let b = self.n - 1;
        self.x[b] *= self.d[b];
        self.x[b]
    }
}

/// One field's backward pass: the back substitution (when the pass substitutes), and the
/// Newmark update of each node as soon as its solution is known.
struct Backward<'a> {
    n: usize,
    u: &'a mut [f64],
    v: &'a mut [f64],
    a: &'a mut [f64],
    x: &'a [f64],
    w: &'a [f64],
    d: &'a [f64],
    l: &'a [f64],
    p: [f64; 3],
    a0: f64,
    a1: f64,
    g: f64,
    /// x_{j+1}, the solution of the node after.
    next: f64,
}

impl<'a> Backward<'a> {
    /// The pass over `f` with bit force `g`, taking the factor when it is to `solve`.
    #[inline(always)]
    fn new<S: LinearSolver>(f: &'a mut Field<S>, g: f64, solve: bool) -> Backward<'a> {
        let n = f.u.len();
        let (d, l) = factor(&f.solver, solve, n);
        Backward {
            n,
            u: &mut f.u[..n],
            v: &mut f.v[..n],
            a: &mut f.a[..n],
            x: &f.x[..n],
            w: &f.w[..n],
            d,
            l,
            p: [f.pu[0], f.pu[1], f.pv],
            a0: f.nm.a0,
            a1: f.nm.a1,
            g,
            next: 0.0,
        }
    }

    /// Node j (from the bit up): with `SOLVE`, x_j = (y_j - L_{j+1,j} x_{j+1}) / L_jj
    /// (the bit's was found by the forward pass), else x_j as solved; then y = x_j + g w_j
    /// and the updates.
    #[inline(always)]
    fn node<const SOLVE: bool>(&mut self, j: usize) {
        let xj = if !SOLVE || j + 1 == self.n {
            self.x[j]
        } else {
            (self.x[j] - self.l[j] * self.next) * self.d[j]
        };
        self.next = xj;
        let [p1, p2, p3] = self.p;
        let y = xj + self.g * self.w[j];
        self.u[j] += p1 * self.v[j] + p2 * self.a[j] + y;
        self.v[j] += p3 * self.a[j] + self.a1 * y;
        self.a[j] = self.a0 * y;
    }
}

/// L samples of one field in lockstep, one per lane, over one shared factor (docs/model.md
/// section 5.7): the chain, damping, Newmark constants, factor and bit response are
/// shared; each lane has its own state, body load and forces. Each lane's
/// operations, and their order, are those of [`Field`]'s fused passes, so a lane gives
/// the bits of the scalar step (a test checks it).
pub struct LaneField<const L: usize> {
    mass: Vec<f64>,
    k_diag: Vec<f64>,
    k_off: Vec<f64>,
    k_top: f64,
    rayleigh: Rayleigh,
    nm: Newmark,
    pu: [f64; 2],
    pv: f64,
    w: Vec<f64>,
    /// The bidiagonal factor (1 / L_jj, L_{j+1,j}).
    d: Vec<f64>,
    l: Vec<f64>,
    u: Vec<[f64; L]>,
    v: Vec<[f64; L]>,
    a: Vec<[f64; L]>,
    x: Vec<[f64; L]>,
    body: [f64; L],
}

impl<const L: usize> LaneField<L> {
    /// The lanes of `fields`, each set up as a scalar run sets it up, which must share
    /// their chain, damping, constants and factor (the first's are taken).
    pub fn new<S: LinearSolver>(fields: &[&Field<S>; L]) -> LaneField<L> {
        let t = fields[0];
        let (d, l) = t.solver.bidiagonal().expect("lanes need a bidiagonal factor");
        let n = t.len();
        let gather = |get: fn(&Field<S>) -> &[f64]| -> Vec<[f64; L]> {
            (0..n).map(|i| std::array::from_fn(|k| get(fields[k])[i])).collect()
        };
        LaneField {
            mass: t.mass.clone(),
            k_diag: t.k_diag.clone(),
            k_off: t.k_off.clone(),
            k_top: t.k_top,
            rayleigh: t.rayleigh,
            nm: t.nm,
            pu: t.pu,
            pv: t.pv,
            w: t.w.clone(),
            d: d[..n].to_vec(),
            l: l[..n].to_vec(),
            u: gather(|f| &f.u),
            v: gather(|f| &f.v),
            a: gather(|f| &f.a),
            x: vec![[0.0; L]; n],
            body: std::array::from_fn(|k| fields[k].body),
        }
    }

    /// Index of the bit node.
    #[inline(always)]
    pub fn bit(&self) -> usize {
        self.u.len() - 1
    }

    /// The bit's displacement at t + dt in lane `l` if it moves `y` beyond its predictor.
    #[inline(always)]
    pub fn bit_displacement_at(&self, l: usize, y: f64) -> f64 {
        let (b, pu) = (self.bit(), self.pu);
        self.u[b][l] + pu[0] * self.v[b][l] + pu[1] * self.a[b][l] + y
    }

    /// The bit's velocity at t + dt in lane `l` if it moves `y` beyond its predictor.
    #[inline(always)]
    pub fn bit_velocity_at(&self, l: usize, y: f64) -> f64 {
        let b = self.bit();
        self.v[b][l] + self.pv * self.a[b][l] + self.nm.a1 * y
    }

    /// The bit node's displacement and velocity in lane `l`.
    #[inline(always)]
    pub fn bit_state(&self, l: usize) -> (f64, f64) {
        let b = self.bit();
        (self.u[b][l], self.v[b][l])
    }

    /// [`Field::hold_bit`] in lane `l`.
    #[inline(always)]
    pub fn hold_bit(&mut self, l: usize, v: f64) {
        let b = self.bit();
        self.v[b][l] = v;
        self.a[b][l] = 0.0;
    }

    /// [`Field::add_bit_acceleration`] in lane `l`.
    #[inline(always)]
    pub fn add_bit_acceleration(&mut self, l: usize, da: f64) {
        let b = self.bit();
        self.a[b][l] += da;
    }

    /// [`Field::top_force`] in lane `l`.
    #[inline(always)]
    pub fn top_force(&self, l: usize) -> f64 {
        -self.k_top * self.u[0][l]
    }

    /// [`Field::top_reaction`] in lane `l`.
    #[inline(always)]
    pub fn top_reaction(&self, l: usize) -> f64 {
        -self.k_top * (self.u[0][l] + self.rayleigh.beta * self.v[0][l])
    }

    /// [`Field::predict_pair`] for two fields of lanes (the axial and torsional fields of
    /// the same samples): the forward passes, interleaved row by row so that their
    /// dependency chains overlap, with `fa` and `fb` the (top, bit) loads of each lane.
    /// Returns y at the bit of each field, per lane.
    #[inline(always)]
    pub fn predict_pair(
        a: &mut Self,
        fa: &[(f64, f64); L],
        b: &mut Self,
        fb: &[(f64, f64); L],
    ) -> ([f64; L], [f64; L]) {
        let mut pa = LaneForward::new(a, fa);
        let mut pb = LaneForward::new(b, fb);
        let shared = pa.n.min(pb.n);
        for i in 0..shared {
            pa.row(i);
            pb.row(i);
        }
        for i in shared..pa.n {
            pa.row(i);
        }
        for i in shared..pb.n {
            pb.row(i);
        }
        (pa.bit(), pb.bit())
    }

    /// [`Field::predict`] for one field of lanes (the torsion of samples without the axial
    /// field).
    #[inline(always)]
    pub fn predict(&mut self, f: &[(f64, f64); L]) -> [f64; L] {
        let mut p = LaneForward::new(self, f);
        for i in 0..p.n {
            p.row(i);
        }
        p.bit()
    }

    /// [`Field::correct_pair`] for two fields of lanes, with bit forces `ga` and `gb`, the
    /// backward passes interleaved node by node.
    #[inline(always)]
    pub fn correct_pair(a: &mut Self, ga: &[f64; L], b: &mut Self, gb: &[f64; L]) {
        let mut pa = LaneBackward::new(a, ga);
        let mut pb = LaneBackward::new(b, gb);
        let shared = pa.n.min(pb.n);
        for j in (shared..pa.n).rev() {
            pa.node(j);
        }
        for j in (shared..pb.n).rev() {
            pb.node(j);
        }
        for j in (0..shared).rev() {
            pa.node(j);
            pb.node(j);
        }
    }

    /// [`Field::correct`] for one field of lanes.
    #[inline(always)]
    pub fn correct(&mut self, g: &[f64; L]) {
        let mut p = LaneBackward::new(self, g);
        for j in (0..p.n).rev() {
            p.node(j);
        }
    }
}

/// One field's forward pass over lanes: [`Forward`]'s rows, each operation a whole-lane
/// one (the row's conditions outside the lane loops, so that each is a vector
/// instruction).
struct LaneForward<'a, const L: usize> {
    n: usize,
    u: &'a [[f64; L]],
    v: &'a [[f64; L]],
    a: &'a [[f64; L]],
    x: &'a mut [[f64; L]],
    m: &'a [f64],
    kd: &'a [f64],
    ko: &'a [f64],
    d: &'a [f64],
    l: &'a [f64],
    body: [f64; L],
    p: [f64; 3],
    alpha: f64,
    beta: f64,
    f: &'a [(f64, f64); L],
    q_prev: [f64; L],
    q: [f64; L],
    vp: [f64; L],
    ko_prev: f64,
    carry: [f64; L],
}

impl<'a, const L: usize> LaneForward<'a, L> {
    #[inline(always)]
    fn new(field: &'a mut LaneField<L>, f: &'a [(f64, f64); L]) -> LaneForward<'a, L> {
        let n = field.u.len();
        let mut pass = LaneForward {
            n,
            u: &field.u[..n],
            v: &field.v[..n],
            a: &field.a[..n],
            x: &mut field.x[..n],
            m: &field.mass[..n],
            kd: &field.k_diag[..n],
            ko: &field.k_off[..n],
            d: &field.d[..n],
            l: &field.l[..n],
            body: field.body,
            p: [field.pu[0], field.pu[1], field.pv],
            alpha: field.rayleigh.alpha,
            beta: field.rayleigh.beta,
            f,
            q_prev: [0.0; L],
            q: [0.0; L],
            vp: [0.0; L],
            ko_prev: 0.0,
            carry: [0.0; L],
        };
        (pass.q, pass.vp) = pass.predict(0);
        pass
    }

    #[inline(always)]
    fn predict(&self, i: usize) -> ([f64; L], [f64; L]) {
        let [p1, p2, p3] = self.p;
        let (u, v, a) = (&self.u[i], &self.v[i], &self.a[i]);
        let mut q = [0.0; L];
        let mut vp = [0.0; L];
        for l in 0..L {
            vp[l] = v[l] + p3 * a[l];
            q[l] = u[l] + p1 * v[l] + p2 * a[l] + self.beta * vp[l];
        }
        (q, vp)
    }

    #[inline(always)]
    fn row(&mut self, i: usize) {
        let n = self.n;
        let (q_next, vp_next) = if i + 1 < n { self.predict(i + 1) } else { ([0.0; L], [0.0; L]) };
        let (m, kd, ko, ko_prev) = (self.m[i], self.kd[i], self.ko[i], self.ko_prev);
        let mut r = [0.0; L];
        for l in 0..L {
            r[l] = m * (self.body[l] - self.alpha * self.vp[l])
                - kd * self.q[l]
                - ko_prev * self.q_prev[l]
                - ko * q_next[l];
        }
        if i == 0 {
            for (r, f) in r.iter_mut().zip(self.f) {
                *r += f.0;
            }
        }
        if i == n - 1 {
            for (r, f) in r.iter_mut().zip(self.f) {
                *r += f.1;
            }
        }
        if i > 0 {
            for (r, c) in r.iter_mut().zip(&self.carry) {
                *r -= c;
            }
        }
        let (d, lo) = (self.d[i], self.l[i]);
        let mut y = [0.0; L];
        for l in 0..L {
            y[l] = r[l] * d;
            self.carry[l] = lo * y[l];
        }
        self.x[i] = y;
        self.ko_prev = ko;
        self.q_prev = self.q;
        self.q = q_next;
        self.vp = vp_next;
    }

    #[inline(always)]
    fn bit(self) -> [f64; L] {
        let b = self.n - 1;
        let d = self.d[b];
        for xb in self.x[b].iter_mut() {
            *xb *= d;
        }
        self.x[b]
    }
}

/// One field's backward pass over lanes: [`Backward`]'s nodes, whole-lane operations.
struct LaneBackward<'a, const L: usize> {
    n: usize,
    u: &'a mut [[f64; L]],
    v: &'a mut [[f64; L]],
    a: &'a mut [[f64; L]],
    x: &'a [[f64; L]],
    w: &'a [f64],
    d: &'a [f64],
    l: &'a [f64],
    p: [f64; 3],
    a0: f64,
    a1: f64,
    g: &'a [f64; L],
    next: [f64; L],
}

impl<'a, const L: usize> LaneBackward<'a, L> {
    #[inline(always)]
    fn new(field: &'a mut LaneField<L>, g: &'a [f64; L]) -> LaneBackward<'a, L> {
        let n = field.u.len();
        LaneBackward {
            n,
            u: &mut field.u[..n],
            v: &mut field.v[..n],
            a: &mut field.a[..n],
            x: &field.x[..n],
            w: &field.w[..n],
            d: &field.d[..n],
            l: &field.l[..n],
            p: [field.pu[0], field.pu[1], field.pv],
            a0: field.nm.a0,
            a1: field.nm.a1,
            g,
            next: [0.0; L],
        }
    }

    #[inline(always)]
    fn node(&mut self, j: usize) {
        if j + 1 == self.n {
            self.next = self.x[j];
        } else {
            let (lj, dj) = (self.l[j], self.d[j]);
            for l in 0..L {
                self.next[l] = (self.x[j][l] - lj * self.next[l]) * dj;
            }
        }
        let [p1, p2, p3] = self.p;
        let (wj, a0, a1) = (self.w[j], self.a0, self.a1);
        let (u, v, a) = (&mut self.u[j], &mut self.v[j], &mut self.a[j]);
        for l in 0..L {
            let y = self.next[l] + self.g[l] * wj;
            u[l] += p1 * v[l] + p2 * a[l] + y;
            v[l] += p3 * a[l] + a1 * y;
            a[l] = a0 * y;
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

    /// docs/model.md check 3: average acceleration conserves the discrete energy of a free,
    /// undamped vibration to round-off.
    #[test]
    fn undamped_newmark_conserves_energy_to_round_off() {
        let c = chain(10);
        let none = Rayleigh { alpha: 0.0, beta: 0.0 };
        let mut f = Field::<SparseCholesky>::new(&c, none, Newmark::new(0.01, 0.25, 0.5)).unwrap();
        for i in 0..f.len() {
            f.u[i] = (i as f64 * 0.7).sin();
        }
        f.set_consistent_acceleration(0.0, 0.0);
        let e0 = f.energy();
        let mut worst: f64 = 0.0;
        for _ in 0..20_000 {
            f.predict(0.0, 0.0);
            f.correct(0.0);
            worst = worst.max((f.energy() - e0).abs() / e0);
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
            f.u[0] = 1.0;
            f.set_consistent_acceleration(0.0, 0.0);
            let steps = (20.0 / dt).round() as usize;
            let mut worst: f64 = 0.0;
            for k in 1..=steps {
                f.predict(0.0, 0.0);
                f.correct(0.0);
                worst = worst.max((f.u[0] - (w * k as f64 * dt).cos()).abs());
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

    /// The fused passes (assembly with the forward substitution, the back substitution
    /// with the correction, two fields interleaved) give the unfused step's bits.
    #[test]
    fn the_fused_step_gives_the_unfused_steps_bits() {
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
        for k in 0..400 {
            let t = k as f64 * 1e-3;
            let (fa, fb) = ((0.1 * t.sin(), 2.0 * (3.0 * t).cos()), (0.0, (7.0 * t).sin()));
            let (ya, yb) = Field::predict_pair(&mut fused.0, fa, &mut fused.1, fb);
            let (za, zb) = Field::predict_pair(&mut plain.0, fa, &mut plain.1, fb);
            assert_eq!((ya.to_bits(), yb.to_bits()), (za.to_bits(), zb.to_bits()), "step {k}");
            let (ga, gb) = (-0.5 * ya, 0.25 * yb.cos());
            Field::correct_pair(&mut fused.0, ga, &mut fused.1, gb);
            Field::correct_pair(&mut plain.0, ga, &mut plain.1, gb);
            // And one field alone.
            let y = fused.1.predict(0.2, -0.1);
            assert_eq!(y.to_bits(), plain.1.predict(0.2, -0.1).to_bits());
            fused.1.correct(0.01 * y);
            plain.1.correct(0.01 * y);
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (f, p) in [(&fused.0.u, &plain.0.u), (&fused.0.v, &plain.0.v), (&fused.0.a, &plain.0.a)] {
            assert_eq!(bits(f), bits(p));
        }
        for (f, p) in [(&fused.1.u, &plain.1.u), (&fused.1.v, &plain.1.v), (&fused.1.a, &plain.1.a)] {
            assert_eq!(bits(f), bits(p));
        }
        assert!(fused.0.u.iter().any(|u| *u != 0.0), "the test moved nothing");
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
        assert_eq!(together.0.u, alone.0.u);
        assert_eq!(together.1.u, alone.1.u);
        assert_eq!(together.1.v, alone.1.v);
        assert!(together.1.u.iter().any(|u| *u != 0.0), "the test moved nothing");
    }

    #[test]
    fn bit_condensation_matches_a_direct_solve_with_the_force() {
        let c = chain(6);
        let ray = Rayleigh { alpha: 0.1, beta: 0.002 };
        let nm = Newmark::new(1e-3, 0.25, 0.5);
        let mut a = Field::<SparseCholesky>::new(&c, ray, nm).unwrap();
        let mut b = Field::<SparseCholesky>::new(&c, ray, nm).unwrap();
        for f in [&mut a, &mut b] {
            f.u.iter_mut().enumerate().for_each(|(i, u)| *u = 0.01 * i as f64);
            f.set_consistent_acceleration(1.0, 0.0);
        }
        // a: the bit force -3 condensed; b: the same force put in the right-hand side.
        let y_bit = a.predict(1.0, 0.0);
        let v_pred = a.bit_velocity_at(y_bit - 3.0 * a.bit_compliance());
        a.correct(-3.0);
        b.predict(1.0, -3.0);
        b.correct(0.0);
        for i in 0..6 {
            assert!((a.u[i] - b.u[i]).abs() < 1e-15 && (a.v[i] - b.v[i]).abs() < 1e-12);
        }
        assert!((v_pred - a.v[5]).abs() < 1e-12);
    }
}
