//! `windy`: wind-swept ripples (vector noise scaled by a chaotic wind
//! field) added to the normal.

use super::{ShadePoint, noise};
use super::{Syntax, Texture};
use crate::math::Vec3;
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Windy {
    scale: f64,
    wind_scale: f64,
    chaos_scale: f64,
    bump_scale: f64,
    octaves: i32,
    tscale: f64,
    hscale: f64,
    offset: f64,
}

/// `windy SCALE WSCALE CSCALE BSCALE OCTAVES TSCALE HSCALE OFFSET`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "windy",
    params: &[
        Param::Number("the scale"),
        Param::Number("the wind scale"),
        Param::Number("the chaos scale"),
        Param::Number("the bump scale"),
        Param::Octaves,
        Param::Number("the time scale"),
        Param::Number("the height scale"),
        Param::Number("the offset"),
    ],
    build: |a, _| {
        let t = Windy::new(
            a.number(),
            a.number(),
            a.number(),
            a.number(),
            a.whole(),
            a.number(),
            a.number(),
            a.number(),
        );
        Ok(Texture::Windy(t))
    },
};

impl Windy {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        scale: f64,
        wscale: f64,
        cscale: f64,
        bscale: f64,
        octaves: i32,
        tscale: f64,
        hscale: f64,
        offset: f64,
    ) -> Windy {
        Windy {
            scale,
            wind_scale: wscale,
            chaos_scale: cscale,
            bump_scale: bscale,
            octaves,
            tscale,
            hscale,
            offset,
        }
    }

    /// The normal displacement at a texture-space point.
    fn displacement(&self, pos: Vec3) -> Vec3 {
        let spoint = pos * self.wind_scale;
        let wind = if self.chaos_scale != 0.0 {
            self.chaos_scale * noise::chaos(spoint, 7)
        } else {
            1.0
        };
        let mut res = noise::dnoise3(pos) * self.bump_scale;
        let mut f = 1.0;
        let mut scalar = wind;
        for _ in 0..self.octaves.max(0) {
            f *= self.tscale;
            let tmp = noise::dnoise3(pos * f);
            res.x += scalar * tmp.x;
            res.y += scalar * tmp.y;
            res.z += scalar * tmp.z;
            scalar *= self.hscale;
        }
        res * (wind + self.offset)
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3) {
        let d = self.displacement(pos);
        pt.norm.x += self.scale * d.x;
        pt.norm.y += self.scale * d.y;
        pt.norm.z += self.scale * d.z;
        pt.norm.normalize();
    }
}
