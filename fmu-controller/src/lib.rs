//! `HevController`: the supervisory controller of the parallel HEV as an FMI 2.0 Co-Simulation
//! FMU (SPEC 7). The strategies live in `hev-control`; this crate is the variable table and its
//! mapping onto them. The DP-derived tables come from `resources/tables.json` (or the file the
//! `tables_file` parameter names) and are loaded at instantiation; the provenance of the loaded
//! file is the String `tables_provenance`. The stochastic-DP policy of strategy 4 comes from
//! `resources/sdp_policy.json` (or the file `sdp_policy_file` names), loaded the same way; its
//! provenance is `sdp_policy_provenance`.
#![forbid(unsafe_code)]

/// The prose of the documentation page (feature `docs`: the doc tool and the tests; it uses
/// `fmi2-build`, which the FMU's cdylib does not link).
#[cfg(feature = "docs")]
pub mod docs;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use fmi2_export::{
    BaseType, Context, DefaultExperiment, FmuError, FmuModel, InstantiateContext, LogCategory,
    ModelInfo, StepOutcome, Variability, Variable, check_integer_value,
};
use hev_control::{
    ControllerInputs, ControllerOutputs, ControllerParams, ControllerState, ControllerTables,
    EmMode, Plan, RuleSet, SdpPolicy, Strategy, controller_step,
};
use hev_tables::TableSet;
use serde::{Deserialize, Serialize};

/// Default table file, relative to the FMU's resources folder.
pub const DEFAULT_TABLES_FILE: &str = "tables.json";
/// Default stochastic-DP policy file, relative to the FMU's resources folder.
pub const DEFAULT_SDP_POLICY_FILE: &str = "sdp_policy.json";

/// Value references of the variables that are not tunable parameters.
pub mod vr {
    // Real inputs
    pub const TORQUE_DEMAND: u32 = 100;
    pub const SOC: u32 = 101;
    pub const VEHICLE_SPEED: u32 = 102;
    pub const WHEEL_SPEED_FRONT: u32 = 103;
    pub const WHEEL_SPEED_REAR: u32 = 104;
    pub const SLIP_FRONT: u32 = 105;
    pub const SLIP_REAR: u32 = 106;
    pub const RRSR: u32 = 107;
    // Real outputs
    pub const TSR: u32 = 200;
    pub const TSF: u32 = 201;
    pub const TORQUE_REDUCTION: u32 = 202;
    pub const SOC_DESIRED: u32 = 203;
    pub const SLIP_DESIRED: u32 = 204;
    pub const TSF_DESIRED: u32 = 205;
    // Integer
    pub const STRATEGY: u32 = 0;
    pub const MODE: u32 = 1;
    pub const EM_MODE: u32 = 2;
    pub const RULE_SET: u32 = 3;
    // Boolean
    pub const REGEN_ENABLE: u32 = 0;
    // String
    pub const TABLES_FILE: u32 = 0;
    pub const TABLES_PROVENANCE: u32 = 1;
    pub const SDP_POLICY_FILE: u32 = 2;
    pub const SDP_POLICY_PROVENANCE: u32 = 3;
}

/// Declares the Real parameters once: their variables (start values from
/// `ControllerParams::DEFAULT`) and their mapping onto `ControllerParams`.
macro_rules! controller_table {
    (
        parameters { $($pvr:literal $name:ident $var:ident $unit:literal [$min:expr, $max:expr] $desc:literal;)* }
        rules { $($rvr:literal $rule:ident $rdesc:literal;)* }
        others [ $($other:expr,)* ]
    ) => {
        /// The rules' active-time outputs, `rule_active_<rule>`, in `hev_control::RULES` order
        /// (a test checks the order).
        pub const RULE_OUTPUTS: &[&str] = &[$(concat!("rule_active_", stringify!($rule)),)*];

        /// The variable table: the one source of the model description.
        pub static VARIABLES: &[Variable] = &[
            $(
                Variable::real(stringify!($name), $pvr)
                    .parameter(Variability::$var)
                    .start_real(ControllerParams::DEFAULT.$name)
                    .unit($unit)
                    .range($min, $max)
                    .describe($desc),
            )*
            $(
                Variable::real(concat!("rule_active_", stringify!($rule)), $rvr)
                    .output()
                    .unit("s")
                    .describe($rdesc),
            )*
            $($other,)*
        ];

        /// Value references of the rules' outputs, in `RULE_OUTPUTS` order.
        pub const RULE_VRS: &[u32] = &[$($rvr,)*];

        fn parameter_value(p: &ControllerParams, vr: u32) -> Option<f64> {
            match vr {
                $($pvr => Some(p.$name),)*
                _ => None,
            }
        }

        fn set_parameter(p: &mut ControllerParams, vr: u32, value: f64) -> bool {
            match vr {
                $($pvr => { p.$name = value; true })*
                _ => false,
            }
        }
    };
}

