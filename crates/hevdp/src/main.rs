//! `hevdp`: dynamic programming for the parallel-HEV energy-management and stability problems.
//!
//! Each subcommand is a thin wrapper: argument parsing here, logic in the library modules.

use std::process::ExitCode;

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, Parser, Subcommand, ValueEnum};
use dp_solver::{BoundaryMethod, ForwardMode, Kernel};
use hevdp::dpm_bench;
use hevdp::problems::{self, GridSizes, SolveConfig};
use hevdp::sdp;
use hevdp::thesis::ProblemKind;

#[derive(Parser)]
#[command(
    name = "hevdp",
    version,
    about = "Dynamic programming for the parallel HEV (thesis ch. 3) and its benchmark"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve the dpm example HEV (shared/bench/dpm-hev-benchmark.md) and print one JSON object.
    BenchDpm(BenchDpmArgs),
    /// Solve one of the thesis problems and write summary.json, trace.csv and plots.
    Solve(SolveArgs),
    /// Solve the three problems and print the thesis Table 3.3 analogue.
    Compare(CompareArgs),
    /// Derive the controller's lookup tables from the optimal traces (rule extraction).
    Tables(TablesArgs),
    /// Stochastic DP (thesis 5.2.2): a time-invariant TSR policy from a Markov model of the
    /// driver trained on cycles; optionally evaluated against the deterministic DP on others.
    Sdp(SdpArgs),
    /// Measure the ceiling of the DP kernel's inner loop on this machine (level-set update and a
    /// square-root model loop, L1-resident) for each instruction set; one JSON line.
    BenchKernel(BenchKernelArgs),
}

#[derive(Args)]
struct BenchKernelArgs {
    /// Rows of 231 inputs x 61 states per timed run.
    #[arg(long, default_value_t = 4000)]
    rows: usize,
}

fn bench_kernel(args: &BenchKernelArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.rows > 0, "--rows must be positive");
    let detected = dp_solver::Isa::detect();
    let isas: Vec<dp_solver::Isa> = [
        dp_solver::Isa::Avx512,
        dp_solver::Isa::Avx2,
        dp_solver::Isa::Scalar,
    ]
    .into_iter()
    .filter(|&isa| match detected {
        dp_solver::Isa::Avx512 => true,
        dp_solver::Isa::Avx2 => isa != dp_solver::Isa::Avx512,
        dp_solver::Isa::Scalar => isa == dp_solver::Isa::Scalar,
    })
    .collect();
    let rooflines: Vec<_> = isas
        .iter()
        .map(|&isa| dp_solver::roofline::measure(isa, args.rows))
        .collect();
    println!(
        "{}",
        serde_json::json!({"detected": detected, "rooflines": rooflines})
    );
    Ok(())
}

