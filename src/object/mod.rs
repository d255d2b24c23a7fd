//! The object tree: primitives, aggregates (lists and grids), CSG and
//! instances, each with its own surface, transformation and textures, and
//! ray intersection through the whole tree.
//!
//! Intersection follows rayshade's `intersect()`: a ray is carried into each
//! object's space (its direction renormalized, distances rescaled), and the
//! path of objects from the primitive hit up to the World is recorded in a
//! `HitList` for shading.
//!
//! An object is kept small, since scenes hold millions: what most objects
//! lack (textures, the box of a transformed object) is out of line, and
//! what can be derived (the box of an untransformed object, the depth) is
//! derived. Large aggregates store their plain spheres, triangles, discs
//! and cylinders by kind (`packed`), which shading sees through `HitNode`.

pub mod bvh;
pub mod csg;
mod packed;

use std::cell::OnceCell;
use std::mem::MaybeUninit;
use std::sync::Arc;

use crate::geom::{Normal, Prim};
use crate::math::{Bounds, Ray, Transform, Vec3};
use crate::model::expr::Instant;
use crate::model::surface::Surface;
use crate::model::xform::Xform;
use crate::texture::TextureInstance;
use bvh::Bvh;
use csg::Csg;
use packed::Packed;
pub use packed::{InPlace, PackedRef};
pub(crate) use packed::{PackBuilder, Taken};

/// Deepest object nesting rayshade allows (MAXMODELDEPTH).
pub const MAX_MODEL_DEPTH: usize = 32;

/// An object's name (`name` definitions): one pointer, since most objects
/// have none and a scene can hold millions of objects.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjName(Arc<String>);

impl From<&str> for ObjName {
    fn from(s: &str) -> ObjName {
        ObjName(Arc::new(s.to_string()))
    }
}

impl std::ops::Deref for ObjName {
    type Target = str;
    fn deref(&self) -> &str {
        &self.0
    }
}

#[derive(Debug)]
pub struct Object {
    pub kind: ObjKind,
    pub surf: Option<Arc<Surface>>,
    /// Boxed: most objects have none, and lists of millions of
    /// primitives should not pay for the space.
    pub xform: Option<Box<Xform>>,
    pub name: Option<ObjName>,
    /// Textures and the transformed box; `None` for most objects.
    extra: Option<Box<Extra>>,
}

/// What few objects have.
#[derive(Debug, Default)]
struct Extra {
    textures: Vec<TextureInstance>,
    /// The bounds in the parent's space of a transformed object, worked
    /// out by `update_bounds` (`None`: unbounded or animated).
    xform_bounds: Option<Option<Bounds>>,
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

/// Aggregates smaller than this keep every child an object: packing pays
/// for large lists, and small ones stay simple to look at.
const PACK_MIN: usize = 16;

/// The shrinking copy of the children is released every this many.
const RELEASE_EVERY: usize = 1 << 16;

#[derive(Debug)]
pub struct Aggregate {
    /// The children kept as objects, in the order written: all of them in
    /// an aggregate of fewer than `PACK_MIN` plain primitives, the others
    /// than plain spheres, triangles, discs and cylinders in a larger one.
    pub children: Vec<Object>,
    /// Out of line, so that an aggregate costs an object no more than a
    /// primitive does.
    parts: Box<AggregateParts>,
}

#[derive(Debug)]
struct AggregateParts {
    /// The plain primitives stored by kind.
    packed: Packed,
    /// Children with bounds, organized for fast traversal. Its handles
    /// below `children.len()` are children; the others, less that count,
    /// are handles into `packed` (which hold their kind in their top
    /// bits, so are not a range from 0).
    bvh: Bvh,
    /// Children without bounds, always tested.
    unbounded: Vec<u32>,
    depth: u32,
}

impl Aggregate {
    pub fn new(children: Vec<Object>) -> Aggregate {
        let packable = children.iter().filter(|c| PackBuilder::accepts(c)).count();
        Aggregate::build(children, packable >= PACK_MIN)
    }

    /// The aggregate, with its plain primitives packed or not (which
    /// finds the same hits either way).
    fn build(mut children: Vec<Object>, pack: bool) -> Aggregate {
        let mut kept = Vec::new();
        let mut builder = PackBuilder::default();
        if pack {
            builder.reserve_for(&children);
        }
        // What each child became, in the order written.
        let mut taken = Vec::new();
        if pack {
            // Taken from the end, releasing the copy as it shrinks, so that
            // the objects and their packed form are not both held whole.
            taken = vec![Taken::Kept; children.len()];
            let mut i = children.len();
            while let Some(c) = children.pop() {
                i -= 1;
                if children.len().is_multiple_of(RELEASE_EVERY) {
                    children.shrink_to_fit();
                }
                match builder.take(c) {
                    Ok(t) => taken[i] = t,
                    Err(c) => kept.push(c),
                }
            }
            kept.reverse();
        } else {
            kept = children;
        }
        Aggregate::assemble(kept, builder.finish(true), taken)
    }

    /// The aggregate of the children kept as objects, the packed ones,
    /// and what each child became in the order written (empty when none
    /// was packed), with its hierarchy.
    fn assemble(kept: Vec<Object>, packed: Packed, taken: Vec<Taken>) -> Aggregate {
        let nobj = kept.len() as u32;
        // The items from `nobj` on are the store's handles, each with its
        // kind in its top bits: the last must still fit 32 bits.
        assert!(
            u32::try_from(kept.len())
                .ok()
                .and_then(|n| n.checked_add(packed.handle_end()))
                .is_some(),
            "an aggregate of {} children kept as objects and {} packed has too many for its items",
            kept.len(),
            packed.len()
        );
        let mut handles = Vec::with_capacity(kept.len() + packed.len());
        let mut unbounded = Vec::new();
        let mut next = packed.handles();
        let mut obj = 0u32;
        let mut push_obj = |handles: &mut Vec<u32>, i: u32| match kept[i as usize].bounds() {
            Some(b) if b.is_finite() => handles.push(i),
            _ => unbounded.push(i),
        };
        if taken.is_empty() {
            for i in 0..nobj {
                push_obj(&mut handles, i);
            }
        } else {
            for t in &taken {
                match *t {
                    Taken::Kept => {
                        push_obj(&mut handles, obj);
                        obj += 1;
                    }
                    Taken::Packed(kind) => handles.push(nobj + next.next(kind)),
                }
            }
        }
        drop(taken);
        let bvh_of = |h: u32| {
            if h >= nobj {
                packed.bounds(h - nobj)
            } else {
                kept[h as usize].bounds().expect("bounded children only")
            }
        };
        let mut bvh = Bvh::build_with(handles, bvh_of);
        let mut packed = packed;
        if packed.len() > 0 {
            packed.reorder_for(bvh.items_mut(), nobj);
        }
        let depth = 1 + kept
            .iter()
            .map(|c| c.depth() as u32)
            .max()
            .unwrap_or(0)
            .max(u32::from(packed.len() > 0));
        Aggregate {
            children: kept,
            parts: Box::new(AggregateParts {
                packed,
                bvh,
                unbounded,
                depth,
            }),
        }
    }

    /// Bounds of all children, or `None` if any child is unbounded.
    pub fn bounds(&self) -> Option<Bounds> {
        if !self.parts.unbounded.is_empty() {
            return None;
        }
        Some(self.parts.bvh.bounds())
    }

