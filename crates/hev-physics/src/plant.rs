//! The dynamic plant model of the plant FMU (SPEC 4 and 8, thesis 2.3), stepped at <= 1 ms, with
//! its powertrain (driver, shift schedule, engine state, limits, torque split, maps, thermal
//! states) sampled every [`POWERTRAIN_PERIOD_S`] (`docs/model.md`, "Two rates").
//!
//! Degrees of freedom: vehicle speed and the front and rear axle speeds (quarter-car per axle,
//! thesis 4.1), coupled through the tyres (Magic Formula with slip relative to the vehicle
//! speed) and through the powertrain's shaft inertia, whose speed is the transfer case's
//! torque-weighted axle speed times the overall ratio. They are integrated with a linearly
//! implicit Euler step, so the stiff tyre-wheel mode is stable at any speed, including the
//! start from rest. Slower states: transfer-case split (first-order clutch), SOC and pack
//! temperature, coolant temperature, motor heat index, gear (shift schedule), engine state
//! (off, idling declutched, coupled), driver PI integral.
//!
//! Every energy flow is booked in an [`EnergyLedger`] from the forces the integrator actually
//! used and the mean speeds over the step, so that fuel energy = road work + every loss +
//! change of stored battery and kinetic energy holds to rounding; events that change the
//! constraint between shaft and wheels (gear shifts, split changes) are plastic and book their
//! loss.

use serde::{Deserialize, Serialize};

use crate::battery::BatteryState;
use crate::brakes::friction_brake_forces_n;
use crate::chassis::Motion;
use crate::cycle::MU_MAX;
use crate::driveline::{self, GearboxState, TransferCaseState};
use crate::driver::DriverState;
use crate::engine::{CRANK_TIME_S, EngineFlows, EngineState, EngineStateChange, EngineStatus};
use crate::mode::Mode;
use crate::motor::MotorState;
use crate::tyre::WheelState;
use crate::vehicle::Vehicle;

/// Largest internal step the plant accepts, s (wheel dynamics).
pub const MAX_STEP_S: f64 = 1e-3;

/// Period of the powertrain's sampled part, s: the driver, the shift schedule, the engine's
/// state, the battery's and the motor's limits, the torque split and the fuel and motor-loss
/// maps are evaluated at this rate (a powertrain controller's 10 ms task), and their torques,
/// fuel rate and losses are held in between; the wheel dynamics, the tyres, the transfer-case
/// clutch, the brakes and the energy ledger run at every internal step. A new command from the
/// controller is taken at the next internal step, not at the next period.
pub const POWERTRAIN_PERIOD_S: f64 = 0.01;

/// Speed above which samples count for the mean slip (SPEC 9), m/s.
pub const SLIP_METRIC_MIN_SPEED_M_PER_S: f64 = 1.0;

/// What the plant is told each step: the controller's outputs and the road.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlantInput {
    /// Torque split ratio, [0, 2] (thesis 3.29); > 0 runs the engine.
    pub tsr: f64,
    /// Torque split factor, front share, [0, 1] (thesis 3.38).
    pub tsf: f64,
    /// Whether the motor may regenerate when braking.
    pub regen_enabled: bool,
    /// Share of the driver's traction demand removed by the stability controller, [0, 1].
    pub torque_reduction: f64,
    /// Drive-cycle speed now, m/s.
    pub reference_speed_m_per_s: f64,
    /// Drive-cycle acceleration now, m/s^2 (driver feed-forward).
    pub reference_accel_m_per_s2: f64,
    /// Road friction coefficient.
    pub mu: f64,
}

/// Energy ledger, J, accumulated since the start.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct EnergyLedger {
    pub fuel_j: f64,
    pub engine_loss_j: f64,
    pub clutch_loss_j: f64,
    pub motor_loss_j: f64,
    pub battery_loss_j: f64,
    pub aux_j: f64,
    pub gearbox_loss_j: f64,
    pub final_drive_loss_j: f64,
    pub brake_loss_j: f64,
    pub tyre_slip_loss_j: f64,
    pub aero_j: f64,
    pub rolling_j: f64,
    /// Plastic events: synchroniser losses of upshifts, split changes, engine stops and
    /// declutching (net of the energy the motor put into rev matching, booked below).
    pub event_loss_j: f64,
    /// Energy the motor supplied to synchronise the shaft on downshifts.
    pub synchronisation_j: f64,
    /// Motor energy recovered by braking (electrical, at the motor terminals).
    pub regen_j: f64,
    /// Energy the tyres took out of the car's motion while braking (the negative part of the
    /// tyre forces' power on the vehicle): what regeneration and the brakes could share.
    pub braking_energy_j: f64,
    /// Kinetic energy of the vehicle and every rotating part at the start.
    pub kinetic_start_j: f64,
    /// Stored battery energy at the start.
    pub battery_stored_start_j: f64,
}

/// What the powertrain's sampled part decided at its last update ([`POWERTRAIN_PERIOD_S`]),
/// held by the internal steps until the next one.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PowertrainHold {
    /// Whether the terms below are set (false at the start: the first step updates).
    pub valid: bool,
    /// Time since the last update, s.
    pub elapsed_s: f64,
    /// The command they were computed for: a different one updates at once.
    pub tsr: f64,
    pub tsf: f64,
    pub regen_enabled: bool,
    pub torque_reduction: f64,
    /// Driver's wheel torque demand, and after the stability controller's reduction, N*m.
    pub demand_nm: f64,
    pub applied_nm: f64,
    /// Engine torque delivered to the shaft and motor torque, N*m.
    pub engine_torque_nm: f64,
    pub motor_torque_nm: f64,
    /// Fuel rate including the cold-engine factor, g/s.
    pub fuel_rate_g_per_s: f64,
    /// Motor loss at the held torque, W.
    pub motor_loss_w: f64,
    /// Pack resistance discharging and charging at the SOC and temperature of the update, ohm.
    pub discharge_resistance_ohm: f64,
    pub charge_resistance_ohm: f64,
}

/// A held term of a [`PowertrainHold`] that no run of the vehicle produces.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{term}: {reason}")]
pub struct HoldError {
    /// The field of [`PowertrainHold`], e.g. `engine_torque_nm`.
    pub term: &'static str,
    /// What is wrong with it.
    pub reason: String,
}

impl PowertrainHold {
    /// Whether the held values are what a run of `veh` can produce: finite, the time since the
    /// update at most a period and an internal step, the torques within the engine's and the
    /// motor's curves, the rates and resistances positive (a restored state is foreign input).
    /// The error names the first term that is not.
    pub fn check(&self, veh: &Vehicle) -> Result<(), HoldError> {
        if !self.valid {
            return Ok(());
        }
        let refuse = |term: &'static str, reason: String| Err(HoldError { term, reason });
        for (term, value) in [
            ("elapsed_s", self.elapsed_s),
            ("tsr", self.tsr),
            ("tsf", self.tsf),
            ("torque_reduction", self.torque_reduction),
            ("demand_nm", self.demand_nm),
            ("applied_nm", self.applied_nm),
            ("engine_torque_nm", self.engine_torque_nm),
            ("motor_torque_nm", self.motor_torque_nm),
            ("fuel_rate_g_per_s", self.fuel_rate_g_per_s),
            ("motor_loss_w", self.motor_loss_w),
            ("discharge_resistance_ohm", self.discharge_resistance_ohm),
            ("charge_resistance_ohm", self.charge_resistance_ohm),
        ] {
            if !value.is_finite() {
                return refuse(term, format!("must be finite, is {value}"));
            }
        }
        let longest_s = POWERTRAIN_PERIOD_S + MAX_STEP_S;
        if !(0.0..=longest_s).contains(&self.elapsed_s) {
            return refuse(
                "elapsed_s",
                format!("must be in [0, {longest_s}] s, is {}", self.elapsed_s),
            );
        }
        let largest = |values: &[f64]| values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let engine_limit =
            largest(veh.engine.max_torque.ys()).max(largest(veh.engine.drag_torque.ys()));
        if self.engine_torque_nm.abs() > engine_limit * (1.0 + 1e-9) {
            return refuse(
                "engine_torque_nm",
                format!(
                    "{} N*m is beyond the engine's curves (at most {engine_limit} N*m)",
                    self.engine_torque_nm
                ),
            );
        }
        let motor_limit = veh.motor.params.peak_torque_nm;
        if self.motor_torque_nm.abs() > motor_limit * (1.0 + 1e-9) {
            return refuse(
                "motor_torque_nm",
                format!(
                    "{} N*m is beyond the motor's peak torque {motor_limit} N*m",
                    self.motor_torque_nm
                ),
            );
        }
        if self.fuel_rate_g_per_s < 0.0 {
            return refuse(
                "fuel_rate_g_per_s",
                format!("must be >= 0, is {}", self.fuel_rate_g_per_s),
            );
        }
        for (term, ohm) in [
            ("discharge_resistance_ohm", self.discharge_resistance_ohm),
            ("charge_resistance_ohm", self.charge_resistance_ohm),
        ] {
            if ohm <= 0.0 {
                return refuse(term, format!("must be > 0, is {ohm}"));
            }
        }
        Ok(())
    }
}

