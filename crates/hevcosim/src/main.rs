//! `hevcosim`: the native co-simulation master.
//!
//! ```text
//! hevcosim [--cycle C] [--strategy S] [--mu M] [--soc-init X] [--step H] [--output-interval I]
//!          [--stop-time T] [--start-values NAME=VALUE ...] [--out DIR] [--plant P] [--controller C]
//! hevcosim run X.fmu [--start-time T0] [--stop-time T] [--step H] [--output-interval I]
//!          [--start-values NAME=VALUE ...] [--out DIR]
//! hevcosim soak [--runs N] [--cycle C] [--strategy S] [--plant P] [--controller C]
//!                           # N co-simulations in this process, resident memory after each
//! ```
//!
//! The coupled run is `scripts/cosim.py`'s (same options, result.csv, summary.json and the
//! summary line on stdout); exit code 2 for bad input, 1 when an FMU fails.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use hevcosim::Error;
use hevcosim::cosim::{self, RunConfig};
use hevcosim::standalone::{self, SoloConfig};
use hevcosim::values;

/// The workspace this binary was built in: the default place of dist/ and out/.
fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap_or_else(|_| PathBuf::from("."))
}

fn positive(text: &str) -> Result<f64, String> {
    let v = finite(text)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{text:?} must be a positive number"))
    }
}

