//! The benchmark scenes, generated as rayshade text.
//!
//! Seven mirror Eric Haines' Standard Procedural Databases at their default
//! sizes (the same kinds of primitive, about the same counts, a flat list,
//! `sample 1 nojitter`, point lights, reflection where SPD has it); three
//! are plain flat lists of many primitives, to time the hierarchy build,
//! and one is a molecule as VMD writes it (see `molecule`). The
//! constructions are written from the descriptions of the databases, not
//! from their code, so the pictures differ in detail.

use std::f64::consts::{PI, TAU};

use rayshade::math::{Vec3, vec3};
use rayshade::random::Drand48;

use crate::molecule;
use crate::teapot;
use crate::writer::{RayWriter, Surf, View, frame, rotate};

/// A generated scene.
pub struct Generated {
    pub name: &'static str,
    pub text: String,
    /// Primitives written (what the parsed World should count).
    pub prims: usize,
    /// The picture's width and height.
    pub res: u32,
}

/// Scenes run only when asked for by name: the molecule's render at
/// rayshade's default sampling (VMD writes no `sample` line) would double
/// the time of a default run.
pub const OPT_IN: [&str; 1] = ["molecule200k"];

/// Scene names in the order of a run; a default run leaves out `OPT_IN`.
pub const NAMES: [&str; 11] = [
    "balls",
    "gears",
    "mount",
    "rings",
    "teapot",
    "tetra",
    "tree",
    "spheres10k",
    "tris100k",
    "terrain1m",
    "molecule200k",
];

/// The scenes rendered at `FLAT_RES`.
const FLAT: [&str; 3] = ["spheres10k", "tris100k", "terrain1m"];

/// Resolution of the SPD scenes (SPD's `screen 512 512`).
const SPD_RES: u32 = 512;
/// The flat lists are there for their build times: a smaller picture keeps
/// their render short.
const FLAT_RES: u32 = 256;

/// Generates scene `name`; `res` overrides its resolution.
pub fn generate(name: &str, res: Option<u32>) -> Option<Generated> {
    let spd = res.unwrap_or(SPD_RES);
    let flat = res.unwrap_or(FLAT_RES);
    let (name, (text, prims)) = match name {
        "balls" => ("balls", balls(spd, 4)),
        "gears" => ("gears", gears(spd, 4, 4, 36)),
        "mount" => ("mount", mount(spd, 6)),
        "rings" => ("rings", rings(spd, 7)),
        "teapot" => ("teapot", teapot::teapot(spd, 6)),
        "tetra" => ("tetra", tetra(spd, 5)),
        "tree" => ("tree", tree(spd, 12)),
        "spheres10k" => ("spheres10k", spheres(flat, 10_000)),
        "tris100k" => ("tris100k", torus_mesh(flat, 250, 200)),
        "terrain1m" => ("terrain1m", terrain(flat, 708, 707)),
        // VMD writes the window's size; the SPD size stands for it.
        "molecule200k" => ("molecule200k", molecule::text(200_000, spd)),
        _ => return None,
    };
    let res = if FLAT.contains(&name) { flat } else { spd };
    Some(Generated {
        name,
        text,
        prims,
        res,
    })
}

const Z_UP: Vec3 = vec3(0.0, 0.0, 1.0);

/// Sphereflake: a sphere with nine spheres of a third its radius on its
/// outer half (six around its equator, three above), recursively.
/// `depth` levels below the root give (9^(depth+1) - 1) / 8 spheres.
pub fn balls(res: u32, depth: u32) -> (String, usize) {
    let view = View {
        eye: vec3(2.1, 1.3, 1.7),
        look: Vec3::ZERO,
        up: Z_UP,
        fov: 45.0,
        res,
        lights: vec![
            vec3(4.0, 3.0, 2.0),
            vec3(1.0, -4.0, 4.0),
            vec3(-3.0, 1.0, 5.0),
        ],
    };
    let mut w = RayWriter::new("balls (sphereflake)", &view);
    w.surface("ground", &Surf::matte([0.8, 0.6, 0.264]));
    w.ground("ground", 12.0, -0.5);
    w.surface("ball", &Surf::shiny([0.5, 0.45, 0.35], 0.5, 3.0827, 0.5));
    flake(&mut w, Vec3::ZERO, 0.5, Z_UP, depth);
    w.finish()
}

