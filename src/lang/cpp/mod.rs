//! The C preprocessor that Rayshade ran over every scene.
//!
//! `preprocess` does the job built in: `#include`, object- and
//! function-like macros (with `#`, `##`, variadic parameters and the usual
//! no-self-expansion rule), conditionals with full integer expressions,
//! `#line` and `# N "file"` markers, `#error`, `#warning`, `#pragma`
//! (only `once` does anything). `preprocess_external` runs a real cpp
//! instead and reads its line markers.
//!
//! The output keeps the input's line structure: every input line gives one
//! output line (directives and skipped lines become empty, an `#include`
//! line is followed by the included file's lines), comments turn into
//! spaces of the same width, and text that no macro touches keeps its
//! columns. A line table maps each output line back to the original file
//! and line so that later errors point at what the user wrote.
//!
//! Input that is not UTF-8 is read lossily: invalid bytes become U+FFFD
//! and a warning names the first line holding one (see `decode_lossy`).

mod blocks;
mod engine;
mod expr;
mod external;
mod macros;
mod source;
mod table;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::diag::{Diagnostic, Location};
use table::LineTable;

pub use external::preprocess_external;
pub(crate) use source::{line_starts, line_text};

/// What the `-P` argument string (or the command line) asks of the
/// preprocessor.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CppOptions {
    /// `-DNAME=VALUE`; VALUE is "1" for a bare `-DNAME`. NAME may carry a
    /// parameter list, `-DF(x)=x`, as with cpp.
    pub defines: Vec<(String, String)>,
    pub undefines: Vec<String>,
    pub include_dirs: Vec<PathBuf>,
    /// Stops the preprocessor (at the next line) or the external program.
    pub cancel: crate::cancel::Cancel,
}

/// Preprocessed text and where each of its lines came from.
#[derive(Clone, Debug)]
pub struct Preprocessed {
    /// Every line ends with `\n`.
    pub text: String,
    lines: LineTable,
    /// What to call the input when the table knows nothing (no lines).
    name: Arc<str>,
    /// The files included, each once, in the order first read.
    pub includes: Vec<PathBuf>,
}

impl Preprocessed {
    /// Original file and line of output line `line` (1-based). Lines past
    /// the end continue the last line's numbering.
    pub fn origin(&self, line: u32) -> (Arc<str>, u32) {
        self.lines.origin(line, &self.name)
    }

    /// The original text of output line `line`, for caret display.
    pub fn source_line(&self, line: u32) -> Option<Arc<str>> {
        self.lines.source_line(line)
    }

    /// A Location for output line/col: maps to the original file and line,
    /// keeps the column.
    pub fn location(&self, line: u32, col: u32, len: u32) -> Location {
        let (file, line_no) = self.origin(line);
        Location {
            file,
            line: line_no,
            col,
            len: len.max(1),
            text: self.source_line(line),
        }
    }

    /// Number of output lines.
    pub fn line_count(&self) -> u32 {
        self.lines.count()
    }

    /// No preprocessing (rayshade -u): the text as is, lines 1:1 to `name`.
    pub fn identity(name: &str, text: String) -> Preprocessed {
        let name: Arc<str> = name.into();
        let mut lines = LineTable::default();
        let n = source::line_starts(&text).len() as u32;
        let src = lines.add_source(Arc::new(text.clone()));
        for i in 1..=n {
            lines.push(&name, i, src, i);
        }
        Preprocessed {
            text,
            lines,
            name,
            includes: Vec::new(),
        }
    }
}

/// What is wrong with the preprocessor's options (`-P`), or with the
/// command line of an external preprocessor (`--cpp`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CppArgsError {
    /// A quote (`quote`, `'` or `"`) is not closed in `text`.
    #[error("unmatched {quote} in \"{text}\"")]
    UnmatchedQuote { quote: char, text: String },
    /// An option other than `-D`, `-U` and `-I`.
    #[error("unsupported preprocessor option `{option}` (only -D, -U and -I are understood)")]
    Unsupported { option: String },
    /// `-D`, `-U` or `-I` ends the string without its argument.
    #[error("option {option} needs an argument")]
    MissingArgument { option: String },
    /// `-D` with nothing before its `=`.
    #[error("option -D{arg}: no macro name given")]
    NoMacroName { arg: String },
}

/// For callers that still pass errors on as text: the message, as shown.
impl From<CppArgsError> for String {
    fn from(e: CppArgsError) -> String {
        e.to_string()
    }
}

/// Split a shell-like argument string: whitespace separates words, single
/// quotes keep everything, double quotes keep all but `\"` and `\\`.
pub(super) fn split_words(s: &str) -> Result<Vec<String>, CppArgsError> {
    let unmatched = |quote| CppArgsError::UnmatchedQuote {
        quote,
        text: s.to_string(),
    };
    let mut words = Vec::new();
    let mut cur = String::new();
    let mut in_word = false;
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        match c {
            c if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut cur));
                    in_word = false;
                }
            }
            '\'' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(c) => cur.push(c),
                        None => return Err(unmatched('\'')),
                    }
                }
            }
            '"' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('"') => break,
                        Some('\\') => match chars.next() {
                            Some(c @ ('"' | '\\')) => cur.push(c),
                            Some(c) => {
                                cur.push('\\');
                                cur.push(c);
                            }
                            None => return Err(unmatched('"')),
                        },
                        Some(c) => cur.push(c),
                        None => return Err(unmatched('"')),
                    }
                }
            }
            '\\' => {
                in_word = true;
                if let Some(c) = chars.next() {
                    cur.push(c);
                }
            }
            c => {
                in_word = true;
                cur.push(c);
            }
        }
    }
    if in_word {
        words.push(cur);
    }
    Ok(words)
}

