//! Lookup tables of the component models (torque curves, fuel map, loss map, battery tables).
//!
//! Tables are validated once when the vehicle is loaded; evaluation never fails. Outside the
//! breakpoint range the end values hold (clamped), which is the conservative choice for maps
//! measured on a test bench: the model never extrapolates a loss or a limit.

use crate::params::ParamError;

/// A 1-D table `y(x)` with strictly increasing breakpoints, linear between them, clamped outside.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1 {
    xs: Vec<f64>,
    ys: Vec<f64>,
    uniform: Option<Uniform>,
}

/// Equally spaced breakpoints (as generated maps have): the interval is found by arithmetic
/// instead of a search; the interpolation itself is the same.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Uniform {
    first: f64,
    inverse_step: f64,
}

fn uniform_spacing(xs: &[f64]) -> Option<Uniform> {
    let step = (xs[xs.len() - 1] - xs[0]) / (xs.len() - 1) as f64;
    let tolerance = 1e-9 * step;
    xs.iter()
        .enumerate()
        .all(|(i, &x)| (x - (xs[0] + step * i as f64)).abs() <= tolerance)
        .then_some(Uniform {
            first: xs[0],
            inverse_step: 1.0 / step,
        })
}

/// A 2-D table `z(x, y)` on a rectangular grid (`z[i][j]` at `(xs[i], ys[j])`), bilinear, clamped.
#[derive(Debug, Clone, PartialEq)]
pub struct Table2 {
    xs: Vec<f64>,
    ys: Vec<f64>,
    uniform_x: Option<Uniform>,
    uniform_y: Option<Uniform>,
    /// Row-major: `zs[i * ys.len() + j]`.
    zs: Vec<f64>,
}

fn check_axis(field: &str, xs: &[f64]) -> Result<(), ParamError> {
    if xs.len() < 2 {
        return Err(ParamError::invalid(
            field,
            format!("needs at least 2 breakpoints, has {}", xs.len()),
        ));
    }
    if let Some(i) = xs.iter().position(|x| !x.is_finite()) {
        return Err(ParamError::invalid(
            field,
            format!("breakpoint {} is not finite", i + 1),
        ));
    }
    if let Some(i) = xs.windows(2).position(|w| w[1] <= w[0]) {
        return Err(ParamError::invalid(
            field,
            format!(
                "breakpoints must increase strictly: entry {} ({}) >= entry {} ({})",
                i + 1,
                xs[i],
                i + 2,
                xs[i + 1]
            ),
        ));
    }
    Ok(())
}

/// Index `i` and weight `w` such that `x` lies in `[xs[i], xs[i+1]]` at fraction `w` (clamped).
#[inline]
fn locate(xs: &[f64], uniform: Option<Uniform>, x: f64) -> (usize, f64) {
    let last = xs.len() - 1;
    if x.is_nan() || x <= xs[0] {
        return (0, 0.0);
    }
    if x >= xs[last] {
        return (last - 1, 1.0);
    }
    let i = match uniform {
        Some(u) => {
            // the arithmetic guess can be one off at a breakpoint: step to the right interval
            let mut i = (((x - u.first) * u.inverse_step) as usize).min(last - 1);
            if x < xs[i] {
                i -= 1;
            } else if x >= xs[i + 1] && i + 1 < last {
                i += 1;
            }
            i
        }
        // partition_point: first index with xs[i] > x, so the interval is [i-1, i].
        None => xs.partition_point(|&b| b <= x).clamp(1, last) - 1,
    };
    (i, (x - xs[i]) / (xs[i + 1] - xs[i]))
}

impl Table1 {
    /// Builds a table; `field` names the parameter in error messages.
    pub fn new(field: &str, xs: Vec<f64>, ys: Vec<f64>) -> Result<Self, ParamError> {
        check_axis(field, &xs)?;
        if xs.len() != ys.len() {
            return Err(ParamError::invalid(
                field,
                format!("has {} breakpoints but {} values", xs.len(), ys.len()),
            ));
        }
        if let Some(i) = ys.iter().position(|y| !y.is_finite()) {
            return Err(ParamError::invalid(
                field,
                format!("value {} is not finite", i + 1),
            ));
        }
        let uniform = uniform_spacing(&xs);
        Ok(Self { xs, ys, uniform })
    }

    /// Linear interpolation, clamped at both ends.
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        let (i, w) = locate(&self.xs, self.uniform, x);
        self.ys[i] + w * (self.ys[i + 1] - self.ys[i])
    }

    /// Breakpoints.
    pub fn xs(&self) -> &[f64] {
        &self.xs
    }

    /// Values at the breakpoints.
    pub fn ys(&self) -> &[f64] {
        &self.ys
    }
}

impl Table2 {
    /// Builds a table from rows (`rows[i]` holds the values at `xs[i]` over `ys`).
    pub fn new(
        field: &str,
        xs: Vec<f64>,
        ys: Vec<f64>,
        rows: &[Vec<f64>],
    ) -> Result<Self, ParamError> {
        check_axis(&format!("{field} (row axis)"), &xs)?;
        check_axis(&format!("{field} (column axis)"), &ys)?;
        if rows.len() != xs.len() {
            return Err(ParamError::invalid(
                field,
                format!("has {} rows, expected {}", rows.len(), xs.len()),
            ));
        }
        let mut zs = Vec::with_capacity(xs.len() * ys.len());
        for (i, row) in rows.iter().enumerate() {
            if row.len() != ys.len() {
                return Err(ParamError::invalid(
                    field,
                    format!(
                        "row {} has {} values, expected {}",
                        i + 1,
                        row.len(),
                        ys.len()
                    ),
                ));
            }
            if let Some(j) = row.iter().position(|z| !z.is_finite()) {
                return Err(ParamError::invalid(
                    field,
                    format!("row {} value {} is not finite", i + 1, j + 1),
                ));
            }
            zs.extend_from_slice(row);
        }
        let (uniform_x, uniform_y) = (uniform_spacing(&xs), uniform_spacing(&ys));
        Ok(Self {
            xs,
            ys,
            uniform_x,
            uniform_y,
            zs,
        })
    }

