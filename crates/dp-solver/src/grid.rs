//! Uniform one-dimensional grids and the Cartesian state space built from them.

use crate::error::DpError;

/// A uniform grid of `n >= 2` points from `lo` to `hi` (both included).
///
/// ```
/// use dp_solver::Grid;
/// let soc = Grid::new(0.4, 0.7, 61).unwrap();
/// assert_eq!(soc.len(), 61);
/// assert!((soc.step() - 0.005).abs() < 1e-15);
/// assert_eq!(soc.value(60), 0.7);
/// assert!(Grid::new(0.7, 0.4, 61).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    lo: f64,
    hi: f64,
    n: usize,
}

impl Grid {
    /// Creates a grid; `lo` and `hi` must be finite with `lo < hi`, and `n >= 2`.
    pub fn new(lo: f64, hi: f64, n: usize) -> Result<Self, DpError> {
        let reason = if !lo.is_finite() || !hi.is_finite() {
            Some("bounds must be finite")
        } else if lo >= hi {
            Some("lower bound must be below the upper bound")
        } else if n < 2 {
            Some("a grid needs at least 2 points")
        } else {
            None
        };
        match reason {
            Some(reason) => Err(DpError::InvalidGrid { lo, hi, n, reason }),
            None => Ok(Self { lo, hi, n }),
        }
    }

    /// Lowest grid value.
    pub fn lo(&self) -> f64 {
        self.lo
    }

    /// Highest grid value.
    pub fn hi(&self) -> f64 {
        self.hi
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: a valid grid has at least two points (present for API symmetry with `len`).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Distance between neighbouring points.
    pub fn step(&self) -> f64 {
        (self.hi - self.lo) / (self.n - 1) as f64
    }

    /// Value of point `i` (`i < len()`); the last point is exactly `hi`.
    pub fn value(&self, i: usize) -> f64 {
        if i + 1 == self.n {
            self.hi
        } else {
            self.lo + (self.hi - self.lo) * (i as f64 / (self.n - 1) as f64)
        }
    }

    /// All point values in ascending order.
    pub fn values(&self) -> Vec<f64> {
        (0..self.n).map(|i| self.value(i)).collect()
    }

    /// Whether `x` lies in `[lo, hi]`.
    pub fn contains(&self, x: f64) -> bool {
        x >= self.lo && x <= self.hi
    }
}

/// Tolerance, in units of one grid step, by which a point may lie outside the grid box and still
/// count as inside (it is clamped). Absorbs rounding in dynamics that land exactly on the boundary.
pub(crate) const BOX_TOLERANCE_STEPS: f64 = 1e-9;

/// The Cartesian product of `NX` state grids, flattened with dimension 0 fastest.
///
/// A *row* is the set of states that share all coordinates except dimension 0; row `r` holds the
/// flat states `r * len(0) .. (r + 1) * len(0)`.
#[derive(Debug, Clone)]
pub struct StateSpace<const NX: usize> {
    grids: [Grid; NX],
    strides: [usize; NX],
    len: usize,
}

impl<const NX: usize> StateSpace<NX> {
    /// Builds the state space of the given grids.
    pub fn new(grids: [Grid; NX]) -> Self {
        let mut strides = [0usize; NX];
        let mut len = 1usize;
        for d in 0..NX {
            strides[d] = len;
            len *= grids[d].len();
        }
        Self {
            grids,
            strides,
            len,
        }
    }

    /// The grid of each dimension.
    pub fn grids(&self) -> &[Grid; NX] {
        &self.grids
    }

    /// Number of grid states (product of the grid lengths).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: every grid has at least two points.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Number of rows (`len() / grids[0].len()`).
    pub fn rows(&self) -> usize {
        self.len / self.grids[0].len()
    }

    /// Flat index of a multi-index.
    pub fn flat(&self, index: &[usize; NX]) -> usize {
        (0..NX).map(|d| index[d] * self.strides[d]).sum()
    }

    /// Multi-index of a flat index.
    pub fn unflatten(&self, mut flat: usize) -> [usize; NX] {
        let mut index = [0usize; NX];
        for (slot, grid) in index.iter_mut().zip(&self.grids) {
            *slot = flat % grid.len();
            flat /= grid.len();
        }
        index
    }

    /// State values of a flat index.
    pub fn state(&self, flat: usize) -> [f64; NX] {
        let index = self.unflatten(flat);
        let mut x = [0.0; NX];
        for d in 0..NX {
            x[d] = self.grids[d].value(index[d]);
        }
        x
    }

    /// Values of dimensions `1..NX` shared by row `r` (entry 0 is set to 0 and unused).
    pub fn row_rest(&self, row: usize) -> [f64; NX] {
        let mut x = self.state(row * self.grids[0].len());
        x[0] = 0.0;
        x
    }

    /// Whether `x` lies inside the grid box up to the box tolerance.
    pub fn contains(&self, x: &[f64; NX]) -> bool {
        (0..NX).all(|d| {
            let g = &self.grids[d];
            let t = (x[d] - g.lo()) / g.step();
            t >= -BOX_TOLERANCE_STEPS && t <= (g.len() - 1) as f64 + BOX_TOLERANCE_STEPS
        })
    }

    /// Multilinear interpolation of a value field (one value per flat state) at `x`,
    /// clamping `x` into the grid box. Used off the hot path (forward pass, reporting).
    pub fn interpolate(&self, values: &[f64], x: &[f64; NX]) -> f64 {
        let mut base = 0usize;
        let mut weight = [0.0; NX];
        for d in 0..NX {
            let g = &self.grids[d];
            let last = (g.len() - 1) as f64;
            let t = ((x[d] - g.lo()) / g.step()).clamp(0.0, last);
            let i = (t as usize).min(g.len() - 2);
            weight[d] = t - i as f64;
            base += i * self.strides[d];
        }
        corner_sum(values, base, &weight, &self.strides)
    }
}

/// The multilinear interpolation in one cell: the sum over its `2^dims` corners of the value at
/// the corner times the product of the weights `w_d` (upper side) or `1 - w_d` (lower side), with
/// `base` the cell's first state, `strides` the state strides of the dimensions of `weight`, and
/// corners of weight 0 skipped (they may lie outside the field).
#[inline]
pub(crate) fn corner_sum(values: &[f64], base: usize, weight: &[f64], strides: &[usize]) -> f64 {
    let mut sum = 0.0;
    for corner in 0..(1usize << weight.len()) {
        let mut w = 1.0;
        let mut offset = 0usize;
        for (d, (wd, stride)) in weight.iter().zip(strides).enumerate() {
            if corner >> d & 1 == 1 {
                w *= wd;
                offset += stride;
            } else {
                w *= 1.0 - wd;
            }
        }
        if w != 0.0 {
            sum += w * values[base + offset];
        }
    }
    sum
}
