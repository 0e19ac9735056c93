//! Backward recursion, boundary lines, level sets and the forward pass.

use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::error::DpError;
use crate::grid::{BOX_TOLERANCE_STEPS, Grid, StateSpace};
use crate::input::{InputRef, InputSet};
use crate::interp::{
    CellCost, CellGeometry, LazyCells, LevelSource, LineCost, LinePoint, NextCost, SliceOutcome,
    cell_value, split_position,
};
use crate::memory;
use crate::model::{Model, Row, RowBuffers, RowOut};
use crate::problem::{BoundaryMethod, ForwardMode, Kernel, Problem};
use crate::simd::{self, Isa, Task};
use crate::solution::{BoundaryLines, Solution, SolveStats, ValueMaps};

/// Per-thread buffers of the row kernels, sized for one row; allocated once per worker job,
/// never inside the loops over inputs and states. Input indices are kept as `f64` inside the
/// kernels so that the argmin update compiles to SSE selects rather than branches.
struct Scratch<const NX: usize> {
    rows: RowBuffers<NX>,
    best: Vec<f64>,
    arg: Vec<f64>,
    best_level: Vec<f64>,
    arg_level: Vec<f64>,
    cost_at_level: Vec<f64>,
    reach_max: Vec<f64>,
    reach_min: Vec<f64>,
    /// Dimension-0 lookup tables of the cost-to-go (and level set) for the current
    /// `(stage, next values of dimensions 1..)`, reused while consecutive inputs share them.
    cost_table: Vec<[f64; 2]>,
    level_table: Vec<[f64; 2]>,
    table_key: Option<(usize, [u64; NX])>,
    table_outcome: SliceOutcome,
    /// Per-state table index and weight of the fast path.
    index: Vec<u32>,
    weight: Vec<f64>,
}

impl<const NX: usize> Scratch<NX> {
    fn new(n: usize) -> Self {
        Self {
            rows: RowBuffers::new(n),
            best: vec![0.0; n],
            arg: vec![0.0; n],
            best_level: vec![0.0; n],
            arg_level: vec![0.0; n],
            cost_at_level: vec![0.0; n],
            reach_max: vec![0.0; n],
            reach_min: vec![0.0; n],
            cost_table: Vec::new(),
            level_table: Vec::new(),
            table_key: None,
            table_outcome: SliceOutcome::Unsupported,
            index: vec![0; n],
            weight: vec![0.0; n],
        }
    }

    /// The input chosen for row state `i` by the last kernel run.
    fn arg(&self, i: usize) -> usize {
        self.arg[i] as usize
    }
}

/// Everything a row kernel needs about the current stage.
struct StageCtx<'a, const NX: usize, const NU: usize, M: Model<NX, NU>> {
    model: &'a M,
    stage: &'a M::Stage,
    k: usize,
    inputs: &'a InputSet<NU>,
    geometry: &'a CellGeometry<NX>,
    /// The instruction set of the fast kernel; `None` for the reference kernel.
    isa: Option<Isa>,
}

impl<'a, const NX: usize, const NU: usize, M: Model<NX, NU>> StageCtx<'a, NX, NU, M> {
    fn new(
        model: &'a M,
        problem: &'a Problem<NX, NU>,
        geometry: &'a CellGeometry<NX>,
        isa: Option<Isa>,
        stage: &'a M::Stage,
        k: usize,
    ) -> Self {
        Self {
            model,
            stage,
            k,
            inputs: &problem.inputs,
            geometry,
            isa,
        }
    }
}

/// Stage `k`'s part of a per-stage array of `len` values a stage, to write, and stage `k + 1`'s.
fn stage_and_next(values: &mut [f64], k: usize, len: usize) -> (&mut [f64], &[f64]) {
    let (head, tail) = values.split_at_mut((k + 1) * len);
    (&mut head[k * len..], &tail[..len])
}

/// Runs a row job with the solve's kernel: as it is for the reference kernel, compiled for the
/// CPU's widest vector unit for the fast one.
#[inline(always)]
fn with_kernel<T: Task>(isa: Option<Isa>, job: T) -> T::Output {
    match isa {
        None => job.run(),
        Some(isa) => simd::run(isa, job),
    }
}

/// [`min_over_inputs`] for one row as a [`Task`].
struct MinJob<'a, 's, const NX: usize, const NU: usize, M: Model<NX, NU>, C, const TRACK: bool> {
    ctx: &'a StageCtx<'a, NX, NU, M>,
    x0: &'a [f64],
    rest: [f64; NX],
    next_cost: &'a C,
    reach_box: (f64, f64),
    scratch: &'s mut Scratch<NX>,
}

impl<const NX: usize, const NU: usize, M, C, const TRACK: bool> Task
    for MinJob<'_, '_, NX, NU, M, C, TRACK>
where
    M: Model<NX, NU>,
    C: NextCost<NX>,
{
    type Output = Result<(), DpError>;
    #[inline(always)]
    fn run(self) -> Self::Output {
        min_over_inputs::<NX, NU, M, C, TRACK>(
            self.ctx,
            self.x0,
            self.rest,
            self.next_cost,
            self.reach_box,
            self.scratch,
        )
    }
}

/// [`level_over_inputs`] for one row as a [`Task`].
struct LevelJob<'a, 's, const NX: usize, const NU: usize, M: Model<NX, NU>> {
    ctx: &'a StageCtx<'a, NX, NU, M>,
    x0: &'a [f64],
    rest: [f64; NX],
    cost_cells: &'a LazyCells<'a, NX>,
    cost_values: &'a [f64],
    level: &'a LevelSource<'a, NX>,
    tolerances: (f64, f64),
    scratch: &'s mut Scratch<NX>,
}

impl<const NX: usize, const NU: usize, M: Model<NX, NU>> Task for LevelJob<'_, '_, NX, NU, M> {
    type Output = Result<(), DpError>;
    #[inline(always)]
    fn run(self) -> Self::Output {
        level_over_inputs(
            self.ctx,
            self.x0,
            self.rest,
            self.cost_cells,
            self.cost_values,
            self.level,
            self.tolerances,
            self.scratch,
        )
    }
}

fn nan_error<const NU: usize>(k: usize, u: InputRef<'_, NU>, cost: f64) -> DpError {
    DpError::ModelNaN {
        stage: k,
        input_flat: u.flat,
        input: u.value.to_vec(),
        quantity: if cost.is_nan() {
            "stage cost"
        } else {
            "next state"
        },
    }
}

/// After a loop flagged a NaN: an error only if the model produced it (NaN cost, or NaN next
/// state of a pair it called feasible).
fn check_nan<const NX: usize, const NU: usize>(
    k: usize,
    u: InputRef<'_, NU>,
    cost: &[f64],
    next: &[&[f64]; NX],
) -> Result<(), DpError> {
    for (i, &c) in cost.iter().enumerate() {
        let next_nan = (0..NX).any(|d| next[d][i].is_nan());
        if c.is_nan() || (next_nan && c != f64::INFINITY) {
            return Err(nan_error(k, u, c));
        }
    }
    Ok(())
}

/// The next values of dimensions `1..NX` if they are the same (bitwise, not NaN) for every
/// state of the row: then the cost-to-go reduces to a dimension-0 lookup table.
/// The comparison runs over the whole row without an early exit, so that it vectorises: the
/// rows of a model whose next values are constant (the concurrent model's RRSR) are compared to
/// the end anyway.
#[inline(always)]
fn constant_rest<const NX: usize>(next: &[&[f64]; NX]) -> Option<[f64; NX]> {
    let mut rest = [0.0; NX];
    for d in 1..NX {
        let first = *next[d].first()?;
        let bits = first.to_bits();
        let differing = next[d].iter().fold(0, |acc, v| acc | (v.to_bits() ^ bits));
        if first.is_nan() || differing != 0 {
            return None;
        }
        rest[d] = first;
    }
    Some(rest)
}

