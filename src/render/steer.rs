//! Steering: where a render should work first, changed from any thread
//! while it runs (raypaint's mouse). Only the order of work changes: the
//! rows of the first pass are independent of each other (each starts with
//! an empty shadow cache), and so are the pixels of a refinement pass (each
//! sees the picture as the pass before left it), so the frame comes out
//! with the same pixels whatever the steering did.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// A rectangle of pixels, `x0..x1` by `y0..y1` (row 0 at the top).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Rect {
    /// The whole of a `width` x `height` frame.
    pub fn frame(width: usize, height: usize) -> Rect {
        Rect {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    /// The part of the rectangle inside `frame`.
    pub fn clip(&self, frame: Rect) -> Rect {
        Rect {
            x0: self.x0.max(frame.x0),
            y0: self.y0.max(frame.y0),
            x1: self.x1.min(frame.x1),
            y1: self.y1.min(frame.y1),
        }
    }

    /// The rectangle widened by `by` pixels on every side, within `frame`.
    pub fn grow(&self, by: usize, frame: Rect) -> Rect {
        Rect {
            x0: self.x0.saturating_sub(by),
            y0: self.y0.saturating_sub(by),
            x1: self.x1.saturating_add(by),
            y1: self.y1.saturating_add(by),
        }
        .clip(frame)
    }

    pub fn contains(&self, x: usize, y: usize) -> bool {
        (self.x0..self.x1).contains(&x) && (self.y0..self.y1).contains(&y)
    }

    /// How many pixels (along the worse axis) `(x, y)` lies outside.
    fn distance(&self, x: usize, y: usize) -> usize {
        let d = |v: usize, lo: usize, hi: usize| {
            if v < lo {
                lo - v
            } else if v >= hi {
                v + 1 - hi.max(lo + 1)
            } else {
                0
            }
        };
        d(x, self.x0, self.x1).max(d(y, self.y0, self.y1))
    }
}

/// What the pointer asks for at a place of the picture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FocusMode {
    /// One sample per pixel there first (raypaint's left button).
    Single,
    /// Supersampling there first (its right button).
    Super,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Focus {
    pub x: usize,
    pub y: usize,
    pub mode: FocusMode,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Wishes {
    pub(crate) focus: Option<Focus>,
    pub(crate) region: Option<Rect>,
}

/// How the render stands with the rectangle it was asked to refine first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RegionWork {
    /// The rectangle, within the frame.
    pub rect: Rect,
    /// Nothing inside it is left to refine (see `levels`): the render has
    /// gone on to the rest of the picture.
    pub settled: bool,
}

/// The wishes of whoever watches a render. Without any, the first pass
/// goes coarse to fine (every 32nd row, then the rows between...), so that
/// a picture of the whole frame appears at once.
#[derive(Debug, Default)]
pub struct Steering {
    wishes: Mutex<Wishes>,
    /// Bumped at each change, so that work lists are sorted again.
    version: AtomicU64,
    /// Told by the render as it takes up and finishes the rectangle.
    region_work: Mutex<Option<RegionWork>>,
}

impl Steering {
    pub fn new() -> Steering {
        Steering::default()
    }

    pub fn set_focus(&self, focus: Option<Focus>) {
        self.change(|w| w.focus = focus);
    }

    /// Work inside `region` first.
    pub fn set_region(&self, region: Option<Rect>) {
        self.change(|w| w.region = region);
    }

    fn change(&self, f: impl FnOnce(&mut Wishes)) {
        if let Ok(mut w) = self.wishes.lock() {
            f(&mut w);
        }
        self.version.fetch_add(1, Ordering::SeqCst);
    }

    /// Where the render stands with the rectangle: `None` until refinement
    /// takes it up (the first pass comes before), and after it is cleared.
    pub fn region_work(&self) -> Option<RegionWork> {
        self.region_work.lock().ok().and_then(|w| *w)
    }

    pub(crate) fn set_region_work(&self, work: Option<RegionWork>) {
        if let Ok(mut w) = self.region_work.lock() {
            *w = work;
        }
    }

    pub(crate) fn version(&self) -> u64 {
        self.version.load(Ordering::SeqCst)
    }

    pub(crate) fn wishes(&self) -> (u64, Wishes) {
        let version = self.version.load(Ordering::SeqCst);
        (version, self.wishes.lock().map(|w| *w).unwrap_or_default())
    }
}

/// Which kind of work a queue hands out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Work {
    /// Rows of the first pass (items are row numbers).
    Rows,
    /// Pixels of a refinement pass (items are pixel indices).
    Pixels,
}

/// The work of one pass, handed out best first as the steering stands
/// when it is taken.
pub(crate) struct Queue<'a> {
    steering: &'a Steering,
    kind: Work,
    width: usize,
    /// Items left with their position in the original order, the best
    /// last, sorted for the steering's `version`.
    left: Mutex<(u64, Vec<(u32, usize)>)>,
    /// The pass's own order of the items, by position: their rank when
    /// nothing else decides.
    own: Vec<usize>,
}

