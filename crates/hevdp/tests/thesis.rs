//! Invariants of the thesis problems on the simplified model (SPEC 5, issue tests).

use dp_solver::{BoundaryMethod, Grid, Problem, Window};
use hev_physics::Vehicle;
use hev_physics::cycle::Cycle;
use hev_physics::simplified::{SimplifiedState, SplitInput, exogenous_from_cycle, simplified_step};
use hevdp::extract::{CaseSolutions, derive_tables};
use hevdp::problems::{self, GridSizes, SolveConfig};
use hevdp::thesis::{EmModel, ProblemKind, SplitModel};

mod support;

fn short_cycle(seconds: usize) -> Cycle {
    support::cycle_start("udds", seconds)
}

fn config(
    problem: ProblemKind,
    cycle: &Cycle,
    grid: GridSizes,
    boundary: Option<BoundaryMethod>,
) -> SolveConfig {
    let vehicle = Vehicle::default_vehicle();
    let exo = exogenous_from_cycle(&vehicle, cycle, 1.0, 0.9).unwrap();
    SolveConfig {
        grid,
        boundary,
        ..support::solve_config(problem, &vehicle, &cycle.name, exo)
    }
}

#[test]
fn em_cost_to_go_does_not_rise_with_soc() {
    // More charge never costs more fuel to finish the cycle in the window: J_0 is non-increasing
    // in SOC wherever it is feasible.
    let veh = Vehicle::default_vehicle();
    let cycle = short_cycle(300);
    let exo = exogenous_from_cycle(&veh, &cycle, 1.0, 0.9).unwrap();
    let tsr = Grid::new(0.0, 2.0, 21).unwrap();
    let split = SplitModel::new(&veh, exo.clone(), tsr.values(), true, 1.0);
    let problem = Problem::<1, 1>::builder()
        .state_grids([Grid::new(0.4, 0.7, 61).unwrap()])
        .input_grids([tsr])
        .stages(exo.len())
        .initial_state([0.5])
        .final_window([Window::new(0.5, 0.51)])
        .boundary(BoundaryMethod::Line)
        .build()
        .unwrap();
    let sol = problem
        .solve(&EmModel {
            split: &split,
            tsf: veh.transfer_case.default_tsf,
        })
        .unwrap();
    let j0 = sol.maps.cost_to_go(0);
    let feasible: Vec<f64> = j0.iter().copied().filter(|&j| j < 999.0).collect();
    assert!(
        feasible.len() > 10,
        "too few feasible states: {}",
        feasible.len()
    );
    for w in feasible.windows(2) {
        assert!(
            w[1] <= w[0] + 1e-6,
            "cost-to-go rises with SOC: {} -> {}",
            w[0],
            w[1]
        );
    }
    // and the spread is real: charge is worth fuel
    assert!(feasible.first().unwrap() > feasible.last().unwrap());
}

#[test]
fn forward_traces_respect_every_bound() {
    let cycle = short_cycle(400);
    for problem in [ProblemKind::Em, ProblemKind::Vsc, ProblemKind::Concurrent] {
        let r = problems::solve(&config(problem, &cycle, support::TEST_GRID, None)).unwrap();
        for row in &r.trace {
            assert!(
                (0.4..=0.7).contains(&row.soc),
                "{problem:?} soc {}",
                row.soc
            );
            assert!(
                (0.3..=0.7).contains(&row.rrsr),
                "{problem:?} rrsr {}",
                row.rrsr
            );
            assert!((0.0..=2.0).contains(&row.tsr) && (0.0..=1.0).contains(&row.tsf));
            assert!(row.fuel_rate_g_per_s >= 0.0 && row.slip >= 0.0);
        }
        let s = &r.summary;
        assert!(s.cost.is_finite() && s.fuel_g > 0.0);
        if problem != ProblemKind::Vsc {
            assert!(
                (problems::SOC_FINAL.0 - 1e-6..=problems::SOC_FINAL.1 + 1e-6).contains(&s.soc_end),
                "{problem:?} {}",
                s.soc_end
            );
        }
    }
}