/// Row kernel of the penalty and boundary-line methods: for every state of a row, the minimum
/// over inputs of stage cost plus next cost-to-go, and the minimising input. With `TRACK`, also
/// the highest and lowest next value of dimension 0 reached by a feasible input inside
/// `reach_box` (boundary-line method).
#[inline(always)]
fn min_over_inputs<const NX: usize, const NU: usize, M, C, const TRACK: bool>(
    ctx: &StageCtx<'_, NX, NU, M>,
    x0: &[f64],
    rest: [f64; NX],
    next_cost: &C,
    reach_box: (f64, f64),
    scratch: &mut Scratch<NX>,
) -> Result<(), DpError>
where
    M: Model<NX, NU>,
    C: NextCost<NX>,
{
    let n = x0.len();
    let Scratch {
        rows,
        best,
        arg,
        reach_max,
        reach_min,
        cost_table,
        table_key,
        table_outcome,
        index: index_buffer,
        weight: weight_buffer,
        ..
    } = scratch;
    let best = &mut best[..n];
    let arg = &mut arg[..n];
    let reach_max = &mut reach_max[..n];
    let reach_min = &mut reach_min[..n];
    best.fill(f64::INFINITY);
    arg.fill(0.0);
    if TRACK {
        reach_max.fill(f64::NEG_INFINITY);
        reach_min.fill(f64::INFINITY);
    }
    let (lo, _hi, inv_step, last) = ctx.geometry.axis0();
    let (lower, upper) = (-BOX_TOLERANCE_STEPS, last + BOX_TOLERANCE_STEPS);
    for u in ctx.inputs.iter() {
        // The fast kernel skips an input the model marks infeasible for the whole row: it can
        // enter neither the minimum nor the reachable range, and no NaN check applies to it.
        let row = Row { x0, rest };
        let Some((cost, next)) = eval_input(ctx, u, row, rows, ctx.isa.is_some()) else {
            continue;
        };
        let flat = u.flat as f64;
        let mut nan_seen = false;
        let rest_next = if TRACK { None } else { constant_rest(&next) };
        if let Some(rest_next) = rest_next {
            let key = (ctx.k, rest_next.map(f64::to_bits));
            if *table_key != Some(key) {
                *table_outcome = next_cost.slice(&rest_next, cost_table);
                *table_key = Some(key);
            }
        }
        let outcome = if rest_next.is_some() {
            *table_outcome
        } else {
            SliceOutcome::Unsupported
        };
        if outcome == SliceOutcome::Built {
            // Fast path: dimension-0 lookup with sentinels outside the box, in two passes so
            // that the index/weight pass (no memory gather) vectorises.
            let table = &cost_table[..];
            let top = table.len() - 1;
            let next0 = next[0];
            let index = &mut index_buffer[..n];
            let weight = &mut weight_buffer[..n];
            for i in 0..n {
                let y = next0[i];
                let t = (y - lo) * inv_step;
                // Table position: shifted by the lower sentinel; outside the box a quarter step
                // into a sentinel entry.
                let s = if t < lower { 0.25 } else { t.max(0.0) + 1.0 };
                let s = if t > upper {
                    last + 2.25
                } else {
                    s.min(last + 1.0)
                };
                let (entry, w) = split_position(s);
                weight[i] = w;
                index[i] = entry;
                nan_seen |= y.is_nan();
            }
            for i in 0..n {
                let [a, b] = table[(index[i] as usize).min(top)];
                let total = cost[i] + (a + weight[i] * b);
                if total < best[i] {
                    best[i] = total;
                    arg[i] = flat;
                }
                nan_seen |= total.is_nan();
            }
        } else if outcome == SliceOutcome::Outside {
            // Dimensions 1.. leave the box: no state of the row can use this input.
            nan_seen = cost.iter().any(|c| c.is_nan());
        } else if TRACK
            && ctx.isa.is_some()
            && next_cost.eval_dim0_row(next[0], &mut index_buffer[..n], &mut weight_buffer[..n])
        {
            // The boundary-line method's row in two passes without a branch per state: the
            // next cost-to-go of the whole row, then the minimum and the reachable range.
            let line = &weight_buffer[..n];
            for i in 0..n {
                let (c, y) = (cost[i], next[0][i]);
                let total = c + line[i];
                let better = total < best[i];
                arg[i] = if better { flat } else { arg[i] };
                best[i] = if better { total } else { best[i] };
                nan_seen |= total.is_nan();
                let reached = (c < f64::INFINITY) & (y >= reach_box.0) & (y <= reach_box.1);
                reach_max[i] = if reached {
                    reach_max[i].max(y)
                } else {
                    reach_max[i]
                };
                reach_min[i] = if reached {
                    reach_min[i].min(y)
                } else {
                    reach_min[i]
                };
            }
        } else {
            for i in 0..n {
                let c = cost[i];
                let y: [f64; NX] = std::array::from_fn(|d| next[d][i]);
                let total = c + next_cost.eval(&y);
                let better = total < best[i];
                arg[i] = if better { flat } else { arg[i] };
                best[i] = if better { total } else { best[i] };
                nan_seen |= total.is_nan();
                if TRACK && c < f64::INFINITY && y[0] >= reach_box.0 && y[0] <= reach_box.1 {
                    reach_max[i] = reach_max[i].max(y[0]);
                    reach_min[i] = reach_min[i].min(y[0]);
                }
            }
        }
        if nan_seen {
            check_nan(ctx.k, u, cost, &next)?;
        }
    }
    Ok(())
}
/// Level-set kernel: for every state of a row, the cheapest input among those that are feasible,
/// stay in the grid box and keep the final window reachable (`L_{k+1}(f) <= level_tolerance`);
/// if there is none, the input minimising `L_{k+1}(f)`. Leaves the cost in `best`, the input in
/// `arg` and the minimum level in `best_level` (all `INFINITY` when no input is feasible).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn level_over_inputs<const NX: usize, const NU: usize, M>(
    ctx: &StageCtx<'_, NX, NU, M>,
    x0: &[f64],
    rest: [f64; NX],
    cost_cells: &LazyCells<'_, NX>,
    cost_values: &[f64],
    level: &LevelSource<'_, NX>,
    tolerances: (f64, f64),
    scratch: &mut Scratch<NX>,
) -> Result<(), DpError>
where
    M: Model<NX, NU>,
{
    let geometry = ctx.geometry;
    let n = x0.len();
    let Scratch {
        rows,
        best,
        arg,
        best_level,
        arg_level,
        cost_at_level,
        cost_table,
        level_table,
        table_key,
        table_outcome,
        index,
        weight,
        ..
    } = scratch;
    let mut state = LevelBest {
        index: &mut index[..],
        weight: &mut weight[..],
        best: &mut best[..n],
        arg: &mut arg[..n],
        best_level: &mut best_level[..n],
        arg_level: &mut arg_level[..n],
        cost_at_level: &mut cost_at_level[..n],
    };
    state.reset();
    for u in ctx.inputs.iter() {
        // A model marks an input it does not offer at this stage by an infeasible row: nothing
        // of it can enter the optimum, so skip the interpolation.
        let Some((cost, next)) = eval_input(ctx, u, Row { x0, rest }, rows, true) else {
            continue;
        };
        let flat = u.flat as f64;
        let rest_next = constant_rest(&next);
        if let Some(rest_next) = rest_next {
            let key = (ctx.k, rest_next.map(f64::to_bits));
            let tables = (&mut *cost_table, &mut *level_table);
            if n == 1 {
                // A single state (the forward pass) reads one entry of each table: build that
                // one only, for every input, and keep no key for the half-built tables.
                let (entry, _) = table_position(geometry.axis0(), next[0][0]);
                let entry = Some(entry as usize);
                *table_outcome =
                    level_tables(geometry, cost_values, level, &rest_next, entry, tables);
                *table_key = None;
            } else if *table_key != Some(key) {
                *table_outcome =
                    level_tables(geometry, cost_values, level, &rest_next, None, tables);
                *table_key = Some(key);
            }
        }
        let nan_seen = match rest_next.filter(|_| *table_outcome == SliceOutcome::Built) {
            Some(rest_next) => {
                let tables = LevelTables {
                    cost: &cost_table[..],
                    level: &level_table[..],
                };
                let row = (cost, next[0], flat);
                level_row_on_tables(ctx, row, tolerances, &tables, level, &rest_next, &mut state)
            }
            None => {
                let at = (cost_cells.get(), level);
                level_row_general(geometry, at, (cost, &next, flat), tolerances, &mut state)
            }
        };
        if nan_seen {
            check_nan(ctx.k, u, cost, &next)?;
        }
    }
    state.fall_back_to_min_level();
    Ok(())
}

/// Evaluates input `u` of the context's stage over `row` into the first `row.x0.len()` entries
/// of `rows`: the stage costs and next states, or `None` if `skip_infeasible` and the model marks
/// the input infeasible for the whole row.
#[inline(always)]
fn eval_input<'r, const NX: usize, const NU: usize, M: Model<NX, NU>>(
    ctx: &StageCtx<'_, NX, NU, M>,
    u: InputRef<'_, NU>,
    row: Row<'_, NX>,
    rows: &'r mut RowBuffers<NX>,
    skip_infeasible: bool,
) -> Option<(&'r [f64], [&'r [f64]; NX])> {
    let n = row.x0.len();
    ctx.model
        .eval_row(ctx.stage, ctx.k, u, row, &mut rows.out(0..n));
    let cost = &rows.cost[..n];
    if skip_infeasible && cost.iter().all(|&c| c == f64::INFINITY) {
        return None;
    }
    Some((cost, std::array::from_fn(|d| &rows.next[d][..n])))
}