impl<'a> Queue<'a> {
    /// The rows of the first pass of a `width` x `height` frame, coarse to
    /// fine unless steered.
    pub(crate) fn rows(steering: &'a Steering, width: usize, height: usize) -> Queue<'a> {
        let own = (0..height).map(|y| coarse_rank(y, height)).collect();
        Queue::new(
            steering,
            Work::Rows,
            width,
            (0..height as u32).collect(),
            own,
        )
    }

    /// The pixels of a refinement pass, `interest` of each (by position)
    /// deciding their order unless steered: the most interesting first.
    pub(crate) fn pixels(
        steering: &'a Steering,
        width: usize,
        items: Vec<u32>,
        interest: &[f64],
    ) -> Queue<'a> {
        let mut by_interest: Vec<usize> = (0..items.len()).collect();
        by_interest.sort_by(|&a, &b| interest[b].total_cmp(&interest[a]));
        let mut own = vec![0; items.len()];
        for (rank, pos) in by_interest.into_iter().enumerate() {
            own[pos] = rank;
        }
        Queue::new(steering, Work::Pixels, width, items, own)
    }

    fn new(
        steering: &'a Steering,
        kind: Work,
        width: usize,
        items: Vec<u32>,
        own: Vec<usize>,
    ) -> Queue<'a> {
        let left = items
            .into_iter()
            .enumerate()
            .map(|(pos, i)| (i, pos))
            .collect();
        Queue {
            steering,
            kind,
            width,
            left: Mutex::new((u64::MAX, left)),
            own,
        }
    }

    /// Up to `n` items, each with its position in the original order.
    pub(crate) fn take(&self, n: usize, out: &mut Vec<(u32, usize)>) {
        out.clear();
        let (version, wishes) = self.steering.wishes();
        let Ok(mut left) = self.left.lock() else {
            return;
        };
        if left.0 != version {
            left.0 = version;
            let key = |&(i, pos): &(u32, usize)| std::cmp::Reverse(self.rank(wishes, i, pos));
            left.1.sort_by_key(key);
        }
        let keep = left.1.len().saturating_sub(n);
        out.extend(left.1.drain(keep..).rev());
    }

    /// Smaller is sooner: inside the region, then near the focus, then the
    /// pass's own order (coarse to fine for rows, the most interesting
    /// pixels first in refinement).
    fn rank(&self, wishes: Wishes, item: u32, pos: usize) -> (usize, usize, usize) {
        let (x, y) = match self.kind {
            Work::Rows => (usize::MAX, item as usize),
            Work::Pixels => (item as usize % self.width, item as usize / self.width),
        };
        let region = wishes.region.map_or(0, |r| match self.kind {
            Work::Rows => r.distance(r.x0, y),
            Work::Pixels => {
                if r.contains(x, y) {
                    0
                } else {
                    1 + r.distance(x, y)
                }
            }
        });
        let focus = wishes.focus.map_or(0, |f| match self.kind {
            Work::Rows => f.y.abs_diff(y),
            Work::Pixels => f.x.abs_diff(x).max(f.y.abs_diff(y)),
        });
        (region, focus, self.own[pos])
    }
}

/// Where row `y` of `h` comes in a coarse-to-fine order: rows at multiples
/// of 32 first, then of 16, 8, 4, 2, then the rest, each level top down.
fn coarse_rank(y: usize, h: usize) -> usize {
    let level = (y.trailing_zeros().min(5)) as usize;
    // Levels from the coarsest (5) down; within one, top to bottom.
    (5 - level) * h + y
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drain(q: &Queue, n: usize) -> Vec<u32> {
        let mut all = Vec::new();
        let mut got = Vec::new();
        loop {
            q.take(n, &mut got);
            if got.is_empty() {
                return all;
            }
            all.extend(got.iter().map(|&(i, _)| i));
        }
    }

    #[test]
    fn rows_go_coarse_to_fine_and_near_the_focus_first() {
        let s = Steering::new();
        let q = Queue::rows(&s, 10, 70);
        let order = drain(&q, 1);
        assert_eq!(&order[..3], &[0, 32, 64]);
        assert_eq!(order.len(), 70);
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (0..70).collect::<Vec<_>>());
        s.set_focus(Some(Focus {
            x: 0,
            y: 40,
            mode: FocusMode::Single,
        }));
        let q = Queue::rows(&s, 10, 70);
        assert_eq!(&drain(&q, 1)[..3], &[40, 39, 41]);
    }

    #[test]
    fn pixels_inside_the_region_come_first_and_steering_applies_mid_pass() {
        let s = Steering::new();
        // The most interesting first: here, the later pixels.
        let interest: Vec<f64> = (0..100).map(f64::from).collect();
        let q = Queue::pixels(&s, 10, (0..100).collect(), &interest);
        let mut got = Vec::new();
        q.take(5, &mut got);
        assert_eq!(
            got.iter().map(|g| g.0).collect::<Vec<_>>(),
            [99, 98, 97, 96, 95]
        );
        // Items keep their position in the original order.
        assert_eq!(got[3], (96, 96));
        s.set_region(Some(Rect {
            x0: 6,
            y0: 6,
            x1: 8,
            y1: 8,
        }));
        q.take(4, &mut got);
        let mut inside: Vec<u32> = got.iter().map(|g| g.0).collect();
        inside.sort();
        assert_eq!(inside, [66, 67, 76, 77]);
        assert_eq!(drain(&q, 7).len(), 100 - 9);
    }
}
