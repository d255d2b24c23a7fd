//! The `rayshade-farm` command: renders a scene on a Slurm cluster as one
//! array job, a task per tile of each frame (or per frame), and merges the
//! tiles in a job that runs once every task has succeeded.
//!
//! `rayshade-farm slurm SCENE [rayshade options] [--frames A-B] [--tiles N]
//! --out DIR` checks the scene and options as rayshade would, writes the
//! two batch scripts into DIR and submits them with `sbatch` (`--dry-run`
//! prints them instead). Each task runs `rayshade --task
//! $SLURM_ARRAY_TASK_ID --continue-if-saved`; on SIGTERM (Slurm's
//! `--signal=B:TERM@60` before the time limit, or a preemption) the task's
//! rayshade saves its work and the task requeues itself, to continue where
//! it stopped.

#[allow(dead_code)]
#[path = "../cli.rs"]
mod cli;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use rayshade::job::JobSettings;
use rayshade::load_scene_owned;

use cli::{EXIT_SCENE_ERROR, EXIT_USAGE, MAX_SCENE_BYTES};

const USAGE: &str = "\
usage: rayshade-farm slurm SCENE [rayshade options] [--frames A-B] [--tiles N] --out DIR [farm options]

Renders SCENE on a Slurm cluster: one array job with a task per tile of each
frame (or per frame, without --tiles), then a job that merges the tiles into
the pictures once every task has succeeded. The pictures are the bytes one
rayshade process writes.

  --frames A-B        frames A to B (default: as the scene, -A and -N say)
  --tiles N           cut each frame into N tiles (bands of rows) [default: 1]
  --out DIR           where the pictures, tiles, scripts and logs go
  --dry-run           print the batch scripts and the sbatch commands; submit nothing
  --name NAME         job names NAME and NAME-merge [default: the scene's name]
  --cpus N            CPUs (and rayshade threads) per task [default: 1]
  --time T            each task's time limit (sbatch --time)
  --partition P       the partition (sbatch --partition)
  --max-running K     run at most K tasks at once
  --sbatch ARG        one more sbatch option for both jobs (repeatable), e.g. --sbatch=--mem=4G
  --rayshade PATH     the rayshade the tasks run [default: the one beside rayshade-farm]
  --merge PATH        the rayshade-merge the merge job runs [default: the one beside rayshade-farm]

The picture is named by -O (its file name, in DIR) or the scene's outfile, else
SCENE's name with .png. Tasks and their logs: squeue -j JOB; DIR/logs.";

/// The farm's own options, taken out of the command line; the rest is
/// rayshade's.
#[derive(Debug, Default)]
struct Farm {
    frames: Option<(i32, i32)>,
    tiles: usize,
    out: Option<PathBuf>,
    dry_run: bool,
    name: Option<String>,
    cpus: usize,
    time: Option<String>,
    partition: Option<String>,
    max_running: Option<usize>,
    sbatch: Vec<String>,
    rayshade: Option<PathBuf>,
    merge: Option<PathBuf>,
    /// rayshade's options and the scene, as given.
    rayshade_args: Vec<String>,
}

struct Failure {
    message: String,
    code: u8,
}

fn usage(message: impl Into<String>) -> Failure {
    Failure {
        message: message.into(),
        code: EXIT_USAGE,
    }
}

const WITH_VALUE: [&str; 11] = [
    "--frames",
    "--tiles",
    "--out",
    "--name",
    "--cpus",
    "--time",
    "--partition",
    "--max-running",
    "--sbatch",
    "--rayshade",
    "--merge",
];

/// Splits the arguments after `slurm` into the farm's and rayshade's.
fn split_args(args: &[String]) -> Result<Farm, Failure> {
    let mut farm = Farm {
        tiles: 1,
        cpus: 1,
        ..Farm::default()
    };
    let mut i = 0;
    while i < args.len() {
        let arg = &args[i];
        i += 1;
        if arg == "--dry-run" {
            farm.dry_run = true;
            continue;
        }
        let (key, inline) = match arg.split_once('=') {
            Some((k, v)) if WITH_VALUE.contains(&k) => (k, Some(v.to_string())),
            _ => (arg.as_str(), None),
        };
        if !WITH_VALUE.contains(&key) {
            farm.rayshade_args.push(arg.clone());
            continue;
        }
        let value = match inline {
            Some(v) => v,
            None => {
                let v = args
                    .get(i)
                    .ok_or_else(|| usage(format!("{key} needs a value")))?;
                i += 1;
                v.clone()
            }
        };
        let count = |what: &str| {
            value
                .parse::<usize>()
                .ok()
                .filter(|&n| n >= 1)
                .ok_or_else(|| usage(format!("{key} takes {what}, not `{value}`")))
        };
        match key {
            "--frames" => farm.frames = Some(frame_range(&value)?),
            "--tiles" => farm.tiles = count("a number of tiles, from 1")?,
            "--out" => farm.out = Some(PathBuf::from(value)),
            "--name" => {
                if value.is_empty() || value.contains(|c: char| c.is_whitespace() || c == '/') {
                    return Err(usage(format!(
                        "--name takes a name without spaces or `/`, not `{value}`"
                    )));
                }
                farm.name = Some(value)
            }
            "--cpus" => farm.cpus = count("a number of CPUs, from 1")?,
            "--time" => farm.time = Some(value),
            "--partition" => farm.partition = Some(value),
            "--max-running" => farm.max_running = Some(count("a number of tasks, from 1")?),
            "--sbatch" => farm.sbatch.push(value),
            "--rayshade" => farm.rayshade = Some(PathBuf::from(value)),
            "--merge" => farm.merge = Some(PathBuf::from(value)),
            _ => unreachable!("every option with a value is matched"),
        }
    }
    Ok(farm)
}

/// `A-B` (or `A`).
fn frame_range(text: &str) -> Result<(i32, i32), Failure> {
    let bad = || {
        usage(format!(
            "--frames takes A-B (frame numbers from 0), not `{text}`"
        ))
    };
    let (a, b) = text.split_once('-').unwrap_or((text, text));
    let (a, b): (i32, i32) = (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?);
    if a < 0 || b < a {
        return Err(bad());
    }
    Ok((a, b))
}

/// `s` as one word for bash.
fn sh(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+%@".contains(c))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn sh_path(p: &Path) -> String {
    sh(&p.display().to_string())
}

/// A program beside this one, else by name on the PATH.
fn beside_me(name: &str) -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|me| Some(me.parent()?.join(name)))
        .filter(|p| p.is_file())
        .unwrap_or_else(|| PathBuf::from(name))
}

