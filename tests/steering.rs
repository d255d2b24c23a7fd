//! Steering a render (raypaint's mouse) changes only the order of work:
//! the frame has the same pixels as an unsteered render, however the
//! steering moves while it runs.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayshade::render::{Focus, FocusMode, Observer, Pixel, Progress, Rect, Steering};
use rayshade::{Overrides, RenderSettings, Renderer};

/// Moves the steering as pixels arrive, and keeps the order they came in.
struct Mover<'a> {
    steering: &'a Steering,
    told: AtomicUsize,
    first_rows: Mutex<Vec<usize>>,
    width: usize,
}

impl Observer for Mover<'_> {
    fn progress(&self, _: Progress) {}

    fn pixels(&self, first: usize, pixels: &[Pixel]) {
        if pixels.len() == self.width {
            self.first_rows.lock().unwrap().push(first / self.width);
        }
        match self.told.fetch_add(1, Ordering::Relaxed) {
            20 => self.steering.set_focus(Some(Focus {
                x: 10,
                y: 100,
                mode: FocusMode::Single,
            })),
            90 => self.steering.set_focus(None),
            150 => self.steering.set_region(Some(Rect {
                x0: 40,
                y0: 30,
                x1: 90,
                y1: 80,
            })),
            400 => self.steering.set_focus(Some(Focus {
                x: 120,
                y: 20,
                mode: FocusMode::Super,
            })),
            _ => {}
        }
    }
}

#[test]
fn a_steered_frame_has_the_unsteered_pixels() {
    let text = include_str!("scenes/goblet.ray");
    let parsed = rayshade::load_scene("goblet.ray", text, &Default::default()).unwrap();
    let settings = RenderSettings::resolve(&parsed.scene.settings, &Overrides::default()).unwrap();
    let renderer = Renderer::new(&parsed.scene, &settings).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (whole, stats) = pool.install(|| renderer.render_frame(0, &|_| {}));
    assert!(stats.supersampled > 0, "the scene should be refined");

    let steering = Steering::new();
    let mover = Mover {
        steering: &steering,
        told: AtomicUsize::new(0),
        first_rows: Mutex::new(Vec::new()),
        width: whole.width,
    };
    let never = AtomicBool::new(false);
    let (steered, steered_stats) = pool
        .install(|| renderer.render_frame_steered(0, &mover, &never, None, Some(&steering)))
        .expect("not cancelled");
    assert!(steered.pixels == whole.pixels, "steering changed pixels");
    assert_eq!(steered.supersampled, whole.supersampled);
    assert_eq!(steered_stats.supersampled, stats.supersampled);

    // The steering did steer: coarse rows first (every 32nd: with two
    // threads, a row is told at most one row later than it was taken),
    // then rows near y = 100 once the focus was set.
    let rows = mover.first_rows.into_inner().unwrap();
    assert!(
        rows[..4].iter().all(|y| y.is_multiple_of(32)),
        "first rows: {:?}",
        &rows[..4]
    );
    // Rows taken before the focus moved (one per thread) may be told at
    // any time after; all the others come nearest the focus first.
    let after_focus = &rows[22..42];
    let near = after_focus
        .iter()
        .filter(|&&y| y.abs_diff(100) <= 16)
        .count();
    assert!(near >= 18, "rows after the focus: {after_focus:?}");
}
