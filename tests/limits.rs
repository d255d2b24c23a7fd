//! Absurd values and sizes: the command must refuse them with a clear
//! message, or cope with them in bounded time and memory — never panic,
//! overflow its stack, hang or take the machine's memory.
//!
//! Every run here is bounded: a 4 GB address-space limit (`ulimit -v`) and
//! a wall-clock deadline after which the process is killed and the test
//! fails. The tests marked `//! lead (each says which); they pass once the problem is fixed.

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-limits-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

struct Run {
    /// None when killed at the deadline.
    code: Option<i32>,
    stderr: String,
    elapsed: Duration,
    /// Whether out.png was left in the folder.
    wrote_image: bool,
}

/// Renders `scene` (as scene.ray in a fresh folder) with `args` to out.png,
/// under a 4 GB memory limit, killing it after `deadline`.
fn run(tag: &str, scene: &str, args: &[&str], deadline: Duration) -> Run {
    let dir = scratch(tag);
    std::fs::write(dir.join("scene.ray"), scene).unwrap();
    let mut child = Command::new("sh")
        .current_dir(&dir)
        .arg("-c")
        .arg("ulimit -v 4000000; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_rayshade"))
        .args(args)
        .args(["-O", "out.png", "scene.ray"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read stderr on a thread so a chatty child cannot block on a full pipe.
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = pipe.read_to_end(&mut s);
        String::from_utf8_lossy(&s).into_owned()
    });
    let start = Instant::now();
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status.code().unwrap_or(-1));
        }
        if start.elapsed() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let elapsed = start.elapsed();
    let stderr = reader.join().unwrap();
    let wrote_image = dir.join("out.png").exists();
    let _ = std::fs::remove_dir_all(&dir);
    Run {
        code,
        stderr,
        elapsed,
        wrote_image,
    }
}

const SHORT: Duration = Duration::from_secs(20);

/// A clean refusal: the given exit status, every string of `expect` in the
/// message, no panic, no image.
fn assert_refused(r: &Run, code: i32, expect: &[&str]) {
    assert_eq!(
        r.code,
        Some(code),
        "expected exit status {code} (None = killed after {:?}):\n{}",
        r.elapsed,
        r.stderr
    );
    assert!(
        !r.stderr.contains("panicked") && !r.stderr.contains("overflowed"),
        "crashed:\n{}",
        r.stderr
    );
    for e in expect {
        assert!(r.stderr.contains(e), "expected `{e}` in:\n{}", r.stderr);
    }
    assert!(!r.wrote_image, "an image was written");
}

/// A successful render in bounded time, without a crash.
fn assert_rendered(r: &Run) {
    assert_eq!(
        r.code,
        Some(0),
        "expected success (None = killed after {:?}):\n{}",
        r.elapsed,
        r.stderr
    );
    assert!(r.wrote_image, "no image written");
}

// ---- limits already enforced ----

#[test]
fn huge_screen_is_refused_before_allocating() {
    let r = run(
        "screen",
        "screen 100000 100000\nsphere 1 0 0 0\n",
        &[],
        SHORT,
    );
    // In the scene: a scene error that names the line.
    assert_refused(
        &r,
        1,
        &[
            "scene.ray:1:8",
            "100000 x 100000",
            "at most",
            "50 bytes a pixel",
        ],
    );
    let r = run(
        "screen-cli",
        "sphere 1 0 0 0\n",
        &["-R", "100000", "100000"],
        SHORT,
    );
    assert_refused(&r, 2, &["100000 x 100000"]);
    let r = run("screen-zero", "screen 0 0\nsphere 1 0 0 0\n", &[], SHORT);
    assert!(matches!(r.code, Some(1 | 2)), "{}", r.stderr);
    assert!(
        !r.stderr.contains("panicked") && !r.wrote_image,
        "{}",
        r.stderr
    );
}

#[test]
fn thousand_samples_per_pixel_are_refused() {
    let r = run(
        "sample",
        "screen 8 8\nsample 1000\nsphere 1 0 0 0\n",
        &[],
        SHORT,
    );
    assert_refused(&r, 2, &["1000 x 1000 samples", "at most 8"]);
    let r = run(
        "sample-cli",
        "sphere 1 0 0 0\n",
        &["-R", "8", "8", "-S", "1000"],
        SHORT,
    );
    assert_refused(&r, 2, &["at most 8"]);
}

