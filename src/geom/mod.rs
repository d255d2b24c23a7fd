//! Primitives: the closed set of shapes a scene can contain.
//!
//! Each primitive lives in its own file and exposes the methods rayshade's
//! `Methods` table has (intersect, normal, uv, bounds, enter). `Prim`
//! dispatches with a `match`, so the inner loop has no virtual calls.
//!
//! Conventions (those of rayshade):
//! - `intersect` receives a ray in the primitive's own space whose direction
//!   is a unit vector, and returns the distance of the nearest hit strictly
//!   between `mindist` and `maxdist`.
//! - `normal` returns the shading normal, the geometric normal (both unit
//!   length, pointing "out" as the primitive defines it; the shader flips them
//!   toward the viewer) and whether the shading normal is interpolated.
//! - `uv` is the inverse mapping used by `map uv` textures.
//! - `enter` tells CSG whether the ray, at distance `hitdist`, enters (true)
//!   or leaves the solid.

pub mod sphere;

use crate::math::{Bounds, Ray, Vec2, Vec3, vec3};

pub use sphere::Sphere;

/// Normal information at a hit point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normal {
    pub shading: Vec3,
    pub geometric: Vec3,
    /// True when `shading` is interpolated (Phong triangles): the shader then
    /// falls back to the geometric normal where the two disagree in side.
    pub smooth: bool,
}

impl Normal {
    pub fn flat(n: Vec3) -> Normal {
        Normal {
            shading: n,
            geometric: n,
            smooth: false,
        }
    }
}

/// Inverse mapping at a hit point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvInfo {
    pub uv: Vec2,
    /// Surface derivatives, used by bump-like textures.
    pub dpdu: Vec3,
    pub dpdv: Vec3,
}

impl Default for UvInfo {
    /// What rayshade returns for primitives with no inverse mapping.
    fn default() -> UvInfo {
        UvInfo {
            uv: Vec2 { u: 0.0, v: 0.0 },
            dpdu: vec3(1.0, 0.0, 0.0),
            dpdv: vec3(0.0, 1.0, 0.0),
        }
    }
}

/// Why a primitive could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum BuildError {
    /// Rayshade warns and drops the object (zero radius, collinear points...).
    Degenerate(String),
    /// A hard error (unreadable data file...).
    Fatal(String),
}

#[derive(Clone, Debug)]
pub enum Prim {
    Sphere(Sphere),
}

impl Prim {
    pub fn name(&self) -> &'static str {
        match self {
            Prim::Sphere(_) => "sphere",
        }
    }

    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        match self {
            Prim::Sphere(s) => s.intersect(ray, mindist, maxdist),
        }
    }

    pub fn normal(&self, pos: Vec3) -> Normal {
        match self {
            Prim::Sphere(s) => s.normal(pos),
        }
    }

    pub fn uv(&self, pos: Vec3, norm: Vec3) -> UvInfo {
        match self {
            Prim::Sphere(s) => s.uv(pos, norm),
        }
    }

    pub fn bounds(&self) -> Bounds {
        match self {
            Prim::Sphere(s) => s.bounds(),
        }
    }

    pub fn enter(&self, ray: &Ray, mindist: f64, hitdist: f64) -> bool {
        match self {
            Prim::Sphere(s) => s.enter(ray, mindist, hitdist),
        }
    }

    /// Whether the primitive bounds a volume (CSG warns otherwise).
    pub fn is_closed(&self) -> bool {
        match self {
            Prim::Sphere(_) => true,
        }
    }
}
