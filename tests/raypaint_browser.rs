//! raypaint's page in headless Chromium, driven through chromedriver
//! (WebDriver is plain HTTP and JSON, so std's TcpStream and serde_json
//! are all it takes): the canvas holds exactly the bytes of rayshade's
//! PNG, follows an edit of the scene, and shows a broken scene's error
//! while keeping the last picture.
//!
//! Without Chromium this prints one line and passes, unless
//! RAYSHADE_REQUIRE_BROWSER is set. The README's screenshot is made by
//! `cargo test --release --test raypaint_browser -- --ignored`.

mod raypaint_support;

use std::io::{BufRead, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use raypaint_support::*;
use serde_json::{Value, json};

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";

struct Driver {
    child: Child,
    port: u16,
    session: String,
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = call(
            self.port,
            "DELETE",
            &format!("/session/{}", self.session),
            None,
        );
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// One WebDriver command: its `value`.
fn call(port: u16, method: &str, path: &str, body: Option<&Value>) -> Result<Value, String> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).map_err(|e| e.to_string())?;
    let body = body.map(Value::to_string).unwrap_or_default();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .map_err(|e| e.to_string())?;
    s.set_read_timeout(Some(Duration::from_secs(60)))
        .map_err(|e| e.to_string())?;
    // By Content-Length: chromedriver may keep the connection open.
    let mut r = std::io::BufReader::new(s);
    let mut len = 0;
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).map_err(|e| e.to_string())? == 0 {
            return Err(format!("{path}: no response"));
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some((k, v)) = line.split_once(':')
            && k.eq_ignore_ascii_case("content-length")
        {
            len = v.trim().parse().unwrap_or(0);
        }
    }
    let mut body = vec![0; len];
    r.read_exact(&mut body).map_err(|e| e.to_string())?;
    let v: Value = serde_json::from_slice(&body)
        .map_err(|e| format!("{e}: {}", String::from_utf8_lossy(&body)))?;
    // WebDriver errors come with a stack trace (page values may hold an
    // "error" of their own).
    if v["value"]["error"].is_string() && v["value"].get("stacktrace").is_some() {
        return Err(format!("{path}: {}", v["value"]));
    }
    Ok(v["value"].clone())
}

impl Driver {
    fn start(profile: &Path) -> Driver {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let child = Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(20);
        while call(port, "GET", "/status", None).is_err() {
            assert!(Instant::now() < deadline, "chromedriver did not start");
            std::thread::sleep(Duration::from_millis(50));
        }
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": CHROMIUM,
                "args": [
                    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                    "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync",
                    "--disable-dev-shm-usage", "--window-size=820,480",
                    format!("--user-data-dir={}", profile.display()),
                ]
            }
        }}});
        let mut driver = Driver {
            child,
            port,
            session: String::new(),
        };
        let v = call(port, "POST", "/session", Some(&caps)).expect("a Chromium session");
        driver.session = v["sessionId"].as_str().unwrap().to_string();
        driver
    }

    fn cmd(&self, method: &str, what: &str, body: Option<&Value>) -> Value {
        let path = format!("/session/{}/{what}", self.session);
        call(self.port, method, &path, body).unwrap()
    }

    fn go(&self, url: &str) {
        self.cmd("POST", "url", Some(&json!({ "url": url })));
    }

    fn js(&self, script: &str) -> Value {
        self.cmd(
            "POST",
            "execute/sync",
            Some(&json!({"script": script, "args": []})),
        )
    }

    /// Polls the page's last status until `want` accepts it.
    fn wait(&self, what: &str, want: impl Fn(&Value) -> bool) -> Value {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let s = self.js("return window.raypaint && window.raypaint.status;");
            if want(&s) {
                return s;
            }
            assert!(
                Instant::now() < deadline,
                "the page never showed {what}: {s}"
            );
            std::thread::sleep(Duration::from_millis(30));
        }
    }

    /// Where in the viewport the middle of a canvas pixel is, for pointer
    /// actions (floored: the page floors the pointer's place to a pixel).
    fn pixel_at(&self) -> impl Fn(usize, usize) -> (i64, i64) + use<> {
        let place = self.js(
            "const c = document.getElementById('picture'), r = c.getBoundingClientRect();
             return [r.left, r.top, r.width / c.width];",
        );
        let get = |i: usize| place[i].as_f64().unwrap();
        let (left, top, scale) = (get(0), get(1), get(2));
        move |x, y| {
            (
                (left + (x as f64 + 0.5) * scale).floor() as i64,
                (top + (y as f64 + 0.5) * scale).floor() as i64,
            )
        }
    }

    /// The canvas's RGB bytes, in hex, as the page drew them.
    fn canvas_hex(&self) -> String {
        let v = self.js("window.raypaint.drawn();
             const c = document.getElementById('picture');
             const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
             let s = '';
             for (let i = 0; i < d.length; i += 4) {
               if (d[i + 3] !== 255) return 'not opaque';
               for (let k = 0; k < 3; k++) s += d[i + k].toString(16).padStart(2, '0');
             }
             return c.width + 'x' + c.height + ':' + s;");
        v.as_str().unwrap().to_string()
    }
}

