//! Each construct converted, and the output read back by this project's
//! 4.0 parser.

use super::convert;
use crate::load::{LoadOptions, load_scene};
use crate::scene::Scene;

const SURF: &str = "surface s .1 .1 .1 .5 .5 .5 0 0 0 0 0 0 1\n";

/// The 4.0 text of a 3.0 scene and its warnings, checked to load.
fn conv_warned(s: &str) -> (String, Vec<String>) {
    let c = convert("t.ray", s).unwrap_or_else(|e| panic!("{e}"));
    // With one object more: 4.0 refuses a scene with nothing to render.
    let loaded = format!("{}sphere 1 0 0 0\n", c.text);
    if let Err(e) = load_scene("t.ray", &loaded, &LoadOptions::default()) {
        panic!("the output does not load: {e}\n{}", c.text);
    }
    (c.text, c.warnings.iter().map(|w| w.to_string()).collect())
}

fn conv(s: &str) -> String {
    conv_warned(s).0
}

fn scene(s: &str) -> Scene {
    let c = convert("t.ray", s).unwrap();
    load_scene("t.ray", &c.text, &LoadOptions::default())
        .unwrap()
        .scene
}

/// The converted line that starts with `start`.
fn line<'a>(text: &'a str, start: &str) -> &'a str {
    text.lines()
        .find(|l| l.trim_start().starts_with(start))
        .unwrap_or_else(|| panic!("no line starting `{start}` in:\n{text}"))
        .trim()
}

#[test]
fn settings_keep_their_keyword_and_screen_replaces_resolution() {
    let t = conv(&format!(
        "{SURF}sphere s 1 0 0 0\neyep 0 -8 2\nlookp 0 0 1\nup 0 1 0\nfov 40 30\nresolution 64 48\n\
         aperture .1\nfocaldist 8\nmaxdepth 4\ncutoff .01\nbackground .1 .2 .3\noutfile out.rle\n"
    ));
    for l in [
        "eyep 0 -8 2",
        "lookp 0 0 1",
        "up 0 1 0",
        "fov 40 30",
        "screen 64 48",
        "aperture .1",
        "focaldist 8",
        "maxdepth 4",
        "cutoff .01",
        "background .1 .2 .3",
        "outfile out.rle",
    ] {
        assert_eq!(line(&t, l), l);
    }
    // Set by the file, so no default is written for them.
    assert_eq!(t.matches("eyep").count(), 1);
    assert_eq!(t.matches("maxdepth").count(), 1);
}

#[test]
fn defaults_that_changed_are_written_when_unset() {
    let t = conv(&format!("{SURF}sphere s 1 0 0 0\n"));
    for l in [
        "eyep 0 20 0",
        "maxdepth 3",
        "cutoff 0.001",
        "contrast 0.25 0.2 0.4",
        "sample 2",
        "light 0 directional 0 0 1",
    ] {
        assert_eq!(line(&t, l), l);
    }
    assert!(!t.contains("shadowtransp"), "no transparent surface");
    let s = scene(&format!("{SURF}sphere s 1 0 0 0\n"));
    assert_eq!(
        s.lights.len(),
        1,
        "the dark light keeps 4.0 from adding one"
    );
}

#[test]
fn adaptive_becomes_sample_with_its_new_meaning() {
    assert_eq!(line(&conv("adaptive 0\n"), "sample"), "sample 1");
    assert_eq!(line(&conv("adaptive 2\n"), "sample"), "sample 4");
    let (t, w) = conv_warned("adaptive 3\n");
    assert_eq!(line(&t, "sample"), "sample 5");
    assert!(w[0].contains("at most 5x5"), "{w:?}");
    assert_eq!(
        line(&conv("#define N 2\nadaptive N\n"), "sample"),
        "sample (2 ^ N)"
    );
}

#[test]
fn jittered_sampling_samples_every_pixel() {
    let (t, w) = conv_warned("jittered\nsamples 3\nadaptive 2\ncontrast .1 .1 .1\n");
    assert_eq!(line(&t, "sample "), "sample 3");
    assert_eq!(line(&t, "contrast"), "contrast 0 0 0");
    assert!(line(&t, "/* adaptive 2").contains("overridden"));
    assert!(line(&t, "/* contrast .1").contains("no effect"));
    assert_eq!(w.len(), 2, "{w:?}");
    // 3.0's default of 4 jittered samples.
    assert_eq!(line(&conv("jittered\n"), "sample"), "sample 4");
    // Without `jittered`, `samples` was the extended lights' sampling.
    let (t, w) = conv_warned("samples 5\n");
    assert!(line(&t, "/* samples 5").contains("no 4.0 equivalent"));
    assert!(w[0].contains("extended light"), "{w:?}");
}

