//! Integer constant expressions of `#if` and `#elif`.
//!
//! Evaluated with C's rules for `intmax_t`/`uintmax_t` (64 bits here): a
//! value is unsigned when a `u` suffix or its size makes it so, and the
//! usual arithmetic conversions spread unsignedness through an operator.
//! Operands that are not evaluated (the right of a decided `&&`/`||`, the
//! unused arm of `?:`) may divide by zero, as in C.

use super::macros::{Problem, Tok};
use super::source::Kind;

/// Deepest nesting of parentheses and unary operators accepted.
const MAX_DEPTH: u32 = 200;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Value {
    pub v: u64,
    pub unsigned: bool,
}

impl Value {
    fn int(v: i64) -> Value {
        Value {
            v: v as u64,
            unsigned: false,
        }
    }
    fn truth(self) -> bool {
        self.v != 0
    }
}

struct Parser<'a> {
    toks: &'a [Tok],
    i: usize,
    depth: u32,
}

fn err<T>(msg: impl Into<String>, t: Option<&Tok>) -> Result<T, Problem> {
    Err(Problem {
        msg: msg.into(),
        pos: t.and_then(|t| t.pos),
    })
}

/// Evaluate a fully macro-expanded expression (`defined` already replaced).
pub(super) fn eval(toks: &[Tok]) -> Result<Value, Problem> {
    let mut p = Parser {
        toks,
        i: 0,
        depth: 0,
    };
    let v = p.comma(true)?;
    match p.peek() {
        None => Ok(v),
        Some(t) if t.is(")") => err("missing '(' in expression", Some(t)),
        Some(t) if t.is(":") => err("':' without preceding '?'", Some(t)),
        Some(t) if t.kind == Kind::Punct && !t.is("(") => err(
            format!(
                "token \"{}\" is not valid in preprocessor expressions",
                t.text
            ),
            Some(t),
        ),
        Some(t) => err(
            format!("missing binary operator before token \"{}\"", t.text),
            Some(t),
        ),
    }
}

/// Binding strength of a binary operator; higher binds tighter.
fn precedence(t: &Tok) -> Option<u8> {
    if t.kind != Kind::Punct {
        return None;
    }
    Some(match &*t.text {
        "||" => 1,
        "&&" => 2,
        "|" => 3,
        "^" => 4,
        "&" => 5,
        "==" | "!=" => 6,
        "<" | ">" | "<=" | ">=" => 7,
        "<<" | ">>" => 8,
        "+" | "-" => 9,
        "*" | "/" | "%" => 10,
        _ => return None,
    })
}

