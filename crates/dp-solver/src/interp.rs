//! Cost-to-go and level-set interpolation used in the hot loops.
//!
//! The value field of stage `k + 1` is re-laid out once per stage as *cells*: for every grid cell
//! the `2^NX` corner values are stored contiguously, so one lookup costs one bounds check and the
//! corner reads are statically in range.

use crate::grid::{BOX_TOLERANCE_STEPS, Grid, StateSpace, corner_sum};
use crate::problem::Window;

/// Location of a point in the cell layout: cell index and per-dimension weights in `[0, 1]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Location<const NX: usize> {
    pub cell: usize,
    pub weight: [f64; NX],
}

/// Geometry shared by all cell fields of one state space.
#[derive(Debug, Clone)]
pub(crate) struct CellGeometry<const NX: usize> {
    lo: [f64; NX],
    hi: [f64; NX],
    inv_step: [f64; NX],
    last: [f64; NX],
    max_cell: [i32; NX],
    cell_stride: [usize; NX],
    state_stride: [usize; NX],
    dims: [usize; NX],
    cells: usize,
}

impl<const NX: usize> CellGeometry<NX> {
    pub fn new(space: &StateSpace<NX>) -> Self {
        let grids = space.grids();
        let mut cell_stride = [0usize; NX];
        let mut state_stride = [0usize; NX];
        let mut cells = 1usize;
        let mut states = 1usize;
        for d in 0..NX {
            cell_stride[d] = cells;
            state_stride[d] = states;
            cells *= grids[d].len() - 1;
            states *= grids[d].len();
        }
        Self {
            lo: std::array::from_fn(|d| grids[d].lo()),
            hi: std::array::from_fn(|d| grids[d].hi()),
            inv_step: std::array::from_fn(|d| 1.0 / grids[d].step()),
            last: std::array::from_fn(|d| (grids[d].len() - 1) as f64),
            max_cell: std::array::from_fn(|d| (grids[d].len() - 2) as i32),
            cell_stride,
            state_stride,
            dims: std::array::from_fn(|d| grids[d].len()),
            cells,
        }
    }

    /// Number of `f64` a cell field needs.
    pub fn field_len(&self) -> usize {
        self.cells << NX
    }

    /// Calls `f(state, weight)` for the `2^NX` grid states whose values the multilinear
    /// interpolation at `at` combines (the rows of the interpolation matrix, as
    /// [`cell_value`] applies them; weights sum to 1).
    pub fn for_each_corner(&self, at: &Location<NX>, mut f: impl FnMut(usize, f64)) {
        let mut base = 0usize;
        for d in 0..NX {
            base += at.cell / self.cell_stride[d] % (self.dims[d] - 1) * self.state_stride[d];
        }
        for corner in 0..(1usize << NX) {
            let mut state = base;
            let mut weight = 1.0;
            for d in 0..NX {
                if corner >> d & 1 == 1 {
                    state += self.state_stride[d];
                    weight *= at.weight[d];
                } else {
                    weight *= 1.0 - at.weight[d];
                }
            }
            f(state, weight);
        }
    }

    /// Re-lays a per-state value field out as cells.
    #[inline]
    pub fn fill(&self, values: &[f64], cells: &mut Vec<f64>) {
        cells.clear();
        cells.reserve(self.field_len());
        let mut index = [0usize; NX];
        for _ in 0..self.cells {
            let base: usize = (0..NX).map(|d| index[d] * self.state_stride[d]).sum();
            for corner in 0..(1usize << NX) {
                let offset: usize = (0..NX)
                    .filter(|d| corner >> d & 1 == 1)
                    .map(|d| self.state_stride[d])
                    .sum();
                cells.push(values[base + offset]);
            }
            // Advance the cell multi-index, dimension 0 fastest.
            for (slot, dim) in index.iter_mut().zip(&self.dims) {
                *slot += 1;
                if *slot < dim - 1 {
                    break;
                }
                *slot = 0;
            }
        }
    }

