//! A long run of plain primitives in a list (or at the top level) parsed
//! on several threads: the text ahead is cut into chunks at lines that
//! start with a primitive's keyword, each chunk is parsed by a parser of
//! its own into a store of its own (`PackBuilder`), and the stores are
//! appended to the list in the chunks' order, which numbers surfaces and
//! vertices as reading the objects one by one does. Everything comes out
//! as the sequential parse makes it: the objects and their order, the
//! tables, the warnings and their order.
//!
//! A chunk takes only statements that carry no state to the next: a
//! sphere, disc, cylinder or triangle with a named surface or none,
//! plainly packed (no transformation, texture or written surface). At
//! anything else, or anything wrong, it stops at that statement's start,
//! and the chunks after it are not used: the sequential parse goes on
//! from there and reports what is there as it always does. A chunk's
//! first statement is then known to start where the sequential parse
//! would start one: chunks are cut only before a primitive's keyword at
//! a line's start, and the chunk before ended cleanly (so the cut was not
//! in a comment), with a statement that a keyword ends (a primitive's
//! arguments, transformations and textures never take a primitive's
//! keyword).

use std::collections::HashMap;
use std::ops::Range;
use std::sync::Arc;

use rayon::prelude::*;

use super::{ParseOptions, Parser};
use crate::lang::diag::Location;
use crate::lang::keywords::Keyword as K;
use crate::lang::lexer::{Lexer, Pos, SourceMap, Tok};
use crate::lang::warnings::Warning;
use crate::model::expr::Expr;
use crate::model::surface::Surface;
use crate::object::{ChildList, PackBuilder, Taken};

/// How runs are cut into chunks, and when they are tried.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tuning {
    /// Threads a run may be parsed on; below 2 there are no runs.
    pub(super) width: usize,
    /// Text left ahead below which the sequential parse goes on alone.
    min_bytes: usize,
    /// About how long a chunk is: long enough that a parser's setup does
    /// not count (a few thousand triangles), short enough to share the
    /// work out.
    chunk_bytes: usize,
    /// After a run stopped, how much further the sequential parse reads
    /// before another run is tried.
    retry_after: usize,
    /// The byte offset before which no run is tried (again).
    from: usize,
}

impl Tuning {
    /// No runs: a chunk's own parser, or one thread.
    pub(super) const SEQUENTIAL: Tuning = Tuning {
        width: 1,
        min_bytes: 1 << 20,
        chunk_bytes: 1 << 17,
        retry_after: 1 << 20,
        from: 0,
    };

    /// Runs on the current thread pool's threads.
    pub(super) fn for_pool() -> Tuning {
        #[cfg(test)]
        if let Some(t) = TEST_TUNING.get() {
            return t;
        }
        Tuning {
            width: rayon::current_num_threads(),
            ..Tuning::SEQUENTIAL
        }
    }
}

/// Chunks appended with something in them, for the tests to see that
/// runs were made.
#[cfg(test)]
static CHUNKS_APPENDED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

#[cfg(test)]
thread_local! {
    /// Small chunks for the tests, to cut small texts in many places.
    static TEST_TUNING: std::cell::Cell<Option<Tuning>> = const { std::cell::Cell::new(None) };
}

/// How far past a chunk's target length a cut is looked for.
const CUT_SEARCH_BYTES: usize = 1 << 18;

/// Chunks in a round at most. Rounds start with as many as there are
/// threads and double, so that a run that soon stops (a short list, a
/// statement a chunk does not take) wastes little; the next round is
/// parsed while the last one is appended.
const MAX_ROUND_CHUNKS: usize = 16;

/// The keywords of the primitives a chunk takes.
fn chunk_keyword(k: K) -> bool {
    matches!(k, K::Triangle | K::Sphere | K::Disc | K::Cylinder)
}

/// Whether `text[at..]` starts with one of those keywords as a word: a
/// blank or a line end after it.
fn keyword_at(text: &[u8], at: usize) -> bool {
    const WORDS: [&[u8]; 4] = [b"triangle", b"sphere", b"disc", b"cylinder"];
    let rest = &text[at..];
    WORDS.iter().any(|w| {
        rest.starts_with(w) && matches!(rest.get(w.len()), Some(b' ' | b'\t' | b'\r' | b'\n'))
    })
}

