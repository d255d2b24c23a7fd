//! Torus: swept radius, tube radius, centre and axis.
//!
//! Intersected in a canonical space (centre at the origin, axis along z,
//! same size) by solving the quartic in the ray parameter.

use super::canon::Canon;
use super::roots::solve_quartic;
use super::util::enter_by_normal;
use super::{BuildError, Normal, Prim, Syntax, UvInfo};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3, vec3};
use crate::model::syntax::Param;
use std::f64::consts::TAU;

#[derive(Clone, Debug, PartialEq)]
pub struct Torus {
    /// Swept radius (centre to tube centre).
    pub a: f64,
    /// Tube radius.
    pub b: f64,
    aa: f64,
    bb: f64,
    canon: Canon,
    /// Worked out once: the hierarchy's cull test asks for it per ray.
    bounds: Bounds,
}

/// `torus [SURFACE] SWEPT_RADIUS TUBE_RADIUS CENTER NORMAL`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "torus",
    params: &[
        Param::Number("the swept radius"),
        Param::Number("the tube radius"),
        Param::Vector("the center"),
        Param::Vector("the normal"),
    ],
    build: |a, _| {
        Torus::new(a.number(), a.number(), a.vector(), a.vector()).map(|t| Prim::Torus(Box::new(t)))
    },
    from_numbers: None,
};

