//! Behaviour of each strategy on synthetic tables and signals.

mod common;

use common::{Rules, table_set, tables};
use hev_control::{
    AXIS_TORQUE_DEMAND, ControllerInputs, ControllerOutputs, ControllerParams, ControllerState,
    ControllerTables, EmMode, Mode, Plan, RULES, RuleSet, Strategy, Thresholds, controller_step,
};
use hev_tables::{Axis, Table};

fn flat_tables(soc: f64, slip: f64) -> ControllerTables {
    tables(Rules {
        soc,
        slip,
        ..Rules::default()
    })
}

/// Inputs at torque demand, SOC, speed and RRSR (the axle speeds follow from the RRSR).
fn inputs(torque: f64, soc: f64, v: f64, rrsr: f64) -> ControllerInputs {
    let w = v / 0.31;
    let d = rrsr - 0.5;
    ControllerInputs {
        torque_demand_nm: torque,
        soc,
        vehicle_speed_m_per_s: v,
        wheel_speed_front_rad_s: w * (1.0 - 0.5 * d),
        wheel_speed_rear_rad_s: w * (1.0 + 0.5 * d),
        slip_front: -0.5 * d,
        slip_rear: 0.5 * d,
        rrsr,
    }
}

fn params(strategy: Strategy) -> ControllerParams {
    ControllerParams {
        strategy,
        ..Default::default()
    }
}

/// One 10-ms step of `p`'s strategy over `t` (no SDP policy) from state `s`.
fn step_from(
    p: &ControllerParams,
    t: &ControllerTables,
    s: &ControllerState,
    i: &ControllerInputs,
) -> (ControllerState, ControllerOutputs) {
    controller_step(p, common::plan(p, t, None), s, i, 0.01)
}

/// One 10-ms step from the initial state.
fn step(p: &ControllerParams, t: &ControllerTables, i: &ControllerInputs) -> ControllerOutputs {
    step_from(p, t, &ControllerState::new(p), i).1
}

/// One 10-ms step of the baseline (which reads no table) from state `s`.
fn baseline_step(
    p: &ControllerParams,
    s: &ControllerState,
    i: &ControllerInputs,
) -> (ControllerState, ControllerOutputs) {
    controller_step(p, Plan::Baseline, s, i, 0.01)
}

#[test]
fn baseline_drives_electrically_at_low_power_and_charges_when_low() {
    let p = params(Strategy::Baseline);
    let t = flat_tables(0.55, 0.005);
    let low = step(&p, &t, &inputs(100.0, 0.55, 5.0, 0.5));
    assert_eq!(low.tsr, 0.0);
    assert_eq!(low.mode, Mode::MotorOnly);
    // fast: the engine runs; SOC below target shifts the load point up (TSR > 1)
    let cruise = step(&p, &t, &inputs(300.0, 0.48, 25.0, 0.5));
    assert!(cruise.tsr > 1.0, "{}", cruise.tsr);
    // high demand: assist
    let hard = step(&p, &t, &inputs(3000.0, 0.6, 20.0, 0.5));
    assert!(hard.tsr < 1.0 && hard.tsr > 0.0);
    // braking: engine off, regeneration on
    let brake = step(&p, &t, &inputs(-800.0, 0.55, 15.0, 0.5));
    assert_eq!(brake.tsr, 0.0);
    assert!(brake.regen_enabled);
    assert_eq!(brake.mode, Mode::RegenerativeBraking);
    assert_eq!(brake.tsf, p.static_tsf);
}

#[test]
fn baseline_holds_the_soc_floor_on_slow_low_power_driving() {
    // The charge-sustaining window (docs/controller.md): 0.05 below the target the engine runs
    // whatever the demand, and charges; just above the floor the same demand is electric.
    let p = params(Strategy::Baseline);
    assert!((p.soc_target - p.soc_min - 0.05).abs() < 1e-12);
    let t = flat_tables(0.55, 0.005);
    let above = step(&p, &t, &inputs(100.0, p.soc_min + 0.005, 5.0, 0.5));
    assert_eq!(above.tsr, 0.0);
    let below = step(&p, &t, &inputs(100.0, p.soc_min - 0.005, 5.0, 0.5));
    assert!(below.tsr > 1.0, "{}", below.tsr);
}

