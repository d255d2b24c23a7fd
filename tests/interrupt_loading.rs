//! Ctrl-C and SIGTERM while the scene is still being read: the run ends
//! within moments with status 130, writes nothing, and leaves no external
//! preprocessor running. And an include bomb, which would never end, is
//! stopped by a limit.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-intr-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn start_run(dir: &Path, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_rayshade"))
        .current_dir(dir)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Sends `sig` once the run has been loading for a while, and returns its
/// status, its standard error and how long it took to stop.
fn interrupt(dir: &Path, args: &[&str], sig: &str) -> (Option<i32>, String, Duration) {
    let child = start_run(dir, args);
    std::thread::sleep(Duration::from_millis(400));
    let sent = Instant::now();
    signal(&child, sig);
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        sent.elapsed(),
    )
}

/// Well under what loading these scenes takes (seconds, or forever for
/// the include bomb), well over what stopping takes (milliseconds).
const PROMPT: Duration = Duration::from_secs(2);

#[test]
fn an_interrupt_while_parsing_a_large_scene_stops_the_run() {
    let dir = scratch("large");
    // About 45 MB: over a second to parse.
    let mut text = String::from("light 1 point 0 -5 5\n");
    for i in 0..1_500_000 {
        text += &format!("sphere 0.01 {} {} {}\n", i % 100, i / 100 % 100, i / 10000);
    }
    std::fs::write(dir.join("large.ray"), text).unwrap();
    for sig in ["-INT", "-TERM"] {
        let (code, err, took) = interrupt(&dir, &["-O", "out.png", "large.ray"], sig);
        assert_eq!(code, Some(130), "{sig}: {err}");
        assert!(err.contains("interrupted while loading"), "{err}");
        assert!(took < PROMPT, "{sig}: took {took:?}");
        assert!(!dir.join("out.png").exists());
    }
}

#[test]
fn an_interrupt_while_preprocessing_stops_the_preprocessor() {
    let dir = scratch("macros");
    // 1.5 million macro calls: seconds of preprocessing.
    let mut text = String::from("#define S(x) sphere .01 x 0 0\n");
    for i in 0..1_500_000 {
        text += &format!("S({})\n", i % 100);
    }
    std::fs::write(dir.join("macros.ray"), text).unwrap();
    let (code, err, took) = interrupt(&dir, &["-O", "out.png", "macros.ray"], "-INT");
    assert_eq!(code, Some(130), "{err}");
    assert!(took < PROMPT, "took {took:?}");
    assert!(!dir.join("out.png").exists());
}

#[test]
fn an_include_bomb_is_stopped_with_a_message() {
    let dir = scratch("bomb");
    // Each file includes the next twice: 2^30 copies of the last.
    for i in 0..30 {
        let n = i + 1;
        std::fs::write(
            dir.join(format!("f{i}.h")),
            format!("#include \"f{n}.h\"\n#include \"f{n}.h\"\n"),
        )
        .unwrap();
    }
    std::fs::write(dir.join("f30.h"), "sphere 1 0 0 0\n").unwrap();
    std::fs::write(dir.join("bomb.ray"), "#include \"f0.h\"\n").unwrap();
    let start = Instant::now();
    let out = start_run(&dir, &["-O", "out.png", "bomb.ray"])
        .wait_with_output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("#include directives"), "{err}");
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn an_interrupt_ends_an_external_preprocessor() {
    let dir = scratch("cpp");
    let script = dir.join("slow-cpp");
    let pid_file = dir.join("cpp.pid");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\necho $$ > {}\nexec sleep 60\n",
            pid_file.display()
        ),
    )
    .unwrap();
    Command::new("chmod")
        .arg("+x")
        .arg(&script)
        .status()
        .unwrap();
    std::fs::write(dir.join("s.ray"), "sphere 1 0 0 0\n").unwrap();
    let cpp = script.display().to_string();
    let (code, err, took) = interrupt(&dir, &["--cpp", &cpp, "-O", "out.png", "s.ray"], "-TERM");
    assert_eq!(code, Some(130), "{err}");
    assert!(took < PROMPT, "took {took:?}");
    let pid = std::fs::read_to_string(&pid_file).unwrap();
    // Killed and waited for, so it is gone, not a zombie.
    let proc_dir = PathBuf::from(format!("/proc/{}", pid.trim()));
    assert!(
        !proc_dir.exists(),
        "the preprocessor {} still runs",
        pid.trim()
    );
}
