//! A Markov model of the driver (thesis 5.2.2): the transition probabilities of the wheel power
//! demand one step ahead, `P(d_{k+1} | d_k, v_k)`, estimated from training cycles sampled at
//! 1 Hz, on a grid of demands and a grid of speeds.
//!
//! **Counting.** A training transition `(v_k, d_k) -> d_{k+1}` is spread over the grid by the
//! same linear weights the solver interpolates with: the speed between its two neighbouring
//! speed points, the demand between its two demand points, and the next demand between its two
//! points (values outside a grid count at its nearest end). So a transition adds up to eight
//! fractional counts, and a grid point collects the transitions of the two cells around it.
//!
//! **Unseen and sparse states.** A (demand, speed) point with few or no counts falls back on a
//! prior: the demand *changes* `d_{k+1} - d_k` observed at that speed point (pooled over every
//! demand, in units of the demand step, again with linear weights), centred on the point's own
//! demand, so that an unseen demand is expected to persist with the spread of changes drivers
//! show at that speed (at the grid's ends the overflow stays in the end point). A speed point
//! whose pooled weight is below `min_speed_weight` uses the changes pooled over all speeds
//! instead. The estimate is additive smoothing towards the prior with `smoothing` pseudo-counts:
//!
//! `P(j | i, l) = (c_lij + alpha q_lij) / (sum_j c_lij + alpha)`,
//!
//! which is the prior where a point has no counts and tends to the counts where it has many.
//! Every row sums to 1 by construction.
//!
//! The speed transition is not estimated: it follows from the demand through the road load (see
//! `crate::sdp`), so the chain cannot contradict the vehicle's equation of motion.

use dp_solver::Grid;
use serde::{Deserialize, Serialize};

/// One training transition: speed and demand of a step and the demand of the next step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// Interval-mean speed of step k, m/s.
    pub speed_m_per_s: f64,
    /// Wheel power demand of step k, W.
    pub demand_w: f64,
    /// Wheel power demand of step k + 1, W.
    pub next_demand_w: f64,
}

/// Options of the estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MarkovOptions {
    /// Pseudo-counts of the prior in every row (alpha).
    pub smoothing: f64,
    /// Pooled weight below which a speed point borrows the demand changes of all speeds.
    pub min_speed_weight: f64,
}

impl Default for MarkovOptions {
    fn default() -> Self {
        Self {
            smoothing: 1.0,
            min_speed_weight: 20.0,
        }
    }
}

/// The estimated driver model.
#[derive(Debug, Clone, PartialEq)]
pub struct DriverModel {
    /// Demand grid, W.
    pub demand: Grid,
    /// Speed grid, m/s.
    pub speed: Grid,
    /// Options used.
    pub options: MarkovOptions,
    /// `prob[(l * nd + i) * nd + j] = P(d_j | d_i, v_l)`.
    pub prob: Vec<f64>,
    /// Fractional count of transitions per (speed, demand) point, `weight[l * nd + i]`.
    pub weight: Vec<f64>,
    /// Per speed point: whether its prior is its own demand changes (true) or all speeds' (false).
    pub own_prior: Vec<bool>,
    /// Number of training transitions.
    pub transitions: usize,
}

/// The two grid neighbours of `x` and the weight of the upper one (`x` clamped into the grid).
#[inline]
pub fn neighbours(grid: &Grid, x: f64) -> (usize, usize, f64) {
    let last = (grid.len() - 1) as f64;
    let t = ((x - grid.lo()) / grid.step()).clamp(0.0, last);
    let i = (t.floor() as usize).min(grid.len() - 2);
    (i, i + 1, t - i as f64)
}

