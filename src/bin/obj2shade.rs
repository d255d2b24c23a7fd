//! `obj2shade`: a Wavefront OBJ mesh (and its MTL materials) as rayshade
//! 4.0 text. The conversion is the library's `convert::obj`; this is its
//! command line.
//!
//! The output goes to standard output only once the whole mesh has been
//! read without error, or to `-o FILE` through a temporary file renamed
//! into place, so a bad mesh never leaves a partial scene behind.

use std::io::{IsTerminal, Read, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Arg, ArgAction, Command, value_parser};
use rayshade::cancel::Cancel;
use rayshade::convert::obj::{self, Axis, MtlFolder, ObjError, WriteOptions};
use rayshade::fileio::read_bounded;
use rayshade::image::AtomicFile;
use rayshade::job::UsageError;
use rayshade::job::checks::check_not_inputs;

/// Exit statuses, as `rayshade`'s (README, *Errors and exit codes*).
const EXIT_INPUT_ERROR: u8 = 1;
const EXIT_USAGE: u8 = 2;
const EXIT_OUTPUT_ERROR: u8 = 3;
const EXIT_INTERRUPTED: u8 = 130;

/// Largest OBJ file read, as for scenes.
const MAX_OBJ_BYTES: u64 = 1 << 32;

fn command() -> Command {
    Command::new("obj2shade")
        .about("Convert a Wavefront OBJ mesh and its MTL materials to a Rayshade 4.0 scene.")
        .version(env!("CARGO_PKG_VERSION"))
        .override_usage("obj2shade [OPTIONS] [MESH.obj] > mesh.ray")
        .arg(
            Arg::new("input")
                .value_name("MESH.obj")
                .help("OBJ file; standard input when it is `-` or not given (mtllib files are then looked for in the current folder)"),
        )
        .arg(
            Arg::new("output")
                .short('o')
                .value_name("FILE")
                .value_parser(value_parser!(PathBuf))
                .help("Write the scene to FILE instead of standard output"),
        )
        .arg(
            Arg::new("scene")
                .long("scene")
                .action(ArgAction::SetTrue)
                .help("Add a camera and lights framing the mesh, seen from the front"),
        )
        .arg(
            Arg::new("up")
                .long("up")
                .value_name("AXIS")
                .value_parser(["x", "y", "z"])
                .default_value("y")
                .help("The mesh's up axis, for --scene (OBJ's convention is y; CAD and SPD meshes are z)"),
        )
        .arg(
            Arg::new("no-instance")
                .long("no-instance")
                .action(ArgAction::SetTrue)
                .conflicts_with("scene")
                .help("Only name the objects, for #include: leave out the final `object MESH`"),
        )
        .arg(
            Arg::new("name")
                .long("name")
                .value_name("NAME")
                .help("Object name of the whole mesh [default: from the file name, else `mesh`]"),
        )
        .arg(
            Arg::new("grid")
                .long("grid")
                .value_name("N")
                .value_parser(value_parser!(u32).range(1..=1024))
                .help("Make each group a `grid N N N` instead of a `list` (for the C rayshade)"),
        )
        .arg(
            Arg::new("quiet")
                .short('q')
                .long("quiet")
                .action(ArgAction::SetTrue)
                .help("Print no warnings and no summary"),
        )
}

struct Failure {
    message: String,
    code: u8,
}

impl Failure {
    fn new(code: u8, message: impl std::fmt::Display) -> Failure {
        Failure {
            message: format!("obj2shade: {message}"),
            code,
        }
    }

    fn of(e: ObjError) -> Failure {
        let code = match &e {
            ObjError::Input(_) => EXIT_INPUT_ERROR,
            ObjError::Interrupted => EXIT_INTERRUPTED,
            _ => EXIT_OUTPUT_ERROR,
        };
        match e {
            ObjError::Interrupted => Failure::new(code, "interrupted; nothing was written"),
            e => Failure::new(code, e),
        }
    }
}

