//! The `raypaint` command: rayshade's options and scene, rendered live in
//! a browser page that shows the picture as it refines, and rendered
//! again each time the scene (or a file it reads) is saved.
//!
//! The render loop runs on the main thread; the HTTP server (`server`),
//! the event ticker (`stream`) and the file watch (`watch`) on their own.
//! Every render is a `job::Job::run` with the real output file, so the
//! picture written is rayshade's, byte for byte. A render stopped because
//! the scene changed leaves nothing behind: the partial picture and the
//! resume file `Job::run` saves on an interrupt are removed again (only
//! Ctrl-C keeps them, for `-c`, as rayshade does).

#[allow(dead_code)]
#[path = "../../cli.rs"]
mod cli;
mod server;
mod steer;
mod stream;
mod watch;

use std::io::Read;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};

use rayshade::Diagnostic;
use rayshade::image::{Format, frame_path};
use rayshade::job::output::partial_path;
use rayshade::job::{Event, Job, JobError, JobSettings, Saved, Source};
use rayshade::lang::parser::Parsed;
use rayshade::load::{Loaded, load_scene_owned};
use rayshade::render::checkpoint::resume_path;

use stream::{Live, Picture};

use cli::{EXIT_INTERRUPTED, EXIT_OUTPUT_ERROR, EXIT_SCENE_ERROR, EXIT_USAGE, MAX_SCENE_BYTES};

/// `--port` and `--listen`, which only raypaint takes.
struct Net {
    port: u16,
    listen: Option<String>,
}

fn main() -> ExitCode {
    rayshade::memory::return_large_blocks();
    let args: Vec<String> = std::env::args().collect();
    let (args, net) = match split_net_args(&args) {
        Ok(x) => x,
        Err(msg) => return usage_error(&msg),
    };
    let wants_help = args.iter().skip(1).any(|a| a == "-h" || a == "--help");
    let opts = match cli::parse(&args) {
        Ok(cli::Parse::Run(o)) => o,
        Ok(cli::Parse::Exit(code)) => {
            if wants_help {
                println!(
                    "\nraypaint takes the options above, and:\n      \
                     --port <N>       Port of the page (default: a free one)\n      \
                     --listen <ADDR>  Address to listen on (default: 127.0.0.1)"
                );
            }
            return ExitCode::from(code);
        }
        Err(msg) => return usage_error(&msg),
    };
    let farm = &opts.job;
    if farm.tile.is_some() || farm.task.is_some() || farm.resume_if_saved {
        return usage_error(
            "--tile, --task and --continue-if-saved are for rayshade on a render farm; raypaint renders whole frames",
        );
    }
    match run(&opts, &args, &net) {
        Ok(()) => ExitCode::SUCCESS,
        Err((message, code)) => {
            eprintln!("{message}");
            ExitCode::from(code)
        }
    }
}

fn usage_error(msg: &str) -> ExitCode {
    eprintln!("raypaint: {msg}");
    eprintln!("Try `raypaint -h` for the list of options.");
    ExitCode::from(EXIT_USAGE)
}

/// Takes `--port N` and `--listen ADDR` (or `--port=N`, `--listen=ADDR`)
/// out of the arguments; the rest are rayshade's.
fn split_net_args(args: &[String]) -> Result<(Vec<String>, Net), String> {
    let mut rest = Vec::new();
    let mut net = Net {
        port: 0,
        listen: None,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let (name, inline) = match a.split_once('=') {
            Some((n, v)) if n == "--port" || n == "--listen" => (n, Some(v.to_string())),
            _ => (a.as_str(), None),
        };
        if name != "--port" && name != "--listen" {
            rest.push(a.clone());
            continue;
        }
        let value = match inline.or_else(|| it.next().cloned()) {
            Some(v) => v,
            None => return Err(format!("{name} needs a value")),
        };
        if name == "--port" {
            net.port = value
                .parse()
                .map_err(|_| format!("--port needs a port number (0 to 65535), not `{value}`"))?;
        } else {
            net.listen = Some(value);
        }
    }
    Ok((rest, net))
}

/// Where to listen: 127.0.0.1, or `--listen` (an address, with or without
/// a port).
fn listen_addr(net: &Net) -> Result<SocketAddr, String> {
    match &net.listen {
        None => Ok(SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), net.port)),
        Some(a) => {
            if let Ok(ip) = a.parse::<IpAddr>() {
                Ok(SocketAddr::new(ip, net.port))
            } else {
                a.parse::<SocketAddr>().map_err(|_| {
                    format!("--listen needs an address such as 0.0.0.0 or [::1]:8080, not `{a}`")
                })
            }
        }
    }
}

type Failure = (String, u8);

/// What wakes the render loop.
enum Wake {
    Changed,
    Quit,
}

