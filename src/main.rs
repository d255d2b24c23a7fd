//! The `rayshade` command: rayshade 4.0's options, plus long options for
//! what users expect today. All the work is in the library.

mod cli;

use std::io::{IsTerminal, Read, Write};
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayshade::Diagnostic;
use rayshade::job::{Job, JobError, JobSettings, Saved, Source};
use rayshade::load::{Loaded, load_scene_owned};

use cli::{EXIT_INTERRUPTED, EXIT_OUTPUT_ERROR, EXIT_SCENE_ERROR, EXIT_USAGE, MAX_SCENE_BYTES};

fn main() -> ExitCode {
    rayshade::memory::return_large_blocks();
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
    fn stopped_loading() -> Failure {
        Failure {
            message: "rayshade: interrupted while loading the scene; nothing was written".into(),
            code: EXIT_INTERRUPTED,
        }
    }
    fn job(e: JobError) -> Failure {
        let mut message = format!("rayshade: {e}");
        let code = match &e {
            JobError::Usage(_) => EXIT_USAGE,
            JobError::Output(_) => EXIT_OUTPUT_ERROR,
            JobError::Interrupted(i) => {
                if let Saved::Part(_) | Saved::State(_) = i.saved {
                    message += "\nrayshade: run the same command with -c to continue";
                }
                EXIT_INTERRUPTED
            }
        };
        Failure { message, code }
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
    if let (Some(w), false) = (warning, opts.job.quiet) {
        eprintln!("rayshade: {w}");
    }
    Ok((name, text))
}

/// Preprocesses and parses the scene, stopping when `interrupted` is set.
/// The text is freed as soon as it is parsed: only its hash is kept.
fn load(
    opts: &cli::Options,
    name: &str,
    text: String,
    pool: &rayon::ThreadPool,
    interrupted: &Arc<AtomicBool>,
) -> Result<Loaded, Failure> {
    let load = opts.load_options(rayshade::cancel::Cancel::new(interrupted.clone()));
    // In the pool, so that hierarchies are built on its threads (and as
    // many as asked for) rather than on a second set of threads that would
    // still be spinning down when rendering starts.
    pool.install(|| load_scene_owned(name, text, &load))
        .map_err(|d| {
            if interrupted.load(Ordering::SeqCst) {
                Failure::stopped_loading()
            } else {
                Failure::scene(d)
            }
        })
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
    let (name, text) = read_input(opts)?;
    if interrupted.load(Ordering::SeqCst) {
        return Err(Failure::stopped_loading());
    }
    let pool = cli::thread_pool(opts.threads).map_err(Failure::usage)?;
    // Never dropped: the process ends soon after the render, and freeing
    // a million objects one by one would only delay that.
    let loaded = load(opts, &name, text, &pool, &interrupted)?;
    let text_hash = loaded.text_hash;
    let parsed = std::mem::ManuallyDrop::new(loaded.parsed);
    if interrupted.load(Ordering::SeqCst) {
        return Err(Failure::stopped_loading());
    }
    let scene = &parsed.scene;
    cli::print_parse_messages("rayshade", opts, &parsed);
    let settings = JobSettings::resolve(&scene.settings, &opts.job, &mut |w| {
        eprintln!("rayshade: {w}")
    })
    .map_err(Failure::job)?;
    let source = Source {
        file: opts.input.as_deref().map(Path::new),
        text_hash,
        parsed: &parsed,
    };
    let job = Job::prepare(source, &settings, args).map_err(Failure::job)?;
    let mut report = job.report();
    if settings.verbose {
        let _ = writeln!(report, "{}", cli::settings_report(&settings.render, scene));
        let _ = writeln!(
            report,
            "Preprocessing time:\t{:.2}s",
            started.elapsed().as_secs_f64()
        );
    }
    let progress = cli::Progress::new(&settings, job.report());
    let summary = job
        .run(&pool, &interrupted, &|e| progress.event(e))
        .map_err(Failure::job)?;
    if settings.verbose {
        let _ = writeln!(
            report,
            "{}",
            cli::stats_report(&summary.stats, summary.total.as_secs_f64())
        );
    }
    if !settings.quiet {
        eprintln!(
            "{}",
            cli::summary_line(
                &cli::written(&settings),
                &settings.render,
                &summary.stats,
                started.elapsed().as_secs_f64()
            )
        );
    }
    Ok(())
}