/// Builds the dimension-0 tables of the cost-to-go and (on the grid) the level set at the next
/// values `rest_next` of dimensions 1.., whole or (`entry`) that entry only; `Unsupported` when
/// they lie outside the box there, which the general path handles by clamping.
#[inline(always)]
fn level_tables<const NX: usize>(
    geometry: &CellGeometry<NX>,
    cost_values: &[f64],
    level: &LevelSource<'_, NX>,
    rest_next: &[f64; NX],
    entry: Option<usize>,
    tables: (&mut Vec<[f64; 2]>, &mut Vec<[f64; 2]>),
) -> SliceOutcome {
    let (cost_table, level_table) = tables;
    let slice = |values: &[f64], table: &mut Vec<[f64; 2]>| match entry {
        // The table ends at `entry`: a position clamped to its last entry reads this one.
        Some(entry) => geometry
            .slice_entry(values, rest_next, entry)
            .map(|pair| {
                table.resize(entry + 1, [0.0; 2]);
                table[entry] = pair;
            })
            .is_some(),
        None => geometry.slice(values, rest_next, false, table),
    };
    let built = slice(cost_values, cost_table)
        && match level {
            LevelSource::Window(_) => true,
            LevelSource::Grid { values, .. } => slice(values, level_table),
        };
    if built {
        SliceOutcome::Built
    } else {
        SliceOutcome::Unsupported
    }
}

/// The entry of a dimension-0 table (no sentinels) for next value `y` of dimension 0, and the
/// weight within it: `t` clamped to `[0, last]` (`axis`: lo, hi, 1/step, last).
#[inline(always)]
fn table_position(axis: (f64, f64, f64, f64), y: f64) -> (u32, f64) {
    let (lo, _, inv_step, last) = axis;
    split_position(((y - lo) * inv_step).max(0.0).min(last))
}

/// One input of the level-set kernel on the dimension-0 tables (`row`: its costs, next values of
/// dimension 0 and flat index), for next values `rest_next` of dimensions 1.. inside the box.
/// Returns whether a NaN was seen.
#[inline(always)]
fn level_row_on_tables<const NX: usize, const NU: usize, M: Model<NX, NU>>(
    ctx: &StageCtx<'_, NX, NU, M>,
    row: (&[f64], &[f64], f64),
    tolerances: (f64, f64),
    tables: &LevelTables<'_>,
    level: &LevelSource<'_, NX>,
    rest_next: &[f64; NX],
    state: &mut LevelBest<'_>,
) -> bool {
    let (cost, next0, flat) = row;
    // At the last stage the level is the final window's distance, not a table.
    let (level_table, window) = match level {
        LevelSource::Window(window) => {
            let rest_level = (1..NX)
                .map(|d| window[d].level(rest_next[d]))
                .fold(f64::NEG_INFINITY, f64::max);
            (None, (window[0].lo, window[0].hi, rest_level))
        }
        LevelSource::Grid { .. } => (Some(tables.level), (0.0, 0.0, 0.0)),
    };
    let row = simd::LevelRow {
        cost,
        next0,
        flat,
        axis: ctx.geometry.axis0(),
        limits: tolerances,
        cost_table: tables.cost,
        level_table,
        window,
    };
    level_row_fast(ctx.isa, &row, state)
}

/// One input of the level-set kernel by cell interpolation in every dimension, with the clamping
/// outside the box (`at`: the cost-to-go's cells and the level source; `row`: the input's costs,
/// next states and flat index). Returns whether a NaN was seen.
#[inline(always)]
fn level_row_general<const NX: usize>(
    geometry: &CellGeometry<NX>,
    at: (&[f64], &LevelSource<'_, NX>),
    row: (&[f64], &[&[f64]; NX], f64),
    tolerances: (f64, f64),
    state: &mut LevelBest<'_>,
) -> bool {
    let (cost_cells, level) = at;
    let (cost, next, flat) = row;
    let mut lanes = state.lanes(cost.len());
    let mut nan_seen = false;
    for i in 0..cost.len() {
        let c = cost[i];
        let y: [f64; NX] = std::array::from_fn(|d| next[d][i]);
        nan_seen |= c.is_nan() | y.iter().any(|v| v.is_nan());
        let feasible = c < f64::INFINITY;
        let (at, outside) = geometry.locate_clamped(&y);
        let total = c + cell_value(cost_cells, &at);
        let lv = level.level(&y, &at, outside);
        lanes.record(i, flat, feasible, total, lv, outside, tolerances);
    }
    nan_seen
}

/// Dimension-0 tables of the level-set fast path.
pub(crate) struct LevelTables<'a> {
    pub(crate) cost: &'a [[f64; 2]],
    pub(crate) level: &'a [[f64; 2]],
}

/// Running optima of the level-set kernel for one row.
pub(crate) struct LevelBest<'a> {
    pub(crate) index: &'a mut [u32],
    pub(crate) weight: &'a mut [f64],
    pub(crate) best: &'a mut [f64],
    pub(crate) arg: &'a mut [f64],
    pub(crate) best_level: &'a mut [f64],
    pub(crate) arg_level: &'a mut [f64],
    pub(crate) cost_at_level: &'a mut [f64],
}

impl<'a> LevelBest<'a> {
    /// Over the five running optima `[best, arg, best_level, arg_level, cost_at_level]` and the
    /// reference kernel's position buffers (the roofline and the tests).
    pub(crate) fn over(
        optima: &'a mut [Vec<f64>; 5],
        index: &'a mut [u32],
        weight: &'a mut [f64],
    ) -> Self {
        let [best, arg, best_level, arg_level, cost_at_level] = optima;
        Self {
            index,
            weight,
            best,
            arg,
            best_level,
            arg_level,
            cost_at_level,
        }
    }

    /// The running optima of the first `n` states, as the row updates take them.
    #[inline(always)]
    fn lanes(&mut self, n: usize) -> simd::LevelState<'_> {
        simd::LevelState {
            best: &mut self.best[..n],
            arg: &mut self.arg[..n],
            best_level: &mut self.best_level[..n],
            arg_level: &mut self.arg_level[..n],
            cost_at_level: &mut self.cost_at_level[..n],
        }
    }

    /// No input seen yet.
    #[inline(always)]
    fn reset(&mut self) {
        self.best.fill(f64::INFINITY);
        self.arg.fill(0.0);
        self.best_level.fill(f64::INFINITY);
        self.arg_level.fill(0.0);
        self.cost_at_level.fill(f64::INFINITY);
    }

    /// After the last input: a state with no admissible input takes the one of minimum level.
    #[inline(always)]
    fn fall_back_to_min_level(&mut self) {
        for i in 0..self.best.len() {
            if self.best[i] == f64::INFINITY && self.best_level[i] < f64::INFINITY {
                self.best[i] = self.cost_at_level[i];
                self.arg[i] = self.arg_level[i];
            }
        }
    }
}

/// Level-set fast path for one input over a row whose next values in dimensions 1.. are fixed
/// and inside the box. The level is the exact final-window distance where `row.level_table` is
/// `None` (`row.window`: the window of dimension 0 and the level of the others); otherwise it
/// comes from the table, extended outside the box by the distance to it. Returns whether a NaN
/// was seen. With `isa` (the fast kernel) the work is done by [`level_row_fused`], else by the
/// reference kernel's two passes.
#[inline(always)]
fn level_row_fast(isa: Option<Isa>, row: &simd::LevelRow<'_>, state: &mut LevelBest<'_>) -> bool {
    if let Some(isa) = isa {
        return level_row_fused(isa, row, state);
    }
    let (lo, hi, _, _) = row.axis;
    let (box_tolerance, level_tolerance) = row.limits;
    let (window_lo, window_hi, rest_level) = row.window;
    let n = row.cost.len();
    let (cost, next0) = (row.cost, &row.next0[..n]);
    let top = row.cost_table.len() - 1;
    let mut nan_seen = false;
    let LevelBest {
        index,
        weight,
        best,
        arg,
        best_level,
        arg_level,
        cost_at_level,
    } = state;
    let (index, weight) = (&mut index[..n], &mut weight[..n]);
    // Pass 1 (vectorises): table positions.
    for i in 0..n {
        let y = next0[i];
        let (entry, w) = table_position(row.axis, y);
        index[i] = entry;
        weight[i] = w;
        nan_seen |= y.is_nan();
    }
    // Pass 2: lookups and running optima.
    for i in 0..n {
        let c = cost[i];
        let y = next0[i];
        nan_seen |= c.is_nan();
        let feasible = c < f64::INFINITY;
        let entry = index[i] as usize;
        let w = weight[i];
        let [a, b] = row.cost_table[entry.min(top)];
        let total = c + (a + w * b);
        let outside = (lo - y).max(y - hi).max(0.0);
        let lv = match row.level_table {
            None => (window_lo - y).max(y - window_hi).max(rest_level),
            Some(table) => {
                let [la, lb] = table[entry.min(table.len() - 1)];
                la + w * lb + outside
            }
        };
        if feasible & (lv < best_level[i]) {
            arg_level[i] = row.flat;
            cost_at_level[i] = total;
            best_level[i] = lv;
        }
        if feasible & (outside <= box_tolerance) & (lv <= level_tolerance) & (total < best[i]) {
            arg[i] = row.flat;
            best[i] = total;
        }
    }
    nan_seen
}

