//! The backward pass: the terminal cost-to-go (and level set and lines) at `N`, then stage by
//! stage down to 0 with the method of the problem, keeping the optimal inputs.

use crate::error::DpError;
use crate::grid::BOX_TOLERANCE_STEPS;
use crate::model::Model;
use crate::problem::BoundaryMethod;

use super::core::Solver;
use super::progress::progress_bar;

impl<const NX: usize, const NU: usize, M: Model<NX, NU>> Solver<'_, NX, NU, M> {
    /// `J_N` (and `L_N`, and the lines at `N`).
    pub(super) fn terminal(&mut self) {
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

    pub(super) fn backward(&mut self) -> Result<(), DpError> {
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
}
