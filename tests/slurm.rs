//! The render farm on a real single-node Slurm cluster, started for the
//! test by `tests/slurm/cluster.sh` (and stopped again, also when the test
//! fails): `rayshade-farm slurm` submits an array job of 3 frames x 4 tiles
//! and its merge job, whose pictures are byte for byte what `rayshade`
//! writes here; a task signalled mid-render (as Slurm signals one before
//! its time limit) saves its work, requeues itself and continues, to the
//! same bytes; a merge with a tile deleted fails naming it and writes
//! nothing.
//!
//! Without Slurm (the Debian packages slurm-wlm and munge) or root, the
//! test says so in one line and skips, unless RAYSHADE_REQUIRE_SLURM is
//! set to something (CI sets it where it runs as root), when it fails
//! instead.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const SCENE: &str = include_str!("scenes/farm/flight.ray");

/// Longest a job of the test may take to finish.
const JOB_TIMEOUT: Duration = Duration::from_secs(300);

/// A running test cluster, stopped when dropped.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm/cluster.sh")
}

/// Whether this machine can run the cluster: the programs, and root.
fn slurm_missing() -> Option<String> {
    for prog in ["munged", "slurmctld", "slurmd", "sbatch", "scontrol"] {
        let found = ["/usr/sbin", "/usr/bin", "/sbin", "/bin"]
            .iter()
            .any(|d| Path::new(d).join(prog).is_file());
        if !found {
            return Some(format!(
                "{prog} is not installed (apt-get install slurm-wlm munge)"
            ));
        }
    }
    let root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
    (!root).then(|| "the cluster's daemons need root".to_string())
}

