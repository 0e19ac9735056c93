//! Drive-cycle loader: the shipped cycles against `data/cycles/PROVENANCE.md`, the CSV dialect,
//! every error with its line, unit conversion, resampling, and robustness on arbitrary input.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hev_physics::cycle::{Cycle, CycleColumn, CycleError, FileError};
use proptest::prelude::*;

#[path = "../../hev-tables/tests/support/scratch_dir.rs"]
mod scratch_dir;
use scratch_dir::ScratchDir;

const MPS_PER_MPH: f64 = 0.44704;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// One row of a provenance summary table: the cells by column header, as written.
type ProvenanceRow = BTreeMap<String, String>;

/// The rows of every `| file | rows | duration s | ... |` table of a PROVENANCE.md (the standard
/// cycles' and the scenarios'), keyed by file name.
fn provenance_table(markdown: &str) -> BTreeMap<String, ProvenanceRow> {
    let cells = |line: &str| -> Vec<String> {
        line.trim()
            .trim_matches('|')
            .split('|')
            .map(|cell| cell.trim().to_owned())
            .collect()
    };
    let mut table = BTreeMap::new();
    let mut lines = markdown.lines();
    while let Some(line) = lines.next() {
        if !line.starts_with("| file |") {
            continue;
        }
        let header = cells(line);
        for line in lines.by_ref().take_while(|line| line.starts_with('|')) {
            if line.starts_with("|---") {
                continue;
            }
            let row: ProvenanceRow = header.iter().cloned().zip(cells(line)).collect();
            let file = row["file"].clone();
            assert!(
                table.insert(file.clone(), row).is_none(),
                "{file} is documented twice"
            );
        }
    }
    assert!(
        !table.is_empty(),
        "PROVENANCE.md has a `| file | ...` table"
    );
    table
}

/// The low-friction scenarios (`scripts/make-scenarios`), the standard cycle each is built on and
/// the second of it the scenario starts at.
const SCENARIOS: [(&str, &str, usize); 5] = [
    ("ftp75_winter", "ftp75", 0),
    ("us06_snow", "us06", 0),
    ("udds_ice", "udds", 0),
    ("wltc3b_snow", "wltc3b", 0),
    ("launch_ice", "udds", 1187),
];

fn is_scenario(name: &str) -> bool {
    SCENARIOS.iter().any(|(scenario, _, _)| *scenario == name)
}

fn shipped_provenance() -> BTreeMap<String, ProvenanceRow> {
    let path = repo_root().join("data/cycles/PROVENANCE.md");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    provenance_table(&text)
}

/// The number in a cell, and half a unit of its last printed digit (the rounding tolerance).
fn figure(row: &ProvenanceRow, column: &str) -> (f64, f64) {
    let text = row
        .get(column)
        .unwrap_or_else(|| panic!("no column '{column}' in {row:?}"));
    let value: f64 = text
        .parse()
        .unwrap_or_else(|_| panic!("'{text}' in column '{column}' is not a number"));
    let decimals = text
        .split_once('.')
        .map_or(0, |(_, fraction)| fraction.len());
    (value, 0.5 * 10f64.powi(-(decimals as i32)) + 1e-9)
}

fn parse(text: &str) -> Result<Cycle, CycleError> {
    Cycle::from_csv_str(text, "test.csv")
}

fn parse_ok(text: &str) -> Cycle {
    parse(text).unwrap_or_else(|e| panic!("{text:?} should parse: {e}"))
}

fn parse_err(text: &str) -> CycleError {
    match parse(text) {
        Ok(cycle) => panic!("{text:?} should fail, parsed {cycle:?}"),
        Err(error) => error,
    }
}

/// Parses `$text`, which must fail with an error matching `$pattern`; gives the error.
macro_rules! parse_error_matching {
    ($text:expr, $pattern:pat) => {{
        let error = parse_err($text);
        assert!(matches!(error, $pattern), "{error:?}");
        error
    }};
}

// --- the shipped cycles ---------------------------------------------------------------------

