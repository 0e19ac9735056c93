//! Stochastic dynamic programming of the energy management (thesis 5.2.2, eqs. 5.1-5.2): a
//! time-invariant policy that does not need the drive cycle in advance.
//!
//! - **States**: wheel power demand `P` and vehicle speed `v` (the exogenous Markov chain of the
//!   driver, [`crate::markov`]) and SOC (controlled).
//! - **Control**: the engine's share of the wheel torque, TSR (eq. 5.2: `P_e + P_mot = P_dem`;
//!   TSR = engine power / demand at the wheels), TSF fixed at the static load split, regeneration
//!   always on, exactly the EM-only problem of the deterministic DP ([`EmModel`] on the same
//!   [`SplitModel`] tabulation of the physics crate's simplified step).
//! - **Cost**: fuel per step (g) plus a one-sided quadratic SOC penalty outside a band,
//!   `w (max(0, |SOC_{k+1} - SOC_target| - b))^2` (g), discounted by `gamma` per step (eq. 5.1).
//! - **Speed**: `v_{k+1} = v_k + a_k dt`, with `a_k` the acceleration the demand gives through
//!   the road load: `P = (m a + F_roll(v) + F_aero(v)) v + 2 J_axle a v / r^2`, the inverse of the
//!   wheel torque demand of the simplified model. The speed is not a second random variable: it
//!   is the integral of what the driver demands, so it cannot leave the vehicle's equation of
//!   motion, and the driver data are spent on the one distribution they must inform.
//!
//! Each grid point `(P_i, v_l)` becomes one step of the simplified model (speed `v_l`,
//! acceleration from the demand, the gear of the shift schedule walked to a fixed point:
//! upward from first gear when accelerating, downward from top gear when decelerating, since
//! a stationary policy cannot know the gear the hysteresis holds). A grid point the powertrain
//! cannot deliver at every SOC (a large demand at low speed beyond the tyres' adhesion or the
//! powertrain's torque) is **saturated**: its acceleration is scaled back to the largest
//! deliverable one (bisection), for the cost and for the speed transition. At the standstill
//! speed point the demand of a launch is read at [`LAUNCH_SPEED_M_PER_S`].

use std::time::Instant;

use anyhow::Context as _;
use dp_solver::stochastic::{
    Algorithm, Evaluation, MarkovChain, NO_INPUT, OutsideBox, StochasticProblem,
    StochasticSolution, StochasticStats,
};
use dp_solver::{Grid, InputRef, InputSet, Kernel, Model, Row, RowOut};
use hev_physics::Vehicle;
use hev_physics::cycle::Cycle;
use hev_physics::simplified::{
    self, Exogenous, STANDSTILL_SPEED_M_PER_S, SimplifiedState, SplitInput,
};
use hev_tables::{Axis, Provenance, Table, TableSet};
use serde::{Deserialize, Serialize};

use hev_control::SdpPolicy;

use crate::markov::{DriverModel, MarkovOptions, Transition, neighbours};
use crate::problems::{self, GridSizes, SolveConfig};
use crate::thesis::{EmModel, ProblemKind, SPLIT_POINTS, SplitModel, split_value};

/// Name of the table of the optimal TSR (the name the controller looks it up by).
pub const TSR_TABLE: &str = hev_control::SDP_TSR_TABLE;
/// Axis names of the table, in order.
pub const AXES: [&str; 3] = hev_control::SDP_AXES;

/// Speed at which a demand at the standstill speed point is read (a launch), m/s.
pub const LAUNCH_SPEED_M_PER_S: f64 = 1.0;
/// Step of the model, s (the training cycles are sampled at 1 Hz).
pub const DT_S: f64 = 1.0;

/// The documented defaults of the problem (docs/sdp.md).
pub mod defaults {
    use super::SocPenalty;
    /// Road friction.
    pub const MU: f64 = 0.9;
    /// Step of the demand grid, W.
    pub const DEMAND_STEP_W: f64 = 2_500.0;
    /// Top of the speed grid, m/s.
    pub const SPEED_MAX_M_PER_S: f64 = 40.0;
    /// Speed grid points (every 2 m/s).
    pub const SPEED_POINTS: usize = 21;
    /// SOC grid: the deterministic DP's, [0.4, 0.7] every 0.005.
    pub const SOC_RANGE: (f64, f64) = (0.4, 0.7);
    /// SOC grid points.
    pub const SOC_POINTS: usize = 61;
    /// TSR grid points on [0, 2] (the deterministic DP's).
    pub const TSR_POINTS: usize = 21;
    /// Discount factor.
    pub const DISCOUNT: f64 = 0.995;
    /// SOC penalty: none in 0.55 +- 0.02, 5 kg per unit SOC squared and step outside.
    pub const PENALTY: SocPenalty = SocPenalty {
        target: 0.55,
        half_band: 0.02,
        weight_g: 5_000.0,
    };
    /// Value error bound at convergence, g.
    pub const TOLERANCE: f64 = 1e-6;
    /// Sweeps per evaluation of the modified policy iteration reported for comparison.
    pub const MPI_SWEEPS: usize = 30;
    /// Forcing of the exported inexact policy iteration: each evaluation to 0.3 times the
    /// preceding error bound (docs/sdp.md, "The solver": 646 operator applications in 19
    /// improvements, against 651 in 18 at 0.2 and 806 in 15 at 0.1; the same policy).
    pub const FORCING: f64 = 0.3;
    /// Algorithm of the exported policy: inexact policy iteration, each evaluation by BiCGSTAB
    /// preconditioned by the operator aggregated over the driver states.
    pub const ALGORITHM: super::Algorithm = super::Algorithm::InexactPolicyIteration {
        evaluation: super::Evaluation::AggregatedKrylov,
        forcing: FORCING,
    };
}