#[test]
fn lights_take_the_extended_radius_first() {
    let t =
        conv("light 1 point 1 2 3\nlight .5 .6 .7 directional 0 0 1\nlight 2 extended 1 2 3 .5\n");
    assert_eq!(line(&t, "light 1 point"), "light 1 point 1 2 3");
    assert_eq!(line(&t, "light .5"), "light .5 .6 .7 directional 0 0 1");
    assert_eq!(line(&t, "light 2"), "light 2 extended .5 1 2 3");
    assert!(!t.contains("light 0 directional"));
}

/// The lines of the converted surface `name`, components only.
fn surface(text: &str, name: &str) -> Vec<String> {
    let mut lines = text
        .lines()
        .skip_while(|l| l.trim() != format!("surface {name}"));
    lines.next();
    lines
        .take_while(|l| l.starts_with('\t'))
        .map(|l| l.trim().to_string())
        .collect()
}

#[test]
fn surfaces_become_keyworded_and_keep_3_0_reflections() {
    let (t, w) = conv_warned(
        "surface plain .1 .1 .1 .8 0 0 .5 .5 .5 20 0 0 1\n\
         surface mirror 0 0 0 .1 .1 .1 .5 .5 .5 30 .8 0 1\n\
         surface dull 0 0 0 .1 .1 .1 .5 .5 .5 0 .4 0 1\n\
         surface glass 0 0 0 0 0 0 0 0 0 0 0 .9 1.5\n\
         surface tinted 0 0 0 0 0 0 .8 .4 .4 10 .4 0 1\n\
         surface nospec .2 .2 .2 .5 .5 .5 .9 .9 .9 0 0 0 1\n",
    );
    assert_eq!(
        surface(&t, "plain"),
        [
            "ambient .1 .1 .1",
            "diffuse .8 0 0",
            "specular .5 .5 .5",
            "specpow 20"
        ]
    );
    // 4.0 multiplies reflections by the specular colour.
    assert_eq!(
        surface(&t, "mirror"),
        [
            "diffuse .1 .1 .1",
            "specular .5 .5 .5",
            "specpow 30",
            "reflect 1.6"
        ]
    );
    // No highlights (power 0), but reflections all the same.
    assert_eq!(
        surface(&t, "dull"),
        [
            "diffuse .1 .1 .1",
            "specular 1 1 1",
            "specpow 0",
            "reflect .4"
        ]
    );
    assert_eq!(surface(&t, "glass"), ["transp .9", "index 1.5"]);
    assert_eq!(surface(&t, "tinted")[2], "reflect 0.5");
    assert!(w.iter().any(|w| w.contains("tinted")), "{w:?}");
    // Power 0 turned highlights off: 4.0's default power would not.
    assert_eq!(
        surface(&t, "nospec"),
        ["ambient .2 .2 .2", "diffuse .5 .5 .5"]
    );
    assert!(
        t.contains("shadowtransp"),
        "3.0 shadows ignored transparency"
    );
}

#[test]
fn translucency_uses_the_diffuse_and_specular_colours() {
    let (t, w) = conv_warned("surface leaf 0 0 0 0 .6 0 .2 .3 .2 10 0 0 1 .5 8\n");
    assert_eq!(
        surface(&t, "leaf")[3..],
        ["translu .5 0 .6 0 8", "body .2 .3 .2"]
    );
    assert!(w[0].contains("translucency"), "{w:?}");
}