#[test]
fn every_builtin_has_a_provenance_row_and_vice_versa() {
    let table = shipped_provenance();
    let documented: Vec<String> = table.keys().cloned().collect();
    let mut shipped: Vec<String> = Cycle::builtin_names()
        .iter()
        .map(|name| format!("{name}.csv"))
        .collect();
    shipped.sort();
    assert_eq!(documented, shipped);
}

#[test]
fn builtin_cycles_match_their_provenance_figures() {
    let table = shipped_provenance();
    for name in Cycle::builtin_names() {
        let cycle = Cycle::builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let row = &table[&format!("{name}.csv")];

        let (rows, _) = figure(row, "rows");
        assert_eq!(cycle.time_s.len() as f64, rows, "{name}: rows");

        let (duration_s, _) = figure(row, "duration s");
        assert_eq!(cycle.duration_s(), duration_s, "{name}: duration");

        let (distance_km, printed_tolerance_km) = figure(row, "distance km");
        let actual_km = cycle.distance_m() / 1000.0;
        assert!(
            (actual_km - distance_km).abs() <= 0.005 * distance_km,
            "{name}: distance {actual_km} km vs {distance_km} km: more than 0.5 % apart"
        );
        assert!(
            (actual_km - distance_km).abs() <= printed_tolerance_km,
            "{name}: distance {actual_km} km does not round to the documented {distance_km} km"
        );

        let (max_kmh, printed_tolerance_kmh) = figure(row, "max km/h");
        let actual_kmh = cycle.max_speed_mps() * 3.6;
        assert!(
            (actual_kmh - max_kmh).abs() <= printed_tolerance_kmh,
            "{name}: max {actual_kmh} km/h vs documented {max_kmh} km/h"
        );
    }
}

#[test]
fn builtin_cycles_are_1hz_from_zero_and_only_the_scenarios_have_mu() {
    for name in Cycle::builtin_names() {
        let cycle = Cycle::builtin(name).expect("builtin parses");
        assert_eq!(cycle.name, *name);
        assert_eq!(
            cycle.mu.is_some(),
            is_scenario(name),
            "{name}: a mu column exactly on the scenarios"
        );
        for (index, &time_s) in cycle.time_s.iter().enumerate() {
            assert_eq!(time_s, index as f64, "{name}: sample {index}");
        }
        assert!(cycle.speed_mps.iter().all(|v| v.is_finite() && *v >= 0.0));
        // Every standard cycle starts and ends at rest.
        assert_eq!(cycle.speed_mps.first(), Some(&0.0), "{name} starts at rest");
        assert_eq!(cycle.speed_mps.last(), Some(&0.0), "{name} ends at rest");
    }
}

/// Each scenario is its standard cycle's speed trace, unchanged, with a friction trace of the
/// documented surfaces (dry 0.9, wet 0.5, snow 0.3, ice 0.15) joined by ramps of 2 s.
#[test]
fn scenarios_are_standard_traces_with_ramped_surfaces() {
    const SURFACES: [f64; 4] = [0.9, 0.5, 0.3, 0.15];
    for (name, source, first_s) in SCENARIOS {
        assert!(Cycle::builtin_names().contains(&name), "{name} is built in");
        let scenario = Cycle::builtin(name).expect("scenario");
        let base = Cycle::builtin(source).expect("source");
        let n = scenario.speed_mps.len();
        assert_eq!(
            scenario.speed_mps,
            base.speed_mps[first_s..first_s + n],
            "{name}: speeds of {source}"
        );
        let mu = scenario.mu.as_ref().expect("mu");
        assert!(
            mu.iter().any(|&m| m == 0.15 || m == 0.3),
            "{name} has snow or ice"
        );
        for (k, pair) in mu.windows(2).enumerate() {
            // a ramp of 2 s moves mu by at most half of the largest jump between surfaces per s
            let step = (pair[1] - pair[0]).abs();
            assert!(
                step <= 0.5 * (0.9 - 0.15) + 1e-9,
                "{name}: mu jumps by {step} at t = {k} s"
            );
        }
        for (k, window) in mu.windows(3).enumerate() {
            // at least every other sample sits on a surface level (ramps are 2 s long)
            assert!(
                window.iter().any(|m| SURFACES.contains(m)),
                "{name}: no surface level in t = {k}..{} s: {window:?}",
                k + 2
            );
        }
    }
}

