//! Every scene of the shared conformance corpus parses without error.
//! (Rendering them and comparing pictures is the conformance runner's job.)

use rayshade::{LoadOptions, load_scene};

#[path = "../src/corpus.rs"]
mod corpus;

#[test]
fn every_conformance_scene_parses() {
    let Some(root) = corpus::find("every_conformance_scene_parses", "scenes") else {
        return;
    };
    let suites = std::fs::read_dir(&root).unwrap();
    let mut count = 0;
    let mut failures = Vec::new();
    // Scenes name their data files relative to their folder, so each is
    // parsed from there. This is the only test in this binary, so changing
    // the working directory does not race with another test.
    let here = std::env::current_dir().unwrap();
    for suite in suites.flatten() {
        let mut files: Vec<_> = std::fs::read_dir(suite.path())
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .collect();
        files.sort();
        for f in files {
            let name = f.file_name().unwrap().to_string_lossy().into_owned();
            // glass.def.ray is an include file, not a scene.
            if !name.ends_with(".ray") || name.ends_with(".def.ray") {
                continue;
            }
            std::env::set_current_dir(suite.path()).unwrap();
            let text = std::fs::read_to_string(&f).unwrap();
            if let Err(e) = load_scene(&name, &text, &LoadOptions::default()) {
                failures.push(format!("{}: {e}", f.display()));
            }
            count += 1;
        }
    }
    std::env::set_current_dir(here).unwrap();
    assert!(count >= 70, "only {count} scenes found");
    assert!(
        failures.is_empty(),
        "{} scenes failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
