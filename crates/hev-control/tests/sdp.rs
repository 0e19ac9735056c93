//! Strategies 4 and 5: the stochastic-DP policy read from its two tables.

mod common;

use common::policy_set;
use hev_control::{
    ControllerInputs, ControllerParams, ControllerState, ControllerTables, Mode, Plan,
    SDP_TSR_TABLE, SdpPolicy, Strategy, controller_step,
};

/// Synthetic DP rules and the synthetic policy.
struct Fixture {
    tables: ControllerTables,
    sdp: SdpPolicy,
}

impl Fixture {
    fn plan(&self, p: &ControllerParams) -> Plan<'_> {
        common::plan(p, &self.tables, Some(&self.sdp))
    }
}

fn tables() -> Fixture {
    Fixture {
        tables: common::tables(common::Rules::default()),
        sdp: SdpPolicy::from_set(&policy_set()).unwrap(),
    }
}

/// Inputs at torque demand `torque` N*m, SOC and speed `v` m/s, both axles rolling without slip.
fn rolling(torque: f64, soc: f64, v: f64) -> ControllerInputs {
    let w = v / 0.31;
    ControllerInputs {
        torque_demand_nm: torque,
        soc,
        vehicle_speed_m_per_s: v,
        wheel_speed_front_rad_s: w,
        wheel_speed_rear_rad_s: w,
        slip_front: 0.0,
        slip_rear: 0.0,
        rrsr: 0.5,
    }
}

/// Inputs for a wheel power `power` at 10 m/s.
fn at_power(power: f64, soc: f64) -> ControllerInputs {
    let v = 10.0;
    rolling(power / (v / 0.31), soc, v)
}

fn params() -> ControllerParams {
    ControllerParams {
        strategy: Strategy::Sdp,
        engine_min_on_s: 0.0,
        ..ControllerParams::default()
    }
}

#[test]
fn strategy_code_4_is_the_stochastic_dp() {
    assert_eq!(Strategy::try_from(4).unwrap(), Strategy::Sdp);
    assert_eq!(Strategy::Sdp as i32, 4);
    let e = Strategy::try_from(6).unwrap_err().to_string();
    assert!(e.contains("4 (sdp)"), "{e}");
    let bad = ControllerParams {
        sdp_hysteresis: 0.5,
        ..params()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("sdp_hysteresis")
    );
    params().validate().unwrap();
}

#[test]
fn engine_start_and_stop_follow_the_engine_share_with_hysteresis() {
    let p = params();
    let t = tables();
    let step = |s: &ControllerState, power: f64| {
        controller_step(&p, t.plan(&p), s, &at_power(power, 0.6), 0.01)
    };
    let s0 = ControllerState::new(&p);
    // At 10 m/s the speed axis interpolates 0 m/s (always off) and 20 m/s: the engine-on share
    // at full power is 0.5, so the speed point of 20 m/s is used below.
    let run = |power: f64, on: bool| {
        let mut s = s0;
        s.engine_on = on;
        s.engine_on_s = 10.0;
        let mut i = at_power(power, 0.6);
        i.vehicle_speed_m_per_s = 20.0;
        controller_step(&p, t.plan(&p), &s, &i, 0.01)
    };
    // Share = (P - 5 kW) / 5 kW between 5 and 10 kW: starts at 0.6 (8 kW), stops at 0.4 (7 kW).
    assert_eq!(run(7_900.0, false).1.tsr, 0.0);
    let (s, o) = run(8_100.0, false);
    assert!(s.engine_on && (o.tsr - 1.0).abs() < 1e-12, "{o:?}");
    // Running at a share of 0.5: the TSR is the engine-on points' TSR, not half of it.
    let (s, o) = run(7_500.0, true);
    assert!(s.engine_on && (o.tsr - 1.0).abs() < 1e-12, "{o:?}");
    assert_eq!(o.mode, Mode::EngineOnly);
    let (s, o) = run(6_900.0, true);
    assert!(!s.engine_on && o.tsr == 0.0 && o.mode == Mode::MotorOnly);
    // Low SOC between 10 and 20 kW: the policy charges.
    let mut i = at_power(15_000.0, 0.3);
    i.vehicle_speed_m_per_s = 20.0;
    let (_, o) = controller_step(&p, t.plan(&p), &s0, &i, 0.01);
    assert!(
        (o.tsr - 1.5).abs() < 1e-12 && o.mode == Mode::Charging,
        "{o:?}"
    );
    // Braking: engine off, regeneration as the baseline.
    let (s, o) = step(&s0, -20_000.0);
    assert!(!s.engine_on && o.tsr == 0.0 && o.regen_enabled);
    assert!((o.tsf - p.static_tsf).abs() < 1e-12 && o.torque_reduction == 0.0);
}

