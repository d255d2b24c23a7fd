//! Triangles: flat, Phong-shaded (per-vertex normals), and Phong-shaded
//! with per-vertex (u, v) (the `triangleuv` keyword).
//!
//! The intersection is Snyder & Barr's: the plane hit point is projected on
//! the plane of the normal's dominant axis, and the three barycentric
//! coordinates come from edge vectors pre-divided by that normal component.
//! Rayshade keeps the barycentric coordinates of the last hit in the object
//! for `normal` and `uv`; here they are recomputed from the hit point with
//! the same expressions (the point the renderer passes is `ray.at(t)`,
//! the very value `intersect` tested), so nothing is shared between threads.
//!
//! A `Triangle` keeps only its vertices (and a Phong triangle its vertex
//! data): a million-triangle mesh is parsed into a third of the memory the
//! precomputed form takes. What the test needs (the unit normal, the plane
//! constant, the reciprocal of the dominant normal component) is derived
//! from them with the very operations rayshade's construction used, so every
//! result is bit for bit the same whether it is derived on the spot or kept
//! (`Frame`, which the hierarchy's packed triangles store). The scaled edges
//! are always derived: the construction's sign flips (a turned Phong
//! triangle negates both the edges and the normal component dividing them)
//! cancel exactly, so they are a function of the vertices alone.

use std::sync::Arc;

use super::util::{enter_by_normal, equal};
use super::{BuildError, BuildOptions, Normal, Prim, Syntax, UvInfo, vector_at};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3};
use crate::model::syntax::Param;

/// The dominant axis of a triangle's normal: the projection plane of its
/// inside test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub(crate) fn index(self) -> usize {
        self as usize
    }
    pub(crate) fn from_index(i: usize) -> Axis {
        match i {
            0 => Axis::X,
            1 => Axis::Y,
            _ => Axis::Z,
        }
    }
}

/// Per-vertex data of Phong triangles, out of line to keep flat triangles
/// small, and shared rather than copied by the hierarchy's packed form.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Smooth {
    vnorm: [Vec3; 3],
    /// Vertex (u, v) with the derived surface directions.
    uv: Option<([Vec2; 3], Vec3, Vec3)>,
    /// The vertex normals pointed against the vertex order, and the
    /// triangle was turned to follow them.
    turned: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Triangle {
    pub p: [Vec3; 3],
    smooth: Option<Arc<Smooth>>,
    /// Rayshade's -f: the normal reversed.
    flip: bool,
    axis: Axis,
}

/// What the intersection derives from the vertices: the unit geometric
/// normal, the plane constant (`nrm . p[0]`) and the reciprocal of the
/// dominant component of the unturned edge cross product.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Frame {
    pub nrm: Vec3,
    pub d: f64,
    pub k: f64,
}

/// `triangle [SURFACE] P1 P2 P3`, or with vertex normals (a Phong
/// triangle) `triangle [SURFACE] P1 N1 P2 N2 P3 N3`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "triangle",
    params: &[
        Param::Vector("the first vertex"),
        Param::Vector("the second vertex (or the first normal)"),
        Param::Vector("the third vertex (or the second vertex)"),
        Param::Optional(&[
            Param::Vector("the second normal"),
            Param::Vector("the third vertex"),
            Param::Vector("the third normal"),
        ]),
    ],
    build: |a, opts| {
        let first = a.numbers::<9>();
        if a.count() == 0 {
            return flat_of_numbers(&first, opts);
        }
        let [p1, b, c] = [0, 3, 6].map(|at| vector_at(&first, at));
        let (d, e, f) = (a.vector(), a.vector(), a.vector());
        Triangle::phong([p1, c, e], [b, d, f], opts.flip).map(Prim::Triangle)
    },
    from_numbers: Some(flat_of_numbers),
};

/// `triangle x y z x y z x y z`, without normals.
fn flat_of_numbers(v: &[f64], opts: BuildOptions) -> Result<Prim, BuildError> {
    let [p1, p2, p3] = [0, 3, 6].map(|at| vector_at(v, at));
    Triangle::flat(p1, p2, p3, opts.flip).map(Prim::Triangle)
}

/// `triangleuv [SURFACE] (P N UV) (P N UV) (P N UV)`.
pub const UV_SYNTAX: Syntax = Syntax {
    keyword: "triangleuv",
    params: &[
        Param::Vector("the first vertex"),
        Param::Vector("the first normal"),
        Param::Uv("the first (u, v)"),
        Param::Vector("the second vertex"),
        Param::Vector("the second normal"),
        Param::Uv("the second (u, v)"),
        Param::Vector("the third vertex"),
        Param::Vector("the third normal"),
        Param::Uv("the third (u, v)"),
    ],
    build: |a, opts| {
        let mut p = [Vec3::ZERO; 3];
        let mut n = [Vec3::ZERO; 3];
        let mut uv = [Vec2::default(); 3];
        for i in 0..3 {
            (p[i], n[i], uv[i]) = (a.vector(), a.vector(), a.uv());
        }
        Triangle::phong_uv(p, n, uv, opts.flip).map(Prim::Triangle)
    },
    from_numbers: None,
};

