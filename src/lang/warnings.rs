//! The parser's warnings, counted by kind.
//!
//! Generated scenes repeat a mistake thousands of times (SPD's lattice
//! redefines its surfaces over and over, its NURBS test orders the vertices
//! of every triangle against their normals), and thousands of identical
//! messages would bury everything else. Each kind is therefore reported
//! once: as it is when it happened once, else as one line with the count and
//! the first place.

use std::collections::HashSet;

use super::diag::{Diagnostic, Location};

/// One occurrence of a warning, with what its message needs.
#[derive(Clone, Debug, PartialEq)]
pub enum Warning {
    /// An object that cannot be built (zero radius, collinear vertices...)
    /// is left out; the reason is rayshade's message.
    Ignored(String),
    /// An aggregate with nothing in it is left out.
    EmptyAggregate,
    /// A CSG object with fewer than two operands is left out.
    CsgTooFew,
    /// A CSG operand that encloses no volume (rayshade advises once).
    CsgOpen(&'static str),
    /// An animated expression is not a finite number at the start.
    NotFinite(f64),
    /// A surface name defined again.
    SurfaceRedefined(String),
    /// A Phong triangle whose first vertex normal points against the normal
    /// of its vertex order: rayshade turns the triangle to follow the
    /// vertex normals.
    InconsistentNormals,
    /// A rotation about an axis shorter than EPSILON.
    DegenerateRotation,
}

impl Warning {
    /// Whether two warnings are repeats of one another. Ignored objects are
    /// told apart by reason ("Degenerate triangle." is not "Degenerate
    /// polygon."); everything else by kind alone, so that redefinitions of
    /// different surfaces are counted together.
    fn repeats(&self, other: &Warning) -> bool {
        match (self, other) {
            (Warning::Ignored(a), Warning::Ignored(b)) => a == b,
            _ => std::mem::discriminant(self) == std::mem::discriminant(other),
        }
    }

    /// The name the warning is about, for counting how many differ.
    fn subject(&self) -> Option<&str> {
        match self {
            Warning::SurfaceRedefined(name) => Some(name),
            _ => None,
        }
    }

    /// The message of a warning that happened once.
    fn message(&self) -> String {
        match self {
            Warning::Ignored(reason) => format!("{reason} (object ignored)"),
            Warning::EmptyAggregate => "null object defined (empty aggregate ignored)".into(),
            Warning::CsgTooFew => "CSG needs at least two objects (ignored)".into(),
            Warning::CsgOpen(what) => format!(
                "CSG with an object that encloses no volume (a `{what}`); the result may not be what you expect"
            ),
            Warning::NotFinite(v) => {
                format!("this expression is not a finite number ({v}) at time 0, frame 0")
            }
            Warning::SurfaceRedefined(name) => {
                format!("surface `{name}` redefined (what follows uses the new definition)")
            }
            Warning::InconsistentNormals => {
                "triangle has inconsistent normals (its vertex normals \
                 point against its vertex order; it is turned to follow them)"
                    .into()
            }
            Warning::DegenerateRotation => "degenerate rotation axis (shorter than 1e-5): the \
                 object is not rotated but scaled by the cosine of the angle"
                .into(),
        }
    }

    /// The message standing for `count` (at least two) warnings of this
    /// kind, the first being `self`, about `names` different subjects.
    fn summary(&self, count: u64, names: usize) -> String {
        match self {
            Warning::Ignored(reason) => {
                format!("{} ({count} objects ignored)", reason.trim_end_matches('.'))
            }
            Warning::EmptyAggregate => {
                format!("null object defined {count} times (empty aggregates ignored)")
            }
            Warning::CsgTooFew => {
                format!("CSG needs at least two objects ({count} CSG objects ignored)")
            }
            Warning::CsgOpen(what) => format!(
                "{count} CSG objects combine objects that enclose no volume (the first a `{what}`); \
                 the results may not be what you expect"
            ),
            Warning::NotFinite(_) => {
                format!("{count} expressions are not finite numbers at time 0, frame 0")
            }
            Warning::SurfaceRedefined(name) if names <= 1 => {
                format!("surface `{name}` redefined {count} times")
            }
            Warning::SurfaceRedefined(name) => {
                let others = names - 1;
                let s = if others == 1 { "" } else { "s" };
                format!(
                    "surfaces redefined {count} times ({names} names: `{name}` and {others} other{s})"
                )
            }
            Warning::InconsistentNormals => {
                format!("{count} triangles have inconsistent normals")
            }
            Warning::DegenerateRotation => {
                format!("{count} rotations have a degenerate axis")
            }
        }
    }
}

struct Entry {
    first: Warning,
    loc: Location,
    count: u64,
    /// The different subjects seen (the first included).
    names: HashSet<String>,
}

/// Warnings as they are found, one entry per kind in order of first
/// appearance.
#[derive(Default)]
pub(crate) struct Warnings {
    /// A scene raises a handful of kinds at most, so a list is searched.
    entries: Vec<Entry>,
}

impl Warnings {
    /// Records a warning. `loc` is asked for only at the first of its kind:
    /// a location copies its source line, which a million repeats need not.
    pub fn add(&mut self, w: Warning, loc: impl FnOnce() -> Location) {
        if let Some(e) = self.entries.iter_mut().find(|e| e.first.repeats(&w)) {
            e.count += 1;
            if let Some(name) = w.subject()
                && !e.names.contains(name)
            {
                e.names.insert(name.to_string());
            }
            return;
        }
        let names = w.subject().map(str::to_string).into_iter().collect();
        self.entries.push(Entry {
            first: w,
            loc: loc(),
            count: 1,
            names,
        });
    }