#[test]
fn scenario_names_take_the_builtin_spellings() {
    let winter = Cycle::builtin("ftp75_winter").expect("ftp75_winter");
    assert_eq!(Cycle::builtin("FTP75-Winter").expect("spelling"), winter);
    assert_eq!(Cycle::load("ftp75_winter").expect("by name"), winter);
    let path = repo_root().join("data/cycles/ftp75_winter.csv");
    let from_file = Cycle::load(path.to_str().expect("utf-8 path")).expect("by path");
    assert_eq!(from_file, winter, "file and built-in give the same cycle");
}

#[test]
fn ftp75_is_udds_followed_by_udds_bag_1() {
    // FTP-75 without the soak: UDDS t = 0..end, then UDDS t = 1..=505 s (bag 1, the hot start).
    const BAG_1_END_S: usize = 505;
    let udds = Cycle::builtin("udds").expect("udds");
    let ftp75 = Cycle::builtin("ftp75").expect("ftp75");
    let mut expected = udds.speed_mps.clone();
    expected.extend_from_slice(&udds.speed_mps[1..=BAG_1_END_S]);
    assert_eq!(ftp75.speed_mps, expected);
    assert_eq!(ftp75.duration_s(), udds.duration_s() + BAG_1_END_S as f64);
}

#[test]
fn builtin_names_ignore_case_whitespace_and_separators() {
    let udds = Cycle::builtin("udds").expect("udds");
    assert_eq!(Cycle::builtin("UDDS").expect("UDDS"), udds);
    assert_eq!(Cycle::builtin("  Udds ").expect("padded"), udds);
    assert_eq!(
        Cycle::builtin("FTP-75").expect("FTP-75"),
        Cycle::builtin("ftp75").expect("ftp75")
    );
    assert_eq!(Cycle::builtin("WLTC_3b").expect("WLTC_3b").name, "wltc3b");
}

#[test]
fn unknown_builtin_lists_the_known_names() {
    let error = Cycle::builtin("jc08").expect_err("jc08 is not shipped");
    assert!(
        matches!(error, CycleError::UnknownBuiltin { .. }),
        "{error:?}"
    );
    let message = error.to_string();
    assert!(message.contains("jc08"), "{message}");
    for name in Cycle::builtin_names() {
        assert!(message.contains(name), "{message} lacks {name}");
    }
}

#[test]
fn load_takes_a_builtin_name_or_a_path() {
    let udds = Cycle::builtin("udds").expect("udds");
    assert_eq!(Cycle::load("Udds").expect("by name"), udds);
    let path = repo_root().join("data/cycles/udds.csv");
    let from_file = Cycle::load(path.to_str().expect("utf-8 path")).expect("by path");
    assert_eq!(from_file, udds, "file and built-in give the same cycle");

    let error = Cycle::load("no-such-cycle").expect_err("neither name nor file");
    assert!(
        matches!(error, CycleError::NotBuiltinOrFile { .. }),
        "{error:?}"
    );
    let message = error.to_string();
    for needle in ["no-such-cycle", "ftp75"] {
        assert!(message.contains(needle), "{message}");
    }
}

/// The extra cycles of the shared data set (not shipped) load from their files.
#[test]
fn shared_extra_cycles_load_by_path() {
    let shared = repo_root().join("../shared/cycles");
    if !shared.is_dir() {
        eprintln!(
            "notice: {} is absent; skipping the extra-cycle check",
            shared.display()
        );
        return;
    }
    let documented = std::fs::read_to_string(shared.join("PROVENANCE.md"))
        .map(|text| provenance_table(&text))
        .unwrap_or_default();
    for name in ["jn1015", "india_hwy", "india_urban"] {
        let path = shared.join(format!("{name}.csv"));
        let cycle = Cycle::load(path.to_str().expect("utf-8 path"))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(cycle.name, name);
        assert!(
            cycle.duration_s() > 0.0 && cycle.distance_m() > 0.0,
            "{name}"
        );
        if let Some(row) = documented.get(&format!("{name}.csv")) {
            let (duration_s, _) = figure(row, "duration s");
            assert_eq!(cycle.duration_s(), duration_s, "{name}: duration");
            let (distance_km, tolerance_km) = figure(row, "distance km");
            let actual_km = cycle.distance_m() / 1000.0;
            assert!(
                (actual_km - distance_km).abs() <= tolerance_km,
                "{name}: {actual_km} km vs documented {distance_km} km"
            );
        }
    }
}

