//! The case list (cases.tsv) and the known-failures list.

use std::path::{Path, PathBuf};

use crate::metric::MAX_BAD_SHARE;

/// One row of cases.tsv.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    pub suite: String,
    pub scene: String,
    pub mode: String,
    /// Command-line options, split on whitespace.
    pub args: Vec<String>,
    /// Reference image, resolved against the folder of cases.tsv.
    pub reference: PathBuf,
    /// The C program's time, if given.
    pub c_seconds: Option<f64>,
    /// The case passes when at most this share of blocks is bad
    /// (`max_bad_blocks`; the metric's default when the column is absent
    /// or empty).
    pub max_bad_blocks: f64,
    /// And, where given, when its PSNR is at least this (`min_psnr`).
    pub min_psnr: Option<f64>,
}

impl Case {
    /// "suite/scene.mode": the name used for output files and --filter.
    pub fn id(&self) -> String {
        format!("{}/{}.{}", self.suite, self.scene, self.mode)
    }

    /// The scene file, `scenes/SUITE/SCENE.ray` beside cases.tsv.
    pub fn scene_file(&self, corpus: &Path) -> PathBuf {
        corpus
            .join("scenes")
            .join(&self.suite)
            .join(format!("{}.ray", self.scene))
    }
}

/// Parse cases.tsv. Columns are found by the header names, so their order
/// may change; `suite scene mode args reference` are required.
pub fn parse_cases(text: &str, corpus: &Path) -> Result<Vec<Case>, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err("no header row".to_string());
    };
    let names: Vec<&str> = header.split('\t').map(str::trim).collect();
    let col = |name: &str| names.iter().position(|n| *n == name);
    let need = |name: &str| col(name).ok_or_else(|| format!("header has no {name:?} column"));
    let (suite, scene, mode, args, reference) = (
        need("suite")?,
        need("scene")?,
        need("mode")?,
        need("args")?,
        need("reference")?,
    );
    let (c_seconds, max_bad_blocks, min_psnr) =
        (col("c_seconds"), col("max_bad_blocks"), col("min_psnr"));
    let mut cases = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split('\t').collect();
        let get = |k: usize| -> Result<&str, String> {
            fields
                .get(k)
                .map(|s| s.trim())
                .ok_or_else(|| format!("line {}: only {} fields", i + 1, fields.len()))
        };
        // An optional number: absent column or empty field give None.
        let number = |k: Option<usize>, name: &str| -> Result<Option<f64>, String> {
            match k.map(get).transpose()? {
                None | Some("") => Ok(None),
                Some(s) => match s.parse::<f64>() {
                    Ok(v) if v.is_finite() && v >= 0.0 => Ok(Some(v)),
                    _ => Err(format!("line {}: bad {name} {s:?}", i + 1)),
                },
            }
        };
        let case = Case {
            suite: get(suite)?.to_string(),
            scene: get(scene)?.to_string(),
            mode: get(mode)?.to_string(),
            args: get(args)?.split_whitespace().map(String::from).collect(),
            reference: corpus.join(get(reference)?),
            c_seconds: number(c_seconds, "c_seconds")?,
            max_bad_blocks: number(max_bad_blocks, "max_bad_blocks")?.unwrap_or(MAX_BAD_SHARE),
            min_psnr: number(min_psnr, "min_psnr")?,
        };
        if case.suite.is_empty() || case.scene.is_empty() || case.mode.is_empty() {
            return Err(format!("line {}: empty suite, scene or mode", i + 1));
        }
        cases.push(case);
    }
    Ok(cases)
}

/// One entry of the known-failures list.
#[derive(Clone, Debug, PartialEq)]
pub struct Known {
    pub suite: String,
    pub scene: String,
    /// A mode, or "*" for every mode of the scene.
    pub mode: String,
    pub reason: String,
    /// Line number in the file, for messages.
    pub line: usize,
}

impl Known {
    pub fn matches(&self, case: &Case) -> bool {
        self.suite == case.suite
            && self.scene == case.scene
            && (self.mode == "*" || self.mode == case.mode)
    }
}

