//! Bounding volume hierarchy over the children of an aggregate.
//!
//! Built top-down with the surface area heuristic over binned centroids;
//! nodes are stored flat, the two children of an interior node side by side,
//! and traversal visits the nearer child first so that `maxdist` shrinks as
//! early as possible. Rayshade's `grid` voxel counts are only a hint to it;
//! any acceleration that returns the same hits is faithful.

use super::TraceStats;
use crate::math::{Bounds, Ray, Vec3};

const BINS: usize = 16;
const MAX_LEAF: usize = 4;
/// Below this depth splits fall back to the median (see `build_node`).
const MEDIAN_DEPTH: usize = 32;
/// Enough for MEDIAN_DEPTH plus log2 of any child count that fits in memory.
const STACK_SIZE: usize = MEDIAN_DEPTH + 66;

#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Bounds,
    /// Interior: index of the first child node (the second follows it).
    /// Leaf: first entry in `items`.
    start: u32,
    /// 0 for an interior node, else the number of items in the leaf.
    count: u32,
    /// Split axis of an interior node, for ordered traversal.
    axis: u8,
}

#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// Child indices, leaves refer to ranges of this.
    items: Vec<u32>,
}

struct BuildItem {
    index: u32,
    bounds: Bounds,
    centroid: Vec3,
}