controller_table! {
    parameters {
        0 soc_diff_cr Tunable "1" [0.0, 1.0] "EM-only threshold on |SOC - SOC_desired| (thesis Table 4.2's role; tuned, rule_set 1 for the thesis's)";
        1 soc_diff_cr1 Tunable "1" [0.0, 1.0] "concurrent threshold while the regulated slip is above slip_cr";
        2 soc_diff_cr2 Tunable "1" [0.0, 1.0] "concurrent threshold while the regulated slip is at or below slip_cr";
        3 slip_cr Tunable "1" [0.0, 1.0] "critical regulated slip |RRSR - 0.5| (thesis eq. 2.16): above it the VSC reduces traction torque";
        4 em_period_s Fixed "s" [1e-3, 3600.0] "period of the energy-management task (slower than the stability controller)";
        5 vsc_kp Tunable "1" [0.0, 1e4] "stability controller: TSF shift per unit regulated-slip error";
        6 vsc_ki Tunable "1/s" [0.0, 1e5] "stability controller: TSF shift per unit regulated-slip error and second";
        7 vsc_max_shift Tunable "1" [0.0, 1.0] "largest TSF shift away from the DP's split";
        8 torque_reduction_gain Tunable "1" [0.0, 1e4] "traction torque reduction per unit regulated slip above slip_cr";
        9 torque_reduction_max Tunable "1" [0.0, 1.0] "largest traction torque reduction (share of the demand)";
        10 static_tsf Tunable "1" [0.0, 1.0] "front share when no stability control acts (static axle load share)";
        11 soc_target Tunable "1" [0.0, 1.0] "SOC the baseline sustains";
        12 soc_min Tunable "1" [0.0, 1.0] "SOC floor: below it the engine runs (every strategy but the SDP)";
        13 regen_soc_max Tunable "1" [0.0, 1.0] "SOC above which regeneration stops";
        14 engine_off_power_w Tunable "W" [0.0, 1e6] "wheel power below which the engine may stop";
        15 engine_on_power_w Tunable "W" [0.0, 1e6] "wheel power above which the engine starts";
        16 ev_speed_max_m_per_s Tunable "m/s" [0.0, 100.0] "speed above which the engine always runs";
        24 engine_min_on_s Tunable "s" [0.0, 600.0] "shortest time the engine runs once started, unless the car stops or brakes hard";
        25 coast_torque_nm Tunable "N.m" [0.0, 1e5] "braking demand below which a running engine stays on (coasting)";
        26 sdp_hysteresis Tunable "1" [0.0, 0.45] "stochastic-DP policy: the engine starts where the policy's interpolated engine-on share reaches 0.5 + this and stops at 0.5 - this";
        17 assist_power_w Tunable "W" [0.0, 1e6] "wheel power above which the motor assists";
        18 assist_tsr Tunable "1" [0.0, 1.0] "TSR while the motor assists";
        19 charge_gain Tunable "1" [0.0, 100.0] "load-point shift: TSR = 1 + gain (soc_target - SOC)";
        20 tsr_shift_min Tunable "1" [0.0, 1.0] "smallest TSR of the load-point shift";
        21 tsr_shift_max Tunable "1" [1.0, 2.0] "largest TSR of the load-point shift";
        22 charging_mode_tsr Tunable "1" [1.0, 2.0] "TSR in the energy manager's charging mode";
        23 discharge_ev_power_w Tunable "W" [0.0, 1e6] "wheel power the motor alone covers in the discharging mode";
        27 em_hysteresis Tunable "1" [0.0, 0.45] "EM's DP rules: the engine starts where the interpolated engine-on share of the DP's steps reaches 0.5 + this and stops at 0.5 - this";
    }
    rules {
        300 em_charging "time the energy manager was in its charging mode (thesis Table 4.1)";
        301 em_discharging "time the energy manager was in its discharging mode (thesis Table 4.1)";
        302 mechanical_braking "time spent braking with regeneration disabled by the discharging mode";
        303 cr1_high_slip "concurrent: time the regulated slip was above slip_cr, so the energy manager compared with soc_diff_cr1";
        304 torque_reduction "time the stability controller reduced the traction torque";
        305 cross_ev "concurrent cross rule: time a torque reduction switched an engine-only drive to the motor";
        306 cross_regen "concurrent cross rule: time high slip while braking enabled regeneration";
    }
    others [
        Variable::integer("strategy", vr::STRATEGY)
            .parameter(Variability::Fixed)
            .start_integer(0)
            .integer_range(0, 5)
            .describe("0 baseline, 1 EM only, 2 VSC only, 3 concurrent, 4 stochastic-DP policy, 5 concurrent with the stochastic-DP energy manager"),
        Variable::integer("rule_set", vr::RULE_SET)
            .parameter(Variability::Fixed)
            .start_integer(0)
            .integer_range(0, 1)
            .describe("thresholds: 0 the tuned parameters, 1 the thesis's (Table 4.2: 0.15, 0.15, 0.13, 0.03)"),
        Variable::string("tables_file", vr::TABLES_FILE)
            .parameter(Variability::Fixed)
            .start_string(DEFAULT_TABLES_FILE)
            .describe("DP-derived table file: absolute, or relative to the FMU's resources folder"),
        Variable::string("tables_provenance", vr::TABLES_PROVENANCE)
            .calculated_parameter(Variability::Fixed)
            .describe("where the loaded tables came from (cycle, problem, tool)"),
        Variable::string("sdp_policy_file", vr::SDP_POLICY_FILE)
            .parameter(Variability::Fixed)
            .start_string(DEFAULT_SDP_POLICY_FILE)
            .describe("stochastic-DP policy file (strategy 4): absolute, or relative to the FMU's resources folder"),
        Variable::string("sdp_policy_provenance", vr::SDP_POLICY_PROVENANCE)
            .calculated_parameter(Variability::Fixed)
            .describe("where the loaded stochastic-DP policy came from (training cycles, tool)"),
        Variable::real("torque_demand", vr::TORQUE_DEMAND).input().start_real(0.0).unit("N.m").describe("driver's wheel torque demand (negative: braking)"),
        Variable::real("soc", vr::SOC).input().start_real(0.55).unit("1").range(0.0, 1.0).describe("battery state of charge"),
        Variable::real("vehicle_speed", vr::VEHICLE_SPEED).input().start_real(0.0).unit("m/s").display_unit("km/h").range(0.0, 100.0).describe("vehicle speed"),
        Variable::real("wheel_speed_front", vr::WHEEL_SPEED_FRONT).input().start_real(0.0).unit("rad/s").display_unit("rpm").range(-50.0, 1000.0).describe("front axle speed"),
        Variable::real("wheel_speed_rear", vr::WHEEL_SPEED_REAR).input().start_real(0.0).unit("rad/s").display_unit("rpm").range(-50.0, 1000.0).describe("rear axle speed"),
        Variable::real("slip_front", vr::SLIP_FRONT).input().start_real(0.0).unit("1").display_unit("%").range(-1.0, 1e4).describe("front axle longitudinal slip"),
        Variable::real("slip_rear", vr::SLIP_REAR).input().start_real(0.0).unit("1").display_unit("%").range(-1.0, 1e4).describe("rear axle longitudinal slip"),
        Variable::real("rrsr", vr::RRSR).input().start_real(0.5).unit("1").range(-1e4, 1e4).describe("rear rotational speed ratio (thesis eq. 2.15); the regulated slip is |RRSR - 0.5|"),
        Variable::real("tsr", vr::TSR).output().unit("1").describe("torque split ratio: engine torque / total torque at the wheels (thesis 3.29)"),
        Variable::real("tsf", vr::TSF).output().unit("1").describe("torque split factor: front axle torque / total axle torque (thesis 3.38)"),
        Variable::boolean("regen_enable", vr::REGEN_ENABLE).output().describe("regenerative braking allowed"),
        Variable::real("torque_reduction", vr::TORQUE_REDUCTION).output().unit("1").describe("share of the traction demand removed by the stability controller"),
        Variable::real("soc_desired", vr::SOC_DESIRED).output().unit("1").describe("desired SOC from the DP tables"),
        Variable::real("slip_desired", vr::SLIP_DESIRED).output().unit("1").display_unit("%").describe("desired regulated slip |RRSR - 0.5| from the DP tables"),
        Variable::real("tsf_desired", vr::TSF_DESIRED).output().unit("1").describe("the DP's front share from the tables, which the stability controller corrects"),
        Variable::integer("mode", vr::MODE).output().describe("0 standstill, 1 motor only, 2 torque assist, 3 engine only, 4 charging, 5 regenerative braking, 6 mechanical braking"),
        Variable::integer("em_mode", vr::EM_MODE).output().describe("energy manager's mode (thesis Table 4.1): 0 normal, 1 charging, 2 discharging"),
    ]
}

