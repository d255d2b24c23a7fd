//! Text lines read from their bytes rather than their tokens.
//!
//! Most lines of a large scene name no macro at all (a cylinder of a
//! molecule, a generated triangle) or open with an object-like macro and
//! hold only numbers after it (`TRI -10 -10 0 ...`). One pass over a
//! line's bytes tells those apart from the rest, looking a word up in the
//! macro table only when its first byte and length are those of some
//! macro's name; such lines are then written without being cut into
//! tokens. Every other line goes the general way, so each test here may
//! err only towards "not a simple line".

use super::File;
use super::output::{Out, single_spaced};
use crate::lang::cpp::blocks::{BLOCK, Masks, masks};
use crate::lang::cpp::macros::{
    Body, MAX_EXPANSION_TOKENS, Macro, MacroKind, Macros, Pos, Problem,
};
use crate::lang::cpp::source::{Span, is_space, lex_from, lex_into, token_at};

/// The names of the macros ever defined, by first byte and length: a word
/// whose pair is not marked names no macro, without a look-up. Names are
/// only added (a removed macro's mark stays, which costs a look-up).
pub(super) struct NameFilter {
    /// Bit `len.min(63)` of entry `first byte` (names start with ASCII).
    marks: [u64; 128],
}

impl Default for NameFilter {
    fn default() -> NameFilter {
        NameFilter { marks: [0; 128] }
    }
}

impl NameFilter {
    pub fn add(&mut self, name: &str) {
        if let Some(&b) = name.as_bytes().first() {
            self.marks[usize::from(b & 0x7f)] |= 1 << name.len().min(63);
        }
    }

    /// Whether `name` (non-empty) may be a macro's name.
    fn may_hold(&self, name: &[u8]) -> bool {
        self.marks[usize::from(name[0] & 0x7f)] & (1 << name.len().min(63)) != 0
    }
}

/// What `scan` found in a text line.
#[derive(Clone, Copy, Debug)]
pub(super) enum Simple<'m> {
    /// Blanks only.
    Empty,
    /// No macro's name and no literal: copied as it stands.
    Untouched,
    /// Macro `m`'s name opens the line (after `lead` bytes of blanks) and
    /// ends at `name_end`; after it the line holds no macro's name, no
    /// literal, and only ASCII without control bytes; `single` says it
    /// holds no two spaces in a row either.
    Leading {
        lead: usize,
        name_end: usize,
        single: bool,
        m: &'m Macro,
    },
    /// Anything else.
    No,
}

/// Reads the bytes of one text line (not a directive) once, sixteen at a
/// time. A word is looked up where a letter or `_` follows neither a
/// letter, a digit nor `_`: every name starts so (a name or a number
/// takes all such bytes that follow it), and the other places (after the
/// `.` of `1.e5`, say) only cost a look-up, whose answer then sends the
/// line the general way.
pub(super) fn scan<'m>(text: &str, names: &NameFilter, macros: &'m Macros) -> Simple<'m> {
    let b = text.as_bytes();
    let mut lead = 0;
    while lead < b.len() && is_space(b[lead]) {
        lead += 1;
    }
    if lead == b.len() {
        return Simple::Empty;
    }
    let mut leading = None;
    // Control bytes or non-ASCII met; two spaces in a row met.
    let (mut rare, mut pairs) = (false, false);
    // Bit 0: the byte before the block is a word's, a space.
    let (mut word_before, mut space_before) = (0, 0);
    let mut at = lead;
    while at < b.len() {
        let n = (b.len() - at).min(BLOCK);
        let m = match b[at..].first_chunk::<BLOCK>() {
            Some(block) => masks(block),
            // The line's last bytes: the block that ends with them, its
            // bytes read already shifted out.
            None if b.len() >= BLOCK => {
                let m = masks(b[b.len() - BLOCK..].first_chunk().expect("a block"));
                let shift = BLOCK - n;
                Masks {
                    name: m.name >> shift,
                    word: m.word >> shift,
                    odd: m.odd >> shift,
                    rare: m.rare >> shift,
                    space: m.space >> shift,
                }
            }
            None => {
                // A short line, made a block by bytes of no class.
                let mut block = [b'!'; BLOCK];
                block[..n].copy_from_slice(&b[at..]);
                masks(&block)
            }
        };
        let valid = if n == BLOCK { u32::MAX } else { (1 << n) - 1 };
        if m.odd & valid != 0 {
            return Simple::No;
        }
        rare |= m.rare & valid != 0;
        pairs |= m.space & ((m.space << 1) | space_before) & valid != 0;
        let mut starts = m.name & !((m.word << 1) | word_before) & valid;
        while starts != 0 {
            let rel = starts.trailing_zeros();
            starts &= starts - 1;
            let start = at + rel as usize;
            // The word's bytes in this block are the run of word bits from
            // its start; only a word that runs to the block's end is
            // followed further byte by byte.
            let run = (!(m.word >> rel)).trailing_zeros() as usize;
            let mut end = start + run;
            if rel as usize + run == BLOCK {
                while end < b.len() && (b[end].is_ascii_alphanumeric() || b[end] == b'_') {
                    end += 1;
                }
            }
            if names.may_hold(&b[start..end])
                && let Some(m) = macros.get(&text[start..end])
            {
                if start != lead {
                    return Simple::No;
                }
                leading = Some((end, m));
            }
        }
        word_before = (m.word >> (BLOCK - 1)) & 1;
        space_before = (m.space >> (BLOCK - 1)) & 1;
        at += BLOCK;
    }
    match leading {
        None => Simple::Untouched,
        Some((name_end, m)) if !rare => Simple::Leading {
            lead,
            name_end,
            single: !pairs,
            m,
        },
        Some(_) => Simple::No,
    }
}

