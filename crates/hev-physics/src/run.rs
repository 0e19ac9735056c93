//! Running the plant over a drive cycle: the reference the driver follows, communication steps
//! split into internal steps of at most [`MAX_STEP_S`], and the run's summary figures.
//! The plant FMU and the native runner `hevsim` both drive the plant through this.

use hev_tables::bracket;
use serde::{Deserialize, Serialize};

use crate::cycle::{Cycle, MU_MAX};
use crate::plant::{self, MAX_STEP_S, PlantInit, PlantInput, PlantState, StepConstants};
use crate::vehicle::Vehicle;

/// The controller's command held over a communication step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SplitCommand {
    /// Torque split ratio, [0, 2].
    pub tsr: f64,
    /// Torque split factor (front share), [0, 1].
    pub tsf: f64,
    /// Regenerative braking allowed.
    pub regen_enabled: bool,
    /// Traction torque reduction, [0, 1].
    pub torque_reduction: f64,
}

impl SplitCommand {
    /// Engine only, static front share, no regeneration: a conventional car.
    pub fn engine_only(veh: &Vehicle) -> Self {
        Self {
            tsr: 1.0,
            tsf: veh.transfer_case.default_tsf,
            regen_enabled: false,
            torque_reduction: 0.0,
        }
    }
}

/// Reference speed, acceleration and road friction at time `t_s` of a cycle: linear
/// interpolation of the speed and the slope of the segment containing `t_s` (0 beyond the end).
pub fn reference_at(cycle: &Cycle, default_mu: f64, t_s: f64) -> (f64, f64, f64) {
    let t = &cycle.time_s;
    let v = cycle.speed_at(t_s);
    let mu = cycle.mu_at(t_s).unwrap_or(default_mu);
    if t.len() < 2 || t_s < t[0] || t_s >= t[t.len() - 1] {
        return (v, 0.0, mu);
    }
    let Some((i, _)) = bracket(t, t_s) else {
        return (v, 0.0, mu);
    };
    let a = (cycle.speed_mps[i + 1] - cycle.speed_mps[i]) / (t[i + 1] - t[i]);
    (v, a, mu)
}

/// [`reference_at`] for the increasing times of one communication step's internal steps (in
/// [`PlantRun::advance`]), with the same results: inside the last segment found, its cached
/// values; otherwise one segment lookup from `hint` (see `Cycle::segment_from`) instead of
/// `reference_at`'s three binary searches.
struct ReferenceCursor<'a> {
    cycle: &'a Cycle,
    default_mu: f64,
    /// Whether every column is as long as the time axis (as parsed cycles are), which the
    /// shared segment needs; otherwise every lookup is [`reference_at`]'s.
    columns_match: bool,
    hint: usize,
    /// The interior segment of the last lookup, whose times the next ones are likely to be in.
    segment: Option<Segment>,
}

/// One segment of the cycle, `time_s[lower] <= t < time_s[lower + 1] < end`, with what
/// `cycle::interpolate` and `reference_at` compute from it.
#[derive(Clone, Copy)]
struct Segment {
    start_s: f64,
    end_s: f64,
    span_s: f64,
    speed_m_per_s: f64,
    speed_change_m_per_s: f64,
    mu: Option<(f64, f64)>,
    accel_m_per_s2: f64,
}

impl Segment {
    /// The interior segment starting at sample `lower` (`lower + 1 < n`).
    fn of(cycle: &Cycle, lower: usize) -> Self {
        let (t, speed) = (&cycle.time_s, &cycle.speed_mps);
        Segment {
            start_s: t[lower],
            end_s: t[lower + 1],
            span_s: t[lower + 1] - t[lower],
            speed_m_per_s: speed[lower],
            speed_change_m_per_s: speed[lower + 1] - speed[lower],
            mu: cycle
                .mu
                .as_deref()
                .map(|m| (m[lower], m[lower + 1] - m[lower])),
            accel_m_per_s2: (speed[lower + 1] - speed[lower]) / (t[lower + 1] - t[lower]),
        }
    }

    fn contains(&self, t_s: f64) -> bool {
        t_s >= self.start_s && t_s < self.end_s
    }

