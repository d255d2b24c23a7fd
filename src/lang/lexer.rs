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

/// A token. Names and file names are slices of the text being lexed, so
/// tokens are copied, never allocated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tok<'a> {
    Num(f64),
    Name(&'a str),
    FileName(&'a str),
    Kw(Keyword),
    Punct(char),
    Eof,
}

impl Tok<'_> {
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

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Token<'a> {
    pub tok: Tok<'a>,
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

/// Powers of ten as integers, up to the eight digits `digits_value` reads.
const POW10_INT: [u64; 9] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
];

/// How many of the eight bytes of `w` (the first in its lowest byte)
/// are digits before the first that is not, 8 if all are. A byte below
/// `0` borrows in the subtraction and one above `9` carries in the
/// addition, each setting its top bit; what a borrow or carry does to
/// the bytes after the first non-digit does not matter, and the digits
/// before it neither borrow nor carry.
#[inline(always)]
fn leading_digits(w: u64) -> usize {
    let below = w.wrapping_sub(0x3030_3030_3030_3030);
    let above = w.wrapping_add(0x4646_4646_4646_4646);
    ((below | above) & 0x8080_8080_8080_8080).trailing_zeros() as usize / 8
}

/// The value of the first `n` (1 to 8) bytes of `w`, digits, as a
/// decimal integer: the digits are moved to the top of the word (zeros
/// before them), then pairs, fours and the eight are combined by
/// multiplications.
#[inline(always)]
fn digits_value(w: u64, n: usize) -> u64 {
    debug_assert!((1..=8).contains(&n));
    let d = w.wrapping_sub(0x3030_3030_3030_3030) << (8 * (8 - n));
    let pairs = d.wrapping_mul(10).wrapping_add(d >> 8);
    let fours = 0x0000_00FF_0000_00FF;
    (((pairs & fours).wrapping_mul(100 + (1_000_000 << 32)))
        .wrapping_add(((pairs >> 16) & fours).wrapping_mul(1 + (10_000 << 32)))
        >> 32) as u32 as u64
}

/// Integers up to this are exact doubles.
const EXACT_INT: u64 = 1 << 53;

/// The value of the digits `mantissa` times ten to `exp10`, when both
/// the mantissa and the power of ten are exact doubles: one
/// multiplication or division of exact operands then rounds correctly,
/// giving what a correctly rounding parser gives (Clinger's fast path).
/// `None` otherwise, for the full parser.
fn exact_decimal(mantissa: u64, exp10: i64) -> Option<f64> {
    if mantissa > EXACT_INT || exp10.unsigned_abs() as usize >= POW10.len() {
        return None;
    }
    let m = mantissa as f64;
    Some(if exp10 >= 0 {
        m * POW10[exp10 as usize]
    } else {
        m / POW10[(-exp10) as usize]
    })
}

/// The value of a plain decimal (`123`, `0.49859`, `.5`) whose digits
/// form an integer of at most 2^53 and that has at most 22 digits after
/// the point, or `None` for anything else (exponents, longer numbers).
#[cfg(test)]
fn short_decimal(s: &[u8]) -> Option<f64> {
    let mut mantissa: u64 = 0;
    let mut digits = 0;
    let mut point = None;
    for (i, &c) in s.iter().enumerate() {
        match c {
            b'0'..=b'9' => {
                mantissa = mantissa.checked_mul(10)?.checked_add(u64::from(c - b'0'))?;
                digits += 1;
            }
            b'.' if point.is_none() => point = Some(i),
            _ => return None,
        }
    }
    let fraction = point.map_or(0, |dot| s.len() - dot - 1);
    if digits == 0 {
        return None;
    }
    exact_decimal(mantissa, -(fraction as i64))
}

/// What a byte can be, from a table: one lookup per byte in the loops
/// that scan names, numbers and blanks.
const DIGIT: u8 = 1;
const NAME_START: u8 = 2;
const NAME_CHAR: u8 = 4;
const BLANK: u8 = 8;

