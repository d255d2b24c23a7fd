//! Macro definitions and their expansion.
//!
//! Expansion follows Prosser's algorithm as the C standard describes it:
//! every token carries a "hide set" of the macros whose expansion produced
//! it, and a name is never expanded again inside its own expansion (cpp's
//! "blue paint"). Arguments are fully expanded before substitution unless
//! they are operands of `#` or `##`, and the result is rescanned together
//! with the rest of the input.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::rc::Rc;
use std::sync::Arc;

use super::source::{Kind, token_at};

/// Substituted tokens allowed while expanding one logical line: a
/// runaway (exponential) definition chain stops here instead of eating
/// the machine.
pub(super) const MAX_EXPANSION_TOKENS: u64 = 4_000_000;
/// Bytes of a pasted or stringized token that weigh as much as one token
/// against that limit.
const BYTES_PER_TOKEN: u64 = 8;
/// Nesting of macro invocations inside arguments (each level recurses).
pub(super) const MAX_ARG_NESTING: u32 = 100;

/// Where a token came from in the file being read: physical line (0-based),
/// byte offset in the blanked line, and 1-based character column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Pos {
    pub line: u32,
    pub off: u32,
    pub col: u32,
}

/// Names of the macros a token must not expand again, as a shared list:
/// adding a name (once per expansion) is then O(1), and the sets stay
/// short (bounded by the nesting of expansions).
pub(super) type Hide = Option<Rc<HideNode>>;

#[derive(Debug)]
pub(super) struct HideNode {
    name: Rc<str>,
    next: Hide,
}

fn hide_iter(h: &Hide) -> impl Iterator<Item = &Rc<str>> {
    std::iter::successors(h.as_deref(), |n| n.next.as_deref()).map(|n| &n.name)
}

/// Names in hide sets are always the macro table's own keys, and the table
/// does not change while a line is expanded, so identity is enough.
fn hide_has(h: &Hide, name: &Rc<str>) -> bool {
    let mut at = h.as_deref();
    while let Some(n) = at {
        if Rc::ptr_eq(&n.name, name) {
            return true;
        }
        at = n.next.as_deref();
    }
    false
}

fn hide_add(h: &Hide, name: &Rc<str>) -> Hide {
    if hide_has(h, name) {
        return h.clone();
    }
    hide_push(h, name)
}

/// Add a name known not to be in the set.
fn hide_push(h: &Hide, name: &Rc<str>) -> Hide {
    Some(Rc::new(HideNode {
        name: name.clone(),
        next: h.clone(),
    }))
}

fn hide_union(a: &Hide, b: &Hide) -> Hide {
    match (a, b) {
        (None, x) | (x, None) => x.clone(),
        (Some(x), Some(y)) if Rc::ptr_eq(x, y) => a.clone(),
        _ => hide_iter(a).fold(b.clone(), |acc, n| hide_add(&acc, n)),
    }
}

fn hide_inter(a: &Hide, b: &Hide) -> Hide {
    hide_iter(a)
        .filter(|n| hide_has(b, n))
        .fold(None, |acc, n| hide_add(&acc, n))
}

#[derive(Clone, Debug)]
pub(super) struct Tok {
    pub kind: Kind,
    pub text: Rc<str>,
    /// Whitespace precedes it.
    pub space: bool,
    /// Set for tokens read directly from the source, not produced by an
    /// expansion; the output keeps these at their original columns.
    pub pos: Option<Pos>,
    pub hide: Hide,
}

impl Tok {
    pub fn new(kind: Kind, text: &str) -> Tok {
        Tok {
            kind,
            text: text.into(),
            space: false,
            pos: None,
            hide: None,
        }
    }
    pub fn is(&self, punct: &str) -> bool {
        self.kind == Kind::Punct && &*self.text == punct
    }
}

#[derive(Clone, Debug, PartialEq)]
pub(super) enum Body {
    Tok(Tok),
    /// A parameter, with the whitespace flag of its use.
    Param(usize, bool),
    /// `#param`, with the whitespace flag of the `#`.
    Stringize(usize, bool),
    Paste,
}

