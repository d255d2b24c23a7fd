//! Inputs found by the fuzz targets in fuzz/ (crashes, hangs, slow or
//! memory-hungry inputs), kept as regression tests. Each subfolder is named
//! after the target that found its inputs and runs them through the same
//! library calls as that target (fuzz/fuzz_targets/TARGET.rs):
//!
//! - `cpp/`: the built-in preprocessor;
//! - `parse/`: lexer and parser with the preprocessor off;
//! - `render/`: the whole pipeline at 8x8, every output format in memory;
//! - `raster/`: the image-texture decoders;
//! - `rs3/`: the Rayshade 3.0 converter, then the parser on its output;
//! - `nff/`: the NFF converter, then the parser on what it wrote;
//! - `obj/`: the OBJ converter, its output read back (the input up to its
//!   first NUL byte is the OBJ file, the rest every `mtllib`'s library);
//! - `tile/`: the tile-file reader, also with the checksum made right.
//!
//! An input passes when it gives a value or an error within the time limit,
//! without a panic. Each runs on a thread with the main thread's 8 MiB
//! stack, as in the `rayshade` command. Add a file by copying the fuzzer's
//! artifact into the right folder (any name; `README.md` files are skipped)
//! with the minimized input (`cargo fuzz tmin`) where possible.
//!
//! The data files scenes may name (hill.hf, planet.map, ...) are not at
//! hand here, so inputs are run from a scratch folder; an input that needs
//! one gets the "cannot open" error path, which must not panic either.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rayshade::image::{Format, WriteOptions, write_to};
use rayshade::lang::cpp::{CppOptions, decode_lossy, preprocess};
use rayshade::{
    LoadOptions, Overrides, Preprocessor, RenderSettings, Renderer, frame_to_picture, load_scene,
};

/// Longest any single input may take in a release build.
const TIME_LIMIT: Duration = Duration::from_secs(20);

fn cpp(data: &[u8]) {
    let (text, _) = decode_lossy("fuzz.ray", data);
    if let Ok((pre, _)) = preprocess("fuzz.ray", &text, &CppOptions::default()) {
        let n = pre.line_count();
        for line in 1..=n.saturating_add(1).min(10_000) {
            let _ = pre.location(line, 1, 1);
        }
    }
}

fn parse(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let opts = LoadOptions {
        preprocessor: Preprocessor::Off,
        ..Default::default()
    };
    match load_scene("fuzz.ray", &text, &opts) {
        Ok(p) => p.warnings.iter().for_each(|w| drop(w.to_string())),
        Err(d) => drop(d.to_string()),
    }
}

fn render(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let Ok(parsed) = load_scene("fuzz.ray", &text, &LoadOptions::default()) else {
        return;
    };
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
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (frame, _) = pool.install(|| renderer.render_frame(settings.start_frame, &|_| {}));
    assert_eq!(frame.pixels.len(), frame.width * frame.height);
    let pic = frame_to_picture(frame);
    for format in [
        Format::Png,
        Format::Ppm,
        Format::Mtv,
        Format::Rle,
        Format::Exr,
    ] {
        let _ = write_to(Vec::new(), format, &pic, &WriteOptions::default());
    }
}

fn rs3(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    match rayshade::convert::rs3::convert("fuzz.ray", &text) {
        Ok(c) => match load_scene("fuzz.ray", &c.text, &LoadOptions::default()) {
            Ok(p) => p.warnings.iter().for_each(|w| drop(w.to_string())),
            Err(d) => drop(d.to_string()),
        },
        Err(d) => drop(d.to_string()),
    }
}

fn raster(data: &[u8]) {
    if let Ok(r) = rayshade::image::read::decode(data) {
        assert_eq!(r.data.len(), r.width * r.height * r.channels);
        let _ = r.get(r.width, r.height, r.channels);
    }
}

fn nff(data: &[u8]) {
    use rayshade::convert::nff;
    let (text, _) = decode_lossy("fuzz.nff", data);
    let converted = match nff::convert("fuzz.nff", &text, &Default::default()) {
        Ok(c) => c,
        Err(e) => return drop(rayshade::Diagnostic::from(e).to_string()),
    };
    converted.warnings.iter().for_each(|w| drop(w.to_string()));
    let map = converted.source_map("fuzz.nff", &text);
    match rayshade::lang::parser::parse(&converted.text, &map, &Default::default()) {
        Ok(p) => p.warnings.iter().for_each(|w| drop(w.to_string())),
        Err(d) => {
            let m = &d.message;
            assert!(
                !(m.starts_with("expected")
                    || m.contains("unexpected")
                    || m.contains("cannot start")),
                "the converter wrote text rayshade cannot read: {d}"
            );
        }
    }
}

