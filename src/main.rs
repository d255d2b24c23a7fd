//! The `rayshade` command: rayshade 4.0's options, plus long options for
//! what users expect today. All the work is in the library.

mod cli;

use std::io::{IsTerminal, Read, Write};
use std::process::ExitCode;
use std::time::Instant;

use rayshade::image::{Format, FrameSink, WriteOptions};
use rayshade::render::RenderStats;
use rayshade::{Diagnostic, LoadOptions, RenderSettings, Renderer, frame_to_picture, load_scene};

/// Exit statuses (documented in the README).
const EXIT_SCENE_ERROR: u8 = 1;
const EXIT_USAGE: u8 = 2;
const EXIT_OUTPUT_ERROR: u8 = 3;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let opts = match cli::parse(&args) {
        Ok(cli::Parse::Run(o)) => o,
        Ok(cli::Parse::Exit(code)) => return ExitCode::from(code),
        Err(msg) => {
            eprintln!("rayshade: {msg}");
            eprintln!("Try `rayshade -h` for the list of options.");
            return ExitCode::from(EXIT_USAGE);
        }
    };
    match run(&opts, &args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure { message, code }) => {
            eprintln!("{message}");
            ExitCode::from(code)
        }
    }
}

struct Failure {
    message: String,
    code: u8,
}

impl Failure {
    fn scene(d: Diagnostic) -> Failure {
        Failure {
            message: format!("rayshade: {d}"),
            code: EXIT_SCENE_ERROR,
        }
    }
    fn usage(m: impl std::fmt::Display) -> Failure {
        Failure {
            message: format!("rayshade: {m}"),
            code: EXIT_USAGE,
        }
    }
    fn output(m: impl std::fmt::Display) -> Failure {
        Failure {
            message: format!("rayshade: {m}"),
            code: EXIT_OUTPUT_ERROR,
        }
    }
}

fn read_input(opts: &cli::Options) -> Result<(String, String), Failure> {
    let (name, bytes) = match &opts.input {
        Some(path) => {
            let bytes = std::fs::read(path).map_err(|e| Failure {
                message: format!("rayshade: cannot read {path}: {e}"),
                code: EXIT_SCENE_ERROR,
            })?;
            (path.clone(), bytes)
        }
        None => {
            if std::io::stdin().is_terminal() {
                eprintln!("rayshade: reading the scene from standard input (end with Ctrl-D)");
            }
            let mut b = Vec::new();
            std::io::stdin().read_to_end(&mut b).map_err(|e| Failure {
                message: format!("rayshade: cannot read standard input: {e}"),
                code: EXIT_SCENE_ERROR,
            })?;
            ("-".to_string(), b)
        }
    };
    let (text, warning) = rayshade::lang::cpp::decode_lossy(&name, &bytes);
    if let (Some(w), false) = (warning, opts.quiet) {
        eprintln!("rayshade: {w}");
    }
    Ok((name, text))
}

fn run(opts: &cli::Options, args: &[String]) -> Result<(), Failure> {
    let started = Instant::now();
    let (name, text) = read_input(opts)?;
    let load = LoadOptions {
        preprocessor: opts.preprocessor.clone(),
        parse: opts.parse.clone(),
    };
    let parsed = load_scene(&name, &text, &load).map_err(Failure::scene)?;
    let quiet = opts.quiet || parsed.scene.settings.report.quiet;
    if !quiet {
        for w in &parsed.warnings {
            eprintln!("rayshade: {w}");
        }
    }
    for v in &parsed.prints {
        eprintln!("{v:.6}");
    }
    let scene = &parsed.scene;
    let settings = RenderSettings::resolve(&scene.settings, &opts.overrides).map_err(Failure::usage)?;

    // Where the picture goes: -O, else the scene's `outfile`, else stdout.
    let out_path = match (&opts.output, &scene.settings.outfile) {
        (Some(o), Some(f)) => {
            if !quiet {
                eprintln!("rayshade: warning: ignoring output file name \"{f}\" (-O given)");
            }
            Some(o.clone())
        }
        (Some(o), None) => Some(o.clone()),
        (None, f) => f.clone(),
    };
    let format = match (&opts.format, &out_path) {
        (Some(f), _) => *f,
        (None, Some(p)) => Format::from_path(std::path::Path::new(p)).ok_or_else(|| {
            Failure::usage(format!(
                "cannot tell the image format from the name `{p}` (use .png, .ppm, .mtv, .rle or .exr, or --format)"
            ))
        })?,
        (None, None) => Format::Png,
    };
    if out_path.is_none() && std::io::stdout().is_terminal() {
        return Err(Failure::usage(
            "refusing to write image data to a terminal: give an output file with -O, or redirect standard output",
        ));
    }

    let verbose = opts.verbose || scene.settings.report.verbose;
    let mut report: Box<dyn Write> = match opts.stats_file.as_ref().or(scene.settings.report.file.as_ref()) {
        Some(f) => Box::new(std::fs::File::create(f).map_err(|e| Failure::output(format!("cannot create {f}: {e}")))?),
        None => Box::new(std::io::stderr()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::usage(format!("cannot start threads: {e}")))?;
    let renderer = Renderer::new(scene, &settings).map_err(Failure::usage)?;
    if verbose {
        let _ = writeln!(report, "{}", cli::settings_report(&settings, scene));
        let _ = writeln!(report, "Preprocessing time:\t{:.2}s", started.elapsed().as_secs_f64());
    }

    let wopts = WriteOptions {
        gamma: settings.gamma,
        alpha: cli::write_alpha(format, opts.alpha_toggles),
        command_line: args.to_vec(),
        origin: (settings.minx, settings.yres - 1 - settings.maxy),
    };
    let nframes = settings.frames as usize;
    let mut sink = FrameSink::new(out_path.as_deref().map(std::path::Path::new), format, nframes, &wopts)
        .map_err(Failure::output)?;
    let mut total = RenderStats::default();
    let progress = cli::Progress::new(quiet, &settings);
    let trace_start = Instant::now();
    for f in 0..settings.frames {
        let frame_no = settings.start_frame + f;
        progress.start_frame(frame_no);
        let (frame, stats) = pool.install(|| renderer.render_frame(frame_no, &|n| progress.update(n)));
        progress.finish_frame();
        total.shade.add(&stats.shade);
        total.supersampled += stats.supersampled;
        let pic = frame_to_picture(&frame).map_err(Failure::output)?;
        sink.write_frame(frame_no as usize, &pic).map_err(Failure::output)?;
    }
    sink.finish().map_err(Failure::output)?;
    if verbose {
        let _ = writeln!(report, "{}", cli::stats_report(&total, trace_start.elapsed().as_secs_f64()));
    }
    Ok(())
}
