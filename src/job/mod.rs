//! A run of the renderer from a loaded scene to its pictures, the same for
//! every program that renders: the settings merged once (`settings`),
//! where the pictures go (`output`), what is checked before any work
//! (`checks`), and the frames rendered and written, with the interrupt and
//! `-c` (`run`).

pub mod checks;
pub mod merge;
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
pub use settings::{CommandLine, JobSettings, Work};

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
    Interrupted(Box<Interrupted>),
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
    /// More tiles than the frame has rows (or none).
    #[error(
        "{tiles} tiles cannot be cut from a frame {rows} rows high (a tile is a band of whole rows)"
    )]
    TooManyTiles { tiles: usize, rows: usize },
    /// Tiles go to files named after the picture's.
    #[error(
        "tiles are written to files named after the picture's: give its name with -O (or outfile)"
    )]
    TileNeedsFile,
    /// `--task` beyond the run's frames and tiles.
    #[error(
        "task {task} is not in this run: it has {} tasks ({frames} frames x {tiles} tiles), numbered from 0",
        frames * tiles
    )]
    TaskOutOfRange { task: u64, frames: u64, tiles: u64 },
    /// `--task` writes its frame to its own file.
    #[error(
        "--task writes its frame to a file of its own: give the picture's name with -O (or outfile)"
    )]
    TaskNeedsFile,
    /// `--task` of an animation written as one RLE file.
    #[error(
        "--task renders one frame, which cannot be written into the RLE file that holds the whole animation: \
         write numbered files (-O NAME.png) or tiles (--tiles N)"
    )]
    TaskInOneFile,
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
    /// The tile of the frame, when a tile was rendered.
    pub tile: Option<tile::TileSpec>,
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
    /// The work done is in this resume file (of a tile), and `-c`
    /// continues.
    State(PathBuf),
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
        let Interrupted {
            frame,
            tile,
            done,
            saved,
        } = self;
        let of = match tile {
            Some(t) => format!("tile {} of {} of frame {frame}", t.index, t.count),
            None => format!("frame {frame}"),
        };
        match saved {
            Saved::Nothing => write!(f, "interrupted after {done} of {of}; nothing was written"),
            Saved::Part(p) => write!(
                f,
                "interrupted after {done} of {of}; the finished part is in {}.",
                p.display()
            ),
            Saved::State(p) => write!(
                f,
                "interrupted after {done} of {of}; the work done is kept in {}.",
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
            JobError::Interrupted(i) => match &i.saved {
                Saved::Failed(e) => Some(e),
                _ => None,
            },
        }
    }
}
