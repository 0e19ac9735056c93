//! The JSON format: the documented example, round trips, and every validation error naming the
//! file and the table.

use std::collections::BTreeMap;
use std::path::Path;

use hev_tables::{
    Axis, FORMAT, FORMAT_VERSION, FileError, Provenance, Table, TableError, TableProblem, TableSet,
    names,
};
use proptest::prelude::*;

#[path = "support/scratch_dir.rs"]
mod scratch_dir;
use scratch_dir::ScratchDir;

fn provenance() -> Provenance {
    let mut grid = BTreeMap::new();
    grid.insert(
        "soc".to_owned(),
        serde_json::json!({"min": 0.4, "max": 0.7, "points": 61}),
    );
    Provenance {
        cycle: "ftp75".into(),
        problem: "concurrent".into(),
        grid,
        dp_cost: 1.2345,
        dp_cost_unit: "kg".into(),
        tool: "hevdp".into(),
        tool_version: "0.1.0".into(),
        notes: Some("test".into()),
    }
}

fn sample_set() -> TableSet {
    let mut set = TableSet::new(provenance());
    set.insert(
        names::SOC_DESIRED_BY_TORQUE,
        Table::new(
            "soc_desired",
            "1",
            "desired SOC by torque demand",
            vec![Axis::new("torque_demand", "N*m", vec![-500.0, 0.0, 500.0])],
            vec![0.66, 0.6, 0.5],
        )
        .expect("valid 1-D table"),
    );
    set.insert(
        names::SLIP_DESIRED_BY_TORQUE_SOC,
        Table::new(
            "slip_desired",
            "1",
            "desired slip by torque demand and SOC",
            vec![
                Axis::new("torque_demand", "N*m", vec![0.0, 1000.0]),
                Axis::new("soc", "1", vec![0.4, 0.55, 0.7]),
            ],
            vec![0.0, 0.0, 0.0, 0.04, 0.035, 0.03],
        )
        .expect("valid 2-D table"),
    );
    set
}

/// A valid file's JSON, to be broken in one place by each error test.
fn sample_json() -> serde_json::Value {
    serde_json::from_str(&sample_set().to_json_pretty()).expect("own output is JSON")
}

fn parse(value: &serde_json::Value) -> Result<TableSet, TableError> {
    let text = serde_json::to_string_pretty(value).expect("serialisable");
    TableSet::from_json_str(&text, "tables.json")
}

fn parse_err(value: &serde_json::Value) -> TableError {
    match parse(value) {
        Ok(set) => panic!("should fail: {set:?}"),
        Err(error) => error,
    }
}

/// The problem of an `InvalidTable` error, after checking it names the file and the table.
fn table_problem(error: TableError, table: &str) -> TableProblem {
    let message = error.to_string();
    assert!(message.starts_with("tables.json: "), "{message}");
    assert!(message.contains(&format!("table '{table}'")), "{message}");
    match error {
        TableError::InvalidTable {
            file,
            table: t,
            problem,
        } => {
            assert_eq!((file.as_str(), t.as_str()), ("tables.json", table));
            problem
        }
        other => panic!("expected InvalidTable, got {other:?}"),
    }
}

// --- the documented format ---------------------------------------------------------------------

#[test]
fn the_example_in_docs_tables_md_loads() {
    let doc_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/tables.md");
    let doc = std::fs::read_to_string(&doc_path).expect("docs/tables.md");
    let start = doc.find("```json\n").expect("a json block") + "```json\n".len();
    let length = doc[start..].find("```").expect("closed json block");
    let set = TableSet::from_json_str(&doc[start..start + length], "docs/tables.md")
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(set.format, FORMAT);
    assert_eq!(set.version, FORMAT_VERSION);
    assert_eq!(set.provenance.cycle, "ftp75");
    let soc = set
        .get_with_axes(names::SOC_DESIRED_BY_TORQUE, &["torque_demand"])
        .expect("1-D table");
    assert_eq!(soc.eval_1d(0.0), 0.6);
    let slip = set
        .get_with_axes(names::SLIP_DESIRED_BY_TORQUE_SOC, &["torque_demand", "soc"])
        .expect("2-D table");
    assert_eq!(slip.eval_2d(1000.0, 0.55), 0.035);
}