impl<'a> Parser<'a> {
    fn peek(&self) -> Option<&'a Tok> {
        self.toks.get(self.i)
    }

    fn comma(&mut self, live: bool) -> Result<Value, Problem> {
        let mut v = self.conditional(live)?;
        while self.peek().is_some_and(|t| t.is(",")) {
            self.i += 1;
            v = self.conditional(live)?;
        }
        Ok(v)
    }

    fn conditional(&mut self, live: bool) -> Result<Value, Problem> {
        let c = self.binary(1, live)?;
        let Some(q) = self.peek().filter(|t| t.is("?")) else {
            return Ok(c);
        };
        self.i += 1;
        self.enter(q)?;
        let yes = self.comma(live && c.truth())?;
        match self.peek() {
            Some(t) if t.is(":") => self.i += 1,
            t => return err("'?' without following ':'", t.or(Some(q))),
        }
        let no = self.conditional(live && !c.truth())?;
        self.depth -= 1;
        let unsigned = yes.unsigned || no.unsigned;
        let v = if c.truth() { yes.v } else { no.v };
        Ok(Value { v, unsigned })
    }

    fn binary(&mut self, min: u8, live: bool) -> Result<Value, Problem> {
        let mut lhs = self.unary(live)?;
        while let Some(op) = self.peek() {
            let Some(prec) = precedence(op).filter(|&p| p >= min) else {
                break;
            };
            self.i += 1;
            let rlive = match &*op.text {
                "&&" => live && lhs.truth(),
                "||" => live && !lhs.truth(),
                _ => live,
            };
            if self.peek().is_none() {
                return err(
                    format!("operator '{}' has no right operand", op.text),
                    Some(op),
                );
            }
            let rhs = self.binary(prec + 1, rlive)?;
            lhs = apply(op, lhs, rhs, live)?;
        }
        Ok(lhs)
    }

    fn enter(&mut self, t: &Tok) -> Result<(), Problem> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return err(
                format!("#if expression nested too deeply (limit {MAX_DEPTH})"),
                Some(t),
            );
        }
        Ok(())
    }

    fn unary(&mut self, live: bool) -> Result<Value, Problem> {
        let Some(t) = self.peek() else {
            let last = self.toks.last();
            return match last {
                Some(l) => err(
                    format!("operator '{}' has no right operand", l.text),
                    Some(l),
                ),
                None => err("#if with no expression", None),
            };
        };
        self.i += 1;
        match t.kind {
            Kind::Number => return number(t),
            Kind::Char => return character(t),
            // Identifiers left after expansion are not macros: they are 0.
            Kind::Ident => return Ok(Value::int(0)),
            Kind::Punct => {}
            _ => {
                return err(
                    format!(
                        "token \"{}\" is not valid in preprocessor expressions",
                        t.text
                    ),
                    Some(t),
                );
            }
        }
        self.enter(t)?;
        let v = match &*t.text {
            "(" => {
                let v = self.comma(live)?;
                match self.peek() {
                    Some(c) if c.is(")") => self.i += 1,
                    c => return err("missing ')' in expression", c.or(Some(t))),
                }
                v
            }
            "+" => self.unary(live)?,
            "-" => {
                let v = self.unary(live)?;
                Value {
                    v: v.v.wrapping_neg(),
                    ..v
                }
            }
            "~" => {
                let v = self.unary(live)?;
                Value { v: !v.v, ..v }
            }
            "!" => Value::int(!self.unary(live)?.truth() as i64),
            _ => {
                return if precedence(t).is_some() || t.is("?") || t.is(":") {
                    err(
                        format!("operator '{}' has no left operand", t.text),
                        Some(t),
                    )
                } else {
                    err(
                        format!(
                            "token \"{}\" is not valid in preprocessor expressions",
                            t.text
                        ),
                        Some(t),
                    )
                };
            }
        };
        self.depth -= 1;
        Ok(v)
    }
}

fn shift(v: Value, by: Value, left: bool) -> Value {
    // A negative count shifts the other way, as GCC does.
    let count = by.v as i64;
    let (left, n) = if !by.unsigned && count < 0 {
        (!left, count.unsigned_abs())
    } else {
        (left, by.v)
    };
    let r = if left {
        if n >= 64 { 0 } else { v.v << n }
    } else if v.unsigned {
        if n >= 64 { 0 } else { v.v >> n }
    } else {
        ((v.v as i64) >> n.min(63)) as u64
    };
    Value { v: r, ..v }
}

fn apply(op: &Tok, a: Value, b: Value, live: bool) -> Result<Value, Problem> {
    let unsigned = a.unsigned || b.unsigned;
    let (x, y) = (a.v, b.v);
    let (sx, sy) = (x as i64, y as i64);
    let cmp = |r: bool| Ok(Value::int(r as i64));
    let arith = |v: u64| Ok(Value { v, unsigned });
    match &*op.text {
        "||" => cmp(a.truth() || b.truth()),
        "&&" => cmp(a.truth() && b.truth()),
        "|" => arith(x | y),
        "^" => arith(x ^ y),
        "&" => arith(x & y),
        "==" => cmp(x == y),
        "!=" => cmp(x != y),
        "<" => cmp(if unsigned { x < y } else { sx < sy }),
        ">" => cmp(if unsigned { x > y } else { sx > sy }),
        "<=" => cmp(if unsigned { x <= y } else { sx <= sy }),
        ">=" => cmp(if unsigned { x >= y } else { sx >= sy }),
        "<<" => Ok(shift(a, b, true)),
        ">>" => Ok(shift(a, b, false)),
        "+" => arith(x.wrapping_add(y)),
        "-" => arith(x.wrapping_sub(y)),
        "*" => arith(x.wrapping_mul(y)),
        "/" | "%" => {
            if y == 0 {
                return if live {
                    err("division by zero in #if", Some(op))
                } else {
                    arith(0)
                };
            }
            let div = &*op.text == "/";
            arith(match (unsigned, div) {
                (true, true) => x / y,
                (true, false) => x % y,
                (false, true) => sx.wrapping_div(sy) as u64,
                (false, false) => sx.wrapping_rem(sy) as u64,
            })
        }
        _ => err(format!("unexpected operator '{}'", op.text), Some(op)),
    }
}

