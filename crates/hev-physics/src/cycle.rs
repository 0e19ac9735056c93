//! Drive cycles: a reference speed trace over time, with an optional road-friction trace.
//!
//! A cycle comes from a built-in CSV (compiled into the library from `data/cycles/`, see
//! `data/cycles/PROVENANCE.md`) or from a user CSV file. Both go through the same parser, so a
//! built-in and a file with the same content give the same [`Cycle`].
//!
//! # Accepted CSV
//!
//! - The first line that is not blank and not a comment is the header. Lines whose first
//!   non-blank character is `#` are comments and blank lines are skipped, anywhere in the file. A
//!   UTF-8 byte-order mark and CRLF line ends are tolerated.
//! - Fields are separated by `,`. Column names are matched case-insensitively, with surrounding
//!   whitespace trimmed (and whitespace inside a name ignored, so `speed (km/h)` equals
//!   `speed(km/h)`). Columns that are not recognised (e.g. `grade`) are ignored; their fields are
//!   not parsed.
//! - Time, in s: one of `time_s`, `time`, `t`, `cycSecs`, `time_seconds`, `time[s]`,
//!   `time (s)`. Exactly one time column.
//! - Speed, exactly one of: m/s `speed_mps`, `cycMps`, `speed_meters_per_second`, `speed`,
//!   `speed[m/s]`, `speed (m/s)`; km/h `speed_kmh`, `speed_kph`, `speed_km_h`, `speed[km/h]`,
//!   `speed (km/h)`; mph `speed_mph`, `speed[mph]`, `speed (mph)`. Speeds are converted to m/s
//!   on reading (1 mph = 0.44704 m/s exactly).
//! - Optional `mu`: tyre-road friction coefficient per sample, in (0, 1.5].
//! - The first sample must be at t = 0 s (an offset is rejected rather than shifted, so a
//!   cycle's time axis always matches the simulation clock), times must increase strictly,
//!   speeds must be finite and >= 0, and there must be at least 2 samples.
//!
//! Every error names the source and, where it applies, the 1-based line of the file.

use std::fmt;
use std::path::Path;

pub use hev_files::FileError;
use hev_tables::bracket;
use serde::{Deserialize, Serialize};

/// m/s per km/h.
const MPS_PER_KMH: f64 = 1.0 / 3.6;
/// m/s per mph (1 mile = 1609.344 m exactly).
const MPS_PER_MPH: f64 = 0.44704;
/// Upper bound of the accepted road friction coefficient (dry asphalt peaks near 1.2).
pub const MU_MAX: f64 = 1.5;
/// A cycle file larger than this is rejected before it is read (a long 10 Hz cycle is ~1 MB).
const MAX_FILE_BYTES: u64 = 256 * 1024 * 1024;
/// Most samples a resampled cycle may have, so a tiny step cannot exhaust memory.
const MAX_RESAMPLED_SAMPLES: usize = 50_000_000;

/// The built-in cycles: canonical name and CSV text. The standard cycles first, then the
/// low-friction scenarios of `scripts/make-scenarios` (with a `mu` column).
const BUILTIN_CYCLES: [(&str, &str); 11] = [
    ("udds", include_str!("../../../data/cycles/udds.csv")),
    ("hwfet", include_str!("../../../data/cycles/hwfet.csv")),
    ("us06", include_str!("../../../data/cycles/us06.csv")),
    ("wltc3b", include_str!("../../../data/cycles/wltc3b.csv")),
    ("nedc", include_str!("../../../data/cycles/nedc.csv")),
    ("ftp75", include_str!("../../../data/cycles/ftp75.csv")),
    (
        "ftp75_winter",
        include_str!("../../../data/cycles/ftp75_winter.csv"),
    ),
    (
        "us06_snow",
        include_str!("../../../data/cycles/us06_snow.csv"),
    ),
    (
        "udds_ice",
        include_str!("../../../data/cycles/udds_ice.csv"),
    ),
    (
        "wltc3b_snow",
        include_str!("../../../data/cycles/wltc3b_snow.csv"),
    ),
    (
        "launch_ice",
        include_str!("../../../data/cycles/launch_ice.csv"),
    ),
];
const BUILTIN_NAMES: [&str; 11] = [
    "udds",
    "hwfet",
    "us06",
    "wltc3b",
    "nedc",
    "ftp75",
    "ftp75_winter",
    "us06_snow",
    "udds_ice",
    "wltc3b_snow",
    "launch_ice",
];

