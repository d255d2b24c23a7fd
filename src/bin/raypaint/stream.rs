//! The live picture and status every page sees, and their stream of
//! Server-Sent Events.
//!
//! The render threads write finished pixels into one shared canvas of
//! bytes (converted exactly as the PNG writer converts them) and note
//! which runs of pixels changed; a ticker sends what changed every
//! `TICK` to all pages at once, so a page gets a few dozen messages a
//! second however fast pixels come. A page that connects late gets the
//! whole canvas and the status first, under the same lock, so that it
//! misses nothing and sees nothing twice.

use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use rayshade::image::quantize::Quantizer;
use rayshade::render::{Pixel, Progress, RegionWork, Steering};
use serde_json::{Value, json};

/// How often changes are sent.
pub const TICK: Duration = Duration::from_millis(40);
/// Messages a page may fall behind by before it is dropped; its
/// EventSource reconnects and starts again from the whole picture.
const BACKLOG: usize = 512;
/// Runs of changed pixels closer than this are sent as one.
const MERGE_GAP: usize = 16;

/// One Server-Sent Event, ready to write.
pub type Message = Arc<str>;

/// The finished picture as written to the output file.
#[derive(Clone)]
pub struct Picture {
    pub bytes: Arc<Vec<u8>>,
    pub content_type: &'static str,
    /// The file's name, for the download.
    pub name: String,
}

pub struct Live {
    state: Mutex<State>,
    picture: Mutex<Option<Picture>>,
    /// What the page asks of the render, and how the render answers.
    steering: Arc<Steering>,
}

struct State {
    width: usize,
    height: usize,
    /// RGB bytes, row by row from the top.
    rgb: Vec<u8>,
    /// Changed pixel runs `[start, end)` not yet sent, in arrival order.
    dirty: Vec<(usize, usize)>,
    quantizer: Quantizer,
    status: Status,
    status_changed: bool,
    clients: Vec<SyncSender<Message>>,
}

#[derive(Clone, Debug, Default)]
struct Status {
    /// "loading", "rendering", "done", "error" or "stopped".
    state: &'static str,
    /// Counts the renders started, so a page tells a new one from the last.
    generation: u64,
    frame: i32,
    pass: u32,
    done: usize,
    total: usize,
    /// Eye rays of the passes before this one, and so far.
    rays_before: u64,
    rays: u64,
    /// All rays of a finished render (eye, shadow, reflected, refracted).
    total_rays: Option<u64>,
    started: Option<Instant>,
    /// Frozen when the render ends.
    elapsed: Option<f64>,
    error: Option<String>,
    picture: Option<String>,
    /// The rectangle the render is refining first, or has settled.
    region: Option<RegionWork>,
}

impl Live {
    pub fn new(steering: Arc<Steering>) -> Arc<Live> {
        Arc::new(Live {
            state: Mutex::new(State {
                width: 0,
                height: 0,
                rgb: Vec::new(),
                dirty: Vec::new(),
                quantizer: Quantizer::new(1.0),
                status: Status {
                    state: "loading",
                    ..Status::default()
                },
                status_changed: true,
                clients: Vec::new(),
            }),
            picture: Mutex::new(None),
            steering,
        })
    }

    fn state(&self) -> MutexGuard<'_, State> {
        // A panic elsewhere must not take the page down with it.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The scene is being read again.
    pub fn loading(&self) {
        let mut s = self.state();
        s.status.state = "loading";
        s.status_changed = true;
    }

    /// The scene cannot be rendered: `message` as the command prints it.
    /// The picture so far stays.
    pub fn error(&self, message: String) {
        let mut s = self.state();
        s.status.state = "error";
        s.status.error = Some(message);
        if s.status.elapsed.is_none() {
            s.status.elapsed = s.status.started.map(|t| t.elapsed().as_secs_f64());
        }
        s.status_changed = true;
    }

    /// A render of `width` x `height` starts. A canvas of the same size
    /// keeps the last picture under the new one as it comes.
    pub fn begin(&self, width: usize, height: usize, gamma: f64) {
        let mut s = self.state();
        s.quantizer = Quantizer::new(gamma);
        if (s.width, s.height) != (width, height) {
            s.width = width;
            s.height = height;
            s.rgb = vec![0; width * height * 3];
            s.dirty.clear();
            let m = event("size", &json!({"width": width, "height": height}));
            broadcast(&mut s, m);
        }
        let generation = s.status.generation + 1;
        s.status = Status {
            state: "rendering",
            generation,
            started: Some(Instant::now()),
            ..Status::default()
        };
        s.status_changed = true;
    }