/// A PNG's pixels in the form `canvas_hex` gives.
fn png_hex(png: &[u8]) -> String {
    png_hex_of(&image::load_from_memory(png).unwrap().to_rgb8())
}

fn png_hex_of(img: &image::RgbImage) -> String {
    let hex: String = img.as_raw().iter().map(|b| format!("{b:02x}")).collect();
    format!("{}x{}:{hex}", img.width(), img.height())
}

fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let clean: Vec<u8> = s
        .bytes()
        .filter(|c| c.is_ascii_alphanumeric() || *c == b'+' || *c == b'/')
        .collect();
    let mut out = Vec::new();
    for q in clean.chunks(4) {
        let n = q
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &c)| n | (val(c) as u32) << (18 - 6 * i));
        out.extend_from_slice(&n.to_be_bytes()[1..q.len()]);
    }
    out
}

fn have_browser() -> bool {
    if Path::new(CHROMIUM).exists() && Path::new(CHROMEDRIVER).exists() {
        return true;
    }
    if std::env::var_os("RAYSHADE_REQUIRE_BROWSER").is_some() {
        panic!("RAYSHADE_REQUIRE_BROWSER is set but {CHROMIUM} or {CHROMEDRIVER} is missing");
    }
    println!("raypaint_browser: no chromium at {CHROMIUM} (or no {CHROMEDRIVER}); skipped");
    false
}

#[test]
fn the_page_shows_rayshades_picture_and_follows_edits() {
    if !have_browser() {
        return;
    }
    let dir = scratch("browser");
    std::fs::write(dir.join("s.ray"), SCENE).unwrap();
    let want = rayshade_png(&dir, &["-G", "1.8"], "s.ray");
    let rp = Raypaint::start(&dir, &["-q", "-G", "1.8", "-O", "out.png", "s.ray"]);
    let profile = dir.join("profile");
    let d = Driver::start(&profile);
    d.go(&rp.url);
    d.wait("the first render done", |s| {
        s["state"] == "done" && s["render"] == 1
    });
    assert_eq!(d.canvas_hex(), png_hex(&want));

    std::fs::write(dir.join("s.ray"), EDITED).unwrap();
    d.wait("the edit rendered", |s| {
        s["state"] == "done" && s["render"] == 2
    });
    let edited = rayshade_png(&dir, &["-G", "1.8"], "s.ray");
    assert_eq!(d.canvas_hex(), png_hex(&edited));

    std::fs::write(dir.join("s.ray"), BROKEN).unwrap();
    d.wait("the error", |s| s["state"] == "error");
    let shown =
        d.js("const e = document.getElementById('error'); return e.hidden ? null : e.textContent;");
    let shown = shown.as_str().expect("the error is shown");
    assert!(shown.starts_with("s.ray:3:1: error:"), "{shown}");
    assert!(
        shown.contains("\n    3 | spher 1 0 0 0\n      | ^^^^^"),
        "{shown}"
    );
    assert_eq!(d.canvas_hex(), png_hex(&edited), "the last picture stays");

    drop(d);
    drop(rp);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The refinement passes rayshade takes for `scene` with `args`, from its
/// report lines.
fn refinement_passes(dir: &Path, args: &[&str], scene: &str) -> usize {
    let out = Command::new(env!("CARGO_BIN_EXE_rayshade"))
        .current_dir(dir)
        .args(args)
        .args(["-O", "passes.png", scene])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success());
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter(|l| l.starts_with("Refinement pass"))
        .count()
}

