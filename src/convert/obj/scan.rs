//! Wavefront text (OBJ and MTL files) as statements: a keyword and its
//! whitespace-separated arguments on one line, which a backslash at its end
//! continues on the next. `#` at the start of a token begins a comment that
//! runs to the end of the line (so `usemtl red#2` keeps its name whole).
//!
//! The scanner works on bytes, not characters: meshes of millions of faces
//! are read in a single pass without decoding or copying, and only a
//! message's location decodes its line.

use std::sync::Arc;

use super::number::parse_number_text;
use crate::lang::diag::{Diagnostic, Location};

/// A token: where its bytes are and on which physical line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Token {
    pub start: usize,
    pub end: usize,
    /// 1-based physical line, and the byte offset where that line starts.
    pub line: u32,
    pub line_start: usize,
}

pub struct Scanner<'a> {
    file: Arc<str>,
    src: &'a [u8],
    i: usize,
    line: u32,
    line_start: usize,
    /// Whether a statement was begun (there is one to skip the rest of).
    begun: bool,
    /// The last token read, after which something may be missing.
    last: Token,
}

fn is_blank(c: u8) -> bool {
    matches!(c, b' ' | b'\t' | b'\r' | b'\x0b' | b'\x0c')
}

/// The bytes that may end a token: blanks, the end of the line, and a
/// backslash (which does when it continues the line). A table, since the
/// test runs on every byte of the file.
const ENDS_TOKEN: [bool; 256] = {
    let mut t = [false; 256];
    let mut i = 0;
    while i < 256 {
        let c = i as u8;
        t[i] = c == b'\n' || c == b'\\' || matches!(c, b' ' | b'\t' | b'\r' | b'\x0b' | b'\x0c');
        i += 1;
    }
    t
};

impl<'a> Scanner<'a> {
    /// `file` is the name messages give for `src`.
    pub fn new(file: Arc<str>, src: &'a [u8]) -> Scanner<'a> {
        Scanner {
            file,
            src,
            i: 0,
            line: 1,
            line_start: 0,
            begun: false,
            last: Token {
                start: 0,
                end: 0,
                line: 1,
                line_start: 0,
            },
        }
    }

    /// The length of a line continuation (backslash, optional CR, LF) at
    /// byte `j`, or 0.
    fn continuation(&self, j: usize) -> usize {
        match self.src.get(j..j + 3) {
            Some([b'\\', b'\n', ..]) => 2,
            Some([b'\\', b'\r', b'\n']) => 3,
            _ if self.src.get(j..) == Some(b"\\\n") => 2,
            _ => 0,
        }
    }

    /// Skips blanks and line continuations within the statement.
    fn skip_blanks(&mut self) {
        loop {
            while self.i < self.src.len() && is_blank(self.src[self.i]) {
                self.i += 1;
            }
            let n = self.continuation(self.i);
            if n == 0 {
                return;
            }
            self.i += n;
            self.line = self.line.saturating_add(1);
            self.line_start = self.i;
        }
    }

    /// The next token of the current statement, or `None` at its end (the
    /// end of the line, a comment or the end of the input).
    pub fn token(&mut self) -> Option<Token> {
        self.skip_blanks();
        let start = self.i;
        match self.src.get(start) {
            None | Some(b'\n') => return None,
            Some(b'#') => {
                // A comment: to the end of the line, which ends the statement.
                self.i =
                    memchr::memchr(b'\n', &self.src[start..]).map_or(self.src.len(), |n| start + n);
                return None;
            }
            Some(_) => {}
        }
        while let Some(&c) = self.src.get(self.i) {
            if ENDS_TOKEN[c as usize] && (c != b'\\' || self.continuation(self.i) > 0) {
                break;
            }
            self.i += 1;
        }
        self.last = Token {
            start,
            end: self.i,
            line: self.line,
            line_start: self.line_start,
        };
        Some(self.last)
    }

    /// The rest of the statement as one name, its tokens joined by single
    /// spaces (names with spaces in them: `usemtl Material 1`), with the
    /// first token for messages; `None` when nothing is left.
    pub fn rest(&mut self) -> Option<(Token, String)> {
        let first = self.token()?;
        let mut name = self.text(first);
        while let Some(t) = self.token() {
            name.push(' ');
            name.push_str(&String::from_utf8_lossy(self.bytes(t)));
        }
        Some((first, name))
    }

    /// Skips what is left of the statement.
    pub fn skip_statement(&mut self) {
        while self.token().is_some() {}
    }

    /// The keyword of the next statement, after skipping what is left of
    /// the current one, empty lines and comments; `None` at the end.
    pub fn next_statement(&mut self) -> Option<Token> {
        if self.begun {
            self.skip_statement();
        }
        self.begun = true;
        loop {
            self.skip_blanks();
            match self.src.get(self.i) {
                None => return None,
                Some(b'\n') => {
                    self.i += 1;
                    self.line = self.line.saturating_add(1);
                    self.line_start = self.i;
                }
                Some(_) => {
                    if let Some(t) = self.token() {
                        return Some(t);
                    }
                }
            }
        }
    }

    pub fn bytes(&self, t: Token) -> &'a [u8] {
        &self.src[t.start..t.end]
    }

