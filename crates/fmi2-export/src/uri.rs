//! `fmuResourceLocation` (a URI) to a local directory path.

use percent_encoding::percent_decode_str;
use std::fmt;
use std::path::PathBuf;
use url::{Host, ParseError, Url};

/// Why a resource location is not usable.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResourceUriError {
    /// The URI as given.
    pub uri: String,
    /// What is wrong with it.
    pub reason: String,
}

impl fmt::Display for ResourceUriError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "resource location '{}' is not usable: {}",
            self.uri, self.reason
        )
    }
}

impl std::error::Error for ResourceUriError {}

/// How a resource path is written: the host's way, or (in tests) either way on any host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathStyle {
    /// `/abs/path`, raw bytes (Unix).
    Posix,
    /// `C:\abs\path` or `\\server\share\path`, Unicode text (Windows).
    Windows,
}

impl PathStyle {
    /// The style of the platform this crate is compiled for.
    pub const HOST: PathStyle = if cfg!(windows) {
        PathStyle::Windows
    } else {
        PathStyle::Posix
    };
}

/// Converts a `file` URI to an absolute local path, written as this platform writes paths
/// (`PathStyle::HOST`; `resource_path_in_style` says what the Windows style accepts).
///
/// Accepted forms on Unix (the scheme is case-insensitive):
/// - `file:///abs/path` (empty authority),
/// - `file://localhost/abs/path`,
/// - `file:/abs/path` (no authority, as some importers write),
///
/// with `%XX` percent-escapes decoded into raw bytes (so `%20` is a space and UTF-8 sequences
/// give non-ASCII names), `.` and `..` segments (escaped or not) removed as RFC 3986 section
/// 5.2.4 says, and one trailing slash removed (`/` itself stays). Everything else is
/// an error: an empty string, a relative path or a plain path without scheme, another scheme
/// (`http:`), another host, a query or fragment, a malformed escape, or `%00`. (`%2F` decodes
/// to `/` like the literal character.)
///
/// The URI is parsed by the `url` crate (WHATWG URL). Three of its leniencies are refused here,
/// because a resource location that is not what the importer meant is an error in FMI: it
/// drops control characters and surrounding spaces, reads `file:resources` as
/// `file:///resources`, and keeps a malformed `%` escape as text.
///
/// ```
/// use fmi2_export::resource_path_from_uri;
/// use std::path::Path;
/// assert_eq!(resource_path_from_uri("file:///opt/My%20FMU/resources/").unwrap(),
///            Path::new("/opt/My FMU/resources"));
/// assert!(resource_path_from_uri("http://example.org/r").is_err());
/// ```
pub fn resource_path_from_uri(uri: &str) -> Result<PathBuf, ResourceUriError> {
    resource_path_in_style(uri, PathStyle::HOST)
}

/// Converts a `file` URI to an absolute path written in `style`, whatever the host is (so both
/// styles are tested on Linux).
///
/// [`PathStyle::Posix`] is as described at [`resource_path_from_uri`]. [`PathStyle::Windows`]
/// refuses the same things, except that a host names a UNC server, and accepts:
/// - a drive path: `file:///C:/dir`, `file:/C:/dir`, `file://localhost/C:/dir` (and
///   `file://C:/dir`, which the `url` crate reads so) give `C:\dir`; the letter is written in
///   upper case, and the colon may be written `%3A` or, as in old URIs, `|`;
/// - a UNC path: `file://server/share/dir` gives `\\server\share\dir`.
///
/// The drive or the share must be the first segment. Escapes are decoded first and must give
/// UTF-8 text; a decoded `/` or `\` separates segments as a literal one does. Then `.` and
/// `..` segments are removed, never climbing above the drive or the share, and one trailing
/// slash is removed (a bare drive keeps its root: `file:///C:/` gives `C:\`). Refused besides:
/// a path without drive letter or UNC host (`file:///dir`), a host without share name, an
/// IPv6 host.
pub fn resource_path_in_style(uri: &str, style: PathStyle) -> Result<PathBuf, ResourceUriError> {
    let fail = |reason: String| ResourceUriError {
        uri: uri.to_owned(),
        reason,
    };
    let url = parse_file_url(uri).map_err(fail)?;
    match style {
        PathStyle::Posix => posix_path(uri, url).map(bytes_to_path),
        PathStyle::Windows => windows_path(uri, &url).map(PathBuf::from),
    }
    .map_err(fail)
}