/// A drive cycle: reference vehicle speed over time, optionally with road friction per sample.
///
/// Invariants of every `Cycle` this module returns: at least 2 samples, `time_s[0] == 0`, times
/// strictly increasing, speeds finite and >= 0, and `mu` (when present) the same length as
/// `time_s` with every value in (0, 1.5]. The fields are public for reading; code that builds a
/// `Cycle` by hand is responsible for the invariants (the methods never panic either way).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cycle {
    /// Short name: the built-in name (`ftp75`) or the file stem of the source.
    pub name: String,
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// Reference vehicle speed at each sample time, m/s.
    pub speed_mps: Vec<f64>,
    /// Tyre-road friction coefficient at each sample time (dimensionless), if the cycle has one.
    pub mu: Option<Vec<f64>>,
}

/// Which of a cycle's columns a message is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CycleColumn {
    /// The time column.
    Time,
    /// The speed column.
    Speed,
    /// The road-friction column.
    Mu,
}

impl fmt::Display for CycleColumn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CycleColumn::Time => "time",
            CycleColumn::Speed => "speed",
            CycleColumn::Mu => "mu",
        })
    }
}

/// Why a cycle could not be read, loaded or transformed.
///
/// `file` is the source as given (a path, or a label such as `built-in udds`); `line` is the
/// 1-based line of the file.
#[derive(Debug, thiserror::Error)]
pub enum CycleError {
    /// The file could not be read: no such file, a directory, a device, too large or refused.
    #[error(transparent)]
    File(#[from] FileError),
    /// `Cycle::load` got something that is neither a built-in name nor an existing file.
    #[error("cycle '{name}': not a built-in cycle ({known}) and no such file")]
    NotBuiltinOrFile {
        /// The name or path as given.
        name: String,
        /// The built-in names, comma-separated.
        known: String,
    },
    /// `Cycle::builtin` got an unknown name.
    #[error("unknown built-in cycle '{name}'; known: {known}")]
    UnknownBuiltin {
        /// The name as given.
        name: String,
        /// The built-in names, comma-separated.
        known: String,
    },
    /// The file is binary or not UTF-8.
    #[error("{file}:{line}: not a text file ({reason})")]
    NotText {
        /// The path.
        file: String,
        /// Line of the first offending byte.
        line: usize,
        /// What was found.
        reason: &'static str,
    },
    /// Nothing but blank and comment lines.
    #[error("{file}: empty (no header line)")]
    Empty {
        /// The source.
        file: String,
    },
    /// A required column is not in the header.
    #[error(
        "{file}:{line}: no {column} column (accepted names: {accepted}); columns found: {found}"
    )]
    MissingColumn {
        /// The source.
        file: String,
        /// Line of the header.
        line: usize,
        /// Which column.
        column: CycleColumn,
        /// The accepted names, comma-separated.
        accepted: String,
        /// The header's columns, comma-separated.
        found: String,
    },
    /// Two header columns both name the same quantity.
    #[error("{file}:{line}: two {column} columns, '{first}' and '{second}'; keep one")]
    DuplicateColumn {
        /// The source.
        file: String,
        /// Line of the header.
        line: usize,
        /// Which column.
        column: CycleColumn,
        /// The first matching header name.
        first: String,
        /// The second matching header name.
        second: String,
    },
    /// A data row does not have as many fields as the header.
    #[error("{file}:{line}: {found} fields, but the header has {expected}")]
    FieldCount {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// Number of header columns.
        expected: usize,
        /// Number of fields in the row.
        found: usize,
    },
    /// A time, speed or mu field is not a number.
    #[error("{file}:{line}: {column} field \"{field}\" is not a number")]
    NotNumeric {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// Which column.
        column: CycleColumn,
        /// The field as written (trimmed).
        field: String,
    },
    /// A time, speed or mu value is NaN or infinite.
    #[error("{file}:{line}: {column} value {value} is not finite")]
    NonFinite {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// Which column.
        column: CycleColumn,
        /// The value read.
        value: f64,
    },
    /// The first sample is not at t = 0 s.
    #[error("{file}:{line}: the first sample is at t = {time_s} s; a cycle must start at t = 0 s")]
    TimeNotZero {
        /// The source.
        file: String,
        /// Line of the first data row.
        line: usize,
        /// Its time, s.
        time_s: f64,
    },
    /// A time is not larger than the one before it.
    #[error("{file}:{line}: time {time_s} s does not increase (previous sample {previous_s} s)")]
    TimeNotIncreasing {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// Time of the previous sample, s.
        previous_s: f64,
        /// Time of this sample, s.
        time_s: f64,
    },
    /// A speed is negative.
    #[error("{file}:{line}: negative speed {speed_mps} m/s")]
    NegativeSpeed {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// The speed, m/s (after unit conversion).
        speed_mps: f64,
    },
    /// A road friction value is outside (0, 1.5].
    #[error("{file}:{line}: mu {mu} is outside (0, {MU_MAX}]")]
    MuOutOfRange {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// The value.
        mu: f64,
    },
    /// Fewer than 2 data rows.
    #[error("{file}: {samples} data row(s); a cycle needs at least 2")]
    TooFewSamples {
        /// The source.
        file: String,
        /// Number of data rows found.
        samples: usize,
    },
    /// `with_constant_mu` got a value outside (0, 1.5].
    #[error("cycle {cycle}: constant mu {mu} is outside (0, {MU_MAX}]")]
    InvalidConstantMu {
        /// The cycle's name.
        cycle: String,
        /// The value.
        mu: f64,
    },
    /// `resample` got a step that is not finite and > 0, or one that gives too many samples.
    #[error("cycle {cycle}: cannot resample with step {dt_s} s ({reason})")]
    InvalidStep {
        /// The cycle's name.
        cycle: String,
        /// The step, s.
        dt_s: f64,
        /// Why.
        reason: &'static str,
    },
}

