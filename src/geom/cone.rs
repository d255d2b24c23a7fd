//! Open truncated cone (no caps): base radius and point, apex radius and point.
//!
//! Intersected in a canonical space where the cone is x^2 + y^2 = z^2, cut to
//! `start <= z <= 1`; the wider end is at z = 1 with unit radius.
//! Equal radii make a cylinder: use `Prim::cone`, which does what
//! rayshade's parser does, rather than `Cone::new`, which refuses them.

use super::canon::Canon;
use super::cylinder::Cylinder;
use super::util::{enter_by_normal, equal};
use super::{BuildError, Normal, Prim, Syntax, UvInfo};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3, vec3};
use crate::model::syntax::Param;
use std::f64::consts::TAU;

#[derive(Clone, Debug, PartialEq)]
pub struct Cone {
    canon: Canon,
    /// Worked out once: the hierarchy's cull test asks for it per ray.
    bounds: Bounds,
    /// Canonical z where the cone starts (ratio of the radii).
    start: f64,
}

/// `cone [SURFACE] BASE_RADIUS BASE APEX_RADIUS APEX`. Like rayshade's
/// parser, radii equal within EPSILON make a cylinder of the base radius.
pub const SYNTAX: Syntax = Syntax {
    keyword: "cone",
    params: &[
        Param::Number("the base radius"),
        Param::Vector("the base"),
        Param::Number("the apex radius"),
        Param::Vector("the apex"),
    ],
    build: |a, _| {
        let (base_radius, base, apex_radius, apex) =
            (a.number(), a.vector(), a.number(), a.vector());
        if equal(base_radius, apex_radius) {
            Cylinder::new(base_radius, base, apex).map(|c| Prim::Cylinder(Box::new(c)))
        } else {
            Cone::new(base_radius, base, apex_radius, apex).map(|c| Prim::Cone(Box::new(c)))
        }
    },
    from_numbers: None,
};

impl Cone {
    pub fn new(
        base_radius: f64,
        base: Vec3,
        apex_radius: f64,
        apex: Vec3,
    ) -> Result<Cone, BuildError> {
        // The canonical cone widens toward +z, so the narrow end comes first.
        let (br, bot, ar, top) = if apex_radius < base_radius {
            (apex_radius, apex, base_radius, base)
        } else if equal(apex_radius, base_radius) {
            return Err(BuildError::Degenerate(
                "Cone is a cylinder -- discarding.".into(),
            ));
        } else {
            (base_radius, base, apex_radius, apex)
        };
        let mut axis = top - bot;
        let len = axis.normalize();
        if len < EPSILON {
            return Err(BuildError::Degenerate("Degenerate cone.".into()));
        }
        // Radius change per unit length, and how far below `bot` the
        // (virtual) tip of the cone lies.
        let tantheta = (ar - br) / len;
        let lprime = br / tantheta;
        let origin = axis * -lprime + bot;
        let tlen = lprime + len;
        let canon = Canon::new(origin, axis, ar, tlen)?;
        let start = lprime / tlen;
        let bounds = canon.bounds_out(Bounds::new(vec3(-1.0, -1.0, start), vec3(1.0, 1.0, 1.0)));
        Ok(Cone {
            canon,
            bounds,
            start,
        })
    }

