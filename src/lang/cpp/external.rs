//! Running a real preprocessor (rayshade's `--cpp PROGRAM`) and reading the
//! line markers of its output into a line table.

use std::collections::HashMap;
use std::ffi::OsString;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;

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
    let output = cmd.output().map_err(|e| {
        Diagnostic::error(format!("cannot run preprocessor `{program}`: {e}"), None)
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
            .map(|b| table.add_source(String::from_utf8_lossy(&b).into_owned()))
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
    Preprocessed {
        text: out,
        lines: table,
        name: main,
    }
}
