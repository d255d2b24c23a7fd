//! Planar polygon with any number of vertices; the front side is the one
//! from which the vertices run counter-clockwise.
//!
//! The inside test is a winding number computed by quadrants, in the
//! plane of the normal's dominant axis.

use super::util::enter_by_normal;
use super::{BuildError, Normal, Prim, Syntax, UvInfo};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3, vec3};
use crate::model::syntax::Param;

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
    /// Boxed slices rather than vectors: small enough to stay inline in
    /// the primitive enum, and so in the object, without a pointer more.
    points: Box<[Vec3]>,
    /// The vertices projected on the dominant plane, for the inside test.
    proj: Box<[(f64, f64)]>,
    /// For polygons with many vertices, their edges sorted into bands.
    bands: Option<Box<Bands>>,
}

/// Polygons with more vertices than this get an edge index: SPD's gears
/// have faces of 144 vertices, and testing every edge for every ray that
/// reaches the face dominates their render time.
const BANDED_VERTICES: usize = 16;

/// Edges sorted into horizontal bands of the projected polygon, so the
/// winding number around a point needs only the edges of its band.
#[derive(Clone, Debug, PartialEq)]
struct Bands {
    umin: f64,
    umax: f64,
    vmin: f64,
    vmax: f64,
    /// Bands per unit of v.
    scale: f64,
    /// For each band, the edges (index of their end vertex) whose v range
    /// overlaps it.
    edges: Vec<Vec<u32>>,
}

impl Bands {
    fn new(proj: &[(f64, f64)]) -> Option<Bands> {
        let (mut umin, mut umax, mut vmin, mut vmax) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(u, v) in proj {
            umin = umin.min(u);
            umax = umax.max(u);
            vmin = vmin.min(v);
            vmax = vmax.max(v);
        }
        // Flat in v (or NaN anywhere): no bands; the quadrant test serves.
        if vmax <= vmin || umax < umin || vmax.is_nan() || umax.is_nan() {
            return None;
        }
        let count = (proj.len() as f64).sqrt().ceil() as usize;
        let scale = count as f64 / (vmax - vmin);
        let band = |v: f64| (((v - vmin) * scale) as usize).min(count - 1);
        let mut edges = vec![Vec::new(); count];
        let mut last = proj[proj.len() - 1];
        for (i, &cur) in proj.iter().enumerate() {
            let (lo, hi) = (band(last.1.min(cur.1)), band(last.1.max(cur.1)));
            for b in &mut edges[lo..=hi] {
                b.push(i as u32);
            }
            last = cur;
        }
        Some(Bands {
            umin,
            umax,
            vmin,
            vmax,
            scale,
            edges,
        })
    }

    /// Whether (cu, cv) is inside (non-zero winding), counting signed
    /// crossings of the ray toward +u with the edges of its band.
    fn inside(&self, proj: &[(f64, f64)], cu: f64, cv: f64) -> bool {
        if cu < self.umin || cu > self.umax || cv < self.vmin || cv > self.vmax {
            return false;
        }
        let b = (((cv - self.vmin) * self.scale) as usize).min(self.edges.len() - 1);
        let mut winding = 0i32;
        for &i in &self.edges[b] {
            let i = i as usize;
            let a = proj[if i == 0 { proj.len() - 1 } else { i - 1 }];
            let e = proj[i];
            let left = (e.0 - a.0) * (cv - a.1) - (cu - a.0) * (e.1 - a.1);
            if a.1 <= cv {
                if e.1 > cv && left > 0.0 {
                    winding += 1;
                }
            } else if e.1 <= cv && left < 0.0 {
                winding -= 1;
            }
        }
        winding != 0
    }
}

/// Winding number of the projected polygon around (cu, cv), counted by
/// quadrants around that point: 0 = (+,+), 1 = (-,+), 2 = (-,-), 3 = (+,-).
#[inline(always)]
fn winding_number(proj: &[(f64, f64)], cu: f64, cv: f64) -> i32 {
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
    let mut last = proj[proj.len() - 1];
    let mut lastq = quadrant(last);
    for &cur in proj {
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
    winding
}

/// `poly [SURFACE] POINT...`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "poly",
    params: &[Param::Repeat {
        group: &[Param::Vector("a vertex")],
        max: usize::MAX,
        what: "vertices",
    }],
    build: |a, opts| {
        let points: Vec<Vec3> = (0..a.count()).map(|_| a.vector()).collect();
        Polygon::new(&points, opts.flip).map(Prim::Polygon)
    },
    from_numbers: None,
};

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
        if n.normalize() == 0.0 {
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
        let proj: Vec<(f64, f64)> = points.iter().map(|&p| project(p)).collect();
        let bands = (proj.len() > BANDED_VERTICES)
            .then(|| Bands::new(&proj).map(Box::new))
            .flatten();
        Ok(Polygon {
            norm: n,
            d: n.dot(points[0]),
            axis,
            points: points.into(),
            proj: proj.into_boxed_slice(),
            bands,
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
        if let Some(b) = &self.bands {
            return b.inside(&self.proj, cu, cv).then_some(dist);
        }
        let winding = match &*self.proj {
            // Meshes are mostly triangles: a known length lets the compiler
            // unroll the walk (the same operations in the same order).
            &[a, b, c] => winding_number(&[a, b, c], cu, cv),
            proj => winding_number(proj, cu, cv),
        };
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

#[cfg(test)]
mod banded_tests {
    use super::*;

    /// A star with many points, tested with and without the band index:
    /// both inside tests agree away from the edges.
    #[test]
    fn banded_inside_test_agrees_with_the_quadrant_test() {
        let n = 72;
        let pts: Vec<Vec3> = (0..n)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / n as f64;
                let r = if i % 2 == 0 { 2.0 } else { 0.7 };
                vec3(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect();
        let banded = Polygon::new(&pts, false).unwrap();
        assert!(banded.bands.is_some());
        let mut plain = banded.clone();
        plain.bands = None;
        let mut rng = crate::random::Drand48::new(5);
        let mut inside = 0;
        for _ in 0..20000 {
            let (x, y) = (rng.next_f64() * 5.0 - 2.5, rng.next_f64() * 5.0 - 2.5);
            let ray = Ray::new(vec3(x, y, 5.0), vec3(0.0, 0.0, -1.0), 0.0);
            let a = banded.intersect(&ray, EPSILON, 100.0);
            let b = plain.intersect(&ray, EPSILON, 100.0);
            assert_eq!(a, b, "at {x}, {y}");
            inside += a.is_some() as u32;
        }
        assert!(inside > 2000 && inside < 18000, "{inside}");
    }
}
