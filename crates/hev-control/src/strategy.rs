//! The strategies and their common state.

use hev_physics::mode::Mode;
use serde::{Deserialize, Serialize};

use crate::sdp::{SdpPolicy, engine_runs};
use crate::tables::{ControllerTables, EmRules, Signals, VscRules};

/// Which controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(i32)]
pub enum Strategy {
    /// Rule-based charge-sustaining controller.
    Baseline = 0,
    /// Energy management only (thesis Table 4.1 with the EM-only DP's rules).
    EmOnly = 1,
    /// Vehicle stability control only (the hybrid VSC-only DP's split and slip).
    VscOnly = 2,
    /// Concurrent EM and VSC (thesis 4.3, the concurrent DP's rules).
    Concurrent = 3,
    /// The stochastic-DP policy (thesis 5.2.2).
    Sdp = 4,
    /// The stochastic-DP policy's energy management with the concurrent stability controller
    /// and cross rules.
    ConcurrentSdp = 5,
}

impl Strategy {
    /// Every strategy, in the order of its code.
    pub const ALL: [Strategy; 6] = [
        Self::Baseline,
        Self::EmOnly,
        Self::VscOnly,
        Self::Concurrent,
        Self::Sdp,
        Self::ConcurrentSdp,
    ];

    /// Every strategy's name, in the order of its code (the masters read them from here).
    pub const NAMES: [&'static str; 6] = [
        Self::ALL[0].name(),
        Self::ALL[1].name(),
        Self::ALL[2].name(),
        Self::ALL[3].name(),
        Self::ALL[4].name(),
        Self::ALL[5].name(),
    ];

    /// The strategy's name (as the masters and the sweeps spell it).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Baseline => "baseline",
            Self::EmOnly => "em_only",
            Self::VscOnly => "vsc_only",
            Self::Concurrent => "concurrent",
            Self::Sdp => "sdp",
            Self::ConcurrentSdp => "concurrent_sdp",
        }
    }
}

/// A strategy with the DP-derived data it runs on: what [`controller_step`] executes.
#[derive(Debug, Clone, Copy)]
pub enum Plan<'a> {
    /// The baseline's rules alone.
    Baseline,
    /// Thesis Table 4.1 over the EM-only DP's rules.
    EmOnly(&'a EmRules),
    /// The stability controller over the hybrid VSC-only DP's split, baseline energy management.
    VscOnly(&'a VscRules),
    /// The concurrent DP's energy-management and stability rules, and the cross rules.
    Concurrent {
        /// Energy-management rules (thresholds scheduled on the regulated slip).
        em: &'a EmRules,
        /// Stability rules.
        vsc: &'a VscRules,
    },
    /// The stochastic-DP policy's energy management.
    Sdp(&'a SdpPolicy),
    /// The stochastic-DP policy's energy management, the concurrent stability rules and the
    /// cross rules.
    ConcurrentSdp {
        /// The TSR policy.
        sdp: &'a SdpPolicy,
        /// Stability rules.
        vsc: &'a VscRules,
    },
}

impl<'a> Plan<'a> {
    /// The plan of `strategy` over the controller's tables and, for strategies 4 and 5, its
    /// stochastic-DP policy (an error names a strategy that needs a policy it was not given).
    pub fn new(
        strategy: Strategy,
        tables: &'a ControllerTables,
        sdp: Option<&'a SdpPolicy>,
    ) -> Result<Self, ParamsError> {
        let policy = || {
            sdp.ok_or_else(|| {
                ParamsError(format!(
                    "strategy {} ({}) needs a stochastic-DP policy",
                    strategy as i32,
                    strategy.name()
                ))
            })
        };
        Ok(match strategy {
            Strategy::Baseline => Self::Baseline,
            Strategy::EmOnly => Self::EmOnly(&tables.em),
            Strategy::VscOnly => Self::VscOnly(&tables.vsc),
            Strategy::Concurrent => Self::Concurrent {
                em: &tables.concurrent_em,
                vsc: &tables.concurrent_vsc,
            },
            Strategy::Sdp => Self::Sdp(policy()?),
            Strategy::ConcurrentSdp => Self::ConcurrentSdp {
                sdp: policy()?,
                vsc: &tables.concurrent_vsc,
            },
        })
    }

    /// The parts the plan composes.
    fn parts(self) -> Parts<'a> {
        let none = Parts {
            em: None,
            vsc: None,
            sdp: None,
            concurrent: false,
        };
        match self {
            Self::Baseline => none,
            Self::EmOnly(em) => Parts {
                em: Some(em),
                ..none
            },
            Self::VscOnly(vsc) => Parts {
                vsc: Some(vsc),
                ..none
            },
            Self::Concurrent { em, vsc } => Parts {
                em: Some(em),
                vsc: Some(vsc),
                concurrent: true,
                ..none
            },
            Self::Sdp(sdp) => Parts {
                sdp: Some(sdp),
                ..none
            },
            Self::ConcurrentSdp { sdp, vsc } => Parts {
                vsc: Some(vsc),
                sdp: Some(sdp),
                concurrent: true,
                ..none
            },
        }
    }
}

/// The composable parts of a strategy: the DP's energy-management rules (else the baseline's or
/// the policy's), the stability controller (else the static split), the stochastic-DP policy,
/// and the concurrent controller's coupling (cross rules, slip-scheduled thresholds).
#[derive(Clone, Copy)]
struct Parts<'a> {
    em: Option<&'a EmRules>,
    vsc: Option<&'a VscRules>,
    sdp: Option<&'a SdpPolicy>,
    concurrent: bool,
}