#[test]
fn engine_start_has_hysteresis() {
    let p = ControllerParams {
        engine_min_on_s: 0.0,
        ..params(Strategy::Baseline)
    };
    let mut s = ControllerState::new(&p);
    let w = 10.0 / 0.31;
    let at = |power: f64| inputs(power / w, 0.55, 10.0, 0.5);
    let (s1, o1) = baseline_step(&p, &s, &at(12_000.0));
    assert!(o1.tsr > 0.0);
    s = s1;
    // between off and on thresholds it stays on
    let (s2, o2) = baseline_step(&p, &s, &at(8_000.0));
    assert!(o2.tsr > 0.0);
    let (_, o3) = baseline_step(&p, &s2, &at(4_000.0));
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
        let (s2, o) = baseline_step(&p, &s, &inputs(torque, 0.55, 20.0, 0.5));
        let on = o.tsr > 0.0;
        starts += (on && !was_on) as u32;
        was_on = on;
        s = s2;
    }
    assert_eq!(starts, 1, "the engine chattered");
    // a start at low speed is kept for engine_min_on_s even when the power drops at once
    let mut s = ControllerState::new(&p);
    let (s1, o) = baseline_step(&p, &s, &inputs(12_000.0 / (8.0 / 0.31), 0.55, 8.0, 0.5));
    assert!(o.tsr > 0.0);
    s = s1;
    let low = inputs(2_000.0 / (8.0 / 0.31), 0.55, 8.0, 0.5);
    for _ in 0..150 {
        let (s2, o) = baseline_step(&p, &s, &low);
        assert!(o.tsr > 0.0, "stopped before engine_min_on_s");
        s = s2;
    }
    for _ in 0..100 {
        s = baseline_step(&p, &s, &low).0;
    }
    assert!(baseline_step(&p, &s, &low).1.tsr == 0.0);
    // hard braking stops it at once
    let (_, o) = baseline_step(&p, &s1, &inputs(-800.0, 0.55, 8.0, 0.5));
    assert_eq!(o.tsr, 0.0);
}

#[test]
fn em_only_follows_table_4_1() {
    let p = ControllerParams {
        soc_diff_cr: 0.15,
        ..params(Strategy::EmOnly)
    };
    let t = flat_tables(0.60, 0.0005);
    // SOC far below desired: charging mode
    let o = step(&p, &t, &inputs(300.0, 0.42, 10.0, 0.5));
    assert_eq!(o.em_mode, EmMode::Charging);
    assert_eq!(o.tsr, p.charging_mode_tsr);
    assert_eq!(o.soc_desired, 0.60);
    // SOC far above desired: discharging, and braking is mechanical
    let t_low = flat_tables(0.40, 0.0005);
    let o = step(&p, &t_low, &inputs(300.0, 0.65, 10.0, 0.5));
    assert_eq!(o.em_mode, EmMode::Discharging);
    assert_eq!(o.tsr, 0.0);
    let o = step(&p, &t_low, &inputs(-500.0, 0.65, 10.0, 0.5));
    assert!(!o.regen_enabled);
    assert_eq!(o.mode, Mode::FrictionBraking);
    // within the threshold: normal
    let o = step(&p, &t, &inputs(300.0, 0.55, 10.0, 0.5));
    assert_eq!(o.em_mode, EmMode::Normal);
}

