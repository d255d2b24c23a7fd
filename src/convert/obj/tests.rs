//! The OBJ reader and writer together: text in, rayshade text out, read
//! back by this project's parser.

use super::*;
use crate::load::{LoadOptions, load_scene};

/// Libraries from a list of (name, text); others are missing.
fn libraries(files: &[(&str, &str)]) -> impl FnMut(&str) -> Result<(String, Vec<u8>), ReadError> {
    let files: Vec<(String, String)> = files
        .iter()
        .map(|(n, t)| (n.to_string(), t.to_string()))
        .collect();
    move |name: &str| match files.iter().find(|(n, _)| n == name) {
        Some((n, t)) => Ok((n.clone(), t.clone().into_bytes())),
        None => Err(ReadError::Io(io::Error::from(io::ErrorKind::NotFound))),
    }
}

fn convert_with(obj: &str, mtl: &[(&str, &str)], opts: &WriteOptions) -> (String, Mesh) {
    let (out, mesh) = convert("m.obj", obj.as_bytes(), &mut libraries(mtl), opts)
        .unwrap_or_else(|e| panic!("{e}"));
    (String::from_utf8(out).unwrap(), mesh)
}

fn convert_text(obj: &str) -> (String, Mesh) {
    convert_with(obj, &[], &WriteOptions::default())
}

/// The error for `obj`, as the command prints it.
fn error(obj: &str) -> String {
    match convert(
        "m.obj",
        obj.as_bytes(),
        &mut libraries(&[]),
        &WriteOptions::default(),
    ) {
        Ok(_) => panic!("{obj:?} converted"),
        Err(e) => e.to_string(),
    }
}

fn warnings(mesh: &Mesh) -> Vec<String> {
    mesh.warnings().iter().map(|w| w.to_string()).collect()
}

/// The output read back: its primitives, and that it parsed without
/// warnings.
fn primitives(text: &str) -> u64 {
    let parsed = load_scene("out.ray", text, &LoadOptions::default())
        .unwrap_or_else(|d| panic!("{d}\n{text}"));
    assert!(parsed.warnings.is_empty(), "{:?}", parsed.warnings);
    parsed.scene.world.prim_count()
}

/// The triangle lines of the output.
fn triangle_lines(text: &str) -> Vec<&str> {
    text.lines().filter(|l| l.starts_with("triangle")).collect()
}

const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

#[test]
fn every_index_form() {
    let obj = format!(
        "{SQUARE}vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n\
         f 1 2 3\nf 1/1 2/2 3/3\nf 1//1 2//1 3//1\nf 1/1/1 2/2/1 3/3/1\nf -4/-3/-1 -3/-2/-1 -2/-1/-1\n"
    );
    let (text, mesh) = convert_text(&obj);
    assert_eq!(
        triangle_lines(&text),
        [
            "triangle 0 0 0 1 0 0 1 1 0",
            "triangleuv 0 0 0 0 0 1 0 0 1 0 0 0 0 1 1 0 1 1 0 0 0 1 1 1",
            "triangle 0 0 0 0 0 1 1 0 0 0 0 1 1 1 0 0 0 1",
            "triangleuv 0 0 0 0 0 1 0 0 1 0 0 0 0 1 1 0 1 1 0 0 0 1 1 1",
            "triangleuv 0 0 0 0 0 1 0 0 1 0 0 0 0 1 1 0 1 1 0 0 0 1 1 1",
        ]
    );
    assert_eq!(mesh.stats().faces, 5);
    assert_eq!(mesh.stats().triangles, 5);
    assert_eq!(primitives(&text), 5);
    assert!(mesh.warnings().is_empty());
}

#[test]
fn faces_are_fans_around_their_first_corner() {
    let (text, mesh) = convert_text(&format!("{SQUARE}v 0.5 1.5 0\nf 1 2 3 5 4\n"));
    assert_eq!(
        triangle_lines(&text),
        [
            "triangle 0 0 0 1 0 0 1 1 0",
            "triangle 0 0 0 1 1 0 0.5 1.5 0",
            "triangle 0 0 0 0.5 1.5 0 0 1 0",
        ]
    );
    assert_eq!((mesh.stats().faces, mesh.stats().triangles), (1, 3));
}

