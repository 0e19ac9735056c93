//! Solving the thesis problems on a cycle: grids, the problem, the solve, the optimal trace and
//! its summary (the `hevdp solve` and `hevdp compare` outputs).

use std::time::Instant;

use dp_solver::{BoundaryMethod, Grid, Isa, Kernel, Problem, Window};
use hev_physics::simplified::{self, Exogenous, SimplifiedState, SplitInput};
use hev_physics::{Vehicle, driveline};
use serde::{Deserialize, Serialize};

use crate::thesis::{
    ConcurrentModel, EmModel, ProblemKind, SocGridBattery, SplitModel, VscHybridModel, VscModel,
    battery_soc_next, trace_mode,
};

/// State and input ranges of the thesis's DP (eqs. 3.20, 3.24, 3.33; TSR as in SPEC 3).
pub const SOC_RANGE: (f64, f64) = (0.4, 0.7);
/// RRSR range.
pub const RRSR_RANGE: (f64, f64) = (0.3, 0.7);
/// Default initial SOC. The thesis starts at 0.5 and ends in [0.5, 0.51] (3.4.2); the DP here is solved
/// around 0.55 instead, the plant's and the co-simulation's default initial SOC (and the dpm
/// example's), so the desired SOC the tables derive from the optimal traces is the one the
/// vehicle actually runs at.
pub const SOC_START: f64 = 0.55;
/// Final SOC window (0.01 wide, as the thesis's).
pub const SOC_FINAL: (f64, f64) = (0.55, 0.56);
/// Initial RRSR (thesis 3.4.3: 0.5).
pub const RRSR_START: f64 = 0.5;
/// Final RRSR window. The thesis asks for [0.5, 0.51]; a cycle ends at rest, where RRSR is
/// exactly 0.5, the window's lower edge, which leaves the level-set method no margin (the level
/// is 0 on the whole final stage, and the slightest interpolation error reads as infeasible).
/// The window is therefore widened symmetrically to [0.49, 0.51]; the final RRSR is 0.5 either way.
pub const RRSR_FINAL: (f64, f64) = (0.49, 0.51);
/// Default weight of slip in the concurrent cost: grams of fuel per unit regulated slip
/// (|RRSR - 0.5|) and second.
pub const DEFAULT_SLIP_WEIGHT_G: f64 = 20.0;
/// Samples above this speed count for the mean slip (SPEC 9), m/s.
pub const SLIP_METRIC_MIN_SPEED_M_PER_S: f64 = 1.0;

/// Grid sizes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridSizes {
    /// SOC points.
    pub soc: usize,
    /// RRSR points.
    pub rrsr: usize,
    /// TSR points on [0, 2].
    pub tsr: usize,
    /// TSF points on [0, 1].
    pub tsf: usize,
}

impl Default for GridSizes {
    /// The thesis grids of SPEC 5: SOC 61 x RRSR 41, TSR 21 x TSF 11.
    fn default() -> Self {
        Self {
            soc: 61,
            rrsr: 41,
            tsr: 21,
            tsf: 11,
        }
    }
}

/// What to solve.
#[derive(Debug, Clone)]
pub struct SolveConfig {
    /// Which problem.
    pub problem: ProblemKind,
    /// Vehicle.
    pub vehicle: Vehicle,
    /// Cycle label for the outputs.
    pub cycle_name: String,
    /// Exogenous data per stage.
    pub exo: Vec<Exogenous>,
    /// Slip weight of the concurrent cost, g per unit regulated slip and second.
    pub slip_weight_g: f64,
    /// Initial SOC (the final window stays [`SOC_FINAL`]: a start away from it makes the optimum
    /// charge or discharge on the way, which is what the rule extraction learns SOC-dependent
    /// decisions from).
    pub soc_start: f64,
    /// Grid sizes.
    pub grid: GridSizes,
    /// Boundary method; `None` = the default (line for one state, level set for two).
    pub boundary: Option<BoundaryMethod>,
    /// Progress bar on stderr.
    pub progress: bool,
    /// Solver kernel.
    pub kernel: Kernel,
}

