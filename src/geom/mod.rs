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
#[cfg(test)]
mod parallelogram;
pub mod plane;
pub mod poly;
pub mod roots;
pub mod sphere;
pub mod torus;
pub mod triangle;
mod util;

use crate::math::{Bounds, Ray, Vec2, Vec3, vec3};
use crate::model::syntax::{Args, Param};

pub use aabox::Aabox;
pub use blob::{Blob, MetaBall};
pub use cone::Cone;
pub use cylinder::Cylinder;
pub use disc::Disc;
pub use hf::HeightField;
pub use plane::Plane;
pub use poly::{PolyView, Polygon};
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

/// What `Prim::intersect_box_first` found, and which tests it made (for
/// the statistics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxFirst {
    /// The primitive's box was tested first.
    pub box_tested: bool,
    /// The primitive itself was tested: its box was not, or was entered.
    pub prim_tested: bool,
    /// Where the primitive was hit.
    pub dist: Option<f64>,
}

/// What a keyword's description builds with: rayshade's `-f` option.
#[derive(Clone, Copy, Debug, Default)]
pub struct BuildOptions {
    /// Flip triangle and polygon normals.
    pub flip: bool,
}

/// A keyword that makes a primitive, described once: the parser reads
/// `params` after `keyword` (and an optional surface) and hands their
/// values to `build`.
pub struct Syntax {
    pub keyword: &'static str,
    pub params: &'static [Param],
    pub build: fn(&mut Args, BuildOptions) -> Result<Prim, BuildError>,
    /// For a description of numbers only (perhaps with an optional
    /// group, left out): the primitive made of those numbers, given as
    /// they are written (`Args::numbers`). `build` makes it through
    /// this, and the parser's plain path (`parser::plain`) calls it
    /// without making values of the numbers.
    pub from_numbers: Option<FromNumbers>,
}

/// See `Syntax::from_numbers`.
pub type FromNumbers = fn(&[f64], BuildOptions) -> Result<Prim, BuildError>;

/// The vector of the three numbers of `v` from `at` on.
pub(crate) fn vector_at(v: &[f64], at: usize) -> Vec3 {
    vec3(v[at], v[at + 1], v[at + 2])
}

