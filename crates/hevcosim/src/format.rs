//! Number and JSON formatting identical to what `scripts/cosim.py` writes.
//!
//! - [`push_g`]: C `printf("%.Ng")` (what pandas' `float_format="%.10g"` produces for
//!   `result.csv`), from Rust's exact decimal conversion (correctly rounded, ties to even, as
//!   glibc and CPython do).
//! - [`push_repr`]: Python's `repr(float)` (shortest round-trip digits; fixed notation for
//!   decimal exponents -4 .. 15, `1e-05` style otherwise), used by `json.dumps`.
//! - [`Json`]: a JSON value written like `json.dumps(value, indent=2)` (pretty) or
//!   `json.dumps(value)` (one line), with `ensure_ascii` escaping and non-finite floats as `null`
//!   (cosim.py's `json_safe`).

use std::fmt::Write as _;

/// Appends `x` formatted like C's `%.{precision}g` (precision >= 1). NaN is written as an empty
/// field (pandas' default `na_rep`), infinities as `inf` / `-inf`.
///
/// Fast path: take S, a round-trip string of `x` of the shortest length (zmij). With at most
/// `precision` digits, S is the correctly rounded result (the `precision`-digit grid is far
/// coarser than the round-trip interval); with `precision + 2` or more, S rounded to `precision`
/// digits is, since a rounding midpoint between S and `x` (or at `x`) would lie in the
/// round-trip interval and be a shorter round-trip string. With exactly `precision + 1` digits
/// (S may be a midpoint, or not the closest candidate), the exact conversion decides.
pub fn push_g(out: &mut String, x: f64, precision: usize) {
    let precision = precision.max(1);
    if x.is_nan() {
        return;
    }
    if x.is_infinite() {
        out.push_str(if x > 0.0 { "inf" } else { "-inf" });
        return;
    }
    if x == 0.0 {
        out.push_str(if x.is_sign_negative() { "-0" } else { "0" });
        return;
    }
    let Shortest {
        mut digits,
        mut n,
        mut exponent,
        negative,
    } = shortest(x);
    if n > precision {
        if n == precision + 1 {
            push_g_exact(out, x, precision);
            return;
        }
        let round_up = digits[precision] >= 5;
        n = precision;
        if round_up {
            let mut i = n;
            loop {
                if i == 0 {
                    // 9.99..9 rounded up: 1 and one more in the exponent.
                    digits[0] = 1;
                    for d in digits.iter_mut().take(n).skip(1) {
                        *d = 0;
                    }
                    exponent += 1;
                    break;
                }
                i -= 1;
                if digits[i] == 9 {
                    digits[i] = 0;
                } else {
                    digits[i] += 1;
                    break;
                }
            }
        }
    }
    while n > 1 && digits[n - 1] == 0 {
        n -= 1;
    }
    // Assembled on the stack, appended once.
    let mut buf = [0u8; 48];
    let mut len = 0;
    let mut put = |b: u8| {
        buf[len] = b;
        len += 1;
    };
    if negative {
        put(b'-');
    }
    if exponent >= -4 && exponent < precision as i32 {
        if exponent < 0 {
            put(b'0');
            put(b'.');
            for _ in 0..(-exponent - 1) {
                put(b'0');
            }
            for &d in &digits[..n] {
                put(b'0' + d);
            }
        } else {
            let int_len = exponent as usize + 1;
            for &d in &digits[..n.min(int_len)] {
                put(b'0' + d);
            }
            for _ in n..int_len {
                put(b'0');
            }
            if n > int_len {
                put(b'.');
                for &d in &digits[int_len..n] {
                    put(b'0' + d);
                }
            }
        }
    } else {
        put(b'0' + digits[0]);
        if n > 1 {
            put(b'.');
            for &d in &digits[1..n] {
                put(b'0' + d);
            }
        }
        put(b'e');
        put(if exponent < 0 { b'-' } else { b'+' });
        let e = exponent.unsigned_abs();
        if e >= 100 {
            put(b'0' + (e / 100) as u8);
        }
        put(b'0' + (e / 10 % 10) as u8);
        put(b'0' + (e % 10) as u8);
    }
    out.push_str(std::str::from_utf8(&buf[..len]).unwrap_or(""));
}

/// The shortest round-trip decimal digits of a finite, non-zero `x`: d1.d2d3... x 10^exponent.
struct Shortest {
    digits: [u8; 24],
    n: usize,
    exponent: i32,
    negative: bool,
}

