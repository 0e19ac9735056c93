//! Longitudinal tyre force: Pacejka's Magic Formula normalised to a unit peak (SPEC 4,
//! thesis 4.1), `F_x = mu * F_z * f(s)`, and its inversion on the stable branch.
//!
//! `f(s) = sin(C atan(B s - E (B s - atan(B s))))` is odd, rises from 0 to its peak 1 at the
//! peak slip `s*`, and falls beyond it. A force ratio `|F_x| / (mu F_z) < 1` has exactly one
//! slip on the stable branch `|s| <= s*`; a ratio of 1 or more cannot be carried (the wheel
//! spins or locks): the quasi-static model calls that pair infeasible.

use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;
use std::sync::Arc;

use crate::params::{ParamError, TyreParams, check_fields};

/// The wheels' state in the plant (`PlantState::wheels`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WheelState {
    /// Front and rear axle speeds, rad/s.
    pub axle_speed_rad_s: (f64, f64),
}

/// The tyres: their parameters, the force curve and its table.
#[derive(Debug, Clone)]
pub struct Tyre {
    /// The parameters as loaded.
    pub params: TyreParams,
    /// The force curve.
    pub curve: MagicFormula,
    /// The curve tabulated for the plant's internal steps (192 KiB, shared by the clones an
    /// FMU state makes).
    pub table: Arc<TyreTable>,
}

