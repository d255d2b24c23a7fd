//! Planar polygon with any number of vertices; the front side is the one
//! from which the vertices run counter-clockwise.
//!
//! The inside test is a winding number computed by quadrants, in the
//! plane of the normal's dominant axis; triangles and quadrilaterals try
//! a cheaper test first that gives the same answer wherever it answers.

use super::triangle::Axis;
use super::util::enter_by_normal;
use super::{BuildError, Normal, Prim, Syntax, UvInfo};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3, vec3};
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    /// Unit normal.
    pub norm: Vec3,
    d: f64,
    /// Beside `d`, in what would be padding.
    test: InsideTest,
    /// Boxed slices rather than vectors: small enough to stay inline in
    /// the primitive enum, and so in the object, without a pointer more.
    points: Box<[Vec3]>,
    /// The vertices projected on the dominant plane, for the inside test.
    proj: Box<[(f64, f64)]>,
    /// For polygons with many vertices, their edges sorted into bands.
    bands: Option<Box<Bands>>,
}

/// Polygons with more vertices than this get an edge index: SPD's gears
/// have faces of 144 vertices, and testing every edge for every ray that
/// reaches the face dominates their render time.
const BANDED_VERTICES: usize = 16;

/// Edges sorted into horizontal bands of the projected polygon, so the
/// winding number around a point needs only the edges of its band; and
/// each band cut into cells, where a cell that no edge comes near has
/// the same answer everywhere, found once (see `Cell`).
#[derive(Clone, Debug, PartialEq)]
struct Bands {
    umin: f64,
    umax: f64,
    vmin: f64,
    vmax: f64,
    /// Bands per unit of v.
    scale: f64,
    /// Cells per unit of u.
    col_scale: f64,
    cols: usize,
    bands: usize,
    /// The edges (index of their end vertex) whose v range overlaps each
    /// band, band after band: band b's are `edges[starts[b]..starts[b + 1]]`.
    starts: Box<[u32]>,
    edges: Box<[u32]>,
    /// Band by band, `cols` cells each, four to a byte (`Cell::bits`).
    cells: Box<[u8]>,
}

/// What the edge-crossing test answers in a cell of the grid.
///
/// The test counts, for the point (cu, cv), the edges whose v range
/// [low, high) holds cv, with the sign of `left`, the cross product that
/// says on which side of the edge the point is. The v comparisons are
/// exact; only `left` is rounded. With A = eu - au, B = cv - av,
/// C = cu - au, D = ev - av (as computed, exactly representable inputs),
/// `left` is fl(fl(A B) - fl(C D)), whose sign is that of
/// fl(A B) - fl(C D) = L + e with L = A B - C D the exact value and
/// |e| <= 3u (|A B| + |C D|) + 2 eta (u = 2^-53 per operation, eta =
/// 2^-1075 for a product that underflows; coordinates below 2^300 keep
/// products from overflowing). For an edge the test counts, |B| <= |D| and
/// L = D (ux - cu), ux being where the edge crosses v = cv; with the point
/// and the vertices within the polygon's box of width W, |A|, |C| <= W,
/// so the sign is L's once |ux - cu| > 6u W + 2 eta / |D|. `EDGE_PAD`
/// and `TINY_PAD` give far more than that. So at any point whose distance
/// along u to every edge exceeds this margin the test computes the exact
/// crossing count, which is the winding number there: constant over a
/// cell that no edge meets, and equal to the test's answer at the cell's
/// centre.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Cell {
    /// Near an edge: the band's edges are counted.
    Edges,
    Outside,
    Inside,
}

impl Cell {
    /// Two bits each; zero is `Edges`, so cells start unsettled.
    fn bits(self) -> u8 {
        self as u8
    }

    fn from_bits(bits: u8) -> Cell {
        match bits & 3 {
            1 => Cell::Outside,
            2 => Cell::Inside,
            _ => Cell::Edges,
        }
    }
}

/// Margins around a cell, relative to the polygon's width or height:
/// they cover the rounding of which cell a point falls in, of the cell
/// and edge positions computed here, and of the test's `left` (see `Cell`).
const EDGE_PAD: f64 = 1.0 / (1u64 << 36) as f64;
/// The underflow part of the margin: this over an edge's height.
const TINY_PAD: f64 = 1e-300;
/// Beyond this coordinates products might overflow: no cells are settled.
const HUGE_COORD: f64 = 1e90;

impl Bands {
    fn new(proj: &[(f64, f64)]) -> Option<Bands> {
        let (mut umin, mut umax, mut vmin, mut vmax) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(u, v) in proj {
            umin = umin.min(u);
            umax = umax.max(u);
            vmin = vmin.min(v);
            vmax = vmax.max(v);
        }
        // Flat in v (or NaN anywhere): no bands; the quadrant test serves.
        if vmax <= vmin || umax < umin || vmax.is_nan() || umax.is_nan() {
            return None;
        }
        // Bands, and cells across, four times the square root of the vertex
        // count: a few edges per band, and cells small enough that most
        // points are away from the edges.
        let count = 4 * (proj.len() as f64).sqrt().ceil() as usize;
        let mut bands = Bands {
            umin,
            umax,
            vmin,
            vmax,
            scale: count as f64 / (vmax - vmin),
            col_scale: count as f64 / (umax - umin),
            cols: count,
            bands: count,
            starts: Box::default(),
            edges: Box::default(),
            cells: vec![0; (count * count).div_ceil(4)].into_boxed_slice(),
        };
        let mut by_band = vec![Vec::new(); count];
        let mut last = proj[proj.len() - 1];
        for (i, &cur) in proj.iter().enumerate() {
            let (lo, hi) = (bands.band(last.1.min(cur.1)), bands.band(last.1.max(cur.1)));
            for b in &mut by_band[lo..=hi] {
                b.push(i as u32);
            }
            last = cur;
        }
        bands.starts = std::iter::once(0)
            .chain(by_band.iter().scan(0, |end, b| {
                *end += b.len() as u32;
                Some(*end)
            }))
            .collect();
        bands.edges = by_band.concat().into_boxed_slice();
        bands.settle_cells(proj);
        Some(bands)
    }