/// Whether `m` is written by `write_leading`: an object-like macro that
/// expands to its body as written (`Macro::verbatim`, which the caller
/// has checked), with a body, of no more tokens than a line may make.
pub(super) fn writes_leading(m: &Macro) -> bool {
    m.kind == MacroKind::Object
        && m.body_tokens().next().is_some()
        && m.body.len() as u64 <= MAX_EXPANSION_TOKENS
}

/// Writes text line `text` (physical line `line` of `f`), which `scan`
/// found `Leading` with a macro `m` that `writes_leading`, as
/// `Engine::write_direct` writes it: the body's first token at the
/// name's place and its rest as made once for the macro, the first token
/// after the name at its place, and what follows copied as it stands
/// when that is what writing it token by token would give
/// (`Out::copy_tail`), else token by token. `single` says, as `scan`
/// does, that the line holds no two spaces in a row.
#[allow(clippy::too_many_arguments)]
pub(super) fn write_leading(
    out: &mut Out,
    f: &mut File,
    text: &str,
    line: u32,
    lead: usize,
    name_end: usize,
    single: bool,
    m: &Macro,
) -> Result<(), Problem> {
    let at = |off: usize| Pos {
        line,
        off: off as u32,
        col: off as u32 + 1,
    };
    let first = m.body_tokens().next().expect("a body (writes_leading)");
    out.put_text(f, &first.text, lead > 0, Some(at(lead)))?;
    let rest = m
        .written_rest
        .get_or_init(|| super::output::written_rest(&m.body_tokens().collect::<Vec<_>>()));
    out.put_rest(rest)?;
    let b = text.as_bytes();
    let mut start = name_end;
    while start < b.len() && is_space(b[start]) {
        start += 1;
    }
    if start == b.len() {
        return Ok(());
    }
    let end = token_at(text, start).1;
    let pos = at(start);
    out.put_text(f, &text[start..end], start > name_end, Some(pos))?;
    // The line holds no blank but spaces (`scan`).
    let last_end = text.trim_end_matches(' ').len();
    if end == last_end {
        return Ok(());
    }
    let tail = &text[end..last_end];
    let ahead = out.col >= pos.col + (end - start) as u32;
    if ahead && (single || single_spaced(tail.as_bytes())) {
        let from = out.text.len();
        out.push(tail);
        out.prev_in = Some(from..out.text.len());
        return out.check();
    }
    lex_from(text, end, |s| {
        out.put_text(f, &text[s.start..s.end], s.space, Some(at(s.start)))
    })
}