/// The plant's state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct PlantState {
    /// The plant's clock and the car's speed, distance and acceleration.
    pub motion: Motion,
    pub wheels: WheelState,
    pub gearbox: GearboxState,
    pub transfer_case: TransferCaseState,
    /// The pack's SOC and temperature.
    pub battery: BatteryState,
    /// The engine's state, its starts, the start energy the motor still owes it, its coolant
    /// temperature and its fuel.
    pub engine: EngineStatus,
    pub motor: MotorState,
    pub driver: DriverState,
    pub ledger: EnergyLedger,
    /// The run's slip and speed-error metrics.
    pub metrics: RunMetrics,
    /// Last outputs (what the FMU reports between steps).
    pub last: PlantOutputs,
    /// The powertrain's sampled part.
    pub hold: PowertrainHold,
}

/// Signals the plant reports.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct PlantOutputs {
    pub speed_m_per_s: f64,
    pub reference_speed_m_per_s: f64,
    /// Driver's wheel torque demand before any reduction, N*m.
    pub torque_demand_nm: f64,
    /// Demand after the stability controller's reduction, N*m.
    pub torque_applied_nm: f64,
    pub soc: f64,
    pub wheel_speed_front_rad_s: f64,
    pub wheel_speed_rear_rad_s: f64,
    pub slip_front: f64,
    pub slip_rear: f64,
    pub rrsr: f64,
    pub fuel_rate_g_per_s: f64,
    pub fuel_mass_kg: f64,
    pub distance_m: f64,
    pub engine_torque_nm: f64,
    pub engine_speed_rad_s: f64,
    pub motor_torque_nm: f64,
    pub motor_speed_rad_s: f64,
    pub gear: u8,
    pub battery_current_a: f64,
    pub battery_voltage_v: f64,
    pub battery_power_w: f64,
    pub battery_temperature_k: f64,
    pub coolant_temperature_k: f64,
    pub brake_torque_front_nm: f64,
    pub brake_torque_rear_nm: f64,
    pub split_front: f64,
    pub heat_index: f64,
    pub engine_on: bool,
    pub mode: u8,
    pub accel_m_per_s2: f64,
}

/// Initial conditions of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlantInit {
    /// SOC at the start.
    pub soc: f64,
    /// Initial front share of the transfer case.
    pub split_front: f64,
    /// Coolant temperature at the start, K.
    pub coolant_temperature_k: f64,
    /// Pack temperature at the start, K.
    pub battery_temperature_k: f64,
}

impl PlantInit {
    /// The vehicle's parameter-file initial conditions with the given SOC.
    pub fn from_vehicle(veh: &Vehicle, soc: f64) -> Self {
        Self {
            soc,
            split_front: veh.transfer_case.default_tsf,
            coolant_temperature_k: veh.engine.params.thermal.initial_coolant_temperature_k,
            battery_temperature_k: veh.battery.params.thermal.initial_temperature_k,
        }
    }
}

impl PlantState {
    /// The vehicle at rest.
    pub fn at_rest(veh: &Vehicle, init: &PlantInit) -> Self {
        let mut s = Self {
            motion: Motion::default(),
            wheels: WheelState::default(),
            gearbox: GearboxState::default(),
            transfer_case: TransferCaseState {
                split_front: init.split_front.clamp(0.0, 1.0),
            },
            battery: BatteryState {
                soc: init.soc,
                temperature_k: init.battery_temperature_k,
            },
            engine: EngineStatus {
                coolant_temperature_k: init.coolant_temperature_k,
                ..EngineStatus::default()
            },
            motor: MotorState::default(),
            driver: DriverState::default(),
            ledger: EnergyLedger::default(),
            metrics: RunMetrics::default(),
            last: PlantOutputs::default(),
            hold: PowertrainHold::default(),
        };
        s.ledger.battery_stored_start_j = veh.battery.stored_energy_j(s.battery.soc);
        s.ledger.kinetic_start_j = kinetic_energy_j(veh, &s);
        s.last.soc = s.battery.soc;
        s.last.rrsr = 0.5;
        s.last.battery_temperature_k = s.battery.temperature_k;
        s.last.coolant_temperature_k = s.engine.coolant_temperature_k;
        s.last.split_front = s.transfer_case.split_front;
        s.last.battery_voltage_v = veh.battery.open_circuit_voltage_v(s.battery.soc);
        s
    }

    /// Mean absolute wheel slip so far (SPEC 9 definition), %.
    pub fn mean_slip_pct(&self) -> f64 {
        let m = &self.metrics;
        if m.slip_time_s > 0.0 {
            100.0 * m.slip_integral_s / m.slip_time_s
        } else {
            0.0
        }
    }

    /// RMS of the speed error so far, km/h.
    pub fn speed_rms_error_kmh(&self) -> f64 {
        if self.motion.time_s > 0.0 {
            3.6 * (self.metrics.speed_error_sq_integral / self.motion.time_s).sqrt()
        } else {
            0.0
        }
    }
}

/// Shaft inertia now, kg m^2: none in neutral, the engine's only while coupled.
fn shaft_inertia(veh: &Vehicle, gearbox: &GearboxState, engine: EngineState) -> f64 {
    if gearbox.gear == 0 {
        0.0
    } else {
        veh.shaft_inertia_kg_m2(engine == EngineState::Coupled)
    }
}

/// Realised split within this of the command counts as settled (the clutch has converged).
const SPLIT_SETTLED: f64 = 1e-12;

/// Kinetic energy of the axles and the shaft, J: the part a gear or split change moves.
fn driveline_kinetic_energy_j(
    veh: &Vehicle,
    wheels: &WheelState,
    gearbox: &GearboxState,
    engine: EngineState,
) -> f64 {
    let ja = veh.chassis.axle_inertia_kg_m2();
    let (wf, wr) = wheels.axle_speed_rad_s;
    0.5 * ja * (wf * wf + wr * wr)
        + 0.5
            * shaft_inertia(veh, gearbox, engine)
            * gearbox.shaft_speed_rad_s
            * gearbox.shaft_speed_rad_s
}

/// Kinetic energy of the vehicle and all rotating parts, J.
pub fn kinetic_energy_j(veh: &Vehicle, s: &PlantState) -> f64 {
    let mut e = veh.chassis.kinetic_energy_j(s.motion.speed_m_per_s)
        + driveline_kinetic_energy_j(veh, &s.wheels, &s.gearbox, s.engine.state);
    if s.engine.state == EngineState::Idling {
        let w = veh.engine.params.idle_speed_rad_s;
        e += 0.5 * veh.engine.params.inertia_kg_m2 * w * w;
    }
    e
}

/// Energy-balance error so far, % of the energy supplied (fuel plus net battery discharge):
/// supplied - (road work + losses + kinetic energy change).
pub fn energy_balance_error_pct(veh: &Vehicle, s: &PlantState) -> f64 {
    let l = &s.ledger;
    let battery_release = l.battery_stored_start_j - veh.battery.stored_energy_j(s.battery.soc);
    let supplied = l.fuel_j + battery_release;
    let used = l.engine_loss_j
        + l.clutch_loss_j
        + l.motor_loss_j
        + l.battery_loss_j
        + l.aux_j
        + l.gearbox_loss_j
        + l.final_drive_loss_j
        + l.brake_loss_j
        + l.tyre_slip_loss_j
        + l.aero_j
        + l.rolling_j
        + l.event_loss_j
        + (kinetic_energy_j(veh, s) - l.kinetic_start_j)
        // start energy still owed by the motor has already appeared as engine kinetic energy
        - s.engine.crank_energy_pending_j;
    let scale = l.fuel_j + battery_release.max(0.0);
    if scale <= 0.0 {
        0.0
    } else {
        100.0 * (supplied - used) / scale
    }
}

