//! Small renders through the command line: thread-count independence,
//! windows and crops, stereo, and shading values worked out by hand.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rayshade"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-render-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Renders `scene` with extra arguments and returns the PNG bytes.
fn render(tag: &str, scene: &str, args: &[&str]) -> Vec<u8> {
    let dir = scratch(tag);
    let file = dir.join("s.ray");
    std::fs::write(&file, scene).unwrap();
    let out = dir.join("out.png");
    let o = bin()
        .arg("-q")
        .args(args)
        .arg("-O")
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(&out).unwrap()
}

fn decode(png: &[u8]) -> image::RgbImage {
    image::load_from_memory(png).unwrap().to_rgb8()
}

/// Jitter, an area light, an extended light, depth of field, motion blur
/// and gloss: everything that draws random numbers.
const STOCHASTIC: &str = "
screen 48 36
sample 3 jitter
aperture .2
focaldist 9
shutter 1
light .6 area -3 -3 6  3 -3 6 3  -3 3 6 3
light .4 extended .5 4 -4 5
plane 0 0 0 0 0 1 texture checker diffuse .9 .1 .1
sphere 1 0 0 1 translate (time) 0 0
sphere ambient .1 .1 .1 diffuse .5 .5 .5 specular .8 .8 .8 reflect .6 1 2 2 1 texture gloss .8
";

/// Renders `scene` with 1, 2 and 3 threads, requires the same bytes from
/// each, and returns them.
fn same_on_every_thread_count(tag: &str, scene: &str) -> Vec<u8> {
    let one = render(&format!("{tag}1"), scene, &["--threads", "1"]);
    let two = render(&format!("{tag}2"), scene, &["--threads", "2"]);
    let three = render(&format!("{tag}3"), scene, &["--threads", "3"]);
    assert!(
        one == two && two == three,
        "renders differ between thread counts"
    );
    one
}

#[test]
fn image_is_identical_whatever_the_thread_count() {
    let one = same_on_every_thread_count("t", STOCHASTIC);
    // And the scene really is noisy: nojitter gives another picture.
    let fixed = render("t4", STOCHASTIC, &["--threads", "2", "-j"]);
    assert_ne!(one, fixed);
}

/// Shadow rays through a glass goblet to a table: a cached occluder can
/// decide a grazing ray differently from the walk through the glass, so
/// pixels must not depend on which pixels a thread rendered before them.
const GOBLET: &str = include_str!("scenes/goblet.ray");

#[test]
fn shadow_caching_does_not_make_pictures_depend_on_threads() {
    same_on_every_thread_count("g", GOBLET);
}

#[test]
fn window_renders_only_the_window() {
    // One unjittered sample per pixel: every pixel is a pure function of
    // its position, so the window must be exactly that part of the picture.
    let scene = "screen 40 30\nsample 1 nojitter\nsphere 3 0 0 0\nsphere 1 3 -2 2\n";
    let full = decode(&render("w1", scene, &[]));
    let win = decode(&render("w2", scene, &["-W", "10", "29", "5", "14"]));
    assert_eq!(win.dimensions(), (20, 10));
    for y in 0..10 {
        for x in 0..20 {
            assert_eq!(
                win.get_pixel(x, y),
                full.get_pixel(x + 10, y + 5),
                "pixel {x},{y}"
            );
        }
    }
    // The window is not blank: it shows part of the sphere.
    assert!(win.pixels().any(|p| p[0] > 0));
}

#[test]
fn crop_takes_fractions_of_the_window() {
    let img = decode(&render(
        "x1",
        "screen 40 30\nsphere 3 0 0 0\n",
        &["-X", "0", ".5", "0", "1"],
    ));
    // (int)(0 + .5 * 39) = 19: columns 0..19.
    assert_eq!(img.dimensions(), (20, 30));
    let scene = "screen 40 30\nsample 1 nojitter\nsphere 3 0 0 0\n";
    let full = decode(&render("x2", scene, &[]));
    let crop = decode(&render("x3", scene, &["-X", ".5", "1", ".5", "1"]));
    // Columns and lines (int)(.5 * 39) = 19 through 39 and 14 through 29.
    assert_eq!(crop.dimensions(), (21, 16));
    assert_eq!(crop.get_pixel(0, 0), full.get_pixel(19, 14));
    assert_eq!(crop.get_pixel(20, 15), full.get_pixel(39, 29));
}

#[test]
fn stereo_pairs_differ_and_need_a_separation() {
    let scene = "screen 32 32\neyesep 1\nsphere 1 0 0 0\nsphere 1 2 3 0\n";
    let left = render("l", scene, &["-l"]);
    let right = render("r", scene, &["-r"]);
    assert_ne!(left, right);
    let dir = scratch("stereo-bad");
    let f = dir.join("s.ray");
    std::fs::write(&f, "sphere 1 0 0 0\n").unwrap();
    let o = bin()
        .args(["-l", "-O"])
        .arg(dir.join("o.png"))
        .arg(&f)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("eye separation"));
}

/// A white plane facing the camera, lit head on by a directional light:
/// every pixel is ambient + diffuse * cos(0) = 0.1 + 0.6 in the default
/// surface's terms, here with a surface chosen so values are exact.
#[test]
fn diffuse_shading_matches_lamberts_law() {
    let scene = |dir: &str| {
        format!(
            "screen 8 8\nsample 1 nojitter\nlight 1 ambient\n\
             light 1 directional {dir}\n\
             plane ambient .2 .2 .2 diffuse .6 .6 .6 0 0 0  0 -1 0\n"
        )
    };
    // Light along the normal: 0.2 + 0.6 = 0.8 -> 204.
    let head_on = decode(&render("lam1", &scene("0 -1 0"), &[]));
    assert_eq!(head_on.get_pixel(4, 4).0, [204, 204, 204]);
    // Light at 60 degrees: 0.2 + 0.6 * 0.5 = 0.5 -> 127 (rayshade truncates).
    let oblique = decode(&render("lam2", &scene("0 -1 1.7320508075688772"), &[]));
    assert_eq!(oblique.get_pixel(4, 4).0, [127, 127, 127]);
    // Light behind the surface: ambient only, 0.2 -> 51.
    let behind = decode(&render("lam3", &scene("0 1 0"), &[]));
    assert_eq!(behind.get_pixel(4, 4).0, [51, 51, 51]);
}

/// Fog halves the colour at its thinness distance: a white background seen
/// through black fog of thinness 10 is mid-grey at distance 10... and the
/// background is at FAR_AWAY, so it goes fully to the fog colour.
#[test]
fn fog_blends_toward_its_colour() {
    let scene = "screen 8 8\nsample 1 nojitter\nbackground 1 1 1\n\
                 light 1 ambient\nplane ambient 1 1 1 diffuse 0 0 0 0 0 0 0 -1 0\n\
                 eyep 0 -10 0\natmosphere fog 0 0 0 10 10 10\n";
    let img = decode(&render("fog", scene, &[]));
    // The plane is 10 away at the centre: half the light gets through.
    let v = img.get_pixel(4, 4)[0];
    assert!((126..=128).contains(&v), "centre {v}");
}
