//! The shadow cache: for each light and ray depth, the object that last
//! blocked a shadow ray is tried first. Neighbouring points are usually
//! shadowed by the same object, so most shadow rays then cost one test
//! instead of a walk through the hierarchy. Only opaque occluders are
//! cached, so the answer is the same with or without the cache (`-s`) but
//! for rounding: the cached test carries the ray into the occluder's space
//! in one step and stops at it, where a shadow ray walked through
//! transparent objects is cut at each, so a ray that grazes the occluder
//! at either end can come out either way. So that pictures do not depend
//! on how pixels are shared between threads or on an interruption, the
//! renderer empties the cache where the order of work is fixed: at the
//! start of each row of the first pass (a row is done whole or again) and
//! of each pixel of a supersampling pass.

use crate::math::{Ray, Transform};
use crate::object::{HitList, HitNode, TraceStats};

/// An object that blocked light, with the transformation from world space
/// into its space.
#[derive(Clone, Copy, Debug)]
pub struct Occluder<'s> {
    pub obj: HitNode<'s>,
    pub world_to_obj: Option<Transform>,
}

impl<'s> Occluder<'s> {
    /// The occluder at the bottom of a hit path: the primitive, or the
    /// outermost CSG object above it (whose classification decides whether
    /// the primitive's surface is really there). `None` when something on
    /// the path is animated, since its transformation changes per ray.
    pub fn from_hits(hits: &HitList<'s>) -> Option<Occluder<'s>> {
        let levels = hits.len().saturating_sub(1);
        let mut bottom = 0;
        for i in 0..levels {
            let o = hits.node(i);
            if o.xform().is_some_and(|x| x.is_animated()) {
                return None;
            }
            if o.is_csg() {
                bottom = i;
            }
        }
        // World-to-object: the inverses of the levels above `bottom`, from
        // the top down; the occluder's own transformation is applied by
        // `intersect` itself.
        let mut to_obj: Option<Transform> = None;
        for i in (bottom + 1..levels).rev() {
            if let Some(x) = hits.node(i).xform() {
                let inv = x.at(Default::default()).inverted();
                to_obj = Some(match to_obj {
                    Some(t) => t.then(&inv),
                    None => inv,
                });
            }
        }
        Some(Occluder {
            obj: hits.node(bottom),
            world_to_obj: to_obj,
        })
    }

    /// Whether the occluder lies on the world-space `ray` between `mindist`
    /// and `maxdist`.
    pub fn blocks(&self, ray: &Ray, mindist: f64, maxdist: f64, stats: &mut TraceStats) -> bool {
        let (r, f) = match &self.world_to_obj {
            Some(t) => {
                let mut r = t.inverted().ray_to_object(ray);
                let f = r.dir.normalize();
                if f == 0.0 {
                    return false;
                }
                (r, f)
            }
            None => (*ray, 1.0),
        };
        let mut d = maxdist * f;
        self.obj
            .intersect(&r, &mut HitList::new(), mindist * f, &mut d, stats)
    }
}

/// The most slots (lights times depths) a cache is kept for.
const MAX_SLOTS: usize = 4096;

/// One slot per light and ray depth.
#[derive(Debug, Default)]
pub struct ShadowCache<'s> {
    slots: Vec<Option<Occluder<'s>>>,
    depths: usize,
    pub enabled: bool,
}

impl<'s> ShadowCache<'s> {
    pub fn new(lights: usize, maxdepth: i32, enabled: bool) -> ShadowCache<'s> {
        let depths = maxdepth.max(0) as usize + 1;
        // Every worker has a cache: with area lights of thousands of cells
        // it would cost more memory than it saves time, so it is left off.
        let enabled = enabled && lights.saturating_mul(depths) <= MAX_SLOTS;
        ShadowCache {
            slots: vec![None; if enabled { lights * depths } else { 0 }],
            depths,
            enabled,
        }
    }

    fn index(&self, light: usize, depth: i32) -> Option<usize> {
        self.enabled
            .then(|| light * self.depths + (depth.max(0) as usize).min(self.depths - 1))
    }

    fn slot(&mut self, light: usize, depth: i32) -> Option<&mut Option<Occluder<'s>>> {
        let i = self.index(light, depth)?;
        self.slots.get_mut(i)
    }

    /// The slot's occluder, borrowed: an occluder with a transformation is
    /// large, and every shadow ray asks.
    pub fn get(&self, light: usize, depth: i32) -> Option<&Occluder<'s>> {
        let i = self.index(light, depth)?;
        self.slots.get(i)?.as_ref()
    }

    /// Forgets every occluder.
    pub fn clear(&mut self) {
        self.slots.fill(None);
    }

    pub fn set(&mut self, light: usize, depth: i32, occ: Option<Occluder<'s>>) {
        if let Some(s) = self.slot(light, depth) {
            *s = occ;
        }
    }
}
