//! `bench --parse`: how fast scene text loads on one core.
//!
//! Four texts of the kinds exporters write: the million-triangle flat list
//! of `terrain1m`, a molecule as VMD's Rayshade exporter writes it (per
//! atom an `applysurf` line and a sphere, then an `applysurf` line, a
//! cylinder and the two discs that close it), and each of them again as
//! a person would write it with the preprocessor: the view in an
//! `#include`d file, `#define`s used on every line, `#if`/`#ifndef`
//! around parts. Both versions of a scene make the same objects.
//!
//! Each text is loaded with `load_scene` on a pool of one thread, from a
//! file in the page cache; the runs of the four interleave, and the
//! fastest of N is kept. Times printed:
//!
//! - `read`: reading the file and checking it is UTF-8, as the command does;
//! - `load`: `load_scene`, everything from the text to the scene (the
//!   preprocessor, lexing, parsing, building the primitives, and building
//!   the World's hierarchy);
//! - `build`: the hierarchy's part of `load` (`Parsed::build_time`);
//! - `cpp`: the preprocessor alone on the same text (skipped for text
//!   with nothing for it to do, as `load_scene` skips it);
//! - `lex`: the lexer alone over the text the parser reads;
//! - `parse`: `load - build - cpp`: lexing, parsing and the primitives;
//! - `cpu`: `load` as time on the CPU of its thread (from
//!   `/proc/thread-self/schedstat`): on a shared machine the clock also
//!   counts the time other programs had the core.
//!
//! MB/s are 10^6 bytes of the file (the included file not counted) per
//! second, of `read + load - build` ("text to objects") and of
//! `read + load` ("with the hierarchy").

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rayshade::lang::cpp::{self, CppOptions};
use rayshade::lang::diag::Location;
use rayshade::lang::lexer::{Lexer, Pos, SourceMap, Tok};
use rayshade::{LoadOptions, load_scene};

use crate::{molecule, scenes};

/// One scene text on disk, and what loading it must make.
struct Case {
    label: String,
    path: PathBuf,
    bytes: usize,
    prims: u64,
}

/// The fastest times of one case (seconds).
#[derive(Clone, Copy, Debug)]
struct Times {
    read: f64,
    load: f64,
    /// `load` in time on the CPU of its thread: what the clock says less
    /// the time other programs had the core (the machine is shared).
    load_cpu: f64,
    build: f64,
    cpp: Option<f64>,
    lex: f64,
}

impl Times {
    fn parse(&self) -> f64 {
        (self.load - self.build - self.cpp.unwrap_or(0.0)).max(0.0)
    }
    fn text_to_objects(&self) -> f64 {
        self.read + self.load - self.build
    }
    fn min(self, o: Times) -> Times {
        Times {
            read: self.read.min(o.read),
            load: self.load.min(o.load),
            load_cpu: self.load_cpu.min(o.load_cpu),
            build: self.build.min(o.build),
            cpp: match (self.cpp, o.cpp) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            },
            lex: self.lex.min(o.lex),
        }
    }
}

/// Positions only: the lexer alone never reports anything.
struct NoMap;
impl SourceMap for NoMap {
    fn location(&self, pos: Pos) -> Location {
        Location {
            file: "-".into(),
            line: pos.line,
            col: pos.col,
            len: pos.len,
            text: None,
        }
    }
}

