//! The strategies and their common state.

use serde::{Deserialize, Serialize};

use crate::tables::ControllerTables;

/// Operating-mode codes of the `mode` output (the powertrain modes of thesis Table 3.1, plus rest
/// and braking).
pub mod modes {
    /// At rest, engine off.
    pub const STANDSTILL: i32 = 0;
    /// TSR = 0: electric motor only.
    pub const MOTOR_ONLY: i32 = 1;
    /// 0 < TSR < 1: torque assist.
    pub const TORQUE_ASSIST: i32 = 2;
    /// TSR = 1: engine only.
    pub const ENGINE_ONLY: i32 = 3;
    /// TSR > 1: the engine also charges the battery.
    pub const CHARGING: i32 = 4;
    /// Braking with regeneration.
    pub const REGENERATIVE_BRAKING: i32 = 5;
    /// Braking with friction brakes only (thesis Table 4.1 "mechanical braking").
    pub const MECHANICAL_BRAKING: i32 = 6;
}

/// Which controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(i32)]
pub enum Strategy {
    /// Rule-based charge-sustaining controller.
    Baseline = 0,
    /// Energy management only (thesis Table 4.1).
    EmOnly = 1,
    /// Vehicle stability control only.
    VscOnly = 2,
    /// Concurrent EM and VSC (thesis 4.3).
    Concurrent = 3,
    /// The stochastic-DP policy (thesis 5.2.2).
    Sdp = 4,
}

impl TryFrom<i32> for Strategy {
    type Error = ParamsError;
    fn try_from(v: i32) -> Result<Self, ParamsError> {
        match v {
            0 => Ok(Self::Baseline),
            1 => Ok(Self::EmOnly),
            2 => Ok(Self::VscOnly),
            3 => Ok(Self::Concurrent),
            4 => Ok(Self::Sdp),
            _ => Err(ParamsError(format!(
                "strategy {v}: must be 0 (baseline), 1 (EM only), 2 (VSC only), 3 (concurrent) or 4 (stochastic DP)"
            ))),
        }
    }
}

impl Strategy {
    fn uses_em_rules(self) -> bool {
        matches!(self, Self::EmOnly | Self::Concurrent)
    }
    fn uses_vsc(self) -> bool {
        matches!(self, Self::VscOnly | Self::Concurrent)
    }
}

/// A parameter outside its range, naming it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ParamsError(pub String);

