//! Behaviour of each strategy on synthetic tables and signals.

use std::collections::BTreeMap;

use hev_control::{
    AXIS_SLIP, AXIS_SOC, AXIS_TORQUE_DEMAND, ControllerInputs, ControllerParams, ControllerState,
    ControllerTables, EmMode, Strategy, controller_step, modes,
};
use hev_tables::{Axis, Provenance, Table, TableSet, names};

/// Tables with a desired SOC of 0.55 everywhere and a desired slip of 0.005.
fn flat_tables(soc: f64, slip: f64) -> ControllerTables {
    let prov = Provenance {
        cycle: "synthetic".into(),
        problem: "test".into(),
        grid: BTreeMap::new(),
        dp_cost: 0.0,
        dp_cost_unit: "kg".into(),
        tool: "test".into(),
        tool_version: "0".into(),
        notes: None,
    };
    let mut set = TableSet::new(prov);
    let t = || Axis::new(AXIS_TORQUE_DEMAND, "N*m", vec![-2000.0, 0.0, 2000.0]);
    set.insert(
        names::SOC_DESIRED_BY_TORQUE,
        Table::new("soc_desired", "1", "test", vec![t()], vec![soc; 3]).unwrap(),
    );
    set.insert(
        names::SLIP_DESIRED_BY_TORQUE,
        Table::new("slip_desired", "1", "test", vec![t()], vec![slip; 3]).unwrap(),
    );
    set.insert(
        names::SLIP_DESIRED_BY_TORQUE_SOC,
        Table::new(
            "slip_desired",
            "1",
            "test",
            vec![t(), Axis::new(AXIS_SOC, "1", vec![0.4, 0.7])],
            vec![slip; 6],
        )
        .unwrap(),
    );
    set.insert(
        names::SOC_DESIRED_BY_TORQUE_SLIP,
        Table::new(
            "soc_desired",
            "1",
            "test",
            vec![t(), Axis::new(AXIS_SLIP, "1", vec![0.0, 0.1])],
            vec![soc; 6],
        )
        .unwrap(),
    );
    ControllerTables::from_set(&set).unwrap()
}

fn inputs(torque: f64, soc: f64, v: f64, slip_f: f64, slip_r: f64) -> ControllerInputs {
    let w = v / 0.31;
    ControllerInputs {
        torque_demand_nm: torque,
        soc,
        vehicle_speed_m_per_s: v,
        wheel_speed_front_rad_s: w * (1.0 + slip_f),
        wheel_speed_rear_rad_s: w * (1.0 + slip_r),
        slip_front: slip_f,
        slip_rear: slip_r,
    }
}

fn params(strategy: Strategy) -> ControllerParams {
    ControllerParams {
        strategy,
        ..Default::default()
    }
}

fn step(
    p: &ControllerParams,
    t: &ControllerTables,
    i: &ControllerInputs,
) -> hev_control::ControllerOutputs {
    controller_step(p, Some(t), &ControllerState::new(p), i, 0.01).1
}

#[test]
fn baseline_drives_electrically_at_low_power_and_charges_when_low() {
    let p = params(Strategy::Baseline);
    let t = flat_tables(0.55, 0.005);
    let low = step(&p, &t, &inputs(100.0, 0.55, 5.0, 0.0, 0.0));
    assert_eq!(low.tsr, 0.0);
    assert_eq!(low.mode, modes::MOTOR_ONLY);
    // fast: the engine runs; SOC below target shifts the load point up (TSR > 1)
    let cruise = step(&p, &t, &inputs(300.0, 0.48, 25.0, 0.0, 0.0));
    assert!(cruise.tsr > 1.0, "{}", cruise.tsr);
    // high demand: assist
    let hard = step(&p, &t, &inputs(3000.0, 0.6, 20.0, 0.0, 0.0));
    assert!(hard.tsr < 1.0 && hard.tsr > 0.0);
    // braking: engine off, regeneration on
    let brake = step(&p, &t, &inputs(-800.0, 0.55, 15.0, 0.0, 0.0));
    assert_eq!(brake.tsr, 0.0);
    assert!(brake.regen_enabled);
    assert_eq!(brake.mode, modes::REGENERATIVE_BRAKING);
    assert_eq!(brake.tsf, p.static_tsf);
}

#[test]
fn engine_start_has_hysteresis() {
    let p = ControllerParams {
        engine_min_on_s: 0.0,
        ..params(Strategy::Baseline)
    };
    let mut s = ControllerState::new(&p);
    let w = 10.0 / 0.31;
    let at = |power: f64| inputs(power / w, 0.55, 10.0, 0.0, 0.0);
    let (s1, o1) = controller_step(&p, None, &s, &at(12_000.0), 0.01);
    assert!(o1.tsr > 0.0);
    s = s1;
    // between off and on thresholds it stays on
    let (s2, o2) = controller_step(&p, None, &s, &at(8_000.0), 0.01);
    assert!(o2.tsr > 0.0);
    let (_, o3) = controller_step(&p, None, &s2, &at(4_000.0), 0.01);
    assert_eq!(o3.tsr, 0.0);
}

