//! Random numbers.
//!
//! `Drand48` reproduces the C library's `drand48()` bit for bit: rayshade
//! fills its noise tables from it (seeded with 1), so the procedural textures
//! only match the reference images if this generator is exact. The same
//! generator is cheap and good enough for jittered sampling, where each
//! pixel gets its own stream seeded from (frame, x, y) so images do not
//! depend on the thread count.

#[derive(Clone, Debug)]
pub struct Drand48 {
    state: u64,
}

const A: u64 = 0x5_DEEC_E66D;
const C: u64 = 0xB;
const MASK: u64 = (1 << 48) - 1;

impl Drand48 {
    /// Equivalent of `srand48(seed)`: the high 32 bits of the state are the
    /// seed, the low 16 bits are 0x330E.
    pub fn new(seed: u32) -> Drand48 {
        Drand48 {
            state: ((seed as u64) << 16) | 0x330E,
        }
    }

    /// A generator for one pixel of one frame (and one pass), independent of
    /// the order pixels are rendered in.
    pub fn for_pixel(frame: u32, x: u32, y: u32, pass: u32) -> Drand48 {
        // SplitMix64 finalizer spreads the coordinates over all 48 bits.
        let mut z = (frame as u64) << 48 ^ (x as u64) << 32 ^ (y as u64) << 8 ^ pass as u64;
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        Drand48 { state: z & MASK }
    }

    /// Advances the generator by `n` draws at once (as `n` calls of
    /// `next_f64` would), composing the affine step by repeated squaring.
    pub fn skip(&mut self, mut n: u64) {
        // (mul, add): the map state -> mul * state + add, for 2^k steps.
        let (mut mul, mut add) = (A, C);
        while n > 0 {
            if n & 1 == 1 {
                self.state = (mul.wrapping_mul(self.state).wrapping_add(add)) & MASK;
            }
            add = (mul.wrapping_mul(add).wrapping_add(add)) & MASK;
            mul = mul.wrapping_mul(mul) & MASK;
            n >>= 1;
        }
    }

    /// Next value in [0, 1), exactly as `drand48()`.
    pub fn next_f64(&mut self) -> f64 {
        self.state = (A.wrapping_mul(self.state).wrapping_add(C)) & MASK;
        self.state as f64 / (1u64 << 48) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skip_is_that_many_draws() {
        for n in [0u64, 1, 2, 3, 4095, 4096, 123_457] {
            let mut a = Drand48::new(1);
            for _ in 0..n {
                a.next_f64();
            }
            let mut b = Drand48::new(1);
            b.skip(n);
            assert_eq!(a.next_f64(), b.next_f64(), "n = {n}");
        }
    }

    #[test]
    fn matches_c_drand48_seeded_with_one() {
        // First values of drand48() after srand48(1), printed by the C
        // program (conformance/noise-values.tsv, header comment).
        #[allow(clippy::excessive_precision)]
        let expected = [
            0.041630344771878214,
            0.45449244472862915,
            0.8348172181669149,
            0.33598603014520023,
            0.56548940356613642,
        ];
        let mut r = Drand48::new(1);
        for e in expected {
            assert_eq!(r.next_f64(), e);
        }
    }

    #[test]
    fn pixel_streams_differ() {
        let a = Drand48::for_pixel(0, 1, 2, 0).next_f64();
        let b = Drand48::for_pixel(0, 2, 1, 0).next_f64();
        assert_ne!(a, b);
    }
}
