//! `rayshade-farm slurm --dry-run`: the batch scripts it would submit, and
//! the mistakes it finds before submitting anything (no Slurm needed; the
//! submission itself is tested on a real cluster in `tests/slurm.rs`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SCENE: &str = include_str!("scenes/farm/flight.ray");

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-farm-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("flight.ray"), SCENE).unwrap();
    d
}

fn farm(dir: &Path, args: &[&str]) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_rayshade-farm"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    o
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_dry_run_prints_the_array_and_merge_scripts_and_writes_nothing() {
    let dir = scratch("dry");
    let o = farm(
        &dir,
        &[
            "slurm",
            "flight.ray",
            "-S",
            "2",
            "--frames",
            "0-2",
            "--tiles",
            "4",
            "--out",
            "out",
            "--time",
            "1:00:00",
            "--cpus",
            "2",
            "--max-running",
            "5",
            "--dry-run",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let out = dir.join("out");
    for line in [
        "#SBATCH --job-name=flight\n".to_string(),
        "#SBATCH --array=0-11%5".to_string(),
        "#SBATCH --signal=B:TERM@60".to_string(),
        "#SBATCH --requeue".to_string(),
        "#SBATCH --time=1:00:00".to_string(),
        "#SBATCH --cpus-per-task=2".to_string(),
        format!("#SBATCH --output={}/logs/render-%A_%a.log", out.display()),
        format!(
            " flight.ray -S 2 -A 0 -N 3 --tiles 4 -O {}/tiles/flight.png \\",
            out.display()
        ),
        "--task \"$SLURM_ARRAY_TASK_ID\" --continue-if-saved".to_string(),
        "scontrol requeue \"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\"".to_string(),
        "#SBATCH --job-name=flight-merge\n".to_string(),
        format!("-O {}/flight.png {}/tiles", out.display(), out.display()),
        "sbatch --parsable --dependency=afterok:JOB --kill-on-invalid-dep=yes".to_string(),
        "# would run (12 tasks: 3 frames x 4 tiles):".to_string(),
    ] {
        assert!(text.contains(&line), "no `{line}` in:\n{text}");
    }
    assert!(!out.exists(), "a dry run writes nothing");
    // Without tiles, a task is a frame and there is nothing to merge; the
    // frames and picture's name come from the scene and -O.
    let o = farm(
        &dir,
        &[
            "slurm",
            "flight.ray",
            "-O",
            "x/anim.exr",
            "--out",
            "o",
            "--dry-run",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("#SBATCH --array=0-2\n"), "{text}");
    assert!(
        text.contains(&format!(" flight.ray -O {}/o/anim.exr \\", dir.display())),
        "{text}"
    );
    // (Not "merge" alone: the checkout's own path may hold the word.)
    assert!(!text.contains(".merge.sbatch"), "{text}");
    assert!(!text.contains("-merge\n"), "{text}");
}

#[test]
fn mistakes_are_found_before_anything_is_submitted() {
    let dir = scratch("mistakes");
    std::fs::write(dir.join("bad.ray"), "screen 40 48\nsphere eyep 1 2 3\n").unwrap();
    let o = farm(&dir, &["slurm", "bad.ray", "--tiles", "2", "--out", "o"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).starts_with("rayshade-farm: bad.ray:2:8: error: expected a number"),
        "{}",
        stderr(&o)
    );
    let usage = |args: &[&str], says: &str| {
        let o = farm(&dir, args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(!dir.join("o").exists());
    };
    usage(
        &["slurm", "flight.ray", "--tiles", "0", "--out", "o"],
        "--tiles takes a number of tiles, from 1, not `0`",
    );
    usage(
        &["slurm", "flight.ray", "--tiles", "2"],
        "--out DIR is needed",
    );
    usage(
        &["slurm", "flight.ray", "-c", "--out", "o"],
        "-c is not needed",
    );
    usage(
        &[
            "slurm",
            "flight.ray",
            "--frames",
            "1-2",
            "-N",
            "2",
            "--out",
            "o",
        ],
        "not both",
    );
    usage(
        &["slurm", "flight.ray", "--tiles", "49", "--out", "o"],
        "49 tiles cannot be cut from a frame 48 rows high",
    );
    usage(
        &[
            "slurm",
            "flight.ray",
            "--frames",
            "0-5",
            "-O",
            "a.rle",
            "--out",
            "o",
        ],
        "RLE file",
    );
    usage(&["slurm", "flight.ray", "-Z", "--out", "o"], "-Z");
    usage(&["condor", "flight.ray"], "unknown scheduler `condor`");
    let o = farm(&dir, &["slurm", "missing.ray", "--out", "o"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("cannot read missing.ray"),
        "{}",
        stderr(&o)
    );
}

/// A stand-in for `sbatch` in `dir/bin`: its first `failures` calls print
/// `error` and fail, the later ones print job numbers from 4242 on. Each
/// call's arguments are appended to `dir/calls`.
fn fake_sbatch(dir: &Path, failures: usize, error: &str) -> PathBuf {
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let script = bin.join("sbatch");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\n\
             echo \"$*\" >> '{calls}'\n\
             n=$(wc -l < '{calls}')\n\
             if [ \"$n\" -le {failures} ]; then echo 'sbatch: error: {error}' >&2; exit 1; fi\n\
             echo $((4241 + n - {failures}))\n",
            calls = dir.join("calls").display(),
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    bin
}

fn farm_with_sbatch(dir: &Path, bin: &Path, args: &[&str]) -> Output {
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = Command::new(env!("CARGO_BIN_EXE_rayshade-farm"))
        .current_dir(dir)
        .env("PATH", path)
        .args(args)
        .output()
        .unwrap();
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    o
}

#[test]
fn a_controller_out_of_reach_is_tried_again_and_other_refusals_are_not() {
    let args = ["slurm", "flight.ray", "--tiles", "2", "--out", "o"];
    let calls = |dir: &Path| std::fs::read_to_string(dir.join("calls")).unwrap();

    // Twice out of reach, then the render job and its merge job go in.
    let dir = scratch("unreachable");
    let bin = fake_sbatch(
        &dir,
        2,
        "Batch job submission failed: Unable to contact slurm controller (connect failure)",
    );
    let o = farm_with_sbatch(&dir, &bin, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stderr(&o)
            .matches("rayshade-farm: sbatch could not reach the Slurm controller; trying again in ")
            .count(),
        2,
        "{}",
        stderr(&o)
    );
    assert!(
        stdout(&o).contains("submitted flight as job 4242 "),
        "{}",
        stdout(&o)
    );
    assert!(
        stdout(&o).contains("submitted flight-merge as job 4243,"),
        "{}",
        stdout(&o)
    );
    let calls_made = calls(&dir);
    assert_eq!(calls_made.lines().count(), 4, "{calls_made}");
    assert!(
        calls_made
            .lines()
            .nth(3)
            .unwrap()
            .contains("--dependency=afterok:4242")
    );

    // A refusal by a controller that was reached is final: one call, and
    // its message passed on.
    let dir = scratch("refused");
    let bin = fake_sbatch(
        &dir,
        1,
        "Batch job submission failed: Invalid partition name specified",
    );
    let o = farm_with_sbatch(&dir, &bin, &args);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("Invalid partition name specified"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("trying again"), "{}", stderr(&o));
    assert_eq!(calls(&dir).lines().count(), 1);
}
