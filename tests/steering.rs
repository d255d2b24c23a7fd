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

/// Keeps, for each refinement pass, the supersampled pixels in the order
/// they were told.
struct Refined {
    pass: AtomicUsize,
    width: usize,
    told: Mutex<Vec<(usize, usize, usize)>>,
}

impl Observer for Refined {
    fn progress(&self, p: Progress) {
        self.pass.store(p.pass as usize, Ordering::SeqCst);
    }

    fn pixels(&self, first: usize, pixels: &[Pixel]) {
        if pixels.len() == 1 {
            let pass = self.pass.load(Ordering::SeqCst);
            let (x, y) = (first % self.width, first / self.width);
            self.told.lock().unwrap().push((pass, x, y));
        }
    }
}

#[test]
fn refinement_stays_in_the_region_until_its_pixels_of_the_pass_are_done() {
    let text = include_str!("scenes/goblet.ray");
    let parsed = rayshade::load_scene("goblet.ray", text, &Default::default()).unwrap();
    let settings = RenderSettings::resolve(&parsed.scene.settings, &Overrides::default()).unwrap();
    let renderer = Renderer::new(&parsed.scene, &settings).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let region = Rect {
        x0: 60,
        y0: 40,
        x1: 180,
        y1: 120,
    };
    let steering = Steering::new();
    steering.set_region(Some(region));
    let observer = Refined {
        pass: AtomicUsize::new(0),
        width: settings.width(),
        told: Mutex::new(Vec::new()),
    };
    let never = AtomicBool::new(false);
    pool.install(|| renderer.render_frame_steered(0, &observer, &never, None, Some(&steering)))
        .expect("not cancelled");
    let told = observer.told.into_inner().unwrap();
    let inside = |&(_, x, y): &(usize, usize, usize)| {
        (region.x0..region.x1).contains(&x) && (region.y0..region.y1).contains(&y)
    };
    let passes: std::collections::BTreeSet<usize> = told.iter().map(|t| t.0).collect();
    let mut checked = 0;
    for pass in passes {
        let of_pass: Vec<_> = told.iter().filter(|t| t.0 == pass).collect();
        // Inside first, then outside. Threads take 16 pixels at a time, so
        // when the last of the region's are taken the other thread may
        // already be outside: at most two runs of the region's pixels are
        // told after the first outside one.
        let first_outside = of_pass
            .iter()
            .position(|t| !inside(t))
            .unwrap_or(of_pass.len());
        let late = of_pass[first_outside..]
            .iter()
            .filter(|t| inside(t))
            .count();
        assert!(
            late <= 2 * 16,
            "pass {pass}: {late} pixels of the region came after refinement left it"
        );
        checked += usize::from(first_outside > 0 && first_outside < of_pass.len());
    }
    assert!(
        checked > 0,
        "no pass refined both inside and outside the region"
    );
}
