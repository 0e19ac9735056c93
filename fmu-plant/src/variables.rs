//! The variable table of `HevPlant`: the one description of the FMU's interface. The model
//! description (`modelDescription/HevPlant.xml`), the GUID, the glue's set checks, the
//! documentation page and the table in `docs/fmu-interface.md` are all generated from
//! [`VARIABLES`] and [`INFO`].
//!
//! Value references are unique per base type (FMI allows Real 1 and Integer 1 side by side);
//! [`vr`] names them.

use fmi2_export::{
    DefaultExperiment, Exponents, LogCategory, ModelInfo, UnitDefinition, Variability, Variable,
};

/// Value references, per base type.
pub mod vr {
    /// `fmi2Real` value references.
    pub mod real {
        // (0 was the independent variable `time`, dropped: see `VARIABLES`)
        // parameters
        /// Road friction where the cycle has no `mu` column.
        pub const MU: u32 = 1;
        /// Initial state of charge.
        pub const SOC_INIT: u32 = 2;
        /// Override of `chassis.body_mass_kg`.
        pub const BODY_MASS: u32 = 3;
        /// Override of `chassis.driver_mass_kg`.
        pub const DRIVER_MASS: u32 = 4;
        /// Override of `chassis.drag_area_m2`.
        pub const DRAG_AREA: u32 = 5;
        /// Override of `chassis.rolling_resistance_coeff`.
        pub const ROLLING_RESISTANCE: u32 = 6;
        /// Override of `final_drive.ratio`.
        pub const FINAL_DRIVE_RATIO: u32 = 7;
        /// Override of `transfer_case.response_time_s`.
        pub const TRANSFER_CASE_RESPONSE_TIME: u32 = 8;
        /// Override of `engine.thermal.initial_coolant_temperature_k`.
        pub const COOLANT_TEMPERATURE_INIT: u32 = 9;
        /// Override of `battery.thermal.initial_temperature_k`.
        pub const BATTERY_TEMPERATURE_INIT: u32 = 10;
        /// Override of `battery.thermal.ambient_temperature_k`.
        pub const AMBIENT_TEMPERATURE: u32 = 11;
        // calculated parameters
        /// Test mass of the vehicle actually simulated.
        pub const VEHICLE_MASS: u32 = 12;
        /// Duration of the drive cycle.
        pub const CYCLE_DURATION: u32 = 13;
        // inputs
        /// Torque split ratio.
        pub const TSR: u32 = 14;
        /// Torque split factor (front share).
        pub const TSF: u32 = 15;
        /// Traction torque reduction.
        pub const TORQUE_REDUCTION: u32 = 16;
        // outputs
        /// Vehicle speed.
        pub const VEHICLE_SPEED: u32 = 20;
        /// Drive-cycle speed.
        pub const REFERENCE_SPEED: u32 = 21;
        /// Vehicle acceleration.
        pub const ACCELERATION: u32 = 22;
        /// Driver's wheel torque demand.
        pub const TORQUE_DEMAND: u32 = 23;
        /// Demand after the torque reduction.
        pub const TORQUE_APPLIED: u32 = 24;
        /// State of charge.
        pub const SOC: u32 = 25;
        /// Front axle speed.
        pub const WHEEL_SPEED_FRONT: u32 = 26;
        /// Rear axle speed.
        pub const WHEEL_SPEED_REAR: u32 = 27;
        /// Front wheel slip.
        pub const SLIP_FRONT: u32 = 28;
        /// Rear wheel slip.
        pub const SLIP_REAR: u32 = 29;
        /// Rear rotational speed ratio.
        pub const RRSR: u32 = 30;
        /// Realised transfer-case front share.
        pub const SPLIT_FRONT: u32 = 31;
        /// Fuel mass flow.
        pub const FUEL_RATE: u32 = 32;
        /// Fuel burnt.
        pub const FUEL_MASS: u32 = 33;
        /// Distance driven.
        pub const DISTANCE: u32 = 34;
        /// Engine brake torque.
        pub const ENGINE_TORQUE: u32 = 35;
        /// Engine speed.
        pub const ENGINE_SPEED: u32 = 36;
        /// Motor torque.
        pub const MOTOR_TORQUE: u32 = 37;
        /// Motor speed.
        pub const MOTOR_SPEED: u32 = 38;
        /// Battery current.
        pub const BATTERY_CURRENT: u32 = 39;
        /// Battery terminal voltage.
        pub const BATTERY_VOLTAGE: u32 = 40;
        /// Battery terminal power.
        pub const BATTERY_POWER: u32 = 41;
        /// Pack temperature.
        pub const BATTERY_TEMPERATURE: u32 = 42;
        /// Engine coolant temperature.
        pub const COOLANT_TEMPERATURE: u32 = 43;
        /// Front friction brake torque.
        pub const BRAKE_TORQUE_FRONT: u32 = 44;
        /// Rear friction brake torque.
        pub const BRAKE_TORQUE_REAR: u32 = 45;
        /// Motor heat index.
        pub const HEAT_INDEX: u32 = 46;
        /// Mean wheel slip so far.
        pub const MEAN_SLIP: u32 = 47;
        /// RMS speed error so far.
        pub const SPEED_RMS_ERROR: u32 = 48;
        /// Energy-balance error so far.
        pub const ENERGY_BALANCE_ERROR: u32 = 49;
        /// Raw fuel consumption so far.
        pub const FUEL_CONSUMPTION: u32 = 50;
        /// Energy recovered by regenerative braking so far.
        pub const REGEN_ENERGY: u32 = 51;
        /// Net change of the battery's stored energy so far.
        pub const BATTERY_ENERGY_CHANGE: u32 = 52;
        /// Energy the tyres took out of the car's motion while braking so far.
        pub const BRAKING_ENERGY: u32 = 53;
        /// Energy lost to tyre slip so far.
        pub const SLIP_POWER_LOSS: u32 = 54;
    }