/// The molecule of `molecule::text` split after its header (the view,
/// lights and background, then the objects); with `directives`, each
/// distinct `applysurf` line is a macro, the spheres use a function-like
/// macro, and the objects sit in an `#if`.
fn molecule(atoms: usize, directives: bool) -> (String, String, usize) {
    let (text, objects) = molecule::text(atoms, 512);
    const START: &str = "/* Start object descriptions */\n";
    let first = text.find(START).map_or(0, |i| i + START.len());
    let (head, objs) = text.split_at(first);
    if !directives {
        return (head.to_string(), objs.to_string(), objects);
    }
    let mut surfaces: Vec<&str> = Vec::new();
    let mut lines = String::with_capacity(objs.len());
    for line in objs.lines() {
        if line.starts_with("applysurf ") {
            let k = surfaces.iter().position(|s| *s == line).unwrap_or_else(|| {
                surfaces.push(line);
                surfaces.len() - 1
            });
            let _ = writeln!(lines, "SURF_{k}");
        } else if let Some(args) = line.strip_prefix("sphere ") {
            let _ = writeln!(
                lines,
                "ATOM({})",
                args.split(' ').collect::<Vec<_>>().join(", ")
            );
        } else {
            lines.push_str(line);
            lines.push('\n');
        }
    }
    let mut body = String::with_capacity(lines.len() + 4096);
    body.push_str("#ifndef VMD_RADIUS_SCALE\n#define VMD_RADIUS_SCALE 1\n#endif\n");
    for (k, s) in surfaces.iter().enumerate() {
        let _ = writeln!(body, "#define SURF_{k} {s}");
    }
    body.push_str("#define ATOM(r, x, y, z) sphere r x y z\n#if VMD_RADIUS_SCALE > 0\n");
    body.push_str(&lines);
    body.push_str("#endif\n");
    (head.to_string(), body, objects)
}

/// The terrain's text split after its surface (the view, lights and the
/// surface, then the triangles); with `directives`, the triangles use a
/// macro and sit in an `#if`.
fn terrain(directives: bool) -> (String, String, usize) {
    let (text, prims) = scenes::terrain(256, 708, 707);
    let first = text.find("\ntriangle ").map_or(text.len(), |i| i + 1);
    let (head, tris) = text.split_at(first);
    if !directives {
        return (head.to_string(), tris.to_string(), prims);
    }
    let mut body = String::with_capacity(tris.len());
    body.push_str(
        "#ifndef DETAIL\n#define DETAIL 1\n#endif\n#define TRI triangle rock\n#if DETAIL >= 1\n",
    );
    for line in tris.lines() {
        match line.strip_prefix("triangle rock ") {
            Some(rest) => {
                body.push_str("TRI ");
                body.push_str(rest);
            }
            None => body.push_str(line),
        }
        body.push('\n');
    }
    body.push_str("#endif\n");
    (head.to_string(), body, prims)
}

/// Makes a scene's header, body and primitive count, plain or with
/// preprocessor directives.
type SceneText<'a> = dyn Fn(bool) -> (String, String, usize) + 'a;

/// Writes the cases under `dir`: each scene plain (header and body in one
/// file) and with directives (the header `#include`d).
fn write_cases(dir: &Path, atoms: usize) -> Result<Vec<Case>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let write = |name: &str, text: &str| -> Result<PathBuf, String> {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        Ok(path)
    };
    let mut cases = Vec::new();
    let scenes: [(&str, &SceneText<'_>); 2] = [
        ("terrain1m", &terrain),
        ("molecule", &|d| molecule(atoms, d)),
    ];
    for (name, make) in scenes {
        let (head, body, prims) = make(false);
        let plain = format!("{head}{body}");
        let path = write(&format!("{name}.ray"), &plain)?;
        cases.push(Case {
            label: format!("{name} plain"),
            path,
            bytes: plain.len(),
            prims: prims as u64,
        });
        let (head, body, _) = make(true);
        let header = format!("{name}-view.h");
        write(
            &header,
            &format!("#ifndef VIEW_H\n#define VIEW_H\n{head}#endif\n"),
        )?;
        let text =
            format!("/* {name}, written with the preprocessor */\n#include \"{header}\"\n{body}");
        let path = write(&format!("{name}-cpp.ray"), &text)?;
        cases.push(Case {
            label: format!("{name} cpp"),
            path,
            bytes: text.len(),
            prims: prims as u64,
        });
    }
    Ok(cases)
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

/// Time the calling thread has spent on a CPU, in seconds, if Linux says
/// (`/proc/thread-self/schedstat`, nanoseconds).
fn thread_cpu() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 / 1e9)
}

