//! Problem definition: grids, horizon, initial state, final window and options.

use crate::error::DpError;
use crate::grid::{Grid, StateSpace};
use crate::input::InputSet;

/// Largest number of state dimensions (the interpolation keeps `2^NX` corner values on the stack).
pub const MAX_STATES: usize = 6;

/// How the final-state constraint is enforced next to the infeasible region.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum BoundaryMethod {
    /// Penalty only: `J_N` is the penalty outside the window and the cost-to-go is interpolated
    /// across the edge of the feasible region (dpm's `'none'`).
    #[default]
    None,
    /// Boundary lines of the feasible region, one state only (dpm's `'Line'`).
    Line,
    /// Level-set function of the reachable set, any number of states (dpm's `'LevelSet'`).
    LevelSet,
}

/// How the forward pass picks the input at the actual (continuous) state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum ForwardMode {
    /// Evaluate every input at the actual state and take the best stage cost plus interpolated
    /// cost-to-go.
    #[default]
    Reevaluate,
    /// Interpolate the stored optimal-input map at the actual state (dpm's default for `'none'`
    /// and `'Line'`); falls back to re-evaluation for a stage where the interpolated input is
    /// infeasible.
    InterpolateMap,
}

/// Which implementation of the backward step and the forward pass's input search runs.
///
/// Both compute the same recursion on the same model calls; the fast kernel is compiled for the
/// widest vector unit the CPU offers (AVX-512, AVX2, or the baseline, detected at run time) and
/// skips inputs the model marks infeasible for a whole row. Its results agree with the
/// reference kernel's to rounding (docs/dp-solver.md, "Kernels").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// The original scalar `f64` kernel, kept as the reference.
    Reference,
    /// The vectorised kernel with run-time CPU detection (default).
    #[default]
    Fast,
}

impl Kernel {
    /// Name as in `summary.json` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Reference => "reference",
            Self::Fast => "fast",
        }
    }
}

/// Solver options.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Options {
    /// Boundary method (default [`BoundaryMethod::None`]).
    pub boundary: BoundaryMethod,
    /// Cost assigned to infeasible states (dpm's `MyInf`, default 1000). Must be finite and
    /// larger than any feasible cost-to-go.
    pub penalty: f64,
    /// Forward-pass mode (default [`ForwardMode::Reevaluate`]).
    pub forward: ForwardMode,
    /// Secant/bisection iterations refining each boundary-line point (dpm's `Iter`, default 5).
    pub line_iterations: usize,
    /// Show a progress bar on stderr (default off).
    pub progress: bool,
    /// Keep the optimal-input map of every stage as `f32` (default on; needed by
    /// [`ForwardMode::InterpolateMap`]).
    pub store_input_map: bool,
    /// Kernel of the backward step and the forward pass (default [`Kernel::Fast`]).
    #[serde(default)]
    pub kernel: Kernel,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            boundary: BoundaryMethod::None,
            penalty: 1000.0,
            forward: ForwardMode::Reevaluate,
            line_iterations: 5,
            progress: false,
            store_input_map: true,
            kernel: Kernel::Fast,
        }
    }
}

/// A closed interval `[lo, hi]` of one state at the final stage.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Window {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl Window {
    /// The interval `[lo, hi]` (validated when the problem is built).
    pub fn new(lo: f64, hi: f64) -> Self {
        Self { lo, hi }
    }

    /// Signed distance-like level of `x`: `<= 0` inside, the distance to the nearer bound outside.
    pub(crate) fn level(&self, x: f64) -> f64 {
        (self.lo - x).max(x - self.hi)
    }
}

