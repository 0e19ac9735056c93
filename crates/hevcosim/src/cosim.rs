//! The coupled run of HevPlant.fmu and HevController.fmu: the coupling, the recorded table and
//! the summary of `scripts/cosim.py` (`scripts/hevtools/cosim.py`), natively.
//!
//! Gauss-Seidel at every communication point t (step h)::
//!
//! ```text
//! plant outputs at t -> controller inputs -> controller doStep(t, h)
//! -> controller outputs -> plant inputs (held over [t, t + h]) -> plant doStep(t, h)
//! ```
//!
//! The loop allocates nothing: value references are looked up once, the get/set calls are
//! batched per FMU and type into buffers made before the loop, the rows of the table go into
//! buffers reserved for the whole run, and the summary's figures are accumulated on the fly
//! (compensated sums) instead of keeping every sample.
//!
//! The run in steps: `run` checks the options and the start values, opens and initializes both
//! FMUs; `Signals` holds the value references and buffers by name (no index into a buffer is a
//! bare number), `Horizon` the communication points; `CoupledRun::simulate` is the loop, one
//! `CoupledRun::communication_step` per point, then the final point; `CoupledRun::summarize`
//! makes the summary. The constants come from `data/cosim/constants.json` (crate::constants).

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::Error;
use crate::constants::{CONSTANTS, CONSTANTS_PATH, STRATEGIES};
use crate::coupling::Coupling;
use crate::fmu::{CallError, Causality, Fmu, Kind, Status};
use crate::json::Ordered;
use crate::table::{Column, Table};
use crate::values::{self, Value, Values, quoted};

/// What to simulate (hevtools/cosim.py's `RunConfig`).
#[derive(Clone, Debug)]
pub struct RunConfig {
    pub plant: PathBuf,
    pub controller: PathBuf,
    pub cycle: Option<String>,
    pub strategy: Option<String>,
    pub mu: Option<f64>,
    pub soc_init: Option<f64>,
    pub step: f64,
    pub output_interval: f64,
    pub stop_time: Option<f64>,
    pub start_time: f64,
    /// NAME (or plant.NAME / controller.NAME) and its text, applied after the dedicated fields.
    pub start_values: Vec<(String, String)>,
    pub soc_correction_kg_per_j: f64,
    /// Keep the table of `result.csv` (false: the summary only, for sweeps).
    pub record: bool,
    /// Fault injection for tests of the error path: from this time on the plant is handed a
    /// communication point 0.5 s off, which it rejects with fmi2Error.
    pub skew_plant_time_from: Option<f64>,
}

impl RunConfig {
    /// The defaults of hevtools/cosim.py's `RunConfig` with the given FMUs.
    pub fn new(plant: impl Into<PathBuf>, controller: impl Into<PathBuf>) -> RunConfig {
        RunConfig {
            plant: plant.into(),
            controller: controller.into(),
            cycle: None,
            strategy: None,
            mu: None,
            soc_init: None,
            step: 0.01,
            output_interval: 0.1,
            stop_time: None,
            start_time: 0.0,
            start_values: Vec::new(),
            soc_correction_kg_per_j: CONSTANTS.soc_correction_kg_per_j,
            record: true,
            skew_plant_time_from: None,
        }
    }
}

/// A finished run.
#[derive(Debug)]
pub struct RunResult {
    /// summary.json.
    pub summary: Summary,
    /// result.csv (empty when the run did not record).
    pub table: Table,
    /// Notices for the user (e.g. the plant ended the run early).
    pub notes: Vec<String>,
}

/// Number of communication steps from start to stop (the last one may be shorter).
pub fn steps(start: f64, stop: f64, step: f64) -> usize {
    let n = (stop - start) / step;
    let rounded = n.round_ties_even();
    if (n - rounded).abs() <= 1e-9 * n.max(1.0) {
        rounded as usize
    } else {
        n.ceil() as usize
    }
}

/// A short name of a plant `cycle` value: the name itself, or a CSV path's stem.
pub fn cycle_name(cycle: &str) -> String {
    if cycle.contains('/') || cycle.to_lowercase().ends_with(".csv") {
        Path::new(cycle)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| cycle.to_owned())
    } else {
        cycle.to_owned()
    }
}

/// A cycle from the command line: a built-in name as is; a path made absolute (it must exist).
pub fn resolve_cycle(cycle: &str) -> Result<String, Error> {
    if !cycle.contains('/') && !cycle.to_lowercase().ends_with(".csv") {
        return Ok(cycle.to_owned());
    }
    let expanded = match (cycle.strip_prefix("~/"), std::env::var_os("HOME")) {
        (Some(rest), Some(home)) => Path::new(&home).join(rest),
        _ => PathBuf::from(cycle),
    };
    if !expanded.is_file() {
        return Err(Error::Usage(format!(
            "cycle file {} does not exist",
            quoted(cycle)
        )));
    }
    let absolute = std::fs::canonicalize(&expanded)
        .map_err(|e| Error::Usage(format!("cycle file {}: {e}", quoted(cycle))))?;
    Ok(absolute.to_string_lossy().into_owned())
}

/// summary.json: the figures of a run (hevtools/cosim.py's `summarize`), keys in this order.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Summary {
    pub cycle: String,
    pub cycle_value: String,
    pub strategy: String,
    pub strategy_code: i64,
    pub start_time_s: f64,
    pub stop_time_s: f64,
    pub step_s: f64,
    pub n_steps: usize,
    pub distance_km: f64,
    pub fuel_kg: f64,
    pub fuel_kg_corrected: f64,
    pub fuel_l_per_100km: f64,
    pub fuel_l_per_100km_raw: f64,
    pub fuel_l_per_100km_raw_plant: f64,
    /// The plant's fuel density (its `fuel_density`), kg/l: the litres above are fuel mass over it.
    pub fuel_density_kg_per_l: f64,
    pub soc_correction_kg_per_j: f64,
    pub battery_energy_change_j: f64,
    pub regen_energy_j: f64,
    pub braking_energy_j: f64,
    pub mean_slip_pct: f64,
    pub mean_slip_pct_plant: f64,
    pub max_slip_pct: f64,
    pub mean_rrsr_slip_pct: f64,
    pub slip_power_loss_j: f64,
    pub regulated_slip: String,
    pub regulated_slip_pct: f64,
    pub soc_start: f64,
    pub soc_end: f64,
    pub soc_min: f64,
    pub soc_max: f64,
    pub speed_rms_error_kmh: f64,
    pub speed_rms_error_kmh_plant: f64,
    pub max_speed_error_kmh: f64,
    pub energy_balance_error_pct: f64,
    pub engine_starts: i64,
    pub controller_mode_time_s: Ordered<f64>,
    pub em_mode_time_s: Ordered<f64>,
    pub torque_reduction_time_s: f64,
    pub coolant_temperature_end_k: f64,
    pub battery_temperature_end_k: f64,
    pub mu: Option<f64>,
    pub soc_init: Option<f64>,
    pub cycle_duration_s: f64,
    pub vehicle_mass_kg: f64,
    pub tables_provenance: String,
    pub rule_active_s: Ordered<f64>,
    /// `plant.NAME` / `controller.NAME`: the start values given to each FMU.
    pub start_values: Ordered<Value>,
    pub loop_wall_s: f64,
    pub wall_s: f64,
    pub realtime_factor: f64,
}

