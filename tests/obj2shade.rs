//! The `obj2shade` command end to end on the meshes of tests/scenes/obj:
//! every face arrives as triangles (the command's count, and the parsed
//! output's), the output renders with `rayshade`, and bad input fails with
//! a located message and nothing written.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use rayshade::{LoadOptions, load_scene};

fn obj2shade() -> Command {
    Command::new(env!("CARGO_BIN_EXE_obj2shade"))
}

fn meshes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/obj")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-obj2shade-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Primitives in rayshade text, as this project's parser builds them.
fn primitives(text: &str) -> u64 {
    let parsed = load_scene("out.ray", text, &LoadOptions::default())
        .unwrap_or_else(|d| panic!("the output does not parse: {d}"));
    assert!(
        parsed.warnings.is_empty(),
        "the output parses with warnings: {:?}",
        parsed.warnings
    );
    parsed.scene.world.prim_count()
}

/// `scene` rendered by `rayshade` at `width` x `height`, beside it.
fn render(scene: &Path, width: u32, height: u32) -> image::RgbImage {
    let png = scene.with_extension("png");
    let o = Command::new(env!("CARGO_BIN_EXE_rayshade"))
        .args(["-q", "-R", &width.to_string(), &height.to_string(), "-O"])
        .arg(&png)
        .arg(scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    image::open(&png).unwrap().to_rgb8()
}

#[test]
fn every_face_of_the_sample_meshes_arrives_as_triangles() {
    // mesh, faces, triangles, groups, materials
    for (mesh, faces, triangles, groups, materials) in [
        ("cube.obj", 6, 12, 1, 2),
        ("quad_uv.obj", 1, 2, 1, 0),
        ("ngon.obj", 2, 10, 1, 0),
        ("negative.obj", 3, 4, 1, 0),
        ("groups.obj", 3, 3, 2, 0),
        ("materials.obj", 4, 8, 4, 4),
    ] {
        let o = obj2shade().arg(meshes().join(mesh)).output().unwrap();
        assert!(o.status.success(), "{mesh}: {}", stderr(&o));
        let err = stderr(&o);
        let plural = |n: u64, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
        let summary = format!(
            "{} in, {} out (0 degenerate left out), {}, {};",
            plural(faces, "face"),
            plural(triangles, "triangle"),
            plural(groups, "group"),
            plural(materials, "material"),
        );
        assert!(
            err.contains(&summary),
            "{mesh}: wanted {summary:?} in\n{err}"
        );
        let text = String::from_utf8(o.stdout).unwrap();
        assert_eq!(primitives(&text), triangles, "{mesh}");
        let lines = text.lines().filter(|l| l.starts_with("triangle")).count();
        assert_eq!(lines as u64, triangles, "{mesh}");
    }
}

#[test]
fn what_cannot_be_converted_is_reported() {
    let o = obj2shade()
        .arg(meshes().join("materials.obj"))
        .arg("-o")
        .arg("/dev/null")
        .output()
        .unwrap();
    assert!(o.status.success());
    let err = stderr(&o);
    for said in [
        "materials.mtl:23:1: warning: `map_Kd` ignored: texture maps are not converted",
        "materials.obj:21:1: warning: smoothing group ignored",
        "materials.obj:34:1: warning: `l` ignored: lines are not surfaces",
    ] {
        assert!(err.contains(said), "{said:?} not in\n{err}");
    }
    let o = obj2shade()
        .arg(meshes().join("groups.obj"))
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(
        err.contains("groups.obj:4:8: warning: cannot read the material library `missing.mtl`"),
        "{err}"
    );
    assert!(
        err.contains("    4 | mtllib missing.mtl\n      |        ^^^^^^^^^^^\n"),
        "{err}"
    );
    // -q keeps it quiet.
    let o = obj2shade()
        .arg("-q")
        .arg(meshes().join("groups.obj"))
        .output()
        .unwrap();
    assert!(o.status.success() && o.stderr.is_empty(), "{}", stderr(&o));
}

#[test]
fn the_converted_cube_renders() {
    let dir = scratch("render");
    let scene = dir.join("cube.ray");
    let o = obj2shade()
        .args(["-q", "--scene"])
        .arg(meshes().join("cube.obj"))
        .arg("-o")
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let img = render(&scene, 40, 40);
    // The red front face in the lower left of the middle, the white top
    // above it, the background in the corner.
    let front = img.get_pixel(15, 25);
    assert!(front[0] > 2 * front[1] && front[0] > 40, "front {front:?}");
    let top = img.get_pixel(20, 9);
    assert!(
        top[0] > 100 && top[0] == top[1] && top[1] == top[2],
        "top {top:?}"
    );
    assert_eq!(img.get_pixel(0, 0).0, [0, 0, 0]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn standard_input_finds_libraries_in_the_current_folder() {
    for args in [&[][..], &["-"][..]] {
        let mut child = obj2shade()
            .args(args)
            .current_dir(meshes())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let cube = std::fs::read(meshes().join("cube.obj")).unwrap();
        child.stdin.take().unwrap().write_all(&cube).unwrap();
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let text = String::from_utf8(o.stdout.clone()).unwrap();
        assert!(
            text.contains("\nsurface red ambient 0.1 0 0 diffuse 0.8 0.1 0.1"),
            "{text}"
        );
        // No file name: the mesh is called `mesh`.
        assert!(text.ends_with("\nend\nobject mesh\n"), "{text}");
        assert!(stderr(&o).contains("obj2shade: -: 6 faces in, 12 triangles out"));
        assert_eq!(primitives(&text), 12);
    }
}

#[test]
fn groups_can_be_included_and_instanced_by_name() {
    let dir = scratch("include");
    let parts = dir.join("parts.ray");
    let o = obj2shade()
        .args(["-q", "--no-instance", "--name", "pair"])
        .arg(meshes().join("groups.obj"))
        .arg("-o")
        .arg(&parts)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let scene = dir.join("scene.ray");
    std::fs::write(
        &scene,
        "#include \"parts.ray\"\nobject left translate 0 0 5\nobject pair\nobject right\n",
    )
    .unwrap();
    let text = std::fs::read_to_string(&scene).unwrap();
    let parsed = load_scene(scene.to_str().unwrap(), &text, &LoadOptions::default()).unwrap();
    assert_eq!(parsed.scene.world.prim_count(), 2 + 3 + 1);
    let o = Command::new(env!("CARGO_BIN_EXE_rayshade"))
        .args(["-q", "-R", "8", "8", "-O"])
        .arg(dir.join("scene.png"))
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_is_located_and_nothing_is_written() {
    let dir = scratch("bad");
    let out = dir.join("out.ray");
    std::fs::write(&out, "the earlier output\n").unwrap();
    for (obj, want) in [
        (
            "v 0 0 0\nv 1 0 0\nf 1 2 3\n",
            "bad.obj:3:7: error: there is no vertex 3: only 2 vertices are defined before this face\n    3 | f 1 2 3\n      |       ^\n",
        ),
        (
            "v 0 0 0\nv 1 0 O.5\n",
            "bad.obj:2:7: error: expected a number (the z coordinate), found `O.5`\n    2 | v 1 0 O.5\n      |       ^^^\n",
        ),
        // Cut short in the middle of a face.
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2",
            "bad.obj:4:6: error: a face needs at least 3 corners; this one has 2\n",
        ),
        (
            "v 0 0 0\nf 1 1 0\n",
            "bad.obj:2:7: error: vertex index 0: indices start at 1 (or count back from -1)\n",
        ),
        ("# nothing\n", "obj2shade: error: "),
    ] {
        let bad = dir.join("bad.obj");
        std::fs::write(&bad, obj).unwrap();
        for to_file in [false, true] {
            let mut cmd = obj2shade();
            cmd.current_dir(&dir).arg("bad.obj");
            if to_file {
                cmd.arg("-o").arg(&out);
            }
            let o = cmd.output().unwrap();
            assert_eq!(o.status.code(), Some(1), "{obj:?}: {}", stderr(&o));
            assert!(o.stdout.is_empty(), "{obj:?}: output on standard output");
            let err = stderr(&o);
            assert!(err.starts_with("obj2shade: "), "{err}");
            assert!(err.contains(want), "{obj:?}: wanted\n{want}\nin\n{err}");
        }
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            "the earlier output\n"
        );
    }
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left.len(), 2, "temporary files left: {left:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_output_file_is_written_whole_and_never_over_an_input() {
    let dir = scratch("output");
    let obj = dir.join("m.obj");
    std::fs::copy(meshes().join("cube.obj"), &obj).unwrap();
    std::fs::copy(meshes().join("cube.mtl"), dir.join("cube.mtl")).unwrap();
    for target in ["m.obj", "cube.mtl", "./m.obj"] {
        let o = obj2shade()
            .current_dir(&dir)
            .args(["m.obj", "-o", target])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{target}: {}", stderr(&o));
        assert!(stderr(&o).contains("refusing to write"), "{}", stderr(&o));
    }
    assert_eq!(
        std::fs::read(&obj).unwrap(),
        std::fs::read(meshes().join("cube.obj")).unwrap()
    );
    let o = obj2shade()
        .current_dir(&dir)
        .args(["m.obj", "-o", "m.ray"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("wrote m.ray"));
    let text = std::fs::read_to_string(dir.join("m.ray")).unwrap();
    assert_eq!(primitives(&text), 12);
    // A folder that does not exist: the output cannot be written.
    let o = obj2shade()
        .current_dir(&dir)
        .args(["m.obj", "-o", "no/such/folder/m.ray"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn command_line_mistakes_are_usage_errors() {
    let o = obj2shade().arg("--bogus").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = obj2shade().args(["--grid", "0", "x.obj"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = obj2shade().arg("/no/such/mesh.obj").output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).starts_with("obj2shade: cannot read /no/such/mesh.obj: "),
        "{}",
        stderr(&o)
    );
    let o = obj2shade().arg("--help").output().unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("--scene"));
}

/// README's OBJ example, `obj2shade --scene examples/knot.obj`: its 2,160
/// quads arrive as 4,320 triangles in two groups with two materials, and
/// the scene renders with both materials showing.
#[test]
fn the_example_knot_converts_and_renders() {
    let dir = scratch("knot");
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/knot.obj");
    let scene = dir.join("knot.ray");
    let o = obj2shade()
        .arg("--scene")
        .arg(&mesh)
        .arg("-o")
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(
            "2160 faces in, 4320 triangles out (0 degenerate left out), 2 groups, 2 materials"
        ),
        "{}",
        stderr(&o)
    );
    assert_eq!(primitives(&std::fs::read_to_string(&scene).unwrap()), 4320);
    let img = render(&scene, 48, 36);
    let (copper, jade) = img.pixels().fold((0, 0), |(c, j), p| {
        let [r, g, b] = p.0;
        (
            c + usize::from(r > g + 30 && r > b + 30),
            j + usize::from(g > r + 30),
        )
    });
    assert!(copper > 50 && jade > 50, "copper {copper}, jade {jade}");
    std::fs::remove_dir_all(&dir).ok();
}
