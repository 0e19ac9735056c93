//! The thesis's three DP problems (SPEC 5; thesis 3.4) on the physics crate's simplified model,
//! as models of the generic solver:
//!
//! - EM only (eqs. 3.25-3.28): state SOC, input TSR, TSF fixed at the static load split, cost fuel;
//! - VSC only (eqs. 3.34-3.37): engine-only vehicle (no regeneration), state RRSR, input TSF,
//!   cost the regulated wheel slip |RRSR - 0.5| (thesis eq. 2.16);
//! - concurrent (eqs. 3.18-3.20): states (SOC, RRSR), inputs (TSR, TSF), cost fuel plus
//!   `slip_weight_g` grams per unit of regulated slip and second.
//!
//! The regulated slip is eq. 2.16's RRSR - 0.5, the quantity the controller's VSC regulates and
//! compares with `slip_cr` (docs/controller.md, "One slip quantity"). It vanishes where both axles
//! slip alike, which is also where the tyres' slip power loss for a given traction force is least,
//! so the slip term and the fuel term of the concurrent cost pull the split the same way.
//!
//! Everything that depends only on the stage and the inputs (the split model) is computed once,
//! for all stages in parallel, on a grid of realised front shares K: the wheel side (per K) and the
//! powertrain side (per TSR and K). A state-input evaluation then recovers the split in effect
//! at the start of the step from the RRSR state, moves it with the clutch response, interpolates
//! the tables at the mean split, and runs the battery for the SOC.

use dp_solver::{InputRef, InputSet, Model, PointModel, Row, RowOut};
use hev_physics::Vehicle;
use hev_physics::battery;
use hev_physics::driveline;
use hev_physics::mode::Mode;
use hev_physics::simplified::{self, Exogenous, STANDSTILL_SPEED_M_PER_S};
use rayon::prelude::*;

/// Shaft torque the engine-only vehicle of the VSC problem may leave unbalanced, N*m.
pub const NON_HYBRID_SHAFT_BALANCE_NM: f64 = 1.0;

/// Points of the realised-split grid the split model is tabulated on (spacing 1/32).
pub const SPLIT_POINTS: usize = 33;

/// Which of the thesis's problems.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum ProblemKind {
    /// Energy management only.
    Em,
    /// Vehicle stability only.
    Vsc,
    /// Both, concurrently.
    Concurrent,
    /// Vehicle stability on the hybrid vehicle, its energy management held at the EM-only
    /// optimum (so "concurrent against VSC only" compares one vehicle).
    #[value(name = "vsc_hybrid")]
    #[serde(rename = "vsc_hybrid")]
    VscHybrid,
}

impl ProblemKind {
    /// Name as in file names and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Em => "em",
            Self::Vsc => "vsc",
            Self::Concurrent => "concurrent",
            Self::VscHybrid => "vsc_hybrid",
        }
    }
}

/// Tabulated split model of one stage; its powertrain points are in [`SplitModel::points`].
#[derive(Debug, Clone)]
pub struct StageTables {
    /// The step needs traction (RRSR depends on the split).
    pub traction: bool,
    /// RRSR per split grid point (traction steps; 0.5 otherwise), NaN where infeasible.
    pub rrsr: [f64; SPLIT_POINTS],
    /// Lowest and highest feasible split grid index (traction), `None` if no split is feasible.
    pub feasible_range: Option<(usize, usize)>,
    /// The stage's first point in [`SplitModel::points`]: its tabulated TSRs follow as rows of
    /// [`SPLIT_POINTS`] splits.
    pub first_point: usize,
}

/// One tabulated (TSR, split) point: fuel g, battery terminal power W, motor electric power W,
/// and the regulated slip |RRSR - 0.5| at the realised split (thesis eq. 2.16). One array per
/// point, so that an interpolation reads the two points it needs from one or two cache lines.
pub type SplitPoint = [f64; 4];

