//! Tokens of the Rayshade 3.0 language, with the comments, preprocessor
//! lines and blank lines between them kept for the output.
//!
//! 3.0's lexical rules (its `input_lex.l`) differ from 4.0's: a number
//! carries its sign (`-5` is one token), and a name (its "string") starts
//! with a letter or `/` and goes on with letters, digits, `.`, `_`, `-` and
//! `/`, so file names need no special form. Keywords are names that match
//! a keyword exactly.

use std::sync::Arc;

use crate::lang::diag::{Diagnostic, Location};

/// A place in the 3.0 text: 1-based line and column (in characters), and
/// the width of the culprit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Pos {
    pub line: u32,
    pub col: u32,
    pub len: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// A number and its value.
    Num(f64),
    Word,
    Punct(char),
    Eof,
}

#[derive(Clone, Debug)]
pub struct Token {
    pub kind: Kind,
    /// The token as written.
    pub text: String,
    pub pos: Pos,
    /// What came before it since the previous token.
    pub leading: Vec<Trivia>,
}

/// What lies between tokens and is kept in the output.
#[derive(Clone, Debug, PartialEq)]
pub enum Trivia {
    /// `/* ... */` as written; `own_line` when only blanks precede it on
    /// its line.
    Comment { text: String, own_line: bool },
    /// A preprocessor line (with its continuation lines), as written.
    Directive { text: String, pos: Pos },
    /// One or more empty lines.
    Blank,
}

/// The text being read and where its lines start, for messages.
pub struct Source {
    pub name: Arc<str>,
    text: Arc<str>,
    line_starts: Vec<usize>,
}

impl Source {
    pub fn new(name: &str, text: &str) -> Source {
        let mut line_starts = vec![0];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Source {
            name: name.into(),
            text: text.into(),
            line_starts,
        }
    }

    pub fn location(&self, pos: Pos) -> Location {
        let line = pos.line as usize;
        let text = line
            .checked_sub(1)
            .and_then(|l| self.line_starts.get(l))
            .map(|&start| {
                let rest = &self.text[start..];
                let end = rest.find('\n').unwrap_or(rest.len());
                Arc::from(rest[..end].trim_end_matches('\r'))
            });
        Location {
            file: self.name.clone(),
            line: pos.line,
            col: pos.col,
            len: pos.len.max(1),
            text,
        }
    }

    pub fn error(&self, message: impl Into<String>, pos: Pos) -> Diagnostic {
        Diagnostic::error(message, Some(self.location(pos)))
    }

    pub fn warning(&self, message: impl Into<String>, pos: Pos) -> Diagnostic {
        Diagnostic::warning(message, Some(self.location(pos)))
    }
}

fn is_word_start(c: u8) -> bool {
    c.is_ascii_alphabetic() || c == b'/'
}

fn is_word_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, b'.' | b'_' | b'-' | b'/')
}

struct Lexer<'a> {
    src: &'a [u8],
    text: &'a str,
    i: usize,
    line: u32,
    line_start: usize,
}

