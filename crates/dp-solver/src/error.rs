//! The solver's error type.

/// Everything that can go wrong when building or solving a problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DpError {
    /// A grid with non-finite bounds, `lo >= hi` or fewer than two points.
    #[error("invalid grid [{lo}, {hi}] with {n} points: {reason}")]
    InvalidGrid {
        /// Requested lower bound.
        lo: f64,
        /// Requested upper bound.
        hi: f64,
        /// Requested number of points.
        n: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// An explicit input axis that is empty or holds a non-finite value.
    #[error("input axis {dim} is empty or holds a non-finite value")]
    InvalidInputAxis {
        /// Input dimension.
        dim: usize,
    },
    /// A required builder field was not set.
    #[error("problem definition is missing `{0}`")]
    Missing(&'static str),
    /// The horizon has no stage.
    #[error("the number of stages must be at least 1")]
    NoStages,
    /// More state dimensions than the solver supports.
    #[error("{states} state dimensions requested; at most {max} are supported")]
    TooManyStates {
        /// Requested number of states.
        states: usize,
        /// Supported maximum.
        max: usize,
    },
    /// A final-state window that is empty, not finite, or not inside the state grid.
    #[error("final-state window [{lo}, {hi}] of state {dim} is invalid: {reason}")]
    InvalidWindow {
        /// State dimension.
        dim: usize,
        /// Window lower bound.
        lo: f64,
        /// Window upper bound.
        hi: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// The initial state lies outside the state grid (or is not finite).
    #[error("initial state {value} of state {dim} lies outside the grid [{lo}, {hi}]")]
    InitialStateOutsideGrid {
        /// State dimension.
        dim: usize,
        /// Initial value.
        value: f64,
        /// Grid lower bound.
        lo: f64,
        /// Grid upper bound.
        hi: f64,
    },
    /// The boundary-line method was requested for a problem with more than one state.
    #[error(
        "the boundary-line method needs exactly one state, the problem has {states}; use the level-set method"
    )]
    LineNeedsOneState {
        /// Number of states of the problem.
        states: usize,
    },
    /// Another option is out of range or inconsistent.
    #[error("invalid option: {0}")]
    InvalidOption(&'static str),
    /// The model returned NaN.
    #[error(
        "the model returned NaN as {quantity} at stage {stage}, input {input:?} (flat index {input_flat})"
    )]
    ModelNaN {
        /// Stage index.
        stage: usize,
        /// Flat input index.
        input_flat: usize,
        /// Input values.
        input: Vec<f64>,
        /// `"stage cost"` or `"next state"`.
        quantity: &'static str,
    },
    /// No feasible path from the initial state reaches the final-state window.
    #[error(
        "no feasible path from the initial state to the final window: {reason} (stage {stage})"
    )]
    Infeasible {
        /// The first stage (counting backward from the horizon) at which the feasible set
        /// vanishes, or 0 when it exists at every stage but excludes the initial state.
        stage: usize,
        /// Explanation.
        reason: String,
    },
}