/// The SOC penalty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SocPenalty {
    /// Centre of the band.
    pub target: f64,
    /// Half width of the band without penalty.
    pub half_band: f64,
    /// Weight, g per unit SOC squared and step.
    pub weight_g: f64,
}

impl SocPenalty {
    /// Penalty of a next SOC, g.
    #[inline]
    pub fn cost(&self, soc: f64) -> f64 {
        let excess = ((soc - self.target).abs() - self.half_band).max(0.0);
        self.weight_g * excess * excess
    }
}

/// Everything that defines the stochastic problem.
#[derive(Debug, Clone)]
pub struct SdpConfig {
    /// Vehicle.
    pub vehicle: Vehicle,
    /// Training cycles.
    pub train: Vec<Cycle>,
    /// Road friction.
    pub mu: f64,
    /// Step of the demand grid, W (the range covers the training data, rounded outward).
    pub demand_step_w: f64,
    /// Speed grid: 0 to this, m/s.
    pub speed_max_m_per_s: f64,
    /// Speed grid points.
    pub speed_points: usize,
    /// SOC grid range.
    pub soc_range: (f64, f64),
    /// SOC grid points.
    pub soc_points: usize,
    /// TSR grid points on [0, 2].
    pub tsr_points: usize,
    /// Discount factor.
    pub discount: f64,
    /// SOC penalty.
    pub penalty: SocPenalty,
    /// Markov estimate.
    pub markov: MarkovOptions,
    /// Value error bound at convergence, g.
    pub tolerance: f64,
    /// Kernel of the Bellman and policy sweeps.
    pub kernel: Kernel,
    /// Algorithm of the exported policy.
    pub algorithm: Algorithm,
}

impl SdpConfig {
    /// The documented defaults (docs/controller.md, "SDP") on the given training cycles.
    pub fn new(vehicle: Vehicle, train: Vec<Cycle>) -> Self {
        Self {
            vehicle,
            train,
            mu: defaults::MU,
            demand_step_w: defaults::DEMAND_STEP_W,
            speed_max_m_per_s: defaults::SPEED_MAX_M_PER_S,
            speed_points: defaults::SPEED_POINTS,
            soc_range: defaults::SOC_RANGE,
            soc_points: defaults::SOC_POINTS,
            tsr_points: defaults::TSR_POINTS,
            discount: defaults::DISCOUNT,
            penalty: defaults::PENALTY,
            markov: MarkovOptions::default(),
            tolerance: defaults::TOLERANCE,
            kernel: Kernel::Fast,
            algorithm: defaults::ALGORITHM,
        }
    }
}

/// Wheel power demand of a step of the simplified model, W: the wheel torque demand (tyre
/// forces and the axles' inertia) times the wheel speed.
pub fn wheel_power_demand_w(veh: &Vehicle, exo: &Exogenous) -> f64 {
    let r = veh.chassis.params.wheel_radius_m;
    let v = exo.speed_m_per_s;
    let force = veh.chassis.tyre_force_demand_n(v, exo.accel_m_per_s2)
        + 2.0 * veh.chassis.axle_inertia_kg_m2() * exo.accel_m_per_s2 / (r * r);
    force * v
}

/// The acceleration that a wheel power demand gives at speed `v` (> 0), m/s^2: the inverse of
/// [`wheel_power_demand_w`].
pub fn acceleration_for_demand(veh: &Vehicle, speed_m_per_s: f64, demand_w: f64) -> f64 {
    let r = veh.chassis.params.wheel_radius_m;
    let road = veh.chassis.tyre_force_demand_n(speed_m_per_s, 0.0);
    let mass = veh.chassis.mass_kg + 2.0 * veh.chassis.axle_inertia_kg_m2() / (r * r);
    (demand_w / speed_m_per_s - road) / mass
}

/// The gear of the shift schedule at a steady operating point: walked upward from first gear
/// when accelerating, downward from top gear when decelerating, to its fixed point.
pub fn stationary_gear(veh: &Vehicle, speed_m_per_s: f64, accel: f64, torque_nm: f64) -> u8 {
    if speed_m_per_s < STANDSTILL_SPEED_M_PER_S {
        return 0;
    }
    let mut gear = if accel >= 0.0 {
        1
    } else {
        veh.gearbox.gear_count()
    };
    for _ in 0..2 * veh.gearbox.gear_count() as usize {
        let next = veh.next_gear(gear, speed_m_per_s, torque_nm.max(1e-9));
        if next == gear {
            break;
        }
        gear = next;
    }
    gear
}

/// The exogenous step of a grid point with acceleration `accel` at speed `v`.
fn step_at(veh: &Vehicle, v: f64, accel: f64, mu: f64) -> Exogenous {
    if v < STANDSTILL_SPEED_M_PER_S {
        return Exogenous {
            speed_m_per_s: 0.0,
            accel_m_per_s2: 0.0,
            gear: 0,
            mu,
        };
    }
    let r = veh.chassis.params.wheel_radius_m;
    let mut exo = Exogenous {
        speed_m_per_s: v,
        accel_m_per_s2: accel,
        gear: 1,
        mu,
    };
    let torque = wheel_power_demand_w(veh, &exo) / v * r;
    exo.gear = stationary_gear(veh, v, accel, torque);
    exo
}

