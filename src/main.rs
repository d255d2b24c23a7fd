//! The `rayshade` command: rayshade 4.0's options, plus long options for
//! what users expect today. All the work is in the library.

mod cli;

use std::io::{IsTerminal, Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayshade::image::{Format, FrameSink, WriteOptions};
use rayshade::job::{Output, check_not_inputs, choose_output, partial_path};
use rayshade::lang::parser::ParseOptions;
use rayshade::render::{Checkpoint, RenderStats, checkpoint};
use rayshade::{
    Diagnostic, LoadOptions, Preprocessor, RenderSettings, Renderer, frame_to_picture, load_scene,
};

/// Exit statuses (documented in the README).
const EXIT_SCENE_ERROR: u8 = 1;
/// Largest scene file read (generated scenes of millions of objects stay
/// far below it).
const MAX_SCENE_BYTES: u64 = 1 << 32;
const EXIT_USAGE: u8 = 2;
const EXIT_OUTPUT_ERROR: u8 = 3;
/// Stopped by Ctrl-C or SIGTERM (128 + SIGINT, as shells report it).
const EXIT_INTERRUPTED: u8 = 130;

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
            let bytes = rayshade::fileio::read_bounded(std::path::Path::new(path), MAX_SCENE_BYTES)
                .map_err(|e| Failure {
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
            std::io::stdin()
                .take(MAX_SCENE_BYTES)
                .read_to_end(&mut b)
                .map_err(|e| Failure {
                    message: format!("rayshade: cannot read standard input: {e}"),
                    code: EXIT_SCENE_ERROR,
                })?;
            ("-".to_string(), b)
        }
    };
    let (text, warning) = rayshade::lang::cpp::decode_lossy_owned(&name, bytes);
    if let (Some(w), false) = (warning, opts.quiet) {
        eprintln!("rayshade: {w}");
    }
    Ok((name, text))
}

