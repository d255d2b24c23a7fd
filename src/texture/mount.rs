//! `mount`: colours by altitude through a colormap, with noise and a
//! slope term so steep faces take lower entries.

use std::path::Path;

use super::{ShadePoint, TextureError, colormap::Colormap, noise::chaos};
use super::{Syntax, Texture};
use crate::math::Vec3;
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Mount {
    colormap: Colormap,
    turb: f64,
    slope: f64,
}

/// `mount COLORMAP TURBULENCE SLOPE`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "mount",
    params: &[
        Param::File("the colormap"),
        Param::Number("the turbulence"),
        Param::Number("the slope"),
    ],
    build: |a, _| {
        let colormap = a.file();
        Mount::from_file(Path::new(&colormap), a.number(), a.number()).map(Texture::Mount)
    },
};

impl Mount {
    pub fn new(colormap: Colormap, turb: f64, slope: f64) -> Mount {
        Mount {
            colormap,
            turb,
            slope,
        }
    }

    /// `mount colormap-file turb slope`.
    pub fn from_file(path: &Path, turb: f64, slope: f64) -> Result<Mount, TextureError> {
        Ok(Mount::new(Colormap::read(path)?, turb, slope))
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3) {
        let t = chaos(pos, 7);
        let index = (pos.z + self.turb * t - self.slope * (1.0 - pt.norm.z)) * 256.0;
        let c = self.colormap.get(index as i64);
        let s = &mut pt.surf;
        s.amb = s.amb * c;
        s.diff = s.diff * c;
        s.spec = s.spec * c;
    }
}
