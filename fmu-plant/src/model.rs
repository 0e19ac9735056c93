//! The FMU's functions on [`HevPlant`] (the [`FmuModel`] the glue exports): the start values
//! from the variable table, the life cycle, the step, and the get/set of the variables declared
//! in [`crate::variables`].

use std::cell::OnceCell;

use fmi2_export::{
    BaseType, Context, FmuError, FmuModel, InstantiateContext, ModelInfo, StepOutcome, times_match,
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
        ctx.log(LOG_PLANT, &format!("resources at {resources:?}"));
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
        let sim = self
            .sim
            .as_mut()
            .ok_or_else(|| FmuError::error("the plant was not initialized"))?;
        let run = &mut sim.run;
        // On the tick grid whatever way the importer adds up its time (see `TickClock`).
        let t_plant = self
            .clock
            .step_start_s(t - self.start_time_s, run.max_step_s);
        let end = run.cycle.duration_s();
        let within_cycle = t_plant + h <= end || times_match(t_plant + h, end);
        // The host waits for the step: refuse one whose simulated span (up to the end of the
        // cycle) would take it hours; FMI 2.0 co-simulation cannot cancel a synchronous step.
        let span_s = if within_cycle {
            h
        } else {
            (end - t_plant).max(0.0)
        };
        let internal_steps = (span_s / run.max_step_s).ceil();
        if internal_steps > MAX_INTERNAL_STEPS_PER_CALL {
            return Err(FmuError::error(format!(
                "a communication step of {h} s needs {internal_steps:e} internal steps of {} s; \
                 split it into steps of at most {} s",
                run.max_step_s,
                MAX_INTERNAL_STEPS_PER_CALL * run.max_step_s
            )));
        }
        run.state.motion.time_s = t_plant;
        if within_cycle {
            run.advance(h, &self.inputs);
            self.clock.advance(h, run.max_step_s);
            return Ok(StepOutcome::Complete);
        }
        // The step reaches past the end of the drive cycle: drive to its end and ask to stop.
        let remaining = end - t_plant;
        if remaining > 0.0 && !times_match(t_plant, end) {
            run.advance(remaining, &self.inputs);
        }
        let reached = self.start_time_s + t_plant.max(end);
        let reason = format!(
            "end of the drive cycle '{}' at {end} s (simulation time {reached} s)",
            run.cycle.name
        );
        ctx.log(LOG_PLANT, &reason);
        Ok(StepOutcome::terminate_at(reached, reason))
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
    use fmi2_export::{GlueState, Snapshot, deserialize_snapshot, serialize_snapshot};
    use hev_physics::cycle::Cycle;
    use hev_physics::plant::PlantInit;
    use hev_physics::run::PlantRun;
    use hev_physics::vehicle::Vehicle;

    fn plant_on_udds() -> HevPlant {
        let veh = Vehicle::default_vehicle();
        let init = PlantInit::from_vehicle(&veh, 0.55);
        let cycle = Cycle::builtin("udds").expect("built-in udds");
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
