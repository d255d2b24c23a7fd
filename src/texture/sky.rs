//! `sky`: fBm modulating transparency and colour, for cloudy skies.

use super::{ShadePoint, noise};
use crate::math::Vec3;

#[derive(Clone, Debug, PartialEq)]
pub struct Sky {
    scale: f64,
    omega: f64,
    lambda: f64,
    octaves: i32,
    cthresh: f64,
    lthresh: f64,
}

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
