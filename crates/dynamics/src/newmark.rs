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
//!
//! What a field carries from one step to the next is those predictors themselves
//! (q~ = u~ + beta v~, what K multiplies, and v~) at every node; u, v and a are formed
//! only at node 0, node 1 and the bit, which the run reads ([`Field`]).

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

/// One node's state at the end of a step: displacement, velocity and acceleration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Node {
    pub u: f64,
    pub v: f64,
    pub a: f64,
}

/// The state at t of the nodes the run reads or sets: node 0 (the top), node 1 (the
/// far end of the top string element) and the bit. Where they coincide (one or two
/// nodes) each holds the same node.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Ends {
    top: Node,
    second: Node,
    bit: Node,
}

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
    /// The coefficients of a step's y in the next step's predictors: q~ gains
    /// dt v~ + kq y, v~ gains kv y.
    kq: f64,
    kv: f64,
    /// A constant load per unit mass on every node (N/kg or N m/(kg m2)): m_i g.
    body: f64,
    /// The state set before the first step (set-up only; the steps carry `q` and `vt`).
    start: Start,
    /// Whether a step has been taken (the set-up's setters are refused after it).
    stepped: bool,
    /// q~ = u~ + beta v~ of the step to come, at every node.
    q: Vec<f64>,
    /// v~ of the step to come, at every node.
    vt: Vec<f64>,
    /// The state at t of node 0, node 1 and the bit.
    ends: Ends,
    /// Right-hand side, then the linear solution y = K^-1 rhs: the displacement beyond
    /// the predictor without the bit force.
    x: Vec<f64>,
    /// K^-1 e_bit: the response of every node to a unit force at the bit.
    w: Vec<f64>,
    /// K^-1 e_0: the response of every node to a unit force at node 0 (solved only for a
    /// drive that can saturate; empty otherwise).
    w_top: Vec<f64>,
    /// K^ = L D L^T with L unit lower bidiagonal: L_{j+1,j} and 1 / D_j, from the
    /// solver's Cholesky factor (empty for a solver without a bidiagonal one).
    lower: Vec<f64>,
    inv_pivot: Vec<f64>,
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
            kq,
            kv,
            body: 0.0,
            start: Start { u: vec![0.0; n], v: vec![0.0; n], a: vec![0.0; n] },
            stepped: false,
            q: vec![0.0; n],
            vt: vec![0.0; n],
            ends: Ends::default(),
            x: vec![0.0; n],
            w,
            w_top: Vec::new(),
            lower,
            inv_pivot,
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
    /// (u += y, v += a1 y, a += a0 y, so the predictors gain kq y and kv y). A step
    /// completed with forces g is, by linearity, the step with g plus these. Needs
    /// [`Field::solve_top_response`].
    pub fn add_response(&mut self, g_top: f64, g_bit: f64) {
        assert_eq!(self.w_top.len(), self.len(), "solve_top_response comes first");
        let (a0, a1) = (self.nm.a0, self.nm.a1);
        let n = self.len();
        for j in 0..n {
            let y = g_top * self.w_top[j] + g_bit * self.w[j];
            self.q[j] += self.kq * y;
            self.vt[j] += self.kv * y;
            if j < 2 || j + 1 == n {
                let mut node = self.node(j);
                node.u += y;
                node.v += a1 * y;
                node.a += a0 * y;
                self.ends.set(j, n, node);
            }
        }
    }

    /// Number of free nodes.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// Index of the bit node.
    pub fn bit(&self) -> usize {
        self.q.len() - 1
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

    /// Row i of the tridiagonal product K x.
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

    /// The predictors (q~, v~) of a step from a node's state at its start.
    #[inline(always)]
    fn predictors(&self, n: Node) -> (f64, f64) {
        predictors(self.pu, self.pv, self.rayleigh.beta, n)
    }

    /// A set-up change of the start state, and the predictors of the first step anew.
    fn set_up(&mut self, change: impl FnOnce(&mut Start)) {
        assert!(!self.stepped, "the start state is set before the first step");
        change(&mut self.start);
        let n = self.len();
        for i in 0..n {
            let node = Node { u: self.start.u[i], v: self.start.v[i], a: self.start.a[i] };
            (self.q[i], self.vt[i]) = self.predictors(node);
            if i < 2 || i + 1 == n {
                self.ends.set(i, n, node);
            }
        }
    }

    /// Node `i`'s state at t, for node 0, node 1 or the bit.
    #[inline(always)]
    fn node(&self, i: usize) -> Node {
        self.ends.get(i, self.len())
    }

    /// Sets the bit node's state at t, and its predictors for the step to come.
    fn set_bit(&mut self, node: Node) {
        let (n, b) = (self.len(), self.bit());
        if !self.stepped {
            (self.start.u[b], self.start.v[b], self.start.a[b]) = (node.u, node.v, node.a);
        }
        self.ends.set(b, n, node);
        (self.q[b], self.vt[b]) = self.predictors(node);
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
        (self.ends.top.u, self.ends.top.v)
    }

    /// The elastic force in the top string element (between node 0 and node 1; a PI
    /// drive's node 0 is the drive): k_2 (u_1 - u_0).
    #[inline]
    pub fn top_element_force(&self) -> f64 {
        self.k_off[0] * (self.ends.second.u - self.ends.top.u)
    }

    /// The force the frame puts into the top element, elastic and stiffness-proportional
    /// damping: -k_1 (u_1 + beta v_1), with the frame at rest in the field's coordinates.
    #[inline]
    pub fn top_reaction(&self) -> f64 {
        -self.k_top * (self.ends.top.u + self.rayleigh.beta * self.ends.top.v)
    }

    /// Holds the bit node at velocity `v`, without acceleration (a stuck bit moving
    /// with the frame the field is integrated in).
    pub fn hold_bit(&mut self, v: f64) {
        self.set_bit(Node { v, a: 0.0, ..self.ends.bit });
    }

    /// Adds `da` to the bit node's acceleration (the equation of motion's own torque
    /// in a step where the bit law's torque was an impulse equivalent).
    pub fn add_bit_acceleration(&mut self, da: f64) {
        let bit = self.ends.bit;
        self.set_bit(Node { a: bit.a + da, ..bit });
    }

    /// The bit node's displacement and velocity.
    #[inline]
    pub fn bit_state(&self) -> (f64, f64) {
        (self.ends.bit.u, self.ends.bit.v)
    }

    /// The force in the top element, which ties node 1 to the table: -k_1 u_1 (N or
    /// N m; the table's own displacement is the frame's zero).
    #[inline]
    pub fn top_force(&self) -> f64 {
        -self.k_top * self.ends.top.u
    }

    /// Sets the accelerations from the equations of motion, a = M^-1 (f - C v - K u),
    /// with `f_top` on node 1, `f_bit` on the bit node and the body load on every node.
    pub fn set_consistent_acceleration(&mut self, f_top: f64, f_bit: f64) {
        let n = self.len();
        let (alpha, beta) = (self.rayleigh.alpha, self.rayleigh.beta);
        let a: Vec<f64> = (0..n)
            .map(|i| {
                let (ku, kv) = (self.k_times(&self.start.u, i), self.k_times(&self.start.v, i));
                let mut f = 0.0;
                if i == 0 {
                    f += f_top;
                }
                if i == n - 1 {
                    f += f_bit;
                }
                if i == 0 {
                    f -= self.top_damping * self.start.v[0];
                }
                (f - alpha * self.mass[i] * self.start.v[i] - beta * kv - ku) / self.mass[i] + self.body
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
    /// builds it), then at once z_i = rhs_i - L_{i,i-1} z_{i-1} and x_i = z_i / D_i; at
    /// the bit that is already the back substitution's first value. Returns x_bit.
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
        self.q[b] - self.rayleigh.beta * self.vt[b] + y_bit
    }

    /// The bit's velocity at t + dt if it moves `y_bit` beyond its predictor.
    #[inline]
    pub fn bit_velocity_at(&self, y_bit: f64) -> f64 {
        let b = self.bit();
        self.vt[b] + self.nm.a1 * y_bit
    }

    /// Bit velocity per unit bit force: v_bit = v_free + a1 w_bit g.
    pub fn bit_velocity_compliance(&self) -> f64 {
        self.nm.a1 * self.bit_compliance()
    }

    /// Completes the step with bit force `g`: y = x + g w beyond the predictors, the
    /// Newmark updates of the nodes the run reads, and the next step's predictors at
    /// every node (with a bidiagonal factor, in one backward pass fused with the back
    /// substitution).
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
}

/// The predictors q~ = u~ + beta v~ and v~ of a step from a node's state at its start,
/// with u~ = u + pu_0 v + pu_1 a and v~ = v + pv a.
#[inline(always)]
fn predictors(pu: [f64; 2], pv: f64, beta: f64, n: Node) -> (f64, f64) {
    let vt = n.v + pv * n.a;
    (n.u + pu[0] * n.v + pu[1] * n.a + beta * vt, vt)
}

impl Ends {
    /// Node `i`'s state of a field of `n` nodes (node 0, node 1 or the bit).
    #[inline(always)]
    fn get(&self, i: usize, n: usize) -> Node {
        match i {
            0 => self.top,
            1 => self.second,
            _ => {
                debug_assert_eq!(i + 1, n, "only node 0, node 1 and the bit are kept");
                self.bit
            }
        }
    }

    /// Sets node `i`'s state (node 0, node 1 or the bit, each place that holds it).
    #[inline(always)]
    fn set(&mut self, i: usize, n: usize, node: Node) {
        if i + 1 == n {
            self.bit = node;
        }
        match i {
            0 => self.top = node,
            1 => self.second = node,
            _ => {}
        }
    }
}

/// The unit lower factor (L_{j+1,j}, 1 / D_j) for a pass that will `solve`, empty
/// slices for one that will not.
#[inline(always)]
fn factor<'a>(lower: &'a [f64], inv_pivot: &'a [f64], solve: bool, n: usize) -> (&'a [f64], &'a [f64]) {
    if solve {
        assert!(lower.len() == n, "a pass that solves needs a bidiagonal factor");
        (&lower[..n], &inv_pivot[..n])
    } else {
        (&[], &[])
    }
}

/// One field's forward pass: the state it reads, the factor (when the pass substitutes),
/// and what it carries from row to row.
struct Forward<'a> {
    n: usize,
    q: &'a [f64],
    vt: &'a [f64],
    m: &'a [f64],
    kd: &'a [f64],
    ko: &'a [f64],
    lower: &'a [f64],
    inv_pivot: &'a [f64],
    x: &'a mut [f64],
    alpha: f64,
    g: f64,
    f_top: f64,
    f_bit: f64,
    /// q~ of the row before, and K_{i-1,i}.
    q_prev: f64,
    ko_prev: f64,
    /// L_{i,i-1} z_{i-1}, which row i subtracts.
    carry: f64,
}