/// Imposes a new shaft constraint `w_s = c . w` (after a gear or split change) on the axle speeds
/// as a plastic impact that conserves angular momentum, returning the new axle and shaft speeds.
fn impose_shaft_constraint(
    ja: f64,
    js: f64,
    axle: (f64, f64),
    shaft_old: f64,
    c: (f64, f64),
) -> ((f64, f64), f64) {
    if js <= 0.0 {
        return (axle, c.0 * axle.0 + c.1 * axle.1);
    }
    let cw = c.0 * axle.0 + c.1 * axle.1;
    let lambda = (shaft_old - cw) / ((c.0 * c.0 + c.1 * c.1) / ja + 1.0 / js);
    let wf = axle.0 + lambda * c.0 / ja;
    let wr = axle.1 + lambda * c.1 / ja;
    ((wf, wr), c.0 * wf + c.1 * wr)
}

/// Solves `a x = b` for the step's 3x3 system by Cramer's rule (cofactors): no pivoting or
/// branches. The matrix is `I - dt J` with `dt` at most 1 ms, far from singular; a singular one
/// gives a non-finite `x`, which the step's checks of its state would expose.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1];
    let c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2];
    let c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
    let det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
    let inv_det = 1.0 / det;
    // x_k = det(a with column k replaced by b) / det
    let x0 = b[0] * c00
        + a[0][1] * (a[1][2] * b[2] - b[1] * a[2][2])
        + a[0][2] * (b[1] * a[2][1] - a[1][1] * b[2]);
    let x1 = a[0][0] * (b[1] * a[2][2] - a[1][2] * b[2])
        + b[0] * c01
        + a[0][2] * (a[1][0] * b[2] - b[1] * a[2][0]);
    let x2 = a[0][0] * (a[1][1] * b[2] - b[1] * a[2][1])
        + a[0][1] * (b[1] * a[2][0] - a[1][0] * b[2])
        + b[0] * c02;
    [x0 * inv_det, x1 * inv_det, x2 * inv_det]
}

/// Slip of an axle turning at `w` on a vehicle at `v`, with the denominator floored at low speed.
#[inline]
fn slip(veh: &Vehicle, w: f64, v: f64) -> (f64, f64, f64) {
    let r = veh.chassis.params.wheel_radius_m;
    let floor = veh.tyre.params.slip_speed_floor_m_per_s;
    let d = v.max(floor);
    let s = (w * r - v) / d;
    // ds/dw and ds/dv
    let ds_dv = if v > floor {
        -w * r / (v * v)
    } else {
        -1.0 / floor
    };
    (s, r / d, ds_dv)
}

/// What an internal step's linearly implicit solve gives: the new speeds before the hold at
/// rest, and the forces it used (zero when the car stands still).
#[derive(Clone, Copy, Default)]
struct LinearisedStep {
    v_new_raw: f64,
    wf_new_raw: f64,
    wr_new_raw: f64,
    ff_eff: f64,
    fr_eff: f64,
    aero_eff: f64,
    rolling: f64,
}

/// The component states the torque split reads.
#[derive(Clone, Copy)]
struct SplitStates<'a> {
    gearbox: &'a GearboxState,
    transfer_case: &'a TransferCaseState,
    wheels: &'a WheelState,
    engine: &'a EngineStatus,
    motor: &'a MotorState,
}

/// The sampled part's command: what the torque split acts on.
#[derive(Clone, Copy)]
struct SampledCommand {
    tsr: f64,
    applied_nm: f64,
    regen_enabled: bool,
    mu: f64,
}

/// Engine and motor torques for the driver's applied demand, N*m (engine: delivered to the
/// shaft, clutch torque when slipping), within the engine's curve, the motor's mechanical and
/// electrical limits (`motor_p_max_w` motoring, `motor_p_charge_w` generating) and, braking,
/// each axle's regeneration adhesion margin.
fn powertrain_torques(
    veh: &Vehicle,
    s: SplitStates<'_>,
    command: SampledCommand,
    loads_n: (f64, f64),
    motor_p_max_w: f64,
    motor_p_charge_w: f64,
) -> (f64, f64) {
    let r = veh.chassis.params.wheel_radius_m;
    let shaft = s.gearbox.shaft_speed_rad_s;
    let applied = command.applied_nm;
    let tsr = command.tsr;
    if s.gearbox.gear == 0 {
        return (0.0, 0.0);
    }
    let t_mech = veh
        .motor
        .mechanical_torque_limit_nm(shaft, s.motor.heat_index);
    // The electrical limits invert the loss map: evaluate only the one a request can reach.
    let generating_limit = || {
        veh.motor
            .generating_torque_limit_nm(shaft, motor_p_charge_w, t_mech)
    };
    let engine_speed = match s.engine.state {
        EngineState::Off => 0.0,
        EngineState::Idling => veh.engine.params.idle_speed_rad_s,
        EngineState::Coupled => shaft,
    };
    let mut engine_torque = 0.0;
    if applied > 0.0 {
        let shaft_req = veh.shaft_torque_for_axles_nm(
            s.gearbox.gear,
            applied,
            shaft,
            s.wheels.axle_speed_rad_s,
        );
        if s.engine.state != EngineState::Off {
            engine_torque = (tsr * shaft_req).clamp(0.0, veh.engine.max_torque_nm(engine_speed));
        }
        let request = (1.0 - tsr) * shaft_req;
        let motor_torque = if request >= 0.0 {
            request.min(
                veh.motor
                    .motoring_torque_limit_nm(shaft, motor_p_max_w, t_mech),
            )
        } else {
            request.max(-generating_limit())
        };
        (engine_torque, motor_torque)
    } else {
        // Braking: regeneration up to the motor's and the battery's limits and each axle's
        // regeneration adhesion margin; the coupled engine adds its drag.
        let lambda = veh.tyre.params.regen_adhesion_fraction * command.mu;
        let cap_f = if s.transfer_case.split_front > 1e-12 {
            lambda * loads_n.0 * r / s.transfer_case.split_front
        } else {
            f64::INFINITY
        };
        let cap_r = if s.transfer_case.split_front < 1.0 - 1e-12 {
            lambda * loads_n.1 * r / (1.0 - s.transfer_case.split_front)
        } else {
            f64::INFINITY
        };
        let target = applied.max(-cap_f.min(cap_r));
        let shaft_target =
            veh.shaft_torque_for_axles_nm(s.gearbox.gear, target, shaft, s.wheels.axle_speed_rad_s);
        if s.engine.state == EngineState::Coupled {
            // drag with fuel cut, or throttled to brake less when less is needed
            engine_torque = shaft_target.max(-veh.engine.drag_torque_nm(shaft)).min(0.0);
        }
        let generating = if command.regen_enabled {
            generating_limit()
        } else {
            0.0
        };
        (
            engine_torque,
            (shaft_target - engine_torque).clamp(-generating, 0.0),
        )
    }
}

/// Constants of a run's internal steps, derived once per run from the vehicle for the plant's
/// largest internal step (the step a run takes unless its communication step is shorter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepConstants {
    /// The internal step the constants are for, s.
    pub step_s: f64,
    /// The transfer-case clutch's decay factor over `step_s`, exp(-dt / tau).
    pub clutch_decay: f64,
}

impl StepConstants {
    /// The constants of `veh` for the plant's largest internal step, [`MAX_STEP_S`].
    pub fn new(veh: &Vehicle) -> Self {
        Self {
            step_s: MAX_STEP_S,
            clutch_decay: driveline::clutch_decay_over(
                veh.transfer_case.params.response_time_s,
                MAX_STEP_S,
            ),
        }
    }

    /// The clutch's decay factor over `dt_s`: the stored one for the usual step.
    #[inline(always)]
    pub fn clutch_decay(&self, veh: &Vehicle, dt_s: f64) -> f64 {
        if dt_s == self.step_s {
            self.clutch_decay
        } else {
            driveline::clutch_decay_over(veh.transfer_case.params.response_time_s, dt_s)
        }
    }
}

/// One step of the plant of length `dt_s` (<= [`MAX_STEP_S`]). Inputs are sanitised (clamped to
/// their ranges; non-finite values replaced by safe defaults): the FMU rejects bad inputs
/// before they get here.
pub fn plant_step(veh: &Vehicle, state: &PlantState, input: &PlantInput, dt_s: f64) -> PlantState {
    let mut next = state.clone();
    plant_step_in_place(veh, &mut next, input, dt_s);
    next
}

/// [`plant_step`] updating the state where it is, and reporting its outputs in `s.last`.
/// (A run derives its [`StepConstants`] once and calls [`advance_in_place`].)
pub fn plant_step_in_place(veh: &Vehicle, s: &mut PlantState, input: &PlantInput, dt_s: f64) {
    let record = advance_in_place(veh, &StepConstants::new(veh), s, input, dt_s);
    s.last = record.outputs(veh, s);
}

