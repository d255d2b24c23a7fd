//! Micro-benchmarks of the intersection kernels: ray-sphere, ray-triangle,
//! ray-box, and nearest-hit queries through a bounding volume hierarchy,
//! all over fixed random sets (drand48 with fixed seeds), so that runs on
//! the same machine are comparable and regressions show.

use std::hint::black_box;
use std::time::Instant;

use rayshade::geom::{Aabox, Prim, Sphere, Triangle};
use rayshade::math::{Bounds, EPSILON, FAR_AWAY, Ray, Vec3, vec3};
use rayshade::object::bvh::Bvh;
use rayshade::object::{
    Aggregate, HitList, ObjKind, Object, TraceStats, intersect, occluded, occluded_any_order,
};
use rayshade::random::Drand48;

/// Size of the primitive and ray sets of the primitive kernels: small
/// enough to stay in cache, so the kernel itself is timed.
const SET: usize = 1024;
/// Spheres in the hierarchy benchmarks (like the `spheres10k` scene).
const BVH_PRIMS: usize = 10_000;
/// Distinct rays of the hierarchy benchmarks.
const BVH_RAYS: usize = 4096;

pub struct MicroResult {
    pub name: &'static str,
    pub ops: u64,
    pub seconds: f64,
    /// Share of operations that found a hit (a sanity check of the set).
    pub hit_share: f64,
}

impl MicroResult {
    pub fn ns_per_op(&self) -> f64 {
        self.seconds * 1e9 / self.ops.max(1) as f64
    }
}

struct Rng(Drand48);

impl Rng {
    fn new(seed: u32) -> Rng {
        Rng(Drand48::new(seed))
    }
    /// Uniform in [-1, 1).
    fn signed(&mut self) -> f64 {
        2.0 * self.0.next_f64() - 1.0
    }
    fn in_cube(&mut self) -> Vec3 {
        vec3(self.signed(), self.signed(), self.signed())
    }
}

/// Rays from a sphere of radius 4 around the unit cube toward random points
/// in it, unit directions.
fn rays(n: usize, seed: u32) -> Vec<Ray> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let from = loop {
                let p = rng.in_cube();
                let l = p.length();
                if l > 0.1 && l <= 1.0 {
                    break p * (4.0 / l);
                }
            };
            let to = rng.in_cube();
            Ray::new(from, (to - from).normalized(), 0.0)
        })
        .collect()
}

fn spheres(n: usize, rmin: f64, rmax: f64, seed: u32) -> Vec<Sphere> {
    let mut rng = Rng::new(seed);
    (0..n)
        .filter_map(|_| {
            let c = rng.in_cube();
            let r = rmin + (rmax - rmin) * 0.5 * (rng.signed() + 1.0);
            Sphere::new(r, c).ok()
        })
        .collect()
}

