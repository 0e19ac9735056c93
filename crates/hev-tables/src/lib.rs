//! The versioned JSON format of the DP-derived controller lookup tables, and their clamped
//! multilinear interpolation.
//!
//! A [`TableSet`] is one JSON file: a format tag and version, a [`Provenance`] block (which
//! cycle, problem, grid and tool produced it) and named [`Table`]s. The DP tool writes it; the
//! controller loads it and evaluates tables with [`Table::eval`]. The format is described in
//! `docs/tables.md`.
//!
//! ```
//! use std::collections::BTreeMap;
//! use hev_tables::{Axis, Provenance, Table, TableSet};
//!
//! let mut set = TableSet::new(Provenance {
//!     cycle: "ftp75".into(),
//!     problem: "em".into(),
//!     grid: BTreeMap::new(),
//!     dp_cost: 0.81,
//!     dp_cost_unit: "kg".into(),
//!     tool: "hevdp".into(),
//!     tool_version: "0.1.0".into(),
//!     notes: None,
//! });
//! set.insert(
//!     "soc_desired_by_torque",
//!     Table::new(
//!         "soc_desired",
//!         "1",
//!         "desired SOC by torque demand",
//!         vec![Axis::new("torque_demand", "N*m", vec![-100.0, 0.0, 100.0])],
//!         vec![0.65, 0.6, 0.5],
//!     )?,
//! );
//! let json = set.to_json_pretty();
//! let loaded = TableSet::from_json_str(&json, "tables.json")?;
//! assert_eq!(loaded, set);
//! assert_eq!(loaded.get("soc_desired_by_torque")?.eval_1d(50.0), 0.55);
//! assert!(loaded.get("slip_desired_by_torque").is_err());
//! # Ok::<(), hev_tables::TableError>(())
//! ```

mod error;
mod table;

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

pub use error::{EvalError, TableError, TableProblem};
pub use hev_files::FileError;
pub use table::{Axis, MAX_AXES, Table, bracket};

/// The `format` tag every table file carries.
pub const FORMAT: &str = "hev-tables";
/// The format version this build writes (and the newest it reads). Version 2 added tables
/// without axes (a constant: the rule extraction drops the axes along which a table is flat).
pub const FORMAT_VERSION: u32 = 2;
/// The oldest format version this build reads (version 1: every table has an axis).
pub const OLDEST_READABLE_VERSION: u32 = 1;

/// A table file larger than this is rejected before it is read.
const MAX_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// Conventional names of the controller's tables (thesis ch. 4): the DP tool writes them under
/// these names and the controller asks for them by these names.
pub mod names {
    /// 1-D: desired SOC by torque demand (EM-only strategy).
    pub const SOC_DESIRED_BY_TORQUE: &str = "soc_desired_by_torque";
    /// 1-D: desired wheel slip by torque demand (VSC-only strategy).
    pub const SLIP_DESIRED_BY_TORQUE: &str = "slip_desired_by_torque";
    /// 2-D: desired wheel slip by (torque demand, SOC) (concurrent strategy).
    pub const SLIP_DESIRED_BY_TORQUE_SOC: &str = "slip_desired_by_torque_soc";
    /// 2-D: desired SOC by (torque demand, wheel slip) (concurrent strategy).
    pub const SOC_DESIRED_BY_TORQUE_SLIP: &str = "soc_desired_by_torque_slip";
}

/// Where a table set came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// The drive cycle the DP was solved on, e.g. `ftp75`.
    pub cycle: String,
    /// The DP problem, e.g. `em`, `vsc`, `concurrent`.
    pub problem: String,
    /// The DP grid, free-form: by convention one entry per state and input, e.g.
    /// `"soc": {"min": 0.4, "max": 0.7, "points": 61}`.
    pub grid: BTreeMap<String, serde_json::Value>,
    /// Optimal total cost of the DP solution.
    pub dp_cost: f64,
    /// Unit of `dp_cost`, e.g. `kg` for fuel mass.
    pub dp_cost_unit: String,
    /// The program that wrote the file, e.g. `hevdp`.
    pub tool: String,
    /// Its version.
    pub tool_version: String,
    /// Anything else worth knowing (weights, options); omitted from the file when `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
}

