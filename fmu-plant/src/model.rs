//! The FMU's functions on [`HevPlant`] (the [`FmuModel`] the glue exports): the start values
//! from the variable table, the life cycle, the step, and the get/set of the variables declared
//! in [`crate::variables`].

use std::cell::OnceCell;

use fmi2_export::{
    BaseType, Context, FmuError, FmuModel, InstantiateContext, ModelInfo, StepOutcome,
};

use hev_physics::run::SplitCommand;

use crate::clock::TickClock;
use crate::overrides::{self, VEHICLE_OVERRIDES};
use crate::setup::Overrides;
use crate::state::{HevPlant, MAX_INTERNAL_STEPS_PER_CALL, Parameters, RealView, Sim, Stage};
use crate::variables::vr::{real, string};
use crate::variables::{INFO, LOG_PLANT, TSF_START, access};

impl Parameters {
    /// The start values of the table.
    fn start() -> Self {
        Parameters {
            cycle: start_string(string::cycle).to_owned(),
            vehicle_file: start_string(string::vehicle_file).to_owned(),
            mu: start_real(real::mu),
            soc_init: start_real(real::soc_init),
            overrides: Overrides {
                values_si: VEHICLE_OVERRIDES.each_ref().map(|o| {
                    let variable = INFO.variable_by_name(o.name);
                    variable.map_or(0.0, |v| start_real(v.value_reference))
                }),
            },
        }
    }
}

/// Index of the vehicle override with this Real value reference.
fn override_index(vr: u32) -> Option<usize> {
    let variable = INFO.variable(BaseType::Real, vr)?;
    overrides::index_of(variable.name)
}

/// The log line of the step that completes the drive cycle: from then on the plant holds the
/// cycle's last sample.
fn cycle_complete_message(sim: &Sim, start_time_s: f64) -> String {
    let cycle = &sim.run.cycle;
    let end_s = cycle.duration_s();
    let mu = cycle
        .mu
        .as_ref()
        .and_then(|mu| mu.last())
        .map_or(String::new(), |mu| format!(", mu {mu}"));
    format!(
        "end of the drive cycle '{}': complete at {end_s} s (simulation time {} s); the plant \
         now holds its last sample (reference speed {} m/s{mu}) and steps on",
        cycle.name,
        start_time_s + end_s,
        cycle.speed_mps.last().copied().unwrap_or(0.0),
    )
}

/// Start value of a Real variable of the table (0 when it has none).
fn start_real(value_reference: u32) -> f64 {
    match INFO
        .variable(BaseType::Real, value_reference)
        .and_then(|v| v.start())
    {
        Some(fmi2_export::StartValue::Real(x)) => x,
        _ => 0.0,
    }
}

/// Start value of a String variable of the table ("" when it has none).
fn start_string(value_reference: u32) -> &'static str {
    match INFO
        .variable(BaseType::String, value_reference)
        .and_then(|v| v.start())
    {
        Some(fmi2_export::StartValue::String(s)) => s,
        _ => "",
    }
}

impl HevPlant {
    /// `fmi2DoStep` from the importer's communication point `t` over `h`, without the logging:
    /// gives the log line of the step that completes the drive cycle (and no other).
    pub(crate) fn step(&mut self, t: f64, h: f64) -> Result<Option<String>, FmuError> {
        let sim = self
            .sim
            .as_mut()
            .ok_or_else(|| FmuError::error("the plant was not initialized"))?;
        // The host waits for the step: refuse one whose simulated span would take it hours;
        // FMI 2.0 co-simulation cannot cancel a synchronous step.
        let internal_steps = (h / sim.run.max_step_s).ceil();
        if internal_steps > MAX_INTERNAL_STEPS_PER_CALL {
            return Err(FmuError::error(format!(
                "a communication step of {h} s needs {internal_steps:e} internal steps of {} s; \
                 split it into steps of at most {} s",
                sim.run.max_step_s,
                MAX_INTERNAL_STEPS_PER_CALL * sim.run.max_step_s
            )));
        }
        // On the tick grid whatever way the importer adds up its time (see `TickClock`).
        let t_plant = self
            .clock
            .step_start_s(t - self.start_time_s, sim.run.max_step_s);
        sim.run.state.motion.time_s = t_plant;
        let was_complete = sim.cycle_complete();
        // Past the end the reference is the cycle's last sample (`reference_at` clamps), so a
        // step there is an ordinary one: importers that step past the end keep their run.
        sim.run.advance(h, &self.inputs);
        self.clock.advance(h, sim.run.max_step_s);
        Ok((!was_complete && sim.cycle_complete())
            .then(|| cycle_complete_message(sim, self.start_time_s)))
    }
}

