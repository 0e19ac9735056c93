//! The model evaluated once for every exogenous state, grid state and input: the feasible pairs
//! with their stage cost and next-state location, which every sweep reads.

use std::sync::OnceLock;
use std::time::Instant;

use rayon::prelude::*;

use crate::error::DpError;
use crate::interp::{CellGeometry, Location};
use crate::model::{Model, Row, RowBuffers};

use super::builder::StochasticProblem;
use super::error::StochasticError;
use super::options::OutsideBox;

impl<const NX: usize, const NU: usize> StochasticProblem<NX, NU> {
    /// Evaluates the model once for every exogenous state, grid state and input, and keeps the
    /// feasible pairs. Errors: [`DpError::ModelNaN`] when the model returns NaN.
    pub fn tabulate<M: Model<NX, NU>>(
        &self,
        model: &M,
    ) -> Result<Tabulated<'_, NX, NU>, StochasticError> {
        let started = Instant::now();
        let geometry = CellGeometry::new(&self.space);
        let n0 = self.space.grids()[0].len();
        let rows = self.space.rows();
        let nu = self.inputs.len();
        let x0: Vec<f64> = self.space.grids()[0].values();
        let outside = self.options.outside;
        let blocks: Vec<Block<NX>> = (0..self.chain.len())
            .into_par_iter()
            .map_init(
                || RowBuffers::<NX>::new(nu * n0),
                |buf, z| -> Result<Block<NX>, DpError> {
                    let stage = model.prepare(z, &self.inputs);
                    let mut block = Block::with_states(self.space.len());
                    for r in 0..rows {
                        let rest = self.space.row_rest(r);
                        for u in self.inputs.iter() {
                            let range = u.flat * n0..(u.flat + 1) * n0;
                            let mut out = buf.out(range);
                            model.eval_row(&stage, z, u, Row { x0: &x0, rest }, &mut out);
                        }
                        for i in 0..n0 {
                            for u in 0..nu {
                                let e = u * n0 + i;
                                let cost = buf.cost[e];
                                let input = || self.inputs.value(u).to_vec();
                                if cost.is_nan() {
                                    return Err(DpError::ModelNaN {
                                        stage: z,
                                        input_flat: u,
                                        input: input(),
                                        quantity: "stage cost",
                                    });
                                }
                                if cost == f64::INFINITY {
                                    continue;
                                }
                                let y: [f64; NX] = std::array::from_fn(|d| buf.next[d][e]);
                                if y.iter().any(|v| v.is_nan()) {
                                    return Err(DpError::ModelNaN {
                                        stage: z,
                                        input_flat: u,
                                        input: input(),
                                        quantity: "next state",
                                    });
                                }
                                let location = match outside {
                                    OutsideBox::Infeasible => {
                                        let (at, inside, _) = geometry.locate(&y);
                                        if !inside {
                                            continue;
                                        }
                                        at
                                    }
                                    OutsideBox::Clamp => geometry.locate_clamped(&y).0,
                                };
                                block.push(u as u32, cost, location);
                            }
                            block.close_state();
                        }
                    }
                    Ok(block)
                },
            )
            .collect::<Result<_, _>>()?;
        let n_states = self.chain.len() * self.space.len();
        let entries: usize = blocks.iter().map(|b| b.cost.len()).sum();
        let mut t = Tabulated {
            problem: self,
            geometry,
            start: Vec::with_capacity(n_states + 1),
            input: Vec::with_capacity(entries),
            cost: Vec::with_capacity(entries),
            location: Vec::with_capacity(entries),
            tabulate_s: 0.0,
            exogenous_weights: OnceLock::new(),
        };
        t.start.push(0);
        for b in blocks {
            let base = t.cost.len();
            t.start.extend(b.ends.iter().map(|&e| base + e));
            t.input.extend(b.input);
            t.cost.extend(b.cost);
            t.location.extend(b.location);
        }
        t.tabulate_s = started.elapsed().as_secs_f64();
        Ok(t)
    }
}

/// The feasible pairs of one exogenous state.
struct Block<const NX: usize> {
    ends: Vec<usize>,
    input: Vec<u32>,
    cost: Vec<f64>,
    location: Vec<Location<NX>>,
}

impl<const NX: usize> Block<NX> {
    fn with_states(n: usize) -> Self {
        Self {
            ends: Vec::with_capacity(n),
            input: Vec::new(),
            cost: Vec::new(),
            location: Vec::new(),
        }
    }
    fn push(&mut self, input: u32, cost: f64, location: Location<NX>) {
        self.input.push(input);
        self.cost.push(cost);
        self.location.push(location);
    }
    fn close_state(&mut self) {
        self.ends.push(self.cost.len());
    }
}

/// A problem with its model tabulated: the feasible inputs of every state with their stage cost
/// and next-state location. Solve it with any [`Algorithm`], as often as wanted.
///
/// [`Algorithm`]: super::options::Algorithm
pub struct Tabulated<'a, const NX: usize, const NU: usize> {
    pub(super) problem: &'a StochasticProblem<NX, NU>,
    pub(super) geometry: CellGeometry<NX>,
    /// Entries of state `s` are `start[s]..start[s + 1]`; state `s = z * n_x + x`.
    pub(super) start: Vec<usize>,
    pub(super) input: Vec<u32>,
    pub(super) cost: Vec<f64>,
    pub(super) location: Vec<Location<NX>>,
    pub(super) tabulate_s: f64,
    /// Stationary distribution of the exogenous chain, for the aggregation (on first use).
    pub(super) exogenous_weights: OnceLock<Vec<f64>>,
}

impl<const NX: usize, const NU: usize> Tabulated<'_, NX, NU> {
    /// Number of grid states per exogenous state.
    pub(super) fn nx(&self) -> usize {
        self.problem.space.len()
    }

    /// Feasible state-input pairs.
    pub fn feasible_pairs(&self) -> usize {
        self.cost.len()
    }

    /// States without a feasible input.
    pub fn states_without_input(&self) -> usize {
        self.start.windows(2).filter(|w| w[0] == w[1]).count()
    }

    /// Wall time of the tabulation, s.
    pub fn tabulate_s(&self) -> f64 {
        self.tabulate_s
    }
}
