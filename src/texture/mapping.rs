//! Mappings from 3D points to 2D texture coordinates (`map uv`, `planar`,
//! `cylindrical`, `spherical`), and the texture-space plumbing around them
//! (rayshade's `TextToUV`).

use crate::model::syntax::MappingSpec;
use std::f64::consts::PI;

use super::{TextSpace, TextureError};
use crate::geom::Prim;
use crate::math::{EPSILON, Matrix, Vec2, Vec3, vec3};

/// A local frame for the cylindrical and spherical projections.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub center: Vec3,
    pub uaxis: Vec3,
    pub vaxis: Vec3,
    pub norm: Vec3,
}

impl Frame {
    /// Z up, u = 0 along +x, about `center`.
    fn standard(center: Vec3) -> Frame {
        Frame {
            center,
            uaxis: vec3(1.0, 0.0, 0.0),
            vaxis: vec3(0.0, 1.0, 0.0),
            norm: vec3(0.0, 0.0, 1.0),
        }
    }

    /// Orthonormal frame with `norm` as the axis and `uaxis` marking u = 0.
    /// The cross products use the axis as given (not its normalized copy),
    /// as rayshade does.
    fn from_axes(center: Vec3, norm: Vec3, uaxis: Vec3) -> Result<Frame, TextureError> {
        let mut n = norm;
        if n.normalize() == 0.0 {
            return Err(TextureError::DegenerateAxes);
        }
        let mut v = norm.cross(uaxis);
        if v.normalize() == 0.0 {
            return Err(TextureError::DegenerateAxes);
        }
        let mut u = v.cross(norm);
        u.normalize();
        Ok(Frame {
            center,
            uaxis: u,
            vaxis: v,
            norm: n,
        })
    }

    fn new(center: Option<Vec3>, axes: Option<(Vec3, Vec3)>) -> Result<Frame, TextureError> {
        let center = center.unwrap_or(Vec3::ZERO);
        match axes {
            Some((norm, uaxis)) => Frame::from_axes(center, norm, uaxis),
            None => Ok(Frame::standard(center)),
        }
    }
}

/// The planar projection: a matrix taking points to (u, v, depth).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Planar {
    m: Matrix,
    uaxis: Vec3,
    vaxis: Vec3,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Mapping {
    /// The primitive's own inverse mapping, evaluated in primitive space.
    Uv,
    Spherical(Frame),
    Cylindrical(Frame),
    Planar(Planar),
}

/// Texture coordinates with the surface derivatives, when the mapping
/// defines them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mapped {
    pub uv: Vec2,
    pub derivs: Option<(Vec3, Vec3)>,
}

impl Mapping {
    pub fn uv() -> Mapping {
        Mapping::Uv
    }

    /// The mapping written after `map`.
    pub fn from_spec(spec: MappingSpec) -> Result<Mapping, TextureError> {
        let split = |a: Option<(Vec3, Vec3, Vec3)>| (a.map(|t| t.0), a.map(|t| (t.1, t.2)));
        match spec {
            MappingSpec::Uv => Ok(Mapping::uv()),
            MappingSpec::Spherical(a) => {
                let (center, axes) = split(a);
                Mapping::spherical(center, axes)
            }
            MappingSpec::Cylindrical(a) => {
                let (center, axes) = split(a);
                Mapping::cylindrical(center, axes)
            }
            MappingSpec::Planar(a) => {
                let (center, axes) = split(a);
                Mapping::planar(center, axes)
            }
        }
    }

    /// `map spherical [origin up uaxis]`: `axes` is (up, uaxis).
    pub fn spherical(
        center: Option<Vec3>,
        axes: Option<(Vec3, Vec3)>,
    ) -> Result<Mapping, TextureError> {
        Ok(Mapping::Spherical(Frame::new(center, axes)?))
    }

    /// `map cylindrical [origin up uaxis]`: `axes` is (up, uaxis).
    pub fn cylindrical(
        center: Option<Vec3>,
        axes: Option<(Vec3, Vec3)>,
    ) -> Result<Mapping, TextureError> {
        Ok(Mapping::Cylindrical(Frame::new(center, axes)?))
    }

