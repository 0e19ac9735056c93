//! The row kernel of the penalty and boundary-line methods: for every state of a row, the
//! minimum over inputs of stage cost plus the next cost-to-go, by the dimension-0 lookup table,
//! the boundary-line row or interpolation in every dimension; and the same at a single state
//! (the forward pass).

use crate::error::DpError;
use crate::grid::BOX_TOLERANCE_STEPS;
use crate::interp::{NextCost, SliceOutcome, split_position};
use crate::model::{Model, Row};
use crate::simd::Task;

use super::checks::check_nan;
use super::core::{Scratch, StageCtx, constant_rest, eval_input, with_kernel};

/// [`min_over_inputs`] for one row as a [`Task`].
pub(super) struct MinJob<
    'a,
    's,
    const NX: usize,
    const NU: usize,
    M: Model<NX, NU>,
    C,
    const TRACK: bool,
> {
    pub(super) ctx: &'a StageCtx<'a, NX, NU, M>,
    pub(super) x0: &'a [f64],
    pub(super) rest: [f64; NX],
    pub(super) next_cost: &'a C,
    pub(super) reach_box: (f64, f64),
    pub(super) scratch: &'s mut Scratch<NX>,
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
        let nan_seen = if outcome == SliceOutcome::Built {
            // Fast path: dimension-0 lookup with sentinels outside the box.
            let row = (cost, next[0], flat);
            let axis = ((lo, inv_step, last), (lower, upper));
            let positions = (&mut index_buffer[..n], &mut weight_buffer[..n]);
            let optima = (&mut *best, &mut *arg);
            min_row_on_table(row, &cost_table[..], axis, positions, optima)
        } else if outcome == SliceOutcome::Outside {
            // Dimensions 1.. leave the box: no state of the row can use this input.
            cost.iter().any(|c| c.is_nan())
        } else if TRACK
            && ctx.isa.is_some()
            && next_cost.eval_dim0_row(next[0], &mut index_buffer[..n], &mut weight_buffer[..n])
        {
            let row = (cost, next[0], flat);
            let line = &weight_buffer[..n];
            let optima = (&mut *best, &mut *arg);
            let reach = (&mut *reach_max, &mut *reach_min);
            min_row_selecting(row, line, reach_box, optima, reach)
        } else {
            let row = (cost, &next, flat);
            let optima = (&mut *best, &mut *arg);
            let reach = (&mut *reach_max, &mut *reach_min);
            min_row_general::<NX, C, TRACK>(row, next_cost, reach_box, optima, reach)
        };
        if nan_seen {
            check_nan(ctx.k, u, cost, &next)?;
        }
    }
    Ok(())
}

/// One input of the penalty kernel on the dimension-0 lookup table of the next cost-to-go, with
/// sentinels outside the box (`axis`: lo, 1/step and last of dimension 0, then the lowest and
/// highest position still inside), in two passes so that the index/weight pass (no memory
/// gather) vectorises. Returns whether a NaN was seen.
#[inline(always)]
fn min_row_on_table(
    (cost, next0, flat): (&[f64], &[f64], f64),
    table: &[[f64; 2]],
    ((lo, inv_step, last), (lower, upper)): ((f64, f64, f64), (f64, f64)),
    (index, weight): (&mut [u32], &mut [f64]),
    (best, arg): (&mut [f64], &mut [f64]),
) -> bool {
    let n = cost.len();
    let mut nan_seen = false;
    let top = table.len() - 1;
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
    nan_seen
}

/// One input of the boundary-line method's row (the fast kernel) in two passes without a branch
/// per state: `line` holds the next cost-to-go of the whole row (`LineCost::eval_row_selecting`),
/// this pass the minimum and the reachable range of dimension 0 within `reach_box`. Returns
/// whether a NaN was seen.
#[inline(always)]
fn min_row_selecting(
    (cost, next0, flat): (&[f64], &[f64], f64),
    line: &[f64],
    reach_box: (f64, f64),
    (best, arg): (&mut [f64], &mut [f64]),
    (reach_max, reach_min): (&mut [f64], &mut [f64]),
) -> bool {
    let n = cost.len();
    let mut nan_seen = false;
    for i in 0..n {
        let (c, y) = (cost[i], next0[i]);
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
    nan_seen
}

/// One input of the penalty and boundary-line kernel by interpolation in every dimension
/// (`C::eval`), state by state; with `TRACK`, the reachable range of dimension 0 within
/// `reach_box` as well. Returns whether a NaN was seen.
#[inline(always)]
fn min_row_general<const NX: usize, C: NextCost<NX>, const TRACK: bool>(
    (cost, next, flat): (&[f64], &[&[f64]; NX], f64),
    next_cost: &C,
    reach_box: (f64, f64),
    (best, arg): (&mut [f64], &mut [f64]),
    (reach_max, reach_min): (&mut [f64], &mut [f64]),
) -> bool {
    let n = cost.len();
    let mut nan_seen = false;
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
    nan_seen
}

/// The minimum over the inputs at the single state `x` (the forward pass of the penalty and the
/// boundary-line method).
pub(super) fn min_at<const NX: usize, const NU: usize, M: Model<NX, NU>, C: NextCost<NX>>(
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