/// The fast kernel's form of [`level_row_fast`]: one pass, selects instead of branches, the table
/// position by a plain cast (a vector conversion once compiled for AVX2/AVX-512), the lookups as
/// gathers. It computes the same values: `t` is clamped to `[0, last]`, where truncation is the
/// floor that `split_position` finds.
#[inline(always)]
pub(crate) fn level_row_fused(
    isa: Isa,
    row: &simd::LevelRow<'_>,
    state: &mut LevelBest<'_>,
) -> bool {
    let n = row.cost.len();
    let mut lanes = state.lanes(n);
    if let Some(nan_seen) = simd::level_row_avx512(isa, row, &mut lanes) {
        return nan_seen;
    }
    if let Some(nan_seen) = simd::level_row_avx2(isa, row, &mut lanes) {
        return nan_seen;
    }
    let (lo, hi, _, _) = row.axis;
    let (window_lo, window_hi, rest_level) = row.window;
    let cost_table = row.cost_table;
    assert!(!cost_table.is_empty() && row.level_table.is_none_or(|t| !t.is_empty()));
    let top = cost_table.len() - 1;
    let mut nan_seen = false;
    for i in 0..n {
        let c = row.cost[i];
        let y = row.next0[i];
        nan_seen |= c.is_nan() | y.is_nan();
        let feasible = c < f64::INFINITY;
        let (entry, w) = table_position(row.axis, y);
        let entry = entry as usize;
        let [a, b] = cost_table[entry.min(top)];
        let total = c + (a + w * b);
        let outside = (lo - y).max(y - hi).max(0.0);
        let lv = match row.level_table {
            None => (window_lo - y).max(y - window_hi).max(rest_level),
            Some(table) => {
                let [la, lb] = table[entry.min(table.len() - 1)];
                la + w * lb + outside
            }
        };
        lanes.record(i, row.flat, feasible, total, lv, outside, row.limits);
    }
    nan_seen
}

/// Refines a boundary point between a grid point where `g >= 0` (feasible side) and one where
/// `g < 0`, with Illinois-modified regula falsi (bisection while a side has no finite value), and
/// returns the last point found with `g >= 0`.
fn refine_boundary(
    feasible: (f64, f64),
    infeasible: (f64, f64),
    iterations: usize,
    mut g: impl FnMut(f64) -> Result<f64, DpError>,
) -> Result<f64, DpError> {
    let (mut xf, mut gf) = feasible;
    let (mut xi, mut gi) = infeasible;
    // Which side moved last: +1 feasible, -1 infeasible; Illinois halves the stale side.
    let mut last_side = 0i8;
    for _ in 0..iterations {
        let mut x = if gf.is_finite() && gi.is_finite() && gf != gi {
            (xi * gf - xf * gi) / (gf - gi)
        } else {
            0.5 * (xf + xi)
        };
        let (lo, hi) = if xf < xi { (xf, xi) } else { (xi, xf) };
        if !(x > lo && x < hi) {
            x = 0.5 * (xf + xi);
        }
        let gx = g(x)?;
        if gx >= 0.0 {
            xf = x;
            gf = gx;
            if last_side == 1 && gi.is_finite() {
                gi *= 0.5;
            }
            last_side = 1;
            if gx == 0.0 {
                break;
            }
        } else {
            xi = x;
            gi = gx;
            if last_side == -1 && gf.is_finite() {
                gf *= 0.5;
            }
            last_side = -1;
        }
    }
    Ok(xf)
}

fn progress_bar(on: bool, stages: usize) -> ProgressBar {
    if !on {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(stages as u64), ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("DP backward [{bar:40}] {pos}/{len} stages, eta {eta}")
    {
        bar.set_style(style);
    }
    bar
}

/// The row, if only one of a stage's rows is to be solved (see `Solver::row_representatives`).
fn single_row(representatives: &[usize]) -> Option<usize> {
    let mut solved = (0..representatives.len()).filter(|&row| representatives[row] == row);
    match (solved.next(), solved.next()) {
        (Some(row), None) => Some(row),
        _ => None,
    }
}

/// Solves the rows of a stage that `representatives` marks as their own (`rows`: the marks and
/// the states a row) by `solve_row(scratch, row, parts, args)`, `parts` the row's parts of every
/// per-state array in `values`: on the calling thread with `own` when there is one (most stages
/// of the concurrent model: no thread to wake), else in parallel over rows; then copies them to
/// the rows that share them.
fn solve_rows<const NX: usize, const V: usize>(
    (representatives, n0): (&[usize], usize),
    mut values: [&mut [f64]; V],
    args: &mut [u32],
    own: &mut Scratch<NX>,
    solve_row: impl Fn(&mut Scratch<NX>, usize, [&mut [f64]; V], &mut [u32]) -> Result<(), DpError>
    + Sync,
) -> Result<(), DpError> {
    if let Some(row) = single_row(representatives) {
        let span = row * n0..(row + 1) * n0;
        let parts = values.each_mut().map(|v| &mut v[span.clone()]);
        solve_row(own, row, parts, &mut args[span])?;
    } else {
        let mut chunks = values.each_mut().map(|v| v.chunks_mut(n0));
        let rows: Vec<_> = args
            .chunks_mut(n0)
            .map(|arg_row| {
                (
                    chunks
                        .each_mut()
                        .map(|c| c.next().expect("n0 states a row")),
                    arg_row,
                )
            })
            .collect();
        rows.into_par_iter().enumerate().try_for_each_init(
            || Scratch::new(n0),
            |scratch, (row, (parts, arg_row))| {
                // A row sharing another's key is copied afterwards.
                if representatives[row] != row {
                    return Ok(());
                }
                solve_row(scratch, row, parts, arg_row)
            },
        )?;
    }
    copy_shared_rows(representatives, n0, &mut values, args);
    Ok(())
}

/// Copies the results of each representative row (see `Solver::row_representatives`) to the
/// rows that share it, in every per-state array of the stage (`n0` states a row).
fn copy_shared_rows(
    representatives: &[usize],
    n0: usize,
    values: &mut [&mut [f64]],
    args: &mut [u32],
) {
    for (row, &from) in representatives.iter().enumerate() {
        if from != row {
            let (src, dst) = (from * n0..(from + 1) * n0, row * n0);
            for v in values.iter_mut() {
                v.copy_within(src.clone(), dst);
            }
            args.copy_within(src, dst);
        }
    }
}

/// A boundary line's point at one stage: its state, cost-to-go and input (`None`: no feasible
/// input there).
struct LineEnd {
    x: f64,
    cost: f64,
    input: Option<usize>,
}

/// The boundary-line method's row kernel for one stage, over the grid of dimension 0 or at
/// single states (counting the latter's evaluations).
struct LineProbe<'a, const NX: usize, const NU: usize, M: Model<NX, NU>> {
    ctx: StageCtx<'a, NX, NU, M>,
    next_cost: LineCost<'a>,
    reach_box: (f64, f64),
    /// Buffers of the single-state evaluations.
    scratch: Scratch<NX>,
    evaluations: u64,
}

impl<const NX: usize, const NU: usize, M: Model<NX, NU>> LineProbe<'_, NX, NU, M> {
    /// The minimum and the reachable range of dimension 0 for every state in `x0`.
    fn row(&self, x0: &[f64], scratch: &mut Scratch<NX>) -> Result<(), DpError> {
        line_row(&self.ctx, &self.next_cost, self.reach_box, x0, scratch)
    }

    /// At the state `x`: the minimum, its input, and the highest and lowest next value of
    /// dimension 0 reached.
    fn at(&mut self, x: f64) -> Result<(f64, u32, f64, f64), DpError> {
        self.evaluations += self.ctx.inputs.len() as u64;
        line_row(
            &self.ctx,
            &self.next_cost,
            self.reach_box,
            &[x],
            &mut self.scratch,
        )?;
        let s = &self.scratch;
        Ok((s.best[0], s.arg(0) as u32, s.reach_max[0], s.reach_min[0]))
    }
}

/// The minimum over the inputs at the single state `x` (the forward pass of the penalty and the
/// boundary-line method).
fn min_at<const NX: usize, const NU: usize, M: Model<NX, NU>, C: NextCost<NX>>(
    ctx: &StageCtx<'_, NX, NU, M>,
    x: &[f64; NX],
    next_cost: &C,
    scratch: &mut Scratch<NX>,
) -> Result<(), DpError> {
    with_kernel(
        ctx.isa,
        MinJob::<NX, NU, M, C, false> {
            ctx,
            x0: &x[..1],
            rest: *x,
            next_cost,
            reach_box: (0.0, 0.0),
            scratch,
        },
    )
}