/// `case`'s file name and text, read and decoded as the command does.
fn read_case(case: &Case) -> Result<(String, String), String> {
    let name = case.path.to_string_lossy().into_owned();
    let bytes = rayshade::fileio::read_bounded(&case.path, 4 << 30)
        .map_err(|e| format!("cannot read {name}: {e}"))?;
    let (text, _) = cpp::decode_lossy_owned(&name, bytes);
    Ok((name, text))
}

/// Whether `case` loaded (`parsed`) into the primitives it was written with.
fn check_prims(case: &Case, parsed: &rayshade::lang::parser::Parsed) -> Result<(), String> {
    let prims = parsed.scene.world.prim_count();
    if prims != case.prims {
        return Err(format!(
            "{}: {prims} primitives, {} expected",
            case.label, case.prims
        ));
    }
    Ok(())
}

/// One timed load of `case` on `pool`: the seconds from reading the file
/// to its objects, the hierarchy's build left out (as `text_to_objects`).
fn measure_wall(case: &Case, pool: &rayon::ThreadPool) -> Result<f64, String> {
    let start = Instant::now();
    let (name, text) = read_case(case)?;
    let parsed = pool.install(|| load_scene(&name, &text, &LoadOptions::default()));
    let wall = secs(start.elapsed());
    let parsed = parsed.map_err(|d| d.to_string())?;
    check_prims(case, &parsed)?;
    Ok(wall - secs(parsed.build_time))
}

/// One timed run of every measurement of `case`.
fn measure(case: &Case, pool: &rayon::ThreadPool) -> Result<Times, String> {
    let start = Instant::now();
    let (name, text) = read_case(case)?;
    let read = secs(start.elapsed());

    let (parsed, load, load_cpu) = pool.install(|| {
        let cpu = thread_cpu();
        let start = Instant::now();
        let parsed = load_scene(&name, &text, &LoadOptions::default());
        let load = secs(start.elapsed());
        let load_cpu = match (cpu, thread_cpu()) {
            (Some(a), Some(b)) => b - a,
            _ => load,
        };
        (parsed, load, load_cpu)
    });
    let parsed = parsed.map_err(|d| d.to_string())?;
    let build = secs(parsed.build_time);
    check_prims(case, &parsed)?;
    // Freed outside the clock, as the command never frees it.
    drop(parsed);

    let (cpp, lex) = pool.install(|| -> Result<(Option<f64>, f64), String> {
        let plain = !(text.contains('#') || text.contains("//") || text.contains("__"));
        let (cpp, pre) = if plain {
            (None, None)
        } else {
            let start = Instant::now();
            let (pre, _) =
                cpp::preprocess(&name, &text, &CppOptions::default()).map_err(|d| d.to_string())?;
            (Some(secs(start.elapsed())), Some(pre))
        };
        let lexed = pre.as_ref().map_or(text.as_str(), |p| p.text.as_str());
        let start = Instant::now();
        let mut lexer = Lexer::new(lexed, &NoMap);
        let mut count = 0u64;
        loop {
            let t = lexer.next_token().map_err(|d| d.to_string())?;
            if t.tok == Tok::Eof {
                break;
            }
            count += 1;
        }
        std::hint::black_box(count);
        Ok((cpp, secs(start.elapsed())))
    })?;
    Ok(Times {
        read,
        load,
        load_cpu,
        build,
        cpp,
        lex,
    })
}

fn mbps(bytes: usize, s: f64) -> f64 {
    bytes as f64 / 1e6 / s
}

