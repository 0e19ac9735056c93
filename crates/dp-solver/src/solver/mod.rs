//! Backward recursion, boundary lines, level sets and the forward pass.
//!
//! [`solve`] runs the phases on the per-solve state of [`core`]: the backward pass
//! ([`backward`]) with one module per method for the edge of the feasible region ([`penalty`],
//! [`boundary_line`], [`level_set`]) over the two row kernels ([`min_row`], [`level_row`]), then
//! the [`forward`] pass. [`checks`] turns the model's NaNs into errors, [`progress`] draws the
//! bar. Modules use only those listed before them in this file.

mod checks;
mod progress;

mod core;

mod level_row;
mod min_row;

mod boundary_line;
mod level_set;
mod penalty;

mod backward;
mod forward;

use std::time::Instant;

use crate::error::DpError;
use crate::grid::BOX_TOLERANCE_STEPS;
use crate::model::Model;
use crate::problem::{BoundaryMethod, Problem};
use crate::solution::{Solution, ValueMaps};

use self::core::Solver;

pub(crate) use level_row::{LevelBest, level_row_fused};

/// Solves `problem` for `model`: the backward pass, the cost-to-go at the initial state, the
/// forward pass.
pub(crate) fn solve<const NX: usize, const NU: usize, M: Model<NX, NU>>(
    problem: &Problem<NX, NU>,
    model: &M,
) -> Result<Solution<NX, NU>, DpError> {
    let started = Instant::now();
    let space = &problem.space;
    let stages = problem.stages;
    let is_line = problem.options.boundary == BoundaryMethod::Line;
    let mut solver = Solver::new(problem, model);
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
