//! raypaint against rayshade on the same scene and options: the time to
//! the first picture in the page, to the final one, and what the server,
//! the stream and the steering queue cost over the command. Each is a
//! whole process from its start; runs alternate, the fastest kept.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What one scene measured, in seconds.
pub struct PaintTimes {
    pub rayshade: f64,
    pub first_picture: f64,
    pub final_picture: f64,
    /// raypaint wrote the same bytes as rayshade.
    pub same_picture: bool,
}

impl PaintTimes {
    /// How much longer raypaint took to its final picture, in percent.
    pub fn overhead(&self) -> f64 {
        100.0 * (self.final_picture / self.rayshade - 1.0)
    }
}

/// Measures `scene` `repeat` times with the two programs (found beside
/// this one), writing their pictures into `out`.
pub fn measure(scene: &Path, out: &Path, repeat: u32) -> Result<PaintTimes, String> {
    let here = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
    let rayshade = here.with_file_name("rayshade");
    let raypaint = here.with_file_name("raypaint");
    for p in [&rayshade, &raypaint] {
        if !p.is_file() {
            return Err(format!(
                "{} is missing: build every program first (cargo build --release)",
                p.display()
            ));
        }
    }
    let name = scene
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scene");
    let (ray_png, paint_png) = (
        out.join(format!("{name}-rayshade.png")),
        out.join(format!("{name}-raypaint.png")),
    );
    let mut best: Option<PaintTimes> = None;
    for _ in 0..repeat {
        let start = Instant::now();
        let st = Command::new(&rayshade)
            .args(["-q", "-O"])
            .arg(&ray_png)
            .arg(scene)
            .status()
            .map_err(|e| format!("cannot run rayshade: {e}"))?;
        if !st.success() {
            return Err(format!("rayshade failed on {}", scene.display()));
        }
        let rayshade_time = start.elapsed().as_secs_f64();
        let (first, last) = paint_once(&raypaint, scene, &paint_png)?;
        let same = std::fs::read(&ray_png).ok() == std::fs::read(&paint_png).ok();
        let b = best.get_or_insert(PaintTimes {
            rayshade: f64::INFINITY,
            first_picture: f64::INFINITY,
            final_picture: f64::INFINITY,
            same_picture: true,
        });
        b.rayshade = b.rayshade.min(rayshade_time);
        b.first_picture = b.first_picture.min(first);
        b.final_picture = b.final_picture.min(last);
        b.same_picture &= same;
    }
    best.ok_or_else(|| "no run".to_string())
}

/// One raypaint run watched as a page watches it: seconds from its start
/// to the first pixels streamed and to the render's end.
fn paint_once(raypaint: &Path, scene: &Path, png: &Path) -> Result<(f64, f64), String> {
    let start = Instant::now();
    let mut child = Command::new(raypaint)
        .args(["--port", "0", "-q", "-O"])
        .arg(png)
        .arg(scene)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| format!("cannot run raypaint: {e}"))?;
    let result = watch(&mut child, start);
    let _ = child.kill();
    let _ = child.wait();
    result
}

fn watch(child: &mut std::process::Child, start: Instant) -> Result<(f64, f64), String> {
    let mut url = String::new();
    let stdout = child
        .stdout
        .take()
        .ok_or("raypaint has no standard output")?;
    BufReader::new(stdout)
        .read_line(&mut url)
        .map_err(|e| format!("raypaint printed no URL: {e}"))?;
    let addr = url
        .trim()
        .strip_prefix("http://")
        .map(|a| a.trim_end_matches('/').to_string())
        .ok_or_else(|| format!("raypaint printed no URL: {url:?}"))?;
    let mut s = TcpStream::connect(&addr).map_err(|e| format!("cannot connect to {addr}: {e}"))?;
    s.set_read_timeout(Some(Duration::from_secs(600))).ok();
    write!(
        s,
        "GET /events HTTP/1.1\r\nHost: {addr}\r\nAccept: text/event-stream\r\n\r\n"
    )
    .map_err(|e| e.to_string())?;
    let (mut event, mut first) = (String::new(), None);
    for line in BufReader::new(s).lines() {
        let line = line.map_err(|e| format!("the event stream broke: {e}"))?;
        if let Some(e) = line.strip_prefix("event: ") {
            event = e.to_string();
        } else if let Some(data) = line.strip_prefix("data: ") {
            let t = start.elapsed().as_secs_f64();
            match event.as_str() {
                "pixels" if first.is_none() => first = Some(t),
                "status" if data.contains(r#""state":"done""#) => {
                    return Ok((first.unwrap_or(t), t));
                }
                "status" if data.contains(r#""state":"error""#) => {
                    return Err(format!("raypaint reported an error: {data}"));
                }
                _ => {}
            }
        }
    }
    Err("the event stream ended before the render".into())
}