/// The arguments of the call of a function-like macro whose name ends at
/// byte `name_end` of `text`, read from the bytes when the line is that
/// call and blanks: `(` (after spaces or none), arguments of digits,
/// `.`, `+`, `-` and single spaces, with `e` or `E` only right after a
/// digit, split by `,` and closed by `)`, each holding some such byte.
/// Such an argument holds no name: its first letter follows a digit,
/// which starts a number that takes the letter in, and so do the letters
/// after. Then `args` holds each argument from its first token's start
/// to its last token's end, as `direct_call` finds them. Returns false
/// for any other line (the tokens then tell), with `args` undefined.
/// `scan` has found the line past the name free of blanks other than
/// spaces.
// Kept out of the line loop, whose other lines it slowed when inlined
// there (molecule-cpp 0.7% more instructions).
#[inline(never)]
pub(super) fn plain_call_args(
    text: &str,
    name_end: usize,
    args: &mut Vec<std::ops::Range<usize>>,
) -> bool {
    let b = text.as_bytes();
    let skip_spaces = |mut i: usize| {
        while b.get(i) == Some(&b' ') {
            i += 1;
        }
        i
    };
    let mut i = skip_spaces(name_end);
    if b.get(i) != Some(&b'(') {
        return false;
    }
    args.clear();
    loop {
        let start = skip_spaces(i + 1);
        // Past the argument's last byte that is not a space; the byte
        // before `i`.
        let (mut end, mut prev) = (start, b'(');
        i = start;
        let stop = loop {
            let Some(&c) = b.get(i) else {
                return false;
            };
            match c {
                b'0'..=b'9' | b'.' | b'+' | b'-' => end = i + 1,
                b'e' | b'E' if prev.is_ascii_digit() => end = i + 1,
                b' ' if prev != b' ' => {}
                b',' | b')' => break c,
                _ => return false,
            }
            prev = c;
            i += 1;
        };
        if end == start {
            return false;
        }
        args.push(start..end);
        if stop == b')' {
            return skip_spaces(i + 1) == b.len();
        }
    }
}

/// Writes text line `text` (physical line `line` of `f`), which `scan`
/// found `Leading` (after `lead` bytes of blanks) with a function-like
/// macro `m` whose expansion is its body with the arguments put in
/// (`Macro::direct`), when `plain_call_args` has read the line as its
/// call into `args`, as many as its parameters, and its body opens with
/// a token: as `write_leading_call` writes it, with each argument in one
/// piece. Returns false, having written nothing, for any other macro or
/// count of arguments.
pub(super) fn write_plain_call(
    out: &mut Out,
    f: &mut File,
    text: &str,
    line: u32,
    lead: usize,
    m: &Macro,
    args: &[std::ops::Range<usize>],
) -> Result<bool, Problem> {
    let (MacroKind::Function { params, .. }, Some(Body::Tok(first))) = (m.kind, m.body.first())
    else {
        return Ok(false);
    };
    if args.len() != params {
        return Ok(false);
    }
    // No argument has more tokens than bytes.
    let work = m
        .body
        .iter()
        .map(|b| match b {
            Body::Param(p, _) => args[*p].len() as u64,
            _ => 1,
        })
        .sum::<u64>();
    if work > MAX_EXPANSION_TOKENS {
        return Ok(false);
    }
    let pos = Pos {
        line,
        off: lead as u32,
        col: lead as u32 + 1,
    };
    out.put_text(f, &first.text, lead > 0, Some(pos))?;
    for b in &m.body[1..] {
        match b {
            Body::Tok(t) => out.put_text(f, &t.text, t.space, None)?,
            Body::Param(p, sp) => put_whole_arg(out, text, args[*p].clone(), *sp),
            _ => unreachable!("a direct macro's body is tokens and parameters"),
        }
    }
    out.check()?;
    Ok(true)
}

/// Writes argument `text[arg]` (tokens, their blanks single spaces) for
/// a parameter that `space` says is spaced in the body, after the first
/// token written on the output line, in one piece: token by token, each
/// would follow the one before as in the source (after a space where one
/// stands there; two tokens side by side in the source never run
/// together), and the first after a space where its parameter has one or
/// where it would run on.
fn put_whole_arg(out: &mut Out, text: &str, arg: std::ops::Range<usize>, space: bool) {
    if out.col > 1 && (space || out.glues(&text[arg.start..token_at(text, arg.start).1])) {
        out.push(" ");
    }
    let from = out.text.len();
    out.push(&text[arg]);
    out.prev_in = Some(from..out.text.len());
}

