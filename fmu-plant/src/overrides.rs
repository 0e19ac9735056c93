//! The vehicle overrides: FMU parameters that replace a field of the vehicle file, one row
//! each (the parameter, the field, what it is). From the rows come [`VEHICLE_OVERRIDES`], the
//! slots [`crate::setup`] writes the values into, [`OVERRIDE_COUNT`] and the parameters'
//! descriptions in the variable table ([`crate::variables`]).

use hev_physics::params::VehicleParams;

/// One FMU parameter that overrides a field of the vehicle file.
pub struct VehicleOverride {
    /// Name of the FMU parameter (Real), as the variable table declares it.
    pub name: &'static str,
    /// Dotted path of the parameter-file field, as in `ParamError` messages.
    pub field: &'static str,
    /// The field in the parameters.
    pub slot: fn(&mut VehicleParams) -> &mut f64,
}

/// Declares the vehicle overrides, one row each: the FMU parameter (a Real of the variable
/// table, which gives its value reference, unit and range), the vehicle-file field it
/// overrides, and what the field is. From the rows come [`VEHICLE_OVERRIDES`] (parameter name,
/// field path and slot), [`OVERRIDE_COUNT`] and `override_doc!(name)`, the parameter's
/// description naming the field.
macro_rules! vehicle_overrides {
    ($($name:ident => $($field:ident).+: $what:literal;)+) => {
        /// Number of vehicle overrides.
        pub const OVERRIDE_COUNT: usize = [$(stringify!($name)),+].len();

        /// The overrides, in the order of `setup::Overrides::values_si`. Each is
        /// applied when its FMU parameter is not 0 (0 means "the vehicle file's value", the
        /// convention the parameter file itself uses for `transfer_case.static_front_share`).
        pub static VEHICLE_OVERRIDES: [VehicleOverride; OVERRIDE_COUNT] = [$(
            VehicleOverride {
                name: stringify!($name),
                field: stringify!($($field).+),
                slot: |p| &mut p.$($field).+,
            },
        )+];

        /// The description of an override parameter.
        macro_rules! override_doc {$(
            ($name) => {
                concat!(
                    $what,
                    "; overrides ",
                    stringify!($($field).+),
                    " of the vehicle file; 0 keeps the file's value"
                )
            };
        )+}
        pub(crate) use override_doc;
    };
}

vehicle_overrides! {
    body_mass => chassis.body_mass_kg:
        "body mass (test mass = body + engine + pack + motor + rest + driver)";
    driver_mass => chassis.driver_mass_kg:
        "driver and payload mass";
    drag_area => chassis.drag_area_m2:
        "aerodynamic drag area Cd*A";
    rolling_resistance => chassis.rolling_resistance_coeff:
        "rolling resistance coefficient";
    final_drive_ratio => final_drive.ratio:
        "final drive ratio, front and rear";
    transfer_case_response_time => transfer_case.response_time_s:
        "time constant of the transfer-case clutch following a TSF command";
    coolant_temperature_init => engine.thermal.initial_coolant_temperature_k:
        "engine coolant temperature at the start (cold start below the thermostat temperature)";
    battery_temperature_init => battery.thermal.initial_temperature_k:
        "battery pack temperature at the start";
    ambient_temperature => battery.thermal.ambient_temperature_k:
        "ambient temperature seen by the pack and the engine";
}

/// Index of the override of the FMU parameter `name` in [`VEHICLE_OVERRIDES`].
pub fn index_of(name: &str) -> Option<usize> {
    VEHICLE_OVERRIDES.iter().position(|o| o.name == name)
}
