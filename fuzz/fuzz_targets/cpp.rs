//! The built-in C preprocessor alone: any text must give output or a
//! diagnostic, never a panic, a hang or unbounded memory.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rayshade::lang::cpp::{CppOptions, decode_lossy, preprocess};

fuzz_target!(|data: &[u8]| {
    let (text, _warning) = decode_lossy("fuzz.ray", data);
    let opts = CppOptions::default();
    if let Ok((pre, _warnings)) = preprocess("fuzz.ray", &text, &opts) {
        // The line table must answer for every output line (and one past
        // the end, which diagnostics at end of input ask for).
        let n = pre.line_count();
        for line in 1..=n.saturating_add(1).min(10_000) {
            let _ = pre.location(line, 1, 1);
        }
    }
});
