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
    finder: Finder,
}

/// How [`locate`] guesses the interval of `x` in O(1); the guess is then corrected against the
/// breakpoints, so the interval (and the interpolation) is exactly the one a search would find.
#[derive(Debug, Clone, PartialEq)]
enum Finder {
    /// Equally spaced breakpoints (as generated maps have): the interval by arithmetic.
    Uniform(Buckets),
    /// Other breakpoints: uniform buckets no wider than the narrowest interval (up to a
    /// limit), each with the interval its lower edge lies in.
    Bucketed(Buckets, Box<[u32]>),
}

/// Uniform buckets over the breakpoint range.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Buckets {
    first: f64,
    inverse_width: f64,
    /// Largest bucket index.
    last: usize,
}

impl Buckets {
    /// The bucket of `x`, for `x` above the first breakpoint.
    #[inline]
    fn of(self, x: f64) -> usize {
        // x > first, so the product is positive; `as u32` saturates, cheaper than `as usize`.
        (((x - self.first) * self.inverse_width) as u32 as usize).min(self.last)
    }
}

/// Most buckets of a [`Finder::Bucketed`] axis (a few KiB); beyond it a bucket may span several
/// intervals, which the correction steps through.
const MAX_BUCKETS: usize = 1024;

fn finder(xs: &[f64]) -> Finder {
    let intervals = xs.len() - 1;
    let step = (xs[intervals] - xs[0]) / intervals as f64;
    let tolerance = 1e-9 * step;
    let uniform = xs
        .iter()
        .enumerate()
        .all(|(i, &x)| (x - (xs[0] + step * i as f64)).abs() <= tolerance);
    if uniform {
        return Finder::Uniform(Buckets {
            first: xs[0],
            inverse_width: 1.0 / step,
            last: intervals - 1,
        });
    }
    let span = xs[intervals] - xs[0];
    let narrowest = xs.windows(2).map(|w| w[1] - w[0]).fold(span, f64::min);
    let count = ((span / narrowest).ceil() as usize).clamp(1, MAX_BUCKETS);
    let width = span / count as f64;
    let starts = (0..count)
        .map(|b| {
            let edge = xs[0] + width * b as f64;
            let i = xs.partition_point(|&p| p <= edge).clamp(1, intervals) - 1;
            u32::try_from(i).unwrap_or(u32::MAX)
        })
        .collect();
    Finder::Bucketed(
        Buckets {
            first: xs[0],
            inverse_width: 1.0 / width,
            last: count - 1,
        },
        starts,
    )
}

/// A 2-D table `z(x, y)` on a rectangular grid (`z[i][j]` at `(xs[i], ys[j])`), bilinear, clamped.
#[derive(Debug, Clone, PartialEq)]
pub struct Table2 {
    xs: Vec<f64>,
    ys: Vec<f64>,
    finder_x: Finder,
    finder_y: Finder,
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
// Always inlined: about 14 calls per internal step, where a call costs a fifth of the body.
#[inline(always)]
fn locate(xs: &[f64], finder: &Finder, x: f64) -> (usize, f64) {
    let last = xs.len() - 1;
    if x.is_nan() || x <= xs[0] {
        return (0, 0.0);
    }
    if x >= xs[last] {
        return (last - 1, 1.0);
    }
    let mut i = match finder {
        Finder::Uniform(buckets) => buckets.of(x),
        Finder::Bucketed(buckets, starts) => starts[buckets.of(x)] as usize,
    }
    .min(last - 1);
    // The guess can be off (rounding at a breakpoint, a bucket spanning a breakpoint): step to
    // the one interval with xs[i] <= x < xs[i + 1]. Both loops end inside the range because
    // xs[0] < x < xs[last].
    while x < xs[i] {
        i -= 1;
    }
    while x >= xs[i + 1] {
        i += 1;
    }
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
        let finder = finder(&xs);
        Ok(Self { xs, ys, finder })
    }