    /// Bilinear interpolation, clamped on both axes.
    #[inline]
    pub fn eval(&self, x: f64, y: f64) -> f64 {
        let (i, wx) = locate(&self.xs, self.uniform_x, x);
        let (j, wy) = locate(&self.ys, self.uniform_y, y);
        let n = self.ys.len();
        let z00 = self.zs[i * n + j];
        let z01 = self.zs[i * n + j + 1];
        let z10 = self.zs[(i + 1) * n + j];
        let z11 = self.zs[(i + 1) * n + j + 1];
        let z0 = z00 + wy * (z01 - z00);
        let z1 = z10 + wy * (z11 - z10);
        z0 + wx * (z1 - z0)
    }

    /// Row-axis breakpoints.
    pub fn xs(&self) -> &[f64] {
        &self.xs
    }

    /// Column-axis breakpoints.
    pub fn ys(&self) -> &[f64] {
        &self.ys
    }

    /// The smallest and largest value of the table.
    pub fn value_range(&self) -> (f64, f64) {
        self.zs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &z| {
                (lo.min(z), hi.max(z))
            })
    }
}

/// Finds `x` in `[lo, hi]` with `f(x) = target` for a continuous `f` that is monotone on the
/// interval, by bisection. Returns the end point when the target is outside `f`'s range there.
pub fn solve_monotone(
    mut f: impl FnMut(f64) -> f64,
    target: f64,
    lo: f64,
    hi: f64,
    tol: f64,
) -> f64 {
    let (mut a, mut b) = (lo, hi);
    let fa = f(a) - target;
    let fb = f(b) - target;
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    if fa.signum() == fb.signum() {
        return if fa.abs() < fb.abs() { a } else { b };
    }
    let increasing = fb > fa;
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let fm = f(m) - target;
        if (fm > 0.0) == increasing {
            b = m;
        } else {
            a = m;
        }
        if b - a <= tol {
            break;
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table1_interpolates_and_clamps() {
        let t = Table1::new("t", vec![0.0, 1.0, 3.0], vec![0.0, 10.0, 30.0]).unwrap();
        assert_eq!(t.eval(0.5), 5.0);
        assert_eq!(t.eval(2.0), 20.0);
        assert_eq!(t.eval(-1.0), 0.0);
        assert_eq!(t.eval(4.0), 30.0);
        assert_eq!(t.eval(3.0), 30.0);
        assert_eq!(t.eval(1.0), 10.0);
    }

    #[test]
    fn table1_rejects_bad_axes() {
        let e = Table1::new("engine.max_torque_nm", vec![0.0, 0.0], vec![1.0, 2.0]).unwrap_err();
        assert!(e.to_string().contains("engine.max_torque_nm"), "{e}");
        assert!(Table1::new("t", vec![0.0, 1.0], vec![1.0]).is_err());
        assert!(Table1::new("t", vec![0.0, 1.0], vec![1.0, f64::NAN]).is_err());
        assert!(Table1::new("t", vec![0.0], vec![1.0]).is_err());
    }

    #[test]
    fn table2_is_exact_for_bilinear_functions() {
        let xs = vec![0.0, 1.0, 2.5];
        let ys = vec![-1.0, 0.0, 4.0];
        let f = |x: f64, y: f64| 1.0 + 2.0 * x - 3.0 * y + 0.5 * x * y;
        let rows: Vec<Vec<f64>> = xs
            .iter()
            .map(|&x| ys.iter().map(|&y| f(x, y)).collect())
            .collect();
        let t = Table2::new("m", xs, ys, &rows).unwrap();
        for &(x, y) in &[(0.3, -0.5), (1.7, 2.0), (2.5, 4.0), (0.0, -1.0)] {
            assert!((t.eval(x, y) - f(x, y)).abs() < 1e-12);
        }
        assert!((t.eval(10.0, 10.0) - f(2.5, 4.0)).abs() < 1e-12);
    }

    #[test]
    fn uniform_and_searched_breakpoints_interpolate_alike() {
        let xs: Vec<f64> = (0..18).map(|i| 50.0 * i as f64).collect();
        let ys: Vec<f64> = xs.iter().map(|x| (x / 90.0).sin()).collect();
        let fast = Table1::new("t", xs.clone(), ys.clone()).unwrap();
        assert!(fast.uniform.is_some());
        let slow = Table1 {
            uniform: None,
            ..fast.clone()
        };
        for i in -20..1000 {
            let x = i as f64 * 0.87;
            assert_eq!(fast.eval(x), slow.eval(x), "x = {x}");
        }
        for &x in &xs {
            assert_eq!(fast.eval(x), slow.eval(x), "breakpoint {x}");
        }
        let irregular = Table1::new("t", vec![0.0, 1.0, 3.0], vec![0.0, 1.0, 2.0]).unwrap();
        assert!(irregular.uniform.is_none());
    }

    #[test]
    fn solve_monotone_finds_roots() {
        let x = solve_monotone(|x| x * x, 2.0, 0.0, 2.0, 1e-12);
        assert!((x - 2f64.sqrt()).abs() < 1e-10);
        let y = solve_monotone(|x| -x, -0.25, 0.0, 1.0, 1e-12);
        assert!((y - 0.25).abs() < 1e-10);
        assert_eq!(solve_monotone(|x| x, 5.0, 0.0, 1.0, 1e-12), 1.0);
    }
}