#[test]
fn huge_grid_counts_cost_nothing() {
    // The grid's voxel counts are a hint; the hierarchy ignores them, so
    // 10^15 voxels take no memory.
    let r = run(
        "grid",
        "screen 8 8\ngrid 100000 100000 100000\nsphere 1 0 0 0\nend\n",
        &["-q"],
        SHORT,
    );
    assert_rendered(&r);
    let r = run(
        "grid-zero",
        "screen 8 8\ngrid 0 1 1\nsphere 1 0 0 0\nend\n",
        &[],
        SHORT,
    );
    assert_refused(&r, 1, &["scene.ray:2:6", "invalid grid"]);
    let r = run(
        "grid-i32",
        "screen 8 8\ngrid 1e12 1 1\nsphere 1 0 0 0\nend\n",
        &[],
        SHORT,
    );
    assert_refused(&r, 1, &["scene.ray:2:6", "too large"]);
}

#[test]
fn area_light_with_ten_billion_samples_is_refused() {
    let r = run(
        "area",
        "screen 8 8\nlight 1 area 0 0 10 1 0 0 100000 0 1 0 100000\nsphere 1 0 0 0\n",
        &[],
        SHORT,
    );
    assert_refused(
        &r,
        1,
        &["scene.ray:2:9", "100000 x 100000 samples", "too many"],
    );
}

#[test]
fn a_billion_frames_are_refused() {
    let r = run(
        "frames",
        "screen 4 4\nframes 1000000000\nsphere 1 0 0 0\n",
        &[],
        SHORT,
    );
    assert_refused(&r, 2, &["1000000000 frames", "1 to"]);
}

#[test]
fn ten_thousand_nested_parentheses() {
    let n = 10_000;
    let expr = format!("{}1{}", "(".repeat(n), ")".repeat(n));
    let r = run(
        "paren",
        &format!("screen 8 8\nsphere {expr} 0 0 0\n"),
        &[],
        SHORT,
    );
    assert_refused(&r, 1, &["scene.ray:2:", "nested too deeply"]);
    // The same in a transformation (an animated expression).
    let r = run(
        "paren-anim",
        &format!("screen 8 8\nsphere 1 0 0 0 translate {expr} 0 0\n"),
        &[],
        SHORT,
    );
    assert_refused(&r, 1, &["scene.ray:2:", "nested too deeply"]);
    // And in a preprocessor conditional.
    let r = run(
        "paren-cpp",
        &format!("#if {expr}\nscreen 8 8\n#endif\nsphere 1 0 0 0\n"),
        &[],
        SHORT,
    );
    assert_refused(&r, 1, &["scene.ray:1:", "nested too deeply"]);
    // A long chain of unary minus signs nests too.
    let r = run(
        "minus",
        &format!("screen 8 8\nsphere ({}1) 0 0 0\n", "-".repeat(n)),
        &[],
        SHORT,
    );
    assert_refused(&r, 1, &["scene.ray:2:", "nested too deeply"]);
}

#[test]
fn lists_nested_a_hundred_deep_are_refused() {
    let n = 100;
    let scene = format!(
        "screen 8 8\n{}sphere 1 0 0 0\n{}",
        "list\n".repeat(n),
        "end\n".repeat(n)
    );
    let r = run("nest100", &scene, &[], SHORT);
    assert_refused(&r, 1, &["nested", "at most"]);
}

#[test]
fn polygon_with_a_hundred_thousand_vertices() {
    let n = 100_000;
    let mut scene = String::from("screen 16 16\npoly");
    for i in 0..n {
        let a = i as f64 * std::f64::consts::TAU / n as f64;
        scene.push_str(&format!(" {:.7} {:.7} 0", 2.0 * a.cos(), 2.0 * a.sin()));
    }
    scene.push('\n');
    let r = run("poly", &scene, &["-q"], SHORT);
    assert_rendered(&r);
}

#[test]
fn blob_with_ten_thousand_balls() {
    let mut scene = String::from("screen 16 16\nblob 0.5");
    for i in 0..10_000 {
        let f = i as f64 / 10_000.0;
        scene.push_str(&format!(" 1 0.1 {f:.5} {:.5} 0", 1.0 - f));
    }
    scene.push('\n');
    let r = run("blob10k", &scene, &["-q"], SHORT);
    assert_rendered(&r);
}

