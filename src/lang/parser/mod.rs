//! The parser: tokens to a `Scene`, following rayshade's grammar (yacc.y)
//! production by production, with its binding rules for surfaces (an object
//! without a surface takes the one `applysurf` made current in its
//! aggregate, an aggregate takes the one current where it is defined) and
//! its precedence of command-line options over the file (applied later, in
//! `render::settings`).
//!
//! One file per area of the grammar: expressions (`expr`), surfaces
//! (`surface`), the statements of the top level and of aggregates
//! (`statements`), objects and their transformations and textures
//! (`objects`), the arguments of primitives and textures as their
//! descriptions give them (`args`), lights and the atmosphere (`lights`).
//! What the parser gathers is made into a scene by `Scene::assemble_list`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

use super::diag::{Diagnostic, Location};
use super::keywords::Keyword as K;
use super::lexer::{Lexer, Pos, SourceMap, Tok, Token};
use super::rayshade3;
use super::warnings::{Warning, Warnings};
use crate::model::expr::Expr;
use crate::model::surface::Surface;
use crate::model::syntax::Args;
use crate::object::{ChildList, Object};
use crate::scene::{Scene, SceneError, SceneParts};
use crate::texture::ImageCache;

mod args;
mod chunks;
mod expr;
mod lights;
mod objects;
mod plain;
mod statements;
mod surface;
#[cfg(test)]
mod tests;

/// Options of the command line that change how the scene is built.
#[derive(Clone, Debug, Default)]
pub struct ParseOptions {
    /// `-f`: flip triangle and polygon normals.
    pub flip_normals: bool,
    /// Stops the parse within a few thousand tokens.
    pub cancel: crate::cancel::Cancel,
}

/// The result of parsing: the scene, warnings, and the values of `print`.
#[derive(Debug)]
pub struct Parsed {
    pub scene: Scene,
    pub warnings: Vec<Diagnostic>,
    pub prints: Vec<f64>,
    /// Time spent building bounding volume hierarchies (part of parsing).
    pub build_time: std::time::Duration,
    /// The files the scene read besides its own text, as it named them:
    /// included files and data files (colormaps, images, height fields).
    pub inputs: Vec<PathBuf>,
}

type PResult<T> = Result<T, Diagnostic>;

/// Parses preprocessed scene text. `map` turns positions in `text` into
/// locations in the original files.
pub fn parse(text: &str, map: &dyn SourceMap, opts: &ParseOptions) -> PResult<Parsed> {
    parse_unbuilt(text, map, opts)?.build()
}

/// A parsed scene whose World's hierarchy is still to be built
/// (`Unbuilt::build`). It holds nothing of the text, so that a caller can
/// free the text first: for a large generated scene the build is the
/// load's peak of memory.
pub struct Unbuilt {
    parts: SceneParts,
    world: ChildList,
    warnings: Vec<Diagnostic>,
    prints: Vec<f64>,
    build_time: std::time::Duration,
    inputs: Vec<PathBuf>,
}

/// `parse`, all but the World's hierarchy.
pub fn parse_unbuilt(text: &str, map: &dyn SourceMap, opts: &ParseOptions) -> PResult<Unbuilt> {
    let mut p = Parser::new(Lexer::new(text, map), map, opts.clone());
    p.parallel = chunks::Tuning::for_pool();
    let result = p.items();
    if p.interrupted {
        return Err(Diagnostic::error(crate::cancel::INTERRUPTED, None));
    }
    // A token the lexer could not read ends the stream early; a parse
    // error found there is really the lexer's.
    if let Some(e) = p.lex_error.take()
        && (result.is_ok() || p.cur.tok == Tok::Eof)
    {
        return Err(e);
    }
    if let Err(mut e) = result {
        if rayshade3::near(text, p.pos().line) {
            e.note = Some(rayshade3::NOTE.into());
        }
        return Err(e);
    }
    p.finish()
}

/// What the lookahead holds before the first token is read.
const EOF: Token<'static> = Token {
    tok: Tok::Eof,
    pos: Pos {
        line: 0,
        col: 0,
        len: 0,
    },
};

/// Most operations an animated expression may keep as a tree (it is
/// evaluated, recursively, for every ray).
const MAX_ANIMATED_OPS: usize = 10_000;

/// How often the parser looks at its cancel flag: a few microseconds of
/// tokens apart.
const CANCEL_CHECK_TOKENS: u32 = 4096;