#[test]
fn new_sets_carry_the_current_format_and_version() {
    let set = TableSet::new(provenance());
    assert_eq!((set.format.as_str(), set.version), (FORMAT, FORMAT_VERSION));
    assert_eq!(set.source(), "(in memory)");
    assert!(set.validate().is_ok());
}

#[test]
fn json_round_trip_is_exact() {
    let set = sample_set();
    let text = set.to_json_pretty();
    let loaded = TableSet::from_json_str(&text, "round-trip").expect("own output loads");
    assert_eq!(loaded, set);
    assert_eq!(loaded.source(), "round-trip");
    assert_eq!(
        loaded.to_json_pretty(),
        text,
        "writing again gives the same text"
    );
}

#[test]
fn a_byte_order_mark_is_ignored() {
    let text = format!("\u{feff}{}", sample_set().to_json_pretty());
    let set = TableSet::from_json_str(&text, "bom.json").expect("BOM tolerated");
    assert_eq!(set, sample_set());
}

#[test]
fn notes_are_optional() {
    let mut json = sample_json();
    json["provenance"]
        .as_object_mut()
        .expect("object")
        .remove("notes");
    let set = parse(&json).expect("notes may be left out");
    assert_eq!(set.provenance.notes, None);
    assert!(!set.to_json_pretty().contains("notes"));
}

#[test]
fn save_and_load_round_trip() {
    let scratch = ScratchDir::new("hev-tables-save");
    let path = scratch.0.join("tables.json");
    let set = sample_set();
    set.save(&path).expect("save");
    let loaded = TableSet::load(&path).expect("load");
    assert_eq!(loaded, set);
    assert_eq!(loaded.source(), path.display().to_string());
}

#[test]
fn save_refuses_an_invalid_set() {
    let scratch = ScratchDir::new("hev-tables-save-invalid");
    let path = scratch.0.join("bad.json");
    let mut set = sample_set();
    set.tables
        .get_mut(names::SOC_DESIRED_BY_TORQUE)
        .expect("table")
        .values
        .push(1.0);
    let error = set.save(&path).expect_err("invalid");
    assert!(error.to_string().contains("bad.json"), "{error}");
    assert!(!path.exists(), "nothing written");
}

// --- file errors ----------------------------------------------------------------------------------

#[test]
fn file_errors_name_the_path() {
    let scratch = ScratchDir::new("hev-tables-files");
    // (crate hev-files tests each way a file fails to be read)
    let missing = scratch.0.join("missing.json");
    let error = TableSet::load(&missing).expect_err("missing");
    assert!(
        matches!(error, TableError::File(FileError::NotFound { .. })),
        "{error:?}"
    );
    assert!(error.to_string().contains("missing.json"), "{error}");

    let binary = scratch.0.join("binary.json");
    std::fs::write(&binary, b"{\"format\": \"\xff\xfe\"}").expect("write");
    let error = TableSet::load(&binary).expect_err("not utf-8");
    assert!(
        matches!(error, TableError::NotText { offset: 12, .. }),
        "{error:?}"
    );

    let truncated = scratch.0.join("truncated.json");
    std::fs::write(
        &truncated,
        "{\"format\": \"hev-tables\",\n \"version\": 1,\n",
    )
    .expect("write");
    let message = TableSet::load(&truncated)
        .expect_err("truncated")
        .to_string();
    for needle in ["truncated.json", "line 3"] {
        assert!(message.contains(needle), "{message}");
    }
}

// --- format and version ---------------------------------------------------------------------------

#[test]
fn wrong_format_is_rejected() {
    let mut json = sample_json();
    json["format"] = "csv-tables".into();
    let error = parse_err(&json);
    assert!(matches!(error, TableError::WrongFormat { .. }), "{error:?}");
    assert_eq!(
        error.to_string(),
        "tables.json: format is 'csv-tables', expected 'hev-tables'"
    );
}

#[test]
fn unsupported_version_says_which_is_supported() {
    for version in [0u64, 3, 99] {
        let mut json = sample_json();
        json["version"] = version.into();
        let error = parse_err(&json);
        assert!(
            matches!(error, TableError::UnsupportedVersion { found, supported: 2, oldest: 1, .. } if found == version),
            "{error:?}"
        );
        assert!(
            error.to_string().contains("reads versions 1 to 2"),
            "{error}"
        );
    }
}

