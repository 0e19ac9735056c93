//! The build-time side of the FMI 2.0 glue: everything made from an FMU's
//! [`ModelInfo`](fmi2_export::ModelInfo) table that the FMU's binary does not need at run time.
//!
//! - [`model_description_xml`]: `modelDescription.xml` (Co-Simulation), with the built-in unit
//!   registry ([`units`]) for `UnitDefinitions`;
//! - [`validate_model_info`]: the FMI 2.0 rules a table must keep (names, causality and
//!   variability combinations, start values, units); a table with problems is never written;
//! - [`read_back_check`]: the generated description read back with `fmi-schema` (rust-fmi's
//!   parser) must be the table; [`checked_model_description`] is validation, generation and
//!   this check, the one way the doc tools and the sync tests make a description;
//! - [`documentation_html`] and [`coupling_table_html`]: the FMU's `documentation/index.html`,
//!   with the table of the [`PLATFORMS`] it carries binaries for (also spliced into
//!   `docs/fmu-interface.md`: [`markdown_platform_table`]);
//! - [`doc_tool_main`]: the command line of the FMU crates' doc tools (`hevplant-doc`,
//!   `hevcontroller-doc`), which `scripts/build-fmus` runs;
//! - [`check_or_write_model_description`] and [`check_or_write_file`]: the tests that keep the
//!   committed generated files in sync with the tables (`HEV_BLESS=1` rewrites them).
//!
//! The runtime glue, `fmi2-export`, owns the table types and the GUID ([`fmi2_export::guid_of`],
//! checked at `fmi2Instantiate`); this crate depends on it, never the other way round, so no
//! FMU `cdylib` links the XML writer or the checks. See `docs/fmi2-glue.md`.
//!
//! ```
//! use fmi2_export::{ModelInfo, Variable};
//! static VARIABLES: &[Variable] = &[Variable::real("y", 0).output()];
//! static INFO: ModelInfo = ModelInfo::new("Echo", "Echo", "an example", VARIABLES);
//! assert!(fmi2_build::validate_model_info(&INFO).is_ok());
//! assert!(fmi2_build::model_description_xml(&INFO).contains(&INFO.guid()));
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

mod doc_tool;
mod html;
mod platforms;
mod read_back;
mod sync_files;
#[cfg(test)]
mod test_tables;
pub mod units;
mod validate;
mod xml;

pub use doc_tool::{
    doc_tool_main, markdown_begin_marker, markdown_end_marker, markdown_variable_table,
    run_doc_tool, splice_block, splice_markdown_table,
};
pub use html::{coupling_table_html, documentation_html, html_escape};
pub use platforms::{
    PLATFORMS, PLATFORMS_BEGIN_MARKER, PLATFORMS_END_MARKER, Platform, markdown_platform_table,
    platforms_html,
};
pub use read_back::{checked_model_description, read_back_check};
pub use sync_files::{
    BLESS_ENV_VAR, bless_requested, check_or_write_file, check_or_write_model_description,
};
pub use validate::validate_model_info;
pub use xml::{GENERATION_TOOL, initial_unknown_indices, model_description_xml, output_indices};
