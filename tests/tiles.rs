//! Tiles on one machine: `rayshade --tile I/N` (or `--tiles N --task K`)
//! and `rayshade-merge` give byte for byte the pictures of one `rayshade`
//! process, and merge refuses tiles that do not make whole frames, writing
//! nothing. (The same on a Slurm cluster is `tests/slurm.rs`.)

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

const SCENE: &str = include_str!("scenes/farm/flight.ray");

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-tiles-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("flight.ray"), SCENE).unwrap();
    d
}

fn run(program: &str, dir: &Path, args: &[&str]) -> Output {
    Command::new(program)
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn rayshade(dir: &Path, args: &[&str]) -> Output {
    let o = run(env!("CARGO_BIN_EXE_rayshade"), dir, args);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    o
}

fn merge(dir: &Path, args: &[&str]) -> Output {
    let o = run(env!("CARGO_BIN_EXE_rayshade-merge"), dir, args);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    o
}

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "{:?}: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The files of `dir` whose names contain `part`, sorted.
fn files_with(dir: &Path, part: &str) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(part))
        .collect();
    v.sort();
    v
}

#[test]
fn merged_tiles_are_the_whole_frames_bytes_whatever_the_number_of_tiles() {
    let dir = scratch("exact");
    ok(rayshade(&dir, &["-q", "-O", "whole.png", "flight.ray"]));
    for n in [1, 2, 3, 4, 7] {
        let sub = dir.join(format!("n{n}"));
        std::fs::create_dir_all(&sub).unwrap();
        for i in 1..=n {
            let tile = format!("{i}/{n}");
            ok(rayshade(
                &dir,
                &[
                    "-q",
                    "--tile",
                    &tile,
                    "-O",
                    &format!("n{n}/part.png"),
                    "flight.ray",
                ],
            ));
        }
        assert_eq!(
            files_with(&sub, ".rstile").len(),
            3 * n,
            "3 frames x {n} tiles"
        );
        let o = ok(merge(&dir, &["-O", "merged.png", &format!("n{n}")]));
        assert!(
            stderr(&o).contains(&format!("from {} tiles", 3 * n)),
            "{}",
            stderr(&o)
        );
        for f in 0..3 {
            let name = format!("{f:04}.png");
            assert!(
                read(&dir, &format!("merged.{name}")) == read(&dir, &format!("whole.{name}")),
                "{n} tiles, frame {f}"
            );
        }
    }
}