/// Why a render stops early, shared with the Ctrl-C handler and the watch.
struct Control {
    /// The flag `Job::run` and the loader watch.
    interrupt: Arc<AtomicBool>,
    /// Ctrl-C: stop for good.
    quit: AtomicBool,
    /// A watched file changed: render again.
    restart: AtomicBool,
    wake: Mutex<Sender<Wake>>,
}

impl Control {
    fn changed(&self) {
        self.restart.store(true, Ordering::SeqCst);
        self.interrupt.store(true, Ordering::SeqCst);
        let _ = self
            .wake
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .send(Wake::Changed);
    }
    fn quit(&self) {
        self.quit.store(true, Ordering::SeqCst);
        self.interrupt.store(true, Ordering::SeqCst);
        let _ = self
            .wake
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .send(Wake::Quit);
    }
}

fn run(opts: &cli::Options, args: &[String], net: &Net) -> Result<(), Failure> {
    let usage = |m: String| (format!("raypaint: {m}"), EXIT_USAGE);
    let addr = listen_addr(net).map_err(usage)?;
    let http = tiny_http::Server::http(addr)
        .map_err(|e| usage(format!("cannot listen on {addr}: {e}")))?;
    let port = http.server_addr().to_ip().map_or(net.port, |a| a.port());
    if net.listen.is_some() {
        eprintln!(
            "raypaint: warning: listening on {addr}: anyone who can reach it sees the picture and can steer the render"
        );
    }
    let host = if addr.ip().is_unspecified() {
        "127.0.0.1".to_string()
    } else if addr.is_ipv6() {
        format!("[{}]", addr.ip())
    } else {
        addr.ip().to_string()
    };
    // The one line on standard output: what to open.
    println!("http://{host}:{port}/");

    let (tx, rx) = channel();
    let control = Arc::new(Control {
        interrupt: Arc::new(AtomicBool::new(false)),
        quit: AtomicBool::new(false),
        restart: AtomicBool::new(false),
        wake: Mutex::new(tx),
    });
    {
        let c = control.clone();
        // If a handler cannot be installed, Ctrl-C simply ends the program.
        let _ = ctrlc::set_handler(move || c.quit());
    }
    let steering = Arc::new(rayshade::render::Steering::new());
    let live = Live::new(steering.clone());
    {
        let ticker = live.clone();
        std::thread::spawn(move || ticker.run_ticker());
        let served = live.clone();
        let steered = steering.clone();
        let loopback = net.listen.is_none();
        std::thread::spawn(move || server::serve(http, served, steered, loopback));
    }
    let mut watch = {
        let c = control.clone();
        watch::Watch::new(move || c.changed())
            .map_err(|e| eprintln!("raypaint: cannot watch the scene for changes: {e}"))
            .ok()
    };
    if opts.input.is_none() {
        eprintln!("raypaint: the scene is read from standard input once; it is not watched");
    }
    let pool = cli::thread_pool(opts.threads).map_err(usage)?;
    let stdin_text = match opts.input {
        None => Some(read_stdin()?),
        Some(_) => None,
    };
    // Where the picture goes when neither -O nor the scene names a file.
    let scratch = std::env::temp_dir().join(format!("raypaint-{}", std::process::id()));
    let ctx = Context {
        opts,
        args,
        pool: &pool,
        control: &control,
        live: &live,
        scratch: &scratch,
        steering: &steering,
    };
    let result = render_loop(&ctx, &rx, &mut watch, stdin_text.as_deref());
    let _ = std::fs::remove_dir_all(&scratch);
    result
}

struct Context<'a> {
    opts: &'a cli::Options,
    args: &'a [String],
    pool: &'a rayon::ThreadPool,
    control: &'a Control,
    live: &'a Live,
    scratch: &'a Path,
    /// The page's wishes, kept from one render to the next.
    steering: &'a rayshade::render::Steering,
}

