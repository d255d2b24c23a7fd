//! `rsconvert` and `rayshade --input rs3` end to end, on the project's own
//! Rayshade 3.0 scenes (tests/scenes/rs3/, which together use every 3.0
//! construct): each converts, loads and renders; rotations, matrices and
//! sampling come out as 3.0 meant them; bad input fails cleanly.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn rsconvert() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rsconvert"))
}

fn rayshade() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rayshade"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-rs3-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/rs3")
}

/// The 3.0 scenes of a folder, sorted.
fn scenes_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "ray"))
        .collect();
    v.sort();
    v
}

/// Converts `scene` into `dir` (next to copies of its folder's data
/// files), checks that it parses and renders, and returns the 4.0 text.
fn convert_and_render(scene: &Path, dir: &Path) -> Result<String, String> {
    let name = scene.file_name().unwrap();
    let new = dir.join(name);
    let o = rsconvert().arg(scene).arg("-o").arg(&new).output().unwrap();
    if !o.status.success() {
        return Err(format!("rsconvert failed: {}", stderr(&o)));
    }
    let out = dir.join(Path::new(name).with_extension("png"));
    let o = rayshade()
        .current_dir(dir)
        .args(["-q", "-R", "24", "18", "-O"])
        .arg(&out)
        .arg(&new)
        .output()
        .unwrap();
    if !o.status.success() || !out.exists() {
        return Err(format!("rayshade failed on the 4.0 text: {}", stderr(&o)));
    }
    Ok(std::fs::read_to_string(&new).unwrap())
}

fn copy_data_files(from: &Path, to: &Path) {
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_file() && p.extension().is_none_or(|x| x != "ray") {
            std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
        }
    }
}

#[test]
fn every_project_scene_converts_parses_and_renders() {
    let dir = scratch("scenes");
    copy_data_files(&scenes_dir(), &dir);
    let scenes = scenes_in(&scenes_dir());
    assert!(scenes.len() >= 6, "{scenes:?}");
    let mut all = String::new();
    for s in &scenes {
        match convert_and_render(s, &dir) {
            Ok(text) => all += &text,
            Err(e) => panic!("{}: {e}", s.display()),
        }
    }
    // The scenes use every 3.0 construct: each 4.0 form is in the output.
    for form in [
        "sample 2",
        "contrast 0 0 0",
        "extended .5",
        "reflect",
        "translu",
        "shadowtransp",
        "disc",
        "list triangle",
        "scale 0.5 0.5 0.5 translate",
        "heightfield",
        "name ball grid 4 4 4",
        "name pair list",
        "atmosphere mist",
        "texture checker",
        "texture blotch",
        "texture bump",
        "texture marble ramp.map",
        "texture fbm",
        "texture fbmbump",
        "texture wood",
        "texture gloss",
        "rotate 0 0 1 -90",
        "#ifdef NEVER",
        "fov 40 35",
        "screen 32 24",
        "aperture",
        "focaldist",
    ] {
        assert!(all.contains(form), "no `{form}` in the converted scenes");
    }
}

#[test]
fn rayshade_reads_3_0_scenes_with_input_rs3() {
    let dir = scratch("input");
    copy_data_files(&scenes_dir(), &dir);
    for s in scenes_in(&scenes_dir()) {
        let out = dir.join("x.png");
        let o = rayshade()
            .current_dir(&dir)
            .args(["--input", "rs3", "-R", "16", "12", "-O"])
            .arg(&out)
            .arg(&s)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}: {}", s.display(), stderr(&o));
        assert!(out.exists());
        std::fs::remove_file(&out).unwrap();
    }
    // Warnings of the conversion point into the 3.0 file.
    let o = rayshade()
        .current_dir(&dir)
        .args(["--input", "rs3", "-R", "8", "6", "-O"])
        .arg(dir.join("y.png"))
        .arg(scenes_dir().join("objects.ray"))
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(
        err.contains("objects.ray:43:1: warning: a `grid` outside a definition"),
        "{err}"
    );
}

/// The pixels of a PPM file, as (width, height, RGB bytes).
fn ppm(path: &Path) -> (usize, usize, Vec<u8>) {
    let data = std::fs::read(path).unwrap();
    let text = String::from_utf8_lossy(&data[..20.min(data.len())]).into_owned();
    let mut fields = text.split_whitespace();
    assert_eq!(fields.next(), Some("P6"));
    let w: usize = fields.next().unwrap().parse().unwrap();
    let h: usize = fields.next().unwrap().parse().unwrap();
    (w, h, data[data.len() - w * h * 3..].to_vec())
}

/// Renders a 3.0 scene through `--input rs3` as a 16x16 PPM: the camera
/// looks down the z axis with +y up in the picture.
fn render_3_0(tag: &str, body: &str) -> (usize, usize, Vec<u8>) {
    let dir = scratch(tag);
    let scene = dir.join("s.ray");
    std::fs::write(
        &scene,
        format!(
            "eyep 0 0 10\nlookp 0 0 0\nup 0 1 0\nfov 30\nscreen 16 16\nlight 1 directional 0 0 1\n\
             surface white .2 .2 .2 .8 .8 .8 0 0 0 0 0 0 1\n{body}"
        ),
    )
    .unwrap();
    let out = dir.join("s.ppm");
    let o = rayshade()
        .args(["--input", "rs3", "-q", "-O"])
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    ppm(&out)
}