#[test]
fn em_only_runs_the_engine_where_the_dp_did_at_the_dps_tsr() {
    let p = ControllerParams {
        engine_min_on_s: 0.0,
        ..params(Strategy::EmOnly)
    };
    let t = tables(Rules {
        engine_on_above_w: 15_000.0,
        tsr_running: 1.3,
        ..Rules::default()
    });
    let w = 10.0 / 0.31;
    let at = |power: f64| inputs(power / w, 0.55, 10.0, 0.5);
    // 12 kW: the baseline would start the engine (above 10 kW), the DP's rule does not
    let (s, o) = step_from(&p, &t, &ControllerState::new(&p), &at(12_000.0));
    assert_eq!(o.tsr, 0.0);
    assert_eq!(o.mode, Mode::MotorOnly);
    let (s, o) = step_from(&p, &t, &s, &at(20_000.0));
    assert_eq!(o.tsr, 1.3);
    assert_eq!(o.mode, Mode::Charging);
    // hysteresis: the share at 15 kW is 0.5, within 0.5 +- em_hysteresis: stays on
    let (s, o) = step_from(&p, &t, &s, &at(15_000.0));
    assert_eq!(o.tsr, 1.3);
    let (_, o) = step_from(&p, &t, &s, &at(5_000.0));
    assert_eq!(o.tsr, 0.0);
    // below soc_min the engine runs whatever the rule says
    let o = step(&p, &t, &inputs(100.0, 0.41, 10.0, 0.5));
    assert!(o.tsr > 0.0);
}

#[test]
fn em_task_runs_at_its_own_period() {
    let p = ControllerParams {
        em_period_s: 1.0,
        soc_diff_cr: 0.15,
        ..params(Strategy::EmOnly)
    };
    let t = flat_tables(0.60, 0.0005);
    let mut s = ControllerState::new(&p);
    // first call runs the EM task: SOC in range -> normal
    let (s1, o) = step_from(&p, &t, &s, &inputs(300.0, 0.55, 10.0, 0.5));
    assert_eq!(o.em_mode, EmMode::Normal);
    s = s1;
    // SOC drops, but the EM task waits for its period
    for _ in 0..50 {
        let (s2, o) = step_from(&p, &t, &s, &inputs(300.0, 0.40, 10.0, 0.5));
        assert_eq!(o.em_mode, EmMode::Normal);
        s = s2;
    }
    let mut switched = false;
    for _ in 0..60 {
        let (s2, o) = step_from(&p, &t, &s, &inputs(300.0, 0.40, 10.0, 0.5));
        switched |= o.em_mode == EmMode::Charging;
        s = s2;
    }
    assert!(switched);
}

#[test]
fn vsc_starts_from_the_dps_split_and_corrects_in_the_direction_of_the_split_model() {
    let p = ControllerParams {
        slip_cr: 0.03,
        ..params(Strategy::VscOnly)
    };
    let t = tables(Rules {
        tsf: 0.55,
        slip: 0.0005,
        ..Rules::default()
    });
    // slip at the desired value: the DP's split, no correction
    let o = step(&p, &t, &inputs(1500.0, 0.55, 10.0, 0.5004));
    assert_eq!(o.tsf, 0.55);
    assert_eq!(o.tsf_desired, 0.55);
    assert_eq!(o.slip_desired, 0.0005);
    // traction, rear turning faster (RRSR > 0.5): torque moves to the front
    let o = step(&p, &t, &inputs(1500.0, 0.55, 10.0, 0.51));
    assert!(o.tsf > 0.55, "{}", o.tsf);
    assert_eq!(o.torque_reduction, 0.0);
    let o = step(&p, &t, &inputs(1500.0, 0.55, 10.0, 0.49));
    assert!(o.tsf < 0.55, "{}", o.tsf);
    // braking, rear turning faster (front braked harder): braking torque moves to the rear
    let o = step(&p, &t, &inputs(-1500.0, 0.55, 10.0, 0.51));
    assert!(o.tsf < 0.55, "{}", o.tsf);
    // regulated slip beyond slip_cr in traction: torque reduction
    let o = step(&p, &t, &inputs(1500.0, 0.55, 10.0, 0.5 + 0.05));
    assert!(o.torque_reduction > 0.0);
    // the mean tyre slip alone (both axles alike) is not the regulated slip
    let mut both = inputs(1500.0, 0.55, 10.0, 0.5);
    both.slip_front = 0.08;
    both.slip_rear = 0.08;
    let o = step(&p, &t, &both);
    assert_eq!((o.tsf, o.torque_reduction), (0.55, 0.0));
    // EM-only leaves TSF at the static split whatever the slip
    let o = step(
        &params(Strategy::EmOnly),
        &t,
        &inputs(1500.0, 0.55, 10.0, 0.55),
    );
    assert_eq!(o.tsf, p.static_tsf);
}