/// The cross product of the first two edges, before any turn: the
/// normal's direction and length.
#[inline(always)]
fn edge_cross(p: &[Vec3; 3]) -> Vec3 {
    (p[1] - p[0]).cross(p[2] - p[1])
}

/// Dominant component (ties go to the later axis, as in rayshade).
fn dominant_axis(v: Vec3) -> Axis {
    let a = Vec3 {
        x: v.x.abs(),
        y: v.y.abs(),
        z: v.z.abs(),
    };
    if a.x > a.y && a.x > a.z {
        Axis::X
    } else if a.y > a.z {
        Axis::Y
    } else {
        Axis::Z
    }
}

#[inline(always)]
fn project(axis: Axis, v: Vec3) -> (f64, f64) {
    match axis {
        Axis::X => (v.y, v.z),
        Axis::Y => (v.x, v.z),
        Axis::Z => (v.x, v.y),
    }
}

/// Barycentric weight of vertex `i` at projected point (q1, q2), not
/// normalized (the three sum to 1 only up to rounding): with `a` the next
/// vertex and `b` the one after, the projected edge from `a` to `b` scaled
/// by `k` (signs folded in so that one formula serves every axis; IEEE
/// negation is exact) against the point's offset from `a`.
#[inline(always)]
fn weight(axis: Axis, k: f64, p: &[Vec3; 3], q1: f64, q2: f64, i: usize) -> f64 {
    let a = p[(i + 1) % 3];
    let b = p[(i + 2) % 3];
    let (eu, ev) = match axis {
        Axis::X => ((b.y - a.y) * k, (b.z - a.z) * k),
        Axis::Y => (-((b.x - a.x) * k), -((b.z - a.z) * k)),
        Axis::Z => ((b.x - a.x) * k, (b.y - a.y) * k),
    };
    let (pu, pv) = project(axis, a);
    eu * (q2 - pv) - ev * (q1 - pu)
}

/// The triangle test on a derived or stored frame: the one definition
/// the plain and the packed triangles share. The vertices are asked for
/// only once the plane is hit within range, which most tests of a mesh's
/// leaves are not.
#[inline(always)]
pub(crate) fn hit(
    f: &Frame,
    axis: Axis,
    vertices: impl FnOnce() -> [Vec3; 3],
    ray: &Ray,
    mindist: f64,
    maxdist: f64,
) -> Option<f64> {
    let k = f.nrm.dot(ray.dir);
    if k.abs() < EPSILON {
        return None;
    }
    let s = (f.d - f.nrm.dot(ray.pos)) / k;
    if s < mindist || s > maxdist {
        return None;
    }
    let p = vertices();
    let (o1, o2) = project(axis, ray.pos);
    let (d1, d2) = project(axis, ray.dir);
    let (q1, q2) = (o1 + s * d1, o2 + s * d2);
    for i in 0..3 {
        let b = weight(axis, f.k, &p, q1, q2, i);
        // Not `contains`: like rayshade, a NaN weight does not reject.
        #[allow(clippy::manual_range_contains)]
        if b < 0.0 || b > 1.0 {
            return None;
        }
    }
    Some(s)
}

/// The box of three vertices, as every triangle reports it.
#[inline]
pub(crate) fn vertex_bounds(p: &[Vec3; 3]) -> Bounds {
    let mut b = Bounds::new(p[0], p[0]);
    b.include(p[1]);
    b.include(p[2]);
    b
}

impl Triangle {
    /// `triangle p1 p2 p3`. `flip` is rayshade's -f option (flip normals).
    pub fn flat(p1: Vec3, p2: Vec3, p3: Vec3, flip: bool) -> Result<Triangle, BuildError> {
        Triangle::build([p1, p2, p3], None, None, flip)
    }

    /// `triangle p1 n1 p2 n2 p3 n3`.
    pub fn phong(p: [Vec3; 3], n: [Vec3; 3], flip: bool) -> Result<Triangle, BuildError> {
        Triangle::build(p, Some(n), None, flip)
    }

    /// `triangleuv p1 n1 uv1 p2 n2 uv2 p3 n3 uv3`.
    pub fn phong_uv(
        p: [Vec3; 3],
        n: [Vec3; 3],
        uv: [Vec2; 3],
        flip: bool,
    ) -> Result<Triangle, BuildError> {
        Triangle::build(p, Some(n), Some(uv), flip)
    }

