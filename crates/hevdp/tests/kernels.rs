//! The fast kernel against the reference kernel on the thesis problems and the dpm benchmark:
//! cost-to-go of every stage and optimal cost within 1e-4 relative, fuel of the optimal traces
//! within 0.01 %.

use dp_solver::{BoundaryMethod, ForwardMode, Grid, Kernel, Model, Problem, Solution, Window};
use hev_physics::Vehicle;
use hev_physics::cycle::Cycle;
use hev_physics::simplified::{self, exogenous_from_cycle};
use hevdp::dpm_bench::{self, BenchConfig};
use hevdp::problems::{self, SolveConfig};
use hevdp::thesis::{ConcurrentModel, EmModel, ProblemKind, SocGridBattery, SplitModel, VscModel};

mod support;

const COST_RELATIVE: f64 = 1e-4;
const FUEL_RELATIVE: f64 = 1e-4;

fn cycle(seconds: usize) -> Cycle {
    support::cycle_start("ftp75", seconds)
}

fn relative(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

/// Solves with both kernels and checks every stage's cost-to-go and the optimal costs.
fn both<const NX: usize, const NU: usize, M: Model<NX, NU>>(
    problem: &Problem<NX, NU>,
    model: &M,
    label: &str,
) -> [Solution<NX, NU>; 2] {
    let with = |kernel| problem.with_kernel(kernel).solve(model).unwrap();
    let reference = with(Kernel::Reference);
    let fast = with(Kernel::Fast);
    let mut worst = 0.0f64;
    for k in 0..=problem.stages() {
        let (r, f) = (reference.maps.cost_to_go(k), fast.maps.cost_to_go(k));
        for (i, (&a, &b)) in r.iter().zip(f).enumerate() {
            let rel = relative(a, b);
            worst = worst.max(rel);
            assert!(rel <= COST_RELATIVE, "{label}: J_{k}[{i}] {a} vs {b}");
        }
    }
    let start = relative(reference.cost_to_go_at_start, fast.cost_to_go_at_start);
    let cost = relative(reference.cost, fast.cost);
    eprintln!(
        "{label}: largest relative difference of J {worst:e}, of J_0(x0) {start:e}, of the optimal cost {cost:e}"
    );
    assert!(start <= COST_RELATIVE && cost <= COST_RELATIVE, "{label}");
    [reference, fast]
}

fn grid(range: (f64, f64), n: usize) -> Grid {
    Grid::new(range.0, range.1, n).unwrap()
}

/// A one-state problem of `stages` stages on the (state, input) `grids`, by the boundary line.
fn line_problem(
    grids: (Grid, Grid),
    stages: usize,
    start: f64,
    window: (f64, f64),
) -> Problem<1, 1> {
    Problem::<1, 1>::builder()
        .state_grids([grids.0])
        .input_grids([grids.1])
        .stages(stages)
        .initial_state([start])
        .final_window([Window::new(window.0, window.1)])
        .boundary(BoundaryMethod::Line)
        .build()
        .unwrap()
}

#[test]
fn thesis_problems_agree_in_cost_to_go() {
    let vehicle = Vehicle::default_vehicle();
    let exo = exogenous_from_cycle(&vehicle, &cycle(400), 1.0, 0.9).unwrap();
    let n = exo.len();
    let (soc, rrsr) = (
        grid(problems::SOC_RANGE, 61),
        grid(problems::RRSR_RANGE, 41),
    );
    let (tsr, tsf) = (
        grid(simplified::TSR_RANGE, 11),
        grid(simplified::TSF_RANGE, 6),
    );
    let split = SplitModel::new(&vehicle, exo.clone(), tsr.values(), true, 1.0);
    let em = line_problem((soc, tsr), n, problems::SOC_START, problems::SOC_FINAL);
    let em_model = EmModel {
        split: &split,
        tsf: vehicle.transfer_case.default_tsf,
    };
    both(&em, &em_model, "EM, boundary line");

    let vsc_split = SplitModel::new(&vehicle, exo.clone(), vec![1.0], false, 1.0);
    let vsc = line_problem((rrsr, tsf), n, problems::RRSR_START, problems::RRSR_FINAL);
    both(&vsc, &VscModel { split: &vsc_split }, "VSC, boundary line");

    let concurrent_model = ConcurrentModel {
        split: &split,
        slip_weight_g: problems::DEFAULT_SLIP_WEIGHT_G,
        soc_grid: SocGridBattery::new(&vehicle, soc.values()),
        rrsr_grid: rrsr.values(),
    };
    for boundary in [BoundaryMethod::LevelSet, BoundaryMethod::None] {
        let concurrent = Problem::<2, 2>::builder()
            .state_grids([soc, rrsr])
            .input_grids([tsr, tsf])
            .stages(n)
            .initial_state([problems::SOC_START, problems::RRSR_START])
            .final_window([
                Window::new(problems::SOC_FINAL.0, problems::SOC_FINAL.1),
                Window::new(problems::RRSR_FINAL.0, problems::RRSR_FINAL.1),
            ])
            .boundary(boundary)
            .build()
            .unwrap();
        let [reference, fast] = both(
            &concurrent,
            &concurrent_model,
            &format!("concurrent, {boundary:?}"),
        );
        // The fast kernel solves one RRSR row per `row_key` and copies it: still bit for bit.
        assert_same_bits(&reference, &fast, &format!("concurrent, {boundary:?}"));
    }
}

/// Cost-to-go, level set and optimal inputs of every stage identical bit for bit.
fn assert_same_bits<const NX: usize, const NU: usize>(
    a: &Solution<NX, NU>,
    b: &Solution<NX, NU>,
    label: &str,
) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for k in 0..=a.maps.stages() {
        assert_eq!(
            bits(a.maps.cost_to_go(k)),
            bits(b.maps.cost_to_go(k)),
            "{label}: J_{k}"
        );
        assert_eq!(
            a.maps.level_set(k).map(bits),
            b.maps.level_set(k).map(bits),
            "{label}: level set {k}"
        );
    }
    for k in 0..a.maps.stages() {
        let map = |s: &Solution<NX, NU>| {
            s.maps
                .input_map(k)
                .map(|m| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
        };
        assert_eq!(map(a), map(b), "{label}: inputs {k}");
    }
    assert_eq!(a.cost.to_bits(), b.cost.to_bits(), "{label}: cost");
}

#[test]
fn thesis_problems_agree_in_fuel() {
    let vehicle = Vehicle::default_vehicle();
    let c = cycle(600);
    let exo = exogenous_from_cycle(&vehicle, &c, 1.0, 0.9).unwrap();
    for problem in [ProblemKind::Em, ProblemKind::Vsc, ProblemKind::Concurrent] {
        let solve = |kernel| {
            let cfg = support::solve_config(problem, &vehicle, &c.name, exo.clone());
            problems::solve(&SolveConfig { kernel, ..cfg })
                .unwrap()
                .summary
        };
        let (reference, fast) = (solve(Kernel::Reference), solve(Kernel::Fast));
        assert_eq!(reference.kernel, "reference");
        assert!(fast.kernel.starts_with("fast-"), "{}", fast.kernel);
        let fuel = relative(reference.fuel_g, fast.fuel_g);
        let cost = relative(reference.cost, fast.cost);
        eprintln!(
            "{problem:?}: fuel {} g vs {} g (relative {fuel:e}), cost relative {cost:e}",
            reference.fuel_g, fast.fuel_g
        );
        assert!(fuel <= FUEL_RELATIVE, "{problem:?}");
        assert!(cost <= COST_RELATIVE, "{problem:?}");
    }
}

#[test]
fn dpm_benchmark_agrees() {
    for (boundary, forward) in [
        (BoundaryMethod::Line, ForwardMode::InterpolateMap),
        (BoundaryMethod::Line, ForwardMode::Reevaluate),
        (BoundaryMethod::None, ForwardMode::InterpolateMap),
        (BoundaryMethod::LevelSet, ForwardMode::Reevaluate),
    ] {
        let config = BenchConfig {
            boundary,
            forward,
            ..BenchConfig::default()
        };
        let cycle = dpm_bench::load_cycle("udds").unwrap();
        let soc = grid(dpm_bench::SOC_RANGE, config.soc_points).values();
        let vehicle = dpm_bench::DpmHev::new(
            dpm_bench::stage_demands(&cycle.time_s, &cycle.speed_mps).unwrap(),
        )
        .on_soc_grid(soc);
        let problem = dpm_bench::problem(&vehicle, &config).unwrap();
        let [reference, fast] = both(&problem, &vehicle, &format!("dpm {boundary:?} {forward:?}"));
        // The benchmark's cost is the fuel of the optimal trace.
        assert!(relative(reference.cost, fast.cost) <= FUEL_RELATIVE);
        let report = |kernel| {
            dpm_bench::run(&BenchConfig {
                kernel,
                ..config.clone()
            })
            .unwrap()
        };
        let (r, f) = (report(Kernel::Reference), report(Kernel::Fast));
        assert_eq!(r.kernel, Kernel::Reference);
        assert!(r.isa.is_none() && f.isa.is_some());
        assert!(relative(r.fuel_kg, f.fuel_kg) <= FUEL_RELATIVE);
    }
}
