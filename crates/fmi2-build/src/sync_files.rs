//! Keeping generated files (the committed `modelDescription/<Id>.xml`, documentation pages) in
//! sync with the table.

use crate::read_back::checked_model_description;
use fmi2_export::ModelInfo;
use std::path::Path;

/// The environment variable that switches [`check_or_write_model_description`] callers from
/// checking to writing ("blessing") the committed files.
pub const BLESS_ENV_VAR: &str = "HEV_BLESS";

/// Whether `HEV_BLESS=1` is set.
pub fn bless_requested() -> bool {
    std::env::var(BLESS_ENV_VAR).is_ok_and(|v| v == "1")
}

/// Writes `contents` to `path` (creating directories) when `write`, else checks that the file
/// holds exactly `contents`. On drift the error names the first differing line and how to
/// regenerate.
pub fn check_or_write_file(path: &Path, contents: &str, write: bool) -> Result<(), String> {
    if write {
        if let Some(dir) = path.parent()
            && !dir.as_os_str().is_empty()
        {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        return std::fs::write(path, contents)
            .map_err(|e| format!("cannot write {}: {e}", path.display()));
    }
    let hint = format!(
        "regenerate it with {BLESS_ENV_VAR}=1 and the same test, then review and commit the diff"
    );
    let committed = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}; {hint}", path.display()))?;
    if committed == contents {
        return Ok(());
    }
    let mut committed_lines = committed.lines();
    let mut expected_lines = contents.lines();
    let mut line = 1;
    loop {
        match (committed_lines.next(), expected_lines.next()) {
            (Some(a), Some(b)) if a == b => line += 1,
            (a, b) => {
                return Err(format!(
                    "{} is out of date with the variable table; first difference at line {line}:\n  committed: {}\n  generated: {}\n{hint}",
                    path.display(),
                    a.unwrap_or("<end of file>"),
                    b.unwrap_or("<end of file>")
                ));
            }
        }
    }
}

/// Checks (or, with `write`, writes) the model description of `info` at `path`. An FMU crate calls
/// it from a test:
///
/// ```no_run
/// # use fmi2_build::{check_or_write_model_description, bless_requested};
/// # use fmi2_export::ModelInfo;
/// # fn info() -> &'static ModelInfo { unimplemented!() }
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../modelDescription/HevPlant.xml");
/// check_or_write_model_description(info(), path.as_ref(), bless_requested()).unwrap();
/// ```
///
/// The description is [`checked_model_description`]: a table with problems, or a description
/// that does not read back as its table, is never written.
pub fn check_or_write_model_description(
    info: &ModelInfo,
    path: &Path,
    write: bool,
) -> Result<(), String> {
    check_or_write_file(path, &checked_model_description(info)?, write)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2_export::Variable;

    static VARS: &[Variable] = &[Variable::real("y", 0).output()];
    static OTHER: &[Variable] = &[Variable::real("y", 0).output().describe("changed")];

    #[test]
    fn writes_then_detects_drift() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/M.xml");
        let info = ModelInfo::new("M", "M", "", VARS);
        let missing = check_or_write_model_description(&info, &path, false).unwrap_err();
        assert!(missing.contains("HEV_BLESS=1"), "{missing}");
        check_or_write_model_description(&info, &path, true).unwrap();
        check_or_write_model_description(&info, &path, false).unwrap();
        let changed = ModelInfo::new("M", "M", "", OTHER);
        let drift = check_or_write_model_description(&changed, &path, false).unwrap_err();
        assert!(drift.contains("first difference at line"), "{drift}");
        static BAD: &[Variable] = &[Variable::real("u", 0).input()];
        let invalid =
            check_or_write_model_description(&ModelInfo::new("M", "M", "", BAD), &path, true)
                .unwrap_err();
        assert!(invalid.contains("needs a start"), "{invalid}");
    }
}
