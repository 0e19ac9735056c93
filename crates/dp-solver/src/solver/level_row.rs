//! The row kernel of the level-set method: for every state of a row, the cheapest input that
//! keeps the final window reachable, else the input of least level; one input at a time on the
//! dimension-0 tables (the reference kernel's two passes, or the fast kernel's fused pass with
//! the AVX-512 and AVX2 forms of `simd`) or by interpolation in every dimension.

use crate::error::DpError;
use crate::interp::{
    CellGeometry, LazyCells, LevelSource, SliceOutcome, cell_value, split_position,
};
use crate::model::{Model, Row};
use crate::simd::{self, Isa, Task};

use super::checks::check_nan;
use super::core::{Scratch, StageCtx, constant_rest, eval_input};

/// [`level_over_inputs`] for one row as a [`Task`].
pub(super) struct LevelJob<'a, 's, const NX: usize, const NU: usize, M: Model<NX, NU>> {
    pub(super) ctx: &'a StageCtx<'a, NX, NU, M>,
    pub(super) x0: &'a [f64],
    pub(super) rest: [f64; NX],
    pub(super) cost_cells: &'a LazyCells<'a, NX>,
    pub(super) cost_values: &'a [f64],
    pub(super) level: &'a LevelSource<'a, NX>,
    pub(super) tolerances: (f64, f64),
    pub(super) scratch: &'s mut Scratch<NX>,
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