/// What `Parser::mark` keeps.
struct ReadMark<'a> {
    lexer: Lexer<'a>,
    cur: Token<'a>,
    next: Token<'a>,
    tokens_read: u32,
    numbers_read: u32,
}

struct Parser<'a> {
    /// Tokens are read as parsing goes, never all at once: generated scenes
    /// can hold tens of millions of them.
    lexer: Lexer<'a>,
    /// The current token and the next (Eof again once the input is done).
    cur: Token<'a>,
    next: Token<'a>,
    lex_error: Option<Diagnostic>,
    /// Operations on `time` or `frame` in the expression being read.
    animated_ops: usize,
    /// Data files read so far (colormaps, images, height fields).
    inputs: Vec<PathBuf>,
    /// Tokens read, to look at `opts.cancel` every so many.
    tokens_read: u32,
    /// Numbers read without tokens (`plain_numbers`) since `opts.cancel`
    /// was last looked at.
    numbers_read: u32,
    /// The stream was cut short by `opts.cancel`.
    interrupted: bool,
    map: &'a dyn SourceMap,
    opts: ParseOptions,
    symbols: HashMap<String, Expr>,
    surfaces: HashMap<String, Arc<Surface>>,
    /// The surface `surfaces` gave last, by its name: looked up again
    /// without hashing while the scene keeps naming it.
    last_surface: Option<(&'a str, Arc<Surface>)>,
    objects: HashMap<String, Arc<Object>>,
    /// Surfaces written out, shared between identical ones.
    written_surfaces: surface::SharedSurfaces,
    /// `applysurf` lines read before, with their surfaces.
    applied_lines: surface::AppliedLines,
    /// The surface `applysurf` made current, one entry per open aggregate.
    cursurf: Vec<Option<Arc<Surface>>>,
    /// The camera, settings, lights and atmosphere as written so far.
    parts: SceneParts,
    /// The top-level objects, packed as they come once there are many.
    world: ChildList,
    warnings: Warnings,
    prints: Vec<f64>,
    images: ImageCache,
    /// Reused for the arguments of every primitive and texture.
    args: Args,
    build_time: std::time::Duration,
    /// Where warnings go instead of `warnings`, with their positions
    /// only, in a parser of a chunk (`chunks`).
    warn_log: Option<Vec<(Pos, Warning)>>,
    /// Whether and how runs of plain primitives are parsed on several
    /// threads (`chunks`).
    parallel: chunks::Tuning,
}

#[allow(clippy::approx_constant)]
fn predefined_symbols() -> HashMap<String, Expr> {
    // Rayshade's symbol table holds these rounded values, and scenes' pictures
    // depend on them, so they are not the exact constants.
    let mut m = HashMap::new();
    m.insert("pi".to_string(), Expr::Num(3.141592));
    m.insert("dtor".to_string(), Expr::Num(0.017453));
    m.insert("rtod".to_string(), Expr::Num(57.29578));
    m.insert("time".to_string(), Expr::Time);
    m.insert("frame".to_string(), Expr::Frame);
    m
}

fn starts_expr(t: &Tok) -> bool {
    matches!(t, Tok::Num(_) | Tok::Punct('-' | '+' | '('))
}

fn is_surf_component(t: &Tok) -> bool {
    matches!(
        t,
        Tok::Kw(
            K::Ambient
                | K::Diffuse
                | K::Specular
                | K::Specpow
                | K::Body
                | K::Reflect
                | K::Transp
                | K::Extinct
                | K::Index
                | K::Translu
                | K::Noshadow
        )
    )
}

