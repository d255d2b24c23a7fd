//! `marble`: veins from the marble function, scaling or colouring the
//! ambient and diffuse colours.

use std::path::Path;

use super::{ShadePoint, TextureError, colormap::Colormap, noise};
use super::{Syntax, Texture};
use crate::math::Vec3;
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Marble {
    colormap: Option<Colormap>,
}

/// `marble [COLORMAP]`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "marble",
    params: &[Param::OptFile("the colormap")],
    build: |a, _| {
        let colormap = a.opt_file();
        Marble::from_file(colormap.as_deref().map(Path::new)).map(Texture::Marble)
    },
};

impl Marble {
    pub fn new(colormap: Option<Colormap>) -> Marble {
        Marble { colormap }
    }

    /// `marble [colormap-file]`.
    pub fn from_file(path: Option<&Path>) -> Result<Marble, TextureError> {
        Ok(Marble::new(path.map(Colormap::read).transpose()?))
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3) {
        let val = noise::marble(pos);
        let s = &mut pt.surf;
        match &self.colormap {
            Some(map) => {
                let c = map.get((255.0 * val) as i64);
                s.diff = s.diff * c;
                s.amb = s.amb * c;
            }
            None => {
                s.amb = s.amb.scale(val);
                s.diff = s.diff.scale(val);
            }
        }
    }
}
