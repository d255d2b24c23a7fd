//! `blotch`: blends in another surface where the noise exceeds a level.

use super::{ShadePoint, noise::noise3, surface_blend};
use super::{Syntax, Texture};
use crate::math::Vec3;
use crate::model::surface::Surface;
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Blotch {
    mix: f64,
    surf: Surface,
}

/// `blotch MIX SURFACE`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "blotch",
    params: &[
        Param::Number("the mix"),
        Param::Surface("the blotch surface"),
    ],
    build: |a, _| Ok(Texture::Blotch(Blotch::new(a.number(), a.surface()))),
};

impl Blotch {
    pub fn new(mix: f64, surf: Surface) -> Blotch {
        Blotch { mix, surf }
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3) {
        let val = noise3(pos);
        if val > self.mix {
            let w = (val - self.mix) / (1.0 - self.mix);
            surface_blend(&mut pt.surf, &self.surf, 1.0 - w, w);
        }
    }
}
