//! One lookup table: named axes with breakpoints, values on the grid, clamped multilinear
//! interpolation.

use serde::{Deserialize, Serialize};

use crate::error::{EvalError, TableError, TableProblem};

/// Most axes a table may have. The thesis tables have 1 or 2; a lookup visits up to 2^n grid
/// points, so the limit also bounds the cost of one evaluation.
pub const MAX_AXES: usize = 8;

/// One axis of a table: the quantity it spans and its breakpoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// Name of the input quantity, e.g. `torque_demand`; unique within the table.
    pub name: String,
    /// Unit of the breakpoints, e.g. `N*m`; `1` for dimensionless.
    pub unit: String,
    /// Grid points, strictly increasing and finite, at least 2.
    pub breakpoints: Vec<f64>,
}

impl Axis {
    /// An axis (not validated on its own; [`Table::new`] validates it).
    pub fn new(name: impl Into<String>, unit: impl Into<String>, breakpoints: Vec<f64>) -> Self {
        Axis {
            name: name.into(),
            unit: unit.into(),
            breakpoints,
        }
    }

    fn check(&self, index: usize) -> Result<(), TableProblem> {
        if self.name.trim().is_empty() {
            return Err(TableProblem::EmptyAxisName { index });
        }
        if self.breakpoints.len() < 2 {
            return Err(TableProblem::TooFewBreakpoints {
                axis: self.name.clone(),
                count: self.breakpoints.len(),
            });
        }
        for (index, &value) in self.breakpoints.iter().enumerate() {
            if !value.is_finite() {
                return Err(TableProblem::NonFiniteBreakpoint {
                    axis: self.name.clone(),
                    index,
                    value,
                });
            }
        }
        for (index, pair) in self.breakpoints.windows(2).enumerate() {
            if pair[1] <= pair[0] {
                return Err(TableProblem::BreakpointsNotIncreasing {
                    axis: self.name.clone(),
                    index: index + 1,
                    previous: pair[0],
                    value: pair[1],
                });
            }
        }
        Ok(())
    }

    /// Where `x` falls on this axis ([`bracket`] of its breakpoints).
    fn cell(&self, x: f64) -> Option<(usize, f64)> {
        bracket(&self.breakpoints, x)
    }
}

/// Where `x` falls on strictly increasing `points`: the lower index and the weight of the next
/// point, in [0, 1). Outside the range the end point holds (weight 0); NaN gives the first
/// point. `None` for no points. The one bracketing of the tables and of the drive cycles
/// (hev-physics).
///
/// ```
/// use hev_tables::bracket;
/// let points = [0.0, 1.0, 3.0];
/// assert_eq!(bracket(&points, 2.0), Some((1, 0.5)));
/// assert_eq!(bracket(&points, -1.0), Some((0, 0.0)));
/// assert_eq!(bracket(&points, 5.0), Some((2, 0.0)));
/// assert_eq!(bracket(&points, f64::NAN), Some((0, 0.0)));
/// assert_eq!(bracket(&[], 5.0), None);
/// ```
#[inline]
pub fn bracket(points: &[f64], x: f64) -> Option<(usize, f64)> {
    let last = points.len().checked_sub(1)?;
    if last == 0 || x <= points[0] {
        return Some((0, 0.0));
    }
    if x >= points[last] {
        return Some((last, 0.0));
    }
    // points[0] < x < points[last], so the first point above x is in 1..=last (the clamp only
    // matters for hand-built, unsorted points).
    let upper = points.partition_point(|&p| p <= x).clamp(1, last);
    let lower = upper - 1;
    let span = points[upper] - points[lower];
    let weight = (x - points[lower]) / span;
    Some((lower, if weight > 0.0 { weight } else { 0.0 }))
}

