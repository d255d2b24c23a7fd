//! Running a real preprocessor (rayshade's `--cpp PROGRAM`) and reading the
//! line markers of its output into a line table.

use std::collections::HashMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use super::super::diag::Diagnostic;
use super::table::{LineTable, NO_SOURCE};
use super::{CppOptions, Preprocessed, split_words};

/// Run `program` (a command, possibly with its own arguments) on `path`
/// with the `-D`, `-U`, `-I` options, and map its output back through the
/// `# N "file"` markers it writes. Its standard error is passed on when it
/// succeeds and becomes the error message when it fails.
pub fn preprocess_external(
    program: &str,
    path: &Path,
    opts: &CppOptions,
) -> Result<Preprocessed, Diagnostic> {
    let words = split_words(program).map_err(|e| Diagnostic::error(e, None))?;
    let Some((prog, fixed)) = words.split_first() else {
        return Err(Diagnostic::error("no preprocessor program given", None));
    };
    let mut cmd = Command::new(prog);
    cmd.args(fixed);
    for (name, value) in &opts.defines {
        cmd.arg(format!("-D{name}={value}"));
    }
    for name in &opts.undefines {
        cmd.arg(format!("-U{name}"));
    }
    for dir in &opts.include_dirs {
        let mut a = OsString::from("-I");
        a.push(dir);
        cmd.arg(a);
    }
    cmd.arg(path).stdin(Stdio::null());
    let output = run_bounded(&mut cmd, &opts.cancel).map_err(|e| match e {
        RunError::Start(e) => {
            Diagnostic::error(format!("cannot run preprocessor `{program}`: {e}"), None)
        }
        RunError::TooLong => Diagnostic::error(
            format!(
                "preprocessor `{program}` wrote more than {} MiB; stopped",
                MAX_OUTPUT >> 20
            ),
            None,
        ),
        RunError::Interrupted => Diagnostic::error(crate::cancel::INTERRUPTED, None),
    })?;
    let stderr = String::from_utf8_lossy(&output.stderr);
    if !output.status.success() {
        return Err(Diagnostic::error(
            format!(
                "preprocessor `{program}` failed ({}){}{}",
                output.status,
                if stderr.trim().is_empty() { "" } else { ":\n" },
                stderr.trim_end()
            ),
            None,
        ));
    }
    if !stderr.trim().is_empty() {
        eprint!("{stderr}");
    }
    let text = String::from_utf8_lossy(&output.stdout);
    Ok(from_marked(&path.to_string_lossy(), &text, &mut |name| {
        std::fs::read(name).ok()
    }))
}

/// Most a preprocessor may write: the same bound as a scene file read
/// directly.
const MAX_OUTPUT: u64 = 1 << 32;
/// Most of its standard error that is kept for a message.
const MAX_STDERR: u64 = 1 << 20;

enum RunError {
    Start(std::io::Error),
    TooLong,
    Interrupted,
}

/// Runs `cmd` to its end, keeping at most MAX_OUTPUT bytes of its output;
/// the program is killed (and waited for) when it writes more or when
/// `cancel` is set, so it is never left running.
fn run_bounded(
    cmd: &mut Command,
    cancel: &crate::cancel::Cancel,
) -> Result<std::process::Output, RunError> {
    use std::io::Read;
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(RunError::Start)?;
    // Both pipes are drained on threads, so that a full one never blocks
    // the program while it is waited for.
    let overflow = Arc::new(AtomicBool::new(false));
    let drain = |pipe: Option<Box<dyn Read + Send>>, limit: u64, over: Option<Arc<AtomicBool>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(p) = pipe {
                let _ = p.take(limit + 1).read_to_end(&mut buf);
            }
            if let Some(over) = over {
                over.store(buf.len() as u64 > limit, Ordering::Relaxed);
            }
            buf
        })
    };
    let out = drain(
        child.stdout.take().map(|p| Box::new(p) as _),
        MAX_OUTPUT,
        Some(overflow.clone()),
    );
    let err = drain(
        child.stderr.take().map(|p| Box::new(p) as _),
        MAX_STDERR,
        None,
    );
    let stop = |child: &mut std::process::Child, why: RunError| {
        let _ = child.kill();
        let _ = child.wait();
        why
    };
    let status = loop {
        if cancel.is_set() {
            return Err(stop(&mut child, RunError::Interrupted));
        }
        if overflow.load(Ordering::Relaxed) {
            return Err(stop(&mut child, RunError::TooLong));
        }
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) => std::thread::sleep(std::time::Duration::from_millis(10)),
            Err(e) => return Err(stop(&mut child, RunError::Start(e))),
        }
    };
    let stdout = out.join().unwrap_or_default();
    if stdout.len() as u64 > MAX_OUTPUT {
        return Err(RunError::TooLong);
    }
    let mut stderr = err.join().unwrap_or_default();
    stderr.truncate(MAX_STDERR as usize);
    Ok(std::process::Output {
        status,
        stdout,
        stderr,
    })
}