impl TryFrom<i32> for Strategy {
    type Error = ParamsError;
    fn try_from(v: i32) -> Result<Self, ParamsError> {
        usize::try_from(v)
            .ok()
            .and_then(|i| Self::ALL.get(i).copied())
            .ok_or_else(|| {
                let names: Vec<String> = Self::ALL
                    .iter()
                    .map(|s| format!("{} ({})", *s as i32, s.name()))
                    .collect();
                ParamsError(format!("strategy {v}: must be one of {}", names.join(", ")))
            })
    }
}

/// Which thresholds the rules compare with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(i32)]
pub enum RuleSet {
    /// The parameters' values (their start values were tuned for this plant on the training
    /// cycles: docs/controller.md).
    Tuned = 0,
    /// The thesis's values (Table 4.2), whatever the threshold parameters say: the literal
    /// reproduction.
    Thesis = 1,
}

impl TryFrom<i32> for RuleSet {
    type Error = ParamsError;
    fn try_from(v: i32) -> Result<Self, ParamsError> {
        match v {
            0 => Ok(Self::Tuned),
            1 => Ok(Self::Thesis),
            _ => Err(ParamsError(format!(
                "rule_set {v}: must be 0 (tuned) or 1 (thesis)"
            ))),
        }
    }
}

/// The thresholds the rules compare with (thesis Table 4.2's four).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// EM only: |SOC - SOC_desired| above which the EM charges or discharges.
    pub soc_diff_cr: f64,
    /// Concurrent: the same while the regulated slip is above `slip_cr`.
    pub soc_diff_cr1: f64,
    /// Concurrent: the same while the regulated slip is at or below `slip_cr`.
    pub soc_diff_cr2: f64,
    /// Regulated slip |RRSR - 0.5| above which the VSC reduces traction torque.
    pub slip_cr: f64,
}

impl Thresholds {
    /// Thesis Table 4.2.
    pub const THESIS: Self = Self {
        soc_diff_cr: 0.15,
        soc_diff_cr1: 0.15,
        soc_diff_cr2: 0.13,
        slip_cr: 0.03,
    };
}

/// The names of the rules whose active time the controller counts ([`ControllerState`]'s
/// `rule_active_s`, in this order).
pub const RULES: [&str; 7] = [
    "em_charging",
    "em_discharging",
    "mechanical_braking",
    "cr1_high_slip",
    "torque_reduction",
    "cross_ev",
    "cross_regen",
];