fn flake(w: &mut RayWriter, c: Vec3, r: f64, axis: Vec3, depth: u32) {
    w.sphere("ball", r, c);
    if depth == 0 {
        return;
    }
    let (e1, e2) = frame(axis);
    let rc = r / 3.0;
    // (elevation above the equator, azimuth) of the nine children.
    let ring = (0..6).map(|k| (0.0, k as f64 * PI / 3.0));
    let top = (0..3).map(|k| (50f64.to_radians(), PI / 6.0 + k as f64 * TAU / 3.0));
    for (elev, az) in ring.chain(top) {
        let d = axis * elev.sin() + (e1 * az.cos() + e2 * az.sin()) * elev.cos();
        flake(w, c + d * (r + rc), rc, d, depth - 1);
    }
}

/// Fractal terrain by midpoint displacement on a (2^level + 1)^2 grid,
/// two flat triangles per cell, with four spheres (one of glass) above it.
pub fn mount(res: u32, level: u32) -> (String, usize) {
    let view = View {
        eye: vec3(-1.6, 1.6, 1.7),
        look: Vec3::ZERO,
        up: Z_UP,
        fov: 45.0,
        res,
        lights: vec![vec3(-100.0, -100.0, 100.0)],
    };
    let mut w = RayWriter::new("mount (fractal terrain)", &view);
    let n = 1usize << level;
    let h = midpoint_heights(n, 0.4, 0.47, 6);
    let at = |i: usize, j: usize| {
        let s = 2.0 / n as f64;
        vec3(-1.0 + i as f64 * s, -1.0 + j as f64 * s, h[j * (n + 1) + i])
    };
    w.surface(
        "glass",
        &Surf {
            diffuse: [0.1; 3],
            specular: Some(([0.4; 3], 101.148)),
            reflect: 0.1,
            transp: Some((0.9, 1.5)),
            ..Surf::default()
        },
    );
    w.surface("mirror", &Surf::shiny([0.2; 3], 0.6, 30.0, 0.6));
    // Each sphere floats just above the highest ground under it.
    let above = |x: f64, y: f64, r: f64| {
        let mut top = f64::NEG_INFINITY;
        for j in 0..=n {
            for i in 0..=n {
                let p = at(i, j);
                if (p.x - x).abs() <= r && (p.y - y).abs() <= r {
                    top = top.max(p.z);
                }
            }
        }
        vec3(x, y, top + r + 0.02)
    };
    w.sphere("glass", 0.3, above(0.3, -0.2, 0.3));
    for (x, y, r) in [(-0.6, -0.5, 0.15), (0.6, 0.5, 0.12), (-0.2, 0.6, 0.1)] {
        w.sphere("mirror", r, above(x, y, r));
    }
    w.surface("rock", &Surf::matte([0.5, 0.45, 0.35]));
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            w.triangle("rock", [a, b, c]);
            w.triangle("rock", [a, c, d]);
        }
    }
    w.finish()
}

