//! NiMH battery pack: internal-resistance model with the open-circuit voltage linear in SOC,
//! current and power limits, and a lumped thermal state (thesis 2.2.2.3, eqs. 2.22-2.24;
//! 2.3.2.3).

use serde::{Deserialize, Serialize};

use crate::params::Vehicle;

/// Reference temperature of the resistance tables, K.
pub const RESISTANCE_REFERENCE_K: f64 = 298.15;

/// Width of the SOC band over which the power limits taper to zero at the hard SOC limits.
pub const SOC_TAPER_WIDTH: f64 = 0.05;

/// Open-circuit voltage at `soc`, V (eq. 2.23 solved for Voc: `Voc = Vmin + (Vmax - Vmin) SOC`).
#[inline]
pub fn open_circuit_voltage_v(veh: &Vehicle, soc: f64) -> f64 {
    let b = &veh.params.battery;
    b.open_circuit_voltage_min_v
        + (b.open_circuit_voltage_max_v - b.open_circuit_voltage_min_v) * soc
}

/// Internal resistance, ohm, at `soc` for charging or discharging, at pack temperature `temp_k`.
#[inline]
pub fn resistance_ohm(veh: &Vehicle, soc: f64, charging: bool, temp_k: f64) -> f64 {
    let r25 = if charging {
        veh.charge_resistance.eval(soc)
    } else {
        veh.discharge_resistance.eval(soc)
    };
    let act = veh.params.battery.thermal.resistance_activation_k;
    r25 * (act * (1.0 / temp_k - 1.0 / RESISTANCE_REFERENCE_K)).exp()
}

/// Current, A (positive discharging), that delivers terminal power `power_w` from open-circuit
/// voltage `voc_v` through resistance `r_ohm` (eq. 2.24 with `P = V_out I`):
/// `I = (Voc - sqrt(Voc^2 - 4 R P)) / (2 R)`. `None` when the power exceeds `Voc^2 / (4 R)`.
///
/// ```
/// let i = hev_physics::battery::current_for_power_a(330.0, 0.2, 20_000.0).unwrap();
/// assert!(((330.0 - 0.2 * i) * i - 20_000.0).abs() < 1e-6);
/// ```
#[inline]
pub fn current_for_power_a(voc_v: f64, r_ohm: f64, power_w: f64) -> Option<f64> {
    let disc = voc_v * voc_v - 4.0 * r_ohm * power_w;
    if disc < 0.0 || !disc.is_finite() {
        return None;
    }
    // The rationalised form 2P / (Voc + sqrt(disc)) avoids cancellation at small power.
    Some(2.0 * power_w / (voc_v + disc.sqrt()))
}

/// Current that changes the stored charge, A: the terminal current when discharging, the
/// terminal current times the coulombic efficiency when charging.
#[inline]
pub fn effective_current_a(veh: &Vehicle, current_a: f64) -> f64 {
    if current_a >= 0.0 {
        current_a
    } else {
        current_a * veh.params.battery.charge_coulombic_efficiency
    }
}

/// SOC after `dt` at terminal current `current_a`.
#[inline]
pub fn soc_after(veh: &Vehicle, soc: f64, current_a: f64, dt_s: f64) -> f64 {
    soc - effective_current_a(veh, current_a) * dt_s / veh.capacity_c
}

/// Energy stored between SOC 0 and `soc`, J: `Q ∫ Voc dSOC` (eq. 2.22: a capacitor-like pack).
#[inline]
pub fn stored_energy_j(veh: &Vehicle, soc: f64) -> f64 {
    let b = &veh.params.battery;
    let dv = b.open_circuit_voltage_max_v - b.open_circuit_voltage_min_v;
    veh.capacity_c * (b.open_circuit_voltage_min_v * soc + 0.5 * dv * soc * soc)
}

/// Discharge and charge power limits (both >= 0), W, at `soc` and pack temperature: the power
/// density rating (discharge) or the charge rating, times the temperature factor, tapered to
/// zero at the hard SOC limits.
pub fn power_limits_w(veh: &Vehicle, soc: f64, temp_k: f64) -> (f64, f64) {
    let b = &veh.params.battery;
    let factor = veh.battery_power_factor.eval(temp_k);
    let discharge_taper = ((soc - b.soc_hard_min) / SOC_TAPER_WIDTH).clamp(0.0, 1.0);
    let charge_taper = ((b.soc_hard_max - soc) / SOC_TAPER_WIDTH).clamp(0.0, 1.0);
    (
        veh.discharge_power_max_w * factor * discharge_taper,
        b.charge_power_max_w * factor * charge_taper,
    )
}

