//! The rayshade text being written, with the place in the NFF file each
//! of its lines came from, and the way back: a `SourceMap` that turns a
//! position in the written text into the NFF file's line and column.

use std::fmt::Write;
use std::sync::{Arc, OnceLock};

use crate::lang::cpp::{line_starts, line_text};
use crate::lang::diag::Location;
use crate::lang::lexer::{Pos, SourceMap};

/// Rayshade text written line by line.
#[derive(Default)]
pub struct Text {
    pub text: String,
    /// For each finished line, the byte offset in the NFF text of the word
    /// it came from.
    pub origins: Vec<usize>,
}

impl Text {
    pub fn word(&mut self, s: &str) {
        self.text.push_str(s);
    }

    /// A space, then `x`.
    pub fn num(&mut self, x: f64) {
        self.text.push(' ');
        push_number(&mut self.text, x);
    }

    /// A space, then a number of the file as it was written there when
    /// rayshade reads that as the same value, else as `num` writes it.
    pub fn given(&mut self, n: Num) {
        self.text.push(' ');
        self.bare_given(n);
    }

    /// `given` without the space.
    pub fn bare_given(&mut self, n: Num) {
        if reads_the_same(n.text) {
            self.text.push_str(n.text);
        } else {
            push_number(&mut self.text, n.value);
        }
    }

    pub fn givens(&mut self, ns: &[Num]) {
        for &n in ns {
            self.given(n);
        }
    }

    pub fn nums(&mut self, xs: &[f64]) {
        for &x in xs {
            self.num(x);
        }
    }

    /// Ends the line, which came from the NFF word at byte `origin`.
    pub fn end_line(&mut self, origin: usize) {
        self.text.push('\n');
        self.origins.push(origin);
    }

    /// A whole line.
    pub fn line(&mut self, s: &str, origin: usize) {
        self.word(s);
        self.end_line(origin);
    }
}

/// A number read from the NFF file, and its text there.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Num<'t> {
    pub value: f64,
    pub text: &'t str,
}

/// Whether rayshade's lexer reads `text` as the value Rust's parser gives
/// it: a plain decimal with an optional minus and exponent (`-12.5e-3`,
/// `.5`, `5.`), which both read correctly rounded. Passing such numbers on
/// as they are spares formatting them again, the bulk of the work on a
/// large file; other forms (`+1`, `1E5` aside) are written afresh.
pub fn reads_the_same(text: &str) -> bool {
    let b = text.strip_prefix('-').unwrap_or(text).as_bytes();
    let digits = |from: usize| b[from..].iter().take_while(|c| c.is_ascii_digit()).count();
    let whole = digits(0);
    let mut i = whole;
    let mut fraction = 0;
    if b.get(i) == Some(&b'.') {
        fraction = digits(i + 1);
        i += 1 + fraction;
    }
    if whole + fraction == 0 {
        return false;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        if matches!(b.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        let exponent = digits(i);
        if exponent == 0 {
            return false;
        }
        i += exponent;
    }
    i == b.len()
}

/// `x` as the shortest decimal that reads back as the same double, which
/// rayshade's lexer accepts: `0.5`, `12`, `-3`, `1e-7`, `2.5e20`. (The awk
/// converter printed `%f`, six decimals; the exact value loses nothing.)
pub fn push_number(out: &mut String, x: f64) {
    debug_assert!(x.is_finite(), "{x}");
    let start = out.len();
    let _ = write!(out, "{x:?}");
    if out[start..].ends_with(".0") {
        out.truncate(out.len() - 2);
    }
}

/// Where byte `at` of `text` (whose line starts are `starts`) is, as a
/// message shows it: line, column in characters, the word there and the
/// line's text.
pub fn locate(name: &Arc<str>, text: &str, starts: &[usize], at: usize) -> Location {
    let at = at.min(text.len());
    let line = starts.partition_point(|&s| s <= at).max(1);
    let start = starts.get(line - 1).copied().unwrap_or(0).min(at);
    let count = |s: &str| u32::try_from(s.chars().count()).unwrap_or(u32::MAX);
    let word = text[at..]
        .split(|c: char| c.is_ascii_whitespace() || c == '#')
        .next()
        .unwrap_or("");
    let line = u32::try_from(line).unwrap_or(u32::MAX);
    Location {
        file: name.clone(),
        line,
        col: count(&text[start..at]).saturating_add(1),
        len: count(word).max(1),
        text: line_text(text, starts, line),
    }
}

/// Positions in the converted text, taken back to the NFF file: every
/// position on a line is the place of the NFF word that line came from.
pub struct NffSourceMap<'a> {
    pub(super) name: Arc<str>,
    pub(super) nff: &'a str,
    pub(super) origins: &'a [usize],
    /// The NFF text's line starts, worked out for the first message.
    pub(super) starts: OnceLock<Vec<usize>>,
}

