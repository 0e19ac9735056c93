//! `fmuResourceLocation` (a URI) to a local directory path.

use percent_encoding::percent_decode_str;
use std::fmt;
use std::path::PathBuf;
use url::{ParseError, Url};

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

/// Converts a `file` URI to an absolute local path.
///
/// Accepted forms (the scheme is case-insensitive):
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
    let fail = |reason: &str| ResourceUriError {
        uri: uri.to_owned(),
        reason: reason.to_owned(),
    };
    if uri.is_empty() {
        return Err(fail("it is empty"));
    }
    // The parser would drop these silently (and change the path the importer meant).
    if uri.chars().any(|c| c.is_ascii_control()) || uri.trim() != uri {
        return Err(fail(
            "it has control characters or leading or trailing spaces, which a URI cannot have",
        ));
    }
    let mut url = Url::parse(uri).map_err(|e| match e {
        ParseError::RelativeUrlWithoutBase => {
            fail("it has no scheme; expected a file URI such as file:///path/to/resources")
        }
        other => fail(&format!("it is not a URI ({other})")),
    })?;
    if url.scheme() != "file" {
        return Err(fail(&format!(
            "scheme '{}' is not supported; only local file URIs (file:///...) are",
            url.scheme()
        )));
    }
    if url.query().is_some() || url.fragment().is_some() {
        return Err(fail(
            "a file URI for resources cannot have a query (?) or fragment (#)",
        ));
    }
    // The parser maps "localhost" to the empty host of file URLs.
    if let Some(host) = url.host_str().filter(|h| !h.is_empty()) {
        return Err(fail(&format!(
            "host '{host}' is not local; use file:///path or file://localhost/path"
        )));
    }
    if !path_is_absolute_as_written(uri) {
        return Err(fail("the path is not absolute"));
    }
    check_escapes(url.path()).map_err(|reason| fail(&reason))?;
    if url.path().len() > 1 && url.path().ends_with('/') {
        let trimmed = url.path()[..url.path().len() - 1].to_owned();
        url.set_path(&trimmed);
    }
    // Decoded here, not with `Url::to_file_path`, which appends a slash to a last segment that
    // looks like a Windows drive (`/x/C:` becomes `/x/C:/`).
    let bytes: Vec<u8> = percent_decode_str(url.path()).collect();
    if bytes.contains(&0) {
        return Err(fail("the escape %00 (NUL) cannot be part of a path"));
    }
    Ok(bytes_to_path(bytes))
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn ok(uri: &str) -> PathBuf {
        resource_path_from_uri(uri).unwrap_or_else(|e| panic!("{e}"))
    }

    fn err(uri: &str) -> String {
        match resource_path_from_uri(uri) {
            Ok(p) => panic!("{uri} was accepted as {}", p.display()),
            Err(e) => e.to_string(),
        }
    }

    /// Each URI is rejected with a message that contains its text.
    fn assert_rejected(cases: &[(&str, &str)]) {
        for (uri, expected) in cases {
            let message = err(uri);
            assert!(
                message.contains(expected),
                "{uri:?}: {message:?} does not say {expected:?}"
            );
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
}