    /// `fmi2Integer` value references.
    pub mod integer {
        /// Engaged gear.
        pub const GEAR: u32 = 0;
        /// Operating mode.
        pub const MODE: u32 = 1;
        /// Engine starts so far.
        pub const ENGINE_STARTS: u32 = 2;
    }

    /// `fmi2Boolean` value references.
    pub mod boolean {
        /// Regenerative braking allowed (input).
        pub const REGEN_ENABLE: u32 = 0;
        /// Engine running (output).
        pub const ENGINE_ON: u32 = 1;
    }

    /// `fmi2String` value references.
    pub mod string {
        /// Drive cycle: built-in name or CSV path.
        pub const CYCLE: u32 = 0;
        /// Vehicle parameter file.
        pub const VEHICLE_FILE: u32 = 1;
    }
}

use vr::{boolean, integer, real, string};

/// Start value of `tsf`: the default vehicle's static front axle load share l2 / l, written as
/// `hev_physics` computes it from `data/vehicle/default.toml` (wheelbase 2.70 m, CG 1.10 m behind
/// the front axle) so the two agree to the bit (checked by a test).
pub const TSF_START: f64 = (2.70 - 1.10) / 2.70;

/// Default stop time: the duration of the FTP-75, the default cycle (checked by a test).
pub const FTP75_DURATION_S: f64 = 1874.0;

/// Raw fuel consumption in l/100 km. Not SI, but the figure users compare; declared with its
/// SI base (1 l/100 km = 1e-3 m^3 / 1e5 m = 1e-8 m^2) so tools can convert it.
pub static EXTRA_UNITS: &[UnitDefinition] = &[UnitDefinition {
    name: "l/100km",
    exponents: Exponents {
        m: 2,
        ..Exponents::ONE
    },
    factor: 1e-8,
    offset: 0.0,
    display_units: &[],
}];

