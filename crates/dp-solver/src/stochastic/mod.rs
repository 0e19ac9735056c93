//! Stochastic dynamic programming: discounted infinite-horizon problems whose exogenous input is
//! a finite Markov chain (thesis 5.2.2, eq. 5.1).
//!
//! The state is a pair `(z, x)`: `z` indexes the states of a finite Markov chain that the
//! controller cannot influence (the exogenous process, e.g. a driver's power demand and the
//! vehicle speed), and `x` lies in the box of an `NX`-dimensional grid ([`StateSpace`], e.g. the
//! SOC) and moves deterministically, `x' = f(z, x, u)`, with a stage cost `g(z, x, u)`. The
//! exogenous state moves to `z'` with probability `P(z' | z)` independently of `u`. The problem is
//!
//! `J*(z, x) = min_u [ g(z, x, u) + gamma * sum_z' P(z' | z) J*(z', f(z, x, u)) ]`,
//!
//! the Bellman equation of `J_pi(z0, x0) = E sum_k gamma^k g(z_k, x_k, pi(z_k, x_k))` minimised
//! over stationary policies `pi`. `J` lives on the grid; off-grid next states read it by the same
//! multilinear interpolation as the deterministic solver (a cell layout per exogenous state).
//!
//! Because the next exogenous state does not depend on the input, the expectation is taken once
//! per exogenous state and sweep: `W_z(y) = sum_z' P(z' | z) J(z', y)` on the grid, then every
//! input reads `W_z` at its own next state. Evaluating the model is the expensive part and does
//! not change between sweeps, so [`StochasticProblem::tabulate`] evaluates it once and keeps, per
//! state, the feasible inputs with their stage cost and the location of their next state.
//!
//! The model is the deterministic solver's [`Model`] trait with the stage index `k` standing for
//! the exogenous state `z`: `prepare(z, inputs)` is called once per exogenous state and
//! `eval_row(stage, z, u, row, out)` once per input and row of the grid. `INFINITY` marks an
//! infeasible pair, as before.
//!
//! Algorithms ([`Algorithm`]):
//!
//! - **value iteration**: `J <- T J`;
//! - **policy iteration**: the greedy policy of `J`, then `J <- J_pi`, the solution of the linear
//!   system `(I - gamma P_pi) J = g_pi`, by BiCGSTAB (matrix-free, warm-started) or by iterating
//!   `J <- g_pi + gamma P_pi J` to the tolerance; stops when the policy no longer changes;
//! - **modified policy iteration**: the same with a fixed number of evaluation sweeps;
//! - **inexact policy iteration**: each evaluation only to a fraction (the forcing) of the error
//!   bound of the Bellman sweep before it, by BiCGSTAB, iterating, or BiCGSTAB preconditioned by
//!   the operator aggregated over the exogenous states (`crate::aggregation`): the slow modes of
//!   `I - gamma P_pi`, the constant and the slowly moving grid state, solved exactly on the grid.
//!
//! Every algorithm stops when the value error bound after the MacQueen-Porteus correction is below
//! the tolerance: for `D = T J - J`, `J* ` lies between `T J + gamma/(1-gamma) min D` and
//! `T J + gamma/(1-gamma) max D` (Puterman, Markov Decision Processes, 1994, sec. 6.6.3), so the
//! midpoint is within `gamma/(1-gamma) span(D)/2` of `J*`. The span contracts faster than the
//! sup norm when the chain mixes, because the slowest mode of `gamma P`, the constant, drops out.
//!
//! ```
//! use dp_solver::stochastic::{Algorithm, Evaluation, MarkovChain, StochasticProblem};
//! use dp_solver::{Grid, InputRef, InputSet, Model, Row, RowOut};
//!
//! /// A store: stock x in [0, 4], demand z in {0, 1} (a Markov chain), order u in {0, 1, 2}.
//! struct Store;
//! impl Model<1, 1> for Store {
//!     type Stage = ();
//!     fn prepare(&self, _z: usize, _u: &InputSet<1>) {}
//!     fn eval_row(&self, _: &(), z: usize, u: InputRef<'_, 1>, row: Row<'_, 1>, out: &mut RowOut<'_, 1>) {
//!         for (i, &x) in row.x0.iter().enumerate() {
//!             let next = x + u.value[0] - z as f64;
//!             out.next[0][i] = next;
//!             // ordering costs 1 per unit, holding 0.1; running out is infeasible
//!             out.cost[i] = if next < 0.0 { f64::INFINITY } else { u.value[0] + 0.1 * next };
//!         }
//!     }
//! }
//! let chain = MarkovChain::from_rows(vec![vec![(0, 0.5), (1, 0.5)], vec![(0, 0.3), (1, 0.7)]])?;
//! let problem = StochasticProblem::<1, 1>::builder()
//!     .state_grids([Grid::new(0.0, 4.0, 5)?])
//!     .input_grids([Grid::new(0.0, 2.0, 3)?])
//!     .chain(chain)
//!     .discount(0.9)
//!     .build()?;
//! let table = problem.tabulate(&Store)?;
//! let vi = table.solve(Algorithm::ValueIteration);
//! let pi = table.solve(Algorithm::PolicyIteration(Evaluation::Krylov));
//! let inexact = table.solve(Algorithm::InexactPolicyIteration {
//!     evaluation: Evaluation::AggregatedKrylov,
//!     forcing: 0.1,
//! });
//! assert!(vi.stats.converged && pi.stats.converged && inexact.stats.converged);
//! assert!(pi.stats.outer_iterations < vi.stats.outer_iterations);
//! assert_eq!(inexact.policy, pi.policy);
//! for s in 0..vi.value.len() {
//!     assert!((vi.value[s] - pi.value[s]).abs() < 1e-5);
//!     assert!((inexact.value[s] - pi.value[s]).abs() < 1e-5);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! [`StateSpace`]: crate::StateSpace
//! [`Model`]: crate::Model

// The parts, each using only those before it: the errors, the chain, the options, the problem
// and its builder, the model's tabulation, the solution types, the Bellman and policy sweeps,
// BiCGSTAB, the policy evaluations of policy iteration, and the outer iteration of every
// algorithm (`solve`).
mod error;
mod markov;
mod options;

mod builder;
mod tabulate;

mod solution;
mod sweep;

mod bicgstab;
mod policy_iteration;

mod solve;

pub use builder::{StochasticProblem, StochasticProblemBuilder};
pub use error::StochasticError;
pub use markov::{MarkovChain, ROW_SUM_TOLERANCE};
pub use options::{
    AGGREGATION_MAX_GRID_STATES, Algorithm, DEFAULT_NO_INPUT_COST, Evaluation, OutsideBox,
    StochasticOptions,
};
pub use solution::{IterationRecord, NO_INPUT, StochasticSolution, StochasticStats};
pub use tabulate::Tabulated;
