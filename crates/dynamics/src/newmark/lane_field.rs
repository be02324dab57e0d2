//! L samples of one field in lockstep, one per SIMD lane, over one shared factor
//! (docs/model.md section 5.7), and the view of one lane that a run's bit, drive and
//! metrics work on ([`Nodes`]).

use super::scheme::{Ends, Newmark, Node, predictors};
use crate::modal::Rayleigh;

/// L samples of one field, one per lane: the chain, damping, Newmark constants, factor
/// and unit responses are shared; each lane has its own state, body load and forces.
/// A [`crate::newmark::Field`] is one of these with one lane; its constructor gathers
/// lanes from fields (`field.rs`), its passes are in `passes.rs`.
#[derive(Clone)]
pub struct LaneField<const L: usize> {
    pub(super) mass: Vec<f64>,
    pub(super) k_diag: Vec<f64>,
    /// K_{i,i+1}, padded with a trailing 0 so that it has one entry per node.
    pub(super) k_off: Vec<f64>,
    /// Stiffness of the top element, which ties node 1 to the table.
    pub(super) k_top: f64,
    pub(super) rayleigh: Rayleigh,
    /// Damping of node 0 beyond the Rayleigh pair, N m s/rad (a PI drive's proportional
    /// gain, less the Rayleigh terms of the drive's own inertia and integral spring).
    pub(super) top_damping: f64,
    pub(super) nm: Newmark,
    /// dt and dt^2 (1/2 - beta): the displacement predictor's coefficients of v and a.
    pub(super) pu: [f64; 2],
    /// dt (1 - gamma): the velocity predictor's coefficient of a.
    pub(super) pv: f64,
    /// The coefficients of a step's y in the next step's predictors: q~ gains
    /// dt v~ + kq y, v~ gains kv y.
    pub(super) kq: f64,
    pub(super) kv: f64,
    /// K^-1 e_bit: the response of every node to a unit force at the bit.
    pub(super) w: Vec<f64>,
    /// K^-1 e_0: the response of every node to a unit force at node 0 (solved only for a
    /// drive that can saturate; empty otherwise).
    pub(super) w_top: Vec<f64>,
    /// K^ = L D L^T with L unit lower bidiagonal: L_{j+1,j} and 1 / D_j, from the
    /// solver's Cholesky factor (empty for a solver without a bidiagonal one).
    pub(super) lower: Vec<f64>,
    pub(super) inv_pivot: Vec<f64>,
    /// q~ = u~ + beta v~ of the step to come, at every node.
    pub(super) q: Vec<[f64; L]>,
    /// v~ of the step to come, at every node.
    pub(super) vt: Vec<[f64; L]>,
    /// Right-hand side, then the linear solution y = K^-1 rhs: the displacement beyond
    /// the predictor without the bit force.
    pub(super) x: Vec<[f64; L]>,
    /// A constant load per unit mass on every node (N/kg or N m/(kg m2)): m_i g.
    pub(super) body: [f64; L],
    /// The state at t of node 0, node 1 and the bit.
    pub(super) ends: [Ends; L],
}

impl<const L: usize> LaneField<L> {
    /// Number of free nodes.
    #[inline(always)]
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// Index of the bit node.
    #[inline(always)]
    pub fn bit(&self) -> usize {
        self.q.len() - 1
    }

    /// Lane `l`, for what a run reads and sets at its ends.
    #[inline(always)]
    pub fn lane(&mut self, l: usize) -> Lane<'_, L> {
        Lane { field: self, l }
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

    /// Node 0's displacement and velocity in lane `l`.
    #[inline(always)]
    pub fn top_state(&self, l: usize) -> (f64, f64) {
        (self.ends[l].top.u, self.ends[l].top.v)
    }

    /// Sets the bit node's state at t in lane `l`, and its predictors for the step to come.
    #[inline(always)]
    pub(super) fn set_bit(&mut self, l: usize, node: Node) {
        let (n, b) = (self.q.len(), self.bit());
        self.ends[l].set(b, n, node);
        (self.q[b][l], self.vt[b][l]) = predictors(self.pu, self.pv, self.rayleigh.beta, node);
    }