/// The table of primitive types. Each row gives the variant and its type,
/// rayshade's name for it, whether it bounds a volume (CSG warns when an
/// operand does not), whether it has a bounding box (only planes have
/// none), whether a ray is tested against that box before `intersect`
/// (rayshade's `checkbounds`), and the descriptions of the keywords that
/// make it. Everything `Prim` knows about a type follows from its row, and
/// its methods dispatch by `match`, so the inner loop has no virtual calls.
///
/// On `box_test_first`: not for the primitives whose own test costs no
/// more than the box's (sphere, box, disc, triangle, polygon; a plane has
/// no box): their hits are the same either way. The others' results
/// (which spurious roots of a quartic survive, for instance) assume the
/// box test was made, as rayshade makes it.
macro_rules! primitives {
    ($(
        $(#[cfg($cfg:meta)])?
        $(#[doc = $doc:literal])*
        $variant:ident($ty:ty) {
            name: $name:literal,
            closed: $closed:literal,
            bounded: $bounded:literal,
            box_test_first: $box_first:literal,
            syntax: [$($syntax:expr),+ $(,)?] $(,)?
        }
    )*) => {
        #[derive(Clone, Debug)]
        pub enum Prim {
            $($(#[cfg($cfg)])? $(#[doc = $doc])* $variant($ty),)*
        }

        /// The keywords that make each primitive type, by row.
        const SYNTAX_BY_TYPE: &[&[&Syntax]] = &[$($(#[cfg($cfg)])? &[$(&$syntax),+],)*];

        impl Prim {
            /// Rayshade's name for the primitive type.
            pub fn name(&self) -> &'static str {
                match self { $($(#[cfg($cfg)])? Prim::$variant(_) => $name,)* }
            }

            /// Whether the primitive bounds a volume (CSG warns otherwise).
            pub fn is_closed(&self) -> bool {
                match self { $($(#[cfg($cfg)])? Prim::$variant(_) => $closed,)* }
            }

            /// Only planes have no bounding box.
            pub fn is_unbounded(&self) -> bool {
                match self { $($(#[cfg($cfg)])? Prim::$variant(_) => !$bounded,)* }
            }

            /// Whether a ray should be tested against `bounds()` before
            /// `intersect` (see the table).
            pub fn box_test_first(&self) -> bool {
                match self { $($(#[cfg($cfg)])? Prim::$variant(_) => $box_first,)* }
            }

            #[inline]
            pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
                match self {
                    $($(#[cfg($cfg)])? Prim::$variant(p) => p.intersect(ray, mindist, maxdist),)*
                }
            }

            /// `pos` should be `ray.at(t)` of the ray and distance `intersect`
            /// returned: triangles and height fields find their hit again from it.
            pub fn normal(&self, pos: Vec3) -> Normal {
                match self { $($(#[cfg($cfg)])? Prim::$variant(p) => p.normal(pos),)* }
            }

            pub fn uv(&self, pos: Vec3, norm: Vec3) -> UvInfo {
                match self { $($(#[cfg($cfg)])? Prim::$variant(p) => p.uv(pos, norm),)* }
            }

            /// Planes return `Bounds::EMPTY`: test `is_unbounded` first.
            pub fn bounds(&self) -> Bounds {
                match self { $($(#[cfg($cfg)])? Prim::$variant(p) => p.bounds(),)* }
            }

            /// The box test first where the type makes it
            /// (`box_test_first`), then `intersect`, in one dispatch:
            /// an aggregate's leaves test every plain primitive this way,
            /// and asking the type once rather than for each step was 3% of
            /// SPD mount's instructions. `inv` is `ray.inv_dir()`.
            #[inline(always)]
            pub fn intersect_box_first(
                &self,
                ray: &Ray,
                inv: &[f64; 3],
                mindist: f64,
                maxdist: f64,
            ) -> BoxFirst {
                match self {
                    $($(#[cfg($cfg)])? Prim::$variant(p) => {
                        let box_tested = $box_first && $bounded;
                        if box_tested
                            && p.bounds().ray_interval_inv(ray, inv, mindist, maxdist).is_none()
                        {
                            return BoxFirst { box_tested, prim_tested: false, dist: None };
                        }
                        let dist = p.intersect(ray, mindist, maxdist);
                        BoxFirst { box_tested, prim_tested: true, dist }
                    })*
                }
            }

            pub fn enter(&self, ray: &Ray, mindist: f64, hitdist: f64) -> bool {
                match self {
                    $($(#[cfg($cfg)])? Prim::$variant(p) => p.enter(ray, mindist, hitdist),)*
                }
            }
        }
    };
}

primitives! {
    Sphere(Sphere) {
        name: "sphere", closed: true, bounded: true, box_test_first: false,
        syntax: [sphere::SYNTAX],
    }
    Box(Aabox) {
        name: "box", closed: true, bounded: true, box_test_first: false,
        syntax: [aabox::SYNTAX],
    }
    Plane(Plane) {
        name: "plane", closed: false, bounded: false, box_test_first: false,
        syntax: [plane::SYNTAX],
    }
    Disc(Disc) {
        name: "disc", closed: false, bounded: true, box_test_first: false,
        syntax: [disc::SYNTAX],
    }
    Cylinder(Box<Cylinder>) {
        name: "cylinder", closed: false, bounded: true, box_test_first: true,
        syntax: [cylinder::SYNTAX],
    }
    /// Boxed, as the torus and every primitive larger than a flat
    /// triangle: the largest would otherwise set the size of every
    /// primitive of a million-triangle mesh.
    Cone(Box<Cone>) {
        name: "cone", closed: false, bounded: true, box_test_first: true,
        syntax: [cone::SYNTAX],
    }
    Torus(Box<Torus>) {
        name: "torus", closed: true, bounded: true, box_test_first: true,
        syntax: [torus::SYNTAX],
    }
    Blob(Box<Blob>) {
        name: "blob", closed: true, bounded: true, box_test_first: true,
        syntax: [blob::SYNTAX],
    }
    Triangle(Triangle) {
        name: "triangle", closed: false, bounded: true, box_test_first: false,
        syntax: [triangle::SYNTAX, triangle::UV_SYNTAX],
    }
    Polygon(Polygon) {
        name: "polygon", closed: false, bounded: true, box_test_first: false,
        syntax: [poly::SYNTAX],
    }
    // sic: rayshade's spelling
    HeightField(HeightField) {
        name: "heighfield", closed: false, bounded: true, box_test_first: true,
        syntax: [hf::SYNTAX],
    }
    // The worked example of ARCHITECTURE.md's "Adding a primitive".
    #[cfg(test)]
    Parallelogram(Box<parallelogram::Parallelogram>) {
        name: "parallelogram", closed: false, bounded: true, box_test_first: false,
        syntax: [parallelogram::SYNTAX],
    }
}

/// Every keyword that makes a primitive.
pub fn syntax() -> impl Iterator<Item = &'static Syntax> {
    SYNTAX_BY_TYPE.iter().flat_map(|row| row.iter().copied())
}

impl Prim {
    /// Rayshade's advisory "Inconsistent triangle normals": a Phong
    /// triangle whose vertex normals made it turn around.
    pub fn normals_against_order(&self) -> bool {
        matches!(self, Prim::Triangle(t) if t.turned_by_normals())
    }
}

/// Builds a primitive from its keyword and the values its parameters take,
/// as the parser would (for tests).
#[cfg(test)]
pub(crate) fn build(
    keyword: &str,
    values: Vec<crate::model::syntax::Value>,
) -> Result<Prim, BuildError> {
    let syntax = syntax()
        .find(|s| s.keyword == keyword)
        .expect("a primitive keyword");
    let mut args = Args::default();
    for v in values {
        args.push(v);
    }
    let prim = (syntax.build)(&mut args, BuildOptions::default());
    assert!(args.all_taken(), "{keyword} left values untaken");
    prim
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::EPSILON;
    use crate::model::syntax::Value::{Count, Number as N, Vector as V};

    #[test]
    fn prim_is_send_sync() {
        fn check<T: Send + Sync>() {}
        check::<Prim>();
    }

    #[test]
    fn keywords_are_described_once() {
        let mut seen = std::collections::HashSet::new();
        for s in syntax() {
            assert!(seen.insert(s.keyword), "{} is described twice", s.keyword);
        }
        assert_eq!(seen.len(), 13, "12 of rayshade and the worked example");
    }

    #[test]
    fn cone_with_equal_radii_is_a_cylinder() {
        let cone = |apex_radius| {
            build(
                "cone",
                vec![
                    N(1.0),
                    V(Vec3::ZERO),
                    N(apex_radius),
                    V(vec3(0.0, 0.0, 2.0)),
                ],
            )
            .unwrap()
        };
        let p = cone(1.000001);
        assert_eq!(p.name(), "cylinder");
        let r = Ray::new(vec3(-5.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), 0.0);
        let t = p.intersect(&r, EPSILON, 100.0).unwrap();
        assert!((t - 4.0).abs() < 1e-12);
        assert_eq!(cone(2.0).name(), "cone");
    }

    #[test]
    fn dispatch_and_flags() {
        let plane = build("plane", vec![V(Vec3::ZERO), V(vec3(0.0, 0.0, 1.0))]).unwrap();
        assert!(plane.is_unbounded() && !plane.is_closed() && !plane.box_test_first());
        assert!(plane.bounds().is_empty());
        let b = build("box", vec![V(Vec3::ZERO), V(vec3(1.0, 1.0, 1.0))]).unwrap();
        assert!(b.is_closed() && !b.is_unbounded() && !b.box_test_first());
        let corners = [Vec3::ZERO, vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0)];
        let t = build(
            "triangle",
            vec![V(corners[0]), V(corners[1]), V(corners[2]), Count(0)],
        )
        .unwrap();
        assert!(!t.is_closed() && !t.box_test_first() && !t.normals_against_order());
        let torus = build(
            "torus",
            vec![N(1.0), N(0.25), V(Vec3::ZERO), V(vec3(0.0, 0.0, 1.0))],
        )
        .unwrap();
        assert!(torus.is_closed() && torus.box_test_first());
        let r = Ray::new(vec3(0.2, 0.2, 1.0), vec3(0.0, 0.0, -1.0), 0.0);
        assert_eq!(t.intersect(&r, EPSILON, 10.0), Some(1.0));
        assert_eq!(t.normal(r.at(1.0)).geometric, vec3(0.0, 0.0, 1.0));
        assert!(t.enter(&r, EPSILON, 1.0));
        // Prims without an inverse mapping give rayshade's default.
        assert_eq!(b.uv(Vec3::ZERO, Vec3::ZERO), UvInfo::default());
        let ends = |r| vec![N(1.0), V(Vec3::ZERO), N(r), V(vec3(0.0, 0.0, 2.0))];
        let (cone, cylinder) = (build("cone", ends(0.5)), build("cone", ends(1.0)));
        let prims = [plane, b, t, torus, cone.unwrap(), cylinder.unwrap()];
        // The one-dispatch test is the box test (where the type makes it
        // first) and then `intersect`, step by step, on random rays from
        // around and inside the shapes, some grazing their boxes.
        let mut rng = crate::random::Drand48::new(11);
        let mut r = move |scale: f64| (rng.next_f64() * 2.0 - 1.0) * scale;
        let mut boxes_missed = 0;
        for _ in 0..4000 {
            let pos = vec3(r(3.0), r(3.0), r(3.0));
            let aim = vec3(r(1.2), r(1.2), r(1.2) + 0.5);
            let dir = (aim - pos).normalized();
            if (dir.length() - 1.0).abs() > 1e-9 {
                continue;
            }
            let ray = Ray::new(pos, dir, 0.0);
            let inv = ray.inv_dir();
            let (mindist, maxdist) = (EPSILON, r(6.0).abs() + 1.0);
            for p in &prims {
                let box_tested = p.box_test_first() && !p.is_unbounded();
                let missed_box = box_tested
                    && p.bounds()
                        .ray_interval_inv(&ray, &inv, mindist, maxdist)
                        .is_none();
                boxes_missed += usize::from(missed_box);
                let expected = BoxFirst {
                    box_tested,
                    prim_tested: !missed_box,
                    dist: (!missed_box)
                        .then(|| p.intersect(&ray, mindist, maxdist))
                        .flatten(),
                };
                let got = p.intersect_box_first(&ray, &inv, mindist, maxdist);
                assert_eq!(
                    (got.box_tested, got.prim_tested, got.dist.map(f64::to_bits)),
                    (
                        expected.box_tested,
                        expected.prim_tested,
                        expected.dist.map(f64::to_bits)
                    ),
                    "{} {ray:?}",
                    p.name()
                );
            }
        }
        assert!(boxes_missed > 100, "{boxes_missed}");
    }

    #[test]
    fn phong_triangles_against_their_vertex_order_are_noted() {
        let down = V(vec3(0.0, 0.0, -1.0));
        let p = [Vec3::ZERO, vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0)];
        let t = build(
            "triangle",
            vec![
                V(p[0]),
                down.clone(),
                V(p[1]),
                Count(1),
                down.clone(),
                V(p[2]),
                down,
            ],
        )
        .unwrap();
        assert!(t.normals_against_order());
    }
}
