//! Driver: a PI speed tracker with feed-forward of the cycle's acceleration and road load,
//! producing the wheel torque demand (accelerator above zero, brake below).

use crate::params::{DriverParams, ParamError, Vehicle, check_fields};

/// Reference speed below which the driver holds the vehicle at rest with the brake, m/s.
pub const HOLD_REFERENCE_SPEED_M_PER_S: f64 = 0.01;

/// Brake force that holds the car at rest, as a share of its weight.
pub const HOLD_FORCE_SHARE_OF_WEIGHT: f64 = 0.05;

/// The driver's memory: the integral of the speed error, expressed as a force, N.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct DriverState {
    /// Integral action, N.
    pub integral_n: f64,
}

/// The driver: the speed tracker's gains.
#[derive(Debug, Clone)]
pub struct Driver {
    /// The parameters as loaded.
    pub params: DriverParams,
}

impl Driver {
    /// Checks the driver's parameters.
    pub fn new(params: DriverParams) -> Result<Self, ParamError> {
        check_fields!(params in "driver" {
            non_negative: proportional_gain_n_per_m_per_s, integral_gain_n_per_m, integral_limit_n;
        });
        Ok(Self { params })
    }
}

/// One driver update: wheel torque demand, N*m, for reference speed/acceleration and the actual
/// speed, over `dt`. Returns the new state and the demand.
pub fn driver_step(
    veh: &Vehicle,
    state: &DriverState,
    reference_speed_m_per_s: f64,
    reference_accel_m_per_s2: f64,
    speed_m_per_s: f64,
    gear: u8,
    dt_s: f64,
) -> (DriverState, f64) {
    let d = &veh.driver.params;
    let r = veh.chassis.params.wheel_radius_m;
    if reference_speed_m_per_s < HOLD_REFERENCE_SPEED_M_PER_S
        && reference_accel_m_per_s2 <= 0.0
        && speed_m_per_s < 0.5
    {
        let hold =
            HOLD_FORCE_SHARE_OF_WEIGHT * veh.chassis.mass_kg * veh.chassis.params.gravity_m_per_s2;
        return (DriverState { integral_n: 0.0 }, -hold * r);
    }
    let error = reference_speed_m_per_s - speed_m_per_s;
    let integral = (state.integral_n + d.integral_gain_n_per_m * error * dt_s)
        .clamp(-d.integral_limit_n, d.integral_limit_n);
    let launch_gear = if gear == 0 { 1 } else { gear };
    let feed_forward = veh.equivalent_mass_kg(launch_gear, true) * reference_accel_m_per_s2
        + veh.chassis.rolling_force_n(reference_speed_m_per_s)
        + veh.chassis.aero_force_n(reference_speed_m_per_s);
    let force = feed_forward + d.proportional_gain_n_per_m_per_s * error + integral;
    (
        DriverState {
            integral_n: integral,
        },
        force * r,
    )
}
