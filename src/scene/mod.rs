//! The parsed scene.

pub mod surface;
pub mod xform;
