//! Driver: a PI speed tracker with feed-forward of the cycle's acceleration and road load,
//! producing the wheel torque demand (accelerator above zero, brake below). Its step
//! ([`crate::vehicle::Vehicle::driver_step`]) is a method of the vehicle, whose equivalent mass
//! the feed-forward needs.

use crate::params::{DriverParams, ParamError, check_fields};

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