/// `args` without `-O NAME` (or `-ONAME`).
fn without_output(args: &[String]) -> Vec<String> {
    let mut out = Vec::with_capacity(args.len());
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "-O" {
            it.next();
        } else if !(a.starts_with("-O") && a.len() > 2) {
            out.push(a.clone());
        }
    }
    out
}

/// What the farm will run, checked.
struct Plan {
    name: String,
    cwd: PathBuf,
    out: PathBuf,
    /// The picture's file name, in `out`.
    picture: String,
    frames: (i32, i32),
    tiles: usize,
    render_script: String,
    merge_script: Option<String>,
}

impl Plan {
    fn tasks(&self) -> usize {
        (self.frames.1 - self.frames.0 + 1) as usize * self.tiles
    }

    fn render_path(&self) -> PathBuf {
        self.out.join(format!("{}.render.sbatch", self.name))
    }

    fn merge_path(&self) -> PathBuf {
        self.out.join(format!("{}.merge.sbatch", self.name))
    }
}

/// Reads the scene and options as rayshade would, and writes the scripts.
fn plan(farm: &Farm) -> Result<Plan, Failure> {
    let Some(out) = &farm.out else {
        return Err(usage(
            "--out DIR is needed: where the pictures, tiles and logs go",
        ));
    };
    let mut argv = vec!["rayshade".to_string()];
    argv.extend(farm.rayshade_args.iter().cloned());
    let opts = match cli::parse(&argv) {
        Ok(cli::Parse::Run(o)) => o,
        Ok(cli::Parse::Exit(_)) => {
            return Err(Failure {
                message: String::new(),
                code: 0,
            });
        }
        Err(m) => return Err(usage(m)),
    };
    let job = &opts.job;
    if job.tile.is_some() || job.tiles.is_some() || job.task.is_some() {
        return Err(usage(
            "--tile, --tiles and --task are the farm's: give --tiles N to rayshade-farm",
        ));
    }
    if job.resume || job.resume_if_saved {
        return Err(usage(
            "the tasks continue by themselves after a preemption: -c is not needed",
        ));
    }
    if opts.threads.is_some() {
        return Err(usage(
            "--threads: give the farm --cpus N, which sets each task's threads",
        ));
    }
    let (a, n) = (job.render.start_frame, job.render.frames);
    if farm.frames.is_some() && (a.is_some() || n.is_some()) {
        return Err(usage(
            "give the frames either as --frames A-B or with -A and -N, not both",
        ));
    }
    let Some(scene_file) = opts.input.clone() else {
        return Err(usage("the scene must be a file, which every task reads"));
    };
    let bytes =
        rayshade::fileio::read_bounded(Path::new(&scene_file), MAX_SCENE_BYTES).map_err(|e| {
            Failure {
                message: format!("cannot read {scene_file}: {e}"),
                code: EXIT_SCENE_ERROR,
            }
        })?;
    let (text, _) = rayshade::lang::cpp::decode_lossy_owned(&scene_file, bytes);
    let never = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let load = opts.load_options(rayshade::cancel::Cancel::new(never));
    let parsed = load_scene_owned(&scene_file, text, &load)
        .map_err(|d| Failure {
            message: d.to_string(),
            code: EXIT_SCENE_ERROR,
        })?
        .parsed;
    let stem = Path::new(&scene_file)
        .file_stem()
        .map_or("scene".to_string(), |s| s.to_string_lossy().into_owned());
    let picture = job
        .output
        .as_deref()
        .or(parsed.scene.settings.outfile.as_deref())
        .and_then(|o| Path::new(o).file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| {
            let ext = job.format.map_or("png", |f| f.extension());
            format!("{stem}.{ext}")
        });
    let cwd = std::env::current_dir()
        .map_err(|e| usage(format!("cannot tell the current folder: {e}")))?;
    let out = cwd.join(out);
    let tiled = farm.tiles > 1;
    let task_output = if tiled {
        out.join("tiles").join(&picture)
    } else {
        out.join(&picture)
    };
    // The first task's settings, checked as rayshade checks them.
    let mut check = job.clone();
    check.output = Some(task_output.display().to_string());
    if let Some((first, last)) = farm.frames {
        check.render.start_frame = Some(first);
        check.render.frames = Some(last - first + 1);
    }
    check.task = Some(0);
    check.tiles = tiled.then_some(farm.tiles);
    let settings = JobSettings::resolve(&parsed.scene.settings, &check, &mut |_| {})
        .map_err(|e| usage(e.to_string()))?;
    let r = &settings.render;
    let frames = (r.start_frame, r.start_frame + r.frames - 1);
    let name = farm.name.clone().unwrap_or_else(|| stem.clone());
    let mut plan = Plan {
        name,
        cwd,
        out,
        picture,
        frames,
        tiles: farm.tiles,
        render_script: String::new(),
        merge_script: None,
    };
    let mut task_args = without_output(&farm.rayshade_args);
    if farm.frames.is_some() {
        task_args.extend([
            "-A".to_string(),
            frames.0.to_string(),
            "-N".to_string(),
            (frames.1 - frames.0 + 1).to_string(),
        ]);
    }
    if tiled {
        task_args.extend(["--tiles".to_string(), farm.tiles.to_string()]);
    }
    task_args.extend(["-O".to_string(), task_output.display().to_string()]);
    plan.render_script = render_script(farm, &plan, &task_args);
    if tiled {
        plan.merge_script = Some(merge_script(farm, &plan));
    }
    Ok(plan)
}