#[test]
fn the_dps_split_may_vary_with_the_signals() {
    // The DP's split 0.6 at the start of `axis` and 0.5 at its end.
    let tsf_along =
        |axis: Axis| Table::new("tsf_desired", "1", "test", vec![axis], vec![0.6, 0.5]).unwrap();
    let mut set = table_set(Rules::default());
    set.insert(
        "vsc.tsf_desired",
        tsf_along(Axis::new(AXIS_TORQUE_DEMAND, "N.m", vec![0.0, 2000.0])),
    );
    let t = ControllerTables::from_set(&set).unwrap();
    let p = params(Strategy::VscOnly);
    let o = step(&p, &t, &inputs(1000.0, 0.55, 10.0, 0.5));
    assert!((o.tsf - 0.55).abs() < 1e-12, "{}", o.tsf);
    // an axis that is not a measured signal is refused, naming it
    set.insert(
        "vsc.tsf_desired",
        tsf_along(Axis::new("gear", "1", vec![1.0, 5.0])),
    );
    let e = ControllerTables::from_set(&set).unwrap_err().to_string();
    assert!(
        e.contains("'vsc.tsf_desired'") && e.contains("'gear'"),
        "{e}"
    );
    // a value outside its range is refused
    set.insert(
        "vsc.tsf_desired",
        Table::new("tsf_desired", "1", "test", vec![], vec![1.5]).unwrap(),
    );
    let e = ControllerTables::from_set(&set).unwrap_err().to_string();
    assert!(e.contains("value 1.5 outside [0, 1]"), "{e}");
    // a missing table is named
    let mut set = table_set(Rules::default());
    set.tables.remove("concurrent.slip_desired");
    let e = ControllerTables::from_set(&set).unwrap_err().to_string();
    assert!(e.contains("concurrent.slip_desired"), "{e}");
}

#[test]
fn concurrent_switches_thresholds_by_regulated_slip_and_applies_cross_rules() {
    let p = ControllerParams {
        soc_diff_cr1: 0.15,
        soc_diff_cr2: 0.13,
        slip_cr: 0.03,
        ..params(Strategy::Concurrent)
    };
    // desired 0.55, SOC 0.41: diff -0.14 -> beyond cr2 (low slip) but within cr1 (high slip)
    let t = flat_tables(0.55, 0.0005);
    let low_slip = step(&p, &t, &inputs(300.0, 0.41, 10.0, 0.501));
    assert_eq!(low_slip.em_mode, EmMode::Charging);
    let high_slip = step(&p, &t, &inputs(300.0, 0.41, 10.0, 0.55));
    assert_eq!(high_slip.em_mode, EmMode::Normal);
    // torque reduction while the engine carries the whole demand -> motor only
    let t_engine = tables(Rules {
        engine_on_above_w: 0.0,
        tsr_running: 1.0,
        ..Rules::default()
    });
    let o = step(&p, &t_engine, &inputs(500.0, 0.55, 20.0, 0.56));
    assert!(o.torque_reduction > 0.0);
    assert_eq!(o.tsr, 0.0);
    // high slip while braking -> regeneration even in mechanical-braking mode
    let t_low = flat_tables(0.40, 0.0005);
    let o = step(&p, &t_low, &inputs(-800.0, 0.62, 10.0, 0.56));
    assert!(o.regen_enabled);
    let o = step(&p, &t_low, &inputs(-800.0, 0.62, 10.0, 0.505));
    assert!(!o.regen_enabled);
}

