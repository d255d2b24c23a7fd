//! `bump`: perturbs the normal by vector noise.

use super::{ShadePoint, noise::dnoise3};
use super::{Syntax, Texture};
use crate::math::Vec3;
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Bump {
    size: f64,
}

/// `bump SCALE`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "bump",
    params: &[Param::Number("the scale")],
    build: |a, _| Ok(Texture::Bump(Bump::new(a.number()))),
};

impl Bump {
    pub fn new(size: f64) -> Bump {
        Bump { size }
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3) {
        let d = dnoise3(pos);
        pt.norm.x += d.x * self.size;
        pt.norm.y += d.y * self.size;
        pt.norm.z += d.z * self.size;
        pt.norm.normalize();
    }
}