/// Times `passes` sweeps of every ray against every primitive.
fn sweep<P>(
    name: &'static str,
    prims: &[P],
    rays: &[Ray],
    passes: u64,
    test: impl Fn(&P, &Ray) -> bool,
) -> MicroResult {
    let mut hits = 0u64;
    let start = Instant::now();
    for _ in 0..passes {
        let rays = black_box(rays);
        for r in rays {
            for p in prims {
                hits += test(p, r) as u64;
            }
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let ops = passes * (prims.len() * rays.len()) as u64;
    MicroResult {
        name,
        ops,
        seconds,
        hit_share: black_box(hits) as f64 / ops.max(1) as f64,
    }
}

/// Times nearest-hit queries: `count` rays cycling through the set.
fn queries(
    name: &'static str,
    rays: &[Ray],
    count: u64,
    mut query: impl FnMut(&Ray) -> bool,
) -> MicroResult {
    let mut hits = 0u64;
    let start = Instant::now();
    for k in 0..count {
        hits += query(black_box(&rays[k as usize % rays.len()])) as u64;
    }
    MicroResult {
        name,
        ops: count,
        seconds: start.elapsed().as_secs_f64(),
        hit_share: hits as f64 / count.max(1) as f64,
    }
}

/// Runs every kernel; `millions` scales the work (1.0: about a second in
/// all on a recent machine, in release mode).
pub fn run(millions: f64) -> Vec<MicroResult> {
    let mut out = Vec::new();
    let prim_passes = ((4.0 * millions * 1e6) / (SET * SET) as f64)
        .ceil()
        .max(1.0) as u64;
    let ray_set = rays(SET, 1);

    let sph = spheres(SET, 0.05, 0.3, 2);
    out.push(sweep("ray-sphere", &sph, &ray_set, prim_passes, |s, r| {
        s.intersect(r, EPSILON, FAR_AWAY).is_some()
    }));

    let mut rng = Rng::new(3);
    let tris: Vec<Triangle> = (0..SET)
        .filter_map(|_| {
            let c = rng.in_cube();
            let mut corner = || c + rng.in_cube() * 0.3;
            Triangle::flat(corner(), corner(), corner(), false).ok()
        })
        .collect();
    out.push(sweep(
        "ray-triangle",
        &tris,
        &ray_set,
        prim_passes,
        |t, r| t.intersect(r, EPSILON, FAR_AWAY).is_some(),
    ));

    let mut rng = Rng::new(4);
    let boxes: Vec<Aabox> = (0..SET)
        .filter_map(|_| {
            let c = rng.in_cube();
            let h = vec3(rng.signed(), rng.signed(), rng.signed()) * 0.15;
            let h = vec3(h.x.abs() + 0.05, h.y.abs() + 0.05, h.z.abs() + 0.05);
            Aabox::new(c - h, c + h).ok()
        })
        .collect();
    out.push(sweep("ray-box", &boxes, &ray_set, prim_passes, |b, r| {
        b.intersect(r, EPSILON, FAR_AWAY).is_some()
    }));

    // Hierarchy over small spheres, as dense as the spheres10k scene.
    let many = spheres(BVH_PRIMS, 0.02, 0.05, 5);
    let entries: Vec<(usize, Bounds)> = many.iter().map(|s| s.bounds()).enumerate().collect();
    let build_start = Instant::now();
    let bvh = Bvh::build(&entries);
    let build = build_start.elapsed().as_secs_f64();
    out.push(MicroResult {
        name: "bvh build (10k spheres, per prim)",
        ops: BVH_PRIMS as u64,
        seconds: build,
        hit_share: f64::NAN,
    });
    let bvh_rays = rays(BVH_RAYS, 6);
    let query_count = (millions * 1e6).ceil().max(1.0) as u64;
    let mut stats = TraceStats::default();
    out.push(queries(
        "bvh nearest hit (10k spheres)",
        &bvh_rays,
        query_count,
        |r| {
            let mut maxdist = FAR_AWAY;
            bvh.traverse::<false>(
                r,
                r.inv_dir(),
                EPSILON,
                &mut maxdist,
                &mut stats,
                |i, maxdist, _| match many[i].intersect(r, EPSILON, *maxdist) {
                    Some(t) => {
                        *maxdist = t;
                        true
                    }
                    None => false,
                },
            )
        },
    ));

    // The same query through the object tree, as rendering makes it
    // (hit path, per-object bookkeeping).
    let children: Vec<Object> = many
        .iter()
        .map(|s| Object::new(ObjKind::Prim(Prim::Sphere(s.clone()))))
        .collect();
    let world = Object::new(ObjKind::Aggregate(Aggregate::new(children)));
    let mut stats = TraceStats::default();
    out.push(queries(
        "world intersect (10k spheres)",
        &bvh_rays,
        query_count,
        |r| {
            let mut hits = HitList::new();
            let mut maxdist = FAR_AWAY;
            intersect(&world, r, &mut hits, EPSILON, &mut maxdist, &mut stats)
        },
    ));

    // Shadow rays: from points inside the cloud to a light outside it,
    // stopping at the first hit.
    let light = vec3(10.0, -10.0, 20.0);
    let mut rng = Rng::new(8);
    let shadow: Vec<(Ray, f64)> = (0..BVH_RAYS)
        .map(|_| {
            let from = rng.in_cube();
            let to_light = light - from;
            (
                Ray::new(from, to_light.normalized(), 0.0),
                to_light.length(),
            )
        })
        .collect();
    let shadow_rays: Vec<Ray> = shadow.iter().map(|s| s.0).collect();
    let mut k = 0;
    out.push(queries(
        "world occluded (10k spheres, shadow)",
        &shadow_rays,
        query_count,
        |r| {
            let maxdist = shadow[k % shadow.len()].1;
            k += 1;
            occluded(
                &world,
                r,
                &mut rayshade::object::HitList::new(),
                EPSILON,
                maxdist,
                &mut stats,
            )
        },
    ));
    // The same rays walked in any order, as the renderer walks shadow rays
    // in scenes without transparent shadows or transformations.
    let mut k = 0;
    out.push(queries(
        "world occluded, any order (shadow)",
        &shadow_rays,
        query_count,
        |r| {
            let maxdist = shadow[k % shadow.len()].1;
            k += 1;
            occluded_any_order(
                &world,
                r,
                &mut rayshade::object::HitList::new(),
                EPSILON,
                maxdist,
                &mut stats,
            )
        },
    ));
    out
}

pub fn print(results: &[MicroResult]) {
    println!();
    println!(
        "{:<36} {:>10} {:>10} {:>8}",
        "micro-benchmark", "ops", "ns/op", "hits"
    );
    for r in results {
        let hits = if r.hit_share.is_nan() {
            "-".to_string()
        } else {
            format!("{:.1}%", 100.0 * r.hit_share)
        };
        println!(
            "{:<36} {:>10} {:>10.1} {:>8}",
            r.name,
            format_ops(r.ops),
            r.ns_per_op(),
            hits
        );
    }
}

fn format_ops(n: u64) -> String {
    if n >= 1_000_000 {
        format!("{:.2}M", n as f64 / 1e6)
    } else {
        format!("{:.1}k", n as f64 / 1e3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_are_unit_and_aimed_at_the_cube() {
        for r in rays(64, 9) {
            assert!((r.dir.length() - 1.0).abs() < 1e-12);
            assert!((r.pos.length() - 4.0).abs() < 1e-9);
            // The closest approach to the origin is inside the cube's
            // circumscribed sphere (radius sqrt 3).
            let closest = r.pos - r.dir * r.pos.dot(r.dir);
            assert!(closest.length() <= 3f64.sqrt() + 1e-9);
        }
    }

    #[test]
    fn hierarchy_agrees_with_brute_force() {
        let many = spheres(500, 0.02, 0.1, 5);
        let entries: Vec<(usize, Bounds)> = many.iter().map(|s| s.bounds()).enumerate().collect();
        let bvh = Bvh::build(&entries);
        let mut stats = TraceStats::default();
        for r in rays(200, 7) {
            let brute = many
                .iter()
                .filter_map(|s| s.intersect(&r, EPSILON, FAR_AWAY))
                .fold(FAR_AWAY, f64::min);
            let mut maxdist = FAR_AWAY;
            bvh.traverse::<false>(
                &r,
                r.inv_dir(),
                EPSILON,
                &mut maxdist,
                &mut stats,
                |i, m, _| match many[i].intersect(&r, EPSILON, *m) {
                    Some(t) => {
                        *m = t;
                        true
                    }
                    None => false,
                },
            );
            assert_eq!(maxdist, brute);
        }
    }
}
