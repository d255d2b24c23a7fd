//! Rayshade: a reimplementation of Craig Kolb's Rayshade 4.0 ray tracer.
//!
//! The pipeline is text -> preprocessed text (`lang::cpp`) -> tokens
//! (`lang::lexer`) -> `scene::Scene` (`lang::parser`) -> rendered pixels
//! (`render`) -> image file (`image`).

pub mod fileio;
pub mod geom;
pub mod image;
pub mod lang;
pub mod light;
pub mod load;
pub mod math;
pub mod object;
pub mod random;
pub mod render;
pub mod scene;
pub mod shade;
pub mod texture;

pub use lang::diag::Diagnostic;
pub use load::{LoadOptions, Preprocessor, load_scene};
pub use render::settings::{Overrides, RenderSettings};
pub use render::{Frame, Renderer};
pub use scene::Scene;

/// Converts a rendered frame to a picture for the image writers.
pub fn frame_to_picture(frame: &Frame) -> Result<image::Picture, String> {
    let mut pic = image::Picture::new(frame.width, frame.height)?;
    for (dst, p) in pic.pixels.iter_mut().zip(&frame.pixels) {
        *dst = [p.color.r, p.color.g, p.color.b, p.alpha];
    }
    Ok(pic)
}