#[test]
fn the_rules_active_time_is_booked_over_the_steps_it_held() {
    let p = ControllerParams {
        slip_cr: 0.03,
        ..params(Strategy::Concurrent)
    };
    let t = flat_tables(0.40, 0.0005);
    let mut s = ControllerState::new(&p);
    let index = |name: &str| RULES.iter().position(|r| *r == name).unwrap();
    // 100 steps of 10 ms braking at high slip with SOC far above the desired SOC
    for _ in 0..=100 {
        s = step_from(&p, &t, &s, &inputs(-800.0, 0.62, 10.0, 0.56)).0;
    }
    let active = |name: &str| s.rule_active_s[index(name)];
    assert!(
        (active("em_discharging") - 1.0).abs() < 1e-9,
        "{:?}",
        s.rule_active_s
    );
    assert!((active("mechanical_braking") - 1.0).abs() < 1e-9);
    assert!((active("cr1_high_slip") - 1.0).abs() < 1e-9);
    assert!((active("cross_regen") - 1.0).abs() < 1e-9);
    assert_eq!(active("em_charging"), 0.0);
    assert_eq!(active("torque_reduction"), 0.0);
    assert_eq!(active("cross_ev"), 0.0);
    // the baseline books nothing
    let b = params(Strategy::Baseline);
    let mut s = ControllerState::new(&b);
    for _ in 0..100 {
        s = step_from(&b, &t, &s, &inputs(-800.0, 0.62, 10.0, 0.56)).0;
    }
    assert!(s.rule_active_s.iter().all(|&x| x == 0.0));
}

#[test]
fn the_thesis_rule_set_uses_table_4_2() {
    let tuned = ControllerParams {
        soc_diff_cr: 0.01,
        slip_cr: 0.001,
        ..params(Strategy::EmOnly)
    };
    let thesis = ControllerParams {
        rule_set: RuleSet::Thesis,
        ..tuned
    };
    assert_eq!(thesis.thresholds(), Thresholds::THESIS);
    assert_eq!(tuned.thresholds().soc_diff_cr, 0.01);
    let t = flat_tables(0.55, 0.0005);
    assert_eq!(
        step(&tuned, &t, &inputs(300.0, 0.50, 10.0, 0.5)).em_mode,
        EmMode::Charging
    );
    assert_eq!(
        step(&thesis, &t, &inputs(300.0, 0.50, 10.0, 0.5)).em_mode,
        EmMode::Normal
    );
    assert_eq!(RuleSet::try_from(1).unwrap(), RuleSet::Thesis);
    assert!(
        RuleSet::try_from(2)
            .unwrap_err()
            .to_string()
            .contains("rule_set 2")
    );
}

#[test]
fn strategy_codes_and_parameter_validation() {
    assert_eq!(Strategy::try_from(3).unwrap(), Strategy::Concurrent);
    assert_eq!(Strategy::try_from(5).unwrap(), Strategy::ConcurrentSdp);
    for (i, s) in Strategy::ALL.iter().enumerate() {
        assert_eq!(*s as usize, i);
    }
    let e = Strategy::try_from(7).unwrap_err();
    assert!(e.to_string().contains("strategy 7"));
    assert!(e.to_string().contains("5 (concurrent_sdp)"), "{e}");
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
    let sdp = hev_control::SdpPolicy::from_set(&common::policy_set()).unwrap();
    for strategy in Strategy::ALL {
        let p = params(strategy);
        let mut s = ControllerState::new(&p);
        for i in 0..2000 {
            let x = i as f64;
            let inp = inputs(
                3000.0 * (x * 0.37).sin(),
                0.3 + 0.5 * (x * 0.011).sin().abs(),
                30.0 * (x * 0.013).sin().abs(),
                0.5 + 0.2 * (x * 0.7).sin(),
            );
            let (s2, o) = controller_step(&p, common::plan(&p, &t, Some(&sdp)), &s, &inp, 0.01);
            assert!((0.0..=2.0).contains(&o.tsr) && (0.0..=1.0).contains(&o.tsf));
            assert!((0.0..=1.0).contains(&o.torque_reduction));
            assert!(o.soc_desired.is_finite() && o.slip_desired.is_finite());
            assert!(s2.rule_active_s.iter().all(|t| t.is_finite() && *t >= 0.0));
            s = s2;
        }
    }
}
