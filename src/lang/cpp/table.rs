//! The line table: where each output line came from.
//!
//! Stored as runs of consecutive output lines that continue consecutive
//! lines of one source, so a large file costs a handful of entries.

use std::sync::Arc;

/// No source text is known for the run.
pub(super) const NO_SOURCE: u32 = u32::MAX;

/// The text of one input file, kept to show the culprit line of a message.
#[derive(Clone, Debug)]
struct SourceText {
    /// Shared with the preprocessor while it reads the file.
    text: Arc<String>,
    /// Where its lines start: found for the first message that shows one
    /// (a large file's table is a pass over it and 8 bytes a line).
    starts: std::sync::OnceLock<Vec<usize>>,
}

#[derive(Clone, Debug)]
struct Run {
    /// First output line of the run (1-based).
    out: u32,
    /// Presumed file name and line of that output line.
    name: Arc<str>,
    line: u32,
    /// Source text index and physical line (1-based) in it.
    src: u32,
    phys: u32,
}

#[derive(Clone, Debug, Default)]
pub(super) struct LineTable {
    runs: Vec<Run>,
    count: u32,
    sources: Vec<SourceText>,
}

impl LineTable {
    /// Keep a file's text; the index names it in `push`.
    pub fn add_source(&mut self, text: Arc<String>) -> u32 {
        self.sources.push(SourceText {
            text,
            starts: std::sync::OnceLock::new(),
        });
        (self.sources.len() - 1) as u32
    }

    /// Number of output lines.
    pub fn count(&self) -> u32 {
        self.count
    }

    /// Record the next output line.
    pub fn push(&mut self, name: &Arc<str>, line: u32, src: u32, phys: u32) {
        self.count += 1;
        let n = self.count;
        if let Some(r) = self.runs.last() {
            let k = n - r.out;
            let continues = r.src == src
                && r.line.checked_add(k) == Some(line)
                && (src == NO_SOURCE || r.phys.checked_add(k) == Some(phys))
                && Arc::ptr_eq(&r.name, name);
            if continues {
                return;
            }
        }
        self.runs.push(Run {
            out: n,
            name: name.clone(),
            line,
            src,
            phys,
        });
    }

    /// The run holding output line `line` and the line's distance from the
    /// run's start. Lines past the end continue the last run.
    fn find(&self, line: u32) -> Option<(&Run, u32)> {
        let line = line.max(1);
        let i = self.runs.partition_point(|r| r.out <= line);
        let r = self.runs.get(i.checked_sub(1)?)?;
        Some((r, line - r.out))
    }

    pub fn origin(&self, line: u32, fallback: &Arc<str>) -> (Arc<str>, u32) {
        match self.find(line) {
            Some((r, k)) => (r.name.clone(), r.line.saturating_add(k)),
            None => (fallback.clone(), line),
        }
    }

    pub fn source_line(&self, line: u32) -> Option<Arc<str>> {
        let (r, k) = self.find(line)?;
        self.source_text(r.src, r.phys.checked_add(k)?)
    }

    /// Physical line `phys` (1-based) of source `src`.
    pub fn source_text(&self, src: u32, phys: u32) -> Option<Arc<str>> {
        let s = self.sources.get(src as usize)?;
        let starts = s.starts.get_or_init(|| super::source::line_starts(&s.text));
        super::source::line_text(&s.text, starts, phys)
    }
}
