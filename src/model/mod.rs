//! Values every layer shares, below geometry, textures and objects (in C
//! rayshade, libcommon and libsurf): expressions and the instant they are
//! evaluated at, surfaces, transformations, and how a primitive's or texture's arguments
//! are written (`syntax`).

pub mod expr;
pub mod surface;
pub mod syntax;
pub mod xform;