// --- the CSV dialect ------------------------------------------------------------------------

#[test]
fn every_time_alias_is_accepted() {
    for alias in [
        "time_s",
        "time",
        "t",
        "cycSecs",
        "time_seconds",
        "time[s]",
        "time (s)",
        "TIME_S",
        " Time ",
    ] {
        let cycle = parse_ok(&format!("{alias},speed_mps\n0,1\n1,2\n"));
        assert_eq!(cycle.time_s, vec![0.0, 1.0], "{alias}");
        assert_eq!(cycle.speed_mps, vec![1.0, 2.0], "{alias}");
    }
}

#[test]
fn every_speed_alias_is_accepted_with_its_unit() {
    let aliases = [
        ("speed_mps", 1.0),
        ("cycMps", 1.0),
        ("speed_meters_per_second", 1.0),
        ("speed", 1.0),
        ("Speed_MPS", 1.0),
        ("speed_kmh", 1.0 / 3.6),
        ("speed_kph", 1.0 / 3.6),
        ("speed_km_h", 1.0 / 3.6),
        ("speed[km/h]", 1.0 / 3.6),
        ("speed (km/h)", 1.0 / 3.6),
        ("SPEED (KM/H)", 1.0 / 3.6),
        ("speed_mph", MPS_PER_MPH),
        ("speed[m/s]", 1.0),
        ("speed (m/s)", 1.0),
        ("speed[mph]", MPS_PER_MPH),
        ("Speed (MPH)", MPS_PER_MPH),
    ];
    for (alias, mps_per_unit) in aliases {
        let cycle = parse_ok(&format!("time_s,{alias}\n0,0\n1,36\n"));
        let expected = 36.0 * mps_per_unit;
        assert!(
            (cycle.speed_mps[1] - expected).abs() <= 1e-12 * expected,
            "{alias}: {} m/s, expected {expected}",
            cycle.speed_mps[1]
        );
    }
}

#[test]
fn kmh_and_mph_convert_to_mps() {
    let kmh = parse_ok("time_s,speed_kmh\n0,0\n1,36\n2,90\n");
    assert_eq!(kmh.speed_mps, vec![0.0, 10.0, 25.0]);
    let mph = parse_ok("time_s,speed_mph\n0,0\n1,10\n2,60\n");
    assert!(
        (mph.speed_mps[1] - 4.4704).abs() < 1e-12,
        "{:?}",
        mph.speed_mps
    );
    assert!(
        (mph.speed_mps[2] - 26.8224).abs() < 1e-12,
        "{:?}",
        mph.speed_mps
    );
}

#[test]
fn bom_comments_blank_lines_crlf_and_extra_columns_are_tolerated() {
    let text = "\u{feff}# a comment\r\n\r\ntime_seconds , speed_meters_per_second , grade, road\r\n\
                0,0,0,urban\r\n  # mid-file comment\r\n1,1.5,0.01,urban\r\n\r\n2,3,,x\r\n";
    let cycle = parse_ok(text);
    assert_eq!(cycle.time_s, vec![0.0, 1.0, 2.0]);
    assert_eq!(cycle.speed_mps, vec![0.0, 1.5, 3.0]);
    assert!(cycle.mu.is_none());
}

#[test]
fn mu_column_is_read() {
    let cycle = parse_ok("time_s,speed_mps,MU\n0,0,0.8\n1,1,0.3\n2,1,1.5\n");
    assert_eq!(cycle.mu, Some(vec![0.8, 0.3, 1.5]));
    assert_eq!(cycle.mu_at(0.5), Some(0.55));
    assert_eq!(cycle.mu_at(10.0), Some(1.5));
}

