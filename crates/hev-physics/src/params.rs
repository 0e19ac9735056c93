//! Vehicle parameters: the TOML file format (unit-suffixed names, so a parameter file documents
//! itself) and its validation into a [`Vehicle`] that every model function reads: its
//! components, each built by its own constructor in its module (e.g.
//! [`crate::engine::Engine::new`]), which checks that component's fields.
//!
//! The default vehicle (`data/vehicle/default.toml`) is compiled in; [`Vehicle::from_toml_path`]
//! loads another one. Loading checks every field (finite, positive where it must be, tables
//! monotone and of matching length) and names the offending field in the error.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::battery::Battery;
use crate::brakes::Brakes;
use crate::chassis::Chassis;
use crate::driveline::{FinalDrive, Gearbox, TransferCase};
use crate::driver::Driver;
use crate::engine::Engine;
use crate::motor::Motor;
use crate::tyre::Tyre;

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

/// A validated vehicle: each component with its parameters and what is derived from them once
/// (tables, masses, static loads, the tyre curve's peak), each validated by its own constructor
/// when the vehicle is built. A component's equations are methods on it; what needs several
/// components takes `&Vehicle`.
///
/// Its serde form is its [`VehicleParams`]: deserializing validates them and derives the rest
/// again with [`Vehicle::new`], a pure function of the parameters, so a vehicle read back is
/// the one written, bit for bit, and an invalid one is refused with the [`ParamError`] naming
/// the field.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "VehicleParams", into = "VehicleParams")]
pub struct Vehicle {
    /// The parameter-file format the vehicle was read from.
    pub format_version: u32,
    /// The vehicle's name.
    pub name: String,
    /// Body, masses, axle geometry and road load.
    pub chassis: Chassis,
    /// The tyres' force curve.
    pub tyre: Tyre,
    /// The combustion engine.
    pub engine: Engine,
    /// The electric motor with its inverter.
    pub motor: Motor,
    /// The traction battery.
    pub battery: Battery,
    /// The gearbox and its shift schedule.
    pub gearbox: Gearbox,
    /// The front and rear final drives.
    pub final_drive: FinalDrive,
    /// The transfer case's clutch.
    pub transfer_case: TransferCase,
    /// The friction brakes.
    pub brakes: Brakes,
    /// The driver model.
    pub driver: Driver,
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

impl TryFrom<VehicleParams> for Vehicle {
    type Error = ParamError;

    fn try_from(params: VehicleParams) -> Result<Self, ParamError> {
        Self::new(params)
    }
}

impl From<Vehicle> for VehicleParams {
    fn from(vehicle: Vehicle) -> Self {
        Self {
            format_version: vehicle.format_version,
            name: vehicle.name,
            chassis: vehicle.chassis.params,
            tyre: vehicle.tyre.params,
            engine: vehicle.engine.params,
            motor: vehicle.motor.params,
            battery: vehicle.battery.params,
            gearbox: vehicle.gearbox.params,
            final_drive: vehicle.final_drive.params,
            transfer_case: vehicle.transfer_case.params,
            brakes: vehicle.brakes.params,
            driver: vehicle.driver.params,
        }
    }
}

impl Vehicle {
    /// The default vehicle (compiled in).
    ///
    /// ```
    /// let veh = hev_physics::Vehicle::default_vehicle();
    /// assert!(veh.chassis.mass_kg > 1400.0 && veh.chassis.mass_kg < 1700.0);
    /// ```
    pub fn default_vehicle() -> Self {
        Self::from_toml_str(DEFAULT_VEHICLE_TOML, "data/vehicle/default.toml")
            .expect("the compiled-in default vehicle is valid (checked by tests)")
    }

    /// Parses and validates a parameter file's text; `source_name` appears in errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, ParamError> {
        let params: VehicleParams = toml::from_str(text).map_err(|e| ParamError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
        Self::new(params)
    }

