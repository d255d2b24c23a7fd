//! The hierarchy's boxes in single precision, for shadow rays walked in
//! any order (`Bvh::traverse_any_order`).
//!
//! A shadow ray's answer is whether some child it reaches is hit, so a walk
//! may enter more boxes than the double-precision walk does, never fewer:
//! the children's own tests decide. Here each box is rounded outward to
//! f32, and the slab test, done in f32 four lanes at a time, widens its
//! interval by a bound on its own rounding (worked out below), so every box
//! the f64 test of `BoxRay::enter` enters is entered (and a few grazed
//! ones more). A node takes 128 bytes rather than 256, and a visit half the
//! instructions.

use super::{Node, WIDTH};
use crate::math::Ray;

/// A node's four boxes rounded outward to f32, with what each lane leads to.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(super) struct Node32 {
    pub lo: [[f32; WIDTH]; 3],
    pub hi: [[f32; WIDTH]; 3],
    /// As `Node::child`.
    pub child: [u32; WIDTH],
    /// As `Node::count`.
    pub count: [u16; WIDTH],
    /// Lanes in use, for the statistics.
    pub lanes: u32,
}

/// The largest f32 at most `x`.
#[inline]
fn down(x: f64) -> f32 {
    let y = x as f32;
    if y as f64 > x { y.next_down() } else { y }
}

/// The smallest f32 at least `x`.
#[inline]
fn up(x: f64) -> f32 {
    let y = x as f32;
    if (y as f64) < x { y.next_up() } else { y }
}

impl Node32 {
    /// `n` with its boxes rounded outward, or `None` if a leaf holds more
    /// items than a lane's count here can say.
    pub fn from_node(n: &Node) -> Option<Node32> {
        let mut count = [0u16; WIDTH];
        for (c, &k) in count.iter_mut().zip(&n.count) {
            *c = u16::try_from(k).ok()?;
        }
        Some(Node32 {
            lo: n.lo.map(|axis| axis.map(down)),
            hi: n.hi.map(|axis| axis.map(up)),
            child: n.child,
            count,
            lanes: n.lanes,
        })
    }
}

/// Unit roundoff of f32.
const U32: f64 = f32::EPSILON as f64 / 2.0;

/// The slack's part that grows with the distances: each slab distance is
/// off by at most three roundings (the subtraction, the reciprocal's
/// conversion, the product), so 3u of its size, on the entry and on the
/// exit side; the f64 test pads by 1e-9 of the exit distance; the sum
/// with the slack rounds once more. Ten roundings and twice the pad cover
/// that with room to spare.
const SLACK_REL: f32 = (10.0 * U32 + 2e-9) as f32;

/// Beyond this, origins and reciprocals are left to the f64 walk, so that
/// no product of a box coordinate (at most f32::MAX) overflows in a way
/// the bound does not cover.
const LIMIT: f64 = 1e30;

/// A shadow ray set up for the f32 box test.
pub(super) struct BoxRay32 {
    org: [f32; WIDTH - 1],
    inv: [f32; WIDTH - 1],
    neg: [bool; WIDTH - 1],
    /// The slack's part that does not grow with the distances: rounding the
    /// origin to f32 moves every slab distance along axis a by up to
    /// |o - o32| |inv|, on either side of the interval.
    slack_abs: f32,
}

impl BoxRay32 {
    /// `None` when the ray's numbers are too large for the bound to hold
    /// (the caller then walks in f64).
    #[inline(always)]
    pub fn new(ray: &Ray, inv: [f64; 3]) -> Option<BoxRay32> {
        let pos = [ray.pos.x, ray.pos.y, ray.pos.z];
        let mut org = [0.0f32; 3];
        let mut inv32 = [0.0f32; 3];
        let mut shift: f64 = 0.0;
        for a in 0..3 {
            let (o, i) = (pos[a], inv[a]);
            // NaN fails both comparisons: such a ray never gets here (it
            // meets nothing), but would go to the f64 walk if it did.
            // A reciprocal below 1/LIMIT could lose its relative precision
            // as a subnormal f32.
            let finite_ok = i.abs() <= LIMIT && i.abs() >= 1.0 / LIMIT;
            if !(o.abs() <= LIMIT) || !(finite_ok || i.is_infinite()) {
                return None;
            }
            org[a] = o as f32;
            inv32[a] = i as f32;
            // With an infinite reciprocal (the ray runs along the slabs)
            // only the signs of the differences count, and rounding the
            // origin to nearest keeps them where they matter: o32 is never
            // below a box's rounded-down side unless o is, nor above its
            // rounded-up side unless o is.
            if i.is_finite() {
                shift = shift.max((o - org[a] as f64).abs() * i.abs());
            }
        }
        // Twice (entry and exit), with room for the roundings of this very
        // sum and of its conversion (less than 1e-7 of it), and a floor
        // for f32's subnormal range.
        let slack_abs = ((2e-9 + 2.0 * shift) * (1.0 + 1e-6) + 1e-30) as f32;
        Some(BoxRay32 {
            org,
            inv: inv32,
            neg: inv.map(|i| i < 0.0),
            slack_abs,
        })
    }

