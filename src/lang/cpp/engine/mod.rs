//! Reading files: the line loop, text lines with their macro expansion,
//! and the state shared by the directives.

mod directive;
mod fast;
mod output;

use std::collections::HashSet;
use std::path::PathBuf;
use std::rc::Rc;
use std::sync::Arc;

use super::super::diag::{Diagnostic, Location};
use super::macros::{
    Body, Expander, Feed, MAX_ARG_NESTING, MAX_EXPANSION_TOKENS, Macro, MacroKind, Macros, Pos,
    Problem, Shortcut, Tok, parse_define,
};
use super::source::{
    Cleaned, Join, Kind, Logical, Span, clean, column, is_space, lex, lex_head, lex_into, lex_rest,
    logical_at, token_at,
};
use super::table::LineTable;
use fast::{NameFilter, Simple};
use output::{Out, OutSink};

/// Deepest nesting of `#include` (a file including itself ends here).
pub(super) const MAX_INCLUDE_DEPTH: u32 = 64;
/// Output allowed beyond four times the input (each file counted once,
/// however often it is included): enough for any honest use of macros,
/// small enough to stop a runaway definition or an include bomb in time.
const BASE_OUTPUT_LIMIT: usize = 256 << 20;

/// The file being read.
struct File<'a> {
    /// Presumed name (changed by `#line`).
    name: Arc<str>,
    /// Folder searched first for `#include "..."`.
    dir: PathBuf,
    /// Canonical path, for `#pragma once`.
    path: Option<PathBuf>,
    src: u32,
    clean: &'a Cleaned<'a>,
    /// Presumed line = physical (1-based) line + delta.
    delta: i64,
    /// Physical lines that already have an output line.
    done: u32,
}

impl File<'_> {
    fn presumed(&self, phys0: u32) -> u32 {
        (phys0 as i64 + 1 + self.delta).clamp(0, u32::MAX as i64) as u32
    }
}

/// One open `#if` group.
struct Cond {
    /// The current branch is being read.
    active: bool,
    /// A branch was taken already (or the whole group is skipped).
    taken: bool,
    /// The group itself is in text being read.
    parent: bool,
    else_seen: bool,
    what: &'static str,
    line: u32,
    col: u32,
}

fn is_space_char(c: char) -> bool {
    c.is_ascii() && is_space(c as u8)
}

/// What a text line (not a directive) needs.
enum TextLine {
    /// Blanks only: no output line of its own.
    Empty,
    /// No macro name and no literal: copied as it is.
    Untouched,
    /// Anything else: cut into tokens and expanded.
    Other,
}

/// Reads `text`'s tokens as `lex` would, stopping at the first that needs
/// more than a copy.
fn scan_text_line(text: &str, macros: &Macros) -> TextLine {
    let b = text.as_bytes();
    let mut i = 0;
    let mut any = false;
    while i < b.len() {
        if is_space(b[i]) {
            i += 1;
            continue;
        }
        any = true;
        let (kind, end, _) = token_at(text, i);
        match kind {
            Kind::Ident if macros.contains_key(&text[i..end]) => return TextLine::Other,
            Kind::Str | Kind::Char => return TextLine::Other,
            _ => {}
        }
        i = end;
    }
    if any {
        TextLine::Untouched
    } else {
        TextLine::Empty
    }
}

/// The source positions of the tokens of a logical line, in order:
/// columns are counted on from the previous token, so that long lines
/// stay linear.
struct Places {
    line: u32,
    off: usize,
    col: u32,
}

impl Places {
    fn new() -> Places {
        Places {
            line: u32::MAX,
            off: 0,
            col: 1,
        }
    }

    /// The position of `s`, the token after the one asked for last.
    fn of(&mut self, line: &Logical, s: &Span, clean: &Cleaned<'_>) -> Pos {
        let (pl, off) = line.place(s.start);
        if pl != self.line || off < self.off {
            self.line = pl;
            self.off = 0;
            self.col = 1;
        }
        let text = clean.line(pl as usize);
        let off = off.min(text.len());
        self.col += column(&text[self.off..], off - self.off) - 1;
        self.off = off;
        Pos {
            line: pl,
            off: off as u32,
            col: self.col,
        }
    }
}

