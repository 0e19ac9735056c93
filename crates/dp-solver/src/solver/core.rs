//! The shared core of the solver: the per-solve state ([`Solver`]), the row buffers and stage
//! context of the row kernels, and the walk over a stage's rows (in parallel, or once per
//! [`Model::row_key`] with the fast kernel).

use rayon::prelude::*;

use crate::error::DpError;
use crate::grid::{BOX_TOLERANCE_STEPS, Grid, StateSpace};
use crate::input::{InputRef, InputSet};
use crate::interp::{CellGeometry, SliceOutcome};
use crate::memory;
use crate::model::{Model, Row, RowBuffers};
use crate::problem::{BoundaryMethod, Kernel, Problem};
use crate::simd::{self, Isa, Task};
use crate::solution::{BoundaryLines, SolveStats};

/// Per-thread buffers of the row kernels, sized for one row; allocated once per worker job,
/// never inside the loops over inputs and states. Input indices are kept as `f64` inside the
/// kernels so that the argmin update compiles to SSE selects rather than branches.
pub(super) struct Scratch<const NX: usize> {
    pub(super) rows: RowBuffers<NX>,
    pub(super) best: Vec<f64>,
    pub(super) arg: Vec<f64>,
    pub(super) best_level: Vec<f64>,
    pub(super) arg_level: Vec<f64>,
    pub(super) cost_at_level: Vec<f64>,
    pub(super) reach_max: Vec<f64>,
    pub(super) reach_min: Vec<f64>,
    /// Dimension-0 lookup tables of the cost-to-go (and level set) for the current
    /// `(stage, next values of dimensions 1..)`, reused while consecutive inputs share them.
    pub(super) cost_table: Vec<[f64; 2]>,
    pub(super) level_table: Vec<[f64; 2]>,
    pub(super) table_key: Option<(usize, [u64; NX])>,
    pub(super) table_outcome: SliceOutcome,
    /// Per-state table index and weight of the fast path.
    pub(super) index: Vec<u32>,
    pub(super) weight: Vec<f64>,
}

impl<const NX: usize> Scratch<NX> {
    pub(super) fn new(n: usize) -> Self {
        Self {
            rows: RowBuffers::new(n),
            best: vec![0.0; n],
            arg: vec![0.0; n],
            best_level: vec![0.0; n],
            arg_level: vec![0.0; n],
            cost_at_level: vec![0.0; n],
            reach_max: vec![0.0; n],
            reach_min: vec![0.0; n],
            cost_table: Vec::new(),
            level_table: Vec::new(),
            table_key: None,
            table_outcome: SliceOutcome::Unsupported,
            index: vec![0; n],
            weight: vec![0.0; n],
        }
    }

    /// The input chosen for row state `i` by the last kernel run.
    pub(super) fn arg(&self, i: usize) -> usize {
        self.arg[i] as usize
    }
}

/// Everything a row kernel needs about the current stage.
pub(super) struct StageCtx<'a, const NX: usize, const NU: usize, M: Model<NX, NU>> {
    pub(super) model: &'a M,
    pub(super) stage: &'a M::Stage,
    pub(super) k: usize,
    pub(super) inputs: &'a InputSet<NU>,
    pub(super) geometry: &'a CellGeometry<NX>,
    /// The instruction set of the fast kernel; `None` for the reference kernel.
    pub(super) isa: Option<Isa>,
}

impl<'a, const NX: usize, const NU: usize, M: Model<NX, NU>> StageCtx<'a, NX, NU, M> {
    pub(super) fn new(
        model: &'a M,
        problem: &'a Problem<NX, NU>,
        geometry: &'a CellGeometry<NX>,
        isa: Option<Isa>,
        stage: &'a M::Stage,
        k: usize,
    ) -> Self {
        Self {
            model,
            stage,
            k,
            inputs: &problem.inputs,
            geometry,
            isa,
        }
    }
}

/// Stage `k`'s part of a per-stage array of `len` values a stage, to write, and stage `k + 1`'s.
pub(super) fn stage_and_next(values: &mut [f64], k: usize, len: usize) -> (&mut [f64], &[f64]) {
    let (head, tail) = values.split_at_mut((k + 1) * len);
    (&mut head[k * len..], &tail[..len])
}

/// Runs a row job with the solve's kernel: as it is for the reference kernel, compiled for the
/// CPU's widest vector unit for the fast one.
#[inline(always)]
pub(super) fn with_kernel<T: Task>(isa: Option<Isa>, job: T) -> T::Output {
    match isa {
        None => job.run(),
        Some(isa) => simd::run(isa, job),
    }
}

