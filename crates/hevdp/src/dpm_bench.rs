//! The dpm example HEV (Sundström & Guzzella 2009), as restated in
//! `shared/bench/dpm-hev-benchmark.md`, solved through the generic [`dp_solver`] API.
//!
//! One state (battery SOC), one input (motor share of the torque `u` in `[-1, 1]`). The
//! drive-cycle demand of a stage fixes speed, acceleration and gear, so everything except the
//! battery depends only on (stage, input) and is computed once per stage in
//! [`Model::prepare`] (the "split model"); only the battery, which depends
//! on SOC, is evaluated per state.

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Instant;

use hev_physics::cycle::{Cycle, CycleError};

use dp_solver::{
    BoundaryMethod, DpError, ForwardMode, Grid, InputRef, InputSet, Isa, Kernel, Model, Problem,
    Row, RowOut, Window,
};

/// Wheel radius, m.
const WHEEL_RADIUS_M: f64 = 0.3;
/// Rolling resistance force, N.
const ROLLING_FORCE_N: f64 = 144.0;
/// Aerodynamic coefficient, N s^2 / m^2.
const AERO_N_S2_PER_M2: f64 = 0.48;
/// Vehicle mass, kg.
const MASS_KG: f64 = 1800.0;
/// Gear ratios of gears 1..=6.
const GEAR_RATIOS: [f64; 6] = [17.0, 9.6, 6.3, 4.6, 3.7, 3.5];
/// Gearbox efficiency.
const GEARBOX_EFFICIENCY: f64 = 0.95;
/// Engine inertia, kg m^2.
const ENGINE_INERTIA_KG_M2: f64 = 0.14;
/// Motor inertia, kg m^2.
const MOTOR_INERTIA_KG_M2: f64 = 0.03;
/// Engine speed below which the engine cannot deliver torque, rad/s.
const ENGINE_MIN_SPEED_RAD_S: f64 = 100.0;
/// Engine table speeds, rad/s.
const ENGINE_SPEEDS_RAD_S: [f64; 8] = [112.0, 168.0, 224.0, 280.0, 336.0, 392.0, 447.0, 503.0];
/// Engine drag torque at the table speeds, N m.
const ENGINE_DRAG_NM: [f64; 8] = [22.24, 22.24, 22.47, 23.37, 24.65, 27.27, 29.85, 29.77];
/// Engine efficiency at the table speeds.
const ENGINE_EFFICIENCY: [f64; 8] = [0.423, 0.420, 0.446, 0.445, 0.446, 0.445, 0.440, 0.423];
/// Engine maximum torque at the table speeds, N m.
const ENGINE_MAX_TORQUE_NM: [f64; 8] = [129.0, 163.0, 190.0, 194.0, 197.0, 199.0, 198.0, 196.0];
/// Fuel lower heating value, J/kg.
const FUEL_LHV_J_PER_KG: f64 = 42.5e6;
/// Motor table speed step (speeds 0, 50, ..., 600 rad/s).
const MOTOR_SPEED_STEP_RAD_S: f64 = 50.0;
/// Motor table torque step (|torque| 0, 10, ..., 160 N m).
const MOTOR_TORQUE_STEP_NM: f64 = 10.0;
/// Motor maximum torque at 0, 50, ..., 600 rad/s, N m (minimum = -maximum).
const MOTOR_MAX_TORQUE_NM: [f64; 13] = [
    130.0, 130.0, 130.0, 110.0, 105.0, 95.0, 80.0, 70.0, 59.0, 50.0, 40.0, 32.0, 28.0,
];
/// Motor efficiency (%) by speed row (0:50:600 rad/s) and |torque| column (0:10:160 N m), read
/// once from `data/dpm_motor_efficiency_percent.csv` (compiled in).
fn motor_efficiency_percent() -> &'static [[f64; 17]; 13] {
    static TABLE: OnceLock<[[f64; 17]; 13]> = OnceLock::new();
    TABLE.get_or_init(|| {
        let text = include_str!("../data/dpm_motor_efficiency_percent.csv");
        let rows: Vec<[f64; 17]> = text
            .lines()
            .filter(|line| !line.starts_with('#'))
            .map(|line| {
                let values: Vec<f64> = line
                    .split(',')
                    .map(|v| v.parse().expect("a number"))
                    .collect();
                values.try_into().expect("17 torque columns")
            })
            .collect();
        rows.try_into().expect("13 speed rows")
    })
}
/// Battery table SOC step (SOC 0, 0.2, ..., 1).
const BATTERY_SOC_STEP: f64 = 0.2;
/// Discharge resistance at the table SOCs, ohm.
const BATTERY_R_DISCHARGE_OHM: [f64; 6] = [1.75, 0.60, 0.40, 0.30, 0.30, 0.30];
/// Charge resistance at the table SOCs, ohm.
const BATTERY_R_CHARGE_OHM: [f64; 6] = [0.35, 0.50, 0.85, 1.00, 2.00, 5.00];
/// Open-circuit voltage at the table SOCs, V.
const BATTERY_VOC_V: [f64; 6] = [230.0, 240.0, 245.0, 250.0, 255.0, 257.0];
/// Battery capacity, A s (6 Ah).
const BATTERY_CAPACITY_AS: f64 = 6.0 * 3600.0;
/// Coulombic efficiency while charging.
const CHARGE_EFFICIENCY: f64 = 0.9;
/// Discharge current limit, A.
const DISCHARGE_LIMIT_A: f64 = 100.0;
/// Charge current limit, A.
const CHARGE_LIMIT_A: f64 = 125.0;
/// Fuel density used for l/100 km, kg/l.
const FUEL_DENSITY_KG_PER_L: f64 = 0.75;

