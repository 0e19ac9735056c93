//! `hevplant-doc`: writes the documentation generated from HevPlant's variable table.
//!
//! ```text
//! hevplant-doc html OUT.html          # documentation/index.html of HevPlant.fmu
//! hevplant-doc markdown               # the variable table of docs/fmu-interface.md, to stdout
//! hevplant-doc splice DOC.md          # replaces the marked table in DOC.md in place
//! hevplant-doc model-description OUT  # modelDescription.xml (same text as modelDescription/HevPlant.xml)
//! ```

use std::path::Path;
use std::process::ExitCode;

use hev_plant_fmu::docs;

fn write(path: &Path, text: &str) -> Result<(), String> {
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn run(args: &[String]) -> Result<(), String> {
    match args {
        [cmd, out] if cmd == "html" => write(Path::new(out), &docs::documentation_page()),
        [cmd] if cmd == "markdown" => {
            print!("{}", docs::markdown_variable_table());
            Ok(())
        }
        [cmd, doc] if cmd == "splice" => {
            let path = Path::new(doc);
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let new = docs::splice_markdown_table(&text).map_err(|e| format!("{doc}: {e}"))?;
            write(path, &new)
        }
        [cmd, out] if cmd == "model-description" => {
            hev_plant_fmu::INFO
                .validate()
                .map_err(|problems| problems.join("\n"))?;
            write(
                Path::new(out),
                &fmi2_export::model_description_xml(&hev_plant_fmu::INFO),
            )
        }
        _ => Err(
            "usage: hevplant-doc html OUT.html | markdown | splice DOC.md | model-description OUT.xml"
                .to_owned(),
        ),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hevplant-doc: {e}");
            ExitCode::FAILURE
        }
    }
}