fn render_loop(
    ctx: &Context,
    rx: &Receiver<Wake>,
    watch: &mut Option<watch::Watch>,
    stdin_text: Option<&str>,
) -> Result<(), Failure> {
    let c = ctx.control;
    // -c continues the first render only: any later one is of a changed
    // scene.
    let mut resume = ctx.opts.job.resume;
    let mut first = true;
    // The scene file is watched from the start: a save while the first
    // render runs, or just as it ends, must not be missed.
    let mut watched: Vec<PathBuf> = ctx.opts.input.iter().map(PathBuf::from).collect();
    if let Some(w) = watch.as_mut() {
        w.set(&watched);
    }
    loop {
        if c.quit.load(Ordering::SeqCst) {
            return Ok(());
        }
        c.restart.store(false, Ordering::SeqCst);
        c.interrupt.store(false, Ordering::SeqCst);
        while rx.try_recv().is_ok() {}
        let (mut inputs, outcome) = render_once(ctx, resume, stdin_text);
        resume = false;
        if let Outcome::Failed(..) | Outcome::Interrupted(_) = outcome {
            // A broken scene does not say what it includes: the files of
            // the last good one stay watched.
            inputs.extend(watched.iter().cloned());
        }
        inputs.sort();
        inputs.dedup();
        watched = inputs;
        if let Some(w) = watch.as_mut() {
            w.set(&watched);
        }
        match outcome {
            Outcome::Finished => {}
            Outcome::Failed(message, code) => {
                eprintln!("{message}");
                // A scene file that cannot be read at all, at the start, is
                // most likely a mistyped name.
                let missing = ctx
                    .opts
                    .input
                    .as_ref()
                    .is_some_and(|p| !Path::new(p).exists());
                if first && code == EXIT_SCENE_ERROR && missing {
                    return Err((message, code));
                }
            }
            Outcome::Interrupted(message) => {
                if c.quit.load(Ordering::SeqCst) {
                    ctx.live.stopped();
                    ctx.live.flush();
                    return Err((message, EXIT_INTERRUPTED));
                }
            }
        }
        first = false;
        if c.restart.load(Ordering::SeqCst) {
            continue;
        }
        match rx.recv() {
            Ok(Wake::Changed) => continue,
            Ok(Wake::Quit) | Err(_) => return Ok(()),
        }
    }
}

enum Outcome {
    Finished,
    /// Shown in the page; the server goes on.
    Failed(String, u8),
    /// By Ctrl-C (the message is rayshade's) or for a restart.
    Interrupted(String),
}

/// One render of the scene as it is now. Returns the files to watch with
/// how it went.
fn render_once(ctx: &Context, resume: bool, stdin_text: Option<&str>) -> (Vec<PathBuf>, Outcome) {
    let live = ctx.live;
    let interrupted = &ctx.control.interrupt;
    live.loading();
    let scene_file: Vec<PathBuf> = ctx.opts.input.iter().map(PathBuf::from).collect();
    let fail = |message: String, code: u8| {
        live.error(message.clone());
        Outcome::Failed(format!("raypaint: {message}"), code)
    };
    let (name, text) = match (&ctx.opts.input, stdin_text) {
        (Some(path), _) => match rayshade::fileio::read_bounded(Path::new(path), MAX_SCENE_BYTES) {
            Ok(bytes) => {
                let (text, warning) = rayshade::lang::cpp::decode_lossy_owned(path, bytes);
                if let (Some(w), false) = (warning, ctx.opts.job.quiet) {
                    eprintln!("raypaint: {w}");
                }
                (path.clone(), text)
            }
            Err(e) => {
                // Watched still: an editor may be saving it.
                let o = fail(format!("cannot read {path}: {e}"), EXIT_SCENE_ERROR);
                return (scene_file, o);
            }
        },
        (None, Some(t)) => ("-".to_string(), t.to_string()),
        (None, None) => unreachable!("standard input is read before the loop"),
    };
    let (parsed, text_hash) = match load(ctx.opts, &name, text, ctx.pool, interrupted) {
        Ok(l) => (l.parsed, l.text_hash),
        Err(d) => {
            if interrupted.load(Ordering::SeqCst) {
                return (
                    scene_file,
                    Outcome::Interrupted(
                        "raypaint: interrupted while loading the scene; nothing was written".into(),
                    ),
                );
            }
            return (scene_file, fail(d.to_string(), EXIT_SCENE_ERROR));
        }
    };
    let mut inputs = scene_file;
    inputs.extend(parsed.inputs.iter().cloned());
    let outcome = render_parsed(ctx, resume, text_hash, &parsed);
    // Freeing a large scene takes a while: not on the way to the next one.
    std::thread::spawn(move || drop(parsed));
    (inputs, outcome)
}