/// One step of the optimal trace.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct TraceRow {
    pub time_s: f64,
    pub speed_mps: f64,
    pub accel_mps2: f64,
    pub gear: u8,
    pub mu: f64,
    pub torque_demand_nm: f64,
    pub soc: f64,
    pub rrsr: f64,
    /// Mean absolute tyre slip of both axles over the step (SPEC 9's metric).
    pub slip: f64,
    /// Regulated slip |RRSR - 0.5| over the step (thesis eq. 2.16): the quantity the VSC and
    /// the DP cost use.
    pub rrsr_slip: f64,
    pub slip_front: f64,
    pub slip_rear: f64,
    pub tsr: f64,
    pub tsf: f64,
    /// Mean realised split over the step.
    pub split_mean: f64,
    pub fuel_rate_g_per_s: f64,
    pub mode: u8,
    pub shaft_speed_rad_s: f64,
    pub engine_torque_nm: f64,
    pub motor_torque_nm: f64,
    pub battery_power_w: f64,
}

/// The figures of a solve (`summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct Summary {
    pub problem: String,
    pub cycle: String,
    pub mu_mean: f64,
    pub grid: serde_json::Value,
    pub boundary: String,
    pub slip_weight_g_per_s: Option<f64>,
    /// Optimal cost: g of fuel (EM), unit-slip seconds (VSC), g-equivalent (concurrent).
    pub cost: f64,
    pub cost_unit: String,
    pub fuel_g: f64,
    pub fuel_l_per_100km: f64,
    pub mean_slip_pct: f64,
    /// Mean of |RRSR - 0.5| x 100 over the steps above 1 m/s (the regulated slip).
    pub mean_rrsr_slip_pct: f64,
    pub soc_start: f64,
    pub soc_end: f64,
    /// RRSR at the end (`None` for the EM problem, which has no RRSR state).
    pub rrsr_end: Option<f64>,
    pub distance_km: f64,
    pub solve_s: f64,
    pub evaluations: u64,
    /// Solver kernel: `fast` (with the instruction set, e.g. `fast-avx512`) or `reference`.
    #[serde(default)]
    pub kernel: String,
}

/// A solve's outputs.
#[derive(Debug, Clone)]
pub struct SolveResult {
    /// The figures.
    pub summary: Summary,
    /// The optimal trace, one row per stage.
    pub trace: Vec<TraceRow>,
}

fn grid(lo: f64, hi: f64, n: usize) -> anyhow::Result<Grid> {
    Ok(Grid::new(lo, hi, n)?)
}

/// Stage length of the thesis problems, s.
const STAGE_S: f64 = 1.0;

/// The state and input grids of a solve.
struct ProblemGrids {
    soc: Grid,
    rrsr: Grid,
    tsr: Grid,
    tsf: Grid,
}

impl ProblemGrids {
    fn new(sizes: GridSizes) -> anyhow::Result<Self> {
        Ok(Self {
            soc: grid(SOC_RANGE.0, SOC_RANGE.1, sizes.soc)?,
            rrsr: grid(RRSR_RANGE.0, RRSR_RANGE.1, sizes.rrsr)?,
            tsr: grid(simplified::TSR_RANGE.0, simplified::TSR_RANGE.1, sizes.tsr)?,
            tsf: grid(simplified::TSF_RANGE.0, simplified::TSF_RANGE.1, sizes.tsf)?,
        })
    }
}

/// A problem's optimum in the form of the trace: `[SOC, RRSR]` and `[TSR, TSF]` per stage (NaN
/// for a state the problem does not have), with the tabulated model it was solved on.
struct Optimum {
    states: Vec<[f64; 2]>,
    inputs: Vec<[f64; 2]>,
    stage_costs: Vec<f64>,
    boundary: BoundaryMethod,
    evaluations: u64,
    split: SplitModel,
}

