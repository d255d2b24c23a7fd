//! Writing the 3.0 tree as Rayshade 4.0 text (the table in the module's
//! documentation says what each construct becomes).

use std::collections::{HashMap, HashSet};

use super::lexer::{Pos, Source, Trivia};
use super::numbers::{Val, lit, num, nums};
use super::parser::{
    Define, File, Head, LightKind, Num, ObjectStmt, Piece, Shape, Statement, Stmt, Texture,
    TextureKind, Transform, Vec3, Word,
};
use super::superq;
use crate::lang::diag::Diagnostic;
use crate::lang::keywords::Keyword;
use crate::lang::lexer::{Lexer, Pos as Pos4, SourceMap, Tok};

/// 3.0's EPSILON: a specular power below it turned highlights off.
const EPSILON: f64 = 1e-5;
/// The largest `sample` the 4.0 guide allows.
const MAX_SAMPLE: i64 = 5;
/// 3.0's default number of jittered samples (`DEFLIGHTSAMPLES`).
const JITTER_SAMPLES: i64 = 4;

/// What the whole file sets, found before anything is written.
#[derive(Default)]
struct Facts {
    eyep: bool,
    maxdepth: bool,
    cutoff: bool,
    contrast: bool,
    adaptive: bool,
    jittered: bool,
    samples: bool,
    lights: bool,
    transparent: bool,
    /// Top-level indices of the last `fog` and `mist` (3.0 kept the last
    /// of each).
    last_fog: Option<usize>,
    last_mist: Option<usize>,
}

pub struct Emitter<'s> {
    src: &'s Source,
    out: String,
    indent: usize,
    warnings: Vec<Diagnostic>,
    facts: Facts,
    /// Names that 4.0 cannot read as written, and what they become.
    renamed: HashMap<String, String>,
    /// Definitions whose contents have transformations of their own.
    transformed_defs: HashSet<String>,
}

/// Whether 4.0 reads `text` alone as one name (`want_file`: or file name).
fn reads_as_one(text: &str, want_file: bool) -> bool {
    struct Nowhere;
    impl SourceMap for Nowhere {
        fn location(&self, _: Pos4) -> crate::lang::diag::Location {
            crate::lang::diag::Location {
                file: "".into(),
                line: 0,
                col: 0,
                len: 0,
                text: None,
            }
        }
    }
    let mut lexer = Lexer::new(text, &Nowhere);
    let first = lexer.next_token();
    let second = lexer.next_token();
    match (first, second) {
        (Ok(a), Ok(b)) if b.tok == Tok::Eof => match a.tok {
            Tok::Name(s) => s == text,
            Tok::FileName(s) => want_file && s == text,
            _ => false,
        },
        _ => false,
    }
}

fn vec3(v: &Vec3) -> String {
    nums(v.iter())
}

fn vals(v: &[Val]) -> String {
    v.iter().map(Val::write).collect::<Vec<_>>().join(" ")
}

fn zero(n: &Num) -> bool {
    n.value == Some(0.0)
}

fn all_zero(ns: &[Num]) -> bool {
    ns.iter().all(zero)
}

