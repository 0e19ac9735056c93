//! `hevdp tables`: the controller's rule tables from the optimal traces of the DP over a
//! training set of cycles, road frictions and initial SOCs (SPEC 6; thesis ch. 4, Figs. 4.1,
//! 4.4, 4.7), in the `hev-tables` format with provenance.
//!
//! Three families of tables, one per DP problem (`hev-control`'s `names`):
//! - `em.*` from the EM-only DP: the engine-on share of the traction steps and the TSR while
//!   the engine runs, over (wheel power demand, speed, SOC); the desired SOC over (torque
//!   demand, speed);
//! - `vsc.*` from the hybrid VSC-only DP: the optimal TSF over (torque demand, speed) and the
//!   optimal regulated slip over (torque demand, speed);
//! - `concurrent.*` from the concurrent DP: the same five quantities, the desired SOC over
//!   (torque demand, slip) and the desired slip over (torque demand, SOC) as in thesis 4.3.
//!
//! Each table starts with its axes and drops, one at a time, the axis along which it is flattest
//! while that axis moves the value by less than the table's tolerance (the report lists every
//! axis's range and whether it was kept): a table only varies along axes that carry
//! information, and one flat along every axis is a constant.

use std::collections::BTreeMap;

use hev_control::{AXIS_SLIP, AXIS_SOC, AXIS_TORQUE_DEMAND, AXIS_VEHICLE_SPEED, AXIS_WHEEL_POWER};
use hev_tables::{Provenance, Table, TableSet};
use serde::Serialize;

use crate::problems::{SLIP_METRIC_MIN_SPEED_M_PER_S, SOC_START, SolveResult, TraceRow};
use crate::rules::{Binning, table_nd};

/// Bins per axis.
const BINS_TORQUE: usize = 16;
const BINS_POWER: usize = 16;
const BINS_SPEED: usize = 8;
const BINS_SOC: usize = 6;
const BINS_SLIP: usize = 6;

/// One training case's solutions (the three problems on one cycle, friction and initial SOC).
pub struct CaseSolutions {
    /// Label, e.g. `ftp75@0.9 soc 0.45`.
    pub label: String,
    /// Initial SOC of the EM and concurrent solves.
    pub soc_start: f64,
    /// EM-only DP.
    pub em: SolveResult,
    /// Hybrid VSC-only DP (`None` where only the EM and concurrent problems were solved).
    pub vsc_hybrid: Option<SolveResult>,
    /// Concurrent DP.
    pub concurrent: SolveResult,
}

/// What the extraction found for one table.
#[derive(Debug, Clone, Serialize)]
pub struct TableReport {
    /// Table name.
    pub name: String,
    /// Samples it was extracted from.
    pub samples: usize,
    /// Per candidate axis: the largest change of the value along it (between bins with data),
    /// and whether the axis was kept.
    pub axes: Vec<AxisReport>,
    /// Tolerance below which an axis counts as flat.
    pub tolerance: f64,
    /// Smallest and largest value of the table.
    pub value_range: (f64, f64),
    /// Empty cells filled (inverse-distance weighting).
    pub empty_cells: usize,
}

/// One axis of a [`TableReport`].
#[derive(Debug, Clone, Serialize)]
pub struct AxisReport {
    /// Axis name.
    pub axis: String,
    /// Largest change of the value along the axis when it was last considered.
    pub range: f64,
    /// Kept in the table.
    pub kept: bool,
}

/// One traced sample with its signals.
#[derive(Debug, Clone, Copy)]
struct Sample {
    torque_nm: f64,
    power_w: f64,
    speed_m_per_s: f64,
    soc: f64,
    slip: f64,
    tsr: f64,
    tsf: f64,
}

impl Sample {
    fn signal(&self, axis: &str) -> f64 {
        match axis {
            AXIS_TORQUE_DEMAND => self.torque_nm,
            AXIS_WHEEL_POWER => self.power_w,
            AXIS_VEHICLE_SPEED => self.speed_m_per_s,
            AXIS_SOC => self.soc,
            AXIS_SLIP => self.slip,
            _ => f64::NAN,
        }
    }
}

fn samples(trace: &[TraceRow], wheel_radius_m: f64) -> Vec<Sample> {
    trace
        .iter()
        .filter(|r| r.speed_mps > SLIP_METRIC_MIN_SPEED_M_PER_S)
        .map(|r| Sample {
            torque_nm: r.torque_demand_nm,
            power_w: r.torque_demand_nm * r.speed_mps / wheel_radius_m,
            speed_m_per_s: r.speed_mps,
            soc: r.soc,
            slip: r.rrsr_slip,
            tsr: r.tsr,
            tsf: r.tsf,
        })
        .collect()
}

/// One table to extract: its name, quantity, candidate axes, the samples' value and the
/// tolerance of its flatness test.
struct Spec<'a> {
    name: String,
    quantity: &'a str,
    description: &'a str,
    axes: &'a [(&'a str, &'a str, usize)],
    value: fn(&Sample) -> f64,
    tolerance: f64,
}

