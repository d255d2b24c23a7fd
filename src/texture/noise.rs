//! Robert Skinner's Perlin-style lattice noise, as rayshade computes it, and
//! the fractal sums built on it.
//!
//! The lattice tables are filled exactly as rayshade fills them (a shuffle
//! driven by `drand48` seeded with 1, and a CRC-16 of the bytes of scaled
//! doubles), and every sum is accumulated in rayshade's order, so the
//! procedural textures reproduce the reference images bit for bit.

use std::sync::LazyLock;

use crate::math::{EPSILON, Vec3};
use crate::random::Drand48;

/// Offset added to every coordinate so lattice indices are positive (the
/// integer part is taken by truncation, as a C cast does).
const MIN_COORD: f64 = -1_000_000.0;
/// Number of random lattice values; an index is a byte plus up to 11.
const RTABLE_SIZE: usize = 267;
const HASH_SIZE: usize = 4096;

struct Tables {
    hash: [u16; HASH_SIZE],
    rtable: [f64; RTABLE_SIZE],
}

static TABLES: LazyLock<Tables> = LazyLock::new(Tables::build);

/// The CRC-16/ARC lookup table (reflected polynomial 0xA001), which rayshade
/// uses to turn the bytes of a double into a pseudo-random value.
fn crc_table() -> [u16; 256] {
    let mut table = [0u16; 256];
    for (i, slot) in table.iter_mut().enumerate() {
        let mut crc = i as u16;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xA001
            } else {
                crc >> 1
            };
        }
        *slot = crc;
    }
    table
}

fn crc16(table: &[u16; 256], bytes: &[u8]) -> u16 {
    bytes.iter().fold(0u16, |crc, &b| {
        (crc >> 8) ^ table[((crc as u8) ^ b) as usize]
    })
}

impl Tables {
    fn build() -> Tables {
        // A Fisher-Yates-style shuffle of 0..4096, from the top down.
        let mut rng = Drand48::new(1);
        let mut hash = [0u16; HASH_SIZE];
        for (i, h) in hash.iter_mut().enumerate() {
            *h = i as u16;
        }
        for i in (1..HASH_SIZE).rev() {
            let j = (rng.next_f64() * HASH_SIZE as f64) as usize;
            hash.swap(i, j);
        }

        // Each lattice value is the CRC of the in-memory bytes of the vector
        // (i, i, i) * 0.12345 (three little-endian doubles, as on the x86
        // machines the reference was rendered on), mapped to [-1, 1).
        let crc = crc_table();
        let mut rtable = [0.0; RTABLE_SIZE];
        for (i, r) in rtable.iter_mut().enumerate() {
            let c = i as f64 * 0.12345;
            let mut bytes = [0u8; 24];
            for k in 0..3 {
                bytes[k * 8..k * 8 + 8].copy_from_slice(&c.to_le_bytes());
            }
            *r = crc16(&crc, &bytes) as f64 * (2.0 / 65536.0) - 1.0;
        }
        Tables { hash, rtable }
    }

    fn hash3(&self, a: i32, b: i32, c: i32) -> usize {
        let h = &self.hash;
        let i = h[(a & 0xfff) as usize] as i32 ^ (b & 0xfff);
        let i = h[i as usize] as i32 ^ (c & 0xfff);
        (h[i as usize] & 0xff) as usize
    }

    /// One corner's contribution: weight times (constant + gradient . offset).
    fn incr(&self, m: usize, s: f64, x: f64, y: f64, z: f64) -> f64 {
        let r = &self.rtable;
        s * (r[m] * 0.5 + r[m + 1] * x + r[m + 2] * y + r[m + 3] * z)
    }
}

fn scurve(a: f64) -> f64 {
    a * a * (3.0 - 2.0 * a)
}

