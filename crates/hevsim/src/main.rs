//! `hevsim`: runs the dynamic plant over a drive cycle with a constant split and prints its
//! figures (the real controllers come with the controller FMU).
//!
//! ```text
//! hevsim --cycle ftp75 --split engine-only [--mu 0.9] [--soc-init 0.55] [--json]
//! hevsim --cycle udds --split fixed:0.8,0.6 --trace out/trace.csv
//! ```

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use hev_physics::Vehicle;
use hev_physics::cycle::Cycle;
use hev_physics::plant::PlantInit;
use hev_physics::run::{PlantRun, SplitCommand};

#[derive(Parser, Debug)]
#[command(
    version,
    about = "Runs the dynamic HEV plant over a drive cycle with a constant torque split"
)]
struct Args {
    /// Built-in cycle name (ftp75, udds, hwfet, us06, wltc3b, nedc, or a low-friction scenario
    /// such as udds_ice: see data/cycles/PROVENANCE.md) or a CSV path.
    #[arg(long, default_value = "ftp75")]
    cycle: String,
    /// `engine-only` (TSR 1, static TSF, no regeneration) or `fixed:TSR,TSF` (with regeneration).
    #[arg(long, default_value = "engine-only")]
    split: String,
    /// Road friction where the cycle has no `mu` column.
    #[arg(long, default_value_t = 0.9)]
    mu: f64,
    /// Initial state of charge.
    #[arg(long, default_value_t = 0.55)]
    soc_init: f64,
    /// Vehicle parameter file (TOML); default: the compiled-in default vehicle.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Internal step, s (at most 0.001).
    #[arg(long, default_value_t = 0.001)]
    dt: f64,
    /// Print exactly one JSON object.
    #[arg(long)]
    json: bool,
    /// Write a 1 Hz trace CSV of the main signals.
    #[arg(long)]
    trace: Option<PathBuf>,
}

fn parse_split(veh: &Vehicle, text: &str) -> Result<SplitCommand> {
    if text == "engine-only" {
        return Ok(SplitCommand::engine_only(veh));
    }
    let Some(rest) = text.strip_prefix("fixed:") else {
        bail!("--split {text:?}: expected `engine-only` or `fixed:TSR,TSF`");
    };
    let parts: Vec<&str> = rest.split(',').collect();
    if parts.len() != 2 {
        bail!("--split {text:?}: expected two numbers `fixed:TSR,TSF`");
    }
    let tsr: f64 = parts[0]
        .trim()
        .parse()
        .with_context(|| format!("--split: TSR {:?} is not a number", parts[0]))?;
    let tsf: f64 = parts[1]
        .trim()
        .parse()
        .with_context(|| format!("--split: TSF {:?} is not a number", parts[1]))?;
    if !(0.0..=2.0).contains(&tsr) {
        bail!("--split: TSR {tsr} outside [0, 2]");
    }
    if !(0.0..=1.0).contains(&tsf) {
        bail!("--split: TSF {tsf} outside [0, 1]");
    }
    Ok(SplitCommand {
        tsr,
        tsf,
        regen_enabled: true,
        torque_reduction: 0.0,
    })
}

fn main() -> Result<()> {
    let args = Args::parse();
    let veh = match &args.params {
        Some(p) => Vehicle::from_toml_path(p)?,
        None => Vehicle::default_vehicle(),
    };
    if !(args.mu > 0.0 && args.mu <= 1.5) {
        bail!("--mu {}: must be in (0, 1.5]", args.mu);
    }
    if !(0.0..=1.0).contains(&args.soc_init) {
        bail!("--soc-init {}: must be in [0, 1]", args.soc_init);
    }
    if !(args.dt > 0.0 && args.dt <= 0.001) {
        bail!("--dt {}: must be in (0, 0.001] s", args.dt);
    }
    let command = parse_split(&veh, &args.split)?;
    let cycle = Cycle::load(&args.cycle)?;
    let duration = cycle.duration_s();
    let mut run = PlantRun::new(
        veh.clone(),
        cycle,
        args.mu,
        PlantInit::from_vehicle(&veh, args.soc_init),
    );
    run.max_step_s = args.dt;
    let mut trace = match &args.trace {
        Some(path) => {
            let mut f = std::io::BufWriter::new(
                std::fs::File::create(path)
                    .with_context(|| format!("--trace {}", path.display()))?,
            );
            writeln!(
                f,
                "time_s,speed_mps,reference_speed_mps,torque_demand_nm,soc,gear,engine_speed_rad_s,engine_torque_nm,motor_torque_nm,fuel_rate_g_per_s,slip_front,slip_rear,rrsr,brake_torque_front_nm,brake_torque_rear_nm,coolant_temperature_k,battery_temperature_k"
            )?;
            Some(f)
        }
        None => None,
    };
    let started = Instant::now();
    let steps = duration.round() as usize;
    for _ in 0..steps {
        run.advance(1.0, &command);
        if let Some(f) = trace.as_mut() {
            let o = &run.state.last;
            writeln!(
                f,
                "{},{:.4},{:.4},{:.2},{:.6},{},{:.2},{:.2},{:.2},{:.5},{:.6},{:.6},{:.6},{:.1},{:.1},{:.2},{:.2}",
                run.state.motion.time_s,
                o.speed_m_per_s,
                o.reference_speed_m_per_s,
                o.torque_demand_nm,
                o.soc,
                o.gear,
                o.engine_speed_rad_s,
                o.engine_torque_nm,
                o.motor_torque_nm,
                o.fuel_rate_g_per_s,
                o.slip_front,
                o.slip_rear,
                o.rrsr,
                o.brake_torque_front_nm,
                o.brake_torque_rear_nm,
                o.coolant_temperature_k,
                o.battery_temperature_k
            )?;
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let s = run.summary();
    if args.json {
        let obj = serde_json::json!({
            "cycle": run.cycle.name,
            "split": args.split,
            "mu": args.mu,
            "distance_km": s.distance_km,
            "fuel_l_per_100km": s.fuel_l_per_100km,
            "soc_start": s.soc_start,
            "soc_end": s.soc_end,
            "speed_rms_error_kmh": s.speed_rms_error_kmh,
            "mean_slip_pct": s.mean_slip_pct,
            "energy_balance_error_pct": s.energy_balance_error_pct,
            "sim_wall_s": wall,
            "fuel_kg": s.fuel_kg,
            "engine_starts": s.engine_starts,
            "regen_energy_j": s.regen_energy_j,
            "braking_energy_j": s.braking_energy_j,
            "friction_brake_energy_j": s.friction_brake_energy_j,
            "slip_power_loss_j": s.slip_power_loss_j,
        });
        println!("{obj}");
    } else {
        println!("cycle                     {}", run.cycle.name);
        println!("split                     {}", args.split);
        println!("distance_km               {:.3}", s.distance_km);
        println!("fuel_l_per_100km          {:.3}", s.fuel_l_per_100km);
        println!("soc_start                 {:.4}", s.soc_start);
        println!("soc_end                   {:.4}", s.soc_end);
        println!("speed_rms_error_kmh       {:.3}", s.speed_rms_error_kmh);
        println!("mean_slip_pct             {:.4}", s.mean_slip_pct);
        println!(
            "energy_balance_error_pct  {:.4}",
            s.energy_balance_error_pct
        );
        println!("sim_wall_s                {:.3}", wall);
    }
    Ok(())
}
