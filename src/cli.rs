//! Command-line definition and the text the command prints.
//!
//! The short options are rayshade 4.0's, with its arguments and its habit of
//! toggling a setting each time a flag is given; the long ones are new.

use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::Instant;

use clap::{Arg, ArgAction, Command, value_parser};
use indicatif::{ProgressBar, ProgressState, ProgressStyle};
use rayshade::image::{Format, frame_path};
use rayshade::job::tile::{TileSpec, tile_path};
use rayshade::job::{CommandLine, Event, JobSettings};
use rayshade::lang::cpp::{CppOptions, parse_cpp_args};
use rayshade::lang::parser::ParseOptions;
use rayshade::math::{Color, rgb};
use rayshade::render::RenderStats;
use rayshade::render::settings::{Overrides, RenderSettings, Stereo};
use rayshade::{InputFormat, Preprocessor, Scene};

pub struct Options {
    pub input: Option<String>,
    /// `--input`: the scene's language, else by its file name.
    pub input_format: Option<InputFormat>,
    pub job: CommandLine,
    pub parse: ParseOptions,
    pub preprocessor: Preprocessor,
    pub threads: Option<usize>,
}

/// Exit statuses of both commands (documented in the README).
pub const EXIT_SCENE_ERROR: u8 = 1;
pub const EXIT_USAGE: u8 = 2;
pub const EXIT_OUTPUT_ERROR: u8 = 3;
/// Stopped by Ctrl-C or SIGTERM (128 + SIGINT, as shells report it).
pub const EXIT_INTERRUPTED: u8 = 130;

/// Largest scene file read (generated scenes of millions of objects stay
/// far below it).
pub const MAX_SCENE_BYTES: u64 = 1 << 32;

/// The threads a render runs on (`--threads`, else one per core).
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        // Room for MAX_DEPTH levels of reflected and refracted rays.
        .stack_size(64 << 20)
        .build()
        .map_err(|e| format!("cannot start threads: {e}"))
}

/// The scene's warnings (unless quiet) and the values of its `print`
/// statements, on standard error, as `program` says them.
pub fn print_parse_messages(
    program: &str,
    opts: &Options,
    parsed: &rayshade::lang::parser::Parsed,
) {
    if !opts.job.quiet(&parsed.scene.settings) {
        for w in &parsed.warnings {
            eprintln!("{program}: {w}");
        }
    }
    for v in &parsed.prints {
        eprintln!("{v:.6}");
    }
}

impl Options {
    /// How the scene is preprocessed and parsed, stopping when `cancel`
    /// is set (an interrupt while loading ends an external preprocessor
    /// too).
    pub fn load_options(&self, cancel: rayshade::cancel::Cancel) -> rayshade::LoadOptions {
        let mut preprocessor = self.preprocessor.clone();
        if let Preprocessor::Builtin(c) | Preprocessor::External(_, c) = &mut preprocessor {
            c.cancel = cancel.clone();
        }
        rayshade::LoadOptions {
            preprocessor,
            parse: ParseOptions {
                cancel,
                ..self.parse.clone()
            },
            format: self.input_format,
        }
    }
}

pub enum Parse {
    Run(Box<Options>),
    Exit(u8),
}

