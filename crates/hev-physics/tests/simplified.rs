//! The simplified (DP) model over whole cycles and at single points.

use hev_physics::Vehicle;
use hev_physics::cycle::Cycle;
use hev_physics::mode::Mode;
use hev_physics::simplified::{
    self, Exogenous, Infeasibility, SimplifiedOutput, SimplifiedState, SplitInput,
    exogenous_from_cycle, simplified_step,
};

/// One 1 s step at the steady point `exo` (the next step's the same) from SOC 0.55 and `rrsr`.
/// The road and driver of one step: speed, m/s; acceleration, m/s2; gear; friction.
fn road(speed_m_per_s: f64, accel_m_per_s2: f64, gear: u8, mu: f64) -> Exogenous {
    Exogenous {
        speed_m_per_s,
        accel_m_per_s2,
        gear,
        mu,
    }
}

fn step_at(veh: &Vehicle, exo: &Exogenous, rrsr: f64, input: SplitInput) -> SimplifiedOutput {
    let state = SimplifiedState { soc: 0.55, rrsr };
    simplified_step(veh, &state, &input, exo, exo, 1.0)
}

struct Run {
    fuel_l_per_100km: f64,
    soc_end: f64,
    infeasible_steps: usize,
    mean_slip: f64,
}

fn run_constant_split(cycle: &str, tsr: f64, mu: f64) -> Run {
    let veh = Vehicle::default_vehicle();
    let cyc = Cycle::builtin(cycle).unwrap();
    let exo = exogenous_from_cycle(&veh, &cyc, 1.0, mu).unwrap();
    let mut state = SimplifiedState {
        soc: 0.55,
        rrsr: 0.5,
    };
    let input = SplitInput {
        tsr,
        tsf: veh.chassis.static_front_share,
    };
    let (mut fuel_g, mut dist_m, mut bad, mut slip_sum, mut slip_n) = (0.0, 0.0, 0, 0.0, 0);
    for k in 0..exo.len() {
        let next = exo.get(k + 1).unwrap_or(&exo[k]);
        let out = simplified_step(&veh, &state, &input, &exo[k], next, 1.0);
        if out.infeasible.is_some() {
            bad += 1;
        }
        fuel_g += out.fuel_g;
        dist_m += exo[k].speed_m_per_s;
        if exo[k].speed_m_per_s > 1.0 {
            slip_sum += out.mean_abs_slip;
            slip_n += 1;
        }
        state = out.next;
    }
    Run {
        fuel_l_per_100km: fuel_g / 1000.0 * veh.engine.litres_per_kg() / (dist_m / 1e5),
        soc_end: state.soc,
        infeasible_steps: bad,
        mean_slip: slip_sum / slip_n as f64,
    }
}

#[test]
fn engine_only_fuel_is_in_the_epa_class_of_a_2_2_l_sedan() {
    let ftp = run_constant_split("ftp75", 1.0, 0.9);
    let hw = run_constant_split("hwfet", 1.0, 0.9);
    eprintln!(
        "ftp75 engine-only: {:.2} l/100km, soc_end {:.4}, slip {:.4} %, infeasible {}",
        ftp.fuel_l_per_100km,
        ftp.soc_end,
        100.0 * ftp.mean_slip,
        ftp.infeasible_steps
    );
    eprintln!(
        "hwfet engine-only: {:.2} l/100km, infeasible {}",
        hw.fuel_l_per_100km, hw.infeasible_steps
    );
    assert_eq!(ftp.infeasible_steps, 0);
    assert_eq!(hw.infeasible_steps, 0);
    assert!(
        (6.0..9.5).contains(&ftp.fuel_l_per_100km),
        "{}",
        ftp.fuel_l_per_100km
    );
    assert!(
        (4.5..7.5).contains(&hw.fuel_l_per_100km),
        "{}",
        hw.fuel_l_per_100km
    );
    assert!(hw.fuel_l_per_100km < ftp.fuel_l_per_100km);
}

#[test]
fn slip_is_tiny_on_dry_road_and_grows_as_mu_falls() {
    let dry = run_constant_split("ftp75", 1.0, 0.9);
    let wet = run_constant_split("ftp75", 1.0, 0.5);
    let snow = run_constant_split("ftp75", 1.0, 0.3);
    eprintln!(
        "mean slip % dry {:.3} wet {:.3} snow {:.3}",
        100.0 * dry.mean_slip,
        100.0 * wet.mean_slip,
        100.0 * snow.mean_slip
    );
    assert!(dry.mean_slip < 0.01);
    assert!(wet.mean_slip > dry.mean_slip && snow.mean_slip > wet.mean_slip);
}

