//! Permanent-magnet motor with inverter: peak and continuous torque, heat index, loss map and
//! electrical limit (thesis 2.2.2.4, eqs. 2.25-2.28; 2.3.2.4).

use serde::{Deserialize, Serialize};

use crate::maps::{Table2, TableValues, solve_monotone};
use crate::params::{MotorParams, ParamError, check_fields};

/// The motor's state in the plant (`PlantState::motor`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MotorState {
    /// Heat index (thesis eq. 2.27), in [0, 1]: derates the peak torque towards the
    /// continuous one.
    pub heat_index: f64,
}

impl MotorState {
    /// Advances the heat index over `elapsed_s` at shaft speed `speed_rad_s` and torque
    /// `torque_nm`, within [0, 1].
    #[inline(always)]
    pub fn heat(&mut self, motor: &Motor, elapsed_s: f64, speed_rad_s: f64, torque_nm: f64) {
        self.heat_index = (self.heat_index
            + elapsed_s * motor.heat_index_rate_per_s(speed_rad_s, torque_nm))
        .clamp(0.0, 1.0);
    }
}

/// The motor with its inverter: its parameters and the loss map built from them.
#[derive(Debug, Clone)]
pub struct Motor {
    /// The parameters as loaded.
    pub params: MotorParams,
    /// Motor + inverter loss over (speed, torque), W.
    pub loss: Table2,
}

impl Motor {
    /// Checks the motor's parameters and builds its loss map.
    pub fn new(params: MotorParams) -> Result<Self, ParamError> {
        let m = &params;
        check_fields!(m in "motor" {
            positive: mass_kg, peak_power_w, peak_torque_nm, max_current_a, max_speed_rad_s;
            within(1.0, m.peak_power_w): continuous_power_w;
            within(1.0, m.peak_torque_nm): continuous_torque_nm;
            positive: inertia_kg_m2, heat_index_time_constant_s;
            within(0.0, 1.0): simplified_heat_index;
        });
        let motor_loss = Table2::new(
            "motor.loss_map.loss_w",
            m.loss_map.speed_rad_s.clone(),
            m.loss_map.torque_nm.clone(),
            &m.loss_map.loss_w,
        )?
        .refusing(
            |loss| loss < 0.0,
            "motor.loss_map.loss_w",
            "losses must be >= 0",
        )?;
        if *m.loss_map.torque_nm.first().unwrap_or(&0.0) > -m.peak_torque_nm + 1e-9
            || *m.loss_map.torque_nm.last().unwrap_or(&0.0) < m.peak_torque_nm - 1e-9
        {
            return Err(ParamError::invalid(
                "motor.loss_map.torque_nm",
                format!(
                    "must cover -{0}..{0} N*m (motor.peak_torque_nm)",
                    m.peak_torque_nm
                ),
            ));
        }
        Ok(Self {
            loss: motor_loss,
            params,
        })
    }

    /// Peak torque at `speed`, N*m: constant to the base speed, then constant power; 0 above the
    /// maximum speed.
    #[inline]
    pub fn peak_torque_nm(&self, speed_rad_s: f64) -> f64 {
        let m = &self.params;
        self.torque_curve_nm(m.peak_torque_nm, m.peak_power_w, speed_rad_s)
    }

    /// Continuous (thermally sustainable) torque at `speed`, N*m: the same shape at the continuous
    /// torque and power.
    #[inline]
    pub fn continuous_torque_nm(&self, speed_rad_s: f64) -> f64 {
        let m = &self.params;
        self.torque_curve_nm(m.continuous_torque_nm, m.continuous_power_w, speed_rad_s)
    }

    /// A torque curve of the motor at `speed`, N*m: `torque_nm` to the base speed, then `power_w`;
    /// 0 above the maximum speed.
    #[inline(always)]
    fn torque_curve_nm(&self, torque_nm: f64, power_w: f64, speed_rad_s: f64) -> f64 {
        if speed_rad_s.abs() > self.params.max_speed_rad_s * (1.0 + 1e-9) {
            return 0.0;
        }
        torque_nm.min(power_w / speed_rad_s.abs().max(1e-9))
    }

    /// Mechanical torque limit with heat index `hi` in [0, 1] (eq. 2.27):
    /// `T_peak - HI (T_peak - T_cont)`.
    #[inline]
    pub fn mechanical_torque_limit_nm(&self, speed_rad_s: f64, heat_index: f64) -> f64 {
        let peak = self.peak_torque_nm(speed_rad_s);
        peak - heat_index.clamp(0.0, 1.0) * (peak - self.continuous_torque_nm(speed_rad_s))
    }