static LOG_CATEGORIES: &[LogCategory] = &[LogCategory {
    name: "logController",
    description: "Table loading and strategy messages of the controller",
}];

/// The model description data.
pub static INFO: ModelInfo = ModelInfo {
    version: Some(env!("CARGO_PKG_VERSION")),
    license: Some("Apache-2.0"),
    // the interface's revision date, fixed here so that builds are reproducible
    generation_date_and_time: Some("2026-12-18T00:00:00Z"),
    log_categories: LOG_CATEGORIES,
    default_experiment: Some(DefaultExperiment {
        start_time: Some(0.0),
        stop_time: Some(10.0),
        tolerance: None,
        step_size: Some(0.01),
    }),
    requires_resources: true,
    ..ModelInfo::new(
        "HevController",
        "HevController",
        "Supervisory controller of a parallel hybrid vehicle: baseline, energy management, stability control and their concurrent design (DP-derived rules)",
        VARIABLES,
    )
};

/// The controller FMU's state: parameters, tables, the strategy state and the last signals.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HevController {
    params: ControllerParams,
    resource_dir: Option<PathBuf>,
    tables_file: String,
    sdp_policy_file: String,
    /// Shared, not copied, by the FMU states taken of this instance; serialized as the tables
    /// themselves.
    tables: Option<Arc<ControllerTables>>,
    /// The stochastic-DP policy of strategies 4 and 5 (about 1 MB), shared like the tables.
    sdp_policy: Option<Arc<SdpPolicy>>,
    tables_error: Option<String>,
    state: ControllerState,
    inputs: ControllerInputs,
    outputs: ControllerOutputs,
    /// `params` passed `ControllerParams::validate` and have not been set since, so a step
    /// need not check them again. Not part of the FMU state: a restored state checks again.
    #[serde(skip)]
    params_valid: bool,
}