/// Linear interpolation with linear extrapolation on a non-uniform table.
fn interp_extrap(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let last = xs.len() - 2;
    let i = xs[1..=last].iter().take_while(|&&b| b <= x).count();
    let (x0, x1, y0, y1) = (xs[i], xs[i + 1], ys[i], ys[i + 1]);
    y0 + (x - x0) * (y1 - y0) / (x1 - x0)
}

/// Linear interpolation with linear extrapolation on a uniform table starting at 0.
#[inline(always)]
fn uniform_extrap(step: f64, ys: &[f64; 6], x: f64) -> f64 {
    let t = x / step;
    // Clamp the segment index, not `t`: outside the table the end segments extrapolate.
    let i = if t < 1.0 {
        0
    } else if t >= 4.0 {
        4
    } else {
        t as usize
    };
    ys[i] + (t - i as f64) * (ys[i + 1] - ys[i])
}

/// Motor efficiency by bilinear interpolation; `None` outside the table.
fn motor_efficiency(speed_rad_s: f64, torque_abs_nm: f64) -> Option<f64> {
    let m = motor_efficiency_percent();
    let (rows, cols) = (m.len(), m[0].len());
    let s = speed_rad_s / MOTOR_SPEED_STEP_RAD_S;
    let t = torque_abs_nm / MOTOR_TORQUE_STEP_NM;
    if !(s >= 0.0 && s <= (rows - 1) as f64 && t >= 0.0 && t <= (cols - 1) as f64) {
        return None;
    }
    let i = (s as usize).min(rows - 2);
    let j = (t as usize).min(cols - 2);
    let (ws, wt) = (s - i as f64, t - j as f64);
    let low = m[i][j] + wt * (m[i][j + 1] - m[i][j]);
    let high = m[i + 1][j] + wt * (m[i + 1][j + 1] - m[i + 1][j]);
    Some(0.01 * (low + ws * (high - low)))
}

/// Motor torque limit (symmetric) by speed, with linear extrapolation.
fn motor_max_torque_nm(speed_rad_s: f64) -> f64 {
    let n = MOTOR_MAX_TORQUE_NM.len();
    let t = speed_rad_s / MOTOR_SPEED_STEP_RAD_S;
    let i = if t < 0.0 { 0 } else { (t as usize).min(n - 2) };
    let y = &MOTOR_MAX_TORQUE_NM;
    y[i] + (t - i as f64) * (y[i + 1] - y[i])
}

/// Driving demand of one stage, from the cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageDemand {
    /// Interval-average speed, m/s.
    pub speed_mps: f64,
    /// Acceleration over the interval, m/s^2.
    pub accel_mps2: f64,
    /// Gear, 0 (standstill, clutch open) or 1..=5.
    pub gear: usize,
    /// Interval length, s.
    pub duration_s: f64,
}

/// Gear by interval-average speed, as in the benchmark definition.
pub fn gear_for_speed(speed_mps: f64) -> usize {
    if speed_mps < 1e-3 {
        return 0;
    }
    let kmh = speed_mps * 3.6;
    match kmh {
        v if v < 15.0 => 1,
        v if v < 35.0 => 2,
        v if v < 50.0 => 3,
        v if v < 65.0 => 4,
        _ => 5,
    }
}

