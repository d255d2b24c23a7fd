//! The `rayshade-merge` command: tile files (`rayshade --tile I/N`)
//! assembled into their frames, byte for byte the pictures one `rayshade`
//! process writes. All the work is in the library (`job::merge`).

#[allow(dead_code)]
#[path = "../cli.rs"]
mod cli;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Arg, ArgAction, Command, value_parser};
use rayshade::Renderer;
use rayshade::image::Format;
use rayshade::job::JobSettings;
use rayshade::job::merge::{MergeError, MergeRequest, Plan, plan, rendering_command};
use rayshade::job::run::{scene_hash, settings_hash};
use rayshade::job::tile::TileInfo;
use rayshade::lang::parser::Parsed;
use rayshade::load::load_scene_owned;

use cli::{EXIT_OUTPUT_ERROR, EXIT_SCENE_ERROR, EXIT_USAGE, MAX_SCENE_BYTES};

fn command() -> Command {
    Command::new("rayshade-merge")
        .about(
            "Merge the tiles `rayshade --tile I/N` wrote into their frames: the same bytes as \
             one rayshade process writes for the whole frame.",
        )
        .version(env!("CARGO_PKG_VERSION"))
        .arg(
            Arg::new("tiles")
                .value_name("TILE")
                .num_args(1..)
                .required(true)
                .value_parser(value_parser!(PathBuf))
                .help("Tile files, or folders whose *.rstile files are all merged"),
        )
        .arg(Arg::new("output").short('O').value_name("FILE").help(
            "The picture (numbered per frame as rayshade numbers them; `-` is standard \
                     output) [default: the name the tiles were rendered for]",
        ))
        .arg(
            Arg::new("format")
                .long("format")
                .value_name("FORMAT")
                .help("Image format: png, ppm, mtv, rle, exr (default: from the file name)"),
        )
        .arg(
            Arg::new("frames")
                .long("frames")
                .value_name("A-B")
                .help("Merge only these frames (default: every frame of the run, all required)"),
        )
        .arg(
            Arg::new("threads")
                .long("threads")
                .value_name("N")
                .value_parser(value_parser!(usize))
                .help("Number of threads (default: all cores)"),
        )
        .arg(
            Arg::new("quiet")
                .short('q')
                .action(ArgAction::SetTrue)
                .help("Say nothing unless something fails"),
        )
        .arg(
            Arg::new("verbose")
                .short('v')
                .action(ArgAction::SetTrue)
                .help("Say what each frame is made of, and the tiles' statistics"),
        )
}

/// `A` or `A-B`.
fn frame_range(text: &str) -> Result<std::ops::RangeInclusive<i32>, String> {
    let bad = || format!("--frames takes A or A-B (frame numbers), not `{text}`");
    let (a, b) = text.split_once('-').unwrap_or((text, text));
    let a: i32 = a.trim().parse().map_err(|_| bad())?;
    let b: i32 = b.trim().parse().map_err(|_| bad())?;
    if a > b {
        return Err(bad());
    }
    Ok(a..=b)
}

fn main() -> ExitCode {
    rayshade::memory::return_large_blocks();
    let m = match command().try_get_matches() {
        Ok(m) => m,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("bad command line");
            eprintln!("rayshade-merge: {}", first.trim_start_matches("error: "));
            eprintln!("Try `rayshade-merge -h` for the list of options.");
            return ExitCode::from(EXIT_USAGE);
        }
    };
    let usage = |message: String| {
        eprintln!("rayshade-merge: {message}");
        ExitCode::from(EXIT_USAGE)
    };
    let format = match m.get_one::<String>("format") {
        Some(f) => match Format::from_name(f) {
            Some(f) => Some(f),
            None => {
                return usage(format!(
                    "unknown image format `{f}` (png, ppm, mtv, rle, exr)"
                ));
            }
        },
        None => None,
    };
    let frames = match m.get_one::<String>("frames").map(|f| frame_range(f)) {
        Some(Ok(r)) => Some(r),
        Some(Err(e)) => return usage(e),
        None => None,
    };
    let request = MergeRequest {
        inputs: m
            .get_many::<PathBuf>("tiles")
            .map(|t| t.cloned().collect())
            .unwrap_or_default(),
        output: m.get_one::<String>("output").cloned(),
        format,
        frames,
    };
    let pool = match cli::thread_pool(m.get_one::<usize>("threads").copied()) {
        Ok(p) => p,
        Err(e) => return usage(e),
    };
    let (quiet, verbose) = (m.get_flag("quiet"), m.get_flag("verbose"));
    match merge(&request, &pool, quiet, verbose) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Merge(e)) => {
            eprintln!("rayshade-merge: {e}");
            ExitCode::from(match e {
                MergeError::Frames { .. } | MergeError::Output(_) => EXIT_USAGE,
                MergeError::Write(_) => EXIT_OUTPUT_ERROR,
                // The tiles could not be read, or do not make the frames.
                _ => EXIT_SCENE_ERROR,
            })
        }
        Err(Failure::Scene(message)) => {
            eprintln!("rayshade-merge: {message}");
            ExitCode::from(EXIT_SCENE_ERROR)
        }
    }
}

enum Failure {
    Merge(MergeError),
    /// The scene a frame's refinement goes on with could not be had.
    Scene(String),
}

impl From<MergeError> for Failure {
    fn from(e: MergeError) -> Failure {
        Failure::Merge(e)
    }
}

/// The scene the tiles were rendered from, loaded again as their command
/// loaded it (in its folder), to go on with a frame's refinement.
struct Scene {
    parsed: Parsed,
    settings: JobSettings,
}

