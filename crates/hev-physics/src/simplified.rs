//! The quasi-static model of the dynamic programming (SPEC 4, thesis 2.2), Ts = 1 s.
//!
//! States: SOC (x1) and RRSR (x2, the rear rotational speed ratio of eq. 2.15). Inputs: TSR (the
//! engine's share of the wheel torque, [0, 2]; > 1 charges the battery) and TSF (the front
//! axle's share, [0, 1]). Exogenous per step, from the cycle: interval-mean speed, acceleration,
//! gear and road friction.
//!
//! A step is built from three parts, so the DP can precompute what does not depend on the state:
//! - [`wheel_side`]: for a realised front share K, the axle loads with weight transfer, the
//!   split of powertrain and brake forces, the per-axle slip from the inverted Magic Formula,
//!   the axle and shaft speeds (slip makes the wheels turn faster in traction, so slip costs
//!   energy: wheel power = F_x v (1 + s)) and the shaft torque;
//! - [`powertrain_side`]: for a TSR, the engine and motor torques, fuel rate and electric power;
//! - [`battery_side`]: for a SOC, the battery current and the next SOC.
//!
//! RRSR is a state because the transfer-case clutch answers a TSF command with a first-order
//! response (`transfer_case.response_time_s`): the split K_k in effect at the start of step k is
//! the one that produces RRSR_k at step k's operating point (in traction, where RRSR depends on
//! K; in braking and at rest the friction brakes' distribution sets the axle forces and the
//! split is taken as commanded); over the step the split moves towards TSF_k (its mean over the
//! step drives the step's forces), and RRSR_{k+1} is the ratio the split at the end of the step
//! produces at step k+1's operating point.

use crate::battery;
use crate::brakes::friction_brake_forces_n;
use crate::cycle::Cycle;
use crate::driveline;
use crate::maps::solve_monotone;
use crate::mode::Mode;
use crate::vehicle::Vehicle;

/// Range of the TSR input.
pub const TSR_RANGE: (f64, f64) = (0.0, 2.0);
/// Range of the TSF input.
pub const TSF_RANGE: (f64, f64) = (0.0, 1.0);
/// Interval-mean speed below which the vehicle is at rest (the dpm convention), m/s.
pub const STANDSTILL_SPEED_M_PER_S: f64 = 1e-3;

/// Exogenous data of one step, from the drive cycle.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Exogenous {
    /// Interval-mean vehicle speed, m/s.
    pub speed_m_per_s: f64,
    /// Interval acceleration, m/s^2.
    pub accel_m_per_s2: f64,
    /// Gear (0 = neutral at rest).
    pub gear: u8,
    /// Road friction coefficient.
    pub mu: f64,
}

/// The DP inputs of one step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SplitInput {
    /// Torque split ratio: engine torque at the wheels / total torque at the wheels (thesis 3.29).
    pub tsr: f64,
    /// Torque split factor: front axle torque / total axle torque (thesis 3.38).
    pub tsf: f64,
}

/// The DP states.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimplifiedState {
    /// State of charge.
    pub soc: f64,
    /// Rear rotational speed ratio (thesis eq. 2.15); 0.5 = no slip difference.
    pub rrsr: f64,
}

/// Why a state-input pair cannot be realised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Infeasibility {
    /// TSR or TSF outside its range, or not finite.
    InputRange,
    /// `|a| > mu g` (thesis eq. 2.7).
    Acceleration,
    /// An axle's force exceeds the tyre's peak (beyond the Magic Formula's maximum).
    Adhesion,
    /// Engine torque above the full-load curve.
    EngineTorque,
    /// Engine or motor speed above its maximum.
    Overspeed,
    /// Motor torque above its mechanical limit.
    MotorTorque,
    /// Battery power outside its limits (or above `Voc^2 / 4R`).
    BatteryPower,
    /// Battery or motor current above its limit.
    Current,
}

