//! The boundary-line method (`BoundaryMethod::Line`, one state; Sundström & Guzzella 2009): a
//! backward stage evaluates the grid, locates the lines of the feasible region between grid
//! points and refines them by regula falsi on single states, then fills the grid inside the
//! lines; the line cost-to-go of a stage for the forward pass.

use std::time::Instant;

use crate::error::DpError;
use crate::grid::BOX_TOLERANCE_STEPS;
use crate::interp::{LineCost, LinePoint};
use crate::model::Model;

use super::core::{Scratch, Solver, StageCtx, with_kernel};
use super::min_row::MinJob;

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

/// The boundary-line method's row: [`MinJob`] tracking the reachable range of dimension 0,
/// over the states `x0` (the grid or one state).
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

impl<const NX: usize, const NU: usize, M: Model<NX, NU>> Solver<'_, NX, NU, M> {
    pub(super) fn line_cost<'s>(&self, values: &'s [f64], k: usize) -> LineCost<'s> {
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
    pub(super) fn stage_line(&mut self, k: usize, stage: &M::Stage) -> Result<(), DpError> {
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
}

#[cfg(test)]
mod tests {
    use super::*;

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
