//! Float-to-byte conversion shared by every 8-bit writer.
//!
//! Rayshade keeps the user's `-G` value as a *display* gamma and encodes
//! pixels with the inverse exponent: a byte is `trunc(255 * x^(1/G))` after
//! clamping to [0, 1]. Truncation (not rounding) is what the C program does,
//! and matching it keeps our bytes identical to the reference images.
//! Alpha is never gamma corrected.

use crate::math::{EPSILON, FAR_AWAY};

/// Clamp to [0, 1] and truncate to a byte, without gamma correction.
///
/// NaN becomes 0, as it does with the C cast on the x86-64 builds the
/// references were made on (and as Rust's saturating cast gives).
pub fn correct(x: f64) -> u8 {
    if x < 0.0 {
        0
    } else if x > 1.0 {
        255
    } else {
        (x * 255.0) as u8
    }
}

/// `correct` of each of the four values, two at a time with SSE2 on
/// x86-64: `max` with 0 turns NaN and -0 into 0 and `min` with 1 caps the
/// rest, so truncating the scaled value gives `correct`'s byte without its
/// branches, which cost more than the arithmetic on a picture's worth.
#[inline(always)]
fn correct4(px: &[f64; 4]) -> [u8; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86-64, and the loads read the four
        // values of `px`.
        unsafe {
            let (zero, one, scale) = (_mm_setzero_pd(), _mm_set1_pd(1.0), _mm_set1_pd(255.0));
            let byte = |v: __m128d| {
                _mm_cvttpd_epi32(_mm_mul_pd(_mm_min_pd(_mm_max_pd(v, zero), one), scale))
            };
            let lo = byte(_mm_loadu_pd(px.as_ptr()));
            let hi = byte(_mm_loadu_pd(px.as_ptr().add(2)));
            let words = _mm_packs_epi32(_mm_unpacklo_epi64(lo, hi), _mm_setzero_si128());
            (_mm_cvtsi128_si32(_mm_packus_epi16(words, words)) as u32).to_le_bytes()
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        px.map(correct)
    }
}

/// Exponent applied to colours before quantisation for a display gamma `g`.
///
/// A (near) zero gamma cannot be inverted; rayshade then uses its "very far"
/// constant, which sends every value below 1 to black.
pub fn image_exponent(display_gamma: f64) -> f64 {
    if display_gamma.abs() > EPSILON {
        1.0 / display_gamma
    } else {
        FAR_AWAY
    }
}

/// Converts linear pixel values to output bytes for one display gamma.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantizer {
    exponent: f64,
}

impl Quantizer {
    /// `display_gamma` is the value given with `-G` (1 means no correction).
    pub fn new(display_gamma: f64) -> Quantizer {
        Quantizer {
            exponent: image_exponent(display_gamma),
        }
    }

    /// The exponent colours are raised to.
    pub fn exponent(&self) -> f64 {
        self.exponent
    }

    /// A colour channel: gamma corrected, clamped, truncated.
    pub fn color(&self, x: f64) -> u8 {
        if self.exponent == 1.0 {
            correct(x)
        } else {
            // powf of a negative base with a fractional exponent is NaN,
            // which `correct` maps to 0, just as the C code ends up doing.
            correct(x.powf(self.exponent))
        }
    }

    /// An alpha value: clamped and truncated, never gamma corrected.
    pub fn alpha(&self, x: f64) -> u8 {
        correct(x)
    }

    /// The three colour bytes of a pixel.
    pub fn rgb(&self, px: &[f64; 4]) -> [u8; 3] {
        [self.color(px[0]), self.color(px[1]), self.color(px[2])]
    }

    /// Appends the bytes of `pixels` to `out`: RGB, or RGBA with `alpha`.
    /// Done in parallel (on the current rayon pool) in runs of pixels: a
    /// large picture is megabytes of doubles to read.
    pub fn extend_bytes(&self, out: &mut Vec<u8>, pixels: &[[f64; 4]], alpha: bool) {
        use rayon::prelude::*;
        const RUN: usize = 4096;
        let n = if alpha { 4 } else { 3 };
        let start = out.len();
        out.resize(start + pixels.len() * n, 0);
        out[start..]
            .par_chunks_mut(RUN * n)
            .zip(pixels.par_chunks(RUN))
            .for_each(|(bytes, run)| {
                let bytes4 = |p: &[f64; 4]| {
                    if self.exponent == 1.0 {
                        correct4(p)
                    } else {
                        self.rgba(p)
                    }
                };
                // Fixed-size pixels, so that each is stored in place rather
                // than copied through a call.
                if alpha {
                    for (b, p) in bytes.as_chunks_mut::<4>().0.iter_mut().zip(run) {
                        *b = bytes4(p);
                    }
                } else {
                    for (b, p) in bytes.as_chunks_mut::<3>().0.iter_mut().zip(run) {
                        let [r, g, bl, _] = bytes4(p);
                        *b = [r, g, bl];
                    }
                }
            });
    }

    /// Colour bytes followed by the alpha byte.
    pub fn rgba(&self, px: &[f64; 4]) -> [u8; 4] {
        [
            self.color(px[0]),
            self.color(px[1]),
            self.color(px[2]),
            self.alpha(px[3]),
        ]
    }
}