/// Neumaier's compensated sum.
#[derive(Clone, Copy, Debug, Default)]
struct Sum {
    sum: f64,
    compensation: f64,
}

impl Sum {
    #[inline]
    fn add(&mut self, x: f64) {
        let t = self.sum + x;
        if self.sum.abs() >= x.abs() {
            self.compensation += (self.sum - t) + x;
        } else {
            self.compensation += (x - t) + self.sum;
        }
        self.sum = t;
    }

    fn value(&self) -> f64 {
        self.sum + self.compensation
    }
}

/// The summary's figures, accumulated over the communication points (hevtools/cosim.py's
/// `summarize` on the per-step samples).
#[derive(Debug)]
struct Stats {
    slip_moving: Sum,
    /// |RRSR - 0.5| (thesis eq. 2.16) over the same points as `slip_moving`.
    rrsr_slip_moving: Sum,
    n_moving: usize,
    slip_max: f64,
    error2: Sum,
    n_points: usize,
    error_abs_max: f64,
    soc_min: f64,
    soc_max: f64,
    /// Time in each of the controller's modes, by code.
    mode_time: Vec<Sum>,
    /// Time in each of the energy manager's modes, by code.
    em_time: Vec<Sum>,
    torque_reduction_time: Sum,
}

/// The controller's commands held over one step, as the statistics count them.
#[derive(Clone, Copy, Debug)]
struct Commands {
    mode: i32,
    em_mode: i32,
    torque_reduction: f64,
}

impl Stats {
    fn new() -> Stats {
        Stats {
            slip_moving: Sum::default(),
            rrsr_slip_moving: Sum::default(),
            n_moving: 0,
            slip_max: f64::NEG_INFINITY,
            error2: Sum::default(),
            n_points: 0,
            error_abs_max: f64::NEG_INFINITY,
            soc_min: f64::INFINITY,
            soc_max: f64::NEG_INFINITY,
            mode_time: vec![Sum::default(); CONSTANTS.controller_modes.len()],
            em_time: vec![Sum::default(); CONSTANTS.em_modes.len()],
            torque_reduction_time: Sum::default(),
        }
    }

    /// The plant at a point t_k, k >= 1 (`at` says where the sampled outputs are in `p`).
    #[inline]
    fn plant_point(&mut self, p: &[f64], at: &SampledAt) {
        let v = p[at.vehicle_speed];
        let slip = 0.5 * (p[at.slip_front].abs() + p[at.slip_rear].abs());
        if v > CONSTANTS.slip_speed_min_m_per_s {
            self.slip_moving.add(slip);
            self.rrsr_slip_moving
                .add(hev_physics::driveline::wheel_slip_from_rrsr(p[at.rrsr]).abs());
            self.n_moving += 1;
        }
        self.slip_max = self.slip_max.max(slip);
        let error = p[at.reference_speed] - v;
        self.error2.add(error * error);
        self.error_abs_max = self.error_abs_max.max(error.abs());
        self.n_points += 1;
    }

    #[inline]
    fn soc(&mut self, soc: f64) {
        self.soc_min = self.soc_min.min(soc);
        self.soc_max = self.soc_max.max(soc);
    }

    /// The commands held over [t_k, t_k+1] (k < N).
    #[inline]
    fn commands(&mut self, duration: f64, commands: Commands) {
        if let Some(s) = usize::try_from(commands.mode)
            .ok()
            .and_then(|m| self.mode_time.get_mut(m))
        {
            s.add(duration);
        }
        if let Some(s) = usize::try_from(commands.em_mode)
            .ok()
            .and_then(|m| self.em_time.get_mut(m))
        {
            s.add(duration);
        }
        if commands.torque_reduction > 0.0 {
            self.torque_reduction_time.add(duration);
        }
    }

    /// Mean tyre slip (SPEC 9) over the moving points, fraction.
    fn mean_slip(&self) -> f64 {
        mean(self.slip_moving, self.n_moving)
    }

    /// Mean |RRSR - 0.5| over the moving points, fraction.
    fn mean_rrsr_slip(&self) -> f64 {
        mean(self.rrsr_slip_moving, self.n_moving)
    }

    /// RMS of reference_speed - vehicle_speed, m/s.
    fn speed_rms_error(&self) -> f64 {
        mean(self.error2, self.n_points).sqrt()
    }

    /// `extreme` where there was a point, else 0.
    fn if_sampled(&self, extreme: f64) -> f64 {
        if self.n_points > 0 { extreme } else { 0.0 }
    }
}

/// The mean of `n` values summed in `sum`; 0 without any.
fn mean(sum: Sum, n: usize) -> f64 {
    if n > 0 { sum.value() / n as f64 } else { 0.0 }
}

/// Where the sampled plant outputs are in the plant's Real buffer.
#[derive(Debug)]
struct SampledAt {
    vehicle_speed: usize,
    slip_front: usize,
    slip_rear: usize,
    reference_speed: usize,
    rrsr: usize,
    soc: usize,
}

/// Where the commands the statistics count are in the controller's buffers.
#[derive(Debug)]
struct CommandsAt {
    /// In the Integer buffer.
    mode: usize,
    /// In the Integer buffer.
    em_mode: usize,
    /// In the Real buffer.
    torque_reduction: usize,
}

