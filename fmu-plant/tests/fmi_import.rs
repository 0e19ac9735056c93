//! HevPlant through a third-party Rust importer: rust-fmi (`fmi` crate) unzips the FMU, parses its
//! model description, loads `binaries/linux64/HevPlant.so` and drives it over the C ABI.
//!
//! The FMU is `HEV_PLANT_FMU` when that variable names one (e.g. `dist/HevPlant.fmu` from
//! `scripts/build-fmus`); otherwise it is packaged here from the cdylib cargo built for this test
//! run, the table's model description and the data files, so the test always checks the current
//! code.

use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::traits::{FmiImport, FmiStatus};
use hev_plant_fmu::INFO;

/// Log lines of every instance, as (instance name, level, message).
static LOG: OnceLock<Mutex<Vec<(String, log::Level, String)>>> = OnceLock::new();

struct Recorder;

impl log::Log for Recorder {
    fn enabled(&self, _: &log::Metadata<'_>) -> bool {
        true
    }
    fn log(&self, record: &log::Record<'_>) {
        // rust-fmi forwards the FMU's logger calls with the instance name as the target.
        if let Some(lines) = LOG.get()
            && let Ok(mut lines) = lines.lock()
        {
            lines.push((
                record.target().to_owned(),
                record.level(),
                record.args().to_string(),
            ));
        }
    }
    fn flush(&self) {}
}

fn install_logger() {
    if LOG.set(Mutex::new(Vec::new())).is_ok() {
        log::set_boxed_logger(Box::new(Recorder)).expect("no other logger");
        log::set_max_level(log::LevelFilter::Trace);
    }
}

fn messages_of(instance: &str) -> Vec<(log::Level, String)> {
    LOG.get()
        .map(|m| {
            m.lock()
                .map(|lines| {
                    lines
                        .iter()
                        .filter(|(name, _, _)| name == instance)
                        .map(|(_, level, text)| (*level, text.clone()))
                        .collect()
                })
                .unwrap_or_default()
        })
        .unwrap_or_default()
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

/// The cdylib of this crate for the profile of this test binary
/// (`target/<profile>/deps/<test>` -> `target/<profile>/libhev_plant_fmu.so`). Cargo builds only
/// the rlib for integration tests, so the cdylib is built here (a no-op when it is up to date).
fn cdylib() -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>");
    let target_dir = profile_dir.parent().expect("target directory");
    let profile = match profile_dir.file_name().and_then(|n| n.to_str()) {
        Some("debug") => "dev",
        Some(name) => name,
        None => panic!("unexpected test binary location {}", exe.display()),
    };
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = std::process::Command::new(cargo)
        .args([
            "build",
            "--quiet",
            "--lib",
            "-p",
            "fmu-plant",
            "--profile",
            profile,
        ])
        .arg("--target-dir")
        .arg(target_dir)
        .current_dir(workspace())
        .status()
        .expect("run cargo build for the cdylib");
    assert!(
        status.success(),
        "cargo build of the fmu-plant cdylib failed"
    );
    let lib = profile_dir.join("libhev_plant_fmu.so");
    assert!(lib.is_file(), "{} was not built", lib.display());
    lib
}

/// The FMU as bytes: `HEV_PLANT_FMU`, or packaged from this build.
fn fmu_bytes() -> Vec<u8> {
    if let Some(path) = std::env::var_os("HEV_PLANT_FMU") {
        return std::fs::read(&path)
            .unwrap_or_else(|e| panic!("HEV_PLANT_FMU={}: {e}", Path::new(&path).display()));
    }
    let root = workspace();
    let mut buffer = Cursor::new(Vec::new());
    {
        let mut zip = zip::ZipWriter::new(&mut buffer);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        let mut add = |name: &str, bytes: &[u8]| {
            zip.start_file(name, options).expect("zip entry");
            zip.write_all(bytes).expect("zip write");
        };
        add(
            "modelDescription.xml",
            fmi2_build::model_description_xml(&INFO).as_bytes(),
        );
        add(
            "binaries/linux64/HevPlant.so",
            &std::fs::read(cdylib()).expect("read the cdylib"),
        );
        for entry in std::fs::read_dir(root.join("data/cycles")).expect("data/cycles") {
            let path = entry.expect("dir entry").path();
            if path.extension().is_some_and(|e| e == "csv") {
                let name = path.file_name().and_then(|n| n.to_str()).expect("name");
                add(
                    &format!("resources/cycles/{name}"),
                    &std::fs::read(&path).expect("cycle"),
                );
            }
        }
        add(
            "resources/vehicle/default.toml",
            &std::fs::read(root.join("data/vehicle/default.toml")).expect("vehicle"),
        );
        zip.finish().expect("zip finish");
    }
    buffer.into_inner()
}