/// Bits of the rules' flags, in [`RULES`] order.
mod rule {
    pub const EM_CHARGING: u8 = 1 << 0;
    pub const EM_DISCHARGING: u8 = 1 << 1;
    pub const MECHANICAL_BRAKING: u8 = 1 << 2;
    pub const CR1_HIGH_SLIP: u8 = 1 << 3;
    pub const TORQUE_REDUCTION: u8 = 1 << 4;
    pub const CROSS_EV: u8 = 1 << 5;
    pub const CROSS_REGEN: u8 = 1 << 6;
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
    /// Whether the four thresholds below or the thesis's apply.
    pub rule_set: RuleSet,
    /// EM-only threshold on |SOC - SOC_desired| (thesis Table 4.2: 0.15).
    pub soc_diff_cr: f64,
    /// Concurrent threshold while the regulated slip is above `slip_cr` (thesis: 0.15).
    pub soc_diff_cr1: f64,
    /// Concurrent threshold while the regulated slip is at or below `slip_cr` (thesis: 0.13).
    pub soc_diff_cr2: f64,
    /// Critical regulated slip |RRSR - 0.5| (thesis Table 4.2: 0.03).
    pub slip_cr: f64,
    /// Period of the energy-management task, s (slower than the stability controller).
    pub em_period_s: f64,
    /// VSC proportional gain: TSF shift per unit regulated-slip error.
    pub vsc_kp: f64,
    /// VSC integral gain: TSF shift per unit regulated-slip error and second.
    pub vsc_ki: f64,
    /// Largest TSF shift away from the DP's split the VSC commands.
    pub vsc_max_shift: f64,
    /// Traction torque reduction per unit regulated slip above `slip_cr`.
    pub torque_reduction_gain: f64,
    /// Largest traction torque reduction, share of the demand.
    pub torque_reduction_max: f64,
    /// Front share when no stability controller acts (the static axle load share).
    pub static_tsf: f64,
    /// SOC the baseline sustains.
    pub soc_target: f64,
    /// The floor of the charge-sustaining window: below it the engine runs whatever the demand
    /// (baseline and DP rules; 0.05 below `soc_target`, inside the required +-0.06).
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
    /// EM's DP rules: hysteresis of the engine start/stop on the interpolated engine-on share
    /// of the DP's steps (start at 0.5 + this, stop at 0.5 - this).
    pub em_hysteresis: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl ControllerParams {
    /// The defaults: thresholds and gains tuned for this plant on the training cycles
    /// (docs/controller.md, "Parameters and their tuning").
    pub const DEFAULT: Self = Self {
        strategy: Strategy::Baseline,
        rule_set: RuleSet::Tuned,
        // Tuned on the training cycles (scripts/tune.py; data/controller/tuned.json, which a
        // test holds equal); thesis Table 4.2's values are `Thresholds::THESIS`.
        soc_diff_cr: 0.03927,
        soc_diff_cr1: 0.04304,
        soc_diff_cr2: 0.04698,
        slip_cr: 0.009617,
        em_period_s: 1.0,
        vsc_kp: 34.15,
        vsc_ki: 2753.0,
        vsc_max_shift: 0.5,
        torque_reduction_gain: 9.025,
        torque_reduction_max: 0.5,
        static_tsf: 1.6 / 2.7,
        soc_target: 0.55,
        soc_min: 0.50,
        regen_soc_max: 0.69,
        engine_off_power_w: 6_000.0,
        engine_on_power_w: 10_000.0,
        ev_speed_max_m_per_s: 15.0,
        engine_min_on_s: 2.0,
        coast_torque_nm: 150.0,
        sdp_hysteresis: 0.1,
        em_hysteresis: 0.2323,
        assist_power_w: 40_000.0,
        assist_tsr: 0.7,
        charge_gain: 4.0,
        tsr_shift_min: 0.7,
        tsr_shift_max: 1.5,
        charging_mode_tsr: 1.5,
        discharge_ev_power_w: 25_000.0,
    };

    /// The thresholds in force: the parameters', or the thesis's under [`RuleSet::Thesis`].
    pub fn thresholds(&self) -> Thresholds {
        match self.rule_set {
            RuleSet::Tuned => Thresholds {
                soc_diff_cr: self.soc_diff_cr,
                soc_diff_cr1: self.soc_diff_cr1,
                soc_diff_cr2: self.soc_diff_cr2,
                slip_cr: self.slip_cr,
            },
            RuleSet::Thesis => Thresholds::THESIS,
        }
    }

    /// Checks every parameter, naming the first one out of range.
    pub fn validate(&self) -> Result<(), ParamsError> {
        // Independent ranges only: an importer sets parameters one at a time, in any order, so a
        // cross-check would refuse a legal sequence half-way. A stop threshold above the start
        // threshold is clipped to it (no hysteresis) where it is used.
        self.check_ranges()
    }
}

/// The measured signals the controller reads.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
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
    /// Rear rotational speed ratio (thesis eq. 2.15; the plant's `rrsr`): the regulated slip
    /// is |RRSR - 0.5| (eq. 2.16).
    pub rrsr: f64,
}

