//! Property tests on random problems: the forward trace respects the bounds and is consistent
//! with the model, its cost is the sum of its stage costs (and equals the backward cost-to-go
//! when the dynamics land on grid points), and monotone problems have monotone cost-to-go.

use dp_solver::{
    BoundaryMethod, DpError, ForwardMode, Grid, InputRef, Kernel, Model, PointModel, Problem,
    Solution, Window,
};
use proptest::prelude::*;

const METHODS: [BoundaryMethod; 3] = [
    BoundaryMethod::None,
    BoundaryMethod::LevelSet,
    BoundaryMethod::Line,
];
const FORWARDS: [ForwardMode; 2] = [ForwardMode::Reevaluate, ForwardMode::InterpolateMap];

/// Random one-state model: x' = x + gain_k u + drift_k, cost price_k (u - target)^2 + slope x,
/// infeasible when u > limit_k and x > 0.8.
#[derive(Debug, Clone)]
struct Random1 {
    gain: Vec<f64>,
    drift: Vec<f64>,
    price: Vec<f64>,
    limit: Vec<f64>,
    target: f64,
    slope: f64,
}

impl Random1 {
    fn step(&self, k: usize, x: f64, u: f64) -> (f64, f64) {
        let next = x + self.gain[k] * u + self.drift[k];
        let cost = if u > self.limit[k] && x > 0.8 {
            f64::INFINITY
        } else {
            self.price[k] * (u - self.target).powi(2) + self.slope * x
        };
        (next, cost)
    }
}

impl PointModel<1, 1> for Random1 {
    fn point(&self, k: usize, x: [f64; 1], u: InputRef<'_, 1>) -> ([f64; 1], f64) {
        let (next, cost) = self.step(k, x[0], u.value[0]);
        ([next], cost)
    }
}

/// Random models with per-stage data for up to `stages` stages.
fn random1(stages: usize) -> impl Strategy<Value = Random1> {
    (
        prop::collection::vec(0.02f64..0.2, stages),
        prop::collection::vec(-0.05f64..0.05, stages),
        prop::collection::vec(0.0f64..2.0, stages),
        prop::collection::vec(-1.0f64..1.5, stages),
        -1.0f64..1.0,
        0.0f64..1.0,
    )
        .prop_map(|(gain, drift, price, limit, target, slope)| Random1 {
            gain,
            drift,
            price,
            limit,
            target,
            slope,
        })
}

/// A random one-state problem: `n` states on [0, 1], `m` inputs on [-1, 1], a start, a final
/// window `width_steps` grid steps wide and a model.
#[derive(Debug, Clone)]
struct OneState {
    stages: usize,
    n: usize,
    m: usize,
    x0: f64,
    window_lo: f64,
    width_steps: usize,
    model: Random1,
}

prop_compose! {
    /// One-state problems of up to `max_stages - 1` stages and `max_n - 1` states, their final
    /// windows at least `min_width` steps wide.
    fn one_state(max_stages: usize, max_n: usize, min_width: usize)(
        stages in 1..max_stages,
        n in 5..max_n,
        m in 2usize..9,
        x0 in 0.1f64..0.9,
        window_lo in 0.2f64..0.7,
        width_steps in min_width..6,
        model in random1(max_stages),
    ) -> OneState {
        OneState { stages, n, m, x0, window_lo, width_steps, model }
    }
}

impl OneState {
    /// The problem with every boundary method and forward mode.
    fn problems(&self) -> impl Iterator<Item = Problem<1, 1>> + '_ {
        let step = 1.0 / (self.n - 1) as f64;
        let window_hi = (self.window_lo + self.width_steps as f64 * step).min(1.0);
        let modes = METHODS
            .into_iter()
            .flat_map(|method| FORWARDS.map(|forward| (method, forward)));
        modes.map(move |(method, forward)| {
            Problem::<1, 1>::builder()
                .state_grids([Grid::new(0.0, 1.0, self.n).unwrap()])
                .input_grids([Grid::new(-1.0, 1.0, self.m).unwrap()])
                .stages(self.stages)
                .initial_state([self.x0])
                .final_window([Window::new(self.window_lo, window_hi)])
                .boundary(method)
                .forward(forward)
                .build()
                .unwrap()
        })
    }

    /// Every solution's trace is consistent with the model; infeasible problems say so.
    fn check_traces(&self) {
        for problem in self.problems() {
            match problem.solve(&self.model) {
                Ok(solution) => check_trace(&problem, &solution, |k, x, u| {
                    let (next, cost) = self.model.step(k, x[0], u[0]);
                    ([next], cost)
                }),
                Err(DpError::Infeasible { .. }) => {}
                Err(other) => panic!("{:?}: unexpected error {other}", problem.options().boundary),
            }
        }
    }
}

