//! Documentation generated from a variable table, shared by every FMU crate: the markdown
//! variable table of `docs/fmu-interface.md` (spliced between marker lines) and the `*-doc`
//! command-line tools that write `modelDescription.xml`, `documentation/index.html` and that
//! table.

use std::fmt::Write as _;
use std::path::Path;

use crate::html::{documentation_html, unit_text};
use crate::read_back::checked_model_description;
use fmi2_export::{ModelInfo, StartValue, Variable};

/// Marker line before the generated table of `info` in a markdown document.
pub fn markdown_begin_marker(info: &ModelInfo) -> String {
    format!(
        "<!-- BEGIN {} variables: generated from the variable table, do not edit -->",
        info.model_identifier
    )
}

/// Marker line after the generated table.
pub fn markdown_end_marker(info: &ModelInfo) -> String {
    format!("<!-- END {} variables -->", info.model_identifier)
}

fn start_text(v: &Variable) -> String {
    match v.start() {
        Some(StartValue::Real(x)) => format!("{x}"),
        Some(StartValue::Integer(x)) => x.to_string(),
        Some(StartValue::Boolean(x)) => x.to_string(),
        Some(StartValue::String(s)) => format!("`\"{s}\"`"),
        None => String::new(),
    }
}

fn range_text(min: Option<String>, max: Option<String>) -> String {
    match (min, max) {
        (Some(lo), Some(hi)) => format!("[{lo}, {hi}]"),
        _ => String::new(),
    }
}

fn unit_and_range(v: &Variable) -> (String, String) {
    let (min, max) = v.kind.bounds_text(|x| x.to_string());
    (
        unit_text(v, |u, d| format!("{u} ({d})")),
        range_text(min, max),
    )
}

/// Escapes text for a markdown table cell (pipes split cells, angle brackets read as HTML).
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The variable table of `info` as markdown, between its marker lines (inclusive).
pub fn markdown_variable_table(info: &ModelInfo) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "{}", markdown_begin_marker(info));
    let _ = writeln!(
        md,
        "| name | causality | type | unit (display) | start | range | description |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for v in info.variables {
        let (unit, range) = unit_and_range(v);
        let causality = match (v.causality.xml_name(), v.variability.xml_name()) {
            ("parameter", var) | ("calculatedParameter", var) => {
                format!("{} ({var})", v.causality.xml_name())
            }
            (c, _) => c.to_owned(),
        };
        let _ = writeln!(
            md,
            "| `{}` | {} | {} | {} | {} | {} | {} |",
            v.name,
            causality,
            v.base_type(),
            cell(&unit),
            cell(&start_text(v)),
            cell(&range),
            cell(v.description.unwrap_or(""))
        );
    }
    let _ = writeln!(md, "{}", markdown_end_marker(info));
    md
}

/// `document` with the text between `info`'s marker lines (inclusive) replaced by the current
/// table, or an error when the markers are missing.
pub fn splice_markdown_table(info: &ModelInfo, document: &str) -> Result<String, String> {
    splice_block(
        document,
        &markdown_begin_marker(info),
        &markdown_end_marker(info),
        &markdown_variable_table(info),
    )
}

/// `document` with the text from the line `begin_marker` to the line `end_marker` (inclusive)
/// replaced by `block` (which carries the markers itself), or an error when a marker is missing.
pub fn splice_block(
    document: &str,
    begin_marker: &str,
    end_marker: &str,
    block: &str,
) -> Result<String, String> {
    let begin = document
        .find(begin_marker)
        .ok_or_else(|| format!("marker line not found: {begin_marker}"))?;
    let end_start = document[begin..]
        .find(end_marker)
        .map(|i| begin + i)
        .ok_or_else(|| format!("marker line not found: {end_marker}"))?;
    let mut end = end_start + end_marker.len();
    if document[end..].starts_with('\n') {
        end += 1;
    }
    Ok(format!("{}{block}{}", &document[..begin], &document[end..]))
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The subcommands of an FMU crate's doc tool (`args` without the program name):
///
/// ```text
/// html OUT.html              documentation/index.html (the table plus `prose_html`)
/// markdown                   the markdown variable table, to stdout
/// splice DOC.md              replaces the marked table in DOC.md in place
/// model-description OUT.xml  modelDescription.xml
/// ```
pub fn run_doc_tool(info: &ModelInfo, prose_html: &str, args: &[String]) -> Result<(), String> {
    match args {
        [cmd, out] if cmd == "html" => write(Path::new(out), &documentation_html(info, prose_html)),
        [cmd] if cmd == "markdown" => {
            print!("{}", markdown_variable_table(info));
            Ok(())
        }
        [cmd, doc] if cmd == "splice" => {
            let path = Path::new(doc);
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            write(
                path,
                &splice_markdown_table(info, &text).map_err(|e| format!("{doc}: {e}"))?,
            )
        }
        [cmd, out] if cmd == "model-description" => {
            write(Path::new(out), &checked_model_description(info)?)
        }
        _ => Err(
            "usage: html OUT.html | markdown | splice DOC.md | model-description OUT.xml"
                .to_owned(),
        ),
    }
}

/// `main` of an FMU crate's doc tool: runs [`run_doc_tool`] on the process arguments.
pub fn doc_tool_main(info: &ModelInfo, prose_html: &str) -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run_doc_tool(info, prose_html, &args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{}-doc: {e}", info.model_identifier);
            std::process::ExitCode::FAILURE
        }
    }
}