/// Heights on an (n+1)^2 grid (n a power of two) by the diamond-square
/// method: each level adds uniform noise of `amp`, shrunk by `rough`.
pub fn midpoint_heights(n: usize, mut amp: f64, rough: f64, seed: u32) -> Vec<f64> {
    let side = n + 1;
    let mut h = vec![0.0; side * side];
    let mut rng = Drand48::new(seed);
    let mut noise = move |amp: f64| (2.0 * rng.next_f64() - 1.0) * amp;
    let mut step = n;
    while step > 1 {
        let half = step / 2;
        for y in (half..n).step_by(step) {
            for x in (half..n).step_by(step) {
                let corners = [
                    (x - half, y - half),
                    (x + half, y - half),
                    (x - half, y + half),
                    (x + half, y + half),
                ];
                let mean = corners.iter().map(|&(i, j)| h[j * side + i]).sum::<f64>() / 4.0;
                h[y * side + x] = mean + noise(amp);
            }
        }
        for y in (0..side).step_by(half) {
            let start = if (y / half).is_multiple_of(2) {
                half
            } else {
                0
            };
            for x in (start..side).step_by(step) {
                let mut sum = 0.0;
                let mut count = 0.0;
                for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (i, j) = (x as i64 + dx * half as i64, y as i64 + dy * half as i64);
                    if (0..side as i64).contains(&i) && (0..side as i64).contains(&j) {
                        sum += h[j as usize * side + i as usize];
                        count += 1.0;
                    }
                }
                h[y * side + x] = sum / count + noise(amp);
            }
        }
        amp *= rough;
        step = half;
    }
    h
}

/// Rings: a square pyramid of `layers` layers of rings, each ring thirty
/// spheres joined by thirty cylinders, in six colours.
pub fn rings(res: u32, layers: usize) -> (String, usize) {
    const PER_RING: usize = 30;
    const RADIUS: f64 = 0.5;
    const SPACING: f64 = 1.15;
    let height = layers as f64 * SPACING;
    let view = View {
        eye: vec3(-8.5, -12.5, 9.0),
        look: vec3(0.0, 0.0, 0.45 * height),
        up: Z_UP,
        fov: 45.0,
        res,
        lights: vec![
            vec3(-30.0, -40.0, 50.0),
            vec3(40.0, -20.0, 30.0),
            vec3(5.0, 40.0, 60.0),
        ],
    };
    let mut w = RayWriter::new("rings", &view);
    w.surface("floor", &Surf::matte([0.6, 0.6, 0.6]));
    w.ground("floor", 40.0, 0.0);
    let colours = [
        [0.5, 0.0, 0.0],
        [0.0, 0.5, 0.0],
        [0.0, 0.0, 0.5],
        [0.5, 0.5, 0.0],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    for (k, c) in colours.iter().enumerate() {
        w.surface(&format!("ring{k}"), &Surf::shiny(*c, 0.3, 3.0827, 0.2));
    }
    let axes = [vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0), Z_UP];
    let mut count = 0;
    for layer in 0..layers {
        let m = layers - layer;
        for j in 0..m {
            for i in 0..m {
                let off = (m - 1) as f64 / 2.0;
                let centre = vec3(
                    (i as f64 - off) * SPACING,
                    (j as f64 - off) * SPACING,
                    RADIUS + 0.05 + layer as f64 * SPACING,
                );
                let surf = format!("ring{}", count % colours.len());
                let (a, b) = frame(axes[(i + j + layer) % 3]);
                let pts: Vec<Vec3> = (0..PER_RING)
                    .map(|s| {
                        let t = TAU * s as f64 / PER_RING as f64;
                        centre + (a * t.cos() + b * t.sin()) * RADIUS
                    })
                    .collect();
                for s in 0..PER_RING {
                    w.sphere(&surf, 0.04, pts[s]);
                    w.cylinder(&surf, 0.025, pts[s], pts[(s + 1) % PER_RING]);
                }
                count += 1;
            }
        }
    }
    w.finish()
}

/// Sierpinski tetrahedron: `depth` halvings give 4^depth tetrahedra, each
/// written as four triangular polygons.
pub fn tetra(res: u32, depth: u32) -> (String, usize) {
    let view = View {
        eye: vec3(2.6, 1.4, 0.7),
        look: Vec3::ZERO,
        up: Z_UP,
        fov: 45.0,
        res,
        lights: vec![vec3(16.0, 2.0, 9.0)],
    };
    let mut w = RayWriter::new("tetra (fractal tetrahedron)", &view);
    w.surface("tetra", &Surf::matte([1.0, 0.2, 0.2]));
    let s = 1.0 / 3f64.sqrt();
    let v = [
        vec3(s, s, s),
        vec3(-s, -s, s),
        vec3(-s, s, -s),
        vec3(s, -s, -s),
    ];
    sierpinski(&mut w, v, depth);
    w.finish()
}

