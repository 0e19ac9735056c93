//! The variable table of `HevPlant`: the one description of the FMU's interface. The model
//! description (`modelDescription/HevPlant.xml`), the GUID, the glue's set checks, the
//! documentation page and the table in `docs/fmu-interface.md` are all generated from
//! [`VARIABLES`] and [`INFO`].
//!
//! Each variable is declared once, in [`fmi2_export::fmu_variables!`]: its value reference,
//! name, attributes and accessors. Value references are unique per base type (FMI allows Real 1
//! and Integer 1 side by side); [`vr`] names them after the variables. The vehicle overrides
//! have, besides their entry, one row each in [`crate::overrides`]: the vehicle-file field they
//! override and what it is, from which come their description here and the slot
//! [`crate::setup`] writes them into.

use crate::overrides::override_doc;
#[allow(unused_imports)] // used by the accessors of `access`
use crate::state::{FUEL_CONSUMPTION_MIN_DISTANCE_M, HevPlant, RealView, Sim};
use fmi2_export::{Exponents, LogCategory, ModelInfo, UnitDefinition, Variability};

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

fmi2_export::fmu_variables! {
    /// The variables, in `ModelVariables` order.
    pub static VARIABLES;
    /// Value references, per base type, named as the variables.
    pub mod vr;
    /// Get/set of the variables: Reals are read through a [`RealView`] (the outputs and the
    /// running figures shared by the references of one `fmi2GetReal`), the rest from the plant.
    /// The vehicle overrides have no accessor here: [`crate::overrides::VEHICLE_OVERRIDES`] maps them (the model
    /// falls back to it).
    pub(crate) mod access {
        real(get v: &RealView<'_>, set m: &mut HevPlant, value);
        integer(get m: &HevPlant, set m: &mut HevPlant, value);
        boolean(get m: &HevPlant, set m: &mut HevPlant, value);
        string(get m: &HevPlant, set m: &mut HevPlant, value);
    }
    variables {
        // No `time` (causality="independent"): FMI Library wants a start value for it that the
        // standard forbids, and logs an error; importers keep their own time (docs/fmi2-glue.md).
        // --- parameters ---------------------------------------------------------------------------
        string cycle = 0
            .parameter(Variability::Fixed)
            .start_string("ftp75")
            .describe(
                "drive cycle: a built-in name (ftp75, udds, hwfet, us06, wltc3b, nedc, or a low-friction \
                scenario such as udds_ice: resources/cycles/<name>.csv) or a CSV path \
                (time_s,speed_mps[,mu]), absolute or relative to the resources folder",
            ),
            get m.params.cycle.clone(), set m.params.cycle = value.to_owned();
        string vehicle_file = 1
            .parameter(Variability::Fixed)
            .start_string("")
            .describe(
                "vehicle parameter file (TOML, format of resources/vehicle/default.toml), absolute or \
                relative to the resources folder; empty: the built-in default vehicle",
            ),
            get m.params.vehicle_file.clone(), set m.params.vehicle_file = value.to_owned();
        real mu = 1
            .parameter(Variability::Fixed)
            .start_real(0.9)
            .unit("1")
            .range(0.05, hev_physics::cycle::MU_MAX)
            .describe("tyre-road friction coefficient where the cycle has no mu column"),
            get v.plant.params.mu, set m.params.mu = value;
        real soc_init = 2
            .parameter(Variability::Fixed)
            .start_real(0.55)
            .unit("1")
            .range(0.0, 1.0)
            .describe("battery state of charge at the start"),
            get v.plant.params.soc_init, set m.params.soc_init = value;
        real body_mass = 3
            .parameter(Variability::Fixed)
            .start_real(0.0)
            .unit("kg")
            .range(0.0, 20000.0)
            .describe(override_doc!(body_mass));
        real driver_mass = 4
            .parameter(Variability::Fixed)
            .start_real(0.0)
            .unit("kg")
            .range(0.0, 5000.0)
            .describe(override_doc!(driver_mass));
        real drag_area = 5
            .parameter(Variability::Fixed)
            .start_real(0.0)
            .unit("m2")
            .range(0.0, 20.0)
            .describe(override_doc!(drag_area));
        real rolling_resistance = 6
            .parameter(Variability::Fixed)
            .start_real(0.0)
            .unit("1")
            .range(0.0, 0.1)
            .describe(override_doc!(rolling_resistance));
        real final_drive_ratio = 7
            .parameter(Variability::Fixed)
            .start_real(0.0)
            .unit("1")
            .range(0.0, 20.0)
            .describe(override_doc!(final_drive_ratio));
        real transfer_case_response_time = 8
            .parameter(Variability::Fixed)
            .start_real(0.0)
            .unit("s")
            .range(0.0, 10.0)
            .describe(override_doc!(transfer_case_response_time));
        real coolant_temperature_init = 9
            .parameter(Variability::Fixed)
            .start_real(0.0)
            .unit("K")
            .range(0.0, 400.0)
            .describe(override_doc!(coolant_temperature_init));
        real battery_temperature_init = 10
            .parameter(Variability::Fixed)
            .start_real(0.0)
            .unit("K")
            .range(0.0, 340.0)
            .describe(override_doc!(battery_temperature_init));
        real ambient_temperature = 11
            .parameter(Variability::Fixed)
            .start_real(0.0)
            .unit("K")
            .range(0.0, 330.0)
            .describe(override_doc!(ambient_temperature));
        real vehicle_mass = 12
            .calculated_parameter(Variability::Fixed)
            .unit("kg")
            .describe("test mass of the simulated vehicle (vehicle file plus overrides)"),
            get v.sim().map_or(0.0, |s| s.run.veh.chassis.mass_kg);
        real cycle_duration = 13
            .calculated_parameter(Variability::Fixed)
            .unit("s")
            .describe(
                "duration of the drive cycle; past its end the plant holds the cycle's last sample \
                and steps on (cycle_complete)",
            ),
            get v.sim().map_or(0.0, |s| s.run.cycle.duration_s());
        real fuel_density = 17
            .calculated_parameter(Variability::Fixed)
            .unit("kg/m3")
            .describe(
                "fuel density of the simulated vehicle (engine.fuel_density_kg_per_l of the vehicle \
                file), with which fuel_consumption and the masters turn the fuel mass into litres",
            ),
            // the file gives kg/l; 1 kg/l = 1000 kg/m3
            get v.sim().map_or(0.0, |s| s.run.veh.engine.params.fuel_density_kg_per_l * 1e3);
        // --- inputs: the controller's outputs (SPEC 7) --------------------------------------------
        real tsr = 14
            .input()
            .start_real(1.0)
            .unit("1")
            .range(0.0, 2.0)
            .describe(
                "torque split ratio: engine torque / total torque at the wheels in traction; 0 motor \
                only, (0,1) assist, 1 engine only, >1 the engine also charges (thesis 3.29)",
            ),
            get v.plant.inputs.tsr, set m.inputs.tsr = value;
        real tsf = 15
            .input()
            .start_real(TSF_START)
            .unit("1")
            .range(0.0, 1.0)
            .describe(
                "torque split factor: front axle torque / total axle torque, 0 rear only, 1 front only \
                (thesis 3.38); start: the static front load share l2/l of the default vehicle",
            ),
            get v.plant.inputs.tsf, set m.inputs.tsf = value;
        boolean regen_enable = 0
            .input()
            .start_bool(true)
            .describe("regenerative braking allowed (false: friction brakes and engine drag only)"),
            get m.inputs.regen_enabled, set m.inputs.regen_enabled = value;
        real torque_reduction = 16
            .input()
            .start_real(0.0)
            .unit("1")
            .range(0.0, 1.0)
            .describe("share of the driver's traction demand removed by the stability controller"),
            get v.plant.inputs.torque_reduction, set m.inputs.torque_reduction = value;
        // --- outputs ------------------------------------------------------------------------------
        real vehicle_speed = 20
            .output()
            .unit("m/s")
            .display_unit("km/h")
            .describe("longitudinal vehicle speed"),
            get v.o.speed_m_per_s;
        real reference_speed = 21
            .output()
            .unit("m/s")
            .display_unit("km/h")
            .describe("drive-cycle speed the driver follows"),
            get v.o.reference_speed_m_per_s;
        real acceleration = 22
            .output()
            .unit("m/s2")
            .describe("longitudinal vehicle acceleration"),
            get v.o.accel_m_per_s2;
        real torque_demand = 23
            .output()
            .unit("N.m")
            .describe("driver's total wheel torque demand (negative: braking), before any reduction"),
            get v.o.torque_demand_nm;
        real torque_applied = 24
            .output()
            .unit("N.m")
            .describe("wheel torque demand after the traction torque reduction"),
            get v.o.torque_applied_nm;
        real soc = 25
            .output()
            .unit("1")
            .describe("battery state of charge, (Voc - 250 V) / (400 V - 250 V) (thesis 2.23)"),
            get v.o.soc;
        real wheel_speed_front = 26
            .output()
            .unit("rad/s")
            .display_unit("rpm")
            .describe("front axle (wheel) speed"),
            get v.o.wheel_speed_front_rad_s;
        real wheel_speed_rear = 27
            .output()
            .unit("rad/s")
            .display_unit("rpm")
            .describe("rear axle (wheel) speed"),
            get v.o.wheel_speed_rear_rad_s;
        real slip_front = 28
            .output()
            .unit("1")
            .display_unit("%")
            .describe("front wheel slip (w r - v) / v, denominator floored at low speed"),
            get v.o.slip_front;
        real slip_rear = 29
            .output()
            .unit("1")
            .display_unit("%")
            .describe("rear wheel slip (w r - v) / v, denominator floored at low speed"),
            get v.o.slip_rear;
        real rrsr = 30
            .output()
            .unit("1")
            .describe("rear rotational speed ratio 0.5 + (w_r - w_f) / ((w_f + w_r) / 2); 0.5 when both axles turn alike (thesis 2.15)"),
            get v.o.rrsr;
        real split_front = 31
            .output()
            .unit("1")
            .describe("realised transfer-case front share (follows tsf with the clutch response time)"),
            get v.o.split_front;
        real fuel_rate = 32
            .output()
            .unit("kg/s")
            .display_unit("g/s")
            .describe("engine fuel mass flow, cold-start penalty included"),
            get v.o.fuel_rate_g_per_s * 1e-3;
        real fuel_mass = 33
            .output()
            .unit("kg")
            .display_unit("g")
            .describe("fuel burnt since the start"),
            get v.o.fuel_mass_kg;
        real distance = 34
            .output()
            .unit("m")
            .display_unit("km")
            .describe("distance driven since the start"),
            get v.o.distance_m;
        real engine_torque = 35
            .output()
            .unit("N.m")
            .describe("engine torque delivered to the shaft (negative: drag when motored)"),
            get v.o.engine_torque_nm;
        real engine_speed = 36
            .output()
            .unit("rad/s")
            .display_unit("rpm")
            .describe("engine speed (0 when off, idle speed when declutched)"),
            get v.o.engine_speed_rad_s;
        real motor_torque = 37
            .output()
            .unit("N.m")
            .describe("motor shaft torque (negative: generating)"),
            get v.o.motor_torque_nm;
        real motor_speed = 38
            .output()
            .unit("rad/s")
            .display_unit("rpm")
            .describe("motor (shaft) speed"),
            get v.o.motor_speed_rad_s;
        real battery_current = 39
            .output()
            .unit("A")
            .describe("battery current (positive: discharging)"),
            get v.o.battery_current_a;
        real battery_voltage = 40
            .output()
            .unit("V")
            .describe("battery terminal voltage"),
            get v.o.battery_voltage_v;
        real battery_power = 41
            .output()
            .unit("W")
            .display_unit("kW")
            .describe("battery terminal power: motor, auxiliaries and engine cranking (positive: discharging)"),
            get v.o.battery_power_w;
        real battery_temperature = 42
            .output()
            .unit("K")
            .display_unit("degC")
            .describe("battery pack temperature"),
            get v.o.battery_temperature_k;
        real coolant_temperature = 43
            .output()
            .unit("K")
            .display_unit("degC")
            .describe("engine coolant temperature"),
            get v.o.coolant_temperature_k;
        real brake_torque_front = 44
            .output()
            .unit("N.m")
            .describe("friction brake torque on the front axle"),
            get v.o.brake_torque_front_nm;
        real brake_torque_rear = 45
            .output()
            .unit("N.m")
            .describe("friction brake torque on the rear axle"),
            get v.o.brake_torque_rear_nm;
        real heat_index = 46
            .output()
            .unit("1")
            .describe("motor heat index in [0, 1]; 1 limits the motor to its continuous torque (thesis 2.27)"),
            get v.o.heat_index;
        real mean_slip = 47
            .output()
            .unit("1")
            .display_unit("%")
            .describe("mean of (|slip_front| + |slip_rear|) / 2 so far, over the time above 1 m/s"),
            get v.figure(|s| s.mean_slip_pct) / 100.0;
        real speed_rms_error = 48
            .output()
            .unit("m/s")
            .display_unit("km/h")
            .describe("RMS of reference_speed - vehicle_speed so far"),
            get v.figure(|s| s.speed_rms_error_kmh) / 3.6;
        real energy_balance_error = 49
            .output()
            .unit("1")
            .display_unit("%")
            .describe(
                "energy supplied (fuel + battery release) minus road work, losses and kinetic energy \
                change, relative to the energy supplied, so far",
            ),
            get v.figure(|s| s.energy_balance_error_pct) / 100.0;
        real fuel_consumption = 50
            .output()
            .unit("l/100km")
            .describe("raw fuel consumption so far (not corrected for the SOC change); 0 until the first 100 m are driven"),
            // 0 over the first metres, where the litres per 100 km of a car that idled are millions
            get if v.o.distance_m < FUEL_CONSUMPTION_MIN_DISTANCE_M {
                0.0
            } else {
                v.figure(|s| s.fuel_l_per_100km)
            };
        real regen_energy = 51
            .output()
            .unit("J")
            .display_unit("kWh")
            .describe("electrical energy recovered by regenerative braking so far"),
            get v.figure(|s| s.regen_energy_j);
        real battery_energy_change = 52
            .output()
            .unit("J")
            .display_unit("kWh")
            .describe("stored battery energy now minus at the start"),
            get v.figure(|s| s.battery_energy_change_j);
        real braking_energy = 53
            .output()
            .unit("J")
            .display_unit("kWh")
            .describe("energy the tyres took out of the car's motion while braking so far (bounds regen_energy)"),
            get v.figure(|s| s.braking_energy_j);
        real slip_power_loss = 54
            .output()
            .unit("J")
            .display_unit("kWh")
            .describe(
                "energy lost to tyre slip so far: the integral of the sum over both axles of \
                F_x (w r - v) = F_x v s, traction and braking",
            ),
            get v.figure(|s| s.slip_power_loss_j);
        integer gear = 0
            .output()
            .integer_range(0, 10)
            .describe("engaged gear, 0 = neutral"),
            get i32::from(m.outputs().gear);
        integer mode = 1
            .output()
            .integer_range(0, 6)
            .describe(
                "operating mode: 0 standstill, 1 motor only, 2 torque assist, 3 engine only, \
                4 charging, 5 regenerative braking, 6 mechanical braking (thesis Tables 3.1, 3.2; \
                mechanical: friction brakes only)",
            ),
            get i32::from(m.outputs().mode);
        integer engine_starts = 2
            .output()
            .describe("engine starts so far"),
            get m.sim.as_ref().map_or(0, |s| i32::try_from(s.run.state.engine.starts).unwrap_or(i32::MAX));
        boolean engine_on = 1
            .output()
            .describe("engine running (idling or coupled)"),
            get m.outputs().engine_on;
        boolean cycle_complete = 2
            .output()
            .describe(
                "the simulated time has reached the end of the drive cycle (cycle_duration after \
                the start); from then on the plant holds the cycle's last sample",
            ),
            get m.sim.as_ref().is_some_and(Sim::cycle_complete);
    }
}

/// The model's own log category (the glue adds the standard ones).
pub const LOG_PLANT: &str = "logPlant";

/// Log categories of the model.
pub static LOG_CATEGORIES: &[LogCategory] = &[LogCategory {
    name: LOG_PLANT,
    description: "HevPlant: the cycle and vehicle files read, parameters applied, end of the drive cycle",
}];

/// The interface of `HevPlant`.
pub static INFO: ModelInfo = ModelInfo {
    log_categories: LOG_CATEGORIES,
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
    // the interface's revision date, fixed here so that builds are reproducible
    .released(
        env!("CARGO_PKG_VERSION"),
        "Apache-2.0",
        "2026-12-24T00:00:00Z",
    )
    .fixed_step_experiment(FTP75_DURATION_S, 0.01)
};