/// The lattice cell of a point: integer corner, fractional offsets, and the
/// smoothed interpolation weights.
struct Cell {
    ix: i32,
    iy: i32,
    iz: i32,
    /// The far corner: `ix + 1` and so on, wrapping where a coordinate too
    /// large for an `i32` saturated (only the low bits reach the hash).
    jx: i32,
    jy: i32,
    jz: i32,
    x: f64,
    y: f64,
    z: f64,
    sx: f64,
    sy: f64,
    sz: f64,
    tx: f64,
    ty: f64,
    tz: f64,
}

impl Cell {
    fn new(p: Vec3) -> Cell {
        let x = p.x - MIN_COORD;
        let y = p.y - MIN_COORD;
        let z = p.z - MIN_COORD;
        let (ix, iy, iz) = (x as i32, y as i32, z as i32);
        let sx = scurve(x - ix as f64);
        let sy = scurve(y - iy as f64);
        let sz = scurve(z - iz as f64);
        Cell {
            ix,
            iy,
            iz,
            jx: ix.wrapping_add(1),
            jy: iy.wrapping_add(1),
            jz: iz.wrapping_add(1),
            x,
            y,
            z,
            sx,
            sy,
            sz,
            tx: 1.0 - sx,
            ty: 1.0 - sy,
            tz: 1.0 - sz,
        }
    }
}

/// Scalar noise in roughly [-1, 1].
pub fn noise3(p: Vec3) -> f64 {
    let t = &*TABLES;
    let c = Cell::new(p);
    let (jx, jy, jz) = (c.jx, c.jy, c.jz);
    let (fx0, fy0, fz0) = (c.x - c.ix as f64, c.y - c.iy as f64, c.z - c.iz as f64);
    let (fx1, fy1, fz1) = (c.x - jx as f64, c.y - jy as f64, c.z - jz as f64);

    let mut sum = t.incr(t.hash3(c.ix, c.iy, c.iz), c.tx * c.ty * c.tz, fx0, fy0, fz0);
    sum += t.incr(t.hash3(jx, c.iy, c.iz), c.sx * c.ty * c.tz, fx1, fy0, fz0);
    sum += t.incr(t.hash3(c.ix, jy, c.iz), c.tx * c.sy * c.tz, fx0, fy1, fz0);
    sum += t.incr(t.hash3(jx, jy, c.iz), c.sx * c.sy * c.tz, fx1, fy1, fz0);
    sum += t.incr(t.hash3(c.ix, c.iy, jz), c.tx * c.ty * c.sz, fx0, fy0, fz1);
    sum += t.incr(t.hash3(jx, c.iy, jz), c.sx * c.ty * c.sz, fx1, fy0, fz1);
    sum += t.incr(t.hash3(c.ix, jy, jz), c.tx * c.sy * c.sz, fx0, fy1, fz1);
    sum += t.incr(t.hash3(jx, jy, jz), c.sx * c.sy * c.sz, fx1, fy1, fz1);
    sum
}

/// Vector-valued noise: three decorrelated noises from shifted table entries.
pub fn dnoise3(p: Vec3) -> Vec3 {
    let t = &*TABLES;
    let c = Cell::new(p);
    let (jx, jy, jz) = (c.jx, c.jy, c.jz);
    let (fx0, fy0, fz0) = (c.x - c.ix as f64, c.y - c.iy as f64, c.z - c.iz as f64);
    let (fx1, fy1, fz1) = (c.x - jx as f64, c.y - jy as f64, c.z - jz as f64);

    let corner = |m: usize, s: f64, px: f64, py: f64, pz: f64| Vec3 {
        x: t.incr(m, s, px, py, pz),
        y: t.incr(m + 4, s, px, py, pz),
        z: t.incr(m + 8, s, px, py, pz),
    };
    // Rayshade visits the corners in a Gray-code order, different from
    // `noise3`; keeping it keeps the rounding of the sums identical.
    let mut r = corner(t.hash3(c.ix, c.iy, c.iz), c.tx * c.ty * c.tz, fx0, fy0, fz0);
    r += corner(t.hash3(jx, c.iy, c.iz), c.sx * c.ty * c.tz, fx1, fy0, fz0);
    r += corner(t.hash3(jx, jy, c.iz), c.sx * c.sy * c.tz, fx1, fy1, fz0);
    r += corner(t.hash3(c.ix, jy, c.iz), c.tx * c.sy * c.tz, fx0, fy1, fz0);
    r += corner(t.hash3(c.ix, jy, jz), c.tx * c.sy * c.sz, fx0, fy1, fz1);
    r += corner(t.hash3(jx, jy, jz), c.sx * c.sy * c.sz, fx1, fy1, fz1);
    r += corner(t.hash3(jx, c.iy, jz), c.sx * c.ty * c.sz, fx1, fy0, fz1);
    r += corner(t.hash3(c.ix, c.iy, jz), c.tx * c.ty * c.sz, fx0, fy0, fz1);
    r
}