/// The stage demands of a sampled speed trace (`time_s`, `speed_mps` of equal length >= 2).
pub fn stage_demands(time_s: &[f64], speed_mps: &[f64]) -> Result<Vec<StageDemand>, BenchError> {
    if time_s.len() != speed_mps.len() || time_s.len() < 2 {
        return Err(BenchError::Samples(format!(
            "need at least two samples of time and speed of equal length (got {} and {})",
            time_s.len(),
            speed_mps.len()
        )));
    }
    let mut demands = Vec::with_capacity(time_s.len() - 1);
    for k in 0..time_s.len() - 1 {
        let duration_s = time_s[k + 1] - time_s[k];
        if !(duration_s > 0.0 && duration_s.is_finite()) {
            return Err(BenchError::Samples(format!(
                "time must increase strictly (sample {k}: {} -> {})",
                time_s[k],
                time_s[k + 1]
            )));
        }
        let speed = 0.5 * (speed_mps[k] + speed_mps[k + 1]);
        demands.push(StageDemand {
            speed_mps: speed,
            accel_mps2: (speed_mps[k + 1] - speed_mps[k]) / duration_s,
            gear: gear_for_speed(speed),
            duration_s,
        });
    }
    Ok(demands)
}

/// What the split model yields for one (stage, input): the stage fuel and the motor's electric
/// power, or infeasible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplitPoint {
    /// Fuel of the stage, kg (`INFINITY` when infeasible).
    pub fuel_kg: f64,
    /// Motor electric power, W (positive = drawn from the battery).
    pub motor_power_w: f64,
}

/// The dpm example vehicle over a given cycle.
#[derive(Debug, Clone)]
pub struct DpmHev {
    demands: Vec<StageDemand>,
    grid: Option<BatteryGrid>,
}

/// Open-circuit voltage and resistances at the points of the SOC grid, so that the backward
/// pass's rows skip the table interpolation and their loop has no branch (it vectorises).
#[derive(Debug, Clone)]
struct BatteryGrid {
    soc: Vec<f64>,
    voltage_v: Vec<f64>,
    /// Discharge and charge resistance, ohm.
    resistance_ohm: [Vec<f64>; 2],
}

impl DpmHev {
    /// The vehicle driving the given stage demands.
    pub fn new(demands: Vec<StageDemand>) -> Self {
        Self {
            demands,
            grid: None,
        }
    }

    /// Precomputes the battery on the SOC grid `soc` (the values the solver's rows hold); the
    /// results are the same bit for bit, only faster.
    pub fn on_soc_grid(mut self, soc: Vec<f64>) -> Self {
        let at = |table: &[f64; 6]| -> Vec<f64> {
            soc.iter()
                .map(|&s| uniform_extrap(BATTERY_SOC_STEP, table, s))
                .collect()
        };
        self.grid = Some(BatteryGrid {
            voltage_v: at(&BATTERY_VOC_V),
            resistance_ohm: [at(&BATTERY_R_DISCHARGE_OHM), at(&BATTERY_R_CHARGE_OHM)],
            soc,
        });
        self
    }

    /// Stage demands.
    pub fn demands(&self) -> &[StageDemand] {
        &self.demands
    }

    /// Travelled distance, km.
    pub fn distance_km(&self) -> f64 {
        self.demands
            .iter()
            .map(|d| d.speed_mps * d.duration_s)
            .sum::<f64>()
            / 1000.0
    }