#[test]
fn array_tasks_pick_frames_and_tiles() {
    let dir = scratch("tasks");
    ok(rayshade(&dir, &["-q", "-O", "whole.png", "flight.ray"]));
    std::fs::create_dir_all(dir.join("tiles")).unwrap();
    // Task K is tile K % 4 + 1 of frame K / 4; SLURM_ARRAY_TASK_ID is
    // read for `--task slurm`.
    for k in 0..12 {
        let o = Command::new(env!("CARGO_BIN_EXE_rayshade"))
            .current_dir(&dir)
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .args(["-q", "--tiles", "4", "--task", "slurm", "-O", "tiles/a.png"])
            .arg("flight.ray")
            .output()
            .unwrap();
        ok(o);
    }
    assert!(dir.join("tiles/a.0001.tile-3-of-4.rstile").is_file());
    // The pictures go where the tiles were rendered for, unless -O says.
    ok(merge(&dir, &["-q", "tiles"]));
    for f in 0..3 {
        assert!(
            read(&dir, &format!("tiles/a.{f:04}.png")) == read(&dir, &format!("whole.{f:04}.png"))
        );
    }
    let o = rayshade(
        &dir,
        &["--tiles", "4", "--task", "12", "-O", "x.png", "flight.ray"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("task 12 is not in this run: it has 12 tasks (3 frames x 4 tiles)"),
        "{}",
        stderr(&o)
    );
    // Without tiles, a task is a frame, written as the whole run writes it.
    ok(rayshade(
        &dir,
        &["-q", "--task", "2", "-O", "frames.png", "flight.ray"],
    ));
    assert_eq!(files_with(&dir, "frames."), ["frames.0002.png"]);
    assert!(read(&dir, "frames.0002.png") == read(&dir, "whole.0002.png"));
    let o = Command::new(env!("CARGO_BIN_EXE_rayshade"))
        .current_dir(&dir)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .args(["--task", "slurm", "-O", "y.png", "flight.ray"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("SLURM_ARRAY_TASK_ID is not set"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn merged_pictures_are_exact_in_every_format_with_gamma_and_the_sample_map() {
    let dir = scratch("formats");
    let opts = ["-q", "-N", "1", "-G", "2.2", "-m", "-R", "32", "36"];
    for ext in ["exr", "ppm", "rle"] {
        let whole = format!("whole.{ext}");
        ok(rayshade(
            &dir,
            &[&opts[..], &["-O", &whole, "flight.ray"]].concat(),
        ));
    }
    for i in 1..=3 {
        let tile = format!("{i}/3");
        ok(rayshade(
            &dir,
            &[&opts[..], &["--tile", &tile, "-O", "t.png", "flight.ray"]].concat(),
        ));
    }
    for ext in ["exr", "ppm"] {
        ok(merge(&dir, &["-q", "-O", &format!("merged.{ext}"), "."]));
        assert!(
            read(&dir, &format!("merged.{ext}")) == read(&dir, &format!("whole.{ext}")),
            "{ext}"
        );
    }
    // RLE records the command and the date in its header: the pictures
    // agree.
    ok(merge(&dir, &["-q", "-O", "merged.rle", "."]));
    let raster = |name: &str| rayshade::image::read_raster(&dir.join(name)).unwrap();
    let (a, b) = (raster("merged.rle"), raster("whole.rle"));
    assert_eq!((a.width, a.height, a.channels), (32, 36, 4));
    assert!(a.data == b.data);
    // Standard output, as rayshade writes it there.
    let o = ok(merge(&dir, &["-q", "-O", "-", "--format", "ppm", "."]));
    assert!(o.stdout == read(&dir, "whole.ppm"));
}

#[test]
fn merge_refuses_tiles_that_do_not_make_the_frames_and_writes_nothing() {
    let dir = scratch("refusals");
    for i in 1..=4 {
        let tile = format!("{i}/4");
        ok(rayshade(
            &dir,
            &[
                "-q",
                "-N",
                "2",
                "--tile",
                &tile,
                "-O",
                "a.png",
                "flight.ray",
            ],
        ));
    }
    let tiles = files_with(&dir, ".rstile");
    assert_eq!(tiles.len(), 8);

    // A tile deleted: named, with its frame; nothing written.
    std::fs::rename(dir.join("a.0001.tile-3-of-4.rstile"), dir.join("kept")).unwrap();
    let o = merge(&dir, &["-O", "out.png", "."]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(
        stderr(&o),
        "rayshade-merge: cannot merge: 1 tile is missing\n  frame 1: tile 3 of 4 (a.0001.tile-3-of-4.rstile)\n"
    );
    assert!(files_with(&dir, "out").is_empty(), "no partial output");
    // Merging the complete frame alone is fine.
    ok(merge(&dir, &["-q", "--frames", "0", "-O", "out.png", "."]));
    assert_eq!(files_with(&dir, "out."), ["out.0000.png"]);
    std::fs::remove_file(dir.join("out.0000.png")).unwrap();
    std::fs::rename(dir.join("kept"), dir.join("a.0001.tile-3-of-4.rstile")).unwrap();

    // The same tile twice.
    std::fs::copy(
        dir.join("a.0000.tile-2-of-4.rstile"),
        dir.join("copy.rstile"),
    )
    .unwrap();
    let o = merge(&dir, &["-O", "out.png", "."]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("the tiles overlap: ./a.0000.tile-2-of-4.rstile and ./copy.rstile both hold tile 2 of 4 of frame 0 (rows 12 to 23)"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_file(dir.join("copy.rstile")).unwrap();

    // A tile of another scene.
    std::fs::create_dir_all(dir.join("other")).unwrap();
    std::fs::write(
        dir.join("other/flight.ray"),
        SCENE.replace("diffuse .7 .2 .2", "diffuse .2 .7 .2"),
    )
    .unwrap();
    ok(rayshade(
        &dir.join("other"),
        &[
            "-q",
            "-N",
            "2",
            "--tile",
            "2/4",
            "-O",
            "a.png",
            "flight.ray",
        ],
    ));
    let mut inputs: Vec<String> = tiles
        .iter()
        .filter(|t| !t.contains("0000.tile-2"))
        .cloned()
        .collect();
    inputs.push("other/a.0000.tile-2-of-4.rstile".into());
    let args: Vec<&str> = ["-O", "out.png"]
        .into_iter()
        .chain(inputs.iter().map(String::as_str))
        .collect();
    let o = merge(&dir, &args);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("the tiles disagree: a.0000.tile-1-of-4.rstile and other/a.0000.tile-2-of-4.rstile were rendered from different scenes"), "{e}");
    assert!(
        e.contains("rayshade -q -N 2 --tile 2/4 -O a.png flight.ray"),
        "{e}"
    );
    // Other settings.
    ok(rayshade(
        &dir.join("other"),
        &[
            "-q",
            "-N",
            "2",
            "-S",
            "2",
            "--tile",
            "2/4",
            "-O",
            "b.png",
            "../flight.ray",
        ],
    ));
    let args: Vec<&str> = ["-O", "out.png", "other/b.0000.tile-2-of-4.rstile"]
        .into_iter()
        .chain(tiles.iter().map(String::as_str))
        .collect();
    let o = merge(&dir, &args);
    assert!(
        stderr(&o).contains("were rendered with different settings"),
        "{}",
        stderr(&o)
    );

    // A tile cut short, and one that is not a tile at all.
    let bytes = read(&dir, "a.0000.tile-4-of-4.rstile");
    std::fs::write(
        dir.join("a.0000.tile-4-of-4.rstile"),
        &bytes[..bytes.len() - 100],
    )
    .unwrap();
    let o = merge(&dir, &["-O", "out.png", "."]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("a.0000.tile-4-of-4.rstile: the file is cut short"),
        "{}",
        stderr(&o)
    );
    std::fs::write(dir.join("a.0000.tile-4-of-4.rstile"), "P6\n").unwrap();
    let o = merge(&dir, &["-O", "out.png", "."]);
    assert!(
        stderr(&o).contains("a.0000.tile-4-of-4.rstile:1:1: error: not a tile file"),
        "{}",
        stderr(&o)
    );
    assert!(files_with(&dir, "out").is_empty(), "no partial output");
    let o = merge(&dir, &["-O", "out.png", "nothing-here"]);
    assert!(
        stderr(&o).contains("cannot read nothing-here"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn small_margins_leave_the_end_of_the_refinement_to_the_merge() {
    let dir = scratch("margin");
    let opts = ["-q", "-N", "1", "--tile-margin", "4"];
    ok(rayshade(
        &dir,
        &["-q", "-N", "1", "-O", "whole.png", "flight.ray"],
    ));
    std::fs::create_dir_all(dir.join("t")).unwrap();
    for i in 1..=3 {
        let tile = format!("{i}/3");
        ok(rayshade(
            &dir,
            &[&opts[..], &["--tile", &tile, "-O", "t/a.png", "flight.ray"]].concat(),
        ));
    }
    // From another folder: the merge goes on in the tiles' own, with the
    // scene their command names.
    let elsewhere = dir.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let o = ok(merge(&elsewhere, &["-O", "merged.png", "../t"]));
    let e = stderr(&o);
    assert!(
        e.contains("rayshade-merge: frame 0: its refinement may go on past pass 2, where the tiles' margins leave it: going on from there with flight.ray"),
        "{e}"
    );
    assert!(e.contains(", refining "), "{e}");
    assert!(read(&elsewhere, "merged.png") == read(&dir, "whole.png"));
    // A picture over one of its tiles is refused.
    let o = merge(
        &dir,
        &["-O", "t/a.tile-2-of-3.rstile", "--format", "png", "t"],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains(
            "refusing to write t/a.tile-2-of-3.rstile: it is the tile t/a.tile-2-of-3.rstile"
        ),
        "{}",
        stderr(&o)
    );

    // Tiles with margins that leave them at different passes.
    std::fs::create_dir_all(dir.join("mixed")).unwrap();
    ok(rayshade(
        &dir,
        &[
            "-q",
            "-N",
            "1",
            "--tile-margin",
            "4",
            "--tile",
            "1/2",
            "-O",
            "mixed/a.png",
            "flight.ray",
        ],
    ));
    ok(rayshade(
        &dir,
        &[
            "-q",
            "-N",
            "1",
            "--tile-margin",
            "8",
            "--tile",
            "2/2",
            "-O",
            "mixed/a.png",
            "flight.ray",
        ],
    ));
    let o = merge(&dir, &["-O", "mixed.png", "mixed"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("frame 0 cannot be merged: its tiles hold it as different passes of its refinement left it (mixed/a.tile-1-of-2.rstile: pass 2, mixed/a.tile-2-of-2.rstile: passes 3 to 4)"), "{}", stderr(&o));

    // The scene changed since: the merge cannot go on with it.
    std::fs::write(
        dir.join("flight.ray"),
        SCENE.replace("diffuse .7 .2 .2", "diffuse .2 .7 .2"),
    )
    .unwrap();
    let o = merge(&dir, &["-O", "changed.png", "t"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains(
            "the scene or a file it reads changed since the tiles were rendered (flight.ray in "
        ),
        "{}",
        stderr(&o)
    );
    assert!(files_with(&dir, "changed").is_empty());

    let o = rayshade(&dir, &["--tile", "1/49", "-O", "a.png", "flight.ray"]);
    assert!(
        stderr(&o).contains("49 tiles cannot be cut from a frame 48 rows high"),
        "{}",
        stderr(&o)
    );
    let o = rayshade(&dir, &["-N", "1", "--tile", "1/2", "flight.ray"]);
    assert!(
        stderr(&o).contains("give its name with -O"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn an_interrupted_tile_continues_to_the_same_bytes() {
    let dir = scratch("resume");
    let big = ["-q", "-N", "1", "-R", "240", "280"];
    ok(rayshade(
        &dir,
        &[&big[..], &["-O", "whole.png", "flight.ray"]].concat(),
    ));
    ok(rayshade(
        &dir,
        &[&big[..], &["--tile", "1/2", "-O", "t.png", "flight.ray"]].concat(),
    ));
    let tile = ["--tile", "2/2", "-O", "t.png", "flight.ray"];
    let mut interrupted = false;
    for delay in [100u64, 200, 400, 800] {
        let child = Command::new(env!("CARGO_BIN_EXE_rayshade"))
            .current_dir(&dir)
            .args(big)
            .args(tile)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay));
        let _ = Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status();
        let o = child.wait_with_output().unwrap();
        if o.status.success() {
            continue;
        }
        assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("of tile 2 of 2 of frame 0; the work done is kept in t.tile-2-of-2.rstile.rayshade-resume"), "{e}");
        assert!(e.contains("-c to continue"), "{e}");
        assert!(!dir.join("t.tile-2-of-2.rstile").exists());
        interrupted = true;
        break;
    }
    assert!(interrupted, "the tile always finished before the signal");
    // --continue-if-saved continues; the state is then gone.
    ok(rayshade(
        &dir,
        &[&big[..], &["--continue-if-saved"], &tile[..]].concat(),
    ));
    assert!(!dir.join("t.tile-2-of-2.rstile.rayshade-resume").exists());
    ok(merge(&dir, &["-q", "-O", "merged.png", "."]));
    assert!(read(&dir, "merged.png") == read(&dir, "whole.png"));
    // With nothing saved it starts afresh; with another render's state it
    // says so and starts afresh too.
    std::fs::write(dir.join("t.tile-2-of-2.rstile.rayshade-resume"), "stale").unwrap();
    let o = ok(rayshade(
        &dir,
        &[
            "-N",
            "1",
            "-R",
            "240",
            "280",
            "--continue-if-saved",
            "--tile",
            "2/2",
            "-O",
            "t.png",
            "flight.ray",
        ],
    ));
    assert!(
        stderr(&o).contains(
            "rayshade: warning: cannot continue from t.tile-2-of-2.rstile.rayshade-resume: "
        ),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("; starting afresh"), "{}", stderr(&o));
}
