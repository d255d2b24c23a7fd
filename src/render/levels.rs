//! Refinement pixel by pixel, for steered renders (raypaint): rayshade's
//! contrast passes, run as far ahead inside the rectangle the user drew as
//! its pixels allow, while the rest of the picture waits.
//!
//! A refinement pass supersamples each pixel, not yet supersampled, that
//! lies in the four-neighbourhood of an interior pixel whose neighbourhood
//! showed too much contrast after the pass before. So whether pixel p is
//! refined in pass k depends only on the pixels within two steps of it
//! (Manhattan distance 2) as pass k - 1 left them, and a supersampled
//! pixel's value depends on nothing but the pixel itself (its first sample
//! is reused, its random stream is its own). Each pixel can therefore be
//! decided through pass k as soon as its neighbours within two steps are
//! decided through pass k - 1, in any order, and the frame still ends with
//! exactly the pixels of the whole-frame passes.
//!
//! Deciding a rectangle through pass k needs its surroundings decided
//! through pass k - 1, two pixels further out, and so on: the work for a
//! rectangle is a cone, two pixels wider for each pass below. The
//! rectangle is settled when a pass finds nothing to refine within two
//! pixels of it: then the next pass cannot refine anything inside it, and
//! the render goes on with the rest of the picture. (Refinement spreads two
//! pixels a pass, so a chain of refinements starting far outside could
//! still reach it later; in rayshade's pictures such chains are short.)

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

use super::steer::{FocusMode, Queue, Rect, RegionWork, Steering, Wishes};
use super::{
    Checkpoint, FrameTiming, Observer, PixState, Pixel, Progress, RenderStats, Renderer,
    SUPERSAMPLED_RUN, Shader, excessive_contrast,
};
use crate::math::Color;

/// Marks a pixel never supersampled (so far).
const NOT_SUPER: u32 = u32::MAX;

/// Half the side of the square that holding the right button supersamples
/// first.
const FOCUS_REACH: usize = 8;

/// How far each pixel has got, in passes counted from where refinement
/// started (pass 1 is the checkpoint's `round`).
struct Levels {
    frame: Rect,
    /// Passes through which each pixel is decided.
    level: Vec<u32>,
    /// The pass in which each pixel was supersampled; 0 if it already was
    /// when refinement started, `NOT_SUPER` if it has not been.
    sup: Vec<u32>,
    /// Pixels and states as refinement started: a pixel supersampled in
    /// pass j had these values in the passes before j.
    base: Vec<Pixel>,
    base_states: Vec<PixState>,
    /// Rectangles settled, which no longer come first.
    settled: Vec<Rect>,
}

enum Step {
    Done,
    /// Cancelled, or the steering asked for another place first.
    Stopped,
}

impl Levels {
    fn new(ck: &Checkpoint) -> Levels {
        let sup = ck
            .states
            .iter()
            .map(|s| if *s == PixState::Super { 0 } else { NOT_SUPER })
            .collect();
        Levels {
            frame: Rect::frame(ck.width, ck.height),
            level: vec![0; ck.pixels.len()],
            sup,
            base: ck.pixels.clone(),
            base_states: ck.states.clone(),
            settled: Vec::new(),
        }
    }

    fn width(&self) -> usize {
        self.frame.x1
    }

    fn indices(&self, r: Rect) -> impl Iterator<Item = usize> + '_ {
        let w = self.width();
        (r.y0..r.y1).flat_map(move |y| (r.x0..r.x1).map(move |x| y * w + x))
    }

    /// Pixel `q`'s colour as pass `k` left it.
    fn color(&self, ck: &Checkpoint, q: usize, k: u32) -> Color {
        if self.sup[q] <= k {
            ck.pixels[q].color
        } else {
            self.base[q].color
        }
    }

    fn min_level(&self, r: Rect) -> u32 {
        self.indices(r).map(|i| self.level[i]).min().unwrap_or(0)
    }

    fn refined_in(&self, r: Rect, pass: u32) -> bool {
        self.indices(r).any(|i| self.sup[i] == pass)
    }

    /// What to refine first: the square under a held right button, then
    /// the rectangle, unless settled; `None` for the whole picture.
    fn target(&self, wishes: &Wishes) -> Option<Rect> {
        let square = wishes
            .focus
            .filter(|f| f.mode == FocusMode::Super)
            .map(|f| Rect {
                x0: f.x.saturating_sub(FOCUS_REACH),
                y0: f.y.saturating_sub(FOCUS_REACH),
                x1: f.x.saturating_add(FOCUS_REACH + 1),
                y1: f.y.saturating_add(FOCUS_REACH + 1),
            });
        [square, wishes.region]
            .into_iter()
            .flatten()
            .map(|r| r.clip(self.frame))
            .find(|r| !r.is_empty() && !self.settled.contains(r))
    }

    /// The checkpoint of what is decided everywhere: passes through the
    /// lowest level; pixels supersampled beyond it go back to their first
    /// sample (they are sampled again, to the same value, on resuming).
    fn save(&self, ck: &mut Checkpoint, first_round: u32) {
        let m = self.level.iter().copied().min().unwrap_or(0);
        for i in 0..ck.pixels.len() {
            if self.sup[i] != NOT_SUPER && self.sup[i] > m {
                ck.pixels[i] = self.base[i];
                ck.states[i] = self.base_states[i];
            }
        }
        ck.round = first_round + m;
        ck.todo.clear();
    }
}

