//! Supervisory control strategies of the parallel HEV (SPEC 7; thesis chapter 4 and 5.2.1), as
//! pure functions of the measured signals and a small state.
//!
//! - [`Strategy::Baseline`]: a rule-based, charge-sustaining controller (electric drive at low
//!   power, engine load-point shift around a SOC target, motor assist at high demand, engine
//!   off and regeneration when braking). It stands for the thesis's "existing realistic
//!   controller" and is the base every other strategy adds to.
//! - [`Strategy::EmOnly`]: thesis Table 4.1 on `SOC_diff = SOC - SOC_desired(T_dem)`.
//! - [`Strategy::VscOnly`]: a PI controller on the slip error against `slip_desired(T_dem)`,
//!   acting on TSF and on a traction torque reduction.
//! - [`Strategy::Concurrent`]: the 2-D tables, the thresholds cr1/cr2 switched by slip against
//!   slip_cr (thesis Figs. 4.9, 4.10) and the cross rules of thesis 4.3.
//! - [`Strategy::Sdp`]: the time-invariant policy of a stochastic DP (thesis 5.2.2), TSR and
//!   engine state from tables over (wheel power demand, SOC, speed) ([`SdpPolicy`]); braking and
//!   TSF as the baseline.
//!
//! The energy-management task runs at its own, slower period (thesis 5.2.1); the stability
//! controller runs every call.

mod sdp;
mod strategy;
mod tables;

pub use sdp::{SDP_AXES, SDP_TSR_TABLE, SdpPolicy};

pub use strategy::{
    ControllerInputs, ControllerOutputs, ControllerParams, ControllerState, EmMode, ParamsError,
    RULES, RuleSet, Strategy, Thresholds, controller_step, modes,
};
pub use tables::{
    AXIS_SLIP, AXIS_SOC, AXIS_TORQUE_DEMAND, AXIS_VEHICLE_SPEED, AXIS_WHEEL_POWER,
    ControllerTables, EmRules, SIGNAL_AXES, SignalTable, Signals, TablesError, VscRules, names,
};