    /// The reference at `t_s` inside the segment: the weight of `hev_tables::bracket` and the
    /// interpolation of `cycle::interpolate`, operation for operation.
    fn reference(&self, t_s: f64, default_mu: f64) -> (f64, f64, f64) {
        let weight = if self.span_s > 0.0 {
            (t_s - self.start_s) / self.span_s
        } else {
            0.0
        };
        let at = |start: f64, change: f64| {
            if weight > 0.0 {
                start + weight * change
            } else {
                start
            }
        };
        let mu = self.mu.map_or(default_mu, |(m, dm)| at(m, dm));
        (
            at(self.speed_m_per_s, self.speed_change_m_per_s),
            self.accel_m_per_s2,
            mu,
        )
    }
}

impl<'a> ReferenceCursor<'a> {
    fn new(cycle: &'a Cycle, default_mu: f64) -> Self {
        let n = cycle.time_s.len();
        Self {
            cycle,
            default_mu,
            columns_match: n >= 2
                && cycle.speed_mps.len() == n
                && cycle.mu.as_ref().is_none_or(|mu| mu.len() == n),
            hint: usize::MAX,
            segment: None,
        }
    }

    #[inline]
    fn at(&mut self, t_s: f64) -> (f64, f64, f64) {
        if let Some(seg) = self.segment
            && seg.contains(t_s)
        {
            return seg.reference(t_s, self.default_mu);
        }
        let cycle = self.cycle;
        let t = &cycle.time_s;
        // Outside the interior segments (and for cycles the shared segment cannot serve):
        // the lookup itself.
        if !(self.columns_match && t_s >= t[0] && t_s < t[t.len() - 1]) {
            return reference_at(cycle, self.default_mu, t_s);
        }
        // t[0] <= t_s < t[n - 1]: the segment `reference_at`'s search finds.
        let Some((lower, _)) = cycle.segment_from(t_s, &mut self.hint) else {
            return reference_at(cycle, self.default_mu, t_s);
        };
        let seg = Segment::of(cycle, lower);
        self.segment = Some(seg);
        seg.reference(t_s, self.default_mu)
    }
}

/// Figures of a run (the `hevsim --json` keys and more).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct RunSummary {
    pub distance_km: f64,
    pub fuel_kg: f64,
    /// Raw fuel consumption, not SOC-corrected, l/100 km.
    pub fuel_l_per_100km: f64,
    pub soc_start: f64,
    pub soc_end: f64,
    pub speed_rms_error_kmh: f64,
    pub mean_slip_pct: f64,
    pub energy_balance_error_pct: f64,
    pub engine_starts: u32,
    /// Net battery energy change (end - start), J.
    pub battery_energy_change_j: f64,
    /// Energy regenerated by the motor while braking, J.
    pub regen_energy_j: f64,
    /// Energy the tyres took out of the car's motion while braking, J (bounds the regeneration).
    pub braking_energy_j: f64,
    /// Energy dissipated in the friction brakes, J.
    pub friction_brake_energy_j: f64,
    /// Energy lost to tyre slip, the integral of sum_axles F_x (w r - v) dt = F_x v s dt, J
    /// (the ledger's `tyre_slip_loss_j`: what slip costs in fuel, SPEC 4).
    pub slip_power_loss_j: f64,
    pub simulated_s: f64,
}

/// A field of a [`PlantRun`] that a run cannot continue from (see [`PlantRun::validate`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("run field {field}: {reason}")]
pub struct RunError {
    /// Path of the field in [`PlantRunData`], e.g. `max_step_s` or `state.hold.tsr`.
    pub field: String,
    /// What is wrong with it.
    pub reason: String,
}

