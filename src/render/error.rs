//! The error types of the render layer: settings that cannot be rendered
//! and cameras that cannot be set up (`RenderError`, with `CameraError`
//! inside it), and resume files that cannot be continued from
//! (`CheckpointError`).

use thiserror::Error;

use super::settings::{
    MAX_DEPTH, MAX_FRAMES, MAX_PIXELS, MAX_SAMPLES, PEAK_BYTES_PER_PIXEL, human_bytes,
};

/// Why a render cannot be made with these settings, or of this scene's
/// camera. Each is a mistake in what was asked, found before any work.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RenderError {
    /// A side of the picture is less than one pixel.
    #[error("invalid resolution {xres} x {yres} (both must be at least 1)")]
    ResolutionTooSmall { xres: i32, yres: i32 },
    /// The picture has more than [`MAX_PIXELS`] pixels.
    #[error(
        "resolution {xres} x {yres} needs {} of memory ({PEAK_BYTES_PER_PIXEL} bytes a pixel); \
         at most {MAX_PIXELS} pixels are supported",
        resolution_bytes(xres, yres)
    )]
    ResolutionTooLarge { xres: i32, yres: i32 },
    /// More than [`MAX_SAMPLES`] x [`MAX_SAMPLES`] samples per pixel.
    #[error("{samples} x {samples} samples per pixel are not supported (at most {MAX_SAMPLES})")]
    Samples { samples: i32 },
    /// A ray tree deeper than [`MAX_DEPTH`].
    #[error(
        "maxdepth {maxdepth} is too deep; at most {MAX_DEPTH} levels of reflection and refraction are supported"
    )]
    Depth { maxdepth: i32 },
    /// Fewer than one frame, or more than [`MAX_FRAMES`].
    #[error("{frames} frames requested; the number of frames must be 1 to {MAX_FRAMES}")]
    Frames { frames: i32 },
    /// The last frame's number does not fit an `i32`.
    #[error("frames {start} to {start} + {frames} are past the largest frame number")]
    FrameNumbers { start: i32, frames: i32 },
    /// The first or last frame's time (with the shutter) overflows.
    #[error(
        "the frames' times are not finite numbers (starttime {starttime:?}, framelength {framelength:?}, shutter {shutter:?}, frames {start} to {})",
        last_frame(start, frames)
    )]
    FrameTimes {
        starttime: f64,
        framelength: f64,
        shutter: f64,
        start: i32,
        frames: i32,
    },
    /// The region the window and then the crop window leave (inclusive
    /// pixel bounds) is empty or not inside the picture.
    #[error(
        "invalid window specification: pixels {minx}..{maxx} x {miny}..{maxy} of a {xres} x {yres} image"
    )]
    Window {
        minx: i32,
        maxx: i32,
        miny: i32,
        maxy: i32,
        xres: i32,
        yres: i32,
    },
    /// The camera cannot be set up.
    #[error(transparent)]
    Camera(#[from] CameraError),
}

/// Why the scene's camera gives no view.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CameraError {
    /// `eyep` and `lookp` are the same point.
    #[error("the eye point and the look point are the same")]
    EyeAtLookPoint,
    /// `up` is parallel to the direction of view.
    #[error("the view and up directions are identical")]
    UpAlongView,
    /// Stereo (`-l`, `-r`) without `eyesep` or `-E`.
    #[error("no eye separation given for stereo rendering (use `eyesep` or -E)")]
    NoEyeSeparation,
}

/// Why a resume file cannot be continued from.
#[derive(Debug, Error, PartialEq, Eq)]
#[non_exhaustive]
pub enum CheckpointError {
    /// Not a resume file, or one of another version.
    #[error("this is not a rayshade resume file (of this version)")]
    BadMagic,
    /// The file ends before the state does.
    #[error("the file is truncated")]
    Truncated,
    /// The checksum at the end does not match the bytes before it.
    #[error("the file is damaged (its checksum does not match)")]
    Checksum,
    /// The file is another scene's, or was made with other settings.
    #[error("the scene or the options differ from those of the interrupted render")]
    Fingerprint,
    /// The file is a frame of another size.
    #[error(
        "the interrupted render is {found_width} x {found_height}, this one {width} x {height}"
    )]
    Size {
        found_width: usize,
        found_height: usize,
        width: usize,
        height: usize,
    },
    /// A pixel's state is none that a render leaves.
    #[error("a pixel state is out of range")]
    PixelState(u16),
    /// The list of pixels still to supersample names one outside the frame.
    #[error("the file is corrupt")]
    Corrupt,
}

fn resolution_bytes(xres: &i32, yres: &i32) -> String {
    let pixels = *xres as i64 * *yres as i64;
    human_bytes(pixels as f64 * PEAK_BYTES_PER_PIXEL as f64)
}

fn last_frame(start: &i32, frames: &i32) -> i64 {
    *start as i64 + *frames as i64 - 1
}
