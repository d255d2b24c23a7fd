//! Height field: a square grid of altitudes over the unit square, read from
//! a binary file (little-endian int32 `size`, then `size * size` float32
//! altitudes, row by row from y = 0; value `i` is at x = (i % size)/(size-1),
//! y = (i / size)/(size-1)). Altitudes <= -1000 are holes: triangles
//! touching them do not exist.
//!
//! Each grid cell is split into two triangles along the diagonal from
//! (x+1, y) to (x, y+1). Rays walk the cells with a 2D DDA over a pyramid
//! of coarser grids (16x16 cells of one level per cell of the next) whose
//! cells hold the altitude range below them, as in rayshade.
//!
//! Rayshade stores the triangle it hit in the object and a small cache of
//! triangles. Both are gone: triangles are rebuilt on the fly from the grid
//! (the same arithmetic, so the same values), and `normal` finds the hit
//! triangle again from the hit point, which must be `ray.at(t)` of the
//! primitive-space ray, as rayshade's shading computes it.

use super::util::{bounds_intersect, enter_by_normal, equal, out_of_bounds};
use super::{BuildError, Normal, Prim, Syntax, UvInfo};
use crate::math::{Bounds, EPSILON, Ray, Vec2, Vec3, vec3};
use crate::model::syntax::Param;
use std::io::Read;
use std::path::Path;
use std::sync::Arc;

/// Altitudes at or below this are holes.
const HF_UNSET: f32 = -1000.0;
/// Cells of one level per cell of the next coarser level.
const BEST_SIZE: i32 = 16;
/// Largest grid accepted: 8192^2 altitudes are 256 MiB, plus twice that for
/// the bounding pyramid; anything larger is taken for a corrupt header.
const MAX_SIZE: i64 = 8192;
/// Rayshade's FAR_AWAY, used as its "no hit" marker inside cell tests.
const NO_HIT: f64 = 1.0e14;

/// Which half of a cell (rayshade's TRI1 / TRI2).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Half {
    /// (x, y), (x+1, y), (x, y+1)
    Lower,
    /// (x+1, y), (x+1, y+1), (x, y+1)
    Upper,
}

struct HfTri {
    v1: Vec3,
    v2: Vec3,
    norm: Vec3,
    d: f64,
    half: Half,
}

/// One level of the bounding pyramid. Rayshade keeps these in single
/// precision; so do we, since the values are compared against the ray.
#[derive(Debug)]
struct Level {
    size: i32,
    spacing: f32,
    max: Vec<f32>,
    min: Vec<f32>,
}

#[derive(Debug)]
struct Grid {
    size: i32,
    /// Row-major, `data[y * size + x]`; holes stored as exactly -1000.
    data: Vec<f32>,
    minz: f32,
    maxz: f32,
    levels: Vec<Level>,
}

#[derive(Clone, Debug)]
pub struct HeightField {
    grid: Arc<Grid>,
    bounds: Bounds,
}

/// State of the DDA walk on one level (rayshade's `Trav2D`).
#[derive(Clone, Copy)]
struct Trav {
    step_x: i32,
    step_y: i32,
    t_dx: f64,
    t_dy: f64,
    minz: f32,
    maxz: f32,
    out_x: i32,
    out_y: i32,
    cp: Vec3,
    p_dx: Vec3,
    p_dy: Vec3,
}

impl PartialEq for HeightField {
    fn eq(&self, o: &HeightField) -> bool {
        Arc::ptr_eq(&self.grid, &o.grid)
    }
}

/// `heightfield [SURFACE] FILE`. The file is read now (relative names
/// resolve against the current directory, as rayshade's `fopen` does).
pub const SYNTAX: Syntax = Syntax {
    keyword: "heightfield",
    params: &[Param::File("the height field file")],
    build: |a, _| HeightField::from_file(Path::new(&a.file())).map(Prim::HeightField),
    from_numbers: None,
};

