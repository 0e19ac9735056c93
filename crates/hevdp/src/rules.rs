//! Rule extraction (thesis chapter 4, Figs. 4.1, 4.4, 4.7): the controller's lookup tables from
//! the optimal traces of the DP.
//!
//! A table is the mean of a traced quantity over bins of one or two traced quantities (torque
//! demand, and SOC or slip): the optimal relationship the rule-based controller then follows.
//! Breakpoints are the bin centres of uniform bins between robust ends of the data (the 1st and
//! 99th percentiles, so a few extreme samples do not stretch the axis). Empty bins are filled from
//! the filled ones: along one axis by linear interpolation between the nearest filled neighbours
//! (constant beyond the outermost), in two dimensions by the inverse-distance-weighted mean of the
//! filled cells (distances measured in bin widths), so the table is defined everywhere and
//! never extrapolates beyond the observed range of values.

use hev_tables::{Axis, Table, TableError};

/// A uniform binning of one traced quantity.
#[derive(Debug, Clone, PartialEq)]
pub struct Binning {
    /// Axis name (the controller looks tables up by it).
    pub name: String,
    /// Unit of the breakpoints.
    pub unit: String,
    /// Lower edge of the first bin.
    pub lo: f64,
    /// Upper edge of the last bin.
    pub hi: f64,
    /// Number of bins (>= 2).
    pub bins: usize,
}

impl Binning {
    /// Bins spanning the 1st to 99th percentile of `samples` (widened to `min_span` if the data
    /// are nearly constant).
    pub fn robust(name: &str, unit: &str, samples: &[f64], bins: usize, min_span: f64) -> Self {
        let mut s: Vec<f64> = samples.iter().copied().filter(|x| x.is_finite()).collect();
        s.sort_by(f64::total_cmp);
        let (mut lo, mut hi) = if s.is_empty() {
            (0.0, 1.0)
        } else {
            let q = |p: f64| s[((s.len() - 1) as f64 * p).round() as usize];
            (q(0.01), q(0.99))
        };
        if hi - lo < min_span {
            let mid = 0.5 * (lo + hi);
            lo = mid - 0.5 * min_span;
            hi = mid + 0.5 * min_span;
        }
        Self {
            name: name.into(),
            unit: unit.into(),
            lo,
            hi,
            bins: bins.max(2),
        }
    }

    fn width(&self) -> f64 {
        (self.hi - self.lo) / self.bins as f64
    }

    /// Bin centres (the table's breakpoints).
    pub fn centres(&self) -> Vec<f64> {
        (0..self.bins)
            .map(|i| self.lo + (i as f64 + 0.5) * self.width())
            .collect()
    }

    /// Bin of `x` (values beyond the ends fall into the end bins).
    pub fn bin(&self, x: f64) -> usize {
        (((x - self.lo) / self.width()).floor().max(0.0) as usize).min(self.bins - 1)
    }

    fn axis(&self) -> Axis {
        Axis::new(self.name.clone(), self.unit.clone(), self.centres())
    }
}

/// Mean of `values` per bin of `x` (1-D table), empty bins filled by interpolation.
pub fn table_1d(
    quantity: &str,
    unit: &str,
    description: &str,
    x: &Binning,
    xs: &[f64],
    values: &[f64],
) -> Result<(Table, usize), TableError> {
    let mut sum = vec![0.0; x.bins];
    let mut count = vec![0usize; x.bins];
    for (&xv, &v) in xs.iter().zip(values) {
        if xv.is_finite() && v.is_finite() {
            let b = x.bin(xv);
            sum[b] += v;
            count[b] += 1;
        }
    }
    let mut mean: Vec<Option<f64>> = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| (c > 0).then(|| s / c as f64))
        .collect();
    let empty = mean.iter().filter(|m| m.is_none()).count();
    fill_1d(&mut mean);
    let filled: Vec<f64> = mean.into_iter().map(|m| m.unwrap_or(0.0)).collect();
    Ok((
        Table::new(quantity, unit, description, vec![x.axis()], filled)?,
        empty,
    ))
}