/// Solves one of the thesis's problems.
pub fn solve(cfg: &SolveConfig) -> anyhow::Result<SolveResult> {
    let started = Instant::now();
    let n = cfg.exo.len();
    anyhow::ensure!(n >= 2, "the cycle has {n} steps; the DP needs at least 2");
    let grids = ProblemGrids::new(cfg.grid)?;
    let optimum = match cfg.problem {
        ProblemKind::Em => solve_em(cfg, &grids)?,
        ProblemKind::Vsc => solve_vsc(cfg, &grids)?,
        ProblemKind::VscHybrid => solve_vsc_hybrid(cfg, &grids)?,
        ProblemKind::Concurrent => solve_concurrent(cfg, &grids)?,
    };
    let solve_s = started.elapsed().as_secs_f64();
    let trace = build_trace(cfg, &optimum.split, &optimum.states, &optimum.inputs);
    let summary = summarize(cfg, &optimum, &trace, solve_s);
    Ok(SolveResult { summary, trace })
}

/// A one-state, one-input problem over the cycle of `cfg`.
fn problem_1d(
    cfg: &SolveConfig,
    grids: (Grid, Grid),
    start: f64,
    window: (f64, f64),
    boundary: BoundaryMethod,
) -> anyhow::Result<Problem<1, 1>> {
    Ok(Problem::<1, 1>::builder()
        .state_grids([grids.0])
        .input_grids([grids.1])
        .stages(cfg.exo.len())
        .initial_state([start])
        .final_window([Window::new(window.0, window.1)])
        .boundary(boundary)
        .progress(cfg.progress)
        .kernel(cfg.kernel)
        .build()?)
}

/// The stability-control problem of `vsc` and `vsc_hybrid`: RRSR the state, TSF the input,
/// with the boundary method it is solved by.
fn stability_problem(
    cfg: &SolveConfig,
    grids: &ProblemGrids,
) -> anyhow::Result<(Problem<1, 1>, BoundaryMethod)> {
    let boundary = cfg.boundary.unwrap_or(BoundaryMethod::Line);
    let problem = problem_1d(
        cfg,
        (grids.rrsr, grids.tsf),
        RRSR_START,
        RRSR_FINAL,
        boundary,
    )?;
    Ok((problem, boundary))
}

/// Energy management alone: SOC the state, TSR the input, the vehicle's static TSF.
fn solve_em(cfg: &SolveConfig, grids: &ProblemGrids) -> anyhow::Result<Optimum> {
    let veh = &cfg.vehicle;
    let tsf_static = veh.transfer_case.default_tsf;
    let m = SplitModel::new(veh, cfg.exo.clone(), grids.tsr.values(), true, STAGE_S);
    let boundary = cfg.boundary.unwrap_or(BoundaryMethod::Line);
    let problem = problem_1d(
        cfg,
        (grids.soc, grids.tsr),
        cfg.soc_start,
        SOC_FINAL,
        boundary,
    )?;
    let sol = problem.solve(&EmModel {
        split: &m,
        tsf: tsf_static,
    })?;
    Ok(Optimum {
        states: sol.states.iter().map(|x| [x[0], f64::NAN]).collect(),
        inputs: sol.inputs.iter().map(|u| [u[0], tsf_static]).collect(),
        stage_costs: sol.stage_costs.clone(),
        boundary,
        evaluations: sol.stats.evaluations(),
        split: m,
    })
}

/// Stability control of the non-hybrid vehicle of thesis 3.4.3 (engine only, no
/// regeneration): RRSR the state, TSF the input.
fn solve_vsc(cfg: &SolveConfig, grids: &ProblemGrids) -> anyhow::Result<Optimum> {
    let m = SplitModel::new(&cfg.vehicle, cfg.exo.clone(), vec![1.0], false, STAGE_S);
    let (problem, boundary) = stability_problem(cfg, grids)?;
    let sol = problem.solve(&VscModel { split: &m })?;
    Ok(Optimum {
        states: sol.states.iter().map(|x| [f64::NAN, x[0]]).collect(),
        inputs: sol.inputs.iter().map(|u| [1.0, u[0]]).collect(),
        stage_costs: sol.stage_costs.clone(),
        boundary,
        evaluations: sol.stats.evaluations(),
        split: m,
    })
}