#[test]
fn primitives_take_4_0_argument_orders() {
    let t = conv(&format!(
        "{SURF}sphere s 1 2 3 4\nbox s 1 2 3 .5 1 2\nplane s 0 0 1 0 0 -2\n\
         triangle s 0 0 0 1 0 0 0 1 0\n\
         triangle s 0 0 0 0 0 1 1 0 0 0 0 1 0 1 0 0 0 1\n\
         poly s 0 0 0 1 0 0 1 1 0 0 1 0\n"
    ));
    assert_eq!(line(&t, "sphere"), "sphere s 1 2 3 4");
    assert_eq!(line(&t, "box"), "box s 0.5 1 1 1.5 3 5");
    assert_eq!(line(&t, "plane"), "plane s 0 0 -2 0 0 1");
    assert_eq!(
        line(&t, "triangle s 0 0 0 1"),
        "triangle s 0 0 0 1 0 0 0 1 0"
    );
    assert_eq!(
        line(&t, "triangle s 0 0 0 0"),
        "triangle s 0 0 0 0 0 1 1 0 0 0 0 1 0 1 0 0 0 1"
    );
    assert_eq!(line(&t, "poly"), "poly s 0 0 0 1 0 0 1 1 0 0 1 0");
}

#[test]
fn cylinders_and_cones_are_closed_with_discs() {
    let t = conv(&format!(
        "{SURF}cylinder s 0 0 0 0 0 2 .5\ncone s 0 0 0 0 0 1 1 .5\ncone s 0 0 0 0 0 1 1 0\n"
    ));
    assert_eq!(
        line(&t, "list cylinder"),
        "list cylinder s .5 0 0 0 0 0 2 disc s .5 0 0 0 0 0 -2 disc s .5 0 0 2 0 0 2 end"
    );
    assert_eq!(
        line(&t, "list cone s 1 0 0 0 .5"),
        "list cone s 1 0 0 0 .5 0 0 1 disc s 1 0 0 0 0 0 -1 disc s .5 0 0 1 0 0 1 end"
    );
    // A point has no end to close.
    assert_eq!(
        line(&t, "list cone s 1 0 0 0 0 "),
        "list cone s 1 0 0 0 0 0 0 1 disc s 1 0 0 0 0 0 -1 end"
    );
}

#[test]
fn superquadrics_become_ellipsoids_or_meshes() {
    let (t, w) = conv_warned(&format!(
        "{SURF}superq s 1 2 3 1 1 2 2\nsuperq s 0 0 0 1 1 1 4\n"
    ));
    assert_eq!(
        line(&t, "sphere"),
        "sphere s 1 0 0 0 scale 1 1 2 translate 1 2 3"
    );
    assert!(line(&t, "list triangle").ends_with("end"));
    assert_eq!(w.len(), 1);
    assert!(
        w[0].contains("approximated by 2208 smooth triangles"),
        "{w:?}"
    );
    let (t, w) = conv_warned(&format!("{SURF}superq s 0 0 0 1 1 1 P\n"));
    assert!(t.contains("/* superq s 0 0 0 1 1 1 P */"));
    assert!(w[0].contains("left as a comment"));
}

#[test]
fn rotations_turn_the_other_way_and_matrices_are_transposed() {
    let t = conv(&format!(
        "{SURF}sphere s 1 0 0 0 rotate 0 0 1 30 rotate 1 0 0 -45\n\
         sphere s 1 0 0 0 transform 1 2 3 0 1 4 5 6 0\n\
         sphere s 1 0 0 0 transform 1 2 3 0 1 4 5 6 0 10 11 12\n"
    ));
    assert!(line(&t, "sphere s 1 0 0 0 rotate").ends_with("rotate 0 0 1 -30 rotate 1 0 0 45"));
    assert!(line(&t, "sphere s 1 0 0 0 transform").ends_with("transform 1 0 5 2 1 6 3 4 0"));
    assert!(t.contains("transform 1 0 5 2 1 6 3 4 0 10 11 12"));
}

#[test]
fn the_converted_transforms_move_points_as_3_0_did() {
    use crate::math::vec3;
    // 3.0 mapped (x, y, z) to (x*x1 + y*y1 + z*z1, ...) for
    // `transform x1 y1 z1 x2 y2 z2 x3 y3 z3`; and rotated +x about +z by
    // 90 degrees to -y (its matrix on a row vector).
    let s = scene(&format!(
        "{SURF}sphere s .1 1 0 0 transform 0 1 0 0 0 1 1 0 0\n\
         sphere s .1 1 0 0 rotate 0 0 1 90\n"
    ));
    let centre = |i: usize| {
        let b = s.world_children()[i].bounds().unwrap();
        (b.min + b.max) * 0.5
    };
    let a = centre(0);
    assert!((a - vec3(0.0, 0.0, 1.0)).length() < 1e-9, "{a:?}");
    let b = centre(1);
    assert!((b - vec3(0.0, -1.0, 0.0)).length() < 1e-9, "{b:?}");
}