fn sierpinski(w: &mut RayWriter, v: [Vec3; 4], depth: u32) {
    if depth == 0 {
        for skip in 0..4 {
            let face: Vec<Vec3> = (0..4).filter(|&i| i != skip).map(|i| v[i]).collect();
            w.polygon("tetra", &face);
        }
        return;
    }
    for keep in 0..4 {
        let sub = v.map(|p| (p + v[keep]) * 0.5);
        sierpinski(w, sub, depth - 1);
    }
}

/// Gears: `layers` layers of `grid` x `grid` meshing gears of `teeth`
/// teeth. As in SPD, each face of a gear is one polygon of four vertices
/// per tooth (so the polygon test meets many-sided polygons) and each
/// side a quadrilateral; some gears are glass.
pub fn gears(res: u32, grid: usize, layers: usize, teeth: usize) -> (String, usize) {
    const R_ROOT: f64 = 0.85;
    const R_TIP: f64 = 1.0;
    const THICK: f64 = 0.3;
    const LAYER: f64 = 0.75;
    let pitch = R_ROOT + R_TIP + 0.02;
    let extent = grid as f64 * pitch;
    let height = layers as f64 * LAYER;
    let view = View {
        eye: vec3(-0.6 * extent, -extent, height + extent),
        look: vec3(0.0, 0.0, 0.35 * height),
        up: Z_UP,
        fov: 45.0,
        res,
        lights: vec![
            vec3(-20.0, -30.0, 40.0),
            vec3(30.0, -10.0, 25.0),
            vec3(-10.0, 25.0, 30.0),
        ],
    };
    let mut w = RayWriter::new("gears", &view);
    w.surface("floor", &Surf::matte([0.5, 0.5, 0.5]));
    w.ground("floor", 4.0 * extent, -0.2);
    let metals = [
        [0.6, 0.45, 0.2],
        [0.5, 0.5, 0.55],
        [0.6, 0.3, 0.2],
        [0.3, 0.5, 0.3],
    ];
    for (k, c) in metals.iter().enumerate() {
        w.surface(&format!("metal{k}"), &Surf::shiny(*c, 0.5, 20.0, 0.3));
    }
    w.surface(
        "glass",
        &Surf {
            diffuse: [0.05; 3],
            specular: Some(([0.6; 3], 50.0)),
            reflect: 0.1,
            transp: Some((0.8, 1.1)),
            ..Surf::default()
        },
    );
    let period = TAU / teeth as f64;
    let off = (grid - 1) as f64 / 2.0;
    let mut count = 0;
    for layer in 0..layers {
        for j in 0..grid {
            for i in 0..grid {
                let centre = vec3(
                    (i as f64 - off) * pitch,
                    (j as f64 - off) * pitch,
                    layer as f64 * LAYER,
                );
                // Neighbours alternate between a tooth and a gap facing
                // each other along both axes (teeth divisible by four).
                let phase = if (i + j + layer) % 2 == 0 {
                    -0.7 * period
                } else {
                    -0.2 * period
                };
                // About one gear in five is glass, as in SPD.
                let surf = if count % 5 == 2 {
                    "glass".to_string()
                } else {
                    format!("metal{}", (count + j + layer) % metals.len())
                };
                gear(&mut w, &surf, centre, teeth, [R_ROOT, R_TIP], THICK, phase);
                count += 1;
            }
        }
    }
    w.finish()
}

