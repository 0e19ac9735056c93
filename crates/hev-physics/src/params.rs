//! Vehicle parameters: the TOML file format (unit-suffixed names, so a parameter file documents
//! itself), its errors and the field checks that each component's constructor applies to its
//! own group (e.g. [`crate::engine::Engine::new`]); [`crate::vehicle::Vehicle::new`] assembles
//! the validated components.
//!
//! Loading checks every field (finite, positive where it must be, tables monotone and of
//! matching length) and names the offending field in the error.

use serde::{Deserialize, Serialize};

/// The default vehicle's parameter file, compiled in.
pub const DEFAULT_VEHICLE_TOML: &str = include_str!("../../../data/vehicle/default.toml");

/// The parameter-file format this version reads.
pub const PARAMS_FORMAT_VERSION: u32 = 1;

/// A parameter-file problem, naming the field (dotted TOML path) or the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A field has a value the model cannot use.
    #[error("parameter {field}: {reason}")]
    Invalid {
        /// Dotted path of the field, e.g. `engine.max_torque_nm`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The file is not valid TOML or does not match the format (unknown or missing field, wrong type).
    #[error("parameter file {source_name}: {message}")]
    Parse {
        /// File name or other description of where the text came from.
        source_name: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// The file could not be read.
    #[error("parameter file {path}: {message}")]
    Io {
        /// The path given.
        path: String,
        /// The operating system's message.
        message: String,
    },
}

impl ParamError {
    /// An [`ParamError::Invalid`] for `field`.
    pub fn invalid(field: &str, reason: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.to_string(),
            reason: reason.into(),
        }
    }
}