/// Declares the valid range of each tunable parameter once: [`ranges`] (what the controller
/// FMU declares as the variables' `min` and `max`) and the check of [`ControllerParams::validate`].
macro_rules! parameter_ranges {
    ($($field:ident: $lo:expr, $hi:expr;)+) => {
        /// The valid range `(min, max)` of each tunable parameter of [`ControllerParams`], named
        /// as its field.
        #[allow(non_upper_case_globals)]
        pub mod ranges {
            $(
                #[doc = concat!("Range of `", stringify!($field), "`.")]
                pub const $field: (f64, f64) = ($lo, $hi);
            )+
        }

        impl ControllerParams {
            /// The first parameter outside its range, in declaration order.
            fn check_ranges(&self) -> Result<(), ParamsError> {
                $(check_range(stringify!($field), self.$field, ranges::$field)?;)+
                Ok(())
            }
        }
    };
}

parameter_ranges! {
    soc_diff_cr: 0.0, 1.0;
    soc_diff_cr1: 0.0, 1.0;
    soc_diff_cr2: 0.0, 1.0;
    slip_cr: 0.0, 1.0;
    em_period_s: 1e-3, 3600.0;
    vsc_kp: 0.0, 1e4;
    vsc_ki: 0.0, 1e5;
    vsc_max_shift: 0.0, 1.0;
    torque_reduction_gain: 0.0, 1e4;
    torque_reduction_max: 0.0, 1.0;
    static_tsf: 0.0, 1.0;
    soc_target: 0.0, 1.0;
    soc_min: 0.0, 1.0;
    regen_soc_max: 0.0, 1.0;
    engine_off_power_w: 0.0, 1e6;
    engine_on_power_w: 0.0, 1e6;
    ev_speed_max_m_per_s: 0.0, 100.0;
    engine_min_on_s: 0.0, 600.0;
    coast_torque_nm: 0.0, 1e5;
    sdp_hysteresis: 0.0, 0.45;
    em_hysteresis: 0.0, 0.45;
    assist_power_w: 0.0, 1e6;
    assist_tsr: 0.0, 1.0;
    charge_gain: 0.0, 100.0;
    tsr_shift_min: 0.0, 1.0;
    tsr_shift_max: 1.0, 2.0;
    charging_mode_tsr: 1.0, 2.0;
    discharge_ev_power_w: 0.0, 1e6;
}

/// `Ok` if `value` is finite and in `[lo, hi]`, else the error naming `name`.
fn check_range(name: &str, value: f64, (lo, hi): (f64, f64)) -> Result<(), ParamsError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ParamsError(format!(
            "{name} = {value}: must be in [{lo}, {hi}]"
        )))
    }
}

impl Default for ControllerInputs {
    /// At rest: no demand, SOC 0.55, both axles alike (RRSR 0.5).
    fn default() -> Self {
        Self {
            torque_demand_nm: 0.0,
            soc: 0.55,
            vehicle_speed_m_per_s: 0.0,
            wheel_speed_front_rad_s: 0.0,
            wheel_speed_rear_rad_s: 0.0,
            slip_front: 0.0,
            slip_rear: 0.0,
            rrsr: 0.5,
        }
    }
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

impl EmMode {
    /// Every mode, in the order of its code.
    pub const ALL: [EmMode; 3] = [EmMode::Normal, EmMode::Charging, EmMode::Discharging];