#[test]
fn a_newer_version_is_reported_as_such_even_if_its_layout_differs() {
    let text = r#"{"format": "hev-tables", "version": 3, "layout": "something new"}"#;
    let error = TableSet::from_json_str(text, "v3.json").expect_err("v3");
    assert!(
        matches!(error, TableError::UnsupportedVersion { found: 3, .. }),
        "{error:?}"
    );
}

#[test]
fn validate_checks_format_and_version_of_a_set_built_in_code() {
    let mut set = sample_set();
    set.version = 3;
    assert!(matches!(
        set.validate(),
        Err(TableError::UnsupportedVersion { found: 3, .. })
    ));
    let mut set = sample_set();
    set.format = "x".into();
    assert!(matches!(
        set.validate(),
        Err(TableError::WrongFormat { .. })
    ));
}

// --- structure (serde errors with line and column) ------------------------------------------------

#[test]
fn missing_required_fields_are_reported_with_line_and_column() {
    let removals: [(&[&str], &str); 6] = [
        (&[], "provenance"),
        (&[], "tables"),
        (&["provenance"], "dp_cost"),
        (&["tables", names::SOC_DESIRED_BY_TORQUE], "values"),
        (&["tables", names::SOC_DESIRED_BY_TORQUE], "unit"),
        (
            &["tables", names::SOC_DESIRED_BY_TORQUE, "axes", "0"],
            "breakpoints",
        ),
    ];
    for (path, field) in removals {
        let mut json = sample_json();
        let mut node = &mut json;
        for key in path {
            node = match key.parse::<usize>() {
                Ok(index) => &mut node[index],
                Err(_) => &mut node[*key],
            };
        }
        node.as_object_mut().expect("object").remove(field);
        let error = parse_err(&json);
        assert!(
            matches!(error, TableError::Json { .. }),
            "{field}: {error:?}"
        );
        let message = error.to_string();
        assert!(
            message.starts_with("tables.json: ")
                && message.contains(&format!("missing field `{field}`"))
                && message.contains(" line ")
                && message.contains(" column "),
            "{message}"
        );
    }
}

#[test]
fn missing_format_or_version_is_a_missing_field() {
    for field in ["format", "version"] {
        let mut json = sample_json();
        json.as_object_mut().expect("object").remove(field);
        let message = parse_err(&json).to_string();
        assert!(
            message.contains(&format!("missing field `{field}`")),
            "{message}"
        );
    }
}

#[test]
fn unknown_fields_are_rejected() {
    let mut json = sample_json();
    json["tables"][names::SOC_DESIRED_BY_TORQUE]["axes"][0]["breakpoint"] =
        serde_json::json!([0.0, 1.0]);
    let message = parse_err(&json).to_string();
    assert!(message.contains("unknown field `breakpoint`"), "{message}");
}

#[test]
fn wrong_types_and_bad_json_are_reported_with_line() {
    let mut json = sample_json();
    json["tables"][names::SOC_DESIRED_BY_TORQUE]["values"] = serde_json::json!(["high", 1, 2]);
    let message = parse_err(&json).to_string();
    for needle in ["invalid type", " line "] {
        assert!(message.contains(needle), "{message}");
    }

    for text in [
        "",
        "{",
        "[1, 2]",
        "{\"format\": \"hev-tables\", \"version\": 1,}",
        "NaN",
    ] {
        let error = TableSet::from_json_str(text, "bad.json").expect_err(text);
        assert!(
            matches!(error, TableError::Json { .. }),
            "{text:?}: {error:?}"
        );
        assert!(error.to_string().starts_with("bad.json: "), "{error}");
    }
}

#[test]
fn numbers_beyond_f64_are_rejected() {
    let text = sample_set().to_json_pretty().replace("0.66", "1e999");
    let error = TableSet::from_json_str(&text, "big.json").expect_err("1e999");
    let message = error.to_string();
    for needle in ["number out of range", " line "] {
        assert!(message.contains(needle), "{message}");
    }
}

// --- table validation -------------------------------------------------------------------------------