/// `#SBATCH` lines both jobs share.
fn common_lines(farm: &Farm, plan: &Plan) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "#SBATCH --chdir={}", sh_path(&plan.cwd));
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", farm.cpus);
    if let Some(t) = &farm.time {
        let _ = writeln!(s, "#SBATCH --time={}", sh(t));
    }
    if let Some(p) = &farm.partition {
        let _ = writeln!(s, "#SBATCH --partition={}", sh(p));
    }
    for a in &farm.sbatch {
        let _ = writeln!(s, "#SBATCH {a}");
    }
    s
}

fn render_script(farm: &Farm, plan: &Plan, task_args: &[String]) -> String {
    let rayshade = farm
        .rayshade
        .clone()
        .unwrap_or_else(|| beside_me("rayshade"));
    let (a, b) = plan.frames;
    let tasks = plan.tasks();
    let what = if plan.tiles > 1 {
        format!(
            "frames {a} to {b}, {} tiles each: task K renders tile K % {} + 1 of frame {a} + K / {}",
            plan.tiles, plan.tiles, plan.tiles
        )
    } else {
        format!("frames {a} to {b}: task K renders frame {a} + K")
    };
    let throttle = farm.max_running.map_or(String::new(), |k| format!("%{k}"));
    let command: Vec<String> = std::iter::once(sh_path(&rayshade))
        .chain(task_args.iter().map(|a| sh(a)))
        .collect();
    format!(
        r#"#!/bin/bash
# Written by rayshade-farm: {what}.
#SBATCH --job-name={name}
#SBATCH --array=0-{last}{throttle}
#SBATCH --output={logs}/render-%A_%a.log
#SBATCH --open-mode=append
#SBATCH --requeue
#SBATCH --signal=B:TERM@60
{common}
# Slurm sends SIGTERM to this script 60 s before the time limit (--signal),
# and when it preempts or cancels the job. rayshade then saves its work, and
# the task requeues itself; run again, it continues (--continue-if-saved).
stop=
trap 'stop=1; [ -n "${{pid:-}}" ] && kill -TERM "$pid" 2>/dev/null' TERM INT
{command} \
    --task "$SLURM_ARRAY_TASK_ID" --continue-if-saved --threads "${{SLURM_CPUS_PER_TASK:-1}}" &
pid=$!
# A signal that came before rayshade was started.
[ -n "$stop" ] && kill -TERM "$pid" 2>/dev/null
# A signal cuts the wait short while rayshade saves its work: wait again
# until it has ended, then take its own status (bash keeps it).
while :; do
    wait "$pid"
    status=$?
    kill -0 "$pid" 2>/dev/null || break
done
if [ "$status" -gt 128 ]; then
    wait "$pid"
    status=$?
fi
# 130: rayshade saved its work; 143: the signal came before it could listen.
if [ -n "$stop" ] && {{ [ "$status" -eq 130 ] || [ "$status" -eq 143 ]; }}; then
    echo "rayshade-farm: task $SLURM_ARRAY_TASK_ID stopped (status $status); requeueing it to continue"
    scontrol requeue "${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}"
fi
exit "$status"
"#,
        name = plan.name,
        last = tasks - 1,
        logs = sh_path(&plan.out.join("logs")),
        common = common_lines(farm, plan).trim_end(),
        command = command.join(" "),
    )
}

