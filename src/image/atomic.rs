//! All-or-nothing file output: write to a temporary file beside the target
//! and rename it into place, so an interrupted or failed write never leaves
//! a truncated image where the user expects a complete one.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::ImageError;

/// A file being written; it appears under its final name only on `commit`.
/// Dropping it without committing removes the temporary file.
pub struct AtomicFile {
    target: PathBuf,
    /// `None` when writing straight to a device or pipe (see `create`).
    temp: Option<PathBuf>,
    out: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Start writing `target`. Fails if the folder does not exist or is not
    /// writable; nothing is created in that case.
    pub fn create(target: &Path) -> Result<AtomicFile, ImageError> {
        // Through a symbolic link, the file it points to is the one replaced.
        let resolved;
        let target = match fs::symlink_metadata(target) {
            Ok(m) if m.file_type().is_symlink() => {
                resolved = fs::canonicalize(target).unwrap_or_else(|_| target.to_path_buf());
                resolved.as_path()
            }
            _ => target,
        };
        // A device or a pipe (/dev/null, /dev/stdout, a fifo) is written to
        // directly: renaming a file over it would replace the device node.
        if fs::metadata(target).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
            let file = File::options()
                .write(true)
                .open(target)
                .map_err(|e| ImageError::from(e).writing(target))?;
            return Ok(AtomicFile {
                target: target.to_path_buf(),
                temp: None,
                out: Some(BufWriter::new(file)),
            });
        }
        remove_stale(target);
        let temp = temp_name(target);
        let file = File::create(&temp).map_err(|source| {
            let folder = folder_of(target);
            ImageError::CreateIn { folder, source }.writing(target)
        })?;
        Ok(AtomicFile {
            target: target.to_path_buf(),
            temp: Some(temp),
            out: Some(BufWriter::new(file)),
        })
    }

    /// The final name.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Flush, sync and rename into place.
    pub fn commit(mut self) -> Result<(), ImageError> {
        let what = |e: io::Error| ImageError::from(e).writing(&self.target);
        let out = self
            .out
            .take()
            .ok_or_else(|| what(io::Error::other("already closed")))?;
        let file = out.into_inner().map_err(|e| what(e.into_error()))?;
        let Some(temp) = &self.temp else {
            return Ok(());
        };
        file.sync_all().map_err(what)?;
        drop(file);
        fs::rename(temp, &self.target).map_err(what)
    }

    fn writer(&mut self) -> io::Result<&mut BufWriter<File>> {
        self.out
            .as_mut()
            .ok_or_else(|| io::Error::other("file already closed"))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer()?.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.writer()?.flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(temp) = &self.temp
            && (self.out.take().is_some() || temp.exists())
        {
            // Not committed (or the rename failed): leave no debris behind.
            let _ = fs::remove_file(temp);
        }
    }
}

/// Checks, before any work is done, that `target` can be written: it is
/// not a folder, and its folder exists and takes a new file (one is made
/// and removed again).
pub fn check_writable(target: &Path) -> Result<(), ImageError> {
    if fs::metadata(target).is_ok_and(|m| m.is_dir()) {
        return Err(ImageError::IsFolder.writing(target));
    }
    AtomicFile::create(target).map(drop)
}

/// Write `target` atomically with `body`; on any error the target is left as
/// it was and no temporary file remains. The body's error comes back as it
/// is; the file's own are converted from [`ImageError`].
pub fn write_atomically<F, E>(target: &Path, body: F) -> Result<(), E>
where
    F: FnOnce(&mut AtomicFile) -> Result<(), E>,
    E: From<ImageError>,
{
    let mut file = AtomicFile::create(target)?;
    body(&mut file)?;
    Ok(file.commit()?)
}

/// Bytes of the target's name kept in a temporary name: with the rest
/// (about 40 bytes) it stays under the usual 255-byte limit of a name.
const NAME_PART: usize = 200;

/// The part of the temporary names for `target` that comes before the
/// process number: `.NAME.rayshade-` (NAME cut to NAME_PART bytes).
fn temp_prefix(target: &Path) -> String {
    let name = target
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".to_string());
    let mut cut = name.len().min(NAME_PART);
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    format!(".{}.rayshade-", &name[..cut])
}

/// `dir/.NAME.rayshade-PID-N.tmp`: hidden, unique within the process, in
/// the same folder so the final rename cannot cross file systems, and named
/// so that a later run can tell whose it is (see `remove_stale`).
fn temp_name(target: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    folder_of(target).join(format!(
        "{}{}-{n}.tmp",
        temp_prefix(target),
        std::process::id()
    ))
}

