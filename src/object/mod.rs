//! The object tree: primitives, aggregates (lists and grids), CSG and
//! instances, each with its own surface, transformation and textures, and
//! ray intersection through the whole tree.
//!
//! Intersection follows rayshade's `intersect()`: a ray is carried into each
//! object's space (its direction renormalized, distances rescaled), and the
//! path of objects from the primitive hit up to the World is recorded in a
//! `HitList` for shading.

pub mod bvh;
pub mod csg;

use std::mem::MaybeUninit;
use std::sync::Arc;

use crate::geom::Prim;
use crate::math::{Bounds, Ray, Transform};
use crate::model::expr::Instant;
use crate::model::surface::Surface;
use crate::model::xform::Xform;
use crate::texture::TextureInstance;
use bvh::Bvh;
use csg::Csg;

/// Deepest object nesting rayshade allows (MAXMODELDEPTH).
pub const MAX_MODEL_DEPTH: usize = 32;

#[derive(Debug)]
pub struct Object {
    pub name: Option<Arc<str>>,
    pub kind: ObjKind,
    pub surf: Option<Arc<Surface>>,
    /// Boxed: most objects have none, and lists of millions of
    /// primitives should not pay for the space.
    pub xform: Option<Box<Xform>>,
    /// Boxed for the same reason as `xform`; `None` when there are none.
    #[allow(clippy::box_collection)] // one pointer, not a Vec's three words
    textures: Option<Box<Vec<TextureInstance>>>,
    /// Bounds in the parent's space (after `xform`); `None` when unbounded
    /// (planes, or anything animated, whose extent changes with time).
    pub bounds: Option<Bounds>,
    /// How deep the tree below this object goes (1 for a primitive), kept
    /// so that checking it as objects are built costs nothing.
    depth: u32,
    /// Test `bounds` before anything else: worth it where the contents
    /// cost more than a box test (transformed objects, CSG, instances and
    /// the costlier primitives), as rayshade's `checkbounds` does.
    check_bounds: bool,
}

#[derive(Debug)]
pub enum ObjKind {
    Prim(Prim),
    /// `list` and `grid`: both get a bounding volume hierarchy.
    Aggregate(Aggregate),
    Csg(Box<Csg>),
    /// An instance of a named object, sharing its geometry.
    Instance(Arc<Object>),
}

#[derive(Debug)]
pub struct Aggregate {
    pub children: Vec<Object>,
    /// Children with bounds, organized for fast traversal.
    bvh: Bvh,
    /// Children without bounds, always tested.
    unbounded: Vec<usize>,
}

impl Aggregate {
    pub fn new(children: Vec<Object>) -> Aggregate {
        let mut bounded = Vec::new();
        let mut unbounded = Vec::new();
        for (i, c) in children.iter().enumerate() {
            match c.bounds {
                Some(b) if b.is_finite() => bounded.push((i, b)),
                _ => unbounded.push(i),
            }
        }
        Aggregate {
            bvh: Bvh::build(&bounded),
            children,
            unbounded,
        }
    }

    /// Bounds of all children, or `None` if any child is unbounded.
    pub fn bounds(&self) -> Option<Bounds> {
        if !self.unbounded.is_empty() {
            return None;
        }
        Some(self.bvh.bounds())
    }

    fn intersect<'a>(
        &'a self,
        ray: &Ray,
        hits: &mut HitList<'a>,
        mindist: f64,
        maxdist: &mut f64,
        stats: &mut TraceStats,
    ) -> bool {
        let mut hit = false;
        for &i in &self.unbounded {
            hit |= intersect(&self.children[i], ray, hits, mindist, maxdist, stats);
        }
        let children = &self.children;
        let inv = ray.inv_dir();
        hit |=
            self.bvh
                .traverse::<false>(ray, inv, mindist, maxdist, stats, |i, maxdist, stats| {
                    let child = &children[i];
                    match plain_prim(child, ray, &inv, mindist, *maxdist, hits, stats) {
                        PlainPrim::Miss => false,
                        PlainPrim::Hit(d) => {
                            *maxdist = d;
                            true
                        }
                        PlainPrim::Other => intersect(child, ray, hits, mindist, maxdist, stats),
                    }
                });
        hit
    }

    fn occluded<'a>(
        &'a self,
        ray: &Ray,
        hits: &mut HitList<'a>,
        mindist: f64,
        maxdist: f64,
        stats: &mut TraceStats,
    ) -> bool {
        for &i in &self.unbounded {
            if occluded(&self.children[i], ray, hits, mindist, maxdist, stats) {
                return true;
            }
        }
        let mut m = maxdist;
        let children = &self.children;
        let inv = ray.inv_dir();
        self.bvh
            .traverse::<true>(ray, inv, mindist, &mut m, stats, |i, maxdist, stats| {
                let child = &children[i];
                match plain_prim(child, ray, &inv, mindist, *maxdist, hits, stats) {
                    PlainPrim::Miss => false,
                    PlainPrim::Hit(_) => true,
                    PlainPrim::Other => occluded(child, ray, hits, mindist, *maxdist, stats),
                }
            })
    }
}