/// Writes text line `text` (physical line `line` of `f`), which `scan`
/// found `Leading` with a function-like macro `m` whose expansion is its
/// body with the arguments put in (`Macro::direct`), if the line is the
/// macro's call, whole on the line, with as many arguments as it has
/// parameters, and what follows: as `Engine::write_direct` writes it
/// (`write_call`, then the rest of the line as `write_leading` writes
/// it), each argument written in one piece when its blanks are single
/// spaces. `spans` and `args` are buffers. Returns false, having written
/// nothing, for any other line.
#[allow(clippy::too_many_arguments)]
pub(super) fn write_leading_call(
    out: &mut Out,
    f: &mut File,
    text: &str,
    line: u32,
    m: &Macro,
    macros: &Macros,
    spans: &mut Vec<Span>,
    args: &mut Vec<std::ops::Range<usize>>,
) -> Result<bool, Problem> {
    lex_into(text, spans);
    if spans.get(1).is_none_or(|s| &text[s.start..s.end] != "(") {
        return Ok(false);
    }
    let Some(close) = super::direct_call(text, spans, 0, m, macros, args) else {
        return Ok(false);
    };
    if super::call_work(m, args) > MAX_EXPANSION_TOKENS {
        return Ok(false);
    }
    let at = |off: usize| Pos {
        line,
        off: off as u32,
        col: off as u32 + 1,
    };
    // The first token written stands at the name's place.
    let mut at_name = Some((spans[0].space, at(spans[0].start)));
    for b in &m.body {
        match b {
            Body::Tok(t) => match at_name.take() {
                Some((space, pos)) => out.put_text(f, &t.text, space, Some(pos))?,
                None => out.put_text(f, &t.text, t.space, None)?,
            },
            Body::Param(p, sp) => {
                let arg = &spans[args[*p].clone()];
                let (Some(a), Some(z)) = (arg.first(), arg.last()) else {
                    continue;
                };
                if at_name.is_none() && single_spaced(&text.as_bytes()[a.start..z.end]) {
                    put_whole_arg(out, text, a.start..z.end, *sp);
                    continue;
                }
                for (j, s) in arg.iter().enumerate() {
                    let space = if j == 0 { *sp } else { s.space };
                    match at_name.take() {
                        Some((_, pos)) => {
                            out.put_text(f, &text[s.start..s.end], spans[0].space, Some(pos))?
                        }
                        None => out.put_text(f, &text[s.start..s.end], space, None)?,
                    }
                }
            }
            _ => unreachable!("a direct macro's body is tokens and parameters"),
        }
    }
    out.check()?;
    let Some(next) = spans.get(close + 1) else {
        return Ok(true);
    };
    let pos = at(next.start);
    out.put_text(f, &text[next.start..next.end], next.space, Some(pos))?;
    let tail = &spans[close + 1..];
    if out.copy_tail(text, true, tail, pos, None) {
        out.check()?;
        return Ok(true);
    }
    for s in &tail[1..] {
        out.put_text(f, &text[s.start..s.end], s.space, Some(at(s.start)))?;
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::super::{TextLine, scan_text_line};
    use super::*;
    use crate::lang::cpp::source::Kind;

    /// Over random call lines of numbers of every form, signs, names,
    /// parentheses, literals and odd spacing: where `plain_call_args`
    /// reads a call, the tokens are that call and nothing after it, with
    /// the arguments `direct_call` finds, none a name or a literal, and
    /// each single-spaced.
    #[test]
    fn plain_calls_are_read_as_by_tokens() {
        // A name among the arguments would be a macro's.
        let mut macros = Macros::default();
        macros.insert("x".into(), Macro::builtin(MacroKind::Object));
        // Those a plain call may hold first, then others.
        let pieces = [
            "0", "7", "-1", "+2", "0.5", ".5", "-.5", "5.", "1e5", "1E+5", "1.5e-3", "2e", "1.2.3",
            "1..5", "--1", "+-", ".", "...", "e5", ".e5", "-e", "0x1F", "x", "(", ")", "()", ",",
            "\"s\"", "'c'", "/", "*", "$", "_",
        ];
        let gaps = ["", "", " ", "  ", "\t"];
        let mut x: u64 = 5;
        let mut next = |n: usize| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) as usize % n
        };
        let (mut args, mut by_tokens, mut spans) = (Vec::new(), Vec::new(), Vec::new());
        let mut read = 0;
        for _ in 0..200_000 {
            let mut line = String::from(["ATOM(", "ATOM (", "ATOM  ("][next(3)]);
            for k in 0..next(6) {
                if k > 0 {
                    line.push(',');
                }
                for _ in 0..next(4) {
                    line.push_str(gaps[next(gaps.len())]);
                    let kinds = if next(2) == 0 { 18 } else { pieces.len() };
                    line.push_str(pieces[next(kinds)]);
                }
                line.push_str(gaps[next(gaps.len())]);
            }
            line.push_str(["", ")", ") ", ")  ", ") 1", "))"][next(6)]);
            if !plain_call_args(&line, 4, &mut args) {
                continue;
            }
            read += 1;
            lex_into(&line, &mut spans);
            // `direct_call` counts the arguments against the parameters:
            // ask with as many as were read.
            let m = Macro::builtin(MacroKind::Function {
                params: args.len(),
                variadic: false,
            });
            let close = super::super::direct_call(&line, &spans, 0, &m, &macros, &mut by_tokens);
            assert_eq!(close, Some(spans.len() - 1), "{line:?}");
            let ranges: Vec<_> = by_tokens
                .iter()
                .map(|r| spans[r.start].start..spans[r.end - 1].end)
                .collect();
            assert_eq!(args, ranges, "{line:?}");
            for a in &args {
                assert!(single_spaced(line[a.clone()].as_bytes()), "{line:?}");
            }
            for s in &spans[2..spans.len() - 1] {
                assert!(matches!(s.kind, Kind::Number | Kind::Punct), "{line:?}");
            }
        }
        assert!(read > 2_000, "{read} calls read");
    }

    /// Over random lines of names (macros among them), numbers, literals,
    /// blanks, non-ASCII and odd bytes, at every length around a block's:
    /// a line `scan` finds empty or untouched is so token by token, one it
    /// finds opening with a macro does, and holds no other macro's name.
    #[test]
    fn scan_errs_only_towards_the_general_way() {
        let mut macros = Macros::default();
        let mut names = NameFilter::default();
        for n in ["TRI", "A", "e5", "x_1", "SURF_0", "LONG_NAME_OF_A_MACRO"] {
            names.add(n);
            macros.insert(n.into(), Macro::builtin(MacroKind::Object));
        }
        let words = [
            "TRI",
            "A",
            "e5",
            "x_1",
            "SURF_0",
            "LONG_NAME_OF_A_MACRO",
            "TRIX",
            "a",
            "x_",
            "1e5",
            "1.e5",
            "-0.25",
            ".5",
            "0x1F",
            "1e+A",
            "(",
            ")",
            ",",
            "'c'",
            "\"s\"",
            "$",
            "a$",
            "é",
            "\t",
            "\r",
            "\x01",
            "/",
            "\\",
            "#",
            "...",
            "L'x'",
            "u8\"s\"",
            "0.00specpow",
        ];
        let gaps = ["", " ", "  ", "\t"];
        let mut x: u64 = 21;
        let mut next = |n: usize| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) as usize % n
        };
        for _ in 0..100_000 {
            let mut line = String::from(gaps[next(gaps.len())]);
            for _ in 0..next(14) {
                line.push_str(words[next(words.len())]);
                line.push_str(gaps[next(gaps.len())]);
            }
            let exact = scan_text_line(&line, &macros);
            match scan(&line, &names, &macros) {
                Simple::Empty => assert!(matches!(exact, TextLine::Empty), "{line:?}"),
                Simple::Untouched => assert!(matches!(exact, TextLine::Untouched), "{line:?}"),
                Simple::Leading {
                    lead,
                    name_end,
                    single,
                    ..
                } => {
                    let spans = crate::lang::cpp::source::lex(&line);
                    let first = &spans[0];
                    assert_eq!((first.start, first.end), (lead, name_end), "{line:?}");
                    assert!(macros.contains_key(&line[lead..name_end]), "{line:?}");
                    for s in &spans[1..] {
                        let t = &line[s.start..s.end];
                        assert!(!macros.contains_key(t), "{line:?}");
                        assert!(!matches!(s.kind, Kind::Str | Kind::Char), "{line:?}");
                    }
                    let rest = &line.as_bytes()[lead..];
                    assert!(rest.iter().all(|&c| (0x20..0x80).contains(&c)), "{line:?}");
                    assert_eq!(single, !line[lead..].contains("  "), "{line:?}");
                }
                Simple::No => {}
            }
        }
    }
}