    /// How many primitives are stored packed rather than as objects.
    pub fn packed_count(&self) -> usize {
        self.parts.packed.len()
    }

    fn intersect<'a>(
        &'a self,
        ray: &Ray,
        hits: &mut HitList<'a>,
        mindist: f64,
        maxdist: &mut f64,
        stats: &mut TraceStats,
        first: &mut impl FirstHit<'a>,
    ) -> bool {
        let mut hit = false;
        for &i in &self.parts.unbounded {
            hit |= intersect_in(
                &self.children[i as usize],
                ray,
                hits,
                mindist,
                maxdist,
                stats,
                first,
            );
        }
        let children = &self.children;
        let nobj = children.len();
        let packed = &self.parts.packed;
        let inv = ray.inv_dir();
        hit |= self.parts.bvh.traverse::<false>(
            ray,
            inv,
            mindist,
            maxdist,
            stats,
            |h, maxdist, stats| {
                if h >= nobj {
                    let h = (h - nobj) as u32;
                    return match packed_hit(packed, h, ray, &inv, mindist, *maxdist, hits, stats) {
                        Some(d) => {
                            first.note_leaf(hits);
                            *maxdist = d;
                            true
                        }
                        None => false,
                    };
                }
                let child = &children[h];
                match plain_prim(child, ray, &inv, mindist, *maxdist, hits, stats) {
                    PlainPrim::Miss => false,
                    PlainPrim::Hit(d) => {
                        first.note_leaf(hits);
                        *maxdist = d;
                        true
                    }
                    PlainPrim::Other => {
                        intersect_in(child, ray, hits, mindist, maxdist, stats, first)
                    }
                }
            },
        );
        hit
    }

    /// Whether anything of the aggregate blocks the ray. `ANY_ORDER`: the
    /// children in whatever order is quickest (`occluded_any_order`);
    /// otherwise nearest boxes first, as `traverse` visits them.
    fn occluded<'a, const ANY_ORDER: bool>(
        &'a self,
        ray: &Ray,
        hits: &mut HitList<'a>,
        mindist: f64,
        maxdist: f64,
        stats: &mut TraceStats,
    ) -> bool {
        for &i in &self.parts.unbounded {
            if occluded_in::<ANY_ORDER>(
                &self.children[i as usize],
                ray,
                hits,
                mindist,
                maxdist,
                stats,
            ) {
                return true;
            }
        }
        let children = &self.children;
        let nobj = children.len();
        let packed = &self.parts.packed;
        let inv = ray.inv_dir();
        let mut test = |h: usize, stats: &mut TraceStats| {
            if h >= nobj {
                let h = (h - nobj) as u32;
                return packed_hit(packed, h, ray, &inv, mindist, maxdist, hits, stats).is_some();
            }
            let child = &children[h];
            match plain_prim(child, ray, &inv, mindist, maxdist, hits, stats) {
                PlainPrim::Miss => false,
                PlainPrim::Hit(_) => true,
                PlainPrim::Other => {
                    occluded_in::<ANY_ORDER>(child, ray, hits, mindist, maxdist, stats)
                }
            }
        };
        let bvh = &self.parts.bvh;
        if ANY_ORDER {
            bvh.traverse_any_order(ray, inv, mindist, maxdist, stats, test)
        } else {
            let mut m = maxdist;
            bvh.traverse::<true>(ray, inv, mindist, &mut m, stats, |h, _, stats| {
                test(h, stats)
            })
        }
    }
}

/// The children of a `list` or `grid` as they are read, for an aggregate:
/// once `PACK_MIN` plain primitives have come, they are packed as they
/// come, so that the objects of a large mesh are never all held at once
/// (`Aggregate::new` packs a whole list it is given, releasing it as it
/// goes, but the list was whole first). The aggregate is the same either
/// way.
#[derive(Default)]
pub struct ChildList {
    /// The children kept as objects (all of them until packing starts).
    objects: Vec<Object>,
    builder: PackBuilder,
    /// Once packing has started: what each child became.
    taken: Vec<Taken>,
    /// Plain primitives among `objects` before packing starts.
    plain: usize,
    /// Once packing has started: children read but not yet taken, taken
    /// `PACK_BATCH` at a time, so that the look-ups of their vertices are
    /// started together (`PackBuilder::prefetch`) rather than each
    /// waiting for memory in turn.
    pending: Vec<Object>,
}

/// Children taken at once by a packing `ChildList`.
const PACK_BATCH: usize = 16;

impl ChildList {
    pub fn new() -> ChildList {
        ChildList::default()
    }

    pub fn push(&mut self, obj: Object) {
        if self.is_packing() {
            self.pending.push(obj);
            if self.pending.len() >= PACK_BATCH {
                self.take_pending();
            }
            return;
        }
        self.plain += usize::from(PackBuilder::accepts(&obj));
        self.objects.push(obj);
        if self.plain >= PACK_MIN {
            for o in std::mem::take(&mut self.objects) {
                self.pack(o);
            }
        }
    }

    /// Takes the children read and not yet taken, in order.
    fn take_pending(&mut self) {
        let mut pending = std::mem::take(&mut self.pending);
        for o in &pending {
            self.builder.prefetch(o);
        }
        for o in pending.drain(..) {
            self.pack(o);
        }
        // Its room is kept for the next batch.
        self.pending = pending;
    }

    fn pack(&mut self, obj: Object) {
        match self.builder.take(obj) {
            Ok(t) => self.taken.push(t),
            Err(o) => {
                self.taken.push(Taken::Kept);
                self.objects.push(o);
            }
        }
    }

    /// Whether the children pushed from now on are packed as they come.
    pub fn is_packing(&self) -> bool {
        !self.taken.is_empty()
    }

    /// Pushes, in order, plain primitives a `PackBuilder` of their own
    /// took (`taken` says as what, one entry each): the list is then what
    /// pushing the objects one by one would have made. The list must be
    /// packing (`is_packing`). Returns false, with nothing pushed, when
    /// this list's store could run out of room for them.
    #[must_use]
    pub(crate) fn append_packed(&mut self, builder: PackBuilder, taken: &[Taken]) -> bool {
        debug_assert!(self.is_packing());
        debug_assert!(taken.iter().all(|t| *t != Taken::Kept));
        self.take_pending();
        if !self.builder.append(builder) {
            return false;
        }
        self.taken.extend_from_slice(taken);
        true
    }

