//! Longitudinal vehicle dynamics: road load and the bicycle model's axle loads with weight
//! transfer (thesis 2.2.1, eqs. 2.1-2.11).

use serde::{Deserialize, Serialize};

use crate::params::Vehicle;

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

/// Aerodynamic drag, N (thesis eq. 2.4 with `C = rho Cd A / 2`); opposes the motion.
#[inline]
pub fn aero_force_n(veh: &Vehicle, speed_m_per_s: f64) -> f64 {
    let c = &veh.params.chassis;
    0.5 * c.air_density_kg_per_m3 * c.drag_area_m2 * speed_m_per_s * speed_m_per_s.abs()
}

/// Rolling resistance, N, for a vehicle moving forward at `speed_m_per_s`.
#[inline]
pub fn rolling_force_n(veh: &Vehicle, speed_m_per_s: f64) -> f64 {
    let c = &veh.params.chassis;
    c.rolling_resistance_coeff
        * veh.mass_kg
        * c.gravity_m_per_s2
        * crate::driveline::fade_in(speed_m_per_s / ROLLING_ONSET_SPEED_M_PER_S)
}

/// Sum of the tyre forces needed to move at `speed` with acceleration `accel` on level road, N
/// (thesis eqs. 2.5, 2.8-2.9 plus road load).
#[inline]
pub fn tyre_force_demand_n(veh: &Vehicle, speed_m_per_s: f64, accel_m_per_s2: f64) -> f64 {
    veh.mass_kg * accel_m_per_s2
        + rolling_force_n(veh, speed_m_per_s)
        + aero_force_n(veh, speed_m_per_s)
}

/// Normal loads of the front and rear axle, N, under longitudinal acceleration (thesis
/// eqs. 2.10-2.11: static share plus the transfer `m a h / l`). Their sum is always `m g`.
///
/// ```
/// let veh = hev_physics::Vehicle::default_vehicle();
/// let (f, r) = hev_physics::chassis::axle_loads_n(&veh, 2.0);
/// assert!((f + r - veh.mass_kg * 9.81).abs() < 1e-9);
/// let (f0, _) = hev_physics::chassis::axle_loads_n(&veh, 0.0);
/// assert!(f < f0); // accelerating unloads the front axle
/// ```
#[inline]
pub fn axle_loads_n(veh: &Vehicle, accel_m_per_s2: f64) -> (f64, f64) {
    let c = &veh.params.chassis;
    let weight = veh.mass_kg * c.gravity_m_per_s2;
    let l = c.wheelbase_m;
    let transfer = veh.mass_kg * accel_m_per_s2 * c.cg_height_m / l;
    let front = weight * (l - c.cg_to_front_axle_m) / l - transfer;
    let rear = weight * c.cg_to_front_axle_m / l + transfer;
    (front, rear)
}

/// Whether the acceleration can be carried by the road at all (thesis eq. 2.7: `|a| <= mu g`).
#[inline]
pub fn acceleration_within_adhesion(veh: &Vehicle, accel_m_per_s2: f64, mu: f64) -> bool {
    accel_m_per_s2.abs() <= mu * veh.params.chassis.gravity_m_per_s2
}

/// Kinetic energy of the vehicle body, J.
#[inline]
pub fn kinetic_energy_j(veh: &Vehicle, speed_m_per_s: f64) -> f64 {
    0.5 * veh.mass_kg * speed_m_per_s * speed_m_per_s
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn weight_transfer_conserves_total_load(a in -12.0f64..12.0) {
            let veh = Vehicle::default_vehicle();
            let (f, r) = axle_loads_n(&veh, a);
            prop_assert!((f + r - veh.mass_kg * veh.params.chassis.gravity_m_per_s2).abs() < 1e-8);
        }
    }

    #[test]
    fn braking_loads_the_front() {
        let veh = Vehicle::default_vehicle();
        let (f0, r0) = axle_loads_n(&veh, 0.0);
        let (f, r) = axle_loads_n(&veh, -3.0);
        assert!(f > f0 && r < r0);
        assert!((f0 / (f0 + r0) - veh.static_front_share).abs() < 1e-12);
    }

    #[test]
    fn road_load_at_motorway_speed_is_plausible() {
        // 100 km/h cruise of a mid-size sedan needs about 11-16 kW at the wheels.
        let veh = Vehicle::default_vehicle();
        let v = 100.0 / 3.6;
        let p = tyre_force_demand_n(&veh, v, 0.0) * v;
        assert!(p > 11_000.0 && p < 16_000.0, "{p}");
        assert_eq!(rolling_force_n(&veh, 0.0), 0.0);
    }
}
