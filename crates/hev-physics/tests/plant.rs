//! The dynamic plant over real cycles: tracking, start from rest, limits, energy balance.

use hev_physics::Vehicle;
use hev_physics::cycle::Cycle;
use hev_physics::plant::PlantInit;
use hev_physics::run::{PlantRun, SplitCommand};

fn run(cycle: &str, cmd: SplitCommand, mu: f64, seconds: Option<f64>) -> PlantRun {
    let veh = Vehicle::default_vehicle();
    let cyc = Cycle::builtin(cycle).unwrap();
    let end = seconds.unwrap_or(cyc.duration_s());
    let mut r = PlantRun::new(veh.clone(), cyc, mu, PlantInit::from_vehicle(&veh, 0.55));
    let mut t = 0.0;
    while t < end - 1e-9 {
        r.advance(0.1, &cmd);
        t += 0.1;
    }
    r
}

#[test]
fn engine_never_exceeds_its_torque_curve_and_motor_its_limit() {
    let veh = Vehicle::default_vehicle();
    let cmd = SplitCommand {
        tsr: 1.0,
        tsf: 0.6,
        regen_enabled: true,
        torque_reduction: 0.0,
    };
    let cyc = Cycle::builtin("us06").unwrap();
    let mut r = PlantRun::new(veh.clone(), cyc, 0.9, PlantInit::from_vehicle(&veh, 0.55));
    let mut at_full_load = 0;
    for _ in 0..6000 {
        r.advance(0.1, &cmd);
        let o = &r.state.last;
        // The limit is applied at the speed of the powertrain's last update (every 10 ms); the
        // reported speed is the last 1 ms step's mean, up to 10 ms of acceleration (about
        // 1 rad/s at full load in a low gear) away: allow that much of the curve's slope (the
        // worst on US06 is 0.32 %).
        let limit = veh.engine.max_torque_nm(o.engine_speed_rad_s);
        assert!(
            o.engine_torque_nm <= limit * 1.006 + 1e-9,
            "{} > {} at {} rad/s",
            o.engine_torque_nm,
            limit,
            o.engine_speed_rad_s
        );
        assert!(o.engine_speed_rad_s <= veh.engine.params.max_speed_rad_s + 1e-6);
        assert!(o.motor_torque_nm.abs() <= veh.motor.params.peak_torque_nm + 1e-9);
        if o.engine_torque_nm > 0.98 * limit {
            at_full_load += 1;
        }
    }
    // US06 does drive the engine to full load, so the check above was exercised
    assert!(at_full_load > 10, "{at_full_load}");
}

#[test]
fn starts_from_rest_smoothly_on_every_cycle() {
    let veh = Vehicle::default_vehicle();
    for name in Cycle::builtin_names() {
        let cyc = Cycle::builtin(name).unwrap();
        if cyc.mu.is_some() {
            // the low-friction scenarios launch on snow or ice: see the scenario test below
            continue;
        }
        // first second where the reference moves
        let start = cyc.speed_mps.iter().position(|&v| v > 0.0).unwrap() as f64 - 1.0;
        let mut r = PlantRun::new(veh.clone(), cyc, 0.9, PlantInit::from_vehicle(&veh, 0.55));
        let cmd = SplitCommand::engine_only(&veh);
        r.advance(start.max(0.001), &cmd);
        // 4 s of launch sampled every 10 ms
        let mut accel = vec![];
        let mut max_slip: f64 = 0.0;
        for _ in 0..400 {
            r.advance(0.01, &cmd);
            accel.push(r.state.last.accel_m_per_s2);
            if r.state.last.speed_m_per_s > 1.0 {
                max_slip = max_slip
                    .max(r.state.last.slip_front.abs())
                    .max(r.state.last.slip_rear.abs());
            }
            assert!(
                r.state.motion.speed_m_per_s.is_finite() && r.state.motion.speed_m_per_s >= 0.0
            );
        }
        assert!(
            r.state.motion.speed_m_per_s > 0.5,
            "{name}: did not move off"
        );
        // no oscillation: the acceleration stays close to its 100 ms moving average
        let mut rough = 0.0f64;
        for i in 10..accel.len() {
            let avg: f64 = accel[i - 10..i].iter().sum::<f64>() / 10.0;
            rough = rough.max((accel[i] - avg).abs());
        }
        assert!(rough < 1.0, "{name}: acceleration ripple {rough} m/s^2");
        assert!(max_slip < 0.05, "{name}: slip {max_slip}");
    }
}

#[test]
fn energy_balance_closes_for_hybrid_splits() {
    for (cycle, tsr, tsf, mu) in [
        ("udds", 0.0, 0.3, 0.9),
        ("udds", 1.4, 0.7, 0.5),
        ("hwfet", 0.7, 0.5, 0.9),
    ] {
        let r = run(
            cycle,
            SplitCommand {
                tsr,
                tsf,
                regen_enabled: true,
                torque_reduction: 0.0,
            },
            mu,
            None,
        );
        let s = r.summary();
        assert!(
            s.energy_balance_error_pct.abs() < 1.0,
            "{cycle} tsr {tsr}: {}",
            s.energy_balance_error_pct
        );
        assert!(
            s.speed_rms_error_kmh < 1.0,
            "{cycle} tsr {tsr}: {}",
            s.speed_rms_error_kmh
        );
        assert!((0.0..=1.0).contains(&s.soc_end));
    }
}