impl RunError {
    fn new(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// The serde form of a [`PlantRun`]: what a saved run holds (the FMU state of the plant). The
/// vehicle is stored as its parameters and the cycle whole, so that a run read back depends on
/// no file; the [`StepConstants`] are derived again. Field order is the format (postcard is
/// positional).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlantRunData {
    /// The vehicle (as its parameters).
    pub vehicle: Vehicle,
    /// The cycle the driver follows.
    pub cycle: Cycle,
    /// Road friction where the cycle has none.
    pub default_mu: f64,
    /// Largest internal step, s.
    pub max_step_s: f64,
    /// SOC at the start.
    pub soc_start: f64,
    /// The plant's state.
    pub state: PlantState,
}

/// A plant driven along a cycle.
///
/// Serialized as [`PlantRunData`]; deserializing validates the vehicle ([`Vehicle::new`]) and
/// then the run ([`PlantRun::validate`]), so a foreign or corrupted saved run is refused with
/// the field that is wrong rather than stepped.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "PlantRunData", into = "PlantRunData")]
pub struct PlantRun {
    /// The vehicle.
    pub veh: Vehicle,
    /// The cycle the driver follows.
    pub cycle: Cycle,
    /// Road friction where the cycle has none.
    pub default_mu: f64,
    /// Largest internal step, s.
    pub max_step_s: f64,
    /// SOC at the start.
    pub soc_start: f64,
    /// The plant's state.
    pub state: PlantState,
    /// Constants of the internal steps, derived from the vehicle.
    pub constants: StepConstants,
}

impl TryFrom<PlantRunData> for PlantRun {
    type Error = RunError;

    fn try_from(data: PlantRunData) -> Result<Self, RunError> {
        let run = PlantRun {
            constants: StepConstants::new(&data.vehicle),
            veh: data.vehicle,
            cycle: data.cycle,
            default_mu: data.default_mu,
            max_step_s: data.max_step_s,
            soc_start: data.soc_start,
            state: data.state,
        };
        run.validate()?;
        Ok(run)
    }
}

impl From<PlantRun> for PlantRunData {
    fn from(run: PlantRun) -> Self {
        PlantRunData {
            vehicle: run.veh,
            cycle: run.cycle,
            default_mu: run.default_mu,
            max_step_s: run.max_step_s,
            soc_start: run.soc_start,
            state: run.state,
        }
    }
}

impl PlantRun {
    /// A run at rest at t = 0.
    pub fn new(veh: Vehicle, cycle: Cycle, default_mu: f64, init: PlantInit) -> Self {
        let state = PlantState::at_rest(&veh, &init);
        let constants = StepConstants::new(&veh);
        Self {
            veh,
            cycle,
            default_mu,
            max_step_s: MAX_STEP_S,
            soc_start: init.soc,
            state,
            constants,
        }
    }

    /// Checks what stepping and reporting the run rely on beyond the vehicle, which is valid by
    /// construction: the internal step in (0, [`MAX_STEP_S`]] (a step of 0 never ends), the
    /// default road friction in (0, [`MU_MAX`]], the initial SOC in [0, 1], and the powertrain
    /// terms held between samples ([`plant::PowertrainHold::check`]). A run built by
    /// [`PlantRun::new`] passes; a deserialized one must.
    pub fn validate(&self) -> Result<(), RunError> {
        if !(self.max_step_s > 0.0 && self.max_step_s <= MAX_STEP_S) {
            return Err(RunError::new(
                "max_step_s",
                format!("{} s is outside (0, {MAX_STEP_S}] s", self.max_step_s),
            ));
        }
        if !(self.default_mu > 0.0 && self.default_mu <= MU_MAX) {
            return Err(RunError::new(
                "default_mu",
                format!("{} is outside (0, {MU_MAX}]", self.default_mu),
            ));
        }
        if !(0.0..=1.0).contains(&self.soc_start) {
            return Err(RunError::new(
                "soc_start",
                format!("{} is outside [0, 1]", self.soc_start),
            ));
        }
        self.state
            .hold
            .check(&self.veh)
            .map_err(|e| RunError::new(format!("state.hold.{}", e.term), e.reason))
    }

    /// Number of internal steps a communication step `h_s` takes: the fewest of at most
    /// `max_step_s` each (equal steps; a multiple of the internal step gives exactly that step).
    pub fn substeps(&self, h_s: f64) -> usize {
        // a non-positive or non-finite step size falls back to the largest allowed one
        let dt = if self.max_step_s > 0.0 && self.max_step_s <= MAX_STEP_S {
            self.max_step_s
        } else {
            MAX_STEP_S
        };
        ((h_s / dt) - 1e-9).ceil().max(1.0) as usize
    }