const fn byte_classes() -> [u8; 256] {
    let mut t = [0u8; 256];
    let mut b = 0;
    while b < 256 {
        let c = b as u8;
        let mut k = 0;
        if c.is_ascii_digit() {
            k |= DIGIT | NAME_CHAR;
        }
        if c.is_ascii_alphabetic() {
            k |= NAME_START | NAME_CHAR;
        }
        if matches!(c, b'.' | b'_' | b'-') {
            k |= NAME_CHAR;
        }
        if matches!(c, b' ' | b'\t' | b'\r' | 0x0c | 0x0b) {
            k |= BLANK;
        }
        t[b] = k;
        b += 1;
    }
    t
}

static CLASS: [u8; 256] = byte_classes();

fn is(c: u8, class: u8) -> bool {
    CLASS[c as usize] & class != 0
}

/// Cloned to go back to where it was (`Parser::plain_primitive`).
#[derive(Clone)]
pub struct Lexer<'a> {
    text: &'a str,
    src: &'a [u8],
    i: usize,
    line: u32,
    line_start: usize,
    /// Whether the current line holds only ASCII so far: then a column is
    /// a byte offset, and a token's width its length in bytes. Tokens are
    /// ASCII; other characters come only in comments and line markers.
    ascii_line: bool,
    map: &'a dyn SourceMap,
    /// Digits read into the number being lexed (`digits`).
    mantissa_digits: usize,
    /// Columns count characters, not bytes: the characters between a
    /// line's start and a byte position, remembered as (line start, byte
    /// position, characters) so that tokens along a long line are counted
    /// once, not from the line's start each time.
    columns: std::cell::Cell<(usize, usize, u32)>,
    /// Where the last two tokens read started (the older first): the
    /// parser, two tokens ahead, finds its current token's byte offset
    /// there (`Lexer::second_last_start`).
    starts: [usize; 2],
}

/// Characters in UTF-8 bytes (which may start or end inside one): the
/// bytes that do not continue a character.
fn char_count(bytes: &[u8]) -> u32 {
    bytes.iter().filter(|&&b| b & 0xC0 != 0x80).count() as u32
}

