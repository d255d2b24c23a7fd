//! The project's own feature scenes (`tests/scenes/features`): together
//! they use every keyword of the language, and each renders to the picture
//! recorded beside it (`expected/`), so that a change to any feature's
//! pixels shows up on a fresh clone, without the shared conformance corpus.
//!
//! The recorded pictures are this project's renders, so this is a
//! regression check; agreement with the C program is the conformance
//! runner's job. Each scene sets its own small `screen`. After a change that is meant to alter pictures, record
//! them again with `RAYSHADE_BLESS=1 cargo test --release --test features`
//! and look at the new ones before committing them.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use rayshade::lang::keywords::Keyword;

fn features_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/features")
}

fn scenes() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(features_dir())
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "ray"))
        .collect();
    v.sort();
    v
}

/// The text with `/* */` comments removed, so that a keyword named only in
/// a comment does not count as used.
fn without_comments(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(start) = rest.find("/*") {
        out.push_str(&rest[..start]);
        rest = rest[start..]
            .find("*/")
            .map_or("", |end| &rest[start + end + 2..]);
    }
    out.push_str(rest);
    out
}

#[test]
fn the_feature_scenes_use_every_keyword() {
    let mut used = BTreeSet::new();
    for path in scenes() {
        let text = without_comments(&std::fs::read_to_string(&path).unwrap());
        for word in text.split(|c: char| !c.is_ascii_alphanumeric()) {
            if let Some(k) = Keyword::from_text(word) {
                used.insert(k.text());
            }
        }
    }
    let missing: Vec<&str> = Keyword::ALL
        .iter()
        .map(|k| k.text())
        .filter(|t| !used.contains(t))
        .collect();
    assert!(
        missing.is_empty(),
        "keywords no feature scene uses: {missing:?}"
    );
}

/// Renders `scene` into `dir` and returns the pictures written (one per
/// frame), sorted by name.
fn render(scene: &Path, dir: &Path) -> Vec<PathBuf> {
    let stem = scene.file_stem().unwrap().to_string_lossy().into_owned();
    let out = dir.join(format!("{stem}.png"));
    let o = Command::new(env!("CARGO_BIN_EXE_rayshade"))
        .current_dir(features_dir())
        .arg("-O")
        .arg(&out)
        .arg(scene)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stem}: {stderr}");
    assert!(!stderr.contains("warning"), "{stem} warns: {stderr}");
    let mut frames: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(&format!("{stem}.")))
        })
        .collect();
    frames.sort();
    frames
}

fn pixels(path: &Path) -> image::RgbaImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8()
}

#[test]
fn the_feature_scenes_render_as_recorded() {
    let expected = features_dir().join("expected");
    let bless = std::env::var_os("RAYSHADE_BLESS").is_some();
    let scratch = std::env::temp_dir().join(format!("rayshade-features-{}", std::process::id()));
    let mut differ = Vec::new();
    let mut compared = 0;
    for scene in scenes() {
        let stem = scene.file_stem().unwrap().to_string_lossy().into_owned();
        let dir = scratch.join(&stem);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for got in render(&scene, &dir) {
            let name = got.file_name().unwrap();
            let want = expected.join(name);
            let img = pixels(&got);
            // A picture of one colour would mean the scene shows nothing.
            let first = img.get_pixel(0, 0);
            assert!(
                img.pixels().any(|p| p != first),
                "{}: the picture is one colour",
                got.display()
            );
            if bless {
                std::fs::create_dir_all(&expected).unwrap();
                std::fs::copy(&got, &want).unwrap();
            } else if !want.exists() {
                differ.push(format!("{}: no recorded picture", want.display()));
            } else if pixels(&want) != img {
                differ.push(format!(
                    "{}: differs from {}",
                    got.display(),
                    want.display()
                ));
            }
            compared += 1;
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    assert!(compared >= scenes().len(), "only {compared} pictures");
    assert!(differ.is_empty(), "{}", differ.join("\n"));
}