    /// Finds the cells no edge comes near and what the test answers there.
    fn settle_cells(&mut self, proj: &[(f64, f64)]) {
        let (width, height) = (self.umax - self.umin, self.vmax - self.vmin);
        let sane = |x: f64| x.abs() < HUGE_COORD;
        if !(width > 0.0 && proj.iter().all(|&(u, v)| sane(u) && sane(v))) {
            return;
        }
        let (upad, vpad) = (width * EDGE_PAD, height * EDGE_PAD);
        let (cell_w, cell_h) = (1.0 / self.col_scale, 1.0 / self.scale);
        let mut near = vec![false; self.cols * self.bands];
        let mut last = proj[proj.len() - 1];
        for &cur in proj {
            // The edge relative to the box's corner, rounded by far less
            // than the pads; its height as the test computes it.
            let (au, av) = (last.0 - self.umin, last.1 - self.vmin);
            let (eu, ev) = (cur.0 - self.umin, cur.1 - self.vmin);
            let height = cur.1 - last.1;
            let margin = upad
                + if height == 0.0 {
                    0.0
                } else {
                    TINY_PAD / height.abs()
                };
            let (vlo, vhi) = (av.min(ev) - vpad, av.max(ev) + vpad);
            let last_band = self.bands - 1;
            let first = (vlo / cell_h).floor().max(0.0) as usize;
            for band in first.min(last_band)..=((vhi / cell_h) as usize).min(last_band) {
                // The part of the edge within the band (padded), and the u
                // range it covers there.
                let lo = (band as f64 * cell_h - vpad).max(vlo);
                let hi = ((band + 1) as f64 * cell_h + vpad).min(vhi);
                let (ulo, uhi) = if ev == av {
                    (au.min(eu), au.max(eu))
                } else {
                    let at = |v: f64| au + (eu - au) * ((v - av) / (ev - av)).clamp(0.0, 1.0);
                    let (x, y) = (at(lo), at(hi));
                    (x.min(y), x.max(y))
                };
                let pad = margin + upad;
                let last_col = self.cols - 1;
                let first = ((ulo - pad) / cell_w).floor().max(0.0) as usize;
                let end = (((uhi + pad) / cell_w).max(0.0) as usize).min(last_col);
                for col in first.min(last_col)..=end {
                    near[band * self.cols + col] = true;
                }
            }
            last = cur;
        }
        for (i, near) in near.into_iter().enumerate() {
            if near {
                continue;
            }
            let (band, col) = (i / self.cols, i % self.cols);
            let cu = self.umin + (col as f64 + 0.5) * cell_w;
            let cv = self.vmin + (band as f64 + 0.5) * cell_h;
            let cell = if self.crossings(proj, self.band(cv), cu, cv) {
                Cell::Inside
            } else {
                Cell::Outside
            };
            self.cells[i / 4] |= cell.bits() << (2 * (i % 4));
        }
    }

    /// Whether (cu, cv) is inside (non-zero winding).
    fn inside(&self, proj: &[(f64, f64)], cu: f64, cv: f64) -> bool {
        // Written to fail for NaN too: the crossing count is 0 there.
        if !(cu >= self.umin && cu <= self.umax && cv >= self.vmin && cv <= self.vmax) {
            return false;
        }
        let band = self.band(cv);
        let col = (((cu - self.umin) * self.col_scale) as usize).min(self.cols - 1);
        match self.cell(band, col) {
            Cell::Outside => false,
            Cell::Inside => true,
            Cell::Edges => self.crossings(proj, band, cu, cv),
        }
    }

    #[inline(always)]
    fn cell(&self, band: usize, col: usize) -> Cell {
        let i = band * self.cols + col;
        Cell::from_bits(self.cells[i / 4] >> (2 * (i % 4)))
    }

    /// The band of v, as the edges were sorted into bands.
    #[inline(always)]
    fn band(&self, v: f64) -> usize {
        (((v - self.vmin) * self.scale) as usize).min(self.bands - 1)
    }

    /// Whether the signed crossings of the ray from (cu, cv) toward +u
    /// with the edges of `band` (which holds cv) add up to non-zero.
    fn crossings(&self, proj: &[(f64, f64)], band: usize, cu: f64, cv: f64) -> bool {
        let mut winding = 0i32;
        let edges = &self.edges[self.starts[band] as usize..self.starts[band + 1] as usize];
        for &i in edges {
            let i = i as usize;
            let a = proj[if i == 0 { proj.len() - 1 } else { i - 1 }];
            let e = proj[i];
            let left = (e.0 - a.0) * (cv - a.1) - (cu - a.0) * (e.1 - a.1);
            if a.1 <= cv {
                if e.1 > cv && left > 0.0 {
                    winding += 1;
                }
            } else if e.1 <= cv && left < 0.0 {
                winding -= 1;
            }
        }
        winding != 0
    }
}