#[test]
fn engine_keeps_running_its_minimum_time_and_through_coasting() {
    let p = params(Strategy::Baseline);
    let mut s = ControllerState::new(&p);
    // cruising at 20 m/s: the demand hovers around zero, as on a motorway
    let mut starts = 0;
    let mut was_on = false;
    for i in 0..1000 {
        let torque = if i % 2 == 0 { 0.5 } else { -0.5 };
        let (s2, o) = controller_step(&p, None, &s, &inputs(torque, 0.55, 20.0, 0.0, 0.0), 0.01);
        let on = o.tsr > 0.0;
        starts += (on && !was_on) as u32;
        was_on = on;
        s = s2;
    }
    assert_eq!(starts, 1, "the engine chattered");
    // a start at low speed is kept for engine_min_on_s even when the power drops at once
    let mut s = ControllerState::new(&p);
    let (s1, o) = controller_step(
        &p,
        None,
        &s,
        &inputs(12_000.0 / (8.0 / 0.31), 0.55, 8.0, 0.0, 0.0),
        0.01,
    );
    assert!(o.tsr > 0.0);
    s = s1;
    let low = inputs(2_000.0 / (8.0 / 0.31), 0.55, 8.0, 0.0, 0.0);
    for _ in 0..150 {
        let (s2, o) = controller_step(&p, None, &s, &low, 0.01);
        assert!(o.tsr > 0.0, "stopped before engine_min_on_s");
        s = s2;
    }
    for _ in 0..100 {
        s = controller_step(&p, None, &s, &low, 0.01).0;
    }
    assert!(controller_step(&p, None, &s, &low, 0.01).1.tsr == 0.0);
    // hard braking stops it at once
    let (_, o) = controller_step(&p, None, &s1, &inputs(-800.0, 0.55, 8.0, 0.0, 0.0), 0.01);
    assert_eq!(o.tsr, 0.0);
}

#[test]
fn em_only_follows_table_4_1() {
    let p = params(Strategy::EmOnly);
    let t = flat_tables(0.60, 0.005);
    // SOC far below desired: charging mode
    let o = step(&p, &t, &inputs(300.0, 0.42, 10.0, 0.0, 0.0));
    assert_eq!(o.em_mode, EmMode::Charging);
    assert_eq!(o.tsr, p.charging_mode_tsr);
    assert_eq!(o.soc_desired, 0.60);
    // SOC far above desired: discharging, and braking is mechanical
    let t_low = flat_tables(0.45, 0.005);
    let o = step(&p, &t_low, &inputs(300.0, 0.65, 10.0, 0.0, 0.0));
    assert_eq!(o.em_mode, EmMode::Discharging);
    assert_eq!(o.tsr, 0.0);
    let o = step(&p, &t_low, &inputs(-500.0, 0.65, 10.0, 0.0, 0.0));
    assert!(!o.regen_enabled);
    assert_eq!(o.mode, modes::MECHANICAL_BRAKING);
    // within the threshold: normal
    let o = step(&p, &t, &inputs(300.0, 0.55, 10.0, 0.0, 0.0));
    assert_eq!(o.em_mode, EmMode::Normal);
}

#[test]
fn em_task_runs_at_its_own_period() {
    let p = ControllerParams {
        em_period_s: 1.0,
        ..params(Strategy::EmOnly)
    };
    let t = flat_tables(0.60, 0.005);
    let mut s = ControllerState::new(&p);
    // first call runs the EM task: SOC in range -> normal
    let (s1, o) = controller_step(&p, Some(&t), &s, &inputs(300.0, 0.55, 10.0, 0.0, 0.0), 0.01);
    assert_eq!(o.em_mode, EmMode::Normal);
    s = s1;
    // SOC drops, but the EM task waits for its period
    for _ in 0..50 {
        let (s2, o) = controller_step(&p, Some(&t), &s, &inputs(300.0, 0.40, 10.0, 0.0, 0.0), 0.01);
        assert_eq!(o.em_mode, EmMode::Normal);
        s = s2;
    }
    let mut switched = false;
    for _ in 0..60 {
        let (s2, o) = controller_step(&p, Some(&t), &s, &inputs(300.0, 0.40, 10.0, 0.0, 0.0), 0.01);
        switched |= o.em_mode == EmMode::Charging;
        s = s2;
    }
    assert!(switched);
}

