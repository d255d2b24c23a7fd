//! A primitive written plainly, read without the general reader of
//! descriptions: its keyword, perhaps a surface's name, then plain
//! numbers only (`Lexer::plain_number`), and nothing after them that
//! belongs to it (no optional values, transformation or texture). Most
//! statements of generated scenes are such (`triangle rock x y z ...`, a
//! molecule's `sphere r x y z`), and their numbers are then read straight
//! from the text, none of them made a token.
//!
//! At anything else it gives up with the parser as it found it, and the
//! general path reads the statement, so that values, warnings, messages
//! and their places are the general path's. What it makes is the same
//! too: the primitive is made of its numbers as the general reader's
//! values make it (`Syntax::from_numbers`), or its own builder is given
//! the values the general reader would give it.

use super::{PResult, Parser, args, starts_expr};
use crate::geom::{BuildOptions, Syntax};
use crate::lang::keywords::Keyword as K;
use crate::lang::lexer::Tok;
use crate::model::syntax::{Args, Param, Value};
use crate::object::Object;

/// The most numbers a plain primitive has (a disc or cylinder has 7).
const MAX_NUMBERS: usize = 16;

/// How a description is written when it is written plainly: its
/// parameters are numbers only (`numbers` of them), perhaps followed by
/// an optional group (a triangle's vertex normals), which a plain
/// primitive leaves out.
#[derive(Clone, Copy, Debug)]
pub(super) struct PlainShape {
    numbers: usize,
    optional_tail: bool,
}

/// The plain shape of `syntax`, if it has one.
pub(super) fn plain_shape(syntax: &Syntax) -> Option<PlainShape> {
    let (optional_tail, numbered) = match syntax.params.split_last() {
        Some((Param::Optional(_), first)) => (true, first),
        _ => (false, syntax.params),
    };
    let mut numbers = 0;
    for p in numbered {
        numbers += match p {
            Param::Number(_) => 1,
            Param::Uv(_) => 2,
            Param::Vector(_) | Param::Color(_) => 3,
            _ => return None,
        };
    }
    (numbers > 0 && numbers <= MAX_NUMBERS).then_some(PlainShape {
        numbers,
        optional_tail,
    })
}

/// Statements read by the fast paths (plain primitives, `applysurf`
/// lines read before), for the tests to see that they were taken.
#[cfg(test)]
pub(super) static FAST_READS: std::sync::atomic::AtomicUsize =
    std::sync::atomic::AtomicUsize::new(0);