#[derive(Args)]
struct SdpArgs {
    /// Training cycles, comma-separated (built-in names, CSVs in shared/cycles, or CSV paths).
    #[arg(long, value_delimiter = ',', default_value = "ftp75,hwfet,us06")]
    train: Vec<String>,
    /// Policy file to write (the controller FMU reads fmu-controller/resources/sdp_policy.json).
    #[arg(long, required_unless_present = "policy")]
    out: Option<PathBuf>,
    /// Use this policy file instead of solving (for --evaluate).
    #[arg(long, conflicts_with = "out")]
    policy: Option<PathBuf>,
    /// Road friction.
    #[arg(long, default_value_t = sdp::defaults::MU)]
    mu: f64,
    /// Vehicle parameter file (TOML); default: the compiled-in default vehicle.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Discount factor gamma (eq. 5.1).
    #[arg(long, default_value_t = sdp::defaults::DISCOUNT)]
    discount: f64,
    /// SOC penalty weight, g per unit SOC squared and step, outside the band.
    #[arg(long, default_value_t = sdp::defaults::PENALTY.weight_g)]
    penalty_weight: f64,
    /// Half width of the SOC band without penalty.
    #[arg(long, default_value_t = sdp::defaults::PENALTY.half_band)]
    penalty_band: f64,
    /// Centre of the SOC band.
    #[arg(long, default_value_t = sdp::defaults::PENALTY.target)]
    soc_target: f64,
    /// Step of the wheel power demand grid, kW.
    #[arg(long, default_value_t = sdp::defaults::DEMAND_STEP_W / 1000.0)]
    demand_step_kw: f64,
    /// Speed grid points on [0, 40] m/s (21: every 2 m/s).
    #[arg(long, default_value_t = sdp::defaults::SPEED_POINTS)]
    speed_points: usize,
    /// Lowest SOC of the grid.
    #[arg(long, default_value_t = sdp::defaults::SOC_RANGE.0)]
    soc_min: f64,
    /// Highest SOC of the grid.
    #[arg(long, default_value_t = sdp::defaults::SOC_RANGE.1)]
    soc_max: f64,
    /// SOC grid points.
    #[arg(long, default_value_t = sdp::defaults::SOC_POINTS)]
    soc_points: usize,
    /// TSR grid points on [0, 2].
    #[arg(long, default_value_t = sdp::defaults::TSR_POINTS)]
    tsr_points: usize,
    /// Pseudo-counts of the Markov model's prior per row.
    #[arg(long, default_value_t = hevdp::markov::MarkovOptions::default().smoothing)]
    smoothing: f64,
    /// Bound on the value error at convergence, g.
    #[arg(long, default_value_t = sdp::defaults::TOLERANCE)]
    tolerance: f64,
    /// Kernel of the Bellman and policy sweeps.
    #[arg(long, value_enum, default_value_t = KernelArg::Fast)]
    kernel: KernelArg,
    /// Forcing of the inexact policy iteration: each policy evaluation (BiCGSTAB with the
    /// aggregation preconditioner) stops at this fraction of the preceding error bound; 0:
    /// exact policy iteration with plain BiCGSTAB.
    #[arg(long, default_value_t = sdp::defaults::FORCING)]
    forcing: f64,
    /// Skip the exact-policy-iteration, value-iteration and modified-policy-iteration solves
    /// reported for comparison.
    #[arg(long)]
    no_comparison: bool,
    /// Folder for the PNG slices of the policy.
    #[arg(long, default_value = "out/sdp/policy")]
    plots: PathBuf,
    /// Skip the PNG plots.
    #[arg(long)]
    no_plots: bool,
    /// Also write the report (convergence, grids, Markov model) to this JSON file.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Cycles to evaluate on after the solve, comma-separated: the policy run on the simplified
    /// model from SOC 0.55, and the deterministic EM-only DP optimum (as `hevdp solve --problem em`).
    #[arg(long, value_delimiter = ',')]
    evaluate: Vec<String>,
    /// SOC correction of the evaluation, kg of fuel per J of stored battery energy.
    #[arg(long, default_value_t = 5.55e-8)]
    soc_correction_kg_per_j: f64,
}

#[derive(Args)]
struct TablesArgs {
    /// Training cases, comma-separated, each `CYCLE` or `CYCLE@MU` (MU where the cycle has no mu
    /// column; default 0.9). Only these cycles are read: the controller's test cycles stay unseen.
    /// Default: the `cases` of `--training-set`.
    #[arg(long, value_delimiter = ',')]
    train: Option<Vec<String>>,
    /// JSON file whose `cases` are the training cases when `--train` is not given (the one list
    /// scripts/tune.py reads too).
    #[arg(long, default_value = "data/controller/training_set.json")]
    training_set: PathBuf,
    /// Initial SOCs of the EM and concurrent solves of every case (the final window stays
    /// [0.55, 0.56]; starts away from it teach the SOC-dependent decisions).
    #[arg(long, value_delimiter = ',', default_value = "0.48,0.55,0.62")]
    soc_starts: Vec<f64>,
    /// TSF grid points of the hybrid VSC-only solves (one state, so a fine split grid is cheap).
    #[arg(long, default_value_t = 41)]
    vsc_tsf_points: usize,
    #[command(flatten)]
    model: ModelArgs,
    /// Table file to write (the controller FMU reads fmu-controller/resources/tables.json).
    #[arg(long)]
    out: PathBuf,
    /// Also write the extraction report (samples, axis ranges, dropped axes) to this JSON file.
    #[arg(long)]
    report: Option<PathBuf>,
}

