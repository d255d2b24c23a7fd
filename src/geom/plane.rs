//! Infinite plane through a point with a given normal.

use super::util::enter_by_normal;
use super::{BuildError, Normal, Prim, Syntax, UvInfo};
use crate::math::coord_sys;
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3};
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    pub pos: Vec3,
    /// Unit normal.
    pub norm: Vec3,
    d: f64,
}

/// `plane [SURFACE] POINT NORMAL`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "plane",
    params: &[Param::Vector("a point"), Param::Vector("the normal")],
    build: |a, _| Plane::new(a.vector(), a.vector()).map(Prim::Plane),
    from_numbers: None,
};

impl Plane {
    pub fn new(pos: Vec3, norm: Vec3) -> Result<Plane, BuildError> {
        let mut n = norm;
        if n.normalize() == 0.0 {
            return Err(BuildError::Degenerate("Degenerate plane normal.".into()));
        }
        Ok(Plane {
            pos,
            norm: n,
            d: n.dot(pos),
        })
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        let k = self.norm.dot(ray.dir);
        if k.abs() < EPSILON {
            return None;
        }
        let t = (self.d - self.norm.dot(ray.pos)) / k;
        (t > mindist && t < maxdist).then_some(t)
    }

    pub fn normal(&self, _pos: Vec3) -> Normal {
        Normal::flat(self.norm)
    }

    /// Coordinates in a frame built from `norm` (the normal the caller
    /// hands over, possibly flipped toward the viewer, as in rayshade), with
    /// the plane's point as origin.
    pub fn uv(&self, pos: Vec3, norm: Vec3) -> UvInfo {
        let (du, dv) = coord_sys(norm);
        let v = pos - self.pos;
        UvInfo {
            uv: Vec2 {
                u: v.dot(du),
                v: v.dot(dv),
            },
            dpdu: du,
            dpdv: dv,
        }
    }

    /// A plane is unbounded: this returns `Bounds::EMPTY` (min > max, the
    /// marker rayshade uses too). Check `Prim::is_unbounded` rather than
    /// relying on the marker.
    pub fn bounds(&self) -> Bounds {
        Bounds::EMPTY
    }

    pub fn enter(&self, ray: &Ray, _mindist: f64, hitdist: f64) -> bool {
        enter_by_normal(ray, hitdist, |p| self.normal(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    fn floor() -> Plane {
        Plane::new(vec3(0.0, 0.0, 1.0), vec3(0.0, 0.0, 2.0)).unwrap()
    }

    #[test]
    fn hit_miss_grazing() {
        let p = floor();
        let down = Ray::new(vec3(3.0, 4.0, 5.0), vec3(0.0, 0.0, -1.0), 0.0);
        assert_eq!(p.intersect(&down, EPSILON, 100.0), Some(4.0));
        let up = Ray::new(vec3(3.0, 4.0, 5.0), vec3(0.0, 0.0, 1.0), 0.0);
        assert_eq!(p.intersect(&up, EPSILON, 100.0), None);
        // Parallel within EPSILON: no hit even though the ray is in the plane.
        let graze = Ray::new(vec3(0.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(p.intersect(&graze, EPSILON, 100.0), None);
        // From below (the "inside" of a plane is just the other side).
        let below = Ray::new(vec3(0.0, 0.0, -1.0), vec3(0.0, 0.0, 1.0), 0.0);
        assert_eq!(p.intersect(&below, EPSILON, 100.0), Some(2.0));
    }

    #[test]
    fn normal_uv_enter_bounds() {
        let p = floor();
        assert_eq!(p.normal(Vec3::ZERO).shading, vec3(0.0, 0.0, 1.0));
        // For n = +z the frame is u = x, v = y (see math::coord_sys).
        let uv = p.uv(vec3(2.0, 3.0, 1.0), vec3(0.0, 0.0, 1.0));
        assert_eq!(uv.uv, Vec2 { u: 2.0, v: 3.0 });
        assert_eq!(uv.dpdu, vec3(1.0, 0.0, 0.0));
        let down = Ray::new(vec3(0.0, 0.0, 5.0), vec3(0.0, 0.0, -1.0), 0.0);
        assert!(p.enter(&down, EPSILON, 4.0));
        let up = Ray::new(vec3(0.0, 0.0, -5.0), vec3(0.0, 0.0, 1.0), 0.0);
        assert!(!p.enter(&up, EPSILON, 6.0));
        assert!(p.bounds().is_empty());
    }

    #[test]
    fn zero_normal_is_degenerate() {
        assert_eq!(
            Plane::new(Vec3::ZERO, vec3(0.0, 1e-6, 0.0)),
            Err(BuildError::Degenerate("Degenerate plane normal.".into()))
        );
    }
}
