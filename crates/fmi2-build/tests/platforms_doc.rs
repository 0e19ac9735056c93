//! The platform table of `docs/fmu-interface.md` is the one generated from [`PLATFORMS`]:
//! `HEV_BLESS=1 cargo test -p fmi2-build --test platforms_doc` rewrites it; review and commit.
//!
//! [`PLATFORMS`]: fmi2_build::PLATFORMS

use std::path::PathBuf;

use fmi2_build::{
    PLATFORMS_BEGIN_MARKER, PLATFORMS_END_MARKER, bless_requested, check_or_write_file,
    markdown_platform_table, splice_block,
};

#[test]
fn interface_doc_platform_table_is_up_to_date() {
    let path = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/fmu-interface.md"
    ));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let expected = splice_block(
        &text,
        PLATFORMS_BEGIN_MARKER,
        PLATFORMS_END_MARKER,
        &markdown_platform_table(),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if let Err(e) = check_or_write_file(&path, &expected, bless_requested()) {
        panic!("{e}");
    }
}