/// Header names (after normalisation) for each column, with the speed unit factor to m/s.
const TIME_NAMES: [&str; 7] = [
    "time_s",
    "time",
    "t",
    "cycsecs",
    "time_seconds",
    "time[s]",
    "time(s)",
];
const SPEED_NAMES: [(&str, f64); 14] = [
    ("speed_mps", 1.0),
    ("cycmps", 1.0),
    ("speed_meters_per_second", 1.0),
    ("speed", 1.0),
    ("speed[m/s]", 1.0),
    ("speed(m/s)", 1.0),
    ("speed_kmh", MPS_PER_KMH),
    ("speed_kph", MPS_PER_KMH),
    ("speed_km_h", MPS_PER_KMH),
    ("speed[km/h]", MPS_PER_KMH),
    ("speed(km/h)", MPS_PER_KMH),
    ("speed_mph", MPS_PER_MPH),
    ("speed[mph]", MPS_PER_MPH),
    ("speed(mph)", MPS_PER_MPH),
];
const MU_NAMES: [&str; 1] = ["mu"];

/// Lower-case, BOM and whitespace removed: the form header names are compared in.
fn normalised_column_name(raw: &str) -> String {
    raw.chars()
        .filter(|c| !c.is_whitespace() && *c != '\u{feff}')
        .flat_map(char::to_lowercase)
        .collect()
}

/// A CSV header line and where it stands (for the errors).
struct Header<'a> {
    names: &'a [&'a str],
    file: &'a str,
    line: usize,
}

impl Header<'_> {
    /// Index of the single column whose normalised name satisfies `matches`.
    fn find(
        &self,
        column: CycleColumn,
        matches: impl Fn(&str) -> bool,
    ) -> Result<Option<usize>, CycleError> {
        let mut found: Option<usize> = None;
        for (index, raw) in self.names.iter().enumerate() {
            if matches(&normalised_column_name(raw)) {
                if let Some(first) = found {
                    return Err(CycleError::DuplicateColumn {
                        file: self.file.to_owned(),
                        line: self.line,
                        column,
                        first: self.names[first].trim().to_owned(),
                        second: raw.trim().to_owned(),
                    });
                }
                found = Some(index);
            }
        }
        Ok(found)
    }
}

