//! The plain primitives of a large aggregate, stored by kind.
//!
//! A flat list of a million triangles is mostly plain primitives: no
//! transformation, no texture, no name, only a surface (usually one for
//! all). Kept as `Object`s, each would carry the object's fields and the
//! largest primitive's size. Here they are stored compactly instead: each
//! triangle as its vertices' indices into a table where a vertex the file
//! repeats is stored once, with its surface as an index into a table of
//! the distinct surfaces, and the frame its test reads (normal, plane
//! constant, scale) beside it; each sphere, disc and cylinder as it is,
//! with its surface index; each polygon of three or four vertices (SPD's
//! meshes) as what its test reads (plane, inside test, projected
//! vertices) inline, with its vertices' indices into the same table.
//!
//! The frames are worked out once the hierarchy is built, when the store
//! is put in its order (`Packed::reorder_for`), from the stored vertices,
//! by the triangle's own code: while a scene is parsed, and its hierarchy
//! built, a triangle takes 16 bytes rather than 56.
//!
//! Every test is the primitive's own (`geom::triangle::hit`,
//! `Sphere::intersect`, `PolyView::intersect`...) on exactly the values the primitive would have
//! used, after the box test where the primitive's object would have made
//! one (`Prim::box_test_first`), so hits are bit for bit those of the
//! objects. Shading asks for the primitive as a `Prim`, which
//! `PackedRef::prim` reassembles from the same values.

use std::hash::Hasher;
use std::sync::Arc;

use rayon::prelude::*;

use super::{ObjKind, Object, TraceStats};
use crate::fasthash::{FastMap, WordHasher};
use crate::geom::poly::{self, InsideTest};
use crate::geom::triangle::{self, Axis, Frame, Smooth};
use crate::geom::{Cylinder, Disc, PolyView, Polygon, Prim, Sphere, Triangle};
use crate::math::{Bounds, Ray, Vec3};
use crate::model::surface::Surface;

/// The kinds of primitive a store holds, in the order its handles count
/// through them (flat triangles first, from 0): the one place that order
/// is decided. A handle is its kind's number in the top `KIND_BITS` bits
/// and the primitive's index among that kind's below (`handle`), so that
/// handles keep that order and the kind is read off with a shift.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum Kind {
    #[default]
    Flat,
    /// Phong triangles, with their vertex data in `Packed::smooth`.
    Smooth,
    Sphere,
    Disc,
    Cylinder,
    /// Polygons of three vertices, then of four.
    Poly3,
    Poly4,
}

const KINDS: usize = 7;

impl Kind {
    const ALL: [Kind; KINDS] = [
        Kind::Flat,
        Kind::Smooth,
        Kind::Sphere,
        Kind::Disc,
        Kind::Cylinder,
        Kind::Poly3,
        Kind::Poly4,
    ];
}

/// The bits of a handle that hold its kind: enough for `KINDS`.
const KIND_BITS: u32 = 3;
const INDEX_BITS: u32 = 32 - KIND_BITS;
const INDEX_MASK: u32 = (1 << INDEX_BITS) - 1;

/// Primitives of one kind a store holds at most (2^29, 536,870,912), so
/// that each index fits below its handle's kind; a store that is full for
/// a kind leaves further primitives of that kind as objects.
const MAX_PER_KIND: usize = 1 << INDEX_BITS;

/// The handle of the `i`th primitive of `kind`.
#[inline(always)]
fn handle(kind: Kind, i: u32) -> u32 {
    debug_assert!((i as usize) < MAX_PER_KIND);
    (kind as u32) << INDEX_BITS | i
}

/// The kind and index `handle` was made of.
#[inline(always)]
fn kind_and_index(h: u32) -> (Kind, u32) {
    // A match rather than a look-up in `Kind::ALL`: inlined, it folds into
    // the caller's own match on the kind.
    let kind = match h >> INDEX_BITS {
        0 => Kind::Flat,
        1 => Kind::Smooth,
        2 => Kind::Sphere,
        3 => Kind::Disc,
        4 => Kind::Cylinder,
        5 => Kind::Poly3,
        6 => Kind::Poly4,
        _ => unreachable!("no kind is numbered 7"),
    };
    (kind, h & INDEX_MASK)
}

/// A triangle's vertex indices into `Packed::verts`; `meta` holds the
/// surface index (low 29 bits), the dominant axis (2 bits) and rayshade's
/// -f flag (top bit). All that is kept of a triangle while its list is
/// read.
#[derive(Clone, Copy, Debug)]
struct TriVerts {
    v: [u32; 3],
    meta: u32,
}

/// A stored triangle: the frame its test reads first, then its vertices.
#[derive(Clone, Copy, Debug)]
struct PackedTri {
    frame: Frame,
    at: TriVerts,
}

const SURF_BITS: u32 = 29;
const SURF_MASK: u32 = (1 << SURF_BITS) - 1;

/// A stored polygon of `N` vertices: what its test reads (`PolyView`),
/// inline, then its vertices' indices into `Packed::verts` and its surface
/// index. 104 bytes for a triangle, 120 for a quadrilateral, where as an
/// object it took the object and its two heap blocks. (The inside test
/// kept in spare bits of the surface index instead saved a triangle 8
/// bytes, but decoding it cost about 4 instructions a test.)
#[derive(Clone, Copy, Debug)]
struct PackedPoly<const N: usize> {
    norm: Vec3,
    d: f64,
    proj: [(f64, f64); N],
    v: [u32; N],
    surf: u32,
    test: InsideTest,
}

impl<const N: usize> PackedPoly<N> {
    #[inline(always)]
    fn view(&self) -> PolyView<'_> {
        PolyView::small(&self.norm, self.d, self.test, &self.proj)
    }
}

impl TriVerts {
    #[inline(always)]
    fn axis(&self) -> Axis {
        Axis::from_index(((self.meta >> SURF_BITS) & 3) as usize)
    }
    fn flip(&self) -> bool {
        self.meta >> 31 != 0
    }
    fn surf(&self) -> u32 {
        self.meta & SURF_MASK
    }
}

/// Where each distinct vertex is in a vertex list, found by its bit
/// pattern: an open-addressing table of the vertices' numbers, with
/// beside it a byte of each one's hash. A probe compares the byte and
/// reads the vertex in the list only when they agree, so that a look-up
/// costs the two cache lines of its slot (asked for together) rather
/// than one more per vertex probed past. A map from the coordinates to
/// the number would hold each vertex a second time: for a million
/// triangles' half a million vertices, 33 MB where this takes 5.
///
/// In front of the table, a small direct-mapped cache of the numbers of
/// recently seen vertices, checked against the list by bit pattern: a
/// mesh writes each vertex in several triangles close together in the
/// file, and once the table outgrows the processor's cache each look-up
/// there costs a miss. A cached number is only ever one the table gave
/// for the same bit pattern, so the numbering is the table's alone.
#[derive(Debug, Default)]
struct VertexIndex {
    /// Vertex numbers, each at its hash or past it, `NO_VERTEX` where
    /// none; a power of two long.
    slots: Vec<u32>,
    /// Beside each slot, a byte of its vertex's hash (`Hash::tag`).
    tags: Vec<u8>,
    len: usize,
    /// Vertex numbers, each at its hash, `NO_VERTEX` where none: as
    /// long as the table up to `RECENT_LEN` (a power of two), so that the
    /// many small lists of a scene do not each make 64 KB of it.
    recent: Vec<u32>,
}

/// No vertex number is this (`PackBuilder::has_room`): it marks empty
/// slots.
const NO_VERTEX: u32 = u32::MAX;

/// A vertex's hash: where its slot is looked for from, and the byte kept
/// beside it.
#[derive(Clone, Copy)]
struct Hash {
    at: u32,
    tag: u8,
}

