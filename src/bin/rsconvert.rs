//! `rsconvert`: Rayshade 3.0 scenes to Rayshade 4.0, as the program of the
//! same name in rayshade 4.0's distribution did. The work is in the
//! library (`rayshade::convert::rs3`).
//!
//! `rsconvert [oldfile] [-o FILE]`: the 4.0 text goes to standard output,
//! or to FILE (written whole or not at all); the 3.0 scene comes from
//! `oldfile`, or standard input when it is `-` or not given. Warnings and
//! errors go to standard error with the 3.0 file's line and column.

use std::io::{IsTerminal, Read, Write};
use std::path::Path;
use std::process::ExitCode;

use clap::{Arg, ArgAction, Command};
use rayshade::convert::rs3;
use rayshade::image::write_atomically;

/// The same statuses as `rayshade`'s (README, *Errors and exit codes*).
const EXIT_SCENE_ERROR: u8 = 1;
const EXIT_USAGE: u8 = 2;
const EXIT_OUTPUT_ERROR: u8 = 3;
/// The same bound on the input as `rayshade`'s.
const MAX_SCENE_BYTES: u64 = 1 << 32;

fn command() -> Command {
    Command::new("rsconvert")
        .about("Convert a Rayshade 3.0 scene to Rayshade 4.0.")
        .version(env!("CARGO_PKG_VERSION"))
        .override_usage("rsconvert [OLDFILE] [-o FILE] > new.ray")
        .arg(
            Arg::new("input")
                .value_name("OLDFILE")
                .help("The 3.0 scene; standard input when it is `-` or not given"),
        )
        .arg(
            Arg::new("output")
                .short('o')
                .value_name("FILE")
                .help("Write the 4.0 scene to FILE instead of standard output"),
        )
        .arg(
            Arg::new("quiet")
                .short('q')
                .action(ArgAction::SetTrue)
                .help("Do not print warnings"),
        )
}

struct Failure(String, u8);

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure(message, code)) => {
            eprintln!("rsconvert: {message}");
            ExitCode::from(code)
        }
    }
}

fn read_input(input: Option<&String>) -> Result<(String, Vec<u8>), Failure> {
    let fail = |what: &str, e: &dyn std::fmt::Display| {
        Failure(format!("cannot read {what}: {e}"), EXIT_SCENE_ERROR)
    };
    match input {
        Some(path) => {
            let bytes = rayshade::fileio::read_bounded(Path::new(path), MAX_SCENE_BYTES)
                .map_err(|e| fail(path, &e))?;
            Ok((path.clone(), bytes))
        }
        None => {
            if std::io::stdin().is_terminal() {
                eprintln!("rsconvert: reading the 3.0 scene from standard input (end with Ctrl-D)");
            }
            let mut bytes = Vec::new();
            std::io::stdin()
                .take(MAX_SCENE_BYTES)
                .read_to_end(&mut bytes)
                .map_err(|e| fail("standard input", &e))?;
            Ok(("-".into(), bytes))
        }
    }
}

/// Whether `a` and `b` name the same existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

fn run() -> Result<(), Failure> {
    let m = match command().try_get_matches() {
        Ok(m) => m,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return Ok(());
            }
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("bad command line");
            return Err(Failure(
                format!(
                    "{}\nTry `rsconvert -h` for the options.",
                    first.trim_start_matches("error: ").trim()
                ),
                EXIT_USAGE,
            ));
        }
    };
    let input = m.get_one::<String>("input").filter(|f| *f != "-");
    let output = m.get_one::<String>("output").filter(|f| *f != "-");
    if let (Some(i), Some(o)) = (input, output)
        && same_file(Path::new(i), Path::new(o))
    {
        return Err(Failure(
            format!("the output {o} is the input; give another file name"),
            EXIT_USAGE,
        ));
    }
    let (name, bytes) = read_input(input)?;
    let (text, warning) = rayshade::lang::cpp::decode_lossy_owned(&name, bytes);
    let quiet = m.get_flag("quiet");
    if let (Some(w), false) = (warning, quiet) {
        eprintln!("rsconvert: {w}");
    }
    let converted =
        rs3::convert(&name, &text).map_err(|d| Failure(d.to_string(), EXIT_SCENE_ERROR))?;
    if !quiet {
        for w in &converted.warnings {
            eprintln!("rsconvert: {w}");
        }
    }
    let written = match output {
        Some(path) => write_atomically(Path::new(path), |f| {
            f.write_all(converted.text.as_bytes())
                .map_err(rayshade::image::ImageError::from)
        })
        .map_err(|e| e.to_string()),
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(converted.text.as_bytes())
                .and_then(|()| out.flush())
                .map_err(|e| format!("cannot write standard output: {e}"))
        }
    };
    written.map_err(|e| Failure(e, EXIT_OUTPUT_ERROR))
}