    /// One diagnostic per kind.
    pub fn finish(self) -> Vec<Diagnostic> {
        self.entries
            .into_iter()
            .map(|e| {
                if e.count == 1 {
                    return Diagnostic::warning(e.first.message(), Some(e.loc));
                }
                let mut d =
                    Diagnostic::warning(e.first.summary(e.count, e.names.len()), Some(e.loc));
                d.count = e.count;
                d
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(line: u32) -> Location {
        Location {
            file: "w.ray".into(),
            line,
            col: 1,
            len: 7,
            text: Some("surface s1 diffuse 1 0 0".into()),
        }
    }

    #[test]
    fn a_single_warning_keeps_its_caret_display() {
        let mut w = Warnings::default();
        w.add(Warning::SurfaceRedefined("s1".into()), || at(3));
        let d = w.finish();
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].count, 1);
        let s = d[0].to_string();
        assert!(
            s.starts_with("w.ray:3:1: warning: surface `s1` redefined"),
            "{s}"
        );
        assert!(s.ends_with("      | ^^^^^^^"), "{s}");
    }

    #[test]
    fn repeats_are_counted_with_the_first_place() {
        let mut w = Warnings::default();
        let mut asked = 0;
        for line in 1..=1500 {
            w.add(Warning::InconsistentNormals, || {
                asked += 1;
                at(line)
            });
        }
        assert_eq!(asked, 1, "the location is found once");
        let d = w.finish();
        assert_eq!(d.len(), 1);
        assert_eq!((d[0].count, d[0].loc.as_ref().unwrap().line), (1500, 1));
        assert_eq!(
            d[0].to_string(),
            "warning: 1500 triangles have inconsistent normals; first at w.ray:1:1"
        );
    }

    #[test]
    fn kinds_are_kept_apart_in_order_of_first_appearance() {
        let mut w = Warnings::default();
        w.add(Warning::Ignored("Degenerate triangle.".into()), || at(1));
        w.add(Warning::EmptyAggregate, || at(2));
        w.add(Warning::Ignored("Degenerate polygon.".into()), || at(3));
        w.add(Warning::Ignored("Degenerate triangle.".into()), || at(4));
        let d = w.finish();
        let m: Vec<&str> = d.iter().map(|d| d.message.as_str()).collect();
        assert_eq!(
            m,
            [
                "Degenerate triangle (2 objects ignored)",
                "null object defined (empty aggregate ignored)",
                "Degenerate polygon. (object ignored)",
            ]
        );
    }

    #[test]
    fn redefinitions_of_one_name_or_of_several() {
        let mut w = Warnings::default();
        for _ in 0..7282 {
            w.add(Warning::SurfaceRedefined("s1".into()), || at(40));
        }
        assert_eq!(
            w.finish()[0].to_string(),
            "warning: surface `s1` redefined 7282 times; first at w.ray:40:1"
        );
        let mut w = Warnings::default();
        for name in ["txt001", "txt002", "txt001", "txt003"] {
            w.add(Warning::SurfaceRedefined(name.into()), || at(9));
        }
        assert_eq!(
            w.finish()[0].message,
            "surfaces redefined 4 times (3 names: `txt001` and 2 others)"
        );
    }
}