/// Checks that hold for every solution.
fn check_trace<const NX: usize, const NU: usize>(
    problem: &Problem<NX, NU>,
    solution: &Solution<NX, NU>,
    step: impl Fn(usize, [f64; NX], [f64; NU]) -> ([f64; NX], f64),
) {
    let n = problem.stages();
    assert_eq!(solution.states.len(), n + 1);
    assert_eq!(solution.inputs.len(), n);
    assert_eq!(solution.stage_costs.len(), n);
    assert_eq!(solution.states[0], problem.initial_state());
    for (k, x) in solution.states.iter().enumerate() {
        for d in 0..NX {
            let g = problem.state_grids()[d];
            let tolerance = 1e-9 * g.step();
            assert!(
                x[d] >= g.lo() - tolerance && x[d] <= g.hi() + tolerance,
                "stage {k}: state {x:?} outside the grid"
            );
        }
    }
    for (k, u) in solution.inputs.iter().enumerate() {
        for d in 0..NU {
            let g = problem.input_grids()[d];
            assert!(
                u[d] >= g.lo() - 1e-12 && u[d] <= g.hi() + 1e-12,
                "stage {k}: input {u:?} out of bounds"
            );
            if problem.options().forward == ForwardMode::Reevaluate {
                assert!(
                    (0..g.len()).any(|j| (g.value(j) - u[d]).abs() < 1e-12),
                    "stage {k}: re-evaluated input {u:?} is not a grid value"
                );
            }
        }
        // The trace is what the model does with these inputs.
        let (next, cost) = step(k, solution.states[k], *u);
        assert!(cost.is_finite(), "stage {k}: infeasible input in the trace");
        assert_eq!(cost, solution.stage_costs[k], "stage {k}: stage cost");
        assert_eq!(next, solution.states[k + 1], "stage {k}: next state");
    }
    let sum: f64 = solution.stage_costs.iter().sum();
    assert!((sum - solution.cost).abs() <= 1e-9 * sum.abs().max(1.0));
    assert!(solution.cost < problem.options().penalty);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn one_state_traces_are_consistent(case in one_state(12, 40, 1)) {
        case.check_traces();
    }

    #[test]
    fn grid_landing_cost_equals_cost_to_go(
        stages in 1usize..10,
        n in 4usize..15,
        x0_index in 0usize..15,
        prices in prop::collection::vec(0.0f64..3.0, 10),
        window_lo in 0usize..10,
        window_width in 0usize..4,
    ) {
        // x' = x + u on an integer grid, u in {-2, -1, 0, 1, 2}.
        struct Steps { prices: Vec<f64> }
        impl PointModel<1, 1> for Steps {
            fn point(&self, k: usize, x: [f64; 1], u: InputRef<'_, 1>) -> ([f64; 1], f64) {
                ([x[0] + u.value[0]], self.prices[k] * u.value[0].abs() + 0.1 * (x[0] - 3.0).abs())
            }
        }
        let last = (n - 1) as f64;
        let lo = (window_lo as f64).min(last);
        let window = Window::new(lo, (lo + window_width as f64).min(last));
        let x0 = (x0_index as f64).min(last);
        let model = Steps { prices };
        let mut costs = Vec::new();
        for method in METHODS {
            let problem = Problem::<1, 1>::builder()
                .state_grids([Grid::new(0.0, last, n).unwrap()])
                .input_grids([Grid::new(-2.0, 2.0, 5).unwrap()])
                .stages(stages)
                .initial_state([x0])
                .final_window([window])
                .boundary(method)
                .build()
                .unwrap();
            match problem.solve(&model) {
                Ok(solution) => {
                    prop_assert!((solution.cost - solution.cost_to_go_at_start).abs() < 1e-9,
                        "{method:?}: forward {} vs backward {}", solution.cost, solution.cost_to_go_at_start);
                    prop_assert!(solution.final_state_in_window);
                    costs.push(Some(solution.cost));
                }
                Err(DpError::Infeasible { .. }) => costs.push(None),
                Err(other) => panic!("{method:?}: unexpected error {other}"),
            }
        }
        // All methods agree on feasibility and on the optimum.
        for c in &costs[1..] {
            match (costs[0], *c) {
                (Some(a), Some(b)) => prop_assert!((a - b).abs() < 1e-9, "{costs:?}"),
                (None, None) => {}
                _ => prop_assert!(false, "methods disagree on feasibility: {costs:?}"),
            }
        }
    }

    #[test]
    fn cost_to_go_is_non_increasing_when_stage_cost_decreases_in_x(
        stages in 1usize..10,
        n in 3usize..30,
        m in 2usize..7,
        gains in prop::collection::vec(0.0f64..0.3, 10),
        prices in prop::collection::vec(0.0f64..2.0, 10),
        slopes in prop::collection::vec(0.0f64..1.0, 10),
    ) {
        // x' = clamp(x + gain u, 0, 1) is non-decreasing in x; cost price u^2 + slope (1 - x)
        // decreases in x; the window is the whole grid.
        struct Monotone { gains: Vec<f64>, prices: Vec<f64>, slopes: Vec<f64> }
        impl PointModel<1, 1> for Monotone {
            fn point(&self, k: usize, x: [f64; 1], u: InputRef<'_, 1>) -> ([f64; 1], f64) {
                let u = u.value[0];
                let next = (x[0] + self.gains[k] * u).clamp(0.0, 1.0);
                ([next], self.prices[k] * u * u + self.slopes[k] * (1.0 - x[0]))
            }
        }
        let model = Monotone { gains, prices, slopes };
        for method in METHODS {
            let problem = Problem::<1, 1>::builder()
                .state_grids([Grid::new(0.0, 1.0, n).unwrap()])
                .input_grids([Grid::new(-1.0, 1.0, m).unwrap()])
                .stages(stages)
                .initial_state([0.5])
                .final_window([Window::new(0.0, 1.0)])
                .boundary(method)
                .build()
                .unwrap();
            let solution = problem.solve(&model).unwrap();
            for k in 0..=stages {
                let j = solution.maps.cost_to_go(k);
                for i in 1..n {
                    prop_assert!(j[i] <= j[i - 1] + 1e-12,
                        "{method:?} stage {k}: J[{i}] = {} > J[{}] = {}", j[i], i - 1, j[i - 1]);
                }
            }
        }
    }

    #[test]
    fn two_state_traces_are_consistent(
        stages in 1usize..8,
        n0 in 3usize..12,
        n1 in 3usize..9,
        coupling in prop::sample::select(vec![0.0, 0.0, 0.3]),
        gain in 0.05f64..0.3,
        x0 in (0.2f64..0.8, 0.2f64..0.8),
        window0 in 0.3f64..0.6,
    ) {
        // x0' = x0 + gain u0 - 0.02 u1, x1' = (x1 + u1) / 2 + coupling (x0 - 0.5):
        // with coupling 0 the second state's update is the same along a row.
        struct Two { gain: f64, coupling: f64 }
        impl Two {
            fn step(&self, x: [f64; 2], u: [f64; 2]) -> ([f64; 2], f64) {
                (
                    [x[0] + self.gain * u[0] - 0.02 * u[1], 0.5 * (x[1] + u[1]) + self.coupling * (x[0] - 0.5)],
                    u[0] * u[0] + 0.3 * u[1] + 0.1 * x[1],
                )
            }
        }
        impl PointModel<2, 2> for Two {
            fn point(&self, _k: usize, x: [f64; 2], u: InputRef<'_, 2>) -> ([f64; 2], f64) {
                self.step(x, *u.value)
            }
        }
        let model = Two { gain, coupling };
        let step0 = 1.0 / (n0 - 1) as f64;
        for method in [BoundaryMethod::None, BoundaryMethod::LevelSet] {
            for forward in FORWARDS {
                let problem = Problem::<2, 2>::builder()
                    .state_grids([Grid::new(0.0, 1.0, n0).unwrap(), Grid::new(0.0, 1.0, n1).unwrap()])
                    .input_grids([Grid::new(-1.0, 1.0, 5).unwrap(), Grid::new(0.0, 1.0, 3).unwrap()])
                    .stages(stages)
                    .initial_state([x0.0, x0.1])
                    .final_window([Window::new(window0, (window0 + 2.0 * step0).min(1.0)), Window::new(0.0, 1.0)])
                    .boundary(method)
                    .forward(forward)
                    .build()
                    .unwrap();
                match problem.solve(&model) {
                    Ok(solution) => check_trace(&problem, &solution, |_k, x, u| model.step(x, u)),
                    Err(DpError::Infeasible { .. }) => {}
                    Err(other) => panic!("{method:?}: unexpected error {other}"),
                }
            }
        }
    }
}

