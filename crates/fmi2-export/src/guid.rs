//! The GUID: a UUID-formatted SHA-256 of a canonical rendering of the table.

use crate::model::{ModelInfo, StartValue, VariableType};
use sha2::{Digest, Sha256};
use std::fmt::Write as _;

/// Renders everything in the table that an importer can observe, one item per line, with strings
/// in Rust's escaped `Debug` form and floats as their exact bit patterns, so that any change of
/// the table changes the text (and nothing else does: the glue's version and the XML layout are
/// not part of it).
pub fn canonical_rendering(info: &ModelInfo) -> String {
    let mut out = String::new();
    let bits = |v: Option<f64>| {
        v.map(|x| format!("{:016x}", x.to_bits()))
            .unwrap_or_else(|| "-".into())
    };
    let _ = writeln!(out, "fmi2-export canonical table 1");
    let _ = writeln!(out, "modelIdentifier {:?}", info.model_identifier);
    let _ = writeln!(out, "modelName {:?}", info.model_name);
    let _ = writeln!(out, "description {:?}", info.description);
    let _ = writeln!(out, "author {:?}", info.author);
    let _ = writeln!(out, "version {:?}", info.version);
    let _ = writeln!(out, "copyright {:?}", info.copyright);
    let _ = writeln!(out, "license {:?}", info.license);
    let _ = writeln!(out, "naming {}", info.naming_convention.xml_name());
    let c = info.capabilities;
    let _ = writeln!(
        out,
        "capabilities variableStep={} getSetState={} serializeState={}",
        c.can_handle_variable_communication_step_size,
        c.can_get_and_set_fmu_state,
        c.can_serialize_fmu_state
    );
    let _ = writeln!(out, "requiresResources {}", info.requires_resources);
    if let Some(d) = info.default_experiment {
        let _ = writeln!(
            out,
            "defaultExperiment start={} stop={} tolerance={} step={}",
            bits(d.start_time),
            bits(d.stop_time),
            bits(d.tolerance),
            bits(d.step_size)
        );
    }
    for u in info.extra_units {
        let (factor, offset) = (bits(Some(u.factor)), bits(Some(u.offset)));
        let _ = write!(out, "unit {:?} {:?} {factor} {offset}", u.name, u.exponents);
        for (name, factor, offset) in u.display_units {
            let _ = write!(
                out,
                " display {:?} {} {}",
                name,
                bits(Some(*factor)),
                bits(Some(*offset))
            );
        }
        out.push('\n');
    }
    for category in info.all_log_categories() {
        let _ = writeln!(
            out,
            "category {:?} {:?}",
            category.name, category.description
        );
    }
    for v in info.variables {
        let _ = write!(
            out,
            "variable {:?} vr={} {} causality={} variability={} initial={} description={:?}",
            v.name,
            v.value_reference,
            v.base_type(),
            v.causality.xml_name(),
            v.variability.xml_name(),
            v.initial.map(|i| i.xml_name()).unwrap_or("-"),
            v.description,
        );
        let (unit, display_unit) = v.kind.units();
        match v.kind {
            VariableType::Real { min, max, .. } => {
                let _ = write!(
                    out,
                    " unit={unit:?} displayUnit={display_unit:?} min={} max={}",
                    bits(min),
                    bits(max)
                );
            }
            VariableType::Integer { min, max, .. } => {
                let _ = write!(out, " min={min:?} max={max:?}");
            }
            VariableType::Boolean { .. } | VariableType::String { .. } => {}
        }
        match v.start() {
            Some(StartValue::Real(x)) => {
                let _ = write!(out, " start={}", bits(Some(x)));
            }
            Some(StartValue::Integer(x)) => {
                let _ = write!(out, " start={x}");
            }
            Some(StartValue::Boolean(x)) => {
                let _ = write!(out, " start={x}");
            }
            Some(StartValue::String(x)) => {
                let _ = write!(out, " start={x:?}");
            }
            None => {}
        }
        out.push('\n');
    }
    out
}

/// The GUID of a table: the first 16 bytes of SHA-256 of [`canonical_rendering`], formatted as
/// a version-8 (custom) UUID, e.g. `3f2a9c1e-5b7d-8e41-9a0c-2d4e6f8a1b3c`.
pub fn guid_of(info: &ModelInfo) -> String {
    let digest = Sha256::digest(canonical_rendering(info).as_bytes());
    let mut b = [0u8; 16];
    b.copy_from_slice(&digest[..16]);
    b[6] = (b[6] & 0x0f) | 0x80; // version 8
    b[8] = (b[8] & 0x3f) | 0x80; // RFC 4122 variant
    let hex: String = b.iter().map(|x| format!("{x:02x}")).collect();
    format!(
        "{}-{}-{}-{}-{}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

impl ModelInfo {
    /// The GUID derived from the table (see [`guid_of`]).
    pub fn guid(&self) -> String {
        guid_of(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Variability, Variable};

    static A: &[Variable] = &[
        Variable::real("x", 0)
            .parameter(Variability::Fixed)
            .start_real(1.0),
        Variable::real("y", 1).output(),
    ];
    static B: &[Variable] = &[
        Variable::real("x", 0)
            .parameter(Variability::Fixed)
            .start_real(1.0000000000000002),
        Variable::real("y", 1).output(),
    ];
    static C: &[Variable] = &[
        Variable::real("x", 0)
            .parameter(Variability::Fixed)
            .start_real(1.0),
        Variable::real("y", 1).output().describe("now described"),
    ];

    #[test]
    fn guid_is_a_uuid_and_stable() {
        let info = ModelInfo::new("M", "M", "d", A);
        let g = guid_of(&info);
        assert_eq!(g.len(), 36);
        assert_eq!(g.as_bytes()[14], b'8');
        assert!(matches!(g.as_bytes()[19], b'8' | b'9' | b'a' | b'b'));
        assert_eq!(g, guid_of(&info));
    }

    #[test]
    fn any_change_of_the_table_changes_the_guid() {
        let base = guid_of(&ModelInfo::new("M", "M", "d", A));
        assert_ne!(
            base,
            guid_of(&ModelInfo::new("M", "M", "d", B)),
            "last bit of a start value"
        );
        assert_ne!(
            base,
            guid_of(&ModelInfo::new("M", "M", "d", C)),
            "a description"
        );
        assert_ne!(
            base,
            guid_of(&ModelInfo::new("N", "M", "d", A)),
            "the identifier"
        );
        let mut info = ModelInfo::new("M", "M", "d", A);
        info.capabilities.can_serialize_fmu_state = false;
        assert_ne!(base, guid_of(&info), "a capability");
    }
}
