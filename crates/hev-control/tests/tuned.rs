//! The parameters' start values are the frozen result of the tuning (scripts/tune.py writes
//! data/controller/tuned.json; docs/controller.md, "Tuning").

use hev_control::ControllerParams;

#[test]
fn the_defaults_are_the_frozen_tuning() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/controller/tuned.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let tuned: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text).unwrap();
    assert!(!tuned.is_empty());
    let defaults = serde_json::to_value(ControllerParams::DEFAULT).unwrap();
    for (name, value) in &tuned {
        let default = defaults
            .get(name)
            .unwrap_or_else(|| panic!("{name} in tuned.json is not a controller parameter"));
        assert_eq!(
            default.as_f64(),
            value.as_f64(),
            "{name}: ControllerParams::DEFAULT differs from data/controller/tuned.json"
        );
    }
}
