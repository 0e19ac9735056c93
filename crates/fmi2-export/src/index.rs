//! The variables of a table by base type and value reference, with the phases in which each
//! may be set: the lookup of every `fmi2Get*`/`fmi2Set*` element.

use crate::model::{BaseType, ModelInfo, Variable};

/// The variables of a table by base type and value reference, for the lookups of every
/// `fmi2Get*`/`fmi2Set*` element (where [`ModelInfo::variable`], a scan of the table, is too
/// slow). Answers like [`ModelInfo::variable`]: the first variable of the table wins.
///
/// ```
/// use fmi2_export::{BaseType, ModelInfo, Variable, VariableIndex};
/// static VARIABLES: &[Variable] = &[Variable::real("x", 3), Variable::integer("n", 3)];
/// static INFO: ModelInfo = ModelInfo::new("M", "M", "an example", VARIABLES);
/// let index = VariableIndex::new(&INFO);
/// assert_eq!(index.get(BaseType::Integer, 3).map(|v| v.name), Some("n"));
/// assert!(index.get(BaseType::Real, 4).is_none());
/// ```
#[derive(Debug, Clone)]
pub struct VariableIndex {
    /// Per base type, in the order of [`BaseType`].
    by_type: [Slots; 4],
}

/// One entry: the variable and the phases in which it may be set.
#[derive(Debug, Clone, Copy)]
pub(crate) struct IndexEntry {
    pub(crate) variable: &'static Variable,
    /// Bitmask of [`crate::Phase::bit`]s, see [`crate::permissions::settable_phases`].
    pub(crate) settable: u16,
}

#[derive(Debug, Clone)]
enum Slots {
    /// Indexed by value reference (ours are small, dense integers).
    Dense(Vec<Option<IndexEntry>>),
    /// Sorted by value reference, for large sparse ones (a dense vector would be too big).
    Sparse(Vec<(u32, IndexEntry)>),
}

/// Largest dense slot vector per base type that is always acceptable (64 KiB of entries).
const DENSE_SLOTS_MIN: usize = 4096;

impl Slots {
    fn build(info: &ModelInfo, base_type: BaseType) -> Slots {
        let entries: Vec<(u32, IndexEntry)> = info
            .variables
            .iter()
            .filter(|v| v.base_type() == base_type)
            .map(|v| {
                let entry = IndexEntry {
                    variable: v,
                    settable: crate::permissions::settable_phases(v),
                };
                (v.value_reference, entry)
            })
            .collect();
        let size = entries.iter().map(|(vr, _)| *vr as usize + 1).max();
        match size {
            None => Slots::Dense(Vec::new()),
            Some(size) if size <= DENSE_SLOTS_MIN.max(16 * entries.len()) => {
                let mut slots = vec![None; size];
                // Reversed, so that the first variable of a duplicated reference wins.
                for (vr, entry) in entries.into_iter().rev() {
                    slots[vr as usize] = Some(entry);
                }
                Slots::Dense(slots)
            }
            Some(_) => {
                let mut sorted = entries;
                // Stable: the first of equal references stays first, and dedup keeps it.
                sorted.sort_by_key(|(vr, _)| *vr);
                sorted.dedup_by_key(|(vr, _)| *vr);
                Slots::Sparse(sorted)
            }
        }
    }

    #[inline]
    fn get(&self, value_reference: u32) -> Option<IndexEntry> {
        match self {
            Slots::Dense(slots) => slots.get(value_reference as usize).copied().flatten(),
            Slots::Sparse(sorted) => sorted
                .binary_search_by_key(&value_reference, |(vr, _)| *vr)
                .ok()
                .map(|i| sorted[i].1),
        }
    }
}

impl VariableIndex {
    /// The index of a table.
    pub fn new(info: &ModelInfo) -> Self {
        VariableIndex {
            by_type: [
                BaseType::Real,
                BaseType::Integer,
                BaseType::Boolean,
                BaseType::String,
            ]
            .map(|t| Slots::build(info, t)),
        }
    }

    #[inline]
    pub(crate) fn entry(&self, base_type: BaseType, value_reference: u32) -> Option<IndexEntry> {
        self.by_type[base_type as usize].get(value_reference)
    }

    /// The variable with the given base type and value reference.
    #[inline]
    pub fn get(&self, base_type: BaseType, value_reference: u32) -> Option<&'static Variable> {
        self.entry(base_type, value_reference).map(|e| e.variable)
    }
}
