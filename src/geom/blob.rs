//! Blob (metaballs): the surface where the summed density of the balls
//! equals a threshold.
//!
//! Each ball of strength s and radius r contributes
//! `s (1 - d^2/r^2)^2 = s d^4/r^4 - 2 s d^2/r^2 + s` within distance r of
//! its centre, nothing beyond. Along a ray the spheres of influence cut the
//! ray into intervals where a fixed set of balls is active; on each interval
//! the summed density is a quartic in t, solved in order of distance.

use super::roots::solve_quartic;
use super::util::enter_by_normal;
use super::{BuildError, Normal, Prim, Syntax, UvInfo};
use crate::math::{Bounds, EPSILON, Ray, Vec3, vec3};
use crate::model::syntax::Param;
use std::cell::RefCell;

/// One metaball as written in the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetaBall {
    pub strength: f64,
    pub radius: f64,
    pub center: Vec3,
}

/// A ball with its density polynomial in d^2: c4 d^4 + c2 d^2 + c0.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Ball {
    center: Vec3,
    rsq: f64,
    c0: f64,
    c2: f64,
    c4: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Blob {
    pub threshold: f64,
    balls: Vec<Ball>,
    /// Worked out once: the hierarchy's cull test asks for it per ray.
    bounds: Bounds,
}

/// Where the ray enters or leaves one ball's sphere of influence, with the
/// coefficients accumulated for the interval that starts there.
#[derive(Clone, Copy)]
struct Crossing {
    bound: f64,
    ball: usize,
    start: bool,
    c: [f64; 5],
}

thread_local! {
    // Scratch space reused by every blob intersection on this thread, so
    // that the inner loop does not allocate once it has warmed up, and no
    // state is shared between threads (rayshade keeps it in the object).
    static CROSSINGS: RefCell<Vec<Crossing>> = const { RefCell::new(Vec::new()) };
}

/// Every ray that reaches a blob sums all its balls: past this many, a
/// render would take days.
const MAX_BALLS: usize = 100_000;

/// `blob [SURFACE] THRESHOLD (STRENGTH RADIUS CENTER)...`, the balls in
/// scene-file order.
pub const SYNTAX: Syntax = Syntax {
    keyword: "blob",
    params: &[
        Param::Number("the threshold"),
        Param::Repeat {
            group: &[
                Param::Number("a ball's strength"),
                Param::Number("a ball's radius"),
                Param::Vector("a ball's center"),
            ],
            max: MAX_BALLS,
            what: "balls",
        },
    ],
    build: |a, _| {
        let threshold = a.number();
        let balls: Vec<MetaBall> = (0..a.count())
            .map(|_| MetaBall {
                strength: a.number(),
                radius: a.number(),
                center: a.vector(),
            })
            .collect();
        Blob::new(threshold, &balls).map(|b| Prim::Blob(Box::new(b)))
    },
    from_numbers: None,
};