/// The controller's command and the road, sanitised.
#[derive(Clone, Copy)]
struct Command {
    tsr: f64,
    tsf: f64,
    regen_enabled: bool,
    reduction: f64,
    mu: f64,
    v_ref: f64,
    a_ref: f64,
}

impl Command {
    /// Clamps every input to its range, replacing non-finite ones by safe defaults.
    #[inline(always)]
    fn sanitised(veh: &Vehicle, input: &PlantInput) -> Self {
        let sane = |x: f64, lo: f64, hi: f64, default: f64| {
            if x.is_finite() {
                x.clamp(lo, hi)
            } else {
                default
            }
        };
        Self {
            tsr: sane(input.tsr, 0.0, 2.0, 1.0),
            tsf: sane(input.tsf, 0.0, 1.0, veh.transfer_case.default_tsf),
            regen_enabled: input.regen_enabled,
            reduction: sane(input.torque_reduction, 0.0, 1.0, 0.0),
            mu: sane(input.mu, 0.05, MU_MAX, 0.9),
            v_ref: sane(input.reference_speed_m_per_s, 0.0, 100.0, 0.0),
            a_ref: sane(input.reference_accel_m_per_s2, -20.0, 20.0, 0.0),
        }
    }
}

/// What a step computed that the outputs report (see [`StepRecord::outputs`]).
#[derive(Clone, Copy)]
pub struct StepRecord {
    dt_s: f64,
    v_ref: f64,
    tsr: f64,
    traction: bool,
    demand_nm: f64,
    applied_nm: f64,
    fuel_rate_g_per_s: f64,
    rev_match_fuel_j: f64,
    engine_torque_nm: f64,
    engine_speed_mid: f64,
    motor_torque_nm: f64,
    shaft_mid: f64,
    electrical: Electrical,
    brakes_nm: (f64, f64),
}

/// One step of the plant, as [`plant_step_in_place`], without reporting: the run reports (with
/// [`StepRecord::outputs`]) only after the last internal step of a communication step, as the
/// others' outputs would be overwritten unread. The step reads as the components' steps in turn;
/// each returns what it booked, and `EnergyLedger::book` adds it all at the end.
#[inline(always)]
pub fn advance_in_place(
    veh: &Vehicle,
    consts: &StepConstants,
    s: &mut PlantState,
    input: &PlantInput,
    dt_s: f64,
) -> StepRecord {
    let dt = dt_s.clamp(1e-9, MAX_STEP_S);
    let cmd = Command::sanitised(veh, input);
    let (update, sample_dt) = sampled_part_due(&s.hold, &cmd, dt);
    let (demand, applied) = driver_demand(
        veh,
        &mut s.driver,
        &s.hold,
        &s.motion,
        &s.gearbox,
        &cmd,
        update,
        sample_dt,
    );
    let traction = applied > 0.0;
    let (c, driveline_event_energy) =
        gearbox_and_transfer_case_step(veh, consts, s, cmd.tsf, update, applied, dt);
    let engine_change =
        s.engine
            .sampled_state_step(&veh.engine, &s.gearbox, cmd.tsr > 0.0, traction, update);
    let js = shaft_inertia(veh, &s.gearbox, s.engine.state);
    let (load_f, load_r) = veh.chassis.axle_loads_n(s.motion.accel_m_per_s2);
    let loads = (load_f.max(1.0), load_r.max(1.0));
    let voc = veh.battery.open_circuit_voltage_v(s.battery.soc);
    let crank_power = crank_power_w(veh, s.engine.crank_energy_pending_j, dt);
    let torques = powertrain_torques_now(veh, s, &cmd, update, applied, loads, (voc, crank_power));
    let drive = driveline_torques(
        veh,
        &s.gearbox,
        &s.wheels,
        c,
        torques.engine_nm,
        torques.motor_nm,
    );
    let brakes = brake_torques(
        veh,
        s.transfer_case.split_front,
        applied,
        traction,
        &drive,
        loads,
    );
    let mechanics = mechanics_unless_at_rest(
        veh,
        (&s.motion, &s.wheels, &s.gearbox),
        (update, traction),
        (c, js),
        (cmd.mu, loads),
        &drive,
        brakes,
        dt,
    );
    let mid = MidSpeeds::of(&s.motion, &s.wheels, &s.gearbox, &mechanics, c);
    let road = road_and_driveline_energy(veh, &mechanics, &mid, &drive, brakes, dt);
    let engine = s.engine.step_flows(
        &veh.engine,
        update,
        s.hold.fuel_rate_g_per_s,
        torques.engine_nm,
        mid.shaft,
        dt,
    );
    let (electrical, electrical_energy) = motor_and_battery_step(
        veh,
        &s.gearbox,
        &mut s.engine,
        &mut s.battery,
        (update, s.hold.motor_loss_w),
        traction,
        (torques.motor_nm, mid.shaft),
        (voc, crank_power),
        (torques.r_dis, torques.r_chg),
        dt,
    );
    let held_at_rest_j = commit_mechanics(
        veh,
        (&mut s.motion, &mut s.wheels, &mut s.gearbox),
        &mechanics,
        (c, js),
        brakes,
        traction,
        mid.v,
        (dt, dt_s),
    );
    thermal_step(
        veh,
        (&mut s.engine, &mut s.battery, &mut s.motor),
        &s.hold,
        update,
        &engine,
        electrical.battery_heat,
        (mid.shaft, torques.motor_nm),
    );
    hold_update(
        &mut s.hold,
        update,
        &cmd,
        (demand, applied),
        &torques,
        &engine,
        &electrical,
        dt,
    );
    s.ledger.book(&StepBookings {
        driveline_event: driveline_event_energy,
        engine_change,
        road,
        engine: &engine,
        electrical: electrical_energy,
        held_at_rest_j,
    });
    s.metrics.accumulate(
        veh,
        s.motion.speed_m_per_s,
        s.wheels.axle_speed_rad_s,
        cmd.v_ref,
        dt,
    );
    StepRecord {
        dt_s,
        v_ref: cmd.v_ref,
        tsr: cmd.tsr,
        traction,
        demand_nm: demand,
        applied_nm: applied,
        fuel_rate_g_per_s: engine.fuel_rate_g_per_s,
        rev_match_fuel_j: engine_change.map_or(0.0, |c| c.rev_match_fuel_j),
        engine_torque_nm: torques.engine_nm,
        engine_speed_mid: engine.speed_mid_rad_s,
        motor_torque_nm: torques.motor_nm,
        shaft_mid: mid.shaft,
        electrical,
        brakes_nm: brakes,
    }
}

/// The wheels' and tyres' step ([`wheels_and_tyres_step`]), or none standing at rest.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn mechanics_unless_at_rest(
    veh: &Vehicle,
    (motion, wheels, gearbox): (&Motion, &WheelState, &GearboxState),
    (update, traction): (bool, bool),
    (c, js): ((f64, f64), f64),
    (mu, loads): (f64, (f64, f64)),
    drive: &DriveTorques,
    brakes: (f64, f64),
    dt: f64,
) -> LinearisedStep {
    let v = motion.speed_m_per_s;
    // Standing in neutral (the engine, if running, declutched), the driver holding the brakes
    // and nothing turning, no force can move the car (no drive torque, no slip, no road
    // load): the mechanical states stay at zero and the step books only the engine's and the
    // battery's flows. (The update steps take the full path.)
    let (wf, wr) = wheels.axle_speed_rad_s;
    let at_rest = !update && !traction && gearbox.gear == 0 && v == 0.0 && wf == 0.0 && wr == 0.0;
    if at_rest {
        LinearisedStep::default()
    } else {
        wheels_and_tyres_step(veh, motion, wheels, (c, js), (mu, loads), drive, brakes, dt)
    }
}

/// The gearbox's and the transfer case's step: the shaft constraint for this step and, when the
/// gear or the split changes, the event with what it booked. A downshift's synchronisation is
/// owed by the motor, as an engine start's energy.
#[inline(always)]
fn gearbox_and_transfer_case_step(
    veh: &Vehicle,
    consts: &StepConstants,
    s: &mut PlantState,
    tsf: f64,
    update: bool,
    applied: f64,
    dt: f64,
) -> ((f64, f64), Option<DrivelineEventEnergy>) {
    let constraint = next_shaft_constraint(
        veh,
        consts,
        &s.gearbox,
        &s.transfer_case,
        &s.motion,
        tsf,
        update,
        applied,
        dt,
    );
    if !constraint.changes(&s.gearbox, &s.transfer_case) {
        return (constraint.c, None);
    }
    let energy = driveline_event(
        veh,
        &mut s.gearbox,
        &mut s.transfer_case,
        &mut s.wheels,
        s.engine.state,
        &constraint,
    );
    s.engine.crank_energy_pending_j += energy.synchronisation_j;
    (constraint.c, Some(energy))
}

