//! Errors of the table format: [`TableError`] for files and sets, [`TableProblem`] for what is
//! wrong inside one table, [`EvalError`] for a checked lookup.

/// What is wrong with one table (its axes or its values).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TableProblem {
    /// The table has no axis.
    #[error("no axes; a table needs at least one")]
    NoAxes,
    /// More axes than the format allows.
    #[error("{count} axes; at most {max} are supported")]
    TooManyAxes {
        /// Number of axes in the table.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// An axis has an empty name.
    #[error("axis {index} has an empty name")]
    EmptyAxisName {
        /// 0-based position of the axis.
        index: usize,
    },
    /// Two axes have the same name.
    #[error("two axes are named '{axis}'")]
    DuplicateAxis {
        /// The repeated name.
        axis: String,
    },
    /// An axis has fewer than 2 breakpoints.
    #[error("axis '{axis}' has {count} breakpoint(s); at least 2 are needed")]
    TooFewBreakpoints {
        /// The axis name.
        axis: String,
        /// Number of breakpoints.
        count: usize,
    },
    /// A breakpoint is NaN or infinite.
    #[error("axis '{axis}': breakpoint {index} is {value}, not a finite number")]
    NonFiniteBreakpoint {
        /// The axis name.
        axis: String,
        /// 0-based index of the breakpoint.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A breakpoint is not larger than the one before it.
    #[error(
        "axis '{axis}': breakpoints must increase strictly, but breakpoint {index} is {value} \
         after {previous}"
    )]
    BreakpointsNotIncreasing {
        /// The axis name.
        axis: String,
        /// 0-based index of the offending breakpoint.
        index: usize,
        /// The breakpoint before it.
        previous: f64,
        /// The offending breakpoint.
        value: f64,
    },
    /// The number of values is not the product of the axis lengths.
    #[error("{found} values, but the axes ({shape}) need {expected}")]
    ValueCount {
        /// Product of the axis lengths.
        expected: usize,
        /// Number of values given.
        found: usize,
        /// The axis lengths, e.g. `11 x 7`.
        shape: String,
    },
    /// The product of the axis lengths does not fit in memory's address range.
    #[error("the axes ({shape}) give more values than can be stored")]
    ValueCountOverflow {
        /// The axis lengths, e.g. `11 x 7`.
        shape: String,
    },
    /// A value is NaN or infinite.
    #[error("value {index} is {value}, not a finite number")]
    NonFiniteValue {
        /// 0-based index into `values` (row-major, last axis fastest).
        index: usize,
        /// The value.
        value: f64,
    },
}

/// Why a table set could not be read, validated or written, or a table not found.
///
/// `file` is the source as given to [`TableSet::from_json_str`](crate::TableSet::from_json_str)
/// or the path given to [`TableSet::load`](crate::TableSet::load).
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The file could not be read: no such file, a directory, a device, too large or refused.
    #[error(transparent)]
    File(#[from] hev_files::FileError),
    /// The file is not UTF-8 text.
    #[error("{file}: not UTF-8 text (first bad byte at offset {offset})")]
    NotText {
        /// The path.
        file: String,
        /// Byte offset of the first invalid byte.
        offset: usize,
    },
    /// The operating system refused to write the file.
    #[error("{file}: cannot write: {io}")]
    Write {
        /// The path.
        file: String,
        /// The underlying error.
        #[source]
        io: std::io::Error,
    },
    /// Not JSON, or JSON without the expected fields and types (the message has line and column).
    #[error("{file}: {json}")]
    Json {
        /// The source.
        file: String,
        /// The parser's error, with line and column.
        #[source]
        json: serde_json::Error,
    },
    /// The `format` field is not `hev-tables`.
    #[error("{file}: format is '{found}', expected '{expected}'")]
    WrongFormat {
        /// The source.
        file: String,
        /// The `format` field as found.
        found: String,
        /// [`FORMAT`](crate::FORMAT).
        expected: &'static str,
    },
    /// The `version` field is one this build cannot read.
    #[error(
        "{file}: format version {found} is not supported; this build reads versions {oldest} to {supported}"
    )]
    UnsupportedVersion {
        /// The source.
        file: String,
        /// The `version` field as found.
        found: u64,
        /// [`FORMAT_VERSION`](crate::FORMAT_VERSION), the newest readable.
        supported: u32,
        /// [`OLDEST_READABLE_VERSION`](crate::OLDEST_READABLE_VERSION).
        oldest: u32,
    },
    /// A table is invalid.
    #[error("{file}: table '{table}': {problem}")]
    InvalidTable {
        /// The source (`(in memory)` for [`Table::new`](crate::Table::new)).
        file: String,
        /// The table's name in the set (its quantity for `Table::new`).
        table: String,
        /// What is wrong.
        problem: TableProblem,
    },
    /// A table name in the set is empty.
    #[error("{file}: a table has an empty name")]
    EmptyTableName {
        /// The source.
        file: String,
    },
    /// The provenance block is invalid.
    #[error("{file}: provenance: {problem}")]
    InvalidProvenance {
        /// The source.
        file: String,
        /// What is wrong.
        problem: String,
    },
    /// A table asked for by name is not in the set.
    #[error("{file}: no table '{table}'; the file has: {available}")]
    MissingTable {
        /// The source.
        file: String,
        /// The name asked for.
        table: String,
        /// The names in the set, comma-separated (`none` when empty).
        available: String,
    },
    /// A table's axes are not the ones the caller needs.
    #[error("{file}: table '{table}' has axes [{found}], expected [{expected}]")]
    AxesMismatch {
        /// The source.
        file: String,
        /// The table's name.
        table: String,
        /// The axis names wanted, comma-separated.
        expected: String,
        /// The table's axis names, comma-separated.
        found: String,
    },
}

/// Why a checked lookup ([`Table::try_eval`](crate::Table::try_eval)) gave no value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// The point has a different number of coordinates than the table has axes.
    #[error("table '{quantity}' has {expected} axes, but the point has {found} coordinates")]
    WrongDimension {
        /// The table's quantity.
        quantity: String,
        /// Number of axes.
        expected: usize,
        /// Number of coordinates given.
        found: usize,
    },
    /// A coordinate is NaN.
    #[error("table '{quantity}': the coordinate for axis '{axis}' is NaN")]
    NanCoordinate {
        /// The table's quantity.
        quantity: String,
        /// The axis whose coordinate is NaN.
        axis: String,
    },
}