impl Renderer<'_> {
    /// Refines `ck` (its first pass done, no pass half done) to the end,
    /// doing first what `steering` asks; false when cancelled, with `ck`
    /// left as a checkpoint to continue from.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn refine_steered(
        &self,
        shader: &Shader<'_>,
        timing: &FrameTiming,
        ck: &mut Checkpoint,
        steering: &Steering,
        observer: &dyn Observer,
        cancel: &AtomicBool,
    ) -> bool {
        let first_round = ck.round;
        let mut lv = Levels::new(ck);
        let run = Run {
            renderer: self,
            shader,
            timing,
            steering,
            observer,
            cancel,
            first_round,
        };
        loop {
            if cancel.load(Ordering::Relaxed) {
                lv.save(ck, first_round);
                return false;
            }
            let (_, wishes) = steering.wishes();
            let target = lv.target(&wishes);
            let region = wishes.region.map(|r| r.clip(lv.frame));
            steering.set_region_work(region.map(|rect| RegionWork {
                rect,
                settled: lv.settled.contains(&rect),
            }));
            // The rectangle is checked with the two pixels around it whose
            // refinement could spread into it.
            let window = target.map_or(lv.frame, |r| r.grow(2, lv.frame));
            let pass = lv.min_level(window) + 1;
            if let Step::Stopped = run.bring(&mut lv, ck, window, pass, target) {
                continue;
            }
            if !lv.refined_in(window, pass) {
                match target {
                    Some(r) => lv.settled.push(r),
                    // Nothing refined anywhere: no later pass can refine.
                    None => break,
                }
            }
        }
        ck.round = first_round + lv.level.iter().copied().min().unwrap_or(0);
        true
    }
}

/// One steered refinement's fixed parts.
struct Run<'r, 's> {
    renderer: &'r Renderer<'s>,
    shader: &'r Shader<'s>,
    timing: &'r FrameTiming,
    steering: &'r Steering,
    observer: &'r dyn Observer,
    cancel: &'r AtomicBool,
    first_round: u32,
}

impl Run<'_, '_> {
    /// Decides `window` through `pass`, its cone first: the window widened
    /// by two pixels for each pass below.
    fn bring(
        &self,
        lv: &mut Levels,
        ck: &mut Checkpoint,
        window: Rect,
        pass: u32,
        target: Option<Rect>,
    ) -> Step {
        for j in 1..=pass {
            let reach = 2 * (pass - j) as usize;
            let part = window.grow(reach, lv.frame);
            if let Step::Stopped = self.step(lv, ck, part, j, target) {
                return Step::Stopped;
            }
        }
        Step::Done
    }

    /// Decides the pixels of `part` not yet decided through pass `j`, all
    /// of them decided through `j - 1`, as are those within two pixels.
    fn step(
        &self,
        lv: &mut Levels,
        ck: &mut Checkpoint,
        part: Rect,
        j: u32,
        target: Option<Rect>,
    ) -> Step {
        let todo: Vec<usize> = lv.indices(part).filter(|&i| lv.level[i] < j).collect();
        if todo.is_empty() {
            return Step::Done;
        }
        let contrast = self.renderer.settings.contrast;
        let excessive = Excessive::new(lv, ck, part.grow(1, lv.frame), j - 1, contrast);
        let (w, h) = (lv.frame.x1, lv.frame.y1);
        let mut refine = Vec::new();
        for &i in &todo {
            debug_assert_eq!(lv.level[i], j - 1);
            if lv.sup[i] == NOT_SUPER && excessive.near(i, w, h) {
                refine.push(i as u32);
            } else {
                lv.level[i] = j;
            }
        }
        if refine.is_empty() {
            return Step::Done;
        }
        let (done, stats) = self.supersample(lv, ck, &refine, j, target);
        ck.stats.add(&stats);
        let all = done.len() == refine.len();
        for (i, p) in done {
            ck.pixels[i] = p;
            ck.states[i] = PixState::Super;
            lv.sup[i] = j;
            lv.level[i] = j;
        }
        if all { Step::Done } else { Step::Stopped }
    }