/// The hybrid vehicle with its energy management held at the EM-only optimum: the stage's TSR
/// is the EM optimum's, the split is free, the cost the regulated slip.
fn solve_vsc_hybrid(cfg: &SolveConfig, grids: &ProblemGrids) -> anyhow::Result<Optimum> {
    let em = solve(&SolveConfig {
        problem: ProblemKind::Em,
        progress: false,
        ..cfg.clone()
    })?;
    let m = SplitModel::new(
        &cfg.vehicle,
        cfg.exo.clone(),
        grids.tsr.values(),
        true,
        STAGE_S,
    );
    let tsr_index: Vec<usize> = em
        .trace
        .iter()
        .map(|r| nearest_index(&m.tsr_values, r.tsr))
        .collect();
    let (problem, boundary) = stability_problem(cfg, grids)?;
    let sol = problem.solve(&VscHybridModel {
        split: &m,
        tsr_index: &tsr_index,
    })?;
    let inputs: Vec<[f64; 2]> = (0..cfg.exo.len())
        .map(|k| [m.tsr_values[tsr_index[k]], sol.inputs[k][0]])
        .collect();
    let rrsr: Vec<f64> = sol.states.iter().map(|x| x[0]).collect();
    let states = soc_along(&m, cfg.soc_start, &inputs, &tsr_index, &rrsr)
        .into_iter()
        .zip(&rrsr)
        .map(|(soc, &r)| [soc, r])
        .collect();
    Ok(Optimum {
        states,
        inputs,
        stage_costs: sol.stage_costs.clone(),
        boundary,
        evaluations: sol.stats.evaluations() + em.summary.evaluations,
        split: m,
    })
}

/// Energy management and stability control together: SOC and RRSR the states, TSR and TSF the
/// inputs.
fn solve_concurrent(cfg: &SolveConfig, grids: &ProblemGrids) -> anyhow::Result<Optimum> {
    let veh = &cfg.vehicle;
    let m = SplitModel::new(veh, cfg.exo.clone(), grids.tsr.values(), true, STAGE_S);
    let boundary = cfg.boundary.unwrap_or(BoundaryMethod::LevelSet);
    let problem = Problem::<2, 2>::builder()
        .state_grids([grids.soc, grids.rrsr])
        .input_grids([grids.tsr, grids.tsf])
        .stages(cfg.exo.len())
        .initial_state([cfg.soc_start, RRSR_START])
        .final_window([
            Window::new(SOC_FINAL.0, SOC_FINAL.1),
            Window::new(RRSR_FINAL.0, RRSR_FINAL.1),
        ])
        .boundary(boundary)
        .progress(cfg.progress)
        .kernel(cfg.kernel)
        .build()?;
    let model = ConcurrentModel {
        split: &m,
        slip_weight_g: cfg.slip_weight_g,
        soc_grid: SocGridBattery::new(veh, grids.soc.values()),
        rrsr_grid: grids.rrsr.values(),
    };
    let sol = problem.solve(&model)?;
    Ok(Optimum {
        states: sol.states,
        inputs: sol.inputs,
        stage_costs: sol.stage_costs,
        boundary,
        evaluations: sol.stats.evaluations(),
        split: m,
    })
}

