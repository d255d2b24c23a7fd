//! Running one case: render with the rayshade binary, compare with the
//! reference, write the images the report shows.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::cases::Case;
use crate::metric;

/// Amplification of the difference images.
pub const DIFF_GAIN: f64 = 8.0;
/// How much of rayshade's standard error is kept for the report.
const STDERR_KEEP: usize = 16 * 1024;

/// Where things are.
#[derive(Clone, Debug)]
pub struct Setup {
    pub rayshade: PathBuf,
    /// Folder of cases.tsv (scenes/ and ref/ are inside).
    pub corpus: PathBuf,
    /// Absolute output folder.
    pub out: PathBuf,
    pub timeout: Duration,
}

/// Images of a case, relative to the output folder.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Images {
    pub reference: Option<String>,
    pub ours: Option<String>,
    pub diff: Option<String>,
}

/// What happened to one case.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outcome {
    pub passed: bool,
    pub psnr: Option<f64>,
    pub bad: Option<f64>,
    /// Wall time of the render.
    pub seconds: f64,
    /// Why it failed (None when it passed).
    pub reason: Option<String>,
    /// Tail of rayshade's standard error.
    pub stderr: String,
    pub images: Images,
}

/// Relative (to the output folder) names of a case's files.
pub fn file_names(case: &Case) -> (String, String, String) {
    let base = format!("{}/{}.{}", case.suite, case.scene, case.mode);
    (
        format!("{base}.png"),
        format!("{base}.ref.png"),
        format!("{base}.diff.png"),
    )
}

/// Files `stem.NNNN.png` beside `path = stem.png`, in frame order.
fn numbered_frames(path: &std::path::Path) -> Vec<PathBuf> {
    let (Some(dir), Some(stem)) = (path.parent(), path.file_stem()) else {
        return Vec::new();
    };
    let prefix = format!("{}.", stem.to_string_lossy());
    let mut frames: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let number = name.strip_prefix(&prefix)?.strip_suffix(".png")?;
            if number.is_empty() || !number.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            Some((number.parse().ok()?, e.path()))
        })
        .collect();
    frames.sort();
    frames.into_iter().map(|(_, p)| p).collect()
}

pub fn run_case(case: &Case, setup: &Setup) -> Outcome {
    let mut out = Outcome::default();
    let (ours_rel, ref_rel, diff_rel) = file_names(case);
    let ours = setup.out.join(&ours_rel);
    let ref_copy = setup.out.join(&ref_rel);
    let diff = setup.out.join(&diff_rel);
    if let Some(dir) = ours.parent()
        && let Err(e) = std::fs::create_dir_all(dir)
    {
        out.reason = Some(format!("cannot create {}: {e}", dir.display()));
        return out;
    }
    // Stale files from an earlier run must not pass for this one's.
    for f in [&ours, &ref_copy, &diff] {
        let _ = std::fs::remove_file(f);
    }
    for f in numbered_frames(&ours) {
        let _ = std::fs::remove_file(f);
    }
    if std::fs::copy(&case.reference, &ref_copy).is_ok() {
        out.images.reference = Some(ref_rel);
    }

    let scene = case.scene_file(&setup.corpus);
    let (Some(dir), Some(file)) = (scene.parent(), scene.file_name()) else {
        out.reason = Some(format!("bad scene path {}", scene.display()));
        return out;
    };
    if !scene.is_file() {
        out.reason = Some(format!("scene file {} is missing", scene.display()));
        return out;
    }
    let mut args = case.args.clone();
    args.push("-O".to_string());
    args.push(ours.display().to_string());
    args.push(file.to_string_lossy().into_owned());
    let run = run_with_timeout(&setup.rayshade, &args, dir, setup.timeout);
    out.seconds = run.seconds;
    out.stderr = run.stderr;
    if let Err(e) = run.status {
        out.reason = Some(e);
        if ours.exists() {
            out.images.ours = Some(ours_rel);
        }
        return out;
    }
    // An animation writes one numbered file per frame. Rayshade's generic
    // output rewrote its one file every frame, so the reference picture is
    // the last frame.
    if !ours.exists()
        && let Some(last) = numbered_frames(&ours).last()
        && let Err(e) = std::fs::rename(last, &ours)
    {
        out.reason = Some(format!("cannot move {} into place: {e}", last.display()));
        return out;
    }
    if !ours.exists() {
        out.reason = Some("rayshade exited successfully but wrote no image".to_string());
        return out;
    }
    out.images.ours = Some(ours_rel);
    match compare(&ours, &case.reference, &diff) {
        Ok((psnr, bad)) => {
            out.psnr = Some(psnr);
            out.bad = Some(bad);
            out.images.diff = Some(diff_rel);
            out.reason = verdict(case, psnr, bad);
            out.passed = out.reason.is_none();
        }
        Err(e) => out.reason = Some(e),
    }
    out
}

