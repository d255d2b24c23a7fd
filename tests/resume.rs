//! Interrupting a render with SIGINT saves the work done; `-c` finishes it
//! with exactly the bytes an uninterrupted render writes.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rayshade"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-resume-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SCENE: &str = "
sample 3 jitter
light .7 area -4 -4 8  4 -4 8 4  -4 4 8 4
plane ambient .1 .1 .1 diffuse .6 .6 .6 reflect .3 specular .5 .5 .5 0 0 0 0 0 1
	texture checker diffuse .9 .2 .1
sphere ambient .1 .1 .1 diffuse .2 .2 .6 specular .9 .9 .9 reflect .7 1.5 0 0 1.5
sphere ambient .1 .1 .1 diffuse .7 .7 .2 1 2.5 1 1 texture marble stone.map
";

/// The colormap SCENE reads, brighter with `lift`.
fn colormap(lift: u32) -> String {
    (0..256)
        .map(|i| format!("{i} {} {}\n", (i + lift).min(255), i / 2))
        .collect()
}

fn render(dir: &Path, res: u32, extra: &[&str]) -> std::process::Output {
    bin()
        .current_dir(dir)
        .args(["-q", "-R", &res.to_string(), &res.to_string()])
        .args(extra)
        .args(["-O", "out.png", "s.ray"])
        .output()
        .unwrap()
}

