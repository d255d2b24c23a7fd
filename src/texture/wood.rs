//! `wood`: Skinner's wood grain, multiplying the ambient and diffuse colours.

use super::{ShadePoint, noise::chaos};
use super::{Syntax, Texture};
use crate::math::{Color, Vec3, rgb};

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Wood;

/// `wood`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "wood",
    params: &[],
    build: |_, _| Ok(Texture::Wood(Wood::new())),
};

impl Wood {
    pub fn new() -> Wood {
        Wood
    }

    /// The wood colour at a texture-space point.
    pub(super) fn color(pos: Vec3) -> Color {
        let chaos = chaos(pos, 7);
        let t = (8.0 * chaos + 7.0 * pos.x + 3.0 * pos.y).sin().sin();
        let layer = t.abs();
        let perturb = (40.0 * chaos + 50.0 * pos.z).sin().abs();

        let brown_perturb = 0.6 * perturb + 0.3;
        let green_perturb = 0.2 * perturb + 0.8;
        let grn_perturb = 0.15 * perturb + 0.85;
        let mut grn = 0.5 * layer.abs().powf(0.3);
        let brown = (0.5 * (layer + 1.0)).powf(0.6) * brown_perturb;
        let green = (0.5 * (layer + 1.0)).powf(0.6) * green_perturb;

        let red = (0.5 * brown + 0.35 * green) * 2.0 * grn;
        let blu = (0.25 * brown + 0.35 * green) * 2.0 * grn;
        grn *= (if brown > green { brown } else { green }) * grn_perturb;
        rgb(red, grn, blu)
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3) {
        let c = Wood::color(pos);
        pt.surf.diff = pt.surf.diff * c;
        pt.surf.amb = pt.surf.amb * c;
    }
}
