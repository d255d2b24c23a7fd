//! Bounding volume hierarchy over the children of an aggregate.
//!
//! Built top-down as a binary tree with the surface area heuristic over
//! binned centroids, then collapsed into nodes of four children whose boxes
//! are stored side by side, so that one node visit tests four boxes at once
//! (the compiler turns the lane loops into vector instructions) and a ray
//! walks half as many levels. Traversal visits the nearer children first so
//! that `maxdist` shrinks as early as possible. Rayshade's `grid` voxel
//! counts are only a hint to it; any acceleration that returns the same hits
//! is faithful.

use std::mem::MaybeUninit;

use super::TraceStats;
use crate::math::{Bounds, Ray, Vec3, vec3};

const BINS: usize = 16;
const MAX_LEAF: usize = 4;
/// Children per node of the collapsed tree.
const WIDTH: usize = 4;
/// Below this depth splits fall back to the median (see `choose_split`).
const MEDIAN_DEPTH: usize = 32;
/// Deepest the binary tree gets: MEDIAN_DEPTH plus log2 of any child count
/// that fits in memory. Collapsing never makes it deeper.
const MAX_DEPTH: usize = MEDIAN_DEPTH + 66;
/// A visit pushes at most WIDTH - 1 entries more than it pops.
const STACK_SIZE: usize = (WIDTH - 1) * MAX_DEPTH + 1;

/// Four child boxes, per axis and lane, and what each child is.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node {
    /// The boxes' planes: `slabs[0]` the low ones, `slabs[1]` the high,
    /// each per axis and lane. A ray picks its near and far sides by
    /// their place (see `BoxRay`), without a branch or a choice per node.
    slabs: [[[f64; WIDTH]; 3]; 2],
    /// A leaf lane: first entry in `items`. An interior lane: node index.
    child: [u32; WIDTH],
    /// Items in a leaf lane; 0 for an interior lane.
    count: [u32; WIDTH],
    /// Lanes in use (the rest hold empty boxes, which no ray enters).
    lanes: u32,
}

impl Node {
    const EMPTY: Node = Node {
        slabs: [[[f64::INFINITY; WIDTH]; 3], [[f64::NEG_INFINITY; WIDTH]; 3]],
        child: [0; WIDTH],
        count: [0; WIDTH],
        lanes: 0,
    };

    fn set_lane(&mut self, lane: usize, b: &Bounds, child: u32, count: u32) {
        for a in 0..3 {
            self.slabs[0][a][lane] = b.min[a];
            self.slabs[1][a][lane] = b.max[a];
        }
        self.child[lane] = child;
        self.count[lane] = count;
    }

    /// The node with its interior lanes' node indices `by` higher: a
    /// subtree's node copied to where its list starts at `by`.
    fn moved_by(&self, by: u32) -> Node {
        let mut n = *self;
        for lane in 0..self.lanes as usize {
            if n.count[lane] == 0 {
                n.child[lane] += by;
            }
        }
        n
    }
}

#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// Child indices, leaves refer to ranges of this.
    items: Vec<u32>,
    bounds: Option<Bounds>,
}

/// A ray set up for box tests: near and far planes chosen by the signs of
/// its direction once, rather than per box.
struct BoxRay {
    org: [f64; 3],
    inv: [f64; 3],
    /// Per axis, where in a node its near planes and its far ones are, in
    /// bytes from the node's start: the low planes, or the high ones where
    /// the direction is negative. Worked out once per ray, as picking them
    /// by the direction's sign at each visit took two instructions a plane.
    near: [usize; 3],
    far: [usize; 3],
    /// `org` and `inv` per axis in both halves of a vector, made once per
    /// ray rather than at each node visit (SSE2 has no broadcast load).
    #[cfg(target_arch = "x86_64")]
    wide: [[std::arch::x86_64::__m128d; 2]; 3],
}

impl BoxRay {
    fn new(ray: &Ray, inv: [f64; 3]) -> BoxRay {
        let org = [ray.pos.x, ray.pos.y, ray.pos.z];
        let planes = |side: usize, a: usize| {
            std::mem::offset_of!(Node, slabs)
                + side * std::mem::size_of::<[[f64; WIDTH]; 3]>()
                + a * std::mem::size_of::<[f64; WIDTH]>()
        };
        let neg = inv.map(|i| usize::from(i < 0.0));
        BoxRay {
            org,
            near: std::array::from_fn(|a| planes(neg[a], a)),
            far: std::array::from_fn(|a| planes(1 - neg[a], a)),
            inv,
            // SAFETY: SSE2 is part of x86-64.
            #[cfg(target_arch = "x86_64")]
            wide: std::array::from_fn(|a| unsafe {
                use std::arch::x86_64::_mm_set1_pd;
                [_mm_set1_pd(org[a]), _mm_set1_pd(inv[a])]
            }),
        }
    }

    /// The near and far planes of a node's boxes on axis `a`.
    #[inline(always)]
    fn planes<'n>(&self, n: &'n Node, a: usize) -> (&'n [f64; WIDTH], &'n [f64; WIDTH]) {
        let at = |offset: usize| {
            // SAFETY: `new` made the offset that of one of the node's
            // `[f64; WIDTH]` plane arrays (`Node::slabs`), so the reference
            // is to an aligned, initialized array within `*n`.
            unsafe {
                &*(n as *const Node)
                    .cast::<u8>()
                    .add(offset)
                    .cast::<[f64; WIDTH]>()
            }
        };
        (at(self.near[a]), at(self.far[a]))
    }

    /// Entry distance into each lane's box within [tmin, tmax], or
    /// infinity where the ray misses it.
    #[inline(always)]
    fn enter(&self, n: &Node, tmin: f64, tmax: f64) -> [f64; WIDTH] {
        #[cfg(target_arch = "x86_64")]
        {
            self.enter_sse2(n, tmin, tmax)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.enter_scalar(n, tmin, tmax)
        }
    }

    /// `enter_scalar` two lanes at a time with SSE2, which every x86-64
    /// processor has (the compiler leaves most of the scalar loops
    /// scalar). The instructions are chosen to give the very same results,
    /// NaN included: `max`/`min` return their second operand when either is
    /// NaN, which keeps the interval as the scalar comparisons do.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn enter_sse2(&self, n: &Node, tmin: f64, tmax: f64) -> [f64; WIDTH] {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86-64; the loads and stores stay within
        // the four-element arrays they are made from.
        unsafe {
            let (mut t0a, mut t0b) = (_mm_set1_pd(tmin), _mm_set1_pd(tmin));
            let (mut t1a, mut t1b) = (_mm_set1_pd(tmax), _mm_set1_pd(tmax));
            for a in 0..3 {
                let (near, far) = self.planes(n, a);
                let [o, iv] = self.wide[a];
                let tna = _mm_mul_pd(_mm_sub_pd(_mm_loadu_pd(near.as_ptr()), o), iv);
                let tnb = _mm_mul_pd(_mm_sub_pd(_mm_loadu_pd(near.as_ptr().add(2)), o), iv);
                let tfa = _mm_mul_pd(_mm_sub_pd(_mm_loadu_pd(far.as_ptr()), o), iv);
                let tfb = _mm_mul_pd(_mm_sub_pd(_mm_loadu_pd(far.as_ptr().add(2)), o), iv);
                t0a = _mm_max_pd(tna, t0a);
                t0b = _mm_max_pd(tnb, t0b);
                t1a = _mm_min_pd(tfa, t1a);
                t1b = _mm_min_pd(tfb, t1b);
            }
            let abs = _mm_castsi128_pd(_mm_set1_epi64x(i64::MAX));
            let (one, eps, inf) = (
                _mm_set1_pd(1.0),
                _mm_set1_pd(1e-9),
                _mm_set1_pd(f64::INFINITY),
            );
            let hit = |t0: __m128d, t1: __m128d| {
                let pad = _mm_mul_pd(eps, _mm_add_pd(one, _mm_and_pd(t1, abs)));
                let inside = _mm_cmple_pd(t0, _mm_add_pd(t1, pad));
                _mm_or_pd(_mm_and_pd(inside, t0), _mm_andnot_pd(inside, inf))
            };
            let mut out = [0.0; WIDTH];
            _mm_storeu_pd(out.as_mut_ptr(), hit(t0a, t1a));
            _mm_storeu_pd(out.as_mut_ptr().add(2), hit(t0b, t1b));
            out
        }
    }

    /// The box test written plainly, lane by lane: the definition the
    /// vector version follows, and the one other targets use.
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    #[inline(always)]
    fn enter_scalar(&self, n: &Node, tmin: f64, tmax: f64) -> [f64; WIDTH] {
        let mut t0 = [tmin; WIDTH];
        let mut t1 = [tmax; WIDTH];
        for a in 0..3 {
            let (near, far) = self.planes(n, a);
            for l in 0..WIDTH {
                let tn = (near[l] - self.org[a]) * self.inv[a];
                let tf = (far[l] - self.org[a]) * self.inv[a];
                // Written so that NaN (0 * inf: a ray parallel to and on a
                // slab boundary) leaves the interval unchanged.
                t0[l] = if tn > t0[l] { tn } else { t0[l] };
                t1[l] = if tf < t1[l] { tf } else { t1[l] };
            }
        }
        let mut out = [f64::INFINITY; WIDTH];
        for l in 0..WIDTH {
            // Boxes are padded by a relative epsilon so that flat boxes (a
            // triangle in a coordinate plane) are not missed through
            // rounding.
            let pad = 1e-9 * (1.0 + t1[l].abs());
            if t0[l] <= t1[l] + pad {
                out[l] = t0[l];
            }
        }
        out
    }
}

/// A child waiting to be visited: a node (count 0) or a leaf's items.
#[derive(Clone, Copy)]
struct Pending {
    child: u32,
    count: u32,
    tnear: f64,
}

impl Bvh {
    /// Builds over `(child index, bounds)` pairs.
    pub fn build(entries: &[(usize, Bounds)]) -> Bvh {
        Bvh::build_in_windows(entries, WINDOW_ITEMS)
    }