    /// Linear interpolation, clamped at both ends.
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        let (i, w) = locate(&self.xs, &self.finder, x);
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

/// The values of a table, which the meaning of its parameter may restrict.
pub trait TableValues: Sized {
    /// Every value of the table.
    fn values(&self) -> &[f64];

    /// The table, or the error naming `field` with `reason` where a value is `bad` (one the
    /// quantity excludes, such as a torque <= 0 on a full-load curve).
    fn refusing(
        self,
        bad: impl Fn(f64) -> bool,
        field: &str,
        reason: &str,
    ) -> Result<Self, ParamError> {
        if self.values().iter().any(|&v| bad(v)) {
            Err(ParamError::invalid(field, reason))
        } else {
            Ok(self)
        }
    }
}

impl TableValues for Table1 {
    fn values(&self) -> &[f64] {
        &self.ys
    }
}

impl TableValues for Table2 {
    fn values(&self) -> &[f64] {
        &self.zs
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
        let (finder_x, finder_y) = (finder(&xs), finder(&ys));
        Ok(Self {
            xs,
            ys,
            finder_x,
            finder_y,
            zs,
        })
    }

    /// Bilinear interpolation, clamped on both axes.
    #[inline]
    pub fn eval(&self, x: f64, y: f64) -> f64 {
        let (i, wx) = locate(&self.xs, &self.finder_x, x);
        let (j, wy) = locate(&self.ys, &self.finder_y, y);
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

    /// The interval a binary search finds (the lookup before the O(1) finders).
    fn searched(xs: &[f64], x: f64) -> (usize, f64) {
        let last = xs.len() - 1;
        if x.is_nan() || x <= xs[0] {
            return (0, 0.0);
        }
        if x >= xs[last] {
            return (last - 1, 1.0);
        }
        let i = xs.partition_point(|&b| b <= x).clamp(1, last) - 1;
        (i, (x - xs[i]) / (xs[i + 1] - xs[i]))
    }

    fn assert_finds_as_search(xs: &[f64]) {
        let f = finder(xs);
        let (lo, hi) = (xs[0], xs[xs.len() - 1]);
        let mut probes: Vec<f64> = xs.to_vec();
        for &x in xs {
            probes.extend([x.next_down(), x.next_up()]);
        }
        probes.extend((-50..=1050).map(|k| lo + (hi - lo) * k as f64 / 1000.0));
        probes.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
        for x in probes {
            let (a, b) = (locate(xs, &f, x), searched(xs, x));
            assert!(
                a.0 == b.0 && a.1.to_bits() == b.1.to_bits(),
                "x = {x}: {a:?} against {b:?}"
            );
        }
    }

    #[test]
    fn uniform_and_bucketed_breakpoints_locate_as_a_search() {
        let xs: Vec<f64> = (0..18).map(|i| 50.0 * i as f64).collect();
        assert!(matches!(finder(&xs), Finder::Uniform(_)));
        assert_finds_as_search(&xs);
        let fine: Vec<f64> = (0..21).map(|i| -250.0 + 25.0 * i as f64).collect();
        assert_finds_as_search(&fine);
        let irregular = [0.0, 1.0, 3.0];
        assert!(matches!(finder(&irregular), Finder::Bucketed(..)));
        assert_finds_as_search(&irregular);
        // the default vehicle's torque curve and battery temperatures
        let torque_speeds = [
            83.8, 104.7, 157.1, 209.4, 261.8, 314.2, 366.5, 418.9, 471.2, 523.6, 586.4, 628.3,
            670.2,
        ];
        assert_finds_as_search(&torque_speeds);
        assert_finds_as_search(&[243.15, 263.15, 273.15, 288.15, 318.15, 328.15, 338.15]);
        // more buckets than the limit: a bucket spans several intervals
        let clustered: Vec<f64> = (0..40)
            .map(|i| i as f64 * 1e-6)
            .chain([1.0, 2.0, 1e4])
            .collect();
        assert_finds_as_search(&clustered);
        let t = Table1::new("t", irregular.to_vec(), vec![0.0, 1.0, 2.0]).unwrap();
        assert_eq!(t.eval(2.0), 1.5);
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
