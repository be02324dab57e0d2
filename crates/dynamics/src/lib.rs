//! # stickslip-dynamics
//!
//! The coupled axial-torsional drill-string model of Tian, Xiong and Liu, "The Stick-slip
//! Mechanism of Drill String with Axial Vibration", made rigorous: a lumped finite-element
//! chain of the string (`chain`), Rayleigh damping from its lowest modes (`modal`), the
//! bit's Hertz contact and stick/slip torque law (`bit`), and implicit Newmark-beta
//! (`newmark`) with the effective stiffness factored once per run by faer's sparse
//! Cholesky (`solver`). [`simulate`] runs one model and returns the metrics of
//! MODEL.md section 6 and, when asked, a decimated time series.
//!
//! The model is data ([`Model`], [`Simulation`]): serde types whose defaults are the
//! paper's Table 1, so `{}` is the paper's case.
//!
//! ## Where we depart from the paper, on purpose
//!
//! - Stiffness is assembled element by element; the paper prints 2 on every diagonal of
//!   eq (10), which would tie the bit to the table by a spring that does not exist.
//! - Wall friction is mu_w M g sin(inc) with its own coefficient `wall.friction`
//!   (default 0), not Table 1's Poisson ratio; its torque is radius times force, not the
//!   paper's circumference times force (eq 14).
//! - The torque arm of eq (20) is the bit radius by default; `bit.torque_arm = "paper"`
//!   gives the printed 2 pi, which puts the kinetic torque at 3.5 times the static
//!   threshold, the reverse of the drop that drives stick-slip.
//! - The Hertz stiffness of eq (18) takes the bottom section's Young's modulus (Table 1
//!   gives one E); `bit.contact_stiffness` overrides it.
//! - The paper gives no damping; we use Rayleigh damping with ratio 0.05 on the two
//!   lowest modes of each field.
//! - When a stuck bit's static threshold lies below the kinetic torque at zero speed
//!   (possible with `torque_arm = "paper"`), the bit cannot slip until the holding torque
//!   exceeds the kinetic torque: the effective threshold is the larger of the two.
//! - `first_slip_s` is interpolated within the breakaway step (see [`Metrics`]), so that
//!   it resolves eq (23) below the time step.
//!
//! ## Where we refine MODEL.md's step, and why
//!
//! The breakaway step (stuck -> slip) is integrated so that the rock torque's impulse
//! over the step is the exact one for a breakaway at the instant within the step where
//! the holding torque reaches Ts (linear between the two steps). After the step, the
//! bit's acceleration is reset to the equation of motion with the kinetic torque, just
//! as MODEL.md resets it to 0 on a stick. Newmark's trapezoid applied to the step as
//! printed starts every slip at the middle of its breakaway step. That is an O(dt)
//! error, and it locks the stick-slip cycle to a whole number of steps: at 75 rpm the
//! one-element check gave a period 1.0e-4 and a peak torque 1.7e-4 away from the closed
//! form at dt = 1e-3. With the refinement they are 2e-5 and 1e-8
//! ([`bit::RockTorque::step`]). Every other step is exactly MODEL.md's. So an
//! implementation that follows MODEL.md to the letter differs from ours in the slip
//! phases, by O(dt).

#![warn(missing_docs)]

pub mod bit;
pub mod chain;
pub mod metrics;
pub mod modal;
pub mod model;
pub mod newmark;
pub mod simulate;
pub mod solver;
pub mod validate;

pub use metrics::{Metrics, Regime, TimeSeries};
pub use model::{
    Axial, Bit, BitLaw, Damping, Integrator, Model, Section, Simulation, Table, TorqueArm, Wall, Wob,
};
pub use simulate::{Options, Run, SimError, simulate, simulate_with};
pub use validate::InvalidInput;

/// The engine version written into every study's results.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
