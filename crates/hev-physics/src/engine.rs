//! Spark-ignition engine: full-load torque, fuel map, idle and fuel cut-off, motored drag,
//! and the coolant thermal state (thesis 2.2.2.2 eq. 2.21, 2.3.2.2).
//!
//! The fuel map is over brake (output) torque, so the friction loss `P_loss,eng` of eq. 2.21 is
//! inside the map; the drag curve is that loss when the engine is dragged with fuel cut.

use serde::{Deserialize, Serialize};

use crate::driveline::GearboxState;
use crate::maps::{Table1, Table2, TableValues};
use crate::params::{EngineParams, ParamError, check_fields};

/// Time over which the motor supplies an engine start's energy (cranking), s.
pub const CRANK_TIME_S: f64 = 0.3;

/// Efficiency with which the engine's own fuel raises its speed to the shaft's before the
/// clutch closes (rev matching after idling declutched).
pub const REV_MATCH_EFFICIENCY: f64 = 0.25;

/// Reference temperature of the cold-start fuel penalty (the FTP-75 start), K.
pub const COLD_REFERENCE_TEMPERATURE_K: f64 = 293.15;

/// The engine: its parameters and the full-load and drag curves and fuel map built from them.
#[derive(Debug, Clone)]
pub struct Engine {
    /// The parameters as loaded.
    pub params: EngineParams,
    /// Full-load torque over speed.
    pub max_torque: Table1,
    /// Lowest value of the full-load curve, N*m.
    pub min_full_load_torque_nm: f64,
    /// Motored drag torque over speed.
    pub drag_torque: Table1,
    /// Hot-engine fuel rate over (speed, brake torque), g/s.
    pub fuel_map: Table2,
}

impl Engine {
    /// Checks the engine's parameters and builds its full-load and drag curves and fuel map.
    pub fn new(params: EngineParams) -> Result<Self, ParamError> {
        let e = &params;
        check_fields!(e in "engine" {
            positive: mass_kg, displacement_l, peak_power_w, inertia_kg_m2, idle_speed_rad_s;
        });
        if e.max_speed_rad_s <= e.idle_speed_rad_s || !e.max_speed_rad_s.is_finite() {
            return Err(ParamError::invalid(
                "engine.max_speed_rad_s",
                "must exceed engine.idle_speed_rad_s",
            ));
        }
        check_fields!(e in "engine" {
            within(e.idle_speed_rad_s, e.max_speed_rad_s): fuel_cutoff_speed_rad_s;
            non_negative: idle_fuel_rate_g_per_s;
            within(1e7, 1.5e8): fuel_lower_heating_value_j_per_kg;
            within(0.5, 1.0): fuel_density_kg_per_l;
        });
        let engine_max_torque = Table1::new(
            "engine.max_torque_nm",
            e.torque_curve_speed_rad_s.clone(),
            e.max_torque_nm.clone(),
        )?
        .refusing(
            |t| t <= 0.0,
            "engine.max_torque_nm",
            "every value must be > 0",
        )?;
        let engine_drag_torque = Table1::new(
            "engine.drag_curve",
            e.drag_curve.speed_rad_s.clone(),
            e.drag_curve.torque_nm.clone(),
        )?
        .refusing(
            |t| t < 0.0,
            "engine.drag_curve.torque_nm",
            "drag torques are magnitudes, must be >= 0",
        )?;
        let fuel_map = Table2::new(
            "engine.fuel_map.fuel_rate_g_per_s",
            e.fuel_map.speed_rad_s.clone(),
            e.fuel_map.torque_nm.clone(),
            &e.fuel_map.fuel_rate_g_per_s,
        )?
        .refusing(
            |rate| rate < 0.0,
            "engine.fuel_map.fuel_rate_g_per_s",
            "fuel rates must be >= 0",
        )?;
        let th = &e.thermal;
        check_fields!(th in "engine.thermal" {
            positive: coolant_heat_capacity_j_per_k;
            within(0.0, 1.0): loss_share_to_coolant;
            within(300.0, 400.0): thermostat_temperature_k;
            non_negative: radiator_conductance_w_per_k, ambient_conductance_w_per_k;
            within(0.0, 2.0): cold_fuel_penalty;
            within(230.0, 400.0): initial_coolant_temperature_k;
        });
        Ok(Self {
            min_full_load_torque_nm: engine_max_torque
                .ys()
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
            max_torque: engine_max_torque,
            drag_torque: engine_drag_torque,
            fuel_map,
            params,
        })
    }