fn gear(
    w: &mut RayWriter,
    surf: &str,
    c: Vec3,
    teeth: usize,
    radii: [f64; 2],
    thick: f64,
    phase: f64,
) {
    let [root, tip] = radii;
    let period = TAU / teeth as f64;
    let at = |r: f64, a: f64| c + vec3(r * a.cos(), r * a.sin(), 0.0);
    // Per tooth: gap at the root, rising flank, tip, falling flank.
    let outline: Vec<Vec3> = (0..teeth)
        .flat_map(|t| {
            let a0 = phase + t as f64 * period;
            [(root, 0.0), (root, 0.4), (tip, 0.5), (tip, 0.9)].map(|(r, f)| at(r, a0 + f * period))
        })
        .collect();
    let up = vec3(0.0, 0.0, thick);
    let top: Vec<Vec3> = outline.iter().map(|&p| p + up).collect();
    w.polygon(surf, &top);
    let bottom: Vec<Vec3> = outline.iter().rev().copied().collect();
    w.polygon(surf, &bottom);
    for k in 0..outline.len() {
        let (p, q) = (outline[k], outline[(k + 1) % outline.len()]);
        w.polygon(surf, &[p, q, q + up, p + up]);
    }
}

/// Tree: a binary tree of `levels` levels of branches, each a cone with a
/// sphere at its tip, on a ground square; 2^levels - 1 of each.
pub fn tree(res: u32, levels: u32) -> (String, usize) {
    let view = View {
        eye: vec3(6.6, 1.2, 2.4),
        look: vec3(0.0, 0.0, 1.6),
        up: Z_UP,
        fov: 45.0,
        res,
        lights: vec![
            vec3(50.0, 25.0, 20.0),
            vec3(30.0, -30.0, 30.0),
            vec3(10.0, 30.0, 40.0),
            vec3(-5.0, 5.0, 50.0),
            vec3(-40.0, -30.0, 20.0),
            vec3(-30.0, 40.0, 10.0),
            vec3(-10.0, -60.0, 30.0),
        ],
    };
    let mut w = RayWriter::new("tree", &view);
    w.surface("grass", &Surf::matte([0.15, 0.45, 0.15]));
    w.ground("grass", 20.0, 0.0);
    w.surface("bark", &Surf::matte([0.55, 0.4, 0.2]));
    w.surface("leaf", &Surf::matte([0.3, 0.6, 0.15]));
    branch(&mut w, Vec3::ZERO, Z_UP, 1.0, 0.15, levels, 0.0, levels);
    w.finish()
}

#[allow(clippy::too_many_arguments)]
fn branch(
    w: &mut RayWriter,
    base: Vec3,
    dir: Vec3,
    len: f64,
    r: f64,
    level: u32,
    twist: f64,
    levels: u32,
) {
    let apex = base + dir * len;
    let r_tip = r * 0.67;
    let surf = if level + 4 > levels { "bark" } else { "leaf" };
    w.cone(surf, r, base, r_tip, apex);
    w.sphere(surf, r_tip, apex);
    if level <= 1 {
        return;
    }
    // Split in a plane turned a little more than a right angle at each
    // level, so the branches fill the space around the trunk.
    let (e1, e2) = frame(dir);
    let bend = e1 * twist.cos() + e2 * twist.sin();
    let next = twist + 100f64.to_radians();
    for angle in [32f64.to_radians(), -24f64.to_radians()] {
        let d = rotate(dir, bend, angle).normalized();
        branch(w, apex, d, len * 0.76, r_tip, level - 1, next, levels);
    }
}

/// `count` random spheres in a cube, a flat list.
pub fn spheres(res: u32, count: usize) -> (String, usize) {
    let view = View {
        eye: vec3(2.6, -3.4, 2.2),
        look: Vec3::ZERO,
        up: Z_UP,
        fov: 45.0,
        res,
        lights: vec![vec3(10.0, -10.0, 20.0), vec3(-15.0, -5.0, 10.0)],
    };
    let mut w = RayWriter::new("spheres10k (flat list of random spheres)", &view);
    let colours = [
        [0.8, 0.3, 0.2],
        [0.2, 0.6, 0.3],
        [0.2, 0.3, 0.8],
        [0.8, 0.7, 0.2],
    ];
    for (k, c) in colours.iter().enumerate() {
        w.surface(&format!("s{k}"), &Surf::shiny(*c, 0.4, 20.0, 0.0));
    }
    let mut rng = Drand48::new(10_000);
    for k in 0..count {
        let mut u = || 2.0 * rng.next_f64() - 1.0;
        let c = vec3(u(), u(), u());
        let r = 0.02 + 0.015 * (u() + 1.0);
        w.sphere(&format!("s{}", k % colours.len()), r, c);
    }
    w.finish()
}