fn import() -> Fmi2Import {
    install_logger();
    static FMU: OnceLock<Vec<u8>> = OnceLock::new();
    let bytes = FMU.get_or_init(fmu_bytes).clone();
    fmi::import::new::<_, Fmi2Import>(Cursor::new(bytes)).expect("rust-fmi imports HevPlant.fmu")
}

fn vr(import: &Fmi2Import, name: &str) -> u32 {
    import
        .model_description()
        .model_variable_by_name(name)
        .unwrap_or_else(|_| panic!("{name} in the model description"))
        .value_reference
}

/// Instantiated, experiment set up, initialized with the given string parameters.
fn initialized(
    import: &Fmi2Import,
    name: &str,
    strings: &[(&str, &str)],
) -> Result<InstanceCS, fmi::fmi2::Fmi2Error> {
    let mut inst = import
        .instantiate_cs(name, false, true)
        .expect("instantiate");
    Common::setup_experiment(&mut inst, None, 0.0, None)?;
    for (variable, value) in strings {
        let text = std::ffi::CString::new(*value).expect("no NUL");
        Common::set_string(&mut inst, &[vr(import, variable)], &[text])?;
    }
    Common::enter_initialization_mode(&mut inst)?;
    Common::exit_initialization_mode(&mut inst)?;
    Ok(inst)
}

fn reals(import: &Fmi2Import, inst: &mut InstanceCS, names: &[&str]) -> Vec<f64> {
    let vrs: Vec<u32> = names.iter().map(|n| vr(import, n)).collect();
    let mut values = vec![0.0; vrs.len()];
    Common::get_real(inst, &vrs, &mut values).expect("get_real");
    values
}

/// Steps from `t0` to `t1` with step `h` (t in whole multiples of h from 0).
fn step(inst: &mut InstanceCS, t0: f64, t1: f64, h: f64) -> f64 {
    let first = (t0 / h).round() as usize;
    let last = (t1 / h).round() as usize;
    for k in first..last {
        inst.do_step(k as f64 * h, h, true).expect("do_step");
    }
    last as f64 * h
}

#[test]
fn the_model_description_is_the_tables() {
    let import = import();
    let md = import.model_description();
    assert_eq!(md.guid, INFO.guid());
    assert_eq!(md.model_name, "HevPlant");
    assert_eq!(
        md.co_simulation
            .as_ref()
            .map(|cs| cs.model_identifier.as_str()),
        Some("HevPlant")
    );
    assert_eq!(md.num_variables(), INFO.variables.len());
}

#[test]
fn drives_the_start_of_the_ftp75_with_default_inputs() {
    let import = import();
    let mut inst = initialized(&import, "drive", &[]).expect("initialize");
    let names = [
        "vehicle_speed",
        "reference_speed",
        "soc",
        "fuel_mass",
        "distance",
        "coolant_temperature",
        "vehicle_mass",
        "cycle_duration",
    ];
    let at_rest = reals(&import, &mut inst, &names);
    assert_eq!(&at_rest[..2], &[0.0, 0.0], "at rest after initialization");
    assert_eq!(at_rest[2], 0.55, "soc = soc_init");
    assert_eq!(at_rest[3], 0.0, "no fuel burnt yet");
    assert!((at_rest[5] - 293.15).abs() < 1e-9, "cold start");
    assert!((at_rest[6] - 1547.84).abs() < 0.01, "default test mass");
    assert_eq!(at_rest[7], 1874.0, "FTP-75 duration");

    // The FTP-75 idles for 20 s and then accelerates; step through its first 45 s.
    let mut fuel = 0.0;
    let mut worst_error_m_per_s: f64 = 0.0;
    let mut t = 0.0;
    while t < 45.0 - 1e-9 {
        t = step(&mut inst, t, t + 1.0, 0.05);
        let v = reals(&import, &mut inst, &names);
        assert!(v[3] >= fuel, "fuel mass never decreases");
        fuel = v[3];
        assert!((0.0..=1.0).contains(&v[2]), "soc {} in [0, 1]", v[2]);
        worst_error_m_per_s = worst_error_m_per_s.max((v[1] - v[0]).abs());
    }
    let v = reals(&import, &mut inst, &names);
    assert!(v[1] > 5.0, "the cycle is moving at 45 s: {} m/s", v[1]);
    assert!(
        worst_error_m_per_s < 1.0 / 3.6 * 3.0,
        "speed follows the reference within 3 km/h, worst {worst_error_m_per_s} m/s"
    );
    assert!(
        v[4] > 50.0 && fuel > 0.0,
        "distance {} m, fuel {fuel} kg",
        v[4]
    );
    let mut gear = [0];
    Common::get_integer(&mut inst, &[vr(&import, "gear")], &mut gear).expect("gear");
    assert!(gear[0] >= 1, "in gear while driving");
    let mut engine_on = [0];
    Common::get_boolean(&mut inst, &[vr(&import, "engine_on")], &mut engine_on).expect("bool");
    assert_eq!(engine_on[0], 1, "tsr = 1 drives with the engine");
    Common::terminate(&mut inst).expect("terminate");
}

