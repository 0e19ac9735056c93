//! The committed files generated from the variable table stay in sync with it, and the table
//! keeps the facts it is built on.
//!
//! `HEV_BLESS=1 cargo test -p fmu-plant --test generated_files` rewrites
//! `modelDescription/HevPlant.xml` and the variable table in `docs/fmu-interface.md`; review and
//! commit the diff.

use std::path::PathBuf;

use fmi2_build::{
    bless_requested, check_or_write_file, check_or_write_model_description, validate_model_info,
};
use fmi2_export::StartValue;
use hev_physics::Vehicle;
use hev_physics::cycle::Cycle;
use hev_physics::mode::Mode;
use hev_plant_fmu::INFO;
use hev_plant_fmu::docs::splice_markdown_table;

fn workspace_file(relative: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join(relative)
}

#[test]
fn model_description_is_up_to_date() {
    let path = workspace_file("modelDescription/HevPlant.xml");
    if let Err(e) = check_or_write_model_description(&INFO, &path, bless_requested()) {
        panic!("{e}");
    }
}

#[test]
fn interface_doc_table_is_up_to_date() {
    let path = workspace_file("docs/fmu-interface.md");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let expected =
        splice_markdown_table(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if let Err(e) = check_or_write_file(&path, &expected, bless_requested()) {
        panic!("{e}");
    }
}

#[test]
fn the_table_validates() {
    if let Err(problems) = validate_model_info(&INFO) {
        panic!("invalid table:\n{}", problems.join("\n"));
    }
}

#[test]
fn tsf_starts_at_the_default_vehicles_static_front_share() {
    let veh = Vehicle::default_vehicle();
    let tsf = INFO.variable_by_name("tsf").and_then(|v| v.start());
    assert_eq!(tsf, Some(StartValue::Real(veh.chassis.static_front_share)));
    assert_eq!(
        veh.transfer_case.default_tsf,
        veh.chassis.static_front_share
    );
}

#[test]
fn the_default_experiment_is_the_ftp75() {
    let ftp = Cycle::builtin("ftp75").expect("built-in ftp75");
    let experiment = INFO.default_experiment.expect("default experiment");
    assert_eq!(experiment.start_time, Some(0.0));
    assert_eq!(experiment.stop_time, Some(ftp.duration_s()));
    assert_eq!(experiment.step_size, Some(0.01));
    let cycle = INFO.variable_by_name("cycle").and_then(|v| v.start());
    assert_eq!(cycle, Some(StartValue::String("ftp75")));
}

#[test]
fn the_mode_output_lists_the_modes_of_the_physics() {
    let description = INFO.variable_by_name("mode").and_then(|v| v.description);
    let description = description.expect("a described mode output");
    assert!(description.contains(&Mode::code_list()), "{description}");
}