fn parse_field(
    field: &str,
    column: CycleColumn,
    file: &str,
    line: usize,
) -> Result<f64, CycleError> {
    let trimmed = field.trim();
    let value: f64 = trimmed.parse().map_err(|_| CycleError::NotNumeric {
        file: file.to_owned(),
        line,
        column,
        field: trimmed.to_owned(),
    })?;
    if !value.is_finite() {
        return Err(CycleError::NonFinite {
            file: file.to_owned(),
            line,
            column,
            value,
        });
    }
    Ok(value)
}

/// The built-in names, comma-separated, for messages.
fn known_builtins() -> String {
    BUILTIN_NAMES.join(", ")
}

/// `FTP-75`, `ftp_75`, ` FTP75 ` all become `ftp75` (and `ftp75_winter` `ftp75winter`: names
/// are compared in this form on both sides).
fn normalised_builtin_name(name: &str) -> String {
    name.trim()
        .chars()
        .filter(|c| !matches!(c, '-' | '_' | ' '))
        .flat_map(char::to_lowercase)
        .collect()
}

fn builtin_text(name: &str) -> Option<(&'static str, &'static str)> {
    let wanted = normalised_builtin_name(name);
    BUILTIN_CYCLES
        .iter()
        .find(|(builtin, _)| normalised_builtin_name(builtin) == wanted)
        .copied()
}

/// [`bracket`] for times that do not go back from one call to the next: `hint` holds the last
/// lower index, and a lookup checks that segment and the next few before falling back to the
/// binary search. The same result as [`bracket`] on increasing times (every constructor of a
/// [`Cycle`] ensures them).
fn bracket_from(time_s: &[f64], t_s: f64, hint: &mut usize) -> Option<(usize, f64)> {
    let last = time_s.len().checked_sub(1)?;
    if last == 0 || t_s <= time_s[0] || t_s >= time_s[last] {
        return bracket(time_s, t_s);
    }
    let mut lower = *hint;
    if lower >= last || t_s < time_s[lower] {
        return bracket(time_s, t_s).inspect(|(found, _)| *hint = *found);
    }
    // A few segments forward at most (t_s < time_s[last] bounds the walk), else search.
    let mut steps = 0;
    while t_s >= time_s[lower + 1] {
        lower += 1;
        steps += 1;
        if steps > 4 {
            return bracket(time_s, t_s).inspect(|(found, _)| *hint = *found);
        }
    }
    *hint = lower;
    let span_s = time_s[lower + 1] - time_s[lower];
    let weight = if span_s > 0.0 {
        (t_s - time_s[lower]) / span_s
    } else {
        0.0
    };
    Some((lower, weight))
}

/// Linear interpolation of `values` (sampled at `time_s`) at `t_s`, clamped at the ends.
fn interpolate(time_s: &[f64], values: &[f64], t_s: f64) -> f64 {
    if t_s.is_nan() {
        return f64::NAN;
    }
    let length = time_s.len().min(values.len());
    let Some((lower, weight)) = bracket(&time_s[..length], t_s) else {
        return f64::NAN;
    };
    let start = values[lower];
    match values.get(lower + 1) {
        Some(&end) if weight > 0.0 && lower + 1 < length => start + weight * (end - start),
        _ => start,
    }
}