fn render_parsed(ctx: &Context, resume: bool, text_hash: u64, parsed: &Parsed) -> Outcome {
    let live = ctx.live;
    let opts = ctx.opts;
    let scene = &parsed.scene;
    cli::print_parse_messages("raypaint", opts, parsed);
    let fail = |e: JobError| {
        let message = e.to_string();
        live.error(message.clone());
        let code = match e {
            JobError::Usage(_) => EXIT_USAGE,
            _ => EXIT_OUTPUT_ERROR,
        };
        Outcome::Failed(format!("raypaint: {message}"), code)
    };
    let mut cli = opts.job.clone();
    cli.resume = resume;
    let mut settings =
        match JobSettings::resolve(&scene.settings, &cli, &mut |w| eprintln!("raypaint: {w}")) {
            Ok(s) => s,
            Err(e) => return fail(e),
        };
    if settings.output.file.is_none() {
        // Never standard output: the picture would be written again at each
        // save. It goes to a file of our own, which the page offers.
        let _ = std::fs::create_dir_all(ctx.scratch);
        let format = opts.job.format.unwrap_or(Format::Png);
        cli.output = Some(
            ctx.scratch
                .join(format!("picture.{}", format.extension()))
                .to_string_lossy()
                .into_owned(),
        );
        settings = match JobSettings::resolve(&scene.settings, &cli, &mut |_| {}) {
            Ok(s) => s,
            Err(e) => return fail(e),
        };
    }
    let source = Source {
        file: opts.input.as_deref().map(Path::new),
        text_hash,
        parsed,
    };
    let job = match Job::prepare(source, &settings, ctx.args) {
        Ok(j) => j,
        Err(e) => return fail(e),
    };
    let s = &settings.render;
    live.begin(s.width(), s.height(), s.gamma);
    let started = std::time::Instant::now();
    let events = |e: Event<'_>| match e {
        Event::FrameStarted(f) => live.frame_started(f),
        Event::Progress(p) => live.progress(p),
        Event::Pixels { first, pixels } => live.pixels(first, pixels),
        Event::FrameFinished(_) | Event::Notice(_) => {}
    };
    let result = job.run_steered(
        ctx.pool,
        &ctx.control.interrupt,
        &events,
        Some(ctx.steering),
    );
    let out = settings.output.file.as_deref().unwrap_or(Path::new(""));
    match result {
        Ok(summary) => {
            let last = if settings.output.format.holds_animation() {
                out.to_path_buf()
            } else {
                frame_path(
                    out,
                    (s.start_frame + s.frames - 1) as usize,
                    s.frames as usize,
                )
            };
            let bytes = match std::fs::read(&last) {
                Ok(b) => b,
                Err(e) => return fail_plain(live, format!("cannot read {}: {e}", last.display())),
            };
            let sh = &summary.stats.shade;
            let rays = sh.eye_rays + sh.shadow_rays + sh.reflect_rays + sh.refract_rays;
            live.done(
                Picture {
                    bytes: Arc::new(bytes),
                    content_type: content_type(settings.output.format),
                    name: last
                        .file_name()
                        .map_or("picture".into(), |n| n.to_string_lossy().into_owned()),
                },
                rays,
            );
            if !settings.quiet {
                let line = cli::summary_line(
                    &cli::written(&settings),
                    s,
                    &summary.stats,
                    started.elapsed().as_secs_f64(),
                );
                eprintln!("{}", line.replacen("rayshade:", "raypaint:", 1));
            }
            Outcome::Finished
        }
        Err(JobError::Interrupted(i)) => {
            if ctx.control.quit.load(Ordering::SeqCst) {
                let mut message = format!("raypaint: {i}");
                if let Saved::Part(_) = i.saved {
                    message += "\nraypaint: run the same command with -c to continue";
                }
                return Outcome::Interrupted(message);
            }
            // Stopped for a new render: what was saved for -c is of a scene
            // that is gone.
            if let Saved::Part(p) = &i.saved {
                let _ = std::fs::remove_file(p);
            }
            let nframes = s.frames as usize;
            let _ = std::fs::remove_file(partial_path(&frame_path(out, i.frame as usize, nframes)));
            let _ = std::fs::remove_file(resume_path(out));
            Outcome::Interrupted(String::new())
        }
        Err(e) => fail(e),
    }
}

fn fail_plain(live: &Live, message: String) -> Outcome {
    live.error(message.clone());
    Outcome::Failed(format!("raypaint: {message}"), 3)
}

fn content_type(f: Format) -> &'static str {
    match f {
        Format::Png => "image/png",
        Format::Ppm => "image/x-portable-pixmap",
        _ => "application/octet-stream",
    }
}

fn read_stdin() -> Result<String, Failure> {
    let mut b = Vec::new();
    std::io::stdin()
        .take(MAX_SCENE_BYTES)
        .read_to_end(&mut b)
        .map_err(|e| {
            (
                format!("raypaint: cannot read standard input: {e}"),
                EXIT_SCENE_ERROR,
            )
        })?;
    Ok(rayshade::lang::cpp::decode_lossy_owned("-", b).0)
}

/// Preprocesses and parses the scene (as the `rayshade` command does,
/// freeing the text once parsed), stopping when `interrupted` is set.
fn load(
    opts: &cli::Options,
    name: &str,
    text: String,
    pool: &rayon::ThreadPool,
    interrupted: &Arc<AtomicBool>,
) -> Result<Loaded, Diagnostic> {
    let load = opts.load_options(rayshade::cancel::Cancel::new(interrupted.clone()));
    pool.install(|| load_scene_owned(name, text, &load))
}
