//! Rendering a frame: rayshade's adaptive supersampling (raytrace.c),
//! spread over all cores.
//!
//! Every pixel first gets one sample (its sample slot chosen at random, as
//! rayshade does); the border pixels are fully sampled. Then, while any
//! interior pixel differs from its four neighbours by more than the contrast
//! threshold (per channel, (max-min)/(max+min)), those five pixels are fully
//! sampled (samples x samples jittered positions, the first sample reused).
//! Rayshade does this scanline by scanline; here each pass covers the whole
//! image. That reaches a fixed point over the whole picture, where rayshade
//! never returns to a line once the next one is refined, so more pixels end
//! up supersampled (about a seventh more on a checkered floor seen at a
//! grazing angle): without jitter this is now the main difference from the
//! C program's pictures.
//!
//! Each pixel draws its random numbers from its own stream, seeded from
//! (frame, x, y), so the picture does not depend on the thread count. Only
//! the first pass's sample slot without jitter comes from rayshade's own
//! sequence, which then is a function of the pixel's place alone (see
//! `unjittered_slot_draw`).

pub mod band;
pub mod camera;
pub mod checkpoint;
mod error;
mod levels;
pub mod settings;
pub mod steer;

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::math::{Color, EPSILON, Ray};
use crate::random::Drand48;
use crate::scene::Scene;
use crate::shade::{RayInfo, ShadeCtx, ShadeOptions, ShadeStats, Shader, ShadowCache};
use camera::Camera;
pub use checkpoint::Checkpoint;
pub use error::{CameraError, CheckpointError, RenderError};
use settings::RenderSettings;
use steer::Queue;
pub use steer::{Focus, FocusMode, Rect, RegionWork, Steering};

/// Eye rays made at a time in the first pass (see its loop).
const EYE_BATCH: usize = 32;

/// A pixel's first eye ray, made before it is traced: the pixel, its
/// random numbers as they stand after the ray was made, and its sample.
struct FirstRay {
    x: usize,
    rng: Drand48,
    slot: usize,
    ray: Ray,
    number: i32,
}

/// Pixels a thread takes at a time in a supersampling pass. Rayon stops
/// splitting work once it has a few pieces per thread, and a piece that has
/// started cannot be shared: with the default splitting, one thread could
/// be left with a quarter of the pass while the other had nothing to do.
const SUPERSAMPLED_RUN: usize = 16;

/// Rayshade's sample orderings: slot i of the sample grid (row-major) gets
/// sample number TABLE[i], which decides its time in the shutter interval,
/// its lens position and its extended-light position.
const SAMPLE_NUMBERS: [&[i32]; 8] = [
    &[0],
    &[0, 2, 3, 1],
    &[0, 2, 7, 6, 5, 1, 3, 8, 4],
    &[0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5],
    &[
        0, 8, 23, 17, 2, 19, 12, 4, 20, 15, 3, 21, 16, 9, 6, 14, 10, 24, 1, 13, 22, 7, 18, 11, 5,
    ],
    &[
        6, 32, 3, 34, 35, 1, 7, 11, 27, 28, 8, 30, 24, 14, 16, 15, 23, 19, 13, 20, 22, 21, 17, 18,
        25, 29, 10, 9, 26, 12, 36, 5, 33, 4, 2, 31,
    ],
    &[
        22, 47, 16, 41, 10, 35, 4, 5, 23, 48, 17, 42, 11, 29, 30, 6, 24, 49, 18, 36, 12, 13, 31, 7,
        25, 43, 19, 37, 38, 14, 32, 1, 26, 44, 20, 21, 39, 8, 33, 2, 27, 45, 46, 15, 40, 9, 34, 3,
        28,
    ],
    &[
        8, 58, 59, 5, 4, 62, 63, 1, 49, 15, 14, 52, 53, 11, 10, 56, 41, 23, 22, 44, 45, 19, 18, 48,
        32, 34, 35, 29, 28, 38, 39, 25, 40, 26, 27, 37, 36, 30, 31, 33, 17, 47, 46, 20, 21, 43, 42,
        24, 9, 55, 54, 12, 13, 51, 50, 16, 64, 2, 3, 61, 60, 6, 7, 57,
    ],
];

/// How far a frame has got, as the progress callback is told. A frame is
/// a first pass of one sample per pixel, then refinement passes, each of
/// which supersamples the pixels whose neighbourhood shows too much
/// contrast; how many a refinement pass takes is known only when it starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// 0 for the first pass, then 1, 2... for the refinement passes.
    pub pass: u32,
    /// Pixels of this pass finished so far.
    pub done: usize,
    /// Pixels this pass renders in all.
    pub total: usize,
    /// Eye rays each pixel of this pass takes: 1 in the first pass,
    /// samples x samples in a refinement pass.
    pub rays_per_pixel: usize,
}