/// Whether some TSR of `tsr_values` is feasible at the static split at each of the `socs`, as
/// the solver will see it: [`SplitModel::lookup`] interpolates the tabulated split grid, so the
/// split grid points on both sides of the static split must be feasible, and the battery runs
/// on the interpolated power.
fn deliverable(veh: &Vehicle, exo: &Exogenous, tsr_values: &[f64], socs: &[f64]) -> bool {
    if exo.gear == 0 {
        return true;
    }
    let x = veh.transfer_case.default_tsf.clamp(0.0, 1.0) * (SPLIT_POINTS - 1) as f64;
    let j = (x.floor() as usize).min(SPLIT_POINTS - 2);
    let w = x - j as f64;
    let splits: &[(f64, f64)] = if w > 1e-12 {
        &[(split_value(j), 1.0 - w), (split_value(j + 1), w)]
    } else {
        &[(split_value(j), 1.0)]
    };
    let charge_max = veh.battery.params.charge_power_max_w;
    // Per TSR: the interpolated battery and motor powers, or None when a split point fails.
    let powers: Vec<Option<(f64, f64)>> = tsr_values
        .iter()
        .map(|&tsr| {
            let min_shaft =
                simplified::braking_min_shaft_torque_nm(veh, exo, tsr, true, charge_max);
            let mut p = (0.0, 0.0);
            for &(split, weight) in splits {
                let ws = simplified::wheel_side(veh, exo, split, min_shaft);
                if ws.infeasible.is_some() {
                    return None;
                }
                let pt = simplified::powertrain_side(veh, &ws, tsr);
                if pt.infeasible.is_some() {
                    return None;
                }
                p.0 += weight * pt.battery_power_w;
                p.1 += weight * pt.motor_electric_power_w;
            }
            Some(p)
        })
        .collect();
    socs.iter().all(|&soc| {
        powers.iter().flatten().any(|&(p_batt, p_motor)| {
            simplified::battery_side(veh, soc, p_batt, p_motor, DT_S)
                .infeasible
                .is_none()
        })
    })
}

/// One grid point of the exogenous chain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExoPoint {
    /// Grid demand, W.
    pub demand_w: f64,
    /// Grid speed, m/s.
    pub speed_m_per_s: f64,
    /// Demand after saturation, W (equal to the grid demand unless saturated).
    pub effective_demand_w: f64,
    /// Acceleration used, m/s^2.
    pub accel_m_per_s2: f64,
    /// Speed at the next step, m/s.
    pub next_speed_m_per_s: f64,
    /// Saturated (the grid demand is not deliverable).
    pub saturated: bool,
}

/// The tabulated stochastic problem: driver model, exogenous points, chain, split model.
pub struct SdpData {
    /// The configuration.
    pub config: SdpConfig,
    /// Demand grid, W.
    pub demand: Grid,
    /// Speed grid, m/s.
    pub speed: Grid,
    /// SOC grid.
    pub soc: Grid,
    /// TSR grid.
    pub tsr: Grid,
    /// The driver's Markov model.
    pub driver: DriverModel,
    /// Exogenous points, index `z = l * n_demand + i` (speed l, demand i).
    pub points: Vec<ExoPoint>,
    /// The chain over `z`.
    pub chain: MarkovChain,
    /// The simplified model tabulated per `z`.
    pub split: SplitModel,
    /// Wall time of building all this, s.
    pub build_s: f64,
}

impl SdpData {
    /// Number of demand points.
    pub fn nd(&self) -> usize {
        self.demand.len()
    }
    /// Exogenous index of (speed l, demand i).
    pub fn z(&self, speed_index: usize, demand_index: usize) -> usize {
        speed_index * self.nd() + demand_index
    }
}

/// Training transitions of a cycle: per step, the interval-mean speed and the wheel power demand,
/// and the demand of the next step.
pub fn training_transitions(
    veh: &Vehicle,
    cycle: &Cycle,
    mu: f64,
) -> anyhow::Result<Vec<Transition>> {
    let exo = simplified::exogenous_from_cycle(veh, cycle, DT_S, mu)?;
    let demand: Vec<f64> = exo.iter().map(|e| wheel_power_demand_w(veh, e)).collect();
    Ok(exo
        .iter()
        .zip(demand.windows(2))
        .map(|(e, d)| Transition {
            speed_m_per_s: e.speed_m_per_s,
            demand_w: d[0],
            next_demand_w: d[1],
        })
        .collect())
}