/// The figures of a solve from its optimum and trace.
fn summarize(cfg: &SolveConfig, optimum: &Optimum, trace: &[TraceRow], solve_s: f64) -> Summary {
    let veh = &cfg.vehicle;
    let g = cfg.grid;
    let fuel_g: f64 = trace.iter().map(|r| r.fuel_rate_g_per_s * STAGE_S).sum();
    let distance_m: f64 = cfg.exo.iter().map(|e| e.speed_m_per_s * STAGE_S).sum();
    let moving: Vec<&TraceRow> = trace
        .iter()
        .filter(|r| r.speed_mps > SLIP_METRIC_MIN_SPEED_M_PER_S)
        .collect();
    let mean_of = |f: fn(&TraceRow) -> f64| {
        moving.iter().map(|r| f(r)).sum::<f64>() / moving.len().max(1) as f64
    };
    let (cost_unit, slip_weight) = match cfg.problem {
        ProblemKind::Em => ("g", None),
        ProblemKind::Vsc | ProblemKind::VscHybrid => ("s", None),
        ProblemKind::Concurrent => ("g-equivalent", Some(cfg.slip_weight_g)),
    };
    let last = optimum.states.last().copied().unwrap_or([f64::NAN; 2]);
    Summary {
        problem: cfg.problem.name().to_string(),
        cycle: cfg.cycle_name.clone(),
        mu_mean: cfg.exo.iter().map(|e| e.mu).sum::<f64>() / cfg.exo.len() as f64,
        grid: serde_json::json!({
            "soc": {"min": SOC_RANGE.0, "max": SOC_RANGE.1, "points": g.soc},
            "rrsr": {"min": RRSR_RANGE.0, "max": RRSR_RANGE.1, "points": g.rrsr},
            "tsr": {"min": simplified::TSR_RANGE.0, "max": simplified::TSR_RANGE.1, "points": g.tsr},
            "tsf": {"min": simplified::TSF_RANGE.0, "max": simplified::TSF_RANGE.1, "points": g.tsf},
        }),
        boundary: format!("{:?}", optimum.boundary).to_lowercase(),
        slip_weight_g_per_s: slip_weight,
        cost: optimum.stage_costs.iter().sum(),
        cost_unit: cost_unit.to_string(),
        fuel_g,
        fuel_l_per_100km: fuel_g / 1000.0 * veh.engine.litres_per_kg() / (distance_m / 1e5),
        mean_slip_pct: 100.0 * mean_of(|r| r.slip),
        mean_rrsr_slip_pct: 100.0 * mean_of(|r| r.rrsr_slip),
        soc_start: trace.first().map(|r| r.soc).unwrap_or(f64::NAN),
        soc_end: if last[0].is_nan() {
            cfg.soc_start
        } else {
            last[0]
        },
        rrsr_end: if last[1].is_nan() {
            None
        } else {
            Some(last[1])
        },
        distance_km: distance_m / 1000.0,
        solve_s,
        evaluations: optimum.evaluations,
        kernel: kernel_label(cfg.kernel),
    }
}

fn nearest_index(values: &[f64], x: f64) -> usize {
    (0..values.len())
        .min_by(|&a, &b| (values[a] - x).abs().total_cmp(&(values[b] - x).abs()))
        .unwrap_or(0)
}

/// SOC at the start of every stage along given inputs and RRSR states (the battery side run
/// forward; an infeasible step holds the SOC).
fn soc_along(
    m: &SplitModel,
    soc_start: f64,
    inputs: &[[f64; 2]],
    tsr_index: &[usize],
    rrsr: &[f64],
) -> Vec<f64> {
    let mut soc = soc_start;
    (0..inputs.len())
        .map(|k| {
            let at_start = soc;
            let (_, split_mean) = m.split_response(k, inputs[k][1], rrsr[k]);
            if let Some((_, p_batt, p_motor, _)) = m.lookup(k, tsr_index[k], split_mean) {
                soc = battery_soc_next(&m.veh, soc, p_batt, p_motor, m.dt_s).unwrap_or(soc);
            }
            at_start
        })
        .collect()
}

/// `fast-<instruction set>` or `reference`, as written into `summary.json`.
pub fn kernel_label(kernel: Kernel) -> String {
    match kernel {
        Kernel::Fast => format!("fast-{}", Isa::detect().name()),
        Kernel::Reference => Kernel::Reference.name().to_string(),
    }
}