    /// The mode's name, as the co-simulation summaries name the time spent in it.
    pub const fn name(self) -> &'static str {
        match self {
            EmMode::Normal => "normal",
            EmMode::Charging => "charging",
            EmMode::Discharging => "discharging",
        }
    }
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
    /// Desired regulated slip from the tables (0 when no table is used).
    pub slip_desired: f64,
    /// The DP's split from the tables the VSC starts from (`static_tsf` without a VSC).
    pub tsf_desired: f64,
    /// Operating mode (its code is the `mode` output).
    pub mode: Mode,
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
    /// Direction of the VSC's correction at the last call (+1 traction, -1 braking): the
    /// integral restarts when it changes.
    pub vsc_direction: f64,
    /// Rules whose condition held at the last call (bits in [`RULES`] order): the commands of
    /// a call hold over the next step, so the next call books its length to them.
    pub rule_flags: u8,
    /// Time each rule's condition has held, s, in [`RULES`] order.
    pub rule_active_s: [f64; RULES.len()],
}

impl ControllerOutputs {
    /// The commands before the first call: at rest, the parameters' static split and SOC
    /// target, regeneration allowed.
    pub fn at_rest(params: &ControllerParams) -> Self {
        Self {
            tsr: 0.0,
            tsf: params.static_tsf,
            regen_enabled: true,
            torque_reduction: 0.0,
            soc_desired: params.soc_target,
            slip_desired: 0.0,
            tsf_desired: params.static_tsf,
            mode: Mode::Standstill,
            em_mode: EmMode::Normal,
        }
    }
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
            vsc_direction: 1.0,
            rule_flags: 0,
            rule_active_s: [0.0; RULES.len()],
        }
    }
}

/// Speed below which the vehicle counts as at rest (slip is meaningless), m/s.
const REST_SPEED_M_PER_S: f64 = 1.0;

/// What one call measures and derives from its inputs.
struct Measured {
    signals: Signals,
    /// RRSR - 0.5, signed.
    slip_signed: f64,
    moving: bool,
    traction: bool,
    coasting: bool,
}

impl Measured {
    fn new(p: &ControllerParams, i: &ControllerInputs) -> Self {
        let t_dem = i.torque_demand_nm;
        let v = i.vehicle_speed_m_per_s;
        let wheel_speed = 0.5 * (i.wheel_speed_front_rad_s + i.wheel_speed_rear_rad_s);
        let slip_signed = i.rrsr - 0.5;
        let moving = v > REST_SPEED_M_PER_S;
        let traction = t_dem > 0.0;
        Self {
            signals: Signals {
                torque_demand_nm: t_dem,
                wheel_power_w: t_dem * wheel_speed,
                vehicle_speed_m_per_s: v,
                soc: i.soc,
                slip: slip_signed.abs(),
            },
            slip_signed,
            moving,
            traction,
            coasting: !traction && moving && t_dem > -p.coast_torque_nm,
        }
    }
}

