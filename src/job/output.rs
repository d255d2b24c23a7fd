//! Where a render's pictures go, and in which format: decided once, before
//! any work, by every program that renders.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use crate::image::Format;
use crate::render::settings::human_bytes;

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

/// Refuses a render that would need more memory than the machine has
/// available now (Linux's MemAvailable; elsewhere nothing is checked), so
/// it fails at once with the figures rather than after minutes, or by
/// being killed.
pub fn check_memory(width: usize, height: usize) -> Result<(), String> {
    memory_verdict(width, height, available_memory())
}

fn memory_verdict(width: usize, height: usize, available: Option<u64>) -> Result<(), String> {
    let need = crate::render::settings::peak_memory(width, height);
    match available {
        Some(have) if need > have => Err(format!(
            "rendering {width} x {height} needs about {} of memory ({} bytes a pixel); \
             this machine has {} available",
            human_bytes(need as f64),
            crate::render::settings::PEAK_BYTES_PER_PIXEL,
            human_bytes(have as f64)
        )),
        _ => Ok(()),
    }
}

fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Where an interrupted frame's finished part is shown: beside the
/// picture's name, never over it (`out.png` -> `out.partial.png`), so an
/// interrupted run leaves a complete picture from an earlier run alone.
pub fn partial_path(frame_file: &Path) -> PathBuf {
    crate::image::with_tag(frame_file, "partial")
}

/// Refuses to write any of `outputs` that is one of `inputs` (the scene,
/// an included file, a colormap, an image, a height field): the same file,
/// whatever the names (compared by device and inode, so links and `./`
/// are seen through). An output that does not exist yet is no input.
pub fn check_not_inputs(outputs: &[PathBuf], inputs: &[PathBuf]) -> Result<(), String> {
    // Each input is looked up once, however many frames are checked.
    let ids: Vec<_> = inputs
        .iter()
        .filter_map(|i| Some((file_id(i)?, i)))
        .collect();
    for output in outputs {
        let Some(out) = file_id(output) else {
            continue;
        };
        match ids.iter().find(|(id, _)| *id == out) {
            Some((_, input)) if input.as_path() == output.as_path() => {
                return Err(format!(
                    "refusing to write {}: it is an input of the scene",
                    output.display()
                ));
            }
            Some((_, input)) => {
                return Err(format!(
                    "refusing to write {}: it is the input {}",
                    output.display(),
                    input.display()
                ));
            }
            None => {}
        }
    }
    Ok(())
}

/// Which file `path` is: (device, inode) where the system has them.
fn file_id(path: &Path) -> Option<(u64, u64)> {
    let m = std::fs::metadata(path).ok()?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = m;
        let canon = std::fs::canonicalize(path).ok()?;
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        canon.hash(&mut h);
        Some((0, h.finish()))
    }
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
    fn a_render_the_machine_cannot_hold_is_refused_with_the_figures() {
        let gb = 1_000_000_000;
        assert!(memory_verdict(16384, 16384, Some(24 * gb)).is_ok());
        let e = memory_verdict(16384, 16384, Some(8 * gb)).unwrap_err();
        assert!(
            e.contains("13 GB") && e.contains("50 bytes a pixel") && e.contains("8 GB"),
            "{e}"
        );
        assert!(
            memory_verdict(16384, 16384, None).is_ok(),
            "unknown: not checked"
        );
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
    fn an_input_is_never_an_output() {
        let dir = std::env::temp_dir().join(format!("rayshade-job-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let scene = dir.join("s.ray");
        let map = dir.join("m.map");
        std::fs::write(&scene, "sphere 1 0 0 0\n").unwrap();
        std::fs::write(&map, "0 0 0\n").unwrap();
        let link = dir.join("link.png");
        let _ = std::fs::remove_file(&link);
        std::fs::hard_link(&map, &link).unwrap();
        let inputs = [scene.clone(), map.clone()];
        let check = |o: &Path| check_not_inputs(&[o.to_path_buf()], &inputs);
        assert!(check(&scene).is_err());
        // Another name for the same file (a hard link, a ./ path).
        let e = check(&link).unwrap_err();
        assert!(e.contains("m.map"), "{e}");
        assert!(check(&dir.join(".").join("s.ray")).is_err());
        // A new file, or another existing one, is fine.
        assert!(check(&dir.join("new.png")).is_ok());
        assert!(check(&dir).is_ok());
        // Among several outputs, the one that is an input is found.
        let e = check_not_inputs(&[dir.join("new.png"), map.clone()], &inputs).unwrap_err();
        assert!(e.contains("m.map"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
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