fn obj(data: &[u8]) {
    use rayshade::convert::obj::{WriteOptions, convert};
    let (obj, mtl) = match data.iter().position(|&c| c == 0) {
        Some(at) => (&data[..at], &data[at + 1..]),
        None => (data, &[][..]),
    };
    let mut libraries = |name: &str| Ok((name.to_string(), mtl.to_vec()));
    let opts = WriteOptions {
        scene: data.len().is_multiple_of(2),
        instance: !data.len().is_multiple_of(3),
        grid: data.len().is_multiple_of(5).then_some(2),
        name: Some("whole".into()),
        ..WriteOptions::default()
    };
    match convert("fuzz.obj", obj, &mut libraries, &opts) {
        Ok((text, mesh)) => {
            mesh.warnings().iter().for_each(|w| drop(w.to_string()));
            let mut text = String::from_utf8(text).expect("the output is UTF-8");
            if !opts.instance {
                text += "object whole\n";
            }
            let parsed = load_scene("fuzz.ray", &text, &LoadOptions::default())
                .unwrap_or_else(|d| panic!("the output does not parse: {d}"));
            assert_eq!(parsed.scene.world.prim_count(), mesh.stats().triangles);
        }
        Err(e) => drop(e.to_string()),
    }
}

fn tile(data: &[u8]) {
    use rayshade::job::tile::{checksum, decode, write_tile};
    let mut sealed;
    let mut input = data;
    if decode("fuzz.rstile", data).is_err() && data.len() >= 8 {
        sealed = data[..data.len() - 8].to_vec();
        let sum = checksum(&sealed);
        sealed.extend_from_slice(&sum.to_le_bytes());
        input = &sealed;
    }
    match decode("fuzz.rstile", input) {
        Ok(tile) => {
            let mut again = Vec::new();
            write_tile(&mut again, &tile.info, &tile.pixels, &tile.states).unwrap();
            let back = decode("again.rstile", &again).unwrap();
            assert_eq!(back.info, tile.info);
            assert_eq!(back.states, tile.states);
        }
        Err(e) => drop(e.to_string()),
    }
}

fn inputs(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz-regressions")
        .join(target);
    let mut v: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(rd) => rd
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_file())
            .collect(),
        Err(_) => Vec::new(),
    };
    v.retain(|p| p.file_name().is_some_and(|n| n != "README.md"));
    v.sort();
    v
}

/// Runs every input of `target` through `f`, each on its own 8 MiB thread,
/// and reports all failures together.
fn run_all(target: &str, f: fn(&[u8])) {
    // Scenes name data files relative to the working folder: give them an
    // empty one so nothing in the repository is read or written by accident.
    // Only tests of this binary change it, and they all want the same one.
    let work =
        std::env::temp_dir().join(format!("rayshade-fuzz-regressions-{}", std::process::id()));
    std::fs::create_dir_all(&work).unwrap();
    std::env::set_current_dir(&work).unwrap();
    let mut failures = Vec::new();
    for path in inputs(target) {
        let data = std::fs::read(&path).unwrap();
        let start = Instant::now();
        let outcome = std::thread::Builder::new()
            .stack_size(8 << 20)
            .spawn(move || f(&data))
            .unwrap()
            .join();
        let took = start.elapsed();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if outcome.is_err() {
            failures.push(format!("{target}/{name}: panicked"));
        } else if took > TIME_LIMIT {
            failures.push(format!(
                "{target}/{name}: took {took:?} (limit {TIME_LIMIT:?})"
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "fuzz regressions failed:\n{}",
        failures.join("\n")
    );
}

#[test]
fn cpp_inputs() {
    run_all("cpp", cpp);
}

#[test]
fn parse_inputs() {
    run_all("parse", parse);
}

#[test]
fn render_inputs() {
    run_all("render", render);
}

#[test]
fn raster_inputs() {
    run_all("raster", raster);
}

#[test]
fn rs3_inputs() {
    run_all("rs3", rs3);
}

#[test]
fn nff_inputs() {
    run_all("nff", nff);
}

#[test]
fn obj_inputs() {
    assert!(!inputs("obj").is_empty());
    run_all("obj", obj);
}

#[test]
fn tile_inputs() {
    assert!(!inputs("tile").is_empty());
    run_all("tile", tile);
}
