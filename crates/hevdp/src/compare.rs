//! The thesis Table 3.3 analogue: fuel of EM only and concurrent, slip of VSC only and
//! concurrent, and the improvements, beside the thesis's numbers.

use serde::{Deserialize, Serialize};

use crate::problems::Summary;

/// Thesis Table 3.3 (DP, FTP-75).
pub mod thesis {
    /// EM only, l/100 km.
    pub const EM_FUEL_L_PER_100KM: f64 = 8.3;
    /// VSC only, average wheel slip %.
    pub const VSC_SLIP_PCT: f64 = 3.6;
    /// Concurrent, l/100 km.
    pub const CONCURRENT_FUEL_L_PER_100KM: f64 = 7.5;
    /// Concurrent, average wheel slip %.
    pub const CONCURRENT_SLIP_PCT: f64 = 3.4;
    /// Fuel improvement, %.
    pub const FUEL_IMPROVEMENT_PCT: f64 = 9.63;
    /// Slip improvement, %.
    pub const SLIP_IMPROVEMENT_PCT: f64 = 5.5;
}

/// The comparison (the `hevdp compare --json` object).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct Table33 {
    pub cycle: String,
    /// EM only with its own (most accurate) boundary method.
    pub em_fuel_l_per_100km: f64,
    /// EM only with the concurrent problem's boundary method (equal discretization).
    pub em_same_method_fuel_l_per_100km: f64,
    pub em_same_method_boundary: String,
    pub vsc_mean_slip_pct: f64,
    pub concurrent_fuel_l_per_100km: f64,
    pub concurrent_mean_slip_pct: f64,
    /// (EM - concurrent) / EM at equal discretization, %.
    pub fuel_improvement_pct: f64,
    /// (EM - concurrent) / EM with EM at its own boundary method, %.
    pub fuel_improvement_vs_best_em_pct: f64,
    /// (VSC - concurrent) / VSC, %.
    pub slip_improvement_pct: f64,
    pub em_soc_end: f64,
    pub concurrent_soc_end: f64,
    /// Slip of the EM-only solution (static split), %, for reference.
    pub em_mean_slip_pct: f64,
    pub solve_s: [f64; 3],
    pub slip_weight_g_per_s: Option<f64>,
    pub thesis: ThesisTable33,
}

/// The thesis's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct ThesisTable33 {
    pub em_fuel_l_per_100km: f64,
    pub vsc_mean_slip_pct: f64,
    pub concurrent_fuel_l_per_100km: f64,
    pub concurrent_mean_slip_pct: f64,
    pub fuel_improvement_pct: f64,
    pub slip_improvement_pct: f64,
}

/// Builds the comparison from the solves: EM with its own method, EM with the concurrent's
/// method, VSC, concurrent.
pub fn table_3_3(em: &Summary, em_same: &Summary, vsc: &Summary, concurrent: &Summary) -> Table33 {
    Table33 {
        cycle: em.cycle.clone(),
        em_fuel_l_per_100km: em.fuel_l_per_100km,
        em_same_method_fuel_l_per_100km: em_same.fuel_l_per_100km,
        em_same_method_boundary: em_same.boundary.clone(),
        vsc_mean_slip_pct: vsc.mean_slip_pct,
        concurrent_fuel_l_per_100km: concurrent.fuel_l_per_100km,
        concurrent_mean_slip_pct: concurrent.mean_slip_pct,
        fuel_improvement_pct: 100.0 * (em_same.fuel_l_per_100km - concurrent.fuel_l_per_100km)
            / em_same.fuel_l_per_100km,
        fuel_improvement_vs_best_em_pct: 100.0
            * (em.fuel_l_per_100km - concurrent.fuel_l_per_100km)
            / em.fuel_l_per_100km,
        slip_improvement_pct: 100.0 * (vsc.mean_slip_pct - concurrent.mean_slip_pct)
            / vsc.mean_slip_pct,
        em_soc_end: em.soc_end,
        concurrent_soc_end: concurrent.soc_end,
        em_mean_slip_pct: em.mean_slip_pct,
        solve_s: [em.solve_s, vsc.solve_s, concurrent.solve_s],
        slip_weight_g_per_s: concurrent.slip_weight_g_per_s,
        thesis: ThesisTable33 {
            em_fuel_l_per_100km: thesis::EM_FUEL_L_PER_100KM,
            vsc_mean_slip_pct: thesis::VSC_SLIP_PCT,
            concurrent_fuel_l_per_100km: thesis::CONCURRENT_FUEL_L_PER_100KM,
            concurrent_mean_slip_pct: thesis::CONCURRENT_SLIP_PCT,
            fuel_improvement_pct: thesis::FUEL_IMPROVEMENT_PCT,
            slip_improvement_pct: thesis::SLIP_IMPROVEMENT_PCT,
        },
    }
}

/// The comparison as a markdown table.
pub fn markdown(t: &Table33) -> String {
    format!(
        "DP on {} (thesis Table 3.3 analogue)\n\n\
         | case | fuel l/100 km (ours) | fuel (thesis) | avg wheel slip % (ours) | slip (thesis) |\n\
         |---|---|---|---|---|\n\
         | EM only (boundary line) | {:.3} | {:.1} | ({:.3}) | - |\n\
         | EM only ({}, as concurrent) | {:.3} | - | - | - |\n\
         | VSC only | - | - | {:.3} | {:.1} |\n\
         | concurrent | {:.3} ({:+.2} %) | {:.1} (-{:.2} %) | {:.3} ({:+.2} %) | {:.2} (-{:.1} %) |\n\n\
         Fuel change of concurrent against EM at equal discretization; against the boundary-line EM {:+.2} %.\n",
        t.cycle,
        t.em_fuel_l_per_100km,
        t.thesis.em_fuel_l_per_100km,
        t.em_mean_slip_pct,
        t.em_same_method_boundary,
        t.em_same_method_fuel_l_per_100km,
        t.vsc_mean_slip_pct,
        t.thesis.vsc_mean_slip_pct,
        t.concurrent_fuel_l_per_100km,
        -t.fuel_improvement_pct,
        t.thesis.concurrent_fuel_l_per_100km,
        t.thesis.fuel_improvement_pct,
        t.concurrent_mean_slip_pct,
        -t.slip_improvement_pct,
        t.thesis.concurrent_mean_slip_pct,
        t.thesis.slip_improvement_pct,
        -t.fuel_improvement_vs_best_em_pct,
    )
}