    /// Dimension-0 lookup table of `values` at fixed coordinates `rest[1..]`: entry `j` holds
    /// `[S_j, S_{j+1} - S_j]` where `S_j` interpolates `values` at (grid point `j` of dimension 0,
    /// `rest[1..]`), and the last entry is `[S_last, 0]`, so `S(t) = a + (t - j) b` for
    /// `j <= t < j + 1` and `t = last` needs no clamp. With `sentinels`, `[INF, 0]` entries are
    /// added before and after (index shifted by one) for points outside the box.
    /// Returns `false` if `rest` lies outside the box in some dimension `>= 1`.
    pub fn slice(
        &self,
        values: &[f64],
        rest: &[f64; NX],
        sentinels: bool,
        table: &mut Vec<[f64; 2]>,
    ) -> bool {
        let Some(at) = self.slice_at(rest) else {
            return false;
        };
        let n0 = self.dims[0];
        table.clear();
        table.reserve(n0 + 2);
        if sentinels {
            table.push([f64::INFINITY, 0.0]);
        }
        let mut previous = at.value(values, 0);
        for j in 1..n0 {
            let current = at.value(values, j);
            table.push([previous, current - previous]);
            previous = current;
        }
        table.push([previous, 0.0]);
        if sentinels {
            table.push([f64::INFINITY, 0.0]);
        }
        true
    }

    /// Entry `entry` alone of the table [`CellGeometry::slice`] builds without sentinels, the same
    /// bits (for a single state, which reads one entry of each table); `None` outside the box.
    pub fn slice_entry(&self, values: &[f64], rest: &[f64; NX], entry: usize) -> Option<[f64; 2]> {
        let at = self.slice_at(rest)?;
        let value = at.value(values, entry);
        Some(if entry + 1 < self.dims[0] {
            [value, at.value(values, entry + 1) - value]
        } else {
            [value, 0.0]
        })
    }

    /// Where the dimension-0 tables at `rest[1..]` read `values`; `None` outside the box.
    fn slice_at(&self, rest: &[f64; NX]) -> Option<SliceAt<'_, NX>> {
        let mut base = 0usize;
        let mut weight = [0.0; NX];
        for d in 1..NX {
            let t = (rest[d] - self.lo[d]) * self.inv_step[d];
            if !(t >= -BOX_TOLERANCE_STEPS && t <= self.last[d] + BOX_TOLERANCE_STEPS) {
                return None;
            }
            let t = t.max(0.0).min(self.last[d]);
            let i = (t as i32).min(self.max_cell[d]);
            weight[d] = t - f64::from(i);
            base += i as usize * self.state_stride[d];
        }
        Some(SliceAt {
            geometry: self,
            base,
            weight,
        })
    }

    /// Grid parameters of dimension 0: (lo, hi, 1/step, last index).
    pub fn axis0(&self) -> (f64, f64, f64, f64) {
        (self.lo[0], self.hi[0], self.inv_step[0], self.last[0])
    }

    /// Locates `y` after clamping it into the box and reports whether it lay inside the box (up
    /// to the box tolerance) and whether a coordinate was NaN. Branch-free, for the hot loop.
    #[inline(always)]
    pub fn locate(&self, y: &[f64; NX]) -> (Location<NX>, bool, bool) {
        let mut cell = 0usize;
        let mut weight = [0.0; NX];
        let mut inside = true;
        let mut nan = false;
        for d in 0..NX {
            let t = (y[d] - self.lo[d]) * self.inv_step[d];
            inside &= (t >= -BOX_TOLERANCE_STEPS) & (t <= self.last[d] + BOX_TOLERANCE_STEPS);
            nan |= t.is_nan();
            // `max` maps NaN to 0, so the index stays valid; the flags carry the verdict.
            let t = t.max(0.0).min(self.last[d]);
            // `t` is in [0, last]: truncation is a floor. The i32 round trip is much cheaper
            // than a usize one on x86-64 (no native unsigned 64-bit conversion).
            let i = (t as i32).min(self.max_cell[d]);
            weight[d] = t - f64::from(i);
            cell += i as usize * self.cell_stride[d];
        }
        (Location { cell, weight }, inside, nan)
    }

    /// Locates `y` after clamping it into the box; also returns the max-norm distance by which
    /// `y` lies outside the box (0 inside). `y` must not be NaN.
    #[inline(always)]
    pub fn locate_clamped(&self, y: &[f64; NX]) -> (Location<NX>, f64) {
        let mut cell = 0usize;
        let mut weight = [0.0; NX];
        let mut outside = 0.0f64;
        for d in 0..NX {
            outside = outside.max(self.lo[d] - y[d]).max(y[d] - self.hi[d]);
            let t = ((y[d] - self.lo[d]) * self.inv_step[d])
                .max(0.0)
                .min(self.last[d]);
            let i = (t as i32).min(self.max_cell[d]);
            weight[d] = t - f64::from(i);
            cell += i as usize * self.cell_stride[d];
        }
        (Location { cell, weight }, outside)
    }
}

