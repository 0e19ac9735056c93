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
//! use hev_dp::stochastic::{Algorithm, Evaluation, MarkovChain, StochasticProblem};
//! use hev_dp::{Grid, InputRef, InputSet, Model, Row, RowOut};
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

use std::sync::OnceLock;
use std::time::Instant;

use rayon::prelude::*;

use crate::aggregation::{self, CoarseCorrection};
use crate::error::DpError;
use crate::grid::{Grid, StateSpace};
use crate::input::InputSet;
use crate::interp::{CellGeometry, Location, cell_value};
use crate::model::{Model, Row, RowBuffers};
use crate::problem::{Kernel, MAX_STATES};
use crate::simd::{self, Isa, Task};

/// Tolerance on the sum of a transition row.
pub const ROW_SUM_TOLERANCE: f64 = 1e-9;

/// Value given to a state where the model offers no feasible input, unless set otherwise.
pub const DEFAULT_NO_INPUT_COST: f64 = 1.0e6;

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

/// A finite Markov chain: a row-stochastic sparse matrix `P(j | i)` (compressed rows).
///
/// ```
/// use hev_dp::stochastic::MarkovChain;
/// let chain = MarkovChain::from_rows(vec![vec![(0, 0.25), (1, 0.75)], vec![(1, 1.0)]]).unwrap();
/// assert_eq!(chain.len(), 2);
/// assert_eq!(chain.row(0).1, &[0.25, 0.75]);
/// assert!(MarkovChain::from_rows(vec![vec![(0, 0.5)]]).is_err()); // sums to 0.5
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MarkovChain {
    start: Vec<usize>,
    next: Vec<u32>,
    prob: Vec<f64>,
}

impl MarkovChain {
    /// Builds the chain from one list of `(next state, probability)` per state. Repeated next
    /// states are merged and zero probabilities dropped; every row must sum to 1 within
    /// [`ROW_SUM_TOLERANCE`].
    pub fn from_rows(rows: Vec<Vec<(usize, f64)>>) -> Result<Self, StochasticError> {
        let n = rows.len();
        if n == 0 {
            return Err(StochasticError::InvalidOption(
                "a Markov chain needs at least one state".into(),
            ));
        }
        if n > u32::MAX as usize {
            return Err(StochasticError::InvalidOption(
                "too many Markov states".into(),
            ));
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut next = Vec::new();
        let mut prob = Vec::new();
        start.push(0);
        for (i, mut row) in rows.into_iter().enumerate() {
            let bad = |reason: String| StochasticError::InvalidRow { row: i, reason };
            row.sort_by_key(|&(j, _)| j);
            let mut sum = 0.0;
            let mut last: Option<usize> = None;
            for (j, p) in row {
                if j >= n {
                    return Err(bad(format!("next state {j} is not below {n}")));
                }
                if !p.is_finite() || p < 0.0 {
                    return Err(bad(format!(
                        "probability {p} of next state {j} is not a finite non-negative number"
                    )));
                }
                sum += p;
                if p == 0.0 {
                    continue;
                }
                if last == Some(j) {
                    *prob.last_mut().expect("a merged entry exists") += p;
                } else {
                    next.push(j as u32);
                    prob.push(p);
                    last = Some(j);
                }
            }
            if (sum - 1.0).abs() > ROW_SUM_TOLERANCE {
                return Err(bad(format!("probabilities sum to {sum}, not 1")));
            }
            start.push(next.len());
        }
        Ok(Self { start, next, prob })
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }

    /// Always false: a chain has at least one state.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Number of non-zero transition probabilities.
    pub fn nonzeros(&self) -> usize {
        self.prob.len()
    }

    /// Row `i`: the next states and their probabilities.
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let (a, b) = (self.start[i], self.start[i + 1]);
        (&self.next[a..b], &self.prob[a..b])
    }
}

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

/// A validated discounted infinite-horizon problem with `NX` grid states, `NU` inputs and a
/// Markov chain of exogenous states.
#[derive(Debug, Clone)]
pub struct StochasticProblem<const NX: usize, const NU: usize> {
    space: StateSpace<NX>,
    inputs: InputSet<NU>,
    chain: MarkovChain,
    options: StochasticOptions,
}

/// Builder of a [`StochasticProblem`].
#[derive(Debug, Clone, Default)]
pub struct StochasticProblemBuilder<const NX: usize, const NU: usize> {
    state_grids: Option<[Grid; NX]>,
    inputs: Option<InputSet<NU>>,
    chain: Option<MarkovChain>,
    options: StochasticOptions,
}