fn command() -> Command {
    let flag = |id: &'static str, short: char, help: &'static str| {
        Arg::new(id)
            .short(short)
            .action(ArgAction::Count)
            .help(help)
    };
    let value = |id: &'static str, short: char, name: &'static str, help: &'static str| {
        Arg::new(id)
            .short(short)
            .value_name(name)
            .allow_negative_numbers(true)
            .help(help)
    };
    Command::new("rayshade")
        .about("Render scenes written in the Rayshade 4.0 language.")
        .version(env!("CARGO_PKG_VERSION"))
        .disable_version_flag(true)
        .override_usage("rayshade [OPTIONS] [SCENE]")
        .arg(
            Arg::new("input")
                .value_name("SCENE")
                .help("Scene file; standard input when it is `-` or not given"),
        )
        .arg(
            value("A", 'A', "frame", "Begin with the given frame number")
                .value_parser(value_parser!(i32)),
        )
        .arg(flag("a", 'a', "Toggle writing of the alpha channel"))
        .arg(
            Arg::new("C")
                .short('C')
                .value_name("cutoff")
                .help("Adaptive ray tree cutoff: one value or r g b")
                .value_parser(parse_color),
        )
        .arg(flag("c", 'c', "Continue an interrupted rendering"))
        .arg(value("D", 'D', "depth", "Maximum ray tree depth").value_parser(value_parser!(i32)))
        .arg(
            value("E", 'E', "eye_sep", "Eye separation for stereo pairs")
                .value_parser(value_parser!(f64)),
        )
        .arg(flag(
            "e",
            'e',
            "Write an exponential RLE file (accepted, written as ordinary RLE)",
        ))
        .arg(
            value("F", 'F', "freq", "Frequency of status reports, in lines")
                .value_parser(value_parser!(i32)),
        )
        .arg(flag("f", 'f', "Flip all triangle and polygon normals"))
        .arg(value("G", 'G', "gamma", "Gamma correction exponent").value_parser(value_parser!(f64)))
        .arg(flag("g", 'g', "Toggle the Gaussian pixel filter"))
        .arg(flag("j", 'j', "Toggle jittered sampling"))
        .arg(flag("l", 'l', "Render the image for the left eye"))
        .arg(flag("m", 'm', "Output the sample map in the alpha channel"))
        .arg(
            value("N", 'N', "number", "Render the given number of frames")
                .value_parser(value_parser!(i32)),
        )
        .arg(flag("n", 'n', "Toggle shadows off"))
        .arg(value(
            "O",
            'O',
            "outfile",
            "Output file name (format from the extension)",
        ))
        .arg(flag("o", 'o', "Toggle the effect of opacity on shadows"))
        .arg(
            value(
                "P",
                'P',
                "cpp-args",
                "Options for the C preprocessor (-D, -U, -I)",
            )
            .allow_hyphen_values(true),
        )
        .arg(flag(
            "p",
            'p',
            "Preview quality: no shadows, depth 0, one sample",
        ))
        .arg(flag("q", 'q', "Run quietly (no warnings, no progress)"))
        .arg(
            Arg::new("R")
                .short('R')
                .num_args(2)
                .value_names(["xres", "yres"])
                .value_parser(value_parser!(i32))
                .allow_negative_numbers(true)
                .help("Render at the given resolution"),
        )
        .arg(flag("r", 'r', "Render the image for the right eye"))
        .arg(
            value(
                "S",
                'S',
                "samples",
                "Maximum density of samples^2 samples per pixel",
            )
            .value_parser(value_parser!(i32)),
        )
        .arg(flag("s", 's', "Toggle shadow caching"))
        .arg(
            Arg::new("T")
                .short('T')
                .num_args(3)
                .value_names(["r", "g", "b"])
                .value_parser(value_parser!(f64))
                .allow_negative_numbers(true)
                .help("Contrast thresholds (0 - 1)"),
        )
        .arg(flag("u", 'u', "Toggle the C preprocessor off"))
        .arg(value(
            "V",
            'V',
            "filename",
            "Write verbose output to the file",
        ))
        .arg(
            Arg::new("v")
                .short('v')
                .action(ArgAction::SetTrue)
                .help("Verbose output"),
        )
        .arg(
            Arg::new("W")
                .short('W')
                .num_args(4)
                .value_names(["minx", "maxx", "miny", "maxy"])
                .value_parser(value_parser!(i32))
                .allow_negative_numbers(true)
                .help("Render a sub-window (pixels)"),
        )
        .arg(
            Arg::new("X")
                .short('X')
                .num_args(4)
                .value_names(["l", "r", "b", "t"])
                .value_parser(value_parser!(f64))
                .allow_negative_numbers(true)
                .help("Crop window (fractions)"),
        )
        .arg(
            Arg::new("threads")
                .long("threads")
                .value_name("N")
                .value_parser(value_parser!(usize))
                .help("Number of threads (default: all cores)"),
        )
        .arg(
            Arg::new("format").long("format").value_name("FORMAT").help(
                "Image format: png, ppm, mtv, rle, exr (default: from the file name, else png)",
            ),
        )
        .arg(
            Arg::new("input_format")
                .long("input")
                .value_name("FORMAT")
                .help("Scene language: ray, nff, rs3 (Rayshade 3.0, converted first); default: nff for a .nff file, else ray"),
        )
        .arg(
            Arg::new("cpp")
                .long("cpp")
                .value_name("PROGRAM")
                .help("Use an external C preprocessor instead of the built-in one"),
        )
        .arg(
            Arg::new("tile")
                .long("tile")
                .value_name("I/N")
                .value_parser(|s: &str| TileSpec::parse(s).map_err(|e| e.to_string()))
                .conflicts_with_all(["tiles", "task"])
                .help("Render tile I of N of each frame (a band of rows), for rayshade-merge"),
        )
        .arg(
            Arg::new("tiles")
                .long("tiles")
                .value_name("N")
                .value_parser(value_parser!(usize))
                .requires("task")
                .help("With --task: each frame is cut into N tiles, one task each"),
        )
        .arg(Arg::new("task").long("task").value_name("K").help(
            "Render only task K (from 0) of the run: frame K of -A/-N, or with --tiles \
                     tile K % N + 1 of frame K / N; `slurm` reads $SLURM_ARRAY_TASK_ID",
        ))
        .arg(
            Arg::new("tile-margin")
                .long("tile-margin")
                .value_name("ROWS")
                .value_parser(value_parser!(usize))
                .help("Rows rendered beyond each side of a tile, to keep it exact [default: 32]"),
        )
        .arg(
            Arg::new("continue-if-saved")
                .long("continue-if-saved")
                .action(ArgAction::SetTrue)
                .conflicts_with("c")
                .help("Continue an interrupted rendering if its state was saved, else start it"),
        )
        .arg(
            Arg::new("version")
                .long("version")
                .action(ArgAction::Version)
                .help("Print the version"),
        )
}