    /// How many children have been pushed.
    pub fn len(&self) -> usize {
        if self.taken.is_empty() {
            self.objects.len()
        } else {
            self.taken.len() + self.pending.len()
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn into_aggregate(mut self) -> Aggregate {
        self.take_pending();
        let mut taken = self.taken;
        taken.shrink_to_fit();
        Aggregate::assemble(self.objects, self.builder.finish(false), taken)
    }
}

/// Tests packed primitive `h` and, on a hit, starts the hit path there, as
/// `plain_prim` does for a plain primitive kept as an object (with the
/// box test first where it makes one; `inv` is `ray.inv_dir()`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn packed_hit<'a>(
    packed: &'a Packed,
    h: u32,
    ray: &Ray,
    inv: &[f64; 3],
    mindist: f64,
    maxdist: f64,
    hits: &mut HitList<'a>,
    stats: &mut TraceStats,
) -> Option<f64> {
    let d = packed.hit(h, ray, inv, mindist, maxdist, stats)?;
    stats.prim_hits += 1;
    hits.start_at_packed(ray, mindist, d, PackedRef { packed, handle: h });
    Some(d)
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
    let found = p.intersect_box_first(ray, inv, mindist, maxdist);
    stats.bv_tests += u64::from(found.box_tested);
    stats.prim_tests += u64::from(found.prim_tested);
    let Some(d) = found.dist else {
        return PlainPrim::Miss;
    };
    stats.prim_hits += 1;
    hits.start_at_prim(ray, mindist, d);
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

/// One level of a hit path: an object, or (at the bottom only) a
/// primitive stored packed in an aggregate, which is a primitive with a
/// surface and nothing else.
#[derive(Clone, Copy, Debug)]
pub enum HitNode<'a> {
    Object(&'a Object),
    Packed(PackedRef<'a>),
}

impl<'a> HitNode<'a> {
    pub fn surf(&self) -> Option<&'a Arc<Surface>> {
        match self {
            HitNode::Object(o) => o.surf.as_ref(),
            HitNode::Packed(p) => p.surf(),
        }
    }
    pub fn xform(&self) -> Option<&'a Xform> {
        match self {
            HitNode::Object(o) => o.xform.as_deref(),
            HitNode::Packed(_) => None,
        }
    }
    pub fn textures(&self) -> &'a [TextureInstance] {
        match self {
            HitNode::Object(o) => o.textures(),
            HitNode::Packed(_) => &[],
        }
    }
    /// The transformation at the ray's instant, if any.
    pub fn transform_at(&self, ray: &Ray) -> Option<Transform> {
        match self {
            HitNode::Object(o) => o.transform_at(ray),
            HitNode::Packed(_) => None,
        }
    }
    pub fn is_csg(&self) -> bool {
        matches!(
            self,
            HitNode::Object(Object {
                kind: ObjKind::Csg(_),
                ..
            })
        )
    }
    /// The object, unless this is a packed primitive.
    pub fn object(&self) -> Option<&'a Object> {
        match self {
            HitNode::Object(o) => Some(o),
            HitNode::Packed(_) => None,
        }
    }
    /// `intersect` on this level (a packed primitive is untransformed).
    pub fn intersect(
        &self,
        ray: &Ray,
        hits: &mut HitList<'a>,
        mindist: f64,
        maxdist: &mut f64,
        stats: &mut TraceStats,
    ) -> bool {
        match *self {
            HitNode::Object(o) => intersect(o, ray, hits, mindist, maxdist, stats),
            HitNode::Packed(p) => {
                let inv = ray.inv_dir();
                match packed_hit(
                    p.packed, p.handle, ray, &inv, mindist, *maxdist, hits, stats,
                ) {
                    Some(d) => {
                        *maxdist = d;
                        true
                    }
                    None => false,
                }
            }
        }
    }
}

/// The primitive at the bottom of a hit path: borrowed from its object,
/// or reassembled from its packed form.
pub enum PrimView<'a> {
    Borrowed(&'a Prim),
    Owned(Prim),
    /// A packed cylinder or polygon, read in place for its normal and
    /// side. As a `Prim` (which textures ask for) it is reassembled on
    /// first use, boxing a copy: done for every shaded hit, that was 1.3%
    /// of SPD rings' instructions (and a polygon's two heap blocks).
    InPlace {
        at: PackedRef<'a>,
        shape: InPlace<'a>,
        whole: OnceCell<Prim>,
    },
}

impl<'a> PrimView<'a> {
    fn packed(at: PackedRef<'a>) -> PrimView<'a> {
        match at.in_place() {
            Some(shape) => PrimView::InPlace {
                at,
                shape,
                whole: OnceCell::new(),
            },
            None => PrimView::Owned(at.prim()),
        }
    }

    /// `Prim::normal`, without reassembling a packed cylinder or polygon.
    pub fn normal(&self, pos: Vec3) -> Normal {
        match self {
            PrimView::InPlace { shape, .. } => match shape {
                InPlace::Cylinder(c) => c.normal(pos),
                InPlace::Polygon(p) => p.normal(),
            },
            _ => (**self).normal(pos),
        }
    }

    /// `Prim::enter`, without reassembling a packed cylinder or polygon.
    pub fn enter(&self, ray: &Ray, mindist: f64, hitdist: f64) -> bool {
        match self {
            PrimView::InPlace { shape, .. } => match shape {
                InPlace::Cylinder(c) => c.enter(ray, mindist, hitdist),
                InPlace::Polygon(p) => p.enter(ray, mindist, hitdist),
            },
            _ => (**self).enter(ray, mindist, hitdist),
        }
    }
}

impl std::ops::Deref for PrimView<'_> {
    type Target = Prim;
    fn deref(&self) -> &Prim {
        match self {
            PrimView::Borrowed(p) => p,
            PrimView::Owned(p) => p,
            PrimView::InPlace { at, whole, .. } => whole.get_or_init(|| at.prim()),
        }
    }
}

/// The path from the primitive hit (index 0) up to the outermost object
/// tested, plus the primitive-space ray and distance.
///
/// Laid out in the written order, the path last: with the path between
/// fields that start at zero, the compiler made them and the path one
/// 280-byte `memset` for every ray (2% of SPD tetra's time).
#[derive(Clone, Copy)]
#[repr(C)]
pub struct HitList<'a> {
    len: usize,
    /// A packed primitive below `path`, which is then the path above it.
    packed: Option<PackedRef<'a>>,
    /// The ray in the primitive's space (unit direction).
    pub ray: Ray,
    pub mindist: f64,
    /// Distance to the hit in primitive space.
    pub dist: f64,
    pub enter: Enter,
    /// Entries `..len` are initialized. Left uninitialized beyond, since a
    /// hit list is made for every ray and rarely holds more than a few.
    path: [MaybeUninit<&'a Object>; MAX_MODEL_DEPTH + 1],
}