impl PartialEq for Tok {
    fn eq(&self, o: &Tok) -> bool {
        self.kind == o.kind && self.text == o.text && self.space == o.space
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum MacroKind {
    Object,
    Function { params: usize, variadic: bool },
    File,
    Line,
}

#[derive(Clone, Debug)]
pub(super) struct Macro {
    pub kind: MacroKind,
    pub params: Vec<Rc<str>>,
    pub body: Vec<Body>,
    has_paste: bool,
    /// For a `verbatim` macro, its body after the first token as the
    /// output writes it (each token after a space where one comes before
    /// it or where it would run on into the one before), and the length
    /// of its last token: made once, at its first use, by the engine.
    pub written_rest: std::cell::OnceCell<(String, usize)>,
    /// `shortcut`'s answer and the count of changes to the macro table
    /// it was worked out at.
    shortcut_memo: std::cell::Cell<Option<(u64, Shortcut)>>,
}

/// How a line may expand a macro without the general expansion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Shortcut {
    /// `Macro::verbatim`.
    Verbatim,
    /// `Macro::direct`.
    Direct,
    None,
}

impl Macro {
    pub fn builtin(kind: MacroKind) -> Macro {
        Macro {
            kind,
            params: Vec::new(),
            body: Vec::new(),
            has_paste: false,
            written_rest: std::cell::OnceCell::new(),
            shortcut_memo: std::cell::Cell::new(None),
        }
    }
    /// Whether this is an object-like macro whose expansion is its body
    /// as written: nothing pasted, and no name in it that is a macro, so
    /// that rescanning it (with what follows) expands nothing.
    pub fn verbatim(&self, macros: &Macros) -> bool {
        self.kind == MacroKind::Object
            && !self.has_paste
            && self.body.iter().all(|b| match b {
                Body::Tok(t) => t.kind != Kind::Ident || !macros.contains_key(&*t.text),
                _ => false,
            })
    }

    /// Whether this is a function-like macro, of a fixed number of
    /// parameters, whose body is tokens and parameters only (no `#`, no
    /// `##`) and names no macro: called with arguments that name none
    /// either, its expansion is its body with the arguments put in, and
    /// rescanning that expands nothing.
    pub fn direct(&self, macros: &Macros) -> bool {
        matches!(self.kind, MacroKind::Function { params, variadic: false } if params > 0)
            && !self.has_paste
            && self.body.iter().all(|b| match b {
                Body::Tok(t) => t.kind != Kind::Ident || !macros.contains_key(&*t.text),
                Body::Param(..) => true,
                _ => false,
            })
    }

    /// `verbatim` or `direct`, worked out again only when the macro table
    /// has changed (`changes` counts its changes): every use of a macro
    /// asks, and the answer looks up each name of its body.
    pub fn shortcut(&self, macros: &Macros, changes: u64) -> Shortcut {
        if let Some((at, s)) = self.shortcut_memo.get()
            && at == changes
        {
            return s;
        }
        let s = if self.verbatim(macros) {
            Shortcut::Verbatim
        } else if self.direct(macros) {
            Shortcut::Direct
        } else {
            Shortcut::None
        };
        self.shortcut_memo.set(Some((changes, s)));
        s
    }

    /// The tokens of a body made of tokens only (`verbatim`).
    pub fn body_tokens(&self) -> impl Iterator<Item = &Tok> {
        self.body.iter().filter_map(|b| match b {
            Body::Tok(t) => Some(t),
            _ => None,
        })
    }

