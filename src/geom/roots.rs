//! Real roots of quadratic, cubic and quartic polynomials, by the closed-form
//! method of Schwarze's Graphics Gems solver, which rayshade uses for tori
//! and blobs. Same steps and same zero tolerance, so the roots (and the
//! roots that are missed near multiple roots) match rayshade's.
//!
//! Coefficients run from the constant term up: `c[0] + c[1] x + ... = 0`.
//! Each solver writes its roots to the front of `s` (unsorted) and returns
//! how many there are.

use std::f64::consts::PI;

/// Values this close to zero count as zero (discriminants, constant terms).
const EQN_EPS: f64 = 1e-9;

#[inline]
fn is_zero(x: f64) -> bool {
    x > -EQN_EPS && x < EQN_EPS
}

/// Cube root as GNU libm computes it (a degree-6 polynomial guess on the
/// mantissa, one Halley step, the exponent split by three). Rayshade's
/// reference images come from a Linux build calling that `cbrt`; Rust's own
/// `f64::cbrt` rounds differently in about half the cases, which would move
/// torus and blob roots in the last bits. (The constants are GNU libm's,
/// digits as published.)
#[allow(clippy::excessive_precision)]
fn cbrt(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x + x;
    }
    // |x| = xm * 2^xe with xm in [0.5, 1)
    let (mut a, mut bias) = (x.abs(), 0);
    if a < f64::MIN_POSITIVE {
        a *= 2f64.powi(54);
        bias = -54;
    }
    let bits = a.to_bits();
    let xe = ((bits >> 52) & 0x7ff) as i32 - 1022 + bias;
    let xm = f64::from_bits((bits & !(0x7ff << 52)) | (1022 << 52));

    const CBRT2: f64 = 1.2599210498948731648;
    const SQR_CBRT2: f64 = 1.5874010519681994748;
    const FACTOR: [f64; 5] = [1.0 / SQR_CBRT2, 1.0 / CBRT2, 1.0, CBRT2, SQR_CBRT2];
    let u = 0.354895765043919860
        + ((1.50819193781584896
            + ((-2.11499494167371287
                + ((2.44693122563534430
                    + ((-1.83469277483613086
                        + (0.784932344976639262 - 0.145263899385486377 * xm) * xm)
                        * xm))
                    * xm))
                * xm))
            * xm);
    let t2 = u * u * u;
    let ym = u * (t2 + 2.0 * xm) / (2.0 * t2 + xm) * FACTOR[(2 + xe % 3) as usize];
    // 2^(xe/3) is a normal number for every finite x, so this is exact.
    let scale = f64::from_bits(((xe / 3 + 1023) as u64) << 52);
    (if x > 0.0 { ym } else { -ym }) * scale
}

/// `c[0] + c[1] x + c[2] x^2 = 0`; `s` must hold 2 values.
pub fn solve_quadric(c: &[f64; 3], s: &mut [f64]) -> usize {
    // x^2 + 2p x + q = 0
    let p = c[1] / (2.0 * c[2]);
    let q = c[0] / c[2];
    let d = p * p - q;
    if is_zero(d) {
        s[0] = -p;
        1
    } else if d > 0.0 {
        let sd = d.sqrt();
        s[0] = sd - p;
        s[1] = -sd - p;
        2
    } else {
        0
    }
}

/// `c[0] + ... + c[3] x^3 = 0`; `s` must hold 3 values.
pub fn solve_cubic(c: &[f64; 4], s: &mut [f64]) -> usize {
    // x^3 + A x^2 + B x + C = 0
    let a = c[2] / c[3];
    let b = c[1] / c[3];
    let cc = c[0] / c[3];
    // x = y - A/3 removes the square term: y^3 + 3p y + 2q = 0.
    let sq_a = a * a;
    let p = 1.0 / 3.0 * (-1.0 / 3.0 * sq_a + b);
    let q = 1.0 / 2.0 * (2.0 / 27.0 * a * sq_a - 1.0 / 3.0 * a * b + cc);
    // Cardano
    let cb_p = p * p * p;
    let d = q * q + cb_p;
    let num = if is_zero(d) {
        if is_zero(q) {
            s[0] = 0.0;
            1
        } else {
            let u = cbrt(-q);
            s[0] = 2.0 * u;
            s[1] = -u;
            2
        }
    } else if d < 0.0 {
        // Three real roots, by the trigonometric form.
        let phi = 1.0 / 3.0 * (-q / (-cb_p).sqrt()).acos();
        let t = 2.0 * (-p).sqrt();
        s[0] = t * phi.cos();
        s[1] = -t * (phi + PI / 3.0).cos();
        s[2] = -t * (phi - PI / 3.0).cos();
        3
    } else {
        let sd = d.sqrt();
        let u = cbrt(sd - q);
        let v = -cbrt(sd + q);
        s[0] = u + v;
        1
    };
    let sub = 1.0 / 3.0 * a;
    for r in &mut s[..num] {
        *r -= sub;
    }
    num
}