fn binning(axis: (&str, &str, usize), data: &[Sample]) -> Binning {
    let (name, unit, bins) = axis;
    let xs: Vec<f64> = data.iter().map(|s| s.signal(name)).collect();
    let min_span = match name {
        AXIS_SOC => 0.02,
        AXIS_SLIP => 1e-4,
        AXIS_VEHICLE_SPEED => 1.0,
        AXIS_WHEEL_POWER => 1000.0,
        _ => 100.0,
    };
    Binning::robust(name, unit, &xs, bins, min_span)
}

/// Extracts one table, dropping flat axes one at a time.
fn extract(spec: &Spec<'_>, data: &[Sample]) -> anyhow::Result<(Table, TableReport)> {
    anyhow::ensure!(
        !data.is_empty(),
        "table '{}': the training traces have no sample for it",
        spec.name
    );
    let values: Vec<f64> = data.iter().map(spec.value).collect();
    let mut kept: Vec<(&str, &str, usize)> = spec.axes.to_vec();
    let mut dropped: Vec<AxisReport> = Vec::new();
    loop {
        let bins: Vec<Binning> = kept.iter().map(|&a| binning(a, data)).collect();
        let coords: Vec<Vec<f64>> = kept
            .iter()
            .map(|(name, _, _)| data.iter().map(|s| s.signal(name)).collect())
            .collect();
        let nd = table_nd(
            spec.quantity,
            "1",
            spec.description,
            &bins,
            &coords,
            &values,
        )?;
        let flattest = nd
            .axis_ranges
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1));
        if let Some((i, &range)) = flattest.filter(|(_, r)| **r < spec.tolerance) {
            dropped.push(AxisReport {
                axis: kept[i].0.into(),
                range,
                kept: false,
            });
            kept.remove(i);
            continue;
        }
        let mut axes: Vec<AxisReport> = kept
            .iter()
            .zip(&nd.axis_ranges)
            .map(|((name, _, _), &range)| AxisReport {
                axis: (*name).into(),
                range,
                kept: true,
            })
            .collect();
        axes.extend(dropped);
        let lo = nd
            .table
            .values
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let hi = nd
            .table
            .values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let report = TableReport {
            name: spec.name.clone(),
            samples: data.len(),
            axes,
            tolerance: spec.tolerance,
            value_range: (lo, hi),
            empty_cells: nd.empty_cells,
        };
        return Ok((nd.table, report));
    }
}

const POWER: (&str, &str, usize) = (AXIS_WHEEL_POWER, "W", BINS_POWER);
const SPEED: (&str, &str, usize) = (AXIS_VEHICLE_SPEED, "m/s", BINS_SPEED);
const SOC: (&str, &str, usize) = (AXIS_SOC, "1", BINS_SOC);
const TORQUE: (&str, &str, usize) = (AXIS_TORQUE_DEMAND, "N.m", BINS_TORQUE);
const SLIP: (&str, &str, usize) = (AXIS_SLIP, "1", BINS_SLIP);

/// Tolerances of the flatness test, on the scale of each quantity: 2 % of the engine-on share
/// and of the TSF range [0, 1], 0.04 of TSR (2 % of [0, 2]), 0.005 of SOC (a sixtieth of the
/// DP's SOC range), and 1e-5 of regulated slip (a tenth of the smallest slip the plant's VSC
/// acts on in practice, 1e-4).
const TOL_SHARE: f64 = 0.02;
const TOL_TSR: f64 = 0.04;
const TOL_SOC: f64 = 0.005;
const TOL_TSF: f64 = 0.02;
const TOL_SLIP: f64 = 1e-5;

/// The energy manager's tables of one family from its traces.
fn em_family(
    family: &str,
    all: &[Sample],
    sustaining: &[Sample],
    slip_axis_for_soc: bool,
) -> anyhow::Result<Vec<(Table, TableReport)>> {
    let traction: Vec<Sample> = all.iter().copied().filter(|s| s.torque_nm > 0.0).collect();
    let running: Vec<Sample> = traction.iter().copied().filter(|s| s.tsr > 0.0).collect();
    let soc_axes: &[(&str, &str, usize)] = if slip_axis_for_soc {
        &[TORQUE, SLIP]
    } else {
        &[TORQUE, SPEED]
    };
    Ok(vec![
        extract(
            &Spec {
                name: format!("{family}.{}", hev_control::names::ENGINE_ON_SHARE),
                quantity: "engine_on_share",
                description: "share of the DP's traction steps with the engine running",
                axes: &[POWER, SPEED, SOC],
                value: |s| if s.tsr > 0.0 { 1.0 } else { 0.0 },
                tolerance: TOL_SHARE,
            },
            &traction,
        )?,
        extract(
            &Spec {
                name: format!("{family}.{}", hev_control::names::TSR_RUNNING),
                quantity: "tsr",
                description: "mean DP TSR of the traction steps with the engine running",
                axes: &[POWER, SPEED, SOC],
                value: |s| s.tsr,
                tolerance: TOL_TSR,
            },
            &running,
        )?,
        extract(
            &Spec {
                name: format!("{family}.{}", hev_control::names::SOC_DESIRED),
                quantity: "soc_desired",
                description: "mean DP SOC of the charge-sustaining solves (thesis Figs. 4.7, 4.9)",
                axes: soc_axes,
                value: |s| s.soc,
                tolerance: TOL_SOC,
            },
            sustaining,
        )?,
    ])
}

