//! Tokens of the scene language, with rayshade's lexical rules.
//!
//! - Numbers have no sign (the sign is a separate token) and take the forms
//!   `12`, `1.`, `1.5e3`, `.5`, `3e-2`.
//! - Names start with a letter and go on with letters, digits, `.`, `_` or
//!   `-`, so `planet.map` and `my-surf` are single names.
//! - File names are names joined by `/`, optionally led by `/`, `./` or `../`.
//! - Keywords are names that match the keyword list exactly.
//! - `/* */` comments are skipped even without the preprocessor; lines that
//!   start with `#` must be preprocessor line markers.

use super::diag::{Diagnostic, Location};
use super::keywords::Keyword;

#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    Num(f64),
    Name(String),
    FileName(String),
    Kw(Keyword),
    Punct(char),
    Eof,
}

impl Tok {
    /// How the token reads in a message.
    pub fn describe(&self) -> String {
        match self {
            Tok::Num(v) => format!("the number `{v}`"),
            Tok::Name(s) => format!("`{s}`"),
            Tok::FileName(s) => format!("`{s}`"),
            Tok::Kw(k) => format!("the keyword `{}`", k.text()),
            Tok::Punct(c) => format!("`{c}`"),
            Tok::Eof => "the end of the input".to_string(),
        }
    }
}

/// Position of a token in the preprocessed text (1-based line and column).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Pos {
    pub line: u32,
    pub col: u32,
    pub len: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    pub tok: Tok,
    pub pos: Pos,
}

/// Maps positions in the lexed text back to files for diagnostics.
pub trait SourceMap {
    fn location(&self, pos: Pos) -> Location;
}

/// Exact powers of ten: every one up to 1e22 is a double.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The value of a plain decimal (`123`, `0.49859`, `.5`) with at most 15
/// significant digits and 22 after the point, or `None` for anything else
/// (exponents, longer numbers). The digits as an integer and the power of
/// ten are then both exact doubles, so one division rounds correctly, as
/// the full parser would: this is the common case of generated scenes,
/// several times faster.
fn short_decimal(s: &[u8]) -> Option<f64> {
    let mut mantissa: u64 = 0;
    let mut digits = 0;
    let mut significant = 0;
    let mut point = None;
    for (i, &c) in s.iter().enumerate() {
        match c {
            b'0'..=b'9' => {
                mantissa = mantissa * 10 + u64::from(c - b'0');
                digits += 1;
                if mantissa != 0 {
                    significant += 1;
                    if significant > 15 {
                        return None;
                    }
                }
            }
            b'.' if point.is_none() => point = Some(i),
            _ => return None,
        }
    }
    let fraction = point.map_or(0, |dot| s.len() - dot - 1);
    if digits == 0 || fraction >= POW10.len() {
        return None;
    }
    Some(mantissa as f64 / POW10[fraction])
}

pub struct Lexer<'a> {
    text: &'a str,
    src: &'a [u8],
    i: usize,
    line: u32,
    line_start: usize,
    map: &'a dyn SourceMap,
    /// Columns count characters, not bytes: the characters between a
    /// line's start and a byte position, remembered as (line start, byte
    /// position, characters) so that tokens along a long line are counted
    /// once, not from the line's start each time.
    columns: std::cell::Cell<(usize, usize, u32)>,
}

/// Characters in UTF-8 bytes (which may start or end inside one): the
/// bytes that do not continue a character.
fn char_count(bytes: &[u8]) -> u32 {
    bytes.iter().filter(|&&b| b & 0xC0 != 0x80).count() as u32
}

fn is_name_start(c: u8) -> bool {
    c.is_ascii_alphabetic()
}

fn is_name_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, b'.' | b'_' | b'-')
}

