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
use crate::fmu::{Causality, Fmu, Kind, Status};
use crate::format::{Json, push_g, push_repr};
use crate::table::{Column, RealFormat, Table};
use crate::values::{self, quoted};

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

#[derive(Debug)]
pub struct SoloResult {
    pub summary: Json,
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

fn repr(x: f64) -> String {
    let mut s = String::new();
    push_repr(&mut s, x);
    s
}

pub fn run(config: &SoloConfig) -> Result<SoloResult, Error> {
    let wall_start = Instant::now();
    let mut fmu = Fmu::open(&label_of(&config.fmu), &config.fmu)?;
    let (de_start, de_stop, de_step, de_tolerance) = fmu.default_experiment();
    let start = config.start_time.or(de_start).unwrap_or(0.0);
    let stop = config.stop_time.or(de_stop).unwrap_or(start + 1.0);
    if !(start.is_finite() && stop.is_finite() && stop > start) {
        return Err(Error::Usage(format!(
            "--stop-time {}: must be after the start time {}",
            repr(stop),
            repr(start)
        )));
    }
    let h = config
        .step
        .or(de_step)
        .unwrap_or_else(|| auto_interval(stop - start));
    if !(h > 0.0 && h.is_finite()) {
        return Err(Error::Usage(format!(
            "--step {}: must be a positive number of seconds",
            repr(h)
        )));
    }
    let interval = config.output_interval.unwrap_or(h);
    let every_f = (interval / h).round_ties_even();
    if !(interval > 0.0 && interval.is_finite())
        || every_f < 1.0
        || (every_f * h - interval).abs() > 1e-9 * interval
    {
        return Err(Error::Usage(format!(
            "--output-interval {} must be a whole multiple of --step {}",
            repr(interval),
            repr(h)
        )));
    }
    let every = every_f as u64;

    // Start values: every name must be a parameter or an input of this FMU.
    let mut typed = values::Values::new();
    for (name, text) in &config.start_values {
        let origin = format!("start value {}", quoted(name));
        let Some(variable) = fmu.variable(name) else {
            return Err(Error::Usage(format!(
                "{origin}: {} has no variable {}",
                fmu.id(),
                quoted(name)
            )));
        };
        if !variable.causality.settable() {
            return Err(Error::Usage(format!(
                "{origin}: {name} is a {} of {}, not a parameter or input",
                variable.causality.name(),
                fmu.id()
            )));
        }
        typed.push((name.clone(), values::parse_value(variable, text, &origin)?));
    }

    fmu.instantiate()?;
    let fail = |fmu: &mut Fmu, e: crate::fmu::CallError, t: f64| {
        fmu.set_failed();
        let mut when = String::new();
        push_g(&mut when, t, 6);
        Error::Cosim(format!(
            "{}: {e} at t = {when} s: {}",
            fmu.id(),
            fmu.last_log()
        ))
    };
    fmu.setup_experiment(de_tolerance, start, Some(stop))
        .map_err(|e| fail(&mut fmu, e, start))?;
    values::apply(&mut fmu, &typed)?;
    fmu.enter_initialization_mode()
        .and_then(|()| fmu.exit_initialization_mode())
        .map_err(|e| fail(&mut fmu, e, start))?;

    // The outputs in model-description order, read per type.
    let mut columns = vec![Column::real("time", 0)];
    let (mut real_vr, mut int_vr, mut bool_vr) = (Vec::new(), Vec::new(), Vec::new());
    let mut int_columns = Vec::new();
    let mut bool_columns = Vec::new();
    for v in fmu.variables() {
        if v.causality != Causality::Output || v.name == "time" {
            continue;
        }
        match v.kind {
            Kind::Real => {
                real_vr.push(v.vr);
                columns.push(Column::real(&v.name, real_vr.len()));
            }
            Kind::Integer | Kind::Enumeration => {
                int_columns.push((columns.len(), int_vr.len()));
                int_vr.push(v.vr);
                columns.push(Column::integer(&v.name, 0));
            }
            Kind::Boolean => {
                bool_columns.push((columns.len(), bool_vr.len()));
                bool_vr.push(v.vr);
                columns.push(Column::integer(&v.name, 0));
            }
            Kind::String => {}
        }
    }
    for &(c, i) in &int_columns {
        columns[c] = Column::integer(&columns[c].name.clone(), i);
    }
    for &(c, i) in &bool_columns {
        columns[c] = Column::integer(&columns[c].name.clone(), int_vr.len() + i);
    }
    let mut reals = vec![0.0; real_vr.len()];
    let mut ints = vec![0i32; int_vr.len()];
    let mut bools = vec![0i32; bool_vr.len()];
    let n_steps_estimate = ((stop - start) / h).ceil().max(0.0) as usize + 1;
    let mut table = Table::new(
        columns,
        1 + reals.len(),
        ints.len() + bools.len(),
        n_steps_estimate / every as usize + 2,
    );
    let mut sample = |fmu: &mut Fmu, table: &mut Table, t: f64| -> Result<(), Error> {
        let r = fmu
            .get_real(&real_vr, &mut reals)
            .and_then(|()| {
                if int_vr.is_empty() {
                    Ok(())
                } else {
                    fmu.get_integer(&int_vr, &mut ints)
                }
            })
            .and_then(|()| {
                if bool_vr.is_empty() {
                    Ok(())
                } else {
                    fmu.get_boolean(&bool_vr, &mut bools)
                }
            });
        r.map_err(|e| fail(fmu, e, t))?;
        table.push_row(&[&[t], &reals], &[&ints, &bools]);
        Ok(())
    };

    let loop_start = Instant::now();
    let variable_step = fmu.can_handle_variable_step();
    let mut notes = Vec::new();
    let mut time = start;
    let mut n: u64 = 0;
    let mut last_recorded = true;
    sample(&mut fmu, &mut table, time)?;
    while !(time > stop || isclose(time, stop)) {
        let regular = start + (n + 1) as f64 * h;
        let mut next = regular;
        if next > stop && !isclose(next, stop) {
            if variable_step {
                next = stop;
            } else {
                break;
            }
        }
        match fmu.do_step(time, next - time) {
            Ok(()) => time = next,
            Err(e) if e.status == Status::Discard && fmu.terminated() => {
                time = fmu.last_successful_time().unwrap_or(time);
                notes.push(format!(
                    "{} ended the simulation at t = {} s (fmi2Discard with fmi2Terminated): {}",
                    fmu.id(),
                    repr(time),
                    fmu.last_log()
                ));
                sample(&mut fmu, &mut table, time)?;
                last_recorded = true;
                break;
            }
            Err(e) => return Err(fail(&mut fmu, e, time)),
        }
        if isclose(time, regular) {
            n += 1;
        }
        last_recorded = n.is_multiple_of(every);
        if last_recorded {
            sample(&mut fmu, &mut table, time)?;
        }
    }
    if !last_recorded {
        sample(&mut fmu, &mut table, time)?;
    }
    let loop_wall = loop_start.elapsed().as_secs_f64();
    let wall = wall_start.elapsed().as_secs_f64();
    let summary = Json::Object(vec![
        ("fmu".into(), Json::Str(config.fmu.display().to_string())),
        ("model_identifier".into(), Json::Str(fmu.id().to_owned())),
        ("start_time_s".into(), Json::Float(start)),
        ("stop_time_s".into(), Json::Float(time)),
        ("step_s".into(), Json::Float(h)),
        ("output_interval_s".into(), Json::Float(interval)),
        ("n_steps".into(), Json::Int(n as i64)),
        ("rows".into(), Json::Int(table.rows() as i64)),
        (
            "start_values".into(),
            Json::Object(
                typed
                    .iter()
                    .map(|(n, v)| (n.clone(), v.to_json()))
                    .collect(),
            ),
        ),
        ("loop_wall_s".into(), Json::Float(loop_wall)),
        ("wall_s".into(), Json::Float(wall)),
        (
            "realtime_factor".into(),
            Json::Float(if wall > 0.0 {
                (time - start) / wall
            } else {
                f64::INFINITY
            }),
        ),
    ]);
    Ok(SoloResult {
        summary,
        table,
        notes,
    })
}

fn label_of(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "fmu".to_owned())
}

/// Writes `result.csv` (Reals with shortest round-trip digits) and `summary.json`.
pub fn write_outputs(result: &SoloResult, out_dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(out_dir)
        .map_err(|e| Error::Usage(format!("--out {}: {e}", out_dir.display())))?;
    crate::table::write_atomic(&out_dir.join("result.csv"), |w| {
        result.table.write_csv(w, RealFormat::Repr)
    })?;
    let text = result.summary.pretty() + "\n";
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