impl<'a> Forward<'a> {
    /// The pass over `f`, taking the factor when it is to `solve` (then the solver must
    /// have a bidiagonal one).
    #[inline(always)]
    fn new<S: LinearSolver>(f: &'a mut Field<S>, f_top: f64, f_bit: f64, solve: bool) -> Forward<'a> {
        f.stepped = true;
        let n = f.q.len();
        let (lower, inv_pivot) = factor(&f.lower, &f.inv_pivot, solve, n);
        Forward {
            n,
            q: &f.q[..n],
            vt: &f.vt[..n],
            m: &f.mass[..n],
            kd: &f.k_diag[..n],
            ko: &f.k_off[..n],
            lower,
            inv_pivot,
            x: &mut f.x[..n],
            alpha: f.rayleigh.alpha,
            g: f.body,
            // Node 0's own damper acts on its velocity predictor, a load of the row.
            f_top: if f.top_damping != 0.0 { f_top - f.top_damping * f.vt[0] } else { f_top },
            f_bit,
            q_prev: 0.0,
            ko_prev: 0.0,
            carry: 0.0,
        }
    }

    /// Row i: its right-hand side, rhs = f - K q~ - alpha M v~, then (with `SOLVE`) its
    /// forward substitution; x_i is the one or the other.
    #[inline(always)]
    fn row<const SOLVE: bool>(&mut self, i: usize) {
        let n = self.n;
        let q = self.q[i];
        let q_next = if i + 1 < n { self.q[i + 1] } else { 0.0 };
        let mut r = self.m[i] * (self.g - self.alpha * self.vt[i])
            - self.kd[i] * q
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
            self.x[i] = r * self.inv_pivot[i];
            self.carry = self.lower[i] * r;
        } else {
            self.x[i] = r;
        }
        self.ko_prev = self.ko[i];
        self.q_prev = q;
    }