fn load_tables(path: &Path) -> Result<ControllerTables, String> {
    let set = TableSet::load(path).map_err(|e| e.to_string())?;
    ControllerTables::from_set(&set).map_err(|e| format!("{}: {e}", path.display()))
}

fn load_sdp_policy(path: &Path) -> Result<SdpPolicy, String> {
    let set = TableSet::load(path).map_err(|e| e.to_string())?;
    SdpPolicy::from_set(&set).map_err(|e| format!("{}: {e}", path.display()))
}

impl HevController {
    fn tables_path(&self, name: &str) -> Result<PathBuf, FmuError> {
        self.resource_path("tables_file", name)
    }

    fn resource_path(&self, parameter: &str, name: &str) -> Result<PathBuf, FmuError> {
        let p = Path::new(name);
        if p.is_absolute() {
            return Ok(p.to_path_buf());
        }
        match &self.resource_dir {
            Some(dir) => Ok(dir.join(p)),
            None => Err(FmuError::error(format!(
                "{parameter} {name:?} is relative but the FMU was instantiated without a resource location"
            ))),
        }
    }

    /// Loads the policy file `name`, logging where it came from.
    fn load_sdp_policy(&mut self, ctx_log: impl Fn(&str), name: &str) -> Result<(), String> {
        let path = self
            .resource_path("sdp_policy_file", name)
            .map_err(|e| e.to_string())?;
        let policy = load_sdp_policy(&path)?;
        ctx_log(&format!("loaded {}: {}", path.display(), policy.provenance));
        self.sdp_policy = Some(Arc::new(policy));
        Ok(())
    }