/// What the caller of a render hears as it goes, from any thread.
pub trait Observer: Sync {
    /// As each pass starts and as its pixels are finished.
    fn progress(&self, progress: Progress);

    /// Pixels whose value is now known, starting at index `first` (row
    /// by row from the top): a whole row of the first pass, or one pixel
    /// a refinement pass supersampled. A value may be replaced by a later
    /// pass; the last one given is the frame's.
    fn pixels(&self, first: usize, pixels: &[Pixel]) {
        let _ = (first, pixels);
    }
}

/// A progress callback alone is an observer.
impl<F: Fn(Progress) + Sync> Observer for F {
    fn progress(&self, progress: Progress) {
        self(progress)
    }
}

/// A rendered pixel: colour and coverage (1 where something was hit).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pixel {
    pub color: Color,
    pub alpha: f64,
}

/// A rendered frame, row 0 at the top.
#[derive(Clone, Debug)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<Pixel>,
    /// Which pixels got full sampling (rayshade's sample map, `-m`).
    pub supersampled: Vec<bool>,
}

/// Statistics of a render.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderStats {
    pub shade: ShadeStats,
    pub supersampled: u64,
}

impl RenderStats {
    pub fn add(&mut self, o: &RenderStats) {
        self.shade.add(&o.shade);
        self.supersampled += o.supersampled;
    }
}

/// Converts a rendered frame to a picture for the image writers. The two
/// pixel types have the same layout, so the frame's memory is reused
/// rather than a second picture-sized buffer allocated and filled.
pub fn frame_to_picture(frame: Frame) -> crate::image::Picture {
    crate::image::Picture {
        width: frame.width,
        height: frame.height,
        pixels: frame
            .pixels
            .into_iter()
            .map(|p| [p.color.r, p.color.g, p.color.b, p.alpha])
            .collect(),
    }
}

/// How sampling is set up for one run (rayshade's `Sampling`).
#[derive(Clone, Debug)]
pub struct Sampling {
    pub side: usize,
    pub total: usize,
    pub filterwidth: f64,
    pub filterdelta: f64,
    /// Filter weight of each sample slot, indexed [x][y].
    pub filter: Vec<Vec<f64>>,
    pub numbers: Vec<i32>,
}

impl Sampling {
    pub fn new(side: usize, gaussian: bool, width: f64) -> Sampling {
        let side = side.max(1);
        let total = side * side;
        let spacing = 1.0 / side as f64;
        let mut filter = vec![vec![1.0 / total as f64; side]; side];
        if gaussian {
            let start = -0.5 * width + 0.5 * width * spacing;
            let mut norm = 0.0;
            let mut u = start;
            for col in filter.iter_mut() {
                let mut v = start;
                for w in col.iter_mut() {
                    *w = (-0.5 * (u * u + v * v)).exp();
                    norm += *w;
                    v += spacing * width;
                }
                u += spacing * width;
            }
            for w in filter.iter_mut().flatten() {
                *w /= norm;
            }
        }
        Sampling {
            side,
            total,
            filterwidth: width,
            filterdelta: width * spacing,
            filter,
            numbers: SAMPLE_NUMBERS[side - 1].to_vec(),
        }
    }
}

/// Everything needed to render frames of one scene.
pub struct Renderer<'s> {
    pub scene: &'s Scene,
    pub settings: &'s RenderSettings,
    pub camera: Camera,
    pub sampling: Sampling,
    shade_opts: ShadeOptions,
}

/// Per-pixel sampling state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixState {
    /// Not rendered yet.
    Todo,
    /// One sample taken, in this slot (at most 8 x 8 of them).
    Single(u8),
    Super,
}

/// A finished pixel: index, value and state.
type Done = (usize, Pixel, PixState);

/// What a worker thread keeps between pixels: its shadow cache and its
/// counters, added to the frame's total when the worker is done.
struct Worker<'s, 't> {
    cache: ShadowCache<'s>,
    stats: RenderStats,
    total: &'t std::sync::Mutex<RenderStats>,
}

impl Drop for Worker<'_, '_> {
    fn drop(&mut self) {
        // Sums of counts: the total does not depend on how work was split.
        if let Ok(mut t) = self.total.lock() {
            t.add(&self.stats);
        }
    }
}

struct FrameTiming {
    frame: i32,
    start: f64,
}

