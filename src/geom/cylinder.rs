//! Open cylinder (no caps): radius, base point and apex point.
//!
//! Intersected in a canonical space where it is the unit-radius cylinder
//! from z = 0 to z = 1.

use super::canon::Canon;
use super::util::enter_by_normal;
use super::{BuildError, BuildOptions, Normal, Prim, Syntax, UvInfo, vector_at};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3, vec3};
use crate::model::syntax::Param;
use std::f64::consts::TAU;

#[derive(Clone, Debug, PartialEq)]
pub struct Cylinder {
    canon: Canon,
    /// Worked out once: the hierarchy's cull test asks for it per ray.
    bounds: Bounds,
}

/// `cylinder [SURFACE] RADIUS BASE APEX`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "cylinder",
    params: &[
        Param::Number("the radius"),
        Param::Vector("the base"),
        Param::Vector("the apex"),
    ],
    build: |a, opts| of_numbers(&a.numbers::<7>(), opts),
    from_numbers: Some(of_numbers),
};

/// `cylinder r x y z x y z`.
fn of_numbers(v: &[f64], _: BuildOptions) -> Result<Prim, BuildError> {
    Cylinder::new(v[0], vector_at(v, 1), vector_at(v, 4)).map(|c| Prim::Cylinder(Box::new(c)))
}

impl Cylinder {
    pub fn new(radius: f64, base: Vec3, apex: Vec3) -> Result<Cylinder, BuildError> {
        if radius <= 0.0 {
            return Err(BuildError::Degenerate("Invalid cylinder radius.".into()));
        }
        let mut axis = apex - base;
        let len = axis.normalize();
        if len < EPSILON {
            return Err(BuildError::Degenerate("Degenerate cylinder.".into()));
        }
        let canon = Canon::new(base, axis, radius, len)?;
        let bounds = canon.bounds_out(Bounds::new(vec3(-1.0, -1.0, 0.0), vec3(1.0, 1.0, 1.0)));
        Ok(Cylinder { canon, bounds })
    }

    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        let (p, raw) = self.canon.ray_in_unscaled(ray);
        if surely_misses(p, raw, mindist) {
            return None;
        }
        let mut d = raw;
        let f = d.normalize();
        hit_canonical(p, d, f, mindist, maxdist)
    }

    /// The radial direction in canonical space, taken back out.
    pub fn normal(&self, pos: Vec3) -> Normal {
        let mut n = self.canon.point_in(pos);
        n.z = 0.0;
        Normal::flat(self.canon.normal_out(n))
    }

    /// u = angle around the axis / 2pi, v = height along the axis in [0, 1].
    pub fn uv(&self, pos: Vec3, _norm: Vec3) -> UvInfo {
        let p = self.canon.point_in(pos);
        let mut u = if p.x > 1.0 {
            0.0
        } else if p.x < -1.0 {
            0.5
        } else {
            p.x.acos() / TAU
        };
        if p.y < 0.0 {
            u = 1.0 - u;
        }
        UvInfo {
            uv: Vec2 { u, v: p.z },
            dpdu: (self.canon.vector_out(vec3(-p.y, p.x, 0.0))).normalized(),
            dpdv: (self.canon.vector_out(vec3(0.0, 0.0, 1.0))).normalized(),
        }
    }

    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    pub fn enter(&self, ray: &Ray, _mindist: f64, hitdist: f64) -> bool {
        enter_by_normal(ray, hitdist, |p| self.normal(p))
    }
}

/// Rayshade's test in canonical space: `p` and the unit `d` the ray
/// there, `f` the factor distances grew by taking it there.
#[inline(always)]
fn hit_canonical(p: Vec3, d: Vec3, f: f64, mindist: f64, maxdist: f64) -> Option<f64> {
    let nmin = mindist * f;
    let a = d.x * d.x + d.y * d.y;
    if a < EPSILON * EPSILON {
        // Ray parallel to the axis.
        return None;
    }
    let b = d.x * p.x + d.y * p.y;
    let c = p.x * p.x + p.y * p.y - 1.0;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let disc = disc.sqrt();
    let t1 = (-b + disc) / a;
    let t2 = (-b - disc) / a;
    if t1 < nmin && t2 < nmin {
        return None;
    }
    let z1 = p.z + t1 * d.z;
    let z2 = p.z + t2 * d.z;
    // Written as rayshade tests it: a NaN height is not rejected.
    #[allow(clippy::manual_range_contains)]
    let ok1 = !(t1 < nmin || z1 < 0.0 || z1 > 1.0);
    #[allow(clippy::manual_range_contains)]
    let ok2 = !(t2 < nmin || z2 < 0.0 || z2 > 1.0);
    let t = match (ok1, ok2) {
        (false, false) => return None,
        (false, true) => t2 / f,
        (true, false) => t1 / f,
        (true, true) => t1.min(t2) / f,
    };
    (t < maxdist).then_some(t)
}