    /// `map planar [origin vaxis uaxis]`: `axes` is (vaxis, uaxis), in the
    /// order the scene gives them.
    ///
    /// Rayshade applies only the linear part of the resulting matrix, so the
    /// origin has no effect; that is kept.
    pub fn planar(
        center: Option<Vec3>,
        axes: Option<(Vec3, Vec3)>,
    ) -> Result<Mapping, TextureError> {
        let center = center.unwrap_or(Vec3::ZERO);
        let p = match axes {
            Some((vaxis, uaxis)) => {
                let n = uaxis.cross(vaxis);
                let fwd = Matrix::from_rows(uaxis, vaxis, n, center);
                // Rayshade's singularity threshold, not an exact zero test.
                if fwd.determinant().abs() < EPSILON * EPSILON {
                    return Err(TextureError::SingularPlanarAxes);
                }
                let m = fwd.inverse().ok_or(TextureError::SingularPlanarAxes)?;
                let (mut u, mut v) = (uaxis, vaxis);
                u.normalize();
                v.normalize();
                Planar {
                    m,
                    uaxis: u,
                    vaxis: v,
                }
            }
            None => Planar {
                m: Matrix::translation(center * -1.0),
                uaxis: vec3(1.0, 0.0, 0.0),
                vaxis: vec3(0.0, 1.0, 0.0),
            },
        };
        Ok(Mapping::Planar(p))
    }

    /// Whether the mapping wants the point in primitive space (else model
    /// space).
    pub fn in_prim_space(&self) -> bool {
        matches!(self, Mapping::Uv)
    }

    /// Applies the mapping to a point already in the right space.
    pub fn map(&self, prim: &Prim, pos: Vec3, norm: Vec3) -> Mapped {
        match self {
            Mapping::Uv => {
                let info = prim.uv(pos, norm);
                Mapped {
                    uv: info.uv,
                    derivs: Some((info.dpdu, info.dpdv)),
                }
            }
            Mapping::Spherical(f) => Mapped {
                uv: spherical_uv(f, pos),
                derivs: None,
            },
            Mapping::Cylindrical(f) => cylindrical(f, pos),
            Mapping::Planar(p) => {
                let t = p.m.vector(pos);
                Mapped {
                    uv: Vec2 { u: t.x, v: t.y },
                    derivs: Some((p.uaxis, p.vaxis)),
                }
            }
        }
    }
}

fn spherical_uv(f: &Frame, pos: Vec3) -> Vec2 {
    let mut d = pos - f.center;
    if d.normalize() == 0.0 {
        // The point is at the centre of projection.
        return Vec2 { u: 0.0, v: 0.0 };
    }
    let nx = f.uaxis.dot(d);
    let ny = f.vaxis.dot(d);
    let nz = f.norm.dot(d);
    let phi = if nz > 1.0 {
        PI
    } else if nz < -1.0 {
        0.0
    } else {
        (-nz).acos()
    };
    let v = phi / PI;
    let u = if v.abs() < EPSILON || (v - 1.0).abs() < EPSILON {
        0.0
    } else {
        let c = nx / phi.sin();
        let theta = if c > 1.0 {
            0.0
        } else if c < -1.0 {
            0.5
        } else {
            c.acos() / (2.0 * PI)
        };
        if ny > 0.0 { theta } else { 1.0 - theta }
    };
    Vec2 { u, v }
}

fn cylindrical(f: &Frame, pos: Vec3) -> Mapped {
    let d = pos - f.center;
    let mut nx = f.uaxis.dot(d);
    let mut ny = f.vaxis.dot(d);
    let v = f.norm.dot(d);
    let r = (nx * nx + ny * ny).sqrt();
    if r < EPSILON {
        return Mapped {
            uv: Vec2 { u: 0.0, v },
            derivs: None,
        };
    }
    nx /= r;
    ny /= r;
    let mut u = if nx.abs() > 1.0 {
        0.5
    } else {
        nx.acos() / (2.0 * PI)
    };
    if ny < 0.0 {
        u = 1.0 - u;
    }
    // Rayshade crosses the axis with the point itself, not its offset from
    // the centre.
    let mut dpdu = f.norm.cross(pos);
    dpdu.normalize();
    Mapped {
        uv: Vec2 { u, v },
        derivs: Some((dpdu, f.norm)),
    }
}

/// Derivatives used when a mapping leaves them undefined (rayshade reads
/// uninitialized memory there); these are its defaults for primitives
/// without an inverse mapping.
const DEFAULT_DERIVS: (Vec3, Vec3) = (vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0));

/// What the derivatives are taken to be where rayshade leaves them
/// uninitialized (spherical mapping, cylindrical on its axis): zero, so a
/// bump along them leaves the normal as it is. The reference pictures
/// (features/textures2) show no bump there, which is what zeroed stack
/// memory gives.
const UNDEFINED_DERIVS: (Vec3, Vec3) = (Vec3::ZERO, Vec3::ZERO);

