//! Steering a render (raypaint's mouse) changes only the order of work:
//! the frame has the same pixels as an unsteered render, however the
//! steering moves while it runs.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayshade::render::{Checkpoint, Focus, FocusMode, Observer, Pixel, Progress, Rect, Steering};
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

/// Follows a steered render: the picture as told so far, the refined
/// pixels told before the rectangle was settled, the rectangle's pixels
/// as they stood when it was, and the pixels refined after.
struct Refined<'a> {
    steering: &'a Steering,
    width: usize,
    region: Rect,
    state: Mutex<Watch>,
    /// Cancels the render when this many pixels have been refined.
    cancel_after: Option<(usize, &'a AtomicBool)>,
}

#[derive(Default)]
struct Watch {
    picture: Vec<Pixel>,
    before: Vec<(usize, usize)>,
    at_settling: Option<Vec<Pixel>>,
    after: usize,
    refined: usize,
}

impl Observer for Refined<'_> {
    fn progress(&self, _: Progress) {}

    fn pixels(&self, first: usize, pixels: &[Pixel]) {
        let mut st = self.state.lock().unwrap();
        let end = first + pixels.len();
        if st.picture.len() < end {
            st.picture.resize(end.max(self.width), Pixel::default());
        }
        if pixels.len() == 1 {
            st.refined += 1;
            let settled = self.steering.region_work().is_some_and(|r| r.settled);
            if settled && st.at_settling.is_none() {
                st.at_settling = Some(region_pixels(&st.picture, self.width, self.region));
            }
            if settled {
                st.after += 1;
            } else {
                st.before.push((first % self.width, first / self.width));
            }
            if let Some((n, cancel)) = self.cancel_after
                && st.refined >= n
            {
                cancel.store(true, Ordering::SeqCst);
            }
        }
        st.picture[first..end].copy_from_slice(pixels);
    }
}

fn region_pixels(picture: &[Pixel], width: usize, r: Rect) -> Vec<Pixel> {
    (r.y0..r.y1)
        .flat_map(|y| (r.x0..r.x1).map(move |x| y * width + x))
        .map(|i| picture[i])
        .collect()
}

/// The goblet, and its frame rendered whole with the refinement passes
/// it took.
fn goblet() -> (rayshade::lang::parser::Parsed, RenderSettings) {
    let text = include_str!("scenes/goblet.ray");
    let parsed = rayshade::load_scene("goblet.ray", text, &Default::default()).unwrap();
    let settings = RenderSettings::resolve(&parsed.scene.settings, &Overrides::default()).unwrap();
    (parsed, settings)
}

#[test]
fn refinement_stays_around_the_rectangle_until_it_is_settled() {
    let (parsed, settings) = goblet();
    let renderer = Renderer::new(&parsed.scene, &settings).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let passes = Mutex::new(std::collections::BTreeSet::new());
    let (whole, _) = pool.install(|| {
        renderer.render_frame(0, &|p: Progress| {
            passes.lock().unwrap().insert(p.pass);
        })
    });
    let refinement_passes = passes.into_inner().unwrap().len() - 1;
    assert!(refinement_passes >= 2, "the goblet should take passes");

    let region = Rect {
        x0: 60,
        y0: 40,
        x1: 180,
        y1: 120,
    };
    let steering = Steering::new();
    steering.set_region(Some(region));
    let observer = Refined {
        steering: &steering,
        width: whole.width,
        region,
        state: Mutex::new(Watch::default()),
        cancel_after: None,
    };
    let never = AtomicBool::new(false);
    let (steered, _) = pool
        .install(|| renderer.render_frame_steered(0, &observer, &never, None, Some(&steering)))
        .expect("not cancelled");
    assert!(steered.pixels == whole.pixels, "steering changed pixels");
    let watch = observer.state.into_inner().unwrap();

    // Deciding a pass inside takes the pass before two pixels further
    // out, down to the first: refinement reaches at most two pixels a
    // pass beyond the rectangle and the two around it.
    let reach = 2 * refinement_passes + 2;
    let bound = Rect {
        x0: region.x0 - reach,
        y0: region.y0 - reach,
        x1: region.x1 + reach,
        y1: region.y1 + reach,
    };
    let strays: Vec<_> = watch
        .before
        .iter()
        .filter(|&&(x, y)| !bound.contains(x, y))
        .collect();
    assert!(strays.is_empty(), "refined outside: {strays:?}");
    assert!(!watch.before.is_empty() && watch.after > 0);
    // Settled means done: the rectangle then held its final pixels.
    let at_settling = watch.at_settling.expect("the rectangle was settled");
    assert!(
        at_settling == region_pixels(&whole.pixels, whole.width, region),
        "the rectangle changed after it was settled"
    );
}

#[test]
fn a_steered_render_cancelled_mid_refinement_continues_to_the_same_pixels() {
    let (parsed, settings) = goblet();
    let renderer = Renderer::new(&parsed.scene, &settings).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (whole, _) = pool.install(|| renderer.render_frame(0, &|_| {}));
    let region = Rect {
        x0: 100,
        y0: 20,
        x1: 150,
        y1: 90,
    };
    let steering = Steering::new();
    steering.set_region(Some(region));
    let never = AtomicBool::new(false);
    // Cancelled after `n` refined pixels.
    let cancelled = |n: usize, resume: Option<Checkpoint>| {
        let cancel = AtomicBool::new(false);
        let observer = Refined {
            steering: &steering,
            width: whole.width,
            region,
            state: Mutex::new(Watch::default()),
            cancel_after: Some((n, &cancel)),
        };
        *pool
            .install(|| {
                renderer.render_frame_steered(0, &observer, &cancel, resume, Some(&steering))
            })
            .expect_err("cancelled")
    };
    for n in [50, 400, 1500] {
        let ck = cancelled(n, None);
        // Continued steered, once after a second cancel, and unsteered.
        let twice = cancelled(n, Some(ck.clone()));
        for (how, ck, steer) in [
            ("steered", ck.clone(), Some(&steering)),
            ("steered after a second cancel", twice, Some(&steering)),
            ("unsteered", ck, None),
        ] {
            let (frame, _) = pool
                .install(|| renderer.render_frame_steered(0, &|_| {}, &never, Some(ck), steer))
                .expect("not cancelled");
            assert!(
                frame.pixels == whole.pixels,
                "cancelled after {n}, continued {how}: other pixels"
            );
        }
    }
}
