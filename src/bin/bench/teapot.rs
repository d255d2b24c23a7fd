//! A teapot-like pot made of bicubic Bezier patches, tessellated into Phong
//! triangles, on a checkered floor (the SPD "teapot" database, with a pot
//! of our own design instead of the Utah teapot's data).
//!
//! The body and lid are surfaces of revolution: each cubic profile segment
//! times a cubic quarter circle is an exact tensor-product patch. The
//! handle and spout are tubes swept along cubic spines, the cross-section
//! circles' control points offset from the spine's control points.

use std::f64::consts::FRAC_PI_2;

use rayshade::math::{Vec3, vec3};

use crate::writer::{RayWriter, Surf, View, twice_area};

/// Control points [along u][along v].
type Patch = [[Vec3; 4]; 4];

/// Distance of the inner control points of a cubic quarter circle.
const KAPPA: f64 = 0.552_284_749_830_793_4;

/// Cubic Bernstein basis and its derivative at t.
fn bernstein(t: f64) -> ([f64; 4], [f64; 4]) {
    let s = 1.0 - t;
    (
        [s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t],
        [
            -3.0 * s * s,
            3.0 * s * s - 6.0 * t * s,
            6.0 * t * s - 3.0 * t * t,
            3.0 * t * t,
        ],
    )
}

/// Point and partial derivatives of the patch at (u, v).
fn eval(p: &Patch, u: f64, v: f64) -> (Vec3, Vec3, Vec3) {
    let (bu, du) = bernstein(u);
    let (bv, dv) = bernstein(v);
    let (mut pt, mut pu, mut pv) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
    for i in 0..4 {
        for j in 0..4 {
            pt += p[i][j] * (bu[i] * bv[j]);
            pu += p[i][j] * (du[i] * bv[j]);
            pv += p[i][j] * (bu[i] * dv[j]);
        }
    }
    (pt, pu, pv)
}

/// Unit normal at (u, v). Where the patch collapses to a point (the axis of
/// a surface of revolution) the derivative cross product vanishes; the
/// normal just inside the patch is used there.
fn normal(p: &Patch, u: f64, v: f64) -> Vec3 {
    let (_, pu, pv) = eval(p, u, v);
    let n = pv.cross(pu);
    if n.length() > 1e-9 {
        return n.normalized();
    }
    let nudge = |t: f64| if t < 0.5 { t + 1e-4 } else { t - 1e-4 };
    let (_, pu, pv) = eval(p, nudge(u), nudge(v));
    pv.cross(pu).normalized()
}

/// The four control points of a cubic arc of the unit circle from angle a
/// to a + pi/2, as (cos, sin) pairs.
fn quarter_circle(a: f64) -> [(f64, f64); 4] {
    let b = a + FRAC_PI_2;
    let (sa, ca) = a.sin_cos();
    let (sb, cb) = b.sin_cos();
    [
        (ca, sa),
        (ca - KAPPA * sa, sa + KAPPA * ca),
        (cb + KAPPA * sb, sb - KAPPA * cb),
        (cb, sb),
    ]
}

/// Four patches revolving the profile segment (radius, height) about z.
fn revolve(profile: [(f64, f64); 4]) -> Vec<Patch> {
    (0..4)
        .map(|q| {
            let circle = quarter_circle(q as f64 * FRAC_PI_2);
            let mut p = [[Vec3::ZERO; 4]; 4];
            for (i, &(r, z)) in profile.iter().enumerate() {
                for (j, &(c, s)) in circle.iter().enumerate() {
                    p[i][j] = vec3(r * c, r * s, z);
                }
            }
            p
        })
        .collect()
}

/// Four patches of a tube of radii `radii` around the cubic spine `spine`
/// (in the plane y = 0).
fn tube(spine: [Vec3; 4], radii: [f64; 4]) -> Vec<Patch> {
    let side = vec3(0.0, 1.0, 0.0);
    let tangent = |i: usize| spine[(i + 1).min(3)] - spine[i.saturating_sub(1)];
    (0..4)
        .map(|q| {
            let circle = quarter_circle(q as f64 * FRAC_PI_2);
            let mut p = [[Vec3::ZERO; 4]; 4];
            for i in 0..4 {
                let out = side.cross(tangent(i)).normalized();
                for (j, &(c, s)) in circle.iter().enumerate() {
                    p[i][j] = spine[i] + (out * c + side * s) * radii[i];
                }
            }
            p
        })
        .collect()
}

/// All patches of the pot: body and lid, handle, spout.
pub fn patches() -> Vec<Patch> {
    let profile = [
        [(0.0, 0.0), (0.8, 0.0), (1.2, 0.0), (1.3, 0.05)],
        [(1.3, 0.05), (1.7, 0.3), (1.75, 0.9), (1.6, 1.4)],
        [(1.6, 1.4), (1.45, 1.85), (1.2, 2.1), (1.0, 2.2)],
        [(1.0, 2.2), (0.9, 2.45), (0.3, 2.5), (0.15, 2.6)],
        [(0.15, 2.6), (0.35, 2.75), (0.25, 2.95), (0.0, 3.0)],
    ];
    let mut all: Vec<Patch> = profile.into_iter().flat_map(revolve).collect();
    let p = |x: f64, z: f64| vec3(x, 0.0, z);
    all.extend(tube(
        [p(-1.5, 2.0), p(-2.0, 2.1), p(-2.5, 2.0), p(-2.5, 1.6)],
        [0.12; 4],
    ));
    all.extend(tube(
        [p(-2.5, 1.6), p(-2.5, 1.1), p(-2.1, 0.8), p(-1.65, 0.7)],
        [0.12; 4],
    ));
    all.extend(tube(
        [p(1.55, 0.7), p(2.2, 0.8), p(2.3, 1.5), p(2.5, 2.0)],
        [0.35, 0.3, 0.22, 0.17],
    ));
    all.extend(tube(
        [p(2.5, 2.0), p(2.6, 2.25), p(2.7, 2.4), p(2.95, 2.45)],
        [0.17, 0.15, 0.13, 0.14],
    ));
    all
}

