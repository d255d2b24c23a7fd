//! Primitives: the closed set of shapes a scene can contain.
//!
//! Each primitive lives in its own file and exposes the methods rayshade's
//! `Methods` table has (intersect, normal, uv, bounds, enter). `Prim`
//! dispatches with a `match`, so the inner loop has no virtual calls.
//! The arithmetic follows rayshade's C code operation for operation (its
//! transforms, its root solver, even GNU libm's cube root), so hit
//! distances, normals and (u, v) come out bit-identical to rayshade's.
//!
//! Conventions (those of rayshade):
//! - `intersect` receives a ray in the primitive's own space whose direction
//!   is a unit vector, and returns the distance of the nearest hit between
//!   `mindist` and `maxdist`. Whether a hit exactly at either limit counts
//!   varies by primitive as in rayshade (discs, triangles and polygons
//!   accept both ends), and height fields ignore `mindist` below the ray's
//!   entry point (they only reject hits closer than EPSILON), as rayshade's do.
//! - `normal` returns the shading normal, the geometric normal (both unit
//!   length, pointing "out" as the primitive defines it; the shader flips them
//!   toward the viewer) and whether the shading normal is interpolated.
//!   Pass the hit point as `ray.at(t)` with the ray and `t` of `intersect`:
//!   triangles and height fields find what they hit from it (rayshade caches
//!   that in the object, which threads could not share).
//! - `uv` is the inverse mapping used by `map uv` textures; `norm` is the
//!   normal rayshade hands over (planes and discs use it).
//! - `enter` tells CSG whether the ray, at distance `hitdist`, enters (true)
//!   or leaves the solid. Spheres and boxes test the ray origin at `mindist`;
//!   the others use rayshade's fallback (ray against the geometric normal).
//! - Planes are unbounded: `bounds()` is `Bounds::EMPTY` and
//!   `is_unbounded()` is true.

pub mod aabox;
pub mod blob;
mod canon;
pub mod cone;
pub mod cylinder;
pub mod disc;
pub mod hf;
pub mod plane;
pub mod poly;
pub mod roots;
pub mod sphere;
pub mod torus;
pub mod triangle;
mod util;

use crate::math::{Bounds, Ray, Vec2, Vec3, vec3};
use std::path::Path;

pub use aabox::Aabox;
pub use blob::{Blob, MetaBall};
pub use cone::Cone;
pub use cylinder::Cylinder;
pub use disc::Disc;
pub use hf::HeightField;
pub use plane::Plane;
pub use poly::Polygon;
pub use sphere::Sphere;
pub use torus::Torus;
pub use triangle::Triangle;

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

/// Dispatches each method to the primitive's own type, by `match`.
macro_rules! each {
    ($self:expr, $p:ident => $e:expr) => {
        match $self {
            Prim::Sphere($p) => $e,
            Prim::Box($p) => $e,
            Prim::Plane($p) => $e,
            Prim::Disc($p) => $e,
            Prim::Cylinder($p) => $e,
            Prim::Cone($p) => $e,
            Prim::Torus($p) => $e,
            Prim::Blob($p) => $e,
            Prim::Triangle($p) => $e,
            Prim::Polygon($p) => $e,
            Prim::HeightField($p) => $e,
        }
    };
}

#[derive(Clone, Debug)]
pub enum Prim {
    Sphere(Sphere),
    Box(Aabox),
    Plane(Plane),
    Disc(Disc),
    Cylinder(Cylinder),
    /// Boxed, as the torus: the two largest primitives would otherwise set
    /// the size of every primitive of a million-triangle mesh.
    Cone(Box<Cone>),
    Torus(Box<Torus>),
    Blob(Blob),
    Triangle(Triangle),
    Polygon(Polygon),
    HeightField(HeightField),
}

