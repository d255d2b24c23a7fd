//! Each rayshade option has its effect (the ones not covered by the render,
//! resume and cli tests).

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rayshade"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-opt-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Renders `scene` in a fresh folder; returns (output bytes, process output).
fn run(tag: &str, scene: &str, args: &[&str]) -> (Option<Vec<u8>>, Output, PathBuf) {
    let dir = scratch(tag);
    std::fs::write(dir.join("s.ray"), scene).unwrap();
    let o = bin()
        .current_dir(&dir)
        .args(args)
        .args(["-O", "out.png", "s.ray"])
        .output()
        .unwrap();
    (std::fs::read(dir.join("out.png")).ok(), o, dir)
}

fn png(tag: &str, scene: &str, args: &[&str]) -> image::RgbaImage {
    let (bytes, o, _) = run(tag, scene, args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    image::load_from_memory(&bytes.unwrap()).unwrap().to_rgba8()
}

const SHADOW: &str = "screen 16 16\nsample 1 nojitter\neyep 0 -10 4\nlight 1 point 0 0 10\n\
                      plane 0 0 0 0 0 1\nsphere 1 0 0 2\n";

#[test]
fn no_shadows_and_preview_light_the_shadowed_floor() {
    let centre_floor = |img: &image::RgbaImage| img.get_pixel(8, 8)[0];
    let shadowed = png("n0", SHADOW, &["-q"]);
    let lit = png("n1", SHADOW, &["-q", "-n"]);
    assert!(centre_floor(&lit) > centre_floor(&shadowed) + 20);
    // -n toggles: twice is shadows again.
    assert_eq!(png("n2", SHADOW, &["-q", "-n", "-n"]), shadowed);
    // Preview: no shadows either (one jittered sample, so allow a little).
    let preview = centre_floor(&png("p", SHADOW, &["-q", "-p"])) as i32;
    assert!(
        (preview - centre_floor(&lit) as i32).abs() <= 6,
        "{preview}"
    );
}

#[test]
fn shadow_cache_toggle_does_not_change_the_picture() {
    assert_eq!(png("s0", SHADOW, &["-q"]), png("s1", SHADOW, &["-q", "-s"]));
}

const GLASS: &str = "screen 16 16\nsample 1 nojitter\neyep 0 -10 4\nlight 1 point 0 0 10\n\
                     plane 0 0 0 0 0 1\nsphere diffuse .1 .1 .1 transp .9 1 0 0 2\n";

#[test]
fn opacity_toggle_darkens_shadows_of_transparent_objects() {
    let see_through = png("o0", GLASS, &["-q"]);
    let opaque = png("o1", GLASS, &["-q", "-o"]);
    // The floor under the glass ball: attenuated light by default, none with -o.
    assert!(see_through.get_pixel(8, 8)[0] > opaque.get_pixel(8, 8)[0] + 20);
    // The scene's own `shadowtransp` flips it too.
    let flipped = png("o2", &format!("shadowtransp\n{GLASS}"), &["-q"]);
    assert_eq!(flipped, opaque);
}

const MIRROR: &str = "screen 16 16\nsample 1 nojitter\nlight 1 ambient\nbackground 0 0 1\n\
                      sphere ambient .2 0 0 diffuse 0 0 0 specular 1 1 1 reflect 1 2 0 0 0\n";

#[test]
fn depth_limit_stops_reflections() {
    let deep = png("d0", MIRROR, &["-q"]);
    let flat = png("d1", MIRROR, &["-q", "-D", "0"]);
    // Without reflected rays the mirror shows only its ambient red.
    assert_eq!(flat.get_pixel(8, 8).0, [51, 0, 0, 255]);
    assert!(deep.get_pixel(8, 8)[2] > 0);
    // A cutoff above the reflection's weight stops it as well.
    assert_eq!(png("d2", MIRROR, &["-q", "-C", "2"]), flat);
    assert_eq!(png("d3", MIRROR, &["-q", "-C", "2", "2", "2"]), flat);
}

#[test]
fn gamma_brightens_mid_tones() {
    let scene = "screen 4 4\nsample 1 nojitter\nlight 1 ambient\nbackground .25 .25 .25\nsphere 1 100 0 0\n";
    assert_eq!(png("g0", scene, &["-q"]).get_pixel(0, 0)[0], 63);
    // 0.25^(1/2) = 0.5 -> 127.
    assert_eq!(png("g1", scene, &["-q", "-G", "2"]).get_pixel(0, 0)[0], 127);
}

#[test]
fn frames_and_first_frame_name_numbered_files() {
    let scene = "screen 8 8\nsample 1 nojitter\nsphere 1 0 0 0 translate (frame) 0 0\n";
    let (_, o, dir) = run("nf", scene, &["-q", "-N", "3", "-A", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in 2..5 {
        assert!(dir.join(format!("out.{f:04}.png")).exists(), "frame {f}");
    }
    let a = std::fs::read(dir.join("out.0002.png")).unwrap();
    let b = std::fs::read(dir.join("out.0004.png")).unwrap();
    assert_ne!(a, b, "`frame` moves the sphere");
}

#[test]
fn samples_and_jitter_change_the_sampling() {
    let scene = "screen 16 16\nsphere 1 0 0 0\nsphere 1 1.5 -1 1\n";
    let one = png("S1", scene, &["-q", "-S", "1"]);
    let four = png("S4", scene, &["-q", "-S", "4", "-j"]);
    assert_ne!(one, four);
    // Contrast 1 1 1 never refines: as with one sample, apart from the
    // always fully sampled border.
    let flat = png("T", scene, &["-q", "-j", "-S", "4", "-T", "1", "1", "1"]);
    assert_ne!(flat, four);
    assert_eq!(
        flat.get_pixel(8, 8),
        png("T2", scene, &["-q", "-j", "-S", "4", "-T", "2", "2", "2"]).get_pixel(8, 8)
    );
}

#[test]
fn gaussian_filter_toggle_changes_edges() {
    let scene = "screen 16 16\nsample 3 nojitter\nsphere 1 0 0 0\n";
    assert_ne!(png("g", scene, &["-q"]), png("gg", scene, &["-q", "-g"]));
}

#[test]
fn flip_normals_changes_which_side_is_the_inside() {
    // Shading is two-sided, but whether a ray enters or leaves follows the
    // normal: a glass triangle refracts the floor's checks differently
    // when its normal is flipped.
    let scene = "screen 24 24\nsample 1 nojitter\nlight 1 ambient\neyep 0 -6 1\nlookp 0 0 0\n\
                 plane ambient 1 1 1 0 0 -1 0 0 1 texture checker ambient 0 0 0 scale .3 .3 .3\n\
                 triangle ambient 0 0 0 diffuse 0 0 0 transp 1 index 1.8 -3 -1 -3  3 -1 -3  0 -1 3\n";
    assert_ne!(png("f0", scene, &["-q"]), png("f1", scene, &["-q", "-f"]));
    assert_eq!(
        png("f2", scene, &["-q", "-f", "-f"]),
        png("f3", scene, &["-q"])
    );
}

#[test]
fn preprocessor_options() {
    let scene = "#ifdef BIG\nsphere 3 0 0 0\n#else\nsphere .5 0 0 0\n#endif\nscreen 16 16\n";
    let small = png("P0", scene, &["-q"]);
    let big = png("P1", scene, &["-q", "-P", "-DBIG"]);
    assert_ne!(small, big);
    // -u turns the preprocessor off: the # lines are then errors.
    let (_, o, _) = run("u", scene, &["-q", "-u"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("s.ray:1"));
}

#[test]
fn verbose_report_to_a_file_and_progress_lines() {
    let scene = "screen 20 20\nsphere 1 0 0 0\n";
    let (_, o, dir) = run("V", scene, &["-V", "stats.txt"]);
    assert!(o.status.success());
    let stats = std::fs::read_to_string(dir.join("stats.txt")).unwrap();
    for line in [
        "Eye rays:",
        "Shadow rays:",
        "Total rays:",
        "Screen resolution: 20 x 20",
    ] {
        assert!(stats.contains(line), "{line} missing from\n{stats}");
    }
    // Without a terminal, progress is reported as rayshade's lines, every
    // -F lines.
    let (_, o, _) = run("F", scene, &["-F", "5"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("Finished line 5") && !err.contains("Finished line 6"),
        "{err}"
    );
    let (_, o, _) = run("q", scene, &["-q"]);
    assert!(
        o.stderr.is_empty(),
        "-q prints nothing: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn output_formats_follow_the_name_or_format() {
    let scene = "screen 8 8\nsphere 1 0 0 0\n";
    for (name, magic) in [
        ("o.ppm", &b"P6"[..]),
        ("o.rle", &[0x52, 0xcc][..]),
        ("o.exr", &[0x76, 0x2f, 0x31, 0x01][..]),
    ] {
        let dir = scratch(name);
        std::fs::write(dir.join("s.ray"), scene).unwrap();
        let o = bin()
            .current_dir(&dir)
            .args(["-q", "-O", name, "s.ray"])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let b = std::fs::read(dir.join(name)).unwrap();
        assert_eq!(&b[..magic.len()], magic, "{name}");
    }
    let dir = scratch("fmt");
    std::fs::write(dir.join("s.ray"), scene).unwrap();
    let o = bin()
        .current_dir(&dir)
        .args(["-q", "--format", "ppm", "s.ray"])
        .output()
        .unwrap();
    assert_eq!(&o.stdout[..2], b"P6");
    let o = bin()
        .current_dir(&dir)
        .args(["-q", "-O", "x.weird", "s.ray"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn sample_map_marks_supersampled_pixels() {
    let scene = "screen 16 16\nsphere 1 0 0 0\n";
    let img = png("m", scene, &["-q", "-m"]);
    // The border is always supersampled, flat background inside is not.
    assert_eq!(img.get_pixel(0, 0)[3], 255);
    assert_eq!(img.get_pixel(3, 3)[3], 0);
}