    /// Full-load (maximum brake) torque at `speed`, N*m; zero above the maximum speed.
    #[inline]
    pub fn max_torque_nm(&self, speed_rad_s: f64) -> f64 {
        if speed_rad_s > self.params.max_speed_rad_s * (1.0 + 1e-9) {
            0.0
        } else {
            self.max_torque.eval(speed_rad_s)
        }
    }

    /// Drag torque (a magnitude) of the engine dragged at `speed` with fuel cut, N*m.
    #[inline]
    pub fn drag_torque_nm(&self, speed_rad_s: f64) -> f64 {
        self.drag_torque.eval(speed_rad_s)
    }

    /// Fuel rate of the hot engine at `speed` and brake torque `torque >= 0`, g/s (the map;
    /// at zero torque and idle speed it is the idle rate).
    #[inline]
    pub fn hot_fuel_rate_g_per_s(&self, speed_rad_s: f64, torque_nm: f64) -> f64 {
        self.fuel_map.eval(speed_rad_s, torque_nm.max(0.0))
    }

    /// Fuel rate of the hot engine coupled to the shaft at any brake torque, g/s: the map for
    /// `torque >= 0`; with fuel cut at the full motored drag (`torque <= -drag`); in between, the
    /// throttled engine brakes less than its drag and burns fuel in proportion, falling linearly from
    /// the map's zero-torque rate to nothing at the drag.
    #[inline]
    pub fn coupled_fuel_rate_g_per_s(&self, speed_rad_s: f64, torque_nm: f64) -> f64 {
        if torque_nm >= 0.0 {
            return self.hot_fuel_rate_g_per_s(speed_rad_s, torque_nm);
        }
        let drag = self.drag_torque_nm(speed_rad_s);
        if torque_nm <= -drag || drag <= 0.0 {
            0.0
        } else {
            self.hot_fuel_rate_g_per_s(speed_rad_s, 0.0) * (torque_nm + drag) / drag
        }
    }

    /// Constant fuel rate while idling declutched (thesis 2.2.2.2), g/s.
    #[inline]
    pub fn idle_fuel_rate_g_per_s(&self) -> f64 {
        self.params.idle_fuel_rate_g_per_s
    }

    /// Fuel multiplier of a cold engine (higher friction and enrichment while the coolant is below
    /// the thermostat temperature), linear in the temperature deficit, 1 when warm.
    #[inline]
    pub fn cold_fuel_factor(&self, coolant_k: f64) -> f64 {
        let th = &self.params.thermal;
        let deficit = (th.thermostat_temperature_k - coolant_k)
            / (th.thermostat_temperature_k - COLD_REFERENCE_TEMPERATURE_K);
        1.0 + th.cold_fuel_penalty * deficit.max(0.0)
    }

    /// Engine speed when it runs and the shaft turns at `shaft_speed`: the clutch between engine and
    /// shaft slips below idle speed (launch), so the engine never runs slower than idle.
    #[inline]
    pub fn running_speed_rad_s(&self, shaft_speed_rad_s: f64) -> f64 {
        shaft_speed_rad_s.max(self.params.idle_speed_rad_s)
    }

    /// Whether the engine may stay coupled with fuel cut while braking at this shaft speed.
    #[inline]
    pub fn fuel_cut_possible(&self, shaft_speed_rad_s: f64) -> bool {
        shaft_speed_rad_s >= self.params.fuel_cutoff_speed_rad_s
    }

    /// Fuel chemical power, W, of a fuel rate in g/s.
    #[inline]
    pub fn fuel_power_w(&self, fuel_rate_g_per_s: f64) -> f64 {
        fuel_rate_g_per_s * 1e-3 * self.params.fuel_lower_heating_value_j_per_kg
    }

