//! Benchmarks: generates the benchmark scenes (SPD-style databases and two
//! large flat lists), renders each with every requested thread count in a
//! child process of its own, and prints parse, build, render, write and
//! total times, rays per second by kind and peak memory; then times the
//! intersection kernels.
//!
//! Usage: bench [--scene NAME[,NAME...]] [--threads LIST] [--size N]
//!              [--repeat N] [--out DIR] [--no-micro | --micro-only]
//!              [--micro-scale X]
//!        bench --obj [--repeat N]   (the OBJ converter on a generated
//!                                    million-triangle mesh)
//!        bench --farm [--size N] [--repeat N] [--out DIR]
//!        bench --scale [--scene NAME] [--threads LIST] [--out DIR]
//!                                   (ten million triangles, two million
//!                                    atoms; files kept between runs)
//!        bench --embree [--threads LIST] [--repeat N] [--out DIR]
//!                                   (against Embree 3, if installed)
//!        bench --parse [--repeat N] [--out DIR]   (scene text to objects
//!                                    on one core, MB/s)
//!
//! Build in release mode (`cargo run --release --bin bench`): debug
//! timings mean nothing. Nothing here asserts on times.

#[path = "bench/child.rs"]
mod child;
#[path = "bench/embree.rs"]
mod embree;
#[path = "bench/farm.rs"]
mod farm;
#[path = "bench/micro.rs"]
mod micro;
#[path = "bench/molecule.rs"]
mod molecule;
#[path = "bench/obj.rs"]
mod obj;
#[path = "bench/paint.rs"]
mod paint;
#[path = "bench/parse.rs"]
mod parse;
#[path = "bench/scale.rs"]
mod scale;
#[path = "bench/scenes.rs"]
mod scenes;
#[path = "bench/table.rs"]
mod table;
#[path = "bench/teapot.rs"]
mod teapot;
#[path = "bench/writer.rs"]
mod writer;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

use clap::{Arg, ArgAction, ArgMatches, value_parser};

use child::Measured;
use table::Row;