#[test]
fn constant_nan_outside_transformations_is_refused() {
    let r = run("sqrt", "screen 8 8\nsphere (sqrt(-1)) 0 0 0\n", &[], SHORT);
    assert_refused(&r, 1, &["scene.ray:2:8", "not a finite number"]);
    let r = run(
        "eyep-nan",
        "screen 8 8\neyep (sqrt(-1)) 0 0\nsphere 1 0 0 0\n",
        &[],
        SHORT,
    );
    assert_refused(&r, 1, &["scene.ray:2:6", "not a finite number"]);
    let r = run(
        "scale-inf",
        "screen 8 8\nsphere 1 0 0 0 scale (1/0) 1 1\n",
        &[],
        SHORT,
    );
    // The culprit is the expression itself, after `scale`.
    assert_refused(&r, 1, &["scene.ray:2:22", "not a finite number"]);
}

#[test]
fn degenerate_cameras_are_refused() {
    let r = run(
        "eye-look",
        "screen 8 8\neyep 0 0 0\nlookp 0 0 0\nsphere 1 0 0 0\n",
        &[],
        SHORT,
    );
    assert_refused(&r, 2, &["eye point and the look point are the same"]);
    let r = run(
        "up",
        "screen 8 8\neyep 0 -10 0\nlookp 0 0 0\nup 0 1 0\nsphere 1 0 0 0\n",
        &[],
        SHORT,
    );
    assert_refused(&r, 2, &["view and up directions"]);
}

#[test]
fn huge_area_light_within_the_limit_renders() {
    // 1024 x 1024 = 2^20 cells is the most accepted; at 8x8 it took 0.7 s
    // (13 s with a shadow cache allocated per light per rayon job: reported).
    let r = run(
        "area-max",
        "screen 8 8\nlight 1 area 0 0 10 1 0 0 1024 0 1 0 1024\nsphere 1 0 0 0\n",
        &["-q"],
        Duration::from_secs(60),
    );
    assert_rendered(&r);
}

// ---- problems this suite found and reported to the lead ----
//
// Those without `// tests; the "Reported:" text says what went wrong before.

/// Reported: the parser recurses once per open `list` (parser.rs
/// `aggregate` -> `trans_text_obj` -> `object` -> `aggregate`) and only
/// checks MAX_MODEL_DEPTH in `finish`, after the whole tree is built; from
/// about 2,000 levels the main thread's stack overflows (SIGABRT, no
/// message). It should stop at the first level past the limit, naming it.
#[test]
fn ten_thousand_nested_lists() {
    let n = 10_000;
    let closed = format!(
        "screen 8 8\n{}sphere 1 0 0 0\n{}",
        "list\n".repeat(n),
        "end\n".repeat(n)
    );
    let r = run("nest10k", &closed, &[], SHORT);
    assert_refused(&r, 1, &["scene.ray:", "nested"]);
    let unclosed = format!("screen 8 8\n{}sphere 1 0 0 0\n", "list\n".repeat(n));
    let r = run("nest10k-open", &unclosed, &[], SHORT);
    assert_refused(&r, 1, &["scene.ray:"]);
}

/// Reported: a chain of named objects, each a list holding an instance of
/// the previous one, is never depth-checked when defined; dropping the
/// parser's object table at the end of `finish` (parser.rs) recurses
/// through the whole chain and overflows the stack (100,000 links), used
/// or not. The depth of a named object should be checked at `name`.
#[test]
fn long_chain_of_named_objects() {
    let n = 100_000;
    let mut scene = String::from("screen 8 8\nname a0 sphere 1 0 0 0\n");
    for i in 1..n {
        scene.push_str(&format!("name a{i} list object a{} end\n", i - 1));
    }
    // Unused, it may be refused at its definition or accepted, but it must
    // not crash.
    let r = run(
        "chain-unused",
        &format!("{scene}sphere 1 0 0 0\n"),
        &["-q"],
        SHORT,
    );
    assert!(
        matches!(r.code, Some(0 | 1)),
        "crashed or hung ({:?}):\n{}",
        r.elapsed,
        r.stderr
    );
    assert!(
        !r.stderr.contains("panicked") && !r.stderr.contains("overflowed"),
        "{}",
        r.stderr
    );
    // Used, it is far deeper than MAX_MODEL_DEPTH.
    let r = run(
        "chain-used",
        &format!("{scene}object a{}\n", n - 1),
        &[],
        SHORT,
    );
    assert_refused(&r, 1, &["scene.ray:", "nested"]);
}