/// The variable in which Slurm gives an array job's task its number.
const SLURM_TASK: &str = "SLURM_ARRAY_TASK_ID";

/// `--task K`, or `--task slurm` for the array task Slurm runs.
fn task_number(text: &str) -> Result<u64, String> {
    let (value, from) = if text == "slurm" {
        match std::env::var(SLURM_TASK) {
            Ok(v) => (v, format!(" (from {SLURM_TASK})")),
            Err(_) => {
                return Err(format!(
                    "--task slurm: {SLURM_TASK} is not set (is this a task of an array job?)"
                ));
            }
        }
    } else {
        (text.to_string(), String::new())
    };
    value
        .trim()
        .parse()
        .map_err(|_| format!("--task needs a task number from 0, or `slurm`, not `{value}`{from}"))
}

/// The `-h` text. Rayshade's toggles may be given several times, which clap
/// marks with `...` after the flag; that reads as if the flag took values,
/// so the marks are blanked (keeping the columns aligned).
fn help_text() -> String {
    let help = command().render_help().to_string();
    help.lines()
        .map(|line| {
            let flag = line.trim_start();
            let indent = line.len() - flag.len();
            match flag.as_bytes() {
                [b'-', c, b'.', b'.', b'.', ..] if c.is_ascii_alphabetic() => {
                    format!("{}{}   {}\n", &line[..indent], &flag[..2], &flag[5..])
                }
                _ => format!("{line}\n"),
            }
        })
        .collect()
}

