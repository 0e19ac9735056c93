//! Small problems whose dynamics land on grid points, so interpolation is exact and the DP
//! optimum must equal the best of all input sequences found by exhaustive search.

use dp_solver::{
    BoundaryMethod, DpError, ForwardMode, Grid, InputRef, PointModel, Problem, Window,
};

/// One state on 0..=10 (step 1), input u in {-1, 0, 1}, x' = x + u.
/// The cost depends on stage, state and input; some pairs are infeasible.
struct Walk1;

impl Walk1 {
    fn cost(k: usize, x: f64, u: f64) -> f64 {
        // Infeasible: climbing above 7.5 on even stages, descending below 2.5 on stage 3.
        if (u > 0.5 && x > 7.5 && k.is_multiple_of(2)) || (u < -0.5 && x < 2.5 && k == 3) {
            return f64::INFINITY;
        }
        let price = [1.0, 3.0, 0.5, 2.0, 1.5, 0.7][k % 6];
        price * (u + 1.0) + 0.3 * (x - 6.0).abs() + 0.05 * x * u
    }
}

impl PointModel<1, 1> for Walk1 {
    fn point(&self, k: usize, x: [f64; 1], u: InputRef<'_, 1>) -> ([f64; 1], f64) {
        ([x[0] + u.value[0]], Self::cost(k, x[0], u.value[0]))
    }
}

fn brute_force_1d(stages: usize, x0: f64, window: (f64, f64), grid: (f64, f64)) -> Option<f64> {
    let inputs = [-1.0, 0.0, 1.0];
    let mut best: Option<f64> = None;
    for code in 0..3usize.pow(stages as u32) {
        let (mut x, mut total, mut c) = (x0, 0.0, code);
        let mut ok = true;
        for k in 0..stages {
            let u = inputs[c % 3];
            c /= 3;
            let h = Walk1::cost(k, x, u);
            x += u;
            if !h.is_finite() || x < grid.0 || x > grid.1 {
                ok = false;
                break;
            }
            total += h;
        }
        if ok && x >= window.0 && x <= window.1 {
            best = Some(best.map_or(total, |b: f64| b.min(total)));
        }
    }
    best
}

fn problem_1d(
    method: BoundaryMethod,
    forward: ForwardMode,
    x0: f64,
    window: (f64, f64),
) -> Problem<1, 1> {
    Problem::<1, 1>::builder()
        .state_grids([Grid::new(0.0, 10.0, 11).unwrap()])
        .input_grids([Grid::new(-1.0, 1.0, 3).unwrap()])
        .stages(6)
        .initial_state([x0])
        .final_window([Window::new(window.0, window.1)])
        .boundary(method)
        .forward(forward)
        .build()
        .unwrap()
}