/// The exogenous data and the tabulated split model of a whole cycle.
#[derive(Debug, Clone)]
pub struct SplitModel {
    /// The vehicle.
    pub veh: Vehicle,
    /// Exogenous data per stage.
    pub exo: Vec<Exogenous>,
    /// TSR values the powertrain side is tabulated for (the input grid).
    pub tsr_values: Vec<f64>,
    /// Regeneration allowed (false for the VSC-only problem's non-hybrid vehicle).
    pub regen_enabled: bool,
    /// Tables per stage.
    pub stages: Vec<StageTables>,
    /// The points of every stage, stage after stage (see [`StageTables::first_point`]).
    pub points: Vec<SplitPoint>,
    /// Feasible (wheel and powertrain side), per point.
    pub feasible: Vec<bool>,
    /// Per TSR, its row among the tabulated ones of a stage off traction, `None` if it is not
    /// tabulated there (see [`off_traction_rows`]).
    pub off_traction_rows: Vec<Option<usize>>,
    /// Step length, s.
    pub dt_s: f64,
}

/// Split value of grid point `j`.
#[inline]
pub fn split_value(j: usize) -> f64 {
    j as f64 / (SPLIT_POINTS - 1) as f64
}

impl SplitModel {
    /// Tabulates every stage (in parallel), into one allocation for all stages: tens of MB that
    /// otherwise grow two allocator arenas in small steps, each growth a system call.
    pub fn new(
        veh: &Vehicle,
        exo: Vec<Exogenous>,
        tsr_values: Vec<f64>,
        regen_enabled: bool,
        dt_s: f64,
    ) -> Self {
        let off_traction_rows = off_traction_rows(&tsr_values);
        let off_traction_len = off_traction_rows.iter().flatten().count();
        let stage_len = |e: &Exogenous| {
            let rows = if simplified::is_traction(veh, e) {
                tsr_values.len()
            } else {
                off_traction_len
            };
            rows * SPLIT_POINTS
        };
        let total: usize = exo.iter().map(stage_len).sum();
        let mut points = vec![[0.0; 4]; total];
        let mut feasible = vec![false; total];
        let mut parts = Vec::with_capacity(exo.len());
        let (mut points_left, mut feasible_left) = (&mut points[..], &mut feasible[..]);
        let mut first_point = 0;
        for e in &exo {
            let len = stage_len(e);
            let (p, rest) = std::mem::take(&mut points_left).split_at_mut(len);
            points_left = rest;
            let (f, rest) = std::mem::take(&mut feasible_left).split_at_mut(len);
            feasible_left = rest;
            parts.push((first_point, p, f));
            first_point += len;
        }
        let tabulation = Tabulation {
            veh,
            tsr_values: &tsr_values,
            off_traction_rows: &off_traction_rows,
            regen: regen_enabled,
            dt_s,
        };
        let stages = parts
            .into_par_iter()
            .zip(&exo)
            .map(|((first, p, f), e)| tabulation.stage(e, first, p, f))
            .collect();
        Self {
            veh: veh.clone(),
            exo,
            tsr_values,
            regen_enabled,
            stages,
            points,
            feasible,
            off_traction_rows,
            dt_s,
        }
    }

    /// Number of stages.
    pub fn len(&self) -> usize {
        self.exo.len()
    }

    /// Whether the cycle has no stage.
    pub fn is_empty(&self) -> bool {
        self.exo.is_empty()
    }

