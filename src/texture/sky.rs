//! `sky`: fBm modulating transparency and colour, for cloudy skies.

use super::{ShadePoint, noise};
use super::{Syntax, Texture};
use crate::math::Vec3;
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Sky {
    scale: f64,
    omega: f64,
    lambda: f64,
    octaves: i32,
    cthresh: f64,
    lthresh: f64,
}

/// `sky SCALE H LAMBDA OCTAVES CTHRESH OTHRESH`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "sky",
    params: &[
        Param::Number("the scale"),
        Param::Number("h"),
        Param::Number("lambda"),
        Param::Octaves,
        Param::Number("the cloud threshold"),
        Param::Number("the opaque threshold"),
    ],
    build: |a, _| {
        let t = Sky::new(
            a.number(),
            a.number(),
            a.number(),
            a.whole(),
            a.number(),
            a.number(),
        );
        Ok(Texture::Sky(t))
    },
};

impl Sky {
    pub fn new(scale: f64, h: f64, lambda: f64, octaves: i32, cthresh: f64, lthresh: f64) -> Sky {
        let beta = 1.0 + 2.0 * h;
        Sky {
            scale,
            omega: lambda.powf(-0.5 * beta),
            lambda,
            octaves,
            cthresh,
            lthresh,
        }
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3) {
        let it = noise::fbm(pos, self.omega, self.lambda, self.octaves);
        let maxval = 1.0 / (1.0 - self.omega);
        // From [-maxval, maxval] to [0, 1], then between the thresholds.
        let it = (maxval + it) * 0.5 / maxval;
        let mut it = ((it - self.lthresh) / (self.cthresh - self.lthresh)).clamp(0.0, 1.0);
        if self.scale != 0.0 {
            it = it.powf(self.scale);
        }
        let s = &mut pt.surf;
        s.transp = 1.0 - it;
        s.diff = s.diff.scale(it);
        s.amb = s.amb.scale(it);
    }
}