fn shortest(x: f64) -> Shortest {
    let mut buffer = zmij::Buffer::new();
    let text = buffer.format_finite(x).as_bytes();
    let mut digits = [0u8; 24];
    let mut n = 0;
    let mut negative = false;
    let mut leading_zeros = 0i32;
    let mut int_len: Option<i32> = None;
    let mut seen = 0i32;
    let mut exponent = 0i32;
    let mut i = 0;
    while i < text.len() {
        match text[i] {
            b'-' => negative = true,
            b'.' => int_len = Some(seen),
            b'e' | b'E' => {
                let (sign, rest) = match text.get(i + 1) {
                    Some(b'-') => (-1, i + 2),
                    Some(b'+') => (1, i + 2),
                    _ => (1, i + 1),
                };
                let mut e = 0i32;
                for &b in &text[rest..] {
                    e = e * 10 + i32::from(b - b'0');
                }
                exponent = sign * e;
                break;
            }
            b => {
                seen += 1;
                if n == 0 && b == b'0' {
                    leading_zeros += 1;
                } else if n < digits.len() {
                    digits[n] = b - b'0';
                    n += 1;
                }
            }
        }
        i += 1;
    }
    while n > 1 && digits[n - 1] == 0 {
        n -= 1;
    }
    Shortest {
        digits,
        n,
        exponent: int_len.unwrap_or(seen) - 1 - leading_zeros + exponent,
        negative,
    }
}

/// `%.{precision}g` from Rust's exact decimal conversion (correctly rounded, ties to even, as
/// glibc and CPython); the reference of [`push_g`].
pub fn push_g_exact(out: &mut String, x: f64, precision: usize) {
    let precision = precision.max(1);
    if !x.is_finite() || x == 0.0 {
        push_g(out, x, precision);
        return;
    }
    // The exponent after rounding to `precision` significant digits decides the style (C99
    // 7.21.6.1: fixed when -4 <= X < P).
    let mut sci = StackBuf::new();
    let _ = write!(sci, "{:.*e}", precision - 1, x);
    let sci = sci.as_str();
    let e_pos = sci.rfind('e').unwrap_or(sci.len());
    let exponent: i32 = sci[e_pos + 1..].parse().unwrap_or(0);
    if exponent >= -4 && exponent < precision as i32 {
        let decimals = (precision as i32 - 1 - exponent) as usize;
        let start = out.len();
        let _ = write!(out, "{:.*}", decimals, x);
        strip_fraction_zeros(out, start);
    } else {
        let mantissa_start = out.len();
        out.push_str(&sci[..e_pos]);
        strip_fraction_zeros(out, mantissa_start);
        push_exponent(out, exponent);
    }
}

/// A small string on the stack for one number (longer text is cut, which the callers' formats
/// never produce).
struct StackBuf {
    bytes: [u8; 64],
    len: usize,
}

impl StackBuf {
    fn new() -> StackBuf {
        StackBuf {
            bytes: [0; 64],
            len: 0,
        }
    }

    fn as_str(&self) -> &str {
        std::str::from_utf8(&self.bytes[..self.len]).unwrap_or("")
    }
}

impl std::fmt::Write for StackBuf {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = (self.len + s.len()).min(self.bytes.len());
        let n = end - self.len;
        self.bytes[self.len..end].copy_from_slice(&s.as_bytes()[..n]);
        self.len = end;
        if n == s.len() {
            Ok(())
        } else {
            Err(std::fmt::Error)
        }
    }
}

/// Removes trailing zeros of a fraction (and then a trailing '.') from `out[start..]`.
fn strip_fraction_zeros(out: &mut String, start: usize) {
    if !out[start..].contains('.') {
        return;
    }
    while out.ends_with('0') {
        out.pop();
    }
    if out.ends_with('.') {
        out.pop();
    }
}

/// `e+05`, `e-12`, `e+308`: sign always, at least two digits.
fn push_exponent(out: &mut String, exponent: i32) {
    let _ = write!(
        out,
        "e{}{:02}",
        if exponent < 0 { '-' } else { '+' },
        exponent.unsigned_abs()
    );
}