    /// The split in effect at the start of stage `k` given RRSR (inverse of the stage's RRSR(K)
    /// table; the command `tsf` where RRSR does not depend on the split).
    #[inline]
    pub fn split_from_rrsr(&self, k: usize, rrsr: f64, tsf: f64) -> f64 {
        let st = &self.stages[k];
        let Some((lo, hi)) = st.feasible_range.filter(|_| st.traction) else {
            return tsf;
        };
        let r = &st.rrsr;
        if (r[lo] - r[hi]).abs() < 1e-9 {
            return tsf;
        }
        // RRSR falls with the front share on traction steps.
        if rrsr >= r[lo] {
            return split_value(lo);
        }
        if rrsr <= r[hi] {
            return split_value(hi);
        }
        let mut a = lo;
        let mut b = hi;
        while b - a > 1 {
            let m = (a + b) / 2;
            if r[m] >= rrsr { a = m } else { b = m }
        }
        let w = (r[a] - rrsr) / (r[a] - r[b]);
        split_value(a) + w * (split_value(b) - split_value(a))
    }

    /// How RRSR `rrsr` enters stage `k`: the bits of the split at the start of the stage, or
    /// `None` where [`SplitModel::split_from_rrsr`] ignores RRSR (it returns the command). Two
    /// RRSR values with the same key give every (TSR, TSF) the same transition.
    #[inline]
    pub fn rrsr_key(&self, k: usize, rrsr: f64) -> Option<u64> {
        let start = self.split_from_rrsr(k, rrsr, f64::NAN);
        (!start.is_nan()).then(|| start.to_bits())
    }

    /// RRSR at stage `k` for a realised split (0.5 where RRSR does not depend on it).
    #[inline]
    pub fn rrsr_at(&self, k: usize, split: f64) -> f64 {
        let st = &self.stages[k];
        let Some((lo, hi)) = st.feasible_range.filter(|_| st.traction) else {
            return 0.5;
        };
        let x = (split.clamp(split_value(lo), split_value(hi))) * (SPLIT_POINTS - 1) as f64;
        let j = (x.floor() as usize).min(hi.saturating_sub(1)).max(lo);
        if hi == lo {
            return st.rrsr[lo];
        }
        let w = x - j as f64;
        st.rrsr[j] + w * (st.rrsr[j + 1] - st.rrsr[j])
    }

    /// Interpolated split-model values of stage `k`, TSR index `t`, at realised split `split`:
    /// (fuel g, battery power W, motor power W, regulated slip |RRSR - 0.5|), or `None` when
    /// infeasible.
    #[inline]
    pub fn lookup(&self, k: usize, t: usize, split: f64) -> Option<(f64, f64, f64, f64)> {
        let st = &self.stages[k];
        // Off traction only some TSRs are tabulated; the others are infeasible there.
        let row = if st.traction {
            t
        } else {
            self.off_traction_rows[t]?
        };
        let x = split.clamp(0.0, 1.0) * (SPLIT_POINTS - 1) as f64;
        let j = (x.floor() as usize).min(SPLIT_POINTS - 2);
        let w = x - j as f64;
        let a = st.first_point + row * SPLIT_POINTS + j;
        let b = a + 1;
        let need_b = w > 1e-12;
        if !self.feasible[a] || (need_b && !self.feasible[b]) {
            return None;
        }
        let (pa, pb) = (&self.points[a], &self.points[b]);
        let lerp = |q: usize| {
            if need_b {
                pa[q] + w * (pb[q] - pa[q])
            } else {
                pa[q]
            }
        };
        Some((lerp(0), lerp(1), lerp(2), lerp(3)))
    }

    /// One transition of the tabulated model: `(next soc, next rrsr, fuel g, regulated slip)` or
    /// `None`.
    pub fn transition(
        &self,
        k: usize,
        t: usize,
        tsf: f64,
        soc: f64,
        rrsr: f64,
    ) -> Option<(f64, f64, f64, f64)> {
        let (split_end, split_mean) = self.split_response(k, tsf, rrsr);
        let (fuel, p_batt, p_motor, slip) = self.lookup(k, t, split_mean)?;
        let soc_next = battery_soc_next(&self.veh, soc, p_batt, p_motor, self.dt_s)?;
        Some((soc_next, self.rrsr_next(k, split_end), fuel, slip))
    }