impl DriverModel {
    /// Estimates the model from training transitions.
    pub fn estimate(
        transitions: &[Transition],
        demand: Grid,
        speed: Grid,
        options: MarkovOptions,
    ) -> anyhow::Result<Self> {
        anyhow::ensure!(
            options.smoothing.is_finite() && options.smoothing > 0.0,
            "the smoothing must be positive (it is what fills unseen states)"
        );
        anyhow::ensure!(
            options.min_speed_weight.is_finite() && options.min_speed_weight >= 0.0,
            "min_speed_weight must be finite and >= 0"
        );
        anyhow::ensure!(!transitions.is_empty(), "no training transitions");
        for t in transitions {
            anyhow::ensure!(
                t.speed_m_per_s.is_finite()
                    && t.demand_w.is_finite()
                    && t.next_demand_w.is_finite(),
                "a training transition is not finite: {t:?}"
            );
        }
        let nd = demand.len();
        let ns = speed.len();
        let step = demand.step();
        let mut counts = vec![0.0; ns * nd * nd];
        let mut weight = vec![0.0; ns * nd];
        // Demand changes per speed point, offsets -(nd-1)..=(nd-1) at index offset + nd - 1.
        let width = 2 * nd - 1;
        let mut changes = vec![0.0; ns * width];
        for t in transitions {
            let (la, lb, wl) = neighbours(&speed, t.speed_m_per_s);
            let (ia, ib, wi) = neighbours(&demand, t.demand_w);
            let (ja, jb, wj) = neighbours(&demand, t.next_demand_w);
            for (l, pl) in [(la, 1.0 - wl), (lb, wl)] {
                for (i, pi) in [(ia, 1.0 - wi), (ib, wi)] {
                    let w = pl * pi;
                    weight[l * nd + i] += w;
                    let row = &mut counts[(l * nd + i) * nd..][..nd];
                    row[ja] += w * (1.0 - wj);
                    row[jb] += w * wj;
                }
                // The change in demand steps, spread over the two integer offsets around it.
                let delta = ((t.next_demand_w - t.demand_w) / step)
                    .clamp(-((nd - 1) as f64), (nd - 1) as f64);
                let k = delta.floor();
                let wk = delta - k;
                let ka = (k as i64 + nd as i64 - 1) as usize;
                let kb = (ka + 1).min(width - 1);
                changes[l * width + ka] += pl * (1.0 - wk);
                changes[l * width + kb] += pl * wk;
            }
        }
        let pooled: Vec<f64> = (0..width)
            .map(|k| (0..ns).map(|l| changes[l * width + k]).sum())
            .collect();
        let own_prior: Vec<bool> = (0..ns)
            .map(|l| {
                changes[l * width..(l + 1) * width].iter().sum::<f64>() >= options.min_speed_weight
            })
            .collect();
        let mut prob = vec![0.0; ns * nd * nd];
        let mut prior = vec![0.0; nd];
        for l in 0..ns {
            let kernel = if own_prior[l] {
                &changes[l * width..(l + 1) * width]
            } else {
                &pooled[..]
            };
            let kernel_sum: f64 = kernel.iter().sum();
            for i in 0..nd {
                prior.fill(0.0);
                if kernel_sum > 0.0 {
                    for (k, &c) in kernel.iter().enumerate() {
                        if c > 0.0 {
                            let j = (i as i64 + k as i64 - (nd as i64 - 1)).clamp(0, nd as i64 - 1);
                            prior[j as usize] += c / kernel_sum;
                        }
                    }
                } else {
                    prior[i] = 1.0;
                }
                let c = &counts[(l * nd + i) * nd..][..nd];
                let total: f64 = c.iter().sum();
                let a = options.smoothing;
                let row = &mut prob[(l * nd + i) * nd..][..nd];
                for j in 0..nd {
                    row[j] = (c[j] + a * prior[j]) / (total + a);
                }
                // Exact normalisation against rounding.
                let s: f64 = row.iter().sum();
                row.iter_mut().for_each(|p| *p /= s);
            }
        }
        Ok(Self {
            demand,
            speed,
            options,
            prob,
            weight,
            own_prior,
            transitions: transitions.len(),
        })
    }

    /// `P(d_j | d_i, v_l)` for every `j`.
    pub fn row(&self, speed_index: usize, demand_index: usize) -> &[f64] {
        let nd = self.demand.len();
        &self.prob[(speed_index * nd + demand_index) * nd..][..nd]
    }

    /// Share of (demand, speed) points whose fractional count is at least `min`.
    pub fn coverage(&self, min: f64) -> f64 {
        self.weight.iter().filter(|&&w| w >= min).count() as f64 / self.weight.len() as f64
    }