/// Description suffix shared by the vehicle overrides.
macro_rules! override_doc {
    ($what:literal, $field:literal) => {
        concat!(
            $what,
            "; overrides ",
            $field,
            " of the vehicle file; 0 keeps the file's value"
        )
    };
}

/// The variables, in `ModelVariables` order.
pub static VARIABLES: &[Variable] = &[
    // No `time` (causality="independent"): FMI Library wants a start value for it that the
    // standard forbids, and logs an error; importers keep their own time (docs/fmi2-glue.md).
    // --- parameters ---------------------------------------------------------------------------
    Variable::string("cycle", string::CYCLE)
        .parameter(Variability::Fixed)
        .start_string("ftp75")
        .describe(
            "drive cycle: a built-in name (ftp75, udds, hwfet, us06, wltc3b, nedc, or a low-friction \
             scenario such as udds_ice: resources/cycles/<name>.csv) or a CSV path \
             (time_s,speed_mps[,mu]), absolute or relative to the resources folder",
        ),
    Variable::string("vehicle_file", string::VEHICLE_FILE)
        .parameter(Variability::Fixed)
        .start_string("")
        .describe(
            "vehicle parameter file (TOML, format of resources/vehicle/default.toml), absolute or \
             relative to the resources folder; empty: the built-in default vehicle",
        ),
    Variable::real("mu", real::MU)
        .parameter(Variability::Fixed)
        .start_real(0.9)
        .unit("1")
        .range(0.05, 1.5)
        .describe("tyre-road friction coefficient where the cycle has no mu column"),
    Variable::real("soc_init", real::SOC_INIT)
        .parameter(Variability::Fixed)
        .start_real(0.55)
        .unit("1")
        .range(0.0, 1.0)
        .describe("battery state of charge at the start"),
    Variable::real("body_mass", real::BODY_MASS)
        .parameter(Variability::Fixed)
        .start_real(0.0)
        .unit("kg")
        .range(0.0, 20000.0)
        .describe(override_doc!(
            "body mass (test mass = body + engine + pack + motor + rest + driver)",
            "chassis.body_mass_kg"
        )),
    Variable::real("driver_mass", real::DRIVER_MASS)
        .parameter(Variability::Fixed)
        .start_real(0.0)
        .unit("kg")
        .range(0.0, 5000.0)
        .describe(override_doc!(
            "driver and payload mass",
            "chassis.driver_mass_kg"
        )),
    Variable::real("drag_area", real::DRAG_AREA)
        .parameter(Variability::Fixed)
        .start_real(0.0)
        .unit("m2")
        .range(0.0, 20.0)
        .describe(override_doc!(
            "aerodynamic drag area Cd*A",
            "chassis.drag_area_m2"
        )),
    Variable::real("rolling_resistance", real::ROLLING_RESISTANCE)
        .parameter(Variability::Fixed)
        .start_real(0.0)
        .unit("1")
        .range(0.0, 0.1)
        .describe(override_doc!(
            "rolling resistance coefficient",
            "chassis.rolling_resistance_coeff"
        )),
    Variable::real("final_drive_ratio", real::FINAL_DRIVE_RATIO)
        .parameter(Variability::Fixed)
        .start_real(0.0)
        .unit("1")
        .range(0.0, 20.0)
        .describe(override_doc!(
            "final drive ratio, front and rear",
            "final_drive.ratio"
        )),
    Variable::real(
        "transfer_case_response_time",
        real::TRANSFER_CASE_RESPONSE_TIME,
    )
    .parameter(Variability::Fixed)
    .start_real(0.0)
    .unit("s")
    .range(0.0, 10.0)
    .describe(override_doc!(
        "time constant of the transfer-case clutch following a TSF command",
        "transfer_case.response_time_s"
    )),
    Variable::real("coolant_temperature_init", real::COOLANT_TEMPERATURE_INIT)
        .parameter(Variability::Fixed)
        .start_real(0.0)
        .unit("K")
        .range(0.0, 400.0)
        .describe(override_doc!(
            "engine coolant temperature at the start (cold start below the thermostat temperature)",
            "engine.thermal.initial_coolant_temperature_k"
        )),
    Variable::real("battery_temperature_init", real::BATTERY_TEMPERATURE_INIT)
        .parameter(Variability::Fixed)
        .start_real(0.0)
        .unit("K")
        .range(0.0, 340.0)
        .describe(override_doc!(
            "battery pack temperature at the start",
            "battery.thermal.initial_temperature_k"
        )),
    Variable::real("ambient_temperature", real::AMBIENT_TEMPERATURE)
        .parameter(Variability::Fixed)
        .start_real(0.0)
        .unit("K")
        .range(0.0, 330.0)
        .describe(override_doc!(
            "ambient temperature seen by the pack and the engine",
            "battery.thermal.ambient_temperature_k"
        )),
    Variable::real("vehicle_mass", real::VEHICLE_MASS)
        .calculated_parameter(Variability::Fixed)
        .unit("kg")
        .describe("test mass of the simulated vehicle (vehicle file plus overrides)"),
    Variable::real("cycle_duration", real::CYCLE_DURATION)
        .calculated_parameter(Variability::Fixed)
        .unit("s")
        .describe("duration of the drive cycle; a step past its end stops the simulation there"),
    // --- inputs: the controller's outputs (SPEC 7) --------------------------------------------
    Variable::real("tsr", real::TSR)
        .input()
        .start_real(1.0)
        .unit("1")
        .range(0.0, 2.0)
        .describe(
            "torque split ratio: engine torque / total torque at the wheels in traction; 0 motor \
             only, (0,1) assist, 1 engine only, >1 the engine also charges (thesis 3.29)",
        ),
    Variable::real("tsf", real::TSF)
        .input()
        .start_real(TSF_START)
        .unit("1")
        .range(0.0, 1.0)
        .describe(
            "torque split factor: front axle torque / total axle torque, 0 rear only, 1 front only \
             (thesis 3.38); start: the static front load share l2/l of the default vehicle",
        ),
    Variable::boolean("regen_enable", boolean::REGEN_ENABLE)
        .input()
        .start_bool(true)
        .describe("regenerative braking allowed (false: friction brakes and engine drag only)"),
    Variable::real("torque_reduction", real::TORQUE_REDUCTION)
        .input()
        .start_real(0.0)
        .unit("1")
        .range(0.0, 1.0)
        .describe("share of the driver's traction demand removed by the stability controller"),
    // --- outputs ------------------------------------------------------------------------------
    Variable::real("vehicle_speed", real::VEHICLE_SPEED)
        .output()
        .unit("m/s")
        .display_unit("km/h")
        .describe("longitudinal vehicle speed"),
    Variable::real("reference_speed", real::REFERENCE_SPEED)
        .output()
        .unit("m/s")
        .display_unit("km/h")
        .describe("drive-cycle speed the driver follows"),
    Variable::real("acceleration", real::ACCELERATION)
        .output()
        .unit("m/s2")
        .describe("longitudinal vehicle acceleration"),
    Variable::real("torque_demand", real::TORQUE_DEMAND)
        .output()
        .unit("N.m")
        .describe("driver's total wheel torque demand (negative: braking), before any reduction"),
    Variable::real("torque_applied", real::TORQUE_APPLIED)
        .output()
        .unit("N.m")
        .describe("wheel torque demand after the traction torque reduction"),
    Variable::real("soc", real::SOC)
        .output()
        .unit("1")
        .describe("battery state of charge, (Voc - 250 V) / (400 V - 250 V) (thesis 2.23)"),
    Variable::real("wheel_speed_front", real::WHEEL_SPEED_FRONT)
        .output()
        .unit("rad/s")
        .display_unit("rpm")
        .describe("front axle (wheel) speed"),
    Variable::real("wheel_speed_rear", real::WHEEL_SPEED_REAR)
        .output()
        .unit("rad/s")
        .display_unit("rpm")
        .describe("rear axle (wheel) speed"),
    Variable::real("slip_front", real::SLIP_FRONT)
        .output()
        .unit("1")
        .display_unit("%")
        .describe("front wheel slip (w r - v) / v, denominator floored at low speed"),
    Variable::real("slip_rear", real::SLIP_REAR)
        .output()
        .unit("1")
        .display_unit("%")
        .describe("rear wheel slip (w r - v) / v, denominator floored at low speed"),
    Variable::real("rrsr", real::RRSR)
        .output()
        .unit("1")
        .describe("rear rotational speed ratio 0.5 + (w_r - w_f) / ((w_f + w_r) / 2); 0.5 when both axles turn alike (thesis 2.15)"),
    Variable::real("split_front", real::SPLIT_FRONT)
        .output()
        .unit("1")
        .describe("realised transfer-case front share (follows tsf with the clutch response time)"),
    Variable::real("fuel_rate", real::FUEL_RATE)
        .output()
        .unit("kg/s")
        .display_unit("g/s")
        .describe("engine fuel mass flow, cold-start penalty included"),
    Variable::real("fuel_mass", real::FUEL_MASS)
        .output()
        .unit("kg")
        .display_unit("g")
        .describe("fuel burnt since the start"),
    Variable::real("distance", real::DISTANCE)
        .output()
        .unit("m")
        .display_unit("km")
        .describe("distance driven since the start"),
    Variable::real("engine_torque", real::ENGINE_TORQUE)
        .output()
        .unit("N.m")
        .describe("engine torque delivered to the shaft (negative: drag when motored)"),
    Variable::real("engine_speed", real::ENGINE_SPEED)
        .output()
        .unit("rad/s")
        .display_unit("rpm")
        .describe("engine speed (0 when off, idle speed when declutched)"),
    Variable::real("motor_torque", real::MOTOR_TORQUE)
        .output()
        .unit("N.m")
        .describe("motor shaft torque (negative: generating)"),
    Variable::real("motor_speed", real::MOTOR_SPEED)
        .output()
        .unit("rad/s")
        .display_unit("rpm")
        .describe("motor (shaft) speed"),
    Variable::real("battery_current", real::BATTERY_CURRENT)
        .output()
        .unit("A")
        .describe("battery current (positive: discharging)"),
    Variable::real("battery_voltage", real::BATTERY_VOLTAGE)
        .output()
        .unit("V")
        .describe("battery terminal voltage"),
    Variable::real("battery_power", real::BATTERY_POWER)
        .output()
        .unit("W")
        .display_unit("kW")
        .describe("battery terminal power: motor, auxiliaries and engine cranking (positive: discharging)"),
    Variable::real("battery_temperature", real::BATTERY_TEMPERATURE)
        .output()
        .unit("K")
        .display_unit("degC")
        .describe("battery pack temperature"),
    Variable::real("coolant_temperature", real::COOLANT_TEMPERATURE)
        .output()
        .unit("K")
        .display_unit("degC")
        .describe("engine coolant temperature"),
    Variable::real("brake_torque_front", real::BRAKE_TORQUE_FRONT)
        .output()
        .unit("N.m")
        .describe("friction brake torque on the front axle"),
    Variable::real("brake_torque_rear", real::BRAKE_TORQUE_REAR)
        .output()
        .unit("N.m")
        .describe("friction brake torque on the rear axle"),
    Variable::real("heat_index", real::HEAT_INDEX)
        .output()
        .unit("1")
        .describe("motor heat index in [0, 1]; 1 limits the motor to its continuous torque (thesis 2.27)"),
    Variable::real("mean_slip", real::MEAN_SLIP)
        .output()
        .unit("1")
        .display_unit("%")
        .describe("mean of (|slip_front| + |slip_rear|) / 2 so far, over the time above 1 m/s"),
    Variable::real("speed_rms_error", real::SPEED_RMS_ERROR)
        .output()
        .unit("m/s")
        .display_unit("km/h")
        .describe("RMS of reference_speed - vehicle_speed so far"),
    Variable::real("energy_balance_error", real::ENERGY_BALANCE_ERROR)
        .output()
        .unit("1")
        .display_unit("%")
        .describe(
            "energy supplied (fuel + battery release) minus road work, losses and kinetic energy \
             change, relative to the energy supplied, so far",
        ),
    Variable::real("fuel_consumption", real::FUEL_CONSUMPTION)
        .output()
        .unit("l/100km")
        .describe("raw fuel consumption so far (not corrected for the SOC change); 0 until the first 100 m are driven"),
    Variable::real("regen_energy", real::REGEN_ENERGY)
        .output()
        .unit("J")
        .display_unit("kWh")
        .describe("electrical energy recovered by regenerative braking so far"),
    Variable::real("battery_energy_change", real::BATTERY_ENERGY_CHANGE)
        .output()
        .unit("J")
        .display_unit("kWh")
        .describe("stored battery energy now minus at the start"),
    Variable::real("braking_energy", real::BRAKING_ENERGY)
        .output()
        .unit("J")
        .display_unit("kWh")
        .describe("energy the tyres took out of the car's motion while braking so far (bounds regen_energy)"),
    Variable::real("slip_power_loss", real::SLIP_POWER_LOSS)
        .output()
        .unit("J")
        .display_unit("kWh")
        .describe(
            "energy lost to tyre slip so far: the integral of the sum over both axles of \
             F_x (w r - v) = F_x v s, traction and braking",
        ),
    Variable::integer("gear", integer::GEAR)
        .output()
        .integer_range(0, 10)
        .describe("engaged gear, 0 = neutral"),
    Variable::integer("mode", integer::MODE)
        .output()
        .integer_range(0, 6)
        .describe(
            "operating mode: 0 standstill, 1 motor only, 2 torque assist, 3 engine only, \
             4 engine charging, 5 regenerative braking, 6 friction braking (thesis Tables 3.1, 3.2)",
        ),
    Variable::integer("engine_starts", integer::ENGINE_STARTS)
        .output()
        .describe("engine starts so far"),
    Variable::boolean("engine_on", boolean::ENGINE_ON)
        .output()
        .describe("engine running (idling or coupled)"),
];

