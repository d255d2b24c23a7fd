//! Sphere: centre and radius.

use super::{BuildError, BuildOptions, Normal, Prim, Syntax, UvInfo, vector_at};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3, vec3};
use crate::model::syntax::Param;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f64,
    rsq: f64,
}

/// `sphere [SURFACE] RADIUS CENTER`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "sphere",
    params: &[Param::Number("the radius"), Param::Vector("the center")],
    build: |a, opts| of_numbers(&a.numbers::<4>(), opts),
    from_numbers: Some(of_numbers),
};

/// `sphere r x y z`.
fn of_numbers(v: &[f64], _: BuildOptions) -> Result<Prim, BuildError> {
    Sphere::new(v[0], vector_at(v, 1)).map(Prim::Sphere)
}

impl Sphere {
    pub fn new(radius: f64, center: Vec3) -> Result<Sphere, BuildError> {
        // Written so that NaN is refused too.
        if radius.is_nan() || radius < EPSILON {
            return Err(BuildError::Degenerate("Degenerate sphere.".into()));
        }
        Ok(Sphere {
            center,
            radius,
            rsq: radius * radius,
        })
    }

    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        let adj = self.center - ray.pos;
        let b = adj.dot(ray.dir);
        let disc = b * b - adj.dot(adj) + self.rsq;
        if disc < 0.0 {
            return None;
        }
        let root = disc.sqrt();
        let near = b - root;
        if near > mindist {
            return (near < maxdist).then_some(near);
        }
        let far = b + root;
        (far > mindist && far < maxdist).then_some(far)
    }

    pub fn normal(&self, pos: Vec3) -> Normal {
        Normal::flat((pos - self.center) / self.radius)
    }

    pub fn enter(&self, ray: &Ray, mindist: f64, _hitdist: f64) -> bool {
        let p = ray.at(mindist) - self.center;
        p.dot(p) > self.rsq
    }

    pub fn uv(&self, pos: Vec3, _norm: Vec3) -> UvInfo {
        let n = (pos - self.center).normalized();
        let phi = if n.z > 1.0 {
            PI
        } else if n.z < -1.0 {
            0.0
        } else {
            (-n.z).acos()
        };
        let v = phi / PI;
        let u = if v.abs() < EPSILON || (v - 1.0).abs() < EPSILON {
            0.0
        } else {
            let c = n.x / phi.sin();
            let theta = if c > 1.0 {
                0.0
            } else if c < -1.0 {
                0.5
            } else {
                c.acos() / (2.0 * PI)
            };
            if n.y > 0.0 { theta } else { 1.0 - theta }
        };
        let dpdu = vec3(-n.y, n.x, 0.0).normalized();
        let dpdv = n.cross(dpdu).normalized();
        UvInfo {
            uv: Vec2 { u, v },
            dpdu,
            dpdv,
        }
    }

    pub fn bounds(&self) -> Bounds {
        let r = vec3(self.radius, self.radius, self.radius);
        Bounds::new(self.center - r, self.center + r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Sphere {
        Sphere::new(1.0, Vec3::ZERO).unwrap()
    }

    #[test]
    fn hits_front_then_back() {
        let s = unit();
        let r = Ray::new(vec3(0.0, -5.0, 0.0), vec3(0.0, 1.0, 0.0), 0.0);
        assert_eq!(s.intersect(&r, EPSILON, 100.0), Some(4.0));
        let inside = Ray::new(Vec3::ZERO, vec3(0.0, 1.0, 0.0), 0.0);
        assert_eq!(s.intersect(&inside, EPSILON, 100.0), Some(1.0));
        assert!(s.intersect(&r, EPSILON, 3.0).is_none());
    }

    #[test]
    fn misses_and_grazes() {
        let s = unit();
        let miss = Ray::new(vec3(0.0, -5.0, 1.5), vec3(0.0, 1.0, 0.0), 0.0);
        assert!(s.intersect(&miss, EPSILON, 100.0).is_none());
        let graze = Ray::new(vec3(0.0, -5.0, 1.0), vec3(0.0, 1.0, 0.0), 0.0);
        assert_eq!(s.intersect(&graze, EPSILON, 100.0), Some(5.0));
    }

    #[test]
    fn normal_points_out_and_uv_at_poles() {
        let s = unit();
        assert_eq!(s.normal(vec3(0.0, 0.0, 1.0)).shading, vec3(0.0, 0.0, 1.0));
        assert_eq!(s.uv(vec3(0.0, 0.0, -1.0), Vec3::ZERO).uv.v, 0.0);
        assert_eq!(s.uv(vec3(0.0, 0.0, 1.0), Vec3::ZERO).uv.v, 1.0);
        let eq = s.uv(vec3(1.0, 0.0, 0.0), Vec3::ZERO).uv;
        assert!((eq.v - 0.5).abs() < 1e-12);
    }

    #[test]
    fn zero_radius_is_degenerate() {
        assert!(matches!(
            Sphere::new(0.0, Vec3::ZERO),
            Err(BuildError::Degenerate(_))
        ));
    }
}
