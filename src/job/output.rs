//! Where a render's pictures go, and in which format: decided once, before
//! any work (`job::settings`), by every program that renders.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use crate::image::Format;

/// The pictures' destination and format.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Output {
    /// The file (numbered per frame for formats that hold one picture);
    /// `None` is standard output.
    pub file: Option<PathBuf>,
    pub format: Format,
}

/// Why no output could be chosen: all of these are mistakes in what was
/// asked, found before rendering.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OutputError {
    /// The name has no extension we know and no `--format` was given.
    UnknownFormat(String),
    /// Binary picture data would go to a terminal.
    Terminal,
    /// Several frames to standard output in a format that holds one picture.
    FramesToStdout { frames: usize, format: Format },
}

impl std::fmt::Display for OutputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OutputError::UnknownFormat(name) => write!(
                f,
                "cannot tell the image format from the name `{name}` (use .png, .ppm, .mtv, .rle or .exr, or --format)"
            ),
            OutputError::Terminal => write!(
                f,
                "refusing to write image data to a terminal: give an output file with -O, or redirect standard output"
            ),
            OutputError::FramesToStdout { frames, format } => write!(
                f,
                "{frames} frames cannot go to standard output as {}: give a file name with -O NAME \
                 (the frames become NAME.0000.{ext}, ...), or use --format rle, which holds them all",
                format.extension().to_uppercase(),
                ext = format.extension()
            ),
        }
    }
}

impl std::error::Error for OutputError {}

/// The name that means standard output, as `-O -`.
pub const STDOUT_NAME: &str = "-";

/// Chooses the output. `requested` is the command line's name (`-O`), which
/// wins over the scene's `outfile`; `-` (from either) is standard output,
/// as is no name at all. The format is `forced` (`--format`), else the
/// file's extension; for standard output redirected to a file (`rayshade <
/// s.ray > s.rle`) that file's extension, else PNG.
pub fn choose_output(
    requested: Option<&str>,
    outfile: Option<&str>,
    forced: Option<Format>,
    frames: usize,
) -> Result<Output, OutputError> {
    let file = requested
        .or(outfile)
        .filter(|n| *n != STDOUT_NAME)
        .map(PathBuf::from);
    let format = match (forced, &file) {
        (Some(f), _) => f,
        (None, Some(p)) => Format::from_path(p)
            .ok_or_else(|| OutputError::UnknownFormat(p.display().to_string()))?,
        (None, None) => stdout_file()
            .and_then(|p| Format::from_path(&p))
            .unwrap_or(Format::Png),
    };
    let to_terminal = match &file {
        None => std::io::stdout().is_terminal(),
        Some(p) => is_terminal_device(p),
    };
    if to_terminal {
        return Err(OutputError::Terminal);
    }
    if file.is_none() && frames > 1 && !format.holds_animation() {
        return Err(OutputError::FramesToStdout { frames, format });
    }
    Ok(Output { file, format })
}

/// Where an interrupted frame's finished part is shown: beside the
/// picture's name, never over it (`out.png` -> `out.partial.png`), so an
/// interrupted run leaves a complete picture from an earlier run alone.
pub fn partial_path(frame_file: &Path) -> PathBuf {
    crate::image::with_tag(frame_file, "partial")
}

/// The regular file standard output is redirected to, if it is one and
/// the system says which (Linux's /proc).
fn stdout_file() -> Option<PathBuf> {
    let link = Path::new("/proc/self/fd/1");
    std::fs::metadata(link)
        .is_ok_and(|m| m.is_file())
        .then(|| std::fs::read_link(link).ok())
        .flatten()
}

/// Whether `path` names a terminal (`/dev/stdout` or `/dev/tty` on one).
fn is_terminal_device(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
        && std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .is_ok_and(|f| f.is_terminal())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_line_name_wins_and_dash_is_standard_output() {
        let o = choose_output(Some("a.ppm"), Some("b.png"), None, 1).unwrap();
        assert_eq!(
            (o.file.as_deref(), o.format),
            (Some(Path::new("a.ppm")), Format::Ppm)
        );
        let o = choose_output(None, Some("b.rle"), None, 1).unwrap();
        assert_eq!(o.format, Format::Rle);
        let o = choose_output(Some("x.png"), None, Some(Format::Mtv), 1).unwrap();
        assert_eq!(o.format, Format::Mtv, "--format wins over the name");
        let e = choose_output(Some("x.img"), None, None, 1).unwrap_err();
        assert_eq!(e, OutputError::UnknownFormat("x.img".into()));
    }

    #[test]
    fn partial_pictures_go_beside_the_picture() {
        assert_eq!(
            partial_path(Path::new("a/out.png")),
            Path::new("a/out.partial.png")
        );
        assert_eq!(
            partial_path(Path::new("anim.0007.rle")),
            Path::new("anim.0007.partial.rle")
        );
        assert_eq!(partial_path(Path::new("pic")), Path::new("pic.partial"));
    }

    #[test]
    fn several_frames_to_standard_output_need_rle() {
        // Only when standard output is not a terminal can this be asked at
        // all; under the test harness it is a pipe or a file.
        if std::io::stdout().is_terminal() {
            return;
        }
        let e = choose_output(Some("-"), Some("b.png"), Some(Format::Png), 3).unwrap_err();
        assert_eq!(
            e,
            OutputError::FramesToStdout {
                frames: 3,
                format: Format::Png
            }
        );
        assert!(e.to_string().contains("-O NAME"), "{e}");
        let o = choose_output(Some("-"), None, Some(Format::Rle), 3).unwrap();
        assert_eq!((o.file, o.format), (None, Format::Rle));
    }
}
