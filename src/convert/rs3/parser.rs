//! Rayshade 3.0's grammar (its `input_yacc.y`) read into a tree that keeps
//! every comment and preprocessor line beside the part it came with.
//!
//! The preprocessor has not run: a name where a number belongs is a macro
//! (or a value given with `-D`). A macro defined in the file whose body is
//! more than one token is expanded there (`#define ORIGIN 0 0 0`); any
//! other name is kept as it is written, for the 4.0 preprocessor to
//! replace.

use std::collections::{HashMap, VecDeque};

use super::lexer::{Kind, Pos, Source, Token, Trivia};
use crate::lang::diag::Diagnostic;

/// Rayshade 3.0's keywords (its `input_lex.l`).
pub const KEYWORDS: &[&str] = &[
    "adaptive",
    "aperture",
    "background",
    "blotch",
    "box",
    "bump",
    "checker",
    "cone",
    "contrast",
    "cutoff",
    "cylinder",
    "defend",
    "define",
    "directional",
    "endfile",
    "extended",
    "eyep",
    "fbm",
    "fbmbump",
    "focaldist",
    "fog",
    "fov",
    "gloss",
    "grid",
    "heightfield",
    "jittered",
    "light",
    "list",
    "lookp",
    "marble",
    "maxdepth",
    "mist",
    "object",
    "outfile",
    "plane",
    "point",
    "poly",
    "resolution",
    "rotate",
    "samples",
    "scale",
    "screen",
    "sphere",
    "superq",
    "surface",
    "texture",
    "transform",
    "translate",
    "triangle",
    "up",
    "wood",
];

pub fn is_keyword(word: &str) -> bool {
    KEYWORDS.contains(&word)
}

/// Deepest nesting of object definitions (far beyond real scenes; it keeps
/// a hostile input from exhausting the stack).
const MAX_DEFINE_DEPTH: usize = 200;
/// Most tokens that macro expansion may add, against macro loops.
const MAX_EXPANDED_TOKENS: usize = 1_000_000;

/// A number: a literal (`value`) or a name left for the preprocessor.
#[derive(Clone, Debug, PartialEq)]
pub struct Num {
    pub value: Option<f64>,
    /// As written.
    pub text: String,
    pub pos: Pos,
}

pub type Vec3 = [Num; 3];

/// A name or file name as written.
#[derive(Clone, Debug, PartialEq)]
pub struct Word {
    pub text: String,
    pub pos: Pos,
}

/// A part of a statement with the trivia before it and the trivia that
/// appeared between its own tokens.
#[derive(Clone, Debug)]
pub struct Piece<T> {
    pub item: T,
    pub before: Vec<Trivia>,
    pub inside: Vec<Trivia>,
    /// Its first token (the keyword).
    pub pos: Pos,
}

#[derive(Clone, Debug)]
pub enum Transform {
    Translate(Vec3),
    Rotate(Vec3, Num),
    Scale(Vec3),
    /// Nine numbers, or twelve with a translation.
    Matrix(Vec<Num>),
}

#[derive(Clone, Debug)]
pub enum TextureKind {
    Checker(Word),
    Blotch(Num, Word),
    Bump(Num),
    Marble(Option<Word>),
    /// offset scale H lambda octaves thresh, and a colormap.
    Fbm(Vec<Num>, Option<Word>),
    /// offset scale H lambda octaves.
    Fbmbump(Vec<Num>),
    Wood,
    Gloss(Num),
}

#[derive(Clone, Debug)]
pub struct Texture {
    pub kind: Piece<TextureKind>,
    pub transforms: Vec<Piece<Transform>>,
}

#[derive(Clone, Debug)]
pub enum Shape {
    Sphere {
        radius: Num,
        center: Vec3,
    },
    Box {
        center: Vec3,
        size: Vec3,
    },
    Plane {
        normal: Vec3,
        point: Vec3,
    },
    Cylinder {
        base: Vec3,
        apex: Vec3,
        radius: Num,
    },
    Cone {
        base: Vec3,
        apex: Vec3,
        base_radius: Num,
        apex_radius: Num,
    },
    /// Three vertices, or vertex and normal pairs.
    Triangle(Vec<Vec3>),
    Poly(Vec<Vec3>),
    Heightfield(Word),
    Superq {
        center: Vec3,
        size: Vec3,
        power: Num,
    },
}

#[derive(Clone, Debug)]
pub enum Head {
    Prim {
        surf: Word,
        shape: Box<Shape>,
    },
    /// `object NAME`, an instance.
    Child {
        name: Word,
    },
}

