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

/// The comparison (the `hevdp compare --json` object). Slips are the regulated slip
/// |RRSR - 0.5| (thesis eq. 2.16, the DP's cost) unless named `tyre_slip` (SPEC 9's mean tyre
/// slip, reported beside it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct Table33 {
    pub cycle: String,
    pub mu_mean: f64,
    /// EM only with its own (most accurate) boundary method.
    pub em_fuel_l_per_100km: f64,
    /// EM only with the concurrent problem's boundary method (equal discretization).
    pub em_same_method_fuel_l_per_100km: f64,
    pub em_same_method_boundary: String,
    /// Slips of the EM-only solution (static split), %, for reference.
    pub em_rrsr_slip_pct: f64,
    pub em_tyre_slip_pct: f64,
    /// The thesis's VSC only: the engine-only vehicle.
    pub vsc_rrsr_slip_pct: f64,
    pub vsc_tyre_slip_pct: f64,
    /// VSC only on the hybrid vehicle, the EM held at the EM-only optimum.
    pub vsc_hybrid_fuel_l_per_100km: f64,
    pub vsc_hybrid_rrsr_slip_pct: f64,
    pub vsc_hybrid_tyre_slip_pct: f64,
    pub concurrent_fuel_l_per_100km: f64,
    pub concurrent_rrsr_slip_pct: f64,
    pub concurrent_tyre_slip_pct: f64,
    /// Concurrent with slip weight 0: fuel alone, the split free.
    pub concurrent_fuel_only_l_per_100km: f64,
    /// (EM - concurrent) / EM at equal discretization, %.
    pub fuel_improvement_pct: f64,
    /// (EM - concurrent) / EM with EM at its own boundary method, %.
    pub fuel_improvement_vs_best_em_pct: f64,
    /// (VSC - concurrent) / VSC, regulated slip, the thesis's engine-only VSC, %.
    pub slip_improvement_pct: f64,
    /// (VSC hybrid - concurrent) / VSC hybrid, regulated slip: one vehicle, %.
    pub slip_improvement_vs_hybrid_pct: f64,
    /// What a free split is worth for fuel: EM (static split, equal discretization) minus
    /// concurrent with slip weight 0, l/100 km.
    pub tsf_fuel_value_l_per_100km: f64,
    pub em_soc_end: f64,
    pub concurrent_soc_end: f64,
    /// Solve times of EM, VSC, VSC hybrid, concurrent, concurrent fuel only, s.
    pub solve_s: [f64; 5],
    pub slip_weight_g_per_s: Option<f64>,
    pub thesis: ThesisTable33,
}

/// The solves the comparison is built from.
#[allow(missing_docs)]
pub struct Solves<'a> {
    /// EM only with its own boundary method.
    pub em: &'a Summary,
    /// EM only with the concurrent problem's boundary method.
    pub em_same: &'a Summary,
    pub vsc: &'a Summary,
    pub vsc_hybrid: &'a Summary,
    pub concurrent: &'a Summary,
    /// Concurrent with slip weight 0.
    pub concurrent_fuel_only: &'a Summary,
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