impl Lexer<'_> {
    fn peek(&self, k: usize) -> u8 {
        self.src.get(self.i + k).copied().unwrap_or(0)
    }

    fn pos_from(&self, start: usize, line: u32, line_start: usize) -> Pos {
        let chars = |a: usize, b: usize| self.text[a..b].chars().count() as u32;
        Pos {
            line,
            col: chars(line_start, start) + 1,
            len: chars(start, self.i.max(start)),
        }
    }

    fn newline(&mut self) {
        self.line += 1;
        self.line_start = self.i;
    }

    /// Whether only blanks precede `at` on its line.
    fn first_on_line(&self, at: usize) -> bool {
        self.src[self.line_start..at]
            .iter()
            .all(|c| matches!(c, b' ' | b'\t' | b'\r' | 0x0b | 0x0c))
    }

    /// The trivia up to the next token.
    fn trivia(&mut self, source: &Source) -> Result<Vec<Trivia>, Diagnostic> {
        let mut out = Vec::new();
        let mut newlines = 0;
        loop {
            match self.peek(0) {
                b'\n' => {
                    self.i += 1;
                    self.newline();
                    newlines += 1;
                    if newlines == 2 && out.last() != Some(&Trivia::Blank) {
                        out.push(Trivia::Blank);
                    }
                }
                b' ' | b'\t' | b'\r' | 0x0b | 0x0c => self.i += 1,
                b'/' if self.peek(1) == b'*' => {
                    let (start, line, ls) = (self.i, self.line, self.line_start);
                    let own_line = self.first_on_line(start);
                    self.i += 2;
                    loop {
                        if self.i >= self.src.len() {
                            self.i = start + 2;
                            return Err(source
                                .error("unterminated comment", self.pos_from(start, line, ls)));
                        }
                        if self.src[self.i] == b'*' && self.peek(1) == b'/' {
                            self.i += 2;
                            break;
                        }
                        self.i += 1;
                        if self.src[self.i - 1] == b'\n' {
                            self.newline();
                        }
                    }
                    out.push(Trivia::Comment {
                        text: self.text[start..self.i].to_string(),
                        own_line,
                    });
                    newlines = 0;
                }
                b'#' if self.first_on_line(self.i) => {
                    let (start, line, ls) = (self.i, self.line, self.line_start);
                    // To the end of the line, with `\` continuations.
                    while self.i < self.src.len() {
                        match self.src[self.i] {
                            b'\\' if self.peek(1) == b'\n' => {
                                self.i += 2;
                                self.newline();
                            }
                            b'\\' if self.peek(1) == b'\r' && self.peek(2) == b'\n' => {
                                self.i += 3;
                                self.newline();
                            }
                            b'\n' => break,
                            _ => self.i += 1,
                        }
                    }
                    let mut pos = self.pos_from(start, line, ls);
                    pos.len = 1;
                    out.push(Trivia::Directive {
                        text: self.text[start..self.i].trim_end().to_string(),
                        pos,
                    });
                    newlines = 0;
                }
                _ => return Ok(out),
            }
        }
    }

    fn number_end(&self) -> Option<usize> {
        // [+-]?digits[.digits*][exp] | [+-]?.digits[exp]
        let s = &self.src[self.i..];
        let mut j = 0;
        if matches!(s.first(), Some(b'+' | b'-')) {
            j += 1;
        }
        let int_start = j;
        while s.get(j).is_some_and(u8::is_ascii_digit) {
            j += 1;
        }
        let int_digits = j - int_start;
        let mut frac_digits = 0;
        if s.get(j) == Some(&b'.') {
            let mut k = j + 1;
            while s.get(k).is_some_and(u8::is_ascii_digit) {
                k += 1;
            }
            frac_digits = k - j - 1;
            if int_digits > 0 || frac_digits > 0 {
                j = k;
            }
        }
        if int_digits == 0 && frac_digits == 0 {
            return None;
        }
        if matches!(s.get(j), Some(b'e' | b'E')) {
            let mut k = j + 1;
            if matches!(s.get(k), Some(b'+' | b'-')) {
                k += 1;
            }
            if s.get(k).is_some_and(u8::is_ascii_digit) {
                while s.get(k).is_some_and(u8::is_ascii_digit) {
                    k += 1;
                }
                j = k;
            }
        }
        Some(self.i + j)
    }

    fn token(&mut self, source: &Source) -> Result<Token, Diagnostic> {
        let leading = self.trivia(source)?;
        let (start, line, ls) = (self.i, self.line, self.line_start);
        if self.i >= self.src.len() {
            return Ok(Token {
                kind: Kind::Eof,
                text: String::new(),
                pos: self.pos_from(start, line, ls),
                leading,
            });
        }
        let c = self.peek(0);
        let kind = if let Some(end) = self.number_end() {
            self.i = end;
            let text = &self.text[start..end];
            Kind::Num(text.parse::<f64>().unwrap_or(0.0))
        } else if is_word_start(c) {
            while self.peek(0) != 0 && is_word_char(self.peek(0)) {
                self.i += 1;
            }
            Kind::Word
        } else if c.is_ascii() {
            self.i += 1;
            Kind::Punct(c as char)
        } else {
            let ch = self.text[start..].chars().next().unwrap_or('\u{fffd}');
            self.i += ch.len_utf8();
            return Err(source.error(
                format!("unexpected character `{ch}`"),
                self.pos_from(start, line, ls),
            ));
        };
        Ok(Token {
            kind,
            text: self.text[start..self.i].to_string(),
            pos: self.pos_from(start, line, ls),
            leading,
        })
    }
}

