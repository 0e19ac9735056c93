//! From the FMU's parameters to a vehicle and a drive cycle: file resolution against the
//! resources folder, the vehicle overrides, and the messages that name what is wrong.

use std::path::{Path, PathBuf};

use hev_physics::cycle::Cycle;
use hev_physics::params::{ParamError, VehicleParams};
use hev_physics::vehicle::Vehicle;

use crate::overrides::{OVERRIDE_COUNT, VEHICLE_OVERRIDES};

/// Folder of the built-in cycles inside the FMU's resources.
pub const CYCLES_DIR: &str = "cycles";

/// Values of the override parameters (0 = not overridden), SI units as in the table.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Overrides {
    /// One value per entry of [`VEHICLE_OVERRIDES`].
    pub values_si: [f64; OVERRIDE_COUNT],
}

impl Overrides {
    /// Nothing overridden.
    pub const NONE: Overrides = Overrides {
        values_si: [0.0; OVERRIDE_COUNT],
    };

    /// Writes the non-zero overrides into `params`; returns the FMU names of those applied.
    pub fn apply(&self, params: &mut VehicleParams) -> Vec<&'static str> {
        let mut applied = Vec::new();
        for (o, &value) in VEHICLE_OVERRIDES.iter().zip(&self.values_si) {
            if value != 0.0 {
                *(o.slot)(params) = value;
                applied.push(o.name);
            }
        }
        applied
    }
}

/// Everything the plant needs from the parameters, read and validated.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// The vehicle, overrides applied.
    pub vehicle: Vehicle,
    /// The drive cycle.
    pub cycle: Cycle,
    /// Where the cycle came from (for the log).
    pub cycle_source: String,
    /// Where the vehicle came from, with the overrides applied (for the log).
    pub vehicle_source: String,
}

/// `text` as a path: absolute as given, relative to the resources folder otherwise.
fn resolve_path(text: &str, resources: Option<&Path>) -> Result<PathBuf, String> {
    let path = Path::new(text);
    if path.is_absolute() {
        return Ok(path.to_path_buf());
    }
    match resources {
        Some(dir) => Ok(dir.join(path)),
        None => Err(format!(
            "'{text}' is relative to the resources folder, but the FMU has no resource location"
        )),
    }
}

/// Whether a `cycle` value is a name (looked up in `resources/cycles`) rather than a path: no
/// path separator and no extension.
fn is_cycle_name(text: &str) -> bool {
    !text.is_empty() && !text.contains(['/', '\\', '.'])
}

/// The CSV file a `cycle` parameter designates.
///
/// A name (`ftp75`, or a spelling [`Cycle::builtin`] accepts such as `FTP-75`) is looked up as
/// `resources/cycles/<name>.csv`; anything else is a path, absolute or relative to the resources
/// folder.
pub fn cycle_file(cycle: &str, resources: Option<&Path>) -> Result<PathBuf, String> {
    let cycle = cycle.trim();
    if cycle.is_empty() {
        return Err("cycle is empty: give a built-in name such as ftp75 or a CSV path".to_owned());
    }
    if !is_cycle_name(cycle) {
        return resolve_path(cycle, resources).map_err(|e| format!("cycle {e}"));
    }
    let Some(dir) = resources.map(|r| r.join(CYCLES_DIR)) else {
        return Err(format!(
            "cycle '{cycle}': built-in cycles are read from the FMU's resources, but it has no resource location"
        ));
    };
    let direct = dir.join(format!("{cycle}.csv"));
    if direct.is_file() {
        return Ok(direct);
    }
    // `FTP-75`, `Udds`: the canonical built-in name, if it is one.
    if let Ok(builtin) = Cycle::builtin(cycle) {
        let canonical = dir.join(format!("{}.csv", builtin.name));
        if canonical.is_file() {
            return Ok(canonical);
        }
    }
    Err(format!(
        "cycle '{cycle}': no such cycle file {} (cycles in the FMU: {})",
        direct.display(),
        available_cycles(&dir)
    ))
}