/// A validated finite-horizon deterministic DP problem with `NX` states and `NU` inputs.
///
/// ```
/// use dp_solver::{BoundaryMethod, Grid, Problem, Window};
/// let problem = Problem::<1, 1>::builder()
///     .state_grids([Grid::new(0.0, 10.0, 11).unwrap()])
///     .input_grids([Grid::new(-1.0, 1.0, 3).unwrap()])
///     .stages(5)
///     .initial_state([2.0])
///     .final_window([Window::new(4.0, 5.0)])
///     .boundary(BoundaryMethod::Line)
///     .build()
///     .unwrap();
/// assert_eq!(problem.stages(), 5);
/// ```
#[derive(Debug, Clone)]
pub struct Problem<const NX: usize, const NU: usize> {
    pub(crate) space: StateSpace<NX>,
    pub(crate) input_grids: [Grid; NU],
    pub(crate) inputs: InputSet<NU>,
    pub(crate) stages: usize,
    pub(crate) initial_state: [f64; NX],
    pub(crate) final_window: [Window; NX],
    pub(crate) options: Options,
}

impl<const NX: usize, const NU: usize> Problem<NX, NU> {
    /// Starts a builder.
    pub fn builder() -> ProblemBuilder<NX, NU> {
        ProblemBuilder::default()
    }

    /// The state grids.
    pub fn state_grids(&self) -> &[Grid; NX] {
        self.space.grids()
    }

    /// The state space (flat indexing helpers).
    pub fn state_space(&self) -> &StateSpace<NX> {
        &self.space
    }

    /// The input grids.
    pub fn input_grids(&self) -> &[Grid; NU] {
        &self.input_grids
    }

    /// The product of the input grids, as handed to [`Model::prepare`](crate::Model::prepare).
    pub fn inputs(&self) -> &InputSet<NU> {
        &self.inputs
    }

    /// Number of stages `N` (the state trajectory has `N + 1` points).
    pub fn stages(&self) -> usize {
        self.stages
    }

    /// Initial state.
    pub fn initial_state(&self) -> [f64; NX] {
        self.initial_state
    }

    /// Final-state window per state.
    pub fn final_window(&self) -> &[Window; NX] {
        &self.final_window
    }

    /// Options.
    pub fn options(&self) -> &Options {
        &self.options
    }

    /// The same problem, solved with `kernel`.
    pub fn with_kernel(&self, kernel: Kernel) -> Self {
        let mut problem = self.clone();
        problem.options.kernel = kernel;
        problem
    }
}

/// Builder of a [`Problem`]; [`ProblemBuilder::build`] validates everything.
#[derive(Debug, Clone)]
pub struct ProblemBuilder<const NX: usize, const NU: usize> {
    state_grids: Option<[Grid; NX]>,
    input_grids: Option<[Grid; NU]>,
    stages: Option<usize>,
    initial_state: Option<[f64; NX]>,
    final_window: Option<[Window; NX]>,
    options: Options,
}

impl<const NX: usize, const NU: usize> Default for ProblemBuilder<NX, NU> {
    fn default() -> Self {
        Self {
            state_grids: None,
            input_grids: None,
            stages: None,
            initial_state: None,
            final_window: None,
            options: Options::default(),
        }
    }
}