/// Winding number of the projected polygon around (cu, cv), counted by
/// quadrants around that point: 0 = (+,+), 1 = (-,+), 2 = (-,-), 3 = (+,-).
#[inline(always)]
fn winding_number(proj: &[(f64, f64)], cu: f64, cv: f64) -> i32 {
    let quadrant = |(u, v): (f64, f64)| -> i32 {
        if u < cu {
            if v < cv { 2 } else { 1 }
        } else if v < cv {
            3
        } else {
            0
        }
    };
    let mut winding = 0i32;
    let mut last = proj[proj.len() - 1];
    let mut lastq = quadrant(last);
    for &cur in proj {
        let q = quadrant(cur);
        if q != lastq {
            if (lastq + 1) & 3 == q {
                winding += 1;
            } else if (q + 1) & 3 == lastq {
                winding -= 1;
            } else {
                // Diagonal jump: which side of the centre does the edge
                // cross the horizontal line through it?
                let right = last.0 - cur.0;
                let left = (last.1 - cur.1) * (cu - last.0);
                if left + last.1 * right > right * cv {
                    winding += 2;
                } else {
                    winding -= 2;
                }
            }
            lastq = q;
        }
        last = cur;
    }
    winding
}

/// Which exact shortcut the inside test of a small polygon may take
/// before the quadrant walk (see `edge_test`).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Shortcut {
    /// More than four vertices, or one not finite (then the box is not
    /// a box of every vertex: `f64::min` skips NaN).
    None,
    /// Inside when certainly on the same side of every edge.
    SameSide,
    /// Convex too (every triangle; a quadrilateral whose corners all
    /// certainly turn the same way): certainly on both sides of edges
    /// means outside.
    Convex,
}

impl Shortcut {
    fn of(proj: &[(f64, f64)]) -> Shortcut {
        if proj.len() > 4 || !proj.iter().all(|&(u, v)| u.is_finite() && v.is_finite()) {
            return Shortcut::None;
        }
        if proj.len() == 3 {
            return Shortcut::Convex;
        }
        // Four corners that each certainly turn the same way (four
        // exterior angles in (0, pi) adding up to a multiple of 2 pi)
        // make a simple convex quadrilateral.
        let n = proj.len();
        let turn = |i: usize| certain_turn(proj[(i + n - 1) % n], proj[i], proj[(i + 1) % n]);
        let first = turn(0);
        if first.is_some() && (1..n).all(|i| turn(i) == first) {
            Shortcut::Convex
        } else {
            Shortcut::SameSide
        }
    }
}

/// Whether the path a, b, c certainly turns left (Some(true)) or right at
/// b, or None when rounding could hide a straight line: Shewchuk's bound
/// on `orient2d` is 3.3e-16 times the sum of the products' magnitudes,
/// here three times over and with room for products that underflow.
fn certain_turn(a: (f64, f64), b: (f64, f64), c: (f64, f64)) -> Option<bool> {
    let (l, r) = ((b.0 - a.0) * (c.1 - a.1), (b.1 - a.1) * (c.0 - a.0));
    let det = l - r;
    (det.abs() > (l.abs() + r.abs()) * 1e-15 + 1e-300).then_some(det > 0.0)
}

/// Relative margin of `edge_test`: 2^-46 in all, with the factor 16 it
/// is applied with (which keeps products from overflowing, see there);
/// ten times the bound proven there.
const SIDE_MARGIN: f64 = 1.0 / (1u64 << 50) as f64;
/// Absolute margin of `edge_test`, for products that underflow: 2^-1000
/// (biased exponent 1023 - 1000).
const SIDE_FLOOR: f64 = f64::from_bits(23 << 52);

/// The quadrant walk's answer (`winding_number(..) != 0`) for most points,
/// from the side of each edge the point is on; None near an edge's line.
///
/// Outside the polygon's box the walk answers 0 with no arithmetic at
/// all: every vertex lands in the same two quadrants (as for a NaN
/// coordinate). Inside the box, of width W and height H, take the edge
/// from a to e and the exact A = eu - au, B = cv - av, C = cu - au,
/// D = ev - av: |A|, |C| <= W and |B|, |D| <= H. With u = 2^-53 the
/// rounding of one operation, g(k) = k u / (1 - k u), and eta = 2^-1075
/// the error of a product that underflows, the computed `side` is
/// fl(fl(fl(A) fl(B)) minus fl(fl(C) fl(D))) = L + e, where L = A B - C D
/// is the exact cross product and |e| <= g(4) 2 W H + 2.01 eta.
/// The walk decides a diagonal step over the same edge by comparing
/// fl(fl(fl(-D) fl(C)) + fl(av fl(-A))) with fl(fl(-A) cv): their exact
/// difference is L too, computed with an error of at most
/// g(4) (W H + 2 V W) + 3.01 eta, V being the box's largest |v|.
/// So |side| > 3 g(4) (W H + V W) + 5.1 eta, which `margin` is over ten
/// times, gives L the sign of `side`, makes L non-zero (the point is on no
/// edge) and the walk's step right. Then the walk counts the exact winding
/// number. Certainly on the left of every edge (or on the right of every
/// one), the point sees every edge turn the same way around it, by less
/// than half a turn: the winding number is not zero. Certainly on both
/// sides of edges of a convex polygon, it is outside.
///
/// The rest: a NaN `side` (from an infinite product: the vertices are
/// finite) is never certain. An infinite `margin` certifies nothing; the
/// factor 16 applied before the scale makes a finite one mean that every
/// product above is at most a sixteenth of the largest float. A
/// zero-length edge (a repeated vertex) has `side` 0: every point of its
/// polygon's box goes to the walk.
#[inline(always)]
fn edge_test<const N: usize>(
    proj: &[(f64, f64); N],
    convex: bool,
    cu: f64,
    cv: f64,
) -> Option<bool> {
    edge_test_with(proj, convex, cu, cv, SIDE_MARGIN, SIDE_FLOOR)
}