    /// The token's text, with invalid UTF-8 replaced.
    pub fn text(&self, t: Token) -> String {
        String::from_utf8_lossy(self.bytes(t)).into_owned()
    }

    /// Where the token is, with its line for the caret display.
    pub fn location(&self, t: Token) -> Location {
        let line_end = self.src[t.line_start..]
            .iter()
            .position(|&c| c == b'\n')
            .map_or(self.src.len(), |n| t.line_start + n);
        let chars = |a: usize, b: usize| String::from_utf8_lossy(&self.src[a..b]).chars().count();
        let text = String::from_utf8_lossy(&self.src[t.line_start..line_end]);
        Location {
            file: self.file.clone(),
            line: t.line,
            col: chars(t.line_start, t.start.min(line_end)) as u32 + 1,
            len: chars(t.start.min(line_end), t.end.min(line_end)).max(1) as u32,
            text: Some(text.trim_end_matches('\r').into()),
        }
    }

    /// A location just past the last token read, for "expected ..." at the
    /// end of a statement.
    pub fn end_location(&self, last: Token) -> Location {
        let mut loc = self.location(last);
        loc.col += loc.len;
        loc.len = 1;
        loc
    }

    pub fn error(&self, t: Token, message: impl Into<String>) -> Diagnostic {
        Diagnostic::error(message, Some(self.location(t)))
    }

    /// An error after token `last`, where something is missing.
    pub fn error_after(&self, last: Token, message: impl Into<String>) -> Diagnostic {
        Diagnostic::error(message, Some(self.end_location(last)))
    }

    /// The next token as a finite number; `what` names it in messages
    /// ("the x coordinate").
    pub fn number(&mut self, what: &str) -> Result<f64, Diagnostic> {
        self.number_text(what, None)
    }

    /// `number`, appending the text to write it back to `text`.
    pub fn number_text(
        &mut self,
        what: &str,
        text: Option<&mut Vec<u8>>,
    ) -> Result<f64, Diagnostic> {
        match self.token() {
            None => Err(self.error_after(
                self.last,
                format!("expected a number ({what}), found the end of the line"),
            )),
            Some(t) => self.number_of_text(t, what, text),
        }
    }

    /// Token `t` as a finite number.
    pub fn number_of(&self, t: Token, what: &str) -> Result<f64, Diagnostic> {
        self.number_of_text(t, what, None)
    }

    /// `number_of`, appending the text to write it back to `text`.
    pub fn number_of_text(
        &self,
        t: Token,
        what: &str,
        text: Option<&mut Vec<u8>>,
    ) -> Result<f64, Diagnostic> {
        match parse_number_text(self.bytes(t), text) {
            Some(v) if v.is_finite() => Ok(v),
            Some(_) => Err(self.error(
                t,
                format!(
                    "`{}` ({what}) is out of range: numbers must be finite",
                    self.text(t)
                ),
            )),
            None => Err(self.error(
                t,
                format!("expected a number ({what}), found `{}`", self.text(t)),
            )),
        }
    }

