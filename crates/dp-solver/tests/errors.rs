//! Builder validation, infeasible problems and NaN from a model: typed errors, never NaN results.

use dp_solver::{
    BoundaryMethod, DpError, ForwardMode, Grid, InputRef, InputSet, Options, PointModel, Problem,
    Window,
};

/// x' = x + u with cost |u|; `blocked_stage`: every input infeasible there;
/// `nan_at`: the model returns NaN as cost (true) or next state (false) at that stage.
struct Integrator {
    blocked_stage: Option<usize>,
    nan_at: Option<(usize, bool)>,
}

impl Integrator {
    fn plain() -> Self {
        Self {
            blocked_stage: None,
            nan_at: None,
        }
    }
}

impl PointModel<1, 1> for Integrator {
    fn point(&self, k: usize, x: [f64; 1], u: InputRef<'_, 1>) -> ([f64; 1], f64) {
        let mut next = x[0] + u.value[0];
        let mut cost = if self.blocked_stage == Some(k) {
            f64::INFINITY
        } else {
            u.value[0].abs()
        };
        match self.nan_at {
            Some((stage, true)) if stage == k => cost = f64::NAN,
            Some((stage, false)) if stage == k => next = f64::NAN,
            _ => {}
        }
        ([next], cost)
    }
}

fn grid(lo: f64, hi: f64, n: usize) -> Grid {
    Grid::new(lo, hi, n).unwrap()
}

fn builder() -> dp_solver::ProblemBuilder<1, 1> {
    Problem::<1, 1>::builder()
        .state_grids([grid(0.0, 10.0, 11)])
        .input_grids([grid(-1.0, 1.0, 3)])
        .stages(4)
        .initial_state([5.0])
        .final_window([Window::new(4.0, 6.0)])
}

#[test]
fn grids_are_validated() {
    for (lo, hi, n) in [
        (0.0, 1.0, 0),
        (0.0, 1.0, 1),
        (1.0, 1.0, 5),
        (2.0, 1.0, 5),
        (f64::NAN, 1.0, 5),
        (0.0, f64::INFINITY, 5),
    ] {
        assert!(
            matches!(Grid::new(lo, hi, n), Err(DpError::InvalidGrid { .. })),
            "[{lo}, {hi}] x {n} accepted"
        );
    }
    assert!(matches!(
        InputSet::<1>::from_axes([vec![]]),
        Err(DpError::InvalidInputAxis { dim: 0 })
    ));
    assert!(matches!(
        InputSet::<2>::from_axes([vec![0.0], vec![f64::NAN]]),
        Err(DpError::InvalidInputAxis { dim: 1 })
    ));
}

#[test]
fn missing_fields_are_named() {
    let e = Problem::<1, 1>::builder().build().unwrap_err();
    assert_eq!(e, DpError::Missing("state_grids"));
    let e = Problem::<1, 1>::builder()
        .state_grids([grid(0.0, 1.0, 3)])
        .input_grids([grid(0.0, 1.0, 3)])
        .stages(3)
        .initial_state([0.5])
        .build()
        .unwrap_err();
    assert_eq!(e, DpError::Missing("final_window"));
}

#[test]
fn problem_definition_is_validated() {
    assert_eq!(builder().stages(0).build().unwrap_err(), DpError::NoStages);
    assert!(matches!(
        builder().initial_state([11.0]).build(),
        Err(DpError::InitialStateOutsideGrid { dim: 0, .. })
    ));
    assert!(matches!(
        builder().initial_state([f64::NAN]).build(),
        Err(DpError::InitialStateOutsideGrid { .. })
    ));
    for window in [
        Window::new(6.0, 4.0),
        Window::new(9.0, 10.5),
        Window::new(-1.0, 2.0),
        Window::new(f64::NAN, 2.0),
    ] {
        assert!(
            matches!(
                builder().final_window([window]).build(),
                Err(DpError::InvalidWindow { dim: 0, .. })
            ),
            "{window:?} accepted"
        );
    }
    // The penalty method needs a grid point inside the window; the others do not.
    let narrow = Window::new(4.2, 4.4);
    assert!(matches!(
        builder().final_window([narrow]).build(),
        Err(DpError::InvalidWindow { .. })
    ));
    for method in [BoundaryMethod::Line, BoundaryMethod::LevelSet] {
        let problem = builder().final_window([narrow]).boundary(method).build();
        assert!(problem.is_ok(), "{method:?}");
    }
    for penalty in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        assert!(matches!(
            builder().penalty(penalty).build(),
            Err(DpError::InvalidOption(_))
        ));
    }
    assert!(matches!(
        builder()
            .forward(ForwardMode::InterpolateMap)
            .store_input_map(false)
            .build(),
        Err(DpError::InvalidOption(_))
    ));
}

