//! Start values: typed from the model description and routed to the FMU that has the variable,
//! with the rules and messages of `scripts/hevtools/cosim.py` (`_parse_value`,
//! `route_start_values`).

use crate::Error;
use crate::constants::STRATEGIES;
use crate::fmu::{Fmu, Kind, Variable};

/// A typed start value (in `summary.json`'s `start_values` as the bare JSON value).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// Python's `repr` of a str, enough for messages: single quotes.
pub fn quoted(text: &str) -> String {
    format!("'{}'", text.replace('\\', "\\\\").replace('\'', "\\'"))
}

/// Python's `float(text)`: surrounding whitespace allowed, `inf`/`nan` spellings accepted.
pub fn parse_float(text: &str) -> Option<f64> {
    let t = text.trim();
    if t.is_empty() {
        return None;
    }
    let lower = t.to_ascii_lowercase();
    let unsigned = lower.trim_start_matches(['+', '-']);
    if matches!(unsigned, "inf" | "infinity" | "nan") {
        let negative = lower.starts_with('-');
        return Some(match (unsigned, negative) {
            ("nan", _) => f64::NAN,
            (_, true) => f64::NEG_INFINITY,
            _ => f64::INFINITY,
        });
    }
    // Rust accepts "inf"/"NaN" and the usual forms; reject what Python would not parse.
    if t.chars()
        .any(|c| c.is_ascii_alphabetic() && c != 'e' && c != 'E')
    {
        return None;
    }
    t.parse::<f64>().ok()
}

/// A start value `text` for `variable`, typed from the model description.
pub fn parse_value(variable: &Variable, text: &str, origin: &str) -> Result<Value, Error> {
    let name = &variable.name;
    match variable.kind {
        Kind::String => Ok(Value::String(text.to_owned())),
        Kind::Boolean => match text.trim().to_ascii_lowercase().as_str() {
            "1" | "true" | "yes" | "on" => Ok(Value::Boolean(true)),
            "0" | "false" | "no" | "off" => Ok(Value::Boolean(false)),
            _ => Err(Error::Usage(format!(
                "{origin}: {name} is a Boolean; {} is not true/false/1/0",
                quoted(text)
            ))),
        },
        Kind::Integer | Kind::Enumeration => {
            let value = parse_float(text).ok_or_else(|| {
                Error::Usage(format!(
                    "{origin}: {name} is an Integer; {} is not a number",
                    quoted(text)
                ))
            })?;
            if !(value.is_finite() && value.fract() == 0.0) {
                return Err(Error::Usage(format!(
                    "{origin}: {name} is an Integer; {} is not a whole number",
                    quoted(text)
                )));
            }
            if value < f64::from(i32::MIN) || value > f64::from(i32::MAX) {
                return Err(Error::Usage(format!(
                    "{origin}: {name} is an Integer; {} is out of the 32-bit range",
                    quoted(text)
                )));
            }
            Ok(Value::Integer(value as i32))
        }
        Kind::Real => {
            let value = parse_float(text).ok_or_else(|| {
                Error::Usage(format!(
                    "{origin}: {name} is a Real; {} is not a number",
                    quoted(text)
                ))
            })?;
            if !value.is_finite() {
                return Err(Error::Usage(format!(
                    "{origin}: {name} = {} is not a finite number",
                    quoted(text)
                )));
            }
            Ok(Value::Real(value))
        }
    }
}

/// The controller's `strategy` code of a name ([`STRATEGIES`]; hyphens and case ignored) or of
/// a number 0-5.
pub fn strategy_code(value: &str) -> Result<i32, Error> {
    let text = value.trim().to_lowercase().replace('-', "_");
    if let Some(i) = STRATEGIES.iter().position(|s| *s == text) {
        return Ok(i as i32);
    }
    if !text.is_empty()
        && text.chars().all(|c| c.is_ascii_digit())
        && let Ok(i) = text.parse::<usize>()
        && i < STRATEGIES.len()
    {
        return Ok(i as i32);
    }
    Err(Error::Usage(format!(
        "unknown strategy {}: use one of {} or 0-{}",
        quoted(value),
        STRATEGIES.join(", "),
        STRATEGIES.len() - 1
    )))
}

/// hevtools/cosim.py's test (in `run`) for a strategy given as a number:
/// `str(v).strip().lstrip("+-").replace(".", "", 1).isdigit()`.
pub fn looks_numeric(text: &str) -> bool {
    let t = text.trim().trim_start_matches(['+', '-']);
    let t = t.replacen('.', "", 1);
    !t.is_empty() && t.chars().all(|c| c.is_ascii_digit())
}

/// Start values of one FMU, in the order given.
pub type Values = Vec<(String, Value)>;