#[test]
fn source_file_stem_names_the_cycle() {
    let cycle = Cycle::from_csv_str("t,speed\n0,0\n1,1\n", "/some/dir/my_route.csv").expect("ok");
    assert_eq!(cycle.name, "my_route");
}

// --- errors, each with its line ---------------------------------------------------------------

#[test]
fn empty_text_is_rejected() {
    for text in ["", "\n\n", "# only a comment\n  \n"] {
        let message = parse_error_matching!(text, CycleError::Empty { .. }).to_string();
        assert!(message.starts_with("test.csv"), "{text:?}: {message}");
    }
}

#[test]
fn header_only_or_one_sample_is_too_few() {
    parse_error_matching!(
        "time_s,speed_mps\n",
        CycleError::TooFewSamples { samples: 0, .. }
    );
    parse_error_matching!(
        "time_s,speed_mps\n0,0\n",
        CycleError::TooFewSamples { samples: 1, .. }
    );
}

#[test]
fn a_missing_column_lists_the_columns_found() {
    // text, header line, the missing column, the columns found, what the message names
    let cases = [
        (
            "# comment\nseconds,speed_mps\n0,0\n1,1\n",
            2,
            CycleColumn::Time,
            "seconds, speed_mps",
            ["test.csv:2:", "time_s"],
        ),
        (
            "time_s,velocity,grade\n0,0,0\n1,1,0\n",
            1,
            CycleColumn::Speed,
            "time_s, velocity, grade",
            ["test.csv:1:", "speed_kmh"],
        ),
    ];
    for (text, header_line, missing, columns, named) in cases {
        let error = parse_err(text);
        match &error {
            CycleError::MissingColumn {
                line,
                column,
                found,
                ..
            } => {
                assert_eq!(*line, header_line, "{text:?}");
                assert_eq!(*column, missing, "{text:?}");
                assert_eq!(found, columns, "{text:?}");
            }
            other => panic!("{other:?}"),
        }
        let message = error.to_string();
        assert!(message.starts_with(named[0]), "{message}");
        for needle in [columns, named[1]] {
            assert!(message.contains(needle), "{message}");
        }
    }
}

#[test]
fn two_columns_for_one_quantity_are_rejected() {
    parse_error_matching!(
        "time,t,speed\n0,0,0\n1,1,1\n",
        CycleError::DuplicateColumn {
            line: 1,
            column: CycleColumn::Time,
            ..
        }
    );
    parse_error_matching!(
        "time_s,speed_mps,speed_kmh\n0,0,0\n1,1,3.6\n",
        CycleError::DuplicateColumn {
            column: CycleColumn::Speed,
            ..
        }
    );
}

#[test]
fn wrong_field_count_names_the_line() {
    let error = parse_error_matching!(
        "time_s,speed_mps\n0,0\n# comment\n\n1,1,9\n2,2\n",
        CycleError::FieldCount {
            line: 5,
            expected: 2,
            found: 3,
            ..
        }
    );
    assert!(error.to_string().starts_with("test.csv:5:"), "{error}");
    parse_error_matching!(
        "time_s,speed_mps\n0,0\n1\n",
        CycleError::FieldCount {
            line: 3,
            found: 1,
            ..
        }
    );
}

#[test]
fn non_numeric_field_is_quoted() {
    let error = parse_err("time_s,speed_mps\n0,0\n1,fast\n");
    match &error {
        CycleError::NotNumeric {
            line,
            column,
            field,
            ..
        } => {
            assert_eq!(
                (*line, *column, field.as_str()),
                (3, CycleColumn::Speed, "fast")
            );
        }
        other => panic!("{other:?}"),
    }
    assert!(error.to_string().contains("\"fast\""), "{error}");
    let error = parse_err("time_s,speed_mps\n0,0\n,1\n");
    assert!(
        matches!(&error, CycleError::NotNumeric { line: 3, column: CycleColumn::Time, field, .. } if field.is_empty()),
        "{error:?}"
    );
}