#[test]
fn boundary_line_needs_one_state() {
    let e = Problem::<2, 1>::builder()
        .state_grids([grid(0.0, 1.0, 3), grid(0.0, 1.0, 3)])
        .input_grids([grid(0.0, 1.0, 3)])
        .stages(2)
        .initial_state([0.5, 0.5])
        .final_window([Window::new(0.0, 1.0), Window::new(0.0, 1.0)])
        .boundary(BoundaryMethod::Line)
        .build()
        .unwrap_err();
    assert_eq!(e, DpError::LineNeedsOneState { states: 2 });
    assert!(e.to_string().contains("level-set"));
}

#[test]
fn options_replace_all_settings() {
    let options = Options {
        boundary: BoundaryMethod::LevelSet,
        penalty: 50.0,
        ..Options::default()
    };
    let problem = builder().options(options.clone()).build().unwrap();
    assert_eq!(problem.options(), &options);
    assert_eq!(Options::default().penalty, 1000.0);
    assert_eq!(Options::default().line_iterations, 5);
}

const METHODS: [BoundaryMethod; 3] = [
    BoundaryMethod::None,
    BoundaryMethod::Line,
    BoundaryMethod::LevelSet,
];

/// With every boundary method, `problem(method)` solved for `model` fails as infeasible at
/// `stage`, with a reason.
fn assert_infeasible_at(
    problem: impl Fn(BoundaryMethod) -> Problem<1, 1>,
    model: &Integrator,
    stage: usize,
) {
    for method in METHODS {
        match problem(method).solve(model) {
            Err(DpError::Infeasible { stage: at, reason }) => {
                assert_eq!(at, stage, "{method:?}: {reason}");
                assert!(!reason.is_empty());
            }
            other => panic!(
                "{method:?}: expected Infeasible, got {:?}",
                other.map(|s| s.cost)
            ),
        }
    }
}

#[test]
fn unreachable_window_is_an_error_not_nan() {
    // The feasible set exists at every stage but excludes x0 = 0.
    let problem = |method| {
        builder()
            .initial_state([0.0])
            .final_window([Window::new(8.0, 10.0)])
            .boundary(method)
            .build()
            .unwrap()
    };
    assert_infeasible_at(problem, &Integrator::plain(), 0);
}

#[test]
fn vanishing_feasible_set_names_its_stage() {
    let model = Integrator {
        blocked_stage: Some(2),
        nan_at: None,
    };
    assert_infeasible_at(
        |method| builder().boundary(method).build().unwrap(),
        &model,
        2,
    );
}

#[test]
fn nan_from_the_model_names_stage_and_input() {
    for method in METHODS {
        for as_cost in [true, false] {
            let problem = builder().boundary(method).build().unwrap();
            let model = Integrator {
                blocked_stage: None,
                nan_at: Some((1, as_cost)),
            };
            match problem.solve(&model) {
                Err(DpError::ModelNaN {
                    stage,
                    quantity,
                    input,
                    ..
                }) => {
                    assert_eq!(stage, 1, "{method:?}");
                    assert_eq!(quantity, if as_cost { "stage cost" } else { "next state" });
                    assert_eq!(input.len(), 1);
                }
                other => panic!(
                    "{method:?} as_cost={as_cost}: expected ModelNaN, got {:?}",
                    other.map(|s| s.cost)
                ),
            }
        }
    }
}

#[test]
fn feasible_problem_solves_and_reports_work() {
    let solution = builder()
        .build()
        .unwrap()
        .solve(&Integrator::plain())
        .unwrap();
    // x0 = 5 is already in [4, 6]: doing nothing is free.
    assert_eq!(solution.cost, 0.0);
    assert_eq!(solution.states.len(), 5);
    assert_eq!(solution.inputs.len(), 4);
    assert_eq!(solution.stats.backward_evaluations, 4 * 11 * 3);
    assert_eq!(solution.stats.forward_evaluations, 4 * 3);
    assert!(solution.stats.total_s >= solution.stats.backward_s);
    assert_eq!(solution.maps.cost_to_go(4)[5], 0.0);
    assert_eq!(solution.maps.cost_to_go(4)[0], 1000.0);
    assert_eq!(solution.maps.optimal_input(0, 5), Some([0.0]));
    assert!(solution.maps.level_set(0).is_none());
    assert!(solution.maps.boundary_lines().is_none());
}