const CRATE_ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn cli() -> clap::Command {
    clap::Command::new("bench")
        .about("Renders the benchmark scenes and times the intersection kernels")
        .arg(
            Arg::new("scene")
                .long("scene")
                .value_name("NAME")
                .value_delimiter(',')
                .action(ArgAction::Append)
                .help(format!(
                    "Scenes to run (default: all but {}): {}",
                    scenes::OPT_IN.join(", "),
                    scenes::NAMES.join(", ")
                )),
        )
        .arg(
            Arg::new("threads")
                .long("threads")
                .value_name("LIST")
                .value_delimiter(',')
                .value_parser(value_parser!(u32).range(1..=1024))
                .help("Thread counts, comma-separated [default: 1,2]"),
        )
        .arg(
            Arg::new("size")
                .long("size")
                .value_name("N")
                .value_parser(value_parser!(u32).range(1..=16384))
                .help("Render every scene at N x N (default: 512 for SPD scenes, 256 for the flat lists)"),
        )
        .arg(
            Arg::new("repeat")
                .long("repeat")
                .value_name("N")
                .value_parser(value_parser!(u32).range(1..=100))
                .default_value("1")
                .help("Run each render N times and keep the fastest (for busy machines)"),
        )
        .arg(
            Arg::new("out")
                .long("out")
                .value_name("DIR")
                .value_parser(value_parser!(PathBuf))
                .help("Where the .ray files and pictures go [default: target/bench]"),
        )
        .arg(
            Arg::new("raypaint")
                .long("raypaint")
                .action(ArgAction::SetTrue)
                .conflicts_with("micro-only")
                .help("Compare raypaint with rayshade on the scenes: time to the first and the final picture, and the overhead"),
        )
        .arg(
            Arg::new("obj")
                .long("obj")
                .action(ArgAction::SetTrue)
                .conflicts_with_all(["scene", "raypaint", "micro-only", "threads", "size"])
                .help("Time the OBJ converter (obj2shade) on a generated mesh of a million triangles, and nothing else"),
        )
        .arg(
            Arg::new("parse")
                .long("parse")
                .action(ArgAction::SetTrue)
                .conflicts_with_all(["scene", "raypaint", "obj", "farm", "micro-only", "threads", "size"])
                .help("Time loading scene text on one core (a million triangles, a VMD-style molecule, each also with preprocessor directives), and nothing else; best of --repeat (default 5)"),
        )
        .arg(
            Arg::new("farm")
                .long("farm")
                .action(ArgAction::SetTrue)
                .conflicts_with_all(["raypaint", "micro-only", "scene", "threads"])
                .help("One frame on a local Slurm cluster as 1, 2 and 4 tiles (root and Slurm needed), and rayshade-merge on a 4096x4096 frame"),
        )
        .arg(
            Arg::new("scale")
                .long("scale")
                .action(ArgAction::SetTrue)
                .conflicts_with_all(["raypaint", "micro-only", "obj", "farm", "size"])
                .help("Parse, build and render the scale scenes (ten million triangles, a molecule of two million atoms; --scene picks one) at 512x512 on all cores, and nothing else"),
        )
        .arg(
            Arg::new("embree")
                .long("embree")
                .action(ArgAction::SetTrue)
                .conflicts_with_all(["raypaint", "micro-only", "obj", "farm", "scale", "scene", "size"])
                .help("Compare the ray rate with Embree 3's on the same rays (terrains of 32,768 and 524,288 triangles; needs libembree-dev, else skipped) on 1 thread and all, and nothing else"),
        )
        .arg(Arg::new("no-micro").long("no-micro").action(ArgAction::SetTrue).help("Skip the micro-benchmarks"))
        .arg(
            Arg::new("micro-only")
                .long("micro-only")
                .action(ArgAction::SetTrue)
                .conflicts_with_all(["no-micro", "scene"])
                .help("Run only the micro-benchmarks"),
        )
        .arg(
            Arg::new("micro-scale")
                .long("micro-scale")
                .value_name("X")
                .value_parser(value_parser!(f64))
                .default_value("1")
                .help("Work of the micro-benchmarks, in millions of operations per kernel (x4 for primitives)"),
        )
        .arg(
            Arg::new("run-one")
                .long("run-one")
                .value_name("FILE")
                .value_parser(value_parser!(PathBuf))
                .hide(true)
                .requires("png"),
        )
        .arg(Arg::new("png").long("png").value_name("FILE").value_parser(value_parser!(PathBuf)).hide(true))
}

