//! `fbmbump`: vector fBm added to the normal (rayshade leaves the result
//! unnormalized).

use super::{ShadePoint, fbm::omega, noise};
use crate::math::Vec3;

#[derive(Clone, Debug, PartialEq)]
pub struct FbmBump {
    offset: f64,
    scale: f64,
    omega: f64,
    lambda: f64,
    octaves: i32,
}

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