impl<'a> HitList<'a> {
    pub fn new() -> HitList<'a> {
        HitList {
            path: [MaybeUninit::uninit(); MAX_MODEL_DEPTH + 1],
            len: 0,
            packed: None,
            ray: Ray::new(Default::default(), Default::default(), 0.0),
            mindist: 0.0,
            dist: 0.0,
            enter: Enter::Unknown,
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn len(&self) -> usize {
        self.len + usize::from(self.packed.is_some())
    }
    /// Level `i` of the path; 0 is the primitive.
    pub fn node(&self, i: usize) -> HitNode<'a> {
        let i = match self.packed {
            Some(p) if i == 0 => return HitNode::Packed(p),
            Some(_) => i - 1,
            None => i,
        };
        assert!(i < self.len, "hit path index {i} out of range {}", self.len);
        // SAFETY: entries below `len` were written by `push`.
        HitNode::Object(unsafe { self.path[i].assume_init() })
    }
    pub fn nodes(&self) -> impl Iterator<Item = HitNode<'a>> + '_ {
        (0..self.len()).map(|i| self.node(i))
    }
    /// The outermost level of the path.
    pub fn top(&self) -> HitNode<'a> {
        self.node(self.len() - 1)
    }
    pub fn prim(&self) -> PrimView<'a> {
        match self.node(0) {
            HitNode::Packed(p) => PrimView::packed(p),
            HitNode::Object(Object {
                kind: ObjKind::Prim(p),
                ..
            }) => PrimView::Borrowed(p),
            HitNode::Object(_) => unreachable!("hit paths start at a primitive"),
        }
    }
    /// Starts a new path at a primitive hit at `dist` along `ray` (in the
    /// primitive's space); the objects above it are pushed as the
    /// intersection returns up the tree.
    fn start_at_prim(&mut self, ray: &Ray, mindist: f64, dist: f64) {
        self.len = 0;
        self.packed = None;
        self.ray = *ray;
        self.mindist = mindist;
        self.dist = dist;
        self.enter = Enter::Unknown;
    }

    /// `start_at_prim` for a packed primitive, which is its own bottom level.
    fn start_at_packed(&mut self, ray: &Ray, mindist: f64, dist: f64, p: PackedRef<'a>) {
        self.start_at_prim(ray, mindist, dist);
        self.packed = Some(p);
    }

    /// Makes this list `from`'s: only the levels in use are copied, where
    /// a plain copy would copy the whole path.
    fn assign(&mut self, from: &HitList<'a>) {
        self.path[..from.len].copy_from_slice(&from.path[..from.len]);
        self.len = from.len;
        self.packed = from.packed;
        self.ray = from.ray;
        self.mindist = from.mindist;
        self.dist = from.dist;
        self.enter = from.enter;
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
            .field("len", &self.len())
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
        Object {
            kind,
            surf: None,
            xform: None,
            name: None,
            extra: None,
        }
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
            ObjKind::Instance(o) => o.bounds(),
        }
    }

    /// Bounds in the parent's space (after `xform`); `None` when unbounded
    /// (planes, or anything animated, whose extent changes with time).
    pub fn bounds(&self) -> Option<Bounds> {
        match &self.xform {
            None => self.local_bounds(),
            Some(x) => match self.extra.as_ref().and_then(|e| e.xform_bounds) {
                Some(b) => b,
                None => Self::transformed_bounds(x, self.local_bounds()),
            },
        }
    }

    fn transformed_bounds(x: &Xform, local: Option<Bounds>) -> Option<Bounds> {
        match local {
            Some(b) if !x.is_animated() => Some(b.transformed(&x.at(Instant::default()).fwd)),
            _ => None,
        }
    }

    /// Works out the bounds again after the transformation changed (kept
    /// for transformed objects, whose box is costly to find).
    pub fn update_bounds(&mut self) {
        let cached = self
            .xform
            .as_ref()
            .map(|x| Self::transformed_bounds(x, self.local_bounds()));
        match (cached, &mut self.extra) {
            (None, None) => {}
            (None, Some(e)) => e.xform_bounds = None,
            (Some(b), Some(e)) => e.xform_bounds = Some(b),
            (Some(b), e @ None) => {
                *e = Some(Box::new(Extra {
                    textures: Vec::new(),
                    xform_bounds: Some(b),
                }))
            }
        }
    }

    /// Whether to test `bounds` before anything else: worth it where the
    /// contents cost more than a box test (transformed objects, CSG,
    /// instances and the costlier primitives), as rayshade's
    /// `checkbounds` does. Skipped for primitives as cheap as the box test
    /// itself, and for untransformed aggregates, whose hierarchy starts
    /// with that test.
    fn check_bounds(&self) -> bool {
        self.xform.is_some()
            || match &self.kind {
                ObjKind::Prim(p) => p.box_test_first(),
                ObjKind::Aggregate(_) => false,
                ObjKind::Csg(_) | ObjKind::Instance(_) => true,
            }
    }

    /// The object's textures, in the order they are applied.
    pub fn textures(&self) -> &[TextureInstance] {
        self.extra.as_deref().map_or(&[], |e| e.textures.as_slice())
    }

    /// Appends textures, applied after those already there.
    pub fn add_textures(&mut self, more: Vec<TextureInstance>) {
        if more.is_empty() {
            return;
        }
        self.extra
            .get_or_insert_with(Default::default)
            .textures
            .extend(more);
    }

    /// How deep the tree below this object goes (1 for a primitive).
    pub fn depth(&self) -> usize {
        match &self.kind {
            ObjKind::Prim(_) => 1,
            ObjKind::Aggregate(a) => a.parts.depth as usize,
            ObjKind::Csg(c) => c.depth(),
            ObjKind::Instance(inner) => 1 + inner.depth(),
        }
    }

    /// Whether the ray misses the object's bounds within the range, where
    /// the object tests them first (`check_bounds`).
    #[inline(always)]
    fn misses_bounds(&self, ray: &Ray, mindist: f64, maxdist: f64, stats: &mut TraceStats) -> bool {
        if self.check_bounds()
            && let Some(b) = &self.bounds()
        {
            stats.bv_tests += 1;
            return b.ray_interval(ray, mindist, maxdist).is_none();
        }
        false
    }

    /// The ray and distance range carried into the space of this object,
    /// transformed by `xform`, or `None` when the ray misses the object's
    /// bounds (tested first where that pays) or the transformation
    /// collapses it. (An untransformed object's space is its parent's: the
    /// walks use the parent's ray as it is, with no copy.)
    #[inline(always)]
    fn local_ray(
        &self,
        xform: &Xform,
        ray: &Ray,
        mindist: f64,
        maxdist: f64,
        stats: &mut TraceStats,
    ) -> Option<Local> {
        if self.misses_bounds(ray, mindist, maxdist, stats) {
            return None;
        }
        let t = xform.at(Instant::of(ray));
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
        self.xform.as_ref().map(|x| x.at(Instant::of(ray)))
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
            ObjKind::Aggregate(a) => a.children.iter().fold(a.packed_count() as u64, |n, c| {
                n.saturating_add(c.count_prims(named))
            }),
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
/// distances are not the nearest). The hierarchies are walked nearest
/// boxes first, so the occluder found is the one that order meets first.
pub fn occluded<'a>(
    obj: &'a Object,
    ray: &Ray,
    hits: &mut HitList<'a>,
    mindist: f64,
    maxdist: f64,
    stats: &mut TraceStats,
) -> bool {
    occluded_in::<false>(obj, ray, hits, mindist, maxdist, stats)
}

/// `occluded` with the hierarchies walked in whatever order is quickest
/// (`Bvh::traverse_any_order`). The answer is the nearest-first walk's:
/// the boxes are tested with the same arithmetic and each child's own test
/// is the same, and the only boxes this walk enters that the other may
/// skip are ones found to begin beyond `maxdist` (within the boxes'
/// padding), whose children's tests hit nothing within `maxdist` unless
/// by rounding. Which occluder is found first, and so what `hits` holds,
/// may differ; a caller uses this only where that cannot change what it
/// computes (see `Shader::shadowed`).
pub fn occluded_any_order<'a>(
    obj: &'a Object,
    ray: &Ray,
    hits: &mut HitList<'a>,
    mindist: f64,
    maxdist: f64,
    stats: &mut TraceStats,
) -> bool {
    occluded_in::<true>(obj, ray, hits, mindist, maxdist, stats)
}

fn occluded_in<'a, const ANY_ORDER: bool>(
    obj: &'a Object,
    ray: &Ray,
    hits: &mut HitList<'a>,
    mindist: f64,
    maxdist: f64,
    stats: &mut TraceStats,
) -> bool {
    let hit = match &obj.xform {
        // The object's space is the parent's: the ray and distances are
        // used as they are (as in `intersect_in`).
        None => {
            if obj.misses_bounds(ray, mindist, maxdist, stats) {
                return false;
            }
            occluded_kind::<ANY_ORDER>(obj, ray, hits, mindist, maxdist, stats)
        }
        Some(xform) => {
            let Some(Local {
                ray: newray,
                mindist: nmin,
                maxdist: nmax,
                ..
            }) = obj.local_ray(xform, ray, mindist, maxdist, stats)
            else {
                return false;
            };
            occluded_kind::<ANY_ORDER>(obj, &newray, hits, nmin, nmax, stats)
        }
    };
    if hit {
        hits.push(obj);
    }
    hit
}