impl<'s> Renderer<'s> {
    pub fn new(
        scene: &'s Scene,
        settings: &'s RenderSettings,
    ) -> Result<Renderer<'s>, RenderError> {
        let camera = Camera::new(&scene.camera, settings)?;
        let sampling = Sampling::new(
            settings.samples as usize,
            settings.gaussian,
            settings.filterwidth,
        );
        Ok(Renderer {
            scene,
            settings,
            camera,
            shade_opts: ShadeOptions {
                maxdepth: settings.maxdepth,
                cutoff: settings.cutoff,
                no_shadows: settings.no_shadows,
                shadowtransp: settings.shadowtransp,
                sidesamples: sampling.side as i32,
            },
            sampling,
        })
    }

    /// Renders frame number `frame`, telling `progress` (from any thread)
    /// as each pass starts and as its pixels are finished.
    pub fn render_frame(&self, frame: i32, progress: &dyn Observer) -> (Frame, RenderStats) {
        let never = AtomicBool::new(false);
        match self.render_frame_resumable(frame, progress, &never, None) {
            Ok(done) => done,
            Err(_) => unreachable!("a render that is never cancelled completes"),
        }
    }

    /// Like `render_frame`, but stops soon after `cancel` is set, returning
    /// the work done so far; handing that back as `resume` finishes the frame
    /// with exactly the pixels an uninterrupted render gives.
    pub fn render_frame_resumable(
        &self,
        frame: i32,
        observer: &dyn Observer,
        cancel: &AtomicBool,
        resume: Option<Checkpoint>,
    ) -> Result<(Frame, RenderStats), Box<Checkpoint>> {
        self.render_frame_steered(frame, observer, cancel, resume, None)
    }

    /// Like `render_frame_resumable`, doing first what `steering` asks as
    /// it changes (see `steer`): the frame comes out the same.
    pub fn render_frame_steered(
        &self,
        frame: i32,
        observer: &dyn Observer,
        cancel: &AtomicBool,
        resume: Option<Checkpoint>,
        steering: Option<&Steering>,
    ) -> Result<(Frame, RenderStats), Box<Checkpoint>> {
        let timing = self.frame_timing(frame);
        let (w, h) = (self.settings.width(), self.settings.height());
        let shader = self.shader();
        if let Some(steering) = steering {
            // Until refinement takes the rectangle up (`levels`).
            steering.set_region_work(None);
        }
        let mut ck = match resume {
            Some(c) if c.frame == frame && c.width == w && c.height == h && self.fits(&c) => c,
            _ => Checkpoint::new(frame, w, h),
        };
        if ck.round == 0
            && !self.first_pass(&shader, &timing, &mut ck, 0, observer, cancel, steering)
        {
            return Err(Box::new(ck));
        }
        if self.sampling.side > 1 {
            loop {
                if ck.todo.is_empty() {
                    if let Some(steering) = steering {
                        // Pass by pass no longer: pixel by pixel (`levels`).
                        let shader = &shader;
                        if !self
                            .refine_steered(shader, &timing, &mut ck, steering, observer, cancel)
                        {
                            return Err(Box::new(ck));
                        }
                        break;
                    }
                    ck.todo = self.contrast_pass(&ck, 0, h, 0..h);
                    if ck.todo.is_empty() {
                        break;
                    }
                }
                // A pass is done whole here, also when steered: a resumed
                // render may start in the middle of one.
                if !self.supersample_pass(&shader, &timing, &mut ck, 0, observer, cancel) {
                    return Err(Box::new(ck));
                }
            }
        }
        let supersampled = ck.states.iter().map(|s| *s == PixState::Super).collect();
        Ok((
            Frame {
                width: w,
                height: h,
                pixels: ck.pixels,
                supersampled,
            },
            ck.stats,
        ))
    }

    fn frame_timing(&self, frame: i32) -> FrameTiming {
        let s = self.settings;
        FrameTiming {
            frame,
            start: s.starttime + frame as f64 * s.framelength,
        }
    }

    fn shader(&self) -> Shader<'_> {
        Shader {
            scene: self.scene,
            opts: &self.shade_opts,
        }
    }

    /// The first pass over the rows `ck` holds, the first of them row
    /// `top` of the frame: one sample per pixel, full sampling on the
    /// frame's border. False when cancelled, with the rows not finished
    /// left to do.
    #[allow(clippy::too_many_arguments)]
    fn first_pass(
        &self,
        shader: &Shader<'s>,
        timing: &FrameTiming,
        ck: &mut Checkpoint,
        top: usize,
        observer: &dyn Observer,
        cancel: &AtomicBool,
        steering: Option<&Steering>,
    ) -> bool {
        let (w, rows) = (ck.width, ck.height);
        let progress = |p| observer.progress(p);
        // Rows are handed to threads and written in place, so nothing
        // the size of the picture is allocated besides the checkpoint.
        let done = AtomicUsize::new(ck.states.iter().filter(|s| **s != PixState::Todo).count());
        let first = |done| Progress {
            pass: 0,
            done,
            total: w * rows,
            rays_per_pixel: 1,
        };
        progress(first(done.load(Ordering::Relaxed)));
        let total = std::sync::Mutex::new(RenderStats::default());
        let told = |y: usize, pixels: &[Pixel], states: &[PixState], finished: usize| {
            // Rows finished before an interrupt are told again.
            if states.iter().all(|st| *st != PixState::Todo) {
                observer.pixels(y * w, pixels);
            }
            progress(first(
                done.fetch_add(finished, Ordering::Relaxed) + finished,
            ));
        };
        match steering {
            None => ck
                .pixels
                .par_chunks_mut(w)
                .zip(ck.states.par_chunks_mut(w))
                .enumerate()
                // One row at a time: rows differ widely in cost (sky and
                // glass), and with rayon's default splitting a thread could
                // end up idle while the other finished a quarter of the
                // picture (SPD mount: 43 ms of 125 idle).
                .with_max_len(1)
                .for_each_init(
                    || self.worker(&total),
                    |wk, (row, (pixels, states))| {
                        let y = top + row;
                        let finished =
                            self.first_pass_row(shader, timing, y, pixels, states, cancel, wk);
                        told(y, pixels, states, finished);
                    },
                ),
            Some(steering) => {
                let held: Vec<std::sync::Mutex<(&mut [Pixel], &mut [PixState])>> = ck
                    .pixels
                    .chunks_mut(w)
                    .zip(ck.states.chunks_mut(w))
                    .map(std::sync::Mutex::new)
                    .collect();
                let queue = Queue::rows(steering, w, rows);
                rayon::broadcast(|_| {
                    let mut wk = self.worker(&total);
                    let mut got = Vec::with_capacity(1);
                    loop {
                        queue.take(1, &mut got);
                        let Some(&(row, _)) = got.first() else { break };
                        let mut held_row =
                            held[row as usize].lock().expect("each row is taken once");
                        let (pixels, states) = &mut *held_row;
                        let y = top + row as usize;
                        let finished =
                            self.first_pass_row(shader, timing, y, pixels, states, cancel, &mut wk);
                        told(y, pixels, states, finished);
                    }
                });
            }
        }
        ck.stats.add(&total.into_inner().unwrap_or_default());
        if ck.states.contains(&PixState::Todo) {
            return false;
        }
        progress(first(w * rows));
        ck.round = 1;
        true
    }

    /// Supersamples the pixels of the current refinement pass (`ck.todo`,
    /// indices into the rows `ck` holds, the first of them row `top` of
    /// the frame) and moves on to the next pass. False when cancelled,
    /// with the pixels not done left in `ck.todo`, in the same order.
    fn supersample_pass(
        &self,
        shader: &Shader<'s>,
        timing: &FrameTiming,
        ck: &mut Checkpoint,
        top: usize,
        observer: &dyn Observer,
        cancel: &AtomicBool,
    ) -> bool {
        let work = std::mem::take(&mut ck.todo);
        let (w, round) = (ck.width, ck.round);
        let refine = |done| Progress {
            pass: round,
            done,
            total: work.len(),
            rays_per_pixel: self.sampling.side * self.sampling.side,
        };
        observer.progress(refine(0));
        let done = AtomicUsize::new(0);
        let total = std::sync::Mutex::new(RenderStats::default());
        let told = |i: usize, p: &Pixel| {
            observer.pixels(top * w + i, std::slice::from_ref(p));
            observer.progress(refine(done.fetch_add(1, Ordering::Relaxed) + 1));
        };
        let held: &Checkpoint = ck;
        let results: Vec<Option<Done>> = work
            .par_iter()
            .with_max_len(SUPERSAMPLED_RUN)
            .map_init(
                || self.worker(&total),
                |wk, &i| {
                    let i = i as usize;
                    if cancel.load(Ordering::Relaxed) {
                        return None;
                    }
                    let p = self.refine_pixel(shader, timing, held, top, i, wk);
                    told(i, &p);
                    Some((i, p, PixState::Super))
                },
            )
            .collect();
        ck.stats.add(&total.into_inner().unwrap_or_default());
        // What was not done stays to do, in the same order.
        ck.todo = work
            .iter()
            .zip(&results)
            .filter(|(_, r)| r.is_none())
            .map(|(&i, _)| i)
            .collect();
        ck.absorb(results);
        if !ck.todo.is_empty() {
            return false;
        }
        ck.round += 1;
        true
    }

    /// Pixel `i` of the rows `ck` holds (the first of them row `top` of
    /// the frame) supersampled in a refinement pass, from what the passes
    /// before left in `ck`, with a fresh shadow cache (see `shade::cache`).
    fn refine_pixel(
        &self,
        shader: &Shader<'s>,
        timing: &FrameTiming,
        ck: &Checkpoint,
        top: usize,
        i: usize,
        wk: &mut Worker<'s, '_>,
    ) -> Pixel {
        let w = ck.width;
        let prev = Some((ck.pixels[i], ck.states[i]));
        wk.cache.clear();
        self.full_sample(
            shader,
            timing,
            i % w,
            top + i / w,
            prev,
            &mut wk.cache,
            &mut wk.stats,
        )
    }

    /// The first pass over the pixels of row `y` still to do; returns how
    /// many it did. A row is done whole or not at all: its pixels share the
    /// shadow cache, emptied when the row starts, and a row left half done
    /// by a cancel would be finished with another cache (see
    /// `shade::cache`), so its pixels go back to be done again.
    #[allow(clippy::too_many_arguments)]
    fn first_pass_row(
        &self,
        shader: &Shader<'s>,
        timing: &FrameTiming,
        y: usize,
        pixels: &mut [Pixel],
        states: &mut [PixState],
        cancel: &AtomicBool,
        wk: &mut Worker<'s, '_>,
    ) -> usize {
        let w = pixels.len();
        let mut finished = 0;
        let mut batch = Vec::with_capacity(EYE_BATCH.min(w));
        wk.cache.clear();
        for run in (0..w).step_by(EYE_BATCH) {
            // The eye rays of a run of pixels are made before any is
            // traced: they do not depend on each other, so their square
            // roots and divisions overlap instead of each waiting for the
            // one before.
            batch.clear();
            batch.extend(
                (run..(run + EYE_BATCH).min(w))
                    .filter(|&x| states[x] == PixState::Todo)
                    .map(|x| self.first_ray(timing, x, y)),
            );
            // Each ray is read where it was made: moving it out of the
            // batch would copy the whole record once more per pixel.
            for first in &batch {
                if cancel.load(Ordering::Relaxed) {
                    for st in states.iter_mut().filter(|st| **st != PixState::Todo) {
                        *st = PixState::Todo;
                    }
                    return 0;
                }
                let x = first.x;
                (pixels[x], states[x]) = self.first_sample(shader, timing, first, y, wk);
                finished += 1;
            }
        }
        finished
    }

    /// A pixel's first-pass sample: its eye ray traced, and on the border
    /// of the picture full sampling (rayshade samples the first line from
    /// scratch and reuses the single sample elsewhere on the border).
    fn first_sample(
        &self,
        shader: &Shader<'s>,
        timing: &FrameTiming,
        first: &FirstRay,
        y: usize,
        wk: &mut Worker<'s, '_>,
    ) -> (Pixel, PixState) {
        let (w, h) = (self.settings.width(), self.settings.height());
        let (x, slot, mut rng) = (first.x, first.slot, first.rng.clone());
        let p = self.shade_eye(
            shader,
            &first.ray,
            first.number,
            &mut rng,
            &mut wk.cache,
            &mut wk.stats,
        );
        let st = PixState::Single(slot as u8);
        if !(x == 0 || y == 0 || x + 1 == w || y + 1 == h) {
            return (p, st);
        }
        let prev = if y == 0 { None } else { Some((p, st)) };
        let p = self.full_sample(shader, timing, x, y, prev, &mut wk.cache, &mut wk.stats);
        (p, PixState::Super)
    }

    /// Whether a checkpoint's sample slots exist in this sampling grid.
    fn fits(&self, ck: &Checkpoint) -> bool {
        ck.states.iter().all(|s| match s {
            PixState::Single(slot) => (*slot as usize) < self.sampling.total,
            _ => true,
        })
    }

    /// The pixels a contrast pass sends to full sampling: each interior pixel
    /// (of the frame, `frame_height` rows high) whose four-neighbourhood has
    /// excessive contrast, with its neighbours, unless already supersampled;
    /// only those in the frame rows `zone`. `ck` holds rows of the frame
    /// from row `top`: the zone and the two rows either side of it (within
    /// the frame). In pixel order, as indices into the rows held.
    fn contrast_pass(
        &self,
        ck: &Checkpoint,
        top: usize,
        frame_height: usize,
        zone: std::ops::Range<usize>,
    ) -> Vec<u32> {
        let contrast = self.settings.contrast;
        let (w, pixels, states) = (ck.width, &ck.pixels, &ck.states);
        let mut todo = vec![false; pixels.len()];
        // The interior rows whose test can mark a pixel of the zone.
        let tested = zone.start.saturating_sub(1).max(1)..(zone.end + 1).min(frame_height - 1);
        for y in tested {
            // Of the test's five pixels, the rows above and below may lie
            // outside the zone.
            let marks = [y - 1, y, y, y, y + 1].map(|row| zone.contains(&row));
            let row = y - top;
            for x in 1..w.saturating_sub(1) {
                let i = row * w + x;
                let around = [i - w, i - 1, i, i + 1, i + w];
                if excessive_contrast(&around.map(|j| pixels[j].color), contrast) {
                    for (j, mark) in around.into_iter().zip(marks) {
                        if mark && states[j] != PixState::Super {
                            todo[j] = true;
                        }
                    }
                }
            }
        }
        (0..todo.len())
            .filter(|&i| todo[i])
            .map(|i| i as u32)
            .collect()
    }

    /// State for one worker thread. Its shadow cache is emptied at the
    /// start of each row of the first pass and of each supersampled pixel
    /// (see `shade::cache`).
    fn worker<'t>(&self, total: &'t std::sync::Mutex<RenderStats>) -> Worker<'s, 't> {
        Worker {
            cache: ShadowCache::new(
                self.scene.lights.len(),
                self.settings.maxdepth,
                self.settings.cache,
            ),
            stats: RenderStats::default(),
            total,
        }
    }

    fn sample_time(&self, timing: &FrameTiming, number: i32, rng: &mut Drand48) -> f64 {
        let s = self.settings;
        if s.shutter <= 0.0 {
            return timing.start;
        }
        let jitter = if s.jitter { rng.next_f64() } else { 0.0 };
        timing.start + s.shutter / self.sampling.total as f64 * (number as f64 + jitter)
    }

    /// One eye ray through screen position (u, v) for sample slot `slot`,
    /// traced and shaded.
    #[allow(clippy::too_many_arguments)]
    fn sample_screen(
        &self,
        shader: &Shader<'s>,
        timing: &FrameTiming,
        u: f64,
        v: f64,
        slot: usize,
        rng: &mut Drand48,
        cache: &mut ShadowCache<'s>,
        stats: &mut RenderStats,
    ) -> Pixel {
        let (ray, number) = self.eye_ray(timing, u, v, slot, rng);
        self.shade_eye(shader, &ray, number, rng, cache, stats)
    }

    /// The eye ray through screen position (u, v) for sample slot `slot`,
    /// and the slot's sample number, which picks the ray's time in the
    /// shutter interval and its place on the lens (drawn from `rng` in that
    /// order).
    fn eye_ray(
        &self,
        timing: &FrameTiming,
        u: f64,
        v: f64,
        slot: usize,
        rng: &mut Drand48,
    ) -> (Ray, i32) {
        let number = self.sampling.numbers[slot];
        let time = self.sample_time(timing, number, rng);
        let lens = if self.camera.has_aperture() {
            let side = self.sampling.side as i32;
            let jit = 2.0 / side as f64;
            (
                rng.next_f64() * jit - 1.0 + (number % side) as f64 * jit,
                rng.next_f64() * jit - 1.0 + (number / side) as f64 * jit,
            )
        } else {
            (0.0, 0.0)
        };
        (
            self.camera.ray(u, v, time, timing.frame as f64, lens),
            number,
        )
    }

    /// The colour an eye ray sees, as a pixel sample.
    fn shade_eye(
        &self,
        shader: &Shader<'s>,
        ray: &Ray,
        number: i32,
        rng: &mut Drand48,
        cache: &mut ShadowCache<'s>,
        stats: &mut RenderStats,
    ) -> Pixel {
        stats.shade.eye_rays += 1;
        let info = RayInfo {
            depth: 0,
            sample: number,
            media: None,
        };
        let mut ctx = ShadeCtx {
            rng,
            stats: &mut stats.shade,
            cache,
        };
        let (color, hit) = shader.ray_color(ray, info, Color::WHITE, &mut ctx);
        Pixel {
            color,
            alpha: if hit { 1.0 } else { 0.0 },
        }
    }

    /// The first pass's eye ray for pixel (x, y): one sample slot drawn
    /// at random (see [`unjittered_slot_draw`] for where the draw comes
    /// from without jitter), then the pixel's own random numbers, which go
    /// on to shade it.
    fn first_ray(&self, timing: &FrameTiming, x: usize, y: usize) -> FirstRay {
        let s = self.settings;
        let sm = &self.sampling;
        let mut rng = Drand48::for_pixel(timing.frame as u32, x as u32, y as u32, 0);
        let draw = if s.jitter {
            rng.next_f64()
        } else if sm.total == 1 {
            // One slot: no draw decides anything (and finding rayshade's
            // draw is a jump through its sequence, for every pixel).
            0.0
        } else {
            unjittered_slot_draw(
                (timing.frame - s.start_frame) as u64,
                s.width() as u64,
                s.height() as u64,
                x as u64,
                y as u64,
            )
        };
        // With one slot, the draw (still taken with jitter, for the
        // pixel's stream) can pick only slot 0: spared the conversion.
        let slot = if sm.total == 1 {
            0
        } else {
            ((draw * sm.total as f64) as usize).min(sm.total - 1)
        };
        // Spares the division of the common one-sample grid.
        let (us, vs) = if sm.side == 1 {
            (0, 0)
        } else {
            (slot % sm.side, slot / sm.side)
        };
        let mut v = (y as i32 + s.miny) as f64 - 0.5 * sm.filterwidth + vs as f64 * sm.filterdelta;
        let mut u = (x as i32 + s.minx) as f64 - 0.5 * sm.filterwidth + us as f64 * sm.filterdelta;
        if s.jitter {
            v += rng.next_f64() * sm.filterdelta;
            u += rng.next_f64() * sm.filterdelta;
        }
        let (ray, number) = self.eye_ray(timing, u, v, slot, &mut rng);
        FirstRay {
            x,
            rng,
            slot,
            ray,
            number,
        }
    }

    /// All samples of a pixel, reusing the single sample already taken.
    #[allow(clippy::too_many_arguments)]
    fn full_sample(
        &self,
        shader: &Shader<'s>,
        timing: &FrameTiming,
        x: usize,
        y: usize,
        prev: Option<(Pixel, PixState)>,
        cache: &mut ShadowCache<'s>,
        stats: &mut RenderStats,
    ) -> Pixel {
        let s = self.settings;
        let sm = &self.sampling;
        stats.supersampled += 1;
        let (mut acc, skip) = match prev {
            Some((_, PixState::Super)) => return prev.map(|p| p.0).unwrap_or_default(),
            Some((_, PixState::Todo)) | None => (Pixel::default(), None),
            Some((p, PixState::Single(slot))) => {
                let slot = slot as usize;
                if sm.side == 1 {
                    return p;
                }
                let wgt = sm.filter[slot % sm.side][slot / sm.side];
                (
                    Pixel {
                        color: p.color.scale(wgt),
                        alpha: p.alpha * wgt,
                    },
                    Some(slot),
                )
            }
        };
        let mut rng = Drand48::for_pixel(timing.frame as u32, x as u32, y as u32, 1);
        let xp = (x as i32 + s.minx) as f64;
        let mut v = (s.miny + y as i32) as f64 - 0.5 * sm.filterwidth;
        let mut slot = 0;
        for ys in 0..sm.side {
            let mut u = xp - 0.5 * sm.filterwidth;
            for xs in 0..sm.side {
                if Some(slot) != skip {
                    let (su, sv) = if s.jitter {
                        (
                            u + rng.next_f64() * sm.filterdelta,
                            v + rng.next_f64() * sm.filterdelta,
                        )
                    } else {
                        (u, v)
                    };
                    let p =
                        self.sample_screen(shader, timing, su, sv, slot, &mut rng, cache, stats);
                    let wgt = sm.filter[xs][ys];
                    acc.color += p.color.scale(wgt);
                    acc.alpha += p.alpha * wgt;
                }
                slot += 1;
                u += sm.filterdelta;
            }
            v += sm.filterdelta;
        }
        acc
    }
}