/// An aggregate's child as the fast path for plain primitives in lists,
/// the common case, finds it.
enum PlainPrim {
    /// An untransformed primitive the ray misses.
    Miss,
    /// An untransformed primitive hit at this distance, its path recorded.
    Hit(f64),
    /// Anything else: take the general path.
    Other,
}

/// The fast path: what `intersect` does for an untransformed primitive,
/// with the box test `local_ray` would make (where it pays) using the
/// direction's reciprocal computed once per aggregate.
#[inline(always)]
fn plain_prim<'a>(
    child: &'a Object,
    ray: &Ray,
    inv: &[f64; 3],
    mindist: f64,
    maxdist: f64,
    hits: &mut HitList<'a>,
    stats: &mut TraceStats,
) -> PlainPrim {
    let (None, ObjKind::Prim(p)) = (&child.xform, &child.kind) else {
        return PlainPrim::Other;
    };
    if child.check_bounds
        && let Some(b) = &child.bounds
    {
        stats.bv_tests += 1;
        if b.ray_interval_inv(ray, inv, mindist, maxdist).is_none() {
            return PlainPrim::Miss;
        }
    }
    let Some(d) = prim_hit(p, ray, mindist, maxdist, hits, stats) else {
        return PlainPrim::Miss;
    };
    hits.push(child);
    PlainPrim::Hit(d)
}

/// Tests primitive `p` (in its own space) and, on a hit, starts the hit
/// path there; the caller pushes the objects above it.
#[inline(always)]
fn prim_hit(
    p: &Prim,
    ray: &Ray,
    mindist: f64,
    maxdist: f64,
    hits: &mut HitList<'_>,
    stats: &mut TraceStats,
) -> Option<f64> {
    stats.prim_tests += 1;
    let d = p.intersect(ray, mindist, maxdist)?;
    stats.prim_hits += 1;
    hits.start_at_prim(ray, mindist, d);
    Some(d)
}

/// Whether the ray enters or leaves the solid at the hit, as CSG decided it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Enter {
    /// Not decided: ask the primitive.
    Unknown,
    Exiting,
    Entering,
}

/// The path from the primitive hit (index 0) up to the outermost object
/// tested, plus the primitive-space ray and distance.
#[derive(Clone, Copy)]
pub struct HitList<'a> {
    /// Entries `..len` are initialized. Left uninitialized beyond, since a
    /// hit list is made for every ray and rarely holds more than a few.
    path: [MaybeUninit<&'a Object>; MAX_MODEL_DEPTH + 1],
    len: usize,
    /// The ray in the primitive's space (unit direction).
    pub ray: Ray,
    pub mindist: f64,
    /// Distance to the hit in primitive space.
    pub dist: f64,
    pub enter: Enter,
}