/// A place to cut at or after `from` (and before `from + CUT_SEARCH_BYTES`):
/// the start of a line that starts with a chunk's keyword.
fn cut_after(text: &[u8], from: usize) -> Option<usize> {
    let limit = text.len().min(from.saturating_add(CUT_SEARCH_BYTES));
    let mut at = from;
    while at < limit {
        let nl = at + memchr::memchr(b'\n', &text[at..limit])?;
        if keyword_at(text, nl + 1) {
            return Some(nl + 1);
        }
        at = nl + 1;
    }
    None
}

/// The chunks of a round from `from` on: up to `count`, each ending where
/// a cut was found (the text's end counts as one). Empty when no cut is
/// found.
fn plan(text: &[u8], from: usize, count: usize, chunk_bytes: usize) -> Vec<Range<usize>> {
    let mut chunks = Vec::with_capacity(count);
    let mut at = from;
    while chunks.len() < count && at < text.len() {
        let target = at + chunk_bytes;
        let end = if target >= text.len() {
            text.len()
        } else {
            match cut_after(text, target) {
                Some(end) => end,
                None => break,
            }
        };
        chunks.push(at..end);
        at = end;
    }
    chunks
}

/// Locations for parsers of chunks, which report none: their errors are
/// dropped (the sequential parse finds them again) and their warnings
/// logged with positions only.
struct NoMap;

impl SourceMap for NoMap {
    fn location(&self, pos: Pos) -> Location {
        Location {
            file: Arc::from(""),
            line: pos.line,
            col: pos.col,
            len: pos.len,
            text: None,
        }
    }
}

static NO_MAP: NoMap = NoMap;

/// What the chunks' parsers start from: the run's text and what the
/// statements read of the parser's state, none of which they change.
struct Context<'a> {
    text: &'a str,
    symbols: HashMap<String, Expr>,
    surfaces: HashMap<String, Arc<Surface>>,
    current: Option<Arc<Surface>>,
    opts: ParseOptions,
}

/// A chunk parsed.
struct Chunk {
    builder: PackBuilder,
    taken: Vec<Taken>,
    /// The warnings, lines counted from the chunk's first (line 1).
    warnings: Vec<(Pos, Warning)>,
    /// Where it stopped before its end: the byte offset in the chunk and
    /// the line (from 1) of the statement it did not take.
    stop: Option<(usize, u32)>,
    /// Line ends in the chunk (when it did not stop).
    lines: u32,
}

impl Context<'_> {
    fn parse_round(&self, chunks: Vec<Range<usize>>) -> Round {
        let parsed = chunks
            .par_iter()
            .map(|r| self.parse_chunk(r.clone()))
            .collect();
        Round { chunks, parsed }
    }

    fn parse_chunk(&self, range: Range<usize>) -> Chunk {
        let text = &self.text[range];
        let mut p = Parser::new(Lexer::new(text, &NO_MAP), &NO_MAP, self.opts.clone());
        p.symbols = self.symbols.clone();
        p.surfaces = self.surfaces.clone();
        p.cursurf = vec![self.current.clone()];
        p.warn_log = Some(Vec::new());
        let mut builder = PackBuilder::default();
        let mut taken = Vec::new();
        let mut stop = None;
        loop {
            if p.lex_error.is_some() || p.interrupted {
                // Checked after each statement (below): this is the
                // first, at the chunk's start.
                stop = Some((0, 1));
                break;
            }
            let k = match p.cur.tok {
                Tok::Eof => break,
                Tok::Kw(k) if chunk_keyword(k) => k,
                _ => {
                    stop = Some((p.lexer.second_last_start(), p.cur.pos.line));
                    break;
                }
            };
            // The current token is real and so is the next (no error yet):
            // the lexer read the current one second last.
            let at = (p.lexer.second_last_start(), p.cur.pos.line);
            debug_assert!(text[at.0..].starts_with(k.text()));
            let warned = p.warn_log.as_ref().map_or(0, Vec::len);
            let result = p.trans_text_obj();
            let taken_one = match result {
                _ if p.lex_error.is_some() || p.interrupted || !p.written_surfaces.is_empty() => {
                    None
                }
                Ok(None) => Some(None),
                Ok(Some(obj)) if PackBuilder::accepts(&obj) => match builder.take(obj) {
                    Ok(t) => Some(Some(t)),
                    Err(_) => None,
                },
                _ => None,
            };
            match taken_one {
                Some(t) => taken.extend(t),
                None => {
                    if let Some(log) = &mut p.warn_log {
                        log.truncate(warned);
                    }
                    stop = Some(at);
                    break;
                }
            }
        }
        Chunk {
            builder,
            taken,
            warnings: p.warn_log.take().unwrap_or_default(),
            stop,
            lines: p.cur.pos.line.saturating_sub(1),
        }
    }
}

