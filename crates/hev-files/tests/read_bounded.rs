//! Each way a file fails to be read gives its own error naming the path.

use std::path::Path;

use hev_files::{FileError, read_bounded};

#[path = "../../hev-tables/tests/support/scratch_dir.rs"]
mod scratch_dir;
use scratch_dir::ScratchDir;

#[test]
fn a_file_within_the_limit_is_read_whole() {
    let scratch = ScratchDir::new("hev-files-good");
    let path = scratch.0.join("good.csv");
    std::fs::write(&path, "time_s,speed_mps\n0,0\n").expect("write");
    let bytes = read_bounded(&path, "cycle CSV file", 22).expect("exactly at the limit");
    assert_eq!(bytes, b"time_s,speed_mps\n0,0\n");
}

#[test]
fn each_failure_names_the_path_and_what_was_wrong() {
    let scratch = ScratchDir::new("hev-files-errors");
    let missing = scratch.0.join("missing.json");
    let error = read_bounded(&missing, "table file", 1024).expect_err("missing");
    assert!(matches!(error, FileError::NotFound { .. }), "{error:?}");
    assert_eq!(
        error.to_string(),
        format!("{}: no such file", missing.display())
    );

    let error = read_bounded(&scratch.0, "table file", 1024).expect_err("directory");
    assert!(matches!(error, FileError::IsDirectory { .. }), "{error:?}");
    assert!(
        error
            .to_string()
            .ends_with(": is a directory, not a table file"),
        "{error}"
    );

    let large = scratch.0.join("large.csv");
    std::fs::write(&large, [b'0'; 100]).expect("write");
    let error = read_bounded(&large, "cycle CSV file", 99).expect_err("too large");
    assert!(
        matches!(
            error,
            FileError::TooLarge {
                bytes: 100,
                limit: 99,
                ..
            }
        ),
        "{error:?}"
    );
    assert!(
        error
            .to_string()
            .contains("large.csv: 100 bytes is too large for a cycle CSV file"),
        "{error}"
    );
}

#[cfg(unix)]
#[test]
fn a_device_is_not_read() {
    // /dev/zero never ends: reading it would not return.
    for device in ["/dev/null", "/dev/zero"] {
        let error = read_bounded(Path::new(device), "table file", 1024).expect_err(device);
        assert!(
            matches!(error, FileError::NotRegularFile { .. }),
            "{error:?}"
        );
        assert_eq!(error.to_string(), format!("{device}: not a regular file"));
    }
}

#[cfg(unix)]
#[test]
fn an_unreadable_file_is_a_read_error() {
    use std::os::unix::fs::PermissionsExt;
    let scratch = ScratchDir::new("hev-files-unreadable");
    let path = scratch.0.join("locked.json");
    std::fs::write(&path, "{}").expect("write");
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o000)).expect("chmod");
    match read_bounded(&path, "table file", 1024) {
        // root reads it anyway
        Ok(bytes) => assert_eq!(bytes, b"{}"),
        Err(error) => {
            assert!(matches!(error, FileError::Read { .. }), "{error:?}");
            assert!(
                error.to_string().contains("locked.json: cannot read: "),
                "{error}"
            );
        }
    }
}
