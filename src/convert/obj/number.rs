//! Numbers in and out: reading the decimals of OBJ and MTL files exactly,
//! and writing each in a form that reads back as the same double.

/// Exact powers of ten: every one up to 1e22 is a double.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// A decimal number: an optional sign, digits with an optional point, an
/// optional exponent. `None` for anything else (`inf`, `nan`, `1e`, `--1`).
///
/// Plain decimals with at most 15 significant digits and 22 after the point
/// (what exporters write: `-0.173612`) take a short path: the digits as an
/// integer and the power of ten are both exact doubles, so one division
/// rounds correctly, giving the standard parser's value several times
/// faster. Everything else goes to the standard parser, which is exact.
#[cfg(test)]
pub fn parse_number(s: &[u8]) -> Option<f64> {
    parse_number_text(s, None)
}

/// `parse_number`, appending to `text` (when given) the number written
/// back: for a plain decimal of at most 15 significant digits, its own
/// digits without a `+`, leading zeros or trailing fraction zeros (the
/// same decimal value, so the same double, and at that length the
/// shortest form); for anything else, `push_number` of its value.
pub fn parse_number_text(s: &[u8], text: Option<&mut Vec<u8>>) -> Option<f64> {
    let (negative, body) = match s.first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    let mut mantissa: u64 = 0;
    let mut digits = 0usize;
    let mut significant = 0usize;
    let mut point = None;
    let mut short = true;
    let mut exponent_at = None;
    for (i, &c) in body.iter().enumerate() {
        match c {
            b'0'..=b'9' => {
                digits += 1;
                if short {
                    mantissa = mantissa * 10 + u64::from(c - b'0');
                    if mantissa != 0 {
                        significant += 1;
                        short = significant <= 15;
                    }
                }
            }
            b'.' if point.is_none() => point = Some(i),
            b'e' | b'E' => {
                exponent_at = Some(i);
                break;
            }
            _ => return None,
        }
    }
    if digits == 0 {
        return None;
    }
    let fraction = point.map_or(0, |dot| exponent_at.unwrap_or(body.len()) - dot - 1);
    if let Some(e) = exponent_at {
        let exp = &body[e + 1..];
        let exp_digits = match exp.first() {
            Some(b'+' | b'-') => &exp[1..],
            _ => exp,
        };
        if exp_digits.is_empty() || !exp_digits.iter().all(u8::is_ascii_digit) {
            return None;
        }
        short = false;
    }
    if short && fraction < POW10.len() {
        let v = mantissa as f64 / POW10[fraction];
        if let Some(out) = text {
            push_plain(out, negative, body, point);
        }
        return Some(if negative { -v } else { v });
    }
    // Only ASCII digits, signs, points and exponents got here.
    let v: f64 = std::str::from_utf8(s).ok()?.parse().ok()?;
    if let Some(out) = text
        && v.is_finite()
    {
        push_number(out, v);
    }
    Some(v)
}

/// The plain decimal `body` (digits with the point at `point`) without
/// leading zeros, trailing fraction zeros or a bare point.
fn push_plain(out: &mut Vec<u8>, negative: bool, body: &[u8], point: Option<usize>) {
    let (int, frac) = match point {
        Some(p) => (&body[..p], &body[p + 1..]),
        None => (body, &[][..]),
    };
    let int = &int[int.iter().position(|&c| c != b'0').unwrap_or(int.len())..];
    let frac = &frac[..frac.iter().rposition(|&c| c != b'0').map_or(0, |i| i + 1)];
    if negative {
        out.push(b'-');
    }
    if int.is_empty() {
        out.push(b'0');
    } else {
        out.extend_from_slice(int);
    }
    if !frac.is_empty() {
        out.push(b'.');
        out.extend_from_slice(frac);
    }
}

/// Writes a number in the shortest form that reads back as the same
/// double (`zmij`, several times faster than the standard formatter, which
/// matters for the millions of numbers of a large mesh), without the
/// `.0` of whole numbers or the `+` of exponents (rayshade reads `1e16`).
pub fn push_number(out: &mut Vec<u8>, x: f64) {
    debug_assert!(x.is_finite(), "{x} written");
    let mut buffer = zmij::Buffer::new();
    let text = buffer.format_finite(x).as_bytes();
    let text = text.strip_suffix(b".0").unwrap_or(text);
    match text.iter().position(|&c| c == b'+') {
        Some(plus) => {
            out.extend_from_slice(&text[..plus]);
            out.extend_from_slice(&text[plus + 1..]);
        }
        None => out.extend_from_slice(text),
    }
}