/// C's `%g` with the default precision (6 significant digits, trailing
/// zeros removed, exponent form outside 1e-4 ..= 1e6), used for the gamma
/// comment rayshade writes into RLE headers.
pub fn format_g(x: f64) -> String {
    if x == 0.0 {
        return if x.is_sign_negative() { "-0" } else { "0" }.to_string();
    }
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".to_string()
        } else if x > 0.0 {
            "inf".to_string()
        } else {
            "-inf".to_string()
        };
    }
    const PRECISION: i32 = 6;
    // Round to 6 significant digits first: the decimal exponent that decides
    // the style is the one of the rounded value (999999.5 prints as 1e+06).
    let sci = format!("{:.*e}", (PRECISION - 1) as usize, x);
    let (mantissa, exp) = match sci.split_once('e') {
        Some((m, e)) => (m.to_string(), e.parse::<i32>().unwrap_or(0)),
        None => (sci.clone(), 0),
    };
    if !(-4..PRECISION).contains(&exp) {
        let m = strip_zeros(&mantissa);
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{m}e{sign}{:02}", exp.abs())
    } else {
        let decimals = (PRECISION - 1 - exp).max(0) as usize;
        strip_zeros(&format!("{:.*}", decimals, x))
    }
}

fn strip_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correct_clamps_and_truncates() {
        // picture.c: x < 0 -> 0, x > 1 -> 255, else (unsigned char)(x * 255.)
        assert_eq!(correct(-0.5), 0);
        assert_eq!(correct(0.0), 0);
        assert_eq!(correct(1.0), 255);
        assert_eq!(correct(7.0), 255);
        assert_eq!(correct(f64::NAN), 0);
        // 0.5 * 255 = 127.5 truncates to 127 (rounding would give 128).
        assert_eq!(correct(0.5), 127);
        // 0.2 * 255 = 51.000000000000003 in doubles -> 51; a hair below -> 50.
        assert_eq!(correct(0.2), 51);
        assert_eq!(correct(0.2 - 1e-12), 50);
        assert_eq!(correct(254.999 / 255.0), 254);
    }

    /// The four-at-a-time version agrees with `correct` everywhere,
    /// special values included.
    #[test]
    fn correct4_is_correct_on_each_value() {
        let mut values = vec![
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            0.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            1.0,
            1.0 - f64::EPSILON,
            1.0 + f64::EPSILON,
            0.5,
            254.0 / 255.0,
            254.999_999 / 255.0,
            1e300,
            -1e300,
        ];
        let mut x: u64 = 0x1234_5678;
        for _ in 0..10_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            values.push((x >> 11) as f64 / (1u64 << 53) as f64 * 1.4 - 0.2);
        }
        for w in values.windows(4) {
            let px = [w[0], w[1], w[2], w[3]];
            assert_eq!(correct4(&px), px.map(correct), "{px:?}");
        }
    }

    #[test]
    fn unit_gamma_is_plain_correct() {
        let q = Quantizer::new(1.0);
        assert_eq!(q.exponent(), 1.0);
        for i in 0..=1000 {
            let x = i as f64 / 1000.0;
            assert_eq!(q.color(x), correct(x));
        }
    }

    #[test]
    fn gamma_uses_inverse_exponent() {
        // -G 2: 0.25^(1/2) = 0.5 -> 127; 0.81^(1/2) = 0.9 -> 229.5 -> 229.
        let q = Quantizer::new(2.0);
        assert_eq!(q.exponent(), 0.5);
        assert_eq!(q.color(0.25), 127);
        assert_eq!(q.color(0.81), 229);
        // Negative values give NaN through pow and end up black.
        assert_eq!(q.color(-0.1), 0);
        assert_eq!(q.color(4.0), 255);
        // Alpha is left alone: 0.25 -> 63.75 -> 63.
        assert_eq!(q.alpha(0.25), 63);
        assert_eq!(q.rgba(&[0.25, 0.81, 1.0, 0.25]), [127, 229, 255, 63]);
    }

    #[test]
    fn zero_gamma_uses_far_away_exponent() {
        // setup.c: |G| <= EPSILON gives an exponent of FAR_AWAY.
        let q = Quantizer::new(0.0);
        assert_eq!(q.exponent(), FAR_AWAY);
        assert_eq!(q.color(0.999), 0);
        assert_eq!(q.color(1.0), 255);
    }

    #[test]
    fn format_g_matches_printf() {
        // Expected strings are what printf("%g") prints for these values.
        assert_eq!(format_g(1.0), "1");
        assert_eq!(format_g(2.2), "2.2");
        assert_eq!(format_g(1.0 / (1.0 / 2.2)), "2.2");
        assert_eq!(format_g(0.5), "0.5");
        assert_eq!(format_g(1.0 / 3.0), "0.333333");
        assert_eq!(format_g(123456.0), "123456");
        assert_eq!(format_g(1234567.0), "1.23457e+06");
        assert_eq!(format_g(999999.5), "1e+06");
        assert_eq!(format_g(0.0001), "0.0001");
        assert_eq!(format_g(0.00001), "1e-05");
        assert_eq!(format_g(1e-17), "1e-17");
        assert_eq!(format_g(-2.5), "-2.5");
        assert_eq!(format_g(0.0), "0");
    }
}
