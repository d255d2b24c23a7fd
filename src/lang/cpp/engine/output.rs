//! The output text with its line table, and where tokens go in it.

use std::sync::Arc;

use super::File;
use crate::lang::cpp::macros::{Pos, Problem, Sink, Tok};
use crate::lang::cpp::source::{Span, is_space, token_at};
use crate::lang::cpp::table::LineTable;

/// The output text and its line table, built line by line.
pub(super) struct Out {
    pub(super) text: String,
    pub(super) table: LineTable,
    /// Column (1-based, in characters) where the next character goes.
    pub(super) col: u32,
    /// The current output line's source and physical line.
    pub(super) cur: (u32, u32),
    /// Where the last token written on the current line is in `text`
    /// (empty for none), to avoid gluing the next one onto it. The text
    /// only grows, so the range holds that token until the next.
    pub(super) prev: std::ops::Range<usize>,
    /// When set, `prev` is not yet known but is the last token of this
    /// range of `text` (which starts where a token does).
    pub(super) prev_in: Option<std::ops::Range<usize>>,
    pub(super) scratch: String,
    pub(super) limit: usize,
    /// The capacity of `text` last offered huge pages (`room`).
    pub(super) offered: usize,
}

fn output_too_large(limit: usize) -> Problem {
    Problem {
        msg: format!(
            "preprocessed output too large (over {} MB); runaway macro expansion?",
            limit >> 20
        ),
        pos: None,
    }
}

impl Out {
    pub(super) fn new_line(&mut self, name: &Arc<str>, line: u32, src: u32, phys: u32) {
        if self.table.count() > 0 {
            self.text.push('\n');
        }
        // Text that outgrew its room has moved into more.
        if self.text.capacity() != self.offered {
            self.offered = self.text.capacity();
            crate::room::offer_huge_pages(&self.text);
        }
        self.table.push(name, line, src, phys);
        self.col = 1;
        self.cur = (src, phys);
        self.prev = 0..0;
        self.prev_in = None;
    }

    /// Give output lines to the file's physical lines up to `phys0`.
    pub(super) fn goto(&mut self, f: &mut File, phys0: u32) {
        while f.done <= phys0 {
            f.done += 1;
            let presumed = (f.done as i64 + f.delta).clamp(0, u32::MAX as i64) as u32;
            self.new_line(&f.name, presumed, f.src, f.done);
        }
    }

    pub(super) fn push(&mut self, s: &str) {
        self.text.push_str(s);
        self.col += if s.is_ascii() {
            s.len() as u32
        } else {
            s.chars().count() as u32
        };
    }

    pub(super) fn check(&self) -> Result<(), Problem> {
        if self.text.len() > self.limit {
            return Err(output_too_large(self.limit));
        }
        Ok(())
    }

    /// Would `next` written right after the previous token read as
    /// something else?
    pub(super) fn glues(&mut self, next: &str) -> bool {
        if let Some(r) = self.prev_in.take() {
            self.prev = last_token(&self.text, r);
        }
        runs_on(&self.text[self.prev.clone()], next, &mut self.scratch)
    }
}

/// The last token of `text[range]`, whose start is a token's.
fn last_token(text: &str, range: std::ops::Range<usize>) -> std::ops::Range<usize> {
    let s = &text[..range.end];
    let mut i = range.start;
    let mut last = range.end..range.end;
    while i < s.len() {
        if is_space(s.as_bytes()[i]) {
            i += 1;
            continue;
        }
        let end = token_at(s, i).1;
        last = i..end;
        i = end;
    }
    last
}

