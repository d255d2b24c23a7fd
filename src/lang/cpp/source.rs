//! Turning a file's text into logical lines of tokens.
//!
//! Two steps, mirroring C's translation phases 1–3: first comments are
//! blanked out (each character becomes a space, newlines are kept) so the
//! physical line structure and the columns of everything else stay as they
//! were; then physical lines are joined into logical lines where a backslash
//! splice or a newline inside a comment says they belong together, and each
//! logical line is cut into preprocessing tokens.

use std::borrow::Cow;
use std::sync::Arc;

/// Why physical line `i` does not end the logical line.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Join {
    None,
    /// Backslash-newline: the backslash and newline vanish.
    Splice,
    /// The newline is inside a comment, which is whitespace.
    Comment,
}

/// A file with its comments blanked: the file's own text, and apart
/// the lines that blanking changed (those that hold a comment), so that
/// a large file costs no second copy of itself.
pub(super) struct Cleaned<'a> {
    raw: &'a str,
    /// Byte offset of each physical line's start in `raw`.
    starts: Vec<usize>,
    /// The lines that differ from `raw`'s, in order: line (0-based) and
    /// the range of its blanked text in `patch_text`.
    patches: Vec<(u32, usize, usize)>,
    patch_text: String,
    pub joins: Vec<Join>,
}

/// An unterminated block comment: 0-based line and 1-based char column.
pub(super) struct OpenComment {
    pub line: u32,
    pub col: u32,
}

impl Cleaned<'_> {
    pub fn lines(&self) -> usize {
        self.starts.len()
    }

    /// Physical line `i` (0-based) without its newline.
    pub fn line(&self, i: usize) -> &str {
        // Lines past the last comment (most, in a large file) need no
        // search.
        if self.patches.last().is_some_and(|p| i <= p.0 as usize)
            && let Ok(k) = self.patches.binary_search_by_key(&i, |p| p.0 as usize)
        {
            let (_, start, end) = self.patches[k];
            return &self.patch_text[start..end];
        }
        let start = self.starts[i];
        let end = self.starts.get(i + 1).copied().unwrap_or(self.raw.len());
        raw_line(&self.raw[start..end])
    }
}

/// A line of a file with its line ending, as blanking writes it when it
/// holds no comment: without the ending (`\n` or `\r\n`).
fn raw_line(s: &str) -> &str {
    s.strip_suffix("\r\n")
        .or_else(|| s.strip_suffix('\n'))
        .unwrap_or(s)
}

/// Byte offsets of line starts; a final line without newline counts, an
/// empty remainder after the last newline does not.
pub(crate) fn line_starts(text: &str) -> Vec<usize> {
    let mut starts = Vec::new();
    if !text.is_empty() {
        starts.push(0);
    }
    starts.extend(
        memchr::memchr_iter(b'\n', text.as_bytes())
            .map(|i| i + 1)
            .filter(|&s| s < text.len()),
    );
    starts
}