    /// Advances by `h_s` with the command held.
    pub fn advance(&mut self, h_s: f64, command: &SplitCommand) {
        let n = self.substeps(h_s);
        let dt = h_s / n as f64;
        let t0 = self.state.motion.time_s;
        let mut reference = ReferenceCursor::new(&self.cycle, self.default_mu);
        for i in 0..n {
            // reference at the start of the internal step, from the exact time grid
            let t = t0 + dt * i as f64;
            let (v_ref, a_ref, mu) = reference.at(t);
            let input = PlantInput {
                tsr: command.tsr,
                tsf: command.tsf,
                regen_enabled: command.regen_enabled,
                torque_reduction: command.torque_reduction,
                reference_speed_m_per_s: v_ref,
                reference_accel_m_per_s2: a_ref,
                mu,
            };
            let record =
                plant::advance_in_place(&self.veh, &self.constants, &mut self.state, &input, dt);
            // only the last internal step's outputs are read
            if i + 1 == n {
                self.state.last = record.outputs(&self.veh, &self.state);
            }
        }
        self.state.motion.time_s = t0 + h_s;
    }

    /// The run's figures so far.
    pub fn summary(&self) -> RunSummary {
        let s = &self.state;
        let distance_km = s.motion.distance_m / 1000.0;
        let fuel_l = s.engine.fuel_mass_kg * self.veh.engine.litres_per_kg();
        RunSummary {
            distance_km,
            fuel_kg: s.engine.fuel_mass_kg,
            fuel_l_per_100km: if distance_km > 0.0 {
                fuel_l / (distance_km / 100.0)
            } else {
                0.0
            },
            soc_start: self.soc_start,
            soc_end: s.battery.soc,
            speed_rms_error_kmh: s.speed_rms_error_kmh(),
            mean_slip_pct: s.mean_slip_pct(),
            energy_balance_error_pct: plant::energy_balance_error_pct(&self.veh, s),
            engine_starts: s.engine.starts,
            battery_energy_change_j: self.veh.battery.stored_energy_j(s.battery.soc)
                - s.ledger.battery_stored_start_j,
            regen_energy_j: s.ledger.regen_j,
            braking_energy_j: s.ledger.braking_energy_j,
            friction_brake_energy_j: s.ledger.brake_loss_j,
            slip_power_loss_j: s.ledger.tyre_slip_loss_j,
            simulated_s: s.motion.time_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default vehicle on UDDS after `seconds`, with the motor assisting.
    fn run_on_udds(seconds: usize) -> PlantRun {
        let veh = Vehicle::default_vehicle();
        let init = PlantInit::from_vehicle(&veh, 0.55);
        let mut run = PlantRun::new(veh, Cycle::builtin("udds").unwrap(), 0.9, init);
        advance(&mut run, seconds);
        run
    }

    fn advance(run: &mut PlantRun, seconds: usize) {
        let command = SplitCommand {
            tsr: 0.7,
            tsf: run.veh.transfer_case.default_tsf,
            regen_enabled: true,
            torque_reduction: 0.0,
        };
        for _ in 0..seconds {
            run.advance(1.0, &command);
        }
    }

    #[test]
    fn a_run_read_back_from_its_serde_form_continues_bit_for_bit() {
        let mut run = run_on_udds(40);
        assert!(run.state.hold.valid && run.state.motion.speed_m_per_s > 1.0);
        let text = serde_json::to_string(&run).unwrap();
        let mut restored: PlantRun = serde_json::from_str(&text).unwrap();
        assert_eq!(restored.constants, run.constants);
        advance(&mut run, 20);
        advance(&mut restored, 20);
        assert_eq!(restored.state, run.state);
        assert_eq!(
            crate::VehicleParams::from(restored.veh.clone()),
            crate::VehicleParams::from(run.veh.clone())
        );
        assert_eq!(restored.cycle, run.cycle);
        assert_eq!(
            serde_json::to_string(&restored).unwrap(),
            serde_json::to_string(&run).unwrap()
        );
    }

    /// Every check of `validate` refuses a saved run with an error naming the field, both
    /// called directly and when the run is read back.
    #[test]
    fn a_saved_run_that_cannot_continue_is_refused_naming_the_field() {
        type Edit = fn(&mut PlantRun);
        let edits: [(Edit, &str); 9] = [
            (|r| r.max_step_s = 0.0, "max_step_s"),
            (|r| r.max_step_s = 2e-3, "max_step_s"),
            (|r| r.max_step_s = f64::NAN, "max_step_s"),
            (|r| r.default_mu = 0.0, "default_mu"),
            (|r| r.default_mu = 1.6, "default_mu"),
            (|r| r.soc_start = -0.1, "soc_start"),
            (|r| r.state.hold.elapsed_s = 1.0, "state.hold.elapsed_s"),
            (|r| r.state.hold.tsr = f64::INFINITY, "state.hold.tsr"),
            (
                |r| r.state.hold.motor_torque_nm = 1e6,
                "state.hold.motor_torque_nm",
            ),
        ];
        let intact = run_on_udds(5);
        assert_eq!(intact.validate(), Ok(()));
        let mut read_back = 0;
        for (edit, field) in edits {
            let mut run = intact.clone();
            edit(&mut run);
            let e = run.validate().unwrap_err();
            assert_eq!(e.field, field, "{e}");
            // JSON writes NaN and infinity as null, which reads back as no number at all.
            let text = serde_json::to_string(&PlantRunData::from(run)).unwrap();
            if let Ok(data) = serde_json::from_str::<PlantRunData>(&text) {
                let e = PlantRun::try_from(data.clone()).unwrap_err();
                assert_eq!(e.field, field, "{e}");
                let e = serde_json::from_str::<PlantRun>(&text)
                    .unwrap_err()
                    .to_string();
                assert!(e.contains(&format!("run field {field}:")), "{e}");
                read_back += 1;
            }
        }
        assert_eq!(read_back, 7);
    }

    #[test]
    fn a_saved_run_with_an_invalid_vehicle_is_refused_naming_the_field() {
        let mut run = run_on_udds(1);
        run.veh.final_drive.params.ratio = -1.0;
        let e = serde_json::from_str::<PlantRun>(&serde_json::to_string(&run).unwrap())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("parameter final_drive.ratio: must be > 0"),
            "{e}"
        );
    }

    /// The cursor of the internal steps gives exactly what `reference_at` gives, on a cycle
    /// with irregular times and a mu column, and on a built-in one, for times that walk
    /// forward in small and large strides, before the start and past the end.
    #[test]
    fn cursor_equals_the_lookup() {
        let irregular = Cycle::from_csv_str(
            "time_s,speed_mps,mu\n0,0,0.9\n0.7,1.5,0.8\n2,1.5,0.4\n2.05,3,0.4\n5,0,0.9\n",
            "test",
        )
        .unwrap();
        let ftp75 = Cycle::builtin("ftp75").unwrap();
        for cycle in [&irregular, &ftp75] {
            let check = |cursor: &mut ReferenceCursor, t: f64| {
                let (v, a, mu) = cursor.at(t);
                let (v0, a0, mu0) = reference_at(cycle, 0.9, t);
                assert_eq!(
                    (v.to_bits(), a.to_bits(), mu.to_bits()),
                    (v0.to_bits(), a0.to_bits(), mu0.to_bits()),
                    "t = {t}"
                );
            };
            let end = cycle.time_s[cycle.time_s.len() - 1];
            for stride in [1e-3, 0.013, 0.5, 3.7] {
                let mut cursor = ReferenceCursor::new(cycle, 0.9);
                let mut t = -0.01;
                while t < end + 1.0 {
                    check(&mut cursor, t);
                    t += stride;
                }
            }
            // exactly at every sample and just before it
            let mut cursor = ReferenceCursor::new(cycle, 0.9);
            for &sample in &cycle.time_s {
                check(&mut cursor, sample - 1e-9);
                check(&mut cursor, sample);
            }
        }
    }
}