/// The wheel side of a step at a realised front share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelSide {
    /// `None` when feasible.
    pub infeasible: Option<Infeasibility>,
    /// Whether the powertrain drives (true) or brakes (false).
    pub traction: bool,
    /// Vehicle at rest (gear 0, no forces).
    pub standstill: bool,
    /// Realised front share used.
    pub split_front: f64,
    /// Sum of tyre forces, N.
    pub tyre_force_n: f64,
    /// Axle normal loads, N.
    pub load_n: (f64, f64),
    /// Tyre forces (powertrain + brakes), N.
    pub force_n: (f64, f64),
    /// Friction brake forces (<= 0), N.
    pub brake_force_n: (f64, f64),
    /// Longitudinal slips.
    pub slip: (f64, f64),
    /// RRSR at this split.
    pub rrsr: f64,
    /// Axle speeds, rad/s.
    pub axle_speed_rad_s: (f64, f64),
    /// Engine/motor shaft speed, rad/s.
    pub shaft_speed_rad_s: f64,
    /// Shaft speed without slip (from the vehicle speed), rad/s: the speed the braking
    /// capacity and the engine's coupling decision are based on.
    pub reference_shaft_speed_rad_s: f64,
    /// Shaft acceleration, rad/s^2.
    pub shaft_accel_rad_s2: f64,
    /// Torque the powertrain delivers into the gearbox input, after its own inertia, N*m.
    pub shaft_torque_nm: f64,
    /// Total powertrain torque at the axles, N*m.
    pub powertrain_axle_torque_nm: f64,
}

impl WheelSide {
    /// Mean absolute slip of the two axles (SPEC 9 definition, as a fraction).
    pub fn mean_abs_slip(&self) -> f64 {
        0.5 * (self.slip.0.abs() + self.slip.1.abs())
    }
}

/// Total axle torque the step needs, N*m: tyre forces plus the axles' own inertia.
fn axle_torque_need_nm(veh: &Vehicle, exo: &Exogenous) -> f64 {
    let r = veh.chassis.params.wheel_radius_m;
    veh.chassis
        .tyre_force_demand_n(exo.speed_m_per_s, exo.accel_m_per_s2)
        * r
        + 2.0 * veh.chassis.axle_inertia_kg_m2() * exo.accel_m_per_s2 / r
}

/// No-slip shaft speed and the shaft acceleration of a step, rad/s and rad/s^2.
pub fn shaft_kinematics(veh: &Vehicle, exo: &Exogenous) -> (f64, f64) {
    let k = veh.overall_ratio(exo.gear) / veh.chassis.params.wheel_radius_m;
    (k * exo.speed_m_per_s, k * exo.accel_m_per_s2)
}

/// Whether the step is a traction step: engine and motor must deliver positive torque.
/// Independent of the split and TSR.
pub fn is_traction(veh: &Vehicle, exo: &Exogenous) -> bool {
    if exo.gear == 0 || exo.speed_m_per_s < STANDSTILL_SPEED_M_PER_S {
        return false;
    }
    let (ws, dws) = shaft_kinematics(veh, exo);
    let wa = exo.speed_m_per_s / veh.chassis.params.wheel_radius_m;
    let need = axle_torque_need_nm(veh, exo);
    // Traction when engine and motor must deliver torque: the need exceeds the driveline's drag
    // even after the shaft's own inertia (without the engine's) has given what it releases.
    let shaft = veh.shaft_torque_for_axles_nm(exo.gear, need, ws, (wa, wa));
    need >= axle_torque_from_shaft_total(veh, exo.gear, 0.0, ws, wa)
        && shaft + veh.shaft_inertia_kg_m2(false) * dws > 0.0
}

fn axle_torque_from_shaft_total(
    veh: &Vehicle,
    gear: u8,
    shaft_torque_nm: f64,
    shaft_speed: f64,
    axle_speed: f64,
) -> f64 {
    let (f, r) = veh.axle_torques_from_shaft_nm(
        gear,
        0.5,
        shaft_torque_nm,
        shaft_speed,
        (axle_speed, axle_speed),
    );
    f + r
}

