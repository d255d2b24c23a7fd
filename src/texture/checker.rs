//! `checker`: alternate unit cubes take another surface.

use super::ShadePoint;
use super::{Syntax, Texture};
use crate::math::Vec3;
use crate::model::surface::Surface;
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Checker {
    surf: Surface,
}

/// Index of the unit cell along one axis. Negative coordinates are shifted
/// by one (and mirrored) so the pattern alternates across zero, as rayshade
/// does; the cast truncates like C's.
fn cell(c: f64) -> i64 {
    (if c > 0.0 { c } else { 1.0 - c }) as i64
}

/// `checker SURFACE`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "checker",
    params: &[Param::Surface("the second surface")],
    build: |a, _| Ok(Texture::Checker(Checker::new(a.surface()))),
};

impl Checker {
    pub fn new(surf: Surface) -> Checker {
        Checker { surf }
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3) {
        if (cell(pos.x) + cell(pos.y) + cell(pos.z)) % 2 != 0 {
            pt.surf = self.surf.clone();
        }
    }
}