/// `-C` takes one value or three; clap sees it as one argument, so the
/// three-value form is joined before parsing.
fn join_cutoff(args: &[String]) -> Vec<String> {
    let mut out = Vec::with_capacity(args.len());
    let mut i = 0;
    let is_num = |s: Option<&String>| s.is_some_and(|s| s.parse::<f64>().is_ok());
    while i < args.len() {
        if args[i] == "-C"
            && is_num(args.get(i + 1))
            && is_num(args.get(i + 2))
            && is_num(args.get(i + 3))
        {
            out.push("-C".to_string());
            out.push(format!("{},{},{}", args[i + 1], args[i + 2], args[i + 3]));
            i += 4;
        } else {
            out.push(args[i].clone());
            i += 1;
        }
    }
    out
}

fn parse_color(s: &str) -> Result<Color, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(str::parse::<f64>).collect();
    let v = v.map_err(|e| e.to_string())?;
    if v.iter().any(|x| !x.is_finite()) {
        return Err("needs finite numbers".into());
    }
    match v.as_slice() {
        [g] => Ok(Color::gray(*g)),
        [r, g, b] => Ok(rgb(*r, *g, *b)),
        _ => Err("expected one value or three".into()),
    }
}

/// More threads than this is surely a typing error.
const MAX_THREADS: usize = 1024;

fn check_finite(opt: &str, v: Option<f64>) -> Result<(), String> {
    match v {
        Some(x) if !x.is_finite() => Err(format!("{opt} needs a finite number, not {x}")),
        _ => Ok(()),
    }
}