/// A set of named tables with their provenance: the content of one table file.
///
/// Two sets are equal when their content is equal; the source they were read from is not
/// compared.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSet {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`FORMAT_VERSION`] for a set this build reads or makes.
    pub version: u32,
    /// Where the tables came from.
    pub provenance: Provenance,
    /// The tables by name.
    pub tables: BTreeMap<String, Table>,
    /// The file (or label) the set was read from, for error messages.
    #[serde(skip)]
    source: String,
}

impl PartialEq for TableSet {
    fn eq(&self, other: &Self) -> bool {
        self.format == other.format
            && self.version == other.version
            && self.provenance == other.provenance
            && self.tables == other.tables
    }
}

/// Only the fields needed to decide whether the rest can be parsed.
#[derive(Deserialize)]
struct FormatHeader {
    format: String,
    version: u64,
}

impl TableSet {
    /// An empty set of the current format and version.
    pub fn new(provenance: Provenance) -> Self {
        TableSet {
            format: FORMAT.to_owned(),
            version: FORMAT_VERSION,
            provenance,
            tables: BTreeMap::new(),
            source: "(in memory)".to_owned(),
        }
    }

    /// Adds (or replaces) a table under `name`.
    pub fn insert(&mut self, name: impl Into<String>, table: Table) {
        self.tables.insert(name.into(), table);
    }

