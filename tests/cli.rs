//! The `rayshade` command end to end: tiny renders, standard input and
//! output, and bad inputs that must fail cleanly.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rayshade"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn renders_a_sphere_to_png_with_defaults() {
    let dir = scratch("sphere");
    let scene = dir.join("s.ray");
    std::fs::write(&scene, "sphere 2 0 0 0\n").unwrap();
    let out = dir.join("s.png");
    let o = bin()
        .args(["-q", "-R", "32", "24", "-O"])
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&out).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (32, 24));
    // The default camera looks at the sphere: the centre is lit grey, the
    // corner is the black background.
    let c = img.get_pixel(16, 12);
    assert!(c[0] > 40 && c[0] == c[1] && c[1] == c[2], "centre {c:?}");
    assert_eq!(img.get_pixel(0, 0).0, [0, 0, 0]);
}

#[test]
fn reads_standard_input_and_writes_standard_output() {
    let mut child = bin()
        .args(["-q", "-R", "8", "8"])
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
        .write_all(b"sphere 2 0 0 0\n")
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(&o.stdout[..8], b"\x89PNG\r\n\x1a\n");
    let img = image::load_from_memory(&o.stdout).unwrap();
    assert_eq!((img.width(), img.height()), (8, 8));
}

/// Runs a scene from tests/bad and checks the failure is clean: non-zero
/// exit, the message, no panic, no output file.
fn check_bad(file: &str, expect: &[&str]) {
    let dir = scratch(&format!("bad-{file}"));
    let out = dir.join("out.png");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    let o = bin()
        .current_dir(&src)
        .arg("-O")
        .arg(&out)
        .arg(file)
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(!o.status.success(), "{file} should fail");
    assert!(!err.contains("panicked"), "{file} panicked: {err}");
    for e in expect {
        assert!(err.contains(e), "{file}: expected `{e}` in:\n{err}");
    }
    assert!(!out.exists(), "{file} left an output file");
    let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(leftovers.is_empty(), "{file} left files: {leftovers:?}");
}

#[test]
fn syntax_error_names_file_line_column_and_expectation() {
    check_bad(
        "syntax.ray",
        &[
            "syntax.ray:2:8: error: expected a number (the radius) after `sphere`, found the keyword `eyep`",
            "^^^^",
        ],
    );
}

#[test]
fn unknown_names_are_errors() {
    check_bad(
        "unknown_surface.ray",
        &["unknown_surface.ray:1:8", "undefined surface `nosuch`"],
    );
    check_bad(
        "unknown_object.ray",
        &["unknown_object.ray:1:8", "no object named `nosuch`"],
    );
}

#[test]
fn preprocessor_failures_point_at_the_right_file() {
    check_bad(
        "missing_include.ray",
        &["missing_include.ray:1", "missing.h"],
    );
    check_bad("include_error.ray", &["inc_bad.h:"]);
    check_bad("macro_bomb.ray", &["macro_bomb.ray:41", "too large"]);
}

#[test]
fn unterminated_and_unclosed_constructs() {
    check_bad(
        "unterminated_comment.ray",
        &["unterminated_comment.ray:2:1", "unterminated comment"],
    );
    check_bad(
        "unclosed_list.ray",
        &["unclosed_list.ray:1:1", "never closed"],
    );
}

#[test]
fn binary_garbage_and_bad_numbers() {
    check_bad("garbage.ray", &["garbage.ray:"]);
    check_bad("nan.ray", &["nan.ray:1:8", "not a finite number"]);
    check_bad("inf.ray", &["inf.ray:1:8", "not a finite number"]);
}