    /// Split at the end and mean split of stage `k` for command `tsf` from state `rrsr`.
    #[inline]
    pub fn split_response(&self, k: usize, tsf: f64, rrsr: f64) -> (f64, f64) {
        let start = self.split_from_rrsr(k, rrsr, tsf);
        self.veh
            .transfer_case
            .clutch_response(start, tsf, self.dt_s)
    }

    /// RRSR at the start of stage `k + 1` for the split at the end of stage `k`.
    #[inline]
    pub fn rrsr_next(&self, k: usize, split_end: f64) -> f64 {
        self.rrsr_at((k + 1).min(self.len() - 1), split_end)
    }
}

/// The battery side of the simplified model: next SOC for terminal power `p_batt_w` (motor power
/// `p_motor_w` for the motor's current limit), or `None` when infeasible.
#[inline]
pub fn battery_soc_next(
    veh: &Vehicle,
    soc: f64,
    p_batt_w: f64,
    p_motor_w: f64,
    dt_s: f64,
) -> Option<f64> {
    let b = simplified::battery_side(veh, soc, p_batt_w, p_motor_w, dt_s);
    if b.infeasible.is_some() {
        None
    } else {
        Some(b.soc_next)
    }
}

/// The battery side over the SOC states `soc` of a row at battery and motor power `powers_w`
/// (W): the next SOC and `cost` where feasible, the SOC itself at infinite cost where not.
#[inline(always)]
fn battery_row<const NX: usize>(
    split: &SplitModel,
    soc: &[f64],
    powers_w: (f64, f64),
    cost: f64,
    out: &mut RowOut<'_, NX>,
) {
    let (p_batt_w, p_motor_w) = powers_w;
    for (i, &x) in soc.iter().enumerate() {
        let next = battery_soc_next(&split.veh, x, p_batt_w, p_motor_w, split.dt_s);
        (out.next[0][i], out.cost[i]) = match next {
            Some(next) => (next, cost),
            None => (x, f64::INFINITY),
        };
    }
}

/// Which TSRs a stage off traction tabulates, as their rows there: off traction, TSR only says
/// whether the engine runs, so every positive TSR gives the same step. The first positive one
/// stands for them (the solver then evaluates no duplicates); the others are not tabulated and
/// infeasible.
pub fn off_traction_rows(tsr_values: &[f64]) -> Vec<Option<usize>> {
    let first_on = tsr_values.iter().position(|&v| v > 0.0);
    let mut rows = 0;
    (0..tsr_values.len())
        .map(|t| {
            (tsr_values[t] <= 0.0 || first_on == Some(t)).then(|| {
                rows += 1;
                rows - 1
            })
        })
        .collect()
}

/// What the tabulation of every stage shares.
struct Tabulation<'a> {
    veh: &'a Vehicle,
    tsr_values: &'a [f64],
    off_traction_rows: &'a [Option<usize>],
    regen: bool,
    dt_s: f64,
}

