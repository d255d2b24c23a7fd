//! Values every layer shares, below geometry, textures and objects (in C
//! rayshade, libcommon and libsurf): expressions and the instant they are
//! evaluated at, surfaces, transformations, and how a primitive's or texture's arguments
//! are written (`syntax`).

pub mod expr;
pub mod surface;
pub mod syntax;
pub mod xform;

use thiserror::Error;

/// What the model layer refuses: an argument out of the range it can use.
#[derive(Debug, Error, PartialEq, Eq)]
#[non_exhaustive]
pub enum ModelError {
    /// More than [`MAX_OCTAVES`](syntax::MAX_OCTAVES) octaves of noise.
    #[error(
        "{octaves} octaves of noise are too many (at most {})",
        syntax::MAX_OCTAVES
    )]
    TooManyOctaves { octaves: i32 },
}