/// Parses a `file` URI without query and fragment; what the path may be is up to the style.
fn parse_file_url(uri: &str) -> Result<Url, String> {
    if uri.is_empty() {
        return Err("it is empty".to_owned());
    }
    // The parser would drop these silently (and change the path the importer meant).
    if uri.chars().any(|c| c.is_ascii_control()) || uri.trim() != uri {
        return Err(
            "it has control characters or leading or trailing spaces, which a URI cannot have"
                .to_owned(),
        );
    }
    let url = Url::parse(uri).map_err(|e| match e {
        ParseError::RelativeUrlWithoutBase => {
            "it has no scheme; expected a file URI such as file:///path/to/resources".to_owned()
        }
        other => format!("it is not a URI ({other})"),
    })?;
    if url.scheme() != "file" {
        return Err(format!(
            "scheme '{}' is not supported; only local file URIs (file:///...) are",
            url.scheme()
        ));
    }
    if url.query().is_some() || url.fragment().is_some() {
        return Err("a file URI for resources cannot have a query (?) or fragment (#)".to_owned());
    }
    Ok(url)
}

/// The decoded bytes of a local absolute path.
fn posix_path(uri: &str, mut url: Url) -> Result<Vec<u8>, String> {
    // The parser maps "localhost" to the empty host of file URLs.
    if let Some(host) = url.host_str().filter(|h| !h.is_empty()) {
        return Err(format!(
            "host '{host}' is not local; use file:///path or file://localhost/path"
        ));
    }
    if !path_is_absolute_as_written(uri) {
        return Err("the path is not absolute".to_owned());
    }
    check_escapes(url.path())?;
    if url.path().len() > 1 && url.path().ends_with('/') {
        let trimmed = url.path()[..url.path().len() - 1].to_owned();
        url.set_path(&trimmed);
    }
    // Decoded here, not with `Url::to_file_path`, which appends a slash to a last segment that
    // looks like a Windows drive (`/x/C:` becomes `/x/C:/`).
    let bytes: Vec<u8> = percent_decode_str(url.path()).collect();
    if bytes.contains(&0) {
        return Err("the escape %00 (NUL) cannot be part of a path".to_owned());
    }
    Ok(bytes)
}

#[cfg(unix)]
fn bytes_to_path(bytes: Vec<u8>) -> PathBuf {
    use std::os::unix::ffi::OsStringExt;
    PathBuf::from(std::ffi::OsString::from_vec(bytes))
}

#[cfg(not(unix))]
fn bytes_to_path(bytes: Vec<u8>) -> PathBuf {
    PathBuf::from(String::from_utf8_lossy(&bytes).into_owned())
}

/// Whether the text after `file:` (and after an authority `//host`) starts with `/`, as an
/// absolute path does: the parser would turn `file:resources` into `file:///resources`.
fn path_is_absolute_as_written(uri: &str) -> bool {
    let after_scheme = uri.split_once(':').map_or("", |(_, rest)| rest);
    match after_scheme.strip_prefix("//") {
        Some(authority_and_path) => authority_and_path.contains('/'),
        None => after_scheme.starts_with('/'),
    }
}

/// Every `%` of the (parsed, so otherwise escaped) path starts a two-digit hex escape.
fn check_escapes(path: &str) -> Result<(), String> {
    for (i, _) in path.match_indices('%') {
        let hex = path.get(i + 1..i + 3).filter(|h| h.len() == 2);
        match hex {
            None if path.len() < i + 3 => return Err(format!("truncated escape at byte {i}")),
            Some(h) if h.bytes().all(|b| b.is_ascii_hexdigit()) => {}
            _ => {
                let shown: String = path[i + 1..].chars().take(2).collect();
                return Err(format!("malformed escape '%{shown}'"));
            }
        }
    }
    Ok(())
}