    /// The bit's solution: the forward pass leaves x_bit = z_bit / D_bit.
    #[inline(always)]
    fn bit(self) -> f64 {
        self.x[self.n - 1]
    }
}

/// One field's backward pass: the back substitution (when the pass substitutes), and the
/// Newmark update of each node as soon as its solution is known.
struct Backward<'a> {
    n: usize,
    q: &'a mut [f64],
    vt: &'a mut [f64],
    ends: &'a mut Ends,
    x: &'a [f64],
    w: &'a [f64],
    lower: &'a [f64],
    beta: f64,
    dt: f64,
    kq: f64,
    kv: f64,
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
        let n = f.q.len();
        let (lower, _) = factor(&f.lower, &f.inv_pivot, solve, n);
        Backward {
            n,
            q: &mut f.q[..n],
            vt: &mut f.vt[..n],
            ends: &mut f.ends,
            x: &f.x[..n],
            w: &f.w[..n],
            lower,
            beta: f.rayleigh.beta,
            dt: f.nm.dt,
            kq: f.kq,
            kv: f.kv,
            a0: f.nm.a0,
            a1: f.nm.a1,
            g,
            next: 0.0,
        }
    }

    /// Node j (from the bit up): with `SOLVE`, x_j = z_j / D_j - L_{j+1,j} x_{j+1}
    /// (the bit's was found by the forward pass), else x_j as solved; then
    /// y = x_j + g w_j, the node's state at t + dt where the run reads it
    /// (u = u~ + y, v = v~ + a1 y, a = a0 y), and its predictors for the step after.
    #[inline(always)]
    fn node<const SOLVE: bool>(&mut self, j: usize) {
        let xj = if !SOLVE || j + 1 == self.n { self.x[j] } else { self.x[j] - self.lower[j] * self.next };
        self.next = xj;
        let y = xj + self.g * self.w[j];
        let (q, vt) = (self.q[j], self.vt[j]);
        if j < 2 || j + 1 == self.n {
            let node = Node { u: q - self.beta * vt + y, v: vt + self.a1 * y, a: self.a0 * y };
            self.ends.set(j, self.n, node);
        }
        self.q[j] = q + (self.dt * vt + self.kq * y);
        self.vt[j] = vt + self.kv * y;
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
    kq: f64,
    kv: f64,
    w: Vec<f64>,
    /// The unit lower factor (L_{j+1,j}, 1 / D_j).
    lower: Vec<f64>,
    inv_pivot: Vec<f64>,
    q: Vec<[f64; L]>,
    vt: Vec<[f64; L]>,
    x: Vec<[f64; L]>,
    body: [f64; L],
    ends: [Ends; L],
}