/// One controller call over `dt_s`: the new state and the commands of the strategy `plan`
/// (built by [`Plan::new`] from `params.strategy` and the controller's data).
pub fn controller_step(
    params: &ControllerParams,
    plan: Plan<'_>,
    state: &ControllerState,
    inputs: &ControllerInputs,
    dt_s: f64,
) -> (ControllerState, ControllerOutputs) {
    let p = params;
    let mut s = *state;
    book_rule_time(&mut s, dt_s);
    let m = Measured::new(p, inputs);
    let th = p.thresholds();
    let parts = plan.parts();
    let (em, vsc, sdp) = (parts.em, parts.vsc, parts.sdp);
    let was_on = s.engine_on;
    let mut flags = 0u8;

    energy_management_task(&mut s, p, &th, &parts, &m, dt_s);
    let (mut tsr, mut regen_enabled) = powertrain_command(&mut s, p, em, sdp, &m);
    let (tsf, tsf_desired, torque_reduction, slip_desired) =
        stability_command(&mut s, p, &th, vsc, &m, dt_s);
    if torque_reduction > 0.0 {
        flags |= rule::TORQUE_REDUCTION;
    }
    if parts.concurrent {
        flags |= cross_rules(p, &th, &m, torque_reduction, &mut tsr, &mut regen_enabled);
    }
    flags |= em_rule_flags(&s, &th, &parts, &m);

    // The engine runs exactly when the command says so (a rule above may have switched it off).
    s.engine_on = tsr > 0.0;
    s.engine_on_s = if !s.engine_on {
        0.0
    } else if was_on {
        s.engine_on_s + dt_s
    } else {
        0.0
    };
    s.rule_flags = flags;

    let mode = if !m.traction {
        if !m.moving && m.signals.torque_demand_nm >= -1e-9
            || m.signals.vehicle_speed_m_per_s < 0.05
        {
            Mode::Standstill
        } else if regen_enabled {
            Mode::RegenerativeBraking
        } else {
            Mode::FrictionBraking
        }
    } else {
        Mode::from_tsr(tsr)
    };
    let out = ControllerOutputs {
        tsr: tsr.clamp(0.0, 2.0),
        tsf,
        regen_enabled,
        torque_reduction,
        soc_desired: s.soc_desired,
        slip_desired,
        tsf_desired,
        mode,
        em_mode: s.em_mode,
    };
    (s, out)
}

/// Books the length of the step that just ended to the rules that held over it.
fn book_rule_time(s: &mut ControllerState, dt_s: f64) {
    for (i, t) in s.rule_active_s.iter_mut().enumerate() {
        if s.rule_flags & (1 << i) != 0 {
            *t += dt_s;
        }
    }
}

/// The slow energy-management task (thesis 5.2.1): every `em_period_s`, the desired SOC from the
/// DP's table and the mode of thesis Table 4.1 on SOC_diff = SOC - SOC_desired. The concurrent
/// strategy's threshold is `soc_diff_cr1` while the regulated slip is above `slip_cr`, else
/// `soc_diff_cr2` (thesis Figs. 4.9, 4.10).
fn energy_management_task(
    s: &mut ControllerState,
    p: &ControllerParams,
    th: &Thresholds,
    parts: &Parts<'_>,
    m: &Measured,
    dt_s: f64,
) {
    s.since_em_s += dt_s;
    if s.since_em_s < p.em_period_s - 1e-9 {
        return;
    }
    s.since_em_s = 0.0;
    let Some(rules) = parts.em else {
        s.soc_desired = p.soc_target;
        s.em_mode = EmMode::Normal;
        s.mechanical_braking = false;
        return;
    };
    let threshold = if !parts.concurrent {
        th.soc_diff_cr
    } else if m.signals.slip > th.slip_cr {
        th.soc_diff_cr1
    } else {
        th.soc_diff_cr2
    };
    s.soc_desired = rules.soc_desired.eval(&m.signals);
    let diff = m.signals.soc - s.soc_desired;
    s.em_mode = if diff < -threshold {
        EmMode::Charging
    } else if diff > threshold {
        EmMode::Discharging
    } else {
        EmMode::Normal
    };
    s.mechanical_braking = s.em_mode == EmMode::Discharging;
}