#[test]
fn an_axis_needs_two_breakpoints() {
    for breakpoints in [serde_json::json!([]), serde_json::json!([1.0])] {
        let mut json = sample_json();
        json["tables"][names::SOC_DESIRED_BY_TORQUE]["axes"][0]["breakpoints"] =
            breakpoints.clone();
        json["tables"][names::SOC_DESIRED_BY_TORQUE]["values"] =
            serde_json::json!(vec![0.5; breakpoints.as_array().map_or(0, Vec::len)]);
        let problem = table_problem(parse_err(&json), names::SOC_DESIRED_BY_TORQUE);
        assert!(
            matches!(&problem, TableProblem::TooFewBreakpoints { axis, .. } if axis == "torque_demand"),
            "{problem:?}"
        );
    }
}

#[test]
fn breakpoints_must_increase_strictly() {
    for (breakpoints, index) in [([0.0, 0.0, 1.0], 1), ([0.0, 2.0, 1.0], 2)] {
        let mut json = sample_json();
        json["tables"][names::SOC_DESIRED_BY_TORQUE]["axes"][0]["breakpoints"] =
            serde_json::json!(breakpoints);
        let error = parse_err(&json);
        let message = error.to_string();
        let problem = table_problem(error, names::SOC_DESIRED_BY_TORQUE);
        assert!(
            matches!(problem, TableProblem::BreakpointsNotIncreasing { index: i, .. } if i == index),
            "{problem:?}"
        );
        assert!(message.contains("torque_demand"), "{message}");
    }
}

#[test]
fn value_count_must_match_the_axes() {
    let mut json = sample_json();
    json["tables"][names::SLIP_DESIRED_BY_TORQUE_SOC]["values"] =
        serde_json::json!([0.0, 0.0, 0.0, 0.04, 0.035]);
    let error = parse_err(&json);
    let message = error.to_string();
    let problem = table_problem(error, names::SLIP_DESIRED_BY_TORQUE_SOC);
    assert!(
        matches!(
            problem,
            TableProblem::ValueCount {
                expected: 6,
                found: 5,
                ..
            }
        ),
        "{problem:?}"
    );
    assert!(message.contains("2 x 3"), "{message}");
}

#[test]
fn a_version_1_table_needs_an_axis_and_every_table_at_most_eight() {
    let mut json = sample_json();
    json["version"] = 1.into();
    json["tables"][names::SOC_DESIRED_BY_TORQUE]["axes"] = serde_json::json!([]);
    json["tables"][names::SOC_DESIRED_BY_TORQUE]["values"] = serde_json::json!([1.0]);
    let problem = table_problem(parse_err(&json), names::SOC_DESIRED_BY_TORQUE);
    assert_eq!(problem, TableProblem::NoAxes);
    // Version 2 holds it: a constant.
    json["version"] = 2.into();
    let set = TableSet::from_json_str(&json.to_string(), "t.json").expect("a v2 constant");
    assert_eq!(
        set.get(names::SOC_DESIRED_BY_TORQUE).unwrap().eval(&[]),
        1.0
    );
    // A constant has exactly one value.
    json["tables"][names::SOC_DESIRED_BY_TORQUE]["values"] = serde_json::json!([1.0, 2.0]);
    let problem = table_problem(parse_err(&json), names::SOC_DESIRED_BY_TORQUE);
    assert!(
        matches!(
            problem,
            TableProblem::ValueCount {
                expected: 1,
                found: 2,
                ..
            }
        ),
        "{problem:?}"
    );

    let axes: Vec<Axis> = (0..9)
        .map(|i| Axis::new(format!("x{i}"), "1", vec![0.0, 1.0]))
        .collect();
    let error = Table::new("y", "1", "too many", axes, vec![0.0; 512]).expect_err("9 axes");
    assert!(
        matches!(
            error,
            TableError::InvalidTable {
                problem: TableProblem::TooManyAxes { count: 9, max: 8 },
                ..
            }
        ),
        "{error:?}"
    );
}

#[test]
fn axis_names_must_be_present_and_distinct() {
    let mut json = sample_json();
    json["tables"][names::SLIP_DESIRED_BY_TORQUE_SOC]["axes"][1]["name"] = "torque_demand".into();
    let problem = table_problem(parse_err(&json), names::SLIP_DESIRED_BY_TORQUE_SOC);
    assert!(
        matches!(problem, TableProblem::DuplicateAxis { .. }),
        "{problem:?}"
    );

    let mut json = sample_json();
    json["tables"][names::SLIP_DESIRED_BY_TORQUE_SOC]["axes"][1]["name"] = " ".into();
    let problem = table_problem(parse_err(&json), names::SLIP_DESIRED_BY_TORQUE_SOC);
    assert_eq!(problem, TableProblem::EmptyAxisName { index: 1 });
}