    pub fn frame_started(&self, frame: i32) {
        let mut s = self.state();
        s.status.frame = frame;
        s.status.pass = 0;
        s.status.rays_before = 0;
        s.status.rays = 0;
        s.status_changed = true;
    }

    pub fn progress(&self, p: Progress) {
        let mut s = self.state();
        let st = &mut s.status;
        // A steered render refines in steps, several of one pass, each
        // starting from zero done.
        if st.pass != p.pass || (p.done == 0 && st.done != 0) {
            st.rays_before = st.rays;
            st.pass = p.pass;
        }
        st.done = p.done;
        st.total = p.total;
        st.rays = st.rays_before + (p.done * p.rays_per_pixel) as u64;
        s.status_changed = true;
    }

    /// Finished pixels from index `first` of the frame on.
    pub fn pixels(&self, first: usize, pixels: &[Pixel]) {
        let mut guard = self.state();
        let s = &mut *guard;
        self.send_region_change(s);
        let end = first + pixels.len();
        if end * 3 > s.rgb.len() {
            return;
        }
        for (k, p) in pixels.iter().enumerate() {
            let rgb = s.quantizer.rgb(&[p.color.r, p.color.g, p.color.b, p.alpha]);
            let i = (first + k) * 3;
            s.rgb[i..i + 3].copy_from_slice(&rgb);
        }
        match s.dirty.last_mut() {
            Some(last) if last.1 == first => last.1 = end,
            _ => s.dirty.push((first, end)),
        }
    }

    /// The render is over and its picture written.
    pub fn done(&self, picture: Picture, total_rays: u64) {
        // The picture first, so that a page told "done" can fetch it.
        *self.picture.lock().unwrap_or_else(|e| e.into_inner()) = Some(picture);
        {
            let mut s = self.state();
            let generation = s.status.generation;
            s.status.state = "done";
            s.status.total_rays = Some(total_rays);
            s.status.elapsed = s.status.started.map(|t| t.elapsed().as_secs_f64());
            s.status.picture = Some(format!("/picture.png?render={generation}"));
            s.status_changed = true;
        }
        // At once rather than at the next tick: the last pixels and the end.
        self.flush();
    }

    /// The render was stopped (Ctrl-C).
    pub fn stopped(&self) {
        let mut s = self.state();
        s.status.state = "stopped";
        s.status.elapsed = s.status.started.map(|t| t.elapsed().as_secs_f64());
        s.status_changed = true;
    }

