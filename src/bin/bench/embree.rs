//! `bench --embree`: this project's ray rate against Embree 3's on the same
//! rays.
//!
//! Two fractal terrains (32,768 and 524,288 flat triangles, matte, two
//! point lights, 512 x 512, one unjittered sample a pixel) are written as
//! rayshade scenes and exported for `bench/embree/embree_rays.c`: the
//! triangles as the scene's numbers read them (as f32, which Embree takes),
//! the camera and the lights, and a few eye-ray directions from the
//! library's own camera, which the C program checks its camera against.
//! That program traces an eye ray a pixel and an occlusion ray toward each
//! light in front of the surface hit, the rays rayshade traces for such a
//! scene. Ours is a normal render of the scene (shading, PNG and all, in a
//! child process); its rate is its eye and shadow rays, counted by the
//! renderer, over its render time. Runs of the two alternate, so that the
//! machine's load falls on both alike.
//!
//! The C program is compiled with `cc` when Embree's header and library are
//! found (through `pkg-config embree3`, or in the compiler's default
//! paths); otherwise the comparison says in one line that it skipped.

use std::collections::HashMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use rayshade::math::{Vec3, vec3};
use rayshade::render::camera::Camera;
use rayshade::{LoadOptions, Overrides, RenderSettings, load_scene};

use crate::child::Measured;
use crate::scenes::{for_terrain_triangle, terrain_into};
use crate::writer::{RayWriter, Surf, View, num};

/// Marks the C program's result line.
const TAG: &str = "EMBREE-RESULT";

/// The C source, relative to the crate's root.
pub const SOURCE: &str = "bench/embree/embree_rays.c";

/// Picture size of the comparison (the issue's figures are at 512 x 512).
const RES: u32 = 512;

/// A terrain scene of the comparison: its cells a side (two triangles a
/// cell).
pub const SCENES: [(&str, usize); 2] = [("terrain32k", 128), ("terrain512k", 512)];

/// The terrain's view with two point lights (the issue's "two lights").
pub fn view(res: u32) -> View {
    View {
        lights: vec![vec3(-100.0, -100.0, 100.0), vec3(80.0, -40.0, 60.0)],
        ..crate::scenes::terrain_view(res)
    }
}

/// The rayshade text of a terrain of `cells` x `cells` cells.
pub fn scene_text(cells: usize, res: u32) -> (String, usize) {
    let mut w = RayWriter::new("fractal terrain for the Embree comparison", &view(res));
    terrain_into(&mut w, cells, cells);
    w.finish()
}

/// Screen positions whose eye rays the export records for the check.
const CHECKS: [(f64, f64); 4] = [(-0.5, -0.5), (255.5, 100.5), (511.5, 511.5), (17.5, 400.5)];

/// The export for the C program: the header, then the triangles' corners
/// as little-endian f32, each the number the scene's text says.
pub fn export(cells: usize, res: u32, out: &mut dyn std::io::Write) -> Result<usize, String> {
    let v = view(res);
    let camera = library_camera(&v)?;
    let mut header = String::new();
    let line = |h: &mut String, key: &str, p: Vec3| {
        h.push_str(&format!("{key} {:?} {:?} {:?}\n", p.x, p.y, p.z));
    };
    header.push_str("rayshade-bench-rays 1\n");
    header.push_str(&format!("resolution {res} {res}\n"));
    line(&mut header, "eyep", v.eye);
    line(&mut header, "lookp", v.look);
    line(&mut header, "up", v.up);
    header.push_str(&format!("fov {:?} {:?}\n", v.fov, v.fov));
    for l in &v.lights {
        line(&mut header, "light", *l);
    }
    for (x, y) in CHECKS {
        let d = camera.ray(x, y, 0.0, 0.0, (0.0, 0.0)).dir;
        header.push_str(&format!(
            "check {x:?} {y:?} {:?} {:?} {:?}\n",
            d.x, d.y, d.z
        ));
    }
    let mut corners = Vec::new();
    let mut tris = 0;
    for_terrain_triangle(cells, cells, |t| {
        tris += 1;
        for p in t {
            for x in [p.x, p.y, p.z] {
                // The number the text holds, as the scene's reader gets it.
                let read: f64 = num(x).parse().expect("num writes numbers");
                corners.extend_from_slice(&(read as f32).to_le_bytes());
            }
        }
    });
    header.push_str(&format!("triangles {tris}\n"));
    let io = |e: std::io::Error| format!("cannot write the export: {e}");
    out.write_all(header.as_bytes()).map_err(io)?;
    out.write_all(&corners).map_err(io)?;
    Ok(tris)
}