/// Octave count as a loop bound; rayshade's `while (octaves--)` does nothing
/// useful for a negative count, so it is treated as zero.
fn octave_count(octaves: i32) -> u32 {
    octaves.max(0) as u32
}

/// Fractional Brownian motion: octaves of noise, frequency times `lambda`
/// and amplitude times `omega` per octave.
pub fn fbm(p: Vec3, omega: f64, lambda: f64, octaves: i32) -> f64 {
    let mut a = 0.0;
    let mut o = 1.0;
    let mut tp = p;
    for _ in 0..octave_count(octaves) {
        a += o * noise3(tp);
        tp *= lambda;
        o *= omega;
    }
    a
}

/// Vector fBm, stopping early once the amplitude is negligible.
pub fn vfbm(p: Vec3, omega: f64, lambda: f64, octaves: i32) -> Vec3 {
    let mut ans = Vec3::ZERO;
    let mut tp = p;
    let mut o = 1.0;
    for _ in 0..octave_count(octaves) {
        let n = dnoise3(tp);
        ans.x += o * n.x;
        ans.y += o * n.y;
        ans.z += o * n.z;
        o *= omega;
        if o < EPSILON {
            break;
        }
        tp *= lambda;
    }
    ans
}

/// Turbulence-like sum with amplitude halving and frequency doubling.
pub fn chaos(p: Vec3, octaves: i32) -> f64 {
    let mut s = 1.0;
    let mut t = 0.0;
    let mut tp = p;
    for _ in 0..octave_count(octaves) {
        t += noise3(tp) * s;
        s *= 0.5;
        tp *= 2.0;
    }
    t
}

/// Like [`chaos`] but summing absolute values (used by the fog deck).
pub fn pa_chaos(p: Vec3, octaves: i32) -> f64 {
    let mut s = 1.0;
    let mut t = 0.0;
    let mut tp = p;
    for _ in 0..octave_count(octaves) {
        t += (noise3(tp) * s).abs();
        s *= 0.5;
        tp *= 2.0;
    }
    t
}

/// Marble veins: a chaos-perturbed sine along z, mapped to [0, 1].
pub fn marble(p: Vec3) -> f64 {
    let i = (8.0 * chaos(p, 6) + 7.0 * p.z).sin() + 1.0;
    (0.5 * i).powf(0.77)
}

/// Vector fBm variant whose point is scaled before the sum is updated.
pub fn wrinkled(p: Vec3, lambda: f64, omega: f64, octaves: i32) -> Vec3 {
    let mut res = Vec3::ZERO;
    let mut s = 1.0;
    let mut point = p;
    for _ in 0..octave_count(octaves) {
        let tmp = dnoise3(point);
        point *= lambda;
        res.x += tmp.x * s;
        res.y += tmp.y * s;
        res.z += tmp.z * s;
        s *= omega;
    }
    res
}