/// Evaluates input `u` of the context's stage over `row` into the first `row.x0.len()` entries
/// of `rows`: the stage costs and next states, or `None` if `skip_infeasible` and the model marks
/// the input infeasible for the whole row.
#[inline(always)]
pub(super) fn eval_input<'r, const NX: usize, const NU: usize, M: Model<NX, NU>>(
    ctx: &StageCtx<'_, NX, NU, M>,
    u: InputRef<'_, NU>,
    row: Row<'_, NX>,
    rows: &'r mut RowBuffers<NX>,
    skip_infeasible: bool,
) -> Option<(&'r [f64], [&'r [f64]; NX])> {
    let n = row.x0.len();
    ctx.model
        .eval_row(ctx.stage, ctx.k, u, row, &mut rows.out(0..n));
    let cost = &rows.cost[..n];
    if skip_infeasible && cost.iter().all(|&c| c == f64::INFINITY) {
        return None;
    }
    Some((cost, std::array::from_fn(|d| &rows.next[d][..n])))
}

/// The next values of dimensions `1..NX` if they are the same (bitwise, not NaN) for every
/// state of the row: then the cost-to-go reduces to a dimension-0 lookup table.
/// The comparison runs over the whole row without an early exit, so that it vectorises: the
/// rows of a model whose next values are constant (the concurrent model's RRSR) are compared to
/// the end anyway.
#[inline(always)]
pub(super) fn constant_rest<const NX: usize>(next: &[&[f64]; NX]) -> Option<[f64; NX]> {
    let mut rest = [0.0; NX];
    for d in 1..NX {
        let first = *next[d].first()?;
        let bits = first.to_bits();
        let differing = next[d].iter().fold(0, |acc, v| acc | (v.to_bits() ^ bits));
        if first.is_nan() || differing != 0 {
            return None;
        }
        rest[d] = first;
    }
    Some(rest)
}

/// Owned per-solve state shared by the phases.
pub(super) struct Solver<'a, const NX: usize, const NU: usize, M: Model<NX, NU>> {
    pub(super) problem: &'a Problem<NX, NU>,
    pub(super) model: &'a M,
    pub(super) geometry: CellGeometry<NX>,
    pub(super) grid_x0: Vec<f64>,
    pub(super) cost_to_go: Vec<f64>,
    pub(super) level_set: Option<Vec<f64>>,
    pub(super) input_map: Option<Vec<f32>>,
    pub(super) lines: BoundaryLines,
    pub(super) stats: SolveStats,
    pub(super) box_tolerance: f64,
    pub(super) level_tolerance: f64,
    pub(super) isa: Option<Isa>,
    /// Buffers of a stage solved on the calling thread (one distinct row).
    pub(super) row_scratch: Scratch<NX>,
    /// Buffers of the boundary-line method's single-state evaluations.
    pub(super) state_scratch: Scratch<NX>,
}

impl<'a, const NX: usize, const NU: usize, M: Model<NX, NU>> Solver<'a, NX, NU, M> {
    /// The per-solve state before the backward pass: every stage's arrays allocated, the
    /// tolerances from the finest grid step, the kernel's instruction set.
    pub(super) fn new(problem: &'a Problem<NX, NU>, model: &'a M) -> Self {
        let space = &problem.space;
        let len = space.len();
        let stages = problem.stages;
        let min_step = space
            .grids()
            .iter()
            .map(Grid::step)
            .fold(f64::INFINITY, f64::min);
        let is_line = problem.options.boundary == BoundaryMethod::Line;
        Solver {
            problem,
            model,
            geometry: CellGeometry::new(space),
            grid_x0: space.grids()[0].values(),
            cost_to_go: vec![0.0; (stages + 1) * len],
            level_set: (problem.options.boundary == BoundaryMethod::LevelSet)
                .then(|| vec![0.0; (stages + 1) * len]),
            input_map: problem
                .options
                .store_input_map
                .then(|| vec![0.0f32; stages * len * NU]),
            lines: BoundaryLines {
                lower: vec![0.0; if is_line { stages + 1 } else { 0 }],
                upper: vec![0.0; if is_line { stages + 1 } else { 0 }],
                lower_cost: vec![0.0; if is_line { stages + 1 } else { 0 }],
                upper_cost: vec![0.0; if is_line { stages + 1 } else { 0 }],
                lower_input: vec![None; if is_line { stages + 1 } else { 0 }],
                upper_input: vec![None; if is_line { stages + 1 } else { 0 }],
            },
            stats: SolveStats::default(),
            box_tolerance: BOX_TOLERANCE_STEPS * min_step,
            level_tolerance: BOX_TOLERANCE_STEPS * min_step,
            isa: (problem.options.kernel == Kernel::Fast).then(Isa::detect),
            row_scratch: Scratch::new(space.grids()[0].len()),
            state_scratch: Scratch::new(1),
        }
    }
}

