//! The picture cannot be written: a missing folder, a parent that is a
//! file, a read-only place, a full device, a file size limit. The command
//! must say so, exit with status 3 (README), leave no partial image and no
//! temporary file, and leave an existing good image untouched.
//!
//! These tests run as root on CI, where permissions do not stop a write, so
//! "read-only" is played by /proc (no new files can be made there, whoever
//! you are), by a path whose parent is a regular file, and by a file size
//! limit (`ulimit -f`, with SIGXFSZ ignored so that writes fail with EFBIG
//! instead of killing the process). /dev/full is only ever opened as
//! standard output: as an `-O` target it is played by a copy of the device
//! made with mknod in a scratch folder (see the ignored test below for why).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rayshade"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-output-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const SCENE: &str = "sphere 2 0 0 0\n";

fn scene_in(dir: &Path) -> PathBuf {
    let p = dir.join("scene.ray");
    std::fs::write(&p, SCENE).unwrap();
    p
}

/// Names in `dir`, sorted (hidden temporary files included).
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Exit status 3, the target named in the message, no panic.
fn assert_output_error(o: &Output, target: &str, problem: &str) {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(3),
        "expected exit status 3 for {target}, got {:?}:\n{err}",
        o.status
    );
    assert!(!err.contains("panicked"), "panicked:\n{err}");
    assert!(
        err.contains(target),
        "message does not name {target}:\n{err}"
    );
    assert!(
        err.contains(problem),
        "message does not say `{problem}`:\n{err}"
    );
}

#[test]
fn missing_folder() {
    let dir = scratch("missing");
    let scene = scene_in(&dir);
    let target = dir.join("no/such/folder/out.png");
    let o = bin()
        .args(["-q", "-R", "8", "8", "-O"])
        .arg(&target)
        .arg(&scene)
        .output()
        .unwrap();
    assert_output_error(
        &o,
        &target.display().to_string(),
        "No such file or directory",
    );
    assert!(!dir.join("no").exists());
    assert_eq!(names(&dir), ["scene.ray"]);
}

#[test]
fn missing_folder_named_by_the_scene_outfile() {
    let dir = scratch("outfile");
    std::fs::write(
        dir.join("scene.ray"),
        format!("outfile nosuch/out.png\n{SCENE}"),
    )
    .unwrap();
    let o = bin()
        .current_dir(&dir)
        .args(["-q", "-R", "8", "8", "scene.ray"])
        .output()
        .unwrap();
    assert_output_error(&o, "nosuch/out.png", "No such file or directory");
    assert_eq!(names(&dir), ["scene.ray"]);
}

#[test]
fn parent_is_a_regular_file() {
    let dir = scratch("parent-file");
    let scene = scene_in(&dir);
    std::fs::write(dir.join("plain"), "not a folder").unwrap();
    let target = dir.join("plain/out.png");
    let o = bin()
        .args(["-q", "-R", "8", "8", "-O"])
        .arg(&target)
        .arg(&scene)
        .output()
        .unwrap();
    assert_output_error(&o, &target.display().to_string(), "Not a directory");
    assert_eq!(
        std::fs::read_to_string(dir.join("plain")).unwrap(),
        "not a folder"
    );
    assert_eq!(names(&dir), ["plain", "scene.ray"]);
}

#[test]
fn read_only_location() {
    // /proc accepts no new files, even from root.
    let dir = scratch("proc");
    let scene = scene_in(&dir);
    let o = bin()
        .args(["-q", "-R", "8", "8", "-O", "/proc/rayshade-test-out.png"])
        .arg(&scene)
        .output()
        .unwrap();
    assert_output_error(&o, "/proc/rayshade-test-out.png", "cannot");
    assert!(!Path::new("/proc/rayshade-test-out.png").exists());

    // A folder without write permission: only meaningful when not root.
    let ro = dir.join("ro");
    std::fs::create_dir(&ro).unwrap();
    let mut perm = std::fs::metadata(&ro).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o555);
    std::fs::set_permissions(&ro, perm.clone()).unwrap();
    let probe = std::fs::write(ro.join("probe"), "x");
    if probe.is_err() {
        let target = ro.join("out.png");
        let o = bin()
            .args(["-q", "-R", "8", "8", "-O"])
            .arg(&target)
            .arg(&scene)
            .output()
            .unwrap();
        assert_output_error(&o, &target.display().to_string(), "Permission denied");
        assert!(names(&ro).is_empty());
    }
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
    std::fs::set_permissions(&ro, perm).unwrap();
}

