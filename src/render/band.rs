//! A band of whole rows of a frame, rendered on its own so that its pixels
//! are exactly those of the whole frame's render: the tiles of a render
//! farm (`rayshade --tile`), merged into the frame by `rayshade-merge`.
//!
//! # Why a band can be exact
//!
//! The first pass renders each row on its own (its shadow cache is
//! emptied at the row's start, and each pixel draws from its own random
//! stream, seeded from frame, x and y), so a row's first-pass values are
//! the same whichever process renders it.
//!
//! Refinement is a sequence of passes over the whole frame, to a fixed
//! point. Write `T_k` for the pixels pass `k` supersamples (`k >= 1`): the
//! pixels not yet supersampled in the four-neighbourhood of an interior
//! pixel whose own four-neighbourhood, as pass `k - 1` left it, shows too
//! much contrast. A supersampled pixel's value depends on the pixel alone
//! (its first sample is reused, its random stream is its own), never on
//! its neighbours. Hence:
//!
//! 1. Whether `p` is in `T_k` depends only on the pixels within Manhattan
//!    distance 2 of `p` as pass `k - 1` left them.
//! 2. For `k >= 2`, a pixel of `T_k` lies within distance 2 of a pixel of
//!    `T_{k-1}`. For `p` in `T_k` there is an interior `q` next to `p` (or
//!    `p` itself) whose test fails after pass `k - 1`. Had it failed after
//!    pass `k - 2` too, `p` would have been supersampled in pass `k - 1`
//!    (or before) and would not be in `T_k`; so the test changed, and one
//!    of its five pixels changed in pass `k - 1`: a pixel of `T_{k-1}`
//!    within distance 1 of `q`, 2 of `p`.
//!
//! A band holds rows `[a, b)`: its own rows `B` and `M` rows of margin on
//! either side (fewer where the frame ends). After its first pass all of
//! them are exact. It then runs the refinement passes on the rows it
//! holds, but trusts pass `k` only in the *exact rows* `E_k`: `E_0 = [a,
//! b)`, and `E_k` is `E_{k-1}` less two rows on each side that is not an
//! edge of the frame. By (1), and by induction on `k`, the band's values
//! and states in `E_k` after pass `k` are the whole frame's: the tests
//! that decide a pixel of `E_k` read only rows of `E_{k-1}`. (Pixels
//! outside `E_k` are not refined at all in pass `k`; nothing exact reads
//! them again.) The band stops at the first pass `t` that finds nothing
//! to refine in `E_t`, and checks `2t + 2 <= M`, so that `B` lies inside
//! every `E_k` for `k <= t` (its pixels are exact through pass `t`).
//!
//! Can the whole frame's refinement still change `B` after pass `t`? Take
//! `p` in `T_k ∩ B` for some `k > t`. By (2) there is a chain `p_k = p`,
//! `p_{k-1}`, ..., `p_t` with `p_j` in `T_j`, each within distance 2 of
//! the next, so `p_t` is within `2(k - t)` of `B`. But `T_t` has nothing
//! in `E_t`, and the rows outside `E_t` are at least `M - 2t + 1` rows
//! from `B` (an edge of the frame has nothing beyond it): `2(k - t) >= M
//! - 2t + 1`, so `2k >= M + 1`. A change can reach `B` from outside only
//! at pass `(M + 1) / 2` or later.
//!
//! So whatever happens elsewhere, the band's rows are the whole frame's
//! *as pass `L = M / 2` (rounded down) leaves them*: if the band found its
//! `t <= L`, nothing changes them between `t` and `L`; if not, it computed
//! the passes up to `L`, for which `B` lies inside `E_L`. That is all a
//! band renders ([`Band::level`]). The bands of a frame, put together, are
//! the whole frame as a pass `L` left it when `L` lies, for each band,
//! between its `t` (or its level, if it found none) and its level (all
//! bands of the same margin have the same level); a band that holds the
//! whole frame is its end.
//!
//! When is that the end for every band? Let `K` be the largest `t` over
//! the bands of a frame (each band found one), and suppose `2K + 2 <= M`
//! for every band that does not hold the whole frame (a band that does
//! *is* the whole frame's render, whose refinement then ends at its `t <=
//! K`). No pass after `K` refines anything: if pass `k > K` did, a chain
//! as in (2) would run back from it through a pixel of `T_{K+1}`, in some
//! band `L`; as `K + 1 > t_L`, the chain argument gives `2(K + 1) >= M_L +
//! 1`, against `2K + 2 <= M_L`. So a pass `k > t_J` that touches band `J`
//! is at most `K`, while the chain argument wants `2k >= M_J + 1 > 2K`:
//! none does, and every band holds the whole frame's final pixels
//! ([`frame_is_final`]). The condition is over all the bands of a frame,
//! not one: a band of flat sky whose refinement stops at once can still be
//! reached by a long chain from its neighbour's edge.
//!
//! Otherwise refinement may go on past the bands' level, and whoever puts
//! them together continues it from there over the whole frame: the bands'
//! pixels and states make the checkpoint of the whole frame's render after
//! pass `L` (`rayshade-merge` does this; the long chains that need it are
//! a few pixels, so it costs little). Without refinement (one sample per
//! pixel) there is nothing to check: every band's `t` is 0.