/// Parse the `-P "args"` string: `-D`, `-U` and `-I`, each either glued to
/// its argument or followed by it as the next word.
pub fn parse_cpp_args(args: &str) -> Result<CppOptions, CppArgsError> {
    let words = split_words(args)?;
    let mut opts = CppOptions::default();
    let mut it = words.into_iter();
    while let Some(w) = it.next() {
        let Some(flag @ ("-D" | "-U" | "-I")) = w.get(..2) else {
            return Err(CppArgsError::Unsupported { option: w });
        };
        let arg = if w.len() > 2 {
            w[2..].to_string()
        } else {
            it.next().ok_or_else(|| CppArgsError::MissingArgument {
                option: flag.to_string(),
            })?
        };
        match flag {
            "-D" => {
                let (name, value) = match arg.split_once('=') {
                    Some((n, v)) => (n.to_string(), v.to_string()),
                    None => (arg.clone(), "1".to_string()),
                };
                if name.is_empty() {
                    return Err(CppArgsError::NoMacroName { arg });
                }
                opts.defines.push((name, value));
            }
            "-U" => opts.undefines.push(arg),
            _ => opts.include_dirs.push(PathBuf::from(arg)),
        }
    }
    Ok(opts)
}

/// `decode_lossy` taking the bytes: valid UTF-8, the usual case, becomes
/// the text without a copy.
pub fn decode_lossy_owned(name: &str, bytes: Vec<u8>) -> (String, Option<Diagnostic>) {
    match String::from_utf8(bytes) {
        Ok(text) => (text, None),
        Err(e) => decode_lossy(name, e.as_bytes()),
    }
}

/// Decode file bytes, replacing invalid UTF-8 by U+FFFD; the warning (if
/// any) points at the first line that held invalid bytes.
pub fn decode_lossy(name: &str, bytes: &[u8]) -> (String, Option<Diagnostic>) {
    match std::str::from_utf8(bytes) {
        Ok(s) => (s.to_string(), None),
        Err(e) => {
            let good = e.valid_up_to();
            let line = bytes[..good].iter().filter(|&&b| b == b'\n').count() as u32 + 1;
            let start = bytes[..good]
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |p| p + 1);
            let col = String::from_utf8_lossy(&bytes[start..good]).chars().count() as u32 + 1;
            let text = String::from_utf8_lossy(bytes).into_owned();
            let shown = text.lines().nth(line as usize - 1).map(Arc::from);
            let warning = Diagnostic::warning(
                "file is not valid UTF-8; invalid bytes were replaced by U+FFFD",
                Some(Location {
                    file: name.into(),
                    line,
                    col,
                    len: 1,
                    text: shown,
                }),
            );
            (text, Some(warning))
        }
    }
}

/// Preprocess `text`. `name` is what diagnostics call the file ("-" or
/// "<stdin>" for standard input; includes then resolve from the current
/// folder). The vector holds the warnings.
pub fn preprocess(
    name: &str,
    text: &str,
    opts: &CppOptions,
) -> Result<(Preprocessed, Vec<Diagnostic>), Diagnostic> {
    let mut own = crate::room::with_room(text.len());
    own.push_str(text);
    preprocess_owned(name, own, opts)
}

/// `preprocess` of a text it keeps (for the messages that show a line of
/// it) without a copy.
pub fn preprocess_owned(
    name: &str,
    text: String,
    opts: &CppOptions,
) -> Result<(Preprocessed, Vec<Diagnostic>), Diagnostic> {
    run_engine(
        name,
        text,
        opts,
        engine::Engine::new(opts.include_dirs.clone()),
    )
}

/// `preprocess` with every line through the general expansion, to test
/// the shortcuts against.
#[cfg(test)]
fn preprocess_without_shortcuts(
    name: &str,
    text: &str,
    opts: &CppOptions,
) -> Result<(Preprocessed, Vec<Diagnostic>), Diagnostic> {
    let mut e = engine::Engine::new(opts.include_dirs.clone());
    e.without_shortcuts();
    run_engine(name, text.to_string(), opts, e)
}

fn run_engine(
    name: &str,
    text: String,
    opts: &CppOptions,
    mut e: engine::Engine,
) -> Result<(Preprocessed, Vec<Diagnostic>), Diagnostic> {
    e.set_cancel(opts.cancel.clone());
    e.command_line(opts)?;
    let dir = if name == "-" || name == "<stdin>" {
        PathBuf::new()
    } else {
        Path::new(name)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    };
    e.run_main(name, dir, text)?;
    let (text, lines, warnings, includes) = e.finish();
    let pre = Preprocessed {
        text,
        lines,
        name: name.into(),
        includes,
    };
    Ok((pre, warnings))
}