/// The chunks of a round and what each gave, in order.
struct Round {
    chunks: Vec<Range<usize>>,
    parsed: Vec<Chunk>,
}

impl Round {
    /// Where the round ends in the text (`from` when it has no chunk).
    fn end(&self, from: usize) -> usize {
        self.chunks.last().map_or(from, |r| r.end)
    }

    /// Appends the chunks to `list` in order up to the first that stopped
    /// (its statements before the stop included), moving `line` (the
    /// line the round starts on) along and gathering the warnings with
    /// their lines in the text. Returns where the sequential parse is to
    /// go on, when a chunk stopped: the byte offset in the text and line.
    fn append_to(
        self,
        text: &str,
        list: &mut ChildList,
        line: &mut u32,
        warnings: &mut Vec<(Pos, Warning)>,
    ) -> Option<(usize, u32)> {
        for (range, chunk) in self.chunks.into_iter().zip(self.parsed) {
            let base = *line;
            if !list.append_packed(chunk.builder, &chunk.taken) {
                // No room for all of it: objects one by one decide.
                return Some((range.start, base));
            }
            #[cfg(test)]
            if !chunk.taken.is_empty() {
                CHUNKS_APPENDED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            // A run's first chunk may start inside a line: the columns
            // of that line then count from the line's start.
            let line_start =
                memchr::memrchr(b'\n', &text.as_bytes()[..range.start]).map_or(0, |n| n + 1);
            let shift = text[line_start..range.start].chars().count() as u32;
            warnings.extend(chunk.warnings.into_iter().map(|(mut pos, w)| {
                if pos.line == 1 {
                    pos.col += shift;
                }
                pos.line += base - 1;
                (pos, w)
            }));
            if let Some((at, at_line)) = chunk.stop {
                return Some((range.start + at, base + at_line - 1));
            }
            *line += chunk.lines;
        }
        None
    }
}

impl<'a> Parser<'a> {
    /// Whether the statement starting with keyword `k` (the current
    /// token) starts a run to parse in chunks into `list`.
    pub(super) fn starts_parallel_run(&self, list: &ChildList, k: K) -> bool {
        if self.parallel.width < 2
            || !chunk_keyword(k)
            || !list.is_packing()
            || self.next.tok == Tok::Eof
            || self.lex_error.is_some()
            || self.interrupted
        {
            return false;
        }
        let text = self.lexer.text();
        let at = self.lexer.second_last_start();
        at >= self.parallel.from
            && text.len() - at >= self.parallel.min_bytes
            && text[at..].starts_with(k.text())
    }

