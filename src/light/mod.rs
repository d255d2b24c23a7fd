//! Light sources, as rayshade defines them (light.c, point.c, infinite.c,
//! spot.c, extended.c, jittered.c). Shadow rays are cast by `shade::shadow`.

pub mod syntax;

use crate::math::{Color, FAR_AWAY, Vec3, deg2rad};
use crate::random::Drand48;

#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    pub color: Color,
    /// False for `noshadow` lights: they light everything.
    pub shadow: bool,
    pub kind: LightKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum LightKind {
    Point {
        pos: Vec3,
    },
    /// Light arriving from `dir` (unit vector pointing toward the light).
    Directional {
        dir: Vec3,
    },
    Spot {
        pos: Vec3,
        /// Unit vector along the spot's axis, away from the light.
        dir: Vec3,
        coef: f64,
        /// Cosine of the inner angle (full intensity inside).
        cos_inner: f64,
        /// Cosine of the outer angle (no light outside).
        cos_outer: f64,
    },
    /// A sphere sampled with one jittered point per eye-ray sample.
    Extended {
        pos: Vec3,
        radius: f64,
    },
    /// One cell of an `area` light: a random point of the parallelogram
    /// `corner + s*e1 + t*e2` per shading.
    Jittered {
        corner: Vec3,
        e1: Vec3,
        e2: Vec3,
    },
}

/// Where to aim a shadow ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightDir {
    /// Unit vector from the point toward the light.
    pub dir: Vec3,
    /// Distance to the light (FAR_AWAY for directional lights).
    pub dist: f64,
}

/// Why a light definition was refused (rayshade aborts on these).
#[derive(Clone, Debug, PartialEq)]
pub struct LightError(pub String);

impl Light {
    pub fn point(color: Color, pos: Vec3) -> Light {
        Light {
            color,
            shadow: true,
            kind: LightKind::Point { pos },
        }
    }

    pub fn directional(color: Color, dir: Vec3) -> Result<Light, LightError> {
        let mut d = dir;
        if d.normalize() == 0.0 {
            return Err(LightError(
                "invalid directional light (zero direction)".into(),
            ));
        }
        Ok(Light {
            color,
            shadow: true,
            kind: LightKind::Directional { dir: d },
        })
    }

    /// `spot from to coef [inner outer]`, angles in degrees.
    pub fn spot(
        color: Color,
        from: Vec3,
        to: Vec3,
        coef: f64,
        inner: f64,
        outer: f64,
    ) -> Result<Light, LightError> {
        let mut dir = to - from;
        if dir.normalize() == 0.0 || inner > outer {
            return Err(LightError("invalid spotlight specification".into()));
        }
        Ok(Light {
            color,
            shadow: true,
            kind: LightKind::Spot {
                pos: from,
                dir,
                coef,
                cos_inner: deg2rad(inner).cos(),
                cos_outer: deg2rad(outer).cos(),
            },
        })
    }

    pub fn extended(color: Color, radius: f64, pos: Vec3) -> Light {
        Light {
            color,
            shadow: true,
            kind: LightKind::Extended { pos, radius },
        }
    }

    /// `area corner ua usamp va vsamp`: usamp x vsamp jittered cells whose
    /// intensities add up to `color`, in rayshade's installation order.
    pub fn area(
        color: Color,
        corner: Vec3,
        u_end: Vec3,
        usamp: i32,
        v_end: Vec3,
        vsamp: i32,
        shadow: bool,
    ) -> Result<Vec<Light>, LightError> {
        if usamp < 1 || vsamp < 1 {
            return Err(LightError(
                "invalid area light specification (samples must be at least 1)".into(),
            ));
        }
        let n = usamp as f64 * vsamp as f64;
        let intens = color.scale(1.0 / n);
        let mut u = u_end - corner;
        let mut v = v_end - corner;
        let ulen = u.normalize();
        let vlen = v.normalize();
        if ulen < crate::math::EPSILON || vlen < crate::math::EPSILON {
            return Err(LightError("degenerate area light source".into()));
        }
        let e1 = u * (ulen / usamp as f64);
        let e2 = v * (vlen / vsamp as f64);
        let mut out = Vec::with_capacity(n as usize);
        let mut vpos = corner;
        for _ in 0..vsamp {
            let mut cur = vpos;
            for _ in 0..usamp {
                out.push(Light {
                    color: intens,
                    shadow,
                    kind: LightKind::Jittered {
                        corner: cur,
                        e1,
                        e2,
                    },
                });
                cur += e1;
            }
            vpos += e2;
        }
        Ok(out)
    }