/// The fixed coordinates of a dimension-0 table: the first state of their cell and their weights
/// in dimensions 1.. (see [`CellGeometry::slice`]).
struct SliceAt<'a, const NX: usize> {
    geometry: &'a CellGeometry<NX>,
    base: usize,
    weight: [f64; NX],
}

impl<const NX: usize> SliceAt<'_, NX> {
    /// `values` interpolated at grid point `j` of dimension 0 and the fixed coordinates.
    #[inline]
    fn value(&self, values: &[f64], j: usize) -> f64 {
        // One dimension: the value itself (the corner sum would turn -0.0 into 0.0).
        if NX == 1 {
            return values[j];
        }
        let strides = &self.geometry.state_stride[1..];
        corner_sum(values, self.base + j, &self.weight[1..], strides)
    }
}

/// Multilinear interpolation of one cell field at a location.
#[inline(always)]
pub(crate) fn cell_value<const NX: usize>(cells: &[f64], at: &Location<NX>) -> f64 {
    let corners = &cells[at.cell << NX..][..1 << NX];
    let w = &at.weight;
    match NX {
        1 => corners[0] + w[0] * (corners[1] - corners[0]),
        2 => {
            let low = corners[0] + w[0] * (corners[1] - corners[0]);
            let high = corners[2] + w[0] * (corners[3] - corners[2]);
            low + w[1] * (high - low)
        }
        _ => {
            let mut sum = 0.0;
            for (corner, value) in corners.iter().enumerate() {
                let mut p = 1.0;
                for (d, wd) in w.iter().enumerate() {
                    p *= if corner >> d & 1 == 1 { *wd } else { 1.0 - *wd };
                }
                sum += p * value;
            }
            sum
        }
    }
}

/// The cell layout of a per-state field, built on first use: the row fast paths read the field
/// itself through dimension-0 tables, so a stage whose rows all take them never builds it.
pub(crate) struct LazyCells<'a, const NX: usize> {
    geometry: &'a CellGeometry<NX>,
    values: &'a [f64],
    cells: std::sync::OnceLock<Vec<f64>>,
}

impl<'a, const NX: usize> LazyCells<'a, NX> {
    pub fn new(geometry: &'a CellGeometry<NX>, values: &'a [f64]) -> Self {
        Self {
            geometry,
            values,
            cells: std::sync::OnceLock::new(),
        }
    }

    /// The cell layout ([`CellGeometry::fill`]).
    #[inline]
    pub fn get(&self) -> &[f64] {
        self.cells.get_or_init(|| {
            let mut cells = Vec::new();
            self.geometry.fill(self.values, &mut cells);
            cells
        })
    }
}

/// Result of asking a field for a dimension-0 lookup table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SliceOutcome {
    /// The table was built.
    Built,
    /// The fixed coordinates lie outside the grid box: every such next state is infeasible.
    Outside,
    /// The field offers no table; evaluate point by point.
    Unsupported,
}

/// The cost-to-go of stage `k + 1` as seen from stage `k`: `INFINITY` for an infeasible next
/// state, `NaN` for a NaN next state.
pub(crate) trait NextCost<const NX: usize>: Sync {
    fn eval(&self, y: &[f64; NX]) -> f64;

    /// Builds the dimension-0 lookup table of next states whose dimensions `1..NX` equal `rest`
    /// (see [`CellGeometry::slice`], with sentinels).
    fn slice(&self, _rest: &[f64; NX], _table: &mut Vec<[f64; 2]>) -> SliceOutcome {
        SliceOutcome::Unsupported
    }

    /// `eval` of every next state of a row whose dimensions `1..NX` do not matter, given the
    /// next values of dimension 0, into `out` (`index` is a buffer of the same length); `false`
    /// if this cost does not support it.
    fn eval_dim0_row(&self, _next0: &[f64], _index: &mut [u32], _out: &mut [f64]) -> bool {
        false
    }
}

/// Adding 1.5 * 2^52 rounds a small non-negative `f64` to an integer that then sits in the low
/// mantissa bits: a float-to-index conversion without the saturating scalar `as` cast, so the
/// loop around it vectorises.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

