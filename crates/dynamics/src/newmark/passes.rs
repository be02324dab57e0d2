//! The two passes of a step over the nodes of a [`LaneField`], for L lanes at once (one
//! lane: the scalar step). With a bidiagonal factor (`SOLVE`) the forward pass fuses the
//! assembly of each row of the right-hand side with the forward substitution through
//! L D L^T, which leaves the bit's solution at its end, and the backward pass fuses the
//! back substitution with the Newmark update of each node; without one (another linear
//! solver, which solves in between), the forward pass only assembles and the backward
//! pass only updates.
//!
//! Each operation is a whole-lane one, with the row's conditions outside the lane loops,
//! so that each is a vector instruction; a lane's operations, and their order, do not
//! depend on L, so every lane gives the bits of its scalar run.

use super::lane_field::LaneField;
use super::ops;
use super::scheme::Ends;

/// One field's forward pass: the state it reads, the factor (when the pass substitutes),
/// and what it carries from row to row.
pub(super) struct Forward<'a, const L: usize> {
    pub n: usize,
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
    /// The (top, bit) loads of each lane, node 0's own damper included.
    f: [(f64, f64); L],
    /// q~ of the row before, and K_{i-1,i}.
    q_prev: [f64; L],
    ko_prev: f64,
    /// L_{i,i-1} z_{i-1}, which row i subtracts.
    carry: [f64; L],
}

