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
    Context, FmuError, FmuModel, InstantiateContext, LogCategory, ModelInfo, StepOutcome,
    Variability,
};
use hev_control::{
    ControllerInputs, ControllerOutputs, ControllerParams, ControllerState, ControllerTables, Plan,
    RuleSet, SdpPolicy, Strategy, controller_step, ranges,
};
use hev_tables::TableSet;
use serde::{Deserialize, Serialize};

/// Default table file, relative to the FMU's resources folder.
pub const DEFAULT_TABLES_FILE: &str = "tables.json";
/// Default stochastic-DP policy file, relative to the FMU's resources folder.
pub const DEFAULT_SDP_POLICY_FILE: &str = "sdp_policy.json";

/// Start values of the parameters.
const DEFAULT: ControllerParams = ControllerParams::DEFAULT;

fmi2_export::fmu_variables! {
    /// The variable table: the one source of the model description.
    pub static VARIABLES;
    /// Value references, per base type, named as the variables.
    pub mod vr;
    /// Get/set of the variables.
    mod access for HevController(m, value);
    variables {
        // --- parameters: start values from `ControllerParams::DEFAULT` ---------------------------
        real soc_diff_cr = 0
            .parameter(Variability::Tunable).start_real(DEFAULT.soc_diff_cr)
            .unit("1").bounded(ranges::soc_diff_cr)
            .describe("EM-only threshold on |SOC - SOC_desired| (thesis Table 4.2's role; tuned, rule_set 1 for the thesis's)"),
            get m.params.soc_diff_cr, set m.params_mut().soc_diff_cr = value;
        real soc_diff_cr1 = 1
            .parameter(Variability::Tunable).start_real(DEFAULT.soc_diff_cr1)
            .unit("1").bounded(ranges::soc_diff_cr1)
            .describe("concurrent threshold while the regulated slip is above slip_cr"),
            get m.params.soc_diff_cr1, set m.params_mut().soc_diff_cr1 = value;
        real soc_diff_cr2 = 2
            .parameter(Variability::Tunable).start_real(DEFAULT.soc_diff_cr2)
            .unit("1").bounded(ranges::soc_diff_cr2)
            .describe("concurrent threshold while the regulated slip is at or below slip_cr"),
            get m.params.soc_diff_cr2, set m.params_mut().soc_diff_cr2 = value;
        real slip_cr = 3
            .parameter(Variability::Tunable).start_real(DEFAULT.slip_cr)
            .unit("1").bounded(ranges::slip_cr)
            .describe("critical regulated slip |RRSR - 0.5| (thesis eq. 2.16): above it the VSC reduces traction torque"),
            get m.params.slip_cr, set m.params_mut().slip_cr = value;
        real em_period_s = 4
            .parameter(Variability::Fixed).start_real(DEFAULT.em_period_s)
            .unit("s").bounded(ranges::em_period_s)
            .describe("period of the energy-management task (slower than the stability controller)"),
            get m.params.em_period_s, set m.params_mut().em_period_s = value;
        real vsc_kp = 5
            .parameter(Variability::Tunable).start_real(DEFAULT.vsc_kp)
            .unit("1").bounded(ranges::vsc_kp)
            .describe("stability controller: TSF shift per unit regulated-slip error"),
            get m.params.vsc_kp, set m.params_mut().vsc_kp = value;
        real vsc_ki = 6
            .parameter(Variability::Tunable).start_real(DEFAULT.vsc_ki)
            .unit("1/s").bounded(ranges::vsc_ki)
            .describe("stability controller: TSF shift per unit regulated-slip error and second"),
            get m.params.vsc_ki, set m.params_mut().vsc_ki = value;
        real vsc_max_shift = 7
            .parameter(Variability::Tunable).start_real(DEFAULT.vsc_max_shift)
            .unit("1").bounded(ranges::vsc_max_shift)
            .describe("largest TSF shift away from the DP's split"),
            get m.params.vsc_max_shift, set m.params_mut().vsc_max_shift = value;
        real torque_reduction_gain = 8
            .parameter(Variability::Tunable).start_real(DEFAULT.torque_reduction_gain)
            .unit("1").bounded(ranges::torque_reduction_gain)
            .describe("traction torque reduction per unit regulated slip above slip_cr"),
            get m.params.torque_reduction_gain, set m.params_mut().torque_reduction_gain = value;
        real torque_reduction_max = 9
            .parameter(Variability::Tunable).start_real(DEFAULT.torque_reduction_max)
            .unit("1").bounded(ranges::torque_reduction_max)
            .describe("largest traction torque reduction (share of the demand)"),
            get m.params.torque_reduction_max, set m.params_mut().torque_reduction_max = value;
        real static_tsf = 10
            .parameter(Variability::Tunable).start_real(DEFAULT.static_tsf)
            .unit("1").bounded(ranges::static_tsf)
            .describe("front share when no stability control acts (static axle load share)"),
            get m.params.static_tsf, set m.params_mut().static_tsf = value;
        real soc_target = 11
            .parameter(Variability::Tunable).start_real(DEFAULT.soc_target)
            .unit("1").bounded(ranges::soc_target)
            .describe("SOC the baseline sustains"),
            get m.params.soc_target, set m.params_mut().soc_target = value;
        real soc_min = 12
            .parameter(Variability::Tunable).start_real(DEFAULT.soc_min)
            .unit("1").bounded(ranges::soc_min)
            .describe("SOC floor: below it the engine runs (every strategy but the SDP)"),
            get m.params.soc_min, set m.params_mut().soc_min = value;
        real regen_soc_max = 13
            .parameter(Variability::Tunable).start_real(DEFAULT.regen_soc_max)
            .unit("1").bounded(ranges::regen_soc_max)
            .describe("SOC above which regeneration stops"),
            get m.params.regen_soc_max, set m.params_mut().regen_soc_max = value;
        real engine_off_power_w = 14
            .parameter(Variability::Tunable).start_real(DEFAULT.engine_off_power_w)
            .unit("W").bounded(ranges::engine_off_power_w)
            .describe("wheel power below which the engine may stop"),
            get m.params.engine_off_power_w, set m.params_mut().engine_off_power_w = value;
        real engine_on_power_w = 15
            .parameter(Variability::Tunable).start_real(DEFAULT.engine_on_power_w)
            .unit("W").bounded(ranges::engine_on_power_w)
            .describe("wheel power above which the engine starts"),
            get m.params.engine_on_power_w, set m.params_mut().engine_on_power_w = value;
        real ev_speed_max_m_per_s = 16
            .parameter(Variability::Tunable).start_real(DEFAULT.ev_speed_max_m_per_s)
            .unit("m/s").bounded(ranges::ev_speed_max_m_per_s)
            .describe("speed above which the engine always runs"),
            get m.params.ev_speed_max_m_per_s, set m.params_mut().ev_speed_max_m_per_s = value;
        real engine_min_on_s = 24
            .parameter(Variability::Tunable).start_real(DEFAULT.engine_min_on_s)
            .unit("s").bounded(ranges::engine_min_on_s)
            .describe("shortest time the engine runs once started, unless the car stops or brakes hard"),
            get m.params.engine_min_on_s, set m.params_mut().engine_min_on_s = value;
        real coast_torque_nm = 25
            .parameter(Variability::Tunable).start_real(DEFAULT.coast_torque_nm)
            .unit("N.m").bounded(ranges::coast_torque_nm)
            .describe("braking demand below which a running engine stays on (coasting)"),
            get m.params.coast_torque_nm, set m.params_mut().coast_torque_nm = value;
        real sdp_hysteresis = 26
            .parameter(Variability::Tunable).start_real(DEFAULT.sdp_hysteresis)
            .unit("1").bounded(ranges::sdp_hysteresis)
            .describe("stochastic-DP policy: the engine starts where the policy's interpolated engine-on share reaches 0.5 + this and stops at 0.5 - this"),
            get m.params.sdp_hysteresis, set m.params_mut().sdp_hysteresis = value;
        real assist_power_w = 17
            .parameter(Variability::Tunable).start_real(DEFAULT.assist_power_w)
            .unit("W").bounded(ranges::assist_power_w)
            .describe("wheel power above which the motor assists"),
            get m.params.assist_power_w, set m.params_mut().assist_power_w = value;
        real assist_tsr = 18
            .parameter(Variability::Tunable).start_real(DEFAULT.assist_tsr)
            .unit("1").bounded(ranges::assist_tsr)
            .describe("TSR while the motor assists"),
            get m.params.assist_tsr, set m.params_mut().assist_tsr = value;
        real charge_gain = 19
            .parameter(Variability::Tunable).start_real(DEFAULT.charge_gain)
            .unit("1").bounded(ranges::charge_gain)
            .describe("load-point shift: TSR = 1 + gain (soc_target - SOC)"),
            get m.params.charge_gain, set m.params_mut().charge_gain = value;
        real tsr_shift_min = 20
            .parameter(Variability::Tunable).start_real(DEFAULT.tsr_shift_min)
            .unit("1").bounded(ranges::tsr_shift_min)
            .describe("smallest TSR of the load-point shift"),
            get m.params.tsr_shift_min, set m.params_mut().tsr_shift_min = value;
        real tsr_shift_max = 21
            .parameter(Variability::Tunable).start_real(DEFAULT.tsr_shift_max)
            .unit("1").bounded(ranges::tsr_shift_max)
            .describe("largest TSR of the load-point shift"),
            get m.params.tsr_shift_max, set m.params_mut().tsr_shift_max = value;
        real charging_mode_tsr = 22
            .parameter(Variability::Tunable).start_real(DEFAULT.charging_mode_tsr)
            .unit("1").bounded(ranges::charging_mode_tsr)
            .describe("TSR in the energy manager's charging mode"),
            get m.params.charging_mode_tsr, set m.params_mut().charging_mode_tsr = value;
        real discharge_ev_power_w = 23
            .parameter(Variability::Tunable).start_real(DEFAULT.discharge_ev_power_w)
            .unit("W").bounded(ranges::discharge_ev_power_w)
            .describe("wheel power the motor alone covers in the discharging mode"),
            get m.params.discharge_ev_power_w, set m.params_mut().discharge_ev_power_w = value;
        real em_hysteresis = 27
            .parameter(Variability::Tunable).start_real(DEFAULT.em_hysteresis)
            .unit("1").bounded(ranges::em_hysteresis)
            .describe("EM's DP rules: the engine starts where the interpolated engine-on share of the DP's steps reaches 0.5 + this and stops at 0.5 - this"),
            get m.params.em_hysteresis, set m.params_mut().em_hysteresis = value;
        // --- the rules' active times, in `hev_control::RULES` order (index into `rule_active_s`)
        real rule_active_em_charging = 300
            .output().unit("s")
            .describe("time the energy manager was in its charging mode (thesis Table 4.1)"),
            get m.state.rule_active_s[0];
        real rule_active_em_discharging = 301
            .output().unit("s")
            .describe("time the energy manager was in its discharging mode (thesis Table 4.1)"),
            get m.state.rule_active_s[1];
        real rule_active_mechanical_braking = 302
            .output().unit("s")
            .describe("time spent braking with regeneration disabled by the discharging mode"),
            get m.state.rule_active_s[2];
        real rule_active_cr1_high_slip = 303
            .output().unit("s")
            .describe("concurrent: time the regulated slip was above slip_cr, so the energy manager compared with soc_diff_cr1"),
            get m.state.rule_active_s[3];
        real rule_active_torque_reduction = 304
            .output().unit("s")
            .describe("time the stability controller reduced the traction torque"),
            get m.state.rule_active_s[4];
        real rule_active_cross_ev = 305
            .output().unit("s")
            .describe("concurrent cross rule: time a torque reduction switched an engine-only drive to the motor"),
            get m.state.rule_active_s[5];
        real rule_active_cross_regen = 306
            .output().unit("s")
            .describe("concurrent cross rule: time high slip while braking enabled regeneration"),
            get m.state.rule_active_s[6];
        // --- the rest ---------------------------------------------------------------------------
        integer strategy = 0
            .parameter(Variability::Fixed).start_integer(0).integer_range(0, 5)
            .describe("0 baseline, 1 EM only, 2 VSC only, 3 concurrent, 4 stochastic-DP policy, 5 concurrent with the stochastic-DP energy manager"),
            get m.params.strategy as i32,
            // (the glue has checked the value against the range, the enumeration's codes)
            set m.params_mut().strategy = Strategy::try_from(value).map_err(invalid_parameter)?;
        integer rule_set = 3
            .parameter(Variability::Fixed).start_integer(0).integer_range(0, 1)
            .describe("thresholds: 0 the tuned parameters, 1 the thesis's (Table 4.2: 0.15, 0.15, 0.13, 0.03)"),
            get m.params.rule_set as i32,
            set m.params_mut().rule_set = RuleSet::try_from(value).map_err(invalid_parameter)?;
        string tables_file = 0
            .parameter(Variability::Fixed).start_string(DEFAULT_TABLES_FILE)
            .describe("DP-derived table file: absolute, or relative to the FMU's resources folder"),
            get m.tables_file.clone(), set m.tables_file = non_empty("tables_file", value)?;
        string tables_provenance = 1
            .calculated_parameter(Variability::Fixed)
            .describe("where the loaded tables came from (cycle, problem, tool)"),
            get m.tables.as_ref().map(|t| t.provenance.clone()).unwrap_or_default();
        string sdp_policy_file = 2
            .parameter(Variability::Fixed).start_string(DEFAULT_SDP_POLICY_FILE)
            .describe("stochastic-DP policy file (strategy 4): absolute, or relative to the FMU's resources folder"),
            get m.sdp_policy_file.clone(),
            set m.sdp_policy_file = non_empty("sdp_policy_file", value)?;
        string sdp_policy_provenance = 3
            .calculated_parameter(Variability::Fixed)
            .describe("where the loaded stochastic-DP policy came from (training cycles, tool)"),
            get m.sdp_policy.as_ref().map(|p| p.provenance.clone()).unwrap_or_default();
        real torque_demand = 100
            .input().start_real(0.0).unit("N.m")
            .describe("driver's wheel torque demand (negative: braking)"),
            get m.inputs.torque_demand_nm, set m.inputs.torque_demand_nm = value;
        real soc = 101
            .input().start_real(0.55).unit("1").range(0.0, 1.0)
            .describe("battery state of charge"),
            get m.inputs.soc, set m.inputs.soc = value;
        real vehicle_speed = 102
            .input().start_real(0.0).unit("m/s").display_unit("km/h").range(0.0, 100.0)
            .describe("vehicle speed"),
            get m.inputs.vehicle_speed_m_per_s, set m.inputs.vehicle_speed_m_per_s = value;
        real wheel_speed_front = 103
            .input().start_real(0.0).unit("rad/s").display_unit("rpm").range(-50.0, 1000.0)
            .describe("front axle speed"),
            get m.inputs.wheel_speed_front_rad_s, set m.inputs.wheel_speed_front_rad_s = value;
        real wheel_speed_rear = 104
            .input().start_real(0.0).unit("rad/s").display_unit("rpm").range(-50.0, 1000.0)
            .describe("rear axle speed"),
            get m.inputs.wheel_speed_rear_rad_s, set m.inputs.wheel_speed_rear_rad_s = value;
        real slip_front = 105
            .input().start_real(0.0).unit("1").display_unit("%").range(-1.0, 1e4)
            .describe("front axle longitudinal slip"),
            get m.inputs.slip_front, set m.inputs.slip_front = value;
        real slip_rear = 106
            .input().start_real(0.0).unit("1").display_unit("%").range(-1.0, 1e4)
            .describe("rear axle longitudinal slip"),
            get m.inputs.slip_rear, set m.inputs.slip_rear = value;
        real rrsr = 107
            .input().start_real(0.5).unit("1").range(-1e4, 1e4)
            .describe("rear rotational speed ratio (thesis eq. 2.15); the regulated slip is |RRSR - 0.5|"),
            get m.inputs.rrsr, set m.inputs.rrsr = value;
        real tsr = 200
            .output().unit("1")
            .describe("torque split ratio: engine torque / total torque at the wheels (thesis 3.29)"),
            get m.outputs.tsr;
        real tsf = 201
            .output().unit("1")
            .describe("torque split factor: front axle torque / total axle torque (thesis 3.38)"),
            get m.outputs.tsf;
        boolean regen_enable = 0
            .output()
            .describe("regenerative braking allowed"),
            get m.outputs.regen_enabled;
        real torque_reduction = 202
            .output().unit("1")
            .describe("share of the traction demand removed by the stability controller"),
            get m.outputs.torque_reduction;
        real soc_desired = 203
            .output().unit("1")
            .describe("desired SOC from the DP tables"),
            get m.outputs.soc_desired;
        real slip_desired = 204
            .output().unit("1").display_unit("%")
            .describe("desired regulated slip |RRSR - 0.5| from the DP tables"),
            get m.outputs.slip_desired;
        real tsf_desired = 205
            .output().unit("1")
            .describe("the DP's front share from the tables, which the stability controller corrects"),
            get m.outputs.tsf_desired;
        integer mode = 1
            .output()
            .describe("0 standstill, 1 motor only, 2 torque assist, 3 engine only, 4 charging, 5 regenerative braking, 6 mechanical braking"),
            get m.outputs.mode.code();
        integer em_mode = 2
            .output()
            .describe("energy manager's mode (thesis Table 4.1): 0 normal, 1 charging, 2 discharging"),
            get m.outputs.em_mode as i32;
    }
}

