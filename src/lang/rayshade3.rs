//! Recognising scenes written for Rayshade 3.0, whose language 4.0 changed.
//!
//! A 3.0 scene fails to parse at its first construct that 4.0 dropped, and
//! the message ("expected a keyword, found the number `0.15`") does not say
//! why. When the text around a parse error shows one of the constructs
//! below, the error gets a note naming the converter. Each is invalid in
//! 4.0 and natural in 3.0, so that an ordinary 4.0 mistake gets no note:
//!
//! - a positional surface, `surface NAME` and at least 13 numbers (three
//!   colours, the specular power, reflectance, transparency and index): in
//!   4.0 every number of a surface follows a component keyword, and a
//!   forgotten `diffuse` leaves three numbers, not thirteen;
//! - an object definition, `define NAME` followed by a keyword (4.0's
//!   `define` names a value and needs a number or a parenthesis);
//! - at the start of a line, one of the words 3.0 had and 4.0 has not:
//!   `defend`, `adaptive`, `jittered`, `endfile`, `superq`.

use super::diag::Location;
use super::keywords::Keyword;
use super::lexer::{Lexer, Pos, SourceMap, Tok};

/// The note added to the error.
pub const NOTE: &str = "this looks like Rayshade 3.0 syntax; convert it to 4.0 with `rsconvert`, or render it with `--input rs3`";

/// Lines read before the error: the start of the statement that failed.
const BEFORE: usize = 5;
/// Lines read from the error on: enough for a surface written one value
/// to a line.
const AFTER: usize = 40;

/// The fewest numbers of a 3.0 surface.
const SURFACE_NUMBERS: usize = 13;

const GONE_WORDS: [&str; 5] = ["defend", "adaptive", "jittered", "endfile", "superq"];

/// Positions inside the window are never shown, so any place will do.
struct Nowhere;

impl SourceMap for Nowhere {
    fn location(&self, _: Pos) -> Location {
        Location {
            file: "".into(),
            line: 0,
            col: 0,
            len: 0,
            text: None,
        }
    }
}

/// Whether the lines of `text` around `line` (where parsing stopped) show
/// Rayshade 3.0 syntax. Only a window is read, so the cost does not grow
/// with the scene.
pub fn near(text: &str, line: u32) -> bool {
    let first = (line as usize).saturating_sub(BEFORE + 1);
    let start = match first {
        0 => 0,
        n => match text.match_indices('\n').nth(n - 1) {
            Some((i, _)) => i + 1,
            None => return false,
        },
    };
    let rest = &text[start..];
    let end = rest
        .match_indices('\n')
        .nth(BEFORE + AFTER)
        .map_or(rest.len(), |(i, _)| i);
    shows_rayshade3(&rest[..end])
}

/// Whether `window`, a run of whole lines, holds one of the 3.0 constructs.
fn shows_rayshade3(window: &str) -> bool {
    let mut lexer = Lexer::new(window, &Nowhere);
    // Tokens, each with whether it starts its line. A lexical error ends
    // the window: the error's own message is the better guide there.
    let mut toks = Vec::new();
    let mut line = 0;
    while let Ok(t) = lexer.next_token() {
        if t.tok == Tok::Eof {
            break;
        }
        toks.push((t.pos.line != line, t.tok));
        line = t.pos.line;
    }
    (0..toks.len()).any(|i| {
        let (first_on_line, tok) = &toks[i];
        let rest = &toks[i + 1..];
        match tok {
            Tok::Kw(Keyword::Surface) => {
                matches!(rest.first(), Some((_, Tok::Name(_))))
                    && numbers(&rest[1..]) >= SURFACE_NUMBERS
            }
            Tok::Kw(Keyword::Define) => matches!(rest, [(_, Tok::Name(_)), (_, Tok::Kw(_)), ..]),
            Tok::Name(word) => *first_on_line && GONE_WORDS.contains(word),
            _ => false,
        }
    })
}

/// How many numbers, each perhaps signed, `toks` starts with.
fn numbers(toks: &[(bool, Tok)]) -> usize {
    let mut n = 0;
    let mut i = 0;
    loop {
        if matches!(toks.get(i), Some((_, Tok::Punct('-' | '+')))) {
            i += 1;
        }
        match toks.get(i) {
            Some((_, Tok::Num(_))) => {
                n += 1;
                i += 1;
            }
            _ => return n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positional_surfaces_are_3_0() {
        // Written one value group to a line, as 3.0 scenes often were.
        let s = "surface shiny\n  .1 .1 .1\n  .7 .2 .2\n  .8 .8 .8\n  20 .3 0 1\nsphere shiny 1 0 0 0\n";
        assert!(shows_rayshade3(s));
        assert!(shows_rayshade3(
            "surface dull 0 0 0 -.5 .5 .5 0 0 0 0 0 0 1.0\n"
        ));
    }

    #[test]
    fn definitions_and_gone_words_are_3_0() {
        assert!(shows_rayshade3("define ball\n sphere s 1 0 0 0\ndefend\n"));
        assert!(shows_rayshade3("eyep 0 -8 2\nadaptive 2\n"));
        assert!(shows_rayshade3("jittered\n"));
    }

    #[test]
    fn ordinary_4_0_mistakes_are_not() {
        // A forgotten component keyword.
        assert!(!shows_rayshade3("surface red 1 0 0\nsphere red 1 0 0 0\n"));
        // A value definition with a typo, and names that happen to be 3.0
        // words inside a statement.
        assert!(!shows_rayshade3("define r (1 + )\n"));
        assert!(!shows_rayshade3(
            "surface jittered diffuse 1 0 0\nsphere adaptive 1 0 0 0\n"
        ));
        assert!(!shows_rayshade3("eyep 0 0\nsphere 1 0 0 0\n"));
    }

    #[test]
    fn only_the_lines_around_the_error_are_read() {
        let mut text = String::from("surface old 0 0 0 .5 .5 .5 0 0 0 0 0 0 1\n");
        text.push_str(&"sphere 1 0 0 0\n".repeat(100));
        assert!(near(&text, 1));
        assert!(near(&text, 6));
        assert!(!near(&text, 60));
        assert!(!near(&text, 10_000), "past the end");
    }
}