pub fn parse(args: &[String]) -> Result<Parse, String> {
    let m = match command().try_get_matches_from(join_cutoff(args)) {
        Ok(m) => m,
        Err(e) => {
            use clap::error::ErrorKind;
            match e.kind() {
                ErrorKind::DisplayHelp => {
                    print!("{}", help_text());
                    return Ok(Parse::Exit(0));
                }
                ErrorKind::DisplayVersion => {
                    let _ = e.print();
                    return Ok(Parse::Exit(0));
                }
                _ => {}
            }
            // Only clap's first line: its tips and usage would make a
            // second and third hint beside the one the caller prints.
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("bad command line");
            return Err(first.trim_start_matches("error: ").trim().to_string());
        }
    };
    let count = |id: &str| m.get_count(id) as u32;
    let mut ov = Overrides {
        start_frame: m.get_one::<i32>("A").copied(),
        cutoff: m.get_one::<Color>("C").copied(),
        maxdepth: m.get_one::<i32>("D").copied(),
        eyesep: m.get_one::<f64>("E").copied(),
        report_freq: m.get_one::<i32>("F").map(|f| (*f).max(1)),
        gamma: m.get_one::<f64>("G").copied(),
        gauss_toggles: count("g"),
        jitter_toggles: count("j"),
        frames: m.get_one::<i32>("N").copied(),
        no_shadow_toggles: count("n"),
        shadowtransp_toggles: count("o"),
        preview: count("p") > 0,
        samples: m.get_one::<i32>("S").map(|s| (*s).max(1)),
        cache_toggles: count("s"),
        ..Default::default()
    };
    check_finite("-G", ov.gamma)?;
    if ov.gamma.is_some_and(|g| g <= 0.0) {
        return Err("-G needs a positive gamma".into());
    }
    check_finite("-E", ov.eyesep)?;
    if ov.start_frame.is_some_and(|a| a < 0) {
        return Err("-A needs a frame number of 0 or more".into());
    }
    if let Some(mut r) = m.get_many::<i32>("R") {
        ov.resolution = Some((*r.next().unwrap_or(&0), *r.next().unwrap_or(&0)));
    }
    if let Some(t) = m.get_many::<f64>("T") {
        let t: Vec<f64> = t.copied().collect();
        if t.iter().any(|v| !v.is_finite()) {
            return Err("-T needs three finite numbers".into());
        }
        ov.contrast = Some(rgb(t[0], t[1], t[2]));
    }
    if let Some(w) = m.get_many::<i32>("W") {
        let w: Vec<i32> = w.copied().collect();
        ov.window = Some([w[0], w[1], w[2], w[3]]);
    }
    if let Some(x) = m.get_many::<f64>("X") {
        let x: Vec<f64> = x.copied().collect();
        if x.iter().any(|v| !v.is_finite()) {
            return Err("-X needs four finite numbers".into());
        }
        ov.crop = Some([x[0], x[1], x[2], x[3]]);
    }
    // The last of -l / -r wins, as in rayshade.
    let last_index = |id: &str| {
        if count(id) == 0 {
            None
        } else {
            m.indices_of(id).and_then(|i| i.max())
        }
    };
    let left = last_index("l");
    let right = last_index("r");
    ov.stereo = match (left, right) {
        (Some(l), Some(r)) => Some(if l > r { Stereo::Left } else { Stereo::Right }),
        (Some(_), None) => Some(Stereo::Left),
        (None, Some(_)) => Some(Stereo::Right),
        (None, None) => None,
    };
    let cpp_opts = match m.get_one::<String>("P") {
        Some(p) => parse_cpp_args(p).map_err(|e| format!("-P: {e}"))?,
        None => CppOptions::default(),
    };
    let preprocessor = if count("u") % 2 == 1 {
        Preprocessor::Off
    } else if let Some(prog) = m.get_one::<String>("cpp") {
        Preprocessor::External(prog.clone(), cpp_opts)
    } else {
        Preprocessor::Builtin(cpp_opts)
    };
    let format = match m.get_one::<String>("format") {
        Some(f) => Some(
            Format::from_name(f)
                .ok_or_else(|| format!("unknown image format `{f}` (png, ppm, mtv, rle, exr)"))?,
        ),
        None => None,
    };
    let input_format = match m.get_one::<String>("input_format") {
        Some(f) => Some(InputFormat::from_name(f).ok_or_else(|| {
            let names: Vec<&str> = InputFormat::ALL.iter().map(|f| f.name()).collect();
            format!("unknown scene language `{f}` ({})", names.join(", "))
        })?),
        None => None,
    };
    let report_file = m.get_one::<String>("V").cloned();
    if let Some(v) = &report_file
        && v.starts_with('-')
    {
        return Err(format!("-V needs a file name, not `{v}`"));
    }
    Ok(Parse::Run(Box::new(Options {
        input: m.get_one::<String>("input").filter(|f| *f != "-").cloned(),
        input_format,
        job: CommandLine {
            render: ov,
            output: m.get_one::<String>("O").cloned(),
            format,
            quiet: count("q") > 0,
            verbose: m.get_flag("v"),
            report_file,
            alpha_toggles: count("a"),
            samplemap: count("m") % 2 == 1,
            resume: count("c") > 0,
            resume_if_saved: m.get_flag("continue-if-saved"),
            tile: m.get_one::<TileSpec>("tile").copied(),
            tiles: m.get_one::<usize>("tiles").copied(),
            task: match m.get_one::<String>("task") {
                Some(t) => Some(task_number(t)?),
                None => None,
            },
            tile_margin: m.get_one::<usize>("tile-margin").copied(),
        },
        parse: ParseOptions {
            flip_normals: count("f") % 2 == 1,
            ..Default::default()
        },
        preprocessor,
        threads: match m.get_one::<usize>("threads").copied() {
            Some(n) if !(1..=MAX_THREADS).contains(&n) => {
                return Err(format!("--threads takes 1 to {MAX_THREADS}"));
            }
            t => t,
        },
    })))
}