/// Constructors taking the values in the order the scene language writes
/// them. `flip` is rayshade's `-f` option (flip triangle/polygon normals).
impl Prim {
    pub fn sphere(radius: f64, center: Vec3) -> Result<Prim, BuildError> {
        Sphere::new(radius, center).map(Prim::Sphere)
    }
    pub fn aabox(corner1: Vec3, corner2: Vec3) -> Result<Prim, BuildError> {
        Aabox::new(corner1, corner2).map(Prim::Box)
    }
    pub fn plane(pos: Vec3, norm: Vec3) -> Result<Prim, BuildError> {
        Plane::new(pos, norm).map(Prim::Plane)
    }
    pub fn disc(radius: f64, pos: Vec3, norm: Vec3) -> Result<Prim, BuildError> {
        Disc::new(radius, pos, norm).map(Prim::Disc)
    }
    pub fn cylinder(radius: f64, base: Vec3, apex: Vec3) -> Result<Prim, BuildError> {
        Cylinder::new(radius, base, apex).map(Prim::Cylinder)
    }
    /// Like rayshade's parser: radii equal within EPSILON make a cylinder
    /// of the base radius.
    pub fn cone(
        base_radius: f64,
        base: Vec3,
        apex_radius: f64,
        apex: Vec3,
    ) -> Result<Prim, BuildError> {
        if util::equal(base_radius, apex_radius) {
            Prim::cylinder(base_radius, base, apex)
        } else {
            Cone::new(base_radius, base, apex_radius, apex).map(|c| Prim::Cone(Box::new(c)))
        }
    }
    pub fn torus(swept: f64, tube: f64, pos: Vec3, norm: Vec3) -> Result<Prim, BuildError> {
        Torus::new(swept, tube, pos, norm).map(|t| Prim::Torus(Box::new(t)))
    }
    /// Balls in scene-file order.
    pub fn blob(threshold: f64, balls: &[MetaBall]) -> Result<Prim, BuildError> {
        Blob::new(threshold, balls).map(Prim::Blob)
    }
    pub fn triangle(p: [Vec3; 3], flip: bool) -> Result<Prim, BuildError> {
        Triangle::flat(p[0], p[1], p[2], flip).map(Prim::Triangle)
    }
    /// `triangle p1 n1 p2 n2 p3 n3`: points and normals given apart.
    pub fn phong_triangle(p: [Vec3; 3], n: [Vec3; 3], flip: bool) -> Result<Prim, BuildError> {
        Triangle::phong(p, n, flip).map(Prim::Triangle)
    }
    /// `triangleuv p1 n1 uv1 p2 n2 uv2 p3 n3 uv3`.
    pub fn triangle_uv(
        p: [Vec3; 3],
        n: [Vec3; 3],
        uv: [Vec2; 3],
        flip: bool,
    ) -> Result<Prim, BuildError> {
        Triangle::phong_uv(p, n, uv, flip).map(Prim::Triangle)
    }
    pub fn polygon(points: &[Vec3], flip: bool) -> Result<Prim, BuildError> {
        Polygon::new(points, flip).map(Prim::Polygon)
    }
    /// Reads the file now (relative names resolve against the current
    /// directory, as rayshade's `fopen` does).
    pub fn height_field(path: &Path) -> Result<Prim, BuildError> {
        HeightField::from_file(path).map(Prim::HeightField)
    }
}