/// Tokens of a logical line, with their source positions.
fn to_toks(line: &Logical, spans: &[Span], clean: &Cleaned<'_>) -> Vec<Tok> {
    let mut places = Places::new();
    spans
        .iter()
        .map(|s| Tok {
            kind: s.kind,
            text: Rc::from(&line.text[s.start..s.end]),
            space: s.space,
            pos: Some(places.of(line, s, clean)),
            hide: None,
        })
        .collect()
}

/// Lines after a text line, for a macro invocation that runs on.
struct LineFeed<'a> {
    /// The physical line where the next logical line starts.
    next: usize,
    clean: &'a Cleaned<'a>,
    /// Unterminated literals met (with their quote), to warn about.
    open: Vec<(Pos, char)>,
}

impl Feed for LineFeed<'_> {
    fn more(&mut self, need_paren: bool) -> Option<Vec<Tok>> {
        let mut j = self.next;
        while j < self.clean.lines() {
            let line = logical_at(self.clean, j);
            let spans = lex(&line.text);
            let Some(first) = spans.first() else {
                j = line.last as usize + 1;
                continue;
            };
            let start = &line.text[first.start..first.end];
            if first.kind == Kind::Punct && start == "#" || (need_paren && start != "(") {
                return None;
            }
            self.next = line.last as usize + 1;
            let mut toks = to_toks(&line, &spans, self.clean);
            toks[0].space = true;
            for (s, t) in spans.iter().zip(&toks).filter(|(s, _)| s.open) {
                if let Some(p) = t.pos {
                    self.open
                        .push((p, if s.kind == Kind::Str { '"' } else { '\'' }));
                }
            }
            return Some(toks);
        }
        None
    }
}

/// The call of function-like macro `m` (`Macro::direct`) whose name is
/// `spans[name]` and whose `(` follows it, when the call ends on the line
/// and its arguments name no macro (so that their full expansion is
/// themselves) and are as many as its parameters: the index of its `)`,
/// with `args` holding each argument's tokens (a range of `spans`). None
/// for any other call: the general expansion then says what is wrong, or
/// reads the lines after.
fn direct_call(
    text: &str,
    spans: &[Span],
    name: usize,
    m: &Macro,
    macros: &Macros,
    args: &mut Vec<std::ops::Range<usize>>,
) -> Option<usize> {
    let MacroKind::Function { params, .. } = m.kind else {
        return None;
    };
    args.clear();
    let mut depth = 0usize;
    let mut start = name + 2;
    for (j, s) in spans.iter().enumerate().skip(name + 2) {
        let t = &text[s.start..s.end];
        match s.kind {
            Kind::Punct if t == ")" => {
                if depth == 0 {
                    args.push(start..j);
                    return (args.len() == params).then_some(j);
                }
                depth -= 1;
            }
            Kind::Punct if t == "(" => {
                depth += 1;
                if depth > MAX_ARG_NESTING as usize {
                    return None;
                }
            }
            Kind::Punct if t == "," && depth == 0 => {
                args.push(start..j);
                start = j + 1;
            }
            Kind::Ident if macros.contains_key(t) => return None,
            _ => {}
        }
    }
    None
}

/// The tokens the general expansion counts for a call of `m` with `args`
/// (each body token, and each argument's tokens where its parameter
/// stands).
fn call_work(m: &Macro, args: &[std::ops::Range<usize>]) -> u64 {
    m.body
        .iter()
        .map(|b| match b {
            Body::Param(p, _) => args[*p].len() as u64,
            _ => 1,
        })
        .sum()
}