    /// Rate of change of the coolant temperature, K/s, given the fuel power and the brake power:
    /// a share of the engine's heat goes to the coolant; the radiator opens above the thermostat
    /// temperature; the block loses a little heat to ambient air at all times.
    pub fn coolant_temperature_rate_k_per_s(
        &self,
        coolant_k: f64,
        fuel_power_w: f64,
        brake_power_w: f64,
        ambient_k: f64,
    ) -> f64 {
        let th = &self.params.thermal;
        let heat_in = th.loss_share_to_coolant * (fuel_power_w - brake_power_w).max(0.0);
        let radiator =
            th.radiator_conductance_w_per_k * (coolant_k - th.thermostat_temperature_k).max(0.0);
        let ambient = th.ambient_conductance_w_per_k * (coolant_k - ambient_k);
        (heat_in - radiator - ambient) / th.coolant_heat_capacity_j_per_k
    }

    /// Fuel mass to volume, l per kg.
    pub fn litres_per_kg(&self) -> f64 {
        1.0 / self.params.fuel_density_kg_per_l
    }

    /// Kinetic energy of the engine alone, J: its share of the shaft's while coupled, at idle
    /// speed while idling declutched, none when off.
    fn kinetic_energy_j(&self, state: EngineState, gear: u8, shaft_rad_s: f64) -> f64 {
        let je = self.params.inertia_kg_m2;
        match state {
            EngineState::Off => 0.0,
            EngineState::Idling => 0.5 * je * self.params.idle_speed_rad_s.powi(2),
            EngineState::Coupled if gear > 0 => 0.5 * je * shaft_rad_s * shaft_rad_s,
            EngineState::Coupled => 0.0,
        }
    }
}

/// Engine state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EngineState {
    /// Stopped.
    Off,
    /// Running at idle speed with the clutch open (or slipping at launch).
    Idling,
    /// Clutch closed: engine turns with the shaft.
    Coupled,
}

/// The engine's state in the plant (`PlantState::engine`): what runs it, how often it started,
/// the start energy the motor still owes it, its coolant temperature and the fuel it burnt.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EngineStatus {
    /// Off, idling declutched or coupled.
    pub state: EngineState,
    /// Engine starts so far.
    pub starts: u32,
    /// Start energy the motor still owes the engine (drawn over [`CRANK_TIME_S`]), J.
    pub crank_energy_pending_j: f64,
    /// Coolant temperature, K.
    pub coolant_temperature_k: f64,
    /// Fuel burnt since the start, kg.
    pub fuel_mass_kg: f64,
}

impl Default for EngineStatus {
    fn default() -> Self {
        Self {
            state: EngineState::Off,
            starts: 0,
            crank_energy_pending_j: 0.0,
            coolant_temperature_k: 0.0,
            fuel_mass_kg: 0.0,
        }
    }
}

impl EngineStatus {
    /// Advances the coolant temperature over `elapsed_s` with fuel power `fuel_power_w` in and
    /// brake power `brake_power_w` (>= 0) out, towards the ambient temperature
    /// `ambient_temperature_k`.
    #[inline(always)]
    pub fn warm(
        &mut self,
        engine: &Engine,
        ambient_temperature_k: f64,
        elapsed_s: f64,
        fuel_power_w: f64,
        brake_power_w: f64,
    ) {
        self.coolant_temperature_k += elapsed_s
            * engine.coolant_temperature_rate_k_per_s(
                self.coolant_temperature_k,
                fuel_power_w,
                brake_power_w,
                ambient_temperature_k,
            );
    }

