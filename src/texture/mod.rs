//! Textures: procedural and image-based modifications of a hit point's
//! surface and normal, each evaluated in its own texture space.
//!
//! `apply` follows rayshade's TextApply: for each texture the point is moved
//! into texture space (a texture's transformation acts inversely on the
//! point), while the ray and normals stay in model space; mappings carry the
//! point back to model or primitive space when they need it.

pub mod colormap;
pub mod mapping;
pub mod noise;

mod blotch;
mod bump;
mod checker;
mod cloud;
mod error;
mod fbm;
mod fbmbump;
mod gloss;
mod images;
mod imagetext;
mod marble;
mod mount;
mod sky;
mod stripe;
mod windy;
mod wood;

pub use blotch::Blotch;
pub use bump::Bump;
pub use checker::Checker;
pub use cloud::Cloud;
pub use colormap::Colormap;
pub use error::TextureError;
pub use fbm::Fbm;
pub use fbmbump::FbmBump;
pub use gloss::Gloss;
pub use images::{ImageCache, MAX_TEXTURE_BYTES};
pub use imagetext::{Component, ImageOptions, ImageTexture};
pub use mapping::Mapping;
pub use marble::Marble;
pub use mount::Mount;
pub use sky::Sky;
pub use stripe::Stripe;
pub use windy::Windy;
pub use wood::Wood;

use crate::geom::Prim;
use crate::math::{EPSILON, Ray, Transform, Vec3};
use crate::model::expr::Instant;
use crate::model::surface::Surface;
use crate::model::syntax::{Args, Param};
use crate::model::xform::Xform;
use crate::random::Drand48;

/// Everything a texture may read or change at a hit point, in the space of
/// the object the texture is attached to ("model space").
///
/// Transforms are named as in rayshade: `a2b.fwd` maps space `a` to space
/// `b` (rayshade's `trans`), `a2b.inv` maps back (its `itrans`).
pub struct ShadePoint<'a> {
    pub prim: &'a Prim,
    /// The ray, in model space.
    pub ray: Ray,
    /// Hit point, in model space.
    pub pos: Vec3,
    /// Shading normal, model space, unit length; textures may perturb it.
    pub norm: Vec3,
    /// Geometric normal, in primitive space (as rayshade hands it over).
    pub gnorm: Vec3,
    /// The surface being shaded, a private copy textures may modify.
    pub surf: Surface,
    pub prim2model: Transform,
    pub world2model: Transform,
    pub now: Instant,
    pub rng: &'a mut Drand48,
}

/// Which sample of its pixel a ray belongs to; `gloss` jitters within that
/// sample's sub-square of the pixel, as rayshade does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleIndex {
    /// Rayshade's `ray->sample`; negative when the ray has none.
    pub sample: i32,
    /// Samples per pixel side (rayshade's `Sampling.sidesamples`).
    pub sidesamples: i32,
}

impl SampleIndex {
    /// No sample: gloss then draws uniformly over the whole square.
    pub const NONE: SampleIndex = SampleIndex {
        sample: -1,
        sidesamples: 1,
    };
}

/// The spaces one texture sees, as TextApply sets them up.
///
/// `prim2text` and `world2text` are rayshade's compositions of the texture's
/// inverse transformation with `prim2model` / `world2model`, in rayshade's
/// order (texture first), which is what its textures and mappings expect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextSpace {
    pub model2text: Transform,
    pub prim2text: Transform,
    pub world2text: Transform,
    pub prim2model: Transform,
}

impl TextSpace {
    fn new(xform: Option<&Xform>, pt: &ShadePoint) -> TextSpace {
        match xform {
            Some(x) => {
                let model2text = x.at(pt.now).inverted();
                TextSpace {
                    model2text,
                    prim2text: model2text.then(&pt.prim2model),
                    world2text: model2text.then(&pt.world2model),
                    prim2model: pt.prim2model,
                }
            }
            None => TextSpace {
                model2text: Transform::IDENTITY,
                prim2text: pt.prim2model,
                world2text: pt.world2model,
                prim2model: pt.prim2model,
            },
        }
    }
}

#[derive(Clone, Debug)]
pub enum Texture {
    Checker(Checker),
    Blotch(Blotch),
    Bump(Bump),
    Marble(Marble),
    Fbm(Fbm),
    FbmBump(FbmBump),
    Wood(Wood),
    Gloss(Gloss),
    Cloud(Cloud),
    Sky(Sky),
    Stripe(Stripe),
    Windy(Windy),
    Mount(Mount),
    Image(ImageTexture),
}

/// A keyword that makes a texture, described once: the parser reads
/// `params` after `texture KEYWORD` and hands their values to `build`,
/// with the images read so far.
pub struct Syntax {
    pub keyword: &'static str,
    pub params: &'static [Param],
    pub build: fn(&mut Args, &mut ImageCache) -> Result<Texture, TextureError>,
}

