//! `modelDescription.xml` generation (FMI 2.0, Co-Simulation only).

use crate::units::{find_display_unit, find_unit};
use fmi2_export::{Causality, Initial, ModelInfo, StartValue, VariableType};
use quick_xml::Writer;
use quick_xml::events::{BytesText, Event};
use std::io;

/// The `generationTool` attribute.
///
/// It names the glue, whose table and GUID the description belongs to: the committed model
/// descriptions are compared byte by byte, and both crates carry the workspace's version.
pub const GENERATION_TOOL: &str = concat!("fmi2-export ", env!("CARGO_PKG_VERSION"), " (Rust)");

/// Formats an `xs:double`: the shortest text that reads back as the same `f64` (`{:?}` gives
/// `1e-7` and `0.5`; xs:double accepts both).
fn xs_double(value: f64) -> String {
    format!("{value:?}")
}

/// The 1-based `ModelVariables` indices of the outputs.
pub fn output_indices(info: &ModelInfo) -> Vec<usize> {
    info.variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect()
}

/// The 1-based indices of `ModelStructure/InitialUnknowns` (FMI 2.0 section 2.2.8): outputs with
/// `initial` approx or calculated, and every calculatedParameter, in index order. (There are no
/// exposed continuous states or derivatives in a Co-Simulation-only FMU.)
pub fn initial_unknown_indices(info: &ModelInfo) -> Vec<usize> {
    info.variables
        .iter()
        .enumerate()
        .filter(|(_, v)| match v.causality {
            Causality::Output => matches!(
                v.effective_initial(),
                Some(Initial::Approx | Initial::Calculated)
            ),
            Causality::CalculatedParameter => true,
            _ => false,
        })
        .map(|(i, _)| i + 1)
        .collect()
}

/// The model description of `info` as an XML document (UTF-8, two-space indent, final newline).
///
/// The table should pass [`crate::validate_model_info`] ([`crate::checked_model_description`]
/// checks both); units that are not found are left out of `UnitDefinitions` (and the result then
/// fails XSD-level checks of importers).
pub fn model_description_xml(info: &ModelInfo) -> String {
    let mut writer = Writer::new_with_indent(Vec::new(), b' ', 2);
    // Writing into a Vec cannot fail; the io::Result only mirrors the generic writer API.
    let result = write_document(&mut writer, info);
    debug_assert!(result.is_ok(), "writing to a Vec failed: {result:?}");
    let mut text = String::from_utf8(writer.into_inner()).unwrap_or_default();
    text.push('\n');
    text
}

fn write_document(w: &mut Writer<Vec<u8>>, info: &ModelInfo) -> io::Result<()> {
    w.get_mut()
        .extend_from_slice(b"<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let guid = info.guid();
    let mut root = w.create_element("fmiModelDescription").with_attributes([
        ("fmiVersion", "2.0"),
        ("modelName", info.model_name),
        ("guid", guid.as_str()),
        ("description", info.description),
    ]);
    for (name, value) in [
        ("author", info.author),
        ("version", info.version),
        ("copyright", info.copyright),
        ("license", info.license),
    ] {
        if let Some(value) = value {
            root = root.with_attribute((name, value));
        }
    }
    root = root.with_attribute(("generationTool", GENERATION_TOOL));
    if let Some(date) = info.generation_date_and_time {
        root = root.with_attribute(("generationDateAndTime", date));
    }
    root.with_attributes([
        (
            "variableNamingConvention",
            info.naming_convention.xml_name(),
        ),
        ("numberOfEventIndicators", "0"),
    ])
    .write_inner_content(|w| {
        write_co_simulation(w, info)?;
        write_units(w, info)?;
        write_log_categories(w, info)?;
        write_default_experiment(w, info)?;
        write_variables(w, info)?;
        write_model_structure(w, info)
    })?;
    Ok(())
}

fn flag(value: bool) -> &'static str {
    if value { "true" } else { "false" }
}

fn write_co_simulation(w: &mut Writer<Vec<u8>>, info: &ModelInfo) -> io::Result<()> {
    let c = info.capabilities;
    w.create_element("CoSimulation")
        .with_attributes([
            ("modelIdentifier", info.model_identifier),
            ("needsExecutionTool", "false"),
            (
                "canHandleVariableCommunicationStepSize",
                flag(c.can_handle_variable_communication_step_size),
            ),
            ("canInterpolateInputs", "false"),
            ("maxOutputDerivativeOrder", "0"),
            ("canRunAsynchronuously", "false"), // sic: the attribute's spelling in the FMI 2.0 XSD
            ("canBeInstantiatedOnlyOncePerProcess", "false"),
            ("canNotUseMemoryManagementFunctions", "true"),
            ("canGetAndSetFMUstate", flag(c.can_get_and_set_fmu_state)),
            ("canSerializeFMUstate", flag(c.can_serialize_fmu_state)),
            ("providesDirectionalDerivative", "false"),
        ])
        .write_empty()?;
    Ok(())
}