/// The engine's and the motor's torques: split anew at an update of the sampled part, held
/// otherwise.
#[inline(always)]
fn powertrain_torques_now(
    veh: &Vehicle,
    s: &PlantState,
    cmd: &Command,
    update: bool,
    applied: f64,
    loads: (f64, f64),
    (voc, crank_power): (f64, f64),
) -> SampledTorques {
    if !update {
        return SampledTorques::held(&s.hold);
    }
    let split_states = SplitStates {
        gearbox: &s.gearbox,
        transfer_case: &s.transfer_case,
        wheels: &s.wheels,
        engine: &s.engine,
        motor: &s.motor,
    };
    sampled_torques(
        veh,
        &s.battery,
        split_states,
        cmd,
        applied,
        loads,
        (voc, crank_power),
    )
}

/// What the components booked over one internal step, J.
struct StepBookings<'a> {
    /// The gear or split change, if there was one.
    driveline_event: Option<DrivelineEventEnergy>,
    /// The engine's state change and rev matching, at an update of the sampled part.
    engine_change: Option<EngineStateChange>,
    /// The road, the tyres, the brakes, the final drives and the gearbox.
    road: RoadAndDrivelineEnergy,
    /// The engine's fuel, its and the clutch's losses.
    engine: &'a EngineFlows,
    /// The motor's, the battery's and the auxiliaries' flows and the regeneration.
    electrical: ElectricalEnergy,
    /// What the brakes absorbed holding the car and the axles at rest.
    held_at_rest_j: f64,
}

impl EnergyLedger {
    /// Adds what the components booked over a step. A field booked by two components gets
    /// their terms one after the other, in the order the step computed them; a component that
    /// booked nothing gives +0.0, which leaves a total unchanged to the bit (no total is -0.0),
    /// and the rare bookings (a gear or split change, an engine state change) are skipped
    /// when there was none.
    #[inline(always)]
    fn book(&mut self, b: &StepBookings<'_>) {
        if let Some(event) = &b.driveline_event {
            self.event_loss_j += event.event_loss_j;
            self.synchronisation_j += event.synchronisation_j;
        }
        if let Some(change) = &b.engine_change {
            self.event_loss_j += change.event_loss_j;
            self.fuel_j += change.rev_match_fuel_j;
            self.engine_loss_j += change.rev_match_loss_j;
        }
        let road = &b.road;
        self.aero_j += road.aero_j;
        self.rolling_j += road.rolling_j;
        self.tyre_slip_loss_j += road.tyre_slip_loss_j;
        self.braking_energy_j += road.braking_energy_j;
        self.final_drive_loss_j += road.final_drive_loss_j;
        self.gearbox_loss_j += road.gearbox_loss_j;
        self.brake_loss_j += road.brake_loss_j;
        self.fuel_j += b.engine.fuel_j;
        self.engine_loss_j += b.engine.engine_loss_j;
        self.clutch_loss_j += b.engine.clutch_loss_j;
        let e = &b.electrical;
        self.motor_loss_j += e.motor_loss_j;
        self.regen_j += e.regen_j;
        self.battery_loss_j += e.battery_loss_j;
        self.aux_j += e.aux_j;
        self.brake_loss_j += b.held_at_rest_j;
    }
}

/// Whether the powertrain's sampled part updates this step: at the period (the internal step
/// nearest to it), at the first step and when the command changes; and the time the driver's
/// integral covers, since the last update (the first: this step).
#[inline(always)]
fn sampled_part_due(hold: &PowertrainHold, cmd: &Command, dt: f64) -> (bool, f64) {
    let command_changed = hold.tsr != cmd.tsr
        || hold.tsf != cmd.tsf
        || hold.regen_enabled != cmd.regen_enabled
        || hold.torque_reduction != cmd.reduction;
    let update = !hold.valid || command_changed || hold.elapsed_s + 0.5 * dt >= POWERTRAIN_PERIOD_S;
    let sample_dt = if hold.valid {
        hold.elapsed_s.max(dt)
    } else {
        dt
    };
    (update, sample_dt)
}

/// Driver (sampled): the wheel torque demand, and after the stability controller's reduction;
/// between updates, what the last one holds.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn driver_demand(
    veh: &Vehicle,
    driver: &mut DriverState,
    hold: &PowertrainHold,
    motion: &Motion,
    gearbox: &GearboxState,
    cmd: &Command,
    update: bool,
    sample_dt: f64,
) -> (f64, f64) {
    if !update {
        return (hold.demand_nm, hold.applied_nm);
    }
    let (drv, demand) = veh.driver_step(
        driver,
        cmd.v_ref,
        cmd.a_ref,
        motion.speed_m_per_s,
        gearbox.gear,
        sample_dt,
    );
    *driver = drv;
    let applied = if demand > 0.0 {
        demand * (1.0 - cmd.reduction)
    } else {
        demand
    };
    (demand, applied)
}

/// The gear and split a step ends with, and the shaft constraint `w_s = c . w` they give.
#[derive(Clone, Copy)]
struct ShaftConstraint {
    gear: u8,
    split_front: f64,
    c: (f64, f64),
}

impl ShaftConstraint {
    /// Whether it shifts the gear or moves the split of the gearbox and transfer case.
    #[inline(always)]
    fn changes(&self, gearbox: &GearboxState, transfer_case: &TransferCaseState) -> bool {
        self.gear != gearbox.gear || self.split_front != transfer_case.split_front
    }
}

/// Gearbox (shift schedule, sampled) and transfer case (first-order clutch towards `tsf`): the
/// new gear and split and their shaft constraint ([`driveline_event`] imposes a change).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn next_shaft_constraint(
    veh: &Vehicle,
    consts: &StepConstants,
    gearbox: &GearboxState,
    transfer_case: &TransferCaseState,
    motion: &Motion,
    tsf: f64,
    update: bool,
    applied: f64,
    dt: f64,
) -> ShaftConstraint {
    let new_gear = if update {
        veh.next_gear(gearbox.gear, motion.speed_m_per_s, applied)
    } else {
        gearbox.gear
    };
    let mut new_split = if (transfer_case.split_front - tsf).abs() < SPLIT_SETTLED {
        tsf
    } else {
        driveline::clutch_response_with_decay(
            transfer_case.split_front,
            tsf,
            consts.clutch_decay(veh, dt),
        )
    };
    if (new_split - tsf).abs() < SPLIT_SETTLED {
        new_split = tsf;
    }
    let g = veh.overall_ratio(new_gear);
    ShaftConstraint {
        gear: new_gear,
        split_front: new_split,
        c: (g * new_split, g * (1.0 - new_split)),
    }
}

/// What a gear or split change booked, J.
#[derive(Clone, Copy)]
struct DrivelineEventEnergy {
    /// An upshift's or a split change's loss.
    event_loss_j: f64,
    /// The energy a downshift's synchronisation needs (the motor supplies it).
    synchronisation_j: f64,
}

/// A gear or split change of the gearbox and the transfer case: the new shaft constraint
/// imposed on the axles and the shaft (the vehicle's speed and the engine's state do not change
/// here); returns its energy.
///
/// A gear shift synchronises the shaft to the new gear's speed with the clutch open: the
/// wheels do not feel it. An upshift's surplus shaft energy is dissipated in the synchroniser;
/// a downshift's deficit is supplied by the motor (rev matching), drawn from the battery like
/// an engine start. A split change moves the shaft constraint a little every step; it is
/// imposed as a plastic impact that conserves angular momentum.
#[inline(always)]
fn driveline_event(
    veh: &Vehicle,
    gearbox: &mut GearboxState,
    transfer_case: &mut TransferCaseState,
    wheels: &mut WheelState,
    engine: EngineState,
    new: &ShaftConstraint,
) -> DrivelineEventEnergy {
    let c = new.c;
    let shifted = new.gear != gearbox.gear;
    let ke_before_events = driveline_kinetic_energy_j(veh, wheels, gearbox, engine);
    let shaft_old = gearbox.shaft_speed_rad_s;
    let js_old = shaft_inertia(veh, gearbox, engine);
    gearbox.gear = new.gear;
    transfer_case.split_front = new.split_front;
    if gearbox.gear == 0 {
        gearbox.shaft_speed_rad_s = 0.0;
    } else if shifted || js_old <= 0.0 {
        gearbox.shaft_speed_rad_s =
            (c.0 * wheels.axle_speed_rad_s.0 + c.1 * wheels.axle_speed_rad_s.1).max(0.0);
    } else {
        // The same gear and engine state (they change elsewhere): the same shaft inertia.
        let ja = veh.chassis.axle_inertia_kg_m2();
        let (axle, shaft) =
            impose_shaft_constraint(ja, js_old, wheels.axle_speed_rad_s, shaft_old, c);
        wheels.axle_speed_rad_s = (axle.0.max(0.0), axle.1.max(0.0));
        gearbox.shaft_speed_rad_s = shaft.max(0.0);
    }
    let event_energy = ke_before_events - driveline_kinetic_energy_j(veh, wheels, gearbox, engine);
    if event_energy >= 0.0 {
        DrivelineEventEnergy {
            event_loss_j: event_energy,
            synchronisation_j: 0.0,
        }
    } else {
        DrivelineEventEnergy {
            event_loss_j: 0.0,
            synchronisation_j: -event_energy,
        }
    }
}