impl<'a, const L: usize> Forward<'a, L> {
    /// The pass over `field` with loads `f`, taking the factor when it is to `solve`
    /// (then the field must have a bidiagonal one).
    #[inline(always)]
    pub fn new(field: &'a mut LaneField<L>, f: &[(f64, f64); L], solve: bool) -> Forward<'a, L> {
        let n = field.q.len();
        let (lower, inv_pivot) = if solve {
            assert!(field.lower.len() == n, "a pass that solves needs a bidiagonal factor");
            (&field.lower[..n], &field.inv_pivot[..n])
        } else {
            (&[][..], &[][..])
        };
        let mut f = *f;
        // Node 0's own damper acts on its velocity predictor, a load of the row.
        if field.top_damping != 0.0 {
            for (f, vt) in f.iter_mut().zip(&field.vt[0]) {
                f.0 -= field.top_damping * vt;
            }
        }
        Forward {
            n,
            q: &field.q[..n],
            vt: &field.vt[..n],
            x: &mut field.x[..n],
            m: &field.mass[..n],
            kd: &field.k_diag[..n],
            ko: &field.k_off[..n],
            lower,
            inv_pivot,
            body: field.body,
            alpha: field.rayleigh.alpha,
            f,
            q_prev: [0.0; L],
            ko_prev: 0.0,
            carry: [0.0; L],
        }
    }

    /// Row i: its right-hand side, rhs = f - K q~ - alpha M v~, then (with `SOLVE`) its
    /// forward substitution, z_i = rhs_i - L_{i,i-1} z_{i-1} and x_i = z_i / D_i; x_i
    /// is the one or the other.
    #[inline(always)]
    pub fn row<const SOLVE: bool>(&mut self, i: usize) {
        // Every operand is copied into a local array first and every result stored once
        // at the end: with no store into the pass's own state between the loads, each
        // lane loop is one vector instruction (LLVM cannot tell that the slices behind
        // `self` do not overlap `self`'s own arrays, and keeps the lanes scalar otherwise).
        let n = self.n;
        let (q, vt, q_prev) = (self.q[i], self.vt[i], self.q_prev);
        let q_next = if i + 1 < n { self.q[i + 1] } else { [0.0; L] };
        let ko = self.ko[i];
        let row = ops::Row {
            m: [self.m[i]; L],
            alpha: [self.alpha; L],
            kd: [self.kd[i]; L],
            ko_prev: [self.ko_prev; L],
            ko: [ko; L],
        };
        let mut r = ops::rhs(&row, &self.body, &vt, &q_prev, &q, &q_next);
        if i == 0 {
            ops::add(&mut r, &self.f.map(|f| f.0));
        }
        if i == n - 1 {
            ops::add(&mut r, &self.f.map(|f| f.1));
        }
        if SOLVE {
            if i > 0 {
                ops::sub(&mut r, &self.carry);
            }
            let (x, carry) = ops::substitute(&r, &[self.inv_pivot[i]; L], &[self.lower[i]; L]);
            self.x[i] = x;
            self.carry = carry;
        } else {
            self.x[i] = r;
        }
        self.ko_prev = ko;
        self.q_prev = q;
    }

    /// Row i's right-hand side with its loads ([`Forward::row`]'s), read from the state
    /// alone (row i - 1's q~ and K_{i-1,i} from the arrays, not carried), so that it can
    /// be formed ahead of the row before's substitution.
    #[inline(always)]
    fn rhs_at(&self, i: usize) -> [f64; L] {
        let n = self.n;
        let (q, vt) = (self.q[i], self.vt[i]);
        let (q_prev, ko_prev) = if i > 0 { (self.q[i - 1], self.ko[i - 1]) } else { ([0.0; L], 0.0) };
        let q_next = if i + 1 < n { self.q[i + 1] } else { [0.0; L] };
        let row = ops::Row {
            m: [self.m[i]; L],
            alpha: [self.alpha; L],
            kd: [self.kd[i]; L],
            ko_prev: [ko_prev; L],
            ko: [self.ko[i]; L],
        };
        let mut r = ops::rhs(&row, &self.body, &vt, &q_prev, &q, &q_next);
        if i == 0 {
            ops::add(&mut r, &self.f.map(|f| f.0));
        }
        if i == n - 1 {
            ops::add(&mut r, &self.f.map(|f| f.1));
        }
        r
    }

    /// Every row with its substitution ([`Forward::row`]'s operations), each row's
    /// right-hand side formed while the row before goes through the substitution's
    /// chain; then the bit's solution, as [`Forward::bit`].
    #[inline(always)]
    pub fn rows_ahead(mut self) -> [f64; L] {
        let n = self.n;
        let mut r = self.rhs_at(0);
        for i in 0..n {
            let ahead = if i + 1 < n { self.rhs_at(i + 1) } else { r };
            if i > 0 {
                ops::sub(&mut r, &self.carry);
            }
            let (x, carry) = ops::substitute(&r, &[self.inv_pivot[i]; L], &[self.lower[i]; L]);
            self.x[i] = x;
            self.carry = carry;
            r = ahead;
        }
        self.bit()
    }

    /// The bit's solution: the forward pass leaves x_bit = z_bit / D_bit.
    #[inline(always)]
    pub fn bit(self) -> [f64; L] {
        self.x[self.n - 1]
    }
}

/// One field's backward pass: the back substitution (when the pass substitutes), and the
/// Newmark update of each node as soon as its solution is known.
pub(super) struct Backward<'a, const L: usize> {
    pub n: usize,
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
    g: [f64; L],
    /// x_{j+1}, the solution of the node after.
    next: [f64; L],
}