#[test]
fn an_eye_point_is_moved_by_its_transformations() {
    let t = conv("eyep 1 0 0 translate 0 0 1 scale 2 2 2 rotate 0 0 1 90\n");
    assert!(line(&t, "eyep").starts_with("eyep 0 -2 2 "), "{t}");
    let e = convert("t.ray", "eyep R 0 0 translate 0 0 1\n").unwrap_err();
    assert!(e.message.contains("plain numbers"), "{e}");
}

#[test]
fn textures_keep_their_arguments() {
    let t = conv(&format!(
        "{SURF}surface b 0 0 0 1 1 1 0 0 0 0 0 0 1\nsphere s 1 0 0 0 texture checker b scale 2 2 2 \
         texture blotch .5 b texture bump .3 texture marble texture fbm 0 1 .5 2 6 0 \
         texture fbmbump 0 1 .5 2 6 texture wood texture gloss .8\n"
    ));
    assert_eq!(
        line(&t, "sphere"),
        "sphere s 1 0 0 0 texture checker b scale 2 2 2 texture blotch .5 b texture bump .3 \
         texture marble texture fbm 0 1 .5 2 6 0 texture fbmbump 0 1 .5 2 6 texture wood \
         texture gloss .8"
    );
}

#[test]
fn textures_stay_in_the_primitive_space_of_3_0() {
    let (t, w) = conv_warned(&format!(
        "{SURF}sphere s 1 0 0 0 scale 2 2 2 texture marble\n"
    ));
    assert_eq!(
        line(&t, "list"),
        "list sphere s 1 0 0 0 texture marble end scale 2 2 2"
    );
    assert!(w.is_empty(), "exact: {w:?}");
    // Transformations inside a textured object cannot be undone.
    let (_, w) = conv_warned(&format!(
        "{SURF}define a\nsphere s 1 0 0 0 translate 1 0 0\ndefend\nobject a texture wood\n\
         define b\nsphere s 1 0 0 0\ndefend\nobject b translate 1 0 0 texture wood\n"
    ));
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("t.ray:5:1"), "{w:?}");
}

#[test]
fn definitions_become_named_aggregates() {
    let t = conv(&format!(
        "define ball\n{SURF}sphere s 1 0 0 0\ngrid 2 2 2\ndefine inner\nsphere s 1 0 0 0\ndefend\n\
         defend texture wood\nobject ball translate 1 0 0\nobject inner\n"
    ));
    assert_eq!(line(&t, "name ball"), "name ball grid 2 2 2");
    assert_eq!(line(&t, "name inner"), "name inner list");
    assert_eq!(line(&t, "end texture"), "end texture wood");
    assert_eq!(line(&t, "object ball"), "object ball translate 1 0 0");
    let s = scene(&t_source());
    assert_eq!(s.world_children().len(), 2);
}

fn t_source() -> String {
    format!(
        "define ball\n{SURF}sphere s 1 0 0 0\ndefend\nobject ball\nobject ball translate 3 0 0\n"
    )
}

#[test]
fn the_world_type_is_a_comment() {
    let (t, w) = conv_warned(&format!(
        "{SURF}sphere s 1 0 0 0\ngrid 10 10 10\nlist\nendfile\n"
    ));
    assert!(t.contains("/* grid 10 10 10: no 4.0 equivalent for the World */"));
    assert!(t.contains("/* list: the World is a list in 4.0 too */"));
    assert!(t.contains("/* endfile: no effect */"));
    assert_eq!(w.len(), 1);
}

#[test]
fn fog_and_mist_share_one_atmosphere() {
    let t = conv("fog 10 .5 .5 .5\n");
    assert_eq!(line(&t, "atmosphere"), "atmosphere fog .5 .5 .5 10 10 10");
    let t = conv("mist 1 1 1 .5 .6 .7 0 2\nfog 8 .1 .2 .3\nfog 10 .5 .5 .5\n");
    assert_eq!(
        line(&t, "atmosphere"),
        "atmosphere mist 1 1 1 .5 .6 .7 0 2 fog .5 .5 .5 10 10 10"
    );
    assert!(line(&t, "/* fog 8").contains("replaced"));
    assert_eq!(t.matches("atmosphere").count(), 1);
}