/// Entries of the cache of recent vertices at most: a few rows of a large
/// mesh, small enough (64 KB) to stay in the processor's cache.
const RECENT_LEN: usize = 1 << 14;

/// Asks the processor to start loading the cache line of `at`, which is
/// read soon: the look-ups of a triangle's three vertices then wait for
/// memory once, together, rather than one after the other.
#[inline(always)]
fn prefetch<T>(at: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing and cannot fault; SSE is part of
    // x86-64.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            (at as *const T).cast::<i8>(),
        );
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = at;
}

impl VertexIndex {
    fn key(p: &Vec3) -> [u64; 3] {
        [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
    }

    fn hash(key: &[u64; 3]) -> Hash {
        let mut h = WordHasher::default();
        for &k in key {
            h.write_u64(k);
        }
        // The multiply leaves its best bits at the top; the tag is from
        // bits the place does not use.
        let h = h.finish();
        Hash {
            at: (h >> 32) as u32,
            tag: (h >> 24) as u8,
        }
    }

    /// The slot of the vertex `key` (hashed `hash`), or the empty slot
    /// where it would go.
    #[inline(always)]
    fn find(&self, verts: &[Vec3], key: &[u64; 3], hash: Hash) -> usize {
        let mask = self.slots.len() - 1;
        let mut i = hash.at as usize & mask;
        loop {
            let v = self.slots[i];
            if v == NO_VERTEX || (self.tags[i] == hash.tag && Self::key(&verts[v as usize]) == *key)
            {
                return i;
            }
            i = (i + 1) & mask;
        }
    }

    /// Room for `n` vertices without growing: at most half the slots used.
    fn reserve(&mut self, verts: &[Vec3], n: usize) {
        let want = (2 * n).next_power_of_two().max(16);
        if want > self.slots.len() {
            self.slots = vec![NO_VERTEX; want];
            self.tags = vec![0; want];
            for (k, p) in verts.iter().enumerate().take(self.len) {
                let hash = Self::hash(&Self::key(p));
                // The vertices are distinct: each goes to the first empty slot.
                let mut i = hash.at as usize & (want - 1);
                while self.slots[i] != NO_VERTEX {
                    i = (i + 1) & (want - 1);
                }
                self.slots[i] = k as u32;
                self.tags[i] = hash.tag;
            }
            let recent = want.min(RECENT_LEN);
            if recent > self.recent.len() {
                // Where a number is cached depends on the length: start empty.
                self.recent = vec![NO_VERTEX; recent];
            }
        }
    }

    /// Where vertex `hash` is cached (past the end while there is no cache).
    fn recent_slot(&self, hash: Hash) -> usize {
        hash.at as usize & self.recent.len().wrapping_sub(1)
    }

    /// The number of the vertex `key` (hashed `hash`) if the cache of
    /// recent vertices has it.
    #[inline(always)]
    fn cached(&self, verts: &[Vec3], key: &[u64; 3], hash: Hash) -> Option<u32> {
        let &cached = self.recent.get(self.recent_slot(hash))?;
        (cached != NO_VERTEX && Self::key(&verts[cached as usize]) == *key).then_some(cached)
    }

    /// Starts loading the cache line of vertex `p`'s slot in the table,
    /// and of the vertex the cache of recent ones has at its place.
    fn prefetch(&self, verts: &[Vec3], p: &Vec3) {
        let hash = Self::hash(&Self::key(p));
        if let Some(&cached) = self.recent.get(self.recent_slot(hash))
            && let Some(v) = verts.get(cached as usize)
        {
            prefetch(v);
        }
        if !self.slots.is_empty() {
            let i = hash.at as usize & (self.slots.len() - 1);
            prefetch(&self.slots[i]);
            prefetch(&self.tags[i]);
        }
    }

    /// The number of vertex `p`, appended to `verts` if it is new there.
    fn vertex(&mut self, verts: &mut Vec<Vec3>, p: Vec3) -> u32 {
        let key = Self::key(&p);
        let hash = Self::hash(&key);
        match self.cached(verts, &key, hash) {
            Some(n) => n,
            None => self.look_up(verts, p, &key, hash),
        }
    }

    /// `vertex` past the cache: the table's number for `p`, given it if
    /// it is new, and cached.
    #[inline(always)]
    fn look_up(&mut self, verts: &mut Vec<Vec3>, p: Vec3, key: &[u64; 3], hash: Hash) -> u32 {
        if 2 * (self.len + 1) > self.slots.len() {
            self.reserve(verts, self.len + 1);
        }
        let i = self.find(verts, key, hash);
        if self.slots[i] == NO_VERTEX {
            self.slots[i] = verts.len() as u32;
            self.tags[i] = hash.tag;
            verts.push(p);
            self.len += 1;
        }
        let n = self.slots[i];
        let r = self.recent_slot(hash);
        self.recent[r] = n;
        n
    }
}

#[derive(Debug, Default)]
pub(crate) struct Packed {
    verts: Vec<Vec3>,
    flat: Vec<PackedTri>,
    /// Phong triangles, with their vertex data in `smooth`, index for
    /// index.
    smooth_tris: Vec<PackedTri>,
    smooth: Vec<Arc<Smooth>>,
    spheres: Vec<Sphere>,
    sphere_surf: Vec<u32>,
    discs: Vec<Disc>,
    disc_surf: Vec<u32>,
    cylinders: Vec<Cylinder>,
    cylinder_surf: Vec<u32>,
    poly3: Vec<PackedPoly<3>>,
    poly4: Vec<PackedPoly<4>>,
    /// The distinct surfaces (compared by address), `None` included.
    surfs: Vec<Option<Arc<Surface>>>,
    /// The flat and the Phong triangles before their frames are worked
    /// out (`frame`, or `reorder_for`, moves them to `flat` and
    /// `smooth_tris`): while the hierarchy is built, a triangle takes 16
    /// bytes rather than 56.
    unframed: [Vec<TriVerts>; 2],
}

/// What a child became when an aggregate was packed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Taken {
    /// It stays an object.
    Kept,
    Packed(Kind),
}

/// Hands out a store's handles kind by kind, each kind's in the order
/// its primitives were taken (or are to be stored).
pub(crate) struct Handles {
    next: [u32; KINDS],
}

impl Handles {
    pub(crate) fn next(&mut self, kind: Kind) -> u32 {
        let h = self.next[kind as usize];
        self.next[kind as usize] += 1;
        h
    }
}

/// Fills a `Packed`, deduplicating vertices and surfaces as it goes.
#[derive(Default)]
pub(crate) struct PackBuilder {
    /// Everything but the triangles, which `finish` adds.
    packed: Packed,
    flat: Vec<TriVerts>,
    smooth_tris: Vec<TriVerts>,
    vert_index: VertexIndex,
    surf_index: FastMap<usize, u32>,
    /// The surface `surface` gave last (its key and number): objects in a
    /// row mostly share one, found again without hashing.
    last_surf: Option<(usize, u32)>,
}

/// The kind a plain primitive is stored as, if it is one that is.
fn kind_of(p: &Prim) -> Option<Kind> {
    Some(match p {
        Prim::Triangle(t) if t.is_smooth() => Kind::Smooth,
        Prim::Triangle(_) => Kind::Flat,
        Prim::Sphere(_) => Kind::Sphere,
        Prim::Disc(_) => Kind::Disc,
        Prim::Cylinder(_) => Kind::Cylinder,
        Prim::Polygon(p) if p.points().len() == 3 => Kind::Poly3,
        Prim::Polygon(p) if p.points().len() == 4 => Kind::Poly4,
        _ => return None,
    })
}

impl PackBuilder {
    /// Whether `obj` can be stored packed: an untransformed, untextured,
    /// unnamed sphere, triangle, disc, cylinder or polygon of three or four
    /// vertices with a finite box.
    pub(crate) fn accepts(obj: &Object) -> bool {
        Self::accepted_kind(obj).is_some()
    }

