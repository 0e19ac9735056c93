//! NiMH battery pack: internal-resistance model with the open-circuit voltage linear in SOC,
//! current and power limits, and a lumped thermal state (thesis 2.2.2.3, eqs. 2.22-2.24;
//! 2.3.2.3).

use serde::{Deserialize, Serialize};

use crate::maps::{Table1, TableValues};
use crate::params::{BatteryParams, ParamError, check_fields};

/// Reference temperature of the resistance tables, K.
pub const RESISTANCE_REFERENCE_K: f64 = 298.15;

/// Width of the SOC band over which the power limits taper to zero at the hard SOC limits.
pub const SOC_TAPER_WIDTH: f64 = 0.05;

/// The traction battery: its parameters and what is derived from them (pack mass, discharge
/// power rating, charge capacity, resistance tables and the power limit over temperature).
#[derive(Debug, Clone)]
pub struct Battery {
    /// The parameters as loaded.
    pub params: BatteryParams,
    /// Pack mass from its energy and the energy density, kg.
    pub mass_kg: f64,
    /// Discharge power limit from the power density, W.
    pub discharge_power_max_w: f64,
    /// Charge capacity, C (A s).
    pub capacity_c: f64,
    /// Discharge resistance over SOC at 25 degC.
    pub discharge_resistance: Table1,
    /// Charge resistance over SOC at 25 degC.
    pub charge_resistance: Table1,
    /// Power-limit factor over pack temperature.
    pub power_factor: Table1,
}

impl Battery {
    /// Pack mass of the parameters `b`, kg: the pack's energy over the energy density.
    pub fn pack_mass_kg(b: &BatteryParams) -> f64 {
        let pack_energy_wh = b.modules as f64 * b.module_nominal_voltage_v * b.capacity_ah;
        pack_energy_wh / b.energy_density_wh_per_kg
    }

    /// Checks the battery's parameters and builds its discharge and charge resistances and its
    /// power-limit factor over temperature.
    pub fn new(params: BatteryParams) -> Result<Self, ParamError> {
        let b = &params;
        if b.modules == 0 {
            return Err(ParamError::invalid("battery.modules", "must be >= 1"));
        }
        check_fields!(b in "battery" {
            positive: module_nominal_voltage_v, capacity_ah, energy_density_wh_per_kg,
                power_density_w_per_kg, open_circuit_voltage_min_v;
        });
        if b.open_circuit_voltage_max_v <= b.open_circuit_voltage_min_v
            || !b.open_circuit_voltage_max_v.is_finite()
        {
            return Err(ParamError::invalid(
                "battery.open_circuit_voltage_max_v",
                "must exceed battery.open_circuit_voltage_min_v",
            ));
        }
        check_fields!(b in "battery" {
            positive: charge_power_max_w, discharge_current_max_a, charge_current_max_a;
            within(0.5, 1.0): charge_coulombic_efficiency;
        });
        let discharge_resistance = Table1::new(
            "battery.discharge_resistance_ohm",
            b.resistance_soc.clone(),
            b.discharge_resistance_ohm.clone(),
        )?;
        let charge_resistance = Table1::new(
            "battery.charge_resistance_ohm",
            b.resistance_soc.clone(),
            b.charge_resistance_ohm.clone(),
        )?;
        // (both tables are built before either is checked, as the file lists them)
        let resistance_refused = |r: f64| r <= 0.0;
        let refused = "resistances must be > 0";
        let discharge_resistance = discharge_resistance.refusing(
            resistance_refused,
            "battery.discharge_resistance_ohm",
            refused,
        )?;
        let charge_resistance = charge_resistance.refusing(
            resistance_refused,
            "battery.charge_resistance_ohm",
            refused,
        )?;
        check_fields!(b in "battery" {
            within(0.0, 0.5): soc_hard_min;
            within(0.5, 1.0): soc_hard_max;
            non_negative: aux_power_w;
        });
        let bt = &b.thermal;
        check_fields!(bt in "battery.thermal" {
            positive: heat_capacity_j_per_k;
            non_negative: cooling_conductance_w_per_k;
            within(230.0, 330.0): ambient_temperature_k;
            within(230.0, 340.0): initial_temperature_k;
            non_negative: resistance_activation_k;
        });
        let battery_power_factor = Table1::new(
            "battery.thermal.power_limit_factor",
            bt.power_limit_temperature_k.clone(),
            bt.power_limit_factor.clone(),
        )?;
        if battery_power_factor
            .ys()
            .iter()
            .any(|&f| !(0.0..=1.0).contains(&f))
        {
            return Err(ParamError::invalid(
                "battery.thermal.power_limit_factor",
                "factors must be in [0, 1]",
            ));
        }
        let mass_kg = Self::pack_mass_kg(b);
        Ok(Self {
            mass_kg,
            discharge_power_max_w: b.power_density_w_per_kg * mass_kg,
            capacity_c: b.capacity_ah * 3600.0,
            discharge_resistance,
            charge_resistance,
            power_factor: battery_power_factor,
            params,
        })
    }

    /// Open-circuit voltage at `soc`, V (eq. 2.23 solved for Voc: `Voc = Vmin + (Vmax - Vmin) SOC`).
    #[inline]
    pub fn open_circuit_voltage_v(&self, soc: f64) -> f64 {
        let b = &self.params;
        b.open_circuit_voltage_min_v
            + (b.open_circuit_voltage_max_v - b.open_circuit_voltage_min_v) * soc
    }