/// The library's camera for `view`, from a scene with the same header.
fn library_camera(v: &View) -> Result<Camera, String> {
    let mut w = RayWriter::new("camera", v);
    w.surface("s", &Surf::matte([1.0; 3]));
    w.sphere("s", 0.0001, vec3(1000.0, 1000.0, 1000.0));
    let (text, _) = w.finish();
    let parsed = load_scene("camera", &text, &LoadOptions::default()).map_err(|d| d.to_string())?;
    let settings = RenderSettings::resolve(&parsed.scene.settings, &Overrides::default())
        .map_err(|e| e.to_string())?;
    Camera::new(&parsed.scene.camera, &settings).map_err(|e| e.to_string())
}

/// What one run of the C program measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EmbreeRun {
    pub version: String,
    pub threads: usize,
    pub tris: u64,
    pub build: f64,
    pub trace: f64,
    pub eye: u64,
    pub shadow: u64,
    pub occluded: u64,
    pub peak_kb: Option<u64>,
    pub total: f64,
}

impl EmbreeRun {
    pub fn from_output(out: &str) -> Result<EmbreeRun, String> {
        let line = out
            .lines()
            .find_map(|l| l.strip_prefix(TAG))
            .ok_or_else(|| "no result line from embree_rays".to_string())?;
        let f: HashMap<&str, &str> = line
            .split_whitespace()
            .filter_map(|kv| kv.split_once('='))
            .collect();
        let get = |k: &str| f.get(k).copied().ok_or_else(|| format!("no `{k}`"));
        let float = |k: &str| get(k)?.parse::<f64>().map_err(|e| format!("{k}: {e}"));
        let int = |k: &str| get(k)?.parse::<u64>().map_err(|e| format!("{k}: {e}"));
        Ok(EmbreeRun {
            version: get("version")?.to_string(),
            threads: int("threads")? as usize,
            tris: int("tris")?,
            build: float("build")?,
            trace: float("trace")?,
            eye: int("eye")?,
            shadow: int("shadow")?,
            occluded: int("occluded")?,
            peak_kb: get("peak_kb")?.parse().ok(),
            total: float("total")?,
        })
    }

    /// Millions of rays a second.
    pub fn rate(&self) -> f64 {
        rate(self.eye + self.shadow, self.trace)
    }
}

fn rate(rays: u64, seconds: f64) -> f64 {
    if seconds > 0.0 {
        rays as f64 / seconds / 1e6
    } else {
        0.0
    }
}

/// Our rate on the same scene: every ray the renderer traced (eye and
/// shadow here) over the render time.
pub fn our_rate(m: &Measured) -> f64 {
    rate(m.eye + m.shadow + m.reflect + m.refract, m.render)
}

/// The flags Embree needs: pkg-config's, or the library's name.
fn embree_flags() -> Vec<String> {
    let pc = Command::new("pkg-config")
        .args(["--cflags", "--libs", "embree3"])
        .output();
    if let Ok(o) = pc
        && o.status.success()
    {
        return String::from_utf8_lossy(&o.stdout)
            .split_whitespace()
            .map(str::to_string)
            .collect();
    }
    // Debian's libembree-dev has no pkg-config file: the header and the
    // library are in the default paths.
    vec!["-lembree3".to_string()]
}

/// Compiles the C program into `out`; the reason when Embree (or a C
/// compiler) is not there.
pub fn build(root: &Path, out: &Path) -> Result<PathBuf, String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    let exe = out.join("embree_rays");
    let flags = embree_flags();
    let result = Command::new(&cc)
        .args(["-O2", "-std=gnu11", "-o"])
        .arg(&exe)
        .arg(root.join(SOURCE))
        .args(&flags)
        .args(["-lpthread", "-lm"])
        .output();
    match result {
        Err(e) => Err(format!("no C compiler (`{cc}`: {e})")),
        Ok(o) if !o.status.success() => {
            let err = String::from_utf8_lossy(&o.stderr);
            let why = err
                .lines()
                .find(|l| l.contains("error"))
                .map(|l| format!(": {}", l.trim()))
                .unwrap_or_default();
            Err(format!(
                "Embree 3 not found (`apt-get install libembree-dev`){why}"
            ))
        }
        Ok(_) => Ok(exe),
    }
}

