//! What can be wrong with an NFF file, as typed errors with the place.

use thiserror::Error;

use crate::lang::diag::{Diagnostic, Location};
use crate::render::RenderError;

/// Why an NFF file could not be converted, and where. (Boxed: errors are
/// rare, and the results that carry them are kept small.)
#[derive(Debug, Error)]
#[error("{}", .0.kind)]
pub struct NffError(Box<Located>);

#[derive(Debug)]
struct Located {
    kind: NffErrorKind,
    loc: Option<Location>,
    note: Option<String>,
}

impl NffError {
    pub(super) fn new(kind: NffErrorKind, loc: Option<Location>, note: Option<String>) -> NffError {
        NffError(Box::new(Located { kind, loc, note }))
    }

    pub fn kind(&self) -> &NffErrorKind {
        &self.0.kind
    }

    pub fn location(&self) -> Option<&Location> {
        self.0.loc.as_ref()
    }

    /// Advice, or where the entity started when the culprit is on another
    /// line.
    pub fn note(&self) -> Option<&str> {
        self.0.note.as_deref()
    }
}

#[derive(Debug, Error)]
#[non_exhaustive]
pub enum NffErrorKind {
    #[error("unknown NFF entity `{0}`")]
    UnknownEntity(String),
    /// `expected` is "a number (the radius)" and the like.
    #[error("expected {expected} after `{entity}`, found `{found}`")]
    Expected {
        expected: String,
        entity: &'static str,
        found: String,
    },
    #[error("`{found}` is not a finite number ({what} of `{entity}`)")]
    NotFinite {
        what: String,
        entity: &'static str,
        found: String,
    },
    #[error("the file ends inside `{entity}`: expected {expected}")]
    FileEnds {
        expected: String,
        entity: &'static str,
    },
    #[error("expected {expected} after `{entity}`, found the end of the line")]
    LineEnds {
        expected: String,
        entity: &'static str,
    },
    #[error("`{entity}` needs at least 3 vertices, not {count}")]
    TooFewVertices { entity: &'static str, count: i64 },
    /// A value computed from the file's numbers that is too large for a
    /// double (a colour of 1e200 times a Kd of 1e200).
    #[error("{what} of `{entity}` is too large (it overflows)")]
    Overflow {
        what: &'static str,
        entity: &'static str,
    },
    #[error("{0}")]
    Resolution(RenderError),
    #[error("{}", crate::cancel::INTERRUPTED)]
    Interrupted,
}

impl From<NffError> for Diagnostic {
    fn from(e: NffError) -> Diagnostic {
        let Located { kind, loc, note } = *e.0;
        let mut d = Diagnostic::error(kind.to_string(), loc);
        d.note = note;
        d
    }
}