/// The text of each item of a table (vertices, normals, texture
/// coordinates), made once as it is read and copied into every triangle
/// that uses it.
#[derive(Default)]
pub struct TextTable {
    bytes: Vec<u8>,
    ends: Vec<usize>,
}

impl TextTable {
    /// Where the next item's numbers go: append them, separated by
    /// spaces, then `end_item`.
    pub fn bytes(&mut self) -> &mut Vec<u8> {
        &mut self.bytes
    }

    pub fn end_item(&mut self) {
        self.ends.push(self.bytes.len());
    }

    /// An item of these numbers.
    pub fn push_numbers(&mut self, numbers: &[f64]) {
        for (i, &x) in numbers.iter().enumerate() {
            if i > 0 {
                self.bytes.push(b' ');
            }
            push_number(&mut self.bytes, x);
        }
        self.end_item();
    }

    pub fn get(&self, i: u32) -> &[u8] {
        let i = i as usize;
        let start = if i == 0 { 0 } else { self.ends[i - 1] };
        &self.bytes[start..self.ends[i]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_parse_exactly() {
        for s in [
            "0",
            "-0",
            "1",
            "+2.5",
            "-0.173612",
            ".5",
            "5.",
            "1e3",
            "1E-7",
            "-2.5e+300",
            "0.1234567890123456789",
            "123456789012345678",
            "3.14159265358979323846",
            "0.000000000000000000000001",
            "1.7976931348623157e308",
            "4.9e-324",
        ] {
            let want: f64 = s.parse().unwrap();
            let got = parse_number(s.as_bytes()).unwrap();
            assert_eq!(got.to_bits(), want.to_bits(), "{s}");
        }
        // Pseudo-random plain decimals take the short path.
        let mut x: u64 = 0x2545_F491_4F6C_DD1D;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let digits = (x % 1_000_000_000_000_000) as f64;
            let s = format!("{:.*}", (x >> 60) as usize, digits / 1e9);
            let want: f64 = s.parse().unwrap();
            assert_eq!(
                parse_number(s.as_bytes()).unwrap().to_bits(),
                want.to_bits(),
                "{s}"
            );
        }
        for bad in [
            "", "-", "+", ".", "1e", "1e+", "--1", "1.2.3", "inf", "nan", "0x10", "1,5",
        ] {
            assert_eq!(parse_number(bad.as_bytes()), None, "{bad}");
        }
        assert_eq!(parse_number(b"1e400"), Some(f64::INFINITY));
    }

    #[test]
    fn numbers_are_short_and_exact() {
        let text = |x: f64| {
            let mut b = Vec::new();
            push_number(&mut b, x);
            String::from_utf8(b).unwrap()
        };
        assert_eq!(text(0.0), "0");
        assert_eq!(text(-0.0), "-0");
        assert_eq!(text(0.1), "0.1");
        assert_eq!(text(-2.5), "-2.5");
        assert_eq!(text(1e-7), "1e-7");
        assert_eq!(text(1.5e300), "1.5e300");
        assert_eq!(text(123456.0), "123456");
        assert_eq!(text(f64::MIN_POSITIVE), "2.2250738585072014e-308");
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..10_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if v.is_finite() {
                assert_eq!(text(v).parse::<f64>().unwrap().to_bits(), v.to_bits());
            }
        }
    }

    #[test]
    fn plain_decimals_come_back_as_they_were_written() {
        let back = |s: &str| {
            let mut out = Vec::new();
            let v = parse_number_text(s.as_bytes(), Some(&mut out)).unwrap();
            let text = String::from_utf8(out).unwrap();
            assert_eq!(
                text.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{s} -> {text}"
            );
            text
        };
        assert_eq!(back("-0.347373"), "-0.347373");
        assert_eq!(back("7.000000"), "7");
        assert_eq!(back("+0012.5000"), "12.5");
        assert_eq!(back(".5"), "0.5");
        assert_eq!(back("5."), "5");
        assert_eq!(back("-0.000"), "-0");
        assert_eq!(back("0"), "0");
        assert_eq!(back("0.0000001"), "0.0000001");
        // Not plain, or too long: written from the value.
        assert_eq!(back("1.5e3"), "1500");
        assert_eq!(back("2.5E-7"), "2.5e-7");
        assert_eq!(back("0.12345678901234567"), "0.12345678901234566");
        let mut x: u64 = 0x2545_F491_4F6C_DD1D;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let digits = (x % 1_000_000_000_000_000) as f64;
            let s = format!("{:.*}", (x >> 60) as usize, digits / 1e9 - 5e5);
            back(&s);
        }
    }
}