use std::ops::Range;
use std::sync::atomic::AtomicBool;

use super::{Checkpoint, Observer, PixState, Pixel, RenderStats, Renderer};

/// Margin rows a band renders on either side unless told otherwise: its
/// pixels are then final when the frame's refinement ends within 15
/// passes, and otherwise exact through pass 16, from which the merge goes
/// on. Rayshade's example scenes take 2 to 5 passes at their sizes, but a
/// few pixels along an edge can go on longer, the more so the larger the
/// picture (`examples/showcase.ray` takes 6 passes at 200 x 150, 9 at
/// 1200 x 900, 10 at 2400 x 1800; a checker under a contrast threshold of
/// 0.05, 16 at 800 x 800).
pub const DEFAULT_MARGIN: usize = 32;

/// A band of whole rows of a frame, rendered with `margin` rows more on
/// either side (within the frame).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Band {
    /// The frame's height, in rows.
    pub frame_height: usize,
    /// The rows of the frame the band gives (row 0 at the top).
    pub rows: Range<usize>,
    pub margin: usize,
}

impl Band {
    /// Band `index` (from 0) of `count` bands as high as can be (to a row)
    /// of a frame `frame_height` rows high. Bands are empty when there are
    /// more of them than rows.
    pub fn nth(frame_height: usize, index: usize, count: usize, margin: usize) -> Band {
        let edge = |i: usize| (i as u128 * frame_height as u128 / count.max(1) as u128) as usize;
        Band {
            frame_height,
            rows: edge(index)..edge(index + 1),
            margin,
        }
    }

    /// The rows rendered: the band and its margins, within the frame.
    pub fn held(&self) -> Range<usize> {
        self.rows.start.saturating_sub(self.margin)
            ..self
                .rows
                .end
                .saturating_add(self.margin)
                .min(self.frame_height)
    }

    /// Whether the rows rendered are the whole frame: the band is then
    /// exact however long refinement goes on.
    pub fn holds_whole_frame(&self) -> bool {
        self.held() == (0..self.frame_height)
    }

    /// The rows that are exact after refinement pass `pass` (0 is the first
    /// pass): the rows held, less two for each pass on each side that is
    /// not an edge of the frame.
    pub fn exact_rows(&self, pass: u32) -> Range<usize> {
        let held = self.held();
        let shrink = 2usize.saturating_mul(pass as usize);
        let start = if held.start == 0 {
            0
        } else {
            held.start.saturating_add(shrink)
        };
        let end = if held.end == self.frame_height {
            held.end
        } else {
            held.end.saturating_sub(shrink)
        };
        start..end.max(start)
    }