/// A lookup table: a quantity tabulated over one or more axes.
///
/// `values` is row-major with the last axis fastest: for axes of lengths `n0, n1`, the value at
/// `(i0, i1)` is `values[i0 * n1 + i1]`.
///
/// ```
/// use hev_tables::{Axis, Table};
/// let table = Table::new(
///     "soc_desired",
///     "1",
///     "desired SOC by torque demand",
///     vec![Axis::new("torque_demand", "N*m", vec![0.0, 100.0, 200.0])],
///     vec![0.6, 0.55, 0.45],
/// )?;
/// assert_eq!(table.eval_1d(50.0), 0.575);
/// assert_eq!(table.eval_1d(-10.0), 0.6); // clamped below the first breakpoint
/// # Ok::<(), hev_tables::TableError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Name of the tabulated quantity, e.g. `soc_desired`.
    pub quantity: String,
    /// Unit of the values; `1` for dimensionless.
    pub unit: String,
    /// One sentence: what the table is and where it comes from.
    pub description: String,
    /// The axes, in the order of the coordinates passed to [`Table::eval`].
    pub axes: Vec<Axis>,
    /// The values on the grid, row-major, last axis fastest.
    pub values: Vec<f64>,
}

impl Table {
    /// A validated table (see [`Table::check`] for the rules).
    ///
    /// An invalid table gives [`TableError::InvalidTable`] with file `(in memory)` and the
    /// quantity as the table name.
    pub fn new(
        quantity: impl Into<String>,
        unit: impl Into<String>,
        description: impl Into<String>,
        axes: Vec<Axis>,
        values: Vec<f64>,
    ) -> Result<Self, TableError> {
        let table = Table {
            quantity: quantity.into(),
            unit: unit.into(),
            description: description.into(),
            axes,
            values,
        };
        table.check().map_err(|problem| TableError::InvalidTable {
            file: "(in memory)".to_owned(),
            table: table.quantity.clone(),
            problem,
        })?;
        Ok(table)
    }

    /// Checks the table: 0 to [`MAX_AXES`] axes with distinct non-empty names, each with at
    /// least 2 finite, strictly increasing breakpoints; as many values as the product of the
    /// axis lengths (1 for a table without axes, a constant), all finite. Returns the first
    /// problem found. (Format version 1 files may not hold a table without axes.)
    pub fn check(&self) -> Result<(), TableProblem> {
        if self.axes.len() > MAX_AXES {
            return Err(TableProblem::TooManyAxes {
                count: self.axes.len(),
                max: MAX_AXES,
            });
        }
        for (index, axis) in self.axes.iter().enumerate() {
            axis.check(index)?;
            if self.axes[..index].iter().any(|a| a.name == axis.name) {
                return Err(TableProblem::DuplicateAxis {
                    axis: axis.name.clone(),
                });
            }
        }
        let shape = self.shape_text();
        let expected = self
            .axes
            .iter()
            .try_fold(1usize, |product, axis| {
                product.checked_mul(axis.breakpoints.len())
            })
            .ok_or_else(|| TableProblem::ValueCountOverflow {
                shape: shape.clone(),
            })?;
        if self.values.len() != expected {
            return Err(TableProblem::ValueCount {
                expected,
                found: self.values.len(),
                shape,
            });
        }
        if let Some((index, &value)) = self.values.iter().enumerate().find(|(_, v)| !v.is_finite())
        {
            return Err(TableProblem::NonFiniteValue { index, value });
        }
        Ok(())
    }

    fn shape_text(&self) -> String {
        self.axes
            .iter()
            .map(|axis| axis.breakpoints.len().to_string())
            .collect::<Vec<_>>()
            .join(" x ")
    }

    /// Number of axes.
    pub fn ndim(&self) -> usize {
        self.axes.len()
    }

    /// The axis names, in coordinate order.
    pub fn axis_names(&self) -> Vec<&str> {
        self.axes.iter().map(|axis| axis.name.as_str()).collect()
    }

    /// The value at grid point `indices` (one index per axis), or `None` when out of range.
    pub fn value_at(&self, indices: &[usize]) -> Option<f64> {
        if indices.len() != self.axes.len() {
            return None;
        }
        let mut offset = 0usize;
        for (axis, &index) in self.axes.iter().zip(indices) {
            if index >= axis.breakpoints.len() {
                return None;
            }
            offset = offset
                .checked_mul(axis.breakpoints.len())?
                .checked_add(index)?;
        }
        self.values.get(offset).copied()
    }

