//! The stochastic-DP policy of strategy 4 (thesis 5.2.2): the optimal TSR of a discounted
//! infinite-horizon problem on a Markov model of the driver, tabulated over (wheel power demand,
//! SOC, vehicle speed) by `hevdp sdp` (one table, `tsr_policy_by_power_soc_speed`).
//!
//! Interpolating a TSR across the edge of the electric-drive region would blend "engine off"
//! (TSR 0) with "engine at full share" into a meaningless part share. So the policy also keeps
//! the engine state of every grid point (1 where the TSR is positive, derived when the file is
//! loaded, on the same axes) and decides with both: with `f` the interpolated engine-on share of
//! the surrounding grid points, the engine starts when `f >= 0.5 + h` and stops when
//! `f <= 0.5 - h` (`h` the hysteresis, against chattering at the edge), and while it runs the
//! TSR is the interpolated TSR divided by `f`, i.e. the interpolation of the TSR over the
//! engine-on grid points only (multilinear interpolation is linear in the values).

use hev_tables::{Table, TableSet};
use serde::{Deserialize, Serialize};

use crate::tables::{AXIS_VEHICLE_SPEED, AXIS_WHEEL_POWER, TablesError};

/// Name of the optimal-TSR table.
pub const SDP_TSR_TABLE: &str = "tsr_policy_by_power_soc_speed";
/// The axes of the table, in order.
pub const SDP_AXES: [&str; 3] = [
    AXIS_WHEEL_POWER,
    crate::tables::AXIS_SOC,
    AXIS_VEHICLE_SPEED,
];

/// The stochastic-DP policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SdpPolicy {
    /// Optimal TSR by (wheel power demand, SOC, speed).
    pub tsr: Table,
    /// Engine state (1 where the TSR is positive, else 0) on the same axes.
    pub engine_on: Table,
    /// One line on where the policy came from.
    pub provenance: String,
}

impl SdpPolicy {
    /// Takes the TSR table from a set, checking its name, axes and values (in [0, 2]).
    pub fn from_set(set: &TableSet) -> Result<Self, TablesError> {
        let tsr = set
            .get_with_axes(SDP_TSR_TABLE, &SDP_AXES)
            .cloned()
            .map_err(|e| TablesError(e.to_string()))?;
        if let Some(v) = tsr.values.iter().find(|v| !(0.0..=2.0).contains(*v)) {
            return Err(TablesError(format!(
                "table '{SDP_TSR_TABLE}': TSR {v} outside [0, 2]"
            )));
        }
        let engine_on = Table::new(
            "engine_on",
            "1",
            "1 where the policy's TSR is positive",
            tsr.axes.clone(),
            tsr.values
                .iter()
                .map(|&t| if t > 0.0 { 1.0 } else { 0.0 })
                .collect(),
        )
        .map_err(|e| TablesError(format!("table '{SDP_TSR_TABLE}': {e}")))?;
        let p = &set.provenance;
        Ok(Self {
            tsr,
            engine_on,
            provenance: format!(
                "{} policy trained on {} by {} {} (value at rest {:.4} {})",
                p.problem, p.cycle, p.tool, p.tool_version, p.dp_cost, p.dp_cost_unit
            ),
        })
    }

    /// Interpolated engine-on share of the grid points around (wheel power demand W, SOC, speed
    /// m/s), in [0, 1].
    pub fn engine_share(&self, power_w: f64, soc: f64, speed_m_per_s: f64) -> f64 {
        let f = self.engine_on.eval(&[power_w, soc, speed_m_per_s]);
        if f.is_finite() {
            f.clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// TSR of a running engine: the interpolation over the engine-on grid points around, or 1
    /// (engine only) where none of them runs the engine.
    pub fn running_tsr(&self, power_w: f64, soc: f64, speed_m_per_s: f64) -> f64 {
        let f = self.engine_share(power_w, soc, speed_m_per_s);
        let t = self.tsr.eval(&[power_w, soc, speed_m_per_s]);
        if f > 1e-9 && t.is_finite() {
            (t / f).clamp(0.0, 2.0)
        } else {
            1.0
        }
    }

    /// The decision at (wheel power demand W, SOC, speed m/s) given whether the engine runs now:
    /// (TSR, engine runs). `hysteresis` in [0, 0.5).
    pub fn decide(
        &self,
        power_w: f64,
        soc: f64,
        speed_m_per_s: f64,
        engine_on: bool,
        hysteresis: f64,
    ) -> (f64, bool) {
        let f = self.engine_share(power_w, soc, speed_m_per_s);
        if engine_runs(f, engine_on, hysteresis) {
            (self.running_tsr(power_w, soc, speed_m_per_s), true)
        } else {
            (0.0, false)
        }
    }
}

/// Whether the engine runs for an interpolated engine-on share `f` of the rule's grid points,
/// given whether it runs now: it starts at `f >= 0.5 + hysteresis` and stops at
/// `f <= 0.5 - hysteresis`, so a share hovering at the edge does not chatter.
pub(crate) fn engine_runs(f: f64, engine_on: bool, hysteresis: f64) -> bool {
    if engine_on {
        f > 0.5 - hysteresis
    } else {
        f >= 0.5 + hysteresis
    }
}
