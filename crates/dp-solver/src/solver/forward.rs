//! The forward pass from the initial state: the cost-to-go there (an error if it is infeasible),
//! then at every stage the input that re-evaluation picks at the continuous state, or the
//! interpolated input map where it is acceptable.

use crate::error::DpError;
use crate::input::{InputRef, InputSet};
use crate::interp::{CellCost, LazyCells, LevelSource, NextCost};
use crate::model::{Model, Row, RowOut};
use crate::problem::{BoundaryMethod, ForwardMode};

use super::checks::check_step;
use super::core::{Scratch, Solver, StageCtx, with_kernel};
use super::level_row::LevelJob;
use super::min_row::min_at;

/// The trace of the forward pass: `N + 1` states, `N` inputs and stage costs.
pub(super) struct Trace<const NX: usize, const NU: usize> {
    pub(super) states: Vec<[f64; NX]>,
    pub(super) inputs: Vec<[f64; NU]>,
    pub(super) stage_costs: Vec<f64>,
}

impl<const NX: usize, const NU: usize, M: Model<NX, NU>> Solver<'_, NX, NU, M> {
    /// Cost-to-go at the initial state; an error if the initial state is infeasible.
    pub(super) fn check_start(&self) -> Result<f64, DpError> {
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

    pub(super) fn forward(&mut self) -> Result<Trace<NX, NU>, DpError> {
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
            check_step(k, &u, &next, cost)?;
            trace.inputs.push(u);
            trace.stage_costs.push(cost);
            x = next;
            trace.states.push(x);
        }
        Ok(trace)
    }
}