#[test]
fn non_finite_values_are_rejected() {
    for (text, line, column) in [
        ("time_s,speed_mps\n0,0\n1,inf\n", 3, CycleColumn::Speed),
        ("time_s,speed_mps\n0,0\nNaN,1\n", 3, CycleColumn::Time),
        (
            "time_s,speed_mps,mu\n0,0,0.8\n1,1,nan\n",
            3,
            CycleColumn::Mu,
        ),
    ] {
        let error = parse_err(text);
        match &error {
            CycleError::NonFinite {
                line: l, column: c, ..
            } => {
                assert_eq!((*l, *c), (line, column), "{text:?}");
            }
            other => panic!("{text:?}: {other:?}"),
        }
    }
}

#[test]
fn time_must_increase_strictly() {
    parse_error_matching!(
        "time_s,speed_mps\n0,0\n1,1\n1,2\n",
        CycleError::TimeNotIncreasing { line: 4, .. }
    );
    let error = parse_error_matching!(
        "time_s,speed_mps\n0,0\n2,1\n1.5,2\n",
        CycleError::TimeNotIncreasing { line: 4, .. }
    );
    assert!(error.to_string().contains("1.5"), "{error}");
}

#[test]
fn negative_speed_is_rejected() {
    let error = parse_err("time_s,speed_kmh\n0,0\n1,-3.6\n");
    match error {
        CycleError::NegativeSpeed {
            line, speed_mps, ..
        } => {
            assert_eq!(line, 3);
            assert!(
                (speed_mps + 1.0).abs() < 1e-12,
                "reported in m/s: {speed_mps}"
            );
        }
        other => panic!("{other:?}"),
    }
    // -0 is zero, not negative.
    assert_eq!(parse_ok("time_s,speed_mps\n0,-0\n1,1\n").speed_mps[0], 0.0);
}

#[test]
fn mu_outside_range_is_rejected() {
    for bad in ["0", "-0.1", "1.6"] {
        let error = parse_err(&format!("time_s,speed_mps,mu\n0,0,0.9\n1,1,{bad}\n"));
        assert!(
            matches!(error, CycleError::MuOutOfRange { line: 3, .. }),
            "{bad}: {error:?}"
        );
    }
}

#[test]
fn time_must_start_at_zero() {
    parse_error_matching!(
        "time_s,speed_mps\n# shifted\n5,0\n6,1\n",
        CycleError::TimeNotZero { line: 3, .. }
    );
}

#[test]
fn file_errors_are_clear() {
    let scratch = ScratchDir::new("hev-physics-cycles-files");

    // (crate hev-files tests each way a file fails to be read)
    let error = Cycle::from_csv_path(&scratch.0).expect_err("directory");
    assert!(
        matches!(error, CycleError::File(FileError::IsDirectory { .. })),
        "{error:?}"
    );
    assert!(
        error.to_string().contains("not a cycle CSV file"),
        "{error}"
    );

    // a binary file and a Latin-1 one: not text, from line 3
    let not_text: [(&str, &[u8]); 2] = [
        ("binary.csv", b"time_s,speed_mps\n0,0\n\x00\x01\x02"),
        ("latin1.csv", b"time_s,speed_mps\n0,0\n1,1 \xe9\n"),
    ];
    for (name, bytes) in not_text {
        let path = scratch.0.join(name);
        std::fs::write(&path, bytes).expect("write");
        let error = Cycle::from_csv_path(&path).expect_err(name);
        assert!(
            matches!(error, CycleError::NotText { line: 3, .. }),
            "{error:?}"
        );
        assert!(error.to_string().contains(&format!("{name}:3:")), "{error}");
    }

    let good = scratch.0.join("good_route.csv");
    std::fs::write(&good, "time_s,speed_mps\n0,0\n1,2\n").expect("write");
    let cycle = Cycle::from_csv_path(&good).expect("good file");
    assert_eq!(cycle.name, "good_route");

    // Errors inside a file name the path.
    let bad = scratch.0.join("bad.csv");
    std::fs::write(&bad, "time_s,speed_mps\n0,0\n1,-1\n").expect("write");
    let message = Cycle::from_csv_path(&bad)
        .expect_err("negative")
        .to_string();
    assert!(message.contains("bad.csv:3:"), "{message}");
}

// --- interpolation and resampling ---------------------------------------------------------------

