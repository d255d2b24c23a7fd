//! Conformance runner: renders every case of the conformance corpus with the
//! `rayshade` binary and compares the pictures with the C program's.
//!
//! Usage: conformance [--cases PATH] [--rayshade PATH] [--filter SUBSTR]
//!                    [--jobs N] [--known PATH] [--out DIR] [--timeout SECS]
//!
//! Prints one line per case, then `K known failures (listed in ...)` and
//! `N passed, M failed`; writes OUT/index.html and OUT/results.tsv. Exits
//! with status 1 when a case fails that is not in the known-failures list,
//! 2 when the run could not be set up.

// The crate root resolves modules beside itself, so point into the folder.
#[path = "conformance/cases.rs"]
mod cases;
#[cfg(test)]
#[path = "../corpus.rs"]
mod corpus;
#[path = "conformance/metric.rs"]
mod metric;
#[path = "conformance/report.rs"]
mod report;
#[path = "conformance/run.rs"]
mod run;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use clap::{Arg, Command, value_parser};

use cases::{Case, Known};
use report::{Row, Status};
use run::Setup;

const CRATE_ROOT: &str = env!("CARGO_MANIFEST_DIR");

struct Options {
    cases: PathBuf,
    rayshade: PathBuf,
    filter: Option<String>,
    jobs: usize,
    known: PathBuf,
    out: PathBuf,
    timeout: Duration,
}

fn options() -> Options {
    let m = Command::new("conformance")
        .about("Render the conformance corpus with rayshade and compare with the reference images")
        .arg(
            Arg::new("cases")
                .long("cases")
                .value_name("PATH")
                .value_parser(value_parser!(PathBuf))
                .help("cases.tsv [default: ../shared/conformance/cases.tsv from the crate root]"),
        )
        .arg(
            Arg::new("rayshade")
                .long("rayshade")
                .value_name("PATH")
                .value_parser(value_parser!(PathBuf))
                .help("the binary to test [default: rayshade next to this program]"),
        )
        .arg(
            Arg::new("filter")
                .long("filter")
                .value_name("SUBSTR")
                .help("only cases whose suite/scene.mode contains SUBSTR"),
        )
        .arg(
            Arg::new("jobs")
                .long("jobs")
                .short('j')
                .value_name("N")
                .value_parser(value_parser!(usize))
                .help("cases run at once [default: number of cores]"),
        )
        .arg(
            Arg::new("known")
                .long("known")
                .value_name("PATH")
                .value_parser(value_parser!(PathBuf))
                .help("known-failures list [default: conformance-known-failures.tsv in the crate root]"),
        )
        .arg(
            Arg::new("out")
                .long("out")
                .value_name("DIR")
                .value_parser(value_parser!(PathBuf))
                .help("output folder [default: target/conformance in the crate root]"),
        )
        .arg(
            Arg::new("timeout")
                .long("timeout")
                .value_name("SECS")
                .value_parser(value_parser!(u64))
                .default_value("300")
                .help("seconds before a render is killed"),
        )
        .get_matches();
    let path =
        |name: &str, default: PathBuf| m.get_one::<PathBuf>(name).cloned().unwrap_or(default);
    let root = Path::new(CRATE_ROOT);
    let jobs = m
        .get_one::<usize>("jobs")
        .copied()
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    Options {
        cases: path("cases", root.join("../shared/conformance/cases.tsv")),
        rayshade: path("rayshade", default_rayshade()),
        filter: m.get_one::<String>("filter").cloned(),
        jobs: jobs.max(1),
        known: path("known", root.join("conformance-known-failures.tsv")),
        out: path("out", root.join("target/conformance")),
        timeout: Duration::from_secs(m.get_one::<u64>("timeout").copied().unwrap_or(300)),
    }
}

/// The `rayshade` binary in the same target folder as this program.
fn default_rayshade() -> PathBuf {
    let name = format!("rayshade{}", std::env::consts::EXE_SUFFIX);
    match std::env::current_exe() {
        Ok(exe) => {
            let dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
            // Under `cargo test` the executable sits in target/debug/deps.
            if dir.ends_with("deps")
                && !dir.join(&name).exists()
                && let Some(up) = dir.parent()
            {
                return up.join(name);
            }
            dir.join(name)
        }
        Err(_) => PathBuf::from(name),
    }
}

