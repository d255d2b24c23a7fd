//! NFF input end to end: `nff2shade` on the project's NFF scenes
//! (tests/scenes/nff), `rayshade` reading them directly, the two giving the
//! same picture, bad input failing cleanly in both, and (where the awk
//! script is at hand) the same pictures as rayshade's `nff2shade.awk`.

#[allow(dead_code)]
#[path = "../src/bin/conformance/metric.rs"]
mod metric;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn nff2shade() -> Command {
    Command::new(env!("CARGO_BIN_EXE_nff2shade"))
}

fn rayshade() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rayshade"))
}

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/nff")
}

/// The project's NFF scenes (not the bad ones).
fn scene_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(scenes())
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "nff"))
        .collect();
    v.sort();
    assert!(v.len() >= 2, "{v:?}");
    v
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-nff-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn run_ok(cmd: &mut Command) -> Output {
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{cmd:?}: {}", stderr(&o));
    o
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn nff2shade_writes_each_entity_as_the_awk_script_does() {
    let o = run_ok(nff2shade().arg(scenes().join("shapes.nff")));
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[..4],
        [
            "maxdepth 4",
            "sample 1 nojitter",
            "cutoff 0",
            "report verbose"
        ]
    );
    for expected in [
        "background 0.2 0.3 0.5",
        "cone 0.8 -2.2 0.5 0 0.1 -2.2 0.5 1.6",
        "cylinder 0.5 0 2 0 0 2 1.2",
        "sphere 0.4 1.2 -2 0.4",
        "\ttransp 0.8 index 1.5",
        "\t0 -0.5 0.9  0 0 1",
        "/* the floor */",
        "light 0.7071067811865476 point -4 -6 8",
        "eyep 0 -8 3.5",
        "fov 40",
        "screen 96 72",
    ] {
        assert!(lines.contains(&expected), "no {expected:?} in\n{text}");
    }
    assert_eq!(lines.iter().filter(|l| **l == "triangle").count(), 5);
    assert_eq!(lines.iter().filter(|l| **l == "poly").count(), 1);
    assert!(
        !text.contains("grid"),
        "no grid: every list has a hierarchy"
    );
    // Lights and the view come after every object, as in the script.
    let last_object = lines.iter().rposition(|l| l.starts_with('\t')).unwrap();
    let first_light = lines.iter().position(|l| l.starts_with("light")).unwrap();
    assert!(first_light > last_object);
}

#[test]
fn coloured_lights_one_line_cones_and_patches_of_four() {
    let o = run_ok(nff2shade().arg(scenes().join("coloured.nff")));
    let text = String::from_utf8(o.stdout).unwrap();
    let i = 3f64.sqrt() / 3.0;
    for expected in [
        format!("light {i:?} {:?} {:?} point -3 -4 6", 0.35 * i, 0.35 * i),
        format!("light {i:?} point 0 5 6"),
        "cylinder 0.6 0 1 0 0 1 1.5".to_string(),
        "cone 0.6 1.8 0 0 0 1.8 0 1.4".to_string(),
        "sphere 0.6 -1.8 0 0.6".to_string(),
    ] {
        assert!(
            text.lines().any(|l| l == expected),
            "no {expected:?} in\n{text}"
        );
    }
    // Two convex patches of four: two smooth triangles each.
    assert_eq!(text.lines().filter(|l| *l == "triangle").count(), 4);
}

#[test]
fn standard_input_and_an_output_file_give_the_same_text() {
    let file = scenes().join("shapes.nff");
    let by_name = run_ok(nff2shade().arg(&file)).stdout;
    for dash in [false, true] {
        let mut cmd = nff2shade();
        if dash {
            cmd.arg("-");
        }
        let o = cmd
            .stdin(std::fs::File::open(&file).unwrap())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(o.stdout, by_name, "from standard input (dash: {dash})");
    }
    let dir = scratch("out");
    let out = dir.join("s.ray");
    let o = run_ok(nff2shade().arg(&file).arg("-o").arg(&out));
    assert!(o.stdout.is_empty());
    assert_eq!(std::fs::read(&out).unwrap(), by_name);
    assert_eq!(entries(&dir), ["s.ray"], "no temporary file is left");
    // The NFF file is not replaced by its conversion.
    let copy = dir.join("copy.nff");
    std::fs::copy(&file, &copy).unwrap();
    let o = nff2shade()
        .arg(&copy)
        .arg("-o")
        .arg(&copy)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read(&copy).unwrap(), std::fs::read(&file).unwrap());
    std::fs::remove_dir_all(&dir).ok();
}

