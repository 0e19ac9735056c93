//! Checks of a [`ModelInfo`] against the FMI 2.0 rules for model descriptions.

use crate::units::{find_display_unit, find_unit};
use fmi2_export::{
    BaseType, Causality, Initial, ModelInfo, NamingConvention, Variability, Variable, VariableType,
};
use std::collections::HashSet;

/// Every problem of the table, or `Ok(())`.
pub fn validate_model_info(info: &ModelInfo) -> Result<(), Vec<String>> {
    let mut problems = Vec::new();
    let id = info.model_identifier;
    let id_ok = id
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !id_ok {
        problems.push(format!(
            "modelIdentifier '{id}' must be a C identifier (it names the shared library)"
        ));
    }
    if info.model_name.is_empty() {
        problems.push("modelName is empty".to_owned());
    }

    let mut names = HashSet::new();
    let mut references = HashSet::new();
    let mut independents = 0;
    for v in info.variables {
        if !names.insert(v.name) {
            problems.push(format!("variable name '{}' is used twice", v.name));
        }
        if !references.insert((v.base_type(), v.value_reference)) {
            problems.push(format!(
                "{} value reference {} is used twice (second: '{}')",
                v.base_type(),
                v.value_reference,
                v.name
            ));
        }
        if v.causality == Causality::Independent {
            independents += 1;
        }
        check_name(info.naming_convention, v, &mut problems);
        check_combination(v, &mut problems);
        check_start(v, &mut problems);
        check_units(info, v, &mut problems);
    }
    if independents > 1 {
        problems.push("more than one variable has causality=\"independent\"".to_owned());
    }

    let mut categories = HashSet::new();
    for c in info.all_log_categories() {
        if c.name.is_empty() || !categories.insert(c.name) {
            problems.push(format!(
                "log category '{}' is empty or declared twice",
                c.name
            ));
        }
    }

    if let Some(d) = info.default_experiment {
        for (what, value) in [
            ("startTime", d.start_time),
            ("stopTime", d.stop_time),
            ("tolerance", d.tolerance),
            ("stepSize", d.step_size),
        ] {
            if value.is_some_and(|x| !x.is_finite()) {
                problems.push(format!("DefaultExperiment {what} is not finite"));
            }
        }
        if let (Some(start), Some(stop)) = (d.start_time, d.stop_time)
            && stop <= start
        {
            problems.push("DefaultExperiment stopTime must be after startTime".to_owned());
        }
        if d.step_size.is_some_and(|h| h <= 0.0) || d.tolerance.is_some_and(|t| t <= 0.0) {
            problems.push("DefaultExperiment stepSize and tolerance must be positive".to_owned());
        }
    }
    if let Some(date) = info.generation_date_and_time
        && !is_utc_date_time(date)
    {
        problems.push(format!(
            "generationDateAndTime '{date}' must be a UTC xs:dateTime, YYYY-MM-DDThh:mm:ssZ"
        ));
    }
    let caps = info.capabilities;
    if caps.can_serialize_fmu_state && !caps.can_get_and_set_fmu_state {
        problems.push("canSerializeFMUstate requires canGetAndSetFMUstate".to_owned());
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems)
    }
}

/// `YYYY-MM-DDThh:mm:ssZ`, the form the FMI 2.0 standard's examples use.
fn is_utc_date_time(text: &str) -> bool {
    let b = text.as_bytes();
    b.len() == 20
        && b.iter().enumerate().all(|(i, &c)| match i {
            4 | 7 => c == b'-',
            10 => c == b'T',
            13 | 16 => c == b':',
            19 => c == b'Z',
            _ => c.is_ascii_digit(),
        })
}

fn check_name(convention: NamingConvention, v: &Variable, problems: &mut Vec<String>) {
    if v.name.is_empty() {
        problems.push(format!(
            "a {} variable (value reference {}) has an empty name",
            v.base_type(),
            v.value_reference
        ));
        return;
    }
    if v.name.chars().any(|c| c.is_control()) {
        problems.push(format!(
            "variable name {:?} contains a control character",
            v.name
        ));
    }
    if convention == NamingConvention::Structured && !is_structured_name(v.name) {
        problems.push(format!(
            "variable name '{}' does not follow variableNamingConvention=\"structured\" (a.b[1].c)",
            v.name
        ));
    }
}

