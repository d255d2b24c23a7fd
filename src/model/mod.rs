//! Values every layer shares, below geometry, textures and objects (in C
//! rayshade, libcommon and libsurf): expressions and the instant they are
//! evaluated at, surfaces, transformations.

pub mod expr;
pub mod surface;
pub mod xform;