fn run_embree(exe: &Path, tri: &Path, threads: usize) -> Result<EmbreeRun, String> {
    let o = Command::new(exe)
        .arg(tri)
        .arg(threads.to_string())
        .output()
        .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
    if !o.status.success() {
        return Err(String::from_utf8_lossy(&o.stderr).trim().to_string());
    }
    EmbreeRun::from_output(&String::from_utf8_lossy(&o.stdout))
}

/// Writes the scenes and their exports, then runs both sides `repeat`
/// times for each thread count, alternating, and prints the fastest of
/// each. Returns whether everything ran.
pub fn run(
    root: &Path,
    out: &Path,
    bench: &Path,
    threads: &[usize],
    repeat: u32,
) -> Result<bool, String> {
    let exe = match build(root, out) {
        Ok(exe) => exe,
        Err(why) => {
            println!("bench --embree: skipped: {why}");
            return Ok(true);
        }
    };
    let mut version = String::new();
    let mut all_ok = true;
    println!(
        "our render (shading and all) against Embree's eye and occlusion rays, {RES}x{RES}, one sample a pixel, \
         two point lights; Mrays/s of eye + shadow rays over trace time; fastest of {repeat}"
    );
    println!(
        "{:<12} {:>7} {:>3} | {:>7} {:>8} {:>8} {:>7} {:>7} | {:>7} {:>8} {:>8} {:>7} {:>7} | {:>6}",
        "scene",
        "tris",
        "thr",
        "ours s",
        "Mrays/s",
        "per core",
        "build",
        "peak MB",
        "Embree",
        "Mrays/s",
        "per core",
        "build",
        "peak MB",
        "ratio"
    );
    for (name, cells) in SCENES {
        let ray = out.join(format!("{name}.ray"));
        let tri = out.join(format!("{name}.tri"));
        let (text, prims) = scene_text(cells, RES);
        std::fs::write(&ray, &text).map_err(|e| format!("cannot write {}: {e}", ray.display()))?;
        let mut file = std::io::BufWriter::new(
            std::fs::File::create(&tri)
                .map_err(|e| format!("cannot write {}: {e}", tri.display()))?,
        );
        let tris = export(cells, RES, &mut file)?;
        file.flush()
            .map_err(|e| format!("cannot write {}: {e}", tri.display()))?;
        if tris != prims {
            return Err(format!(
                "{name}: the export has {tris} triangles, the scene {prims}"
            ));
        }
        for &t in threads {
            let png = out.join(format!("{name}-t{t}.png"));
            let mut ours: Option<Measured> = None;
            let mut theirs: Option<EmbreeRun> = None;
            let mut failed = None;
            for _ in 0..repeat {
                match crate::run_child(bench, &ray, t, &png) {
                    Ok((m, _)) => {
                        if ours.as_ref().is_none_or(|b| m.render < b.render) {
                            ours = Some(m);
                        }
                    }
                    Err(e) => failed = Some(format!("rayshade: {e}")),
                }
                match run_embree(&exe, &tri, t) {
                    Ok(r) => {
                        if theirs.as_ref().is_none_or(|b| r.trace < b.trace) {
                            theirs = Some(r);
                        }
                    }
                    Err(e) => failed = Some(format!("embree_rays: {e}")),
                }
            }
            let (Some(m), Some(e)) = (ours, theirs) else {
                all_ok = false;
                println!(
                    "{name:<12} {tris:>7} {t:>3} | FAILED: {}",
                    failed.unwrap_or_default()
                );
                continue;
            };
            version.clone_from(&e.version);
            print_row(name, &m, &e);
            println!(
                "{:<12} rays: ours {} eye + {} shadow ({} blocked); Embree {} eye + {} shadow ({} blocked)",
                "", m.eye, m.shadow, m.shadow_hits, e.eye, e.shadow, e.occluded
            );
        }
    }
    if !version.is_empty() {
        println!("Embree {version}; ratio = our rate / Embree's");
    }
    Ok(all_ok)
}