    /// Whether the margin keeps the band's pixels final when the frame's
    /// refinement ends by pass `passes` (see the module's notes): when
    /// `2 passes + 2 <= margin`, unless the band holds the whole frame or
    /// nothing is refined.
    pub fn margin_keeps(&self, passes: u32) -> bool {
        passes == 0 || self.holds_whole_frame() || 2u64 * passes as u64 + 2 <= self.margin as u64
    }

    /// The smallest margin that keeps a band's pixels final when the
    /// frame's refinement ends by pass `passes`.
    pub fn margin_needed(passes: u32) -> usize {
        2 * passes as usize + 2
    }

    /// The refinement pass through which the band's rows are the whole
    /// frame's (`L` in the module's notes); `None` when it holds the whole
    /// frame, which it renders to the end.
    pub fn level(&self) -> Option<u32> {
        (!self.holds_whole_frame()).then(|| u32::try_from(self.margin / 2).unwrap_or(u32::MAX))
    }
}

/// Whether bands of a frame, each with the pass at which refinement left
/// it quiet (its `t`, `None` if it found none), hold the whole frame's
/// final pixels (see the module's notes).
pub fn frame_is_final(bands: &[(&Band, Option<u32>)]) -> bool {
    let mut longest = 0;
    for (_, t) in bands {
        match t {
            Some(t) => longest = longest.max(*t),
            None => return false,
        }
    }
    bands.iter().all(|(b, _)| b.margin_keeps(longest))
}

/// A band's rows as the whole frame's render has them after pass
/// `band.level()`, or at its end.
#[derive(Clone, Debug, PartialEq)]
pub struct BandFrame {
    pub width: usize,
    /// The band's pixels, row by row from its top row.
    pub pixels: Vec<Pixel>,
    /// Their states: the sample slot of a single sample, or supersampled.
    pub states: Vec<PixState>,
    /// The refinement pass that found nothing to refine in the rows exact
    /// then (`t` in the module's notes), if one did by the band's level;
    /// 0 when nothing is refined (one sample per pixel).
    pub settled: Option<u32>,
}