#[test]
fn an_empty_table_name_is_rejected() {
    let mut json = sample_json();
    let table = json["tables"][names::SOC_DESIRED_BY_TORQUE].clone();
    json["tables"][""] = table;
    let error = parse_err(&json);
    assert!(
        matches!(error, TableError::EmptyTableName { .. }),
        "{error:?}"
    );
}

#[test]
fn non_finite_numbers_are_rejected_in_code_built_tables() {
    let axis = |points: Vec<f64>| vec![Axis::new("x", "1", points)];
    let error = Table::new("y", "1", "", axis(vec![0.0, f64::NAN]), vec![0.0, 1.0])
        .expect_err("NaN breakpoint");
    assert!(
        matches!(
            error,
            TableError::InvalidTable {
                problem: TableProblem::NonFiniteBreakpoint { index: 1, .. },
                ..
            }
        ),
        "{error:?}"
    );
    let error = Table::new("y", "1", "", axis(vec![0.0, 1.0]), vec![0.0, f64::INFINITY])
        .expect_err("infinite value");
    assert!(
        matches!(
            &error,
            TableError::InvalidTable { file, table, problem: TableProblem::NonFiniteValue { index: 1, .. } }
                if file == "(in memory)" && table == "y"
        ),
        "{error:?}"
    );

    let mut set = sample_set();
    set.provenance.dp_cost = f64::NAN;
    assert!(matches!(
        set.validate(),
        Err(TableError::InvalidProvenance { .. })
    ));
}

// --- lookup by name ---------------------------------------------------------------------------------

#[test]
fn a_missing_table_lists_the_available_ones() {
    let set = parse(&sample_json()).expect("valid");
    let error = set
        .get(names::SOC_DESIRED_BY_TORQUE_SLIP)
        .expect_err("absent");
    assert!(
        matches!(error, TableError::MissingTable { .. }),
        "{error:?}"
    );
    assert_eq!(
        error.to_string(),
        format!(
            "tables.json: no table '{}'; the file has: {}, {}",
            names::SOC_DESIRED_BY_TORQUE_SLIP,
            names::SLIP_DESIRED_BY_TORQUE_SOC,
            names::SOC_DESIRED_BY_TORQUE
        )
    );
    let empty = TableSet::new(provenance());
    assert!(
        empty
            .get("x")
            .expect_err("none")
            .to_string()
            .ends_with("the file has: none")
    );
}

#[test]
fn get_with_axes_checks_names_and_order() {
    let set = parse(&sample_json()).expect("valid");
    let table = set
        .get_with_axes(names::SLIP_DESIRED_BY_TORQUE_SOC, &["torque_demand", "soc"])
        .expect("right axes");
    assert_eq!(table.ndim(), 2);
    let error = set
        .get_with_axes(names::SLIP_DESIRED_BY_TORQUE_SOC, &["soc", "torque_demand"])
        .expect_err("swapped");
    assert_eq!(
        error.to_string(),
        "tables.json: table 'slip_desired_by_torque_soc' has axes [torque_demand, soc], \
         expected [soc, torque_demand]"
    );
}

// --- robustness -------------------------------------------------------------------------------------

proptest! {
    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
        let _ = TableSet::from_json_str(&text, "fuzz.json");
    }

    #[test]
    fn json_like_text_never_panics(
        body in "[\\[\\]{}:,\"0-9a-z_. \\-e]{0,200}",
    ) {
        let text = format!("{{\"format\": \"hev-tables\", \"version\": 1, {body}");
        let _ = TableSet::from_json_str(&text, "fuzz.json");
    }

    #[test]
    fn a_perturbed_valid_file_never_panics(position in 0usize..2000, byte in any::<u8>()) {
        let mut bytes = sample_set().to_json_pretty().into_bytes();
        let index = position % bytes.len();
        bytes[index] = byte;
        let text = String::from_utf8_lossy(&bytes);
        if let Ok(set) = TableSet::from_json_str(&text, "fuzz.json") {
            prop_assert!(set.validate().is_ok());
        }
    }
}
