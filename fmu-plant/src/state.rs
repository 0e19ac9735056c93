//! The `HevPlant` model value and what it is made of: the parameters as set, the run in
//! progress on [`PlantRun`], and the view the Real getters of the variable table read. Below the
//! variable table ([`crate::variables`], whose accessors read these types) and the FMU's
//! functions ([`crate::model`]).

use std::borrow::Cow;
use std::cell::OnceCell;
use std::path::Path;

use fmi2_export::times_match;
use hev_physics::plant::{PlantInit, PlantOutputs};
use hev_physics::run::{PlantRun, RunSummary, SplitCommand};
use serde::{Deserialize, Serialize};

use crate::clock::TickClock;
use crate::setup::{self, Overrides};

/// Distance below which `fuel_consumption` reads 0: over the first metres the litres per
/// 100 km of a car that idled while standing are millions, which no plot or master wants.
pub const FUEL_CONSUMPTION_MIN_DISTANCE_M: f64 = 100.0;

/// Most internal steps one `fmi2DoStep` may take (at 1 ms: 10^5 s of simulated time, a few
/// minutes of computing), before or past the end of the drive cycle alike.
pub const MAX_INTERNAL_STEPS_PER_CALL: f64 = 1e8;

/// The FMU's parameters as set by the importer (start values until then).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Parameters {
    /// `cycle`.
    pub cycle: String,
    /// `vehicle_file`.
    pub vehicle_file: String,
    /// `mu`.
    pub mu: f64,
    /// `soc_init`.
    pub soc_init: f64,
    /// The vehicle overrides (0 = the vehicle file's value).
    pub overrides: Overrides,
}

/// A plant run in progress.
///
/// Its serde form is [`PlantRun`]'s: the vehicle's parameters (overrides already applied), the
/// cycle whole and the state, from which deserialization derives the `Vehicle` again and which
/// it validates ([`PlantRun::validate`]). So a restored state continues bit for bit like the
/// run it was saved from, without reading any file again, and does not depend on files that may
/// have changed since.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Sim {
    /// The run.
    pub run: PlantRun,
}

impl Sim {
    /// A run at rest built from the parameters and the initial inputs.
    pub(crate) fn build(
        params: &Parameters,
        inputs: &SplitCommand,
        resources: Option<&Path>,
    ) -> Result<(Self, setup::Resolved), String> {
        let resolved = setup::resolve(
            &params.cycle,
            &params.vehicle_file,
            &params.overrides,
            resources,
        )?;
        let mut init = PlantInit::from_vehicle(&resolved.vehicle, params.soc_init);
        // The transfer case starts where the controller commands it at initialization.
        init.split_front = inputs.tsf;
        let run = PlantRun::new(
            resolved.vehicle.clone(),
            resolved.cycle.clone(),
            params.mu,
            init,
        );
        Ok((Sim { run }, resolved))
    }

    /// Whether the run's time has reached the end of the drive cycle (within the glue's time
    /// tolerance, `times_match`). Derived from the run's time, which the FMU state holds, so
    /// a restored state answers as the run it was saved from.
    pub(crate) fn cycle_complete(&self) -> bool {
        let (time_s, end_s) = (self.run.state.motion.time_s, self.run.cycle.duration_s());
        time_s >= end_s || times_match(time_s, end_s)
    }
}

/// Where the model is in its life cycle, as far as it matters to the model (the glue keeps the
/// full FMI state machine).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Stage {
    /// Instantiated: parameters are only stored.
    Instantiated,
    /// In initialization mode: a provisional run answers the initial unknowns.
    Initializing,
    /// Initialized: the run is the plant.
    Running,
}

/// The `HevPlant` model value: parameters, inputs and the run. It is the FMU state.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HevPlant {
    /// The FMU's resources folder (UTF-8, checked at instantiation).
    pub(crate) resources: Option<String>,
    /// Parameters.
    pub(crate) params: Parameters,
    /// Inputs, held over each communication step.
    pub(crate) inputs: SplitCommand,
    /// Life-cycle stage.
    pub(crate) stage: Stage,
    /// Experiment start time: the drive cycle's t = 0.
    pub(crate) start_time_s: f64,
    /// Time since the cycle's start in internal steps (see [`TickClock`]).
    pub(crate) clock: TickClock,
    /// The run; `None` before initialization or while the parameters are not usable.
    pub(crate) sim: Option<Sim>,
}

impl HevPlant {
    pub(crate) fn resources(&self) -> Option<&Path> {
        self.resources.as_deref().map(Path::new)
    }

    /// In initialization mode the initial unknowns must already reflect the parameters: rebuild
    /// the provisional run after each change. A failure is kept quiet here (the parameters may be
    /// half set) and reported by `fmi2ExitInitializationMode`.
    pub(crate) fn refresh_provisional(&mut self) {
        if self.stage == Stage::Initializing {
            self.sim = Sim::build(&self.params, &self.inputs, self.resources())
                .ok()
                .map(|(sim, _)| sim);
        }
    }

    /// The plant's last signals; at rest with the initial SOC when there is no run.
    pub(crate) fn outputs(&self) -> Cow<'_, PlantOutputs> {
        match &self.sim {
            Some(sim) => Cow::Borrowed(&sim.run.state.last),
            None => Cow::Owned(PlantOutputs {
                soc: self.params.soc_init,
                rrsr: 0.5,
                split_front: self.inputs.tsf,
                ..PlantOutputs::default()
            }),
        }
    }
}

/// What the Real getters of the table read: the plant, its last signals and the running figures,
/// shared by the value references of one `fmi2GetReal` call.
pub(crate) struct RealView<'a> {
    pub(crate) plant: &'a HevPlant,
    pub(crate) o: &'a PlantOutputs,
    /// Computed when the first running figure is asked for.
    pub(crate) summary: &'a OnceCell<Option<RunSummary>>,
}

impl RealView<'_> {
    pub(crate) fn sim(&self) -> Option<&Sim> {
        self.plant.sim.as_ref()
    }

    /// A figure of the run's summary (0 before there is a run).
    pub(crate) fn figure(&self, f: fn(&RunSummary) -> f64) -> f64 {
        self.summary
            .get_or_init(|| self.sim().map(|s| s.run.summary()))
            .as_ref()
            .map_or(0.0, f)
    }
}
