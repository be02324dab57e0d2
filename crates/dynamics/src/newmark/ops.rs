//! The arithmetic of a row of the forward pass and of a node of the backward pass, lane
//! by lane, written once for both kinds of pass: L samples over one factor
//! (`passes.rs`: every lane's coefficients the same) and one run's two fields packed two
//! to a register (`packed.rs`: each lane's coefficients its field's own). Each function
//! is one loop over the lanes with the scalar step's operations in its order and
//! bracketing, so a lane gives the same bits in either kind of pass, at any width.
//!
//! Every operand is a local array and every result returned, with no store between the
//! loads: each lane loop is then one vector instruction (LLVM cannot tell that the
//! slices behind a pass do not overlap the pass's own arrays, and keeps the lanes scalar
//! otherwise).

use super::scheme::Node;

/// A row's coefficients in each lane: M_ii, the Rayleigh alpha, K_ii, K_{i-1,i} and
/// K_{i,i+1}.
#[derive(Clone, Copy)]
pub(super) struct Row<const L: usize> {
    pub m: [f64; L],
    pub alpha: [f64; L],
    pub kd: [f64; L],
    pub ko_prev: [f64; L],
    pub ko: [f64; L],
}

/// Row i of the right-hand side without its loads:
/// m (body - alpha v~_i) - K_ii q~_i - K_{i-1,i} q~_{i-1} - K_{i,i+1} q~_{i+1}.
#[inline(always)]
pub(super) fn rhs<const L: usize>(
    c: &Row<L>,
    body: &[f64; L],
    vt: &[f64; L],
    q_prev: &[f64; L],
    q: &[f64; L],
    q_next: &[f64; L],
) -> [f64; L] {
    let mut r = [0.0; L];
    for l in 0..L {
        r[l] = c.m[l] * (body[l] - c.alpha[l] * vt[l])
            - c.kd[l] * q[l]
            - c.ko_prev[l] * q_prev[l]
            - c.ko[l] * q_next[l];
    }
    r
}

/// r += f.
#[inline(always)]
pub(super) fn add<const L: usize>(r: &mut [f64; L], f: &[f64; L]) {
    for l in 0..L {
        r[l] += f[l];
    }
}

/// r -= carry: z_i = rhs_i - L_{i,i-1} z_{i-1}.
#[inline(always)]
pub(super) fn sub<const L: usize>(r: &mut [f64; L], carry: &[f64; L]) {
    for l in 0..L {
        r[l] -= carry[l];
    }
}

/// The forward substitution's end of row i: x_i = z_i / D_i, and the carry
/// L_{i+1,i} z_i that row i + 1 subtracts.
#[inline(always)]
pub(super) fn substitute<const L: usize>(
    z: &[f64; L],
    inv_pivot: &[f64; L],
    lower: &[f64; L],
) -> ([f64; L], [f64; L]) {
    let (mut x, mut carry) = ([0.0; L], [0.0; L]);
    for l in 0..L {
        x[l] = z[l] * inv_pivot[l];
        carry[l] = lower[l] * z[l];
    }
    (x, carry)
}

/// The back substitution at node j below the bit: x_j = z_j / D_j - L_{j+1,j} x_{j+1}.
#[inline(always)]
pub(super) fn back<const L: usize>(x: &[f64; L], lower: &[f64; L], next: &[f64; L]) -> [f64; L] {
    let mut out = [0.0; L];
    for l in 0..L {
        out[l] = x[l] - lower[l] * next[l];
    }
    out
}

/// The Newmark constants of a field's predictor update in each lane: dt, and the
/// coefficients of y in q~ and v~ (kq, kv).
#[derive(Clone, Copy)]
pub(super) struct Update<const L: usize> {
    pub dt: [f64; L],
    pub kq: [f64; L],
    pub kv: [f64; L],
}

/// Node j's step with its solution x_j and bit force g: y = x_j + g w_j, and the next
/// step's predictors q~ + (dt v~ + kq y) and v~ + kv y. Returns (y, q~, v~).
#[inline(always)]
pub(super) fn update<const L: usize>(
    k: &Update<L>,
    x: &[f64; L],
    g: &[f64; L],
    w: &[f64; L],
    q: &[f64; L],
    vt: &[f64; L],
) -> ([f64; L], [f64; L], [f64; L]) {
    let mut y = [0.0; L];
    for l in 0..L {
        y[l] = x[l] + g[l] * w[l];
    }
    let (mut q_new, mut vt_new) = ([0.0; L], [0.0; L]);
    for l in 0..L {
        q_new[l] = q[l] + (k.dt[l] * vt[l] + k.kq[l] * y[l]);
        vt_new[l] = vt[l] + k.kv[l] * y[l];
    }
    (y, q_new, vt_new)
}

/// The Newmark constants that give a node's state from its predictors and y, in each
/// lane: beta, a0 and a1.
#[derive(Clone, Copy)]
pub(super) struct EndNode<const L: usize> {
    pub beta: [f64; L],
    pub a0: [f64; L],
    pub a1: [f64; L],
}

/// The state at t + dt of a node the run reads: u = q~ - beta v~ + y, v = v~ + a1 y,
/// a = a0 y.
#[inline(always)]
pub(super) fn end_nodes<const L: usize>(
    e: &EndNode<L>,
    q: &[f64; L],
    vt: &[f64; L],
    y: &[f64; L],
) -> [Node; L] {
    std::array::from_fn(|l| Node {
        u: q[l] - e.beta[l] * vt[l] + y[l],
        v: vt[l] + e.a1[l] * y[l],
        a: e.a0[l] * y[l],
    })
}