    /// The lanes (bit l for lane l) whose boxes the ray may enter within
    /// [tmin, tmax], every one `BoxRay::enter` enters for the same ray and
    /// node with the same distances in f64, and each lane's entry distance
    /// (near enough to visit the nearer boxes first).
    #[inline(always)]
    pub fn enter(&self, n: &Node32, tmin: f32, tmax: f32) -> (u32, [f32; WIDTH]) {
        #[cfg(target_arch = "x86_64")]
        {
            self.enter_sse(n, tmin, tmax)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.enter_scalar(n, tmin, tmax)
        }
    }

    /// `enter_scalar` in SSE (part of x86-64), four lanes at once,
    /// with the same results: `max`/`min` give their second operand when
    /// either is NaN, as the scalar comparisons keep the interval.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn enter_sse(&self, n: &Node32, tmin: f32, tmax: f32) -> (u32, [f32; WIDTH]) {
        use std::arch::x86_64::*;
        // SAFETY: SSE is part of x86-64; the loads read four-element arrays.
        unsafe {
            let mut t0 = _mm_set1_ps(tmin);
            let mut t1 = _mm_set1_ps(tmax);
            for a in 0..3 {
                let (near, far) = if self.neg[a] {
                    (&n.hi[a], &n.lo[a])
                } else {
                    (&n.lo[a], &n.hi[a])
                };
                let o = _mm_set1_ps(self.org[a]);
                let iv = _mm_set1_ps(self.inv[a]);
                let tn = _mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(near.as_ptr()), o), iv);
                let tf = _mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(far.as_ptr()), o), iv);
                t0 = _mm_max_ps(tn, t0);
                t1 = _mm_min_ps(tf, t1);
            }
            let abs = _mm_castsi128_ps(_mm_set1_epi32(i32::MAX));
            let size = _mm_add_ps(_mm_and_ps(t0, abs), _mm_and_ps(t1, abs));
            let slack = _mm_add_ps(
                _mm_set1_ps(self.slack_abs),
                _mm_mul_ps(_mm_set1_ps(SLACK_REL), size),
            );
            let mask = _mm_movemask_ps(_mm_cmple_ps(t0, _mm_add_ps(t1, slack))) as u32;
            let mut out = [0.0; WIDTH];
            _mm_storeu_ps(out.as_mut_ptr(), t0);
            (mask, out)
        }
    }

    /// The test written plainly, lane by lane: the definition the vector
    /// version follows, and the one other targets use.
    ///
    /// Why it enters every box the f64 test enters: let the f64 test
    /// enter a lane, so that, for the axes a and b giving this test's entry
    /// t0 and exit t1, near64_a <= far64_b + pad (pad = 1e-9 (1 + |t1|)).
    /// The f32 box contains the f64 one, so its exact slab distances are
    /// at least as wide; each computed distance here is off from its exact
    /// value by at most 3u of its size plus the origin's shift |o - o32|
    /// |inv| (an infinite reciprocal gives the same infinities or NaN as
    /// in f64, see `new`), and the f64 distances are off by far less.
    /// tmin and tmax are rounded outward by the caller. So t0 <= t1 + pad
    /// + 2 (shift + 3u (|t0| + |t1|)), less than `slack`.
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    #[inline(always)]
    pub fn enter_scalar(&self, n: &Node32, tmin: f32, tmax: f32) -> (u32, [f32; WIDTH]) {
        let mut t0 = [tmin; WIDTH];
        let mut t1 = [tmax; WIDTH];
        for a in 0..3 {
            let (near, far) = if self.neg[a] {
                (&n.hi[a], &n.lo[a])
            } else {
                (&n.lo[a], &n.hi[a])
            };
            for l in 0..WIDTH {
                let tn = (near[l] - self.org[a]) * self.inv[a];
                let tf = (far[l] - self.org[a]) * self.inv[a];
                t0[l] = if tn > t0[l] { tn } else { t0[l] };
                t1[l] = if tf < t1[l] { tf } else { t1[l] };
            }
        }
        let mut mask = 0;
        for l in 0..WIDTH {
            let slack = self.slack_abs + SLACK_REL * (t0[l].abs() + t1[l].abs());
            if t0[l] <= t1[l] + slack {
                mask |= 1 << l;
            }
        }
        (mask, t0)
    }
}

/// `mindist` and `maxdist` rounded outward.
pub(super) fn interval32(mindist: f64, maxdist: f64) -> (f32, f32) {
    (down(mindist), up(maxdist))
}