/// A line marker: `# N "file" flags...` or `#line N "file"`.
fn marker(line: &str) -> Option<(u32, Option<String>)> {
    let rest = line.trim_start().strip_prefix('#')?.trim_start();
    let rest = match rest.strip_prefix("line") {
        Some(r) if r.starts_with([' ', '\t']) => r.trim_start(),
        _ => rest,
    };
    let digits = rest.len() - rest.trim_start_matches(|c: char| c.is_ascii_digit()).len();
    if digits == 0 {
        return None;
    }
    let n = rest[..digits]
        .parse::<u64>()
        .unwrap_or(u64::MAX)
        .min(u32::MAX as u64) as u32;
    let after = rest[digits..].trim_start();
    let name = after.strip_prefix('"').and_then(|s| {
        // The name ends at the first quote not escaped by a backslash.
        let mut out = String::new();
        let mut chars = s.chars();
        while let Some(c) = chars.next() {
            match c {
                '"' => return Some(out),
                '\\' => out.push(chars.next()?),
                c => out.push(c),
            }
        }
        None
    });
    Some((n, name))
}

/// Build the table from marked preprocessor output. Marker lines and
/// other `#` lines (pragmas a cpp passes on) become empty; `read` fetches
/// the text of a named file, to show its lines in messages.
pub(super) fn from_marked(
    name: &str,
    text: &str,
    read: &mut dyn FnMut(&str) -> Option<Vec<u8>>,
) -> Preprocessed {
    let main: Arc<str> = name.into();
    let mut table = LineTable::default();
    let mut names: HashMap<String, (Arc<str>, u32)> = HashMap::new();
    let mut source = |table: &mut LineTable, n: &str| -> (Arc<str>, u32) {
        if let Some(v) = names.get(n) {
            return v.clone();
        }
        let src = read(n)
            .map(|b| table.add_source(Arc::new(String::from_utf8_lossy(&b).into_owned())))
            .unwrap_or(NO_SOURCE);
        let v: (Arc<str>, u32) = (n.into(), src);
        names.insert(n.to_string(), v.clone());
        v
    };
    let (mut cur, mut src) = source(&mut table, name);
    let mut next = 1u32;
    let mut out = String::with_capacity(text.len());
    for l in text.lines() {
        let is_hash = l.trim_start().starts_with('#');
        if let Some((n, file)) = is_hash.then(|| marker(l)).flatten() {
            table.push(&cur, next, NO_SOURCE, 0);
            if let Some(file) = file {
                (cur, src) = source(&mut table, &file);
            }
            next = n;
        } else {
            table.push(&cur, next, src, next);
            next = next.saturating_add(1);
        }
        if !is_hash {
            out.push_str(l);
        }
        out.push('\n');
    }
    // The files the markers name, other than the scene itself, that exist.
    let includes = names
        .into_iter()
        .filter(|(n, (_, src))| *src != NO_SOURCE && n != name)
        .map(|(n, _)| PathBuf::from(n))
        .collect();
    Preprocessed {
        text: out,
        lines: table,
        name: main,
        includes,
    }
}