    /// Powertrain of one stage and motor share `u` (everything but the battery).
    pub fn split(&self, k: usize, u: f64) -> SplitPoint {
        let infeasible = SplitPoint {
            fuel_kg: f64::INFINITY,
            motor_power_w: 0.0,
        };
        let d = self.demands[k];
        let wheel_speed = d.speed_mps / WHEEL_RADIUS_M;
        let wheel_accel = d.accel_mps2 / WHEEL_RADIUS_M;
        let wheel_torque = (ROLLING_FORCE_N
            + AERO_N_S2_PER_M2 * d.speed_mps * d.speed_mps
            + MASS_KG * d.accel_mps2)
            * WHEEL_RADIUS_M;
        let (shaft_speed, shaft_accel, shaft_torque) = match d.gear {
            0 => (0.0, 0.0, 0.0),
            g => {
                let r = GEAR_RATIOS[(g - 1).min(GEAR_RATIOS.len() - 1)];
                let torque = if wheel_torque > 0.0 {
                    wheel_torque / r / GEARBOX_EFFICIENCY
                } else {
                    wheel_torque / r * GEARBOX_EFFICIENCY
                };
                (r * wheel_speed, r * wheel_accel, torque)
            }
        };
        let clamped_speed = shaft_speed.clamp(ENGINE_SPEEDS_RAD_S[0], ENGINE_SPEEDS_RAD_S[7]);
        let engine_drag = ENGINE_INERTIA_KG_M2 * shaft_accel
            + interp_extrap(&ENGINE_SPEEDS_RAD_S, &ENGINE_DRAG_NM, clamped_speed);
        let motor_drag = MOTOR_INERTIA_KG_M2 * shaft_accel;
        // The engine is dragged along unless the motor alone drives (u = 1, engine decoupled).
        let total = if u != 1.0 { engine_drag } else { 0.0 } + motor_drag + shaft_torque;
        let (engine_torque, motor_torque) = if shaft_speed > 0.0 {
            let engine = if total > 0.0 { (1.0 - u) * total } else { 0.0 };
            (engine, u * total)
        } else {
            (0.0, 0.0)
        };
        if (engine_torque > 0.0 && shaft_speed < ENGINE_MIN_SPEED_RAD_S)
            || (total < 0.0 && motor_torque > 0.0)
        {
            return infeasible;
        }
        let engine_efficiency =
            interp_extrap(&ENGINE_SPEEDS_RAD_S, &ENGINE_EFFICIENCY, shaft_speed);
        let engine_max = interp_extrap(&ENGINE_SPEEDS_RAD_S, &ENGINE_MAX_TORQUE_NM, shaft_speed);
        if engine_torque > engine_max {
            return infeasible;
        }
        let fuel_rate_kg_s = engine_torque * shaft_speed / engine_efficiency / FUEL_LHV_J_PER_KG;
        let motor_efficiency = if shaft_speed != 0.0 {
            match motor_efficiency(shaft_speed, motor_torque.abs()) {
                Some(e) => e,
                None => return infeasible,
            }
        } else {
            1.0
        };
        let motor_max = motor_max_torque_nm(shaft_speed);
        if motor_torque > motor_max || motor_torque < -motor_max {
            return infeasible;
        }
        let motor_power_w = if motor_torque < 0.0 {
            shaft_speed * motor_torque * motor_efficiency
        } else {
            shaft_speed * motor_torque / motor_efficiency
        };
        SplitPoint {
            fuel_kg: fuel_rate_kg_s * d.duration_s,
            motor_power_w,
        }
    }

    /// Battery: SOC after one stage drawing `motor_power_w` from `soc`, or `None` if infeasible.
    #[inline(always)]
    pub fn battery_step(soc: f64, motor_power_w: f64, duration_s: f64) -> Option<f64> {
        let (efficiency, resistance_table, limit_a) = if motor_power_w > 0.0 {
            (1.0, &BATTERY_R_DISCHARGE_OHM, DISCHARGE_LIMIT_A)
        } else {
            (CHARGE_EFFICIENCY, &BATTERY_R_CHARGE_OHM, CHARGE_LIMIT_A)
        };
        battery_current(soc, motor_power_w, efficiency, resistance_table, limit_a)
            .map(|current| soc - current * duration_s / BATTERY_CAPACITY_AS)
    }
}

#[inline(always)]
fn battery_current(
    soc: f64,
    power_w: f64,
    efficiency: f64,
    resistance_table: &[f64; 6],
    limit_a: f64,
) -> Option<f64> {
    let voltage = uniform_extrap(BATTERY_SOC_STEP, &BATTERY_VOC_V, soc);
    let resistance = uniform_extrap(BATTERY_SOC_STEP, resistance_table, soc);
    let discriminant = voltage * voltage - 4.0 * resistance * power_w;
    if discriminant < 0.0 {
        return None;
    }
    let current = efficiency * (voltage - discriminant.sqrt()) / (2.0 * resistance);
    (current.abs() <= limit_a).then_some(current)
}

impl Model<1, 1> for DpmHev {
    type Stage = Vec<SplitPoint>;