#[test]
fn numbers_arrive_exactly() {
    let values = [
        "0.1",
        "-0.173612",
        "3.14159265358979323846",
        "1e-300",
        "-2.5e200",
        "123456789.123456789",
        "7.000000",
    ];
    let mut obj = String::new();
    for v in values {
        obj += &format!("v {v} 0 0\nv {v} 1 0\nv {v} 0 1\n");
    }
    for i in 0..values.len() {
        obj += &format!("f {} {} {}\n", 3 * i + 1, 3 * i + 2, 3 * i + 3);
    }
    let (text, _) = convert_text(&obj);
    let lines = triangle_lines(&text);
    for (line, v) in lines.iter().zip(values) {
        let first: f64 = line.split(' ').nth(1).unwrap().parse().unwrap();
        assert_eq!(
            first.to_bits(),
            v.parse::<f64>().unwrap().to_bits(),
            "{line}"
        );
    }
    assert!(lines[6].starts_with("triangle 7 0 0"), "{}", lines[6]);
    assert_eq!(primitives(&text), values.len() as u64);
}

#[test]
fn degenerate_triangles_are_left_out_and_counted() {
    // A collinear triangle, a repeated corner, and a pentagon whose fan has
    // one sliver of zero area (corners 1, 2 and 3 are collinear).
    let obj = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\n\
               f 1 2 3\nf 1 1 4\nf 1 2 3 4 5\n";
    let (text, mesh) = convert_text(obj);
    assert_eq!(mesh.stats().faces, 3);
    assert_eq!(mesh.stats().degenerate, 3);
    assert_eq!(mesh.stats().triangles, 2);
    assert_eq!(primitives(&text), 2);
    let w = warnings(&mesh);
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!(
        w[0],
        "warning: 3 degenerate triangles left out (their corners are collinear or coincide); first at m.obj:6:1"
    );
    let e = error("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    assert_eq!(
        e,
        "error: all 1 triangles of m.obj are degenerate: there is nothing to convert"
    );
}

#[test]
fn a_normal_rayshade_refuses_makes_its_face_flat() {
    let (text, mesh) = convert_text(&format!(
        "{SQUARE}vn 0 0 1\nvn 0 0 0\nf 1//1 2//1 3//1\nf 1//1 3//2 4//1\n"
    ));
    assert_eq!(
        triangle_lines(&text),
        [
            "triangle 0 0 0 0 0 1 1 0 0 0 0 1 1 1 0 0 0 1",
            "triangle 0 0 0 1 1 0 0 1 0"
        ]
    );
    let w = warnings(&mesh);
    assert!(
        w[0].starts_with("m.obj:8:8: warning: face with a vertex normal shorter than 1e-5"),
        "{w:?}"
    );
    assert_eq!(primitives(&text), 2);
}

#[test]
fn corners_of_mixed_forms_keep_what_all_have() {
    let (text, mesh) = convert_text(&format!("{SQUARE}vt 0 0\nvn 0 0 1\nf 1/1/1 2//1 3/1/1\n"));
    assert_eq!(
        triangle_lines(&text),
        ["triangle 0 0 0 0 0 1 1 0 0 0 0 1 1 1 0 0 0 1"]
    );
    assert!(warnings(&mesh)[0].contains("face whose corners differ in form"));
}

