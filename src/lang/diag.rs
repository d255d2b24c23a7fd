//! Diagnostics: errors and warnings that point into the scene text.
//!
//! Every message carries the original file and line (after undoing the
//! preprocessor's includes and line markers), the column when known, and the
//! text of that line so it can be shown with a caret under the culprit.

use std::fmt;
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    Error,
    Warning,
}

/// A place in an input file. Lines and columns count from 1; column 0 means
/// "the whole line".
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    pub file: Arc<str>,
    pub line: u32,
    pub col: u32,
    /// Width of the culprit in characters, for the caret line (at least 1).
    pub len: u32,
    /// The source line, when it is available.
    pub text: Option<Arc<str>>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    pub severity: Severity,
    pub message: String,
    pub loc: Option<Location>,
    /// How many occurrences this stands for. Above one, the message sums
    /// up a warning repeated over the scene and `loc` is the first of them.
    pub count: u64,
    /// Advice shown on a line of its own after the message.
    pub note: Option<String>,
}

impl Diagnostic {
    pub fn error(message: impl Into<String>, loc: Option<Location>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Error,
            message: message.into(),
            loc,
            count: 1,
            note: None,
        }
    }
    pub fn warning(message: impl Into<String>, loc: Option<Location>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Warning,
            message: message.into(),
            loc,
            count: 1,
            note: None,
        }
    }
}

/// How many characters of a source line a message shows at most.
const SHOWN: usize = 100;

impl fmt::Display for Location {
    /// `file:line:col`, or `file:line` when the column is unknown.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.col > 0 {
            write!(f, "{}:{}:{}", self.file, self.line, self.col)
        } else {
            write!(f, "{}:{}", self.file, self.line)
        }
    }
}

/// Longest name or text shown between backquotes in a message.
const QUOTED: usize = 60;

/// The message with every backquoted part longer than QUOTED characters
/// cut, so that a 100 MB identifier does not become a 100 MB message.
fn shorten_quoted(message: &str) -> std::borrow::Cow<'_, str> {
    let mut parts = message.split('`');
    if !message
        .split('`')
        .skip(1)
        .step_by(2)
        .any(|q| q.chars().count() > QUOTED)
    {
        return message.into();
    }
    let mut out = String::new();
    let mut quoted = false;
    if let Some(first) = parts.next() {
        out.push_str(first);
    }
    for part in parts {
        quoted = !quoted;
        out.push('`');
        if quoted && part.chars().count() > QUOTED {
            out.extend(part.chars().take(QUOTED - 3));
            out.push_str("...");
        } else {
            out.push_str(part);
        }
    }
    out.into()
}

impl fmt::Display for Diagnostic {
    /// `file:line:col: error: message`, then the line and a caret, then the
    /// note. A summary of repeated warnings is one line naming the first.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        match &self.loc {
            None => write!(f, "{kind}: {}", shorten_quoted(&self.message))?,
            // One caret display stands for all of them: it would show only
            // the first, which the summary already names.
            Some(loc) if self.count > 1 => write!(
                f,
                "{kind}: {}; first at {loc}",
                shorten_quoted(&self.message)
            )?,
            Some(loc) => self.write_located(f, kind, loc)?,
        }
        if let Some(note) = &self.note {
            write!(f, "\n      = note: {note}")?;
        }
        Ok(())
    }
}

impl Diagnostic {
    fn write_located(&self, f: &mut fmt::Formatter<'_>, kind: &str, loc: &Location) -> fmt::Result {
        write!(f, "{loc}: {kind}: {}", shorten_quoted(&self.message))?;
        if let Some(text) = &loc.text {
            let text = text.trim_end_matches(['\n', '\r']);
            // Long lines (generated scenes, binary garbage) are cut to a
            // window around the culprit so the message stays readable.
            let chars: Vec<char> = text.chars().collect();
            let col = (loc.col as usize).saturating_sub(1).min(chars.len());
            let start = col.saturating_sub(SHOWN / 2);
            let end = (start + SHOWN).min(chars.len());
            let shown: String = chars[start..end]
                .iter()
                .map(|&c| if c.is_control() && c != '\t' { '?' } else { c })
                .collect();
            let lead = if start > 0 { "..." } else { "" };
            let tail = if end < chars.len() { "..." } else { "" };
            write!(f, "\n{:>5} | {lead}{shown}{tail}", loc.line)?;
            if loc.col > 0 {
                // Tabs in the prefix are kept so the caret lines up.
                let prefix: String = std::iter::repeat_n(' ', lead.len())
                    .chain(
                        chars[start..col]
                            .iter()
                            .map(|&c| if c == '\t' { '\t' } else { ' ' }),
                    )
                    .collect();
                let width = (loc.len.max(1) as usize).min(end.saturating_sub(col).max(1));
                write!(f, "\n      | {prefix}{}", "^".repeat(width))?;
            }
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostic {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_quoted_names_are_cut() {
        let name = "x".repeat(1_000_000);
        let d = Diagnostic::error(format!("undefined surface `{name}` here `ok`"), None);
        let shown = d.to_string();
        assert!(shown.len() < 200, "{}", shown.len());
        assert!(
            shown.contains(&format!("`{}...` here `ok`", "x".repeat(57))),
            "{shown}"
        );
        let short = Diagnostic::error("a `b` c", None);
        assert_eq!(short.to_string(), "error: a `b` c");
    }

    #[test]
    fn shows_line_and_caret() {
        let d = Diagnostic::error(
            "expected a number after `sphere`, found `eyep`",
            Some(Location {
                file: "a.ray".into(),
                line: 3,
                col: 8,
                len: 4,
                text: Some("sphere eyep 1 2 3".into()),
            }),
        );
        let s = d.to_string();
        assert!(s.starts_with("a.ray:3:8: error: expected a number"));
        assert!(s.ends_with("      |        ^^^^"), "{s}");
    }

    #[test]
    fn long_lines_are_cut_around_the_column() {
        let line = format!("{}BAD{}", "x".repeat(500), "y".repeat(500));
        let d = Diagnostic::error(
            "bad",
            Some(Location {
                file: "g.ray".into(),
                line: 1,
                col: 501,
                len: 3,
                text: Some(line.into()),
            }),
        );
        let s = d.to_string();
        let shown = s.lines().nth(1).unwrap();
        assert!(shown.len() < 130, "{shown}");
        assert!(shown.contains("BAD"));
        let caret = s.lines().nth(2).unwrap();
        let at = caret.find('^').unwrap();
        assert_eq!(&shown[at..at + 3], "BAD");
    }
}