impl HeightField {
    /// Reads a height field file. Any problem is `BuildError::Fatal` naming
    /// the file (rayshade aborts too).
    pub fn from_file(path: &Path) -> Result<HeightField, BuildError> {
        let name = path.display();
        let fatal =
            |what: String| BuildError::Fatal(format!("height field file \"{name}\": {what}"));
        let mut f = std::fs::File::open(path).map_err(|e| fatal(format!("cannot open: {e}")))?;
        let len = f
            .metadata()
            .map_err(|e| fatal(format!("cannot read: {e}")))?
            .len();
        let mut head = [0u8; 4];
        f.read_exact(&mut head)
            .map_err(|_| fatal("cannot read height field size".into()))?;
        let size = i32::from_le_bytes(head) as i64;
        if size < 2 {
            return Err(fatal(format!("invalid size {size} (need at least 2)")));
        }
        if size > MAX_SIZE {
            return Err(fatal(format!(
                "size {size} is too large (limit {MAX_SIZE})"
            )));
        }
        let want = (size * size * 4) as u64;
        if len < 4 + want {
            return Err(fatal(format!(
                "not enough height field data: {} bytes for a {size}x{size} grid, need {want}",
                len.saturating_sub(4)
            )));
        }
        let mut bytes = vec![0u8; want as usize];
        f.read_exact(&mut bytes)
            .map_err(|e| fatal(format!("not enough height field data: {e}")))?;
        let data: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(fatal(format!(
                "altitude {} (x {}, y {}) is not a number",
                i,
                i as i64 % size,
                i as i64 / size
            )));
        }
        HeightField::from_data(size as usize, data).map_err(|e| match e {
            BuildError::Fatal(m) | BuildError::Degenerate(m) => fatal(m),
        })
    }

    /// Builds from altitudes in file order (`data.len() == size * size`).
    pub fn from_data(size: usize, mut data: Vec<f32>) -> Result<HeightField, BuildError> {
        if size < 2 || size as i64 > MAX_SIZE {
            return Err(BuildError::Fatal(format!(
                "invalid height field size {size}"
            )));
        }
        if data.len() != size * size {
            return Err(BuildError::Fatal(format!(
                "{} altitudes for a {size}x{size} height field",
                data.len()
            )));
        }
        // Rayshade never initializes its running min/max (fresh heap memory,
        // i.e. zero in practice), so z = 0 is always inside the bounds.
        let (mut minz, mut maxz) = (0.0f32, 0.0f32);
        for v in &mut data {
            if *v <= HF_UNSET {
                *v = HF_UNSET;
                continue;
            }
            if *v > maxz {
                maxz = *v;
            }
            if *v < minz {
                minz = *v;
            }
        }
        let size = size as i32;
        let mut nlevels = 0;
        let mut i = size;
        while i > BEST_SIZE {
            i /= BEST_SIZE;
            nlevels += 1;
        }
        nlevels += 1;

        let n = size as usize;
        let at = |x: usize, y: usize| data[y * n + x];
        // Level 0: one cell per grid cell.
        let spacing0 = (size - 1) as f32;
        let ls0 = spacing0 as i32;
        let cells = ls0 as usize;
        let mut max = Vec::with_capacity(cells * cells);
        let mut min = Vec::with_capacity(cells * cells);
        for y in 0..cells {
            for x in 0..cells {
                let c = [at(x, y), at(x, y + 1), at(x + 1, y), at(x + 1, y + 1)];
                let hi = c[1..].iter().fold(c[0], |m, &v| if m > v { m } else { v });
                let lo = c[1..].iter().fold(c[0], |m, &v| if m < v { m } else { v });
                max.push((hi as f64 + EPSILON) as f32);
                min.push((lo as f64 - EPSILON) as f32);
            }
        }
        let mut levels = vec![Level {
            size: ls0,
            spacing: spacing0,
            max,
            min,
        }];
        let ibest = 1.0f32 / BEST_SIZE as f32;
        for _ in 1..nlevels {
            let from = &levels[levels.len() - 1];
            let spacing = from.spacing * ibest;
            let mut ls = spacing as i32;
            if ls as f64 != spacing as f64 {
                ls += 1;
            }
            let (fs, insize) = (from.size as usize, ls as usize);
            let fact = BEST_SIZE as usize;
            let mut max = Vec::with_capacity(insize * insize);
            let mut min = Vec::with_capacity(insize * insize);
            for i in 0..insize {
                for j in 0..insize {
                    let (mut hi, mut lo) = (HF_UNSET, -HF_UNSET);
                    // Note the inclusive ranges: coarse cells overlap by one
                    // fine cell, as in rayshade.
                    for k in 0..=fact {
                        let r = i * fact + k;
                        if r >= fs {
                            continue;
                        }
                        for l in 0..=fact {
                            let c = j * fact + l;
                            if c >= fs {
                                continue;
                            }
                            let (mx, mn) = (from.max[r * fs + c], from.min[r * fs + c]);
                            if mx > hi {
                                hi = mx;
                            }
                            if mn < lo {
                                lo = mn;
                            }
                        }
                    }
                    max.push((hi as f64 + EPSILON) as f32);
                    min.push((lo as f64 - EPSILON) as f32);
                }
            }
            levels.push(Level {
                size: ls,
                spacing,
                max,
                min,
            });
        }
        let bounds = Bounds::new(vec3(0.0, 0.0, minz as f64), vec3(1.0, 1.0, maxz as f64));
        Ok(HeightField {
            grid: Arc::new(Grid {
                size,
                data,
                minz,
                maxz,
                levels,
            }),
            bounds,
        })
    }

    /// Number of altitudes per side.
    pub fn size(&self) -> usize {
        self.grid.size as usize
    }

    pub fn intersect(&self, ray: &Ray, mindist: f64, maxdist: f64) -> Option<f64> {
        let g = &*self.grid;
        // Start where the ray enters the box, or at its origin if inside.
        let mut hit = ray.at(mindist);
        if out_of_bounds(hit, &self.bounds) {
            let t = bounds_intersect(ray, &self.bounds, mindist, maxdist)?;
            hit = vec3(
                ray.pos.x + ray.dir.x * t,
                ray.pos.y + ray.dir.y * t,
                ray.pos.z + ray.dir.z * t,
            );
        } else {
            hit = ray.pos;
        }
        if equal(hit.x, 1.0) {
            hit.x -= EPSILON;
        }
        if equal(hit.y, 1.0) {
            hit.y -= EPSILON;
        }
        let top = &g.levels[g.levels.len() - 1];
        let spacing = top.spacing as f64;
        // A zero direction component never steps on that axis (rayshade
        // leaves these fields unset and relies on FAR_AWAY; infinity keeps
        // the walk from ever choosing that axis).
        let (step_x, out_x, t_dx) = if ray.dir.x < 0.0 {
            (-1, -1, -1.0 / (ray.dir.x * spacing))
        } else if ray.dir.x > 0.0 {
            (1, top.size, 1.0 / (ray.dir.x * spacing))
        } else {
            (0, -1, f64::INFINITY)
        };
        let (step_y, out_y, t_dy) = if ray.dir.y < 0.0 {
            (-1, -1, -1.0 / (ray.dir.y * spacing))
        } else if ray.dir.y > 0.0 {
            (1, top.size, 1.0 / (ray.dir.y * spacing))
        } else {
            (0, -1, f64::INFINITY)
        };
        let scale = |t: f64| {
            if t.is_finite() {
                vec3(ray.dir.x * t, ray.dir.y * t, ray.dir.z * t)
            } else {
                Vec3::ZERO
            }
        };
        let mut trav = Trav {
            step_x,
            step_y,
            t_dx,
            t_dy,
            minz: g.minz,
            maxz: g.maxz,
            out_x,
            out_y,
            cp: hit,
            p_dx: scale(t_dx),
            p_dy: scale(t_dy),
        };
        self.dda(ray, g.levels.len() - 1, &mut trav, maxdist)
    }

    /// Walks the cells of one level. Where the ray's altitude range over a
    /// cell meets the cell's altitude range, descends a level or, at the
    /// finest level, tests the cell's two triangles.
    fn dda(&self, ray: &Ray, level: usize, trav: &mut Trav, maxdist: f64) -> Option<f64> {
        let g = &*self.grid;
        let lv = &g.levels[level];
        let size = lv.size;
        let spacing = lv.spacing;
        let dir = ray.dir;
        let pos_z = dir.z > 0.0;

        let mut x = (trav.cp.x * spacing as f64) as i32;
        if x == size {
            x -= 1;
        }
        let mut y = (trav.cp.y * spacing as f64) as i32;
        if y == size {
            y -= 1;
        }
        trav.out_x = trav.out_x.clamp(-1, size);
        trav.out_y = trav.out_y.clamp(-1, size);

        // Cell borders in single precision, as rayshade divides an int by a
        // float there.
        let mut tx = if dir.x < 0.0 {
            ((x as f32 / spacing) as f64 - trav.cp.x) / dir.x
        } else if dir.x > 0.0 {
            (((x + 1) as f32 / spacing) as f64 - trav.cp.x) / dir.x
        } else {
            f64::INFINITY
        };
        let mut ty = if dir.y < 0.0 {
            ((y as f32 / spacing) as f64 - trav.cp.y) / dir.y
        } else if dir.y > 0.0 {
            (((y + 1) as f32 / spacing) as f64 - trav.cp.y) / dir.y
        } else {
            f64::INFINITY
        };
        let mut nxp = trav.cp + dir * tx;
        let mut nyp = trav.cp + dir * ty;

        loop {
            // Rounding can leave the walk outside the grid, where rayshade
            // would read out of bounds: stop there.
            if x < 0 || y < 0 || x >= size || y >= size {
                return None;
            }
            let cell = (y * size + x) as usize;
            let (cmax, cmin) = (lv.max[cell] as f64, lv.min[cell] as f64);
            let along_x = tx < ty;
            let next_z = if along_x { nxp.z } else { nyp.z };
            let overlaps = if pos_z {
                trav.cp.z <= cmax && next_z >= cmin
            } else {
                trav.cp.z >= cmin && next_z <= cmax
            };
            if overlaps {
                let found = if level > 0 {
                    let ib = 1.0f32 / BEST_SIZE as f32;
                    let ibf = ib as f64;
                    let mut sub = *trav;
                    sub.t_dx *= ibf;
                    sub.t_dy *= ibf;
                    sub.maxz = lv.max[cell];
                    sub.minz = lv.min[cell];
                    sub.out_x = if dir.x < 0.0 {
                        BEST_SIZE * x - 1
                    } else {
                        BEST_SIZE * (x + 1)
                    };
                    sub.out_y = if dir.y < 0.0 {
                        BEST_SIZE * y - 1
                    } else {
                        BEST_SIZE * (y + 1)
                    };
                    sub.p_dx *= ibf;
                    sub.p_dy *= ibf;
                    self.dda(ray, level - 1, &mut sub, maxdist)
                } else {
                    self.check_cell(x, y, ray, maxdist)
                };
                if found.is_some() {
                    return found;
                }
            }
            if along_x {
                x += trav.step_x;
                if maxdist < tx || x == trav.out_x {
                    return None;
                }
                tx += trav.t_dx;
                trav.cp = nxp;
                nxp += trav.p_dx;
            } else {
                y += trav.step_y;
                if maxdist < ty || y == trav.out_y {
                    return None;
                }
                ty += trav.t_dy;
                trav.cp = nyp;
                nyp += trav.p_dy;
            }
            let inside = trav.cp.x <= 1.0 && trav.cp.y <= 1.0;
            let below_top = if pos_z {
                trav.cp.z <= trav.maxz as f64
            } else {
                trav.cp.z >= trav.minz as f64
            };
            if !(inside && below_top) {
                return None;
            }
        }
    }

    /// The nearer hit on the cell's two triangles, if nearer than maxdist.
    fn check_cell(&self, x: i32, y: i32, ray: &Ray, maxdist: f64) -> Option<f64> {
        let d1 = self
            .triangle(x, y, Half::Lower)
            .map_or(NO_HIT, |t| hit_tri(ray, &t));
        let d2 = self
            .triangle(x, y, Half::Upper)
            .map_or(NO_HIT, |t| hit_tri(ray, &t));
        if d1 == NO_HIT && d2 == NO_HIT {
            return None;
        }
        let d = if d1 < d2 { d1 } else { d2 };
        (d < maxdist).then_some(d)
    }

    /// One half of cell (x, y), or None where it touches a hole (or lies
    /// outside the grid).
    fn triangle(&self, x: i32, y: i32, half: Half) -> Option<HfTri> {
        let g = &*self.grid;
        if x < 0 || y < 0 || x >= g.size - 1 || y >= g.size - 1 {
            return None;
        }
        let corners = match half {
            Half::Lower => [(x, y), (x + 1, y), (x, y + 1)],
            Half::Upper => [(x + 1, y), (x + 1, y + 1), (x, y + 1)],
        };
        let n = g.size;
        let alt = |(cx, cy): (i32, i32)| g.data[(cy * n + cx) as usize];
        if corners.iter().any(|&c| alt(c) == HF_UNSET) {
            return None;
        }
        let den = (n - 1) as f64;
        let v = |c: (i32, i32)| vec3(c.0 as f64 / den, c.1 as f64 / den, alt(c) as f64);
        let (v1, v2, v3) = (v(corners[0]), v(corners[1]), v(corners[2]));
        let mut norm = (v2 - v1).cross(v3 - v1);
        norm.normalize();
        Some(HfTri {
            v1,
            v2,
            norm,
            d: -v1.dot(norm),
            half,
        })
    }

    /// Finds the triangle containing `pos` (on which a hit was reported):
    /// the half whose containment test, the one `intersect` used, passes or
    /// fails by the least, preferring the plane nearest the point.
    fn triangle_at(&self, pos: Vec3) -> Option<HfTri> {
        let cells = (self.grid.size - 1) as f64;
        let cx = ((pos.x * cells).floor() as i32).clamp(0, self.grid.size - 2);
        let cy = ((pos.y * cells).floor() as i32).clamp(0, self.grid.size - 2);
        let mut best: Option<(f64, f64, HfTri)> = None;
        for (dx, dy) in [
            (0, 0),
            (-1, 0),
            (1, 0),
            (0, -1),
            (0, 1),
            (-1, -1),
            (1, -1),
            (-1, 1),
            (1, 1),
        ] {
            for half in [Half::Lower, Half::Upper] {
                let Some(t) = self.triangle(cx + dx, cy + dy, half) else {
                    continue;
                };
                let miss = containment_miss(pos.x, pos.y, &t);
                let off = (t.norm.dot(pos) + t.d).abs();
                if best.as_ref().is_none_or(|(m, o, _)| (miss, off) < (*m, *o)) {
                    best = Some((miss, off, t));
                }
            }
            // The home cell almost always holds the answer.
            if dx == 0 && dy == 0 && best.as_ref().is_some_and(|(m, _, _)| *m == 0.0) {
                break;
            }
        }
        best.map(|(_, _, t)| t)
    }

    pub fn normal(&self, pos: Vec3) -> Normal {
        let n = self
            .triangle_at(pos)
            .map_or(vec3(0.0, 0.0, 1.0), |t| t.norm);
        Normal::flat(n)
    }

    /// x and y of the point. (Rayshade leaves dpdu.z unset; it is 0 here.)
    pub fn uv(&self, pos: Vec3, _norm: Vec3) -> UvInfo {
        UvInfo {
            uv: Vec2 { u: pos.x, v: pos.y },
            dpdu: vec3(1.0, 0.0, 0.0),
            dpdv: vec3(0.0, 1.0, 0.0),
        }
    }

    /// The unit square in x and y, and the altitude range (always including 0).
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    pub fn enter(&self, ray: &Ray, _mindist: f64, hitdist: f64) -> bool {
        enter_by_normal(ray, hitdist, |p| self.normal(p))
    }
}