#[test]
fn the_minimum_run_time_holds_a_started_engine() {
    let p = ControllerParams {
        engine_min_on_s: 2.0,
        ..params()
    };
    let t = tables();
    let mut i = at_power(30_000.0, 0.6);
    i.vehicle_speed_m_per_s = 20.0;
    let (s, o) = controller_step(&p, t.plan(&p), &ControllerState::new(&p), &i, 0.01);
    assert!(s.engine_on && o.tsr > 0.0);
    let mut low = i;
    low.torque_demand_nm = 2_000.0 / i.wheel_speed_front_rad_s;
    let (s1, o1) = controller_step(&p, t.plan(&p), &s, &low, 0.01);
    assert!(
        s1.engine_on && (o1.tsr - 1.0).abs() < 1e-12,
        "held on: {o1:?}"
    );
    let mut later = s1;
    later.engine_on_s = 2.5;
    let (s2, o2) = controller_step(&p, t.plan(&p), &later, &low, 0.01);
    assert!(!s2.engine_on && o2.tsr == 0.0);
}

#[test]
fn strategies_4_and_5_without_a_policy_are_refused() {
    let t = tables();
    for strategy in [Strategy::Sdp, Strategy::ConcurrentSdp] {
        let e = Plan::new(strategy, &t.tables, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains(strategy.name()) && e.contains("policy"), "{e}");
    }
    assert!(Plan::new(Strategy::Concurrent, &t.tables, None).is_ok());
}

#[test]
fn policy_tables_are_checked() {
    let mut set = policy_set();
    set.tables.remove(SDP_TSR_TABLE);
    let e = SdpPolicy::from_set(&set).unwrap_err().to_string();
    assert!(e.contains(SDP_TSR_TABLE), "{e}");

    let mut set = policy_set();
    let t = set.tables.get_mut(SDP_TSR_TABLE).unwrap();
    t.axes.swap(1, 2);
    assert!(SdpPolicy::from_set(&set).is_err());

    let mut set = policy_set();
    set.tables.get_mut(SDP_TSR_TABLE).unwrap().values[3] = 2.5;
    let e = SdpPolicy::from_set(&set).unwrap_err().to_string();
    assert!(e.contains("outside [0, 2]"), "{e}");

    let p = SdpPolicy::from_set(&policy_set()).unwrap();
    assert!(p.provenance.contains("sdp policy trained on synthetic"));
    assert_eq!(p.engine_on.axes, p.tsr.axes);
    assert!(p.engine_on.values.iter().all(|&v| v == 0.0 || v == 1.0));
}

#[test]
fn outputs_stay_in_range_for_any_inputs() {
    let p = params();
    let t = tables();
    let mut s = ControllerState::new(&p);
    for k in 0..3000 {
        let x = f64::from(k);
        let i = rolling(
            3000.0 * (x * 0.37).sin(),
            0.2 + 0.7 * (x * 0.011).sin().abs(),
            45.0 * (x * 0.013).sin().abs(),
        );
        let (s2, o) = controller_step(&p, t.plan(&p), &s, &i, 0.01);
        assert!((0.0..=2.0).contains(&o.tsr), "{o:?}");
        assert_eq!(s2.engine_on, o.tsr > 0.0);
        s = s2;
    }
}

#[test]
fn concurrent_sdp_takes_the_policys_tsr_and_the_concurrent_vscs_split() {
    let t = tables();
    let sdp = params();
    let both = ControllerParams {
        strategy: Strategy::ConcurrentSdp,
        ..sdp
    };
    let fresh = |p: &ControllerParams, i: &ControllerInputs| {
        controller_step(p, t.plan(p), &ControllerState::new(p), i, 0.01).1
    };
    // the same TSR as the policy alone
    for power in [5_000.0, 15_000.0, 30_000.0] {
        let i = at_power(power, 0.45);
        assert_eq!(fresh(&sdp, &i).tsr, fresh(&both, &i).tsr, "{power}");
    }
    // the split: the policy alone keeps the static split, strategy 5 starts from the DP's and
    // corrects on the regulated slip
    let mut i = at_power(30_000.0, 0.6);
    assert_eq!(fresh(&sdp, &i).tsf, sdp.static_tsf);
    assert_eq!(fresh(&both, &i).tsf, common::Rules::default().tsf);
    i.rrsr = 0.52;
    assert!(fresh(&both, &i).tsf > common::Rules::default().tsf);
    // a torque reduction while the engine carries the demand switches to the motor
    i.rrsr = 0.58;
    let o = fresh(&both, &i);
    assert!(o.torque_reduction > 0.0);
    assert_eq!(o.tsr, 0.0);
    assert_eq!(o.mode, Mode::MotorOnly);
}