/// The rules' active-time outputs, `rule_active_<rule>`, with their value references, in table
/// order, which is `hev_control::RULES` order (a test checks it).
pub fn rule_outputs() -> Vec<(&'static str, u32)> {
    VARIABLES
        .iter()
        .filter(|v| v.name.starts_with("rule_active_"))
        .map(|v| (v.name, v.value_reference))
        .collect()
}

fn invalid_parameter(e: hev_control::ParamsError) -> FmuError {
    FmuError::error(e.to_string())
}

/// A file-name parameter's value, refused when blank.
fn non_empty(parameter: &str, value: &str) -> Result<String, FmuError> {
    if value.trim().is_empty() {
        return Err(FmuError::error(format!("{parameter} must not be empty")));
    }
    Ok(value.to_string())
}

static LOG_CATEGORIES: &[LogCategory] = &[LogCategory {
    name: "logController",
    description: "Table loading and strategy messages of the controller",
}];

/// The model description data.
pub static INFO: ModelInfo = ModelInfo {
    log_categories: LOG_CATEGORIES,
    requires_resources: true,
    ..ModelInfo::new(
        "HevController",
        "HevController",
        "Supervisory controller of a parallel hybrid vehicle: baseline, energy management, stability control and their concurrent design (DP-derived rules)",
        VARIABLES,
    )
    // the interface's revision date, fixed here so that builds are reproducible
    .released(env!("CARGO_PKG_VERSION"), "Apache-2.0", "2026-12-18T00:00:00Z")
    .fixed_step_experiment(10.0, 0.01)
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
    /// A controller with the default parameters and no tables or policy loaded yet.
    fn without_tables(resource_dir: Option<PathBuf>) -> Self {
        let params = ControllerParams::DEFAULT;
        Self {
            params,
            resource_dir,
            tables_file: DEFAULT_TABLES_FILE.to_string(),
            sdp_policy_file: DEFAULT_SDP_POLICY_FILE.to_string(),
            tables: None,
            sdp_policy: None,
            tables_error: None,
            state: ControllerState::new(&params),
            inputs: ControllerInputs::default(),
            outputs: ControllerOutputs::at_rest(&params),
            params_valid: false,
        }
    }

    /// The parameters, for a change: they must pass `ControllerParams::validate` again.
    fn params_mut(&mut self) -> &mut ControllerParams {
        self.params_valid = false;
        &mut self.params
    }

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
        let mut model = Self::without_tables(ctx.resource_dir().map(Path::to_path_buf));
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

    fmi2_export::fmu_access_methods!(access: get_real, set_real, get_integer, set_integer);
    fmi2_export::fmu_access_methods!(access: get_boolean, get_string, set_string);
}

