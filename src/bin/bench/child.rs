//! One measured render, run in a process of its own so that its peak
//! memory is its own: load, then the command's pipeline (`job`) on a pool
//! of N threads, writing a PNG, then print one machine-readable line.

use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use rayshade::LoadOptions;
use rayshade::image::Format;
use rayshade::job::{CommandLine, Job, JobSettings, Source};
use rayshade::load::load_scene_owned;

/// Marks the result line among anything else the child prints.
pub const TAG: &str = "BENCH-RESULT";

/// What one run measured. Times in seconds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Measured {
    pub prims: u64,
    pub threads: usize,
    /// Reading, preprocessing and parsing, less the hierarchy build.
    pub parse: f64,
    /// Building bounding volume hierarchies (done while parsing).
    pub build: f64,
    pub render: f64,
    /// Conversion and PNG writing.
    pub write: f64,
    /// From the start of reading to the PNG written.
    pub total: f64,
    pub eye: u64,
    pub shadow: u64,
    /// Shadow rays that found the light blocked.
    pub shadow_hits: u64,
    pub reflect: u64,
    pub refract: u64,
    /// Peak resident memory of the process (VmHWM), if the system says.
    pub peak_kb: Option<u64>,
    /// CPU time of the whole process, user and system, if the system says:
    /// on a busy machine it tells what the wall times cannot.
    pub cpu: Option<f64>,
}

impl Measured {
    pub fn to_line(&self) -> String {
        format!(
            "{TAG} prims={} threads={} parse={:.6} build={:.6} render={:.6} write={:.6} total={:.6} \
             eye={} shadow={} shadow_hits={} reflect={} refract={} peak_kb={} cpu={}",
            self.prims,
            self.threads,
            self.parse,
            self.build,
            self.render,
            self.write,
            self.total,
            self.eye,
            self.shadow,
            self.shadow_hits,
            self.reflect,
            self.refract,
            self.peak_kb.map_or("-".to_string(), |k| k.to_string()),
            self.cpu.map_or("-".to_string(), |c| format!("{c:.2}"))
        )
    }

    /// Finds and reads the result line in a child's output.
    pub fn from_output(out: &str) -> Result<Measured, String> {
        let line = out
            .lines()
            .find_map(|l| l.strip_prefix(TAG))
            .ok_or_else(|| "no result line in the output".to_string())?;
        let fields: HashMap<&str, &str> = line
            .split_whitespace()
            .filter_map(|kv| kv.split_once('='))
            .collect();
        let get = |k: &str| {
            fields
                .get(k)
                .copied()
                .ok_or_else(|| format!("result line lacks `{k}`"))
        };
        let float = |k: &str| get(k)?.parse::<f64>().map_err(|e| format!("{k}: {e}"));
        let int = |k: &str| get(k)?.parse::<u64>().map_err(|e| format!("{k}: {e}"));
        Ok(Measured {
            prims: int("prims")?,
            threads: int("threads")? as usize,
            parse: float("parse")?,
            build: float("build")?,
            render: float("render")?,
            write: float("write")?,
            total: float("total")?,
            eye: int("eye")?,
            shadow: int("shadow")?,
            shadow_hits: int("shadow_hits")?,
            reflect: int("reflect")?,
            refract: int("refract")?,
            peak_kb: get("peak_kb")?.parse().ok(),
            cpu: get("cpu")?.parse().ok(),
        })
    }
}

/// An almost empty scene (rayshade renders nothing without an object: one
/// small sphere) at `res` x `res`: its peak memory is what a render costs
/// before the scene's objects.
pub fn baseline_scene(res: u32) -> String {
    format!(
        "/* bench: the baseline of memory */\nscreen {res} {res}\nsample 1 nojitter\n\
         surface s diffuse 0.5 0.5 0.5\nsphere s 0.001 0 0 0\n"
    )
}

/// Peak memory in kB of a child process rendering `baseline_scene(res)`
/// with `threads` threads; the scene and its picture go to `dir`.
pub fn baseline_kb(bench: &Path, dir: &Path, res: u32, threads: usize) -> Result<u64, String> {
    let scene = dir.join(format!("baseline-{res}.ray"));
    std::fs::write(&scene, baseline_scene(res))
        .map_err(|e| format!("cannot write {}: {e}", scene.display()))?;
    let png = dir.join(format!("baseline-{res}-t{threads}.png"));
    let (m, _) = crate::run_child(bench, &scene, threads, &png)?;
    m.peak_kb
        .ok_or_else(|| "no peak memory on this system".to_string())
}