fn line_row<const NX: usize, const NU: usize, M: Model<NX, NU>>(
    ctx: &StageCtx<'_, NX, NU, M>,
    next_cost: &LineCost<'_>,
    reach_box: (f64, f64),
    x0: &[f64],
    scratch: &mut Scratch<NX>,
) -> Result<(), DpError> {
    with_kernel(
        ctx.isa,
        MinJob::<NX, NU, M, _, true> {
            ctx,
            x0,
            rest: [0.0; NX],
            next_cost,
            reach_box,
            scratch,
        },
    )
}

/// Owned per-solve state shared by the phases.
struct Solver<'a, const NX: usize, const NU: usize, M: Model<NX, NU>> {
    problem: &'a Problem<NX, NU>,
    model: &'a M,
    geometry: CellGeometry<NX>,
    grid_x0: Vec<f64>,
    cost_to_go: Vec<f64>,
    level_set: Option<Vec<f64>>,
    input_map: Option<Vec<f32>>,
    lines: BoundaryLines,
    stats: SolveStats,
    box_tolerance: f64,
    level_tolerance: f64,
    isa: Option<Isa>,
    /// Buffers of a stage solved on the calling thread (one distinct row).
    row_scratch: Scratch<NX>,
    /// Buffers of the boundary-line method's single-state evaluations.
    state_scratch: Scratch<NX>,
}

pub(crate) fn solve<const NX: usize, const NU: usize, M: Model<NX, NU>>(
    problem: &Problem<NX, NU>,
    model: &M,
) -> Result<Solution<NX, NU>, DpError> {
    let started = Instant::now();
    let space = &problem.space;
    let len = space.len();
    let stages = problem.stages;
    let min_step = space
        .grids()
        .iter()
        .map(Grid::step)
        .fold(f64::INFINITY, f64::min);
    let is_line = problem.options.boundary == BoundaryMethod::Line;
    let mut solver = Solver {
        problem,
        model,
        geometry: CellGeometry::new(space),
        grid_x0: space.grids()[0].values(),
        cost_to_go: vec![0.0; (stages + 1) * len],
        level_set: (problem.options.boundary == BoundaryMethod::LevelSet)
            .then(|| vec![0.0; (stages + 1) * len]),
        input_map: problem
            .options
            .store_input_map
            .then(|| vec![0.0f32; stages * len * NU]),
        lines: BoundaryLines {
            lower: vec![0.0; if is_line { stages + 1 } else { 0 }],
            upper: vec![0.0; if is_line { stages + 1 } else { 0 }],
            lower_cost: vec![0.0; if is_line { stages + 1 } else { 0 }],
            upper_cost: vec![0.0; if is_line { stages + 1 } else { 0 }],
            lower_input: vec![None; if is_line { stages + 1 } else { 0 }],
            upper_input: vec![None; if is_line { stages + 1 } else { 0 }],
        },
        stats: SolveStats::default(),
        box_tolerance: BOX_TOLERANCE_STEPS * min_step,
        level_tolerance: BOX_TOLERANCE_STEPS * min_step,
        isa: (problem.options.kernel == Kernel::Fast).then(Isa::detect),
        row_scratch: Scratch::new(space.grids()[0].len()),
        state_scratch: Scratch::new(1),
    };
    let backward_started = Instant::now();
    let prefault = solver.prefault();
    // The pages come in on a pool thread while the backward pass runs (on the calling thread
    // for most stages); the scope ends with both.
    rayon::scope(|scope| {
        scope.spawn(|_| prefault.run());
        solver.terminal();
        solver.backward()
    })?;
    solver.stats.backward_s = backward_started.elapsed().as_secs_f64();
    let cost_to_go_at_start = solver.check_start()?;
    let forward_started = Instant::now();
    let trace = solver.forward()?;
    solver.stats.forward_s = forward_started.elapsed().as_secs_f64();
    solver.stats.total_s = started.elapsed().as_secs_f64();
    let Solver {
        cost_to_go,
        level_set,
        input_map,
        lines,
        stats,
        ..
    } = solver;
    let final_state = trace.states[stages];
    let final_state_in_window = (0..NX).all(|d| {
        let w = problem.final_window[d];
        let tolerance = BOX_TOLERANCE_STEPS * space.grids()[d].step();
        final_state[d] >= w.lo - tolerance && final_state[d] <= w.hi + tolerance
    });
    Ok(Solution {
        cost: trace.stage_costs.iter().sum(),
        cost_to_go_at_start,
        states: trace.states,
        inputs: trace.inputs,
        stage_costs: trace.stage_costs,
        final_state_in_window,
        maps: ValueMaps {
            space: space.clone(),
            stages,
            cost_to_go,
            level_set,
            input_map,
            lines: is_line.then_some(lines),
        },
        stats,
    })
}

struct Trace<const NX: usize, const NU: usize> {
    states: Vec<[f64; NX]>,
    inputs: Vec<[f64; NU]>,
    stage_costs: Vec<f64>,
}