#[test]
fn one_state_matches_exhaustive_search_for_every_method() {
    for (x0, window) in [
        (3.0, (4.0, 6.0)),
        (0.0, (5.0, 6.0)),
        (9.0, (8.0, 8.0)),
        (5.0, (0.0, 2.0)),
    ] {
        let expected = brute_force_1d(6, x0, window, (0.0, 10.0)).expect("the cases are feasible");
        for method in [
            BoundaryMethod::None,
            BoundaryMethod::LevelSet,
            BoundaryMethod::Line,
        ] {
            for forward in [ForwardMode::Reevaluate, ForwardMode::InterpolateMap] {
                let solution = problem_1d(method, forward, x0, window)
                    .solve(&Walk1)
                    .unwrap();
                assert!(
                    (solution.cost - expected).abs() < 1e-9,
                    "{method:?}/{forward:?} x0={x0} window={window:?}: DP {} vs exhaustive {expected}",
                    solution.cost
                );
                assert!(
                    (solution.cost_to_go_at_start - expected).abs() < 1e-9,
                    "{method:?}: J_0(x0) = {} vs {expected}",
                    solution.cost_to_go_at_start
                );
                assert!(
                    solution.final_state_in_window,
                    "{method:?}: final state {:?}",
                    solution.states[6]
                );
                let sum: f64 = solution.stage_costs.iter().sum();
                assert!((sum - solution.cost).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn one_state_unreachable_window_is_infeasible_for_every_method() {
    // From 0, six unit steps reach at most 6.
    assert_eq!(brute_force_1d(6, 0.0, (7.0, 8.0), (0.0, 10.0)), None);
    for method in [
        BoundaryMethod::None,
        BoundaryMethod::LevelSet,
        BoundaryMethod::Line,
    ] {
        let error = problem_1d(method, ForwardMode::Reevaluate, 0.0, (7.0, 8.0))
            .solve(&Walk1)
            .unwrap_err();
        assert!(
            matches!(error, DpError::Infeasible { stage: 0, .. }),
            "{method:?}: {error}"
        );
    }
}

/// Two states: x0 on 0..=4, x1 on 0..=3 (step 1); inputs u0 in {-1, 0, 1}, u1 in {0, 1}.
/// `coupled = false`: x1' = x1 + u1 - (k odd) does not depend on x0 (the solver's row fast path);
/// `coupled = true`: x1' also drops when x0 >= 3 (the general path).
struct Walk2 {
    coupled: bool,
}

impl Walk2 {
    fn step(&self, k: usize, x: [f64; 2], u: [f64; 2]) -> ([f64; 2], f64) {
        let drop = if k % 2 == 1 { 1.0 } else { 0.0 }
            + if self.coupled && x[0] >= 3.0 {
                1.0
            } else {
                0.0
            };
        let next = [x[0] + u[0], x[1] + u[1] - drop];
        let cost = if u[0] > 0.5 && x[1] < 0.5 {
            f64::INFINITY // cannot climb with an empty second store
        } else {
            u[0].abs() * (1.0 + x[1]) + 2.0 * u[1] * (1.0 + (k % 3) as f64) + 0.5 * x[0]
        };
        (next, cost)
    }
}

impl PointModel<2, 2> for Walk2 {
    fn point(&self, k: usize, x: [f64; 2], u: InputRef<'_, 2>) -> ([f64; 2], f64) {
        self.step(k, x, *u.value)
    }
}

fn brute_force_2d(
    model: &Walk2,
    stages: usize,
    x0: [f64; 2],
    window: [(f64, f64); 2],
) -> Option<f64> {
    let inputs: Vec<[f64; 2]> = [-1.0, 0.0, 1.0]
        .iter()
        .flat_map(|&a| [0.0, 1.0].map(move |b| [a, b]))
        .collect();
    let mut best: Option<f64> = None;
    for code in 0..inputs.len().pow(stages as u32) {
        let (mut x, mut total, mut c) = (x0, 0.0, code);
        let mut ok = true;
        for k in 0..stages {
            let u = inputs[c % inputs.len()];
            c /= inputs.len();
            let (next, h) = model.step(k, x, u);
            if !h.is_finite() || !(0.0..=4.0).contains(&next[0]) || !(0.0..=3.0).contains(&next[1])
            {
                ok = false;
                break;
            }
            total += h;
            x = next;
        }
        let inside = (0..2).all(|d| x[d] >= window[d].0 && x[d] <= window[d].1);
        if ok && inside {
            best = Some(best.map_or(total, |b: f64| b.min(total)));
        }
    }
    best
}

/// Initial state and final window (lo, hi) per state.
type TwoStateCase = ([f64; 2], [(f64, f64); 2]);

/// Cases of the two-state problem.
const TWO_STATE_CASES: [TwoStateCase; 4] = [
    ([0.0, 1.0], [(2.0, 3.0), (1.0, 2.0)]),
    ([4.0, 3.0], [(0.0, 1.0), (0.0, 3.0)]),
    ([2.0, 0.0], [(4.0, 4.0), (2.0, 3.0)]),
    ([0.0, 0.0], [(4.0, 4.0), (3.0, 3.0)]),
];

#[test]
fn two_states_match_exhaustive_search() {
    for coupled in [false, true] {
        let model = Walk2 { coupled };
        for (x0, window) in TWO_STATE_CASES {
            let expected = brute_force_2d(&model, 5, x0, window);
            for method in [BoundaryMethod::None, BoundaryMethod::LevelSet] {
                let problem = Problem::<2, 2>::builder()
                    .state_grids([
                        Grid::new(0.0, 4.0, 5).unwrap(),
                        Grid::new(0.0, 3.0, 4).unwrap(),
                    ])
                    .input_grids([
                        Grid::new(-1.0, 1.0, 3).unwrap(),
                        Grid::new(0.0, 1.0, 2).unwrap(),
                    ])
                    .stages(5)
                    .initial_state(x0)
                    .final_window([
                        Window::new(window[0].0, window[0].1),
                        Window::new(window[1].0, window[1].1),
                    ])
                    .boundary(method)
                    .build()
                    .unwrap();
                match (problem.solve(&model), expected) {
                    (Ok(solution), Some(expected)) => {
                        assert!(
                            (solution.cost - expected).abs() < 1e-9,
                            "coupled={coupled} {method:?} x0={x0:?}: DP {} vs exhaustive {expected}",
                            solution.cost
                        );
                        assert!(solution.final_state_in_window);
                    }
                    (Err(DpError::Infeasible { .. }), None) => {}
                    (result, expected) => panic!(
                        "coupled={coupled} {method:?} x0={x0:?}: solver {:?} vs exhaustive {expected:?}",
                        result.map(|s| s.cost)
                    ),
                }
            }
        }
    }
}

#[test]
fn two_state_cases_include_feasible_and_infeasible_ones() {
    // Guards the test above against a case list that is all feasible or all infeasible.
    let outcomes: Vec<bool> = TWO_STATE_CASES
        .iter()
        .flat_map(|&(x0, window)| {
            [false, true].map(|coupled| brute_force_2d(&Walk2 { coupled }, 5, x0, window).is_some())
        })
        .collect();
    assert!(outcomes.iter().any(|&f| f), "{outcomes:?}");
    assert!(outcomes.iter().any(|&f| !f), "{outcomes:?}");
}