impl Blob {
    /// `balls` in scene-file order. Rayshade's parser builds its list by
    /// prepending, so it stores and sums the balls in reverse order; this
    /// does the same, which keeps the floating-point sums identical.
    pub fn new(threshold: f64, balls: &[MetaBall]) -> Result<Blob, BuildError> {
        if balls.is_empty() {
            return Err(BuildError::Degenerate("blob field not correct.".into()));
        }
        let mut list = Vec::with_capacity(balls.len());
        for m in balls.iter().rev() {
            if m.strength < EPSILON || m.radius < EPSILON {
                return Err(BuildError::Degenerate(
                    "Degenerate metaball in blob (sr).".into(),
                ));
            }
            let rsq = m.radius * m.radius;
            list.push(Ball {
                center: m.center,
                rsq,
                c0: m.strength,
                c2: -(2.0 * m.strength) / rsq,
                c4: m.strength / (rsq * rsq),
            });
        }
        let mut blob = Blob {
            threshold,
            balls: list,
            bounds: Bounds::EMPTY,
        };
        blob.bounds = blob.influence_bounds();
        Ok(blob)
    }

    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        CROSSINGS.with(|cell| match cell.try_borrow_mut() {
            Ok(mut v) => self.intersect_with(ray, mindist, maxdist, &mut v),
            // Not reachable (no re-entry), but never panic in the inner loop.
            Err(_) => self.intersect_with(ray, mindist, maxdist, &mut Vec::new()),
        })
    }

    fn intersect_with(
        &self,
        ray: &Ray,
        mindist: f64,
        maxdist: f64,
        xs: &mut Vec<Crossing>,
    ) -> Option<f64> {
        xs.clear();
        for (i, m) in self.balls.iter().enumerate() {
            let adj = m.center - ray.pos;
            let b = adj.x * ray.dir.x + adj.y * ray.dir.y + adj.z * ray.dir.z;
            let t = b * b - adj.x * adj.x - adj.y * adj.y - adj.z * adj.z + m.rsq;
            // A tangent ray gets no interval: the ball adds nothing there.
            if t > 0.0 {
                let t = t.sqrt();
                let dmin = (b - t).max(mindist);
                let dmax = b + t;
                if dmax > dmin {
                    let c = [0.0; 5];
                    xs.push(Crossing {
                        bound: dmin,
                        ball: i,
                        start: true,
                        c,
                    });
                    xs.push(Crossing {
                        bound: dmax,
                        ball: i,
                        start: false,
                        c,
                    });
                }
            }
        }
        if xs.is_empty() {
            return None;
        }
        sort_by_bound(xs);

        let n = xs.len();
        let mut inside = 0i32;
        let mut is = 0usize;
        let mut s = [0.0; 4];
        while is < n {
            // Consume crossings up to the start of the next non-empty
            // interval, spreading each entered ball's coefficients over the
            // crossings until it is left.
            loop {
                let x = xs[is];
                if x.start {
                    inside += 1;
                    let c = self.coefficients(x.ball, ray);
                    let mut k = is;
                    while k < n && (xs[k].ball != x.ball || xs[k].start) {
                        for (acc, ci) in xs[k].c.iter_mut().zip(c) {
                            *acc += ci;
                        }
                        k += 1;
                    }
                } else {
                    inside -= 1;
                }
                let open = inside > 0 && is + 1 < n && xs[is].bound != xs[is + 1].bound;
                if !open {
                    is += 1;
                }
                if is >= n {
                    return None;
                }
                if open {
                    break;
                }
            }

            let mut c = xs[is].c;
            c[0] -= self.threshold;
            let num = solve_quartic(&c, &mut s);
            let lo = xs[is].bound - EPSILON;
            let hi = xs[is + 1].bound + EPSILON;
            // 0 doubles as "no root yet", as in rayshade.
            let mut dist = 0.0;
            for &r in &s[..num] {
                if r >= lo && r <= hi && (dist == 0.0 || r < dist) {
                    dist = r;
                }
            }
            if num > 0 && dist > mindist && dist < maxdist {
                return Some(dist);
            }
            is += 1;
        }
        None
    }

    /// The quartic in t of one ball's density along the ray (unit direction).
    #[inline]
    fn coefficients(&self, i: usize, ray: &Ray) -> [f64; 5] {
        let m = &self.balls[i];
        let d = ray.pos - m.center;
        let a1 = d.x * ray.dir.x + d.y * ray.dir.y + d.z * ray.dir.z;
        let a0 = d.x * d.x + d.y * d.y + d.z * d.z;
        let (c0, c2, c4) = (m.c0, m.c2, m.c4);
        [
            c4 * a0 * a0 + c2 * a0 + c0,
            2.0 * a1 * (2.0 * c4 * a0 + c2),
            2.0 * c4 * (2.0 * a1 * a1 + a0) + c2,
            4.0 * c4 * a1,
            c4,
        ]
    }

    /// Minus the gradient of the density, so the normal points out.
    pub fn normal(&self, pos: Vec3) -> Normal {
        let mut n = Vec3::ZERO;
        for m in &self.balls {
            let d = pos - m.center;
            let dist = d.x * d.x + d.y * d.y + d.z * d.z;
            if dist <= m.rsq {
                let k = -2.0 * (2.0 * m.c4 * dist + m.c2);
                n.x += d.x * k;
                n.y += d.y * k;
                n.z += d.z * k;
            }
        }
        n.normalize();
        Normal::flat(n)
    }

    /// Rayshade has no inverse mapping for blobs.
    pub fn uv(&self, _pos: Vec3, _norm: Vec3) -> UvInfo {
        UvInfo::default()
    }

    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// The union of the spheres of influence.
    fn influence_bounds(&self) -> Bounds {
        let mut b = Bounds::EMPTY;
        for m in &self.balls {
            let r = m.rsq.sqrt();
            b.include(m.center - vec3(r, r, r));
            b.include(m.center + vec3(r, r, r));
        }
        b
    }

    pub fn enter(&self, ray: &Ray, _mindist: f64, hitdist: f64) -> bool {
        enter_by_normal(ray, hitdist, |p| self.normal(p))
    }
}