    /// Starts, stops, couples or declutches the engine for the command (`engine_wanted`: a
    /// torque split ratio above 0) in gear `gear` at shaft speed `shaft` (rad/s); returns the
    /// energy the change dissipates (net of what starting and rev matching put into the
    /// engine's inertia), J, and the fuel burnt to rev-match the engine to the shaft, J.
    #[inline(always)]
    pub fn change_state(
        &mut self,
        engine: &Engine,
        gear: u8,
        shaft: f64,
        engine_wanted: bool,
        traction: bool,
    ) -> (f64, f64) {
        let je = engine.params.inertia_kg_m2;
        let idle = engine.params.idle_speed_rad_s;
        let mut rev_match_fuel_j = 0.0;
        let ke_before_engine = engine.kinetic_energy_j(self.state, gear, shaft);
        let mut crank_added_j = 0.0;
        match (self.state, engine_wanted) {
            (EngineState::Off, true) => {
                self.starts += 1;
                self.state = if traction && gear > 0 && shaft >= idle {
                    EngineState::Coupled
                } else {
                    EngineState::Idling
                };
                let w = if self.state == EngineState::Coupled {
                    shaft
                } else {
                    idle
                };
                crank_added_j = 0.5 * je * w * w;
                self.crank_energy_pending_j += crank_added_j;
            }
            (EngineState::Idling, true) if traction && gear > 0 && shaft >= idle => {
                self.state = EngineState::Coupled;
                rev_match_fuel_j =
                    (0.5 * je * (shaft * shaft - idle * idle)).max(0.0) / REV_MATCH_EFFICIENCY;
            }
            (EngineState::Coupled, true) => {
                let too_slow = if traction {
                    shaft < idle
                } else {
                    !engine.fuel_cut_possible(shaft)
                };
                if too_slow || gear == 0 {
                    self.state = EngineState::Idling;
                }
            }
            (_, false) => self.state = EngineState::Off,
            _ => {}
        }
        let ke_after_engine = engine.kinetic_energy_j(self.state, gear, shaft);
        // Starting (crank) and rev-matching put energy into the engine's inertia; stopping and
        // declutching above idle take it out (a loss).
        let event_loss_j = ke_before_engine - ke_after_engine
            + crank_added_j
            + rev_match_fuel_j * REV_MATCH_EFFICIENCY;
        (event_loss_j, rev_match_fuel_j)
    }
}

/// What an engine state change booked, J: the energy the change dissipated, and the fuel burnt
/// to rev-match the engine to the shaft with the part of it that is lost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineStateChange {
    /// Energy the start, stop, coupling or declutching dissipated (net of what cranking and
    /// rev matching put into the engine's inertia), J.
    pub event_loss_j: f64,
    /// Fuel energy burnt to rev-match the engine to the shaft, J.
    pub rev_match_fuel_j: f64,
    /// Its part not turned into the engine's kinetic energy, J.
    pub rev_match_loss_j: f64,
}

/// The engine's flows over an internal step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineFlows {
    /// Fuel rate including the cold-engine factor, g/s.
    pub fuel_rate_g_per_s: f64,
    /// Fuel power, W.
    pub fuel_power_w: f64,
    /// Mean engine speed, rad/s.
    pub speed_mid_rad_s: f64,
    /// Brake power, W.
    pub brake_power_w: f64,
    /// Fuel energy burnt, J.
    pub fuel_j: f64,
    /// Fuel energy not delivered as brake work, J.
    pub engine_loss_j: f64,
    /// Work the slipping clutch dissipated (engine speed above the shaft's), J.
    pub clutch_loss_j: f64,
}

impl EngineStatus {
    /// The engine's state and clutch ([`EngineStatus::change_state`]) at the sampled part's
    /// updates (`update`), for the gearbox's gear and shaft speed; the rev-match fuel is added
    /// to the fuel burnt. Returns what the change booked (nothing between updates).
    #[inline(always)]
    pub fn sampled_state_step(
        &mut self,
        engine: &Engine,
        gearbox: &GearboxState,
        engine_wanted: bool,
        traction: bool,
        update: bool,
    ) -> Option<EngineStateChange> {
        if !update {
            return None;
        }
        let (event_loss_j, rev_match_j) = self.change_state(
            engine,
            gearbox.gear,
            gearbox.shaft_speed_rad_s,
            engine_wanted,
            traction,
        );
        let (rev_match_fuel_j, rev_match_loss_j) = if rev_match_j > 0.0 {
            self.fuel_mass_kg += rev_match_j / engine.params.fuel_lower_heating_value_j_per_kg;
            (rev_match_j, rev_match_j * (1.0 - REV_MATCH_EFFICIENCY))
        } else {
            (0.0, 0.0)
        };
        Some(EngineStateChange {
            event_loss_j,
            rev_match_fuel_j,
            rev_match_loss_j,
        })
    }