impl<const NX: usize, const NU: usize> StochasticProblemBuilder<NX, NU> {
    /// Grids of the controlled states.
    pub fn state_grids(mut self, grids: [Grid; NX]) -> Self {
        self.state_grids = Some(grids);
        self
    }
    /// Input grids (their Cartesian product is the input set).
    pub fn input_grids(mut self, grids: [Grid; NU]) -> Self {
        self.inputs = Some(InputSet::from_grids(&grids));
        self
    }
    /// An explicit input set instead of grids.
    pub fn input_set(mut self, inputs: InputSet<NU>) -> Self {
        self.inputs = Some(inputs);
        self
    }
    /// The exogenous Markov chain.
    pub fn chain(mut self, chain: MarkovChain) -> Self {
        self.chain = Some(chain);
        self
    }
    /// Discount factor in (0, 1).
    pub fn discount(mut self, gamma: f64) -> Self {
        self.options.discount = gamma;
        self
    }
    /// Error bound at convergence.
    pub fn tolerance(mut self, tolerance: f64) -> Self {
        self.options.tolerance = tolerance;
        self
    }
    /// Most outer iterations.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.options.max_iterations = n;
        self
    }
    /// Next states outside the grid box.
    pub fn outside(mut self, outside: OutsideBox) -> Self {
        self.options.outside = outside;
        self
    }
    /// Kernel of the sweeps.
    pub fn kernel(mut self, kernel: Kernel) -> Self {
        self.options.kernel = kernel;
        self
    }

    /// All options at once.
    pub fn options(mut self, options: StochasticOptions) -> Self {
        self.options = options;
        self
    }
    /// Validates and builds.
    pub fn build(self) -> Result<StochasticProblem<NX, NU>, StochasticError> {
        if NX == 0 || NU == 0 {
            return Err(StochasticError::InvalidOption(
                "a problem needs at least one state and one input".into(),
            ));
        }
        if NX > MAX_STATES {
            return Err(DpError::TooManyStates {
                states: NX,
                max: MAX_STATES,
            }
            .into());
        }
        let grids = self.state_grids.ok_or(DpError::Missing("state_grids"))?;
        let inputs = self.inputs.ok_or(DpError::Missing("input_grids"))?;
        let chain = self.chain.ok_or(DpError::Missing("chain"))?;
        let o = &self.options;
        let bad = |s: &str| Err(StochasticError::InvalidOption(s.to_string()));
        if !(o.discount > 0.0 && o.discount < 1.0) {
            return bad("the discount factor must lie in (0, 1)");
        }
        if !(o.tolerance.is_finite() && o.tolerance > 0.0) {
            return bad("the tolerance must be positive and finite");
        }
        if o.max_iterations == 0 || o.max_evaluation_sweeps == 0 {
            return bad("the iteration limits must be at least 1");
        }
        if !o.no_input_cost.is_finite() {
            return bad("the cost of a state without a feasible input must be finite");
        }
        if inputs.len() > u32::MAX as usize {
            return bad("too many input combinations");
        }
        Ok(StochasticProblem {
            space: StateSpace::new(grids),
            inputs,
            chain,
            options: self.options,
        })
    }
}

impl<const NX: usize, const NU: usize> StochasticProblem<NX, NU> {
    /// Starts a builder.
    pub fn builder() -> StochasticProblemBuilder<NX, NU> {
        StochasticProblemBuilder {
            state_grids: None,
            inputs: None,
            chain: None,
            options: StochasticOptions::default(),
        }
    }

    /// The grid of the controlled states.
    pub fn state_space(&self) -> &StateSpace<NX> {
        &self.space
    }

    /// The input set.
    pub fn inputs(&self) -> &InputSet<NU> {
        &self.inputs
    }

    /// The exogenous chain.
    pub fn chain(&self) -> &MarkovChain {
        &self.chain
    }

    /// The options.
    pub fn options(&self) -> &StochasticOptions {
        &self.options
    }

