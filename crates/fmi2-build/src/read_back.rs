//! The generated model description read back with `fmi-schema`, the model-description parser of
//! rust-fmi (the importer of the project's native master and of the plant's Rust FMU test).
//!
//! fmi-schema reads strictly (an attribute or element its FMI 2.0 model does not know is an
//! error), so this catches a description a Rust importer would refuse, and it checks that what
//! it reads is the table. It is not an XSD validation: it does not check value ranges, the
//! order of attributes or the unit and type definitions against the schema; `validate` checks
//! the table against those rules and `tests/fmu_roundtrip.sh` of fmi2-export runs the XSD.

use std::str::FromStr;

use fmi_schema::fmi2::{Fmi2ModelDescription, ScalarVariableElement};
use fmi_schema::traits::FmiInterfaceType;
use fmi2_export::{BaseType, ModelInfo};

use crate::validate::validate_model_info;
use crate::xml::{initial_unknown_indices, model_description_xml, output_indices};

/// The model description of `info`: the table validated, the XML generated and read back with
/// fmi-schema. The one way the doc tools and the sync tests make a model description.
pub fn checked_model_description(info: &ModelInfo) -> Result<String, String> {
    validate_model_info(info).map_err(|problems| {
        format!(
            "the variable table of {} is invalid:\n  {}",
            info.model_identifier,
            problems.join("\n  ")
        )
    })?;
    let xml = model_description_xml(info);
    read_back_check(info, &xml).map_err(|problems| {
        format!(
            "the model description of {} does not read back as its table (fmi-schema):\n  {}",
            info.model_identifier,
            problems.join("\n  ")
        )
    })?;
    Ok(xml)
}

/// Every difference between `xml` as fmi-schema reads it and `info`, or `Ok(())`.
pub fn read_back_check(info: &ModelInfo, xml: &str) -> Result<(), Vec<String>> {
    let md = Fmi2ModelDescription::from_str(xml).map_err(|e| vec![e.to_string()])?;
    let mut problems = Vec::new();
    let mut expect = |ok: bool, what: String| {
        if !ok {
            problems.push(what);
        }
    };
    expect(
        md.fmi_version == "2.0",
        format!("fmiVersion {}", md.fmi_version),
    );
    expect(
        md.model_name == info.model_name,
        format!("modelName {}", md.model_name),
    );
    expect(md.guid == info.guid(), format!("guid {}", md.guid));
    expect(
        md.model_exchange.is_none(),
        "a ModelExchange element".into(),
    );
    match &md.co_simulation {
        Some(cs) => expect(
            cs.model_identifier() == info.model_identifier,
            format!("CoSimulation modelIdentifier {}", cs.model_identifier()),
        ),
        None => expect(false, "no CoSimulation element".into()),
    }
    let read = &md.model_variables.variables;
    expect(
        read.len() == info.variables.len(),
        format!(
            "{} ScalarVariables for {}",
            read.len(),
            info.variables.len()
        ),
    );
    for (v, r) in info.variables.iter().zip(read) {
        let base_type = match r.elem {
            ScalarVariableElement::Real(_) => Some(BaseType::Real),
            ScalarVariableElement::Integer(_) => Some(BaseType::Integer),
            ScalarVariableElement::Boolean(_) => Some(BaseType::Boolean),
            ScalarVariableElement::String => Some(BaseType::String),
            ScalarVariableElement::Enumeration => None,
        };
        expect(
            r.name == v.name
                && r.value_reference == v.value_reference
                && r.causality.to_string() == v.causality.xml_name()
                && base_type == Some(v.base_type()),
            format!(
                "variable {} (vr {}, {}, {:?}) where the table has {} (vr {}, {}, {})",
                r.name,
                r.value_reference,
                r.causality,
                base_type,
                v.name,
                v.value_reference,
                v.causality.xml_name(),
                v.base_type()
            ),
        );
    }
    let indices = |unknowns: &[fmi_schema::fmi2::Fmi2VariableDependency]| -> Vec<usize> {
        unknowns.iter().map(|u| u.index as usize).collect()
    };
    let structure = &md.model_structure;
    expect(
        indices(&structure.outputs.unknowns) == output_indices(info),
        "ModelStructure Outputs".into(),
    );
    expect(
        indices(&structure.initial_unknowns.unknowns) == initial_unknown_indices(info),
        "ModelStructure InitialUnknowns".into(),
    );
    expect(
        structure.derivatives.unknowns.is_empty(),
        "ModelStructure Derivatives".into(),
    );
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_tables::VARS;

    #[test]
    fn a_generated_description_reads_back_as_its_table() {
        let info = ModelInfo::new("M", "M", "d", VARS);
        checked_model_description(&info).unwrap();
    }

    #[test]
    fn a_description_of_another_table_does_not() {
        let info = ModelInfo::new("M", "M", "d", VARS);
        let other = ModelInfo::new("M", "M", "d", &VARS[..4]);
        let problems = read_back_check(&info, &model_description_xml(&other)).unwrap_err();
        assert!(problems.iter().any(|p| p.contains("guid")), "{problems:?}");
        assert!(
            problems
                .iter()
                .any(|p| p.contains("4 ScalarVariables for 9")),
            "{problems:?}"
        );
        assert!(read_back_check(&info, "<fmiModelDescription").is_err());
    }
}
