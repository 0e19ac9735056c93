//! The glue's test model `FirstOrder` (shared with the C-ABI tests of `fmi2-export`): its table
//! validates, and its model description and documentation page, committed under
//! `crates/fmi2-export/tests/data/` for `tests/fmu_roundtrip.sh`, are kept in sync with the table
//! exactly as the FMU crates keep `modelDescription/*.xml` in sync (`HEV_BLESS=1` rewrites them).

#[path = "../../fmi2-export/tests/support/first_order.rs"]
#[allow(dead_code)] // the model's behaviour is tested in fmi2-export
mod first_order;

use first_order::INFO;

#[test]
fn the_table_is_valid_and_describes_the_exports() {
    fmi2_build::validate_model_info(&INFO).unwrap();
    let xml = fmi2_build::model_description_xml(&INFO);
    assert!(xml.contains("modelIdentifier=\"FirstOrder\""));
    assert!(xml.contains("<Category name=\"logModel\""));
}

#[test]
fn committed_example_files_match_the_table() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fmi2-export/tests/data");
    let write = fmi2_build::bless_requested();
    fmi2_build::check_or_write_model_description(&INFO, &dir.join("FirstOrder.xml"), write)
        .unwrap();
    let prose =
        "<h2>Model</h2>\n<p>tau dy/dt = k u - y, solved exactly over each communication step.</p>";
    let page = fmi2_build::documentation_html(&INFO, prose);
    fmi2_build::check_or_write_file(&dir.join("FirstOrder.html"), &page, write).unwrap();
}
