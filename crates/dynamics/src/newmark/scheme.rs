//! The Newmark-beta rule's constants, a node's state, and the predictors of a step.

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
pub(super) struct Ends {
    pub(super) top: Node,
    pub(super) second: Node,
    pub(super) bit: Node,
}

impl Ends {
    /// Node `i`'s state of a field of `n` nodes (node 0, node 1 or the bit).
    #[inline(always)]
    pub(super) fn get(&self, i: usize, n: usize) -> Node {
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
    pub(super) fn set(&mut self, i: usize, n: usize, node: Node) {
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
pub(super) fn predictors(pu: [f64; 2], pv: f64, beta: f64, n: Node) -> (f64, f64) {
    let vt = n.v + pv * n.a;
    (n.u + pu[0] * n.v + pu[1] * n.a + beta * vt, vt)
}