fn merge_script(farm: &Farm, plan: &Plan) -> String {
    let merge = farm
        .merge
        .clone()
        .unwrap_or_else(|| beside_me("rayshade-merge"));
    format!(
        r#"#!/bin/bash
# Written by rayshade-farm: merges the tiles of {name} into the
# pictures, once every task of it has succeeded.
#SBATCH --job-name={name}-merge
#SBATCH --output={logs}/merge-%j.log
{common}
exec {merge} --threads "${{SLURM_CPUS_PER_TASK:-1}}" -O {picture} {tiles}
"#,
        name = plan.name,
        logs = sh_path(&plan.out.join("logs")),
        common = common_lines(farm, plan).trim_end(),
        merge = sh_path(&merge),
        picture = sh_path(&plan.out.join(&plan.picture)),
        tiles = sh_path(&plan.out.join("tiles")),
    )
}

/// What sbatch says when it never reached the controller: nothing was
/// submitted, so the same submission may be tried again.
const CONTROLLER_UNREACHABLE: &str = "Unable to contact slurm controller";

/// Seconds to wait before each new try of a submission that could not reach
/// the controller (one restarting or overloaded), after sbatch's own tries.
const RETRY_WAITS: [u64; 5] = [1, 2, 4, 8, 15];

/// Runs `sbatch --parsable ARGS`, giving the job's number. A controller that
/// cannot be reached is tried again, a few times, before giving up.
fn sbatch(args: &[String]) -> Result<String, Failure> {
    let mut waits = RETRY_WAITS.iter();
    loop {
        let o = Command::new("sbatch")
            .arg("--parsable")
            .args(args)
            .output()
            .map_err(|e| Failure {
                message: format!("cannot run sbatch: {e} (is Slurm installed here?)"),
                code: EXIT_USAGE,
            })?;
        if o.status.success() {
            let out = String::from_utf8_lossy(&o.stdout);
            // `--parsable` prints `JOB` or `JOB;CLUSTER`.
            return Ok(out.trim().split(';').next().unwrap_or("").to_string());
        }
        let said = String::from_utf8_lossy(&o.stderr);
        match waits.next() {
            Some(&wait) if said.contains(CONTROLLER_UNREACHABLE) => {
                eprintln!(
                    "rayshade-farm: sbatch could not reach the Slurm controller; trying again in {wait} s"
                );
                std::thread::sleep(std::time::Duration::from_secs(wait));
            }
            _ => {
                return Err(Failure {
                    message: format!("sbatch {} failed: {}", args.join(" "), said.trim()),
                    code: EXIT_USAGE,
                });
            }
        }
    }
}