/// Builds the driver model, the exogenous points, the chain and the split model.
pub fn build(config: SdpConfig) -> anyhow::Result<SdpData> {
    let started = Instant::now();
    let c = &config;
    let veh = &c.vehicle;
    anyhow::ensure!(!c.train.is_empty(), "no training cycle");
    anyhow::ensure!(
        c.demand_step_w.is_finite() && c.demand_step_w > 0.0,
        "the demand step must be positive"
    );
    let mut transitions = Vec::new();
    for cycle in &c.train {
        transitions.extend(
            training_transitions(veh, cycle, c.mu)
                .with_context(|| format!("training cycle {}", cycle.name))?,
        );
    }
    let (lo, hi) = transitions.iter().fold((0.0f64, 0.0f64), |(lo, hi), t| {
        (
            lo.min(t.demand_w).min(t.next_demand_w),
            hi.max(t.demand_w).max(t.next_demand_w),
        )
    });
    let step = c.demand_step_w;
    let lo = (lo / step).floor() * step;
    let hi = (hi / step).ceil() * step;
    let demand = Grid::new(lo, hi, ((hi - lo) / step).round() as usize + 1)?;
    let speed = Grid::new(0.0, c.speed_max_m_per_s, c.speed_points)?;
    let soc = Grid::new(c.soc_range.0, c.soc_range.1, c.soc_points)?;
    let tsr = Grid::new(
        simplified::TSR_RANGE.0,
        simplified::TSR_RANGE.1,
        c.tsr_points,
    )?;
    let driver = DriverModel::estimate(&transitions, demand, speed, c.markov)?;
    let nd = demand.len();
    let ns = speed.len();
    let tsr_values = tsr.values();
    let socs = [soc.lo(), 0.5 * (soc.lo() + soc.hi()), soc.hi()];
    let points: Vec<ExoPoint> = {
        use rayon::prelude::*;
        (0..ns * nd)
            .into_par_iter()
            .map(|z| {
                let (l, i) = (z / nd, z % nd);
                let v = speed.value(l);
                let p = demand.value(i);
                let v_read = if v < STANDSTILL_SPEED_M_PER_S {
                    LAUNCH_SPEED_M_PER_S
                } else {
                    v
                };
                let a_full = acceleration_for_demand(veh, v_read, p);
                let a_coast = acceleration_for_demand(veh, v_read, 0.0);
                let ok =
                    |a: f64| deliverable(veh, &step_at(veh, v_read, a, c.mu), &tsr_values, &socs);
                let (accel, saturated) = if ok(a_full) {
                    (a_full, false)
                } else {
                    // Largest deliverable share of the demand's acceleration beyond coasting.
                    let (mut good, mut bad) = (0.0, 1.0);
                    for _ in 0..30 {
                        let m = 0.5 * (good + bad);
                        if ok(a_coast + m * (a_full - a_coast)) {
                            good = m;
                        } else {
                            bad = m;
                        }
                    }
                    (a_coast + good * (a_full - a_coast), true)
                };
                let effective = if v < STANDSTILL_SPEED_M_PER_S {
                    p
                } else {
                    wheel_power_demand_w(veh, &step_at(veh, v, accel, c.mu))
                };
                let next = if v < STANDSTILL_SPEED_M_PER_S && p <= 0.0 {
                    0.0
                } else {
                    (v + accel * DT_S).clamp(0.0, speed.hi())
                };
                ExoPoint {
                    demand_w: p,
                    speed_m_per_s: v,
                    effective_demand_w: effective,
                    accel_m_per_s2: accel,
                    next_speed_m_per_s: next,
                    saturated,
                }
            })
            .collect()
    };
    // The chain: next demand from the driver model, next speed interpolated between its grid
    // neighbours.
    let rows = points
        .iter()
        .enumerate()
        .map(|(z, pt)| {
            let (l, i) = (z / nd, z % nd);
            let (la, lb, w) = neighbours(&speed, pt.next_speed_m_per_s);
            let mut row = Vec::with_capacity(2 * nd);
            let mut sum = 0.0;
            for (j, &p) in driver.row(l, i).iter().enumerate() {
                for (ln, pl) in [(la, 1.0 - w), (lb, w)] {
                    let q = p * pl;
                    if q > 1e-10 {
                        row.push((ln * nd + j, q));
                        sum += q;
                    }
                }
            }
            row.iter_mut().for_each(|(_, q)| *q /= sum);
            row
        })
        .collect();
    let chain = MarkovChain::from_rows(rows)?;
    let exo: Vec<Exogenous> = points
        .iter()
        .map(|p| step_at(veh, p.speed_m_per_s, p.accel_m_per_s2, c.mu))
        .collect();
    let split = SplitModel::new(veh, exo, tsr_values, true, DT_S);
    Ok(SdpData {
        demand,
        speed,
        soc,
        tsr,
        driver,
        points,
        chain,
        split,
        build_s: started.elapsed().as_secs_f64(),
        config,
    })
}

/// The stochastic model: the EM-only problem's transition and fuel, plus the SOC penalty.
pub struct SdpModel<'a> {
    /// The EM-only model on the split model of the exogenous points.
    pub em: EmModel<'a>,
    /// The SOC penalty.
    pub penalty: SocPenalty,
}

impl Model<1, 1> for SdpModel<'_> {
    type Stage = ();
    fn prepare(&self, _z: usize, _inputs: &InputSet<1>) {}
    // Inlined into the solver's fast kernel, compiled with it for the CPU's vector unit.
    #[inline(always)]
    fn eval_row(
        &self,
        _: &(),
        z: usize,
        u: InputRef<'_, 1>,
        row: Row<'_, 1>,
        out: &mut RowOut<'_, 1>,
    ) {
        Model::eval_row(&self.em, &(), z, u, row, out);
        for (cost, &next) in out.cost.iter_mut().zip(out.next[0].iter()) {
            if cost.is_finite() {
                *cost += self.penalty.cost(next);
            }
        }
    }
}

