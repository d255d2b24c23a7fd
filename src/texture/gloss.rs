//! `gloss`: jitters the normal within a square (rayshade's stand-in for a
//! disc) so reflections blur over the pixel's samples.

use super::{SampleIndex, ShadePoint};
use super::{Syntax, Texture};
use crate::math::coord_sys;
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Gloss {
    /// Radius of the perturbation, 1 - glossiness.
    glossy: f64,
}

/// `gloss GLOSSINESS`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "gloss",
    params: &[Param::Number("the glossiness")],
    build: |a, _| Ok(Texture::Gloss(Gloss::new(a.number()))),
};

impl Gloss {
    pub fn new(glossiness: f64) -> Gloss {
        Gloss {
            glossy: 1.0 - glossiness,
        }
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, sample: SampleIndex) {
        let (uaxis, vaxis) = coord_sys(pt.norm);
        let (px, py) = square_point(pt, sample);
        let a = self.glossy * px;
        let b = self.glossy * py;
        pt.norm.x += a * uaxis.x + b * vaxis.x;
        pt.norm.y += a * uaxis.y + b * vaxis.y;
        pt.norm.z += a * uaxis.z + b * vaxis.z;
        pt.norm.normalize();
    }
}

/// A point in [-1, 1]^2: jittered within the sub-square of the ray's sample
/// when it has one, uniform otherwise (x is drawn before y).
fn square_point(pt: &mut ShadePoint, s: SampleIndex) -> (f64, f64) {
    if s.sample >= 0 {
        let side = s.sidesamples.max(1);
        let jit = 2.0 * (1.0 / side as f64);
        let x = pt.rng.next_f64() * jit - 1.0 + (s.sample % side) as f64 * jit;
        let y = pt.rng.next_f64() * jit - 1.0 + (s.sample / side) as f64 * jit;
        (x, y)
    } else {
        let x = pt.rng.next_f64() * 2.0 - 1.0;
        let y = pt.rng.next_f64() * 2.0 - 1.0;
        (x, y)
    }
}