/// A rippled torus tessellated into 2 * `around` * `tube` flat triangles,
/// a flat list.
pub fn torus_mesh(res: u32, around: usize, tube: usize) -> (String, usize) {
    let view = View {
        eye: vec3(0.0, -3.3, 2.2),
        look: Vec3::ZERO,
        up: Z_UP,
        fov: 45.0,
        res,
        lights: vec![vec3(10.0, -10.0, 20.0), vec3(-15.0, -5.0, 10.0)],
    };
    let mut w = RayWriter::new("tris100k (flat list of triangles)", &view);
    w.surface("mesh", &Surf::shiny([0.7, 0.5, 0.3], 0.5, 30.0, 0.0));
    let point = |i: usize, j: usize| {
        let u = TAU * (i % around) as f64 / around as f64;
        let v = TAU * (j % tube) as f64 / tube as f64;
        let r = 0.4 + 0.04 * (9.0 * u).sin() * (7.0 * v).sin();
        let ring = 1.0 + r * v.cos();
        vec3(ring * u.cos(), ring * u.sin(), r * v.sin())
    };
    for i in 0..around {
        for j in 0..tube {
            let (a, b, c, d) = (
                point(i, j),
                point(i + 1, j),
                point(i + 1, j + 1),
                point(i, j + 1),
            );
            w.triangle("mesh", [a, b, c]);
            w.triangle("mesh", [a, c, d]);
        }
    }
    w.finish()
}

/// A flat list of about a million triangles: a fractal terrain of
/// `nx` x `ny` cells, two triangles each, ten units across (small enough
/// cells would be dropped as degenerate, as rayshade drops them).
pub fn terrain(res: u32, nx: usize, ny: usize) -> (String, usize) {
    let mut w = RayWriter::new("terrain1m (flat list of triangles)", &terrain_view(res));
    terrain_into(&mut w, nx, ny);
    w.finish()
}

/// The view of `terrain`, lit by one light.
pub fn terrain_view(res: u32) -> View {
    View {
        eye: vec3(-16.0, 16.0, 17.0),
        look: Vec3::ZERO,
        up: Z_UP,
        fov: 45.0,
        res,
        lights: vec![vec3(-100.0, -100.0, 100.0)],
    }
}

/// Writes `terrain`'s surface and triangles to `w`.
pub fn terrain_into(w: &mut RayWriter, nx: usize, ny: usize) {
    w.surface("rock", &Surf::matte([0.5, 0.45, 0.35]));
    for_terrain_triangle(nx, ny, |t| w.triangle("rock", t));
}

