//! The parser: tokens to a `Scene`, following rayshade's grammar (yacc.y)
//! production by production, with its binding rules for surfaces (an object
//! without a surface takes the one `applysurf` made current in its
//! aggregate, an aggregate takes the one current where it is defined) and
//! its precedence of command-line options over the file (applied later, in
//! `render::settings`).

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

use super::build;
use super::diag::{Diagnostic, Location};
use super::keywords::Keyword as K;
use super::lexer::{Lexer, Pos, SourceMap, Tok, Token};
use super::rayshade3;
use super::spec::{ImageTextureSpec, MappingSpec, PrimSpec, TextureSpec};
use super::warnings::{Warning, Warnings};
use crate::geom::Prim;
use crate::light::Light;
use crate::math::{Color, Vec2, Vec3, rgb, vec3};
use crate::model::expr::{BinOp, Expr, Func};
use crate::model::surface::Surface;
use crate::model::xform::{Xform, XformStep};
use crate::object::csg::{Csg, CsgOp};
use crate::object::{Aggregate, MAX_MODEL_DEPTH, ObjKind, Object};
use crate::scene::atmosphere::{Atmosphere, Effect};
use crate::scene::{CameraSpec, FileSettings, FilterKind, Scene};
use crate::texture::Component;
use crate::texture::TextureInstance;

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
    let mut p = Parser::new(Lexer::new(text, map), map, opts.clone());
    let result = p.items();
    if p.interrupted {
        return Err(Diagnostic::error(crate::cancel::INTERRUPTED, None));
    }
    // A token the lexer could not read ends the stream early; a parse
    // error found there is really the lexer's.
    if let Some(e) = p.lex_error.take()
        && (result.is_ok() || p.look.len() == 1)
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

/// The most metaballs one blob may have.
const MAX_BLOB_BALLS: usize = 100_000;

/// Tokens of lookahead the grammar needs.
const LOOKAHEAD: usize = 2;

/// Most operations an animated expression may keep as a tree (it is
/// evaluated, recursively, for every ray).
const MAX_ANIMATED_OPS: usize = 10_000;

/// How often the parser looks at its cancel flag: a few microseconds of
/// tokens apart.
const CANCEL_CHECK_TOKENS: u32 = 4096;