/// Named variables of one FMU read or written together: their value references and a buffer.
#[derive(Debug)]
struct Batch<T> {
    names: Vec<String>,
    vrs: Vec<u32>,
    values: Vec<T>,
}

impl<T: Copy + Default> Batch<T> {
    fn new(fmu: &Fmu, names: Vec<String>) -> Result<Batch<T>, Error> {
        let vrs = names.iter().map(|n| fmu.vr(n)).collect::<Result<_, _>>()?;
        Ok(Batch {
            values: vec![T::default(); names.len()],
            names,
            vrs,
        })
    }

    /// Where `name` is in the batch.
    fn position(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

/// The value references of a run, looked up once, and the buffers the loop reads into.
#[derive(Debug)]
struct Signals {
    /// Plant Reals: the outputs into the controller, the other sampled ones (together the
    /// `n_sampled` read at every step), then every other Real output (read for the rows).
    plant_real: Batch<f64>,
    n_to_controller: usize,
    n_sampled: usize,
    plant_integer: Batch<i32>,
    plant_boolean: Batch<i32>,
    /// The controller's inputs, driven by the first `n_to_controller` plant Reals.
    controller_input_vrs: Vec<u32>,
    /// Controller Reals: the `n_to_plant` that drive the plant, then the other recorded ones.
    controller_real: Batch<f64>,
    n_to_plant: usize,
    /// Controller Booleans: those that drive the plant.
    controller_boolean: Batch<i32>,
    controller_integer: Batch<i32>,
    /// The plant's inputs, driven by the first `n_to_plant` controller Reals and by the
    /// controller's Booleans.
    plant_input_real_vrs: Vec<u32>,
    plant_input_boolean_vrs: Vec<u32>,
    sampled_at: SampledAt,
    commands_at: CommandsAt,
}

/// The names of `fmu`'s outputs of the given kinds, in model-description order.
fn outputs(fmu: &Fmu, kinds: &[Kind]) -> Vec<String> {
    fmu.variables()
        .iter()
        .filter(|v| v.causality == Causality::Output && kinds.contains(&v.kind))
        .map(|v| v.name.clone())
        .collect()
}

/// `names` followed by those of `more` that are not among them.
fn joined(names: &[String], more: &[String]) -> Vec<String> {
    let mut all = names.to_vec();
    for name in more {
        if !all.contains(name) {
            all.push(name.clone());
        }
    }
    all
}

/// Where `name` is in `batch`; the constants file names every signal the run needs.
fn required<T>(batch: &Batch<T>, name: &str, list: &str) -> Result<usize, Error> {
    batch.names.iter().position(|n| n == name).ok_or_else(|| {
        Error::Cosim(format!(
            "{CONSTANTS_PATH}: {list} has no {}, which the summary needs",
            quoted(name)
        ))
    })
}

impl Signals {
    fn new(plant: &Fmu, controller: &Fmu, coupling: &Coupling) -> Result<Signals, Error> {
        let sampled = &CONSTANTS.sampled_plant_outputs;
        if let Some(name) = sampled.iter().find(|name| {
            plant
                .variable(name)
                .is_none_or(|v| v.causality != Causality::Output)
        }) {
            return Err(Error::Cosim(format!(
                "{} has no output {} to sample",
                plant.id(),
                quoted(name)
            )));
        }
        let leading = joined(&coupling.plant_to_controller, sampled);
        let n_sampled = leading.len();
        let plant_real = Batch::new(plant, joined(&leading, &outputs(plant, &[Kind::Real])))?;
        let list = "sampled_plant_outputs";
        let sampled_at = SampledAt {
            vehicle_speed: required(&plant_real, "vehicle_speed", list)?,
            slip_front: required(&plant_real, "slip_front", list)?,
            slip_rear: required(&plant_real, "slip_rear", list)?,
            reference_speed: required(&plant_real, "reference_speed", list)?,
            rrsr: required(&plant_real, "rrsr", list)?,
            soc: required(&plant_real, "soc", list)?,
        };
        let controller_real = Batch::new(
            controller,
            joined(
                &coupling.controller_to_plant_real,
                &CONSTANTS.controller_real_outputs,
            ),
        )?;
        let controller_integer =
            Batch::new(controller, CONSTANTS.controller_integer_outputs.clone())?;
        let commands_at = CommandsAt {
            mode: required(&controller_integer, "mode", "controller_integer_outputs")?,
            em_mode: required(&controller_integer, "em_mode", "controller_integer_outputs")?,
            torque_reduction: required(
                &controller_real,
                "torque_reduction",
                "controller_real_outputs",
            )?,
        };
        let vrs = |fmu: &Fmu, names: &[String]| -> Result<Vec<u32>, Error> {
            names.iter().map(|n| fmu.vr(n)).collect()
        };
        Ok(Signals {
            n_to_controller: coupling.plant_to_controller.len(),
            n_sampled,
            plant_real,
            plant_integer: Batch::new(plant, outputs(plant, &[Kind::Integer, Kind::Enumeration]))?,
            plant_boolean: Batch::new(plant, outputs(plant, &[Kind::Boolean]))?,
            controller_input_vrs: vrs(controller, &coupling.plant_to_controller)?,
            n_to_plant: coupling.controller_to_plant_real.len(),
            controller_real,
            controller_boolean: Batch::new(
                controller,
                coupling.controller_to_plant_boolean.clone(),
            )?,
            controller_integer,
            plant_input_real_vrs: vrs(plant, &coupling.controller_to_plant_real)?,
            plant_input_boolean_vrs: vrs(plant, &coupling.controller_to_plant_boolean)?,
            sampled_at,
            commands_at,
        })
    }

    /// The plant's Reals that every step needs (the coupled and the sampled outputs).
    #[inline]
    fn read_sampled(&mut self, plant: &mut Fmu) -> Result<(), CallError> {
        let n = self.n_sampled;
        plant.get_real(&self.plant_real.vrs[..n], &mut self.plant_real.values[..n])
    }

    /// What a row needs besides the sampled Reals: the plant's Reals from `reals_from` on (none
    /// when it is their count), its Integers and its Booleans.
    fn read_for_row(&mut self, plant: &mut Fmu, reals_from: usize) -> Result<(), CallError> {
        if reals_from < self.plant_real.vrs.len() {
            plant.get_real(
                &self.plant_real.vrs[reals_from..],
                &mut self.plant_real.values[reals_from..],
            )?;
        }
        if !self.plant_integer.vrs.is_empty() {
            plant.get_integer(&self.plant_integer.vrs, &mut self.plant_integer.values)?;
        }
        if !self.plant_boolean.vrs.is_empty() {
            plant.get_boolean(&self.plant_boolean.vrs, &mut self.plant_boolean.values)?;
        }
        Ok(())
    }

    /// The controller's step from `t` over `h` on the plant's outputs, and its outputs.
    #[inline]
    fn step_controller(&mut self, c: &mut Fmu, t: f64, h: f64) -> Result<(), CallError> {
        let to_controller = &self.plant_real.values[..self.n_to_controller];
        c.set_real(&self.controller_input_vrs, to_controller)?;
        c.do_step(t, h)?;
        c.get_real(&self.controller_real.vrs, &mut self.controller_real.values)?;
        c.get_boolean(
            &self.controller_boolean.vrs,
            &mut self.controller_boolean.values,
        )?;
        c.get_integer(
            &self.controller_integer.vrs,
            &mut self.controller_integer.values,
        )
    }

    /// The controller's commands into the plant's inputs.
    #[inline]
    fn set_plant_inputs(&self, plant: &mut Fmu) -> Result<(), CallError> {
        let to_plant = &self.controller_real.values[..self.n_to_plant];
        plant.set_real(&self.plant_input_real_vrs, to_plant)?;
        plant.set_boolean(
            &self.plant_input_boolean_vrs,
            &self.controller_boolean.values,
        )
    }

    /// The commands the controller computed last.
    #[inline]
    fn commands(&self) -> Commands {
        let at = &self.commands_at;
        Commands {
            mode: self.controller_integer.values[at.mode],
            em_mode: self.controller_integer.values[at.em_mode],
            torque_reduction: self.controller_real.values[at.torque_reduction],
        }
    }

    fn soc(&self) -> f64 {
        self.plant_real.values[self.sampled_at.soc]
    }

    /// The plant's Real output `name` (read last); NaN when it has none.
    fn plant_real(&self, name: &str) -> f64 {
        self.plant_real
            .position(name)
            .map_or(f64::NAN, |i| self.plant_real.values[i])
    }

    /// The plant's Integer output `name` (read last); 0 when it has none.
    fn plant_integer(&self, name: &str) -> i64 {
        self.plant_integer
            .position(name)
            .map_or(0, |i| i64::from(self.plant_integer.values[i]))
    }

    /// The row at `t` from the buffers.
    #[inline]
    fn record(&self, table: &mut Table, t: f64) {
        table.push_row(
            &[&[t], &self.plant_real.values, &self.controller_real.values],
            &[
                &self.plant_integer.values,
                &self.plant_boolean.values,
                &self.controller_boolean.values,
                &self.controller_integer.values,
            ],
        );
    }

    /// The table's columns: time, the plant's outputs in model-description order, then the
    /// controller's (`controller_NAME` where the plant has an output NAME), each pointing into
    /// the row [`Signals::record`] writes.
    fn columns(&self, plant: &Fmu, controller: &Fmu) -> Vec<Column> {
        let n_plant_reals = self.plant_real.values.len();
        let n_plant_integers = self.plant_integer.values.len();
        let n_plant_ints = n_plant_integers + self.plant_boolean.values.len();
        let n_controller_booleans = self.controller_boolean.values.len();
        let mut columns = vec![Column::real("time", 0)];
        for v in plant.variables() {
            if v.causality != Causality::Output {
                continue;
            }
            if let Some(i) = self.plant_real.position(&v.name) {
                columns.push(Column::real(&v.name, 1 + i));
            } else if let Some(i) = self.plant_integer.position(&v.name) {
                columns.push(Column::integer(&v.name, i));
            } else if let Some(i) = self.plant_boolean.position(&v.name) {
                columns.push(Column::integer(&v.name, n_plant_integers + i));
            }
        }
        for v in controller.variables() {
            if v.causality != Causality::Output {
                continue;
            }
            let name = if columns.iter().any(|c| c.name == v.name) {
                format!("controller_{}", v.name)
            } else {
                v.name.clone()
            };
            if let Some(i) = self.controller_real.position(&v.name) {
                columns.push(Column::real(&name, 1 + n_plant_reals + i));
            } else if let Some(i) = self.controller_boolean.position(&v.name) {
                columns.push(Column::integer(&name, n_plant_ints + i));
            } else if let Some(i) = self.controller_integer.position(&v.name) {
                columns.push(Column::integer(
                    &name,
                    n_plant_ints + n_controller_booleans + i,
                ));
            }
        }
        columns
    }

    /// An empty table of this run's row, with room for `capacity` rows.
    fn table(&self, plant: &Fmu, controller: &Fmu, capacity: usize) -> Table {
        let n_reals = 1 + self.plant_real.values.len() + self.controller_real.values.len();
        let n_ints = self.plant_integer.values.len()
            + self.plant_boolean.values.len()
            + self.controller_boolean.values.len()
            + self.controller_integer.values.len();
        Table::new(self.columns(plant, controller), n_reals, n_ints, capacity)
    }
}

/// An FMU call failed during the run.
fn step_error(fmu: &mut Fmu, e: CallError, t: f64, k: usize) -> Error {
    fmu.set_failed();
    let detail = if e.status == Status::Discard && fmu.label() == "plant" {
        " (fmi2Discard: the plant stopped early)"
    } else {
        ""
    };
    Error::Cosim(format!(
        "{}: {e}{detail} in the step from t = {t} s (step {k}): {}",
        fmu.id(),
        fmu.last_log()
    ))
}

/// An FMU call failed outside the loop.
fn call_error(fmu: &mut Fmu, e: CallError) -> Error {
    fmu.set_failed();
    Error::Cosim(format!("{}: {e}: {}", fmu.id(), fmu.last_log()))
}

fn initialize(fmu: &mut Fmu, start_time: f64, values: &Values) -> Result<(), Error> {
    fmu.setup_experiment(None, start_time, None)
        .map_err(|e| call_error(fmu, e))?;
    values::apply(fmu, values)?;
    let result = fmu
        .enter_initialization_mode()
        .and_then(|()| fmu.exit_initialization_mode());
    if let Err(e) = result {
        fmu.set_failed();
        return Err(Error::Usage(format!(
            "{}: {} failed at initialization (status {}): {}",
            fmu.id(),
            e.function,
            e.status as i32,
            fmu.last_log()
        )));
    }
    Ok(())
}

/// Steps per row of the table: the output interval must be a whole multiple of the step.
fn steps_per_row(config: &RunConfig) -> Result<usize, Error> {
    let (step, interval) = (config.step, config.output_interval);
    if !(step > 0.0 && step.is_finite()) {
        return Err(Error::Usage(format!(
            "--step {step:?}: must be a positive number of seconds"
        )));
    }
    if !(interval > 0.0 && interval.is_finite()) {
        return Err(Error::Usage(format!(
            "--output-interval {interval:?}: must be positive"
        )));
    }
    let every = (interval / step).round_ties_even();
    if every < 1.0 || (every * step - interval).abs() > 1e-9 * interval {
        return Err(Error::Usage(format!(
            "--output-interval {interval:?} must be a whole multiple of --step {step:?}"
        )));
    }
    Ok(every as usize)
}

/// The start values as text: the dedicated options first (they become start values), then
/// `--start-values`, which must not repeat them; a strategy's name becomes its code.
fn start_values_of(config: &RunConfig) -> Result<Vec<(String, String)>, Error> {
    let mut dedicated: Vec<(String, String)> = Vec::new();
    if let Some(cycle) = &config.cycle {
        dedicated.push(("cycle".into(), resolve_cycle(cycle)?));
    }
    if let Some(strategy) = &config.strategy {
        dedicated.push((
            "strategy".into(),
            values::strategy_code(strategy)?.to_string(),
        ));
    }
    if let Some(mu) = config.mu {
        dedicated.push(("mu".into(), format!("{mu:?}")));
    }
    if let Some(soc) = config.soc_init {
        dedicated.push(("soc_init".into(), format!("{soc:?}")));
    }
    for (key, _) in &config.start_values {
        let bare = key
            .strip_prefix("plant.")
            .or_else(|| key.strip_prefix("controller."))
            .unwrap_or(key);
        if dedicated.iter().any(|(n, _)| n == bare) {
            return Err(Error::Usage(format!(
                "{bare} is given twice: by its own option and by --start-values"
            )));
        }
    }
    let mut start_values = config.start_values.clone();
    for (key, text) in start_values.iter_mut() {
        if (key == "strategy" || key == "controller.strategy") && !values::looks_numeric(text) {
            *text = values::strategy_code(text)?.to_string();
        }
    }
    Ok(dedicated.into_iter().chain(start_values).collect())
}

/// A start value for an input that the other FMU drives is an error naming it.
fn reject_coupled_start_values(
    plant: &Fmu,
    controller: &Fmu,
    coupling: &Coupling,
    plant_values: &Values,
    controller_values: &Values,
) -> Result<(), Error> {
    let coupled = plant_values
        .iter()
        .filter(|(n, _)| {
            coupling.controller_to_plant_real.contains(n)
                || coupling.controller_to_plant_boolean.contains(n)
        })
        .map(|(n, _)| (plant.id(), n, controller.id()))
        .chain(
            controller_values
                .iter()
                .filter(|(n, _)| coupling.plant_to_controller.contains(n))
                .map(|(n, _)| (controller.id(), n, plant.id())),
        )
        .next();
    match coupled {
        Some((fmu, name, source)) => Err(Error::Usage(format!(
            "start value {}: {name} is an input of {fmu} driven by the {source} output of the same \
             name; it takes no start value here",
            quoted(name)
        ))),
        None => Ok(()),
    }
}

/// Runs the coupled co-simulation described by `config`. `progress(t, stop)` is called about
/// every 5 % of the horizon. Bad input gives [`Error::Usage`], an FMU failing [`Error::Cosim`];
/// both FMUs are freed and their folders removed in any case.
pub fn run(
    config: &RunConfig,
    mut progress: Option<&mut dyn FnMut(f64, f64)>,
) -> Result<RunResult, Error> {
    let wall_start = Instant::now();
    let steps_per_row = steps_per_row(config)?;
    let all = start_values_of(config)?;
    let mut plant = Fmu::open("plant", &config.plant)?;
    let mut controller = Fmu::open("controller", &config.controller)?;
    let (plant_values, controller_values) =
        values::route(&all, &plant, &controller, "start value")?;
    let coupling = Coupling::by_name(&plant, &controller)?;
    reject_coupled_start_values(
        &plant,
        &controller,
        &coupling,
        &plant_values,
        &controller_values,
    )?;
    plant.instantiate()?;
    controller.instantiate()?;
    initialize(&mut plant, config.start_time, &plant_values)?;
    initialize(&mut controller, config.start_time, &controller_values)?;

    let signals = Signals::new(&plant, &controller, &coupling)?;
    let horizon = Horizon::of(config, &mut plant, steps_per_row)?;
    let capacity = if config.record { horizon.rows() } else { 0 };
    let mut run = CoupledRun {
        config,
        table: signals.table(&plant, &controller, capacity),
        plant: &mut plant,
        controller: &mut controller,
        signals,
        horizon,
        stats: Stats::new(),
        notes: Vec::new(),
    };
    let loop_start = Instant::now();
    let (soc_start, end) = run.simulate(&mut progress)?;
    let loop_wall_s = loop_start.elapsed().as_secs_f64();
    let mut summary = run.summarize(soc_start, end, &plant_values, &controller_values)?;
    summary.loop_wall_s = loop_wall_s;
    summary.wall_s = wall_start.elapsed().as_secs_f64();
    summary.realtime_factor = if summary.wall_s > 0.0 {
        (end.time_s - config.start_time) / summary.wall_s
    } else {
        f64::INFINITY
    };
    Ok(RunResult {
        summary,
        table: run.table,
        notes: run.notes,
    })
    // The FMUs are terminated, freed and removed when they go out of scope here.
}

/// The communication points: t_k = start + k h for k < N, and t_N = stop (the last step may be
/// shorter).
#[derive(Clone, Copy, Debug)]
struct Horizon {
    start_s: f64,
    step_s: f64,
    stop_s: f64,
    cycle_duration_s: f64,
    n_steps: usize,
    /// Steps per row of the table.
    steps_per_row: usize,
}

impl Horizon {
    /// From the options and the plant's cycle; a stop time outside the cycle is a usage error.
    fn of(config: &RunConfig, plant: &mut Fmu, steps_per_row: usize) -> Result<Horizon, Error> {
        let start_s = config.start_time;
        let mut duration = [0.0];
        plant
            .get_real(&[plant.vr("cycle_duration")?], &mut duration)
            .map_err(|e| call_error(plant, e))?;
        let cycle_duration_s = duration[0];
        let stop_s = config.stop_time.unwrap_or(start_s + cycle_duration_s);
        if !stop_s.is_finite() || stop_s <= start_s {
            return Err(Error::Usage(format!(
                "--stop-time {}: must be after the start time {start_s:?}",
                config.stop_time.map_or("None".into(), |t| format!("{t:?}")),
            )));
        }
        if stop_s > start_s + cycle_duration_s * (1.0 + 1e-12) + 1e-9 {
            return Err(Error::Usage(format!(
                "--stop-time {stop_s} s is past the end of the cycle ({cycle_duration_s} s)"
            )));
        }
        Ok(Horizon {
            start_s,
            step_s: config.step,
            stop_s,
            cycle_duration_s,
            n_steps: steps(start_s, stop_s, config.step),
            steps_per_row,
        })
    }

    /// t_k.
    #[inline]
    fn time(&self, k: usize) -> f64 {
        if k < self.n_steps {
            self.start_s + k as f64 * self.step_s
        } else {
            self.stop_s
        }
    }

    /// The length of step k, t_k+1 - t_k.
    #[inline]
    fn step_length(&self, k: usize) -> f64 {
        if k + 1 < self.n_steps {
            self.step_s
        } else {
            self.stop_s - self.time(k)
        }
    }

    /// Rows of the table: every `steps_per_row` steps and the last point.
    fn rows(&self) -> usize {
        self.n_steps / self.steps_per_row
            + 1
            + usize::from(!self.n_steps.is_multiple_of(self.steps_per_row))
    }
}

/// How a communication step ended.
enum StepEnd {
    /// At t_k+1, as asked.
    Done,
    /// The plant ended the simulation (fmi2Discard with fmi2Terminated) at this time.
    PlantTerminated(f64),
}

/// Where the loop ended: the last point and the steps taken.
#[derive(Clone, Copy, Debug)]
struct LoopEnd {
    time_s: f64,
    steps_done: usize,
}

/// The coupled run once both FMUs are initialized: the loop and its records.
struct CoupledRun<'a> {
    config: &'a RunConfig,
    plant: &'a mut Fmu,
    controller: &'a mut Fmu,
    signals: Signals,
    horizon: Horizon,
    table: Table,
    stats: Stats,
    notes: Vec<String>,
}

impl CoupledRun<'_> {
    /// Steps from t_0 to t_N (or to where the plant ends the simulation), then the final point;
    /// gives the SOC at t_0 and where the loop ended.
    fn simulate(
        &mut self,
        progress: &mut Option<&mut dyn FnMut(f64, f64)>,
    ) -> Result<(f64, LoopEnd), Error> {
        let h = self.horizon;
        self.signals
            .read_for_row(self.plant, 0)
            .map_err(|e| step_error(self.plant, e, h.start_s, 0))?;
        let soc_start = self.signals.soc();
        let progress_every = (h.n_steps / 20).max(1);
        let mut end = LoopEnd {
            time_s: h.stop_s,
            steps_done: h.n_steps,
        };
        for k in 0..h.n_steps {
            if let StepEnd::PlantTerminated(time_s) = self.communication_step(k)? {
                end = LoopEnd {
                    time_s,
                    steps_done: k + 1,
                };
                break;
            }
            if let Some(report) = progress.as_mut()
                && k % progress_every == 0
                && k > 0
            {
                report(h.time(k), h.stop_s);
            }
        }
        self.final_point(end)?;
        if let Some(report) = progress.as_mut() {
            report(end.time_s, h.stop_s);
        }
        Ok((soc_start, end))
    }