/// Tunable parameters of the controller (names as the FMU's parameters).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerParams {
    /// The strategy.
    pub strategy: Strategy,
    /// EM-only threshold on |SOC - SOC_desired| (thesis Table 4.2: 0.15).
    pub soc_diff_cr: f64,
    /// Concurrent threshold while the slip is above `slip_cr` (thesis Table 4.2: 0.15).
    pub soc_diff_cr1: f64,
    /// Concurrent threshold while the slip is at or below `slip_cr` (thesis Table 4.2: 0.13).
    pub soc_diff_cr2: f64,
    /// Critical wheel slip (thesis Table 4.2: 0.03).
    pub slip_cr: f64,
    /// Period of the energy-management task, s (slower than the stability controller).
    pub em_period_s: f64,
    /// VSC proportional gain: TSF shift per unit slip error.
    pub vsc_kp: f64,
    /// VSC integral gain: TSF shift per unit slip error and second.
    pub vsc_ki: f64,
    /// Largest TSF shift away from the static split the VSC commands.
    pub vsc_max_shift: f64,
    /// Traction torque reduction per unit slip above `slip_cr`.
    pub torque_reduction_gain: f64,
    /// Largest traction torque reduction, share of the demand.
    pub torque_reduction_max: f64,
    /// Front share when no stability control acts (the static axle load share).
    pub static_tsf: f64,
    /// SOC the baseline sustains.
    pub soc_target: f64,
    /// Lowest SOC the baseline lets the battery discharge to.
    pub soc_min: f64,
    /// SOC above which regeneration stops.
    pub regen_soc_max: f64,
    /// Wheel power below which the engine may stop (electric drive), W.
    pub engine_off_power_w: f64,
    /// Wheel power above which the engine starts, W.
    pub engine_on_power_w: f64,
    /// Speed above which the engine always runs, m/s.
    pub ev_speed_max_m_per_s: f64,
    /// Shortest time the engine runs once started (unless the car stops or brakes hard), s.
    pub engine_min_on_s: f64,
    /// Braking demand (a magnitude, wheel torque) below which the car coasts: a running engine
    /// stays on (coupled with fuel cut), so a demand hovering around zero does not stop and
    /// start it, N*m.
    pub coast_torque_nm: f64,
    /// Wheel power above which the motor assists the engine, W.
    pub assist_power_w: f64,
    /// TSR while the motor assists.
    pub assist_tsr: f64,
    /// Load-point shift: TSR = 1 + gain (SOC_target - SOC), clamped.
    pub charge_gain: f64,
    /// Smallest and largest TSR of the load-point shift.
    pub tsr_shift_min: f64,
    /// Largest TSR of the load-point shift.
    pub tsr_shift_max: f64,
    /// TSR in the EM's charging mode.
    pub charging_mode_tsr: f64,
    /// Wheel power the motor alone covers in the EM's discharging mode, W.
    pub discharge_ev_power_w: f64,
    /// Stochastic-DP policy: hysteresis of the engine start/stop on the interpolated engine-on
    /// share of the policy (start at 0.5 + this, stop at 0.5 - this).
    pub sdp_hysteresis: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl ControllerParams {
    /// The defaults: the thesis's thresholds (Table 4.2) and tuned gains (docs/controller.md).
    pub const DEFAULT: Self = Self {
        strategy: Strategy::Baseline,
        soc_diff_cr: 0.15,
        soc_diff_cr1: 0.15,
        soc_diff_cr2: 0.13,
        slip_cr: 0.03,
        em_period_s: 1.0,
        vsc_kp: 20.0,
        vsc_ki: 40.0,
        vsc_max_shift: 0.5,
        torque_reduction_gain: 5.0,
        torque_reduction_max: 0.5,
        static_tsf: 1.6 / 2.7,
        soc_target: 0.55,
        soc_min: 0.42,
        regen_soc_max: 0.69,
        engine_off_power_w: 6_000.0,
        engine_on_power_w: 10_000.0,
        ev_speed_max_m_per_s: 15.0,
        engine_min_on_s: 2.0,
        coast_torque_nm: 150.0,
        sdp_hysteresis: 0.1,
        assist_power_w: 40_000.0,
        assist_tsr: 0.7,
        charge_gain: 4.0,
        tsr_shift_min: 0.7,
        tsr_shift_max: 1.5,
        charging_mode_tsr: 1.5,
        discharge_ev_power_w: 25_000.0,
    };

    /// Checks every parameter, naming the first one out of range.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let check = |name: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(ParamsError(format!(
                    "{name} = {v}: must be in [{lo}, {hi}]"
                )))
            }
        };
        check("soc_diff_cr", self.soc_diff_cr, 0.0, 1.0)?;
        check("soc_diff_cr1", self.soc_diff_cr1, 0.0, 1.0)?;
        check("soc_diff_cr2", self.soc_diff_cr2, 0.0, 1.0)?;
        check("slip_cr", self.slip_cr, 0.0, 1.0)?;
        check("em_period_s", self.em_period_s, 1e-3, 3600.0)?;
        check("vsc_kp", self.vsc_kp, 0.0, 1e4)?;
        check("vsc_ki", self.vsc_ki, 0.0, 1e5)?;
        check("vsc_max_shift", self.vsc_max_shift, 0.0, 1.0)?;
        check(
            "torque_reduction_gain",
            self.torque_reduction_gain,
            0.0,
            1e4,
        )?;
        check("torque_reduction_max", self.torque_reduction_max, 0.0, 1.0)?;
        check("static_tsf", self.static_tsf, 0.0, 1.0)?;
        check("soc_target", self.soc_target, 0.0, 1.0)?;
        check("soc_min", self.soc_min, 0.0, 1.0)?;
        check("regen_soc_max", self.regen_soc_max, 0.0, 1.0)?;
        check("engine_off_power_w", self.engine_off_power_w, 0.0, 1e6)?;
        // Independent ranges only: an importer sets parameters one at a time, in any order, so a
        // cross-check would refuse a legal sequence half-way. A stop threshold above the start
        // threshold is clipped to it (no hysteresis) where it is used.
        check("engine_on_power_w", self.engine_on_power_w, 0.0, 1e6)?;
        check(
            "ev_speed_max_m_per_s",
            self.ev_speed_max_m_per_s,
            0.0,
            100.0,
        )?;
        check("engine_min_on_s", self.engine_min_on_s, 0.0, 600.0)?;
        check("coast_torque_nm", self.coast_torque_nm, 0.0, 1e5)?;
        check("sdp_hysteresis", self.sdp_hysteresis, 0.0, 0.45)?;
        check("assist_power_w", self.assist_power_w, 0.0, 1e6)?;
        check("assist_tsr", self.assist_tsr, 0.0, 1.0)?;
        check("charge_gain", self.charge_gain, 0.0, 100.0)?;
        check("tsr_shift_min", self.tsr_shift_min, 0.0, 1.0)?;
        check("tsr_shift_max", self.tsr_shift_max, 1.0, 2.0)?;
        check("charging_mode_tsr", self.charging_mode_tsr, 1.0, 2.0)?;
        check("discharge_ev_power_w", self.discharge_ev_power_w, 0.0, 1e6)?;
        Ok(())
    }
}

