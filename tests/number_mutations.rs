//! A property test of the whole command: the numbers of real scenes (the
//! project's own, and the shared conformance corpus's when it is there)
//! scaled by 1e300 or 1e-300, set to 0 or to the largest doubles, or made
//! NaN, never crash or hang it. Every run ends, within a time bound, with
//! a picture or a clear refusal: status 0 to 3, never a panic or a signal.
//! Seeds are fixed, so a failure reproduces.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rayshade::random::Drand48;

#[path = "../src/corpus.rs"]
mod corpus;

/// Longest one run may take at 16x16 (they take milliseconds).
const DEADLINE: Duration = Duration::from_secs(30);

fn scenes() -> Vec<PathBuf> {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut folders = vec![here.join("examples"), here.join("tests/scenes/features")];
    if let Some(root) = corpus::find("mutated_numbers_never_crash_the_renderer", "scenes") {
        folders.extend(std::fs::read_dir(root).unwrap().flatten().map(|e| e.path()));
    }
    let mut out: Vec<PathBuf> = folders
        .iter()
        .flat_map(|f| std::fs::read_dir(f).unwrap().flatten().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|e| e == "ray") && !p.to_string_lossy().ends_with(".def.ray")
        })
        .collect();
    out.sort();
    out
}

/// Where the numbers of `text` are: runs of digits and dots (with an
/// exponent) that do not continue a name.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = (b[i].is_ascii_digit()
            || (b[i] == b'.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)))
            && (i == 0
                || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.'));
        if !starts {
            i += 1;
            continue;
        }
        let start = i;
        while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
            i += 1;
        }
        if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
            let mut j = i + 1;
            if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
                j += 1;
            }
            if j < b.len() && b[j].is_ascii_digit() {
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                i = j;
            }
        }
        // A number followed by a letter is part of a name (`f30.h`).
        if i < b.len() && (b[i].is_ascii_alphabetic() || b[i] == b'_') {
            continue;
        }
        out.push((start, i));
    }
    out
}

/// `text` with a few of its numbers replaced by extreme ones.
fn mutate(text: &str, rng: &mut Drand48) -> String {
    let spots = numbers(text);
    if spots.is_empty() {
        return text.to_string();
    }
    let pick = |rng: &mut Drand48, n: usize| ((rng.next_f64() * n as f64) as usize).min(n - 1);
    let mut chosen: Vec<usize> = (0..1 + pick(rng, 4))
        .map(|_| pick(rng, spots.len()))
        .collect();
    chosen.sort_unstable();
    chosen.dedup();
    let mut out = String::with_capacity(text.len() + 64);
    let mut at = 0;
    for &k in &chosen {
        let (s, e) = spots[k];
        out.push_str(&text[at..s]);
        let n = &text[s..e];
        let new = match pick(rng, 6) {
            0 => format!("{n}e300"),
            1 => format!("{n}e-300"),
            2 => "0".to_string(),
            3 => "1e308".to_string(),
            4 => "(0/0)".to_string(),
            _ => "(1e308*10)".to_string(),
        };
        out.push_str(&new);
        at = e;
    }
    out.push_str(&text[at..]);
    out
}

#[test]
fn the_numbers_found_are_the_scenes_numbers() {
    let t = "sphere 1.5 -2 .25 3e-2 f30.h x2 #include \"a1.h\"";
    let found: Vec<&str> = numbers(t).iter().map(|&(s, e)| &t[s..e]).collect();
    assert_eq!(found, ["1.5", "2", ".25", "3e-2"]);
}

#[test]
fn mutated_numbers_never_crash_the_renderer() {
    let mut rng = Drand48::new(314);
    let scratch = std::env::temp_dir().join(format!("rayshade-mutnum-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();
    let mut runs = 0;
    let mut rendered = 0;
    for scene in scenes() {
        let text = std::fs::read_to_string(&scene).unwrap();
        let dir = scene.parent().unwrap();
        for round in 0..6 {
            let mutant = mutate(&text, &mut rng);
            let name = format!(
                "{}-{round}.ray",
                scene.file_stem().unwrap().to_string_lossy()
            );
            // Written beside nothing the scene reads: the scene's own folder
            // is the working directory, so its data files are found.
            let file = scratch.join(&name);
            std::fs::write(&file, &mutant).unwrap();
            let out = scratch.join("out.png");
            let mut child = Command::new(env!("CARGO_BIN_EXE_rayshade"))
                .current_dir(dir)
                .args(["-q", "-R", "16", "16", "-N", "1", "-O"])
                .arg(&out)
                .arg(&file)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            let start = Instant::now();
            let status = loop {
                if let Some(s) = child.try_wait().unwrap() {
                    break s;
                }
                if start.elapsed() > DEADLINE {
                    let _ = child.kill();
                    let _ = child.wait();
                    panic!("{name} (from {}) ran over {DEADLINE:?}", scene.display());
                }
                std::thread::sleep(Duration::from_millis(5));
            };
            let mut err = String::new();
            let _ = child.stderr.take().unwrap().read_to_string(&mut err);
            let code = status.code();
            assert!(
                matches!(code, Some(0..=3)) && !err.contains("panicked"),
                "{name} (from {}): status {code:?}\n{err}\nscene kept at {}",
                scene.display(),
                file.display()
            );
            rendered += usize::from(code == Some(0));
            runs += 1;
            let _ = std::fs::remove_file(&file);
            let _ = std::fs::remove_file(&out);
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    assert!(runs >= 30, "only {runs} runs");
    // Extreme numbers do not make everything a refusal: many still render.
    assert!(rendered * 5 >= runs, "only {rendered} of {runs} rendered");
}