/// `c[0] + ... + c[4] x^4 = 0`.
pub fn solve_quartic(c: &[f64; 5], s: &mut [f64; 4]) -> usize {
    // x^4 + A x^3 + B x^2 + C x + D = 0
    let a = c[3] / c[4];
    let b = c[2] / c[4];
    let cc = c[1] / c[4];
    let d = c[0] / c[4];
    // x = y - A/4 removes the cube term: y^4 + p y^2 + q y + r = 0.
    let sq_a = a * a;
    let p = -3.0 / 8.0 * sq_a + b;
    let q = 1.0 / 8.0 * sq_a * a - 1.0 / 2.0 * a * b + cc;
    let r = -3.0 / 256.0 * sq_a * sq_a + 1.0 / 16.0 * sq_a * b - 1.0 / 4.0 * a * cc + d;
    let num;
    if is_zero(r) {
        // y (y^3 + p y + q) = 0
        let n = solve_cubic(&[q, p, 0.0, 1.0], &mut s[..]);
        s[n] = 0.0;
        num = n + 1;
    } else {
        // One real root of the resolvent cubic splits the quartic into two
        // quadratics.
        solve_cubic(
            &[
                1.0 / 2.0 * r * p - 1.0 / 8.0 * q * q,
                -r,
                -1.0 / 2.0 * p,
                1.0,
            ],
            &mut s[..],
        );
        let z = s[0];
        let mut u = z * z - r;
        let mut v = 2.0 * z - p;
        if is_zero(u) {
            u = 0.0;
        } else if u > 0.0 {
            u = u.sqrt();
        } else {
            return 0;
        }
        if is_zero(v) {
            v = 0.0;
        } else if v > 0.0 {
            v = v.sqrt();
        } else {
            return 0;
        }
        let n1 = solve_quadric(&[z - u, if q < 0.0 { -v } else { v }, 1.0], &mut s[..]);
        let n2 = solve_quadric(&[z + u, if q < 0.0 { v } else { -v }, 1.0], &mut s[n1..]);
        num = n1 + n2;
    }
    let sub = 1.0 / 4.0 * a;
    for x in &mut s[..num] {
        *x -= sub;
    }
    num
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(s: &[f64]) -> Vec<f64> {
        let mut v = s.to_vec();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v
    }

    fn assert_roots(got: &[f64], want: &[f64]) {
        let g = sorted(got);
        assert_eq!(g.len(), want.len(), "{g:?} vs {want:?}");
        for (a, b) in g.iter().zip(want) {
            assert!((a - b).abs() < 1e-9, "{g:?} vs {want:?}");
        }
    }

    #[test]
    fn gnu_style_cube_root() {
        // Expected bits are what glibc 2.36's cbrt returns (checked against
        // it on 200000 arguments): not always the correctly rounded root.
        assert_eq!(cbrt(8.0), 2.0);
        assert_eq!(cbrt(-27.0).to_bits(), 0xc008000000000001);
        assert_eq!(cbrt(2.0).to_bits(), 0x3ff428a2f98d728c);
        // Subnormal input 2^-1050 (bits 1 << 24): just under 2^-350.
        assert_eq!(cbrt(f64::from_bits(1 << 24)).to_bits(), 0x2a0fffffffffffff);
        assert_eq!(cbrt(0.0), 0.0);
        assert!(cbrt(f64::NAN).is_nan());
    }

    #[test]
    fn quadratic() {
        let mut s = [0.0; 2];
        // (x-1)(x-3) = x^2 - 4x + 3
        let n = solve_quadric(&[3.0, -4.0, 1.0], &mut s);
        assert_roots(&s[..n], &[1.0, 3.0]);
        // (x-2)^2: a double root is reported once.
        let n = solve_quadric(&[4.0, -4.0, 1.0], &mut s);
        assert_roots(&s[..n], &[2.0]);
        assert_eq!(solve_quadric(&[1.0, 0.0, 1.0], &mut s), 0);
    }

    #[test]
    fn cubic() {
        let mut s = [0.0; 3];
        // (x-1)(x-2)(x-3) = x^3 - 6x^2 + 11x - 6: three real roots.
        let n = solve_cubic(&[-6.0, 11.0, -6.0, 1.0], &mut s);
        assert_roots(&s[..n], &[1.0, 2.0, 3.0]);
        // x^3 - 8: one real root.
        let n = solve_cubic(&[-8.0, 0.0, 0.0, 1.0], &mut s);
        assert_roots(&s[..n], &[2.0]);
        // (x-1)^2 (x+2) = x^3 - 3x + 2: single and double root.
        let n = solve_cubic(&[2.0, -3.0, 0.0, 1.0], &mut s);
        assert_roots(&s[..n], &[-2.0, 1.0]);
        // (x-1)^3: triple root.
        let n = solve_cubic(&[-1.0, 3.0, -3.0, 1.0], &mut s);
        assert_roots(&s[..n], &[1.0]);
    }

    #[test]
    fn quartic() {
        let mut s = [0.0; 4];
        // (x-1)(x-2)(x-3)(x-4) = x^4 - 10x^3 + 35x^2 - 50x + 24
        let n = solve_quartic(&[24.0, -50.0, 35.0, -10.0, 1.0], &mut s);
        assert_roots(&s[..n], &[1.0, 2.0, 3.0, 4.0]);
        // (x^2+1)(x^2+4): no real roots.
        assert_eq!(solve_quartic(&[4.0, 0.0, 5.0, 0.0, 1.0], &mut s), 0);
        // x (x-1)(x+1)(x-2) = x^4 - 2x^3 - x^2 + 2x: r == 0 branch.
        let n = solve_quartic(&[0.0, 2.0, -1.0, -2.0, 1.0], &mut s);
        assert_roots(&s[..n], &[-1.0, 0.0, 1.0, 2.0]);
        // Leading coefficient other than one: 2 (x^2 - 1)(x^2 - 9).
        let n = solve_quartic(&[18.0, 0.0, -20.0, 0.0, 2.0], &mut s);
        assert_roots(&s[..n], &[-3.0, -1.0, 1.0, 3.0]);
    }
}