/// Appends Python's `repr(x)` of a finite float (`nan`, `inf` and `-inf` as Python spells them).
pub fn push_repr(out: &mut String, x: f64) {
    if x.is_nan() {
        out.push_str("nan");
        return;
    }
    if x.is_infinite() {
        out.push_str(if x > 0.0 { "inf" } else { "-inf" });
        return;
    }
    // Rust's `{:e}` gives the shortest digits that round-trip and, among them, the closest to
    // the exact value, as repr does.
    let mut sci = StackBuf::new();
    let _ = write!(sci, "{x:e}");
    let sci = sci.as_str();
    let e_pos = sci.rfind('e').unwrap_or(sci.len());
    let exponent: i32 = sci[e_pos + 1..].parse().unwrap_or(0);
    let mantissa = &sci[..e_pos];
    let negative = mantissa.starts_with('-');
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    if negative {
        out.push('-');
    }
    if (-4..16).contains(&exponent) {
        if exponent < 0 {
            out.push_str("0.");
            for _ in 0..(-exponent - 1) {
                out.push('0');
            }
            out.push_str(&digits);
        } else {
            let int_len = exponent as usize + 1;
            if digits.len() <= int_len {
                out.push_str(&digits);
                for _ in digits.len()..int_len {
                    out.push('0');
                }
                out.push_str(".0");
            } else {
                out.push_str(&digits[..int_len]);
                out.push('.');
                out.push_str(&digits[int_len..]);
            }
        }
    } else {
        out.push_str(&digits[..1]);
        if digits.len() > 1 {
            out.push('.');
            out.push_str(&digits[1..]);
        }
        push_exponent(out, exponent);
    }
}

/// A JSON value, objects keeping their insertion order (as Python dicts do).
#[derive(Clone, Debug, PartialEq)]
pub enum Json {
    Null,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Array(Vec<Json>),
    Object(Vec<(String, Json)>),
}

impl Json {
    /// `json.dumps(self, indent=2)`.
    pub fn pretty(&self) -> String {
        let mut out = String::new();
        self.write(&mut out, Some(2), 0);
        out
    }

    /// `json.dumps(self)`: one line, `", "` and `": "` separators.
    pub fn compact(&self) -> String {
        let mut out = String::new();
        self.write(&mut out, None, 0);
        out
    }

    /// The member `key` of an object.
    pub fn get(&self, key: &str) -> Option<&Json> {
        match self {
            Json::Object(members) => members.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// A number as f64 (Int or Float).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Json::Int(i) => Some(*i as f64),
            Json::Float(x) => Some(*x),
            _ => None,
        }
    }

    fn write(&self, out: &mut String, indent: Option<usize>, level: usize) {
        match self {
            Json::Null => out.push_str("null"),
            Json::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
            Json::Int(i) => {
                let _ = write!(out, "{i}");
            }
            Json::Float(x) if x.is_finite() => push_repr(out, *x),
            Json::Float(_) => out.push_str("null"),
            Json::Str(s) => push_json_string(out, s),
            Json::Array(items) => {
                if items.is_empty() {
                    out.push_str("[]");
                    return;
                }
                out.push('[');
                for (i, item) in items.iter().enumerate() {
                    separator(out, indent, level + 1, i == 0);
                    item.write(out, indent, level + 1);
                }
                closing(out, indent, level);
                out.push(']');
            }
            Json::Object(members) => {
                if members.is_empty() {
                    out.push_str("{}");
                    return;
                }
                out.push('{');
                for (i, (key, value)) in members.iter().enumerate() {
                    separator(out, indent, level + 1, i == 0);
                    push_json_string(out, key);
                    out.push_str(": ");
                    value.write(out, indent, level + 1);
                }
                closing(out, indent, level);
                out.push('}');
            }
        }
    }
}

fn separator(out: &mut String, indent: Option<usize>, level: usize, first: bool) {
    match indent {
        Some(width) => {
            if !first {
                out.push(',');
            }
            out.push('\n');
            for _ in 0..width * level {
                out.push(' ');
            }
        }
        None => {
            if !first {
                out.push_str(", ");
            }
        }
    }
}

fn closing(out: &mut String, indent: Option<usize>, level: usize) {
    if let Some(width) = indent {
        out.push('\n');
        for _ in 0..width * level {
            out.push(' ');
        }
    }
}