/// Splits `values` (NAME or plant.NAME / controller.NAME, text) into the plant's and the
/// controller's typed start values by the FMU that has each as a parameter or an input.
pub fn route(
    values: &[(String, String)],
    plant: &Fmu,
    controller: &Fmu,
    origin: &str,
) -> Result<(Values, Values), Error> {
    let mut to_plant = Values::new();
    let mut to_controller = Values::new();
    for (key, text) in values {
        let (target, name) = if let Some(n) = key.strip_prefix("plant.") {
            (Some("plant"), n)
        } else if let Some(n) = key.strip_prefix("controller.") {
            (Some("controller"), n)
        } else {
            (None, key.as_str())
        };
        let in_plant = plant.variable(name).is_some_and(|v| v.settable());
        let in_controller = controller.variable(name).is_some_and(|v| v.settable());
        let origin_key = format!("{origin} {}", quoted(key));
        let target = match target {
            Some(t) => {
                let (ok, fmu) = if t == "plant" {
                    (in_plant, plant)
                } else {
                    (in_controller, controller)
                };
                if !ok {
                    return Err(Error::Usage(match fmu.variable(name) {
                        Some(v) => format!(
                            "{origin_key}: {name} is a {} of the {t}, not a parameter or input",
                            v.causality
                        ),
                        None => format!("{origin_key}: the {t} has no variable {}", quoted(name)),
                    }));
                }
                t
            }
            None => {
                if in_plant && in_controller {
                    return Err(Error::Usage(format!(
                        "{origin_key}: both FMUs have {}; write plant.{name} or controller.{name}",
                        quoted(name)
                    )));
                }
                if !in_plant && !in_controller {
                    for (label, fmu) in [("plant", plant), ("controller", controller)] {
                        if let Some(v) = fmu.variable(name) {
                            return Err(Error::Usage(format!(
                                "{origin_key}: {name} is a {} of the {label}, not a parameter or input",
                                v.causality
                            )));
                        }
                    }
                    return Err(Error::Usage(format!(
                        "{origin_key}: neither {} nor {} has a variable {}",
                        plant.id(),
                        controller.id(),
                        quoted(name)
                    )));
                }
                if in_plant { "plant" } else { "controller" }
            }
        };
        let (fmu, list) = if target == "plant" {
            (plant, &mut to_plant)
        } else {
            (controller, &mut to_controller)
        };
        let variable = fmu.variable(name).expect("checked above");
        let value = parse_value(variable, text, &origin_key)?;
        if let Some(slot) = list.iter_mut().find(|(n, _)| n == name) {
            slot.1 = value;
        } else {
            list.push((name.to_owned(), value));
        }
    }
    Ok((to_plant, to_controller))
}

/// Sets start values by type; a rejection names the variable and the FMU's log.
pub fn apply(fmu: &mut Fmu, values: &Values) -> Result<(), Error> {
    for (name, value) in values {
        let vr = fmu.vr(name)?;
        let result = match value {
            Value::Real(x) => fmu.set_real(&[vr], &[*x]),
            Value::Integer(i) => fmu.set_integer(&[vr], &[*i]),
            Value::Boolean(b) => fmu.set_boolean(&[vr], &[i32::from(*b)]),
            Value::String(s) => fmu.set_string(vr, s),
        };
        if result.is_err() {
            let shown = match value {
                Value::Real(x) => format!("{x:?}"),
                Value::Integer(i) => i.to_string(),
                Value::Boolean(b) => if *b { "True" } else { "False" }.to_owned(),
                Value::String(s) => quoted(s),
            };
            return Err(Error::Usage(format!(
                "{} rejected {name} = {shown}: {}",
                fmu.id(),
                fmu.last_log()
            )));
        }
    }
    Ok(())
}

/// NAME=VALUE items as (name, text) pairs; a name given twice is an error.
pub fn parse_assignments(items: &[String]) -> Result<Vec<(String, String)>, Error> {
    let mut values: Vec<(String, String)> = Vec::new();
    for item in items {
        let Some((name, value)) = item.split_once('=') else {
            return Err(Error::Usage(format!(
                "--start-values {}: expected NAME=VALUE",
                quoted(item)
            )));
        };
        let name = name.trim();
        if name.is_empty() {
            return Err(Error::Usage(format!(
                "--start-values {}: expected NAME=VALUE",
                quoted(item)
            )));
        }
        if values.iter().any(|(n, _)| n == name) {
            return Err(Error::Usage(format!(
                "--start-values: {name} is given twice"
            )));
        }
        values.push((name.to_owned(), value.to_owned()));
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strategies_by_name_and_number() {
        assert_eq!(strategy_code("concurrent").unwrap(), 3);
        assert_eq!(strategy_code("EM-only").unwrap(), 1);
        assert_eq!(strategy_code("2").unwrap(), 2);
        assert_eq!(strategy_code("SDP").unwrap(), 4);
        assert_eq!(strategy_code("concurrent_sdp").unwrap(), 5);
        assert_eq!(strategy_code("Concurrent-SDP").unwrap(), 5);
        assert_eq!(strategy_code("5").unwrap(), 5);
        assert!(strategy_code("6").is_err());
        assert!(strategy_code("fast").is_err());
        assert!(looks_numeric("3") && looks_numeric("+1.0") && !looks_numeric("em_only"));
    }

    #[test]
    fn values_are_typed_like_cosim_py() {
        let v = |kind| Variable {
            name: "x".into(),
            vr: 0,
            causality: crate::fmu::Causality::Parameter,
            kind,
            start: None,
        };
        assert_eq!(
            parse_value(&v(Kind::Real), " 0.5 ", "o").unwrap(),
            Value::Real(0.5)
        );
        assert!(parse_value(&v(Kind::Real), "inf", "o").is_err());
        assert!(parse_value(&v(Kind::Real), "abc", "o").is_err());
        assert_eq!(
            parse_value(&v(Kind::Integer), "2.0", "o").unwrap(),
            Value::Integer(2)
        );
        assert!(parse_value(&v(Kind::Integer), "2.5", "o").is_err());
        assert_eq!(
            parse_value(&v(Kind::Boolean), "Off", "o").unwrap(),
            Value::Boolean(false)
        );
        assert!(parse_value(&v(Kind::Boolean), "2", "o").is_err());
        let items = ["a=1".to_owned(), "b= x=y".to_owned()];
        assert_eq!(
            parse_assignments(&items).unwrap(),
            vec![("a".into(), "1".into()), ("b".into(), " x=y".into())]
        );
        assert!(parse_assignments(&["a=1".into(), "a=2".into()]).is_err());
        assert!(parse_assignments(&["=1".into()]).is_err());
    }
}