    /// The kind `obj` is stored as, if it is accepted.
    fn accepted_kind(obj: &Object) -> Option<Kind> {
        if obj.xform.is_some() || obj.name.is_some() || !obj.textures().is_empty() {
            return None;
        }
        match &obj.kind {
            ObjKind::Prim(p) => kind_of(p).filter(|_| p.bounds().is_finite()),
            _ => None,
        }
    }

    /// Reserves room for the accepted ones of `objs` at once: grown by
    /// doubling, each list would leave its earlier copies behind in the
    /// process's heap. The vertex list gets room for every vertex (the
    /// pages of what is not used are never touched, and `finish` gives
    /// them back), the vertex index for the half that a mesh's
    /// triangles, each vertex shared by about six, have.
    pub(crate) fn reserve_for(&mut self, objs: &[Object]) {
        let mut count = [0usize; KINDS];
        for k in objs.iter().filter_map(Self::accepted_kind) {
            count[k as usize] += 1;
        }
        let [flat, smooth, spheres, discs, cylinders, poly3, poly4] = count;
        self.flat.reserve_exact(flat);
        self.smooth_tris.reserve_exact(smooth);
        let p = &mut self.packed;
        p.smooth.reserve_exact(smooth);
        p.spheres.reserve_exact(spheres);
        p.sphere_surf.reserve_exact(spheres);
        p.discs.reserve_exact(discs);
        p.disc_surf.reserve_exact(discs);
        p.cylinders.reserve_exact(cylinders);
        p.cylinder_surf.reserve_exact(cylinders);
        p.poly3.reserve_exact(poly3);
        p.poly4.reserve_exact(poly4);
        p.verts
            .reserve_exact(3 * (flat + smooth + poly3) + 4 * poly4);
        self.vert_index
            .reserve(&self.packed.verts, (flat + smooth + poly3 + poly4) / 2);
    }

    /// Stores `obj` if it is accepted and the store has room for it, else
    /// gives it back.
    pub(crate) fn take(&mut self, obj: Object) -> Result<Taken, Object> {
        let fits = Self::accepted_kind(&obj).is_some_and(|k| self.kind_has_room(k, 1));
        if !fits || !self.has_room() {
            return Err(obj);
        }
        let surf = self.surface(obj.surf);
        let ObjKind::Prim(prim) = obj.kind else {
            unreachable!("accepted objects are primitives")
        };
        let p = &mut self.packed;
        Ok(Taken::Packed(match prim {
            Prim::Sphere(s) => {
                p.spheres.push(s);
                p.sphere_surf.push(surf);
                Kind::Sphere
            }
            Prim::Disc(d) => {
                p.discs.push(d);
                p.disc_surf.push(surf);
                Kind::Disc
            }
            Prim::Cylinder(c) => {
                p.cylinders.push(*c);
                p.cylinder_surf.push(surf);
                Kind::Cylinder
            }
            Prim::Polygon(poly) if poly.points().len() == 3 => {
                let stored = self.small_polygon(&poly, surf);
                self.packed.poly3.push(stored);
                Kind::Poly3
            }
            Prim::Polygon(poly) => {
                let stored = self.small_polygon(&poly, surf);
                self.packed.poly4.push(stored);
                Kind::Poly4
            }
            Prim::Triangle(t) => {
                let v = t.p.map(|p| self.vertex(p));
                let meta =
                    surf | (t.axis().index() as u32) << SURF_BITS | u32::from(t.flipped()) << 31;
                let tri = TriVerts { v, meta };
                match t.smooth_data() {
                    None => {
                        self.flat.push(tri);
                        Kind::Flat
                    }
                    Some(s) => {
                        self.smooth_tris.push(tri);
                        self.packed.smooth.push(Arc::clone(s));
                        Kind::Smooth
                    }
                }
            }
            _ => unreachable!("accepted objects are of the kinds stored"),
        }))
    }

    /// `poly`, of `N` vertices and surface `surf`, as stored: its
    /// vertices numbered in the vertex table.
    fn small_polygon<const N: usize>(&mut self, poly: &Polygon, surf: u32) -> PackedPoly<N> {
        let view = poly.view();
        let points: &[Vec3; N] = poly.points().try_into().expect("a polygon of N vertices");
        PackedPoly {
            norm: *view.norm(),
            d: view.d(),
            proj: view.proj().try_into().expect("a vertex's projection each"),
            v: points.map(|p| self.vertex(p)),
            surf,
            test: view.test(),
        }
    }

    /// Starts loading what taking `obj` soon will look at (a triangle's
    /// or polygon's vertices in the index), so that several objects'
    /// look-ups wait for memory together. Changes nothing.
    pub(crate) fn prefetch(&self, obj: &Object) {
        let points: &[Vec3] = match &obj.kind {
            ObjKind::Prim(Prim::Triangle(t)) => &t.p,
            ObjKind::Prim(Prim::Polygon(p)) => p.points(),
            _ => return,
        };
        for p in points {
            self.vert_index.prefetch(&self.packed.verts, p);
        }
    }

    /// Whether another surface still fits the index bits, and another
    /// triangle's vertices the vertex numbers.
    fn has_room(&self) -> bool {
        self.packed.surfs.len() < SURF_MASK as usize
            && self.packed.verts.len() < u32::MAX as usize - 3
    }

    /// Whether `more` primitives of `kind` still fit their handles' index
    /// bits (`MAX_PER_KIND`).
    fn kind_has_room(&self, kind: Kind, more: usize) -> bool {
        self.count(kind) + more <= MAX_PER_KIND
    }

    /// How many primitives of `kind` have been taken.
    fn count(&self, kind: Kind) -> usize {
        match kind {
            Kind::Flat => self.flat.len(),
            Kind::Smooth => self.smooth_tris.len(),
            _ => self.packed.len_of(kind),
        }
    }

    fn surface(&mut self, s: Option<Arc<Surface>>) -> u32 {
        let key = s.as_ref().map_or(0, |a| Arc::as_ptr(a) as usize);
        if let Some((last, n)) = self.last_surf
            && last == key
        {
            return n;
        }
        let surfs = &mut self.packed.surfs;
        let n = *self.surf_index.entry(key).or_insert_with(|| {
            surfs.push(s);
            (surfs.len() - 1) as u32
        });
        self.last_surf = Some((key, n));
        n
    }

    fn vertex(&mut self, p: Vec3) -> u32 {
        self.vert_index.vertex(&mut self.packed.verts, p)
    }

