//! Canonical spaces for the quadrics and the torus.
//!
//! Rayshade intersects cylinders, cones and tori in a space where the shape
//! is Z-axis aligned and of unit size, with a transform built by its
//! `CoordSysTransform`. The matrices are rebuilt here with rayshade's own
//! rotation formula and composition order so that hit distances round the
//! same way as in the C program.

use super::BuildError;
use crate::math::{Bounds, EPSILON, Matrix, Ray, Vec3, vec3};

/// Canonical space <-> primitive space.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Canon {
    /// canonical -> primitive space
    pub trans: Matrix,
    /// primitive -> canonical space
    pub itrans: Matrix,
}

impl Canon {
    /// Maps the canonical frame (unit radius in X/Y, unit length along Z) to
    /// the one with the given origin, unit `up` axis, radius and length.
    pub fn new(origin: Vec3, up: Vec3, r: f64, len: f64) -> Result<Canon, BuildError> {
        let axis = if 1.0 - up.z.abs() < EPSILON {
            vec3(1.0, 0.0, 0.0)
        } else {
            vec3(up.y, -up.x, 0.0)
        };
        // The clamp only matters when rounding pushed |up.z| past 1, where
        // acos would return NaN.
        let rot = Matrix::rotation(axis, -up.z.clamp(-1.0, 1.0).acos());
        let trans = Matrix::scale(vec3(r, r, len))
            .then(&rot)
            .then(&Matrix::translation(origin));
        // Rayshade aborts on a near-singular matrix (tiny radius/length).
        if trans.determinant().abs() < EPSILON * EPSILON {
            return Err(BuildError::Fatal("Singular matrix.".into()));
        }
        let itrans = trans
            .inverse()
            .ok_or_else(|| BuildError::Fatal("Singular matrix.".into()))?;
        Ok(Canon { trans, itrans })
    }

    /// Ray into canonical space with a unit direction, and the factor by
    /// which distances grow doing so (rayshade's `RayTransform`).
    #[inline]
    pub fn ray_in(&self, ray: &Ray) -> (Vec3, Vec3, f64) {
        let (pos, mut dir) = self.ray_in_unscaled(ray);
        let f = dir.normalize();
        (pos, dir, f)
    }

    /// `ray_in` before the direction is normalized.
    #[inline]
    pub fn ray_in_unscaled(&self, ray: &Ray) -> (Vec3, Vec3) {
        (self.itrans.point(ray.pos), self.itrans.vector(ray.dir))
    }

    #[inline]
    pub fn point_in(&self, p: Vec3) -> Vec3 {
        self.itrans.point(p)
    }

    /// Canonical-space normal to primitive space, unit length
    /// (rayshade's `NormalTransform` with the inverse matrix).
    #[inline]
    pub fn normal_out(&self, n: Vec3) -> Vec3 {
        let mut v = self.itrans.transpose_vector(n);
        v.normalize();
        v
    }

    #[inline]
    pub fn vector_out(&self, v: Vec3) -> Vec3 {
        self.trans.vector(v)
    }

    /// Canonical bounds to primitive space (rayshade's `BoundsTransform`, Arvo's
    /// method: per output axis, add the smaller/larger of each product).
    pub fn bounds_out(&self, b: Bounds) -> Bounds {
        transform_bounds(&self.trans, b)
    }
}

pub(crate) fn transform_bounds(m: &Matrix, b: Bounds) -> Bounds {
    if b.min.x > b.max.x {
        return b;
    }
    let mut lo = m.t;
    let mut hi = m.t;
    for i in 0..3 {
        for j in 0..3 {
            let a = m.m[j][i] * b.min[j];
            let c = m.m[j][i] * b.max[j];
            if a < c {
                lo[i] += a;
                hi[i] += c;
            } else {
                lo[i] += c;
                hi[i] += a;
            }
        }
    }
    Bounds::new(lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-12
    }

    #[test]
    fn canonical_z_maps_to_axis() {
        // Axis along +x, origin (1,2,3), radius 2, length 5: canonical (0,0,1)
        // is the far end of the axis, canonical (1,0,0) is at radius 2.
        let c = Canon::new(vec3(1.0, 2.0, 3.0), vec3(1.0, 0.0, 0.0), 2.0, 5.0).unwrap();
        assert!(close(
            c.trans.point(vec3(0.0, 0.0, 1.0)),
            vec3(6.0, 2.0, 3.0)
        ));
        let side = c.trans.point(vec3(1.0, 0.0, 0.0)) - vec3(1.0, 2.0, 3.0);
        assert!((side.length() - 2.0).abs() < 1e-12 && side.x.abs() < 1e-12);
        assert!(close(c.point_in(vec3(6.0, 2.0, 3.0)), vec3(0.0, 0.0, 1.0)));
    }

    #[test]
    fn up_along_minus_z_flips() {
        // up = -z uses the x axis and a rotation by -pi: z -> -z.
        let c = Canon::new(Vec3::ZERO, vec3(0.0, 0.0, -1.0), 1.0, 1.0).unwrap();
        assert!(close(
            c.trans.point(vec3(0.0, 0.0, 1.0)),
            vec3(0.0, 0.0, -1.0)
        ));
    }

    #[test]
    fn bounds_of_rotated_box() {
        // Canonical unit-radius box rotated to lie along x and scaled by 2 in length.
        let c = Canon::new(Vec3::ZERO, vec3(1.0, 0.0, 0.0), 1.0, 2.0).unwrap();
        let b = c.bounds_out(Bounds::new(vec3(-1.0, -1.0, 0.0), vec3(1.0, 1.0, 1.0)));
        assert!(close(b.min, vec3(0.0, -1.0, -1.0)) && close(b.max, vec3(2.0, 1.0, 1.0)));
    }

    #[test]
    fn tiny_frame_is_singular() {
        assert!(matches!(
            Canon::new(Vec3::ZERO, vec3(0.0, 0.0, 1.0), 1e-4, 1e-3),
            Err(BuildError::Fatal(_))
        ));
    }
}
