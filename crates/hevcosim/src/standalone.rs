//! `hevcosim run X.fmu`: one FMI 2.0 Co-Simulation FMU on its own, as `fmpy simulate` runs it.
//!
//! The experiment is fmpy's: start and stop from the options or the default experiment (else
//! 0 and start + 1 s); `fmi2SetupExperiment` with the default experiment's tolerance and the
//! stop time; the start values set before `fmi2EnterInitializationMode`; inputs left at their
//! start values. The communication points are t_k = start + k h (each step is t_k+1 - t_k, the
//! last one shortened to the stop time when the FMU can handle a variable step), and every
//! output (Real, Integer, Boolean, Enumeration; Strings are not recorded, as in fmpy) is
//! recorded at t_0 and after every `--output-interval`, plus the last point. A step returning
//! fmi2Discard with fmi2Terminated ends the run at fmi2LastSuccessfulTime, recorded (again, when
//! the previous step ended there: fmpy writes that row twice too);
//! fmi2Error, fmi2Fatal, or a discard without termination end it with an error.
//!
//! The step defaults to the default experiment's stepSize, else fmpy's `auto_interval` of the
//! horizon (no doubling to 1000 rows: the step is the FMU's suggestion, the rows are what
//! `--output-interval` asks for).

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::Error;
use crate::fmu::{CallError, Causality, Fmu, Kind, Status};
use crate::json::Ordered;
use crate::table::{Column, Table};
use crate::values::{self, Value, Values, quoted};

/// What to run.
#[derive(Clone, Debug)]
pub struct SoloConfig {
    pub fmu: PathBuf,
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub step: Option<f64>,
    /// A multiple of the step; default: the step (every communication point).
    pub output_interval: Option<f64>,
    pub start_values: Vec<(String, String)>,
}

/// summary.json of a run (and the line on stdout), keys in this order.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SoloSummary {
    pub fmu: String,
    pub model_identifier: String,
    pub start_time_s: f64,
    pub stop_time_s: f64,
    pub step_s: f64,
    pub output_interval_s: f64,
    pub n_steps: u64,
    pub rows: usize,
    pub start_values: Ordered<Value>,
    pub loop_wall_s: f64,
    pub wall_s: f64,
    pub realtime_factor: f64,
}

#[derive(Debug)]
pub struct SoloResult {
    pub summary: SoloSummary,
    pub table: Table,
    pub notes: Vec<String>,
}

/// fmpy's `auto_interval`: a step dividing `t` into 500-1000 steps.
pub fn auto_interval(t: f64) -> f64 {
    let mut h = 10f64.powf(t.log10().round_ties_even() - 3.0);
    let n = t / h;
    if n >= 2500.0 {
        h *= 5.0;
    } else if n >= 2000.0 {
        h *= 4.0;
    } else if n >= 1000.0 {
        h *= 2.0;
    } else if n <= 200.0 {
        h /= 5.0;
    } else if n <= 250.0 {
        h /= 4.0;
    } else if n <= 500.0 {
        h /= 2.0;
    }
    h
}