    /// Takes over what `other` stored, as if its primitives had been
    /// taken here after those taken so far, in their order: its surfaces
    /// and vertices get the numbers taking them here one by one would
    /// have given (both tables number in first-seen order, and `other`'s
    /// lists are in its first-seen order). `other` must have been filled
    /// with `take` only (not `reserve_for`). Returns false, with nothing
    /// taken, when this store could run out of room on the way, which
    /// `take` would have found object by object.
    #[must_use]
    pub(crate) fn append(&mut self, other: PackBuilder) -> bool {
        let (surfs, verts) = (other.packed.surfs.len(), other.packed.verts.len());
        // `has_room` and `kind_has_room` before each of `other`'s objects:
        // surfaces, vertices and each kind's count only grow, so room for
        // all of them at the end is room all the way.
        if self.packed.surfs.len() + surfs >= SURF_MASK as usize
            || self.packed.verts.len() + verts >= u32::MAX as usize - 6
            || !Kind::ALL
                .iter()
                .all(|&k| self.kind_has_room(k, other.count(k)))
        {
            return false;
        }
        let PackBuilder {
            packed: o,
            flat,
            smooth_tris,
            ..
        } = other;
        let surf_at: Vec<u32> = o.surfs.into_iter().map(|s| self.surface(s)).collect();
        let vert_at: Vec<u32> = o.verts.into_iter().map(|v| self.vertex(v)).collect();
        let moved = |t: &TriVerts| TriVerts {
            v: t.v.map(|i| vert_at[i as usize]),
            meta: (t.meta & !SURF_MASK) | surf_at[t.surf() as usize],
        };
        self.flat.extend(flat.iter().map(moved));
        self.smooth_tris.extend(smooth_tris.iter().map(moved));
        fn moved_poly<const N: usize>(
            q: &PackedPoly<N>,
            vert_at: &[u32],
            surf_at: &[u32],
        ) -> PackedPoly<N> {
            PackedPoly {
                v: q.v.map(|i| vert_at[i as usize]),
                surf: surf_at[q.surf as usize],
                ..*q
            }
        }
        let p = &mut self.packed;
        p.poly3
            .extend(o.poly3.iter().map(|q| moved_poly(q, &vert_at, &surf_at)));
        p.poly4
            .extend(o.poly4.iter().map(|q| moved_poly(q, &vert_at, &surf_at)));
        p.smooth.extend(o.smooth);
        p.spheres.extend(o.spheres);
        p.discs.extend(o.discs);
        p.cylinders.extend(o.cylinders);
        let surf = |i: u32| surf_at[i as usize];
        p.sphere_surf.extend(o.sphere_surf.into_iter().map(surf));
        p.disc_surf.extend(o.disc_surf.into_iter().map(surf));
        p.cylinder_surf
            .extend(o.cylinder_surf.into_iter().map(surf));
        true
    }

    /// The store, its lists in the order the children were taken in
    /// (`reversed`: taken from the last child to the first), its
    /// triangles not yet framed (`Packed::frame`, `Packed::reorder_for`).
    pub(crate) fn finish(self, reversed: bool) -> Packed {
        let (mut p, mut flat, mut smooth_tris) = (self.packed, self.flat, self.smooth_tris);
        drop(self.vert_index);
        if reversed {
            flat.reverse();
            smooth_tris.reverse();
            p.smooth.reverse();
            p.spheres.reverse();
            p.sphere_surf.reverse();
            p.discs.reverse();
            p.disc_surf.reverse();
            p.cylinders.reverse();
            p.cylinder_surf.reverse();
            p.poly3.reverse();
            p.poly4.reverse();
        }
        p.verts.shrink_to_fit();
        p.smooth.shrink_to_fit();
        p.spheres.shrink_to_fit();
        p.sphere_surf.shrink_to_fit();
        p.discs.shrink_to_fit();
        p.disc_surf.shrink_to_fit();
        p.cylinders.shrink_to_fit();
        p.cylinder_surf.shrink_to_fit();
        p.poly3.shrink_to_fit();
        p.poly4.shrink_to_fit();
        p.surfs.shrink_to_fit();
        p.unframed = [flat, smooth_tris];
        p
    }
}

/// Lists this long or longer have their triangles' frames made on
/// several threads.
const PARALLEL_FRAMES: usize = 1 << 14;

impl Packed {
    pub(crate) fn len(&self) -> usize {
        Kind::ALL.iter().map(|&k| self.len_of(k)).sum()
    }

    /// One past the largest handle the store has given (0 when empty).
    pub(crate) fn handle_end(&self) -> u32 {
        Kind::ALL
            .iter()
            .filter(|&&k| self.len_of(k) > 0)
            .map(|&k| handle(k, self.len_of(k) as u32 - 1) + 1)
            .max()
            .unwrap_or(0)
    }

    fn len_of(&self, kind: Kind) -> usize {
        match kind {
            Kind::Flat => self.flat.len() + self.unframed[0].len(),
            Kind::Smooth => self.smooth_tris.len() + self.unframed[1].len(),
            Kind::Sphere => self.spheres.len(),
            Kind::Disc => self.discs.len(),
            Kind::Cylinder => self.cylinders.len(),
            Kind::Poly3 => self.poly3.len(),
            Kind::Poly4 => self.poly4.len(),
        }
    }

    /// The first handle of each kind, counting on as handles are taken.
    pub(crate) fn handles(&self) -> Handles {
        Handles {
            next: Kind::ALL.map(|k| handle(k, 0)),
        }
    }

    /// `tris` (Phong triangles with their `smooth` data) with their
    /// frames, as the triangles themselves work them out.
    #[cfg(test)]
    fn framed(&self, tris: &[TriVerts], smooth: Option<&[Arc<Smooth>]>) -> Vec<PackedTri> {
        let mut out = Vec::new();
        self.frame_onto(tris, smooth, &mut out);
        out
    }

    /// Appends `tris` (Phong triangles with their `smooth` data) with their
    /// frames, as the triangles themselves work them out, to `out`: on
    /// every thread for many, each writing its share in place (so the
    /// new pages are touched on every thread too, not copied into on one).
    fn frame_onto(
        &self,
        tris: &[TriVerts],
        smooth: Option<&[Arc<Smooth>]>,
        out: &mut Vec<PackedTri>,
    ) {
        let frame = |i: usize| {
            let t = tris[i];
            let s = smooth.map(|s| Arc::clone(&s[i]));
            let frame = Triangle::from_parts(self.vertices(&t), t.flip(), t.axis(), s).frame();
            PackedTri { frame, at: t }
        };
        if tris.len() >= PARALLEL_FRAMES {
            out.par_extend((0..tris.len()).into_par_iter().map(frame));
        } else {
            out.extend((0..tris.len()).map(frame));
        }
    }

    /// The kind of handle `h` and its index among that kind's.
    #[inline(always)]
    fn slot(&self, h: u32) -> (Kind, usize) {
        let (kind, i) = kind_and_index(h);
        debug_assert!(
            (i as usize) < self.len_of(kind),
            "handle {h} is beyond the store"
        );
        (kind, i as usize)
    }

    #[inline(always)]
    fn vertices(&self, t: &TriVerts) -> [Vec3; 3] {
        t.v.map(|i| self.verts[i as usize])
    }

    fn poly_vertices<const N: usize>(&self, q: &PackedPoly<N>) -> [Vec3; N] {
        q.v.map(|i| self.verts[i as usize])
    }

    /// The polygon `q` stands for, reassembled.
    fn polygon<const N: usize>(&self, q: &PackedPoly<N>) -> Prim {
        Prim::Polygon(Polygon::from_view(q.view(), &self.poly_vertices(q)))
    }

    #[inline(always)]
    fn tri_hit(&self, t: &PackedTri, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        let at = &t.at;
        triangle::hit(
            &t.frame,
            at.axis(),
            || self.vertices(at),
            ray,
            mindist,
            maxdist,
        )
    }

    /// The test an aggregate gives the primitive's object (`plain_prim`),
    /// each part counted: its box first where the object tests it
    /// (`Prim::box_test_first`: of the kinds stored here, cylinders only),
    /// then the primitive's own test. The handle's kind is found once and
    /// the kernel called directly. `inv` is `ray.inv_dir()`.
    #[inline(always)]
    pub(crate) fn hit(
        &self,
        h: u32,
        ray: &Ray,
        inv: &[f64; 3],
        mindist: f64,
        maxdist: f64,
        stats: &mut TraceStats,
    ) -> Option<f64> {
        let (kind, i) = self.slot(h);
        if kind == Kind::Cylinder {
            stats.bv_tests += 1;
            let b = self.cylinders[i].bounds();
            b.ray_interval_inv(ray, inv, mindist, maxdist)?;
        }
        stats.prim_tests += 1;
        match kind {
            Kind::Flat => self.tri_hit(&self.flat[i], ray, mindist, maxdist),
            Kind::Smooth => self.tri_hit(&self.smooth_tris[i], ray, mindist, maxdist),
            Kind::Sphere => self.spheres[i].intersect(ray, mindist, maxdist),
            Kind::Disc => self.discs[i].intersect(ray, mindist, maxdist),
            Kind::Cylinder => self.cylinders[i].intersect(ray, mindist, maxdist),
            Kind::Poly3 => self.poly3[i].view().intersect(ray, mindist, maxdist),
            Kind::Poly4 => self.poly4[i].view().intersect(ray, mindist, maxdist),
        }
    }