/// Generates the texts, times them `repeat` times, interleaved, and
/// prints the fastest of each.
pub fn run(out: &Path, repeat: u32, atoms: usize) -> Result<(), String> {
    let dir = out.join("parse");
    let cases = write_cases(&dir, atoms)?;
    let pool_of = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| format!("cannot start a thread: {e}"))
    };
    let (pool, pool2) = (pool_of(1)?, pool_of(2)?);
    println!(
        "parse: {} runs each, interleaved, one thread (and two, below); texts in {}",
        repeat,
        dir.display()
    );
    let mut best: Vec<Option<Times>> = vec![None; cases.len()];
    let mut best2: Vec<Option<f64>> = vec![None; cases.len()];
    for _ in 0..repeat {
        for ((case, b), b2) in cases.iter().zip(&mut best).zip(&mut best2) {
            let t = measure(case, &pool)?;
            *b = Some(b.map_or(t, |b| b.min(t)));
            let t2 = measure_wall(case, &pool2)?;
            *b2 = Some(b2.map_or(t2, |b| b.min(t2)));
        }
    }
    println!(
        "{:<16} {:>6} {:>8} {:>6} {:>6} {:>6} {:>7} {:>7} {:>6} {:>6} {:>10} {:>10}",
        "text",
        "MB",
        "objects",
        "read s",
        "cpp s",
        "lex s",
        "parse s",
        "build s",
        "load s",
        "cpu s",
        "MB/s objs",
        "MB/s +bvh"
    );
    for (case, t) in cases.iter().zip(&best) {
        let t = t.expect("every case ran");
        println!(
            "{:<16} {:>6.1} {:>8} {:>6.3} {:>6} {:>6.3} {:>7.3} {:>7.3} {:>6.3} {:>6.3} {:>10.1} {:>10.1}",
            case.label,
            case.bytes as f64 / 1e6,
            case.prims,
            t.read,
            t.cpp.map_or("-".to_string(), |c| format!("{c:.3}")),
            t.lex,
            t.parse(),
            t.build,
            t.load,
            t.load_cpu,
            mbps(case.bytes, t.text_to_objects()),
            mbps(case.bytes, t.read + t.load),
        );
    }
    println!(
        "on a pool of two threads (wall clock; a long run of plain primitives is parsed in chunks on both):"
    );
    for ((case, t), t2) in cases.iter().zip(&best).zip(&best2) {
        let (t, t2) = (t.expect("every case ran"), t2.expect("every case ran"));
        println!(
            "{:<16} text to objects {:>6.3} s, {:>6.1} MB/s ({:.2}x one thread)",
            case.label,
            t2,
            mbps(case.bytes, t2),
            t.text_to_objects() / t2
        );
    }
    for pair in cases.chunks(2).zip(best.chunks(2)) {
        let ([plain, directives], [Some(a), Some(b)]) = pair else {
            continue;
        };
        let scene = plain.label.split(' ').next().unwrap_or("");
        println!(
            "{scene}: with directives / plain, text to objects: {:.2}x ({} vs {} bytes)",
            b.text_to_objects() / a.text_to_objects(),
            directives.bytes,
            plain.bytes
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both versions of each scene load, to the same primitives.
    #[test]
    fn plain_and_directive_texts_make_the_same_objects() {
        let dir = std::env::temp_dir().join(format!("rayshade-bench-parse-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for directives in [false, true] {
            let (head, body, prims) = molecule(50, directives);
            let header = dir.join("molecule-view.h");
            std::fs::write(&header, &head).unwrap();
            let text = if directives {
                format!("#include \"molecule-view.h\"\n{body}")
            } else {
                format!("{head}{body}")
            };
            let name = dir.join("m.ray");
            let parsed = load_scene(&name.to_string_lossy(), &text, &LoadOptions::default())
                .unwrap_or_else(|d| panic!("{d}"));
            assert!(parsed.warnings.is_empty(), "{:?}", parsed.warnings);
            assert_eq!(parsed.scene.world.prim_count(), prims as u64);
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
