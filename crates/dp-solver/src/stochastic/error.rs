//! The errors of the stochastic solver.

use crate::error::DpError;

/// Errors of the stochastic solver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StochasticError {
    /// A grid, an input axis or the model's output is invalid (the deterministic solver's errors).
    #[error(transparent)]
    Dp(#[from] DpError),
    /// A transition row that is empty, names a state out of range, holds a negative or
    /// non-finite probability, or does not sum to 1.
    #[error("transition row {row}: {reason}")]
    InvalidRow {
        /// Row (exogenous state).
        row: usize,
        /// What is wrong.
        reason: String,
    },
    /// An option out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
}
