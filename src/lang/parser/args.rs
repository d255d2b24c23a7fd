//! The arguments of primitives and textures, read as their descriptions
//! (`geom::syntax()`, `texture::SYNTAX`) give them: the grammar of every
//! such keyword is this one reader.

use std::sync::OnceLock;

use super::plain::{PlainShape, plain_shape};
use super::{PResult, Parser, starts_expr};
use crate::lang::keywords::Keyword as K;
use crate::lang::lexer::{Pos, Tok};
use crate::math::{Vec2, Vec3, rgb, vec3};
use crate::model::syntax::{Args, MappingSpec, Param, Value, check_octaves};

/// The descriptions by keyword, for a lookup per object without comparing
/// strings.
struct Vocabulary {
    prims: Vec<Option<&'static crate::geom::Syntax>>,
    /// The primitives that can be written plainly, with how.
    plain: Vec<Option<(&'static crate::geom::Syntax, PlainShape)>>,
    textures: Vec<Option<&'static crate::texture::Syntax>>,
    lights: Vec<Option<&'static crate::light::syntax::Syntax>>,
    effects: Vec<Option<&'static crate::scene::atmosphere::Syntax>>,
}

fn vocabulary() -> &'static Vocabulary {
    static V: OnceLock<Vocabulary> = OnceLock::new();
    V.get_or_init(|| {
        let mut v = Vocabulary {
            prims: vec![None; K::ALL.len()],
            plain: vec![None; K::ALL.len()],
            textures: vec![None; K::ALL.len()],
            lights: vec![None; K::ALL.len()],
            effects: vec![None; K::ALL.len()],
        };
        for s in crate::geom::syntax() {
            let k = K::from_text(s.keyword).expect("every primitive keyword is a keyword");
            v.prims[k as usize] = Some(s);
            v.plain[k as usize] = plain_shape(s).map(|shape| (s, shape));
        }
        for s in crate::texture::SYNTAX {
            let k = K::from_text(s.keyword).expect("every texture keyword is a keyword");
            v.textures[k as usize] = Some(*s);
        }
        for s in crate::light::syntax::SYNTAX {
            let k = K::from_text(s.keyword).expect("every light type is a keyword");
            v.lights[k as usize] = Some(*s);
        }
        for s in crate::scene::atmosphere::SYNTAX {
            let k = K::from_text(s.keyword).expect("every atmospheric effect is a keyword");
            v.effects[k as usize] = Some(*s);
        }
        v
    })
}

/// The description of the primitive `k` makes, if it makes one.
pub(super) fn primitive(k: K) -> Option<&'static crate::geom::Syntax> {
    vocabulary().prims[k as usize]
}

/// The description of the primitive `k` makes and how it is written
/// plainly, if it makes one that can be.
pub(super) fn plain_primitive(k: K) -> Option<(&'static crate::geom::Syntax, PlainShape)> {
    vocabulary().plain[k as usize]
}

/// The description of the texture `k` names, if it names one.
pub(super) fn texture(k: K) -> Option<&'static crate::texture::Syntax> {
    vocabulary().textures[k as usize]
}

/// The description of the light type `k` names, if it names one.
pub(super) fn light(k: K) -> Option<&'static crate::light::syntax::Syntax> {
    vocabulary().lights[k as usize]
}

/// The description of the atmospheric effect `k` names, if it names one.
pub(super) fn effect(k: K) -> Option<&'static crate::scene::atmosphere::Syntax> {
    vocabulary().effects[k as usize]
}

/// The most numbers `read_numbers` reads at once (a `triangleuv` has 24).
const MAX_RUN: usize = 32;

/// How many numbers `param` is written as, when it is numbers only (as
/// `expr_of` reads them): 0 for any other kind.
fn numbers_in(param: &Param) -> usize {
    match param {
        Param::Number(_) => 1,
        Param::Uv(_) => 2,
        Param::Vector(_) | Param::Color(_) => 3,
        _ => 0,
    }
}