#[derive(Clone, Debug)]
pub struct ObjectStmt {
    pub head: Piece<Head>,
    pub transforms: Vec<Piece<Transform>>,
    pub textures: Vec<Texture>,
}

#[derive(Clone, Debug)]
pub enum LightKind {
    Point(Vec3),
    Directional(Vec3),
    Extended(Vec3, Num),
}

#[derive(Clone, Debug)]
pub struct Define {
    pub name: Word,
    pub body: Vec<Statement>,
    /// The trivia before `defend`.
    pub before_end: Vec<Trivia>,
    pub textures: Vec<Texture>,
}

#[derive(Clone, Debug)]
pub enum Stmt {
    Eyep(Vec3, Vec<Piece<Transform>>),
    Lookp(Vec3),
    Up(Vec3),
    Fov(Num, Option<Num>),
    Screen(Num, Num),
    Aperture(Num),
    Focaldist(Num),
    Maxdepth(Num),
    Samples(Num),
    Jittered,
    Adaptive(Num),
    Contrast(Vec3),
    Cutoff(Num),
    Background(Vec3),
    Light {
        intensity: Vec<Num>,
        kind: LightKind,
    },
    /// The 13 or 15 numbers of a positional surface.
    Surface {
        name: Word,
        nums: Vec<Num>,
    },
    Outfile(Word),
    List,
    Grid(Vec3),
    Fog(Num, Vec3),
    Mist(Vec3, Vec3, Num, Num),
    Endfile,
    Object(ObjectStmt),
    Define(Box<Define>),
}

#[derive(Clone, Debug)]
pub struct Statement {
    pub stmt: Stmt,
    pub before: Vec<Trivia>,
    /// Trivia between the tokens of a statement that has no pieces of its
    /// own (objects and definitions keep theirs in their pieces).
    pub inside: Vec<Trivia>,
    pub pos: Pos,
    /// Its tokens as written, for quoting it in a comment.
    pub text: String,
}

/// The whole file: its statements and the trivia after the last one.
#[derive(Debug)]
pub struct File {
    pub statements: Vec<Statement>,
    pub trailing: Vec<Trivia>,
}

enum Macro {
    Object(Vec<Token>),
    /// Its parameters and body.
    Function(Vec<String>, Vec<Token>),
}

struct Parser<'s> {
    src: &'s Source,
    toks: Vec<Token>,
    i: usize,
    /// Tokens of macro expansions, read before `toks[i]`.
    queue: VecDeque<Token>,
    expanded: usize,
    macros: HashMap<String, Macro>,
    /// Trivia of the next token, already looked at.
    pending: Vec<Trivia>,
    /// Trivia passed inside the current piece.
    inner: Vec<Trivia>,
    /// The text of the tokens read, for `Statement::text`.
    consumed: Vec<String>,
    depth: usize,
}

type PResult<T> = Result<T, Diagnostic>;

/// Reads a 3.0 file.
pub fn parse(src: &Source, toks: Vec<Token>) -> PResult<File> {
    let mut p = Parser {
        src,
        toks,
        i: 0,
        queue: VecDeque::new(),
        expanded: 0,
        macros: HashMap::new(),
        pending: Vec::new(),
        inner: Vec::new(),
        consumed: Vec::new(),
        depth: 0,
    };
    let mut statements = Vec::new();
    loop {
        if p.peek_kind() == Kind::Eof {
            break;
        }
        statements.push(p.statement(false)?);
    }
    let trailing = p.take_before();
    Ok(File {
        statements,
        trailing,
    })
}

/// The name, parameters (for a macro with arguments) and body of a
/// `#define`, or `None` for another directive.
fn directive_define(text: &str) -> Option<(&str, Option<Vec<String>>, &str)> {
    let rest = text.strip_prefix('#')?.trim_start();
    let rest = rest.strip_prefix("define")?;
    if !rest.starts_with([' ', '\t']) {
        return None;
    }
    let rest = rest.trim_start();
    let end = rest
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    let name = &rest[..end];
    if name.is_empty() {
        return None;
    }
    let after = &rest[end..];
    match after.strip_prefix('(') {
        Some(params) => {
            let close = params.find(')')?;
            let list = params[..close]
                .split(',')
                .map(|p| p.trim().to_string())
                .filter(|p| !p.is_empty())
                .collect();
            Some((name, Some(list), &params[close + 1..]))
        }
        None => Some((name, None, after)),
    }
}