/// Splits a table position `s >= 0` into `floor(s)` as an entry index and the weight
/// `s - floor(s)` in `[0, 1)`. Rounding `s - 0.5` to nearest gives the floor except at exact
/// integers rounded down by ties-to-even, which the carry corrects.
#[inline(always)]
pub(crate) fn split_position(s: f64) -> (u32, f64) {
    let rounded = (s - 0.5) + ROUND_MAGIC;
    let entry = rounded - ROUND_MAGIC;
    let carry = s - entry >= 1.0;
    let entry = if carry { entry + 1.0 } else { entry };
    (
        (rounded.to_bits() as u32).wrapping_add(u32::from(carry)),
        s - entry,
    )
}

/// `LineCost::eval_row_selecting`'s mark of a state not between two inner grid points.
const NOT_BETWEEN: u32 = u32::MAX;

/// Plain multilinear interpolation on the grid; next states outside the box are infeasible.
pub(crate) struct CellCost<'a, const NX: usize> {
    pub geometry: &'a CellGeometry<NX>,
    pub cells: &'a LazyCells<'a, NX>,
    /// The same field per state (for row slices).
    pub values: &'a [f64],
}

impl<const NX: usize> NextCost<NX> for CellCost<'_, NX> {
    #[inline(always)]
    fn eval(&self, y: &[f64; NX]) -> f64 {
        let (at, inside, nan) = self.geometry.locate(y);
        let value = cell_value(self.cells.get(), &at);
        if inside {
            value
        } else if nan {
            f64::NAN
        } else {
            f64::INFINITY
        }
    }

    fn slice(&self, rest: &[f64; NX], table: &mut Vec<[f64; 2]>) -> SliceOutcome {
        if self.geometry.slice(self.values, rest, true, table) {
            SliceOutcome::Built
        } else {
            SliceOutcome::Outside
        }
    }
}

/// One point of a boundary line: state, cost-to-go along the line, and the optimal input there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LinePoint {
    pub x: f64,
    pub cost: f64,
}

/// Cost-to-go of stage `k + 1` for the boundary-line method (one state): infeasible outside the
/// lines; between a line and the nearest grid point strictly inside, linear between the line value
/// and that grid value; elsewhere the usual grid interpolation.
pub(crate) struct LineCost<'a> {
    values: &'a [f64],
    grid: Grid,
    inv_step: f64,
    lower: LinePoint,
    upper: LinePoint,
    /// First grid index strictly above the lower line and last strictly below the upper line,
    /// if any grid point lies strictly between the lines.
    inner: Option<(usize, usize)>,
    tolerance: f64,
}

impl<'a> LineCost<'a> {
    pub fn new(values: &'a [f64], grid: Grid, lower: LinePoint, upper: LinePoint) -> Self {
        let n = grid.len();
        let first = (0..n).find(|&i| grid.value(i) > lower.x);
        let last = (0..n).rev().find(|&i| grid.value(i) < upper.x);
        let inner = match (first, last) {
            (Some(a), Some(b)) if a <= b => Some((a, b)),
            _ => None,
        };
        Self {
            values,
            grid,
            inv_step: 1.0 / grid.step(),
            lower,
            upper,
            inner,
            tolerance: BOX_TOLERANCE_STEPS * grid.step(),
        }
    }

    fn grid_x(&self, i: usize) -> f64 {
        self.grid.value(i)
    }

    /// Linear interpolation between the line points and the nearest inner grid values of any
    /// per-state field that has values at the line points (cost-to-go, or an input map).
    #[inline(always)]
    pub fn interpolate_field(
        &self,
        field: &[f64],
        lower_value: f64,
        upper_value: f64,
        y: f64,
    ) -> f64 {
        let (a, b) = (self.lower.x, self.upper.x);
        let y = y.max(a).min(b);
        match self.inner {
            None => {
                if b > a {
                    lower_value + (y - a) / (b - a) * (upper_value - lower_value)
                } else {
                    lower_value
                }
            }
            Some((first, last)) => {
                let x_first = self.grid_x(first);
                let x_last = self.grid_x(last);
                if y < x_first {
                    let span = x_first - a;
                    if span > 0.0 {
                        lower_value + (y - a) / span * (field[first] - lower_value)
                    } else {
                        field[first]
                    }
                } else if y > x_last {
                    let span = b - x_last;
                    if span > 0.0 {
                        field[last] + (y - x_last) / span * (upper_value - field[last])
                    } else {
                        field[last]
                    }
                } else {
                    let t = ((y - self.grid.lo()) * self.inv_step)
                        .max(first as f64)
                        .min(last as f64);
                    let i = (t as usize).min(last);
                    if i == last {
                        field[last]
                    } else {
                        let w = t - i as f64;
                        field[i] + w * (field[i + 1] - field[i])
                    }
                }
            }
        }
    }