    /// Step k: the plant's outputs at t_k, the controller's step, the row (every
    /// `steps_per_row` steps), the plant's step with the commands, their time in the statistics.
    #[inline]
    fn communication_step(&mut self, k: usize) -> Result<StepEnd, Error> {
        let t = self.horizon.time(k);
        let hk = self.horizon.step_length(k);
        if k > 0 {
            // Every step needs only the coupled signals and the sampled ones; the other
            // outputs are read for the rows of the table (below).
            self.signals
                .read_sampled(self.plant)
                .map_err(|e| step_error(self.plant, e, t, k))?;
            self.stats
                .plant_point(&self.signals.plant_real.values, &self.signals.sampled_at);
        }
        self.stats.soc(self.signals.soc());
        self.signals
            .step_controller(self.controller, t, hk)
            .map_err(|e| step_error(self.controller, e, t, k))?;
        if self.config.record && k.is_multiple_of(self.horizon.steps_per_row) {
            let reals_from = if k > 0 {
                self.signals.n_sampled
            } else {
                self.signals.plant_real.vrs.len()
            };
            self.signals
                .read_for_row(self.plant, reals_from)
                .map_err(|e| step_error(self.plant, e, t, k))?;
            self.signals.record(&mut self.table, t);
        }
        let end = self.step_plant(t, hk, k)?;
        let next = self.horizon.time(k + 1);
        let held_until = match end {
            StepEnd::Done => next,
            StepEnd::PlantTerminated(time_s) => time_s.min(next),
        };
        self.stats.commands(held_until - t, self.signals.commands());
        Ok(end)
    }