/// A JSON string with Python's `ensure_ascii=True` escapes.
fn push_json_string(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{8}' => out.push_str("\\b"),
            '\u{c}' => out.push_str("\\f"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                let mut units = [0u16; 2];
                for unit in c.encode_utf16(&mut units) {
                    let _ = write!(out, "\\u{unit:04x}");
                }
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(x: f64) -> String {
        let mut s = String::new();
        push_g(&mut s, x, 10);
        s
    }

    fn repr(x: f64) -> String {
        let mut s = String::new();
        push_repr(&mut s, x);
        s
    }

    #[test]
    fn percent_g_matches_c() {
        // Expected strings from Python's "%.10g" % x.
        let cases: &[(f64, &str)] = &[
            (0.0, "0"),
            (-0.0, "-0"),
            (1.0, "1"),
            (0.1, "0.1"),
            (1874.0, "1874"),
            (0.5925925925925926, "0.5925925926"),
            (1e-5, "1e-05"),
            (0.0001, "0.0001"),
            (0.00012345678901234, "0.000123456789"),
            (123456789012.0, "1.23456789e+11"),
            (1234567890.0, "1234567890"),
            (12345678905.0, "1.23456789e+10"),
            (9999999999.5, "1e+10"),
            (-3.25159265358979, "-3.251592654"),
            (1e300, "1e+300"),
            (2.5e-310, "2.5e-310"),
            (1234567890.5, "1234567890"),
            (f64::INFINITY, "inf"),
        ];
        for &(x, want) in cases {
            assert_eq!(g(x), want, "%.10g of {x:e}");
        }
        assert_eq!(g(f64::NAN), "");
    }

    #[test]
    fn fast_path_equals_exact_conversion() {
        // xorshift over bit patterns and over values of physical magnitudes, and the
        // (precision + 1)-digit midpoints the fast path hands to the exact conversion.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut values = Vec::new();
        for _ in 0..30_000 {
            let bits = next();
            values.push(f64::from_bits(bits));
            let m = (bits >> 11) as f64 / (1u64 << 53) as f64;
            let e = (next() % 40) as i32 - 20;
            values.push((m - 0.5) * 10f64.powi(e));
            let mid = (next() % 100_000_000_000) as f64 * 10.0 + 5.0;
            values.push(mid * 10f64.powi(e - 10));
        }
        values.extend([
            9.9999999995,
            0.99999999995,
            1e-5,
            123456789.05,
            1.00000000005e22,
        ]);
        for x in values {
            if !x.is_finite() {
                continue;
            }
            for precision in [6, 10] {
                let (mut a, mut b) = (String::new(), String::new());
                push_g(&mut a, x, precision);
                push_g_exact(&mut b, x, precision);
                assert_eq!(a, b, "{x:e} at precision {precision}");
            }
        }
    }

    #[test]
    fn shortest_digits_round_trip_with_the_shortest_length() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..30_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let x = f64::from_bits(state);
            if !x.is_finite() || x == 0.0 {
                continue;
            }
            let s = shortest(x);
            let digits: String = s.digits[..s.n]
                .iter()
                .map(|&d| char::from(b'0' + d))
                .collect();
            let mantissa = if s.n > 1 {
                format!("{}.{}", &digits[..1], &digits[1..])
            } else {
                digits
            };
            let sign = if s.negative { "-" } else { "" };
            let text = format!("{sign}{mantissa}e{}", s.exponent);
            assert_eq!(text.parse::<f64>(), Ok(x), "{text} round-trips");
            let core = format!("{x:e}");
            let core_digits = core.split('e').next().unwrap().replace(['-', '.'], "");
            assert_eq!(
                s.n,
                core_digits.len(),
                "{text} against {core}: the shortest length"
            );
        }
    }

    #[test]
    fn repr_matches_python() {
        let cases: &[(f64, &str)] = &[
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (1.0, "1.0"),
            (1874.0, "1874.0"),
            (0.1, "0.1"),
            (5.47e-8, "5.47e-08"),
            (1e-5, "1e-05"),
            (0.0001, "0.0001"),
            (1e15, "1000000000000000.0"),
            (1e16, "1e+16"),
            (1.5e16, "1.5e+16"),
            (123.456, "123.456"),
            (-2.5e-7, "-2.5e-07"),
            (1e100, "1e+100"),
            (0.30000000000000004, "0.30000000000000004"),
        ];
        for &(x, want) in cases {
            assert_eq!(repr(x), want, "repr of {x:e}");
        }
    }

    #[test]
    fn json_like_python() {
        let value = Json::Object(vec![
            ("a".into(), Json::Int(1)),
            ("b".into(), Json::Float(f64::NAN)),
            (
                "c".into(),
                Json::Object(vec![("x".into(), Json::Str("é\"\n".into()))]),
            ),
            ("d".into(), Json::Object(vec![])),
            ("e".into(), Json::Bool(true)),
        ]);
        assert_eq!(
            value.compact(),
            r#"{"a": 1, "b": null, "c": {"x": "\u00e9\"\n"}, "d": {}, "e": true}"#
        );
        assert_eq!(
            value.pretty(),
            "{\n  \"a\": 1,\n  \"b\": null,\n  \"c\": {\n    \"x\": \"\\u00e9\\\"\\n\"\n  },\n  \"d\": {},\n  \"e\": true\n}"
        );
    }
}