impl<const L: usize> LaneField<L> {
    /// The lanes of `fields`, each set up as a scalar run sets it up, which must share
    /// their chain, damping, constants and factor (the first's are taken) and have no
    /// top damping (a PI drive runs alone).
    pub fn new<S: LinearSolver>(fields: &[&Field<S>; L]) -> LaneField<L> {
        let t = fields[0];
        assert!(t.lower.len() == t.len(), "lanes need a bidiagonal factor");
        assert!(fields.iter().all(|f| f.top_damping == 0.0), "lanes have no top damping");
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
            kq: t.kq,
            kv: t.kv,
            w: t.w.clone(),
            lower: t.lower.clone(),
            inv_pivot: t.inv_pivot.clone(),
            q: gather(|f| &f.q),
            vt: gather(|f| &f.vt),
            x: vec![[0.0; L]; n],
            body: std::array::from_fn(|k| fields[k].body),
            ends: std::array::from_fn(|k| fields[k].ends),
        }
    }

    /// Index of the bit node.
    #[inline(always)]
    pub fn bit(&self) -> usize {
        self.q.len() - 1
    }

    /// The bit's displacement at t + dt in lane `l` if it moves `y` beyond its predictor.
    #[inline(always)]
    pub fn bit_displacement_at(&self, l: usize, y: f64) -> f64 {
        let b = self.bit();
        self.q[b][l] - self.rayleigh.beta * self.vt[b][l] + y
    }

    /// The bit's velocity at t + dt in lane `l` if it moves `y` beyond its predictor.
    #[inline(always)]
    pub fn bit_velocity_at(&self, l: usize, y: f64) -> f64 {
        self.vt[self.bit()][l] + self.nm.a1 * y
    }

    /// The bit node's displacement and velocity in lane `l`.
    #[inline(always)]
    pub fn bit_state(&self, l: usize) -> (f64, f64) {
        (self.ends[l].bit.u, self.ends[l].bit.v)
    }

    /// [`Field::set_bit`] in lane `l`.
    #[inline(always)]
    fn set_bit(&mut self, l: usize, node: Node) {
        let (n, b) = (self.q.len(), self.bit());
        self.ends[l].set(b, n, node);
        (self.q[b][l], self.vt[b][l]) = predictors(self.pu, self.pv, self.rayleigh.beta, node);
    }

    /// [`Field::hold_bit`] in lane `l`.
    #[inline(always)]
    pub fn hold_bit(&mut self, l: usize, v: f64) {
        self.set_bit(l, Node { v, a: 0.0, ..self.ends[l].bit });
    }

    /// [`Field::add_bit_acceleration`] in lane `l`.
    #[inline(always)]
    pub fn add_bit_acceleration(&mut self, l: usize, da: f64) {
        let bit = self.ends[l].bit;
        self.set_bit(l, Node { a: bit.a + da, ..bit });
    }

    /// [`Field::top_force`] in lane `l`.
    #[inline(always)]
    pub fn top_force(&self, l: usize) -> f64 {
        -self.k_top * self.ends[l].top.u
    }

    /// [`Field::top_reaction`] in lane `l`.
    #[inline(always)]
    pub fn top_reaction(&self, l: usize) -> f64 {
        let top = self.ends[l].top;
        -self.k_top * (top.u + self.rayleigh.beta * top.v)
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
    q: &'a [[f64; L]],
    vt: &'a [[f64; L]],
    x: &'a mut [[f64; L]],
    m: &'a [f64],
    kd: &'a [f64],
    ko: &'a [f64],
    lower: &'a [f64],
    inv_pivot: &'a [f64],
    body: [f64; L],
    alpha: f64,
    f: &'a [(f64, f64); L],
    q_prev: [f64; L],
    ko_prev: f64,
    carry: [f64; L],
}

