//! Directives, includes and the output with its line table.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;

use super::super::diag::{Diagnostic, Location};
use super::expr;
use super::macros::{
    Expander, Feed, Macro, MacroKind, Macros, Pos, Problem, Sink, Tok, parse_define,
};
use super::source::{
    Cleaned, Join, Kind, Logical, Span, clean, column, is_space, lex, logical_lines, token_at,
};
use super::table::LineTable;

/// Deepest nesting of `#include` (a file including itself ends here).
pub(super) const MAX_INCLUDE_DEPTH: u32 = 64;
/// Output allowed beyond four times the input read: enough for any honest
/// use of macros, small enough to stop a runaway definition in time.
const BASE_OUTPUT_LIMIT: usize = 256 << 20;

/// The output text and its line table, built line by line.
struct Out {
    text: String,
    table: LineTable,
    /// Column (1-based, in characters) where the next character goes.
    col: u32,
    /// The current output line's source and physical line.
    cur: (u32, u32),
    /// The last token written on the current line, to avoid gluing the next
    /// one onto it.
    prev: String,
    scratch: String,
    limit: usize,
}

/// The file being read.
struct File<'a> {
    /// Presumed name (changed by `#line`).
    name: Arc<str>,
    /// Folder searched first for `#include "..."`.
    dir: PathBuf,
    /// Canonical path, for `#pragma once`.
    path: Option<PathBuf>,
    src: u32,
    clean: &'a Cleaned,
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
    fn new_line(&mut self, name: &Arc<str>, line: u32, src: u32, phys: u32) {
        if self.table.count() > 0 {
            self.text.push('\n');
        }
        self.table.push(name, line, src, phys);
        self.col = 1;
        self.cur = (src, phys);
        self.prev.clear();
    }

    /// Give output lines to the file's physical lines up to `phys0`.
    fn goto(&mut self, f: &mut File, phys0: u32) {
        while f.done <= phys0 {
            f.done += 1;
            let presumed = (f.done as i64 + f.delta).clamp(0, u32::MAX as i64) as u32;
            self.new_line(&f.name, presumed, f.src, f.done);
        }
    }

    fn push(&mut self, s: &str) {
        self.text.push_str(s);
        self.col += if s.is_ascii() {
            s.len() as u32
        } else {
            s.chars().count() as u32
        };
    }

    fn check(&self) -> Result<(), Problem> {
        if self.text.len() > self.limit {
            return Err(output_too_large(self.limit));
        }
        Ok(())
    }

    /// Would `next` written right after the previous token read as
    /// something else?
    fn glues(&mut self, next: &str) -> bool {
        let prev = &self.prev;
        if prev.is_empty() || next.is_empty() {
            return false;
        }
        if prev.ends_with('/') && (next.starts_with('/') || next.starts_with('*')) {
            return true;
        }
        if token_at(prev, 0).1 != prev.len() {
            return false;
        }
        self.scratch.clear();
        self.scratch.push_str(prev);
        self.scratch.push_str(next);
        token_at(&self.scratch, 0).1 > prev.len()
    }

    /// Write a token: source tokens go back to their line and, when space
    /// precedes them, their column; others follow with the spacing they
    /// had.
    fn put(&mut self, f: &mut File, t: &Tok) -> Result<(), Problem> {
        let mut padded = false;
        if let Some(p) = t.pos {
            if p.line >= f.done {
                self.goto(f, p.line);
            }
            if self.col < p.col && (t.space || self.col == 1) && self.cur == (f.src, p.line + 1) {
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
        if !padded && self.col > 1 && (t.space || self.glues(&t.text)) {
            self.push(" ");
        }
        self.push(&t.text);
        self.prev.clear();
        self.prev.push_str(&t.text);
        self.check()
    }
}

/// The expansion of a text line goes straight to the output.
struct OutSink<'o, 'f, 'a> {
    out: &'o mut Out,
    file: &'f mut File<'a>,
}

impl Sink for OutSink<'_, '_, '_> {
    fn put(&mut self, t: Tok) -> Result<(), Problem> {
        self.out.put(self.file, &t)
    }
}

