//! `hevcontroller-doc`: writes what is generated from HevController's variable table.
//!
//! ```text
//! hevcontroller-doc html OUT.html          # documentation/index.html of HevController.fmu
//! hevcontroller-doc markdown               # the variable table of docs/fmu-interface.md, to stdout
//! hevcontroller-doc splice DOC.md          # replaces the marked table in DOC.md in place
//! hevcontroller-doc model-description OUT  # modelDescription.xml (same text as modelDescription/HevController.xml)
//! ```

fn main() -> std::process::ExitCode {
    match hev_controller_fmu::docs::prose_html(&hev_controller_fmu::INFO) {
        Ok(prose) => fmi2_build::doc_tool_main(&hev_controller_fmu::INFO, &prose),
        Err(e) => {
            eprintln!("hevcontroller-doc: error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
