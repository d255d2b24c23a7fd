//! The library's modules follow the pipeline from the bottom up: a module
//! may use modules of lower layers only, so there is no cycle and no import
//! running back up (ARCHITECTURE.md draws the same layers). Read from the
//! `crate::` paths of the sources; test code is left out, since tests may
//! reach anywhere.

use std::collections::BTreeSet;
use std::path::Path;

/// The layers, bottom first; modules of one layer may not use each other.
const LAYERS: &[&[&str]] = &[
    &["room"],
    &["math", "random", "fileio", "cancel", "fasthash", "memory"],
    &["model"],
    &["geom", "image", "light"],
    &["texture"],
    &["object"],
    &["scene"],
    &["shade"],
    &["render"],
    &["lang"],
    &["convert"],
    &["load", "job"],
];

/// Files of the library crate that are not layers: its root, the binary's
/// own modules that sit beside it, and test support.
const NOT_LAYERS: &[&str] = &["lib", "main", "cli", "corpus"];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The source without its `#[cfg(test)]` modules (which close the files
/// they are in, by this project's habit).
fn without_tests(text: &str) -> &str {
    match text.find("#[cfg(test)]\nmod ") {
        Some(i) => &text[..i],
        None => text,
    }
}

fn visit(dir: &Path, src: &Path, out: &mut Vec<(String, String)>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "bin") {
                visit(&p, src, out);
            }
            continue;
        }
        if p.extension().is_none_or(|x| x != "rs") || p.file_name().is_some_and(|n| n == "tests.rs")
        {
            continue;
        }
        let rel = p.strip_prefix(src).unwrap().to_string_lossy().into_owned();
        let top = rel
            .split('/')
            .next()
            .unwrap()
            .trim_end_matches(".rs")
            .to_string();
        if NOT_LAYERS.contains(&top.as_str()) {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let code = without_tests(&text);
        for (i, _) in code.match_indices("crate::") {
            let name: String = code[i + 7..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() && name != top {
                out.push((rel.clone(), format!("{top} -> {name}")));
            }
        }
    }
}

#[test]
fn modules_use_only_lower_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut uses = Vec::new();
    visit(&src, &src, &mut uses);
    assert!(uses.len() > 50, "only {} uses found", uses.len());
    let mut wrong = BTreeSet::new();
    for (file, edge) in &uses {
        let (from, to) = edge.split_once(" -> ").unwrap();
        match (layer_of(from), layer_of(to)) {
            (Some(a), Some(b)) if b < a => {}
            (None, _) => {
                wrong.insert(format!("{file}: module `{from}` is in no layer"));
            }
            (_, None) => {
                wrong.insert(format!("{file}: `{to}` is in no layer"));
            }
            _ => {
                wrong.insert(format!("{file}: {edge} runs sideways or back up"));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "{}",
        wrong.into_iter().collect::<Vec<_>>().join("\n")
    );
}
