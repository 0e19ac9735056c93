//! The level-set method (`BoundaryMethod::LevelSet`; Sundström, Ambühl & Guzzella 2010): a
//! backward stage propagates the level set of the reachable set with the cost-to-go, through
//! the level-set row kernel, and says why a solve is infeasible when the window is narrower
//! than the grid can resolve.

use crate::error::DpError;
use crate::interp::{LazyCells, LevelSource};
use crate::model::Model;

use super::core::{Scratch, Solver, StageCtx, solve_rows, stage_and_next, with_kernel};
use super::level_row::LevelJob;

impl<const NX: usize, const NU: usize, M: Model<NX, NU>> Solver<'_, NX, NU, M> {
    /// One backward stage of the level-set method, in parallel over rows.
    pub(super) fn stage_level_set(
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
    pub(super) fn narrow_window_hint(&self) -> String {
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
}
