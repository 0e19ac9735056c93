//! The DP-derived tables the strategies read (SPEC 6).
//!
//! A table's axes are named after the measured signals it is looked up by ([`Signals`]), so the
//! rule extraction may drop an axis along which a table is flat (or keep none: a constant)
//! without the controller changing: each table is evaluated on whatever axes it has.

use hev_tables::{MAX_AXES, Table, TableSet};

/// Axis name of the torque demand (wheel torque, N*m).
pub const AXIS_TORQUE_DEMAND: &str = "torque_demand";
/// Axis name of the state of charge.
pub const AXIS_SOC: &str = "soc";
/// Axis name of the regulated wheel slip |RRSR - 0.5| (thesis eq. 2.16).
pub const AXIS_SLIP: &str = "slip";
/// Axis name of the wheel power demand (torque demand x mean axle speed), W.
pub const AXIS_WHEEL_POWER: &str = "wheel_power_demand";
/// Axis name of the vehicle speed, m/s.
pub const AXIS_VEHICLE_SPEED: &str = "vehicle_speed";
/// Every axis name a controller table may use, in the order of `Signals::get`.
pub const SIGNAL_AXES: [&str; 5] = [
    AXIS_TORQUE_DEMAND,
    AXIS_WHEEL_POWER,
    AXIS_VEHICLE_SPEED,
    AXIS_SOC,
    AXIS_SLIP,
];

/// Table names, `<family>.<quantity>`: the families are the DP problems the rules were
/// extracted from (`em` the EM-only DP, `vsc` the hybrid VSC-only DP, `concurrent` the
/// concurrent DP).
pub mod names {
    /// Share of the DP's steps with the engine running (traction), in [0, 1].
    pub const ENGINE_ON_SHARE: &str = "engine_on_share";
    /// The DP's TSR while the engine runs (traction).
    pub const TSR_RUNNING: &str = "tsr_running";
    /// The DP's SOC (thesis Figs. 4.7, 4.9).
    pub const SOC_DESIRED: &str = "soc_desired";
    /// The DP's front share TSF (traction and braking).
    pub const TSF_DESIRED: &str = "tsf_desired";
    /// The DP's regulated slip |RRSR - 0.5| (thesis Figs. 4.4, 4.10).
    pub const SLIP_DESIRED: &str = "slip_desired";
    /// Family of the EM-only DP's rules.
    pub const EM: &str = "em";
    /// Family of the hybrid VSC-only DP's rules.
    pub const VSC: &str = "vsc";
    /// Family of the concurrent DP's rules.
    pub const CONCURRENT: &str = "concurrent";
}

/// A table set lacks a table the controller needs, or has one with an unknown axis.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct TablesError(pub String);

/// The measured signals tables are looked up by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signals {
    /// Wheel torque demand, N*m.
    pub torque_demand_nm: f64,
    /// Wheel power demand, W.
    pub wheel_power_w: f64,
    /// Vehicle speed, m/s.
    pub vehicle_speed_m_per_s: f64,
    /// State of charge.
    pub soc: f64,
    /// Regulated slip |RRSR - 0.5|.
    pub slip: f64,
}

impl Signals {
    fn get(&self, axis: usize) -> f64 {
        [
            self.torque_demand_nm,
            self.wheel_power_w,
            self.vehicle_speed_m_per_s,
            self.soc,
            self.slip,
        ][axis]
    }
}

/// A table whose axes are signals (checked when loaded).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SignalTable {
    /// The table.
    pub table: Table,
    /// Index into [`SIGNAL_AXES`] of each axis.
    axes: Vec<usize>,
}