/// Writes the expansion of a call that `direct_call` accepted, as
/// `Expander::expand` writes it: the body's tokens and the arguments'
/// where their parameters stand (the first of an argument with the
/// spacing of its parameter), none with a place in the source but the
/// first, which stands at the name's (`space`, `pos`).
#[allow(clippy::too_many_arguments)]
fn write_call(
    out: &mut Out,
    f: &mut File,
    text: &str,
    spans: &[Span],
    m: &Macro,
    args: &[std::ops::Range<usize>],
    space: bool,
    pos: Pos,
) -> Result<(), super::macros::Problem> {
    let mut at_name = Some(pos);
    let mut put = |out: &mut Out, t: &str, sp: bool| match at_name.take() {
        Some(p) => out.put_text(f, t, space, Some(p)),
        None => out.put_text(f, t, sp, None),
    };
    for b in &m.body {
        match b {
            Body::Tok(t) => put(out, &t.text, t.space)?,
            Body::Param(p, sp) => {
                for (j, s) in spans[args[*p].clone()].iter().enumerate() {
                    put(
                        out,
                        &text[s.start..s.end],
                        if j == 0 { *sp } else { s.space },
                    )?;
                }
            }
            _ => unreachable!("a direct macro's body is tokens and parameters"),
        }
    }
    Ok(())
}

pub(super) struct Engine {
    macros: Macros,
    out: Out,
    warnings: Vec<Diagnostic>,
    include_dirs: Vec<PathBuf>,
    once: HashSet<PathBuf>,
    /// Every file included, each once, in the order first read (for
    /// `Preprocessed::includes`).
    included: Vec<PathBuf>,
    /// Where each included file's text is in the line table.
    source_ids: std::collections::HashMap<PathBuf, u32>,
    /// `#include` directives carried out so far.
    includes_done: u64,
    cancel: crate::cancel::Cancel,
    /// Lines whose macros expand to their bodies go straight to the
    /// output (`expand_verbatim`); off only to test that against the
    /// general expansion.
    shortcuts: bool,
    /// The arguments of a call expanded straight (`direct_call`), kept
    /// from line to line.
    call_args: Vec<std::ops::Range<usize>>,
    /// Definitions and removals of macros so far: what a macro's
    /// `Shortcut` was worked out at (`Macro::shortcut`).
    macros_changed: u64,
    /// The names ever defined, for lines read without tokens (`fast`).
    names: NameFilter,
}

impl Engine {
    pub fn new(include_dirs: Vec<PathBuf>) -> Engine {
        let mut e = Engine {
            macros: Macros::default(),
            out: Out {
                text: String::new(),
                table: LineTable::default(),
                col: 1,
                cur: (u32::MAX, 0),
                prev: 0..0,
                prev_in: None,
                scratch: String::new(),
                limit: BASE_OUTPUT_LIMIT,
                offered: 0,
            },
            warnings: Vec::new(),
            include_dirs,
            once: HashSet::new(),
            included: Vec::new(),
            source_ids: std::collections::HashMap::new(),
            includes_done: 0,
            cancel: crate::cancel::Cancel::default(),
            shortcuts: true,
            call_args: Vec::new(),
            macros_changed: 0,
            names: NameFilter::default(),
        };
        e.define_macro("__FILE__".into(), Macro::builtin(MacroKind::File));
        e.define_macro("__LINE__".into(), Macro::builtin(MacroKind::Line));
        e
    }

    /// Enters (or replaces) macro `name`.
    fn define_macro(&mut self, name: Rc<str>, m: Macro) {
        self.names.add(&name);
        self.macros.insert(name, m);
        self.macros_changed += 1;
    }

    /// Every line through the general expansion.
    #[cfg(test)]
    pub fn without_shortcuts(&mut self) {
        self.shortcuts = false;
    }

    /// Work stops with an error at the next line once `cancel` is set.
    pub fn set_cancel(&mut self, cancel: crate::cancel::Cancel) {
        self.cancel = cancel;
    }

    /// Lower the output limit, to test it without writing 256 MB.
    #[cfg(test)]
    pub fn set_output_limit(&mut self, bytes: usize) {
        self.out.limit = bytes;
    }