#[test]
fn infeasible_cycle_is_a_clear_error_not_nan() {
    // 0 -> 20 m/s in 2 s on snow: |a| > mu g.
    let cycle = Cycle {
        name: "too-hard".into(),
        time_s: (0..6).map(f64::from).collect(),
        speed_mps: vec![0.0, 10.0, 20.0, 20.0, 10.0, 0.0],
        mu: None,
    };
    let vehicle = Vehicle::default_vehicle();
    let exo = exogenous_from_cycle(&vehicle, &cycle, 1.0, 0.3).unwrap();
    for problem in [ProblemKind::Em, ProblemKind::Vsc, ProblemKind::Concurrent] {
        let cfg = support::solve_config(problem, &vehicle, &cycle.name, exo.clone());
        let e = problems::solve(&cfg).unwrap_err().to_string();
        assert!(e.contains("no feasible path"), "{problem:?}: {e}");
        assert!(!e.contains("NaN"), "{e}");
    }
}

/// The fuel of `what` with the boundary line at 61 SOC points within `limit` (relative) of
/// the fuel at 241 points.
fn assert_converged(what: &str, (coarse, fine): (f64, f64), limit: f64) {
    let rel = (coarse - fine).abs() / fine;
    eprintln!(
        "{what}, boundary line: 61 points {coarse:.6}, 241 points {fine:.6} ({:.3} %)",
        100.0 * rel
    );
    assert!(rel < limit, "{what}: {coarse} vs {fine}");
}

#[test]
fn boundary_line_at_61_points_agrees_with_241_points() {
    // The solver's claim, on the dpm benchmark: 61 SOC points with the boundary line are within
    // 0.2 % of 241 points.
    let fuel = |soc_points: usize| {
        let cfg = hevdp::dpm_bench::BenchConfig {
            soc_points,
            ..Default::default()
        };
        hevdp::dpm_bench::run(&cfg).unwrap().fuel_kg
    };
    assert_converged("dpm benchmark on UDDS, kg", (fuel(61), fuel(241)), 0.002);
    // The thesis EM problem converges more slowly (its cost-to-go bends more, with the idle and
    // fuel-cut operating points): measured 0.29 % at 61 points; keep it within 0.5 %.
    let cycle = Cycle::builtin("udds").unwrap();
    let em = |soc: usize| {
        let grid = GridSizes {
            soc,
            ..Default::default()
        };
        problems::solve(&config(
            ProblemKind::Em,
            &cycle,
            grid,
            Some(BoundaryMethod::Line),
        ))
        .unwrap()
        .summary
        .fuel_g
    };
    assert_converged("EM problem on UDDS, g", (em(61), em(241)), 0.005);
}

#[test]
fn tabulated_transitions_match_the_exact_simplified_step() {
    // The DP interpolates the split model on a grid of realised splits; at grid states it must
    // agree with the exact step.
    let veh = Vehicle::default_vehicle();
    let cycle = Cycle::builtin("ftp75").unwrap();
    let exo = exogenous_from_cycle(&veh, &cycle, 1.0, 0.5).unwrap();
    let tsr: Vec<f64> = (0..21).map(|i| 0.1 * i as f64).collect();
    let split = SplitModel::new(&veh, exo.clone(), tsr.clone(), true, 1.0);
    let (mut compared, mut fuel_err, mut soc_err, mut slip_err) = (0, 0.0f64, 0.0f64, 0.0f64);
    for k in (0..exo.len() - 1).step_by(7) {
        for (t, &tsr_v) in tsr.iter().enumerate().step_by(4) {
            for &tsf in &[0.0, 0.3, 0.6, 1.0] {
                for &rrsr in &[0.49, 0.5, 0.51] {
                    let Some((soc_next, _, fuel, slip)) = split.transition(k, t, tsf, 0.55, rrsr)
                    else {
                        continue;
                    };
                    let exact = simplified_step(
                        &veh,
                        &SimplifiedState { soc: 0.55, rrsr },
                        &SplitInput { tsr: tsr_v, tsf },
                        &exo[k],
                        &exo[k + 1],
                        1.0,
                    );
                    if exact.infeasible.is_some() {
                        continue;
                    }
                    compared += 1;
                    fuel_err = fuel_err.max((fuel - exact.fuel_g).abs() / exact.fuel_g.max(0.05));
                    soc_err = soc_err.max((soc_next - exact.next.soc).abs());
                    slip_err = slip_err.max((slip - (exact.wheel.rrsr - 0.5).abs()).abs());
                }
            }
        }
    }
    eprintln!(
        "{compared} pairs: fuel {fuel_err:.2e} (relative), soc {soc_err:.2e}, slip {slip_err:.2e}"
    );
    assert!(compared > 1000);
    assert!(fuel_err < 0.02, "fuel {fuel_err}");
    assert!(soc_err < 2e-5, "soc {soc_err}");
    assert!(slip_err < 5e-4, "slip {slip_err}");
}