impl SignalTable {
    /// Takes table `name` from a set, checking that every axis is a known signal and every
    /// value lies in `[lo, hi]`.
    pub fn from_set(set: &TableSet, name: &str, lo: f64, hi: f64) -> Result<Self, TablesError> {
        let table = set.get(name).map_err(|e| TablesError(e.to_string()))?;
        let axes =
            table
                .axes
                .iter()
                .map(|a| {
                    SIGNAL_AXES.iter().position(|&s| s == a.name).ok_or_else(|| {
                    TablesError(format!(
                        "{}: table '{name}': axis '{}' is not a signal the controller measures \
                         (one of {})",
                        set.source(),
                        a.name,
                        SIGNAL_AXES.join(", ")
                    ))
                })
                })
                .collect::<Result<Vec<_>, _>>()?;
        if let Some(v) = table.values.iter().find(|v| !(lo..=hi).contains(*v)) {
            return Err(TablesError(format!(
                "{}: table '{name}': value {v} outside [{lo}, {hi}]",
                set.source()
            )));
        }
        Ok(Self {
            table: table.clone(),
            axes,
        })
    }

    /// Clamped interpolation at the signals (the table's value where it has no axes).
    pub fn eval(&self, s: &Signals) -> f64 {
        let mut x = [0.0; MAX_AXES];
        for (slot, &a) in x.iter_mut().zip(&self.axes) {
            *slot = s.get(a);
        }
        self.table.eval(&x[..self.axes.len()])
    }
}

/// The energy manager's DP rules: when the engine runs, its TSR, the desired SOC.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EmRules {
    /// Engine-on share of the DP's traction steps.
    pub engine_on_share: SignalTable,
    /// The DP's TSR while the engine runs.
    pub tsr_running: SignalTable,
    /// The DP's SOC.
    pub soc_desired: SignalTable,
}

/// The stability controller's DP rules: the split and the slip the DP chose.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VscRules {
    /// The DP's TSF.
    pub tsf_desired: SignalTable,
    /// The DP's regulated slip.
    pub slip_desired: SignalTable,
}

fn family_table(
    set: &TableSet,
    family: &str,
    quantity: &str,
    lo: f64,
    hi: f64,
) -> Result<SignalTable, TablesError> {
    SignalTable::from_set(set, &format!("{family}.{quantity}"), lo, hi)
}

impl EmRules {
    fn from_set(set: &TableSet, family: &str) -> Result<Self, TablesError> {
        Ok(Self {
            engine_on_share: family_table(set, family, names::ENGINE_ON_SHARE, 0.0, 1.0)?,
            tsr_running: family_table(set, family, names::TSR_RUNNING, 0.0, 2.0)?,
            soc_desired: family_table(set, family, names::SOC_DESIRED, 0.0, 1.0)?,
        })
    }
}

impl VscRules {
    fn from_set(set: &TableSet, family: &str) -> Result<Self, TablesError> {
        Ok(Self {
            tsf_desired: family_table(set, family, names::TSF_DESIRED, 0.0, 1.0)?,
            slip_desired: family_table(set, family, names::SLIP_DESIRED, 0.0, 1.0)?,
        })
    }
}

/// The tables of the rule-based controllers.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ControllerTables {
    /// EM only (strategy 1): the EM-only DP's rules.
    pub em: EmRules,
    /// VSC only (strategy 2): the hybrid VSC-only DP's rules.
    pub vsc: VscRules,
    /// Concurrent (strategies 3 and 5): the concurrent DP's energy-management rules.
    pub concurrent_em: EmRules,
    /// Concurrent (strategies 3 and 5): the concurrent DP's stability rules.
    pub concurrent_vsc: VscRules,
    /// One line on where the tables came from (cycles, problems, tool).
    pub provenance: String,
}

impl ControllerTables {
    /// Takes the tables from a set, checking their names, axes and value ranges.
    pub fn from_set(set: &TableSet) -> Result<Self, TablesError> {
        let p = &set.provenance;
        Ok(Self {
            em: EmRules::from_set(set, names::EM)?,
            vsc: VscRules::from_set(set, names::VSC)?,
            concurrent_em: EmRules::from_set(set, names::CONCURRENT)?,
            concurrent_vsc: VscRules::from_set(set, names::CONCURRENT)?,
            provenance: format!(
                "{} problems on {} by {} {} (DP cost {} {})",
                p.problem, p.cycle, p.tool, p.tool_version, p.dp_cost, p.dp_cost_unit
            ),
        })
    }
}
