//! Objects: primitives, aggregates, CSG and instances, with the
//! transformations and textures written after them.

use super::{PResult, Parser, args, is_surf_component, starts_expr};
use crate::geom::{BuildError, BuildOptions, Prim, Syntax};
use crate::lang::keywords::Keyword as K;
use crate::lang::lexer::{Pos, Tok};
use crate::lang::warnings::Warning;
use crate::math::vec3;
use crate::model::expr::Expr;
use crate::model::surface::Surface;
use crate::model::syntax::{Args, Param};
use crate::model::xform::{Xform, XformStep};
use crate::object::csg::{Csg, CsgOp};
use crate::object::{Aggregate, ChildList, MAX_MODEL_DEPTH, ObjKind, Object};
use crate::texture::TextureInstance;
use std::sync::Arc;

impl Parser<'_> {
    /// `Object Transforms Textures`. `None` when the object was dropped
    /// (degenerate, empty aggregate), with a warning already issued.
    pub(super) fn trans_text_obj(&mut self) -> PResult<Option<Object>> {
        if let Some(made) = self.plain_primitive() {
            return made;
        }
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
    pub(super) fn transforms(&mut self) -> PResult<Option<Xform>> {
        let start = self.pos();
        let mut steps = Vec::new();
        loop {
            let t = *self.peek();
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

    pub(super) fn textures(&mut self) -> PResult<Vec<TextureInstance>> {
        let mut out = Vec::new();
        while *self.peek() == Tok::Kw(K::Texture) {
            let pos = self.pos();
            self.bump();
            let syntax = match self.peek() {
                Tok::Kw(k) => args::texture(*k),
                _ => None,
            };
            let Some(syntax) = syntax else {
                return Err(self.expected("a texture name (checker, marble, wood...)", "texture"));
            };
            self.bump();
            let mut args = self.read_args(syntax.params, syntax.keyword, pos)?;
            let xform = self.transforms()?;
            let made = (syntax.build)(&mut args, &mut self.images);
            let texture = self
                .give_back(args, syntax.keyword, made)
                .map_err(|m| self.err_at(pos, m))?;
            out.push(TextureInstance { texture, xform });
        }
        Ok(out)
    }

    pub(super) fn object(&mut self) -> PResult<Option<Object>> {
        let pos = self.pos();
        let Tok::Kw(k) = *self.peek() else {
            return Err(self.expected("an object", ""));
        };
        match k {
            K::List | K::Grid | K::Union | K::Intersect | K::Difference => self.aggregate(k, pos),
            K::Object => {
                self.bump();
                self.instance(pos)
            }
            _ => match args::primitive(k) {
                Some(syntax) => self.primitive(syntax, pos),
                None => Err(self.err_at(pos, format!("`{}` is not an object", k.text()))),
            },
        }
    }

    /// A primitive: an optional surface, then what its description lists.
    pub(super) fn primitive(
        &mut self,
        syntax: &'static Syntax,
        pos: Pos,
    ) -> PResult<Option<Object>> {
        self.bump();
        let surf = match syntax.params.first() {
            // `heightfield [SURFACE] FILE`: a lone name is the file.
            Some(Param::File(_)) if !self.surface_before_file() => None,
            _ => self.opt_surface()?,
        };
        let args = self.read_args(syntax.params, syntax.keyword, pos)?;
        self.build_primitive(syntax, args, pos, surf)
    }

    /// The primitive `syntax` makes of `args` (read from the statement at
    /// `pos`), with `surf` or the current surface: `None` when it is
    /// degenerate and so left out with a warning.
    pub(super) fn build_primitive(
        &mut self,
        syntax: &'static Syntax,
        args: Args,
        pos: Pos,
        surf: Option<Arc<Surface>>,
    ) -> PResult<Option<Object>> {
        let made = self.build(syntax, args);
        self.primitive_made(made, pos, surf)
    }

    /// What `syntax`'s builder makes of `args`, the buffer taken back.
    pub(super) fn build(
        &mut self,
        syntax: &'static Syntax,
        mut args: Args,
    ) -> Result<Prim, BuildError> {
        let flip = self.opts.flip_normals;
        let made = (syntax.build)(&mut args, BuildOptions { flip });
        self.give_back(args, syntax.keyword, made)
    }

    /// The object of the primitive `made` for the statement at `pos`,
    /// with `surf` or the current surface, as `build_primitive` gives it.
    pub(super) fn primitive_made(
        &mut self,
        made: Result<Prim, BuildError>,
        pos: Pos,
        surf: Option<Arc<Surface>>,
    ) -> PResult<Option<Object>> {
        let surf = surf.or_else(|| self.current_surf());
        match made {
            Ok(prim) => {
                if prim.normals_against_order() {
                    self.warn_at(pos, Warning::InconsistentNormals);
                }
                let mut o = Object::new(ObjKind::Prim(prim));
                o.surf = surf;
                Ok(Some(o))
            }
            Err(BuildError::Degenerate(msg)) => {
                self.warn_at(pos, Warning::Ignored(msg));
                Ok(None)
            }
            Err(BuildError::Fatal(msg)) => Err(self.err_at(pos, msg)),
        }
    }

    /// Whether a surface comes before a file name here: a name followed by
    /// another name or by a surface component, `cursurf`, or a component.
    pub(super) fn surface_before_file(&self) -> bool {
        match (self.peek(), self.peek2()) {
            (Tok::Name(_), Tok::Name(_) | Tok::FileName(_)) => true,
            (Tok::Name(_), t) if is_surf_component(t) => true,
            (Tok::Kw(K::Cursurf), _) => true,
            (t, _) if is_surf_component(t) => true,
            _ => false,
        }
    }

    pub(super) fn instance(&mut self, pos: Pos) -> PResult<Option<Object>> {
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

    pub(super) fn aggregate(&mut self, k: K, pos: Pos) -> PResult<Option<Object>> {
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
        // A list's children go to a `ChildList`, which packs a large
        // list's plain primitives as they are read; CSG keeps its operands.
        let is_list = matches!(k, K::List | K::Grid);
        let mut list = ChildList::new();
        let mut children = Vec::new();
        loop {
            let ipos = self.pos();
            match *self.peek() {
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
                Tok::Kw(kk) if is_list && self.starts_parallel_run(&list, kk) => {
                    self.parallel_run(&mut list);
                }
                Tok::Kw(kk) if Self::starts_object(kk) => {
                    if let Some(o) = self.trans_text_obj()? {
                        if is_list {
                            list.push(o);
                        } else {
                            children.push(o);
                        }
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
        if list.is_empty() && children.is_empty() {
            self.warn_at(pos, Warning::EmptyAggregate);
            return Ok(None);
        }
        let kind = match k {
            K::List | K::Grid => ObjKind::Aggregate(self.aggregate_of(list)),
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

    /// An aggregate with its hierarchy, timing the build for reports.
    pub(super) fn aggregate_of(&mut self, children: ChildList) -> Aggregate {
        let t = std::time::Instant::now();
        let a = children.into_aggregate();
        self.build_time += t.elapsed();
        a
    }
}
