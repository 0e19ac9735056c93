//! Longitudinal vehicle dynamics: road load and the bicycle model's axle loads with weight
//! transfer (thesis 2.2.1, eqs. 2.1-2.11).

use serde::{Deserialize, Serialize};

use crate::params::{ChassisParams, ParamError, check_fields};

/// The vehicle's motion in the plant (`PlantState::motion`): the plant's clock and the car's
/// speed, distance and acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Motion {
    /// Time since the start of the run, s.
    pub time_s: f64,
    pub speed_m_per_s: f64,
    pub distance_m: f64,
    /// Acceleration over the last step, m/s^2 (it sets the weight transfer of the next).
    pub accel_m_per_s2: f64,
}

/// Speed scale of the rolling-resistance onset, m/s: rolling resistance is `c_rr m g tanh(v / this)`
/// so that a car at rest feels none and the plant needs no switching logic at standstill.
pub const ROLLING_ONSET_SPEED_M_PER_S: f64 = 0.1;

/// The chassis: body and axle geometry, road load and the test mass.
#[derive(Debug, Clone)]
pub struct Chassis {
    /// The parameters as loaded.
    pub params: ChassisParams,
    /// Test mass: body + engine + pack + motor + rest + driver, kg.
    pub mass_kg: f64,
    /// Static front axle load share, l2 / l.
    pub static_front_share: f64,
}

impl Chassis {
    /// Checks the chassis's parameters and derives the test mass from them and the engine's,
    /// the battery pack's and the motor's masses.
    pub fn new(
        params: ChassisParams,
        engine_mass_kg: f64,
        battery_mass_kg: f64,
        motor_mass_kg: f64,
    ) -> Result<Self, ParamError> {
        let c = &params;
        check_fields!(c in "chassis" {
            positive: body_mass_kg;
            non_negative: rest_mass_kg, driver_mass_kg;
            positive: wheelbase_m;
        });
        if !(c.cg_to_front_axle_m > 0.0 && c.cg_to_front_axle_m < c.wheelbase_m) {
            return Err(ParamError::invalid(
                "chassis.cg_to_front_axle_m",
                format!(
                    "must lie between the axles (0, {}), is {}",
                    c.wheelbase_m, c.cg_to_front_axle_m
                ),
            ));
        }
        check_fields!(c in "chassis" {
            within(0.05, 2.0): cg_height_m;
            non_negative: drag_area_m2;
            positive: air_density_kg_per_m3;
            within(0.0, 0.1): rolling_resistance_coeff;
            within(0.1, 1.0): wheel_radius_m;
            positive: wheel_inertia_kg_m2;
            within(9.0, 10.5): gravity_m_per_s2;
        });
        let mass_kg = c.body_mass_kg
            + engine_mass_kg
            + battery_mass_kg
            + motor_mass_kg
            + c.rest_mass_kg
            + c.driver_mass_kg;
        let static_front_share = (c.wheelbase_m - c.cg_to_front_axle_m) / c.wheelbase_m;
        Ok(Self {
            params,
            mass_kg,
            static_front_share,
        })
    }

    /// Aerodynamic drag, N (thesis eq. 2.4 with `C = rho Cd A / 2`); opposes the motion.
    #[inline]
    pub fn aero_force_n(&self, speed_m_per_s: f64) -> f64 {
        let c = &self.params;
        0.5 * c.air_density_kg_per_m3 * c.drag_area_m2 * speed_m_per_s * speed_m_per_s.abs()
    }

    /// Rolling resistance, N, for a vehicle moving forward at `speed_m_per_s`.
    #[inline]
    pub fn rolling_force_n(&self, speed_m_per_s: f64) -> f64 {
        let c = &self.params;
        c.rolling_resistance_coeff
            * self.mass_kg
            * c.gravity_m_per_s2
            * crate::driveline::fade_in(speed_m_per_s / ROLLING_ONSET_SPEED_M_PER_S)
    }

    /// Sum of the tyre forces needed to move at `speed` with acceleration `accel` on level road, N
    /// (thesis eqs. 2.5, 2.8-2.9 plus road load).
    #[inline]
    pub fn tyre_force_demand_n(&self, speed_m_per_s: f64, accel_m_per_s2: f64) -> f64 {
        self.mass_kg * accel_m_per_s2
            + self.rolling_force_n(speed_m_per_s)
            + self.aero_force_n(speed_m_per_s)
    }

    /// Normal loads of the front and rear axle, N, under longitudinal acceleration (thesis
    /// eqs. 2.10-2.11: static share plus the transfer `m a h / l`). Their sum is always `m g`.
    ///
    /// ```
    /// let veh = hev_physics::Vehicle::default_vehicle();
    /// let (f, r) = veh.chassis.axle_loads_n(2.0);
    /// assert!((f + r - veh.chassis.mass_kg * 9.81).abs() < 1e-9);
    /// let (f0, _) = veh.chassis.axle_loads_n(0.0);
    /// assert!(f < f0); // accelerating unloads the front axle
    /// ```
    #[inline]
    pub fn axle_loads_n(&self, accel_m_per_s2: f64) -> (f64, f64) {
        let c = &self.params;
        let weight = self.mass_kg * c.gravity_m_per_s2;
        let l = c.wheelbase_m;
        let transfer = self.mass_kg * accel_m_per_s2 * c.cg_height_m / l;
        let front = weight * (l - c.cg_to_front_axle_m) / l - transfer;
        let rear = weight * c.cg_to_front_axle_m / l + transfer;
        (front, rear)
    }

    /// Whether the acceleration can be carried by the road at all (thesis eq. 2.7: `|a| <= mu g`).
    #[inline]
    pub fn acceleration_within_adhesion(&self, accel_m_per_s2: f64, mu: f64) -> bool {
        accel_m_per_s2.abs() <= mu * self.params.gravity_m_per_s2
    }

    /// Kinetic energy of the vehicle body, J.
    #[inline]
    pub fn kinetic_energy_j(&self, speed_m_per_s: f64) -> f64 {
        0.5 * self.mass_kg * speed_m_per_s * speed_m_per_s
    }

    /// Inertia of one axle (two wheels), kg m^2.
    pub fn axle_inertia_kg_m2(&self) -> f64 {
        2.0 * self.params.wheel_inertia_kg_m2
    }
}

#[cfg(test)]
mod tests {
    use crate::vehicle::Vehicle;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn weight_transfer_conserves_total_load(a in -12.0f64..12.0) {
            let veh = Vehicle::default_vehicle();
            let (f, r) = veh.chassis.axle_loads_n(a);
            prop_assert!((f + r - veh.chassis.mass_kg * veh.chassis.params.gravity_m_per_s2).abs() < 1e-8);
        }
    }

    #[test]
    fn braking_loads_the_front() {
        let veh = Vehicle::default_vehicle();
        let (f0, r0) = veh.chassis.axle_loads_n(0.0);
        let (f, r) = veh.chassis.axle_loads_n(-3.0);
        assert!(f > f0 && r < r0);
        assert!((f0 / (f0 + r0) - veh.chassis.static_front_share).abs() < 1e-12);
    }

    #[test]
    fn road_load_at_motorway_speed_is_plausible() {
        // 100 km/h cruise of a mid-size sedan needs about 11-16 kW at the wheels.
        let veh = Vehicle::default_vehicle();
        let v = 100.0 / 3.6;
        let p = veh.chassis.tyre_force_demand_n(v, 0.0) * v;
        assert!(p > 11_000.0 && p < 16_000.0, "{p}");
        assert_eq!(veh.chassis.rolling_force_n(0.0), 0.0);
    }
}