fn finite(text: &str) -> Result<f64, String> {
    match values::parse_float(text) {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(format!("{text:?} is not a finite number")),
        None => Err(format!("{text:?} is not a number")),
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "hevcosim",
    version,
    about = "Co-simulate HevPlant.fmu with HevController.fmu (FMI 2.0 CS, Gauss-Seidel coupling, \
             as scripts/cosim.py) and write result.csv and summary.json; or run one FMU alone",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    cosim: CosimArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one FMI 2.0 Co-Simulation FMU alone (like `fmpy simulate`) and write a CSV of all
    /// its outputs.
    Run(RunArgs),
    /// Run the co-simulation N times back to back in this process (load, instantiate, run,
    /// free, unload) and print the resident memory after each run and its growth, as JSON.
    Soak(SoakArgs),
}

/// The coupled system of a co-simulation: the two FMUs, the cycle and the strategy.
#[derive(Args, Debug)]
struct SystemArgs {
    /// Plant `cycle`: a built-in name (ftp75, udds, hwfet, us06, wltc3b, nedc, or a low-friction
    /// scenario: ftp75_winter, us06_snow, udds_ice, wltc3b_snow, launch_ice) or a CSV path
    /// (time_s,speed_mps[,mu]); default: the plant's start value (ftp75).
    #[arg(long)]
    cycle: Option<String>,
    #[arg(long, help = strategy_help())]
    strategy: Option<String>,
    /// Plant FMU [default: <workspace>/dist/HevPlant.fmu].
    #[arg(long)]
    plant: Option<PathBuf>,
    /// Controller FMU [default: <workspace>/dist/HevController.fmu].
    #[arg(long)]
    controller: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct SoakArgs {
    #[command(flatten)]
    system: SystemArgs,
    /// Number of co-simulations.
    #[arg(long, default_value_t = 50)]
    runs: usize,
    /// End of each run, s (default: the cycle's duration).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    stop_time: Option<f64>,
    /// No line per run on stderr.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args, Debug)]
struct CosimArgs {
    #[command(flatten)]
    system: SystemArgs,
    /// Road friction where the cycle has no mu column (default: the plant's start value, 0.9).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    mu: Option<f64>,
    /// Initial battery SOC (default: the plant's start value, 0.55).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    soc_init: Option<f64>,
    /// Communication step, s.
    #[arg(long, value_parser = positive, default_value = "0.01")]
    step: f64,
    /// Interval of the rows of result.csv, s (a multiple of --step).
    #[arg(long, value_parser = positive, default_value = "0.1")]
    output_interval: f64,
    /// End of the run, s (default: the cycle's duration, the plant's cycle_duration).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    stop_time: Option<f64>,
    /// Start values of parameters or inputs of either FMU (routed to the one that has the
    /// variable; plant.NAME / controller.NAME to choose), typed from the model description.
    #[arg(long, num_args = 1.., value_name = "NAME=VALUE")]
    start_values: Vec<String>,
    /// Output folder for result.csv and summary.json [default: <workspace>/out/hevcosim].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write summary.json only (no result.csv; the rows are not even recorded), for sweeps.
    #[arg(long)]
    summary_only: bool,
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
    /// Testing the error path: from this time on, hand the plant a wrong communication point.
    #[arg(long, hide = true, value_parser = finite)]
    inject_plant_time_skew_from: Option<f64>,
}

#[derive(Args, Debug)]
struct RunArgs {
    /// The FMU (FMI 2.0, Co-Simulation, with a binary for this platform).
    fmu: PathBuf,
    /// Start time, s (default: the default experiment's, else 0).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    start_time: Option<f64>,
    /// Stop time, s (default: the default experiment's, else start + 1).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    stop_time: Option<f64>,
    /// Communication step, s (default: the default experiment's stepSize, else fmpy's
    /// automatic interval).
    #[arg(long, value_parser = positive)]
    step: Option<f64>,
    /// Interval of the rows, s, a multiple of the step (default: every step).
    #[arg(long, value_parser = positive)]
    output_interval: Option<f64>,
    /// Start values of parameters or inputs, typed from the model description.
    #[arg(long, num_args = 1.., value_name = "NAME=VALUE")]
    start_values: Vec<String>,
    /// Output folder for result.csv and summary.json [default: ./out/run-<FMU name>].
    #[arg(long)]
    out: Option<PathBuf>,
}

fn stderr_progress(label: String) -> impl FnMut(f64, f64) {
    let start = Instant::now();
    let mut last = f64::NEG_INFINITY;
    move |t, stop| {
        let elapsed = start.elapsed().as_secs_f64();
        if elapsed - last < 5.0 && t < stop {
            return;
        }
        last = elapsed;
        eprintln!(
            "[hevcosim] {label}: {t:7.1} / {stop:.0} s ({:3.0} %), {elapsed:5.1} s elapsed",
            100.0 * t / stop
        );
    }
}

/// The co-simulation of the given (or the workspace's) FMUs, cycle and strategy.
/// The help of `--strategy`, naming the strategies (from the controller's library).
fn strategy_help() -> String {
    let names = hevcosim::constants::STRATEGIES;
    format!(
        "Controller strategy: {} or 0-{} (default: the controller's start value, 0 {})",
        names.join(", "),
        names.len() - 1,
        names[0]
    )
}

fn base_config(system: SystemArgs) -> Result<RunConfig, Error> {
    let root = workspace();
    let mut config = RunConfig::new(
        system
            .plant
            .unwrap_or_else(|| root.join("dist/HevPlant.fmu")),
        system
            .controller
            .unwrap_or_else(|| root.join("dist/HevController.fmu")),
    );
    config.cycle = system.cycle;
    if let Some(s) = system.strategy {
        config.strategy = Some(values::strategy_code(&s)?.to_string());
    }
    Ok(config)
}

fn run_cosim(args: CosimArgs) -> Result<(), Error> {
    let root = workspace();
    let mut config = base_config(args.system)?;
    config.mu = args.mu;
    config.soc_init = args.soc_init;
    config.step = args.step;
    config.output_interval = args.output_interval;
    config.stop_time = args.stop_time;
    config.start_values = values::parse_assignments(&args.start_values)?;
    config.record = !args.summary_only;
    config.skew_plant_time_from = args.inject_plant_time_skew_from;
    let out = args.out.unwrap_or_else(|| root.join("out/hevcosim"));

    let label = format!(
        "{} {}",
        cosim::cycle_name(config.cycle.as_deref().unwrap_or("ftp75")),
        hevcosim::constants::STRATEGIES
            [values::strategy_code(config.strategy.as_deref().unwrap_or("0"))? as usize]
    );
    let mut report = stderr_progress(label);
    let result = cosim::run(&config, if args.quiet { None } else { Some(&mut report) })?;
    for note in &result.notes {
        eprintln!("hevcosim: {note}");
    }
    cosim::write_outputs(&result, &out)?;
    println!("{}", cosim::summary_line(&result.summary));
    Ok(())
}

fn run_solo(args: RunArgs) -> Result<(), Error> {
    let config = SoloConfig {
        fmu: args.fmu.clone(),
        start_time: args.start_time,
        stop_time: args.stop_time,
        step: args.step,
        output_interval: args.output_interval,
        start_values: values::parse_assignments(&args.start_values)?,
    };
    let result = standalone::run(&config)?;
    for note in &result.notes {
        eprintln!("hevcosim: {note}");
    }
    let out = args.out.unwrap_or_else(|| {
        let stem = args
            .fmu
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "fmu".into());
        PathBuf::from("out").join(format!("run-{stem}"))
    });
    standalone::write_outputs(&result, &out)?;
    println!("{}", hevcosim::json::compact(&result.summary));
    Ok(())
}

fn run_soak(args: SoakArgs) -> Result<(), Error> {
    let mut config = base_config(args.system)?;
    config.stop_time = args.stop_time;
    let total = args.runs;
    let mut report = |i: usize, run: &hevcosim::soak::SoakRun| {
        eprintln!(
            "[hevcosim] soak {i:3} / {total}: {:8} KiB resident, {:.3} l/100 km, {:.2} s",
            run.rss_kib, run.fuel_l_per_100km, run.wall_s
        );
    };
    let result = hevcosim::soak::soak(
        &config,
        args.runs,
        if args.quiet { None } else { Some(&mut report) },
    )?;
    print!("{}", result.to_json());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    hevcosim::log::install();
    let result = match cli.command {
        Some(Command::Run(args)) => run_solo(args),
        Some(Command::Soak(args)) => run_soak(args),
        None => run_cosim(cli.cosim),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Error::Usage(message)) => {
            eprintln!("hevcosim: error: {message}");
            ExitCode::from(2)
        }
        Err(Error::Cosim(message)) => {
            eprintln!("hevcosim: co-simulation failed: {message}");
            ExitCode::from(1)
        }
    }
}
