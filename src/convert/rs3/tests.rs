//! Each construct converted and read back by this project's 4.0 parser.

use super::convert;
use crate::load::{LoadOptions, load_scene};

/// The 4.0 text of a 3.0 scene, checked to load.
fn conv(s: &str) -> String {
    let c = convert("t.ray", s).unwrap_or_else(|e| panic!("{e}"));
    if let Err(e) = load_scene("t.ray", &c.text, &LoadOptions::default()) {
        panic!("the output does not load: {e}\n{}", c.text);
    }
    c.text
}

#[test]
fn placeholder() {
    assert!(
        conv("surface s 0 0 0 1 1 1 0 0 0 0 0 0 1\nsphere s 1 0 0 0\n")
            .contains("sphere s 1 0 0 0")
    );
}