    /// Clamped multilinear interpolation at the point `x` (one coordinate per axis, in axis
    /// order).
    ///
    /// - Between breakpoints: linear along each axis (bilinear for 2 axes, trilinear for 3).
    /// - At a breakpoint: exactly the stored value.
    /// - Outside an axis's range (including ±infinity): the end breakpoint's value holds.
    /// - The result lies within the smallest and largest of the values around `x`.
    /// - NaN if a coordinate is NaN or `x` has the wrong length; use [`Table::try_eval`] to get
    ///   an error instead.
    ///
    /// ```
    /// use hev_tables::{Axis, Table};
    /// let table = Table::new(
    ///     "slip_desired",
    ///     "1",
    ///     "desired slip by torque demand and SOC",
    ///     vec![
    ///         Axis::new("torque_demand", "N*m", vec![0.0, 100.0]),
    ///         Axis::new("soc", "1", vec![0.4, 0.5, 0.7]),
    ///     ],
    ///     vec![
    ///         0.00, 0.01, 0.02, // torque_demand = 0
    ///         0.02, 0.03, 0.04, // torque_demand = 100
    ///     ],
    /// )?;
    /// assert_eq!(table.eval(&[100.0, 0.5]), 0.03);
    /// assert!((table.eval(&[50.0, 0.6]) - 0.025).abs() < 1e-12);
    /// assert_eq!(table.eval(&[1e9, 0.0]), 0.02);
    /// assert!(table.eval(&[f64::NAN, 0.5]).is_nan());
    /// assert!(table.eval(&[50.0]).is_nan());
    /// # Ok::<(), hev_tables::TableError>(())
    /// ```
    pub fn eval(&self, x: &[f64]) -> f64 {
        if x.len() != self.axes.len() || x.iter().any(|c| c.is_nan()) {
            return f64::NAN;
        }
        if self.axes.is_empty() {
            return self.values.first().copied().unwrap_or(f64::NAN);
        }
        // On the stack for every checked table (`eval` runs at every control step); only a
        // hand-built table with more than MAX_AXES axes needs the heap.
        let n = self.axes.len();
        let mut stack = [(0usize, 0.0f64); MAX_AXES];
        let mut heap = Vec::new();
        let cells: &mut [(usize, f64)] = if n <= MAX_AXES {
            &mut stack[..n]
        } else {
            heap.resize(n, (0, 0.0));
            &mut heap
        };
        for ((axis, &coordinate), cell) in self.axes.iter().zip(x).zip(cells.iter_mut()) {
            match axis.cell(coordinate) {
                Some(found) => *cell = found,
                None => return f64::NAN,
            }
        }
        // One and two axes (the controller's tables) without the recursion: the same
        // interpolations in the same order as `blend`.
        let value = |i: usize| self.values.get(i).copied().unwrap_or(f64::NAN);
        let along = |start: usize, weight: f64| {
            let low = value(start);
            if weight == 0.0 {
                low
            } else {
                lerp_bounded(low, value(start + 1), weight)
            }
        };
        match *cells {
            [(i0, w0)] => along(i0, w0),
            [(i0, w0), (i1, w1)] => {
                // (saturating as in `blend`, for hand-built tables)
                let n1 = self.axes[1].breakpoints.len();
                let row = |i: usize| i.saturating_mul(n1).saturating_add(i1);
                let low = along(row(i0), w1);
                if w0 == 0.0 {
                    low
                } else {
                    lerp_bounded(low, along(row(i0 + 1), w1), w0)
                }
            }
            _ => self.blend(cells, 0, 0),
        }
    }

