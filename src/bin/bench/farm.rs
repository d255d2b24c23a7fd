//! `bench --farm`: one frame rendered on a local one-node Slurm cluster
//! (started with `tests/slurm/cluster.sh`, stopped at the end) as 1, 2 and
//! 4 tiles, timed from `rayshade-farm`'s submission to the written picture;
//! then `rayshade-merge`'s own time on the four tiles of a 4096 x 4096
//! frame. Needs root and Slurm (`slurm-wlm`, `munge`) for the first part.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const SCENE: &str = include_str!("../../../tests/scenes/farm/flight.ray");

/// A frame for the merge: cheap to render (one sample per pixel), large.
const BIG_SCENE: &str = "screen 4096 4096\nsample 1\nlight 1 point 5 -5 5\n\
    plane diffuse .8 .8 .8 0 0 0 0 0 1 texture checker diffuse .1 .1 .7\n\
    sphere diffuse .7 .2 .2 1 0 0 1\n";

struct Cluster {
    script: PathBuf,
    dir: PathBuf,
}

impl Cluster {
    fn start(root: &Path, dir: &Path) -> Result<Cluster, String> {
        let script = root.join("tests/slurm/cluster.sh");
        let o = Command::new("bash")
            .arg(&script)
            .arg("start")
            .arg(dir)
            .output()
            .map_err(|e| format!("cannot run {}: {e}", script.display()))?;
        if !o.status.success() {
            return Err(format!(
                "the local Slurm cluster did not start: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            ));
        }
        Ok(Cluster {
            script,
            dir: dir.to_path_buf(),
        })
    }

    fn command(&self, program: &Path) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", self.dir.join("slurm.conf"));
        c
    }

    fn state(&self, job: &str) -> String {
        let o = self
            .command(Path::new("scontrol"))
            .args(["show", "job", "-o", job])
            .output();
        let text = o
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
            .unwrap_or_default();
        text.split_whitespace()
            .find_map(|w| w.strip_prefix("JobState="))
            .unwrap_or("")
            .to_string()
    }

    /// Waits until every task of `job` has ended; whether all succeeded.
    fn wait(&self, job: &str) -> Result<(), String> {
        let start = Instant::now();
        loop {
            let o = self
                .command(Path::new("squeue"))
                .args(["-h", "-j", job, "-o", "%T"])
                .output()
                .map_err(|e| format!("cannot run squeue: {e}"))?;
            if String::from_utf8_lossy(&o.stdout).trim().is_empty() {
                break;
            }
            if start.elapsed() > Duration::from_secs(3600) {
                return Err(format!("job {job} still runs after an hour"));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        match self.state(job).as_str() {
            "COMPLETED" => Ok(()),
            s => Err(format!("job {job} ended {s}")),
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(&self.script)
            .arg("stop")
            .arg(&self.dir)
            .output();
    }
}

/// The render and merge jobs `rayshade-farm` says it submitted.
fn submitted(stdout: &str) -> Vec<String> {
    stdout
        .lines()
        .filter_map(|l| {
            let rest = &l[l.find(" as job ")? + 8..];
            Some(
                rest.split(|c: char| !c.is_ascii_digit())
                    .next()?
                    .to_string(),
            )
        })
        .collect()
}

/// The seconds each task's rayshade reported ("... in 1.23 s: ..."),
/// summed.
fn tasks_seconds(logs: &Path) -> f64 {
    let Ok(dir) = std::fs::read_dir(logs) else {
        return 0.0;
    };
    dir.flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("render-"))
        .filter_map(|e| std::fs::read_to_string(e.path()).ok())
        .flat_map(|t| {
            t.lines()
                .filter(|l| l.starts_with("rayshade: wrote "))
                .filter_map(|l| {
                    let after = &l[l.find(") in ")? + 5..];
                    after.split(' ').next()?.parse::<f64>().ok()
                })
                .collect::<Vec<_>>()
        })
        .sum()
}

pub fn run(root: &Path, out: &Path, size: u32, repeat: u32) -> Result<bool, String> {
    let bin = std::env::current_exe()
        .map_err(|e| format!("cannot find this program: {e}"))?
        .parent()
        .map(Path::to_path_buf)
        .ok_or("no folder for this program")?;
    let work = out.join("farm");
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).map_err(|e| format!("cannot create {}: {e}", work.display()))?;
    std::fs::write(work.join("flight.ray"), SCENE).map_err(|e| e.to_string())?;
    let mut all_same = true;
    match Cluster::start(root, &work.join("cluster")) {
        Err(e) => println!("farm: {e}; the cluster part is skipped"),
        Ok(cluster) => {
            let res = size.to_string();
            println!(
                "one frame of tests/scenes/farm/flight.ray at {size}x{size} on the local cluster \
                 (one CPU a task), from submission to the picture, best of {repeat}:"
            );
            println!(
                "{:>5} {:>8} {:>16} {:>9}  same picture",
                "tiles", "wall s", "tasks' render s", "speed-up"
            );
            let mut base: Option<(f64, Vec<u8>)> = None;
            for tiles in [1usize, 2, 4] {
                let mut best: Option<(f64, f64)> = None;
                let mut picture = Vec::new();
                for k in 0..repeat {
                    let dir = work.join(format!("t{tiles}-{k}"));
                    let start = Instant::now();
                    let o = cluster
                        .command(&bin.join("rayshade-farm"))
                        .current_dir(&work)
                        .args(["slurm", "flight.ray", "-N", "1", "-R", &res, &res])
                        .args([
                            "--tiles",
                            &tiles.to_string(),
                            "--name",
                            &format!("bench{tiles}"),
                        ])
                        .arg("--out")
                        .arg(&dir)
                        .output()
                        .map_err(|e| format!("cannot run rayshade-farm: {e}"))?;
                    if !o.status.success() {
                        return Err(String::from_utf8_lossy(&o.stderr).trim().to_string());
                    }
                    for job in submitted(&String::from_utf8_lossy(&o.stdout)) {
                        cluster.wait(&job)?;
                    }
                    let wall = start.elapsed().as_secs_f64();
                    let cpu = tasks_seconds(&dir.join("logs"));
                    picture = std::fs::read(dir.join("flight.png")).map_err(|e| e.to_string())?;
                    if best.is_none_or(|(w, _)| wall < w) {
                        best = Some((wall, cpu));
                    }
                }
                let (wall, cpu) = best.expect("at least one run");
                let base = base.get_or_insert_with(|| (wall, picture.clone()));
                let same = picture == base.1;
                all_same &= same;
                println!(
                    "{tiles:>5} {wall:>8.2} {cpu:>16.2} {:>8.2}x  {}",
                    base.0 / wall,
                    if same { "yes" } else { "NO" }
                );
            }
        }
    }
    merge_4k(&bin, &work, repeat)?;
    Ok(all_same)
}

/// CPU seconds (user, system) this process's waited-for children have
/// used so far (Linux's /proc: clock ticks, a hundredth of a second).
fn children_cpu() -> (f64, f64) {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return (f64::NAN, f64::NAN);
    };
    // The fields after the command's name, which is in parentheses.
    let fields: Vec<&str> = stat
        .rsplit_once(')')
        .map_or("", |(_, rest)| rest)
        .split_whitespace()
        .collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // cutime and cstime are fields 16 and 17 of stat, 14 and 15 here.
    (ticks(13) / 100.0, ticks(14) / 100.0)
}

/// `rayshade-merge` on the four tiles of a 4096 x 4096 frame.
fn merge_4k(bin: &Path, work: &Path, repeat: u32) -> Result<(), String> {
    let dir = work.join("big");
    std::fs::create_dir_all(dir.join("tiles")).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("big.ray"), BIG_SCENE).map_err(|e| e.to_string())?;
    let render = Instant::now();
    for i in 1..=4 {
        let o = Command::new(bin.join("rayshade"))
            .current_dir(&dir)
            .args([
                "-q",
                "--tile",
                &format!("{i}/4"),
                "-O",
                "tiles/big.png",
                "big.ray",
            ])
            .output()
            .map_err(|e| format!("cannot run rayshade: {e}"))?;
        if !o.status.success() {
            return Err(String::from_utf8_lossy(&o.stderr).trim().to_string());
        }
    }
    println!(
        "\nrayshade-merge of the 4 tiles of a 4096x4096 frame ({:.1} s to render them; \
         process wall time, best of {repeat}):",
        render.elapsed().as_secs_f64()
    );
    println!(
        "{:>7} {:>8} {:>10} {:>10} {:>7} {:>7}",
        "format", "wall s", "reading s", "writing s", "user s", "sys s"
    );
    for ext in ["png", "ppm", "exr"] {
        let mut best: Option<(f64, String, (f64, f64))> = None;
        for _ in 0..repeat {
            let before = children_cpu();
            let start = Instant::now();
            let o = Command::new(bin.join("rayshade-merge"))
                .current_dir(&dir)
                .args(["-O", &format!("merged.{ext}"), "tiles"])
                .output()
                .map_err(|e| format!("cannot run rayshade-merge: {e}"))?;
            let wall = start.elapsed().as_secs_f64();
            let said = String::from_utf8_lossy(&o.stderr).into_owned();
            if !o.status.success() {
                return Err(said.trim().to_string());
            }
            let after = children_cpu();
            let cpu = (after.0 - before.0, after.1 - before.1);
            if best.as_ref().is_none_or(|(w, _, _)| wall < *w) {
                best = Some((wall, said, cpu));
            }
        }
        let (wall, said, (user, sys)) = best.expect("at least one run");
        // "(reading 0.12 s, writing 0.34 s)"
        let number = |key: &str| {
            said.find(key)
                .and_then(|i| said[i + key.len()..].split(' ').next()?.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        println!(
            "{ext:>7} {wall:>8.2} {:>10.2} {:>10.2} {user:>7.2} {sys:>7.2}",
            number("(reading "),
            number(", writing ")
        );
        let _ = std::fs::remove_file(dir.join(format!("merged.{ext}")));
    }
    Ok(())
}