impl FmuModel for HevPlant {
    fn model_info() -> &'static ModelInfo {
        &INFO
    }

    fn instantiate(ctx: &InstantiateContext<'_>) -> Result<Self, FmuError> {
        let resources = match ctx.resource_dir() {
            Some(dir) => Some(
                dir.to_str()
                    .ok_or_else(|| {
                        FmuError::error(format!(
                            "the resource folder {} is not valid UTF-8",
                            dir.display()
                        ))
                    })?
                    .to_owned(),
            ),
            None => None,
        };
        // Displayed, not debug-formatted: a Windows path keeps its single backslashes.
        let shown = resources.as_deref().unwrap_or("(none given)");
        ctx.log(LOG_PLANT, &format!("resources at {shown}"));
        Ok(HevPlant {
            resources,
            params: Parameters::start(),
            inputs: SplitCommand {
                tsr: start_real(real::tsr),
                tsf: TSF_START,
                regen_enabled: true,
                torque_reduction: start_real(real::torque_reduction),
            },
            stage: Stage::Instantiated,
            start_time_s: 0.0,
            clock: TickClock::at_start(),
            sim: None,
        })
    }

    fn setup_experiment(
        &mut self,
        ctx: &Context<'_>,
        start_time: f64,
        _stop_time: Option<f64>,
        _tolerance: Option<f64>,
    ) -> Result<(), FmuError> {
        // Honoured as where the cycle starts on the importer's time axis (docs/fmu-interface.md).
        if start_time != 0.0 {
            ctx.log(
                LOG_PLANT,
                &format!(
                    "startTime = {start_time} s: the drive cycle's t = 0 is at simulation time \
                     {start_time} s (the cycle is not entered part-way)"
                ),
            );
        }
        self.start_time_s = start_time;
        Ok(())
    }

    fn enter_initialization_mode(&mut self, _ctx: &Context<'_>) -> Result<(), FmuError> {
        self.stage = Stage::Initializing;
        self.refresh_provisional();
        Ok(())
    }

    fn exit_initialization_mode(&mut self, ctx: &Context<'_>) -> Result<(), FmuError> {
        // Always from the parameters as they are now: the one authoritative read of the files.
        let (sim, resolved) = Sim::build(&self.params, &self.inputs, self.resources())
            .map_err(|e| FmuError::error(format!("cannot initialize: {e}")))?;
        ctx.log(
            LOG_PLANT,
            &format!(
                "cycle '{}' from {} ({} s, {} samples{}); vehicle '{}' from {}, test mass {} kg",
                resolved.cycle.name,
                resolved.cycle_source,
                resolved.cycle.duration_s(),
                resolved.cycle.time_s.len(),
                if resolved.cycle.mu.is_some() {
                    ", with mu"
                } else {
                    ""
                },
                resolved.vehicle.name,
                resolved.vehicle_source,
                resolved.vehicle.chassis.mass_kg
            ),
        );
        self.sim = Some(sim);
        self.clock = TickClock::at_start();
        self.stage = Stage::Running;
        Ok(())
    }

    fn do_step(&mut self, ctx: &Context<'_>, t: f64, h: f64) -> Result<StepOutcome, FmuError> {
        if let Some(line) = self.step(t, h)? {
            ctx.log(LOG_PLANT, &line);
        }
        Ok(StepOutcome::Complete)
    }

    fn get_real(&self, vr: u32) -> Result<f64, FmuError> {
        self.with_real_reader(|read| read(vr))
    }

    fn with_real_reader<R>(
        &self,
        read_all: impl FnOnce(&mut dyn FnMut(u32) -> Result<f64, FmuError>) -> R,
    ) -> R {
        let o = self.outputs();
        let summary = OnceCell::new();
        let view = RealView {
            plant: self,
            o: &o,
            summary: &summary,
        };
        read_all(&mut |vr| match access::get_real(&view, vr) {
            Some(value) => Ok(value),
            None => match override_index(vr) {
                Some(i) => Ok(self.params.overrides.values_si[i]),
                None => Err(FmuError::unknown_value_reference("Real", vr)),
            },
        })
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), FmuError> {
        // (the glue has checked the value against the variable)
        match access::set_real(self, vr, value) {
            Some(result) => result?,
            None => match override_index(vr) {
                Some(i) => self.params.overrides.values_si[i] = value,
                None => return Err(FmuError::unknown_value_reference("Real", vr)),
            },
        }
        self.refresh_provisional();
        Ok(())
    }

    fmi2_export::fmu_access_methods!(access: get_integer, get_boolean, get_string);

    fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), FmuError> {
        access::set_boolean(self, vr, value)
            .ok_or_else(|| FmuError::unknown_value_reference("Boolean", vr))??;
        self.refresh_provisional();
        Ok(())
    }

    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), FmuError> {
        access::set_string(self, vr, value)
            .ok_or_else(|| FmuError::unknown_value_reference("String", vr))??;
        self.refresh_provisional();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::vr;
    use fmi2_export::{GlueState, Snapshot, deserialize_snapshot, serialize_snapshot};
    use hev_physics::cycle::Cycle;
    use hev_physics::plant::PlantInit;
    use hev_physics::run::PlantRun;
    use hev_physics::vehicle::Vehicle;

    fn plant_on_udds() -> HevPlant {
        plant_on(Cycle::builtin("udds").expect("built-in udds"))
    }

    fn plant_on(cycle: Cycle) -> HevPlant {
        let veh = Vehicle::default_vehicle();
        let init = PlantInit::from_vehicle(&veh, 0.55);
        HevPlant {
            resources: Some("/nowhere".to_owned()),
            params: Parameters::start(),
            inputs: SplitCommand {
                tsr: 0.7,
                tsf: TSF_START,
                regen_enabled: true,
                torque_reduction: 0.0,
            },
            stage: Stage::Running,
            start_time_s: 0.0,
            clock: TickClock::at_start(),
            sim: Some(Sim {
                run: PlantRun::new(veh, cycle, 0.9, init),
            }),
        }
    }

    fn advance(p: &mut HevPlant, seconds: usize) {
        let inputs = p.inputs;
        let run = &mut p.sim.as_mut().expect("running").run;
        for _ in 0..seconds {
            run.advance(1.0, &inputs);
        }
    }

    #[test]
    fn the_serialized_state_rebuilds_the_vehicle_and_continues_bit_for_bit() {
        let mut plant = plant_on_udds();
        advance(&mut plant, 40);
        let snapshot = Snapshot {
            glue: GlueState::instantiated(),
            model: plant.clone(),
        };
        let blob = serialize_snapshot(&snapshot, &INFO.guid()).expect("serialize");
        let mut restored: HevPlant = deserialize_snapshot(&blob, &INFO.guid())
            .expect("deserialize")
            .model;
        advance(&mut plant, 20);
        advance(&mut restored, 20);
        let (a, b) = (
            &plant.sim.as_ref().expect("sim").run,
            &restored.sim.as_ref().expect("sim").run,
        );
        assert!(
            a.state.motion.speed_m_per_s > 1.0,
            "the comparison covers driving"
        );
        assert_eq!(a.state, b.state);
        assert_eq!(
            hev_physics::VehicleParams::from(a.veh.clone()),
            hev_physics::VehicleParams::from(b.veh.clone())
        );
        assert_eq!(
            a.veh.chassis.mass_kg.to_bits(),
            b.veh.chassis.mass_kg.to_bits()
        );
        assert_eq!(a.cycle, b.cycle);
        assert_eq!(plant.params, restored.params);
    }

    /// A 4-s cycle with a mu column that ends moving (2 m/s, mu 0.3), so that holding its last
    /// sample shows in speed and friction; `extended` is the same cycle with that sample repeated
    /// at 10 s, what the plant should drive past the end.
    const SHORT_CYCLE: &str = "time_s,speed_mps,mu\n0,0,0.9\n2,3,0.6\n4,2,0.3\n";
    const EXTENDED_CYCLE: &str = "time_s,speed_mps,mu\n0,0,0.9\n2,3,0.6\n4,2,0.3\n10,2,0.3\n";

    fn plant_on_csv(text: &str) -> HevPlant {
        plant_on(Cycle::from_csv_str(text, "short.csv").expect("cycle"))
    }

    fn cycle_complete(p: &HevPlant) -> bool {
        p.get_boolean(vr::boolean::cycle_complete)
            .expect("cycle_complete")
    }

    fn run_state(p: &HevPlant) -> &hev_physics::plant::PlantState {
        &p.sim.as_ref().expect("running").run.state
    }

    /// Steps of `h_s` from `from` to `to` (indices k, at t = k h), with the log lines they gave.
    fn steps(p: &mut HevPlant, h_s: f64, from: usize, to: usize) -> Vec<(usize, String)> {
        (from..to)
            .filter_map(|k| {
                let line = p.step(k as f64 * h_s, h_s).expect("every step completes");
                line.map(|l| (k, l))
            })
            .collect()
    }

    #[test]
    fn past_the_end_the_plant_holds_the_last_sample_and_says_so_once() {
        let mut past = plant_on_csv(SHORT_CYCLE);
        let mut extended = plant_on_csv(EXTENDED_CYCLE);
        // 0.3 s steps: the one from 3.9 s (k = 13) to 4.2 s reaches the end part-way.
        let h = 0.3;
        let mut lines = Vec::new();
        for k in 0..30 {
            lines.extend(steps(&mut past, h, k, k + 1));
            assert!(steps(&mut extended, h, k, k + 1).is_empty());
            assert_eq!(
                cycle_complete(&past),
                k >= 13,
                "after the step from k = {k}"
            );
            // what the plant drives past the end is the cycle extended by its last sample
            assert_eq!(run_state(&past), run_state(&extended), "k = {k}");
        }
        assert!(!cycle_complete(&extended));
        assert_eq!(past.get_real(real::reference_speed).expect("vr"), 2.0);
        assert_eq!(lines.len(), 1, "{lines:?}");
        let (k, line) = &lines[0];
        assert_eq!(*k, 13);
        for fragment in [
            "end of the drive cycle 'short'",
            "complete at 4 s",
            "holds its last sample (reference speed 2 m/s, mu 0.3)",
        ] {
            assert!(line.contains(fragment), "{line}");
        }
        // The running figures go on: the car kept driving at 2 m/s, and the books close.
        let summary = past.sim.as_ref().expect("running").run.summary();
        assert!((summary.simulated_s - 9.0).abs() < 1e-9, "{summary:?}");
        assert!(summary.distance_km > 0.009, "{summary:?}");
        assert!(summary.energy_balance_error_pct.abs() < 1e-9, "{summary:?}");
        // The guard on the internal steps holds past the end as before it, on the whole step.
        let e = past.step(9.0, 2e5).unwrap_err();
        assert!(format!("{e:?}").contains("2e8 internal steps"), "{e:?}");
    }

    fn snapshot_round_trip(p: &HevPlant) -> HevPlant {
        let snapshot = Snapshot {
            glue: GlueState::instantiated(),
            model: p.clone(),
        };
        let blob = serialize_snapshot(&snapshot, &INFO.guid()).expect("serialize");
        deserialize_snapshot(&blob, &INFO.guid())
            .expect("deserialize")
            .model
    }

    #[test]
    fn a_state_saved_before_or_past_the_end_continues_exactly() {
        let h = 0.5;
        let mut plant = plant_on_csv(SHORT_CYCLE);
        assert!(steps(&mut plant, h, 0, 6).is_empty());
        let before_end = snapshot_round_trip(&plant);
        let lines = steps(&mut plant, h, 6, 12);
        assert_eq!(lines.iter().map(|l| l.0).collect::<Vec<_>>(), [7]);
        let past_end = snapshot_round_trip(&plant);
        assert!(cycle_complete(&past_end));
        assert!(steps(&mut plant, h, 12, 20).is_empty());
        // Restored before the end: the same steps, the same single log line at the same step.
        let mut again = before_end;
        assert!(!cycle_complete(&again));
        assert_eq!(steps(&mut again, h, 6, 12), lines);
        assert!(steps(&mut again, h, 12, 20).is_empty());
        assert_eq!(run_state(&again), run_state(&plant));
        // Restored past the end: complete, silent, and stepping on bit for bit.
        let mut again = past_end;
        assert!(steps(&mut again, h, 12, 20).is_empty());
        assert!(cycle_complete(&again));
        assert_eq!(run_state(&again), run_state(&plant));
        assert_eq!(again.clock, plant.clock);
    }

    /// The serialized state of the plant after 5 s on UDDS, with `edit` made to its run first.
    fn blob_with(edit: impl FnOnce(&mut PlantRun)) -> Vec<u8> {
        let mut plant = plant_on_udds();
        advance(&mut plant, 5);
        let run = &mut plant.sim.as_mut().expect("running").run;
        assert!(run.state.hold.valid, "the run has sampled its powertrain");
        edit(run);
        let snapshot = Snapshot {
            glue: GlueState::instantiated(),
            model: plant,
        };
        serialize_snapshot(&snapshot, &INFO.guid()).expect("serialize")
    }

    // postcard reports custom deserialization errors without their text, so only the refusal
    // itself can be checked here; hev_physics::run's tests check the message names the field.
    fn assert_refused(blob: &[u8]) {
        let e = deserialize_snapshot::<HevPlant>(blob, &INFO.guid()).unwrap_err();
        assert!(e.contains("cannot be decoded"), "{e}");
    }

    #[test]
    fn a_state_with_broken_held_powertrain_terms_is_refused() {
        assert!(deserialize_snapshot::<HevPlant>(&blob_with(|_| {}), &INFO.guid()).is_ok());
        for edit in [
            (|h| h.engine_torque_nm = f64::NAN) as fn(&mut hev_physics::plant::PowertrainHold),
            |h| h.fuel_rate_g_per_s = -1.0,
            |h| h.discharge_resistance_ohm = 0.0,
            |h| h.elapsed_s = f64::INFINITY,
            |h| h.elapsed_s = 1e300,
            |h| h.motor_torque_nm = 1e6,
        ] {
            assert_refused(&blob_with(|run| edit(&mut run.state.hold)));
        }
    }

    #[test]
    fn a_state_with_an_internal_step_friction_or_soc_out_of_range_is_refused() {
        for edit in [
            (|r| r.max_step_s = 0.0) as fn(&mut PlantRun),
            |r| r.max_step_s = -1e-3,
            |r| r.max_step_s = 1.5e-3,
            |r| r.default_mu = 0.0,
            |r| r.default_mu = f64::NAN,
            |r| r.default_mu = 1.6,
            |r| r.soc_start = -1e-9,
            |r| r.soc_start = 1.5,
        ] {
            assert_refused(&blob_with(edit));
        }
    }

    #[test]
    fn a_state_with_an_invalid_vehicle_is_refused() {
        assert_refused(&blob_with(|run| run.veh.final_drive.params.ratio = -1.0));
        assert_refused(&blob_with(|run| run.veh.format_version = 2));
    }
}