/// Power the motor supplies to crank the engine this step, W: the start energy it still owes
/// over [`CRANK_TIME_S`], at least an idle start's rate.
#[inline(always)]
fn crank_power_w(veh: &Vehicle, pending_j: f64, dt: f64) -> f64 {
    let je = veh.engine.params.inertia_kg_m2;
    let idle = veh.engine.params.idle_speed_rad_s;
    if pending_j > 0.0 {
        (0.5 * je * idle * idle / CRANK_TIME_S)
            .max(pending_j / CRANK_TIME_S)
            .min(pending_j / dt)
    } else {
        0.0
    }
}

/// The engine's and the motor's torques and the pack's resistances, sampled or held.
#[derive(Clone, Copy)]
struct SampledTorques {
    engine_nm: f64,
    motor_nm: f64,
    r_dis: f64,
    r_chg: f64,
}

impl SampledTorques {
    /// What the last update holds.
    #[inline(always)]
    fn held(hold: &PowertrainHold) -> Self {
        Self {
            engine_nm: hold.engine_torque_nm,
            motor_nm: hold.motor_torque_nm,
            r_dis: hold.discharge_resistance_ohm,
            r_chg: hold.charge_resistance_ohm,
        }
    }
}

/// Battery limits and powertrain torques (sampled, at an update): the pack's power limits and
/// resistances at its SOC and temperature and the torque split within them.
#[inline(always)]
fn sampled_torques(
    veh: &Vehicle,
    battery: &BatteryState,
    split_states: SplitStates<'_>,
    cmd: &Command,
    applied: f64,
    loads: (f64, f64),
    (voc, crank_power): (f64, f64),
) -> SampledTorques {
    let aux = veh.battery.params.aux_power_w;
    let (p_dis_lim, p_chg_lim) = veh
        .battery
        .power_limits_w(battery.soc, battery.temperature_k);
    let r_dis = veh
        .battery
        .resistance_ohm(battery.soc, false, battery.temperature_k);
    let r_chg = veh
        .battery
        .resistance_ohm(battery.soc, true, battery.temperature_k);
    let v_out_est = (voc - r_dis * veh.motor.params.max_current_a * 0.5).max(0.5 * voc);
    let motor_p_max = (p_dis_lim - aux - crank_power)
        .min(veh.motor.params.max_current_a * v_out_est)
        .max(0.0);
    let motor_p_charge = (p_chg_lim + aux + crank_power).max(0.0);
    let (engine_nm, motor_nm) = powertrain_torques(
        veh,
        split_states,
        SampledCommand {
            tsr: cmd.tsr,
            applied_nm: applied,
            regen_enabled: cmd.regen_enabled,
            mu: cmd.mu,
        },
        loads,
        motor_p_max,
        motor_p_charge,
    );
    SampledTorques {
        engine_nm,
        motor_nm,
        r_dis,
        r_chg,
    }
}

/// Gearbox and final drives: their loss torques and the powertrain's torque at each axle, N*m.
#[derive(Clone, Copy)]
struct DriveTorques {
    gearbox_loss: f64,
    final_drive_loss: (f64, f64),
    axle: (f64, f64),
}

/// The shaft's net torque through the gearbox, the transfer case (constraint `c`) and the
/// final drives to the axles.
#[inline(always)]
fn driveline_torques(
    veh: &Vehicle,
    gearbox: &GearboxState,
    wheels: &WheelState,
    c: (f64, f64),
    engine_torque: f64,
    motor_torque: f64,
) -> DriveTorques {
    let gear = gearbox.gear;
    let shaft = gearbox.shaft_speed_rad_s;
    let (wf, wr) = wheels.axle_speed_rad_s;
    let gb_loss = if gear > 0 {
        veh.gearbox.loss_torque_nm(gear, shaft)
    } else {
        0.0
    };
    let shaft_net = engine_torque + motor_torque - gb_loss;
    let fd_f = veh.final_drive.loss_torque_nm(wf);
    let fd_r = veh.final_drive.loss_torque_nm(wr);
    let pt_axle_f = if gear > 0 {
        c.0 * shaft_net - fd_f
    } else {
        -fd_f
    };
    let pt_axle_r = if gear > 0 {
        c.1 * shaft_net - fd_r
    } else {
        -fd_r
    };
    DriveTorques {
        gearbox_loss: gb_loss,
        final_drive_loss: (fd_f, fd_r),
        axle: (pt_axle_f, pt_axle_r),
    }
}

/// Friction brakes (EBD): front and rear brake torques, N*m, braking only.
#[inline(always)]
fn brake_torques(
    veh: &Vehicle,
    split_front: f64,
    applied: f64,
    traction: bool,
    drive: &DriveTorques,
    loads: (f64, f64),
) -> (f64, f64) {
    if traction {
        return (0.0, 0.0);
    }
    let r = veh.chassis.params.wheel_radius_m;
    let pt_now = drive.axle.0 + drive.axle.1;
    let (bf, br) = friction_brake_forces_n(
        applied / r,
        pt_now.min(0.0) / r * split_front,
        pt_now.min(0.0) / r * (1.0 - split_front),
        loads.0,
        loads.1,
    );
    (
        (-bf * r).min(veh.brakes.params.max_torque_per_axle_nm),
        (-br * r).min(veh.brakes.params.max_torque_per_axle_nm),
    )
}

/// Wheels, tyres and vehicle: the linearly implicit Euler step on (v, w_f, w_r), with the shaft
/// (constraint `c`, inertia `js`) on the axles, friction `mu` and axle loads `loads`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn wheels_and_tyres_step(
    veh: &Vehicle,
    motion: &Motion,
    wheels: &WheelState,
    (c, js): ((f64, f64), f64),
    (mu, loads): (f64, (f64, f64)),
    drive: &DriveTorques,
    brakes: (f64, f64),
    dt: f64,
) -> LinearisedStep {
    let r = veh.chassis.params.wheel_radius_m;
    let ja = veh.chassis.axle_inertia_kg_m2();
    let v = motion.speed_m_per_s;
    let (wf, wr) = wheels.axle_speed_rad_s;
    let (sf, dsf_dw, dsf_dv) = slip(veh, wf, v);
    let (sr, dsr_dw, dsr_dv) = slip(veh, wr, v);
    let (ratio_f, slope_f) = veh.tyre.table.force_ratio_and_slope(sf);
    let (ratio_r, slope_r) = veh.tyre.table.force_ratio_and_slope(sr);
    let (ff, kf) = (mu * loads.0 * ratio_f, mu * loads.0 * slope_f);
    let (fr, kr) = (mu * loads.1 * ratio_r, mu * loads.1 * slope_r);
    let m11 = ja + js * c.0 * c.0;
    let m12 = js * c.0 * c.1;
    let m22 = ja + js * c.1 * c.1;
    let inv_det = 1.0 / (m11 * m22 - m12 * m12);
    let inv = [
        [m22 * inv_det, -m12 * inv_det],
        [-m12 * inv_det, m11 * inv_det],
    ];
    let aero = veh.chassis.aero_force_n(v);
    let rolling = veh.chassis.rolling_force_n(v);
    let daero_dv =
        veh.chassis.params.air_density_kg_per_m3 * veh.chassis.params.drag_area_m2 * v.abs();
    let mass = veh.chassis.mass_kg;
    // brakes act against the rotation; at rest they hold (handled after the step)
    let q_f = drive.axle.0 - brakes.0 - ff * r;
    let q_r = drive.axle.1 - brakes.1 - fr * r;
    let f = [
        (ff + fr - aero - rolling) / mass,
        inv[0][0] * q_f + inv[0][1] * q_r,
        inv[1][0] * q_f + inv[1][1] * q_r,
    ];
    // Jacobian of the tyre and aero terms
    let dff = (kf * dsf_dv, kf * dsf_dw); // dF_f/dv, dF_f/dw_f
    let dfr = (kr * dsr_dv, kr * dsr_dw);
    let jv = [
        (dff.0 + dfr.0 - daero_dv) / mass,
        dff.1 / mass,
        dfr.1 / mass,
    ];
    let dq_f = [-r * dff.0, -r * dff.1, 0.0];
    let dq_r = [-r * dfr.0, 0.0, -r * dfr.1];
    let jf = [0, 1, 2].map(|k| inv[0][0] * dq_f[k] + inv[0][1] * dq_r[k]);
    let jr = [0, 1, 2].map(|k| inv[1][0] * dq_f[k] + inv[1][1] * dq_r[k]);
    let a = [
        [1.0 - dt * jv[0], -dt * jv[1], -dt * jv[2]],
        [-dt * jf[0], 1.0 - dt * jf[1], -dt * jf[2]],
        [-dt * jr[0], -dt * jr[1], 1.0 - dt * jr[2]],
    ];
    let dy = solve3(a, [dt * f[0], dt * f[1], dt * f[2]]);
    // effective (linearised) tyre forces the step used
    LinearisedStep {
        v_new_raw: v + dy[0],
        wf_new_raw: wf + dy[1],
        wr_new_raw: wr + dy[2],
        ff_eff: ff + dff.0 * dy[0] + dff.1 * dy[1],
        fr_eff: fr + dfr.0 * dy[0] + dfr.1 * dy[2],
        aero_eff: aero + daero_dv * dy[0],
        rolling,
    }
}