/// Rate of change of the pack temperature, K/s, with internal heat `heat_w`.
#[inline]
pub fn temperature_rate_k_per_s(veh: &Vehicle, temp_k: f64, heat_w: f64) -> f64 {
    let th = &veh.params.battery.thermal;
    (heat_w - th.cooling_conductance_w_per_k * (temp_k - th.ambient_temperature_k))
        / th.heat_capacity_j_per_k
}

/// The traction battery's state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BatteryState {
    /// State of charge.
    pub soc: f64,
    /// Pack temperature, K.
    pub temperature_k: f64,
}

impl BatteryState {
    /// Delivers `terminal_power_w` at the terminals for `dt` from open-circuit voltage `voc`
    /// through the discharging or the charging resistance of `(r_dis, r_chg)`, updating the
    /// SOC; returns the current, the resistance it flowed through and the energy lost in the
    /// pack, J.
    #[inline(always)]
    pub fn deliver(
        &mut self,
        veh: &Vehicle,
        terminal_power_w: f64,
        voc: f64,
        (r_dis, r_chg): (f64, f64),
        dt: f64,
    ) -> (f64, f64, f64) {
        let r_batt = if terminal_power_w < 0.0 { r_chg } else { r_dis };
        // Beyond Voc^2/4R no current can deliver the power: the pack sags to its maximum power
        // transfer; the shortfall never happens within the power limits but is guarded for
        // safety.
        let current =
            current_for_power_a(voc, r_batt, terminal_power_w).unwrap_or(voc / (2.0 * r_batt));
        let soc_new = soc_after(veh, self.soc, current, dt);
        let stored_release = stored_energy_j(veh, self.soc) - stored_energy_j(veh, soc_new);
        let delivered = (voc - current * r_batt) * current * dt;
        self.soc = soc_new;
        (current, r_batt, stored_release - delivered)
    }

    /// Advances the pack's temperature over `elapsed_s` with the pack's heat `heat_w`.
    #[inline(always)]
    pub fn warm(&mut self, veh: &Vehicle, elapsed_s: f64, heat_w: f64) {
        self.temperature_k += elapsed_s * temperature_rate_k_per_s(veh, self.temperature_k, heat_w);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn current_solves_the_power_equation(soc in 0.0f64..1.0, frac in -1.0f64..0.99) {
            let veh = Vehicle::default_vehicle();
            let voc = open_circuit_voltage_v(&veh, soc);
            let r = resistance_ohm(&veh, soc, frac < 0.0, 298.15);
            // up to 99 % of the maximum transferable power Voc^2 / 4R, and charging alike
            let p = frac * voc * voc / (4.0 * r);
            let i = current_for_power_a(voc, r, p).unwrap();
            prop_assert!(((voc - r * i) * i - p).abs() < 1e-6 * (1.0 + p.abs()));
            prop_assert!(i.signum() == p.signum() || p == 0.0);
        }
    }

    #[test]
    fn too_much_power_has_no_current() {
        assert!(current_for_power_a(300.0, 0.2, 300.0 * 300.0 / 0.8 + 1.0).is_none());
    }

    #[test]
    fn soc_follows_the_thesis_voltage_definition() {
        let veh = Vehicle::default_vehicle();
        assert_eq!(open_circuit_voltage_v(&veh, 0.0), 250.0);
        assert_eq!(open_circuit_voltage_v(&veh, 1.0), 400.0);
        // one hour at 28 A empties the 28 Ah pack
        assert!((soc_after(&veh, 1.0, 28.0, 3600.0)).abs() < 1e-12);
        // stored energy is the integral of Voc dq
        let e = stored_energy_j(&veh, 0.7) - stored_energy_j(&veh, 0.4);
        let mid_voc = open_circuit_voltage_v(&veh, 0.55);
        assert!((e - mid_voc * 0.3 * veh.capacity_c).abs() < 1e-6);
    }

    #[test]
    fn limits_taper_and_cold_pack_is_weaker() {
        let veh = Vehicle::default_vehicle();
        let (d, c) = power_limits_w(&veh, 0.55, 298.15);
        assert!(d > 70_000.0 && c == 50_000.0);
        assert_eq!(power_limits_w(&veh, 0.05, 298.15).0, 0.0);
        assert_eq!(power_limits_w(&veh, 0.97, 298.15).1, 0.0);
        assert!(power_limits_w(&veh, 0.55, 263.15).0 < d);
        assert!(
            resistance_ohm(&veh, 0.5, false, 263.15) > resistance_ohm(&veh, 0.5, false, 298.15)
        );
    }
}