/// Draws rayshade takes from `drand48` before the first pixel: seeded with
/// 1, it shuffles the 4096 entries of the noise hash table
/// (InitTextureTable), one draw for each but the first.
const DRAWS_BEFORE_FIRST_PASS: u64 = 4095;

/// The `drand48` value from which rayshade picks the sample slot of
/// first-pass pixel (x, y) in frame `frame_index` (counted from the first
/// frame rendered) of a `w` x `h` picture, without jitter. Then only
/// SingleSampleScanline draws (unless a stochastic feature shades or an
/// animated object is bounded): once per pixel, left to right, for lines 1
/// to `h` (line 0 is supersampled from the start, line `h` lies below the
/// picture), so the C program's slots follow from the pixel's place, and
/// pictures whose pixels hinge on the slot (a checker seen at a grazing
/// angle) only match with the same slot. With jitter the supersampled
/// pixels' draws come in between, in an order that depends on the whole
/// scanline walk, and each pixel draws from its own stream instead.
fn unjittered_slot_draw(frame_index: u64, w: u64, h: u64, x: u64, y: u64) -> f64 {
    let mut rng = Drand48::new(1);
    rng.skip(DRAWS_BEFORE_FIRST_PASS + frame_index * w * h + y.saturating_sub(1) * w + x);
    rng.next_f64()
}