    /// Apply `-D` and `-U`, in that order.
    pub fn command_line(&mut self, opts: &super::CppOptions) -> Result<(), Diagnostic> {
        for (name, value) in &opts.defines {
            let text = format!("{name} {value}");
            let toks: Vec<Tok> = lex(&text)
                .iter()
                .map(|s| Tok {
                    space: s.space,
                    ..Tok::new(s.kind, &text[s.start..s.end])
                })
                .collect();
            match parse_define(&toks) {
                Ok((n, m, _)) => self.define_macro(n, m),
                Err((msg, _)) => {
                    return Err(Diagnostic::error(format!("-D{name}={value}: {msg}"), None));
                }
            }
        }
        for name in &opts.undefines {
            self.macros.remove(name.as_str());
            self.macros_changed += 1;
        }
        Ok(())
    }

    pub fn run_main(&mut self, name: &str, dir: PathBuf, text: String) -> Result<(), Diagnostic> {
        // Room for output about as long as the input at once, rather than
        // copies of it as it doubles (pages not written are never touched).
        self.out.text.reserve(text.len() + text.len() / 4);
        self.run_file(name.into(), dir, None, text, 0)
    }

    /// The text (each line ending in a newline), its table, the warnings.
    /// The text (each line ending in a newline), its table, the warnings
    /// and the files included.
    pub fn finish(mut self) -> (String, LineTable, Vec<Diagnostic>, Vec<PathBuf>) {
        if self.out.table.count() > 0 {
            self.out.text.push('\n');
        }
        (self.out.text, self.out.table, self.warnings, self.included)
    }

    fn loc(&self, f: &File, phys0: u32, col: u32, len: u32) -> Location {
        Location {
            file: f.name.clone(),
            line: f.presumed(phys0),
            col,
            len: len.max(1),
            text: self.out.table.source_text(f.src, phys0 + 1),
        }
    }

    /// Location of a token of a logical line.
    fn span_loc(&self, f: &File, line: &Logical, s: &Span) -> Location {
        let (pl, off) = line.place(s.start);
        let col = column(f.clean.line(pl as usize), off);
        let len = line.text[s.start..s.end].chars().count() as u32;
        self.loc(f, pl, col, len)
    }

    /// A problem met while expanding `line`, as an error there.
    fn problem(&self, f: &File, line: &Logical, at: Option<&Span>, p: Problem) -> Diagnostic {
        let loc = match (p.pos, at) {
            (Some(pos), _) => self.loc(f, pos.line, pos.col, 1),
            (None, Some(s)) => self.span_loc(f, line, s),
            (None, None) => self.loc(f, line.first, 0, 1),
        };
        Diagnostic::error(p.msg, Some(loc))
    }

    fn take_warnings(&mut self, f: &File, line: &Logical, at: Option<&Span>, ps: Vec<Problem>) {
        for p in ps {
            let mut d = self.problem(f, line, at, p);
            d.severity = super::super::diag::Severity::Warning;
            self.warnings.push(d);
        }
    }

