//! The stochastic DP policy (thesis 5.2.2): the chain, the solve, the exported table, and the
//! committed `fmu-controller/resources/sdp_policy.json`.

use dp_solver::stochastic::NO_INPUT;
use hev_physics::Vehicle;
use hev_physics::cycle::Cycle;
use hevdp::sdp::{self, AXES, SdpConfig, TSR_TABLE};

#[allow(dead_code)] // the other tests' helpers
mod support;
use support::cycle_start as short;

/// A small problem that solves in a second even in a debug build.
fn small() -> SdpConfig {
    let mut c = SdpConfig::new(
        Vehicle::default_vehicle(),
        vec![short("udds", 500), short("hwfet", 300)],
    );
    c.demand_step_w = 5_000.0;
    c.speed_points = 11;
    c.soc_points = 21;
    c.tsr_points = 11;
    c.discount = 0.95;
    c.tolerance = 1e-5;
    c
}

#[test]
fn chain_rows_are_stochastic_and_every_state_has_an_input() {
    let data = sdp::build(small()).unwrap();
    let n = data.chain.len();
    assert_eq!(n, data.demand.len() * data.speed.len());
    for z in 0..n {
        let (next, prob) = data.chain.row(z);
        let s: f64 = prob.iter().sum();
        assert!((s - 1.0).abs() < 1e-9, "row {z} sums to {s}");
        assert!(next.iter().all(|&j| (j as usize) < n));
        // The next speed is one of the two grid points around the physical next speed.
        let v_next = data.points[z].next_speed_m_per_s;
        for &j in next {
            let v = data.speed.value(j as usize / data.demand.len());
            assert!(
                (v - v_next).abs() <= data.speed.step() + 1e-9,
                "z {z}: {v} vs {v_next}"
            );
        }
    }
    let result = sdp::solve(data, true).unwrap();
    let r = &result.report;
    assert_eq!(r.states_without_input, 0);
    assert!(r.policy_iteration.converged);
    assert_eq!(r.comparisons.len(), 3);
    for c in &r.comparisons {
        assert!(c.convergence.converged, "{}", c.convergence.algorithm);
        assert!(
            c.value_difference_g < 1e-4,
            "{}: {}",
            c.convergence.algorithm,
            c.value_difference_g
        );
    }
    // The exported inexact policy iteration finds exact policy iteration's policy, with fewer
    // operator applications.
    let exact = &r.comparisons[0];
    assert_eq!(exact.convergence.algorithm, "policy iteration (BiCGSTAB)");
    assert_eq!(exact.policy_differences, 0);
    assert!(r.policy_iteration.evaluation_sweeps < exact.convergence.evaluation_sweeps);
    let vi = &r.comparisons[1].convergence;
    assert!(vi.algorithm.starts_with("value iteration"));
    assert!(r.policy_iteration.iterations < vi.iterations);
    assert!(!result.solution.policy.contains(&NO_INPUT));
}

#[test]
fn the_policy_drives_electrically_when_full_and_charges_when_empty() {
    let result = sdp::solve(sdp::build(small()).unwrap(), false).unwrap();
    let set = sdp::policy_tables(&result).unwrap();
    let t = set.get_with_axes(TSR_TABLE, &AXES).unwrap();
    // A gentle cruise, 5 kW at 10 m/s: electric with a full battery, the engine (charging) with
    // an empty one.
    let full = t.eval(&[5_000.0, 0.75, 10.0]);
    let empty = t.eval(&[5_000.0, 0.32, 10.0]);
    assert_eq!(full, 0.0, "full battery: {full}");
    assert!(empty > 1.0, "empty battery: {empty}");
    // At rest the engine is off at any SOC.
    for soc in [0.32, 0.55, 0.75] {
        assert_eq!(t.eval(&[0.0, soc, 0.0]), 0.0);
    }
    // The TSR never falls as the battery empties (more SOC, less engine).
    let axis = &t.axes[1].breakpoints;
    for p in [5_000.0, 15_000.0, 25_000.0] {
        let along: Vec<f64> = axis.iter().map(|&s| t.eval(&[p, s, 14.0])).collect();
        let rises = along.windows(2).filter(|w| w[1] > w[0] + 1e-9).count();
        assert!(rises <= 1, "{p} W: TSR along SOC {along:?}");
    }
}

#[test]
fn simulating_the_policy_sustains_the_charge() {
    let result = sdp::solve(sdp::build(small()).unwrap(), false).unwrap();
    let set = sdp::policy_tables(&result).unwrap();
    let veh = Vehicle::default_vehicle();
    let s = sdp::simulate(&veh, &set, &short("udds", 600), 0.9, 0.55, 5.47e-8).unwrap();
    assert!(s.soc_min > 0.45 && s.soc_max < 0.65, "{s:?}");
    assert!(s.fuel_g > 0.0 && s.fuel_l_per_100km.is_finite());
    assert!(s.fallbacks < 5, "{s:?}");
}

#[test]
fn committed_policy_is_what_hevdp_sdp_produces() {
    if cfg!(debug_assertions) {
        eprintln!("skipped in a debug build (a full SDP solve): run the tests with --release");
        return;
    }
    let train = ["ftp75", "hwfet", "us06"]
        .iter()
        .map(|c| Cycle::builtin(c).unwrap())
        .collect();
    let cfg = SdpConfig::new(Vehicle::default_vehicle(), train);
    let result = sdp::solve(sdp::build(cfg).unwrap(), false).unwrap();
    assert_eq!(result.report.states_without_input, 0);
    assert!(result.report.policy_iteration.converged);
    let set = sdp::policy_tables(&result).unwrap();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fmu-controller/resources/sdp_policy.json");
    let committed = hev_tables::TableSet::load(&path).unwrap();
    let regenerate = "regenerate with `hevdp sdp --train ftp75,hwfet,us06 --out fmu-controller/resources/sdp_policy.json`";
    assert_eq!(
        committed.provenance.cycle, set.provenance.cycle,
        "{regenerate}"
    );
    let (old, new) = (
        committed.get_with_axes(TSR_TABLE, &AXES).unwrap(),
        set.get(TSR_TABLE).unwrap(),
    );
    assert_eq!(old.axes, new.axes, "{regenerate}");
    let differ = old
        .values
        .iter()
        .zip(&new.values)
        .filter(|(a, b)| (*a - *b).abs() > 1e-9)
        .count();
    assert_eq!(differ, 0, "{differ} TSR values differ; {regenerate}");
}