fn write_file(path: &Path, text: &str) -> Result<(), Failure> {
    std::fs::write(path, text).map_err(|e| Failure {
        message: format!("cannot write {}: {e}", path.display()),
        code: 3,
    })
}

fn submit(plan: &Plan, dry_run: bool) -> Result<(), Failure> {
    let render = plan.render_path();
    let merge = plan.merge_path();
    let (a, b) = plan.frames;
    let frames = b - a + 1;
    let pictures = |p: &Plan| {
        let file = plan.out.join(&p.picture);
        let n = frames as usize;
        if n == 1 {
            file.display().to_string()
        } else {
            format!(
                "{} ... {}",
                rayshade::image::frame_path(&file, a as usize, n).display(),
                rayshade::image::frame_path(&file, b as usize, n).display()
            )
        }
    };
    let tasks = if plan.tiles > 1 {
        format!(
            "{} tasks: {frames} frames x {} tiles",
            plan.tasks(),
            plan.tiles
        )
    } else {
        format!("{} tasks, a frame each", plan.tasks())
    };
    if dry_run {
        println!("# {}", render.display());
        print!("{}", plan.render_script);
        if let Some(m) = &plan.merge_script {
            println!("\n# {}", merge.display());
            print!("{m}");
        }
        println!("\n# would run ({tasks}):");
        println!("sbatch --parsable {}", sh_path(&render));
        if plan.merge_script.is_some() {
            println!(
                "sbatch --parsable --dependency=afterok:JOB --kill-on-invalid-dep=yes {}",
                sh_path(&merge)
            );
        }
        return Ok(());
    }
    for dir in [plan.out.join("logs"), plan.out.join("tiles")] {
        if dir.ends_with("tiles") && plan.tiles == 1 {
            continue;
        }
        std::fs::create_dir_all(&dir).map_err(|e| Failure {
            message: format!("cannot create {}: {e}", dir.display()),
            code: 3,
        })?;
    }
    write_file(&render, &plan.render_script)?;
    if let Some(m) = &plan.merge_script {
        write_file(&merge, m)?;
    }
    let job = sbatch(&[render.display().to_string()])?;
    println!(
        "rayshade-farm: submitted {} as job {job} ({tasks})",
        plan.name
    );
    let mut watch = job.clone();
    if plan.merge_script.is_some() {
        let merge_job = sbatch(&[
            format!("--dependency=afterok:{job}"),
            "--kill-on-invalid-dep=yes".to_string(),
            merge.display().to_string(),
        ])?;
        println!(
            "rayshade-farm: submitted {}-merge as job {merge_job}, to run once job {job} has succeeded",
            plan.name
        );
        watch = format!("{job},{merge_job}");
    }
    println!(
        "rayshade-farm: the pictures will be {}; follow with `squeue -j {watch}`, logs in {}",
        pictures(plan),
        plan.out.join("logs").display()
    );
    Ok(())
}