    fn build(
        p: [Vec3; 3],
        vnorm: Option<[Vec3; 3]>,
        uv: Option<[Vec2; 3]>,
        flip: bool,
    ) -> Result<Triangle, BuildError> {
        let ptmp = edge_cross(&p);
        let mut nrm = ptmp;
        if nrm.normalize() == 0.0 {
            return Err(BuildError::Degenerate("Degenerate triangle.".into()));
        }
        if flip {
            nrm *= -1.0;
        }
        let smooth = match vnorm {
            None => None,
            Some(mut vn) => {
                for n in &mut vn {
                    if n.normalize() == 0.0 {
                        return Err(BuildError::Degenerate("Degenerate vertex normal.".into()));
                    }
                }
                let mut turned = false;
                if flip {
                    for n in &mut vn {
                        *n *= -1.0;
                    }
                } else if vn[0].dot(nrm) < 0.0 {
                    // Rayshade trusts the vertex normals over the vertex
                    // order ("Inconsistant triangle normals"): turn the
                    // triangle around (`frame` negates the normal).
                    turned = true;
                }
                let uv = uv.map(|t| {
                    let (du, dv) = uv_axes(&p, &t);
                    (t, du, dv)
                });
                Some(Arc::new(Smooth {
                    vnorm: vn,
                    uv,
                    turned,
                }))
            }
        };
        Ok(Triangle {
            p,
            smooth,
            flip,
            axis: dominant_axis(ptmp),
        })
    }

    /// Reassembles a triangle from what `frame`, `axis` and `flipped`
    /// and `smooth_data` report of one (the hierarchy's packed form).
    pub(crate) fn from_parts(
        p: [Vec3; 3],
        flip: bool,
        axis: Axis,
        smooth: Option<Arc<Smooth>>,
    ) -> Triangle {
        Triangle {
            p,
            smooth,
            flip,
            axis,
        }
    }

    /// Normal, plane constant and scale, computed as rayshade's
    /// construction computes them: the normalized cross product, reversed
    /// under -f or when the vertex normals turned the triangle (then the
    /// plane constant and the cross product are negated too, which the
    /// dot product and the reciprocal reproduce exactly).
    #[inline]
    pub(crate) fn frame(&self) -> Frame {
        let ptmp = edge_cross(&self.p);
        let mut nrm = ptmp;
        nrm.normalize();
        if self.flip {
            nrm *= -1.0;
        }
        if self.turned_by_normals() {
            nrm *= -1.0;
        }
        let k = match self.axis {
            Axis::X => 1.0 / ptmp.x,
            Axis::Y => 1.0 / ptmp.y,
            Axis::Z => 1.0 / ptmp.z,
        };
        Frame {
            nrm,
            d: nrm.dot(self.p[0]),
            k,
        }
    }

    pub(crate) fn axis(&self) -> Axis {
        self.axis
    }

    pub(crate) fn flipped(&self) -> bool {
        self.flip
    }

    pub(crate) fn smooth_data(&self) -> Option<&Arc<Smooth>> {
        self.smooth.as_ref()
    }

    /// The unit geometric normal (facing as rayshade's construction left it).
    pub fn nrm(&self) -> Vec3 {
        self.frame().nrm
    }

    /// Whether rayshade turned this Phong triangle because its vertex
    /// normals pointed against its vertex order (it says "Inconsistent
    /// triangle normals"). Never under -f, which skips the comparison.
    pub fn turned_by_normals(&self) -> bool {
        self.smooth.as_ref().is_some_and(|s| s.turned)
    }

    fn bary(&self, k: f64, pos: Vec3) -> [f64; 3] {
        let (q1, q2) = project(self.axis, pos);
        [0, 1, 2].map(|i| weight(self.axis, k, &self.p, q1, q2, i))
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        hit(&self.frame(), self.axis, || self.p, ray, mindist, maxdist)
    }

    pub fn normal(&self, pos: Vec3) -> Normal {
        let f = self.frame();
        match &self.smooth {
            None => Normal::flat(f.nrm),
            Some(sm) => {
                let b = self.bary(f.k, pos);
                let v = &sm.vnorm;
                let n = Vec3 {
                    x: b[0] * v[0].x + b[1] * v[1].x + b[2] * v[2].x,
                    y: b[0] * v[0].y + b[1] * v[1].y + b[2] * v[2].y,
                    z: b[0] * v[0].z + b[1] * v[1].z + b[2] * v[2].z,
                };
                Normal {
                    shading: n.normalized(),
                    geometric: f.nrm,
                    smooth: true,
                }
            }
        }
    }

    /// With vertex (u, v): their barycentric blend. Without: v is the
    /// weight of the third vertex and u the share of the second among the
    /// first two (so the first vertex is (0, 0), the second (1, 0), the
    /// third (0, 1)).
    pub fn uv(&self, pos: Vec3, _norm: Vec3) -> UvInfo {
        let k = self.frame().k;
        let mut b = self.bary(k, pos);
        let sum = b[0] + b[1] + b[2];
        for x in &mut b {
            *x /= sum;
        }
        match self.smooth.as_deref().and_then(|s| s.uv.as_ref()) {
            Some((t, du, dv)) => UvInfo {
                uv: Vec2 {
                    u: b[0] * t[0].u + b[1] * t[1].u + b[2] * t[2].u,
                    v: b[0] * t[0].v + b[1] * t[1].v + b[2] * t[2].v,
                },
                dpdu: *du,
                dpdv: *dv,
            },
            None => {
                let v = b[2];
                let u = if equal(v, 1.0) {
                    0.0
                } else {
                    b[1] / (b[0] + b[1])
                };
                // Rayshade's default dpdu: the first edge scaled by k (a
                // turn negates both, which cancels exactly).
                UvInfo {
                    uv: Vec2 { u, v },
                    dpdu: ((self.p[1] - self.p[0]) * k).normalized(),
                    dpdv: (self.p[0] - pos).normalized(),
                }
            }
        }
    }