impl<'a, const L: usize> Backward<'a, L> {
    /// The pass over `field` with bit forces `g`, taking the factor when it is to `solve`.
    #[inline(always)]
    pub fn new(field: &'a mut LaneField<L>, g: &[f64; L], solve: bool) -> Backward<'a, L> {
        let n = field.q.len();
        let lower = if solve {
            assert!(field.lower.len() == n, "a pass that solves needs a bidiagonal factor");
            &field.lower[..n]
        } else {
            &[][..]
        };
        Backward {
            n,
            q: &mut field.q[..n],
            vt: &mut field.vt[..n],
            ends: &mut field.ends,
            x: &field.x[..n],
            w: &field.w[..n],
            lower,
            beta: field.rayleigh.beta,
            dt: field.nm.dt,
            kq: field.kq,
            kv: field.kv,
            a0: field.nm.a0,
            a1: field.nm.a1,
            g: *g,
            next: [0.0; L],
        }
    }

    /// Node j (from the bit up when it substitutes): with `SOLVE`,
    /// x_j = z_j / D_j - L_{j+1,j} x_{j+1} (the bit's was found by the forward pass),
    /// else x_j as solved; then y = x_j + g w_j, the node's state at t + dt where the run
    /// reads it (u = u~ + y, v = v~ + a1 y, a = a0 y), and its predictors for the step
    /// after.
    #[inline(always)]
    pub fn node<const SOLVE: bool>(&mut self, j: usize) {
        // Locals first, stores last, as in [`Forward::row`], so that each lane loop is
        // one vector instruction.
        let x = self.x[j];
        let next = if !SOLVE || j + 1 == self.n { x } else { ops::back(&x, &[self.lower[j]; L], &self.next) };
        self.next = next;
        self.update_at(j, &next);
    }
}

impl<const L: usize> Backward<'_, L> {
    /// The state at t + dt of node j, a node the run reads, from its predictors and y.
    #[inline(always)]
    fn set_end(&mut self, j: usize, q: &[f64; L], vt: &[f64; L], y: &[f64; L]) {
        let e = ops::EndNode { beta: [self.beta; L], a0: [self.a0; L], a1: [self.a1; L] };
        let n = self.n;
        for (ends, node) in self.ends.iter_mut().zip(ops::end_nodes(&e, q, vt, y)) {
            ends.set(j, n, node);
        }
    }

    /// Node j's update once its solution `xj` is known: y, the predictors, and the
    /// state at t + dt of a node the run reads ([`Backward::node`]'s operations after
    /// its substitution).
    #[inline(always)]
    fn update_at(&mut self, j: usize, xj: &[f64; L]) {
        let n = self.n;
        let (q, vt) = (self.q[j], self.vt[j]);
        let k = ops::Update { dt: [self.dt; L], kq: [self.kq; L], kv: [self.kv; L] };
        let (y, q_new, vt_new) = ops::update(&k, xj, &self.g, &[self.w[j]; L], &q, &vt);
        self.q[j] = q_new;
        self.vt[j] = vt_new;
        if j < 2 || j + 1 == n {
            self.set_end(j, &q, &vt, &y);
        }
    }

    /// Every node from the bit up with its back substitution ([`Backward::node`]'s
    /// operations), each node's update made while the node below it goes through the
    /// substitution's chain.
    #[inline(always)]
    pub fn nodes_ahead(&mut self) {
        let n = self.n;
        let mut next = self.x[n - 1];
        for j in (0..n - 1).rev() {
            let below = ops::back(&self.x[j], &[self.lower[j]; L], &next);
            self.update_at(j + 1, &next);
            next = below;
        }
        self.update_at(0, &next);
    }
}

/// The forward pass of one field. Returns x at the bit.
#[inline(always)]
pub(super) fn forward<const L: usize, const SOLVE: bool>(
    field: &mut LaneField<L>,
    f: &[(f64, f64); L],
) -> [f64; L] {
    let mut p = Forward::new(field, f, SOLVE);
    for i in 0..p.n {
        p.row::<SOLVE>(i);
    }
    p.bit()
}