    fn prepare(&self, k: usize, inputs: &InputSet<1>) -> Vec<SplitPoint> {
        inputs.iter().map(|u| self.split(k, u.value[0])).collect()
    }

    // Inlined into the solver's fast kernel, compiled with it for the CPU's vector unit.
    #[inline(always)]
    fn eval_row(
        &self,
        stage: &Vec<SplitPoint>,
        k: usize,
        u: InputRef<'_, 1>,
        row: Row<'_, 1>,
        out: &mut RowOut<'_, 1>,
    ) {
        let split = stage[u.flat];
        let duration_s = self.demands[k].duration_s;
        let n = row.x0.len();
        let next = &mut out.next[0][..n];
        let cost = &mut out.cost[..n];
        if split.fuel_kg == f64::INFINITY {
            next.copy_from_slice(row.x0);
            cost.fill(f64::INFINITY);
            return;
        }
        // The charge/discharge branch depends only on the input: choose it once per row.
        let discharging = split.motor_power_w > 0.0;
        let (efficiency, resistance_table, limit_a) = if discharging {
            (1.0, &BATTERY_R_DISCHARGE_OHM, DISCHARGE_LIMIT_A)
        } else {
            (CHARGE_EFFICIENCY, &BATTERY_R_CHARGE_OHM, CHARGE_LIMIT_A)
        };
        let charge_per_amp = duration_s / BATTERY_CAPACITY_AS;
        if let Some(g) = self.grid.as_ref().filter(|g| g.soc[..] == row.x0[..]) {
            // `battery_current` with the tables read off the grid and selects for its returns.
            let resistance = &g.resistance_ohm[usize::from(!discharging)];
            let power_w = split.motor_power_w;
            let states = row
                .x0
                .iter()
                .zip(g.voltage_v.iter().zip(resistance))
                .zip(next.iter_mut().zip(cost.iter_mut()));
            for ((&soc, (&voltage, &r)), (next, cost)) in states {
                let discriminant = voltage * voltage - 4.0 * r * power_w;
                let current = efficiency * (voltage - discriminant.sqrt()) / (2.0 * r);
                // A NaN discriminant fails the current test as in `battery_current`.
                let ok = (discriminant >= 0.0) & (current.abs() <= limit_a);
                *next = if ok {
                    soc - current * charge_per_amp
                } else {
                    soc
                };
                *cost = if ok { split.fuel_kg } else { f64::INFINITY };
            }
            return;
        }
        for i in 0..n {
            let soc = row.x0[i];
            match battery_current(
                soc,
                split.motor_power_w,
                efficiency,
                resistance_table,
                limit_a,
            ) {
                Some(current) => {
                    next[i] = soc - current * charge_per_amp;
                    cost[i] = split.fuel_kg;
                }
                None => {
                    next[i] = soc;
                    cost[i] = f64::INFINITY;
                }
            }
        }
    }
}

/// Errors of the benchmark command.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The cycle could not be loaded.
    #[error(transparent)]
    Cycle(#[from] CycleError),
    /// The cycle is too short or its time does not increase.
    #[error("cycle: {0}")]
    Samples(String),
    /// The DP solver failed.
    #[error(transparent)]
    Dp(#[from] DpError),
}

/// Settings of one benchmark run (the benchmark's defaults via [`Default`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BenchConfig {
    /// Cycle: a built-in name, a CSV path, or the name of a CSV in `shared/cycles`.
    pub cycle: String,
    /// SOC grid points on [0.4, 0.7].
    pub soc_points: usize,
    /// Input grid points on [-1, 1].
    pub input_points: usize,
    /// Boundary method.
    pub boundary: BoundaryMethod,
    /// Forward-pass mode.
    pub forward: ForwardMode,
    /// Progress bar on stderr.
    pub progress: bool,
    /// Solver kernel.
    pub kernel: Kernel,
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            cycle: "udds".into(),
            soc_points: 61,
            input_points: 21,
            boundary: BoundaryMethod::Line,
            forward: ForwardMode::Reevaluate,
            progress: false,
            kernel: Kernel::default(),
        }
    }
}

/// Grid sizes of a run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GridReport {
    /// SOC grid points.
    pub nx: usize,
    /// Input grid points.
    pub nu: usize,
}

