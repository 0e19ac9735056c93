//! The policy evaluations of policy iteration: a fixed number of sweeps, iteration to a target,
//! or BiCGSTAB (with the policy gathered per state, and the aggregated coarse correction as its
//! preconditioner), falling back to iteration where BiCGSTAB breaks down.

use rayon::prelude::*;

use crate::aggregation::{self, CoarseCorrection};
use crate::interp::Location;

use super::options::{AGGREGATION_MAX_GRID_STATES, Evaluation};
use super::solution::NO_INPUT;
use super::sweep::Policy;
use super::tabulate::Tabulated;

impl<const NX: usize, const NU: usize> Tabulated<'_, NX, NU> {
    /// Evaluates policy `choice` starting from `j`; returns the operator applications used and
    /// whether the tolerance was reached.
    pub(super) fn evaluate(
        &self,
        evaluation: Evaluation,
        choice: &[u32],
        j: &mut Vec<f64>,
        error_target: f64,
    ) -> (usize, bool) {
        let o = &self.problem.options;
        let policy = &self.gather(choice);
        match evaluation {
            Evaluation::Sweeps(m) => {
                let mut tmp = vec![0.0; j.len()];
                for _ in 0..m {
                    self.apply_policy(j, &mut tmp, policy, 1.0);
                    std::mem::swap(j, &mut tmp);
                }
                (m, true)
            }
            Evaluation::Iterate => {
                self.evaluate_iterating(policy, j, o.max_evaluation_sweeps, error_target)
            }
            Evaluation::Krylov => self.evaluate_krylov(policy, j, None, error_target),
            Evaluation::AggregatedKrylov => {
                let coarse = self.coarse_correction(policy);
                self.evaluate_krylov(policy, j, coarse.as_ref(), error_target)
            }
        }
    }

    /// BiCGSTAB, then plain iteration from its best iterate if it broke down.
    fn evaluate_krylov(
        &self,
        policy: &Policy<NX>,
        j: &mut Vec<f64>,
        coarse: Option<&CoarseCorrection<'_>>,
        error_target: f64,
    ) -> (usize, bool) {
        let o = &self.problem.options;
        match self.evaluate_bicgstab(policy, j, coarse, error_target) {
            (sweeps, true) => (sweeps, true),
            (sweeps, false) => {
                let (more, ok) = self.evaluate_iterating(
                    policy,
                    j,
                    o.max_evaluation_sweeps.saturating_sub(sweeps).max(1),
                    error_target,
                );
                (sweeps + more, ok)
            }
        }
    }

    /// `choice` with its entries' stage costs and locations gathered per state.
    fn gather<'c>(&self, choice: &'c [u32]) -> Policy<'c, NX> {
        let entry = |s: usize| match choice[s] {
            NO_INPUT => None,
            e => Some(e as usize),
        };
        let cost = (0..choice.len())
            .into_par_iter()
            .map(|s| entry(s).map_or(0.0, |e| self.cost[e]))
            .collect();
        let location = (0..choice.len())
            .into_par_iter()
            .map(|s| {
                entry(s).map_or(
                    Location {
                        cell: 0,
                        weight: [0.0; NX],
                    },
                    |e| self.location[e],
                )
            })
            .collect();
        Policy {
            choice,
            cost,
            location,
        }
    }

    /// The stationary weights of the exogenous states (computed once per table).
    fn exogenous_weights(&self) -> &[f64] {
        self.exogenous_weights.get_or_init(|| {
            let chain = &self.problem.chain;
            aggregation::stationary_distribution(chain.len(), |i| chain.row(i), 1e-3, 10_000)
        })
    }

    /// The policy's aggregated coarse correction, `None` where the grid is too large for it
    /// or its coarse system is singular.
    fn coarse_correction(&self, policy: &Policy<NX>) -> Option<CoarseCorrection<'_>> {
        let n = self.nx();
        if n > AGGREGATION_MAX_GRID_STATES {
            return None;
        }
        let weights = self.exogenous_weights();
        let mut p = vec![0.0; n * n];
        for (z, &w) in weights.iter().enumerate() {
            for x in 0..n {
                let row = &mut p[x * n..(x + 1) * n];
                let s = z * n + x;
                match policy.choice[s] {
                    NO_INPUT => row[x] += w,
                    _ => self
                        .geometry
                        .for_each_corner(&policy.location[s], |state, weight| {
                            row[state] += w * weight
                        }),
                }
            }
        }
        // The weights sum to 1 only approximately; the rows of P_c must sum to 1 exactly enough
        // for the constant to stay an eigenvector.
        for row in p.chunks_mut(n) {
            let sum: f64 = row.iter().sum();
            if sum > 0.0 {
                row.iter_mut().for_each(|v| *v /= sum);
            }
        }
        CoarseCorrection::new(weights, n, self.problem.options.discount, p)
    }

    fn evaluate_iterating(
        &self,
        policy: &Policy<NX>,
        j: &mut Vec<f64>,
        max: usize,
        error_target: f64,
    ) -> (usize, bool) {
        let mut tmp = vec![0.0; j.len()];
        for sweep in 1..=max {
            let st = self.apply_policy(j, &mut tmp, policy, 1.0);
            std::mem::swap(j, &mut tmp);
            if self.bound(&st) <= error_target {
                let shift = self.shift(&st);
                j.iter_mut().for_each(|v| *v += shift);
                return (sweep, true);
            }
        }
        (max, false)
    }
}