/// Convergence of one solve, for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Convergence {
    /// Algorithm.
    pub algorithm: String,
    /// Converged within the limits.
    pub converged: bool,
    /// Outer iterations (Bellman sweeps of VI, improvements of PI).
    pub iterations: usize,
    /// Operator applications in policy evaluations.
    pub evaluation_sweeps: usize,
    /// Sup norm of `T J - J` of the returned value function, g.
    pub residual_g: f64,
    /// Bound on the value error, g.
    pub error_bound_g: f64,
    /// Wall time of the solve (after the tabulation), s.
    pub solve_s: f64,
    /// Policy changes per improvement (PI) or sweep (VI, first 50).
    pub policy_changes: Vec<usize>,
}

impl Convergence {
    fn of(stats: &StochasticStats) -> Self {
        Self {
            algorithm: stats.algorithm.clone(),
            converged: stats.converged,
            iterations: stats.outer_iterations,
            evaluation_sweeps: stats.evaluation_sweeps,
            residual_g: stats.residual,
            error_bound_g: stats.error_bound,
            solve_s: stats.solve_s,
            policy_changes: stats
                .history
                .iter()
                .take(50)
                .map(|r| r.policy_changes)
                .collect(),
        }
    }
}

/// Another algorithm's solve against the exported one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Its convergence.
    pub convergence: Convergence,
    /// States where its policy differs from the exported one.
    pub policy_differences: usize,
    /// Largest difference of the value functions, g.
    pub value_difference_g: f64,
}

/// What a solve reports besides the tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SdpReport {
    /// Training cycles.
    pub train: Vec<String>,
    /// Training transitions.
    pub transitions: usize,
    /// Grids: demand (W), speed (m/s), SOC, TSR as (min, max, points).
    pub grids: serde_json::Value,
    /// Discount factor.
    pub discount: f64,
    /// SOC penalty.
    pub penalty: SocPenalty,
    /// Markov options.
    pub markov: MarkovOptions,
    /// Share of (demand, speed) points with a fractional count >= 1.
    pub markov_coverage: f64,
    /// Exogenous points whose demand was saturated.
    pub saturated_points: usize,
    /// Non-zero transition probabilities of the chain.
    pub chain_nonzeros: usize,
    /// States (exogenous x SOC).
    pub states: usize,
    /// Feasible state-input pairs.
    pub feasible_pairs: usize,
    /// States without a feasible input.
    pub states_without_input: usize,
    /// Build (driver model, points, chain, split model) wall time, s.
    pub build_s: f64,
    /// Tabulation of the model for the solver, s.
    pub tabulate_s: f64,
    /// Policy iteration (the exported policy).
    pub policy_iteration: Convergence,
    /// Value iteration and modified policy iteration on the same tabulation, for comparison
    /// (if asked for).
    pub comparisons: Vec<Comparison>,
    /// Expected discounted cost from rest at the SOC target, g.
    pub value_at_rest_g: f64,
}

/// A solved stochastic problem.
pub struct SdpResult {
    /// The data.
    pub data: SdpData,
    /// The policy-iteration solution (exported).
    pub solution: StochasticSolution<1, 1>,
    /// The report.
    pub report: SdpReport,
}

/// The algorithm for a forcing: inexact policy iteration with the aggregation preconditioner,
/// or for 0 exact policy iteration with plain BiCGSTAB.
pub fn algorithm(forcing: f64) -> anyhow::Result<Algorithm> {
    anyhow::ensure!(
        (0.0..1.0).contains(&forcing),
        "the forcing must be in [0, 1) (0: exact policy iteration), not {forcing}"
    );
    Ok(if forcing == 0.0 {
        Algorithm::PolicyIteration(Evaluation::Krylov)
    } else {
        Algorithm::InexactPolicyIteration {
            evaluation: Evaluation::AggregatedKrylov,
            forcing,
        }
    })
}

/// Solves the problem by policy iteration (exported) and, if asked, by exact policy iteration,
/// value iteration and modified policy iteration for comparison.
pub fn solve(data: SdpData, compare: bool) -> anyhow::Result<SdpResult> {
    let c = &data.config;
    let problem = StochasticProblem::<1, 1>::builder()
        .state_grids([data.soc])
        .input_grids([data.tsr])
        .chain(data.chain.clone())
        .discount(c.discount)
        .tolerance(c.tolerance)
        .outside(OutsideBox::Clamp)
        .kernel(c.kernel)
        .build()?;
    let model = SdpModel {
        em: EmModel {
            split: &data.split,
            tsf: c.vehicle.transfer_case.default_tsf,
        },
        penalty: c.penalty,
    };
    let table = problem.tabulate(&model)?;
    let pi = table.solve(c.algorithm);
    let others = if compare {
        vec![
            Algorithm::PolicyIteration(Evaluation::Krylov),
            Algorithm::ValueIteration,
            Algorithm::PolicyIteration(Evaluation::Sweeps(defaults::MPI_SWEEPS)),
        ]
    } else {
        Vec::new()
    };
    let comparisons = others
        .into_iter()
        .map(|algorithm| {
            let other = table.solve(algorithm);
            Comparison {
                convergence: Convergence::of(&other.stats),
                policy_differences: pi
                    .policy
                    .iter()
                    .zip(&other.policy)
                    .filter(|(a, b)| a != b)
                    .count(),
                value_difference_g: pi
                    .value
                    .iter()
                    .zip(&other.value)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max),
            }
        })
        .collect();
    let rest = data.z(0, neighbours(&data.demand, 0.0).0);
    let report = SdpReport {
        train: c.train.iter().map(|c| c.name.clone()).collect(),
        transitions: data.driver.transitions,
        grids: grids_json(&data),
        discount: c.discount,
        penalty: c.penalty,
        markov: c.markov,
        markov_coverage: data.driver.coverage(1.0),
        saturated_points: data.points.iter().filter(|p| p.saturated).count(),
        chain_nonzeros: data.chain.nonzeros(),
        states: pi.stats.states,
        feasible_pairs: pi.stats.feasible_pairs,
        states_without_input: pi.stats.states_without_input,
        build_s: data.build_s,
        tabulate_s: table.tabulate_s(),
        policy_iteration: Convergence::of(&pi.stats),
        comparisons,
        value_at_rest_g: pi.value_at(rest, &[c.penalty.target]),
    };
    drop(table);
    drop(problem);
    Ok(SdpResult {
        data,
        solution: pi,
        report,
    })
}