#[test]
fn rayshade_3_scene_is_named_as_such() {
    check_bad(
        "rayshade3.ray",
        &[
            "rayshade3.ray:5:13: error:",
            "= note: this looks like Rayshade 3.0 syntax; convert it to 4.0 with `rsconvert`, or render it with `--input rs3`",
        ],
    );
    let dir = scratch("no-3.0-note");
    std::fs::write(
        dir.join("typo.ray"),
        "surface red 1 0 0\nsphere red 1 0 0 0\n",
    )
    .unwrap();
    let o = bin()
        .current_dir(&dir)
        .args(["-O", "out.png", "typo.ray"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("typo.ray:1:13: error:"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("3.0"), "{}", stderr(&o));
}

/// A warning repeated over a scene is one line with the count and the
/// first place; `-q` silences it.
#[test]
fn repeated_warnings_are_summed_up_and_quiet_silences_them() {
    let dir = scratch("repeats");
    let mut scene = String::from("surface s1 diffuse 1 0 0\n");
    for i in 0..20 {
        // Vertex normals toward -z, vertices counter-clockwise about +z.
        scene.push_str(&format!(
            "surface s1 diffuse 1 0 0\ntriangle s1 {i} 0 0 0 0 -1  {} 0 0 0 0 -1  {i} 1 0 0 0 -1\n",
            i + 1
        ));
    }
    std::fs::write(dir.join("many.ray"), scene).unwrap();
    let run = |quiet: bool| {
        let mut c = bin();
        c.current_dir(&dir).args(["-R", "4", "4", "-O", "out.png"]);
        if quiet {
            c.arg("-q");
        }
        let o = c.arg("many.ray").output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    let err = run(false);
    let lines: Vec<&str> = err.lines().filter(|l| l.contains("warning")).collect();
    assert_eq!(
        lines,
        [
            "rayshade: warning: surface `s1` redefined 20 times; first at many.ray:2:1",
            "rayshade: warning: 20 triangles have inconsistent normals; first at many.ray:3:1",
        ],
        "{err}"
    );
    assert!(!run(true).contains("warning"));
}

#[test]
fn absurd_resolution_is_refused_before_allocating() {
    check_bad("absurd_screen.ray", &["1000000000 x 1000000000", "EB"]);
}

#[test]
fn missing_input_file() {
    let o = bin().arg("/nonexistent/scene.ray").output().unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("cannot read /nonexistent/scene.ray"));
}

#[test]
fn unknown_option_is_a_usage_error() {
    let o = bin().arg("-Z").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("-Z"));
}

#[test]
fn help_lists_every_rayshade_option() {
    let o = bin().arg("-h").output().unwrap();
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for opt in [
        "-A",
        "-a",
        "-C",
        "-c",
        "-D",
        "-E",
        "-e",
        "-F",
        "-f",
        "-G",
        "-g",
        "-h",
        "-j",
        "-l",
        "-m",
        "-N",
        "-n",
        "-O",
        "-o",
        "-P",
        "-p",
        "-q",
        "-R",
        "-r",
        "-S",
        "-s",
        "-T",
        "-u",
        "-V",
        "-v",
        "-W",
        "-X",
        "--threads",
        "--format",
        "--cpp",
        "--version",
    ] {
        let shown = [" ", ","]
            .iter()
            .any(|end| help.contains(&format!("{opt}{end}")));
        assert!(shown, "help lacks {opt}:\n{help}");
    }
    // Toggles may be repeated, but are not shown as if they took values,
    // and the scene argument has one name.
    assert!(!help.contains("..."), "{help}");
    assert!(help.contains("Usage: rayshade [OPTIONS] [SCENE]"), "{help}");
    assert!(help.contains("  [SCENE]"), "{help}");
}

#[test]
fn a_usage_error_gives_one_hint() {
    for args in [&["-Z"][..], &["--bogus"], &["-R", "10"], &["-G", "x"]] {
        let o = bin().args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = stderr(&o);
        assert_eq!(
            err.matches("-h").count() + err.matches("--help").count(),
            1,
            "{args:?}: {err}"
        );
        assert_eq!(err.lines().count(), 2, "{args:?}: {err}");
    }
}

#[test]
fn a_scene_with_nothing_to_render_fails() {
    let dir = scratch("empty");
    let out = dir.join("out.png");
    for (name, text) in [("empty.ray", ""), ("lights.ray", "light 1 point 0 0 5\n")] {
        let scene = dir.join(name);
        std::fs::write(&scene, text).unwrap();
        let o = bin().arg("-O").arg(&out).arg(&scene).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{name}");
        let err = stderr(&o);
        assert!(
            err.contains(name) && err.contains("nothing to be rendered"),
            "{err}"
        );
        assert!(!out.exists());
    }
    // Standard input closed at once (Ctrl-D) is an empty scene too.
    let o = bin()
        .arg("-O")
        .arg(&out)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nothing to be rendered"));
    assert!(!out.exists());
}

/// A scene that takes seconds: if an output check waited for the render,
/// the test would notice the time (the check itself takes milliseconds).
const SLOW: &str = "screen 2000 2000\nsample 4\nlight 1 point 0 -5 5\nsphere 1 0 0 0\n";

#[test]
fn an_output_that_cannot_be_written_fails_before_rendering() {
    let dir = scratch("unwritable");
    let scene = dir.join("s.ray");
    std::fs::write(&scene, SLOW).unwrap();
    // A folder in the way of the picture's name.
    std::fs::create_dir(dir.join("taken.png")).unwrap();
    for out in [dir.join("missing/x.png"), dir.join("taken.png")] {
        let start = std::time::Instant::now();
        let o = bin().arg("-O").arg(&out).arg(&scene).output().unwrap();
        assert_eq!(o.status.code(), Some(3), "{}", out.display());
        assert!(stderr(&o).contains("cannot write"), "{}", stderr(&o));
        // Rendering this scene takes several seconds; failing took less,
        // so it failed before rendering. (A bound, not a speed test.)
        assert!(start.elapsed().as_secs_f64() < 2.0, "{:?}", start.elapsed());
    }
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    names.sort();
    assert_eq!(names, ["s.ray", "taken.png"], "nothing left behind");
    assert_eq!(std::fs::read_dir(dir.join("taken.png")).unwrap().count(), 0);
}

#[test]
fn progress_and_the_closing_line_without_a_terminal() {
    let dir = scratch("progress");
    let scene = dir.join("s.ray");
    std::fs::write(
        &scene,
        "screen 40 30\nsample 3\nlight 1 point 0 -5 5\nsphere 1 0 0 0\n",
    )
    .unwrap();
    let out = dir.join("s.png");
    let o = bin()
        .args(["-F", "10", "-O"])
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let lines: Vec<&str> = err.lines().collect();
    // No bar on a pipe; rayshade's line reports every -F lines instead.
    assert!(!err.contains('\r') && !err.contains("eta"), "{err}");
    assert_eq!(
        lines
            .iter()
            .filter(|l| l.starts_with("Finished line"))
            .count(),
        3,
        "{err}"
    );
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("Refinement pass 1: supersampling")),
        "{err}"
    );
    let last = lines.last().unwrap();
    assert!(
        last.starts_with(&format!("rayshade: wrote {} (40x30) in ", out.display())),
        "{last}"
    );
    assert!(
        last.contains(" rays, ") && last.ends_with(" rays/s"),
        "{last}"
    );
    // -q: nothing at all.
    let o = bin()
        .args(["-q", "-O"])
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(stderr(&o), "");
}

#[test]
fn no_input_file_is_ever_written_over() {
    let dir = scratch("inputs");
    let scene = "#include \"lights.h\"\nsphere 1 0 0 0 texture marble stone.map\n";
    std::fs::write(dir.join("s.ray"), scene).unwrap();
    std::fs::write(dir.join("lights.h"), "light 1 point 0 -5 5\n").unwrap();
    let map: String = (0..256).map(|i| format!("{i} {i} {i}\n")).collect();
    std::fs::write(dir.join("stone.map"), &map).unwrap();
    for args in [
        &["-O", "s.ray", "--format", "png", "s.ray"][..],
        &["-O", "./lights.h", "--format", "png", "s.ray"],
        &["-O", "stone.map", "--format", "ppm", "s.ray"],
        &["-V", "s.ray", "-O", "out.png", "s.ray"],
    ] {
        let o = bin().current_dir(&dir).args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains("refusing to write"), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read_to_string(dir.join("s.ray")).unwrap(), scene);
    assert_eq!(std::fs::read_to_string(dir.join("stone.map")).unwrap(), map);
    assert!(!dir.join("out.png").exists());
}
