//! The PNG plots of `hevdp solve` and `hevdp compare`, drawn from a short synthetic trace: every
//! file is written, is a PNG (signature, IHDR first, IEND last) and has the size reported.
//!
//! The plots need the DejaVu Sans font (Debian's fonts-dejavu-core, installed by scripts/setup);
//! where it is absent the tests print a notice and pass without drawing.

use std::path::Path;

use hevdp::plots::{self, PlotFile};
use hevdp::problems::{Summary, TraceRow};

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// A scratch folder for the plots of `test`, or None, with a notice, where the font is absent.
fn scratch_or_skip(test: &str) -> Option<tempfile::TempDir> {
    match plots::font_path() {
        Ok(_) => Some(tempfile::tempdir().unwrap()),
        Err(why) => {
            println!("SKIPPED {test}: {why}");
            None
        }
    }
}

/// Width and height from the IHDR chunk, after checking the signature and the closing IEND.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.len() > 2000,
        "{}: only {} bytes",
        path.display(),
        bytes.len()
    );
    assert_eq!(bytes[..8], PNG_SIGNATURE, "{}: not a PNG", path.display());
    assert_eq!(
        &bytes[8..12],
        &13u32.to_be_bytes(),
        "{}: IHDR length",
        path.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR", "{}: first chunk", path.display());
    assert_eq!(
        &bytes[bytes.len() - 8..bytes.len() - 4],
        b"IEND",
        "{}: last chunk",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

fn check(files: &[PlotFile], dir: &Path, expected: &[(&str, u32, u32)]) {
    let names: Vec<_> = files
        .iter()
        .map(|f| f.path.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    let want: Vec<_> = expected.iter().map(|e| e.0.to_string()).collect();
    assert_eq!(names, want);
    for (f, &(name, w, h)) in files.iter().zip(expected) {
        assert_eq!(f.path, dir.join(name));
        assert_eq!((f.width, f.height), (w, h), "{name}: reported size");
        assert_eq!(png_size(&f.path), (w, h), "{name}: IHDR size");
    }
}

/// A 3-minute trace through every mode: launch on the motor, cruise with the engine (assisted,
/// alone, charging), braking with and without regeneration, and stops.
fn synthetic_trace(problem: &str) -> Vec<TraceRow> {
    let n = 180;
    (0..n)
        .map(|k| {
            let t = k as f64;
            let phase = k % 60;
            let speed = if !(5..55).contains(&phase) {
                0.0
            } else if phase < 25 {
                (phase - 5) as f64 * 1.0
            } else if phase < 40 {
                20.0
            } else {
                20.0 - (phase - 40) as f64 * 20.0 / 15.0
            };
            let accel = match phase {
                5..=24 => 1.0,
                40..=54 => -1.33,
                _ => 0.0,
            };
            let torque = 1350.0 * accel + 60.0 * (speed > 0.0) as u8 as f64;
            let (mode, tsr): (u8, f64) = if speed == 0.0 {
                (0, 0.0)
            } else if accel > 0.0 && phase < 10 {
                (1, 0.0)
            } else if accel > 0.0 {
                (2, 0.6)
            } else if accel < 0.0 && phase < 48 {
                (5, 0.0)
            } else if accel < 0.0 {
                (6, 0.0)
            } else if phase < 32 {
                (3, 1.0)
            } else {
                (4, 1.5)
            };
            let (mode, tsr) = if problem == "vsc" && mode != 0 {
                (if torque < 0.0 { 6 } else { 3 }, 1.0)
            } else {
                (mode, tsr)
            };
            let tsf = match problem {
                "em" => 0.593,
                _ => (0.3 + 0.1 * (phase % 8) as f64).min(1.0),
            };
            let slip_front = 0.004 * accel + 0.001 * (speed > 0.0) as u8 as f64;
            let slip_rear = 0.002 * accel;
            let fuel = if tsr > 0.0 { 0.4 + 0.05 * speed } else { 0.0 };
            TraceRow {
                time_s: t,
                speed_mps: speed,
                accel_mps2: accel,
                gear: if speed > 0.0 {
                    1 + (speed / 6.0) as u8
                } else {
                    0
                },
                mu: 0.9,
                torque_demand_nm: torque,
                soc: if problem == "vsc" {
                    0.5
                } else {
                    0.5 + 0.01 * (t / 30.0).sin()
                },
                rrsr: 0.5 - 0.01 * accel.max(0.0) * tsf,
                slip: (slip_front.abs() + slip_rear.abs()) / 2.0,
                rrsr_slip: (slip_rear - slip_front).abs(),
                slip_front,
                slip_rear,
                tsr,
                tsf,
                split_mean: tsf,
                fuel_rate_g_per_s: fuel,
                mode,
                shaft_speed_rad_s: if speed > 0.0 {
                    80.0 + 10.0 * speed
                } else {
                    0.0
                },
                engine_torque_nm: 40.0 * tsr,
                motor_torque_nm: 20.0 * (1.0 - tsr),
                battery_power_w: 8000.0 * (1.0 - tsr),
            }
        })
        .collect()
}

fn summary(problem: &str, trace: &[TraceRow]) -> Summary {
    let fuel_g = trace.iter().map(|r| r.fuel_rate_g_per_s).sum();
    Summary {
        problem: problem.to_string(),
        cycle: "synthetic".to_string(),
        mu_mean: 0.9,
        grid: serde_json::json!({
            "soc": {"min": 0.4, "max": 0.7, "points": 61},
            "rrsr": {"min": 0.3, "max": 0.7, "points": 41},
            "tsr": {"min": 0.0, "max": 2.0, "points": 21},
            "tsf": {"min": 0.0, "max": 1.0, "points": 11},
        }),
        boundary: "line".to_string(),
        slip_weight_g_per_s: (problem == "concurrent").then_some(20.0),
        cost: 1.0,
        cost_unit: "g".to_string(),
        fuel_g,
        fuel_l_per_100km: 5.0,
        mean_slip_pct: 0.3,
        mean_rrsr_slip_pct: 0.03,
        soc_start: 0.5,
        soc_end: 0.5,
        rrsr_end: Some(0.5),
        distance_km: 2.0,
        solve_s: 0.1,
        evaluations: 1,
        kernel: "fast".to_string(),
    }
}

#[test]
fn solve_plots_are_pngs_of_the_reported_size() {
    let Some(tmp) = scratch_or_skip("solve_plots_are_pngs_of_the_reported_size") else {
        return;
    };
    for (problem, op_h, soc_h) in [
        ("em", 800, 1050),
        ("vsc", 800, 900),
        ("concurrent", 1150, 1050),
    ] {
        let trace = synthetic_trace(problem);
        let dir = tmp.path().join(problem);
        let files = plots::solve_plots(&dir, &summary(problem, &trace), &trace).unwrap();
        check(
            &files,
            &dir,
            &[
                ("operating_points.png", plots::WIDTH, op_h),
                ("soc_slip_time.png", plots::WIDTH, soc_h),
                ("fuel_rate_time.png", plots::WIDTH, 900),
            ],
        );
    }
}

#[test]
fn compare_plots_are_pngs_of_the_reported_size() {
    let Some(tmp) = scratch_or_skip("compare_plots_are_pngs_of_the_reported_size") else {
        return;
    };
    let traces: Vec<_> = ["em", "vsc", "concurrent"]
        .iter()
        .map(|p| {
            let t = synthetic_trace(p);
            (summary(p, &t), t)
        })
        .collect();
    let solved = |i: usize| (&traces[i].0, traces[i].1.as_slice());
    let files = plots::compare_plots(tmp.path(), solved(0), solved(1), solved(2)).unwrap();
    check(
        &files,
        tmp.path(),
        &[
            ("compare_operating_points.png", plots::WIDTH, 1150),
            ("compare_slip.png", plots::WIDTH, 900),
            ("compare_fuel_rate.png", plots::WIDTH, 900),
        ],
    );
}

#[test]
fn degenerate_traces_still_plot() {
    let Some(tmp) = scratch_or_skip("degenerate_traces_still_plot") else {
        return;
    };
    // At rest throughout (no operating point to scatter, flat lines), with a gap in RRSR.
    let mut trace = synthetic_trace("concurrent");
    trace.truncate(4);
    trace[2].rrsr = f64::NAN;
    let s = summary("concurrent", &trace);
    let files = plots::solve_plots(&tmp.path().join("rest"), &s, &trace).unwrap();
    assert_eq!(files.len(), 3);
    for f in &files {
        assert_eq!(png_size(&f.path), (f.width, f.height));
    }
    let files = plots::compare_plots(
        &tmp.path().join("cmp"),
        (&s, &trace),
        (&s, &trace),
        (&s, &trace),
    )
    .unwrap();
    assert_eq!(files.len(), 3);
}