/// `occluded` on what `obj` holds, with the ray and distances in the
/// object's space: on a hit, records the path below `obj`.
#[inline(always)]
fn occluded_kind<'a, const ANY_ORDER: bool>(
    obj: &'a Object,
    ray: &Ray,
    hits: &mut HitList<'a>,
    mindist: f64,
    mut maxdist: f64,
    stats: &mut TraceStats,
) -> bool {
    match &obj.kind {
        ObjKind::Prim(p) => prim_hit(p, ray, mindist, maxdist, hits, stats).is_some(),
        ObjKind::Aggregate(a) => a.occluded::<ANY_ORDER>(ray, hits, mindist, maxdist, stats),
        // Whether a CSG solid is there takes its full classification.
        ObjKind::Csg(c) => c.intersect(ray, hits, mindist, &mut maxdist, stats),
        ObjKind::Instance(o) => occluded_in::<ANY_ORDER>(o, ray, hits, mindist, maxdist, stats),
    }
}

/// Whether any object of the tree has a transformation (packed primitives
/// never do). Without one, an occluder's shadow-cache test is its own test
/// on the very ray the walk gives it (see `shade::cache`).
pub fn any_transformed(obj: &Object) -> bool {
    any_in_tree(obj, &|o| o.xform.is_some(), &|_| false)
}

/// Whether any object of the tree has a surface that lets light through
/// (checked before texturing, as rayshade's shadows do). When none does,
/// shadow rays can stop at the first hit.
pub fn any_transparent(obj: &Object) -> bool {
    any_in_tree(
        obj,
        &|o| {
            o.surf
                .as_ref()
                .is_some_and(|s| s.transp >= crate::math::EPSILON)
        },
        &Packed::any_transparent,
    )
}

/// Whether `found` holds for any object of the tree, or `found_packed` for
/// any aggregate's packed primitives; an object instanced many times is
/// looked at once.
fn any_in_tree(
    obj: &Object,
    found: &dyn Fn(&Object) -> bool,
    found_packed: &dyn Fn(&Packed) -> bool,
) -> bool {
    fn walk(
        o: &Object,
        found: &dyn Fn(&Object) -> bool,
        found_packed: &dyn Fn(&Packed) -> bool,
        seen: &mut std::collections::HashSet<*const Object>,
    ) -> bool {
        if found(o) {
            return true;
        }
        let below = |c: &Object, seen: &mut _| walk(c, found, found_packed, seen);
        match &o.kind {
            ObjKind::Prim(_) => false,
            ObjKind::Aggregate(a) => {
                found_packed(&a.parts.packed) || a.children.iter().any(|c| below(c, seen))
            }
            ObjKind::Csg(c) => below(&c.a, seen) || below(&c.b, seen),
            ObjKind::Instance(inner) => seen.insert(Arc::as_ptr(inner)) && below(inner, seen),
        }
    }
    walk(
        obj,
        found,
        found_packed,
        &mut std::collections::HashSet::new(),
    )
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
    intersect_in(obj, ray, hits, mindist, maxdist, stats, &mut NoFirstHit)
}

/// `intersect`, also giving the first hit it found on the way to the
/// nearest (`None` when it found none).
///
/// That first hit is the one `occluded` finds, with the same path: both
/// walk the tree in the same order (nearest boxes first), with the same
/// tests on the same distances until a primitive, a packed primitive or a
/// CSG object first reports a hit (only then does `intersect` lower its
/// `maxdist`), and the hit path is then that leaf's, with the objects the
/// walk is inside of above it. A shadow ray that must know whether what
/// `occluded` finds lets light through, and then needs the nearest hit,
/// gets both from one walk.
pub fn intersect_noting_first<'a>(
    obj: &'a Object,
    ray: &Ray,
    hits: &mut HitList<'a>,
    first: &mut HitList<'a>,
    mindist: f64,
    maxdist: &mut f64,
    stats: &mut TraceStats,
) -> bool {
    let mut noting = FirstHitList {
        hits: first,
        noted: false,
    };
    intersect_in(obj, ray, hits, mindist, maxdist, stats, &mut noting)
}