/// The measured signals the controller reads.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ControllerInputs {
    /// Driver's wheel torque demand, N*m (negative: braking).
    pub torque_demand_nm: f64,
    /// State of charge.
    pub soc: f64,
    /// Vehicle speed, m/s.
    pub vehicle_speed_m_per_s: f64,
    /// Front axle speed, rad/s.
    pub wheel_speed_front_rad_s: f64,
    /// Rear axle speed, rad/s.
    pub wheel_speed_rear_rad_s: f64,
    /// Front axle longitudinal slip.
    pub slip_front: f64,
    /// Rear axle longitudinal slip.
    pub slip_rear: f64,
}

/// Energy-management mode of thesis Table 4.1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(i32)]
pub enum EmMode {
    /// |SOC_diff| within the threshold: the baseline rules.
    Normal = 0,
    /// SOC well below the desired SOC: the engine charges.
    Charging = 1,
    /// SOC well above the desired SOC: the motor drives, friction brakes only.
    Discharging = 2,
}

/// What the controller commands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerOutputs {
    /// Torque split ratio, [0, 2].
    pub tsr: f64,
    /// Torque split factor (front share), [0, 1].
    pub tsf: f64,
    /// Regenerative braking allowed.
    pub regen_enabled: bool,
    /// Traction torque reduction, [0, 1].
    pub torque_reduction: f64,
    /// Desired SOC from the tables (NaN-free; the SOC target when no table is used).
    pub soc_desired: f64,
    /// Desired slip from the tables (0 when no table is used).
    pub slip_desired: f64,
    /// Operating mode code ([`modes`]).
    pub mode: i32,
    /// EM mode of thesis Table 4.1.
    pub em_mode: EmMode,
}

/// The controller's memory between calls.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// Time since the last EM task run, s (the EM runs when it reaches the period).
    pub since_em_s: f64,
    /// EM mode held between EM task runs.
    pub em_mode: EmMode,
    /// Friction-only braking held between EM task runs (thesis Table 4.1).
    pub mechanical_braking: bool,
    /// Desired SOC of the last EM task run.
    pub soc_desired: f64,
    /// Engine running (with hysteresis on the power demand).
    pub engine_on: bool,
    /// Time since the engine last started, s.
    pub engine_on_s: f64,
    /// VSC integral action, TSF shift.
    pub vsc_integral: f64,
}

impl ControllerState {
    /// State at the start of a run: the EM task runs at the first call.
    pub fn new(params: &ControllerParams) -> Self {
        Self {
            since_em_s: f64::INFINITY,
            em_mode: EmMode::Normal,
            mechanical_braking: false,
            soc_desired: params.soc_target,
            engine_on: false,
            engine_on_s: 0.0,
            vsc_integral: 0.0,
        }
    }
}

/// Speed below which the vehicle counts as at rest (slip is meaningless), m/s.
const REST_SPEED_M_PER_S: f64 = 1.0;
/// Slip difference scale of the VSC's direction (smooth sign), 1.
const SLIP_DIFFERENCE_SCALE: f64 = 1e-3;

