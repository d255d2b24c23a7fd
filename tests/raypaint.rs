//! raypaint without a browser: the served picture and the `-O` file are
//! rayshade's, saving the scene renders it again, a broken scene is an
//! error event while the server and the last picture stay, a busy port is
//! status 2, and nothing but the page, the stream and the picture is served.

mod raypaint_support;

use std::process::Command;

use raypaint_support::*;

#[test]
fn the_picture_is_rayshades_and_follows_the_scene_file() {
    let dir = scratch("edit");
    std::fs::write(dir.join("s.ray"), SCENE).unwrap();
    let want = rayshade_png(&dir, &["-G", "2.2"], "s.ray");
    let rp = Raypaint::start(&dir, &["-q", "-G", "2.2", "-O", "out.png", "s.ray"]);
    let (status, page) = rp.get("/");
    assert_eq!(status, 200);
    assert!(String::from_utf8_lossy(&page).contains("<canvas"));
    let events = rp.statuses();
    wait_done(&events, 1);
    assert_eq!(rp.get("/picture.png"), (200, want.clone()));
    assert_eq!(std::fs::read(dir.join("out.png")).unwrap(), want);

    // A save renders the new scene.
    std::fs::write(dir.join("s.ray"), EDITED).unwrap();
    wait_done(&events, 2);
    let edited = rayshade_png(&dir, &["-G", "2.2"], "s.ray");
    assert_ne!(edited, want);
    assert_eq!(rp.get("/picture.png"), (200, edited.clone()));
    assert_eq!(std::fs::read(dir.join("out.png")).unwrap(), edited);

    // A broken scene: the error as the command prints it; the server and
    // the last picture stay.
    std::fs::write(dir.join("s.ray"), BROKEN).unwrap();
    let s = wait_for(&events, "an error", |s| s["state"] == "error");
    let error = s["error"].as_str().unwrap();
    assert!(error.starts_with("s.ray:3:1: error:"), "{error}");
    assert!(
        error.contains("\n    3 | spher 1 0 0 0\n      | ^^^^^"),
        "{error}"
    );
    assert_eq!(rp.get("/picture.png"), (200, edited.clone()));
    assert_eq!(rp.get("/").0, 200);

    // Fixed: rendered again.
    std::fs::write(dir.join("s.ray"), SCENE).unwrap();
    wait_done(&events, 3);
    assert_eq!(rp.get("/picture.png"), (200, want));
    // No partial picture or resume file of a restarted render is left.
    let mut left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["out.png", "rayshade-reference.png", "s.ray"]);
    drop(rp);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_late_page_gets_the_picture_and_several_pages_watch_one_server() {
    let dir = scratch("late");
    std::fs::write(dir.join("s.ray"), SCENE).unwrap();
    // No -O: the picture is still offered (rayshade would write it to
    // standard output).
    let rp = Raypaint::start(&dir, &["-q", "s.ray"]);
    let first = rp.statuses();
    wait_done(&first, 1);
    let late = rp.statuses();
    wait_done(&late, 1);
    assert_eq!(
        rp.get("/picture.png"),
        (200, rayshade_png(&dir, &[], "s.ray"))
    );
    drop(rp);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn only_the_page_the_stream_and_the_picture_are_served() {
    let dir = scratch("paths");
    std::fs::write(dir.join("s.ray"), SCENE).unwrap();
    let rp = Raypaint::start(&dir, &["-q", "s.ray"]);
    for p in [
        "/../Cargo.toml",
        "/etc/passwd",
        "/s.ray",
        "/page.html",
        "//etc/passwd",
        "/%2e%2e/Cargo.toml",
    ] {
        assert_eq!(rp.get(p).0, 404, "{p}");
    }
    let port = rp.port;
    assert_eq!(
        request(port, "POST", "/steer", r#"{"focus":[3,4],"mode":"super"}"#).0,
        204
    );
    assert_eq!(request(port, "POST", "/steer", r#"{"region":null}"#).0, 204);
    assert_eq!(request(port, "POST", "/steer", "nonsense").0, 400);
    // The names of this machine are answered, any other is not (a page
    // elsewhere whose name was pointed at 127.0.0.1).
    for host in ["localhost", "[::1]:80", &format!("LOCALHOST:{port}")] {
        assert_eq!(request_to(port, host, "GET", "/", "").0, 200, "{host}");
    }
    for host in [
        "evil.example",
        &format!("evil.example:{port}"),
        "127.0.0.1.evil.example",
    ] {
        assert_eq!(request_to(port, host, "GET", "/", "").0, 421, "{host}");
        assert_eq!(
            request_to(port, host, "POST", "/steer", r#"{"focus":null}"#).0,
            421
        );
    }
    drop(rp);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_busy_port_is_a_usage_error() {
    let dir = scratch("busy");
    std::fs::write(dir.join("s.ray"), SCENE).unwrap();
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let out = Command::new(env!("CARGO_BIN_EXE_raypaint"))
        .current_dir(&dir)
        .args(["--port", &port, "s.ray"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with(&format!("raypaint: cannot listen on 127.0.0.1:{port}: ")),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_options_and_a_missing_scene_are_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_raypaint"))
        .args(["--port", "x", "s.ray"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let dir = scratch("missing");
    let out = Command::new(env!("CARGO_BIN_EXE_raypaint"))
        .current_dir(&dir)
        .args(["--port", "0", "nothere.ray"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot read nothere.ray"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ctrl_c_stops_as_rayshade_stops() {
    let dir = scratch("ctrlc");
    // Long enough to be interrupted part-way.
    let scene = "screen 320 320\nsample 4 jitter\ncontrast .001 .001 .001\n\
                 light 1 area -4 -4 8  4 -4 8 8  -4 4 8 8\n\
                 sphere 1 0 0 0\nplane 0 0 -1 0 0 1\n";
    std::fs::write(dir.join("s.ray"), scene).unwrap();
    let mut rp = Raypaint::start(&dir, &["-q", "-O", "out.png", "s.ray"]);
    let events = rp.statuses();
    wait_for(&events, "pixels done", |s| {
        s["state"] == "rendering" && s["done"].as_u64() > Some(0)
    });
    let st = Command::new("kill")
        .args(["-INT", &rp.child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let code = rp.child.wait().unwrap().code();
    assert_eq!(code, Some(130));
    assert!(dir.join("out.partial.png").is_file());
    assert!(dir.join("out.png.rayshade-resume").is_file());
    assert!(!dir.join("out.png").exists());
    drop(rp);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_nff_scene_is_painted_as_rayshade_renders_it() {
    let dir = scratch("nff");
    let nff = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/nff/shapes.nff");
    std::fs::copy(&nff, dir.join("s.nff")).unwrap();
    // The scene asks for a verbose report (as nff2shade.awk's did): it
    // goes nowhere here.
    let quiet = ["-q", "-V", "/dev/null"];
    let want = rayshade_png(&dir, &quiet, "s.nff");
    let rp = Raypaint::start(&dir, &[&quiet[..], &["-O", "out.png", "s.nff"]].concat());
    wait_done(&rp.statuses(), 1);
    assert_eq!(rp.get("/picture.png"), (200, want.clone()));
    assert_eq!(std::fs::read(dir.join("out.png")).unwrap(), want);
    drop(rp);
    let _ = std::fs::remove_dir_all(&dir);
}
