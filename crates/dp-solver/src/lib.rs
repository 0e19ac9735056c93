//! Generic deterministic finite-horizon dynamic programming in the manner of dpm
//! (Sundström & Guzzella, "A generic dynamic programming Matlab function", IEEE CCA 2009).
//!
//! The solver knows nothing about vehicles. A problem has `NX` states and `NU` inputs on uniform
//! grids, `N` stages, an initial state and a final-state window. The backward recursion
//!
//! `J_k(x_i) = min_u [ h_k(x_i, u) + J_{k+1}(f_k(x_i, u)) ]`
//!
//! runs on the state grid with multilinear interpolation of `J_{k+1}`; next states outside the grid
//! box and pairs the model marks infeasible (`cost = INFINITY`) are excluded; infeasible states
//! carry a finite penalty (dpm's `MyInf`), never NaN. Three ways to treat the edge of the feasible
//! region ([`BoundaryMethod`]):
//!
//! - `None`: penalty only (`J_N` = penalty outside the window).
//! - `Line` (one state): boundary lines of the feasible region, computed backward from the final
//!   window and refined by secant/bisection on single-state evaluations; the cost-to-go between a
//!   line and the nearest feasible grid point is interpolated from the line value.
//! - `LevelSet` (any number of states): the level-set function of the reachable set
//!   (Sundström, Ambühl & Guzzella 2010) selects inputs that keep the final window reachable, so
//!   `J` stays free of penalty interpolation.
//!
//! The forward pass starts from the initial state and, at each stage, re-evaluates all inputs at
//! the actual continuous state (default) or interpolates the stored input map ([`ForwardMode`]).
//!
//! Beside it, [`stochastic`] solves discounted infinite-horizon problems whose exogenous input is
//! a finite Markov chain (value iteration, policy iteration, modified policy iteration) on the
//! same grids, interpolation and [`Model`] trait.
//!
//! ```
//! use dp_solver::{BoundaryMethod, Grid, InputRef, InputSet, Model, Problem, Row, RowOut, Window};
//!
//! /// Integrator x' = x + u with cost |u| + 0.1: reach [4, 5] from 2 in 5 steps.
//! struct Integrator;
//! impl Model<1, 1> for Integrator {
//!     type Stage = ();
//!     fn prepare(&self, _k: usize, _inputs: &InputSet<1>) {}
//!     fn eval_row(&self, _: &(), _k: usize, u: InputRef<'_, 1>, row: Row<'_, 1>, out: &mut RowOut<'_, 1>) {
//!         for (i, x) in row.x0.iter().enumerate() {
//!             out.next[0][i] = x + u.value[0];
//!             out.cost[i] = u.value[0].abs() + 0.1;
//!         }
//!     }
//! }
//!
//! let problem = Problem::<1, 1>::builder()
//!     .state_grids([Grid::new(0.0, 10.0, 11)?])
//!     .input_grids([Grid::new(-1.0, 1.0, 3)?])
//!     .stages(5)
//!     .initial_state([2.0])
//!     .final_window([Window::new(4.0, 5.0)])
//!     .boundary(BoundaryMethod::LevelSet)
//!     .build()?;
//! let solution = problem.solve(&Integrator)?;
//! assert!((solution.cost - 2.5).abs() < 1e-12); // two unit steps + 5 x 0.1
//! assert_eq!(solution.states.len(), 6);
//! assert!(solution.final_state_in_window);
//! # Ok::<(), dp_solver::DpError>(())
//! ```

#![warn(missing_docs)]

mod aggregation;
mod error;
mod grid;
mod input;
mod interp;
mod memory;
mod model;
mod problem;
pub mod roofline;
mod simd;
mod solution;
mod solver;
pub mod stochastic;

pub use error::DpError;
pub use grid::{Grid, StateSpace};
pub use input::{InputRef, InputSet};
pub use model::{Model, PointModel, Row, RowOut};
pub use problem::{
    BoundaryMethod, ForwardMode, Kernel, MAX_STATES, Options, Problem, ProblemBuilder, Window,
};
pub use simd::Isa;
pub use solution::{BoundaryLines, Solution, SolveStats, ValueMaps};
pub use stochastic::{
    Algorithm, Evaluation, MarkovChain, OutsideBox, StochasticError, StochasticOptions,
    StochasticProblem, StochasticSolution, StochasticStats,
};

impl<const NX: usize, const NU: usize> Problem<NX, NU> {
    /// Runs the backward recursion and the forward pass from the initial state.
    ///
    /// Errors: [`DpError::Infeasible`] when no feasible path from the initial state reaches the
    /// final window, [`DpError::ModelNaN`] when the model returns NaN.
    pub fn solve<M: Model<NX, NU>>(&self, model: &M) -> Result<Solution<NX, NU>, DpError> {
        solver::solve(self, model)
    }
}