/// Texture coordinates of a texture-space point, carried back to model or
/// primitive space for the mapping and then through the texture's own
/// transformation. With `want_derivs`, also returns the surface derivatives
/// in texture space (unit length).
pub fn text_to_uv(
    mapping: &Mapping,
    prim: &Prim,
    pos: Vec3,
    norm: Vec3,
    space: &TextSpace,
    want_derivs: bool,
) -> (Vec2, (Vec3, Vec3)) {
    let p = if mapping.in_prim_space() {
        space.prim2text.inv.point(pos)
    } else {
        space.model2text.inv.point(pos)
    };
    let mapped = mapping.map(prim, p, norm);
    // The coordinates are treated as a model-space point (u, v, 0) so the
    // texture's transformation also moves and scales the 2D pattern.
    let t = space
        .model2text
        .fwd
        .point(vec3(mapped.uv.u, mapped.uv.v, 0.0));
    let uv = Vec2 { u: t.x, v: t.y };
    if !want_derivs {
        return (uv, DEFAULT_DERIVS);
    }
    let (dpdu, dpdv) = mapped.derivs.unwrap_or(UNDEFINED_DERIVS);
    let uvn = Matrix::from_rows(dpdu, dpdv, norm, Vec3::ZERO);
    let m = space.model2text.inv.then(&uvn.then(&space.prim2model.fwd));
    let mut du = vec3(m.m[0][0], m.m[0][1], m.m[0][2]);
    let mut dv = vec3(m.m[1][0], m.m[1][1], m.m[1][2]);
    du.normalize();
    dv.normalize();
    (uv, (du, dv))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Sphere;
    use crate::math::Transform;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    fn identity_space() -> TextSpace {
        TextSpace {
            model2text: Transform::IDENTITY,
            prim2text: Transform::IDENTITY,
            world2text: Transform::IDENTITY,
            prim2model: Transform::IDENTITY,
        }
    }

    fn any_prim() -> Prim {
        Prim::Sphere(Sphere::new(1.0, Vec3::ZERO).unwrap())
    }

    #[test]
    fn default_spherical_mapping() {
        let m = Mapping::spherical(None, None).unwrap();
        let p = any_prim();
        // +y on the equator: phi = acos(0) = pi/2 so v = 0.5; nx = 0 so
        // theta = acos(0) / 2pi = 0.25, and ny > 0 keeps u = 0.25.
        let r = m.map(&p, vec3(0.0, 2.0, 0.0), Vec3::ZERO);
        assert!(close(r.uv.u, 0.25) && close(r.uv.v, 0.5));
        // -y: u = 1 - 0.25.
        let r = m.map(&p, vec3(0.0, -2.0, 0.0), Vec3::ZERO);
        assert!(close(r.uv.u, 0.75) && close(r.uv.v, 0.5));
        // Top pole: v = 1, u forced to 0. Centre: (0, 0).
        let r = m.map(&p, vec3(0.0, 0.0, 3.0), Vec3::ZERO);
        assert!(close(r.uv.u, 0.0) && close(r.uv.v, 1.0));
        assert_eq!(
            m.map(&p, Vec3::ZERO, Vec3::ZERO).uv,
            Vec2 { u: 0.0, v: 0.0 }
        );
        assert!(r.derivs.is_none());
    }

    #[test]
    fn spherical_mapping_with_axes() {
        // Axis along +x, u = 0 toward +y: frame u = y, v = x cross y = z.
        let m = Mapping::spherical(
            Some(vec3(1.0, 0.0, 0.0)),
            Some((vec3(2.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0))),
        )
        .unwrap();
        let Mapping::Spherical(f) = &m else { panic!() };
        assert_eq!(f.norm, vec3(1.0, 0.0, 0.0));
        assert_eq!(f.vaxis, vec3(0.0, 0.0, 1.0));
        assert_eq!(f.uaxis, vec3(0.0, 1.0, 0.0));
        // Point at centre + z: nz = 0 -> v = 0.5, nx = 0 -> theta 0.25, ny = 1.
        let r = m.map(&any_prim(), vec3(1.0, 0.0, 1.0), Vec3::ZERO);
        assert!(close(r.uv.u, 0.25) && close(r.uv.v, 0.5));
    }

    #[test]
    fn degenerate_axes_are_errors() {
        let z = vec3(0.0, 0.0, 1.0);
        let degenerate = |r: Result<Mapping, TextureError>| {
            let e = r.unwrap_err();
            assert!(matches!(e, TextureError::DegenerateAxes), "{e:?}");
            assert_eq!(e.to_string(), "Degenerate mapping vector.");
        };
        degenerate(Mapping::spherical(None, Some((Vec3::ZERO, z))));
        degenerate(Mapping::spherical(None, Some((z, z * 2.0))));
        degenerate(Mapping::cylindrical(None, Some((z, z))));
        let singular = |r: Result<Mapping, TextureError>| {
            let e = r.unwrap_err();
            assert!(matches!(e, TextureError::SingularPlanarAxes), "{e:?}");
            assert_eq!(
                e.to_string(),
                "Degenerate planar mapping axes (singular matrix)."
            );
        };
        singular(Mapping::planar(None, Some((z, z * 3.0))));
        singular(Mapping::planar(None, Some((z, Vec3::ZERO))));
    }

    #[test]
    fn default_cylindrical_mapping() {
        let m = Mapping::cylindrical(None, None).unwrap();
        let p = any_prim();
        // (1, 1, 3): v = z = 3, nx = 1/sqrt2 -> u = (pi/4) / 2pi = 1/8.
        let r = m.map(&p, vec3(1.0, 1.0, 3.0), Vec3::ZERO);
        assert!(close(r.uv.u, 0.125) && close(r.uv.v, 3.0));
        let (du, dv) = r.derivs.unwrap();
        // dpdu = z cross (1,1,3) = (-1, 1, 0) normalized; dpdv = z.
        let s = 0.5f64.sqrt();
        assert!((du - vec3(-s, s, 0.0)).length() < 1e-12);
        assert_eq!(dv, vec3(0.0, 0.0, 1.0));
        // Below the x axis: u = 1 - 1/8.
        let r = m.map(&p, vec3(1.0, -1.0, 0.0), Vec3::ZERO);
        assert!(close(r.uv.u, 0.875));
        // On the axis: u = 0, no derivatives.
        let r = m.map(&p, vec3(0.0, 0.0, -2.0), Vec3::ZERO);
        assert_eq!(r.uv, Vec2 { u: 0.0, v: -2.0 });
        assert!(r.derivs.is_none());
    }

    #[test]
    fn planar_mapping() {
        let p = any_prim();
        // Default: u = x, v = y.
        let m = Mapping::planar(None, None).unwrap();
        let r = m.map(&p, vec3(0.3, -2.0, 7.0), Vec3::ZERO);
        assert_eq!(r.uv, Vec2 { u: 0.3, v: -2.0 });
        // vaxis = z, uaxis = 2x: the matrix has rows (2,0,0), (0,0,1),
        // (0,-2,0); its inverse takes (x,y,z) to (x/2, z, -y/2), so u = x/2,
        // v = z. The origin is ignored (linear part only).
        let m = Mapping::planar(
            Some(vec3(5.0, 5.0, 5.0)),
            Some((vec3(0.0, 0.0, 1.0), vec3(2.0, 0.0, 0.0))),
        )
        .unwrap();
        let r = m.map(&p, vec3(1.0, 4.0, 3.0), Vec3::ZERO);
        assert!(close(r.uv.u, 0.5) && close(r.uv.v, 3.0));
        let (du, dv) = r.derivs.unwrap();
        assert_eq!(du, vec3(1.0, 0.0, 0.0));
        assert_eq!(dv, vec3(0.0, 0.0, 1.0));
    }

    #[test]
    fn uv_mapping_uses_the_primitive_in_prim_space() {
        // Unit sphere at the origin in prim space; the model space puts it
        // at x = 10. A model-space point (10, 1, 0) is prim (0, 1, 0): u =
        // 0.25, v = 0.5 by the sphere's inverse mapping.
        let p = any_prim();
        let prim2model = Transform::new(Matrix::translation(vec3(10.0, 0.0, 0.0))).unwrap();
        let space = TextSpace {
            model2text: Transform::IDENTITY,
            prim2text: prim2model,
            world2text: Transform::IDENTITY,
            prim2model,
        };
        let (uv, _) = text_to_uv(
            &Mapping::Uv,
            &p,
            vec3(10.0, 1.0, 0.0),
            Vec3::ZERO,
            &space,
            false,
        );
        assert!(close(uv.u, 0.25) && close(uv.v, 0.5));
    }

    #[test]
    fn texture_transform_moves_the_uv_pattern() {
        // A texture scaled by 2: model2text halves points, and the
        // coordinates computed in model space are halved too.
        let p = any_prim();
        let scale = Transform::new(Matrix::scale(vec3(2.0, 2.0, 2.0))).unwrap();
        let mut space = identity_space();
        space.model2text = scale.inverted();
        let m = Mapping::planar(None, None).unwrap();
        // Texture-space point (0.5, 1) is model (1, 2); uv (1, 2) -> (0.5, 1).
        let (uv, (du, dv)) = text_to_uv(
            &m,
            &p,
            vec3(0.5, 1.0, 0.0),
            vec3(0.0, 0.0, 1.0),
            &space,
            true,
        );
        assert!(close(uv.u, 0.5) && close(uv.v, 1.0));
        assert!((du - vec3(1.0, 0.0, 0.0)).length() < 1e-12);
        assert!((dv - vec3(0.0, 1.0, 0.0)).length() < 1e-12);
    }
}