#[cfg(test)]
#[allow(clippy::excessive_precision)]
mod tests {
    use super::*;
    use crate::math::vec3;

    /// A coordinate beyond the `i32` range saturates, and the far corner
    /// wraps to the other end instead of overflowing (a texture scaled by
    /// 2.5e47 reached it).
    #[test]
    fn far_corners_of_huge_coordinates_wrap() {
        let c = Cell::new(vec3(1e47, -1e47, 0.5));
        assert_eq!((c.ix, c.jx), (i32::MAX, i32::MIN));
        assert_eq!((c.iy, c.jy), (i32::MIN, i32::MIN + 1));
        assert_eq!(c.jz, c.iz + 1);
        let _ = (
            noise3(vec3(1e47, 1e47, 1e47)),
            dnoise3(vec3(-1e300, 1e300, 0.0)),
        );
    }

    /// Rows of the conformance corpus's noise-values.tsv, printed by the C
    /// rayshade noise code: point, Noise3, DNoise3 (x, y, z), fBm(0.5, 2, 6),
    /// Marble, Chaos(6).
    const ROWS: [[f64; 10]; 8] = [
        [
            0.0,
            0.0,
            0.0,
            -0.0339202880859,
            -0.0339202880859,
            -0.0859375,
            0.423065185547,
            -0.0667805671692,
            0.339007687591,
            -0.0667805671692,
        ],
        [
            0.5,
            0.25,
            0.125,
            0.0509102391079,
            0.0509102391079,
            -0.268710474484,
            0.580329059158,
            0.244450991042,
            0.720248223657,
            0.244450991042,
        ],
        [
            1.3,
            -2.7,
            0.4,
            0.155327296693,
            0.155327296693,
            -0.182586179294,
            -0.0226979814778,
            -0.0216160737885,
            0.798059687905,
            -0.0216160737885,
        ],
        [
            -3.21,
            4.5,
            7.77,
            -0.0552737330794,
            -0.0552737330794,
            -0.00341887306276,
            0.148578011552,
            -0.0609407783069,
            0.356850153059,
            -0.0609407783069,
        ],
        [
            10.1,
            20.2,
            -30.3,
            0.209024745183,
            0.209024745183,
            0.241476870587,
            -0.262854409891,
            0.172762060302,
            0.687385520566,
            0.172762060302,
        ],
        [
            0.999,
            1.001,
            2.5,
            0.222519953019,
            0.222519953019,
            0.456735432226,
            -0.19877863758,
            -0.0630902412773,
            0.0490976805601,
            -0.0630902412773,
        ],
        [
            123.456,
            -78.9,
            0.001,
            -0.184860889067,
            -0.184860889067,
            0.0798986377055,
            -0.180184321459,
            -0.264464758244,
            0.129908636519,
            -0.264464758244,
        ],
        [
            -0.3,
            -0.6,
            -0.9,
            0.504202236023,
            0.504202236023,
            -0.327055802685,
            0.182476495685,
            0.60147304923,
            0.00738272858479,
            0.60147304923,
        ],
    ];