    /// Evaluates the model once for every exogenous state, grid state and input, and keeps the
    /// feasible pairs. Errors: [`DpError::ModelNaN`] when the model returns NaN.
    pub fn tabulate<M: Model<NX, NU>>(
        &self,
        model: &M,
    ) -> Result<Tabulated<'_, NX, NU>, StochasticError> {
        let started = Instant::now();
        let geometry = CellGeometry::new(&self.space);
        let n0 = self.space.grids()[0].len();
        let rows = self.space.rows();
        let nu = self.inputs.len();
        let x0: Vec<f64> = self.space.grids()[0].values();
        let outside = self.options.outside;
        let blocks: Vec<Block<NX>> = (0..self.chain.len())
            .into_par_iter()
            .map_init(
                || RowBuffers::<NX>::new(nu * n0),
                |buf, z| -> Result<Block<NX>, DpError> {
                    let stage = model.prepare(z, &self.inputs);
                    let mut block = Block::with_states(self.space.len());
                    for r in 0..rows {
                        let rest = self.space.row_rest(r);
                        for u in self.inputs.iter() {
                            let range = u.flat * n0..(u.flat + 1) * n0;
                            let mut out = buf.out(range);
                            model.eval_row(&stage, z, u, Row { x0: &x0, rest }, &mut out);
                        }
                        for i in 0..n0 {
                            for u in 0..nu {
                                let e = u * n0 + i;
                                let cost = buf.cost[e];
                                let input = || self.inputs.value(u).to_vec();
                                if cost.is_nan() {
                                    return Err(DpError::ModelNaN {
                                        stage: z,
                                        input_flat: u,
                                        input: input(),
                                        quantity: "stage cost",
                                    });
                                }
                                if cost == f64::INFINITY {
                                    continue;
                                }
                                let y: [f64; NX] = std::array::from_fn(|d| buf.next[d][e]);
                                if y.iter().any(|v| v.is_nan()) {
                                    return Err(DpError::ModelNaN {
                                        stage: z,
                                        input_flat: u,
                                        input: input(),
                                        quantity: "next state",
                                    });
                                }
                                let location = match outside {
                                    OutsideBox::Infeasible => {
                                        let (at, inside, _) = geometry.locate(&y);
                                        if !inside {
                                            continue;
                                        }
                                        at
                                    }
                                    OutsideBox::Clamp => geometry.locate_clamped(&y).0,
                                };
                                block.push(u as u32, cost, location);
                            }
                            block.close_state();
                        }
                    }
                    Ok(block)
                },
            )
            .collect::<Result<_, _>>()?;
        let n_states = self.chain.len() * self.space.len();
        let entries: usize = blocks.iter().map(|b| b.cost.len()).sum();
        let mut t = Tabulated {
            problem: self,
            geometry,
            start: Vec::with_capacity(n_states + 1),
            input: Vec::with_capacity(entries),
            cost: Vec::with_capacity(entries),
            location: Vec::with_capacity(entries),
            tabulate_s: 0.0,
            exogenous_weights: OnceLock::new(),
        };
        t.start.push(0);
        for b in blocks {
            let base = t.cost.len();
            t.start.extend(b.ends.iter().map(|&e| base + e));
            t.input.extend(b.input);
            t.cost.extend(b.cost);
            t.location.extend(b.location);
        }
        t.tabulate_s = started.elapsed().as_secs_f64();
        Ok(t)
    }

    /// Tabulates the model and solves.
    pub fn solve<M: Model<NX, NU>>(
        &self,
        model: &M,
        algorithm: Algorithm,
    ) -> Result<StochasticSolution<NX, NU>, StochasticError> {
        Ok(self.tabulate(model)?.solve(algorithm))
    }
}

/// The feasible pairs of one exogenous state.
struct Block<const NX: usize> {
    ends: Vec<usize>,
    input: Vec<u32>,
    cost: Vec<f64>,
    location: Vec<Location<NX>>,
}

impl<const NX: usize> Block<NX> {
    fn with_states(n: usize) -> Self {
        Self {
            ends: Vec::with_capacity(n),
            input: Vec::new(),
            cost: Vec::new(),
            location: Vec::new(),
        }
    }
    fn push(&mut self, input: u32, cost: f64, location: Location<NX>) {
        self.input.push(input);
        self.cost.push(cost);
        self.location.push(location);
    }
    fn close_state(&mut self) {
        self.ends.push(self.cost.len());
    }
}

/// A problem with its model tabulated: the feasible inputs of every state with their stage cost
/// and next-state location. Solve it with any [`Algorithm`], as often as wanted.
pub struct Tabulated<'a, const NX: usize, const NU: usize> {
    problem: &'a StochasticProblem<NX, NU>,
    geometry: CellGeometry<NX>,
    /// Entries of state `s` are `start[s]..start[s + 1]`; state `s = z * n_x + x`.
    start: Vec<usize>,
    input: Vec<u32>,
    cost: Vec<f64>,
    location: Vec<Location<NX>>,
    tabulate_s: f64,
    /// Stationary distribution of the exogenous chain, for the aggregation (on first use).
    exogenous_weights: OnceLock<Vec<f64>>,
}

/// Chunk length of the reproducible dot products.
const DOT_CHUNK: usize = 4096;

/// Marks a state without a feasible input in a policy.
pub const NO_INPUT: u32 = u32::MAX;

/// Largest grid (states per exogenous state) whose aggregated system
/// [`Evaluation::AggregatedKrylov`] factorises densely (`n^3 / 3` operations per policy).
pub const AGGREGATION_MAX_GRID_STATES: usize = 1024;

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
    space: StateSpace<NX>,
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

