//! The model interface the solver calls.

use crate::input::{InputRef, InputSet};

/// A discrete-time model `x_{k+1} = f_k(x_k, u_k)` with stage cost `h_k(x_k, u_k)`.
///
/// The solver evaluates one input combination at a time for a *row* of states (all states that
/// share every coordinate except dimension 0), so a model can hoist work that depends only on the
/// input and the other dimensions out of the loop over dimension 0. Work that depends only on the
/// stage and the input (the "split model") belongs in [`Model::prepare`], which the solver calls
/// once per stage and input set.
///
/// Exogenous data (drive-cycle speed, acceleration, ...) are the model's own business: it looks
/// them up by the stage index `k`.
///
/// Performance: when the next values of dimensions `1..NX` come out bitwise identical for every
/// state of a row (they do not depend on dimension 0), the solver reduces the cost-to-go to a
/// one-dimensional lookup table per input, cached while consecutive inputs share those values,
/// which roughly halves its cost per evaluation. So order the states such that dimension 0 is
/// the one whose update depends on the others (in the concurrent HEV problem: SOC as dimension 0,
/// RRSR as dimension 1), and write the row-constant values from one expression.
///
/// The fast kernel ([`Kernel::Fast`](crate::Kernel::Fast)) is compiled for the CPU's vector unit
/// (AVX-512 or AVX2, chosen at run time). Mark `eval_row` `#[inline(always)]` so that it is
/// compiled with the kernel and its loop over the row vectorised too; write that loop without
/// early exits (`&` rather than `&&` in feasibility tests, selects rather than `match`).
///
/// ```
/// use dp_solver::{InputRef, InputSet, Model, Row, RowOut};
///
/// /// x_{k+1} = x_k + u, cost u^2: a random walk steered at a quadratic price.
/// struct Walk;
/// impl Model<1, 1> for Walk {
///     type Stage = Vec<f64>; // u^2 per input, computed once per stage
///     fn prepare(&self, _k: usize, inputs: &InputSet<1>) -> Vec<f64> {
///         inputs.iter().map(|u| u.value[0] * u.value[0]).collect()
///     }
///     fn eval_row(&self, stage: &Vec<f64>, _k: usize, u: InputRef<'_, 1>, row: Row<'_, 1>, out: &mut RowOut<'_, 1>) {
///         for (i, x) in row.x0.iter().enumerate() {
///             out.next[0][i] = x + u.value[0];
///             out.cost[i] = stage[u.flat];
///         }
///     }
/// }
/// # let _ = Walk;
/// ```
pub trait Model<const NX: usize, const NU: usize>: Sync {
    /// Everything of stage `k` that does not depend on the state, computed once per stage.
    type Stage: Send + Sync;

    /// Computes the state-independent part of stage `k` for every combination in `inputs`
    /// (index it by [`InputRef::flat`] in [`Model::eval_row`]).
    fn prepare(&self, k: usize, inputs: &InputSet<NU>) -> Self::Stage;

    /// Evaluates input `u` of stage `k` for a row of states.
    ///
    /// `row.x0[i]` is the value of dimension 0 of state `i` (the whole grid of dimension 0 in the
    /// backward pass, a single continuous value in the forward pass); `row.rest[d]` for `d >= 1` are
    /// the other coordinates. Write `out.next[d][i]` (next state) and `out.cost[i]` (stage cost;
    /// `f64::INFINITY` marks the pair infeasible) for every `i < row.x0.len()`.
    fn eval_row(
        &self,
        stage: &Self::Stage,
        k: usize,
        u: InputRef<'_, NU>,
        row: Row<'_, NX>,
        out: &mut RowOut<'_, NX>,
    );

    /// Which rows of stage `k` the model treats alike, as a key of the row's dimensions `1..NX`
    /// (`rest`, entry 0 unused): two rows of the backward pass with the same `Some` key must get
    /// bitwise the same output from [`Model::eval_row`] for every input (the rows share the grid
    /// of dimension 0). The fast kernel then solves one row per key and copies its optima, cost
    /// to go and level set to the others, which changes no result. `None` (the default) makes
    /// every row its own; so does a key that differs for rows that are in fact alike.
    ///
    /// In the concurrent HEV problem the RRSR enters only through the split it implies at the
    /// start of the stage, which saturates outside a narrow RRSR band and is not used at all on
    /// braking and standstill stages: a few keys cover the 41 rows.
    #[inline]
    fn row_key(&self, stage: &Self::Stage, k: usize, rest: [f64; NX]) -> Option<u64> {
        let _ = (stage, k, rest);
        None
    }
}

