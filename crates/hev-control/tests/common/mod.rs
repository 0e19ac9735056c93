//! Synthetic table sets for the strategy tests.
#![allow(dead_code)]

use std::collections::BTreeMap;

use hev_control::{
    AXIS_SOC, AXIS_VEHICLE_SPEED, AXIS_WHEEL_POWER, ControllerParams, ControllerTables, Plan,
    SDP_TSR_TABLE, SdpPolicy, names,
};
use hev_tables::{Axis, Provenance, Table, TableSet};

/// A provenance block for synthetic sets.
pub fn provenance() -> Provenance {
    Provenance {
        cycle: "synthetic".into(),
        problem: "test".into(),
        grid: BTreeMap::new(),
        dp_cost: 0.0,
        dp_cost_unit: "g".into(),
        tool: "test".into(),
        tool_version: "0".into(),
        notes: None,
    }
}

/// What the synthetic DP rules say.
#[derive(Debug, Clone, Copy)]
pub struct Rules {
    /// Desired SOC everywhere.
    pub soc: f64,
    /// Desired regulated slip everywhere.
    pub slip: f64,
    /// The DP's TSF everywhere.
    pub tsf: f64,
    /// Wheel power above which the DP runs the engine, W.
    pub engine_on_above_w: f64,
    /// The DP's TSR while the engine runs.
    pub tsr_running: f64,
}

impl Default for Rules {
    fn default() -> Self {
        Self {
            soc: 0.55,
            slip: 0.0005,
            tsf: 0.55,
            engine_on_above_w: 10_000.0,
            tsr_running: 1.2,
        }
    }
}

/// The families with an energy manager's tables, and those with a stability controller's.
const EM_FAMILIES: [&str; 2] = [names::EM, names::CONCURRENT];
const VSC_FAMILIES: [&str; 2] = [names::VSC, names::CONCURRENT];

fn constant(quantity: &str, value: f64) -> Table {
    Table::new(quantity, "1", "test", vec![], vec![value]).unwrap()
}

/// The set of every family's tables from `rules` (constants, the engine-on share a step in
/// wheel power).
pub fn table_set(rules: Rules) -> TableSet {
    let mut set = TableSet::new(provenance());
    let edge = rules.engine_on_above_w;
    let share = Table::new(
        "engine_on_share",
        "1",
        "test",
        vec![Axis::new(
            AXIS_WHEEL_POWER,
            "W",
            vec![-1e5, edge - 1.0, edge + 1.0, 1e5],
        )],
        vec![0.0, 0.0, 1.0, 1.0],
    )
    .unwrap();
    for family in EM_FAMILIES {
        set.insert(
            format!("{family}.{}", names::ENGINE_ON_SHARE),
            share.clone(),
        );
    }
    // (the families that read it, table name, quantity, value)
    let constants = [
        (EM_FAMILIES, names::TSR_RUNNING, "tsr", rules.tsr_running),
        (EM_FAMILIES, names::SOC_DESIRED, "soc_desired", rules.soc),
        (VSC_FAMILIES, names::TSF_DESIRED, "tsf_desired", rules.tsf),
        (
            VSC_FAMILIES,
            names::SLIP_DESIRED,
            "slip_desired",
            rules.slip,
        ),
    ];
    for (families, name, quantity, value) in constants {
        for family in families {
            set.insert(format!("{family}.{name}"), constant(quantity, value));
        }
    }
    set
}

/// The controller's tables from `rules`.
pub fn tables(rules: Rules) -> ControllerTables {
    ControllerTables::from_set(&table_set(rules)).unwrap()
}

/// The plan of `p`'s strategy over `tables` and `sdp`.
pub fn plan<'a>(
    p: &ControllerParams,
    tables: &'a ControllerTables,
    sdp: Option<&'a SdpPolicy>,
) -> Plan<'a> {
    Plan::new(p.strategy, tables, sdp).unwrap()
}

/// Power breakpoints every 5 kW from -20 to 40 kW; the policy drives electrically below 10 kW,
/// charges (TSR 1.5) between 10 and 20 kW when SOC < 0.5, and runs the engine alone otherwise.
pub fn policy_set() -> TableSet {
    let power: Vec<f64> = (0..=12)
        .map(|i| -20_000.0 + 5_000.0 * f64::from(i))
        .collect();
    let soc = vec![0.3, 0.5, 0.8];
    let speed = vec![0.0, 20.0, 40.0];
    let mut tsr = Vec::new();
    for &p in &power {
        for &s in &soc {
            for &v in &speed {
                tsr.push(if p < 10_000.0 || v == 0.0 {
                    0.0
                } else if p < 20_000.0 && s < 0.5 {
                    1.5
                } else {
                    1.0
                });
            }
        }
    }
    let axes = vec![
        Axis::new(AXIS_WHEEL_POWER, "W", power),
        Axis::new(AXIS_SOC, "1", soc),
        Axis::new(AXIS_VEHICLE_SPEED, "m/s", speed),
    ];
    let mut set = TableSet::new(hev_tables::Provenance {
        problem: "sdp".into(),
        ..provenance()
    });
    set.insert(
        SDP_TSR_TABLE,
        Table::new("tsr", "1", "test", axes, tsr).unwrap(),
    );
    set
}
