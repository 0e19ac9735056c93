//! Vehicle parameters: the TOML file format (unit-suffixed names, so a parameter file documents
//! itself) and its validation into a [`Vehicle`] that every model function reads.
//!
//! The default vehicle (`data/vehicle/default.toml`) is compiled in; [`Vehicle::from_toml_path`]
//! loads another one. Loading checks every field (finite, positive where it must be, tables
//! monotone and of matching length) and names the offending field in the error.

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::maps::{Table1, Table2};
use crate::tyre::{MagicFormula, TyreTable};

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

/// A validated vehicle: the parameters plus everything derived from them once (tables, masses,
/// static loads, the tyre curve's peak). Every model function takes `&Vehicle`.
///
/// Its serde form is its [`VehicleParams`]: deserializing validates them and derives the rest
/// again with [`Vehicle::new`], a pure function of the parameters, so a vehicle read back is
/// the one written, bit for bit, and an invalid one is refused with the [`ParamError`] naming
/// the field.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "VehicleParams", into = "VehicleParams")]
pub struct Vehicle {
    /// The parameters as loaded.
    pub params: VehicleParams,
    /// Battery pack mass from its energy and the energy density, kg.
    pub battery_mass_kg: f64,
    /// Test mass: body + engine + pack + motor + rest + driver, kg.
    pub mass_kg: f64,
    /// Static front axle load share, l2 / l.
    pub static_front_share: f64,
    /// Front-share used when no TSF is given (parameter, or the static load share).
    pub default_tsf: f64,
    /// Battery discharge power limit from the power density, W.
    pub discharge_power_max_w: f64,
    /// Battery charge capacity, C (A s).
    pub capacity_c: f64,
    /// Tyre curve.
    pub tyre: MagicFormula,
    /// The tyre curve tabulated for the plant's internal steps (192 KiB, shared by the clones
    /// an FMU state makes).
    pub tyre_table: Arc<TyreTable>,
    /// Engine full-load torque over speed.
    pub engine_max_torque: Table1,
    /// Lowest value of the engine's full-load curve, N*m.
    pub engine_min_full_load_torque_nm: f64,
    /// Engine motored drag torque over speed.
    pub engine_drag_torque: Table1,
    /// Hot-engine fuel rate over (speed, brake torque), g/s.
    pub fuel_map: Table2,
    /// Motor + inverter loss over (speed, torque), W.
    pub motor_loss: Table2,
    /// Battery discharge resistance over SOC at 25 degC.
    pub discharge_resistance: Table1,
    /// Battery charge resistance over SOC at 25 degC.
    pub charge_resistance: Table1,
    /// Battery power-limit factor over pack temperature.
    pub battery_power_factor: Table1,
}

fn finite(field: &str, v: f64) -> Result<f64, ParamError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ParamError::invalid(
            field,
            format!("must be finite, is {v}"),
        ))
    }
}

fn positive(field: &str, v: f64) -> Result<f64, ParamError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(ParamError::invalid(field, format!("must be > 0, is {v}")))
    }
}

fn non_negative(field: &str, v: f64) -> Result<f64, ParamError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(ParamError::invalid(field, format!("must be >= 0, is {v}")))
    }
}