#[test]
fn speed_at_is_linear_exact_at_samples_and_clamped() {
    let cycle = parse_ok("time_s,speed_mps\n0,1\n2,5\n3,2\n");
    // (time, speed): at the samples, between them, and clamped outside the cycle
    let expected = [(0.0, 1.0), (2.0, 5.0), (3.0, 2.0), (1.0, 3.0), (2.5, 3.5)];
    let clamped = [(-1.0, 1.0), (100.0, 2.0), (f64::INFINITY, 2.0)];
    for (t_s, speed_mps) in expected.into_iter().chain(clamped) {
        assert_eq!(cycle.speed_at(t_s), speed_mps, "at {t_s} s");
    }
    assert!(cycle.speed_at(f64::NAN).is_nan());
    assert_eq!(cycle.mu_at(1.0), None);
}

#[test]
fn summary_figures_of_a_small_cycle() {
    let cycle = parse_ok("time_s,speed_mps\n0,0\n10,10\n20,10\n25,0\n");
    assert_eq!(cycle.duration_s(), 25.0);
    assert_eq!(cycle.distance_m(), 50.0 + 100.0 + 25.0);
    assert_eq!(cycle.max_speed_mps(), 10.0);
}

fn relative_difference(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn resampling_to_a_finer_step_keeps_distance() {
    for name in Cycle::builtin_names() {
        let cycle = Cycle::builtin(name).expect("builtin");
        let fine = cycle.resample(0.1).expect("resample");
        assert_eq!(fine.time_s.len(), cycle.time_s.len() * 10 - 9, "{name}");
        assert_eq!(fine.duration_s(), cycle.duration_s(), "{name}");
        // Every 1 s breakpoint is on the 0.1 s grid, so the piecewise-linear trace is unchanged.
        assert!(
            relative_difference(fine.distance_m(), cycle.distance_m()) < 1e-9,
            "{name}: {} m vs {} m",
            fine.distance_m(),
            cycle.distance_m()
        );
        assert!(
            fine.time_s
                .windows(2)
                .all(|w| (w[1] - w[0] - 0.1).abs() < 1e-9)
        );
    }
}

#[test]
fn resampling_to_a_coarser_step_keeps_distance_within_a_tenth_of_a_percent() {
    for name in Cycle::builtin_names() {
        let cycle = Cycle::builtin(name).expect("builtin");
        let coarse = cycle.resample(2.0).expect("resample");
        // An odd duration loses its last 1 s step; compare over the span both cover.
        let expected_duration_s = (cycle.duration_s() / 2.0).floor() * 2.0;
        assert_eq!(coarse.duration_s(), expected_duration_s, "{name}");
        assert_eq!(
            coarse.speed_mps[1], cycle.speed_mps[2],
            "{name}: exact at t = 2 s"
        );
        let covered = expected_duration_s as usize + 1;
        let reference = Cycle {
            time_s: cycle.time_s[..covered].to_vec(),
            speed_mps: cycle.speed_mps[..covered].to_vec(),
            ..cycle.clone()
        };
        let difference = relative_difference(coarse.distance_m(), reference.distance_m());
        // Dropping every other 1 Hz sample cuts the corners of the trace; 0.1 % is generous.
        assert!(
            difference < 1e-3,
            "{name}: distance changed by {difference}"
        );
    }
}

#[test]
fn resampling_drops_a_last_partial_step_and_interpolates_mu() {
    let cycle = parse_ok("time_s,speed_mps,mu\n0,0,0.2\n1,2,0.4\n2.5,2,1.0\n");
    let resampled = cycle.resample(1.0).expect("resample");
    assert_eq!(resampled.time_s, vec![0.0, 1.0, 2.0]);
    assert_eq!(resampled.speed_mps, vec![0.0, 2.0, 2.0]);
    let mu = resampled.mu.expect("mu carried over");
    assert_eq!(mu.len(), 3);
    assert!((mu[2] - 0.8).abs() < 1e-12, "{mu:?}");
}

#[test]
fn resampling_rejects_bad_steps() {
    let cycle = Cycle::builtin("udds").expect("udds");
    for dt_s in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-300] {
        let error = cycle.resample(dt_s).expect_err("bad step");
        assert!(
            matches!(error, CycleError::InvalidStep { .. }),
            "{dt_s}: {error:?}"
        );
    }
}

