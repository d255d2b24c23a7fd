//! Numeric expressions of the scene language.
//!
//! Constant expressions are folded while parsing, as rayshade does; those
//! that depend on `time` or `frame` are kept as trees and evaluated for each
//! ray's time, which is what animates transforms.

/// What an animated expression is evaluated against.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Instant {
    pub time: f64,
    pub frame: f64,
}

impl Instant {
    /// The instant a ray samples.
    pub fn of(ray: &crate::math::Ray) -> Instant {
        Instant {
            time: ray.time,
            frame: ray.frame,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    /// Integer remainder of the truncated operands, as rayshade's `%`.
    Mod,
    Pow,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sqrt,
    Hypot,
    /// `linear(t0, v0, t1, v1)`: v0 before t0, v1 after t1, a ramp between.
    Linear,
}

impl Func {
    pub fn by_name(name: &str) -> Option<Func> {
        Some(match name {
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            "asin" => Func::Asin,
            "acos" => Func::Acos,
            "atan" => Func::Atan,
            "sqrt" => Func::Sqrt,
            "hypot" => Func::Hypot,
            "linear" => Func::Linear,
            _ => return None,
        })
    }
    pub fn arity(self) -> usize {
        match self {
            Func::Hypot => 2,
            Func::Linear => 4,
            _ => 1,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Asin => "asin",
            Func::Acos => "acos",
            Func::Atan => "atan",
            Func::Sqrt => "sqrt",
            Func::Hypot => "hypot",
            Func::Linear => "linear",
        }
    }
    fn apply(self, a: &[f64], now: Instant) -> f64 {
        match self {
            Func::Sin => a[0].sin(),
            Func::Cos => a[0].cos(),
            Func::Tan => a[0].tan(),
            Func::Asin => a[0].asin(),
            Func::Acos => a[0].acos(),
            Func::Atan => a[0].atan(),
            Func::Sqrt => a[0].sqrt(),
            Func::Hypot => a[0].hypot(a[1]),
            Func::Linear => {
                let (t0, v0, t1, v1) = (a[0], a[1], a[2], a[3]);
                let t = now.time;
                if t < t0 {
                    v0
                } else if t > t1 {
                    v1
                } else if (t1 - t0).abs() < crate::math::EPSILON {
                    v0
                } else {
                    v0 + (v1 - v0) * (t - t0) / (t1 - t0)
                }
            }
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Num(f64),
    Time,
    Frame,
    Neg(Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    Call(Func, Vec<Expr>),
}

pub fn binop(op: BinOp, a: f64, b: f64) -> f64 {
    match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
        BinOp::Mod => {
            let (ia, ib) = (a as i64, b as i64);
            if ib == 0 { f64::NAN } else { (ia % ib) as f64 }
        }
        BinOp::Pow => a.powf(b),
    }
}

impl Expr {
    pub fn is_animated(&self) -> bool {
        match self {
            Expr::Num(_) => false,
            Expr::Time | Expr::Frame => true,
            Expr::Neg(a) => a.is_animated(),
            Expr::Binary(_, a, b) => a.is_animated() || b.is_animated(),
            // `linear` reads the time even when its arguments are constant.
            Expr::Call(f, args) => *f == Func::Linear || args.iter().any(Expr::is_animated),
        }
    }

    pub fn eval(&self, now: Instant) -> f64 {
        match self {
            Expr::Num(v) => *v,
            Expr::Time => now.time,
            Expr::Frame => now.frame,
            Expr::Neg(a) => -a.eval(now),
            Expr::Binary(op, a, b) => binop(*op, a.eval(now), b.eval(now)),
            Expr::Call(f, args) => {
                let mut vals = [0.0; 4];
                for (slot, a) in vals.iter_mut().zip(args) {
                    *slot = a.eval(now);
                }
                f.apply(&vals[..args.len()], now)
            }
        }
    }

    /// Folds constant subtrees, so a non-animated expression becomes `Num`.
    pub fn folded(self) -> Expr {
        if self.is_animated() {
            return self;
        }
        Expr::Num(self.eval(Instant::default()))
    }

    /// The value if the expression is constant.
    pub fn constant(&self) -> Option<f64> {
        match self {
            Expr::Num(v) => Some(*v),
            e if !e.is_animated() => Some(e.eval(Instant::default())),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn num(v: f64) -> Box<Expr> {
        Box::new(Expr::Num(v))
    }

    #[test]
    fn modulo_truncates_like_rayshade() {
        assert_eq!(binop(BinOp::Mod, 7.9, 3.2), 1.0);
        assert_eq!(binop(BinOp::Mod, -7.0, 3.0), -1.0);
    }

    #[test]
    fn linear_ramps_between_times() {
        let e = Expr::Call(
            Func::Linear,
            vec![
                Expr::Num(0.0),
                Expr::Num(10.0),
                Expr::Num(1.0),
                Expr::Num(20.0),
            ],
        );
        assert!(e.is_animated());
        let at = |t| {
            e.eval(Instant {
                time: t,
                frame: 0.0,
            })
        };
        assert_eq!(at(-1.0), 10.0);
        assert_eq!(at(0.5), 15.0);
        assert_eq!(at(2.0), 20.0);
    }

    #[test]
    fn constants_fold() {
        let e = Expr::Binary(BinOp::Pow, num(2.0), num(10.0));
        assert_eq!(e.folded(), Expr::Num(1024.0));
        let t = Expr::Binary(BinOp::Mul, Box::new(Expr::Time), num(2.0));
        assert_eq!(
            t.eval(Instant {
                time: 3.0,
                frame: 0.0
            }),
            6.0
        );
    }
}
