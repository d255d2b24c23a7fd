//! 3.0's superquadric, which 4.0 dropped: `|x/a|^p + |y/b|^p + |z/c|^p = 1`
//! about its centre, with half-sizes a, b, c and power p.
//!
//! Power 2 is an ellipsoid, which 4.0 has exactly (a scaled sphere). Other
//! powers become a mesh of Phong triangles whose vertices lie on the
//! surface and whose normals are the surface's.

use super::numbers::lit;
use super::parser::{Num, Vec3};

/// Rings from pole to pole, and segments around, of the mesh.
const RINGS: usize = 24;
const SEGMENTS: usize = 48;

pub enum Superq {
    /// The 4.0 text of an exact ellipsoid.
    Ellipsoid(String),
    /// The 4.0 text of a list of triangles, and how many.
    Mesh(String, usize),
    /// Names among the numbers: nothing to compute with.
    Unknown,
}

/// `sign(w) |w|^e`.
fn signed_pow(w: f64, e: f64) -> f64 {
    w.signum() * w.abs().powf(e)
}

pub fn convert(surf: &str, center: &Vec3, size: &Vec3, power: &Num) -> Superq {
    let get = |v: &Vec3| -> Option<[f64; 3]> { Some([v[0].value?, v[1].value?, v[2].value?]) };
    let (Some(c), Some(h), Some(p)) = (get(center), get(size), power.value) else {
        return Superq::Unknown;
    };
    if p == 2.0 {
        return Superq::Ellipsoid(format!(
            "sphere {surf} 1 0 0 0 scale {} {} {} translate {} {} {}",
            lit(h[0]),
            lit(h[1]),
            lit(h[2]),
            lit(c[0]),
            lit(c[1]),
            lit(c[2])
        ));
    }
    let e = 2.0 / p;
    let point = |ring: usize, seg: usize| -> ([f64; 3], [f64; 3]) {
        let v = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * ring as f64 / RINGS as f64;
        let u = 2.0 * std::f64::consts::PI * seg as f64 / SEGMENTS as f64;
        let (cv, sv) = (v.cos(), v.sin());
        let (cu, su) = (u.cos(), u.sin());
        let q = [
            signed_pow(cv, e) * signed_pow(cu, e),
            signed_pow(cv, e) * signed_pow(su, e),
            signed_pow(sv, e),
        ];
        // The gradient of |x|^p + |y|^p + |z|^p, scaled back to the box.
        let n = [0, 1, 2].map(|i| signed_pow(q[i], p - 1.0) / h[i]);
        ([0, 1, 2].map(|i| c[i] + h[i] * q[i]), n)
    };
    let vertex = |(pt, n): ([f64; 3], [f64; 3])| {
        format!(
            "{} {} {}  {} {} {}",
            lit(pt[0]),
            lit(pt[1]),
            lit(pt[2]),
            lit(n[0]),
            lit(n[1]),
            lit(n[2])
        )
    };
    let mut out = String::from("list");
    let mut count = 0;
    for ring in 0..RINGS {
        for seg in 0..SEGMENTS {
            let a = point(ring, seg);
            let b = point(ring, seg + 1);
            let c2 = point(ring + 1, seg + 1);
            let d = point(ring + 1, seg);
            // The rings at the poles shrink to a point: one triangle each.
            if ring > 0 {
                out += &format!(
                    " triangle {surf} {} {} {}",
                    vertex(a),
                    vertex(b),
                    vertex(c2)
                );
                count += 1;
            }
            if ring + 1 < RINGS {
                out += &format!(
                    " triangle {surf} {} {} {}",
                    vertex(a),
                    vertex(c2),
                    vertex(d)
                );
                count += 1;
            }
        }
    }
    out += " end";
    Superq::Mesh(out, count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convert::rs3::lexer::Pos;

    fn n(v: f64) -> Num {
        Num {
            value: Some(v),
            text: lit(v),
            pos: Pos::default(),
        }
    }

    #[test]
    fn power_two_is_an_exact_ellipsoid() {
        let Superq::Ellipsoid(t) =
            convert("s", &[n(1.), n(2.), n(3.)], &[n(1.), n(0.5), n(2.)], &n(2.))
        else {
            panic!()
        };
        assert_eq!(t, "sphere s 1 0 0 0 scale 1 0.5 2 translate 1 2 3");
    }

    #[test]
    fn other_powers_are_meshes_on_the_surface() {
        let Superq::Mesh(t, count) =
            convert("s", &[n(0.), n(0.), n(0.)], &[n(1.), n(2.), n(3.)], &n(4.))
        else {
            panic!()
        };
        assert_eq!(count, 2 * SEGMENTS * (RINGS - 1));
        assert_eq!(t.matches("triangle").count(), count);
        // Each vertex satisfies the superquadric's equation.
        let words: Vec<&str> = t.split_whitespace().collect();
        let first = words.iter().position(|w| *w == "triangle").unwrap();
        let x: Vec<f64> = words[first + 2..first + 5]
            .iter()
            .map(|w| w.parse().unwrap())
            .collect();
        let f = (x[0] / 1.).abs().powi(4) + (x[1] / 2.).abs().powi(4) + (x[2] / 3.).abs().powi(4);
        assert!((f - 1.0).abs() < 1e-9, "{f}");
    }
}