    /// Internal resistance, ohm, at `soc` for charging or discharging, at pack temperature `temp_k`.
    #[inline]
    pub fn resistance_ohm(&self, soc: f64, charging: bool, temp_k: f64) -> f64 {
        let r25 = if charging {
            self.charge_resistance.eval(soc)
        } else {
            self.discharge_resistance.eval(soc)
        };
        let act = self.params.thermal.resistance_activation_k;
        r25 * libm::exp(act * (1.0 / temp_k - 1.0 / RESISTANCE_REFERENCE_K))
    }

    /// Current that changes the stored charge, A: the terminal current when discharging, the
    /// terminal current times the coulombic efficiency when charging.
    #[inline]
    pub fn effective_current_a(&self, current_a: f64) -> f64 {
        if current_a >= 0.0 {
            current_a
        } else {
            current_a * self.params.charge_coulombic_efficiency
        }
    }

    /// SOC after `dt` at terminal current `current_a`.
    #[inline]
    pub fn soc_after(&self, soc: f64, current_a: f64, dt_s: f64) -> f64 {
        soc - self.effective_current_a(current_a) * dt_s / self.capacity_c
    }

    /// Energy stored between SOC 0 and `soc`, J: `Q ∫ Voc dSOC` (eq. 2.22: a capacitor-like pack).
    #[inline]
    pub fn stored_energy_j(&self, soc: f64) -> f64 {
        let b = &self.params;
        let dv = b.open_circuit_voltage_max_v - b.open_circuit_voltage_min_v;
        self.capacity_c * (b.open_circuit_voltage_min_v * soc + 0.5 * dv * soc * soc)
    }

    /// Discharge and charge power limits (both >= 0), W, at `soc` and pack temperature: the power
    /// density rating (discharge) or the charge rating, times the temperature factor, tapered to
    /// zero at the hard SOC limits.
    #[inline]
    pub fn power_limits_w(&self, soc: f64, temp_k: f64) -> (f64, f64) {
        let b = &self.params;
        let factor = self.power_factor.eval(temp_k);
        let discharge_taper = ((soc - b.soc_hard_min) / SOC_TAPER_WIDTH).clamp(0.0, 1.0);
        let charge_taper = ((b.soc_hard_max - soc) / SOC_TAPER_WIDTH).clamp(0.0, 1.0);
        (
            self.discharge_power_max_w * factor * discharge_taper,
            b.charge_power_max_w * factor * charge_taper,
        )
    }

    /// Rate of change of the pack temperature, K/s, with internal heat `heat_w`.
    #[inline]
    pub fn temperature_rate_k_per_s(&self, temp_k: f64, heat_w: f64) -> f64 {
        let th = &self.params.thermal;
        (heat_w - th.cooling_conductance_w_per_k * (temp_k - th.ambient_temperature_k))
            / th.heat_capacity_j_per_k
    }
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
        battery: &Battery,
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
        let soc_new = battery.soc_after(self.soc, current, dt);
        let stored_release = battery.stored_energy_j(self.soc) - battery.stored_energy_j(soc_new);
        let delivered = (voc - current * r_batt) * current * dt;
        self.soc = soc_new;
        (current, r_batt, stored_release - delivered)
    }

    /// Advances the pack's temperature over `elapsed_s` with the pack's heat `heat_w`.
    #[inline(always)]
    pub fn warm(&mut self, battery: &Battery, elapsed_s: f64, heat_w: f64) {
        self.temperature_k +=
            elapsed_s * battery.temperature_rate_k_per_s(self.temperature_k, heat_w);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::Vehicle;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn current_solves_the_power_equation(soc in 0.0f64..1.0, frac in -1.0f64..0.99) {
            let veh = Vehicle::default_vehicle();
            let voc = veh.battery.open_circuit_voltage_v(soc);
            let r = veh.battery.resistance_ohm(soc, frac < 0.0, 298.15);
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
        assert_eq!(veh.battery.open_circuit_voltage_v(0.0), 250.0);
        assert_eq!(veh.battery.open_circuit_voltage_v(1.0), 400.0);
        // one hour at 28 A empties the 28 Ah pack
        assert!((veh.battery.soc_after(1.0, 28.0, 3600.0)).abs() < 1e-12);
        // stored energy is the integral of Voc dq
        let e = veh.battery.stored_energy_j(0.7) - veh.battery.stored_energy_j(0.4);
        let mid_voc = veh.battery.open_circuit_voltage_v(0.55);
        assert!((e - mid_voc * 0.3 * veh.battery.capacity_c).abs() < 1e-6);
    }

    #[test]
    fn limits_taper_and_cold_pack_is_weaker() {
        let veh = Vehicle::default_vehicle();
        let (d, c) = veh.battery.power_limits_w(0.55, 298.15);
        assert!(d > 70_000.0 && c == 50_000.0);
        assert_eq!(veh.battery.power_limits_w(0.05, 298.15).0, 0.0);
        assert_eq!(veh.battery.power_limits_w(0.97, 298.15).1, 0.0);
        assert!(veh.battery.power_limits_w(0.55, 263.15).0 < d);
        assert!(
            veh.battery.resistance_ohm(0.5, false, 263.15)
                > veh.battery.resistance_ohm(0.5, false, 298.15)
        );
    }
}