/// The wheel side of a step at realised front share `split_front`. `min_shaft_torque_nm`
/// is the most negative torque the powertrain can put into the gearbox when braking (motor
/// generating limit, engine drag when coupled, shaft inertia); it is not used in traction.
pub fn wheel_side(
    veh: &Vehicle,
    exo: &Exogenous,
    split_front: f64,
    min_shaft_torque_nm: f64,
) -> WheelSide {
    let c = &veh.chassis.params;
    let r = c.wheel_radius_m;
    let v = exo.speed_m_per_s;
    let (load_f, load_r) = veh.chassis.axle_loads_n(exo.accel_m_per_s2);
    let mut out = WheelSide {
        infeasible: None,
        traction: false,
        standstill: false,
        split_front,
        tyre_force_n: 0.0,
        load_n: (load_f, load_r),
        force_n: (0.0, 0.0),
        brake_force_n: (0.0, 0.0),
        slip: (0.0, 0.0),
        rrsr: 0.5,
        axle_speed_rad_s: (v / r, v / r),
        shaft_speed_rad_s: 0.0,
        reference_shaft_speed_rad_s: 0.0,
        shaft_accel_rad_s2: 0.0,
        shaft_torque_nm: 0.0,
        powertrain_axle_torque_nm: 0.0,
    };
    if exo.gear == 0 || v < STANDSTILL_SPEED_M_PER_S {
        out.standstill = true;
        out.load_n = veh.chassis.axle_loads_n(0.0);
        out.axle_speed_rad_s = (0.0, 0.0);
        return out;
    }
    if !veh
        .chassis
        .acceleration_within_adhesion(exo.accel_m_per_s2, exo.mu)
    {
        out.infeasible = Some(Infeasibility::Acceleration);
    }
    if load_f <= 0.0 || load_r <= 0.0 {
        out.infeasible = Some(Infeasibility::Adhesion);
        return out;
    }
    let (ws0, dws) = shaft_kinematics(veh, exo);
    let wa0 = v / r;
    let inertia_torque_axle = veh.chassis.axle_inertia_kg_m2() * exo.accel_m_per_s2 / r;
    let need = axle_torque_need_nm(veh, exo);
    let drag = axle_torque_from_shaft_total(veh, exo.gear, 0.0, ws0, wa0);
    out.tyre_force_n = veh.chassis.tyre_force_demand_n(v, exo.accel_m_per_s2);
    out.shaft_accel_rad_s2 = dws;
    out.reference_shaft_speed_rad_s = ws0;
    let shaft_torque;
    if need >= drag {
        out.traction = true;
        shaft_torque = veh.shaft_torque_for_axles_nm(exo.gear, need, ws0, (wa0, wa0));
    } else {
        // Braking: the powertrain brakes as much as its capacity and the regeneration adhesion
        // margin of each axle allow; friction brakes take the rest. The capacity includes the
        // torque the decelerating shaft inertia releases, which may even drive the axles (the
        // brakes then absorb it).
        let lambda = veh.tyre.params.regen_adhesion_fraction * exo.mu;
        let cap_f = if split_front > 1e-12 {
            lambda * load_f * r / split_front
        } else {
            f64::INFINITY
        };
        let cap_r = if split_front < 1.0 - 1e-12 {
            lambda * load_r * r / (1.0 - split_front)
        } else {
            f64::INFINITY
        };
        let adhesion_limit = cap_f.min(cap_r);
        let capacity = axle_torque_from_shaft_total(veh, exo.gear, min_shaft_torque_nm, ws0, wa0);
        let pt_total = need.max(capacity).max(-adhesion_limit);
        shaft_torque = veh.shaft_torque_for_axles_nm(exo.gear, pt_total, ws0, (wa0, wa0));
    }
    let (tf, tr) =
        veh.axle_torques_from_shaft_nm(exo.gear, split_front, shaft_torque, ws0, (wa0, wa0));
    out.shaft_torque_nm = shaft_torque;
    out.powertrain_axle_torque_nm = tf + tr;
    let pt_force_f = (tf - inertia_torque_axle) / r;
    let pt_force_r = (tr - inertia_torque_axle) / r;
    let (bf, br) = if out.traction {
        (0.0, 0.0)
    } else {
        friction_brake_forces_n(out.tyre_force_n, pt_force_f, pt_force_r, load_f, load_r)
    };
    out.brake_force_n = (bf, br);
    out.force_n = (pt_force_f + bf, pt_force_r + br);
    let slip_f = veh
        .tyre
        .curve
        .slip_for_ratio(out.force_n.0 / (exo.mu * load_f));
    let slip_r = veh
        .tyre
        .curve
        .slip_for_ratio(out.force_n.1 / (exo.mu * load_r));
    let (Some(sf), Some(sr)) = (slip_f, slip_r) else {
        out.infeasible = Some(Infeasibility::Adhesion);
        return out;
    };
    out.slip = (sf, sr);
    out.rrsr = driveline::rrsr_from_slips(sf, sr);
    out.axle_speed_rad_s = (wa0 * (1.0 + sf), wa0 * (1.0 + sr));
    out.shaft_speed_rad_s = veh.overall_ratio(exo.gear)
        * driveline::transfer_case_speed_rad_s(
            split_front,
            out.axle_speed_rad_s.0,
            out.axle_speed_rad_s.1,
        );
    out
}