/// Tokens of a logical line, with their source positions.
fn to_toks(line: &Logical, spans: &[Span], clean: &Cleaned) -> Vec<Tok> {
    let mut out = Vec::with_capacity(spans.len());
    // Columns are counted incrementally so long lines stay linear.
    let (mut at_line, mut at_off, mut at_col) = (u32::MAX, 0usize, 1u32);
    for s in spans {
        let (pl, off) = line.place(s.start);
        if pl != at_line || off < at_off {
            at_line = pl;
            at_off = 0;
            at_col = 1;
        }
        let text = clean.line(pl as usize);
        let off = off.min(text.len());
        at_col += column(&text[at_off..], off - at_off) - 1;
        at_off = off;
        out.push(Tok {
            kind: s.kind,
            text: Rc::from(&line.text[s.start..s.end]),
            space: s.space,
            pos: Some(Pos {
                line: pl,
                off: off as u32,
                col: at_col,
            }),
            hide: None,
        });
    }
    out
}

/// Lines after a text line, for a macro invocation that runs on.
struct LineFeed<'l, 'a> {
    lines: &'l [Logical<'a>],
    next: usize,
    clean: &'a Cleaned,
    /// Unterminated literals met (with their quote), to warn about.
    open: Vec<(Pos, char)>,
}

