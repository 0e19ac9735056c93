//! Mechanical friction brakes on both axles, distributed electronically (EBD) so that the axle
//! forces come as close as friction brakes allow to the ideal distribution (force proportional
//! to axle load: both axles at the same utilisation of their adhesion).

use crate::params::{BrakeParams, ParamError, check_fields};

/// The friction brakes.
#[derive(Debug, Clone)]
pub struct Brakes {
    /// The parameters as loaded.
    pub params: BrakeParams,
}

impl Brakes {
    /// Checks the brakes' parameters.
    pub fn new(params: BrakeParams) -> Result<Self, ParamError> {
        check_fields!(params in "brakes" {
            positive: max_torque_per_axle_nm;
        });
        Ok(Self { params })
    }
}

/// Friction brake forces (each <= 0), N, on the front and rear axle, that together with the
/// powertrain's axle forces `pt_front_n`, `pt_rear_n` give the total braking force
/// `total_force_n` (< 0). Brakes only retard: an axle whose powertrain force already exceeds its
/// ideal share gets no friction brake and the other axle takes the rest.
///
/// ```
/// use hev_physics::brakes::friction_brake_forces_n;
/// // no regeneration: ideal split by load
/// let (f, r) = friction_brake_forces_n(-1000.0, 0.0, 0.0, 6000.0, 4000.0);
/// assert!((f + 600.0).abs() < 1e-9 && (r + 400.0).abs() < 1e-9);
/// // regeneration through the front covers more than the front's ideal share
/// let (f, r) = friction_brake_forces_n(-1000.0, -800.0, 0.0, 6000.0, 4000.0);
/// assert_eq!(f, 0.0);
/// assert!((r + 200.0).abs() < 1e-9);
/// ```
pub fn friction_brake_forces_n(
    total_force_n: f64,
    pt_front_n: f64,
    pt_rear_n: f64,
    load_front_n: f64,
    load_rear_n: f64,
) -> (f64, f64) {
    let remaining = total_force_n - pt_front_n - pt_rear_n;
    if remaining >= 0.0 {
        return (0.0, 0.0);
    }
    let load_total = (load_front_n + load_rear_n).max(1e-9);
    let ideal_front = total_force_n * load_front_n / load_total;
    let ideal_rear = total_force_n - ideal_front;
    let front = ideal_front - pt_front_n;
    let rear = ideal_rear - pt_rear_n;
    if front > 0.0 {
        (0.0, remaining)
    } else if rear > 0.0 {
        (remaining, 0.0)
    } else {
        (front, rear)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn brakes_make_up_the_total_and_only_retard(total in -20_000.0f64..0.0, pf_frac in 0.0f64..1.0, k in 0.0f64..1.0, ff in 2000.0f64..9000.0, fr in 2000.0f64..9000.0) {
            let pt = total * pf_frac;
            let (bf, br) = friction_brake_forces_n(total, pt * k, pt * (1.0 - k), ff, fr);
            prop_assert!(bf <= 0.0 && br <= 0.0);
            prop_assert!((bf + br + pt - total).abs() < 1e-6);
        }
    }
}