impl Bvh {
    /// Builds over `(child index, bounds)` pairs.
    pub fn build(entries: &[(usize, Bounds)]) -> Bvh {
        let mut items: Vec<BuildItem> = entries
            .iter()
            .map(|&(i, b)| BuildItem {
                index: i as u32,
                bounds: b,
                centroid: b.centroid(),
            })
            .collect();
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * items.len().max(1)),
            items: Vec::with_capacity(items.len()),
        };
        if items.is_empty() {
            return bvh;
        }
        // The tree is built with the halves of large nodes in parallel, then
        // laid out flat. Partitioning leaves the items in leaf order.
        let tree = build_subtree(&mut items, 0, 0);
        bvh.items.extend(items.iter().map(|it| it.index));
        bvh.nodes.push(Node {
            bounds: Bounds::EMPTY,
            start: 0,
            count: 0,
            axis: 0,
        });
        bvh.flatten(0, tree);
        bvh
    }

    pub fn bounds(&self) -> Bounds {
        self.nodes.first().map_or(Bounds::EMPTY, |n| n.bounds)
    }

    /// Writes `tree` into node `at`, its children (side by side) after it.
    fn flatten(&mut self, at: usize, tree: BuildNode) {
        match tree {
            BuildNode::Leaf {
                bounds,
                start,
                count,
            } => {
                self.nodes[at] = Node {
                    bounds,
                    start: start as u32,
                    count: count as u32,
                    axis: 0,
                };
            }
            BuildNode::Split {
                bounds,
                axis,
                children,
            } => {
                let first = self.nodes.len();
                let blank = Node {
                    bounds: Bounds::EMPTY,
                    start: 0,
                    count: 0,
                    axis: 0,
                };
                self.nodes.push(blank);
                self.nodes.push(blank);
                self.nodes[at] = Node {
                    bounds,
                    start: first as u32,
                    count: 0,
                    axis: axis as u8,
                };
                let [l, r] = *children;
                self.flatten(first, l);
                self.flatten(first + 1, r);
            }
        }
    }
    /// Calls `test(child, maxdist, stats)` for every child whose box the ray
    /// crosses before `*maxdist`, nearest boxes first. Returns whether any
    /// test reported a hit; with `ANY`, stops at the first one (shadow rays
    /// that only ask whether something is in the way).
    pub fn traverse<const ANY: bool>(
        &self,
        ray: &Ray,
        mindist: f64,
        maxdist: &mut f64,
        stats: &mut TraceStats,
        mut test: impl FnMut(usize, &mut f64, &mut TraceStats) -> bool,
    ) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let inv = Vec3 {
            x: 1.0 / ray.dir.x,
            y: 1.0 / ray.dir.y,
            z: 1.0 / ray.dir.z,
        };
        let neg = [inv.x < 0.0, inv.y < 0.0, inv.z < 0.0];
        // Nodes still to visit with the distance at which the ray enters
        // them; left uninitialized, as zeroing would cost more than a short
        // traversal.
        let mut stack = [std::mem::MaybeUninit::<(u32, f64)>::uninit(); STACK_SIZE];
        let mut sp = 0usize;
        let mut hit = false;
        let mut current = 0usize;
        stats.bv_tests += 1;
        if slab(&self.nodes[0].bounds, ray, &inv, mindist, *maxdist).is_none() {
            return false;
        }
        loop {
            let n = &self.nodes[current];
            if n.count > 0 {
                let s = n.start as usize;
                for &item in &self.items[s..s + n.count as usize] {
                    if test(item as usize, maxdist, stats) {
                        if ANY {
                            return true;
                        }
                        hit = true;
                    }
                }
            } else {
                let (mut a, mut b) = (n.start as usize, n.start as usize + 1);
                if neg[n.axis as usize] {
                    std::mem::swap(&mut a, &mut b);
                }
                stats.bv_tests += 2;
                let ta = slab(&self.nodes[a].bounds, ray, &inv, mindist, *maxdist);
                let tb = slab(&self.nodes[b].bounds, ray, &inv, mindist, *maxdist);
                match (ta, tb) {
                    (Some(x), Some(y)) => {
                        let ((near, _), (far, tfar)) = if y < x {
                            ((b, y), (a, x))
                        } else {
                            ((a, x), (b, y))
                        };
                        stack[sp] = std::mem::MaybeUninit::new((far as u32, tfar));
                        sp += 1;
                        current = near;
                        continue;
                    }
                    (Some(_), None) => {
                        current = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        current = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop, skipping nodes that now start beyond the closest hit.
            loop {
                if sp == 0 {
                    return hit;
                }
                sp -= 1;
                // SAFETY: entries below `sp` were written before being pushed.
                let (c, tnear) = unsafe { stack[sp].assume_init() };
                if tnear <= *maxdist {
                    current = c as usize;
                    break;
                }
            }
        }
    }
}

/// A node of the hierarchy while it is built.
enum BuildNode {
    Leaf {
        bounds: Bounds,
        start: usize,
        count: usize,
    },
    Split {
        bounds: Bounds,
        axis: usize,
        children: Box<[BuildNode; 2]>,
    },
}

/// Below this many items a subtree is built on the current thread.
const PARALLEL_ITEMS: usize = 4096;

/// Builds the subtree over `items`, which start at `offset` in the final
/// item order.
fn build_subtree(items: &mut [BuildItem], offset: usize, depth: usize) -> BuildNode {
    let bounds = items
        .iter()
        .fold(Bounds::EMPTY, |b, it| b.union(&it.bounds));
    let leaf = BuildNode::Leaf {
        bounds,
        start: offset,
        count: items.len(),
    };
    if items.len() <= MAX_LEAF {
        return leaf;
    }
    let Some((axis, mid)) = choose_split(items, &bounds, depth) else {
        return leaf;
    };
    let (l, r) = items.split_at_mut(mid);
    let (left, right) = if l.len() + r.len() > PARALLEL_ITEMS {
        rayon::join(
            || build_subtree(l, offset, depth + 1),
            || build_subtree(r, offset + mid, depth + 1),
        )
    } else {
        (
            build_subtree(l, offset, depth + 1),
            build_subtree(r, offset + mid, depth + 1),
        )
    };
    BuildNode::Split {
        bounds,
        axis,
        children: Box::new([left, right]),
    }
}

/// Partitions `items` for a split and returns the axis and the size of the
/// first part, or `None` when a leaf is cheaper.
fn choose_split(items: &mut [BuildItem], bounds: &Bounds, depth: usize) -> Option<(usize, usize)> {
    let cb = items.iter().fold(Bounds::EMPTY, |mut b, it| {
        b.include(it.centroid);
        b
    });
    let ext = cb.max - cb.min;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let median = |items: &mut [BuildItem]| {
        let mid = items.len() / 2;
        if ext[axis] > 0.0 {
            items.select_nth_unstable_by(mid, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
        }
        Some((axis, mid))
    };
    if ext[axis] <= 0.0 || depth >= MEDIAN_DEPTH {
        // All centroids coincide, or SAH has produced a deep lopsided tree:
        // halve the list, which bounds the depth (and so the traversal
        // stack) by MEDIAN_DEPTH + log2(n).
        return median(items);
    }
    // Binned SAH along the widest centroid axis.
    let mut bin_bounds = [Bounds::EMPTY; BINS];
    let mut bin_count = [0usize; BINS];
    let scale = BINS as f64 / ext[axis];
    let bin_of = |c: Vec3| (((c[axis] - cb.min[axis]) * scale) as usize).min(BINS - 1);
    for it in items.iter() {
        let b = bin_of(it.centroid);
        bin_count[b] += 1;
        bin_bounds[b] = bin_bounds[b].union(&it.bounds);
    }
    let mut right_area = [0.0; BINS];
    let mut right_count = [0usize; BINS];
    let mut acc = Bounds::EMPTY;
    let mut n = 0;
    for i in (1..BINS).rev() {
        acc = acc.union(&bin_bounds[i]);
        n += bin_count[i];
        right_area[i] = acc.surface_area();
        right_count[i] = n;
    }
    let mut best = (f64::INFINITY, 0);
    let mut acc = Bounds::EMPTY;
    let mut n = 0;
    for i in 0..BINS - 1 {
        acc = acc.union(&bin_bounds[i]);
        n += bin_count[i];
        let cost = acc.surface_area() * n as f64 + right_area[i + 1] * right_count[i + 1] as f64;
        if n > 0 && right_count[i + 1] > 0 && cost < best.0 {
            best = (cost, i);
        }
    }
    if best.0.is_infinite() {
        return median(items);
    }
    let leaf_cost = bounds.surface_area() * items.len() as f64;
    if items.len() <= 2 * MAX_LEAF && best.0 >= leaf_cost {
        return None;
    }
    let mut left = 0;
    for i in 0..items.len() {
        if bin_of(items[i].centroid) <= best.1 {
            items.swap(i, left);
            left += 1;
        }
    }
    Some((axis, left))
}

/// Entry distance of the ray into the box within [tmin, tmax], if any.
#[inline(always)]
fn slab(b: &Bounds, ray: &Ray, inv: &Vec3, tmin: f64, tmax: f64) -> Option<f64> {
    let tx0 = (b.min.x - ray.pos.x) * inv.x;
    let tx1 = (b.max.x - ray.pos.x) * inv.x;
    let ty0 = (b.min.y - ray.pos.y) * inv.y;
    let ty1 = (b.max.y - ray.pos.y) * inv.y;
    let tz0 = (b.min.z - ray.pos.z) * inv.z;
    let tz1 = (b.max.z - ray.pos.z) * inv.z;
    // `max`/`min` return the other operand when one is NaN (a zero direction
    // component on a slab boundary), which keeps the interval unchanged.
    let t0 = tmin.max(tx0.min(tx1)).max(ty0.min(ty1)).max(tz0.min(tz1));
    let t1 = tmax.min(tx0.max(tx1)).min(ty0.max(ty1)).min(tz0.max(tz1));
    // Boxes are padded by a relative epsilon so that flat boxes (a triangle
    // in a coordinate plane) are not missed through rounding.
    let pad = 1e-9 * (1.0 + t1.abs());
    (t0 <= t1 + pad).then_some(t0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    fn unit_box_at(x: f64) -> Bounds {
        Bounds::new(vec3(x - 0.5, -0.5, -0.5), vec3(x + 0.5, 0.5, 0.5))
    }

    /// Brute force over the same boxes gives the same nearest hit.
    #[test]
    fn finds_nearest_box_like_brute_force() {
        let entries: Vec<(usize, Bounds)> =
            (0..100).map(|i| (i, unit_box_at(i as f64 * 2.0))).collect();
        let bvh = Bvh::build(&entries);
        let ray = Ray::new(vec3(-10.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        let mut maxdist = 1e9;
        let mut stats = TraceStats::default();
        let mut tested = Vec::new();
        let hit = bvh.traverse::<false>(&ray, 0.0, &mut maxdist, &mut stats, |i, maxd, _| {
            tested.push(i);
            let (t, _) = entries[i]
                .1
                .ray_interval(&ray, 0.0, *maxd)
                .unwrap_or((f64::INFINITY, 0.0));
            if t < *maxd {
                *maxd = t;
                true
            } else {
                false
            }
        });
        assert!(hit);
        assert_eq!(maxdist, 9.5);
        // Ordered traversal with early exit tests only a few leaves.
        assert!(tested.len() <= 8, "tested {} children", tested.len());
    }

    #[test]
    fn empty_and_coincident_inputs() {
        let bvh = Bvh::build(&[]);
        let ray = Ray::new(Vec3::ZERO, vec3(1.0, 0.0, 0.0), 0.0);
        let mut m = 1e9;
        assert!(!bvh.traverse::<false>(
            &ray,
            0.0,
            &mut m,
            &mut TraceStats::default(),
            |_, _, _| true
        ));
        let same: Vec<(usize, Bounds)> = (0..50).map(|i| (i, unit_box_at(0.0))).collect();
        let bvh = Bvh::build(&same);
        let mut count = 0;
        let ray = Ray::new(vec3(-5.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        bvh.traverse::<false>(&ray, 0.0, &mut m, &mut TraceStats::default(), |_, _, _| {
            count += 1;
            false
        });
        assert_eq!(count, 50);
    }
}