fn mean_abs_slip(i: &ControllerInputs) -> f64 {
    0.5 * (i.slip_front.abs() + i.slip_rear.abs())
}

fn tsr_mode(tsr: f64) -> i32 {
    const EPS: f64 = 1e-9;
    if tsr <= EPS {
        modes::MOTOR_ONLY
    } else if tsr < 1.0 - EPS {
        modes::TORQUE_ASSIST
    } else if tsr <= 1.0 + EPS {
        modes::ENGINE_ONLY
    } else {
        modes::CHARGING
    }
}

/// One controller call over `dt_s`: the new state and the commands. `tables` is needed by every
/// strategy but the baseline (pass `None` for the baseline alone); the stochastic-DP strategy
/// reads the policy attached to them ([`ControllerTables::with_sdp_policy`]) and follows the
/// baseline rules while none is attached.
pub fn controller_step(
    params: &ControllerParams,
    tables: Option<&ControllerTables>,
    state: &ControllerState,
    inputs: &ControllerInputs,
    dt_s: f64,
) -> (ControllerState, ControllerOutputs) {
    let p = params;
    let mut s = *state;
    let t_dem = inputs.torque_demand_nm;
    let v = inputs.vehicle_speed_m_per_s;
    let wheel_speed = 0.5 * (inputs.wheel_speed_front_rad_s + inputs.wheel_speed_rear_rad_s);
    let power = t_dem * wheel_speed;
    let slip = mean_abs_slip(inputs);
    let moving = v > REST_SPEED_M_PER_S;
    let tables = if p.strategy == Strategy::Baseline {
        None
    } else {
        tables
    };

    // --- energy management task (slow) --------------------------------------------------------
    s.since_em_s += dt_s;
    if s.since_em_s >= p.em_period_s - 1e-9 {
        s.since_em_s = 0.0;
        if let (true, Some(t)) = (p.strategy.uses_em_rules(), tables) {
            let (desired, threshold) = if p.strategy == Strategy::Concurrent {
                let thr = if slip > p.slip_cr {
                    p.soc_diff_cr1
                } else {
                    p.soc_diff_cr2
                };
                (t.soc_by_torque_slip.eval(&[t_dem, slip]), thr)
            } else {
                (t.soc_by_torque.eval(&[t_dem]), p.soc_diff_cr)
            };
            s.soc_desired = desired;
            let diff = inputs.soc - desired;
            s.em_mode = if diff < -threshold {
                EmMode::Charging
            } else if diff > threshold {
                EmMode::Discharging
            } else {
                EmMode::Normal
            };
            s.mechanical_braking = diff > threshold;
        } else {
            s.soc_desired = p.soc_target;
            s.em_mode = EmMode::Normal;
            s.mechanical_braking = false;
        }
    }

    // --- baseline rules -------------------------------------------------------------------------
    let traction = t_dem > 0.0;
    let coasting = !traction && moving && t_dem > -p.coast_torque_nm;
    let was_on = s.engine_on;
    let min_on_elapsed = s.engine_on_s >= p.engine_min_on_s;
    let mut tsr;
    let mut regen_enabled = inputs.soc < p.regen_soc_max;
    let sdp_policy = match (p.strategy, tables) {
        (Strategy::Sdp, Some(t)) => t.sdp.as_ref(),
        _ => None,
    };
    if let (true, Some(policy)) = (traction, sdp_policy) {
        // --- stochastic-DP policy (strategy 4): TSR and engine state from its tables ---------
        let (policy_tsr, on) = policy.decide(power, inputs.soc, v, s.engine_on, p.sdp_hysteresis);
        tsr = if !on && s.engine_on && !min_on_elapsed {
            // The minimum run time holds the engine on, at the policy's running share.
            policy.running_tsr(power, inputs.soc, v)
        } else {
            policy_tsr
        };
        s.engine_on = tsr > 0.0;
    } else if traction {
        let must_run = v > p.ev_speed_max_m_per_s || inputs.soc < p.soc_min;
        if !s.engine_on && (power > p.engine_on_power_w || must_run) {
            s.engine_on = true;
        } else if s.engine_on
            && power < p.engine_off_power_w.min(p.engine_on_power_w)
            && !must_run
            && min_on_elapsed
        {
            s.engine_on = false;
        }
        tsr = if !s.engine_on {
            0.0
        } else if power > p.assist_power_w && inputs.soc > p.soc_min {
            p.assist_tsr
        } else {
            (1.0 + p.charge_gain * (p.soc_target - inputs.soc))
                .clamp(p.tsr_shift_min, p.tsr_shift_max)
        };
        // --- EM rules (thesis Table 4.1) on top ---------------------------------------------
        match s.em_mode {
            EmMode::Normal => {}
            EmMode::Charging => {
                s.engine_on = true;
                tsr = p.charging_mode_tsr;
            }
            EmMode::Discharging => {
                tsr = if power <= p.discharge_ev_power_w {
                    0.0
                } else {
                    p.assist_tsr
                };
            }
        }
    } else if coasting && s.engine_on && (!min_on_elapsed || v > p.ev_speed_max_m_per_s) {
        // Coasting with the engine running: keep it on (the plant couples it with fuel cut).
        tsr = 1.0;
        if s.mechanical_braking {
            regen_enabled = false;
        }
    } else {
        // Braking or at rest: engine off so the motor recovers what it can.
        s.engine_on = false;
        tsr = 0.0;
        if s.mechanical_braking {
            regen_enabled = false;
        }
    }

    // --- vehicle stability controller (every call) ------------------------------------------------
    let mut tsf = p.static_tsf;
    let mut torque_reduction = 0.0;
    let mut slip_desired = 0.0;
    if let (true, Some(t)) = (p.strategy.uses_vsc(), tables) {
        slip_desired = if p.strategy == Strategy::Concurrent {
            t.slip_by_torque_soc.eval(&[t_dem, inputs.soc])
        } else {
            t.slip_by_torque.eval(&[t_dem])
        };
        if moving {
            let error = slip - slip_desired;
            s.vsc_integral = (s.vsc_integral + p.vsc_ki * error * dt_s).clamp(0.0, p.vsc_max_shift);
            let shift = (p.vsc_kp * error + s.vsc_integral).clamp(0.0, p.vsc_max_shift);
            // Move torque towards the axle that slips less.
            let direction =
                ((inputs.slip_front.abs() - inputs.slip_rear.abs()) / SLIP_DIFFERENCE_SCALE).tanh();
            tsf = (p.static_tsf - direction * shift).clamp(0.0, 1.0);
            if traction && slip > p.slip_cr {
                torque_reduction = (p.torque_reduction_gain * (slip - p.slip_cr))
                    .clamp(0.0, p.torque_reduction_max);
            }
        } else {
            s.vsc_integral = 0.0;
        }
    }

    // --- cross rules of the concurrent controller (thesis 4.3) -----------------------------------
    if p.strategy == Strategy::Concurrent {
        // Torque reduction while the engine drives alone: drive electrically instead, so the
        // engine is not throttled out of its efficient range.
        if traction && torque_reduction > 0.0 && (tsr - 1.0).abs() < 1e-9 && inputs.soc > p.soc_min
        {
            tsr = 0.0;
        }
        // High slip while braking: recover it by regeneration even in mechanical-braking mode.
        if !traction && slip > p.slip_cr && inputs.soc < p.regen_soc_max {
            regen_enabled = true;
        }
    }

    // The engine runs exactly when the command says so (a rule above may have switched it off).
    s.engine_on = tsr > 0.0;
    s.engine_on_s = if !s.engine_on {
        0.0
    } else if was_on {
        s.engine_on_s + dt_s
    } else {
        0.0
    };

    let mode = if !traction {
        if !moving && t_dem >= -1e-9 || v < 0.05 {
            modes::STANDSTILL
        } else if regen_enabled {
            modes::REGENERATIVE_BRAKING
        } else {
            modes::MECHANICAL_BRAKING
        }
    } else {
        tsr_mode(tsr)
    };
    let out = ControllerOutputs {
        tsr: tsr.clamp(0.0, 2.0),
        tsf,
        regen_enabled,
        torque_reduction,
        soc_desired: s.soc_desired,
        slip_desired,
        mode,
        em_mode: s.em_mode,
    };
    (s, out)
}