/// Why a comparison fails the case's limits, or None when it passes.
fn verdict(case: &Case, psnr: f64, bad: f64) -> Option<String> {
    let mut why = Vec::new();
    if bad > case.max_bad_blocks {
        why.push(format!(
            "{:.2}% bad blocks (limit {}%)",
            bad * 100.0,
            case.max_bad_blocks * 100.0
        ));
    }
    if let Some(min) = case.min_psnr
        && psnr < min
    {
        why.push(format!("PSNR {psnr:.2} dB (at least {min} dB needed)"));
    }
    (!why.is_empty()).then(|| why.join(", "))
}

/// PSNR and bad-block share of `ours` against `reference`; writes the
/// amplified difference to `diff`.
pub fn compare(ours: &Path, reference: &Path, diff: &Path) -> Result<(f64, f64), String> {
    let a = metric::load_rgb(ours)?;
    let b = metric::load_rgb(reference)?;
    if (a.width, a.height) != (b.width, b.height) {
        return Err(format!(
            "size {}x{} differs from the reference's {}x{}",
            a.width, a.height, b.width, b.height
        ));
    }
    let psnr = metric::psnr(&a, &b);
    let bad = metric::bad_block_share(&a, &b);
    metric::diff_image(&a, &b, DIFF_GAIN)
        .save(diff)
        .map_err(|e| format!("cannot write {}: {e}", diff.display()))?;
    Ok((psnr, bad))
}

pub struct RunResult {
    pub status: Result<(), String>,
    pub stderr: String,
    pub seconds: f64,
}

/// Run `exe args` in `dir`, killing it after `timeout`.
pub fn run_with_timeout(exe: &Path, args: &[String], dir: &Path, timeout: Duration) -> RunResult {
    let start = Instant::now();
    let spawned = Command::new(exe)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn();
    let mut child = match spawned {
        Ok(c) => c,
        Err(e) => {
            return RunResult {
                status: Err(format!("cannot run {}: {e}", exe.display())),
                stderr: String::new(),
                seconds: 0.0,
            };
        }
    };
    // Drain standard error on a thread so a chatty child cannot block on a
    // full pipe while we wait for it.
    let reader = child.stderr.take().map(|mut pipe| {
        std::thread::spawn(move || {
            let mut kept: Vec<u8> = Vec::new();
            let mut buf = [0u8; 8192];
            while let Ok(n) = pipe.read(&mut buf) {
                if n == 0 {
                    break;
                }
                kept.extend_from_slice(&buf[..n]);
                if kept.len() > 2 * STDERR_KEEP {
                    kept.drain(..kept.len() - STDERR_KEEP);
                }
            }
            kept
        })
    });
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break Ok(s),
            Ok(None) if start.elapsed() >= timeout => {
                let _ = child.kill();
                let _ = child.wait();
                break Err(format!("timed out after {} s", timeout.as_secs()));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(10)),
            Err(e) => break Err(format!("waiting for rayshade failed: {e}")),
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    let mut kept = reader.and_then(|h| h.join().ok()).unwrap_or_default();
    if kept.len() > STDERR_KEEP {
        kept.drain(..kept.len() - STDERR_KEEP);
    }
    let stderr = String::from_utf8_lossy(&kept).into_owned();
    let status = match status {
        Ok(s) if s.success() => Ok(()),
        Ok(s) => {
            let last = failure_line(&stderr);
            let how = match s.code() {
                Some(c) => format!("exit status {c}"),
                None => format!("killed ({s})"),
            };
            Err(if last.is_empty() {
                format!("rayshade failed: {how}")
            } else {
                format!("rayshade failed: {how}: {last}")
            })
        }
        Err(e) => Err(e),
    };
    RunResult {
        status,
        stderr,
        seconds,
    }
}