#[test]
fn a_restored_state_continues_like_the_uninterrupted_run() {
    let import = import();
    let mut inst = initialized(&import, "state", &[("cycle", "udds")]).expect("initialize");
    let names = [
        "vehicle_speed",
        "soc",
        "fuel_mass",
        "slip_rear",
        "coolant_temperature",
    ];
    let h = 0.1;
    // 50 steps from `t` with a changing input (the saved state must include the run only): the
    // outputs after each step, and the time reached.
    let run_on = |inst: &mut InstanceCS, mut t: f64| {
        let mut outputs = Vec::new();
        for k in 0..50 {
            let tsr = if k < 25 { 1.0 } else { 0.4 };
            Common::set_real(inst, &[vr(&import, "tsr")], &[tsr]).expect("tsr");
            t = step(inst, t, t + h, h);
            outputs.push(reals(&import, inst, &names));
        }
        (outputs, t)
    };
    let t = step(&mut inst, 0.0, 30.0, h);
    let saved = inst.get_fmu_state().expect("get state");
    let blob = inst.serialize_fmu_state(&saved).expect("serialize");
    let (reference, t) = run_on(&mut inst, t);
    // Restore the copy in the same instance ...
    Common::set_real(&mut inst, &[vr(&import, "tsr")], &[1.0]).expect("tsr");
    inst.set_fmu_state(&saved).ok().expect("set state");
    let (again, t2) = run_on(&mut inst, 30.0);
    assert_eq!(reference, again, "restored copy continues bit for bit");
    assert!((t - t2).abs() < 1e-12);

    // ... and the serialized state in a fresh instance.
    let mut other = import
        .instantiate_cs("state-copy", false, true)
        .expect("instantiate");
    let restored = other.deserialize_fmu_state(&blob).expect("deserialize");
    other.set_fmu_state(&restored).ok().expect("set state");
    let (third, _) = run_on(&mut other, 30.0);
    assert_eq!(reference, third, "deserialized state continues bit for bit");
}

#[test]
fn a_missing_cycle_fails_initialization_with_the_file_named() {
    let import = import();
    let result = initialized(&import, "missing-cycle", &[("cycle", "no/such/cycle.csv")]);
    assert!(
        matches!(result, Err(fmi::fmi2::Fmi2Error::Error)),
        "fmi2ExitInitializationMode returns fmi2Error"
    );
    let lines = messages_of("missing-cycle");
    assert!(
        lines
            .iter()
            .any(|(level, m)| *level == log::Level::Error && m.contains("no/such/cycle.csv")),
        "an error line names the file: {lines:?}"
    );
}

#[test]
fn nan_input_is_rejected_and_the_instance_stays_usable() {
    let import = import();
    let mut inst = initialized(&import, "nan", &[]).expect("initialize");
    let tsr = vr(&import, "tsr");
    assert!(Common::set_real(&mut inst, &[tsr], &[f64::NAN]).is_err());
    assert!(
        Common::set_real(&mut inst, &[tsr], &[2.5]).is_err(),
        "above max"
    );
    assert_eq!(reals(&import, &mut inst, &["tsr"]), vec![1.0]);
    step(&mut inst, 0.0, 1.0, 0.5);
    let lines = messages_of("nan");
    assert!(
        lines.iter().any(|(_, m)| m.contains("tsr = NaN rejected")),
        "{lines:?}"
    );
}
