//! Axis-aligned box given by two opposite corners (rayshade's `box`).

use super::util::{bounds_intersect, equal, out_of_bounds};
use super::{BuildError, Normal, Prim, Syntax, UvInfo};
use crate::math::{Bounds, Ray, Vec3, vec3};
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Aabox {
    pub bounds: Bounds,
}

/// `box [SURFACE] CORNER1 CORNER2`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "box",
    params: &[
        Param::Vector("a corner"),
        Param::Vector("the opposite corner"),
    ],
    build: |a, _| Aabox::new(a.vector(), a.vector()).map(Prim::Box),
    from_numbers: None,
};

impl Aabox {
    pub fn new(v1: Vec3, v2: Vec3) -> Result<Aabox, BuildError> {
        let size = v1 - v2;
        if equal(size.x, 0.0) || equal(size.y, 0.0) || equal(size.z, 0.0) {
            return Err(BuildError::Degenerate("Degenerate box.".into()));
        }
        Ok(Aabox {
            bounds: Bounds::new(v1.min(v2), v1.max(v2)),
        })
    }

    /// The box is hollow for this test: from inside, the exit face is hit.
    #[inline]
    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        bounds_intersect(ray, &self.bounds, mindist, maxdist)
    }

    /// The first face (in rayshade's order +x, -x, +y, -y, +z, -z) within
    /// EPSILON of the point. A point on no face gets a zero normal, as in
    /// rayshade (which warns "Confusion in nrmbox!").
    pub fn normal(&self, pos: Vec3) -> Normal {
        let b = &self.bounds;
        let n = if equal(pos.x, b.max.x) {
            vec3(1.0, 0.0, 0.0)
        } else if equal(pos.x, b.min.x) {
            vec3(-1.0, 0.0, 0.0)
        } else if equal(pos.y, b.max.y) {
            vec3(0.0, 1.0, 0.0)
        } else if equal(pos.y, b.min.y) {
            vec3(0.0, -1.0, 0.0)
        } else if equal(pos.z, b.max.z) {
            vec3(0.0, 0.0, 1.0)
        } else if equal(pos.z, b.min.z) {
            vec3(0.0, 0.0, -1.0)
        } else {
            Vec3::ZERO
        };
        Normal::flat(n)
    }

    /// Rayshade has no inverse mapping for boxes.
    pub fn uv(&self, _pos: Vec3, _norm: Vec3) -> UvInfo {
        UvInfo::default()
    }

    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// Entering when the ray starts (at `mindist`) outside the box.
    pub fn enter(&self, ray: &Ray, mindist: f64, _hitdist: f64) -> bool {
        out_of_bounds(ray.at(mindist), &self.bounds)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::EPSILON;

    fn unit() -> Aabox {
        // Corners given in "wrong" order on purpose: min/max are sorted out.
        Aabox::new(vec3(1.0, 1.0, 1.0), vec3(-1.0, -1.0, -1.0)).unwrap()
    }

    fn ray(p: Vec3, d: Vec3) -> Ray {
        Ray::new(p, d.normalized(), 0.0)
    }

    #[test]
    fn hit_miss_and_inside() {
        let b = unit();
        let r = ray(vec3(0.0, 0.0, -5.0), vec3(0.0, 0.0, 1.0));
        assert_eq!(b.intersect(&r, EPSILON, 100.0), Some(4.0));
        assert_eq!(b.intersect(&r, EPSILON, 3.0), None);
        let miss = ray(vec3(2.0, 0.0, -5.0), vec3(0.0, 0.0, 1.0));
        assert_eq!(b.intersect(&miss, EPSILON, 100.0), None);
        // From the centre the exit face at distance 1 is reported.
        let inside = ray(Vec3::ZERO, vec3(0.0, 0.0, 1.0));
        assert_eq!(b.intersect(&inside, EPSILON, 100.0), Some(1.0));
    }

    #[test]
    fn grazing_along_a_face_hits() {
        // A ray running in the plane x = 1 lies on the face: the slab test
        // counts the face as inside, so it hits the -z face at distance 4.
        let b = unit();
        let r = ray(vec3(1.0, 0.0, -5.0), vec3(0.0, 0.0, 1.0));
        assert_eq!(b.intersect(&r, EPSILON, 100.0), Some(4.0));
    }

    #[test]
    fn normals_by_face() {
        let b = unit();
        assert_eq!(b.normal(vec3(1.0, 0.3, 0.2)).shading, vec3(1.0, 0.0, 0.0));
        assert_eq!(b.normal(vec3(0.3, -1.0, 0.2)).shading, vec3(0.0, -1.0, 0.0));
        assert_eq!(
            b.normal(vec3(0.3, 0.2, -1.0)).geometric,
            vec3(0.0, 0.0, -1.0)
        );
        // Edge: +x wins over +y because it is tested first.
        assert_eq!(b.normal(vec3(1.0, 1.0, 0.0)).shading, vec3(1.0, 0.0, 0.0));
        assert_eq!(b.normal(Vec3::ZERO).shading, Vec3::ZERO);
    }

    #[test]
    fn bounds_enter_uv() {
        let b = unit();
        assert_eq!(
            b.bounds(),
            Bounds::new(vec3(-1.0, -1.0, -1.0), vec3(1.0, 1.0, 1.0))
        );
        let r = ray(vec3(0.0, 0.0, -5.0), vec3(0.0, 0.0, 1.0));
        assert!(b.enter(&r, EPSILON, 4.0));
        let inside = ray(Vec3::ZERO, vec3(0.0, 0.0, 1.0));
        assert!(!b.enter(&inside, EPSILON, 1.0));
        assert_eq!(
            b.uv(vec3(1.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0)),
            UvInfo::default()
        );
    }

    #[test]
    fn flat_box_is_degenerate() {
        let e = Aabox::new(vec3(0.0, 0.0, 0.0), vec3(1.0, 1.0, 0.000001));
        assert_eq!(e, Err(BuildError::Degenerate("Degenerate box.".into())));
    }
}