/// CPU time of this process so far (user and system), from
/// /proc/self/stat on Linux, whose clock ticks are a hundredth of a second
/// there.
pub fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command's parenthesis: state is the 3rd, utime the
    // 14th and stime the 15th of the whole line.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i - 3)?.parse::<f64>().ok();
    Some((ticks(14)? + ticks(15)?) / 100.0)
}

/// Peak resident set size from /proc/self/status (Linux).
pub fn peak_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Renders `scene` with `threads` threads, writes `png`, and returns what
/// was measured.
pub fn run_one(scene: &Path, threads: usize, png: &Path) -> Result<Measured, String> {
    // Everything runs in the pool, as in the CLI: the hierarchy is built
    // and the picture's bytes made on as many threads as are measured.
    // Starting its threads is not parsing, so the clock starts after.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("cannot start {threads} threads: {e}"))?;
    let start = Instant::now();
    let text = std::fs::read_to_string(scene)
        .map_err(|e| format!("cannot read {}: {e}", scene.display()))?;
    let name = scene.to_string_lossy();
    // As the command loads it: the text freed once parsed.
    let load = pool
        .install(|| load_scene_owned(&name, text, &LoadOptions::default()))
        .map_err(|d| d.to_string())?;
    let (parsed, text_hash) = (load.parsed, load.text_hash);
    let loaded = start.elapsed();
    for w in &parsed.warnings {
        eprintln!("bench: {w}");
    }
    // The command's pipeline, as `rayshade -O png scene` runs it.
    let asked = CommandLine {
        output: Some(png.to_string_lossy().into_owned()),
        format: Some(Format::Png),
        ..Default::default()
    };
    let settings = JobSettings::resolve(&parsed.scene.settings, &asked, &mut |w| {
        eprintln!("bench: {w}")
    })
    .map_err(|e| e.to_string())?;
    let source = Source {
        file: Some(scene),
        text_hash,
        parsed: &parsed,
    };
    let job = Job::prepare(source, &settings, &[]).map_err(|e| e.to_string())?;
    let never = AtomicBool::new(false);
    let summary = job.run(&pool, &never, &|_| {}).map_err(|e| e.to_string())?;
    let total = start.elapsed();

    let build = parsed.build_time.min(loaded);
    let secs = Duration::as_secs_f64;
    let s = &summary.stats.shade;
    Ok(Measured {
        prims: parsed.scene.world.prim_count(),
        threads,
        parse: secs(&(loaded - build)),
        build: secs(&build),
        render: secs(&summary.render),
        write: secs(&summary.write),
        total: secs(&total),
        eye: s.eye_rays,
        shadow: s.shadow_rays,
        shadow_hits: s.shadow_hits,
        reflect: s.reflect_rays,
        refract: s.refract_rays,
        peak_kb: peak_kb(),
        cpu: cpu_seconds(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn result_line_round_trips() {
        let m = Measured {
            prims: 7382,
            threads: 2,
            parse: 0.125,
            build: 0.0625,
            render: 1.5,
            write: 0.03125,
            total: 1.75,
            eye: 262_144,
            shadow: 1_000_000,
            shadow_hits: 250_000,
            reflect: 5,
            refract: 0,
            peak_kb: Some(51_200),
            cpu: Some(3.25),
        };
        let out = format!("noise\n{}\nmore noise\n", m.to_line());
        assert_eq!(Measured::from_output(&out), Ok(m.clone()));
        let none = Measured {
            peak_kb: None,
            cpu: None,
            ..m
        };
        assert_eq!(Measured::from_output(&none.to_line()), Ok(none));
        assert!(Measured::from_output("nothing here").is_err());
    }

    #[test]
    fn the_baseline_scene_has_one_object() {
        let text = baseline_scene(128);
        let parsed = rayshade::load_scene("baseline", &text, &LoadOptions::default())
            .unwrap_or_else(|d| panic!("does not parse: {d}"));
        assert_eq!(parsed.scene.world.prim_count(), 1);
        assert_eq!(parsed.scene.settings.resolution, Some((128, 128)));
    }

    #[test]
    fn peak_memory_is_read_on_linux() {
        if cfg!(target_os = "linux") {
            // A running test process has touched at least a megabyte.
            assert!(peak_kb().is_some_and(|k| k > 1024));
        }
    }
}
