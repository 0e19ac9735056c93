//! Supervisory control strategies of the parallel HEV (SPEC 7; thesis chapter 4 and 5.2.1), as
//! pure functions of the measured signals and a small state.
//!
//! - [`Strategy::Baseline`]: a rule-based, charge-sustaining controller (electric drive at low
//!   power, engine load-point shift around a SOC target, motor assist at high demand, engine
//!   off and regeneration when braking). It stands for the thesis's "existing realistic
//!   controller" and is the base every other strategy adds to.
//! - [`Strategy::EmOnly`]: thesis Table 4.1 on `SOC_diff = SOC - SOC_desired` over the EM-only
//!   DP's engine and TSR rules.
//! - [`Strategy::VscOnly`]: the hybrid VSC-only DP's split plus a PI on the regulated slip
//!   |RRSR - 0.5| beyond the DP's, and a traction torque reduction above `slip_cr`.
//! - [`Strategy::Concurrent`]: the concurrent DP's rules, the thresholds cr1/cr2 switched by
//!   the regulated slip against `slip_cr` (thesis Figs. 4.9, 4.10) and the cross rules of
//!   thesis 4.3.
//! - [`Strategy::Sdp`]: the time-invariant policy of a stochastic DP (thesis 5.2.2), TSR and
//!   engine state from tables over (wheel power demand, SOC, speed) ([`SdpPolicy`]); braking and
//!   TSF as the baseline.
//! - [`Strategy::ConcurrentSdp`]: the policy's energy management with the concurrent stability
//!   rules and cross rules.
//!
//! A [`Plan`] is a strategy with the data it runs on (the DP's rules, the policy);
//! [`controller_step`] executes one.
//!
//! The energy-management task runs at its own, slower period (thesis 5.2.1); the stability
//! controller runs every call.

mod sdp;
mod strategy;
mod tables;

pub use sdp::{SDP_AXES, SDP_TSR_TABLE, SdpPolicy};

/// The powertrain's operating modes, which the `mode` output reports (the plant's, thesis
/// Table 3.1 plus rest and braking).
pub use hev_physics::mode::Mode;
pub use strategy::{
    ControllerInputs, ControllerOutputs, ControllerParams, ControllerState, EmMode, ParamsError,
    Plan, RULES, RuleSet, Strategy, Thresholds, controller_step, ranges,
};
pub use tables::{
    AXIS_SLIP, AXIS_SOC, AXIS_TORQUE_DEMAND, AXIS_VEHICLE_SPEED, AXIS_WHEEL_POWER,
    ControllerTables, EmRules, SIGNAL_AXES, SignalTable, Signals, TablesError, VscRules, names,
};