/// What one exogenous state's sweep computes.
enum SweepKind<'t, 's, const NX: usize> {
    /// A Bellman sweep ([`Tabulated::bellman`]): the greedy choices, kept unless another is
    /// better by more than `keep_margin`.
    Bellman {
        choice_z: &'s mut [u32],
        keep_margin: f64,
    },
    /// An application of `policy` ([`Tabulated::apply_policy`]), the stage cost weighted by `c`.
    Policy { policy: &'t Policy<'t, NX>, c: f64 },
}

/// One exogenous state's sweep as a [`Task`] (compiled for the fast kernel's ISA).
struct Sweep<'t, 'a, 's, const NX: usize, const NU: usize> {
    table: &'t Tabulated<'a, NX, NU>,
    z: usize,
    j: &'t [f64],
    out_z: &'s mut [f64],
    kind: SweepKind<'t, 's, NX>,
    scratch: &'s mut Scratch,
}

impl<const NX: usize, const NU: usize> Task for Sweep<'_, '_, '_, NX, NU> {
    type Output = SweepStats;
    #[inline(always)]
    fn run(self) -> SweepStats {
        let Self {
            table,
            z,
            j,
            out_z,
            kind,
            scratch,
        } = self;
        table.expectation(z, j, scratch);
        let at = (z, j, &scratch.cells[..]);
        match kind {
            SweepKind::Bellman {
                choice_z,
                keep_margin,
            } => table.bellman_z(at, out_z, choice_z, keep_margin),
            SweepKind::Policy { policy, c } => table.apply_policy_z(at, out_z, policy, c),
        }
    }
}

/// A policy with the stage cost and next-state location of its entry gathered per state: an
/// evaluation applies the policy tens of times, and reading the table's entries in state order
/// instead of at the chosen entries (several cache lines apart) is much of a sweep's time.
struct Policy<'c, const NX: usize> {
    /// The chosen entry per state, [`NO_INPUT`] for none.
    choice: &'c [u32],
    /// Its stage cost (0 where none).
    cost: Vec<f64>,
    /// Its next-state location (cell 0 where none).
    location: Vec<Location<NX>>,
}

/// Scratch of one worker: the expectation `W_z` per grid state and its cell layout.
struct Scratch {
    w: Vec<f64>,
    cells: Vec<f64>,
}

/// Result of one parallel sweep over the states.
#[derive(Debug, Clone, Copy)]
struct SweepStats {
    min: f64,
    max: f64,
    sup: f64,
    changed: usize,
}

impl SweepStats {
    const EMPTY: Self = Self {
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
        sup: 0.0,
        changed: 0,
    };
    fn add(&mut self, d: f64) {
        self.min = self.min.min(d);
        self.max = self.max.max(d);
        self.sup = self.sup.max(d.abs());
    }
    fn merge(a: Self, b: Self) -> Self {
        Self {
            min: a.min.min(b.min),
            max: a.max.max(b.max),
            sup: a.sup.max(b.sup),
            changed: a.changed + b.changed,
        }
    }
    fn span(&self) -> f64 {
        if self.max >= self.min {
            self.max - self.min
        } else {
            0.0
        }
    }
}

