//! `nff2shade`: an NFF scene (Eric Haines' Neutral File Format) to
//! rayshade 4.0 text, as rayshade's `etc/nff2shade.awk` converted it. The
//! work is the library's `convert::nff`; `rayshade` reads `.nff` files
//! through the same code.

use std::io::{IsTerminal, Read, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Arg, ArgAction, Command};
use rayshade::cancel::Cancel;
use rayshade::convert::nff;
use rayshade::fileio::read_bounded;
use rayshade::image::{ImageError, write_atomically};
use rayshade::job::checks::check_not_inputs;
use rayshade::lang::cpp::decode_lossy_owned;

/// Exit statuses, as rayshade's (README, "Errors and exit codes").
const EXIT_INPUT_ERROR: u8 = 1;
const EXIT_USAGE: u8 = 2;
const EXIT_OUTPUT_ERROR: u8 = 3;

/// Largest NFF file read (rayshade's bound on a scene file).
const MAX_INPUT_BYTES: u64 = 1 << 32;

struct Failure {
    message: String,
    code: u8,
}

impl Failure {
    fn new(code: u8, message: impl std::fmt::Display) -> Failure {
        Failure {
            message: format!("nff2shade: {message}"),
            code,
        }
    }
}

struct Options {
    input: Option<PathBuf>,
    output: Option<PathBuf>,
    quiet: bool,
}

fn command() -> Command {
    Command::new("nff2shade")
        .about(
            "Convert an NFF scene (Eric Haines' Neutral File Format) to rayshade 4.0, \
             as rayshade's nff2shade.awk did.",
        )
        .version(env!("CARGO_PKG_VERSION"))
        .override_usage("nff2shade [OPTIONS] [FILE] > scene.ray")
        .arg(
            Arg::new("input")
                .value_name("FILE")
                .help("NFF file; standard input when it is `-` or not given"),
        )
        .arg(
            Arg::new("output")
                .short('o')
                .value_name("FILE")
                .help("Write the scene to FILE instead of standard output"),
        )
        .arg(
            Arg::new("quiet")
                .short('q')
                .action(ArgAction::SetTrue)
                .help("No warnings"),
        )
}

/// The options, or the status to end with at once (help, version, a
/// mistake).
fn options() -> Result<Options, ExitCode> {
    let m = match command().try_get_matches() {
        Ok(m) => m,
        Err(e) => {
            use clap::error::ErrorKind;
            let _ = e.print();
            return Err(match e.kind() {
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => ExitCode::SUCCESS,
                _ => ExitCode::from(EXIT_USAGE),
            });
        }
    };
    Ok(Options {
        input: m
            .get_one::<String>("input")
            .filter(|f| *f != "-")
            .map(PathBuf::from),
        output: m
            .get_one::<String>("output")
            .filter(|f| *f != "-")
            .map(PathBuf::from),
        quiet: m.get_flag("quiet"),
    })
}

fn main() -> ExitCode {
    let opts = match options() {
        Ok(o) => o,
        Err(code) => return code,
    };
    match run(&opts) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("{}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn read_input(opts: &Options) -> Result<(String, Vec<u8>), Failure> {
    match &opts.input {
        Some(path) => {
            let name = path.display().to_string();
            let bytes = read_bounded(path, MAX_INPUT_BYTES)
                .map_err(|e| Failure::new(EXIT_INPUT_ERROR, format!("cannot read {name}: {e}")))?;
            Ok((name, bytes))
        }
        None => {
            if std::io::stdin().is_terminal() {
                eprintln!("nff2shade: reading NFF from standard input (end with Ctrl-D)");
            }
            let mut bytes = Vec::new();
            std::io::stdin()
                .take(MAX_INPUT_BYTES)
                .read_to_end(&mut bytes)
                .map_err(|e| {
                    Failure::new(EXIT_INPUT_ERROR, format!("cannot read standard input: {e}"))
                })?;
            Ok(("-".to_string(), bytes))
        }
    }
}

fn run(opts: &Options) -> Result<(), Failure> {
    if let (Some(input), Some(output)) = (&opts.input, &opts.output) {
        // The rename at the end would replace the NFF file by its
        // conversion.
        check_not_inputs(std::slice::from_ref(output), std::slice::from_ref(input))
            .map_err(|e| Failure::new(EXIT_USAGE, e))?;
    }
    let (name, bytes) = read_input(opts)?;
    let (text, decoding) = decode_lossy_owned(&name, bytes);
    let warn = |w: &rayshade::Diagnostic| {
        if !opts.quiet {
            eprintln!("nff2shade: {w}");
        }
    };
    decoding.iter().for_each(warn);
    let converted = nff::convert(&name, &text, &Cancel::default())
        .map_err(|e| Failure::new(EXIT_INPUT_ERROR, rayshade::Diagnostic::from(e)))?;
    converted.warnings.iter().for_each(warn);
    // Nothing is written before the whole file is converted.
    let bytes = converted.text.as_bytes();
    match &opts.output {
        Some(path) => write_file(path, bytes),
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(bytes)
                .and_then(|()| out.flush())
                .map_err(|e| {
                    Failure::new(
                        EXIT_OUTPUT_ERROR,
                        format!("cannot write to standard output: {e}"),
                    )
                })
        }
    }
}

/// Through a temporary file beside `path`, renamed into place once all is
/// written.
fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    write_atomically(path, |f| {
        f.write_all(bytes).map_err(|e| ImageError::Write {
            path: path.to_path_buf(),
            source: Box::new(ImageError::Io(e)),
        })
    })
    .map_err(|e| Failure::new(EXIT_OUTPUT_ERROR, e))
}