/// `edge_test` with its margin's factors as arguments, so that the tests
/// can show what a smaller one gets wrong.
#[inline(always)]
fn edge_test_with<const N: usize>(
    proj: &[(f64, f64); N],
    convex: bool,
    cu: f64,
    cv: f64,
    scale: f64,
    floor: f64,
) -> Option<bool> {
    let (mut umin, mut umax, mut vmin, mut vmax) = (proj[0].0, proj[0].0, proj[0].1, proj[0].1);
    for &(u, v) in &proj[1..] {
        // The vertices are finite: plain comparisons do.
        umin = if u < umin { u } else { umin };
        umax = if u > umax { u } else { umax };
        vmin = if v < vmin { v } else { vmin };
        vmax = if v > vmax { v } else { vmax };
    }
    // `&` rather than `&&`: one branch. Written to fail for NaN too.
    if !((cu >= umin) & (cu <= umax) & (cv >= vmin) & (cv <= vmax)) {
        return Some(false);
    }
    let (w, h) = (umax - umin, vmax - vmin);
    let vmag = if -vmin > vmax { -vmin } else { vmax };
    let margin = (w * h + vmag * w) * 16.0 * scale + floor;
    let (mut certain, mut left, mut right) = (true, true, true);
    let mut a = proj[N - 1];
    for &e in proj {
        // As the banded crossing test computes it.
        let side = (e.0 - a.0) * (cv - a.1) - (cu - a.0) * (e.1 - a.1);
        certain &= side.abs() > margin;
        left &= side > 0.0;
        right &= side < 0.0;
        a = e;
    }
    if !certain {
        None
    } else if left | right {
        Some(true)
    } else {
        convex.then_some(false)
    }
}

/// `poly [SURFACE] POINT...`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "poly",
    params: &[Param::Repeat {
        group: &[Param::Vector("a vertex")],
        max: usize::MAX,
        what: "vertices",
    }],
    build: |a, opts| {
        let points: Vec<Vec3> = (0..a.count()).map(|_| a.vector()).collect();
        Polygon::new(&points, opts.flip).map(Prim::Polygon)
    },
    from_numbers: None,
};

impl Polygon {
    /// `points` in scene-file order. `flip` is rayshade's -f option.
    pub fn new(points: &[Vec3], flip: bool) -> Result<Polygon, BuildError> {
        let degenerate = || BuildError::Degenerate("Degenerate polygon.".into());
        if points.len() < 3 {
            return Err(degenerate());
        }
        // Newell's method.
        let mut n = Vec3::ZERO;
        let mut prev = points[points.len() - 1];
        for &cur in points {
            n.x += (prev.y - cur.y) * (prev.z + cur.z);
            n.y += (prev.z - cur.z) * (prev.x + cur.x);
            n.z += (prev.x - cur.x) * (prev.y + cur.y);
            prev = cur;
        }
        if n.normalize() == 0.0 {
            return Err(degenerate());
        }
        if flip {
            n *= -1.0;
        }
        let (ax, ay, az) = (n.x.abs(), n.y.abs(), n.z.abs());
        let m = ax.max(ay.max(az));
        // Ties go to the earlier axis here (unlike triangles).
        let axis = if m == ax {
            Axis::X
        } else if m == ay {
            Axis::Y
        } else {
            Axis::Z
        };
        let project = |p: Vec3| match axis {
            Axis::X => (p.y, p.z),
            Axis::Y => (p.x, p.z),
            Axis::Z => (p.x, p.y),
        };
        let proj: Vec<(f64, f64)> = points.iter().map(|&p| project(p)).collect();
        let shortcut = Shortcut::of(&proj);
        let bands = (proj.len() > BANDED_VERTICES)
            .then(|| Bands::new(&proj).map(Box::new))
            .flatten();
        Ok(Polygon {
            norm: n,
            d: n.dot(points[0]),
            test: InsideTest { axis, shortcut },
            points: points.into(),
            proj: proj.into_boxed_slice(),
            bands,
        })
    }

    /// The polygon of `view` (of a polygon with no edge index) and its
    /// vertices `points`, as `Polygon::new` made it.
    pub(crate) fn from_view(view: PolyView<'_>, points: &[Vec3]) -> Polygon {
        debug_assert!(view.bands.is_none() && points.len() <= BANDED_VERTICES);
        Polygon {
            norm: *view.norm,
            d: view.d,
            test: view.test,
            points: points.into(),
            proj: view.proj.into(),
            bands: None,
        }
    }

    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// What the polygon's test reads.
    #[inline(always)]
    pub fn view(&self) -> PolyView<'_> {
        PolyView {
            norm: &self.norm,
            d: self.d,
            test: self.test,
            proj: &self.proj,
            bands: self.bands.as_deref(),
        }
    }

    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        self.view().intersect(ray, mindist, maxdist)
    }

    pub fn normal(&self, _pos: Vec3) -> Normal {
        self.view().normal()
    }

    /// Rayshade simply uses x and y as u and v.
    pub fn uv(&self, pos: Vec3, _norm: Vec3) -> UvInfo {
        UvInfo {
            uv: Vec2 { u: pos.x, v: pos.y },
            dpdu: vec3(1.0, 0.0, 0.0),
            dpdv: vec3(0.0, 1.0, 0.0),
        }
    }

    pub fn bounds(&self) -> Bounds {
        vertex_bounds(&self.points)
    }

    pub fn enter(&self, ray: &Ray, mindist: f64, hitdist: f64) -> bool {
        self.view().enter(ray, mindist, hitdist)
    }
}

/// The bounding box of a polygon with vertices `points`, as
/// `Polygon::bounds` makes it.
pub(crate) fn vertex_bounds(points: &[Vec3]) -> Bounds {
    let mut b = Bounds::new(points[0], points[0]);
    for &p in &points[1..] {
        b.include(p);
    }
    b
}