/// A short cycle: launch, cruise, brake (enough for every table to have samples).
fn launch_cruise_brake() -> Cycle {
    let mut speed = vec![0.0];
    for k in 1..=120 {
        let t = f64::from(k);
        speed.push(if t < 20.0 {
            t
        } else if t < 60.0 {
            20.0 + 0.1 * (t - 20.0)
        } else if t < 100.0 {
            24.0 - 0.6 * (t - 60.0)
        } else {
            0.0
        });
    }
    Cycle {
        name: "short".into(),
        time_s: (0..speed.len()).map(|k| k as f64).collect(),
        speed_mps: speed.iter().map(|v: &f64| v.max(0.0)).collect(),
        mu: None,
    }
}

#[test]
fn extracted_tables_load_into_the_controller_and_report_their_axes() {
    let cycle = launch_cruise_brake();
    // (61 SOC points: the level-set method needs two grid steps across the final window)
    let grid = GridSizes {
        soc: 61,
        rrsr: 21,
        tsr: 11,
        tsf: 11,
    };
    let solve = |problem, soc_start| {
        let mut cfg = config(problem, &cycle, grid, None);
        cfg.soc_start = soc_start;
        problems::solve(&cfg).unwrap()
    };
    let cases: Vec<CaseSolutions> = [0.54, problems::SOC_START]
        .into_iter()
        .map(|soc| CaseSolutions {
            label: format!("short soc {soc}"),
            soc_start: soc,
            em: solve(ProblemKind::Em, soc),
            vsc_hybrid: Some(solve(ProblemKind::VscHybrid, problems::SOC_START)),
            concurrent: solve(ProblemKind::Concurrent, soc),
        })
        .collect();
    let radius = Vehicle::default_vehicle().chassis.params.wheel_radius_m;
    let (set, report) = derive_tables(&cases, radius).unwrap();
    assert_eq!(set.version, hev_tables::FORMAT_VERSION);
    let tables = hev_control::ControllerTables::from_set(&set).unwrap();
    assert!(
        tables.provenance.contains("short soc 0.5"),
        "{}",
        tables.provenance
    );
    assert_eq!(report.len(), 10);
    for r in &report {
        // every candidate axis is reported, kept ones are not flat, dropped ones are
        assert!(!r.axes.is_empty(), "{}", r.name);
        for a in &r.axes {
            assert_eq!(
                a.kept,
                a.range >= r.tolerance,
                "{} {}: {a:?}",
                r.name,
                a.axis
            );
        }
        let table = &set.tables[&r.name];
        let kept: Vec<&str> = r
            .axes
            .iter()
            .filter(|a| a.kept)
            .map(|a| a.axis.as_str())
            .collect();
        assert_eq!(table.axis_names(), kept, "{}", r.name);
        assert!(r.value_range.0 <= r.value_range.1);
    }
    // the engine-on share is a share, the TSR a TSR
    let share = &set.tables["em.engine_on_share"];
    assert!(share.values.iter().all(|v| (0.0..=1.0).contains(v)));
    assert!(
        set.tables["em.tsr_running"]
            .values
            .iter()
            .all(|v| (0.0..=2.0).contains(v))
    );
}

#[test]
fn committed_controller_tables_load_and_come_from_training_cycles_only() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fmu-controller/resources/tables.json");
    let committed = hev_tables::TableSet::load(&path).unwrap();
    assert_eq!(committed.version, hev_tables::FORMAT_VERSION);
    hev_control::ControllerTables::from_set(&committed).unwrap();
    let cycles = &committed.provenance.cycle;
    for training in ["ftp75", "hwfet", "us06"] {
        assert!(cycles.contains(training), "{cycles}");
    }
    // the controller's test cycles (docs/results.md) are never read by the extraction
    for test in ["udds", "wltc3b", "nedc", "jn1015", "india"] {
        assert!(
            !cycles.contains(test),
            "{test} in the training set: {cycles}"
        );
    }
}