/// The `*.csv` names in `dir`, sorted, comma-separated (for messages).
fn available_cycles(dir: &Path) -> String {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .filter_map(|e| {
                    let path = e.path();
                    (path.extension()? == "csv")
                        .then(|| path.file_stem()?.to_str().map(str::to_owned))
                        .flatten()
                })
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    if names.is_empty() {
        format!("none in {}", dir.display())
    } else {
        names.join(", ")
    }
}

/// Reads the drive cycle.
pub fn load_cycle(cycle: &str, resources: Option<&Path>) -> Result<(Cycle, String), String> {
    let path = cycle_file(cycle, resources)?;
    let loaded = Cycle::from_csv_path(&path).map_err(|e| format!("cycle '{cycle}': {e}"))?;
    Ok((loaded, path.display().to_string()))
}

/// Reads the vehicle parameters: the compiled-in default for an empty `vehicle_file`, else the
/// file (validated on its own first, so a broken file is reported as such and not as an
/// override problem).
pub fn load_vehicle_params(
    vehicle_file: &str,
    resources: Option<&Path>,
) -> Result<(VehicleParams, String), String> {
    if vehicle_file.trim().is_empty() {
        return Ok((
            VehicleParams::from(Vehicle::default_vehicle()),
            "the built-in default vehicle".to_owned(),
        ));
    }
    let path =
        resolve_path(vehicle_file.trim(), resources).map_err(|e| format!("vehicle_file {e}"))?;
    let vehicle = Vehicle::from_toml_path(&path).map_err(|e| format!("vehicle_file: {e}"))?;
    Ok((VehicleParams::from(vehicle), path.display().to_string()))
}

/// A vehicle-validation error, naming the FMU parameter when an override caused it.
fn vehicle_error(e: ParamError, source: &str, overrides: &Overrides) -> String {
    if let ParamError::Invalid { field, .. } = &e
        && let Some((o, value)) = VEHICLE_OVERRIDES
            .iter()
            .zip(&overrides.values_si)
            .find(|(o, value)| o.field == field && **value != 0.0)
    {
        return format!(
            "parameter {} = {value} is not a valid vehicle value: {e}",
            o.name
        );
    }
    format!("vehicle from {source}: {e}")
}

