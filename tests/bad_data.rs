//! Corrupt data files named by a scene (height fields, colormaps, image
//! textures): the `rayshade` command must stop with an error that names the
//! file and says what is wrong with it, exit with status 1 (the scene could
//! not be read), never panic, and leave no output file behind.
//!
//! Each test builds its files in a scratch folder and runs the command there,
//! since rayshade resolves data file names from the working folder.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use rayshade::image::{Format, Picture, WriteOptions, write_picture};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rayshade"))
}

fn scratch(tag: &str) -> PathBuf {
    // Tests run in parallel and several make the same kind of file: a
    // counter keeps their folders apart.
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!(
        "rayshade-bad-data-{tag}-{}-{n}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Files in `dir` other than those the test made.
fn extra_files(dir: &Path, made: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !made.contains(&n.as_str()))
        .collect();
    v.sort();
    v
}

/// Writes `files` and the scene `scene.ray` into a fresh folder, renders it
/// to out.png there, and checks the failure is clean and the message holds
/// every string of `expect` (case-insensitive: the problem's wording may come
/// from a decoder library, but the file name must be there).
fn check_fails(tag: &str, scene: &str, files: &[(&str, Vec<u8>)], expect: &[&str]) -> String {
    let dir = scratch(tag);
    for (name, bytes) in files {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    std::fs::write(dir.join("scene.ray"), scene).unwrap();
    let o = bin()
        .current_dir(&dir)
        .args(["-R", "8", "8", "-O", "out.png", "scene.ray"])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{tag}: expected exit status 1, got {:?}:\n{err}",
        o.status
    );
    assert!(!err.contains("panicked"), "{tag} panicked:\n{err}");
    let lower = err.to_lowercase();
    for e in expect {
        assert!(
            lower.contains(&e.to_lowercase()),
            "{tag}: expected `{e}` in:\n{err}"
        );
    }
    // The error points at the scene line that named the file.
    assert!(
        err.contains("scene.ray:"),
        "{tag}: no scene location in:\n{err}"
    );
    let mut made: Vec<&str> = files.iter().map(|(n, _)| *n).collect();
    made.push("scene.ray");
    let extra = extra_files(&dir, &made);
    assert!(extra.is_empty(), "{tag} left files behind: {extra:?}");
    let _ = std::fs::remove_dir_all(&dir);
    err
}

// ---- height fields: little-endian i32 size, then size*size f32 ----

fn hf_bytes(size: i32, values: &[f32]) -> Vec<u8> {
    let mut b = size.to_le_bytes().to_vec();
    for v in values {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

const HF_SCENE: &str = "heightfield hf.hf\n";

#[test]
fn height_field_truncated() {
    // A 10x10 grid needs 400 bytes of altitudes; only 50 values (200 bytes).
    let err = check_fails(
        "hf-truncated",
        HF_SCENE,
        &[("hf.hf", hf_bytes(10, &[0.5; 50]))],
        &["hf.hf", "not enough height field data", "10x10"],
    );
    assert!(err.contains("scene.ray:1:1"), "{err}");
}

#[test]
fn height_field_empty_and_short_header() {
    check_fails(
        "hf-empty",
        HF_SCENE,
        &[("hf.hf", Vec::new())],
        &["hf.hf", "size"],
    );
    check_fails(
        "hf-short-head",
        HF_SCENE,
        &[("hf.hf", vec![2, 0])],
        &["hf.hf", "size"],
    );
}

#[test]
fn height_field_bad_sizes() {
    check_fails(
        "hf-size1",
        HF_SCENE,
        &[("hf.hf", hf_bytes(1, &[0.0]))],
        &["hf.hf", "invalid size 1"],
    );
    check_fails(
        "hf-negative",
        HF_SCENE,
        &[("hf.hf", hf_bytes(-7, &[]))],
        &["hf.hf", "invalid size -7"],
    );
    // A size whose grid would need 4 GiB must be refused from the header,
    // before any allocation.
    check_fails(
        "hf-huge",
        HF_SCENE,
        &[("hf.hf", hf_bytes(1 << 15, &[0.0; 4]))],
        &["hf.hf", "too large"],
    );
    check_fails(
        "hf-i32max",
        HF_SCENE,
        &[("hf.hf", hf_bytes(i32::MAX, &[]))],
        &["hf.hf", "too large"],
    );
}

#[test]
fn height_field_nan_and_infinite_altitudes() {
    check_fails(
        "hf-nan",
        HF_SCENE,
        &[("hf.hf", hf_bytes(2, &[0.0, f32::NAN, 0.0, 0.0]))],
        &["hf.hf", "not a number"],
    );
    check_fails(
        "hf-inf",
        HF_SCENE,
        &[("hf.hf", hf_bytes(2, &[0.0, 0.0, f32::INFINITY, 0.0]))],
        &["hf.hf", "not a number"],
    );
}

#[test]
fn height_field_missing_or_a_folder() {
    check_fails(
        "hf-missing",
        "heightfield nosuch.hf\n",
        &[],
        &["nosuch.hf", "cannot open"],
    );
    let dir = scratch("hf-folder");
    std::fs::create_dir(dir.join("sub.hf")).unwrap();
    std::fs::write(dir.join("scene.ray"), "heightfield sub.hf\n").unwrap();
    let o = bin()
        .current_dir(&dir)
        .args(["-R", "8", "8", "-O", "out.png", "scene.ray"])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("sub.hf") && !err.contains("panicked"), "{err}");
    assert!(!dir.join("out.png").exists());
}

// ---- colormaps: 256 lines of "r g b" ----

fn colormap_lines(n: usize) -> Vec<u8> {
    (0..n)
        .map(|i| format!("{i} {i} {i}\n"))
        .collect::<String>()
        .into_bytes()
}

#[test]
fn colormap_with_ten_lines() {
    for (tag, scene) in [
        ("cm-marble", "sphere 1 0 0 0 texture marble short.map\n"),
        (
            "cm-fbm",
            "sphere 1 0 0 0 texture fbm 0 1 .5 2 6 0 short.map\n",
        ),
        ("cm-mount", "sphere 1 0 0 0 texture mount short.map 0.1 1\n"),
    ] {
        let err = check_fails(
            tag,
            scene,
            &[("short.map", colormap_lines(10))],
            &["short.map", "10 lines", "256"],
        );
        assert!(err.contains("scene.ray:1:16"), "{tag}: {err}");
    }
}

#[test]
fn colormap_with_a_bad_line() {
    let mut bytes = colormap_lines(100);
    bytes.extend_from_slice(b"red green blue\n");
    bytes.extend(colormap_lines(155));
    check_fails(
        "cm-badline",
        "sphere 1 0 0 0 texture marble bad.map\n",
        &[("bad.map", bytes)],
        &["bad.map", "line 101", "three integers"],
    );
}

#[test]
fn colormap_empty_binary_or_missing() {
    check_fails(
        "cm-empty",
        "sphere 1 0 0 0 texture marble empty.map\n",
        &[("empty.map", Vec::new())],
        &["empty.map", "0 lines"],
    );
    check_fails(
        "cm-binary",
        "sphere 1 0 0 0 texture marble bin.map\n",
        &[("bin.map", (0..=255u8).cycle().take(3000).collect())],
        &["bin.map", "line 1"],
    );
    check_fails(
        "cm-missing",
        "sphere 1 0 0 0 texture marble nosuch.map\n",
        &[],
        &["nosuch.map", "cannot open"],
    );
}

// ---- image textures ----

/// A small gradient picture encoded in `format`, made with the library's
/// own writers (so the bytes are what rayshade itself writes).
fn good_image(format: Format) -> Vec<u8> {
    let dir = scratch(&format!("make-{}", format.extension()));
    let mut pic = Picture::new(8, 6).unwrap();
    for y in 0..6 {
        for x in 0..8 {
            pic.set(x, y, [x as f64 / 8.0, y as f64 / 6.0, 0.5, 1.0]);
        }
    }
    let path = dir.join(format!("good.{}", format.extension()));
    write_picture(&path, format, &pic, &WriteOptions::default()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    bytes
}

fn image_scene(file: &str) -> String {
    format!("sphere 1 0 0 0 texture image {file}\n")
}

#[test]
fn good_images_are_accepted() {
    // The baseline for the corruptions below: the untouched files render.
    for format in [Format::Png, Format::Rle, Format::Mtv] {
        let dir = scratch(&format!("good-{}", format.extension()));
        let name = format!("good.{}", format.extension());
        std::fs::write(dir.join(&name), good_image(format)).unwrap();
        std::fs::write(dir.join("scene.ray"), image_scene(&name)).unwrap();
        let o = bin()
            .current_dir(&dir)
            .args(["-q", "-R", "8", "8", "-O", "out.png", "scene.ray"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert!(dir.join("out.png").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn rle_truncated() {
    let good = good_image(Format::Rle);
    for (tag, cut) in [
        ("rle-half", good.len() / 2),
        ("rle-head", 10),
        ("rle-magic-only", 2),
        ("rle-last-byte", good.len() - 1),
    ] {
        let err = check_fails(
            tag,
            &image_scene("bad.rle"),
            &[("bad.rle", good[..cut].to_vec())],
            &["bad.rle", "RLE"],
        );
        let lower = err.to_lowercase();
        assert!(
            lower.contains("truncated") || lower.contains("end"),
            "{tag}: {err}"
        );
    }
}

#[test]
fn rle_bad_magic() {
    let mut bytes = good_image(Format::Rle);
    bytes[1] ^= 0x01;
    check_fails(
        "rle-magic",
        &image_scene("bad.rle"),
        &[("bad.rle", bytes)],
        &["bad.rle", "unrecognised format"],
    );
}

#[test]
fn rle_absurd_header() {
    // Header: magic, xpos, ypos, xsize, ysize (little-endian u16)...; a
    // 65535x65535 image must be refused before allocating 12 GiB.
    let mut bytes = good_image(Format::Rle);
    bytes[6..10].copy_from_slice(&[0xff, 0xff, 0xff, 0xff]);
    check_fails(
        "rle-absurd",
        &image_scene("bad.rle"),
        &[("bad.rle", bytes)],
        &["bad.rle", "RLE"],
    );
}

#[test]
fn mtv_truncated() {
    let good = good_image(Format::Mtv);
    check_fails(
        "mtv-half",
        &image_scene("bad.mtv"),
        &[("bad.mtv", good[..good.len() / 2].to_vec())],
        &["bad.mtv", "truncated", "8x6"],
    );
    check_fails(
        "mtv-header-only",
        &image_scene("bad.mtv"),
        &[("bad.mtv", b"8 6\n".to_vec())],
        &["bad.mtv", "truncated"],
    );
}

#[test]
fn mtv_bad_header() {
    // Not a known magic and no "W H" line: nothing to go on.
    check_fails(
        "mtv-words",
        &image_scene("bad.mtv"),
        &[("bad.mtv", b"eight six\n\x01\x02\x03".to_vec())],
        &["bad.mtv", "unrecognised format", "eight six"],
    );
    check_fails(
        "mtv-no-newline",
        &image_scene("bad.mtv"),
        &[("bad.mtv", vec![b'7'; 300])],
        &["bad.mtv", "unrecognised format"],
    );
    check_fails(
        "mtv-zero",
        &image_scene("bad.mtv"),
        &[("bad.mtv", b"0 6\n".to_vec())],
        &["bad.mtv", "empty image"],
    );
    check_fails(
        "mtv-absurd",
        &image_scene("bad.mtv"),
        &[("bad.mtv", b"100000 100000\n\0\0\0".to_vec())],
        &["bad.mtv", "absurd size"],
    );
    check_fails(
        "mtv-overflow",
        &image_scene("bad.mtv"),
        &[(
            "bad.mtv",
            b"18446744073709551615 18446744073709551615\n".to_vec(),
        )],
        &["bad.mtv", "absurd size"],
    );
}

#[test]
fn png_truncated() {
    let good = good_image(Format::Png);
    for (tag, cut) in [
        ("png-half", good.len() / 2),
        ("png-signature", 8),
        ("png-no-iend", good.len() - 12),
    ] {
        check_fails(
            tag,
            &image_scene("bad.png"),
            &[("bad.png", good[..cut].to_vec())],
            &["bad.png", "png"],
        );
    }
}

#[test]
fn png_bad_magic_and_bad_checksum() {
    let good = good_image(Format::Png);
    let mut magic = good.clone();
    magic[3] = b'X';
    check_fails(
        "png-magic",
        &image_scene("bad.png"),
        &[("bad.png", magic)],
        &["bad.png", "unrecognised format"],
    );
    // Flip a byte inside the IHDR chunk: its CRC no longer matches.
    let mut crc = good.clone();
    crc[20] ^= 0x55;
    check_fails(
        "png-crc",
        &image_scene("bad.png"),
        &[("bad.png", crc)],
        &["bad.png", "png"],
    );
    // A header announcing a 2^31 x 2^31 image.
    let mut huge = good;
    huge[16..24].copy_from_slice(&[0x7f, 0xff, 0xff, 0xff, 0x7f, 0xff, 0xff, 0xff]);
    check_fails(
        "png-huge",
        &image_scene("bad.png"),
        &[("bad.png", huge)],
        &["bad.png"],
    );
}

#[test]
fn image_empty_missing_or_a_folder() {
    check_fails(
        "img-empty",
        &image_scene("empty.png"),
        &[("empty.png", Vec::new())],
        &["empty.png", "empty"],
    );
    check_fails(
        "img-missing",
        &image_scene("nosuch.png"),
        &[],
        &["nosuch.png", "cannot read"],
    );
    let dir = scratch("img-folder");
    std::fs::create_dir(dir.join("sub.png")).unwrap();
    std::fs::write(dir.join("scene.ray"), image_scene("sub.png")).unwrap();
    let o = bin()
        .current_dir(&dir)
        .args(["-R", "8", "8", "-O", "out.png", "scene.ray"])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("sub.png") && !err.contains("panicked"),
        "{err}"
    );
    assert!(!dir.join("out.png").exists());
}

/// Runs `scene` in `dir` under a 2 GB address-space limit and a time limit,
/// so that a reader that slurps an endless file fails fast instead of
/// taking the machine's memory.
fn run_limited(dir: &Path, scene: &str) -> Output {
    std::fs::write(dir.join("scene.ray"), scene).unwrap();
    Command::new("sh")
        .current_dir(dir)
        .arg("-c")
        .arg("ulimit -v 2000000; exec timeout 30 \"$0\" -R 8 8 -O out.png scene.ray")
        .arg(env!("CARGO_BIN_EXE_rayshade"))
        .output()
        .unwrap()
}

/// Was a bug (found by this suite, fixed): colormap and image readers read the whole
/// file with `std::fs::read` whatever it is, so `/dev/zero` (or any endless
/// or enormous file) is read until memory runs out — with no limit that is
/// the machine's 24 GB. They should refuse files that are not regular files
/// or are larger than any valid colormap / image could be, before reading.
/// (src/texture/colormap.rs `Colormap::read`, src/image/read.rs `read_raster`.)
#[test]
fn endless_data_files_are_refused_without_reading_them_whole() {
    let dir = scratch("dev-zero");
    for scene in [
        "sphere 1 0 0 0 texture marble /dev/zero\n",
        "sphere 1 0 0 0 texture image /dev/zero\n",
    ] {
        let o = run_limited(&dir, scene);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{scene}: {err}");
        assert!(
            err.contains("/dev/zero") && !err.contains("panicked"),
            "{scene}: {err}"
        );
        assert!(
            !err.contains("out of memory"),
            "{scene}: read until memory ran out:\n{err}"
        );
        assert!(!dir.join("out.png").exists());
    }
}

#[test]
fn including_a_device_says_it_is_not_a_regular_file() {
    let dir = scratch("include-dev-zero");
    let o = run_limited(&dir, "#include \"/dev/zero\"\nsphere 1 0 0 0\n");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("/dev/zero") && err.contains("not a regular file"),
        "{err}"
    );
    assert!(!dir.join("out.png").exists());
}

#[test]
fn height_field_from_an_endless_file_is_refused() {
    // The height field reader checks the size in the header first; /dev/zero
    // says 0.
    let dir = scratch("hf-dev-zero");
    let o = run_limited(&dir, "heightfield /dev/zero\n");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("/dev/zero") && err.contains("invalid size 0"),
        "{err}"
    );
}