/// Line `phys` (1-based) of `text`, whose line starts are `starts`, without
/// its line ending: the text a message shows under its location.
pub(crate) fn line_text(text: &str, starts: &[usize], phys: u32) -> Option<Arc<str>> {
    let i = (phys as usize).checked_sub(1)?;
    let start = *starts.get(i)?;
    let end = starts.get(i + 1).copied().unwrap_or(text.len());
    Some(text.get(start..end)?.trim_end_matches(['\n', '\r']).into())
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum State {
    Code,
    Literal(u8),
    Block,
    LineComment,
}

impl State {
    /// Which of `STOPS` ends a plain run in this state.
    fn stops(self) -> usize {
        match self {
            State::Code | State::Literal(_) => 0,
            State::Block => 1,
            State::LineComment => 2,
        }
    }
}

/// The bytes at which `clean` must look at each character, by state: in
/// code and literals, line ends, comment starts, quotes and backslashes;
/// in a block comment, line ends and the `*` of its end; in a line
/// comment, line ends and the backslash of a splice.
static STOPS: [[bool; 256]; 3] = {
    let mut t = [[false; 256]; 3];
    let mut k = 0;
    while k < 3 {
        t[k][b'\n' as usize] = true;
        t[k][b'\r' as usize] = true;
        k += 1;
    }
    t[0][b'/' as usize] = true;
    t[0][b'"' as usize] = true;
    t[0][b'\'' as usize] = true;
    t[0][b'\\' as usize] = true;
    t[1][b'*' as usize] = true;
    t[2][b'\\' as usize] = true;
    t
};

/// Where the run of bytes from `i` that `stops` does not stop ends.
fn run_end(b: &[u8], mut i: usize, stops: &[bool; 256]) -> usize {
    if std::ptr::eq(stops, &STOPS[0]) {
        i = code_run_end_by_blocks(b, i);
    }
    while i < b.len() && !stops[b[i] as usize] {
        i += 1;
    }
    i
}

/// In code, past the whole sixteen-byte blocks from `i` that hold none of
/// the bytes that stop a run there (`STOPS[0]`): where `run_end` goes on
/// byte by byte (fewer than sixteen bytes are left for it only at the
/// text's end). Most of a file is such runs.
fn code_run_end_by_blocks(b: &[u8], mut i: usize) -> usize {
    while let Some(block) = b[i..].first_chunk() {
        let stops = super::blocks::code_stops(block);
        if stops != 0 {
            return i + stops.trailing_zeros() as usize;
        }
        i += super::blocks::BLOCK;
    }
    i
}

/// Length of the line ending at byte `i` (`\n` or `\r\n`), if there is one.
fn newline_at(b: &[u8], i: usize) -> Option<usize> {
    match b.get(i) {
        Some(b'\n') => Some(1),
        Some(b'\r') if b.get(i + 1) == Some(&b'\n') => Some(2),
        _ => None,
    }
}

/// The blanked text of a line that a comment changes.
#[derive(Default)]
struct BlankedLine {
    text: String,
    /// `text` holds the line (up to where `clean` is): false while the
    /// line is as written.
    changed: bool,
}

impl BlankedLine {
    /// Bytes copied as they are written.
    fn copy(&mut self, s: &str) {
        if self.changed {
            self.text.push_str(s);
        }
    }

    /// The line from here on differs from what is written: `written` is
    /// it up to here.
    fn change(&mut self, written: &str) -> &mut String {
        if !self.changed {
            self.text.push_str(written);
            self.changed = true;
        }
        &mut self.text
    }
}

/// Blank out comments. `\r\n` becomes `\n`. Errors with the place where an
/// unterminated block comment began.
pub(super) fn clean(raw: &str) -> Result<Cleaned<'_>, OpenComment> {
    let b = raw.as_bytes();
    // The line at hand is its text as written until a comment changes
    // it; only then is it written out, from the line's start.
    let mut out = BlankedLine::default();
    let mut line_start = 0;
    let mut patches = Vec::new();
    let mut patch_text = String::new();
    let mut end_line = |out: &mut BlankedLine, line: u32| {
        if out.changed {
            patches.push((line, patch_text.len(), patch_text.len() + out.text.len()));
            patch_text.push_str(&out.text);
            out.text.clear();
            out.changed = false;
        }
    };
    let mut joins = Vec::new();
    let mut join = Join::None;
    // Where lines start, as `line_starts` finds them: every `\n` is a
    // line end met here.
    let mut starts = Vec::new();
    if !raw.is_empty() {
        starts.push(0);
    }
    let mut state = State::Code;
    let mut line = 0u32;
    // Where the last block comment opened: its line, and the line's
    // start and its own in bytes (the column is counted only if it is
    // never closed).
    let mut open = (0u32, 0usize, 0usize);
    let mut i = 0;
    while i < b.len() {
        // A run of bytes that need nothing but copying (or blanking), in
        // one step: most of a file is such runs.
        let end = run_end(b, i, &STOPS[state.stops()]);
        if end > i {
            let run = &raw[i..end];
            match state {
                State::Code | State::Literal(_) => out.copy(run),
                State::Block | State::LineComment => {
                    let chars = if run.is_ascii() {
                        run.len()
                    } else {
                        run.chars().count()
                    };
                    out.change(&raw[line_start..i])
                        .extend(std::iter::repeat_n(' ', chars));
                }
            }
            i = end;
            continue;
        }
        if let Some(n) = newline_at(b, i) {
            end_line(&mut out, line);
            i += n;
            if i < b.len() {
                starts.push(i);
            }
            line_start = i;
            match state {
                State::Block => join = Join::Comment,
                // A spliced `//` comment runs on; otherwise it ends here.
                State::LineComment if join == Join::Comment => {}
                _ if join == Join::Splice => {}
                // An unterminated literal ends with its line; the lexer
                // reports it.
                _ => state = State::Code,
            }
            joins.push(join);
            join = Join::None;
            line += 1;
            continue;
        }
        let c = b[i];
        let spliced = c == b'\\' && newline_at(b, i + 1).is_some();
        match state {
            State::Code if c == b'/' && b.get(i + 1) == Some(&b'*') => {
                open = (line, line_start, i);
                out.change(&raw[line_start..i]).push_str("  ");
                state = State::Block;
                i += 2;
                continue;
            }
            State::Code if c == b'/' && b.get(i + 1) == Some(&b'/') => {
                out.change(&raw[line_start..i]).push_str("  ");
                state = State::LineComment;
                i += 2;
                continue;
            }
            State::Code | State::Literal(_) => {
                if spliced {
                    join = Join::Splice;
                } else if state == State::Code && (c == b'"' || c == b'\'') {
                    state = State::Literal(c);
                } else if state == State::Literal(c) {
                    state = State::Code;
                } else if c == b'\\' && matches!(state, State::Literal(_)) {
                    // An escaped character never ends the literal.
                    if b.get(i + 1).is_some_and(|&n| n.is_ascii() && n != b'\r') {
                        out.copy(&raw[i..i + 2]);
                        i += 2;
                        continue;
                    }
                }
                let ch = raw[i..].chars().next().unwrap_or(' ');
                out.copy(&raw[i..i + ch.len_utf8()]);
                i += ch.len_utf8();
                continue;
            }
            State::Block if c == b'*' && b.get(i + 1) == Some(&b'/') => {
                out.change(&raw[line_start..i]).push_str("  ");
                state = State::Code;
                i += 2;
                continue;
            }
            State::Block | State::LineComment => {
                if spliced && state == State::LineComment {
                    join = Join::Comment;
                }
                out.change(&raw[line_start..i]).push(' ');
                let ch = raw[i..].chars().next().unwrap_or(' ');
                i += ch.len_utf8();
            }
        }
    }
    if state == State::Block {
        let (line, start, at) = open;
        let col = raw[start..at].chars().count() as u32 + 1;
        return Err(OpenComment { line, col });
    }
    end_line(&mut out, line);
    joins.push(join);
    debug_assert_eq!(starts, line_starts(raw));
    joins.resize(starts.len(), Join::None);
    Ok(Cleaned {
        raw,
        starts,
        patches,
        patch_text,
        joins,
    })
}

