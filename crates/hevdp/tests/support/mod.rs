//! What the tests of the thesis problems share.

use dp_solver::Kernel;
use hev_physics::Vehicle;
use hev_physics::cycle::Cycle;
use hev_physics::simplified::Exogenous;
use hevdp::problems::{self, GridSizes, SolveConfig};
use hevdp::thesis::ProblemKind;

/// The first `seconds` of the built-in cycle `name`.
pub fn cycle_start(name: &str, seconds: usize) -> Cycle {
    let c = Cycle::builtin(name).unwrap();
    Cycle {
        name: format!("{name}-{seconds}s"),
        time_s: c.time_s[..=seconds].to_vec(),
        speed_mps: c.speed_mps[..=seconds].to_vec(),
        mu: None,
    }
}

/// The tests' grids: the thesis's state grids, coarser inputs (TSR 11 x TSF 6).
pub const TEST_GRID: GridSizes = GridSizes {
    soc: 61,
    rrsr: 41,
    tsr: 11,
    tsf: 6,
};

/// `problem` on the exogenous data `exo` of the cycle `cycle_name`: the default slip weight,
/// start, boundary method and kernel, on [`TEST_GRID`], without a progress bar.
pub fn solve_config(
    problem: ProblemKind,
    vehicle: &Vehicle,
    cycle_name: &str,
    exo: Vec<Exogenous>,
) -> SolveConfig {
    SolveConfig {
        problem,
        vehicle: vehicle.clone(),
        cycle_name: cycle_name.to_owned(),
        exo,
        slip_weight_g: problems::DEFAULT_SLIP_WEIGHT_G,
        soc_start: problems::SOC_START,
        grid: TEST_GRID,
        boundary: None,
        progress: false,
        kernel: Kernel::default(),
    }
}