    /// Parses the run of plain primitives starting at the current token
    /// (`starts_parallel_run`) in chunks on the thread pool, into `list`,
    /// and leaves the parser at the first statement the chunks did not
    /// take (or the end of the text), as if it had read the run itself.
    pub(super) fn parallel_run(&mut self, list: &mut ChildList) {
        let text = self.lexer.text();
        let bytes = text.as_bytes();
        let start = self.lexer.second_last_start();
        let ctx = Context {
            text,
            symbols: self.symbols.clone(),
            surfaces: self.surfaces.clone(),
            current: self.current_surf(),
            opts: self.opts.clone(),
        };
        let mut line = self.cur.pos.line;
        let mut warnings = Vec::new();
        let mut count = self.parallel.width;
        let chunk_bytes = self.parallel.chunk_bytes;
        let mut round = ctx.parse_round(plan(bytes, start, count, chunk_bytes));
        let mut from = start;
        let stop = loop {
            if round.chunks.is_empty() {
                break (from, line);
            }
            from = round.end(from);
            count = (2 * count).min(MAX_ROUND_CHUNKS);
            let (stopped, next) = rayon::join(
                || round.append_to(text, list, &mut line, &mut warnings),
                || ctx.parse_round(plan(bytes, from, count, chunk_bytes)),
            );
            if let Some(stop) = stopped {
                break stop;
            }
            round = next;
        };
        for (pos, w) in warnings {
            self.warn_at(pos, w);
        }
        self.lexer.seek(stop.0, stop.1);
        self.fill_lookahead();
        // Past the stop in any case: the statement there is the sequential
        // parse's to read.
        self.parallel.from = stop.0.saturating_add(self.parallel.retry_after.max(1));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuts_come_before_a_primitive_keyword_at_a_line_start() {
        let text = b"sphere 1 0 0 0\n  sphere 1 2 3 4\ntriangles\ndisc 1 2\ncylinder\n";
        assert_eq!(cut_after(text, 0), Some(32 + 10));
        assert_eq!(cut_after(text, 43), Some(51));
        assert_eq!(cut_after(text, 52), None);
        assert!(keyword_at(b"triangle\n", 0));
        assert!(!keyword_at(b"triangleuv 1", 0));
    }

    #[test]
    fn a_plan_covers_the_text_from_its_start_in_order() {
        let line = "triangle s 1 2 3 4 5 6 7 8 9\n";
        let text = line.repeat(3 * 4096 / line.len());
        let chunks = plan(text.as_bytes(), 5, 8, 4096);
        assert_eq!(chunks[0].start, 5);
        assert_eq!(chunks.last().unwrap().end, text.len());
        for w in chunks.windows(2) {
            assert_eq!(w[0].end, w[1].start);
            assert!(keyword_at(text.as_bytes(), w[1].start));
        }
    }

    /// The project's generator, drawn from as whole numbers, for
    /// reproducible texts.
    struct Rng(crate::random::Drand48);

    impl Rng {
        fn below(&mut self, n: usize) -> usize {
            (self.0.next_f64() * n as f64) as usize
        }
        fn pick<'s>(&mut self, of: &[&'s str]) -> &'s str {
            of[self.below(of.len())]
        }
    }

    /// A random scene: mostly plain primitives (vertices from a few
    /// values, so that many repeat), with now and then what a chunk does
    /// not take, what is wrong, comments and odd blanks and line ends.
    fn random_scene(rng: &mut Rng, lines: usize) -> String {
        const NUMS: &[&str] = &["0", "-0", "1", "1.", ".5", "-.5", "2e0", "0.25", "-1", "3"];
        const SURFS: &[&str] = &["s1", "s2", "", ""];
        const ENDS: &[&str] = &["\n", "\n", "\n", "\r\n", "\n\n", " ", "\n  "];
        let mut t = String::from("surface s1 diffuse .5 .5 .5\nsurface s2 diffuse 1 0 0\n");
        for i in 0..20 {
            t.push_str(&format!("sphere s1 1 {i} 0 0\n"));
        }
        let mut open_lists = 0;
        let mut defined = 0;
        for _ in 0..lines {
            let nums = |rng: &mut Rng, n: usize| {
                (0..n).map(|_| rng.pick(NUMS)).collect::<Vec<_>>().join(" ")
            };
            let surf = rng.pick(SURFS);
            let line = match rng.below(100) {
                0..=59 => format!("triangle {surf} {}", nums(rng, 9)),
                60..=64 => format!("triangle {surf} 0 0 0 1 1 1 2 2 2"),
                65..=69 => format!("sphere {surf} {}", nums(rng, 4)),
                70..=72 => format!("disc {surf} {}", nums(rng, 7)),
                73..=75 => format!("cylinder {surf} {}", nums(rng, 7)),
                76 => format!("triangle {surf} {}", nums(rng, 18)),
                77 => format!(
                    "triangle {surf} {}\n{}\n{}",
                    nums(rng, 3),
                    nums(rng, 3),
                    nums(rng, 3)
                ),
                78 => "/* a comment\ntriangle s1 1 2 3 4 5 6 7 8 9\n*/".to_string(),
                79 => format!("sphere s1 1 0 0 0\ntranslate {}", nums(rng, 3)),
                80 => "applysurf s2".to_string(),
                81 => "surface s3 diffuse 0 1 0".to_string(),
                82 => format!("sphere diffuse 1 1 1 {}", nums(rng, 4)),
                83 => "name thing sphere s1 1 0 0 0".to_string(),
                84 if open_lists < 3 => {
                    open_lists += 1;
                    "list".to_string()
                }
                85 if open_lists > 0 => {
                    open_lists -= 1;
                    "end".to_string()
                }
                86 if open_lists == 0 => {
                    defined += 1;
                    format!("define r{defined} 2\nsphere s1 (r{defined}) 0 0 0")
                }
                87 => format!("triangle s1 {} texture checker s2", nums(rng, 9)),
                88 if rng.below(20) == 0 => "triangle nosuch 1 2 3 4 5 6 7 8 9".to_string(),
                89 if rng.below(20) == 0 => "sphere s1 1 2 @ 3".to_string(),
                90 if rng.below(20) == 0 => "#bad".to_string(),
                91 if rng.below(20) == 0 => "triangle s1 1 2".to_string(),
                92 if open_lists == 0 => "light 1 point 0 0 10".to_string(),
                93 => format!("sphere s1 0 {}", nums(rng, 3)),
                _ => format!("triangle {}", nums(rng, 9)),
            };
            t.push_str(&line);
            t.push_str(rng.pick(ENDS));
        }
        for _ in 0..open_lists {
            t.push_str("end\n");
        }
        if rng.below(30) == 0 {
            t.push_str("/* never closed\n");
        }
        t
    }

    /// What a parse gives, written out: the scene (its hierarchy, stores
    /// and tables included), the warnings, or the error.
    fn outcome(text: &str, tuning: Option<Tuning>) -> String {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            TEST_TUNING.set(tuning);
            let pre = crate::lang::cpp::Preprocessed::identity("t.ray", text.to_string());
            let out = match super::super::parse(&pre.text, &pre, &ParseOptions::default()) {
                Ok(p) => format!("{:?}\n{:?}\n{:?}", p.scene, p.warnings, p.prints),
                Err(e) => format!("error {e:?}"),
            };
            TEST_TUNING.set(None);
            out
        })
    }

    #[test]
    fn chunks_parse_as_the_sequential_parser_does() {
        let mut rng = Rng(crate::random::Drand48::new(0x7f4a_7c15));
        let mut runs = 0;
        for case in 0..300 {
            let lines = 50 + rng.below(400);
            let text = random_scene(&mut rng, lines);
            let tuning = Tuning {
                width: 2 + rng.below(3),
                min_bytes: rng.below(200),
                chunk_bytes: 1 + rng.below(300),
                retry_after: rng.below(500),
                from: 0,
            };
            let sequential = outcome(&text, Some(Tuning::SEQUENTIAL));
            let parallel = outcome(&text, Some(tuning));
            if sequential != parallel {
                let at = sequential
                    .bytes()
                    .zip(parallel.bytes())
                    .position(|(a, b)| a != b)
                    .unwrap_or(sequential.len().min(parallel.len()));
                let near = |s: &str| s[at.saturating_sub(300)..(at + 300).min(s.len())].to_string();
                panic!(
                    "case {case} ({tuning:?}) differs:\n{text}\n--- sequential:\n{}\n--- in chunks:\n{}",
                    near(&sequential),
                    near(&parallel)
                );
            }
            runs += usize::from(!sequential.starts_with("error"));
        }
        // Most texts parse, in chunks: the comparison is not of errors
        // or of the sequential parse alone.
        assert!(runs > 150, "only {runs} texts parsed");
        let chunks = CHUNKS_APPENDED.load(std::sync::atomic::Ordering::Relaxed);
        assert!(chunks > 1000, "only {chunks} chunks appended");
    }
}