/// Solves `problem` with both kernels: the same outcome, and the same cost-to-go, trace and cost
/// to rounding (the fast kernel performs the same operations, so in practice bit for bit).
fn kernels_agree<const NX: usize, const NU: usize, M: Model<NX, NU>>(
    problem: &Problem<NX, NU>,
    model: &M,
) -> Result<(), TestCaseError> {
    let with = |kernel| problem.with_kernel(kernel).solve(model);
    let close = |a: f64, b: f64| a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
    match (with(Kernel::Reference), with(Kernel::Fast)) {
        (Ok(r), Ok(f)) => {
            for k in 0..=problem.stages() {
                let (jr, jf) = (r.maps.cost_to_go(k), f.maps.cost_to_go(k));
                for (a, b) in jr.iter().zip(jf) {
                    prop_assert!(close(*a, *b), "J_{k}: {a} vs {b}");
                }
            }
            prop_assert!(close(r.cost, f.cost), "{} vs {}", r.cost, f.cost);
            prop_assert_eq!(r.inputs, f.inputs);
        }
        (Err(r), Err(f)) => prop_assert_eq!(r.to_string(), f.to_string()),
        (r, f) => prop_assert!(false, "outcomes differ: {:?} vs {:?}", r.err(), f.err()),
    }
    Ok(())
}