/// The powertrain side of a step: engine and motor operating points for a TSR.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowertrainSide {
    /// `None` when feasible.
    pub infeasible: Option<Infeasibility>,
    /// Engine runs (burns fuel at least at idle).
    pub engine_on: bool,
    /// Engine speed, rad/s (0 when off).
    pub engine_speed_rad_s: f64,
    /// Engine brake torque on the shaft, N*m (negative: drag with fuel cut).
    pub engine_torque_nm: f64,
    /// Motor torque, N*m (negative: generating).
    pub motor_torque_nm: f64,
    /// Motor speed (the shaft speed), rad/s.
    pub motor_speed_rad_s: f64,
    /// Hot-engine fuel rate, g/s.
    pub fuel_rate_g_per_s: f64,
    /// Motor electric power at the DC terminals, W.
    pub motor_electric_power_w: f64,
    /// Battery terminal power (motor + auxiliaries), W.
    pub battery_power_w: f64,
    /// Operating mode.
    pub mode: Mode,
}

/// Most negative shaft torque, N*m, into the gearbox when braking with this TSR: the motor's
/// generating limit (mechanical, and electrical at the battery's charge limit) plus the engine's
/// drag when it stays coupled with fuel cut (TSR > 0 above the cut-off speed), plus the energy
/// the decelerating shaft inertia releases.
pub fn braking_min_shaft_torque_nm(
    veh: &Vehicle,
    exo: &Exogenous,
    tsr: f64,
    regen_enabled: bool,
    charge_power_max_w: f64,
) -> f64 {
    let (ws, dws) = shaft_kinematics(veh, exo);
    let engine_coupled = tsr > 0.0 && veh.engine.fuel_cut_possible(ws);
    let generating = if regen_enabled {
        let t_mech = veh
            .motor
            .mechanical_torque_limit_nm(ws, veh.motor.params.simplified_heat_index);
        let aux = veh.battery.params.aux_power_w;
        veh.motor
            .generating_torque_limit_nm(ws, charge_power_max_w + aux, t_mech)
    } else {
        0.0
    };
    let drag = if engine_coupled {
        veh.engine.drag_torque_nm(ws)
    } else {
        0.0
    };
    -generating - drag - veh.shaft_inertia_kg_m2(engine_coupled) * dws
}