/// Every texture keyword. Adding a texture: its file (the type, its
/// `apply` and its `SYNTAX`), a variant and an `apply` arm here with its
/// `SYNTAX` in this list, and its keyword in `lang::keywords`.
pub const SYNTAX: &[&Syntax] = &[
    &checker::SYNTAX,
    &blotch::SYNTAX,
    &bump::SYNTAX,
    &marble::SYNTAX,
    &fbm::SYNTAX,
    &fbmbump::SYNTAX,
    &wood::SYNTAX,
    &gloss::SYNTAX,
    &cloud::SYNTAX,
    &sky::SYNTAX,
    &stripe::SYNTAX,
    &windy::SYNTAX,
    &mount::SYNTAX,
    &imagetext::SYNTAX,
];

impl Texture {
    /// Applies the texture at `pos`, the hit point in texture space.
    fn apply(&self, pt: &mut ShadePoint, pos: Vec3, space: &TextSpace, sample: SampleIndex) {
        match self {
            Texture::Checker(t) => t.apply(pt, pos),
            Texture::Blotch(t) => t.apply(pt, pos),
            Texture::Bump(t) => t.apply(pt, pos),
            Texture::Marble(t) => t.apply(pt, pos),
            Texture::Fbm(t) => t.apply(pt, pos),
            Texture::FbmBump(t) => t.apply(pt, pos),
            Texture::Wood(t) => t.apply(pt, pos),
            Texture::Gloss(t) => t.apply(pt, sample),
            Texture::Cloud(t) => t.apply(pt, pos, space),
            Texture::Sky(t) => t.apply(pt, pos),
            Texture::Stripe(t) => t.apply(pt, pos, space),
            Texture::Windy(t) => t.apply(pt, pos),
            Texture::Mount(t) => t.apply(pt, pos),
            Texture::Image(t) => t.apply(pt, pos, space),
        }
    }
}

/// A texture with the transformation written after it.
#[derive(Clone, Debug)]
pub struct TextureInstance {
    pub texture: Texture,
    pub xform: Option<Xform>,
}

/// Applies textures in order, each in its own texture space. Later textures
/// see the surface and normal as earlier ones left them.
pub fn apply(list: &[TextureInstance], pt: &mut ShadePoint) {
    apply_sampled(list, pt, SampleIndex::NONE);
}

/// [`apply`] for a ray that belongs to a pixel sample (see [`SampleIndex`]).
pub fn apply_sampled(list: &[TextureInstance], pt: &mut ShadePoint, sample: SampleIndex) {
    for t in list {
        let space = TextSpace::new(t.xform.as_ref(), pt);
        let pos = match t.xform {
            Some(_) => space.model2text.fwd.point(pt.pos),
            None => pt.pos,
        };
        t.texture.apply(pt, pos, &space, sample);
    }
}

/// Tilts `norm` by bump slopes `fu`, `fv` along the surface derivatives.
pub(crate) fn make_bump(norm: &mut Vec3, dpdu: Vec3, dpdv: Vec3, fu: f64, fv: f64) {
    let a = norm.cross(dpdv) * fu;
    let b = norm.cross(dpdu) * fv;
    *norm += a - b;
    norm.normalize();
}

/// Mixes `b` into `a` with weights `p` (for `a`) and `q` (for `b`), as
/// rayshade's SurfaceBlend: a negligible `q` leaves `a` unchanged.
pub fn surface_blend(a: &mut Surface, b: &Surface, p: f64, q: f64) {
    if q < EPSILON {
        return;
    }
    let mix = |x: f64, y: f64| x * p + y * q;
    let mix_c = |x: &mut crate::math::Color, y: crate::math::Color| {
        x.r = mix(x.r, y.r);
        x.g = mix(x.g, y.g);
        x.b = mix(x.b, y.b);
    };
    mix_c(&mut a.amb, b.amb);
    mix_c(&mut a.diff, b.diff);
    mix_c(&mut a.spec, b.spec);
    mix_c(&mut a.translu, b.translu);
    mix_c(&mut a.body, b.body);
    a.srexp = mix(a.srexp, b.srexp);
    a.stexp = mix(a.stexp, b.stexp);
    a.reflect = mix(a.reflect, b.reflect);
    a.transp = mix(a.transp, b.transp);
    a.translucency = mix(a.translucency, b.translucency);
    a.statten = mix(a.statten, b.statten);
    a.index = mix(a.index, b.index);
    a.noshadow = if p < EPSILON {
        b.noshadow
    } else {
        a.noshadow && b.noshadow
    };
}

#[cfg(test)]
mod tests;