/// Two states whose second update is constant along a row (the fast lookup-table path), with an
/// infeasible corner.
struct Coupled {
    gain: f64,
    limit: f64,
}

impl PointModel<2, 2> for Coupled {
    fn point(&self, _k: usize, x: [f64; 2], u: InputRef<'_, 2>) -> ([f64; 2], f64) {
        let next = [
            x[0] + self.gain * u.value[0] - 0.02 * u.value[1],
            0.5 * (x[1] + u.value[1]),
        ];
        let cost = if u.value[0] > self.limit && x[0] > 0.7 {
            f64::INFINITY
        } else {
            u.value[0] * u.value[0] + 0.3 * u.value[1] + 0.1 * x[1]
        };
        (next, cost)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn fast_and_reference_kernels_agree(
        case in one_state(10, 70, 2),
        two in (3usize..20, 3usize..9, 0.05f64..0.3, -1.0f64..1.0),
    ) {
        for problem in case.problems() {
            kernels_agree(&problem, &case.model)?;
        }
        let (stages, x0, window_lo) = (case.stages, case.x0, case.window_lo);
        let (n0, n1, gain, limit) = two;
        let step0 = 1.0 / (n0 - 1) as f64;
        for method in [BoundaryMethod::None, BoundaryMethod::LevelSet] {
            let problem = Problem::<2, 2>::builder()
                .state_grids([Grid::new(0.0, 1.0, n0).unwrap(), Grid::new(0.0, 1.0, n1).unwrap()])
                .input_grids([Grid::new(-1.0, 1.0, 5).unwrap(), Grid::new(0.0, 1.0, 3).unwrap()])
                .stages(stages)
                .initial_state([x0, 0.5])
                .final_window([Window::new(window_lo, (window_lo + 2.0 * step0).min(1.0)), Window::new(0.0, 1.0)])
                .boundary(method)
                .build()
                .unwrap();
            kernels_agree(&problem, &Coupled { gain, limit })?;
        }
    }
}

/// The case proptest found where the level-set rule's least-infeasible input led the
/// re-evaluating forward pass outside the grid box: it now ends with `Infeasible`.
#[test]
fn a_forward_pass_that_would_leave_the_grid_ends_infeasible() {
    // (the model's data covers 12 stages; the problem uses 8)
    let stage_data = |values: [f64; 8], rest: f64| {
        let mut all = values.to_vec();
        all.resize(12, rest);
        all
    };
    let case = OneState {
        stages: 8,
        n: 34,
        m: 2,
        x0: 0.3875323412640838,
        window_lo: 0.21462021737102294,
        width_steps: 4,
        model: Random1 {
            gain: stage_data(
                [
                    0.14062669707434242,
                    0.11393705347280379,
                    0.1554125906393181,
                    0.03448007734009798,
                    0.19904082874599333,
                    0.1133073312278762,
                    0.11932348504385351,
                    0.1262682390376708,
                ],
                0.02,
            ),
            drift: stage_data(
                [
                    0.0,
                    -0.01814603940690871,
                    0.01763631734932855,
                    0.02627098101876367,
                    0.02848632394480582,
                    0.0,
                    0.03829113855640059,
                    -0.04797963141674466,
                ],
                0.0,
            ),
            price: stage_data(
                [
                    0.0,
                    1.9532326273732479,
                    0.0,
                    1.9202368316030696,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
                0.0,
            ),
            limit: vec![0.0; 12],
            target: 0.6465177111577689,
            slope: 0.0,
        },
    };
    case.check_traces();
}
