//! `hevdp tables`: the controller's four tables from the optimal traces of the three problems
//! (SPEC 6; thesis Figs. 4.1, 4.4, 4.7), in the `hev-tables` format with provenance.

use std::collections::BTreeMap;

use hev_tables::{Provenance, TableSet, names};

use crate::problems::{SLIP_METRIC_MIN_SPEED_M_PER_S, SolveResult, TraceRow};
use crate::rules::{Binning, table_1d, table_2d};

/// Axis names the controller looks tables up by (`hev-control`'s constants).
pub const AXIS_TORQUE_DEMAND: &str = "torque_demand";
/// SOC axis.
pub const AXIS_SOC: &str = "soc";
/// Slip axis.
pub const AXIS_SLIP: &str = "slip";
/// Torque-demand bins of every table.
pub const TORQUE_BINS: usize = 24;
/// SOC bins of the 2-D slip table.
pub const SOC_BINS: usize = 8;
/// Slip bins of the 2-D SOC table.
pub const SLIP_BINS: usize = 8;

/// Counts of empty bins that were filled, per table (reported, and kept in the provenance notes).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct FillReport {
    /// Table name and number of empty bins filled.
    pub empty_bins: Vec<(String, usize)>,
}

fn moving(trace: &[TraceRow]) -> Vec<&TraceRow> {
    trace
        .iter()
        .filter(|r| r.speed_mps > SLIP_METRIC_MIN_SPEED_M_PER_S)
        .collect()
}

fn column(rows: &[&TraceRow], f: impl Fn(&TraceRow) -> f64) -> Vec<f64> {
    rows.iter().map(|r| f(r)).collect()
}

/// Derives the four tables from the EM, VSC and concurrent solutions of one cycle.
pub fn derive_tables(
    em: &SolveResult,
    vsc: &SolveResult,
    concurrent: &SolveResult,
    mu: f64,
) -> anyhow::Result<(TableSet, FillReport)> {
    let em_rows = moving(&em.trace);
    let vsc_rows = moving(&vsc.trace);
    let cc_rows = moving(&concurrent.trace);
    let torque = |rows: &[&TraceRow]| {
        Binning::robust(
            AXIS_TORQUE_DEMAND,
            "N.m",
            &column(rows, |r| r.torque_demand_nm),
            TORQUE_BINS,
            100.0,
        )
    };
    let mut report = FillReport { empty_bins: vec![] };

    let t_em = torque(&em_rows);
    let (soc_1d, e1) = table_1d(
        "soc_desired",
        "1",
        "mean optimal SOC per torque-demand bin of the EM-only DP (thesis Fig. 4.7)",
        &t_em,
        &column(&em_rows, |r| r.torque_demand_nm),
        &column(&em_rows, |r| r.soc),
    )?;
    report
        .empty_bins
        .push((names::SOC_DESIRED_BY_TORQUE.into(), e1));

    let t_vsc = torque(&vsc_rows);
    let (slip_1d, e2) = table_1d(
        "slip_desired",
        "1",
        "mean optimal wheel slip per torque-demand bin of the VSC-only DP (thesis Fig. 4.4)",
        &t_vsc,
        &column(&vsc_rows, |r| r.torque_demand_nm),
        &column(&vsc_rows, |r| r.slip),
    )?;
    report
        .empty_bins
        .push((names::SLIP_DESIRED_BY_TORQUE.into(), e2));

    let t_cc = torque(&cc_rows);
    let soc_axis = Binning::robust(AXIS_SOC, "1", &column(&cc_rows, |r| r.soc), SOC_BINS, 0.02);
    let slip_axis = Binning::robust(
        AXIS_SLIP,
        "1",
        &column(&cc_rows, |r| r.slip),
        SLIP_BINS,
        0.002,
    );
    let t_col = column(&cc_rows, |r| r.torque_demand_nm);
    let (slip_2d, e3) = table_2d(
        "slip_desired",
        "1",
        "mean optimal wheel slip per torque-demand and SOC bin of the concurrent DP (thesis Fig. 4.1)",
        &t_cc,
        &soc_axis,
        &t_col,
        &column(&cc_rows, |r| r.soc),
        &column(&cc_rows, |r| r.slip),
    )?;
    report
        .empty_bins
        .push((names::SLIP_DESIRED_BY_TORQUE_SOC.into(), e3));
    let (soc_2d, e4) = table_2d(
        "soc_desired",
        "1",
        "mean optimal SOC per torque-demand and wheel-slip bin of the concurrent DP (thesis Fig. 4.1)",
        &t_cc,
        &slip_axis,
        &t_col,
        &column(&cc_rows, |r| r.slip),
        &column(&cc_rows, |r| r.soc),
    )?;
    report
        .empty_bins
        .push((names::SOC_DESIRED_BY_TORQUE_SLIP.into(), e4));

    let s = &concurrent.summary;
    let mut grid = BTreeMap::new();
    if let serde_json::Value::Object(m) = &s.grid {
        for (k, v) in m {
            grid.insert(k.clone(), v.clone());
        }
    }
    let provenance = Provenance {
        cycle: s.cycle.clone(),
        problem: "em+vsc+concurrent".into(),
        grid,
        dp_cost: s.cost,
        dp_cost_unit: s.cost_unit.clone(),
        tool: "hevdp".into(),
        tool_version: env!("CARGO_PKG_VERSION").into(),
        notes: Some(format!(
            "road friction {mu}; concurrent slip weight {} g per unit slip and second; optimal fuel EM {:.4} l/100 km, concurrent {:.4} l/100 km; mean slip VSC {:.4} %, concurrent {:.4} %; bins: torque {TORQUE_BINS}, soc {SOC_BINS}, slip {SLIP_BINS}; empty bins filled (1-D linear, 2-D inverse-distance): {}",
            s.slip_weight_g_per_s.unwrap_or(0.0),
            em.summary.fuel_l_per_100km,
            s.fuel_l_per_100km,
            vsc.summary.mean_slip_pct,
            s.mean_slip_pct,
            report
                .empty_bins
                .iter()
                .map(|(n, e)| format!("{n} {e}"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    };
    let mut set = TableSet::new(provenance);
    set.insert(names::SOC_DESIRED_BY_TORQUE, soc_1d);
    set.insert(names::SLIP_DESIRED_BY_TORQUE, slip_1d);
    set.insert(names::SLIP_DESIRED_BY_TORQUE_SOC, slip_2d);
    set.insert(names::SOC_DESIRED_BY_TORQUE_SLIP, soc_2d);
    set.validate()?;
    Ok((set, report))
}