#[test]
fn vsc_moves_torque_to_the_axle_that_slips_less_and_reduces_torque() {
    let p = params(Strategy::VscOnly);
    let t = flat_tables(0.55, 0.005);
    // front slips more than desired: TSF falls below the static split
    let o = step(&p, &t, &inputs(1500.0, 0.55, 10.0, 0.02, 0.005));
    assert!(o.tsf < p.static_tsf, "{}", o.tsf);
    assert_eq!(o.torque_reduction, 0.0);
    let o = step(&p, &t, &inputs(1500.0, 0.55, 10.0, 0.005, 0.02));
    assert!(o.tsf > p.static_tsf, "{}", o.tsf);
    // beyond slip_cr: torque reduction
    let o = step(&p, &t, &inputs(1500.0, 0.55, 10.0, 0.08, 0.06));
    assert!(o.torque_reduction > 0.0);
    // slip at the desired value: no action
    let o = step(&p, &t, &inputs(1500.0, 0.55, 10.0, 0.005, 0.005));
    assert!((o.tsf - p.static_tsf).abs() < 1e-12);
    // EM-only leaves TSF alone whatever the slip
    let o = step(
        &params(Strategy::EmOnly),
        &t,
        &inputs(1500.0, 0.55, 10.0, 0.05, 0.005),
    );
    assert_eq!(o.tsf, p.static_tsf);
}

#[test]
fn concurrent_switches_thresholds_by_slip_and_applies_cross_rules() {
    let p = params(Strategy::Concurrent);
    // desired 0.55, SOC 0.41: diff -0.14 -> beyond cr2 (0.13, low slip) but within cr1 (0.15, high slip)
    let t = flat_tables(0.55, 0.005);
    let low_slip = step(&p, &t, &inputs(300.0, 0.41, 10.0, 0.001, 0.001));
    assert_eq!(low_slip.em_mode, EmMode::Charging);
    let high_slip = step(&p, &t, &inputs(300.0, 0.41, 10.0, 0.05, 0.045));
    assert_eq!(high_slip.em_mode, EmMode::Normal);
    // torque reduction while engine-only -> motor only
    let p1 = ControllerParams {
        charge_gain: 0.0,
        ..p
    };
    let o = step(&p1, &t, &inputs(500.0, 0.55, 20.0, 0.06, 0.05));
    assert!(o.torque_reduction > 0.0);
    assert_eq!(o.tsr, 0.0);
    // high slip while braking -> regeneration even in mechanical-braking mode
    let t_low = flat_tables(0.40, 0.005);
    let o = step(&p, &t_low, &inputs(-800.0, 0.62, 10.0, -0.05, -0.04));
    assert!(o.regen_enabled);
    let o = step(&p, &t_low, &inputs(-800.0, 0.62, 10.0, -0.005, -0.004));
    assert!(!o.regen_enabled);
}

#[test]
fn strategy_codes_and_parameter_validation() {
    assert_eq!(Strategy::try_from(3).unwrap(), Strategy::Concurrent);
    let e = Strategy::try_from(7).unwrap_err();
    assert!(e.to_string().contains("strategy 7"));
    let p = ControllerParams {
        slip_cr: -0.1,
        ..Default::default()
    };
    assert!(p.validate().unwrap_err().to_string().contains("slip_cr"));
    let p = ControllerParams {
        engine_on_power_w: -1.0,
        ..Default::default()
    };
    assert!(
        p.validate()
            .unwrap_err()
            .to_string()
            .contains("engine_on_power_w")
    );
    // thresholds in either order are valid: an importer sets them one at a time
    let p = ControllerParams {
        engine_on_power_w: 1.0,
        engine_off_power_w: 5.0,
        ..Default::default()
    };
    p.validate().unwrap();
    ControllerParams::default().validate().unwrap();
}

#[test]
fn outputs_stay_in_range_for_any_inputs() {
    let t = flat_tables(0.55, 0.01);
    for strategy in [
        Strategy::Baseline,
        Strategy::EmOnly,
        Strategy::VscOnly,
        Strategy::Concurrent,
    ] {
        let p = params(strategy);
        let mut s = ControllerState::new(&p);
        for i in 0..2000 {
            let x = i as f64;
            let inp = inputs(
                3000.0 * (x * 0.37).sin(),
                0.3 + 0.5 * (x * 0.011).sin().abs(),
                30.0 * (x * 0.013).sin().abs(),
                0.2 * (x * 0.7).sin(),
                0.2 * (x * 0.3).cos(),
            );
            let (s2, o) = controller_step(&p, Some(&t), &s, &inp, 0.01);
            assert!((0.0..=2.0).contains(&o.tsr) && (0.0..=1.0).contains(&o.tsf));
            assert!((0.0..=1.0).contains(&o.torque_reduction));
            assert!(o.soc_desired.is_finite() && o.slip_desired.is_finite());
            s = s2;
        }
    }
}