    fn run_file(
        &mut self,
        name: Arc<str>,
        dir: PathBuf,
        path: Option<PathBuf>,
        text: String,
        depth: u32,
    ) -> Result<(), Diagnostic> {
        // A file included again keeps the text it was first read with in
        // the line table, and adds nothing to the output allowance:
        // otherwise files that include the next one twice would raise it
        // as fast as they fill it, and grow without end.
        let known = path.as_ref().and_then(|p| self.source_ids.get(p)).copied();
        if known.is_none() {
            self.out.limit = self.out.limit.saturating_add(text.len().saturating_mul(4));
        }
        // The text is read where the line table keeps it, not copied.
        let text = Arc::new(text);
        let src = match known {
            Some(id) => id,
            None => {
                let id = self.out.table.add_source(text.clone());
                if let Some(p) = &path {
                    self.source_ids.insert(p.clone(), id);
                    self.included.push(p.clone());
                }
                id
            }
        };
        let cleaned = match clean(&text) {
            Ok(c) => c,
            Err(open) => {
                let text = self.out.table.source_text(src, open.line + 1);
                let loc = Location {
                    file: name,
                    line: open.line + 1,
                    col: open.col,
                    len: 2,
                    text,
                };
                return Err(Diagnostic::error("unterminated comment", Some(loc)));
            }
        };
        let mut f = File {
            name,
            dir,
            path,
            src,
            clean: &cleaned,
            delta: 0,
            done: 0,
        };
        let mut conds: Vec<Cond> = Vec::new();
        // The tokens of the line at hand, in one buffer for all lines.
        let mut spans = Vec::new();
        // The physical line where the next logical line starts.
        let mut i = 0;
        while i < cleaned.lines() {
            let line = &logical_at(&cleaned, i);
            i = line.last as usize + 1;
            // An include bomb or a huge file is all lines: checking each
            // ends the work within moments of an interrupt.
            if self.cancel.is_set() {
                return Err(Diagnostic::error(crate::cancel::INTERRUPTED, None));
            }
            // Most lines of a large file are text that no macro touches
            // (or skipped text): told apart without cutting them into
            // tokens first.
            let active = conds.last().is_none_or(|c| c.active);
            let text_line = !line.text.trim_start_matches(is_space_char).starts_with('#');
            if text_line {
                if !active {
                    continue;
                }
                if line.first == line.last {
                    // One pass over the bytes first; what it leaves is
                    // read by tokens.
                    match fast::scan(&line.text, &self.names, &self.macros) {
                        Simple::Empty => continue,
                        Simple::Untouched => {
                            self.copy_untouched(&mut f, line)?;
                            continue;
                        }
                        Simple::Leading {
                            lead,
                            name_end,
                            single,
                            m,
                        } if self.shortcuts => {
                            match m.shortcut(&self.macros, self.macros_changed) {
                                Shortcut::Verbatim if fast::writes_leading(m) => {
                                    fast::write_leading(
                                        &mut self.out,
                                        &mut f,
                                        &line.text,
                                        line.first,
                                        lead,
                                        name_end,
                                        single,
                                        m,
                                    )
                                    .map_err(|p| self.problem(&f, line, None, p))?;
                                    continue;
                                }
                                Shortcut::Direct => {
                                    // A call of numbers read from the
                                    // bytes, else from the tokens.
                                    let written = (fast::plain_call_args(
                                        &line.text,
                                        name_end,
                                        &mut self.call_args,
                                    ) && fast::write_plain_call(
                                        &mut self.out,
                                        &mut f,
                                        &line.text,
                                        line.first,
                                        lead,
                                        m,
                                        &self.call_args,
                                    )
                                    .map_err(|p| self.problem(&f, line, None, p))?)
                                        || fast::write_leading_call(
                                            &mut self.out,
                                            &mut f,
                                            &line.text,
                                            line.first,
                                            m,
                                            &self.macros,
                                            &mut spans,
                                            &mut self.call_args,
                                        )
                                        .map_err(|p| self.problem(&f, line, None, p))?;
                                    if written {
                                        continue;
                                    }
                                }
                                _ => {}
                            }
                        }
                        _ => {}
                    }
                    match scan_text_line(&line.text, &self.macros) {
                        TextLine::Empty => continue,
                        TextLine::Untouched => {
                            self.copy_untouched(&mut f, line)?;
                            continue;
                        }
                        TextLine::Other => {}
                    }
                }
            }
            // A text line's plain end (the numbers after a macro) is
            // lexed only if it must be.
            let unread = if text_line && self.shortcuts && line.first == line.last {
                lex_head(&line.text, &mut spans)
            } else {
                lex_into(&line.text, &mut spans);
                None
            };
            let Some(first) = spans.first() else {
                continue;
            };
            if first.kind == Kind::Punct && &line.text[first.start..first.end] == "#" {
                self.out.goto(&mut f, line.last);
                self.directive(&mut f, line, &spans, &mut conds, depth)?;
            } else if conds.last().is_none_or(|c| c.active) {
                self.text_line(&mut f, line, &mut i, &mut spans, unread)?;
            }
        }
        if let Some(c) = conds.last() {
            let loc = self.loc(&f, c.line, c.col, 1);
            return Err(Diagnostic::error(
                format!("unterminated #{}", c.what),
                Some(loc),
            ));
        }
        if cleaned.lines() > 0 {
            self.out.goto(&mut f, cleaned.lines() as u32 - 1);
        }
        Ok(())
    }