/// Result of one benchmark run (the JSON printed by `hevdp bench-dpm`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchReport {
    /// Cycle as given.
    pub cycle: String,
    /// Boundary method.
    pub boundary: BoundaryMethod,
    /// Forward mode.
    pub forward: ForwardMode,
    /// Solver kernel (`fast` or `reference`).
    pub kernel: Kernel,
    /// Instruction set of the fast kernel on this machine (`avx512`, `avx2`, `scalar`), or
    /// `None` for the reference kernel.
    pub isa: Option<Isa>,
    /// Grid sizes.
    pub grid: GridReport,
    /// Number of stages.
    pub stages: usize,
    /// Total fuel, kg.
    pub fuel_kg: f64,
    /// Fuel, l/100 km (density 0.75 kg/l), not SOC-corrected.
    pub fuel_l_per_100km: f64,
    /// Final SOC.
    pub soc_end: f64,
    /// Whether the final SOC lies in the window [0.55, 0.56].
    pub soc_end_in_window: bool,
    /// Distance, km.
    pub distance_km: f64,
    /// Cost-to-go of the backward pass at SOC_0, kg.
    pub cost_to_go_at_start_kg: f64,
    /// Wall time of the solve (backward + forward), s.
    pub solve_s: f64,
    /// Backward part, s.
    pub backward_s: f64,
    /// Boundary-line refinement within the backward part, s.
    pub boundary_s: f64,
    /// Forward part, s.
    pub forward_s: f64,
    /// State-input evaluations, all phases.
    pub evaluations: u64,
}

/// Initial SOC of the benchmark.
pub const SOC_INITIAL: f64 = 0.55;
/// Final SOC window of the benchmark.
pub const SOC_FINAL_WINDOW: (f64, f64) = (0.55, 0.56);
/// SOC grid range of the benchmark.
pub const SOC_RANGE: (f64, f64) = (0.4, 0.7);
/// Infeasibility penalty of the benchmark (dpm's MyInf), kg.
pub const PENALTY_KG: f64 = 1000.0;

/// Builds the benchmark problem for a vehicle.
pub fn problem(vehicle: &DpmHev, config: &BenchConfig) -> Result<Problem<1, 1>, BenchError> {
    Ok(Problem::<1, 1>::builder()
        .state_grids([Grid::new(SOC_RANGE.0, SOC_RANGE.1, config.soc_points)?])
        .input_grids([Grid::new(-1.0, 1.0, config.input_points)?])
        .stages(vehicle.demands().len())
        .initial_state([SOC_INITIAL])
        .final_window([Window::new(SOC_FINAL_WINDOW.0, SOC_FINAL_WINDOW.1)])
        .boundary(config.boundary)
        .forward(config.forward)
        .penalty(PENALTY_KG)
        .progress(config.progress)
        .kernel(config.kernel)
        .build()?)
}

/// Runs the benchmark.
pub fn run(config: &BenchConfig) -> Result<BenchReport, BenchError> {
    let cycle = load_cycle(&config.cycle)?;
    let soc = Grid::new(SOC_RANGE.0, SOC_RANGE.1, config.soc_points)?;
    let vehicle =
        DpmHev::new(stage_demands(&cycle.time_s, &cycle.speed_mps)?).on_soc_grid(soc.values());
    let problem = problem(&vehicle, config)?;
    let started = Instant::now();
    let solution = problem.solve(&vehicle)?;
    let solve_s = started.elapsed().as_secs_f64();
    let distance_km = vehicle.distance_km();
    let fuel_kg = solution.cost;
    Ok(BenchReport {
        cycle: config.cycle.clone(),
        boundary: config.boundary,
        forward: config.forward,
        kernel: config.kernel,
        isa: (config.kernel == Kernel::Fast).then(Isa::detect),
        grid: GridReport {
            nx: config.soc_points,
            nu: config.input_points,
        },
        stages: problem.stages(),
        fuel_kg,
        fuel_l_per_100km: fuel_kg / FUEL_DENSITY_KG_PER_L / (distance_km / 100.0),
        soc_end: solution.states[problem.stages()][0],
        soc_end_in_window: solution.final_state_in_window,
        distance_km,
        cost_to_go_at_start_kg: solution.cost_to_go_at_start,
        solve_s,
        backward_s: solution.stats.backward_s,
        boundary_s: solution.stats.boundary_s,
        forward_s: solution.stats.forward_s,
        evaluations: solution.stats.evaluations(),
    })
}