#[test]
fn groups_gather_their_faces_and_the_whole_instances_them() {
    let obj = format!(
        "{SQUARE}f 1 2 3\ng left side\nf 1 3 4\no right\nf 2 3 4\ng left side\nf 1 2 4\ng\nf 4 3 1\n"
    );
    let (text, mesh) = convert_text(&obj);
    let tail: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with("triangle"))
        .collect();
    let body = &tail[tail.iter().position(|l| *l == " */").unwrap() + 1..];
    assert_eq!(
        body,
        [
            "name default list",
            "end",
            "name left_side list",
            "end",
            "name right list",
            "end",
            "name m list",
            "object default",
            "object left_side",
            "object right",
            "end",
            "object m",
        ]
    );
    assert_eq!(mesh.stats().groups, 3);
    assert!(text.contains(" *   left_side (OBJ group `left side`): 2 triangles\n"));
    assert_eq!(primitives(&text), 5);
    // Without the instance, the names are there for a scene to use.
    let opts = WriteOptions {
        instance: false,
        name: Some("part".into()),
        ..WriteOptions::default()
    };
    let (text, _) = convert_with(&obj, &[], &opts);
    assert!(
        text.ends_with("name part list\nobject default\nobject left_side\nobject right\nend\n")
    );
    assert_eq!(
        primitives(&format!("{text}object right\nobject part\n")),
        1 + 5
    );
}

#[test]
fn a_mesh_of_one_group_is_that_group() {
    let (text, _) = convert_text(&format!("{SQUARE}o teapot\nf 1 2 3\n"));
    assert!(
        text.ends_with("name m list\ntriangle 0 0 0 1 0 0 1 1 0\nend\nobject m\n"),
        "{text}"
    );
    assert!(
        text.contains(
            " * The mesh is object m, instanced at the end:\n *   m (OBJ group `teapot`)"
        )
    );
}

#[test]
fn names_clashing_with_the_whole_are_renamed() {
    let opts = WriteOptions {
        name: Some("sphere".into()),
        grid: Some(4),
        ..WriteOptions::default()
    };
    let (text, _) = convert_with(
        &format!("{SQUARE}g sphere_\nf 1 2 3\ng 1st\nf 1 3 4\n"),
        &[],
        &opts,
    );
    assert!(text.contains("name sphere_2 grid 4 4 4\n"), "{text}");
    assert!(text.contains("name g_1st grid 4 4 4\n"), "{text}");
    assert!(text.contains("name sphere_ list\n"));
    assert_eq!(primitives(&text), 2);
}

#[test]
fn materials_become_surfaces_applied_in_their_groups() {
    let mtl = "newmtl red\nKd 1 0 0\nnewmtl Blue.001\nKd 0 0 1\nKs 0.5 0.5 0.5\nNs 20\n";
    let obj = format!(
        "mtllib a.mtl\n{SQUARE}f 1 2 3\nusemtl red\nf 1 3 4\nusemtl Blue.001\nf 2 3 4\nusemtl\u{20}red\nf 1 2 4\nusemtl none\nf 4 3 2\n"
    );
    let (text, mesh) = convert_with(&obj, &[("a.mtl", mtl)], &WriteOptions::default());
    let shape: Vec<String> = text
        .lines()
        .filter(|l| !l.starts_with(['/', ' ']))
        .map(|l| l.split(' ').take(4).collect::<Vec<_>>().join(" "))
        .collect();
    assert_eq!(
        shape,
        [
            "surface red diffuse 1",
            "surface Blue_001 diffuse 0",
            "name m list",
            // No material, and an undefined one, first.
            "triangle 0 0 0",
            "triangle 0 1 0",
            "applysurf red",
            "triangle 0 0 0",
            "triangle 0 0 0",
            "applysurf Blue_001",
            "triangle 1 0 0",
            "end",
            "object m",
        ]
    );
    assert!(text.contains("surface Blue_001 diffuse 0 0 1 specular 0.5 0.5 0.5 specpow 20\n"));
    assert!(text.contains(" * Surface Blue_001 is material `Blue.001`.\n"));
    let w = warnings(&mesh);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].starts_with("m.obj:13:8: warning: material `none` is not defined"));
    assert_eq!(mesh.stats().materials, 2);
    // The surfaces arrive: the red triangle is red.
    let parsed = load_scene("out.ray", &text, &LoadOptions::default()).unwrap();
    assert_eq!(parsed.scene.world.prim_count(), 5);
}

