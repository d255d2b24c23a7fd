//! `fbm`: fractional Brownian motion scaling or colouring the ambient and
//! diffuse colours.

use std::path::Path;

use super::{ShadePoint, TextureError, colormap::Colormap, noise};
use super::{Syntax, Texture};
use crate::math::Vec3;
use crate::model::syntax::Param;

/// Amplitude ratio between octaves for a Holder exponent `h`.
pub(super) fn omega(h: f64, lambda: f64) -> f64 {
    let beta = 1.0 + 2.0 * h;
    lambda.powf(-0.5 * beta)
}

#[derive(Clone, Debug, PartialEq)]
pub struct Fbm {
    offset: f64,
    scale: f64,
    omega: f64,
    lambda: f64,
    octaves: i32,
    thresh: f64,
    colormap: Option<Colormap>,
}

/// `fbm OFFSET SCALE H LAMBDA OCTAVES THRESH [COLORMAP]`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "fbm",
    params: &[
        Param::Number("the offset"),
        Param::Number("the scale"),
        Param::Number("h"),
        Param::Number("lambda"),
        Param::Octaves,
        Param::Number("the threshold"),
        Param::OptFile("the colormap"),
    ],
    build: |a, _| {
        let (offset, scale, h, lambda, octaves, thresh) = (
            a.number(),
            a.number(),
            a.number(),
            a.number(),
            a.whole(),
            a.number(),
        );
        let colormap = a.opt_file();
        Fbm::from_file(
            offset,
            scale,
            h,
            lambda,
            octaves,
            thresh,
            colormap.as_deref().map(Path::new),
        )
        .map(Texture::Fbm)
    },
};

impl Fbm {
    pub fn new(
        offset: f64,
        scale: f64,
        h: f64,
        lambda: f64,
        octaves: i32,
        thresh: f64,
        colormap: Option<Colormap>,
    ) -> Fbm {
        Fbm {
            offset,
            scale,
            omega: omega(h, lambda),
            lambda,
            octaves,
            thresh,
            colormap,
        }
    }

    /// `fbm offset scale h lambda octaves thresh [colormap-file]`.
    #[allow(clippy::too_many_arguments)]
    pub fn from_file(
        offset: f64,
        scale: f64,
        h: f64,
        lambda: f64,
        octaves: i32,
        thresh: f64,
        path: Option<&Path>,
    ) -> Result<Fbm, TextureError> {
        let map = path.map(Colormap::read).transpose()?;
        Ok(Fbm::new(offset, scale, h, lambda, octaves, thresh, map))
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3) {
        let raw = noise::fbm(pos, self.omega, self.lambda, self.octaves);
        let val = if raw < self.thresh {
            self.offset
        } else {
            self.offset + self.scale * (raw - self.thresh)
        };
        let s = &mut pt.surf;
        match &self.colormap {
            Some(map) => {
                let c = map.get((255.0 * val) as i64);
                s.diff = s.diff * c;
                s.amb = s.amb * c;
            }
            None => {
                s.diff = s.diff.scale(val);
                s.amb = s.amb.scale(val);
            }
        }
    }
}