    /// Same definition in the sense of C's redefinition rule.
    pub fn same_as(&self, o: &Macro) -> bool {
        self.kind == o.kind && self.params == o.params && self.body == o.body
    }
}

/// A cheap FNV-1a hasher: every identifier of the input is looked up.
#[derive(Default)]
pub(super) struct Fnv(u64);

impl Hasher for Fnv {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        let mut h = if self.0 == 0 {
            0xcbf2_9ce4_8422_2325
        } else {
            self.0
        };
        for &b in bytes {
            h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
        self.0 = h;
    }
}

pub(super) type Macros = HashMap<Rc<str>, Macro, BuildHasherDefault<Fnv>>;

/// A problem, with the token it concerns when that has a source position.
#[derive(Debug)]
pub(super) struct Problem {
    pub msg: String,
    pub pos: Option<Pos>,
}

fn problem(msg: impl Into<String>, pos: Option<Pos>) -> Problem {
    Problem {
        msg: msg.into(),
        pos,
    }
}

/// Parse what follows `#define`. Errors name the offending token's index.
/// The flag in the result asks for a "missing whitespace" warning.
pub(super) fn parse_define(toks: &[Tok]) -> Result<(Rc<str>, Macro, bool), (String, usize)> {
    let Some(name) = toks.first() else {
        return Err(("no macro name given in #define directive".into(), 0));
    };
    if name.kind != Kind::Ident {
        return Err(("macro names must be identifiers".into(), 0));
    }
    if &*name.text == "defined" {
        return Err(("\"defined\" cannot be used as a macro name".into(), 0));
    }
    let mut i = 1;
    let mut params: Vec<Rc<str>> = Vec::new();
    let mut kind = MacroKind::Object;
    let mut no_space = false;
    if toks.get(1).is_some_and(|t| t.is("(") && !t.space) {
        i = 2;
        let mut variadic = false;
        loop {
            let Some(t) = toks.get(i) else {
                return Err(("missing ')' in macro parameter list".into(), i - 1));
            };
            i += 1;
            if t.is(")") && (params.is_empty() || variadic) {
                break;
            }
            if variadic {
                return Err(("expected ')' after \"...\"".into(), i - 1));
            }
            if t.is("...") {
                params.push("__VA_ARGS__".into());
                variadic = true;
            } else if t.kind == Kind::Ident {
                if params.contains(&t.text) {
                    return Err((format!("duplicate macro parameter \"{}\"", t.text), i - 1));
                }
                params.push(t.text.clone());
                if toks.get(i).is_some_and(|t| t.is("...")) {
                    variadic = true;
                    i += 1;
                }
            } else {
                return Err(("expected parameter name".into(), i - 1));
            }
            match toks.get(i) {
                Some(t) if t.is(")") => {
                    i += 1;
                    break;
                }
                Some(t) if t.is(",") && !variadic => i += 1,
                Some(_) if variadic => return Err(("expected ')' after \"...\"".into(), i)),
                Some(_) => return Err(("expected ',' or ')' in parameter list".into(), i)),
                None => return Err(("missing ')' in macro parameter list".into(), i - 1)),
            }
        }
        kind = MacroKind::Function {
            params: params.len(),
            variadic,
        };
    } else if toks.get(1).is_some_and(|t| !t.space) {
        no_space = true;
    }
    let function = matches!(kind, MacroKind::Function { .. });
    let mut body = Vec::new();
    let rest = &toks[i.min(toks.len())..];
    let mut k = 0;
    while k < rest.len() {
        let t = &rest[k];
        let param = |t: &Tok| {
            (t.kind == Kind::Ident)
                .then(|| params.iter().position(|p| *p == t.text))
                .flatten()
        };
        let space = k > 0 && t.space;
        if t.is("##") {
            if k == 0 || k + 1 == rest.len() {
                return Err((
                    "'##' cannot appear at either end of a macro expansion".into(),
                    i + k,
                ));
            }
            body.push(Body::Paste);
        } else if function && t.is("#") {
            match rest.get(k + 1).and_then(param) {
                Some(p) => {
                    body.push(Body::Stringize(p, space));
                    k += 1;
                }
                None => {
                    return Err(("'#' is not followed by a macro parameter".into(), i + k));
                }
            }
        } else if let Some(p) = param(t) {
            body.push(Body::Param(p, space));
        } else {
            let mut t = t.clone();
            t.space = space;
            t.pos = None;
            t.hide = None;
            body.push(Body::Tok(t));
        }
        k += 1;
    }
    let has_paste = body.contains(&Body::Paste);
    let m = Macro {
        kind,
        params,
        body,
        has_paste,
        written_rest: std::cell::OnceCell::new(),
        shortcut_memo: std::cell::Cell::new(None),
    };
    Ok((name.text.clone(), m, no_space))
}

/// Supplies more source lines while a macro invocation is being gathered.
pub(super) trait Feed {
    /// Tokens of the next non-empty text line (its first token marked as
    /// preceded by whitespace). With `need_paren`, only if that line starts
    /// with `(`; otherwise nothing is consumed. None at a directive or the
    /// end of the file.
    fn more(&mut self, need_paren: bool) -> Option<Vec<Tok>>;
}

/// Receives the expanded tokens.
pub(super) trait Sink {
    fn put(&mut self, t: Tok) -> Result<(), Problem>;
}

impl Sink for Vec<Tok> {
    fn put(&mut self, t: Tok) -> Result<(), Problem> {
        self.push(t);
        Ok(())
    }
}

pub(super) struct Expander<'m> {
    pub macros: &'m Macros,
    /// Presumed file name and line, for `__FILE__` and `__LINE__`.
    pub file: Arc<str>,
    pub line: u32,
    /// Presumed line = physical (0-based) line + 1 + delta.
    pub delta: i64,
    pub warnings: Vec<Problem>,
    /// Expanding an `#if` expression: the operand of `defined` is left
    /// alone, even when `defined` comes out of a macro.
    pub in_if: bool,
    work: u64,
    depth: u32,
}

