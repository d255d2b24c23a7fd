//! The whole pipeline at a small resolution: preprocess, parse, resolve
//! settings, render one 8x8 frame on one thread, encode it in every output
//! format into memory.
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use rayshade::image::{Format, WriteOptions, write_to};
use rayshade::{LoadOptions, Overrides, RenderSettings, Renderer, frame_to_picture, load_scene};

#[path = "common.rs"]
mod common;

fn pool() -> &'static rayon::ThreadPool {
    static POOL: OnceLock<rayon::ThreadPool> = OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("a one-thread pool")
    })
}

fuzz_target!(|data: &[u8]| {
    let text = common::scene_text(data);
    let Ok(parsed) = load_scene("fuzz.ray", &text, &LoadOptions::default()) else {
        return;
    };
    // Small and cheap whatever the scene asks for: the point is to reach
    // every shading path, not to spend time per pixel; 8x8 is enough that
    // eye rays really meet the scene's objects (extreme numbers in its
    // geometry, camera and textures then make extreme rays).
    let overrides = Overrides {
        resolution: Some((8, 8)),
        samples: Some(2),
        maxdepth: Some(3),
        frames: Some(1),
        ..Default::default()
    };
    let Ok(settings) = RenderSettings::resolve(&parsed.scene.settings, &overrides) else {
        return;
    };
    let Ok(renderer) = Renderer::new(&parsed.scene, &settings) else {
        return;
    };
    let (frame, _stats) = pool().install(|| renderer.render_frame(settings.start_frame, &|_| {}));
    assert_eq!(frame.pixels.len(), frame.width * frame.height);
    let pic = frame_to_picture(frame);
    let wopts = WriteOptions::default();
    for format in [
        Format::Png,
        Format::Ppm,
        Format::Mtv,
        Format::Rle,
        Format::Exr,
    ] {
        let mut out = Vec::new();
        let _ = write_to(&mut out, format, &pic, &wopts);
    }
});
