//! The DP-derived tables the strategies read (SPEC 6).

use hev_tables::{Table, TableSet, names};

/// Axis name of the torque demand (wheel torque, N*m).
pub const AXIS_TORQUE_DEMAND: &str = "torque_demand";
/// Axis name of the state of charge.
pub const AXIS_SOC: &str = "soc";
/// Axis name of the wheel slip (mean absolute slip of both axles).
pub const AXIS_SLIP: &str = "slip";

/// A table set lacks a table the controller needs, or has it with other axes.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct TablesError(pub String);

/// The four tables of the rule-based controllers.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ControllerTables {
    /// Desired SOC by torque demand (EM only, thesis Fig. 4.7).
    pub soc_by_torque: Table,
    /// Desired slip by torque demand (VSC only, thesis Fig. 4.4).
    pub slip_by_torque: Table,
    /// Desired slip by torque demand and SOC (concurrent).
    pub slip_by_torque_soc: Table,
    /// Desired SOC by torque demand and slip (concurrent).
    pub soc_by_torque_slip: Table,
    /// One line on where the tables came from (cycle, problem, tool).
    pub provenance: String,
    /// The stochastic-DP policy of strategy 4 (a file of its own; `None` until attached).
    #[serde(default)]
    pub sdp: Option<crate::sdp::SdpPolicy>,
}

impl ControllerTables {
    /// Takes the four tables from a set, checking their names and axes.
    pub fn from_set(set: &TableSet) -> Result<Self, TablesError> {
        let get = |name: &str, axes: &[&str]| {
            set.get_with_axes(name, axes)
                .cloned()
                .map_err(|e| TablesError(e.to_string()))
        };
        let p = &set.provenance;
        Ok(Self {
            soc_by_torque: get(names::SOC_DESIRED_BY_TORQUE, &[AXIS_TORQUE_DEMAND])?,
            slip_by_torque: get(names::SLIP_DESIRED_BY_TORQUE, &[AXIS_TORQUE_DEMAND])?,
            slip_by_torque_soc: get(
                names::SLIP_DESIRED_BY_TORQUE_SOC,
                &[AXIS_TORQUE_DEMAND, AXIS_SOC],
            )?,
            soc_by_torque_slip: get(
                names::SOC_DESIRED_BY_TORQUE_SLIP,
                &[AXIS_TORQUE_DEMAND, AXIS_SLIP],
            )?,
            provenance: format!(
                "{} problem on {} by {} {} (DP cost {} {})",
                p.problem, p.cycle, p.tool, p.tool_version, p.dp_cost, p.dp_cost_unit
            ),
            sdp: None,
        })
    }

    /// The same tables with the stochastic-DP policy attached (strategy 4 reads it).
    pub fn with_sdp_policy(mut self, policy: crate::sdp::SdpPolicy) -> Self {
        self.sdp = Some(policy);
        self
    }
}