    /// Interpolates along axes `axis..` inside the block of `values` starting at `offset`,
    /// reducing one axis at a time so each step is a convex combination of two numbers.
    fn blend(&self, cells: &[(usize, f64)], axis: usize, offset: usize) -> f64 {
        let (Some(&(index, weight)), Some(current)) = (cells.get(axis), self.axes.get(axis)) else {
            return self.values.get(offset).copied().unwrap_or(f64::NAN);
        };
        let length = current.breakpoints.len();
        // Offset arithmetic cannot overflow for a checked table; saturate for hand-built ones.
        let position = |i: usize| offset.saturating_mul(length).saturating_add(i);
        let low = self.blend(cells, axis + 1, position(index));
        if weight == 0.0 {
            return low;
        }
        let high = self.blend(cells, axis + 1, position(index + 1));
        lerp_bounded(low, high, weight)
    }

    /// Like [`Table::eval`], but a NaN coordinate or a wrong number of coordinates is an error.
    ///
    /// ```
    /// use hev_tables::{Axis, EvalError, Table};
    /// let table = Table::new("y", "1", "ramp", vec![Axis::new("x", "1", vec![0.0, 1.0])], vec![0.0, 2.0])?;
    /// assert_eq!(table.try_eval(&[0.25]), Ok(0.5));
    /// assert!(matches!(table.try_eval(&[f64::NAN]), Err(EvalError::NanCoordinate { .. })));
    /// assert!(matches!(table.try_eval(&[0.0, 1.0]), Err(EvalError::WrongDimension { .. })));
    /// # Ok::<(), hev_tables::TableError>(())
    /// ```
    pub fn try_eval(&self, x: &[f64]) -> Result<f64, EvalError> {
        if x.len() != self.axes.len() {
            return Err(EvalError::WrongDimension {
                quantity: self.quantity.clone(),
                expected: self.axes.len(),
                found: x.len(),
            });
        }
        if let Some((axis, _)) = self.axes.iter().zip(x).find(|(_, c)| c.is_nan()) {
            return Err(EvalError::NanCoordinate {
                quantity: self.quantity.clone(),
                axis: axis.name.clone(),
            });
        }
        Ok(self.eval(x))
    }

    /// [`Table::eval`] for a 1-axis table (NaN for any other).
    pub fn eval_1d(&self, x: f64) -> f64 {
        self.eval(&[x])
    }

    /// [`Table::eval`] for a 2-axis table (NaN for any other).
    pub fn eval_2d(&self, x0: f64, x1: f64) -> f64 {
        self.eval(&[x0, x1])
    }
}

/// `low + weight * (high - low)`, kept within [min(low, high), max(low, high)] so rounding can
/// never take an interpolated value outside its neighbours.
fn lerp_bounded(low: f64, high: f64, weight: f64) -> f64 {
    let value = low + weight * (high - low);
    let (min, max) = if low <= high {
        (low, high)
    } else {
        (high, low)
    };
    if value < min {
        min
    } else if value > max {
        max
    } else {
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn table(axes: Vec<Vec<f64>>) -> Table {
        let n: usize = axes.iter().map(Vec::len).product();
        let values = (0..n)
            .map(|i| ((i * 7919) % 101) as f64 * 0.37 - 11.0)
            .collect();
        let axes = axes
            .into_iter()
            .enumerate()
            .map(|(k, points)| Axis::new(format!("x{k}"), "1", points))
            .collect();
        Table::new("y", "1", "test", axes, values).unwrap()
    }

    proptest! {
        /// The one- and two-axis paths of `eval` give exactly what the general recursion does.
        #[test]
        fn short_paths_equal_the_recursion(x0 in -1.0f64..12.0, x1 in -1.0f64..6.0) {
            for t in [
                table(vec![vec![0.0, 1.0, 2.5, 4.0, 10.0]]),
                table(vec![vec![0.0, 1.0, 2.5, 4.0, 10.0], vec![0.0, 0.5, 3.0, 5.0]]),
            ] {
                let x = [x0, x1];
                let x = &x[..t.axes.len()];
                let cells: Vec<(usize, f64)> =
                    t.axes.iter().zip(x).map(|(a, &c)| a.cell(c).unwrap()).collect();
                let general = t.blend(&cells, 0, 0);
                prop_assert_eq!(t.eval(x).to_bits(), general.to_bits());
            }
        }
    }
}
