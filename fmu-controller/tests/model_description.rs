//! `modelDescription/HevController.xml` is generated from the variable table and committed; this
//! test fails when they drift (regenerate with `HEV_BLESS=1 cargo test -p fmu-controller`).

use std::path::PathBuf;

use hev_controller_fmu::INFO;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn model_description_matches_the_variable_table() {
    let path = repo().join("modelDescription").join("HevController.xml");
    fmi2_export::check_or_write_model_description(&INFO, &path, fmi2_export::bless_requested())
        .unwrap();
}

#[test]
fn variable_table_is_valid_and_names_are_unique() {
    INFO.validate().unwrap();
    let mut names: Vec<&str> = INFO.variables.iter().map(|v| v.name).collect();
    names.sort();
    let before = names.len();
    names.dedup();
    assert_eq!(before, names.len());
}