/// The settings block of rayshade's verbose report.
pub fn settings_report(s: &RenderSettings, scene: &Scene) -> String {
    let mut out = String::new();
    if s.frames > 1 {
        out += &format!(
            "Rendering frames {} through {}.\n",
            s.start_frame,
            s.start_frame + s.frames - 1
        );
    } else {
        out += &format!("Rendering frame {}.\n", s.start_frame);
    }
    out += &format!("Screen resolution: {} x {}\n", s.xres, s.yres);
    out += &format!(
        "Image window: ({} - {}), ({} - {}).\n",
        s.minx, s.maxx, s.miny, s.maxy
    );
    if s.jitter {
        out += "Using jittered sampling, ";
    }
    let n = s.samples * s.samples;
    out += &format!(
        "Max sampling rate {n} {}/pixel.\n",
        if n == 1 { "sample" } else { "samples" }
    );
    out += &format!(
        "Maximum contrast: {} red, {} green, {} blue.\n",
        s.contrast.r, s.contrast.g, s.contrast.b
    );
    out += &format!(
        "Maximum ray depth: {}.  Cutoff thresh: {} {} {}.\n",
        s.maxdepth, s.cutoff.r, s.cutoff.g, s.cutoff.b
    );
    match s.stereo {
        Some(Stereo::Left) => out += "Rendering image for left eye.\n",
        Some(Stereo::Right) => out += "Rendering image for right eye.\n",
        None => {}
    }
    if s.no_shadows {
        out += "No shadows are rendered.\n";
    } else if s.shadowtransp {
        out += "Object opacity affects depth of shadowing.\n";
    }
    if !s.cache {
        out += "Shadow caching is disabled.\n";
    }
    out += &format!(
        "World: {} primitives, {} lights.",
        scene.world.prim_count(),
        scene.lights.len()
    );
    out
}

/// The statistics block of rayshade's report.
pub fn stats_report(t: &RenderStats, seconds: f64) -> String {
    let s = &t.shade;
    let total = s.eye_rays + s.shadow_rays + s.reflect_rays + s.refract_rays;
    let hit = s.hit_rays + s.shadow_hits;
    let pct = |a: u64, b: u64| {
        if b == 0 {
            0.0
        } else {
            100.0 * a as f64 / b as f64
        }
    };
    let mut out = String::new();
    out += &format!("Eye rays:\t\t\t{}\n", s.eye_rays);
    out += &format!("Shadow rays:\t\t\t{}\n", s.shadow_rays);
    out += &format!("Reflected rays:\t\t\t{}\n", s.reflect_rays);
    out += &format!("Refracted rays:\t\t\t{}\n", s.refract_rays);
    out += &format!("Total rays:\t\t\t{total}\n");
    if total != 0 {
        out += &format!("Intersecting rays:\t\t{hit} ({:.3}%)\n", pct(hit, total));
    }
    if s.shadow_rays != 0 {
        out += &format!(
            "Shadow cache hits:\t\t{} ({} misses)\n",
            s.cache_hits, s.cache_misses
        );
        out += &format!(
            "Total shadow hits:\t\t{} ({:.3}%)\n",
            s.shadow_hits,
            pct(s.shadow_hits, s.shadow_rays)
        );
    }
    out += &format!("Supersampled pixels:\t\t{}\n", t.supersampled);
    out += &format!("B.V. intersection tests:\t{}\n", s.trace.bv_tests);
    out += &format!(
        "Total prim. intersection tests:\t{} ({} hit, {:.6}%)\n",
        s.trace.prim_tests,
        s.trace.prim_hits,
        pct(s.trace.prim_hits, s.trace.prim_tests)
    );
    out += &format!("Total render time (sec):\t{seconds:.2}\n");
    if total != 0 {
        out += &format!(
            "Rays / second:\t\t\t{:.0}",
            total as f64 / seconds.max(1e-9)
        );
    }
    out
}