impl<'a> Parser<'a> {
    fn new(lexer: Lexer<'a>, map: &'a dyn SourceMap, opts: ParseOptions) -> Parser<'a> {
        let mut p = Parser {
            lexer,
            cur: EOF,
            next: EOF,
            lex_error: None,
            animated_ops: 0,
            inputs: Vec::new(),
            tokens_read: 0,
            numbers_read: 0,
            interrupted: false,
            map,
            opts,
            symbols: predefined_symbols(),
            surfaces: HashMap::new(),
            last_surface: None,
            objects: HashMap::new(),
            written_surfaces: surface::SharedSurfaces::default(),
            applied_lines: surface::AppliedLines::default(),
            cursurf: vec![None],
            parts: SceneParts::default(),
            world: ChildList::new(),
            warnings: Warnings::default(),
            prints: Vec::new(),
            images: ImageCache::default(),
            args: Args::default(),
            build_time: std::time::Duration::ZERO,
            warn_log: None,
            parallel: chunks::Tuning::SEQUENTIAL,
        };
        p.fill_lookahead();
        p
    }

    // ---- token access and diagnostics ----

    /// Where reading stands, for a fast path that reads ahead: `rewind`
    /// puts it all back, so the general path reads the statement afresh
    /// and its messages are its own. Taken only with no lexical error or
    /// interrupt pending, which is what `rewind` leaves.
    fn mark(&self) -> ReadMark<'a> {
        debug_assert!(self.lex_error.is_none() && !self.interrupted);
        ReadMark {
            lexer: self.lexer.clone(),
            cur: self.cur,
            next: self.next,
            tokens_read: self.tokens_read,
            numbers_read: self.numbers_read,
        }
    }

    fn rewind(&mut self, mark: ReadMark<'a>) {
        self.lexer = mark.lexer;
        (self.cur, self.next) = (mark.cur, mark.next);
        (self.tokens_read, self.numbers_read) = (mark.tokens_read, mark.numbers_read);
        self.lex_error = None;
        self.interrupted = false;
    }

    /// Both tokens of lookahead read afresh from the lexer (an Eof is
    /// not read past).
    fn fill_lookahead(&mut self) {
        self.cur = self.lex();
        self.next = if self.cur.tok == Tok::Eof {
            self.cur
        } else {
            self.lex()
        };
    }

    /// The next token from the lexer: Eof after a lexical error (kept for
    /// `parse` to report) or once `opts.cancel` is set.
    fn lex(&mut self) -> Token<'a> {
        self.tokens_read = self.tokens_read.wrapping_add(1);
        let due = self.tokens_read.is_multiple_of(CANCEL_CHECK_TOKENS)
            || self.numbers_read >= CANCEL_CHECK_TOKENS;
        if due {
            self.numbers_read = 0;
        }
        if due && self.opts.cancel.is_set() {
            // Ends the stream here; `parse` reports the interrupt.
            self.interrupted = true;
            let pos = if self.next.tok == Tok::Eof {
                self.cur.pos
            } else {
                self.next.pos
            };
            return Token { tok: Tok::Eof, pos };
        }
        match self.lexer.next_token() {
            Ok(t) => t,
            Err(e) => {
                let pos = Pos {
                    line: e.loc.as_ref().map_or(0, |l| l.line),
                    ..Pos::default()
                };
                self.lex_error = Some(e);
                Token { tok: Tok::Eof, pos }
            }
        }
    }
    /// Reads up to `out.len()` values written as plain numbers (`Num`,
    /// or `-`/`+` and `Num`, as `expr_of` reads them without a tree),
    /// the first from the lookahead, the rest straight from the text
    /// without making tokens. Returns how many it read; it stops at the
    /// first value written otherwise, which is then the current token,
    /// for the general path.
    fn plain_numbers(&mut self, out: &mut [f64]) -> usize {
        let finite = |t: &Tok| matches!(t, Tok::Num(v) if v.is_finite());
        let sign = |t: &Tok| matches!(t, Tok::Punct('-' | '+'));
        let value = |s: &Tok, n: &Tok| match (s, n) {
            (Tok::Punct('-'), Tok::Num(v)) => -v,
            (_, Tok::Num(v)) => *v,
            _ => unreachable!("a number"),
        };
        let (cur, next) = (self.cur, self.next);
        // What of the lookahead is left: both tokens, `next` only, or
        // nothing (the lexer is then where the values go on).
        let (mut k, mut left) = if out.is_empty() || cur.tok == Tok::Eof || next.tok == Tok::Eof {
            return 0;
        } else if finite(&cur.tok) && finite(&next.tok) && out.len() >= 2 {
            out[0] = value(&cur.tok, &cur.tok);
            out[1] = value(&next.tok, &next.tok);
            (2, 0)
        } else if finite(&cur.tok) {
            out[0] = value(&cur.tok, &cur.tok);
            (1, 1)
        } else if sign(&cur.tok) && finite(&next.tok) {
            out[0] = value(&cur.tok, &next.tok);
            (1, 0)
        } else {
            return 0;
        };
        if left == 1 && k < out.len() && sign(&next.tok) {
            // A sign already read: its number comes next in the text.
            let Tok::Punct(s) = next.tok else {
                unreachable!("a sign")
            };
            if let Some(v) = self.lexer.plain_unsigned_after_blanks() {
                out[k] = if s == '-' { -v } else { v };
                k += 1;
                left = 0;
            }
        }
        if left == 0 {
            while k < out.len() {
                let Some(v) = self.lexer.plain_number() else {
                    break;
                };
                out[k] = v;
                k += 1;
            }
            self.numbers_read += k as u32;
        }
        // The lookahead again.
        match left {
            2 => {}
            1 => {
                self.cur = next;
                self.next = self.lex();
            }
            _ => self.fill_lookahead(),
        }
        k
    }
    fn peek(&self) -> &Tok<'a> {
        &self.cur.tok
    }
    fn peek2(&self) -> &Tok<'a> {
        &self.next.tok
    }
    fn pos(&self) -> Pos {
        self.cur.pos
    }
    fn bump(&mut self) -> Token<'a> {
        // The final Eof stays, so the parser can look at it any number of times.
        let t = self.cur;
        if t.tok != Tok::Eof {
            self.cur = self.next;
            if self.cur.tok != Tok::Eof {
                self.next = self.lex();
            }
        }
        t
    }
    /// Keeps the name of a data file the scene reads, for `Parsed::inputs`.
    fn note_data_file(&mut self, file: &str) {
        if !self.inputs.iter().any(|p| p.as_os_str() == file) {
            self.inputs.push(PathBuf::from(file));
        }
    }
    fn loc(&self, pos: Pos) -> Location {
        self.map.location(pos)
    }
    fn err_at(&self, pos: Pos, msg: impl Into<String>) -> Diagnostic {
        Diagnostic::error(msg, Some(self.loc(pos)))
    }
    fn warn_at(&mut self, pos: Pos, w: Warning) {
        if let Some(log) = &mut self.warn_log {
            log.push((pos, w));
            return;
        }
        let map = self.map;
        self.warnings.add(w, || map.location(pos));
    }
    /// "expected X after `kw`, found Y" at the current token.
    fn expected(&self, what: &str, after: &str) -> Diagnostic {
        let found = self.peek().describe();
        let msg = if after.is_empty() {
            format!("expected {what}, found {found}")
        } else {
            format!("expected {what} after `{after}`, found {found}")
        };
        let mut d = self.err_at(self.pos(), msg);
        if let Tok::Name(n) = *self.peek()
            && self.symbols.contains_key(n)
        {
            d.message.push_str(&format!(
                " (a defined name must be written in parentheses: `({n})`)"
            ));
        }
        d
    }
    fn eat_kw(&mut self, k: K) -> bool {
        if *self.peek() == Tok::Kw(k) {
            self.bump();
            true
        } else {
            false
        }
    }
    fn eat_punct(&mut self, c: char) -> bool {
        if *self.peek() == Tok::Punct(c) {
            self.bump();
            true
        } else {
            false
        }
    }
    fn expect_punct(&mut self, c: char, ctx: &str) -> PResult<()> {
        if self.eat_punct(c) {
            Ok(())
        } else {
            Err(self.expected(&format!("`{c}`"), ctx))
        }
    }

    fn filename(&mut self, ctx: &str) -> PResult<String> {
        match *self.peek() {
            Tok::Name(s) | Tok::FileName(s) => {
                self.bump();
                Ok(s.to_string())
            }
            _ => Err(self.expected("a file name", ctx)),
        }
    }
    fn name(&mut self, ctx: &str) -> PResult<String> {
        match *self.peek() {
            Tok::Name(s) => {
                self.bump();
                Ok(s.to_string())
            }
            _ => Err(self.expected("a name", ctx)),
        }
    }

    fn finish(self) -> PResult<Unbuilt> {
        // Found here, where the end of the text can still be shown.
        if self.world.is_empty() {
            return Err(self.err_at(self.pos(), SceneError::Empty.to_string()));
        }
        Ok(Unbuilt {
            parts: self.parts,
            world: self.world,
            warnings: self.warnings.finish(),
            prints: self.prints,
            build_time: self.build_time,
            inputs: self.inputs,
        })
    }
}

impl Unbuilt {
    /// The scene, with the World's hierarchy.
    pub fn build(self) -> PResult<Parsed> {
        let t = std::time::Instant::now();
        let scene = Scene::assemble_list(self.parts, self.world)
            .map_err(|e| Diagnostic::error(e.to_string(), None))?;
        Ok(Parsed {
            scene,
            warnings: self.warnings,
            prints: self.prints,
            build_time: self.build_time + t.elapsed(),
            inputs: self.inputs,
        })
    }
}