impl Cycle {
    /// Parses a cycle from CSV text (the format in the [module documentation](self)).
    ///
    /// `source` names the text in error messages (usually the file path); the cycle's name is
    /// its file stem.
    ///
    /// ```
    /// use hev_physics::cycle::Cycle;
    /// let cycle = Cycle::from_csv_str("time_s,speed_kmh\n0,0\n10,36\n", "ramp.csv")?;
    /// assert_eq!(cycle.name, "ramp");
    /// assert_eq!(cycle.speed_mps, vec![0.0, 10.0]);
    /// assert_eq!(cycle.distance_m(), 50.0);
    /// # Ok::<(), hev_physics::cycle::CycleError>(())
    /// ```
    pub fn from_csv_str(text: &str, source: &str) -> Result<Self, CycleError> {
        let name = Path::new(source)
            .file_stem()
            .and_then(|stem| stem.to_str())
            .unwrap_or(source)
            .to_owned();
        Self::parse(text, source, name)
    }

    fn parse(text: &str, file: &str, name: String) -> Result<Self, CycleError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        // 1-based line numbers of the lines that carry content.
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(index, line)| (index + 1, line))
            .filter(|(_, line)| {
                let content = line.trim();
                !content.is_empty() && !content.starts_with('#')
            });

        let Some((header_line, header_text)) = lines.next() else {
            return Err(CycleError::Empty {
                file: file.to_owned(),
            });
        };
        let header: Vec<&str> = header_text.split(',').collect();
        let missing = |column: CycleColumn, accepted: &[&str]| CycleError::MissingColumn {
            file: file.to_owned(),
            line: header_line,
            column,
            accepted: accepted.join(", "),
            found: header
                .iter()
                .map(|name| name.trim().trim_start_matches('\u{feff}'))
                .collect::<Vec<_>>()
                .join(", "),
        };
        let columns = Header {
            names: &header,
            file,
            line: header_line,
        };
        let time_index = columns
            .find(CycleColumn::Time, |name| TIME_NAMES.contains(&name))?
            .ok_or_else(|| missing(CycleColumn::Time, &TIME_NAMES))?;
        let speed_index = columns
            .find(CycleColumn::Speed, |name| {
                SPEED_NAMES.iter().any(|(alias, _)| *alias == name)
            })?
            .ok_or_else(|| {
                let accepted: Vec<&str> = SPEED_NAMES.iter().map(|(alias, _)| *alias).collect();
                missing(CycleColumn::Speed, &accepted)
            })?;
        let speed_factor = SPEED_NAMES
            .iter()
            .find(|(alias, _)| *alias == normalised_column_name(header[speed_index]))
            .map_or(1.0, |(_, factor)| *factor);
        let mu_index = columns.find(CycleColumn::Mu, |name| MU_NAMES.contains(&name))?;

        let mut time_s = Vec::new();
        let mut speed_mps = Vec::new();
        let mut mu = mu_index.map(|_| Vec::new());
        for (line, row_text) in lines {
            let fields: Vec<&str> = row_text.split(',').collect();
            if fields.len() != header.len() {
                return Err(CycleError::FieldCount {
                    file: file.to_owned(),
                    line,
                    expected: header.len(),
                    found: fields.len(),
                });
            }
            let time = parse_field(fields[time_index], CycleColumn::Time, file, line)?;
            match time_s.last() {
                None if time != 0.0 => {
                    return Err(CycleError::TimeNotZero {
                        file: file.to_owned(),
                        line,
                        time_s: time,
                    });
                }
                Some(&previous_s) if time <= previous_s => {
                    return Err(CycleError::TimeNotIncreasing {
                        file: file.to_owned(),
                        line,
                        previous_s,
                        time_s: time,
                    });
                }
                _ => {}
            }
            let speed = parse_field(fields[speed_index], CycleColumn::Speed, file, line)?;
            if speed < 0.0 {
                return Err(CycleError::NegativeSpeed {
                    file: file.to_owned(),
                    line,
                    speed_mps: speed * speed_factor,
                });
            }
            if let (Some(index), Some(mu_values)) = (mu_index, mu.as_mut()) {
                let value = parse_field(fields[index], CycleColumn::Mu, file, line)?;
                if !(value > 0.0 && value <= MU_MAX) {
                    return Err(CycleError::MuOutOfRange {
                        file: file.to_owned(),
                        line,
                        mu: value,
                    });
                }
                mu_values.push(value);
            }
            time_s.push(time);
            // `+ 0.0` turns -0 into 0.
            speed_mps.push(speed * speed_factor + 0.0);
        }
        if time_s.len() < 2 {
            return Err(CycleError::TooFewSamples {
                file: file.to_owned(),
                samples: time_s.len(),
            });
        }
        Ok(Cycle {
            name,
            time_s,
            speed_mps,
            mu,
        })
    }

    /// Reads a cycle CSV file.
    ///
    /// A missing path, a directory, a device, a file over 256 MiB, a binary or non-UTF-8 file
    /// each give their own error naming the path.
    pub fn from_csv_path(path: &Path) -> Result<Self, CycleError> {
        let file = path.display().to_string();
        let bytes = hev_files::read_bounded(path, "cycle CSV file", MAX_FILE_BYTES)?;
        let line_of = |offset: usize| bytes[..offset].iter().filter(|&&b| b == b'\n').count() + 1;
        if let Some(offset) = bytes.iter().position(|&b| b == 0) {
            return Err(CycleError::NotText {
                line: line_of(offset),
                file,
                reason: "NUL byte",
            });
        }
        let text = std::str::from_utf8(&bytes).map_err(|error| CycleError::NotText {
            line: line_of(error.valid_up_to()),
            file: file.clone(),
            reason: "invalid UTF-8",
        })?;
        let name = path
            .file_stem()
            .map(|stem| stem.to_string_lossy().into_owned())
            .unwrap_or_else(|| file.clone());
        Self::parse(text, &file, name)
    }

    /// A built-in cycle: `udds`, `hwfet`, `us06`, `wltc3b`, `nedc` or `ftp75`.
    ///
    /// Case, surrounding whitespace, `-` and `_` are ignored (`FTP-75` is `ftp75`). An unknown
    /// name gives an error listing the known ones.
    ///
    /// ```
    /// use hev_physics::cycle::Cycle;
    /// let ftp = Cycle::builtin("FTP-75")?;
    /// assert_eq!(ftp.name, "ftp75");
    /// assert_eq!(ftp.duration_s(), 1874.0);
    /// assert!(Cycle::builtin("jc08").unwrap_err().to_string().contains("udds"));
    /// # Ok::<(), hev_physics::cycle::CycleError>(())
    /// ```
    pub fn builtin(name: &str) -> Result<Self, CycleError> {
        let (canonical, text) = builtin_text(name).ok_or_else(|| CycleError::UnknownBuiltin {
            name: name.to_owned(),
            known: known_builtins(),
        })?;
        Self::parse(
            text,
            &format!("data/cycles/{canonical}.csv (built-in)"),
            canonical.to_owned(),
        )
    }

    /// The canonical names of the built-in cycles.
    pub fn builtin_names() -> &'static [&'static str] {
        &BUILTIN_NAMES
    }

    /// A built-in cycle if `name_or_path` is a built-in name (see [`Cycle::builtin`]), else the
    /// CSV file at that path. A built-in name wins over a file of the same name in the current
    /// directory; write `./udds` to read the file.
    pub fn load(name_or_path: &str) -> Result<Self, CycleError> {
        if builtin_text(name_or_path).is_some() {
            return Self::builtin(name_or_path);
        }
        match Self::from_csv_path(Path::new(name_or_path)) {
            Err(CycleError::File(FileError::NotFound { .. })) => {
                Err(CycleError::NotBuiltinOrFile {
                    name: name_or_path.to_owned(),
                    known: known_builtins(),
                })
            }
            other => other,
        }
    }

    /// The cycle linearly interpolated (speed and mu) onto t = 0, dt, 2 dt, ... up to the
    /// duration (a last partial step is dropped, so the new duration can be shorter by < dt).
    ///
    /// `dt_s` must be finite and > 0, and give at most 50 million samples.
    ///
    /// ```
    /// use hev_physics::cycle::Cycle;
    /// let cycle = Cycle::from_csv_str("time_s,speed_mps\n0,0\n2,4\n", "ramp")?;
    /// let fine = cycle.resample(0.5)?;
    /// assert_eq!(fine.time_s, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
    /// assert_eq!(fine.speed_mps, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    /// # Ok::<(), hev_physics::cycle::CycleError>(())
    /// ```
    pub fn resample(&self, dt_s: f64) -> Result<Self, CycleError> {
        let invalid = |reason| CycleError::InvalidStep {
            cycle: self.name.clone(),
            dt_s,
            reason,
        };
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(invalid("the step must be finite and > 0"));
        }
        let duration_s = self.duration_s();
        // The relative slack keeps the last sample when duration / dt is an integer up to
        // rounding (1874 / 0.1 = 18739.999...).
        let steps = (duration_s / dt_s * (1.0 + 1e-12)).floor();
        if !(steps.is_finite() && steps < MAX_RESAMPLED_SAMPLES as f64) {
            return Err(invalid("too many samples"));
        }
        // `steps` is a non-negative whole number below the limit, so the conversion is exact.
        let sample_count = steps as usize + 1;
        let time_s: Vec<f64> = (0..sample_count)
            .map(|k| (k as f64 * dt_s).min(duration_s))
            .collect();
        let speed_mps = time_s.iter().map(|&t| self.speed_at(t)).collect();
        let mu = self.mu.as_ref().map(|values| {
            time_s
                .iter()
                .map(|&t| interpolate(&self.time_s, values, t))
                .collect()
        });
        Ok(Cycle {
            name: self.name.clone(),
            time_s,
            speed_mps,
            mu,
        })
    }

    /// Time of the last sample, s (0 for an empty cycle).
    pub fn duration_s(&self) -> f64 {
        self.time_s.last().copied().unwrap_or(0.0)
    }

    /// Distance driven, m: the trapezoidal integral of speed over time.
    pub fn distance_m(&self) -> f64 {
        self.time_s
            .windows(2)
            .zip(self.speed_mps.windows(2))
            .map(|(t, v)| (t[1] - t[0]) * (v[0] + v[1]) / 2.0)
            .sum()
    }

    /// Highest reference speed, m/s (0 for an empty cycle).
    pub fn max_speed_mps(&self) -> f64 {
        self.speed_mps.iter().copied().fold(0.0, f64::max)
    }

    /// Reference speed at `t_s`, m/s: linear between samples, the first (last) value before
    /// (after) the cycle. NaN for a NaN time or an empty cycle.
    ///
    /// ```
    /// use hev_physics::cycle::Cycle;
    /// let cycle = Cycle::from_csv_str("t,speed\n0,0\n1,2\n", "ramp")?;
    /// assert_eq!(cycle.speed_at(0.25), 0.5);
    /// assert_eq!(cycle.speed_at(-3.0), 0.0);
    /// assert_eq!(cycle.speed_at(9.0), 2.0);
    /// # Ok::<(), hev_physics::cycle::CycleError>(())
    /// ```
    pub fn speed_at(&self, t_s: f64) -> f64 {
        interpolate(&self.time_s, &self.speed_mps, t_s)
    }

    /// The segment of `t_s` and its interpolation weight, as [`Cycle::speed_at`] finds them,
    /// for times that do not go back from one call to the next: `hint` carries the segment
    /// from the previous call (start with `usize::MAX`). `None` for an empty cycle.
    pub(crate) fn segment_from(&self, t_s: f64, hint: &mut usize) -> Option<(usize, f64)> {
        bracket_from(&self.time_s, t_s, hint)
    }

    /// Road friction at `t_s` (interpolated and clamped like [`Cycle::speed_at`]), or `None` when
    /// the cycle has no mu.
    pub fn mu_at(&self, t_s: f64) -> Option<f64> {
        self.mu
            .as_ref()
            .map(|values| interpolate(&self.time_s, values, t_s))
    }

    /// The cycle with every sample's mu set to `mu` (replacing any mu it had).
    ///
    /// `mu` must be in (0, 1.5].
    pub fn with_constant_mu(mut self, mu: f64) -> Result<Self, CycleError> {
        if !(mu > 0.0 && mu <= MU_MAX) {
            return Err(CycleError::InvalidConstantMu {
                cycle: self.name,
                mu,
            });
        }
        self.mu = Some(vec![mu; self.time_s.len()]);
        Ok(self)
    }
}
