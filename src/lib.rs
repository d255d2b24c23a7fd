//! Rayshade: a reimplementation of Craig Kolb's Rayshade 4.0 ray tracer.
//!
//! The pipeline is text -> preprocessed text (`lang::cpp`) -> tokens
//! (`lang::lexer`) -> `scene::Scene` (`lang::parser`) -> rendered pixels
//! (`render`) -> image file (`image`).

pub mod geom;
pub mod image;
pub mod lang;
pub mod math;
pub mod random;
pub mod scene;
pub mod texture;