/// Rayshade's contrast test over a pixel and its four neighbours.
impl Renderer<'_> {
    /// How much pixel `i` stands out from its four neighbours, relative to
    /// the contrast asked for (raypaint refines the most contrasty places
    /// first, as its original did).
    fn interest(&self, w: usize, h: usize, pixels: &[Pixel], i: usize) -> f64 {
        let (x, y) = (i % w, i / w);
        let around = [
            i,
            if x > 0 { i - 1 } else { i },
            if x + 1 < w { i + 1 } else { i },
            if y > 0 { i - w } else { i },
            if y + 1 < h { i + w } else { i },
        ];
        let c = self.settings.contrast;
        let ratio = |get: fn(&Color) -> f64, limit: f64| {
            let vals = around.map(|j| get(&pixels[j].color));
            let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if hi + lo > EPSILON {
                (hi - lo) / (hi + lo) / limit.max(EPSILON)
            } else {
                0.0
            }
        };
        ratio(|c| c.r, c.r)
            .max(ratio(|c| c.g, c.g))
            .max(ratio(|c| c.b, c.b))
    }
}

fn excessive_contrast(c: &[Color; 5], contrast: Color) -> bool {
    let test = |get: fn(&Color) -> f64, limit: f64| {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for col in c {
            let v = get(col);
            lo = lo.min(v);
            hi = hi.max(v);
        }
        let sum = hi + lo;
        sum > EPSILON && (hi - lo) / sum > limit
    };
    test(|c| c.r, contrast.r) || test(|c| c.g, contrast.g) || test(|c| c.b, contrast.b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rgb;

    #[test]
    fn unjittered_slots_follow_rayshade_scanline_draws() {
        // Slots (of 9) the C program picked at -R 200 200 -j: pixels 0, 1,
        // 2 and 5 of line 1, 77 of line 150, 0 of line 199 and 199 of line
        // 200 (the line below the picture). At -R 20 10 -N 2 its second
        // frame went on with the same sequence.
        let slot = |f, w, h, x, y| (unjittered_slot_draw(f, w, h, x, y) * 9.0) as u32;
        let got = [
            (0, 1),
            (1, 1),
            (2, 1),
            (5, 1),
            (77, 150),
            (0, 199),
            (199, 200),
        ]
        .map(|(x, y)| slot(0, 200, 200, x, y));
        assert_eq!(got, [2, 7, 3, 4, 0, 3, 3]);
        assert_eq!(
            unjittered_slot_draw(1, 20, 10, 3, 2),
            unjittered_slot_draw(0, 20, 10, 3, 12)
        );
    }

    #[test]
    fn contrast_test_per_channel() {
        let flat = [Color::gray(0.5); 5];
        assert!(!excessive_contrast(&flat, rgb(0.2, 0.15, 0.3)));
        let mut edge = flat;
        edge[4] = rgb(0.5, 0.8, 0.5);
        // Green: (0.8-0.5)/(1.3) = 0.23 > 0.15.
        assert!(excessive_contrast(&edge, rgb(0.2, 0.15, 0.3)));
        assert!(!excessive_contrast(&edge, rgb(0.2, 0.25, 0.3)));
        assert!(!excessive_contrast(&[Color::BLACK; 5], Color::BLACK));
    }

    #[test]
    fn gaussian_filter_is_normalized_and_peaks_in_the_middle() {
        let s = Sampling::new(3, true, 1.8);
        let sum: f64 = s.filter.iter().flatten().sum();
        assert!((sum - 1.0).abs() < 1e-12);
        assert!(s.filter[1][1] > s.filter[0][0]);
        let b = Sampling::new(2, false, 1.0);
        assert_eq!(b.filter[1][0], 0.25);
        assert_eq!(b.filterdelta, 0.5);
    }
}