/// The powertrain side of a step for wheel side `ws` and a TSR (the simplified model's motor runs
/// at the fixed heat index `motor.simplified_heat_index`).
pub fn powertrain_side(veh: &Vehicle, ws: &WheelSide, tsr: f64) -> PowertrainSide {
    let aux = veh.battery.params.aux_power_w;
    let mut out = PowertrainSide {
        infeasible: None,
        engine_on: tsr > 0.0,
        engine_speed_rad_s: 0.0,
        engine_torque_nm: 0.0,
        motor_torque_nm: 0.0,
        motor_speed_rad_s: ws.shaft_speed_rad_s,
        fuel_rate_g_per_s: 0.0,
        motor_electric_power_w: 0.0,
        battery_power_w: aux,
        mode: Mode::Standstill,
    };
    if ws.standstill {
        if out.engine_on {
            out.engine_speed_rad_s = veh.engine.params.idle_speed_rad_s;
            out.fuel_rate_g_per_s = veh.engine.idle_fuel_rate_g_per_s();
        }
        return out;
    }
    let shaft = ws.shaft_speed_rad_s;
    let idle = veh.engine.params.idle_speed_rad_s;
    if ws.traction {
        let clutch_closed = out.engine_on && shaft >= idle;
        let total =
            ws.shaft_torque_nm + veh.shaft_inertia_kg_m2(clutch_closed) * ws.shaft_accel_rad_s2;
        // When the shaft's own inertia more than covers the need (a gentle deceleration that
        // still counts as traction), a running engine takes the surplus down to its drag with
        // fuel cut, as a conventional car's engine braking does; the motor takes the rest.
        let engine_torque = if total >= 0.0 {
            tsr * total
        } else if clutch_closed {
            total.max(-veh.engine.drag_torque_nm(shaft))
        } else {
            0.0
        };
        out.engine_torque_nm = engine_torque;
        out.motor_torque_nm = total - engine_torque;
        out.mode = Mode::from_tsr(tsr);
        if out.engine_on {
            out.engine_speed_rad_s = veh.engine.running_speed_rad_s(shaft);
            out.fuel_rate_g_per_s = veh
                .engine
                .coupled_fuel_rate_g_per_s(out.engine_speed_rad_s, engine_torque);
            if engine_torque > veh.engine.max_torque_nm(out.engine_speed_rad_s) + 1e-9 {
                out.infeasible = Some(Infeasibility::EngineTorque);
            }
            if shaft > veh.engine.params.max_speed_rad_s {
                out.infeasible = Some(Infeasibility::Overspeed);
            }
        }
    } else {
        let coupled = out.engine_on && veh.engine.fuel_cut_possible(ws.reference_shaft_speed_rad_s);
        let total = ws.shaft_torque_nm + veh.shaft_inertia_kg_m2(coupled) * ws.shaft_accel_rad_s2;
        if coupled {
            // The coupled engine brakes with its drag (fuel cut); where the step needs less
            // braking than that, it is throttled open to brake less and burns some fuel. The
            // drag is taken at the reference speed, as the braking capacity assumed.
            let drag = veh.engine.drag_torque_nm(ws.reference_shaft_speed_rad_s);
            out.engine_speed_rad_s = shaft;
            out.engine_torque_nm = total.max(-drag);
            out.fuel_rate_g_per_s = veh
                .engine
                .coupled_fuel_rate_g_per_s(ws.reference_shaft_speed_rad_s, out.engine_torque_nm);
        } else if out.engine_on {
            out.engine_speed_rad_s = idle;
            out.fuel_rate_g_per_s = veh.engine.idle_fuel_rate_g_per_s();
        }
        out.motor_torque_nm = total - out.engine_torque_nm;
        out.mode = if out.motor_torque_nm < -1e-9 {
            Mode::RegenerativeBraking
        } else {
            Mode::FrictionBraking
        };
    }
    if shaft > veh.motor.params.max_speed_rad_s {
        out.infeasible = Some(Infeasibility::Overspeed);
    }
    let t_mech = veh
        .motor
        .mechanical_torque_limit_nm(shaft, veh.motor.params.simplified_heat_index);
    if out.motor_torque_nm.abs() > t_mech + 1e-9 {
        out.infeasible.get_or_insert(Infeasibility::MotorTorque);
    }
    out.motor_electric_power_w = veh.motor.electric_power_w(shaft, out.motor_torque_nm);
    out.battery_power_w = out.motor_electric_power_w + aux;
    if out.battery_power_w > veh.battery.discharge_power_max_w
        || out.battery_power_w < -veh.battery.params.charge_power_max_w
    {
        out.infeasible.get_or_insert(Infeasibility::BatteryPower);
    }
    out
}

/// The battery side of a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatterySide {
    /// `None` when feasible.
    pub infeasible: Option<Infeasibility>,
    /// Terminal current, A (positive discharging).
    pub current_a: f64,
    /// Terminal voltage, V.
    pub voltage_v: f64,
    /// SOC at the end of the step.
    pub soc_next: f64,
}

/// Battery current and next SOC for terminal power `battery_power_w` at `soc` (pack at 25 degC).
#[inline]
pub fn battery_side(
    veh: &Vehicle,
    soc: f64,
    battery_power_w: f64,
    motor_electric_power_w: f64,
    dt_s: f64,
) -> BatterySide {
    let b = &veh.battery.params;
    let voc = veh.battery.open_circuit_voltage_v(soc);
    let r = veh
        .battery
        .resistance_ohm(soc, battery_power_w < 0.0, battery::RESISTANCE_REFERENCE_K);
    let Some(i) = battery::current_for_power_a(voc, r, battery_power_w) else {
        return BatterySide {
            infeasible: Some(Infeasibility::BatteryPower),
            current_a: f64::NAN,
            voltage_v: f64::NAN,
            soc_next: soc,
        };
    };
    let voltage = voc - i * r;
    let mut infeasible = None;
    if i > b.discharge_current_max_a || -i > b.charge_current_max_a {
        infeasible = Some(Infeasibility::Current);
    }
    // Motor DC current limit (eq. 2.26: P_max,mot = i_max V_out).
    if motor_electric_power_w.abs() > veh.motor.params.max_current_a * voltage {
        infeasible = Some(Infeasibility::Current);
    }
    BatterySide {
        infeasible,
        current_a: i,
        voltage_v: voltage,
        soc_next: veh.battery.soc_after(soc, i, dt_s),
    }
}