    #[inline]
    fn z_ok(&self, t: f64, nmin: f64, z: f64) -> bool {
        !(t < nmin || z < self.start || z > 1.0)
    }

    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        let (p, d, f) = self.canon.ray_in(ray);
        let nmin = mindist * f;
        let a = d.x * d.x + d.y * d.y - d.z * d.z;
        let b = d.x * p.x + d.y * p.y - d.z * p.z;
        let c = p.x * p.x + p.y * p.y - p.z * p.z;
        let t = if a.abs() < EPSILON {
            // Ray parallel to a generator line: a single root.
            let t1 = -0.5 * c / b;
            if !self.z_ok(t1, nmin, p.z + t1 * d.z) {
                return None;
            }
            t1 / f
        } else {
            let disc = b * b - a * c;
            if disc < 0.0 {
                return None;
            }
            let disc = disc.sqrt();
            let t1 = (-b + disc) / a;
            let t2 = (-b - disc) / a;
            let ok1 = self.z_ok(t1, nmin, p.z + t1 * d.z);
            let ok2 = self.z_ok(t2, nmin, p.z + t2 * d.z);
            match (ok1, ok2) {
                (false, false) => return None,
                (false, true) => t2 / f,
                (true, false) => t1 / f,
                (true, true) => t1.min(t2) / f,
            }
        };
        (t < maxdist).then_some(t)
    }

    /// (p x z) x p in canonical space, taken back out.
    pub fn normal(&self, pos: Vec3) -> Normal {
        let p = self.canon.point_in(pos);
        let n = vec3(p.x * p.z, p.y * p.z, -p.x * p.x - p.y * p.y);
        Normal::flat(self.canon.normal_out(n))
    }

    /// u = angle / 2pi, v = 0 at the narrow end, 1 at the wide end.
    /// The derivatives reproduce rayshade exactly, oddities included: dpdu
    /// goes through the canonical->primitive matrix twice and dpdv stays the
    /// canonical-space position.
    pub fn uv(&self, pos: Vec3, _norm: Vec3) -> UvInfo {
        let p = self.canon.point_in(pos);
        let v = (p.z - self.start) / (1.0 - self.start);
        let u = if p.z < EPSILON {
            0.0
        } else {
            let val = p.x / p.z;
            if val > 1.0 {
                0.0
            } else if val < -1.0 {
                0.5
            } else {
                let a = val.acos() / TAU;
                if p.y < 0.0 { 1.0 - a } else { a }
            }
        };
        let du = self
            .canon
            .vector_out(self.canon.vector_out(vec3(-p.y, p.x, 0.0)));
        UvInfo {
            uv: Vec2 { u, v },
            dpdu: du.normalized(),
            dpdv: p.normalized(),
        }
    }

    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    pub fn enter(&self, ray: &Ray, _mindist: f64, hitdist: f64) -> bool {
        enter_by_normal(ray, hitdist, |p| self.normal(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }
    fn vclose(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-9
    }

    /// Radius 1 at the origin widening to radius 2 at (0,0,2): radius is
    /// 1 + z/2, the virtual tip at z = -2, start = 2/4.
    fn cone() -> Cone {
        Cone::new(1.0, Vec3::ZERO, 2.0, vec3(0.0, 0.0, 2.0)).unwrap()
    }

    #[test]
    fn hit_miss_inside_grazing() {
        let c = cone();
        // At z = 1 the radius is 1.5.
        let r = Ray::new(vec3(-10.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert!(close(c.intersect(&r, EPSILON, 100.0).unwrap(), 8.5));
        let inside = Ray::new(vec3(0.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert!(close(c.intersect(&inside, EPSILON, 100.0).unwrap(), 1.5));
        // Below the narrow end: the virtual cone is there but clipped away.
        let below = Ray::new(vec3(-10.0, 0.0, -1.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(c.intersect(&below, EPSILON, 100.0), None);
        let miss = Ray::new(vec3(-10.0, 3.0, 1.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(c.intersect(&miss, EPSILON, 100.0), None);
        // Tangent to the circle of radius 1.5 at z = 1: double root at 10.
        let graze = Ray::new(vec3(1.5, -10.0, 1.0), vec3(0.0, 1.0, 0.0), 0.0);
        assert!(close(c.intersect(&graze, EPSILON, 100.0).unwrap(), 10.0));
        // Parallel to the generator line x = 1 + z/2 (the a == 0 branch),
        // from the axis: x = s, z = 2s never meets x = 1 + s, and meets the
        // opposite wall x = -(1 + s) only at s = -1/2, behind the origin.
        let along = Ray::new(Vec3::ZERO, vec3(1.0, 0.0, 2.0).normalized(), 0.0);
        assert_eq!(c.intersect(&along, EPSILON, 100.0), None);
    }

    #[test]
    fn normal_uv_bounds() {
        let c = cone();
        // Surface r = 1 + z/2 has outward normal along (1, 0, -1/2).
        let n = c.normal(vec3(1.5, 0.0, 1.0));
        assert!(vclose(n.shading, vec3(2.0, 0.0, -1.0).normalized()));
        let uv = c.uv(vec3(1.5, 0.0, 1.0), Vec3::ZERO);
        assert!(close(uv.uv.u, 0.0) && close(uv.uv.v, 0.5));
        let uv = c.uv(vec3(0.0, -1.5, 1.0), Vec3::ZERO);
        assert!(close(uv.uv.u, 0.75));
        let uv = c.uv(vec3(1.0, 0.0, 0.0), Vec3::ZERO);
        assert!(close(uv.uv.v, 0.0));
        let b = c.bounds();
        // Rayshade bounds the canonical box [-1,1]^2 x [start,1]: the full
        // wide radius across all z.
        assert!(vclose(b.min, vec3(-2.0, -2.0, 0.0)) && vclose(b.max, vec3(2.0, 2.0, 2.0)));
        let r = Ray::new(vec3(-10.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert!(c.enter(&r, EPSILON, 8.5));
    }

    #[test]
    fn swapped_ends_give_the_same_cone() {
        let a = cone();
        let b = Cone::new(2.0, vec3(0.0, 0.0, 2.0), 1.0, Vec3::ZERO).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn degenerate() {
        let e = Cone::new(1.0, Vec3::ZERO, 1.0, vec3(0.0, 0.0, 1.0));
        assert_eq!(
            e,
            Err(BuildError::Degenerate(
                "Cone is a cylinder -- discarding.".into()
            ))
        );
        let e = Cone::new(1.0, Vec3::ZERO, 2.0, Vec3::ZERO);
        assert_eq!(e, Err(BuildError::Degenerate("Degenerate cone.".into())));
    }
}
