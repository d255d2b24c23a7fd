//! NFF, Eric Haines' Neutral File Format (the native output of his
//! Standard Procedural Databases), to rayshade 4.0 text.
//!
//! The scene written is the one rayshade's own converter,
//! `etc/nff2shade.awk`, writes: its settings (`maxdepth 4`, one sample
//! without jitter, no cutoff, a verbose report), `applysurf` for each fill
//! colour with the script's ambient guess and its reflect and transparency
//! rules, lights of intensity sqrt(n)/n after the objects, the viewpoint
//! last. Its `grid 22 22 22` is left out: every list here gets a
//! hierarchy. Where the script wrote something rayshade cannot use, this
//! converter writes what the NFF means instead (see `README.md`):
//! lights keep their optional colour, negative radii (inside visible) are
//! made positive (rayshade's surfaces have two sides), a convex patch of
//! more than three vertices becomes a fan of smooth triangles, and settings the file
//! does not give are not written (rayshade's defaults apply).
//!
//! NFF is read as words: an entity's numbers may run over lines, except a
//! light's colour, which is what remains on its line. `#` starts a comment
//! anywhere; comments are kept as `/* */` comments.

mod error;
mod text;
mod words;

use std::sync::{Arc, OnceLock};

use crate::cancel::Cancel;
use crate::lang::cpp::line_starts;
use crate::lang::diag::{Diagnostic, Location};
use crate::math::{Vec3, vec3};
use crate::render::settings::check_resolution;

pub use error::{NffError, NffErrorKind};
pub use text::NffSourceMap;
use text::{Num, Text, locate};
use words::{Word, Words};

/// A converted scene: rayshade text, the warnings of the conversion, and
/// where each line of the text came from in the NFF file.
#[derive(Debug)]
pub struct Converted {
    pub text: String,
    pub warnings: Vec<Diagnostic>,
    origins: Vec<usize>,
}

impl Converted {
    /// Takes positions in `self.text` back to the NFF file `name` whose
    /// text is `nff` (the text that was converted), for the parser's
    /// messages.
    pub fn source_map<'a>(&'a self, name: &str, nff: &'a str) -> NffSourceMap<'a> {
        NffSourceMap {
            name: name.into(),
            nff,
            origins: &self.origins,
            starts: OnceLock::new(),
        }
    }
}

/// Converts the NFF text `nff` of the file `name` (for messages) to
/// rayshade text, stopping early when `cancel` is set.
pub fn convert(name: &str, nff: &str, cancel: &Cancel) -> Result<Converted, NffError> {
    let mut c = Converter {
        name: name.into(),
        src: nff,
        words: Words::new(nff),
        out: Text::default(),
        lights: Vec::new(),
        view: View::default(),
        flat_patches: None,
    };
    c.run(cancel)?;
    let warnings = c.flat_patches.map(|(first, count)| {
        let mut w = Diagnostic::warning(
            "a patch (`pp`) that is not convex is written as a flat polygon, without its normals",
            Some(c.location(first)),
        );
        w.count = count;
        w
    });
    Ok(Converted {
        text: c.out.text,
        warnings: warnings.into_iter().collect(),
        origins: c.out.origins,
    })
}

/// The settings nff2shade.awk starts every scene with.
const HEADER: &[&str] = &[
    "maxdepth 4",
    "sample 1 nojitter",
    "cutoff 0",
    "report verbose",
];

/// Entities between two looks at the cancel flag.
const CANCEL_EVERY: u32 = 4096;

/// Part of a value, for messages: "the radius", "the y of vertex 4".
#[derive(Clone, Copy)]
enum What {
    Is(&'static str),
    Vertex(u64, &'static str),
}

impl std::fmt::Display for What {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            What::Is(s) => f.write_str(s),
            What::Vertex(i, part) => write!(f, "the {part} of vertex {i}"),
        }
    }
}

const XYZ: [&str; 3] = ["x", "y", "z"];
const NORMAL_XYZ: [&str; 3] = ["normal's x", "normal's y", "normal's z"];

/// An entity being read: its keyword, for messages and origins.
#[derive(Clone, Copy)]
struct Entity {
    name: &'static str,
    at: usize,
}

struct Light {
    at: usize,
    pos: [f64; 3],
    color: Option<[f64; 3]>,
}

/// The viewpoint's parts, each with the place of its keyword.
#[derive(Default)]
struct View {
    from: Option<(usize, [f64; 3])>,
    at: Option<(usize, [f64; 3])>,
    up: Option<(usize, [f64; 3])>,
    angle: Option<(usize, f64)>,
    resolution: Option<(usize, [i32; 2])>,
}

