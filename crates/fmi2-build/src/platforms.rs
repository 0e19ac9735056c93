//! The platforms the FMUs carry binaries for, how each is built and how it is tested: one
//! table for every FMU's `documentation/index.html` and for `docs/fmu-interface.md`.

use std::fmt::Write as _;

use crate::html::html_escape;

/// One platform of the FMUs' `binaries/` folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Platform {
    /// The folder under `binaries/` (FMI 2.0 section 2.1.9): `linux64`, `win64`.
    pub folder: &'static str,
    /// The extension of the shared library in it.
    pub library_extension: &'static str,
    /// Which systems load it.
    pub runs_on: &'static str,
    /// How `scripts/build-fmus` builds and checks it.
    pub built_with: &'static str,
    /// What runs it in `scripts/test`, and what has not.
    pub tested_with: &'static str,
}

/// The platforms `scripts/build-fmus` builds.
pub const PLATFORMS: &[Platform] = &[
    Platform {
        folder: "linux64",
        library_extension: "so",
        runs_on: "Linux x86_64 with glibc 2.28 or newer (RHEL 8, Ubuntu 20.04, Debian 11 and later)",
        built_with: "the workspace's Rust toolchain with cargo-zigbuild, linked against glibc 2.28; \
                     nm -D: exactly the 34 FMI 2.0 functions; objdump -T: no newer glibc symbol",
        tested_with: "every test of scripts/test: fmpy (FMUs and the SSP), libcosim, ecos, fmi-sim, \
                      the fmi crate (hevcosim), the C importer of tests/c-importer built with gcc",
    },
    Platform {
        folder: "win64",
        library_extension: "dll",
        runs_on: "Windows x64, Windows 10 or newer",
        built_with: "Debian's rustc-web for x86_64-pc-windows-gnu (std compiled from its sources, \
                     -Zbuild-std) with mingw-w64's gcc as linker; objdump -p: exactly the 34 FMI \
                     2.0 functions, and only Windows system DLLs imported (no mingw runtime)",
        tested_with: "under Debian's wine 8.0 (with a test-only stand-in for bcryptprimitives.dll, \
                      which wine 8.0 lacks): the C importer built with mingw-w64 (the plant alone \
                      over FTP-75 and the coupled pair for every strategy, FMU state save and \
                      restore, an injected panic, bad resource locations) and hevcosim built for \
                      win64, every output compared with linux64: the same bits. Not yet run on \
                      Windows itself nor in a Windows-only tool",
    },
];

/// Marker line before the generated platform table in a markdown document.
pub const PLATFORMS_BEGIN_MARKER: &str =
    "<!-- BEGIN platforms: generated from fmi2-build's PLATFORMS, do not edit -->";
/// Marker line after it.
pub const PLATFORMS_END_MARKER: &str = "<!-- END platforms -->";

/// The platform table of an FMU's documentation page, for the model `identifier`.
pub fn platforms_html(identifier: &str) -> String {
    let mut h = String::from(
        "<h2>Platforms</h2>\n<table>\n<tr><th>Binary</th><th>Runs on</th><th>Built with</th>\
         <th>Tested with</th></tr>\n",
    );
    for p in PLATFORMS {
        let _ = writeln!(
            h,
            "<tr><td><code>binaries/{}/{}.{}</code></td><td>{}</td><td>{}</td><td>{}</td></tr>",
            p.folder,
            html_escape(identifier),
            p.library_extension,
            html_escape(p.runs_on),
            html_escape(p.built_with),
            html_escape(p.tested_with)
        );
    }
    h.push_str("</table>\n");
    h
}

/// The platform table as markdown, between its marker lines (inclusive).
pub fn markdown_platform_table() -> String {
    let mut md = format!(
        "{PLATFORMS_BEGIN_MARKER}\n| binary | runs on | built with | tested with |\n|---|---|---|---|\n"
    );
    for p in PLATFORMS {
        let _ = writeln!(
            md,
            "| `binaries/{}/<Id>.{}` | {} | {} | {} |",
            p.folder, p.library_extension, p.runs_on, p.built_with, p.tested_with
        );
    }
    md.push_str(PLATFORMS_END_MARKER);
    md.push('\n');
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_platform_is_a_row_of_both_tables() {
        let html = platforms_html("M");
        let md = markdown_platform_table();
        for p in PLATFORMS {
            assert!(html.contains(&format!("binaries/{}/M.{}", p.folder, p.library_extension)));
            assert!(md.contains(&format!(
                "binaries/{}/<Id>.{}",
                p.folder, p.library_extension
            )));
        }
        assert!(md.starts_with(PLATFORMS_BEGIN_MARKER) && md.ends_with("<!-- END platforms -->\n"));
    }
}