/// Stable insertion sort by distance: no allocation, and the lists are short.
/// (Ties only arise when several spheres of influence contain the ray
/// origin; their order then only changes the order of a sum.)
fn sort_by_bound(xs: &mut [Crossing]) {
    for i in 1..xs.len() {
        let x = xs[i];
        let mut j = i;
        while j > 0 && xs[j - 1].bound > x.bound {
            xs[j] = xs[j - 1];
            j -= 1;
        }
        xs[j] = x;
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

    fn ball(s: f64, r: f64, c: Vec3) -> MetaBall {
        MetaBall {
            strength: s,
            radius: r,
            center: c,
        }
    }

    /// One ball of strength 1, radius 2, threshold 0.25: the surface is at
    /// (1 - d^2/4)^2 = 1/4, i.e. d^2 = 2, d = sqrt(2).
    fn single() -> Blob {
        Blob::new(0.25, &[ball(1.0, 2.0, Vec3::ZERO)]).unwrap()
    }

    fn hit(b: &Blob, p: Vec3, d: Vec3) -> Option<f64> {
        b.intersect(&Ray::new(p, d.normalized(), 0.0), EPSILON, 100.0)
    }

    #[test]
    fn single_ball_is_a_sphere() {
        let b = single();
        let x = vec3(1.0, 0.0, 0.0);
        assert!(close(
            hit(&b, vec3(-5.0, 0.0, 0.0), x).unwrap(),
            5.0 - 2f64.sqrt()
        ));
        // From the centre (inside) the surface is sqrt(2) away.
        assert!(close(hit(&b, Vec3::ZERO, x).unwrap(), 2f64.sqrt()));
        // Passing at 1.5 from the centre: inside the influence, outside the surface.
        assert_eq!(hit(&b, vec3(-5.0, 1.5, 0.0), x), None);
        // Beyond the influence entirely.
        assert_eq!(hit(&b, vec3(-5.0, 3.0, 0.0), x), None);
        // Near-tangent just inside the surface (y = 1.41 < sqrt 2): two close
        // roots near x = -sqrt(2 - 1.41^2).
        let d = hit(&b, vec3(-5.0, 1.41, 0.0), x).unwrap();
        assert!(close(d, 5.0 - (2.0f64 - 1.41 * 1.41).sqrt()), "{d}");
    }

    #[test]
    fn two_balls_merge() {
        // Two balls at x = +-1, strength 1, radius 2, threshold 0.5. At the
        // origin each contributes (1 - 1/4)^2 = 0.5625, so the origin is
        // inside the union: a ray along y from far away hits before y = 0.
        // On the y axis, d^2 = 1 + y^2 for both: 2 (1 - (1+y^2)/4)^2 = 0.5
        // gives (1+y^2)/4 = 1/2, y = 1.
        let b = Blob::new(
            0.5,
            &[
                ball(1.0, 2.0, vec3(-1.0, 0.0, 0.0)),
                ball(1.0, 2.0, vec3(1.0, 0.0, 0.0)),
            ],
        )
        .unwrap();
        let d = hit(&b, vec3(0.0, -5.0, 0.0), vec3(0.0, 1.0, 0.0)).unwrap();
        assert!(close(d, 4.0), "{d}");
        // By symmetry the normal at (0, -1, 0) points along -y.
        assert!(vclose(
            b.normal(vec3(0.0, -1.0, 0.0)).shading,
            vec3(0.0, -1.0, 0.0)
        ));
        let bb = b.bounds();
        assert_eq!(bb, Bounds::new(vec3(-3.0, -2.0, -2.0), vec3(3.0, 2.0, 2.0)));
    }

    #[test]
    fn normal_enter_uv() {
        let b = single();
        let s2 = 2f64.sqrt();
        assert!(vclose(
            b.normal(vec3(s2, 0.0, 0.0)).shading,
            vec3(1.0, 0.0, 0.0)
        ));
        assert!(vclose(
            b.normal(vec3(0.0, 0.0, -s2)).geometric,
            vec3(0.0, 0.0, -1.0)
        ));
        let r = Ray::new(vec3(-5.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert!(b.enter(&r, EPSILON, 5.0 - s2));
        assert!(!b.enter(&r, EPSILON, 5.0 + s2));
        assert_eq!(b.uv(Vec3::ZERO, Vec3::ZERO), UvInfo::default());
    }

    #[test]
    fn degenerate() {
        assert_eq!(
            Blob::new(0.5, &[]),
            Err(BuildError::Degenerate("blob field not correct.".into()))
        );
        assert_eq!(
            Blob::new(
                0.5,
                &[ball(1.0, 1.0, Vec3::ZERO), ball(0.0, 1.0, Vec3::ZERO)]
            ),
            Err(BuildError::Degenerate(
                "Degenerate metaball in blob (sr).".into()
            ))
        );
    }

    #[test]
    fn is_thread_safe() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<Blob>();
        let b = single();
        std::thread::scope(|s| {
            for _ in 0..2 {
                s.spawn(|| {
                    let d = hit(&b, vec3(-5.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0)).unwrap();
                    assert!(close(d, 5.0 - 2f64.sqrt()));
                });
            }
        });
    }
}