    /// The plant's step from t over hk with the controller's commands; a discard with
    /// termination (a plant that asks to end the simulation) ends the run cleanly, as an
    /// importer does.
    #[inline]
    fn step_plant(&mut self, t: f64, hk: f64, k: usize) -> Result<StepEnd, Error> {
        let p = &mut *self.plant;
        let skewed = match self.config.skew_plant_time_from {
            Some(from) if t >= from - 1e-9 => t + 0.5,
            _ => t,
        };
        let stepped = self
            .signals
            .set_plant_inputs(p)
            .and_then(|()| p.do_step(skewed, hk));
        match stepped {
            Ok(()) => Ok(StepEnd::Done),
            Err(e)
                if e.status == Status::Discard && e.function == "fmi2DoStep" && p.terminated() =>
            {
                let end = p.last_successful_time().unwrap_or(t + hk);
                self.notes.push(format!(
                    "{} ended the simulation at t = {end} s (fmi2Discard with fmi2Terminated) in \
                     the step from t = {t} s: {}",
                    p.id(),
                    p.last_log()
                ));
                Ok(StepEnd::PlantTerminated(end))
            }
            Err(e) => Err(step_error(p, e, t, k)),
        }
    }

    /// The final point t_N: every plant output, the statistics and the last row.
    fn final_point(&mut self, end: LoopEnd) -> Result<(), Error> {
        self.signals
            .read_for_row(self.plant, 0)
            .map_err(|e| step_error(self.plant, e, end.time_s, end.steps_done))?;
        self.stats
            .plant_point(&self.signals.plant_real.values, &self.signals.sampled_at);
        self.stats.soc(self.signals.soc());
        if self.config.record {
            self.signals.record(&mut self.table, end.time_s);
        }
        Ok(())
    }
}

