//! Disc: radius, centre and normal.

use super::util::enter_by_normal;
use super::{BuildError, BuildOptions, Normal, Prim, Syntax, UvInfo, vector_at};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3};
use crate::model::syntax::Param;
use std::f64::consts::TAU;

#[derive(Clone, Debug, PartialEq)]
pub struct Disc {
    pub pos: Vec3,
    /// Unit normal.
    pub norm: Vec3,
    /// Squared radius (rayshade keeps only this).
    rsq: f64,
    d: f64,
}

/// `disc [SURFACE] RADIUS CENTER NORMAL`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "disc",
    params: &[
        Param::Number("the radius"),
        Param::Vector("the center"),
        Param::Vector("the normal"),
    ],
    build: |a, opts| of_numbers(&a.numbers::<7>(), opts),
    from_numbers: Some(of_numbers),
};

/// `disc r x y z nx ny nz`.
fn of_numbers(v: &[f64], _: BuildOptions) -> Result<Prim, BuildError> {
    Disc::new(v[0], vector_at(v, 1), vector_at(v, 4)).map(Prim::Disc)
}

impl Disc {
    pub fn new(radius: f64, pos: Vec3, norm: Vec3) -> Result<Disc, BuildError> {
        if radius < EPSILON {
            return Err(BuildError::Degenerate("Degenerate disc.".into()));
        }
        let mut n = norm;
        if n.normalize() == 0.0 {
            return Err(BuildError::Degenerate("Degenerate disc normal.".into()));
        }
        Ok(Disc {
            pos,
            norm: n,
            rsq: radius * radius,
            d: pos.dot(n),
        })
    }

    /// Unlike the sphere, a hit exactly at `mindist` or `maxdist` counts.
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
        let h = ray.at(t) - self.pos;
        (h.dot(h) <= self.rsq).then_some(t)
    }

    pub fn normal(&self, _pos: Vec3) -> Normal {
        Normal::flat(self.norm)
    }

    /// v is the distance from the centre over the radius. The angle u is
    /// computed, as in rayshade, from the *absolute* x and y of the point
    /// (not relative to the centre), so it is only a true polar angle for
    /// discs centred at the origin of their space; kept for fidelity.
    /// dpdv is the unnormalized radius vector and dpdu = dpdv x norm.
    pub fn uv(&self, pos: Vec3, norm: Vec3) -> UvInfo {
        let r = pos - self.pos;
        let dsq = r.x * r.x + r.y * r.y + r.z * r.z;
        if dsq < EPSILON {
            // Rayshade returns here without touching dpdu/dpdv.
            return UvInfo::default();
        }
        let dist = dsq.sqrt();
        let v = dist / self.rsq.sqrt();
        let val = pos.x / dist;
        let u = if val.abs() > 1.0 {
            0.5
        } else {
            let a = val.acos() / TAU;
            if pos.y < 0.0 { 1.0 - a } else { a }
        };
        UvInfo {
            uv: Vec2 { u, v },
            dpdu: r.cross(norm),
            dpdv: r,
        }
    }

    /// The disc projected on each axis: radius times sin of the angle
    /// between that axis and the normal.
    pub fn bounds(&self) -> Bounds {
        let rad = self.rsq.sqrt();
        let n = self.norm;
        let e = |c: f64| rad * (1.0 - c * c).sqrt();
        let ext = Vec3 {
            x: e(n.x),
            y: e(n.y),
            z: e(n.z),
        };
        Bounds::new(self.pos - ext, self.pos + ext)
    }

    pub fn enter(&self, ray: &Ray, _mindist: f64, hitdist: f64) -> bool {
        enter_by_normal(ray, hitdist, |p| self.normal(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    fn disc() -> Disc {
        Disc::new(2.0, Vec3::ZERO, vec3(0.0, 0.0, 3.0)).unwrap()
    }

    #[test]
    fn hit_miss_edge() {
        let d = disc();
        let r = Ray::new(vec3(1.0, 1.0, 5.0), vec3(0.0, 0.0, -1.0), 0.0);
        assert_eq!(d.intersect(&r, EPSILON, 100.0), Some(5.0));
        let out = Ray::new(vec3(1.5, 1.5, 5.0), vec3(0.0, 0.0, -1.0), 0.0);
        assert_eq!(d.intersect(&out, EPSILON, 100.0), None);
        // Exactly on the rim (distance^2 == r^2) is a hit.
        let rim = Ray::new(vec3(2.0, 0.0, 5.0), vec3(0.0, 0.0, -1.0), 0.0);
        assert_eq!(d.intersect(&rim, EPSILON, 100.0), Some(5.0));
        // Hit exactly at maxdist counts (rayshade tests dist > maxdist).
        assert_eq!(d.intersect(&r, EPSILON, 5.0), Some(5.0));
        let edge_on = Ray::new(vec3(-5.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(d.intersect(&edge_on, EPSILON, 100.0), None);
    }

    #[test]
    fn uv_normal_bounds_enter() {
        let d = disc();
        // (0, 1, 0): v = 1/2, u = acos(0)/2pi = 1/4.
        let uv = d.uv(vec3(0.0, 1.0, 0.0), vec3(0.0, 0.0, 1.0));
        assert!((uv.uv.u - 0.25).abs() < 1e-15 && (uv.uv.v - 0.5).abs() < 1e-15);
        // (0,1,0) x (0,0,1) = (1,0,0).
        assert_eq!(uv.dpdu, vec3(1.0, 0.0, 0.0));
        // y < 0 mirrors u.
        let uv = d.uv(vec3(0.0, -2.0, 0.0), vec3(0.0, 0.0, 1.0));
        assert!((uv.uv.u - 0.75).abs() < 1e-15 && (uv.uv.v - 1.0).abs() < 1e-15);
        assert_eq!(
            d.uv(Vec3::ZERO, vec3(0.0, 0.0, 1.0)).uv,
            Vec2 { u: 0.0, v: 0.0 }
        );
        assert_eq!(d.normal(Vec3::ZERO).geometric, vec3(0.0, 0.0, 1.0));
        // Normal along z: full radius in x and y, zero thickness in z.
        assert_eq!(
            d.bounds(),
            Bounds::new(vec3(-2.0, -2.0, 0.0), vec3(2.0, 2.0, 0.0))
        );
        let down = Ray::new(vec3(0.0, 0.0, 5.0), vec3(0.0, 0.0, -1.0), 0.0);
        assert!(d.enter(&down, EPSILON, 5.0));
    }

    #[test]
    fn degenerate() {
        assert_eq!(
            Disc::new(0.0, Vec3::ZERO, vec3(0.0, 0.0, 1.0)),
            Err(BuildError::Degenerate("Degenerate disc.".into()))
        );
        assert_eq!(
            Disc::new(1.0, Vec3::ZERO, Vec3::ZERO),
            Err(BuildError::Degenerate("Degenerate disc normal.".into()))
        );
    }
}