/// RRSR that realised split `split_front` produces at the operating point `exo` (traction steps;
/// 0.5 otherwise). A split outside the adhesion-feasible range is clamped into it.
pub fn rrsr_at_split(veh: &Vehicle, exo: &Exogenous, split_front: f64) -> f64 {
    if !is_traction(veh, exo) {
        return 0.5;
    }
    let (lo, hi) = feasible_split_range(veh, exo);
    if lo > hi {
        return 0.5;
    }
    wheel_side(veh, exo, split_front.clamp(lo, hi), 0.0).rrsr
}

/// Range of front shares whose axle forces stay below the tyre peak on a traction step
/// (empty, `lo > hi`, when none does).
pub fn feasible_split_range(veh: &Vehicle, exo: &Exogenous) -> (f64, f64) {
    let ok = |k: f64| {
        wheel_side(veh, exo, k, 0.0)
            .infeasible
            .is_none_or(|r| r == Infeasibility::Acceleration)
    };
    // Feasible splits form one interval: front force rises and rear force falls with K.
    let n = 64;
    let first = (0..=n).map(|i| i as f64 / n as f64).find(|&k| ok(k));
    let Some(first) = first else {
        return (1.0, 0.0);
    };
    let last = (0..=n)
        .rev()
        .map(|i| i as f64 / n as f64)
        .find(|&k| ok(k))
        .unwrap_or(first);
    let refine = |inside: f64, outside: f64| {
        let (mut a, mut b) = (inside, outside);
        for _ in 0..40 {
            let m = 0.5 * (a + b);
            if ok(m) { a = m } else { b = m }
        }
        a
    };
    let lo = if first > 0.0 {
        refine(first, first - 1.0 / n as f64)
    } else {
        0.0
    };
    let hi = if last < 1.0 {
        refine(last, last + 1.0 / n as f64)
    } else {
        1.0
    };
    (lo, hi)
}

/// The realised split at the start of step `exo` recovered from the state `rrsr` (the inverse
/// of [`rrsr_at_split`]); on steps where RRSR does not depend on the split (braking, rest, tiny
/// torque) the commanded `tsf` is returned.
pub fn split_for_rrsr(veh: &Vehicle, exo: &Exogenous, rrsr: f64, tsf: f64) -> f64 {
    if !is_traction(veh, exo) {
        return tsf;
    }
    let (lo, hi) = feasible_split_range(veh, exo);
    if lo > hi {
        return tsf;
    }
    let at = |k: f64| wheel_side(veh, exo, k, 0.0).rrsr;
    if (at(lo) - at(hi)).abs() < 1e-9 {
        return tsf;
    }
    solve_monotone(at, rrsr, lo, hi, 1e-12)
}

/// Everything one step of the simplified model produces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimplifiedOutput {
    /// `None` when the state-input pair is feasible.
    pub infeasible: Option<Infeasibility>,
    /// State at the end of the step.
    pub next: SimplifiedState,
    /// Fuel burnt over the step, g (the EM cost, thesis eq. 3.28).
    pub fuel_g: f64,
    /// Mean absolute slip of the two axles over the step (the VSC cost, SPEC 9 definition).
    pub mean_abs_slip: f64,
    /// Wheel torque demand of the step (tyre forces and axle inertia), N*m: the controller's
    /// "torque demand".
    pub torque_demand_nm: f64,
    /// Realised split at the start of the step and its mean over the step.
    pub split_start: f64,
    /// Mean realised split over the step.
    pub split_mean: f64,
    /// Wheel side at the mean split.
    pub wheel: WheelSide,
    /// Powertrain side.
    pub powertrain: PowertrainSide,
    /// Battery side.
    pub battery: BatterySide,
}

/// One step of the simplified model (SPEC 4): state (SOC, RRSR), input (TSR, TSF), exogenous data
/// of this step and of the next (for the RRSR the end-of-step split produces there; pass `exo`
/// again on the last step), step length `dt_s`.
pub fn simplified_step(
    veh: &Vehicle,
    state: &SimplifiedState,
    input: &SplitInput,
    exo: &Exogenous,
    exo_next: &Exogenous,
    dt_s: f64,
) -> SimplifiedOutput {
    simplified_step_with_regen(veh, state, input, (exo, exo_next), dt_s, true)
}