/// What a run wrote, for its closing line: the file, the first and last
/// of numbered frames (or their tiles), or standard output.
pub fn written(settings: &JobSettings) -> String {
    let (output, s, work) = (&settings.output, &settings.render, &settings.work);
    let nframes = s.frames as usize;
    let frame_file = |p: &std::path::Path, f: i32| {
        let file = frame_path(p, f as usize, nframes);
        match work.tile {
            Some(spec) => tile_path(&file, spec),
            None => file,
        }
    };
    if let Some(p) = &output.file
        && (work.tile.is_some() || work.task.is_some())
    {
        let (first, last) = (work.frames.start, work.frames.end - 1);
        return if first == last {
            frame_file(p, first).display().to_string()
        } else {
            format!(
                "{} ... {}",
                frame_file(p, first).display(),
                frame_file(p, last).display()
            )
        };
    }
    match &output.file {
        Some(p) if nframes > 1 && !output.format.holds_animation() => format!(
            "{} ... {}",
            frame_path(p, s.start_frame as usize, nframes).display(),
            frame_path(p, (s.start_frame + s.frames - 1) as usize, nframes).display()
        ),
        Some(p) => p.display().to_string(),
        None => format!(
            "standard output as {}",
            output.format.extension().to_uppercase()
        ),
    }
}

/// The closing line of a run: what was written, how long it took, and how
/// many rays were traced (of every kind) at what rate.
pub fn summary_line(what: &str, s: &RenderSettings, t: &RenderStats, seconds: f64) -> String {
    let sh = &t.shade;
    let rays = sh.eye_rays + sh.shadow_rays + sh.reflect_rays + sh.refract_rays;
    let frames = if s.frames == 1 {
        String::new()
    } else {
        format!(", {} frames", s.frames)
    };
    format!(
        "rayshade: wrote {what} ({}x{}{frames}) in {seconds:.2} s: {} rays, {} rays/s",
        s.width(),
        s.height(),
        si(rays as f64),
        si(rays as f64 / seconds.max(1e-9))
    )
}

/// Progress on standard error: on a terminal one bar per frame that
/// covers all of its passes, counted in eye rays; otherwise rayshade's
/// "Finished line" reports (every `-F` lines, with times under `-v`) and a
/// line as each refinement pass starts; nothing with -q.
pub struct Progress {
    bar: Option<ProgressBar>,
    lines: Option<Mutex<LineReport>>,
    /// Where the bar stands, by pass (the bar's length grows as each
    /// refinement pass is found to be needed).
    passes: Mutex<PassTally>,
    frames: i32,
    first_frame: i32,
    width: usize,
    /// The tile rendered, for the bar's label.
    tile: Option<TileSpec>,
    quiet: bool,
}

#[derive(Default)]
struct PassTally {
    pass: Option<u32>,
    /// Eye rays of the passes before the current one.
    before: u64,
    /// The frame part of the bar's message ("frame 3 (2/10)").
    frame: String,
}

struct LineReport {
    freq: usize,
    next: usize,
    miny: i32,
    verbose: bool,
    started: Instant,
    last: f64,
    out: Box<dyn Write + Send>,
}

/// `1234567.0` as `1.23M`: three significant figures and an SI prefix.
pub fn si(x: f64) -> String {
    let (v, unit) = match x.abs() {
        a if a >= 1e9 => (x / 1e9, "G"),
        a if a >= 1e6 => (x / 1e6, "M"),
        a if a >= 1e3 => (x / 1e3, "k"),
        _ => (x, ""),
    };
    let digits = if v.abs() >= 100.0 || unit.is_empty() {
        0
    } else if v.abs() >= 10.0 {
        1
    } else {
        2
    };
    format!("{v:.digits$}{unit}")
}