#[cfg(test)]
thread_local! {
    /// Every statement read by the general path (no plain primitive, no
    /// `applysurf` line remembered), for the tests to compare with.
    pub(super) static GENERAL_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether `t`, after an object, starts a transformation or a texture of it.
fn starts_modifier(t: &Tok) -> bool {
    matches!(
        t,
        Tok::Kw(K::Translate | K::Scale | K::Rotate | K::Transform | K::Texture)
    )
}

impl Parser<'_> {
    /// The object the statement at the current token makes when it is a
    /// plain primitive (`None` inside when it was dropped, with a warning
    /// issued), as `trans_text_obj` would make it; `None` with nothing
    /// read when it is not one.
    pub(super) fn plain_primitive(&mut self) -> Option<PResult<Option<Object>>> {
        #[cfg(test)]
        if GENERAL_ONLY.get() {
            return None;
        }
        let Tok::Kw(k) = self.cur.tok else {
            return None;
        };
        let (syntax, shape) = args::plain_primitive(k)?;
        if self.lex_error.is_some() || self.interrupted {
            return None;
        }
        let (kpos, next) = (self.cur.pos, self.next);
        let mark = self.mark();
        let mut values = [0.0; MAX_NUMBERS];
        let n = shape.numbers;
        // The surface's name, or the first number, is the token after
        // the keyword; the lexer is past it.
        let (surf, first) = match next.tok {
            Tok::Name(name) => (Some(self.named_surface(name, next.pos).ok()?), 0),
            Tok::Num(v) if v.is_finite() => {
                values[0] = v;
                (None, 1)
            }
            _ => return None,
        };
        for v in &mut values[first..n] {
            match self.lexer.plain_number() {
                Some(x) => *v = x,
                None => {
                    self.rewind(mark);
                    return None;
                }
            }
        }
        self.numbers_read += n as u32;
        self.fill_lookahead();
        let belongs =
            (shape.optional_tail && starts_expr(&self.cur.tok)) || starts_modifier(&self.cur.tok);
        if belongs || self.lex_error.is_some() || self.interrupted {
            // Read again by the general path, from the keyword.
            self.rewind(mark);
            return None;
        }
        #[cfg(test)]
        FAST_READS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let flip = self.opts.flip_normals;
        let made = match syntax.from_numbers {
            Some(of_numbers) => of_numbers(&values[..n], BuildOptions { flip }),
            None => {
                let mut args = Args::reuse(std::mem::take(&mut self.args));
                args::push_values(&mut args, syntax.params, &values[..n]);
                if shape.optional_tail {
                    args.push(Value::Count(0));
                }
                self.build(syntax, args)
            }
        };
        Some(self.primitive_made(made, kpos, surf))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lang::parser::ParseOptions;
    use crate::random::Drand48;

    /// What a parse of `text` gives, written out: the scene (its
    /// hierarchy, stores and tables included), the warnings and prints,
    /// or the error with its place.
    fn outcome(text: &str, general_only: bool, flip: bool) -> String {
        GENERAL_ONLY.set(general_only);
        let pre = crate::lang::cpp::Preprocessed::identity("t.ray", text.to_string());
        let opts = ParseOptions {
            flip_normals: flip,
            ..Default::default()
        };
        let out = match super::super::parse(&pre.text, &pre, &opts) {
            Ok(p) => format!("{:?}\n{:?}\n{:?}", p.scene, p.warnings, p.prints),
            Err(e) => format!("error {e:?}"),
        };
        GENERAL_ONLY.set(false);
        out
    }

    fn below(rng: &mut Drand48, n: usize) -> usize {
        (rng.next_f64() * n as f64) as usize
    }

    fn pick<'s>(rng: &mut Drand48, of: &[&'s str]) -> &'s str {
        of[below(rng, of.len())]
    }

    /// A random scene of primitives mostly written plainly, with what
    /// makes a statement not plain (signs before a surface, comments
    /// between numbers, expressions, optional values, transformations,
    /// textures, written surfaces, too few numbers, numbers that
    /// overflow, bad characters) here and there, and odd blanks.
    fn random_scene(rng: &mut Drand48, statements: usize, wrong: bool) -> String {
        const NUMS: &[&str] = &[
            "0",
            "-0",
            "1",
            "1.",
            ".5",
            "-.5",
            "2e0",
            "0.25",
            "-1",
            "3",
            "+2",
            "- 1",
            "7.125",
            "1e-3",
            "-9.971751",
            "12345678901234567890",
            "(1)",
            "/*c*/ 2",
            "\n4",
            "1e400",
        ];
        // The last of each list are mistakes, in the texts that have some.
        let nums = &NUMS[..NUMS.len() - usize::from(!wrong)];
        const WORDS: &[&str] = &[
            "triangle",
            "triangle",
            "triangle",
            "sphere",
            "sphere",
            "disc",
            "cylinder",
            "box",
            "cone",
            "plane",
            "torus",
            "triangleuv",
            "polygon",
        ];
        const SURFS: &[&str] = &[
            "s1 ",
            "s2 ",
            "",
            "",
            "",
            "cursurf ",
            "diffuse 1 0 0 ",
            "nosuch ",
        ];
        let surfs = &SURFS[..SURFS.len() - usize::from(!wrong)];
        const AFTER: &[&str] = &[
            "",
            "",
            "",
            "",
            "",
            "",
            " translate 1 2 3",
            " scale 2 2 2",
            " texture checker s2",
            " -1",
            " (2)",
            " 1 2 3",
        ];
        let afters = &AFTER[..AFTER.len() - 3 * usize::from(!wrong)];
        const ENDS: &[&str] = &["\n", "\n", "\n", "\r\n", "\n\n", " ", "\t", "\n  "];
        let mut t = String::from("surface s1 diffuse .5 .5 .5\nsurface s2 diffuse 1 0 0\n");
        let mut open = 0;
        for _ in 0..statements {
            let line = match below(rng, 40) {
                0 if open < 3 => {
                    open += 1;
                    "list".to_string()
                }
                1 if open > 0 => {
                    open -= 1;
                    "end".to_string()
                }
                2 => "applysurf s2".to_string(),
                6..=9 => {
                    // Lines as VMD writes them, mostly the same few, and
                    // what makes them differ or go on past their line.
                    let c = pick(rng, &["0.50", "0.25", "1", ".5"]);
                    const TAILS: &[&str] = &[
                        "",
                        "",
                        "",
                        "",
                        " ",
                        " /* c */",
                        " /* c\n */",
                        "\nspecular 1 1 1",
                        "\n",
                        " transp 0",
                        "\ntransp 0",
                        " (1/2)",
                    ];
                    let tail = pick(rng, &TAILS[..TAILS.len() - usize::from(!wrong)]);
                    let base = if below(rng, 8) == 0 { "s1 " } else { "" };
                    format!(
                        "applysurf {base}diffuse {c} 0.25 0.50 specular 0.10 0.10 0.10 transp 0.00specpow 12.00{tail}"
                    )
                }
                3 if wrong => "sphere s1 1 2 @ 3".to_string(),
                4 if open == 0 => "light 1 point 0 0 10".to_string(),
                5 => format!("name thing{} sphere s1 1 0 0 0", below(rng, 1000)),
                _ => {
                    let word = pick(rng, WORDS);
                    let count = match word {
                        "triangle" => [9, 9, 9, 18, 8][below(rng, 4 + usize::from(wrong))],
                        "sphere" => 4,
                        "disc" | "cylinder" => 7,
                        "box" | "plane" => 6,
                        "cone" | "torus" => 8,
                        "triangleuv" => 24,
                        _ => 3 * (3 + below(rng, 2)),
                    };
                    // Mostly numbers that make a primitive, now and then
                    // any of the others.
                    let nums: Vec<String> = (0..count)
                        .map(|_| {
                            if below(rng, 12) == 0 {
                                pick(rng, nums).to_string()
                            } else {
                                format!("{}", below(rng, 7) as f64 * 0.5 - 1.0)
                            }
                        })
                        .collect();
                    let surf = pick(rng, surfs);
                    let after = if below(rng, 5) == 0 {
                        pick(rng, afters)
                    } else {
                        ""
                    };
                    format!("{word} {surf}{}{after}", nums.join(" "))
                }
            };
            t.push_str(&line);
            t.push_str(pick(rng, ENDS));
        }
        for _ in 0..open {
            t.push_str("end\n");
        }
        t
    }

    /// Plain primitives read by the fast path make what the general path
    /// makes of the same text: the objects, stores, tables, warnings,
    /// errors and their places, on random texts and on each of them cut
    /// short at a random place.
    #[test]
    fn plain_primitives_parse_as_the_general_path_parses_them() {
        let mut rng = Drand48::new(0x5eed_0019);
        let mut parsed = 0;
        for case in 0..400 {
            let statements = 1 + below(&mut rng, 120);
            let mut text = random_scene(&mut rng, statements, case % 4 == 0);
            if case % 3 == 1 {
                let mut cut = below(&mut rng, text.len() + 1);
                while !text.is_char_boundary(cut) {
                    cut -= 1;
                }
                text.truncate(cut);
            }
            let flip = case % 7 == 3;
            let general = outcome(&text, true, flip);
            let fast = outcome(&text, false, flip);
            assert_eq!(general, fast, "case {case}:\n{text}");
            parsed += usize::from(!general.starts_with("error"));
        }
        // The comparison is mostly of scenes, not of errors, and of
        // statements the fast paths read.
        assert!(parsed > 150, "only {parsed} texts parsed");
        let fast = FAST_READS.load(std::sync::atomic::Ordering::Relaxed);
        assert!(fast > 2000, "only {fast} statements read by the fast paths");
    }

    #[test]
    fn descriptions_of_numbers_only_are_plain() {
        let shape = |k| args::plain_primitive(k).map(|(_, s)| (s.numbers, s.optional_tail));
        assert_eq!(shape(K::Triangle), Some((9, true)));
        assert_eq!(shape(K::Sphere), Some((4, false)));
        assert_eq!(shape(K::Disc), Some((7, false)));
        assert_eq!(shape(K::Cylinder), Some((7, false)));
        assert_eq!(shape(K::Poly), None);
        assert_eq!(shape(K::Heightfield), None);
    }
}