impl<'a, const L: usize> LaneForward<'a, L> {
    #[inline(always)]
    fn new(field: &'a mut LaneField<L>, f: &'a [(f64, f64); L]) -> LaneForward<'a, L> {
        let n = field.q.len();
        LaneForward {
            n,
            q: &field.q[..n],
            vt: &field.vt[..n],
            x: &mut field.x[..n],
            m: &field.mass[..n],
            kd: &field.k_diag[..n],
            ko: &field.k_off[..n],
            lower: &field.lower[..n],
            inv_pivot: &field.inv_pivot[..n],
            body: field.body,
            alpha: field.rayleigh.alpha,
            f,
            q_prev: [0.0; L],
            ko_prev: 0.0,
            carry: [0.0; L],
        }
    }

    #[inline(always)]
    fn row(&mut self, i: usize) {
        let n = self.n;
        let (q, vt) = (self.q[i], &self.vt[i]);
        let q_next = if i + 1 < n { self.q[i + 1] } else { [0.0; L] };
        let (m, kd, ko, ko_prev) = (self.m[i], self.kd[i], self.ko[i], self.ko_prev);
        let mut r = [0.0; L];
        for l in 0..L {
            r[l] = m * (self.body[l] - self.alpha * vt[l])
                - kd * q[l]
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
        let (ip, lo) = (self.inv_pivot[i], self.lower[i]);
        let mut x = [0.0; L];
        for l in 0..L {
            x[l] = r[l] * ip;
            self.carry[l] = lo * r[l];
        }
        self.x[i] = x;
        self.ko_prev = ko;
        self.q_prev = q;
    }

    #[inline(always)]
    fn bit(self) -> [f64; L] {
        self.x[self.n - 1]
    }
}

/// One field's backward pass over lanes: [`Backward`]'s nodes, whole-lane operations.
struct LaneBackward<'a, const L: usize> {
    n: usize,
    q: &'a mut [[f64; L]],
    vt: &'a mut [[f64; L]],
    ends: &'a mut [Ends; L],
    x: &'a [[f64; L]],
    w: &'a [f64],
    lower: &'a [f64],
    beta: f64,
    dt: f64,
    kq: f64,
    kv: f64,
    a0: f64,
    a1: f64,
    g: &'a [f64; L],
    next: [f64; L],
}