fn run(opts: &cli::Options, args: &[String]) -> Result<(), Failure> {
    let started = Instant::now();
    // From the start, so that an interrupt while the scene is read or
    // loaded stops that too (and ends an external preprocessor).
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // If a handler cannot be installed, Ctrl-C simply stops the program.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let stopped_loading = || Failure {
        message: "rayshade: interrupted while loading the scene; nothing was written".into(),
        code: EXIT_INTERRUPTED,
    };
    let (name, text) = read_input(opts)?;
    if interrupted.load(Ordering::SeqCst) {
        return Err(stopped_loading());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        // Room for MAX_DEPTH levels of reflected and refracted rays.
        .stack_size(64 << 20)
        .build()
        .map_err(|e| Failure::usage(format!("cannot start threads: {e}")))?;
    let cancel = rayshade::cancel::Cancel::new(interrupted.clone());
    let mut preprocessor = opts.preprocessor.clone();
    if let Preprocessor::Builtin(c) | Preprocessor::External(_, c) = &mut preprocessor {
        c.cancel = cancel.clone();
    }
    let load = LoadOptions {
        preprocessor,
        parse: ParseOptions {
            cancel,
            ..opts.parse.clone()
        },
    };
    // Never dropped: the process ends soon after the render, and freeing
    // a million objects one by one would only delay that.
    // In the pool, so that hierarchies are built on its threads (and as
    // many as asked for) rather than on a second set of threads that would
    // still be spinning down when rendering starts.
    let parsed = std::mem::ManuallyDrop::new(
        pool.install(|| load_scene(&name, &text, &load))
            .map_err(|d| {
                if interrupted.load(Ordering::SeqCst) {
                    stopped_loading()
                } else {
                    Failure::scene(d)
                }
            })?,
    );
    if interrupted.load(Ordering::SeqCst) {
        return Err(stopped_loading());
    }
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
    let settings =
        RenderSettings::resolve(&scene.settings, &opts.overrides).map_err(Failure::usage)?;

    // Where the picture goes: -O, else the scene's `outfile`, else stdout.
    if let (Some(_), Some(f), false) = (&opts.output, &scene.settings.outfile, quiet) {
        eprintln!("rayshade: warning: ignoring output file name \"{f}\" (-O given)");
    }
    let Output {
        file: out_path,
        format,
    } = choose_output(
        opts.output.as_deref(),
        scene.settings.outfile.as_deref(),
        opts.format,
        settings.frames as usize,
    )
    .map_err(Failure::usage)?;
    rayshade::job::check_memory(settings.width(), settings.height()).map_err(Failure::usage)?;
    if format == Format::Rle {
        rayshade::image::check_rle_size(settings.width(), settings.height())
            .map_err(Failure::usage)?;
    }

    let verbose = opts.verbose || scene.settings.report.verbose;
    let report_name = opts
        .stats_file
        .as_ref()
        .or(scene.settings.report.file.as_ref());
    // No file the scene was read from may be written over: the pictures,
    // their resume file and the report are checked before any is opened.
    let inputs: Vec<PathBuf> = opts
        .input
        .iter()
        .map(PathBuf::from)
        .chain(parsed.inputs.iter().cloned())
        .collect();
    let mut outputs: Vec<PathBuf> = report_name.iter().map(PathBuf::from).collect();
    if let Some(p) = &out_path {
        outputs.push(checkpoint::resume_path(p));
        if format.holds_animation() {
            outputs.push(p.clone());
        } else {
            let frames = settings.start_frame..settings.start_frame + settings.frames;
            for f in frames {
                let file = rayshade::image::frame_path(p, f as usize, settings.frames as usize);
                outputs.push(partial_path(&file));
                outputs.push(file);
            }
        }
    }
    check_not_inputs(&outputs, &inputs).map_err(Failure::usage)?;
    let report_file = match report_name {
        Some(f) => Some(
            // A report that cannot be made is a mistake in what was asked,
            // found before any work (status 3 is for the picture).
            std::fs::File::create(f)
                .map_err(|e| Failure::usage(format!("cannot create the report {f}: {e}")))?,
        ),
        None => None,
    };
    // The report and the progress lines go to the same place.
    let report_writer = || -> Box<dyn Write + Send> {
        match report_file.as_ref().and_then(|f| f.try_clone().ok()) {
            Some(f) => Box::new(f),
            None => Box::new(std::io::stderr()),
        }
    };
    let mut report = report_writer();
    let renderer = Renderer::new(scene, &settings).map_err(Failure::usage)?;
    if verbose {
        let _ = writeln!(report, "{}", cli::settings_report(&settings, scene));
        let _ = writeln!(
            report,
            "Preprocessing time:\t{:.2}s",
            started.elapsed().as_secs_f64()
        );
    }

    let wopts = WriteOptions {
        gamma: settings.gamma,
        alpha: opts.samplemap || cli::write_alpha(format, opts.alpha_toggles),
        command_line: args.to_vec(),
        origin: (settings.minx, settings.yres - 1 - settings.maxy),
    };
    let nframes = settings.frames as usize;
    let out_file = out_path.as_deref();
    // Before anything is rendered: a missing or read-only folder is found now.
    let mut sink = FrameSink::new(out_file, format, nframes, &wopts).map_err(Failure::output)?;
    // A single RLE file holding an animation cannot be continued part-way.
    let resumable = out_file.is_some() && !(format.holds_animation() && nframes > 1);
    // Only needed when continuing or interrupted; hashing a large scene is
    // not free.
    // The scene's text, the settings, and the contents of every file the
    // scene read: a texture image changed between the interrupt and `-c`
    // would otherwise give a picture of two images.
    let fingerprint = || {
        let data: Vec<Vec<u8>> = parsed
            .inputs
            .iter()
            .map(|p| std::fs::read(p).unwrap_or_default())
            .collect();
        let settings = format!("{settings:?}");
        let mut parts = vec![text.as_bytes(), settings.as_bytes()];
        parts.extend(data.iter().map(Vec::as_slice));
        checkpoint::fingerprint(&parts)
    };
    let mut resume = if opts.resume {
        Some(load_resume(out_file, resumable, fingerprint(), &settings)?)
    } else {
        None
    };
    let mut total = RenderStats::default();
    let progress = cli::Progress::new(quiet, verbose, &settings, report_writer());
    let trace_start = Instant::now();
    for f in 0..settings.frames {
        let frame_no = settings.start_frame + f;
        // Frames before the interrupted one were written by the first run.
        if resume.as_ref().is_some_and(|ck| frame_no < ck.frame) {
            continue;
        }
        let ck = resume.take();
        progress.start_frame(frame_no);
        let result = pool.install(|| {
            renderer.render_frame_resumable(frame_no, &|n| progress.update(n), &interrupted, ck)
        });
        progress.finish_frame();
        let (frame, stats) = match result {
            Ok(done) => done,
            Err(ck) => {
                return Err(save_interrupted(
                    &ck,
                    out_file,
                    resumable,
                    format,
                    nframes,
                    &wopts,
                    fingerprint(),
                    opts,
                ));
            }
        };
        total.add(&stats);
        let pic = picture(frame, opts.samplemap);
        // In the pool: the conversion to bytes runs on its threads.
        pool.install(|| sink.write_frame(frame_no as usize, &pic))
            .map_err(Failure::output)?;
        // The part an interrupted run showed is superseded by the frame.
        if let Some(out) = out_file.filter(|_| resumable) {
            let frame_file = rayshade::image::frame_path(out, frame_no as usize, nframes);
            let _ = std::fs::remove_file(partial_path(&frame_file));
        }
    }
    sink.finish().map_err(Failure::output)?;
    if let Some(out) = out_file {
        let _ = std::fs::remove_file(checkpoint::resume_path(out));
    }
    let seconds = trace_start.elapsed().as_secs_f64();
    if verbose {
        let _ = writeln!(report, "{}", cli::stats_report(&total, seconds));
    }
    if !quiet {
        let what = match out_file {
            Some(p) if nframes > 1 && !format.holds_animation() => format!(
                "{} ... {}",
                rayshade::image::frame_path(p, settings.start_frame as usize, nframes).display(),
                rayshade::image::frame_path(
                    p,
                    (settings.start_frame + settings.frames - 1) as usize,
                    nframes
                )
                .display()
            ),
            Some(p) => p.display().to_string(),
            None => format!("standard output as {}", format.extension().to_uppercase()),
        };
        eprintln!(
            "{}",
            cli::summary_line(&what, &settings, &total, started.elapsed().as_secs_f64())
        );
    }
    Ok(())
}