/// An integer literal: decimal, octal (leading 0), hex (0x), binary (0b),
/// with an optional u/l/ll suffix.
fn number(t: &Tok) -> Result<Value, Problem> {
    let s = t.text.to_ascii_lowercase();
    let (radix, digits_from) = if s.starts_with("0x") {
        (16, 2)
    } else if s.starts_with("0b") {
        (2, 2)
    } else if s.starts_with('0') {
        (8, 0)
    } else {
        (10, 0)
    };
    let body = &s[digits_from..];
    let len = body
        .bytes()
        .take_while(|b| {
            if radix == 16 {
                b.is_ascii_hexdigit()
            } else {
                b.is_ascii_digit()
            }
        })
        .count();
    let (digits, suffix) = body.split_at(len);
    let float = suffix.contains('.')
        || (radix != 16 && suffix.starts_with('e'))
        || (radix == 16 && suffix.contains('p'));
    if float {
        return err("floating constant in preprocessor expression", Some(t));
    }
    if !matches!(suffix, "" | "u" | "l" | "ul" | "lu" | "ll" | "ull" | "llu") {
        return err(
            format!(
                "invalid suffix \"{}\" on integer constant",
                &t.text[digits_from + len..]
            ),
            Some(t),
        );
    }
    if digits.is_empty() && radix != 8 {
        return err(format!("invalid integer constant \"{}\"", t.text), Some(t));
    }
    let mut v: u64 = 0;
    for d in digits.chars() {
        let d = d.to_digit(16).unwrap_or(0) as u64;
        if d >= radix {
            let kind = if radix == 8 { "octal" } else { "binary" };
            return err(format!("invalid digit \"{d}\" in {kind} constant"), Some(t));
        }
        v = match v.checked_mul(radix).and_then(|v| v.checked_add(d)) {
            Some(v) => v,
            None => return err("integer constant is too large for its type", Some(t)),
        };
    }
    Ok(Value {
        v,
        unsigned: suffix.contains('u') || v > i64::MAX as u64,
    })
}

/// A character constant. Plain ones are `char` (signed, as with GCC on the
/// usual hosts) and several characters combine base 256 into an `int`;
/// prefixed ones (L, u, U) take the code point of their last character.
fn character(t: &Tok) -> Result<Value, Problem> {
    let text = &*t.text;
    let quote = text.find('\'').unwrap_or(0);
    let wide = quote > 0;
    let inner = &text[quote + 1..];
    let Some(inner) = inner.strip_suffix('\'') else {
        return err("missing terminating ' character", Some(t));
    };
    let mut units: Vec<u32> = Vec::new();
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        if c != '\\' {
            if wide {
                units.push(c as u32);
            } else {
                let mut buf = [0u8; 4];
                units.extend(c.encode_utf8(&mut buf).bytes().map(u32::from));
            }
            continue;
        }
        let Some(e) = chars.next() else { break };
        let v = match e {
            'n' => 10,
            't' => 9,
            'r' => 13,
            'a' => 7,
            'b' => 8,
            'f' => 12,
            'v' => 11,
            'e' | 'E' => 27,
            '0'..='7' => {
                let mut v = e as u32 - '0' as u32;
                for _ in 0..2 {
                    match chars.peek() {
                        Some(&d @ '0'..='7') => {
                            v = v * 8 + (d as u32 - '0' as u32);
                            chars.next();
                        }
                        _ => break,
                    }
                }
                v
            }
            'x' => {
                let mut v: u32 = 0;
                while let Some(d) = chars.peek().and_then(|d| d.to_digit(16)) {
                    v = v.wrapping_mul(16).wrapping_add(d);
                    chars.next();
                }
                v
            }
            other => other as u32,
        };
        units.push(if wide { v } else { v & 0xff });
    }
    if units.is_empty() {
        return err("empty character constant", Some(t));
    }
    let v = if wide {
        units[units.len() - 1] as i64
    } else if units.len() == 1 {
        units[0] as u8 as i8 as i64
    } else {
        units.iter().fold(0u32, |acc, &u| (acc << 8) | u) as i32 as i64
    };
    Ok(Value::int(v))
}