impl Tabulation<'_> {
    /// Tabulates the stage of `exo` into its `points` and `feasible` (all zero and false on
    /// entry), which start at `first_point` of the whole model's.
    fn stage(
        &self,
        exo: &Exogenous,
        first_point: usize,
        points: &mut [SplitPoint],
        feasible: &mut [bool],
    ) -> StageTables {
        let (veh, regen) = (self.veh, self.regen);
        let mut st = StageTables {
            traction: simplified::is_traction(veh, exo),
            rrsr: [0.5; SPLIT_POINTS],
            feasible_range: None,
            first_point,
        };
        let charge_max = veh.battery.params.charge_power_max_w;
        // Wheel sides do not depend on TSR on traction steps, and only on whether the engine
        // stays coupled (TSR > 0) when braking.
        let wheel = |split: f64, tsr: f64| {
            let min_shaft =
                simplified::braking_min_shaft_torque_nm(veh, exo, tsr, regen, charge_max);
            simplified::wheel_side(veh, exo, split, min_shaft)
        };
        let wheels_engine_off: Vec<_> = (0..SPLIT_POINTS)
            .map(|j| wheel(split_value(j), 0.0))
            .collect();
        let wheels_engine_on: Vec<_> = if st.traction {
            wheels_engine_off.clone()
        } else {
            (0..SPLIT_POINTS)
                .map(|j| wheel(split_value(j), 1.0))
                .collect()
        };
        if st.traction {
            let ok: Vec<bool> = wheels_engine_off.iter().map(wheel_ok).collect();
            let lo = ok.iter().position(|&o| o);
            let hi = ok.iter().rposition(|&o| o);
            if let (Some(lo), Some(hi)) = (lo, hi) {
                st.feasible_range = Some((lo, hi));
            }
            for (j, w) in wheels_engine_off.iter().enumerate() {
                st.rrsr[j] = if ok[j] { w.rrsr } else { f64::NAN };
            }
        }
        for (t, &tsr) in self.tsr_values.iter().enumerate() {
            let row = if st.traction {
                t
            } else if let Some(row) = self.off_traction_rows[t] {
                row
            } else {
                continue;
            };
            for j in 0..SPLIT_POINTS {
                let ws = if tsr > 0.0 {
                    &wheels_engine_on[j]
                } else {
                    &wheels_engine_off[j]
                };
                let i = row * SPLIT_POINTS + j;
                let pt = simplified::powertrain_side(veh, ws, tsr);
                // The VSC problem's engine-only vehicle has no motor: a step that needs one to
                // brake is infeasible. The few N*m the quasi-static balance leaves at the shaft
                // when the car creeps in first gear (inertia against driveline drag) go to the
                // clutch and brakes instead.
                let regen_blocked =
                    !regen && pt.motor_torque_nm.abs() > NON_HYBRID_SHAFT_BALANCE_NM;
                feasible[i] = wheel_ok(ws) && pt.infeasible.is_none() && !regen_blocked;
                points[i] = [
                    pt.fuel_rate_g_per_s * self.dt_s,
                    pt.battery_power_w,
                    pt.motor_electric_power_w,
                    driveline::wheel_slip_from_rrsr(ws.rrsr).abs(),
                ];
            }
        }
        st
    }
}

fn wheel_ok(w: &simplified::WheelSide) -> bool {
    w.infeasible.is_none()
}

/// The EM-only problem: x = SOC, u = TSR, TSF fixed.
pub struct EmModel<'a> {
    /// Tabulated split model (TSR grid = the input grid).
    pub split: &'a SplitModel,
    /// The fixed front share.
    pub tsf: f64,
}

impl Model<1, 1> for EmModel<'_> {
    type Stage = ();
    fn prepare(&self, _k: usize, _inputs: &InputSet<1>) {}
    // Inlined into the solver's fast kernel, compiled with it for the CPU's vector unit.
    #[inline(always)]
    fn eval_row(
        &self,
        _: &(),
        k: usize,
        u: InputRef<'_, 1>,
        row: Row<'_, 1>,
        out: &mut RowOut<'_, 1>,
    ) {
        let t = u.index[0];
        let Some((fuel, p_batt, p_motor, _slip)) = self.split.lookup(k, t, self.tsf) else {
            out.cost.fill(f64::INFINITY);
            out.next[0].fill(0.0);
            return;
        };
        battery_row(self.split, row.x0, (p_batt, p_motor), fuel, out);
    }
}

/// The VSC-only problem: x = RRSR, u = TSF, engine-only vehicle (TSR = 1, no regeneration).
pub struct VscModel<'a> {
    /// Tabulated split model with the single TSR 1 and regeneration off.
    pub split: &'a SplitModel,
}

impl PointModel<1, 1> for VscModel<'_> {
    // Inlined into the solver's fast kernel, compiled with it for the CPU's vector unit.
    #[inline(always)]
    fn point(&self, k: usize, x: [f64; 1], u: InputRef<'_, 1>) -> ([f64; 1], f64) {
        rrsr_slip_point(self.split, k, 0, u.value[0], x[0])
    }
}