/// Loads a cycle: a built-in name or a CSV path (see [`Cycle::load`]), or else the name of a
/// CSV in a `shared/cycles` folder (searched from the current directory upward, and
/// `$HEV_CYCLES_DIR`), where the benchmark's reference cycles such as `jn1015` live.
pub fn load_cycle(name_or_path: &str) -> Result<Cycle, BenchError> {
    match Cycle::load(name_or_path) {
        Err(CycleError::NotBuiltinOrFile { .. }) => {
            let file = format!("{name_or_path}.csv");
            let mut candidates: Vec<PathBuf> = Vec::new();
            if let Ok(dir) = std::env::var("HEV_CYCLES_DIR") {
                candidates.push(PathBuf::from(dir).join(&file));
            }
            if let Ok(cwd) = std::env::current_dir() {
                candidates.extend(cwd.ancestors().map(|a| a.join("shared/cycles").join(&file)));
            }
            match candidates.into_iter().find(|p| p.is_file()) {
                Some(path) => Ok(Cycle::load(&path.to_string_lossy())?),
                None => Ok(Cycle::load(name_or_path)?),
            }
        }
        other => Ok(other?),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_battery_on_the_grid_changes_no_bit() {
        let cycle = load_cycle("udds").unwrap();
        let plain = DpmHev::new(stage_demands(&cycle.time_s, &cycle.speed_mps).unwrap());
        let soc = Grid::new(SOC_RANGE.0, SOC_RANGE.1, 61).unwrap().values();
        let gridded = plain.clone().on_soc_grid(soc.clone());
        let inputs = InputSet::from_grids(&[Grid::new(-1.0, 1.0, 21).unwrap()]);
        let n = soc.len();
        let run = |model: &DpmHev, stage: &Vec<SplitPoint>, k, u| {
            let (mut next, mut cost) = (vec![0.0; n], vec![0.0; n]);
            let mut out = RowOut {
                next: [&mut next[..]],
                cost: &mut cost[..],
            };
            let row = Row {
                x0: &soc,
                rest: [0.0],
            };
            model.eval_row(stage, k, u, row, &mut out);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            (bits(&next), bits(&cost))
        };
        for k in 0..plain.demands().len() {
            let stage = plain.prepare(k, &inputs);
            for u in inputs.iter() {
                assert_eq!(
                    run(&plain, &stage, k, u),
                    run(&gridded, &stage, k, u),
                    "{k}"
                );
            }
        }
    }

    #[test]
    fn gear_thresholds_follow_the_benchmark() {
        assert_eq!(gear_for_speed(0.0), 0);
        assert_eq!(gear_for_speed(14.9 / 3.6), 1);
        assert_eq!(gear_for_speed(15.0 / 3.6 + 1e-9), 2);
        assert_eq!(gear_for_speed(49.0 / 3.6), 3);
        assert_eq!(gear_for_speed(64.0 / 3.6), 4);
        assert_eq!(gear_for_speed(100.0 / 3.6), 5);
    }

    #[test]
    fn uniform_table_extrapolates_linearly() {
        // Voc between 0.4 (245 V) and 0.6 (250 V), and beyond 1.0 along the last segment.
        assert!((uniform_extrap(0.2, &BATTERY_VOC_V, 0.5) - 247.5).abs() < 1e-12);
        assert!((uniform_extrap(0.2, &BATTERY_VOC_V, 1.1) - 258.0).abs() < 1e-12);
        assert!((uniform_extrap(0.2, &BATTERY_VOC_V, -0.1) - 225.0).abs() < 1e-12);
    }

    #[test]
    fn standstill_costs_nothing_and_keeps_soc() {
        let vehicle = DpmHev::new(vec![StageDemand {
            speed_mps: 0.0,
            accel_mps2: 0.0,
            gear: 0,
            duration_s: 1.0,
        }]);
        let p = vehicle.split(0, 0.0);
        assert_eq!(p.fuel_kg, 0.0);
        assert_eq!(p.motor_power_w, 0.0);
        assert_eq!(DpmHev::battery_step(0.55, 0.0, 1.0), Some(0.55));
    }

    #[test]
    fn cruising_engine_only_burns_fuel_and_motor_only_drains_battery() {
        let v = 50.0 / 3.6;
        let vehicle = DpmHev::new(vec![StageDemand {
            speed_mps: v,
            accel_mps2: 0.0,
            gear: gear_for_speed(v),
            duration_s: 1.0,
        }]);
        let engine = vehicle.split(0, 0.0);
        assert!(engine.fuel_kg > 0.0 && engine.fuel_kg < 1e-3);
        assert_eq!(engine.motor_power_w, 0.0);
        let motor = vehicle.split(0, 1.0);
        assert_eq!(motor.fuel_kg, 0.0);
        assert!(motor.motor_power_w > 0.0);
        let soc = DpmHev::battery_step(0.55, motor.motor_power_w, 1.0);
        assert!(matches!(soc, Some(s) if s < 0.55));
        // Charging (u < 0) raises SOC.
        let charge = vehicle.split(0, -0.5);
        assert!(charge.motor_power_w < 0.0);
        assert!(
            matches!(DpmHev::battery_step(0.55, charge.motor_power_w, 1.0), Some(s) if s > 0.55)
        );
    }

    fn solve(
        cycle: &str,
        soc_points: usize,
        input_points: usize,
        boundary: BoundaryMethod,
    ) -> BenchReport {
        run(&BenchConfig {
            cycle: cycle.into(),
            soc_points,
            input_points,
            boundary,
            ..BenchConfig::default()
        })
        .expect("the benchmark is feasible")
    }

    #[test]
    fn boundary_line_on_a_coarse_grid_is_close_to_a_fine_grid() {
        // The point of the boundary-line method: with 61 SOC points it is within a fraction of a
        // percent of a fine grid, where the penalty method overestimates noticeably.
        let fine = solve("udds", 241, 41, BoundaryMethod::Line);
        let line = solve("udds", 61, 21, BoundaryMethod::Line);
        let none = solve("udds", 61, 21, BoundaryMethod::None);
        let line_error = (line.fuel_kg - fine.fuel_kg) / fine.fuel_kg;
        let none_error = (none.fuel_kg - fine.fuel_kg) / fine.fuel_kg;
        assert!(line_error.abs() < 0.005, "line {line_error:+.4}");
        assert!(
            none_error > 2.0 * line_error.abs(),
            "none {none_error:+.4}, line {line_error:+.4}"
        );
        for report in [&fine, &line, &none] {
            assert!(report.soc_end_in_window, "{report:?}");
            assert!((report.distance_km - 11.99).abs() < 0.01);
            let l_per_100km = report.fuel_kg / 0.75 / (report.distance_km / 100.0);
            assert!((report.fuel_l_per_100km - l_per_100km).abs() < 1e-12);
        }
    }

    #[test]
    fn level_set_agrees_with_the_boundary_line() {
        let line = solve("hwfet", 61, 21, BoundaryMethod::Line);
        let level = solve("hwfet", 61, 21, BoundaryMethod::LevelSet);
        let difference = (level.fuel_kg - line.fuel_kg) / line.fuel_kg;
        assert!(difference.abs() < 0.005, "{difference:+.4}");
    }

    #[test]
    fn unknown_cycle_is_a_clear_error() {
        let error = run(&BenchConfig {
            cycle: "no-such-cycle".into(),
            ..BenchConfig::default()
        })
        .unwrap_err();
        assert!(error.to_string().contains("no-such-cycle"), "{error}");
    }

    #[test]
    fn stage_demands_follow_the_definition() {
        let demands = stage_demands(&[0.0, 1.0, 2.0], &[0.0, 2.0, 5.0]).unwrap();
        assert_eq!(demands.len(), 2);
        assert_eq!(demands[0].speed_mps, 1.0);
        assert_eq!(demands[0].accel_mps2, 2.0);
        assert_eq!(demands[1].speed_mps, 3.5);
        assert_eq!(demands[1].gear, 1); // 12.6 km/h
        assert!(stage_demands(&[0.0], &[0.0]).is_err());
        assert!(stage_demands(&[0.0, 0.0], &[0.0, 1.0]).is_err());
    }

    #[test]
    fn regenerating_against_traction_is_infeasible() {
        // Braking (total torque < 0) with u < 0 would make the motor drive: infeasible.
        let vehicle = DpmHev::new(vec![StageDemand {
            speed_mps: 10.0,
            accel_mps2: -1.0,
            gear: gear_for_speed(10.0),
            duration_s: 1.0,
        }]);
        assert_eq!(vehicle.split(0, -0.5).fuel_kg, f64::INFINITY);
        assert!(vehicle.split(0, 0.5).fuel_kg.is_finite());
    }
}