/// Rayshade's ray/triangle test for height-field halves: plane hit, then a
/// right-isosceles containment test in x and y. Note it rejects only hits
/// closer than EPSILON, not closer than the caller's mindist.
fn hit_tri(ray: &Ray, t: &HfTri) -> f64 {
    let u = t.norm.dot(ray.pos) + t.d;
    let v = t.norm.dot(ray.dir);
    if (u <= 0.0 || v > -EPSILON) && (u >= 0.0 && v < EPSILON) {
        return NO_HIT;
    }
    let dist = -u / v;
    if dist < EPSILON {
        return NO_HIT;
    }
    let xpos = ray.pos.x + dist * ray.dir.x;
    let ypos = ray.pos.y + dist * ray.dir.y;
    if containment_miss(xpos, ypos, t) == 0.0 {
        dist
    } else {
        NO_HIT
    }
}

/// By how much (x, y) fails the containment test of `t`; exactly 0 when
/// it passes (`a - b <= 0` iff `a <= b` in IEEE arithmetic), NaN for NaN.
#[inline]
fn containment_miss(x: f64, y: f64, t: &HfTri) -> f64 {
    let pos = |a: f64| if a <= 0.0 { 0.0 } else { a };
    match t.half {
        Half::Lower => pos(t.v1.x - x) + pos(t.v1.y - y) + pos((x + y) - (t.v2.x + t.v2.y)),
        Half::Upper => pos(x - t.v2.x) + pos(y - t.v2.y) + pos((t.v1.x + t.v1.y) - (x + y)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Writes `bytes` to a fresh temporary file, loads it and removes it.
    /// The path ends with `name` so error messages can be checked for it.
    fn load(name: &str, bytes: &[u8]) -> Result<HeightField, BuildError> {
        static SEQ: AtomicUsize = AtomicUsize::new(0);
        let n = SEQ.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("rayshade-hf-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        let r = HeightField::from_file(&p);
        let _ = std::fs::remove_dir_all(&dir);
        r
    }

    fn encode(size: i32, data: &[f32]) -> Vec<u8> {
        let mut b = size.to_le_bytes().to_vec();
        for v in data {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    }

    fn down(x: f64, y: f64) -> Ray {
        Ray::new(vec3(x, y, 5.0), vec3(0.0, 0.0, -1.0), 0.0)
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    /// 3x3 altitudes z = x (rows of [0, 0.5, 1]), with a hole at (2, 2).
    fn ramp() -> HeightField {
        let mut d = Vec::new();
        for _ in 0..3 {
            d.extend_from_slice(&[0.0f32, 0.5, 1.0]);
        }
        d[8] = -2000.0;
        load("ramp.hf", &encode(3, &d)).unwrap()
    }

    #[test]
    fn reads_file_and_bounds() {
        let h = ramp();
        assert_eq!(h.size(), 3);
        assert_eq!(
            h.bounds(),
            Bounds::new(vec3(0.0, 0.0, 0.0), vec3(1.0, 1.0, 1.0))
        );
        // A field entirely above 0 is still bounded from z = 0 (rayshade's
        // unset running minimum).
        let high = HeightField::from_data(2, vec![2.0; 4]).unwrap();
        assert_eq!(high.bounds().min.z, 0.0);
        assert_eq!(high.bounds().max.z, 2.0);
    }

    #[test]
    fn vertical_hits_follow_the_ramp() {
        let h = ramp();
        // z = x on both halves of the first cell.
        let t = h.intersect(&down(0.2, 0.1), EPSILON, 100.0).unwrap();
        assert!(close(t, 4.8));
        let t = h.intersect(&down(0.4, 0.3), EPSILON, 100.0).unwrap();
        assert!(close(t, 4.6));
        // Lower half of cell (1, 1) exists; its upper half touches the hole.
        let t = h.intersect(&down(0.6, 0.6), EPSILON, 100.0).unwrap();
        assert!(close(t, 4.4));
        assert_eq!(h.intersect(&down(0.9, 0.9), EPSILON, 100.0), None);
        // Outside the unit square.
        assert_eq!(h.intersect(&down(1.5, 0.5), EPSILON, 100.0), None);
        assert_eq!(h.intersect(&down(0.2, 0.1), EPSILON, 4.0), None);
    }

    #[test]
    fn slanted_hits_from_outside_and_below() {
        let h = ramp();
        // From x < 0 heading +x and down at 45 degrees: z = 1.5 - (x + 0.5)
        // meets z = x at x = 0.5.
        let d = vec3(1.0, 0.0, -1.0).normalized();
        let r = Ray::new(vec3(-0.5, 0.25, 1.5), d, 0.0);
        let t = h.intersect(&r, EPSILON, 100.0).unwrap();
        assert!(close(t, 2f64.sqrt()), "{t}");
        // From under the surface, inside the bounding box, going up.
        let up = Ray::new(vec3(0.7, 0.2, 0.1), vec3(0.0, 0.0, 1.0), 0.0);
        let t = h.intersect(&up, EPSILON, 100.0).unwrap();
        assert!(close(t, 0.6));
        // Grazing: parallel to the ramp just above it never meets it.
        let par = Ray::new(
            vec3(-0.5, 0.5, -0.45),
            vec3(1.0, 0.0, 1.0).normalized(),
            0.0,
        );
        assert_eq!(h.intersect(&par, EPSILON, 100.0), None);
        // Horizontal above everything.
        let over = Ray::new(vec3(-1.0, 0.5, 1.5), vec3(1.0, 0.0, 0.0), 0.0);
        assert_eq!(h.intersect(&over, EPSILON, 100.0), None);
    }

    #[test]
    fn normal_uv_enter() {
        let h = ramp();
        let r = down(0.7, 0.2);
        let t = h.intersect(&r, EPSILON, 100.0).unwrap();
        let n = h.normal(r.at(t));
        // The plane z = x: normal (-1, 0, 1)/sqrt 2, on every triangle.
        let want = vec3(-1.0, 0.0, 1.0).normalized();
        assert!((n.shading - want).length() < 1e-12, "{n:?}");
        assert_eq!(n.geometric, n.shading);
        let uv = h.uv(r.at(t), n.shading);
        assert_eq!(uv.uv, Vec2 { u: 0.7, v: 0.2 });
        assert!(h.enter(&r, EPSILON, t));
        let up = Ray::new(vec3(0.7, 0.2, 0.1), vec3(0.0, 0.0, 1.0), 0.0);
        assert!(!h.enter(&up, EPSILON, 0.6));
    }

    /// A bumpy 40x40 field (two pyramid levels) with a few holes.
    fn bumpy() -> HeightField {
        let n = 40;
        let mut d = Vec::with_capacity(n * n);
        for y in 0..n {
            for x in 0..n {
                let (fx, fy) = (x as f64 / 39.0, y as f64 / 39.0);
                let z = 0.3 + 0.2 * (7.0 * fx).sin() * (5.0 * fy).cos();
                d.push(if (x, y) == (20, 20) || (x, y) == (3, 30) {
                    -1000.0
                } else {
                    z as f32
                });
            }
        }
        HeightField::from_data(n, d).unwrap()
    }

    /// Every triangle of every cell, nearest hit: the reference for the walk.
    fn brute(h: &HeightField, r: &Ray) -> Option<(f64, Vec3)> {
        let mut best: Option<(f64, Vec3)> = None;
        for y in 0..h.grid.size - 1 {
            for x in 0..h.grid.size - 1 {
                for half in [Half::Lower, Half::Upper] {
                    if let Some(t) = h.triangle(x, y, half) {
                        let d = hit_tri(r, &t);
                        if d != NO_HIT && best.is_none_or(|(b, _)| d < b) {
                            best = Some((d, t.norm));
                        }
                    }
                }
            }
        }
        best
    }

    #[test]
    fn grid_walk_matches_brute_force() {
        let h = bumpy();
        assert_eq!(h.grid.levels.len(), 2);
        assert_eq!(h.grid.levels[1].size, 3);
        let (mut hits, mut total) = (0, 0);
        for i in 0..24 {
            for j in 0..24 {
                // Rays from a ring of viewpoints toward points of the field.
                let a = i as f64 * 0.2618;
                let eye = vec3(
                    0.5 + 1.5 * a.cos(),
                    0.5 + 1.5 * a.sin(),
                    1.0 + 0.05 * j as f64,
                );
                let target = vec3(j as f64 / 23.0, (i * 7 % 24) as f64 / 23.0, 0.3);
                let r = Ray::new(eye, (target - eye).normalized(), 0.0);
                let got = h.intersect(&r, EPSILON, 1e10);
                let want = brute(&h, &r);
                total += 1;
                match (got, want) {
                    (Some(g), Some((w, wn))) => {
                        assert!((g - w).abs() < 1e-12, "ray {i},{j}: {g} vs {w}");
                        // The normal is found again from the hit point.
                        let n = h.normal(r.at(g)).shading;
                        assert!((n - wn).length() < 1e-9, "ray {i},{j}: {n:?} vs {wn:?}");
                        hits += 1;
                    }
                    (None, None) => {}
                    (g, w) => panic!("ray {i},{j}: walk {g:?}, brute force {w:?}"),
                }
            }
        }
        assert!(hits > total / 2, "{hits} of {total}");
    }

    #[test]
    fn file_errors_are_fatal_and_name_the_file() {
        let is_fatal_about = |r: Result<HeightField, BuildError>, file: &str, what: &str| match r {
            Err(BuildError::Fatal(m)) => {
                assert!(m.contains(file) && m.contains(what), "{m}");
            }
            other => panic!("{other:?}"),
        };
        is_fatal_about(
            load("trunc.hf", &encode(3, &[0.0; 5])),
            "trunc.hf",
            "not enough",
        );
        is_fatal_about(load("short.hf", &[3, 0]), "short.hf", "size");
        let missing = std::env::temp_dir().join("rayshade-no-such-file.hf");
        is_fatal_about(
            HeightField::from_file(&missing),
            "rayshade-no-such-file.hf",
            "cannot open",
        );
        is_fatal_about(load("neg.hf", &encode(-5, &[])), "neg.hf", "invalid size");
        // Absurd size: rejected before anything is allocated.
        is_fatal_about(
            load("huge.hf", &encode(i32::MAX, &[0.0; 4])),
            "huge.hf",
            "too large",
        );
        is_fatal_about(
            load("nan.hf", &encode(2, &[0.0, f32::NAN, 0.0, 0.0])),
            "nan.hf",
            "not a number",
        );
    }

    #[test]
    fn conformance_hill_loads() {
        // The corpus file, when present: 33x33 with holes.
        let Some(p) = crate::corpus::find("conformance_hill_loads", "scenes/features/hill.hf")
        else {
            return;
        };
        let h = HeightField::from_file(&p).unwrap();
        assert_eq!(h.size(), 33);
        assert!(h.bounds().max.z > 0.2 && h.bounds().min.z < 0.0);
        let t = h.intersect(&down(0.5, 0.5), EPSILON, 100.0);
        assert!(t.is_some());
    }
}