impl Prim {
    /// Rayshade's name for the primitive type.
    pub fn name(&self) -> &'static str {
        match self {
            Prim::Sphere(_) => "sphere",
            Prim::Box(_) => "box",
            Prim::Plane(_) => "plane",
            Prim::Disc(_) => "disc",
            Prim::Cylinder(_) => "cylinder",
            Prim::Cone(_) => "cone",
            Prim::Torus(_) => "torus",
            Prim::Blob(_) => "blob",
            Prim::Triangle(_) => "triangle",
            Prim::Polygon(_) => "polygon",
            // sic: rayshade's spelling
            Prim::HeightField(_) => "heighfield",
        }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        each!(self, p => p.intersect(ray, mindist, maxdist))
    }

    /// `pos` should be `ray.at(t)` of the ray and distance `intersect`
    /// returned: triangles and height fields find their hit again from it.
    pub fn normal(&self, pos: Vec3) -> Normal {
        each!(self, p => p.normal(pos))
    }

    pub fn uv(&self, pos: Vec3, norm: Vec3) -> UvInfo {
        each!(self, p => p.uv(pos, norm))
    }

    /// Planes return `Bounds::EMPTY`: test `is_unbounded` first.
    pub fn bounds(&self) -> Bounds {
        each!(self, p => p.bounds())
    }

    pub fn enter(&self, ray: &Ray, mindist: f64, hitdist: f64) -> bool {
        each!(self, p => p.enter(ray, mindist, hitdist))
    }

    /// Whether the primitive bounds a volume (CSG warns otherwise).
    pub fn is_closed(&self) -> bool {
        matches!(
            self,
            Prim::Sphere(_) | Prim::Box(_) | Prim::Torus(_) | Prim::Blob(_)
        )
    }

    /// Only planes have no bounding box.
    pub fn is_unbounded(&self) -> bool {
        matches!(self, Prim::Plane(_))
    }

    /// Whether a ray should be tested against `bounds()` before
    /// `intersect` (rayshade's `checkbounds`). Not for the primitives whose
    /// own test costs no more than the box's (sphere, box, disc, triangle,
    /// polygon; a plane has no box): their hits are the same either way.
    /// The others' results (which spurious roots of a quartic survive, for
    /// instance) assume the box test was made, as rayshade makes it.
    pub fn box_test_first(&self) -> bool {
        !matches!(
            self,
            Prim::Sphere(_)
                | Prim::Triangle(_)
                | Prim::Box(_)
                | Prim::Polygon(_)
                | Prim::Disc(_)
                | Prim::Plane(_)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::EPSILON;

    #[test]
    fn prim_is_send_sync() {
        fn check<T: Send + Sync>() {}
        check::<Prim>();
    }

    #[test]
    fn cone_with_equal_radii_is_a_cylinder() {
        let p = Prim::cone(1.0, Vec3::ZERO, 1.000001, vec3(0.0, 0.0, 2.0)).unwrap();
        assert_eq!(p.name(), "cylinder");
        let r = Ray::new(vec3(-5.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), 0.0);
        let t = p.intersect(&r, EPSILON, 100.0).unwrap();
        assert!((t - 4.0).abs() < 1e-12);
        assert_eq!(
            Prim::cone(1.0, Vec3::ZERO, 2.0, vec3(0.0, 0.0, 2.0))
                .unwrap()
                .name(),
            "cone"
        );
    }

    #[test]
    fn dispatch_and_flags() {
        let plane = Prim::plane(Vec3::ZERO, vec3(0.0, 0.0, 1.0)).unwrap();
        assert!(plane.is_unbounded() && !plane.is_closed() && !plane.box_test_first());
        assert!(plane.bounds().is_empty());
        let b = Prim::aabox(Vec3::ZERO, vec3(1.0, 1.0, 1.0)).unwrap();
        assert!(b.is_closed() && !b.is_unbounded() && !b.box_test_first());
        let t = Prim::triangle(
            [Vec3::ZERO, vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0)],
            false,
        )
        .unwrap();
        assert!(!t.is_closed() && !t.box_test_first());
        let torus = Prim::torus(1.0, 0.25, Vec3::ZERO, vec3(0.0, 0.0, 1.0)).unwrap();
        assert!(torus.is_closed() && torus.box_test_first());
        let r = Ray::new(vec3(0.2, 0.2, 1.0), vec3(0.0, 0.0, -1.0), 0.0);
        assert_eq!(t.intersect(&r, EPSILON, 10.0), Some(1.0));
        assert_eq!(t.normal(r.at(1.0)).geometric, vec3(0.0, 0.0, 1.0));
        assert!(t.enter(&r, EPSILON, 1.0));
        // Prims without an inverse mapping give rayshade's default.
        assert_eq!(b.uv(Vec3::ZERO, Vec3::ZERO), UvInfo::default());
    }
}
