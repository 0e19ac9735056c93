//! The stochastic solver against a naive value iteration written out here, and its errors.

use dp_solver::stochastic::{
    Algorithm, Evaluation, MarkovChain, NO_INPUT, OutsideBox, StochasticError, StochasticProblem,
};
use dp_solver::{DpError, Grid, InputRef, PointModel};

/// A small pseudo-random problem: exogenous state z in 0..NZ, one controlled state x on a grid
/// of [0, 1], inputs u in a grid of [-1, 1]. x' = x + 0.13 u + drift(z) (off-grid), cost from a
/// fixed pseudo-random table plus a quadratic in x; some pairs infeasible.
struct Toy {
    nz: usize,
    costs: Vec<f64>,
}

const NU: usize = 5;
const NX_POINTS: usize = 9;

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

impl Toy {
    fn new(nz: usize) -> Self {
        let mut seed = 7;
        let costs = (0..nz * NU).map(|_| lcg(&mut seed)).collect();
        Self { nz, costs }
    }
    fn drift(z: usize) -> f64 {
        0.07 * (z as f64 - 1.3)
    }
    fn step(&self, z: usize, u_index: usize, u: f64, x: f64) -> (f64, f64) {
        let next = x + 0.13 * u + Self::drift(z);
        let infeasible = (z == 2 && u_index == 0) || (x > 0.8 && u > 0.5);
        let cost = if !infeasible {
            self.costs[z * NU + u_index] + 2.0 * (x - 0.4).powi(2) + 0.3 * u * u
        } else {
            f64::INFINITY
        };
        (next, cost)
    }
    fn chain(&self) -> MarkovChain {
        let mut seed = 99;
        let rows = (0..self.nz)
            .map(|_| {
                let w: Vec<f64> = (0..self.nz).map(|_| lcg(&mut seed) + 0.05).collect();
                let sum: f64 = w.iter().sum();
                w.iter().enumerate().map(|(j, &p)| (j, p / sum)).collect()
            })
            .collect();
        MarkovChain::from_rows(rows).unwrap()
    }
}

impl PointModel<1, 1> for Toy {
    fn point(&self, z: usize, x: [f64; 1], u: InputRef<'_, 1>) -> ([f64; 1], f64) {
        let (next, cost) = self.step(z, u.index[0], u.value[0], x[0]);
        ([next], cost)
    }
}

/// The same problem with a second, inert state (x1' = x1, no effect on cost).
struct Toy2(Toy);

impl PointModel<2, 1> for Toy2 {
    fn point(&self, z: usize, x: [f64; 2], u: InputRef<'_, 1>) -> ([f64; 2], f64) {
        let (next, cost) = self.0.step(z, u.index[0], u.value[0], x[0]);
        ([next, x[1]], cost)
    }
}

/// Value iteration written out plainly: linear interpolation on the grid, clamping or
/// excluding next states outside [0, 1], many more sweeps than needed.
fn reference(toy: &Toy, chain: &MarkovChain, gamma: f64, clamp: bool) -> (Vec<f64>, Vec<u32>) {
    let xs: Vec<f64> = (0..NX_POINTS)
        .map(|i| i as f64 / (NX_POINTS - 1) as f64)
        .collect();
    let us: Vec<f64> = (0..NU)
        .map(|i| -1.0 + 2.0 * i as f64 / (NU - 1) as f64)
        .collect();
    let n = toy.nz * NX_POINTS;
    let mut j = vec![0.0; n];
    let mut policy = vec![NO_INPUT; n];
    let interp = |v: &[f64], y: f64| {
        let t = (y * (NX_POINTS - 1) as f64).clamp(0.0, (NX_POINTS - 1) as f64);
        let i = (t.floor() as usize).min(NX_POINTS - 2);
        let w = t - i as f64;
        v[i] * (1.0 - w) + v[i + 1] * w
    };
    for _ in 0..4000 {
        let mut new = vec![0.0; n];
        for z in 0..toy.nz {
            let (next, prob) = chain.row(z);
            let mut w = vec![0.0; NX_POINTS];
            for (&zn, &p) in next.iter().zip(prob) {
                for x in 0..NX_POINTS {
                    w[x] += p * j[zn as usize * NX_POINTS + x];
                }
            }
            for (x, &xv) in xs.iter().enumerate() {
                let mut best = f64::INFINITY;
                let mut arg = NO_INPUT;
                for (ui, &u) in us.iter().enumerate() {
                    let (y, c) = toy.step(z, ui, u, xv);
                    if !c.is_finite() || (!clamp && !(-1e-12..=1.0 + 1e-12).contains(&y)) {
                        continue;
                    }
                    let q = c + gamma * interp(&w, y);
                    if q < best {
                        best = q;
                        arg = ui as u32;
                    }
                }
                new[z * NX_POINTS + x] = best;
                policy[z * NX_POINTS + x] = arg;
            }
        }
        j = new;
    }
    (j, policy)
}