/// Reported: `union` with N operands folds into a chain N deep
/// (parser.rs `aggregate`), so a million operands overflow the stack in
/// `Object::depth` (object/mod.rs, csg.rs) or, inside `name`, when the
/// chain is dropped. (Even 33 operands exceed MAX_MODEL_DEPTH; see
/// `csg_with_forty_operands`.)
#[test]
fn csg_with_a_million_operands() {
    let body = "sphere 1 0 0 0\n".repeat(1_000_000);
    let r = run(
        "csg1m",
        &// One pixel: every ray through a union of coincident balls meets all
        // of them, which is slow but not a fault.
        format!("screen 1 1\nunion\n{body}end\n"),
        &[],
        SHORT,
    );
    assert!(
        matches!(r.code, Some(0 | 1)),
        "crashed or hung ({:?}):\n{}",
        r.elapsed,
        r.stderr
    );
    assert!(
        !r.stderr.contains("panicked") && !r.stderr.contains("overflowed"),
        "{}",
        r.stderr
    );
    let r = run(
        "csg1m-named",
        &format!("screen 8 8\nname u union\n{body}end\nsphere 1 0 0 0\n"),
        &[],
        SHORT,
    );
    assert!(
        matches!(r.code, Some(0 | 1)),
        "crashed or hung ({:?}):\n{}",
        r.elapsed,
        r.stderr
    );
    assert!(
        !r.stderr.contains("panicked") && !r.stderr.contains("overflowed"),
        "{}",
        r.stderr
    );
}

/// Reported: more than two CSG operands (this program's extension) fold
/// into a left-deep chain whose depth counts against MAX_MODEL_DEPTH = 32,
/// so an ordinary `union` of 40 spheres is refused with "objects are
/// nested 41 deep" (and no location). Union and intersection could be
/// folded as a balanced tree, difference as a - (b + c + ...), or the fold
/// not counted as nesting.
#[test]
fn csg_with_forty_operands() {
    let body: String = (0..40)
        .map(|i| format!("sphere 0.2 {} 0 0\n", i as f64 * 0.1 - 2.0))
        .collect();
    let r = run(
        "csg40",
        &// One pixel: every ray through a union of coincident balls meets all
        // of them, which is slow but not a fault.
        format!("screen 1 1\nunion\n{body}end\n"),
        &["-q"],
        SHORT,
    );
    assert_rendered(&r);
}

/// Reported: `maxdepth` has no upper bound, and shading recurses once per
/// bounce (shade/mod.rs `shade_ray` <-> `shade`) on rayon's worker threads;
/// between two facing mirrors with `cutoff 0` the worker's stack overflows
/// at about 1,000-2,000 bounces (SIGABRT, no message). Either refuse or
/// clamp absurd depths in settings or give the workers a stack to match.
#[test]
fn hall_of_mirrors_with_huge_maxdepth() {
    let scene = "screen 8 8\nmaxdepth 100000\ncutoff 0\nsurface m specular 1 1 1 reflect 1\n\
                 eyep 0 0 0\nlookp 0 1 0\nplane m 0 1 0 0 -1 0\nplane m 0 -1 0 0 1 0\n";
    let r = run("mirrors", scene, &["-q"], SHORT);
    assert!(
        matches!(r.code, Some(0..=2)),
        "crashed or hung ({:?}):\n{}",
        r.elapsed,
        r.stderr
    );
    assert!(
        !r.stderr.contains("overflowed") && !r.stderr.contains("panicked"),
        "{}",
        r.stderr
    );
}

/// Reported: noise textures loop once per octave with no bound
/// (texture/noise.rs `octave_count`, texture/windy.rs), so `octaves` of
/// 10^9 keeps an 8x8 render busy for hours. Past ~60 octaves the
/// frequency lambda^k leaves the noise lattice's precision anyway; refuse or
/// clamp absurd counts when the texture is built, naming the line.
#[test]
fn noise_with_a_billion_octaves() {
    for (tag, tex) in [
        ("fbm", "fbm 0 1 .5 2 1000000000 0"),
        ("cloud", "cloud 1 .5 2 1000000000 0 0 1"),
        ("sky", "sky 1 .5 2 1000000000 0 0"),
        ("windy", "windy 1 1 1 1 1000000000 1 1 0"),
    ] {
        let r = run(
            tag,
            &format!("screen 8 8\nsphere 1 0 0 0 texture {tex}\n"),
            &["-q"],
            SHORT,
        );
        assert!(
            r.code.is_some(),
            "{tag}: still running after {:?}",
            r.elapsed
        );
        assert!(matches!(r.code, Some(0 | 1)), "{tag}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{tag}: {}", r.stderr);
    }
}