    /// The primitive's box, as the primitive computes it.
    #[inline]
    pub(crate) fn bounds(&self, h: u32) -> Bounds {
        match self.slot(h) {
            (Kind::Flat, i) => triangle::vertex_bounds(&self.vertices(self.tri_verts(0, i))),
            (Kind::Smooth, i) => triangle::vertex_bounds(&self.vertices(self.tri_verts(1, i))),
            (Kind::Sphere, i) => self.spheres[i].bounds(),
            (Kind::Disc, i) => self.discs[i].bounds(),
            (Kind::Cylinder, i) => self.cylinders[i].bounds(),
            (Kind::Poly3, i) => poly::vertex_bounds(&self.poly_vertices(&self.poly3[i])),
            (Kind::Poly4, i) => poly::vertex_bounds(&self.poly_vertices(&self.poly4[i])),
        }
    }

    pub(crate) fn surf(&self, h: u32) -> Option<&Arc<Surface>> {
        let i = match self.slot(h) {
            (Kind::Flat, i) => self.tri_verts(0, i).surf(),
            (Kind::Smooth, i) => self.tri_verts(1, i).surf(),
            (Kind::Sphere, i) => self.sphere_surf[i],
            (Kind::Disc, i) => self.disc_surf[i],
            (Kind::Cylinder, i) => self.cylinder_surf[i],
            (Kind::Poly3, i) => self.poly3[i].surf,
            (Kind::Poly4, i) => self.poly4[i].surf,
        };
        self.surfs[i as usize].as_ref()
    }

    /// The stored cylinder or polygon `h` is, if it is one, as shading
    /// reads it in place.
    pub(crate) fn in_place(&self, h: u32) -> Option<InPlace<'_>> {
        match self.slot(h) {
            (Kind::Cylinder, i) => Some(InPlace::Cylinder(&self.cylinders[i])),
            (Kind::Poly3, i) => Some(InPlace::Polygon(self.poly3[i].view())),
            (Kind::Poly4, i) => Some(InPlace::Polygon(self.poly4[i].view())),
            _ => None,
        }
    }

    /// The primitive itself, reassembled.
    pub(crate) fn prim(&self, h: u32) -> Prim {
        let tri = |t: &TriVerts, smooth: Option<Arc<Smooth>>| {
            Prim::Triangle(Triangle::from_parts(
                self.vertices(t),
                t.flip(),
                t.axis(),
                smooth,
            ))
        };
        match self.slot(h) {
            (Kind::Flat, i) => tri(self.tri_verts(0, i), None),
            (Kind::Smooth, i) => tri(self.tri_verts(1, i), Some(Arc::clone(&self.smooth[i]))),
            (Kind::Sphere, i) => Prim::Sphere(self.spheres[i].clone()),
            (Kind::Disc, i) => Prim::Disc(self.discs[i].clone()),
            (Kind::Cylinder, i) => Prim::Cylinder(Box::new(self.cylinders[i].clone())),
            (Kind::Poly3, i) => self.polygon(&self.poly3[i]),
            (Kind::Poly4, i) => self.polygon(&self.poly4[i]),
        }
    }

    /// Stores the primitives in the order the hierarchy's leaves reach
    /// them, and the vertices in the order those triangles first use
    /// them, so that the primitives a ray tests together sit together in
    /// memory. `items` (the hierarchy's, where handles from `first` on are
    /// this store's) is rewritten to match. The same primitives are tested
    /// in the same order, on the same numbers.
    ///
    /// Each list is gathered into a new one in the new order and the old
    /// one freed: permuting in place follows each cycle one cache miss
    /// after the other, where a gather's reads are independent (and
    /// shared between threads). At most one list is held twice at a time.
    pub(crate) fn reorder_for(&mut self, items: &mut [u32], first: u32) {
        let [flat, smooth, spheres, discs, cylinders, poly3, poly4] = self.new_orders(items, first);
        // The triangles are gathered before they are framed (in blocks,
        // each freed when framed), so the whole triangles are never held
        // twice, nor beside all their vertices and meta.
        debug_assert!(self.flat.is_empty() && self.smooth_tris.is_empty());
        let blocks = gather_blocks(&std::mem::take(&mut self.unframed[0]), &flat);
        drop(flat);
        self.flat = self.framed_blocks(blocks, None);
        gather(&mut self.smooth, &smooth);
        let blocks = gather_blocks(&std::mem::take(&mut self.unframed[1]), &smooth);
        drop(smooth);
        self.smooth_tris = self.framed_blocks(blocks, Some(&self.smooth));
        // Spheres, discs, cylinders and polygons are moved in place: a
        // gathered copy would be held beside the list, and for a list of
        // spheres that copy (not the parse) would set the whole run's
        // peak. Following a permutation's cycles is one thread's work, but
        // the lists share nothing, so many are moved on threads of their
        // own.
        let many = [&spheres, &discs, &cylinders, &poly3, &poly4]
            .iter()
            .map(|o| o.len())
            .sum::<usize>()
            >= PARALLEL_GATHER;
        let (s, s_surf) = (&mut self.spheres, &mut self.sphere_surf);
        let (d, d_surf) = (&mut self.discs, &mut self.disc_surf);
        let (c, c_surf) = (&mut self.cylinders, &mut self.cylinder_surf);
        let (p3, p4) = (&mut self.poly3, &mut self.poly4);
        // Each order freed once its list is moved.
        let moves: [Box<dyn FnOnce() + Send + '_>; 5] = [
            Box::new(move || permute_with(&spheres, s, s_surf)),
            Box::new(move || permute_with(&discs, d, d_surf)),
            Box::new(move || permute_with(&cylinders, c, c_surf)),
            Box::new(move || permute(&poly3, |i, j| p3.swap(i, j))),
            Box::new(move || permute(&poly4, |i, j| p4.swap(i, j))),
        ];
        if many {
            moves.into_par_iter().for_each(|m| m());
        } else {
            moves.into_iter().for_each(|m| m());
        }
        // The vertices, numbered anew in the order the triangles, then the
        // polygons, first use them; `vorder` their old numbers in that
        // order.
        let mut vnew = vec![u32::MAX; self.verts.len()];
        let mut vorder = Vec::with_capacity(self.verts.len());
        let tri_verts = (self.flat.iter_mut().chain(self.smooth_tris.iter_mut()))
            .flat_map(|t| t.at.v.iter_mut());
        let poly_verts = (self.poly3.iter_mut().flat_map(|q| q.v.iter_mut()))
            .chain(self.poly4.iter_mut().flat_map(|q| q.v.iter_mut()));
        for v in tri_verts.chain(poly_verts) {
            let d = &mut vnew[*v as usize];
            if *d == u32::MAX {
                *d = vorder.len() as u32;
                vorder.push(*v);
            }
            *v = *d;
        }
        drop(vnew);
        // Every stored vertex is some triangle's or polygon's.
        debug_assert_eq!(vorder.len(), self.verts.len());
        gather(&mut self.verts, &vorder);
    }

    /// Each kind's old indices in the order `items` (the hierarchy's
    /// leaves' items, this store's handles from `first` on) reach them,
    /// and `items` renumbered to match: a kind's handles counted on in
    /// that order. Many items are shared out in chunks, each chunk's
    /// entries written where the chunks before it end, which is where
    /// one pass in order puts them.
    fn new_orders(&self, items: &mut [u32], first: u32) -> [Vec<u32>; KINDS] {
        // Every packed primitive has a finite box, so is in a leaf once:
        // each kind has as many entries as primitives.
        let mut orders: [Vec<u32>; KINDS] = Kind::ALL.map(|k| vec![0; self.len_of(k)]);
        let counts: Vec<[usize; KINDS]> = items
            .par_chunks(ORDER_CHUNK)
            .map(|chunk| {
                let mut n = [0; KINDS];
                for &it in chunk.iter().filter(|&&it| it >= first) {
                    n[self.slot(it - first).0 as usize] += 1;
                }
                n
            })
            .collect();
        // Each chunk's share of each kind's entries, and its first handle
        // of each kind.
        let mut rest = orders.each_mut().map(|o| &mut o[..]);
        let mut next = self.handles().next;
        let mut shares = Vec::with_capacity(counts.len());
        for n in &counts {
            let mine: [&mut [u32]; KINDS] = std::array::from_fn(|k| {
                let (mine, after) = std::mem::take(&mut rest[k]).split_at_mut(n[k]);
                rest[k] = after;
                mine
            });
            shares.push((mine, next));
            for k in 0..KINDS {
                next[k] += n[k] as u32;
            }
        }
        debug_assert!(rest.iter().all(|r| r.is_empty()));
        items
            .par_chunks_mut(ORDER_CHUNK)
            .zip(shares)
            .for_each(|(chunk, (out, mut next))| {
                let mut at = [0; KINDS];
                for it in chunk.iter_mut().filter(|it| **it >= first) {
                    let (kind, old) = self.slot(*it - first);
                    let k = kind as usize;
                    out[k][at[k]] = old as u32;
                    at[k] += 1;
                    *it = first + next[k];
                    next[k] += 1;
                }
            });
        orders
    }

    /// Works out the triangles' frames, in the order they were taken.
    #[cfg(test)]
    pub(crate) fn frame(&mut self) {
        let [flat, smooth_tris] = std::mem::take(&mut self.unframed);
        self.flat.append(&mut self.framed(&flat, None));
        drop(flat);
        self.smooth_tris
            .append(&mut self.framed(&smooth_tris, Some(&self.smooth)));
    }

    /// `blocks` of triangles framed, one after another, each freed once
    /// framed; `smooth` the Phong triangles' data for all the blocks.
    fn framed_blocks(
        &self,
        blocks: Vec<Vec<TriVerts>>,
        smooth: Option<&[Arc<Smooth>]>,
    ) -> Vec<PackedTri> {
        let mut tris = Vec::with_capacity(blocks.iter().map(Vec::len).sum());
        for block in blocks {
            let s = smooth.map(|s| &s[tris.len()..tris.len() + block.len()]);
            self.frame_onto(&block, s, &mut tris);
        }
        tris
    }

    /// Triangle `i`'s vertices and meta, of the flat (`list` 0) or the
    /// Phong ones (1), framed or not.
    #[inline(always)]
    fn tri_verts(&self, list: usize, i: usize) -> &TriVerts {
        let (framed, unframed) = match list {
            0 => (&self.flat, &self.unframed[0]),
            _ => (&self.smooth_tris, &self.unframed[1]),
        };
        match framed.get(i) {
            Some(t) => &t.at,
            None => &unframed[i],
        }
    }

    /// Whether any surface lets light through.
    pub(crate) fn any_transparent(&self) -> bool {
        self.surfs
            .iter()
            .flatten()
            .any(|s| s.transp >= crate::math::EPSILON)
    }
}