/// The optimal trace: the DP's states and inputs per stage, its tabulated fuel and slip, and the
/// operating point of the exact simplified step at those states and inputs.
fn build_trace(
    cfg: &SolveConfig,
    split: &SplitModel,
    states: &[[f64; 2]],
    inputs: &[[f64; 2]],
) -> Vec<TraceRow> {
    let veh = &cfg.vehicle;
    let n = cfg.exo.len();
    let tsr_values = &split.tsr_values;
    (0..n)
        .map(|k| {
            let exo = &cfg.exo[k];
            let [tsr, tsf] = inputs[k];
            let [soc_state, rrsr_state] = states[k];
            let soc = if soc_state.is_nan() {
                cfg.soc_start
            } else {
                soc_state
            };
            // EM only: the split is fixed, RRSR follows from it.
            let rrsr = if rrsr_state.is_nan() {
                split.rrsr_at(k, tsf)
            } else {
                rrsr_state
            };
            let t = tsr_values
                .iter()
                .position(|&v| (v - tsr).abs() < 1e-9)
                .unwrap_or(0);
            let (_, split_mean) = split.split_response(k, tsf, rrsr);
            let table = split.lookup(k, t, split_mean);
            let next = cfg.exo.get(k + 1).unwrap_or(exo);
            let exact = simplified::simplified_step_with_regen(
                veh,
                &SimplifiedState { soc, rrsr },
                &SplitInput { tsr, tsf },
                (exo, next),
                split.dt_s,
                split.regen_enabled,
            );
            let (fuel_g, battery_power, rrsr_slip) = match table {
                Some((f, p, _, s)) => (f, p, s),
                None => (
                    exact.fuel_g,
                    exact.powertrain.battery_power_w,
                    driveline::wheel_slip_from_rrsr(exact.wheel.rrsr).abs(),
                ),
            };
            TraceRow {
                time_s: k as f64 * split.dt_s,
                speed_mps: exo.speed_m_per_s,
                accel_mps2: exo.accel_m_per_s2,
                gear: exo.gear,
                mu: exo.mu,
                torque_demand_nm: exact.torque_demand_nm,
                soc,
                rrsr,
                slip: exact.mean_abs_slip,
                rrsr_slip,
                slip_front: exact.wheel.slip.0,
                slip_rear: exact.wheel.slip.1,
                tsr,
                tsf,
                split_mean,
                fuel_rate_g_per_s: fuel_g / split.dt_s,
                mode: trace_mode(split, k, tsr, exact.powertrain.motor_electric_power_w) as u8,
                shaft_speed_rad_s: exact.wheel.shaft_speed_rad_s,
                engine_torque_nm: exact.powertrain.engine_torque_nm,
                motor_torque_nm: exact.powertrain.motor_torque_nm,
                battery_power_w: battery_power,
            }
        })
        .collect()
}

/// Writes the trace as CSV.
pub fn trace_csv(trace: &[TraceRow]) -> String {
    let mut s = String::from(
        "time_s,speed_mps,accel_mps2,gear,mu,torque_demand_nm,soc,rrsr,slip,rrsr_slip,slip_front,slip_rear,tsr,tsf,split_mean,fuel_rate_g_per_s,mode,shaft_speed_rad_s,engine_torque_nm,motor_torque_nm,battery_power_w\n",
    );
    for r in trace {
        s.push_str(&format!(
            "{},{:.4},{:.4},{},{:.3},{:.3},{:.6},{:.6},{:.7},{:.7},{:.7},{:.7},{:.3},{:.3},{:.5},{:.6},{},{:.3},{:.3},{:.3},{:.1}\n",
            r.time_s, r.speed_mps, r.accel_mps2, r.gear, r.mu, r.torque_demand_nm, r.soc, r.rrsr, r.slip, r.rrsr_slip, r.slip_front, r.slip_rear, r.tsr,
            r.tsf, r.split_mean, r.fuel_rate_g_per_s, r.mode, r.shaft_speed_rad_s, r.engine_torque_nm, r.motor_torque_nm, r.battery_power_w
        ));
    }
    s
}
