//! All-or-nothing file output: write to a temporary file beside the target
//! and rename it into place, so an interrupted or failed write never leaves
//! a truncated image where the user expects a complete one.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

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
    pub fn create(target: &Path) -> Result<AtomicFile, String> {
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
                .map_err(|e| format!("cannot write {}: {e}", target.display()))?;
            return Ok(AtomicFile {
                target: target.to_path_buf(),
                temp: None,
                out: Some(BufWriter::new(file)),
            });
        }
        let temp = temp_name(target);
        let file = File::create(&temp).map_err(|e| {
            let folder = temp.parent().unwrap_or(Path::new("."));
            format!(
                "cannot write {}: cannot create a file in {}: {e}",
                target.display(),
                folder.display()
            )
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
    pub fn commit(mut self) -> Result<(), String> {
        let what = |e: io::Error| format!("cannot write {}: {e}", self.target.display());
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
pub fn check_writable(target: &Path) -> Result<(), String> {
    if fs::metadata(target).is_ok_and(|m| m.is_dir()) {
        return Err(format!("cannot write {}: it is a folder", target.display()));
    }
    AtomicFile::create(target).map(drop)
}

/// Write `target` atomically with `body`; on any error the target is left as
/// it was and no temporary file remains.
pub fn write_atomically<F>(target: &Path, body: F) -> Result<(), String>
where
    F: FnOnce(&mut AtomicFile) -> Result<(), String>,
{
    let mut file = AtomicFile::create(target)?;
    body(&mut file)?;
    file.commit()
}

/// `dir/.name.PID.N.tmp`: hidden, unique within the process, and in the same
/// folder so the final rename cannot cross file systems.
fn temp_name(target: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = target
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".to_string());
    let temp = format!(".{name}.{}.{n}.tmp", std::process::id());
    match target.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(temp),
        _ => PathBuf::from(temp),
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
        let err = write_atomically(target, |_| Ok(())).expect_err("must fail");
        assert!(
            err.contains("/nonexistent-rayshade-dir/sub/out.png"),
            "{err}"
        );
        assert!(!target.exists());
    }
}