    /// `build`, the subtrees below a large hierarchy's top nodes made
    /// `window` items at a time (see `Builder::top`).
    fn build_in_windows(entries: &[(usize, Bounds)], window: usize) -> Bvh {
        let handles = (0..entries.len() as u32).collect();
        let mut bvh = Bvh::build_with_window(handles, |h| entries[h as usize].1, window);
        for item in &mut bvh.items {
            *item = entries[*item as usize].0 as u32;
        }
        bvh
    }

    /// Builds over `handles`, whose boxes `bounds_of` gives. The handles
    /// become the leaves' items, in leaf order.
    ///
    /// The build reads every box twice per level of the tree: once to bin
    /// it, once to partition. Worked out again each time from a large
    /// list's primitives, scattered in memory, a million triangles' boxes
    /// made the build three times as long; so the boxes are copied into an
    /// array that is partitioned along with the handles, and every pass
    /// reads them in order. Kept all through the build, that array would
    /// add its 48 bytes an item to the nodes' at the build's peak. So the
    /// top of the tree, the splits of parts of more than `TOP_ITEMS` items
    /// and of the parts the nodes over them open (see `RECORDED_LEVELS`),
    /// is found first with an array of all the boxes, which is then freed
    /// before the nodes are made; each part of at most `TOP_ITEMS` that
    /// the nodes then reach gets an array of its own items' boxes while
    /// its subtree is built. The tree is the same either way, as the boxes
    /// and the order of the work on each part are.
    pub fn build_with<F>(handles: Vec<u32>, bounds_of: F) -> Bvh
    where
        F: Fn(u32) -> Bounds + Sync,
    {
        Bvh::build_with_window(handles, bounds_of, WINDOW_ITEMS)
    }

    fn build_with_window<F>(mut handles: Vec<u32>, bounds_of: F, window: usize) -> Bvh
    where
        F: Fn(u32) -> Bounds + Sync,
    {
        if handles.is_empty() {
            return Bvh::default();
        }
        let n = handles.len();
        let all_axes = n <= ALL_AXES_LIST;
        // At most one node per item (each node but the root has two lanes
        // or more, each leading to an item at least): reserved so that no
        // copy is left behind as it grows. In a large reservation the pages
        // never used are never touched, so they take no memory, and
        // shrinking would copy the nodes (they are over-aligned, which
        // `realloc` cannot keep): for a million items, 33 MB more at the
        // build's peak. A small one is shrunk, as many small aggregates'
        // spare room would add up.
        let mut nodes = Vec::with_capacity(n + 1);
        let bounds = if n > TOP_ITEMS {
            let mut boxes = gather(&handles, &bounds_of);
            let mut b = Builder {
                all_axes,
                window,
                top: TopSplits::new(),
            };
            let whole = extent(&boxes);
            let root = b.part(&mut boxes, &mut handles, 0, 0, 0, whole);
            let top = std::sync::Mutex::new(TopSplits::new());
            b.split_top(&mut boxes, &mut handles, &root, &top);
            drop(boxes);
            b.top = top.into_inner().expect("no thread panicked");
            b.top(&mut handles, &root, &mut nodes, &bounds_of);
            root.bounds
        } else {
            let mut boxes = gather(&handles, &bounds_of);
            let b = Builder {
                all_axes,
                window,
                top: TopSplits::new(),
            };
            let whole = extent(&boxes);
            let root = b.part(&mut boxes, &mut handles, 0, 0, RECORDED_LEVELS + 1, whole);
            let items = Items {
                handles: &mut handles,
                boxes: Some(&mut boxes),
            };
            b.node(items, &root, &mut nodes);
            root.bounds
        };
        if nodes.capacity() * std::mem::size_of::<Node>() < SMALL_RESERVATION {
            nodes.shrink_to_fit();
        }
        Bvh {
            nodes,
            items: handles,
            bounds: Some(bounds),
        }
    }

    pub fn bounds(&self) -> Bounds {
        self.bounds.unwrap_or(Bounds::EMPTY)
    }

    #[cfg(test)]
    pub(crate) fn items_for_tests(&self) -> &[u32] {
        &self.items
    }

    /// The leaves' items, for a caller that renumbers what they refer to.
    pub(crate) fn items_mut(&mut self) -> &mut [u32] {
        &mut self.items
    }

    /// Calls `test(item, maxdist, stats)` for every child whose box the ray
    /// crosses before `*maxdist`, nearest boxes first. Returns whether any
    /// test reported a hit; with `ANY`, stops at the first one (shadow rays
    /// that only ask whether something is in the way). `inv` is
    /// `ray.inv_dir()`, which callers often need for their own tests too.
    // Hinted: left to itself, LLVM kept the walk out of line once packed
    // handles were decoded with a shift (a call per aggregate, 8M more
    // instructions on SPD mount at 256x256); `inline(always)` cost more
    // still.
    #[inline]
    pub fn traverse<const ANY: bool>(
        &self,
        ray: &Ray,
        inv: [f64; 3],
        mindist: f64,
        maxdist: &mut f64,
        stats: &mut TraceStats,
        mut test: impl FnMut(usize, &mut f64, &mut TraceStats) -> bool,
    ) -> bool {
        // A ray with a NaN or infinite part (from a triangle 1e200 across,
        // `fov 1e308`...) meets nothing: every comparison with NaN fails,
        // as in rayshade's tests. It must not come near the boxes, where
        // NaN leaves intervals unchanged and so would "enter" the unused
        // lanes too, whose child is the root: the walk would never end.
        if self.nodes.is_empty() || !ray.is_finite() {
            return false;
        }
        let br = BoxRay::new(ray, inv);
        // The root is tested before anything else is set up: most rays of
        // a scene with sky around it miss every box of the root, and end
        // the walk there (as the loop would, with nothing to push or pop).
        let mut n = &self.nodes[0];
        stats.bv_tests += n.lanes as u64;
        let mut t = br.enter(n, mindist, *maxdist);
        if !t.iter().any(|&tl| tl < f64::INFINITY) {
            return false;
        }
        // Children still to visit, farthest at the bottom; left
        // uninitialized, as zeroing would cost more than a short traversal.
        let mut stack = [MaybeUninit::<Pending>::uninit(); STACK_SIZE];
        let mut sp = 0usize;
        let mut hit = false;
        // Tests the `count` items of a leaf from `first` on, in order, and
        // returns whether any hit; with `ANY`, stops at the first that does.
        let mut leaf = |first: u32, count: u32, maxdist: &mut f64, stats: &mut TraceStats| {
            let mut found = false;
            let s = first as usize;
            for &item in &self.items[s..s + count as usize] {
                if test(item as usize, maxdist, stats) {
                    found = true;
                    if ANY {
                        break;
                    }
                }
            }
            found
        };
        loop {
            // `t` holds the entry distances into the boxes of node `n`, the
            // one just tested. The lanes entered, nearest last, are pushed
            // so that the nearest is popped first. Lanes read back from
            // `order` are taken modulo WIDTH, which leaves them as they are
            // (all are below it) but lets the compiler drop a bounds check
            // at each use.
            let mut order = [0usize; WIDTH];
            let mut k = 0;
            // Unused lanes' empty boxes are missed by every finite ray (see
            // the check at the top), so all four lanes can be tried: a
            // constant count the compiler unrolls.
            for l in 0..WIDTH {
                if t[l] < f64::INFINITY {
                    let mut j = k;
                    while j > 0 && t[order[j - 1] % WIDTH] < t[l] {
                        order[j] = order[j - 1];
                        j -= 1;
                    }
                    order[j] = l;
                    k += 1;
                }
            }
            // The nearest child is taken without a trip through the stack:
            // a node is visited next, a leaf's items are tested now (unless
            // it starts beyond the closest hit, as when popped).
            let nearest = order[k.saturating_sub(1)] % WIDTH;
            for &l in &order[..k.saturating_sub(1)] {
                let l = l % WIDTH;
                stack[sp] = MaybeUninit::new(Pending {
                    child: n.child[l],
                    count: n.count[l],
                    tnear: t[l],
                });
                sp += 1;
            }
            let node = 'next: {
                if k > 0 {
                    let (child, count) = (n.child[nearest], n.count[nearest]);
                    if count == 0 {
                        break 'next child as usize;
                    }
                    if t[nearest] <= *maxdist && leaf(child, count, maxdist, stats) {
                        if ANY {
                            return true;
                        }
                        hit = true;
                    }
                }
                // Then pop, skipping children that now start beyond the
                // closest hit and testing leaves' items, until a node is to
                // be visited.
                loop {
                    if sp == 0 {
                        return hit;
                    }
                    sp -= 1;
                    // SAFETY: entries below `sp` were written before being pushed.
                    let p = unsafe { stack[sp].assume_init() };
                    if p.tnear > *maxdist {
                        continue;
                    }
                    if p.count == 0 {
                        break p.child as usize;
                    }
                    if leaf(p.child, p.count, maxdist, stats) {
                        if ANY {
                            return true;
                        }
                        hit = true;
                    }
                }
            };
            // The next node's test, at the end of the visit so that the
            // root's can come before the set-up above.
            n = &self.nodes[node];
            stats.bv_tests += n.lanes as u64;
            t = br.enter(n, mindist, *maxdist);
        }
    }
}