fn grids_json(data: &SdpData) -> serde_json::Value {
    let g = |grid: &Grid, unit: &str| serde_json::json!({"min": grid.lo(), "max": grid.hi(), "points": grid.len(), "unit": unit});
    serde_json::json!({
        "wheel_power_demand": g(&data.demand, "W"),
        "soc": g(&data.soc, "1"),
        "vehicle_speed": g(&data.speed, "m/s"),
        "tsr": g(&data.tsr, "1"),
    })
}

/// Rounds a table value so the file stays short and reproducible (TSR grid values).
fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// The policy as a table set: the optimal TSR and the engine state by (wheel power demand, SOC,
/// speed), with provenance.
pub fn policy_tables(result: &SdpResult) -> anyhow::Result<TableSet> {
    let d = &result.data;
    let c = &d.config;
    let (nd, ns, nsoc) = (d.demand.len(), d.speed.len(), d.soc.len());
    let mut tsr = Vec::with_capacity(nd * ns * nsoc);
    for i in 0..nd {
        for m in 0..nsoc {
            for l in 0..ns {
                let s = d.z(l, i) * nsoc + m;
                let u = result.solution.policy[s];
                let value = if u == NO_INPUT {
                    0.0
                } else {
                    round6(result.solution.policy_values[s][0])
                };
                tsr.push(value);
            }
        }
    }
    let axes = vec![
        Axis::new(AXES[0], "W", d.demand.values()),
        Axis::new(AXES[1], "1", d.soc.values()),
        Axis::new(AXES[2], "m/s", d.speed.values()),
    ];
    let mut grid = std::collections::BTreeMap::new();
    if let serde_json::Value::Object(map) = grids_json(d) {
        grid.extend(map);
    }
    let r = &result.report;
    let notes = serde_json::json!({
        "method": format!("stochastic DP (thesis 5.2.2, eq. 5.1): discounted infinite horizon, {}", c.algorithm.name()),
        "states": "wheel power demand and vehicle speed (Markov chain of the driver), SOC",
        "control": "TSR; TSF at the static load split; regeneration on",
        "cost": "fuel g per step + weight_g * max(0, |SOC' - target| - half_band)^2",
        "train": r.train,
        "transitions": r.transitions,
        "discount": c.discount,
        "penalty": c.penalty,
        "markov": c.markov,
        "saturated_points": r.saturated_points,
        "states_without_input": r.states_without_input,
        "iterations": r.policy_iteration.iterations,
        "evaluation_sweeps": r.policy_iteration.evaluation_sweeps,
        "residual_g": r.policy_iteration.residual_g,
        "error_bound_g": r.policy_iteration.error_bound_g,
        "mu": c.mu,
    });
    let mut set = TableSet::new(Provenance {
        cycle: r.train.join("+"),
        problem: "sdp".into(),
        grid,
        dp_cost: r.value_at_rest_g,
        dp_cost_unit: "g (expected discounted cost from rest at the SOC target)".into(),
        tool: "hevdp".into(),
        tool_version: env!("CARGO_PKG_VERSION").into(),
        notes: Some(notes.to_string()),
    });
    set.insert(
        TSR_TABLE,
        Table::new(
            "tsr",
            "1",
            "optimal torque split ratio of the stochastic DP by wheel power demand, SOC and vehicle speed (0: electric drive)",
            axes,
            tsr,
        )?,
    );
    Ok(set)
}

/// Writes a policy file: validated as [`TableSet::save`] does, as compact JSON (one line; the
/// table has some 60 000 values), and read back to make sure the controller can load it.
pub fn save_policy(set: &TableSet, path: &std::path::Path) -> anyhow::Result<()> {
    set.validate()?;
    let text = serde_json::to_string(set)? + "\n";
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    let back = TableSet::load(path)?;
    anyhow::ensure!(
        &back == set,
        "{}: does not read back as written",
        path.display()
    );
    Ok(())
}