    /// Fails when the statement goes on after what it takes.
    pub fn finish(&mut self, keyword: &str) -> Result<(), Diagnostic> {
        match self.token() {
            None => Ok(()),
            Some(t) => Err(self.error(
                t,
                format!("unexpected `{}` at the end of `{keyword}`", self.text(t)),
            )),
        }
    }
}

/// A vertex index of a face (`7`, `-2`): nonzero in the file's range, else
/// `None`. Leading `+` is accepted, as C's `atoi` does.
pub fn parse_index(s: &[u8]) -> Option<i64> {
    let (negative, digits) = match s.first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    if digits.is_empty() || digits.len() > 18 {
        return None;
    }
    let mut n: i64 = 0;
    for &c in digits {
        if !c.is_ascii_digit() {
            return None;
        }
        n = n * 10 + i64::from(c - b'0');
    }
    Some(if negative { -n } else { n })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tokens(src: &str) -> Vec<Vec<(String, u32)>> {
        let mut s = Scanner::new("t.obj".into(), src.as_bytes());
        let mut out = Vec::new();
        while let Some(k) = s.next_statement() {
            let mut st = vec![(s.text(k), k.line)];
            while let Some(t) = s.token() {
                st.push((s.text(t), t.line));
            }
            out.push(st);
        }
        out
    }

    #[test]
    fn statements_comments_and_continuations() {
        assert_eq!(tokens("v 1\nf")[0][0].0, "v", "the first statement");
        let st = tokens("# head\n\nv 1 2 3 # tail\r\nf 1 \\\n 2\t3\n  usemtl a#b\n\\\n\ng");
        let words: Vec<Vec<&str>> = st
            .iter()
            .map(|s| s.iter().map(|(w, _)| w.as_str()).collect())
            .collect();
        assert_eq!(
            words,
            [
                vec!["v", "1", "2", "3"],
                vec!["f", "1", "2", "3"],
                vec!["usemtl", "a#b"],
                vec!["g"]
            ]
        );
        // Tokens after a continuation are on the next physical line.
        assert_eq!(st[1][2].1, 5);
        assert_eq!(st[3][0].1, 9);
    }

    #[test]
    fn rest_of_a_statement_is_one_name() {
        let src = b"usemtl  Material 1  \nnext";
        let mut s = Scanner::new("t.obj".into(), src);
        let k = s.next_statement().unwrap();
        assert_eq!(s.bytes(k), b"usemtl");
        let (first, name) = s.rest().unwrap();
        assert_eq!(
            (s.bytes(first), name.as_str()),
            (&b"Material"[..], "Material 1")
        );
        let next = s.next_statement().unwrap();
        assert_eq!(s.text(next), "next");
    }

    #[test]
    fn locations_count_characters() {
        let src = "g é\nv 1 ×2 3\n".as_bytes();
        let mut s = Scanner::new("t.obj".into(), src);
        s.next_statement();
        s.skip_statement();
        let k = s.next_statement().unwrap();
        let _one = s.token().unwrap();
        let bad = s.token().unwrap();
        let loc = s.location(bad);
        assert_eq!((loc.line, loc.col, loc.len), (2, 5, 2));
        assert_eq!(loc.text.as_deref(), Some("v 1 ×2 3"));
        let e = s
            .number_of(bad, "the y coordinate")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("t.obj:2:5: error: expected a number (the y coordinate), found `×2`")
        );
        assert!(e.ends_with("|     ^^"), "{e}");
        assert_eq!(s.location(k).col, 1);
    }

    #[test]
    fn indices() {
        assert_eq!(parse_index(b"7"), Some(7));
        assert_eq!(parse_index(b"-2"), Some(-2));
        assert_eq!(parse_index(b"+3"), Some(3));
        for bad in ["", "-", "1.0", "a", "9999999999999999999"] {
            assert_eq!(parse_index(bad.as_bytes()), None, "{bad}");
        }
    }
}
