//! Gearbox, final drives and the integrated transfer case (thesis 2.2.2.1, 2.2.2.5; eqs.
//! 2.12-2.20, 2.29-2.30), and the shift schedule's load and speed shares (thesis 2.3.2.5).
//!
//! Torque path: engine + motor (one shaft, ratio 1) -> gearbox (ratio G, constant loss torque
//! at its input) -> transfer case (front share K = TSF, rear 1 - K) -> front and rear final
//! drives (ratio g_f, constant loss torque at the wheel side) -> axles. Loss torques oppose the
//! rotation, so the same equations hold for traction and for regeneration while the vehicle
//! moves forward. The torques through the whole path
//! ([`crate::vehicle::Vehicle::axle_torques_from_shaft_nm`]) and the shift schedule
//! ([`crate::vehicle::Vehicle::next_gear`]), which read the engine and the chassis too, are
//! methods of the vehicle.

use serde::{Deserialize, Serialize};

use crate::params::{
    FinalDriveParams, GearboxParams, ParamError, TransferCaseParams, check_fields, positive,
};

/// The gearbox's state in the plant (`PlantState::gearbox`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GearboxState {
    /// Engaged gear, 0 for neutral.
    pub gear: u8,
    /// Shaft (motor) speed, rad/s: follows the axles in gear, 0 in neutral.
    pub shaft_speed_rad_s: f64,
}

/// The transfer case's state in the plant (`PlantState::transfer_case`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TransferCaseState {
    /// Realised front share of the clutch (it follows the commanded TSF, first order).
    pub split_front: f64,
}

/// Angular speed scale below which the constant loss torques fade out (`tanh(w / this)`), rad/s,
/// so that a shaft at rest has no loss torque and the plant needs no stick-slip logic.
pub const LOSS_ONSET_SPEED_RAD_S: f64 = 0.5;

/// `tanh(x)`, returning the limit +-1 where it equals it in double precision (|x| > 20) without
/// the library call: the loss and rolling-resistance fade-ins sit there whenever the car moves.
#[inline]
pub fn fade_in(x: f64) -> f64 {
    // at rest (x = 0, tanh(0) = 0) and at speed the value needs no tanh
    if x == 0.0 {
        0.0
    } else if x.abs() > 20.0 {
        x.signum()
    } else {
        libm::tanh(x)
    }
}

/// The gearbox: its ratios, losses, inertia and shift schedule.
#[derive(Debug, Clone)]
pub struct Gearbox {
    /// The parameters as loaded.
    pub params: GearboxParams,
}

impl Gearbox {
    /// Checks the gearbox's parameters and its shift schedule.
    pub fn new(params: GearboxParams) -> Result<Self, ParamError> {
        let g = &params;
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
        check_fields!(g in "gearbox" {
            non_negative: loss_torque_nm, neutral_loss_torque_nm;
            positive: inertia_kg_m2;
        });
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
        check_fields!(g in "gearbox" {
            within(0.0, 1.0): standstill_speed_m_per_s;
        });
        Ok(Self { params })
    }

    /// Number of forward gears.
    pub fn gear_count(&self) -> u8 {
        self.params.ratios.len() as u8
    }

    /// Gearbox ratio of `gear` (1-based); 0 in neutral.
    pub fn gear_ratio(&self, gear: u8) -> f64 {
        if gear == 0 {
            0.0
        } else {
            self.params.ratios[(gear as usize - 1).min(self.params.ratios.len() - 1)]
        }
    }

    /// Gearbox loss torque at the input shaft, N*m, at shaft speed `w` (eq. 2.29; neutral: the
    /// freewheel loss of thesis 2.3.2.5).
    #[inline]
    pub fn loss_torque_nm(&self, gear: u8, shaft_speed_rad_s: f64) -> f64 {
        let g = &self.params;
        let t = if gear == 0 {
            g.neutral_loss_torque_nm
        } else {
            g.loss_torque_nm
        };
        t * fade_in(shaft_speed_rad_s / LOSS_ONSET_SPEED_RAD_S)
    }
}

/// The front and rear final drives (alike): ratio and loss.
#[derive(Debug, Clone)]
pub struct FinalDrive {
    /// The parameters as loaded.
    pub params: FinalDriveParams,
}

impl FinalDrive {
    /// Checks the final drives' parameters.
    pub fn new(params: FinalDriveParams) -> Result<Self, ParamError> {
        check_fields!(params in "final_drive" {
            positive: ratio;
            non_negative: loss_torque_nm;
        });
        Ok(Self { params })
    }

    /// Final-drive loss torque of one axle at the wheel side, N*m (eq. 2.30).
    #[inline]
    pub fn loss_torque_nm(&self, axle_speed_rad_s: f64) -> f64 {
        self.params.loss_torque_nm * fade_in(axle_speed_rad_s / LOSS_ONSET_SPEED_RAD_S)
    }
}

/// The transfer case's clutch: its response and the front share used when none is commanded.
#[derive(Debug, Clone)]
pub struct TransferCase {
    /// The parameters as loaded.
    pub params: TransferCaseParams,
    /// Front share used when no TSF is given (the parameter, or the chassis's static load
    /// share when that is 0).
    pub default_tsf: f64,
}

