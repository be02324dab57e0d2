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
//! The parts, each importing only those before it: `scheme` (the rule's constants and a
//! node's state), `ops` (the arithmetic of a row and of a node, lane by lane),
//! [`LaneField`] (`lane_field`) is L samples of one field over one shared factor, one
//! per SIMD lane, `passes` its two passes over the nodes, `packed` the passes of one
//! run's two fields packed two to a register; [`Field`] (`field`) is one sample, a
//! `LaneField<1>` with what only a scalar run has (its set-up, the linear solvers
//! without a bidiagonal factor, the packed passes of its two fields). So the arithmetic
//! of the passes is written once, and a lane gives the bits of the scalar step by
//! construction.

mod field;
mod lane_field;
mod ops;
mod packed;
mod passes;
mod scheme;

pub use field::Field;
pub use lane_field::{Lane, LaneField, Nodes};
pub use scheme::Newmark;