/// Parse the known-failures list: `suite<TAB>scene<TAB>mode<TAB>reason`,
/// `#` starts a comment line, blank lines are ignored.
pub fn parse_known(text: &str) -> Result<Vec<Known>, String> {
    let mut v = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() || line.trim_start().starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split('\t').map(str::trim).collect();
        if fields.len() < 3 || fields[..3].iter().any(|f| f.is_empty()) {
            return Err(format!(
                "line {}: expected suite<TAB>scene<TAB>mode<TAB>reason",
                i + 1
            ));
        }
        v.push(Known {
            suite: fields[0].to_string(),
            scene: fields[1].to_string(),
            mode: fields[2].to_string(),
            reason: fields[3..].join(" ").trim().to_string(),
            line: i + 1,
        });
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CASES: &str = "suite\tscene\tmode\targs\treference\tc_seconds\n\
        features\tarea\tdefault\t-R 200 200\tref/features/area.default.png\t0.32\n\
        \n\
        examples\tballs\tnojitter\t-R 200 200 -j\tref/examples/balls.nojitter.png\t\n";

    #[test]
    fn parses_cases() {
        let cases = parse_cases(CASES, Path::new("/corpus")).expect("parse");
        assert_eq!(cases.len(), 2);
        assert_eq!(
            cases[0],
            Case {
                suite: "features".into(),
                scene: "area".into(),
                mode: "default".into(),
                args: vec!["-R".into(), "200".into(), "200".into()],
                reference: PathBuf::from("/corpus/ref/features/area.default.png"),
                c_seconds: Some(0.32),
                max_bad_blocks: MAX_BAD_SHARE,
                min_psnr: None,
            }
        );
        assert_eq!(cases[1].args, ["-R", "200", "200", "-j"]);
        assert_eq!(cases[1].c_seconds, None);
        assert_eq!(cases[1].id(), "examples/balls.nojitter");
        assert_eq!(
            cases[1].scene_file(Path::new("/corpus")),
            PathBuf::from("/corpus/scenes/examples/balls.ray")
        );
    }

    #[test]
    fn columns_found_by_name() {
        let text = "mode\treference\tscene\tsuite\targs\nnojitter\tr.png\ts\tx\t-j\n";
        let c = parse_cases(text, Path::new("")).expect("parse");
        assert_eq!(
            (c[0].suite.as_str(), c[0].scene.as_str(), c[0].mode.as_str()),
            ("x", "s", "nojitter")
        );
        assert_eq!(c[0].c_seconds, None);
    }

    #[test]
    fn case_errors() {
        assert!(parse_cases("", Path::new("")).is_err());
        let e = parse_cases("suite\tscene\tmode\n", Path::new("")).expect_err("no args col");
        assert!(e.contains("args"), "{e}");
        let e = parse_cases("suite\tscene\tmode\targs\treference\na\tb\n", Path::new(""))
            .expect_err("short row");
        assert!(e.contains("line 2"), "{e}");
        let e = parse_cases(
            "suite\tscene\tmode\targs\treference\tc_seconds\na\tb\tc\t\tr\tfast\n",
            Path::new(""),
        )
        .expect_err("bad number");
        assert!(e.contains("c_seconds"), "{e}");
    }

    #[test]
    fn reads_each_cases_limits() {
        let text = "suite\tscene\tmode\targs\treference\tmax_bad_blocks\tmin_psnr\n\
            a\tb\tdefault\t\tr.png\t0.045\t\n\
            a\tb\tnojitter\t-j\tr.png\t\t35\n";
        let cases = parse_cases(text, Path::new("")).expect("parse");
        assert_eq!((cases[0].max_bad_blocks, cases[0].min_psnr), (0.045, None));
        assert_eq!(
            (cases[1].max_bad_blocks, cases[1].min_psnr),
            (MAX_BAD_SHARE, Some(35.0))
        );
        let bad = text.replace("35", "-1");
        let e = parse_cases(&bad, Path::new("")).expect_err("negative");
        assert!(e.contains("line 3") && e.contains("min_psnr"), "{e}");
    }

    #[test]
    fn the_real_case_list_parses() {
        let Some(path) = crate::corpus::find("the_real_case_list_parses", "cases.tsv") else {
            return;
        };
        let text = std::fs::read_to_string(&path).unwrap();
        let corpus = path.parent().unwrap_or(Path::new("."));
        let cases = parse_cases(&text, corpus).expect("cases.tsv");
        assert_eq!(
            cases.len(),
            text.lines().filter(|l| !l.trim().is_empty()).count() - 1
        );
        assert!(
            cases
                .iter()
                .all(|c| c.mode == "default" || c.mode == "nojitter")
        );
        // The corpus sets a PSNR floor on its deterministic cases.
        assert!(cases.iter().any(|c| c.min_psnr.is_some()));
    }

    #[test]
    fn parses_known() {
        let text = "# suite\tscene\tmode\treason\n\
            \n\
            examples\tballs\tdefault\tnoise differs\n\
            features\tdof\t*\n";
        let k = parse_known(text).expect("parse");
        assert_eq!(k.len(), 2);
        assert_eq!(k[0].reason, "noise differs");
        assert_eq!(k[0].line, 3);
        assert_eq!(k[1].reason, "");
        let case = |scene: &str, mode: &str| Case {
            suite: "features".into(),
            scene: scene.into(),
            mode: mode.into(),
            args: vec![],
            reference: PathBuf::new(),
            c_seconds: None,
            max_bad_blocks: MAX_BAD_SHARE,
            min_psnr: None,
        };
        assert!(k[1].matches(&case("dof", "nojitter")));
        assert!(k[1].matches(&case("dof", "default")));
        assert!(!k[1].matches(&case("fog", "default")));
        assert!(!k[0].matches(&case("balls", "default")), "suite differs");
        let e = parse_known("examples balls default\n").expect_err("spaces, not tabs");
        assert!(e.contains("line 1"), "{e}");
    }
}
