//! Planar polygon with any number of vertices; the front side is the one
//! from which the vertices run counter-clockwise.
//!
//! The inside test is a winding number computed by quadrants, in the
//! plane of the normal's dominant axis.

use super::util::{enter_by_normal, rs_normalize};
use super::{BuildError, Normal, UvInfo};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3, vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Axis {
    X,
    Y,
    Z,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    /// Unit normal.
    pub norm: Vec3,
    d: f64,
    axis: Axis,
    points: Vec<Vec3>,
    /// The vertices projected on the dominant plane, for the inside test.
    proj: Vec<(f64, f64)>,
}

impl Polygon {
    /// `points` in scene-file order. `flip` is rayshade's -f option.
    pub fn new(points: &[Vec3], flip: bool) -> Result<Polygon, BuildError> {
        let degenerate = || BuildError::Degenerate("Degenerate polygon.".into());
        if points.len() < 3 {
            return Err(degenerate());
        }
        // Newell's method.
        let mut n = Vec3::ZERO;
        let mut prev = points[points.len() - 1];
        for &cur in points {
            n.x += (prev.y - cur.y) * (prev.z + cur.z);
            n.y += (prev.z - cur.z) * (prev.x + cur.x);
            n.z += (prev.x - cur.x) * (prev.y + cur.y);
            prev = cur;
        }
        if rs_normalize(&mut n) == 0.0 {
            return Err(degenerate());
        }
        if flip {
            n *= -1.0;
        }
        let (ax, ay, az) = (n.x.abs(), n.y.abs(), n.z.abs());
        let m = ax.max(ay.max(az));
        // Ties go to the earlier axis here (unlike triangles).
        let axis = if m == ax {
            Axis::X
        } else if m == ay {
            Axis::Y
        } else {
            Axis::Z
        };
        let project = |p: Vec3| match axis {
            Axis::X => (p.y, p.z),
            Axis::Y => (p.x, p.z),
            Axis::Z => (p.x, p.y),
        };
        Ok(Polygon {
            norm: n,
            d: n.dot(points[0]),
            axis,
            points: points.to_vec(),
            proj: points.iter().map(|&p| project(p)).collect(),
        })
    }

    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        let k = self.norm.dot(ray.dir);
        if k.abs() < EPSILON {
            return None;
        }
        let dist = (self.d - self.norm.dot(ray.pos)) / k;
        if dist < mindist || dist > maxdist {
            return None;
        }
        let (p, d) = (ray.pos, ray.dir);
        let (cu, cv) = match self.axis {
            Axis::X => (p.y + dist * d.y, p.z + dist * d.z),
            Axis::Y => (p.x + dist * d.x, p.z + dist * d.z),
            Axis::Z => (p.x + dist * d.x, p.y + dist * d.y),
        };
        // Quadrants around the centre: 0 = (+,+), 1 = (-,+), 2 = (-,-), 3 = (+,-).
        let quadrant = |(u, v): (f64, f64)| -> i32 {
            if u < cu {
                if v < cv { 2 } else { 1 }
            } else if v < cv {
                3
            } else {
                0
            }
        };
        let mut winding = 0i32;
        let mut last = self.proj[self.proj.len() - 1];
        let mut lastq = quadrant(last);
        for &cur in &self.proj {
            let q = quadrant(cur);
            if q != lastq {
                if (lastq + 1) & 3 == q {
                    winding += 1;
                } else if (q + 1) & 3 == lastq {
                    winding -= 1;
                } else {
                    // Diagonal jump: which side of the centre does the edge
                    // cross the horizontal line through it?
                    let right = last.0 - cur.0;
                    let left = (last.1 - cur.1) * (cu - last.0);
                    if left + last.1 * right > right * cv {
                        winding += 2;
                    } else {
                        winding -= 2;
                    }
                }
                lastq = q;
            }
            last = cur;
        }
        (winding != 0).then_some(dist)
    }

    pub fn normal(&self, _pos: Vec3) -> Normal {
        Normal::flat(self.norm)
    }

    /// Rayshade simply uses x and y as u and v.
    pub fn uv(&self, pos: Vec3, _norm: Vec3) -> UvInfo {
        UvInfo {
            uv: Vec2 { u: pos.x, v: pos.y },
            dpdu: vec3(1.0, 0.0, 0.0),
            dpdv: vec3(0.0, 1.0, 0.0),
        }
    }

    pub fn bounds(&self) -> Bounds {
        let mut b = Bounds::new(self.points[0], self.points[0]);
        for &p in &self.points[1..] {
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
    use super::*;

    fn down(x: f64, y: f64) -> Ray {
        Ray::new(vec3(x, y, 5.0), vec3(0.0, 0.0, -1.0), 0.0)
    }

    /// An L-shaped (concave) hexagon in z = 1, counter-clockwise from +z.
    fn ell() -> Polygon {
        let pts = [
            vec3(0.0, 0.0, 1.0),
            vec3(2.0, 0.0, 1.0),
            vec3(2.0, 1.0, 1.0),
            vec3(1.0, 1.0, 1.0),
            vec3(1.0, 2.0, 1.0),
            vec3(0.0, 2.0, 1.0),
        ];
        Polygon::new(&pts, false).unwrap()
    }

    #[test]
    fn hit_miss_concave() {
        let p = ell();
        assert_eq!(p.intersect(&down(0.5, 0.5), EPSILON, 100.0), Some(4.0));
        assert_eq!(p.intersect(&down(1.5, 0.5), EPSILON, 100.0), Some(4.0));
        assert_eq!(p.intersect(&down(0.5, 1.5), EPSILON, 100.0), Some(4.0));
        // The notch of the L is outside.
        assert_eq!(p.intersect(&down(1.5, 1.5), EPSILON, 100.0), None);
        assert_eq!(p.intersect(&down(3.0, 0.5), EPSILON, 100.0), None);
        assert_eq!(p.intersect(&down(0.5, 0.5), EPSILON, 3.0), None);
        // Edge-on ray in the plane.
        let graze = Ray::new(vec3(-1.0, 0.5, 1.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(p.intersect(&graze, EPSILON, 100.0), None);
        // From below.
        let up = Ray::new(vec3(0.5, 0.5, 0.0), vec3(0.0, 0.0, 1.0), 0.0);
        assert_eq!(p.intersect(&up, EPSILON, 100.0), Some(1.0));
    }

    #[test]
    fn clockwise_winding_also_hits() {
        // The winding number is -1 for clockwise vertices: still inside.
        let pts = [
            vec3(0.0, 0.0, 0.0),
            vec3(0.0, 1.0, 0.0),
            vec3(1.0, 0.0, 0.0),
        ];
        let p = Polygon::new(&pts, false).unwrap();
        assert_eq!(p.norm, vec3(0.0, 0.0, -1.0));
        assert_eq!(p.intersect(&down(0.2, 0.2), EPSILON, 100.0), Some(5.0));
    }

    #[test]
    fn normal_uv_bounds_enter_flip() {
        let p = ell();
        assert_eq!(p.normal(Vec3::ZERO).shading, vec3(0.0, 0.0, 1.0));
        let uv = p.uv(vec3(0.5, 1.5, 1.0), p.norm);
        assert_eq!(uv.uv, Vec2 { u: 0.5, v: 1.5 });
        assert_eq!(
            p.bounds(),
            Bounds::new(vec3(0.0, 0.0, 1.0), vec3(2.0, 2.0, 1.0))
        );
        assert!(p.enter(&down(0.5, 0.5), EPSILON, 4.0));
        let f = Polygon::new(p.points(), true).unwrap();
        assert_eq!(f.norm, vec3(0.0, 0.0, -1.0));
        assert!(!f.enter(&down(0.5, 0.5), EPSILON, 4.0));
    }

    #[test]
    fn degenerate() {
        let e = Polygon::new(&[Vec3::ZERO, vec3(1.0, 0.0, 0.0)], false);
        assert_eq!(e, Err(BuildError::Degenerate("Degenerate polygon.".into())));
        let line = [Vec3::ZERO, vec3(1.0, 0.0, 0.0), vec3(2.0, 0.0, 0.0)];
        let e = Polygon::new(&line, false);
        assert_eq!(e, Err(BuildError::Degenerate("Degenerate polygon.".into())));
    }
}
