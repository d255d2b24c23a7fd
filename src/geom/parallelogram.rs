//! Parallelogram: a corner and two edges. Not part of rayshade's language:
//! it exists, in test builds only, as the worked example of adding a
//! primitive (ARCHITECTURE.md, "Adding a primitive"), and its tests show
//! that the three steps given there are all it takes.

use super::util::enter_by_normal;
use super::{BuildError, Normal, Prim, Syntax, UvInfo};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3};
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Parallelogram {
    corner: Vec3,
    u: Vec3,
    v: Vec3,
    /// Unit normal, u x v.
    norm: Vec3,
    /// (u x v) / |u x v|^2: dotted with the cross products of a hit's
    /// offset, it gives the hit's coordinates along u and v.
    w: Vec3,
    d: f64,
}

/// `parallelogram [SURFACE] CORNER EDGE_U EDGE_V`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "parallelogram",
    params: &[
        Param::Vector("the corner"),
        Param::Vector("the first edge"),
        Param::Vector("the second edge"),
    ],
    build: |a, _| {
        Parallelogram::new(a.vector(), a.vector(), a.vector())
            .map(|p| Prim::Parallelogram(Box::new(p)))
    },
    from_numbers: None,
};

impl Parallelogram {
    pub fn new(corner: Vec3, u: Vec3, v: Vec3) -> Result<Parallelogram, BuildError> {
        let n = u.cross(v);
        let area_sq = n.dot(n);
        if area_sq < EPSILON * EPSILON {
            return Err(BuildError::Degenerate("Degenerate parallelogram.".into()));
        }
        let mut norm = n;
        norm.normalize();
        Ok(Parallelogram {
            corner,
            u,
            v,
            norm,
            w: n / area_sq,
            d: norm.dot(corner),
        })
    }

    /// Coordinates of a point of the plane along the two edges.
    fn coords(&self, p: Vec3) -> (f64, f64) {
        let q = p - self.corner;
        (self.w.dot(q.cross(self.v)), self.w.dot(self.u.cross(q)))
    }

    /// A hit exactly at `mindist` or `maxdist` counts, as for discs.
    #[inline]
    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        let denom = self.norm.dot(ray.dir);
        if denom.abs() < EPSILON {
            return None;
        }
        let t = (self.d - self.norm.dot(ray.pos)) / denom;
        if t < mindist || t > maxdist {
            return None;
        }
        let (a, b) = self.coords(ray.at(t));
        ((0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b)).then_some(t)
    }

    pub fn normal(&self, _pos: Vec3) -> Normal {
        Normal::flat(self.norm)
    }

    /// (u, v) run from 0 to 1 along the two edges.
    pub fn uv(&self, pos: Vec3, _norm: Vec3) -> UvInfo {
        let (u, v) = self.coords(pos);
        UvInfo {
            uv: Vec2 { u, v },
            dpdu: self.u,
            dpdv: self.v,
        }
    }

    pub fn bounds(&self) -> Bounds {
        let mut b = Bounds::EMPTY;
        for p in [
            self.corner,
            self.corner + self.u,
            self.corner + self.v,
            self.corner + self.u + self.v,
        ] {
            b.include(p);
        }
        b
    }

    pub fn enter(&self, ray: &Ray, _mindist: f64, hitdist: f64) -> bool {
        enter_by_normal(ray, hitdist, |p| self.normal(p))
    }
}

#[cfg(test)]
mod tests {
    use crate::lang::cpp::Preprocessed;
    use crate::lang::parser::{ParseOptions, parse};
    use crate::math::{EPSILON, Ray, vec3};
    use crate::object::ObjKind;

    /// The new keyword reads, builds and renders through the same paths as
    /// rayshade's own primitives, with nothing added to the parser.
    #[test]
    fn the_worked_example_is_a_whole_primitive() {
        let text = "surface red diffuse 1 0 0\n\
                    parallelogram red 0 0 0  2 0 0  0 1 0\n\
                    parallelogram 0 0 0  0 0 0  0 1 0\n";
        let pre = Preprocessed::identity("p.ray", text.to_string());
        let parsed = parse(&pre.text, &pre, &ParseOptions::default()).unwrap();
        // The flat one is dropped with rayshade's kind of warning.
        assert_eq!(parsed.warnings.len(), 1, "{:?}", parsed.warnings);
        assert!(
            parsed.warnings[0]
                .to_string()
                .contains("Degenerate parallelogram")
        );
        let [obj] = parsed.scene.world_children() else {
            panic!("one object expected");
        };
        let ObjKind::Prim(p) = &obj.kind else {
            panic!("a primitive expected");
        };
        assert_eq!(p.name(), "parallelogram");
        assert!(!p.is_closed() && !p.box_test_first() && !p.is_unbounded());
        let b = p.bounds();
        assert_eq!((b.min, b.max), (vec3(0.0, 0.0, 0.0), vec3(2.0, 1.0, 0.0)));
        let down = |x, y| Ray::new(vec3(x, y, 3.0), vec3(0.0, 0.0, -1.0), 0.0);
        assert_eq!(p.intersect(&down(1.5, 0.5), EPSILON, 10.0), Some(3.0));
        assert_eq!(p.intersect(&down(2.5, 0.5), EPSILON, 10.0), None);
        let uv = p.uv(vec3(1.5, 0.25, 0.0), vec3(0.0, 0.0, 1.0)).uv;
        assert!((uv.u - 0.75).abs() < 1e-12 && (uv.v - 0.25).abs() < 1e-12);
        assert_eq!(p.normal(vec3(1.0, 0.5, 0.0)).shading, vec3(0.0, 0.0, 1.0));
        let red = obj.surf.as_ref().expect("its surface");
        assert_eq!(red.diff.r, 1.0);
    }
}
