//! Lexer and parser (with scene building: hierarchies, textures, data files)
//! on raw text, preprocessor off (`rayshade -u`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use rayshade::{LoadOptions, Preprocessor, load_scene};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let text = common::scene_text(data);
    let opts = LoadOptions {
        preprocessor: Preprocessor::Off,
        ..Default::default()
    };
    match load_scene("fuzz.ray", &text, &opts) {
        Ok(parsed) => {
            for w in &parsed.warnings {
                let _ = w.to_string();
            }
        }
        Err(d) => {
            // Rendering the diagnostic (caret line included) must not panic.
            let _ = d.to_string();
        }
    }
});