/// `rayshade x.nff` renders the very picture that `nff2shade x.nff >
/// x.ray; rayshade x.ray` does, byte for byte.
#[test]
fn rayshade_reads_nff_directly_with_the_same_picture() {
    let dir = scratch("direct");
    for nff in scene_files() {
        let stem = nff.file_stem().unwrap().to_string_lossy().into_owned();
        let ray = dir.join(format!("{stem}.ray"));
        run_ok(nff2shade().arg(&nff).arg("-o").arg(&ray));
        let converted = dir.join(format!("{stem}.converted.png"));
        let direct = dir.join(format!("{stem}.direct.png"));
        run_ok(rayshade().arg("-O").arg(&converted).arg(&ray));
        run_ok(rayshade().arg("-O").arg(&direct).arg(&nff));
        let a = std::fs::read(&converted).unwrap();
        assert_eq!(a, std::fs::read(&direct).unwrap(), "{stem}");
        let img = image::load_from_memory(&a).unwrap();
        assert_eq!(
            (img.width(), img.height()),
            (96, 72),
            "{stem}: the NFF's resolution"
        );
        // Something is lit: not every pixel is the background.
        let rgb = img.to_rgb8();
        let first = *rgb.get_pixel(0, 0);
        assert!(rgb.pixels().any(|p| *p != first), "{stem}: a blank picture");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_input_option_names_the_language() {
    let dir = scratch("input");
    let nff = std::fs::read(scenes().join("shapes.nff")).unwrap();
    let named = dir.join("scene.txt");
    std::fs::write(&named, &nff).unwrap();
    let direct = dir.join("direct.png");
    run_ok(
        rayshade()
            .arg("-O")
            .arg(&direct)
            .arg(scenes().join("shapes.nff")),
    );
    let want = std::fs::read(&direct).unwrap();
    // Another name, or standard input, with --input nff.
    let a = dir.join("a.png");
    run_ok(
        rayshade()
            .args(["--input", "nff", "-O"])
            .arg(&a)
            .arg(&named),
    );
    assert_eq!(std::fs::read(&a).unwrap(), want);
    let b = dir.join("b.png");
    let o = rayshade()
        .args(["--input", "nff", "-O"])
        .arg(&b)
        .stdin(std::fs::File::open(&named).unwrap())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&b).unwrap(), want);
    // --input ray reads a .nff file as rayshade's language: an error.
    let c = dir.join("c.png");
    let o = rayshade()
        .args(["--input", "ray", "-O"])
        .arg(&c)
        .arg(scenes().join("shapes.nff"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(!c.exists());
    let o = rayshade()
        .args(["--input", "obj", "x.obj"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown scene language `obj` (ray, nff, rs3)"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A bad NFF file fails in both commands with the place, the line and a
/// caret, status 1, and no output file.
fn check_bad(file: &str, location: &str, message: &str, line: &str) {
    let path = scenes().join("bad").join(file);
    let dir = scratch(&format!("bad-{file}"));
    let ray = dir.join("out.ray");
    let png = dir.join("out.png");
    let runs = [
        (
            "nff2shade",
            nff2shade().arg(&path).arg("-o").arg(&ray).output(),
        ),
        ("nff2shade to stdout", nff2shade().arg(&path).output()),
        (
            "rayshade",
            rayshade().arg("-O").arg(&png).arg(&path).output(),
        ),
    ];
    for (what, o) in runs {
        let o = o.unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{what} {file}: {err}");
        assert!(
            o.stdout.is_empty(),
            "{what} {file}: wrote to standard output"
        );
        let head = format!("{}:{location}: error: {message}", path.display());
        assert!(
            err.contains(&head),
            "{what} {file}: want {head:?} in\n{err}"
        );
        let shown = format!(" | {line}\n");
        let at = err
            .find(&shown)
            .unwrap_or_else(|| panic!("{what} {file}: the line in\n{err}"));
        let caret = err[at + shown.len()..].lines().next().unwrap_or("");
        assert!(
            caret.trim_start().starts_with('|') && caret.ends_with('^'),
            "{what}: caret in\n{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(entries(&dir).is_empty(), "{file}: left {:?}", entries(&dir));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_unknown_entity_is_refused_where_it_stands() {
    check_bad(
        "unknown_entity.nff",
        "7:1",
        "unknown NFF entity `sphere`",
        "sphere 1 0 0 0",
    );
}

#[test]
fn a_truncated_vertex_list_points_at_its_polygon() {
    check_bad(
        "truncated_polygon.nff",
        "3:1",
        "the file ends inside `p`: expected a number (the x of vertex 4)",
        "p 4",
    );
}

#[test]
fn a_bad_number_is_shown_with_what_was_expected() {
    check_bad(
        "bad_number.nff",
        "3:7",
        "expected a number (the centre's z) after `s`, found `1..5`",
        "s 0 0 1..5 1",
    );
}

#[test]
fn a_missing_file_is_an_error_of_its_own() {
    let dir = scratch("missing");
    let missing = dir.join("missing.nff");
    let o = nff2shade()
        .arg(&missing)
        .arg("-o")
        .arg(dir.join("x.ray"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.starts_with(&format!("nff2shade: cannot read {}: ", missing.display())),
        "{err}"
    );
    let o = rayshade()
        .arg("-O")
        .arg(dir.join("x.png"))
        .arg(&missing)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(entries(&dir).is_empty());
    // A command-line mistake is status 2.
    let o = nff2shade().arg("--bogus").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}

/// Scenes whose conversion differs from nff2shade.awk's on purpose, and why.
const NOT_AS_AWK: &[(&str, &str)] = &[(
    "coloured.nff",
    "the script drops light colours, misreads one-line cones and patches of four, and \
     drops negative radii",
)];

/// With RAYSHADE_NFF2SHADE_AWK naming rayshade's etc/nff2shade.awk (and
/// `awk` on the path): each scene converted by the script and by
/// nff2shade renders to the same picture, by the conformance metric.
#[test]
fn the_pictures_are_those_of_the_awk_script() {
    use std::io::Write;
    let Some(script) = std::env::var_os("RAYSHADE_NFF2SHADE_AWK") else {
        let _ = writeln!(
            std::io::stderr(),
            "the_pictures_are_those_of_the_awk_script: RAYSHADE_NFF2SHADE_AWK is not set; skipped"
        );
        return;
    };
    if Command::new("awk")
        .arg("BEGIN{}")
        .stdin(Stdio::null())
        .status()
        .is_err()
    {
        let _ = writeln!(
            std::io::stderr(),
            "the_pictures_are_those_of_the_awk_script: no awk on the path; skipped"
        );
        return;
    }
    let dir = scratch("awk");
    let mut compared = 0;
    for nff in scene_files() {
        let name = nff.file_name().unwrap().to_string_lossy().into_owned();
        if let Some((_, why)) = NOT_AS_AWK.iter().find(|(n, _)| *n == name) {
            let _ = writeln!(
                std::io::stderr(),
                "{name}: not compared with the awk script: {why}"
            );
            continue;
        }
        let stem = nff.file_stem().unwrap().to_string_lossy().into_owned();
        let awk_ray = dir.join(format!("{stem}.awk.ray"));
        let o = run_ok(
            Command::new("awk")
                .arg("-f")
                .arg(&script)
                .stdin(std::fs::File::open(&nff).unwrap()),
        );
        std::fs::write(&awk_ray, o.stdout).unwrap();
        let awk_png = dir.join(format!("{stem}.awk.png"));
        let ours_png = dir.join(format!("{stem}.ours.png"));
        run_ok(rayshade().arg("-O").arg(&awk_png).arg(&awk_ray));
        run_ok(rayshade().arg("-O").arg(&ours_png).arg(&nff));
        let a = metric::load_rgb(&awk_png).unwrap();
        let b = metric::load_rgb(&ours_png).unwrap();
        assert_eq!((a.width, a.height), (b.width, b.height), "{name}");
        let psnr = metric::psnr(&a, &b);
        let bad = metric::bad_block_share(&a, &b);
        let _ = writeln!(
            std::io::stderr(),
            "{name}: awk script vs nff2shade: PSNR {psnr:.2} dB, {:.2}% bad blocks",
            100.0 * bad
        );
        // The script prints six decimals where nff2shade writes the exact
        // value; nothing else may differ.
        assert!(bad == 0.0 && psnr >= 60.0, "{name}: {psnr} dB, {bad} bad");
        compared += 1;
    }
    assert!(compared > 0, "no scene compared");
    std::fs::remove_dir_all(&dir).ok();
}

/// README's NFF example, `rayshade -O ring.png examples/ring.nff`: all its
/// primitives arrive (a floor polygon, nine spheres, a cone and a
/// cylinder), and it renders.
#[test]
fn the_example_scene_renders() {
    let dir = scratch("example");
    let nff = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/ring.nff");
    let text = std::fs::read_to_string(&nff).unwrap();
    let parsed = rayshade::load_scene(
        &nff.to_string_lossy(),
        &text,
        &rayshade::LoadOptions {
            format: Some(rayshade::load::InputFormat::Nff),
            ..Default::default()
        },
    )
    .unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(parsed.scene.world.prim_count(), 12);
    let png = dir.join("ring.png");
    run_ok(
        rayshade()
            .args(["-R", "48", "36", "-O"])
            .arg(&png)
            .arg(&nff),
    );
    let img = image::open(&png).unwrap().to_rgb8();
    // The sky above, the floor below, the red sphere in front.
    let sky = img.get_pixel(24, 1);
    assert!(sky[2] > sky[0] && sky[2] > 100, "sky {sky:?}");
    let front = img.get_pixel(24, 28);
    assert!(front[0] > 2 * front[1], "front sphere {front:?}");
    std::fs::remove_dir_all(&dir).ok();
}
