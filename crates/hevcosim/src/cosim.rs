//! The coupled run of HevPlant.fmu and HevController.fmu: the coupling, the recorded table and
//! the summary of `scripts/cosim.py`, natively.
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

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::Error;
use crate::constants::*;
use crate::coupling::Coupling;
use crate::fmu::{CallError, Causality, Fmu, Kind, Status};
use crate::format::{Json, push_g, push_repr};
use crate::table::{Column, Table};
use crate::values::{self, Value, Values, quoted};

/// What to simulate (cosim.py's `RunConfig`).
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
    /// The defaults of cosim.py with the given FMUs.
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
            soc_correction_kg_per_j: SOC_CORRECTION_KG_PER_J,
            record: true,
            skew_plant_time_from: None,
        }
    }
}

/// A finished run.
#[derive(Debug)]
pub struct RunResult {
    /// summary.json, keys in cosim.py's order.
    pub summary: Json,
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

fn repr(x: f64) -> String {
    let mut s = String::new();
    push_repr(&mut s, x);
    s
}

fn g(x: f64, precision: usize) -> String {
    let mut s = String::new();
    push_g(&mut s, x, precision);
    s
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

/// The summary's figures, accumulated over the communication points (cosim.py's `summarize`
/// on the per-step samples).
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
    mode_time: [Sum; CONTROLLER_MODES.len()],
    em_time: [Sum; EM_MODES.len()],
    torque_reduction_time: Sum,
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
            mode_time: [Sum::default(); CONTROLLER_MODES.len()],
            em_time: [Sum::default(); EM_MODES.len()],
            torque_reduction_time: Sum::default(),
        }
    }

    /// The plant at a point t_k, k >= 1 (`at` says where the sampled outputs are in `p`).
    #[inline]
    fn plant_point(&mut self, p: &[f64], at: &SampledAt) {
        let v = p[at.vehicle_speed];
        let slip = 0.5 * (p[at.slip_front].abs() + p[at.slip_rear].abs());
        if v > SLIP_SPEED_MIN_M_PER_S {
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
    fn commands(&mut self, duration: f64, mode: i32, em_mode: i32, torque_reduction: f64) {
        if let Some(s) = usize::try_from(mode)
            .ok()
            .and_then(|m| self.mode_time.get_mut(m))
        {
            s.add(duration);
        }
        if let Some(s) = usize::try_from(em_mode)
            .ok()
            .and_then(|m| self.em_time.get_mut(m))
        {
            s.add(duration);
        }
        if torque_reduction > 0.0 {
            self.torque_reduction_time.add(duration);
        }
    }
}

/// Where the sampled plant outputs besides the coupled ones are in the plant's Real buffer.
#[derive(Debug)]
struct SampledAt {
    vehicle_speed: usize,
    slip_front: usize,
    slip_rear: usize,
    reference_speed: usize,
    rrsr: usize,
}

/// An FMU call failed during the run.
fn step_error(fmu: &mut Fmu, e: CallError, t: f64, k: usize) -> Error {
    fmu.set_failed();
    let detail = if e.status == Status::Discard && fmu.label() == "plant" {
        " (fmi2Discard: the plant stopped early, e.g. at the end of its cycle)"
    } else {
        ""
    };
    Error::Cosim(format!(
        "{}: {e}{detail} in the step from t = {} s (step {k}): {}",
        fmu.id(),
        g(t, 6),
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

fn names(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// Value references of `names` in `fmu`.
fn vrs(fmu: &Fmu, names: &[&str]) -> Result<Vec<u32>, Error> {
    names.iter().map(|n| fmu.vr(n)).collect()
}

/// Runs the coupled co-simulation described by `config`. `progress(t, stop)` is called about
/// every 5 % of the horizon. Bad input gives [`Error::Usage`], an FMU failing [`Error::Cosim`];
/// both FMUs are freed and their folders removed in any case.
pub fn run(
    config: &RunConfig,
    mut progress: Option<&mut dyn FnMut(f64, f64)>,
) -> Result<RunResult, Error> {
    let wall_start = Instant::now();
    if !(config.step > 0.0 && config.step.is_finite()) {
        return Err(Error::Usage(format!(
            "--step {}: must be a positive number of seconds",
            repr(config.step)
        )));
    }
    if !(config.output_interval > 0.0 && config.output_interval.is_finite()) {
        return Err(Error::Usage(format!(
            "--output-interval {}: must be positive",
            repr(config.output_interval)
        )));
    }
    let every_f = (config.output_interval / config.step).round_ties_even();
    if every_f < 1.0
        || (every_f * config.step - config.output_interval).abs() > 1e-9 * config.output_interval
    {
        return Err(Error::Usage(format!(
            "--output-interval {} must be a whole multiple of --step {}",
            repr(config.output_interval),
            repr(config.step)
        )));
    }
    let every = every_f as usize;

    // The dedicated options become start values; --start-values must not repeat them.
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
        dedicated.push(("mu".into(), repr(mu)));
    }
    if let Some(soc) = config.soc_init {
        dedicated.push(("soc_init".into(), repr(soc)));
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

    let mut plant = Fmu::open("plant", &config.plant)?;
    let mut controller = Fmu::open("controller", &config.controller)?;
    let all: Vec<(String, String)> = dedicated.into_iter().chain(start_values).collect();
    let (plant_values, controller_values) =
        values::route(&all, &plant, &controller, "start value")?;
    let coupling = Coupling::by_name(&plant, &controller)?;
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
    if let Some((fmu, name, source)) = coupled {
        return Err(Error::Usage(format!(
            "start value {}: {name} is an input of {fmu} driven by the {source} output of the same \
             name; it takes no start value here",
            quoted(name)
        )));
    }
    run_instances(
        config,
        &mut plant,
        &mut controller,
        &coupling,
        &plant_values,
        &controller_values,
        every,
        wall_start,
        &mut progress,
    )
    // The FMUs are terminated, freed and removed when they go out of scope here.
}

#[allow(clippy::too_many_arguments)]
fn run_instances(
    config: &RunConfig,
    plant: &mut Fmu,
    controller: &mut Fmu,
    coupling: &Coupling,
    plant_values: &Values,
    controller_values: &Values,
    every: usize,
    wall_start: Instant,
    progress: &mut Option<&mut dyn FnMut(f64, f64)>,
) -> Result<RunResult, Error> {
    let t0 = config.start_time;
    let h = config.step;

    plant.instantiate()?;
    controller.instantiate()?;
    initialize(plant, t0, plant_values)?;
    initialize(controller, t0, controller_values)?;

    // --- value references, cached once, and the buffers -----------------------------------
    let outputs = |fmu: &Fmu, kinds: &[Kind]| -> Vec<String> {
        fmu.variables()
            .iter()
            .filter(|v| v.causality == Causality::Output && kinds.contains(&v.kind))
            .map(|v| v.name.clone())
            .collect()
    };
    // The sampled outputs (coupled, then the other sampled ones) lead plant_real_out.
    let mut plant_real_out: Vec<String> = coupling.plant_to_controller.clone();
    for name in SAMPLED_PLANT_OUTPUTS {
        if plant
            .variable(name)
            .is_none_or(|v| v.causality != Causality::Output)
        {
            return Err(Error::Cosim(format!(
                "{} has no output {} to sample",
                plant.id(),
                quoted(name)
            )));
        }
        if !plant_real_out.iter().any(|n| n == name) {
            plant_real_out.push(name.to_owned());
        }
    }
    let n_fine = plant_real_out.len();
    let position = |name: &str| plant_real_out.iter().position(|n| n == name);
    let sampled_at = SampledAt {
        vehicle_speed: position("vehicle_speed").expect("sampled above"),
        slip_front: position("slip_front").expect("sampled above"),
        slip_rear: position("slip_rear").expect("sampled above"),
        reference_speed: position("reference_speed").expect("sampled above"),
        rrsr: position("rrsr").expect("sampled above"),
    };
    let i_soc = position("soc").expect("sampled above");
    for name in outputs(plant, &[Kind::Real]) {
        if !plant_real_out.contains(&name) {
            plant_real_out.push(name);
        }
    }
    let plant_int_out = outputs(plant, &[Kind::Integer, Kind::Enumeration]);
    let plant_bool_out = outputs(plant, &[Kind::Boolean]);

    let n_pr = plant_real_out.len();
    let n_in = coupling.plant_to_controller.len();
    // The controller's recorded Real outputs: those that drive the plant first.
    let mut controller_real_out = coupling.controller_to_plant_real.clone();
    for name in CONTROLLER_REAL_OUTPUTS {
        if !controller_real_out.iter().any(|n| n == name) {
            controller_real_out.push(name.to_owned());
        }
    }
    let p_r_vr = vrs(plant, &names(&plant_real_out))?;
    let p_i_vr = vrs(plant, &names(&plant_int_out))?;
    let p_b_vr = vrs(plant, &names(&plant_bool_out))?;
    let c_in_vr = vrs(controller, &names(&coupling.plant_to_controller))?;
    let c_r_vr = vrs(controller, &names(&controller_real_out))?;
    let c_b_vr = vrs(controller, &names(&coupling.controller_to_plant_boolean))?;
    let c_i_vr = vrs(controller, &CONTROLLER_INTEGER_OUTPUTS)?;
    let p_in_r_vr = vrs(plant, &names(&coupling.controller_to_plant_real))?;
    let p_in_b_vr = vrs(plant, &names(&coupling.controller_to_plant_boolean))?;
    let mut p_r = vec![0.0; n_pr];
    let mut p_i = vec![0i32; plant_int_out.len()];
    let mut p_b = vec![0i32; plant_bool_out.len()];
    let mut c_r = vec![0.0; controller_real_out.len()];
    let mut c_b = vec![0i32; coupling.controller_to_plant_boolean.len()];
    let mut c_i = [0i32; CONTROLLER_INTEGER_OUTPUTS.len()];
    let n_c_to_p = coupling.controller_to_plant_real.len();
    let i_mode = 0; // CONTROLLER_INTEGER_OUTPUTS: mode, em_mode
    let i_em_mode = 1;
    let i_torque_reduction = controller_real_out
        .iter()
        .position(|n| n == "torque_reduction")
        .expect("a recorded output");

    let mut duration = [0.0];
    plant
        .get_real(&[plant.vr("cycle_duration")?], &mut duration)
        .map_err(|e| call_error(plant, e))?;
    let duration = duration[0];
    let stop = config.stop_time.unwrap_or(t0 + duration);
    if !stop.is_finite() || stop <= t0 {
        return Err(Error::Usage(format!(
            "--stop-time {}: must be after the start time {}",
            config.stop_time.map_or("None".into(), repr),
            repr(t0)
        )));
    }
    if stop > t0 + duration * (1.0 + 1e-12) + 1e-9 {
        return Err(Error::Usage(format!(
            "--stop-time {} s is past the end of the cycle ({} s)",
            g(stop, 6),
            g(duration, 6)
        )));
    }
    let n_steps = steps(t0, stop, h);
    let n_rows = n_steps / every + 1 + usize::from(!n_steps.is_multiple_of(every));

    // The table: time, the plant's outputs in model-description order, the controller's.
    let n_real_row = 1 + n_pr + c_r.len();
    let mut columns = vec![Column::real("time", 0)];
    for v in plant.variables() {
        if v.causality != Causality::Output {
            continue;
        }
        if let Some(i) = plant_real_out.iter().position(|n| *n == v.name) {
            columns.push(Column::real(&v.name, 1 + i));
        } else if let Some(i) = plant_int_out.iter().position(|n| *n == v.name) {
            columns.push(Column::integer(&v.name, i));
        } else if let Some(i) = plant_bool_out.iter().position(|n| *n == v.name) {
            columns.push(Column::integer(&v.name, p_i.len() + i));
        }
    }
    let n_plant_ints = p_i.len() + p_b.len();
    for v in controller.variables() {
        if v.causality != Causality::Output {
            continue;
        }
        let name = if columns.iter().any(|c| c.name == v.name) {
            format!("controller_{}", v.name)
        } else {
            v.name.clone()
        };
        if let Some(i) = controller_real_out.iter().position(|n| *n == v.name) {
            columns.push(Column::real(&name, 1 + n_pr + i));
        } else if let Some(i) = coupling
            .controller_to_plant_boolean
            .iter()
            .position(|n| *n == v.name)
        {
            columns.push(Column::integer(&name, n_plant_ints + i));
        } else if let Some(i) = CONTROLLER_INTEGER_OUTPUTS.iter().position(|n| *n == v.name) {
            columns.push(Column::integer(&name, n_plant_ints + c_b.len() + i));
        }
    }
    let n_int_row = n_plant_ints + c_b.len() + c_i.len();
    let mut table = Table::new(
        columns,
        n_real_row,
        n_int_row,
        if config.record { n_rows } else { 0 },
    );
    let record = |table: &mut Table,
                  t: f64,
                  p_r: &[f64],
                  p_i: &[i32],
                  p_b: &[i32],
                  c_r: &[f64],
                  c_b: &[i32],
                  c_i: &[i32]| {
        if config.record {
            table.push_row(&[&[t], p_r, c_r], &[p_i, p_b, c_b, c_i]);
        }
    };

    let mut stats = Stats::new();
    let progress_every = (n_steps / 20).max(1);
    let mut t = t0;
    let mut k = 0;
    let mut notes = Vec::new();
    let mut final_time = stop;
    let mut steps_done = n_steps;
    let loop_start = Instant::now();

    plant
        .get_real(&p_r_vr, &mut p_r)
        .map_err(|e| step_error(plant, e, t, k))?;
    let soc_start = p_r[i_soc];
    while k < n_steps {
        t = t0 + k as f64 * h;
        let hk = if k + 1 < n_steps { h } else { stop - t };
        if k > 0 {
            // Every step needs only the coupled signals and the reference speed; the other
            // Reals are read for the rows of the table (below).
            plant
                .get_real(&p_r_vr[..n_fine], &mut p_r[..n_fine])
                .map_err(|e| step_error(plant, e, t, k))?;
            stats.plant_point(&p_r, &sampled_at);
        }
        stats.soc(p_r[i_soc]);
        let c = &mut *controller;
        c.set_real(&c_in_vr, &p_r[..n_in])
            .and_then(|()| c.do_step(t, hk))
            .and_then(|()| c.get_real(&c_r_vr, &mut c_r))
            .and_then(|()| c.get_boolean(&c_b_vr, &mut c_b))
            .and_then(|()| c.get_integer(&c_i_vr, &mut c_i))
            .map_err(|e| step_error(c, e, t, k))?;
        if config.record && k % every == 0 {
            if k > 0 {
                plant
                    .get_real(&p_r_vr[n_fine..], &mut p_r[n_fine..])
                    .map_err(|e| step_error(plant, e, t, k))?;
            }
            if !p_i.is_empty() {
                plant
                    .get_integer(&p_i_vr, &mut p_i)
                    .map_err(|e| step_error(plant, e, t, k))?;
            }
            if !p_b.is_empty() {
                plant
                    .get_boolean(&p_b_vr, &mut p_b)
                    .map_err(|e| step_error(plant, e, t, k))?;
            }
            record(&mut table, t, &p_r, &p_i, &p_b, &c_r, &c_b, &c_i);
        }
        let p = &mut *plant;
        let stepped = p
            .set_real(&p_in_r_vr, &c_r[..n_c_to_p])
            .and_then(|()| p.set_boolean(&p_in_b_vr, &c_b))
            .and_then(|()| {
                let skewed = match config.skew_plant_time_from {
                    Some(from) if t >= from - 1e-9 => t + 0.5,
                    _ => t,
                };
                p.do_step(skewed, hk)
            });
        match stepped {
            Ok(()) => {}
            Err(e)
                if e.status == Status::Discard && e.function == "fmi2DoStep" && p.terminated() =>
            {
                // The plant ended the simulation (e.g. the end of its cycle): stop cleanly at
                // its last successful time, as an importer does.
                let end = p.last_successful_time().unwrap_or(t + hk);
                notes.push(format!(
                    "{} ended the simulation at t = {} s (fmi2Discard with fmi2Terminated) in \
                     the step from t = {} s: {}",
                    p.id(),
                    g(end, 10),
                    g(t, 6),
                    p.last_log()
                ));
                final_time = end;
                steps_done = k + 1;
                let next = if k + 1 < n_steps {
                    t0 + (k + 1) as f64 * h
                } else {
                    stop
                };
                stats.commands(
                    end.min(next) - t,
                    c_i[i_mode],
                    c_i[i_em_mode],
                    c_r[i_torque_reduction],
                );
                break;
            }
            Err(e) => return Err(step_error(p, e, t, k)),
        }
        let next = if k + 1 < n_steps {
            t0 + (k + 1) as f64 * h
        } else {
            stop
        };
        stats.commands(
            next - t,
            c_i[i_mode],
            c_i[i_em_mode],
            c_r[i_torque_reduction],
        );
        if let Some(report) = progress.as_mut()
            && k % progress_every == 0
            && k > 0
        {
            report(t, stop);
        }
        k += 1;
    }
    // The final point t_N.
    t = final_time;
    let k_final = steps_done;
    plant
        .get_real(&p_r_vr, &mut p_r)
        .map_err(|e| step_error(plant, e, t, k_final))?;
    if !p_i.is_empty() {
        plant
            .get_integer(&p_i_vr, &mut p_i)
            .map_err(|e| step_error(plant, e, t, k_final))?;
    }
    if !p_b.is_empty() {
        plant
            .get_boolean(&p_b_vr, &mut p_b)
            .map_err(|e| step_error(plant, e, t, k_final))?;
    }
    let loop_wall = loop_start.elapsed().as_secs_f64();
    stats.plant_point(&p_r, &sampled_at);
    stats.soc(p_r[i_soc]);
    record(&mut table, t, &p_r, &p_i, &p_b, &c_r, &c_b, &c_i);
    if let Some(report) = progress.as_mut() {
        report(final_time, stop);
    }

    // --- the summary --------------------------------------------------------------------------
    let real = |name: &str| -> f64 {
        plant_real_out
            .iter()
            .position(|n| n == name)
            .map_or(f64::NAN, |i| p_r[i])
    };
    let integer = |name: &str| -> i64 {
        plant_int_out
            .iter()
            .position(|n| n == name)
            .map_or(0, |i| i64::from(p_i[i]))
    };
    let strategy = match controller_values.iter().find(|(n, _)| n == "strategy") {
        Some((_, Value::Integer(i))) => i64::from(*i),
        _ => controller
            .variable("strategy")
            .and_then(|v| v.start)
            .map_or(0, |s| s as i64),
    };
    let cycle = match plant_values.iter().find(|(n, _)| n == "cycle") {
        Some((_, Value::String(s))) => s.clone(),
        _ => {
            let vr = plant.vr("cycle")?;
            plant.get_string(vr).map_err(|e| call_error(plant, e))?
        }
    };
    let parameter = |values: &Values, fmu: &Fmu, name: &str| -> Json {
        match values.iter().find(|(n, _)| n == name) {
            Some((_, Value::Real(x))) => Json::Float(*x),
            Some((_, other)) => other.to_json(),
            None => fmu
                .variable(name)
                .and_then(|v| v.start)
                .map_or(Json::Null, Json::Float),
        }
    };
    let mu = parameter(plant_values, plant, "mu");
    let soc_init = parameter(plant_values, plant, "soc_init");
    let mut mass = [f64::NAN];
    plant
        .get_real(&[plant.vr("vehicle_mass")?], &mut mass)
        .map_err(|e| call_error(plant, e))?;
    let provenance_vr = controller.vr("tables_provenance")?;
    let provenance = controller
        .get_string(provenance_vr)
        .map_err(|e| call_error(controller, e))?;
    let rule_active = rule_active_times(controller)?;

    let k_corr = config.soc_correction_kg_per_j;
    let distance_km = real("distance") / 1e3;
    let fuel_kg = real("fuel_mass");
    let d_energy = real("battery_energy_change");
    let fuel_corrected = fuel_kg - k_corr * d_energy;
    let per_100km = if distance_km > 0.0 {
        100.0 / distance_km
    } else {
        f64::NAN
    };
    let mean_slip = if stats.n_moving > 0 {
        stats.slip_moving.value() / stats.n_moving as f64
    } else {
        0.0
    };
    let mean_rrsr_slip = if stats.n_moving > 0 {
        stats.rrsr_slip_moving.value() / stats.n_moving as f64
    } else {
        0.0
    };
    let slip_mean_pct = |quantity: &str| match quantity {
        "rrsr" => 100.0 * mean_rrsr_slip,
        _ => 100.0 * mean_slip,
    };
    let rms = if stats.n_points > 0 {
        (stats.error2.value() / stats.n_points as f64).sqrt()
    } else {
        0.0
    };
    let strategy_name = usize::try_from(strategy)
        .ok()
        .and_then(|s| STRATEGIES.get(s))
        .map_or_else(|| strategy.to_string(), |s| (*s).to_owned());
    let times = |names: &[&str], sums: &[Sum]| -> Json {
        Json::Object(
            names
                .iter()
                .zip(sums)
                .map(|(n, s)| ((*n).to_owned(), Json::Float(s.value())))
                .collect(),
        )
    };
    let f = Json::Float;
    let mut summary: Vec<(String, Json)> = vec![
        ("cycle".into(), Json::Str(cycle_name(&cycle))),
        ("cycle_value".into(), Json::Str(cycle)),
        ("strategy".into(), Json::Str(strategy_name)),
        ("strategy_code".into(), Json::Int(strategy)),
        ("start_time_s".into(), f(t0)),
        ("stop_time_s".into(), f(final_time)),
        ("step_s".into(), f(h)),
        ("n_steps".into(), Json::Int(steps_done as i64)),
        ("distance_km".into(), f(distance_km)),
        ("fuel_kg".into(), f(fuel_kg)),
        ("fuel_kg_corrected".into(), f(fuel_corrected)),
        (
            "fuel_l_per_100km".into(),
            f(fuel_corrected / FUEL_DENSITY_KG_PER_L * per_100km),
        ),
        (
            "fuel_l_per_100km_raw".into(),
            f(fuel_kg / FUEL_DENSITY_KG_PER_L * per_100km),
        ),
        (
            "fuel_l_per_100km_raw_plant".into(),
            f(real("fuel_consumption")),
        ),
        ("soc_correction_kg_per_j".into(), f(k_corr)),
        ("battery_energy_change_j".into(), f(d_energy)),
        ("regen_energy_j".into(), f(real("regen_energy"))),
        ("braking_energy_j".into(), f(real("braking_energy"))),
        ("mean_slip_pct".into(), f(100.0 * mean_slip)),
        ("mean_slip_pct_plant".into(), f(100.0 * real("mean_slip"))),
        (
            "max_slip_pct".into(),
            f(if stats.n_points > 0 {
                100.0 * stats.slip_max
            } else {
                0.0
            }),
        ),
        ("mean_rrsr_slip_pct".into(), f(slip_mean_pct("rrsr"))),
        ("slip_power_loss_j".into(), f(real("slip_power_loss"))),
        (
            "regulated_slip".into(),
            Json::Str(REGULATED_SLIP.to_owned()),
        ),
        (
            "regulated_slip_pct".into(),
            f(slip_mean_pct(REGULATED_SLIP)),
        ),
        ("soc_start".into(), f(soc_start)),
        ("soc_end".into(), f(real("soc"))),
        ("soc_min".into(), f(stats.soc_min)),
        ("soc_max".into(), f(stats.soc_max)),
        ("speed_rms_error_kmh".into(), f(KMH_PER_MPS * rms)),
        (
            "speed_rms_error_kmh_plant".into(),
            f(KMH_PER_MPS * real("speed_rms_error")),
        ),
        (
            "max_speed_error_kmh".into(),
            f(if stats.n_points > 0 {
                KMH_PER_MPS * stats.error_abs_max
            } else {
                0.0
            }),
        ),
        (
            "energy_balance_error_pct".into(),
            f(100.0 * real("energy_balance_error")),
        ),
        ("engine_starts".into(), Json::Int(integer("engine_starts"))),
        (
            "controller_mode_time_s".into(),
            times(&CONTROLLER_MODES, &stats.mode_time),
        ),
        ("em_mode_time_s".into(), times(&EM_MODES, &stats.em_time)),
        (
            "torque_reduction_time_s".into(),
            f(stats.torque_reduction_time.value()),
        ),
        (
            "coolant_temperature_end_k".into(),
            f(real("coolant_temperature")),
        ),
        (
            "battery_temperature_end_k".into(),
            f(real("battery_temperature")),
        ),
        ("mu".into(), mu),
        ("soc_init".into(), soc_init),
        ("cycle_duration_s".into(), f(duration)),
        ("vehicle_mass_kg".into(), f(mass[0])),
        ("tables_provenance".into(), Json::Str(provenance)),
        ("rule_active_s".into(), rule_active),
        (
            "start_values".into(),
            Json::Object(
                plant_values
                    .iter()
                    .map(|(n, v)| (format!("plant.{n}"), v.to_json()))
                    .chain(
                        controller_values
                            .iter()
                            .map(|(n, v)| (format!("controller.{n}"), v.to_json())),
                    )
                    .collect(),
            ),
        ),
        ("loop_wall_s".into(), f(loop_wall)),
    ];
    let wall = wall_start.elapsed().as_secs_f64();
    summary.push(("wall_s".into(), f(wall)));
    summary.push((
        "realtime_factor".into(),
        f(if wall > 0.0 {
            (final_time - t0) / wall
        } else {
            f64::INFINITY
        }),
    ));
    Ok(RunResult {
        summary: Json::Object(summary),
        table,
        notes,
    })
}

/// Writes `result.csv` (when recorded; an older one is removed otherwise) and `summary.json`
/// into `out_dir` (created), each through a temporary file renamed into place.
pub fn write_outputs(result: &RunResult, out_dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(out_dir)
        .map_err(|e| Error::Usage(format!("--out {}: {e}", out_dir.display())))?;
    let csv = out_dir.join("result.csv");
    if result.table.rows() > 0 {
        crate::table::write_atomic(&csv, |w| {
            result.table.write_csv(w, crate::table::RealFormat::G10)
        })?;
    } else if csv.is_file() {
        // A summary-only run: an older result.csv would not belong to the new summary.json.
        std::fs::remove_file(&csv)
            .map_err(|e| Error::Usage(format!("cannot remove the old {}: {e}", csv.display())))?;
    }
    let text = result.summary.pretty() + "\n";
    crate::table::write_atomic(&out_dir.join("summary.json"), |w| {
        w.write_all(text.as_bytes())
    })?;
    Ok(())
}

/// The keys of [`SUMMARY_KEYS`] as one JSON line (what cosim.py prints on stdout).
/// The controller's rule activity at the end: every Real output named `rule_active_<rule>`
/// (the controller declares its rules; none for a controller without them), as `{rule: s}`.
fn rule_active_times(controller: &mut Fmu) -> Result<Json, Error> {
    let rules: Vec<(String, u32)> = controller
        .variables()
        .iter()
        .filter(|v| v.causality == Causality::Output && v.kind == Kind::Real)
        .filter_map(|v| {
            v.name
                .strip_prefix(RULE_ACTIVE_PREFIX)
                .map(|rule| (rule.to_owned(), v.vr))
        })
        .collect();
    let vrs: Vec<u32> = rules.iter().map(|(_, vr)| *vr).collect();
    let mut values = vec![0.0; vrs.len()];
    controller
        .get_real(&vrs, &mut values)
        .map_err(|e| call_error(controller, e))?;
    Ok(Json::Object(
        rules
            .into_iter()
            .zip(values)
            .map(|((rule, _), s)| (rule, Json::Float(s)))
            .collect(),
    ))
}

pub fn summary_line(summary: &Json) -> String {
    Json::Object(
        SUMMARY_KEYS
            .iter()
            .map(|k| {
                (
                    (*k).to_owned(),
                    summary.get(k).cloned().unwrap_or(Json::Null),
                )
            })
            .collect(),
    )
    .compact()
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