impl Cluster {
    fn start(dir: &Path) -> Option<Cluster> {
        if let Some(why) = slurm_missing() {
            assert!(
                std::env::var_os("RAYSHADE_REQUIRE_SLURM").is_none_or(|v| v.is_empty()),
                "RAYSHADE_REQUIRE_SLURM is set, but {why}"
            );
            let _ = writeln!(std::io::stderr(), "slurm: {why}; the Slurm test is skipped");
            return None;
        }
        let dir = dir.join("cluster");
        let o = Command::new("bash")
            .arg(script())
            .arg("start")
            .arg(&dir)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "the test cluster did not start:\n{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        Some(Cluster {
            conf: dir.join("slurm.conf"),
            dir,
        })
    }

    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn run(&self, program: &str, args: &[&str]) -> Output {
        self.command(program).args(args).output().unwrap()
    }

    /// `scontrol show job JOB` as one line of `Key=Value`s.
    fn job(&self, job: &str) -> String {
        let o = self.run("scontrol", &["show", "job", "-o", job]);
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    /// The value of `key` in `scontrol show job` (of the first task shown).
    fn job_field(&self, job: &str, key: &str) -> String {
        field(&self.job(job), key)
    }

    /// Waits until `job` is in one of `states`, and says which.
    fn wait_for(&self, job: &str, states: &[&str]) -> String {
        let start = Instant::now();
        loop {
            let state = self.job_field(job, "JobState");
            if states.contains(&state.as_str()) {
                return state;
            }
            assert!(
                start.elapsed() < JOB_TIMEOUT,
                "job {job} still {state} after {JOB_TIMEOUT:?}:\n{}",
                self.job(job)
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if std::thread::panicking() {
            // The daemons' own account of a failure, shown with the test's.
            for log in ["munge/munged.log", "slurmctld.log", "slurmd.log"] {
                let text = std::fs::read_to_string(self.dir.join(log)).unwrap_or_default();
                let lines: Vec<&str> = text.lines().collect();
                eprintln!("--- {} (last 40 lines):", self.dir.join(log).display());
                for line in &lines[lines.len().saturating_sub(40)..] {
                    eprintln!("{line}");
                }
            }
        }
        let _ = Command::new("bash")
            .arg(script())
            .arg("stop")
            .arg(&self.dir)
            .status();
    }
}

fn field(text: &str, key: &str) -> String {
    let prefix = format!("{key}=");
    text.split_whitespace()
        .find_map(|w| w.strip_prefix(&prefix))
        .unwrap_or("")
        .to_string()
}

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "{:?}\n{}{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn rayshade(dir: &Path, args: &[&str]) {
    ok(Command::new(env!("CARGO_BIN_EXE_rayshade"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap());
}

/// Submits with rayshade-farm; returns the render and merge jobs' numbers.
fn farm(cluster: &Cluster, dir: &Path, args: &[&str]) -> (String, String) {
    let o = ok(cluster
        .command(env!("CARGO_BIN_EXE_rayshade-farm"))
        .current_dir(dir)
        .arg("slurm")
        .args(args)
        .output()
        .unwrap());
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    // "submitted NAME as job N ...", then "submitted NAME-merge as job M".
    let jobs: Vec<String> = out
        .lines()
        .filter_map(|l| {
            let rest = &l[l.find(" as job ")? + 8..];
            Some(
                rest.split(|c: char| !c.is_ascii_digit())
                    .next()?
                    .to_string(),
            )
        })
        .collect();
    assert_eq!(jobs.len(), 2, "{out}");
    (jobs[0].clone(), jobs[1].clone())
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn log_of(dir: &Path, prefix: &str) -> String {
    let mut text = String::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        if e.file_name().to_string_lossy().starts_with(prefix) {
            text += &std::fs::read_to_string(e.path()).unwrap_or_default();
        }
    }
    text
}

#[test]
fn an_animation_in_tiles_on_a_slurm_cluster() {
    let dir = std::env::temp_dir().join(format!("rayshade-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("flight.ray"), SCENE).unwrap();
    let Some(cluster) = Cluster::start(&dir) else {
        return;
    };

    // 3 frames x 4 tiles, merged once every task has succeeded.
    rayshade(&dir, &["-q", "-O", "whole.png", "flight.ray"]);
    let (render, merge) = farm(
        &cluster,
        &dir,
        &[
            "flight.ray",
            "--frames",
            "0-2",
            "--tiles",
            "4",
            "--out",
            "farm",
        ],
    );
    assert_eq!(cluster.job_field(&render, "JobName"), "flight");
    assert_eq!(cluster.job_field(&merge, "JobName"), "flight-merge");
    assert_eq!(
        cluster.wait_for(&merge, &["COMPLETED", "FAILED", "CANCELLED"]),
        "COMPLETED",
        "{}",
        log_of(&dir.join("farm/logs"), "merge")
    );
    for f in 0..3 {
        let name = format!("flight.{f:04}.png");
        assert!(
            read(&dir.join("farm").join(&name)) == read(&dir.join(format!("whole.{f:04}.png"))),
            "frame {f}"
        );
    }
    assert_eq!(
        std::fs::read_dir(dir.join("farm/tiles")).unwrap().count(),
        12
    );

    // A tile deleted before the merge: the merge job fails naming it, and
    // writes nothing.
    for f in 0..3 {
        std::fs::remove_file(dir.join(format!("farm/flight.{f:04}.png"))).unwrap();
    }
    let deleted = dir.join("farm/tiles/flight.0001.tile-3-of-4.rstile");
    std::fs::remove_file(&deleted).unwrap();
    let o = cluster.run(
        "sbatch",
        &[
            "--wait",
            "--parsable",
            dir.join("farm/flight.merge.sbatch").to_str().unwrap(),
        ],
    );
    assert!(!o.status.success(), "the merge should fail");
    let job = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let log = std::fs::read_to_string(dir.join(format!("farm/logs/merge-{job}.log"))).unwrap();
    assert!(
        log.contains(&format!(
            "rayshade-merge: cannot merge: 1 tile is missing\n  frame 1: tile 3 of 4 ({})",
            deleted.display()
        )),
        "{log}"
    );
    assert!(
        !std::fs::read_dir(dir.join("farm"))
            .unwrap()
            .flatten()
            .any(|e| e.file_name().to_string_lossy().ends_with(".png"))
    );

    // A task signalled mid-render, as Slurm signals one 60 s before its
    // time limit: it saves its work, requeues itself and continues.
    let big = ["-N", "1", "-R", "240", "280", "--tile-margin", "32"];
    rayshade(
        &dir,
        &[&big[..], &["-q", "-O", "big.png", "flight.ray"]].concat(),
    );
    let (render, merge) = farm(
        &cluster,
        &dir,
        &[
            &["flight.ray"],
            &big[..],
            &["--tiles", "2", "--name", "big", "--out", "big"],
        ]
        .concat(),
    );
    let task = format!("{render}_1");
    cluster.wait_for(&task, &["RUNNING"]);
    // Once its first rows are done, mid-render.
    let start = Instant::now();
    let task_log = dir.join(format!("big/logs/render-{render}_1.log"));
    while !std::fs::read_to_string(&task_log)
        .unwrap_or_default()
        .contains("Finished line 10 ")
    {
        assert!(start.elapsed() < JOB_TIMEOUT, "task {task} does not render");
        std::thread::sleep(Duration::from_millis(20));
    }
    ok(cluster.run("scancel", &["--signal=TERM", "--batch", &task]));
    // Requeued tasks wait two minutes before they may start again; this
    // one need not.
    let start = Instant::now();
    while cluster.job_field(&task, "Restarts") != "1" {
        assert!(
            start.elapsed() < JOB_TIMEOUT,
            "task {task} was not requeued:\n{}",
            log_of(&dir.join("big/logs"), "render")
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = cluster.run(
        "scontrol",
        &["update", &format!("JobId={task}"), "StartTime=now"],
    );
    let state = cluster.wait_for(&merge, &["COMPLETED", "FAILED", "CANCELLED"]);
    assert_eq!(
        state,
        "COMPLETED",
        "{}\n{}\n{}",
        log_of(&dir.join("big/logs"), ""),
        cluster.job(&merge),
        cluster.job(&task)
    );
    let log = log_of(&dir.join("big/logs"), &format!("render-{render}_1"));
    assert!(
        log.contains("rayshade: interrupted after")
            && log.contains("of tile 2 of 2 of frame 0; the work done is kept in"),
        "{log}"
    );
    assert!(
        log.contains("rayshade-farm: task 1 stopped (status 130); requeueing it to continue"),
        "{log}"
    );
    assert!(read(&dir.join("big/flight.png")) == read(&dir.join("big.png")));
    drop(cluster);
    let _ = std::fs::remove_dir_all(&dir);
}
