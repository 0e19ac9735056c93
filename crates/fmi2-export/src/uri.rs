//! `fmuResourceLocation` (a URI) to a local directory path.

use std::ffi::OsString;
use std::fmt;
use std::path::PathBuf;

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
/// give non-ASCII names) and one trailing slash removed (`/` itself stays). Everything else is
/// an error: an empty string, a relative path or a plain path without scheme, another scheme
/// (`http:`), another host, a query or fragment, a malformed escape, or `%00`. (`%2F` decodes
/// to `/` like the literal character.)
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
    let Some(colon) = uri.find(':') else {
        return Err(fail(
            "it has no scheme; expected a file URI such as file:///path/to/resources",
        ));
    };
    let (scheme, rest) = (&uri[..colon], &uri[colon + 1..]);
    if !scheme.eq_ignore_ascii_case("file") {
        return Err(fail(&format!(
            "scheme '{scheme}' is not supported; only local file URIs (file:///...) are"
        )));
    }
    if rest.contains('?') || rest.contains('#') {
        return Err(fail(
            "a file URI for resources cannot have a query (?) or fragment (#)",
        ));
    }
    let path_part = if let Some(after_slashes) = rest.strip_prefix("//") {
        // An authority follows: empty or "localhost" only.
        let end = after_slashes.find('/').unwrap_or(after_slashes.len());
        let host = &after_slashes[..end];
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return Err(fail(&format!(
                "host '{host}' is not local; use file:///path or file://localhost/path"
            )));
        }
        &after_slashes[end..]
    } else {
        rest
    };
    if !path_part.starts_with('/') {
        return Err(fail("the path is not absolute"));
    }
    let mut bytes = percent_decode(path_part).map_err(|reason| fail(&reason))?;
    if bytes.len() > 1 && bytes.last() == Some(&b'/') {
        bytes.pop();
    }
    Ok(bytes_to_path(bytes))
}

fn percent_decode(text: &str) -> Result<Vec<u8>, String> {
    let raw = text.as_bytes();
    let mut out = Vec::with_capacity(raw.len());
    let mut i = 0;
    while i < raw.len() {
        if raw[i] == b'%' {
            let hex = raw
                .get(i + 1..i + 3)
                .ok_or_else(|| format!("truncated escape at byte {i}"))?;
            if !hex.iter().all(u8::is_ascii_hexdigit) {
                return Err(format!(
                    "malformed escape '%{}'",
                    String::from_utf8_lossy(hex)
                ));
            }
            let byte = (hex_value(hex[0]) << 4) | hex_value(hex[1]);
            if byte == 0 {
                return Err("the escape %00 (NUL) cannot be part of a path".to_owned());
            }
            out.push(byte);
            i += 3;
        } else {
            out.push(raw[i]);
            i += 1;
        }
    }
    Ok(out)
}

/// The value of an ASCII hex digit (checked by the caller).
fn hex_value(digit: u8) -> u8 {
    match digit {
        b'0'..=b'9' => digit - b'0',
        b'a'..=b'f' => digit - b'a' + 10,
        _ => digit - b'A' + 10,
    }
}

#[cfg(unix)]
fn bytes_to_path(bytes: Vec<u8>) -> PathBuf {
    use std::os::unix::ffi::OsStringExt;
    PathBuf::from(OsString::from_vec(bytes))
}

#[cfg(not(unix))]
fn bytes_to_path(bytes: Vec<u8>) -> PathBuf {
    PathBuf::from(OsString::from(String::from_utf8_lossy(&bytes).into_owned()))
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
    fn trailing_slash_or_not() {
        assert_eq!(ok("file:///tmp/r/"), Path::new("/tmp/r"));
        assert_eq!(ok("file:///tmp/r"), Path::new("/tmp/r"));
        assert_eq!(ok("file:///"), Path::new("/"));
    }

    #[test]
    fn rejects_other_schemes_hosts_and_relative_paths() {
        assert!(err("http://example.org/resources").contains("scheme 'http'"));
        assert!(err("file://server/share/r").contains("host 'server'"));
        assert!(err("file:resources").contains("not absolute"));
        assert!(err("file://").contains("not absolute"));
        assert!(err("/tmp/r").contains("no scheme"));
        assert!(err("resources/").contains("no scheme"));
        assert!(err("").contains("empty"));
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
            proptest::prop_assert_eq!(decoded.as_os_str().as_bytes(), &path[..]);
        }
    }

    #[test]
    fn rejects_bad_escapes_queries_and_fragments() {
        assert!(err("file:///tmp/a%2").contains("truncated"));
        assert!(err("file:///tmp/a%zz").contains("malformed"));
        assert!(err("file:///tmp/a%+1").contains("malformed"));
        assert!(err("file:///tmp/a%00b").contains("NUL"));
        assert!(err("file:///tmp/r?x=1").contains("query"));
        assert!(err("file:///tmp/r#top").contains("fragment"));
    }
}
