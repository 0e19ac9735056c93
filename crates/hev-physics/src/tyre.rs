//! Longitudinal tyre force: Pacejka's Magic Formula normalised to a unit peak (SPEC 4,
//! thesis 4.1), `F_x = mu * F_z * f(s)`, and its inversion on the stable branch.
//!
//! `f(s) = sin(C atan(B s - E (B s - atan(B s))))` is odd, rises from 0 to its peak 1 at the
//! peak slip `s*`, and falls beyond it. A force ratio `|F_x| / (mu F_z) < 1` has exactly one
//! slip on the stable branch `|s| <= s*`; a ratio of 1 or more cannot be carried (the wheel
//! spins or locks): the quasi-static model calls that pair infeasible.

use std::f64::consts::FRAC_PI_2;

use crate::params::ParamError;

/// The normalised Magic Formula curve with its peak slip precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagicFormula {
    b: f64,
    c: f64,
    e: f64,
    peak_slip: f64,
}

impl MagicFormula {
    /// A curve with stiffness factor `b`, shape factor `c` (1 < c < 2 gives a peak) and
    /// curvature factor `e` (<= 1 keeps the rising branch monotone).
    ///
    /// ```
    /// let mf = hev_physics::tyre::MagicFormula::new(10.0, 1.9, 0.97).unwrap();
    /// assert!((mf.force_ratio(mf.peak_slip()) - 1.0).abs() < 1e-12);
    /// let s = mf.slip_for_ratio(0.3).unwrap();
    /// assert!((mf.force_ratio(s) - 0.3).abs() < 1e-12);
    /// assert!(mf.slip_for_ratio(1.2).is_none());
    /// ```
    pub fn new(b: f64, c: f64, e: f64) -> Result<Self, ParamError> {
        if !(b.is_finite() && b > 0.0) {
            return Err(ParamError::invalid(
                "tyre.stiffness_factor_b",
                format!("must be > 0, is {b}"),
            ));
        }
        if !(c.is_finite() && c > 1.0 && c < 2.0) {
            return Err(ParamError::invalid(
                "tyre.shape_factor_c",
                format!("must be in (1, 2) for a peaked curve, is {c}"),
            ));
        }
        if !(e.is_finite() && e <= 1.0 && e > -10.0) {
            return Err(ParamError::invalid(
                "tyre.curvature_factor_e",
                format!("must be in (-10, 1], is {e}"),
            ));
        }
        // Peak where C atan(phi) = pi/2, phi(s) = (1-E) B s + E atan(B s) is increasing for E <= 1.
        let phi_peak = (FRAC_PI_2 / c).tan();
        let phi = |s: f64| (1.0 - e) * b * s + e * (b * s).atan();
        let (mut lo, mut hi) = (0.0, 1.0);
        while phi(hi) < phi_peak {
            hi *= 2.0;
            if hi > 1e6 {
                return Err(ParamError::invalid(
                    "tyre.curvature_factor_e",
                    "curve has no peak",
                ));
            }
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if phi(mid) < phi_peak {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(Self {
            b,
            c,
            e,
            peak_slip: 0.5 * (lo + hi),
        })
    }

    /// `f(s)`: force per `mu F_z` at slip `s` (odd in `s`, peak 1).
    #[inline]
    pub fn force_ratio(&self, s: f64) -> f64 {
        let bs = self.b * s;
        (self.c * (bs - self.e * (bs - bs.atan())).atan()).sin()
    }

    /// `df/ds`.
    #[inline]
    pub fn force_ratio_slope(&self, s: f64) -> f64 {
        let bs = self.b * s;
        let phi = bs - self.e * (bs - bs.atan());
        let dphi = self.b * ((1.0 - self.e) + self.e / (1.0 + bs * bs));
        (self.c * phi.atan()).cos() * self.c * dphi / (1.0 + phi * phi)
    }

    /// `f(s)` and `df/ds` together, sharing the transcendental functions (the plant needs both
    /// every step): the same values as [`Self::force_ratio`] and [`Self::force_ratio_slope`].
    #[inline]
    pub fn force_ratio_and_slope(&self, s: f64) -> (f64, f64) {
        let bs = self.b * s;
        let phi = bs - self.e * (bs - bs.atan());
        let dphi = self.b * ((1.0 - self.e) + self.e / (1.0 + bs * bs));
        let (sin, cos) = (self.c * phi.atan()).sin_cos();
        (sin, cos * self.c * dphi / (1.0 + phi * phi))
    }

    /// Slip at the force peak, `s* > 0`.
    pub fn peak_slip(&self) -> f64 {
        self.peak_slip
    }

    /// The slip on the stable branch that carries `ratio = F_x / (mu F_z)`; `None` when
    /// `|ratio| >= 1` (beyond the peak) or `ratio` is not finite.
    #[inline]
    pub fn slip_for_ratio(&self, ratio: f64) -> Option<f64> {
        if !ratio.is_finite() || ratio.abs() >= 1.0 {
            return None;
        }
        if ratio == 0.0 {
            return Some(0.0);
        }
        let target = ratio.abs();
        // Newton from the linear estimate, safeguarded by the bracket [0, s*].
        let (mut lo, mut hi) = (0.0, self.peak_slip);
        let mut s = (target / (self.b * self.c)).min(0.5 * self.peak_slip);
        for _ in 0..60 {
            let f = self.force_ratio(s) - target;
            if f.abs() < 1e-14 {
                break;
            }
            if f > 0.0 {
                hi = s;
            } else {
                lo = s;
            }
            let slope = self.force_ratio_slope(s);
            let mut next = s - f / slope;
            if !(next > lo && next < hi && next.is_finite()) {
                next = 0.5 * (lo + hi);
            }
            if (next - s).abs() < 1e-15 {
                s = next;
                break;
            }
            s = next;
        }
        Some(s.copysign(ratio))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn dry() -> MagicFormula {
        MagicFormula::new(10.0, 1.9, 0.97).unwrap()
    }

    #[test]
    fn peak_is_one_and_curve_falls_beyond() {
        let mf = dry();
        let s = mf.peak_slip();
        assert!(s > 0.05 && s < 0.3, "{s}");
        assert!((mf.force_ratio(s) - 1.0).abs() < 1e-12);
        assert!(mf.force_ratio(1.5 * s) < 1.0);
        assert!(mf.force_ratio(0.5 * s) < 1.0);
        assert!(mf.force_ratio_slope(s).abs() < 1e-6);
    }

    #[test]
    fn slope_matches_finite_difference() {
        let mf = dry();
        for &s in &[-0.1, -0.01, 0.0, 0.003, 0.05, 0.15, 0.4] {
            let h = 1e-7;
            let fd = (mf.force_ratio(s + h) - mf.force_ratio(s - h)) / (2.0 * h);
            assert!((fd - mf.force_ratio_slope(s)).abs() < 1e-5, "s={s}");
        }
    }

    #[test]
    fn combined_evaluation_matches_the_separate_ones() {
        let mf = dry();
        for i in -50..50 {
            let s = i as f64 * 0.011;
            let (f, df) = mf.force_ratio_and_slope(s);
            assert!((f - mf.force_ratio(s)).abs() < 1e-15);
            assert!((df - mf.force_ratio_slope(s)).abs() < 1e-12);
        }
    }

    #[test]
    fn invalid_shapes_are_rejected() {
        assert!(MagicFormula::new(10.0, 2.5, 0.97).is_err());
        assert!(MagicFormula::new(-1.0, 1.9, 0.97).is_err());
        assert!(MagicFormula::new(10.0, 1.9, 1.5).is_err());
    }

    proptest! {
        #[test]
        fn inversion_round_trips_over_the_stable_range(frac in -0.999f64..0.999) {
            let mf = dry();
            let s = frac * mf.peak_slip();
            let ratio = mf.force_ratio(s);
            let back = mf.slip_for_ratio(ratio).unwrap();
            prop_assert!((back - s).abs() < 1e-9 * (1.0 + s.abs()) || (mf.force_ratio(back) - ratio).abs() < 1e-13);
            prop_assert!(back.abs() <= mf.peak_slip() + 1e-12);
        }

        #[test]
        fn beyond_peak_is_infeasible(r in 1.0f64..10.0) {
            prop_assert!(dry().slip_for_ratio(r).is_none());
            prop_assert!(dry().slip_for_ratio(-r).is_none());
        }

        #[test]
        fn slip_grows_with_force(r1 in 0.0f64..0.99, r2 in 0.0f64..0.99) {
            let mf = dry();
            let (a, b) = (mf.slip_for_ratio(r1).unwrap(), mf.slip_for_ratio(r2).unwrap());
            prop_assert!((r1 < r2) == (a < b) || r1 == r2);
        }
    }
}