    /// A one-line text line that names no macro, written as it stands
    /// (without its trailing blanks).
    fn copy_untouched(&mut self, f: &mut File, line: &Logical) -> Result<(), Diagnostic> {
        self.out.goto(f, line.first);
        self.out.push(f.clean.line(line.first as usize).trim_end());
        self.out.check().map_err(|p| self.problem(f, line, None, p))
    }

    /// Text outside directives, in a part being read.
    fn text_line(
        &mut self,
        f: &mut File,
        line: &Logical,
        i: &mut usize,
        spans: &mut Vec<Span>,
        mut unread: Option<usize>,
    ) -> Result<(), Diagnostic> {
        let text = &*line.text;
        for s in spans.iter().filter(|s| s.open) {
            let q = if s.kind == Kind::Str { '"' } else { '\'' };
            let loc = self.span_loc(f, line, s);
            self.warnings.push(Diagnostic::warning(
                format!("missing terminating {q} character"),
                Some(loc),
            ));
        }
        let macros = &self.macros;
        let has_macro = spans
            .iter()
            .any(|s| s.kind == Kind::Ident && macros.contains_key(&text[s.start..s.end]));
        let spliced = (line.first..line.last).any(|j| f.clean.joins[j as usize] == Join::Splice);
        if !has_macro && !spliced {
            // Untouched text: copied as it is (comments already blanked).
            for j in line.first..=line.last {
                self.out.goto(f, j);
                self.out.push(f.clean.line(j as usize).trim_end());
            }
            return self.out.check().map_err(|p| self.problem(f, line, None, p));
        }
        if self.shortcuts && !spliced && self.expand_verbatim(f, line, spans, &mut unread)? {
            return Ok(());
        }
        lex_rest(text, &mut unread, spans);
        let toks = to_toks(line, spans, f.clean);
        let mut feed = LineFeed {
            next: *i,
            clean: f.clean,
            open: Vec::new(),
        };
        let mut exp = Expander::new(
            &self.macros,
            f.name.clone(),
            f.presumed(line.first),
            f.delta,
        );
        let mut sink = OutSink {
            out: &mut self.out,
            file: f,
        };
        let r = exp.expand(toks, Some(&mut feed), &mut sink);
        let warnings = std::mem::take(&mut exp.warnings);
        *i = feed.next;
        let open = feed.open;
        self.take_warnings(f, line, None, warnings);
        for (pos, q) in open {
            let loc = self.loc(f, pos.line, pos.col, 1);
            self.warnings.push(Diagnostic::warning(
                format!("missing terminating {q} character"),
                Some(loc),
            ));
        }
        r.map_err(|p| self.problem(f, line, None, p))
    }

    /// A line whose macros are all object-like ones that expand to their
    /// bodies as written (`Macro::verbatim`) or calls, whole on the line,
    /// of function-like ones whose expansion is their body with the
    /// arguments put in (`Macro::direct`, `direct_call`), expanded
    /// straight to the output: what `Expander::expand` would write, token
    /// for token, but without making a token of each word. Returns false,
    /// having done nothing, for any other line.
    fn expand_verbatim(
        &mut self,
        f: &mut File,
        line: &Logical,
        spans: &mut Vec<Span>,
        unread: &mut Option<usize>,
    ) -> Result<bool, Diagnostic> {
        let text = &*line.text;
        let macros = &self.macros;
        let macro_at = |s: &Span| match s.kind {
            Kind::Ident => macros.get(&text[s.start..s.end]),
            _ => None,
        };
        let mut args = std::mem::take(&mut self.call_args);
        // The substituted tokens the general expansion would count, and
        // the first token after the last expansion.
        let mut work = 0u64;
        let mut after_last = 0;
        let mut k = 0;
        while let Some(s) = spans.get(k) {
            k += 1;
            let Some(m) = macro_at(s) else {
                continue;
            };
            match m.shortcut(macros, self.macros_changed) {
                Shortcut::Verbatim => {
                    work += m.body.len() as u64;
                    after_last = k;
                    continue;
                }
                Shortcut::Direct => {}
                Shortcut::None => return Ok(false),
            }
            // The call's arguments may run into the plain end.
            lex_rest(text, unread, spans);
            match spans.get(k) {
                // The name alone: the general expansion looks for a `(`
                // on the lines after.
                None => return Ok(false),
                // Not a call: the name stays as it is.
                Some(n) if !(n.kind == Kind::Punct && &text[n.start..n.end] == "(") => continue,
                Some(_) => {}
            }
            let Some(close) = direct_call(text, spans, k - 1, m, macros, &mut args) else {
                return Ok(false);
            };
            work += call_work(m, &args);
            k = close + 1;
            after_last = k;
        }
        if work > MAX_EXPANSION_TOKENS {
            return Ok(false);
        }
        let r = self.write_direct(f, line, spans, after_last, &mut args, unread);
        self.call_args = args;
        r.map(|()| true)
    }