/// Builds the comparison from the solves.
pub fn table_3_3(s: &Solves<'_>) -> Table33 {
    let change = |from: f64, to: f64| 100.0 * (from - to) / from;
    Table33 {
        cycle: s.em.cycle.clone(),
        mu_mean: s.em.mu_mean,
        em_fuel_l_per_100km: s.em.fuel_l_per_100km,
        em_same_method_fuel_l_per_100km: s.em_same.fuel_l_per_100km,
        em_same_method_boundary: s.em_same.boundary.clone(),
        em_rrsr_slip_pct: s.em.mean_rrsr_slip_pct,
        em_tyre_slip_pct: s.em.mean_slip_pct,
        vsc_rrsr_slip_pct: s.vsc.mean_rrsr_slip_pct,
        vsc_tyre_slip_pct: s.vsc.mean_slip_pct,
        vsc_hybrid_fuel_l_per_100km: s.vsc_hybrid.fuel_l_per_100km,
        vsc_hybrid_rrsr_slip_pct: s.vsc_hybrid.mean_rrsr_slip_pct,
        vsc_hybrid_tyre_slip_pct: s.vsc_hybrid.mean_slip_pct,
        concurrent_fuel_l_per_100km: s.concurrent.fuel_l_per_100km,
        concurrent_rrsr_slip_pct: s.concurrent.mean_rrsr_slip_pct,
        concurrent_tyre_slip_pct: s.concurrent.mean_slip_pct,
        concurrent_fuel_only_l_per_100km: s.concurrent_fuel_only.fuel_l_per_100km,
        fuel_improvement_pct: change(s.em_same.fuel_l_per_100km, s.concurrent.fuel_l_per_100km),
        fuel_improvement_vs_best_em_pct: change(
            s.em.fuel_l_per_100km,
            s.concurrent.fuel_l_per_100km,
        ),
        slip_improvement_pct: change(s.vsc.mean_rrsr_slip_pct, s.concurrent.mean_rrsr_slip_pct),
        slip_improvement_vs_hybrid_pct: change(
            s.vsc_hybrid.mean_rrsr_slip_pct,
            s.concurrent.mean_rrsr_slip_pct,
        ),
        tsf_fuel_value_l_per_100km: s.em_same.fuel_l_per_100km
            - s.concurrent_fuel_only.fuel_l_per_100km,
        em_soc_end: s.em.soc_end,
        concurrent_soc_end: s.concurrent.soc_end,
        solve_s: [
            s.em.solve_s,
            s.vsc.solve_s,
            s.vsc_hybrid.solve_s,
            s.concurrent.solve_s,
            s.concurrent_fuel_only.solve_s,
        ],
        slip_weight_g_per_s: s.concurrent.slip_weight_g_per_s,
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
        "DP on {} at mean mu {:.2} (thesis Table 3.3 analogue; slip = |RRSR - 0.5|, tyre slip beside)\n\n\
         | case | fuel l/100 km (ours) | fuel (thesis) | slip % (ours) | tyre slip % | slip (thesis) |\n\
         |---|---|---|---|---|---|\n\
         | EM only (boundary line) | {:.3} | {:.1} | ({:.4}) | ({:.4}) | - |\n\
         | EM only ({}, as concurrent) | {:.3} | - | - | - | - |\n\
         | VSC only (engine-only vehicle) | - | - | {:.4} | {:.4} | {:.1} |\n\
         | VSC only (hybrid, EM at the EM optimum) | {:.3} | - | {:.4} | {:.4} | - |\n\
         | concurrent | {:.3} ({:+.2} %) | {:.1} (-{:.2} %) | {:.4} ({:+.2} %) | {:.4} | {:.2} (-{:.1} %) |\n\
         | concurrent, slip weight 0 | {:.3} | - | - | - | - |\n\n\
         Fuel change of concurrent against EM at equal discretization; against the boundary-line EM {:+.2} %. \
         Slip change against the hybrid VSC only {:+.2} %. A free split is worth {:.4} l/100 km of fuel.\n",
        t.cycle,
        t.mu_mean,
        t.em_fuel_l_per_100km,
        t.thesis.em_fuel_l_per_100km,
        t.em_rrsr_slip_pct,
        t.em_tyre_slip_pct,
        t.em_same_method_boundary,
        t.em_same_method_fuel_l_per_100km,
        t.vsc_rrsr_slip_pct,
        t.vsc_tyre_slip_pct,
        t.thesis.vsc_mean_slip_pct,
        t.vsc_hybrid_fuel_l_per_100km,
        t.vsc_hybrid_rrsr_slip_pct,
        t.vsc_hybrid_tyre_slip_pct,
        t.concurrent_fuel_l_per_100km,
        -t.fuel_improvement_pct,
        t.thesis.concurrent_fuel_l_per_100km,
        t.thesis.fuel_improvement_pct,
        t.concurrent_rrsr_slip_pct,
        -t.slip_improvement_pct,
        t.concurrent_tyre_slip_pct,
        t.thesis.concurrent_mean_slip_pct,
        t.thesis.slip_improvement_pct,
        t.concurrent_fuel_only_l_per_100km,
        -t.fuel_improvement_vs_best_em_pct,
        -t.slip_improvement_vs_hybrid_pct,
        t.tsf_fuel_value_l_per_100km,
    )
}