#[test]
fn constant_speed_on_dry_road_has_almost_no_slip() {
    let veh = Vehicle::default_vehicle();
    let exo = road(20.0, 0.0, 5, 0.9);
    let out = step_at(&veh, &exo, 0.5, SplitInput { tsr: 1.0, tsf: 0.6 });
    assert!(out.infeasible.is_none());
    assert!(out.mean_abs_slip < 0.002, "{}", out.mean_abs_slip);
    assert!((out.next.rrsr - 0.5).abs() < 0.002);
}

#[test]
fn motor_only_drains_and_charging_fills_the_battery() {
    let veh = Vehicle::default_vehicle();
    let exo = road(12.0, 0.3, 3, 0.9);
    let ev = step_at(&veh, &exo, 0.5, SplitInput { tsr: 0.0, tsf: 0.6 });
    let chg = step_at(&veh, &exo, 0.5, SplitInput { tsr: 1.6, tsf: 0.6 });
    assert!(
        ev.infeasible.is_none() && chg.infeasible.is_none(),
        "{:?} {:?}",
        ev.infeasible,
        chg.infeasible
    );
    assert_eq!(ev.fuel_g, 0.0);
    assert!(ev.next.soc < 0.55 && chg.next.soc > 0.55);
    assert_eq!(ev.powertrain.mode, Mode::MotorOnly);
    assert_eq!(chg.powertrain.mode, Mode::Charging);
    assert!(chg.fuel_g > 0.0);
}

#[test]
fn braking_regenerates_and_tsf_changes_what_is_recovered() {
    let veh = Vehicle::default_vehicle();
    // Moderate braking on a wet road: all regeneration through one axle hits its adhesion margin.
    let exo = road(15.0, -2.0, 3, 0.4);
    let soc_gain = |tsf: f64| {
        let o = step_at(&veh, &exo, 0.5, SplitInput { tsr: 0.0, tsf });
        assert!(o.infeasible.is_none(), "{:?}", o.infeasible);
        assert_eq!(o.powertrain.mode, Mode::RegenerativeBraking);
        o.next.soc - 0.55
    };
    let (rear, mixed, front) = (soc_gain(0.0), soc_gain(0.6), soc_gain(1.0));
    eprintln!("soc gain rear {rear:.6} mixed {mixed:.6} front {front:.6}");
    assert!(rear > 0.0 && mixed > 0.0 && front > 0.0);
    assert!(mixed > rear && front > rear);
}

#[test]
fn too_hard_acceleration_is_infeasible() {
    let veh = Vehicle::default_vehicle();
    let exo = road(5.0, 4.0, 1, 0.3);
    let out = step_at(&veh, &exo, 0.5, SplitInput { tsr: 1.0, tsf: 0.5 });
    assert!(matches!(
        out.infeasible,
        Some(Infeasibility::Acceleration) | Some(Infeasibility::Adhesion)
    ));
}

#[test]
fn rrsr_is_a_genuine_state() {
    // Two steps at the same traction point with the same TSF command but different RRSR at the
    // start give different slips and different RRSR at the end: the clutch remembers.
    let veh = Vehicle::default_vehicle();
    let exo = road(8.0, 1.2, 2, 0.4);
    let input = SplitInput { tsr: 1.0, tsf: 0.5 };
    let (lo, hi) = (
        simplified::rrsr_at_split(&veh, &exo, 0.9),
        simplified::rrsr_at_split(&veh, &exo, 0.1),
    );
    let a = step_at(&veh, &exo, lo, input);
    let b = step_at(&veh, &exo, hi, input);
    eprintln!(
        "rrsr range {lo:.5}..{hi:.5}: next {:.5} vs {:.5}; slip {:.5} vs {:.5}",
        a.next.rrsr, b.next.rrsr, a.mean_abs_slip, b.mean_abs_slip
    );
    assert!((a.split_start - 0.9).abs() < 1e-6 && (b.split_start - 0.1).abs() < 1e-6);
    assert!(a.next.rrsr < b.next.rrsr);
    assert!((a.mean_abs_slip - b.mean_abs_slip).abs() > 1e-5);
    // and the end state lies between the start state and the commanded split's steady state
    let target = simplified::rrsr_at_split(&veh, &exo, 0.5);
    assert!(a.next.rrsr > lo && a.next.rrsr < target);
}