/// A drive (`C:\dir`) or UNC (`\\server\share\dir`) path.
///
/// Built from the URI text, not from `url`'s path: `url` removes `..` above a UNC share
/// (`file://server/share/../x` has path `/x`) and above an escaped drive colon (`C%3A/..`).
fn windows_path(uri: &str, url: &Url) -> Result<String, String> {
    let unc_host = match url.host() {
        None => None,
        Some(Host::Domain("")) => None,
        Some(Host::Domain(name)) => Some(name.to_owned()),
        Some(Host::Ipv4(address)) => Some(address.to_string()),
        Some(Host::Ipv6(_)) => return Err("an IPv6 host cannot name a UNC server".to_owned()),
    };
    if unc_host.is_none() && !path_is_absolute_as_written(uri) {
        return Err("the path is not absolute".to_owned());
    }
    let path_text = path_as_written(uri, unc_host.is_some());
    check_escapes(&path_text)?;
    let segments = decoded_segments(&path_text)?;
    let (root, below_root) = match segments.split_first() {
        Some((root, below_root)) => (root.as_str(), below_root),
        None => ("", &[][..]),
    };
    let mut path = match &unc_host {
        Some(host) if root.is_empty() || root == "." || root == ".." => {
            return Err(format!(
                "the UNC host '{host}' has no share name; expected file://{host}/share/..."
            ));
        }
        Some(host) => format!(r"\\{host}\{root}"),
        None => drive_of(root)
            .map(|letter| format!("{letter}:"))
            .ok_or_else(|| {
                "the path has no drive letter (file:///C:/...) and the URI no host for a UNC share \
                 (file://server/share/...)"
                    .to_owned()
            })?,
    };
    let kept = without_dot_segments(below_root);
    // A bare drive keeps its root backslash: `C:` alone means the current directory there.
    if unc_host.is_none() || !kept.is_empty() {
        path.push('\\');
        path.push_str(&kept.join("\\"));
    }
    Ok(path)
}

/// The path of the URI as written (escapes not decoded, `\` not yet a separator), after the
/// scheme and an authority that is a host or empty or `localhost`.
fn path_as_written(uri: &str, has_unc_host: bool) -> String {
    let after_scheme = uri.split_once(':').map_or("", |(_, rest)| rest);
    // `url` reads a `\` like a `/` before and after the authority.
    let has_authority = after_scheme
        .bytes()
        .take(2)
        .filter(|b| matches!(b, b'/' | b'\\'))
        .count()
        == 2;
    if !has_authority {
        return after_scheme.to_owned();
    }
    let authority_and_path = &after_scheme[2..];
    let (authority, path) = authority_and_path.split_at(
        authority_and_path
            .find(['/', '\\'])
            .unwrap_or(authority_and_path.len()),
    );
    if has_unc_host || authority.is_empty() || authority.eq_ignore_ascii_case("localhost") {
        path.to_owned()
    } else {
        // `url` took a non-host authority for the first path segment (`file://C:/x`).
        format!("/{authority_and_path}")
    }
}

/// The segments of an absolute path as written, decoded, each split again at a decoded `/`
/// or `\` (which Windows would read as separators).
fn decoded_segments(path_text: &str) -> Result<Vec<String>, String> {
    let mut segments = Vec::new();
    for written in path_text.split(['/', '\\']).skip(1) {
        let bytes: Vec<u8> = percent_decode_str(written).collect();
        if bytes.contains(&0) {
            return Err("the escape %00 (NUL) cannot be part of a path".to_owned());
        }
        let text = String::from_utf8(bytes).map_err(|_| {
            format!("segment '{written}' does not decode to UTF-8, which a Windows path must be")
        })?;
        segments.extend(text.split(['/', '\\']).map(str::to_owned));
    }
    Ok(segments)
}