/// Units in first-use order, each with the display units that variables use.
fn used_units(info: &ModelInfo) -> Vec<(&'static str, Vec<&'static str>)> {
    let mut units: Vec<(&'static str, Vec<&'static str>)> = Vec::new();
    for v in info.variables {
        if let VariableType::Real {
            unit: Some(unit),
            display_unit,
            ..
        } = v.kind
        {
            let position = match units.iter().position(|(u, _)| *u == unit) {
                Some(p) => p,
                None => {
                    units.push((unit, Vec::new()));
                    units.len() - 1
                }
            };
            if let Some(d) = display_unit
                && !units[position].1.contains(&d)
            {
                units[position].1.push(d);
            }
        }
    }
    units
}

fn write_units(w: &mut Writer<Vec<u8>>, info: &ModelInfo) -> io::Result<()> {
    let units = used_units(info);
    if units.is_empty() {
        return Ok(());
    }
    w.create_element("UnitDefinitions")
        .write_inner_content(|w| {
            for (name, display_units) in &units {
                let Some(def) = find_unit(info, name) else {
                    continue;
                };
                w.create_element("Unit")
                    .with_attribute(("name", *name))
                    .write_inner_content(|w| {
                        let exponents: Vec<(&str, String)> = def
                            .exponents
                            .non_zero()
                            .into_iter()
                            .map(|(k, e)| (k, e.to_string()))
                            .collect();
                        let mut base = w.create_element("BaseUnit");
                        for (k, e) in &exponents {
                            base = base.with_attribute((*k, e.as_str()));
                        }
                        let (factor, offset) = (xs_double(def.factor), xs_double(def.offset));
                        if def.factor != 1.0 {
                            base = base.with_attribute(("factor", factor.as_str()));
                        }
                        if def.offset != 0.0 {
                            base = base.with_attribute(("offset", offset.as_str()));
                        }
                        base.write_empty()?;
                        for d in display_units {
                            let Some((dname, dfactor, doffset)) = find_display_unit(def, d) else {
                                continue;
                            };
                            let (dfactor, doffset_text) = (xs_double(dfactor), xs_double(doffset));
                            let mut element = w
                                .create_element("DisplayUnit")
                                .with_attributes([("name", dname), ("factor", dfactor.as_str())]);
                            if doffset != 0.0 {
                                element = element.with_attribute(("offset", doffset_text.as_str()));
                            }
                            element.write_empty()?;
                        }
                        Ok(())
                    })?;
            }
            Ok(())
        })?;
    Ok(())
}

fn write_log_categories(w: &mut Writer<Vec<u8>>, info: &ModelInfo) -> io::Result<()> {
    w.create_element("LogCategories").write_inner_content(|w| {
        for c in info.all_log_categories() {
            w.create_element("Category")
                .with_attributes([("name", c.name), ("description", c.description)])
                .write_empty()?;
        }
        Ok(())
    })?;
    Ok(())
}

fn write_default_experiment(w: &mut Writer<Vec<u8>>, info: &ModelInfo) -> io::Result<()> {
    let Some(d) = info.default_experiment else {
        return Ok(());
    };
    let values: Vec<(&str, String)> = [
        ("startTime", d.start_time),
        ("stopTime", d.stop_time),
        ("tolerance", d.tolerance),
        ("stepSize", d.step_size),
    ]
    .into_iter()
    .filter_map(|(k, v)| v.map(|v| (k, xs_double(v))))
    .collect();
    let mut element = w.create_element("DefaultExperiment");
    for (k, v) in &values {
        element = element.with_attribute((*k, v.as_str()));
    }
    element.write_empty()?;
    Ok(())
}