#[test]
fn interrupted_render_continues_to_identical_bytes() {
    let dir = scratch("int");
    std::fs::write(dir.join("s.ray"), SCENE).unwrap();
    std::fs::write(dir.join("stone.map"), colormap(0)).unwrap();
    // Find a size and delay at which the signal arrives mid-render.
    for (res, delay_ms) in [(300u32, 150u64), (500, 200), (800, 300), (1200, 400)] {
        let reference = render(&dir, res, &[]);
        assert!(reference.status.success());
        // The complete picture stays at the output name while the same
        // render is done again and interrupted.
        let expected = std::fs::read(dir.join("out.png")).unwrap();

        let child = bin()
            .current_dir(&dir)
            .args([
                "-q",
                "-R",
                &res.to_string(),
                &res.to_string(),
                "-O",
                "out.png",
                "s.ray",
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        let o = child.wait_with_output().unwrap();
        if o.status.success() {
            // Finished before the signal: try a bigger render.
            continue;
        }
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "{err}");
        assert!(err.contains("interrupted") && err.contains("-c"), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        // The earlier picture is untouched; the finished part is a valid
        // picture of the right size beside it, and the message says where.
        assert!(std::fs::read(dir.join("out.png")).unwrap() == expected);
        let partial = image::open(dir.join("out.partial.png")).unwrap();
        assert_eq!(partial.width(), res);
        assert!(err.contains("out.partial.png"), "{err}");
        assert!(dir.join("out.png.rayshade-resume").exists());

        // A different scene is refused.
        std::fs::write(dir.join("other.ray"), "sphere 1 0 0 0\n").unwrap();
        let refused = bin()
            .current_dir(&dir)
            .args([
                "-q",
                "-c",
                "-R",
                &res.to_string(),
                &res.to_string(),
                "-O",
                "out.png",
                "other.ray",
            ])
            .output()
            .unwrap();
        assert!(!refused.status.success());
        assert!(String::from_utf8_lossy(&refused.stderr).contains("differ"));
        // So is the same scene once a file it reads has changed.
        std::fs::write(dir.join("stone.map"), colormap(40)).unwrap();
        let refused = render(&dir, res, &["-c"]);
        assert!(!refused.status.success());
        assert!(String::from_utf8_lossy(&refused.stderr).contains("differ"));
        std::fs::write(dir.join("stone.map"), colormap(0)).unwrap();

        let resumed = render(&dir, res, &["-c"]);
        assert!(
            resumed.status.success(),
            "{}",
            String::from_utf8_lossy(&resumed.stderr)
        );
        assert!(
            std::fs::read(dir.join("out.png")).unwrap() == expected,
            "continued render differs"
        );
        assert!(
            !dir.join("out.png.rayshade-resume").exists(),
            "resume state left behind"
        );
        assert!(
            !dir.join("out.partial.png").exists(),
            "partial picture left behind"
        );
        return;
    }
    panic!("every render finished before the signal arrived");
}

#[test]
fn continue_without_an_interrupted_render_is_an_error() {
    let dir = scratch("none");
    std::fs::write(dir.join("s.ray"), "sphere 1 0 0 0\n").unwrap();
    let o = render(&dir, 16, &["-c"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nothing to continue"));
}

/// A cancel can land in the middle of a row (two threads; the first to
/// report enough progress cancels while the other is still working). What
/// is continued must give exactly the uninterrupted frame, in a scene whose
/// pixels depend on the shadow cache they were rendered with.
#[test]
fn cancelled_frame_continues_to_the_same_pixels() {
    use rayshade::{Overrides, RenderSettings, Renderer};
    use std::sync::atomic::{AtomicBool, Ordering};

    let text = include_str!("scenes/goblet.ray");
    let parsed = rayshade::load_scene("goblet.ray", text, &Default::default()).unwrap();
    let settings = RenderSettings::resolve(&parsed.scene.settings, &Overrides::default()).unwrap();
    let renderer = Renderer::new(&parsed.scene, &settings).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (whole, _) = pool.install(|| renderer.render_frame(0, &|_| {}));
    let width = whole.width;
    let mut cancelled = 0;
    for rows in [1, 3, 7, 12, 20, 40, 70, 101, 130, 150] {
        let cancel = AtomicBool::new(false);
        let progress = |p: rayshade::render::Progress| {
            if p.pass == 0 && p.done >= rows * width {
                cancel.store(true, Ordering::Relaxed);
            }
        };
        let ck = match pool.install(|| renderer.render_frame_resumable(0, &progress, &cancel, None))
        {
            Ok(_) => continue,
            Err(ck) => ck,
        };
        cancelled += 1;
        let never = AtomicBool::new(false);
        let (resumed, _) = pool
            .install(|| renderer.render_frame_resumable(0, &|_| {}, &never, Some(*ck)))
            .expect("not cancelled");
        assert!(
            resumed.pixels == whole.pixels,
            "stopped after {rows} rows: pixels differ"
        );
    }
    assert!(cancelled >= 5, "only {cancelled} renders were cancelled");
}

/// Interrupts during a refinement pass keep the pixels of that pass done
/// so far: each continued run has fewer left, so repeated interrupts still
/// finish the frame, and it is the uninterrupted one.
#[test]
fn interrupts_within_a_refinement_pass_keep_its_progress() {
    use rayshade::render::Checkpoint;
    use rayshade::{Overrides, RenderSettings, Renderer};
    use std::sync::atomic::{AtomicBool, Ordering};

    let text = include_str!("scenes/goblet.ray");
    let parsed = rayshade::load_scene("goblet.ray", text, &Default::default()).unwrap();
    let overrides = Overrides {
        samples: Some(4),
        ..Default::default()
    };
    let settings = RenderSettings::resolve(&parsed.scene.settings, &overrides).unwrap();
    let renderer = Renderer::new(&parsed.scene, &settings).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (whole, _) = pool.install(|| renderer.render_frame(0, &|_| {}));
    let mut resume: Option<Checkpoint> = None;
    let mut left = Vec::new();
    let frame = loop {
        let cancel = AtomicBool::new(false);
        // Stop after 50 more supersampled pixels of the first refinement.
        let progress = |p: rayshade::render::Progress| {
            if p.pass == 1 && p.done >= 50 {
                cancel.store(true, Ordering::Relaxed);
            }
        };
        match pool.install(|| renderer.render_frame_resumable(0, &progress, &cancel, resume.take()))
        {
            Ok((frame, _)) => break frame,
            Err(ck) if ck.round == 1 => {
                left.push(ck.todo.len());
                resume = Some(*ck);
            }
            // A cancel that lands while the first refinement's last pixels
            // are being finished stops the frame as the next pass starts
            // (the flag stays set); the next run has nothing to cancel.
            Err(ck) => {
                assert_eq!(ck.round, 2, "stopped right after the first refinement");
                resume = Some(*ck);
            }
        }
        assert!(left.len() < 1000, "no progress: {left:?}");
    };
    assert!(left.len() >= 3, "interrupted only {} times", left.len());
    assert!(left.windows(2).all(|w| w[1] < w[0]), "{left:?}");
    assert!(frame.pixels == whole.pixels, "continued frame differs");
}