    /// Whether `y` lies between the lines (up to the tolerance).
    #[inline(always)]
    pub fn inside(&self, y: f64) -> bool {
        y >= self.lower.x - self.tolerance && y <= self.upper.x + self.tolerance
    }
}

impl LineCost<'_> {
    /// [`NextCost::eval`] of every `y` in `next0`, the same bits, without a branch per state:
    /// every case of `interpolate_field` is computed and the right one selected, so that the
    /// loop vectorises (the state-by-state version branches on each comparison).
    #[inline(always)]
    fn eval_row_selecting(&self, next0: &[f64], index: &mut [u32], out: &mut [f64]) {
        let (a, b) = (self.lower.x, self.upper.x);
        let (lower_cost, upper_cost) = (self.lower.cost, self.upper.cost);
        let (inside_lo, inside_hi) = (a - self.tolerance, b + self.tolerance);
        let outside = |y: f64| if y.is_nan() { f64::NAN } else { f64::INFINITY };
        let Some((first, last)) = self.inner else {
            for (o, &y) in out.iter_mut().zip(next0) {
                let yc = y.max(a).min(b);
                let value = if b > a {
                    lower_cost + (yc - a) / (b - a) * (upper_cost - lower_cost)
                } else {
                    lower_cost
                };
                let inside = (y >= inside_lo) & (y <= inside_hi);
                *o = if inside { value } else { outside(y) };
            }
            return;
        };
        let field = &self.values[..=last];
        let (x_first, x_last) = (self.grid_x(first), self.grid_x(last));
        let (value_first, value_last) = (field[first], field[last]);
        let (span_lower, span_upper) = (x_first - a, b - x_last);
        let (grid_lo, inv_step) = (self.grid.lo(), self.inv_step);
        let (first_f, last_f) = (first as f64, last as f64);
        // First pass, no memory gather: the value of states outside the inner grid points, and
        // for those between them the grid interval (in `index`) and the weight (in `out`).
        let states = out.iter_mut().zip(index.iter_mut()).zip(next0);
        for ((o, interval), &y) in states {
            let yc = y.max(a).min(b);
            let below = if span_lower > 0.0 {
                lower_cost + (yc - a) / span_lower * (value_first - lower_cost)
            } else {
                value_first
            };
            let above = if span_upper > 0.0 {
                value_last + (yc - x_last) / span_upper * (upper_cost - value_last)
            } else {
                value_last
            };
            // `t` lies in [first, last]: its floor is the state loop's `t as usize`.
            let t = ((yc - grid_lo) * inv_step).max(first_f).min(last_f);
            let (entry, weight) = split_position(t);
            let (is_below, is_above) = (yc < x_first, yc > x_last);
            let value = if is_below {
                below
            } else if is_above {
                above
            } else {
                weight
            };
            let inside = (y >= inside_lo) & (y <= inside_hi);
            *o = if inside { value } else { outside(y) };
            *interval = if inside & !is_below & !is_above {
                entry
            } else {
                NOT_BETWEEN
            };
        }
        // Second pass: interpolation between the grid values of the states that need it.
        for (o, &interval) in out.iter_mut().zip(index.iter()) {
            let i = (interval as usize).min(last);
            let (left, right) = (field[i], field[(i + 1).min(last)]);
            let between = if i == last {
                value_last
            } else {
                left + *o * (right - left)
            };
            *o = if interval == NOT_BETWEEN { *o } else { between };
        }
    }
}

/// Only dimension 0 is read: the boundary-line method is validated to have one state.
impl<const NX: usize> NextCost<NX> for LineCost<'_> {
    #[inline(always)]
    fn eval(&self, y: &[f64; NX]) -> f64 {
        let y = y[0];
        if !self.inside(y) {
            return if y.is_nan() { f64::NAN } else { f64::INFINITY };
        }
        self.interpolate_field(self.values, self.lower.cost, self.upper.cost, y)
    }

    #[inline(always)]
    fn eval_dim0_row(&self, next0: &[f64], index: &mut [u32], out: &mut [f64]) -> bool {
        self.eval_row_selecting(next0, index, out);
        true
    }
}