    /// Supersamples `refine` in the steering's order, until done, cancelled
    /// or asked for another target than `target`.
    fn supersample(
        &self,
        lv: &Levels,
        ck: &Checkpoint,
        refine: &[u32],
        j: u32,
        target: Option<Rect>,
    ) -> (Vec<(usize, Pixel)>, RenderStats) {
        let r = self.renderer;
        let (w, h) = (ck.width, ck.height);
        let progress = |done| Progress {
            pass: self.first_round - 1 + j,
            done,
            total: refine.len(),
            rays_per_pixel: r.sampling.side * r.sampling.side,
        };
        self.observer.progress(progress(0));
        let interest: Vec<f64> = refine
            .iter()
            .map(|&i| r.interest(w, h, &ck.pixels, i as usize))
            .collect();
        let queue = Queue::pixels(self.steering, w, refine.to_vec(), &interest);
        let version = AtomicU64::new(self.steering.version());
        // Whether the steering now wants something else first (looked at
        // only when it has changed).
        let elsewhere = || {
            let now = self.steering.version();
            now != version.swap(now, Ordering::Relaxed)
                && lv.target(&self.steering.wishes().1) != target
        };
        let stopped = AtomicBool::new(false);
        let told = AtomicUsize::new(0);
        let total = Mutex::new(RenderStats::default());
        let found = Mutex::new(Vec::with_capacity(refine.len()));
        rayon::broadcast(|_| {
            let mut wk = r.worker(&total);
            let (mut got, mut mine) = (Vec::new(), Vec::new());
            'work: loop {
                queue.take(SUPERSAMPLED_RUN, &mut got);
                if got.is_empty() {
                    break;
                }
                for &(i, _) in &got {
                    if self.cancel.load(Ordering::Relaxed) || stopped.load(Ordering::Relaxed) {
                        break 'work;
                    }
                    if elsewhere() {
                        stopped.store(true, Ordering::Relaxed);
                        break 'work;
                    }
                    let i = i as usize;
                    let p = r.refine_pixel(self.shader, self.timing, ck, 0, i, &mut wk);
                    self.observer.pixels(i, std::slice::from_ref(&p));
                    self.observer
                        .progress(progress(told.fetch_add(1, Ordering::Relaxed) + 1));
                    mine.push((i, p));
                }
            }
            if let Ok(mut f) = found.lock() {
                f.append(&mut mine);
            }
        });
        (
            found.into_inner().unwrap_or_default(),
            total.into_inner().unwrap_or_default(),
        )
    }
}

/// Which interior pixels of an area had too much contrast in their
/// four-neighbourhood as a pass left them.
struct Excessive {
    area: Rect,
    flags: Vec<bool>,
}

impl Excessive {
    fn new(lv: &Levels, ck: &Checkpoint, area: Rect, pass: u32, contrast: Color) -> Excessive {
        let (w, h) = (lv.frame.x1, lv.frame.y1);
        let mut flags = Vec::with_capacity((area.x1 - area.x0) * (area.y1 - area.y0));
        for y in area.y0..area.y1 {
            for x in area.x0..area.x1 {
                let interior = x > 0 && y > 0 && x + 1 < w && y + 1 < h;
                flags.push(
                    interior && {
                        let i = y * w + x;
                        let around = [i - w, i - 1, i, i + 1, i + w].map(|q| lv.color(ck, q, pass));
                        excessive_contrast(&around, contrast)
                    },
                );
            }
        }
        Excessive { area, flags }
    }

    /// Whether pixel `i` or one of its four neighbours is flagged.
    fn near(&self, i: usize, w: usize, h: usize) -> bool {
        let (x, y) = (i % w, i / w);
        let flagged = |x: usize, y: usize| {
            self.area.contains(x, y)
                && self.flags[(y - self.area.y0) * (self.area.x1 - self.area.x0) + x - self.area.x0]
        };
        flagged(x, y)
            || (x > 0 && flagged(x - 1, y))
            || flagged(x + 1, y)
            || (y > 0 && flagged(x, y - 1))
            || (y + 1 < h && flagged(x, y + 1))
    }
}