    /// The file or label the set was read from (`(in memory)` for a set made with
    /// [`TableSet::new`]).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Parses and validates a table file's text. `source` names the text in error messages.
    ///
    /// The format tag and version are checked before the rest, so a file of another version
    /// gets a version error rather than a confusing missing-field error. A leading UTF-8
    /// byte-order mark is ignored.
    ///
    /// ```
    /// use hev_tables::{TableError, TableSet};
    /// let error = TableSet::from_json_str(r#"{"format": "hev-tables", "version": 7}"#, "t.json")
    ///     .unwrap_err();
    /// assert!(matches!(error, TableError::UnsupportedVersion { found: 7, .. }));
    /// assert_eq!(
    ///     error.to_string(),
    ///     "t.json: format version 7 is not supported; this build reads versions 1 to 2"
    /// );
    /// ```
    pub fn from_json_str(text: &str, source: &str) -> Result<Self, TableError> {
        // Some editors start UTF-8 files with a byte-order mark, which JSON does not allow.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let json_error = |json| TableError::Json {
            file: source.to_owned(),
            json,
        };
        let header: FormatHeader = serde_json::from_str(text).map_err(json_error)?;
        if header.format != FORMAT {
            return Err(TableError::WrongFormat {
                file: source.to_owned(),
                found: header.format,
                expected: FORMAT,
            });
        }
        if !(u64::from(OLDEST_READABLE_VERSION)..=u64::from(FORMAT_VERSION))
            .contains(&header.version)
        {
            return Err(TableError::UnsupportedVersion {
                file: source.to_owned(),
                found: header.version,
                supported: FORMAT_VERSION,
                oldest: OLDEST_READABLE_VERSION,
            });
        }
        let mut set: TableSet = serde_json::from_str(text).map_err(json_error)?;
        set.source = source.to_owned();
        set.validate()?;
        Ok(set)
    }

    /// Reads and validates a table file.
    ///
    /// A missing path, a directory, a device, a file over 64 MiB or a non-UTF-8 file each give
    /// their own error naming the path.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, TableError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let bytes = hev_files::read_bounded(path, "table file", MAX_FILE_BYTES)?;
        let text = std::str::from_utf8(&bytes).map_err(|error| TableError::NotText {
            file: file.clone(),
            offset: error.valid_up_to(),
        })?;
        Self::from_json_str(text, &file)
    }

    /// Validates the set and writes it as pretty JSON (with a final newline) to `path`.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), TableError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let labelled = TableSet {
            source: file.clone(),
            ..self.clone()
        };
        labelled.validate()?;
        let mut text = self.to_json_pretty();
        text.push('\n');
        std::fs::write(path, text).map_err(|io| TableError::Write { file, io })
    }

    /// The set as pretty-printed JSON. Every `f64` is written so that it reads back exactly.
    ///
    /// The text is written as is; call [`TableSet::validate`] first (as [`TableSet::save`]
    /// does) to be sure it loads again.
    pub fn to_json_pretty(&self) -> String {
        // Serialising these types cannot fail: every map key is a string and every Serialize
        // impl is derived; the fallback only keeps this free of panics.
        serde_json::to_string_pretty(self)
            .unwrap_or_else(|error| format!("{{\"error\": \"{error}\"}}"))
    }

    /// Checks the format tag, the version, the provenance and every table (see
    /// [`Table::check`]). Errors name the source and the table.
    pub fn validate(&self) -> Result<(), TableError> {
        if self.format != FORMAT {
            return Err(TableError::WrongFormat {
                file: self.source.clone(),
                found: self.format.clone(),
                expected: FORMAT,
            });
        }
        if !(OLDEST_READABLE_VERSION..=FORMAT_VERSION).contains(&self.version) {
            return Err(TableError::UnsupportedVersion {
                file: self.source.clone(),
                found: u64::from(self.version),
                supported: FORMAT_VERSION,
                oldest: OLDEST_READABLE_VERSION,
            });
        }
        if !self.provenance.dp_cost.is_finite() {
            return Err(TableError::InvalidProvenance {
                file: self.source.clone(),
                problem: format!("dp_cost {} is not a finite number", self.provenance.dp_cost),
            });
        }
        for (name, table) in &self.tables {
            if name.trim().is_empty() {
                return Err(TableError::EmptyTableName {
                    file: self.source.clone(),
                });
            }
            let version_1_constant = self.version < 2 && table.axes.is_empty();
            let checked = if version_1_constant {
                Err(TableProblem::NoAxes)
            } else {
                table.check()
            };
            checked.map_err(|problem| TableError::InvalidTable {
                file: self.source.clone(),
                table: name.clone(),
                problem,
            })?;
        }
        Ok(())
    }

    /// The table called `name`; an error lists the names the set has.
    pub fn get(&self, name: &str) -> Result<&Table, TableError> {
        self.tables
            .get(name)
            .ok_or_else(|| TableError::MissingTable {
                file: self.source.clone(),
                table: name.to_owned(),
                available: if self.tables.is_empty() {
                    "none".to_owned()
                } else {
                    self.tables.keys().cloned().collect::<Vec<_>>().join(", ")
                },
            })
    }

    /// The table called `name`, which must have exactly the axes `axis_names`, in that order
    /// (what a controller checks before trusting the coordinate order of its lookups).
    ///
    /// ```
    /// # use std::collections::BTreeMap;
    /// # use hev_tables::{Axis, Provenance, Table, TableError, TableSet};
    /// # let mut set = TableSet::new(Provenance { cycle: "udds".into(), problem: "vsc".into(),
    /// #     grid: BTreeMap::new(), dp_cost: 1.0, dp_cost_unit: "1".into(), tool: "hevdp".into(),
    /// #     tool_version: "0.1.0".into(), notes: None });
    /// # set.insert("slip", Table::new("slip_desired", "1", "desired slip",
    /// #     vec![Axis::new("torque_demand", "N*m", vec![0.0, 1.0])], vec![0.0, 0.1])?);
    /// assert!(set.get_with_axes("slip", &["torque_demand"]).is_ok());
    /// let error = set.get_with_axes("slip", &["torque_demand", "soc"]).unwrap_err();
    /// assert!(matches!(error, TableError::AxesMismatch { .. }));
    /// # Ok::<(), TableError>(())
    /// ```
    pub fn get_with_axes(&self, name: &str, axis_names: &[&str]) -> Result<&Table, TableError> {
        let table = self.get(name)?;
        if table.axis_names() != axis_names {
            return Err(TableError::AxesMismatch {
                file: self.source.clone(),
                table: name.to_owned(),
                expected: axis_names.join(", "),
                found: table.axis_names().join(", "),
            });
        }
        Ok(table)
    }
}