/// One logical line: physical lines `first..=last` (0-based) joined.
pub(super) struct Logical<'a> {
    pub first: u32,
    pub last: u32,
    pub text: Cow<'a, str>,
    /// For joined lines: (offset in `text`, physical line, offset in that
    /// line) at the start of each piece.
    segs: Vec<(usize, u32, usize)>,
}

impl Logical<'_> {
    /// Physical line and byte offset in it of byte `at` of `text`.
    pub fn place(&self, at: usize) -> (u32, usize) {
        let i = self.segs.partition_point(|s| s.0 <= at);
        match i.checked_sub(1).map(|i| self.segs[i]) {
            Some((start, line, off)) => (line, off + at - start),
            None => (self.first, at),
        }
    }
}

/// The logical line that starts at physical line `i` of `c` (made as
/// the lines are read, not kept for the whole file: a list of them cost
/// 56 bytes a line).
pub(super) fn logical_at<'c>(c: &'c Cleaned<'_>, i: usize) -> Logical<'c> {
    let n = c.lines();
    if c.joins[i] == Join::None || i + 1 == n {
        let mut text = c.line(i);
        if c.joins[i] == Join::Splice {
            text = &text[..text.len() - 1];
        }
        return Logical {
            first: i as u32,
            last: i as u32,
            text: Cow::Borrowed(text),
            segs: Vec::new(),
        };
    }
    let first = i;
    let mut i = i;
    let mut text = String::new();
    let mut segs = Vec::new();
    loop {
        let mut piece = c.line(i);
        if c.joins[i] == Join::Splice {
            piece = &piece[..piece.len() - 1];
        }
        segs.push((text.len(), i as u32, 0));
        text.push_str(piece);
        if c.joins[i] == Join::None || i + 1 == n {
            break;
        }
        i += 1;
    }
    Logical {
        first: first as u32,
        last: i as u32,
        text: Cow::Owned(text),
        segs,
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Kind {
    Ident,
    Number,
    Str,
    Char,
    Punct,
    Other,
    /// Internal to macro substitution: an empty argument next to `##`.
    Placemarker,
    /// Internal to macro substitution: the `##` operator.
    Paste,
}

/// A token as a byte range of a logical line.
#[derive(Clone, Copy, Debug)]
pub(super) struct Span {
    pub kind: Kind,
    pub start: usize,
    pub end: usize,
    /// Whitespace comes before it.
    pub space: bool,
    /// A string or character literal without its closing quote.
    pub open: bool,
}

/// The length of the punctuator at the start of `b` (the longest one
/// written there: `...`, `<<=`, `->`, `##`, `-`...), 0 if `b` starts
/// with none. Decided by the first byte and the next two, so that the
/// `-` before each negative number costs a `match`, not a search.
fn punct_len(b: &[u8]) -> usize {
    let at = |k: usize| b.get(k).copied().unwrap_or(0);
    let (c, n) = (at(0), at(1));
    match c {
        b'.' => {
            if n == b'.' && at(2) == b'.' {
                3
            } else {
                1
            }
        }
        b'<' | b'>' if n == c => {
            if at(2) == b'=' {
                3
            } else {
                2
            }
        }
        b'<' | b'>' | b'=' | b'!' | b'*' | b'/' | b'%' | b'^' if n == b'=' => 2,
        b'-' if matches!(n, b'>' | b'-' | b'=') => 2,
        b'+' | b'&' | b'|' if n == c || n == b'=' => 2,
        b'#' if n == b'#' => 2,
        b'[' | b']' | b'(' | b')' | b'{' | b'}' | b'&' | b'*' | b'+' | b'-' | b'~' | b'!'
        | b'/' | b'%' | b'<' | b'>' | b'^' | b'|' | b'?' | b':' | b';' | b'=' | b',' | b'#' => 1,
        _ => 0,
    }
}

pub(super) fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\x0b' | b'\x0c' | b'\r')
}

fn is_ident_start(b: u8) -> bool {
    b.is_ascii_alphabetic() || b == b'_' || b == b'$'
}

/// `CLASS` bit of the bytes that go on a name: letters, digits, `_`, `$`.
const IDENT_CHAR: u8 = 1;
/// `CLASS` bit of the bytes that go on a number whatever comes before
/// them: letters, digits, `_`, `.` (a sign goes on only after an
/// exponent's letter).
const NUMBER_CHAR: u8 = 2;

/// The classes of each byte, looked up: the loops that find where a
/// name or a number ends ask them of every byte of every token.
static CLASS: [u8; 256] = {
    let mut t = [0; 256];
    let mut b = 0;
    while b < 256 {
        let c = b as u8;
        if c.is_ascii_alphanumeric() || c == b'_' {
            t[b] = IDENT_CHAR | NUMBER_CHAR;
        } else if c == b'$' {
            t[b] = IDENT_CHAR;
        } else if c == b'.' {
            t[b] = NUMBER_CHAR;
        }
        b += 1;
    }
    t
};

fn is_ident_char(b: u8) -> bool {
    CLASS[b as usize] & IDENT_CHAR != 0
}

/// The end of the number that starts at byte `i` of `b` (a digit, or a
/// `.` before one): as far as its bytes (`NUMBER_CHAR`) and the signs
/// of its exponents go.
fn number_end(b: &[u8], i: usize) -> usize {
    let mut j = i + 1;
    while let Some(&d) = b.get(j) {
        let goes_on = CLASS[d as usize] & NUMBER_CHAR != 0
            || (matches!(d, b'+' | b'-') && matches!(b[j - 1], b'e' | b'E' | b'p' | b'P'));
        if !goes_on {
            break;
        }
        j += 1;
    }
    j
}

/// End of a literal whose opening quote is at `i`; the flag says it was
/// closed.
fn literal_end(b: &[u8], i: usize) -> (usize, bool) {
    let q = b[i];
    let mut j = i + 1;
    while j < b.len() {
        if b[j] == b'\\' {
            j += 2;
        } else if b[j] == q {
            return (j + 1, true);
        } else {
            j += 1;
        }
    }
    (b.len(), false)
}

/// The token starting at byte `i` of `s` (not whitespace): kind, end, open.
pub(super) fn token_at(s: &str, i: usize) -> (Kind, usize, bool) {
    let b = s.as_bytes();
    let c = b[i];
    if c.is_ascii_digit() || (c == b'.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
        return (Kind::Number, number_end(b, i), false);
    }
    if is_ident_start(c) {
        let mut j = i + 1;
        while j < b.len() && is_ident_char(b[j]) {
            j += 1;
        }
        // Encoding prefixes glue onto a following literal: L'x', u8"s".
        if matches!(&s[i..j], "L" | "u" | "U" | "u8") && matches!(b.get(j), Some(b'"' | b'\'')) {
            let kind = if b[j] == b'"' { Kind::Str } else { Kind::Char };
            let (end, closed) = literal_end(b, j);
            return (kind, end, !closed);
        }
        return (Kind::Ident, j, false);
    }
    if c == b'"' || c == b'\'' {
        let kind = if c == b'"' { Kind::Str } else { Kind::Char };
        let (end, closed) = literal_end(b, i);
        return (kind, end.min(b.len()), !closed);
    }
    let n = punct_len(&b[i..]);
    if n > 0 {
        return (Kind::Punct, i + n, false);
    }
    let len = s[i..].chars().next().map_or(1, char::len_utf8);
    (Kind::Other, i + len, false)
}

/// Cut a logical line into tokens.
pub(super) fn lex(s: &str) -> Vec<Span> {
    let mut out = Vec::new();
    lex_into(s, &mut out);
    out
}

/// `lex` into `out` (emptied first): the line loop reuses one buffer
/// rather than allocating one per line.
pub(super) fn lex_into(s: &str, out: &mut Vec<Span>) {
    out.clear();
    lex_until(s, 0, out, usize::MAX);
}

/// Whether byte `b` can stand in a run of text that holds no name and
/// no literal whatever is around it: digits, spaces and the ASCII
/// punctuation that starts neither a name nor a literal nor a splice.
#[cfg(test)]
fn is_plain(b: u8) -> bool {
    (b.is_ascii_graphic() || b == b' ')
        && !(b.is_ascii_alphabetic() || matches!(b, b'_' | b'$' | b'"' | b'\'' | b'\\'))
}

/// `is_plain` of each byte, looked up: `lex_head` asks it of most bytes
/// of a line.
static PLAIN: [bool; 256] = {
    let mut t = [false; 256];
    let mut b = 0;
    while b < 256 {
        let c = b as u8;
        t[b] = (c.is_ascii_graphic() || c == b' ')
            && !(c.is_ascii_alphabetic() || matches!(c, b'_' | b'$' | b'"' | b'\'' | b'\\'));
        b += 1;
    }
    t
};

/// `lex_into`, but stopping at the run of `is_plain` bytes that ends the
/// line (the numbers after a macro, say) once one token past the last
/// other byte is read: the rest can hold no name and no literal. Returns
/// where the tokens read end when text follows them unread.
pub(super) fn lex_head(s: &str, out: &mut Vec<Span>) -> Option<usize> {
    let plain_from = s
        .as_bytes()
        .iter()
        .rposition(|&c| !PLAIN[c as usize])
        .map_or(0, |p| p + 1);
    out.clear();
    lex_until(s, 0, out, plain_from)
}

/// Lexes the rest of line `s` onto `out` if `lex_head` left some unread
/// (`unread`, which is then taken).
pub(super) fn lex_rest(s: &str, unread: &mut Option<usize>, out: &mut Vec<Span>) {
    if let Some(from) = unread.take() {
        lex_until(s, from, out, usize::MAX);
    }
}

/// Lexes `s` from `from` onto `out`, stopping before the next token once
/// the last one pushed starts at `stop_from` or later; returns where that
/// one ends when it stopped so with text left.
fn lex_until(s: &str, from: usize, out: &mut Vec<Span>, stop_from: usize) -> Option<usize> {
    let b = s.as_bytes();
    let mut i = from;
    let mut space = false;
    while i < b.len() {
        if is_space(b[i]) {
            space = true;
            i += 1;
            continue;
        }
        if let Some(t) = out.last().filter(|t| t.start >= stop_from) {
            return Some(t.end);
        }
        let (kind, end, open) = token_at(s, i);
        out.push(Span {
            kind,
            start: i,
            end,
            space,
            open,
        });
        space = false;
        i = end;
    }
    None
}

/// The tokens of `s` from byte `from` on, handed to `each` in order
/// (the first counts as spaced when blanks come between `from` and it),
/// until `each` fails.
pub(super) fn lex_from<E>(
    s: &str,
    from: usize,
    mut each: impl FnMut(&Span) -> Result<(), E>,
) -> Result<(), E> {
    let b = s.as_bytes();
    let mut i = from;
    let mut space = false;
    while i < b.len() {
        if is_space(b[i]) {
            space = true;
            i += 1;
            continue;
        }
        let (kind, end, open) = token_at(s, i);
        each(&Span {
            kind,
            start: i,
            end,
            space,
            open,
        })?;
        space = false;
        i = end;
    }
    Ok(())
}

/// Number of characters in `s[..byte]`, plus one: a 1-based column.
pub(super) fn column(s: &str, byte: usize) -> u32 {
    let head = &s.as_bytes()[..byte.min(s.len())];
    if head.is_ascii() {
        head.len() as u32 + 1
    } else {
        String::from_utf8_lossy(head).chars().count() as u32 + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The punctuators as a list searched in order, as they were found
    /// before `punct_len`: the reference it is checked against.
    fn punct_len_by_search(s: &str) -> usize {
        const PUNCTS: [&str; 23] = [
            "...", "<<=", ">>=", "->", "++", "--", "<<", ">>", "<=", ">=", "==", "!=", "&&", "||",
            "*=", "/=", "%=", "+=", "-=", "&=", "^=", "|=", "##",
        ];
        let c = s.as_bytes()[0];
        if let Some(p) = PUNCTS.iter().find(|p| s.starts_with(**p)) {
            return p.len();
        }
        usize::from(b"[](){}.&*+-~!/%<>^|?:;=,#".contains(&c))
    }

    /// The whole file blanked into a copy, as `clean` did before it kept
    /// only the lines that change: the reference it is checked against.
    fn clean_by_copy(raw: &str) -> Result<(String, Vec<Join>), OpenComment> {
        let b = raw.as_bytes();
        let mut out = String::with_capacity(raw.len());
        let mut joins = Vec::new();
        let mut join = Join::None;
        let mut state = State::Code;
        let (mut line, mut col) = (0u32, 1u32);
        let mut open = OpenComment { line: 0, col: 0 };
        let mut i = 0;
        while i < b.len() {
            // A run of bytes that need nothing but copying (or blanking), in
            // one step: most of a file is such runs.
            let end = run_end(b, i, &STOPS[state.stops()]);
            if end > i {
                let run = &raw[i..end];
                let chars = if run.is_ascii() {
                    run.len()
                } else {
                    run.chars().count()
                };
                match state {
                    State::Code | State::Literal(_) => out.push_str(run),
                    State::Block | State::LineComment => {
                        out.extend(std::iter::repeat_n(' ', chars));
                    }
                }
                col += chars as u32;
                i = end;
                continue;
            }
            if let Some(n) = newline_at(b, i) {
                out.push('\n');
                i += n;
                match state {
                    State::Block => join = Join::Comment,
                    // A spliced `//` comment runs on; otherwise it ends here.
                    State::LineComment if join == Join::Comment => {}
                    _ if join == Join::Splice => {}
                    // An unterminated literal ends with its line; the lexer
                    // reports it.
                    _ => state = State::Code,
                }
                joins.push(join);
                join = Join::None;
                line += 1;
                col = 1;
                continue;
            }
            let c = b[i];
            let spliced = c == b'\\' && newline_at(b, i + 1).is_some();
            match state {
                State::Code if c == b'/' && b.get(i + 1) == Some(&b'*') => {
                    open = OpenComment { line, col };
                    out.push_str("  ");
                    state = State::Block;
                    i += 2;
                    col += 2;
                    continue;
                }
                State::Code if c == b'/' && b.get(i + 1) == Some(&b'/') => {
                    out.push_str("  ");
                    state = State::LineComment;
                    i += 2;
                    col += 2;
                    continue;
                }
                State::Code | State::Literal(_) => {
                    if spliced {
                        join = Join::Splice;
                    } else if state == State::Code && (c == b'"' || c == b'\'') {
                        state = State::Literal(c);
                    } else if state == State::Literal(c) {
                        state = State::Code;
                    } else if c == b'\\' && matches!(state, State::Literal(_)) {
                        // An escaped character never ends the literal.
                        if let Some(&n) = b.get(i + 1).filter(|&&n| n.is_ascii() && n != b'\r') {
                            out.push('\\');
                            out.push(n as char);
                            i += 2;
                            col += 2;
                            continue;
                        }
                    }
                    let ch = raw[i..].chars().next().unwrap_or(' ');
                    out.push(ch);
                    i += ch.len_utf8();
                    col += 1;
                    continue;
                }
                State::Block if c == b'*' && b.get(i + 1) == Some(&b'/') => {
                    out.push_str("  ");
                    state = State::Code;
                    i += 2;
                    col += 2;
                    continue;
                }
                State::Block | State::LineComment => {
                    if spliced && state == State::LineComment {
                        join = Join::Comment;
                    }
                    out.push(' ');
                    let ch = raw[i..].chars().next().unwrap_or(' ');
                    i += ch.len_utf8();
                    col += 1;
                }
            }
        }
        if state == State::Block {
            return Err(open);
        }
        joins.push(join);
        let starts = line_starts(&out);
        joins.resize(starts.len(), Join::None);
        Ok((out, joins))
    }

    /// Over random texts of comments, literals, escapes, splices, line
    /// ends and non-ASCII: the same lines, joins and errors either way.
    #[test]
    fn blanked_lines_are_those_of_a_blanked_copy() {
        let pieces = [
            "a", " ", "/*", "*/", "//", "\"", "'", "\\", "\n", "\r\n", "\r", "\\\n", "é", "*", "/",
            "x y", "\t",
        ];
        let mut x: u64 = 11;
        for _ in 0..30_000 {
            let mut text = String::new();
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            for _ in 0..(x >> 60) as usize * 2 {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                text.push_str(pieces[(x >> 33) as usize % pieces.len()]);
            }
            match (clean(&text), clean_by_copy(&text)) {
                (Ok(c), Ok((copy, joins))) => {
                    let lines: Vec<&str> = (0..c.lines()).map(|i| c.line(i)).collect();
                    let starts = line_starts(&copy);
                    let copied: Vec<&str> = (0..starts.len())
                        .map(|i| {
                            let end = starts.get(i + 1).copied().unwrap_or(copy.len());
                            copy[starts[i]..end]
                                .strip_suffix('\n')
                                .unwrap_or(&copy[starts[i]..end])
                        })
                        .collect();
                    assert_eq!(lines, copied, "{text:?}");
                    assert_eq!(c.starts, line_starts(&text), "{text:?}");
                    assert_eq!(c.joins, joins, "{text:?}");
                }
                (Err(a), Err(b)) => assert_eq!((a.line, a.col), (b.line, b.col), "{text:?}"),
                (a, b) => panic!("{text:?}: {} vs {}", a.is_ok(), b.is_ok()),
            }
        }
    }

    /// Word by word, runs in code end where byte by byte they do: over
    /// random bytes, rich in the ones that stop them, from every start.
    #[test]
    fn code_runs_end_where_bytes_say() {
        let alphabet = b"ab \n\r/\"'\\*\x00\x80\xff.";
        let mut x: u64 = 5;
        for _ in 0..20_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let len = (x >> 58) as usize;
            let b: Vec<u8> = (0..len)
                .map(|k| {
                    let r = x.rotate_left(5 * k as u32) ^ (k as u64).wrapping_mul(0x9E37_79B9);
                    if (r >> 20).is_multiple_of(4) {
                        alphabet[(r >> 3) as usize % alphabet.len()]
                    } else {
                        b'a'
                    }
                })
                .collect();
            for i in 0..=b.len() {
                let mut j = i;
                while j < b.len() && !STOPS[0][b[j] as usize] {
                    j += 1;
                }
                assert_eq!(run_end(&b, i, &STOPS[0]), j, "{b:?} from {i}");
                assert!(code_run_end_by_blocks(&b, i) <= j, "{b:?} from {i}");
            }
        }
    }

    /// The classes looked up are the rules written out, of every byte.
    #[test]
    fn class_table_is_the_rule() {
        for b in 0..=255u8 {
            let ident = b.is_ascii_alphanumeric() || b == b'_' || b == b'$';
            let number = b.is_ascii_alphanumeric() || b == b'_' || b == b'.';
            assert_eq!(is_ident_char(b), ident, "{b}");
            assert_eq!(CLASS[b as usize] & NUMBER_CHAR != 0, number, "{b}");
        }
    }

    /// Where a number ends, by the table, is where the byte-by-byte rule
    /// ends it, on random strings of the bytes that matter around numbers.
    #[test]
    fn numbers_end_where_the_rule_ends_them() {
        fn by_rule(b: &[u8], i: usize) -> usize {
            let mut j = i + 1;
            while j < b.len() {
                let d = b[j];
                let sign =
                    matches!(d, b'+' | b'-') && matches!(b[j - 1], b'e' | b'E' | b'p' | b'P');
                if !(sign || d.is_ascii_alphanumeric() || d == b'_' || d == b'.') {
                    break;
                }
                j += 1;
            }
            j
        }
        let alphabet = b"0123456789.eEpPxX+-_$a, ()\t\xc3";
        let mut x: u64 = 11;
        for _ in 0..50_000 {
            let b: Vec<u8> = (0..12)
                .map(|_| {
                    x = x
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    alphabet[(x >> 33) as usize % alphabet.len()]
                })
                .collect();
            for i in 0..b.len() {
                assert_eq!(number_end(&b, i), by_rule(&b, i), "{b:?} from {i}");
            }
        }
    }

    /// The table says what the function says, of every byte.
    #[test]
    fn plain_table_is_the_rule() {
        for b in 0..=255u8 {
            assert_eq!(PLAIN[b as usize], is_plain(b), "{b}");
        }
    }

    /// Every string of up to three bytes from the punctuators' bytes and
    /// a few others, and random longer ones: the same length either way.
    #[test]
    fn punctuators_are_read_as_the_list_reads_them() {
        let alphabet = b"[](){}.&*+-~!/%<>^|?:;=,#a1 \"@";
        let check = |s: &str| assert_eq!(punct_len(s.as_bytes()), punct_len_by_search(s), "{s:?}");
        for &a in alphabet {
            for &b in alphabet {
                for &c in alphabet {
                    let t = [a, b, c];
                    let s = std::str::from_utf8(&t).unwrap();
                    check(s);
                    check(&s[..2]);
                    check(&s[..1]);
                }
            }
        }
        let mut x: u64 = 7;
        for _ in 0..20_000 {
            let s: String = (0..6)
                .map(|_| {
                    x = x
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    alphabet[(x >> 33) as usize % alphabet.len()] as char
                })
                .collect();
            check(&s);
            let spans = lex(&s);
            let mut reused = vec![Span {
                kind: Kind::Other,
                start: 9,
                end: 9,
                space: true,
                open: true,
            }];
            lex_into(&s, &mut reused);
            assert_eq!(format!("{spans:?}"), format!("{reused:?}"));
        }
    }
}
