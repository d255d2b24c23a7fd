//! How a primitive's or a texture's arguments are written in a scene.
//!
//! Each primitive (`geom`) and texture (`texture`) describes itself once:
//! its keyword, the parameters that follow it, and the function that builds
//! it from their values. The parser reads any description the same way
//! (`lang::parser::args`), so a new primitive needs no grammar of its own,
//! and what a keyword takes is written in one place only.

use crate::math::{Color, Vec2, Vec3};
use crate::model::ModelError;
use crate::model::surface::Surface;

/// Octaves of noise beyond this add nothing visible (each halves the
/// detail again) and would only make the render crawl.
pub const MAX_OCTAVES: i32 = 100;

/// Checks an octave count as the parser reads it (textures and the fog
/// deck).
pub fn check_octaves(octaves: i32) -> Result<(), ModelError> {
    if octaves > MAX_OCTAVES {
        return Err(ModelError::TooManyOctaves { octaves });
    }
    Ok(())
}

/// One parameter, in the order written. The name says what the value is
/// (it appears in messages: "expected a number (the radius) after `sphere`").
#[derive(Debug)]
pub enum Param {
    /// A constant expression.
    Number(&'static str),
    /// A constant expression truncated toward zero (rayshade's `IExpr`).
    Whole(&'static str),
    /// A whole number of noise octaves, at most [`MAX_OCTAVES`].
    Octaves,
    /// Three numbers.
    Vector(&'static str),
    /// Three numbers: red, green, blue.
    Color(&'static str),
    /// Two numbers.
    Uv(&'static str),
    /// A surface: a name, `cursurf`, or components.
    Surface(&'static str),
    /// A data file the scene reads. Written first, a surface may come
    /// before it (`heightfield [SURFACE] FILE`).
    File(&'static str),
    /// A data file, if a name follows.
    OptFile(&'static str),
    /// This keyword, if it follows (`noshadow`).
    Flag(&'static str),
    /// The group again and again while a number follows, at most `max`
    /// times (`what` names one group in the message past that).
    Repeat {
        group: &'static [Param],
        max: usize,
        what: &'static str,
    },
    /// The group, if a number follows.
    Optional(&'static [Param]),
    /// Keyword options in any order, each with its own parameters, as
    /// long as one follows (an image texture's `component`, `tile`...).
    Options(&'static [(&'static str, &'static [Param])]),
    /// One of these keywords.
    Word(&'static [&'static str]),
    /// `map uv`, or `map planar|cylindrical|spherical` with optional
    /// origin and axes.
    Mapping,
}

/// A texture mapping as written after `map`.
#[derive(Clone, Debug, PartialEq)]
pub enum MappingSpec {
    Uv,
    /// Optional (origin, up/normal axis, u axis).
    Spherical(Option<(Vec3, Vec3, Vec3)>),
    Cylindrical(Option<(Vec3, Vec3, Vec3)>),
    Planar(Option<(Vec3, Vec3, Vec3)>),
}

/// A value read for a [`Param`].
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Number(f64),
    Whole(i32),
    Vector(Vec3),
    Color(Color),
    Uv(Vec2),
    Surface(Box<Surface>),
    File(String),
    /// An optional file or group left out.
    Absent,
    /// How many groups a `Repeat` read, or 1 for an `Optional` group or a
    /// `Flag` given.
    Count(usize),
    /// Which `Options` entry follows (its keyword), with its values after it.
    Chosen(&'static str),
    /// The end of an `Options` list.
    End,
    Word(&'static str),
    Mapping(Box<MappingSpec>),
    /// Already taken by the builder.
    Taken,
}

/// The values read for a description, in order, taken one by one by its
/// builder. A builder that takes a value of another kind than its
/// parameters give is a mistake in the description, which the tests of
/// every keyword find: it panics.
#[derive(Debug, Default)]
pub struct Args {
    values: Vec<Value>,
    next: usize,
}

impl Args {
    /// Keeps `buffer`'s allocation (the parser reuses one for every object).
    pub fn reuse(mut buffer: Args) -> Args {
        buffer.values.clear();
        buffer.next = 0;
        buffer
    }

    pub fn push(&mut self, v: Value) {
        self.values.push(v);
    }

    /// Values read so far.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Sets the `Count` pushed at `at` once the groups after it are read.
    pub fn set_count(&mut self, at: usize, n: usize) {
        self.values[at] = Value::Count(n);
    }

    fn take(&mut self) -> Value {
        let v = std::mem::replace(&mut self.values[self.next], Value::Taken);
        self.next += 1;
        v
    }

    fn wrong(v: &Value, wanted: &str) -> ! {
        panic!("description mismatch: {wanted} wanted, {v:?} read")
    }

    pub fn number(&mut self) -> f64 {
        match self.take() {
            Value::Number(v) => v,
            v => Self::wrong(&v, "a number"),
        }
    }

    pub fn whole(&mut self) -> i32 {
        match self.take() {
            Value::Whole(v) => v,
            v => Self::wrong(&v, "a whole number"),
        }
    }

    pub fn vector(&mut self) -> Vec3 {
        match self.take() {
            Value::Vector(v) => v,
            v => Self::wrong(&v, "a vector"),
        }
    }

    pub fn color(&mut self) -> Color {
        match self.take() {
            Value::Color(c) => c,
            v => Self::wrong(&v, "a color"),
        }
    }

    pub fn uv(&mut self) -> Vec2 {
        match self.take() {
            Value::Uv(v) => v,
            v => Self::wrong(&v, "a (u, v) pair"),
        }
    }

    pub fn surface(&mut self) -> Surface {
        match self.take() {
            Value::Surface(s) => *s,
            v => Self::wrong(&v, "a surface"),
        }
    }

    pub fn file(&mut self) -> String {
        match self.take() {
            Value::File(f) => f,
            v => Self::wrong(&v, "a file name"),
        }
    }

    pub fn opt_file(&mut self) -> Option<String> {
        match self.take() {
            Value::File(f) => Some(f),
            Value::Absent => None,
            v => Self::wrong(&v, "a file name or nothing"),
        }
    }

    /// Groups read by a `Repeat`, or 0 or 1 for an `Optional`; the
    /// groups' values follow.
    pub fn count(&mut self) -> usize {
        match self.take() {
            Value::Count(n) => n,
            v => Self::wrong(&v, "a count"),
        }
    }

    /// The keyword of the next option of an `Options` list, or `None` at
    /// the list's end.
    pub fn option(&mut self) -> Option<&'static str> {
        match self.take() {
            Value::Chosen(i) => Some(i),
            Value::End => None,
            v => Self::wrong(&v, "an option"),
        }
    }

    pub fn word(&mut self) -> &'static str {
        match self.take() {
            Value::Word(w) => w,
            v => Self::wrong(&v, "a keyword"),
        }
    }

    pub fn mapping(&mut self) -> MappingSpec {
        match self.take() {
            Value::Mapping(m) => *m,
            v => Self::wrong(&v, "a mapping"),
        }
    }

    /// The next `N` numbers, those of numbers, vectors, colors and
    /// (u, v) pairs in turn (a vector's three, x first): how a
    /// description of numbers only is written plainly.
    pub fn numbers<const N: usize>(&mut self) -> [f64; N] {
        let mut out = [0.0; N];
        let mut k = 0;
        while k < N {
            let v = self.take();
            let xs: &[f64] = match &v {
                Value::Number(x) => &[*x],
                Value::Vector(p) => &[p.x, p.y, p.z],
                Value::Color(c) => &[c.r, c.g, c.b],
                Value::Uv(t) => &[t.u, t.v],
                v => Self::wrong(v, "numbers"),
            };
            out[k..k + xs.len()].copy_from_slice(xs);
            k += xs.len();
        }
        out
    }

    /// Whether a `Flag`'s keyword was given.
    pub fn flag(&mut self) -> bool {
        match self.take() {
            Value::Count(n) => n == 1,
            v => Self::wrong(&v, "a flag"),
        }
    }

    /// Whether every value read was taken: a description whose builder
    /// leaves values behind is a mistake too (checked in debug builds).
    pub fn all_taken(&self) -> bool {
        self.next == self.values.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    #[test]
    fn values_are_taken_in_order() {
        let mut a = Args::default();
        a.push(Value::Number(2.0));
        a.push(Value::Vector(vec3(1.0, 2.0, 3.0)));
        a.push(Value::Absent);
        a.push(Value::Count(0));
        assert_eq!(a.number(), 2.0);
        assert!(!a.all_taken());
        assert_eq!(a.vector(), vec3(1.0, 2.0, 3.0));
        assert_eq!(a.opt_file(), None);
        assert_eq!(a.count(), 0);
        assert!(a.all_taken());
        let a = Args::reuse(a);
        assert!(a.all_taken() && a.values.is_empty());
    }

    #[test]
    #[should_panic(expected = "description mismatch")]
    fn a_builder_reading_the_wrong_kind_is_caught() {
        let mut a = Args::default();
        a.push(Value::Number(1.0));
        a.vector();
    }

    #[test]
    fn octaves_are_bounded() {
        assert!(check_octaves(MAX_OCTAVES).is_ok());
        let e = check_octaves(MAX_OCTAVES + 1).unwrap_err();
        assert_eq!(e, ModelError::TooManyOctaves { octaves: 101 });
        assert_eq!(
            e.to_string(),
            "101 octaves of noise are too many (at most 100)"
        );
    }
}