/// Reported: a blob's balls are all tested by every ray with no
/// acceleration, so a million balls cost ~0.15 s per pixel (16x16: about
/// 40 s; the default 512x512: hours). Parsing it is fast. Suggest refusing
/// more balls than can be rendered in reasonable time (or a warning).
#[test]
fn blob_with_a_million_balls() {
    let mut scene = String::with_capacity(40_000_000);
    scene.push_str("screen 16 16\nblob 0.5");
    for i in 0..1_000_000u32 {
        let f = (i % 1000) as f64 / 1000.0;
        let g = (i / 1000) as f64 / 1000.0;
        scene.push_str(&format!(" 1 0.1 {f:.3} {g:.3} 0"));
    }
    scene.push('\n');
    let r = run("blob1m", &scene, &["-q"], SHORT);
    assert!(r.code.is_some(), "still running after {:?}", r.elapsed);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    assert_refused(&r, 1, &["scene.ray:2:1", "blob of more than"]);
}

/// Reported: a transformation that is not finite at some instant renders
/// silently: `translate (1/(time - 0)) 0 0` at time 0 moves the sphere to
/// infinity and the picture is black, with no word; constant ones
/// (`translate (sqrt(-1)) 0 0`) are not refused at parse time either, unlike
/// every other expression. parser.rs `anim_expr`/`transforms` do not check
/// constant values, and scene/xform.rs `Xform::at` checks only the
/// determinant (math.rs `Matrix::inverse`), not the translation. Expected:
/// constants refused like `sphere (sqrt(-1)) ...`, animated ones a warning
/// naming the line (or an error) — never a panic or a silent black picture.
#[test]
fn non_finite_transformations_are_reported() {
    for (tag, scene) in [
        (
            "inv-time",
            "screen 8 8\nsphere 1 0 0 0 translate (1/(time - 0)) 0 0\n",
        ),
        (
            "sqrt-time",
            "screen 8 8\nsphere 1 0 0 0 translate (sqrt(time - 1)) 0 0\n",
        ),
        (
            "sqrt-rotate",
            "screen 8 8\nsphere 1 0 0 0 rotate 0 0 1 (sqrt(time - 1))\n",
        ),
        (
            "sqrt-transform",
            "screen 8 8\nsphere 1 0 0 0 transform (sqrt(time - 1)) 0 0 0 1 0 0 0 1\n",
        ),
        (
            "const-nan",
            "screen 8 8\nsphere 1 0 0 0 translate (sqrt(-1)) 0 0\n",
        ),
        (
            "const-inf",
            "screen 8 8\nsphere 1 0 0 0 translate (1/0) 0 0\n",
        ),
        (
            "texture-nan",
            "screen 8 8\nsphere 1 0 0 0 texture marble translate (sqrt(-1)) 0 0\n",
        ),
    ] {
        let r = run(tag, scene, &[], SHORT);
        assert!(!r.stderr.contains("panicked"), "{tag}: {}", r.stderr);
        assert!(r.code.is_some(), "{tag}: hung");
        assert!(
            r.stderr.contains("scene.ray:2:"),
            "{tag}: exit {:?}, no diagnostic naming the line:\n{}",
            r.code,
            r.stderr
        );
    }
}

#[test]
fn unusual_characters_give_clean_errors() {
    for (tag, scene) in [
        (
            "multibyte",
            "sphere 1 0 0 0 /* ééééé */ box é\n".to_string(),
        ),
        (
            "wide-before-error",
            format!("/*{}*/ sphere eyep\n", "日本".repeat(200)),
        ),
        (
            "wide-after-error",
            format!("sphere 1 0 0 0 {}\n", "日".repeat(500)),
        ),
        ("nul", "sphere 1 0 0 0\0 box\n".to_string()),
        (
            "long-name",
            format!("sphere {} 1 0 0 0\n", "a".repeat(100_000)),
        ),
        (
            "long-number",
            format!("sphere {} 0 0 0\n", "9".repeat(100_000)),
        ),
    ] {
        let r = run(tag, &scene, &[], SHORT);
        assert_refused(&r, 1, &["scene.ray:1:"]);
    }
    // A UTF-8 byte-order mark before the first line is skipped.
    let r = run("bom", "\u{feff}sphere 1 0 0 0\n", &["-q"], SHORT);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
}

