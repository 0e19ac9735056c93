//! The command line's errors name what was wrong.

use std::process::Command;

#[test]
fn a_bad_training_set_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tables.json");
    // (file contents, or None for a missing file; what the error must say)
    let cases = [
        (None, "missing.json"),
        (Some(r#"{"cases": ["ftp75", 3]}"#), "a list of strings"),
        // The file's cases are what the solve reads.
        (Some(r#"{"cases": ["nosuchcycle@0.9"]}"#), "nosuchcycle"),
    ];
    for (i, (contents, expected)) in cases.into_iter().enumerate() {
        let file = dir.path().join(if contents.is_some() {
            format!("set{i}.json")
        } else {
            "missing.json".into()
        });
        if let Some(text) = contents {
            std::fs::write(&file, text).unwrap();
        }
        let result = Command::new(env!("CARGO_BIN_EXE_hevdp"))
            .arg("tables")
            .arg("--training-set")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("hevdp runs");
        let err = String::from_utf8_lossy(&result.stderr);
        assert!(!result.status.success(), "case {i}");
        assert!(
            err.contains("--training-set") || err.contains("--train"),
            "{err}"
        );
        assert!(err.contains(expected), "{err}");
    }
    assert!(!out.exists());
}