/// The forward passes of two fields (the axial and torsional fields of the same
/// samples), interleaved row by row so that their dependency chains overlap. A field
/// with a node more (a PI drive's torsion) finishes alone. Returns x at each bit.
///
/// With 8 lanes or more, the passes run one after the other instead: each field's rows
/// then have chains enough of their own (two 256-bit registers a value with AVX2), and
/// two fields' rows at once need more registers than x86 has, so the interleaved loop
/// spilled to the stack (on a Zen 1 EPYC, 12% slower at 200 elements; BENCHMARKS.md).
/// Each row's right-hand side is then formed while the row before goes through the
/// substitution ([`Forward::rows_ahead`]: 4-5% faster again there). Either way gives
/// the same bits: the fields share no value, and a row's operations are the same. (The
/// passes of fewer lanes keep [`Forward::row`], which carries row i's q~ to row i + 1
/// in a register: written over `rhs_at`, it made a PI run alone, which interleaves one
/// lane, 3-10% slower. [`Backward::node`] is its substitution and `update_at`.)
#[inline(always)]
pub(super) fn forward_pair<const L: usize>(
    a: &mut LaneField<L>,
    fa: &[(f64, f64); L],
    b: &mut LaneField<L>,
    fb: &[(f64, f64); L],
) -> ([f64; L], [f64; L]) {
    if L >= 8 {
        return (Forward::new(a, fa, true).rows_ahead(), Forward::new(b, fb, true).rows_ahead());
    }
    let mut pa = Forward::new(a, fa, true);
    let mut pb = Forward::new(b, fb, true);
    let shared = pa.n.min(pb.n);
    for i in 0..shared {
        pa.row::<true>(i);
        pb.row::<true>(i);
    }
    for i in shared..pa.n {
        pa.row::<true>(i);
    }
    for i in shared..pb.n {
        pb.row::<true>(i);
    }
    (pa.bit(), pb.bit())
}

/// The backward pass of one field, with bit forces `g`: from the bit up when it
/// substitutes, in node order when it does not.
#[inline(always)]
pub(super) fn backward<const L: usize, const SOLVE: bool>(field: &mut LaneField<L>, g: &[f64; L]) {
    let mut p = Backward::new(field, g, SOLVE);
    if SOLVE {
        for j in (0..p.n).rev() {
            p.node::<SOLVE>(j);
        }
    } else {
        for j in 0..p.n {
            p.node::<SOLVE>(j);
        }
    }
}

/// The backward passes of two fields, interleaved node by node from the bit up; a field
/// with a node more starts alone. With 8 lanes or more, one after the other, as in
/// [`forward_pair`]: the second field first, whose forward pass ended last at the bit,
/// where its backward pass starts, each node's update made while the node below goes
/// through the substitution ([`Backward::nodes_ahead`]).
#[inline(always)]
pub(super) fn backward_pair<const L: usize>(
    a: &mut LaneField<L>,
    ga: &[f64; L],
    b: &mut LaneField<L>,
    gb: &[f64; L],
) {
    if L >= 8 {
        Backward::new(b, gb, true).nodes_ahead();
        Backward::new(a, ga, true).nodes_ahead();
        return;
    }
    let mut pa = Backward::new(a, ga, true);
    let mut pb = Backward::new(b, gb, true);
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
}

/// The passes of a step over a field of lanes, for the run's loops.
impl<const L: usize> LaneField<L> {
    /// The forward pass of a step for one field of lanes, with `f` the (top, bit) loads
    /// of each lane (loads at t + dt, the bit's nonlinear force left out). Returns y at
    /// the bit, per lane.
    #[inline(always)]
    pub fn predict(&mut self, f: &[(f64, f64); L]) -> [f64; L] {
        forward::<L, true>(self, f)
    }

    /// [`LaneField::predict`] for two fields of lanes (the axial and torsional fields of
    /// the same samples), their passes interleaved row by row so that their dependency
    /// chains overlap.
    #[inline(always)]
    pub fn predict_pair(
        a: &mut Self,
        fa: &[(f64, f64); L],
        b: &mut Self,
        fb: &[(f64, f64); L],
    ) -> ([f64; L], [f64; L]) {
        forward_pair(a, fa, b, fb)
    }

    /// Completes the step with bit forces `g`: y = x + g w beyond the predictors, the
    /// Newmark updates of the nodes the run reads, and the next step's predictors at
    /// every node, in one backward pass fused with the back substitution.
    #[inline(always)]
    pub fn correct(&mut self, g: &[f64; L]) {
        backward::<L, true>(self, g)
    }

    /// [`LaneField::correct`] for two fields of lanes, their passes interleaved node by
    /// node.
    #[inline(always)]
    pub fn correct_pair(a: &mut Self, ga: &[f64; L], b: &mut Self, gb: &[f64; L]) {
        backward_pair(a, ga, b, gb)
    }
}
