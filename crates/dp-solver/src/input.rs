//! The set of input combinations evaluated at each stage.

use crate::error::DpError;
use crate::grid::Grid;

/// A finite set of input combinations: the Cartesian product of one value list per input
/// dimension, with a flat index (dimension 0 fastest).
///
/// The backward pass uses the product of the input grids; the forward pass with
/// [`ForwardMode::InterpolateMap`](crate::ForwardMode::InterpolateMap) hands a model a set holding
/// one interpolated (off-grid) combination, so a model must read values from the set rather than
/// assume grid positions.
///
/// ```
/// use dp_solver::{Grid, InputSet};
/// let set = InputSet::from_grids(&[Grid::new(-1.0, 1.0, 3).unwrap(), Grid::new(0.0, 1.0, 2).unwrap()]);
/// assert_eq!(set.len(), 6);
/// let u = set.get(4); // index (1, 1)
/// assert_eq!(*u.index, [1, 1]);
/// assert_eq!(*u.value, [0.0, 1.0]);
/// ```
#[derive(Debug, Clone)]
pub struct InputSet<const NU: usize> {
    axes: [Vec<f64>; NU],
    points: Vec<[f64; NU]>,
    indices: Vec<[usize; NU]>,
}

/// One input combination of an [`InputSet`]: its flat index, per-dimension indices and values.
#[derive(Debug, Clone, Copy)]
pub struct InputRef<'a, const NU: usize> {
    /// Flat index in the set (dimension 0 fastest).
    pub flat: usize,
    /// Index along each input dimension.
    pub index: &'a [usize; NU],
    /// Value of each input dimension.
    pub value: &'a [f64; NU],
}

impl<const NU: usize> InputSet<NU> {
    /// The Cartesian product of the input grids.
    pub fn from_grids(grids: &[Grid; NU]) -> Self {
        Self::from_axes_unchecked(std::array::from_fn(|d| grids[d].values()))
    }

    /// The Cartesian product of explicit value lists (each non-empty, finite).
    pub fn from_axes(axes: [Vec<f64>; NU]) -> Result<Self, DpError> {
        for (dim, axis) in axes.iter().enumerate() {
            if axis.is_empty() || axis.iter().any(|v| !v.is_finite()) {
                return Err(DpError::InvalidInputAxis { dim });
            }
        }
        Ok(Self::from_axes_unchecked(axes))
    }

    /// A set holding the single combination `value`.
    pub fn single(value: [f64; NU]) -> Self {
        Self::from_axes_unchecked(std::array::from_fn(|d| vec![value[d]]))
    }

    fn from_axes_unchecked(axes: [Vec<f64>; NU]) -> Self {
        let len: usize = axes.iter().map(Vec::len).product();
        let mut points = Vec::with_capacity(len);
        let mut indices = Vec::with_capacity(len);
        for flat in 0..len {
            let mut rem = flat;
            let mut index = [0usize; NU];
            let mut value = [0.0; NU];
            for d in 0..NU {
                index[d] = rem % axes[d].len();
                rem /= axes[d].len();
                value[d] = axes[d][index[d]];
            }
            points.push(value);
            indices.push(index);
        }
        Self {
            axes,
            points,
            indices,
        }
    }

    /// Number of combinations.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the set is empty (never, for a set built by the constructors).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Number of values along each dimension.
    pub fn dims(&self) -> [usize; NU] {
        std::array::from_fn(|d| self.axes[d].len())
    }

    /// The values along dimension `d`.
    pub fn axis(&self, d: usize) -> &[f64] {
        &self.axes[d]
    }

    /// Combination `flat` (panics if `flat >= len()`).
    pub fn get(&self, flat: usize) -> InputRef<'_, NU> {
        InputRef {
            flat,
            index: &self.indices[flat],
            value: &self.points[flat],
        }
    }

    /// Values of combination `flat`.
    pub fn value(&self, flat: usize) -> [f64; NU] {
        self.points[flat]
    }

    /// All combinations in flat order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = InputRef<'_, NU>> + '_ {
        (0..self.len()).map(move |flat| self.get(flat))
    }
}