/// [`simplified_step`] of a vehicle that may (`regen_enabled`) or may not regenerate: without,
/// the motor does not brake and the friction brakes (and a coupled engine's drag) take it all,
/// as in the non-hybrid vehicle of the VSC-only problem. `road` is the exogenous data of this
/// step and of the next.
pub fn simplified_step_with_regen(
    veh: &Vehicle,
    state: &SimplifiedState,
    input: &SplitInput,
    (exo, exo_next): (&Exogenous, &Exogenous),
    dt_s: f64,
    regen_enabled: bool,
) -> SimplifiedOutput {
    let tsr_ok = input.tsr.is_finite() && (TSR_RANGE.0..=TSR_RANGE.1).contains(&input.tsr);
    let tsf_ok = input.tsf.is_finite() && (TSF_RANGE.0..=TSF_RANGE.1).contains(&input.tsf);
    let tsf = input.tsf.clamp(TSF_RANGE.0, TSF_RANGE.1);
    let tsr = input.tsr.clamp(TSR_RANGE.0, TSR_RANGE.1);
    let split_start = split_for_rrsr(veh, exo, state.rrsr, tsf);
    let (split_end, split_mean) = veh.transfer_case.clutch_response(split_start, tsf, dt_s);
    let min_shaft = braking_min_shaft_torque_nm(
        veh,
        exo,
        tsr,
        regen_enabled,
        veh.battery.params.charge_power_max_w,
    );
    let wheel = wheel_side(veh, exo, split_mean, min_shaft);
    let powertrain = powertrain_side(veh, &wheel, tsr);
    let battery = battery_side(
        veh,
        state.soc,
        powertrain.battery_power_w,
        powertrain.motor_electric_power_w,
        dt_s,
    );
    let infeasible = if !(tsr_ok && tsf_ok) {
        Some(Infeasibility::InputRange)
    } else {
        wheel
            .infeasible
            .or(powertrain.infeasible)
            .or(battery.infeasible)
    };
    let r = veh.chassis.params.wheel_radius_m;
    SimplifiedOutput {
        infeasible,
        next: SimplifiedState {
            soc: battery.soc_next,
            rrsr: rrsr_at_split(veh, exo_next, split_end),
        },
        fuel_g: powertrain.fuel_rate_g_per_s * dt_s,
        mean_abs_slip: wheel.mean_abs_slip(),
        torque_demand_nm: wheel.tyre_force_n * r
            + 2.0 * veh.chassis.axle_inertia_kg_m2() * exo.accel_m_per_s2 / r,
        split_start,
        split_mean,
        wheel,
        powertrain,
        battery,
    }
}

/// Exogenous data of every step of a cycle sampled at `dt_s` (the dpm convention): interval-mean
/// speed `(s_k + s_k+1) / 2`, acceleration `(s_k+1 - s_k) / dt`, the gear from the shift schedule
/// run along the cycle, and the road friction (the cycle's `mu` column averaged over the
/// interval, else `default_mu`).
pub fn exogenous_from_cycle(
    veh: &Vehicle,
    cycle: &Cycle,
    dt_s: f64,
    default_mu: f64,
) -> Result<Vec<Exogenous>, crate::cycle::CycleError> {
    let c = cycle.resample(dt_s)?;
    let n = c.speed_mps.len();
    let mut out = Vec::with_capacity(n.saturating_sub(1));
    let mut gear = 0u8;
    for k in 0..n.saturating_sub(1) {
        let v = 0.5 * (c.speed_mps[k] + c.speed_mps[k + 1]);
        let a = (c.speed_mps[k + 1] - c.speed_mps[k]) / dt_s;
        let mu = match &c.mu {
            Some(m) => 0.5 * (m[k] + m[k + 1]),
            None => default_mu,
        };
        let mut exo = Exogenous {
            speed_m_per_s: v,
            accel_m_per_s2: a,
            gear,
            mu,
        };
        exo.gear = if v < STANDSTILL_SPEED_M_PER_S {
            0
        } else {
            veh.next_gear(gear, v, axle_torque_need_nm(veh, &exo).max(1e-9))
        };
        gear = exo.gear;
        out.push(exo);
    }
    Ok(out)
}
