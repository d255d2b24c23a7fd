//! A property test of the front end: random and mutated scene text never
//! makes the preprocessor or the parser panic; it either parses or fails
//! with a diagnostic. Seeds are fixed so failures reproduce; the fuzz
//! targets in fuzz/ explore further.

use std::path::Path;

use rayshade::random::Drand48;
use rayshade::{LoadOptions, Preprocessor, load_scene};

#[path = "../src/corpus.rs"]
mod corpus;

/// The scenes to mutate: the project's own, and the shared corpus's when
/// it is there.
fn corpus() -> Vec<(String, Vec<u8>)> {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut folders = vec![here.join("examples"), here.join("tests/scenes/features")];
    if let Some(scenes) = corpus::find("mutated_scenes_never_panic_the_front_end", "scenes") {
        folders.extend(
            std::fs::read_dir(scenes)
                .unwrap()
                .flatten()
                .map(|e| e.path()),
        );
    }
    let mut out = Vec::new();
    for folder in folders {
        for f in std::fs::read_dir(folder).unwrap().flatten() {
            let p = f.path();
            if p.extension().is_some_and(|e| e == "ray") {
                out.push((
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

/// One random edit: flip, delete, duplicate or insert bytes, or splice in
/// a piece of another scene.
fn mutate(src: &[u8], other: &[u8], rng: &mut Drand48) -> Vec<u8> {
    let mut v = src.to_vec();
    let pick = |rng: &mut Drand48, n: usize| (rng.next_f64() * n.max(1) as f64) as usize % n.max(1);
    const NASTY: &[&[u8]] = &[
        b"(",
        b")",
        b"-",
        b"/*",
        b"*/",
        b"#define X X X\n",
        b"#if\n",
        b"end",
        b"list",
        b"1e309",
        b"^",
        b"\0",
        b"\xff",
        b"\n#include \"\"\n",
        b"(((",
        b"object",
        b"name",
        b"texture",
        b"define",
        b"transform",
    ];
    for _ in 0..1 + pick(rng, 4) {
        let at = pick(rng, v.len() + 1).min(v.len());
        match pick(rng, 6) {
            0 if !v.is_empty() => {
                let i = at.min(v.len() - 1);
                v[i] ^= 1 << pick(rng, 8);
            }
            1 => {
                let n = pick(rng, 16).min(v.len() - at);
                v.drain(at..at + n);
            }
            2 => {
                let n = pick(rng, 32).min(v.len() - at);
                let piece = v[at..at + n].to_vec();
                v.splice(at..at, piece);
            }
            3 => {
                let s = NASTY[pick(rng, NASTY.len())];
                v.splice(at..at, s.iter().copied());
            }
            _ => {
                let start = pick(rng, other.len());
                let n = pick(rng, 64).min(other.len() - start);
                v.splice(at..at, other[start..start + n].iter().copied());
            }
        }
    }
    v
}

#[test]
fn mutated_scenes_never_panic_the_front_end() {
    let scenes = corpus();
    assert!(scenes.len() > 10);
    let mut rng = Drand48::new(2024);
    let builtin = LoadOptions::default();
    let raw = LoadOptions {
        preprocessor: Preprocessor::Off,
        ..Default::default()
    };
    let mut parsed = 0;
    let mut rejected = 0;
    // Data files named by scenes are looked up relative to the current
    // folder; from the crate root they are missing, which exercises the
    // error paths of the data readers as well.
    for round in 0..100 {
        for (i, (name, text)) in scenes.iter().enumerate() {
            let other = &scenes[(i + round + 1) % scenes.len()].1;
            let m = mutate(text, other, &mut rng);
            let (s, _) = rayshade::lang::cpp::decode_lossy(name, &m);
            for opts in [&builtin, &raw] {
                match load_scene(name, &s, opts) {
                    Ok(_) => parsed += 1,
                    Err(d) => {
                        // Every failure is a real message.
                        assert!(!d.message.is_empty());
                        rejected += 1;
                    }
                }
            }
        }
    }
    // The mutations are mild enough that some scenes still parse and
    // strong enough that most do not; both paths are exercised.
    assert!(
        parsed > 0 && rejected > 0,
        "parsed {parsed}, rejected {rejected}"
    );
}

#[test]
fn random_bytes_never_panic_the_front_end() {
    let mut rng = Drand48::new(99);
    for len in [0usize, 1, 2, 7, 64, 500, 4000] {
        for _ in 0..20 {
            let bytes: Vec<u8> = (0..len).map(|_| (rng.next_f64() * 256.0) as u8).collect();
            let (s, _) = rayshade::lang::cpp::decode_lossy("r.ray", &bytes);
            let _ = load_scene("r.ray", &s, &LoadOptions::default());
            // Token soup: valid words in random order.
            let words = [
                "sphere",
                "1",
                "(",
                ")",
                "-",
                "list",
                "end",
                "box",
                "2",
                "name",
                "x",
                "object",
                "texture",
                "marble",
                "define",
                "translate",
                "+",
                "*",
                "^",
                "surface",
                "applysurf",
                "light",
                "point",
                "difference",
            ];
            let soup: Vec<&str> = (0..len / 4)
                .map(|_| words[(rng.next_f64() * words.len() as f64) as usize])
                .collect();
            let _ = load_scene("soup.ray", &soup.join(" "), &LoadOptions::default());
        }
    }
}