struct Converter<'t> {
    name: Arc<str>,
    src: &'t str,
    words: Words<'t>,
    out: Text,
    lights: Vec<Light>,
    view: View,
    /// The first non-convex patch written flat, and how many there were.
    flat_patches: Option<(usize, u64)>,
}

impl<'t> Converter<'t> {
    fn run(&mut self, cancel: &Cancel) -> Result<(), NffError> {
        for line in HEADER {
            self.out.line(line, 0);
        }
        let mut since_check = 0;
        while let Some(w) = self.words.next() {
            self.comments();
            since_check += 1;
            if since_check == CANCEL_EVERY {
                since_check = 0;
                if cancel.is_set() {
                    return Err(NffError::new(NffErrorKind::Interrupted, None, None));
                }
            }
            self.entity(w)?;
        }
        self.comments();
        self.lights_and_view();
        Ok(())
    }

    fn entity(&mut self, w: Word<'t>) -> Result<(), NffError> {
        let e = |name| Entity { name, at: w.at };
        match w.text {
            // The viewpoint's parts are read wherever they are, as the awk
            // script reads them; `v` only introduces them.
            "v" => {}
            "from" => self.view.from = Some((w.at, self.numbers(e("from"), XYZ)?)),
            "at" => self.view.at = Some((w.at, self.numbers(e("at"), XYZ)?)),
            "up" => self.view.up = Some((w.at, self.numbers(e("up"), XYZ)?)),
            "angle" => {
                let [a] = self.numbers(e("angle"), ["the field of view"])?;
                self.view.angle = Some((w.at, a));
            }
            // Rayshade has no hither plane; the value is checked only.
            "hither" => drop(self.numbers(e("hither"), ["the distance"])?),
            "resolution" => self.resolution(e("resolution"))?,
            "b" => {
                let c = self.given(e("b"), ["the red", "the green", "the blue"])?;
                self.out.word("background");
                self.out.givens(&c);
                self.out.end_line(w.at);
            }
            "l" => self.light(e("l"))?,
            "f" => self.fill(e("f"))?,
            "c" => self.cone(e("c"))?,
            "s" => self.sphere(e("s"))?,
            "p" => self.polygon(e("p"), false)?,
            "pp" => self.polygon(e("pp"), true)?,
            other => {
                return Err(NffError::new(
                    NffErrorKind::UnknownEntity(shorten(other)),
                    Some(self.location(w.at)),
                    Some(
                        "NFF's entities are v (from, at, up, angle, hither, resolution), \
                         b, l, f, c, s, p, pp and # comments"
                            .into(),
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Comments read since the last entity, as rayshade comments.
    fn comments(&mut self) {
        for c in self.words.take_comments() {
            if c.text.is_empty() {
                continue;
            }
            // A `*/` would end the comment early; control characters are
            // of no use in one.
            let body: String = c
                .text
                .replace("*/", "* /")
                .chars()
                .map(|ch| if ch.is_control() { ' ' } else { ch })
                .collect();
            self.out.word("/* ");
            self.out.word(&body);
            self.out.line(" */", c.at);
        }
    }

    fn resolution(&mut self, e: Entity) -> Result<(), NffError> {
        let x = self.whole(e, What::Is("the width"))?;
        let y = self.whole(e, What::Is("the height"))?;
        // Rayshade's parser refuses such a `screen`; said here, the
        // message points into the NFF file.
        let side = |v: i64| v.clamp(i32::MIN.into(), i32::MAX.into()) as i32;
        let (x, y) = (side(x), side(y));
        check_resolution(x, y).map_err(|r| {
            NffError::new(NffErrorKind::Resolution(r), Some(self.location(e.at)), None)
        })?;
        self.view.resolution = Some((e.at, [x, y]));
        Ok(())
    }

    /// `l X Y Z [R G B]`: the colour is the rest of the light's line.
    fn light(&mut self, e: Entity) -> Result<(), NffError> {
        let pos = self.numbers(e, XYZ)?;
        let color = match self.words.next_on_line() {
            None => None,
            Some(red) => {
                let r = self.parse_number(e, red, What::Is("the light's red"))?;
                let mut rest = [0.0; 2];
                for (v, what) in rest
                    .iter_mut()
                    .zip(["the light's green", "the light's blue"])
                {
                    let Some(w) = self.words.next_on_line() else {
                        return Err(NffError::new(
                            NffErrorKind::LineEnds {
                                expected: format!("a number ({what})"),
                                entity: e.name,
                            },
                            Some(self.location(e.at)),
                            Some("a light's colour is three numbers on its line".into()),
                        ));
                    };
                    *v = self.parse_number(e, w, What::Is(what))?;
                }
                Some([r, rest[0], rest[1]])
            }
        };
        self.lights.push(Light {
            at: e.at,
            pos,
            color,
        });
        Ok(())
    }

    /// `f R G B Kd Ks Shine T index`, written as nff2shade.awk writes it.
    fn fill(&mut self, e: Entity) -> Result<(), NffError> {
        let [r, g, b, kd, ks, shine, t, index] = self.numbers(
            e,
            [
                "the red",
                "the green",
                "the blue",
                "Kd",
                "Ks",
                "Shine",
                "T",
                "the index of refraction",
            ],
        )?;
        // The script's guess at an ambient term, from the lights read so
        // far (NFF puts them before the objects).
        let n = self.lights.len() as f64;
        let ambient_share = if self.lights.is_empty() {
            0.1
        } else {
            n.sqrt() / (4.0 * n)
        };
        let diffuse = [r * kd, g * kd, b * kd];
        let ambient = diffuse.map(|d| ambient_share * d);
        let specular = [r * ks, g * ks, b * ks];
        // Reflected rays go as specular times reflect, transmitted ones as
        // specular times transp: the script's rule for the reflectivity.
        let reflect = if ks < 1.0 - t { 1.0 } else { 1.0 - t };
        for (what, v) in [
            ("the diffuse colour (colour times Kd)", &diffuse[..]),
            ("the specular colour (colour times Ks)", &specular[..]),
            ("the reflectivity (1 - T)", &[reflect][..]),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(NffError::new(
                    NffErrorKind::Overflow {
                        what,
                        entity: e.name,
                    },
                    Some(self.location(e.at)),
                    None,
                ));
            }
        }
        let nonzero = |c: &[f64; 3]| c.iter().any(|&x| x != 0.0);
        self.out.line("applysurf", e.at);
        if nonzero(&ambient) {
            self.out.word("\tambient");
            self.out.nums(&ambient);
            self.out.end_line(e.at);
        }
        if nonzero(&diffuse) {
            self.out.word("\tdiffuse");
            self.out.nums(&diffuse);
            self.out.end_line(e.at);
        }
        if ks != 0.0 {
            self.out.word("\tspecular");
            self.out.nums(&specular);
            self.out.word(" specpow");
            self.out.num(shine);
            self.out.end_line(e.at);
        }
        self.out.word("\treflect");
        self.out.num(reflect);
        self.out.end_line(e.at);
        if t != 0.0 || index != 0.0 {
            self.out.word("\ttransp");
            self.out.num(t);
            self.out.word(" index");
            self.out.num(index);
            self.out.end_line(e.at);
        }
        Ok(())
    }

    /// `c`, then base x y z radius, then apex x y z radius.
    fn cone(&mut self, e: Entity) -> Result<(), NffError> {
        let [bx, by, bz, br] = self.given(
            e,
            [
                "the base's x",
                "the base's y",
                "the base's z",
                "the base radius",
            ],
        )?;
        let [ax, ay, az, ar] = self.given(
            e,
            [
                "the apex's x",
                "the apex's y",
                "the apex's z",
                "the apex radius",
            ],
        )?;
        let (br, ar) = (radius(br), radius(ar));
        if br.value == ar.value {
            self.out.word("cylinder");
            self.out.given(br);
            self.out.givens(&[bx, by, bz, ax, ay, az]);
        } else {
            self.out.word("cone");
            self.out.givens(&[br, bx, by, bz, ar, ax, ay, az]);
        }
        self.out.end_line(e.at);
        Ok(())
    }

    /// `s X Y Z RADIUS`.
    fn sphere(&mut self, e: Entity) -> Result<(), NffError> {
        let [x, y, z, r] = self.given(
            e,
            [
                "the centre's x",
                "the centre's y",
                "the centre's z",
                "the radius",
            ],
        )?;
        self.out.word("sphere");
        self.out.givens(&[radius(r), x, y, z]);
        self.out.end_line(e.at);
        Ok(())
    }

    /// `p N` and N vertices, or `pp N` and N vertices with their normals.
    /// Three vertices make a triangle (with normals, a smooth one), more a
    /// polygon; a patch of more is a fan of smooth triangles when it is
    /// convex (its vertices' normals kept), else a flat polygon.
    fn polygon(&mut self, e: Entity, normals: bool) -> Result<(), NffError> {
        let count = self.whole(e, What::Is("the vertex count"))?;
        if count < 3 {
            return Err(NffError::new(
                NffErrorKind::TooFewVertices {
                    entity: e.name,
                    count,
                },
                Some(self.location(e.at)),
                None,
            ));
        }
        // Vertices are kept as they are read, so that a count the file
        // does not hold costs nothing before the file ends.
        let mut points = Vec::new();
        let mut norms = Vec::new();
        for i in 1..=count as u64 {
            let p = self.vertex(e, i, XYZ)?;
            points.push(p);
            if normals {
                norms.push(self.vertex(e, i, NORMAL_XYZ)?);
            }
        }
        if !normals || points.len() == 3 {
            let keyword = if points.len() == 3 {
                "triangle"
            } else {
                "poly"
            };
            self.vertex_lines(keyword, e.at, &points, normals.then_some(&norms[..]));
            return Ok(());
        }
        let corners: Vec<Vec3> = points
            .iter()
            .map(|p| vec3(p[0].value, p[1].value, p[2].value))
            .collect();
        if convex(&corners) {
            for i in 1..points.len() - 1 {
                let fan = [0, i, i + 1];
                let (p, n) = (fan.map(|k| points[k]), fan.map(|k| norms[k]));
                self.vertex_lines("triangle", e.at, &p, Some(&n));
            }
        } else {
            let (first, count) = self.flat_patches.unwrap_or((e.at, 0));
            self.flat_patches = Some((first, count + 1));
            self.vertex_lines("poly", e.at, &points, None);
        }
        Ok(())
    }

    fn vertex(
        &mut self,
        e: Entity,
        i: u64,
        parts: [&'static str; 3],
    ) -> Result<[Num<'t>; 3], NffError> {
        let mut v = [Num::default(); 3];
        for (x, part) in v.iter_mut().zip(parts) {
            *x = self.number(e, What::Vertex(i, part))?;
        }
        Ok(v)
    }

    /// `keyword`, then a line per vertex (with its normal when given).
    fn vertex_lines(
        &mut self,
        keyword: &str,
        at: usize,
        points: &[[Num; 3]],
        normals: Option<&[[Num; 3]]>,
    ) {
        self.out.line(keyword, at);
        for (i, p) in points.iter().enumerate() {
            self.out.word("\t");
            self.out.bare_given(p[0]);
            self.out.givens(&p[1..]);
            if let Some(n) = normals {
                self.out.word(" ");
                self.out.givens(&n[i]);
            }
            self.out.end_line(at);
        }
    }

    /// The lights, then the viewpoint, as the script writes them at the end.
    fn lights_and_view(&mut self) {
        let n = self.lights.len() as f64;
        let intensity = n.sqrt() / n;
        for l in &self.lights {
            self.out.word("light");
            match l.color {
                None => self.out.num(intensity),
                Some(c) => self.out.nums(&c.map(|c| c * intensity)),
            }
            self.out.word(" point");
            self.out.nums(&l.pos);
            self.out.end_line(l.at);
        }
        let v = &self.view;
        for (keyword, part) in [("eyep", v.from), ("lookp", v.at), ("up", v.up)] {
            if let Some((at, p)) = part {
                self.out.word(keyword);
                self.out.nums(&p);
                self.out.end_line(at);
            }
        }
        if let Some((at, a)) = v.angle {
            self.out.word("fov");
            self.out.num(a);
            self.out.end_line(at);
        }
        if let Some((at, [x, y])) = v.resolution {
            self.out.word("screen");
            self.out.nums(&[x.into(), y.into()]);
            self.out.end_line(at);
        }
    }

    fn numbers<const N: usize>(
        &mut self,
        e: Entity,
        what: [&'static str; N],
    ) -> Result<[f64; N], NffError> {
        Ok(self.given(e, what)?.map(|n| n.value))
    }

    /// Numbers with their text, for writing on as they are.
    fn given<const N: usize>(
        &mut self,
        e: Entity,
        what: [&'static str; N],
    ) -> Result<[Num<'t>; N], NffError> {
        let mut v = [Num::default(); N];
        for (x, what) in v.iter_mut().zip(what) {
            *x = self.number(e, What::Is(what))?;
        }
        Ok(v)
    }

    fn next_word(
        &mut self,
        e: Entity,
        expected: &dyn Fn() -> String,
    ) -> Result<Word<'t>, NffError> {
        self.words.next().ok_or_else(|| {
            NffError::new(
                NffErrorKind::FileEnds {
                    expected: expected(),
                    entity: e.name,
                },
                Some(self.location(e.at)),
                None,
            )
        })
    }

    fn number(&mut self, e: Entity, what: What) -> Result<Num<'t>, NffError> {
        let w = self.next_word(e, &|| format!("a number ({what})"))?;
        let value = self.parse_number(e, w, what)?;
        Ok(Num {
            value,
            text: w.text,
        })
    }

    fn parse_number(&self, e: Entity, w: Word, what: What) -> Result<f64, NffError> {
        match w.text.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(self.at_word(
                e,
                w,
                NffErrorKind::NotFinite {
                    what: what.to_string(),
                    entity: e.name,
                    found: shorten(w.text),
                },
            )),
            Err(_) => Err(self.at_word(
                e,
                w,
                NffErrorKind::Expected {
                    expected: format!("a number ({what})"),
                    entity: e.name,
                    found: shorten(w.text),
                },
            )),
        }
    }

    /// A whole number (`3`, also `3.0`); one beyond i64 is taken as the
    /// largest.
    fn whole(&mut self, e: Entity, what: What) -> Result<i64, NffError> {
        let w = self.next_word(e, &|| format!("a whole number ({what})"))?;
        if let Ok(n) = w.text.parse::<i64>() {
            return Ok(n);
        }
        match w.text.parse::<f64>() {
            Ok(x) if x.is_finite() && x.fract() == 0.0 => Ok(x as i64),
            _ => Err(self.at_word(
                e,
                w,
                NffErrorKind::Expected {
                    expected: format!("a whole number ({what})"),
                    entity: e.name,
                    found: shorten(w.text),
                },
            )),
        }
    }

    /// An error at word `w` of entity `e`, noting where `e` is when that
    /// is on another line.
    fn at_word(&self, e: Entity, w: Word, kind: NffErrorKind) -> NffError {
        let loc = self.location(w.at);
        let start = self.location(e.at);
        let note =
            (start.line != loc.line).then(|| format!("`{}` is at line {}", e.name, start.line));
        NffError::new(kind, Some(loc), note)
    }

    fn location(&self, at: usize) -> Location {
        locate(&self.name, self.src, &line_starts(self.src), at)
    }
}

/// A radius as rayshade takes it: a negative one (the inside visible in
/// NFF) made positive, as rayshade's surfaces show both sides and it would
/// drop the object.
fn radius(r: Num) -> Num {
    match r.text.strip_prefix('-') {
        Some(text) => Num {
            value: -r.value,
            text,
        },
        None => r,
    }
}

/// Longest piece of a bad word kept for its message.
const SHOWN_WORD: usize = 64;

fn shorten(word: &str) -> String {
    match word.char_indices().nth(SHOWN_WORD) {
        Some((cut, _)) => format!("{}...", &word[..cut]),
        None => word.to_string(),
    }
}

/// Whether the polygon through `p` turns the same way at every vertex
/// (straight runs allowed), seen along its Newell normal.
fn convex(p: &[Vec3]) -> bool {
    let n = p.len();
    let mut normal = vec3(0.0, 0.0, 0.0);
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        normal += vec3(
            (a.y - b.y) * (a.z + b.z),
            (a.z - b.z) * (a.x + b.x),
            (a.x - b.x) * (a.y + b.y),
        );
    }
    // Zero (all in a line) or not a number (overflow): no plane to judge in.
    let length2 = normal.dot(normal);
    if length2.is_nan() || length2 <= 0.0 {
        return false;
    }
    (0..n).all(|i| {
        let (a, b, c) = (p[i], p[(i + 1) % n], p[(i + 2) % n]);
        (b - a).cross(c - b).dot(normal) >= 0.0
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn converted(nff: &str) -> Converted {
        convert("t.nff", nff, &Cancel::default()).unwrap_or_else(|e| panic!("{nff:?}: {e}"))
    }

    /// The text written for `nff`, without the settings every scene starts
    /// with.
    fn body(nff: &str) -> String {
        let c = converted(nff);
        let header: String = HEADER.iter().map(|l| format!("{l}\n")).collect();
        c.text
            .strip_prefix(&header)
            .unwrap_or_else(|| panic!("no header in {:?}", c.text))
            .to_string()
    }

    fn error(nff: &str) -> NffError {
        match convert("t.nff", nff, &Cancel::default()) {
            Ok(c) => panic!("{nff:?} converted to {:?}", c.text),
            Err(e) => e,
        }
    }

    /// Line, column and the message of the error for `nff`.
    fn error_at(nff: &str) -> (u32, u32, String) {
        let e = error(nff);
        let loc = e.location().cloned().expect("a location");
        (loc.line, loc.col, e.to_string())
    }

    #[test]
    fn every_scene_starts_with_the_awk_settings() {
        assert_eq!(
            converted("").text,
            "maxdepth 4\nsample 1 nojitter\ncutoff 0\nreport verbose\n"
        );
    }

    #[test]
    fn the_viewpoint_comes_last_as_eyep_lookp_up_fov_screen() {
        let nff = "v\nfrom 2.1 1.3 1.7\nat 0 0 0\nup 0 0 1\nangle 45\nhither 0.01\n\
                   resolution 512 256\ns 0 0 0 1\n";
        assert_eq!(
            body(nff),
            "sphere 1 0 0 0\neyep 2.1 1.3 1.7\nlookp 0 0 0\nup 0 0 1\nfov 45\nscreen 512 256\n"
        );
        // Parts not given are not written (rayshade's defaults apply); the
        // last of a repeated part counts; `v` itself is optional.
        assert_eq!(body("angle 30\nangle 40.5\n"), "fov 40.5\n");
        assert_eq!(body("v\nresolution 64.0 48\n"), "screen 64 48\n");
    }

    #[test]
    fn background_is_written_where_it_stands() {
        assert_eq!(
            body("b 0.078 0.361 0.753\ns 0 0 0 1\n"),
            "background 0.078 0.361 0.753\nsphere 1 0 0 0\n"
        );
    }

    #[test]
    fn lights_share_an_intensity_of_sqrt_n_over_n_and_keep_their_colour() {
        assert_eq!(body("l 1 2 3\n"), "light 1 point 1 2 3\n");
        let three = body("l 4 3 2\nl 1 -4 4\nl -3 1 5 1 0.5 0\n");
        let i = 3f64.sqrt() / 3.0;
        assert_eq!(
            three,
            format!(
                "light {i:?} point 4 3 2\nlight {i:?} point 1 -4 4\nlight {i:?} {:?} 0 point -3 1 5\n",
                0.5 * i
            )
        );
        // The colour is the rest of the light's line only.
        let (line, col, msg) = error_at("l 1 2 3\n1 1 1\n");
        assert_eq!((line, col), (2, 1));
        assert_eq!(msg, "unknown NFF entity `1`");
        let (line, col, msg) = error_at("s 0 0 0 1\nl 1 2 3 0.5 0.5\ns 0 0 0 1\n");
        assert_eq!((line, col), (2, 1));
        assert_eq!(
            msg,
            "expected a number (the light's blue) after `l`, found the end of the line"
        );
    }

    #[test]
    fn fill_colours_become_surfaces_as_the_awk_script_makes_them() {
        // Two lights so far: the ambient share is sqrt(2) / 8.
        let nff = "l 0 0 9\nl 0 9 9\nf 1 0.5 0.25 0.8 0.25 30 0.5 1.5\n";
        let a = 2f64.sqrt() / 8.0;
        let expected = format!(
            "applysurf\n\tambient {:?} {:?} {:?}\n\tdiffuse 0.8 0.4 0.2\n\
             \tspecular 0.25 0.125 0.0625 specpow 30\n\treflect 1\n\ttransp 0.5 index 1.5\n",
            a * 0.8,
            a * 0.4,
            a * 0.2
        );
        assert!(body(nff).starts_with(&expected), "{}", body(nff));
        // Before any light the share is 0.1; no Ks, no specular; T and
        // index both 0, no transparency; Ks of at least 1 - T makes the
        // reflectivity 1 - T; no colour, no ambient or diffuse.
        assert_eq!(
            body("f 1 1 1 1 0 100000 0 0\n"),
            "applysurf\n\tambient 0.1 0.1 0.1\n\tdiffuse 1 1 1\n\treflect 1\n"
        );
        assert_eq!(
            body("f 0 0 0 1 0.75 5 0.5 0\n"),
            "applysurf\n\tspecular 0 0 0 specpow 5\n\treflect 0.5\n\ttransp 0.5 index 0\n"
        );
        let (line, _, msg) = error_at("\nf 1e300 1 1 1e300 0 0 0 0\n");
        assert_eq!(line, 2);
        assert_eq!(
            msg,
            "the diffuse colour (colour times Kd) of `f` is too large (it overflows)"
        );
    }

    #[test]
    fn cones_and_cylinders_on_one_line_or_three() {
        assert_eq!(
            body("c\n0 0 0 0.15\n0 0 1 0.1\n"),
            "cone 0.15 0 0 0 0.1 0 0 1\n"
        );
        assert_eq!(
            body("c 0 0 0 0.15 0 0 1 0.1\n"),
            body("c\n0 0 0 0.15\n0 0 1 0.1\n")
        );
        assert_eq!(
            body("c 1 2 3 0.5 1 2 4 0.5\n"),
            "cylinder 0.5 1 2 3 1 2 4\n"
        );
        // Negative radii (only the inside visible): rayshade shows both
        // sides, and would drop a negative radius.
        assert_eq!(body("c 0 0 0 -1 0 0 1 -0.5\n"), "cone 1 0 0 0 0.5 0 0 1\n");
    }

    #[test]
    fn spheres_put_the_radius_first() {
        assert_eq!(body("s 1 2 3 0.5\n"), "sphere 0.5 1 2 3\n");
        assert_eq!(body("s 1 2 3 -0.5\n"), "sphere 0.5 1 2 3\n");
    }

    #[test]
    fn polygons_of_three_are_triangles() {
        assert_eq!(
            body("p 3\n0 0 0\n1 0 0\n0 1 0\n"),
            "triangle\n\t0 0 0\n\t1 0 0\n\t0 1 0\n"
        );
        assert_eq!(
            body("p 4 0 0 0 1 0 0 1 1 0 0 1 0"),
            "poly\n\t0 0 0\n\t1 0 0\n\t1 1 0\n\t0 1 0\n"
        );
        let (line, col, msg) = error_at("s 0 0 0 1\n  p 2\n0 0 0\n1 0 0\n");
        assert_eq!((line, col), (2, 3));
        assert_eq!(msg, "`p` needs at least 3 vertices, not 2");
    }

    #[test]
    fn patches_keep_their_normals() {
        assert_eq!(
            body("pp 3\n0 0 0 0 0 1\n1 0 0 0 0.5 1\n0 1 0 0.5 0 1\n"),
            "triangle\n\t0 0 0  0 0 1\n\t1 0 0  0 0.5 1\n\t0 1 0  0.5 0 1\n"
        );
        // A convex patch of four: a fan of two smooth triangles.
        let square = "pp 4\n0 0 0 0 0 1\n1 0 0 1 0 1\n1 1 0 1 1 1\n0 1 0 0 1 1\n";
        let c = converted(square);
        assert!(c.warnings.is_empty());
        assert_eq!(
            body(square),
            "triangle\n\t0 0 0  0 0 1\n\t1 0 0  1 0 1\n\t1 1 0  1 1 1\n\
             triangle\n\t0 0 0  0 0 1\n\t1 1 0  1 1 1\n\t0 1 0  0 1 1\n"
        );
        // Not convex: flat, with one warning for all such patches.
        let dart = "pp 4\n0 0 0 0 0 1\n2 1 0 0 0 1\n0 2 0 0 0 1\n1 1 0 0 0 1\n";
        let c = converted(&format!("s 0 0 0 1\n{dart}{dart}"));
        assert_eq!(body(dart), "poly\n\t0 0 0\n\t2 1 0\n\t0 2 0\n\t1 1 0\n");
        assert_eq!(c.warnings.len(), 1);
        let w = &c.warnings[0];
        assert_eq!((w.count, w.loc.as_ref().map(|l| l.line)), (2, Some(2)));
    }

    fn is_convex(points: &[[f64; 3]]) -> bool {
        convex(
            &points
                .iter()
                .map(|&[x, y, z]| vec3(x, y, z))
                .collect::<Vec<_>>(),
        )
    }

    #[test]
    fn convexity_follows_the_turns() {
        let square = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        assert!(is_convex(&square));
        let mut clockwise = square;
        clockwise.reverse();
        assert!(is_convex(&clockwise), "either winding");
        let with_straight_run = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        assert!(is_convex(&with_straight_run));
        let dart = [
            [0.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [0.0, 2.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        assert!(!is_convex(&dart));
        let line = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
        ];
        assert!(!is_convex(&line));
    }

    #[test]
    fn comments_are_kept() {
        assert_eq!(
            body("# made by hand */ here\ns 0 0 0 1 # the ball\n#\n"),
            "/* made by hand * / here */\nsphere 1 0 0 0\n/* the ball */\n"
        );
    }

    #[test]
    fn bad_words_are_reported_where_they_are() {
        let (line, col, msg) = error_at("s 0 0 0 1\n\tcube 1 2 3\n");
        assert_eq!((line, col), (2, 2));
        assert_eq!(msg, "unknown NFF entity `cube`");
        assert!(
            error("x")
                .note()
                .unwrap()
                .to_string()
                .contains("b, l, f, c, s, p, pp")
        );
        let (line, col, msg) = error_at("s 1 2 x 4\n");
        assert_eq!((line, col), (1, 7));
        assert_eq!(
            msg,
            "expected a number (the centre's z) after `s`, found `x`"
        );
        let (_, _, msg) = error_at("s 1 2 3 1e999\n");
        assert_eq!(msg, "`1e999` is not a finite number (the radius of `s`)");
        let (_, _, msg) = error_at("b nan 0 0\n");
        assert_eq!(msg, "`nan` is not a finite number (the red of `b`)");
        let (_, _, msg) = error_at("p 3.5\n");
        assert_eq!(
            msg,
            "expected a whole number (the vertex count) after `p`, found `3.5`"
        );
        let long = "z".repeat(1000);
        assert!(error(&long).to_string().len() < 100);
    }

    #[test]
    fn a_file_that_ends_inside_an_entity_points_at_the_entity() {
        // A vertex missing, and the next entity read in its place.
        let e = error("p 3\n0 0 0\n1 0 0\ns 0 0 0 1\n");
        let loc = e.location().cloned().unwrap();
        assert_eq!((loc.line, loc.col), (4, 1));
        assert_eq!(
            e.to_string(),
            "expected a number (the x of vertex 3) after `p`, found `s`"
        );
        assert_eq!(e.note(), Some("`p` is at line 1"));
        // The file ends: the polygon is the place.
        let e = error("s 0 0 0 1\npp 3\n0 0 0 0 0 1\n1 0 0 0 0\n");
        let loc = e.location().cloned().unwrap();
        assert_eq!((loc.line, loc.col), (2, 1));
        assert_eq!(
            e.to_string(),
            "the file ends inside `pp`: expected a number (the normal's z of vertex 2)"
        );
        // A count the file cannot hold is found out by reading.
        let e = error("p 99999999999999999999\n0 0 0\n");
        assert!(e.to_string().starts_with("the file ends inside `p`"), "{e}");
    }

    #[test]
    fn resolutions_rayshade_refuses_are_refused_here() {
        let (line, col, msg) = error_at("v\nresolution 0 10\n");
        assert_eq!((line, col), (2, 1));
        assert!(
            msg.contains("0x10") || msg.contains("0 x 10") || msg.contains("10"),
            "{msg}"
        );
        assert!(matches!(
            error("resolution 99999999999 99999999999").kind(),
            NffErrorKind::Resolution(_)
        ));
    }

    #[test]
    fn a_set_cancel_flag_stops_the_conversion() {
        use std::sync::atomic::AtomicBool;
        let cancel = Cancel::new(Arc::new(AtomicBool::new(true)));
        let nff = "s 0 0 0 1\n".repeat(2 * CANCEL_EVERY as usize);
        let e = convert("t.nff", &nff, &cancel).unwrap_err();
        assert!(matches!(e.kind(), NffErrorKind::Interrupted));
        assert_eq!(Diagnostic::from(e).message, crate::cancel::INTERRUPTED);
    }

    #[test]
    fn the_text_written_parses_and_its_lines_map_back() {
        use crate::lang::parser::{ParseOptions, parse};
        let nff = "# all of NFF\nb 0.1 0.2 0.3\nv\nfrom 0 -10 2\nat 0 0 0\nup 0 0 1\n\
                   angle 40\nhither 1\nresolution 32 24\nl 5 -5 5\nl -5 -5 5 1 0.5 0.25\n\
                   f 1 0.5 0.2 0.8 0.2 20 0.3 1.2\nc 0 0 0 1 0 0 1 0.5\nc\n2 0 0 0.5\n2 0 1 0.5\n\
                   s 0 0 2 0.5\np 3\n0 0 0\n1 0 0\n0 1 0\np 4 0 0 0 1 0 0 1 1 0 0 1 0\n\
                   pp 3\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n\
                   pp 4\n0 0 3 0 0 1\n1 0 3 0 0 1\n1 1 3 0 0 1\n0 1 3 0 0 1\n\
                   p 3\n0 0 0\n1 0 0\n2 0 0\n";
        let c = converted(nff);
        let map = c.source_map("t.nff", nff);
        let parsed = parse(&c.text, &map, &ParseOptions::default())
            .unwrap_or_else(|e| panic!("{e}\n{}", c.text));
        assert_eq!(parsed.scene.lights.len(), 2);
        // 2 cones, a sphere, a triangle, a polygon, a triangle, the
        // patch's 2; the last triangle is degenerate.
        assert_eq!(parsed.scene.world_children().len(), 8);
        let w = &parsed.warnings;
        assert_eq!(w.len(), 1, "{w:?}");
        let loc = w[0].loc.as_ref().unwrap();
        assert_eq!((&*loc.file, loc.line, loc.col), ("t.nff", 32, 1));
        assert_eq!(loc.text.as_deref(), Some("p 3"));
    }
}
