//! Rayshade: a reimplementation of Craig Kolb's Rayshade 4.0 ray tracer.
//!
//! The pipeline is text -> preprocessed text (`lang::cpp`) -> tokens
//! (`lang::lexer`) -> `scene::Scene` (`lang::parser`) -> rendered pixels
//! (`render`) -> image file (`image`).

pub mod cancel;
pub mod convert;
#[cfg(test)]
mod corpus;
pub mod fasthash;
pub mod fileio;
pub mod geom;
pub mod image;
pub mod job;
pub mod lang;
pub mod light;
pub mod load;
pub mod math;
pub mod memory;
pub mod model;
pub mod object;
pub mod random;
pub mod render;
mod room;
pub mod scene;
pub mod shade;
pub mod texture;

// The README's Rust examples are doctests, so that they keep compiling.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;

pub use lang::diag::Diagnostic;
pub use load::{InputFormat, LoadOptions, Loaded, Preprocessor, load_scene, load_scene_owned};
pub use render::settings::{Overrides, RenderSettings};
pub use render::{Frame, Renderer, frame_to_picture};
pub use scene::Scene;