    /// Motor and inverter loss, W (the loss map).
    #[inline]
    pub fn loss_w(&self, speed_rad_s: f64, torque_nm: f64) -> f64 {
        self.loss.eval(speed_rad_s.abs(), torque_nm)
    }

    /// Electric power drawn at the DC terminals, W (eq. 2.25): mechanical power plus loss; negative
    /// when generating.
    #[inline]
    pub fn electric_power_w(&self, speed_rad_s: f64, torque_nm: f64) -> f64 {
        torque_nm * speed_rad_s + self.loss_w(speed_rad_s, torque_nm)
    }

    /// Motoring torque limit from an electric power limit `p_max_w` (eq. 2.28: the inverse map),
    /// within the mechanical limit `t_mech_nm`.
    pub fn motoring_torque_limit_nm(&self, speed_rad_s: f64, p_max_w: f64, t_mech_nm: f64) -> f64 {
        if t_mech_nm <= 0.0 || self.electric_power_w(speed_rad_s, 0.0) >= p_max_w {
            return 0.0;
        }
        if self.electric_power_w(speed_rad_s, t_mech_nm) <= p_max_w {
            return t_mech_nm;
        }
        solve_monotone(
            |t| self.electric_power_w(speed_rad_s, t),
            p_max_w,
            0.0,
            t_mech_nm,
            1e-9,
        )
    }

    /// Generating torque limit (a magnitude) from the charge power the battery accepts,
    /// `p_charge_max_w > 0`, within the mechanical limit `t_mech_nm`: the largest braking torque
    /// whose electric power does not exceed the charge limit.
    pub fn generating_torque_limit_nm(
        &self,
        speed_rad_s: f64,
        p_charge_max_w: f64,
        t_mech_nm: f64,
    ) -> f64 {
        if t_mech_nm <= 0.0 {
            return 0.0;
        }
        if self.electric_power_w(speed_rad_s, -t_mech_nm) >= -p_charge_max_w {
            return t_mech_nm;
        }
        -solve_monotone(
            |t| self.electric_power_w(speed_rad_s, t),
            -p_charge_max_w,
            -t_mech_nm,
            0.0,
            1e-9,
        )
    }

    /// Rate of change of the heat index, 1/s: rises while the torque exceeds the continuous torque,
    /// falls below it (the caller keeps HI in [0, 1]).
    #[inline]
    pub fn heat_index_rate_per_s(&self, speed_rad_s: f64, torque_nm: f64) -> f64 {
        let cont = self.continuous_torque_nm(speed_rad_s).max(1e-6);
        let ratio = torque_nm / cont;
        (ratio * ratio - 1.0) / self.params.heat_index_time_constant_s
    }
}

#[cfg(test)]
mod tests {
    use crate::vehicle::Vehicle;

    #[test]
    fn torque_curves_match_the_ratings() {
        let veh = Vehicle::default_vehicle();
        assert_eq!(veh.motor.peak_torque_nm(100.0), 248.0);
        assert!((veh.motor.peak_torque_nm(800.0) * 800.0 - 53_000.0).abs() < 1e-6);
        assert_eq!(veh.motor.peak_torque_nm(900.0), 0.0);
        assert_eq!(veh.motor.mechanical_torque_limit_nm(100.0, 0.0), 248.0);
        assert_eq!(veh.motor.mechanical_torque_limit_nm(100.0, 1.0), 135.0);
    }

    #[test]
    fn efficiency_is_realistic() {
        let veh = Vehicle::default_vehicle();
        let eta = |w: f64, t: f64| t * w / veh.motor.electric_power_w(w, t);
        assert!(eta(300.0, 100.0) > 0.92 && eta(300.0, 100.0) < 0.96);
        assert!(eta(50.0, 100.0) < 0.85);
        // generating: electric power out is less than mechanical power in
        let p = veh.motor.electric_power_w(300.0, -100.0);
        assert!(p < 0.0 && -p < 30_000.0);
    }

    #[test]
    fn electrical_limits_invert_the_map() {
        let veh = Vehicle::default_vehicle();
        let t = veh.motor.motoring_torque_limit_nm(400.0, 20_000.0, 130.0);
        assert!((veh.motor.electric_power_w(400.0, t) - 20_000.0).abs() < 1e-3);
        let g = veh.motor.generating_torque_limit_nm(400.0, 10_000.0, 130.0);
        assert!((veh.motor.electric_power_w(400.0, -g) + 10_000.0).abs() < 1e-3);
        assert_eq!(
            veh.motor.generating_torque_limit_nm(100.0, 1e6, 200.0),
            200.0
        );
    }
}