/// The line of standard error that best says why a render failed: the
/// first mentioning an error (diagnostics put source excerpts and carets
/// after it), else the last line with any word in it.
pub fn failure_line(stderr: &str) -> &str {
    let lines = || stderr.lines().map(str::trim);
    lines()
        .find(|l| l.to_ascii_lowercase().contains("error"))
        .or_else(|| lines().rev().find(|l| l.chars().any(char::is_alphanumeric)))
        .unwrap_or("")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_case_needs_both_of_its_limits() {
        let text = "suite\tscene\tmode\targs\treference\tmax_bad_blocks\tmin_psnr\n\
            a\tb\tnojitter\t\tr.png\t0.02\t35\n";
        let case = &crate::cases::parse_cases(text, Path::new("")).unwrap()[0];
        assert_eq!(verdict(case, 40.0, 0.02), None);
        let psnr = verdict(case, 34.9, 0.0).expect("PSNR too low");
        assert!(
            psnr.contains("34.90 dB") && psnr.contains("35 dB"),
            "{psnr}"
        );
        let bad = verdict(case, 99.0, 0.021).expect("too many bad blocks");
        assert!(bad.contains("2.10% bad blocks (limit 2%)"), "{bad}");
        assert!(verdict(case, 20.0, 0.5).unwrap().contains(", "));
    }

    fn sh(script: &str, timeout: Duration) -> RunResult {
        let args = vec!["-c".to_string(), script.to_string()];
        run_with_timeout(Path::new("/bin/sh"), &args, Path::new("/"), timeout)
    }

    #[test]
    fn success_and_stderr() {
        if !Path::new("/bin/sh").exists() {
            return;
        }
        let r = sh("echo hello >&2; pwd >&2", Duration::from_secs(30));
        assert_eq!(r.status, Ok(()));
        // The child runs in the folder it was given.
        assert_eq!(r.stderr, "hello\n/\n");
    }

    #[test]
    fn failure_reports_the_last_stderr_line() {
        if !Path::new("/bin/sh").exists() {
            return;
        }
        let r = sh(
            "echo first >&2; echo 'syntax error' >&2; exit 3",
            Duration::from_secs(30),
        );
        assert_eq!(
            r.status,
            Err("rayshade failed: exit status 3: syntax error".to_string())
        );
    }

    #[test]
    fn failure_line_skips_source_excerpts() {
        let diag =
            "rayshade: a.ray:7:1: error: Plane is not supported\n    7 | plane\n      | ^^^^^\n";
        assert_eq!(
            failure_line(diag),
            "rayshade: a.ray:7:1: error: Plane is not supported"
        );
        assert_eq!(
            failure_line("starting\nsegmentation fault\n  ---\n"),
            "segmentation fault"
        );
        assert_eq!(failure_line(" \n"), "");
    }

    #[test]
    fn timeout_kills() {
        if !Path::new("/bin/sh").exists() {
            return;
        }
        let r = sh("exec sleep 30", Duration::from_millis(200));
        assert_eq!(r.status, Err("timed out after 0 s".to_string()));
        assert!(r.seconds < 10.0);
    }

    #[test]
    fn big_stderr_does_not_block() {
        if !Path::new("/bin/sh").exists() {
            return;
        }
        // About 200 kB, far more than a pipe buffer holds.
        let r = sh(
            "i=0; while [ $i -lt 20000 ]; do echo line $i >&2; i=$((i+1)); done",
            Duration::from_secs(120),
        );
        assert_eq!(r.status, Ok(()));
        assert!(r.stderr.len() <= STDERR_KEEP);
        assert!(r.stderr.ends_with("line 19999\n"));
    }

    #[test]
    fn missing_binary() {
        let r = run_with_timeout(
            Path::new("/no/such/rayshade"),
            &[],
            Path::new("/"),
            Duration::from_secs(1),
        );
        let e = r.status.expect_err("must fail");
        assert!(e.contains("/no/such/rayshade"), "{e}");
    }

    #[test]
    fn compare_writes_diff_and_checks_size() {
        let dir = std::env::temp_dir().join(format!("conformance-cmp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let a = image::RgbImage::from_pixel(8, 8, image::Rgb([10, 20, 30]));
        let mut b = a.clone();
        // 4 pixels of one block +255 in red: mean +0.25 (bad); 1 of 4 blocks.
        for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            b.put_pixel(x, y, image::Rgb([255, 20, 30]));
        }
        let (pa, pb, pd) = (dir.join("a.png"), dir.join("b.png"), dir.join("d.png"));
        a.save(&pa).expect("a");
        b.save(&pb).expect("b");
        let (psnr, bad) = compare(&pa, &pb, &pd).expect("compare");
        assert_eq!(bad, 0.25);
        // MSE = 4 * (245/255)^2 / 192.
        let mse = 4.0 * (245.0f64 / 255.0).powi(2) / 192.0;
        assert!((psnr - 10.0 * (1.0 / mse).log10()).abs() < 1e-9);
        assert!(pd.exists());
        let small = image::RgbImage::new(4, 8);
        small.save(&pb).expect("small");
        let e = compare(&pa, &pb, &pd).expect_err("size");
        assert!(e.contains("8x8") && e.contains("4x8"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