/// The parameter file, as written (see `data/vehicle/default.toml` for the meaning of each field).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct VehicleParams {
    pub format_version: u32,
    pub name: String,
    pub chassis: ChassisParams,
    pub tyre: TyreParams,
    pub engine: EngineParams,
    pub motor: MotorParams,
    pub battery: BatteryParams,
    pub gearbox: GearboxParams,
    pub final_drive: FinalDriveParams,
    pub transfer_case: TransferCaseParams,
    pub brakes: BrakeParams,
    pub driver: DriverParams,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ChassisParams {
    pub body_mass_kg: f64,
    pub rest_mass_kg: f64,
    pub driver_mass_kg: f64,
    pub wheelbase_m: f64,
    pub cg_to_front_axle_m: f64,
    pub cg_height_m: f64,
    pub drag_area_m2: f64,
    pub air_density_kg_per_m3: f64,
    pub rolling_resistance_coeff: f64,
    pub wheel_radius_m: f64,
    pub wheel_inertia_kg_m2: f64,
    pub gravity_m_per_s2: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct TyreParams {
    pub stiffness_factor_b: f64,
    pub shape_factor_c: f64,
    pub curvature_factor_e: f64,
    pub regen_adhesion_fraction: f64,
    pub slip_speed_floor_m_per_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct EngineParams {
    pub mass_kg: f64,
    pub displacement_l: f64,
    pub peak_power_w: f64,
    pub inertia_kg_m2: f64,
    pub idle_speed_rad_s: f64,
    pub max_speed_rad_s: f64,
    pub fuel_cutoff_speed_rad_s: f64,
    pub idle_fuel_rate_g_per_s: f64,
    pub fuel_lower_heating_value_j_per_kg: f64,
    pub fuel_density_kg_per_l: f64,
    pub torque_curve_speed_rad_s: Vec<f64>,
    pub max_torque_nm: Vec<f64>,
    pub thermal: EngineThermalParams,
    pub drag_curve: CurveParams,
    pub fuel_map: FuelMapParams,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct EngineThermalParams {
    pub coolant_heat_capacity_j_per_k: f64,
    pub loss_share_to_coolant: f64,
    pub thermostat_temperature_k: f64,
    pub radiator_conductance_w_per_k: f64,
    pub ambient_conductance_w_per_k: f64,
    pub cold_fuel_penalty: f64,
    pub initial_coolant_temperature_k: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct CurveParams {
    pub speed_rad_s: Vec<f64>,
    pub torque_nm: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FuelMapParams {
    pub speed_rad_s: Vec<f64>,
    pub torque_nm: Vec<f64>,
    pub fuel_rate_g_per_s: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct MotorParams {
    pub mass_kg: f64,
    pub peak_power_w: f64,
    pub peak_torque_nm: f64,
    pub max_current_a: f64,
    pub max_speed_rad_s: f64,
    pub continuous_power_w: f64,
    pub continuous_torque_nm: f64,
    pub inertia_kg_m2: f64,
    pub heat_index_time_constant_s: f64,
    pub simplified_heat_index: f64,
    pub loss_map: LossMapParams,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct LossMapParams {
    pub speed_rad_s: Vec<f64>,
    pub torque_nm: Vec<f64>,
    pub loss_w: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct BatteryParams {
    pub modules: u32,
    pub module_nominal_voltage_v: f64,
    pub capacity_ah: f64,
    pub energy_density_wh_per_kg: f64,
    pub power_density_w_per_kg: f64,
    pub open_circuit_voltage_min_v: f64,
    pub open_circuit_voltage_max_v: f64,
    pub charge_power_max_w: f64,
    pub discharge_current_max_a: f64,
    pub charge_current_max_a: f64,
    pub charge_coulombic_efficiency: f64,
    pub resistance_soc: Vec<f64>,
    pub discharge_resistance_ohm: Vec<f64>,
    pub charge_resistance_ohm: Vec<f64>,
    pub soc_hard_min: f64,
    pub soc_hard_max: f64,
    pub aux_power_w: f64,
    pub thermal: BatteryThermalParams,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct BatteryThermalParams {
    pub heat_capacity_j_per_k: f64,
    pub cooling_conductance_w_per_k: f64,
    pub ambient_temperature_k: f64,
    pub initial_temperature_k: f64,
    pub resistance_activation_k: f64,
    pub power_limit_temperature_k: Vec<f64>,
    pub power_limit_factor: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct GearboxParams {
    pub ratios: Vec<f64>,
    pub loss_torque_nm: f64,
    pub neutral_loss_torque_nm: f64,
    pub inertia_kg_m2: f64,
    pub upshift_speed_m_per_s: Vec<f64>,
    pub downshift_speed_m_per_s: Vec<f64>,
    pub standstill_speed_m_per_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FinalDriveParams {
    pub ratio: f64,
    pub loss_torque_nm: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct TransferCaseParams {
    pub response_time_s: f64,
    pub static_front_share: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct BrakeParams {
    pub max_torque_per_axle_nm: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct DriverParams {
    pub proportional_gain_n_per_m_per_s: f64,
    pub integral_gain_n_per_m: f64,
    pub integral_limit_n: f64,
}

/// Checks fields of one parameter group in the order written, each error naming
/// `<group>.<field>` as the file spells it: one line per rule (`positive`, `non_negative`,
/// `finite` or `within(lo, hi)`) with the fields it applies to.
///
/// `check_fields!(m in "motor" { positive: mass_kg, peak_power_w; within(0.0, 1.0): share; });`
macro_rules! check_fields {
    ($group:ident in $prefix:literal {
        $($rule:ident $(($($bound:expr),+))?: $($field:ident),+;)+
    }) => {
        $($crate::params::check_fields!(@rule $group $prefix $rule [$($($bound),+)?] $($field),+);)+
    };
    (@rule $group:ident $prefix:literal $rule:ident [$($bound:expr),*] $field:ident $(, $rest:ident)*) => {
        $crate::params::$rule(concat!($prefix, ".", stringify!($field)), $group.$field $(, $bound)*)?;
        $crate::params::check_fields!(@rule $group $prefix $rule [$($bound),*] $($rest),*);
    };
    (@rule $group:ident $prefix:literal $rule:ident [$($bound:expr),*]) => {};
}
pub(crate) use check_fields;

/// `v` if it is finite, else an error naming `field`.
pub(crate) fn finite(field: &str, v: f64) -> Result<f64, ParamError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ParamError::invalid(
            field,
            format!("must be finite, is {v}"),
        ))
    }
}

/// `v` if it is finite and > 0, else an error naming `field`.
pub(crate) fn positive(field: &str, v: f64) -> Result<f64, ParamError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(ParamError::invalid(field, format!("must be > 0, is {v}")))
    }
}

/// `v` if it is finite and >= 0, else an error naming `field`.
pub(crate) fn non_negative(field: &str, v: f64) -> Result<f64, ParamError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(ParamError::invalid(field, format!("must be >= 0, is {v}")))
    }
}

/// `v` if it is finite and in `[lo, hi]`, else an error naming `field`.
pub(crate) fn within(field: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ParamError> {
    finite(field, v)?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(ParamError::invalid(
            field,
            format!("must be in [{lo}, {hi}], is {v}"),
        ))
    }
}
