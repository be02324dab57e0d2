//! The two passes of one run's two fields (its axial and torsional fields, of the same
//! number of nodes, each with a bidiagonal factor) packed two to a register: lane 0 is
//! the first field, lane 1 the second, each lane with its own field's coefficients.
//! The scalar step's two dependency chains then run side by side in one instruction
//! stream of half as many arithmetic instructions as two interleaved scalar passes,
//! with the operations of `ops` and so the bits of either field's own pass
//! (`LaneField::predict` and `LaneField::correct`).

use super::lane_field::LaneField;
use super::ops;

/// Whether `a` and `b` can be packed: the same number of nodes (a PI drive's torsion
/// has one more, and its passes interleave instead, `passes::forward_pair`).
#[inline(always)]
pub(super) fn packs(a: &LaneField<1>, b: &LaneField<1>) -> bool {
    a.len() == b.len()
}

/// Gathers the two fields' values of a node, one per lane.
#[inline(always)]
fn pair(a: &[f64], b: &[f64], i: usize) -> [f64; 2] {
    [a[i], b[i]]
}

/// The forward passes of `a` (loads `fa`, top and bit) and `b` (loads `fb`) packed.
/// Returns x at the bit of each.
#[inline(always)]
pub(super) fn forward(
    a: &mut LaneField<1>,
    fa: (f64, f64),
    b: &mut LaneField<1>,
    fb: (f64, f64),
) -> (f64, f64) {
    let n = a.len();
    assert!(
        b.len() == n && a.lower.len() == n && b.lower.len() == n,
        "packed passes need two fields of one length with bidiagonal factors"
    );
    // Node 0's own damper acts on its velocity predictor, a load of the row (as in
    // `passes::Forward::new`).
    let top = |f: &LaneField<1>, load: f64| {
        if f.top_damping != 0.0 { load - f.top_damping * f.vt[0][0] } else { load }
    };
    let f_top = [top(a, fa.0), top(b, fb.0)];
    let f_bit = [fa.1, fb.1];
    let (qa, qb) = (&a.q.as_flattened()[..n], &b.q.as_flattened()[..n]);
    let (va, vb) = (&a.vt.as_flattened()[..n], &b.vt.as_flattened()[..n]);
    let (ma, mb, kda, kdb) = (&a.mass[..n], &b.mass[..n], &a.k_diag[..n], &b.k_diag[..n]);
    let (koa, kob, la, lb) = (&a.k_off[..n], &b.k_off[..n], &a.lower[..n], &b.lower[..n]);
    let (ipa, ipb) = (&a.inv_pivot[..n], &b.inv_pivot[..n]);
    let body = [a.body[0], b.body[0]];
    let alpha = [a.rayleigh.alpha, b.rayleigh.alpha];
    let (xa, xb) = (a.x.as_flattened_mut(), b.x.as_flattened_mut());
    let (xa, xb) = (&mut xa[..n], &mut xb[..n]);
    let (mut q_prev, mut ko_prev, mut carry) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    for i in 0..n {
        let (q, vt) = (pair(qa, qb, i), pair(va, vb, i));
        let q_next = if i + 1 < n { pair(qa, qb, i + 1) } else { [0.0; 2] };
        let ko = pair(koa, kob, i);
        let row = ops::Row { m: pair(ma, mb, i), alpha, kd: pair(kda, kdb, i), ko_prev, ko };
        let mut r = ops::rhs(&row, &body, &vt, &q_prev, &q, &q_next);
        if i == 0 {
            ops::add(&mut r, &f_top);
        }
        if i == n - 1 {
            ops::add(&mut r, &f_bit);
        }
        if i > 0 {
            ops::sub(&mut r, &carry);
        }
        let x;
        (x, carry) = ops::substitute(&r, &pair(ipa, ipb, i), &pair(la, lb, i));
        (xa[i], xb[i]) = (x[0], x[1]);
        (ko_prev, q_prev) = (ko, q);
    }
    (xa[n - 1], xb[n - 1])
}

/// The backward passes of `a` (bit force `ga`) and `b` (bit force `gb`) packed, from the
/// bit up, each node's Newmark update as soon as its solution is known.
#[inline(always)]
pub(super) fn backward(a: &mut LaneField<1>, ga: f64, b: &mut LaneField<1>, gb: f64) {
    let n = a.len();
    assert!(
        b.len() == n && a.lower.len() == n && b.lower.len() == n,
        "packed passes need two fields of one length with bidiagonal factors"
    );
    let g = [ga, gb];
    let k = ops::Update { dt: [a.nm.dt, b.nm.dt], kq: [a.kq, b.kq], kv: [a.kv, b.kv] };
    let e = ops::EndNode {
        beta: [a.rayleigh.beta, b.rayleigh.beta],
        a0: [a.nm.a0, b.nm.a0],
        a1: [a.nm.a1, b.nm.a1],
    };
    let (xa, xb) = (&a.x.as_flattened()[..n], &b.x.as_flattened()[..n]);
    let (wa, wb, la, lb) = (&a.w[..n], &b.w[..n], &a.lower[..n], &b.lower[..n]);
    let (qa, qb) = (a.q.as_flattened_mut(), b.q.as_flattened_mut());
    let (va, vb) = (a.vt.as_flattened_mut(), b.vt.as_flattened_mut());
    let (qa, qb, va, vb) = (&mut qa[..n], &mut qb[..n], &mut va[..n], &mut vb[..n]);
    let mut next = [0.0; 2];
    for j in (0..n).rev() {
        let x = pair(xa, xb, j);
        let (q, vt) = ([qa[j], qb[j]], [va[j], vb[j]]);
        next = if j + 1 == n { x } else { ops::back(&x, &pair(la, lb, j), &next) };
        let (y, q_new, vt_new) = ops::update(&k, &next, &g, &pair(wa, wb, j), &q, &vt);
        (qa[j], qb[j]) = (q_new[0], q_new[1]);
        (va[j], vb[j]) = (vt_new[0], vt_new[1]);
        if j < 2 || j + 1 == n {
            let [node_a, node_b] = ops::end_nodes(&e, &q, &vt, &y);
            a.ends[0].set(j, n, node_a);
            b.ends[0].set(j, n, node_b);
        }
    }
}