impl Tyre {
    /// Checks the tyre's parameters and builds its curve and the curve's table.
    pub fn new(params: TyreParams) -> Result<Self, ParamError> {
        let t = &params;
        let curve =
            MagicFormula::new(t.stiffness_factor_b, t.shape_factor_c, t.curvature_factor_e)?;
        check_fields!(t in "tyre" {
            within(0.0, 1.0): regen_adhesion_fraction;
            within(0.01, 5.0): slip_speed_floor_m_per_s;
        });
        Ok(Self {
            params,
            curve,
            table: Arc::new(TyreTable::new(curve)),
        })
    }
}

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
        let phi_peak = libm::tan(FRAC_PI_2 / c);
        let phi = |s: f64| (1.0 - e) * b * s + e * libm::atan(b * s);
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
        libm::sin(self.c * libm::atan(bs - self.e * (bs - libm::atan(bs))))
    }

    /// `df/ds`.
    #[inline]
    pub fn force_ratio_slope(&self, s: f64) -> f64 {
        let bs = self.b * s;
        let phi = bs - self.e * (bs - libm::atan(bs));
        let dphi = self.b * ((1.0 - self.e) + self.e / (1.0 + bs * bs));
        libm::cos(self.c * libm::atan(phi)) * self.c * dphi / (1.0 + phi * phi)
    }

    /// `f(s)` and `df/ds` together, sharing the transcendental functions (the plant needs both
    /// every step): the same values as [`Self::force_ratio`] and [`Self::force_ratio_slope`].
    #[inline]
    pub fn force_ratio_and_slope(&self, s: f64) -> (f64, f64) {
        let bs = self.b * s;
        let phi = bs - self.e * (bs - libm::atan(bs));
        let dphi = self.b * ((1.0 - self.e) + self.e / (1.0 + bs * bs));
        let (sin, cos) = libm::sincos(self.c * libm::atan(phi));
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

/// The normalised curve and its slope on a uniform grid, with cubic Hermite interpolation
/// between the nodes (exact values and slopes at them): what the plant evaluates at every
/// internal step, two axles at a time, instead of two `atan` and a `sin_cos` per axle.
///
/// With nodes [`TyreTable::STEP`] apart the force ratio is within 1e-10 of the formula and its
/// slope within 4e-8 relative for the default tyre (`table_matches_the_formula` checks both);
/// outside
/// +-[`TyreTable::RANGE`] the formula itself is evaluated.
#[derive(Debug, Clone, PartialEq)]
pub struct TyreTable {
    formula: MagicFormula,
    /// Per interval, the cubic in the position `t` in [0, 1) within it:
    /// ratio = c0 + t (c1 + t (c2 + t c3)).
    cubics: Vec<[f64; 4]>,
    /// The number of intervals, as the bound of the position.
    intervals: f64,
}

impl TyreTable {
    /// Node spacing in slip.
    pub const STEP: f64 = 5e-4;
    /// Largest |slip| the table covers.
    pub const RANGE: f64 = 1.5;

    /// Tabulates `formula`.
    pub fn new(formula: MagicFormula) -> Self {
        let n = (2.0 * Self::RANGE / Self::STEP).round() as usize;
        let node = |i: usize| {
            let s = -Self::RANGE + i as f64 * Self::STEP;
            let (ratio, slope) = formula.force_ratio_and_slope(s);
            (ratio, slope * Self::STEP)
        };
        let cubics: Vec<[f64; 4]> = (0..n)
            .map(|i| {
                // the Hermite cubic through both nodes' values and slopes
                let ((f0, d0), (f1, d1)) = (node(i), node(i + 1));
                [
                    f0,
                    d0,
                    3.0 * (f1 - f0) - 2.0 * d0 - d1,
                    2.0 * (f0 - f1) + d0 + d1,
                ]
            })
            .collect();
        Self {
            formula,
            intervals: cubics.len() as f64,
            cubics,
        }
    }

    /// The formula the table was made from.
    pub fn formula(&self) -> &MagicFormula {
        &self.formula
    }

    /// Force ratio and its slope at slip `s`, as [`MagicFormula::force_ratio_and_slope`].
    ///
    /// ```
    /// use hev_physics::tyre::{MagicFormula, TyreTable};
    /// let mf = MagicFormula::new(10.0, 1.9, 0.97).unwrap();
    /// let table = TyreTable::new(mf);
    /// let (f, _) = table.force_ratio_and_slope(0.0123);
    /// assert!((f - mf.force_ratio(0.0123)).abs() < 2e-10);
    /// ```
    #[inline(always)]
    pub fn force_ratio_and_slope(&self, s: f64) -> (f64, f64) {
        let x = (s + Self::RANGE) * (1.0 / Self::STEP);
        // also false for NaN, which the formula then propagates
        if !(x >= 0.0 && x < self.intervals) {
            return self.formula.force_ratio_and_slope(s);
        }
        // 0 <= x < 6,000: the 32-bit conversion is exact and cheaper than the 64-bit one
        let i = x as u32 as usize;
        let t = x - i as f64;
        let Some(&[c0, c1, c2, c3]) = self.cubics.get(i) else {
            return self.formula.force_ratio_and_slope(s);
        };
        let ratio = c0 + t * (c1 + t * (c2 + t * c3));
        let slope = (c1 + t * (2.0 * c2 + t * (3.0 * c3))) * (1.0 / Self::STEP);
        (ratio, slope)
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
    fn table_matches_the_formula() {
        for mf in [dry(), MagicFormula::new(5.0, 1.3, -2.0).unwrap()] {
            let table = TyreTable::new(mf);
            let (mut worst_ratio, mut worst_slope) = (0.0f64, 0.0f64);
            for i in -400_000..=400_000 {
                // off the nodes, inside and beyond the table's range
                let s = i as f64 * 4.1e-6 + 1.3e-7;
                let (f, df) = table.force_ratio_and_slope(s);
                let (fe, dfe) = mf.force_ratio_and_slope(s);
                worst_ratio = worst_ratio.max((f - fe).abs());
                worst_slope = worst_slope.max((df - dfe).abs() / (1.0 + dfe.abs()));
            }
            // measured: 9.4e-11 and 3.5e-8 for the dry curve
            assert!(worst_ratio < 2e-10, "ratio off by {worst_ratio}");
            assert!(worst_slope < 1e-7, "slope off by {worst_slope}");
            assert!(table.force_ratio_and_slope(f64::NAN).0.is_nan());
            assert_eq!(
                table.force_ratio_and_slope(3.0),
                mf.force_ratio_and_slope(3.0)
            );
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