/// The value of parameter `name`: the start value given, else the model description's start.
fn parameter(values: &Values, fmu: &Fmu, name: &str) -> Option<f64> {
    match values.iter().find(|(n, _)| n == name) {
        Some((_, Value::Real(x))) => Some(*x),
        Some(_) => None,
        None => fmu.variable(name).and_then(|v| v.start),
    }
}

/// `names` with the times of `sums`, in order.
fn times(names: &[String], sums: &[Sum]) -> Ordered<f64> {
    names
        .iter()
        .zip(sums)
        .map(|(n, s)| (n.clone(), s.value()))
        .collect()
}

/// The controller's rule activity at the end: every Real output named `rule_active_<rule>`
/// (the controller declares its rules; none for a controller without them), as `{rule: s}`.
fn rule_active_times(controller: &mut Fmu) -> Result<Ordered<f64>, Error> {
    let rules: Vec<(String, u32)> = controller
        .variables()
        .iter()
        .filter(|v| v.causality == Causality::Output && v.kind == Kind::Real)
        .filter_map(|v| {
            v.name
                .strip_prefix(CONSTANTS.rule_active_prefix.as_str())
                .map(|rule| (rule.to_owned(), v.vr))
        })
        .collect();
    let vrs: Vec<u32> = rules.iter().map(|(_, vr)| *vr).collect();
    let mut values = vec![0.0; vrs.len()];
    controller
        .get_real(&vrs, &mut values)
        .map_err(|e| call_error(controller, e))?;
    Ok(rules
        .into_iter()
        .zip(values)
        .map(|((rule, _), s)| (rule, s))
        .collect())
}

