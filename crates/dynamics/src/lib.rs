//! # stickslip-dynamics
//!
//! The coupled axial-torsional drill-string model of Tian, Xiong and Liu, "The Stick-slip
//! Mechanism of Drill String with Axial Vibration", made rigorous: a lumped finite-element
//! chain of the string (`chain`), Rayleigh damping from its lowest modes (`modal`), the
//! bit's Hertz contact and stick/slip torque law (`bit`), and implicit Newmark-beta
//! (`newmark`) with the effective stiffness factored once per run by faer's sparse
//! Cholesky (`solver`). [`simulate`] runs one model and returns the metrics of
//! docs/model.md section 6 and, when asked, a decimated time series.
//!
//! The model is data ([`Model`], [`Simulation`]): serde types whose defaults are the
//! paper's Table 1, so `{}` is the paper's case.
//!
//! ## The contract
//!
//! `docs/model.md` in the repository states every equation as implemented, with its
//! symbols, units and defaults, the metrics, and the checks (each a named test with its
//! tolerance). In short, where we depart from the paper on purpose:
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
//! - When the kinetic torque at rest exceeds the static threshold (Tk(0) > Ts), a stuck
//!   bit cannot slip until the holding torque exceeds Tk(0), and then slips with no
//!   torque drop: the threshold is max(Ts, Tk(0)).
//!
//! And where we refine the plain Newmark step: the breakaway step (stuck -> slip) is
//! integrated so that the torque's impulse over the step is the exact one for a
//! breakaway at the instant within the step where the excess of the holding torque over
//! the threshold crosses zero; then the bit's acceleration is reset to the equation of
//! motion with the kinetic torque ([`bit::RockTorque::step`], docs/model.md section
//! 5.3). Without it every slip starts, in effect, at the middle of its breakaway step,
//! an O(dt) error; with it the whole stick-slip cycle converges at second order.
//! `first_slip_s` is interpolated within the breakaway step, so that it resolves eq (23)
//! below the time step.

#![warn(missing_docs)]

mod bit;
mod chain;
mod drill;
mod drive;
mod error;
mod hertz;
mod lanes;
mod law_lanes;
mod loads;
mod metrics;
mod modal;
mod model;
mod newmark;
mod rgd;
mod setup;
mod simulate;
mod sine;
mod solver;
mod stribeck_lanes;
mod threshold_lanes;
mod torsion;
mod validate;
mod window;

// The model checks (tests/model_checks.rs) test the building blocks themselves: the
// chain, its modes, the contact, the static state and a second linear solver.
pub use bit::Contact;
pub use chain::{Chain, Discretisation, discretise};
pub use drive::{Gains, gains, reflection, torsional_impedance};
pub use error::{FieldName, SimError};
pub use lanes::{LANES_VARIABLE, forced_lane_width, lane_width, simulate_batch};
pub use loads::{AxialStatic, axial_static, wall_friction};
pub use metrics::{Metrics, Regime, Run, TimeSeries};
pub use modal::natural_frequencies_rad_s;
pub use model::{
    Axial, AxialTop, Bit, BitLaw, Damping, DriveMode, Elements, Integrator, Model, Rgd, RgdStart, Section,
    Simulation, Steady, Table, TopDrive, TorqueArm, Tuning, Wall, Window, Wob,
};
pub use simulate::{Options, simulate, simulate_with};
pub use solver::{DenseCholesky, FactorError, LinearSolver, SparseCholesky};
pub use validate::{InvalidInput, short_numbers, short_value};

/// The engine version written into every study's results.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