/// A model written for one state at a time: the next state and the stage cost of state `x`
/// under input `u` at stage `k` (`f64::INFINITY` marks the pair infeasible).
///
/// Every `PointModel` is a [`Model`] with nothing precomputed per stage (`Stage = ()`), whose
/// `eval_row` calls [`PointModel::point`] for each state of the row, so the row loop is written
/// once here rather than in every model. A model with work that depends only on the stage, the
/// input or the other dimensions implements [`Model`] itself and hoists that work out of the loop.
///
/// ```
/// use dp_solver::{Grid, InputRef, PointModel, Problem, Window};
///
/// /// x' = x + u with cost |u| + 0.1.
/// struct Integrator;
/// impl PointModel<1, 1> for Integrator {
///     fn point(&self, _k: usize, x: [f64; 1], u: InputRef<'_, 1>) -> ([f64; 1], f64) {
///         ([x[0] + u.value[0]], u.value[0].abs() + 0.1)
///     }
/// }
///
/// let problem = Problem::<1, 1>::builder()
///     .state_grids([Grid::new(0.0, 10.0, 11)?])
///     .input_grids([Grid::new(-1.0, 1.0, 3)?])
///     .stages(5)
///     .initial_state([2.0])
///     .final_window([Window::new(4.0, 5.0)])
///     .build()?;
/// assert!((problem.solve(&Integrator)?.cost - 2.5).abs() < 1e-12);
/// # Ok::<(), dp_solver::DpError>(())
/// ```
pub trait PointModel<const NX: usize, const NU: usize>: Sync {
    /// Next state and stage cost of state `x` (every dimension) under input `u` at stage `k`.
    fn point(&self, k: usize, x: [f64; NX], u: InputRef<'_, NU>) -> ([f64; NX], f64);
}

impl<const NX: usize, const NU: usize, M: PointModel<NX, NU>> Model<NX, NU> for M {
    type Stage = ();

    fn prepare(&self, _k: usize, _inputs: &InputSet<NU>) {}

    // Inlined into the solver's fast kernel like a hand-written row loop (see `Model`).
    #[inline(always)]
    fn eval_row(
        &self,
        _: &(),
        k: usize,
        u: InputRef<'_, NU>,
        row: Row<'_, NX>,
        out: &mut RowOut<'_, NX>,
    ) {
        let mut x = row.rest;
        for (i, &x0) in row.x0.iter().enumerate() {
            x[0] = x0;
            let (next, cost) = self.point(k, x, u);
            for (d, &value) in next.iter().enumerate() {
                out.next[d][i] = value;
            }
            out.cost[i] = cost;
        }
    }
}

/// A row of states: dimension 0 varies, the others are fixed.
#[derive(Debug, Clone, Copy)]
pub struct Row<'a, const NX: usize> {
    /// Values of dimension 0.
    pub x0: &'a [f64],
    /// Values of dimensions `1..NX` (entry 0 is unused).
    pub rest: [f64; NX],
}

/// Output buffers of [`Model::eval_row`], structure-of-arrays, each as long as `row.x0`.
#[derive(Debug)]
pub struct RowOut<'a, const NX: usize> {
    /// `next[d][i]`: dimension `d` of the next state of row state `i`.
    pub next: [&'a mut [f64]; NX],
    /// Stage cost of row state `i` (`f64::INFINITY` = infeasible).
    pub cost: &'a mut [f64],
}

/// Owned buffers of [`RowOut`]: next states and stage costs of `len` row states (or of several
/// rows side by side).
pub(crate) struct RowBuffers<const NX: usize> {
    pub next: [Vec<f64>; NX],
    pub cost: Vec<f64>,
}

impl<const NX: usize> RowBuffers<NX> {
    pub fn new(len: usize) -> Self {
        Self {
            next: std::array::from_fn(|_| vec![0.0; len]),
            cost: vec![0.0; len],
        }
    }

    /// The part `range` of every buffer, for [`Model::eval_row`].
    pub fn out(&mut self, range: std::ops::Range<usize>) -> RowOut<'_, NX> {
        RowOut {
            next: self.next.each_mut().map(|v| &mut v[range.clone()]),
            cost: &mut self.cost[range],
        }
    }
}