#[test]
fn a_dragged_rectangle_is_refined_first_until_it_is_done() {
    if !have_browser() {
        return;
    }
    let dir = scratch("drag");
    std::fs::write(dir.join("goblet.ray"), include_str!("scenes/goblet.ray")).unwrap();
    // Refinement long enough (64 rays a pixel) for the drag to come
    // before it reaches the rectangle.
    let args = ["-R", "360", "240", "-S", "8"];
    let want = image::load_from_memory(&rayshade_png(&dir, &args, "goblet.ray"))
        .unwrap()
        .to_rgb8();
    let passes = refinement_passes(&dir, &args, "goblet.ray");
    assert!(passes >= 2);
    let mut served = vec!["-q", "-O", "out.png", "goblet.ray"];
    served.splice(1..1, args);
    let rp = Raypaint::start(&dir, &served);
    let d = Driver::start(&dir.join("profile"));
    d.go(&rp.url);
    d.wait("refinement", |s| {
        s["state"] == "rendering" && s["pass"].as_u64() >= Some(1)
    });
    d.js("return window.raypaint.watch();");

    // Shift and a drag from pixel (200, 110) to (299, 189): the goblet's
    // shadow and the table around it.
    let (x0, y0, x1, y1) = (200usize, 110usize, 300usize, 190usize);
    let at = d.pixel_at();
    let (a, b) = (at(x0, y0), at(x1 - 1, y1 - 1));
    let pause = json!({"type": "pause", "duration": 0});
    d.cmd(
        "POST",
        "actions",
        Some(&json!({"actions": [
            {"type": "key", "id": "keyboard", "actions": [
                {"type": "keyDown", "value": "\u{E008}"}, pause, pause, pause,
                {"type": "keyUp", "value": "\u{E008}"}]},
            {"type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"}, "actions": [
                {"type": "pointerMove", "x": a.0, "y": a.1, "origin": "viewport"},
                {"type": "pointerDown", "button": 0},
                {"type": "pointerMove", "x": b.0, "y": b.1, "origin": "viewport", "duration": 100},
                {"type": "pointerUp", "button": 0},
                pause]}
        ]})),
    );
    let rect = json!([x0, y0, x1, y1]);
    let settled = d.wait("the rectangle settled", |s| {
        s["region"]["rect"] == rect && s["region"]["settled"] == true
    });
    assert_eq!(settled["state"], "rendering", "the render ended first");
    d.wait("the render done", |s| s["state"] == "done");

    // The pixels that changed, in order, between the rectangle's states.
    let log = d.js("return window.raypaint.log();");
    let log = log.as_array().unwrap();
    let marker = |settled: bool| {
        log.iter()
            .position(|e| e["region"]["rect"] == rect && e["region"]["settled"] == settled)
    };
    let taken = marker(false).expect("the page saw the rectangle taken up");
    let done = marker(true).expect("the page saw it settled");
    let pixel = |e: &Value| e.as_u64().map(|i| (i as usize % 360, i as usize / 360));
    let inside = |(x, y): (usize, usize), by: usize| {
        x + by >= x0 && x < x1 + by && y + by >= y0 && y < y1 + by
    };
    // Deciding a pass inside needs the pass before two pixels further out
    // (and the two around the rectangle are checked): the band that
    // refinement may touch first.
    let reach = 2 * passes + 2;
    let first: Vec<_> = log[taken..done].iter().filter_map(pixel).collect();
    let strays: Vec<_> = first.iter().filter(|&&p| !inside(p, reach)).collect();
    assert!(
        strays.is_empty(),
        "refined away from the rectangle: {strays:?}"
    );
    assert!(
        first.iter().filter(|&&p| inside(p, 0)).count() > 100,
        "little refined inside the rectangle before it settled: the drag came too late"
    );
    let after: Vec<_> = log[done..].iter().filter_map(pixel).collect();
    assert!(
        after.iter().all(|&p| !inside(p, 0)),
        "the rectangle changed after it was settled"
    );
    assert!(
        after.iter().filter(|&&p| !inside(p, reach)).count() > 100,
        "nothing refined elsewhere after"
    );
    // Settled meant done, and the whole is rayshade's picture.
    assert_eq!(d.canvas_hex(), png_hex_of(&want));

    drop(d);
    drop(rp);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_touch_held_still_then_dragged_draws_the_rectangle() {
    if !have_browser() {
        return;
    }
    let dir = scratch("touch");
    std::fs::write(dir.join("goblet.ray"), include_str!("scenes/goblet.ray")).unwrap();
    // Large enough that refinement is still going when the gesture ends
    // (about a second after the first pass) on a fast machine too.
    let args = ["-q", "-R", "1080", "720", "-S", "8", "-O", "out.png"];
    let rp = Raypaint::start(&dir, &[&args[..], &["goblet.ray"]].concat());
    let d = Driver::start(&dir.join("profile"));
    d.go(&rp.url);
    // The render says how it stands with a rectangle while it refines.
    d.wait("refinement", |s| {
        s["state"] == "rendering" && s["pass"].as_u64() >= Some(1)
    });
    let pixel = d.pixel_at();
    let at = |x: usize, y: usize| {
        let (x, y) = pixel(x, y);
        json!({"type": "pointerMove", "origin": "viewport", "x": x, "y": y, "duration": 100})
    };
    // Half a second still, then the drag, from pixel (20, 30) to (60, 50).
    d.cmd(
        "POST",
        "actions",
        Some(&json!({"actions": [
            {"type": "pointer", "id": "finger", "parameters": {"pointerType": "touch"}, "actions": [
                at(20, 30),
                {"type": "pointerDown", "button": 0},
                {"type": "pause", "duration": 700},
                at(60, 50),
                {"type": "pointerUp", "button": 0}]}
        ]})),
    );
    let rect = json!([20, 30, 61, 51]);
    let shown = d.wait("the rectangle", |s| {
        s["region"]["rect"] == rect || s["state"] == "done"
    });
    assert_eq!(
        shown["region"]["rect"], rect,
        "the render ended first: {shown}"
    );
    drop(d);
    drop(rp);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Makes docs/raypaint.png: the page with examples/showcase.ray rendered.
#[test]
#[ignore = "makes the README's screenshot"]
fn screenshot_for_the_readme() {
    if !have_browser() {
        return;
    }
    let dir = scratch("screenshot");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(root.join("examples/showcase.ray"), dir.join("showcase.ray")).unwrap();
    let rp = Raypaint::start(&dir, &["-q", "-R", "360", "240", "showcase.ray"]);
    let d = Driver::start(&dir.join("profile"));
    d.go(&rp.url);
    d.wait("the render done", |s| s["state"] == "done");
    let png = d.cmd("GET", "screenshot", None);
    std::fs::write(
        root.join("docs/raypaint.png"),
        base64_decode(png.as_str().unwrap()),
    )
    .unwrap();
    drop(d);
    drop(rp);
    let _ = std::fs::remove_dir_all(&dir);
}