/// `identifier := bname [indices] { "." bname [indices] }`, `bname := nondigit { nondigit | digit }`,
/// `indices := "[" digits { "," digits } "]"` (FMI 2.0 section 2.2.9; quoted names and `der()` are
/// not used by this crate's models and are rejected).
fn is_structured_name(name: &str) -> bool {
    name.split('.').all(|part| {
        let (base, indices) = match part.find('[') {
            Some(i) => (&part[..i], Some(&part[i..])),
            None => (part, None),
        };
        let base_ok = base
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && base.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        let indices_ok = indices.is_none_or(|ix| {
            ix.strip_prefix('[')
                .and_then(|s| s.strip_suffix(']'))
                .is_some_and(|inner| {
                    inner
                        .split(',')
                        .all(|d| !d.is_empty() && d.chars().all(|c| c.is_ascii_digit()))
                })
        });
        base_ok && indices_ok
    })
}

fn check_combination(v: &Variable, problems: &mut Vec<String>) {
    use Causality as C;
    use Variability as V;
    let legal_pair = match v.causality {
        C::Parameter | C::CalculatedParameter => matches!(v.variability, V::Fixed | V::Tunable),
        C::Input => matches!(v.variability, V::Discrete | V::Continuous),
        C::Output => matches!(v.variability, V::Constant | V::Discrete | V::Continuous),
        C::Local => true,
        C::Independent => v.variability == V::Continuous,
    };
    if !legal_pair {
        problems.push(format!(
            "'{}': causality=\"{}\" with variability=\"{}\" is not allowed",
            v.name,
            v.causality.xml_name(),
            v.variability.xml_name()
        ));
        return;
    }
    if v.variability == V::Continuous && v.base_type() != BaseType::Real {
        problems.push(format!(
            "'{}': only Real variables can be continuous",
            v.name
        ));
    }
    if v.causality == C::Independent && v.base_type() != BaseType::Real {
        problems.push(format!(
            "'{}': the independent variable must be Real",
            v.name
        ));
    }
    let Some(initial) = v.initial else { return };
    let allowed: &[Initial] = match (v.causality, v.variability) {
        (C::Input, _) | (C::Independent, _) => &[],
        (_, V::Constant) | (C::Parameter, _) => &[Initial::Exact],
        (C::CalculatedParameter, _) | (C::Local, V::Fixed | V::Tunable) => {
            &[Initial::Calculated, Initial::Approx]
        }
        _ => &[Initial::Calculated, Initial::Exact, Initial::Approx],
    };
    if !allowed.contains(&initial) {
        problems.push(format!(
            "'{}': initial=\"{}\" is not allowed for causality=\"{}\", variability=\"{}\"",
            v.name,
            initial.xml_name(),
            v.causality.xml_name(),
            v.variability.xml_name()
        ));
    }
}

fn check_start(v: &Variable, problems: &mut Vec<String>) {
    let needs_start = v.causality == Causality::Input
        || matches!(
            v.effective_initial(),
            Some(Initial::Exact | Initial::Approx)
        );
    let forbids_start =
        v.causality == Causality::Independent || v.effective_initial() == Some(Initial::Calculated);
    if needs_start && !v.has_start() {
        problems.push(format!(
            "'{}' needs a start value (input, or initial exact/approx)",
            v.name
        ));
    }
    if forbids_start && v.has_start() {
        problems.push(format!(
            "'{}' must not have a start value (calculated or independent)",
            v.name
        ));
    }
    match v.kind {
        VariableType::Real {
            min, max, start, ..
        } => {
            for (what, x) in [("min", min), ("max", max), ("start", start)] {
                if x.is_some_and(|x| !x.is_finite()) {
                    problems.push(format!("'{}': {what} is not finite", v.name));
                }
            }
            check_range(v, min, max, start, problems);
        }
        VariableType::Integer { min, max, start } => {
            check_range(v, min, max, start, problems);
        }
        VariableType::String { start: Some(s) } if s.contains('\0') => {
            problems.push(format!("'{}': the String start value contains NUL", v.name));
        }
        _ => {}
    }
}

/// The problems of a Real's or Integer's `min`, `max` and `start` taken together.
fn check_range<T: PartialOrd + Copy + std::fmt::Display>(
    v: &Variable,
    min: Option<T>,
    max: Option<T>,
    start: Option<T>,
    problems: &mut Vec<String>,
) {
    if let (Some(lo), Some(hi)) = (min, max)
        && lo > hi
    {
        problems.push(format!("'{}': min > max", v.name));
    }
    if let Some(s) = start
        && (min.is_some_and(|lo| s < lo) || max.is_some_and(|hi| s > hi))
    {
        problems.push(format!("'{}': start {s} is outside [min, max]", v.name));
    }
}