/// Builder setters, `name(value)`: `required` ones store `Some(value)` in the field of that
/// name, `options` ones set the option of that name.
macro_rules! setters {
    (
        required { $($(#[$doc:meta])* $name:ident: $t:ty,)* }
        options { $($(#[$odoc:meta])* $oname:ident: $ot:ty,)* }
    ) => {
        $($(#[$doc])* pub fn $name(mut self, value: $t) -> Self {
            self.$name = Some(value);
            self
        })*
        $($(#[$odoc])* pub fn $oname(mut self, value: $ot) -> Self {
            self.options.$oname = value;
            self
        })*
    };
}

impl<const NX: usize, const NU: usize> ProblemBuilder<NX, NU> {
    setters! {
        required {
            /// State grids, one per state.
            state_grids: [Grid; NX],
            /// Input grids, one per input.
            input_grids: [Grid; NU],
            /// Number of stages `N >= 1`.
            stages: usize,
            /// Initial state (must lie in the grid box).
            initial_state: [f64; NX],
            /// Final-state window per state (must lie in the grid box).
            final_window: [Window; NX],
        }
        options {
            /// Boundary method.
            boundary: BoundaryMethod,
            /// Infeasibility penalty (dpm's `MyInf`).
            penalty: f64,
            /// Forward-pass mode.
            forward: ForwardMode,
            /// Boundary-line refinement iterations.
            line_iterations: usize,
            /// Progress bar on stderr.
            progress: bool,
            /// Keep the optimal-input map.
            store_input_map: bool,
            /// Kernel of the backward step and the forward pass.
            kernel: Kernel,
        }
    }

    /// Replaces all options.
    pub fn options(mut self, options: Options) -> Self {
        self.options = options;
        self
    }

    /// Validates and builds the problem.
    pub fn build(self) -> Result<Problem<NX, NU>, DpError> {
        if NX == 0 {
            return Err(DpError::Missing("at least one state"));
        }
        if NU == 0 {
            return Err(DpError::Missing("at least one input"));
        }
        if NX > MAX_STATES {
            return Err(DpError::TooManyStates {
                states: NX,
                max: MAX_STATES,
            });
        }
        let state_grids = self.state_grids.ok_or(DpError::Missing("state_grids"))?;
        let input_grids = self.input_grids.ok_or(DpError::Missing("input_grids"))?;
        let stages = self.stages.ok_or(DpError::Missing("stages"))?;
        let initial_state = self
            .initial_state
            .ok_or(DpError::Missing("initial_state"))?;
        let final_window = self.final_window.ok_or(DpError::Missing("final_window"))?;
        // Grids may have been built by struct update elsewhere in the future; re-check cheaply.
        for g in state_grids.iter().chain(input_grids.iter()) {
            Grid::new(g.lo(), g.hi(), g.len())?;
        }
        if stages == 0 {
            return Err(DpError::NoStages);
        }
        let options = self.options;
        if !(options.penalty.is_finite() && options.penalty > 0.0) {
            return Err(DpError::InvalidOption(
                "penalty must be finite and positive",
            ));
        }
        if options.boundary == BoundaryMethod::Line && NX != 1 {
            return Err(DpError::LineNeedsOneState { states: NX });
        }
        if options.forward == ForwardMode::InterpolateMap && !options.store_input_map {
            return Err(DpError::InvalidOption(
                "the InterpolateMap forward pass needs store_input_map",
            ));
        }
        for d in 0..NX {
            let g = &state_grids[d];
            let x = initial_state[d];
            if !(x.is_finite() && g.contains(x)) {
                return Err(DpError::InitialStateOutsideGrid {
                    dim: d,
                    value: x,
                    lo: g.lo(),
                    hi: g.hi(),
                });
            }
            let w = &final_window[d];
            let invalid = |reason| DpError::InvalidWindow {
                dim: d,
                lo: w.lo,
                hi: w.hi,
                reason,
            };
            if !(w.lo.is_finite() && w.hi.is_finite()) {
                return Err(invalid("bounds must be finite"));
            }
            if w.lo > w.hi {
                return Err(invalid("lower bound above upper bound"));
            }
            if w.lo < g.lo() || w.hi > g.hi() {
                return Err(invalid("window reaches outside the state grid"));
            }
            if options.boundary == BoundaryMethod::None
                && !(0..g.len()).any(|i| {
                    let v = g.value(i);
                    v >= w.lo && v <= w.hi
                })
            {
                return Err(invalid(
                    "no grid point inside the window (the penalty method needs one; widen it or use Line/LevelSet)",
                ));
            }
        }
        let inputs = InputSet::from_grids(&input_grids);
        Ok(Problem {
            space: StateSpace::new(state_grids),
            input_grids,
            inputs,
            stages,
            initial_state,
            final_window,
            options,
        })
    }
}
