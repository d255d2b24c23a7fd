//! Vectors, colours, rays, bounding boxes and affine transforms.
//!
//! Everything is `f64`, as in rayshade, so that formulas ported from the C
//! program round the same way.

use std::ops::{Add, AddAssign, Div, Index, IndexMut, Mul, MulAssign, Neg, Sub, SubAssign};

/// Rayshade's EPSILON: distances below it count as self-intersection.
pub const EPSILON: f64 = 0.00001;
/// Rayshade's FAR_AWAY: "no hit" distance.
pub const FAR_AWAY: f64 = 1.0e14;

/// Degrees to radians rounded as rayshade's `deg2rad` macro does: the product
/// with pi first, then the division by 180. `f64::to_radians` multiplies by a
/// rounded pi/180 instead, which differs in the last bit for about a quarter
/// of the half-degree angles (1.5, 3, 6, ...).
pub fn deg2rad(deg: f64) -> f64 {
    deg * std::f64::consts::PI / 180.0
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

pub const fn vec3(x: f64, y: f64, z: f64) -> Vec3 {
    Vec3 { x, y, z }
}

impl Vec3 {
    pub const ZERO: Vec3 = vec3(0.0, 0.0, 0.0);

    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    pub fn cross(self, o: Vec3) -> Vec3 {
        vec3(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    pub fn length(self) -> f64 {
        self.dot(self).sqrt()
    }
    /// Normalizes in place and returns the former length, like rayshade's
    /// `VecNormalize`: a vector shorter than EPSILON is left alone and 0
    /// returned.
    pub fn normalize(&mut self) -> f64 {
        let len = self.length();
        if len.abs() < EPSILON {
            return 0.0;
        }
        *self = *self / len;
        len
    }
    pub fn normalized(self) -> Vec3 {
        let mut v = self;
        v.normalize();
        v
    }
    pub fn mul_elem(self, o: Vec3) -> Vec3 {
        vec3(self.x * o.x, self.y * o.y, self.z * o.z)
    }
    pub fn min(self, o: Vec3) -> Vec3 {
        vec3(self.x.min(o.x), self.y.min(o.y), self.z.min(o.z))
    }
    pub fn max(self, o: Vec3) -> Vec3 {
        vec3(self.x.max(o.x), self.y.max(o.y), self.z.max(o.z))
    }
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    fn add(self, o: Vec3) -> Vec3 {
        vec3(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl AddAssign for Vec3 {
    fn add_assign(&mut self, o: Vec3) {
        *self = *self + o;
    }
}
impl Sub for Vec3 {
    type Output = Vec3;
    fn sub(self, o: Vec3) -> Vec3 {
        vec3(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl SubAssign for Vec3 {
    fn sub_assign(&mut self, o: Vec3) {
        *self = *self - o;
    }
}
impl Mul<f64> for Vec3 {
    type Output = Vec3;
    fn mul(self, s: f64) -> Vec3 {
        vec3(self.x * s, self.y * s, self.z * s)
    }
}
impl Mul<Vec3> for f64 {
    type Output = Vec3;
    fn mul(self, v: Vec3) -> Vec3 {
        v * self
    }
}
impl MulAssign<f64> for Vec3 {
    fn mul_assign(&mut self, s: f64) {
        *self = *self * s;
    }
}
impl Div<f64> for Vec3 {
    type Output = Vec3;
    fn div(self, s: f64) -> Vec3 {
        vec3(self.x / s, self.y / s, self.z / s)
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    fn neg(self) -> Vec3 {
        vec3(-self.x, -self.y, -self.z)
    }
}
impl Index<usize> for Vec3 {
    type Output = f64;
    fn index(&self, i: usize) -> &f64 {
        match i {
            0 => &self.x,
            1 => &self.y,
            _ => &self.z,
        }
    }
}
impl IndexMut<usize> for Vec3 {
    fn index_mut(&mut self, i: usize) -> &mut f64 {
        match i {
            0 => &mut self.x,
            1 => &mut self.y,
            _ => &mut self.z,
        }
    }
}

/// An RGB colour, channels nominally in [0, 1] but unclamped while shading.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
}

pub const fn rgb(r: f64, g: f64, b: f64) -> Color {
    Color { r, g, b }
}

impl Color {
    pub const BLACK: Color = rgb(0.0, 0.0, 0.0);
    pub const WHITE: Color = rgb(1.0, 1.0, 1.0);
    pub fn gray(v: f64) -> Color {
        rgb(v, v, v)
    }
    pub fn scale(self, s: f64) -> Color {
        rgb(self.r * s, self.g * s, self.b * s)
    }
    pub fn max_channel(self) -> f64 {
        self.r.max(self.g).max(self.b)
    }
}
impl Add for Color {
    type Output = Color;
    fn add(self, o: Color) -> Color {
        rgb(self.r + o.r, self.g + o.g, self.b + o.b)
    }
}
impl AddAssign for Color {
    fn add_assign(&mut self, o: Color) {
        *self = *self + o;
    }
}
impl Sub for Color {
    type Output = Color;
    fn sub(self, o: Color) -> Color {
        rgb(self.r - o.r, self.g - o.g, self.b - o.b)
    }
}
/// Channel-wise product.
impl Mul for Color {
    type Output = Color;
    fn mul(self, o: Color) -> Color {
        rgb(self.r * o.r, self.g * o.g, self.b * o.b)
    }
}
impl Mul<f64> for Color {
    type Output = Color;
    fn mul(self, s: f64) -> Color {
        self.scale(s)
    }
}
impl MulAssign<f64> for Color {
    fn mul_assign(&mut self, s: f64) {
        *self = self.scale(s);
    }
}

/// Texture coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec2 {
    pub u: f64,
    pub v: f64,
}

#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub pos: Vec3,
    pub dir: Vec3,
    /// The instant this ray samples, for animation and motion blur.
    pub time: f64,
    /// The frame being rendered (the scene language's `frame`).
    pub frame: f64,
}

impl Ray {
    /// Whether origin and direction are finite numbers (no NaN, no
    /// infinity).
    #[inline]
    // `x - x` on purpose: see below.
    #[allow(clippy::eq_op)]
    pub fn is_finite(&self) -> bool {
        // x - x is 0 for a finite x and NaN for NaN or an infinity: one
        // sum and one comparison, without a branch per component.
        let (p, d) = (self.pos, self.dir);
        let z = (p.x - p.x) + (p.y - p.y) + (p.z - p.z) + (d.x - d.x) + (d.y - d.y) + (d.z - d.z);
        z == 0.0
    }
    pub fn new(pos: Vec3, dir: Vec3, time: f64) -> Ray {
        Ray {
            pos,
            dir,
            time,
            frame: 0.0,
        }
    }
    /// A new ray at the same instant and frame as this one.
    pub fn spawn(&self, pos: Vec3, dir: Vec3) -> Ray {
        Ray { pos, dir, ..*self }
    }
    pub fn at(&self, t: f64) -> Vec3 {
        self.pos + self.dir * t
    }
    /// The reciprocal of each direction component, for box tests.
    pub fn inv_dir(&self) -> [f64; 3] {
        [1.0 / self.dir.x, 1.0 / self.dir.y, 1.0 / self.dir.z]
    }
}

/// Axis-aligned box. An empty box has `min > max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub const EMPTY: Bounds = Bounds {
        min: vec3(f64::INFINITY, f64::INFINITY, f64::INFINITY),
        max: vec3(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY),
    };
    pub fn new(min: Vec3, max: Vec3) -> Bounds {
        Bounds { min, max }
    }
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }
    pub fn union(&self, o: &Bounds) -> Bounds {
        Bounds::new(self.min.min(o.min), self.max.max(o.max))
    }
    pub fn include(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    pub fn intersection(&self, o: &Bounds) -> Bounds {
        Bounds::new(self.min.max(o.min), self.max.min(o.max))
    }
    pub fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    pub fn is_finite(&self) -> bool {
        self.min.is_finite() && self.max.is_finite()
    }
    pub fn surface_area(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        let d = self.max - self.min;
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }
    pub fn contains(&self, p: Vec3) -> bool {
        p.x >= self.min.x
            && p.x <= self.max.x
            && p.y >= self.min.y
            && p.y <= self.max.y
            && p.z >= self.min.z
            && p.z <= self.max.z
    }
    /// Bounds of this box after an affine transform (all eight corners).
    pub fn transformed(&self, m: &Matrix) -> Bounds {
        if self.is_empty() {
            return *self;
        }
        let mut out = Bounds::EMPTY;
        for i in 0..8 {
            let p = vec3(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            );
            out.include(m.point(p));
        }
        out
    }
    /// Slab test: the parametric interval of the ray inside the box, clipped
    /// to `[tmin, tmax]`, or `None` when they do not overlap.
    pub fn ray_interval(&self, ray: &Ray, tmin: f64, tmax: f64) -> Option<(f64, f64)> {
        self.ray_interval_inv(ray, &ray.inv_dir(), tmin, tmax)
    }

    /// `ray_interval` with the reciprocal of the ray's direction already
    /// computed, for many boxes tested against one ray.
    #[inline]
    pub fn ray_interval_inv(
        &self,
        ray: &Ray,
        inv: &[f64; 3],
        tmin: f64,
        tmax: f64,
    ) -> Option<(f64, f64)> {
        let mut t0 = tmin;
        let mut t1 = tmax;
        #[allow(clippy::needless_range_loop)] // the axis indexes four things
        for a in 0..3 {
            let mut near = (self.min[a] - ray.pos[a]) * inv[a];
            let mut far = (self.max[a] - ray.pos[a]) * inv[a];
            if near > far {
                std::mem::swap(&mut near, &mut far);
            }
            // NaN (0 * inf) leaves the bound unchanged, as a ray parallel to
            // and inside a slab should.
            if near > t0 {
                t0 = near;
            }
            if far < t1 {
                t1 = far;
            }
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}

/// An affine transform: a 3x3 matrix applied to row vectors (rayshade's
/// convention, `p' = p * M + t`) plus a translation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Matrix {
    pub m: [[f64; 3]; 3],
    pub t: Vec3,
}

impl Matrix {
    pub const IDENTITY: Matrix = Matrix {
        m: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        t: Vec3::ZERO,
    };

    pub fn translation(v: Vec3) -> Matrix {
        Matrix {
            t: v,
            ..Matrix::IDENTITY
        }
    }
    pub fn scale(v: Vec3) -> Matrix {
        Matrix {
            m: [[v.x, 0.0, 0.0], [0.0, v.y, 0.0], [0.0, 0.0, v.z]],
            t: Vec3::ZERO,
        }
    }
    /// Rotation counter-clockwise by `theta` radians about `axis`, as
    /// rayshade's `RotationMatrix` builds it.
    pub fn rotation(axis: Vec3, theta: f64) -> Matrix {
        let n = axis.normalized();
        let (s, c) = (theta.sin(), theta.cos());
        let (x, y, z) = (n.x, n.y, n.z);
        // Written term for term as rayshade does, so it rounds the same.
        Matrix {
            m: [
                [
                    x * x + (1.0 - x * x) * c,
                    x * y * (1.0 - c) + z * s,
                    x * z * (1.0 - c) - y * s,
                ],
                [
                    x * y * (1.0 - c) - z * s,
                    y * y + (1.0 - y * y) * c,
                    y * z * (1.0 - c) + x * s,
                ],
                [
                    x * z * (1.0 - c) + y * s,
                    y * z * (1.0 - c) - x * s,
                    z * z + (1.0 - z * z) * c,
                ],
            ],
            t: Vec3::ZERO,
        }
    }
    /// The general matrix of the `transform` keyword: rows as written.
    pub fn from_rows(r0: Vec3, r1: Vec3, r2: Vec3, t: Vec3) -> Matrix {
        Matrix {
            m: [[r0.x, r0.y, r0.z], [r1.x, r1.y, r1.z], [r2.x, r2.y, r2.z]],
            t,
        }
    }

    pub fn point(&self, p: Vec3) -> Vec3 {
        self.vector(p) + self.t
    }
    pub fn vector(&self, v: Vec3) -> Vec3 {
        let m = &self.m;
        vec3(
            v.x * m[0][0] + v.y * m[1][0] + v.z * m[2][0],
            v.x * m[0][1] + v.y * m[1][1] + v.z * m[2][1],
            v.x * m[0][2] + v.y * m[1][2] + v.z * m[2][2],
        )
    }
    /// Multiplies by the transpose of the 3x3 part. Normals transform with
    /// the transpose of the *inverse*: call this on the inverse matrix.
    pub fn transpose_vector(&self, v: Vec3) -> Vec3 {
        let m = &self.m;
        vec3(
            v.x * m[0][0] + v.y * m[0][1] + v.z * m[0][2],
            v.x * m[1][0] + v.y * m[1][1] + v.z * m[1][2],
            v.x * m[2][0] + v.y * m[2][1] + v.z * m[2][2],
        )
    }
    /// `self` then `o`: (p * self) * o.
    pub fn then(&self, o: &Matrix) -> Matrix {
        let a = &self.m;
        let b = &o.m;
        let mut m = [[0.0; 3]; 3];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
            }
        }
        Matrix {
            m,
            t: o.point(self.t),
        }
    }
    pub fn determinant(&self) -> f64 {
        let m = &self.m;
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }
    /// The inverse, or `None` for a singular matrix.
    pub fn inverse(&self) -> Option<Matrix> {
        let d = self.determinant();
        if d == 0.0 || !d.is_finite() {
            return None;
        }
        let m = &self.m;
        let inv = [
            [
                (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / d,
                (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / d,
                (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / d,
            ],
            [
                (m[1][2] * m[2][0] - m[1][0] * m[2][2]) / d,
                (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / d,
                (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / d,
            ],
            [
                (m[1][0] * m[2][1] - m[1][1] * m[2][0]) / d,
                (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / d,
                (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / d,
            ],
        ];
        let lin = Matrix {
            m: inv,
            t: Vec3::ZERO,
        };
        let t = -lin.vector(self.t);
        Some(Matrix { m: inv, t })
    }
}

/// A transform with its inverse, as rayshade's `Trans` keeps both.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// object space -> parent space
    pub fwd: Matrix,
    /// parent space -> object space
    pub inv: Matrix,
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        fwd: Matrix::IDENTITY,
        inv: Matrix::IDENTITY,
    };
    pub fn new(fwd: Matrix) -> Option<Transform> {
        Some(Transform {
            fwd,
            inv: fwd.inverse()?,
        })
    }
    /// `self` applied first, then `o`.
    pub fn then(&self, o: &Transform) -> Transform {
        Transform {
            fwd: self.fwd.then(&o.fwd),
            inv: o.inv.then(&self.inv),
        }
    }
    pub fn inverted(&self) -> Transform {
        Transform {
            fwd: self.inv,
            inv: self.fwd,
        }
    }
    /// Object-space normal to parent space (inverse transpose), not normalized.
    pub fn normal_to_parent(&self, n: Vec3) -> Vec3 {
        self.inv.transpose_vector(n)
    }
    /// Parent-space normal to object space, not normalized.
    pub fn normal_to_object(&self, n: Vec3) -> Vec3 {
        self.fwd.transpose_vector(n)
    }
    /// Ray from parent space into object space. The direction is not
    /// renormalized, so distances along it stay the parent's distances.
    pub fn ray_to_object(&self, r: &Ray) -> Ray {
        r.spawn(self.inv.point(r.pos), self.inv.vector(r.dir))
    }
}

/// Two unit vectors perpendicular to `v` (which need not be unit length)
/// and to each other, with `u x w` along `v`, chosen as rayshade's
/// `VecCoordSys` chooses them. A zero `v` leaves `u` unnormalized, as in
/// rayshade (which warns).
pub fn coord_sys(v: Vec3) -> (Vec3, Vec3) {
    let mut u = vec3(-v.y, v.x, 0.0);
    if u.normalize() == 0.0 {
        u = vec3(v.z, 0.0, -v.x);
        u.normalize();
    }
    (u, v.cross(u).normalized())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_rejects_tiny_vectors() {
        let mut v = vec3(1e-6, 0.0, 0.0);
        assert_eq!(v.normalize(), 0.0);
        assert_eq!(v, vec3(1e-6, 0.0, 0.0));
        let mut w = vec3(3.0, 0.0, 4.0);
        assert_eq!(w.normalize(), 5.0);
        assert_eq!(w, vec3(0.6, 0.0, 0.8));
    }

    #[test]
    fn coord_sys_is_orthonormal() {
        for v in [
            vec3(0.0, 0.0, 1.0),
            vec3(1.0, 2.0, 3.0),
            vec3(0.0, 0.0, -2.0),
        ] {
            let (u, w) = coord_sys(v);
            assert!(u.dot(v).abs() < 1e-12 && w.dot(v).abs() < 1e-12 && u.dot(w).abs() < 1e-12);
            assert!((u.length() - 1.0).abs() < 1e-12 && (w.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn coord_sys_is_right_handed() {
        // For n = z the first choice (-n.y, n.x, 0) is zero, so rayshade
        // falls back to (n.z, 0, -n.x) = (1, 0, 0); then v = n x u = (0, 1, 0).
        let (u, v) = coord_sys(vec3(0.0, 0.0, 1.0));
        assert_eq!(u, vec3(1.0, 0.0, 0.0));
        assert_eq!(v, vec3(0.0, 1.0, 0.0));
        let n = vec3(1.0, 2.0, 3.0);
        let (u, v) = coord_sys(n);
        assert!(u.dot(n).abs() < 1e-12 && v.dot(n).abs() < 1e-12);
        assert!(u.cross(v).dot(n) > 0.0);
    }

    #[test]
    fn deg2rad_rounds_like_rayshade() {
        // Bit patterns of deg2rad(1.5) and deg2rad(3) from the C macro
        // (gcc -O2, x86-64); to_radians gives ...bd6 for both.
        assert_eq!(deg2rad(1.5).to_bits(), 0x3f9acee9f37bebd5);
        assert_eq!(deg2rad(3.0).to_bits(), 0x3faacee9f37bebd5);
        assert_ne!(deg2rad(1.5), 1.5f64.to_radians());
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-9
    }

    #[test]
    fn rotation_is_counter_clockwise_about_z() {
        let r = Matrix::rotation(vec3(0.0, 0.0, 1.0), std::f64::consts::FRAC_PI_2);
        assert!(close(r.vector(vec3(1.0, 0.0, 0.0)), vec3(0.0, 1.0, 0.0)));
    }

    #[test]
    fn composition_applies_in_written_order() {
        let s = Matrix::scale(vec3(2.0, 2.0, 2.0));
        let t = Matrix::translation(vec3(1.0, 0.0, 0.0));
        let st = s.then(&t);
        assert!(close(st.point(vec3(1.0, 0.0, 0.0)), vec3(3.0, 0.0, 0.0)));
        let ts = t.then(&s);
        assert!(close(ts.point(vec3(1.0, 0.0, 0.0)), vec3(4.0, 0.0, 0.0)));
    }

    #[test]
    fn inverse_undoes_matrix() {
        let m = Matrix::rotation(vec3(1.0, 2.0, 3.0), 0.7)
            .then(&Matrix::scale(vec3(1.0, 3.0, 0.5)))
            .then(&Matrix::translation(vec3(4.0, -1.0, 2.0)));
        let inv = m.inverse().unwrap();
        let p = vec3(0.3, -7.0, 2.5);
        assert!(close(inv.point(m.point(p)), p));
        assert!(Matrix::scale(vec3(1.0, 0.0, 1.0)).inverse().is_none());
    }

    #[test]
    fn normals_stay_perpendicular_under_nonuniform_scale() {
        let t = Transform::new(Matrix::scale(vec3(1.0, 4.0, 1.0))).unwrap();
        // A surface tangent and its normal in object space.
        let tangent = vec3(1.0, -1.0, 0.0);
        let normal = vec3(1.0, 1.0, 0.0);
        let wt = t.fwd.vector(tangent);
        let wn = t.normal_to_parent(normal);
        assert!(wt.dot(wn).abs() < 1e-12);
    }

    #[test]
    fn slab_test_clips_interval() {
        let b = Bounds::new(vec3(-1.0, -1.0, -1.0), vec3(1.0, 1.0, 1.0));
        let r = Ray::new(vec3(-5.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(b.ray_interval(&r, 0.0, 100.0), Some((4.0, 6.0)));
        let miss = Ray::new(vec3(-5.0, 2.0, 0.0), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(b.ray_interval(&miss, 0.0, 100.0), None);
    }
}