#[test]
fn electric_drive_uses_no_fuel_and_regeneration_never_exceeds_braking_energy() {
    let r = run(
        "udds",
        SplitCommand {
            tsr: 0.0,
            tsf: 0.5,
            regen_enabled: true,
            torque_reduction: 0.0,
        },
        0.9,
        Some(300.0),
    );
    let s = r.summary();
    assert_eq!(s.fuel_kg, 0.0);
    assert!(s.soc_end < s.soc_start);
    assert!(s.regen_energy_j > 0.0);
    // what the tyres took out of the car's motion while braking bounds what the motor recovers
    assert!(s.braking_energy_j > 0.0);
    assert!(
        s.regen_energy_j < s.braking_energy_j,
        "{} >= {}",
        s.regen_energy_j,
        s.braking_energy_j
    );
    let r2 = run(
        "udds",
        SplitCommand {
            tsr: 0.0,
            tsf: 0.5,
            regen_enabled: false,
            torque_reduction: 0.0,
        },
        0.9,
        Some(300.0),
    );
    assert_eq!(r2.summary().regen_energy_j, 0.0);
    assert!(r2.summary().friction_brake_energy_j > s.friction_brake_energy_j);
}

#[test]
fn slip_is_small_on_dry_road_and_grows_on_snow() {
    let cmd = SplitCommand {
        tsr: 1.0,
        tsf: 0.6,
        regen_enabled: true,
        torque_reduction: 0.0,
    };
    let dry = run("udds", cmd, 0.9, Some(400.0)).summary();
    let snow = run("udds", cmd, 0.3, Some(400.0)).summary();
    assert!(dry.mean_slip_pct < 1.0, "{}", dry.mean_slip_pct);
    assert!(
        snow.mean_slip_pct > 2.0 * dry.mean_slip_pct,
        "{} vs {}",
        snow.mean_slip_pct,
        dry.mean_slip_pct
    );
}

#[test]
fn torque_reduction_slows_the_car() {
    let full = run(
        "udds",
        SplitCommand {
            tsr: 1.0,
            tsf: 0.6,
            regen_enabled: true,
            torque_reduction: 0.0,
        },
        0.9,
        Some(60.0),
    );
    let reduced = run(
        "udds",
        SplitCommand {
            tsr: 1.0,
            tsf: 0.6,
            regen_enabled: true,
            torque_reduction: 0.5,
        },
        0.9,
        Some(60.0),
    );
    assert!(reduced.summary().speed_rms_error_kmh > full.summary().speed_rms_error_kmh);
}

#[test]
fn cold_start_burns_more_than_hot() {
    let veh = Vehicle::default_vehicle();
    let cmd = SplitCommand::engine_only(&veh);
    let fuel = |coolant_k: f64| {
        let mut init = PlantInit::from_vehicle(&veh, 0.55);
        init.coolant_temperature_k = coolant_k;
        let mut r = PlantRun::new(veh.clone(), Cycle::builtin("udds").unwrap(), 0.9, init);
        for _ in 0..505 {
            r.advance(1.0, &cmd);
        }
        (r.summary().fuel_kg, r.state.engine.coolant_temperature_k)
    };
    let (cold, t_end) = fuel(293.15);
    let (hot, _) = fuel(363.15);
    assert!(
        cold > 1.05 * hot && cold < 1.3 * hot,
        "cold {cold} hot {hot}"
    );
    assert!(t_end > 330.0, "coolant only reached {t_end} K in bag 1");
}

/// The low-friction scenarios (a `mu` column): the baseline's engine-only car follows each one
/// (the deliberate launches on ice cost some tracking), closes its energy balance, and slips
/// more and loses more energy to slip than on the same trace dry.
#[test]
fn low_friction_scenarios_are_followed_and_slip_more_than_dry() {
    let veh = Vehicle::default_vehicle();
    let cmd = SplitCommand::engine_only(&veh);
    let drive = |cycle: Cycle| {
        let end = cycle.duration_s();
        let mut r = PlantRun::new(veh.clone(), cycle, 0.9, PlantInit::from_vehicle(&veh, 0.55));
        while r.state.motion.time_s < end - 1e-9 {
            r.advance(0.1_f64.min(end - r.state.motion.time_s), &cmd);
        }
        r.summary()
    };
    let mut scenarios = 0;
    for name in Cycle::builtin_names() {
        let cycle = Cycle::builtin(name).unwrap();
        if cycle.mu.is_none() {
            continue;
        }
        scenarios += 1;
        let dry = drive(Cycle {
            mu: None,
            ..cycle.clone()
        });
        let low = drive(cycle);
        assert!(
            low.speed_rms_error_kmh < 2.0,
            "{name}: speed RMS error {} km/h",
            low.speed_rms_error_kmh
        );
        assert!(low.energy_balance_error_pct.abs() < 1e-6, "{name}");
        assert!(
            low.mean_slip_pct > 1.5 * dry.mean_slip_pct,
            "{name}: slip {} % against {} % dry",
            low.mean_slip_pct,
            dry.mean_slip_pct
        );
        assert!(
            low.slip_power_loss_j > 1.5 * dry.slip_power_loss_j,
            "{name}: slip loss {} J against {} J dry",
            low.slip_power_loss_j,
            dry.slip_power_loss_j
        );
    }
    assert_eq!(scenarios, 5);
}