fn problem(toy: &Toy, gamma: f64, outside: OutsideBox) -> StochasticProblem<1, 1> {
    StochasticProblem::<1, 1>::builder()
        .state_grids([Grid::new(0.0, 1.0, NX_POINTS).unwrap()])
        .input_grids([Grid::new(-1.0, 1.0, NU).unwrap()])
        .chain(toy.chain())
        .discount(gamma)
        .tolerance(1e-9)
        .outside(outside)
        .build()
        .unwrap()
}

#[test]
fn every_algorithm_reaches_the_reference_solution() {
    let toy = Toy::new(4);
    for (outside, clamp) in [(OutsideBox::Clamp, true), (OutsideBox::Infeasible, false)] {
        for gamma in [0.5, 0.9, 0.98] {
            let p = problem(&toy, gamma, outside);
            let (j_ref, pol_ref) = reference(&toy, p.chain(), gamma, clamp);
            let table = p.tabulate(&toy).unwrap();
            assert_eq!(table.states_without_input(), 0);
            for algorithm in [
                Algorithm::ValueIteration,
                Algorithm::PolicyIteration(Evaluation::Krylov),
                Algorithm::PolicyIteration(Evaluation::AggregatedKrylov),
                Algorithm::PolicyIteration(Evaluation::Iterate),
                Algorithm::PolicyIteration(Evaluation::Sweeps(5)),
                Algorithm::InexactPolicyIteration {
                    evaluation: Evaluation::AggregatedKrylov,
                    forcing: 0.1,
                },
                Algorithm::InexactPolicyIteration {
                    evaluation: Evaluation::Krylov,
                    forcing: 0.3,
                },
                Algorithm::InexactPolicyIteration {
                    evaluation: Evaluation::Iterate,
                    forcing: 0.1,
                },
            ] {
                let sol = table.solve(algorithm);
                let s = &sol.stats;
                assert!(s.converged, "{outside:?} {gamma} {}", s.algorithm);
                assert!(
                    s.residual < 1e-8,
                    "{}: residual {}",
                    s.algorithm,
                    s.residual
                );
                for (k, (&a, &b)) in sol.value.iter().zip(&j_ref).enumerate() {
                    assert!(
                        (a - b).abs() < 1e-7 * (1.0 + b.abs()),
                        "{outside:?} gamma {gamma} {}: state {k}: {a} vs {b}",
                        s.algorithm
                    );
                }
                assert_eq!(sol.policy, pol_ref, "{outside:?} {gamma} {}", s.algorithm);
                assert_eq!(s.outer_iterations, s.history.len());
            }
        }
    }
}