/// TSR and regeneration enable: the traction decision (the baseline's rules, the DP's rules
/// or the stochastic-DP policy, then the EM mode), and braking.
fn powertrain_command(
    s: &mut ControllerState,
    p: &ControllerParams,
    em: Option<&EmRules>,
    sdp: Option<&SdpPolicy>,
    m: &Measured,
) -> (f64, bool) {
    let min_on_elapsed = s.engine_on_s >= p.engine_min_on_s;
    let mut regen_enabled = m.signals.soc < p.regen_soc_max;
    let v = m.signals.vehicle_speed_m_per_s;
    let tsr = if m.traction {
        let tsr = match (sdp, em) {
            (Some(policy), _) => sdp_traction(s, p, policy, m, min_on_elapsed),
            (None, Some(rules)) => dp_rules_traction(s, p, rules, m, min_on_elapsed),
            (None, None) => baseline_traction(s, p, m, min_on_elapsed),
        };
        s.engine_on = tsr > 0.0;
        em_mode_traction(s, p, m, tsr)
    } else if m.coasting && s.engine_on && (!min_on_elapsed || v > p.ev_speed_max_m_per_s) {
        // Coasting with the engine running: keep it on (the plant couples it with fuel cut).
        1.0
    } else {
        // Braking or at rest: engine off so the motor recovers what it can.
        s.engine_on = false;
        0.0
    };
    if !m.traction && s.mechanical_braking {
        regen_enabled = false;
    }
    (tsr, regen_enabled)
}

/// The baseline's traction rules: engine start/stop on the wheel power with hysteresis, a
/// load-point shift around the SOC target, assist at high demand.
fn baseline_traction(
    s: &mut ControllerState,
    p: &ControllerParams,
    m: &Measured,
    min_on_elapsed: bool,
) -> f64 {
    let power = m.signals.wheel_power_w;
    let soc = m.signals.soc;
    let must_run = m.signals.vehicle_speed_m_per_s > p.ev_speed_max_m_per_s || soc < p.soc_min;
    if !s.engine_on && (power > p.engine_on_power_w || must_run) {
        s.engine_on = true;
    } else if s.engine_on
        && power < p.engine_off_power_w.min(p.engine_on_power_w)
        && !must_run
        && min_on_elapsed
    {
        s.engine_on = false;
    }
    if !s.engine_on {
        0.0
    } else if power > p.assist_power_w && soc > p.soc_min {
        p.assist_tsr
    } else {
        (1.0 + p.charge_gain * (p.soc_target - soc)).clamp(p.tsr_shift_min, p.tsr_shift_max)
    }
}