impl Bvh {
    /// Whether any child whose box the ray crosses reports a hit
    /// (`test(item, stats)`), in no particular order: for shadow rays whose
    /// answer does not depend on which occluder is found first (see
    /// `object::occluded_any_order`). The boxes are those `traverse` tests,
    /// with the same f64 arithmetic, but entered lanes are neither sorted
    /// nor culled against `maxdist` (a superset of what `traverse` visits,
    /// so of the items it could report), leaves' items are tested as soon
    /// as their box is entered, and only nodes wait on the stack.
    // Hinted, as `traverse` is: left to itself, LLVM kept it out of line.
    #[inline]
    pub fn traverse_any_order(
        &self,
        ray: &Ray,
        inv: [f64; 3],
        mindist: f64,
        maxdist: f64,
        stats: &mut TraceStats,
        mut test: impl FnMut(usize, &mut TraceStats) -> bool,
    ) -> bool {
        // As in `traverse`: a ray with a NaN or infinite part meets nothing
        // (and must not reach the unused lanes, whose child is the root).
        if self.nodes.is_empty() || !ray.is_finite() {
            return false;
        }
        let br = BoxRay::new(ray, inv);
        // Nodes still to visit. A visit pops one and pushes at most WIDTH,
        // so at most WIDTH - 1 wait per level of the tree, as in `traverse`.
        let mut stack = [MaybeUninit::<u32>::uninit(); STACK_SIZE];
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            stats.bv_tests += n.lanes as u64;
            let t = br.enter(n, mindist, maxdist);
            #[allow(clippy::needless_range_loop)] // the lane indexes three arrays
            for l in 0..WIDTH {
                if t[l] < f64::INFINITY {
                    let (child, count) = (n.child[l], n.count[l] as usize);
                    if count == 0 {
                        stack[sp] = MaybeUninit::new(child);
                        sp += 1;
                    } else {
                        let s = child as usize;
                        for &item in &self.items[s..s + count] {
                            if test(item as usize, stats) {
                                return true;
                            }
                        }
                    }
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            // SAFETY: entries below `sp` were written before being pushed.
            node = unsafe { stack[sp].assume_init() } as usize;
        }
    }
}

/// Splits are sought along all three axes in hierarchies over at most this
/// many items, along the widest one only beyond: the three-axis search
/// renders 3-8% faster but builds a million-triangle list 25% slower and
/// larger, and such lists are built for few rays.
const ALL_AXES_LIST: usize = 1 << 18;

/// Node lists reserved smaller than this many bytes are shrunk to fit.
const SMALL_RESERVATION: usize = 1 << 20;

/// Parts of more than this many items are split with an array of all the
/// boxes, smaller ones with an array of their own (3 MB at most; see
/// `Bvh::build_with`).
const TOP_ITEMS: usize = 1 << 16;

/// A node opens its part up to three times (to four lanes), so the nodes
/// over parts of more than `TOP_ITEMS` items, made without the boxes, may
/// ask for the halves of parts up to two levels below such a part: those
/// are found with the top splits and recorded too.
const RECORDED_LEVELS: usize = 2;

/// Below this many items a part's halves are made on the current thread.
/// Within a subtree the nodes are written on one thread, depth first,
/// straight into its list; the halves made on the other thread are the
/// only work shared there, and little of it is: a thread woken for a
/// part of a few thousand items comes too late for most of them. Large
/// hierarchies share out whole subtrees instead (`Builder::top`).
const PARALLEL_ITEMS: usize = 1024;

/// Subtrees of this many items or so are built at a time below a large
/// hierarchy's top nodes, each on a thread, into lists of their own
/// (about 4 MB of nodes at most) before they are copied into place: a
/// subtree is copied once, and the window bounds the extra memory. For a
/// list of a million spheres, whose peak is its build, a window of half a
/// million items raised the peak from 100 to 112 MB; this one keeps it at
/// 102 MB, and builds ten million triangles within 2-4% of that one's time.
const WINDOW_ITEMS: usize = 1 << 17;

/// Above this many items, a pass of the build over them is shared out.
const PARALLEL_PASS: usize = 1 << 15;

/// `pass` over `items`, in chunks on the pool's threads where there are
/// many, the chunks' results combined in order by `merge`. Boxes combined
/// by `Bin::merge` come out the same in any grouping: it keeps the first
/// of equal coordinates (0 and -0), and grouping keeps the order.
fn in_chunks<I: Sync, T: Send>(
    items: &[I],
    pass: impl Fn(&[I]) -> T + Sync,
    merge: impl Fn(T, T) -> T + Sync,
) -> T {
    use rayon::prelude::*;
    if items.len() <= PARALLEL_PASS {
        return pass(items);
    }
    items
        .par_chunks(PARALLEL_PASS / 2)
        .map(&pass)
        .reduce_with(&merge)
        .expect("items to pass over")
}

/// The boxes of `handles`, in their order.
fn gather<F: Fn(u32) -> Bounds + Sync>(handles: &[u32], bounds_of: &F) -> Vec<Bounds> {
    use rayon::prelude::*;
    if handles.len() <= PARALLEL_PASS {
        return handles.iter().map(|&h| bounds_of(h)).collect();
    }
    handles
        .par_iter()
        .with_min_len(PARALLEL_PASS / 2)
        .map(|&h| bounds_of(h))
        .collect()
}

/// A box and the number of items in it, while splits are sought. The
/// build's coordinates are finite, so plain comparisons (one instruction
/// each) can replace `f64::min` and `f64::max`, which also handle NaN:
/// the same boxes, for two thirds of the build time.
#[derive(Clone, Copy)]
struct Bin {
    lo: [f64; 3],
    hi: [f64; 3],
    count: usize,
}

impl Bin {
    const EMPTY: Bin = Bin {
        lo: [f64::INFINITY; 3],
        hi: [f64::NEG_INFINITY; 3],
        count: 0,
    };

    #[inline(always)]
    fn add(&mut self, lo: &Vec3, hi: &Vec3) {
        self.merge(&Bin {
            lo: [lo.x, lo.y, lo.z],
            hi: [hi.x, hi.y, hi.z],
            count: 1,
        });
    }

    #[inline(always)]
    fn merge(&mut self, o: &Bin) {
        for k in 0..3 {
            self.lo[k] = if o.lo[k] < self.lo[k] {
                o.lo[k]
            } else {
                self.lo[k]
            };
            self.hi[k] = if o.hi[k] > self.hi[k] {
                o.hi[k]
            } else {
                self.hi[k]
            };
        }
        self.count += o.count;
    }

    fn bounds(&self) -> Bounds {
        Bounds::new(
            vec3(self.lo[0], self.lo[1], self.lo[2]),
            vec3(self.hi[0], self.hi[1], self.hi[2]),
        )
    }

    /// Surface area, as `Bounds::surface_area` computes it.
    fn area(&self) -> f64 {
        self.bounds().surface_area()
    }

    /// Whether a coordinate of the box is zero, of either sign: the one
    /// case where two equal coordinates differ in their bits.
    fn touches_zero(&self) -> bool {
        self.lo.iter().chain(&self.hi).any(|&v| v == 0.0)
    }
}

/// The box of some items, and the box of their centroids.
///
/// The box goes into the nodes, so it is worked out exactly as a pass
/// over the items in their order does: of equal coordinates (0 and -0)
/// the first is kept. The centroids' box only chooses the axis and the
/// bins, where 0 and -0 give the same, and is worked out in any order.
#[derive(Clone, Copy)]
struct Extent {
    bounds: Bounds,
    centroids: Bounds,
}

/// The extent of `boxes`, in one pass over them.
fn extent(boxes: &[Bounds]) -> Extent {
    let pass = |boxes: &[Bounds]| {
        let (mut b, mut c) = (Bin::EMPTY, Bin::EMPTY);
        for x in boxes {
            b.add(&x.min, &x.max);
            let m = x.centroid();
            c.add(&m, &m);
        }
        (b, c)
    };
    let (b, c) = in_chunks(boxes, pass, |(mut b, mut c), (b2, c2)| {
        b.merge(&b2);
        c.merge(&c2);
        (b, c)
    });
    Extent {
        bounds: b.bounds(),
        centroids: c.bounds(),
    }
}

/// The box of `boxes`, in a pass over them in their order.
fn box_of(boxes: &[Bounds]) -> Bounds {
    let pass = |boxes: &[Bounds]| {
        let mut b = Bin::EMPTY;
        for x in boxes {
            b.add(&x.min, &x.max);
        }
        b
    };
    in_chunks(boxes, pass, |mut a, b| {
        a.merge(&b);
        a
    })
    .bounds()
}

/// A range of items while the hierarchy is built: where it starts in the
/// final item order, its box, and how it splits when it does (`None`: a
/// leaf). It is a node of the binary tree the surface area heuristic
/// makes, which the four-wide nodes are cut from.
#[derive(Clone, Copy)]
struct Part {
    offset: usize,
    len: usize,
    depth: usize,
    /// Levels below the nearest part of more than `TOP_ITEMS` items; 0
    /// for such a part itself (see `RECORDED_LEVELS`).
    below_top: usize,
    bounds: Bounds,
    split: Option<Split>,
}

/// How a part splits: the size of its first part, and the extents of
/// both, found while partitioning.
#[derive(Clone, Copy)]
struct Split {
    mid: usize,
    halves: [Extent; 2],
}

/// The halves of the top parts and of those the nodes over them open
/// (see `Bvh::build_with`), by the offset and size of the part split.
type TopSplits = std::collections::HashMap<(usize, usize), (Part, Part)>;

/// A part's items, and their boxes where the build holds them (in the
/// same order: they are partitioned together).
struct Items<'a> {
    handles: &'a mut [u32],
    boxes: Option<&'a mut [Bounds]>,
}

impl<'a> Items<'a> {
    fn split_at(self, mid: usize) -> (Items<'a>, Items<'a>) {
        let (lh, rh) = self.handles.split_at_mut(mid);
        let (lb, rb) = match self.boxes {
            Some(b) => {
                let (l, r) = b.split_at_mut(mid);
                (Some(l), Some(r))
            }
            None => (None, None),
        };
        (
            Items {
                handles: lh,
                boxes: lb,
            },
            Items {
                handles: rh,
                boxes: rb,
            },
        )
    }
}

/// A piece of a large hierarchy's node list, in order (see
/// `Builder::top`): a node over parts of more than `TOP_ITEMS` items, or
/// the subtree of a part of at most that many; and which earlier step's
/// node (and lane) leads to it.
struct Step {
    parent: Option<(usize, usize)>,
    what: StepKind,
}