#[test]
fn policy_iteration_needs_far_fewer_improvements_than_value_iteration_has_sweeps() {
    let toy = Toy::new(4);
    let p = problem(&toy, 0.98, OutsideBox::Clamp);
    let table = p.tabulate(&toy).unwrap();
    let vi = table.solve(Algorithm::ValueIteration);
    let pi = table.solve(Algorithm::PolicyIteration(Evaluation::Krylov));
    assert!(
        vi.stats.outer_iterations > 50,
        "{}",
        vi.stats.outer_iterations
    );
    assert!(
        pi.stats.outer_iterations <= 10,
        "{}",
        pi.stats.outer_iterations
    );
    // The error bound of value iteration shrinks monotonically after the first sweeps.
    let bounds: Vec<f64> = vi.stats.history.iter().map(|r| r.error_bound).collect();
    assert!(bounds.last().unwrap() <= &1e-9);
    assert!(bounds[5] > bounds[bounds.len() - 1]);
}

#[test]
fn inexact_aggregated_policy_iteration_spends_fewer_operator_applications() {
    let toy = Toy::new(6);
    for gamma in [0.98, 0.995] {
        let p = problem(&toy, gamma, OutsideBox::Clamp);
        let table = p.tabulate(&toy).unwrap();
        let exact = table.solve(Algorithm::PolicyIteration(Evaluation::Krylov));
        let preconditioned = table.solve(Algorithm::PolicyIteration(Evaluation::AggregatedKrylov));
        let inexact = table.solve(Algorithm::InexactPolicyIteration {
            evaluation: Evaluation::AggregatedKrylov,
            forcing: 0.1,
        });
        for sol in [&exact, &preconditioned, &inexact] {
            assert!(sol.stats.converged, "{gamma} {}", sol.stats.algorithm);
            assert_eq!(sol.policy, exact.policy, "{gamma} {}", sol.stats.algorithm);
        }
        let sweeps =
            |s: &dp_solver::stochastic::StochasticSolution<1, 1>| s.stats.evaluation_sweeps;
        // Measured: 111 / 83 / 47 at 0.98, 119 / 87 / 51 at 0.995.
        let counts = [sweeps(&exact), sweeps(&preconditioned), sweeps(&inexact)];
        assert!(counts[1] < counts[0], "gamma {gamma}: {counts:?}");
        assert!(counts[2] < counts[1], "gamma {gamma}: {counts:?}");
    }
}

#[test]
fn an_inert_second_state_changes_nothing() {
    let toy = Toy::new(3);
    let one = problem(&toy, 0.9, OutsideBox::Clamp)
        .solve(&toy, Algorithm::PolicyIteration(Evaluation::Krylov))
        .unwrap();
    let two_problem = StochasticProblem::<2, 1>::builder()
        .state_grids([
            Grid::new(0.0, 1.0, NX_POINTS).unwrap(),
            Grid::new(-2.0, 2.0, 4).unwrap(),
        ])
        .input_grids([Grid::new(-1.0, 1.0, NU).unwrap()])
        .chain(toy.chain())
        .discount(0.9)
        .tolerance(1e-9)
        .outside(OutsideBox::Clamp)
        .build()
        .unwrap();
    let two = two_problem
        .solve(&Toy2(Toy::new(3)), Algorithm::ValueIteration)
        .unwrap();
    let n1 = NX_POINTS;
    let n2 = NX_POINTS * 4;
    for z in 0..3 {
        for x1 in 0..4 {
            for x0 in 0..NX_POINTS {
                let a = one.value[z * n1 + x0];
                let b = two.value[z * n2 + x1 * NX_POINTS + x0];
                assert!((a - b).abs() < 1e-7, "z {z} x {x0},{x1}: {a} vs {b}");
                assert_eq!(
                    one.policy[z * n1 + x0],
                    two.policy[z * n2 + x1 * NX_POINTS + x0]
                );
            }
        }
    }
    assert!((two.value_at(1, &[0.5, 0.3]) - one.value_at(1, &[0.5])).abs() < 1e-7);
}

/// Constant cost c: J = c / (1 - gamma) everywhere, whatever the chain.
struct Constant(f64);
impl PointModel<1, 1> for Constant {
    fn point(&self, z: usize, x: [f64; 1], _u: InputRef<'_, 1>) -> ([f64; 1], f64) {
        // exogenous state 1 has no feasible input at x > 0.5
        let cost = if z == 1 && x[0] > 0.5 {
            f64::INFINITY
        } else {
            self.0
        };
        (x, cost)
    }
}

