//! The one error type of the image layer.

use std::io;
use std::path::PathBuf;

use thiserror::Error;

use super::rle::{MAX_SAMPLES, MAX_SIDE};
use crate::fileio::ReadError;

/// What went wrong reading or writing an image.
///
/// Three variants only say where it happened — [`InFile`](Self::InFile)
/// (decoding a named file), [`Write`](Self::Write) (a named output) and
/// [`Stdout`](Self::Stdout) — around the error underneath, which
/// [`cause`](Self::cause) digs out. The others tell apart what callers may
/// want to act on: a file or stream that failed ([`Read`](Self::Read),
/// [`Io`](Self::Io), [`CreateIn`](Self::CreateIn),
/// [`IsFolder`](Self::IsFolder)), content that is not an image the readers
/// know ([`UnknownFormat`](Self::UnknownFormat),
/// [`Unsupported`](Self::Unsupported)), or one that is damaged
/// ([`Malformed`](Self::Malformed), [`Truncated`](Self::Truncated),
/// [`Empty`](Self::Empty), [`Codec`](Self::Codec)), a size limit
/// ([`TooLarge`](Self::TooLarge), [`OutOfMemory`](Self::OutOfMemory),
/// [`RleSize`](Self::RleSize), the picture's own), and the encoders'
/// failures.
///
/// `format` fields name the format as the messages do: `RLE`, `mtv`, or
/// the image crate's name for it (`Png`, `Jpeg`, ...).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ImageError {
    /// Decoding the image file `path` failed; `source` says why.
    #[error("image {}: {source}", path.display())]
    InFile {
        path: PathBuf,
        #[source]
        source: Box<ImageError>,
    },
    /// Writing `path` failed; `source` says why (I/O, an encoder, a size).
    #[error("cannot write {}: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: Box<ImageError>,
    },
    /// Writing to standard output failed; `source` says why.
    #[error("cannot write to standard output: {source}")]
    Stdout {
        #[source]
        source: Box<ImageError>,
    },

    /// An image file could not be read: missing, unreadable, or larger
    /// than the readers accept (see [`ReadError`]).
    #[error("cannot read image {}: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: ReadError,
    },
    /// Writing, flushing or renaming failed.
    #[error(transparent)]
    Io(#[from] io::Error),
    /// No temporary file could be made in `folder` for an output there.
    #[error("cannot create a file in {}: {source}", folder.display())]
    CreateIn {
        folder: PathBuf,
        #[source]
        source: io::Error,
    },
    /// The output named is a folder.
    #[error("it is a folder")]
    IsFolder,

    /// The file holds nothing.
    #[error("the file is empty")]
    EmptyFile,
    /// Not RLE, nor a format the image crate knows, nor an mtv file;
    /// `first_line` is the start of the first line when there is one.
    #[error("unrecognised format (not RLE, PNG, JPEG, TIFF, PNM, EXR{}", unknown_tail(.first_line))]
    UnknownFormat { first_line: Option<String> },
    /// A valid file of a kind the textures cannot use.
    #[error("{format}: {detail}")]
    Unsupported { format: String, detail: String },
    /// Content that breaks the format's rules.
    #[error("{format}: {detail}")]
    Malformed { format: String, detail: String },
    /// The file ends before the image does.
    #[error("{format}: truncated: {detail}")]
    Truncated { format: String, detail: String },
    /// The header gives a zero width or height.
    #[error("{format}: empty image ({width}x{height})")]
    Empty {
        format: String,
        width: usize,
        height: usize,
    },
    /// The header claims more samples than the readers accept.
    #[error("{format}: absurd size {width}x{height}{}", limit_note(.channels))]
    TooLarge {
        format: String,
        width: usize,
        height: usize,
        /// Given when the channel count took the image over the limit.
        channels: Option<usize>,
    },
    /// Memory for the decoded image could not be had.
    #[error("{format}: out of memory for a {width}x{height} image")]
    OutOfMemory {
        format: String,
        width: usize,
        height: usize,
    },
    /// The image crate could not decode the file (this includes its own
    /// memory limit).
    #[error("{format}: {source}")]
    Codec {
        format: String,
        #[source]
        source: image::ImageError,
    },

    /// The image crate's encoder failed (`PNG`, `OpenEXR`).
    #[error("{format} encoding failed: {source}")]
    Encode {
        format: &'static str,
        #[source]
        source: image::ImageError,
    },
    /// The encoders take 1 to 2^32 - 1 pixels a side.
    #[error("cannot encode a {width}x{height} image")]
    CannotEncode { width: usize, height: usize },
    /// RLE's header holds sides of at most 32767 pixels.
    #[error("RLE images must be 1 to {MAX_SIDE} pixels a side, not {width}x{height}")]
    RleSize { width: usize, height: usize },
    /// RLE's header holds a signed 16-bit position.
    #[error("RLE image position {0} does not fit 16 bits")]
    RlePosition(i32),

    /// A picture needs at least one pixel.
    #[error("picture size {width}x{height} is empty")]
    EmptyPicture { width: usize, height: usize },
    /// The pixel count overflows.
    #[error("picture size {width}x{height} is too large")]
    PictureTooLarge { width: usize, height: usize },
    /// Memory for the picture could not be had.
    #[error("not enough memory for a {width}x{height} picture")]
    PictureMemory { width: usize, height: usize },
}

