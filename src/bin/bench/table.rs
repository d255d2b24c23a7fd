//! The results table.

use std::collections::BTreeMap;

use crate::child::Measured;

/// One render's results.
pub struct Row {
    pub scene: String,
    /// Wall time of the whole child process, as the parent saw it.
    pub process: f64,
    /// The scene's first run (the speed-up is relative to it).
    pub base: Option<Measured>,
    pub m: Measured,
}

pub fn print_header() {
    println!(
        "times in seconds; parse excludes the BVH build; total = read to PNG written, in the child; \
         proc = the whole child process"
    );
    println!(
        "{:<11} {:>7} {:>3} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} | {:>6} {:>6} {:>6} {:>6} Mrays/s | {:>7} {:>7}",
        "scene",
        "prims",
        "thr",
        "parse",
        "build",
        "render",
        "write",
        "total",
        "proc",
        "eye",
        "shadow",
        "refl",
        "refr",
        "peak MB",
        "speedup"
    );
}

/// Millions of rays per second of rendering.
pub fn mrays(count: u64, seconds: f64) -> String {
    if seconds > 0.0 {
        format!("{:.2}", count as f64 / seconds / 1e6)
    } else {
        "-".to_string()
    }
}

/// Render-time speed-up over the scene's first run, e.g. "x1.93".
pub fn speedup(row: &Row) -> String {
    match &row.base {
        Some(b) if row.m.render > 0.0 => format!("x{:.2}", b.render / row.m.render),
        _ => "-".to_string(),
    }
}

pub fn format_row(r: &Row) -> String {
    let m = &r.m;
    let peak = m
        .peak_kb
        .map_or("-".to_string(), |k| format!("{:.1}", k as f64 / 1024.0));
    format!(
        "{:<11} {:>7} {:>3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} | {:>6} {:>6} {:>6} {:>6}         | {:>7} {:>7}",
        r.scene,
        m.prims,
        m.threads,
        m.parse,
        m.build,
        m.render,
        m.write,
        m.total,
        r.process,
        mrays(m.eye, m.render),
        mrays(m.shadow, m.render),
        mrays(m.reflect, m.render),
        mrays(m.refract, m.render),
        peak,
        speedup(r)
    )
}

pub fn print_row(r: &Row) {
    println!("{}", format_row(r));
}

/// Sums over scenes per thread count.
pub fn print_summary(rows: &[Row]) {
    if rows.is_empty() {
        return;
    }
    let mut by_threads: BTreeMap<usize, (f64, f64, usize)> = BTreeMap::new();
    for r in rows {
        let e = by_threads.entry(r.m.threads).or_default();
        e.0 += r.m.render;
        e.1 += r.process;
        e.2 += 1;
    }
    println!();
    for (t, (render, process, n)) in by_threads {
        println!(
            "{t} thread(s): {n} scenes, render {render:.2} s, processes {process:.2} s in all"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_and_speedup() {
        // 3 million rays in 1.5 s is 2 Mrays/s.
        assert_eq!(mrays(3_000_000, 1.5), "2.00");
        assert_eq!(mrays(5, 0.0), "-");
        let base = Measured {
            render: 2.0,
            threads: 1,
            ..Measured::default()
        };
        let row = Row {
            scene: "x".into(),
            process: 1.0,
            base: Some(base),
            m: Measured {
                render: 1.25,
                threads: 2,
                peak_kb: Some(2048),
                ..Measured::default()
            },
        };
        assert_eq!(speedup(&row), "x1.60");
        let line = format_row(&row);
        assert!(line.starts_with("x "));
        assert!(line.contains("    2.0 "), "{line}");
    }
}