impl<'a> Lexer<'a> {
    pub fn new(src: &'a str, map: &'a dyn SourceMap) -> Lexer<'a> {
        Lexer {
            text: src,
            src: src.as_bytes(),
            i: 0,
            line: 1,
            line_start: 0,
            columns: std::cell::Cell::new((0, 0, 0)),
            map,
        }
    }

    fn peek(&self, k: usize) -> u8 {
        self.src.get(self.i + k).copied().unwrap_or(0)
    }

    fn pos_at(&self, start: usize, line: u32, line_start: usize) -> Pos {
        let (cached_line, at, chars) = self.columns.get();
        let before = if cached_line == line_start && at <= start {
            chars + char_count(&self.src[at..start])
        } else {
            char_count(&self.src[line_start..start])
        };
        self.columns.set((line_start, start, before));
        Pos {
            line,
            col: before + 1,
            len: char_count(&self.src[start..self.i.max(start)]).max(1),
        }
    }

    fn error(&self, msg: String, pos: Pos) -> Diagnostic {
        Diagnostic::error(msg, Some(self.map.location(pos)))
    }

    fn newline(&mut self) {
        self.line += 1;
        self.line_start = self.i;
    }

    /// Skips blanks, comments and line markers.
    fn skip_trivia(&mut self) -> Result<(), Diagnostic> {
        loop {
            let c = self.peek(0);
            match c {
                b'\n' => {
                    self.i += 1;
                    self.newline();
                }
                b' ' | b'\t' | b'\r' | 0x0c | 0x0b => self.i += 1,
                b'/' if self.peek(1) == b'*' => {
                    let (start, line, ls) = (self.i, self.line, self.line_start);
                    self.i += 2;
                    loop {
                        if self.i >= self.src.len() {
                            self.i = start + 2;
                            return Err(self.error(
                                "unterminated comment".into(),
                                self.pos_at(start, line, ls),
                            ));
                        }
                        if self.src[self.i] == b'*' && self.peek(1) == b'/' {
                            self.i += 2;
                            break;
                        }
                        if self.src[self.i] == b'\n' {
                            self.i += 1;
                            self.newline();
                        } else {
                            self.i += 1;
                        }
                    }
                }
                b'#' if self.i == self.line_start => {
                    // Only cpp line markers may remain; the preprocessor
                    // has already consumed directives and kept line numbers
                    // in its own map, so the marker itself is skipped.
                    let start = self.i;
                    while self.i < self.src.len() && self.src[self.i] != b'\n' {
                        self.i += 1;
                    }
                    let text = String::from_utf8_lossy(&self.src[start + 1..self.i]);
                    let t = text.trim_start();
                    let t = t.strip_prefix("line").unwrap_or(t).trim_start();
                    if !t.starts_with(|c: char| c.is_ascii_digit()) {
                        return Err(self.error(
                            format!(
                                "unknown `#` control `{}` (run with the preprocessor, i.e. without -u)",
                                text.trim()
                            ),
                            self.pos_at(start, self.line, self.line_start),
                        ));
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    pub fn next_token(&mut self) -> Result<Token, Diagnostic> {
        self.skip_trivia()?;
        let start = self.i;
        let (line, ls) = (self.line, self.line_start);
        let c = self.peek(0);
        if self.i >= self.src.len() {
            return Ok(Token {
                tok: Tok::Eof,
                pos: self.pos_at(start, line, ls),
            });
        }
        let tok = if c.is_ascii_digit() || (c == b'.' && self.peek(1).is_ascii_digit()) {
            self.number()
        } else if is_name_start(c)
            || c == b'/'
            || (c == b'.' && (self.peek(1) == b'/' || self.peek(1) == b'.'))
        {
            match self.name_or_file() {
                Some(t) => t,
                None => {
                    self.i = start + 1;
                    Tok::Punct(c as char)
                }
            }
        } else if c.is_ascii() {
            self.i += 1;
            Tok::Punct(c as char)
        } else {
            // A UTF-8 sequence: report the whole character.
            let rest = std::str::from_utf8(&self.src[self.i..]).ok();
            let ch = rest.and_then(|s| s.chars().next()).unwrap_or('\u{fffd}');
            self.i += ch.len_utf8().max(1);
            return Err(self.error(
                format!("unexpected character `{ch}`"),
                self.pos_at(start, line, ls),
            ));
        };
        Ok(Token {
            tok,
            pos: self.pos_at(start, line, ls),
        })
    }

    fn number(&mut self) -> Tok {
        let start = self.i;
        while self.peek(0).is_ascii_digit() {
            self.i += 1;
        }
        if self.peek(0) == b'.' {
            self.i += 1;
            while self.peek(0).is_ascii_digit() {
                self.i += 1;
            }
        }
        if matches!(self.peek(0), b'e' | b'E') {
            let save = self.i;
            self.i += 1;
            if matches!(self.peek(0), b'+' | b'-') {
                self.i += 1;
            }
            if self.peek(0).is_ascii_digit() {
                while self.peek(0).is_ascii_digit() {
                    self.i += 1;
                }
            } else {
                self.i = save;
            }
        }
        // Digits, `.`, `e` and signs only: a slice on character boundaries.
        // `1.` parses in Rust too; the forms above are all valid floats.
        let digits = &self.text[start..self.i];
        Tok::Num(short_decimal(digits.as_bytes()).unwrap_or_else(|| digits.parse().unwrap_or(0.0)))
    }

    /// A name, or a file name when it contains `/`. Returns `None` when the
    /// characters form neither (a lone `/` or `.`), leaving them punctuation.
    fn name_or_file(&mut self) -> Option<Tok> {
        let start = self.i;
        // Optional leading "/" or "//".
        let mut j = self.i;
        let mut slashes = 0;
        while slashes < 2 && self.src.get(j) == Some(&b'/') {
            j += 1;
            slashes += 1;
        }
        let mut last_seg_is_name;
        let mut any_slash = slashes > 0;
        loop {
            // A segment: ".", "..", or a name.
            let seg_start = j;
            if self.src.get(j).copied().is_some_and(is_name_start) {
                j += 1;
                while self.src.get(j).copied().is_some_and(is_name_char) {
                    j += 1;
                }
                last_seg_is_name = true;
            } else if self.src[j..].starts_with(b"../") {
                j += 2;
                last_seg_is_name = false;
            } else if self.src[j..].starts_with(b"./") {
                j += 1;
                last_seg_is_name = false;
            } else {
                break;
            }
            let _ = seg_start;
            if self.src.get(j) == Some(&b'/')
                && self
                    .src
                    .get(j + 1)
                    .copied()
                    .is_some_and(|c| is_name_start(c) || c == b'.')
            {
                j += 1;
                any_slash = true;
                continue;
            }
            if !last_seg_is_name {
                return None;
            }
            self.i = j;
            let text = String::from_utf8_lossy(&self.src[start..j]).into_owned();
            return Some(if any_slash {
                Tok::FileName(text)
            } else if let Some(k) = Keyword::from_text(&text) {
                Tok::Kw(k)
            } else {
                Tok::Name(text)
            });
        }
        None
    }

    /// Lexes the whole input.
    pub fn tokenize(mut self) -> Result<Vec<Token>, Diagnostic> {
        let mut out = Vec::new();
        loop {
            let t = self.next_token()?;
            let end = t.tok == Tok::Eof;
            out.push(t);
            if end {
                return Ok(out);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct NoMap;
    impl SourceMap for NoMap {
        fn location(&self, pos: Pos) -> Location {
            Location {
                file: "t".into(),
                line: pos.line,
                col: pos.col,
                len: pos.len,
                text: None,
            }
        }
    }

    fn toks(s: &str) -> Vec<Tok> {
        Lexer::new(s, &NoMap)
            .tokenize()
            .unwrap()
            .into_iter()
            .map(|t| t.tok)
            .collect()
    }

    /// Columns and widths count characters, so a caret under a line with
    /// accented names or comments still points at the culprit.
    #[test]
    fn columns_count_characters() {
        let toks = Lexer::new("/* é */ sphere épée 1\nab", &NoMap).tokenize();
        let err = toks.expect_err("`é` cannot start a token");
        let loc = err.loc.expect("a location");
        assert_eq!((loc.line, loc.col, loc.len), (1, 16, 1));
        let ok = Lexer::new("/* é */ sphere 12\n/*ü*/x", &NoMap)
            .tokenize()
            .unwrap();
        let pos: Vec<(u32, u32, u32)> = ok
            .iter()
            .map(|t| (t.pos.line, t.pos.col, t.pos.len))
            .collect();
        assert_eq!(&pos[..3], &[(1, 9, 6), (1, 16, 2), (2, 6, 1)]);
    }

    #[test]
    fn numbers_in_every_form() {
        assert_eq!(
            toks("12 1. 1.5e3 .5 3e-2 -4"),
            vec![
                Tok::Num(12.0),
                Tok::Num(1.0),
                Tok::Num(1500.0),
                Tok::Num(0.5),
                Tok::Num(0.03),
                Tok::Punct('-'),
                Tok::Num(4.0),
                Tok::Eof
            ]
        );
    }

    #[test]
    fn names_keywords_and_files() {
        assert_eq!(
            toks("sphere spheres planet.map my-surf ../tex/a.rle /abs/x"),
            vec![
                Tok::Kw(Keyword::Sphere),
                Tok::Name("spheres".into()),
                Tok::Name("planet.map".into()),
                Tok::Name("my-surf".into()),
                Tok::FileName("../tex/a.rle".into()),
                Tok::FileName("/abs/x".into()),
                Tok::Eof
            ]
        );
    }

    #[test]
    fn comments_and_positions() {
        let t = Lexer::new("/* a\n b */ sphere\n  (1)", &NoMap)
            .tokenize()
            .unwrap();
        assert_eq!(t[0].tok, Tok::Kw(Keyword::Sphere));
        assert_eq!((t[0].pos.line, t[0].pos.col, t[0].pos.len), (2, 7, 6));
        assert_eq!(t[1].tok, Tok::Punct('('));
        assert_eq!((t[1].pos.line, t[1].pos.col), (3, 3));
    }

    #[test]
    fn unterminated_comment_is_an_error() {
        let e = Lexer::new("sphere /* forever", &NoMap)
            .tokenize()
            .unwrap_err();
        assert!(e.message.contains("unterminated comment"));
        assert_eq!(e.loc.unwrap().col, 8);
    }

    #[test]
    fn line_markers_are_skipped_and_other_hash_lines_rejected() {
        assert_eq!(
            toks("# 3 \"a.ray\"\nbox"),
            vec![Tok::Kw(Keyword::Box), Tok::Eof]
        );
        assert!(Lexer::new("#include \"x\"\n", &NoMap).tokenize().is_err());
    }

    #[test]
    fn garbage_does_not_panic() {
        for s in [
            "\u{1F600}",
            "/",
            ".",
            "..",
            "./",
            "a/",
            "\0\x01",
            "1e",
            "1e+",
        ] {
            let _ = Lexer::new(s, &NoMap).tokenize();
        }
    }
}

#[cfg(test)]
mod number_tests {
    use super::short_decimal;

    /// The fast path gives exactly what the full parser gives.
    #[test]
    fn short_decimals_parse_as_the_standard_parser_does() {
        let mut cases: Vec<String> = [
            "0",
            "1",
            "12",
            "0.5",
            ".5",
            "5.",
            "0.49859",
            "3.14159265358979",
            "123456789012345",
            "0.000000000000001",
            "1.7976931348623",
            "0.1",
            "0.2",
            "0.3",
            "9.99999999999999",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        // Pseudo-random decimals of every length and point position.
        let mut x: u64 = 12345;
        for _ in 0..20_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let len = 1 + (x >> 60) as usize % 15;
            let digits: String = (0..len)
                .map(|k| char::from(b'0' + ((x >> (k * 4 % 56)) % 10) as u8))
                .collect();
            let dot = (x >> 8) as usize % (len + 1);
            cases.push(format!("{}.{}", &digits[..dot], &digits[dot..]));
        }
        for s in &cases {
            let want: f64 = s.parse().unwrap();
            assert_eq!(short_decimal(s.as_bytes()), Some(want), "{s}");
        }
        // Left to the full parser.
        for s in [
            "1e5",
            "1234567890123456",
            "123456789012345678901234567890",
            "1.2.3",
            "",
            ".",
            "0.00000000000000000000001",
        ] {
            assert_eq!(short_decimal(s.as_bytes()), None, "{s}");
        }
    }
}