fn directive_undef(text: &str) -> Option<&str> {
    let rest = text.strip_prefix('#')?.trim_start();
    let rest = rest.strip_prefix("undef")?.trim();
    (!rest.is_empty()).then_some(rest)
}

impl Parser<'_> {
    fn note_directives(&mut self, trivia: &[Trivia]) {
        for t in trivia {
            let Trivia::Directive { text, pos } = t else {
                continue;
            };
            if let Some((name, params, body)) = directive_define(text) {
                let body = body.replace("\\\r\n", " ").replace("\\\n", " ");
                // A body 3.0 could not have read is the preprocessor's
                // business: it is never expanded here.
                let Ok(mut toks) = super::lexer::tokenize(self.src, &body) else {
                    self.macros.remove(name);
                    continue;
                };
                toks.pop();
                for t in &mut toks {
                    t.pos = *pos;
                    t.leading.clear();
                }
                let m = match params {
                    None => Macro::Object(toks),
                    Some(params) => Macro::Function(params, toks),
                };
                self.macros.insert(name.to_string(), m);
            } else if let Some(name) = directive_undef(text) {
                self.macros.remove(name);
            }
        }
    }

    /// Moves the next token's trivia to `pending`, noting macros.
    fn fill(&mut self) {
        if self.queue.is_empty() && !self.toks[self.i].leading.is_empty() {
            let t = std::mem::take(&mut self.toks[self.i].leading);
            self.note_directives(&t);
            self.pending.extend(t);
        }
    }

    fn peek(&mut self) -> &Token {
        self.fill();
        match self.queue.front() {
            Some(t) => t,
            None => &self.toks[self.i],
        }
    }

    fn peek_kind(&mut self) -> Kind {
        self.peek().kind.clone()
    }

    fn peek_word(&mut self) -> Option<String> {
        let t = self.peek();
        (t.kind == Kind::Word).then(|| t.text.clone())
    }

    fn bump(&mut self) -> Token {
        self.fill();
        let pending = std::mem::take(&mut self.pending);
        self.inner.extend(pending);
        let t = match self.queue.pop_front() {
            Some(t) => t,
            None => {
                let t = self.toks[self.i].clone();
                if t.kind != Kind::Eof {
                    self.i += 1;
                }
                t
            }
        };
        self.consumed.push(t.text.clone());
        t
    }

    fn take_before(&mut self) -> Vec<Trivia> {
        self.fill();
        std::mem::take(&mut self.pending)
    }

    fn take_inner(&mut self) -> Vec<Trivia> {
        std::mem::take(&mut self.inner)
    }

    fn describe(t: &Token) -> String {
        match t.kind {
            Kind::Num(_) => format!("the number `{}`", t.text),
            Kind::Word if is_keyword(&t.text) => format!("the keyword `{}`", t.text),
            Kind::Word => format!("`{}`", t.text),
            Kind::Punct(c) => format!("`{c}`"),
            Kind::Eof => "the end of the file".into(),
        }
    }

    fn unexpected(&mut self, what: &str, after: &str) -> Diagnostic {
        let t = self.peek().clone();
        self.src.error(
            format!(
                "expected {what} after `{after}`, found {}",
                Self::describe(&t)
            ),
            t.pos,
        )
    }

    /// If the next token is a name defined as a macro of several tokens,
    /// replaces it with them (true). A function-like macro is an error.
    fn expand(&mut self) -> PResult<bool> {
        let Some(word) = self.peek_word() else {
            return Ok(false);
        };
        match self.macros.get(&word) {
            // A lone number stays a name, for the 4.0 preprocessor.
            Some(Macro::Object(body))
                if !(body.len() == 1 && matches!(body[0].kind, Kind::Num(_))) =>
            {
                let body = body.clone();
                let at = self.peek().pos;
                // The name goes; its expansion comes in its place.
                self.bump();
                self.consumed.pop();
                self.push_expansion(&word, body, at)?;
                Ok(true)
            }
            Some(Macro::Function(params, body)) => {
                let (params, body) = (params.clone(), body.clone());
                if self.second_kind() != Kind::Punct('(') {
                    // Not a call: the preprocessor leaves the name alone.
                    return Ok(false);
                }
                let at = self.peek().pos;
                self.bump();
                self.consumed.pop();
                let args = self.macro_args(&word, at)?;
                if args.len() != params.len()
                    && !(params.is_empty() && args.len() == 1 && args[0].is_empty())
                {
                    return Err(self.src.error(
                        format!(
                            "macro `{word}` takes {} arguments, not {}",
                            params.len(),
                            args.len()
                        ),
                        at,
                    ));
                }
                let mut out = Vec::new();
                for t in body {
                    match params
                        .iter()
                        .position(|p| t.kind == Kind::Word && *p == t.text)
                    {
                        Some(k) => out.extend(args[k].iter().cloned()),
                        None => out.push(t),
                    }
                }
                self.push_expansion(&word, out, at)?;
                Ok(true)
            }
            _ => Ok(false),
        }
    }

    fn push_expansion(&mut self, word: &str, body: Vec<Token>, at: Pos) -> PResult<()> {
        self.expanded += body.len() + 1;
        if self.expanded > MAX_EXPANDED_TOKENS {
            return Err(self.src.error(
                format!(
                    "macros expand to more than {MAX_EXPANDED_TOKENS} tokens here (at `{word}`): \
                     one that expands into itself?"
                ),
                at,
            ));
        }
        for mut t in body.into_iter().rev() {
            t.pos = at;
            self.queue.push_front(t);
        }
        Ok(())
    }

    /// The kind of the token after the next one.
    fn second_kind(&mut self) -> Kind {
        self.fill();
        let t = match self.queue.len() {
            0 => self.toks.get(self.i + 1),
            1 => self.toks.get(self.i),
            _ => self.queue.get(1),
        };
        t.map_or(Kind::Eof, |t| t.kind.clone())
    }

    /// The arguments of a macro call, from its `(` to its `)`.
    fn macro_args(&mut self, word: &str, at: Pos) -> PResult<Vec<Vec<Token>>> {
        self.bump();
        let mut args = vec![Vec::new()];
        let mut depth = 0usize;
        loop {
            let t = self.bump();
            self.consumed.pop();
            match t.kind {
                Kind::Eof => {
                    return Err(self
                        .src
                        .error(format!("the call of macro `{word}` has no closing `)`"), at));
                }
                Kind::Punct(')') if depth == 0 => return Ok(args),
                Kind::Punct(',') if depth == 0 => args.push(Vec::new()),
                ref k => {
                    match k {
                        Kind::Punct('(') => depth += 1,
                        Kind::Punct(')') => depth -= 1,
                        _ => {}
                    }
                    if let Some(last) = args.last_mut() {
                        last.push(t);
                    }
                }
            }
        }
    }

    /// Whether a number comes next (a literal, or a name that is not a
    /// keyword), expanding macros on the way.
    fn num_next(&mut self) -> PResult<bool> {
        loop {
            if self.expand()? {
                continue;
            }
            let t = self.peek();
            return Ok(match t.kind {
                Kind::Num(_) => true,
                Kind::Word => !is_keyword(&t.text),
                _ => false,
            });
        }
    }

    fn num(&mut self, what: &str, after: &str) -> PResult<Num> {
        if !self.num_next()? {
            return Err(self.unexpected(what, after));
        }
        let t = self.bump();
        Ok(Num {
            value: match t.kind {
                Kind::Num(v) => Some(v),
                _ => None,
            },
            text: t.text,
            pos: t.pos,
        })
    }

    fn vec3(&mut self, what: &str, after: &str) -> PResult<Vec3> {
        Ok([
            self.num(what, after)?,
            self.num(what, after)?,
            self.num(what, after)?,
        ])
    }

    /// All the numbers that come next.
    fn nums(&mut self, after: &str) -> PResult<Vec<Num>> {
        let mut out = Vec::new();
        while self.num_next()? {
            out.push(self.num("a number", after)?);
        }
        Ok(out)
    }

    fn word(&mut self, what: &str, after: &str) -> PResult<Word> {
        match self.peek_word() {
            Some(w) if !is_keyword(&w) => {
                let t = self.bump();
                Ok(Word {
                    text: t.text,
                    pos: t.pos,
                })
            }
            _ => Err(self.unexpected(what, after)),
        }
    }

    fn opt_word(&mut self) -> Option<Word> {
        match self.peek_word() {
            Some(w) if !is_keyword(&w) => {
                let t = self.bump();
                Some(Word {
                    text: t.text,
                    pos: t.pos,
                })
            }
            _ => None,
        }
    }

    fn is_next(&mut self, kw: &str) -> bool {
        self.peek_word().as_deref() == Some(kw)
    }

    fn piece<T>(&mut self, read: impl FnOnce(&mut Self, Pos) -> PResult<T>) -> PResult<Piece<T>> {
        let before = self.take_before();
        // Trivia of an enclosing piece stays with it.
        let outer = self.take_inner();
        let pos = self.peek().pos;
        let item = read(self, pos)?;
        let inside = std::mem::replace(&mut self.inner, outer);
        Ok(Piece {
            item,
            before,
            inside,
            pos,
        })
    }

    fn transforms(&mut self) -> PResult<Vec<Piece<Transform>>> {
        let mut out = Vec::new();
        loop {
            while self.expand()? {}
            let Some(kw) = self.peek_word() else {
                return Ok(out);
            };
            let t = match kw.as_str() {
                "translate" => self.piece(|p, _| {
                    p.bump();
                    Ok(Transform::Translate(p.vec3("a vector", "translate")?))
                })?,
                "scale" => self.piece(|p, _| {
                    p.bump();
                    Ok(Transform::Scale(p.vec3("a number", "scale")?))
                })?,
                "rotate" => self.piece(|p, _| {
                    p.bump();
                    let axis = p.vec3("an axis", "rotate")?;
                    Ok(Transform::Rotate(axis, p.num("an angle", "rotate")?))
                })?,
                "transform" => self.piece(|p, pos| {
                    p.bump();
                    let nums = p.nums("transform")?;
                    if nums.len() != 9 && nums.len() != 12 {
                        return Err(p.src.error(
                            format!("`transform` takes 9 or 12 numbers, not {}", nums.len()),
                            pos,
                        ));
                    }
                    Ok(Transform::Matrix(nums))
                })?,
                _ => return Ok(out),
            };
            out.push(t);
        }
    }

    fn textures(&mut self) -> PResult<Vec<Texture>> {
        let mut out = Vec::new();
        loop {
            while self.expand()? {}
            if !self.is_next("texture") {
                return Ok(out);
            }
            let kind = self.piece(|p, _| {
                p.bump();
                let Some(name) = p.peek_word() else {
                    return Err(p.unexpected("a texture name", "texture"));
                };
                Ok(match name.as_str() {
                    "checker" => {
                        p.bump();
                        TextureKind::Checker(p.word("a surface name", "checker")?)
                    }
                    "blotch" => {
                        p.bump();
                        let mix = p.num("a blend factor", "blotch")?;
                        TextureKind::Blotch(mix, p.word("a surface name", "blotch")?)
                    }
                    "bump" => {
                        p.bump();
                        TextureKind::Bump(p.num("a scale", "bump")?)
                    }
                    "marble" => {
                        p.bump();
                        TextureKind::Marble(p.opt_word())
                    }
                    "fbm" => {
                        p.bump();
                        let mut nums = Vec::new();
                        for _ in 0..6 {
                            nums.push(p.num("a number", "fbm")?);
                        }
                        TextureKind::Fbm(nums, p.opt_word())
                    }
                    "fbmbump" => {
                        p.bump();
                        let mut nums = Vec::new();
                        for _ in 0..5 {
                            nums.push(p.num("a number", "fbmbump")?);
                        }
                        TextureKind::Fbmbump(nums)
                    }
                    "wood" => {
                        p.bump();
                        TextureKind::Wood
                    }
                    "gloss" => {
                        p.bump();
                        TextureKind::Gloss(p.num("a glossiness", "gloss")?)
                    }
                    _ => return Err(p.unexpected("a texture name", "texture")),
                })
            })?;
            let transforms = self.transforms()?;
            out.push(Texture { kind, transforms });
        }
    }

    fn shape(&mut self, kw: &str, pos: Pos) -> PResult<Shape> {
        Ok(match kw {
            "sphere" => {
                let radius = self.num("a radius", kw)?;
                Shape::Sphere {
                    radius,
                    center: self.vec3("a center", kw)?,
                }
            }
            "box" => Shape::Box {
                center: self.vec3("a center", kw)?,
                size: self.vec3("a size", kw)?,
            },
            "plane" => Shape::Plane {
                normal: self.vec3("a normal", kw)?,
                point: self.vec3("a point", kw)?,
            },
            "cylinder" => Shape::Cylinder {
                base: self.vec3("a base point", kw)?,
                apex: self.vec3("an apex point", kw)?,
                radius: self.num("a radius", kw)?,
            },
            "cone" => Shape::Cone {
                base: self.vec3("a base point", kw)?,
                apex: self.vec3("an apex point", kw)?,
                base_radius: self.num("a base radius", kw)?,
                apex_radius: self.num("an apex radius", kw)?,
            },
            "triangle" | "poly" => {
                let nums = self.nums(kw)?;
                let ok = if kw == "triangle" {
                    nums.len() == 9 || nums.len() == 18
                } else {
                    nums.len() >= 9 && nums.len() % 3 == 0
                };
                if !ok {
                    let want = if kw == "triangle" {
                        "9 numbers (3 vertices) or 18 (vertices and normals)"
                    } else {
                        "3 vertices or more, 3 numbers each"
                    };
                    return Err(self.src.error(
                        format!("`{kw}` takes {want}, not {} numbers", nums.len()),
                        pos,
                    ));
                }
                let mut it = nums.into_iter();
                let mut v = Vec::new();
                while let (Some(x), Some(y), Some(z)) = (it.next(), it.next(), it.next()) {
                    v.push([x, y, z]);
                }
                if kw == "triangle" {
                    Shape::Triangle(v)
                } else {
                    Shape::Poly(v)
                }
            }
            "heightfield" => Shape::Heightfield(self.word("a file name", kw)?),
            "superq" => Shape::Superq {
                center: self.vec3("a center", kw)?,
                size: self.vec3("a size", kw)?,
                power: self.num("a power", kw)?,
            },
            _ => unreachable!("only primitive keywords reach here"),
        })
    }

    fn object(&mut self, kw: &str) -> PResult<ObjectStmt> {
        let head = self.piece(|p, pos| {
            p.bump();
            if kw == "object" {
                return Ok(Head::Child {
                    name: p.word("an object name", "object")?,
                });
            }
            let surf = p.word("a surface name", kw)?;
            let shape = Box::new(p.shape(kw, pos)?);
            Ok(Head::Prim { surf, shape })
        })?;
        let transforms = self.transforms()?;
        let textures = self.textures()?;
        Ok(ObjectStmt {
            head,
            transforms,
            textures,
        })
    }

    fn define(&mut self) -> PResult<Define> {
        let at = self.peek().pos;
        self.bump();
        let name = self.word("a name", "define")?;
        self.depth += 1;
        if self.depth > MAX_DEFINE_DEPTH {
            return Err(self.src.error(
                format!("definitions are nested more than {MAX_DEFINE_DEPTH} deep"),
                at,
            ));
        }
        let mut body = Vec::new();
        loop {
            while self.expand()? {}
            if self.is_next("defend") {
                break;
            }
            if self.peek_kind() == Kind::Eof {
                let t = self.peek().clone();
                return Err(self
                    .src
                    .error(format!("`define {}` has no `defend`", name.text), at))
                .map_err(|mut d: Diagnostic| {
                    d.note = Some(format!(
                        "the file ends at line {} inside the definition",
                        t.pos.line
                    ));
                    d
                });
            }
            body.push(self.statement(true)?);
        }
        self.depth -= 1;
        let before_end = self.take_before();
        self.bump();
        let textures = self.textures()?;
        Ok(Define {
            name,
            body,
            before_end,
            textures,
        })
    }

    fn statement(&mut self, in_define: bool) -> PResult<Statement> {
        while self.expand()? {}
        let before = self.take_before();
        let outer = self.take_inner();
        let start = self.consumed.len();
        let t = self.peek().clone();
        let pos = t.pos;
        let kw = match t.kind {
            Kind::Word if is_keyword(&t.text) => t.text.clone(),
            _ => {
                return Err(self.src.error(
                    format!(
                        "expected a Rayshade 3.0 statement, found {}",
                        Self::describe(&t)
                    ),
                    pos,
                ));
            }
        };
        let allowed_in_define = matches!(
            kw.as_str(),
            "sphere"
                | "box"
                | "plane"
                | "cylinder"
                | "cone"
                | "triangle"
                | "poly"
                | "heightfield"
                | "superq"
                | "object"
                | "surface"
                | "list"
                | "grid"
                | "define"
        );
        if in_define && !allowed_in_define {
            return Err(self.src.error(
                format!("`{kw}` cannot appear inside a definition (`define` ... `defend`)"),
                pos,
            ));
        }
        let stmt = match kw.as_str() {
            "sphere" | "box" | "plane" | "cylinder" | "cone" | "triangle" | "poly"
            | "heightfield" | "superq" | "object" => Stmt::Object(self.object(&kw)?),
            "define" => Stmt::Define(Box::new(self.define()?)),
            _ => {
                self.bump();
                self.setting(&kw, pos)?
            }
        };
        let inside = std::mem::replace(&mut self.inner, outer);
        // Only settings are ever quoted; a definition's text could be the
        // whole file, at every level of nesting.
        let text = match stmt {
            Stmt::Object(_) | Stmt::Define(_) => String::new(),
            _ => self.consumed[start..].join(" "),
        };
        self.consumed.truncate(start);
        Ok(Statement {
            stmt,
            before,
            inside,
            pos,
            text,
        })
    }

    /// The statements other than objects, after their keyword.
    fn setting(&mut self, kw: &str, pos: Pos) -> PResult<Stmt> {
        Ok(match kw {
            "eyep" => {
                let v = self.vec3("a point", kw)?;
                Stmt::Eyep(v, self.transforms()?)
            }
            "lookp" => Stmt::Lookp(self.vec3("a point", kw)?),
            "up" => Stmt::Up(self.vec3("a vector", kw)?),
            "fov" => {
                let h = self.num("an angle", kw)?;
                let v = if self.num_next()? {
                    Some(self.num("an angle", kw)?)
                } else {
                    None
                };
                Stmt::Fov(h, v)
            }
            "screen" | "resolution" => {
                let x = self.num("a width", kw)?;
                Stmt::Screen(x, self.num("a height", kw)?)
            }
            "aperture" => Stmt::Aperture(self.num("a radius", kw)?),
            "focaldist" => Stmt::Focaldist(self.num("a distance", kw)?),
            "maxdepth" => Stmt::Maxdepth(self.num("a depth", kw)?),
            "samples" => Stmt::Samples(self.num("a number", kw)?),
            "jittered" => Stmt::Jittered,
            "adaptive" => Stmt::Adaptive(self.num("a number", kw)?),
            "contrast" => Stmt::Contrast(self.vec3("three numbers", kw)?),
            "cutoff" => Stmt::Cutoff(self.num("a number", kw)?),
            "background" => Stmt::Background(self.vec3("a colour", kw)?),
            "light" => {
                let intensity = self.nums(kw)?;
                if intensity.len() != 1 && intensity.len() != 3 {
                    return Err(self.src.error(
                        format!(
                            "`light` takes one brightness or a colour (3 numbers), not {} numbers",
                            intensity.len()
                        ),
                        pos,
                    ));
                }
                let kind = match self.peek_word().as_deref() {
                    Some("point") => {
                        self.bump();
                        LightKind::Point(self.vec3("a position", "point")?)
                    }
                    Some("directional") => {
                        self.bump();
                        LightKind::Directional(self.vec3("a direction", "directional")?)
                    }
                    Some("extended") => {
                        self.bump();
                        let at = self.vec3("a position", "extended")?;
                        LightKind::Extended(at, self.num("a radius", "extended")?)
                    }
                    _ => {
                        return Err(
                            self.unexpected("`point`, `directional` or `extended`", "light")
                        );
                    }
                };
                Stmt::Light { intensity, kind }
            }
            "surface" => {
                let name = self.word("a surface name", kw)?;
                let nums = self.nums(kw)?;
                if nums.len() != 13 && nums.len() != 15 {
                    return Err(self.src.error(
                        format!(
                            "a 3.0 surface takes 13 numbers (ambient, diffuse and specular colours, \
                             specular power, reflectance, transparency, index) or 15 (and \
                             translucency, its power), not {}",
                            nums.len()
                        ),
                        pos,
                    ));
                }
                Stmt::Surface { name, nums }
            }
            "outfile" => Stmt::Outfile(self.word("a file name", kw)?),
            "list" => Stmt::List,
            "grid" => Stmt::Grid(self.vec3("three voxel counts", kw)?),
            "fog" => {
                let thin = self.num("a thinness", kw)?;
                Stmt::Fog(thin, self.vec3("a colour", kw)?)
            }
            "mist" => {
                let color = self.vec3("a colour", kw)?;
                let trans = self.vec3("a transmissivity", kw)?;
                let zero = self.num("a base altitude", kw)?;
                Stmt::Mist(color, trans, zero, self.num("a scale", kw)?)
            }
            "endfile" => Stmt::Endfile,
            "defend" => {
                return Err(self.src.error("`defend` without a `define` before it", pos));
            }
            other => {
                return Err(self
                    .src
                    .error(format!("`{other}` cannot start a statement"), pos));
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::lexer::tokenize;
    use super::*;

    fn file(s: &str) -> PResult<File> {
        let src = Source::new("t.ray", s);
        let toks = tokenize(&src, s)?;
        parse(&src, toks)
    }

    #[test]
    fn optional_parts_are_told_apart_by_what_follows() {
        let f = file("fov 30\nfov 30 20\nlight 1 point 0 0 1\nlight 1 .5 0 directional 0 0 1\n")
            .unwrap();
        assert!(matches!(f.statements[0].stmt, Stmt::Fov(_, None)));
        assert!(matches!(f.statements[1].stmt, Stmt::Fov(_, Some(_))));
        assert!(
            matches!(&f.statements[3].stmt, Stmt::Light { intensity, .. } if intensity.len() == 3)
        );
        let f = file("sphere s 1 0 0 0 texture marble map.cm scale 2 2 2 texture wood").unwrap();
        let Stmt::Object(o) = &f.statements[0].stmt else {
            panic!()
        };
        assert!(o.transforms.is_empty());
        assert_eq!(o.textures.len(), 2);
        assert!(
            matches!(&o.textures[0].kind.item, TextureKind::Marble(Some(w)) if w.text == "map.cm")
        );
        assert_eq!(o.textures[0].transforms.len(), 1);
    }

    #[test]
    fn macros_of_several_tokens_expand_and_others_stay_names() {
        let f = file("#define ORIGIN 0 0 0\n#define R 2\nsphere s R ORIGIN\n").unwrap();
        let Stmt::Object(o) = &f.statements[0].stmt else {
            panic!()
        };
        let Head::Prim { shape, .. } = &o.head.item else {
            panic!()
        };
        let Shape::Sphere { radius, center } = &**shape else {
            panic!()
        };
        assert_eq!(radius.text, "R");
        assert_eq!(radius.value, None);
        assert_eq!(center[2].value, Some(0.0));
        assert_eq!(center[2].pos.line, 3, "expanded tokens point at the use");
        // The directives stay with the statement that follows them.
        assert_eq!(f.statements[0].before.len(), 2);
    }

    #[test]
    fn macro_loops_and_macros_with_arguments_are_errors() {
        let e = file("#define A A A\nsphere s A 0 0 0\n").unwrap_err();
        assert!(e.message.contains("expands into itself"), "{}", e.message);
        let e = file("#define BALL(x) sphere s 1 x 0 0\nBALL(1, 2)\n").unwrap_err();
        assert!(
            e.message.contains("takes 1 arguments, not 2"),
            "{}",
            e.message
        );
        let e = file("#define BALL(x) sphere s 1 x 0 0\nBALL(1\n").unwrap_err();
        assert!(e.message.contains("no closing"), "{}", e.message);
    }

    #[test]
    fn macros_with_arguments_expand() {
        let f =
            file("#define EXPAND(x, y) scale x x y\nsphere s 1 0 0 0 EXPAND(0.7, 2)\n").unwrap();
        let Stmt::Object(o) = &f.statements[0].stmt else {
            panic!()
        };
        assert_eq!(o.transforms.len(), 1);
        let Transform::Scale(v) = &o.transforms[0].item else {
            panic!()
        };
        assert_eq!(v[0].value, Some(0.7));
        assert_eq!(v[2].value, Some(2.0));
    }

    #[test]
    fn errors_point_at_the_culprit() {
        let e = file("surface s 1 2 3\nsphere s 1 0 0 0\n").unwrap_err();
        assert_eq!(e.loc.as_ref().unwrap().line, 1);
        assert!(e.message.contains("13 numbers"));
        let e = file("sphere s 1 0 0 eyep\n").unwrap_err();
        let loc = e.loc.unwrap();
        assert_eq!((loc.line, loc.col), (1, 16));
        assert_eq!(
            e.message,
            "expected a center after `sphere`, found the keyword `eyep`"
        );
        let e = file("define a\n sphere s 1 0 0 0\n").unwrap_err();
        assert!(e.message.contains("no `defend`"));
        let e = file("define a\n eyep 0 0 0\ndefend\n").unwrap_err();
        assert!(e.message.contains("inside a definition"));
        let deep = "define a ".repeat(300);
        assert!(file(&deep).unwrap_err().message.contains("nested"));
    }

    #[test]
    fn trivia_inside_a_piece_stays_inside_it() {
        let f = file("sphere s /* r */ 1 0 0 0\n/* t */ translate 1 0 0\n").unwrap();
        let Stmt::Object(o) = &f.statements[0].stmt else {
            panic!()
        };
        assert_eq!(o.head.inside.len(), 1);
        assert_eq!(o.transforms[0].before.len(), 1);
        assert!(o.transforms[0].inside.is_empty());
        let f = file("fov /* wide */ 90\n").unwrap();
        assert_eq!(f.statements[0].text, "fov 90");
        assert_eq!(f.statements[0].inside.len(), 1);
    }
}