#[test]
fn a_missing_library_is_a_warning() {
    let obj = format!("mtllib gone.mtl other.mtl\nusemtl x\n{SQUARE}f 1 2 3\n");
    let (text, mesh) = convert_with(
        &obj,
        &[("other.mtl", "newmtl y\nKd 1 1 1\n")],
        &WriteOptions::default(),
    );
    let w = warnings(&mesh);
    assert!(
        w[0].starts_with("m.obj:1:8: warning: cannot read the material library `gone.mtl`: entity not found; its materials are undefined"),
        "{w:?}"
    );
    assert!(w[1].contains("material `x` is not defined"));
    assert!(text.contains("surface y diffuse 1 1 1\n"));
    assert_eq!(primitives(&text), 1);
}

#[test]
fn a_library_name_with_spaces_is_tried_whole() {
    let obj = format!("mtllib my mats.mtl\nusemtl x\n{SQUARE}f 1 2 3\n");
    let (text, mesh) = convert_with(
        &obj,
        &[("my mats.mtl", "newmtl x\nKd 1 0 1\n")],
        &WriteOptions::default(),
    );
    assert!(mesh.warnings().is_empty(), "{:?}", warnings(&mesh));
    assert!(text.contains("applysurf x\n"));
}

#[test]
fn errors_in_a_library_point_into_it() {
    let e = convert(
        "m.obj",
        b"mtllib a.mtl\nv 0 0 0\n",
        &mut libraries(&[("lib/a.mtl", ""), ("a.mtl", "newmtl x\nKd 1 one 1\n")]),
        &WriteOptions::default(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        e.starts_with("a.mtl:2:6: error: expected a number (the green component), found `one`"),
        "{e}"
    );
}

#[test]
fn unsupported_statements_are_reported_once_each() {
    let obj = format!(
        "{SQUARE}s 1\ns off\ns 2\nl 1 2\nl 2 3\np 1\ncstype bezier\nmg 1\nfrobnicate 3\nf 1 2 3\nv 1 2 3 0.5\nv 1 2 3 1 0 0\n"
    );
    let (_, mesh) = convert_text(&obj);
    let w = warnings(&mesh);
    assert_eq!(
        w.iter()
            .map(|w| w.lines().next().unwrap())
            .collect::<Vec<_>>(),
        [
            "warning: 2 smoothing groups ignored: faces without normals are flat; first at m.obj:5:1",
            "warning: 2 `l` statements ignored: lines are not surfaces; first at m.obj:8:1",
            "m.obj:10:1: warning: `p` ignored: points are not surfaces",
            "m.obj:11:1: warning: `cstype` ignored: free-form curves and surfaces are not converted",
            "m.obj:12:1: warning: `mg` ignored: merging groups are not converted",
            "m.obj:13:1: warning: unknown OBJ statement `frobnicate` ignored",
            "m.obj:15:9: warning: vertex weight ignored (it applies to free-form geometry only)",
            "m.obj:16:1: warning: vertex colour ignored: rayshade has no per-vertex colours",
        ]
    );
}

#[test]
fn bad_faces_are_located_errors() {
    for (obj, want) in [
        (
            "v 0 0 0\nf 1 2 3\n",
            "m.obj:2:5: error: there is no vertex 2: only 1 vertex is defined before this face\n    2 | f 1 2 3\n      |     ^",
        ),
        (
            "f 1 2 3\n",
            "m.obj:1:3: error: there is no vertex 1: no vertices are defined before this face",
        ),
        (
            &format!("{SQUARE}f 1 0 3\n"),
            "m.obj:5:5: error: vertex index 0: indices start at 1 (or count back from -1)",
        ),
        (
            &format!("{SQUARE}f -5 1 2\n"),
            "m.obj:5:3: error: vertex index -5 counts back past the first vertex: only 4 vertices are defined before this face",
        ),
        (
            &format!("{SQUARE}vt 0 0\nf 1/1 2/2 3/1\n"),
            "m.obj:6:9: error: there is no texture coordinate 2: only 1 texture coordinate is defined before this face\n    6 | f 1/1 2/2 3/1\n      |         ^",
        ),
        (
            &format!("{SQUARE}vn 0 0 1\nf 1//1 2//1 3//x\n"),
            "m.obj:6:16: error: expected a normal index (a whole number), found `x`",
        ),
        (
            &format!("{SQUARE}f 1 2/ 3\n"),
            "m.obj:5:5: error: expected a face corner (v, v/vt, v//vn or v/vt/vn), found `2/`",
        ),
        (
            &format!("{SQUARE}f 1 2//\n"),
            "m.obj:5:5: error: expected a face corner",
        ),
        (
            &format!("{SQUARE}vt 0 0\nvn 0 0 1\nf 1/1/1/1 2 3\n"),
            "m.obj:7:3: error: expected a face corner (v, v/vt, v//vn or v/vt/vn), found `1/1/1/1`",
        ),
        (
            &format!("{SQUARE}f 1 2\n"),
            "m.obj:5:6: error: a face needs at least 3 corners; this one has 2",
        ),
        (
            &format!("{SQUARE}f\n"),
            "m.obj:5:2: error: a face needs at least 3 corners; this one has 0",
        ),
        (
            &format!("{SQUARE}f 1 2 99999999999999999999\n"),
            "m.obj:5:7: error: expected a vertex index (a whole number), found `99999999999999999999`",
        ),
    ] {
        let e = error(obj);
        assert!(e.starts_with(want), "{obj:?}:\n{e}\nwanted:\n{want}");
    }
}

#[test]
fn bad_numbers_are_located_errors() {
    for (obj, want) in [
        (
            "v 1 2\n",
            "m.obj:1:6: error: expected a number (the z coordinate), found the end of the line",
        ),
        (
            "v 1 2 x\n",
            "m.obj:1:7: error: expected a number (the z coordinate), found `x`",
        ),
        (
            "v 1 2 3 4 5\n",
            "m.obj:1:12: error: expected a vertex: x y z, then an optional w or r g b",
        ),
        (
            "v 1 2 3 4 5 6 7 8\n",
            "m.obj:1:17: error: unexpected `8` after a vertex",
        ),
        (
            "v 1e999 0 0\n",
            "m.obj:1:3: error: `1e999` (the x coordinate) is out of range: numbers must be finite",
        ),
        (
            "v nan 0 0\n",
            "m.obj:1:3: error: expected a number (the x coordinate), found `nan`",
        ),
        (
            "vn 0 0\n",
            "m.obj:1:7: error: expected a number (the normal's z)",
        ),
        (
            "vn 0 0 1 1\n",
            "m.obj:1:10: error: unexpected `1` at the end of `vn`",
        ),
        (
            "vt\n",
            "m.obj:1:3: error: expected a number (the u coordinate)",
        ),
        (
            "vt 0 0 0 0\n",
            "m.obj:1:10: error: unexpected `0` at the end of `vt`",
        ),
        // A continued line: `0.` and `25` are two numbers, `1.0e` a fourth.
        (
            "v 0.5 0.\\\n25 1.0e\n",
            "m.obj:2:4: error: expected a number (a vertex's weight or colour), found `1.0e`",
        ),
        (
            "usemtl\n",
            "m.obj:1:7: error: expected a material name after `usemtl`",
        ),
        (
            "mtllib\n",
            "m.obj:1:7: error: expected a file name after `mtllib`",
        ),
    ] {
        let e = error(obj);
        assert!(e.starts_with(want), "{obj:?}:\n{e}\nwanted:\n{want}");
    }
}

#[test]
fn nothing_to_convert_is_an_error() {
    assert_eq!(
        error(""),
        "error: m.obj has no faces: there is nothing to convert"
    );
    assert_eq!(
        error("# only vertices\nv 0 0 0\nl 1 1\n"),
        "error: m.obj has no faces: there is nothing to convert"
    );
    assert!(
        error("v 0 0 0\n\0f 1 1 1")
            .starts_with("m.obj:2:1: error: a NUL byte: this is not an OBJ text file")
    );
}

#[test]
fn a_texture_coordinate_face_too_large_for_its_normal_is_refused() {
    let e = error("v 0 0 0\nv 1e300 0 0\nv 0 1e300 0\nvt 0 0\nf 1/1 2/1 3/1\n");
    assert!(
        e.starts_with("m.obj:5:1: error: this face is too large for its normal"),
        "{e}"
    );
    // 1e200 across: the cross product's length overflows, not the product
    // itself (found by fuzzing: the normal came out zero).
    let (text, mesh) =
        convert_text("v 0 0 0\nv 1e300 0 0\nv 1e-300 1e-100 0\nvt 0 0\nf 1/1 2/1 3/1\n");
    assert!(
        text.contains("\ntriangleuv 0 0 0 0 -0 1 0 0 1e300 0 0 0 -0 1 0 0 "),
        "{text}"
    );
    assert_eq!(mesh.stats().triangles, 1);
    assert_eq!(primitives(&text), 1);
    // Without texture coordinates no normal is needed: rayshade gets the
    // numbers as they are.
    let (_, mesh) = convert_text("v 0 0 0\nv 1e300 0 0\nv 0 1e300 0\nf 1 2 3\n");
    assert_eq!(mesh.stats().triangles, 1);
}

#[test]
fn the_scene_option_frames_the_mesh() {
    let opts = WriteOptions {
        scene: true,
        ..WriteOptions::default()
    };
    let (text, _) = convert_with(&format!("{SQUARE}f 1 2 3 4\n"), &[], &opts);
    let parsed = load_scene("out.ray", &text, &LoadOptions::default()).unwrap();
    assert_eq!(parsed.scene.lights.len(), 1);
    assert_eq!(parsed.scene.ambient, crate::math::Color::gray(0.2));
    assert!(
        text.contains("\nlookp 0.5 0.5 0\nup 0 1 0\nfov 45\n"),
        "{text}"
    );
    assert_eq!(parsed.scene.world.prim_count(), 2);
}

#[test]
fn a_set_cancel_flag_stops_reading_and_writing() {
    use std::sync::atomic::AtomicBool;
    let cancel = Cancel::new(std::sync::Arc::new(AtomicBool::new(true)));
    let obj = format!("{SQUARE}{}", "f 1 2 3\n".repeat(70_000));
    let e = read("m.obj", obj.as_bytes(), &mut libraries(&[]), &cancel)
        .err()
        .unwrap();
    assert!(matches!(e, ObjError::Interrupted));
    let mesh = read(
        "m.obj",
        obj.as_bytes(),
        &mut libraries(&[]),
        &Cancel::default(),
    )
    .unwrap();
    let opts = WriteOptions {
        cancel,
        ..WriteOptions::default()
    };
    let e = mesh.write(&mut Vec::new(), &opts).err().unwrap();
    assert!(matches!(e, ObjError::Interrupted));
}

#[test]
fn output_needs_no_preprocessor() {
    // Names and comments carry none of what sends text through the
    // preprocessor (`#`, `//`, `__`, a backslash at a line's end).
    let obj = format!("{SQUARE}g a__b#c\nf 1 2 3\ng x//y\\z*/\nf 1 3 4\n");
    let (text, _) = convert_with(
        &obj,
        &[],
        &WriteOptions {
            name: Some("__FILE__".into()),
            ..WriteOptions::default()
        },
    );
    for bad in ["#", "//", "__", "\\\n"] {
        assert!(!text.contains(bad), "{bad:?} in\n{text}");
    }
    assert_eq!(primitives(&text), 2);
}

#[test]
fn a_mesh_too_small_for_rayshade_is_written_larger_and_scaled_back() {
    // Triangles 2e-3 across: 2e-6 in rayshade's measure, which it drops.
    let obj = "v 0 0 0\nv 0.002 0 0\nv 0.002 0.002 0\nv 0 0.002 0\nv 0.001 0.0005 0\nf 1 2 3 4\nf 1 2 5\nf 1 5 3\n";
    let (text, mesh) = convert_text(obj);
    // The smallest measures 1e-6: times 4^3, 6.4e-5 is the first above
    // twice 1e-5.
    assert_eq!(mesh.stats().scale, 8.0);
    assert_eq!((mesh.stats().triangles, mesh.stats().degenerate), (4, 0));
    assert!(
        text.contains("\ntriangle 0 0 0 0.016 0 0 0.016 0.016 0\n"),
        "{text}"
    );
    assert!(text.contains("\nend scale 0.125 0.125 0.125\n"), "{text}");
    assert!(text.contains("written 8 times larger"));
    assert!(mesh.warnings().is_empty());
    assert_eq!(primitives(&text), 4);
    // At its own size the mesh would have lost every triangle.
    let parsed = load_scene(
        "own.ray",
        "triangle 0 0 0 0.002 0 0 0.002 0.002 0\nsphere 1 0 0 0\n",
        &LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(parsed.scene.world.prim_count(), 1);
    // The scale is bounded by the mesh's largest coordinate: triangles
    // still too small are left out, and said to be.
    let obj =
        "v 0 0 0\nv 1e-30 0 0\nv 0 1e-30 0\nv 1e49 0 0\nv 1e49 1 0\nv 1e49 0 1\nf 1 2 3\nf 4 5 6\n";
    let (text, mesh) = convert_text(obj);
    assert_eq!((mesh.stats().triangles, mesh.stats().degenerate), (1, 1));
    assert_eq!(mesh.stats().scale, 8.0);
    assert!(warnings(&mesh)[0].starts_with("warning: 1 triangles left out as degenerate: they are too small for rayshade even when the mesh is scaled up by 2^3"));
    assert_eq!(primitives(&text), 1);
    // A vertex of no triangle does not bound the scale (found by fuzzing:
    // its text overflowed).
    let obj = "v 1e300 0 0\nv 0 0 0\nv 1e-3 0 0\nv 0 1e-3 0\nf 2 3 4\n";
    let (text, mesh) = convert_text(obj);
    assert_eq!(mesh.stats().scale, 8.0);
    assert!(
        text.contains("\ntriangle 0 0 0 0.008 0 0 0 0.008 0\n"),
        "{text}"
    );
    assert_eq!(primitives(&text), 1);
}

#[test]
fn the_scene_option_frames_huge_meshes_or_says_it_cannot() {
    let scene = WriteOptions {
        scene: true,
        ..WriteOptions::default()
    };
    let huge = "v 0 0 0\nv 1e300 0 0\nv 0 1e300 0\nf 1 2 3\n";
    let (text, _) = convert_with(huge, &[], &scene);
    assert_eq!(primitives(&text), 1);
    let extreme = "v -1.7e308 0 0\nv 1.7e308 0 0\nv 0 1.7e308 0\nf 1 2 3\n";
    let e = convert("m.obj", extreme.as_bytes(), &mut libraries(&[]), &scene)
        .err()
        .unwrap()
        .to_string();
    assert_eq!(
        e,
        "error: the mesh is too large for --scene to frame it (its coordinates are near the largest numbers)"
    );
}

#[test]
fn windows_line_ends_tabs_and_a_byte_order_mark() {
    let obj =
        "\u{feff}mtllib a.mtl\r\nv 0 0 0\r\nv\t1 0 0\r\nv 0 1 0 \r\nusemtl red\r\nf 1 2 3\r\n";
    let (text, mesh) = convert_with(
        obj,
        &[("a.mtl", "\u{feff}newmtl red\r\nKd 1 0 0\r\n")],
        &WriteOptions::default(),
    );
    assert!(mesh.warnings().is_empty(), "{:?}", warnings(&mesh));
    assert!(text.contains("surface red diffuse 1 0 0\n"));
    assert!(
        text.contains("applysurf red\ntriangle 0 0 0 1 0 0 0 1 0\n"),
        "{text}"
    );
    let e = error("\u{feff}v 0 0 x\r\n");
    assert!(
        e.starts_with(
            "m.obj:1:7: error: expected a number (the z coordinate), found `x`\n    1 | v 0 0 x\n"
        ),
        "{e:?}"
    );
}
