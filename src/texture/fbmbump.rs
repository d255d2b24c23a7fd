//! `fbmbump`: vector fBm added to the normal (rayshade leaves the result
//! unnormalized).

use super::{ShadePoint, fbm::omega, noise};
use super::{Syntax, Texture};
use crate::math::Vec3;
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct FbmBump {
    offset: f64,
    scale: f64,
    omega: f64,
    lambda: f64,
    octaves: i32,
}

/// `fbmbump OFFSET SCALE H LAMBDA OCTAVES`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "fbmbump",
    params: &[
        Param::Number("the offset"),
        Param::Number("the scale"),
        Param::Number("h"),
        Param::Number("lambda"),
        Param::Octaves,
    ],
    build: |a, _| {
        let t = FbmBump::new(a.number(), a.number(), a.number(), a.number(), a.whole());
        Ok(Texture::FbmBump(t))
    },
};

impl FbmBump {
    pub fn new(offset: f64, scale: f64, h: f64, lambda: f64, octaves: i32) -> FbmBump {
        FbmBump {
            offset,
            scale,
            omega: omega(h, lambda),
            lambda,
            octaves,
        }
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3) {
        let d = noise::vfbm(pos, self.omega, self.lambda, self.octaves);
        pt.norm.x += self.offset + d.x * self.scale;
        pt.norm.y += self.offset + d.y * self.scale;
        pt.norm.z += self.offset + d.z * self.scale;
    }
}