    /// Reads, parses and validates a parameter file.
    pub fn from_toml_path(path: &Path) -> Result<Self, ParamError> {
        let text = std::fs::read_to_string(path).map_err(|e| ParamError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Validates the parameters, component by component in the file's order, and derives the
    /// tables and constants.
    pub fn new(params: VehicleParams) -> Result<Self, ParamError> {
        if params.format_version != PARAMS_FORMAT_VERSION {
            return Err(ParamError::invalid(
                "format_version",
                format!(
                    "this version reads format {PARAMS_FORMAT_VERSION}, the file has {}",
                    params.format_version
                ),
            ));
        }
        let VehicleParams {
            format_version,
            name,
            chassis,
            tyre,
            engine,
            motor,
            battery,
            gearbox,
            final_drive,
            transfer_case,
            brakes,
            driver,
        } = params;
        // The test mass includes the pack's, derived from the battery's parameters (which are
        // checked after the chassis's, as the file orders them).
        let chassis = Chassis::new(
            chassis,
            engine.mass_kg,
            Battery::pack_mass_kg(&battery),
            motor.mass_kg,
        )?;
        let tyre = Tyre::new(tyre)?;
        let engine = Engine::new(engine)?;
        let motor = Motor::new(motor)?;
        let battery = Battery::new(battery)?;
        let gearbox = Gearbox::new(gearbox)?;
        let final_drive = FinalDrive::new(final_drive)?;
        let transfer_case = TransferCase::new(transfer_case, chassis.static_front_share)?;
        let brakes = Brakes::new(brakes)?;
        let driver = Driver::new(driver)?;
        Ok(Self {
            format_version,
            name,
            chassis,
            tyre,
            engine,
            motor,
            battery,
            gearbox,
            final_drive,
            transfer_case,
            brakes,
            driver,
        })
    }

    /// Shaft (engine/motor) speed per wheel speed in `gear`: gearbox ratio x final drive ratio.
    pub fn overall_ratio(&self, gear: u8) -> f64 {
        self.gearbox.gear_ratio(gear) * self.final_drive.params.ratio
    }

    /// Rotational inertia on the engine/motor shaft, kg m^2 (the engine only when coupled).
    pub fn shaft_inertia_kg_m2(&self, engine_coupled: bool) -> f64 {
        self.motor.params.inertia_kg_m2
            + self.gearbox.params.inertia_kg_m2
            + if engine_coupled {
                self.engine.params.inertia_kg_m2
            } else {
                0.0
            }
    }

    /// Mass equivalent of all rotating parts plus the vehicle in `gear`, kg (for feed-forward).
    pub fn equivalent_mass_kg(&self, gear: u8, engine_coupled: bool) -> f64 {
        let r = self.chassis.params.wheel_radius_m;
        let g = self.overall_ratio(gear);
        self.chassis.mass_kg
            + (2.0 * self.chassis.axle_inertia_kg_m2()
                + self.shaft_inertia_kg_m2(engine_coupled) * g * g)
                / (r * r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_vehicle_loads_and_has_the_documented_mass() {
        let v = Vehicle::default_vehicle();
        // 800 body + 250 engine + 172.8 pack + 45 motor + 200 rest + 80 driver
        assert!(
            (v.battery.mass_kg - 172.84).abs() < 0.01,
            "{}",
            v.battery.mass_kg
        );
        assert!(
            (v.chassis.mass_kg - 1547.84).abs() < 0.01,
            "{}",
            v.chassis.mass_kg
        );
        assert!((v.chassis.static_front_share - 1.6 / 2.7).abs() < 1e-12);
        // 444.4 W/kg x 172.8 kg
        assert!(
            (v.battery.discharge_power_max_w - 76_810.0).abs() < 10.0,
            "{}",
            v.battery.discharge_power_max_w
        );
    }

    fn default_text() -> String {
        DEFAULT_VEHICLE_TOML.to_string()
    }

    #[test]
    fn unknown_field_is_named() {
        let text = default_text().replace(
            "body_mass_kg = 800.0",
            "body_mass_kg = 800.0\nbody_mas_kg = 1.0",
        );
        let e = Vehicle::from_toml_str(&text, "x.toml").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("x.toml") && msg.contains("body_mas_kg"),
            "{msg}"
        );
    }

    #[test]
    fn out_of_range_value_names_the_field() {
        let text = default_text().replace("cg_to_front_axle_m = 1.10", "cg_to_front_axle_m = 3.10");
        let e = Vehicle::from_toml_str(&text, "x.toml").unwrap_err();
        assert!(e.to_string().contains("chassis.cg_to_front_axle_m"), "{e}");
        let text = default_text().replace("ratio = 3.9", "ratio = -3.9");
        let e = Vehicle::from_toml_str(&text, "x.toml").unwrap_err();
        assert!(e.to_string().contains("final_drive.ratio"), "{e}");
        let text = default_text().replace(
            "ratios = [3.45, 1.94, 1.29, 0.97, 0.75]",
            "ratios = [3.45, 1.94, 2.29, 0.97, 0.75]",
        );
        let e = Vehicle::from_toml_str(&text, "x.toml").unwrap_err();
        assert!(e.to_string().contains("gearbox.ratios"), "{e}");
    }

    #[test]
    fn wrong_type_and_missing_field_are_parse_errors_with_position() {
        let text = default_text().replace("wheelbase_m = 2.70", "wheelbase_m = \"long\"");
        let e = Vehicle::from_toml_str(&text, "x.toml").unwrap_err();
        assert!(matches!(e, ParamError::Parse { .. }), "{e}");
        assert!(e.to_string().contains("wheelbase_m"), "{e}");
        let text = default_text().replace("wheelbase_m = 2.70\n", "");
        let e = Vehicle::from_toml_str(&text, "x.toml").unwrap_err();
        assert!(e.to_string().contains("wheelbase_m"), "{e}");
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let e = Vehicle::from_toml_path(Path::new("/nonexistent/vehicle.toml")).unwrap_err();
        assert!(matches!(e, ParamError::Io { .. }), "{e}");
        assert!(e.to_string().contains("/nonexistent/vehicle.toml"));
    }

    #[test]
    fn the_serde_form_is_the_parameters_and_reading_it_validates_them() {
        let v = Vehicle::default_vehicle();
        let text = serde_json::to_string(&v).unwrap();
        let params = VehicleParams::from(v.clone());
        assert_eq!(text, serde_json::to_string(&params).unwrap());
        let back: Vehicle = serde_json::from_str(&text).unwrap();
        assert_eq!(VehicleParams::from(back.clone()), params);
        assert_eq!(back.chassis.mass_kg.to_bits(), v.chassis.mass_kg.to_bits());
        assert_eq!(
            back.transfer_case.default_tsf.to_bits(),
            v.transfer_case.default_tsf.to_bits()
        );
        let mut params = params;
        params.chassis.wheelbase_m = -2.7;
        let e = serde_json::from_str::<Vehicle>(&serde_json::to_string(&params).unwrap())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("parameter chassis.wheelbase_m: must be > 0"),
            "{e}"
        );
    }

    #[test]
    fn components_are_checked_in_the_file_order() {
        let mut params = VehicleParams::from(Vehicle::default_vehicle());
        params.battery.capacity_ah = -1.0;
        params.engine.mass_kg = -1.0;
        let e = Vehicle::new(params.clone()).unwrap_err().to_string();
        assert!(e.contains("engine.mass_kg"), "{e}");
        params.chassis.body_mass_kg = -1.0;
        let e = Vehicle::new(params).unwrap_err().to_string();
        assert!(e.contains("chassis.body_mass_kg"), "{e}");
    }

    #[test]
    fn bad_map_row_is_named() {
        let text = default_text().replacen("  [0.1635,", "  [0.1635, 0.2,", 1);
        let e = Vehicle::from_toml_str(&text, "x.toml").unwrap_err();
        assert!(e.to_string().contains("engine.fuel_map"), "{e}");
    }
}