/// Would `next` written right after `prev` read as something else?
/// (`scratch` holds the two together.)
fn runs_on(prev: &str, next: &str, scratch: &mut String) -> bool {
    if prev.is_empty() || next.is_empty() {
        return false;
    }
    if prev.ends_with('/') && (next.starts_with('/') || next.starts_with('*')) {
        return true;
    }
    // A punctuator (as `-` before a number) never runs on into a name
    // or a number: no punctuator holds a letter or digit, and only `.`
    // starts a number.
    let is_punct = |b: u8| {
        matches!(
            b,
            b'[' | b']'
                | b'('
                | b')'
                | b'{'
                | b'}'
                | b'&'
                | b'*'
                | b'+'
                | b'-'
                | b'~'
                | b'!'
                | b'/'
                | b'%'
                | b'<'
                | b'>'
                | b'^'
                | b'|'
                | b'?'
                | b':'
                | b';'
                | b'='
                | b','
                | b'#'
        )
    };
    let (first, last) = (prev.as_bytes()[0], prev.as_bytes()[prev.len() - 1]);
    let word = |b: u8| b.is_ascii_alphanumeric() || b == b'_' || b == b'$';
    if is_punct(first) && is_punct(last) && word(next.as_bytes()[0]) {
        return false;
    }
    if token_at(prev, 0).1 != prev.len() {
        return false;
    }
    scratch.clear();
    scratch.push_str(prev);
    scratch.push_str(next);
    token_at(scratch, 0).1 > prev.len()
}

impl Out {
    /// Write a token: source tokens go back to their line and, when space
    /// precedes them, their column; others follow with the spacing they
    /// had.
    pub(super) fn put(&mut self, f: &mut File, t: &Tok) -> Result<(), Problem> {
        self.put_text(f, &t.text, t.space, t.pos)
    }

    /// `put` of a token given by its parts: its text, whether whitespace
    /// precedes it, and its place in the source if it comes from there.
    pub(super) fn put_text(
        &mut self,
        f: &mut File,
        text: &str,
        space: bool,
        pos: Option<Pos>,
    ) -> Result<(), Problem> {
        let mut padded = false;
        if let Some(p) = pos {
            if p.line >= f.done {
                self.goto(f, p.line);
            }
            if self.col < p.col && (space || self.col == 1) && self.cur == (f.src, p.line + 1) {
                // Copy the blanked source gap (it may hold tabs) when
                // nothing else took its place, else pad with spaces.
                let line = f.clean.line(p.line as usize);
                let want = (p.col - self.col) as usize;
                let head = &line[..(p.off as usize).min(line.len())];
                let gap = head
                    .char_indices()
                    .rev()
                    .nth(want - 1)
                    .map(|(b, _)| &head[b..])
                    .filter(|g| g.bytes().all(is_space));
                match gap {
                    Some(g) => self.text.push_str(g),
                    None => self.text.extend(std::iter::repeat_n(' ', want)),
                }
                self.col = p.col;
                padded = true;
            }
        }
        if !padded && self.col > 1 && (space || self.glues(text)) {
            self.push(" ");
        }
        let start = self.text.len();
        self.push(text);
        self.prev = start..self.text.len();
        self.prev_in = None;
        self.check()
    }
}

const ONES: u64 = 0x0101_0101_0101_0101;

/// The high bit of each byte of `w` (ASCII) that is below `limit`.
fn bytes_below(w: u64, limit: u8) -> u64 {
    // No byte's sum carries into the next: each is at most 0x7F + 0x7F.
    !((w & (0x7F * ONES)).wrapping_add(u64::from(0x80 - limit) * ONES) | w) & (0x80 * ONES)
}

/// The high bit of each byte of `w` (ASCII) that is a space.
fn spaces(w: u64) -> u64 {
    let t = w ^ (0x20 * ONES);
    !((t & (0x7F * ONES)).wrapping_add(0x7F * ONES) | t) & (0x80 * ONES)
}

/// Whether ASCII `b` has no two spaces in a row and no control byte
/// (tabs and other blanks among them), eight bytes at a time.
pub(super) fn single_spaced(b: &[u8]) -> bool {
    let mut chunks = b.chunks_exact(8);
    // Whether the byte before the chunk was a space.
    let mut carry = 0u64;
    for c in &mut chunks {
        let w = u64::from_le_bytes(c.try_into().expect("eight bytes"));
        let sp = spaces(w);
        if bytes_below(w, 0x20) != 0 || sp & ((sp << 8) | carry) != 0 {
            return false;
        }
        carry = (sp >> 56) & 0x80;
    }
    let mut after_space = carry != 0;
    for &c in chunks.remainder() {
        let space = c == b' ';
        if (space && after_space) || c < 0x20 {
            return false;
        }
        after_space = space;
    }
    true
}