impl Feed for LineFeed<'_, '_> {
    fn more(&mut self, need_paren: bool) -> Option<Vec<Tok>> {
        let mut j = self.next;
        while let Some(line) = self.lines.get(j) {
            let spans = lex(&line.text);
            let Some(first) = spans.first() else {
                j += 1;
                continue;
            };
            let start = &line.text[first.start..first.end];
            if first.kind == Kind::Punct && start == "#" || (need_paren && start != "(") {
                return None;
            }
            self.next = j + 1;
            let mut toks = to_toks(line, &spans, self.clean);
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

pub(super) struct Engine {
    macros: Macros,
    out: Out,
    warnings: Vec<Diagnostic>,
    include_dirs: Vec<PathBuf>,
    once: HashSet<PathBuf>,
}

impl Engine {
    pub fn new(include_dirs: Vec<PathBuf>) -> Engine {
        let mut macros = Macros::default();
        macros.insert("__FILE__".into(), Macro::builtin(MacroKind::File));
        macros.insert("__LINE__".into(), Macro::builtin(MacroKind::Line));
        Engine {
            macros,
            out: Out {
                text: String::new(),
                table: LineTable::default(),
                col: 1,
                cur: (u32::MAX, 0),
                prev: String::new(),
                scratch: String::new(),
                limit: BASE_OUTPUT_LIMIT,
            },
            warnings: Vec::new(),
            include_dirs,
            once: HashSet::new(),
        }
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
                Ok((n, m, _)) => {
                    self.macros.insert(n, m);
                }
                Err((msg, _)) => {
                    return Err(Diagnostic::error(format!("-D{name}={value}: {msg}"), None));
                }
            }
        }
        for name in &opts.undefines {
            self.macros.remove(name.as_str());
        }
        Ok(())
    }

    pub fn run_main(&mut self, name: &str, dir: PathBuf, text: String) -> Result<(), Diagnostic> {
        self.run_file(name.into(), dir, None, text, 0)
    }

    /// The text (each line ending in a newline), its table, the warnings.
    pub fn finish(mut self) -> (String, LineTable, Vec<Diagnostic>) {
        if self.out.table.count() > 0 {
            self.out.text.push('\n');
        }
        (self.out.text, self.out.table, self.warnings)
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
        self.out.limit = self.out.limit.saturating_add(text.len().saturating_mul(4));
        let cleaned = clean(&text);
        let src = self.out.table.add_source(text);
        let cleaned = match cleaned {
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
        let lines = logical_lines(&cleaned);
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
        let mut i = 0;
        while let Some(line) = lines.get(i) {
            i += 1;
            let spans = lex(&line.text);
            let Some(first) = spans.first() else {
                continue;
            };
            if first.kind == Kind::Punct && &line.text[first.start..first.end] == "#" {
                self.out.goto(&mut f, line.last);
                self.directive(&mut f, line, &spans, &mut conds, depth)?;
            } else if conds.last().is_none_or(|c| c.active) {
                self.text_line(&mut f, &lines, &mut i, &spans)?;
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

    /// Text outside directives, in a part being read.
    fn text_line(
        &mut self,
        f: &mut File,
        lines: &[Logical],
        i: &mut usize,
        spans: &[Span],
    ) -> Result<(), Diagnostic> {
        let line = &lines[*i - 1];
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
        let toks = to_toks(line, spans, f.clean);
        let mut feed = LineFeed {
            lines,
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

    fn directive(
        &mut self,
        f: &mut File,
        line: &Logical,
        spans: &[Span],
        conds: &mut Vec<Cond>,
        depth: u32,
    ) -> Result<(), Diagnostic> {
        let text = &*line.text;
        let active = conds.last().is_none_or(|c| c.active);
        // `#` alone is the null directive.
        let Some(d) = spans.get(1) else {
            return Ok(());
        };
        let word = &text[d.start..d.end];
        let args = &spans[2..];
        let err = |e: &Engine, at: &Span, msg: String| {
            Err(Diagnostic::error(msg, Some(e.span_loc(f, line, at))))
        };
        if d.kind == Kind::Number {
            // A `# 12 "file" 1` line marker, as cpp writes them.
            return if active {
                self.line_directive(f, line, &spans[1..], d, "#")
            } else {
                Ok(())
            };
        }
        if d.kind != Kind::Ident {
            if !active {
                return Ok(());
            }
            return err(self, d, format!("invalid preprocessing directive #{word}"));
        }
        match word {
            "if" | "ifdef" | "ifndef" => {
                let what = match word {
                    "if" => "if",
                    "ifdef" => "ifdef",
                    _ => "ifndef",
                };
                let hash = &spans[0];
                let (pl, off) = line.place(hash.start);
                let col = column(f.clean.line(pl as usize), off);
                let v = if !active {
                    false
                } else if what == "if" {
                    self.eval_if(f, line, d, args)?
                } else {
                    let name = self.macro_name(f, line, d, args, word)?;
                    self.macros.contains_key(name) == (what == "ifdef")
                };
                conds.push(Cond {
                    active: v,
                    taken: v || !active,
                    parent: active,
                    else_seen: false,
                    what,
                    line: pl,
                    col,
                });
            }
            "elif" => {
                let Some(c) = conds.last() else {
                    return err(self, d, "#elif without #if".into());
                };
                if c.else_seen {
                    return err(self, d, "#elif after #else".into());
                }
                let v = if c.parent && !c.taken {
                    self.eval_if(f, line, d, args)?
                } else {
                    false
                };
                if let Some(c) = conds.last_mut() {
                    c.active = v;
                    c.taken |= v;
                }
            }
            "else" | "endif" => {
                let Some(c) = conds.last_mut() else {
                    return err(self, d, format!("#{word} without #if"));
                };
                let parent = c.parent;
                if word == "else" {
                    if c.else_seen {
                        return err(self, d, "#else after #else".into());
                    }
                    c.else_seen = true;
                    c.active = c.parent && !c.taken;
                    c.taken = true;
                } else {
                    conds.pop();
                }
                if parent && !args.is_empty() {
                    self.extra_tokens(f, line, &args[0], word);
                }
            }
            _ if !active => {}
            "define" => self.define(f, line, d, args)?,
            "undef" => {
                let name = self.macro_name(f, line, d, args, word)?;
                if matches!(
                    self.macros.get(name).map(|m| m.kind),
                    Some(MacroKind::File | MacroKind::Line)
                ) {
                    let loc = self.span_loc(f, line, &args[0]);
                    self.warnings.push(Diagnostic::warning(
                        format!("undefining \"{name}\""),
                        Some(loc),
                    ));
                }
                self.macros.remove(name);
            }
            "include" => self.include(f, line, d, args, depth)?,
            "line" => self.line_directive(f, line, args, d, "#line")?,
            "error" => {
                let msg = text[d.end..].trim();
                return Err(Diagnostic::error(
                    format!("#error {msg}"),
                    Some(self.span_loc(f, line, &spans[0])),
                ));
            }
            "warning" => {
                let msg = text[d.end..].trim();
                let loc = self.span_loc(f, line, &spans[0]);
                self.warnings
                    .push(Diagnostic::warning(format!("#warning {msg}"), Some(loc)));
            }
            "pragma" => {
                let once = args.len() == 1 && &text[args[0].start..args[0].end] == "once";
                if let (true, Some(p)) = (once, &f.path) {
                    self.once.insert(p.clone());
                }
            }
            "ident" | "sccs" => {}
            _ => return err(self, d, format!("invalid preprocessing directive #{word}")),
        }
        Ok(())
    }

    fn extra_tokens(&mut self, f: &File, line: &Logical, at: &Span, word: &str) {
        let loc = self.span_loc(f, line, at);
        self.warnings.push(Diagnostic::warning(
            format!("extra tokens at end of #{word} directive"),
            Some(loc),
        ));
    }

    /// The identifier operand of `#ifdef`, `#ifndef`, `#undef`.
    fn macro_name<'t>(
        &mut self,
        f: &File,
        line: &'t Logical,
        d: &Span,
        args: &[Span],
        word: &str,
    ) -> Result<&'t str, Diagnostic> {
        let Some(a) = args.first() else {
            let loc = self.span_loc(f, line, d);
            return Err(Diagnostic::error(
                format!("no macro name given in #{word} directive"),
                Some(loc),
            ));
        };
        if a.kind != Kind::Ident {
            let loc = self.span_loc(f, line, a);
            return Err(Diagnostic::error(
                "macro names must be identifiers",
                Some(loc),
            ));
        }
        if let Some(extra) = args.get(1) {
            self.extra_tokens(f, line, extra, word);
        }
        Ok(&line.text[a.start..a.end])
    }

    fn define(
        &mut self,
        f: &File,
        line: &Logical,
        d: &Span,
        args: &[Span],
    ) -> Result<(), Diagnostic> {
        let toks = to_toks(line, args, f.clean);
        let (name, m, no_space) = match parse_define(&toks) {
            Ok(r) => r,
            Err((msg, k)) => {
                let loc = match args.get(k) {
                    Some(s) => self.span_loc(f, line, s),
                    None => self.span_loc(f, line, d),
                };
                return Err(Diagnostic::error(msg, Some(loc)));
            }
        };
        let loc = self.span_loc(f, line, &args[0]);
        if no_space {
            self.warnings.push(Diagnostic::warning(
                "missing whitespace after the macro name",
                Some(loc.clone()),
            ));
        }
        if let Some(old) = self.macros.get(&name) {
            let msg = match old.kind {
                MacroKind::File | MacroKind::Line => {
                    Some(format!("redefining builtin macro \"{name}\""))
                }
                _ if !old.same_as(&m) => Some(format!("\"{name}\" redefined")),
                _ => None,
            };
            if let Some(msg) = msg {
                self.warnings.push(Diagnostic::warning(msg, Some(loc)));
            }
        }
        self.macros.insert(name, m);
        Ok(())
    }

    /// Replace `defined X` and `defined(X)` by 1 or 0.
    fn replace_defined(&self, toks: Vec<Tok>) -> Result<Vec<Tok>, Problem> {
        let mut out = Vec::with_capacity(toks.len());
        let mut it = toks.into_iter().peekable();
        while let Some(t) = it.next() {
            if t.kind != Kind::Ident || &*t.text != "defined" {
                out.push(t);
                continue;
            }
            let paren = it.next_if(|n| n.is("(")).is_some();
            let Some(name) = it.next().filter(|n| n.kind == Kind::Ident) else {
                return Err(Problem {
                    msg: "operator \"defined\" requires an identifier".into(),
                    pos: t.pos,
                });
            };
            if paren && it.next_if(|n| n.is(")")).is_none() {
                return Err(Problem {
                    msg: "missing ')' after \"defined\"".into(),
                    pos: t.pos,
                });
            }
            let yes = self.macros.contains_key(&*name.text);
            out.push(Tok {
                space: t.space,
                pos: t.pos,
                ..Tok::new(Kind::Number, if yes { "1" } else { "0" })
            });
        }
        Ok(out)
    }

    fn eval_if(
        &mut self,
        f: &File,
        line: &Logical,
        d: &Span,
        args: &[Span],
    ) -> Result<bool, Diagnostic> {
        let toks = to_toks(line, args, f.clean);
        let toks = self
            .replace_defined(toks)
            .map_err(|p| self.problem(f, line, Some(d), p))?;
        let toks = self.expand_operand(f, line, d, toks, true)?;
        // `defined` produced by a macro is honoured too, as GCC does.
        let toks = self
            .replace_defined(toks)
            .map_err(|p| self.problem(f, line, Some(d), p))?;
        if toks.is_empty() {
            let msg = format!("#{} with no expression", &line.text[d.start..d.end]);
            return Err(Diagnostic::error(msg, Some(self.span_loc(f, line, d))));
        }
        expr::eval(&toks)
            .map(|v| v.v != 0)
            .map_err(|p| self.problem(f, line, Some(d), p))
    }

    /// `#line N ["file"]` (operands macro-expanded) or `# N "file" flags`.
    fn line_directive(
        &mut self,
        f: &mut File,
        line: &Logical,
        args: &[Span],
        d: &Span,
        what: &str,
    ) -> Result<(), Diagnostic> {
        let mut toks = to_toks(line, args, f.clean);
        if what == "#line" {
            toks = self.expand_operand(f, line, d, toks, false)?;
        }
        let bad = |e: &Engine, t: Option<&Tok>, msg: String| {
            let loc = match t.and_then(|t| t.pos) {
                Some(p) => e.loc(
                    f,
                    p.line,
                    p.col,
                    t.map_or(1, |t| t.text.chars().count() as u32),
                ),
                None => e.span_loc(f, line, d),
            };
            Err(Diagnostic::error(msg, Some(loc)))
        };
        let Some(n) = toks.first() else {
            return bad(self, None, format!("{what} requires a line number"));
        };
        let number =
            (n.kind == Kind::Number && n.text.bytes().all(|b| b.is_ascii_digit())).then(|| {
                n.text
                    .parse::<u64>()
                    .unwrap_or(u64::MAX)
                    .min(u32::MAX as u64)
            });
        let Some(number) = number else {
            return bad(
                self,
                Some(n),
                format!("\"{}\" after {what} is not a positive integer", n.text),
            );
        };
        let mut name = None;
        if let Some(s) = toks.get(1) {
            if s.kind != Kind::Str || !s.text.starts_with('"') || s.text.len() < 2 {
                return bad(self, Some(s), format!("invalid filename \"{}\"", s.text));
            }
            name = Some(unescape(&s.text[1..s.text.len() - 1]));
        }
        let extra = toks
            .iter()
            .skip(2)
            .find(|t| what == "#line" || t.kind != Kind::Number);
        if let Some(t) = extra {
            let loc = t.pos.map(|p| self.loc(f, p.line, p.col, 1));
            self.warnings.push(Diagnostic::warning(
                format!("extra tokens at end of {what} directive"),
                loc,
            ));
        }
        // The line after this directive is line `number`.
        f.delta = number as i64 - (line.last as i64 + 2);
        if let Some(name) = name {
            f.name = name.into();
        }
        Ok(())
    }

    /// The file named by `#include`: its name and whether it was `<...>`.
    fn include_name(
        &mut self,
        f: &File,
        line: &Logical,
        d: &Span,
        args: &[Span],
    ) -> Result<(String, bool), Diagnostic> {
        let expects = "#include expects \"FILENAME\" or <FILENAME>";
        let Some(first) = args.first() else {
            return Err(Diagnostic::error(expects, Some(self.span_loc(f, line, d))));
        };
        let rest = &line.text[first.start..];
        if rest.starts_with('"') {
            if first.open {
                let loc = self.span_loc(f, line, first);
                return Err(Diagnostic::error(
                    "missing terminating \" character",
                    Some(loc),
                ));
            }
            if let Some(extra) = args.get(1) {
                self.extra_tokens(f, line, extra, "include");
            }
            return Ok((line.text[first.start + 1..first.end - 1].to_string(), false));
        }
        if let Some(inner) = rest.strip_prefix('<') {
            let Some(close) = inner.find('>') else {
                let loc = self.span_loc(f, line, first);
                return Err(Diagnostic::error(
                    "missing terminating > character",
                    Some(loc),
                ));
            };
            if !inner[close + 1..].trim().is_empty() {
                let loc = self.span_loc(f, line, first);
                self.warnings.push(Diagnostic::warning(
                    "extra tokens at end of #include directive",
                    Some(loc),
                ));
            }
            return Ok((inner[..close].to_string(), true));
        }
        // A computed include: expand, then read a string or <...>.
        let toks = to_toks(line, args, f.clean);
        let toks = self.expand_operand(f, line, d, toks, false)?;
        match toks.first() {
            Some(t) if t.kind == Kind::Str && t.text.starts_with('"') && t.text.len() >= 2 => {
                Ok((t.text[1..t.text.len() - 1].to_string(), false))
            }
            Some(t) if t.is("<") => {
                let mut name = String::new();
                for (k, t) in toks.iter().enumerate().skip(1) {
                    if t.is(">") {
                        return Ok((name, true));
                    }
                    if k > 1 && t.space {
                        name.push(' ');
                    }
                    name.push_str(&t.text);
                }
                let loc = self.span_loc(f, line, first);
                Err(Diagnostic::error(
                    "missing terminating > character",
                    Some(loc),
                ))
            }
            _ => Err(Diagnostic::error(
                expects,
                Some(self.span_loc(f, line, first)),
            )),
        }
    }

    fn include(
        &mut self,
        f: &File,
        line: &Logical,
        d: &Span,
        args: &[Span],
        depth: u32,
    ) -> Result<(), Diagnostic> {
        let (name, angle) = self.include_name(f, line, d, args)?;
        let here = self.span_loc(f, line, d);
        if name.is_empty() {
            return Err(Diagnostic::error("empty filename in #include", Some(here)));
        }
        if depth + 1 > MAX_INCLUDE_DEPTH {
            return Err(Diagnostic::error(
                format!(
                    "#include nested too deeply (more than {MAX_INCLUDE_DEPTH} levels) \
                     while including \"{name}\"; does a file include itself?"
                ),
                Some(here),
            ));
        }
        let mut dirs: Vec<PathBuf> = Vec::new();
        if !angle {
            dirs.push(f.dir.clone());
        }
        dirs.extend(self.include_dirs.iter().cloned());
        let wanted = Path::new(&name);
        let found = if wanted.is_absolute() {
            Some(wanted.to_path_buf()).filter(|p| p.is_file())
        } else {
            dirs.iter().map(|d| d.join(wanted)).find(|p| p.is_file())
        };
        let Some(path) = found else {
            let searched = if wanted.is_absolute() {
                "the file does not exist".to_string()
            } else if dirs.is_empty() {
                "no folders to search: <...> looks only in -I folders".to_string()
            } else {
                let list: Vec<String> = dirs
                    .iter()
                    .map(|d| match d.as_os_str().is_empty() {
                        true => ".".to_string(),
                        false => d.display().to_string(),
                    })
                    .collect();
                format!("searched {}", list.join(", "))
            };
            return Err(Diagnostic::error(
                format!("cannot find include file \"{name}\" ({searched})"),
                Some(here),
            ));
        };
        let canon = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        if self.once.contains(&canon) {
            return Ok(());
        }
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) => {
                return Err(Diagnostic::error(
                    format!("cannot read include file \"{}\": {e}", path.display()),
                    Some(here),
                ));
            }
        };
        let shown = path.to_string_lossy().into_owned();
        let (text, warning) = super::decode_lossy(&shown, &bytes);
        self.warnings.extend(warning);
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        self.run_file(shown.into(), dir, Some(canon), text, depth + 1)
    }
}

/// The file name of a line marker: `\\` and `\"` (and other escaped
/// characters) stand for themselves.
fn unescape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            if let Some(n) = chars.next() {
                out.push(n);
            }
        } else {
            out.push(c);
        }
    }
    out
}
