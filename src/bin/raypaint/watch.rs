//! Watching the scene and the files it reads.
//!
//! The folders holding them are watched, not the files: editors save by
//! writing a new file and renaming it over the old one, which a watch on
//! the old file would not survive. Events are debounced: a save is often
//! several (truncate, write, rename), and the render should start once.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use notify::{EventKind, RecommendedWatcher, RecursiveMode, Watcher as _};

/// Quiet time after the last event before a change is reported.
const DEBOUNCE: Duration = Duration::from_millis(25);

pub struct Watch {
    watcher: RecommendedWatcher,
    files: Arc<Mutex<HashSet<PathBuf>>>,
    dirs: HashSet<PathBuf>,
}

impl Watch {
    /// `changed` is called (on the watch's own thread) once per burst of
    /// changes to the files given to `set`.
    pub fn new(changed: impl Fn() + Send + 'static) -> notify::Result<Watch> {
        let files: Arc<Mutex<HashSet<PathBuf>>> = Arc::default();
        let (tx, rx) = channel::<notify::Result<notify::Event>>();
        let watcher = notify::recommended_watcher(tx)?;
        let wanted = files.clone();
        std::thread::spawn(move || debounce(&rx, &wanted, &changed));
        Ok(Watch {
            watcher,
            files,
            dirs: HashSet::new(),
        })
    }

    /// Watches these files (and no longer others). Relative names are
    /// taken from the current folder.
    pub fn set(&mut self, files: &[PathBuf]) {
        let keys: HashSet<PathBuf> = files.iter().filter_map(|f| key(f)).collect();
        let dirs: HashSet<PathBuf> = keys
            .iter()
            .filter_map(|k| k.parent().map(Path::to_path_buf))
            .collect();
        for d in dirs.difference(&self.dirs) {
            // A folder that cannot be watched only means no live edits of
            // what is in it.
            let _ = self.watcher.watch(d, RecursiveMode::NonRecursive);
        }
        for d in self.dirs.difference(&dirs) {
            let _ = self.watcher.unwatch(d);
        }
        self.dirs = dirs;
        *self.files.lock().unwrap_or_else(|e| e.into_inner()) = keys;
    }
}

/// A file's name as events name it: its folder made absolute and without
/// links, then its own name.
fn key(file: &Path) -> Option<PathBuf> {
    let abs = std::env::current_dir().ok()?.join(file);
    let dir = abs.parent()?.canonicalize().ok()?;
    Some(dir.join(abs.file_name()?))
}

fn relevant(e: &notify::Event, files: &HashSet<PathBuf>) -> bool {
    // Opening and reading (the render reads the files too) change nothing.
    if matches!(e.kind, EventKind::Access(_)) {
        return false;
    }
    e.paths
        .iter()
        .any(|p| files.contains(p) || key(p).is_some_and(|k| files.contains(&k)))
}

fn debounce(
    rx: &Receiver<notify::Result<notify::Event>>,
    files: &Mutex<HashSet<PathBuf>>,
    changed: &dyn Fn(),
) {
    let is_ours = |e: notify::Result<notify::Event>| match e {
        Ok(e) => relevant(&e, &files.lock().unwrap_or_else(|e| e.into_inner())),
        Err(_) => false,
    };
    while let Ok(e) = rx.recv() {
        if !is_ours(e) {
            continue;
        }
        // Wait for the burst to end.
        loop {
            match rx.recv_timeout(DEBOUNCE) {
                Ok(_) => continue,
                Err(RecvTimeoutError::Timeout) => break,
                Err(RecvTimeoutError::Disconnected) => return,
            }
        }
        changed();
    }
}
