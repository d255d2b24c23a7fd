//! Numbers in the output: 3.0 literals as written where 4.0 reads them the
//! same way, computed values, and expressions over names the preprocessor
//! will replace.

use super::parser::Num;

/// A value to write: a known number or a 4.0 expression (a name, or a
/// parenthesized formula over names).
#[derive(Clone, Debug, PartialEq)]
pub enum Val {
    Lit(f64),
    Expr(String),
}

/// `v` as 4.0 reads it: the shortest decimal that reads back exactly, with
/// an exponent for very large or small magnitudes.
pub fn lit(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        // 3.0 read such a number as the largest double (strtod's HUGE_VAL).
        return if v > 0.0 { "1e308" } else { "-1e308" }.into();
    }
    let a = v.abs();
    if (1e-4..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` to twelve significant digits: what a sum or quotient of the file's
/// numbers has beyond them is rounding noise (`0.1 + 0.2`).
pub fn round12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// Whether 4.0 reads `text` as the same number: digits with at most one
/// point and no exponent, perhaps after a minus sign.
fn plain(text: &str) -> bool {
    let body = text.strip_prefix('-').unwrap_or(text);
    let (int, frac) = body.split_once('.').unwrap_or((body, ""));
    !body.is_empty()
        && body != "."
        && int.bytes().all(|c| c.is_ascii_digit())
        && frac.bytes().all(|c| c.is_ascii_digit())
}

impl Val {
    pub fn of(n: &Num) -> Val {
        match n.value {
            Some(v) => Val::Lit(v),
            None => Val::Expr(n.text.clone()),
        }
    }

    /// As an operand inside a formula.
    fn operand(&self) -> String {
        match self {
            Val::Lit(v) if *v < 0.0 => format!("({})", lit(*v)),
            Val::Lit(v) => lit(*v),
            Val::Expr(e) => e.clone(),
        }
    }

    fn binary(a: &Val, op: char, b: &Val, fold: fn(f64, f64) -> f64) -> Val {
        match (a, b) {
            (Val::Lit(x), Val::Lit(y)) => Val::Lit(round12(fold(*x, *y))),
            _ => Val::Expr(format!("({} {op} {})", a.operand(), b.operand())),
        }
    }

    pub fn add(&self, b: &Val) -> Val {
        Val::binary(self, '+', b, |x, y| x + y)
    }

    pub fn sub(&self, b: &Val) -> Val {
        Val::binary(self, '-', b, |x, y| x - y)
    }

    pub fn div(&self, b: &Val) -> Val {
        Val::binary(self, '/', b, |x, y| x / y)
    }

    pub fn neg(&self) -> Val {
        match self {
            Val::Lit(v) => Val::Lit(-v),
            Val::Expr(e) => Val::Expr(format!("(-{e})")),
        }
    }

    pub fn write(&self) -> String {
        match self {
            Val::Lit(v) => lit(*v),
            Val::Expr(e) => e.clone(),
        }
    }
}

/// A number of the 3.0 file, as the output writes it: its own spelling
/// when 4.0 reads that the same, else its value.
pub fn num(n: &Num) -> String {
    match n.value {
        Some(_) if plain(&n.text) => n.text.clone(),
        Some(_) if n.text.starts_with('+') && plain(&n.text[1..]) => n.text[1..].to_string(),
        Some(v) => lit(v),
        None => n.text.clone(),
    }
}

pub fn nums<'a>(ns: impl IntoIterator<Item = &'a Num>) -> String {
    ns.into_iter().map(num).collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convert::rs3::lexer::Pos;

    fn n(text: &str, value: Option<f64>) -> Num {
        Num {
            value,
            text: text.into(),
            pos: Pos::default(),
        }
    }

    #[test]
    fn literals_keep_their_spelling_when_4_0_reads_it_alike() {
        assert_eq!(num(&n("0.862745", Some(0.862745))), "0.862745");
        assert_eq!(num(&n("-.5", Some(-0.5))), "-.5");
        assert_eq!(num(&n("7.", Some(7.0))), "7.");
        assert_eq!(num(&n("+3", Some(3.0))), "3");
        assert_eq!(num(&n("1.e3", Some(1000.0))), "1000");
        assert_eq!(num(&n("2E-7", Some(2e-7))), "2e-7");
        assert_eq!(num(&n("RAD", None)), "RAD");
        assert_eq!(lit(1e300), "1e300");
        assert_eq!(lit(f64::INFINITY), "1e308");
        assert_eq!(lit(-2.5), "-2.5");
    }

    #[test]
    fn formulas_fold_literals_and_keep_names() {
        let r = Val::Expr("R".into());
        assert_eq!(Val::Lit(1.0).sub(&Val::Lit(3.0)), Val::Lit(-2.0));
        assert_eq!(Val::Lit(0.1).add(&Val::Lit(0.2)).write(), "0.3");
        assert_eq!(Val::Lit(0.7).div(&Val::Lit(0.6)).write(), "1.16666666667");
        assert_eq!(r.sub(&Val::Lit(-1.0)).write(), "(R - (-1))");
        assert_eq!(r.add(&r).neg().write(), "(-(R + R))");
        assert_eq!(Val::Lit(0.5).div(&r).write(), "(0.5 / R)");
    }
}
