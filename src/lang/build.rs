//! Turns what the parser read (`spec`) into geometry and textures.

use super::spec::{PrimSpec, TextureSpec};
use crate::geom::{BuildError, Prim, Sphere};
use crate::texture::Texture;

/// Why an object could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum BuildFailure {
    /// Rayshade warns and leaves the object out.
    Degenerate(String),
    /// A hard error.
    Fatal(String),
}

impl From<BuildError> for BuildFailure {
    fn from(e: BuildError) -> BuildFailure {
        match e {
            BuildError::Degenerate(m) => BuildFailure::Degenerate(m),
            BuildError::Fatal(m) => BuildFailure::Fatal(m),
        }
    }
}

pub fn prim(spec: PrimSpec, _flip_normals: bool) -> Result<Prim, BuildFailure> {
    Ok(match spec {
        PrimSpec::Sphere { radius, center } => Prim::Sphere(Sphere::new(radius, center)?),
        other => {
            return Err(BuildFailure::Fatal(format!(
                "{} is not supported yet",
                format!("{other:?}").split([' ', '{']).next().unwrap_or("object")
            )));
        }
    })
}

pub fn texture(spec: TextureSpec) -> Result<Texture, String> {
    Err(format!(
        "texture {} is not supported yet",
        format!("{spec:?}").split([' ', '{', '(']).next().unwrap_or("")
    ))
}