/// Mean speeds over a step: vehicle, axles and shaft.
#[derive(Clone, Copy)]
struct MidSpeeds {
    v: f64,
    wf: f64,
    wr: f64,
    shaft: f64,
}

impl MidSpeeds {
    /// The means of the speeds before the commit and the solve's new ones.
    #[inline(always)]
    fn of(
        motion: &Motion,
        wheels: &WheelState,
        gearbox: &GearboxState,
        m: &LinearisedStep,
        c: (f64, f64),
    ) -> Self {
        let (wf, wr) = wheels.axle_speed_rad_s;
        let wf_mid = 0.5 * (wf + m.wf_new_raw);
        let wr_mid = 0.5 * (wr + m.wr_new_raw);
        Self {
            v: 0.5 * (motion.speed_m_per_s + m.v_new_raw),
            wf: wf_mid,
            wr: wr_mid,
            shaft: if gearbox.gear > 0 {
                c.0 * wf_mid + c.1 * wr_mid
            } else {
                0.0
            },
        }
    }
}

/// What the road, the tyres, the brakes, the final drives and the gearbox booked over a step, J.
#[derive(Clone, Copy)]
struct RoadAndDrivelineEnergy {
    aero_j: f64,
    rolling_j: f64,
    tyre_slip_loss_j: f64,
    braking_energy_j: f64,
    final_drive_loss_j: f64,
    gearbox_loss_j: f64,
    brake_loss_j: f64,
}

/// The energy of the road, the tyres, the brakes, the final drives and the gearbox, from the
/// forces the solve used and the mean speeds.
#[inline(always)]
fn road_and_driveline_energy(
    veh: &Vehicle,
    m: &LinearisedStep,
    mid: &MidSpeeds,
    drive: &DriveTorques,
    brakes: (f64, f64),
    dt: f64,
) -> RoadAndDrivelineEnergy {
    let r = veh.chassis.params.wheel_radius_m;
    let (v_mid, wf_mid, wr_mid) = (mid.v, mid.wf, mid.wr);
    let (fd_f, fd_r) = drive.final_drive_loss;
    RoadAndDrivelineEnergy {
        aero_j: m.aero_eff * v_mid * dt,
        rolling_j: m.rolling * v_mid * dt,
        tyre_slip_loss_j: (m.ff_eff * (wf_mid * r - v_mid) + m.fr_eff * (wr_mid * r - v_mid)) * dt,
        braking_energy_j: (-(m.ff_eff + m.fr_eff) * v_mid).max(0.0) * dt,
        final_drive_loss_j: (fd_f * wf_mid + fd_r * wr_mid) * dt,
        gearbox_loss_j: drive.gearbox_loss * mid.shaft * dt,
        brake_loss_j: (brakes.0 * wf_mid + brakes.1 * wr_mid) * dt,
    }
}

/// The motor's and the battery's electrical terms of a step.
#[derive(Clone, Copy)]
struct Electrical {
    /// Motor loss (sampled), W.
    motor_loss: f64,
    /// Pack current, A, and the resistance it flowed through, ohm.
    current: f64,
    r_batt: f64,
    /// Open-circuit voltage at the start of the step, V.
    voc: f64,
    /// Power at the pack's terminals, W.
    terminal_power: f64,
    /// Heat the pack's resistance dissipated, W.
    battery_heat: f64,
}

/// What the motor, the battery and the auxiliaries booked over a step, J.
#[derive(Clone, Copy)]
struct ElectricalEnergy {
    motor_loss_j: f64,
    /// Electrical energy regenerated braking.
    regen_j: f64,
    battery_loss_j: f64,
    aux_j: f64,
}

/// Motor and battery: the motor's electrical power (its loss sampled at an update, else
/// `held_motor_loss_w`), the crank energy the engine is owed and the auxiliaries drawn from the
/// pack, the pack's current and SOC.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn motor_and_battery_step(
    veh: &Vehicle,
    gearbox: &GearboxState,
    engine: &mut EngineStatus,
    battery: &mut BatteryState,
    (update, held_motor_loss_w): (bool, f64),
    traction: bool,
    (motor_torque, shaft_mid): (f64, f64),
    (voc, crank_power): (f64, f64),
    (r_dis, r_chg): (f64, f64),
    dt: f64,
) -> (Electrical, ElectricalEnergy) {
    let aux = veh.battery.params.aux_power_w;
    let motor_loss = if gearbox.gear == 0 {
        0.0
    } else if update {
        veh.motor.loss_w(shaft_mid, motor_torque)
    } else {
        held_motor_loss_w
    };
    // as `Motor::electric_power_w`, with the loss sampled
    let motor_electric = if gearbox.gear > 0 {
        motor_torque * shaft_mid + motor_loss
    } else {
        0.0
    };
    let motor_loss_j = (motor_electric - motor_torque * shaft_mid) * dt;
    let regen_j = if motor_torque < 0.0 && !traction {
        -motor_electric.min(0.0) * dt
    } else {
        0.0
    };
    let crank_j = (crank_power * dt).min(engine.crank_energy_pending_j);
    engine.crank_energy_pending_j -= crank_j;
    let terminal_power = motor_electric + aux + crank_j / dt;
    let (current, r_batt, loss_j) =
        battery.deliver(&veh.battery, terminal_power, voc, (r_dis, r_chg), dt);
    (
        Electrical {
            motor_loss,
            current,
            r_batt,
            voc,
            terminal_power,
            battery_heat: loss_j / dt,
        },
        ElectricalEnergy {
            motor_loss_j,
            regen_j,
            battery_loss_j: loss_j,
            aux_j: aux * dt,
        },
    )
}

/// Commits the solve's speeds to the vehicle, the axles and the shaft: the brakes hold the car
/// and the axles at rest, the shaft (constraint `c`, inertia `js`) follows the axles in gear;
/// distance and time. Returns the energy the hold at rest takes out (the brakes' and the
/// road's), J.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn commit_mechanics(
    veh: &Vehicle,
    (motion, wheels, gearbox): (&mut Motion, &mut WheelState, &mut GearboxState),
    m: &LinearisedStep,
    (c, js): ((f64, f64), f64),
    brakes: (f64, f64),
    traction: bool,
    v_mid: f64,
    (dt, dt_s): (f64, f64),
) -> f64 {
    let ja = veh.chassis.axle_inertia_kg_m2();
    let v = motion.speed_m_per_s;
    let v_new = m.v_new_raw.max(0.0);
    let mut wf_new = m.wf_new_raw;
    let mut wr_new = m.wr_new_raw;
    let held = brakes.0 > 0.0 || brakes.1 > 0.0 || !traction;
    if held && wf_new < 0.0 {
        wf_new = 0.0;
    }
    if held && wr_new < 0.0 {
        wr_new = 0.0;
    }
    let clamped = v_new != m.v_new_raw || wf_new != m.wf_new_raw || wr_new != m.wr_new_raw;
    let in_gear = gearbox.gear > 0;
    let kinetic = |v: f64, wf: f64, wr: f64| {
        let sh = if in_gear { c.0 * wf + c.1 * wr } else { 0.0 };
        0.5 * veh.chassis.mass_kg * v * v + 0.5 * ja * (wf * wf + wr * wr) + 0.5 * js * sh * sh
    };
    let held_at_rest_j = if clamped {
        kinetic(m.v_new_raw, m.wf_new_raw, m.wr_new_raw) - kinetic(v_new, wf_new, wr_new)
    } else {
        0.0
    };
    motion.speed_m_per_s = v_new;
    wheels.axle_speed_rad_s = (wf_new, wr_new);
    gearbox.shaft_speed_rad_s = if in_gear {
        c.0 * wf_new + c.1 * wr_new
    } else {
        0.0
    };
    motion.accel_m_per_s2 = (v_new - v) / dt;
    motion.distance_m += v_mid.max(0.0) * dt;
    motion.time_s += dt_s;
    held_at_rest_j
}