impl Parser<'_> {
    /// Reads the values of `params`, written after the keyword `ctx` at
    /// `kpos`, into the buffer the parser reuses for every description.
    pub(super) fn read_args(
        &mut self,
        params: &'static [Param],
        ctx: &'static str,
        kpos: Pos,
    ) -> PResult<Args> {
        let mut args = Args::reuse(std::mem::take(&mut self.args));
        self.read_params(params, ctx, kpos, &mut args)?;
        Ok(args)
    }

    /// Takes the buffer back once `keyword`'s builder has `made` its
    /// object from it. A builder that succeeds takes every value it was
    /// given; one that fails may stop early.
    pub(super) fn give_back<T, E>(
        &mut self,
        args: Args,
        keyword: &str,
        made: Result<T, E>,
    ) -> Result<T, E> {
        debug_assert!(made.is_err() || args.all_taken(), "{keyword} leaves values");
        self.args = args;
        made
    }

    /// Reads the values of `params`, written after the keyword `ctx` at
    /// `kpos`, into `args`.
    pub(super) fn read_params(
        &mut self,
        params: &'static [Param],
        ctx: &'static str,
        kpos: Pos,
        args: &mut Args,
    ) -> PResult<()> {
        let mut i = 0;
        while i < params.len() {
            // A run of parameters that are numbers only (a triangle's
            // vertices, a sphere's radius and center) is read at once.
            let mut total = 0;
            let run = params[i..]
                .iter()
                .take_while(|p| {
                    let n = numbers_in(p);
                    total += n;
                    n > 0 && total <= MAX_RUN
                })
                .count();
            if run == 0 {
                self.read_param(&params[i], ctx, kpos, args)?;
                i += 1;
            } else {
                self.read_numbers(&params[i..i + run], ctx, args)?;
                i += run;
            }
        }
        Ok(())
    }

    /// Reads `params`, each a number or a few (`numbers_in`), as
    /// `read_param` would: what is written plainly without making tokens
    /// (`plain_numbers`), the rest one by one by the general path, each
    /// value with its parameter's name for messages.
    fn read_numbers(
        &mut self,
        params: &'static [Param],
        ctx: &'static str,
        args: &mut Args,
    ) -> PResult<()> {
        let mut values = [0.0; MAX_RUN];
        let total: usize = params.iter().map(numbers_in).sum();
        let plain = self.plain_numbers(&mut values[..total]);
        let mut j = 0;
        for p in params {
            let (Param::Number(name) | Param::Vector(name) | Param::Color(name) | Param::Uv(name)) =
                p
            else {
                unreachable!("numbers only")
            };
            for _ in 0..numbers_in(p) {
                if j >= plain {
                    values[j] = self.expr_of(Some(name), ctx)?;
                }
                j += 1;
            }
        }
        push_values(args, params, &values[..total]);
        Ok(())
    }

    fn read_param(
        &mut self,
        param: &'static Param,
        ctx: &'static str,
        kpos: Pos,
        args: &mut Args,
    ) -> PResult<()> {
        let value = match param {
            Param::Number(name) => Value::Number(self.expr_of(Some(name), ctx)?),
            Param::Whole(name) => Value::Whole(self.iexpr_of(Some(name), ctx)?),
            Param::Octaves => {
                let pos = self.pos();
                let n = self.iexpr_of(Some("the octaves"), ctx)?;
                check_octaves(n).map_err(|m| self.err_at(pos, m.to_string()))?;
                Value::Whole(n)
            }
            Param::Vector(name) => Value::Vector(self.vector_of(Some(name), ctx)?),
            Param::Color(name) => Value::Color(self.color_of(Some(name), ctx)?),
            Param::Uv(name) => Value::Uv(self.vec2_of(Some(name), ctx)?),
            Param::Surface(_) => Value::Surface(Box::new((*self.surface(ctx)?).clone())),
            Param::File(_) => {
                let f = self.filename(ctx)?;
                self.note_data_file(&f);
                Value::File(f)
            }
            Param::OptFile(_) => match self.peek() {
                Tok::Name(_) | Tok::FileName(_) => {
                    let f = self.filename(ctx)?;
                    self.note_data_file(&f);
                    Value::File(f)
                }
                _ => Value::Absent,
            },
            Param::Flag(word) => {
                let given = matches!(self.peek(), Tok::Kw(k) if k.text() == *word);
                if given {
                    self.bump();
                }
                Value::Count(given as usize)
            }
            Param::Repeat { group, max, what } => {
                let at = args.len();
                args.push(Value::Count(0));
                let mut n = 0;
                while starts_expr(self.peek()) {
                    if n == *max {
                        return Err(self.err_at(
                            kpos,
                            format!("a {ctx} of more than {max} {what} is too large to render"),
                        ));
                    }
                    self.read_params(group, ctx, kpos, args)?;
                    n += 1;
                }
                args.set_count(at, n);
                return Ok(());
            }
            Param::Optional(group) => {
                let given = starts_expr(self.peek());
                args.push(Value::Count(given as usize));
                if given {
                    self.read_params(group, ctx, kpos, args)?;
                }
                return Ok(());
            }
            Param::Options(options) => {
                while let Tok::Kw(k) = self.peek()
                    && let Some((word, params)) = options.iter().find(|(w, _)| *w == k.text())
                {
                    self.bump();
                    args.push(Value::Chosen(word));
                    self.read_params(params, word, kpos, args)?;
                }
                Value::End
            }
            Param::Word(words) => {
                let found = match self.peek() {
                    Tok::Kw(k) => words.iter().find(|w| **w == k.text()),
                    _ => None,
                };
                let Some(word) = found else {
                    let (last, first) = words.split_last().expect("a word to choose");
                    let list: Vec<String> = first.iter().map(|w| format!("`{w}`")).collect();
                    return Err(self.expected(&format!("{} or `{last}`", list.join(", ")), ctx));
                };
                self.bump();
                Value::Word(word)
            }
            Param::Mapping => Value::Mapping(Box::new(self.mapping()?)),
        };
        args.push(value);
        Ok(())
    }

    /// What follows `map`: `uv`, or `planar`, `cylindrical` or `spherical`
    /// with an optional origin and two axes.
    fn mapping(&mut self) -> PResult<MappingSpec> {
        const WHAT: &str = "`uv`, `planar`, `cylindrical` or `spherical`";
        let Tok::Kw(k) = *self.peek() else {
            return Err(self.expected(WHAT, "map"));
        };
        let axes = |p: &mut Self, ctx: &str| -> PResult<Option<(Vec3, Vec3, Vec3)>> {
            if starts_expr(p.peek()) {
                Ok(Some((p.vector(ctx)?, p.vector(ctx)?, p.vector(ctx)?)))
            } else {
                Ok(None)
            }
        };
        let kind = match k {
            K::Uv | K::Spherical | K::Cylindrical | K::Planar => k,
            _ => return Err(self.expected(WHAT, "map")),
        };
        self.bump();
        Ok(match kind {
            K::Uv => MappingSpec::Uv,
            K::Spherical => MappingSpec::Spherical(axes(self, "spherical")?),
            K::Cylindrical => MappingSpec::Cylindrical(axes(self, "cylindrical")?),
            _ => MappingSpec::Planar(axes(self, "planar")?),
        })
    }
}

