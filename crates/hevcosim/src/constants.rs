//! The constants of the coupled run, the same as in `scripts/cosim.py`.
//!
//! The strategy names come from the controller's library; the others are written down twice
//! (here and in cosim.py). `hevcosim constants` prints them all as JSON and
//! `tests/test_hevcosim.py` fails when the two masters disagree, so a change to one is a change
//! to both.

use crate::format::Json;

/// Strategy names in the order of the controller's `strategy` parameter (0 .. 5), as the
/// controller's library declares them.
pub const STRATEGIES: [&str; 6] = hev_control::Strategy::NAMES;

/// Plant outputs sampled at every communication point besides the coupled ones (for the
/// summary's slips, speed error and SOC), in this order after the coupled outputs (a name that
/// is already coupled is not repeated). Which outputs are coupled the model descriptions say
/// (crate::coupling).
pub const SAMPLED_PLANT_OUTPUTS: [&str; 6] = [
    "vehicle_speed",
    "slip_front",
    "slip_rear",
    "reference_speed",
    "rrsr",
    "soc",
];

/// Controller Real outputs recorded at every communication point (after the ones that drive
/// the plant, where those are not among them).
pub const CONTROLLER_REAL_OUTPUTS: [&str; 6] = [
    "tsr",
    "tsf",
    "torque_reduction",
    "soc_desired",
    "slip_desired",
    "tsf_desired",
];

/// Controller Integer outputs recorded at every communication point.
pub const CONTROLLER_INTEGER_OUTPUTS: [&str; 2] = ["mode", "em_mode"];

/// Fuel density, kg/l (gasoline; the plant's `fuel_consumption` uses the same value).
pub const FUEL_DENSITY_KG_PER_L: f64 = 0.745;
/// Speed above which a sample counts for the mean slip (SPEC 9), m/s.
pub const SLIP_SPEED_MIN_M_PER_S: f64 = 1.0;
pub const KMH_PER_MPS: f64 = 3.6;
/// Prefix of the controller's Real outputs that report a rule's active time, s (the summary's
/// `rule_active_s` has one entry per such output, named by the rest of its name).
pub const RULE_ACTIVE_PREFIX: &str = "rule_active_";

/// The slip quantity the stability control regulates: "rrsr", thesis eq. 2.16's wheel slip
/// RRSR - 0.5 (the summary's `regulated_slip_pct` is then `mean_rrsr_slip_pct`; "tyre" would be
/// SPEC 9's mean tyre slip `mean_slip_pct`).
pub const REGULATED_SLIP: &str = "rrsr";

/// SOC-correction equivalence factor k, kg of fuel per J of net battery energy change (the
/// J1711-style fit of the baseline on FTP-75; see cosim.py and docs/results.md).
pub const SOC_CORRECTION_KG_PER_J: f64 = 5.55e-8;

/// Names of the controller's `mode` and `em_mode` codes (for the time-in-mode figures).
pub const CONTROLLER_MODES: [&str; 7] = [
    "standstill",
    "motor_only",
    "torque_assist",
    "engine_only",
    "charging",
    "regenerative_braking",
    "mechanical_braking",
];
pub const EM_MODES: [&str; 3] = ["normal", "charging", "discharging"];

/// The summary's keys that every run has, printed on stdout at the end of a run.
pub const SUMMARY_KEYS: [&str; 15] = [
    "cycle",
    "strategy",
    "distance_km",
    "fuel_l_per_100km",
    "fuel_l_per_100km_raw",
    "mean_slip_pct",
    "mean_rrsr_slip_pct",
    "slip_power_loss_j",
    "regulated_slip",
    "regulated_slip_pct",
    "soc_start",
    "soc_end",
    "speed_rms_error_kmh",
    "wall_s",
    "realtime_factor",
];

fn names(list: &[&str]) -> Json {
    Json::Array(list.iter().map(|s| Json::Str((*s).to_owned())).collect())
}

/// All of them as one JSON object, keyed by cosim.py's names.
pub fn to_json() -> Json {
    Json::Object(vec![
        ("STRATEGIES".into(), names(&STRATEGIES)),
        (
            "SAMPLED_PLANT_OUTPUTS".into(),
            names(&SAMPLED_PLANT_OUTPUTS),
        ),
        (
            "CONTROLLER_REAL_OUTPUTS".into(),
            names(&CONTROLLER_REAL_OUTPUTS),
        ),
        (
            "CONTROLLER_INTEGER_OUTPUTS".into(),
            names(&CONTROLLER_INTEGER_OUTPUTS),
        ),
        (
            "FUEL_DENSITY_KG_PER_L".into(),
            Json::Float(FUEL_DENSITY_KG_PER_L),
        ),
        (
            "SLIP_SPEED_MIN_M_PER_S".into(),
            Json::Float(SLIP_SPEED_MIN_M_PER_S),
        ),
        ("KMH_PER_MPS".into(), Json::Float(KMH_PER_MPS)),
        (
            "REGULATED_SLIP".into(),
            Json::Str(REGULATED_SLIP.to_owned()),
        ),
        (
            "RULE_ACTIVE_PREFIX".into(),
            Json::Str(RULE_ACTIVE_PREFIX.to_owned()),
        ),
        (
            "SOC_CORRECTION_KG_PER_J".into(),
            Json::Float(SOC_CORRECTION_KG_PER_J),
        ),
        ("CONTROLLER_MODES".into(), names(&CONTROLLER_MODES)),
        ("EM_MODES".into(), names(&EM_MODES)),
        ("SUMMARY_KEYS".into(), names(&SUMMARY_KEYS)),
    ])
}
