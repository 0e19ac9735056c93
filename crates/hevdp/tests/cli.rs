//! The command line's errors name what was wrong.

use std::process::Command;

fn hevdp(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hevdp"))
        .args(args)
        .output()
        .expect("hevdp runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_bad_training_set_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tables.json");
    let out = out.to_str().unwrap();
    let missing = dir.path().join("missing.json");
    let (ok, err) = hevdp(&[
        "tables",
        "--training-set",
        missing.to_str().unwrap(),
        "--out",
        out,
    ]);
    assert!(
        !ok && err.contains("--training-set") && err.contains("missing.json"),
        "{err}"
    );
    let wrong = dir.path().join("wrong.json");
    std::fs::write(&wrong, r#"{"cases": ["ftp75", 3]}"#).unwrap();
    let (ok, err) = hevdp(&[
        "tables",
        "--training-set",
        wrong.to_str().unwrap(),
        "--out",
        out,
    ]);
    assert!(!ok && err.contains("a list of strings"), "{err}");
    // The file's cases are what the solve reads.
    let unknown = dir.path().join("unknown.json");
    std::fs::write(&unknown, r#"{"cases": ["nosuchcycle@0.9"]}"#).unwrap();
    let (ok, err) = hevdp(&[
        "tables",
        "--training-set",
        unknown.to_str().unwrap(),
        "--out",
        out,
    ]);
    assert!(!ok && err.contains("nosuchcycle"), "{err}");
    assert!(!std::path::Path::new(out).exists());
}