fn main() -> ExitCode {
    let opts = options();
    match run(&opts) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("conformance: {e}");
            ExitCode::from(2)
        }
    }
}

/// Ok(true) when no unlisted case failed.
fn run(opts: &Options) -> Result<bool, String> {
    let text = std::fs::read_to_string(&opts.cases)
        .map_err(|e| format!("cannot read {}: {e}", opts.cases.display()))?;
    let corpus = absolute(opts.cases.parent().unwrap_or(Path::new(".")))?;
    let all =
        cases::parse_cases(&text, &corpus).map_err(|e| format!("{}: {e}", opts.cases.display()))?;
    let selected: Vec<Case> = all
        .into_iter()
        .filter(|c| {
            opts.filter
                .as_ref()
                .is_none_or(|f| c.id().contains(f.as_str()))
        })
        .collect();
    if selected.is_empty() {
        return Err("no case matches the filter".to_string());
    }
    let known = load_known(&opts.known)?;
    for k in &known {
        if !selected.iter().any(|c| k.matches(c)) && opts.filter.is_none() {
            eprintln!(
                "warning: {}:{}: {}/{} {} matches no case",
                opts.known.display(),
                k.line,
                k.suite,
                k.scene,
                k.mode
            );
        }
    }
    let rayshade = absolute(&opts.rayshade)?;
    if !rayshade.is_file() {
        return Err(format!(
            "no rayshade binary at {} (build it, or give --rayshade)",
            rayshade.display()
        ));
    }
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| format!("cannot create {}: {e}", opts.out.display()))?;
    let setup = Setup {
        rayshade,
        corpus,
        out: absolute(&opts.out)?,
        timeout: opts.timeout,
    };

    let rows = run_all(&selected, &known, &setup, opts.jobs);

    let counts = report::counts(&rows);
    let known_name = opts.known.display().to_string();
    let note = format!("rayshade: {}", setup.rayshade.display());
    write_file(
        &setup.out.join("index.html"),
        &report::html(&rows, &counts, &note),
    )?;
    write_file(&setup.out.join("results.tsv"), &report::results_tsv(&rows))?;
    println!("report: {}", setup.out.join("index.html").display());
    println!("{}", report::summary(&counts, &known_name));
    Ok(counts.failed == 0)
}

fn load_known(path: &Path) -> Result<Vec<Known>, String> {
    match std::fs::read_to_string(path) {
        Ok(text) => cases::parse_known(&text).map_err(|e| format!("{}: {e}", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            eprintln!("warning: no known-failures list at {}", path.display());
            Ok(Vec::new())
        }
        Err(e) => Err(format!("cannot read {}: {e}", path.display())),
    }
}

/// Run the cases on `jobs` worker threads, printing each result line in
/// case order as soon as it and all before it are done.
fn run_all(cases: &[Case], known: &[Known], setup: &Setup, jobs: usize) -> Vec<Row> {
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<(usize, Row)>();
    let mut rows: Vec<Option<Row>> = vec![None; cases.len()];
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(cases.len()) {
            let tx = tx.clone();
            let next = &next;
            scope.spawn(move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(case) = cases.get(i) else { break };
                    let outcome = run::run_case(case, setup);
                    let entry = known.iter().find(|k| k.matches(case));
                    let row = Row {
                        case: case.clone(),
                        status: Status::of(outcome.passed, entry.is_some()),
                        outcome,
                        known_reason: entry.map(|k| k.reason.clone()),
                    };
                    if tx.send((i, row)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut pending: BTreeMap<usize, Row> = BTreeMap::new();
        let mut printed = 0;
        for (i, row) in rx {
            pending.insert(i, row);
            while let Some(row) = pending.remove(&printed) {
                println!("{}", report::line(&row));
                rows[printed] = Some(row);
                printed += 1;
            }
        }
    });
    rows.into_iter().flatten().collect()
}

fn absolute(p: &Path) -> Result<PathBuf, String> {
    std::path::absolute(p).map_err(|e| format!("bad path {}: {e}", p.display()))
}

fn write_file(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}