/// The hybrid VSC-only problem: x = RRSR, u = TSF, the TSR of each stage given (the EM-only
/// optimum's), regeneration on.
pub struct VscHybridModel<'a> {
    /// Tabulated split model over the whole TSR grid.
    pub split: &'a SplitModel,
    /// TSR grid index of every stage.
    pub tsr_index: &'a [usize],
}

impl PointModel<1, 1> for VscHybridModel<'_> {
    fn point(&self, k: usize, x: [f64; 1], u: InputRef<'_, 1>) -> ([f64; 1], f64) {
        rrsr_slip_point(self.split, k, self.tsr_index[k], u.value[0], x[0])
    }
}

/// One state of a VSC problem at TSR index `t`: the next RRSR and the regulated slip as the
/// cost (infeasible: the RRSR stays, at infinite cost).
#[inline(always)]
fn rrsr_slip_point(split: &SplitModel, k: usize, t: usize, tsf: f64, rrsr: f64) -> ([f64; 1], f64) {
    let (split_end, split_mean) = split.split_response(k, tsf, rrsr);
    match split.lookup(k, t, split_mean) {
        Some((_, _, _, slip)) => ([split.rrsr_next(k, split_end)], slip * split.dt_s),
        None => ([rrsr], f64::INFINITY),
    }
}

/// The concurrent problem: x = (SOC, RRSR), u = (TSR, TSF), cost fuel + weight x regulated slip.
pub struct ConcurrentModel<'a> {
    /// Tabulated split model (TSR grid = input dimension 0).
    pub split: &'a SplitModel,
    /// Grams of fuel one unit of regulated slip for one second costs.
    pub slip_weight_g: f64,
    /// Battery open-circuit voltage and resistances on the SOC grid (the backward pass's rows).
    pub soc_grid: SocGridBattery,
    /// The RRSR grid (the backward pass's rows are its points): `prepare` computes the clutch
    /// response once per distinct start split of a stage and TSF.
    pub rrsr_grid: Vec<f64>,
}

/// The index of the point of the ascending `grid` whose bits are those of `x`. The grids here
/// are uniform, so the nearest index from the spacing is tried first (called once per row and
/// input of the backward pass); the binary search decides where that guess misses.
#[inline]
fn grid_point(grid: &[f64], x: f64) -> Option<usize> {
    if let [lo, .., hi] = grid {
        // Rounded to the nearest index by truncation of a non-negative position.
        let position = (x - lo) / (hi - lo) * (grid.len() - 1) as f64 + 0.5;
        if position >= 0.0 {
            let i = position as usize;
            if grid.get(i).is_some_and(|v| v.to_bits() == x.to_bits()) {
                return Some(i);
            }
        }
    }
    grid.binary_search_by(|v| v.total_cmp(&x)).ok()
}

/// The clutch's response of one stage of the concurrent problem, `(split_mean, rrsr_next)` per
/// RRSR grid point and TSF, computed once per distinct split at the start of the stage
/// ([`SplitModel::rrsr_key`]) rather than once per TSR and row.
#[derive(Debug, Clone)]
pub struct ClutchStage {
    /// Per RRSR grid point, its block in `response`.
    block: Vec<usize>,
    /// Per block, the response for every TSF of the input set's second axis.
    response: Vec<(f64, f64)>,
    tsf_points: usize,
}

impl ClutchStage {
    fn new(split: &SplitModel, k: usize, rrsr_grid: &[f64], tsf: &[f64]) -> Self {
        let mut keys: Vec<Option<u64>> = Vec::new();
        let mut response = Vec::new();
        let block = rrsr_grid
            .iter()
            .map(|&rrsr| {
                let key = split.rrsr_key(k, rrsr);
                keys.iter().position(|&b| b == key).unwrap_or_else(|| {
                    keys.push(key);
                    response.extend(tsf.iter().map(|&f| {
                        let (split_end, split_mean) = split.split_response(k, f, rrsr);
                        (split_mean, split.rrsr_next(k, split_end))
                    }));
                    keys.len() - 1
                })
            })
            .collect();
        Self {
            block,
            response,
            tsf_points: tsf.len(),
        }
    }