/// A `verbatim` macro's body after its first token, as `Out::put`
/// writes those tokens one by one after the first (none of them has a
/// place in the source, so each is written after a space or right on),
/// and the length of the last.
pub(super) fn written_rest(body: &[&Tok]) -> (String, usize) {
    let mut text = String::new();
    let mut scratch = String::new();
    for w in body.windows(2) {
        let (prev, t) = (&w[0].text, &w[1].text);
        if w[1].space || runs_on(prev, t, &mut scratch) {
            text.push(' ');
        }
        text.push_str(t);
    }
    (text, body.last().map_or(0, |t| t.text.len()))
}

impl Out {
    /// Writes `rest`, made by `written_rest`, after the first token of
    /// its macro's body.
    pub(super) fn put_rest(&mut self, (rest, last): &(String, usize)) -> Result<(), Problem> {
        if rest.is_empty() {
            return Ok(());
        }
        self.push(rest);
        self.prev = self.text.len() - last..self.text.len();
        self.prev_in = None;
        self.check()
    }

    /// The rest of a line `text` after its last macro, `tail` (whose
    /// first token, at `first`, is written already), copied as it stands
    /// when that is what writing its tokens one by one would give: an
    /// ASCII line, of one physical line (`one_line`), whose blanks there
    /// are single spaces (and no other control byte), and the output no further left than the source.
    /// Each spaced token is then written after one space (padding it to
    /// its column would copy that same space), and each token next to the
    /// one before it without one (two tokens the source holds side by
    /// side do not run together). Returns false, having written nothing,
    /// otherwise.
    ///
    /// `unread`, when `lex_head` left the end of the line unread, is
    /// where that starts: `tail` then ends there, and the last token,
    /// known only to be in the plain text after it, is found if the next
    /// token written on the line needs it (`Out::glues`).
    pub(super) fn copy_tail(
        &mut self,
        text: &str,
        one_line: bool,
        tail: &[Span],
        first: Pos,
        unread: Option<usize>,
    ) -> bool {
        let Some(head) = tail.first() else {
            return true;
        };
        let last_end = match (unread, tail.last()) {
            // The unread text is plain: its only blanks are spaces.
            (Some(_), _) => text.trim_end_matches(' ').len(),
            (None, Some(last)) if tail.len() > 1 => last.end,
            (None, _) => return true,
        };
        let rest = &text[head.end..last_end];
        let ahead = self.col >= first.col + (head.end - head.start) as u32;
        if !ahead || !one_line || !text.is_ascii() {
            return false;
        }
        if !single_spaced(rest.as_bytes()) {
            return false;
        }
        let start = self.text.len();
        self.push(rest);
        match (unread, tail.last()) {
            (None, Some(last)) => {
                self.prev = start + (last.start - head.end)..self.text.len();
            }
            _ => self.prev_in = Some(start..self.text.len()),
        }
        true
    }
}

/// The expansion of a text line goes straight to the output.
pub(super) struct OutSink<'o, 'f, 'a> {
    pub(super) out: &'o mut Out,
    pub(super) file: &'f mut File<'a>,
}

impl Sink for OutSink<'_, '_, '_> {
    fn put(&mut self, t: Tok) -> Result<(), Problem> {
        self.out.put(self.file, &t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eight bytes at a time, as one at a time: over random ASCII of
    /// spaces, tabs, other control bytes and letters, of every length.
    #[test]
    fn single_spacing_is_told_as_byte_by_byte() {
        let by_bytes = |b: &[u8]| b.iter().all(|&c| c >= 0x20) && !b.windows(2).any(|w| w == b"  ");
        let alphabet = b"  ab\t\x0b\x0c\r\x01\x1f!~\x7f";
        let mut x: u64 = 3;
        for _ in 0..100_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let len = (x >> 59) as usize + (x >> 40) as usize % 3;
            let b: Vec<u8> = (0..len)
                .map(|k| {
                    let r = x.rotate_left(7 * k as u32) ^ (k as u64).wrapping_mul(0x9E37_79B9);
                    alphabet[(r >> 3) as usize % alphabet.len()]
                })
                .collect();
            assert_eq!(single_spaced(&b), by_bytes(&b), "{b:?}");
        }
    }
}