#[test]
fn constant_cost_and_states_without_input() {
    let chain = MarkovChain::from_rows(vec![vec![(0, 1.0)], vec![(1, 1.0)]]).unwrap();
    let p = StochasticProblem::<1, 1>::builder()
        .state_grids([Grid::new(0.0, 1.0, 5).unwrap()])
        .input_grids([Grid::new(0.0, 1.0, 2).unwrap()])
        .chain(chain)
        .discount(0.95)
        .tolerance(1e-10)
        .build()
        .unwrap();
    for algorithm in [
        Algorithm::ValueIteration,
        Algorithm::PolicyIteration(Evaluation::Krylov),
        Algorithm::PolicyIteration(Evaluation::AggregatedKrylov),
    ] {
        let sol = p.solve(&Constant(2.0), algorithm).unwrap();
        assert_eq!(sol.stats.states_without_input, 2);
        for x in 0..5 {
            assert!((sol.value[x] - 40.0).abs() < 1e-8, "{}", sol.value[x]);
            let v = sol.value[5 + x];
            if x <= 2 {
                assert!((v - 40.0).abs() < 1e-8, "{v}");
                assert_ne!(sol.policy[5 + x], NO_INPUT);
            } else {
                assert!((v - p.options().no_input_cost).abs() < 1e-3, "{v}");
                assert_eq!(sol.policy[5 + x], NO_INPUT);
                assert!(sol.policy_values[5 + x][0].is_nan());
            }
        }
    }
}

#[test]
fn markov_chain_rows_are_validated() {
    let e = |rows: Vec<Vec<(usize, f64)>>| MarkovChain::from_rows(rows).unwrap_err().to_string();
    assert!(e(vec![vec![(0, 0.6)]]).contains("sum to 0.6"));
    assert!(e(vec![vec![(1, 1.0)]]).contains("next state 1"));
    assert!(e(vec![vec![(0, -0.5), (0, 1.5)]]).contains("non-negative"));
    assert!(e(vec![vec![(0, f64::NAN)]]).contains("finite"));
    assert!(e(vec![]).contains("at least one state"));
    // repeated entries are merged, zeros dropped
    let c =
        MarkovChain::from_rows(vec![vec![(1, 0.25), (0, 0.0), (1, 0.75)], vec![(0, 1.0)]]).unwrap();
    assert_eq!(c.row(0), (&[1u32][..], &[1.0][..]));
    assert_eq!(c.nonzeros(), 2);
}

#[test]
fn options_and_nan_are_errors() {
    let toy = Toy::new(2);
    let base = || {
        StochasticProblem::<1, 1>::builder()
            .state_grids([Grid::new(0.0, 1.0, 3).unwrap()])
            .input_grids([Grid::new(0.0, 1.0, 2).unwrap()])
            .chain(toy.chain())
    };
    for gamma in [0.0, 1.0, -0.1, f64::NAN] {
        let e = base().discount(gamma).build().unwrap_err();
        assert!(e.to_string().contains("discount"), "{e}");
    }
    assert!(base().tolerance(0.0).build().is_err());
    let e = StochasticProblem::<1, 1>::builder()
        .input_grids([Grid::new(0.0, 1.0, 2).unwrap()])
        .chain(toy.chain())
        .build()
        .unwrap_err();
    assert_eq!(e, StochasticError::Dp(DpError::Missing("state_grids")));

    struct Nan;
    impl PointModel<1, 1> for Nan {
        fn point(&self, z: usize, _x: [f64; 1], _u: InputRef<'_, 1>) -> ([f64; 1], f64) {
            ([if z == 1 { f64::NAN } else { 0.5 }], 1.0)
        }
    }
    let e = base().build().unwrap().tabulate(&Nan).err().unwrap();
    assert!(
        matches!(
            e,
            StochasticError::Dp(DpError::ModelNaN {
                stage: 1,
                quantity: "next state",
                ..
            })
        ),
        "{e}"
    );
}
