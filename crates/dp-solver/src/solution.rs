//! What a solve returns: the optimal trace, the stored maps and statistics.

use crate::grid::StateSpace;

/// The boundary lines of the feasible region (boundary-line method), indexed by stage `0..=N`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BoundaryLines {
    /// Lowest state from which the final window is still reachable.
    pub lower: Vec<f64>,
    /// Highest state from which the final window is still reachable.
    pub upper: Vec<f64>,
    /// Cost-to-go along the lower line.
    pub lower_cost: Vec<f64>,
    /// Cost-to-go along the upper line.
    pub upper_cost: Vec<f64>,
    /// Flat input index applied on the lower line (`None` at stage `N`).
    pub lower_input: Vec<Option<usize>>,
    /// Flat input index applied on the upper line (`None` at stage `N`).
    pub upper_input: Vec<Option<usize>>,
}

/// Cost-to-go maps `J_k`, level-set maps `L_k` and optimal-input maps of every stage, on the
/// state grid (flat state index, dimension 0 fastest).
#[derive(Debug, Clone)]
pub struct ValueMaps<const NX: usize, const NU: usize> {
    pub(crate) space: StateSpace<NX>,
    pub(crate) stages: usize,
    pub(crate) cost_to_go: Vec<f64>,
    pub(crate) level_set: Option<Vec<f64>>,
    pub(crate) input_map: Option<Vec<f32>>,
    pub(crate) lines: Option<BoundaryLines>,
}

impl<const NX: usize, const NU: usize> ValueMaps<NX, NU> {
    /// The state space the maps live on.
    pub fn state_space(&self) -> &StateSpace<NX> {
        &self.space
    }

    /// Number of stages `N`.
    pub fn stages(&self) -> usize {
        self.stages
    }

    /// `J_k` on the grid, `k` in `0..=N` (infeasible states hold the penalty).
    pub fn cost_to_go(&self, k: usize) -> &[f64] {
        let len = self.space.len();
        &self.cost_to_go[k * len..(k + 1) * len]
    }

    /// `L_k` on the grid, `k` in `0..=N` (level-set method only; `<= 0` means the final window
    /// is reachable).
    pub fn level_set(&self, k: usize) -> Option<&[f64]> {
        let len = self.space.len();
        self.level_set
            .as_ref()
            .map(|levels| &levels[k * len..(k + 1) * len])
    }

    /// The optimal input of stage `k` (`0..N`) at grid state `flat`, if the map was stored.
    pub fn optimal_input(&self, k: usize, flat: usize) -> Option<[f32; NU]> {
        let map = self.input_map.as_ref()?;
        let start = (k * self.space.len() + flat) * NU;
        Some(std::array::from_fn(|d| map[start + d]))
    }

    /// The optimal-input map of stage `k` (`0..N`): `NU` values per grid state, state-major.
    pub fn input_map(&self, k: usize) -> Option<&[f32]> {
        let len = self.space.len() * NU;
        self.input_map
            .as_ref()
            .map(|map| &map[k * len..(k + 1) * len])
    }

    /// Boundary lines (boundary-line method only).
    pub fn boundary_lines(&self) -> Option<&BoundaryLines> {
        self.lines.as_ref()
    }
}

/// Work counters and wall times of one solve.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct SolveStats {
    /// State-input evaluations of the backward recursion on the grid.
    pub backward_evaluations: u64,
    /// Evaluations spent refining the boundary lines.
    pub boundary_evaluations: u64,
    /// Evaluations of the forward pass.
    pub forward_evaluations: u64,
    /// Forward stages where the interpolated input was infeasible and the stage was re-evaluated.
    pub forward_fallbacks: usize,
    /// Wall time of the backward recursion including boundary lines, seconds.
    pub backward_s: f64,
    /// Part of `backward_s` spent refining boundary lines, seconds.
    pub boundary_s: f64,
    /// Wall time of the forward pass, seconds.
    pub forward_s: f64,
    /// Total wall time, seconds.
    pub total_s: f64,
}

impl SolveStats {
    /// All evaluations.
    pub fn evaluations(&self) -> u64 {
        self.backward_evaluations + self.boundary_evaluations + self.forward_evaluations
    }
}

/// The optimal solution from the initial state.
#[derive(Debug, Clone)]
pub struct Solution<const NX: usize, const NU: usize> {
    /// Total cost of the forward trace: the sum of `stage_costs`.
    pub cost: f64,
    /// The backward pass's cost-to-go interpolated at the initial state (equals `cost` when the
    /// dynamics stay on grid points; differs by interpolation error otherwise).
    pub cost_to_go_at_start: f64,
    /// State trajectory, `N + 1` points.
    pub states: Vec<[f64; NX]>,
    /// Input trajectory, `N` points.
    pub inputs: Vec<[f64; NU]>,
    /// Stage cost of each step, `N` values.
    pub stage_costs: Vec<f64>,
    /// Whether the final state lies in the final window (up to a rounding tolerance).
    pub final_state_in_window: bool,
    /// The stored maps, for plotting and rule extraction.
    pub maps: ValueMaps<NX, NU>,
    /// Counters and timings.
    pub stats: SolveStats,
}
