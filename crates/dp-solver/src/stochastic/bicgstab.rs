//! BiCGSTAB on a policy's linear system `(I - gamma P_pi) J = g_pi`, matrix-free, with
//! reproducible dot products and the aggregation preconditioner as an option.

use rayon::prelude::*;

use crate::aggregation::CoarseCorrection;

use super::sweep::Policy;
use super::tabulate::Tabulated;

/// Chunk length of the reproducible dot products.
const DOT_CHUNK: usize = 4096;

impl<const NX: usize, const NU: usize> Tabulated<'_, NX, NU> {
    /// BiCGSTAB on `(I - gamma P_pi) J = g_pi`, warm-started from `j`, to a sup-norm residual of
    /// `(1 - gamma) tolerance / 2` (so `|J - J_pi| <= tolerance / 2`), right-preconditioned by
    /// `coarse` if given (the residual tested is the true one either way). Returns the operator
    /// applications and whether it converged (false on breakdown or at the sweep limit; `j` is
    /// then the best iterate, a valid start for another method).
    pub(super) fn evaluate_bicgstab(
        &self,
        policy: &Policy<NX>,
        j: &mut [f64],
        coarse: Option<&CoarseCorrection<'_>>,
        error_target: f64,
    ) -> (usize, bool) {
        let o = &self.problem.options;
        let gamma = o.discount;
        let target = (1.0 - gamma) * error_target;
        let n = j.len();
        // b = g_pi (the policy applied to zero; `tmp` is still zero, which saves a vector: the
        // iteration's vectors are the solve's peak memory); A x = x - P x, P x = gamma P_pi x.
        let mut b = vec![0.0; n];
        let mut tmp = vec![0.0; n];
        self.apply_policy(&tmp, &mut b, policy, 1.0);
        let mut sweeps = 1;
        let apply = |x: &[f64], out: &mut [f64], tmp: &mut [f64]| {
            self.apply_policy(x, tmp, policy, 0.0);
            out.par_iter_mut()
                .zip(x.par_iter().zip(tmp.par_iter()))
                .for_each(|(o, (&xi, &pi))| *o = xi - pi);
        };
        // Partial sums over fixed chunks, added in order: the result does not depend on how
        // rayon splits the work, so a solve is reproducible bit for bit.
        let dot = |a: &[f64], b: &[f64]| -> f64 {
            let partial: Vec<f64> = a
                .par_chunks(DOT_CHUNK)
                .zip(b.par_chunks(DOT_CHUNK))
                .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
                .collect();
            partial.iter().sum()
        };
        let sup = |a: &[f64]| -> f64 { a.par_iter().map(|v| v.abs()).reduce(|| 0.0, f64::max) };
        let mut coarse_scratch = vec![0.0; coarse.map_or(0, |c| c.scratch_len())];
        // Without a preconditioner the copy keeps the unpreconditioned iteration's arithmetic.
        let mut precondition = |y: &[f64], out: &mut [f64]| match coarse {
            Some(c) => c.apply(y, out, &mut coarse_scratch),
            None => out.copy_from_slice(y),
        };
        let mut r = vec![0.0; n];
        apply(j, &mut r, &mut tmp);
        sweeps += 1;
        r.iter_mut().zip(&b).for_each(|(ri, &bi)| *ri = bi - *ri);
        if sup(&r) <= target {
            return (sweeps, true);
        }
        let r_hat = r.clone();
        let (mut rho, mut alpha, mut omega) = (1.0f64, 1.0f64, 1.0f64);
        let mut v = vec![0.0; n];
        let mut p = vec![0.0; n];
        let mut s = vec![0.0; n];
        let mut t = vec![0.0; n];
        let mut p_hat = vec![0.0; n];
        let mut s_hat = vec![0.0; n];
        while sweeps + 2 <= o.max_evaluation_sweeps {
            let rho_new = dot(&r_hat, &r);
            if rho_new == 0.0 || !rho_new.is_finite() || omega == 0.0 {
                return (sweeps, false);
            }
            let beta = (rho_new / rho) * (alpha / omega);
            rho = rho_new;
            p.par_iter_mut()
                .zip(r.par_iter().zip(v.par_iter()))
                .for_each(|(pi, (&ri, &vi))| *pi = ri + beta * (*pi - omega * vi));
            precondition(&p, &mut p_hat);
            apply(&p_hat, &mut v, &mut tmp);
            sweeps += 1;
            let rv = dot(&r_hat, &v);
            if rv == 0.0 || !rv.is_finite() {
                return (sweeps, false);
            }
            alpha = rho / rv;
            s.par_iter_mut()
                .zip(r.par_iter().zip(v.par_iter()))
                .for_each(|(si, (&ri, &vi))| *si = ri - alpha * vi);
            if sup(&s) <= target {
                j.par_iter_mut()
                    .zip(p_hat.par_iter())
                    .for_each(|(ji, &pi)| *ji += alpha * pi);
                return (sweeps, true);
            }
            precondition(&s, &mut s_hat);
            apply(&s_hat, &mut t, &mut tmp);
            sweeps += 1;
            let tt = dot(&t, &t);
            if tt == 0.0 || !tt.is_finite() {
                return (sweeps, false);
            }
            omega = dot(&t, &s) / tt;
            j.par_iter_mut()
                .zip(p_hat.par_iter().zip(s_hat.par_iter()))
                .for_each(|(ji, (&pi, &si))| *ji += alpha * pi + omega * si);
            r.par_iter_mut()
                .zip(s.par_iter().zip(t.par_iter()))
                .for_each(|(ri, (&si, &ti))| *ri = si - omega * ti);
            if sup(&r) <= target {
                return (sweeps, true);
            }
        }
        (sweeps, false)
    }
}
