//! `hevplant-doc`: writes what is generated from HevPlant's variable table.
//!
//! ```text
//! hevplant-doc html OUT.html          # documentation/index.html of HevPlant.fmu
//! hevplant-doc markdown               # the variable table of docs/fmu-interface.md, to stdout
//! hevplant-doc splice DOC.md          # replaces the marked table in DOC.md in place
//! hevplant-doc model-description OUT  # modelDescription.xml (same text as modelDescription/HevPlant.xml)
//! ```

fn main() -> std::process::ExitCode {
    match hev_plant_fmu::docs::prose_html() {
        Ok(prose) => fmi2_build::doc_tool_main(&hev_plant_fmu::INFO, &prose),
        Err(e) => {
            eprintln!("hevplant-doc: error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
