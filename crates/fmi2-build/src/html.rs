//! `documentation/index.html`: a self-contained page generated from the table.

use crate::xml::GENERATION_TOOL;
use fmi2_export::{ModelInfo, StartValue, Variable, VariableType};
use std::fmt::Write as _;

/// Escapes text for HTML element content and attribute values.
pub fn html_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

fn start_text(start: Option<StartValue>) -> String {
    match start {
        Some(StartValue::Real(x)) => format!("{x:?}"),
        Some(StartValue::Integer(x)) => x.to_string(),
        Some(StartValue::Boolean(x)) => x.to_string(),
        Some(StartValue::String(x)) => format!("\"{x}\""),
        None => String::new(),
    }
}

/// The documentation page: title, description, GUID, default experiment, the variable table
/// (name, causality, variability, type, unit, start, min/max, description) grouped by causality in
/// table order, the log categories, then `extra_html` (model-provided prose, inserted verbatim).
///
/// ```
/// use fmi2_build::documentation_html;
/// use fmi2_export::{ModelInfo, Variable};
/// static VARS: &[Variable] = &[Variable::real("y", 0).output().describe("the <output>")];
/// let page = documentation_html(&ModelInfo::new("M", "Model", "A model", VARS), "<p>Prose.</p>");
/// assert!(page.contains("the &lt;output&gt;") && page.contains("<p>Prose.</p>"));
/// ```
pub fn documentation_html(info: &ModelInfo, extra_html: &str) -> String {
    let mut h = String::new();
    let title = html_escape(info.model_name);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n<style>\n\
         body {{ font-family: sans-serif; margin: 2em; max-width: 75em; }}\n\
         table {{ border-collapse: collapse; width: 100%; margin-bottom: 1.5em; }}\n\
         th, td {{ border: 1px solid #bbb; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }}\n\
         th {{ background: #eee; }}\ncode {{ font-size: 95%; }}\n</style>\n</head>\n<body>\n"
    );
    let _ = writeln!(h, "<h1>{title}</h1>");
    let _ = writeln!(h, "<p>{}</p>", html_escape(info.description));
    let _ = writeln!(
        h,
        "<p>FMI 2.0 Co-Simulation, model identifier <code>{}</code>, GUID <code>{}</code>{}.</p>",
        html_escape(info.model_identifier),
        info.guid(),
        info.version
            .map(|v| format!(", version {}", html_escape(v)))
            .unwrap_or_default()
    );
    if let Some(d) = info.default_experiment {
        let parts: Vec<String> = [
            ("start time", d.start_time, "s"),
            ("stop time", d.stop_time, "s"),
            ("step size", d.step_size, "s"),
            ("tolerance", d.tolerance, ""),
        ]
        .iter()
        .filter_map(|(k, v, unit)| v.map(|v| format!("{k} {v} {unit}").trim_end().to_owned()))
        .collect();
        let _ = writeln!(h, "<p>Default experiment: {}.</p>", parts.join(", "));
    }
    let _ = writeln!(h, "<h2>Variables</h2>");
    let groups = [
        ("Parameters", "parameter"),
        ("Calculated parameters", "calculatedParameter"),
        ("Inputs", "input"),
        ("Outputs", "output"),
        ("Local variables", "local"),
        ("Independent variable", "independent"),
    ];
    for (heading, causality) in groups {
        let members: Vec<_> = info
            .variables
            .iter()
            .filter(|v| v.causality.xml_name() == causality)
            .collect();
        if members.is_empty() {
            continue;
        }
        let _ = writeln!(h, "<h3>{heading}</h3>");
        let _ = writeln!(
            h,
            "<table>\n<tr><th>Name</th><th>Causality</th><th>Variability</th><th>Type</th><th>Unit</th>\
             <th>Start</th><th>Range</th><th>Value ref.</th><th>Description</th></tr>"
        );
        for v in members {
            let unit = unit_text(v, |u, d| format!("{u} (shown in {d})"));
            let (min, max) = v.kind.bounds_text(|x| format!("{x:?}"));
            let range = range_text(min, max);
            let _ = writeln!(
                h,
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
                 <td>{}</td><td>{}</td></tr>",
                html_escape(v.name),
                v.causality.xml_name(),
                v.variability.xml_name(),
                v.base_type(),
                html_escape(&unit),
                html_escape(&start_text(v.start())),
                html_escape(&range),
                v.value_reference,
                html_escape(v.description.unwrap_or(""))
            );
        }
        let _ = writeln!(h, "</table>");
    }
    let _ = writeln!(
        h,
        "<h2>Log categories</h2>\n<table>\n<tr><th>Category</th><th>Contents</th></tr>"
    );
    for c in info.all_log_categories() {
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td></tr>",
            html_escape(c.name),
            html_escape(c.description)
        );
    }
    let _ = writeln!(h, "</table>");
    if !extra_html.is_empty() {
        let _ = writeln!(h, "{extra_html}");
    }
    let _ = writeln!(
        h,
        "<hr>\n<p><small>Generated by {}.</small></p>\n</body>\n</html>",
        html_escape(GENERATION_TOOL)
    );
    h
}

/// The unit column (of this page and of the markdown table): `unit`, with its display unit as `with_display` writes the two.
pub(crate) fn unit_text(v: &Variable, with_display: impl Fn(&str, &str) -> String) -> String {
    match v.kind.units() {
        (Some(u), Some(d)) => with_display(u, d),
        (Some(u), None) => u.to_owned(),
        _ => String::new(),
    }
}

fn range_text(min: Option<String>, max: Option<String>) -> String {
    match (min, max) {
        (None, None) => String::new(),
        (lo, hi) => format!(
            "[{}, {}]",
            lo.unwrap_or_else(|| "-inf".into()),
            hi.unwrap_or_else(|| "inf".into())
        ),
    }
}

/// The variables of another FMU's `modelDescription.xml`: its model name and (name, causality)
/// of each variable, for [`coupling_table_html`]. Read with fmi-schema, as the importers read it.
fn partner_variables(partner_xml: &str) -> Result<(String, Vec<(String, String)>), String> {
    use std::str::FromStr;
    let md = fmi_schema::fmi2::Fmi2ModelDescription::from_str(partner_xml)
        .map_err(|e| format!("model description: {e}"))?;
    let variables = md
        .model_variables
        .variables
        .iter()
        .map(|v| (v.name.clone(), v.causality.to_string()))
        .collect();
    Ok((md.model_name, variables))
}

/// A wiring table for coupling this FMU with a partner FMU whose model description is
/// `partner_xml`: variables are coupled by name, an output of one to the input of the same name
/// of the other. Fails when `partner_xml` cannot be read or no variable couples.
pub fn coupling_table_html(own: &ModelInfo, partner_xml: &str) -> Result<String, String> {
    use fmi2_export::Causality;

    let (partner, theirs) = partner_variables(partner_xml)?;
    let mut rows = Vec::new();
    for v in own.variables {
        let wanted = match v.causality {
            Causality::Input => "output",
            Causality::Output => "input",
            _ => continue,
        };
        if theirs.iter().any(|(n, c)| n == v.name && c == wanted) {
            let (from, to) = if v.causality == Causality::Input {
                (
                    format!("{partner}.{}", v.name),
                    format!("{}.{}", own.model_name, v.name),
                )
            } else {
                (
                    format!("{}.{}", own.model_name, v.name),
                    format!("{partner}.{}", v.name),
                )
            };
            let unit = match v.kind {
                VariableType::Real { unit, .. } => unit.unwrap_or(""),
                _ => "",
            };
            rows.push(format!(
                "<tr><td><code>{}</code></td><td><code>{}</code></td><td>{}</td><td>{}</td></tr>",
                html_escape(&from),
                html_escape(&to),
                v.base_type(),
                html_escape(unit)
            ));
        }
    }
    if rows.is_empty() {
        return Err(format!(
            "no variable of {} couples with {partner}",
            own.model_name
        ));
    }
    Ok(format!(
        "<table>\n<tr><th>From (output)</th><th>To (input)</th><th>Type</th><th>Unit</th></tr>\n{}\n</table>",
        rows.join("\n")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2_export::Variable;

    static VARS: &[Variable] = &[
        Variable::real("u", 0).input().start_real(0.0).unit("m"),
        Variable::real("y", 1).output().unit("s"),
        Variable::real("z", 2).output(),
    ];

    #[test]
    fn the_coupling_table_pairs_outputs_with_inputs_of_the_same_name() {
        static PARTNER: &[Variable] = &[
            Variable::real("u", 0).output(),
            Variable::real("y", 1).input().start_real(0.0),
            Variable::real("z", 2).output(),
        ];
        let partner = &crate::xml::model_description_xml(&ModelInfo::new("P", "P", "", PARTNER));
        let table = coupling_table_html(&ModelInfo::new("M", "M", "", VARS), partner).unwrap();
        assert!(
            table.contains("<code>P.u</code></td><td><code>M.u</code>"),
            "{table}"
        );
        assert!(
            table.contains("<code>M.y</code></td><td><code>P.y</code>"),
            "{table}"
        );
        assert!(!table.contains("M.z"), "two outputs do not couple");
        let lonely = &crate::xml::model_description_xml(&ModelInfo::new("Q", "Q", "", &[]));
        assert!(coupling_table_html(&ModelInfo::new("M", "M", "", VARS), lonely).is_err());
        assert!(coupling_table_html(&ModelInfo::new("M", "M", "", VARS), "<a").is_err());
    }
}