    /// Full-precision values printed by rayshade's noise.c (compiled with
    /// drand48) at the same points: Noise3, DNoise3 x/y/z, Marble, Chaos(6).
    /// Equality is exact: same tables, same order of operations.
    const EXACT: [[f64; 6]; 8] = [
        [
            -0.0339202880859375,
            -0.0339202880859375,
            -0.0859375,
            0.423065185546875,
            0.33900768759140892,
            -0.066780567169189453,
        ],
        [
            0.050910239107906818,
            0.050910239107906818,
            -0.2687104744836688,
            0.58032905915752053,
            0.72024822365681507,
            0.24445099104195833,
        ],
        [
            0.15532729669310086,
            0.15532729669310086,
            -0.18258617929399773,
            -0.022697981477796489,
            0.79805968790479753,
            -0.021616073788542103,
        ],
        [
            -0.055273733079448245,
            -0.055273733079448245,
            -0.0034188730627571695,
            0.14857801155205752,
            0.35685015305913181,
            -0.060940778306900638,
        ],
        [
            0.20902474518336897,
            0.20902474518336897,
            0.24147687058731618,
            -0.26285440989058972,
            0.68738552056621427,
            0.17276206030173266,
        ],
        [
            0.22251995301921948,
            0.22251995301921948,
            0.45673543222566648,
            -0.19877863758039774,
            0.049097680560084921,
            -0.063090241277325793,
        ],
        [
            -0.18486088906749867,
            -0.18486088906749867,
            0.079898637705460115,
            -0.18018432145891866,
            0.12990863651882908,
            -0.26446475824358534,
        ],
        [
            0.50420223602341707,
            0.50420223602341707,
            -0.32705580268528855,
            0.18247649568487892,
            0.0073827285847906082,
            0.60147304922970823,
        ],
    ];

    #[test]
    fn noise_is_bit_exact() {
        for (r, e) in ROWS.iter().zip(EXACT) {
            let p = vec3(r[0], r[1], r[2]);
            let d = dnoise3(p);
            assert_eq!(
                [noise3(p), d.x, d.y, d.z, marble(p), chaos(p, 6)],
                e,
                "{p:?}"
            );
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn crc_table_is_rayshades() {
        // First, second and last entries of rayshade's xtab.
        let t = crc_table();
        assert_eq!(t[0], 0x0000);
        assert_eq!(t[1], 0xc0c1);
        assert_eq!(t[8], 0xc601);
        assert_eq!(t[255], 0x4040);
    }

    #[test]
    fn hash_table_is_a_permutation() {
        let mut seen = vec![false; HASH_SIZE];
        for &h in TABLES.hash.iter() {
            assert!(!seen[h as usize]);
            seen[h as usize] = true;
        }
    }

    #[test]
    fn noise_matches_c_values() {
        for r in ROWS {
            let p = vec3(r[0], r[1], r[2]);
            assert!(close(noise3(p), r[3]), "Noise3 {p:?}: {}", noise3(p));
            let d = dnoise3(p);
            assert!(close(d.x, r[4]), "DNoise3.x {p:?}: {}", d.x);
            assert!(close(d.y, r[5]), "DNoise3.y {p:?}: {}", d.y);
            assert!(close(d.z, r[6]), "DNoise3.z {p:?}: {}", d.z);
            assert!(close(fbm(p, 0.5, 2.0, 6), r[7]), "fBm {p:?}");
            assert!(close(marble(p), r[8]), "Marble {p:?}");
            assert!(close(chaos(p, 6), r[9]), "Chaos {p:?}");
        }
    }

    #[test]
    fn vector_sums_follow_their_definitions() {
        let p = vec3(0.5, 0.25, 0.125);
        // One octave of VfBm / Wrinkled is DNoise3 itself.
        assert_eq!(vfbm(p, 0.5, 2.0, 1), dnoise3(p));
        assert_eq!(wrinkled(p, 2.0, 0.5, 1), dnoise3(p));
        // Two octaves: d(p) + omega * d(lambda p).
        let two = dnoise3(p) + dnoise3(p * 2.0) * 0.5;
        assert!((vfbm(p, 0.5, 2.0, 2) - two).length() < 1e-15);
        assert!((wrinkled(p, 2.0, 0.5, 2) - two).length() < 1e-15);
        // VfBm stops once the amplitude falls under EPSILON.
        assert_eq!(vfbm(p, 1e-6, 2.0, 5), dnoise3(p));
        // PAChaos of one octave is |Noise3|.
        assert_eq!(pa_chaos(p, 1), noise3(p).abs());
        assert_eq!(fbm(p, 0.5, 2.0, 0), 0.0);
        assert_eq!(chaos(p, -3), 0.0);
    }
}