enum StepKind {
    /// The node, its interior lanes' children still to be set.
    Top(Node),
    Subtree(Part),
}

struct Builder {
    all_axes: bool,
    /// Subtree items built at a time below the top nodes (`Builder::top`).
    window: usize,
    /// Splits already made.
    top: TopSplits,
}

impl Builder {
    /// The part over `boxes`, whose items are `handles` (at `offset` in
    /// the final order), and how it splits, leaving them partitioned for
    /// it.
    fn part(
        &self,
        boxes: &mut [Bounds],
        handles: &mut [u32],
        offset: usize,
        depth: usize,
        below_top: usize,
        ext: Extent,
    ) -> Part {
        let split = if boxes.len() <= MAX_LEAF {
            None
        } else {
            self.choose_split(boxes, handles, &ext, depth)
        };
        Part {
            offset,
            len: boxes.len(),
            depth,
            below_top,
            bounds: ext.bounds,
            split,
        }
    }

    /// The two parts of split part `p`, whose boxes and items are `boxes`
    /// and `handles`: the recorded ones, or made now.
    fn halves(&self, boxes: &mut [Bounds], handles: &mut [u32], p: &Part) -> (Part, Part) {
        if p.below_top <= RECORDED_LEVELS
            && let Some(&halves) = self.top.get(&(p.offset, p.len))
        {
            return halves;
        }
        let s = p.split.expect("only split parts are opened");
        let (lb, rb) = boxes.split_at_mut(s.mid);
        let (lh, rh) = handles.split_at_mut(s.mid);
        let (lo, ro, d) = (p.offset, p.offset + s.mid, p.depth + 1);
        let below = |len: usize| {
            if len > TOP_ITEMS { 0 } else { p.below_top + 1 }
        };
        let (bl, br) = (below(s.mid), below(p.len - s.mid));
        let [le, re] = s.halves;
        if p.len > PARALLEL_ITEMS {
            rayon::join(
                || self.part(lb, lh, lo, d, bl, le),
                || self.part(rb, rh, ro, d, br, re),
            )
        } else {
            (
                self.part(lb, lh, lo, d, bl, le),
                self.part(rb, rh, ro, d, br, re),
            )
        }
    }

    /// Splits `p` and its parts while they have more than `TOP_ITEMS`
    /// items or are up to `RECORDED_LEVELS` below one, recording each
    /// split in `top`.
    fn split_top(
        &self,
        boxes: &mut [Bounds],
        handles: &mut [u32],
        p: &Part,
        top: &std::sync::Mutex<TopSplits>,
    ) {
        let Some(s) = p.split else { return };
        if p.below_top > RECORDED_LEVELS {
            return;
        }
        let (a, b) = self.halves(boxes, handles, p);
        top.lock()
            .expect("no thread panicked")
            .insert((p.offset, p.len), (a, b));
        let (lb, rb) = boxes.split_at_mut(s.mid);
        let (lh, rh) = handles.split_at_mut(s.mid);
        rayon::join(
            || self.split_top(lb, lh, &a, top),
            || self.split_top(rb, rh, &b, top),
        );
    }

    /// The subtree of part `p` (of at most `TOP_ITEMS` items, `handles`)
    /// written to `out`, as `node` writes it, with an array of its items'
    /// boxes from `bounds_of` while it is built (see `Bvh::build_with`).
    fn subtree<F>(&self, handles: &mut [u32], p: &Part, out: &mut Vec<Node>, bounds_of: &F)
    where
        F: Fn(u32) -> Bounds + Sync,
    {
        let mut boxes = gather(handles, bounds_of);
        let items = Items {
            handles,
            boxes: Some(&mut boxes),
        };
        self.node(items, p, out);
    }

    /// The lanes of the node of part `p` (whose items are `items`): `p`
    /// opened (its largest split part replaced by its two halves) until
    /// four are used, and how many are; a leaf part stays a single lane.
    /// Without the items' boxes, the halves are the recorded top splits.
    fn lanes(&self, items: &mut Items, p: &Part) -> ([Part; WIDTH], usize) {
        let base = p.offset;
        let mut lanes = [*p; WIDTH];
        let mut used = 1;
        while used < WIDTH {
            // `max_by` keeps the last of equal areas.
            let widest = lanes[..used]
                .iter()
                .enumerate()
                .filter(|(_, l)| l.split.is_some())
                .max_by(|a, b| {
                    a.1.bounds
                        .surface_area()
                        .total_cmp(&b.1.bounds.surface_area())
                })
                .map(|(i, _)| i);
            let Some(i) = widest else { break };
            let l = lanes[i];
            let range = l.offset - base..l.offset - base + l.len;
            let (a, b) = match items.boxes.as_deref_mut() {
                Some(boxes) => {
                    self.halves(&mut boxes[range.clone()], &mut items.handles[range], &l)
                }
                None => *self
                    .top
                    .get(&(l.offset, l.len))
                    .expect("the splits the top nodes open are recorded"),
            };
            lanes.copy_within(i + 1..used, i + 2);
            lanes[i] = a;
            lanes[i + 1] = b;
            used += 1;
        }
        (lanes, used)
    }

    /// Appends the node of part `p` (whose items and their boxes are
    /// `items`) to `out`, then the nodes below it, depth first. Child node
    /// indices count from the start of `out`.
    fn node(&self, mut items: Items, p: &Part, out: &mut Vec<Node>) {
        let (lanes, used) = self.lanes(&mut items, p);
        let at = out.len();
        out.push(Node::EMPTY);
        out[at].lanes = used as u32;
        // The lanes' items, in order, each lane's own slice; an interior
        // lane's subtree follows the subtrees of the lanes before it.
        let mut rest = items;
        for (lane, l) in lanes[..used].iter().enumerate() {
            let (mine, after) = rest.split_at(l.len);
            rest = after;
            match l.split {
                None => out[at].set_lane(lane, &l.bounds, l.offset as u32, l.len as u32),
                Some(_) => {
                    let first = out.len() as u32;
                    out[at].set_lane(lane, &l.bounds, first, 0);
                    self.node(mine, l, out);
                }
            }
        }
    }

    /// The nodes over the parts of more than `TOP_ITEMS` items, made from
    /// the recorded top splits, and the subtrees below them (`Step`s), in
    /// the order `node` writes them: depth first from part `p`, whose
    /// node is the lane `parent` of an earlier step's node.
    fn top_steps(&self, p: &Part, parent: Option<(usize, usize)>, steps: &mut Vec<Step>) {
        let mut items = Items {
            handles: &mut [],
            boxes: None,
        };
        let (lanes, used) = self.lanes(&mut items, p);
        let me = steps.len();
        let mut node = Node::EMPTY;
        node.lanes = used as u32;
        for (lane, l) in lanes[..used].iter().enumerate() {
            match l.split {
                None => node.set_lane(lane, &l.bounds, l.offset as u32, l.len as u32),
                // The child is set when its step is written.
                Some(_) => node.set_lane(lane, &l.bounds, 0, 0),
            }
        }
        steps.push(Step {
            parent,
            what: StepKind::Top(node),
        });
        for (lane, l) in lanes[..used].iter().enumerate() {
            if l.split.is_none() {
                continue;
            }
            if l.len > TOP_ITEMS {
                self.top_steps(l, Some((me, lane)), steps);
            } else {
                steps.push(Step {
                    parent: Some((me, lane)),
                    what: StepKind::Subtree(*l),
                });
            }
        }
    }

    /// Writes the hierarchy of part `p` (of more than `TOP_ITEMS` items,
    /// its splits at the top recorded) to `out`: the nodes `node` would
    /// write, in the same places. The subtrees below the top nodes are
    /// built on all threads, a window of them at a time (`window` items),
    /// each into a list of its own that is then copied into place with
    /// its node indices moved.
    fn top<F>(&self, handles: &mut [u32], p: &Part, out: &mut Vec<Node>, bounds_of: &F)
    where
        F: Fn(u32) -> Bounds + Sync,
    {
        use rayon::prelude::*;
        let mut steps = Vec::new();
        self.top_steps(p, None, &mut steps);
        // Where each step's first node is written.
        let mut start = vec![0u32; steps.len()];
        // The subtrees' items, cut off in order.
        let mut rest = handles;
        let mut taken = p.offset;
        let mut i = 0;
        while i < steps.len() {
            // The window: steps up to `window` subtree items on.
            let mut j = i;
            let mut items = 0;
            let mut jobs = Vec::new();
            while j < steps.len() && items < self.window {
                if let StepKind::Subtree(part) = steps[j].what {
                    let skip = part.offset - taken;
                    let (mine, after) = std::mem::take(&mut rest)[skip..].split_at_mut(part.len);
                    rest = after;
                    taken = part.offset + part.len;
                    items += part.len;
                    jobs.push((part, mine, Vec::new()));
                }
                j += 1;
            }
            jobs.par_iter_mut()
                .with_max_len(1)
                .for_each(|(part, handles, nodes)| self.subtree(handles, part, nodes, bounds_of));
            // Each step's nodes, where they start, and their place in the
            // list's spare room, filled on all threads (the new pages are
            // touched there too).
            let built: Vec<Vec<Node>> = jobs.into_iter().map(|(_, _, nodes)| nodes).collect();
            let mut built_at = built.iter();
            let base = out.len();
            let mut len = 0;
            let mut pieces = Vec::with_capacity(j - i);
            for (k, step) in steps[i..j].iter().enumerate() {
                start[i + k] = (base + len) as u32;
                // A subtree's node indices count from its start; a top
                // node's children are set below.
                let (nodes, by) = match &step.what {
                    StepKind::Top(node) => (std::slice::from_ref(node), 0),
                    StepKind::Subtree(_) => (
                        &built_at.next().expect("a subtree built for each step")[..],
                        start[i + k],
                    ),
                };
                pieces.push((by, nodes));
                len += nodes.len();
            }
            out.reserve(len);
            let mut room = &mut out.spare_capacity_mut()[..len];
            let mut places = Vec::with_capacity(pieces.len());
            for &(by, nodes) in &pieces {
                let (place, after) = std::mem::take(&mut room).split_at_mut(nodes.len());
                room = after;
                places.push((place, by, nodes));
            }
            places
                .par_iter_mut()
                .with_max_len(1)
                .for_each(|(place, by, nodes)| {
                    for (slot, n) in place.iter_mut().zip(nodes.iter()) {
                        slot.write(n.moved_by(*by));
                    }
                });
            drop(places);
            // SAFETY: the `len` nodes after the list's end were all written
            // just now: each piece's place is as long as its nodes.
            unsafe { out.set_len(base + len) };
            // The top nodes' interior lanes lead to the steps written now.
            for (k, step) in steps[i..j].iter().enumerate() {
                if let Some((parent, lane)) = step.parent {
                    out[start[parent] as usize].child[lane] = start[i + k];
                }
            }
            i = j;
        }
    }