#[derive(Args, Clone)]
struct CaseArgs {
    /// Built-in cycle name (ftp75, udds, hwfet, us06, wltc3b, nedc), a CSV in shared/cycles, or a CSV path.
    #[arg(long, default_value = "ftp75")]
    cycle: String,
    /// Road friction where the cycle has no mu column.
    #[arg(long, default_value_t = 0.9)]
    mu: f64,
    #[command(flatten)]
    model: ModelArgs,
}

/// The vehicle, cost and grids of a solve.
#[derive(Args, Clone)]
struct ModelArgs {
    /// Slip weight of the concurrent cost: grams of fuel per unit regulated slip |RRSR - 0.5|
    /// and second.
    #[arg(long, default_value_t = problems::DEFAULT_SLIP_WEIGHT_G)]
    slip_weight: f64,
    /// Initial SOC (the final SOC window stays [0.55, 0.56]).
    #[arg(long, default_value_t = problems::SOC_START)]
    soc_start: f64,
    /// Vehicle parameter file (TOML); default: the compiled-in default vehicle.
    #[arg(long)]
    params: Option<PathBuf>,
    /// SOC grid points.
    #[arg(long, default_value_t = GridSizes::default().soc)]
    soc_points: usize,
    /// RRSR grid points.
    #[arg(long, default_value_t = GridSizes::default().rrsr)]
    rrsr_points: usize,
    /// TSR grid points.
    #[arg(long, default_value_t = GridSizes::default().tsr)]
    tsr_points: usize,
    /// TSF grid points.
    #[arg(long, default_value_t = GridSizes::default().tsf)]
    tsf_points: usize,
    /// Boundary method (default: line for one state, level set for two).
    #[arg(long, value_enum)]
    boundary: Option<BoundaryArg>,
    /// DP kernel: the vectorised one, or the original scalar reference.
    #[arg(long, value_enum, default_value_t = KernelArg::Fast)]
    kernel: KernelArg,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
struct SolveArgs {
    /// Which problem.
    #[arg(long, value_enum)]
    problem: ProblemKind,
    #[command(flatten)]
    case: CaseArgs,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Skip the PNG plots.
    #[arg(long)]
    no_plots: bool,
}

#[derive(Args)]
struct CompareArgs {
    #[command(flatten)]
    case: CaseArgs,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Also write each problem's outputs under this folder, and the comparison plots.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Skip the PNG plots (with --out).
    #[arg(long)]
    no_plots: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum BoundaryArg {
    /// Boundary-line method (one state).
    Line,
    /// Penalty only.
    None,
    /// Level-set method.
    Levelset,
}

impl From<BoundaryArg> for BoundaryMethod {
    fn from(arg: BoundaryArg) -> Self {
        match arg {
            BoundaryArg::Line => BoundaryMethod::Line,
            BoundaryArg::None => BoundaryMethod::None,
            BoundaryArg::Levelset => BoundaryMethod::LevelSet,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum KernelArg {
    /// Vectorised (AVX-512 / AVX2 / baseline, detected at run time).
    Fast,
    /// The original scalar f64 kernel.
    Reference,
}

impl From<KernelArg> for Kernel {
    fn from(arg: KernelArg) -> Self {
        match arg {
            KernelArg::Fast => Kernel::Fast,
            KernelArg::Reference => Kernel::Reference,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum ForwardArg {
    /// Re-evaluate all inputs at the actual state.
    Reevaluate,
    /// Interpolate the stored input map (dpm's default).
    Map,
}

impl From<ForwardArg> for ForwardMode {
    fn from(arg: ForwardArg) -> Self {
        match arg {
            ForwardArg::Reevaluate => ForwardMode::Reevaluate,
            ForwardArg::Map => ForwardMode::InterpolateMap,
        }
    }
}

#[derive(Args)]
struct BenchDpmArgs {
    /// Cycle name (udds, hwfet, ...) looked up in data/cycles or shared/cycles, or a CSV path
    /// with header `time_s,speed_mps`.
    #[arg(long)]
    cycle: String,
    /// SOC grid points on [0.4, 0.7].
    #[arg(long, default_value_t = 61)]
    nx: usize,
    /// Input grid points on [-1, 1].
    #[arg(long, default_value_t = 21)]
    nu: usize,
    /// Boundary method.
    #[arg(long, value_enum, default_value_t = BoundaryArg::Line)]
    boundary: BoundaryArg,
    /// Forward pass (default: interpolate the input map, as dpm does).
    #[arg(long, value_enum, default_value_t = ForwardArg::Map)]
    forward: ForwardArg,
    /// DP kernel.
    #[arg(long, value_enum, default_value_t = KernelArg::Fast)]
    kernel: KernelArg,
    /// Print the JSON object on one line (default: pretty-printed).
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn bench_dpm(args: &BenchDpmArgs) -> anyhow::Result<()> {
    let config = dpm_bench::BenchConfig {
        cycle: args.cycle.clone(),
        soc_points: args.nx,
        input_points: args.nu,
        boundary: args.boundary.into(),
        forward: args.forward.into(),
        progress: !args.quiet,
        kernel: args.kernel.into(),
    };
    let report = dpm_bench::run(&config)?;
    let text = if args.json {
        serde_json::to_string(&report)?
    } else {
        serde_json::to_string_pretty(&report)?
    };
    println!("{text}");
    Ok(())
}

fn solve_config(problem: ProblemKind, case: &CaseArgs) -> anyhow::Result<SolveConfig> {
    anyhow::ensure!(
        case.mu > 0.0 && case.mu <= 1.5,
        "--mu {}: must be in (0, 1.5]",
        case.mu
    );
    let cycle = dpm_bench::load_cycle(&case.cycle)?;
    model_config(problem, &cycle, case.mu, &case.model)
}

fn model_config(
    problem: ProblemKind,
    cycle: &hev_physics::cycle::Cycle,
    mu: f64,
    case: &ModelArgs,
) -> anyhow::Result<SolveConfig> {
    anyhow::ensure!(
        case.slip_weight.is_finite() && case.slip_weight >= 0.0,
        "--slip-weight {}: must be finite and >= 0",
        case.slip_weight
    );
    let vehicle = match &case.params {
        Some(p) => hev_physics::Vehicle::from_toml_path(p)?,
        None => hev_physics::Vehicle::default_vehicle(),
    };
    anyhow::ensure!(
        case.soc_start >= problems::SOC_RANGE.0 && case.soc_start <= problems::SOC_RANGE.1,
        "--soc-start {}: must be in the DP's SOC range [{}, {}]",
        case.soc_start,
        problems::SOC_RANGE.0,
        problems::SOC_RANGE.1
    );
    let exo = hev_physics::simplified::exogenous_from_cycle(&vehicle, cycle, 1.0, mu)?;
    Ok(SolveConfig {
        problem,
        vehicle,
        cycle_name: cycle.name.clone(),
        exo,
        slip_weight_g: case.slip_weight,
        soc_start: case.soc_start,
        grid: GridSizes {
            soc: case.soc_points,
            rrsr: case.rrsr_points,
            tsr: case.tsr_points,
            tsf: case.tsf_points,
        },
        boundary: case.boundary.map(Into::into),
        progress: !case.quiet,
        kernel: case.kernel.into(),
    })
}

fn write_outputs(
    dir: &std::path::Path,
    result: &problems::SolveResult,
    plots: bool,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let summary = serde_json::to_string_pretty(&result.summary)?;
    std::fs::write(dir.join("summary.json"), summary + "\n")
        .with_context(|| format!("cannot write into {}", dir.display()))?;
    std::fs::write(dir.join("trace.csv"), problems::trace_csv(&result.trace))?;
    if plots {
        hevdp::plots::solve_plots(dir, &result.summary, &result.trace)?;
    }
    Ok(())
}

fn solve(args: &SolveArgs) -> anyhow::Result<()> {
    let cfg = solve_config(args.problem, &args.case)?;
    let result = problems::solve(&cfg)?;
    write_outputs(&args.out, &result, !args.no_plots)?;
    println!("{}", serde_json::to_string(&result.summary)?);
    Ok(())
}

fn compare(args: &CompareArgs) -> anyhow::Result<()> {
    let plots = args.out.is_some() && !args.no_plots;
    if plots {
        // Before the solves, not after them: a missing font is reported at once.
        hevdp::plots::ensure_font()?;
    }
    let mut results = Vec::new();
    let problems_solved = [
        ProblemKind::Em,
        ProblemKind::Vsc,
        ProblemKind::Concurrent,
        ProblemKind::VscHybrid,
    ];
    for problem in problems_solved {
        let cfg = solve_config(problem, &args.case)?;
        let result = problems::solve(&cfg)?;
        if let Some(dir) = &args.out {
            write_outputs(&dir.join(problem.name()), &result, plots)?;
        }
        results.push(result);
    }
    if let (Some(dir), true) = (&args.out, plots) {
        let [em, vsc, concurrent] =
            [&results[0], &results[1], &results[2]].map(|r| (&r.summary, r.trace.as_slice()));
        hevdp::plots::compare_plots(dir, em, vsc, concurrent)?;
    }
    // EM once more with the concurrent problem's boundary method, so the fuel comparison is at
    // equal discretization (the boundary line is more accurate than the level set on the same
    // grid, which would otherwise hide or fake the effect of concurrency).
    let mut em_same = solve_config(ProblemKind::Em, &args.case)?;
    em_same.boundary = Some(
        args.case
            .model
            .boundary
            .map(Into::into)
            .unwrap_or(dp_solver::BoundaryMethod::LevelSet),
    );
    let em_same = problems::solve(&em_same)?;
    // The concurrent problem once more with fuel alone: what the free split is worth for fuel.
    let mut fuel_only = solve_config(ProblemKind::Concurrent, &args.case)?;
    fuel_only.slip_weight_g = 0.0;
    let fuel_only = problems::solve(&fuel_only)?;
    let table = hevdp::compare::table_3_3(&hevdp::compare::Solves {
        em: &results[0].summary,
        em_same: &em_same.summary,
        vsc: &results[1].summary,
        vsc_hybrid: &results[3].summary,
        concurrent: &results[2].summary,
        concurrent_fuel_only: &fuel_only.summary,
    });
    if args.json {
        println!("{}", serde_json::to_string(&table)?);
    } else {
        println!("{}", hevdp::compare::markdown(&table));
    }
    Ok(())
}

/// The training cases of `hevdp tables`: `--train`, else the `cases` of `--training-set`.
fn training_cases(args: &TablesArgs) -> anyhow::Result<Vec<String>> {
    if let Some(train) = &args.train {
        return Ok(train.clone());
    }
    let path = &args.training_set;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("--training-set {}", path.display()))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("--training-set {}: not JSON", path.display()))?;
    let cases = json["cases"]
        .as_array()
        .and_then(|a| a.iter().map(|c| c.as_str().map(str::to_owned)).collect())
        .with_context(|| {
            format!(
                "--training-set {}: expected an object with \"cases\", a list of strings",
                path.display()
            )
        })?;
    Ok(cases)
}

fn tables(args: &TablesArgs) -> anyhow::Result<()> {
    let mut cases = Vec::new();
    let mut skipped = Vec::new();
    for entry in &training_cases(args)? {
        let (name, mu) = match entry.rsplit_once('@') {
            Some((name, mu)) => (
                name,
                mu.parse::<f64>()
                    .ok()
                    .filter(|m| *m > 0.0 && *m <= 1.5)
                    .with_context(|| format!("--train {entry}: MU must be a number in (0, 1.5]"))?,
            ),
            None => (entry.as_str(), 0.9),
        };
        let cycle = dpm_bench::load_cycle(name).with_context(|| format!("--train {entry}"))?;
        let vsc_model = ModelArgs {
            tsf_points: args.vsc_tsf_points,
            soc_start: problems::SOC_START,
            ..args.model.clone()
        };
        let mut vsc = match problems::solve(&model_config(
            ProblemKind::VscHybrid,
            &cycle,
            mu,
            &vsc_model,
        )?) {
            Ok(v) => Some(v),
            Err(e) => {
                let label = format!("{}@{mu} vsc_hybrid", cycle.name);
                eprintln!("[hevdp tables] {label}: left out: {e:#}");
                skipped.push(serde_json::json!({"case": label, "error": format!("{e:#}")}));
                None
            }
        };
        for &soc_start in &args.soc_starts {
            let model = ModelArgs {
                soc_start,
                ..args.model.clone()
            };
            let solve = |p| -> anyhow::Result<problems::SolveResult> {
                problems::solve(&model_config(p, &cycle, mu, &model)?)
            };
            let label = format!("{}@{mu} soc {soc_start}", cycle.name);
            eprintln!("[hevdp tables] {label}");
            // A start the DP cannot bring back into the final window (a cycle too demanding
            // for a low SOC) is left out and reported, not fatal.
            match solve(ProblemKind::Em).and_then(|em| Ok((em, solve(ProblemKind::Concurrent)?))) {
                Ok((em, concurrent)) => cases.push(hevdp::extract::CaseSolutions {
                    label,
                    soc_start,
                    em,
                    vsc_hybrid: vsc.take(),
                    concurrent,
                }),
                Err(e) => {
                    eprintln!("[hevdp tables] {label}: left out: {e:#}");
                    skipped.push(serde_json::json!({"case": label, "error": format!("{e:#}")}));
                }
            }
        }
    }
    let radius = match &args.model.params {
        Some(p) => hev_physics::Vehicle::from_toml_path(p)?,
        None => hev_physics::Vehicle::default_vehicle(),
    }
    .chassis
    .params
    .wheel_radius_m;
    let (set, report) = hevdp::extract::derive_tables(&cases, radius)?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    set.save(&args.out)?;
    let report = serde_json::json!({
        "out": args.out,
        "cases": cases.iter().map(|c| c.label.clone()).collect::<Vec<_>>(),
        "left_out": skipped,
        "tables": report,
    });
    if let Some(path) = &args.report {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}

fn sdp(args: &SdpArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.mu > 0.0 && args.mu <= 1.5,
        "--mu {}: must be in (0, 1.5]",
        args.mu
    );
    let vehicle = match &args.params {
        Some(p) => hev_physics::Vehicle::from_toml_path(p)?,
        None => hev_physics::Vehicle::default_vehicle(),
    };
    if !args.no_plots {
        // Before the solve: a missing font is reported at once.
        hevdp::plots::ensure_font()?;
    }
    let mut printed = serde_json::Map::new();
    let set = match &args.policy {
        Some(path) => hev_tables::TableSet::load(path)?,
        None => {
            let out = args
                .out
                .as_ref()
                .expect("clap requires --out without --policy");
            let train = args
                .train
                .iter()
                .map(|c| dpm_bench::load_cycle(c).with_context(|| format!("--train {c}")))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let mut cfg = sdp::SdpConfig::new(vehicle.clone(), train);
            cfg.mu = args.mu;
            cfg.discount = args.discount;
            cfg.penalty = sdp::SocPenalty {
                target: args.soc_target,
                half_band: args.penalty_band,
                weight_g: args.penalty_weight,
            };
            cfg.demand_step_w = args.demand_step_kw * 1000.0;
            cfg.speed_points = args.speed_points;
            cfg.soc_range = (args.soc_min, args.soc_max);
            cfg.soc_points = args.soc_points;
            cfg.tsr_points = args.tsr_points;
            cfg.markov.smoothing = args.smoothing;
            cfg.tolerance = args.tolerance;
            cfg.kernel = args.kernel.into();
            cfg.algorithm = sdp::algorithm(args.forcing)?;
            let data = sdp::build(cfg)?;
            let result = sdp::solve(data, !args.no_comparison)?;
            let set = sdp::policy_tables(&result)?;
            if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create {}", dir.display()))?;
            }
            sdp::save_policy(&set, out)?;
            printed.insert("out".into(), serde_json::json!(out));
            let report = serde_json::to_value(&result.report)?;
            if let Some(path) = &args.report {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir)
                        .with_context(|| format!("cannot create {}", dir.display()))?;
                }
                std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
                    .with_context(|| format!("cannot write {}", path.display()))?;
            }
            printed.insert("report".into(), report);
            set
        }
    };
    if !args.no_plots {
        let files = hevdp::sdp_plots::policy_plots(&args.plots, &set)?;
        printed.insert(
            "plots".into(),
            serde_json::json!(files.iter().map(|f| &f.path).collect::<Vec<_>>()),
        );
    }
    let mut evaluation = Vec::new();
    for name in &args.evaluate {
        let cycle = dpm_bench::load_cycle(name).with_context(|| format!("--evaluate {name}"))?;
        let sim = sdp::simulate(
            &vehicle,
            &set,
            &cycle,
            args.mu,
            0.55,
            args.soc_correction_kg_per_j,
        )?;
        let dp = sdp::dp_bound(&vehicle, &cycle, args.mu, args.soc_correction_kg_per_j)?;
        // The DP's fuel against its final SOC (for comparisons at equal battery energy change),
        // and the DP ending where the policy ended.
        // (A final SOC the cycle cannot reach, e.g. much charge on a short gentle cycle, is left out.)
        let curve: Vec<_> = [0.45, 0.5, 0.55, 0.6, 0.65]
            .into_iter()
            .filter_map(|t| sdp::dp_em_window(&vehicle, &cycle, args.mu, 0.55, (t, t + 0.01)).ok())
            .collect();
        let end = sim.soc_end.clamp(0.4005, 0.6995);
        let same_end = sdp::dp_em_window(
            &vehicle,
            &cycle,
            args.mu,
            0.55,
            (end - 0.0005, end + 0.0005),
        )?;
        evaluation.push(serde_json::json!({
            "cycle": cycle.name, "sdp_simplified": sim, "dp": dp, "dp_curve": curve,
            "dp_same_end_as_sdp": same_end,
        }));
    }
    if !args.evaluate.is_empty() {
        printed.insert("evaluation".into(), serde_json::json!(evaluation));
    }
    println!("{}", serde_json::to_string(&printed)?);
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::BenchDpm(args) => bench_dpm(args),
        Command::Solve(args) => solve(args),
        Command::Compare(args) => compare(args),
        Command::Tables(args) => tables(args),
        Command::Sdp(args) => sdp(args),
        Command::BenchKernel(args) => bench_kernel(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("hevdp: {error:#}");
            ExitCode::FAILURE
        }
    }
}
