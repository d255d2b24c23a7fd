//! Surface properties at a hit: the point, the normals turned toward the
//! viewer, whether the ray enters the object, and the textured surface
//! (rayshade's ComputeSurfProps and GetShadingSurf).

use std::sync::LazyLock;

use crate::math::{Matrix, Ray, Transform, Vec3};
use crate::model::expr::Instant;
use crate::model::surface::Surface;
use crate::object::{Enter, HitList};
use crate::random::Drand48;
use crate::texture::{self, SampleIndex, ShadePoint};

static FALLBACK: LazyLock<Surface> = LazyLock::new(Surface::fallback);

/// The surface of the innermost object on the hit path that has one
/// (the World itself never has one), else rayshade's default surface.
pub fn shading_surface<'a>(hits: &HitList<'a>) -> &'a Surface {
    for i in 0..hits.len().saturating_sub(1) {
        if let Some(s) = hits.node(i).surf() {
            return s;
        }
    }
    &FALLBACK
}

#[derive(Clone, Copy, Debug)]
pub struct SurfPoint {
    /// Hit point in world space.
    pub pos: Vec3,
    /// Shading normal, world space, facing the incoming ray.
    pub norm: Vec3,
    /// Geometric normal (see `compute_surf_props` for its space).
    pub gnorm: Vec3,
    /// The shading normal is interpolated.
    pub smooth: bool,
    /// The ray enters the object here.
    pub entering: bool,
}

fn normal_through(n: Vec3, m: &Matrix) -> Vec3 {
    // Rayshade's NormalTransform multiplies by the transpose of the matrix it
    // is given, then normalizes.
    m.transpose_vector(n).normalized()
}

