//! Throughput of the backward recursion machinery (interpolation + minimum) on a synthetic
//! two-state problem of the concurrent problem's size: 61 x 41 states, 21 x 11 inputs.
//!
//! `model_only` runs just the model over every (row, input) of a stage, so the solver's own
//! cost per evaluation is the difference to the `solve_*` groups divided by the evaluations.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dp_solver::{BoundaryMethod, Grid, InputRef, InputSet, Model, Problem, Row, RowOut, Window};

const STAGES: usize = 10;

/// x0' = x0 + 0.02 u0 - 0.004 u1 (a store drained or filled by u0), x1' = (x1 + u1) / 2 (a
/// first-order actuator following u1); cost u0^2 + 0.1 u1 + 0.01 x0.
struct Synthetic;

struct SyntheticStage {
    drift: Vec<f64>,
    target: Vec<f64>,
    cost: Vec<f64>,
}

impl Model<2, 2> for Synthetic {
    type Stage = SyntheticStage;

    fn prepare(&self, _k: usize, inputs: &InputSet<2>) -> SyntheticStage {
        SyntheticStage {
            drift: inputs
                .iter()
                .map(|u| 0.02 * u.value[0] - 0.004 * u.value[1])
                .collect(),
            target: inputs.iter().map(|u| 0.5 * u.value[1]).collect(),
            cost: inputs
                .iter()
                .map(|u| u.value[0] * u.value[0] + 0.1 * u.value[1])
                .collect(),
        }
    }

    fn eval_row(
        &self,
        stage: &SyntheticStage,
        _k: usize,
        u: InputRef<'_, 2>,
        row: Row<'_, 2>,
        out: &mut RowOut<'_, 2>,
    ) {
        let n = row.x0.len();
        let drift = stage.drift[u.flat];
        let next1 = 0.5 * row.rest[1] + stage.target[u.flat];
        let cost = stage.cost[u.flat];
        let [next0, next1_out] = &mut out.next;
        let (next0, next1_out, cost_out) =
            (&mut next0[..n], &mut next1_out[..n], &mut out.cost[..n]);
        for i in 0..n {
            let x = row.x0[i];
            next0[i] = x + drift;
            next1_out[i] = next1;
            cost_out[i] = cost + 0.01 * x;
        }
    }
}

fn problem(method: BoundaryMethod) -> Problem<2, 2> {
    Problem::<2, 2>::builder()
        .state_grids([
            Grid::new(0.0, 1.0, 61).expect("grid"),
            Grid::new(0.0, 1.0, 41).expect("grid"),
        ])
        .input_grids([
            Grid::new(-1.0, 1.0, 21).expect("grid"),
            Grid::new(0.0, 1.0, 11).expect("grid"),
        ])
        .stages(STAGES)
        .initial_state([0.5, 0.5])
        .final_window([Window::new(0.45, 0.55), Window::new(0.0, 1.0)])
        .boundary(method)
        .build()
        .expect("valid benchmark problem")
}

fn evaluations(p: &Problem<2, 2>) -> u64 {
    (p.stages() * p.state_space().len() * p.inputs().len()) as u64
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("backward_61x41_states_21x11_inputs");
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(4));

    let none = problem(BoundaryMethod::None);
    group.throughput(Throughput::Elements(evaluations(&none)));
    group.bench_function("model_only", |b| {
        let space = none.state_space();
        let x0 = space.grids()[0].values();
        let n = x0.len();
        let mut next = [vec![0.0; n], vec![0.0; n]];
        let mut cost = vec![0.0; n];
        b.iter(|| {
            let mut sum = 0.0;
            for k in 0..STAGES {
                let stage = Synthetic.prepare(k, none.inputs());
                for row in 0..space.rows() {
                    let rest = space.row_rest(row);
                    for u in none.inputs().iter() {
                        let [a, b] = &mut next;
                        let mut out = RowOut {
                            next: [&mut a[..], &mut b[..]],
                            cost: &mut cost[..],
                        };
                        Synthetic.eval_row(&stage, k, u, Row { x0: &x0, rest }, &mut out);
                        sum += cost[n / 2];
                    }
                }
            }
            black_box(sum)
        });
    });
    group.bench_function("solve_none", |b| {
        b.iter(|| black_box(none.solve(&Synthetic).expect("feasible").cost))
    });
    let level = problem(BoundaryMethod::LevelSet);
    group.bench_function("solve_levelset", |b| {
        b.iter(|| black_box(level.solve(&Synthetic).expect("feasible").cost))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