/// Reported: command-line values that make no sense are accepted and give
/// a black, white or odd picture with exit status 0, where rayshade's
/// settings errors are exit status 2 (README): gamma 0, negative or NaN
/// (`-G`; all black / all white), a NaN eye separation (`-E nan -l`; black),
/// 0 or negative samples (`-S 0`), a NaN crop window (`-X nan 1 0 1`), and
/// a start frame whose frame numbers overflow (`-A 2147483647 -N 2` writes
/// `out.18446744071562067968.png`: main.rs `settings.start_frame + f` wraps).
/// (render/settings.rs `RenderSettings::resolve`, main.rs.) Also
/// `--threads 100000` spends its time starting threads (5,000 threads take
/// 25 s for an 8x8 picture; 100,000 run out of memory or pids) instead of
/// being refused or capped (main.rs thread pool).
#[test]
fn absurd_command_line_values_are_refused() {
    let scene = "screen 8 8\nsphere 1 0 0 0\n";
    for args in [
        &["-G", "0"][..],
        &["-G", "-1"],
        &["-G", "nan"],
        &["-G", "inf"],
        &["-E", "nan", "-l"],
        &["-X", "nan", "1", "0", "1"],
        &["-A", "2147483647", "-N", "2"],
        &["--threads", "100000"],
    ] {
        let r = run("cli", scene, args, SHORT);
        assert_eq!(
            r.code,
            Some(2),
            "{args:?}: expected exit status 2 (None = killed after {:?}):\n{}",
            r.elapsed,
            r.stderr
        );
        assert!(!r.stderr.contains("panicked"), "{args:?}: {}", r.stderr);
    }
}

/// Reported: the shadow cache (shade/cache.rs `ShadowCache::new`, made per
/// rayon job in render/mod.rs `worker`) allocates a slot per light cell for
/// every job, so four area lights of 1024 x 1024 cells (each within the
/// per-light limit) ask for 5.2 GB at once and the process aborts
/// ("memory allocation of 5234491392 bytes failed", SIGABRT); one such light
/// takes 2.6 GB and 11 s for an 8x8 picture (0.7 s before the cache). The
/// number of light cells should be limited for the whole scene, or the
/// cache sized so it does not grow with them.
#[test]
fn four_maximal_area_lights() {
    let light = "light 1 area 0 0 10 1 0 0 1024 0 1 0 1024\n";
    let scene = format!("screen 8 8\n{}sphere 1 0 0 0\n", light.repeat(4));
    let r = run("area-4", &scene, &["-q"], Duration::from_secs(60));
    assert!(
        matches!(r.code, Some(0 | 1)),
        "crashed or hung ({:?}):\n{}",
        r.elapsed,
        r.stderr
    );
    assert!(!r.stderr.contains("memory allocation"), "{}", r.stderr);
    if r.code == Some(1) {
        assert!(
            r.stderr.contains("scene.ray:"),
            "a refusal must name the line:\n{}",
            r.stderr
        );
    }
}

#[test]
fn zero_samples_in_a_scene_are_refused_at_their_line() {
    let r = run("sample0", "sample 0\nsphere 1 0 0 0\n", &[], SHORT);
    assert_refused(&r, 1, &["scene.ray:1:8", "at least 1"]);
}

#[test]
fn non_finite_thresholds_are_refused() {
    for args in [
        &["-T", "nan", "nan", "nan"][..],
        &["-T", "1", "inf", "1"],
        &["-C", "nan"],
    ] {
        let r = run("nan-opts", "sphere 1 0 0 0\n", args, SHORT);
        assert_refused(&r, 2, &["finite"]);
    }
}

#[test]
fn an_unwritable_report_is_a_usage_error() {
    let r = run(
        "report",
        "sphere 1 0 0 0\n",
        &["-V", "/nonexistent/x"],
        SHORT,
    );
    assert_refused(&r, 2, &["cannot create the report /nonexistent/x"]);
}

#[test]
fn rle_sizes_are_checked_before_rendering() {
    let r = run(
        "rle-wide",
        "sphere 1 0 0 0\n",
        &["-R", "40000", "2", "--format", "rle"],
        SHORT,
    );
    assert_refused(&r, 2, &["RLE images must be 1 to 32767 pixels a side"]);
    assert!(r.elapsed < Duration::from_secs(2), "{:?}", r.elapsed);
}

#[test]
fn a_hundred_megabyte_name_is_cut_in_the_message() {
    let name = "n".repeat(100 << 20);
    let r = run("long-name", &format!("sphere {name} 1 0 0 0\n"), &[], SHORT);
    assert_refused(&r, 1, &["undefined surface `nnn"]);
    assert!(r.stderr.len() < 2000, "{} bytes of message", r.stderr.len());
}