/// What `intersect_in` tells of the first hit it finds.
trait FirstHit<'a> {
    /// Whether a first hit is still to be noted.
    fn is_open(&self) -> bool;
    /// A leaf's hit, its path from the leaf up in `hits`: noted if it is
    /// the first.
    fn note_leaf(&mut self, hits: &HitList<'a>);
    /// An object above the first hit's leaf, on the way up.
    fn push(&mut self, obj: &'a Object);
}

/// For the plain walk: nothing noted (compiled away).
struct NoFirstHit;

impl<'a> FirstHit<'a> for NoFirstHit {
    #[inline(always)]
    fn is_open(&self) -> bool {
        false
    }
    #[inline(always)]
    fn note_leaf(&mut self, _: &HitList<'a>) {}
    #[inline(always)]
    fn push(&mut self, _: &'a Object) {}
}

/// The first hit's path, once `noted`.
struct FirstHitList<'b, 'a> {
    hits: &'b mut HitList<'a>,
    noted: bool,
}

impl<'a> FirstHit<'a> for FirstHitList<'_, 'a> {
    fn is_open(&self) -> bool {
        !self.noted
    }
    fn note_leaf(&mut self, hits: &HitList<'a>) {
        if !self.noted {
            self.hits.assign(hits);
            self.noted = true;
        }
    }
    fn push(&mut self, obj: &'a Object) {
        if self.noted {
            self.hits.push(obj);
        }
    }
}

fn intersect_in<'a>(
    obj: &'a Object,
    ray: &Ray,
    hits: &mut HitList<'a>,
    mindist: f64,
    maxdist: &mut f64,
    stats: &mut TraceStats,
    first: &mut impl FirstHit<'a>,
) -> bool {
    // Whether the first hit is noted below this object, which is then on
    // its path.
    let open = first.is_open();
    let hit = match &obj.xform {
        // The object's space is the parent's: the ray and distances are
        // used as they are, with no copy of the ray and no division of the
        // distance found by a factor of 1 (a division every eye ray would
        // wait for). Deciding this before the bounds test also lets the
        // compiler carry what that test learnt of the object's kind into
        // `intersect_kind`'s dispatch: one `local_ray` for both cases
        // measured 0.4% more instructions on tetra.
        None => {
            if obj.misses_bounds(ray, mindist, *maxdist, stats) {
                return false;
            }
            let mut nmax = *maxdist;
            let hit = intersect_kind(obj, ray, hits, mindist, &mut nmax, stats, first);
            if hit {
                *maxdist = nmax;
            }
            hit
        }
        Some(xform) => {
            let Some(Local {
                ray: newray,
                mindist: nmin,
                maxdist: mut nmax,
                distfact,
            }) = obj.local_ray(xform, ray, mindist, *maxdist, stats)
            else {
                return false;
            };
            let hit = intersect_kind(obj, &newray, hits, nmin, &mut nmax, stats, first);
            if hit {
                *maxdist = nmax / distfact;
            }
            hit
        }
    };
    if !hit {
        return false;
    }
    hits.push(obj);
    if open && !first.is_open() {
        first.push(obj);
    }
    true
}

/// `intersect` on what `obj` holds, with the ray in the object's space:
/// on a hit closer than `*maxdist`, records the path below `obj` (and
/// notes it in `first` if it is the first hit), sets `*maxdist` to the
/// hit's distance in that space and returns true.
#[inline(always)]
fn intersect_kind<'a>(
    obj: &'a Object,
    ray: &Ray,
    hits: &mut HitList<'a>,
    mindist: f64,
    maxdist: &mut f64,
    stats: &mut TraceStats,
    first: &mut impl FirstHit<'a>,
) -> bool {
    match &obj.kind {
        ObjKind::Prim(p) => match prim_hit(p, ray, mindist, *maxdist, hits, stats) {
            Some(d) => {
                first.note_leaf(hits);
                *maxdist = d;
                true
            }
            None => false,
        },
        ObjKind::Aggregate(a) => a.intersect(ray, hits, mindist, maxdist, stats, first),
        ObjKind::Csg(c) => {
            let hit = c.intersect(ray, hits, mindist, maxdist, stats);
            if hit {
                first.note_leaf(hits);
            }
            hit
        }
        ObjKind::Instance(o) => intersect_in(o, ray, hits, mindist, maxdist, stats, first),
    }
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
                let prim = hits.prim();
                let Prim::Sphere(s) = &*prim else {
                    panic!("the path starts at the sphere hit")
                };
                assert!((s.bounds().centroid() - p).length() < 0.3 + 1e-9);
            }
        }
    }

    /// Ten spheres and cylinders, none transformed, alone and all of them
    /// (120) in an aggregate; and 3,000 rays among them, each with a far
    /// limit. Drawn from `seed`.
    fn untransformed_objects_and_rays(seed: u32) -> (Vec<Object>, Vec<(Ray, f64)>) {
        let mut rng = crate::random::Drand48::new(seed);
        let mut r = move || rng.next_f64() * 4.0 - 2.0;
        let mut prims = Vec::new();
        for _ in 0..60 {
            let c = vec3(r(), r(), r());
            prims.push(Prim::Sphere(Sphere::new(0.2 + r().abs() * 0.2, c).unwrap()));
            let cyl = crate::geom::Cylinder::new(0.1 + r().abs() * 0.1, c, vec3(r(), r(), r()));
            prims.extend(cyl.ok().map(|c| Prim::Cylinder(Box::new(c))));
        }
        let objects = || prims.iter().map(|p| Object::new(ObjKind::Prim(p.clone())));
        let mut tested: Vec<Object> = objects().take(10).collect();
        tested.push(Object::new(ObjKind::Aggregate(Aggregate::new(
            objects().collect(),
        ))));
        let rays = (0..3000)
            .map(|_| {
                let pos = vec3(r(), r(), r()) * 2.0;
                let ray = Ray::new(pos, (vec3(r(), r(), r()) * 0.5 - pos).normalized(), 0.0);
                (ray, r().abs() * 4.0 + 0.5)
            })
            .collect();
        (tested, rays)
    }

    /// Untransformed objects are intersected with the parent's ray as it
    /// is: they find what the general path (a copy of the ray, the
    /// distance divided by a factor of 1) finds, bit for bit, with the same
    /// path and counts, and leave `maxdist` alone when they miss.
    #[test]
    fn untransformed_objects_intersect_as_the_general_path_does() {
        let general = |obj: &Object, ray: &Ray, maxdist: &mut f64, stats: &mut TraceStats| {
            let mut hits = HitList::new();
            if obj.misses_bounds(ray, EPSILON, *maxdist, stats) {
                return (false, 0);
            }
            let (copy, distfact) = (*ray, 1.0);
            let mut nmax = *maxdist;
            if !intersect_kind(
                obj,
                &copy,
                &mut hits,
                EPSILON,
                &mut nmax,
                stats,
                &mut NoFirstHit,
            ) {
                return (false, 0);
            }
            hits.push(obj);
            *maxdist = nmax / distfact;
            (true, hits.len())
        };
        let (tested, rays) = untransformed_objects_and_rays(5);
        let (mut hits_seen, mut misses_seen) = (0, 0);
        for (ray, far) in rays {
            for obj in &tested {
                let (mut want_max, mut got_max) = (far, far);
                let (mut want_stats, mut got_stats) =
                    (TraceStats::default(), TraceStats::default());
                let want = general(obj, &ray, &mut want_max, &mut want_stats);
                let mut hits = HitList::new();
                let got = intersect(obj, &ray, &mut hits, EPSILON, &mut got_max, &mut got_stats);
                let got = (got, if got { hits.len() } else { 0 });
                assert_eq!(got, want, "{ray:?}");
                assert_eq!(got_max.to_bits(), want_max.to_bits(), "{ray:?}");
                assert_eq!(got_stats, want_stats, "{ray:?}");
                if got.0 {
                    hits_seen += 1;
                } else {
                    misses_seen += 1;
                }
            }
        }
        assert!(
            hits_seen > 1000 && misses_seen > 1000,
            "{hits_seen} {misses_seen}"
        );
    }

    /// Untransformed objects are tested for shadows with the parent's ray
    /// as it is: both walk orders answer as the general path (a copy of
    /// the ray) does, with the same path (bit for bit) and counts.
    #[test]
    fn untransformed_objects_occlude_as_the_general_path_does() {
        fn general<'a, const ANY_ORDER: bool>(
            obj: &'a Object,
            ray: &Ray,
            hits: &mut HitList<'a>,
            maxdist: f64,
            stats: &mut TraceStats,
        ) -> bool {
            if obj.misses_bounds(ray, EPSILON, maxdist, stats) {
                return false;
            }
            let copy = *ray;
            let hit = occluded_kind::<ANY_ORDER>(obj, &copy, hits, EPSILON, maxdist, stats);
            if hit {
                hits.push(obj);
            }
            hit
        }
        let (tested, rays) = untransformed_objects_and_rays(7);
        let (mut hits_seen, mut misses_seen) = (0, 0);
        for (ray, far) in rays {
            for obj in &tested {
                for any_order in [false, true] {
                    let (mut want_stats, mut got_stats) =
                        (TraceStats::default(), TraceStats::default());
                    let (mut want_hits, mut got_hits) = (HitList::new(), HitList::new());
                    let (want, got) = if any_order {
                        (
                            general::<true>(obj, &ray, &mut want_hits, far, &mut want_stats),
                            occluded_any_order(
                                obj,
                                &ray,
                                &mut got_hits,
                                EPSILON,
                                far,
                                &mut got_stats,
                            ),
                        )
                    } else {
                        (
                            general::<false>(obj, &ray, &mut want_hits, far, &mut want_stats),
                            occluded(obj, &ray, &mut got_hits, EPSILON, far, &mut got_stats),
                        )
                    };
                    assert_eq!(got, want, "{ray:?}");
                    assert_eq!(got_stats, want_stats, "{ray:?}");
                    if got {
                        assert_eq!(path_key(&got_hits), path_key(&want_hits), "{ray:?}");
                        hits_seen += 1;
                    } else {
                        misses_seen += 1;
                    }
                }
            }
        }
        assert!(
            hits_seen > 1000 && misses_seen > 1000,
            "{hits_seen} {misses_seen}"
        );
    }

    /// An object is what a parsed scene holds per primitive until its
    /// aggregate packs them: its size sets the parse's share of the peak
    /// memory of a large mesh.
    #[test]
    fn objects_stay_small() {
        use std::mem::size_of;
        assert!(size_of::<Prim>() <= 88, "{}", size_of::<Prim>());
        assert!(size_of::<Object>() <= 120, "{}", size_of::<Object>());
    }

    /// A packed aggregate finds what the same children kept as objects
    /// find, bit for bit: distances, the surface and normal shaded, the
    /// path's length, and shadow tests, over spheres, flat and Phong
    /// triangles and polygons of three and four vertices with repeated
    /// vertices and several surfaces, mixed with objects that stay objects
    /// (transformed, a plane).
    #[test]
    fn packed_aggregate_matches_objects() {
        use crate::geom::{Plane, Polygon, Triangle};
        use crate::math::Vec3;
        use crate::model::xform::XformStep;
        let mut rng = crate::random::Drand48::new(11);
        let mut r = move || rng.next_f64() * 2.0 - 1.0;
        let surfs: Vec<Arc<Surface>> = (0..3)
            .map(|i| {
                let mut s = Surface::fallback();
                s.diff = crate::math::rgb(0.1 * i as f64, 0.5, 0.5);
                Arc::new(s)
            })
            .collect();
        let grid = |i: usize, j: usize| vec3(i as f64 * 0.5 - 4.0, j as f64 * 0.5 - 4.0, 0.0);
        let mut specs = Vec::new();
        for k in 0..400 {
            let (i, j) = (k % 16, k / 16);
            let z = |v: Vec3| vec3(v.x, v.y, ((v.x * 3.1).sin() + (v.y * 1.7).cos()) * 0.3);
            let (a, b, c) = (z(grid(i, j)), z(grid(i + 1, j)), z(grid(i, j + 1)));
            specs.push((k, a, b, c, vec3(r(), r(), r())));
        }
        let make = |specs: &Vec<(usize, Vec3, Vec3, Vec3, Vec3)>| {
            let mut out = Vec::new();
            for &(k, a, b, c, q) in specs {
                let prim = match k % 5 {
                    0 => Prim::Sphere(Sphere::new(0.2, q * 4.0).unwrap()),
                    1 => Prim::Triangle(
                        Triangle::phong([a, b, c], [vec3(q.x, q.y, 1.0); 3], false).unwrap(),
                    ),
                    2 => Prim::Polygon(Polygon::new(&[a, b, c], k % 7 == 0).unwrap()),
                    3 => {
                        let d = vec3(b.x, c.y, (a.z + b.z + c.z) / 3.0);
                        Prim::Polygon(Polygon::new(&[a, b, d, c], k % 7 == 0).unwrap())
                    }
                    _ => Prim::Triangle(Triangle::flat(a, b, c, k % 7 == 0).unwrap()),
                };
                let mut o = Object::new(ObjKind::Prim(prim));
                o.surf = (k % 4 != 3).then(|| Arc::clone(&surfs[k % 3]));
                if k % 50 == 7 {
                    let t =
                        XformStep::Translate([0.5, 0.0, 0.25].map(crate::model::expr::Expr::Num));
                    o.xform = Some(Box::new(Xform::new(vec![t]).unwrap()));
                    o.update_bounds();
                }
                out.push(o);
            }
            let plane = Plane::new(vec3(0.0, 0.0, -2.0), vec3(0.0, 0.0, 1.0)).unwrap();
            out.push(Object::new(ObjKind::Prim(Prim::Plane(plane))));
            out
        };
        let packed = Object::new(ObjKind::Aggregate(Aggregate::build(make(&specs), true)));
        let plain = Object::new(ObjKind::Aggregate(Aggregate::build(make(&specs), false)));
        let ObjKind::Aggregate(a) = &packed.kind else {
            unreachable!()
        };
        assert!(a.packed_count() > 350 && a.children.len() < 20);
        assert_eq!(packed.prim_count(), plain.prim_count());
        assert_eq!(packed.bounds(), plain.bounds());
        let mut stats = TraceStats::default();
        let mut hits_seen = 0;
        for _ in 0..3000 {
            let from = vec3(r() * 6.0, r() * 6.0, 3.0 + r());
            let ray = Ray::new(
                from,
                (vec3(r() * 5.0, r() * 5.0, -1.0) - from).normalized(),
                0.0,
            );
            let mut results = Vec::new();
            for world in [&packed, &plain] {
                let mut hits = HitList::new();
                let mut maxdist = crate::math::FAR_AWAY;
                let hit = intersect(
                    world,
                    &ray,
                    &mut hits,
                    crate::math::EPSILON,
                    &mut maxdist,
                    &mut stats,
                );
                let shaded = hit.then(|| {
                    let pos = hits.ray.at(hits.dist);
                    let surf = (0..hits.len())
                        .find_map(|i| hits.node(i).surf())
                        .map(|s| s.diff);
                    (
                        hits.len(),
                        hits.dist.to_bits(),
                        hits.prim().normal(pos),
                        surf,
                        hits.entering(),
                    )
                });
                let mut shadow = HitList::new();
                let blocked = occluded(
                    world,
                    &ray,
                    &mut shadow,
                    crate::math::EPSILON,
                    50.0,
                    &mut stats,
                );
                results.push((maxdist.to_bits(), shaded, blocked));
            }
            hits_seen += usize::from(results[0].1.is_some());
            assert_eq!(results[0], results[1], "{ray:?}");
        }
        assert!(hits_seen > 1000);
    }

    /// Everything a hit path records, for comparing two bit for bit: each
    /// level's object (by address) or packed primitive, and the
    /// primitive-space ray, distances and CSG's enter/exit decision.
    fn path_key(h: &HitList) -> Vec<[u64; 2]> {
        let mut key: Vec<[u64; 2]> = h
            .nodes()
            .map(|n| match n {
                HitNode::Object(o) => [0, o as *const Object as u64],
                HitNode::Packed(p) => [p.packed as *const Packed as u64, u64::from(p.handle)],
            })
            .collect();
        let r = &h.ray;
        for v in [
            r.pos.x, r.pos.y, r.pos.z, r.dir.x, r.dir.y, r.dir.z, h.mindist, h.dist,
        ] {
            key.push([1, v.to_bits()]);
        }
        key.push([2, h.enter as u64]);
        key
    }

    /// The first hit `intersect_noting_first` notes is the very hit
    /// `occluded` finds, path and all, and its nearest hit is
    /// `intersect`'s, over a world of packed primitives, nested lists,
    /// transformed objects, CSG, instances and a plane (unbounded), for
    /// rays from many places, short and long.
    #[test]
    fn first_hit_noted_is_the_occluded_hit() {
        use crate::geom::{Plane, Triangle};
        use crate::model::expr::Expr;
        use crate::model::xform::XformStep;
        use csg::{Csg, CsgOp};
        let mut rng = crate::random::Drand48::new(7);
        let mut r = move || rng.next_f64() * 2.0 - 1.0;
        let sphere = |rad: f64, c: Vec3| {
            Object::new(ObjKind::Prim(Prim::Sphere(Sphere::new(rad, c).unwrap())))
        };
        let moved = |mut o: Object, step: XformStep| {
            o.xform = Some(Box::new(Xform::new(vec![step]).unwrap()));
            o.update_bounds();
            o
        };
        let num3 = |v: [f64; 3]| v.map(Expr::Num);
        let mut world = Vec::new();
        // Packed: enough plain spheres and triangles.
        for k in 0..120 {
            let c = vec3(r() * 5.0, r() * 5.0, r() * 2.0);
            world.push(if k % 2 == 0 {
                sphere(0.2 + 0.3 * r().abs(), c)
            } else {
                let t = Triangle::flat(c, c + vec3(0.8, r(), 0.2), c + vec3(r(), 0.8, -0.3), false);
                Object::new(ObjKind::Prim(Prim::Triangle(t.unwrap())))
            });
        }
        // A small nested list, kept as objects.
        let nested: Vec<Object> = (0..6)
            .map(|i| sphere(0.4, vec3(i as f64 - 3.0, 0.0, 1.5)))
            .collect();
        world.push(Object::new(ObjKind::Aggregate(Aggregate::new(nested))));
        // Transformed spheres and a scaled list.
        for i in 0..5 {
            let s = sphere(0.5, vec3(0.0, 0.0, 0.0));
            world.push(moved(
                s,
                XformStep::Translate(num3([i as f64 - 2.0, 2.0, -1.0])),
            ));
        }
        let list: Vec<Object> = (0..20)
            .map(|i| sphere(0.2, vec3(i as f64 * 0.2 - 2.0, -1.0, 0.0)))
            .collect();
        let list = Object::new(ObjKind::Aggregate(Aggregate::new(list)));
        world.push(moved(list, XformStep::Scale(num3([1.5, 0.7, 1.2]))));
        // CSG: a sphere with a bite out of it, and a union.
        for (op, x) in [
            (CsgOp::Difference, -3.0),
            (CsgOp::Union, 3.0),
            (CsgOp::Intersect, 0.0),
        ] {
            let c = Csg::new(
                op,
                sphere(1.0, vec3(x, -3.0, 0.5)),
                sphere(0.8, vec3(x + 0.6, -3.0, 0.9)),
            );
            world.push(Object::new(ObjKind::Csg(Box::new(c))));
        }
        // Two instances of one named list, one of them moved.
        let named: Vec<Object> = (0..3)
            .map(|i| sphere(0.3, vec3(0.0, i as f64 * 0.5, 0.0)))
            .collect();
        let named = Arc::new(Object::new(ObjKind::Aggregate(Aggregate::new(named))));
        world.push(Object::new(ObjKind::Instance(Arc::clone(&named))));
        let inst = Object::new(ObjKind::Instance(named));
        world.push(moved(inst, XformStep::Translate(num3([3.5, 3.5, 0.0]))));
        let plane = Plane::new(vec3(0.0, 0.0, -2.0), vec3(0.0, 0.0, 1.0)).unwrap();
        world.push(Object::new(ObjKind::Prim(Prim::Plane(plane))));
        let world = Object::new(ObjKind::Aggregate(Aggregate::new(world)));
        let mut stats = TraceStats::default();
        let (mut hits_seen, mut differ) = (0, 0);
        let mut first = HitList::new();
        for k in 0..6000 {
            let from = vec3(r() * 7.0, r() * 7.0, r() * 4.0);
            let dir = vec3(r(), r(), r() * 0.6).normalized();
            let ray = Ray::new(from, dir, 0.0);
            let maxdist = if k % 3 == 0 {
                FAR_AWAY
            } else {
                2.0 + 10.0 * r().abs()
            };
            let mut shadow = HitList::new();
            let blocked = occluded(&world, &ray, &mut shadow, EPSILON, maxdist, &mut stats);
            let mut hits = HitList::new();
            let mut nearest = maxdist;
            // `first` keeps the last ray's path until a first hit is
            // noted, which must replace all of it.
            let noted = intersect_noting_first(
                &world,
                &ray,
                &mut hits,
                &mut first,
                EPSILON,
                &mut nearest,
                &mut stats,
            );
            assert_eq!(noted, blocked, "{ray:?}");
            let mut plain = HitList::new();
            let mut plain_dist = maxdist;
            let hit = intersect(
                &world,
                &ray,
                &mut plain,
                EPSILON,
                &mut plain_dist,
                &mut stats,
            );
            assert_eq!(hit, blocked, "{ray:?}");
            assert_eq!(nearest.to_bits(), plain_dist.to_bits(), "{ray:?}");
            if noted {
                hits_seen += 1;
                assert_eq!(path_key(&first), path_key(&shadow), "{ray:?}");
                assert_eq!(path_key(&hits), path_key(&plain), "{ray:?}");
                differ += usize::from(path_key(&first) != path_key(&hits));
            }
        }
        // Many rays meet something, and for some the first hit found is
        // not the nearest, so the two paths are told apart.
        assert!(
            hits_seen > 2000 && differ > 100,
            "{hits_seen} hits, {differ} first not nearest"
        );
    }

    /// Children pushed one by one into a `ChildList` make the aggregate
    /// `Aggregate::new` makes of them all: the same objects kept, the same
    /// packed primitives and the same hierarchy, so the same hits.
    #[test]
    fn child_list_makes_the_same_aggregate() {
        use crate::geom::Triangle;
        let make = |k: usize| {
            let f = k as f64;
            let prim = if k.is_multiple_of(3) {
                Prim::Sphere(
                    Sphere::new(0.3, vec3(f.sin() * 4.0, f.cos() * 4.0, f * 0.01)).unwrap(),
                )
            } else {
                let a = vec3(f * 0.1, (f * 0.7).sin(), 0.0);
                Prim::Triangle(
                    Triangle::flat(a, a + vec3(0.5, 0.0, 0.1), a + vec3(0.0, 0.5, 0.2), false)
                        .unwrap(),
                )
            };
            let mut o = Object::new(ObjKind::Prim(prim));
            if k % 40 == 5 {
                o.name = Some("kept".into());
            }
            o
        };
        for n in [3usize, 15, 16, 17, 200] {
            let whole = Aggregate::new((0..n).map(make).collect());
            let mut list = ChildList::new();
            for k in 0..n {
                list.push(make(k));
            }
            assert_eq!(list.len(), n);
            let pushed = list.into_aggregate();
            assert_eq!(pushed.children.len(), whole.children.len());
            assert_eq!(pushed.packed_count(), whole.packed_count());
            assert_eq!(
                pushed.parts.bvh.items_for_tests(),
                whole.parts.bvh.items_for_tests()
            );
            let (a, b) = (
                Object::new(ObjKind::Aggregate(pushed)),
                Object::new(ObjKind::Aggregate(whole)),
            );
            for k in 0..200 {
                let f = k as f64;
                let from = vec3(20.0 * (f * 0.3).cos(), 20.0 * (f * 0.3).sin(), 1.0);
                let ray = Ray::new(from, (vec3(f * 0.05, 0.0, 0.0) - from).normalized(), 0.0);
                let hit = |o: &Object| {
                    let mut hits = HitList::new();
                    let mut d = FAR_AWAY;
                    intersect(
                        o,
                        &ray,
                        &mut hits,
                        EPSILON,
                        &mut d,
                        &mut TraceStats::default(),
                    )
                    .then(|| (d.to_bits(), hits.len()))
                };
                assert_eq!(hit(&a), hit(&b));
            }
        }
    }
}
