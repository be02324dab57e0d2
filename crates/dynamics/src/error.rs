//! Why a run did not complete, and in which field: the errors every part of a run
//! returns (the torsional field's set-up, the step loops of `hertz` and `drill`).

use crate::solver::FactorError;
use crate::validate::InvalidInput;

/// Which field of the chain a failure happened in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldName {
    /// The axial field.
    Axial,
    /// The torsional field.
    Torsional,
}

impl std::fmt::Display for FieldName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FieldName::Axial => "axial",
            FieldName::Torsional => "torsional",
        })
    }
}

/// Why a run did not complete. A failed run never panics and never aborts a study.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The model or simulation is impossible.
    #[error("invalid input: {0}")]
    Invalid(#[from] InvalidInput),
    /// K^ could not be factored.
    #[error("{field} field: {source}")]
    Factor {
        /// The field whose matrix failed.
        field: FieldName,
        /// faer's reason.
        source: FactorError,
    },
    /// The state turned non-finite.
    #[error("the {field} state became non-finite at t = {time_s} s")]
    NonFinite {
        /// Simulated time of the step, s.
        time_s: f64,
        /// The field that went non-finite.
        field: FieldName,
    },
    /// Under the RGD law, the bit turned more than a blade sector past the cut surface
    /// in one step (the surface buffer holds one sector).
    #[error("the bit turned more than a blade sector in the step at t = {time_s} s; reduce dt_s")]
    StepTooLong {
        /// Simulated time of the step, s.
        time_s: f64,
    },
    /// The scalar equation at the bit had no solution the solver could find.
    #[error("the {field} bit equation did not converge at t = {time_s} s")]
    ScalarSolve {
        /// Simulated time of the step, s.
        time_s: f64,
        /// The field of the equation.
        field: FieldName,
    },
}