impl Torus {
    pub fn new(swept: f64, tube: f64, pos: Vec3, norm: Vec3) -> Result<Torus, BuildError> {
        if swept < EPSILON || tube < EPSILON {
            return Err(BuildError::Degenerate("Degenerate torus.".into()));
        }
        let mut n = norm;
        if n.normalize() == 0.0 {
            return Err(BuildError::Degenerate("Degenerate torus normal.".into()));
        }
        let canon = Canon::new(pos, n, 1.0, 1.0)?;
        let r = swept + tube;
        let bounds = canon.bounds_out(Bounds::new(vec3(-r, -r, -tube), vec3(r, r, tube)));
        Ok(Torus {
            a: swept,
            b: tube,
            aa: swept * swept,
            bb: tube * tube,
            canon,
            bounds,
        })
    }

    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        let (p, d, f) = self.canon.ray_in(ray);
        let nmin = mindist * f;
        // ((R-a)^2 + z^2 - b^2)((R+a)^2 + z^2 - b^2) = 0 with R^2 = x^2 + y^2,
        // along a ray with unit direction.
        let z0s = p.z * p.z;
        let z1s = d.z * d.z;
        let tz = p.z * d.z;
        let g0s = p.x * p.x + p.y * p.y + z0s - self.aa - self.bb;
        let g2s = p.x * d.x + p.y * d.y + tz;
        let c = [
            g0s * g0s + 4.0 * self.aa * (z0s - self.bb),
            4.0 * (g2s * g0s + 2.0 * self.aa * tz),
            2.0 * (g0s + 2.0 * g2s * g2s + 2.0 * self.aa * z1s),
            4.0 * g2s,
            1.0,
        ];
        let mut s = [0.0; 4];
        let n = solve_quartic(&c, &mut s);
        // Smallest root past mindist; 0 doubles as "none yet", as in rayshade.
        let mut dist = 0.0;
        for &r in &s[..n] {
            if r > nmin && (dist == 0.0 || r < dist) {
                dist = r;
            }
        }
        let dist = dist / f;
        (dist > mindist && dist < maxdist).then_some(dist)
    }

    /// From the nearest point of the tube's centre circle to the hit point.
    pub fn normal(&self, pos: Vec3) -> Normal {
        let p = self.canon.point_in(pos);
        let dist = (p.x * p.x + p.y * p.y).sqrt();
        let (xm, ym) = if dist > EPSILON {
            (self.a * p.x / dist, self.a * p.y / dist)
        } else {
            (0.0, 0.0)
        };
        Normal::flat(self.canon.normal_out(vec3(p.x - xm, p.y - ym, p.z)))
    }

    /// u = angle around the axis / 2pi; v = angle around the tube / 2pi,
    /// with the seam on the inside of the ring.
    pub fn uv(&self, pos: Vec3, norm: Vec3) -> UvInfo {
        let p = self.canon.point_in(pos);
        let rad = (p.x * p.x + p.y * p.y).sqrt();
        let cost = p.x / rad;
        let sint = p.y / rad;
        let mut u = if cost > 1.0 {
            0.0
        } else if cost < -1.0 {
            0.5
        } else {
            cost.acos() / TAU
        };
        if sint < 0.0 {
            u = 1.0 - u;
        }
        let dpdu = (self.canon.vector_out(vec3(-p.y, p.x, 0.0))).normalized();
        let cosphi = -(rad - self.a) / self.b;
        let mut v = if cosphi > 1.0 {
            0.0
        } else if cosphi < -1.0 {
            0.5
        } else {
            cosphi.acos() / TAU
        };
        if p.z > 0.0 {
            v = 1.0 - v;
        }
        // Rayshade maps norm x dpdu through the matrix once more.
        let dpdv = (self.canon.vector_out(norm.cross(dpdu))).normalized();
        UvInfo {
            uv: Vec2 { u, v },
            dpdu,
            dpdv,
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
        (a - b).abs() < 1e-7
    }
    fn vclose(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-9
    }

    fn torus() -> Torus {
        Torus::new(2.0, 0.5, Vec3::ZERO, vec3(0.0, 0.0, 1.0)).unwrap()
    }

    fn hit(t: &Torus, p: Vec3, d: Vec3) -> Option<f64> {
        t.intersect(&Ray::new(p, d.normalized(), 0.0), EPSILON, 100.0)
    }

    #[test]
    fn hits_and_misses() {
        let t = torus();
        let x = vec3(1.0, 0.0, 0.0);
        // Outer equator at x = -2.5.
        assert!(close(hit(&t, vec3(-10.0, 0.0, 0.0), x).unwrap(), 7.5));
        // From the hole, the inner equator at x = 1.5.
        assert!(close(hit(&t, Vec3::ZERO, x).unwrap(), 1.5));
        // From inside the tube, its far side at x = 2.5.
        assert!(close(hit(&t, vec3(2.0, 0.0, 0.0), x).unwrap(), 0.5));
        // Straight down through the hole.
        assert_eq!(hit(&t, vec3(0.0, 0.0, 5.0), vec3(0.0, 0.0, -1.0)), None);
        // Down onto the top of the tube.
        assert!(close(
            hit(&t, vec3(2.0, 0.0, 5.0), vec3(0.0, 0.0, -1.0)).unwrap(),
            4.5
        ));
        // Too high above.
        assert_eq!(hit(&t, vec3(-10.0, 0.0, 0.6), x), None);
    }

    #[test]
    fn near_grazing() {
        let t = torus();
        // Just under the top (z = 0.49): the tube is cut near x = -2, where
        // x = -2 - sqrt(0.25 - 0.49^2).
        let d = hit(&t, vec3(-10.0, 0.0, 0.49), vec3(1.0, 0.0, 0.0)).unwrap();
        let expect = 10.0 - 2.0 - (0.25f64 - 0.49 * 0.49).sqrt();
        assert!((d - expect).abs() < 1e-6, "{d} vs {expect}");
        assert_eq!(hit(&t, vec3(-10.0, 0.0, 0.51), vec3(1.0, 0.0, 0.0)), None);
    }

    #[test]
    fn normals() {
        let t = torus();
        assert!(vclose(
            t.normal(vec3(2.5, 0.0, 0.0)).shading,
            vec3(1.0, 0.0, 0.0)
        ));
        assert!(vclose(
            t.normal(vec3(1.5, 0.0, 0.0)).shading,
            vec3(-1.0, 0.0, 0.0)
        ));
        assert!(vclose(
            t.normal(vec3(0.0, 2.0, 0.5)).geometric,
            vec3(0.0, 0.0, 1.0)
        ));
        // A tilted torus: axis along +x, so the top of the tube faces +x.
        let tilted = Torus::new(2.0, 0.5, Vec3::ZERO, vec3(1.0, 0.0, 0.0)).unwrap();
        let n = tilted.normal(vec3(0.5, 0.0, 2.0)).shading;
        assert!(vclose(n, vec3(1.0, 0.0, 0.0)), "{n:?}");
    }

    #[test]
    fn uv_at_known_points() {
        let t = torus();
        let z = vec3(0.0, 0.0, 1.0);
        // Outer equator on +x: u = 0, v = acos(-1)/2pi = 1/2.
        let uv = t.uv(vec3(2.5, 0.0, 0.0), vec3(1.0, 0.0, 0.0)).uv;
        assert!(close(uv.u, 0.0) && close(uv.v, 0.5));
        // Inner equator: v = acos(1)/2pi = 0 (the seam).
        assert!(close(t.uv(vec3(1.5, 0.0, 0.0), -z).uv.v, 0.0));
        // Top of the tube: cosphi = 0 -> 1/4, mirrored above the plane.
        assert!(close(t.uv(vec3(2.0, 0.0, 0.5), z).uv.v, 0.75));
        // Quarter turns around the axis.
        assert!(close(t.uv(vec3(0.0, 2.5, 0.0), z).uv.u, 0.25));
        assert!(close(t.uv(vec3(0.0, -2.5, 0.0), z).uv.u, 0.75));
    }

    #[test]
    fn bounds_enter_degenerate() {
        let t = torus();
        let b = t.bounds();
        assert!(vclose(b.min, vec3(-2.5, -2.5, -0.5)) && vclose(b.max, vec3(2.5, 2.5, 0.5)));
        let r = Ray::new(vec3(-10.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert!(t.enter(&r, EPSILON, 7.5));
        assert!(!t.enter(&r, EPSILON, 8.5));
        assert_eq!(
            Torus::new(0.0, 1.0, Vec3::ZERO, vec3(0.0, 0.0, 1.0)),
            Err(BuildError::Degenerate("Degenerate torus.".into()))
        );
        assert_eq!(
            Torus::new(1.0, 0.5, Vec3::ZERO, Vec3::ZERO),
            Err(BuildError::Degenerate("Degenerate torus normal.".into()))
        );
    }
}