/// Thermal states: the coolant's and the pack's temperatures and the motor's heat index (time
/// constants of minutes) advance at the sampled part's updates, over the time since the
/// previous one (`hold`), at the rates of this step: every internal step's time is counted once.
#[inline(always)]
fn thermal_step(
    veh: &Vehicle,
    (engine, battery, motor): (&mut EngineStatus, &mut BatteryState, &mut MotorState),
    hold: &PowertrainHold,
    update: bool,
    flows: &EngineFlows,
    battery_heat: f64,
    (shaft_mid, motor_torque): (f64, f64),
) {
    if !(update && hold.valid) {
        return;
    }
    let elapsed = hold.elapsed_s;
    engine.warm(
        &veh.engine,
        veh.battery.params.thermal.ambient_temperature_k,
        elapsed,
        flows.fuel_power_w,
        flows.brake_power_w.max(0.0),
    );
    battery.warm(&veh.battery, elapsed, battery_heat);
    motor.heat(&veh.motor, elapsed, shaft_mid, motor_torque);
}

/// What the sampled part holds until its next update.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn hold_update(
    hold: &mut PowertrainHold,
    update: bool,
    cmd: &Command,
    (demand, applied): (f64, f64),
    torques: &SampledTorques,
    engine: &EngineFlows,
    electrical: &Electrical,
    dt: f64,
) {
    if update {
        *hold = PowertrainHold {
            valid: true,
            elapsed_s: dt,
            tsr: cmd.tsr,
            tsf: cmd.tsf,
            regen_enabled: cmd.regen_enabled,
            torque_reduction: cmd.reduction,
            demand_nm: demand,
            applied_nm: applied,
            engine_torque_nm: torques.engine_nm,
            motor_torque_nm: torques.motor_nm,
            fuel_rate_g_per_s: engine.fuel_rate_g_per_s,
            motor_loss_w: electrical.motor_loss,
            discharge_resistance_ohm: torques.r_dis,
            charge_resistance_ohm: torques.r_chg,
        };
    } else {
        hold.elapsed_s += dt;
    }
}

/// The run's metrics: the mean slip above [`SLIP_METRIC_MIN_SPEED_M_PER_S`] (SPEC 9) and the
/// speed error, integrated over the internal steps.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Time over which the mean-slip metric has been accumulated (speed > 1 m/s), s.
    pub slip_time_s: f64,
    /// Integral of (|s_f| + |s_r|) / 2 over that time, s.
    pub slip_integral_s: f64,
    /// Integral of the squared speed error, m^2/s.
    pub speed_error_sq_integral: f64,
}

impl RunMetrics {
    /// Accumulates a step of `dt` that ended at speed `v`, axle speeds `(wf, wr)`, with the
    /// cycle's speed `v_ref`.
    #[inline(always)]
    fn accumulate(&mut self, veh: &Vehicle, v: f64, (wf, wr): (f64, f64), v_ref: f64, dt: f64) {
        if v > SLIP_METRIC_MIN_SPEED_M_PER_S {
            let (slip_f, slip_r) = (slip(veh, wf, v).0, slip(veh, wr, v).0);
            self.slip_time_s += dt;
            self.slip_integral_s += 0.5 * (slip_f.abs() + slip_r.abs()) * dt;
        }
        let err = v_ref - v;
        self.speed_error_sq_integral += err * err * dt;
    }
}

impl StepRecord {
    /// The plant's outputs after the step that gave this record, from the state it left.
    pub fn outputs(&self, veh: &Vehicle, s: &PlantState) -> PlantOutputs {
        let v_new = s.motion.speed_m_per_s;
        let (wf_new, wr_new) = s.wheels.axle_speed_rad_s;
        let (slip_f, slip_r) = (slip(veh, wf_new, v_new).0, slip(veh, wr_new, v_new).0);
        let traction = self.traction;
        let mode = if v_new < 0.05 && !traction {
            Mode::Standstill
        } else if traction {
            if s.engine.state == EngineState::Off {
                Mode::MotorOnly
            } else {
                Mode::from_tsr(self.tsr)
            }
        } else if self.motor_torque_nm < 0.0 {
            Mode::RegenerativeBraking
        } else {
            Mode::FrictionBraking
        };
        let e = &self.electrical;
        PlantOutputs {
            speed_m_per_s: v_new,
            reference_speed_m_per_s: self.v_ref,
            torque_demand_nm: self.demand_nm,
            torque_applied_nm: self.applied_nm,
            soc: s.battery.soc,
            wheel_speed_front_rad_s: wf_new,
            wheel_speed_rear_rad_s: wr_new,
            slip_front: slip_f,
            slip_rear: slip_r,
            rrsr: driveline::rear_rotational_speed_ratio(wf_new, wr_new),
            fuel_rate_g_per_s: self.fuel_rate_g_per_s
                + self.rev_match_fuel_j / veh.engine.params.fuel_lower_heating_value_j_per_kg * 1e3
                    / self.dt_s,
            fuel_mass_kg: s.engine.fuel_mass_kg,
            distance_m: s.motion.distance_m,
            engine_torque_nm: self.engine_torque_nm,
            engine_speed_rad_s: self.engine_speed_mid,
            motor_torque_nm: self.motor_torque_nm,
            motor_speed_rad_s: self.shaft_mid,
            gear: s.gearbox.gear,
            battery_current_a: e.current,
            battery_voltage_v: e.voc - e.current * e.r_batt,
            battery_power_w: e.terminal_power,
            battery_temperature_k: s.battery.temperature_k,
            coolant_temperature_k: s.engine.coolant_temperature_k,
            brake_torque_front_nm: self.brakes_nm.0,
            brake_torque_rear_nm: self.brakes_nm.1,
            split_front: s.transfer_case.split_front,
            heat_index: s.motor.heat_index,
            engine_on: s.engine.state != EngineState::Off,
            mode: mode as u8,
            accel_m_per_s2: s.motion.accel_m_per_s2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve3_solves() {
        let a = [[2.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]];
        let x = [1.0, -2.0, 0.5];
        let b = [0, 1, 2].map(|i| a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2]);
        let y = solve3(a, b);
        for i in 0..3 {
            assert!((y[i] - x[i]).abs() < 1e-12);
        }
        // a stiff step's system, as the tyres at low speed give it
        let a = [[1.0004, -0.02, -0.02], [-8.0, 41.0, 0.9], [-8.0, 0.9, 37.0]];
        let b = [0, 1, 2].map(|i| a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2]);
        let y = solve3(a, b);
        for i in 0..3 {
            assert!((y[i] - x[i]).abs() < 1e-12 * (1.0 + x[i].abs()), "{y:?}");
        }
    }

    #[test]
    fn plastic_constraint_conserves_momentum_and_loses_energy() {
        let (ja, js) = (2.0, 0.2);
        let axle = (30.0, 30.5);
        let c = (10.0, 5.0);
        let shaft_old = 300.0; // slower than the new constraint's 452.5
        let (w, sh) = impose_shaft_constraint(ja, js, axle, shaft_old, c);
        assert!((sh - (c.0 * w.0 + c.1 * w.1)).abs() < 1e-9);
        let ke = |w: (f64, f64), s: f64| 0.5 * ja * (w.0 * w.0 + w.1 * w.1) + 0.5 * js * s * s;
        assert!(ke(w, sh) <= ke(axle, shaft_old) + 1e-9);
        // angular momentum about the shaft direction: J_s w_s + sum J_a w_i / c_i weighting
        let before = js * shaft_old + ja * (axle.0 * c.0 + axle.1 * c.1) / (c.0 * c.0 + c.1 * c.1);
        let after = js * sh + ja * (w.0 * c.0 + w.1 * c.1) / (c.0 * c.0 + c.1 * c.1);
        assert!((before - after).abs() < 1e-9);
    }
}