fmi2_export::export_fmu!(HevController);

#[cfg(test)]
mod tests {
    use super::*;

    /// A controller without tables: enough for the accessors.
    fn controller() -> HevController {
        HevController {
            params_valid: true,
            ..HevController::without_tables(None)
        }
    }

    #[test]
    fn each_rule_output_reads_its_own_rule() {
        let mut c = controller();
        for (i, t) in c.state.rule_active_s.iter_mut().enumerate() {
            *t = 10.0 + i as f64;
        }
        let rules = rule_outputs();
        assert_eq!(rules.len(), c.state.rule_active_s.len());
        for (i, (name, vr)) in rules.into_iter().enumerate() {
            assert_eq!(c.get_real(vr), Ok(10.0 + i as f64), "{name}");
        }
    }

    #[test]
    fn parameter_sets_ask_for_a_new_validation_and_input_sets_do_not() {
        let mut c = controller();
        assert_eq!(c.set_real(vr::real::soc, 0.4), Ok(()));
        assert!(c.params_valid, "an input leaves the parameters checked");
        assert_eq!(c.get_real(vr::real::soc), Ok(0.4));
        assert_eq!(c.set_real(vr::real::slip_cr, 0.2), Ok(()));
        assert!(!c.params_valid);
        assert_eq!(c.get_real(vr::real::slip_cr), Ok(0.2));
        c.params_valid = true;
        assert_eq!(c.set_integer(vr::integer::strategy, 3), Ok(()));
        assert!(!c.params_valid);
        assert_eq!(c.get_integer(vr::integer::strategy), Ok(3));
        assert!(c.set_string(vr::string::tables_file, " ").is_err());
        assert_eq!(
            c.get_string(vr::string::tables_file).as_deref(),
            Ok("tables.json")
        );
        assert!(c.get_real(999).is_err() && c.set_real(vr::real::tsr, 1.0).is_err());
    }
}
