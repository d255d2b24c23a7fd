//! The one error type of the texture layer.

use std::path::PathBuf;

use thiserror::Error;

use super::colormap::COLORMAP_SIZE;
use crate::fileio::ReadError;
use crate::image::ImageError;

/// What went wrong making a texture: its mapping, its colormap file, or
/// its image.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TextureError {
    /// A cylindrical or spherical mapping's axis is zero, or parallel to
    /// its u axis.
    #[error("Degenerate mapping vector.")]
    DegenerateAxes,
    /// A planar mapping's axes do not span a plane.
    #[error("Degenerate planar mapping axes (singular matrix).")]
    SingularPlanarAxes,

    /// The colormap file could not be read (missing, unreadable, or too
    /// large for a colormap, see [`ReadError`]).
    #[error("Cannot open colormap file \"{}\": {source}.", path.display())]
    ColormapRead {
        path: PathBuf,
        #[source]
        source: ReadError,
    },
    /// Line `line` (from 1) of the colormap does not start with three
    /// integers.
    #[error("{}, line {line}: Bad color specification (expected three integers \"r g b\").", path.display())]
    ColormapLine { path: PathBuf, line: usize },
    /// The colormap file ends after `lines` lines, before the 256th.
    #[error("{}, only {lines} lines: a colormap needs {COLORMAP_SIZE} lines of \"r g b\".", path.display())]
    ColormapShort { path: PathBuf, lines: usize },
    /// [`Colormap::from_colors`](super::Colormap::from_colors) was given
    /// other than 256 colours.
    #[error("a colormap needs {COLORMAP_SIZE} entries, not {entries}")]
    ColormapEntries { entries: usize },

    /// The image file could not be read or decoded.
    #[error(transparent)]
    Image(#[from] ImageError),
    /// The scene's image textures would take more memory than allowed
    /// once decoded ([`MAX_TEXTURE_BYTES`](super::MAX_TEXTURE_BYTES)).
    #[error(
        "image {name} ({width}x{height}) would bring the scene's image textures to {total_mb} MB; \
         at most {limit_mb} MB are allowed"
    )]
    ImageMemory {
        name: String,
        width: usize,
        height: usize,
        total_mb: u64,
        limit_mb: u64,
    },
    /// The image has a channel count no image texture takes.
    #[error("Image {name} has {channels} channels; 1 to 4 are supported.")]
    ImageChannels { name: String, channels: usize },
    /// The image has no pixels.
    #[error("Image {name} is empty.")]
    EmptyImage { name: String },
    /// The component asked for needs other channels than the image has;
    /// `needs` says which ("1 or 3 channels", "1 channel").
    #[error("Image {name} must have {needs}")]
    ComponentChannels { name: String, needs: &'static str },
}

impl TextureError {
    /// Whether a file (colormap or image) could not be read, rather than
    /// being wrong in what it holds. A file refused for its size is not
    /// counted here (see [`ReadError::is_limit`]).
    pub fn is_io(&self) -> bool {
        // The memory bound is a limit, not I/O: it falls to `_`.
        match self {
            TextureError::ColormapRead { source, .. } => !source.is_limit(),
            TextureError::Image(e) => e.is_io(),
            _ => false,
        }
    }
}

/// For callers that still pass errors on as text: the message, as shown.
impl From<TextureError> for String {
    fn from(e: TextureError) -> String {
        e.to_string()
    }
}
