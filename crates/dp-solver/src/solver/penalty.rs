//! The penalty method (`BoundaryMethod::None`): a backward stage takes the minimum over inputs
//! on the grid, capped at the penalty (dpm's `MyInf`), which infeasible states keep.

use crate::error::DpError;
use crate::interp::{CellCost, LazyCells};
use crate::model::Model;

use super::core::{Scratch, Solver, StageCtx, solve_rows, stage_and_next, with_kernel};
use super::min_row::MinJob;

impl<const NX: usize, const NU: usize, M: Model<NX, NU>> Solver<'_, NX, NU, M> {
    /// One backward stage of the penalty method, in parallel over rows.
    pub(super) fn stage_penalty(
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
}
