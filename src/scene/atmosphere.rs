//! Atmospheric effects applied to rays travelling outside every object
//! (rayshade's fog.c, mist.c, fogdeck.c, atmosphere.c).

use crate::math::{Color, EPSILON, FAR_AWAY, Ray, Vec3};
use crate::model::syntax::{Args, Param};
use crate::texture::noise;

/// ln(1/2), as rayshade writes it: attenuation halves every `thinness` units.
#[allow(clippy::approx_constant)]
const LN_HALF: f64 = -0.69314718;

#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    Fog {
        color: Color,
        /// Distance at which half the light gets through, per channel.
        trans: Color,
    },
    Mist {
        color: Color,
        trans: Color,
        zero: f64,
        /// 1 / the scale written in the scene.
        inv_scale: f64,
    },
    Fogdeck {
        alt: f64,
        offset: f64,
        scale: Vec3,
        chaoscale: f64,
        octaves: i32,
        color: Color,
        trans: Color,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Atmosphere {
    /// Index of refraction of the medium everything sits in.
    pub index: f64,
    /// Effects in the order rayshade applies them (the last written first).
    pub effects: Vec<Effect>,
}

impl Default for Atmosphere {
    fn default() -> Atmosphere {
        Atmosphere {
            index: 1.0,
            effects: Vec::new(),
        }
    }
}

impl Effect {
    pub fn fog(color: Color, trans: Color) -> Effect {
        Effect::Fog { color, trans }
    }
    pub fn mist(color: Color, trans: Color, zero: f64, scale: f64) -> Effect {
        Effect::Mist {
            color,
            trans,
            zero,
            inv_scale: 1.0 / scale,
        }
    }
}

/// An atmospheric effect as `atmosphere` lists it, described once (as
/// primitives, textures and lights are).
pub struct Syntax {
    pub keyword: &'static str,
    pub params: &'static [Param],
    pub build: fn(&mut Args) -> Effect,
}

/// Every atmospheric effect.
pub const SYNTAX: &[&Syntax] = &[&FOG, &MIST, &FOGDECK];

/// `fog COLOR THINNESS`.
const FOG: Syntax = Syntax {
    keyword: "fog",
    params: &[Param::Color("the color"), Param::Color("the thinness")],
    build: |a| Effect::fog(a.color(), a.color()),
};

/// `mist COLOR THINNESS ZERO SCALE`.
const MIST: Syntax = Syntax {
    keyword: "mist",
    params: &[
        Param::Color("the color"),
        Param::Color("the thinness"),
        Param::Number("the zero altitude"),
        Param::Number("the scale"),
    ],
    build: |a| Effect::mist(a.color(), a.color(), a.number(), a.number()),
};

/// `fogdeck ALTITUDE OFFSET SCALE CHAOSCALE OCTAVES COLOR THINNESS`.
const FOGDECK: Syntax = Syntax {
    keyword: "fogdeck",
    params: &[
        Param::Number("the altitude"),
        Param::Number("the offset"),
        Param::Vector("the scale"),
        Param::Number("the chaos scale"),
        Param::Octaves,
        Param::Color("the color"),
        Param::Color("the thinness"),
    ],
    build: |a| Effect::Fogdeck {
        alt: a.number(),
        offset: a.number(),
        scale: a.vector(),
        chaoscale: a.number(),
        octaves: a.whole(),
        color: a.color(),
        trans: a.color(),
    },
};

/// Fraction of light that survives `dist` units through a medium that
/// halves it every `trans` units.
pub fn exp_atten(dist: f64, trans: f64) -> f64 {
    if trans < EPSILON {
        return 0.0;
    }
    let a = LN_HALF * dist / trans;
    if a < -10.0 { 0.0 } else { a.exp() }
}

/// Blends toward `with`, each channel by its own attenuation.
fn blend_each(color: &mut Color, with: Color, dist: f64, trans: Color) {
    let a = exp_atten(dist, trans.r);
    color.r = a * color.r + (1.0 - a) * with.r;
    let a = exp_atten(dist, trans.g);
    color.g = a * color.g + (1.0 - a) * with.g;
    let a = exp_atten(dist, trans.b);
    color.b = a * color.b + (1.0 - a) * with.b;
}

/// Fog's blend: one attenuation when the channels agree, as rayshade
/// computes it (same result, computed once).
fn blend_channels(color: &mut Color, with: Color, dist: f64, trans: Color) {
    if trans.r == trans.g && trans.r == trans.b {
        let a = exp_atten(dist, trans.r);
        *color = color.scale(a) + with.scale(1.0 - a);
    } else {
        blend_each(color, with, dist, trans);
    }
}

impl Effect {
    /// Modifies `color`, seen along `ray` over `dist` up to `pos`.
    pub fn apply(&self, ray: &Ray, pos: Vec3, dist: f64, color: &mut Color) {
        match self {
            Effect::Fog { color: fc, trans } => blend_channels(color, *fc, dist, *trans),
            Effect::Mist {
                color: mc,
                trans,
                zero,
                inv_scale,
            } => {
                let dz = inv_scale * (pos.z - ray.pos.z);
                let d = if dz.abs() > EPSILON {
                    ((-ray.pos.z * inv_scale + zero).exp() - (-pos.z * inv_scale + zero).exp()) / dz
                } else {
                    (-pos.z * inv_scale + zero).exp()
                };
                // Mist blends each channel apart, whatever the trans values.
                blend_each(color, *mc, dist * d, *trans);
            }
            Effect::Fogdeck {
                alt,
                offset,
                scale,
                chaoscale,
                octaves,
                color: fc,
                trans,
            } => {
                // Rayshade tests `abs(ray->dir.z) < EPSILON` with the integer
                // abs(), which truncates: any direction with |z| < 1 returns
                // here, so the deck only shows for rays straight up or down.
                // Reproduced because the reference pictures depend on it.
                if (ray.dir.z.trunc() as i64).abs() == 0 {
                    return;
                }
                let hitdist = (alt - ray.pos.z) / ray.dir.z;
                if hitdist < EPSILON || hitdist > dist {
                    return;
                }
                let e = ray.at(hitdist);
                let p = Vec3 {
                    x: e.x * scale.x,
                    y: e.y * scale.y,
                    z: e.z * scale.z,
                };
                let density = offset + chaoscale * noise::pa_chaos(p, *octaves);
                let density = if density < EPSILON {
                    f64::INFINITY
                } else {
                    1.0 / density
                };
                blend_channels(color, *fc, dist - hitdist, trans.scale(density));
            }
        }
    }
}

impl Atmosphere {
    pub fn apply(&self, ray: &Ray, pos: Vec3, dist: f64, color: &mut Color) {
        for e in &self.effects {
            e.apply(ray, pos, dist, color);
        }
    }
    /// Applies the effects to a ray that hit nothing.
    pub fn apply_background(&self, ray: &Ray, color: &mut Color) {
        self.apply(ray, ray.at(FAR_AWAY), FAR_AWAY, color);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    #[test]
    fn fog_halves_at_thinness() {
        let fog = Effect::fog(Color::WHITE, Color::gray(5.0));
        let ray = Ray::new(Vec3::ZERO, vec3(0.0, 1.0, 0.0), 0.0);
        let mut c = Color::BLACK;
        fog.apply(&ray, vec3(0.0, 5.0, 0.0), 5.0, &mut c);
        assert!((c.r - 0.5).abs() < 1e-7, "{c:?}");
    }

    #[test]
    fn attenuation_cuts_off_and_handles_zero_thinness() {
        assert_eq!(exp_atten(1.0, 0.0), 0.0);
        assert_eq!(exp_atten(1000.0, 1.0), 0.0);
        assert!((exp_atten(0.0, 1.0) - 1.0).abs() < 1e-12);
    }
}
