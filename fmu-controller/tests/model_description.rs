//! `modelDescription/HevController.xml` and the controller's variable table in
//! `docs/fmu-interface.md` are generated from the variable table and committed; these tests fail
//! when they drift (regenerate with `HEV_BLESS=1 cargo test -p fmu-controller`).

use std::path::PathBuf;

use hev_control::Mode;
use hev_controller_fmu::INFO;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn model_description_matches_the_variable_table() {
    let path = repo().join("modelDescription").join("HevController.xml");
    fmi2_build::check_or_write_model_description(&INFO, &path, fmi2_build::bless_requested())
        .unwrap();
}

#[test]
fn interface_doc_table_matches_the_variable_table() {
    let path = repo().join("docs").join("fmu-interface.md");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let expected = fmi2_build::splice_markdown_table(&INFO, &text)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    fmi2_build::check_or_write_file(&path, &expected, fmi2_build::bless_requested()).unwrap();
}

#[test]
fn variable_table_is_valid_and_names_are_unique() {
    fmi2_build::validate_model_info(&INFO).unwrap();
    let mut names: Vec<&str> = INFO.variables.iter().map(|v| v.name).collect();
    names.sort();
    let before = names.len();
    names.dedup();
    assert_eq!(before, names.len());
}

#[test]
fn the_rule_outputs_are_the_controllers_rules_in_order() {
    let expected: Vec<String> = hev_control::RULES
        .iter()
        .map(|r| format!("rule_active_{r}"))
        .collect();
    let names: Vec<&str> = hev_controller_fmu::rule_outputs()
        .iter()
        .map(|(name, _)| *name)
        .collect();
    assert_eq!(names, expected);
}

#[test]
fn the_strategy_range_and_description_cover_every_strategy() {
    let v = INFO
        .variables
        .iter()
        .find(|v| v.name == "strategy")
        .expect("strategy");
    let description = v.description.expect("described");
    for s in hev_control::Strategy::ALL {
        assert!(
            description.contains(&format!("{} ", s as i32)),
            "{description}: {s:?}"
        );
    }
    assert!(hev_control::Strategy::try_from(hev_control::Strategy::ALL.len() as i32).is_err());
}

#[test]
fn the_documentation_page_shows_the_wiring_and_names_no_project_file() {
    let prose = hev_controller_fmu::docs::prose_html(&INFO).expect("the plant's description reads");
    let page = fmi2_build::documentation_html(&INFO, &prose);
    for v in INFO.variables {
        assert!(
            page.contains(&format!("<code>{}</code>", v.name)),
            "{}",
            v.name
        );
    }
    for wire in [
        "HevPlant.torque_demand",
        "HevPlant.tsr",
        "HevController.tsf",
    ] {
        assert!(page.contains(wire), "{wire}");
    }
    assert!(!page.contains("docs/"), "no project file is named");
}

#[test]
fn the_documentation_page_links_the_project() {
    let prose = hev_controller_fmu::docs::prose_html(&INFO).expect("the plant's description reads");
    assert!(prose.contains(&format!(
        "<a href=\"{0}\">{0}</a>",
        env!("CARGO_PKG_REPOSITORY")
    )));
    assert!(!env!("CARGO_PKG_REPOSITORY").is_empty());
}

#[test]
fn the_mode_output_lists_the_modes_of_the_physics() {
    let description = INFO.variable_by_name("mode").and_then(|v| v.description);
    let description = description.expect("a described mode output");
    assert!(description.contains(&Mode::code_list()), "{description}");
}
