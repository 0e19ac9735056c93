//! What a solve returns: the value function and policy on the grid, with its statistics.

use crate::grid::StateSpace;

/// Marks a state without a feasible input in a policy.
pub const NO_INPUT: u32 = u32::MAX;

/// Per-iteration record of a solve.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IterationRecord {
    /// Sup norm of `T J - J` at this iteration's Bellman sweep.
    pub residual: f64,
    /// Span (max - min) of `T J - J`.
    pub span: f64,
    /// Error bound `gamma/(1-gamma) span/2` of the corrected value.
    pub error_bound: f64,
    /// States whose greedy input changed.
    pub policy_changes: usize,
    /// Operator applications of the policy evaluation that followed (0 for value iteration).
    pub evaluation_sweeps: usize,
    /// Wall time since the start of the solve, s.
    pub elapsed_s: f64,
}

/// Statistics of a solve.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StochasticStats {
    /// The algorithm's name.
    pub algorithm: String,
    /// Whether the error bound fell below the tolerance within the iteration limit.
    pub converged: bool,
    /// Outer iterations: Bellman sweeps (value iteration) or policy improvements.
    pub outer_iterations: usize,
    /// Operator applications spent in policy evaluations.
    pub evaluation_sweeps: usize,
    /// Sup norm of `T J - J` for the returned `J` (one extra Bellman sweep).
    pub residual: f64,
    /// Span of `T J - J` for the returned `J`.
    pub residual_span: f64,
    /// Bound on `|J - J*|` from the last iteration (MacQueen-Porteus).
    pub error_bound: f64,
    /// States without a feasible input (their value is the options' `no_input_cost`).
    pub states_without_input: usize,
    /// Number of states (exogenous x grid).
    pub states: usize,
    /// Feasible state-input pairs kept by the tabulation.
    pub feasible_pairs: usize,
    /// Wall time of the model tabulation, s.
    pub tabulate_s: f64,
    /// Wall time of the solve after the tabulation, s.
    pub solve_s: f64,
    /// One record per outer iteration.
    pub history: Vec<IterationRecord>,
}

/// The converged value function and policy on the grid.
#[derive(Debug, Clone)]
pub struct StochasticSolution<const NX: usize, const NU: usize> {
    /// `J(z, x)` at state `z * n_x + x` (`x` the flat grid index, dimension 0 fastest).
    pub value: Vec<f64>,
    /// Flat input index of the optimal input per state, [`NO_INPUT`] where none is feasible.
    pub policy: Vec<u32>,
    /// The input values of `policy` (NaN where none is feasible).
    pub policy_values: Vec<[f64; NU]>,
    /// Statistics.
    pub stats: StochasticStats,
    pub(super) space: StateSpace<NX>,
}

impl<const NX: usize, const NU: usize> StochasticSolution<NX, NU> {
    /// The grid of the controlled states.
    pub fn state_space(&self) -> &StateSpace<NX> {
        &self.space
    }

    /// `J(z, x)` interpolated at a continuous `x` (clamped into the box).
    pub fn value_at(&self, z: usize, x: &[f64; NX]) -> f64 {
        let n = self.space.len();
        self.space.interpolate(&self.value[z * n..(z + 1) * n], x)
    }
}