/// The stability controller's tables of one family from its traces.
fn vsc_family(
    family: &str,
    all: &[Sample],
    soc_axis_for_slip: bool,
) -> anyhow::Result<Vec<(Table, TableReport)>> {
    let slip_axes: &[(&str, &str, usize)] = if soc_axis_for_slip {
        &[TORQUE, SOC]
    } else {
        &[TORQUE, SPEED]
    };
    Ok(vec![
        extract(
            &Spec {
                name: format!("{family}.{}", hev_control::names::TSF_DESIRED),
                quantity: "tsf_desired",
                description: "mean DP front share TSF (traction and braking)",
                axes: &[TORQUE, SPEED],
                value: |s| s.tsf,
                tolerance: TOL_TSF,
            },
            all,
        )?,
        extract(
            &Spec {
                name: format!("{family}.{}", hev_control::names::SLIP_DESIRED),
                quantity: "slip_desired",
                description: "mean DP regulated slip |RRSR - 0.5| (thesis Figs. 4.4, 4.10)",
                axes: slip_axes,
                value: |s| s.slip,
                tolerance: TOL_SLIP,
            },
            all,
        )?,
    ])
}

/// Derives the controller's tables from the training cases' solutions.
pub fn derive_tables(
    cases: &[CaseSolutions],
    wheel_radius_m: f64,
) -> anyhow::Result<(TableSet, Vec<TableReport>)> {
    anyhow::ensure!(!cases.is_empty(), "no training case");
    let collect = |f: &dyn Fn(&CaseSolutions) -> Option<&SolveResult>, sustaining_only: bool| {
        cases
            .iter()
            .filter(|c| !sustaining_only || (c.soc_start - SOC_START).abs() < 1e-9)
            .filter_map(f)
            .flat_map(|r| samples(&r.trace, wheel_radius_m))
            .collect::<Vec<Sample>>()
    };
    let em_all = collect(&|c| Some(&c.em), false);
    let em_sustaining = collect(&|c| Some(&c.em), true);
    let vsc_all = collect(&|c| c.vsc_hybrid.as_ref(), false);
    let cc_all = collect(&|c| Some(&c.concurrent), false);
    let cc_sustaining = collect(&|c| Some(&c.concurrent), true);

    let mut tables = em_family(hev_control::names::EM, &em_all, &em_sustaining, false)?;
    tables.extend(vsc_family(hev_control::names::VSC, &vsc_all, false)?);
    tables.extend(em_family(
        hev_control::names::CONCURRENT,
        &cc_all,
        &cc_sustaining,
        true,
    )?);
    tables.extend(vsc_family(hev_control::names::CONCURRENT, &cc_all, true)?);

    let mut set = TableSet::new(provenance(cases));
    let mut reports = Vec::new();
    for (table, report) in tables {
        set.insert(report.name.clone(), table);
        reports.push(report);
    }
    set.validate()?;
    Ok((set, reports))
}

fn provenance(cases: &[CaseSolutions]) -> Provenance {
    let first = &cases[0].concurrent.summary;
    let mut grid = BTreeMap::new();
    if let serde_json::Value::Object(m) = &first.grid {
        for (k, v) in m {
            grid.insert(k.clone(), v.clone());
        }
    }
    let fuel =
        |f: &dyn Fn(&CaseSolutions) -> f64| cases.iter().map(f).sum::<f64>() / cases.len() as f64;
    Provenance {
        cycle: cases
            .iter()
            .map(|c| c.label.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        problem: "em+vsc_hybrid+concurrent".into(),
        grid,
        dp_cost: cases.iter().map(|c| c.concurrent.summary.cost).sum(),
        dp_cost_unit: format!("{} (concurrent, summed over the cases)", first.cost_unit),
        tool: "hevdp".into(),
        tool_version: env!("CARGO_PKG_VERSION").into(),
        notes: Some(format!(
            "{} training cases; concurrent slip weight {} g per unit regulated slip and second; \
             mean optimal fuel EM {:.4} l/100 km, concurrent {:.4} l/100 km; bins: torque \
             {BINS_TORQUE}, power {BINS_POWER}, speed {BINS_SPEED}, soc {BINS_SOC}, slip \
             {BINS_SLIP}; flat axes dropped (see hevdp tables --report)",
            cases.len(),
            first.slip_weight_g_per_s.unwrap_or(0.0),
            fuel(&|c| c.em.summary.fuel_l_per_100km),
            fuel(&|c| c.concurrent.summary.fuel_l_per_100km),
        )),
    }
}
