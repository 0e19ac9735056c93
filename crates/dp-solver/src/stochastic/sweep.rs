//! The sweeps over all states: the Bellman operator `T` (value iteration's step and every
//! algorithm's greedy policy and stopping test) and the policy operator `T_pi` (policy
//! evaluation), one exogenous state at a time through the expectation `W_z`, with the
//! MacQueen-Porteus bounds of their statistics.

use rayon::prelude::*;

use crate::interp::{Location, cell_value};
use crate::problem::Kernel;
use crate::simd::{self, Isa, Task};

use super::solution::NO_INPUT;
use super::tabulate::Tabulated;

/// What one exogenous state's sweep computes.
enum SweepKind<'t, 's, const NX: usize> {
    /// A Bellman sweep ([`Tabulated::bellman`]): the greedy choices, kept unless another is
    /// better by more than `keep_margin`.
    Bellman {
        choice_z: &'s mut [u32],
        keep_margin: f64,
    },
    /// An application of `policy` ([`Tabulated::apply_policy`]), the stage cost weighted by `c`.
    Policy { policy: &'t Policy<'t, NX>, c: f64 },
}

/// One exogenous state's sweep as a [`Task`] (compiled for the fast kernel's ISA).
struct Sweep<'t, 'a, 's, const NX: usize, const NU: usize> {
    table: &'t Tabulated<'a, NX, NU>,
    z: usize,
    j: &'t [f64],
    out_z: &'s mut [f64],
    kind: SweepKind<'t, 's, NX>,
    scratch: &'s mut Scratch,
}

impl<const NX: usize, const NU: usize> Task for Sweep<'_, '_, '_, NX, NU> {
    type Output = SweepStats;
    #[inline(always)]
    fn run(self) -> SweepStats {
        let Self {
            table,
            z,
            j,
            out_z,
            kind,
            scratch,
        } = self;
        table.expectation(z, j, scratch);
        let at = (z, j, &scratch.cells[..]);
        match kind {
            SweepKind::Bellman {
                choice_z,
                keep_margin,
            } => table.bellman_z(at, out_z, choice_z, keep_margin),
            SweepKind::Policy { policy, c } => table.apply_policy_z(at, out_z, policy, c),
        }
    }
}

/// A policy with the stage cost and next-state location of its entry gathered per state: an
/// evaluation applies the policy tens of times, and reading the table's entries in state order
/// instead of at the chosen entries (several cache lines apart) is much of a sweep's time.
pub(super) struct Policy<'c, const NX: usize> {
    /// The chosen entry per state, [`NO_INPUT`] for none.
    pub(super) choice: &'c [u32],
    /// Its stage cost (0 where none).
    pub(super) cost: Vec<f64>,
    /// Its next-state location (cell 0 where none).
    pub(super) location: Vec<Location<NX>>,
}

/// Scratch of one worker: the expectation `W_z` per grid state and its cell layout.
pub(super) struct Scratch {
    w: Vec<f64>,
    cells: Vec<f64>,
}

/// Result of one parallel sweep over the states.
#[derive(Debug, Clone, Copy)]
pub(super) struct SweepStats {
    pub(super) min: f64,
    pub(super) max: f64,
    pub(super) sup: f64,
    pub(super) changed: usize,
}

impl SweepStats {
    pub(super) const EMPTY: Self = Self {
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
        sup: 0.0,
        changed: 0,
    };
    pub(super) fn add(&mut self, d: f64) {
        self.min = self.min.min(d);
        self.max = self.max.max(d);
        self.sup = self.sup.max(d.abs());
    }
    pub(super) fn merge(a: Self, b: Self) -> Self {
        Self {
            min: a.min.min(b.min),
            max: a.max.max(b.max),
            sup: a.sup.max(b.sup),
            changed: a.changed + b.changed,
        }
    }
    pub(super) fn span(&self) -> f64 {
        if self.max >= self.min {
            self.max - self.min
        } else {
            0.0
        }
    }
}