/// The model's own log category (the glue adds the standard ones).
pub const LOG_PLANT: &str = "logPlant";

/// Log categories of the model.
pub static LOG_CATEGORIES: &[LogCategory] = &[LogCategory {
    name: LOG_PLANT,
    description: "HevPlant: the cycle and vehicle files read, parameters applied, end of the drive cycle",
}];

/// The interface of `HevPlant`.
pub static INFO: ModelInfo = ModelInfo {
    version: Some(env!("CARGO_PKG_VERSION")),
    license: Some("Apache-2.0"),
    // the interface's revision date, fixed here so that builds are reproducible
    generation_date_and_time: Some("2026-12-18T00:00:00Z"),
    log_categories: LOG_CATEGORIES,
    default_experiment: Some(DefaultExperiment {
        start_time: Some(0.0),
        stop_time: Some(FTP75_DURATION_S),
        tolerance: None,
        step_size: Some(0.01),
    }),
    extra_units: EXTRA_UNITS,
    requires_resources: true,
    ..ModelInfo::new(
        "HevPlant",
        "HevPlant",
        "Parallel hybrid electric vehicle with a transfer case to both axles, driven along a drive \
         cycle by a PI driver: dynamic plant of the concurrent energy-management and stability \
         control study (thesis 2.3)",
        VARIABLES,
    )
};