fn within(field: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ParamError> {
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

/// Checks the chassis's parameters.
fn check_chassis(c: &ChassisParams) -> Result<(), ParamError> {
    positive("chassis.body_mass_kg", c.body_mass_kg)?;
    non_negative("chassis.rest_mass_kg", c.rest_mass_kg)?;
    non_negative("chassis.driver_mass_kg", c.driver_mass_kg)?;
    positive("chassis.wheelbase_m", c.wheelbase_m)?;
    if !(c.cg_to_front_axle_m > 0.0 && c.cg_to_front_axle_m < c.wheelbase_m) {
        return Err(ParamError::invalid(
            "chassis.cg_to_front_axle_m",
            format!(
                "must lie between the axles (0, {}), is {}",
                c.wheelbase_m, c.cg_to_front_axle_m
            ),
        ));
    }
    within("chassis.cg_height_m", c.cg_height_m, 0.05, 2.0)?;
    non_negative("chassis.drag_area_m2", c.drag_area_m2)?;
    positive("chassis.air_density_kg_per_m3", c.air_density_kg_per_m3)?;
    within(
        "chassis.rolling_resistance_coeff",
        c.rolling_resistance_coeff,
        0.0,
        0.1,
    )?;
    within("chassis.wheel_radius_m", c.wheel_radius_m, 0.1, 1.0)?;
    positive("chassis.wheel_inertia_kg_m2", c.wheel_inertia_kg_m2)?;
    within("chassis.gravity_m_per_s2", c.gravity_m_per_s2, 9.0, 10.5)?;
    Ok(())
}

/// Checks the tyre's parameters and builds its curve.
fn tyre_curve(t: &TyreParams) -> Result<MagicFormula, ParamError> {
    let tyre = MagicFormula::new(t.stiffness_factor_b, t.shape_factor_c, t.curvature_factor_e)?;
    within(
        "tyre.regen_adhesion_fraction",
        t.regen_adhesion_fraction,
        0.0,
        1.0,
    )?;
    within(
        "tyre.slip_speed_floor_m_per_s",
        t.slip_speed_floor_m_per_s,
        0.01,
        5.0,
    )?;
    Ok(tyre)
}

/// Checks the engine's parameters and builds its full-load and drag curves and fuel map.
fn engine_tables(e: &EngineParams) -> Result<(Table1, Table1, Table2), ParamError> {
    positive("engine.mass_kg", e.mass_kg)?;
    positive("engine.displacement_l", e.displacement_l)?;
    positive("engine.peak_power_w", e.peak_power_w)?;
    positive("engine.inertia_kg_m2", e.inertia_kg_m2)?;
    positive("engine.idle_speed_rad_s", e.idle_speed_rad_s)?;
    if e.max_speed_rad_s <= e.idle_speed_rad_s || !e.max_speed_rad_s.is_finite() {
        return Err(ParamError::invalid(
            "engine.max_speed_rad_s",
            "must exceed engine.idle_speed_rad_s",
        ));
    }
    within(
        "engine.fuel_cutoff_speed_rad_s",
        e.fuel_cutoff_speed_rad_s,
        e.idle_speed_rad_s,
        e.max_speed_rad_s,
    )?;
    non_negative("engine.idle_fuel_rate_g_per_s", e.idle_fuel_rate_g_per_s)?;
    within(
        "engine.fuel_lower_heating_value_j_per_kg",
        e.fuel_lower_heating_value_j_per_kg,
        1e7,
        1.5e8,
    )?;
    within(
        "engine.fuel_density_kg_per_l",
        e.fuel_density_kg_per_l,
        0.5,
        1.0,
    )?;
    let engine_max_torque = Table1::new(
        "engine.max_torque_nm",
        e.torque_curve_speed_rad_s.clone(),
        e.max_torque_nm.clone(),
    )?;
    if engine_max_torque.ys().iter().any(|&t| t <= 0.0) {
        return Err(ParamError::invalid(
            "engine.max_torque_nm",
            "every value must be > 0",
        ));
    }
    let engine_drag_torque = Table1::new(
        "engine.drag_curve",
        e.drag_curve.speed_rad_s.clone(),
        e.drag_curve.torque_nm.clone(),
    )?;
    if engine_drag_torque.ys().iter().any(|&t| t < 0.0) {
        return Err(ParamError::invalid(
            "engine.drag_curve.torque_nm",
            "drag torques are magnitudes, must be >= 0",
        ));
    }
    let fuel_map = Table2::new(
        "engine.fuel_map.fuel_rate_g_per_s",
        e.fuel_map.speed_rad_s.clone(),
        e.fuel_map.torque_nm.clone(),
        &e.fuel_map.fuel_rate_g_per_s,
    )?;
    if fuel_map.value_range().0 < 0.0 {
        return Err(ParamError::invalid(
            "engine.fuel_map.fuel_rate_g_per_s",
            "fuel rates must be >= 0",
        ));
    }
    let th = &e.thermal;
    positive(
        "engine.thermal.coolant_heat_capacity_j_per_k",
        th.coolant_heat_capacity_j_per_k,
    )?;
    within(
        "engine.thermal.loss_share_to_coolant",
        th.loss_share_to_coolant,
        0.0,
        1.0,
    )?;
    within(
        "engine.thermal.thermostat_temperature_k",
        th.thermostat_temperature_k,
        300.0,
        400.0,
    )?;
    non_negative(
        "engine.thermal.radiator_conductance_w_per_k",
        th.radiator_conductance_w_per_k,
    )?;
    non_negative(
        "engine.thermal.ambient_conductance_w_per_k",
        th.ambient_conductance_w_per_k,
    )?;
    within(
        "engine.thermal.cold_fuel_penalty",
        th.cold_fuel_penalty,
        0.0,
        2.0,
    )?;
    within(
        "engine.thermal.initial_coolant_temperature_k",
        th.initial_coolant_temperature_k,
        230.0,
        400.0,
    )?;
    Ok((engine_max_torque, engine_drag_torque, fuel_map))
}

/// Checks the motor's parameters and builds its loss map.
fn motor_loss_table(m: &MotorParams) -> Result<Table2, ParamError> {
    positive("motor.mass_kg", m.mass_kg)?;
    positive("motor.peak_power_w", m.peak_power_w)?;
    positive("motor.peak_torque_nm", m.peak_torque_nm)?;
    positive("motor.max_current_a", m.max_current_a)?;
    positive("motor.max_speed_rad_s", m.max_speed_rad_s)?;
    within(
        "motor.continuous_power_w",
        m.continuous_power_w,
        1.0,
        m.peak_power_w,
    )?;
    within(
        "motor.continuous_torque_nm",
        m.continuous_torque_nm,
        1.0,
        m.peak_torque_nm,
    )?;
    positive("motor.inertia_kg_m2", m.inertia_kg_m2)?;
    positive(
        "motor.heat_index_time_constant_s",
        m.heat_index_time_constant_s,
    )?;
    within(
        "motor.simplified_heat_index",
        m.simplified_heat_index,
        0.0,
        1.0,
    )?;
    let motor_loss = Table2::new(
        "motor.loss_map.loss_w",
        m.loss_map.speed_rad_s.clone(),
        m.loss_map.torque_nm.clone(),
        &m.loss_map.loss_w,
    )?;
    if motor_loss.value_range().0 < 0.0 {
        return Err(ParamError::invalid(
            "motor.loss_map.loss_w",
            "losses must be >= 0",
        ));
    }
    if *m.loss_map.torque_nm.first().unwrap_or(&0.0) > -m.peak_torque_nm + 1e-9
        || *m.loss_map.torque_nm.last().unwrap_or(&0.0) < m.peak_torque_nm - 1e-9
    {
        return Err(ParamError::invalid(
            "motor.loss_map.torque_nm",
            format!(
                "must cover -{0}..{0} N*m (motor.peak_torque_nm)",
                m.peak_torque_nm
            ),
        ));
    }
    Ok(motor_loss)
}

/// Checks the battery's parameters and builds its discharge and charge resistances and its
/// power-limit factor over temperature.
fn battery_tables(b: &BatteryParams) -> Result<(Table1, Table1, Table1), ParamError> {
    if b.modules == 0 {
        return Err(ParamError::invalid("battery.modules", "must be >= 1"));
    }
    positive(
        "battery.module_nominal_voltage_v",
        b.module_nominal_voltage_v,
    )?;
    positive("battery.capacity_ah", b.capacity_ah)?;
    positive(
        "battery.energy_density_wh_per_kg",
        b.energy_density_wh_per_kg,
    )?;
    positive("battery.power_density_w_per_kg", b.power_density_w_per_kg)?;
    positive(
        "battery.open_circuit_voltage_min_v",
        b.open_circuit_voltage_min_v,
    )?;
    if b.open_circuit_voltage_max_v <= b.open_circuit_voltage_min_v
        || !b.open_circuit_voltage_max_v.is_finite()
    {
        return Err(ParamError::invalid(
            "battery.open_circuit_voltage_max_v",
            "must exceed battery.open_circuit_voltage_min_v",
        ));
    }
    positive("battery.charge_power_max_w", b.charge_power_max_w)?;
    positive("battery.discharge_current_max_a", b.discharge_current_max_a)?;
    positive("battery.charge_current_max_a", b.charge_current_max_a)?;
    within(
        "battery.charge_coulombic_efficiency",
        b.charge_coulombic_efficiency,
        0.5,
        1.0,
    )?;
    let discharge_resistance = Table1::new(
        "battery.discharge_resistance_ohm",
        b.resistance_soc.clone(),
        b.discharge_resistance_ohm.clone(),
    )?;
    let charge_resistance = Table1::new(
        "battery.charge_resistance_ohm",
        b.resistance_soc.clone(),
        b.charge_resistance_ohm.clone(),
    )?;
    for (field, tab) in [
        ("battery.discharge_resistance_ohm", &discharge_resistance),
        ("battery.charge_resistance_ohm", &charge_resistance),
    ] {
        if tab.ys().iter().any(|&r| r <= 0.0) {
            return Err(ParamError::invalid(field, "resistances must be > 0"));
        }
    }
    within("battery.soc_hard_min", b.soc_hard_min, 0.0, 0.5)?;
    within("battery.soc_hard_max", b.soc_hard_max, 0.5, 1.0)?;
    non_negative("battery.aux_power_w", b.aux_power_w)?;
    let bt = &b.thermal;
    positive(
        "battery.thermal.heat_capacity_j_per_k",
        bt.heat_capacity_j_per_k,
    )?;
    non_negative(
        "battery.thermal.cooling_conductance_w_per_k",
        bt.cooling_conductance_w_per_k,
    )?;
    within(
        "battery.thermal.ambient_temperature_k",
        bt.ambient_temperature_k,
        230.0,
        330.0,
    )?;
    within(
        "battery.thermal.initial_temperature_k",
        bt.initial_temperature_k,
        230.0,
        340.0,
    )?;
    non_negative(
        "battery.thermal.resistance_activation_k",
        bt.resistance_activation_k,
    )?;
    let battery_power_factor = Table1::new(
        "battery.thermal.power_limit_factor",
        bt.power_limit_temperature_k.clone(),
        bt.power_limit_factor.clone(),
    )?;
    if battery_power_factor
        .ys()
        .iter()
        .any(|&f| !(0.0..=1.0).contains(&f))
    {
        return Err(ParamError::invalid(
            "battery.thermal.power_limit_factor",
            "factors must be in [0, 1]",
        ));
    }
    Ok((
        discharge_resistance,
        charge_resistance,
        battery_power_factor,
    ))
}

/// Checks the gearbox's parameters and its shift schedule.
fn check_gearbox(g: &GearboxParams) -> Result<(), ParamError> {
    if g.ratios.is_empty() || g.ratios.len() > 10 {
        return Err(ParamError::invalid(
            "gearbox.ratios",
            "needs 1 to 10 forward gears",
        ));
    }
    for (i, &r) in g.ratios.iter().enumerate() {
        positive(&format!("gearbox.ratios[{}]", i + 1), r)?;
    }
    if g.ratios.windows(2).any(|w| w[1] >= w[0]) {
        return Err(ParamError::invalid(
            "gearbox.ratios",
            "ratios must decrease from first to top gear",
        ));
    }
    non_negative("gearbox.loss_torque_nm", g.loss_torque_nm)?;
    non_negative("gearbox.neutral_loss_torque_nm", g.neutral_loss_torque_nm)?;
    positive("gearbox.inertia_kg_m2", g.inertia_kg_m2)?;
    let shifts = g.ratios.len() - 1;
    for (field, v) in [
        ("gearbox.upshift_speed_m_per_s", &g.upshift_speed_m_per_s),
        (
            "gearbox.downshift_speed_m_per_s",
            &g.downshift_speed_m_per_s,
        ),
    ] {
        if v.len() != shifts {
            return Err(ParamError::invalid(
                field,
                format!("needs {shifts} entries (one per shift), has {}", v.len()),
            ));
        }
        if v.windows(2).any(|w| w[1] <= w[0]) || v.iter().any(|x| !x.is_finite() || *x <= 0.0) {
            return Err(ParamError::invalid(
                field,
                "speeds must be positive and increase",
            ));
        }
    }
    for i in 0..shifts {
        if g.downshift_speed_m_per_s[i] >= g.upshift_speed_m_per_s[i] {
            return Err(ParamError::invalid(
                "gearbox.downshift_speed_m_per_s",
                format!(
                    "entry {} must be below the matching upshift speed (hysteresis)",
                    i + 1
                ),
            ));
        }
    }
    within(
        "gearbox.standstill_speed_m_per_s",
        g.standstill_speed_m_per_s,
        0.0,
        1.0,
    )?;
    Ok(())
}

/// Checks the final drives', the transfer case's, the brakes' and the driver's parameters.
fn check_final_drive_to_driver(p: &VehicleParams) -> Result<(), ParamError> {
    positive("final_drive.ratio", p.final_drive.ratio)?;
    non_negative("final_drive.loss_torque_nm", p.final_drive.loss_torque_nm)?;
    within(
        "transfer_case.response_time_s",
        p.transfer_case.response_time_s,
        1e-3,
        10.0,
    )?;
    within(
        "transfer_case.static_front_share",
        p.transfer_case.static_front_share,
        0.0,
        1.0,
    )?;
    positive(
        "brakes.max_torque_per_axle_nm",
        p.brakes.max_torque_per_axle_nm,
    )?;
    non_negative(
        "driver.proportional_gain_n_per_m_per_s",
        p.driver.proportional_gain_n_per_m_per_s,
    )?;
    non_negative(
        "driver.integral_gain_n_per_m",
        p.driver.integral_gain_n_per_m,
    )?;
    non_negative("driver.integral_limit_n", p.driver.integral_limit_n)?;
    Ok(())
}

impl TryFrom<VehicleParams> for Vehicle {
    type Error = ParamError;

    fn try_from(params: VehicleParams) -> Result<Self, ParamError> {
        Self::new(params)
    }
}

impl From<Vehicle> for VehicleParams {
    fn from(vehicle: Vehicle) -> Self {
        vehicle.params
    }
}

impl Vehicle {
    /// The default vehicle (compiled in).
    ///
    /// ```
    /// let veh = hev_physics::Vehicle::default_vehicle();
    /// assert!(veh.mass_kg > 1400.0 && veh.mass_kg < 1700.0);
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

    /// Validates parameters and derives the tables and constants.
    pub fn new(params: VehicleParams) -> Result<Self, ParamError> {
        let p = &params;
        if p.format_version != PARAMS_FORMAT_VERSION {
            return Err(ParamError::invalid(
                "format_version",
                format!(
                    "this version reads format {PARAMS_FORMAT_VERSION}, the file has {}",
                    p.format_version
                ),
            ));
        }
        let c = &p.chassis;
        check_chassis(c)?;
        let tyre = tyre_curve(&p.tyre)?;
        let e = &p.engine;
        let (engine_max_torque, engine_drag_torque, fuel_map) = engine_tables(e)?;
        let m = &p.motor;
        let motor_loss = motor_loss_table(m)?;
        let b = &p.battery;
        let (discharge_resistance, charge_resistance, battery_power_factor) = battery_tables(b)?;
        check_gearbox(&p.gearbox)?;
        check_final_drive_to_driver(p)?;

        let pack_energy_wh = b.modules as f64 * b.module_nominal_voltage_v * b.capacity_ah;
        let battery_mass_kg = pack_energy_wh / b.energy_density_wh_per_kg;
        let mass_kg = c.body_mass_kg
            + e.mass_kg
            + battery_mass_kg
            + m.mass_kg
            + c.rest_mass_kg
            + c.driver_mass_kg;
        let static_front_share = (c.wheelbase_m - c.cg_to_front_axle_m) / c.wheelbase_m;
        let default_tsf = if p.transfer_case.static_front_share > 0.0 {
            p.transfer_case.static_front_share
        } else {
            static_front_share
        };
        Ok(Self {
            battery_mass_kg,
            mass_kg,
            static_front_share,
            default_tsf,
            discharge_power_max_w: b.power_density_w_per_kg * battery_mass_kg,
            capacity_c: b.capacity_ah * 3600.0,
            tyre,
            tyre_table: Arc::new(TyreTable::new(tyre)),
            engine_min_full_load_torque_nm: engine_max_torque
                .ys()
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
            engine_max_torque,
            engine_drag_torque,
            fuel_map,
            motor_loss,
            discharge_resistance,
            charge_resistance,
            battery_power_factor,
            params,
        })
    }

    /// Number of forward gears.
    pub fn gear_count(&self) -> u8 {
        self.params.gearbox.ratios.len() as u8
    }

    /// Gearbox ratio of `gear` (1-based); 0 in neutral.
    pub fn gear_ratio(&self, gear: u8) -> f64 {
        if gear == 0 {
            0.0
        } else {
            self.params.gearbox.ratios
                [(gear as usize - 1).min(self.params.gearbox.ratios.len() - 1)]
        }
    }

    /// Shaft (engine/motor) speed per wheel speed in `gear`: gearbox ratio x final drive ratio.
    pub fn overall_ratio(&self, gear: u8) -> f64 {
        self.gear_ratio(gear) * self.params.final_drive.ratio
    }

    /// Rotational inertia on the engine/motor shaft, kg m^2 (the engine only when coupled).
    pub fn shaft_inertia_kg_m2(&self, engine_coupled: bool) -> f64 {
        let p = &self.params;
        p.motor.inertia_kg_m2
            + p.gearbox.inertia_kg_m2
            + if engine_coupled {
                p.engine.inertia_kg_m2
            } else {
                0.0
            }
    }

    /// Inertia of one axle (two wheels), kg m^2.
    pub fn axle_inertia_kg_m2(&self) -> f64 {
        2.0 * self.params.chassis.wheel_inertia_kg_m2
    }

    /// Mass equivalent of all rotating parts plus the vehicle in `gear`, kg (for feed-forward).
    pub fn equivalent_mass_kg(&self, gear: u8, engine_coupled: bool) -> f64 {
        let r = self.params.chassis.wheel_radius_m;
        let g = self.overall_ratio(gear);
        self.mass_kg
            + (2.0 * self.axle_inertia_kg_m2() + self.shaft_inertia_kg_m2(engine_coupled) * g * g)
                / (r * r)
    }

    /// Fuel mass to volume, l per kg.
    pub fn litres_per_kg(&self) -> f64 {
        1.0 / self.params.engine.fuel_density_kg_per_l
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
            (v.battery_mass_kg - 172.84).abs() < 0.01,
            "{}",
            v.battery_mass_kg
        );
        assert!((v.mass_kg - 1547.84).abs() < 0.01, "{}", v.mass_kg);
        assert!((v.static_front_share - 1.6 / 2.7).abs() < 1e-12);
        // 444.4 W/kg x 172.8 kg
        assert!(
            (v.discharge_power_max_w - 76_810.0).abs() < 10.0,
            "{}",
            v.discharge_power_max_w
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
        assert_eq!(text, serde_json::to_string(&v.params).unwrap());
        let back: Vehicle = serde_json::from_str(&text).unwrap();
        assert_eq!(back.params, v.params);
        assert_eq!(back.mass_kg.to_bits(), v.mass_kg.to_bits());
        assert_eq!(back.default_tsf.to_bits(), v.default_tsf.to_bits());
        let mut params = v.params.clone();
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
    fn bad_map_row_is_named() {
        let text = default_text().replacen("  [0.1635,", "  [0.1635, 0.2,", 1);
        let e = Vehicle::from_toml_str(&text, "x.toml").unwrap_err();
        assert!(e.to_string().contains("engine.fuel_map"), "{e}");
    }
}
