//! Pictures on standard output, as people send them there: `-O -`, a
//! redirection to a named file (whose name gives the format, as VMD's
//! `rayshade < %s > %s.rle` expects), a pipe, and animations.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rayshade"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-stdout-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const BALL: &str = "screen 24 16\nlight 1 point 0 -5 5\nsphere 1 0 0 0\n";

/// Runs with the scene on standard input and standard output sent to
/// `stdout` (a file, or a pipe when `None`).
fn run_redirected(scene: &Path, args: &[&str], stdout: Option<&Path>) -> Output {
    let out = match stdout {
        Some(p) => Stdio::from(File::create(p).unwrap()),
        None => Stdio::piped(),
    };
    bin()
        .arg("-q")
        .args(args)
        .stdin(File::open(scene).unwrap())
        .stdout(out)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_redirected_standard_output_takes_its_files_format() {
    let dir = scratch("redirect");
    let scene = dir.join("s.ray");
    std::fs::write(&scene, BALL).unwrap();
    for (name, magic) in [
        ("s.rle", &[0x52, 0xcc][..]),
        ("s.ppm", b"P6"),
        ("s.mtv", b"24 16\n"),
        ("s.png", b"\x89PNG"),
        // A name that says nothing gets the default.
        ("s.out", b"\x89PNG"),
    ] {
        let path = dir.join(name);
        let o = run_redirected(&scene, &[], Some(&path));
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.starts_with(magic), "{name}: {:?}", &bytes[..8]);
    }
    // A pipe gets PNG.
    let o = run_redirected(&scene, &[], None);
    assert!(o.status.success());
    assert!(o.stdout.starts_with(b"\x89PNG"));
    // --format still wins.
    let path = dir.join("forced.rle");
    let o = run_redirected(&scene, &["--format", "ppm"], Some(&path));
    assert!(o.status.success());
    assert!(std::fs::read(&path).unwrap().starts_with(b"P6"));
}

#[test]
fn dash_is_standard_output_even_over_the_scenes_outfile() {
    let dir = scratch("dash");
    let scene = dir.join("s.ray");
    std::fs::write(&scene, format!("outfile named.png\n{BALL}")).unwrap();
    let o = bin()
        .current_dir(&dir)
        .args(["-O", "-", "s.ray"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout.starts_with(b"\x89PNG"));
    assert!(!dir.join("named.png").exists());
    assert!(
        stderr(&o).contains("wrote standard output as PNG"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_vmd_scene_renders_with_vmds_own_command() {
    // tests/scenes/vmd.ray is written the way VMD's exporter writes:
    // numbers run into the next keyword (`transp 0.00specpow 50.00`),
    // cylinders capped by discs, phong triangles, fov 45, maxdepth 10.
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes");
    let dir = scratch("vmd");
    let rle = dir.join("vmdscene.ray.rle");
    // rayshade < vmdscene.ray > vmdscene.ray.rle
    let o = run_redirected(&scenes.join("vmd.ray"), &[], Some(&rle));
    assert!(o.status.success(), "{}", stderr(&o));
    let png = dir.join("vmd.png");
    let o = bin()
        .args(["-q", "-O"])
        .arg(&png)
        .arg(scenes.join("vmd.ray"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let from_rle = rayshade::image::read::read_raster(&rle).expect("an RLE picture");
    let from_png = image::open(&png).unwrap().to_rgb8();
    assert_eq!(
        (from_rle.width, from_rle.height),
        (from_png.width() as usize, from_png.height() as usize)
    );
    // The same picture in both files (the reader counts rows from the
    // bottom, PNG's from the top).
    let mut lit = 0;
    let h = from_rle.height;
    for (x, y, p) in from_png.enumerate_pixels() {
        for c in 0..3 {
            let v = (from_rle.get(x as usize, h - 1 - y as usize, c) * 255.0).round() as u8;
            assert_eq!(v, p[c], "pixel {x},{y} channel {c}");
        }
        lit += usize::from(p.0 != [0, 0, 0]);
    }
    assert!(lit > 100, "the molecule is drawn ({lit} lit pixels)");
}

#[test]
fn several_frames_go_to_standard_output_only_as_rle() {
    let dir = scratch("frames");
    let scene = dir.join("s.ray");
    std::fs::write(&scene, format!("frames 3\n{BALL}")).unwrap();
    // A pipe would get PNG, which holds one picture: refused, naming -O.
    let o = run_redirected(&scene, &[], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty());
    assert!(stderr(&o).contains("-O NAME"), "{}", stderr(&o));
    // RLE holds them all, one after another.
    let rle = dir.join("anim.rle");
    let o = run_redirected(&scene, &[], Some(&rle));
    assert!(o.status.success(), "{}", stderr(&o));
    // The same scene with one frame, given the same command line (which
    // each frame's header records).
    let single = dir.join("single.ray");
    std::fs::write(&single, format!("frames 1\n{BALL}")).unwrap();
    let one = dir.join("one.rle");
    let o = run_redirected(&single, &[], Some(&one));
    assert!(o.status.success(), "{}", stderr(&o));
    let (all, first) = (std::fs::read(&rle).unwrap(), std::fs::read(&one).unwrap());
    assert_eq!(all.len(), 3 * first.len(), "three frames of the same size");
    assert!(all.starts_with(&first));
}
