//! What the raypaint tests share: a server started on a scene in a
//! folder of its own, plain HTTP over std's TcpStream, and the event
//! stream read as the page reads it.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use serde_json::Value;

pub fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("raypaint-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// rayshade's picture of `scene` (a file in `dir`) with `args`.
pub fn rayshade_png(dir: &Path, args: &[&str], scene: &str) -> Vec<u8> {
    let out = dir.join("rayshade-reference.png");
    let st = Command::new(env!("CARGO_BIN_EXE_rayshade"))
        .current_dir(dir)
        .args(["-q"])
        .args(args)
        .arg("-O")
        .arg(&out)
        .arg(scene)
        .status()
        .unwrap();
    assert!(st.success());
    std::fs::read(&out).unwrap()
}

pub struct Raypaint {
    pub child: Child,
    pub port: u16,
    pub url: String,
}

impl Drop for Raypaint {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Raypaint {
    /// Starts raypaint in `dir` with `args` and waits for its URL.
    pub fn start(dir: &Path, args: &[&str]) -> Raypaint {
        let mut child = Command::new(env!("CARGO_BIN_EXE_raypaint"))
            .current_dir(dir)
            .args(["--port", "0"])
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let url = line.trim().to_string();
        let port = url
            .strip_prefix("http://127.0.0.1:")
            .and_then(|r| r.trim_end_matches('/').parse().ok())
            .unwrap_or_else(|| panic!("no URL printed: {line:?}"));
        Raypaint { child, port, url }
    }

    /// GET (raw path, sent as is): status and body.
    pub fn get(&self, path: &str) -> (u16, Vec<u8>) {
        request(self.port, "GET", path, "")
    }

    /// The status events, as they come.
    pub fn statuses(&self) -> Receiver<Value> {
        let mut s = TcpStream::connect(("127.0.0.1", self.port)).unwrap();
        write!(
            s,
            "GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\nAccept: text/event-stream\r\n\r\n"
        )
        .unwrap();
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut event = String::new();
            for line in BufReader::new(s).lines() {
                let Ok(line) = line else { return };
                if let Some(e) = line.strip_prefix("event: ") {
                    event = e.to_string();
                } else if let Some(d) = line.strip_prefix("data: ")
                    && event == "status"
                    && tx.send(serde_json::from_str::<Value>(d).unwrap()).is_err()
                {
                    return;
                }
            }
        });
        rx
    }
}

pub fn request(port: u16, method: &str, path: &str, body: &str) -> (u16, Vec<u8>) {
    request_to(port, &format!("127.0.0.1:{port}"), method, path, body)
}

/// A request naming `host` in its `Host` header.
pub fn request_to(port: u16, host: &str, method: &str, path: &str, body: &str) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut all = Vec::new();
    s.read_to_end(&mut all).unwrap();
    let split = all
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("an HTTP response");
    let head = String::from_utf8_lossy(&all[..split]).to_string();
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap();
    (status, all[split + 4..].to_vec())
}

/// Waits for a status that `want` accepts.
pub fn wait_for(rx: &Receiver<Value>, what: &str, want: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut last = Value::Null;
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        match rx.recv_timeout(left) {
            Ok(s) if want(&s) => return s,
            Ok(s) => last = s,
            Err(_) => break,
        }
    }
    panic!("no status with {what}; the last was {last}");
}

/// Waits for render number `n` to be done.
pub fn wait_done(rx: &Receiver<Value>, n: u64) -> Value {
    wait_for(rx, &format!("render {n} done"), |s| {
        s["state"] == "done" && s["render"] == n
    })
}

pub const SCENE: &str = "screen 48 32\nsample 3\ncontrast .01 .01 .01\n\
    light 1 point 5 -5 5\nsphere 1 0 0 0\nplane 0 0 -1 0 0 1\n";
pub const EDITED: &str = "screen 48 32\nsample 3\ncontrast .01 .01 .01\n\
    light 1 point 5 -5 5\nsphere 1.4 .3 0 0 texture checker diffuse .9 .1 .1\n\
    plane 0 0 -1 0 0 1\n";
/// An error on line 3, column 1.
pub const BROKEN: &str = "screen 48 32\nlight 1 point 5 -5 5\nspher 1 0 0 0\n";
