//! `bench --scale`: the largest scenes, each parsed, built and rendered at
//! 512 x 512 in a child process of its own: a flat list of 10,000,000
//! triangles (the fractal terrain of `terrain1m`, finer) and a molecule of
//! 2,000,000 atoms as VMD writes it (8,000,000 objects).
//!
//! The files are about a gigabyte each, so they are streamed to disk as
//! they are generated, and kept: a stamp beside each says what generator
//! wrote it and how big it came out, and a later run with the same stamp
//! uses the file again.

use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::child::Measured;
use crate::molecule;
use crate::scenes::{terrain_into, terrain_view};
use crate::table::bytes_per_prim;
use crate::writer::RayWriter;

/// Picture size of the scale runs.
pub const RES: u32 = 512;

/// A scene of the scale runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Big {
    /// A terrain of `nx` x `ny` cells, two triangles a cell.
    Terrain { nx: usize, ny: usize },
    /// A VMD molecule of this many atoms.
    Molecule { atoms: usize },
}

/// The scale scenes, by name.
pub const SCENES: [(&str, Big); 2] = [
    ("terrain10m", Big::Terrain { nx: 2500, ny: 2000 }),
    ("molecule2m", Big::Molecule { atoms: 2_000_000 }),
];

/// Bump when a generator's output changes, so that old files are made
/// again.
const GENERATOR_VERSION: u32 = 1;

impl Big {
    /// Objects the scene holds.
    pub fn objects(self) -> usize {
        match self {
            Big::Terrain { nx, ny } => 2 * nx * ny,
            Big::Molecule { atoms } => molecule::OBJECTS_PER_ATOM * atoms,
        }
    }

    /// Streams the scene's text to `out`; returns the objects written.
    pub fn write(self, out: Box<dyn std::io::Write>, res: u32) -> std::io::Result<usize> {
        match self {
            Big::Terrain { nx, ny } => {
                let title = format!("flat list of {} triangles", self.objects());
                let mut w = RayWriter::streaming(&title, &terrain_view(res), out);
                terrain_into(&mut w, nx, ny);
                w.finish_stream()
            }
            Big::Molecule { atoms } => {
                let mut out = out;
                let n = molecule::write(&mut out, atoms, res)?;
                out.flush()?;
                Ok(n)
            }
        }
    }

    /// What the stamp beside a file written by this generator says.
    fn stamp(self, res: u32, bytes: u64) -> String {
        format!("generator {GENERATOR_VERSION} {self:?} res {res} bytes {bytes}\n")
    }
}

/// The scene's file in `dir`, written unless an earlier run left the same
/// one; returns its path, its size and the seconds spent writing it (none
/// when kept).
pub fn ensure_file(
    dir: &Path,
    name: &str,
    big: Big,
    res: u32,
) -> Result<(PathBuf, u64, Option<f64>), String> {
    let path = dir.join(format!("{name}.ray"));
    let stamp_path = dir.join(format!("{name}.ray.stamp"));
    if let (Ok(meta), Ok(stamp)) = (
        std::fs::metadata(&path),
        std::fs::read_to_string(&stamp_path),
    ) && stamp == big.stamp(res, meta.len())
    {
        return Ok((path, meta.len(), None));
    }
    let start = Instant::now();
    let _ = std::fs::remove_file(&stamp_path);
    let tmp = dir.join(format!("{name}.ray.partial"));
    let err = |e: std::io::Error| format!("cannot write {}: {e}", tmp.display());
    let file = File::create(&tmp).map_err(err)?;
    let written = big
        .write(Box::new(BufWriter::with_capacity(1 << 20, file)), res)
        .map_err(err)?;
    if written != big.objects() {
        return Err(format!(
            "{name}: wrote {written} objects, meant {}",
            big.objects()
        ));
    }
    std::fs::rename(&tmp, &path).map_err(|e| format!("cannot rename {}: {e}", tmp.display()))?;
    let bytes = std::fs::metadata(&path).map_err(|e| e.to_string())?.len();
    std::fs::write(&stamp_path, big.stamp(res, bytes))
        .map_err(|e| format!("cannot write {}: {e}", stamp_path.display()))?;
    Ok((path, bytes, Some(start.elapsed().as_secs_f64())))
}

pub fn print_header() {
    println!(
        "times in seconds; proc = the whole child process, read to PNG written, cpu = its CPU time; parse excludes the build; \
         B/obj = peak memory per object, +B/obj = the same above an almost empty scene's peak"
    );
    println!(
        "{:<12} {:>8} {:>8} {:>3} | {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} | {:>10} {:>7} | {:>8} {:>6} {:>6}",
        "scene",
        "objects",
        "text MB",
        "thr",
        "proc",
        "cpu",
        "parse",
        "build",
        "render",
        "write",
        "parse MB/s",
        "Mrays/s",
        "peak MB",
        "B/obj",
        "+B/obj"
    );
}

