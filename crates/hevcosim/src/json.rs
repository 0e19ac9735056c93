//! JSON output: the files and lines are written by serde_json (floats with their shortest
//! round-trip digits, non-finite ones as `null`); this module adds a map that keeps its keys
//! in the order given, for the summary's nested figures.

use serde::ser::{Serialize, SerializeMap, Serializer};

/// A JSON object whose keys are written in this order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ordered<T>(pub Vec<(String, T)>);

impl<T> FromIterator<(String, T)> for Ordered<T> {
    fn from_iter<I: IntoIterator<Item = (String, T)>>(iter: I) -> Self {
        Ordered(iter.into_iter().collect())
    }
}

impl<T: Serialize> Serialize for Ordered<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (key, value) in &self.0 {
            map.serialize_entry(key, value)?;
        }
        map.end()
    }
}

/// `value` as one line of JSON (a value that serde cannot write, which our types never are,
/// gives `null`).
pub fn compact<T: Serialize>(value: &T) -> String {
    serde_json::to_string(value).unwrap_or_else(|_| "null".to_owned())
}

/// `value` as indented JSON (two spaces), with a final newline.
pub fn pretty<T: Serialize>(value: &T) -> String {
    serde_json::to_string_pretty(value).unwrap_or_else(|_| "null".to_owned()) + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_keep_their_order_and_non_finite_floats_are_null() {
        let map: Ordered<f64> = [("b", 1.5), ("a", f64::NAN), ("c", 1e-5)]
            .into_iter()
            .map(|(k, v)| (k.to_owned(), v))
            .collect();
        let text = compact(&map);
        assert!(text.starts_with(r#"{"b":1.5,"a":null,"c":"#), "{text}");
        let parsed: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(parsed["c"].as_f64(), Some(1e-5));
    }
}