fn mb(kb: Option<u64>) -> String {
    kb.map_or("-".to_string(), |k| format!("{:.1}", k as f64 / 1024.0))
}

pub fn format_row(name: &str, m: &Measured, e: &EmbreeRun) -> String {
    let (ours, theirs) = (our_rate(m), e.rate());
    let ratio = if theirs > 0.0 {
        format!("{:.2}x", ours / theirs)
    } else {
        "-".to_string()
    };
    format!(
        "{:<12} {:>7} {:>3} | {:>7.3} {:>8.2} {:>8.2} {:>7.3} {:>7} | {:>7.3} {:>8.2} {:>8.2} {:>7.3} {:>7} | {:>6}",
        name,
        m.prims,
        m.threads,
        m.render,
        ours,
        ours / m.threads.max(1) as f64,
        m.build,
        mb(m.peak_kb),
        e.trace,
        theirs,
        theirs / e.threads.max(1) as f64,
        e.build,
        mb(e.peak_kb),
        ratio
    )
}

fn print_row(name: &str, m: &Measured, e: &EmbreeRun) {
    println!("{}", format_row(name, m, e));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_terrains_have_the_issues_counts_and_parse() {
        assert_eq!(scene_text(128, 64).1, 32_768);
        // The larger one only counted here (it is 40 MB of text).
        let mut n = 0;
        for_terrain_triangle(512, 512, |_| n += 1);
        assert_eq!(n, 524_288);
        let (text, prims) = scene_text(128, 64);
        let parsed = load_scene("terrain32k", &text, &LoadOptions::default())
            .unwrap_or_else(|d| panic!("does not parse: {d}"));
        assert!(parsed.warnings.is_empty(), "{:?}", parsed.warnings.first());
        assert_eq!(parsed.scene.world.prim_count(), prims as u64);
        assert_eq!(parsed.scene.lights.len(), 2);
        assert!(text.contains("sample 1 nojitter\n"));
        assert!(!text.contains("reflect"), "matte only");
    }

    #[test]
    fn the_export_holds_the_texts_numbers() {
        let mut bytes = Vec::new();
        let tris = export(4, 16, &mut bytes).expect("export");
        assert_eq!(tris, 32);
        let split = bytes
            .windows(13)
            .position(|w| w == b"triangles 32\n")
            .expect("the count ends the header")
            + 13;
        let header = std::str::from_utf8(&bytes[..split]).expect("text");
        assert!(header.starts_with("rayshade-bench-rays 1\nresolution 16 16\n"));
        assert_eq!(header.matches("\nlight ").count(), 2);
        assert_eq!(header.matches("\ncheck ").count(), CHECKS.len());
        let floats: Vec<f32> = bytes[split..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("four bytes")))
            .collect();
        assert_eq!(floats.len(), 32 * 9);
        // The first triangle's first corner, as the text writes it.
        let (text, _) = scene_text(4, 16);
        let first = text
            .lines()
            .find_map(|l| l.strip_prefix("triangle rock "))
            .expect("a triangle");
        let want: Vec<f32> = first
            .split(' ')
            .take(3)
            .map(|x| x.parse::<f64>().expect("number") as f32)
            .collect();
        assert_eq!(&floats[..3], &want[..]);
    }

    #[test]
    fn result_line_is_read() {
        let line = "EMBREE-RESULT version=3.13.5 threads=2 tris=32768 load=0.01 build=0.02 \
                    trace=0.05 eye=262144 hits=200000 shadow=300000 occluded=1000 peak_kb=40000 total=0.1";
        let r = EmbreeRun::from_output(&format!("noise\n{line}\n")).expect("parsed");
        assert_eq!(
            (r.threads, r.tris, r.eye, r.shadow),
            (2, 32768, 262_144, 300_000)
        );
        assert!((r.rate() - 562_144.0 / 0.05 / 1e6).abs() < 1e-9);
        assert!(EmbreeRun::from_output("nothing").is_err());
        let m = Measured {
            prims: 32768,
            threads: 2,
            render: 0.1,
            eye: 262_144,
            shadow: 300_000,
            ..Measured::default()
        };
        let row = format_row("terrain32k", &m, &r);
        // Ours is half Embree's rate: twice the time for the same rays.
        assert!(row.ends_with("  0.50x"), "{row}");
    }
}