pub fn format_row(
    name: &str,
    bytes: u64,
    m: &Measured,
    process: f64,
    baseline_kb: Option<u64>,
) -> String {
    let mb = bytes as f64 / 1e6;
    // The text over the parse alone (the build is timed apart).
    let parse_rate = if m.parse > 0.0 {
        format!("{:.0}", mb / m.parse)
    } else {
        "-".to_string()
    };
    let rays = m.eye + m.shadow + m.reflect + m.refract;
    format!(
        "{:<12} {:>8} {:>8.1} {:>3} | {:>7.2} {:>7} {:>7.2} {:>7.2} {:>7.2} {:>7.2} | {:>10} {:>7} | {:>8} {:>6} {:>6}",
        name,
        m.prims,
        mb,
        m.threads,
        process,
        m.cpu.map_or("-".to_string(), |c| format!("{c:.2}")),
        m.parse,
        m.build,
        m.render,
        m.write,
        parse_rate,
        crate::table::mrays(rays, m.render),
        m.peak_kb
            .map_or("-".to_string(), |k| format!("{:.0}", k as f64 / 1024.0)),
        bytes_per_prim(m.peak_kb, None, m.prims),
        baseline_kb.map_or("-".to_string(), |b| bytes_per_prim(
            m.peak_kb,
            Some(b),
            m.prims
        )),
    )
}

/// Writes (or keeps) the scale scenes and renders each with every thread
/// count. Returns whether every run succeeded.
pub fn run(out: &Path, bench: &Path, threads: &[usize], only: &[String]) -> Result<bool, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut files = Vec::new();
    for (name, big) in SCENES {
        if !only.is_empty() && !only.iter().any(|n| n == name) {
            continue;
        }
        let (path, bytes, made) = ensure_file(out, name, big, RES)?;
        match made {
            Some(s) => println!(
                "{name}: wrote {} ({:.0} MB, {} objects) in {s:.1} s",
                path.display(),
                bytes as f64 / 1e6,
                big.objects()
            ),
            None => println!("{name}: kept {} from an earlier run", path.display()),
        }
        files.push((name, big, path, bytes));
    }
    print_header();
    let mut all_ok = true;
    for (name, big, path, bytes) in files {
        for &t in threads {
            let baseline = crate::child::baseline_kb(bench, out, RES, t).ok();
            let png = out.join(format!("{name}-t{t}.png"));
            match crate::run_child(bench, &path, t, &png) {
                Ok((m, process)) => {
                    println!("{}", format_row(name, bytes, &m, process, baseline));
                    if m.prims != big.objects() as u64 {
                        all_ok = false;
                        println!(
                            "{name}: the renderer counted {} objects, the generator wrote {}",
                            m.prims,
                            big.objects()
                        );
                    }
                }
                Err(e) => {
                    all_ok = false;
                    println!("{name:<12} {t:>3} threads: FAILED: {e}");
                }
            }
        }
    }
    Ok(all_ok)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayshade::{LoadOptions, load_scene};

    /// A scene the scale generators make, small, read back from disk.
    fn small(big: Big, name: &str) -> (String, u64) {
        let dir = std::env::temp_dir().join(format!("bench-scale-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let (path, bytes, made) = ensure_file(&dir, name, big, 32).expect("written");
        assert!(made.is_some());
        // The second time the file is kept.
        let (_, again, kept) = ensure_file(&dir, name, big, 32).expect("kept");
        assert_eq!((again, kept), (bytes, None));
        let text = std::fs::read_to_string(&path).expect("readable");
        std::fs::remove_dir_all(&dir).expect("cleaned up");
        (text, bytes)
    }

    #[test]
    fn the_streamed_terrain_parses_with_every_triangle() {
        let big = Big::Terrain { nx: 250, ny: 200 };
        let (text, bytes) = small(big, "terrain");
        assert_eq!(text.len() as u64, bytes);
        // More than the writer's buffer: the text was streamed in pieces.
        assert!(bytes > 2 << 20, "{bytes}");
        let parsed = load_scene("terrain", &text, &LoadOptions::default())
            .unwrap_or_else(|d| panic!("does not parse: {d}"));
        assert!(parsed.warnings.is_empty(), "{:?}", parsed.warnings.first());
        assert_eq!(parsed.scene.world.prim_count(), 100_000);
        assert_eq!(big.objects(), 100_000);
    }

    #[test]
    fn the_streamed_molecule_parses_with_every_object() {
        let big = Big::Molecule { atoms: 3000 };
        let (text, _) = small(big, "molecule");
        let parsed = load_scene("molecule", &text, &LoadOptions::default())
            .unwrap_or_else(|d| panic!("does not parse: {d}"));
        assert!(parsed.warnings.is_empty(), "{:?}", parsed.warnings.first());
        assert_eq!(parsed.scene.world.prim_count(), 12_000);
    }

    #[test]
    fn the_scale_scenes_have_their_sizes() {
        assert_eq!(SCENES[0].1.objects(), 10_000_000);
        assert_eq!(SCENES[1].1.objects(), 8_000_000);
        // The finer terrain's cells are still far from rayshade's
        // degenerate triangles (twice the area under 1e-5): 20 units over
        // 2500 cells.
        let cell = 20.0 / 2500.0;
        assert!(cell * cell > 5e-5);
    }
}