/// Calls `each` with the triangles of `terrain`, in the order written: a
/// fractal terrain of `nx` x `ny` cells twenty units across, two triangles
/// a cell.
pub fn for_terrain_triangle(nx: usize, ny: usize, mut each: impl FnMut([Vec3; 3])) {
    let n = nx.max(ny).next_power_of_two();
    let h = midpoint_heights(n, 4.0, 0.5, 11);
    let s = 20.0 / nx.max(ny) as f64;
    let at = |i: usize, j: usize| {
        vec3(
            -10.0 + i as f64 * s,
            -10.0 + j as f64 * s,
            h[j * (n + 1) + i],
        )
    };
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            each([a, b, c]);
            each([a, c, d]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayshade::{LoadOptions, load_scene};

    /// Parses the text and checks it has the primitives the generator says
    /// it wrote, without warnings (a warning would mean a dropped,
    /// degenerate primitive).
    fn check_parses(g: &Generated) {
        let parsed = load_scene(g.name, &g.text, &LoadOptions::default())
            .unwrap_or_else(|d| panic!("{} does not parse: {d}", g.name));
        assert!(
            parsed.warnings.is_empty(),
            "{}: {:?}",
            g.name,
            parsed.warnings.first().map(|d| d.to_string())
        );
        assert_eq!(
            parsed.scene.world.prim_count(),
            g.prims as u64,
            "{}",
            g.name
        );
        assert_eq!(parsed.scene.settings.resolution, Some((64, 64)));
    }

    fn gen_small(name: &str) -> Generated {
        generate(name, Some(64)).expect("known scene")
    }

    // Expected counts are worked out from each construction by hand.

    #[test]
    fn balls_is_a_depth_four_sphereflake() {
        let g = gen_small("balls");
        // 1 + 9 + 81 + 729 + 6561 spheres, plus the ground.
        assert_eq!(g.prims, 7381 + 1);
        check_parses(&g);
    }

    #[test]
    fn gears_count() {
        let g = gen_small("gears");
        // 64 gears of two 144-sided faces and 144 sides, plus the floor.
        assert_eq!(g.prims, 64 * (2 + 4 * 36) + 1);
        check_parses(&g);
    }

    #[test]
    fn mount_count_and_heights() {
        let g = gen_small("mount");
        // 64 x 64 cells of two triangles, and four spheres.
        assert_eq!(g.prims, 2 * 64 * 64 + 4);
        check_parses(&g);
        // Corners stay at zero; every grid point gets a value.
        let h = midpoint_heights(4, 1.0, 0.5, 1);
        assert_eq!(h.len(), 25);
        assert_eq!((h[0], h[4], h[20], h[24]), (0.0, 0.0, 0.0, 0.0));
        assert!(h.iter().filter(|&&x| x != 0.0).count() >= 20);
    }

    #[test]
    fn rings_count() {
        let g = gen_small("rings");
        // 1 + 4 + ... + 49 = 140 rings of 30 spheres and 30 cylinders, and
        // the floor.
        assert_eq!(g.prims, 140 * 60 + 1);
        check_parses(&g);
    }

    #[test]
    fn tetra_count() {
        let g = gen_small("tetra");
        // 4^5 tetrahedra of four faces.
        assert_eq!(g.prims, 4096);
        check_parses(&g);
    }

    #[test]
    fn tree_count() {
        let g = gen_small("tree");
        // 2^12 - 1 branches of a cone and a sphere, and the ground.
        assert_eq!(g.prims, 2 * 4095 + 1);
        check_parses(&g);
    }

    #[test]
    fn flat_lists_count() {
        let s = gen_small("spheres10k");
        assert_eq!(s.prims, 10_000);
        check_parses(&s);
        let t = gen_small("tris100k");
        assert_eq!(t.prims, 100_000);
        check_parses(&t);
    }

    #[test]
    fn terrain_has_a_million_triangles_none_degenerate() {
        let (text, prims) = terrain(64, 708, 707);
        assert_eq!(prims, 708 * 707 * 2);
        assert!(prims >= 1_000_000);
        check_parses(&Generated {
            name: "terrain1m",
            text,
            prims,
            res: 64,
        });
    }

    #[test]
    fn molecule_has_four_objects_an_atom() {
        let g = gen_small("molecule200k");
        assert_eq!(g.prims, 800_000);
        check_parses(&g);
    }

    #[test]
    fn default_resolutions_and_unknown_names() {
        let g = generate("tetra", None).expect("known");
        assert!(g.text.contains("screen 512 512\nsample 1 nojitter\n"));
        let g = generate("spheres10k", None).expect("known");
        assert!(g.text.contains("screen 256 256\n"));
        assert_eq!(g.res, 256);
        let g = generate("molecule200k", None).expect("known");
        assert!(g.text.contains("screen 512 512\n"));
        assert_eq!(g.res, 512);
        assert!(generate("nonesuch", None).is_none());
        for n in NAMES {
            assert!(generate(n, Some(8)).is_some(), "{n}");
        }
    }
}