fn main() -> ExitCode {
    rayshade::memory::return_large_blocks();
    let m = cli().get_matches();
    let given_threads: Option<Vec<usize>> = m
        .get_many::<u32>("threads")
        .map(|t| t.map(|&n| n as usize).collect());
    let threads = given_threads.clone().unwrap_or_else(|| vec![1, 2]);

    if let Some(scene) = m.get_one::<PathBuf>("run-one") {
        let png = m.get_one::<PathBuf>("png").expect("required by clap");
        return match child::run_one(scene, threads[0], png) {
            Ok(r) => {
                println!("{}", r.to_line());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("bench: {}: {e}", scene.display());
                ExitCode::FAILURE
            }
        };
    }

    if m.get_flag("obj") {
        if cfg!(debug_assertions) {
            eprintln!("bench: warning: a debug build; build with --release for meaningful numbers");
        }
        let repeat = *m.get_one::<u32>("repeat").expect("has a default");
        return match obj::run(repeat) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("bench: --obj: {e}");
                ExitCode::FAILURE
            }
        };
    }

    if m.get_flag("parse") {
        return run_parse(&m);
    }

    if m.get_flag("farm") {
        let out = m
            .get_one::<PathBuf>("out")
            .cloned()
            .unwrap_or_else(|| Path::new(CRATE_ROOT).join("target/bench"));
        let size = m.get_one::<u32>("size").copied().unwrap_or(800);
        let repeat = *m.get_one::<u32>("repeat").expect("has a default");
        return match farm::run(Path::new(CRATE_ROOT), &out, size, repeat) {
            Ok(true) => ExitCode::SUCCESS,
            Ok(false) => ExitCode::FAILURE,
            Err(e) => {
                eprintln!("bench: {e}");
                ExitCode::from(2)
            }
        };
    }
    if m.get_flag("scale") || m.get_flag("embree") {
        if cfg!(debug_assertions) {
            eprintln!("bench: warning: a debug build; build with --release for meaningful numbers");
        }
        let out = m
            .get_one::<PathBuf>("out")
            .cloned()
            .unwrap_or_else(|| Path::new(CRATE_ROOT).join("target/bench"));
        let all = std::thread::available_parallelism().map_or(1, |n| n.get());
        let result = std::env::current_exe()
            .map_err(|e| format!("cannot find this program: {e}"))
            .and_then(|exe| {
                if m.get_flag("scale") {
                    let only: Vec<String> = m
                        .get_many::<String>("scene")
                        .map(|n| n.cloned().collect())
                        .unwrap_or_default();
                    let threads = given_threads.unwrap_or_else(|| vec![all]);
                    scale::run(&out, &exe, &threads, &only)
                } else {
                    let mut threads = given_threads.unwrap_or_else(|| vec![1, all]);
                    threads.dedup();
                    let repeat = *m.get_one::<u32>("repeat").expect("has a default");
                    std::fs::create_dir_all(&out)
                        .map_err(|e| format!("cannot create {}: {e}", out.display()))?;
                    embree::run(Path::new(CRATE_ROOT), &out, &exe, &threads, repeat)
                }
            });
        return match result {
            Ok(true) => ExitCode::SUCCESS,
            Ok(false) => ExitCode::FAILURE,
            Err(e) => {
                eprintln!("bench: {e}");
                ExitCode::from(2)
            }
        };
    }
    let micro_scale = *m.get_one::<f64>("micro-scale").expect("has a default");
    if !(micro_scale > 0.0 && micro_scale.is_finite()) {
        eprintln!("bench: --micro-scale must be a positive number");
        return ExitCode::from(2);
    }
    let mut ok = true;
    if !m.get_flag("micro-only") {
        match run_scenes(&m, &threads) {
            Ok(all_ok) => ok &= all_ok,
            Err(e) => {
                eprintln!("bench: {e}");
                return ExitCode::from(2);
            }
        }
    }
    if !m.get_flag("no-micro") {
        if cfg!(debug_assertions) {
            eprintln!("bench: warning: a debug build; build with --release for meaningful numbers");
        }
        micro::print(&micro::run(micro_scale));
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// `bench --parse`: five runs unless `--repeat` says otherwise.
fn run_parse(m: &ArgMatches) -> ExitCode {
    if cfg!(debug_assertions) {
        eprintln!("bench: warning: a debug build; build with --release for meaningful numbers");
    }
    let repeat = match m.value_source("repeat") {
        Some(clap::parser::ValueSource::DefaultValue) | None => 5,
        Some(_) => *m.get_one::<u32>("repeat").expect("has a default"),
    };
    let out = m
        .get_one::<PathBuf>("out")
        .cloned()
        .unwrap_or_else(|| Path::new(CRATE_ROOT).join("target/bench"));
    match parse::run(&out, repeat, 200_000) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bench: --parse: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Generates, writes and renders the selected scenes. Returns whether every
/// render succeeded.
/// raypaint against rayshade, one line a scene.
fn paint_table(
    generated: &[(&str, PathBuf, usize)],
    out: &Path,
    repeat: u32,
) -> Result<bool, String> {
    println!(
        "{:<12} {:>10} {:>14} {:>14} {:>9}  same picture",
        "scene", "rayshade s", "first shown s", "raypaint s", "overhead"
    );
    let mut all_same = true;
    for (name, path, _) in generated {
        let t = paint::measure(path, out, repeat)?;
        all_same &= t.same_picture;
        println!(
            "{:<12} {:>10.3} {:>14.3} {:>14.3} {:>8.1}%  {}",
            name,
            t.rayshade,
            t.first_picture,
            t.final_picture,
            t.overhead(),
            if t.same_picture { "yes" } else { "NO" }
        );
    }
    Ok(all_same)
}

fn run_scenes(m: &ArgMatches, threads: &[usize]) -> Result<bool, String> {
    let names: Vec<String> = match m.get_many::<String>("scene") {
        Some(n) => n.cloned().collect(),
        None => scenes::NAMES
            .iter()
            .filter(|n| !scenes::OPT_IN.contains(n))
            .map(|s| s.to_string())
            .collect(),
    };
    let out = m
        .get_one::<PathBuf>("out")
        .cloned()
        .unwrap_or_else(|| Path::new(CRATE_ROOT).join("target/bench"));
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
    let size = m.get_one::<u32>("size").copied();
    let repeat = *m.get_one::<u32>("repeat").expect("has a default");

    let mut generated = Vec::new();
    for name in &names {
        let g = scenes::generate(name, size).ok_or_else(|| {
            format!(
                "unknown scene `{name}` (known: {})",
                scenes::NAMES.join(", ")
            )
        })?;
        let path = out.join(format!("{}.ray", g.name));
        std::fs::write(&path, &g.text)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        generated.push((g.name, path, g.prims, g.res));
    }
    if cfg!(debug_assertions) {
        eprintln!("bench: warning: a debug build; build with --release for meaningful numbers");
    }
    let list: Vec<String> = generated
        .iter()
        .map(|(n, _, p, _)| format!("{n} ({p} prims)"))
        .collect();
    println!("scenes written to {}: {}", out.display(), list.join(", "));
    if m.get_flag("raypaint") {
        let scenes: Vec<_> = generated
            .iter()
            .map(|(n, p, c, _)| (*n, p.clone(), *c))
            .collect();
        return paint_table(&scenes, &out, repeat);
    }
    let baselines = baselines(&exe, &out, &generated, threads);
    table::print_header();
    let mut rows = Vec::new();
    let mut all_ok = true;
    for (name, path, _, res) in &generated {
        let mut first: Option<Measured> = None;
        for &n in threads {
            let png = out.join(format!("{name}-t{n}.png"));
            match fastest_of(repeat, || run_child(&exe, path, n, &png)) {
                Ok((measured, process)) => {
                    let row = Row {
                        scene: name.to_string(),
                        process,
                        base: first.clone(),
                        m: measured.clone(),
                        baseline_kb: baselines.get(&(*res, n)).copied(),
                    };
                    table::print_row(&row);
                    first.get_or_insert(measured);
                    rows.push(row);
                }
                Err(e) => {
                    all_ok = false;
                    println!("{name:<11} {n:>3} threads: FAILED: {e}");
                }
            }
        }
    }
    table::print_summary(&rows);
    Ok(all_ok)
}

/// Peak memory of the almost empty scene for each picture size and thread
/// count the scenes use, printed in one line.
fn baselines(
    exe: &Path,
    out: &Path,
    generated: &[(&str, PathBuf, usize, u32)],
    threads: &[usize],
) -> BTreeMap<(u32, usize), u64> {
    let mut kb = BTreeMap::new();
    for &(_, _, _, res) in generated {
        for &t in threads {
            if let std::collections::btree_map::Entry::Vacant(e) = kb.entry((res, t)) {
                match child::baseline_kb(exe, out, res, t) {
                    Ok(k) => {
                        e.insert(k);
                    }
                    Err(err) => eprintln!("bench: the empty scene's memory: {err}"),
                }
            }
        }
    }
    let list: Vec<String> = kb
        .iter()
        .map(|((res, t), k)| format!("{res}x{res} {t} thr {:.1} MB", *k as f64 / 1024.0))
        .collect();
    println!(
        "peak memory of an almost empty scene (one sphere): {}",
        list.join(", ")
    );
    kb
}

/// The run with the shortest total time of `n` runs; the first error stops.
fn fastest_of(
    n: u32,
    mut run: impl FnMut() -> Result<(Measured, f64), String>,
) -> Result<(Measured, f64), String> {
    let mut best = run()?;
    for _ in 1..n {
        let r = run()?;
        if r.0.total < best.0.total {
            best = r;
        }
    }
    Ok(best)
}

/// Runs `bench --run-one` on a scene; returns its measurements and the wall
/// time of the whole child process.
fn run_child(
    exe: &Path,
    scene: &Path,
    threads: usize,
    png: &Path,
) -> Result<(Measured, f64), String> {
    let start = Instant::now();
    let output = Command::new(exe)
        .arg("--run-one")
        .arg(scene)
        .arg("--threads")
        .arg(threads.to_string())
        .arg("--png")
        .arg(png)
        .output()
        .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
    let process = start.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&output.stderr);
    if !output.status.success() {
        let tail: Vec<&str> = stderr.lines().rev().take(5).collect();
        return Err(tail.into_iter().rev().collect::<Vec<_>>().join(" | "));
    }
    if !stderr.trim().is_empty() {
        eprint!("{stderr}");
    }
    let m = Measured::from_output(&String::from_utf8_lossy(&output.stdout))?;
    Ok((m, process))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_line() {
        let m = cli().try_get_matches_from([
            "bench",
            "--scene",
            "balls,tetra",
            "--threads",
            "1,2,4",
            "--size",
            "64",
        ]);
        let m = m.expect("valid");
        let scenes: Vec<&String> = m.get_many::<String>("scene").expect("given").collect();
        assert_eq!(scenes, ["balls", "tetra"]);
        let t: Vec<u32> = m
            .get_many::<u32>("threads")
            .expect("given")
            .copied()
            .collect();
        assert_eq!(t, [1, 2, 4]);
        assert!(
            cli()
                .try_get_matches_from(["bench", "--threads", "0"])
                .is_err()
        );
        assert!(
            cli()
                .try_get_matches_from(["bench", "--micro-only", "--no-micro"])
                .is_err()
        );
        assert!(
            cli()
                .try_get_matches_from(["bench", "--run-one", "x.ray"])
                .is_err()
        );
        assert!(
            cli()
                .try_get_matches_from(["bench", "--repeat", "0"])
                .is_err()
        );
        // The scale runs pick their scenes by name; the comparison with
        // Embree has its own.
        let m = cli()
            .try_get_matches_from(["bench", "--scale", "--scene", "molecule2m"])
            .expect("valid");
        assert!(m.get_flag("scale"));
        assert!(
            cli()
                .try_get_matches_from(["bench", "--embree", "--scene", "tetra"])
                .is_err()
        );
        assert!(
            cli()
                .try_get_matches_from(["bench", "--embree", "--scale"])
                .is_err()
        );
    }

    #[test]
    fn fastest_run_is_kept() {
        let totals = [0.5, 0.25, 0.75];
        let mut k = 0;
        let best = fastest_of(3, || {
            let m = Measured {
                total: totals[k],
                ..Measured::default()
            };
            k += 1;
            Ok((m, k as f64))
        });
        // The second run (total 0.25) wins; all three ran.
        assert_eq!(best.map(|b| b.1), Ok(2.0));
        assert_eq!(k, 3);
        assert!(fastest_of(2, || Err("boom".to_string())).is_err());
    }
}