impl<'a> HitList<'a> {
    pub fn new() -> HitList<'a> {
        HitList {
            path: [MaybeUninit::uninit(); MAX_MODEL_DEPTH + 1],
            len: 0,
            ray: Ray::new(Default::default(), Default::default(), 0.0),
            mindist: 0.0,
            dist: 0.0,
            enter: Enter::Unknown,
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    pub fn len(&self) -> usize {
        self.len
    }
    /// Object `i` on the path; 0 is the primitive.
    pub fn node(&self, i: usize) -> &'a Object {
        assert!(i < self.len, "hit path index {i} out of range {}", self.len);
        // SAFETY: entries below `len` were written by `push`.
        unsafe { self.path[i].assume_init() }
    }
    pub fn nodes(&self) -> impl Iterator<Item = &'a Object> + '_ {
        (0..self.len).map(|i| self.node(i))
    }
    /// The outermost object of the path.
    pub fn top(&self) -> &'a Object {
        self.node(self.len - 1)
    }
    pub fn prim(&self) -> &'a Prim {
        match &self.node(0).kind {
            ObjKind::Prim(p) => p,
            _ => unreachable!("hit paths start at a primitive"),
        }
    }
    /// Starts a new path at a primitive hit at `dist` along `ray` (in the
    /// primitive's space); the objects above it are pushed as the
    /// intersection returns up the tree.
    fn start_at_prim(&mut self, ray: &Ray, mindist: f64, dist: f64) {
        self.len = 0;
        self.ray = *ray;
        self.mindist = mindist;
        self.dist = dist;
        self.enter = Enter::Unknown;
    }

    fn push(&mut self, obj: &'a Object) {
        // Nesting depth is checked when the scene is built, so this only
        // guards against a logic error.
        if self.len < self.path.len() {
            self.path[self.len] = MaybeUninit::new(obj);
            self.len += 1;
        }
    }
    /// Whether the ray enters the solid at the hit (CSG's decision, else the
    /// primitive's).
    pub fn entering(&self) -> bool {
        match self.enter {
            Enter::Entering => true,
            Enter::Exiting => false,
            Enter::Unknown => self.prim().enter(&self.ray, self.mindist, self.dist),
        }
    }
}

impl std::fmt::Debug for HitList<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HitList")
            .field("len", &self.len)
            .field("dist", &self.dist)
            .field("enter", &self.enter)
            .finish()
    }
}

impl Default for HitList<'_> {
    fn default() -> Self {
        HitList::new()
    }
}

/// A ray in an object's own space.
struct Local {
    ray: Ray,
    mindist: f64,
    maxdist: f64,
    /// Object-space distance per parent-space distance.
    distfact: f64,
}

/// Counters for the statistics report.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TraceStats {
    pub prim_tests: u64,
    pub prim_hits: u64,
    pub bv_tests: u64,
}

impl TraceStats {
    pub fn add(&mut self, o: &TraceStats) {
        self.prim_tests += o.prim_tests;
        self.prim_hits += o.prim_hits;
        self.bv_tests += o.bv_tests;
    }
}

impl Object {
    pub fn new(kind: ObjKind) -> Object {
        let mut o = Object {
            name: None,
            kind,
            surf: None,
            xform: None,
            textures: None,
            bounds: None,
            depth: 0,
            check_bounds: false,
        };
        o.depth = 1 + match &o.kind {
            ObjKind::Prim(_) => 0,
            ObjKind::Aggregate(a) => a.children.iter().map(|c| c.depth).max().unwrap_or(0),
            ObjKind::Csg(c) => c.a.depth.max(c.b.depth),
            ObjKind::Instance(inner) => inner.depth,
        };
        o.update_bounds();
        o
    }

    /// The bounds of the object's contents in its own space.
    pub fn local_bounds(&self) -> Option<Bounds> {
        match &self.kind {
            ObjKind::Prim(p) => {
                if p.is_unbounded() {
                    None
                } else {
                    Some(p.bounds())
                }
            }
            ObjKind::Aggregate(a) => a.bounds(),
            ObjKind::Csg(c) => c.bounds(),
            ObjKind::Instance(o) => o.bounds,
        }
    }

    /// Recomputes `bounds` from the contents and the transformation.
    pub fn update_bounds(&mut self) {
        let local = self.local_bounds();
        self.bounds = match (&self.xform, local) {
            (_, None) => None,
            (None, Some(b)) => Some(b),
            (Some(x), Some(b)) if !x.is_animated() => {
                Some(b.transformed(&x.at(Instant::default()).fwd))
            }
            _ => None,
        };
        // Skipped for primitives as cheap as the box test itself, and for
        // untransformed aggregates, whose hierarchy starts with that test.
        let worth_it = self.xform.is_some()
            || match &self.kind {
                ObjKind::Prim(p) => p.box_test_first(),
                ObjKind::Aggregate(_) => false,
                ObjKind::Csg(_) | ObjKind::Instance(_) => true,
            };
        self.check_bounds = self.bounds.is_some() && worth_it;
    }