/// The values of the numbered parameters of `params` from `values`, in
/// order, as the general reader pushes them.
pub(super) fn push_values(args: &mut Args, params: &[Param], values: &[f64]) {
    let mut v = values.iter().copied();
    let mut next = || v.next().expect("a value per number");
    for p in params {
        args.push(match p {
            Param::Number(_) => Value::Number(next()),
            Param::Vector(_) => Value::Vector(vec3(next(), next(), next())),
            Param::Color(_) => Value::Color(rgb(next(), next(), next())),
            Param::Uv(_) => Value::Uv(Vec2 {
                u: next(),
                v: next(),
            }),
            _ => return,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_description_names_a_keyword_by_its_main_spelling() {
        for s in crate::geom::syntax() {
            let k = K::from_text(s.keyword).unwrap();
            assert_eq!(k.text(), s.keyword);
            assert!(primitive(k).is_some() && texture(k).is_none());
        }
        for s in crate::texture::SYNTAX {
            let k = K::from_text(s.keyword).unwrap();
            assert_eq!(k.text(), s.keyword);
            assert!(texture(k).is_some());
        }
        for s in crate::light::syntax::SYNTAX {
            let k = K::from_text(s.keyword).unwrap();
            assert_eq!(k.text(), s.keyword);
            assert!(light(k).is_some());
        }
        for s in crate::scene::atmosphere::SYNTAX {
            let k = K::from_text(s.keyword).unwrap();
            assert_eq!(k.text(), s.keyword);
            assert!(effect(k).is_some());
        }
    }
}