/// How a polygon's inside test goes: the plane it projects on, and the
/// shortcut it may take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct InsideTest {
    axis: Axis,
    shortcut: Shortcut,
}

/// What a polygon's test reads, borrowed: a `Polygon`'s own fields
/// (`Polygon::view`), or a store's copy of them kept inline (`small`).
/// The one test of both.
#[derive(Clone, Copy, Debug)]
pub struct PolyView<'a> {
    norm: &'a Vec3,
    d: f64,
    test: InsideTest,
    proj: &'a [(f64, f64)],
    bands: Option<&'a Bands>,
}

impl<'a> PolyView<'a> {
    /// The view of a polygon with no edge index (at most
    /// `BANDED_VERTICES` vertices), from its parts as `Polygon::view`
    /// gives them.
    #[inline(always)]
    pub(crate) fn small(
        norm: &'a Vec3,
        d: f64,
        test: InsideTest,
        proj: &'a [(f64, f64)],
    ) -> PolyView<'a> {
        PolyView {
            norm,
            d,
            test,
            proj,
            bands: None,
        }
    }

    pub(crate) fn norm(&self) -> &'a Vec3 {
        self.norm
    }
    pub(crate) fn d(&self) -> f64 {
        self.d
    }
    pub(crate) fn test(&self) -> InsideTest {
        self.test
    }
    pub(crate) fn proj(&self) -> &'a [(f64, f64)] {
        self.proj
    }

    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        let k = self.norm.dot(ray.dir);
        if k.abs() < EPSILON {
            return None;
        }
        let dist = (self.d - self.norm.dot(ray.pos)) / k;
        // Branches here, on the distance and the axis, rather than masks:
        // they are mostly well predicted, and a branch predicted lets the
        // processor start the inside test before the division is done.
        if dist < mindist || dist > maxdist {
            return None;
        }
        let (p, d) = (ray.pos, ray.dir);
        let (cu, cv) = match self.test.axis {
            Axis::X => (p.y + dist * d.y, p.z + dist * d.z),
            Axis::Y => (p.x + dist * d.x, p.z + dist * d.z),
            Axis::Z => (p.x + dist * d.x, p.y + dist * d.y),
        };
        // Meshes are mostly triangles and quadrilaterals: a known length
        // lets the compiler unroll the tests (the same operations in the
        // same order).
        let quick = match (self.proj, self.test.shortcut) {
            (&[a, b, c], Shortcut::Convex) => edge_test(&[a, b, c], true, cu, cv),
            (&[a, b, c, d], shortcut @ (Shortcut::Convex | Shortcut::SameSide)) => {
                edge_test(&[a, b, c, d], shortcut == Shortcut::Convex, cu, cv)
            }
            _ => None,
        };
        if let Some(inside) = quick {
            return inside.then_some(dist);
        }
        let inside = match (self.bands, self.proj) {
            (Some(b), proj) => b.inside(proj, cu, cv),
            (None, &[a, b, c]) => winding_number(&[a, b, c], cu, cv) != 0,
            (None, &[a, b, c, d]) => winding_number(&[a, b, c, d], cu, cv) != 0,
            (None, proj) => winding_number(proj, cu, cv) != 0,
        };
        inside.then_some(dist)
    }

    pub fn normal(&self) -> Normal {
        Normal::flat(*self.norm)
    }

    pub fn enter(&self, ray: &Ray, _mindist: f64, hitdist: f64) -> bool {
        enter_by_normal(ray, hitdist, |_| self.normal())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn down(x: f64, y: f64) -> Ray {
        Ray::new(vec3(x, y, 5.0), vec3(0.0, 0.0, -1.0), 0.0)
    }

    /// An L-shaped (concave) hexagon in z = 1, counter-clockwise from +z.
    fn ell() -> Polygon {
        let pts = [
            vec3(0.0, 0.0, 1.0),
            vec3(2.0, 0.0, 1.0),
            vec3(2.0, 1.0, 1.0),
            vec3(1.0, 1.0, 1.0),
            vec3(1.0, 2.0, 1.0),
            vec3(0.0, 2.0, 1.0),
        ];
        Polygon::new(&pts, false).unwrap()
    }

    #[test]
    fn hit_miss_concave() {
        let p = ell();
        assert_eq!(p.intersect(&down(0.5, 0.5), EPSILON, 100.0), Some(4.0));
        assert_eq!(p.intersect(&down(1.5, 0.5), EPSILON, 100.0), Some(4.0));
        assert_eq!(p.intersect(&down(0.5, 1.5), EPSILON, 100.0), Some(4.0));
        // The notch of the L is outside.
        assert_eq!(p.intersect(&down(1.5, 1.5), EPSILON, 100.0), None);
        assert_eq!(p.intersect(&down(3.0, 0.5), EPSILON, 100.0), None);
        assert_eq!(p.intersect(&down(0.5, 0.5), EPSILON, 3.0), None);
        // Edge-on ray in the plane.
        let graze = Ray::new(vec3(-1.0, 0.5, 1.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(p.intersect(&graze, EPSILON, 100.0), None);
        // From below.
        let up = Ray::new(vec3(0.5, 0.5, 0.0), vec3(0.0, 0.0, 1.0), 0.0);
        assert_eq!(p.intersect(&up, EPSILON, 100.0), Some(1.0));
    }

    #[test]
    fn clockwise_winding_also_hits() {
        // The winding number is -1 for clockwise vertices: still inside.
        let pts = [
            vec3(0.0, 0.0, 0.0),
            vec3(0.0, 1.0, 0.0),
            vec3(1.0, 0.0, 0.0),
        ];
        let p = Polygon::new(&pts, false).unwrap();
        assert_eq!(p.norm, vec3(0.0, 0.0, -1.0));
        assert_eq!(p.intersect(&down(0.2, 0.2), EPSILON, 100.0), Some(5.0));
    }

    #[test]
    fn normal_uv_bounds_enter_flip() {
        let p = ell();
        assert_eq!(p.normal(Vec3::ZERO).shading, vec3(0.0, 0.0, 1.0));
        let uv = p.uv(vec3(0.5, 1.5, 1.0), p.norm);
        assert_eq!(uv.uv, Vec2 { u: 0.5, v: 1.5 });
        assert_eq!(
            p.bounds(),
            Bounds::new(vec3(0.0, 0.0, 1.0), vec3(2.0, 2.0, 1.0))
        );
        assert!(p.enter(&down(0.5, 0.5), EPSILON, 4.0));
        let f = Polygon::new(p.points(), true).unwrap();
        assert_eq!(f.norm, vec3(0.0, 0.0, -1.0));
        assert!(!f.enter(&down(0.5, 0.5), EPSILON, 4.0));
    }

    #[test]
    fn degenerate() {
        let e = Polygon::new(&[Vec3::ZERO, vec3(1.0, 0.0, 0.0)], false);
        assert_eq!(e, Err(BuildError::Degenerate("Degenerate polygon.".into())));
        let line = [Vec3::ZERO, vec3(1.0, 0.0, 0.0), vec3(2.0, 0.0, 0.0)];
        let e = Polygon::new(&line, false);
        assert_eq!(e, Err(BuildError::Degenerate("Degenerate polygon.".into())));
    }
}

#[cfg(test)]
mod banded_tests {
    use super::*;

    /// A star with many points, tested with and without the band index:
    /// both inside tests agree away from the edges.
    #[test]
    fn banded_inside_test_agrees_with_the_quadrant_test() {
        let n = 72;
        let pts: Vec<Vec3> = (0..n)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / n as f64;
                let r = if i % 2 == 0 { 2.0 } else { 0.7 };
                vec3(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect();
        let banded = Polygon::new(&pts, false).unwrap();
        assert!(banded.bands.is_some());
        let mut plain = banded.clone();
        plain.bands = None;
        let mut rng = crate::random::Drand48::new(5);
        let mut inside = 0;
        for _ in 0..20000 {
            let (x, y) = (rng.next_f64() * 5.0 - 2.5, rng.next_f64() * 5.0 - 2.5);
            let ray = Ray::new(vec3(x, y, 5.0), vec3(0.0, 0.0, -1.0), 0.0);
            let a = banded.intersect(&ray, EPSILON, 100.0);
            let b = plain.intersect(&ray, EPSILON, 100.0);
            assert_eq!(a, b, "at {x}, {y}");
            inside += a.is_some() as u32;
        }
        assert!(inside > 2000 && inside < 18000, "{inside}");
    }
}

#[cfg(test)]
mod cell_tests {
    use super::*;
    use crate::random::Drand48;

    /// The same polygon with one band of every edge and no settled cell:
    /// the plain crossing test over all edges.
    fn unbanded(b: &Bands, n: usize) -> Bands {
        Bands {
            scale: 0.0,
            col_scale: 0.0,
            cols: 1,
            bands: 1,
            starts: vec![0, n as u32].into_boxed_slice(),
            edges: (0..n as u32).collect(),
            cells: vec![Cell::Edges.bits()].into_boxed_slice(),
            ..b.clone()
        }
    }

    /// A gear: `teeth` teeth, each four vertices, around (cx, cy).
    fn gear(teeth: usize, cx: f64, cy: f64, scale: f64) -> Vec<(f64, f64)> {
        (0..teeth * 4)
            .map(|i| {
                let a =
                    (i as f64 + 0.5 * (i % 2) as f64) * std::f64::consts::TAU / (teeth * 4) as f64;
                let r = if (i / 2) % 2 == 0 { 1.0 } else { 0.8 };
                (cx + scale * r * a.cos(), cy + scale * r * a.sin())
            })
            .collect()
    }

    fn random_polygon(rng: &mut Drand48, n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|_| {
                // Some vertices on a coarse lattice: shared u or v values
                // make horizontal and vertical edges.
                let c = |r: &mut Drand48| {
                    let x = r.next_f64();
                    if x < 0.3 {
                        (x * 10.0).floor() / 3.0
                    } else {
                        x * 3.0
                    }
                };
                (c(rng), c(rng))
            })
            .collect()
    }

    fn nudge(x: f64, ulps: i64) -> f64 {
        if x == 0.0 || !x.is_finite() {
            return x + ulps as f64 * f64::MIN_POSITIVE;
        }
        f64::from_bits((x.to_bits() as i64 + ulps) as u64)
    }

    /// Points all over the box and beyond, and on, at and a few ulps off
    /// the vertices and edges.
    fn check(proj: &[(f64, f64)], rng: &mut Drand48) -> (u32, u32) {
        let Some(b) = Bands::new(proj) else {
            return (0, 0);
        };
        let reference = unbanded(&b, proj.len());
        let (mut settled, mut inside) = (0, 0);
        let mut probe = |cu: f64, cv: f64| {
            let got = b.inside(proj, cu, cv);
            assert_eq!(
                got,
                reference.inside(proj, cu, cv),
                "at {cu:e}, {cv:e} of {proj:?}"
            );
            if cu >= b.umin && cu <= b.umax && cv >= b.vmin && cv <= b.vmax {
                let band = b.band(cv);
                let col = (((cu - b.umin) * b.col_scale) as usize).min(b.cols - 1);
                settled += (b.cell(band, col) != Cell::Edges) as u32;
            }
            inside += got as u32;
        };
        let (w, h) = (b.umax - b.umin, b.vmax - b.vmin);
        for _ in 0..2000 {
            let cu = b.umin - 0.1 * w + 1.2 * w * rng.next_f64();
            let cv = b.vmin - 0.1 * h + 1.2 * h * rng.next_f64();
            probe(cu, cv);
        }
        let mut last = proj[proj.len() - 1];
        for &cur in proj {
            for k in 0..40 {
                let t = if k == 0 { 0.0 } else { rng.next_f64() };
                let (u, v) = (last.0 + t * (cur.0 - last.0), last.1 + t * (cur.1 - last.1));
                for (du, dv) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (3, -2), (-40, 7)] {
                    probe(nudge(u, du), nudge(v, dv));
                }
            }
            last = cur;
        }
        probe(f64::NAN, b.vmin);
        probe(b.umin, f64::NAN);
        probe(f64::INFINITY, b.vmin);
        (settled, inside)
    }

    #[test]
    fn settled_cells_answer_as_the_crossing_test() {
        let mut rng = Drand48::new(11);
        let (mut settled, mut inside) = (0, 0);
        let mut add = |(s, i): (u32, u32)| {
            settled += s;
            inside += i;
        };
        for scale in [1.0, 1e-200, 1e-300, 1e80, 1e95, 3.7e5] {
            add(check(&gear(36, 0.3 * scale, -2.0 * scale, scale), &mut rng));
            // Far from the origin relative to its size.
            add(check(&gear(20, 1e6, 1e6, scale.min(1.0)), &mut rng));
        }
        for n in [17, 24, 60, 144] {
            for _ in 0..20 {
                add(check(&random_polygon(&mut rng, n), &mut rng));
            }
        }
        // Nearly horizontal edges: heights of one ulp, and tiny ones.
        let thin = [
            (0.0, 0.0),
            (1.0, f64::MIN_POSITIVE * 3.0),
            (2.0, 0.0),
            (2.0, 1.0),
            (0.0, 1.0),
        ];
        let mut thin: Vec<_> = thin.into_iter().collect();
        thin.extend((0..15).map(|i| (1.0 - i as f64 / 15.0, nudge(1.0, i % 3))));
        add(check(&thin, &mut rng));
        assert!(settled > 20_000, "{settled}");
        assert!(inside > 50_000, "{inside}");
    }
}

#[cfg(test)]
mod edge_test_tests {
    use super::*;
    use crate::random::Drand48;

    /// `edge_test_with` on a triangle or quadrilateral of any length.
    fn quick(
        proj: &[(f64, f64)],
        convex: bool,
        cu: f64,
        cv: f64,
        margin: (f64, f64),
    ) -> Option<bool> {
        let (scale, floor) = margin;
        match *proj {
            [a, b, c] => edge_test_with(&[a, b, c], convex, cu, cv, scale, floor),
            [a, b, c, d] => edge_test_with(&[a, b, c, d], convex, cu, cv, scale, floor),
            _ => unreachable!(),
        }
    }

    fn nudge(x: f64, ulps: i64) -> f64 {
        if x == 0.0 {
            return ulps as f64 * f64::from_bits(1);
        }
        f64::from_bits((x.to_bits() as i64 + ulps) as u64)
    }

    /// Small polygons of every kind the shortcut sees: triangles, convex
    /// and concave quadrilaterals, bow ties, repeated and collinear
    /// vertices, vertices on a lattice (shared u or v), thin slivers.
    fn random_shape(rng: &mut Drand48) -> Vec<(f64, f64)> {
        let n = if rng.next_f64() < 0.5 { 3 } else { 4 };
        let lattice = rng.next_f64() < 0.3;
        let mut pts: Vec<(f64, f64)> = (0..n)
            .map(|_| {
                let mut c = || {
                    let x = rng.next_f64();
                    if lattice { (x * 4.0).floor() / 3.0 } else { x }
                };
                (c(), c())
            })
            .collect();
        match (rng.next_f64() * 8.0) as u32 {
            0 => pts[1] = pts[0],
            1 => {
                let t = rng.next_f64();
                pts[2] = (
                    pts[0].0 + t * (pts[1].0 - pts[0].0),
                    pts[0].1 + t * (pts[1].1 - pts[0].1),
                );
            }
            2 => pts[2] = (nudge(pts[1].0, 1), nudge(pts[1].1, -2)),
            _ => {}
        }
        pts
    }

    /// Moves a unit-sized shape to `scale`, at `offset` sizes from the
    /// origin.
    fn place(shape: &[(f64, f64)], scale: f64, offset: f64) -> Vec<(f64, f64)> {
        shape
            .iter()
            .map(|&(u, v)| ((u + offset) * scale, (v - 0.7 * offset) * scale))
            .collect()
    }

    /// Probes all over the box and beyond, and on, at and a few ulps off
    /// the vertices and edges; returns (answered, disagreed) over them for
    /// the given margin.
    fn probe(proj: &[(f64, f64)], rng: &mut Drand48, margin: (f64, f64)) -> (u32, u32) {
        let shortcut = Shortcut::of(proj);
        if shortcut == Shortcut::None {
            return (0, 0);
        }
        let convex = shortcut == Shortcut::Convex;
        let (mut answered, mut disagreed) = (0, 0);
        let mut check = |cu: f64, cv: f64| {
            if let Some(inside) = quick(proj, convex, cu, cv, margin) {
                answered += 1;
                disagreed += (inside != (winding_number(proj, cu, cv) != 0)) as u32;
            }
        };
        let fold = |f: fn(f64, f64) -> f64, i: usize| {
            proj.iter()
                .map(|p| if i == 0 { p.0 } else { p.1 })
                .reduce(f)
                .unwrap()
        };
        let (umin, umax) = (fold(f64::min, 0), fold(f64::max, 0));
        let (vmin, vmax) = (fold(f64::min, 1), fold(f64::max, 1));
        let (w, h) = (umax - umin, vmax - vmin);
        for _ in 0..200 {
            check(
                umin - 0.1 * w + 1.2 * w * rng.next_f64(),
                vmin - 0.1 * h + 1.2 * h * rng.next_f64(),
            );
        }
        let mut last = proj[proj.len() - 1];
        for &cur in proj {
            for k in 0..20 {
                let t = if k == 0 { 0.0 } else { rng.next_f64() };
                let (u, v) = (last.0 + t * (cur.0 - last.0), last.1 + t * (cur.1 - last.1));
                for (du, dv) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (3, -2), (-40, 7)] {
                    check(nudge(u, du), nudge(v, dv));
                }
            }
            last = cur;
        }
        for (cu, cv) in [
            (f64::NAN, vmin),
            (umin, f64::NAN),
            (f64::INFINITY, vmin),
            (umin, f64::NEG_INFINITY),
            (umax, vmax),
            (umin, vmin),
        ] {
            check(cu, cv);
        }
        (answered, disagreed)
    }

    /// Every answer of the shortcut is the walk's; it answers most
    /// points; and with no margin it gets some wrong (so that this test
    /// would catch a margin too small).
    #[test]
    fn edge_test_answers_as_the_quadrant_walk() {
        let mut rng = Drand48::new(19);
        let (mut answered, mut unsafe_wrong) = (0, 0);
        for scale in [1.0, 1e-200, 1e-300, 1e-310, 1e80, 1e150, 1e300, 3.7e5] {
            for offset in [0.0, 1.0, 1e3, 1e7, 1e12] {
                for _ in 0..60 {
                    let proj = place(&random_shape(&mut rng), scale, offset);
                    let (a, wrong) = probe(&proj, &mut rng, (SIDE_MARGIN, SIDE_FLOOR));
                    assert_eq!(wrong, 0, "{proj:?}");
                    answered += a;
                    unsafe_wrong += probe(&proj, &mut rng, (0.0, 0.0)).1;
                }
            }
        }
        assert!(answered > 250_000, "{answered}");
        assert!(unsafe_wrong > 0, "{unsafe_wrong}");
    }

    #[test]
    fn shortcuts_by_shape() {
        let of = |p: &[(f64, f64)]| Shortcut::of(p);
        let square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        assert_eq!(of(&square[..3]), Shortcut::Convex);
        assert_eq!(of(&square), Shortcut::Convex);
        let clockwise: Vec<_> = square.iter().rev().copied().collect();
        assert_eq!(of(&clockwise), Shortcut::Convex);
        // A dart, a bow tie, a repeated vertex: on both sides of edges
        // may still be inside, or the shape is not convex for certain.
        assert_eq!(
            of(&[(0.0, 0.0), (2.0, 1.0), (0.0, 2.0), (0.5, 1.0)]),
            Shortcut::SameSide
        );
        assert_eq!(
            of(&[(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)]),
            Shortcut::SameSide
        );
        assert_eq!(
            of(&[(0.0, 0.0), (0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]),
            Shortcut::SameSide
        );
        assert_eq!(
            of(&[(0.0, 0.0), (f64::NAN, 0.0), (0.0, 1.0)]),
            Shortcut::None
        );
        assert_eq!(
            of(&[(0.0, 0.0), (f64::INFINITY, 0.0), (0.0, 1.0)]),
            Shortcut::None
        );
        let pentagon = [(0.0, 0.0), (1.0, 0.0), (1.5, 1.0), (0.5, 2.0), (-0.5, 1.0)];
        assert_eq!(of(&pentagon), Shortcut::None);
    }

    /// Whole intersections, with and without the shortcut: the same hit
    /// or miss and distance, bit for bit, for rays at random and aimed at
    /// the vertices and edges.
    #[test]
    fn intersections_match_the_walk() {
        let mut rng = Drand48::new(7);
        let mut hits = 0;
        for i in 0..400 {
            let mut r = |s: f64| (rng.next_f64() - 0.5) * s;
            let n = 3 + i % 2;
            let offset = vec3(r(10.0), r(10.0), r(10.0)) * if i % 3 == 0 { 1e6 } else { 1.0 };
            let pts: Vec<Vec3> = (0..n)
                .map(|_| offset + vec3(r(2.0), r(2.0), r(2.0)))
                .collect();
            let Ok(fast) = Polygon::new(&pts, false) else {
                continue;
            };
            let plain = Polygon {
                test: InsideTest {
                    shortcut: Shortcut::None,
                    ..fast.test
                },
                ..fast.clone()
            };
            for k in 0..300 {
                let target = if k % 2 == 0 {
                    offset + vec3(r(2.5), r(2.5), r(2.5))
                } else {
                    let (a, b) = (pts[k % n], pts[(k + 1) % n]);
                    a + (b - a) * r(2.0).abs().min(1.0)
                };
                let from = target + vec3(r(8.0), r(8.0), r(8.0));
                let ray = Ray::new(from, target - from, 0.0);
                let got = fast.intersect(&ray, EPSILON, f64::INFINITY);
                let want = plain.intersect(&ray, EPSILON, f64::INFINITY);
                assert_eq!(
                    got.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "{ray:?} {pts:?}"
                );
                hits += got.is_some() as u32;
            }
        }
        assert!(hits > 10_000, "{hits}");
    }
}