fn check_units(info: &ModelInfo, v: &Variable, problems: &mut Vec<String>) {
    let VariableType::Real {
        unit, display_unit, ..
    } = v.kind
    else {
        return;
    };
    match (unit, display_unit) {
        (None, Some(d)) => problems.push(format!("'{}': displayUnit '{d}' without a unit", v.name)),
        (Some(u), d) => match find_unit(info, u) {
            None => problems.push(format!(
                "'{}': unit '{u}' is neither built in nor in ModelInfo::extra_units",
                v.name
            )),
            Some(def) => {
                if let Some(d) = d
                    && find_display_unit(def, d).is_none()
                {
                    problems.push(format!(
                        "'{}': display unit '{d}' is not defined under unit '{u}'",
                        v.name
                    ));
                }
            }
        },
        (None, None) => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problems(vars: &'static [Variable]) -> Vec<String> {
        validate_model_info(&ModelInfo::new("M", "M", "", vars))
            .err()
            .unwrap_or_default()
    }

    #[test]
    fn a_good_table_passes() {
        assert_eq!(problems(crate::test_tables::VARS), Vec::<String>::new());
    }

    #[test]
    fn the_generation_date_must_be_a_utc_date_time() {
        static VARS: &[Variable] = &[Variable::real("y", 0).output()];
        let dated = |date| ModelInfo {
            generation_date_and_time: Some(date),
            ..ModelInfo::new("M", "M", "", VARS)
        };
        assert!(validate_model_info(&dated("2026-12-18T00:00:00Z")).is_ok());
        for bad in ["2026-12-18", "2026-12-18T00:00:00", "2026-12-18 00:00:00Z"] {
            let problems = validate_model_info(&dated(bad)).unwrap_err();
            assert!(
                problems[0].contains("generationDateAndTime"),
                "{problems:?}"
            );
        }
    }

    #[test]
    fn each_rule_reports() {
        static DUP_NAME: &[Variable] = &[
            Variable::real("a", 0).output(),
            Variable::real("a", 1).output(),
        ];
        assert!(problems(DUP_NAME)[0].contains("used twice"));
        static DUP_VR: &[Variable] = &[
            Variable::real("a", 0).output(),
            Variable::real("b", 0).output(),
        ];
        assert!(problems(DUP_VR)[0].contains("value reference 0"));
        static SAME_VR_OTHER_TYPE: &[Variable] = &[
            Variable::real("a", 0).output(),
            Variable::integer("b", 0).output(),
        ];
        assert!(problems(SAME_VR_OTHER_TYPE).is_empty());
        static BAD_PAIR: &[Variable] = &[Variable::real("p", 0)
            .parameter(Variability::Continuous)
            .start_real(0.0)];
        assert!(problems(BAD_PAIR)[0].contains("not allowed"));
        static CONTINUOUS_INT: &[Variable] = &[Variable::integer("i", 0)
            .output()
            .variability(Variability::Continuous)];
        assert!(problems(CONTINUOUS_INT)[0].contains("only Real"));
        static NO_START: &[Variable] = &[Variable::real("u", 0).input()];
        assert!(problems(NO_START)[0].contains("needs a start"));
        static CALC_START: &[Variable] = &[Variable::real("y", 0).output().start_real(1.0)];
        assert!(problems(CALC_START)[0].contains("must not have a start"));
        static BAD_INITIAL: &[Variable] = &[Variable::real("p", 0)
            .parameter(Variability::Fixed)
            .initial(Initial::Calculated)];
        assert!(
            problems(BAD_INITIAL)
                .iter()
                .any(|p| p.contains("initial=\"calculated\""))
        );
        static BAD_UNIT: &[Variable] = &[Variable::real("y", 0).output().unit("furlong/fortnight")];
        assert!(problems(BAD_UNIT)[0].contains("furlong"));
        static BAD_DISPLAY: &[Variable] = &[Variable::real("y", 0)
            .output()
            .unit("m/s")
            .display_unit("rpm")];
        assert!(problems(BAD_DISPLAY)[0].contains("rpm"));
        static OUT_OF_RANGE: &[Variable] = &[Variable::real("p", 0)
            .parameter(Variability::Fixed)
            .start_real(5.0)
            .range(0.0, 1.0)];
        assert!(problems(OUT_OF_RANGE)[0].contains("outside"));
        static NAN_START: &[Variable] = &[Variable::real("p", 0)
            .parameter(Variability::Fixed)
            .start_real(f64::NAN)];
        assert!(problems(NAN_START)[0].contains("not finite"));
    }

    #[test]
    fn identifier_and_structured_names() {
        assert!(validate_model_info(&ModelInfo::new("1bad", "M", "", &[])).is_err());
        assert!(validate_model_info(&ModelInfo::new("Good_1", "M", "", &[])).is_ok());
        assert!(is_structured_name("wheel.front[1].speed"));
        assert!(is_structured_name("a_b2.c[1,2]"));
        assert!(!is_structured_name("2a"));
        assert!(!is_structured_name("a..b"));
        assert!(!is_structured_name("a[x]"));
        assert!(!is_structured_name("a b"));
    }
}
