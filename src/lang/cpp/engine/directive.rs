//! The directives: conditionals, definitions, includes, line control.

use std::path::{Path, PathBuf};

use super::{Cond, Engine, File, MAX_INCLUDE_DEPTH, to_toks};
use crate::lang::cpp::expr;
use crate::lang::cpp::macros::{MacroKind, Problem, Tok, parse_define};
use crate::lang::cpp::source::{Kind, Logical, Span, column};
use crate::lang::diag::Diagnostic;

impl Engine {
    pub(super) fn directive(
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
                self.macros_changed += 1;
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
        // The place is made only for a warning: it shows the line, whose
        // finding is a pass over the file the first time.
        let loc = |e: &Engine| e.span_loc(f, line, &args[0]);
        if no_space {
            let loc = loc(self);
            self.warnings.push(Diagnostic::warning(
                "missing whitespace after the macro name",
                Some(loc),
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
                let loc = loc(self);
                self.warnings.push(Diagnostic::warning(msg, Some(loc)));
            }
        }
        self.define_macro(name, m);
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
        // The place is made only for an error: it shows the line, whose
        // finding is a pass over the file the first time.
        let here = |e: &Engine| Some(e.span_loc(f, line, d));
        if name.is_empty() {
            return Err(Diagnostic::error("empty filename in #include", here(self)));
        }
        if depth + 1 > MAX_INCLUDE_DEPTH {
            return Err(Diagnostic::error(
                format!(
                    "#include nested too deeply (more than {MAX_INCLUDE_DEPTH} levels) \
                     while including \"{name}\"; does a file include itself?"
                ),
                here(self),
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
            let searched = if wanted.is_absolute() && wanted.exists() {
                "it is not a regular file".to_string()
            } else if wanted.is_absolute() {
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
                here(self),
            ));
        };
        let canon = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        if self.once.contains(&canon) {
            return Ok(());
        }
        self.includes_done += 1;
        if self.includes_done > MAX_INCLUDES {
            return Err(Diagnostic::error(
                format!(
                    "more than {MAX_INCLUDES} #include directives carried out; \
                     do files include each other over and over?"
                ),
                here(self),
            ));
        }
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) => {
                return Err(Diagnostic::error(
                    format!("cannot read include file \"{}\": {e}", path.display()),
                    here(self),
                ));
            }
        };
        let shown = path.to_string_lossy().into_owned();
        let (text, warning) = crate::lang::cpp::decode_lossy(&shown, &bytes);
        self.warnings.extend(warning);
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        self.run_file(shown.into(), dir, Some(canon), text, depth + 1)
    }
}

/// Most inclusions in one run (files that include the next one twice would
/// otherwise go on for ever); far more than any scene made by hand or by a
/// program needs.
const MAX_INCLUDES: u64 = 100_000;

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