/// The tokens of `text`, ending with `Eof` (which holds the trivia after
/// the last token).
pub fn tokenize(source: &Source, text: &str) -> Result<Vec<Token>, Diagnostic> {
    let mut lexer = Lexer {
        src: text.as_bytes(),
        text,
        i: 0,
        line: 1,
        line_start: 0,
    };
    let mut out = Vec::new();
    loop {
        let t = lexer.token(source)?;
        let end = t.kind == Kind::Eof;
        out.push(t);
        if end {
            return Ok(out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lex(s: &str) -> Vec<Token> {
        tokenize(&Source::new("t.ray", s), s).unwrap()
    }

    #[test]
    fn numbers_carry_their_sign_and_names_take_slashes() {
        let t = lex("sphere red-1 -5 +.5 1.e3 /usr/maps/planet.map 2.");
        let kinds: Vec<_> = t
            .iter()
            .map(|t| (t.kind.clone(), t.text.as_str()))
            .collect();
        assert_eq!(
            kinds,
            vec![
                (Kind::Word, "sphere"),
                (Kind::Word, "red-1"),
                (Kind::Num(-5.0), "-5"),
                (Kind::Num(0.5), "+.5"),
                (Kind::Num(1000.0), "1.e3"),
                (Kind::Word, "/usr/maps/planet.map"),
                (Kind::Num(2.0), "2."),
                (Kind::Eof, ""),
            ]
        );
        // A lone sign or point is punctuation (a 3.0 syntax error).
        assert_eq!(lex("- 5")[0].kind, Kind::Punct('-'));
        assert_eq!(lex(". 5")[0].kind, Kind::Punct('.'));
    }

    #[test]
    fn comments_directives_and_blank_lines_are_kept() {
        let t = lex("#define R 1\n/* a */ sphere /* b */ s\n\n\n#ifdef X\n  box\n");
        assert_eq!(
            t[0].leading,
            vec![
                Trivia::Directive {
                    text: "#define R 1".into(),
                    pos: Pos {
                        line: 1,
                        col: 1,
                        len: 1
                    }
                },
                Trivia::Comment {
                    text: "/* a */".into(),
                    own_line: true
                },
            ]
        );
        assert_eq!(
            t[1].leading,
            vec![Trivia::Comment {
                text: "/* b */".into(),
                own_line: false
            }]
        );
        assert_eq!(t[2].leading[0], Trivia::Blank);
        assert!(matches!(&t[2].leading[1], Trivia::Directive { text, .. } if text == "#ifdef X"));
        assert_eq!(t[2].pos.line, 6);
        assert_eq!(t[2].pos.col, 3);
    }

    #[test]
    fn continued_directives_are_one_line() {
        let t = lex("#define V 1 \\\n 2 3\nsphere");
        assert!(
            matches!(&t[0].leading[0], Trivia::Directive { text, .. } if text == "#define V 1 \\\n 2 3")
        );
        assert_eq!(t[0].pos.line, 3);
    }

    #[test]
    fn an_unterminated_comment_points_at_its_start() {
        let s = "sphere\n  /* open";
        let e = tokenize(&Source::new("t.ray", s), s).unwrap_err();
        let loc = e.loc.unwrap();
        assert_eq!((loc.line, loc.col), (2, 3));
        assert_eq!(e.message, "unterminated comment");
    }
}
