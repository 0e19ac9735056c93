//! A stochastic problem, validated by its builder, and its parts.

use crate::error::DpError;
use crate::grid::{Grid, StateSpace};
use crate::input::InputSet;
use crate::problem::{Kernel, MAX_STATES};

use super::error::StochasticError;
use super::markov::MarkovChain;
use super::options::{OutsideBox, StochasticOptions};

/// A validated discounted infinite-horizon problem with `NX` grid states, `NU` inputs and a
/// Markov chain of exogenous states.
#[derive(Debug, Clone)]
pub struct StochasticProblem<const NX: usize, const NU: usize> {
    pub(super) space: StateSpace<NX>,
    pub(super) inputs: InputSet<NU>,
    pub(super) chain: MarkovChain,
    pub(super) options: StochasticOptions,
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
}