    /// Fuel in (sampled: the fuel map at the update step's mean shaft speed `shaft_mid`, else
    /// `held_fuel_rate_g_per_s`), brake work out through the clutch at `torque_nm`, over `dt`;
    /// the fuel is added to the fuel burnt.
    #[inline(always)]
    pub fn step_flows(
        &mut self,
        engine: &Engine,
        update: bool,
        held_fuel_rate_g_per_s: f64,
        torque_nm: f64,
        shaft_mid: f64,
        dt: f64,
    ) -> EngineFlows {
        let idle = engine.params.idle_speed_rad_s;
        let fuel_rate = if update {
            let hot_fuel = match self.state {
                EngineState::Off => 0.0,
                EngineState::Idling if torque_nm <= 0.0 => engine.idle_fuel_rate_g_per_s(),
                EngineState::Idling => engine.hot_fuel_rate_g_per_s(idle, torque_nm),
                EngineState::Coupled => {
                    engine.coupled_fuel_rate_g_per_s(shaft_mid.max(idle), torque_nm)
                }
            };
            hot_fuel * engine.cold_fuel_factor(self.coolant_temperature_k)
        } else {
            held_fuel_rate_g_per_s
        };
        let fuel_power = engine.fuel_power_w(fuel_rate);
        let speed_mid = match self.state {
            EngineState::Off => 0.0,
            EngineState::Idling => idle,
            EngineState::Coupled => shaft_mid,
        };
        let brake_power = torque_nm * speed_mid;
        self.fuel_mass_kg += fuel_rate * 1e-3 * dt;
        EngineFlows {
            fuel_rate_g_per_s: fuel_rate,
            fuel_power_w: fuel_power,
            speed_mid_rad_s: speed_mid,
            brake_power_w: brake_power,
            fuel_j: fuel_power * dt,
            engine_loss_j: (fuel_power - brake_power) * dt,
            clutch_loss_j: torque_nm * (speed_mid - shaft_mid) * dt,
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::vehicle::Vehicle;

    #[test]
    fn peak_power_matches_the_rating() {
        let veh = Vehicle::default_vehicle();
        let peak = (0..=600)
            .map(|i| {
                let w = 80.0 + i as f64;
                w * veh.engine.max_torque_nm(w)
            })
            .fold(0.0, f64::max);
        assert!(
            (peak - veh.engine.params.peak_power_w).abs() / veh.engine.params.peak_power_w < 0.02,
            "{peak}"
        );
        assert_eq!(veh.engine.max_torque_nm(800.0), 0.0);
    }

    #[test]
    fn bsfc_minimum_is_realistic_and_idle_rate_is_the_map() {
        let veh = Vehicle::default_vehicle();
        let mut best = f64::INFINITY;
        for i in 0..120 {
            let w = 90.0 + 5.0 * i as f64;
            for j in 1..40 {
                let t = 5.0 * j as f64;
                if t <= veh.engine.max_torque_nm(w) {
                    let bsfc = veh.engine.hot_fuel_rate_g_per_s(w, t) / (w * t) * 3.6e6;
                    best = best.min(bsfc);
                }
            }
        }
        assert!((225.0..=250.0).contains(&best), "{best}");
        let idle = veh
            .engine
            .hot_fuel_rate_g_per_s(veh.engine.params.idle_speed_rad_s, 0.0);
        assert!((idle - veh.engine.idle_fuel_rate_g_per_s()).abs() < 1e-3);
    }

    #[test]
    fn cold_engine_burns_more_and_warms_up() {
        let veh = Vehicle::default_vehicle();
        assert!(veh.engine.cold_fuel_factor(293.15) > 1.2);
        assert_eq!(veh.engine.cold_fuel_factor(363.15), 1.0);
        assert!(
            veh.engine
                .coolant_temperature_rate_k_per_s(293.15, 40_000.0, 10_000.0, 293.15)
                > 0.0
        );
        assert!(
            veh.engine
                .coolant_temperature_rate_k_per_s(380.0, 40_000.0, 10_000.0, 293.15)
                < 0.0
        );
    }
}