/// The DP's traction rules: the engine runs where the DP ran it on most steps like this one
/// (interpolated engine-on share, with hysteresis and the minimum run time), at the DP's TSR.
fn dp_rules_traction(
    s: &mut ControllerState,
    p: &ControllerParams,
    rules: &EmRules,
    m: &Measured,
    min_on_elapsed: bool,
) -> f64 {
    let share = rules.engine_on_share.eval(&m.signals);
    let share = if share.is_finite() {
        share.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let wants = engine_runs(share, s.engine_on, p.em_hysteresis);
    let on = wants || m.signals.soc < p.soc_min || (s.engine_on && !min_on_elapsed);
    if on {
        rules.tsr_running.eval(&m.signals).clamp(0.0, 2.0)
    } else {
        0.0
    }
}

/// The stochastic-DP policy's traction decision (strategies 4 and 5).
fn sdp_traction(
    s: &mut ControllerState,
    p: &ControllerParams,
    policy: &SdpPolicy,
    m: &Measured,
    min_on_elapsed: bool,
) -> f64 {
    let sig = &m.signals;
    let (v, soc, power) = (sig.vehicle_speed_m_per_s, sig.soc, sig.wheel_power_w);
    let (policy_tsr, on) = policy.decide(power, soc, v, s.engine_on, p.sdp_hysteresis);
    if !on && s.engine_on && !min_on_elapsed {
        // The minimum run time holds the engine on, at the policy's running share.
        policy.running_tsr(power, soc, v)
    } else {
        policy_tsr
    }
}

/// Thesis Table 4.1's charging and discharging modes over the traction decision.
fn em_mode_traction(s: &mut ControllerState, p: &ControllerParams, m: &Measured, tsr: f64) -> f64 {
    match s.em_mode {
        EmMode::Normal => tsr,
        EmMode::Charging => {
            s.engine_on = true;
            p.charging_mode_tsr
        }
        EmMode::Discharging if m.signals.wheel_power_w <= p.discharge_ev_power_w => 0.0,
        EmMode::Discharging => p.assist_tsr,
    }
}

/// The stability controller: (TSF, the DP's TSF, traction torque reduction, desired slip).
///
/// The split starts from the DP's optimal split for the signals (`tsf_desired`); a PI on the
/// regulated slip beyond the DP's (|RRSR - 0.5| - slip_desired, with RRSR - 0.5's sign) corrects
/// it. In traction a rear axle turning faster than the front (RRSR > 0.5) takes torque off the
/// rear, i.e. raises TSF; braking reverses the sign (more front regeneration slows the front
/// axle). Both are the direction in which the DP's split model moves RRSR (docs/controller.md).
fn stability_command(
    s: &mut ControllerState,
    p: &ControllerParams,
    th: &Thresholds,
    rules: Option<&VscRules>,
    m: &Measured,
    dt_s: f64,
) -> (f64, f64, f64, f64) {
    let Some(r) = rules else {
        s.vsc_integral = 0.0;
        return (p.static_tsf, p.static_tsf, 0.0, 0.0);
    };
    let tsf_desired = finite_or(r.tsf_desired.eval(&m.signals), p.static_tsf).clamp(0.0, 1.0);
    let slip_desired = finite_or(r.slip_desired.eval(&m.signals), 0.0).max(0.0);
    if !m.moving {
        s.vsc_integral = 0.0;
        return (tsf_desired, tsf_desired, 0.0, slip_desired);
    }
    let direction = if m.traction { 1.0 } else { -1.0 };
    if direction != s.vsc_direction {
        s.vsc_integral = 0.0;
        s.vsc_direction = direction;
    }
    let slip = m.signals.slip;
    let error = direction * m.slip_signed.signum() * (slip - slip_desired).max(0.0);
    let max = p.vsc_max_shift;
    s.vsc_integral = (s.vsc_integral + p.vsc_ki * error * dt_s).clamp(-max, max);
    let shift = (p.vsc_kp * error + s.vsc_integral).clamp(-max, max);
    let tsf = (tsf_desired + shift).clamp(0.0, 1.0);
    let torque_reduction = if m.traction && slip > th.slip_cr {
        (p.torque_reduction_gain * (slip - th.slip_cr)).clamp(0.0, p.torque_reduction_max)
    } else {
        0.0
    };
    (tsf, tsf_desired, torque_reduction, slip_desired)
}

fn finite_or(x: f64, fallback: f64) -> f64 {
    if x.is_finite() { x } else { fallback }
}

/// The concurrent controller's cross rules (thesis 4.3); returns the flags of the rules whose
/// condition held.
fn cross_rules(
    p: &ControllerParams,
    th: &Thresholds,
    m: &Measured,
    torque_reduction: f64,
    tsr: &mut f64,
    regen_enabled: &mut bool,
) -> u8 {
    let mut flags = 0;
    // Torque reduction while the engine carries the whole demand: drive electrically instead,
    // so the engine is not throttled out of its efficient range.
    if m.traction && torque_reduction > 0.0 && *tsr >= 1.0 - 1e-9 && m.signals.soc > p.soc_min {
        *tsr = 0.0;
        flags |= rule::CROSS_EV;
    }
    // High slip while braking: recover it by regeneration even in mechanical-braking mode.
    if !m.traction && m.moving && m.signals.slip > th.slip_cr && m.signals.soc < p.regen_soc_max {
        *regen_enabled = true;
        flags |= rule::CROSS_REGEN;
    }
    flags
}

/// Flags of the energy manager's rules that hold after this call.
fn em_rule_flags(s: &ControllerState, th: &Thresholds, parts: &Parts<'_>, m: &Measured) -> u8 {
    if parts.em.is_none() {
        return 0;
    }
    let mut flags = match s.em_mode {
        EmMode::Charging => rule::EM_CHARGING,
        EmMode::Discharging => rule::EM_DISCHARGING,
        EmMode::Normal => 0,
    };
    if s.mechanical_braking && !m.traction && m.moving {
        flags |= rule::MECHANICAL_BRAKING;
    }
    if parts.concurrent && m.signals.slip > th.slip_cr {
        flags |= rule::CR1_HIGH_SLIP;
    }
    flags
}