#[test]
fn comments_blank_lines_and_directives_are_kept_in_place() {
    // Not loaded: colors.h is not at hand.
    let t = convert(
        "t.ray",
        &format!(
        "/* head */\n#include \"colors.h\"\n{SURF}\n\n#ifdef BIG\nsphere s 2 0 0 0 /* big */\n#else\nsphere s 1 0 0 0\n#endif\n"
        ),
    )
    .unwrap();
    assert_eq!(t.warnings.len(), 1);
    assert!(
        t.warnings[0]
            .to_string()
            .contains("t.ray:2:1: warning: the included file")
    );
    let t = t.text;
    let at = |s: &str| t.find(s).unwrap_or_else(|| panic!("{s} missing:\n{t}"));
    assert!(at("/* head */") < at("#include \"colors.h\""));
    assert!(at("#ifdef BIG") < at("sphere s 2 0 0 0 /* big */"));
    assert!(at("sphere s 2") < at("#else"));
    assert!(at("#else") < at("sphere s 1 0 0 0"));
    assert!(at("sphere s 1") < at("#endif"));
    assert!(t.contains("\n\n#ifdef"), "the blank line stays");
}

#[test]
fn a_directive_inside_a_statement_is_moved_with_a_warning() {
    let (t, w) = conv_warned(&format!("{SURF}sphere s 1\n#if 1\n0 0 0\n#endif\n"));
    assert!(t.contains("sphere s 1 0 0 0\n#if 1\n#endif"), "{t}");
    assert_eq!(w.len(), 1, "`#endif` follows the statement: {w:?}");
    assert!(
        w[0].contains("t.ray:3:1") && w[0].contains("moved"),
        "{w:?}"
    );
}

#[test]
fn macro_names_stay_for_the_preprocessor_and_enter_formulas() {
    let t = conv(&format!(
        "#define R 0.5\n#define ORIGIN 0 0 0\n{SURF}sphere s R ORIGIN\nbox s 0 0 0 R R R\nsphere s 1 0 0 0 rotate 0 0 1 R\n"
    ));
    assert_eq!(line(&t, "sphere s R"), "sphere s R 0 0 0");
    assert_eq!(
        line(&t, "box"),
        "box s (0 - R) (0 - R) (0 - R) (0 + R) (0 + R) (0 + R)"
    );
    assert!(line(&t, "sphere s 1 0 0 0 rotate").ends_with("rotate 0 0 1 (-R)"));
}

#[test]
fn names_4_0_cannot_read_are_renamed() {
    let (t, w) = conv_warned(
        "surface tile 0 0 0 1 1 1 0 0 0 0 0 0 1\nsurface a/b 0 0 0 1 0 0 0 0 0 0 0 0 1\n\
         sphere tile 1 0 0 0 texture checker a/b\n",
    );
    assert_eq!(
        line(&t, "sphere"),
        "sphere tile_ 1 0 0 0 texture checker a_b"
    );
    assert!(t.contains("surface tile_\n"));
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(w[0].contains("`tile` is a keyword in 4.0"), "{w:?}");
}

#[test]
fn errors_name_the_3_0_file_and_place() {
    for (text, line, message) in [
        (
            "sphere s 1 0 0\n",
            2,
            "expected a center after `sphere`, found the end of the file",
        ),
        ("surface s 1 2 3\n", 1, "a 3.0 surface takes 13 numbers"),
        (
            "eyep 0 0 0 foo\n",
            1,
            "expected a Rayshade 3.0 statement, found `foo`",
        ),
        (
            "heightfield s maps/2nd.hf\n",
            1,
            "cannot be written in 4.0's syntax",
        ),
        ("/* open\n", 1, "unterminated comment"),
        ("defend\n", 1, "`defend` without a `define`"),
    ] {
        let e = convert("old.ray", text).unwrap_err();
        let shown = e.to_string();
        assert!(shown.starts_with(&format!("old.ray:{line}:")), "{shown}");
        assert!(shown.contains(message), "{shown}");
        assert!(shown.contains('^'), "a caret: {shown}");
    }
}
