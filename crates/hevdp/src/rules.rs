//! Rule extraction (thesis chapter 4, Figs. 4.1, 4.4, 4.7): the controller's lookup tables from
//! the optimal traces of the DP.
//!
//! A table is the mean of a traced quantity over bins of other traced quantities (torque demand,
//! wheel power, speed, SOC, slip): the optimal relationship the rule-based controller then
//! follows.
//! Breakpoints are the bin centres of uniform bins between robust ends of the data (the 1st and
//! 99th percentiles, so a few extreme samples do not stretch the axis). Empty bins are filled from
//! the filled ones by the inverse-distance-weighted mean of the filled cells (distances measured
//! in bin widths), so the table is defined everywhere and never extrapolates beyond the observed
//! range of values.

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

    /// The table axis of the bin centres.
    pub fn axis(&self) -> Axis {
        Axis::new(self.name.clone(), self.unit.clone(), self.centres())
    }
}

/// A table extracted from samples, with what the extraction saw.
#[derive(Debug, Clone)]
pub struct NdTable {
    /// The table (every cell defined).
    pub table: Table,
    /// Per axis, the largest change of the value along it between cells with data (0 where no
    /// line along the axis has two such cells).
    pub axis_ranges: Vec<f64>,
    /// Cells without data, filled by inverse-distance weighting of the cells with data.
    pub empty_cells: usize,
}

/// Mean of `values` per cell of the binnings (`coords[a]` the samples' coordinates along axis
/// `a`; no binning: the mean of all values, a constant). Empty cells get the inverse-distance
/// (fourth power, distances in bin widths) weighted mean of the cells with data.
pub fn table_nd(
    quantity: &str,
    unit: &str,
    description: &str,
    bins: &[Binning],
    coords: &[Vec<f64>],
    values: &[f64],
) -> Result<NdTable, TableError> {
    let shape: Vec<usize> = bins.iter().map(|b| b.bins).collect();
    let n: usize = shape.iter().product();
    let mut sum = vec![0.0; n];
    let mut count = vec![0usize; n];
    'sample: for (i, &v) in values.iter().enumerate() {
        let mut cell = 0;
        for (a, b) in bins.iter().enumerate() {
            let x = coords[a][i];
            if !x.is_finite() || !v.is_finite() {
                continue 'sample;
            }
            cell = cell * b.bins + b.bin(x);
        }
        sum[cell] += v;
        count[cell] += 1;
    }
    let mean: Vec<Option<f64>> = (0..n)
        .map(|c| (count[c] > 0).then(|| sum[c] / count[c] as f64))
        .collect();
    let index_of = |c: usize| -> Vec<usize> {
        let mut rest = c;
        let mut idx = vec![0; shape.len()];
        for a in (0..shape.len()).rev() {
            idx[a] = rest % shape[a];
            rest /= shape[a];
        }
        idx
    };
    let axis_ranges = (0..shape.len())
        .map(|a| axis_range(&mean, &shape, a))
        .collect();
    let filled: Vec<(Vec<usize>, f64)> = (0..n)
        .filter_map(|c| mean[c].map(|m| (index_of(c), m)))
        .collect();
    let empty_cells = n - filled.len();
    let out: Vec<f64> = (0..n)
        .map(|c| match mean[c] {
            Some(m) => m,
            None => inverse_distance(&index_of(c), &filled),
        })
        .collect();
    let axes = bins.iter().map(Binning::axis).collect();
    Ok(NdTable {
        table: Table::new(quantity, unit, description, axes, out)?,
        axis_ranges,
        empty_cells,
    })
}

/// Largest max - min of the cells with data along axis `a`, over every line of that axis.
fn axis_range(mean: &[Option<f64>], shape: &[usize], a: usize) -> f64 {
    let stride: usize = shape[a + 1..].iter().product();
    let len = shape[a];
    let mut best = 0.0f64;
    for start in 0..mean.len() {
        // The first cell of each line has index 0 along `a`.
        if !(start / stride).is_multiple_of(len) {
            continue;
        }
        let line = (0..len).filter_map(|i| mean[start + i * stride]);
        let (lo, hi, k) = line.fold((f64::INFINITY, f64::NEG_INFINITY, 0), |(lo, hi, k), v| {
            (lo.min(v), hi.max(v), k + 1)
        });
        if k >= 2 {
            best = best.max(hi - lo);
        }
    }
    best
}

fn inverse_distance(at: &[usize], filled: &[(Vec<usize>, f64)]) -> f64 {
    let (mut wsum, mut vsum) = (0.0, 0.0);
    for (idx, v) in filled {
        let d2: f64 = idx
            .iter()
            .zip(at)
            .map(|(&i, &j)| (i as f64 - j as f64).powi(2))
            .sum();
        let w = 1.0 / (d2 * d2);
        wsum += w;
        vsum += w * v;
    }
    if wsum > 0.0 { vsum / wsum } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bins(name: &str, lo: f64, hi: f64, n: usize) -> Binning {
        Binning {
            name: name.into(),
            unit: "1".into(),
            lo,
            hi,
            bins: n,
        }
    }

    #[test]
    fn binning_and_means() {
        let x = bins("t", 0.0, 4.0, 4);
        assert_eq!(x.centres(), vec![0.5, 1.5, 2.5, 3.5]);
        assert_eq!(x.bin(-1.0), 0);
        assert_eq!(x.bin(3.99), 3);
        assert_eq!(x.bin(10.0), 3);
        let t = table_nd(
            "q",
            "1",
            "d",
            &[x],
            &[vec![0.2, 0.4, 3.6]],
            &[1.0, 3.0, 8.0],
        )
        .unwrap();
        assert_eq!(t.empty_cells, 2);
        assert_eq!(t.table.values[0], 2.0);
        assert_eq!(t.table.values[3], 8.0);
        assert_eq!(t.axis_ranges, vec![6.0]);
        // filled cells lie between the data
        assert!(t.table.values.iter().all(|&v| (2.0..=8.0).contains(&v)));
    }

    #[test]
    fn no_binning_is_the_mean() {
        let t = table_nd("q", "1", "d", &[], &[], &[1.0, 2.0, 6.0]).unwrap();
        assert!(t.table.axes.is_empty());
        assert_eq!(t.table.values, vec![3.0]);
        assert!(t.axis_ranges.is_empty());
    }

    #[test]
    fn two_d_fill_stays_within_the_data_and_ranges_are_per_axis() {
        let x = bins("t", 0.0, 3.0, 3);
        let y = bins("s", 0.0, 3.0, 3);
        // the value changes along t only
        let t = table_nd(
            "q",
            "1",
            "d",
            &[x, y],
            &[vec![0.5, 2.5, 0.5, 2.5], vec![0.5, 0.5, 2.5, 2.5]],
            &[1.0, 5.0, 1.0, 5.0],
        )
        .unwrap();
        assert_eq!(t.empty_cells, 5);
        assert_eq!(t.table.values[0], 1.0);
        assert_eq!(t.table.values[8], 5.0);
        assert!(t.table.values.iter().all(|&v| (1.0..=5.0).contains(&v)));
        assert_eq!(t.axis_ranges, vec![4.0, 0.0]);
        // the centre is equidistant: the mean
        assert!((t.table.values[4] - 3.0).abs() < 1e-12);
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
