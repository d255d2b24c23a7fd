//! A run of the renderer from a loaded scene to its pictures, the same for
//! every program that renders: the settings merged once (`settings`),
//! where the pictures go (`output`), what is checked before any work
//! (`checks`), and the frames rendered and written, with the interrupt and
//! `-c` (`run`).

pub mod checks;
pub mod output;
pub mod run;
pub mod settings;

use std::path::PathBuf;

use crate::image::ImageError;

pub use output::{Output, OutputError};
pub use run::{Event, Job, Source, Summary};
pub use settings::{CommandLine, JobSettings};

/// Why a run ended without its pictures. Which kind it is decides the
/// command's exit status.
#[derive(Debug)]
pub enum JobError {
    /// A mistake in what was asked, found before any work: settings, the
    /// output's name, a report that cannot be made, nothing to continue.
    Usage(String),
    /// A picture could not be written.
    Output(ImageError),
    /// Stopped by the interrupt flag, after the work done was saved (or
    /// not) as `Interrupted` says.
    Interrupted(Interrupted),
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
            JobError::Usage(m) => f.write_str(m),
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
            JobError::Output(e) => Some(e),
            JobError::Interrupted(Interrupted {
                saved: Saved::Failed(e),
                ..
            }) => Some(e),
            _ => None,
        }
    }
}