/// Brightness summed over the pixels where `keep(x, y)`.
fn light_in(img: &(usize, usize, Vec<u8>), keep: impl Fn(usize, usize) -> bool) -> u64 {
    let (w, h, px) = img;
    let mut sum = 0;
    for y in 0..*h {
        for x in 0..*w {
            if keep(x, y) {
                let i = (y * w + x) * 3;
                sum += u64::from(px[i]) + u64::from(px[i + 1]) + u64::from(px[i + 2]);
            }
        }
    }
    sum
}

#[test]
fn rotations_keep_the_3_0_sense() {
    // 3.0 turned +x about +z by 90 degrees to -y: the ball is at the
    // bottom of the picture (image rows go down).
    let img = render_3_0("rotate", "sphere white .8 1.5 0 0 rotate 0 0 1 90\n");
    let half = img.1 / 2;
    let bottom = light_in(&img, |_, y| y >= half);
    let top = light_in(&img, |_, y| y < half);
    assert!(bottom > 10 * top.max(1), "bottom {bottom}, top {top}");
}

#[test]
fn transform_matrices_keep_the_3_0_meaning() {
    // 3.0: (x, y, z) -> (x*x1 + y*y1 + z*z1, x*x2 + ..., ...): with rows
    // (0 0 0), (1 0 0), (0 0 1) the point (1.5, 0, 0) goes to (0, 1.5, 0),
    // the top of the picture; the 4.0 reading would send it to (0, 0, 0).
    let img = render_3_0(
        "matrix",
        "sphere white .8 1.5 0 0 transform 0 1 0 1 0 0 0 0 1\n",
    );
    let half = img.1 / 2;
    let top = light_in(&img, |_, y| y < half);
    let bottom = light_in(&img, |_, y| y >= half);
    assert!(top > 10 * bottom.max(1), "top {top}, bottom {bottom}");
}

#[test]
fn adaptive_sets_4_0_samples() {
    let dir = scratch("adaptive");
    let scene = dir.join("s.ray");
    std::fs::write(
        &scene,
        "adaptive 2\nsurface s 0 0 0 1 1 1 0 0 0 0 0 0 1\nsphere s 1 0 0 0\n",
    )
    .unwrap();
    let o = rayshade()
        .args(["--input", "rs3", "-R", "8", "8", "-V"])
        .arg(dir.join("report.txt"))
        .arg("-O")
        .arg(dir.join("s.png"))
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let report = std::fs::read_to_string(dir.join("report.txt")).unwrap();
    assert!(
        report.contains("Max sampling rate 16 samples/pixel"),
        "{report}"
    );
}

#[test]
fn standard_input_and_output_are_the_default() {
    let mut child = rsconvert()
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"surface s 0 0 0 1 1 1 0 0 0 0 0 0 1\nbox s 0 0 0 1 1 1\n")
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("box s -1 -1 -1 1 1 1\n"), "{text}");
}

#[test]
fn bad_input_fails_with_its_place_and_writes_nothing() {
    let dir = scratch("bad");
    let scene = dir.join("bad.ray");
    std::fs::write(
        &scene,
        "surface s 0 0 0 1 1 1 0 0 0 0 0 0 1\nsphere s 1 0 0 eyep\n",
    )
    .unwrap();
    let new = dir.join("new.ray");
    let o = rsconvert()
        .arg(&scene)
        .arg("-o")
        .arg(&new)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains(
            "bad.ray:2:16: error: expected a center after `sphere`, found the keyword `eyep`"
        ),
        "{err}"
    );
    assert!(
        err.contains("    2 | sphere s 1 0 0 eyep\n      |                ^^^^"),
        "{err}"
    );
    assert!(!new.exists(), "no partial output");
    assert!(
        std::fs::read_dir(&dir).unwrap().count() == 1,
        "no temporary file left"
    );
    // To standard output: nothing at all.
    let o = rsconvert().arg(&scene).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(o.stdout.is_empty());
    // The same error through rayshade.
    let o = rayshade()
        .args(["--input", "rs3", "-O"])
        .arg(dir.join("x.png"))
        .arg(&scene)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("bad.ray:2:16"), "{}", stderr(&o));
    // A missing file, binary garbage, a bad option.
    let o = rsconvert().arg(dir.join("none.ray")).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("cannot read"), "{}", stderr(&o));
    std::fs::write(&scene, [0u8, 159, 146, 150, 0xff, b'\n']).unwrap();
    let o = rsconvert().arg(&scene).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("bad.ray:1:"), "{}", stderr(&o));
    let o = rsconvert().arg("--bogus").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    // The output may not be the input.
    let o = rsconvert()
        .arg(&scene)
        .arg("-o")
        .arg(&scene)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// Converts, parses and renders every scene of the folder named by
/// `RAYSHADE_RS3_EXAMPLES` (the Rayshade 3.0 distribution's `Examples`,
/// say), with the files beside them; skipped when it is not set.
#[test]
fn the_3_0_examples_convert_and_render() {
    let Some(folder) = std::env::var_os("RAYSHADE_RS3_EXAMPLES") else {
        eprintln!("the_3_0_examples_convert_and_render: RAYSHADE_RS3_EXAMPLES is not set; skipped");
        return;
    };
    let folder = PathBuf::from(folder);
    let dir = scratch("examples");
    copy_data_files(&folder, &dir);
    let scenes = scenes_in(&folder);
    assert!(!scenes.is_empty(), "no .ray file in {}", folder.display());
    let mut failed = Vec::new();
    for s in &scenes {
        match convert_and_render(s, &dir) {
            Ok(_) => eprintln!("{}: converted, parsed and rendered", s.display()),
            Err(e) => failed.push(format!("{}: {e}", s.display())),
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}