/// Items a chunk of `Packed::new_orders` renumbers.
const ORDER_CHUNK: usize = 1 << 16;

/// Lists at least this long are gathered on every thread.
const PARALLEL_GATHER: usize = 1 << 16;

/// Elements of `list` gathered in blocks: `order`'s indices, in that
/// order, a block of them at a time.
fn gather_blocks<T: Clone + Send + Sync>(list: &[T], order: &[u32]) -> Vec<Vec<T>> {
    order
        .chunks(GATHER_BLOCK)
        .map(|part| {
            let mut block = Vec::new();
            gather_from(list, part, &mut block);
            block
        })
        .collect()
}

/// Elements in a block of `gather_blocks`: a small part of the list.
const GATHER_BLOCK: usize = 1 << 18;

/// Sets `out` to `list`'s elements at `order`'s indices, in that order.
fn gather_from<T: Clone + Send + Sync>(list: &[T], order: &[u32], out: &mut Vec<T>) {
    let at = |&i: &u32| list[i as usize].clone();
    *out = if order.len() >= PARALLEL_GATHER {
        order.par_iter().map(at).collect()
    } else {
        order.iter().map(at).collect()
    };
}

/// Puts a list's elements in `order` (its indices, in their new order)
/// in place, `swap` exchanging two elements of the list (and of any list
/// beside it): each cycle of the permutation is followed to its end.
fn permute(order: &[u32], mut swap: impl FnMut(usize, usize)) {
    // Where each element goes.
    let mut dest = vec![0u32; order.len()];
    for (new, &old) in order.iter().enumerate() {
        dest[old as usize] = new as u32;
    }
    for i in 0..dest.len() {
        while dest[i] as usize != i {
            let j = dest[i] as usize;
            swap(i, j);
            dest.swap(i, j);
        }
    }
}

/// Puts `list` and `beside` (as long) in `order`, in place (`permute`).
fn permute_with<T, U>(order: &[u32], list: &mut [T], beside: &mut [U]) {
    permute(order, |i, j| {
        list.swap(i, j);
        beside.swap(i, j);
    });
}

/// Replaces `list` by its elements at `order`'s indices, in that order.
fn gather<T: Clone + Send + Sync>(list: &mut Vec<T>, order: &[u32]) {
    let old = std::mem::take(list);
    gather_from(&old, order, list);
}

/// A packed primitive: its store and handle.
#[derive(Clone, Copy, Debug)]
pub struct PackedRef<'a> {
    pub(crate) packed: &'a Packed,
    pub(crate) handle: u32,
}

impl<'a> PackedRef<'a> {
    pub fn surf(&self) -> Option<&'a Arc<Surface>> {
        self.packed.surf(self.handle)
    }
    pub fn prim(&self) -> Prim {
        self.packed.prim(self.handle)
    }
    pub fn in_place(&self) -> Option<InPlace<'a>> {
        self.packed.in_place(self.handle)
    }
}