impl<const NX: usize, const NU: usize> Tabulated<'_, NX, NU> {
    /// Number of grid states per exogenous state.
    fn nx(&self) -> usize {
        self.problem.space.len()
    }

    /// Feasible state-input pairs.
    pub fn feasible_pairs(&self) -> usize {
        self.cost.len()
    }

    /// States without a feasible input.
    pub fn states_without_input(&self) -> usize {
        self.start.windows(2).filter(|w| w[0] == w[1]).count()
    }

    /// Wall time of the tabulation, s.
    pub fn tabulate_s(&self) -> f64 {
        self.tabulate_s
    }

    /// `W_z` of `j` for exogenous state `z` in `scratch.w`, and its cell layout.
    #[inline(always)]
    fn expectation(&self, z: usize, j: &[f64], scratch: &mut Scratch) {
        let n = self.nx();
        let w = &mut scratch.w;
        w.fill(0.0);
        let (next, prob) = self.problem.chain.row(z);
        for (&zn, &p) in next.iter().zip(prob) {
            let src = &j[zn as usize * n..(zn as usize + 1) * n];
            for (wi, &ji) in w.iter_mut().zip(src) {
                *wi += p * ji;
            }
        }
        self.geometry.fill(w, &mut scratch.cells);
    }

    fn scratch(&self) -> Scratch {
        Scratch {
            w: vec![0.0; self.nx()],
            cells: Vec::with_capacity(self.geometry.field_len()),
        }
    }

    /// The sweep `kind` of exogenous state `z` with the table's kernel.
    fn sweep<'t, 's>(
        &'t self,
        z: usize,
        j: &'t [f64],
        out_z: &'s mut [f64],
        kind: SweepKind<'t, 's, NX>,
        scratch: &'s mut Scratch,
    ) -> SweepStats {
        let sweep = Sweep {
            table: self,
            z,
            j,
            out_z,
            kind,
            scratch,
        };
        match self.isa() {
            Some(isa) => simd::run(isa, sweep),
            None => sweep.run(),
        }
    }

    /// One Bellman sweep: `out = T j`, `choice` the greedy entry per state (an entry keeps its
    /// current choice unless another is better by more than `keep_margin`). Returns the
    /// statistics of `out - j` and the number of changed choices.
    fn bellman(
        &self,
        j: &[f64],
        out: &mut [f64],
        choice: &mut [u32],
        keep_margin: f64,
    ) -> SweepStats {
        let n = self.nx();
        out.par_chunks_mut(n)
            .zip(choice.par_chunks_mut(n))
            .enumerate()
            .map_init(
                || self.scratch(),
                |scratch, (z, (out_z, choice_z))| {
                    let kind = SweepKind::Bellman {
                        choice_z,
                        keep_margin,
                    };
                    self.sweep(z, j, out_z, kind, scratch)
                },
            )
            .reduce(|| SweepStats::EMPTY, SweepStats::merge)
    }

    /// `out = c * g_pi + gamma P_pi j` for the policy `choice` (`c` 1 or 0); a state without an
    /// input is absorbing with stage cost `(1 - gamma) no_input_cost`. Returns the statistics of
    /// `out - j`.
    fn apply_policy(&self, j: &[f64], out: &mut [f64], policy: &Policy<NX>, c: f64) -> SweepStats {
        let n = self.nx();
        out.par_chunks_mut(n)
            .enumerate()
            .map_init(
                || self.scratch(),
                |scratch, (z, out_z)| {
                    self.sweep(z, j, out_z, SweepKind::Policy { policy, c }, scratch)
                },
            )
            .reduce(|| SweepStats::EMPTY, SweepStats::merge)
    }

    /// What every sweep of one exogenous state uses: the states per exogenous state, the
    /// discount and the value of a state without an input.
    #[inline(always)]
    fn sweep_constants(&self) -> (usize, f64, f64) {
        let options = &self.problem.options;
        (self.nx(), options.discount, options.no_input_cost)
    }

    /// The Bellman sweep of exogenous state `z` (see [`Tabulated::bellman`]), with `cells` the
    /// expectation of `j` ([`Tabulated::expectation`]).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn bellman_z(
        &self,
        (z, j, cells): (usize, &[f64], &[f64]),
        out_z: &mut [f64],
        choice_z: &mut [u32],
        keep_margin: f64,
    ) -> SweepStats {
        let (n, gamma, no_input) = self.sweep_constants();
        let mut st = SweepStats::EMPTY;
        for x in 0..n {
            let s = z * n + x;
            let (a, b) = (self.start[s], self.start[s + 1]);
            let mut best = f64::INFINITY;
            let mut arg = NO_INPUT;
            for e in a..b {
                let q = self.cost[e] + gamma * cell_value(cells, &self.location[e]);
                if q < best {
                    best = q;
                    arg = e as u32;
                }
            }
            let old = choice_z[x];
            if old != NO_INPUT && arg != NO_INPUT && old != arg {
                let e = old as usize;
                let q_old = self.cost[e] + gamma * cell_value(cells, &self.location[e]);
                if q_old <= best + keep_margin {
                    best = q_old;
                    arg = old;
                }
            }
            if arg != old {
                st.changed += 1;
            }
            choice_z[x] = arg;
            // A state without an input is absorbing at the cost that makes its
            // value `no_input`, so every row of the operator stays stochastic.
            let v = if arg == NO_INPUT {
                (1.0 - gamma) * no_input + gamma * j[s]
            } else {
                best
            };
            st.add(v - j[s]);
            out_z[x] = v;
        }
        st
    }

    /// The policy sweep of exogenous state `z` (see [`Tabulated::apply_policy`]), with `cells`
    /// the expectation of `j`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn apply_policy_z(
        &self,
        (z, j, cells): (usize, &[f64], &[f64]),
        out_z: &mut [f64],
        policy: &Policy<NX>,
        c: f64,
    ) -> SweepStats {
        let (n, gamma, no_input) = self.sweep_constants();
        let mut st = SweepStats::EMPTY;
        for (x, slot) in out_z.iter_mut().enumerate() {
            let s = z * n + x;
            let v = match policy.choice[s] {
                NO_INPUT => c * (1.0 - gamma) * no_input + gamma * j[s],
                _ => c * policy.cost[s] + gamma * cell_value(cells, &policy.location[s]),
            };
            st.add(v - j[s]);
            *slot = v;
        }
        st
    }

    /// The fast kernel's instruction set, `None` for the reference kernel.
    fn isa(&self) -> Option<Isa> {
        (self.problem.options.kernel == Kernel::Fast).then(Isa::detect)
    }

    /// Error bound of the MacQueen-Porteus correction for a sweep's statistics.
    fn bound(&self, st: &SweepStats) -> f64 {
        let g = self.problem.options.discount;
        g / (1.0 - g) * 0.5 * st.span()
    }

    /// The midpoint correction `gamma/(1-gamma) (min + max)/2`.
    fn shift(&self, st: &SweepStats) -> f64 {
        let g = self.problem.options.discount;
        if st.max >= st.min {
            g / (1.0 - g) * 0.5 * (st.min + st.max)
        } else {
            0.0
        }
    }

    /// Evaluates policy `choice` starting from `j`; returns the operator applications used and
    /// whether the tolerance was reached.
    fn evaluate(
        &self,
        evaluation: Evaluation,
        choice: &[u32],
        j: &mut Vec<f64>,
        error_target: f64,
    ) -> (usize, bool) {
        let o = &self.problem.options;
        let policy = &self.gather(choice);
        match evaluation {
            Evaluation::Sweeps(m) => {
                let mut tmp = vec![0.0; j.len()];
                for _ in 0..m {
                    self.apply_policy(j, &mut tmp, policy, 1.0);
                    std::mem::swap(j, &mut tmp);
                }
                (m, true)
            }
            Evaluation::Iterate => {
                self.evaluate_iterating(policy, j, o.max_evaluation_sweeps, error_target)
            }
            Evaluation::Krylov => self.evaluate_krylov(policy, j, None, error_target),
            Evaluation::AggregatedKrylov => {
                let coarse = self.coarse_correction(policy);
                self.evaluate_krylov(policy, j, coarse.as_ref(), error_target)
            }
        }
    }

    /// BiCGSTAB, then plain iteration from its best iterate if it broke down.
    fn evaluate_krylov(
        &self,
        policy: &Policy<NX>,
        j: &mut Vec<f64>,
        coarse: Option<&CoarseCorrection<'_>>,
        error_target: f64,
    ) -> (usize, bool) {
        let o = &self.problem.options;
        match self.evaluate_bicgstab(policy, j, coarse, error_target) {
            (sweeps, true) => (sweeps, true),
            (sweeps, false) => {
                let (more, ok) = self.evaluate_iterating(
                    policy,
                    j,
                    o.max_evaluation_sweeps.saturating_sub(sweeps).max(1),
                    error_target,
                );
                (sweeps + more, ok)
            }
        }
    }

    /// `choice` with its entries' stage costs and locations gathered per state.
    fn gather<'c>(&self, choice: &'c [u32]) -> Policy<'c, NX> {
        let entry = |s: usize| match choice[s] {
            NO_INPUT => None,
            e => Some(e as usize),
        };
        let cost = (0..choice.len())
            .into_par_iter()
            .map(|s| entry(s).map_or(0.0, |e| self.cost[e]))
            .collect();
        let location = (0..choice.len())
            .into_par_iter()
            .map(|s| {
                entry(s).map_or(
                    Location {
                        cell: 0,
                        weight: [0.0; NX],
                    },
                    |e| self.location[e],
                )
            })
            .collect();
        Policy {
            choice,
            cost,
            location,
        }
    }

    /// The stationary weights of the exogenous states (computed once per table).
    fn exogenous_weights(&self) -> &[f64] {
        self.exogenous_weights.get_or_init(|| {
            let chain = &self.problem.chain;
            aggregation::stationary_distribution(chain.len(), |i| chain.row(i), 1e-3, 10_000)
        })
    }

    /// The policy's aggregated coarse correction, `None` where the grid is too large for it
    /// or its coarse system is singular.
    fn coarse_correction(&self, policy: &Policy<NX>) -> Option<CoarseCorrection<'_>> {
        let n = self.nx();
        if n > AGGREGATION_MAX_GRID_STATES {
            return None;
        }
        let weights = self.exogenous_weights();
        let mut p = vec![0.0; n * n];
        for (z, &w) in weights.iter().enumerate() {
            for x in 0..n {
                let row = &mut p[x * n..(x + 1) * n];
                let s = z * n + x;
                match policy.choice[s] {
                    NO_INPUT => row[x] += w,
                    _ => self
                        .geometry
                        .for_each_corner(&policy.location[s], |state, weight| {
                            row[state] += w * weight
                        }),
                }
            }
        }
        // The weights sum to 1 only approximately; the rows of P_c must sum to 1 exactly enough
        // for the constant to stay an eigenvector.
        for row in p.chunks_mut(n) {
            let sum: f64 = row.iter().sum();
            if sum > 0.0 {
                row.iter_mut().for_each(|v| *v /= sum);
            }
        }
        CoarseCorrection::new(weights, n, self.problem.options.discount, p)
    }

    fn evaluate_iterating(
        &self,
        policy: &Policy<NX>,
        j: &mut Vec<f64>,
        max: usize,
        error_target: f64,
    ) -> (usize, bool) {
        let mut tmp = vec![0.0; j.len()];
        for sweep in 1..=max {
            let st = self.apply_policy(j, &mut tmp, policy, 1.0);
            std::mem::swap(j, &mut tmp);
            if self.bound(&st) <= error_target {
                let shift = self.shift(&st);
                j.iter_mut().for_each(|v| *v += shift);
                return (sweep, true);
            }
        }
        (max, false)
    }

    /// BiCGSTAB on `(I - gamma P_pi) J = g_pi`, warm-started from `j`, to a sup-norm residual of
    /// `(1 - gamma) tolerance / 2` (so `|J - J_pi| <= tolerance / 2`), right-preconditioned by
    /// `coarse` if given (the residual tested is the true one either way). Returns the operator
    /// applications and whether it converged (false on breakdown or at the sweep limit; `j` is
    /// then the best iterate, a valid start for another method).
    fn evaluate_bicgstab(
        &self,
        policy: &Policy<NX>,
        j: &mut [f64],
        coarse: Option<&CoarseCorrection<'_>>,
        error_target: f64,
    ) -> (usize, bool) {
        let o = &self.problem.options;
        let gamma = o.discount;
        let target = (1.0 - gamma) * error_target;
        let n = j.len();
        // b = g_pi (the policy applied to zero; `tmp` is still zero, which saves a vector: the
        // iteration's vectors are the solve's peak memory); A x = x - P x, P x = gamma P_pi x.
        let mut b = vec![0.0; n];
        let mut tmp = vec![0.0; n];
        self.apply_policy(&tmp, &mut b, policy, 1.0);
        let mut sweeps = 1;
        let apply = |x: &[f64], out: &mut [f64], tmp: &mut [f64]| {
            self.apply_policy(x, tmp, policy, 0.0);
            out.par_iter_mut()
                .zip(x.par_iter().zip(tmp.par_iter()))
                .for_each(|(o, (&xi, &pi))| *o = xi - pi);
        };
        // Partial sums over fixed chunks, added in order: the result does not depend on how
        // rayon splits the work, so a solve is reproducible bit for bit.
        let dot = |a: &[f64], b: &[f64]| -> f64 {
            let partial: Vec<f64> = a
                .par_chunks(DOT_CHUNK)
                .zip(b.par_chunks(DOT_CHUNK))
                .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
                .collect();
            partial.iter().sum()
        };
        let sup = |a: &[f64]| -> f64 { a.par_iter().map(|v| v.abs()).reduce(|| 0.0, f64::max) };
        let mut coarse_scratch = vec![0.0; coarse.map_or(0, |c| c.scratch_len())];
        // Without a preconditioner the copy keeps the unpreconditioned iteration's arithmetic.
        let mut precondition = |y: &[f64], out: &mut [f64]| match coarse {
            Some(c) => c.apply(y, out, &mut coarse_scratch),
            None => out.copy_from_slice(y),
        };
        let mut r = vec![0.0; n];
        apply(j, &mut r, &mut tmp);
        sweeps += 1;
        r.iter_mut().zip(&b).for_each(|(ri, &bi)| *ri = bi - *ri);
        if sup(&r) <= target {
            return (sweeps, true);
        }
        let r_hat = r.clone();
        let (mut rho, mut alpha, mut omega) = (1.0f64, 1.0f64, 1.0f64);
        let mut v = vec![0.0; n];
        let mut p = vec![0.0; n];
        let mut s = vec![0.0; n];
        let mut t = vec![0.0; n];
        let mut p_hat = vec![0.0; n];
        let mut s_hat = vec![0.0; n];
        while sweeps + 2 <= o.max_evaluation_sweeps {
            let rho_new = dot(&r_hat, &r);
            if rho_new == 0.0 || !rho_new.is_finite() || omega == 0.0 {
                return (sweeps, false);
            }
            let beta = (rho_new / rho) * (alpha / omega);
            rho = rho_new;
            p.par_iter_mut()
                .zip(r.par_iter().zip(v.par_iter()))
                .for_each(|(pi, (&ri, &vi))| *pi = ri + beta * (*pi - omega * vi));
            precondition(&p, &mut p_hat);
            apply(&p_hat, &mut v, &mut tmp);
            sweeps += 1;
            let rv = dot(&r_hat, &v);
            if rv == 0.0 || !rv.is_finite() {
                return (sweeps, false);
            }
            alpha = rho / rv;
            s.par_iter_mut()
                .zip(r.par_iter().zip(v.par_iter()))
                .for_each(|(si, (&ri, &vi))| *si = ri - alpha * vi);
            if sup(&s) <= target {
                j.par_iter_mut()
                    .zip(p_hat.par_iter())
                    .for_each(|(ji, &pi)| *ji += alpha * pi);
                return (sweeps, true);
            }
            precondition(&s, &mut s_hat);
            apply(&s_hat, &mut t, &mut tmp);
            sweeps += 1;
            let tt = dot(&t, &t);
            if tt == 0.0 || !tt.is_finite() {
                return (sweeps, false);
            }
            omega = dot(&t, &s) / tt;
            j.par_iter_mut()
                .zip(p_hat.par_iter().zip(s_hat.par_iter()))
                .for_each(|(ji, (&pi, &si))| *ji += alpha * pi + omega * si);
            r.par_iter_mut()
                .zip(s.par_iter().zip(t.par_iter()))
                .for_each(|(ri, (&si, &ti))| *ri = si - omega * ti);
            if sup(&r) <= target {
                return (sweeps, true);
            }
        }
        (sweeps, false)
    }

    /// Solves with `algorithm`, starting from `J = 0`.
    pub fn solve(&self, algorithm: Algorithm) -> StochasticSolution<NX, NU> {
        let started = Instant::now();
        let o = &self.problem.options;
        let total = self.start.len() - 1;
        let mut j = vec![0.0; total];
        let mut next = vec![0.0; total];
        let mut choice = vec![NO_INPUT; total];
        let mut history = Vec::new();
        let mut evaluation_sweeps = 0;
        let mut converged = false;
        let mut error_bound = f64::INFINITY;
        // A choice is kept unless another input is better by more than the evaluation's own
        // error, so that policy iteration ends instead of cycling between near-ties.
        let keep_margin = match algorithm {
            Algorithm::ValueIteration => 0.0,
            _ => o.discount * o.tolerance,
        };
        // The exact evaluations' target: with the final Bellman sweep's own error, |J - J*| stays
        // within the tolerance.
        let exact = 0.5 * o.tolerance;
        for _ in 0..o.max_iterations {
            let st = self.bellman(&j, &mut next, &mut choice, keep_margin);
            std::mem::swap(&mut j, &mut next);
            error_bound = self.bound(&st);
            let mut record = IterationRecord {
                residual: st.sup,
                span: st.span(),
                error_bound,
                policy_changes: st.changed,
                evaluation_sweeps: 0,
                elapsed_s: 0.0,
            };
            if error_bound <= o.tolerance {
                let shift = self.shift(&st);
                j.iter_mut().for_each(|v| *v += shift);
                record.elapsed_s = started.elapsed().as_secs_f64();
                history.push(record);
                converged = true;
                break;
            }
            let evaluation = match algorithm {
                Algorithm::ValueIteration => None,
                Algorithm::PolicyIteration(evaluation) => Some((evaluation, exact)),
                // `max` also maps a NaN or negative forcing to the exact target.
                Algorithm::InexactPolicyIteration {
                    evaluation,
                    forcing,
                } => Some((evaluation, exact.max(forcing * error_bound))),
            };
            if let Some((evaluation, error_target)) = evaluation {
                let (sweeps, _) = self.evaluate(evaluation, &choice, &mut j, error_target);
                record.evaluation_sweeps = sweeps;
                evaluation_sweeps += sweeps;
            }
            record.elapsed_s = started.elapsed().as_secs_f64();
            history.push(record);
        }
        // The reported residual and the final greedy policy, from one more sweep.
        let mut final_choice = choice.clone();
        let st = self.bellman(&j, &mut next, &mut final_choice, keep_margin);
        let policy: Vec<u32> = final_choice
            .iter()
            .map(|&e| {
                if e == NO_INPUT {
                    NO_INPUT
                } else {
                    self.input[e as usize]
                }
            })
            .collect();
        let inputs = &self.problem.inputs;
        let policy_values = policy
            .iter()
            .map(|&u| {
                if u == NO_INPUT {
                    [f64::NAN; NU]
                } else {
                    inputs.value(u as usize)
                }
            })
            .collect();
        let stats = StochasticStats {
            algorithm: algorithm.name(),
            converged,
            outer_iterations: history.len(),
            evaluation_sweeps,
            residual: st.sup,
            residual_span: st.span(),
            error_bound,
            states_without_input: self.states_without_input(),
            states: total,
            feasible_pairs: self.cost.len(),
            tabulate_s: self.tabulate_s,
            solve_s: started.elapsed().as_secs_f64(),
            history,
        };
        StochasticSolution {
            value: j,
            policy,
            policy_values,
            stats,
            space: self.problem.space.clone(),
        }
    }
}
