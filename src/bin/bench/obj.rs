//! `bench --obj`: the OBJ converter on a mesh it generates, in process.
//!
//! The mesh is a rolling terrain of a million triangles with a position,
//! a texture coordinate and a normal at every corner (`f v/vt/vn`), written
//! with six decimals as exporters write them. It is a unit square, so its
//! triangles are too small for rayshade and the converter's rescaling is
//! part of what is timed. The conversion is timed in
//! its two halves (reading the OBJ text, writing the rayshade text into
//! memory), and the output is then read back by the project's parser to
//! check that every triangle arrived.

use std::fmt::Write as _;
use std::time::Instant;

use rayshade::cancel::Cancel;
use rayshade::convert::obj::{self, WriteOptions};
use rayshade::{LoadOptions, load_scene};

use crate::child::cpu_seconds;

/// An `n` x `n` grid of vertices: 2 (n - 1)^2 triangles.
pub fn terrain_obj(n: usize) -> (String, u64) {
    let mut s = String::with_capacity(n * n * 90 + (n - 1) * (n - 1) * 100);
    s.push_str("# bench --obj: a rolling terrain\no terrain\n");
    let h =
        |x: f64, z: f64| 0.1 * (7.0 * x).sin() * (5.0 * z).cos() + 0.05 * (13.0 * (x + z)).sin();
    let step = 1.0 / (n - 1) as f64;
    for i in 0..n {
        for j in 0..n {
            let (x, z) = (j as f64 * step, i as f64 * step);
            let _ = writeln!(s, "v {x:.6} {:.6} {z:.6}", h(x, z));
        }
    }
    for i in 0..n {
        for j in 0..n {
            let _ = writeln!(s, "vt {:.6} {:.6}", j as f64 * step, i as f64 * step);
        }
    }
    for i in 0..n {
        for j in 0..n {
            let (x, z) = (j as f64 * step, i as f64 * step);
            let e = 1e-4;
            let dx = (h(x + e, z) - h(x - e, z)) / (2.0 * e);
            let dz = (h(x, z + e) - h(x, z - e)) / (2.0 * e);
            let len = (dx * dx + 1.0 + dz * dz).sqrt();
            let _ = writeln!(s, "vn {:.6} {:.6} {:.6}", -dx / len, 1.0 / len, -dz / len);
        }
    }
    let mut faces = 0;
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let a = i * n + j + 1;
            let (b, c, d) = (a + 1, a + n + 1, a + n);
            let _ = writeln!(s, "f {a}/{a}/{a} {d}/{d}/{d} {c}/{c}/{c}");
            let _ = writeln!(s, "f {a}/{a}/{a} {c}/{c}/{c} {b}/{b}/{b}");
            faces += 2;
        }
    }
    (s, faces)
}

/// Grid side for a million triangles.
const SIDE: usize = 709;

pub fn run(repeat: u32) -> Result<(), String> {
    let start = Instant::now();
    let (text, faces) = terrain_obj(SIDE);
    let mb = text.len() as f64 / 1e6;
    println!(
        "OBJ conversion: {faces} faces (v/vt/vn), {mb:.1} MB of OBJ, generated in {:.2} s",
        start.elapsed().as_secs_f64()
    );
    println!(
        "{:>4} {:>9} {:>9} {:>9} {:>7} {:>10} {:>12} {:>10}",
        "run", "read s", "write s", "total s", "cpu s", "OBJ MB/s", "faces/s", "output MB"
    );
    let mut no_libraries = |_: &str| -> Result<(String, Vec<u8>), rayshade::fileio::ReadError> {
        Err(std::io::Error::from(std::io::ErrorKind::NotFound).into())
    };
    let mut best = f64::INFINITY;
    let mut output = Vec::new();
    for run in 1..=repeat {
        let cpu0 = cpu_seconds();
        let t0 = Instant::now();
        let mesh = obj::read(
            "terrain.obj",
            text.as_bytes(),
            &mut no_libraries,
            &Cancel::default(),
        )
        .map_err(|e| e.to_string())?;
        let read = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        output.clear();
        mesh.write(&mut output, &WriteOptions::default())
            .map_err(|e| e.to_string())?;
        let write = t1.elapsed().as_secs_f64();
        let total = read + write;
        let cpu = match (cpu0, cpu_seconds()) {
            (Some(a), Some(b)) => format!("{:.2}", b - a),
            _ => "-".into(),
        };
        best = best.min(total);
        if mesh.stats().triangles != faces {
            return Err(format!(
                "{} triangles written of {faces} faces",
                mesh.stats().triangles
            ));
        }
        println!(
            "{run:>4} {read:>9.3} {write:>9.3} {total:>9.3} {cpu:>7} {:>10.0} {:>12.0} {:>10.1}",
            mb / total,
            faces as f64 / total,
            output.len() as f64 / 1e6
        );
    }
    println!(
        "best: {best:.3} s, {:.0} MB/s, {:.2}M faces/s",
        mb / best,
        faces as f64 / best / 1e6
    );
    let t = Instant::now();
    let out = String::from_utf8(output).map_err(|e| e.to_string())?;
    let parsed =
        load_scene("terrain.ray", &out, &LoadOptions::default()).map_err(|d| d.to_string())?;
    let prims = parsed.scene.world.prim_count();
    println!(
        "the output read back by rayshade's parser in {:.2} s: {prims} primitives{}",
        t.elapsed().as_secs_f64(),
        if prims == faces { "" } else { " (WRONG)" }
    );
    // Freeing a million objects one by one only delays the exit.
    std::mem::forget(parsed);
    if prims != faces {
        return Err(format!("{prims} primitives parsed of {faces} triangles"));
    }
    Ok(())
}