/// A packed primitive shading reads in place for its normal and side,
/// rather than reassembled (`PrimView::InPlace`).
#[derive(Clone, Copy, Debug)]
pub enum InPlace<'a> {
    Cylinder(&'a Cylinder),
    Polygon(PolyView<'a>),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{EPSILON, vec3};
    use crate::object::PrimView;
    use crate::random::Drand48;

    fn obj(p: Prim) -> Object {
        Object::new(ObjKind::Prim(p))
    }

    /// Polygons of three and four vertices for `packed_primitives_match_their_objects`:
    /// random ones, concave and bow-tie quadrilaterals, thin slivers,
    /// repeated and nearly collinear vertices, either orientation, with
    /// and without -f; those the polygon refuses as degenerate are left
    /// out.
    fn random_polygons(r: &mut impl FnMut() -> f64, count: usize) -> Vec<Polygon> {
        let mut out = Vec::new();
        for i in 0..count {
            let n = 3 + i % 2;
            let offset = vec3(r(), r(), r()) * if i % 5 == 0 { 1e5 } else { 1.0 };
            let mut pts: Vec<Vec3> = (0..n).map(|_| offset + vec3(r(), r(), r())).collect();
            match i % 7 {
                // A repeated vertex.
                0 => pts[1] = pts[0],
                // A vertex on the line of two others, nudged or not.
                1 => {
                    let t = r().abs() * 0.5;
                    pts[2] = pts[0] + (pts[1] - pts[0]) * t;
                    if i % 2 == 0 {
                        pts[2].z = f64::from_bits(pts[2].z.to_bits() + 1);
                    }
                }
                // Flat in a coordinate plane: projections of exact values.
                2 => pts.iter_mut().for_each(|p| p.z = offset.z),
                // A thin sliver.
                3 => pts[2] = pts[1] + vec3(1e-9, -2e-9, 3e-9),
                _ => {}
            }
            if i % 3 == 0 {
                pts.reverse();
            }
            out.extend(Polygon::new(&pts, i % 4 == 1).ok());
        }
        out
    }

    /// Rays for `p`: at random, and for a polygon aimed at its vertices,
    /// along its edges and a few ulps off them, and at points around it.
    fn rays_for(p: &Prim, r: &mut impl FnMut() -> f64) -> Vec<Ray> {
        let mut rays: Vec<Ray> = (0..40)
            .map(|_| {
                let dir = vec3(r(), r(), r()).normalized();
                Ray::new(vec3(r(), r(), r()) * 3.0, dir, 0.0)
            })
            .collect();
        let Prim::Polygon(poly) = p else {
            return rays;
        };
        let pts = poly.points();
        let nudge = |x: f64, ulps: i64| f64::from_bits((x.to_bits() as i64 + ulps) as u64);
        for k in 0..120 {
            let (a, b) = (pts[k % pts.len()], pts[(k + 1) % pts.len()]);
            let target = match k % 4 {
                0 => a,
                1 => a + (b - a) * r().abs().min(1.0),
                2 => {
                    let on = a + (b - a) * r().abs().min(1.0);
                    let ulps = (r() * 4.0) as i64;
                    vec3(nudge(on.x, ulps), nudge(on.y, -ulps), on.z)
                }
                _ => a + (b - a) * r() + (pts[(k + 2) % pts.len()] - a) * r(),
            };
            let from = target + vec3(r(), r(), r()) * 4.0;
            rays.push(Ray::new(from, (target - from).normalized(), 0.0));
        }
        rays
    }

    /// Packed triangles, spheres, discs, cylinders and polygons give the
    /// primitives' own hits, boxes and (reassembled, or read in place)
    /// normals, bit for bit, on random rays and rays aimed at polygons'
    /// edges, and are box-tested first where their objects are; shared
    /// vertices are stored once. Checked with every kind stored, and with
    /// some kinds missing.
    #[test]
    fn packed_primitives_match_their_objects() {
        let mut rng = Drand48::new(7);
        let mut r = move || rng.next_f64() * 4.0 - 2.0;
        let mut prims = Vec::new();
        let corner = vec3(0.5, 0.5, 0.5);
        for i in 0..300 {
            let a = if i % 3 == 0 {
                corner
            } else {
                vec3(r(), r(), r())
            };
            let (b, c) = (vec3(r(), r(), r()), vec3(r(), r(), r()));
            let made = match i % 4 {
                0 => Triangle::flat(a, b, c, false),
                1 => Triangle::flat(a, b, c, true),
                2 => Triangle::phong([a, b, c], [vec3(r(), r(), 1.0); 3], false),
                _ => Triangle::phong([a, b, c], [vec3(r(), r(), -1.0); 3], i % 8 == 3),
            };
            if let Ok(t) = made {
                prims.push(Prim::Triangle(t));
            }
            prims.push(Prim::Sphere(
                Sphere::new(r().abs() * 0.3 + 0.01, vec3(r(), r(), r())).unwrap(),
            ));
            if i % 2 == 0 {
                let d = Disc::new(
                    r().abs() * 0.5 + 0.01,
                    vec3(r(), r(), r()),
                    vec3(r(), r(), r()),
                );
                prims.extend(d.ok().map(Prim::Disc));
            } else {
                let c = Cylinder::new(
                    r().abs() * 0.3 + 0.01,
                    vec3(r(), r(), r()),
                    vec3(r(), r(), r()),
                );
                prims.extend(c.ok().map(|c| Prim::Cylinder(Box::new(c))));
            }
        }
        let polygons = random_polygons(&mut r, 300);
        prims.extend(polygons.into_iter().map(Prim::Polygon));
        let polygon_hits = check_packed_matches(&prims, &mut r);
        assert!(polygon_hits > 4_000, "{polygon_hits}");
        // Kinds missing before, between and after the ones stored.
        let some: Vec<Prim> = prims
            .iter()
            .filter(|p| matches!(p, Prim::Sphere(_) | Prim::Polygon(_)))
            .filter(|p| !matches!(p, Prim::Polygon(q) if q.points().len() == 3))
            .cloned()
            .collect();
        let some_hits = check_packed_matches(&some, &mut r);
        assert!(some_hits > 1_500, "{some_hits}");
    }

    /// `packed_primitives_match_their_objects` for `prims`, all stored
    /// packed; returns how many polygon hits it compared.
    fn check_packed_matches(prims: &[Prim], r: &mut impl FnMut() -> f64) -> usize {
        let mut b = PackBuilder::default();
        let mut order = Vec::new();
        for p in prims {
            let taken = b.take(obj(p.clone())).expect("plain primitives are taken");
            order.push(taken);
        }
        let mut packed = b.finish(false);
        packed.frame();
        let shared_vertices = 3
            * (packed.flat.len() + packed.smooth_tris.len() + packed.poly3.len())
            + 4 * packed.poly4.len();
        assert!(packed.verts.len() < shared_vertices);
        // Handles in the order of the store: flat, smooth, spheres...
        let mut by_kind: Vec<(Taken, &Prim)> = order.iter().copied().zip(prims).collect();
        by_kind.sort_by_key(|(t, _)| match t {
            Taken::Packed(k) => *k as usize,
            Taken::Kept => unreachable!("all are taken"),
        });
        assert_eq!(packed.len(), prims.len());
        let all_kinds = Kind::ALL.iter().all(|&k| packed.len_of(k) > 20);
        let no_flat = packed.len_of(Kind::Flat) == 0 && packed.len_of(Kind::Poly3) == 0;
        assert!(all_kinds || no_flat);
        let mut polygon_hits = 0;
        let mut handles = packed.handles();
        for (t, p) in &by_kind {
            let Taken::Packed(kind) = *t else {
                unreachable!("all are taken")
            };
            let h = handles.next(kind);
            assert_eq!(packed.slot(h).0, kind);
            assert_eq!(packed.bounds(h), p.bounds());
            let q = packed.prim(h);
            if let (Prim::Polygon(q), Prim::Polygon(p)) = (&q, p) {
                assert_eq!(q, p);
            }
            for ray in rays_for(p, r) {
                // What the object's test in an aggregate finds and counts.
                let mut want_stats = TraceStats::default();
                let missed_box = p.box_test_first() && {
                    want_stats.bv_tests += 1;
                    let inv = ray.inv_dir();
                    let b = p.bounds().ray_interval_inv(&ray, &inv, EPSILON, 100.0);
                    b.is_none()
                };
                let want = (!missed_box).then(|| {
                    want_stats.prim_tests += 1;
                    p.intersect(&ray, EPSILON, 100.0)
                });
                let want = want.flatten();
                let mut stats = TraceStats::default();
                let got = packed.hit(h, &ray, &ray.inv_dir(), EPSILON, 100.0, &mut stats);
                assert_eq!(
                    got.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "{p:?} {ray:?}"
                );
                assert_eq!(stats, want_stats);
                if let Some(t) = want {
                    polygon_hits += usize::from(matches!(p, Prim::Polygon(_)));
                    let pos = ray.at(t);
                    assert_eq!(q.normal(pos), p.normal(pos));
                    // What shading reads through the hit path, a packed
                    // cylinder or polygon in place, and reassembled when
                    // asked.
                    let view = PrimView::packed(PackedRef {
                        packed: &packed,
                        handle: h,
                    });
                    assert_eq!(
                        matches!(view, PrimView::InPlace { .. }),
                        matches!(p, Prim::Cylinder(_) | Prim::Polygon(_))
                    );
                    assert_eq!(view.normal(pos), p.normal(pos));
                    assert_eq!(view.enter(&ray, EPSILON, t), p.enter(&ray, EPSILON, t));
                    assert_eq!((*view).normal(pos), p.normal(pos));
                    assert_eq!((*view).bounds(), p.bounds());
                    assert_eq!(
                        q.uv(pos, q.normal(pos).shading),
                        p.uv(pos, p.normal(pos).shading)
                    );
                    assert_eq!(q.enter(&ray, EPSILON, t), p.enter(&ray, EPSILON, t));
                }
            }
        }
        polygon_hits
    }

    #[test]
    fn objects_with_more_than_a_primitive_stay_objects() {
        let s = || Prim::Sphere(Sphere::new(1.0, Vec3::ZERO).unwrap());
        let mut named = obj(s());
        named.name = Some("n".into());
        let mut b = PackBuilder::default();
        assert!(b.take(named).is_err());
        let far = Prim::Sphere(Sphere::new(1.0, vec3(f64::INFINITY, 0.0, 0.0)).unwrap());
        assert!(b.take(obj(far)).is_err());
        assert_eq!(b.take(obj(s())).ok(), Some(Taken::Packed(Kind::Sphere)));
        // Polygons of more than four vertices stay objects.
        let pentagon: Vec<Vec3> = (0..5)
            .map(|i| vec3(f64::from(i).cos(), f64::from(i).sin(), 0.0))
            .collect();
        let pentagon = Prim::Polygon(Polygon::new(&pentagon, false).unwrap());
        assert!(b.take(obj(pentagon)).is_err());
    }

    /// The vertex index numbers each distinct bit pattern once, in first
    /// use order, through its growth (and tells 0 from -0, as the bits do).
    #[test]
    fn vertex_index_numbers_each_distinct_vertex_once() {
        let mut index = VertexIndex::default();
        let mut verts = Vec::new();
        let p = |k: usize| vec3((k % 37) as f64 * 0.25, (k / 37) as f64, -1.5);
        for round in 0..2 {
            for k in 0..5000 {
                assert_eq!(index.vertex(&mut verts, p(k)), k as u32, "round {round}");
            }
        }
        assert_eq!(verts.len(), 5000);
        assert!(verts.iter().enumerate().all(|(k, v)| *v == p(k)));
        let zero = index.vertex(&mut verts, vec3(0.0, 0.0, 0.0));
        let negative_zero = index.vertex(&mut verts, vec3(-0.0, 0.0, 0.0));
        assert_ne!(zero, negative_zero);
        assert_eq!(
            index.vertex(&mut verts, vec3(-0.0, 0.0, 0.0)),
            negative_zero
        );
    }

    /// With the cache of recent vertices in front of the table, a random
    /// stream of vertices, repeated both soon after and long after (beyond
    /// the cache's reach) gets the first-seen numbering a plain map of bit
    /// patterns gives.
    #[test]
    fn vertex_index_with_its_cache_numbers_as_first_seen_order() {
        let mut rng = Drand48::new(19);
        let mut index = VertexIndex::default();
        let mut verts = Vec::new();
        let mut want: std::collections::HashMap<[u64; 3], u32> = Default::default();
        let mut stream: Vec<Vec3> = Vec::new();
        for _ in 0..200_000 {
            let r = rng.next_f64();
            let p = if stream.is_empty() || r < 0.4 {
                // A new point (or, rarely, one seen before by chance).
                let q = |rng: &mut Drand48| (rng.next_f64() * 64.0).floor() * 0.5;
                vec3(q(&mut rng), q(&mut rng), q(&mut rng))
            } else {
                let back = if r < 0.8 {
                    1 + (rng.next_f64() * 64.0) as usize
                } else {
                    1 + (rng.next_f64() * stream.len() as f64) as usize
                };
                stream[stream.len() - back.min(stream.len())]
            };
            stream.push(p);
            let next = want.len() as u32;
            let expected = *want.entry(VertexIndex::key(&p)).or_insert(next);
            assert_eq!(index.vertex(&mut verts, p), expected);
        }
        assert!(want.len() > 2 * RECENT_LEN, "the stream outgrows the cache");
        assert_eq!(verts.len(), want.len());
    }

    /// A handle reads back as the kind and index it was made of up to the
    /// last index a kind may have, handles keep `Kind` order (which the
    /// hierarchy's items had when they were counted through), and a store
    /// takes a kind's primitives up to `MAX_PER_KIND` and no more.
    #[test]
    fn handles_hold_kind_and_index_up_to_the_limit() {
        let last = MAX_PER_KIND as u32 - 1;
        let mut before = None;
        for k in Kind::ALL {
            for i in [0, 1, 2, last / 3, last - 1, last] {
                let h = handle(k, i);
                assert_eq!(kind_and_index(h), (k, i));
                assert!(before < Some(h), "{k:?} {i}");
                before = Some(h);
            }
        }
        let (a, b, c) = (
            vec3(0.0, 0.0, 0.0),
            vec3(1.0, 0.0, 0.0),
            vec3(0.0, 1.0, 0.0),
        );
        let d = vec3(1.0, 1.0, 0.0);
        let one_of_each = [
            Prim::Triangle(Triangle::flat(a, b, c, false).unwrap()),
            Prim::Triangle(Triangle::phong([a, b, c], [vec3(0.0, 0.0, 1.0); 3], false).unwrap()),
            Prim::Sphere(Sphere::new(1.0, a).unwrap()),
            Prim::Disc(Disc::new(1.0, a, c).unwrap()),
            Prim::Cylinder(Box::new(Cylinder::new(1.0, a, c).unwrap())),
            Prim::Polygon(Polygon::new(&[a, b, c], false).unwrap()),
            Prim::Polygon(Polygon::new(&[a, b, d, c], false).unwrap()),
        ];
        for (p, k) in one_of_each.into_iter().zip(Kind::ALL) {
            let mut b = PackBuilder::default();
            assert!(b.kind_has_room(k, MAX_PER_KIND));
            assert_eq!(b.take(obj(p)).unwrap(), Taken::Packed(k));
            assert!(b.kind_has_room(k, MAX_PER_KIND - 1), "{k:?}");
            assert!(!b.kind_has_room(k, MAX_PER_KIND), "{k:?}");
            let others = Kind::ALL.into_iter().filter(|&o| o != k);
            assert!(others.clone().all(|o| b.kind_has_room(o, MAX_PER_KIND)));
            let store = b.finish(false);
            assert_eq!(store.handle_end(), handle(k, 1));
        }
        assert_eq!(Packed::default().handle_end(), 0);
    }

    #[test]
    fn permute_puts_each_element_where_gather_does() {
        let n = 50u32;
        let order: Vec<u32> = (0..n).map(|i| (i * 17 + 3) % n).collect();
        let mut gathered: Vec<u32> = (0..n).map(|i| i * 3).collect();
        let mut moved = gathered.clone();
        let mut beside: Vec<u32> = (0..n).collect();
        gather(&mut gathered, &order);
        permute(&order, |i, j| {
            moved.swap(i, j);
            beside.swap(i, j);
        });
        assert_eq!(moved, gathered);
        assert_eq!(beside, order);
    }

    #[test]
    fn gather_puts_each_element_in_its_new_place() {
        for n in [50u32, PARALLEL_GATHER as u32 + 7] {
            let order: Vec<u32> = (0..n).map(|i| (i * 17 + 3) % n).collect();
            let mut v: Vec<u64> = (0..n).map(|i| u64::from(i) * 3).collect();
            gather(&mut v, &order);
            assert_eq!(v.len(), order.len());
            for (new, &old) in order.iter().enumerate() {
                assert_eq!(v[new], u64::from(old) * 3);
            }
        }
    }
}