    /// Chooses how the part over `boxes` (whose extent is `ext`) splits and
    /// partitions them and their `handles` for it, or returns `None` when
    /// a leaf is cheaper.
    fn choose_split(
        &self,
        boxes: &mut [Bounds],
        handles: &mut [u32],
        ext: &Extent,
        depth: usize,
    ) -> Option<Split> {
        let all_axes = self.all_axes;
        let cb = &ext.centroids;
        let spread = cb.max - cb.min;
        let axis = if spread.x >= spread.y && spread.x >= spread.z {
            0
        } else if spread.y >= spread.z {
            1
        } else {
            2
        };
        if spread[axis] <= 0.0 || depth >= MEDIAN_DEPTH {
            // All centroids coincide, or SAH has produced a deep lopsided tree:
            // halve the list, which bounds the depth (and so the traversal
            // stack) by MEDIAN_DEPTH + log2(n).
            return Some(median_split(boxes, handles, axis, spread[axis] > 0.0));
        }
        // Binned SAH on every axis along which the centroids spread (or the
        // widest only, see ALL_AXES_LIST), binned in one pass over the items;
        // the cheapest split wins.
        let tried = |a: usize| spread[a] > 0.0 && (all_axes || a == axis);
        let scale = [0, 1, 2].map(|a| {
            if tried(a) {
                BINS as f64 / spread[a]
            } else {
                0.0
            }
        });
        let min = [cb.min.x, cb.min.y, cb.min.z];
        let bin_of = |c: f64, a: usize| bin_index(c, min[a], scale[a]);
        let mut axes = [0usize; 3];
        let mut tried_count = 0;
        for a in (0..3).filter(|&a| tried(a)) {
            axes[tried_count] = a;
            tried_count += 1;
        }
        // (cost, axis, last bin of the left part)
        let mut best = (f64::INFINITY, axis, 0);
        let mut price = |a: usize, bins: &[Bin; BINS]| {
            let mut right_area = [0.0; BINS];
            let mut right_count = [0usize; BINS];
            let mut acc = Bin::EMPTY;
            for i in (1..BINS).rev() {
                acc.merge(&bins[i]);
                right_area[i] = acc.area();
                right_count[i] = acc.count;
            }
            let mut acc = Bin::EMPTY;
            for i in 0..BINS - 1 {
                acc.merge(&bins[i]);
                let n = acc.count;
                let cost = acc.area() * n as f64 + right_area[i + 1] * right_count[i + 1] as f64;
                if n > 0 && right_count[i + 1] > 0 && cost < best.0 {
                    best = (cost, a, i);
                }
            }
        };
        // Axes in order, as ties go to the first.
        match tried_count {
            1 => {
                let [bins] = bin_boxes(boxes, [axes[0]], &min, &scale);
                price(axes[0], &bins);
            }
            2 => {
                let bins = bin_boxes(boxes, [axes[0], axes[1]], &min, &scale);
                for (&a, bins) in axes.iter().zip(&bins) {
                    price(a, bins);
                }
            }
            _ => {
                let bins = bin_boxes(boxes, axes, &min, &scale);
                for (&a, bins) in axes.iter().zip(&bins) {
                    price(a, bins);
                }
            }
        }
        if best.0.is_infinite() {
            return Some(median_split(boxes, handles, axis, true));
        }
        let leaf_cost = ext.bounds.surface_area() * boxes.len() as f64;
        if boxes.len() <= 2 * MAX_LEAF && best.0 >= leaf_cost {
            return None;
        }
        Some(partition(boxes, handles, |c| {
            bin_of(c[best.1], best.1) <= best.2
        }))
    }
}

/// The bins of `boxes` along each of `axes`, whose centroids start at
/// `min` and span `BINS / scale`: one pass over them, shared out when
/// there are many.
fn bin_boxes<const N: usize>(
    boxes: &[Bounds],
    axes: [usize; N],
    min: &[f64; 3],
    scale: &[f64; 3],
) -> [[Bin; BINS]; N] {
    if boxes.len() > PARALLEL_PASS {
        return in_chunks(
            boxes,
            |part| bin_boxes(part, axes, min, scale),
            |mut bins, other| {
                for (axis, o) in bins.iter_mut().zip(&other) {
                    for (b, o) in axis.iter_mut().zip(o) {
                        b.merge(o);
                    }
                }
                bins
            },
        );
    }
    let mut bins = [[Bin::EMPTY; BINS]; N];
    for b in boxes {
        for (axis, &a) in bins.iter_mut().zip(&axes) {
            let c = (b.min[a] + b.max[a]) * 0.5;
            axis[bin_index(c, min[a], scale[a])].add(&b.min, &b.max);
        }
    }
    bins
}

/// The bin of centroid coordinate `c` along an axis whose centroids start
/// at `min` and span `BINS / scale`: `((c - min) * scale) as usize`,
/// at most `BINS - 1`, with the bound taken before the conversion, which
/// is then that of a small number. The same whole number for every `c`
/// (the two saturate alike, NaN included).
#[inline(always)]
fn bin_index(c: f64, min: f64, scale: f64) -> usize {
    ((c - min) * scale).max(0.0).min((BINS - 1) as f64) as i32 as usize
}

/// Halves `boxes` and their `handles`, by the centroids along `axis`
/// where `select` (otherwise as they are: all centroids coincide).
fn median_split(boxes: &mut [Bounds], handles: &mut [u32], axis: usize, select: bool) -> Split {
    let mid = boxes.len() / 2;
    if select {
        // The selection over the places, then applied to both: the same
        // comparisons of the same keys in the same places as a selection
        // over the handles makes, so the same order.
        let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
        order.select_nth_unstable_by(mid, |&a, &b| {
            let key = |i: u32| boxes[i as usize].centroid()[axis];
            key(a).total_cmp(&key(b))
        });
        let (old_boxes, old_handles) = (boxes.to_vec(), handles.to_vec());
        for (k, &i) in order.iter().enumerate() {
            boxes[k] = old_boxes[i as usize];
            handles[k] = old_handles[i as usize];
        }
    }
    Split {
        mid,
        halves: [extent(&boxes[..mid]), extent(&boxes[mid..])],
    }
}

