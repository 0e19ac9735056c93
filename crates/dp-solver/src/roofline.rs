//! A measured ceiling for the backward step's inner loop on this machine.
//!
//! [`measure`] times the two halves of a state-input evaluation in isolation, on data that stays
//! in the L1 cache, so nothing but the core's execution ports limits them:
//!
//! - the solver's level-set update of one input over a row of 61 states (table lookups,
//!   comparisons, running optima), the same code the fast kernel runs for `isa`;
//! - a model-like loop with one square root per state (the battery equation of the concurrent
//!   HEV model on the SOC grid), compiled for the same instruction set.
//!
//! Each is run on one thread and on every rayon thread at once. A solve cannot beat the harmonic
//! combination of the two (both must be done for every evaluation), which is the roofline that
//! `hevdp bench-kernel` and `docs/performance.md` compare the solves against.

use std::hint::black_box;
use std::time::Instant;

use rayon::prelude::*;

use crate::simd::{self, Isa, LevelRow, Task};
use crate::solver::{LevelBest, level_row_fused};

/// States per row and inputs per row of the measurement (the concurrent problem's sizes).
const ROW_STATES: usize = 61;
const ROW_INPUTS: usize = 231;

/// Throughputs measured by [`measure`], in state-input evaluations per second.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Roofline {
    /// Instruction set measured.
    pub isa: Isa,
    /// Threads of the parallel measurement.
    pub threads: usize,
    /// Level-set update alone, one thread.
    pub update_per_s_1: f64,
    /// Level-set update alone, all threads.
    pub update_per_s: f64,
    /// Model-like loop (one square root per state) alone, one thread.
    pub model_per_s_1: f64,
    /// The same, all threads.
    pub model_per_s: f64,
    /// Both per evaluation, all threads: `1 / (1 / update + 1 / model)`.
    pub evaluation_per_s: f64,
}

/// Row data of the measurement, deterministic and mostly feasible.
struct RowData {
    cost: Vec<f64>,
    next0: Vec<f64>,
    table: Vec<[f64; 2]>,
    level: Vec<[f64; 2]>,
    voc: Vec<f64>,
    resistance: Vec<f64>,
    half_conductance: Vec<f64>,
}

impl RowData {
    fn new() -> Self {
        let n = ROW_STATES;
        let x = |i: usize| i as f64 / (n - 1) as f64;
        Self {
            cost: (0..n)
                .map(|i| {
                    if i % 7 == 3 {
                        f64::INFINITY
                    } else {
                        1.0 + 0.01 * x(i)
                    }
                })
                .collect(),
            next0: (0..n).map(|i| 0.4 + 0.3 * (x(i) * 0.97 + 0.01)).collect(),
            table: (0..n).map(|j| [10.0 - 0.1 * j as f64, -0.1]).collect(),
            level: (0..n).map(|j| [0.05 - 0.001 * j as f64, -0.001]).collect(),
            voc: (0..n).map(|i| 300.0 + 20.0 * x(i)).collect(),
            resistance: (0..n).map(|i| 0.2 - 0.05 * x(i)).collect(),
            half_conductance: (0..n).map(|i| 0.5 / (0.2 - 0.05 * x(i))).collect(),
        }
    }
}

/// `rows` rows of the level-set update, as a task compiled for one instruction set.
struct UpdateRows<'a> {
    isa: Isa,
    data: &'a RowData,
    rows: usize,
}

impl Task for UpdateRows<'_> {
    type Output = f64;
    #[inline(always)]
    fn run(self) -> f64 {
        let n = ROW_STATES;
        let mut lanes: [Vec<f64>; 5] = std::array::from_fn(|_| vec![f64::INFINITY; n]);
        let mut index = vec![0u32; n];
        let mut weight = vec![0.0; n];
        let axis = (0.4, 0.7, (n - 1) as f64 / 0.3, (n - 1) as f64);
        for _ in 0..self.rows {
            for input in 0..ROW_INPUTS {
                let mut state = LevelBest::over(&mut lanes, &mut index, &mut weight);
                let row = LevelRow {
                    cost: black_box(&self.data.cost),
                    next0: black_box(&self.data.next0),
                    flat: input as f64,
                    axis,
                    limits: (1e-9, 1e-9),
                    cost_table: &self.data.table,
                    level_table: Some(&self.data.level),
                    window: (0.0, 0.0, 0.0),
                };
                black_box(level_row_fused(self.isa, &row, &mut state));
            }
        }
        lanes[0].iter().sum()
    }
}

/// `rows` rows of the model-like loop (one square root per state, as the concurrent model).
struct ModelRows<'a> {
    data: &'a RowData,
    rows: usize,
}

impl Task for ModelRows<'_> {
    type Output = f64;
    #[inline(always)]
    fn run(self) -> f64 {
        let n = ROW_STATES;
        let mut next = vec![0.0; n];
        for _ in 0..self.rows {
            for input in 0..ROW_INPUTS {
                let power_w = black_box(1000.0 + input as f64);
                let (voc, r) = (&self.data.voc[..n], &self.data.resistance[..n]);
                let half_g = &self.data.half_conductance[..n];
                let out = &mut next[..n];
                for i in 0..n {
                    let disc = voc[i] * voc[i] - 4.0 * r[i] * power_w;
                    let current = (voc[i] - disc.max(0.0).sqrt()) * half_g[i];
                    out[i] = 0.55 - current * 2.5e-5;
                }
                black_box(out);
            }
        }
        next.iter().sum()
    }
}

/// Evaluations per second of `job(rows)` on one thread and on every thread.
fn rate(rows: usize, job: impl Fn(usize) -> f64 + Sync) -> (f64, f64) {
    let evaluations = (rows * ROW_INPUTS * ROW_STATES) as f64;
    black_box(job(rows / 10 + 1));
    let best_of = |runs: usize, f: &dyn Fn() -> f64| {
        (0..runs)
            .map(|_| {
                let started = Instant::now();
                black_box(f());
                started.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let single = evaluations / best_of(3, &|| job(rows));
    let threads = rayon::current_num_threads();
    let all = threads as f64 * evaluations
        / best_of(3, &|| {
            (0..threads).into_par_iter().map(|_| job(rows)).sum::<f64>()
        });
    (single, all)
}

/// Measures the ceiling for `isa` (degraded to what the CPU supports) with `rows` rows of 231
/// inputs x 61 states per timed run (about 0.1 s per run at 1e9 evaluations/s for 7000 rows).
///
/// ```
/// let r = dp_solver::roofline::measure(dp_solver::Isa::detect(), 50);
/// assert!(r.update_per_s > 0.0 && r.evaluation_per_s < r.model_per_s);
/// ```
pub fn measure(isa: Isa, rows: usize) -> Roofline {
    let isa = match (isa, Isa::detect()) {
        (Isa::Avx512, Isa::Avx512) => Isa::Avx512,
        (Isa::Avx512 | Isa::Avx2, Isa::Avx512 | Isa::Avx2) => Isa::Avx2,
        _ => Isa::Scalar,
    };
    let data = RowData::new();
    let (update_per_s_1, update_per_s) = rate(rows, |rows| {
        let data = &data;
        simd::run(isa, UpdateRows { isa, data, rows })
    });
    let (model_per_s_1, model_per_s) = rate(rows, |rows| {
        let data = &data;
        simd::run(isa, ModelRows { data, rows })
    });
    Roofline {
        isa,
        threads: rayon::current_num_threads(),
        update_per_s_1,
        update_per_s,
        model_per_s_1,
        model_per_s,
        evaluation_per_s: 1.0 / (1.0 / update_per_s + 1.0 / model_per_s),
    }
}