    /// `(split_mean, rrsr_next)` for RRSR `rrsr` if it is a point of `rrsr_grid` (bitwise).
    #[inline]
    fn get(&self, rrsr_grid: &[f64], rrsr: f64, tsf_index: usize) -> Option<(f64, f64)> {
        let i = grid_point(rrsr_grid, rrsr)?;
        self.response
            .get(self.block[i] * self.tsf_points + tsf_index)
            .copied()
    }
}

/// Battery quantities precomputed on the SOC grid, so the backward pass's inner loop is a square
/// root and a few multiplications.
#[derive(Debug, Clone)]
pub struct SocGridBattery {
    /// SOC grid values.
    pub soc: Vec<f64>,
    /// Open-circuit voltage, V.
    pub voc_v: Vec<f64>,
    /// Discharge resistance, ohm.
    pub r_discharge_ohm: Vec<f64>,
    /// Charge resistance, ohm.
    pub r_charge_ohm: Vec<f64>,
    /// `1 / (2 r)` for discharge and for charge, 1/ohm (the inner loop multiplies by them).
    pub half_conductance_s: [Vec<f64>; 2],
}

impl SocGridBattery {
    /// Precomputes on `soc` (pack at 25 degC, as the simplified model).
    pub fn new(veh: &Vehicle, soc: Vec<f64>) -> Self {
        let t = battery::RESISTANCE_REFERENCE_K;
        let half = |charging: bool| {
            soc.iter()
                .map(|&s| 0.5 / veh.battery.resistance_ohm(s, charging, t))
                .collect()
        };
        Self {
            half_conductance_s: [half(false), half(true)],
            voc_v: soc
                .iter()
                .map(|&s| veh.battery.open_circuit_voltage_v(s))
                .collect(),
            r_discharge_ohm: soc
                .iter()
                .map(|&s| veh.battery.resistance_ohm(s, false, t))
                .collect(),
            r_charge_ohm: soc
                .iter()
                .map(|&s| veh.battery.resistance_ohm(s, true, t))
                .collect(),
            soc,
        }
    }
}