/// What the summary reports of the run's set-up besides the loop's figures.
struct RunFacts {
    strategy_code: i64,
    cycle_value: String,
    vehicle_mass_kg: f64,
    /// The plant's fuel density (its vehicle file's), kg/l.
    fuel_density_kg_per_l: f64,
    tables_provenance: String,
    rule_active_s: Ordered<f64>,
}

impl CoupledRun<'_> {
    fn facts(
        &mut self,
        plant_values: &Values,
        controller_values: &Values,
    ) -> Result<RunFacts, Error> {
        let (plant, controller) = (&mut *self.plant, &mut *self.controller);
        let strategy_code = match controller_values.iter().find(|(n, _)| n == "strategy") {
            Some((_, Value::Integer(i))) => i64::from(*i),
            _ => controller
                .variable("strategy")
                .and_then(|v| v.start)
                .map_or(0, |s| s as i64),
        };
        let cycle_value = match plant_values.iter().find(|(n, _)| n == "cycle") {
            Some((_, Value::String(s))) => s.clone(),
            _ => {
                let vr = plant.vr("cycle")?;
                plant.get_string(vr).map_err(|e| call_error(plant, e))?
            }
        };
        let mut mass_and_density = [f64::NAN; 2];
        plant
            .get_real(
                &[plant.vr("vehicle_mass")?, plant.vr("fuel_density")?],
                &mut mass_and_density,
            )
            .map_err(|e| call_error(plant, e))?;
        let [vehicle_mass_kg, fuel_density_kg_per_m3] = mass_and_density;
        let provenance_vr = controller.vr("tables_provenance")?;
        let tables_provenance = controller
            .get_string(provenance_vr)
            .map_err(|e| call_error(controller, e))?;
        Ok(RunFacts {
            strategy_code,
            cycle_value,
            vehicle_mass_kg,
            // the plant reports SI, kg/m3: 1000 of them per kg/l
            fuel_density_kg_per_l: fuel_density_kg_per_m3 / 1e3,
            tables_provenance,
            rule_active_s: rule_active_times(controller)?,
        })
    }

    /// The summary (hevtools/cosim.py's `summarize`) from the statistics and the plant's outputs
    /// at the end; the timings are filled in by the caller.
    fn summarize(
        &mut self,
        soc_start: f64,
        end: LoopEnd,
        plant_values: &Values,
        controller_values: &Values,
    ) -> Result<Summary, Error> {
        let facts = self.facts(plant_values, controller_values)?;
        let c = &*CONSTANTS;
        let stats = &self.stats;
        let real = |name: &str| self.signals.plant_real(name);
        let k_corr = self.config.soc_correction_kg_per_j;
        let distance_km = real("distance") / 1e3;
        let fuel_kg = real("fuel_mass");
        let d_energy = real("battery_energy_change");
        let fuel_corrected = fuel_kg - k_corr * d_energy;
        let per_100km = if distance_km > 0.0 {
            100.0 / distance_km
        } else {
            f64::NAN
        };
        let slip_mean_pct = |quantity: &str| match quantity {
            "rrsr" => 100.0 * stats.mean_rrsr_slip(),
            _ => 100.0 * stats.mean_slip(),
        };
        let strategy = usize::try_from(facts.strategy_code)
            .ok()
            .and_then(|s| STRATEGIES.get(s))
            .map_or_else(|| facts.strategy_code.to_string(), |s| (*s).to_owned());
        let start_values = [("plant", plant_values), ("controller", controller_values)]
            .into_iter()
            .flat_map(|(fmu, values)| {
                values
                    .iter()
                    .map(move |(n, v)| (format!("{fmu}.{n}"), v.clone()))
            })
            .collect();
        Ok(Summary {
            cycle: cycle_name(&facts.cycle_value),
            cycle_value: facts.cycle_value,
            strategy,
            strategy_code: facts.strategy_code,
            start_time_s: self.horizon.start_s,
            stop_time_s: end.time_s,
            step_s: self.horizon.step_s,
            n_steps: end.steps_done,
            distance_km,
            fuel_kg,
            fuel_kg_corrected: fuel_corrected,
            fuel_l_per_100km: fuel_corrected / facts.fuel_density_kg_per_l * per_100km,
            fuel_l_per_100km_raw: fuel_kg / facts.fuel_density_kg_per_l * per_100km,
            fuel_l_per_100km_raw_plant: real("fuel_consumption"),
            fuel_density_kg_per_l: facts.fuel_density_kg_per_l,
            soc_correction_kg_per_j: k_corr,
            battery_energy_change_j: d_energy,
            regen_energy_j: real("regen_energy"),
            braking_energy_j: real("braking_energy"),
            mean_slip_pct: 100.0 * stats.mean_slip(),
            mean_slip_pct_plant: 100.0 * real("mean_slip"),
            max_slip_pct: stats.if_sampled(100.0 * stats.slip_max),
            mean_rrsr_slip_pct: slip_mean_pct("rrsr"),
            slip_power_loss_j: real("slip_power_loss"),
            regulated_slip: c.regulated_slip.clone(),
            regulated_slip_pct: slip_mean_pct(&c.regulated_slip),
            soc_start,
            soc_end: real("soc"),
            soc_min: stats.soc_min,
            soc_max: stats.soc_max,
            speed_rms_error_kmh: c.kmh_per_mps * stats.speed_rms_error(),
            speed_rms_error_kmh_plant: c.kmh_per_mps * real("speed_rms_error"),
            max_speed_error_kmh: stats.if_sampled(c.kmh_per_mps * stats.error_abs_max),
            energy_balance_error_pct: 100.0 * real("energy_balance_error"),
            engine_starts: self.signals.plant_integer("engine_starts"),
            controller_mode_time_s: times(&c.controller_modes, &stats.mode_time),
            em_mode_time_s: times(&c.em_modes, &stats.em_time),
            torque_reduction_time_s: stats.torque_reduction_time.value(),
            coolant_temperature_end_k: real("coolant_temperature"),
            battery_temperature_end_k: real("battery_temperature"),
            mu: parameter(plant_values, self.plant, "mu"),
            soc_init: parameter(plant_values, self.plant, "soc_init"),
            cycle_duration_s: self.horizon.cycle_duration_s,
            vehicle_mass_kg: facts.vehicle_mass_kg,
            tables_provenance: facts.tables_provenance,
            rule_active_s: facts.rule_active_s,
            start_values,
            loop_wall_s: f64::NAN,
            wall_s: f64::NAN,
            realtime_factor: f64::NAN,
        })
    }
}