impl Progress {
    /// `report` receives the line reports when standard error is not a
    /// terminal (rayshade wrote them to its statistics file, `-V`).
    pub fn new(settings: &JobSettings, report: Box<dyn Write + Send>) -> Progress {
        let s = &settings.render;
        let mut p = Progress {
            bar: None,
            lines: None,
            passes: Mutex::new(PassTally::default()),
            frames: s.frames,
            first_frame: s.start_frame,
            width: s.width(),
            tile: settings.work.tile,
            quiet: settings.quiet,
        };
        if settings.quiet {
            return p;
        }
        if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(0);
            bar.set_style(
                ProgressStyle::with_template(
                    "{msg} [{bar:30}] {percent:>3}% {rate} eta {eta} ({elapsed})",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .with_key("rate", |st: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{} eye rays/s", si(st.per_sec()));
                })
                .progress_chars("=> "),
            );
            p.bar = Some(bar);
        } else {
            p.lines = Some(Mutex::new(LineReport {
                freq: s.report_freq.max(1) as usize,
                next: 0,
                miny: s.miny,
                verbose: settings.verbose,
                started: Instant::now(),
                last: 0.0,
                out: report,
            }));
        }
        p
    }

    /// Called by the job as frames start and end, and as their passes go.
    pub fn event(&self, e: Event) {
        match e {
            Event::FrameStarted(frame) => self.start_frame(frame),
            Event::Progress(p) => self.update(p),
            Event::FrameFinished(_) => self.finish_frame(),
            Event::Pixels { .. } => {}
            Event::Notice(message) => {
                if !self.quiet {
                    match &self.bar {
                        Some(b) => b.println(format!("rayshade: warning: {message}")),
                        None => eprintln!("rayshade: warning: {message}"),
                    }
                }
            }
        }
    }

    fn start_frame(&self, frame: i32) {
        let mut label = if self.frames > 1 {
            format!(
                "frame {frame} ({}/{})",
                frame - self.first_frame + 1,
                self.frames
            )
        } else {
            format!("frame {frame}")
        };
        if let Some(t) = self.tile {
            label += &format!(" tile {}/{}", t.index, t.count);
        }
        if let Some(b) = &self.bar {
            b.reset();
            b.set_length(0);
            b.set_message(label.clone());
        }
        if let Ok(mut t) = self.passes.lock() {
            *t = PassTally {
                frame: label,
                ..Default::default()
            };
        }
        if let Some(l) = &self.lines
            && let Ok(mut l) = l.lock()
        {
            l.next = 0;
        }
    }

    /// As passes start and pixels are finished.
    fn update(&self, p: rayshade::render::Progress) {
        if let Some(b) = &self.bar
            && let Ok(mut t) = self.passes.lock()
        {
            let rays = |pixels: usize| (pixels * p.rays_per_pixel) as u64;
            if t.pass != Some(p.pass) {
                // A new pass: what it will take joins the bar.
                if t.pass.is_some() {
                    t.before = b.length().unwrap_or(0);
                }
                t.pass = Some(p.pass);
                b.set_length(t.before + rays(p.total));
                if p.pass > 0 {
                    b.set_message(format!("{} pass {}: {} pixels", t.frame, p.pass, p.total));
                }
            }
            b.set_position(t.before + rays(p.done));
        }
        if let Some(l) = &self.lines
            && let Ok(mut l) = l.lock()
        {
            if p.pass == 0 {
                l.finished_lines(p.done / self.width.max(1), p.done);
            } else if p.done == 0 {
                let _ = writeln!(
                    l.out,
                    "Refinement pass {}: supersampling {} pixels",
                    p.pass, p.total
                );
            }
        }
    }

    fn finish_frame(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl LineReport {
    /// Reports the lines of the first pass finished up to `line`, as
    /// rayshade numbers them, every `freq` lines, with the pixels done so
    /// far (rayshade counted eye rays here; its lines included their
    /// supersampling, which comes in later passes here).
    fn finished_lines(&mut self, line: usize, pixels: usize) {
        while self.next < line {
            if self.next.is_multiple_of(self.freq) {
                let n = self.next as i32 + self.miny;
                let _ = if self.verbose {
                    let t = self.started.elapsed().as_secs_f64();
                    let split = t - self.last;
                    self.last = t;
                    writeln!(
                        self.out,
                        "Finished line {n} ({pixels} pixels, {t:.2} sec, {split:.2} split)"
                    )
                } else {
                    writeln!(self.out, "Finished line {n} ({pixels} pixels)")
                };
            }
            self.next += 1;
        }
    }
}