impl<const NX: usize, const NU: usize, M: Model<NX, NU>> Solver<'_, NX, NU, M> {
    fn space(&self) -> &StateSpace<NX> {
        &self.problem.space
    }

    fn penalty(&self) -> f64 {
        self.problem.options.penalty
    }

    /// Per row of stage `k`, the row whose results it shares ([`Model::row_key`]): the first
    /// row with its key, or itself. The reference kernel solves every row.
    fn row_representatives(&self, k: usize, stage: &M::Stage) -> Vec<usize> {
        let space = self.space();
        let rows = space.rows();
        if self.isa.is_none() {
            return (0..rows).collect();
        }
        let mut first = std::collections::HashMap::new();
        (0..rows)
            .map(
                |row| match self.model.row_key(stage, k, space.row_rest(row)) {
                    Some(key) => *first.entry(key).or_insert(row),
                    None => row,
                },
            )
            .collect()
    }

    /// The per-stage arrays of the backward pass, to fault in ahead of it (see `memory`).
    fn prefault(&self) -> memory::Prefault {
        let len = self.space().len();
        let mut prefault = memory::Prefault::new(self.problem.stages);
        prefault.add(&self.cost_to_go, len);
        if let Some(levels) = &self.level_set {
            prefault.add(levels, len);
        }
        if let Some(map) = &self.input_map {
            prefault.add(map, len * NU);
        }
        prefault
    }

    fn grid0(&self) -> Grid {
        self.space().grids()[0]
    }

    /// `J_N` (and `L_N`, and the lines at `N`).
    fn terminal(&mut self) {
        let len = self.space().len();
        let stages = self.problem.stages;
        let window = self.problem.final_window;
        let penalty = self.penalty();
        let method = self.problem.options.boundary;
        let tolerances: [f64; NX] =
            std::array::from_fn(|d| BOX_TOLERANCE_STEPS * self.space().grids()[d].step());
        for flat in 0..len {
            let x = self.space().state(flat);
            let inside = (0..NX).all(|d| {
                x[d] >= window[d].lo - tolerances[d] && x[d] <= window[d].hi + tolerances[d]
            });
            self.cost_to_go[stages * len + flat] = match method {
                BoundaryMethod::LevelSet => 0.0,
                _ if inside => 0.0,
                _ => penalty,
            };
            if let Some(levels) = self.level_set.as_mut() {
                levels[stages * len + flat] = (0..NX)
                    .map(|d| window[d].level(x[d]))
                    .fold(f64::NEG_INFINITY, f64::max);
            }
        }
        if method == BoundaryMethod::Line {
            self.lines.lower[stages] = window[0].lo;
            self.lines.upper[stages] = window[0].hi;
        }
    }

    fn backward(&mut self) -> Result<(), DpError> {
        let stages = self.problem.stages;
        let len = self.space().len();
        let n_inputs = self.problem.inputs.len() as u64;
        let bar = progress_bar(self.problem.options.progress, stages);
        let mut args = vec![0u32; len];
        for k in (0..stages).rev() {
            let stage = self.model.prepare(k, &self.problem.inputs);
            match self.problem.options.boundary {
                BoundaryMethod::None => self.stage_penalty(k, &stage, &mut args)?,
                BoundaryMethod::LevelSet => self.stage_level_set(k, &stage, &mut args)?,
                BoundaryMethod::Line => self.stage_line(k, &stage)?,
            }
            self.stats.backward_evaluations += len as u64 * n_inputs;
            if self.problem.options.boundary != BoundaryMethod::Line {
                self.store_inputs(k, &args);
            }
            bar.inc(1);
        }
        bar.finish_and_clear();
        Ok(())
    }

    fn store_inputs(&mut self, k: usize, args: &[u32]) {
        let len = self.space().len();
        let inputs = &self.problem.inputs;
        if let Some(map) = self.input_map.as_mut() {
            let stage_map = &mut map[k * len * NU..(k + 1) * len * NU];
            for (values, &flat) in stage_map.chunks_exact_mut(NU).zip(args) {
                let u = inputs.value(flat as usize);
                for d in 0..NU {
                    values[d] = u[d] as f32;
                }
            }
        }
    }

    /// One backward stage of the penalty method, in parallel over rows.
    fn stage_penalty(
        &mut self,
        k: usize,
        stage: &M::Stage,
        args: &mut [u32],
    ) -> Result<(), DpError> {
        let len = self.space().len();
        let n0 = self.grid0().len();
        let penalty = self.penalty();
        let representatives = self.row_representatives(k, stage);
        let (cost_now, next_values) = stage_and_next(&mut self.cost_to_go, k, len);
        let cost_cells = LazyCells::new(&self.geometry, next_values);
        let next_cost = CellCost {
            geometry: &self.geometry,
            cells: &cost_cells,
            values: next_values,
        };
        let ctx = StageCtx::new(self.model, self.problem, &self.geometry, self.isa, stage, k);
        let space = &self.problem.space;
        let x0 = &self.grid_x0;
        let solve_row = |scratch: &mut Scratch<NX>,
                         row: usize,
                         [cost_row]: [&mut [f64]; 1],
                         arg_row: &mut [u32]|
         -> Result<(), DpError> {
            with_kernel(
                ctx.isa,
                MinJob::<NX, NU, M, _, false> {
                    ctx: &ctx,
                    x0,
                    rest: space.row_rest(row),
                    next_cost: &next_cost,
                    reach_box: (0.0, 0.0),
                    scratch,
                },
            )?;
            for i in 0..n0 {
                cost_row[i] = scratch.best[i].min(penalty);
                arg_row[i] = scratch.arg(i) as u32;
            }
            Ok(())
        };
        let rows = (&representatives[..], n0);
        let own = &mut self.row_scratch;
        solve_rows(rows, [&mut *cost_now], args, own, solve_row)?;
        if cost_now.iter().all(|&j| j >= penalty) {
            return Err(DpError::Infeasible {
                stage: k,
                reason: format!("no grid state of stage {k} can reach the final window"),
            });
        }
        Ok(())
    }

    /// One backward stage of the level-set method, in parallel over rows.
    fn stage_level_set(
        &mut self,
        k: usize,
        stage: &M::Stage,
        args: &mut [u32],
    ) -> Result<(), DpError> {
        let len = self.space().len();
        let n0 = self.grid0().len();
        let penalty = self.penalty();
        let stages = self.problem.stages;
        let representatives = self.row_representatives(k, stage);
        let (cost_now, next_values) = stage_and_next(&mut self.cost_to_go, k, len);
        let cost_cells = LazyCells::new(&self.geometry, next_values);
        let Some(levels) = self.level_set.as_mut() else {
            return Err(DpError::InvalidOption("level-set storage missing"));
        };
        let (level_now, level_next) = stage_and_next(levels, k, len);
        let level_cells = LazyCells::new(&self.geometry, level_next);
        let ctx = StageCtx::new(self.model, self.problem, &self.geometry, self.isa, stage, k);
        let space = &self.problem.space;
        let x0 = &self.grid_x0;
        let tolerances = (self.box_tolerance, self.level_tolerance);
        // The last stage checks the window exactly rather than through the grid.
        let level = if k + 1 == stages {
            LevelSource::Window(self.problem.final_window)
        } else {
            LevelSource::Grid {
                cells: &level_cells,
                values: level_next,
            }
        };
        let solve_row = |scratch: &mut Scratch<NX>,
                         row: usize,
                         [cost_row, level_row]: [&mut [f64]; 2],
                         arg_row: &mut [u32]|
         -> Result<(), DpError> {
            with_kernel(
                ctx.isa,
                LevelJob {
                    ctx: &ctx,
                    x0,
                    rest: space.row_rest(row),
                    cost_cells: &cost_cells,
                    cost_values: next_values,
                    level: &level,
                    tolerances,
                    scratch,
                },
            )?;
            for i in 0..n0 {
                cost_row[i] = scratch.best[i].min(penalty);
                level_row[i] = scratch.best_level[i].min(penalty);
                arg_row[i] = scratch.arg(i) as u32;
            }
            Ok(())
        };
        let rows = (&representatives[..], n0);
        let values = [&mut *cost_now, &mut *level_now];
        solve_rows(rows, values, args, &mut self.row_scratch, solve_row)?;
        if level_now.iter().all(|&l| l > self.level_tolerance) {
            return Err(DpError::Infeasible {
                stage: k,
                reason: format!(
                    "the final window is reachable from no grid state of stage {k} (level set > 0 everywhere){}",
                    self.narrow_window_hint()
                ),
            });
        }
        Ok(())
    }

    /// A hint for an infeasible level-set solve whose window is narrower than two grid steps in
    /// some dimension: the level set is interpolated linearly, such a window has no grid point
    /// of negative level, and interpolation errors then read as "unreachable".
    fn narrow_window_hint(&self) -> String {
        let grids = self.space().grids();
        let narrow: Vec<String> = (0..NX)
            .filter(|&d| {
                let w = self.problem.final_window[d];
                w.hi - w.lo < 2.0 * grids[d].step() * (1.0 - 1e-9)
            })
            .map(|d| format!("state {d}"))
            .collect();
        if narrow.is_empty() {
            String::new()
        } else {
            format!(
                "; note: the final window of {} spans less than two grid steps, which the level-set method cannot resolve: refine that grid or widen the window",
                narrow.join(", ")
            )
        }
    }

    fn line_cost<'s>(&self, values: &'s [f64], k: usize) -> LineCost<'s> {
        LineCost::new(
            values,
            self.grid0(),
            LinePoint {
                x: self.lines.lower[k],
                cost: self.lines.lower_cost[k],
            },
            LinePoint {
                x: self.lines.upper[k],
                cost: self.lines.upper_cost[k],
            },
        )
    }

    /// One backward stage of the boundary-line method (one state, one row, serial): the grid
    /// evaluation gives the cost-to-go and the reachable range of every grid state; the lines of
    /// stage `k` are then located between grid points and refined by single-state evaluations.
    fn stage_line(&mut self, k: usize, stage: &M::Stage) -> Result<(), DpError> {
        let len = self.space().len();
        let grid = self.grid0();
        let tolerance = BOX_TOLERANCE_STEPS * grid.step();
        let next_values = self.cost_to_go[(k + 1) * len..(k + 2) * len].to_vec();
        let mut probe = LineProbe {
            ctx: StageCtx::new(self.model, self.problem, &self.geometry, self.isa, stage, k),
            next_cost: self.line_cost(&next_values, k + 1),
            reach_box: (grid.lo() - tolerance, grid.hi() + tolerance),
            // The solver's buffers, lent for the stage: no allocation per stage.
            scratch: std::mem::replace(&mut self.state_scratch, Scratch::new(0)),
            evaluations: 0,
        };
        let mut scratch = std::mem::replace(&mut self.row_scratch, Scratch::new(0));
        probe.row(&self.grid_x0, &mut scratch)?;
        let boundary_started = Instant::now();
        let (lower, upper) = self.line_points(k, &scratch, &mut probe)?;
        self.stats.boundary_evaluations += probe.evaluations;
        self.state_scratch = probe.scratch;
        self.stats.boundary_s += boundary_started.elapsed().as_secs_f64();
        self.lines.lower[k] = lower.x;
        self.lines.upper[k] = upper.x;
        self.lines.lower_cost[k] = lower.cost;
        self.lines.upper_cost[k] = upper.cost;
        self.lines.lower_input[k] = lower.input;
        self.lines.upper_input[k] = upper.input;
        self.line_stage_on_grid(k, &scratch, &lower, &upper);
        self.row_scratch = scratch;
        Ok(())
    }

    /// The lower and upper line points of stage `k`, from the grid evaluation in `scratch`
    /// (reachable ranges) refined between grid points with `probe`.
    fn line_points(
        &self,
        k: usize,
        scratch: &Scratch<NX>,
        probe: &mut LineProbe<'_, NX, NU, M>,
    ) -> Result<(LineEnd, LineEnd), DpError> {
        let grid = self.grid0();
        let n = grid.len();
        let tolerance = BOX_TOLERANCE_STEPS * grid.step();
        let iterations = self.problem.options.line_iterations;
        let target_lower = self.lines.lower[k + 1];
        let target_upper = self.lines.upper[k + 1];
        let vanished = |which: &str| DpError::Infeasible {
            stage: k,
            reason: format!(
                "no state of stage {k} reaches the {which} boundary of stage {}",
                k + 1
            ),
        };
        // Lower line: the smallest state whose highest reachable next state is on or above the
        // lower line of the next stage.
        let first = (0..n)
            .find(|&i| scratch.reach_max[i] >= target_lower - tolerance)
            .ok_or_else(|| vanished("lower"))?;
        let lower_x = if first == 0 {
            grid.lo()
        } else {
            refine_boundary(
                (grid.value(first), scratch.reach_max[first] - target_lower),
                (
                    grid.value(first - 1),
                    scratch.reach_max[first - 1] - target_lower,
                ),
                iterations,
                |x| Ok(probe.at(x)?.2 - target_lower),
            )?
        };
        // Upper line, mirrored.
        let last = (0..n)
            .rev()
            .find(|&i| scratch.reach_min[i] <= target_upper + tolerance)
            .ok_or_else(|| vanished("upper"))?;
        let upper_x = if last + 1 == n {
            grid.hi()
        } else {
            refine_boundary(
                (grid.value(last), target_upper - scratch.reach_min[last]),
                (
                    grid.value(last + 1),
                    target_upper - scratch.reach_min[last + 1],
                ),
                iterations,
                |x| Ok(target_upper - probe.at(x)?.3),
            )?
        };
        if lower_x > upper_x + tolerance {
            return Err(DpError::Infeasible {
                stage: k,
                reason: format!(
                    "the boundary lines cross at stage {k} (lower {lower_x}, upper {upper_x})"
                ),
            });
        }
        let penalty = self.penalty();
        let mut line_end = |x: f64| -> Result<LineEnd, DpError> {
            let (best, arg, _, _) = probe.at(x)?;
            Ok(LineEnd {
                x,
                cost: if best < penalty { best } else { penalty },
                input: (best < f64::INFINITY).then_some(arg as usize),
            })
        };
        let lower = line_end(lower_x)?;
        let upper = line_end(upper_x)?;
        Ok((lower, upper))
    }

    /// Cost-to-go and inputs of stage `k` on the grid: infeasible outside the lines; inside, the
    /// grid minimum in `scratch`, or (no discrete input lands between the next lines) the value
    /// on the segment joining the two line points.
    fn line_stage_on_grid(
        &mut self,
        k: usize,
        scratch: &Scratch<NX>,
        lower: &LineEnd,
        upper: &LineEnd,
    ) {
        let len = self.space().len();
        let grid = self.grid0();
        let tolerance = BOX_TOLERANCE_STEPS * grid.step();
        let penalty = self.penalty();
        let inputs = &self.problem.inputs;
        let input_of =
            |flat: Option<usize>, fallback: usize| inputs.value(flat.unwrap_or(fallback));
        let lower_u = input_of(lower.input, 0);
        let upper_u = input_of(upper.input, inputs.len() - 1);
        let span = upper.x - lower.x;
        let cost_now = &mut self.cost_to_go[k * len..(k + 1) * len];
        let mut stage_map = self
            .input_map
            .as_mut()
            .map(|map| &mut map[k * len * NU..(k + 1) * len * NU]);
        for i in 0..grid.len() {
            let x = grid.value(i);
            let (cost, u) = if x < lower.x - tolerance {
                (penalty, lower_u)
            } else if x > upper.x + tolerance {
                (penalty, upper_u)
            } else if scratch.best[i] < penalty {
                (scratch.best[i], inputs.value(scratch.arg(i)))
            } else {
                let w = if span > 0.0 {
                    ((x - lower.x) / span).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let u: [f64; NU] =
                    std::array::from_fn(|d| lower_u[d] + w * (upper_u[d] - lower_u[d]));
                (lower.cost + w * (upper.cost - lower.cost), u)
            };
            cost_now[i] = cost;
            if let Some(map) = stage_map.as_mut() {
                for d in 0..NU {
                    map[i * NU + d] = u[d] as f32;
                }
            }
        }
    }

    /// Cost-to-go at the initial state; an error if the initial state is infeasible.
    fn check_start(&self) -> Result<f64, DpError> {
        let x0 = self.problem.initial_state;
        let len = self.space().len();
        let penalty = self.penalty();
        let costs = &self.cost_to_go[..len];
        match self.problem.options.boundary {
            BoundaryMethod::None => {
                let j = self.space().interpolate(costs, &x0);
                if j >= penalty {
                    return Err(DpError::Infeasible {
                        stage: 0,
                        reason: format!(
                            "the cost-to-go at the initial state reaches the penalty ({j})"
                        ),
                    });
                }
                Ok(j)
            }
            BoundaryMethod::LevelSet => {
                let levels = self
                    .level_set
                    .as_ref()
                    .ok_or(DpError::InvalidOption("level-set storage missing"))?;
                let level = self.space().interpolate(&levels[..len], &x0);
                if level > self.level_tolerance {
                    return Err(DpError::Infeasible {
                        stage: 0,
                        reason: format!(
                            "the final window cannot be reached from the initial state (level {level}){}",
                            self.narrow_window_hint()
                        ),
                    });
                }
                Ok(self.space().interpolate(costs, &x0))
            }
            BoundaryMethod::Line => {
                let line = self.line_cost(costs, 0);
                let j = line.eval(&[x0[0]]);
                if !j.is_finite() {
                    return Err(DpError::Infeasible {
                        stage: 0,
                        reason: format!(
                            "the initial state {} lies outside the boundary lines [{}, {}]",
                            x0[0], self.lines.lower[0], self.lines.upper[0]
                        ),
                    });
                }
                Ok(j)
            }
        }
    }

    /// Evaluates input `u` at the continuous state `x`: (next state, stage cost).
    fn evaluate_at(
        &self,
        stage: &M::Stage,
        k: usize,
        u: InputRef<'_, NU>,
        x: &[f64; NX],
    ) -> ([f64; NX], f64) {
        let mut next_values = [[0.0f64; 1]; NX];
        let mut cost = [0.0f64; 1];
        {
            let mut out = RowOut {
                next: next_values.each_mut().map(|v| &mut v[..]),
                cost: &mut cost[..],
            };
            self.model.eval_row(
                stage,
                k,
                u,
                Row {
                    x0: &x[..1],
                    rest: *x,
                },
                &mut out,
            );
        }
        (std::array::from_fn(|d| next_values[d][0]), cost[0])
    }

    /// Interpolates the stored input map of stage `k` at `x`.
    fn interpolated_input(&self, k: usize, x: &[f64; NX]) -> Option<[f64; NU]> {
        let map = self.input_map.as_ref()?;
        let len = self.space().len();
        let stage_map = &map[k * len * NU..(k + 1) * len * NU];
        let mut u = [0.0; NU];
        for (d, value) in u.iter_mut().enumerate() {
            let field: Vec<f64> = stage_map
                .iter()
                .skip(d)
                .step_by(NU)
                .map(|&v| f64::from(v))
                .collect();
            *value = if self.problem.options.boundary == BoundaryMethod::Line {
                let inputs = &self.problem.inputs;
                let lower = inputs.value(self.lines.lower_input[k].unwrap_or(0))[d];
                let upper = inputs.value(self.lines.upper_input[k].unwrap_or(inputs.len() - 1))[d];
                self.line_cost(&field, k)
                    .interpolate_field(&field, lower, upper, x[0])
            } else {
                self.space().interpolate(&field, x)
            };
        }
        Some(u)
    }

    /// Whether an input that led from stage `k` to `next` with `cost` is acceptable for the
    /// interpolated-map forward pass.
    fn acceptable(&self, k: usize, next: &[f64; NX], cost: f64) -> bool {
        if !cost.is_finite() || !self.space().contains(next) {
            return false;
        }
        let len = self.space().len();
        match self.problem.options.boundary {
            BoundaryMethod::None => true,
            BoundaryMethod::Line => {
                let values = &self.cost_to_go[(k + 1) * len..(k + 2) * len];
                self.line_cost(values, k + 1).inside(next[0])
            }
            BoundaryMethod::LevelSet => {
                let level = if k + 1 == self.problem.stages {
                    (0..NX)
                        .map(|d| self.problem.final_window[d].level(next[d]))
                        .fold(f64::NEG_INFINITY, f64::max)
                } else {
                    match self.level_set.as_ref() {
                        Some(levels) => self
                            .space()
                            .interpolate(&levels[(k + 1) * len..(k + 2) * len], next),
                        None => f64::INFINITY,
                    }
                };
                level <= self.level_tolerance
            }
        }
    }

    /// Picks the best grid input at the continuous state `x` of stage `k`.
    fn best_input_at(
        &mut self,
        k: usize,
        stage: &M::Stage,
        x: &[f64; NX],
        scratch: &mut Scratch<NX>,
    ) -> Result<usize, DpError> {
        let len = self.space().len();
        let n_inputs = self.problem.inputs.len() as u64;
        let ctx = StageCtx::new(self.model, self.problem, &self.geometry, self.isa, stage, k);
        let next_values = &self.cost_to_go[(k + 1) * len..(k + 2) * len];
        let no_input = || DpError::Infeasible {
            stage: k,
            reason: format!("no feasible input at the state {x:?} reached at stage {k}"),
        };
        let cost_cells = LazyCells::new(&self.geometry, next_values);
        match self.problem.options.boundary {
            BoundaryMethod::None => {
                let next_cost = CellCost {
                    geometry: &self.geometry,
                    cells: &cost_cells,
                    values: next_values,
                };
                min_at(&ctx, x, &next_cost, scratch)?;
            }
            BoundaryMethod::Line => {
                min_at(&ctx, x, &self.line_cost(next_values, k + 1), scratch)?;
            }
            BoundaryMethod::LevelSet => {
                let tolerances = (self.box_tolerance, self.level_tolerance);
                let levels = self
                    .level_set
                    .as_ref()
                    .ok_or(DpError::InvalidOption("level-set storage missing"))?;
                let level_next = &levels[(k + 1) * len..(k + 2) * len];
                let level_cells = LazyCells::new(&self.geometry, level_next);
                let level = if k + 1 == self.problem.stages {
                    LevelSource::Window(self.problem.final_window)
                } else {
                    LevelSource::Grid {
                        cells: &level_cells,
                        values: level_next,
                    }
                };
                with_kernel(
                    ctx.isa,
                    LevelJob {
                        ctx: &ctx,
                        x0: &x[..1],
                        rest: *x,
                        cost_cells: &cost_cells,
                        cost_values: next_values,
                        level: &level,
                        tolerances,
                        scratch,
                    },
                )?;
            }
        }
        self.stats.forward_evaluations += n_inputs;
        if scratch.best[0] == f64::INFINITY {
            return Err(no_input());
        }
        Ok(scratch.arg(0))
    }

    fn forward(&mut self) -> Result<Trace<NX, NU>, DpError> {
        let stages = self.problem.stages;
        let mut x = self.problem.initial_state;
        let mut trace = Trace {
            states: Vec::with_capacity(stages + 1),
            inputs: Vec::with_capacity(stages),
            stage_costs: Vec::with_capacity(stages),
        };
        trace.states.push(x);
        let mut scratch = Scratch::<NX>::new(1);
        for k in 0..stages {
            let mut chosen = None;
            if self.problem.options.forward == ForwardMode::InterpolateMap
                && let Some(u) = self.interpolated_input(k, &x)
            {
                let single = InputSet::single(u);
                let stage = self.model.prepare(k, &single);
                let (next, cost) = self.evaluate_at(&stage, k, single.get(0), &x);
                self.stats.forward_evaluations += 1;
                if self.acceptable(k, &next, cost) {
                    chosen = Some((u, next, cost));
                } else {
                    self.stats.forward_fallbacks += 1;
                }
            }
            let (u, next, cost) = match chosen {
                Some(choice) => choice,
                None => {
                    let stage = self.model.prepare(k, &self.problem.inputs);
                    let flat = self.best_input_at(k, &stage, &x, &mut scratch)?;
                    let u = self.problem.inputs.get(flat);
                    let (next, cost) = self.evaluate_at(&stage, k, u, &x);
                    // The level-set method's least-infeasible input (where no input is admissible
                    // at the continuous state) may leave the grid box: a trace through it breaks
                    // the state bounds, so there is no feasible path from here. (An interpolated
                    // input has passed `acceptable`, which checks the same.)
                    if !self.space().contains(&next) {
                        return Err(DpError::Infeasible {
                            stage: k,
                            reason: format!(
                                "no input at the state {x:?} reached at stage {k} keeps the next \
                                 state in the grid (the least infeasible one leads to {next:?})"
                            ),
                        });
                    }
                    (*u.value, next, cost)
                }
            };
            if cost.is_nan() || next.iter().any(|v| v.is_nan()) {
                return Err(DpError::ModelNaN {
                    stage: k,
                    input_flat: 0,
                    input: u.to_vec(),
                    quantity: if cost.is_nan() {
                        "stage cost"
                    } else {
                        "next state"
                    },
                });
            }
            trace.inputs.push(u);
            trace.stage_costs.push(cost);
            x = next;
            trace.states.push(x);
        }
        Ok(trace)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_position_is_floor_and_fraction() {
        for s in [
            0.0, 0.25, 0.5, 0.999, 1.0, 1.5, 2.0, 2.5, 3.0, 59.0, 60.0, 60.75, 62.25,
        ] {
            let (entry, weight) = split_position(s);
            assert_eq!(f64::from(entry), s.floor(), "s = {s}");
            assert!((weight - (s - s.floor())).abs() < 1e-15, "s = {s}");
        }
    }

    /// Runs one level-set row update with `isa` (`None`: the reference two-pass loop) over
    /// three inputs and returns the five running optima and the NaN flag.
    fn level_rows<const WINDOW: bool>(
        isa: Option<Isa>,
        rows: &[(Vec<f64>, Vec<f64>)],
        tables: &LevelTables<'_>,
    ) -> ([Vec<f64>; 5], bool) {
        let n = rows[0].0.len();
        let mut lanes: [Vec<f64>; 5] = std::array::from_fn(|_| vec![f64::INFINITY; n]);
        let (mut index, mut weight) = (vec![0u32; n], vec![0.0; n]);
        let mut nan = false;
        for (flat, (cost, next0)) in rows.iter().enumerate() {
            let mut state = LevelBest::over(&mut lanes, &mut index, &mut weight);
            let row = simd::LevelRow {
                cost,
                next0,
                flat: flat as f64,
                axis: (0.4, 0.7, (n - 1) as f64 / 0.3, (n - 1) as f64),
                limits: (1e-4, 1e-4),
                cost_table: tables.cost,
                level_table: (!WINDOW).then_some(tables.level),
                window: (0.55, 0.56, -0.01),
            };
            nan |= level_row_fast(isa, &row, &mut state);
        }
        (lanes, nan)
    }

    #[test]
    fn every_level_row_update_matches_the_reference_bit_for_bit() {
        // Pseudo-random rows of every length up to 70 (tails of every width), next states
        // inside, on and outside the box, infeasible pairs and a NaN next state.
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in 1..=70 {
            let table: Vec<[f64; 2]> = (0..n).map(|_| [uniform(), uniform() - 0.5]).collect();
            let level: Vec<[f64; 2]> = (0..n).map(|_| [uniform() - 0.5, 0.1 * uniform()]).collect();
            let tables = LevelTables {
                cost: &table,
                level: &level,
            };
            let rows: Vec<(Vec<f64>, Vec<f64>)> = (0..3)
                .map(|_| {
                    let cost = (0..n)
                        .map(|_| {
                            if uniform() < 0.2 {
                                f64::INFINITY
                            } else {
                                uniform()
                            }
                        })
                        .collect();
                    let next0 = (0..n)
                        .map(|i| match i % 11 {
                            3 => 0.4,
                            5 => 0.7,
                            7 => 0.35 + 0.4 * uniform(),
                            _ => 0.4 + 0.3 * uniform(),
                        })
                        .collect();
                    (cost, next0)
                })
                .collect();
            let mut with_nan = rows.clone();
            with_nan[1].1[n / 2] = f64::NAN;
            for rows in [&rows, &with_nan] {
                let reference = (
                    level_rows::<false>(None, rows, &tables),
                    level_rows::<true>(None, rows, &tables),
                );
                for isa in [Isa::Avx512, Isa::Avx2, Isa::Scalar] {
                    let fast = (
                        level_rows::<false>(Some(isa), rows, &tables),
                        level_rows::<true>(Some(isa), rows, &tables),
                    );
                    for (r, f) in [(&reference.0, &fast.0), (&reference.1, &fast.1)] {
                        assert_eq!(r.1, f.1, "NaN flag, {isa:?}, n = {n}");
                        for (a, b) in r.0.iter().zip(&f.0) {
                            let bits =
                                |v: &Vec<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                            assert_eq!(bits(a), bits(b), "{isa:?}, n = {n}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn refine_boundary_converges_to_the_feasible_side() {
        // g(x) = x^2 - 2 on [1, 2]: root sqrt(2), feasible where g >= 0.
        let root = 2f64.sqrt();
        let x = refine_boundary((2.0, 2.0), (1.0, -1.0), 8, |x| Ok(x * x - 2.0)).unwrap();
        assert!(x >= root && x - root < 1e-9, "{x}");
        // Without finite values on the infeasible side it bisects.
        let x = refine_boundary((2.0, 2.0), (1.0, f64::NEG_INFINITY), 20, |x| {
            Ok(if x < root {
                f64::NEG_INFINITY
            } else {
                x - root
            })
        })
        .unwrap();
        assert!(x >= root && x - root < 1e-5, "{x}");
    }
}