    /// The object's textures, in the order they are applied.
    pub fn textures(&self) -> &[TextureInstance] {
        self.textures.as_deref().map_or(&[], |t| t.as_slice())
    }

    /// Appends textures, applied after those already there.
    pub fn add_textures(&mut self, more: Vec<TextureInstance>) {
        if more.is_empty() {
            return;
        }
        match &mut self.textures {
            Some(t) => t.extend(more),
            None => self.textures = Some(Box::new(more)),
        }
    }

    /// How deep the tree below this object goes (1 for a primitive).
    pub fn depth(&self) -> usize {
        self.depth as usize
    }

    /// The ray and distance range carried into this object's space, or
    /// `None` when the ray misses the object's bounds (tested first where
    /// that pays) or the transformation collapses it.
    #[inline(always)]
    fn local_ray(
        &self,
        ray: &Ray,
        mindist: f64,
        maxdist: f64,
        stats: &mut TraceStats,
    ) -> Option<Local> {
        if self.check_bounds
            && let Some(b) = &self.bounds
        {
            stats.bv_tests += 1;
            b.ray_interval(ray, mindist, maxdist)?;
        }
        let Some(t) = self.transform_at(ray) else {
            return Some(Local {
                ray: *ray,
                mindist,
                maxdist,
                distfact: 1.0,
            });
        };
        // The direction is renormalized, so distances scale by its length.
        let mut r = t.ray_to_object(ray);
        let distfact = r.dir.normalize();
        (distfact != 0.0).then_some(Local {
            ray: r,
            mindist: mindist * distfact,
            maxdist: maxdist * distfact,
            distfact,
        })
    }

    /// The transformation at the ray's instant, if any.
    pub fn transform_at(&self, ray: &Ray) -> Option<Transform> {
        self.xform.as_ref().map(|x| {
            x.at(Instant {
                time: ray.time,
                frame: ray.frame,
            })
        })
    }

    /// Number of primitives below this object (instances count their
    /// object's primitives again, as rayshade reports).
    /// A named object instanced many times is counted once and its count
    /// reused, so a tree of instances of instances (ten copies a level,
    /// twelve levels: 10^12 primitives) is counted in moments.
    pub fn prim_count(&self) -> u64 {
        self.count_prims(&mut std::collections::HashMap::new())
    }

    fn count_prims(&self, named: &mut std::collections::HashMap<*const Object, u64>) -> u64 {
        match &self.kind {
            ObjKind::Prim(_) => 1,
            ObjKind::Aggregate(a) => a
                .children
                .iter()
                .fold(0u64, |n, c| n.saturating_add(c.count_prims(named))),
            ObjKind::Csg(c) => {
                c.a.count_prims(named)
                    .saturating_add(c.b.count_prims(named))
            }
            ObjKind::Instance(o) => {
                let key = Arc::as_ptr(o);
                if let Some(&n) = named.get(&key) {
                    return n;
                }
                let n = o.count_prims(named);
                named.insert(key, n);
                n
            }
        }
    }
}

/// Whether anything of `obj` lies on `ray` strictly between `mindist` and
/// `maxdist` (in the parent's space). Stops at the first hit found, which
/// is all an opaque shadow needs; `hits` then holds the path to it (its
/// distances are not the nearest).
pub fn occluded<'a>(
    obj: &'a Object,
    ray: &Ray,
    hits: &mut HitList<'a>,
    mindist: f64,
    maxdist: f64,
    stats: &mut TraceStats,
) -> bool {
    let Some(Local {
        ray: newray,
        mindist: nmin,
        maxdist: mut nmax,
        ..
    }) = obj.local_ray(ray, mindist, maxdist, stats)
    else {
        return false;
    };
    let hit = match &obj.kind {
        ObjKind::Prim(p) => prim_hit(p, &newray, nmin, nmax, hits, stats).is_some(),
        ObjKind::Aggregate(a) => a.occluded(&newray, hits, nmin, nmax, stats),
        // Whether a CSG solid is there takes its full classification.
        ObjKind::Csg(c) => c.intersect(&newray, hits, nmin, &mut nmax, stats),
        ObjKind::Instance(o) => occluded(o, &newray, hits, nmin, nmax, stats),
    };
    if hit {
        hits.push(obj);
    }
    hit
}