    /// The last finished picture.
    pub fn picture(&self) -> Option<Picture> {
        self.picture
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// A new page: the picture so far and the status, then what changes.
    pub fn subscribe(&self) -> Receiver<Message> {
        let mut s = self.state();
        let (tx, rx) = sync_channel(BACKLOG);
        let whole = [(0, s.width * s.height)];
        let mut first = vec![event(
            "size",
            &json!({"width": s.width, "height": s.height}),
        )];
        if s.width * s.height > 0 {
            first.push(pixels_event(&s.rgb, &whole));
        }
        first.push(event("status", &status_json(&s.status)));
        for m in first {
            let _ = tx.try_send(m);
        }
        s.clients.push(tx);
        rx
    }

    /// Sends what changed since the last tick to every page.
    pub fn flush(&self) {
        let mut s = self.state();
        self.send_region_change(&mut s);
        send_pixels(&mut s);
        if s.status.state == "rendering" {
            // The clock moves even when no pixel comes.
            s.status_changed = true;
        }
        if s.status_changed {
            send_status(&mut s);
        }
    }

    /// When the render's stand with the rectangle has changed: the pixels
    /// given before the change, then the status, at once. The render
    /// gives every pixel of a rectangle before it says it has settled it,
    /// and refines elsewhere only after, so a page told it is settled has
    /// all of its pixels and none finished since (waiting for the tick
    /// would send those with them, ahead of the status).
    fn send_region_change(&self, s: &mut State) {
        let region = self.steering.region_work();
        if region != s.status.region {
            send_pixels(s);
            s.status.region = region;
            send_status(s);
        }
    }

    /// Sends a comment to every page (keeps idle connections open, and
    /// finds pages that have gone).
    pub fn keepalive(&self) {
        let mut s = self.state();
        broadcast(&mut s, Arc::from(": keepalive\n\n"));
    }

    /// Every `TICK`, for ever.
    pub fn run_ticker(self: Arc<Live>) {
        let mut last_ping = Instant::now();
        loop {
            std::thread::sleep(TICK);
            self.flush();
            if last_ping.elapsed() > Duration::from_secs(15) {
                last_ping = Instant::now();
                self.keepalive();
            }
        }
    }
}

/// The pixels changed since they were last sent, to every page.
fn send_pixels(s: &mut State) {
    if !s.dirty.is_empty() {
        let runs = merge(std::mem::take(&mut s.dirty));
        let m = pixels_event(&s.rgb, &runs);
        broadcast(s, m);
    }
}

fn send_status(s: &mut State) {
    s.status_changed = false;
    let m = event("status", &status_json(&s.status));
    broadcast(s, m);
}

/// Sends to every page; a page that has gone or fallen too far behind is
/// dropped (never waited for: the render must not stop for a page).
fn broadcast(s: &mut State, m: Message) {
    s.clients.retain(|c| match c.try_send(m.clone()) {
        Ok(()) => true,
        Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => false,
    });
}

fn event(name: &str, data: &Value) -> Message {
    Arc::from(format!("event: {name}\ndata: {data}\n\n"))
}

/// `{"runs": [[first, "base64 RGB bytes"], ...]}`.
fn pixels_event(rgb: &[u8], runs: &[(usize, usize)]) -> Message {
    let runs: Vec<Value> = runs
        .iter()
        .map(|&(a, b)| json!([a, base64(&rgb[a * 3..b * 3])]))
        .collect();
    event("pixels", &json!({ "runs": runs }))
}

fn status_json(st: &Status) -> Value {
    let elapsed = st
        .elapsed
        .or_else(|| st.started.map(|t| t.elapsed().as_secs_f64()))
        .unwrap_or(0.0);
    json!({
        "state": st.state,
        "render": st.generation,
        "frame": st.frame,
        "pass": st.pass,
        "done": st.done,
        "total": st.total,
        "eye_rays": st.rays,
        "rays": st.total_rays,
        "elapsed": elapsed,
        "error": st.error,
        "picture": st.picture,
        "region": st.region.map(|r| json!({
            "rect": [r.rect.x0, r.rect.y0, r.rect.x1, r.rect.y1],
            "settled": r.settled,
        })),
    })
}

/// Sorted, overlapping and nearly touching runs joined (a refinement pass
/// finishes scattered pixels; one run per pixel would mostly be overhead).
fn merge(mut runs: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    runs.sort_unstable();
    let mut out: Vec<(usize, usize)> = Vec::with_capacity(runs.len());
    for (a, b) in runs {
        match out.last_mut() {
            Some(last) if a <= last.1 + MERGE_GAP => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

/// Standard base64 with padding (what the page's `atob` reads).
pub fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(ABC[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_is_the_standard_one() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64(&[255, 0, 254]), "/wD+");
    }

    #[test]
    fn near_runs_are_joined_and_far_ones_kept() {
        assert_eq!(
            merge(vec![(40, 41), (0, 10), (5, 12), (100, 101)]),
            [(0, 12), (40, 41), (100, 101)]
        );
    }

    #[test]
    fn a_late_page_gets_the_picture_so_far_then_the_changes() {
        let live = Live::new(Arc::new(Steering::new()));
        live.begin(2, 1, 1.0);
        let px = Pixel {
            color: rayshade::math::rgb(1.0, 0.5, 0.0),
            alpha: 1.0,
        };
        live.pixels(1, &[px]);
        live.flush();
        let rx = live.subscribe();
        let first: Vec<Message> = rx.try_iter().collect();
        assert!(first[0].starts_with("event: size\ndata: {\"height\":1,\"width\":2}"));
        // Pixel 0 black, pixel 1 as the quantizer makes it.
        let q = Quantizer::new(1.0).rgb(&[1.0, 0.5, 0.0, 1.0]);
        let want = base64(&[0, 0, 0, q[0], q[1], q[2]]);
        assert!(first[1].contains(&want), "{}", first[1]);
        assert!(first[2].starts_with("event: status"));
        live.pixels(0, &[px]);
        live.flush();
        let next: Vec<Message> = rx.try_iter().collect();
        assert!(next[0].contains("[[0,"), "{}", next[0]);
    }
}