impl Renderer<'_> {
    /// Renders the rows of `band` of frame number `frame` exactly as the
    /// whole frame's render has them after pass `band.level()` (see the
    /// module's notes), stopping soon after `cancel` is set with the work
    /// so far. `resume` is what an interrupted render of the same band
    /// returned. The statistics count all the work, margins included.
    pub fn render_band(
        &self,
        frame: i32,
        band: &Band,
        observer: &dyn Observer,
        cancel: &AtomicBool,
        resume: Option<Checkpoint>,
    ) -> Result<(BandFrame, RenderStats), Box<Checkpoint>> {
        let w = self.settings.width();
        let held = band.held();
        let top = held.start;
        let timing = self.frame_timing(frame);
        let shader = self.shader();
        let mut ck = match resume {
            Some(c)
                if c.frame == frame && c.width == w && c.height == held.len() && self.fits(&c) =>
            {
                c
            }
            _ => Checkpoint::new(frame, w, held.len()),
        };
        if ck.round == 0 && !self.first_pass(&shader, &timing, &mut ck, top, observer, cancel, None)
        {
            return Err(Box::new(ck));
        }
        let mut settled = Some(0);
        if self.sampling.side > 1 {
            settled = None;
            let level = band.level().unwrap_or(u32::MAX);
            loop {
                if ck.todo.is_empty() {
                    let pass = ck.round;
                    if pass > level {
                        break;
                    }
                    let exact = band.exact_rows(pass);
                    ck.todo = self.contrast_pass(&ck, top, band.frame_height, exact);
                    if ck.todo.is_empty() {
                        settled = Some(pass);
                        break;
                    }
                }
                if !self.supersample_pass(&shader, &timing, &mut ck, top, observer, cancel) {
                    return Err(Box::new(ck));
                }
            }
        }
        let own = (band.rows.start - top) * w..(band.rows.end - top) * w;
        let frame = BandFrame {
            width: w,
            pixels: ck.pixels[own.clone()].to_vec(),
            states: ck.states[own].to_vec(),
            settled,
        };
        Ok((frame, ck.stats))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::load::{LoadOptions, load_scene};
    use crate::render::Progress;
    use crate::render::settings::{Overrides, RenderSettings};

    #[test]
    fn bands_cover_the_frame_and_shrink_only_inside_it() {
        let bands: Vec<Range<usize>> = (0..4).map(|i| Band::nth(10, i, 4, 3).rows).collect();
        assert_eq!(bands, [0..2, 2..5, 5..7, 7..10]);
        let b = Band::nth(100, 1, 4, 16);
        assert_eq!((b.rows.clone(), b.held()), (25..50, 9..66));
        assert_eq!(b.exact_rows(0), 9..66);
        assert_eq!(b.exact_rows(3), 15..60);
        assert_eq!(b.exact_rows(40), 89..89, "empty, not reversed");
        assert_eq!(b.level(), Some(8));
        // The top band's first rows are the frame's: they never shrink.
        let top = Band::nth(100, 0, 4, 16);
        assert_eq!((top.held(), top.exact_rows(5)), (0..41, 0..31));
        assert!(top.margin_keeps(7) && !top.margin_keeps(8));
        assert!(top.margin_keeps(0));
        let whole = Band::nth(20, 1, 2, 16);
        assert!(whole.holds_whole_frame() && whole.margin_keeps(1000));
        assert_eq!((whole.exact_rows(9), whole.level()), (0..20, None));
        assert_eq!(Band::margin_needed(7), 16);
        assert!(Band::nth(3, 0, 5, 0).rows.is_empty());
    }

    #[test]
    fn the_longest_refinement_of_a_frame_decides_for_every_band() {
        let b = |i, margin| Band::nth(100, i, 4, margin);
        let (b0, b1, b2, b3) = (b(0, 32), b(1, 12), b(2, 32), b(3, 20));
        // Each band's own refinement fits its margin, but band 2's 9 passes
        // need 20 rows from every band.
        let bands = [
            (&b0, Some(3)),
            (&b1, Some(5)),
            (&b2, Some(9)),
            (&b3, Some(2)),
        ];
        assert!(!frame_is_final(&bands));
        let b1 = Band { margin: 20, ..b1 };
        let bands = [
            (&b0, Some(3)),
            (&b1, Some(5)),
            (&b2, Some(9)),
            (&b3, Some(2)),
        ];
        assert!(frame_is_final(&bands));
        // A band that found no quiet pass by its level says nothing of the
        // end.
        assert!(!frame_is_final(&[(&b0, Some(1)), (&b1, None)]));
        // Bands holding the whole frame are its end, whatever the passes.
        let w = Band::nth(10, 0, 2, 16);
        assert!(frame_is_final(&[(&w, Some(40)), (&w, Some(40))]));
    }

    /// A checkered floor seen at a grazing angle under an area light, with
    /// jitter, motion blur and depth of field, and a low contrast
    /// threshold: refinement runs for several passes.
    const SCENE: &str = "
        screen 40 64
        sample 3 jitter
        contrast .05 .05 .05
        shutter .5
        aperture .15 focaldist 9
        eyep 0 -9 2.5 lookp 0 0 0
        light .8 area -4 -4 8  4 -4 8 3  -4 4 8 3
        plane diffuse .8 .8 .8 0 0 0 0 0 1 texture checker diffuse .1 .1 .7
        sphere diffuse .7 .2 .2 1 0 0 1 translate 0 0 (time)
    ";

    fn render_whole_and_bands(margin: usize, count: usize) -> (Vec<BandFrame>, bool) {
        bands_of(margin, count, &Overrides::default())
    }

    /// Renders the whole frame and `count` bands of it, and checks each
    /// band against the whole frame: its final pixels when the bands are
    /// final (the second value), else the whole frame as the pass of the
    /// bands' level left it.
    fn bands_of(margin: usize, count: usize, o: &Overrides) -> (Vec<BandFrame>, bool) {
        let parsed = load_scene("s.ray", SCENE, &LoadOptions::default()).unwrap();
        let s = RenderSettings::resolve(&parsed.scene.settings, o).unwrap();
        let r = Renderer::new(&parsed.scene, &s).unwrap();
        // The run's last frame.
        let frame = s.start_frame + s.frames - 1;
        let never = AtomicBool::new(false);
        let specs: Vec<Band> = (0..count)
            .map(|i| Band::nth(s.height(), i, count, margin))
            .collect();
        let bands: Vec<BandFrame> = specs
            .iter()
            .map(|band| r.render_band(frame, band, &|_| {}, &never, None).unwrap().0)
            .collect();
        let quiet: Vec<(&Band, Option<u32>)> =
            specs.iter().zip(bands.iter().map(|b| b.settled)).collect();
        let last = frame_is_final(&quiet);
        let (pixels, states) = if last {
            let (whole, _) = r.render_frame(frame, &|_| {});
            let states = whole
                .supersampled
                .iter()
                .map(|&s| s.then_some(PixState::Super))
                .collect::<Vec<_>>();
            (whole.pixels, states)
        } else {
            // The whole frame as pass `level` left it: its render stopped
            // as the pass after begins (that pass's pixels left to do).
            let level = specs[0].level().expect("bands of the frame");
            let stop = AtomicBool::new(false);
            let watch = |p: Progress| {
                if p.pass > level {
                    stop.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            };
            match r.render_frame_resumable(frame, &watch, &stop, None) {
                Err(ck) => {
                    assert_eq!(ck.round, level + 1, "stopped as pass {} began", level + 1);
                    (ck.pixels, ck.states.into_iter().map(Some).collect())
                }
                // It ended by then: that is the frame as pass `level` left it.
                Ok((whole, _)) => {
                    let states = whole
                        .supersampled
                        .iter()
                        .map(|&s| s.then_some(PixState::Super))
                        .collect::<Vec<_>>();
                    (whole.pixels, states)
                }
            }
        };
        for (i, (band, b)) in specs.iter().zip(&bands).enumerate() {
            let own = band.rows.start * b.width..band.rows.end * b.width;
            assert_eq!(b.pixels, pixels[own.clone()], "band {i}");
            for (st, want) in b.states.iter().zip(&states[own]) {
                // The whole frame's render says only which were
                // supersampled.
                match want {
                    Some(w) => assert_eq!(st, w, "band {i}"),
                    None => assert_ne!(*st, PixState::Super, "band {i}"),
                }
            }
        }
        (bands, last)
    }

    #[test]
    fn bands_are_the_whole_frames_rows() {
        let (bands, last) = render_whole_and_bands(16, 5);
        assert!(last, "refinement ends within a margin of 16");
        let settled: Vec<Option<u32>> = bands.iter().map(|b| b.settled).collect();
        // Refinement went on for more than a pass somewhere.
        assert!(
            settled.iter().any(|t| t.is_some_and(|t| t >= 3)),
            "{settled:?}"
        );
    }

    #[test]
    fn bands_with_small_margins_are_the_frame_as_their_level_left_it() {
        let mut unfinished = 0;
        for margin in [4, 6, 8, 11] {
            for count in [2, 3, 7] {
                unfinished += usize::from(!render_whole_and_bands(margin, count).1);
            }
        }
        assert!(
            unfinished > 0,
            "small margins leave refinement to the merge"
        );
    }

    #[test]
    fn bands_are_exact_without_jitter_and_in_later_frames_too() {
        // Without jitter, a pixel's first sample slot comes from rayshade's
        // own sequence through the whole frame (and the frames before).
        let o = Overrides {
            jitter_toggles: 1,
            start_frame: Some(1),
            frames: Some(2),
            ..Overrides::default()
        };
        assert!(bands_of(32, 3, &o).1);
        // One sample per pixel: nothing to refine, nothing to check.
        let one = Overrides {
            samples: Some(1),
            ..Overrides::default()
        };
        let (bands, last) = bands_of(0, 4, &one);
        assert!(last && bands.iter().all(|b| b.settled == Some(0)));
    }
}