/// Builds the vehicle (file, then overrides, validated by [`Vehicle::new`]) and reads the cycle.
pub fn resolve(
    cycle: &str,
    vehicle_file: &str,
    overrides: &Overrides,
    resources: Option<&Path>,
) -> Result<Resolved, String> {
    let (mut params, source) = load_vehicle_params(vehicle_file, resources)?;
    let applied = overrides.apply(&mut params);
    let vehicle = Vehicle::new(params).map_err(|e| vehicle_error(e, &source, overrides))?;
    let (cycle, cycle_source) = load_cycle(cycle, resources)?;
    let vehicle_source = if applied.is_empty() {
        source
    } else {
        format!("{source} with {} overridden", applied.join(", "))
    };
    Ok(Resolved {
        vehicle,
        cycle,
        cycle_source,
        vehicle_source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::INFO;
    use fmi2_export::{BaseType, Causality, StartValue};

    #[test]
    fn every_override_parameter_is_in_the_table_with_start_zero() {
        for o in &VEHICLE_OVERRIDES {
            let v = INFO.variable_by_name(o.name).expect("override declared");
            assert_eq!(v.base_type(), BaseType::Real, "{}", v.name);
            assert_eq!(v.causality, Causality::Parameter, "{}", v.name);
            assert_eq!(v.start(), Some(StartValue::Real(0.0)), "{}", v.name);
            assert!(
                v.description.is_some_and(|d| d.contains(o.field)),
                "{} names {}",
                v.name,
                o.field
            );
        }
        let described = INFO
            .variables
            .iter()
            .filter(|v| {
                v.description
                    .is_some_and(|d| d.contains("0 keeps the file's value"))
            })
            .count();
        assert_eq!(described, VEHICLE_OVERRIDES.len());
    }

    #[test]
    fn overrides_reach_the_fields_and_zero_keeps_the_file_value() {
        let mut params = VehicleParams::from(Vehicle::default_vehicle());
        let original = params.clone();
        let mut overrides = Overrides::NONE;
        assert!(overrides.apply(&mut params).is_empty());
        assert_eq!(params, original);
        for (i, o) in VEHICLE_OVERRIDES.iter().enumerate() {
            overrides.values_si[i] = 1.0 + i as f64;
            let _ = o;
        }
        let applied = overrides.apply(&mut params);
        assert_eq!(applied.len(), OVERRIDE_COUNT);
        for (i, o) in VEHICLE_OVERRIDES.iter().enumerate() {
            assert_eq!(*(o.slot)(&mut params), 1.0 + i as f64, "{}", o.field);
        }
    }

    /// The field path of each override is the field its slot writes: a value no field accepts
    /// written through the slot is refused naming that path.
    #[test]
    fn each_override_names_the_field_its_slot_writes() {
        for o in &VEHICLE_OVERRIDES {
            let mut params = VehicleParams::from(Vehicle::default_vehicle());
            *(o.slot)(&mut params) = -1e9;
            match Vehicle::new(params) {
                Err(ParamError::Invalid { field, .. }) => assert_eq!(field, o.field),
                other => panic!("{}: {other:?}", o.field),
            }
        }
    }

    #[test]
    fn cycle_names_and_paths() {
        let dir = tempfile::tempdir().unwrap();
        let cycles = dir.path().join(CYCLES_DIR);
        std::fs::create_dir_all(&cycles).unwrap();
        std::fs::write(cycles.join("udds.csv"), "time_s,speed_mps\n0,0\n1,1\n").unwrap();
        std::fs::write(dir.path().join("mine.csv"), "time_s,speed_mps\n0,0\n2,1\n").unwrap();
        let res = Some(dir.path());
        assert_eq!(cycle_file("udds", res).unwrap(), cycles.join("udds.csv"));
        assert_eq!(cycle_file("UDDS", res).unwrap(), cycles.join("udds.csv"));
        assert_eq!(
            cycle_file("mine.csv", res).unwrap(),
            dir.path().join("mine.csv")
        );
        assert_eq!(
            cycle_file("/abs/x.csv", res).unwrap(),
            PathBuf::from("/abs/x.csv")
        );
        let missing = cycle_file("ftp75", res).unwrap_err();
        assert!(
            missing.contains("ftp75.csv") && missing.contains("udds"),
            "{missing}"
        );
        assert!(cycle_file("", res).is_err());
        assert!(cycle_file("udds", None).unwrap_err().contains("resource"));
        let (c, source) = load_cycle("mine.csv", res).unwrap();
        assert_eq!(c.duration_s(), 2.0);
        assert!(source.ends_with("mine.csv"));
        std::fs::write(dir.path().join("bad.csv"), "time_s,speed_mps\n0,0\n1,x\n").unwrap();
        let bad = load_cycle("bad.csv", res).unwrap_err();
        assert!(bad.contains("bad.csv:3"), "{bad}");
    }

    #[test]
    fn a_bad_override_names_the_parameter_and_the_field() {
        let mut overrides = Overrides::NONE;
        let i = crate::overrides::index_of("coolant_temperature_init").unwrap();
        overrides.values_si[i] = 100.0;
        let dir = tempfile::tempdir().unwrap();
        let e = resolve("x.csv", "", &overrides, Some(dir.path())).unwrap_err();
        assert!(
            e.contains("coolant_temperature_init = 100")
                && e.contains("engine.thermal.initial_coolant_temperature_k"),
            "{e}"
        );
    }

    #[test]
    fn a_broken_vehicle_file_names_file_and_field() {
        let dir = tempfile::tempdir().unwrap();
        let text = hev_physics::params::DEFAULT_VEHICLE_TOML
            .replace("wheelbase_m = 2.70", "wheelbase_m = \"long\"");
        std::fs::write(dir.path().join("v.toml"), text).unwrap();
        let e = load_vehicle_params("v.toml", Some(dir.path())).unwrap_err();
        assert!(e.contains("v.toml") && e.contains("wheelbase_m"), "{e}");
        let e = load_vehicle_params("none.toml", Some(dir.path())).unwrap_err();
        assert!(e.contains("none.toml"), "{e}");
    }
}