/// Relative margin of `surely_misses`, thousands of times the rounding
/// error it has to cover (a few dozen units in the last place).
const MISS_MARGIN: f64 = 1e-12;

/// Whether `hit_canonical` on this ray, its direction `raw` once
/// normalized, certainly misses: decided from `raw` itself, without the
/// square root and divisions that normalizing takes, which most rays the
/// cylinder's box lets through would pay only to miss. Two kinds of ray
/// are let go: those whose discriminant is certainly negative, and those
/// that start outside the infinite cylinder and move away from its axis
/// (both roots behind them), as most shadow rays leaving a neighbour do.
///
/// Normalizing scales the discriminant b^2 - ac by 1/|raw|^2, exactly; in
/// floating point every one of its terms is off by a few units in the
/// last place: |b - B/|raw|| <= 12u (|dx px| + |dy py|)/|raw| with B and
/// the sum computed here (the normalized components are each within 4u,
/// the sums within 2u), and a within 15u of A/|raw|^2; c is the same
/// value in both. So b^2 < ac, which makes the computed discriminant
/// negative, holds whenever (|B| + MISS_MARGIN (|dx px| + |dy py|))^2
/// (1 + MISS_MARGIN) < A c.
///
/// A ray moving away: B > MISS_MARGIN (|dx px| + |dy py|) makes the
/// computed b positive, by the bound above, and c > 0 makes the computed
/// ac non-negative, so the computed discriminant is at most the computed
/// b^2, and its square root at most b (the square root of a square
/// rounded to nearest is the number itself, in binary floating point
/// without underflow, which B > 1e-30 keeps far off). Then -b + sqrt(disc)
/// is at most 0, so are both roots, and with mindist > 0 (1e-100 or more,
/// so that mindist times the scale factor cannot underflow to 0) both are
/// below the nearest distance allowed: no hit.
///
/// The ranges checked first keep every value of both computations far
/// from overflow, and far enough above underflow that what it loses is
/// below the margin too; outside them the full test decides.
#[inline(always)]
fn surely_misses(p: Vec3, raw: Vec3, mindist: f64) -> bool {
    let a = raw.x * raw.x + raw.y * raw.y;
    let len2 = a + raw.z * raw.z;
    let c = p.x * p.x + p.y * p.y - 1.0;
    let (bx, by) = (raw.x * p.x, raw.y * p.y);
    let spread = bx.abs() + by.abs();
    let b = bx + by;
    let q = b.abs() + MISS_MARGIN * spread;
    if !((1e-8..=1e100).contains(&len2)
        && (1e-100..=1e200).contains(&c)
        && a >= 1e-100
        && spread >= 1e-100)
    {
        return false;
    }
    if q * q * (1.0 + MISS_MARGIN) < a * c {
        return true;
    }
    b > MISS_MARGIN * spread && b > 1e-30 && mindist >= 1e-100
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::FAR_AWAY;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }
    fn vclose(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-9
    }

    /// Radius 2, from (0,0,1) to (0,0,5).
    fn cyl() -> Cylinder {
        Cylinder::new(2.0, vec3(0.0, 0.0, 1.0), vec3(0.0, 0.0, 5.0)).unwrap()
    }

    #[test]
    fn hit_miss_inside_grazing() {
        let c = cyl();
        let r = Ray::new(vec3(-10.0, 0.0, 3.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert!(close(c.intersect(&r, EPSILON, 100.0).unwrap(), 8.0));
        // Above the top: no caps, and the side is out of range.
        let above = Ray::new(vec3(-10.0, 0.0, 6.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(c.intersect(&above, EPSILON, 100.0), None);
        // From the axis the far wall is at the radius.
        let inside = Ray::new(vec3(0.0, 0.0, 3.0), vec3(0.0, 1.0, 0.0), 0.0);
        assert!(close(c.intersect(&inside, EPSILON, 100.0).unwrap(), 2.0));
        // Along the axis: parallel, no hit.
        let axial = Ray::new(vec3(0.0, 0.0, -3.0), vec3(0.0, 0.0, 1.0), 0.0);
        assert_eq!(c.intersect(&axial, EPSILON, 100.0), None);
        // Tangent at x = 2: double root at distance 10.
        let graze = Ray::new(vec3(2.0, -10.0, 3.0), vec3(0.0, 1.0, 0.0), 0.0);
        assert!(close(c.intersect(&graze, EPSILON, 100.0).unwrap(), 10.0));
        // Through the open end, hitting the inside of the wall.
        let d = vec3(1.0, 0.0, -1.0).normalized();
        let slant = Ray::new(vec3(0.0, 0.0, 6.5), d, 0.0);
        // Wall x = 2 reached at z = 4.5, distance 2*sqrt(2).
        assert!(close(
            c.intersect(&slant, EPSILON, 100.0).unwrap(),
            2.0 * 2f64.sqrt()
        ));
    }

    #[test]
    fn normal_uv_bounds_enter() {
        let c = cyl();
        assert!(vclose(
            c.normal(vec3(0.0, 2.0, 4.0)).shading,
            vec3(0.0, 1.0, 0.0)
        ));
        assert!(vclose(
            c.normal(vec3(-2.0, 0.0, 2.0)).geometric,
            vec3(-1.0, 0.0, 0.0)
        ));
        let b = c.bounds();
        assert!(vclose(b.min, vec3(-2.0, -2.0, 1.0)) && vclose(b.max, vec3(2.0, 2.0, 5.0)));
        // Canonical frame for up = +z: axis (1,0,0) and zero rotation, so
        // canonical x is world x. (2,0,3): u = acos(1)/2pi = 0, v = (3-1)/4.
        let uv = c.uv(vec3(2.0, 0.0, 3.0), Vec3::ZERO);
        assert!(close(uv.uv.u, 0.0) && close(uv.uv.v, 0.5));
        assert!(vclose(uv.dpdu, vec3(0.0, 1.0, 0.0)) && vclose(uv.dpdv, vec3(0.0, 0.0, 1.0)));
        // (0,-2,5): acos(0)/2pi = 1/4, mirrored to 3/4; top rim v = 1.
        let uv = c.uv(vec3(0.0, -2.0, 5.0), Vec3::ZERO);
        assert!(close(uv.uv.u, 0.75) && close(uv.uv.v, 1.0));
        let r = Ray::new(vec3(-10.0, 0.0, 3.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert!(c.enter(&r, EPSILON, 8.0));
        assert!(!c.enter(&r, EPSILON, 12.0));
    }

    /// A ray `surely_misses` lets go is one the full test misses, on
    /// random rays and on rays passing the unit circle within a few units
    /// in the last place (where a margin too small shows), of directions
    /// and distances of many magnitudes; and it lets go of nearly all the
    /// random rays that miss, but for the shortest directions.
    #[test]
    fn sure_misses_are_misses() {
        let mut rng = crate::random::Drand48::new(19);
        let mut r = move || rng.next_f64() * 2.0 - 1.0;
        let (mut misses, mut sure) = (0, 0);
        for i in 0..400_000 {
            let scale = 10f64.powi(i % 13 - 6);
            let raw = vec3(r(), r(), r()) * scale;
            let across = vec3(-raw.y, raw.x, 0.0).normalized();
            let p = if i % 2 == 0 {
                vec3(r(), r(), r()) * 3.0
            } else {
                // Off the axis by 1 + e, e down to a few ulps either way.
                let e = r() * 10f64.powi(-(i / 2 % 16));
                across * (1.0 + e) + raw * r()
            };
            let mut d = raw;
            let f = d.normalize();
            let full = hit_canonical(p, d, f, EPSILON, FAR_AWAY);
            let c = p.x * p.x + p.y * p.y - 1.0;
            let (a, b) = (d.x * d.x + d.y * d.y, d.x * p.x + d.y * p.y);
            let counted = i % 2 == 0 && scale >= 1e-3;
            if counted && b * b - a * c < 0.0 {
                misses += 1;
            }
            // No nearest distance: only the discriminant's part decides.
            if surely_misses(p, raw, 0.0) {
                sure += usize::from(counted);
                assert!(
                    b * b - a * c < 0.0 && full.is_none(),
                    "{p:?} {raw:?}: {full:?}"
                );
            }
        }
        assert!(sure * 100 > misses * 99, "{sure} of {misses}");
    }

    /// A ray `surely_misses` lets go as moving away is one the full test
    /// misses: rays from points just outside the unit circle (down to a
    /// few ulps off it) or farther, and a few inside, whose directions
    /// point outward by amounts down to rounding level, of many
    /// magnitudes, with nearest distances from 0 to 1e-3. And it lets go
    /// of nearly all that clearly move away from outside.
    #[test]
    fn rays_moving_away_are_misses() {
        let mut rng = crate::random::Drand48::new(23);
        let mut r = move || rng.next_f64() * 2.0 - 1.0;
        let mindists = [EPSILON, 4.0 * EPSILON, 1e-3, 1e-100, 1e-300, 0.0];
        let (mut clear, mut clear_let_go) = (0, 0);
        for i in 0..400_000 {
            let angle = r() * std::f64::consts::PI;
            let radial = vec3(angle.cos(), angle.sin(), 0.0);
            let off = match i % 4 {
                0 => r() * 10f64.powi(-(i / 4 % 17)),
                1 => r().abs() * 3.0,
                _ => r().abs() * 10f64.powi(-(i / 4 % 17)),
            };
            let p = radial * (1.0 + off) + vec3(0.0, 0.0, r() * 2.0);
            let tangent = vec3(-radial.y, radial.x, 0.0);
            let out = r() * 10f64.powi(-(i / 3 % 15));
            let scale = 10f64.powi(i % 13 - 6);
            let raw = (radial * out + tangent * r() + vec3(0.0, 0.0, r())) * scale;
            let mindist = mindists[i as usize % mindists.len()];
            let mut d = raw;
            let f = d.normalize();
            let full = hit_canonical(p, d, f, mindist, FAR_AWAY);
            let let_go = surely_misses(p, raw, mindist);
            if let_go {
                assert!(full.is_none(), "{p:?} {raw:?} {mindist}: {full:?}");
            }
            let c = p.x * p.x + p.y * p.y - 1.0;
            let b = d.x * p.x + d.y * p.y;
            if c > 1e-6 && b > 1e-6 && mindist >= EPSILON && scale >= 1e-3 {
                clear += 1;
                clear_let_go += usize::from(let_go);
            }
        }
        assert!(
            clear > 10_000 && clear_let_go * 100 > clear * 99,
            "{clear_let_go} of {clear}"
        );
    }

    /// The fact the moving-away case rests on: the square root of a
    /// square rounded to nearest is the number again, over the magnitudes
    /// that case allows and at the ends of each binade.
    #[test]
    fn square_root_of_a_rounded_square() {
        let mut rng = crate::random::Drand48::new(31);
        for i in 0..1_000_000 {
            let m = 1.0 + rng.next_f64();
            let b = match i % 3 {
                0 => m,
                1 => f64::from_bits(2f64.to_bits() - 1 - (i as u64 / 3 % 1000)),
                _ => f64::from_bits(1f64.to_bits() + (i as u64 / 3 % 1000)),
            } * 2f64.powi(i % 400 - 200);
            assert_eq!((b * b).sqrt(), b, "{b:e}");
        }
    }

    /// With `surely_misses` in front, `intersect` gives bit for bit what
    /// the full test gives on every ray: random rays at random cylinders,
    /// rays from points on and near their surfaces (as shadow rays start)
    /// in all directions, at the nearest distances renders use and others.
    #[test]
    fn intersect_is_the_full_test() {
        let mut rng = crate::random::Drand48::new(29);
        let mut r = move || rng.next_f64() * 2.0 - 1.0;
        let mindists = [EPSILON, 4.0 * EPSILON, 1e-3, 1e-100, 0.0];
        let (mut hits, mut let_go) = (0, 0);
        for _ in 0..4_000 {
            let base = vec3(r(), r(), r()) * 5.0;
            let axis = vec3(r(), r(), r()) * 3.0;
            let radius = 0.01 + r().abs();
            let Ok(cyl) = Cylinder::new(radius, base, base + axis) else {
                continue;
            };
            for j in 0..100 {
                let origin = if j % 2 == 0 {
                    vec3(r(), r(), r()) * 10.0
                } else {
                    // On the surface, within rounding, or just off it.
                    let along = axis * (r() * 0.7 + 0.5);
                    let mut side = axis.cross(vec3(r(), r(), r()));
                    side.normalize();
                    let off = 1.0 + r() * 10f64.powi(-(j / 2 % 16));
                    base + along + side * (radius * off)
                };
                let dir = vec3(r(), r(), r()).normalized();
                let ray = Ray::new(origin, dir, 0.0);
                let mindist = mindists[j as usize % mindists.len()];
                let got = cyl.intersect(&ray, mindist, FAR_AWAY);
                let (p, mut d) = cyl.canon.ray_in_unscaled(&ray);
                let_go += usize::from(surely_misses(p, d, mindist));
                let f = d.normalize();
                let want = hit_canonical(p, d, f, mindist, FAR_AWAY);
                assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{ray:?}");
                hits += usize::from(want.is_some());
            }
        }
        assert!(
            hits > 20_000 && let_go > 100_000,
            "{hits} hits, {let_go} let go"
        );
    }

    #[test]
    fn degenerate() {
        let e = Cylinder::new(0.0, Vec3::ZERO, vec3(0.0, 0.0, 1.0));
        assert_eq!(
            e,
            Err(BuildError::Degenerate("Invalid cylinder radius.".into()))
        );
        let e = Cylinder::new(1.0, Vec3::ZERO, vec3(0.0, 0.0, 1e-6));
        assert_eq!(
            e,
            Err(BuildError::Degenerate("Degenerate cylinder.".into()))
        );
    }
}