/// Whether any object of the tree has a surface that lets light through
/// (checked before texturing, as rayshade's shadows do). When none does,
/// shadow rays can stop at the first hit.
pub fn any_transparent(obj: &Object) -> bool {
    fn walk(o: &Object, seen: &mut std::collections::HashSet<*const Object>) -> bool {
        if o.surf
            .as_ref()
            .is_some_and(|s| s.transp >= crate::math::EPSILON)
        {
            return true;
        }
        match &o.kind {
            ObjKind::Prim(_) => false,
            ObjKind::Aggregate(a) => a.children.iter().any(|c| walk(c, seen)),
            ObjKind::Csg(c) => walk(&c.a, seen) || walk(&c.b, seen),
            ObjKind::Instance(inner) => seen.insert(Arc::as_ptr(inner)) && walk(inner, seen),
        }
    }
    walk(obj, &mut std::collections::HashSet::new())
}

/// Intersects `ray` (in the parent's space) with `obj`, like rayshade's
/// `intersect()`: on a hit closer than `*maxdist`, fills `hits` with the
/// path, sets `*maxdist` to the distance in the parent's space and returns
/// true.
pub fn intersect<'a>(
    obj: &'a Object,
    ray: &Ray,
    hits: &mut HitList<'a>,
    mindist: f64,
    maxdist: &mut f64,
    stats: &mut TraceStats,
) -> bool {
    let Some(Local {
        ray: newray,
        mindist: nmin,
        maxdist: mut nmax,
        distfact,
    }) = obj.local_ray(ray, mindist, *maxdist, stats)
    else {
        return false;
    };
    let hit = match &obj.kind {
        ObjKind::Prim(p) => match prim_hit(p, &newray, nmin, nmax, hits, stats) {
            Some(d) => {
                nmax = d;
                true
            }
            None => false,
        },
        ObjKind::Aggregate(a) => a.intersect(&newray, hits, nmin, &mut nmax, stats),
        ObjKind::Csg(c) => c.intersect(&newray, hits, nmin, &mut nmax, stats),
        ObjKind::Instance(o) => intersect(o, &newray, hits, nmin, &mut nmax, stats),
    };
    if !hit {
        return false;
    }
    hits.push(obj);
    *maxdist = nmax / distfact;
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::sphere::Sphere;
    use crate::math::{EPSILON, FAR_AWAY, Vec3, vec3};

    /// The hierarchy over an aggregate's children gives the nearest hit a
    /// plain walk over all of them finds, with the path to that child.
    #[test]
    fn aggregate_finds_the_nearest_child() {
        let centres: Vec<Vec3> = (0..200)
            .map(|i| {
                let f = i as f64;
                vec3(
                    (f * 0.37).sin() * 5.0,
                    (f * 0.71).cos() * 5.0,
                    (f * 0.13).sin() * 5.0,
                )
            })
            .collect();
        let make = || {
            centres
                .iter()
                .map(|&c| Object::new(ObjKind::Prim(Prim::Sphere(Sphere::new(0.3, c).unwrap()))))
                .collect::<Vec<_>>()
        };
        let plain = make();
        let world = Object::new(ObjKind::Aggregate(Aggregate::new(make())));
        let mut stats = TraceStats::default();
        for k in 0..300 {
            let f = k as f64;
            let from = vec3(
                20.0 * (f * 0.3).cos(),
                20.0 * (f * 0.3).sin(),
                (f * 0.05).sin() * 4.0,
            );
            let ray = Ray::new(from, (vec3(0.0, 0.0, 0.0) - from).normalized(), 0.0);
            let brute = plain
                .iter()
                .filter_map(|o| match &o.kind {
                    ObjKind::Prim(p) => p.intersect(&ray, EPSILON, FAR_AWAY),
                    _ => None,
                })
                .fold(FAR_AWAY, f64::min);
            let mut hits = HitList::new();
            let mut maxdist = FAR_AWAY;
            let hit = intersect(&world, &ray, &mut hits, EPSILON, &mut maxdist, &mut stats);
            assert_eq!(hit, brute < FAR_AWAY);
            assert_eq!(maxdist, if hit { brute } else { FAR_AWAY });
            if hit {
                let p = ray.at(maxdist);
                let ObjKind::Prim(Prim::Sphere(s)) = &hits.node(0).kind else {
                    panic!("the path starts at the sphere hit")
                };
                assert!((s.bounds().centroid() - p).length() < 0.3 + 1e-9);
            }
        }
    }
}
