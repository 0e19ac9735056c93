//! The assembled vehicle: its components, validated from a [`VehicleParams`] by their own
//! constructors (e.g. [`crate::engine::Engine::new`]), and the equations that need more than
//! one of them (the shaft ratio and inertia, the axle torques through the whole driveline, the
//! shift schedule, the driver's feed-forward).
//!
//! The default vehicle (`data/vehicle/default.toml`) is compiled in; [`Vehicle::from_toml_path`]
//! loads another one.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::battery::Battery;
use crate::brakes::Brakes;
use crate::chassis::Chassis;
use crate::driveline::{
    FinalDrive, Gearbox, KICKDOWN_LOAD_SHARE, KICKDOWN_SPEED_SHARE, TransferCase,
    UPSHIFT_HOLD_LOAD_SHARE, UPSHIFT_SPEED_SHARE,
};
use crate::driver::{
    Driver, DriverState, HOLD_FORCE_SHARE_OF_WEIGHT, HOLD_REFERENCE_SPEED_M_PER_S,
};
use crate::engine::Engine;
use crate::motor::Motor;
use crate::params::{DEFAULT_VEHICLE_TOML, PARAMS_FORMAT_VERSION, ParamError, VehicleParams};
use crate::tyre::Tyre;

/// A validated vehicle: each component with its parameters and what is derived from them once
/// (tables, masses, static loads, the tyre curve's peak), each validated by its own constructor
/// when the vehicle is built. A component's equations are methods on it; what needs several
/// components is a method of the vehicle.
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
        // The test mass includes the pack's, derived from the battery's parameters (which are
        // checked after the chassis's, as the file orders them).
        let pack_mass_kg = Battery::pack_mass_kg(&params.battery);
        let (engine_mass_kg, motor_mass_kg) = (params.engine.mass_kg, params.motor.mass_kg);
        let chassis = Chassis::new(params.chassis, engine_mass_kg, pack_mass_kg, motor_mass_kg)?;
        let tyre = Tyre::new(params.tyre)?;
        let engine = Engine::new(params.engine)?;
        let motor = Motor::new(params.motor)?;
        let battery = Battery::new(params.battery)?;
        let gearbox = Gearbox::new(params.gearbox)?;
        let final_drive = FinalDrive::new(params.final_drive)?;
        let transfer_case = TransferCase::new(params.transfer_case, chassis.static_front_share)?;
        let brakes = Brakes::new(params.brakes)?;
        let driver = Driver::new(params.driver)?;
        Ok(Self {
            format_version: params.format_version,
            name: params.name,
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

    /// Front and rear axle (wheel-side) torques, N*m, that a shaft torque `shaft_torque_nm`
    /// (engine + motor, after inertia) delivers through gearbox, transfer case (front share
    /// `split_front`) and final drives (eqs. 2.12-2.14, 2.29-2.30), at the given shaft and axle
    /// speeds.
    #[inline]
    pub fn axle_torques_from_shaft_nm(
        &self,
        gear: u8,
        split_front: f64,
        shaft_torque_nm: f64,
        shaft_speed_rad_s: f64,
        axle_speeds_rad_s: (f64, f64),
    ) -> (f64, f64) {
        let fd = self.final_drive.params.ratio;
        let transfer_case_in = self.gearbox.gear_ratio(gear)
            * (shaft_torque_nm - self.gearbox.loss_torque_nm(gear, shaft_speed_rad_s));
        (
            fd * split_front * transfer_case_in
                - self.final_drive.loss_torque_nm(axle_speeds_rad_s.0),
            fd * (1.0 - split_front) * transfer_case_in
                - self.final_drive.loss_torque_nm(axle_speeds_rad_s.1),
        )
    }

    /// Shaft torque, N*m, that delivers a total axle torque `axle_torque_total_nm` (the inverse of
    /// [`Vehicle::axle_torques_from_shaft_nm`] summed over both axles), in gear.
    #[inline]
    pub fn shaft_torque_for_axles_nm(
        &self,
        gear: u8,
        axle_torque_total_nm: f64,
        shaft_speed_rad_s: f64,
        axle_speeds_rad_s: (f64, f64),
    ) -> f64 {
        let fd_loss = self.final_drive.loss_torque_nm(axle_speeds_rad_s.0)
            + self.final_drive.loss_torque_nm(axle_speeds_rad_s.1);
        (axle_torque_total_nm + fd_loss) / self.overall_ratio(gear)
            + self.gearbox.loss_torque_nm(gear, shaft_speed_rad_s)
    }

    /// Engine full-load torque at the wheels in `gear` at vehicle speed `v`, N*m.
    fn full_load_wheel_torque_nm(&self, gear: u8, speed_m_per_s: f64) -> f64 {
        let ratio = self.overall_ratio(gear);
        let shaft = ratio * speed_m_per_s / self.chassis.params.wheel_radius_m;
        self.engine
            .max_torque_nm(self.engine.running_speed_rad_s(shaft))
            * ratio
    }

    /// Gear for the next instant from the current gear, the vehicle speed and the wheel torque
    /// demand: neutral at standstill without traction demand, first gear to move off, then speed
    /// thresholds with hysteresis, one gear at a time; a demand near the engine's full load in the
    /// current gear shifts down (kickdown) and holds back an upshift that could not carry it.
    ///
    /// ```
    /// let veh = hev_physics::Vehicle::default_vehicle();
    /// assert_eq!(veh.next_gear(0, 0.0, 0.0), 0);
    /// assert_eq!(veh.next_gear(0, 0.0, 100.0), 1);
    /// assert_eq!(veh.next_gear(1, 8.0, 100.0), 2);
    /// assert_eq!(veh.next_gear(2, 6.0, 100.0), 2); // hysteresis: no downshift yet
    /// assert_eq!(veh.next_gear(4, 19.0, 4000.0), 3); // kickdown
    /// ```
    pub fn next_gear(&self, gear: u8, speed_m_per_s: f64, wheel_torque_demand_nm: f64) -> u8 {
        let g = &self.gearbox.params;
        if speed_m_per_s < g.standstill_speed_m_per_s {
            return if wheel_torque_demand_nm > 0.0 { 1 } else { 0 };
        }
        let gear = gear.max(1);
        let top = self.gearbox.gear_count();
        let max_shaft = KICKDOWN_SPEED_SHARE * self.engine.params.max_speed_rad_s;
        let shaft_in =
            |gr: u8| self.overall_ratio(gr) * speed_m_per_s / self.chassis.params.wheel_radius_m;
        if gear < top && shaft_in(gear) > UPSHIFT_SPEED_SHARE * self.engine.params.max_speed_rad_s {
            return gear + 1;
        }
        // The lowest point of the full-load curve bounds every gear's full load from below: a
        // demand under it needs no look-up of the curve (the schedule runs every internal plant
        // step).
        let surely_below = |share: f64, gr: u8| {
            wheel_torque_demand_nm
                <= share * self.engine.min_full_load_torque_nm * self.overall_ratio(gr)
        };
        if gear > 1
            && !surely_below(KICKDOWN_LOAD_SHARE, gear)
            && wheel_torque_demand_nm
                > KICKDOWN_LOAD_SHARE * self.full_load_wheel_torque_nm(gear, speed_m_per_s)
            && shaft_in(gear - 1) < max_shaft
        {
            return gear - 1;
        }
        if gear < top
            && speed_m_per_s > g.upshift_speed_m_per_s[gear as usize - 1]
            && (surely_below(UPSHIFT_HOLD_LOAD_SHARE, gear + 1)
                || wheel_torque_demand_nm
                    <= UPSHIFT_HOLD_LOAD_SHARE
                        * self.full_load_wheel_torque_nm(gear + 1, speed_m_per_s))
        {
            gear + 1
        } else if gear > 1 && speed_m_per_s < g.downshift_speed_m_per_s[gear as usize - 2] {
            gear - 1
        } else {
            gear
        }
    }

    /// One driver update: wheel torque demand, N*m, for reference speed/acceleration and the actual
    /// speed, over `dt`. Returns the new state and the demand.
    pub fn driver_step(
        &self,
        state: &DriverState,
        reference_speed_m_per_s: f64,
        reference_accel_m_per_s2: f64,
        speed_m_per_s: f64,
        gear: u8,
        dt_s: f64,
    ) -> (DriverState, f64) {
        let d = &self.driver.params;
        let r = self.chassis.params.wheel_radius_m;
        if reference_speed_m_per_s < HOLD_REFERENCE_SPEED_M_PER_S
            && reference_accel_m_per_s2 <= 0.0
            && speed_m_per_s < 0.5
        {
            let hold = HOLD_FORCE_SHARE_OF_WEIGHT
                * self.chassis.mass_kg
                * self.chassis.params.gravity_m_per_s2;
            return (DriverState { integral_n: 0.0 }, -hold * r);
        }
        let error = reference_speed_m_per_s - speed_m_per_s;
        let integral = (state.integral_n + d.integral_gain_n_per_m * error * dt_s)
            .clamp(-d.integral_limit_n, d.integral_limit_n);
        let launch_gear = if gear == 0 { 1 } else { gear };
        let feed_forward = self.equivalent_mass_kg(launch_gear, true) * reference_accel_m_per_s2
            + self.chassis.rolling_force_n(reference_speed_m_per_s)
            + self.chassis.aero_force_n(reference_speed_m_per_s);
        let force = feed_forward + d.proportional_gain_n_per_m_per_s * error + integral;
        (
            DriverState {
                integral_n: integral,
            },
            force * r,
        )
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

    #[test]
    fn shaft_and_axle_torques_are_inverse() {
        let veh = Vehicle::default_vehicle();
        for gear in 1..=5 {
            for &t in &[-800.0, -10.0, 0.0, 35.0, 1500.0] {
                let (ws, wa) = (200.0, (30.0, 30.3));
                let ts = veh.shaft_torque_for_axles_nm(gear, t, ws, wa);
                let (f, r) = veh.axle_torques_from_shaft_nm(gear, 0.3, ts, ws, wa);
                assert!((f + r - t).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn shift_schedule_walks_up_and_down() {
        let veh = Vehicle::default_vehicle();
        let mut gear = 0;
        let mut ups = vec![];
        for i in 0..300 {
            let v = i as f64 * 0.1;
            let g = veh.next_gear(gear, v, 50.0);
            if g != gear {
                ups.push(g);
            }
            gear = g;
        }
        assert_eq!(ups, vec![1, 2, 3, 4, 5]);
        for i in (0..300).rev() {
            gear = veh.next_gear(gear, i as f64 * 0.1, -10.0);
        }
        assert_eq!(gear, 0);
    }
}