impl<'a, const L: usize> LaneBackward<'a, L> {
    #[inline(always)]
    fn new(field: &'a mut LaneField<L>, g: &'a [f64; L]) -> LaneBackward<'a, L> {
        let n = field.q.len();
        LaneBackward {
            n,
            q: &mut field.q[..n],
            vt: &mut field.vt[..n],
            ends: &mut field.ends,
            x: &field.x[..n],
            w: &field.w[..n],
            lower: &field.lower[..n],
            beta: field.rayleigh.beta,
            dt: field.nm.dt,
            kq: field.kq,
            kv: field.kv,
            a0: field.nm.a0,
            a1: field.nm.a1,
            g,
            next: [0.0; L],
        }
    }

    #[inline(always)]
    fn node(&mut self, j: usize) {
        let n = self.n;
        if j + 1 == n {
            self.next = self.x[j];
        } else {
            let lj = self.lower[j];
            for l in 0..L {
                self.next[l] = self.x[j][l] - lj * self.next[l];
            }
        }
        let wj = self.w[j];
        let y: [f64; L] = std::array::from_fn(|l| self.next[l] + self.g[l] * wj);
        let (q, vt) = (self.q[j], self.vt[j]);
        if j < 2 || j + 1 == n {
            for l in 0..L {
                let node =
                    Node { u: q[l] - self.beta * vt[l] + y[l], v: vt[l] + self.a1 * y[l], a: self.a0 * y[l] };
                self.ends[l].set(j, n, node);
            }
        }
        let (qj, vj) = (&mut self.q[j], &mut self.vt[j]);
        for l in 0..L {
            qj[l] = q[l] + (self.dt * vt[l] + self.kq * y[l]);
            vj[l] = vt[l] + self.kv * y[l];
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
        (0..n).map(|i| 0.5 * f.mass[i] * v[i] * v[i] + 0.5 * u[i] * f.k_times(&u, i)).sum()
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
        for (f, p) in [(&fused.0.q, &plain.0.q), (&fused.0.vt, &plain.0.vt), (&fused.1.q, &plain.1.q)] {
            f.iter().zip(p.iter()).for_each(|(x, y)| close(*x, *y, "predictor"));
        }
        assert!(fused.0.q.iter().any(|u| *u != 0.0), "the test moved nothing");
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
            let mut d: Vec<f64> = (0..n).map(|i| stiff * f.k_diag[i] + inertial * f.mass[i]).collect();
            d[0] += nm.a1 * top_damping;
            (d, (0..n - 1).map(|i| stiff * f.k_off[i]).collect())
        };
        let mut solver = SparseCholesky::factor(&diag, &off).unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..=2000 {
            let t = k as f64 * 1e-3;
            let (f_top, f_bit) = (0.3 * (2.0 * t).sin(), -0.2 + 0.1 * (5.0 * t).cos());
            let y_bit = f.predict(f_top, f_bit);
            let g = -0.5 * (f.bit_displacement_at(y_bit) - 0.05);
            f.correct(g);
            let ut: Vec<f64> = (0..n).map(|i| u[i] + nm.dt * v[i] + f.pu[1] * a[i]).collect();
            let vt: Vec<f64> = (0..n).map(|i| v[i] + f.pv * a[i]).collect();
            let mut rhs: Vec<f64> = (0..n)
                .map(|i| {
                    f.mass[i] * body
                        - f.k_times(&ut, i)
                        - ray.alpha * f.mass[i] * vt[i]
                        - ray.beta * f.k_times(&vt, i)
                })
                .collect();
            rhs[0] += f_top - top_damping * vt[0];
            rhs[n - 1] += f_bit + g;
            solver.solve_in_place(&mut rhs);
            for i in 0..n {
                (u[i], v[i], a[i]) = (ut[i] + rhs[i], vt[i] + nm.a1 * rhs[i], nm.a0 * rhs[i]);
                let (q, vt) = f.predictors(Node { u: u[i], v: v[i], a: a[i] });
                worst = worst.max((q - f.q[i]).abs() / q.abs().max(1e-3));
                worst = worst.max((vt - f.vt[i]).abs() / vt.abs().max(1e-3));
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
        assert_eq!(together.0.q, alone.0.q);
        assert_eq!(together.1.q, alone.1.q);
        assert_eq!(together.1.vt, alone.1.vt);
        assert_eq!(together.1.ends, alone.1.ends);
        assert!(together.1.q.iter().any(|u| *u != 0.0), "the test moved nothing");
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
            assert!((a.q[i] - b.q[i]).abs() < 1e-15 && (a.vt[i] - b.vt[i]).abs() < 1e-12);
        }
        for i in [0, 1, 5] {
            let (x, y) = (a.node(i), b.node(i));
            assert!((x.u - y.u).abs() < 1e-15 && (x.v - y.v).abs() < 1e-12, "node {i}");
        }
        assert!((v_pred - a.bit_state().1).abs() < 1e-12);
    }
}