/// Moves the items whose centroids `left` takes to the front, in their
/// order, and returns the split with both parts' extents, found on the
/// way. The rest keep the order the swaps leave them in, so their box is
/// found again in that order when a coordinate is zero (see `Extent`).
fn partition(boxes: &mut [Bounds], handles: &mut [u32], left: impl Fn(Vec3) -> bool) -> Split {
    let (mut lb, mut lc, mut rb, mut rc) = (Bin::EMPTY, Bin::EMPTY, Bin::EMPTY, Bin::EMPTY);
    let mut mid = 0;
    for i in 0..boxes.len() {
        let b = boxes[i];
        let c = b.centroid();
        if left(c) {
            lb.add(&b.min, &b.max);
            lc.add(&c, &c);
            boxes.swap(i, mid);
            handles.swap(i, mid);
            mid += 1;
        } else {
            rb.add(&b.min, &b.max);
            rc.add(&c, &c);
        }
    }
    let right = if rb.touches_zero() {
        box_of(&boxes[mid..])
    } else {
        rb.bounds()
    };
    Split {
        mid,
        halves: [
            Extent {
                bounds: lb.bounds(),
                centroids: lc.bounds(),
            },
            Extent {
                bounds: right,
                centroids: rc.bounds(),
            },
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    /// The hierarchy as it was first built: the whole binary tree, then
    /// collapsed. The four-wide build must give the very same nodes.
    mod reference {
        use super::super::*;

        struct BuildItem {
            index: u32,
            bounds: Bounds,
        }

        impl BuildItem {
            /// Worked out when needed rather than stored: a million items are
            /// 24 MB smaller, and the sums are cheap next to the memory traffic.
            #[inline]
            fn centroid(&self) -> Vec3 {
                self.bounds.centroid()
            }
        }

        pub struct Flat {
            pub nodes: Vec<Node>,
            pub items: Vec<u32>,
        }

        impl Flat {
            pub fn build(entries: &[(usize, Bounds)]) -> Flat {
                let mut items: Vec<BuildItem> = entries
                    .iter()
                    .map(|&(i, b)| BuildItem {
                        index: i as u32,
                        bounds: b,
                    })
                    .collect();
                let mut bvh = Flat {
                    nodes: Vec::with_capacity(items.len() / 2 + 1),
                    items: Vec::with_capacity(items.len()),
                };
                if items.is_empty() {
                    return bvh;
                }
                // The tree is built with the halves of large nodes in parallel, then
                // laid out flat. Partitioning leaves the items in leaf order.
                let all_axes = items.len() <= ALL_AXES_LIST;
                let tree = build_subtree(&mut items, 0, 0, all_axes);
                bvh.items.extend(items.iter().map(|it| it.index));
                bvh.nodes.push(Node::EMPTY);
                bvh.flatten(0, &tree);
                bvh
            }

            /// Writes the children of `tree` (up to four of them, taken from as
            /// many levels below it as fit) into node `at`, then their nodes after.
            fn flatten(&mut self, at: usize, tree: &BuildNode) {
                let mut lanes: Vec<&BuildNode> = vec![tree];
                // Open the largest interior lane until four lanes are used; a leaf
                // root stays a single lane.
                while lanes.len() < WIDTH {
                    let widest = lanes
                        .iter()
                        .enumerate()
                        .filter(|(_, n)| matches!(n, BuildNode::Split { .. }))
                        .max_by(|a, b| {
                            a.1.bounds()
                                .surface_area()
                                .total_cmp(&b.1.bounds().surface_area())
                        })
                        .map(|(i, _)| i);
                    let Some(i) = widest else { break };
                    let BuildNode::Split { children, .. } = lanes[i] else {
                        unreachable!("only interior lanes are opened")
                    };
                    lanes[i] = &children[0];
                    lanes.insert(i + 1, &children[1]);
                }
                self.nodes[at].lanes = lanes.len() as u32;
                for (lane, n) in lanes.into_iter().enumerate() {
                    match n {
                        BuildNode::Leaf {
                            bounds,
                            start,
                            count,
                        } => self.nodes[at].set_lane(lane, bounds, *start as u32, *count as u32),
                        BuildNode::Split { bounds, .. } => {
                            let index = self.nodes.len();
                            self.nodes.push(Node::EMPTY);
                            self.nodes[at].set_lane(lane, bounds, index as u32, 0);
                            self.flatten(index, n);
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
                children: Box<[BuildNode; 2]>,
            },
        }

        impl BuildNode {
            fn bounds(&self) -> &Bounds {
                match self {
                    BuildNode::Leaf { bounds, .. } | BuildNode::Split { bounds, .. } => bounds,
                }
            }
        }

        /// Builds the subtree over `items`, which start at `offset` in the final
        /// item order.
        fn build_subtree(
            items: &mut [BuildItem],
            offset: usize,
            depth: usize,
            all_axes: bool,
        ) -> BuildNode {
            // The box of the items and the box of their centroids, in one pass.
            let (mut boxes, mut centres) = (Bin::EMPTY, Bin::EMPTY);
            for it in items.iter() {
                boxes.add(&it.bounds.min, &it.bounds.max);
                let c = it.centroid();
                centres.add(&c, &c);
            }
            let (bounds, centroids) = (boxes.bounds(), centres.bounds());
            let leaf = BuildNode::Leaf {
                bounds,
                start: offset,
                count: items.len(),
            };
            if items.len() <= MAX_LEAF {
                return leaf;
            }
            let Some(mid) = choose_split(items, &bounds, &centroids, depth, all_axes) else {
                return leaf;
            };
            let (l, r) = items.split_at_mut(mid);
            let (left, right) = if l.len() + r.len() > PARALLEL_ITEMS {
                rayon::join(
                    || build_subtree(l, offset, depth + 1, all_axes),
                    || build_subtree(r, offset + mid, depth + 1, all_axes),
                )
            } else {
                (
                    build_subtree(l, offset, depth + 1, all_axes),
                    build_subtree(r, offset + mid, depth + 1, all_axes),
                )
            };
            BuildNode::Split {
                bounds,
                children: Box::new([left, right]),
            }
        }

        /// Partitions `items` (whose box is `bounds`, their centroids' `cb`) for a
        /// split and returns the size of the first part, or `None` when a leaf is
        /// cheaper.
        fn choose_split(
            items: &mut [BuildItem],
            bounds: &Bounds,
            cb: &Bounds,
            depth: usize,
            all_axes: bool,
        ) -> Option<usize> {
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
                    items.select_nth_unstable_by(mid, |a, b| {
                        a.centroid()[axis].total_cmp(&b.centroid()[axis])
                    });
                }
                Some(mid)
            };
            if ext[axis] <= 0.0 || depth >= MEDIAN_DEPTH {
                // All centroids coincide, or SAH has produced a deep lopsided tree:
                // halve the list, which bounds the depth (and so the traversal
                // stack) by MEDIAN_DEPTH + log2(n).
                return median(items);
            }
            // Binned SAH on every axis along which the centroids spread (or the
            // widest only, see ALL_AXES_LIST), binned in one pass over the items;
            // the cheapest split wins.
            let tried = |a: usize| ext[a] > 0.0 && (all_axes || a == axis);
            let mut bins = [[Bin::EMPTY; BINS]; 3];
            let scale = [0, 1, 2].map(|a| if tried(a) { BINS as f64 / ext[a] } else { 0.0 });
            let bin_of =
                |c: Vec3, a: usize| (((c[a] - cb.min[a]) * scale[a]) as usize).min(BINS - 1);
            for it in items.iter() {
                let c = it.centroid();
                for a in (0..3).filter(|&a| tried(a)) {
                    bins[a][bin_of(c, a)].add(&it.bounds.min, &it.bounds.max);
                }
            }
            // (cost, axis, last bin of the left part)
            let mut best = (f64::INFINITY, axis, 0);
            for a in (0..3).filter(|&a| tried(a)) {
                let bins = &bins[a];
                let mut right_area = [0.0; BINS];
                let mut right_count = [0usize; BINS];
                let mut acc = Bin::EMPTY;
                for i in (1..BINS).rev() {
                    acc.merge(&bins[i]);
                    right_area[i] = acc.area();
                    right_count[i] = acc.count;
                }
                let mut acc = Bin::EMPTY;
                for i in 0..BINS - 1 {
                    acc.merge(&bins[i]);
                    let n = acc.count;
                    let cost =
                        acc.area() * n as f64 + right_area[i + 1] * right_count[i + 1] as f64;
                    if n > 0 && right_count[i + 1] > 0 && cost < best.0 {
                        best = (cost, a, i);
                    }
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
                if bin_of(items[i].centroid(), best.1) <= best.2 {
                    items.swap(i, left);
                    left += 1;
                }
            }
            Some(left)
        }
    }

    fn unit_box_at(x: f64) -> Bounds {
        Bounds::new(vec3(x - 0.5, -0.5, -0.5), vec3(x + 0.5, 0.5, 0.5))
    }

    /// The planes a ray reads through its offsets are the node's arrays
    /// picked by the signs of its direction (`slabs[neg]` near, the other
    /// side far), for every sign on every axis, -0 and infinite inverses
    /// included: so a wrong offset fails here rather than only as a walk
    /// that visits the wrong boxes.
    #[test]
    fn plane_offsets_pick_the_sides_the_signs_choose() {
        let mut node = Node::EMPTY;
        let mut v = 0.0;
        for side in &mut node.slabs {
            for axis in side.iter_mut() {
                for p in axis.iter_mut() {
                    v += 1.0;
                    *p = v;
                }
            }
        }
        let components = [-2.0, -0.0, 0.0, 0.5, -1e-300, 3.0];
        let mut checked = 0;
        for &x in &components {
            for &y in &components {
                for &z in &components {
                    let ray = Ray::new(vec3(0.1, 0.2, 0.3), vec3(x, y, z), 0.0);
                    let inv = ray.inv_dir();
                    let br = BoxRay::new(&ray, inv);
                    for (a, i) in inv.iter().enumerate() {
                        let neg = usize::from(*i < 0.0);
                        let (near, far) = br.planes(&node, a);
                        assert_eq!(near, &node.slabs[neg][a], "{ray:?} axis {a}");
                        assert_eq!(far, &node.slabs[1 - neg][a], "{ray:?} axis {a}");
                        checked += 1;
                    }
                }
            }
        }
        assert_eq!(checked, 3 * components.len().pow(3));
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
        let hit = bvh.traverse::<false>(
            &ray,
            ray.inv_dir(),
            0.0,
            &mut maxdist,
            &mut stats,
            |i, maxd, _| {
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
            },
        );
        assert!(hit);
        assert_eq!(maxdist, 9.5);
        // Ordered traversal with early exit tests only a few leaves.
        assert!(tested.len() <= 8, "tested {} children", tested.len());
    }

    /// Rays with NaN or infinite coordinates (from scenes of 1e200-sized
    /// triangles, or a field of view of 1e308) end their walk: each child
    /// is tested at most once, and unused lanes are never entered.
    #[test]
    fn rays_with_nan_or_infinite_parts_end_their_walk() {
        // 6 boxes leave unused lanes in the collapsed nodes.
        let entries: Vec<(usize, Bounds)> =
            (0..6).map(|i| (i, unit_box_at(i as f64 * 2.0))).collect();
        let bvh = Bvh::build(&entries);
        let (nan, inf) = (f64::NAN, f64::INFINITY);
        for (org, dir) in [
            (vec3(nan, 0.0, 0.0), vec3(1.0, 0.0, 0.0)),
            (vec3(-10.0, 0.0, 0.0), vec3(nan, nan, nan)),
            (vec3(inf, -inf, 0.0), vec3(1.0, 0.0, 0.0)),
            (vec3(0.0, 0.0, 0.0), vec3(inf, 0.0, -inf)),
        ] {
            let ray = Ray::new(org, dir, 0.0);
            let mut tested = vec![0; entries.len()];
            let mut maxdist = f64::INFINITY;
            bvh.traverse::<false>(
                &ray,
                ray.inv_dir(),
                0.0,
                &mut maxdist,
                &mut TraceStats::default(),
                |i, _, _| {
                    tested[i] += 1;
                    false
                },
            );
            assert!(
                tested.iter().all(|&n| n <= 1),
                "{org:?} {dir:?}: {tested:?}"
            );
        }
    }

    /// The vector box test agrees bit for bit with the scalar one,
    /// including rays along the axes (infinite reciprocals, NaN products),
    /// rays starting on a face, and empty lanes.
    #[test]
    fn vector_box_test_matches_scalar() {
        let mut node = Node::EMPTY;
        let boxes = [
            Bounds::new(vec3(0.0, 0.0, 0.0), vec3(1.0, 1.0, 1.0)),
            Bounds::new(vec3(-2.0, 0.5, -1.0), vec3(-1.0, 0.5, 3.0)),
            Bounds::new(vec3(0.25, -3.0, 0.0), vec3(0.75, 3.0, 0.0)),
        ];
        for (lane, b) in boxes.iter().enumerate() {
            node.set_lane(lane, b, lane as u32, 1);
        }
        let values = [-2.0, -1.0, -0.5, 0.0, 0.25, 0.5, 1.0, 3.0];
        let dirs = [-1.0, -0.3, 0.0, -0.0, 0.7, 1.0];
        let mut checked = 0;
        for &x in &values {
            for &y in &values {
                for &z in &[0.0, 0.5, 4.0] {
                    for &dx in &dirs {
                        for &dy in &dirs {
                            for &dz in &dirs {
                                let dir = vec3(dx, dy, dz);
                                if dir == Vec3::ZERO {
                                    continue;
                                }
                                let ray = Ray::new(vec3(x, y, z), dir, 0.0);
                                let br = BoxRay::new(&ray, ray.inv_dir());
                                for (tmin, tmax) in [(0.0, 1e9), (1e-3, 2.0)] {
                                    let v = br.enter(&node, tmin, tmax);
                                    let s = br.enter_scalar(&node, tmin, tmax);
                                    assert_eq!(v.map(f64::to_bits), s.map(f64::to_bits), "{ray:?}");
                                    checked += 1;
                                }
                            }
                        }
                    }
                }
            }
        }
        assert!(checked > 10_000);
    }

    /// Boxes for the shadow-walk tests: random ones, flat ones (a triangle
    /// in a coordinate plane), needles, huge and tiny ones, and boxes on a
    /// grid of small integers sharing faces and edges, which rays from grid
    /// points graze.
    fn awkward_boxes(rng: &mut crate::random::Drand48) -> Vec<(usize, Bounds)> {
        let mut r = || rng.next_f64();
        let mut boxes = Vec::new();
        for i in 0..400 {
            let c = vec3(r() * 20.0 - 10.0, r() * 20.0 - 10.0, r() * 20.0 - 10.0);
            let mut e = vec3(r(), r(), r()) * 1.5;
            match i % 8 {
                0 => e.z = 0.0,
                1 => e = vec3(0.0, e.y, 0.0),
                2 => e *= 1e-7,
                // Huge, but thin: most rays still miss them.
                3 => e = vec3(e.x * 1e12, e.y * 1e-3, e.z * 1e-3),
                _ => {}
            }
            boxes.push(Bounds::new(c - e, c + e));
        }
        for x in -3i32..3 {
            for y in -3..3 {
                let lo = vec3(x as f64, y as f64, 0.0);
                boxes.push(Bounds::new(
                    lo,
                    lo + vec3(1.0, 1.0, (x + y).rem_euclid(2) as f64),
                ));
            }
        }
        boxes.into_iter().enumerate().collect()
    }

    /// Rays from grid points along axes and diagonals (which run along
    /// faces and through edges and corners), random rays, and rays with
    /// NaN or infinite parts.
    fn awkward_rays(rng: &mut crate::random::Drand48) -> Vec<Ray> {
        let mut rays = Vec::new();
        let steps = [-1.0, 0.0, 1.0];
        for x in -3..=3 {
            for y in -3..=3 {
                for z in [-1.0, 0.0, 0.5, 1.0, 2.0] {
                    for dx in steps {
                        for dy in steps {
                            for dz in steps {
                                let d = vec3(dx, dy, dz);
                                if d != Vec3::ZERO {
                                    rays.push(Ray::new(vec3(x as f64, y as f64, z), d, 0.0));
                                }
                            }
                        }
                    }
                }
            }
        }
        let mut r = || rng.next_f64() * 2.0 - 1.0;
        for _ in 0..3000 {
            let o = vec3(r(), r(), r()) * 15.0;
            rays.push(Ray::new(o, vec3(r(), r(), r()), 0.0));
        }
        let (nan, inf) = (f64::NAN, f64::INFINITY);
        for (o, d) in [
            (vec3(nan, 0.0, 0.0), vec3(1.0, 0.0, 0.0)),
            (vec3(0.0, 0.0, 0.0), vec3(nan, 1.0, 0.0)),
            (vec3(inf, 0.0, 0.0), vec3(-1.0, 0.0, 0.0)),
            (vec3(0.0, 0.0, 0.0), vec3(inf, 0.0, 1.0)),
            (vec3(0.0, -inf, 0.0), vec3(0.0, 1.0, 0.0)),
        ] {
            rays.push(Ray::new(o, d, 0.0));
        }
        rays
    }

    /// The any-order walk visits every item the nearest-first walk does (and
    /// each once), and with a test that hits an item when the ray crosses
    /// its box between the distances, both give the same answer: the
    /// shadow walk's boolean. NaN and infinite rays meet nothing either way.
    #[test]
    fn any_order_walk_answers_as_the_nearest_first_walk() {
        let mut rng = crate::random::Drand48::new(11);
        let entries = awkward_boxes(&mut rng);
        let rays = awkward_rays(&mut rng);
        let bvh = Bvh::build(&entries);
        let (mut hits, mut misses) = (0, 0);
        for ray in &rays {
            let inv = ray.inv_dir();
            for (mindist, maxdist) in [(0.0, f64::INFINITY), (1e-3, 4.0), (2.5, 3.0), (0.5, 0.5)] {
                // What an item's own test would say; nothing for a ray that
                // is not finite, which the walks leave at the top.
                let crosses = |i: usize| {
                    ray.is_finite() && entries[i].1.ray_interval(ray, mindist, maxdist).is_some()
                };
                let mut ordered = vec![0u32; entries.len()];
                let mut m = maxdist;
                bvh.traverse::<true>(
                    ray,
                    inv,
                    mindist,
                    &mut m,
                    &mut TraceStats::default(),
                    |i, _, _| {
                        ordered[i] += 1;
                        false
                    },
                );
                let mut any = vec![0u32; entries.len()];
                let found = bvh.traverse_any_order(
                    ray,
                    inv,
                    mindist,
                    maxdist,
                    &mut TraceStats::default(),
                    |i, _| {
                        any[i] += 1;
                        false
                    },
                );
                assert!(!found);
                for i in 0..entries.len() {
                    assert!(any[i] <= 1, "{ray:?}: item {i} tested twice");
                    assert!(
                        ordered[i] <= any[i],
                        "{ray:?}: item {i} not tested in any order"
                    );
                    if crosses(i) {
                        assert_eq!(ordered[i], 1, "{ray:?}: a crossed box {i} was not visited");
                    }
                }
                let mut m = maxdist;
                let nearest_first = bvh.traverse::<true>(
                    ray,
                    inv,
                    mindist,
                    &mut m,
                    &mut TraceStats::default(),
                    |i, _, _| crosses(i),
                );
                let any_order = bvh.traverse_any_order(
                    ray,
                    inv,
                    mindist,
                    maxdist,
                    &mut TraceStats::default(),
                    |i, _| crosses(i),
                );
                assert_eq!(nearest_first, any_order, "{ray:?} {mindist} {maxdist}");
                assert_eq!(any_order, (0..entries.len()).any(crosses), "{ray:?}");
                if any_order {
                    hits += 1;
                } else {
                    misses += 1;
                }
            }
        }
        assert!(hits > 2000 && misses > 2000, "{hits} hits, {misses} misses");
    }

    /// The nearest-first walk written plainly: every entered child, the
    /// nearest too, goes through the stack, and a child is skipped when
    /// popped if it starts beyond the closest hit, but for a node that was
    /// its parent's nearest child, which is visited in any case (as
    /// `traverse` takes it next). `traverse` must make the very same calls
    /// to `test`, with the same `maxdist`, in the same order.
    fn plain_walk<const ANY: bool>(
        bvh: &Bvh,
        ray: &Ray,
        mindist: f64,
        maxdist: &mut f64,
        stats: &mut TraceStats,
        mut test: impl FnMut(usize, &mut f64, &mut TraceStats) -> bool,
    ) -> bool {
        if bvh.nodes.is_empty() || !ray.is_finite() {
            return false;
        }
        let br = BoxRay::new(ray, ray.inv_dir());
        // Children to visit, and whether each is skipped when it starts
        // beyond the closest hit.
        let root = Pending {
            child: 0,
            count: 0,
            tnear: mindist,
        };
        let mut stack = vec![(root, false)];
        let mut hit = false;
        while let Some((p, cull)) = stack.pop() {
            if cull && p.tnear > *maxdist {
                continue;
            }
            if p.count == 0 {
                let n = &bvh.nodes[p.child as usize];
                stats.bv_tests += n.lanes as u64;
                let t = br.enter_scalar(n, mindist, *maxdist);
                let mut entered: Vec<usize> =
                    (0..WIDTH).filter(|&l| t[l] < f64::INFINITY).collect();
                // Farthest first; of equal distances, the later lane nearer.
                entered.sort_by(|&a, &b| t[b].total_cmp(&t[a]).then(a.cmp(&b)));
                let nearest = entered.last().copied();
                for l in entered {
                    let child = Pending {
                        child: n.child[l],
                        count: n.count[l],
                        tnear: t[l],
                    };
                    stack.push((child, !(Some(l) == nearest && child.count == 0)));
                }
                continue;
            }
            let s = p.child as usize;
            for &item in &bvh.items[s..s + p.count as usize] {
                if test(item as usize, maxdist, stats) {
                    if ANY {
                        return true;
                    }
                    hit = true;
                }
            }
        }
        hit
    }

    /// `traverse`, which tests the nearest entered leaf without a trip
    /// through the stack and the root before its set-up, makes the calls
    /// the plain walk makes: the same items, in the same order, with the
    /// same `maxdist`, and the same answer and counts. The items' test
    /// hits at a distance drawn at random inside their box (or not at
    /// all), so that `maxdist` shrinks and culls as in a render, and
    /// leaves start beyond it by less than the boxes' padding.
    #[test]
    fn walk_tests_items_as_the_plain_walk_does() {
        let mut rng = crate::random::Drand48::new(23);
        let mut entries = awkward_boxes(&mut rng);
        // Boxes sharing a face with others, entered at equal distances.
        let first = entries.len();
        entries.extend((0..40).map(|i| (first + i, unit_box_at((i / 2) as f64))));
        let rays = awkward_rays(&mut rng);
        let bvh = Bvh::build(&entries);
        let draws: Vec<f64> = (0..entries.len()).map(|_| rng.next_f64()).collect();
        let (mut calls, mut hits) = (0usize, 0usize);
        for ray in &rays {
            // Far limits just short of faces on the grid: boxes entered there
            // start beyond the limit by less than their padding.
            let short = 1.0 - 1e-15;
            for (mindist, maxdist) in [
                (0.0, f64::INFINITY),
                (1e-3, 4.0),
                (2.5, 3.0),
                (0.5, 0.5),
                (0.0, 2.0 * short),
                (0.0, 3.0 * short),
            ] {
                // A hit at a fixed place inside the item's box along the
                // ray, for two items in three.
                let hit_at = |i: usize, maxd: f64| {
                    let (t0, t1) = entries[i].1.ray_interval(ray, mindist, maxd)?;
                    let d = t0 + (t1 - t0) * draws[i];
                    (draws[i] < 0.67 && d < maxd).then_some(d)
                };
                for any in [false, true] {
                    let mut walks: [_; 2] = std::array::from_fn(|_| (Vec::new(), false, 0.0, 0u64));
                    for (w, walk) in walks.iter_mut().enumerate() {
                        let mut m = maxdist;
                        let mut stats = TraceStats::default();
                        let log = &mut walk.0;
                        let test = |i: usize, maxd: &mut f64, _: &mut TraceStats| {
                            log.push((i, maxd.to_bits()));
                            hit_at(i, *maxd).map(|d| *maxd = d).is_some()
                        };
                        let inv = ray.inv_dir();
                        walk.1 =
                            match (w, any) {
                                (0, false) => bvh
                                    .traverse::<false>(ray, inv, mindist, &mut m, &mut stats, test),
                                (0, true) => bvh
                                    .traverse::<true>(ray, inv, mindist, &mut m, &mut stats, test),
                                (_, false) => plain_walk::<false>(
                                    &bvh, ray, mindist, &mut m, &mut stats, test,
                                ),
                                (_, true) => {
                                    plain_walk::<true>(&bvh, ray, mindist, &mut m, &mut stats, test)
                                }
                            };
                        walk.2 = m;
                        walk.3 = stats.bv_tests;
                    }
                    let [fast, plain] = &walks;
                    assert_eq!(fast.0, plain.0, "{ray:?} {mindist} {maxdist} {any}");
                    assert_eq!(
                        (fast.1, fast.2.to_bits(), fast.3),
                        (plain.1, plain.2.to_bits(), plain.3),
                        "{ray:?} {mindist} {maxdist} {any}"
                    );
                    calls += fast.0.len();
                    hits += usize::from(fast.1);
                }
            }
        }
        assert!(calls > 20_000 && hits > 2000, "{calls} calls, {hits} hits");
    }

    /// The root's test, made before the walk is set up, ends the walk of a
    /// ray that misses all the root's boxes with the counts the loop would
    /// give (the root's lanes as B.V. tests, nothing else), and leaves the
    /// walk of the others to the loop, which counts every node it visits
    /// (a node's lanes for each): the counter equals the lanes of the nodes
    /// whose boxes, tested by a plain walk here, let the ray in.
    #[test]
    fn the_root_test_counts_as_the_walk_did() {
        let mut rng = crate::random::Drand48::new(5);
        let entries = awkward_boxes(&mut rng);
        let rays = awkward_rays(&mut rng);
        let bvh = Bvh::build(&entries);
        assert!(bvh.nodes.len() > 1);
        let (mut stopped, mut walked) = (0, 0);
        for ray in &rays {
            let inv = ray.inv_dir();
            // No far limit: no entered box is then passed over for lying
            // beyond it, and the plain walk below needs no such rule.
            let maxdist = f64::INFINITY;
            for mindist in [0.0, 1e-3, 2.5] {
                let mut stats = TraceStats::default();
                let mut m = maxdist;
                let mut tested = 0;
                // A test that never hits: the walk visits every node whose
                // box the ray enters, so the lanes it counts are known.
                let hit =
                    bvh.traverse::<false>(ray, inv, mindist, &mut m, &mut stats, |_, _, _| {
                        tested += 1;
                        false
                    });
                assert!(!hit);
                if !ray.is_finite() {
                    assert_eq!((stats.bv_tests, tested), (0, 0), "{ray:?}");
                    continue;
                }
                let br = BoxRay::new(ray, inv);
                let mut expected = 0;
                let mut nodes = vec![0usize];
                while let Some(i) = nodes.pop() {
                    let n = &bvh.nodes[i];
                    expected += n.lanes as u64;
                    let t = br.enter_scalar(n, mindist, maxdist);
                    for (l, tl) in t.iter().enumerate().take(n.lanes as usize) {
                        if *tl < f64::INFINITY && n.count[l] == 0 {
                            nodes.push(n.child[l] as usize);
                        }
                    }
                }
                assert_eq!(stats.bv_tests, expected, "{ray:?} {mindist}");
                if expected == bvh.nodes[0].lanes as u64 && tested == 0 {
                    stopped += 1;
                } else {
                    walked += 1;
                }
            }
        }
        assert!(
            stopped > 1000 && walked > 1000,
            "{stopped} stopped, {walked} walked"
        );
    }

    #[test]
    fn empty_and_coincident_inputs() {
        let bvh = Bvh::build(&[]);
        let ray = Ray::new(Vec3::ZERO, vec3(1.0, 0.0, 0.0), 0.0);
        let mut m = 1e9;
        assert!(!bvh.traverse::<false>(
            &ray,
            ray.inv_dir(),
            0.0,
            &mut m,
            &mut TraceStats::default(),
            |_, _, _| true
        ));
        let same: Vec<(usize, Bounds)> = (0..50).map(|i| (i, unit_box_at(0.0))).collect();
        let bvh = Bvh::build(&same);
        let mut count = 0;
        let ray = Ray::new(vec3(-5.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        bvh.traverse::<false>(
            &ray,
            ray.inv_dir(),
            0.0,
            &mut m,
            &mut TraceStats::default(),
            |_, _, _| {
                count += 1;
                false
            },
        );
        assert_eq!(count, 50);
    }

    /// The four-wide build makes the nodes and item order the binary
    /// build collapsed to four made, bit for bit: over random boxes
    /// (enough for the parallel paths), boxes sharing centroids, and tiny
    /// lists; the large ones with the subtrees below their top nodes made
    /// in windows of every size (one subtree at a time, several, all).
    #[test]
    fn four_wide_build_matches_the_collapsed_binary_tree() {
        let mut rng = crate::random::Drand48::new(3);
        let mut r = move || rng.next_f64();
        let mut cases: Vec<Vec<(usize, Bounds)>> = Vec::new();
        // Beyond TOP_ITEMS, PARALLEL_PASS and ALL_AXES_LIST too.
        for n in [1usize, 3, 5, 9, 40, 3000, 20_000, 100_000, 300_000] {
            cases.push(
                (0..n)
                    .map(|i| {
                        let c = vec3(r() * 100.0, r() * 10.0, r());
                        let e = vec3(r(), r() * 3.0, r() * 0.1);
                        (i, Bounds::new(c - e, c + e))
                    })
                    .collect(),
            );
        }
        cases.push((0..700).map(|i| (i, unit_box_at((i % 7) as f64))).collect());
        // Zeros of both signs: equal coordinates, of which the first is kept.
        cases.push(
            (0..150_000)
                .map(|i| {
                    let z = if i % 3 == 0 { -0.0 } else { 0.0 };
                    let c = vec3(r() * 100.0, r() * 10.0, r());
                    (i, Bounds::new(vec3(z, c.y, -z), vec3(c.x, c.y + 1.0, c.z)))
                })
                .collect(),
        );
        cases.push((0..300).map(|i| (i, unit_box_at(0.0))).collect());
        // Groups of boxes ever farther apart: lopsided splits, deep enough
        // for the median below MEDIAN_DEPTH, also under the top parts.
        // Each bin split peels one box off (the next is 17 times nearer).
        for n in [60usize, 72_000] {
            cases.push(
                (0..n)
                    .map(|i| {
                        let x = 17f64.powi((i % 60) as i32) + (i / 60) as f64 * 1e80;
                        (i, Bounds::new(vec3(x, 0.0, 0.0), vec3(x + 1.0, r(), 1.0)))
                    })
                    .collect(),
            );
        }
        for entries in &cases {
            let old = reference::Flat::build(entries);
            // Windows matter only where there are top nodes.
            let windows: &[usize] = if entries.len() > TOP_ITEMS {
                &[WINDOW_ITEMS, 1, 100_000]
            } else {
                &[WINDOW_ITEMS]
            };
            for &window in windows {
                let new = Bvh::build_in_windows(entries, window);
                let what = format!("{} items, window {window}", entries.len());
                assert_eq!(new.items, old.items, "{what}");
                assert_eq!(new.nodes.len(), old.nodes.len(), "{what}");
                for (a, b) in new.nodes.iter().zip(&old.nodes) {
                    let bits = |n: &Node| {
                        let mut v: Vec<u64> = Vec::new();
                        for ax in 0..3 {
                            v.extend(n.slabs[0][ax].map(f64::to_bits));
                            v.extend(n.slabs[1][ax].map(f64::to_bits));
                        }
                        (v, n.child, n.count, n.lanes)
                    };
                    assert_eq!(bits(a), bits(b), "{what}");
                }
            }
        }
    }
}