#[test]
fn target_is_a_folder() {
    let dir = scratch("target-folder");
    let scene = scene_in(&dir);
    std::fs::create_dir(dir.join("pic.png")).unwrap();
    let target = dir.join("pic.png");
    let o = bin()
        .args(["-q", "-R", "8", "8", "-O"])
        .arg(&target)
        .arg(&scene)
        .output()
        .unwrap();
    assert_output_error(&o, &target.display().to_string(), "cannot write");
    assert!(target.is_dir());
    assert_eq!(names(&dir), ["pic.png", "scene.ray"]);
}

#[test]
fn full_device_as_standard_output() {
    let dir = scratch("stdout-full");
    let scene = scene_in(&dir);
    for format in ["png", "ppm", "mtv", "rle", "exr"] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let o = bin()
            .args(["-q", "-R", "16", "16", "--format", format])
            .arg(&scene)
            .stdout(Stdio::from(full))
            .output()
            .unwrap();
        assert_output_error(&o, "standard output", "No space left on device");
    }
    assert_eq!(names(&dir), ["scene.ray"]);
}

/// Runs the command under a 1 KiB file size limit with SIGXFSZ ignored,
/// so that writing a picture of more than 1 KiB fails with EFBIG.
fn run_with_file_size_limit(dir: &Path, args: &[&str]) -> Output {
    Command::new("sh")
        .current_dir(dir)
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 1; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_rayshade"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn failed_write_leaves_the_existing_image_intact() {
    for format in ["png", "ppm", "mtv", "rle", "exr"] {
        let dir = scratch(&format!("keep-{format}"));
        scene_in(&dir);
        let name = format!("out.{format}");
        // A good, small (8x8, under 1 KiB) picture from an earlier run.
        let o = bin()
            .current_dir(&dir)
            .args(["-q", "-R", "8", "8", "-O", &name, "scene.ray"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let good = std::fs::read(dir.join(&name)).unwrap();
        assert!(
            good.len() < 1024,
            "{name}: the earlier picture must fit the limit ({} bytes)",
            good.len()
        );
        // The new one (128x128) is larger than the limit allows.
        let o =
            run_with_file_size_limit(&dir, &["-q", "-R", "128", "128", "-O", &name, "scene.ray"]);
        assert_output_error(&o, &name, "File too large");
        assert_eq!(
            std::fs::read(dir.join(&name)).unwrap(),
            good,
            "{name} was changed by the failed run"
        );
        assert_eq!(
            names(&dir),
            [name.as_str(), "scene.ray"],
            "temporary file left behind"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn failed_write_of_a_new_image_leaves_nothing() {
    let dir = scratch("nothing");
    scene_in(&dir);
    let o = run_with_file_size_limit(
        &dir,
        &["-q", "-R", "128", "128", "-O", "new.ppm", "scene.ray"],
    );
    assert_output_error(&o, "new.ppm", "File too large");
    assert_eq!(names(&dir), ["scene.ray"]);
}

#[test]
fn failed_animation_frame_is_an_output_error() {
    // Separate files per frame (PNG holds one picture): the first frame
    // fails, so the run stops with status 3 and writes no frame at all.
    let dir = scratch("frames");
    std::fs::write(dir.join("scene.ray"), format!("frames 3\n{SCENE}")).unwrap();
    let o = run_with_file_size_limit(
        &dir,
        &["-q", "-R", "128", "128", "-O", "anim.ppm", "scene.ray"],
    );
    assert_output_error(&o, "anim", "File too large");
    assert_eq!(names(&dir), ["scene.ray"]);
}

/// Was a bug (found by this suite, fixed): `-O` wrote a temporary file
/// beside the target and renamed it over the target (src/image/atomic.rs,
/// `AtomicFile::create` and `commit`), whatever the target is. For a device
/// such as /dev/full this replaces the device node with a regular file when
/// the folder is writable (as root, /dev is): the run "succeeds" (exit 0)
/// and /dev/full is gone. The same as root with `-O /dev/null` replaces
/// /dev/null for the whole machine. A target that exists and is not a
/// regular file should be written in place (no rename). Reproduced with a
/// copy of /dev/full made by mknod in a scratch folder (root only).
#[test]
fn writing_to_a_full_device_fails_and_keeps_the_device() {
    use std::os::unix::fs::FileTypeExt;
    let dir = scratch("mknod-full");
    let scene = scene_in(&dir);
    let dev = dir.join("full");
    let made = Command::new("mknod")
        .arg(&dev)
        .args(["c", "1", "7"])
        .status();
    if !matches!(made, Ok(s) if s.success()) {
        eprintln!("mknod not permitted here (not root?): nothing to test");
        return;
    }
    let o = bin()
        .args(["-q", "-R", "16", "16", "--format", "png", "-O"])
        .arg(&dev)
        .arg(&scene)
        .output()
        .unwrap();
    let still_a_device = std::fs::symlink_metadata(&dev)
        .map(|m| m.file_type().is_char_device())
        .unwrap_or(false);
    let _ = std::fs::remove_file(&dev);
    assert!(
        still_a_device,
        "the device node was replaced by a regular file"
    );
    assert_output_error(&o, "full", "No space left on device");
}

/// Bug (reported to the lead), same cause: `-O /dev/stdout` (a symlink to
/// /proc/self/fd/1) wrote nothing to standard output and, as root, replaced
/// the symlink in /dev by a regular file (now fixed: the first half of this
/// test passes). Still open: `-O link.ppm`, a symbolic link to a regular
/// file, replaces the link by the new picture instead of writing the file
/// it points to (image/atomic.rs: the temporary file should be made beside,
/// and renamed onto, the link's resolved target). Reproduced with symlinks
/// in a scratch folder.
#[test]
fn writing_through_symbolic_links() {
    let dir = scratch("symlink");
    let scene = scene_in(&dir);
    // A link to standard output, as /dev/stdout is.
    let stdout_link = dir.join("stdout");
    std::os::unix::fs::symlink("/proc/self/fd/1", &stdout_link).unwrap();
    let o = bin()
        .args(["-q", "-R", "8", "8", "--format", "ppm", "-O"])
        .arg(&stdout_link)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(&stdout_link)
            .unwrap()
            .file_type()
            .is_symlink(),
        "the link was replaced"
    );
    assert!(
        o.stdout.starts_with(b"P6"),
        "nothing written to standard output"
    );

    // A link to a picture elsewhere: the picture is updated, the link kept.
    std::fs::create_dir(dir.join("real")).unwrap();
    std::fs::write(dir.join("real/pic.ppm"), "old").unwrap();
    let link = dir.join("pic.ppm");
    std::os::unix::fs::symlink("real/pic.ppm", &link).unwrap();
    let o = bin()
        .args(["-q", "-R", "8", "8", "-O"])
        .arg(&link)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink(),
        "the link was replaced"
    );
    assert!(
        std::fs::read(dir.join("real/pic.ppm"))
            .unwrap()
            .starts_with(b"P6"),
        "the linked picture was not written"
    );
}

/// Writes a good 3-frame RLE animation (8x8), then fails to write a larger
/// one over it under the file size limit; returns the failed run.
fn fail_over_rle_animation(tag: &str) -> (PathBuf, Vec<u8>, Output) {
    let dir = scratch(tag);
    std::fs::write(dir.join("scene.ray"), format!("frames 3\n{SCENE}")).unwrap();
    let o = bin()
        .current_dir(&dir)
        .args(["-q", "-R", "8", "8", "-O", "anim.rle", "scene.ray"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let good = std::fs::read(dir.join("anim.rle")).unwrap();
    assert!(
        good.len() < 2048,
        "the earlier animation must fit the limit ({} bytes)",
        good.len()
    );
    let o = Command::new("sh")
        .current_dir(&dir)
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 2; exec \"$0\" -q -R 64 64 -O anim.rle scene.ray")
        .arg(env!("CARGO_BIN_EXE_rayshade"))
        .output()
        .unwrap();
    (dir, good, o)
}

#[test]
fn failed_animation_in_one_file_leaves_the_old_one_intact() {
    // RLE holds every frame in one file: it is committed only when all are
    // written.
    let (dir, good, o) = fail_over_rle_animation("rle-anim");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("File too large") && !err.contains("panicked"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(dir.join("anim.rle")).unwrap(),
        good,
        "anim.rle was changed by the failed run"
    );
    assert_eq!(
        names(&dir),
        ["anim.rle", "scene.ray"],
        "temporary file left behind"
    );
}

/// The message names the file (the one-file sink prefixes the path as
/// `write_picture` does).
#[test]
fn failed_animation_in_one_file_names_the_file() {
    let (_dir, _good, o) = fail_over_rle_animation("rle-anim-name");
    assert_output_error(&o, "anim.rle", "File too large");
}
