//! The outer iteration of every algorithm: a Bellman sweep (value iteration's step) with the
//! stopping bound, then the algorithm's policy evaluation if any (policy, modified and inexact
//! policy iteration); the final greedy policy and the statistics.

use std::time::Instant;

use crate::model::Model;

use super::builder::StochasticProblem;
use super::error::StochasticError;
use super::options::Algorithm;
use super::solution::{IterationRecord, NO_INPUT, StochasticSolution, StochasticStats};
use super::tabulate::Tabulated;

impl<const NX: usize, const NU: usize> StochasticProblem<NX, NU> {
    /// Tabulates the model and solves.
    pub fn solve<M: Model<NX, NU>>(
        &self,
        model: &M,
        algorithm: Algorithm,
    ) -> Result<StochasticSolution<NX, NU>, StochasticError> {
        Ok(self.tabulate(model)?.solve(algorithm))
    }
}

impl<const NX: usize, const NU: usize> Tabulated<'_, NX, NU> {
    /// Solves with `algorithm`, starting from `J = 0`.
    pub fn solve(&self, algorithm: Algorithm) -> StochasticSolution<NX, NU> {
        let started = Instant::now();
        let o = &self.problem.options;
        let total = self.start.len() - 1;
        let mut j = vec![0.0; total];
        let mut next = vec![0.0; total];
        let mut choice = vec![NO_INPUT; total];
        let mut history = Vec::new();
        let mut evaluation_sweeps = 0;
        let mut converged = false;
        let mut error_bound = f64::INFINITY;
        // A choice is kept unless another input is better by more than the evaluation's own
        // error, so that policy iteration ends instead of cycling between near-ties.
        let keep_margin = match algorithm {
            Algorithm::ValueIteration => 0.0,
            _ => o.discount * o.tolerance,
        };
        // The exact evaluations' target: with the final Bellman sweep's own error, |J - J*| stays
        // within the tolerance.
        let exact = 0.5 * o.tolerance;
        for _ in 0..o.max_iterations {
            let st = self.bellman(&j, &mut next, &mut choice, keep_margin);
            std::mem::swap(&mut j, &mut next);
            error_bound = self.bound(&st);
            let mut record = IterationRecord {
                residual: st.sup,
                span: st.span(),
                error_bound,
                policy_changes: st.changed,
                evaluation_sweeps: 0,
                elapsed_s: 0.0,
            };
            if error_bound <= o.tolerance {
                let shift = self.shift(&st);
                j.iter_mut().for_each(|v| *v += shift);
                record.elapsed_s = started.elapsed().as_secs_f64();
                history.push(record);
                converged = true;
                break;
            }
            let evaluation = match algorithm {
                Algorithm::ValueIteration => None,
                Algorithm::PolicyIteration(evaluation) => Some((evaluation, exact)),
                // `max` also maps a NaN or negative forcing to the exact target.
                Algorithm::InexactPolicyIteration {
                    evaluation,
                    forcing,
                } => Some((evaluation, exact.max(forcing * error_bound))),
            };
            if let Some((evaluation, error_target)) = evaluation {
                let (sweeps, _) = self.evaluate(evaluation, &choice, &mut j, error_target);
                record.evaluation_sweeps = sweeps;
                evaluation_sweeps += sweeps;
            }
            record.elapsed_s = started.elapsed().as_secs_f64();
            history.push(record);
        }
        // The reported residual and the final greedy policy, from one more sweep.
        let mut final_choice = choice.clone();
        let st = self.bellman(&j, &mut next, &mut final_choice, keep_margin);
        let policy: Vec<u32> = final_choice
            .iter()
            .map(|&e| {
                if e == NO_INPUT {
                    NO_INPUT
                } else {
                    self.input[e as usize]
                }
            })
            .collect();
        let inputs = &self.problem.inputs;
        let policy_values = policy
            .iter()
            .map(|&u| {
                if u == NO_INPUT {
                    [f64::NAN; NU]
                } else {
                    inputs.value(u as usize)
                }
            })
            .collect();
        let stats = StochasticStats {
            algorithm: algorithm.name(),
            converged,
            outer_iterations: history.len(),
            evaluation_sweeps,
            residual: st.sup,
            residual_span: st.span(),
            error_bound,
            states_without_input: self.states_without_input(),
            states: total,
            feasible_pairs: self.cost.len(),
            tabulate_s: self.tabulate_s,
            solve_s: started.elapsed().as_secs_f64(),
            history,
        };
        StochasticSolution {
            value: j,
            policy,
            policy_values,
            stats,
            space: self.problem.space.clone(),
        }
    }
}