impl Model<2, 2> for ConcurrentModel<'_> {
    type Stage = ClutchStage;
    fn prepare(&self, k: usize, inputs: &InputSet<2>) -> ClutchStage {
        ClutchStage::new(self.split, k, &self.rrsr_grid, inputs.axis(1))
    }
    // Inlined into the solver's fast kernel, compiled with it for the CPU's vector unit.
    #[inline(always)]
    fn eval_row(
        &self,
        stage: &ClutchStage,
        k: usize,
        u: InputRef<'_, 2>,
        row: Row<'_, 2>,
        out: &mut RowOut<'_, 2>,
    ) {
        let t = u.index[0];
        let tsf = u.value[1];
        let rrsr = row.rest[1];
        // Off the grid (the forward pass's continuous RRSR) the response is computed here.
        let (split_mean, rrsr_next) =
            stage
                .get(&self.rrsr_grid, rrsr, u.index[1])
                .unwrap_or_else(|| {
                    let (split_end, split_mean) = self.split.split_response(k, tsf, rrsr);
                    (split_mean, self.split.rrsr_next(k, split_end))
                });
        let Some((fuel, p_batt, p_motor, slip)) = self.split.lookup(k, t, split_mean) else {
            out.cost.fill(f64::INFINITY);
            out.next[0].fill(0.0);
            out.next[1].fill(rrsr_next);
            return;
        };
        let cost = fuel + self.slip_weight_g * slip * self.split.dt_s;
        out.next[1].fill(rrsr_next);
        let veh = &self.split.veh;
        let b = &veh.battery.params;
        let dt = self.split.dt_s;
        let q = veh.battery.capacity_c;
        let eta = b.charge_coulombic_efficiency;
        let charging = p_batt < 0.0;
        let g = &self.soc_grid;
        // Rows of the backward pass are the SOC grid: use the precomputed battery values.
        if row.x0.len() == g.soc.len() && row.x0.first() == g.soc.first() {
            let (r, half_g) = if charging {
                (&g.r_charge_ohm, &g.half_conductance_s[1])
            } else {
                (&g.r_discharge_ohm, &g.half_conductance_s[0])
            };
            let i_max_motor = veh.motor.params.max_current_a;
            let soc_per_coulomb = dt / q;
            let rows = g
                .voc_v
                .iter()
                .zip(r.iter().zip(half_g))
                .zip(&g.soc)
                .zip(out.next[0].iter_mut())
                .zip(out.cost.iter_mut());
            for ((((&voc, (&r, &half_g)), &soc), next), cost_out) in rows {
                let disc = voc * voc - 4.0 * r * p_batt;
                // The root (voc - sqrt(disc)) / 2r of the battery equation: the same current as
                // 2 p / (voc + sqrt(disc)) without a division per state (cancellation at small
                // power costs ~1e-13 A, far below the grid's resolution).
                let current = (voc - disc.max(0.0).sqrt()) * half_g;
                let v_out = voc - current * r;
                let ok = (disc >= 0.0)
                    & (current <= b.discharge_current_max_a)
                    & (-current <= b.charge_current_max_a)
                    & (p_motor.abs() <= i_max_motor * v_out);
                let eff = if charging { current * eta } else { current };
                *next = soc - eff * soc_per_coulomb;
                *cost_out = if ok { cost } else { f64::INFINITY };
            }
        } else {
            battery_row(self.split, row.x0, (p_batt, p_motor), cost, out);
        }
    }

    // RRSR enters only through the split at the start of the stage (see `eval_row`).
    #[inline]
    fn row_key(&self, _: &ClutchStage, k: usize, rest: [f64; 2]) -> Option<u64> {
        Some(self.split.rrsr_key(k, rest[1]).unwrap_or(u64::MAX))
    }
}

/// Whether stage `k` of the exogenous data is a stop (the vehicle at rest).
pub fn at_rest(exo: &Exogenous) -> bool {
    exo.gear == 0 || exo.speed_m_per_s < STANDSTILL_SPEED_M_PER_S
}

/// Mode code of a stage for the trace (thesis Table 3.1 plus braking and rest).
pub fn trace_mode(split: &SplitModel, k: usize, tsr: f64, motor_power_w: f64) -> Mode {
    let exo = &split.exo[k];
    if at_rest(exo) {
        Mode::Standstill
    } else if split.stages[k].traction {
        Mode::from_tsr(tsr)
    } else if motor_power_w < -1.0 {
        Mode::RegenerativeBraking
    } else {
        Mode::FrictionBraking
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_point_finds_what_the_binary_search_finds() {
        let search = |grid: &[f64], x: f64| grid.binary_search_by(|v| v.total_cmp(&x)).ok();
        for n in 1..=61 {
            let grid = dp_solver::Grid::new(0.3, 0.7, n.max(2)).unwrap().values();
            let grid = &grid[..n];
            let mut probes: Vec<f64> = grid.to_vec();
            // Off the grid by one unit in the last place, between points, outside, NaN.
            probes.extend(grid.iter().map(|v| f64::from_bits(v.to_bits() + 1)));
            probes.extend(grid.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            probes.extend([0.0, 0.29, 0.71, 1.0, -0.0, f64::NAN, f64::INFINITY]);
            for &x in &probes {
                assert_eq!(grid_point(grid, x), search(grid, x), "n = {n}, x = {x}");
            }
        }
    }
}
