//! The OBJ converter (`convert::obj`, obj2shade) on arbitrary bytes: the
//! input up to its first NUL byte is the OBJ file, the rest is what any
//! `mtllib` reads. A conversion must never panic, and what it writes must
//! parse with this project's parser into as many primitives as the
//! converter says it wrote triangles.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rayshade::convert::obj::{WriteOptions, convert};
use rayshade::{LoadOptions, load_scene};

fuzz_target!(|data: &[u8]| {
    let (obj, mtl) = match data.iter().position(|&c| c == 0) {
        Some(at) => (&data[..at], &data[at + 1..]),
        None => (data, &[][..]),
    };
    let mut libraries = |name: &str| Ok((name.to_string(), mtl.to_vec()));
    // The options vary with the input's length, so that every layout is
    // reached.
    let opts = WriteOptions {
        scene: data.len().is_multiple_of(2),
        instance: !data.len().is_multiple_of(3),
        grid: data.len().is_multiple_of(5).then_some(2),
        name: Some("whole".into()),
        ..WriteOptions::default()
    };
    match convert("fuzz.obj", obj, &mut libraries, &opts) {
        Ok((text, mesh)) => {
            for w in mesh.warnings() {
                let _ = w.to_string();
            }
            let mut text = String::from_utf8(text).expect("the output is UTF-8");
            if !opts.instance {
                // Names only: the scene instances the whole itself.
                text += "object whole\n";
            }
            let parsed = load_scene("fuzz.ray", &text, &LoadOptions::default())
                .unwrap_or_else(|d| panic!("the output does not parse: {d}\n{text}"));
            assert_eq!(parsed.scene.world.prim_count(), mesh.stats().triangles, "{text}");
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