impl SourceMap for NffSourceMap<'_> {
    fn location(&self, pos: Pos) -> Location {
        let starts = self.starts.get_or_init(|| line_starts(self.nff));
        // Past the last line (the end of the text) is the last line's place.
        let i = (pos.line as usize).saturating_sub(1);
        let at = self
            .origins
            .get(i)
            .or(self.origins.last())
            .copied()
            .unwrap_or(0);
        locate(&self.name, self.nff, starts, at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn number(x: f64) -> String {
        let mut s = String::new();
        push_number(&mut s, x);
        s
    }

    #[test]
    fn numbers_are_short_and_exact() {
        assert_eq!(number(0.5), "0.5");
        assert_eq!(number(12.0), "12");
        assert_eq!(number(-3.0), "-3");
        assert_eq!(number(-0.0), "-0");
        assert_eq!(number(1e-7), "1e-7");
        assert_eq!(number(2.5e20), "2.5e20");
        assert_eq!(number(0.1 + 0.2), "0.30000000000000004");
        for x in [0.57735, 1.0 / 3.0, 6.02e23, -1.5e-300, f64::MAX] {
            assert_eq!(number(x).parse::<f64>().unwrap(), x);
        }
    }

    #[test]
    fn plain_decimals_are_passed_on_as_written() {
        for plain in [
            "0", "-0", "12", "-3.25", ".5", "5.", "1e5", "2.5E-3", "-1e+300", "007",
        ] {
            assert!(reads_the_same(plain), "{plain}");
        }
        for other in [
            "", "-", ".", "+1", "1e", "1e+", "e5", "1.2.3", "0x10", "1_0", "--1", "1e5.5",
        ] {
            assert!(!reads_the_same(other), "{other}");
        }
        let mut t = Text::default();
        t.givens(&[
            Num {
                value: 0.5,
                text: ".5",
            },
            Num {
                value: 1.0,
                text: "+1",
            },
            Num {
                value: 1e-7,
                text: "1e-7",
            },
        ]);
        assert_eq!(t.text, " .5 1 1e-7");
    }

    #[test]
    fn places_are_lines_and_character_columns() {
        let name: Arc<str> = "a.nff".into();
        let text = "s 1 2 3 4\n  é pp 3\n";
        let starts = line_starts(text);
        let l = locate(&name, text, &starts, 0);
        assert_eq!((l.line, l.col, l.len), (1, 1, 1));
        assert_eq!(l.text.as_deref(), Some("s 1 2 3 4"));
        let pp = text.find("pp").unwrap();
        let l = locate(&name, text, &starts, pp);
        assert_eq!((l.line, l.col, l.len), (2, 5, 2));
        // The end of the text is on the last line.
        let l = locate(&name, text, &starts, text.len());
        assert_eq!(l.line, 2);
        let empty = locate(&name, "", &[], 0);
        assert_eq!((empty.line, empty.col, empty.text), (1, 1, None));
    }

    #[test]
    fn the_source_map_takes_lines_back_to_their_origins() {
        let nff = "# c\ns 1 2 3 4\nl 0 0 9\n";
        let origins = [0, nff.find('s').unwrap(), nff.find('l').unwrap()];
        let map = NffSourceMap {
            name: "x.nff".into(),
            nff,
            origins: &origins,
            starts: OnceLock::new(),
        };
        let at = |line| {
            let l = map.location(Pos {
                line,
                col: 7,
                len: 3,
            });
            (l.line, l.col, l.len)
        };
        assert_eq!(at(2), (2, 1, 1));
        assert_eq!(at(3), (3, 1, 1));
        assert_eq!(at(9), (3, 1, 1), "past the end: the last line's place");
    }
}