impl<'s> Emitter<'s> {
    pub fn new(src: &'s Source) -> Emitter<'s> {
        Emitter {
            src,
            out: String::new(),
            indent: 0,
            warnings: Vec::new(),
            facts: Facts::default(),
            renamed: HashMap::new(),
            transformed_defs: HashSet::new(),
        }
    }

    pub fn finish(self) -> (String, Vec<Diagnostic>) {
        (self.out, self.warnings)
    }

    fn warn(&mut self, message: impl Into<String>, pos: Pos) {
        self.warnings.push(self.src.warning(message, pos));
    }

    // ---- text layout -------------------------------------------------

    fn at_line_start(&self) -> bool {
        self.out.is_empty() || self.out.ends_with('\n')
    }

    fn newline(&mut self) {
        if !self.at_line_start() {
            self.out.push('\n');
        }
    }

    /// Writes `s` on the current line, a space after what is there.
    fn put(&mut self, s: &str) {
        if s.is_empty() {
            return;
        }
        if self.at_line_start() {
            for _ in 0..self.indent {
                self.out.push('\t');
            }
        } else if !self.out.ends_with([' ', '\t']) {
            self.out.push(' ');
        }
        self.out.push_str(s);
    }

    fn line(&mut self, s: &str) {
        self.newline();
        self.put(s);
        self.newline();
    }

    fn trivia(&mut self, trivia: &[Trivia]) {
        for t in trivia {
            match t {
                Trivia::Blank => {
                    self.newline();
                    if !self.out.is_empty() && !self.out.ends_with("\n\n") {
                        self.out.push('\n');
                    }
                }
                Trivia::Comment { text, own_line } => {
                    if *own_line {
                        self.line(text);
                    } else if self.out.ends_with('\n') && !self.out.ends_with("\n\n") {
                        // It followed the end of the statement before.
                        self.out.pop();
                        self.out.push(' ');
                        self.out.push_str(text);
                        self.out.push('\n');
                    } else {
                        self.put(text);
                        // A comment inside a statement may have spanned
                        // lines; what follows starts a new one.
                        if text.contains('\n') {
                            self.newline();
                        }
                    }
                }
                Trivia::Directive { text, pos } => {
                    let directive = text.trim_start_matches('#').trim_start();
                    if directive.starts_with("include") {
                        self.warn(
                            "the included file is kept as it is and read as 4.0: if it is \
                             written for 3.0, convert it too and include the converted file",
                            *pos,
                        );
                    }
                    self.newline();
                    self.out.push_str(text);
                    self.out.push('\n');
                }
            }
        }
    }

    /// Trivia found between the tokens of one part: comments follow the
    /// part; a preprocessor line cannot stay inside it.
    fn trivia_inside(&mut self, trivia: &[Trivia]) {
        for t in trivia {
            if let Trivia::Directive { text, pos } = t {
                let first = text.lines().next().unwrap_or("").to_string();
                self.warn(
                    format!(
                        "the preprocessor line `{first}` is inside a 3.0 statement; \
                         it is moved after that part of the statement"
                    ),
                    *pos,
                );
            }
        }
        self.trivia(trivia);
    }

    // ---- names ---------------------------------------------------------

    fn collect_names(&self, stmts: &[Statement], out: &mut Vec<Word>) {
        let textures = |ts: &[Texture], out: &mut Vec<Word>| {
            for t in ts {
                match &t.kind.item {
                    TextureKind::Checker(w) | TextureKind::Blotch(_, w) => out.push(w.clone()),
                    _ => {}
                }
            }
        };
        for s in stmts {
            match &s.stmt {
                Stmt::Surface { name, .. } => out.push(name.clone()),
                Stmt::Object(o) => {
                    match &o.head.item {
                        Head::Prim { surf, .. } => out.push(surf.clone()),
                        Head::Child { name } => out.push(name.clone()),
                    }
                    textures(&o.textures, out);
                }
                Stmt::Define(d) => {
                    out.push(d.name.clone());
                    self.collect_names(&d.body, out);
                    textures(&d.textures, out);
                }
                _ => {}
            }
        }
    }

    /// Gives every name 4.0 cannot read (a 4.0 keyword such as `body` or
    /// `tile`, or characters 4.0 names lack) a new one.
    fn plan_names(&mut self, file: &File) {
        let mut words = Vec::new();
        self.collect_names(&file.statements, &mut words);
        let taken: HashSet<String> = words.iter().map(|w| w.text.clone()).collect();
        let mut used = taken.clone();
        for w in words {
            if self.renamed.contains_key(&w.text) || reads_as_one(&w.text, false) {
                continue;
            }
            let mut base: String = w
                .text
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            if !base.starts_with(|c: char| c.is_ascii_alphabetic()) {
                base.insert(0, 'n');
            }
            let mut new = base.clone();
            while used.contains(&new) || Keyword::from_text(&new).is_some() {
                new.push('_');
            }
            used.insert(new.clone());
            let why = if Keyword::from_text(&w.text).is_some() {
                "is a keyword in 4.0"
            } else {
                "is not a name in 4.0's syntax"
            };
            self.warn(
                format!("`{}` {why}; it is renamed `{new}` everywhere", w.text),
                w.pos,
            );
            self.renamed.insert(w.text.clone(), new);
        }
    }

    fn name(&self, w: &Word) -> String {
        self.renamed
            .get(&w.text)
            .cloned()
            .unwrap_or_else(|| w.text.clone())
    }

    fn file_name(&self, w: &Word) -> Result<String, Diagnostic> {
        if reads_as_one(&w.text, true) {
            Ok(w.text.clone())
        } else {
            Err(self.src.error(
                format!(
                    "the file name `{}` cannot be written in 4.0's syntax (each part of a path must start with a letter)",
                    w.text
                ),
                w.pos,
            ))
        }
    }

    // ---- facts ---------------------------------------------------------

    fn survey(&mut self, stmts: &[Statement], top: bool) {
        for (i, s) in stmts.iter().enumerate() {
            match &s.stmt {
                Stmt::Eyep(..) => self.facts.eyep = true,
                Stmt::Maxdepth(_) => self.facts.maxdepth = true,
                Stmt::Cutoff(_) => self.facts.cutoff = true,
                Stmt::Contrast(_) => self.facts.contrast = true,
                Stmt::Adaptive(_) => self.facts.adaptive = true,
                Stmt::Jittered => self.facts.jittered = true,
                Stmt::Samples(_) => self.facts.samples = true,
                Stmt::Light { .. } => self.facts.lights = true,
                Stmt::Surface { nums, .. } if !zero(&nums[11]) => self.facts.transparent = true,
                Stmt::Fog(..) if top => self.facts.last_fog = Some(i),
                Stmt::Mist(..) if top => self.facts.last_mist = Some(i),
                Stmt::Define(d) => self.survey(&d.body, false),
                _ => {}
            }
        }
    }

    /// Whether an instance of this object puts transformations between a
    /// texture on it and the primitives.
    fn has_inner_transforms(&self, head: &Head) -> bool {
        match head {
            Head::Child { name } => self.transformed_defs.contains(&name.text),
            Head::Prim { .. } => false,
        }
    }

    fn define_has_transforms(&self, d: &Define) -> bool {
        d.body.iter().any(|s| match &s.stmt {
            Stmt::Object(o) => !o.transforms.is_empty() || self.has_inner_transforms(&o.head.item),
            _ => false,
        })
    }

    // ---- the file ------------------------------------------------------

    pub fn file(&mut self, file: &File) -> Result<(), Diagnostic> {
        self.plan_names(file);
        self.survey(&file.statements, true);
        self.line("/* Converted from Rayshade 3.0 by rsconvert */");
        self.defaults();
        for (i, s) in file.statements.iter().enumerate() {
            self.statement(s, Some(i), file)?;
        }
        self.trivia(&file.trailing);
        self.newline();
        Ok(())
    }

    /// Settings 3.0 and 4.0 give different defaults, where the file does
    /// not set them.
    fn defaults(&mut self) {
        let f = &self.facts;
        let mut lines = Vec::new();
        if !f.eyep {
            lines.push("eyep 0 20 0".to_string());
        }
        if !f.maxdepth {
            lines.push("maxdepth 3".into());
        }
        if !f.cutoff {
            lines.push("cutoff 0.001".into());
        }
        if f.jittered {
            if !f.samples {
                lines.push(format!("sample {JITTER_SAMPLES}"));
            }
        } else {
            if !f.contrast {
                lines.push("contrast 0.25 0.2 0.4".into());
            }
            if !f.adaptive {
                lines.push("sample 2".into());
            }
        }
        if f.transparent {
            // 4.0 lets light through transparent objects unless told
            // otherwise; 3.0 did only with -c.
            lines.push("shadowtransp".into());
        }
        if !f.lights {
            // 4.0 adds a light to a scene that has none; 3.0 lit it with
            // the ambient colours alone.
            lines.push("light 0 directional 0 0 1".into());
        }
        if lines.is_empty() {
            return;
        }
        self.line("/* Rayshade 3.0's defaults, where 4.0's differ */");
        for l in lines {
            self.line(&l);
        }
    }

    /// The statement quoted in a comment.
    fn commented(&mut self, s: &Statement, why: &str) {
        self.line(&format!("/* {}: {why} */", s.text));
    }

    fn statement(
        &mut self,
        s: &Statement,
        top_index: Option<usize>,
        file: &File,
    ) -> Result<(), Diagnostic> {
        self.trivia(&s.before);
        let jittered = self.facts.jittered;
        match &s.stmt {
            Stmt::Object(o) => self.object(o)?,
            Stmt::Define(d) => self.define(d)?,
            Stmt::Eyep(v, xf) => {
                let text = self.eyep(v, xf, s.pos)?;
                self.line(&text);
            }
            Stmt::Lookp(v) => self.line(&format!("lookp {}", vec3(v))),
            Stmt::Up(v) => self.line(&format!("up {}", vec3(v))),
            Stmt::Fov(h, v) => match v {
                Some(v) => self.line(&format!("fov {} {}", num(h), num(v))),
                None => self.line(&format!("fov {}", num(h))),
            },
            Stmt::Screen(x, y) => self.line(&format!("screen {} {}", num(x), num(y))),
            Stmt::Aperture(n) => self.line(&format!("aperture {}", num(n))),
            Stmt::Focaldist(n) => self.line(&format!("focaldist {}", num(n))),
            Stmt::Maxdepth(n) => self.line(&format!("maxdepth {}", num(n))),
            Stmt::Cutoff(n) => self.line(&format!("cutoff {}", num(n))),
            Stmt::Background(c) => self.line(&format!("background {}", vec3(c))),
            Stmt::Samples(n) => {
                if jittered {
                    self.line(&format!("sample {}", num(n)));
                } else {
                    self.warn(
                        "in 3.0's adaptive sampling `samples` set how many shadow rays went to \
                         each extended light; 4.0 has no such setting (it samples them once per \
                         pixel sample), so this is left as a comment",
                        s.pos,
                    );
                    self.commented(s, "no 4.0 equivalent outside jittered sampling");
                }
            }
            Stmt::Jittered => {
                // 4.0 samples adaptively; no contrast is low enough to
                // stop it supersampling every pixel, as 3.0 did here.
                self.line("/* jittered: 4.0 always jitters; every pixel is fully sampled */");
                self.line("contrast 0 0 0");
            }
            Stmt::Adaptive(n) => {
                if jittered {
                    self.warn(
                        "`adaptive` has no effect in a 3.0 scene that says `jittered`",
                        s.pos,
                    );
                    self.commented(s, "overridden by `jittered` in 3.0");
                } else {
                    let text = self.adaptive(n);
                    self.line(&text);
                }
            }
            Stmt::Contrast(c) => {
                if jittered {
                    self.warn(
                        "`contrast` has no effect in a 3.0 scene that says `jittered`",
                        s.pos,
                    );
                    self.commented(s, "no effect with `jittered` in 3.0");
                } else {
                    self.line(&format!("contrast {}", vec3(c)));
                }
            }
            Stmt::Light { intensity, kind } => {
                let i = nums(intensity.iter());
                let text = match kind {
                    LightKind::Point(v) => format!("light {i} point {}", vec3(v)),
                    LightKind::Directional(v) => format!("light {i} directional {}", vec3(v)),
                    LightKind::Extended(v, r) => {
                        format!("light {i} extended {} {}", num(r), vec3(v))
                    }
                };
                self.line(&text);
            }
            Stmt::Surface { name, nums } => self.surface(name, nums, s.pos),
            Stmt::Outfile(w) => {
                let f = self.file_name(w)?;
                self.line(&format!("outfile {f}"));
            }
            Stmt::List => self.commented(s, "the World is a list in 4.0 too"),
            Stmt::Grid(_) => {
                self.warn(
                    "a `grid` outside a definition stored 3.0's World in a grid; 4.0 has no such \
                     setting (the picture is the same), so this is left as a comment",
                    s.pos,
                );
                self.commented(s, "no 4.0 equivalent for the World");
            }
            Stmt::Fog(..) | Stmt::Mist(..) => self.atmosphere(s, top_index, file),
            Stmt::Endfile => self.commented(s, "no effect"),
        }
        self.trivia(&s.inside);
        Ok(())
    }

    fn adaptive(&mut self, n: &Num) -> String {
        match n.value {
            Some(v) => {
                // 3.0 halved the pixel up to N times: 2^N sub-pixels a side.
                let levels = (v as i64).clamp(0, 62);
                let mut side = 1i64 << levels;
                if side > MAX_SAMPLE {
                    self.warn(
                        format!(
                            "`adaptive {}` subdivided pixels into {side}x{side}; 4.0 takes at most \
                             {MAX_SAMPLE}x{MAX_SAMPLE} samples, so this becomes `sample {MAX_SAMPLE}`",
                            num(n)
                        ),
                        n.pos,
                    );
                    side = MAX_SAMPLE;
                }
                format!("sample {side}")
            }
            None => format!("sample (2 ^ {})", num(n)),
        }
    }

    fn eyep(&mut self, v: &Vec3, xf: &[Piece<Transform>], pos: Pos) -> Result<String, Diagnostic> {
        if xf.is_empty() {
            return Ok(format!("eyep {}", vec3(v)));
        }
        // 4.0 reads transformations after `eyep` and ignores them: the
        // point is moved here.
        let value = |n: &Num| {
            n.value.ok_or_else(|| {
                self.src.error(
                    format!(
                        "an eye point with transformations needs plain numbers to be moved, not `{}`",
                        n.text
                    ),
                    n.pos,
                )
            })
        };
        let mut p = [value(&v[0])?, value(&v[1])?, value(&v[2])?];
        for t in xf {
            p = match &t.item {
                Transform::Translate(d) => [
                    p[0] + value(&d[0])?,
                    p[1] + value(&d[1])?,
                    p[2] + value(&d[2])?,
                ],
                Transform::Scale(s) => [
                    p[0] * value(&s[0])?,
                    p[1] * value(&s[1])?,
                    p[2] * value(&s[2])?,
                ],
                Transform::Rotate(axis, theta) => {
                    let a = [value(&axis[0])?, value(&axis[1])?, value(&axis[2])?];
                    rotate3(p, a, value(theta)?)
                }
                Transform::Matrix(m) => {
                    let m: Vec<f64> = m.iter().map(value).collect::<Result<_, _>>()?;
                    let t = |i: usize| m.get(9 + i).copied().unwrap_or(0.0);
                    [
                        p[0] * m[0] + p[1] * m[1] + p[2] * m[2] + t(0),
                        p[0] * m[3] + p[1] * m[4] + p[2] * m[5] + t(1),
                        p[0] * m[6] + p[1] * m[7] + p[2] * m[8] + t(2),
                    ]
                }
            };
        }
        let _ = pos;
        // Twelve digits: what rounding leaves beyond them is noise.
        let size = p.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let tidy = |x: f64| {
            if x.abs() <= size * 1e-12 {
                0.0
            } else {
                super::numbers::round12(x)
            }
        };
        Ok(format!(
            "eyep {} {} {} /* {} transformed as 3.0 did */",
            lit(tidy(p[0])),
            lit(tidy(p[1])),
            lit(tidy(p[2])),
            vec3(v)
        ))
    }

    fn atmosphere(&mut self, s: &Statement, top_index: Option<usize>, file: &File) {
        let (fog, mist) = (self.facts.last_fog, self.facts.last_mist);
        let last = fog.max(mist);
        let Some(i) = top_index else { return };
        if Some(i) != last {
            let later = match s.stmt {
                Stmt::Fog(..) if fog != Some(i) => "a later `fog` replaced it in 3.0",
                Stmt::Mist(..) if mist != Some(i) => "a later `mist` replaced it in 3.0",
                _ => "written with the later atmospheric effect below",
            };
            self.commented(s, later);
            return;
        }
        // One `atmosphere` holds both, since each replaces the last in 4.0;
        // 4.0 applies the later one first, so mist goes before fog to be
        // applied after it, as 3.0 did.
        let mut effects = Vec::new();
        if let Some(Stmt::Mist(color, trans, zero, scale)) = mist.map(|m| &file.statements[m].stmt)
        {
            effects.push(format!(
                "mist {} {} {} {}",
                vec3(color),
                vec3(trans),
                num(zero),
                num(scale)
            ));
        }
        if let Some(Stmt::Fog(thin, color)) = fog.map(|f| &file.statements[f].stmt) {
            let t = num(thin);
            effects.push(format!("fog {} {t} {t} {t}", vec3(color)));
        }
        self.line(&format!("atmosphere {}", effects.join(" ")));
    }

    // ---- surfaces ------------------------------------------------------

    fn surface(&mut self, name: &Word, n: &[Num], pos: Pos) {
        let name = self.name(name);
        let (amb, diff, spec) = (&n[0..3], &n[3..6], &n[6..9]);
        let (coef, refl, transp, index) = (&n[9], &n[10], &n[11], &n[12]);
        self.line(&format!("surface {name}"));
        self.indent += 1;
        if !all_zero(amb) {
            self.line(&format!("ambient {}", nums(amb)));
        }
        if !all_zero(diff) {
            self.line(&format!("diffuse {}", nums(diff)));
        }
        let highlights = !all_zero(spec) && !coef.value.is_some_and(|c| c < EPSILON);
        if zero(refl) {
            if highlights {
                self.line(&format!("specular {}", nums(spec)));
                self.line(&format!("specpow {}", num(coef)));
            }
        } else if !highlights {
            // 4.0 scales reflections by the specular colour: white, with
            // highlights kept off.
            self.line("specular 1 1 1");
            self.line("specpow 0");
            self.line(&format!("reflect {}", num(refl)));
        } else {
            self.line(&format!("specular {}", nums(spec)));
            self.line(&format!("specpow {}", num(coef)));
            let values: Option<Vec<f64>> = spec.iter().map(|s| s.value).collect();
            let r = Val::of(refl);
            let reflect = match values {
                Some(s) if s[0] == s[1] && s[1] == s[2] => r.div(&Val::Lit(s[0])),
                Some(s) => {
                    let max = s.iter().cloned().fold(f64::MIN, f64::max);
                    self.warn(
                        format!(
                            "4.0 tints reflections by the specular colour; this surface's \
                             ({}) is not grey, so its reflections come out tinted",
                            nums(spec)
                        ),
                        pos,
                    );
                    r.div(&Val::Lit(max))
                }
                None => {
                    let s = Val::of(&spec[0]);
                    r.div(&s)
                }
            };
            self.line(&format!("reflect {}", reflect.write()));
        }
        if !zero(transp) {
            self.line(&format!("transp {}", num(transp)));
            self.line(&format!("index {}", num(index)));
        }
        if let [translu, stcoef] = &n[13.min(n.len())..]
            && !zero(translu)
        {
            {
                // 3.0 lit the far side with the diffuse colour and its
                // highlights with the specular colour.
                self.line(&format!(
                    "translu {} {} {}",
                    num(translu),
                    nums(diff),
                    num(stcoef)
                ));
                let white = spec.iter().all(|s| s.value == Some(1.0));
                if !white {
                    if zero(transp) {
                        self.line(&format!("body {}", nums(spec)));
                    } else {
                        self.warn(
                            "3.0 coloured the highlights seen through a translucent surface \
                             with its specular colour; 4.0 uses the body colour, which also \
                             tints what is seen through this transparent surface, so it is \
                             left white",
                            pos,
                        );
                    }
                }
                if translu.value != Some(1.0) {
                    self.warn(
                        "4.0 scales the whole colour of a translucent surface lit from behind \
                         by its translucency, where 3.0 scaled only the light coming through: \
                         it may look darker",
                        translu.pos,
                    );
                }
            }
        }
        self.indent -= 1;
    }

    // ---- objects -------------------------------------------------------

    fn transform(t: &Transform) -> String {
        match t {
            Transform::Translate(v) => format!("translate {}", vec3(v)),
            Transform::Scale(v) => format!("scale {}", vec3(v)),
            // 4.0 turns the other way for the same angle.
            Transform::Rotate(axis, theta) => {
                format!("rotate {} {}", vec3(axis), Val::of(theta).neg().write())
            }
            // 3.0 listed the matrix by columns, 4.0 by rows.
            Transform::Matrix(m) => {
                let order = [0, 3, 6, 1, 4, 7, 2, 5, 8, 9, 10, 11];
                let parts: Vec<String> = order.iter().filter_map(|&i| m.get(i)).map(num).collect();
                format!("transform {}", parts.join(" "))
            }
        }
    }

    fn transforms(&mut self, xf: &[Piece<Transform>]) {
        for t in xf {
            self.trivia(&t.before);
            self.put(&Self::transform(&t.item));
            self.trivia_inside(&t.inside);
        }
    }

    fn textures(&mut self, textures: &[Texture]) -> Result<(), Diagnostic> {
        for t in textures {
            self.trivia(&t.kind.before);
            let body = match &t.kind.item {
                TextureKind::Checker(s) => format!("checker {}", self.name(s)),
                TextureKind::Blotch(mix, s) => format!("blotch {} {}", num(mix), self.name(s)),
                TextureKind::Bump(n) => format!("bump {}", num(n)),
                TextureKind::Marble(None) => "marble".into(),
                TextureKind::Marble(Some(map)) => format!("marble {}", self.file_name(map)?),
                TextureKind::Fbm(n, map) => match map {
                    Some(map) => format!("fbm {} {}", nums(n), self.file_name(map)?),
                    None => format!("fbm {}", nums(n)),
                },
                TextureKind::Fbmbump(n) => format!("fbmbump {}", nums(n)),
                TextureKind::Wood => "wood".into(),
                TextureKind::Gloss(n) => format!("gloss {}", num(n)),
            };
            self.put(&format!("texture {body}"));
            self.trivia_inside(&t.kind.inside);
            self.transforms(&t.transforms);
        }
        Ok(())
    }

    /// The 4.0 text of a primitive.
    fn shape(&mut self, surf: &Word, shape: &Shape, pos: Pos) -> Result<String, Diagnostic> {
        let s = self.name(surf);
        let v = |p: &Vec3| [Val::of(&p[0]), Val::of(&p[1]), Val::of(&p[2])];
        Ok(match shape {
            Shape::Sphere { radius, center } => {
                format!("sphere {s} {} {}", num(radius), vec3(center))
            }
            Shape::Box { center, size } => {
                // Centre and half-size then, two corners now.
                let (c, h) = (v(center), v(size));
                let lo: Vec<Val> = (0..3).map(|i| c[i].sub(&h[i])).collect();
                let hi: Vec<Val> = (0..3).map(|i| c[i].add(&h[i])).collect();
                format!("box {s} {} {}", vals(&lo), vals(&hi))
            }
            Shape::Plane { normal, point } => format!("plane {s} {} {}", vec3(point), vec3(normal)),
            Shape::Cylinder { base, apex, radius } => {
                // 3.0's cylinders were closed; 4.0's are open tubes.
                let (b, a) = (v(base), v(apex));
                let down: Vec<Val> = (0..3).map(|i| b[i].sub(&a[i])).collect();
                let up: Vec<Val> = (0..3).map(|i| a[i].sub(&b[i])).collect();
                let r = num(radius);
                format!(
                    "list cylinder {s} {r} {} {} disc {s} {r} {} {} disc {s} {r} {} {} end",
                    vec3(base),
                    vec3(apex),
                    vec3(base),
                    vals(&down),
                    vec3(apex),
                    vals(&up)
                )
            }
            Shape::Cone {
                base,
                apex,
                base_radius,
                apex_radius,
            } => {
                let (b, a) = (v(base), v(apex));
                let down: Vec<Val> = (0..3).map(|i| b[i].sub(&a[i])).collect();
                let up: Vec<Val> = (0..3).map(|i| a[i].sub(&b[i])).collect();
                let (rb, ra) = (num(base_radius), num(apex_radius));
                let mut text = format!("list cone {s} {rb} {} {ra} {}", vec3(base), vec3(apex));
                // Closed too, where the cone has an end to close.
                if !zero(base_radius) {
                    text += &format!(" disc {s} {rb} {} {}", vec3(base), vals(&down));
                }
                if !zero(apex_radius) {
                    text += &format!(" disc {s} {ra} {} {}", vec3(apex), vals(&up));
                }
                text + " end"
            }
            Shape::Triangle(vs) => format!(
                "triangle {s} {}",
                vs.iter().map(vec3).collect::<Vec<_>>().join(" ")
            ),
            Shape::Poly(vs) => format!(
                "poly {s} {}",
                vs.iter().map(vec3).collect::<Vec<_>>().join(" ")
            ),
            Shape::Heightfield(f) => format!("heightfield {s} {}", self.file_name(f)?),
            Shape::Superq {
                center,
                size,
                power,
            } => match superq::convert(&s, center, size, power) {
                superq::Superq::Ellipsoid(text) => text,
                superq::Superq::Mesh(text, triangles) => {
                    self.warn(
                        format!(
                            "4.0 has no superquadrics: this one (power {}) is approximated by \
                             {triangles} smooth triangles",
                            num(power)
                        ),
                        pos,
                    );
                    text
                }
                superq::Superq::Unknown => {
                    self.warn(
                        "4.0 has no superquadrics, and this one's numbers are not all plain \
                         numbers to approximate it with triangles: it is left as a comment",
                        pos,
                    );
                    String::new()
                }
            },
        })
    }

    fn object(&mut self, o: &ObjectStmt) -> Result<(), Diagnostic> {
        let head = match &o.head.item {
            Head::Prim { surf, shape } => self.shape(surf, shape, o.head.pos)?,
            Head::Child { name } => format!("object {}", self.name(name)),
        };
        self.trivia(&o.head.before);
        self.newline();
        if head.is_empty() {
            let Head::Prim { surf, shape } = &o.head.item else {
                unreachable!("only a superquadric has no text")
            };
            let Shape::Superq {
                center,
                size,
                power,
            } = &**shape
            else {
                unreachable!("only a superquadric has no text")
            };
            self.put(&format!(
                "/* superq {} {} {} {} */",
                surf.text,
                vec3(center),
                vec3(size),
                num(power)
            ));
            self.trivia_inside(&o.head.inside);
            self.newline();
            return Ok(());
        }
        if !o.textures.is_empty() && self.has_inner_transforms(&o.head.item) {
            self.warn_texture_space(o.head.pos);
        }
        if !o.textures.is_empty() && !o.transforms.is_empty() {
            // 3.0 textured a primitive before moving it, 4.0 after: the
            // texture goes on an untransformed copy, and the copy moves.
            self.put("list");
            self.put(&head);
            self.trivia_inside(&o.head.inside);
            self.textures(&o.textures)?;
            self.put("end");
            self.transforms(&o.transforms);
        } else {
            self.put(&head);
            self.trivia_inside(&o.head.inside);
            self.transforms(&o.transforms);
            self.textures(&o.textures)?;
        }
        self.newline();
        Ok(())
    }

    fn warn_texture_space(&mut self, pos: Pos) {
        self.warn(
            "3.0 evaluated textures in each primitive's own coordinates, before any \
             transformation; 4.0 evaluates a texture given here after the transformations \
             inside the object, so its pattern may lie differently",
            pos,
        );
    }

    fn define(&mut self, d: &Define) -> Result<(), Diagnostic> {
        // 3.0 allowed `list` or `grid` anywhere inside; the last counts.
        let mut kind = "list".to_string();
        for s in &d.body {
            match &s.stmt {
                Stmt::List => kind = "list".into(),
                Stmt::Grid(v) => kind = format!("grid {}", vec3(v)),
                _ => {}
            }
        }
        self.line(&format!("name {} {kind}", self.name(&d.name)));
        self.indent += 1;
        for s in &d.body {
            match s.stmt {
                Stmt::List | Stmt::Grid(_) => {
                    self.trivia(&s.before);
                    self.trivia(&s.inside);
                }
                _ => self.statement(
                    s,
                    None,
                    &File {
                        statements: Vec::new(),
                        trailing: Vec::new(),
                    },
                )?,
            }
        }
        self.trivia(&d.before_end);
        self.indent -= 1;
        let inner = self.define_has_transforms(d);
        if inner {
            self.transformed_defs.insert(d.name.text.clone());
        }
        if !d.textures.is_empty() && inner {
            self.warn_texture_space(d.name.pos);
        }
        self.newline();
        self.put("end");
        self.textures(&d.textures)?;
        self.newline();
        Ok(())
    }
}

/// `p` rotated about `axis` by `degrees` as 3.0 rotated points (its
/// matrix, applied to a row vector).
fn rotate3(p: [f64; 3], axis: [f64; 3], degrees: f64) -> [f64; 3] {
    let len = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    if len == 0.0 {
        return p;
    }
    let [n1, n2, n3] = [axis[0] / len, axis[1] / len, axis[2] / len];
    let theta = std::f64::consts::PI * degrees / 180.0;
    let (s, c) = theta.sin_cos();
    let m = [
        [
            n1 * n1 + (1.0 - n1 * n1) * c,
            n1 * n2 * (1.0 - c) - n3 * s,
            n1 * n3 * (1.0 - c) + n2 * s,
        ],
        [
            n1 * n2 * (1.0 - c) + n3 * s,
            n2 * n2 + (1.0 - n2 * n2) * c,
            n2 * n3 * (1.0 - c) - n1 * s,
        ],
        [
            n1 * n3 * (1.0 - c) - n2 * s,
            n2 * n3 * (1.0 - c) + n1 * s,
            n3 * n3 + (1.0 - n3 * n3) * c,
        ],
    ];
    [
        p[0] * m[0][0] + p[1] * m[1][0] + p[2] * m[2][0],
        p[0] * m[0][1] + p[1] * m[1][1] + p[2] * m[2][1],
        p[0] * m[0][2] + p[1] * m[1][2] + p[2] * m[2][2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_3_0_rotation_turns_points_counter_clockwise_seen_down_its_axis() {
        // 3.0's matrix on a row vector: x goes to -y about +z by 90.
        let p = rotate3([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 90.0);
        assert!((p[0]).abs() < 1e-12 && (p[1] + 1.0).abs() < 1e-12, "{p:?}");
    }

    #[test]
    fn names_4_0_cannot_read_are_found() {
        assert!(reads_as_one("red-ish.2", false));
        assert!(!reads_as_one("tile", false));
        assert!(!reads_as_one("a/b", false));
        assert!(reads_as_one("maps/planet.map", true));
        assert!(!reads_as_one("maps/2nd.map", true));
    }
}