/// Computes the hit point and normals. When the hit path has textures,
/// `base` with them applied is put in `textured`, which is otherwise left
/// alone: most paths have none, and the caller then shades with `base`
/// itself rather than a copy (a surface is large to copy). `ray` and
/// `dist` are the world-space ray and distance.
pub fn compute_surf_props(
    hits: &HitList,
    ray: &Ray,
    dist: f64,
    base: &Surface,
    textured: &mut Option<Surface>,
    rng: &mut Drand48,
    sample: SampleIndex,
) -> SurfPoint {
    let prim = hits.prim();
    let mut pos = hits.ray.at(hits.dist);
    let n = prim.normal(pos);
    let (mut norm, mut gnorm, smooth) = (n.shading, n.geometric, n.smooth);
    // The path minus the World node.
    let levels = hits.len().saturating_sub(1);
    let mut texturing = false;
    let mut prim2world: Option<Transform> = None;
    for obj in hits.nodes().take(levels) {
        texturing |= !obj.textures().is_empty();
        if let Some(t) = obj.transform_at(ray) {
            prim2world = Some(match prim2world {
                Some(p) => p.then(&t),
                None => t,
            });
        }
    }

    // Turn the normals toward the incoming ray (in primitive space).
    let mut k = hits.ray.dir.dot(norm);
    if smooth {
        // Where the interpolated and the true normal disagree on the side,
        // follow the true one (Snyder and Barr).
        let kp = hits.ray.dir.dot(gnorm);
        if (k <= 0.0 && kp > 0.0) || (k >= 0.0 && kp < 0.0) {
            k = kp;
        }
    }
    let entering = if k > 0.0 {
        gnorm = -gnorm;
        norm = -norm;
        hits.enter == Enter::Entering
    } else {
        hits.enter != Enter::Exiting
    };

    if !texturing {
        if let Some(p2w) = prim2world {
            norm = normal_through(norm, &p2w.inv);
            gnorm = normal_through(gnorm, &p2w.inv);
            pos = ray.at(dist);
        }
        return SurfPoint {
            pos,
            norm,
            gnorm,
            smooth,
            entering,
        };
    }

    // Walk up from the primitive, carrying point, ray and normal into each
    // object's parent space and applying that object's textures there.
    let mut world2model = prim2world.map_or(Transform::IDENTITY, |p| p.inverted());
    let mut prim2model = Transform::IDENTITY;
    let mut model_ray = hits.ray;
    let mut surf = base.clone();
    for obj in hits.nodes().take(levels) {
        if let Some(t) = &obj.transform_at(ray) {
            norm = normal_through(norm, &t.inv);
            prim2model = prim2model.then(t);
            world2model = world2model.then(t);
            pos = t.fwd.point(pos);
            model_ray = model_ray.spawn(
                t.fwd.point(model_ray.pos),
                t.fwd.vector(model_ray.dir).normalized(),
            );
        }
        if !obj.textures().is_empty() {
            let mut pt = ShadePoint {
                prim: &prim,
                ray: model_ray,
                pos,
                norm,
                gnorm,
                surf,
                prim2model,
                world2model,
                now: Instant::of(ray),
                rng,
            };
            texture::apply_sampled(obj.textures(), &mut pt, sample);
            norm = pt.norm;
            gnorm = pt.gnorm;
            surf = pt.surf;
        }
    }
    // Rayshade transforms the geometric normal by what is left of
    // world-to-model after the walk, which is the identity once every level
    // has been composed: the geometric normal stays as the primitive gave it.
    gnorm = normal_through(gnorm, &world2model.fwd);
    *textured = Some(surf);
    SurfPoint {
        pos,
        norm,
        gnorm,
        smooth,
        entering,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Prim;
    use crate::geom::sphere::Sphere;
    use crate::math::{EPSILON, FAR_AWAY, rgb, vec3};
    use crate::object::{Aggregate, ObjKind, Object, TraceStats, intersect};
    use crate::texture::{Checker, Texture, TextureInstance};
    use std::sync::Arc;

    /// A path without textures leaves `textured` alone, so the hit is
    /// shaded with the base surface itself; one with textures gets its own
    /// textured copy. Both give the same point and shading normal where the
    /// textures do not bend it (a checker).
    #[test]
    fn only_textured_paths_copy_the_surface() {
        let base = Surface {
            diff: rgb(0.1, 0.2, 0.3),
            ..Surface::default()
        };
        let checked = Surface {
            diff: rgb(0.9, 0.8, 0.7),
            ..Surface::default()
        };
        let sphere = |textures: Vec<TextureInstance>| {
            let mut o = Object::new(ObjKind::Prim(Prim::Sphere(
                Sphere::new(1.5, vec3(0.0, 0.0, 0.0)).unwrap(),
            )));
            o.surf = Some(Arc::new(base.clone()));
            o.add_textures(textures);
            Object::new(ObjKind::Aggregate(Aggregate::new(vec![o])))
        };
        let plain = sphere(Vec::new());
        let textured_world = sphere(vec![TextureInstance {
            texture: Texture::Checker(Checker::new(checked.clone())),
            xform: None,
        }]);
        let mut rng = Drand48::new(3);
        let mut stats = TraceStats::default();
        let (mut base_seen, mut checked_seen) = (0, 0);
        for _ in 0..500 {
            let mut r = || rng.next_f64() * 2.0 - 1.0;
            let from = vec3(r() * 4.0, r() * 4.0, 6.0);
            let ray = Ray::new(from, (vec3(r(), r(), r()) - from).normalized(), 0.0);
            let mut points = Vec::new();
            for world in [&plain, &textured_world] {
                let mut hits = HitList::new();
                let mut dist = FAR_AWAY;
                if !intersect(world, &ray, &mut hits, EPSILON, &mut dist, &mut stats) {
                    continue;
                }
                let surf = shading_surface(&hits);
                let mut textured = None;
                let sp = compute_surf_props(
                    &hits,
                    &ray,
                    dist,
                    surf,
                    &mut textured,
                    &mut rng,
                    SampleIndex::NONE,
                );
                if std::ptr::eq(world, &plain) {
                    assert!(textured.is_none());
                } else {
                    let t = textured.expect("the textured path gets a copy");
                    if t.diff == base.diff {
                        base_seen += 1;
                    } else {
                        assert_eq!(t.diff, checked.diff);
                        checked_seen += 1;
                    }
                }
                points.push([sp.pos, sp.norm].map(|v| [v.x, v.y, v.z].map(f64::to_bits)));
            }
            if let [a, b] = &points[..] {
                assert_eq!(a, b, "{ray:?}");
            }
        }
        assert!(
            base_seen > 50 && checked_seen > 50,
            "{base_seen} {checked_seen}"
        );
    }
}