fn main() -> ExitCode {
    let m = match command().try_get_matches() {
        Ok(m) => m,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { EXIT_USAGE } else { 0 });
        }
    };
    match run(&m) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("{}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn read_input(input: Option<&Path>) -> Result<Vec<u8>, Failure> {
    match input {
        Some(path) => read_bounded(path, MAX_OBJ_BYTES).map_err(|e| {
            Failure::new(
                EXIT_INPUT_ERROR,
                format!("cannot read {}: {e}", path.display()),
            )
        }),
        None => {
            if std::io::stdin().is_terminal() {
                eprintln!("obj2shade: reading the OBJ mesh from standard input (end with Ctrl-D)");
            }
            let mut bytes = Vec::new();
            std::io::stdin()
                .take(MAX_OBJ_BYTES + 1)
                .read_to_end(&mut bytes)
                .map_err(|e| {
                    Failure::new(EXIT_INPUT_ERROR, format!("cannot read standard input: {e}"))
                })?;
            if bytes.len() as u64 > MAX_OBJ_BYTES {
                return Err(Failure::new(
                    EXIT_INPUT_ERROR,
                    format!("standard input is larger than {MAX_OBJ_BYTES} bytes"),
                ));
            }
            Ok(bytes)
        }
    }
}

fn run(m: &clap::ArgMatches) -> Result<(), Failure> {
    let started = Instant::now();
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // Without a handler, Ctrl-C simply ends the program; a temporary
        // output file left then is removed by the next run to that name.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let cancel = Cancel::new(interrupted.clone());
    let input = m
        .get_one::<String>("input")
        .filter(|s| *s != "-")
        .map(PathBuf::from);
    let output = m
        .get_one::<PathBuf>("output")
        .filter(|p| p.as_os_str() != "-")
        .cloned();
    let quiet = m.get_flag("quiet");
    let opts = WriteOptions {
        scene: m.get_flag("scene"),
        up: match m.get_one::<String>("up").map(String::as_str) {
            Some("x") => Axis::X,
            Some("z") => Axis::Z,
            _ => Axis::Y,
        },
        instance: !m.get_flag("no-instance"),
        name: m.get_one::<String>("name").cloned(),
        grid: m.get_one::<u32>("grid").copied(),
        cancel: cancel.clone(),
    };

    let bytes = read_input(input.as_deref())?;
    let name = input
        .as_ref()
        .map_or_else(|| "-".to_string(), |p| p.display().to_string());
    let mut libraries = match &input {
        Some(path) => MtlFolder::beside(path),
        None => MtlFolder::new(""),
    };
    let mesh = obj::read(&name, &bytes, &mut libraries, &cancel).map_err(Failure::of)?;
    drop(bytes);
    if !quiet {
        for w in mesh.warnings() {
            eprintln!("obj2shade: {w}");
        }
    }
    let written_to = match &output {
        Some(path) => {
            let mut inputs = libraries.files_read().to_vec();
            inputs.extend(input.clone());
            if let Err(UsageError::SameFile { output, input }) =
                check_not_inputs(std::slice::from_ref(path), &inputs)
            {
                return Err(Failure::new(
                    EXIT_USAGE,
                    format!(
                        "refusing to write {}: it is the input {}",
                        output.display(),
                        input.display()
                    ),
                ));
            }
            let mut file =
                AtomicFile::create(path).map_err(|e| Failure::new(EXIT_OUTPUT_ERROR, e))?;
            mesh.write(&mut file, &opts).map_err(Failure::of)?;
            file.commit()
                .map_err(|e| Failure::new(EXIT_OUTPUT_ERROR, e))?;
            path.display().to_string()
        }
        None => {
            let stdout = std::io::stdout();
            let mut lock = stdout.lock();
            mesh.write(&mut lock, &opts).map_err(Failure::of)?;
            lock.flush().map_err(|e| {
                Failure::new(EXIT_OUTPUT_ERROR, format!("cannot write the output: {e}"))
            })?;
            "standard output".to_string()
        }
    };
    if !quiet {
        let st = mesh.stats();
        let plural =
            |n: u64, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
        eprintln!(
            "obj2shade: {}: {} in, {} out ({} degenerate left out), {}, {}; wrote {} in {:.2} s",
            name,
            plural(st.faces, "face", "faces"),
            plural(st.triangles, "triangle", "triangles"),
            st.degenerate,
            plural(st.groups as u64, "group", "groups"),
            plural(st.materials as u64, "material", "materials"),
            written_to,
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