/// The level-set function of stage `k + 1`.
pub(crate) enum LevelSource<'a, const NX: usize> {
    /// The final window itself (exact max-norm signed distance), used at the last stage.
    Window([Window; NX]),
    /// A level set stored on the grid, extended outside the box by the distance to it.
    Grid {
        /// Cell layout of the field.
        cells: &'a LazyCells<'a, NX>,
        /// The same field per state (for row slices).
        values: &'a [f64],
    },
}

impl<const NX: usize> LevelSource<'_, NX> {
    /// Level at `y`, given its clamped location and its distance outside the box.
    #[inline(always)]
    pub fn level(&self, y: &[f64; NX], at: &Location<NX>, outside: f64) -> f64 {
        match self {
            LevelSource::Window(window) => {
                let mut level = f64::NEG_INFINITY;
                for d in 0..NX {
                    level = level.max(window[d].level(y[d]));
                }
                level
            }
            LevelSource::Grid { cells, .. } => cell_value(cells.get(), at) + outside,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_position_is_floor_and_fraction() {
        for s in [
            0.0, 0.25, 0.5, 0.999, 1.0, 1.5, 2.0, 2.5, 3.0, 59.0, 60.0, 60.75, 62.25,
        ] {
            let (entry, weight) = split_position(s);
            assert_eq!(f64::from(entry), s.floor(), "s = {s}");
            assert!((weight - (s - s.floor())).abs() < 1e-15, "s = {s}");
        }
    }

    /// The corners and weights reproduce the interpolation of the cell layout.
    #[test]
    fn corners_reproduce_cell_value() {
        let space = StateSpace::new([
            Grid::new(0.0, 1.0, 5).unwrap(),
            Grid::new(-2.0, 2.0, 4).unwrap(),
        ]);
        let geometry = CellGeometry::new(&space);
        let values: Vec<f64> = (0..space.len())
            .map(|i| (i * i) as f64 * 0.37 - 1.0)
            .collect();
        let mut cells = Vec::new();
        geometry.fill(&values, &mut cells);
        for y in [
            [0.0, -2.0],
            [0.31, 1.7],
            [1.0, 2.0],
            [0.77, -0.4],
            [0.5, 0.0],
        ] {
            let (at, inside, _) = geometry.locate(&y);
            assert!(inside);
            let mut sum = 0.0;
            let mut weights = 0.0;
            geometry.for_each_corner(&at, |state, weight| {
                sum += weight * values[state];
                weights += weight;
            });
            assert!((weights - 1.0).abs() < 1e-12, "{y:?}");
            assert!((sum - cell_value(&cells, &at)).abs() < 1e-12, "{y:?}");
        }
    }

    /// The row version of the boundary-line cost gives `eval`'s bits at every state: inside and
    /// outside the lines, at grid points and line points, NaN, with and without inner grid
    /// points, and with lines on grid points (empty end segments).
    #[test]
    fn line_cost_row_matches_the_state_by_state_eval_bit_for_bit() {
        let grid = Grid::new(0.4, 0.7, 13).unwrap();
        let values: Vec<f64> = (0..grid.len())
            .map(|i| 0.3 + 0.01 * (i as f64).sin() + if i == 6 { f64::INFINITY } else { 0.0 })
            .collect();
        let point = |x: f64, cost: f64| LinePoint { x, cost };
        let lines = [
            (point(0.4137, 0.41), point(0.6712, 0.29)),
            (point(0.4, 0.41), point(0.7, 0.29)),
            (point(grid.value(3), 0.5), point(grid.value(9), 0.2)),
            (point(0.5012, 0.4), point(0.5123, 0.3)),
            (point(0.55, 0.4), point(0.55, 0.3)),
        ];
        let mut states: Vec<f64> = (0..=600).map(|i| 0.38 + 0.34 * i as f64 / 600.0).collect();
        states.extend((0..grid.len()).map(|i| grid.value(i)));
        states.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, 2.0]);
        for (lower, upper) in lines {
            states.extend([lower.x, upper.x, lower.x - 1e-12, upper.x + 1e-12]);
            let cost = LineCost::new(&values, grid, lower, upper);
            let mut index = vec![0; states.len()];
            let mut row = vec![0.0; states.len()];
            assert!(NextCost::<1>::eval_dim0_row(
                &cost, &states, &mut index, &mut row
            ));
            for (&y, &v) in states.iter().zip(&row) {
                let expected = NextCost::<1>::eval(&cost, &[y]);
                assert_eq!(
                    v.to_bits(),
                    expected.to_bits(),
                    "y = {y}, lines {lower:?} {upper:?}"
                );
            }
        }
    }
}