    /// One controller call over `dt_s` with the strategy's plan.
    fn compute(&mut self, dt_s: f64) -> Result<(), FmuError> {
        let tables = self
            .tables
            .as_deref()
            .ok_or_else(|| FmuError::error("the controller tables are not loaded"))?;
        let plan = Plan::new(self.params.strategy, tables, self.sdp_policy.as_deref())
            .map_err(|e| FmuError::error(e.to_string()))?;
        let (s, o) = controller_step(&self.params, plan, &self.state, &self.inputs, dt_s);
        self.state = s;
        self.outputs = o;
        Ok(())
    }
}

impl FmuModel for HevController {
    fn model_info() -> &'static ModelInfo {
        &INFO
    }

    fn instantiate(ctx: &InstantiateContext<'_>) -> Result<Self, FmuError> {
        let params = ControllerParams::DEFAULT;
        let mut model = Self {
            params,
            resource_dir: ctx.resource_dir().map(Path::to_path_buf),
            tables_file: DEFAULT_TABLES_FILE.to_string(),
            sdp_policy_file: DEFAULT_SDP_POLICY_FILE.to_string(),
            tables: None,
            sdp_policy: None,
            tables_error: None,
            state: ControllerState::new(&params),
            inputs: ControllerInputs::default(),
            outputs: ControllerOutputs {
                tsr: 0.0,
                tsf: params.static_tsf,
                regen_enabled: true,
                torque_reduction: 0.0,
                soc_desired: params.soc_target,
                slip_desired: 0.0,
                tsf_desired: params.static_tsf,
                mode: 0,
                em_mode: EmMode::Normal,
            },
            params_valid: false,
        };
        let path = model.tables_path(DEFAULT_TABLES_FILE)?;
        let tables = load_tables(&path)
            .map_err(|e| FmuError::error(format!("cannot load the controller tables: {e}")))?;
        ctx.log(
            "logController",
            &format!("loaded {}: {}", path.display(), tables.provenance),
        );
        model.tables = Some(Arc::new(tables));
        model
            .load_sdp_policy(|m| ctx.log("logController", m), DEFAULT_SDP_POLICY_FILE)
            .map_err(|e| FmuError::error(format!("cannot load the stochastic-DP policy: {e}")))?;
        Ok(model)
    }

    fn exit_initialization_mode(&mut self, ctx: &Context<'_>) -> Result<(), FmuError> {
        self.params_valid = false;
        self.params
            .validate()
            .map_err(|e| FmuError::error(format!("controller parameters: {e}")))?;
        self.params_valid = true;
        if self.tables_file != DEFAULT_TABLES_FILE {
            let path = self.tables_path(&self.tables_file)?;
            let tables = load_tables(&path)
                .map_err(|e| FmuError::error(format!("tables_file {:?}: {e}", self.tables_file)))?;
            ctx.log(
                "logController",
                &format!("loaded {}: {}", path.display(), tables.provenance),
            );
            self.tables = Some(Arc::new(tables));
        }
        if self.sdp_policy_file != DEFAULT_SDP_POLICY_FILE {
            let name = self.sdp_policy_file.clone();
            self.load_sdp_policy(|m| ctx.log("logController", m), &name)
                .map_err(|e| FmuError::error(format!("sdp_policy_file {name:?}: {e}")))?;
        }
        self.state = ControllerState::new(&self.params);
        // Outputs at the start, from the initial inputs, so the first plant step is commanded.
        self.compute(0.0)
    }

    fn do_step(&mut self, ctx: &Context<'_>, _t: f64, h: f64) -> Result<StepOutcome, FmuError> {
        if !self.params_valid {
            if let Err(e) = self.params.validate() {
                return Err(FmuError::error(format!("controller parameters: {e}")));
            }
            self.params_valid = true;
        }
        let _ = ctx;
        self.compute(h)?;
        Ok(StepOutcome::Complete)
    }

    fn get_real(&self, vr: u32) -> Result<f64, FmuError> {
        if let Some(v) = parameter_value(&self.params, vr) {
            return Ok(v);
        }
        let i = &self.inputs;
        let o = &self.outputs;
        Ok(match vr {
            vr::TORQUE_DEMAND => i.torque_demand_nm,
            vr::SOC => i.soc,
            vr::VEHICLE_SPEED => i.vehicle_speed_m_per_s,
            vr::WHEEL_SPEED_FRONT => i.wheel_speed_front_rad_s,
            vr::WHEEL_SPEED_REAR => i.wheel_speed_rear_rad_s,
            vr::SLIP_FRONT => i.slip_front,
            vr::SLIP_REAR => i.slip_rear,
            vr::RRSR => i.rrsr,
            vr::TSR => o.tsr,
            vr::TSF => o.tsf,
            vr::TORQUE_REDUCTION => o.torque_reduction,
            vr::SOC_DESIRED => o.soc_desired,
            vr::SLIP_DESIRED => o.slip_desired,
            vr::TSF_DESIRED => o.tsf_desired,
            _ => match RULE_VRS.iter().position(|&r| r == vr) {
                Some(i) => self.state.rule_active_s[i],
                None => return Err(FmuError::unknown_value_reference("Real", vr)),
            },
        })
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), FmuError> {
        // (the glue has checked the value against the variable)
        if set_parameter(&mut self.params, vr, value) {
            self.params_valid = false;
            return Ok(());
        }
        let i = &mut self.inputs;
        match vr {
            vr::TORQUE_DEMAND => i.torque_demand_nm = value,
            vr::SOC => i.soc = value,
            vr::VEHICLE_SPEED => i.vehicle_speed_m_per_s = value,
            vr::WHEEL_SPEED_FRONT => i.wheel_speed_front_rad_s = value,
            vr::WHEEL_SPEED_REAR => i.wheel_speed_rear_rad_s = value,
            vr::SLIP_FRONT => i.slip_front = value,
            vr::SLIP_REAR => i.slip_rear = value,
            vr::RRSR => i.rrsr = value,
            _ => return Err(FmuError::unknown_value_reference("Real", vr)),
        }
        Ok(())
    }

    fn get_integer(&self, vr: u32) -> Result<i32, FmuError> {
        match vr {
            vr::STRATEGY => Ok(self.params.strategy as i32),
            vr::RULE_SET => Ok(self.params.rule_set as i32),
            vr::MODE => Ok(self.outputs.mode),
            vr::EM_MODE => Ok(self.outputs.em_mode as i32),
            _ => Err(FmuError::unknown_value_reference("Integer", vr)),
        }
    }

    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), FmuError> {
        match vr {
            vr::STRATEGY | vr::RULE_SET => {
                let v = INFO
                    .variable(BaseType::Integer, vr)
                    .ok_or_else(|| FmuError::unknown_value_reference("Integer", vr))?;
                // The declared range is the enumeration's codes: a value inside it converts.
                let checked = check_integer_value(v, value)?;
                let invalid = |e: hev_control::ParamsError| FmuError::error(e.to_string());
                if vr == vr::STRATEGY {
                    self.params.strategy = Strategy::try_from(checked).map_err(invalid)?;
                } else {
                    self.params.rule_set = RuleSet::try_from(checked).map_err(invalid)?;
                }
                self.params_valid = false;
                Ok(())
            }
            _ => Err(FmuError::unknown_value_reference("Integer", vr)),
        }
    }

    fn get_boolean(&self, vr: u32) -> Result<bool, FmuError> {
        match vr {
            vr::REGEN_ENABLE => Ok(self.outputs.regen_enabled),
            _ => Err(FmuError::unknown_value_reference("Boolean", vr)),
        }
    }

    fn get_string(&self, vr: u32) -> Result<String, FmuError> {
        match vr {
            vr::TABLES_FILE => Ok(self.tables_file.clone()),
            vr::TABLES_PROVENANCE => Ok(self
                .tables
                .as_ref()
                .map(|t| t.provenance.clone())
                .unwrap_or_default()),
            vr::SDP_POLICY_FILE => Ok(self.sdp_policy_file.clone()),
            vr::SDP_POLICY_PROVENANCE => Ok(self
                .sdp_policy
                .as_ref()
                .map(|p| p.provenance.clone())
                .unwrap_or_default()),
            _ => Err(FmuError::unknown_value_reference("String", vr)),
        }
    }

    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), FmuError> {
        match vr {
            vr::TABLES_FILE => {
                if value.trim().is_empty() {
                    return Err(FmuError::error("tables_file must not be empty"));
                }
                self.tables_file = value.to_string();
                Ok(())
            }
            vr::SDP_POLICY_FILE => {
                if value.trim().is_empty() {
                    return Err(FmuError::error("sdp_policy_file must not be empty"));
                }
                self.sdp_policy_file = value.to_string();
                Ok(())
            }
            _ => Err(FmuError::unknown_value_reference("String", vr)),
        }
    }
}

fmi2_export::export_fmu!(HevController);
