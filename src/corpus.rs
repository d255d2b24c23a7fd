//! Where the shared conformance corpus is, for the tests that read it.
//!
//! The corpus (`../shared/conformance` beside the project) is there in CI
//! and on the developers' machines, not in a fresh clone. A test that needs
//! it asks [`find`]: when the corpus is missing the test is skipped with a
//! one-line notice, unless `RAYSHADE_REQUIRE_CORPUS` is set (CI sets it),
//! in which case the test fails, so that a missing corpus cannot pass
//! silently where the corpus is supposed to be.
//!
//! This file is compiled into the library's unit tests and, through
//! `#[path]`, into the integration tests and the conformance runner's.

#![allow(dead_code)]

use std::io::Write;
use std::path::PathBuf;

/// The corpus folder: `$RAYSHADE_CORPUS` if set, else `../shared/conformance`
/// beside the crate.
pub fn root() -> PathBuf {
    match std::env::var_os("RAYSHADE_CORPUS") {
        Some(p) => PathBuf::from(p),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/conformance"),
    }
}

/// `rel` inside the corpus, or `None` (after the notice) when the corpus
/// is absent. `test` names the test in the notice.
pub fn find(test: &str, rel: &str) -> Option<PathBuf> {
    let root = root();
    if root.is_dir() {
        let path = root.join(rel);
        assert!(
            path.exists(),
            "{test}: the corpus at {} has no {rel}",
            root.display()
        );
        return Some(path);
    }
    assert!(
        std::env::var_os("RAYSHADE_REQUIRE_CORPUS").is_none(),
        "{test}: RAYSHADE_REQUIRE_CORPUS is set but there is no corpus at {}",
        root.display()
    );
    // Straight to the process's standard error: the test harness captures
    // `eprintln!` of passing tests, and this line is for the person reading
    // the run.
    let _ = writeln!(
        std::io::stderr(),
        "{test}: no conformance corpus at {}; what needs it is skipped",
        root.display()
    );
    None
}
