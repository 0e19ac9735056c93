//! The options of a stochastic problem and the choice of algorithm and policy evaluation.

use crate::problem::Kernel;

/// Value given to a state where the model offers no feasible input, unless set otherwise.
pub const DEFAULT_NO_INPUT_COST: f64 = 1.0e6;

/// What happens to a next state outside the grid box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum OutsideBox {
    /// The input is infeasible there (as in the deterministic solver).
    #[default]
    Infeasible,
    /// The next state is projected onto the box (the cost-to-go is read at the nearest point of
    /// the box); a model that must not leave the box charges for it in its stage cost.
    Clamp,
}

/// How policy iteration evaluates a policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Evaluation {
    /// Solve `(I - gamma P_pi) J = g_pi` by BiCGSTAB to the tolerance (exact policy iteration);
    /// falls back to iterating where BiCGSTAB breaks down.
    Krylov,
    /// The same, preconditioned by the policy's operator aggregated over the exogenous states
    /// (a coarse system on the grid, solved exactly; `crate::aggregation`). The same tolerance
    /// on the same residual, in fewer operator applications where the grid state moves slowly.
    /// Grids of more than [`AGGREGATION_MAX_GRID_STATES`] states are solved as [`Self::Krylov`].
    AggregatedKrylov,
    /// Iterate `J <- g_pi + gamma P_pi J` to the tolerance (exact policy iteration).
    Iterate,
    /// This many sweeps of `J <- g_pi + gamma P_pi J` (modified policy iteration).
    Sweeps(usize),
}

/// Largest grid (states per exogenous state) whose aggregated system
/// [`Evaluation::AggregatedKrylov`] factorises densely (`n^3 / 3` operations per policy).
pub const AGGREGATION_MAX_GRID_STATES: usize = 1024;

/// The solution method.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Algorithm {
    /// Value iteration.
    ValueIteration,
    /// Policy iteration with the given policy evaluation.
    PolicyIteration(Evaluation),
    /// Inexact policy iteration (policy iteration is Newton's method on the Bellman equation;
    /// Puterman & Brumelle 1979, inexact Newton after Dembo, Eisenstat & Steihaug 1982): each
    /// evaluation ([`Evaluation::Krylov`], [`Evaluation::AggregatedKrylov`] or
    /// [`Evaluation::Iterate`]) stops once `|J - J_pi|` is below `forcing` times the error
    /// bound of the Bellman sweep before it, never asking for less than the exact evaluations'
    /// `tolerance / 2`. Early policies, which the next improvement replaces, are evaluated
    /// roughly; the solve stops by the same bound as every algorithm.
    InexactPolicyIteration {
        /// The policy evaluation.
        evaluation: Evaluation,
        /// Ratio of an evaluation's error target to the preceding error bound, in (0, 1).
        forcing: f64,
    },
}

impl Algorithm {
    /// Short name for reports.
    pub fn name(&self) -> String {
        match self {
            Self::ValueIteration => "value iteration".into(),
            Self::PolicyIteration(Evaluation::Sweeps(m)) => {
                format!("modified policy iteration ({m} sweeps)")
            }
            Self::PolicyIteration(e) => format!("policy iteration ({})", e.name()),
            Self::InexactPolicyIteration {
                evaluation,
                forcing,
            } => format!(
                "inexact policy iteration ({}, forcing {forcing})",
                evaluation.name()
            ),
        }
    }
}

impl Evaluation {
    /// Short name for reports.
    pub fn name(&self) -> String {
        match self {
            Self::Krylov => "BiCGSTAB".into(),
            Self::AggregatedKrylov => "BiCGSTAB, aggregation preconditioner".into(),
            Self::Iterate => "iterated".into(),
            Self::Sweeps(m) => format!("{m} sweeps"),
        }
    }
}

/// Options of a stochastic problem.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StochasticOptions {
    /// Discount factor gamma in (0, 1).
    pub discount: f64,
    /// Bound on the error of the value function at convergence (cost units, default 1e-6).
    pub tolerance: f64,
    /// Most outer iterations (Bellman sweeps of value iteration, improvements of policy
    /// iteration); default 100 000.
    pub max_iterations: usize,
    /// Most sweeps (operator applications) of one policy evaluation; default 100 000.
    pub max_evaluation_sweeps: usize,
    /// Next states outside the grid box.
    pub outside: OutsideBox,
    /// Value of a state without a feasible input (finite, default [`DEFAULT_NO_INPUT_COST`]).
    pub no_input_cost: f64,
    /// Kernel of the Bellman and policy sweeps (default [`Kernel::Fast`]: compiled for the CPU's
    /// vector unit, the same arithmetic).
    #[serde(default)]
    pub kernel: Kernel,
}

impl Default for StochasticOptions {
    fn default() -> Self {
        Self {
            discount: 0.95,
            tolerance: 1e-6,
            max_iterations: 100_000,
            max_evaluation_sweeps: 100_000,
            outside: OutsideBox::Infeasible,
            no_input_cost: DEFAULT_NO_INPUT_COST,
            kernel: Kernel::Fast,
        }
    }
}