    /// Expected next demand of point (l, i), W.
    pub fn expected_next_demand_w(&self, speed_index: usize, demand_index: usize) -> f64 {
        self.row(speed_index, demand_index)
            .iter()
            .enumerate()
            .map(|(j, p)| p * self.demand.value(j))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grids() -> (Grid, Grid) {
        (
            Grid::new(-10_000.0, 10_000.0, 9).unwrap(),
            Grid::new(0.0, 20.0, 5).unwrap(),
        )
    }

    #[test]
    fn rows_sum_to_one_and_probabilities_are_valid() {
        let (d, v) = grids();
        let mut seed = 3u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let t: Vec<Transition> = (0..500)
            .map(|_| Transition {
                speed_m_per_s: 25.0 * rnd() - 2.0,
                demand_w: 30_000.0 * rnd() - 15_000.0,
                next_demand_w: 30_000.0 * rnd() - 15_000.0,
            })
            .collect();
        let m = DriverModel::estimate(&t, d, v, MarkovOptions::default()).unwrap();
        for l in 0..v.len() {
            for i in 0..d.len() {
                let row = m.row(l, i);
                let s: f64 = row.iter().sum();
                assert!((s - 1.0).abs() < 1e-12, "row ({l}, {i}) sums to {s}");
                assert!(row.iter().all(|p| p.is_finite() && *p >= 0.0));
            }
        }
        let total: f64 = m.weight.iter().sum();
        assert!(
            (total - 500.0).abs() < 1e-9,
            "every transition counts once: {total}"
        );
    }

    #[test]
    fn counts_dominate_where_seen_and_the_prior_fills_unseen_states() {
        let (d, v) = grids();
        // At 10 m/s, a demand of 5 kW always goes to 0 kW; nothing is seen at 20 m/s.
        let t = vec![
            Transition {
                speed_m_per_s: 10.0,
                demand_w: 5_000.0,
                next_demand_w: 0.0,
            };
            400
        ];
        let opts = MarkovOptions {
            smoothing: 1.0,
            min_speed_weight: 20.0,
        };
        let m = DriverModel::estimate(&t, d, v, opts).unwrap();
        let (i5, i0) = (6, 4); // 5 kW and 0 kW on the 2.5 kW grid
        assert!(m.row(2, i5)[i0] > 0.99, "{:?}", m.row(2, i5));
        // An unseen demand at the same speed: the observed change (-2 steps) shifted to it.
        assert!((m.row(2, 8)[6] - 1.0).abs() < 1e-12, "{:?}", m.row(2, 8));
        // The bottom end keeps the overflow.
        assert!((m.row(2, 1)[0] - 1.0).abs() < 1e-12);
        // An unseen speed borrows the pooled changes: the same shift.
        assert!(!m.own_prior[4] && m.own_prior[2]);
        assert!((m.row(4, 5)[3] - 1.0).abs() < 1e-12, "{:?}", m.row(4, 5));
        assert!((m.expected_next_demand_w(4, 5) + 2_500.0).abs() < 1e-9);
        assert!(m.coverage(1.0) > 0.0 && m.coverage(1.0) < 0.1);
    }

    #[test]
    fn soft_counts_split_between_neighbours() {
        let (d, v) = grids();
        let t = vec![Transition {
            speed_m_per_s: 2.5, // halfway between 0 and 5 m/s
            demand_w: 1_250.0,  // halfway between 0 and 2.5 kW
            next_demand_w: 1_250.0,
        }];
        let m = DriverModel::estimate(&t, d, v, MarkovOptions::default()).unwrap();
        for (l, i) in [(0, 4), (0, 5), (1, 4), (1, 5)] {
            assert!((m.weight[l * 9 + i] - 0.25).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_options_and_data_are_errors() {
        let (d, v) = grids();
        let t = [Transition {
            speed_m_per_s: 1.0,
            demand_w: f64::NAN,
            next_demand_w: 0.0,
        }];
        assert!(DriverModel::estimate(&t, d, v, MarkovOptions::default()).is_err());
        assert!(DriverModel::estimate(&[], d, v, MarkovOptions::default()).is_err());
        let opts = MarkovOptions {
            smoothing: 0.0,
            ..Default::default()
        };
        let ok = [Transition {
            speed_m_per_s: 1.0,
            demand_w: 0.0,
            next_demand_w: 0.0,
        }];
        assert!(DriverModel::estimate(&ok, d, v, opts).is_err());
    }
}
