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
    /// Peak memory of an empty scene rendered the same way, in kB.
    pub baseline_kb: Option<u64>,
}

pub fn print_header() {
    println!(
        "times in seconds; parse excludes the BVH build; total = read to PNG written, in the child; \
         proc = the whole child process"
    );
    println!(
        "rays: millions a second of render time per thread, by kind, and of all kinds on all threads; \
         B/prim = peak memory per primitive, +B/prim = the same above an empty scene's peak"
    );
    println!(
        "{:<12} {:>7} {:>3} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} | {:>6} {:>6} {:>6} {:>6} {:>6} | {:>7} {:>7} {:>7} | {:>7}",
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
        "all",
        "peak MB",
        "B/prim",
        "+B/prim",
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

/// Millions of rays per second per thread: the rate divided by the
/// threads that rendered.
pub fn mrays_per_core(count: u64, seconds: f64, threads: usize) -> String {
    mrays(count, seconds * threads.max(1) as f64)
}

/// Bytes of `kb` kilobytes (less `baseline_kb`, if given) per primitive.
pub fn bytes_per_prim(kb: Option<u64>, baseline_kb: Option<u64>, prims: u64) -> String {
    match kb {
        Some(k) if prims > 0 => {
            let bytes = k as f64 * 1024.0 - baseline_kb.map_or(0.0, |b| b as f64 * 1024.0);
            format!("{:.0}", bytes / prims as f64)
        }
        _ => "-".to_string(),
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
    let per_core = |count| mrays_per_core(count, m.render, m.threads);
    let marginal = match r.baseline_kb {
        Some(b) => bytes_per_prim(m.peak_kb, Some(b), m.prims),
        None => "-".to_string(),
    };
    format!(
        "{:<12} {:>7} {:>3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} | {:>6} {:>6} {:>6} {:>6} {:>6} | {:>7} {:>7} {:>7} | {:>7}",
        r.scene,
        m.prims,
        m.threads,
        m.parse,
        m.build,
        m.render,
        m.write,
        m.total,
        r.process,
        per_core(m.eye),
        per_core(m.shadow),
        per_core(m.reflect),
        per_core(m.refract),
        mrays(m.eye + m.shadow + m.reflect + m.refract, m.render),
        peak,
        bytes_per_prim(m.peak_kb, None, m.prims),
        marginal,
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
        // Two threads: half the rate each.
        assert_eq!(mrays_per_core(3_000_000, 1.5, 2), "1.00");
        // 2 MB over 1024 primitives, and 1 MB of it above the baseline.
        assert_eq!(bytes_per_prim(Some(2048), None, 1024), "2048");
        assert_eq!(bytes_per_prim(Some(2048), Some(1024), 1024), "1024");
        assert_eq!(bytes_per_prim(None, Some(1024), 1024), "-");
        assert_eq!(bytes_per_prim(Some(2048), None, 0), "-");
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
                prims: 512,
                eye: 2_500_000,
                ..Measured::default()
            },
            baseline_kb: Some(1024),
        };
        assert_eq!(speedup(&row), "x1.60");
        let line = format_row(&row);
        assert!(line.starts_with("x "));
        assert!(line.contains("    2.0 "), "{line}");
        // 2.5 million eye rays in 1.25 s on two threads: 1 a thread, 2 in all.
        assert!(line.contains("|   1.00 "), "{line}");
        assert!(line.contains("   2.00 |"), "{line}");
        // 4096 bytes a primitive, 2048 above the empty scene.
        assert!(line.contains("    4096    2048 |"), "{line}");
    }
}
