//! Textures and mappings (being filled in; see the module plan in
//! ARCHITECTURE.md).

use crate::geom::Prim;
use crate::lang::expr::Instant;
use crate::math::{Ray, Transform, Vec3};
use crate::random::Drand48;
use crate::scene::surface::Surface;
use crate::scene::xform::Xform;

/// Everything a texture may read or change at a hit point, in the space of
/// the object the texture is attached to ("model space").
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

#[derive(Clone, Debug)]
pub enum Texture {}

/// A texture with the transformation written after it.
#[derive(Clone, Debug)]
pub struct TextureInstance {
    pub texture: Texture,
    pub xform: Option<Xform>,
}

/// Applies textures in order, each in its own texture space.
pub fn apply(list: &[TextureInstance], _pt: &mut ShadePoint) {
    for t in list {
        match t.texture {}
    }
}