/// Mean of `values` per cell of `x` x `y` (2-D table), empty cells filled by inverse-distance
/// weighting of the filled ones.
#[allow(clippy::too_many_arguments)]
pub fn table_2d(
    quantity: &str,
    unit: &str,
    description: &str,
    x: &Binning,
    y: &Binning,
    xs: &[f64],
    ys: &[f64],
    values: &[f64],
) -> Result<(Table, usize), TableError> {
    let n = x.bins * y.bins;
    let mut sum = vec![0.0; n];
    let mut count = vec![0usize; n];
    for ((&xv, &yv), &v) in xs.iter().zip(ys).zip(values) {
        if xv.is_finite() && yv.is_finite() && v.is_finite() {
            let c = x.bin(xv) * y.bins + y.bin(yv);
            sum[c] += v;
            count[c] += 1;
        }
    }
    let filled_cells: Vec<(usize, usize, f64)> = (0..n)
        .filter(|&c| count[c] > 0)
        .map(|c| (c / y.bins, c % y.bins, sum[c] / count[c] as f64))
        .collect();
    let empty = n - filled_cells.len();
    let mut out = vec![0.0; n];
    for (c, o) in out.iter_mut().enumerate() {
        if count[c] > 0 {
            *o = sum[c] / count[c] as f64;
            continue;
        }
        let (i, j) = ((c / y.bins) as f64, (c % y.bins) as f64);
        let (mut wsum, mut vsum) = (0.0, 0.0);
        for &(fi, fj, v) in &filled_cells {
            let d2 = (fi as f64 - i).powi(2) + (fj as f64 - j).powi(2);
            let w = 1.0 / (d2 * d2);
            wsum += w;
            vsum += w * v;
        }
        *o = if wsum > 0.0 { vsum / wsum } else { 0.0 };
    }
    Ok((
        Table::new(quantity, unit, description, vec![x.axis(), y.axis()], out)?,
        empty,
    ))
}

fn fill_1d(v: &mut [Option<f64>]) {
    let known: Vec<usize> = (0..v.len()).filter(|&i| v[i].is_some()).collect();
    let Some((&first, &last)) = known.first().zip(known.last()) else {
        return;
    };
    let (head, tail) = (v[first], v[last]);
    for (i, slot) in v.iter_mut().enumerate() {
        if i < first {
            *slot = head;
        } else if i > last {
            *slot = tail;
        }
    }
    for w in known.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (va, vb) = (v[a].unwrap_or(0.0), v[b].unwrap_or(0.0));
        for (i, slot) in v.iter_mut().enumerate().take(b).skip(a + 1) {
            let t = (i - a) as f64 / (b - a) as f64;
            *slot = Some(va + t * (vb - va));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binning_and_means() {
        let x = Binning {
            name: "t".into(),
            unit: "N*m".into(),
            lo: 0.0,
            hi: 4.0,
            bins: 4,
        };
        assert_eq!(x.centres(), vec![0.5, 1.5, 2.5, 3.5]);
        assert_eq!(x.bin(-1.0), 0);
        assert_eq!(x.bin(3.99), 3);
        assert_eq!(x.bin(10.0), 3);
        // bins 0 and 3 filled, 1 and 2 empty -> interpolated
        let (t, empty) = table_1d("q", "1", "d", &x, &[0.2, 0.4, 3.6], &[1.0, 3.0, 8.0]).unwrap();
        assert_eq!(empty, 2);
        assert_eq!(t.values, vec![2.0, 4.0, 6.0, 8.0]);
    }

    #[test]
    fn empty_ends_hold_the_outermost_value() {
        let x = Binning {
            name: "t".into(),
            unit: "1".into(),
            lo: 0.0,
            hi: 5.0,
            bins: 5,
        };
        let (t, _) = table_1d("q", "1", "d", &x, &[2.5], &[7.0]).unwrap();
        assert_eq!(t.values, vec![7.0; 5]);
    }

    #[test]
    fn two_d_fill_stays_within_the_data() {
        let x = Binning {
            name: "t".into(),
            unit: "1".into(),
            lo: 0.0,
            hi: 3.0,
            bins: 3,
        };
        let y = Binning {
            name: "s".into(),
            unit: "1".into(),
            lo: 0.0,
            hi: 3.0,
            bins: 3,
        };
        let (t, empty) =
            table_2d("q", "1", "d", &x, &y, &[0.5, 2.5], &[0.5, 2.5], &[1.0, 5.0]).unwrap();
        assert_eq!(empty, 7);
        assert_eq!(t.values[0], 1.0);
        assert_eq!(t.values[8], 5.0);
        assert!(t.values.iter().all(|&v| (1.0..=5.0).contains(&v)));
        // the centre is equidistant: the mean
        assert!((t.values[4] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn robust_binning_ignores_outliers_and_widens_constant_data() {
        let mut s: Vec<f64> = (0..1000).map(|i| i as f64 / 1000.0).collect();
        s.push(1e6);
        let b = Binning::robust("x", "1", &s, 10, 0.0);
        assert!(b.hi < 1.1);
        let c = Binning::robust("x", "1", &[0.5; 20], 4, 0.2);
        assert!((c.hi - c.lo - 0.2).abs() < 1e-12);
    }
}
