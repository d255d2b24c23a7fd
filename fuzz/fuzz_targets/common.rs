//! Shared set-up for the fuzz targets.
//!
//! Scenes name data files (height fields, colormaps, image textures) and
//! `#include` files relative to the working folder. The targets run from
//! wherever the fuzzer was started; `fuzz/run.sh` and `fuzz/ci.sh` start it
//! in a scratch folder holding copies of the conformance data files, so that
//! mutated scenes reach the file readers too.

use std::borrow::Cow;

/// The fuzz input as scene text. Invalid UTF-8 goes through the same lossy
/// decoding as the command line uses for files.
pub fn scene_text(data: &[u8]) -> Cow<'_, str> {
    String::from_utf8_lossy(data)
}