    pub fn bounds(&self) -> Bounds {
        vertex_bounds(&self.p)
    }

    pub fn enter(&self, ray: &Ray, _mindist: f64, hitdist: f64) -> bool {
        enter_by_normal(ray, hitdist, |p| self.normal(p))
    }

    pub fn is_smooth(&self) -> bool {
        self.smooth.is_some()
    }
}

/// Surface directions of increasing u and v from the vertex (u, v), as
/// rayshade's `TriangleSetdPdUV` finds them: for each coordinate, split the
/// edge between the extreme vertices at the middle vertex's value; the other
/// axis runs from that split point toward the middle vertex.
fn uv_axes(p: &[Vec3; 3], t: &[Vec2; 3]) -> (Vec3, Vec3) {
    let order = |k: [f64; 3]| -> (usize, usize, usize) {
        if k[2] > k[1] {
            if k[1] > k[0] {
                (2, 1, 0)
            } else if k[2] > k[0] {
                (2, 0, 1)
            } else {
                (0, 2, 1)
            }
        } else if k[2] > k[0] {
            (1, 2, 0)
        } else if k[1] > k[0] {
            (1, 0, 2)
        } else {
            (0, 1, 2)
        }
    };
    // Sorted on `key`; the resulting axis measures `other`.
    let axis = |key: [f64; 3], other: [f64; 3]| -> Vec3 {
        let (hi, mid, lo) = order(key);
        if (key[hi] - key[lo]).abs() < EPSILON {
            return Vec3::ZERO;
        }
        let scale = (key[mid] - key[lo]) / (key[hi] - key[lo]);
        let base = p[lo] * (1.0 - scale) + p[hi] * scale;
        let mut a = if other[mid] < (1.0 - scale) * other[lo] + scale * other[hi] {
            base - p[mid]
        } else {
            p[mid] - base
        };
        a.normalize();
        a
    };
    let us = [t[0].u, t[1].u, t[2].u];
    let vs = [t[0].v, t[1].v, t[2].v];
    let dpdv = axis(us, vs);
    let dpdu = axis(vs, us);
    (dpdu, dpdv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    /// The triangle as it was first written, with everything the test
    /// reads precomputed: the derived form must give the very same bits.
    #[allow(dead_code)]
    mod reference {
        use super::super::uv_axes;
        use crate::geom::util::enter_by_normal;
        use crate::geom::util::equal;
        use crate::geom::{Normal, UvInfo};
        use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3};

        #[derive(Clone, Copy, Debug, PartialEq)]
        enum Axis {
            X,
            Y,
            Z,
        }

        #[derive(Clone, Debug, PartialEq)]
        pub struct Smooth {
            vnorm: [Vec3; 3],
            /// Vertex (u, v) with the derived surface directions.
            uv: Option<([Vec2; 3], Vec3, Vec3)>,
            /// The vertex normals pointed against the vertex order, and the
            /// triangle was turned to follow them.
            turned: bool,
        }

        #[derive(Clone, Debug, PartialEq)]
        pub struct Triangle {
            /// Unit geometric normal.
            pub nrm: Vec3,
            pub p: [Vec3; 3],
            d: f64,
            axis: Axis,
            /// Per vertex i: the projected edge leaving the next vertex (edges
            /// divided by the dominant normal component, signs folded in so that
            /// one formula serves every axis), with (pu, pv) that vertex projected:
            /// weight_i = eu[i] (q2 - pv) - ev[i] (q1 - pu). The projected
            /// vertices are not stored: a million-triangle mesh is smaller without.
            eu: [f64; 3],
            ev: [f64; 3],
            /// First scaled edge, rayshade's default dpdu.
            e0: Vec3,
            smooth: Option<Box<Smooth>>,
        }

        impl Triangle {
            /// `triangle p1 p2 p3`. `flip` is rayshade's -f option (flip normals).
            pub fn flat(p1: Vec3, p2: Vec3, p3: Vec3, flip: bool) -> Option<Triangle> {
                Triangle::build([p1, p2, p3], None, None, flip)
            }

            /// `triangle p1 n1 p2 n2 p3 n3`.
            pub fn phong(p: [Vec3; 3], n: [Vec3; 3], flip: bool) -> Option<Triangle> {
                Triangle::build(p, Some(n), None, flip)
            }

            /// `triangleuv p1 n1 uv1 p2 n2 uv2 p3 n3 uv3`.
            pub fn phong_uv(
                p: [Vec3; 3],
                n: [Vec3; 3],
                uv: [Vec2; 3],
                flip: bool,
            ) -> Option<Triangle> {
                Triangle::build(p, Some(n), Some(uv), flip)
            }

            fn build(
                p: [Vec3; 3],
                vnorm: Option<[Vec3; 3]>,
                uv: Option<[Vec2; 3]>,
                flip: bool,
            ) -> Option<Triangle> {
                let mut e = [p[1] - p[0], p[2] - p[1], p[0] - p[2]];
                let mut ptmp = e[0].cross(e[1]);
                let mut nrm = ptmp;
                if nrm.normalize() == 0.0 {
                    return None;
                }
                if flip {
                    nrm *= -1.0;
                }
                let mut d = nrm.dot(p[0]);

                let smooth = match vnorm {
                    None => None,
                    Some(mut vn) => {
                        for n in &mut vn {
                            if n.normalize() == 0.0 {
                                return None;
                            }
                        }
                        let mut turned = false;
                        if flip {
                            for n in &mut vn {
                                *n *= -1.0;
                            }
                        } else if vn[0].dot(nrm) < 0.0 {
                            // Rayshade trusts the vertex normals over the vertex
                            // order ("Inconsistant triangle normals"): turn the
                            // triangle around.
                            nrm *= -1.0;
                            ptmp *= -1.0;
                            d = -d;
                            for x in &mut e {
                                *x *= -1.0;
                            }
                            turned = true;
                        }
                        let uv = uv.map(|t| {
                            let (du, dv) = uv_axes(&p, &t);
                            (t, du, dv)
                        });
                        Some(Box::new(Smooth {
                            vnorm: vn,
                            uv,
                            turned,
                        }))
                    }
                };

                // Dominant normal component (ties go to the later axis, as in rayshade).
                let a = Vec3 {
                    x: ptmp.x.abs(),
                    y: ptmp.y.abs(),
                    z: ptmp.z.abs(),
                };
                let (axis, k) = if a.x > a.y && a.x > a.z {
                    (Axis::X, 1.0 / ptmp.x)
                } else if a.y > a.z {
                    (Axis::Y, 1.0 / ptmp.y)
                } else {
                    (Axis::Z, 1.0 / ptmp.z)
                };
                for x in &mut e {
                    *x *= k;
                }
                let mut tri = Triangle {
                    nrm,
                    p,
                    d,
                    axis,
                    eu: [0.0; 3],
                    ev: [0.0; 3],
                    e0: e[0],
                    smooth,
                };
                for i in 0..3 {
                    let ej = e[(i + 1) % 3];
                    // The Y-axis formula is the negation of the X/Z one: negated
                    // factors give bit-identical results (IEEE negation is exact).
                    (tri.eu[i], tri.ev[i]) = match axis {
                        Axis::X => (ej.y, ej.z),
                        Axis::Y => (-ej.x, -ej.z),
                        Axis::Z => (ej.x, ej.y),
                    };
                }
                Some(tri)
            }

            /// Whether rayshade turned this Phong triangle because its vertex
            /// normals pointed against its vertex order (it says "Inconsistent
            /// triangle normals"). Never under -f, which skips the comparison.
            pub fn turned_by_normals(&self) -> bool {
                self.smooth.as_ref().is_some_and(|s| s.turned)
            }

            /// Barycentric weight of vertex `i` at projected point (q1, q2), not
            /// normalized: the three sum to 1 only up to rounding.
            #[inline(always)]
            fn bary_at(&self, q1: f64, q2: f64, i: usize) -> f64 {
                let (pu, pv) = self.project(self.p[(i + 1) % 3]);
                self.eu[i] * (q2 - pv) - self.ev[i] * (q1 - pu)
            }

            #[inline(always)]
            fn project(&self, v: Vec3) -> (f64, f64) {
                match self.axis {
                    Axis::X => (v.y, v.z),
                    Axis::Y => (v.x, v.z),
                    Axis::Z => (v.x, v.y),
                }
            }

            fn bary(&self, pos: Vec3) -> [f64; 3] {
                let (q1, q2) = self.project(pos);
                [
                    self.bary_at(q1, q2, 0),
                    self.bary_at(q1, q2, 1),
                    self.bary_at(q1, q2, 2),
                ]
            }

            #[inline]
            pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
                let k = self.nrm.dot(ray.dir);
                if k.abs() < EPSILON {
                    return None;
                }
                let s = (self.d - self.nrm.dot(ray.pos)) / k;
                if s < mindist || s > maxdist {
                    return None;
                }
                let (o1, o2) = self.project(ray.pos);
                let (d1, d2) = self.project(ray.dir);
                let (q1, q2) = (o1 + s * d1, o2 + s * d2);
                for i in 0..3 {
                    let b = self.bary_at(q1, q2, i);
                    // Not `contains`: like rayshade, a NaN weight does not reject.
                    #[allow(clippy::manual_range_contains)]
                    if b < 0.0 || b > 1.0 {
                        return None;
                    }
                }
                Some(s)
            }

            pub fn normal(&self, pos: Vec3) -> Normal {
                match &self.smooth {
                    None => Normal::flat(self.nrm),
                    Some(sm) => {
                        let b = self.bary(pos);
                        let v = &sm.vnorm;
                        let n = Vec3 {
                            x: b[0] * v[0].x + b[1] * v[1].x + b[2] * v[2].x,
                            y: b[0] * v[0].y + b[1] * v[1].y + b[2] * v[2].y,
                            z: b[0] * v[0].z + b[1] * v[1].z + b[2] * v[2].z,
                        };
                        Normal {
                            shading: n.normalized(),
                            geometric: self.nrm,
                            smooth: true,
                        }
                    }
                }
            }

            /// With vertex (u, v): their barycentric blend. Without: v is the
            /// weight of the third vertex and u the share of the second among the
            /// first two (so the first vertex is (0, 0), the second (1, 0), the
            /// third (0, 1)).
            pub fn uv(&self, pos: Vec3, _norm: Vec3) -> UvInfo {
                let mut b = self.bary(pos);
                let sum = b[0] + b[1] + b[2];
                for x in &mut b {
                    *x /= sum;
                }
                match self.smooth.as_deref().and_then(|s| s.uv.as_ref()) {
                    Some((t, du, dv)) => UvInfo {
                        uv: Vec2 {
                            u: b[0] * t[0].u + b[1] * t[1].u + b[2] * t[2].u,
                            v: b[0] * t[0].v + b[1] * t[1].v + b[2] * t[2].v,
                        },
                        dpdu: *du,
                        dpdv: *dv,
                    },
                    None => {
                        let v = b[2];
                        let u = if equal(v, 1.0) {
                            0.0
                        } else {
                            b[1] / (b[0] + b[1])
                        };
                        UvInfo {
                            uv: Vec2 { u, v },
                            dpdu: self.e0.normalized(),
                            dpdv: (self.p[0] - pos).normalized(),
                        }
                    }
                }
            }

            pub fn bounds(&self) -> Bounds {
                let mut b = Bounds::new(self.p[0], self.p[0]);
                b.include(self.p[1]);
                b.include(self.p[2]);
                b
            }

            pub fn enter(&self, ray: &Ray, _mindist: f64, hitdist: f64) -> bool {
                enter_by_normal(ray, hitdist, |p| self.normal(p))
            }

            pub fn is_smooth(&self) -> bool {
                self.smooth.is_some()
            }
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }
    fn vclose(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-12
    }
    fn uv2(u: f64, v: f64) -> Vec2 {
        Vec2 { u, v }
    }

    const P: [Vec3; 3] = [
        vec3(0.0, 0.0, 0.0),
        vec3(1.0, 0.0, 0.0),
        vec3(0.0, 1.0, 0.0),
    ];

    fn flat() -> Triangle {
        Triangle::flat(P[0], P[1], P[2], false).unwrap()
    }

    fn down(x: f64, y: f64) -> Ray {
        Ray::new(vec3(x, y, 5.0), vec3(0.0, 0.0, -1.0), 0.0)
    }

    #[test]
    fn hit_miss_edge_grazing() {
        let t = flat();
        assert_eq!(t.intersect(&down(0.25, 0.25), EPSILON, 100.0), Some(5.0));
        assert_eq!(t.intersect(&down(0.75, 0.75), EPSILON, 100.0), None);
        assert_eq!(t.intersect(&down(-0.1, 0.5), EPSILON, 100.0), None);
        // On the hypotenuse the first weight is exactly 0: still a hit.
        assert_eq!(t.intersect(&down(0.5, 0.5), EPSILON, 100.0), Some(5.0));
        // In the plane: parallel, no hit.
        let graze = Ray::new(vec3(-1.0, 0.2, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(t.intersect(&graze, EPSILON, 100.0), None);
        // From below (one-sided only in its normal, not in hits).
        let up = Ray::new(vec3(0.25, 0.25, -1.0), vec3(0.0, 0.0, 1.0), 0.0);
        assert_eq!(t.intersect(&up, EPSILON, 100.0), Some(1.0));
        assert_eq!(t.intersect(&down(0.25, 0.25), EPSILON, 4.0), None);
    }

    #[test]
    fn flat_normal_uv_bounds_enter() {
        let t = flat();
        // Counter-clockwise seen from +z: normal +z.
        let n = t.normal(vec3(0.25, 0.25, 0.0));
        assert_eq!(n, Normal::flat(vec3(0.0, 0.0, 1.0)));
        // Weights at (1/4, 1/4) are (1/2, 1/4, 1/4): v = 1/4, u = 1/4 / 3/4.
        let uv = t.uv(vec3(0.25, 0.25, 0.0), n.shading).uv;
        assert!(close(uv.u, 1.0 / 3.0) && close(uv.v, 0.25));
        assert_eq!(t.uv(P[1], n.shading).uv, uv2(1.0, 0.0));
        // At the third vertex v == 1 and u is forced to 0.
        assert_eq!(t.uv(P[2], n.shading).uv, uv2(0.0, 1.0));
        assert_eq!(
            t.bounds(),
            Bounds::new(vec3(0.0, 0.0, 0.0), vec3(1.0, 1.0, 0.0))
        );
        assert!(t.enter(&down(0.25, 0.25), EPSILON, 5.0));
        let up = Ray::new(vec3(0.25, 0.25, -1.0), vec3(0.0, 0.0, 1.0), 0.0);
        assert!(!t.enter(&up, EPSILON, 1.0));
    }

    #[test]
    fn y_dominant_triangle() {
        // In the plane y = 0, normal +y: exercises the folded-sign formula.
        let t =
            Triangle::flat(Vec3::ZERO, vec3(0.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), false).unwrap();
        assert_eq!(t.nrm(), vec3(0.0, 1.0, 0.0));
        let r = Ray::new(vec3(0.25, 5.0, 0.25), vec3(0.0, -1.0, 0.0), 0.0);
        assert_eq!(t.intersect(&r, EPSILON, 100.0), Some(5.0));
        let miss = Ray::new(vec3(0.75, 5.0, 0.75), vec3(0.0, -1.0, 0.0), 0.0);
        assert_eq!(t.intersect(&miss, EPSILON, 100.0), None);
        // Weights: vertex 1 is (0,0,1) -> 1/4 (from z), vertex 2 -> 1/4.
        let uv = t.uv(vec3(0.25, 0.0, 0.25), t.nrm()).uv;
        assert!(close(uv.u, 1.0 / 3.0) && close(uv.v, 0.25));
    }

    #[test]
    fn flip_reverses_normal() {
        let t = Triangle::flat(P[0], P[1], P[2], true).unwrap();
        assert_eq!(t.normal(Vec3::ZERO).geometric, vec3(0.0, 0.0, -1.0));
        assert_eq!(t.intersect(&down(0.25, 0.25), EPSILON, 100.0), Some(5.0));
    }

    fn vnorms() -> [Vec3; 3] {
        [
            vec3(0.0, 0.0, 1.0),
            vec3(1.0, 0.0, 1.0),
            vec3(0.0, 1.0, 1.0),
        ]
    }

    #[test]
    fn phong_interpolates_recomputed_weights() {
        let t = Triangle::phong(P, vnorms(), false).unwrap();
        let r = down(0.25, 0.25);
        let d = t.intersect(&r, EPSILON, 100.0).unwrap();
        let n = t.normal(r.at(d));
        // 1/2 n0 + 1/4 n1/|n1| + 1/4 n2/|n2|, normalized.
        let s = 0.25 / 2f64.sqrt();
        let want = vec3(s, s, 0.5 + 2.0 * s).normalized();
        assert!(vclose(n.shading, want));
        assert_eq!(n.geometric, vec3(0.0, 0.0, 1.0));
        assert!(n.smooth);
        // At a vertex the shading normal is that vertex's.
        assert!(vclose(
            t.normal(P[1]).shading,
            vec3(1.0, 0.0, 1.0).normalized()
        ));
    }

    #[test]
    fn phong_trusts_vertex_normals_and_flips() {
        // Vertex normals facing -z although the vertices wind around +z.
        let down_n = [vec3(0.0, 0.0, -1.0); 3];
        let t = Triangle::phong(P, down_n, false).unwrap();
        assert_eq!(t.nrm(), vec3(0.0, 0.0, -1.0));
        assert_eq!(t.intersect(&down(0.25, 0.25), EPSILON, 100.0), Some(5.0));
        let uv = t.uv(vec3(0.25, 0.25, 0.0), t.nrm()).uv;
        assert!(close(uv.u, 1.0 / 3.0) && close(uv.v, 0.25));
        // With the flip flag the vertex normals are reversed instead.
        let f = Triangle::phong(P, vnorms(), true).unwrap();
        assert_eq!(f.nrm(), vec3(0.0, 0.0, -1.0));
        assert!(vclose(f.normal(P[0]).shading, vec3(0.0, 0.0, -1.0)));
        // The first was turned by its normals; under -f nothing is
        // compared, and the agreeing triangle needs no turn.
        assert!(t.turned_by_normals() && !f.turned_by_normals());
        assert!(
            !Triangle::phong(P, vnorms(), false)
                .unwrap()
                .turned_by_normals()
        );
    }

    #[test]
    fn triangleuv_blends_and_derives_axes() {
        let uvs = [uv2(0.0, 0.0), uv2(1.0, 0.0), uv2(0.0, 1.0)];
        let t = Triangle::phong_uv(P, vnorms(), uvs, false).unwrap();
        let info = t.uv(vec3(0.25, 0.25, 0.0), t.nrm());
        assert!(close(info.uv.u, 0.25) && close(info.uv.v, 0.25));
        // u grows along +x, v along +y for this layout.
        assert!(vclose(info.dpdu, vec3(1.0, 0.0, 0.0)));
        assert!(vclose(info.dpdv, vec3(0.0, 1.0, 0.0)));
        // Equal u everywhere: the v axis is degenerate (zero).
        let same_u = [uv2(0.5, 0.0), uv2(0.5, 0.5), uv2(0.5, 1.0)];
        let t = Triangle::phong_uv(P, vnorms(), same_u, false).unwrap();
        assert_eq!(t.uv(P[0], t.nrm()).dpdv, Vec3::ZERO);
    }

    #[test]
    fn degenerate() {
        let e = Triangle::flat(P[0], P[1], vec3(2.0, 0.0, 0.0), false);
        assert_eq!(
            e,
            Err(BuildError::Degenerate("Degenerate triangle.".into()))
        );
        let mut n = vnorms();
        n[2] = Vec3::ZERO;
        let e = Triangle::phong(P, n, false);
        assert_eq!(
            e,
            Err(BuildError::Degenerate("Degenerate vertex normal.".into()))
        );
    }

    /// Hits, normals, (u, v), boxes and entering decisions derived from
    /// the vertices are bit for bit those of the precomputed triangle, on
    /// random flat, reversed, Phong (turned or not) and `triangleuv`
    /// triangles of every dominant axis, on random rays and on rays aimed
    /// at the triangles (so that most hit) and at their edges.
    #[test]
    fn derived_frame_matches_the_precomputed_triangle() {
        let mut rng = crate::random::Drand48::new(5);
        let mut r = move || rng.next_f64() * 2.0 - 1.0;
        let (mut hits, mut checked) = (0, 0);
        for k in 0..3000 {
            let scale = [1.0, 1e-3, 1e3][k % 3];
            let mut v = || vec3(r(), r(), r()) * scale;
            let p = [v(), v(), v()];
            let n = [
                vec3(r(), r(), r()),
                vec3(r(), r(), r()),
                vec3(r(), r(), r()),
            ];
            let uv = [uv2(r(), r()), uv2(r(), r()), uv2(r(), r())];
            let flip = k % 5 == 0;
            let (new, old) = match k % 3 {
                0 => (
                    Triangle::flat(p[0], p[1], p[2], flip).ok(),
                    reference::Triangle::flat(p[0], p[1], p[2], flip),
                ),
                1 => (
                    Triangle::phong(p, n, flip).ok(),
                    reference::Triangle::phong(p, n, flip),
                ),
                _ => (
                    Triangle::phong_uv(p, n, uv, flip).ok(),
                    reference::Triangle::phong_uv(p, n, uv, flip),
                ),
            };
            let built = (new.is_some(), old.is_some());
            let (Some(t), Some(o)) = (new, old) else {
                assert_eq!(built.0, built.1, "both build or neither");
                continue;
            };
            assert_eq!(t.bounds(), o.bounds());
            assert_eq!(t.nrm().map_bits(), o.nrm.map_bits());
            assert_eq!(t.turned_by_normals(), o.turned_by_normals());
            for j in 0..20 {
                let from = vec3(r(), r(), r()) * (3.0 * scale);
                let target = match j % 4 {
                    0 => vec3(r(), r(), r()) * scale,
                    // A point of the triangle, or of an edge.
                    1 => p[0] * 0.2 + p[1] * 0.3 + p[2] * 0.5,
                    2 => p[1] * 0.5 + p[2] * 0.5,
                    _ => p[j % 3],
                };
                let ray = Ray::new(from, (target - from).normalized(), 0.0);
                let (a, b) = (
                    t.intersect(&ray, EPSILON * scale, 1e9),
                    o.intersect(&ray, EPSILON * scale, 1e9),
                );
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{k} {j}");
                checked += 1;
                if let Some(d) = a {
                    hits += 1;
                    let pos = ray.at(d);
                    let (na, nb) = (t.normal(pos), o.normal(pos));
                    assert_eq!(
                        (na.shading.map_bits(), na.geometric.map_bits(), na.smooth),
                        (nb.shading.map_bits(), nb.geometric.map_bits(), nb.smooth)
                    );
                    let (ua, ub) = (t.uv(pos, na.shading), o.uv(pos, nb.shading));
                    assert_eq!(
                        (
                            ua.uv.u.to_bits(),
                            ua.uv.v.to_bits(),
                            ua.dpdu.map_bits(),
                            ua.dpdv.map_bits()
                        ),
                        (
                            ub.uv.u.to_bits(),
                            ub.uv.v.to_bits(),
                            ub.dpdu.map_bits(),
                            ub.dpdv.map_bits()
                        )
                    );
                    assert_eq!(t.enter(&ray, EPSILON, d), o.enter(&ray, EPSILON, d));
                }
            }
        }
        assert!(hits > checked / 4, "{hits} of {checked}");
    }

    /// Bit patterns of a vector, so that comparisons see -0 and NaN.
    trait MapBits {
        fn map_bits(self) -> [u64; 3];
    }
    impl MapBits for Vec3 {
        fn map_bits(self) -> [u64; 3] {
            [self.x.to_bits(), self.y.to_bits(), self.z.to_bits()]
        }
    }
}