    /// Direction and distance from `pos` to the light. Jittered (area)
    /// lights pick their sample point here, using `rng` as rayshade uses
    /// `nrand()`.
    pub fn direction(&self, pos: Vec3, rng: &mut Drand48) -> LightDir {
        let toward = |p: Vec3| {
            let mut dir = p - pos;
            let dist = dir.normalize();
            LightDir { dir, dist }
        };
        match &self.kind {
            LightKind::Point { pos: p }
            | LightKind::Spot { pos: p, .. }
            | LightKind::Extended { pos: p, .. } => toward(*p),
            LightKind::Directional { dir } => LightDir {
                dir: *dir,
                dist: FAR_AWAY,
            },
            LightKind::Jittered { corner, e1, e2 } => {
                let s = rng.next_f64();
                let t = rng.next_f64();
                toward(*corner + *e1 * s + *e2 * t)
            }
        }
    }

    /// Spot attenuation for light travelling along `-dir` (dir from the
    /// surface toward the light); 1 for other lights.
    pub fn spot_attenuation(&self, dir: Vec3) -> f64 {
        let LightKind::Spot {
            dir: axis,
            coef,
            cos_inner,
            cos_outer,
            ..
        } = &self.kind
        else {
            return 1.0;
        };
        let costheta = -dir.dot(*axis);
        if costheta <= 0.0 {
            return 0.0;
        }
        let mut atten = costheta.powf(*coef);
        if *cos_inner > 0.0 {
            atten *= rampup(*cos_outer, *cos_inner, costheta);
        }
        atten
    }
}

/// Smooth step from 0 at `left` to 1 at `right`.
fn rampup(left: f64, right: f64, at: f64) -> f64 {
    if at < left {
        0.0
    } else if at > right {
        1.0
    } else if right == left {
        0.0
    } else {
        let t = (at - left) / (right - left);
        (3.0 - 2.0 * t) * t * t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    fn spot(inner: f64, outer: f64) -> Light {
        Light::spot(
            Color::WHITE,
            vec3(0.0, 0.0, 10.0),
            Vec3::ZERO,
            1.0,
            inner,
            outer,
        )
        .unwrap()
    }

    /// Direction from a surface point toward a light at (0,0,10), for a
    /// point at angle `deg` off the spot axis.
    fn dir_at(deg: f64) -> Vec3 {
        let r = deg.to_radians();
        vec3(-r.sin(), 0.0, r.cos())
    }

    #[test]
    fn spot_is_full_inside_inner_and_dark_outside_outer() {
        let s = spot(10.0, 20.0);
        // Inside the inner cone: just cos^coef.
        let a = s.spot_attenuation(dir_at(5.0));
        assert!((a - 5f64.to_radians().cos()).abs() < 1e-12);
        // At the inner angle the ramp is exactly 1.
        let a = s.spot_attenuation(dir_at(10.0 - 1e-9));
        assert!((a - 10f64.to_radians().cos()).abs() < 1e-6);
        // Outside the outer angle: nothing.
        assert_eq!(s.spot_attenuation(dir_at(25.0)), 0.0);
        // Half way in cosine between the two, the smooth step gives 0.5.
        let (ci, co) = (10f64.to_radians().cos(), 20f64.to_radians().cos());
        let mid = ((ci + co) / 2.0).acos().to_degrees();
        let a = s.spot_attenuation(dir_at(mid));
        assert!((a - 0.5 * (ci + co) / 2.0).abs() < 1e-9);
    }

    /// Without angles rayshade still ramps between cos(0) and cos(0), which
    /// leaves no light off the axis: the green spot of the conformance
    /// scene features/spot is dark in the reference picture.
    #[test]
    fn spot_without_angles_lights_only_its_axis() {
        let s = Light::spot(
            Color::WHITE,
            vec3(0.0, 0.0, 10.0),
            Vec3::ZERO,
            4.0,
            0.0,
            0.0,
        )
        .unwrap();
        assert_eq!(s.spot_attenuation(dir_at(30.0)), 0.0);
        assert_eq!(s.spot_attenuation(dir_at(0.5)), 0.0);
        assert_eq!(s.spot_attenuation(vec3(0.0, 0.0, -1.0)), 0.0);
    }

    #[test]
    fn area_light_splits_intensity_over_cells() {
        let lights = Light::area(
            Color::gray(0.8),
            Vec3::ZERO,
            vec3(2.0, 0.0, 0.0),
            2,
            vec3(0.0, 3.0, 0.0),
            4,
            true,
        )
        .unwrap();
        assert_eq!(lights.len(), 8);
        assert_eq!(lights[0].color, Color::gray(0.1));
        match &lights[7].kind {
            LightKind::Jittered { corner, e1, e2 } => {
                assert_eq!(*corner, vec3(1.0, 2.25, 0.0));
                assert_eq!(*e1, vec3(1.0, 0.0, 0.0));
                assert_eq!(*e2, vec3(0.0, 0.75, 0.0));
            }
            k => panic!("unexpected {k:?}"),
        }
        assert!(
            Light::area(
                Color::WHITE,
                Vec3::ZERO,
                Vec3::ZERO,
                1,
                vec3(0.0, 1.0, 0.0),
                1,
                true
            )
            .is_err()
        );
    }
}