    /// Writes the line `expand_verbatim` has found it can, `after_last`
    /// being the first token after its last expansion.
    fn write_direct(
        &mut self,
        f: &mut File,
        line: &Logical,
        spans: &mut Vec<Span>,
        after_last: usize,
        args: &mut Vec<std::ops::Range<usize>>,
        unread: &mut Option<usize>,
    ) -> Result<(), Diagnostic> {
        let text = &*line.text;
        let macros = &self.macros;
        let mut places = Places::new();
        let mut k = 0;
        while let Some(&s) = spans.get(k) {
            let s = &s;
            let pos = places.of(line, s, f.clean);
            if k == after_last {
                // The first token after the last macro.
                self.out
                    .put_text(f, &text[s.start..s.end], s.space, Some(pos))
                    .map_err(|p| self.problem(f, line, None, p))?;
                let one_line = line.first == line.last;
                if self
                    .out
                    .copy_tail(text, one_line, &spans[k..], pos, *unread)
                {
                    self.out
                        .check()
                        .map_err(|p| self.problem(f, line, None, p))?;
                    return Ok(());
                }
                lex_rest(text, unread, spans);
                k += 1;
                continue;
            }
            k += 1;
            let m = match s.kind {
                Kind::Ident => macros.get(&text[s.start..s.end]),
                _ => None,
            };
            let r = match m {
                // The expansion stands where the macro's name stood.
                // The first token at the name's place, then the rest as
                // written once for every use.
                Some(m) if m.kind == MacroKind::Object => match m.body_tokens().next() {
                    Some(t) => self
                        .out
                        .put_text(f, &t.text, s.space, Some(pos))
                        .and_then(|()| {
                            let rest = m.written_rest.get_or_init(|| {
                                output::written_rest(&m.body_tokens().collect::<Vec<_>>())
                            });
                            self.out.put_rest(rest)
                        }),
                    None => Ok(()),
                },
                Some(m) if spans.get(k).is_some_and(|n| &text[n.start..n.end] == "(") => {
                    let close = direct_call(text, spans, k - 1, m, macros, args)
                        .expect("a call expand_verbatim has checked");
                    k = close + 1;
                    write_call(&mut self.out, f, text, spans, m, args, s.space, pos)
                }
                // A function-like macro's name not called, or a word.
                _ => self
                    .out
                    .put_text(f, &text[s.start..s.end], s.space, Some(pos)),
            };
            r.map_err(|p| self.problem(f, line, None, p))?;
        }
        Ok(())
    }

    /// Expand the tokens of a directive's operand (for `#if`, `#line`,
    /// computed `#include`).
    fn expand_operand(
        &mut self,
        f: &File,
        line: &Logical,
        at: &Span,
        toks: Vec<Tok>,
        in_if: bool,
    ) -> Result<Vec<Tok>, Diagnostic> {
        let mut exp = Expander::new(
            &self.macros,
            f.name.clone(),
            f.presumed(line.first),
            f.delta,
        );
        exp.in_if = in_if;
        let mut out = Vec::new();
        let r = exp.expand(toks, None, &mut out);
        let warnings = std::mem::take(&mut exp.warnings);
        self.take_warnings(f, line, Some(at), warnings);
        r.map_err(|p| self.problem(f, line, Some(at), p))?;
        Ok(out)
    }
}