/// Python's `math.isclose(a, b)` with its default rel_tol 1e-9.
fn isclose(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// The experiment: fmpy's defaults where the options leave it open.
#[derive(Clone, Copy, Debug)]
struct Experiment {
    start_s: f64,
    stop_s: f64,
    step_s: f64,
    output_interval_s: f64,
    /// Steps per recorded row.
    steps_per_row: u64,
    tolerance: Option<f64>,
}

impl Experiment {
    /// From the options and the FMU's default experiment; a bad combination is a usage error.
    fn of(config: &SoloConfig, fmu: &Fmu) -> Result<Experiment, Error> {
        let (de_start, de_stop, de_step, tolerance) = fmu.default_experiment();
        let start_s = config.start_time.or(de_start).unwrap_or(0.0);
        let stop_s = config.stop_time.or(de_stop).unwrap_or(start_s + 1.0);
        if !(start_s.is_finite() && stop_s.is_finite() && stop_s > start_s) {
            return Err(Error::Usage(format!(
                "--stop-time {stop_s:?}: must be after the start time {start_s:?}"
            )));
        }
        let step_s = config
            .step
            .or(de_step)
            .unwrap_or_else(|| auto_interval(stop_s - start_s));
        if !(step_s > 0.0 && step_s.is_finite()) {
            return Err(Error::Usage(format!(
                "--step {step_s:?}: must be a positive number of seconds"
            )));
        }
        let output_interval_s = config.output_interval.unwrap_or(step_s);
        let steps_per_row = (output_interval_s / step_s).round_ties_even();
        if !(output_interval_s > 0.0 && output_interval_s.is_finite())
            || steps_per_row < 1.0
            || (steps_per_row * step_s - output_interval_s).abs() > 1e-9 * output_interval_s
        {
            return Err(Error::Usage(format!(
                "--output-interval {output_interval_s:?} must be a whole multiple of --step \
                 {step_s:?}"
            )));
        }
        Ok(Experiment {
            start_s,
            stop_s,
            step_s,
            output_interval_s,
            steps_per_row: steps_per_row as u64,
            tolerance,
        })
    }

    /// Room for every row the run can record.
    fn rows_capacity(&self) -> usize {
        let steps = ((self.stop_s - self.start_s) / self.step_s).ceil().max(0.0) as usize + 1;
        steps / self.steps_per_row as usize + 2
    }
}

/// The start values, typed: every name must be a parameter or an input of this FMU.
fn typed_start_values(config: &SoloConfig, fmu: &Fmu) -> Result<Values, Error> {
    let mut typed = Values::new();
    for (name, text) in &config.start_values {
        let origin = format!("start value {}", quoted(name));
        let Some(variable) = fmu.variable(name) else {
            return Err(Error::Usage(format!(
                "{origin}: {} has no variable {}",
                fmu.id(),
                quoted(name)
            )));
        };
        if !variable.settable() {
            return Err(Error::Usage(format!(
                "{origin}: {name} is a {} of {}, not a parameter or input",
                variable.causality,
                fmu.id()
            )));
        }
        typed.push((name.clone(), values::parse_value(variable, text, &origin)?));
    }
    Ok(typed)
}

/// An FMU call failed at time `t_s`.
fn failure(fmu: &mut Fmu, e: CallError, t_s: f64) -> Error {
    fmu.set_failed();
    Error::Cosim(format!(
        "{}: {e} at t = {t_s} s: {}",
        fmu.id(),
        fmu.last_log()
    ))
}

/// Instantiated FMU to the end of initialization, with the start values set.
fn initialize(fmu: &mut Fmu, experiment: &Experiment, start_values: &Values) -> Result<(), Error> {
    let start_s = experiment.start_s;
    fmu.setup_experiment(experiment.tolerance, start_s, Some(experiment.stop_s))
        .map_err(|e| failure(fmu, e, start_s))?;
    values::apply(fmu, start_values)?;
    fmu.enter_initialization_mode()
        .and_then(|()| fmu.exit_initialization_mode())
        .map_err(|e| failure(fmu, e, start_s))
}

/// The recorded outputs in model-description order (Strings are not recorded), read per type
/// into their buffers; a row is time, the Reals, then the Integers and the Booleans.
struct Outputs {
    real_vrs: Vec<u32>,
    integer_vrs: Vec<u32>,
    boolean_vrs: Vec<u32>,
    reals: Vec<f64>,
    integers: Vec<i32>,
    booleans: Vec<i32>,
}

impl Outputs {
    /// The outputs of `fmu` and the table's columns for them.
    fn of(fmu: &Fmu) -> (Outputs, Vec<Column>) {
        let recorded = || {
            fmu.variables()
                .iter()
                .filter(|v| v.causality == Causality::Output && v.name != "time")
        };
        let vrs_of = |kinds: &[Kind]| -> Vec<u32> {
            recorded()
                .filter(|v| kinds.contains(&v.kind))
                .map(|v| v.vr)
                .collect()
        };
        let real_vrs = vrs_of(&[Kind::Real]);
        let integer_vrs = vrs_of(&[Kind::Integer, Kind::Enumeration]);
        let boolean_vrs = vrs_of(&[Kind::Boolean]);
        let mut columns = vec![Column::real("time", 0)];
        let (mut n_real, mut n_integer, mut n_boolean) = (0, 0, 0);
        for v in recorded() {
            match v.kind {
                Kind::Real => {
                    n_real += 1;
                    columns.push(Column::real(&v.name, n_real));
                }
                Kind::Integer | Kind::Enumeration => {
                    columns.push(Column::integer(&v.name, n_integer));
                    n_integer += 1;
                }
                Kind::Boolean => {
                    columns.push(Column::integer(&v.name, integer_vrs.len() + n_boolean));
                    n_boolean += 1;
                }
                Kind::String => {}
            }
        }
        let outputs = Outputs {
            reals: vec![0.0; real_vrs.len()],
            integers: vec![0; integer_vrs.len()],
            booleans: vec![0; boolean_vrs.len()],
            real_vrs,
            integer_vrs,
            boolean_vrs,
        };
        (outputs, columns)
    }

    /// An empty table of these outputs with room for `capacity` rows.
    fn table(&self, columns: Vec<Column>, capacity: usize) -> Table {
        Table::new(
            columns,
            1 + self.reals.len(),
            self.integers.len() + self.booleans.len(),
            capacity,
        )
    }

    /// Reads every output at `t_s` and appends the row.
    fn sample(&mut self, fmu: &mut Fmu, table: &mut Table, t_s: f64) -> Result<(), Error> {
        let read = fmu
            .get_real(&self.real_vrs, &mut self.reals)
            .and_then(|()| {
                if self.integer_vrs.is_empty() {
                    Ok(())
                } else {
                    fmu.get_integer(&self.integer_vrs, &mut self.integers)
                }
            })
            .and_then(|()| {
                if self.boolean_vrs.is_empty() {
                    Ok(())
                } else {
                    fmu.get_boolean(&self.boolean_vrs, &mut self.booleans)
                }
            });
        read.map_err(|e| failure(fmu, e, t_s))?;
        table.push_row(&[&[t_s], &self.reals], &[&self.integers, &self.booleans]);
        Ok(())
    }
}

/// Where the stepping ended.
struct RunEnd {
    time_s: f64,
    /// Regular steps completed.
    n_steps: u64,
    notes: Vec<String>,
}

/// Steps from the start to the stop time (or to where the FMU terminates), recording t_0, every
/// `steps_per_row` steps and the last point.
fn step_to_stop(
    fmu: &mut Fmu,
    experiment: &Experiment,
    outputs: &mut Outputs,
    table: &mut Table,
) -> Result<RunEnd, Error> {
    let Experiment {
        start_s,
        stop_s,
        step_s,
        steps_per_row,
        ..
    } = *experiment;
    let variable_step = fmu.can_handle_variable_step();
    let mut notes = Vec::new();
    let mut time_s = start_s;
    let mut n: u64 = 0;
    let mut last_recorded = true;
    outputs.sample(fmu, table, time_s)?;
    while !(time_s > stop_s || isclose(time_s, stop_s)) {
        let regular = start_s + (n + 1) as f64 * step_s;
        let mut next = regular;
        if next > stop_s && !isclose(next, stop_s) {
            if !variable_step {
                break;
            }
            next = stop_s;
        }
        match fmu.do_step(time_s, next - time_s) {
            Ok(()) => time_s = next,
            Err(e) if e.status == Status::Discard && fmu.terminated() => {
                time_s = fmu.last_successful_time().unwrap_or(time_s);
                notes.push(format!(
                    "{} ended the simulation at t = {time_s:?} s (fmi2Discard with \
                     fmi2Terminated): {}",
                    fmu.id(),
                    fmu.last_log()
                ));
                outputs.sample(fmu, table, time_s)?;
                last_recorded = true;
                break;
            }
            Err(e) => return Err(failure(fmu, e, time_s)),
        }
        if isclose(time_s, regular) {
            n += 1;
        }
        last_recorded = n.is_multiple_of(steps_per_row);
        if last_recorded {
            outputs.sample(fmu, table, time_s)?;
        }
    }
    if !last_recorded {
        outputs.sample(fmu, table, time_s)?;
    }
    Ok(RunEnd {
        time_s,
        n_steps: n,
        notes,
    })
}

pub fn run(config: &SoloConfig) -> Result<SoloResult, Error> {
    let wall_start = Instant::now();
    let mut fmu = Fmu::open(&label_of(&config.fmu), &config.fmu)?;
    let experiment = Experiment::of(config, &fmu)?;
    let start_values = typed_start_values(config, &fmu)?;
    fmu.instantiate()?;
    initialize(&mut fmu, &experiment, &start_values)?;
    let (mut outputs, columns) = Outputs::of(&fmu);
    let mut table = outputs.table(columns, experiment.rows_capacity());

    let loop_start = Instant::now();
    let end = step_to_stop(&mut fmu, &experiment, &mut outputs, &mut table)?;
    let loop_wall_s = loop_start.elapsed().as_secs_f64();
    let wall_s = wall_start.elapsed().as_secs_f64();
    let summary = SoloSummary {
        fmu: config.fmu.display().to_string(),
        model_identifier: fmu.id().to_owned(),
        start_time_s: experiment.start_s,
        stop_time_s: end.time_s,
        step_s: experiment.step_s,
        output_interval_s: experiment.output_interval_s,
        n_steps: end.n_steps,
        rows: table.rows(),
        start_values: Ordered(start_values),
        loop_wall_s,
        wall_s,
        realtime_factor: if wall_s > 0.0 {
            (end.time_s - experiment.start_s) / wall_s
        } else {
            f64::INFINITY
        },
    };
    Ok(SoloResult {
        summary,
        table,
        notes: end.notes,
    })
}

fn label_of(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "fmu".to_owned())
}

/// Writes `result.csv` (see [`crate::table`] for the numbers) and `summary.json`.
pub fn write_outputs(result: &SoloResult, out_dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(out_dir)
        .map_err(|e| Error::Usage(format!("--out {}: {e}", out_dir.display())))?;
    crate::table::write_atomic(&out_dir.join("result.csv"), |w| result.table.write_csv(w))?;
    let text = crate::json::pretty(&result.summary);
    crate::table::write_atomic(&out_dir.join("summary.json"), |w| {
        w.write_all(text.as_bytes())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_interval_like_fmpy() {
        // fmpy.util.auto_interval of 1, 10, 1874, 60 s.
        assert_eq!(auto_interval(1.0), 0.002);
        assert!((auto_interval(10.0) - 0.02).abs() < 1e-15);
        assert!((auto_interval(1874.0) - 2.0).abs() < 1e-12);
        assert!((auto_interval(60.0) - 0.1).abs() < 1e-15);
        assert!(isclose(1.0, 1.0 + 1e-12) && !isclose(1.0, 1.001));
    }
}
