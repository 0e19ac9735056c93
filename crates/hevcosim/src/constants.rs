//! The constants of the coupled run, shared with `scripts/hevtools/cosim.py` through one file.
//!
//! `data/cosim/constants.json` holds the master's constants (the sampled signals, the mode
//! names, the SOC correction, the summary line's keys ...); it is compiled in here and read by
//! scripts/hevtools/cosim.py with `json.load`, so each is written once. Its `strategies` entry is
//! generated from the controller library's [`hev_control::Strategy::NAMES`], the one
//! declaration of the strategy names (this crate uses those directly), and its mode names from
//! the controller's [`Mode`] and [`EmMode`]; `HEV_BLESS=1 cargo test -p hevcosim`
//! rewrites it and the test fails when it is stale. The fuel density is not among them: the
//! plant reports its vehicle's (its `fuel_density` parameter), which the run reads.

use std::sync::LazyLock;

use hev_control::{EmMode, Mode};

/// The file's text, as compiled in.
pub const CONSTANTS_JSON: &str = include_str!("../../../data/cosim/constants.json");

/// Where the file is in the workspace (for messages and the regeneration).
pub const CONSTANTS_PATH: &str = "data/cosim/constants.json";

/// Strategy names in the order of the controller's `strategy` parameter (0 .. 5), as the
/// controller's library declares them.
pub const STRATEGIES: [&str; 6] = hev_control::Strategy::NAMES;

/// The entries of `data/cosim/constants.json`, in the file's order.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constants {
    /// Generated from [`STRATEGIES`] (for scripts/hevtools/cosim.py).
    pub strategies: Vec<String>,
    /// Plant outputs sampled at every communication point besides the coupled ones (for the
    /// summary's slips, speed error and SOC), in this order after the coupled outputs (a name
    /// that is already coupled is not repeated). Which outputs are coupled the model
    /// descriptions say (crate::coupling).
    pub sampled_plant_outputs: Vec<String>,
    /// Controller Real outputs recorded at every communication point (after the ones that
    /// drive the plant, where those are not among them).
    pub controller_real_outputs: Vec<String>,
    /// Controller Integer outputs recorded at every communication point.
    pub controller_integer_outputs: Vec<String>,
    /// Speed above which a sample counts for the mean slip (SPEC 9), m/s.
    pub slip_speed_min_m_per_s: f64,
    /// km/h per m/s (the speed error is reported in km/h).
    pub kmh_per_mps: f64,
    /// Prefix of the controller's Real outputs that report a rule's active time, s (the
    /// summary's `rule_active_s` has one entry per such output, named by the rest of its name).
    pub rule_active_prefix: String,
    /// The slip quantity the stability control regulates: "rrsr", thesis eq. 2.16's wheel slip
    /// RRSR - 0.5 (the summary's `regulated_slip_pct` is then `mean_rrsr_slip_pct`; "tyre"
    /// would be SPEC 9's mean tyre slip `mean_slip_pct`).
    pub regulated_slip: String,
    /// SOC-correction equivalence factor k, kg of fuel per J of net battery energy change (the
    /// J1711-style fit of the baseline on FTP-75; see scripts/hevtools/cosim.py and
    /// docs/results.md).
    pub soc_correction_kg_per_j: f64,
    /// Names of the controller's `mode` codes (for the time-in-mode figures); generated from
    /// [`hev_control::Mode`].
    pub controller_modes: Vec<String>,
    /// Names of the controller's `em_mode` codes; generated from [`hev_control::EmMode`].
    pub em_modes: Vec<String>,
    /// The summary's keys that every run has, printed on stdout at the end of a run.
    pub summary_keys: Vec<String>,
}

/// The constants, parsed once.
pub static CONSTANTS: LazyLock<Constants> = LazyLock::new(|| {
    serde_json::from_str(CONSTANTS_JSON)
        .unwrap_or_else(|e| panic!("{CONSTANTS_PATH} as compiled in is invalid: {e}"))
});

/// The file's text as it should be: its constants with the strategies of [`STRATEGIES`] and the
/// controller's mode names.
pub fn regenerated(file: &Constants) -> String {
    let current = Constants {
        strategies: STRATEGIES.iter().map(|s| (*s).to_owned()).collect(),
        controller_modes: Mode::ALL.iter().map(|m| m.name().to_owned()).collect(),
        em_modes: EmMode::ALL.iter().map(|m| m.name().to_owned()).collect(),
        ..file.clone()
    };
    crate::json::pretty(&current)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The file parses, and its generated entry is current (HEV_BLESS=1 rewrites it).
    #[test]
    fn the_constants_file_is_current() {
        let expected = regenerated(&CONSTANTS);
        if std::env::var_os("HEV_BLESS").is_some() {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../..")
                .join(CONSTANTS_PATH);
            std::fs::write(&path, &expected).expect("write the constants file");
            return;
        }
        assert_eq!(
            CONSTANTS_JSON, expected,
            "{CONSTANTS_PATH} is stale: HEV_BLESS=1 cargo test --release -p hevcosim"
        );
    }
}
