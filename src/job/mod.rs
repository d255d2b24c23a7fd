//! A run of the renderer from a loaded scene to its pictures, the same for
//! every program that renders: the settings merged once (`settings`),
//! where the pictures go (`output`), what is checked before any work
//! (`checks`), and the frames rendered and written, with the interrupt and
//! `-c` (`run`).

pub mod checks;
pub mod output;
pub mod run;
pub mod settings;
pub mod tile;

use std::io;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::fileio::ReadError;
use crate::image::ImageError;
use crate::render::settings::{PEAK_BYTES_PER_PIXEL, human_bytes};
use crate::render::{CheckpointError, RenderError};

pub use output::{Output, OutputError};
pub use run::{Event, Job, Source, Summary};
pub use settings::{CommandLine, JobSettings};

/// Why a run ended without its pictures. Which kind it is decides the
/// command's exit status.
#[derive(Debug)]
pub enum JobError {
    /// A mistake in what was asked, found before any work: settings, the
    /// output's name, a report that cannot be made, nothing to continue.
    Usage(UsageError),
    /// A picture could not be written.
    Output(ImageError),
    /// Stopped by the interrupt flag, after the work done was saved (or
    /// not) as `Interrupted` says.
    Interrupted(Interrupted),
}

impl From<UsageError> for JobError {
    fn from(e: UsageError) -> JobError {
        JobError::Usage(e)
    }
}

/// A mistake in what a run asks for, found before any work (the command's
/// status 2).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum UsageError {
    /// Settings that cannot be rendered, or a camera with no view.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// No output can be chosen.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The picture needs more memory at its peak (`needed` bytes) than the
    /// machine has available (`available`).
    #[error(
        "rendering {width} x {height} needs about {} of memory ({PEAK_BYTES_PER_PIXEL} bytes a pixel); \
         this machine has {} available",
        bytes(needed),
        bytes(available)
    )]
    Memory {
        width: usize,
        height: usize,
        needed: u64,
        available: u64,
    },
    /// The picture is too large for its format (RLE's sides).
    #[error(transparent)]
    PictureSize(ImageError),
    /// `output` would be written over `input`, a file the scene was read
    /// from (the same file, whatever the names: `input` is the name the
    /// scene gave it).
    #[error("refusing to write {}: {}", output.display(), which_input(output, input))]
    SameFile { output: PathBuf, input: PathBuf },
    /// The report's file cannot be created.
    #[error("cannot create the report {path}: {source}")]
    ReportFile {
        path: String,
        #[source]
        source: io::Error,
    },
    /// `-c` without an output file that can be continued.
    #[error(
        "-c continues a render into an output file (-O); an animation in one RLE file cannot be continued"
    )]
    NotResumable,
    /// `-c`, but the resume file `path` of `output` cannot be read.
    #[error("nothing to continue for {}: cannot read {} ({source})", output.display(), path.display())]
    NothingToContinue {
        output: PathBuf,
        path: PathBuf,
        #[source]
        source: ReadError,
    },
    /// `-c`, but the resume file `path` is not one to continue from.
    #[error("cannot continue from {}: {source}", path.display())]
    Resume {
        path: PathBuf,
        #[source]
        source: CheckpointError,
    },
}

fn bytes(b: &u64) -> String {
    human_bytes(*b as f64)
}

fn which_input(output: &Path, input: &Path) -> String {
    if input == output {
        "it is an input of the scene".to_string()
    } else {
        format!("it is the input {}", input.display())
    }
}

/// Where an interrupt stopped a run, and what became of the work done.
#[derive(Debug)]
pub struct Interrupted {
    pub frame: i32,
    /// How far the frame had got, in words ("the first pass and ...").
    pub done: String,
    pub saved: Saved,
}

#[derive(Debug)]
pub enum Saved {
    /// The frame cannot be continued (standard output, or an animation
    /// in one RLE file), so nothing was kept.
    Nothing,
    /// The finished part is in this picture, and `-c` continues.
    Part(PathBuf),
    /// Saving failed, for this reason.
    Failed(ImageError),
}

impl std::fmt::Display for JobError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            JobError::Usage(e) => e.fmt(f),
            JobError::Output(e) => e.fmt(f),
            JobError::Interrupted(i) => i.fmt(f),
        }
    }
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Interrupted { frame, done, saved } = self;
        match saved {
            Saved::Nothing => write!(
                f,
                "interrupted after {done} of frame {frame}; nothing was written"
            ),
            Saved::Part(p) => write!(
                f,
                "interrupted after {done} of frame {frame}; the finished part is in {}.",
                p.display()
            ),
            Saved::Failed(e) => write!(f, "interrupted, and the work done could not be saved: {e}"),
        }
    }
}

impl std::error::Error for JobError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            JobError::Usage(e) => Some(e),
            JobError::Output(e) => Some(e),
            JobError::Interrupted(Interrupted {
                saved: Saved::Failed(e),
                ..
            }) => Some(e),
            _ => None,
        }
    }
}
