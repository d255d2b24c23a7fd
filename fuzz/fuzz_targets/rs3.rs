//! The Rayshade 3.0 converter (`convert::rs3`) on arbitrary text, and the
//! 4.0 parser on what it writes: neither may panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rayshade::convert::rs3::convert;
use rayshade::{LoadOptions, load_scene};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let text = common::scene_text(data);
    match convert("fuzz.ray", &text) {
        Ok(c) => {
            for w in &c.warnings {
                let _ = w.to_string();
            }
            match load_scene("fuzz.ray", &c.text, &LoadOptions::default()) {
                Ok(p) => p.warnings.iter().for_each(|w| drop(w.to_string())),
                Err(d) => drop(d.to_string()),
            }
        }
        Err(d) => drop(d.to_string()),
    }
});