fn write_variables(w: &mut Writer<Vec<u8>>, info: &ModelInfo) -> io::Result<()> {
    w.create_element("ModelVariables")
        .write_inner_content(|w| {
            for (index, v) in info.variables.iter().enumerate() {
                // ModelStructure refers to variables by position: show it to the reader.
                w.write_event(Event::Comment(BytesText::new(&format!(
                    " index {} ",
                    index + 1
                ))))?;
                let vr = v.value_reference.to_string();
                let mut element = w
                    .create_element("ScalarVariable")
                    .with_attributes([("name", v.name), ("valueReference", vr.as_str())]);
                if let Some(d) = v.description {
                    element = element.with_attribute(("description", d));
                }
                element = element.with_attributes([
                    ("causality", v.causality.xml_name()),
                    ("variability", v.variability.xml_name()),
                ]);
                // Written explicitly where FMI allows it, so a reader need not know the defaults.
                if let Some(initial) = v.effective_initial() {
                    element = element.with_attribute(("initial", initial.xml_name()));
                }
                element.write_inner_content(|w| write_type_element(w, v))?;
            }
            Ok(())
        })?;
    Ok(())
}

fn write_type_element(w: &mut Writer<Vec<u8>>, v: &fmi2_export::Variable) -> io::Result<()> {
    let (unit, display_unit) = v.kind.units();
    let (min, max) = v.kind.bounds_text(xs_double);
    let mut attributes: Vec<(&str, String)> = [
        ("unit", unit.map(str::to_owned)),
        ("displayUnit", display_unit.map(str::to_owned)),
        ("min", min),
        ("max", max),
    ]
    .into_iter()
    .filter_map(|(name, value)| Some((name, value?)))
    .collect();
    match v.start() {
        Some(StartValue::Real(x)) => attributes.push(("start", xs_double(x))),
        Some(StartValue::Integer(x)) => attributes.push(("start", x.to_string())),
        Some(StartValue::Boolean(x)) => attributes.push(("start", flag(x).to_owned())),
        Some(StartValue::String(x)) => attributes.push(("start", x.to_owned())),
        None => {}
    }
    let mut element = w.create_element(v.base_type().xml_name());
    for (k, value) in &attributes {
        element = element.with_attribute((*k, value.as_str()));
    }
    element.write_empty()?;
    Ok(())
}

fn write_model_structure(w: &mut Writer<Vec<u8>>, info: &ModelInfo) -> io::Result<()> {
    let outputs = output_indices(info);
    let initial_unknowns = initial_unknown_indices(info);
    w.create_element("ModelStructure")
        .write_inner_content(|w| {
            for (element, indices) in [
                ("Outputs", &outputs),
                ("InitialUnknowns", &initial_unknowns),
            ] {
                if indices.is_empty() {
                    continue;
                }
                w.create_element(element).write_inner_content(|w| {
                    for index in indices.iter() {
                        let index = index.to_string();
                        w.create_element("Unknown")
                            .with_attribute(("index", index.as_str()))
                            .write_empty()?;
                    }
                    Ok(())
                })?;
            }
            Ok(())
        })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_tables::VARS;

    #[test]
    fn structure_indices_follow_the_rules() {
        let info = ModelInfo::new("M", "M", "", VARS);
        assert_eq!(output_indices(&info), vec![5, 6, 7]);
        // The constant output has initial=exact: not an initial unknown. k_db is.
        assert_eq!(initial_unknown_indices(&info), vec![3, 5, 7]);
    }

    #[test]
    fn document_has_the_expected_pieces() {
        let info = ModelInfo::new("M", "M", "d", VARS);
        let xml = model_description_xml(&info);
        assert!(
            xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription")
        );
        assert!(xml.contains(&format!("guid=\"{}\"", info.guid())));
        assert!(xml.contains("canRunAsynchronuously=\"false\""));
        assert!(
            xml.contains("description=\"gain &lt;&amp;&gt; &quot;quoted&quot;\""),
            "{xml}"
        );
        assert!(xml.contains("<BaseUnit m=\"1\" s=\"-1\"/>"), "{xml}");
        assert!(xml.contains("<DisplayUnit name=\"km/h\" factor=\"3.6\"/>"));
        assert!(xml.contains("<DisplayUnit name=\"degC\" factor=\"1.0\" offset=\"-273.15\"/>"));
        assert!(xml.contains("<Real start=\"0.1\"/>"));
        // Inputs and the independent variable carry no initial attribute.
        assert!(xml.contains(
            "name=\"u\" valueReference=\"3\" causality=\"input\" variability=\"continuous\">"
        ));
        assert!(xml.contains("name=\"time\" valueReference=\"0\" causality=\"independent\" variability=\"continuous\">"));
        let unit_one = xml.find("<Unit name=\"1\">").expect("unit 1");
        assert!(
            xml[unit_one..].starts_with("<Unit name=\"1\">\n      <BaseUnit/>"),
            "{xml}"
        );
        assert!(xml.ends_with("</fmiModelDescription>\n"));
    }
}