impl TransferCase {
    /// Checks the transfer case's parameters; `static_front_share` is the chassis's static front
    /// axle load share, the default TSF when the parameter is 0.
    pub fn new(params: TransferCaseParams, static_front_share: f64) -> Result<Self, ParamError> {
        check_fields!(params in "transfer_case" {
            within(1e-3, 10.0): response_time_s;
            within(0.0, 1.0): static_front_share;
        });
        let default_tsf = if params.static_front_share > 0.0 {
            params.static_front_share
        } else {
            static_front_share
        };
        Ok(Self {
            params,
            default_tsf,
        })
    }

    /// Exact step of the clutch's first-order response over `dt`: returns (split at the end,
    /// mean split over the step) from the split `from` towards the command `to`.
    #[inline]
    pub fn clutch_response(&self, from: f64, to: f64, dt_s: f64) -> (f64, f64) {
        let tau = self.params.response_time_s;
        let decay = clutch_decay_over(tau, dt_s);
        let mean_weight = tau / dt_s * (1.0 - decay);
        (
            clutch_response_with_decay(from, to, decay),
            to + (from - to) * mean_weight,
        )
    }
}

/// Transfer-case input speed per axle speeds, rad/s at the final-drive input side divided by
/// g_f: the torque-weighted mean `K w_f + (1 - K) w_r`.
///
/// The thesis's eq. 2.20 uses the plain mean, which is this for K = 0.5; for other splits only
/// the torque-weighted mean conserves power in a lossless torque-splitting device
/// (`T w_in = K T w_f + (1 - K) T w_r`).
#[inline]
pub fn transfer_case_speed_rad_s(split_front: f64, front_rad_s: f64, rear_rad_s: f64) -> f64 {
    split_front * front_rad_s + (1.0 - split_front) * rear_rad_s
}

/// Rear rotational speed ratio (RRSR), thesis eq. 2.15:
/// `0.5 + (w_r - w_f) / (0.5 (w_r + w_f))`; 0.5 when both axles turn alike (and at rest).
#[inline]
pub fn rear_rotational_speed_ratio(front_rad_s: f64, rear_rad_s: f64) -> f64 {
    let mean = 0.5 * (front_rad_s + rear_rad_s);
    if mean.abs() < 1e-9 {
        0.5
    } else {
        0.5 + (rear_rad_s - front_rad_s) / mean
    }
}

/// The thesis's wheel slip from RRSR (eq. 2.16): `RRSR - 0.5`.
#[inline]
pub fn wheel_slip_from_rrsr(rrsr: f64) -> f64 {
    rrsr - 0.5
}

/// RRSR of two axles with longitudinal slips `s_f`, `s_r` (`w r = v (1 + s)`), independent of speed.
#[inline]
pub fn rrsr_from_slips(slip_front: f64, slip_rear: f64) -> f64 {
    0.5 + (slip_rear - slip_front) / (1.0 + 0.5 * (slip_front + slip_rear))
}

/// exp(-dt / tau) for a clutch response time `tau` of `response_time_s` (the plant derives it
/// once per run for its usual internal step: `plant::StepConstants`).
#[inline]
pub fn clutch_decay_over(response_time_s: f64, dt_s: f64) -> f64 {
    libm::exp(-dt_s / response_time_s)
}

/// The split at the end of a step of [`TransferCase::clutch_response`] with its decay factor given.
#[inline]
pub fn clutch_response_with_decay(from: f64, to: f64, decay: f64) -> f64 {
    to + (from - to) * decay
}

/// Share of the engine's full-load wheel torque above which the schedule shifts down (kickdown).
pub const KICKDOWN_LOAD_SHARE: f64 = 0.95;
/// Share of the next gear's full-load wheel torque above which an upshift is held back.
pub const UPSHIFT_HOLD_LOAD_SHARE: f64 = 0.85;
/// Share of the engine's maximum speed at which the schedule shifts up whatever the load.
pub const UPSHIFT_SPEED_SHARE: f64 = 0.95;
/// Share of the engine's maximum speed a kickdown may reach.
pub const KICKDOWN_SPEED_SHARE: f64 = 0.9;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::Vehicle;

    #[test]
    fn rrsr_is_half_without_slip_difference() {
        assert_eq!(rear_rotational_speed_ratio(50.0, 50.0), 0.5);
        assert!(rear_rotational_speed_ratio(50.0, 51.0) > 0.5);
        let (sf, sr) = (0.01, 0.03);
        let v = 20.0;
        let r = 0.31;
        let direct = rear_rotational_speed_ratio(v * (1.0 + sf) / r, v * (1.0 + sr) / r);
        assert!((direct - rrsr_from_slips(sf, sr)).abs() < 1e-12);
    }

    #[test]
    fn clutch_response_is_exact_first_order() {
        let veh = Vehicle::default_vehicle();
        let (end, mean) = veh.transfer_case.clutch_response(0.0, 1.0, 1.0);
        let tau = veh.transfer_case.params.response_time_s;
        assert!((end - (1.0 - libm::exp(-1.0 / tau))).abs() < 1e-12);
        assert!(mean > 0.0 && mean < end);
        // two half steps = one full step
        let (h1, _) = veh.transfer_case.clutch_response(0.2, 0.9, 0.5);
        let (h2, _) = veh.transfer_case.clutch_response(h1, 0.9, 0.5);
        let (full, _) = veh.transfer_case.clutch_response(0.2, 0.9, 1.0);
        assert!((h2 - full).abs() < 1e-12);
    }
}