impl<'a> Lexer<'a> {
    pub fn new(src: &'a str, map: &'a dyn SourceMap) -> Lexer<'a> {
        Lexer {
            text: src,
            src: src.as_bytes(),
            i: 0,
            line: 1,
            line_start: 0,
            ascii_line: true,
            mantissa_digits: 0,
            columns: std::cell::Cell::new((0, 0, 0)),
            map,
            starts: [0; 2],
        }
    }

    /// The text being lexed.
    pub fn text(&self) -> &'a str {
        self.text
    }

    /// The byte offset where the token before the last one read started
    /// (a token read without error: `next_token` returned it).
    pub fn second_last_start(&self) -> usize {
        self.starts[0]
    }

    /// The byte offset where the last token read started (a token read
    /// without error).
    pub fn last_start(&self) -> usize {
        self.starts[1]
    }

    /// Goes on from byte `offset` of the text, which is on line `line`
    /// (1-based), as if the text before had been read.
    pub fn seek(&mut self, offset: usize, line: u32) {
        let line_start = memchr::memrchr(b'\n', &self.src[..offset]).map_or(0, |n| n + 1);
        self.i = offset;
        self.line = line;
        self.line_start = line_start;
        self.ascii_line = self.src[line_start..offset].is_ascii();
        self.columns.set((0, 0, 0));
    }

    fn peek(&self, k: usize) -> u8 {
        self.src.get(self.i + k).copied().unwrap_or(0)
    }

    fn pos_at(&self, start: usize, line: u32, line_start: usize) -> Pos {
        if self.ascii_line && line_start == self.line_start {
            return Pos {
                line,
                col: (start - line_start) as u32 + 1,
                len: (self.i.max(start) - start).max(1) as u32,
            };
        }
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
        self.ascii_line = true;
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
                _ if is(c, BLANK) => {
                    self.i += 1;
                    while is(self.peek(0), BLANK) {
                        self.i += 1;
                    }
                }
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
                        let b = self.src[self.i];
                        if b == b'*' && self.peek(1) == b'/' {
                            self.i += 2;
                            break;
                        }
                        self.i += 1;
                        if b == b'\n' {
                            self.newline();
                        } else if b >= 0x80 {
                            self.ascii_line = false;
                        }
                    }
                }
                b'#' if self.i == self.line_start => {
                    // Only cpp line markers may remain; the preprocessor
                    // has already consumed directives and kept line numbers
                    // in its own map, so the marker itself is skipped.
                    let start = self.i;
                    self.i +=
                        memchr::memchr(b'\n', &self.src[start..]).unwrap_or(self.src.len() - start);
                    if !self.src[start..self.i].is_ascii() {
                        self.ascii_line = false;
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

    pub fn next_token(&mut self) -> Result<Token<'a>, Diagnostic> {
        self.skip_trivia()?;
        let start = self.i;
        let (line, ls) = (self.line, self.line_start);
        if self.i >= self.src.len() {
            self.starts = [self.starts[1], start];
            return Ok(Token {
                tok: Tok::Eof,
                pos: self.pos_at(start, line, ls),
            });
        }
        let c = self.src[self.i];
        let tok = if is(c, DIGIT) || (c == b'.' && is(self.peek(1), DIGIT)) {
            self.number()
        } else if is(c, NAME_START)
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
            self.ascii_line = false;
            let rest = std::str::from_utf8(&self.src[self.i..]).ok();
            let ch = rest.and_then(|s| s.chars().next()).unwrap_or('\u{fffd}');
            self.i += ch.len_utf8().max(1);
            return Err(self.error(
                format!("unexpected character `{ch}`"),
                self.pos_at(start, line, ls),
            ));
        };
        self.starts = [self.starts[1], start];
        Ok(Token {
            tok,
            pos: self.pos_at(start, line, ls),
        })
    }

    /// Digits from `self.i` on, accumulated into `mantissa`; `exact`
    /// is cleared when the digits so far may not fit in it. Returns how
    /// many there were. Eight bytes are looked at at once where eight are
    /// left (`leading_digits`, `digits_value`), the text's last few one
    /// by one; `mantissa` ends the same either way (both wrap alike).
    #[inline(always)]
    fn digits(&mut self, mantissa: &mut u64, exact: &mut bool) -> usize {
        let start = self.i;
        let mut m = *mantissa;
        let mut whole_words = true;
        while let Some(word) = self.src.get(self.i..self.i + 8) {
            let w = u64::from_le_bytes(word.try_into().expect("eight bytes"));
            let n = leading_digits(w);
            if n > 0 {
                m = m
                    .wrapping_mul(POW10_INT[n])
                    .wrapping_add(digits_value(w, n));
                self.i += n;
            }
            if n < 8 {
                whole_words = false;
                break;
            }
        }
        if whole_words {
            while let Some(&c) = self.src.get(self.i) {
                if !is(c, DIGIT) {
                    break;
                }
                m = m.wrapping_mul(10).wrapping_add(u64::from(c - b'0'));
                self.i += 1;
            }
        }
        let n = self.i - start;
        // Nineteen digits always fit in 64 bits; past that the count of
        // digits read into `m` decides (leading zeros count too: rare).
        self.mantissa_digits += n;
        if self.mantissa_digits > 19 {
            *exact = false;
        }
        *mantissa = m;
        n
    }

    /// A number: `12`, `1.`, `1.5e3`, `.5`, `3e-2`. Read in one pass; the
    /// value comes from the digits when they and the power of ten are
    /// exact (`exact_decimal`), else from the standard parser, which
    /// rounds correctly too.
    #[inline(always)]
    fn number(&mut self) -> Tok<'a> {
        match self.short_number() {
            Some(v) => Tok::Num(v),
            None => self.any_number(),
        }
    }

    /// A number of at most seven digits, perhaps a point and at most
    /// seven digits more, with no exponent (`12`, `9.971751`, `.5`,
    /// `3.`), as most numbers of generated scenes are: its value, as
    /// `any_number` finds it (the digits' integer, exact, divided by the
    /// power of ten of the digits after the point), from a word of eight
    /// bytes on each side of the point. `None`, with nothing read, for
    /// any other number, and within sixteen bytes of the text's end.
    #[inline(always)]
    fn short_number(&mut self) -> Option<f64> {
        let word = |at: usize| {
            self.src
                .get(at..at + 8)
                .map(|w| u64::from_le_bytes(w.try_into().expect("eight bytes")))
        };
        let value = |w: u64, n: usize| if n == 0 { 0 } else { digits_value(w, n) };
        let w = word(self.i)?;
        let whole = leading_digits(w);
        if whole == 8 {
            return None;
        }
        let mut mantissa = value(w, whole);
        let mut end = self.i + whole;
        let mut fraction = 0;
        if self.src[end] == b'.' {
            let w = word(end + 1)?;
            fraction = leading_digits(w);
            if fraction == 8 {
                return None;
            }
            mantissa = mantissa * POW10_INT[fraction] + value(w, fraction);
            end += 1 + fraction;
        }
        if whole + fraction == 0 || matches!(self.src.get(end), Some(b'e' | b'E')) {
            return None;
        }
        self.i = end;
        // Below 10^14: converted exactly, as a signed integer is at once.
        let m = mantissa as i64 as f64;
        Some(if fraction == 0 {
            m
        } else {
            m / POW10[fraction]
        })
    }

    /// `number` for any number, read as `number` describes.
    fn any_number(&mut self) -> Tok<'a> {
        let start = self.i;
        let mut mantissa = 0u64;
        let mut exact = true;
        self.mantissa_digits = 0;
        self.digits(&mut mantissa, &mut exact);
        let mut fraction = 0;
        if self.peek(0) == b'.' {
            self.i += 1;
            fraction = self.digits(&mut mantissa, &mut exact);
        }
        let mut exp10: i64 = 0;
        if matches!(self.peek(0), b'e' | b'E') {
            let save = self.i;
            self.i += 1;
            let negative = self.peek(0) == b'-';
            if matches!(self.peek(0), b'+' | b'-') {
                self.i += 1;
            }
            if is(self.peek(0), DIGIT) {
                let mut e = 0u64;
                let mut e_exact = true;
                self.mantissa_digits = 0;
                self.digits(&mut e, &mut e_exact);
                // Beyond this the fast path is out of reach anyway.
                let e = if e_exact {
                    e.min(1 << 20) as i64
                } else {
                    1 << 20
                };
                exp10 = if negative { -e } else { e };
            } else {
                self.i = save;
            }
        }
        let fast = if exact {
            exact_decimal(mantissa, exp10 - fraction as i64)
        } else {
            None
        };
        // Digits, `.`, `e` and signs only: a slice on character boundaries.
        // `1.` parses in Rust too; the forms above are all valid floats.
        Tok::Num(fast.unwrap_or_else(|| self.text[start..self.i].parse().unwrap_or(0.0)))
    }

    /// A number written plainly at the current position, after blanks
    /// and line ends only, perhaps signed (`-` or `+` with only blanks
    /// between it and the digits): its value, finite, as the parser reads
    /// the tokens `Num` or `-` `Num`. `None`, with nothing consumed, when
    /// anything else comes first (a comment, a line marker, a name, an
    /// expression, a number that overflows): the tokens are then read
    /// one by one as usual. Generated scenes are mostly such numbers;
    /// reading them without making tokens is most of the parser's speed.
    #[inline(always)]
    pub fn plain_number(&mut self) -> Option<f64> {
        // Most often: one blank, perhaps a minus, a short number.
        let at = self.i;
        if self.peek(0) == b' ' {
            let negative = self.peek(1) == b'-';
            self.i = at + 1 + usize::from(negative);
            if let Some(v) = self.short_number() {
                return Some(if negative { -v } else { v });
            }
            self.i = at;
        }
        self.any_plain_number()
    }

    /// `plain_number` for any number written plainly.
    fn any_plain_number(&mut self) -> Option<f64> {
        let saved = (self.i, self.line, self.line_start, self.ascii_line);
        self.skip_blank_lines();
        let negative = match self.peek(0) {
            b'-' => true,
            b'+' => false,
            _ => return self.plain_unsigned().or_else(|| self.restore(saved)),
        };
        self.i += 1;
        self.skip_blank_lines();
        match self.plain_unsigned() {
            Some(v) => Some(if negative { -v } else { v }),
            None => self.restore(saved),
        }
    }

    /// A number (unsigned) after blanks and line ends, as `plain_number`
    /// reads the number after a sign.
    pub fn plain_unsigned_after_blanks(&mut self) -> Option<f64> {
        let saved = (self.i, self.line, self.line_start, self.ascii_line);
        self.skip_blank_lines();
        self.plain_unsigned().or_else(|| self.restore(saved))
    }

    /// A number (unsigned) at the current position, if one starts there
    /// and its value is finite; otherwise `None`, with the position where
    /// it was.
    fn plain_unsigned(&mut self) -> Option<f64> {
        let c = self.peek(0);
        if !(is(c, DIGIT) || (c == b'.' && is(self.peek(1), DIGIT))) {
            return None;
        }
        if let Some(v) = self.short_number() {
            return Some(v);
        }
        let start = self.i;
        match self.any_number() {
            Tok::Num(v) if v.is_finite() => Some(v),
            _ => {
                self.i = start;
                None
            }
        }
    }

    /// Blanks and line ends, as `skip_trivia` skips them.
    fn skip_blank_lines(&mut self) {
        loop {
            let c = self.peek(0);
            if c == b'\n' {
                self.i += 1;
                self.newline();
            } else if is(c, BLANK) {
                self.i += 1;
            } else {
                return;
            }
        }
    }

    fn restore(
        &mut self,
        (i, line, line_start, ascii_line): (usize, u32, usize, bool),
    ) -> Option<f64> {
        self.i = i;
        self.line = line;
        self.line_start = line_start;
        self.ascii_line = ascii_line;
        None
    }

    /// A name, or a file name when it contains `/`. Returns `None` when the
    /// characters form neither (a lone `/` or `.`), leaving them punctuation.
    fn name_or_file(&mut self) -> Option<Tok<'a>> {
        let start = self.i;
        let at = |j: usize| self.src.get(j).copied().unwrap_or(0);
        // Optional leading "/" or "//".
        let mut j = self.i;
        let mut slashes = 0;
        while slashes < 2 && at(j) == b'/' {
            j += 1;
            slashes += 1;
        }
        let mut any_slash = slashes > 0;
        loop {
            // A segment: ".", "..", or a name.
            let last_seg_is_name;
            if is(at(j), NAME_START) {
                j += 1;
                while is(at(j), NAME_CHAR) {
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
                return None;
            }
            if at(j) == b'/' && (is(at(j + 1), NAME_START) || at(j + 1) == b'.') {
                j += 1;
                any_slash = true;
                continue;
            }
            if !last_seg_is_name {
                return None;
            }
            self.i = j;
            // Names are ASCII: the slice is on character boundaries.
            let text = &self.text[start..j];
            return Some(if any_slash {
                Tok::FileName(text)
            } else if let Some(k) = Keyword::from_text(text) {
                Tok::Kw(k)
            } else {
                Tok::Name(text)
            });
        }
    }

    /// Lexes the whole input.
    pub fn tokenize(mut self) -> Result<Vec<Token<'a>>, Diagnostic> {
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

    fn toks(s: &str) -> Vec<Tok<'_>> {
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
                Tok::Name("spheres"),
                Tok::Name("planet.map"),
                Tok::Name("my-surf"),
                Tok::FileName("../tex/a.rle"),
                Tok::FileName("/abs/x"),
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
    use super::*;

    struct NoMap;
    impl SourceMap for NoMap {
        fn location(&self, _: Pos) -> Location {
            Location {
                file: "t".into(),
                line: 0,
                col: 0,
                len: 0,
                text: None,
            }
        }
    }

    /// The value the lexer reads for `s`, which must lex as one number.
    fn lexed(s: &str) -> f64 {
        let mut lx = Lexer::new(s, &NoMap);
        let t = lx.next_token().unwrap();
        assert_eq!(lx.next_token().unwrap().tok, Tok::Eof, "{s} is one token");
        match t.tok {
            Tok::Num(v) => v,
            other => panic!("{s}: {other:?}"),
        }
    }

    /// Bit for bit what the standard (correctly rounding) parser gives.
    fn check(s: &str) {
        let want: f64 = s.parse().unwrap();
        let got = lexed(s);
        assert_eq!(got.to_bits(), want.to_bits(), "{s}: {got:e} vs {want:e}");
    }

    /// Pseudo-random numbers of every length, point position and
    /// exponent, and the edges of the fast path.
    #[test]
    fn numbers_read_exactly_as_the_standard_parser_reads_them() {
        for s in [
            "0",
            "1",
            "12",
            "0.5",
            ".5",
            "5.",
            "0.49859",
            "3.14159265358979",
            "3.141592653589793",
            "3.1415926535897932384626433832795",
            "123456789012345",
            "1234567890123456",
            "9007199254740992",
            "9007199254740993",
            "9007199254740994",
            "18446744073709551615",
            "18446744073709551616",
            "123456789012345678901234567890",
            "0.000000000000001",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "1.7976931348623157e308",
            "1.7976931348623159e308",
            "1e308",
            "1e309",
            "2.2250738585072014e-308",
            "2.2250738585072011e-308",
            "4.9406564584124654e-324",
            "2.4703282292062327e-324",
            "2.4703282292062328e-324",
            "1e-400",
            "0e999999999999999999999",
            "1e22",
            "1e23",
            "1e-22",
            "1e-23",
            "9007199254740993e22",
            "9007199254740992e22",
            "9007199254740992e-22",
            "1.5e3",
            "1.5E+3",
            "3e-2",
            "0.1",
            "0.2",
            "0.3",
            "9.99999999999999",
            "0.000001",
            "123.456e-7",
            "1e00000000000000000000000000000000000001",
            "00000000000000000000000000000000000000001.5",
            "8.589973e9",
        ] {
            check(s);
        }
        let mut x: u64 = 12345;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            x >> 16
        };
        for _ in 0..200_000 {
            let len = 1 + next() as usize % 20;
            let digits: String = (0..len)
                .map(|_| char::from(b'0' + (next() % 10) as u8))
                .collect();
            let dot = next() as usize % (len + 1);
            let mut s = format!("{}.{}", &digits[..dot], &digits[dot..]);
            if s == "." {
                continue;
            }
            match next() % 4 {
                0 => {}
                1 => s += &format!("e{}", next() % 30),
                2 => s += &format!("e-{}", next() % 30),
                _ => s += &format!("E+{}", next() % 330),
            }
            check(&s);
        }
        // Doubles written as Rust writes them (shortest round trip), and
        // as `%.6f` writes them.
        for _ in 0..100_000 {
            let v = f64::from_bits(next() << 16 | next() & 0xffff);
            if v.is_finite() && v > 0.0 {
                check(&format!("{v}"));
                check(&format!("{v:e}"));
                if v < 1e15 {
                    check(&format!("{v:.6}"));
                }
            }
        }
    }

    /// Eight bytes at a time: the count of leading digits and their value
    /// are the byte-by-byte ones for every byte that can end the digits,
    /// at every place, with anything after it.
    #[test]
    fn words_of_digits_read_as_bytes_of_digits() {
        let mut rng = crate::random::Drand48::new(8);
        let mut byte = || (rng.next_f64() * 256.0) as u8;
        for n in 0..=8 {
            for stop in 0..=255u8 {
                if stop.is_ascii_digit() {
                    continue;
                }
                for _ in 0..8 {
                    let mut b = [0u8; 8];
                    for (k, x) in b.iter_mut().enumerate() {
                        *x = match k.cmp(&n) {
                            std::cmp::Ordering::Less => b'0' + byte() % 10,
                            std::cmp::Ordering::Equal => stop,
                            std::cmp::Ordering::Greater => byte(),
                        };
                    }
                    let w = u64::from_le_bytes(b);
                    assert_eq!(leading_digits(w), n, "{b:?}");
                    if n > 0 {
                        let want = b[..n]
                            .iter()
                            .fold(0u64, |m, &c| m * 10 + u64::from(c - b'0'));
                        assert_eq!(digits_value(w, n), want, "{b:?}");
                    }
                }
            }
        }
        assert_eq!(leading_digits(u64::from_le_bytes(*b"99999999")), 8);
        assert_eq!(
            digits_value(u64::from_le_bytes(*b"99999999"), 8),
            99_999_999
        );
        assert_eq!(digits_value(u64::from_le_bytes(*b"00000001"), 8), 1);
    }

    /// Numbers at the text's end (fewer than eight bytes left) and
    /// across it read as elsewhere.
    #[test]
    fn numbers_read_alike_near_the_end_of_the_text() {
        for s in [
            "1",
            "12345678",
            "123456789",
            "1234567.5",
            "0.1234567",
            "9.99999999",
            "1e5",
            "123456789012345678901",
            "1.000000000000000000001",
        ] {
            for pad in ["", " ", "        ", "\n1 2 3 4 5 6 7 8"] {
                let text = format!("{s}{pad}");
                let mut lx = Lexer::new(&text, &NoMap);
                let Tok::Num(v) = lx.next_token().unwrap().tok else {
                    panic!("{text:?} starts with a number")
                };
                assert_eq!(v.to_bits(), s.parse::<f64>().unwrap().to_bits(), "{text:?}");
            }
        }
    }

    /// Short numbers read from words (`short_number`) read as any number
    /// is read (`any_number`), to the same bits and the same end, at
    /// every place in texts of digits, points, exponents and what may
    /// follow a number, near their ends too; and many numbers of such
    /// texts are short.
    #[test]
    fn short_numbers_read_as_any_number() {
        const PIECES: &[&str] = &[
            "0",
            "1",
            "9",
            "12",
            "0.5",
            ".",
            "..",
            "e",
            "E5",
            "e-3",
            "-",
            "+",
            " ",
            "\n",
            "x",
            "1234567",
            "12345678",
            "0.032867",
            "9.971751",
            "99999999.9",
            "/*",
            "#",
        ];
        let mut rng = crate::random::Drand48::new(19);
        let (mut short, mut numbers) = (0, 0);
        for _ in 0..20_000 {
            let n = 1 + (rng.next_f64() * 12.0) as usize;
            let text: String = (0..n)
                .map(|_| PIECES[(rng.next_f64() * PIECES.len() as f64) as usize])
                .collect();
            for at in 0..text.len() {
                let c = text.as_bytes()[at];
                let next = text.as_bytes().get(at + 1).copied().unwrap_or(0);
                if !(c.is_ascii_digit() || (c == b'.' && next.is_ascii_digit())) {
                    continue;
                }
                let mut fast = Lexer::new(&text, &NoMap);
                fast.i = at;
                let mut general = fast.clone();
                let Tok::Num(want) = general.any_number() else {
                    panic!("{text:?} at {at}: a number")
                };
                numbers += 1;
                if let Some(got) = fast.short_number() {
                    short += 1;
                    assert_eq!(got.to_bits(), want.to_bits(), "{text:?} at {at}");
                    assert_eq!(fast.i, general.i, "{text:?} at {at}");
                } else {
                    assert_eq!(fast.i, at, "{text:?} at {at}: nothing read");
                }
            }
        }
        assert!(short * 4 > numbers, "{short} short of {numbers}");
    }

    /// Plain decimals take the fast path, the rest the standard parser.
    #[test]
    fn the_fast_path_takes_plain_decimals_only() {
        for s in [
            "0",
            "12",
            "0.5",
            ".5",
            "5.",
            "1234567890123456",
            "9007199254740992",
        ] {
            assert_eq!(short_decimal(s.as_bytes()), Some(s.parse().unwrap()), "{s}");
        }
        for s in [
            "1e5",
            "9007199254740993",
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