fn main() -> ExitCode {
    rayshade::memory::return_large_blocks();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(first) = args.first() else {
        eprintln!("{USAGE}");
        return ExitCode::from(EXIT_USAGE);
    };
    if first == "-h" || first == "--help" {
        println!("{USAGE}");
        return ExitCode::SUCCESS;
    }
    if first != "slurm" {
        eprintln!("rayshade-farm: unknown scheduler `{first}` (only `slurm`)\n\n{USAGE}");
        return ExitCode::from(EXIT_USAGE);
    }
    if args[1..].iter().any(|a| a == "-h" || a == "--help") {
        println!("{USAGE}");
        return ExitCode::SUCCESS;
    }
    let result = split_args(&args[1..]).and_then(|farm| {
        let plan = plan(&farm)?;
        submit(&plan, farm.dry_run)
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure { message, code }) => {
            if !message.is_empty() {
                eprintln!("rayshade-farm: {message}");
            }
            ExitCode::from(code)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(s: &str) -> Vec<String> {
        s.split(' ').map(String::from).collect()
    }

    #[test]
    fn the_farms_options_are_taken_out_and_the_rest_is_rayshades() {
        let farm = split_args(&strings(
            "s.ray -S 4 --frames 2-5 --tiles=3 --out o --dry-run -O pic.exr --sbatch=--mem=4G",
        ))
        .ok()
        .unwrap();
        assert_eq!(farm.frames, Some((2, 5)));
        assert_eq!((farm.tiles, farm.dry_run), (3, true));
        assert_eq!(farm.out, Some(PathBuf::from("o")));
        assert_eq!(farm.sbatch, ["--mem=4G"]);
        assert_eq!(farm.rayshade_args, strings("s.ray -S 4 -O pic.exr"));
        assert_eq!(without_output(&farm.rayshade_args), strings("s.ray -S 4"));
        assert_eq!(without_output(&strings("-Opic.png s.ray")), ["s.ray"]);
        assert!(split_args(&strings("--tiles 0")).is_err());
        assert!(split_args(&strings("--frames 5-2")).is_err());
        assert!(split_args(&strings("--out")).is_err());
    }

    #[test]
    fn words_are_quoted_for_bash() {
        assert_eq!(sh("a/b.ray"), "a/b.ray");
        assert_eq!(sh("it's here"), "'it'\\''s here'");
        assert_eq!(sh(""), "''");
        assert_eq!(sh("$HOME"), "'$HOME'");
    }
}