fn load_tiles_scene(info: &TileInfo) -> Result<Scene, String> {
    let command = rendering_command(&info.command);
    let opts = match cli::parse(&command) {
        Ok(cli::Parse::Run(o)) => o,
        _ => {
            return Err(format!(
                "cannot read the tiles' command again: {}",
                command.join(" ")
            ));
        }
    };
    std::env::set_current_dir(&info.folder)
        .map_err(|e| format!("cannot go to the tiles' folder {}: {e}", info.folder))?;
    let Some(file) = opts.input.clone() else {
        return Err("the tiles' scene came from standard input, which cannot be read again".into());
    };
    let bytes = rayshade::fileio::read_bounded(std::path::Path::new(&file), MAX_SCENE_BYTES)
        .map_err(|e| format!("cannot read {file} (in {}): {e}", info.folder))?;
    let (text, _) = rayshade::lang::cpp::decode_lossy_owned(&file, bytes);
    let never = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let loaded = load_scene_owned(
        &file,
        text,
        &opts.load_options(rayshade::cancel::Cancel::new(never)),
    )
    .map_err(|d| d.to_string())?;
    let parsed = loaded.parsed;
    let settings = JobSettings::resolve(&parsed.scene.settings, &opts.job, &mut |_| {})
        .map_err(|e| e.to_string())?;
    let changed = if scene_hash(loaded.text_hash, &parsed) != info.scene_hash {
        Some("the scene or a file it reads")
    } else if settings_hash(&settings.render) != info.settings_hash {
        Some("the settings its command gives")
    } else {
        None
    };
    if let Some(what) = changed {
        return Err(format!(
            "{what} changed since the tiles were rendered ({file} in {}): render the tiles again",
            info.folder
        ));
    }
    Ok(Scene { parsed, settings })
}

/// Writes the plan's frames, going on with the refinement of those whose
/// tiles did not end it.
fn write_frames(
    plan: &mut Plan,
    pool: &rayon::ThreadPool,
    quiet: bool,
    verbose: bool,
) -> Result<rayshade::job::merge::MergeSummary, Failure> {
    let written = |plan: &Plan, frame| match plan.frame_file(frame) {
        Some(p) => p.display().to_string(),
        None => "standard output".to_string(),
    };
    let Some((info, frames)) = plan.continues() else {
        return Ok(pool.install(|| {
            plan.write(None, &mut |frame| {
                if verbose {
                    eprintln!(
                        "rayshade-merge: frame {frame}: wrote {}",
                        written(plan, frame)
                    );
                }
            })
        })?);
    };
    let info = info.clone();
    if !quiet {
        for (frame, level) in &frames {
            eprintln!(
                "rayshade-merge: frame {frame}: its refinement may go on past pass {level}, \
                 where the tiles' margins leave it: going on from there with {}",
                info.scene
            );
        }
    }
    // The tiles' and pictures' names were given from here.
    plan.make_paths_absolute();
    let scene = load_tiles_scene(&info).map_err(Failure::Scene)?;
    let renderer = Renderer::new(&scene.parsed.scene, &scene.settings.render)
        .map_err(|e| Failure::Scene(e.to_string()))?;
    let never = std::sync::atomic::AtomicBool::new(false);
    let go_on =
        |frame: i32, ck| match renderer.render_frame_resumable(frame, &|_| {}, &never, Some(ck)) {
            Ok(done) => done,
            Err(_) => unreachable!("a render that is never cancelled completes"),
        };
    let plan = &*plan;
    Ok(pool.install(|| {
        plan.write(Some(&go_on), &mut |frame| {
            if verbose {
                eprintln!(
                    "rayshade-merge: frame {frame}: wrote {}",
                    written(plan, frame)
                );
            }
        })
    })?)
}

fn merge(
    request: &MergeRequest,
    pool: &rayon::ThreadPool,
    quiet: bool,
    verbose: bool,
) -> Result<(), Failure> {
    let started = Instant::now();
    let mut plan = plan(request)?;
    let summary = write_frames(&mut plan, pool, quiet, verbose)?;
    let written = |frame| match plan.frame_file(frame) {
        Some(p) => p.display().to_string(),
        None => "standard output".to_string(),
    };
    let frames: Vec<i32> = plan.frames().collect();
    let s = &summary.stats.shade;
    let rays = s.eye_rays + s.shadow_rays + s.reflect_rays + s.refract_rays;
    if verbose {
        // The tiles' own work, margins included; the supersampled pixels
        // are the frames'.
        eprintln!(
            "Eye rays:\t\t\t{}\nShadow rays:\t\t\t{}\nReflected rays:\t\t\t{}\n\
             Refracted rays:\t\t\t{}\nTotal rays:\t\t\t{rays}\nSupersampled pixels:\t\t{}",
            s.eye_rays, s.shadow_rays, s.reflect_rays, s.refract_rays, summary.stats.supersampled
        );
    }
    if !quiet {
        let what = match (frames.first(), frames.last()) {
            (Some(&a), Some(&b)) if a != b && !plan.output().1.holds_animation() => {
                format!("{} ... {}", written(a), written(b))
            }
            (Some(&a), _) => written(a),
            _ => String::new(),
        };
        let (w, h) = plan.size();
        let n = frames.len();
        let count = if n == 1 {
            String::new()
        } else {
            format!(", {n} frames")
        };
        let refined = if summary.continued > 0 {
            format!(", refining {:.2} s", summary.refine.as_secs_f64())
        } else {
            String::new()
        };
        eprintln!(
            "rayshade-merge: wrote {what} ({w}x{h}{count}) from {} tiles in {:.2} s \
             (reading {:.2} s{refined}, writing {:.2} s); {} rays traced",
            summary.tiles,
            started.elapsed().as_secs_f64(),
            summary.read.as_secs_f64(),
            summary.write.as_secs_f64(),
            cli::si(rays as f64)
        );
    }
    Ok(())
}