struct Parser<'a> {
    /// Tokens are read as parsing goes, never all at once: generated scenes
    /// can hold tens of millions of them.
    lexer: Lexer<'a>,
    /// The current token and the next; ends with Eof once the input is done.
    look: std::collections::VecDeque<Token>,
    lex_error: Option<Diagnostic>,
    /// Operations on `time` or `frame` in the expression being read.
    animated_ops: usize,
    /// Data files read so far (colormaps, images, height fields).
    inputs: Vec<PathBuf>,
    /// Tokens read, to look at `opts.cancel` every so many.
    tokens_read: u32,
    /// The stream was cut short by `opts.cancel`.
    interrupted: bool,
    map: &'a dyn SourceMap,
    opts: ParseOptions,
    symbols: HashMap<String, Expr>,
    surfaces: HashMap<String, Arc<Surface>>,
    objects: HashMap<String, Arc<Object>>,
    /// The surface `applysurf` made current, one entry per open aggregate.
    cursurf: Vec<Option<Arc<Surface>>>,
    camera: CameraSpec,
    settings: FileSettings,
    lights: Vec<Light>,
    ambient: Color,
    background: Color,
    atmosphere: Atmosphere,
    world: Vec<Object>,
    warnings: Warnings,
    prints: Vec<f64>,
    images: build::ImageCache,
    build_time: std::time::Duration,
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
            look: std::collections::VecDeque::with_capacity(LOOKAHEAD + 1),
            lex_error: None,
            animated_ops: 0,
            inputs: Vec::new(),
            tokens_read: 0,
            interrupted: false,
            map,
            opts,
            symbols: predefined_symbols(),
            surfaces: HashMap::new(),
            objects: HashMap::new(),
            cursurf: vec![None],
            camera: CameraSpec::default(),
            settings: FileSettings::default(),
            lights: Vec::new(),
            ambient: Color::WHITE,
            background: Color::BLACK,
            atmosphere: Atmosphere::default(),
            world: Vec::new(),
            warnings: Warnings::default(),
            prints: Vec::new(),
            images: build::ImageCache::default(),
            build_time: std::time::Duration::ZERO,
        };
        p.fill();
        p
    }

    // ---- token access and diagnostics ----

    /// Reads tokens until LOOKAHEAD are buffered or the input ends.
    fn fill(&mut self) {
        while self.look.len() < LOOKAHEAD && self.look.back().is_none_or(|t| t.tok != Tok::Eof) {
            self.tokens_read = self.tokens_read.wrapping_add(1);
            if self.tokens_read.is_multiple_of(CANCEL_CHECK_TOKENS) && self.opts.cancel.is_set() {
                // Ends the stream here; `parse` reports the interrupt.
                self.interrupted = true;
                let pos = self.look.back().map(|t| t.pos).unwrap_or_default();
                self.look.push_back(Token { tok: Tok::Eof, pos });
                break;
            }
            match self.lexer.next_token() {
                Ok(t) => self.look.push_back(t),
                Err(e) => {
                    let pos = Pos {
                        line: e.loc.as_ref().map_or(0, |l| l.line),
                        ..Pos::default()
                    };
                    self.lex_error = Some(e);
                    self.look.push_back(Token { tok: Tok::Eof, pos });
                }
            }
        }
    }
    fn peek(&self) -> &Tok {
        &self.look[0].tok
    }
    fn peek2(&self) -> &Tok {
        &self.look.get(1).unwrap_or(&self.look[0]).tok
    }
    fn pos(&self) -> Pos {
        self.look[0].pos
    }
    fn bump(&mut self) -> Token {
        // The final Eof stays, so the parser can look at it any number of times.
        if self.look.len() == 1 && self.look[0].tok == Tok::Eof {
            return self.look[0].clone();
        }
        let t = self.look.pop_front().expect("lookahead is never empty");
        self.fill();
        t
    }
    /// Keeps the name of a data file the scene reads, for `Parsed::inputs`.
    fn note_data_file(&mut self, file: Option<&str>) {
        if let Some(f) = file
            && !self.inputs.iter().any(|p| p.as_os_str() == f)
        {
            self.inputs.push(PathBuf::from(f));
        }
    }
    fn loc(&self, pos: Pos) -> Location {
        self.map.location(pos)
    }
    fn err_at(&self, pos: Pos, msg: impl Into<String>) -> Diagnostic {
        Diagnostic::error(msg, Some(self.loc(pos)))
    }
    fn warn_at(&mut self, pos: Pos, w: Warning) {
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
        if let Tok::Name(n) = self.peek()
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

    // ---- expressions ----

    /// An `AnimExpr`: a number, or a parenthesized expression that may
    /// depend on time.
    fn anim_expr(&mut self, ctx: &str) -> PResult<Expr> {
        let pos = self.pos();
        let e = self.anim_expr_unchecked(ctx)?;
        match e.constant() {
            Some(v) if !v.is_finite() => {
                return Err(self.err_at(
                    pos,
                    format!("the expression's value is not a finite number ({v})"),
                ));
            }
            Some(_) => {}
            None => {
                let v = e.eval(crate::model::expr::Instant::default());
                if !v.is_finite() {
                    self.warn_at(pos, Warning::NotFinite(v));
                }
            }
        }
        Ok(e)
    }

    fn anim_expr_unchecked(&mut self, ctx: &str) -> PResult<Expr> {
        match *self.peek() {
            Tok::Num(v) => {
                self.bump();
                Ok(Expr::Num(v))
            }
            Tok::Punct(s @ ('-' | '+')) => {
                let pos = self.pos();
                self.bump();
                let e = match *self.peek() {
                    Tok::Num(v) => {
                        self.bump();
                        // A signed number, the common case, needs no tree.
                        return Ok(Expr::Num(if s == '-' { -v } else { v }));
                    }
                    Tok::Punct('(') => self.paren_expr()?,
                    _ => return Err(self.err_at(pos, format!("expected a number after `{s}`"))),
                };
                Ok(if s == '-' {
                    Expr::Neg(Box::new(e)).folded()
                } else {
                    e
                })
            }
            Tok::Punct('(') => self.paren_expr(),
            _ => Err(self.expected("a number", ctx)),
        }
    }

    /// An `Expr`: like `anim_expr` but it must be constant.
    fn expr(&mut self, ctx: &str) -> PResult<f64> {
        let pos = self.pos();
        let e = self.anim_expr(ctx)?;
        let v = e.constant().ok_or_else(|| {
            self.err_at(
                pos,
                "this value cannot depend on `time` or `frame` (only transformations can be animated)",
            )
        })?;
        if !v.is_finite() {
            return Err(self.err_at(
                pos,
                format!("the expression's value is not a finite number ({v})"),
            ));
        }
        Ok(v)
    }

    /// An `IExpr`: a constant truncated toward zero, as rayshade's `(int)`.
    fn iexpr(&mut self, ctx: &str) -> PResult<i32> {
        let pos = self.pos();
        let v = self.expr(ctx)?;
        if v.abs() > i32::MAX as f64 {
            return Err(self.err_at(pos, format!("{v} is too large for a whole number")));
        }
        Ok(v as i32)
    }

    fn vector(&mut self, ctx: &str) -> PResult<Vec3> {
        Ok(vec3(self.expr(ctx)?, self.expr(ctx)?, self.expr(ctx)?))
    }
    fn color(&mut self, ctx: &str) -> PResult<Color> {
        Ok(rgb(self.expr(ctx)?, self.expr(ctx)?, self.expr(ctx)?))
    }
    fn vec2(&mut self, ctx: &str) -> PResult<Vec2> {
        Ok(Vec2 {
            u: self.expr(ctx)?,
            v: self.expr(ctx)?,
        })
    }
    /// One value for all three channels, or three.
    fn intensity(&mut self, ctx: &str) -> PResult<Color> {
        let r = self.expr(ctx)?;
        if starts_expr(self.peek()) {
            Ok(rgb(r, self.expr(ctx)?, self.expr(ctx)?))
        } else {
            Ok(Color::gray(r))
        }
    }

    fn paren_expr(&mut self) -> PResult<Expr> {
        self.expect_punct('(', "")?;
        self.animated_ops = 0;
        let e = self.m_expr(0)?;
        self.expect_punct(')', "the expression")?;
        Ok(e.folded())
    }

    /// Expression inside parentheses, by precedence climbing:
    /// `+ -` < `* / %` < unary `- +` < `^` (right associative).
    fn m_expr(&mut self, depth: usize) -> PResult<Expr> {
        if depth > 200 {
            return Err(self.err_at(self.pos(), "expression nested too deeply"));
        }
        let mut lhs = self.m_term(depth)?;
        loop {
            let op = match self.peek() {
                Tok::Punct('+') => BinOp::Add,
                Tok::Punct('-') => BinOp::Sub,
                _ => return Ok(lhs),
            };
            self.bump();
            let rhs = self.m_term(depth)?;
            lhs = self.combine(op, lhs, rhs)?;
        }
    }
    fn m_term(&mut self, depth: usize) -> PResult<Expr> {
        let mut lhs = self.m_unary(depth)?;
        loop {
            let op = match self.peek() {
                Tok::Punct('*') => BinOp::Mul,
                Tok::Punct('/') => BinOp::Div,
                Tok::Punct('%') => BinOp::Mod,
                _ => return Ok(lhs),
            };
            self.bump();
            let rhs = self.m_unary(depth)?;
            lhs = self.combine(op, lhs, rhs)?;
        }
    }
    /// `lhs op rhs`, folded at once when both are numbers: a sum of a
    /// million terms is then a running total, not a tree a million deep
    /// (evaluated left to right either way, so the value is the same).
    /// The operations kept as a tree (they depend on `time` or `frame`)
    /// are counted over the whole expression, and bounded.
    fn combine(&mut self, op: BinOp, lhs: Expr, rhs: Expr) -> PResult<Expr> {
        if let (Expr::Num(a), Expr::Num(b)) = (&lhs, &rhs) {
            return Ok(Expr::Num(crate::model::expr::binop(op, *a, *b)));
        }
        self.animated_ops += 1;
        if self.animated_ops > MAX_ANIMATED_OPS {
            return Err(self.err_at(
                self.pos(),
                format!(
                    "expression too long: more than {MAX_ANIMATED_OPS} operations on `time` or `frame`"
                ),
            ));
        }
        Ok(Expr::Binary(op, Box::new(lhs), Box::new(rhs)))
    }
    fn m_unary(&mut self, depth: usize) -> PResult<Expr> {
        if depth > 200 {
            return Err(self.err_at(self.pos(), "expression nested too deeply"));
        }
        if self.eat_punct('-') {
            return Ok(Expr::Neg(Box::new(self.m_unary(depth + 1)?)));
        }
        if self.eat_punct('+') {
            return self.m_unary(depth + 1);
        }
        let base = self.m_primary(depth)?;
        if self.eat_punct('^') {
            let exp = self.m_unary(depth + 1)?;
            return Ok(Expr::Binary(BinOp::Pow, Box::new(base), Box::new(exp)));
        }
        Ok(base)
    }
    fn m_primary(&mut self, depth: usize) -> PResult<Expr> {
        let pos = self.pos();
        match self.peek().clone() {
            Tok::Num(v) => {
                self.bump();
                Ok(Expr::Num(v))
            }
            Tok::Punct('(') => {
                self.bump();
                let e = self.m_expr(depth + 1)?;
                self.expect_punct(')', "the expression")?;
                Ok(e)
            }
            Tok::Name(name) => {
                self.bump();
                if *self.peek() == Tok::Punct('(') {
                    let f = Func::by_name(&name).ok_or_else(|| {
                        self.err_at(pos, format!("`{name}` is not a built-in function"))
                    })?;
                    self.bump();
                    let mut args = vec![self.m_expr(depth + 1)?];
                    while self.eat_punct(',') {
                        args.push(self.m_expr(depth + 1)?);
                    }
                    self.expect_punct(')', "the function's arguments")?;
                    if args.len() != f.arity() {
                        return Err(self.err_at(
                            pos,
                            format!(
                                "`{name}` takes {} argument(s), {} given",
                                f.arity(),
                                args.len()
                            ),
                        ));
                    }
                    return Ok(Expr::Call(f, args));
                }
                if let Some(e) = self.symbols.get(&name) {
                    return Ok(e.clone());
                }
                if Func::by_name(&name).is_some() {
                    return Err(
                        self.err_at(pos, format!("`{name}` is a function: write `{name}(...)`"))
                    );
                }
                Err(self.err_at(pos, format!("symbol `{name}` is not defined")))
            }
            Tok::Kw(k) => {
                // Keywords are never symbols, but say so clearly.
                Err(self.err_at(pos, format!("`{}` is a keyword, not a value", k.text())))
            }
            _ => Err(self.expected("a number, a name or `(`", "")),
        }
    }

    fn filename(&mut self, ctx: &str) -> PResult<String> {
        match self.peek().clone() {
            Tok::Name(s) | Tok::FileName(s) => {
                self.bump();
                Ok(s)
            }
            _ => Err(self.expected("a file name", ctx)),
        }
    }
    fn name(&mut self, ctx: &str) -> PResult<String> {
        match self.peek().clone() {
            Tok::Name(s) => {
                self.bump();
                Ok(s)
            }
            _ => Err(self.expected("a name", ctx)),
        }
    }

    // ---- surfaces ----

    fn current_surf(&self) -> Option<Arc<Surface>> {
        self.cursurf.last().cloned().flatten()
    }

    fn named_surface(&self, name: &str, pos: Pos) -> PResult<Arc<Surface>> {
        self.surfaces.get(name).cloned().ok_or_else(|| {
            let hint = if self.symbols.contains_key(name) {
                format!(" (`{name}` is a defined value: write `({name})` to use it as a number)")
            } else {
                String::new()
            };
            self.err_at(pos, format!("undefined surface `{name}`{hint}"))
        })
    }

    /// A `Surface` if one starts here (a name, `cursurf`, or components),
    /// else `None`.
    fn opt_surface(&mut self) -> PResult<Option<Arc<Surface>>> {
        let pos = self.pos();
        // Matched by reference: most primitives name their surface, and a
        // clone of the token would copy the name.
        let base = match self.peek() {
            Tok::Name(_) => {
                let Tok::Name(n) = self.bump().tok else {
                    unreachable!("just peeked")
                };
                self.named_surface(&n, pos)?
            }
            Tok::Kw(K::Cursurf) => {
                self.bump();
                self.current_surf()
                    .unwrap_or_else(|| Arc::new(Surface::fallback()))
            }
            t if is_surf_component(t) => Arc::new(Surface::default()),
            _ => return Ok(None),
        };
        if !is_surf_component(self.peek()) {
            return Ok(Some(base));
        }
        let mut s = (*base).clone();
        while is_surf_component(self.peek()) {
            self.surf_component(&mut s)?;
        }
        Ok(Some(Arc::new(s)))
    }

    fn surface(&mut self, ctx: &str) -> PResult<Arc<Surface>> {
        match self.opt_surface()? {
            Some(s) => Ok(s),
            None => Err(self.expected("a surface", ctx)),
        }
    }

    fn surf_component(&mut self, s: &mut Surface) -> PResult<()> {
        let t = self.bump();
        let Tok::Kw(k) = t.tok else {
            unreachable!("checked by is_surf_component")
        };
        let ctx = k.text();
        match k {
            K::Ambient => s.amb = self.color(ctx)?,
            K::Diffuse => s.diff = self.color(ctx)?,
            K::Specular => s.spec = self.color(ctx)?,
            K::Body => s.body = self.color(ctx)?,
            K::Specpow => s.srexp = self.expr(ctx)?,
            K::Reflect => s.reflect = self.expr(ctx)?,
            K::Transp => s.transp = self.expr(ctx)?,
            K::Extinct => s.statten = self.expr(ctx)?,
            K::Index => s.index = self.expr(ctx)?,
            K::Translu => {
                s.translucency = self.expr(ctx)?;
                s.translu = self.color(ctx)?;
                s.stexp = self.expr(ctx)?;
            }
            K::Noshadow => s.noshadow = true,
            _ => unreachable!("checked by is_surf_component"),
        }
        Ok(())
    }

    // ---- items ----

    fn items(&mut self) -> PResult<()> {
        loop {
            let pos = self.pos();
            let t = self.peek().clone();
            match t {
                Tok::Eof => return Ok(()),
                Tok::Kw(k) => {
                    if !self.top_item(k)? && !self.agg_item(k, true)? {
                        return Err(self
                            .err_at(pos, format!("`{}` cannot start a statement here", k.text())));
                    }
                }
                _ => return Err(self.expected("a keyword (an object, a light, a setting...)", "")),
            }
        }
    }

    /// Items allowed at top level only. Returns false if `k` is not one.
    fn top_item(&mut self, k: K) -> PResult<bool> {
        let ctx = k.text();
        match k {
            K::Eyep => {
                self.bump();
                self.camera.eyep = self.vector(ctx)?;
                // Rayshade's grammar accepts transformations here and ignores them.
                let _ = self.transforms()?;
            }
            K::Lookp => {
                self.bump();
                self.camera.lookp = self.vector(ctx)?;
            }
            K::Up => {
                self.bump();
                self.camera.up = self.vector(ctx)?;
            }
            K::Fov => {
                self.bump();
                self.camera.hfov = self.expr(ctx)?;
                self.camera.vfov = if starts_expr(self.peek()) {
                    Some(self.expr(ctx)?)
                } else {
                    None
                };
            }
            K::Screen => {
                self.bump();
                let pos = self.pos();
                let x = self.iexpr(ctx)?;
                let y = self.iexpr(ctx)?;
                // Checked here too, so that the message names the line.
                crate::render::settings::check_resolution(x, y).map_err(|e| self.err_at(pos, e))?;
                self.settings.resolution = Some((x, y));
            }
            K::Window => {
                self.bump();
                let mut w = [0; 4];
                for v in &mut w {
                    *v = self.iexpr(ctx)?;
                }
                self.settings.window = Some(w);
            }
            K::Crop => {
                self.bump();
                let mut c = [0.0; 4];
                for v in &mut c {
                    *v = self.expr(ctx)?;
                }
                self.settings.crop = Some(c);
            }
            K::Report => {
                self.bump();
                if self.eat_kw(K::Verbose) {
                    self.settings.report.verbose = true;
                }
                if self.eat_kw(K::Quiet) {
                    self.settings.report.quiet = true;
                }
                if starts_expr(self.peek()) {
                    self.settings.report.freq = Some(self.iexpr(ctx)?);
                }
                if matches!(self.peek(), Tok::Name(_) | Tok::FileName(_)) {
                    let f = self.filename(ctx)?;
                    self.settings.report.file.get_or_insert(f);
                }
            }
            K::Aperture => {
                self.bump();
                self.camera.aperture = self.expr(ctx)?;
            }
            K::Focaldist => {
                self.bump();
                self.camera.focaldist = Some(self.expr(ctx)?);
            }
            K::Eyesep => {
                self.bump();
                self.settings.eyesep = Some(self.expr(ctx)?);
            }
            K::Maxdepth => {
                self.bump();
                self.settings.maxdepth = Some(self.iexpr(ctx)?);
            }
            K::Sample => {
                self.bump();
                let pos = self.pos();
                let n = self.iexpr(ctx)?;
                // Rayshade stops here too ("Sorry, 0 rays/pixel not supported").
                if n < 1 {
                    return Err(
                        self.err_at(pos, format!("{n} samples per pixel: at least 1 is needed"))
                    );
                }
                self.settings.samples = Some(n);
                if self.eat_kw(K::Jitter) {
                    self.settings.jitter = Some(true);
                } else if self.eat_kw(K::Nojitter) {
                    self.settings.jitter = Some(false);
                }
            }
            K::Filter => {
                self.bump();
                let kind = if self.eat_kw(K::Box) {
                    FilterKind::Box
                } else if self.eat_kw(K::Gauss) {
                    FilterKind::Gauss
                } else {
                    return Err(self.expected("`box` or `gauss`", ctx));
                };
                let width = if starts_expr(self.peek()) {
                    Some(self.expr(ctx)?)
                } else {
                    None
                };
                self.settings.filter = Some((kind, width));
            }
            K::Contrast => {
                self.bump();
                self.settings.contrast = Some(self.color(ctx)?);
            }
            K::Cutoff => {
                self.bump();
                self.settings.cutoff = Some(self.intensity(ctx)?);
            }
            K::Background => {
                self.bump();
                self.background = self.color(ctx)?;
            }
            K::Shadowtransp => {
                self.bump();
                self.settings.shadowtransp_toggles += 1;
            }
            K::Light => {
                self.bump();
                self.light()?;
            }
            K::Outfile => {
                self.bump();
                self.settings.outfile = Some(self.filename(ctx)?);
            }
            K::Atmosphere => {
                self.bump();
                self.atmosphere_def()?;
            }
            K::Define => {
                self.bump();
                let npos = self.pos();
                let name = self.name(ctx)?;
                let e = self.anim_expr(ctx)?;
                if self.symbols.contains_key(&name) || Func::by_name(&name).is_some() {
                    return Err(self.err_at(npos, format!("symbol `{name}` redefined")));
                }
                self.symbols.insert(name, e);
            }
            K::Frames => {
                self.bump();
                self.settings.frames = Some(self.iexpr(ctx)?);
            }
            K::Starttime => {
                self.bump();
                self.settings.starttime = Some(self.expr(ctx)?);
            }
            K::Shutter => {
                self.bump();
                self.settings.shutter = Some(self.expr(ctx)?);
            }
            K::Framelength => {
                self.bump();
                self.settings.framelength = Some(self.expr(ctx)?);
            }
            K::Print => {
                self.bump();
                let v = self.expr(ctx)?;
                self.prints.push(v);
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// Items allowed both at top level and inside aggregates: objects,
    /// `surface`, `applysurf`, `name`. Returns false if `k` is not one.
    fn agg_item(&mut self, k: K, top: bool) -> PResult<bool> {
        let ctx = k.text();
        match k {
            K::Surface => {
                let pos = self.bump().pos;
                let npos = self.pos();
                let name = self.name(ctx)?;
                let s = match self.opt_surface()? {
                    Some(s) => (*s).clone(),
                    None => Surface::default(),
                };
                if s.transp > crate::math::EPSILON && s.index <= 0.0 {
                    return Err(self.err_at(npos, "index of refraction must be positive"));
                }
                if self.surfaces.contains_key(&name) {
                    self.warn_at(pos, Warning::SurfaceRedefined(name.clone()));
                }
                self.surfaces.insert(name, Arc::new(s));
            }
            K::Applysurf => {
                self.bump();
                let s = self.surface(ctx)?;
                if let Some(top) = self.cursurf.last_mut() {
                    *top = Some(s);
                }
            }
            K::Name => {
                self.bump();
                let name = self.name(ctx)?;
                if let Some(mut obj) = self.trans_text_obj()? {
                    obj.name = Some(name.as_str().into());
                    self.objects.insert(name, Arc::new(obj));
                }
            }
            _ => {
                if !Self::starts_object(k) {
                    return Ok(false);
                }
                if let Some(obj) = self.trans_text_obj()? {
                    if top {
                        self.world.push(obj);
                    } else {
                        return Err(
                            self.err_at(self.pos(), "internal: object outside an aggregate")
                        );
                    }
                }
            }
        }
        Ok(true)
    }

    fn starts_object(k: K) -> bool {
        matches!(
            k,
            K::Plane
                | K::Sphere
                | K::Box
                | K::Triangle
                | K::Triangleuv
                | K::Cylinder
                | K::Cone
                | K::Poly
                | K::Heightfield
                | K::Disc
                | K::Torus
                | K::Blob
                | K::List
                | K::Grid
                | K::Union
                | K::Intersect
                | K::Difference
                | K::Object
        )
    }

    // ---- objects ----

    /// `Object Transforms Textures`. `None` when the object was dropped
    /// (degenerate, empty aggregate), with a warning already issued.
    fn trans_text_obj(&mut self) -> PResult<Option<Object>> {
        let start = self.pos();
        let obj = self.object()?;
        let xform = self.transforms()?;
        let textures = self.textures()?;
        let Some(mut obj) = obj else {
            return Ok(None);
        };
        if let Some(x) = xform {
            obj.xform = Some(Box::new(match obj.xform.take() {
                Some(prev) => prev
                    .then(&x)
                    .map_err(|_| self.err_at(self.pos(), "singular transformation"))?,
                None => x,
            }));
            // `Object::new` found the bounds of the untransformed object.
            obj.update_bounds();
        }
        obj.add_textures(textures);
        // The World adds one level above everything.
        if obj.depth() + 1 > MAX_MODEL_DEPTH {
            return Err(self.err_at(
                start,
                format!(
                    "objects are nested {} deep here; at most {MAX_MODEL_DEPTH} levels are supported",
                    obj.depth() + 1
                ),
            ));
        }
        Ok(Some(obj))
    }

    /// The transformations written after an object, texture or `eyep`.
    fn transforms(&mut self) -> PResult<Option<Xform>> {
        let start = self.pos();
        let mut steps = Vec::new();
        loop {
            let t = self.peek().clone();
            let Tok::Kw(k @ (K::Translate | K::Scale | K::Rotate | K::Transform)) = t else {
                break;
            };
            let pos = self.bump().pos;
            let ctx = k.text();
            let step = match k {
                K::Translate => XformStep::Translate([
                    self.anim_expr(ctx)?,
                    self.anim_expr(ctx)?,
                    self.anim_expr(ctx)?,
                ]),
                K::Scale => XformStep::Scale([
                    self.anim_expr(ctx)?,
                    self.anim_expr(ctx)?,
                    self.anim_expr(ctx)?,
                ]),
                K::Rotate => {
                    let axis = [
                        self.anim_expr(ctx)?,
                        self.anim_expr(ctx)?,
                        self.anim_expr(ctx)?,
                    ];
                    // An animated axis would need a look at every frame;
                    // the constant ones are the mistakes worth a word.
                    if let [Some(x), Some(y), Some(z)] = axis.each_ref().map(Expr::constant)
                        && vec3(x, y, z).length() < crate::math::EPSILON
                    {
                        self.warn_at(pos, Warning::DegenerateRotation);
                    }
                    XformStep::Rotate(axis, self.anim_expr(ctx)?)
                }
                _ => {
                    let mut m: Vec<Expr> = Vec::with_capacity(12);
                    for _ in 0..9 {
                        m.push(self.anim_expr(ctx)?);
                    }
                    if starts_expr(self.peek()) {
                        for _ in 0..3 {
                            m.push(self.anim_expr(ctx)?);
                        }
                    } else {
                        m.extend([Expr::Num(0.0), Expr::Num(0.0), Expr::Num(0.0)]);
                    }
                    let arr: [Expr; 12] = m.try_into().expect("twelve entries");
                    XformStep::General(Box::new(arr))
                }
            };
            steps.push(step);
        }
        if steps.is_empty() {
            return Ok(None);
        }
        Xform::new(steps).map(Some).map_err(|_| {
            self.err_at(
                start,
                "this transformation cannot be inverted (a zero scale?)",
            )
        })
    }

    fn textures(&mut self) -> PResult<Vec<TextureInstance>> {
        let mut out = Vec::new();
        while *self.peek() == Tok::Kw(K::Texture) {
            let pos = self.pos();
            self.bump();
            let spec = self.texture_type()?;
            let xform = self.transforms()?;
            self.note_data_file(spec.data_file());
            let texture =
                build::texture(spec, &mut self.images).map_err(|m| self.err_at(pos, m))?;
            out.push(TextureInstance { texture, xform });
        }
        Ok(out)
    }

    fn object(&mut self) -> PResult<Option<Object>> {
        let pos = self.pos();
        let Tok::Kw(k) = self.peek().clone() else {
            return Err(self.expected("an object", ""));
        };
        match k {
            K::List | K::Grid | K::Union | K::Intersect | K::Difference => self.aggregate(k, pos),
            K::Object => {
                self.bump();
                self.instance(pos)
            }
            _ => self.primitive(k, pos),
        }
    }

    fn instance(&mut self, pos: Pos) -> PResult<Option<Object>> {
        // `object NAME` or `object SURFACE NAME`.
        let single = matches!(self.peek(), Tok::Name(_))
            && !matches!(self.peek2(), Tok::Name(_))
            && !is_surf_component(self.peek2());
        let surf = if single {
            self.current_surf()
        } else {
            Some(self.surface("object")?)
        };
        let npos = self.pos();
        let name = self.name("object")?;
        let target = self
            .objects
            .get(&name)
            .cloned()
            .ok_or_else(|| self.err_at(npos, format!("there is no object named `{name}`")))?;
        let _ = pos;
        let mut o = Object::new(ObjKind::Instance(target));
        o.surf = surf;
        Ok(Some(o))
    }

    fn aggregate(&mut self, k: K, pos: Pos) -> PResult<Option<Object>> {
        self.bump();
        let ctx = k.text();
        if k == K::Grid {
            let gpos = self.pos();
            let (x, y, z) = (self.iexpr(ctx)?, self.iexpr(ctx)?, self.iexpr(ctx)?);
            if x < 1 || y < 1 || z < 1 {
                return Err(self.err_at(
                    gpos,
                    format!(
                        "invalid grid specification {x} {y} {z} (each count must be at least 1)"
                    ),
                ));
            }
        }
        // Each open aggregate is a level of the object tree; refusing
        // deeper nesting here also keeps the parser's recursion bounded.
        if self.cursurf.len() > MAX_MODEL_DEPTH {
            return Err(self.err_at(
                pos,
                format!("objects are nested more than {MAX_MODEL_DEPTH} deep here; at most {MAX_MODEL_DEPTH} levels are supported"),
            ));
        }
        self.cursurf.push(None);
        let mut children = Vec::new();
        loop {
            let ipos = self.pos();
            match self.peek().clone() {
                Tok::Kw(K::End) => {
                    self.bump();
                    break;
                }
                Tok::Kw(K::Surface | K::Applysurf | K::Name) => {
                    let kk = match self.peek() {
                        Tok::Kw(kk) => *kk,
                        _ => unreachable!(),
                    };
                    self.agg_item(kk, false)?;
                }
                Tok::Kw(kk) if Self::starts_object(kk) => {
                    if let Some(o) = self.trans_text_obj()? {
                        children.push(o);
                    }
                }
                Tok::Eof => {
                    return Err(self.err_at(pos, format!("`{ctx}` is never closed by `end`")));
                }
                _ => {
                    return Err(self.err_at(
                        ipos,
                        format!("expected an object, `surface`, `applysurf`, `name` or `end` inside `{ctx}`, found {}", self.peek().describe()),
                    ));
                }
            }
        }
        self.cursurf.pop();
        let enclosing = self.current_surf();
        if children.is_empty() {
            self.warn_at(pos, Warning::EmptyAggregate);
            return Ok(None);
        }
        let kind = match k {
            K::List | K::Grid => ObjKind::Aggregate(self.aggregate_of(children)),
            _ => {
                let op = match k {
                    K::Union => CsgOp::Union,
                    K::Intersect => CsgOp::Intersect,
                    _ => CsgOp::Difference,
                };
                // Rayshade looks at the operands themselves: an aggregate or
                // an instance counts as closed whatever it holds.
                let open = children.iter().find_map(|c| match &c.kind {
                    ObjKind::Prim(Prim::HeightField(_)) => Some("heightfield"),
                    ObjKind::Prim(p) if !p.is_closed() => Some(p.name()),
                    _ => None,
                });
                if let Some(what) = open
                    && children.len() >= 2
                {
                    self.warn_at(pos, Warning::CsgOpen(what));
                }
                let Some(csg) = Csg::of(op, children) else {
                    self.warn_at(pos, Warning::CsgTooFew);
                    return Ok(None);
                };
                ObjKind::Csg(Box::new(csg))
            }
        };
        let mut o = Object::new(kind);
        o.surf = enclosing;
        Ok(Some(o))
    }

    fn primitive(&mut self, k: K, pos: Pos) -> PResult<Option<Object>> {
        self.bump();
        let ctx = k.text();
        let spec;
        let surf;
        match k {
            K::Heightfield => {
                // `heightfield [SURFACE] FILE`: a lone name is the file.
                let has_surf = match (self.peek(), self.peek2()) {
                    (Tok::Name(_), Tok::Name(_) | Tok::FileName(_)) => true,
                    (Tok::Name(_), t) if is_surf_component(t) => true,
                    (Tok::Kw(K::Cursurf), _) => true,
                    (t, _) if is_surf_component(t) => true,
                    _ => false,
                };
                surf = if has_surf { self.opt_surface()? } else { None };
                spec = PrimSpec::HeightField {
                    file: self.filename(ctx)?,
                };
            }
            _ => {
                surf = self.opt_surface()?;
                spec = match k {
                    K::Sphere => PrimSpec::Sphere {
                        radius: self.expr(ctx)?,
                        center: self.vector(ctx)?,
                    },
                    K::Box => PrimSpec::Box {
                        a: self.vector(ctx)?,
                        b: self.vector(ctx)?,
                    },
                    K::Plane => PrimSpec::Plane {
                        point: self.vector(ctx)?,
                        normal: self.vector(ctx)?,
                    },
                    K::Disc => PrimSpec::Disc {
                        radius: self.expr(ctx)?,
                        center: self.vector(ctx)?,
                        normal: self.vector(ctx)?,
                    },
                    K::Cylinder => PrimSpec::Cylinder {
                        radius: self.expr(ctx)?,
                        base: self.vector(ctx)?,
                        apex: self.vector(ctx)?,
                    },
                    K::Cone => PrimSpec::Cone {
                        base_radius: self.expr(ctx)?,
                        base: self.vector(ctx)?,
                        apex_radius: self.expr(ctx)?,
                        apex: self.vector(ctx)?,
                    },
                    K::Torus => PrimSpec::Torus {
                        major: self.expr(ctx)?,
                        minor: self.expr(ctx)?,
                        center: self.vector(ctx)?,
                        normal: self.vector(ctx)?,
                    },
                    K::Blob => {
                        let threshold = self.expr(ctx)?;
                        let mut balls = Vec::new();
                        while starts_expr(self.peek()) {
                            // Every ray that reaches a blob sums all its
                            // balls: past this many, a render would take days.
                            if balls.len() == MAX_BLOB_BALLS {
                                return Err(self.err_at(
                                    pos,
                                    format!("a blob of more than {MAX_BLOB_BALLS} balls is too large to render"),
                                ));
                            }
                            let strength = self.expr(ctx)?;
                            let radius = self.expr(ctx)?;
                            balls.push((strength, radius, self.vector(ctx)?));
                        }
                        PrimSpec::Blob { threshold, balls }
                    }
                    K::Triangle => {
                        let a = self.vector(ctx)?;
                        let b = self.vector(ctx)?;
                        let c = self.vector(ctx)?;
                        if starts_expr(self.peek()) {
                            // p1 n1 p2 n2 p3 n3
                            let d = self.vector(ctx)?;
                            let e = self.vector(ctx)?;
                            let f = self.vector(ctx)?;
                            PrimSpec::PhongTriangle {
                                p: [a, c, e],
                                n: [b, d, f],
                            }
                        } else {
                            PrimSpec::Triangle { p: [a, b, c] }
                        }
                    }
                    K::Triangleuv => {
                        let mut p = [Vec3::ZERO; 3];
                        let mut n = [Vec3::ZERO; 3];
                        let mut uv = [Vec2::default(); 3];
                        for i in 0..3 {
                            p[i] = self.vector(ctx)?;
                            n[i] = self.vector(ctx)?;
                            uv[i] = self.vec2(ctx)?;
                        }
                        PrimSpec::TriangleUv { p, n, uv }
                    }
                    K::Poly => {
                        let mut points = Vec::new();
                        while starts_expr(self.peek()) {
                            points.push(self.vector(ctx)?);
                        }
                        PrimSpec::Polygon { points }
                    }
                    _ => return Err(self.err_at(pos, format!("`{ctx}` is not an object"))),
                };
            }
        }
        let surf = surf.or_else(|| self.current_surf());
        self.note_data_file(spec.data_file());
        match build::prim(spec, self.opts.flip_normals) {
            Ok((prim, warning)) => {
                if let Some(w) = warning {
                    self.warn_at(pos, w);
                }
                let mut o = Object::new(ObjKind::Prim(prim));
                o.surf = surf;
                Ok(Some(o))
            }
            Err(crate::geom::BuildError::Degenerate(msg)) => {
                self.warn_at(pos, Warning::Ignored(msg));
                Ok(None)
            }
            Err(crate::geom::BuildError::Fatal(msg)) => Err(self.err_at(pos, msg)),
        }
    }

    // ---- textures ----

    fn texture_type(&mut self) -> PResult<TextureSpec> {
        const WHAT: &str = "a texture name (checker, marble, wood...)";
        let Tok::Kw(k) = self.peek().clone() else {
            return Err(self.expected(WHAT, "texture"));
        };
        if !matches!(
            k,
            K::Checker
                | K::Blotch
                | K::Bump
                | K::Marble
                | K::Fbm
                | K::Fbmbump
                | K::Wood
                | K::Gloss
                | K::Cloud
                | K::Sky
                | K::Stripe
                | K::Windy
                | K::Mount
                | K::Image
        ) {
            return Err(self.expected(WHAT, "texture"));
        }
        self.bump();
        let ctx = k.text();
        Ok(match k {
            K::Checker => TextureSpec::Checker((*self.surface(ctx)?).clone()),
            K::Blotch => TextureSpec::Blotch {
                mix: self.expr(ctx)?,
                surf: (*self.surface(ctx)?).clone(),
            },
            K::Bump => TextureSpec::Bump {
                scale: self.expr(ctx)?,
            },
            K::Marble => TextureSpec::Marble {
                colormap: self.opt_filename(),
            },
            K::Fbm => TextureSpec::Fbm {
                offset: self.expr(ctx)?,
                scale: self.expr(ctx)?,
                h: self.expr(ctx)?,
                lambda: self.expr(ctx)?,
                octaves: self.iexpr(ctx)?,
                thresh: self.expr(ctx)?,
                colormap: self.opt_filename(),
            },
            K::Fbmbump => TextureSpec::FbmBump {
                offset: self.expr(ctx)?,
                scale: self.expr(ctx)?,
                h: self.expr(ctx)?,
                lambda: self.expr(ctx)?,
                octaves: self.iexpr(ctx)?,
            },
            K::Wood => TextureSpec::Wood,
            K::Gloss => TextureSpec::Gloss {
                glossiness: self.expr(ctx)?,
            },
            K::Cloud => TextureSpec::Cloud {
                scale: self.expr(ctx)?,
                h: self.expr(ctx)?,
                lambda: self.expr(ctx)?,
                octaves: self.iexpr(ctx)?,
                cthresh: self.expr(ctx)?,
                lthresh: self.expr(ctx)?,
                tscale: self.expr(ctx)?,
            },
            K::Sky => TextureSpec::Sky {
                scale: self.expr(ctx)?,
                h: self.expr(ctx)?,
                lambda: self.expr(ctx)?,
                octaves: self.iexpr(ctx)?,
                cthresh: self.expr(ctx)?,
                othresh: self.expr(ctx)?,
            },
            K::Stripe => {
                let surf = (*self.surface(ctx)?).clone();
                let width = self.expr(ctx)?;
                let bump = self.expr(ctx)?;
                let mapping = self.opt_mapping()?.unwrap_or(MappingSpec::Uv);
                TextureSpec::Stripe {
                    surf,
                    width,
                    bump,
                    mapping,
                }
            }
            K::Windy => TextureSpec::Windy {
                scale: self.expr(ctx)?,
                wscale: self.expr(ctx)?,
                cscale: self.expr(ctx)?,
                bscale: self.expr(ctx)?,
                octaves: self.iexpr(ctx)?,
                tscale: self.expr(ctx)?,
                hscale: self.expr(ctx)?,
                offset: self.expr(ctx)?,
            },
            K::Mount => TextureSpec::Mount {
                colormap: self.filename(ctx)?,
                turb: self.expr(ctx)?,
                slope: self.expr(ctx)?,
            },
            K::Image => self.image_texture()?,
            _ => unreachable!("texture keywords are checked above"),
        })
    }

    fn opt_filename(&mut self) -> Option<String> {
        match self.peek().clone() {
            Tok::Name(s) | Tok::FileName(s) => {
                self.bump();
                Some(s)
            }
            _ => None,
        }
    }

    fn image_texture(&mut self) -> PResult<TextureSpec> {
        let mut spec = ImageTextureSpec {
            file: self.filename("image")?,
            ..Default::default()
        };
        loop {
            let t = self.peek().clone();
            match t {
                Tok::Kw(K::Component) => {
                    self.bump();
                    let c = match self.peek() {
                        Tok::Kw(K::Ambient) => Component::Ambient,
                        Tok::Kw(K::Diffuse) => Component::Diffuse,
                        Tok::Kw(K::Body) => Component::Body,
                        Tok::Kw(K::Specular) => Component::Specular,
                        Tok::Kw(K::Reflect) => Component::Reflect,
                        Tok::Kw(K::Transp) => Component::Transp,
                        Tok::Kw(K::Specpow) => Component::Specpow,
                        Tok::Kw(K::Bump) => Component::Bump,
                        Tok::Kw(K::Index) => Component::Index,
                        _ => return Err(self.expected("a surface component name", "component")),
                    };
                    self.bump();
                    spec.components.push(c);
                }
                Tok::Kw(K::Tile) => {
                    self.bump();
                    spec.tile = Some((self.expr("tile")?, self.expr("tile")?));
                }
                Tok::Kw(K::Textsurf) => {
                    self.bump();
                    spec.textsurf = Some((*self.surface("textsurf")?).clone());
                }
                Tok::Kw(K::Range) => {
                    self.bump();
                    spec.range = Some((self.expr("range")?, self.expr("range")?));
                }
                Tok::Kw(K::Smooth) => {
                    self.bump();
                    spec.smooth = true;
                }
                Tok::Kw(K::Map) => {
                    spec.mapping = self.opt_mapping()?;
                }
                _ => break,
            }
        }
        Ok(TextureSpec::Image(Box::new(spec)))
    }

    fn opt_mapping(&mut self) -> PResult<Option<MappingSpec>> {
        if !self.eat_kw(K::Map) {
            return Ok(None);
        }
        let Tok::Kw(k) = self.peek().clone() else {
            return Err(self.expected("`uv`, `planar`, `cylindrical` or `spherical`", "map"));
        };
        let axes = |p: &mut Self, ctx: &str| -> PResult<Option<(Vec3, Vec3, Vec3)>> {
            if starts_expr(p.peek()) {
                Ok(Some((p.vector(ctx)?, p.vector(ctx)?, p.vector(ctx)?)))
            } else {
                Ok(None)
            }
        };
        let m = match k {
            K::Uv => {
                self.bump();
                MappingSpec::Uv
            }
            K::Spherical => {
                self.bump();
                MappingSpec::Spherical(axes(self, "spherical")?)
            }
            K::Cylindrical => {
                self.bump();
                MappingSpec::Cylindrical(axes(self, "cylindrical")?)
            }
            K::Planar => {
                self.bump();
                MappingSpec::Planar(axes(self, "planar")?)
            }
            _ => return Err(self.expected("`uv`, `planar`, `cylindrical` or `spherical`", "map")),
        };
        Ok(Some(m))
    }

    // ---- lights and atmosphere ----

    fn light(&mut self) -> PResult<()> {
        let color = self.intensity("light")?;
        let kpos = self.pos();
        const WHAT: &str = "a light type (point, directional, spot, extended, area, ambient)";
        let Tok::Kw(k @ (K::Ambient | K::Point | K::Directional | K::Extended | K::Spot | K::Area)) =
            self.peek().clone()
        else {
            return Err(self.expected(WHAT, "light"));
        };
        self.bump();
        let ctx = k.text();
        let bad = |p: &Self, e: crate::light::LightError| p.err_at(kpos, e.0);
        let light = match k {
            K::Ambient => {
                self.ambient = color;
                return Ok(());
            }
            K::Point => Light::point(color, self.vector(ctx)?),
            K::Directional => {
                let d = self.vector(ctx)?;
                Light::directional(color, d).map_err(|e| bad(self, e))?
            }
            K::Extended => {
                let r = self.expr(ctx)?;
                Light::extended(color, r, self.vector(ctx)?)
            }
            K::Spot => {
                let from = self.vector(ctx)?;
                let to = self.vector(ctx)?;
                let coef = self.expr(ctx)?;
                let (inner, outer) = if starts_expr(self.peek()) {
                    (self.expr(ctx)?, self.expr(ctx)?)
                } else {
                    (0.0, 0.0)
                };
                Light::spot(color, from, to, coef, inner, outer).map_err(|e| bad(self, e))?
            }
            K::Area => {
                let corner = self.vector(ctx)?;
                let u = self.vector(ctx)?;
                let usamp = self.iexpr(ctx)?;
                let v = self.vector(ctx)?;
                let vsamp = self.iexpr(ctx)?;
                let shadow = !self.eat_kw(K::Noshadow);
                if (usamp as i64) * (vsamp as i64) > 1 << 20 {
                    return Err(self.err_at(
                        kpos,
                        format!("area light with {usamp} x {vsamp} samples is too many (at most 1048576 in all)"),
                    ));
                }
                let cells = Light::area(color, corner, u, usamp, v, vsamp, shadow)
                    .map_err(|e| bad(self, e))?;
                self.lights.extend(cells);
                return Ok(());
            }
            _ => unreachable!("light types are checked above"),
        };
        let mut light = light;
        if self.eat_kw(K::Noshadow) {
            light.shadow = false;
        }
        self.lights.push(light);
        Ok(())
    }

    fn atmosphere_def(&mut self) -> PResult<()> {
        if starts_expr(self.peek()) {
            // Rayshade reads the index as a whole number (IExpr).
            let ipos = self.pos();
            let index = self.iexpr("atmosphere")?;
            if index <= 0 {
                return Err(self.err_at(ipos, "index of refraction must be positive"));
            }
            self.atmosphere.index = index as f64;
        }
        let mut effects = Vec::new();
        while let Tok::Kw(k) = self.peek().clone() {
            let ctx = k.text();
            let e = match k {
                K::Fog => {
                    self.bump();
                    Effect::fog(self.color(ctx)?, self.color(ctx)?)
                }
                K::Mist => {
                    self.bump();
                    let c = self.color(ctx)?;
                    let t = self.color(ctx)?;
                    let zero = self.expr(ctx)?;
                    let scale = self.expr(ctx)?;
                    Effect::mist(c, t, zero, scale)
                }
                K::Fogdeck => {
                    self.bump();
                    let (alt, offset, scale, chaoscale) = (
                        self.expr(ctx)?,
                        self.expr(ctx)?,
                        self.vector(ctx)?,
                        self.expr(ctx)?,
                    );
                    let opos = self.pos();
                    let octaves = self.iexpr(ctx)?;
                    build::check_octaves(octaves).map_err(|m| self.err_at(opos, m))?;
                    Effect::Fogdeck {
                        alt,
                        offset,
                        scale,
                        chaoscale,
                        octaves,
                        color: self.color(ctx)?,
                        trans: self.color(ctx)?,
                    }
                }
                _ => break,
            };
            effects.push(e);
        }
        // Rayshade links each new effect in front of the others.
        effects.reverse();
        self.atmosphere.effects = effects;
        Ok(())
    }

    /// An aggregate with its hierarchy, timing the build for reports.
    fn aggregate_of(&mut self, children: Vec<Object>) -> Aggregate {
        let t = std::time::Instant::now();
        let a = Aggregate::new(children);
        self.build_time += t.elapsed();
        a
    }

    // ---- the end ----

    fn finish(mut self) -> PResult<Parsed> {
        let world_children = std::mem::take(&mut self.world);
        // Rayshade stops here too (WorldSetup): a picture of the background
        // alone is almost always a scene that went wrong, or no scene at
        // all (an empty file, Ctrl-D on standard input).
        if world_children.is_empty() {
            let end = self.pos();
            return Err(self.err_at(
                end,
                "nothing to be rendered: the scene has no object outside `name` definitions",
            ));
        }
        let mut world = Object::new(ObjKind::Aggregate(self.aggregate_of(world_children)));
        world.name = Some("World".into());
        let depth = world.depth();
        if depth > MAX_MODEL_DEPTH {
            return Err(Diagnostic::error(
                format!(
                    "objects are nested {depth} deep; at most {MAX_MODEL_DEPTH} levels are supported"
                ),
                None,
            ));
        }
        // Rayshade links each new light in front of the others, and shades
        // with them in that order.
        self.lights.reverse();
        if self.lights.is_empty() {
            self.lights.push(
                Light::directional(Color::WHITE, vec3(1.0, -1.0, 1.0)).expect("valid direction"),
            );
        }
        Ok(Parsed {
            scene: Scene {
                camera: self.camera,
                settings: self.settings,
                lights: self.lights,
                ambient: self.ambient,
                background: self.background,
                atmosphere: self.atmosphere,
                all_opaque: !crate::object::any_transparent(&world),
                world,
            },
            warnings: self.warnings.finish(),
            prints: self.prints,
            build_time: self.build_time,
            inputs: self.inputs,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lang::cpp::Preprocessed;
    use crate::light::LightKind;

    fn parse_text(text: &str) -> PResult<Parsed> {
        let pre = Preprocessed::identity("t.ray", text.to_string());
        parse(&pre.text, &pre, &ParseOptions::default())
    }

    fn value_of(expr: &str) -> f64 {
        let p = parse_text(&format!("define x {expr}\nsphere 1 (x) 0 0\n")).unwrap();
        let ObjKind::Prim(prim) = &p.scene.world_children()[0].kind else {
            panic!()
        };
        prim.bounds().max.x - 1.0
    }

    #[test]
    #[allow(clippy::approx_constant)]
    fn expression_precedence_is_rayshades() {
        assert_eq!(value_of("(1 + 2 * 3)"), 7.0);
        assert_eq!(value_of("((1 + 2) * 3)"), 9.0);
        // Power binds tighter than unary minus and is right associative.
        assert_eq!(value_of("(0 - -2^2 + 5)"), 9.0);
        assert_eq!(value_of("(2^3^2 / 256)"), 2.0);
        assert_eq!(value_of("(7 % 4)"), 3.0);
        assert_eq!(value_of("(hypot(3, 4))"), 5.0);
        // Rayshade's rounded constants.
        assert_eq!(value_of("(pi)"), 3.141592);
        assert_eq!(value_of("(90 * dtor)"), 90.0 * 0.017453);
        assert_eq!(value_of("-1.5e1 "), -15.0);
    }

    #[test]
    fn defined_names_compose() {
        let p = parse_text("define r 2\ndefine d (r * 2)\nsphere (d + r) 0 0 0\n").unwrap();
        let ObjKind::Prim(prim) = &p.scene.world_children()[0].kind else {
            panic!()
        };
        assert_eq!(prim.bounds().max.x, 6.0);
        let e = parse_text("define r 2\ndefine r 3\n").unwrap_err();
        assert!(e.message.contains("redefined"));
        let e = parse_text("sphere (q) 0 0 0\n").unwrap_err();
        assert!(e.message.contains("`q` is not defined"));
    }

    #[test]
    fn time_only_allowed_in_transformations() {
        let e = parse_text("sphere (time) 0 0 0\n").unwrap_err();
        assert!(
            e.message.contains("cannot depend on `time`"),
            "{}",
            e.message
        );
        let p = parse_text("sphere 1 0 0 0 translate (time) 0 0\n").unwrap();
        assert!(
            p.scene.world_children()[0]
                .xform
                .as_ref()
                .unwrap()
                .is_animated()
        );
    }

    #[test]
    fn integer_contexts_truncate() {
        let p = parse_text("screen 100.9 50.2\nsample 2.7\nsphere 1 0 0 0\n").unwrap();
        assert_eq!(p.scene.settings.resolution, Some((100, 50)));
        assert_eq!(p.scene.settings.samples, Some(2));
        // The atmosphere's index is read as an integer, as rayshade does.
        let p = parse_text("atmosphere 1.9 fog 1 1 1 1 1 1\nsphere 1 0 0 0\n").unwrap();
        assert_eq!(p.scene.atmosphere.index, 1.0);
    }

    #[test]
    fn surfaces_bind_as_in_rayshade() {
        let text = "surface red diffuse 1 0 0\nsurface blue diffuse 0 0 1\n\
                    applysurf red\nsphere 1 0 0 0\n\
                    list\n sphere 1 2 0 0\n applysurf blue\n sphere 1 4 0 0\nend\n\
                    sphere blue ambient .5 .5 .5 1 6 0 0\n";
        let p = parse_text(text).unwrap();
        let w = p.scene.world_children();
        let diff = |o: &Object| o.surf.as_ref().map(|s| s.diff);
        assert_eq!(
            diff(&w[0]),
            Some(rgb(1.0, 0.0, 0.0)),
            "applysurf at top level"
        );
        // The list takes the surface current where it is defined...
        assert_eq!(diff(&w[1]), Some(rgb(1.0, 0.0, 0.0)));
        let ObjKind::Aggregate(a) = &w[1].kind else {
            panic!()
        };
        // ...its first member has none of its own (inherits at shading)...
        assert!(a.children[0].surf.is_none());
        // ...and applysurf inside applies to what follows.
        assert_eq!(diff(&a.children[1]), Some(rgb(0.0, 0.0, 1.0)));
        // A modified copy keeps the rest of the named surface.
        let s = w[2].surf.as_ref().unwrap();
        assert_eq!((s.diff, s.amb), (rgb(0.0, 0.0, 1.0), Color::gray(0.5)));
    }

    #[test]
    fn named_objects_and_instances() {
        let p = parse_text("name ball sphere 1 0 0 0\nobject ball translate 1 0 0\nobject ball\n")
            .unwrap();
        let w = p.scene.world_children();
        assert_eq!(w.len(), 2, "the named object itself is not in the world");
        let (ObjKind::Instance(a), ObjKind::Instance(b)) = (&w[0].kind, &w[1].kind) else {
            panic!()
        };
        assert!(Arc::ptr_eq(a, b), "instances share the geometry");
        assert!(parse_text("object nothing\n").is_err());
    }

    #[test]
    fn lights_in_rayshade_order_with_default() {
        let p = parse_text("sphere 1 0 0 0\n").unwrap();
        assert!(matches!(
            p.scene.lights[0].kind,
            LightKind::Directional { .. }
        ));
        let p = parse_text(
            "light 1 point 0 0 1\nlight .5 .5 .5 directional 0 0 1 noshadow\nlight .3 ambient\nsphere 1 0 0 0\n",
        )
        .unwrap();
        assert_eq!(p.scene.lights.len(), 2);
        assert!(!p.scene.lights[0].shadow, "the last defined comes first");
        assert_eq!(p.scene.ambient, Color::gray(0.3));
    }

    #[test]
    fn instances_of_instances_are_counted_without_walking_every_copy() {
        let mut text = String::from("name l0 sphere .1 0 0 0\n");
        for level in 1..=12 {
            text += &format!("name l{level} list\n");
            for c in 0..10 {
                text += &format!("object l{} translate {c} 0 0\n", level - 1);
            }
            text += "end\n";
        }
        text += "object l12\n";
        let p = parse_text(&text).unwrap();
        assert_eq!(p.scene.world.prim_count(), 10u64.pow(12));
    }

    #[test]
    fn long_constant_expressions_fold_as_they_are_read() {
        // A million-term sum is a running total (no deep tree to evaluate
        // or drop); one that depends on time is bounded instead.
        let sum = vec!["1"; 1_000_000].join("+");
        let p = parse_text(&format!("sphere ({sum}) 0 0 0\n")).unwrap();
        let ObjKind::Prim(_) = &p.scene.world_children()[0].kind else {
            panic!()
        };
        let times = vec!["time"; 20_000].join("+");
        let e = parse_text(&format!("sphere 1 0 0 0 translate ({times}) 0 0\n")).unwrap_err();
        assert!(e.message.contains("expression too long"), "{e}");
        // Folding keeps rayshade's left-to-right order.
        let p = parse_text("sphere 1 0 0 0\nprint (0.1+0.2-0.3*4/7)\n").unwrap();
        assert_eq!(p.prints[0], 0.1 + 0.2 - 0.3 * 4.0 / 7.0);
    }

    #[test]
    fn a_scene_without_objects_is_refused() {
        for text in [
            "",
            "light 1 point 0 0 5\n",
            "list end\n",
            "name ball sphere 1 0 0 0\neyep 0 -5 0\n",
        ] {
            let e = parse_text(text).map(|_| ()).unwrap_err();
            assert!(
                e.message.starts_with("nothing to be rendered"),
                "{text:?}: {e}"
            );
            assert!(e.loc.is_some(), "{text:?}: names the file");
        }
        assert!(parse_text("name ball sphere 1 0 0 0\nobject ball\n").is_ok());
    }

    #[test]
    fn empty_aggregates_and_degenerate_objects_warn() {
        let p = parse_text("list end\nsphere 0 0 0 0\nsphere 1 0 0 0\n").unwrap();
        assert_eq!(p.scene.world_children().len(), 1);
        assert_eq!(p.warnings.len(), 2);
        assert!(p.warnings[0].message.contains("null object"));
    }

    /// The one warning of a scene, with its line and column.
    fn only_warning(text: &str, opts: &ParseOptions) -> Option<(String, u32, u32)> {
        let pre = Preprocessed::identity("t.ray", text.to_string());
        let p = parse(&pre.text, &pre, opts).unwrap();
        assert!(p.warnings.len() <= 1, "{:?}", p.warnings);
        p.warnings.first().map(|w| {
            let loc = w.loc.as_ref().unwrap();
            (w.message.clone(), loc.line, loc.col)
        })
    }

    #[test]
    fn redefined_surfaces_warn_at_the_statement() {
        let text = "surface s1 diffuse 1 0 0\nsphere s1 1 0 0 0\n  surface s1 diffuse 0 1 0\n";
        let (m, line, col) = only_warning(text, &ParseOptions::default()).unwrap();
        assert_eq!((line, col), (3, 3));
        assert!(m.starts_with("surface `s1` redefined"), "{m}");
        // The earlier sphere keeps the first definition, as in rayshade.
        let p = parse_text(&format!("{text}sphere s1 1 0 0 0\n")).unwrap();
        let diff = |i: usize| p.scene.world_children()[i].surf.as_ref().unwrap().diff;
        assert_eq!((diff(0), diff(1)), (rgb(1.0, 0.0, 0.0), rgb(0.0, 1.0, 0.0)));
        assert_eq!(
            only_warning(
                "surface a\nsurface b\nsphere 1 0 0 0\n",
                &ParseOptions::default()
            ),
            None
        );
    }

    #[test]
    fn vertex_normals_against_the_vertex_order_warn() {
        // Counter-clockwise seen from +z, normals toward -z.
        let down = "triangle 0 0 0 0 0 -1  1 0 0 0 0 -1  0 1 0 0 0 -1\n";
        let (m, line, col) = only_warning(down, &ParseOptions::default()).unwrap();
        assert_eq!((line, col), (1, 1));
        assert!(m.contains("inconsistent normals"), "{m}");
        let uv = "triangleuv 0 0 0 0 0 -1 0 0  1 0 0 0 0 -1 1 0  0 1 0 0 0 -1 0 1\n";
        assert!(only_warning(uv, &ParseOptions::default()).is_some());
        // Normals that agree, a flat triangle, and -f (which reverses the
        // normals without comparing them) say nothing.
        let up = "triangle 0 0 0 0 0 1  1 0 0 0 0 1  0 1 0 0 0 1\n";
        assert_eq!(only_warning(up, &ParseOptions::default()), None);
        assert_eq!(
            only_warning("triangle 0 0 0 1 0 0 0 1 0\n", &ParseOptions::default()),
            None
        );
        let flip = ParseOptions {
            flip_normals: true,
            ..Default::default()
        };
        assert_eq!(only_warning(down, &flip), None);
    }

    #[test]
    fn csg_of_an_open_object_warns() {
        let (m, ..) = only_warning(
            "union sphere 1 0 0 0 disc 1 0 0 0 0 0 1 end\n",
            &ParseOptions::default(),
        )
        .unwrap();
        assert!(m.contains("a `disc`"), "{m}");
        // Aggregates count as closed, whatever they hold.
        assert_eq!(
            only_warning(
                "difference sphere 1 0 0 0 list disc 1 0 0 0 0 0 1 end end\n",
                &ParseOptions::default()
            ),
            None
        );
    }

    #[test]
    fn a_zero_rotation_axis_warns() {
        let (m, line, col) = only_warning(
            "sphere 1 0 0 0\n  rotate 0 0 (1e-6) 30\n",
            &ParseOptions::default(),
        )
        .unwrap();
        assert_eq!((line, col), (2, 3));
        assert!(m.contains("degenerate rotation axis"), "{m}");
        assert_eq!(
            only_warning("sphere 1 0 0 0 rotate 0 0 1 30\n", &ParseOptions::default()),
            None
        );
    }

    #[test]
    fn repeated_warnings_are_counted_once_with_the_first_place() {
        let mut text = String::from("surface s diffuse 1 1 1\n");
        for i in 0..1500 {
            text.push_str(&format!(
                "triangle s {i} 0 0 0 0 -1  {} 0 0 0 0 -1  {i} 1 0 0 0 -1\n",
                i + 1
            ));
            if i % 500 == 0 {
                text.push_str("surface s diffuse 1 1 1\n");
            }
        }
        let p = parse_text(&text).unwrap();
        let w: Vec<(u64, u32, &str)> = p
            .warnings
            .iter()
            .map(|w| (w.count, w.loc.as_ref().unwrap().line, w.message.as_str()))
            .collect();
        assert_eq!(
            w,
            [
                (1500, 2, "1500 triangles have inconsistent normals"),
                (3, 3, "surface `s` redefined 3 times"),
            ]
        );
        assert_eq!(
            p.warnings[0].to_string(),
            "warning: 1500 triangles have inconsistent normals; first at t.ray:2:1"
        );
    }

    #[test]
    fn rayshade_3_scenes_get_a_note_and_4_0_mistakes_do_not() {
        let old =
            "eyep 0 -10 2\nsurface red\n .1 0 0  .7 0 0  .5 .5 .5\n 20 0 0 1\nsphere red 1 0 0 0\n";
        let e = parse_text(old).unwrap_err();
        assert_eq!(e.loc.as_ref().unwrap().line, 3);
        assert_eq!(e.note.as_deref(), Some(rayshade3::NOTE));
        assert!(e.to_string().ends_with(
            "= note: this looks like Rayshade 3.0 syntax; convert it to 4.0 with `rsconvert`"
        ));
        let e = parse_text("define box1\n box red 0 0 0 1 1 1\ndefend\n").unwrap_err();
        assert!(e.note.is_some(), "{e}");
        for new in [
            "surface red 1 0 0\nsphere red 1 0 0 0\n",
            "eyep 0 0\nsphere 1 0 0 0\n",
            "sphere 1 0 0 0\nlist\n",
        ] {
            let e = parse_text(new).unwrap_err();
            assert_eq!(e.note, None, "{e}");
        }
    }

    #[test]
    fn csg_with_many_operands_is_balanced() {
        // A difference takes all the others from the first.
        let p =
            parse_text("difference sphere 2 0 0 0 sphere 1 1 0 0 sphere 1 -1 0 0 end\n").unwrap();
        let ObjKind::Csg(c) = &p.scene.world_children()[0].kind else {
            panic!()
        };
        assert!(matches!(c.a.kind, ObjKind::Prim(_)));
        let ObjKind::Csg(rest) = &c.b.kind else {
            panic!()
        };
        assert_eq!(rest.op, CsgOp::Union);
        // A union of 64 is 7 levels deep, not 64.
        let body = "sphere .1 0 0 0\n".repeat(64);
        let p = parse_text(&format!("union\n{body}end\n")).unwrap();
        assert_eq!(p.scene.world_children()[0].depth(), 7);
    }

    #[test]
    fn nesting_is_limited_where_it_happens() {
        let deep = format!(
            "{}sphere 1 0 0 0\n{}",
            "list\n".repeat(100),
            "end\n".repeat(100)
        );
        let e = parse_text(&deep).unwrap_err();
        assert!(e.message.contains("nested"), "{}", e.message);
        assert_eq!(e.loc.unwrap().line, 33);
        let mut chain = String::from("name a0 sphere 1 0 0 0\n");
        for i in 1..100 {
            chain.push_str(&format!("name a{i} list object a{} end\n", i - 1));
        }
        assert!(parse_text(&chain).unwrap_err().message.contains("nested"));
    }

    #[test]
    fn errors_say_what_was_expected_where() {
        let e = parse_text("eyep 0 0\nsphere 1 0 0 0\n").unwrap_err();
        let loc = e.loc.clone().unwrap();
        assert_eq!((loc.line, loc.col), (2, 1));
        assert!(
            e.message
                .contains("expected a number after `eyep`, found the keyword `sphere`"),
            "{}",
            e.message
        );
        let e = parse_text("define r 1\nbox 0 0 0 r 1 1\n").unwrap_err();
        assert!(e.message.contains("in parentheses"), "{}", e.message);
        // Where a surface may stand, a bare name is a surface name.
        let e = parse_text("define r 1\nsphere r 0 0 0\n").unwrap_err();
        assert!(
            e.message.contains("undefined surface `r`") && e.message.contains("`(r)`"),
            "{}",
            e.message
        );
    }

    #[test]
    fn samples_synonym_and_options() {
        let p = parse_text(
            "samples 4 nojitter\nfilter gauss 2\ncontrast .1 .2 .3\ncutoff .5\nshadowtransp\nsphere 1 0 0 0\n",
        )
        .unwrap();
        let s = &p.scene.settings;
        assert_eq!((s.samples, s.jitter), (Some(4), Some(false)));
        assert_eq!(s.filter, Some((FilterKind::Gauss, Some(2.0))));
        assert_eq!(s.cutoff, Some(Color::gray(0.5)));
        assert_eq!(s.shadowtransp_toggles, 1);
    }
}