impl<'m> Expander<'m> {
    pub fn new(macros: &'m Macros, file: Arc<str>, line: u32, delta: i64) -> Expander<'m> {
        Expander {
            macros,
            file,
            line,
            delta,
            warnings: Vec::new(),
            in_if: false,
            work: 0,
            depth: 0,
        }
    }

    /// Expand `input`, pulling further lines from `feed` only to complete
    /// a macro invocation.
    pub fn expand<'f>(
        &mut self,
        input: Vec<Tok>,
        mut feed: Option<&mut (dyn Feed + 'f)>,
        sink: &mut dyn Sink,
    ) -> Result<(), Problem> {
        let macros = self.macros;
        let mut pending: Vec<Tok> = input;
        pending.reverse();
        // Tokens after `defined` still to pass unexpanded: 1 for a name,
        // 2 when a `(` may come first.
        let mut defined_operand = 0u8;
        while let Some(t) = pending.pop() {
            if let Some(p) = t.pos {
                self.line = (p.line as i64 + 1 + self.delta).clamp(0, u32::MAX as i64) as u32;
            }
            if defined_operand > 0 {
                defined_operand = if t.is("(") && defined_operand == 2 {
                    1
                } else {
                    0
                };
                sink.put(t)?;
                continue;
            }
            if self.in_if && t.kind == Kind::Ident && &*t.text == "defined" {
                defined_operand = 2;
                sink.put(t)?;
                continue;
            }
            let m = match t.kind {
                Kind::Ident => macros
                    .get_key_value(&*t.text)
                    .filter(|(name, _)| !hide_has(&t.hide, name)),
                _ => None,
            };
            let Some((name, m)) = m else {
                sink.put(t)?;
                continue;
            };
            let mut result = match m.kind {
                MacroKind::File => vec![Tok::new(Kind::Str, &quote(&self.file))],
                MacroKind::Line => vec![Tok::new(Kind::Number, &self.line.to_string())],
                MacroKind::Object => self.subst(m, &[], &hide_push(&t.hide, name))?,
                MacroKind::Function { .. } => {
                    let paren = match pending.last() {
                        Some(n) => n.is("("),
                        None => match feed.as_deref_mut().and_then(|f| f.more(true)) {
                            Some(more) => {
                                pending.extend(more.into_iter().rev());
                                true
                            }
                            None => false,
                        },
                    };
                    if !paren {
                        sink.put(t)?;
                        continue;
                    }
                    pending.pop();
                    let (args, close) = self.collect(&mut pending, feed.as_deref_mut(), m, &t)?;
                    let hide = hide_push(&hide_inter(&t.hide, &close.hide), name);
                    self.subst(m, &args, &hide)?
                }
            };
            if let Some(first) = result.first_mut() {
                // The expansion stands where the macro's name stood.
                first.space = t.space;
                first.pos = t.pos;
            }
            pending.extend(result.drain(..).rev());
        }
        Ok(())
    }

    /// Gather the arguments after the `(` up to the matching `)`.
    fn collect<'f>(
        &mut self,
        pending: &mut Vec<Tok>,
        mut feed: Option<&mut (dyn Feed + 'f)>,
        m: &Macro,
        name: &Tok,
    ) -> Result<(Vec<Vec<Tok>>, Tok), Problem> {
        let (params, variadic) = match m.kind {
            MacroKind::Function { params, variadic } => (params, variadic),
            _ => (0, false),
        };
        let mut args: Vec<Vec<Tok>> = vec![Vec::new()];
        let mut depth = 0usize;
        let close = loop {
            let Some(t) = pending.pop() else {
                match feed.as_deref_mut().and_then(|f| f.more(false)) {
                    Some(more) => {
                        pending.extend(more.into_iter().rev());
                        continue;
                    }
                    None => {
                        return Err(problem(
                            format!(
                                "unterminated argument list invoking macro \"{}\"",
                                name.text
                            ),
                            name.pos,
                        ));
                    }
                }
            };
            if t.is(")") {
                if depth == 0 {
                    break t;
                }
                depth -= 1;
            } else if t.is("(") {
                depth += 1;
                // Found while the arguments are gathered, not after each
                // level has copied them: `F(F(F(...)))` 100,000 deep took
                // gigabytes before the nesting limit below was reached.
                if depth > MAX_ARG_NESTING as usize {
                    return Err(problem(
                        format!(
                            "parentheses nested too deeply in the arguments of macro \"{}\" (limit {MAX_ARG_NESTING})",
                            name.text
                        ),
                        name.pos,
                    ));
                }
            } else if t.is(",") && depth == 0 && !(variadic && args.len() == params) {
                args.push(Vec::new());
                continue;
            }
            if let Some(a) = args.last_mut() {
                a.push(t);
            }
        };
        if params == 0 && args.len() == 1 && args[0].is_empty() {
            args.clear();
        }
        if variadic && args.len() + 1 == params {
            args.push(Vec::new());
        }
        if args.len() != params {
            let msg = if args.len() < params {
                format!(
                    "macro \"{}\" requires {params} argument{}, but only {} given",
                    name.text,
                    if params == 1 { "" } else { "s" },
                    args.len()
                )
            } else {
                format!(
                    "macro \"{}\" passed {} arguments, but takes just {params}",
                    name.text,
                    args.len()
                )
            };
            return Err(problem(msg, name.pos));
        }
        Ok((args, close))
    }

    fn expand_arg(&mut self, arg: &[Tok]) -> Result<Vec<Tok>, Problem> {
        if self.depth >= MAX_ARG_NESTING {
            return Err(problem(
                format!(
                    "macro invocations nested too deeply in arguments (limit {MAX_ARG_NESTING})"
                ),
                None,
            ));
        }
        self.depth += 1;
        let mut out = Vec::with_capacity(arg.len());
        let r = self.expand(arg.to_vec(), None, &mut out);
        self.depth -= 1;
        r.map(|_| out)
    }

    /// Replace the parameters of `m`'s body, do the pastes, and mark the
    /// result with `hide`.
    fn subst(&mut self, m: &Macro, args: &[Vec<Tok>], hide: &Hide) -> Result<Vec<Tok>, Problem> {
        let mut expanded: Vec<Option<Vec<Tok>>> = vec![None; args.len()];
        let mut out: Vec<Tok> = Vec::with_capacity(m.body.len());
        for (k, b) in m.body.iter().enumerate() {
            let before = out.len();
            match b {
                Body::Tok(t) => out.push(t.clone()),
                Body::Paste => out.push(Tok::new(Kind::Paste, "##")),
                Body::Stringize(p, space) => {
                    let text = stringize(&args[*p]);
                    // Long made-up tokens count too: nested stringizing or
                    // pasting can double their length at every level.
                    self.count(text.len() as u64 / BYTES_PER_TOKEN)?;
                    let mut t = Tok::new(Kind::Str, &text);
                    t.space = *space;
                    out.push(t);
                }
                Body::Param(p, space) => {
                    let pasted = (k > 0 && m.body[k - 1] == Body::Paste)
                        || m.body.get(k + 1) == Some(&Body::Paste);
                    let toks: &[Tok] = if pasted {
                        &args[*p]
                    } else {
                        if expanded[*p].is_none() {
                            expanded[*p] = Some(self.expand_arg(&args[*p])?);
                        }
                        expanded[*p].as_deref().unwrap_or_default()
                    };
                    if toks.is_empty() && pasted {
                        out.push(Tok::new(Kind::Placemarker, ""));
                    }
                    for (j, t) in toks.iter().enumerate() {
                        let mut t = t.clone();
                        t.pos = None;
                        if j == 0 {
                            t.space = *space;
                        }
                        out.push(t);
                    }
                }
            }
            self.count((out.len() - before) as u64)?;
        }
        if m.has_paste {
            out = self.paste_all(out)?;
        }
        // Arguments share hide sets, so remember the last union made.
        let mut memo: Option<(Hide, Hide)> = None;
        for t in &mut out {
            t.hide = match (&t.hide, &memo) {
                (None, _) => hide.clone(),
                (Some(h), Some((from, to))) if from.as_ref().is_some_and(|f| Rc::ptr_eq(f, h)) => {
                    to.clone()
                }
                _ => {
                    let u = hide_union(&t.hide, hide);
                    memo = Some((t.hide.clone(), u.clone()));
                    u
                }
            };
        }
        Ok(out)
    }

    fn count(&mut self, n: u64) -> Result<(), Problem> {
        self.work += n;
        if self.work > MAX_EXPANSION_TOKENS {
            return Err(problem(
                format!(
                    "macro expansion too large (over {MAX_EXPANSION_TOKENS} tokens); \
                     is a macro defined in terms of itself several times over?"
                ),
                None,
            ));
        }
        Ok(())
    }

    fn paste_all(&mut self, toks: Vec<Tok>) -> Result<Vec<Tok>, Problem> {
        let mut res: Vec<Tok> = Vec::with_capacity(toks.len());
        let mut it = toks.into_iter();
        while let Some(t) = it.next() {
            if t.kind != Kind::Paste {
                res.push(t);
                continue;
            }
            let (Some(lhs), Some(rhs)) = (res.pop(), it.next()) else {
                continue;
            };
            match (lhs.kind, rhs.kind) {
                (Kind::Placemarker, _) => res.push(Tok {
                    space: lhs.space,
                    ..rhs
                }),
                (_, Kind::Placemarker) => res.push(lhs),
                _ => {
                    let text = format!("{}{}", lhs.text, rhs.text);
                    self.count(text.len() as u64 / BYTES_PER_TOKEN)?;
                    match token_at(&text, 0) {
                        (kind, end, false) if end == text.len() => res.push(Tok {
                            kind,
                            text: text.into(),
                            space: lhs.space,
                            pos: None,
                            hide: hide_union(&lhs.hide, &rhs.hide),
                        }),
                        _ => {
                            self.warnings.push(problem(
                                format!(
                                    "pasting \"{}\" and \"{}\" does not give a valid \
                                     preprocessing token; kept as two tokens",
                                    lhs.text, rhs.text
                                ),
                                None,
                            ));
                            res.push(lhs);
                            res.push(Tok {
                                space: false,
                                ..rhs
                            });
                        }
                    }
                }
            }
        }
        res.retain(|t| t.kind != Kind::Placemarker);
        Ok(res)
    }
}

/// A C string literal holding `s`.
pub(super) fn quote(s: &str) -> String {
    let mut q = String::with_capacity(s.len() + 2);
    q.push('"');
    for c in s.chars() {
        if c == '"' || c == '\\' {
            q.push('\\');
        }
        q.push(c);
    }
    q.push('"');
    q
}

/// `#arg`: the argument's spelling as a string literal, whitespace between
/// tokens reduced to one space.
fn stringize(arg: &[Tok]) -> String {
    let mut s = String::from("\"");
    for (j, t) in arg.iter().enumerate() {
        if j > 0 && t.space {
            s.push(' ');
        }
        if matches!(t.kind, Kind::Str | Kind::Char) {
            for c in t.text.chars() {
                if c == '"' || c == '\\' {
                    s.push('\\');
                }
                s.push(c);
            }
        } else {
            s.push_str(&t.text);
        }
    }
    s.push('"');
    s
}