/// The folder `target` is in (`.` for a bare name).
fn folder_of(target: &Path) -> PathBuf {
    match target.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Removes the temporary files that earlier runs left for `target` when
/// they were killed outright (SIGKILL, a power cut), so that they do not
/// pile up: only names of this program's pattern for this target, and only
/// those whose process is gone. Where there is no /proc to ask, nothing is
/// removed.
fn remove_stale(target: &Path) {
    let proc = Path::new("/proc/self");
    if !proc.exists() {
        return;
    }
    let prefix = temp_prefix(target);
    let Ok(entries) = fs::read_dir(folder_of(target)) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(&prefix)) else {
            continue;
        };
        let Some((pid, _)) = rest.strip_suffix(".tmp").and_then(|r| r.split_once('-')) else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        let alive = pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists();
        if !alive && e.file_type().is_ok_and(|t| t.is_file()) {
            let _ = fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::FileTypeExt;

    fn scratch_dir(tag: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("rayshade-atomic-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).expect("scratch dir");
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .expect("read_dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn stale_temporaries_of_dead_runs_are_removed() {
        let dir = scratch_dir("stale");
        let target = dir.join("out.png");
        let dead = dir.join(".out.png.rayshade-4000000000-0.tmp");
        let alive = dir.join(".out.png.rayshade-1-0.tmp");
        let other = dir.join(".other.png.rayshade-4000000000-0.tmp");
        let unrelated = dir.join(".out.png.4000000000.0.tmp");
        for f in [&dead, &alive, &other, &unrelated] {
            fs::write(f, b"x").unwrap();
        }
        write_atomically(&target, |f| f.write_all(b"new").map_err(|e| e.to_string())).unwrap();
        assert!(!dead.exists(), "a dead run's file for this target goes");
        assert!(alive.exists(), "a live process's file stays");
        assert!(other.exists() && unrelated.exists(), "other names stay");
    }

    #[test]
    fn names_up_to_the_limit_can_be_written() {
        let dir = scratch_dir("long");
        for len in [240, 251] {
            let target = dir.join(format!("{}.png", "n".repeat(len)));
            write_atomically(&target, |f| f.write_all(b"x").map_err(|e| e.to_string()))
                .unwrap_or_else(|e| panic!("{len}: {e}"));
            assert_eq!(fs::read(&target).unwrap(), b"x");
        }
        // A bare name's folder is shown as `.`, not as nothing.
        let e = AtomicFile::create(Path::new("no-such-dir-xyz/x.png"))
            .err()
            .unwrap();
        assert!(e.to_string().contains("in no-such-dir-xyz:"), "{e}");
        let cut = temp_prefix(Path::new(&"é".repeat(150)));
        assert!(cut.len() <= NAME_PART + 12, "{}", cut.len());
    }

    #[test]
    fn devices_are_written_in_place() {
        write_atomically(Path::new("/dev/null"), |f| {
            f.write_all(b"x").map_err(|e| e.to_string())
        })
        .expect("write");
        assert!(
            fs::metadata("/dev/null")
                .expect("still there")
                .file_type()
                .is_char_device()
        );
        let e = write_atomically(Path::new("/dev/full"), |f| {
            f.write_all(&[0u8; 1 << 16]).map_err(|e| e.to_string())
        })
        .unwrap_err();
        assert!(e.contains("space") || e.contains("/dev/full"), "{e}");
    }

    #[test]
    fn commit_creates_the_file() {
        let dir = scratch_dir("commit");
        let target = dir.join("a.bin");
        write_atomically(&target, |f| {
            f.write_all(b"hello").map_err(|e| e.to_string())
        })
        .expect("write");
        assert_eq!(fs::read(&target).expect("read"), b"hello");
        assert_eq!(entries(&dir), vec!["a.bin".to_string()]);
        fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn failure_keeps_old_file_and_leaves_no_temp() {
        let dir = scratch_dir("fail");
        let target = dir.join("a.bin");
        fs::write(&target, b"old").expect("seed");
        let r = write_atomically(&target, |f| {
            f.write_all(b"partial").map_err(|e| e.to_string())?;
            Err("encoder failed".to_string())
        });
        assert_eq!(r, Err("encoder failed".to_string()));
        assert_eq!(fs::read(&target).expect("read"), b"old");
        assert_eq!(entries(&dir), vec!["a.bin".to_string()]);
        fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn missing_folder_is_an_error_naming_the_file() {
        let target = Path::new("/nonexistent-rayshade-dir/sub/out.png");
        let err: String = write_atomically(target, |_| Ok(())).expect_err("must fail");
        assert!(
            err.contains("/nonexistent-rayshade-dir/sub/out.png"),
            "{err}"
        );
        assert!(!target.exists());
    }
}