/// A simulation of the policy on the simplified model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimSummary {
    /// Cycle.
    pub cycle: String,
    /// Distance, km.
    pub distance_km: f64,
    /// Fuel, g.
    pub fuel_g: f64,
    /// SOC at the start and the end, and the extremes.
    pub soc_start: f64,
    /// SOC at the end.
    pub soc_end: f64,
    /// Lowest SOC.
    pub soc_min: f64,
    /// Highest SOC.
    pub soc_max: f64,
    /// Stored battery energy change, J.
    pub battery_energy_change_j: f64,
    /// Fuel, l/100 km, raw.
    pub fuel_l_per_100km_raw: f64,
    /// Fuel, l/100 km, SOC-corrected with the given equivalence factor.
    pub fuel_l_per_100km: f64,
    /// Engine starts.
    pub engine_starts: usize,
    /// Steps where the policy's TSR was infeasible and the nearest feasible one was applied.
    pub fallbacks: usize,
}

/// Runs the policy (the controller's decision rule, [`SdpPolicy::decide`], without its minimum
/// engine run time and with no hysteresis at the 1 s step) along a cycle on
/// the simplified model from `soc0`; fuel SOC-corrected by `k_kg_per_j` (kg of fuel per J of
/// stored battery energy, the co-simulation's factor).
pub fn simulate(
    veh: &Vehicle,
    set: &TableSet,
    cycle: &Cycle,
    mu: f64,
    soc0: f64,
    k_kg_per_j: f64,
) -> anyhow::Result<SimSummary> {
    let policy = SdpPolicy::from_set(set)?;
    let exo = simplified::exogenous_from_cycle(veh, cycle, DT_S, mu)?;
    let tsf = veh.transfer_case.default_tsf;
    let candidates = Grid::new(0.0, 2.0, 21)?.values();
    let mut soc = soc0;
    let (mut soc_min, mut soc_max) = (soc0, soc0);
    let mut fuel = 0.0;
    let mut engine_on = false;
    let mut starts = 0;
    let mut fallbacks = 0;
    for k in 0..exo.len() {
        let e = &exo[k];
        let next_exo = exo.get(k + 1).unwrap_or(e);
        let demand = wheel_power_demand_w(veh, e);
        let traction = demand > 0.0 && e.gear > 0;
        let (tsr, on) = if traction {
            policy.decide(demand, soc, e.speed_m_per_s, engine_on, 0.0)
        } else {
            (0.0, false)
        };
        if on && !engine_on {
            starts += 1;
        }
        engine_on = on;
        let state = SimplifiedState {
            soc,
            rrsr: simplified::rrsr_at_split(veh, e, tsf),
        };
        let run = |tsr: f64| {
            simplified::simplified_step(veh, &state, &SplitInput { tsr, tsf }, e, next_exo, DT_S)
        };
        let mut out = run(tsr);
        if out.infeasible.is_some() {
            let mut order = candidates.clone();
            order.sort_by(|a, b| (a - tsr).abs().total_cmp(&(b - tsr).abs()));
            if let Some(o) = order.into_iter().map(run).find(|o| o.infeasible.is_none()) {
                out = o;
                fallbacks += 1;
            } else {
                anyhow::bail!("{}: no feasible TSR at step {k}", cycle.name);
            }
        }
        fuel += out.fuel_g;
        soc = out.next.soc;
        soc_min = soc_min.min(soc);
        soc_max = soc_max.max(soc);
    }
    let distance_km = exo.iter().map(|e| e.speed_m_per_s * DT_S).sum::<f64>() / 1000.0;
    let d_energy = veh.battery.stored_energy_j(soc) - veh.battery.stored_energy_j(soc0);
    let per = |g: f64| g / 1000.0 * veh.engine.litres_per_kg() / (distance_km / 100.0);
    Ok(SimSummary {
        cycle: cycle.name.clone(),
        distance_km,
        fuel_g: fuel,
        soc_start: soc0,
        soc_end: soc,
        soc_min,
        soc_max,
        battery_energy_change_j: d_energy,
        fuel_l_per_100km_raw: per(fuel),
        fuel_l_per_100km: per(fuel - 1000.0 * k_kg_per_j * d_energy),
        engine_starts: starts,
        fallbacks,
    })
}

/// The deterministic DP optimum of the EM-only problem on a cycle (the same solve as `hevdp
/// solve --problem em`), with its fuel SOC-corrected by `k_kg_per_j`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DpBound {
    /// Cycle.
    pub cycle: String,
    /// Distance, km.
    pub distance_km: f64,
    /// Fuel, g.
    pub fuel_g: f64,
    /// SOC at the start and at the end.
    pub soc_start: f64,
    /// SOC at the end.
    pub soc_end: f64,
    /// Stored battery energy change, J.
    pub battery_energy_change_j: f64,
    /// Raw fuel, l/100 km.
    pub fuel_l_per_100km_raw: f64,
    /// SOC-corrected fuel, l/100 km.
    pub fuel_l_per_100km: f64,
    /// Solve time, s.
    pub solve_s: f64,
}

