//! Implicit Newmark-beta on one field of the chain, with the bit condensed out
//! (docs/model.md section 5).
//!
//! Each step is: build the right-hand side without the bit's nonlinear force, solve
//! K^ y = rhs with the stored factor (`predict`), let the caller find the bit force g
//! from one scalar equation (the bit's displacement and velocity are affine in g through
//! w = K^-1 e_bit), then update every node with y + g w (`correct`).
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
//! only at node 0, node 1 and the bit, which the run reads.
//!
//! The parts: [`LaneField`] (`lane_field`) is L samples of one field over one shared
//! factor, one per SIMD lane, and `passes` its two passes over the nodes; [`Field`]
//! (`field`) is one sample, a `LaneField<1>` with what only a scalar run has (its
//! set-up, the linear solvers without a bidiagonal factor). So the passes are written
//! once, and a lane gives the bits of the scalar step by construction.

mod field;
mod lane_field;
mod passes;

pub use field::Field;
pub use lane_field::{Lane, LaneField, Nodes};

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

/// The predictors q~ = u~ + beta v~ and v~ of a step from a node's state at its start,
/// with u~ = u + pu_0 v + pu_1 a and v~ = v + pv a.
#[inline(always)]
fn predictors(pu: [f64; 2], pv: f64, beta: f64, n: Node) -> (f64, f64) {
    let vt = n.v + pv * n.a;
    (n.u + pu[0] * n.v + pu[1] * n.a + beta * vt, vt)
}