impl<const NX: usize, const NU: usize, M: Model<NX, NU>> Solver<'_, NX, NU, M> {
    pub(super) fn space(&self) -> &StateSpace<NX> {
        &self.problem.space
    }

    pub(super) fn penalty(&self) -> f64 {
        self.problem.options.penalty
    }

    /// Per row of stage `k`, the row whose results it shares ([`Model::row_key`]): the first
    /// row with its key, or itself. The reference kernel solves every row.
    pub(super) fn row_representatives(&self, k: usize, stage: &M::Stage) -> Vec<usize> {
        let space = self.space();
        let rows = space.rows();
        if self.isa.is_none() {
            return (0..rows).collect();
        }
        let mut first = std::collections::HashMap::new();
        (0..rows)
            .map(
                |row| match self.model.row_key(stage, k, space.row_rest(row)) {
                    Some(key) => *first.entry(key).or_insert(row),
                    None => row,
                },
            )
            .collect()
    }

    /// The per-stage arrays of the backward pass, to fault in ahead of it (see `memory`).
    pub(super) fn prefault(&self) -> memory::Prefault {
        let len = self.space().len();
        let mut prefault = memory::Prefault::new(self.problem.stages);
        prefault.add(&self.cost_to_go, len);
        if let Some(levels) = &self.level_set {
            prefault.add(levels, len);
        }
        if let Some(map) = &self.input_map {
            prefault.add(map, len * NU);
        }
        prefault
    }

    pub(super) fn grid0(&self) -> Grid {
        self.space().grids()[0]
    }
}

/// The row, if only one of a stage's rows is to be solved (see `Solver::row_representatives`).
fn single_row(representatives: &[usize]) -> Option<usize> {
    let mut solved = (0..representatives.len()).filter(|&row| representatives[row] == row);
    match (solved.next(), solved.next()) {
        (Some(row), None) => Some(row),
        _ => None,
    }
}

/// Solves the rows of a stage that `representatives` marks as their own (`rows`: the marks and
/// the states a row) by `solve_row(scratch, row, parts, args)`, `parts` the row's parts of every
/// per-state array in `values`: on the calling thread with `own` when there is one (most stages
/// of the concurrent model: no thread to wake), else in parallel over rows; then copies them to
/// the rows that share them.
pub(super) fn solve_rows<const NX: usize, const V: usize>(
    (representatives, n0): (&[usize], usize),
    mut values: [&mut [f64]; V],
    args: &mut [u32],
    own: &mut Scratch<NX>,
    solve_row: impl Fn(&mut Scratch<NX>, usize, [&mut [f64]; V], &mut [u32]) -> Result<(), DpError>
    + Sync,
) -> Result<(), DpError> {
    if let Some(row) = single_row(representatives) {
        let span = row * n0..(row + 1) * n0;
        let parts = values.each_mut().map(|v| &mut v[span.clone()]);
        solve_row(own, row, parts, &mut args[span])?;
    } else {
        let mut chunks = values.each_mut().map(|v| v.chunks_mut(n0));
        let rows: Vec<_> = args
            .chunks_mut(n0)
            .map(|arg_row| {
                (
                    chunks
                        .each_mut()
                        .map(|c| c.next().expect("n0 states a row")),
                    arg_row,
                )
            })
            .collect();
        rows.into_par_iter().enumerate().try_for_each_init(
            || Scratch::new(n0),
            |scratch, (row, (parts, arg_row))| {
                // A row sharing another's key is copied afterwards.
                if representatives[row] != row {
                    return Ok(());
                }
                solve_row(scratch, row, parts, arg_row)
            },
        )?;
    }
    copy_shared_rows(representatives, n0, &mut values, args);
    Ok(())
}

/// Copies the results of each representative row (see `Solver::row_representatives`) to the
/// rows that share it, in every per-state array of the stage (`n0` states a row).
fn copy_shared_rows(
    representatives: &[usize],
    n0: usize,
    values: &mut [&mut [f64]],
    args: &mut [u32],
) {
    for (row, &from) in representatives.iter().enumerate() {
        if from != row {
            let (src, dst) = (from * n0..(from + 1) * n0, row * n0);
            for v in values.iter_mut() {
                v.copy_within(src.clone(), dst);
            }
            args.copy_within(src, dst);
        }
    }
}