fn unknown_tail(first_line: &Option<String>) -> String {
    match first_line {
        None => ", nor an mtv file with a \"width height\" first line)".to_string(),
        Some(line) => format!("; as mtv, bad header line {line:?})"),
    }
}

fn limit_note(channels: &Option<usize>) -> String {
    match channels {
        Some(n) => format!(" with {n} channels (limit {MAX_SAMPLES} samples)"),
        None => String::new(),
    }
}

impl ImageError {
    /// The error without the context of which file or stream it happened
    /// in ([`InFile`](Self::InFile), [`Write`](Self::Write),
    /// [`Stdout`](Self::Stdout)).
    pub fn cause(&self) -> &ImageError {
        match self {
            ImageError::InFile { source, .. }
            | ImageError::Write { source, .. }
            | ImageError::Stdout { source } => source.cause(),
            e => e,
        }
    }

    /// Whether a file or stream failed (rather than the image's content,
    /// size or encoding), also under an encoder. A file refused for its
    /// size is a limit.
    pub fn is_io(&self) -> bool {
        match self.cause() {
            ImageError::Read { source, .. } => !source.is_limit(),
            ImageError::Io(_) | ImageError::CreateIn { .. } | ImageError::IsFolder => true,
            ImageError::Encode { source, .. } => matches!(source, image::ImageError::IoError(_)),
            _ => false,
        }
    }

    /// Whether a size limit refused the image or picture.
    pub fn is_limit(&self) -> bool {
        match self.cause() {
            ImageError::Read { source, .. } => source.is_limit(),
            ImageError::TooLarge { .. }
            | ImageError::OutOfMemory { .. }
            | ImageError::RleSize { .. }
            | ImageError::PictureTooLarge { .. }
            | ImageError::PictureMemory { .. } => true,
            _ => false,
        }
    }

    /// `self` in the context of writing `path`, unless it names that file
    /// already (as the errors of opening and renaming it do).
    pub(crate) fn writing(self, path: &std::path::Path) -> ImageError {
        let p = path.display().to_string();
        match &self {
            ImageError::Write { path: named, .. } if named.display().to_string().contains(&p) => {
                self
            }
            _ => ImageError::Write {
                path: path.to_path_buf(),
                source: Box::new(self),
            },
        }
    }

    /// `self` in the context of writing to standard output.
    pub(crate) fn on_stdout(self) -> ImageError {
        ImageError::Stdout {
            source: Box::new(self),
        }
    }
}

/// For callers that still pass errors on as text: the message, as shown.
impl From<ImageError> for String {
    fn from(e: ImageError) -> String {
        e.to_string()
    }
}
