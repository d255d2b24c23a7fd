//! Small numeric helpers shared by the primitives, written so that they round
//! exactly as rayshade's own helpers do (its `VecNormalize` treats lengths
//! below EPSILON as zero, its slab test breaks ties in a particular way...).

use super::Normal;
use crate::math::{Bounds, EPSILON, Ray, Vec3};

/// Rayshade's `equal()`: closer than EPSILON.
#[inline]
pub(crate) fn equal(a: f64, b: f64) -> bool {
    (a - b).abs() < EPSILON
}

/// Rayshade's `OutOfBounds` (points on the faces are inside).
#[inline]
pub(crate) fn out_of_bounds(p: Vec3, b: &Bounds) -> bool {
    p.x < b.min.x
        || p.x > b.max.x
        || p.y < b.min.y
        || p.y > b.max.y
        || p.z < b.min.z
        || p.z > b.max.z
}

/// One axis of rayshade's slab test; false when the ray misses.
#[inline(always)]
fn slab(dir: f64, pos: f64, lo: f64, hi: f64, tmin: &mut f64, tmax: &mut f64) -> bool {
    let (first, second) = if dir < 0.0 {
        (lo, hi)
    } else if dir > 0.0 {
        (hi, lo)
    } else {
        return pos >= lo && pos <= hi;
    };
    let t = (first - pos) / dir;
    if t < *tmin {
        return false;
    }
    if t <= *tmax {
        *tmax = t;
    }
    let t = (second - pos) / dir;
    if t >= *tmin {
        if t > *tmax {
            return false;
        }
        *tmin = t;
    }
    true
}

/// Rayshade's `BoundsIntersect`: distance to the nearest face of `b` farther
/// than `mindist`, or the exit distance when no entry face lies beyond
/// `mindist` (origin inside), provided it is below `maxdist`.
#[inline]
pub(crate) fn bounds_intersect(ray: &Ray, b: &Bounds, mindist: f64, maxdist: f64) -> Option<f64> {
    let mut tmin = mindist;
    let mut tmax = maxdist;
    if !slab(ray.dir.x, ray.pos.x, b.min.x, b.max.x, &mut tmin, &mut tmax)
        || !slab(ray.dir.y, ray.pos.y, b.min.y, b.max.y, &mut tmin, &mut tmax)
        || !slab(ray.dir.z, ray.pos.z, b.min.z, b.max.z, &mut tmin, &mut tmax)
    {
        return None;
    }
    // tmin unchanged means no entry face beyond mindist: report the exit.
    let t = if tmin == mindist { tmax } else { tmin };
    (t < maxdist).then_some(t)
}

/// Rayshade's fallback for primitives with no enter method: the ray enters
/// when it meets the geometric normal head-on at the hit point.
#[inline]
pub(crate) fn enter_by_normal(ray: &Ray, hitdist: f64, normal: impl Fn(Vec3) -> Normal) -> bool {
    ray.dir.dot(normal(ray.at(hitdist)).geometric) < 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    #[test]
    fn slab_test_reports_exit_from_inside() {
        let b = Bounds::new(vec3(-1.0, -1.0, -1.0), vec3(1.0, 1.0, 1.0));
        let r = Ray::new(vec3(-3.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(bounds_intersect(&r, &b, EPSILON, 100.0), Some(2.0));
        let inside = Ray::new(vec3(0.5, 0.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(bounds_intersect(&inside, &b, EPSILON, 100.0), Some(0.5));
        assert_eq!(bounds_intersect(&inside, &b, EPSILON, 0.4), None);
        let miss = Ray::new(vec3(-3.0, 2.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(bounds_intersect(&miss, &b, EPSILON, 100.0), None);
    }
}
