//! Result lines, the summary, results.tsv and index.html.

use std::fmt::Write as _;

use crate::cases::Case;
use crate::run::{DIFF_GAIN, Outcome};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Pass,
    Fail,
    /// Fails, and is listed as a known failure.
    Known,
    /// Listed as a known failure, but passes now.
    Fixed,
}

impl Status {
    pub fn of(passed: bool, listed: bool) -> Status {
        match (passed, listed) {
            (true, false) => Status::Pass,
            (true, true) => Status::Fixed,
            (false, true) => Status::Known,
            (false, false) => Status::Fail,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Status::Pass => "PASS",
            Status::Fail => "FAIL",
            Status::Known => "KNOWN",
            Status::Fixed => "FIXED",
        }
    }
}

/// A finished case.
#[derive(Clone, Debug)]
pub struct Row {
    pub case: Case,
    pub status: Status,
    pub outcome: Outcome,
    /// Reason from the known-failures list, when listed.
    pub known_reason: Option<String>,
}

fn num(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.decimals$}"))
}

/// `PASS suite/scene mode psnr=.. bad=.. time=..s`, and the reason when it failed.
pub fn line(row: &Row) -> String {
    let o = &row.outcome;
    let mut s = format!(
        "{} {}/{} {} psnr={} bad={} time={:.2}s",
        row.status.label(),
        row.case.suite,
        row.case.scene,
        row.case.mode,
        num(o.psnr, 2),
        num(o.bad, 4),
        o.seconds
    );
    if let Some(r) = &o.reason {
        let _ = write!(s, " ({r})");
    }
    s
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// PASS and FIXED.
    pub passed: usize,
    /// FAIL only: known failures are counted separately.
    pub failed: usize,
    pub known: usize,
    pub fixed: usize,
}

pub fn counts(rows: &[Row]) -> Counts {
    let mut c = Counts::default();
    for r in rows {
        match r.status {
            Status::Pass => c.passed += 1,
            Status::Fixed => {
                c.passed += 1;
                c.fixed += 1
            }
            Status::Known => c.known += 1,
            Status::Fail => c.failed += 1,
        }
    }
    c
}

/// The closing lines: known failures, then exactly `N passed, M failed`.
pub fn summary(c: &Counts, known_file: &str) -> String {
    let mut s = String::new();
    if c.fixed > 0 {
        let _ = writeln!(
            s,
            "{} known failures now pass (FIXED): remove them from {known_file}",
            c.fixed
        );
    }
    let _ = writeln!(s, "{} known failures (listed in {known_file})", c.known);
    let _ = write!(s, "{} passed, {} failed", c.passed, c.failed);
    s
}

fn tsv_field(s: &str) -> String {
    s.replace(['\t', '\n', '\r'], " ")
}

/// Machine-readable results, one row per case.
pub fn results_tsv(rows: &[Row]) -> String {
    let mut s = String::from("suite\tscene\tmode\tstatus\tpsnr\tbad\tseconds\tc_seconds\treason\n");
    for r in rows {
        let o = &r.outcome;
        let _ = writeln!(
            s,
            "{}\t{}\t{}\t{}\t{}\t{}\t{:.3}\t{}\t{}",
            r.case.suite,
            r.case.scene,
            r.case.mode,
            r.status.label(),
            num(o.psnr, 3),
            num(o.bad, 5),
            o.seconds,
            num(r.case.c_seconds, 2),
            tsv_field(o.reason.as_deref().unwrap_or(""))
        );
    }
    s
}

pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Relative link to a file in the output folder (path segments escaped).
fn href(rel: &str) -> String {
    let mut s = String::new();
    for b in rel.bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'.' | b'-' | b'_' => {
                s.push(b as char)
            }
            _ => {
                let _ = write!(s, "%{b:02X}");
            }
        }
    }
    s
}

fn img_cell(rel: &Option<String>, alt: &str) -> String {
    match rel {
        Some(r) => format!(
            "<td><a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\" loading=\"lazy\"></a></td>",
            href(r),
            escape(alt)
        ),
        None => "<td class=\"none\">none</td>".to_string(),
    }
}

