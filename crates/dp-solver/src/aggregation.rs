//! A two-level preconditioner for the policy evaluation of [`crate::stochastic`]: the coarse
//! space is the functions of the grid state alone, constant over the exogenous states.
//!
//! The slow modes of `I - gamma P_pi` are the constant (eigenvalue `1 - gamma`) and the slowly
//! drifting grid state (the SOC moves a fraction of a grid step per stage), while the exogenous
//! chain (the driver's demand) mixes within a few stages. Aggregating the operator over the
//! exogenous states with the chain's stationary weights `mu`,
//!
//! `P_c[x, x'] = sum_z mu_z P_pi,z[x, x']` (the rows of the policy's interpolation, per `z`),
//!
//! gives a small dense system `A_c = I - gamma P_c` on the grid (Bertsekas & Castanon, "Adaptive
//! aggregation methods for infinite horizon dynamic programming", IEEE TAC 34(6), 1989). The
//! preconditioner solves it exactly on the coarse space and is the identity elsewhere:
//!
//! `M^-1 y = y + E (A_c^-1 - I) R y`, with `R y (x) = sum_z mu_z y(z, x)` and `E c (z, x) = c(x)`.
//!
//! It maps the constant to `1 / (1 - gamma)` times itself, so the preconditioned operator has the
//! constant as an eigenvector of eigenvalue 1 instead of `1 - gamma`. It only changes the path of
//! the Krylov iteration: convergence is still judged on the true residual.

use nalgebra::{DMatrix, DVectorViewMut, Dyn, LU};

/// Stationary distribution of a lazy Markov chain walk (`mu <- (mu + mu P) / 2`, which has the
/// same stationary distribution as `P` and no periodicity), from the uniform distribution, to
/// a total-variation change below `tolerance` or `max_iterations`. `row(i)` gives row `i`'s next
/// states and probabilities. An approximate distribution only weakens the preconditioner.
pub(crate) fn stationary_distribution<'c>(
    len: usize,
    row: impl Fn(usize) -> (&'c [u32], &'c [f64]),
    tolerance: f64,
    max_iterations: usize,
) -> Vec<f64> {
    let mut mu = vec![1.0 / len as f64; len];
    let mut next = vec![0.0; len];
    for _ in 0..max_iterations {
        next.iter_mut().zip(&mu).for_each(|(n, &m)| *n = 0.5 * m);
        for (i, &m) in mu.iter().enumerate() {
            let (to, p) = row(i);
            for (&j, &pj) in to.iter().zip(p) {
                next[j as usize] += 0.5 * m * pj;
            }
        }
        let change: f64 = next.iter().zip(&mu).map(|(a, b)| (a - b).abs()).sum();
        std::mem::swap(&mut mu, &mut next);
        if change <= tolerance {
            break;
        }
    }
    mu
}

/// The coarse correction of one policy: `M^-1 y = y + E (A_c^-1 - I) R y`.
#[derive(Debug, Clone)]
pub(crate) struct CoarseCorrection<'w> {
    weights: &'w [f64],
    n: usize,
    lu: LU<f64, Dyn, Dyn>,
}

impl<'w> CoarseCorrection<'w> {
    /// From the aggregated transition matrix `p_coarse` (`n x n`, row-major, rows summing to 1)
    /// and the exogenous weights; `None` when `I - gamma P_c` is singular.
    pub fn new(weights: &'w [f64], n: usize, gamma: f64, p_coarse: Vec<f64>) -> Option<Self> {
        let a = DMatrix::from_row_slice(n, n, &p_coarse) * -gamma + DMatrix::identity(n, n);
        let lu = a.lu();
        // An exactly singular or non-finite system cannot precondition; the caller goes without.
        let usable = lu.is_invertible() && lu.u().iter().all(|v| v.is_finite());
        usable.then_some(Self { weights, n, lu })
    }

    /// Length of the scratch that [`Self::apply`] needs.
    pub fn scratch_len(&self) -> usize {
        2 * self.n
    }

    /// `out = M^-1 y`, with `scratch` of [`Self::scratch_len`].
    pub fn apply(&self, y: &[f64], out: &mut [f64], scratch: &mut [f64]) {
        let n = self.n;
        let (coarse, restricted) = scratch.split_at_mut(n);
        coarse.fill(0.0);
        for (y_z, &w) in y.chunks(n).zip(self.weights) {
            coarse.iter_mut().zip(y_z).for_each(|(c, &v)| *c += w * v);
        }
        restricted.copy_from_slice(coarse);
        let mut column = DVectorViewMut::from_slice(coarse, n);
        // Invertible by construction (checked in `new`), so the solve cannot fail.
        let _ = self.lu.solve_mut(&mut column);
        coarse
            .iter_mut()
            .zip(restricted.iter())
            .for_each(|(c, &r)| *c -= r);
        for (out_z, y_z) in out.chunks_mut(n).zip(y.chunks(n)) {
            out_z
                .iter_mut()
                .zip(y_z.iter().zip(coarse.iter()))
                .for_each(|(o, (&v, &c))| *o = v + c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_singular_coarse_system_is_refused() {
        // gamma = 1 with a stochastic P: I - P is singular (the constant is in its kernel).
        let weights = [0.5, 0.5];
        assert!(CoarseCorrection::new(&weights, 2, 1.0, vec![0.5, 0.5, 0.5, 0.5]).is_none());
        assert!(CoarseCorrection::new(&weights, 2, 0.9, vec![f64::NAN, 0.5, 0.5, 0.5]).is_none());
    }

    #[test]
    fn stationary_distribution_of_a_two_state_chain() {
        // P = [[0.9, 0.1], [0.3, 0.7]]: mu = (0.75, 0.25).
        let next = [vec![0u32, 1], vec![0, 1]];
        let prob = [vec![0.9, 0.1], vec![0.3, 0.7]];
        let mu = stationary_distribution(2, |i| (&next[i][..], &prob[i][..]), 1e-14, 10_000);
        assert!(
            (mu[0] - 0.75).abs() < 1e-12 && (mu[1] - 0.25).abs() < 1e-12,
            "{mu:?}"
        );
    }

    #[test]
    fn the_constant_is_scaled_by_the_inverse_of_one_minus_gamma() {
        let weights = [0.5, 0.5];
        let p = vec![0.5, 0.5, 0.25, 0.75];
        let m = CoarseCorrection::new(&weights, 2, 0.9, p).unwrap();
        let y = [1.0; 4];
        let mut out = [0.0; 4];
        m.apply(&y, &mut out, &mut [0.0; 4]);
        for v in out {
            assert!((v - 10.0).abs() < 1e-12, "{out:?}");
        }
    }
}