impl<const NX: usize, const NU: usize> Tabulated<'_, NX, NU> {
    /// `W_z` of `j` for exogenous state `z` in `scratch.w`, and its cell layout.
    #[inline(always)]
    fn expectation(&self, z: usize, j: &[f64], scratch: &mut Scratch) {
        let n = self.nx();
        let w = &mut scratch.w;
        w.fill(0.0);
        let (next, prob) = self.problem.chain.row(z);
        for (&zn, &p) in next.iter().zip(prob) {
            let src = &j[zn as usize * n..(zn as usize + 1) * n];
            for (wi, &ji) in w.iter_mut().zip(src) {
                *wi += p * ji;
            }
        }
        self.geometry.fill(w, &mut scratch.cells);
    }

    fn scratch(&self) -> Scratch {
        Scratch {
            w: vec![0.0; self.nx()],
            cells: Vec::with_capacity(self.geometry.field_len()),
        }
    }

    /// The sweep `kind` of exogenous state `z` with the table's kernel.
    fn sweep<'t, 's>(
        &'t self,
        z: usize,
        j: &'t [f64],
        out_z: &'s mut [f64],
        kind: SweepKind<'t, 's, NX>,
        scratch: &'s mut Scratch,
    ) -> SweepStats {
        let sweep = Sweep {
            table: self,
            z,
            j,
            out_z,
            kind,
            scratch,
        };
        match self.isa() {
            Some(isa) => simd::run(isa, sweep),
            None => sweep.run(),
        }
    }

    /// One Bellman sweep: `out = T j`, `choice` the greedy entry per state (an entry keeps its
    /// current choice unless another is better by more than `keep_margin`). Returns the
    /// statistics of `out - j` and the number of changed choices.
    pub(super) fn bellman(
        &self,
        j: &[f64],
        out: &mut [f64],
        choice: &mut [u32],
        keep_margin: f64,
    ) -> SweepStats {
        let n = self.nx();
        out.par_chunks_mut(n)
            .zip(choice.par_chunks_mut(n))
            .enumerate()
            .map_init(
                || self.scratch(),
                |scratch, (z, (out_z, choice_z))| {
                    let kind = SweepKind::Bellman {
                        choice_z,
                        keep_margin,
                    };
                    self.sweep(z, j, out_z, kind, scratch)
                },
            )
            .reduce(|| SweepStats::EMPTY, SweepStats::merge)
    }

    /// `out = c * g_pi + gamma P_pi j` for the policy `choice` (`c` 1 or 0); a state without an
    /// input is absorbing with stage cost `(1 - gamma) no_input_cost`. Returns the statistics of
    /// `out - j`.
    pub(super) fn apply_policy(
        &self,
        j: &[f64],
        out: &mut [f64],
        policy: &Policy<NX>,
        c: f64,
    ) -> SweepStats {
        let n = self.nx();
        out.par_chunks_mut(n)
            .enumerate()
            .map_init(
                || self.scratch(),
                |scratch, (z, out_z)| {
                    self.sweep(z, j, out_z, SweepKind::Policy { policy, c }, scratch)
                },
            )
            .reduce(|| SweepStats::EMPTY, SweepStats::merge)
    }

    /// What every sweep of one exogenous state uses: the states per exogenous state, the
    /// discount and the value of a state without an input.
    #[inline(always)]
    fn sweep_constants(&self) -> (usize, f64, f64) {
        let options = &self.problem.options;
        (self.nx(), options.discount, options.no_input_cost)
    }

    /// The Bellman sweep of exogenous state `z` (see [`Tabulated::bellman`]), with `cells` the
    /// expectation of `j` ([`Tabulated::expectation`]).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn bellman_z(
        &self,
        (z, j, cells): (usize, &[f64], &[f64]),
        out_z: &mut [f64],
        choice_z: &mut [u32],
        keep_margin: f64,
    ) -> SweepStats {
        let (n, gamma, no_input) = self.sweep_constants();
        let mut st = SweepStats::EMPTY;
        for x in 0..n {
            let s = z * n + x;
            let (a, b) = (self.start[s], self.start[s + 1]);
            let mut best = f64::INFINITY;
            let mut arg = NO_INPUT;
            for e in a..b {
                let q = self.cost[e] + gamma * cell_value(cells, &self.location[e]);
                if q < best {
                    best = q;
                    arg = e as u32;
                }
            }
            let old = choice_z[x];
            if old != NO_INPUT && arg != NO_INPUT && old != arg {
                let e = old as usize;
                let q_old = self.cost[e] + gamma * cell_value(cells, &self.location[e]);
                if q_old <= best + keep_margin {
                    best = q_old;
                    arg = old;
                }
            }
            if arg != old {
                st.changed += 1;
            }
            choice_z[x] = arg;
            // A state without an input is absorbing at the cost that makes its
            // value `no_input`, so every row of the operator stays stochastic.
            let v = if arg == NO_INPUT {
                (1.0 - gamma) * no_input + gamma * j[s]
            } else {
                best
            };
            st.add(v - j[s]);
            out_z[x] = v;
        }
        st
    }

    /// The policy sweep of exogenous state `z` (see [`Tabulated::apply_policy`]), with `cells`
    /// the expectation of `j`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn apply_policy_z(
        &self,
        (z, j, cells): (usize, &[f64], &[f64]),
        out_z: &mut [f64],
        policy: &Policy<NX>,
        c: f64,
    ) -> SweepStats {
        let (n, gamma, no_input) = self.sweep_constants();
        let mut st = SweepStats::EMPTY;
        for (x, slot) in out_z.iter_mut().enumerate() {
            let s = z * n + x;
            let v = match policy.choice[s] {
                NO_INPUT => c * (1.0 - gamma) * no_input + gamma * j[s],
                _ => c * policy.cost[s] + gamma * cell_value(cells, &policy.location[s]),
            };
            st.add(v - j[s]);
            *slot = v;
        }
        st
    }

    /// The fast kernel's instruction set, `None` for the reference kernel.
    fn isa(&self) -> Option<Isa> {
        (self.problem.options.kernel == Kernel::Fast).then(Isa::detect)
    }

    /// Error bound of the MacQueen-Porteus correction for a sweep's statistics.
    pub(super) fn bound(&self, st: &SweepStats) -> f64 {
        let g = self.problem.options.discount;
        g / (1.0 - g) * 0.5 * st.span()
    }

    /// The midpoint correction `gamma/(1-gamma) (min + max)/2`.
    pub(super) fn shift(&self, st: &SweepStats) -> f64 {
        let g = self.problem.options.discount;
        if st.max >= st.min {
            g / (1.0 - g) * 0.5 * (st.min + st.max)
        } else {
            0.0
        }
    }
}