#[test]
fn constant_mu_is_validated_and_applied() {
    let cycle = Cycle::builtin("hwfet").expect("hwfet");
    let wet = cycle.clone().with_constant_mu(0.4).expect("valid mu");
    assert_eq!(wet.mu.as_ref().map(Vec::len), Some(cycle.time_s.len()));
    assert_eq!(wet.mu_at(123.4), Some(0.4));
    for bad in [0.0, -0.5, 1.51, f64::NAN, f64::INFINITY] {
        let error = cycle.clone().with_constant_mu(bad).expect_err("invalid mu");
        assert!(
            matches!(error, CycleError::InvalidConstantMu { .. }),
            "{bad}: {error:?}"
        );
    }
}

// --- robustness -------------------------------------------------------------------------------

/// What every successfully parsed cycle guarantees.
fn assert_invariants(cycle: &Cycle) {
    assert!(cycle.time_s.len() >= 2);
    assert_eq!(cycle.time_s.len(), cycle.speed_mps.len());
    assert_eq!(cycle.time_s[0], 0.0);
    assert!(cycle.time_s.windows(2).all(|w| w[1] > w[0]));
    assert!(cycle.speed_mps.iter().all(|v| v.is_finite() && *v >= 0.0));
    if let Some(mu) = &cycle.mu {
        assert_eq!(mu.len(), cycle.time_s.len());
        assert!(mu.iter().all(|m| *m > 0.0 && *m <= 1.5));
    }
}

proptest! {
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        if let Ok(cycle) = Cycle::from_csv_str(&text, "fuzz") {
            assert_invariants(&cycle);
        }
    }

    #[test]
    fn csv_like_text_never_panics(
        header in prop::sample::select(vec![
            "time_s,speed_mps", "t,speed_kmh,mu", "time,speed_mph,grade", "cycSecs,cycMps", "x",
        ]),
        body in "[0-9a-z,.+#\\-\n \u{feff}]{0,300}",
        t_probe in any::<f64>(),
        dt_s in any::<f64>(),
    ) {
        let text = format!("{header}\n{body}");
        if let Ok(cycle) = Cycle::from_csv_str(&text, "fuzz") {
            assert_invariants(&cycle);
            let speed = cycle.speed_at(t_probe);
            prop_assert!(speed.is_nan() == t_probe.is_nan());
            if let Ok(resampled) = cycle.resample(dt_s.abs().max(1e-3)) {
                assert_invariants(&resampled);
            }
        }
    }

    #[test]
    fn well_formed_cycles_parse_and_interpolate_within_bounds(
        steps_s in proptest::collection::vec(0.01f64..10.0, 1..50),
        speeds_mps in proptest::collection::vec(0.0f64..60.0, 51),
        t_probe in -10.0f64..600.0,
    ) {
        let mut text = String::from("time_s,speed_mps\n0,");
        text.push_str(&speeds_mps[0].to_string());
        let mut time_s = 0.0;
        for (step, speed) in steps_s.iter().zip(&speeds_mps[1..]) {
            time_s += step;
            text.push_str(&format!("\n{time_s},{speed}"));
        }
        let cycle = Cycle::from_csv_str(&text, "generated").expect("well-formed");
        assert_invariants(&cycle);
        prop_assert_eq!(cycle.time_s.len(), steps_s.len() + 1);
        let speed = cycle.speed_at(t_probe);
        prop_assert!(speed >= 0.0 && speed <= cycle.max_speed_mps());
    }

    /// Hand-built cycles that break the invariants still never panic.
    #[test]
    fn hand_built_cycles_never_panic(
        time_s in proptest::collection::vec(any::<f64>(), 0..6),
        speed_mps in proptest::collection::vec(any::<f64>(), 0..6),
        t_probe in any::<f64>(),
    ) {
        let cycle = Cycle { name: "hand".into(), time_s, speed_mps, mu: None };
        let _ = cycle.speed_at(t_probe);
        let _ = cycle.distance_m();
        let _ = cycle.max_speed_mps();
        let _ = cycle.resample(1.0);
    }
}