/// Solves the EM-only DP on a cycle (default grids and boundary method of `hevdp solve`).
pub fn dp_bound(veh: &Vehicle, cycle: &Cycle, mu: f64, k_kg_per_j: f64) -> anyhow::Result<DpBound> {
    let exo = simplified::exogenous_from_cycle(veh, cycle, DT_S, mu)?;
    let r = problems::solve(&SolveConfig {
        problem: ProblemKind::Em,
        vehicle: veh.clone(),
        cycle_name: cycle.name.clone(),
        exo,
        slip_weight_g: problems::DEFAULT_SLIP_WEIGHT_G,
        soc_start: problems::SOC_START,
        grid: GridSizes::default(),
        boundary: None,
        progress: false,
        kernel: Kernel::default(),
    })?;
    let s = &r.summary;
    let d_energy =
        veh.battery.stored_energy_j(s.soc_end) - veh.battery.stored_energy_j(s.soc_start);
    let per = |g: f64| g / 1000.0 * veh.engine.litres_per_kg() / (s.distance_km / 100.0);
    Ok(DpBound {
        cycle: cycle.name.clone(),
        distance_km: s.distance_km,
        fuel_g: s.fuel_g,
        soc_start: s.soc_start,
        soc_end: s.soc_end,
        battery_energy_change_j: d_energy,
        fuel_l_per_100km_raw: s.fuel_l_per_100km,
        fuel_l_per_100km: per(s.fuel_g - 1000.0 * k_kg_per_j * d_energy),
        solve_s: s.solve_s,
    })
}

/// One point of the DP's fuel against its final SOC.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DpPoint {
    /// Final-SOC window asked for.
    pub window: (f64, f64),
    /// Final SOC reached.
    pub soc_end: f64,
    /// Stored battery energy change, J.
    pub battery_energy_change_j: f64,
    /// Fuel, g.
    pub fuel_g: f64,
}

/// The EM-only DP of `hevdp solve` (SOC grid, TSR grid, boundary line, the same split model)
/// from `soc0` with another final-SOC window: the optimal fuel for a given battery energy change.
pub fn dp_em_window(
    veh: &Vehicle,
    cycle: &Cycle,
    mu: f64,
    soc0: f64,
    window: (f64, f64),
) -> anyhow::Result<DpPoint> {
    use dp_solver::{BoundaryMethod, Problem, Window};
    let exo = simplified::exogenous_from_cycle(veh, cycle, DT_S, mu)?;
    let g = GridSizes::default();
    let tsr = Grid::new(simplified::TSR_RANGE.0, simplified::TSR_RANGE.1, g.tsr)?;
    let n = exo.len();
    let split = SplitModel::new(veh, exo, tsr.values(), true, DT_S);
    let problem = Problem::<1, 1>::builder()
        .state_grids([Grid::new(
            problems::SOC_RANGE.0,
            problems::SOC_RANGE.1,
            g.soc,
        )?])
        .input_grids([tsr])
        .stages(n)
        .initial_state([soc0])
        .final_window([Window::new(window.0, window.1)])
        .boundary(BoundaryMethod::Line)
        .build()?;
    let sol = problem.solve(&EmModel {
        split: &split,
        tsf: veh.transfer_case.default_tsf,
    })?;
    let soc_end = sol.states.last().map_or(soc0, |x| x[0]);
    Ok(DpPoint {
        window,
        soc_end,
        battery_energy_change_j: veh.battery.stored_energy_j(soc_end)
            - veh.battery.stored_energy_j(soc0),
        fuel_g: sol.stage_costs.iter().sum(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demand_and_acceleration_are_inverse_and_match_the_simplified_step() {
        let veh = Vehicle::default_vehicle();
        for &(v, a) in &[(3.0, 1.2), (12.0, -0.8), (25.0, 0.3), (33.0, -2.5)] {
            let exo = step_at(&veh, v, a, 0.9);
            let p = wheel_power_demand_w(&veh, &exo);
            assert!((acceleration_for_demand(&veh, v, p) - a).abs() < 1e-12);
            let state = SimplifiedState {
                soc: 0.55,
                rrsr: 0.5,
            };
            let out = simplified::simplified_step(
                &veh,
                &state,
                &SplitInput {
                    tsr: 1.0,
                    tsf: veh.transfer_case.default_tsf,
                },
                &exo,
                &exo,
                1.0,
            );
            let p_model = out.torque_demand_nm * v / veh.chassis.params.wheel_radius_m;
            assert!(
                (p - p_model).abs() < 1e-6 * p.abs().max(1.0),
                "{p} vs {p_model}"
            );
        }
    }

    #[test]
    fn stationary_gear_follows_the_schedule() {
        let veh = Vehicle::default_vehicle();
        assert_eq!(stationary_gear(&veh, 0.0, 1.0, 100.0), 0);
        assert_eq!(stationary_gear(&veh, 2.0, 1.0, 100.0), 1);
        // In the hysteresis band (upshift 24 km/h, downshift 14 km/h) accelerating stays low and
        // decelerating stays high.
        let v = 20.0 / 3.6;
        assert_eq!(stationary_gear(&veh, v, 0.5, 100.0), 1);
        assert_eq!(stationary_gear(&veh, v, -0.5, 100.0), 2);
        assert_eq!(stationary_gear(&veh, 30.0, 0.1, 200.0), 5);
    }

    #[test]
    fn penalty_is_zero_in_the_band_and_quadratic_outside() {
        let p = SocPenalty {
            target: 0.55,
            half_band: 0.05,
            weight_g: 1000.0,
        };
        assert_eq!(p.cost(0.55), 0.0);
        assert_eq!(p.cost(0.595), 0.0);
        assert_eq!(p.cost(0.505), 0.0);
        assert!(p.cost(0.5) < 1e-12);
        assert!((p.cost(0.65) - 2.5).abs() < 1e-9);
        assert!((p.cost(0.45) - 2.5).abs() < 1e-9);
        assert!((p.cost(0.40) - 10.0).abs() < 1e-9);
    }
}