/// The upper-case letter of a drive segment `C:` (or `c:`, or the old `C|`).
fn drive_of(segment: &str) -> Option<char> {
    match segment.as_bytes() {
        [letter, b':' | b'|'] if letter.is_ascii_alphabetic() => {
            Some(char::from(letter.to_ascii_uppercase()))
        }
        _ => None,
    }
}

/// The segments below a root with `.` and `..` removed as RFC 3986 (5.2.4) says, `..` never
/// removing the root, and one trailing empty segment (a trailing slash) removed.
fn without_dot_segments(segments: &[String]) -> Vec<&str> {
    let mut kept: Vec<&str> = Vec::new();
    for segment in segments {
        match segment.as_str() {
            "." => {}
            ".." => {
                kept.pop();
            }
            other => kept.push(other),
        }
    }
    if kept.last() == Some(&"") {
        kept.pop();
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn ok(uri: &str) -> PathBuf {
        resource_path_in_style(uri, PathStyle::Posix).unwrap_or_else(|e| panic!("{e}"))
    }

    /// The Windows path text for `uri`.
    fn windows(uri: &str) -> String {
        let path =
            resource_path_in_style(uri, PathStyle::Windows).unwrap_or_else(|e| panic!("{e}"));
        path.into_os_string()
            .into_string()
            .expect("a Windows-style path is a String")
    }

    fn rejection(uri: &str, style: PathStyle) -> String {
        match resource_path_in_style(uri, style) {
            Ok(p) => panic!("{uri} was accepted in {style:?} style as {}", p.display()),
            Err(e) => e.to_string(),
        }
    }

    /// Each URI is rejected in `style` with a message that contains its text.
    fn assert_rejected_in(style: PathStyle, cases: &[(&str, &str)]) {
        for (uri, expected) in cases {
            let message = rejection(uri, style);
            assert!(
                message.contains(expected),
                "{uri:?} ({style:?}): {message:?} does not say {expected:?}"
            );
        }
    }

    /// Each URI is rejected (Posix style) with a message that contains its text.
    fn assert_rejected(cases: &[(&str, &str)]) {
        assert_rejected_in(PathStyle::Posix, cases);
    }

    /// Each URI gives the Windows path.
    fn assert_windows_paths(cases: &[(&str, &str)]) {
        for (uri, expected) in cases {
            assert_eq!(windows(uri), *expected, "{uri:?}");
        }
    }

    #[test]
    fn triple_slash() {
        assert_eq!(
            ok("file:///tmp/fmu/resources"),
            Path::new("/tmp/fmu/resources")
        );
    }

    #[test]
    fn single_slash() {
        assert_eq!(
            ok("file:/tmp/fmu/resources"),
            Path::new("/tmp/fmu/resources")
        );
    }

    #[test]
    fn localhost_authority() {
        assert_eq!(
            ok("file://localhost/tmp/fmu/resources"),
            Path::new("/tmp/fmu/resources")
        );
        assert_eq!(ok("file://LOCALHOST/tmp/r"), Path::new("/tmp/r"));
    }

    #[test]
    fn scheme_is_case_insensitive() {
        assert_eq!(ok("FILE:///tmp/r"), Path::new("/tmp/r"));
    }

    #[test]
    fn percent_encoding() {
        assert_eq!(
            ok("file:///tmp/my%20fmu/res%2Fsub"),
            Path::new("/tmp/my fmu/res/sub")
        );
        // UTF-8 as fmpy's pathlib.as_uri() writes it: "Größe".
        assert_eq!(ok("file:///tmp/Gr%C3%B6%C3%9Fe"), Path::new("/tmp/Größe"));
        assert_eq!(
            ok("file:///tmp/a%2ab"),
            Path::new("/tmp/a*b"),
            "lower-case hex"
        );
    }

    #[test]
    fn dot_segments_are_removed_as_rfc_3986_says() {
        assert_eq!(ok("file:///tmp/a/./b/../c"), Path::new("/tmp/a/c"));
        assert_eq!(ok("file:///tmp/a/%2E/b/%2e%2E/c/"), Path::new("/tmp/a/c"));
        assert_eq!(ok("file:///.."), Path::new("/"));
    }

    #[test]
    fn trailing_slash_or_not() {
        assert_eq!(ok("file:///tmp/r/"), Path::new("/tmp/r"));
        assert_eq!(ok("file:///tmp/r"), Path::new("/tmp/r"));
        assert_eq!(ok("file:///"), Path::new("/"));
    }

    #[test]
    fn rejects_other_schemes_hosts_and_relative_paths() {
        assert_rejected(&[
            ("http://example.org/resources", "scheme 'http'"),
            ("file://server/share/r", "host 'server'"),
            ("file:resources", "not absolute"),
            ("file://", "not absolute"),
            ("/tmp/r", "no scheme"),
            ("resources/", "no scheme"),
            ("", "empty"),
        ]);
    }

    proptest::proptest! {
        // Unix paths are bytes (`OsStrExt`); the host style is Posix there.
        #[cfg(unix)]
        /// Any absolute path without NUL survives percent-encoding of every byte.
        #[test]
        fn percent_encoded_paths_decode_to_themselves(segments in proptest::collection::vec(
            proptest::collection::vec(1u8..=255, 1..12), 1..5)) {
            use std::os::unix::ffi::OsStrExt;
            let segments: Vec<Vec<u8>> =
                segments.into_iter().map(|s| s.into_iter().map(|b| if b == b'/' { b'_' } else { b }).collect()).collect();
            let path: Vec<u8> = segments.iter().flat_map(|s| std::iter::once(b'/').chain(s.iter().copied())).collect();
            let all_escaped: String = path.iter().map(|b| if *b == b'/' { "/".to_owned() } else { format!("%{b:02X}") }).collect();
            let decoded = resource_path_from_uri(&format!("file://{all_escaped}/")).unwrap();
            // "." and ".." segments, escaped or not, are removed as RFC 3986 (5.2.4) says.
            let mut kept: Vec<&[u8]> = Vec::new();
            for s in &segments {
                match s.as_slice() {
                    b"." => {}
                    b".." => { kept.pop(); }
                    other => kept.push(other),
                }
            }
            let expected: Vec<u8> = if kept.is_empty() { b"/".to_vec() } else {
                kept.iter().flat_map(|s| std::iter::once(b'/').chain(s.iter().copied())).collect()
            };
            proptest::prop_assert_eq!(decoded.as_os_str().as_bytes(), &expected[..]);
        }
    }

    #[test]
    fn rejects_bad_escapes_queries_and_fragments() {
        assert_rejected(&[
            ("file:///tmp/a%2", "truncated"),
            ("file:///tmp/a%zz", "malformed"),
            ("file:///tmp/a%+1", "malformed"),
            ("file:///tmp/a%00b", "NUL"),
            ("file:///tmp/r?x=1", "query"),
            ("file:///tmp/r#top", "fragment"),
        ]);
    }

    #[test]
    fn rejects_what_the_url_parser_would_drop() {
        assert_rejected(&[
            (" file:///tmp/r", "leading or trailing spaces"),
            ("file:///tmp/r ", "leading or trailing spaces"),
            ("file:///tmp/a\tb", "control characters"),
            ("\x01\x02 %zz ::: ", "control characters"),
            ("file://localhost", "not absolute"),
            ("file://ser ver/r", "not a URI"),
        ]);
    }

    #[test]
    fn posix_style_keeps_windows_forms_as_unix_paths() {
        assert_eq!(ok("file:///C:/x"), Path::new("/C:/x"));
        assert_eq!(ok("file:///C:/x/"), Path::new("/C:/x"));
        assert_eq!(ok("file:///C%3A/x"), Path::new("/C:/x"));
        assert_eq!(ok("file:///C|/x"), Path::new("/C|/x"));
        // `url` writes the drive colon for a `|` only when the URI has no authority.
        assert_eq!(ok("file:/C|/x"), Path::new("/C:/x"));
        assert_rejected(&[
            ("file://server/share", "host 'server' is not local"),
            ("file://server/share/dir", "host 'server' is not local"),
        ]);
    }

    #[test]
    fn host_style_is_the_platform_s() {
        assert_eq!(PathStyle::HOST == PathStyle::Windows, cfg!(windows));
        for uri in [
            "file:///C:/sim/r/",
            "file:///tmp/r",
            "file://server/share/r",
        ] {
            assert_eq!(
                resource_path_from_uri(uri),
                resource_path_in_style(uri, PathStyle::HOST),
                "{uri}"
            );
        }
    }

    #[test]
    fn windows_drive_forms() {
        let resources = r"C:\sim\HevPlant\resources";
        assert_windows_paths(&[
            ("file:///C:/sim/HevPlant/resources", resources),
            ("file:/C:/sim/HevPlant/resources", resources),
            ("file://localhost/C:/sim/HevPlant/resources", resources),
            ("file://LOCALHOST/C:/sim/HevPlant/resources", resources),
            ("FILE:///C:/sim/HevPlant/resources", resources),
            ("file:///c:/sim/HevPlant/resources", resources),
            ("file:///C%3A/sim/HevPlant/resources", resources),
            ("file:///c%3a/sim/HevPlant/resources", resources),
            ("file:///C|/sim/HevPlant/resources", resources),
            ("file:/c|/sim/HevPlant/resources", resources),
            ("file:///C%7C/sim/HevPlant/resources", resources),
            // `url` reads a drive in the authority as the first path segment.
            ("file://C:/sim/HevPlant/resources", resources),
            // `url` reads `\` as `/` in file URIs.
            (r"file:///C:\sim\HevPlant\resources", resources),
            ("file:///D:/x", r"D:\x"),
        ]);
    }

    #[test]
    fn windows_percent_encoding() {
        assert_windows_paths(&[
            ("file:///C:/My%20FMU/resources", r"C:\My FMU\resources"),
            ("file:///C:/My FMU/resources", r"C:\My FMU\resources"),
            ("file:///C:/tmp/Gr%C3%B6%C3%9Fe", r"C:\tmp\Größe"),
            ("file:///C:/tmp/Größe", r"C:\tmp\Größe"),
            ("file:///C:/tmp/a%2ab", r"C:\tmp\a*b"),
            ("file:///C:/res%2Fsub%5Cdir", r"C:\res\sub\dir"),
            ("file:///%43:/x", r"C:\x"),
        ]);
    }

    #[test]
    fn windows_unc_share() {
        assert_windows_paths(&[
            (
                "file://server/share/dir/resources",
                r"\\server\share\dir\resources",
            ),
            (
                "file://server/share/dir/resources/",
                r"\\server\share\dir\resources",
            ),
            ("file://server/share", r"\\server\share"),
            ("file://server/share/", r"\\server\share"),
            ("file://server/My%20Share/x", r"\\server\My Share\x"),
            // `url` writes host names in lower case (Windows compares them so).
            ("file://SERVER/Share/d", r"\\server\Share\d"),
            ("file://10.0.0.7/share/x", r"\\10.0.0.7\share\x"),
        ]);
    }

    #[test]
    fn windows_trailing_slash_or_not() {
        assert_windows_paths(&[
            ("file:///C:/", r"C:\"),
            ("file:///C:", r"C:\"),
            ("file:///c:/r/", r"C:\r"),
            ("file:///C:/r", r"C:\r"),
            ("file:///C:/r//", r"C:\r\"),
        ]);
    }

    #[test]
    fn windows_dot_segments_stay_below_drive_and_share() {
        assert_windows_paths(&[
            ("file:///C:/a/./b/../c", r"C:\a\c"),
            ("file:///C:/a/%2E/b/%2e%2E/c/", r"C:\a\c"),
            ("file:///C:/..", r"C:\"),
            ("file:///C:/a/../../../b", r"C:\b"),
            // `url` removes the escaped drive with the `..`; decoded first here.
            ("file:///C%3A/../x", r"C:\x"),
            ("file:///C:/a%2F..%2F..%2Fb", r"C:\b"),
            ("file:///C:/a%5C..%5C..%5Cb", r"C:\b"),
            // `url` climbs above the share (path `/x`); the share stays here.
            ("file://server/share/../../x", r"\\server\share\x"),
            ("file://server/share/..", r"\\server\share"),
            ("file://server/share/a/%2e%2E/..", r"\\server\share"),
        ]);
    }

    #[test]
    fn windows_rejects_paths_without_drive_or_share() {
        assert_rejected_in(
            PathStyle::Windows,
            &[
                ("file:///sim/x", "no drive letter"),
                ("file:/sim/x", "no drive letter"),
                ("file://localhost/sim/x", "no drive letter"),
                ("file:///", "no drive letter"),
                ("file:///C:x/y", "no drive letter"),
                ("file:///CC:/x", "no drive letter"),
                ("file:///1:/x", "no drive letter"),
                ("file:///../C:/x", "no drive letter"),
                ("file:////server/share/x", "no drive letter"),
                ("file://server", "'server' has no share name"),
                ("file://server/", "'server' has no share name"),
                ("file://server//x", "'server' has no share name"),
                ("file://server/../x", "'server' has no share name"),
                ("file://[::1]/share/x", "IPv6"),
                ("file:///C:/a%FFb", "does not decode to UTF-8"),
                ("file://server/share/%C3", "does not decode to UTF-8"),
            ],
        );
    }

    #[test]
    fn windows_rejects_what_posix_rejects() {
        assert_rejected_in(
            PathStyle::Windows,
            &[
                ("http://example.org/resources", "scheme 'http'"),
                (r"C:\sim\resources", "scheme 'c'"),
                ("file:C:/x", "not absolute"),
                ("file:resources", "not absolute"),
                ("file://", "not absolute"),
                ("file://localhost", "not absolute"),
                ("/tmp/r", "no scheme"),
                ("", "empty"),
                ("file:///C:/a%2", "truncated"),
                ("file:///C:/a%zz", "malformed"),
                ("file:///C:/a%00b", "NUL"),
                ("file://server/share/a%00b", "NUL"),
                ("file:///C:/r?x=1", "query"),
                ("file:///C:/r#top", "fragment"),
                (" file:///C:/r", "leading or trailing spaces"),
                ("file:///C:/r ", "leading or trailing spaces"),
                ("file:///C:/a\tb", "control characters"),
                ("file://ser ver/r", "not a URI"),
            ],
        );
    }

    proptest::proptest! {
        /// Any drive or UNC path of UTF-8 segments survives percent-encoding of every byte.
        #[test]
        fn windows_percent_encoded_paths_decode_to_themselves(
            unc in proptest::bool::ANY,
            letter in proptest::char::range('A', 'Z'),
            lower_case in proptest::bool::ANY,
            colon in proptest::sample::select(vec![":", "%3A", "|"]),
            segments in proptest::collection::vec(proptest::prop_oneof![
                proptest::strategy::Just(".".to_owned()),
                proptest::strategy::Just("..".to_owned()),
                "[^/\\\\\\x00]{1,8}",
            ], 0..5)) {
            let encoded: String = segments.iter()
                .map(|s| format!("/{}", s.bytes().map(|b| format!("%{b:02X}")).collect::<String>()))
                .collect();
            let written_letter = if lower_case { letter.to_ascii_lowercase() } else { letter };
            let root_uri = if unc { "file://server/share".to_owned() } else { format!("file:///{written_letter}{colon}") };
            let decoded = windows(&format!("{root_uri}{encoded}/"));
            let mut kept: Vec<&str> = Vec::new();
            for s in &segments {
                match s.as_str() {
                    "." => {}
                    ".." => { kept.pop(); }
                    other => kept.push(other),
                }
            }
            let expected = if unc {
                kept.iter().fold(r"\\server\share".to_owned(), |path, s| format!(r"{path}\{s}"))
            } else {
                format!(r"{letter}:\{}", kept.join(r"\"))
            };
            proptest::prop_assert_eq!(decoded, expected);
        }
    }
}