    /// Adds the response to a force `g_top` at node 0 and `g_bit` at the bit to lane
    /// `l`'s step just completed: y += g_top w_top + g_bit w, and the Newmark updates of
    /// y (u += y, v += a1 y, a += a0 y, so the predictors gain kq y and kv y). A step
    /// completed with forces g is, by linearity, the step with g plus these. Needs the
    /// top response ([`crate::newmark::Field::solve_top_response`]).
    pub fn add_response(&mut self, l: usize, g_top: f64, g_bit: f64) {
        assert_eq!(self.w_top.len(), self.len(), "solve_top_response comes first");
        let (a0, a1) = (self.nm.a0, self.nm.a1);
        let n = self.len();
        for j in 0..n {
            let y = g_top * self.w_top[j] + g_bit * self.w[j];
            self.q[j][l] += self.kq * y;
            self.vt[j][l] += self.kv * y;
            if j < 2 || j + 1 == n {
                let mut node = self.ends[l].get(j, n);
                node.u += y;
                node.v += a1 * y;
                node.a += a0 * y;
                self.ends[l].set(j, n, node);
            }
        }
    }
}

/// What a run reads and sets of a field at its ends once a step's passes are done: the
/// top (node 0 and the top element), the bit node, and the response to forces there.
/// A [`crate::newmark::Field`] is one; so is each [`Lane`] of a [`LaneField`].
pub trait Nodes {
    /// Node 0's displacement and velocity.
    fn top_state(&self) -> (f64, f64);
    /// The elastic force in the top string element (between node 0 and node 1; a PI
    /// drive's node 0 is the drive): k_2 (u_1 - u_0).
    fn top_element_force(&self) -> f64;
    /// The force the frame puts into the top element, elastic and stiffness-proportional
    /// damping: -k_1 (u_1 + beta v_1), with the frame at rest in the field's coordinates.
    fn top_reaction(&self) -> f64;
    /// The force in the top element, which ties node 1 to the table: -k_1 u_1 (N or
    /// N m; the table's own displacement is the frame's zero).
    fn top_force(&self) -> f64;
    /// The bit node's displacement and velocity.
    fn bit_state(&self) -> (f64, f64);
    /// Holds the bit node at velocity `v`, without acceleration (a stuck bit moving with
    /// the frame the field is integrated in).
    fn hold_bit(&mut self, v: f64);
    /// Adds `da` to the bit node's acceleration (the equation of motion's own torque in a
    /// step where the bit law's torque was an impulse equivalent).
    fn add_bit_acceleration(&mut self, da: f64);
    /// [`LaneField::add_response`] of this lane.
    fn add_response(&mut self, g_top: f64, g_bit: f64);
}

/// Lane `l` of a [`LaneField`].
pub struct Lane<'a, const L: usize> {
    field: &'a mut LaneField<L>,
    l: usize,
}

impl<const L: usize> Nodes for Lane<'_, L> {
    #[inline(always)]
    fn top_state(&self) -> (f64, f64) {
        self.field.top_state(self.l)
    }

    #[inline(always)]
    fn top_element_force(&self) -> f64 {
        let e = &self.field.ends[self.l];
        self.field.k_off[0] * (e.second.u - e.top.u)
    }

    #[inline(always)]
    fn top_reaction(&self) -> f64 {
        let top = self.field.ends[self.l].top;
        -self.field.k_top * (top.u + self.field.rayleigh.beta * top.v)
    }

    #[inline(always)]
    fn top_force(&self) -> f64 {
        -self.field.k_top * self.field.ends[self.l].top.u
    }

    #[inline(always)]
    fn bit_state(&self) -> (f64, f64) {
        self.field.bit_state(self.l)
    }

    #[inline(always)]
    fn hold_bit(&mut self, v: f64) {
        let bit = self.field.ends[self.l].bit;
        self.field.set_bit(self.l, Node { v, a: 0.0, ..bit });
    }

    #[inline(always)]
    fn add_bit_acceleration(&mut self, da: f64) {
        let bit = self.field.ends[self.l].bit;
        self.field.set_bit(self.l, Node { a: bit.a + da, ..bit });
    }

    fn add_response(&mut self, g_top: f64, g_bit: f64) {
        self.field.add_response(self.l, g_top, g_bit)
    }
}