fn picture(mut frame: rayshade::Frame, samplemap: bool) -> rayshade::image::Picture {
    let supersampled = std::mem::take(&mut frame.supersampled);
    let mut pic = frame_to_picture(frame);
    if samplemap {
        // Rayshade's sample map: opaque where the pixel was supersampled.
        for (p, s) in pic.pixels.iter_mut().zip(&supersampled) {
            p[3] = if *s { 1.0 } else { 0.0 };
        }
    }
    pic
}

/// The state an earlier, interrupted run left for `-c`.
fn load_resume(
    out: Option<&std::path::Path>,
    resumable: bool,
    fingerprint: u64,
    settings: &RenderSettings,
) -> Result<Checkpoint, Failure> {
    let Some(out) = out.filter(|_| resumable) else {
        return Err(Failure::usage(
            "-c continues a render into an output file (-O); an animation in one RLE file cannot be continued",
        ));
    };
    let path = checkpoint::resume_path(out);
    let limit = checkpoint::max_len(settings.width(), settings.height());
    let bytes = rayshade::fileio::read_bounded(&path, limit).map_err(|e| {
        Failure::usage(format!(
            "nothing to continue for {}: cannot read {} ({e})",
            out.display(),
            path.display()
        ))
    })?;
    checkpoint::decode(&bytes, fingerprint, settings.width(), settings.height())
        .map_err(|e| Failure::usage(format!("cannot continue from {}: {e}", path.display())))
}

/// Saves what an interrupted frame has so far, and says how to go on.
#[allow(clippy::too_many_arguments)]
fn save_interrupted(
    ck: &Checkpoint,
    out: Option<&std::path::Path>,
    resumable: bool,
    format: Format,
    nframes: usize,
    wopts: &WriteOptions,
    fingerprint: u64,
    opts: &cli::Options,
) -> Failure {
    let refined = |n: u32| match n {
        1 => "1 refinement pass".to_string(),
        n => format!("{n} refinement passes"),
    };
    let done = match (ck.round, ck.todo.len()) {
        (0, _) => format!("{:.0}% of the first pass", 100.0 * ck.progress()),
        (1, 0) => "the first pass".to_string(),
        (r, 0) => format!("the first pass and {}", refined(r - 1)),
        (r, n) => format!(
            "the first pass and {} (pass {r} has {n} pixels left)",
            refined(r - 1)
        ),
    };
    let Some(out) = out.filter(|_| resumable) else {
        return Failure {
            message: format!(
                "rayshade: interrupted after {done} of frame {}; nothing was written",
                ck.frame
            ),
            code: EXIT_INTERRUPTED,
        };
    };
    let frame_file = partial_path(&rayshade::image::frame_path(
        out,
        ck.frame as usize,
        nframes,
    ));
    let pic = picture(ck.partial_frame(), opts.samplemap);
    let saved = rayshade::image::write_picture(&frame_file, format, &pic, wopts).and_then(|()| {
        let state = checkpoint::encode(ck, fingerprint);
        rayshade::image::write_atomically(&checkpoint::resume_path(out), |f| {
            f.write_all(&state).map_err(rayshade::image::ImageError::Io)
        })
    });
    match saved {
        Ok(()) => Failure {
            message: format!(
                "rayshade: interrupted after {done} of frame {}; the finished part is in {}.\n\
                 rayshade: run the same command with -c to continue",
                ck.frame,
                frame_file.display()
            ),
            code: EXIT_INTERRUPTED,
        },
        Err(e) => Failure {
            message: format!("rayshade: interrupted, and the work done could not be saved: {e}"),
            code: EXIT_INTERRUPTED,
        },
    }
}