/// Writes `result.csv` (when recorded; an older one is removed otherwise) and `summary.json`
/// into `out_dir` (created), each through a temporary file renamed into place.
pub fn write_outputs(result: &RunResult, out_dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(out_dir)
        .map_err(|e| Error::Usage(format!("--out {}: {e}", out_dir.display())))?;
    let csv = out_dir.join("result.csv");
    if result.table.rows() > 0 {
        crate::table::write_atomic(&csv, |w| result.table.write_csv(w))?;
    } else if csv.is_file() {
        // A summary-only run: an older result.csv would not belong to the new summary.json.
        std::fs::remove_file(&csv)
            .map_err(|e| Error::Usage(format!("cannot remove the old {}: {e}", csv.display())))?;
    }
    let text = crate::json::pretty(&result.summary);
    crate::table::write_atomic(&out_dir.join("summary.json"), |w| {
        w.write_all(text.as_bytes())
    })?;
    Ok(())
}

/// The summary's keys of the constants' `summary_keys`, as one JSON line (what scripts/cosim.py
/// prints on stdout).
pub fn summary_line(summary: &Summary) -> String {
    let all = serde_json::to_value(summary).unwrap_or_default();
    let line: Ordered<serde_json::Value> = CONSTANTS
        .summary_keys
        .iter()
        .map(|k| (k.clone(), all.get(k).cloned().unwrap_or_default()))
        .collect();
    crate::json::compact(&line)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The RRSR slip is |RRSR - 0.5| (thesis eq. 2.16) averaged over the same moving points as
    /// the tyre slip, whichever side of 0.5 RRSR is on.
    #[test]
    fn rrsr_slip_is_averaged_over_the_moving_points() {
        let at = SampledAt {
            vehicle_speed: 0,
            slip_front: 1,
            slip_rear: 2,
            reference_speed: 7,
            rrsr: 8,
            soc: 4,
        };
        let mut stats = Stats::new();
        // vehicle_speed, slip_front, slip_rear, torque_demand, soc, wheel speeds, reference, rrsr
        for (v, s_f, s_r, rrsr) in [
            (2.0, 0.01, 0.04, 0.53),
            (0.5, 0.5, 0.5, 0.9), // below 1 m/s: counts for neither mean
            (3.0, 0.02, 0.0, 0.49),
        ] {
            stats.plant_point(&[v, s_f, s_r, 0.0, 0.5, 0.0, 0.0, v, rrsr], &at);
        }
        assert_eq!(stats.n_moving, 2);
        let mean_rrsr = stats.rrsr_slip_moving.value() / stats.n_moving as f64;
        assert!((mean_rrsr - 0.02).abs() < 1e-15, "{mean_rrsr}");
        let mean_tyre = stats.slip_moving.value() / stats.n_moving as f64;
        assert!((mean_tyre - 0.0175).abs() < 1e-15, "{mean_tyre}");
    }
}
