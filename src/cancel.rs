//! A request to stop long work early, set from another thread (the
//! command's Ctrl-C and SIGTERM handler) and polled by the work itself:
//! the preprocessor once a line, the parser every few thousand tokens, an
//! external preprocessor while it runs.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// `Cancel::default()` never asks to stop.
#[derive(Clone, Debug, Default)]
pub struct Cancel(Option<Arc<AtomicBool>>);

impl Cancel {
    /// Stops work when `flag` becomes true.
    pub fn new(flag: Arc<AtomicBool>) -> Cancel {
        Cancel(Some(flag))
    }

    pub fn is_set(&self) -> bool {
        self.0.as_ref().is_some_and(|f| f.load(Ordering::Relaxed))
    }
}

/// Options that carry a `Cancel` compare equal whatever their flags: it
/// says when to stop, not what to compute.
impl PartialEq for Cancel {
    fn eq(&self, _: &Cancel) -> bool {
        true
    }
}

impl Eq for Cancel {}

/// The message of work stopped by a `Cancel`.
pub const INTERRUPTED: &str = "interrupted";