/// Writes a patch as 2 n^2 Phong triangles, less the degenerate ones where
/// it collapses to a point. Each triangle is wound to face the way its
/// vertex normals do.
fn tessellate(w: &mut RayWriter, surf: &str, p: &Patch, n: usize) {
    let step = 1.0 / n as f64;
    let grid: Vec<Vec<(Vec3, Vec3)>> = (0..=n)
        .map(|i| {
            (0..=n)
                .map(|j| {
                    let (u, v) = (i as f64 * step, j as f64 * step);
                    (eval(p, u, v).0, normal(p, u, v))
                })
                .collect()
        })
        .collect();
    for i in 0..n {
        for j in 0..n {
            let (a, b, c, d) = (
                grid[i][j],
                grid[i + 1][j],
                grid[i + 1][j + 1],
                grid[i][j + 1],
            );
            for mut t in [[a, b, c], [a, c, d]] {
                let pts = t.map(|x| x.0);
                if twice_area(pts) < 1e-12 {
                    continue;
                }
                let geometric = (pts[1] - pts[0]).cross(pts[2] - pts[0]);
                if geometric.dot(t[0].1 + t[1].1 + t[2].1) < 0.0 {
                    t.swap(1, 2);
                }
                w.phong(surf, t.map(|x| x.0), t.map(|x| x.1));
            }
        }
    }
}

/// The scene: the pot tessellated `n` x `n` per patch on a 6 x 6 checkered
/// floor of square polygons.
pub fn teapot(res: u32, n: usize) -> (String, usize) {
    let view = View {
        eye: vec3(6.2, 8.6, 6.4),
        look: vec3(0.2, 0.0, 1.1),
        up: vec3(0.0, 0.0, 1.0),
        fov: 45.0,
        res,
        lights: vec![vec3(11.3, 5.1, 8.8), vec3(-3.1, 9.8, 12.1)],
    };
    let mut w = RayWriter::new("teapot (Bezier patches)", &view);
    w.surface("check0", &Surf::shiny([0.5; 3], 0.5, 4.81884, 0.5));
    w.surface("check1", &Surf::shiny([0.25; 3], 0.5, 4.81884, 0.5));
    const SQUARES: usize = 6;
    const HALF: f64 = 4.5;
    let size = 2.0 * HALF / SQUARES as f64;
    for j in 0..SQUARES {
        for i in 0..SQUARES {
            let (x, y, z) = (-HALF + i as f64 * size, -HALF + j as f64 * size, -0.01);
            let corners = [
                vec3(x, y, z),
                vec3(x + size, y, z),
                vec3(x + size, y + size, z),
                vec3(x, y + size, z),
            ];
            w.polygon(&format!("check{}", (i + j) % 2), &corners);
        }
    }
    w.surface(
        "pot",
        &Surf::shiny([0.75, 0.375, 0.075], 0.25, 3.0827, 0.25),
    );
    for p in patches() {
        tessellate(&mut w, "pot", &p, n);
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn revolved_patch_lies_on_the_circle_at_its_corners() {
        let ps = revolve([(1.0, 0.0), (1.0, 1.0), (1.0, 2.0), (1.0, 3.0)]);
        assert_eq!(ps.len(), 4);
        // A cylinder of radius 1: corners exactly on it, the middle of an
        // arc within the cubic approximation's 0.03% of it.
        let (mid, _, _) = eval(&ps[0], 0.5, 0.5);
        let r = (mid.x * mid.x + mid.y * mid.y).sqrt();
        assert!((r - 1.0).abs() < 3e-4, "r = {r}");
        assert!((mid.z - 1.5).abs() < 1e-12);
        // Outward normal on the cylinder's side.
        let n = normal(&ps[0], 0.5, 0.0);
        assert!((n - vec3(1.0, 0.0, 0.0)).length() < 1e-9, "{n:?}");
    }

    #[test]
    fn pole_normal_points_along_the_axis() {
        // The bottom disc collapses to the origin at u = 0.
        let ps = revolve([(0.0, 0.0), (0.3, 0.0), (0.6, 0.0), (1.0, 0.0)]);
        let n = normal(&ps[1], 0.0, 0.3);
        assert!((n - vec3(0.0, 0.0, -1.0)).length() < 1e-6, "{n:?}");
    }

    #[test]
    fn triangle_count() {
        let (text, prims) = teapot(64, 6);
        // 36 patches of 72 triangles; the 8 patches touching the axis (the
        // bottom and the knob) lose one triangle per column there; and 36
        // floor squares.
        assert_eq!(patches().len(), 36);
        assert_eq!(prims, 36 * 72 - 8 * 6 + 36);
        let parsed = rayshade::load_scene("teapot", &text, &rayshade::LoadOptions::default())
            .expect("parses");
        assert!(parsed.warnings.is_empty());
        assert_eq!(parsed.scene.world.prim_count(), prims as u64);
    }
}