/// index.html: per case the reference, our render and the amplified
/// difference, with the figures and the reason. Links are relative, so the
/// output folder can be opened (or moved) as it is.
pub fn html(rows: &[Row], c: &Counts, title_note: &str) -> String {
    let mut s = String::new();
    s.push_str(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">\n\
         <title>Rayshade conformance</title>\n<style>\n\
         body{font-family:sans-serif;margin:1em}\n\
         table{border-collapse:collapse}\n\
         td,th{border:1px solid #ccc;padding:4px;vertical-align:top;text-align:left}\n\
         img{width:200px;image-rendering:pixelated}\n\
         .PASS{background:#dfd}.FIXED{background:#ddf}.KNOWN{background:#ffd}.FAIL{background:#fdd}\n\
         .none{color:#999;width:200px}\n\
         pre{max-width:40em;max-height:12em;overflow:auto;font-size:smaller;white-space:pre-wrap}\n\
         </style></head><body>\n",
    );
    let _ = writeln!(s, "<h1>Rayshade conformance</h1>");
    let _ = writeln!(
        s,
        "<p>{} passed, {} failed, {} known failures, {} fixed. {}</p>",
        c.passed,
        c.failed,
        c.known,
        c.fixed,
        escape(title_note)
    );
    let _ = writeln!(
        s,
        "<table>\n<tr><th>case</th><th>status</th><th>reference</th><th>ours</th>\
         <th>difference &times;{DIFF_GAIN}</th><th>figures</th></tr>"
    );
    for r in rows {
        let o = &r.outcome;
        let label = r.status.label();
        let _ = write!(
            s,
            "<tr class=\"{label}\"><td>{}/{}<br>{}</td><td>{label}</td>",
            escape(&r.case.suite),
            escape(&r.case.scene),
            escape(&r.case.mode)
        );
        s.push_str(&img_cell(&o.images.reference, "reference"));
        s.push_str(&img_cell(&o.images.ours, "ours"));
        s.push_str(&img_cell(&o.images.diff, "difference"));
        let _ = write!(
            s,
            "<td>psnr {} dB<br>bad {}<br>time {:.2} s (C {} s)<br>args {}",
            num(o.psnr, 2),
            num(o.bad, 4),
            o.seconds,
            num(r.case.c_seconds, 2),
            escape(&r.case.args.join(" "))
        );
        if let Some(reason) = &o.reason {
            let _ = write!(s, "<br><b>{}</b>", escape(reason));
        }
        if let Some(k) = &r.known_reason {
            let _ = write!(s, "<br>known: {}", escape(k));
        }
        if r.status != Status::Pass && !o.stderr.trim().is_empty() {
            let tail: Vec<&str> = o.stderr.lines().rev().take(40).collect();
            let tail: Vec<&str> = tail.into_iter().rev().collect();
            let _ = write!(
                s,
                "<details><summary>stderr</summary><pre>{}</pre></details>",
                escape(&tail.join("\n"))
            );
        }
        s.push_str("</td></tr>\n");
    }
    s.push_str("</table>\n</body></html>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::Images;
    use std::path::PathBuf;

    fn row(status: Status, reason: Option<&str>) -> Row {
        Row {
            case: Case {
                suite: "examples".into(),
                scene: "balls".into(),
                mode: "default".into(),
                args: vec!["-R".into(), "200".into(), "200".into()],
                reference: PathBuf::from("ref/examples/balls.default.png"),
                c_seconds: Some(0.08),
                max_bad_blocks: 0.01,
                min_psnr: None,
            },
            status,
            outcome: Outcome {
                passed: status == Status::Pass || status == Status::Fixed,
                psnr: Some(38.214),
                bad: Some(0.00125),
                seconds: 1.234,
                reason: reason.map(String::from),
                stderr: "a <b> & c\n".into(),
                images: Images {
                    reference: Some("examples/balls.default.ref.png".into()),
                    ours: Some("examples/balls.default.png".into()),
                    diff: None,
                },
            },
            known_reason: None,
        }
    }

    #[test]
    fn status_table() {
        assert_eq!(Status::of(true, false), Status::Pass);
        assert_eq!(Status::of(true, true), Status::Fixed);
        assert_eq!(Status::of(false, true), Status::Known);
        assert_eq!(Status::of(false, false), Status::Fail);
    }

    #[test]
    fn result_line() {
        assert_eq!(
            line(&row(Status::Pass, None)),
            "PASS examples/balls default psnr=38.21 bad=0.0013 time=1.23s"
        );
        let mut r = row(Status::Fail, Some("timed out after 300 s"));
        r.outcome.psnr = None;
        r.outcome.bad = None;
        assert_eq!(
            line(&r),
            "FAIL examples/balls default psnr=- bad=- time=1.23s (timed out after 300 s)"
        );
    }

    #[test]
    fn summary_counts_known_separately() {
        let rows = vec![
            row(Status::Pass, None),
            row(Status::Fixed, None),
            row(Status::Known, Some("x")),
            row(Status::Fail, Some("y")),
            row(Status::Fail, Some("z")),
        ];
        let c = counts(&rows);
        assert_eq!(
            c,
            Counts {
                passed: 2,
                failed: 2,
                known: 1,
                fixed: 1
            }
        );
        let s = summary(&c, "k.tsv");
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines.last(), Some(&"2 passed, 2 failed"));
        assert_eq!(lines[lines.len() - 2], "1 known failures (listed in k.tsv)");
    }

    #[test]
    fn html_is_escaped_and_relative() {
        let rows = vec![row(Status::Known, Some("x < y"))];
        let h = html(&rows, &counts(&rows), "");
        assert!(h.contains("src=\"examples/balls.default.ref.png\""));
        assert!(h.contains("x &lt; y"));
        assert!(h.contains("a &lt;b&gt; &amp; c"));
        assert!(!h.contains("/work/"), "no absolute links");
        assert_eq!(href("a b/c.png"), "a%20b/c.png");
    }

    #[test]
    fn tsv_has_one_row_per_case() {
        let rows = vec![row(Status::Fail, Some("bad\tthing"))];
        let t = results_tsv(&rows);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(
            lines[1],
            "examples\tballs\tdefault\tFAIL\t38.214\t0.00125\t1.234\t0.08\tbad thing"
        );
    }
}
