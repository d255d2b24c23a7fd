//! The converter's warnings, each kind reported once: as it is when it
//! happened once, else with its count and the first place (a mesh repeats
//! the same oddity over thousands of faces).

use std::collections::HashMap;

use crate::lang::diag::{Diagnostic, Location};

struct Pending {
    loc: Option<Location>,
    count: u64,
    /// The message for one occurrence, and for several (where `{n}`
    /// stands for the count).
    one: String,
    many: String,
}

/// How many kinds of unknown statement are reported one by one: binary
/// garbage read as a mesh has no end of them.
const UNKNOWN_KINDS_SHOWN: usize = 20;

#[derive(Default)]
pub struct Warnings {
    pending: Vec<Pending>,
    by_key: HashMap<String, usize>,
    unknown_kinds: usize,
}

impl Warnings {
    /// Counts one occurrence of the warning `key`; the first one makes its
    /// location and messages (`many` with `{n}` for the count).
    pub fn add(&mut self, key: &str, make: impl FnOnce() -> (Option<Location>, String, String)) {
        if let Some(&i) = self.by_key.get(key) {
            self.pending[i].count += 1;
            return;
        }
        let (loc, one, many) = make();
        self.by_key.insert(key.to_string(), self.pending.len());
        self.pending.push(Pending {
            loc,
            count: 1,
            one,
            many,
        });
    }

    /// An unknown statement `keyword` of a `format` ("OBJ", "MTL") file,
    /// ignored; `loc` is where it is.
    pub fn unknown_statement(
        &mut self,
        format: &str,
        keyword: &str,
        loc: impl FnOnce() -> Location,
    ) {
        let key = format!("unknown {format} `{keyword}`");
        if self.contains(&key) || self.unknown_kinds < UNKNOWN_KINDS_SHOWN {
            if !self.contains(&key) {
                self.unknown_kinds += 1;
            }
            self.add(&key, || {
                (
                    Some(loc()),
                    format!("unknown {format} statement `{keyword}` ignored"),
                    format!("{{n}} unknown {format} statements `{keyword}` ignored"),
                )
            });
        } else {
            self.add(&format!("unknown {format} more"), || {
                (
                    Some(loc()),
                    format!("an unknown {format} statement of yet another kind ignored"),
                    format!("{{n}} more unknown {format} statements of other kinds ignored"),
                )
            });
        }
    }

    /// Whether warning `key` was counted.
    pub fn contains(&self, key: &str) -> bool {
        self.by_key.contains_key(key)
    }

    /// The warnings in the order they first happened.
    pub fn finish(self) -> Vec<Diagnostic> {
        self.pending
            .into_iter()
            .map(|p| {
                let message = if p.count == 1 {
                    p.one
                } else {
                    p.many.replace("{n}", &p.count.to_string())
                };
                let mut d = Diagnostic::warning(message, p.loc);
                d.count = p.count;
                d
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeats_are_counted_with_the_first_place() {
        let mut w = Warnings::default();
        let at = |line| Location {
            file: "a.obj".into(),
            line,
            col: 1,
            len: 1,
            text: Some("s 1".into()),
        };
        for line in [3, 9, 12] {
            w.add("s", || {
                (
                    Some(at(line)),
                    "smoothing group ignored".into(),
                    "{n} smoothing groups ignored".into(),
                )
            });
        }
        w.add("l", || {
            (Some(at(20)), "line ignored".into(), "{n} lines".into())
        });
        assert!(w.contains("s") && !w.contains("p"));
        let d = w.finish();
        assert_eq!(d.len(), 2);
        assert_eq!(
            d[0].to_string(),
            "warning: 3 smoothing groups ignored; first at a.obj:3:1"
        );
        assert!(
            d[1].to_string()
                .starts_with("a.obj:20:1: warning: line ignored\n")
        );
    }

    #[test]
    fn unknown_statements_beyond_a_few_kinds_are_summed_up() {
        let mut w = Warnings::default();
        let at = || Location {
            file: "a.obj".into(),
            line: 1,
            col: 1,
            len: 1,
            text: None,
        };
        for i in 0..UNKNOWN_KINDS_SHOWN + 5 {
            w.unknown_statement("OBJ", &format!("k{i}"), at);
            w.unknown_statement("OBJ", "k0", at);
        }
        let d = w.finish();
        assert_eq!(d.len(), UNKNOWN_KINDS_SHOWN + 1);
        assert_eq!(
            d[0].to_string(),
            format!(
                "warning: {} unknown OBJ statements `k0` ignored; first at a.obj:1:1",
                UNKNOWN_KINDS_SHOWN + 6
            )
        );
        assert_eq!(
            d.last().unwrap().to_string(),
            "warning: 5 more unknown OBJ statements of other kinds ignored; first at a.obj:1:1"
        );
    }
}
