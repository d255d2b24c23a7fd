//! Expressions: numbers, defined names, functions and arithmetic, constant
//! or depending on `time` and `frame`.

use super::{MAX_ANIMATED_OPS, PResult, Parser, starts_expr};
use crate::lang::lexer::Tok;
use crate::lang::warnings::Warning;
use crate::math::{Color, Vec2, Vec3, rgb, vec3};
use crate::model::expr::{BinOp, Expr, Func};

impl Parser<'_> {
    /// An `AnimExpr`: a number, or a parenthesized expression that may
    /// depend on time.
    pub(super) fn anim_expr(&mut self, ctx: &str) -> PResult<Expr> {
        self.anim_expr_of(None, ctx)
    }

    /// An `AnimExpr` for the value `name` (in messages: "expected a number
    /// (the radius) after `sphere`").
    pub(super) fn anim_expr_of(&mut self, name: Option<&str>, ctx: &str) -> PResult<Expr> {
        let pos = self.pos();
        let e = self.anim_expr_unchecked(name, ctx)?;
        match e.constant() {
            Some(v) if !v.is_finite() => {
                return Err(self.err_at(
                    pos,
                    format!("the expression's value is not a finite number ({v})"),
                ));
            }
            Some(_) => {}
            None => {
                let v = e.eval(crate::model::expr::Instant::default());
                if !v.is_finite() {
                    self.warn_at(pos, Warning::NotFinite(v));
                }
            }
        }
        Ok(e)
    }

    pub(super) fn anim_expr_unchecked(&mut self, name: Option<&str>, ctx: &str) -> PResult<Expr> {
        match *self.peek() {
            Tok::Num(v) => {
                self.bump();
                Ok(Expr::Num(v))
            }
            Tok::Punct(s @ ('-' | '+')) => {
                let pos = self.pos();
                self.bump();
                let e = match *self.peek() {
                    Tok::Num(v) => {
                        self.bump();
                        // A signed number, the common case, needs no tree.
                        return Ok(Expr::Num(if s == '-' { -v } else { v }));
                    }
                    Tok::Punct('(') => self.paren_expr()?,
                    _ => return Err(self.err_at(pos, format!("expected a number after `{s}`"))),
                };
                Ok(if s == '-' {
                    Expr::Neg(Box::new(e)).folded()
                } else {
                    e
                })
            }
            Tok::Punct('(') => self.paren_expr(),
            _ => Err(match name {
                Some(n) => self.expected(&format!("a number ({n})"), ctx),
                None => self.expected("a number", ctx),
            }),
        }
    }

    /// An `Expr`: like `anim_expr` but it must be constant.
    pub(super) fn expr(&mut self, ctx: &str) -> PResult<f64> {
        self.expr_of(None, ctx)
    }

    /// An `Expr` for the value `name`.
    pub(super) fn expr_of(&mut self, name: Option<&str>, ctx: &str) -> PResult<f64> {
        // A number, perhaps signed: most values of generated scenes. What
        // `anim_expr_of` would make of it, without a tree or its checks
        // (a number's value is finite unless it overflowed, which the
        // general path below reports).
        match (*self.peek(), *self.peek2()) {
            (Tok::Num(v), _) if v.is_finite() => {
                self.bump();
                return Ok(v);
            }
            (Tok::Punct(s @ ('-' | '+')), Tok::Num(v)) if v.is_finite() => {
                self.bump();
                self.bump();
                return Ok(if s == '-' { -v } else { v });
            }
            _ => {}
        }
        let pos = self.pos();
        let e = self.anim_expr_of(name, ctx)?;
        let v = e.constant().ok_or_else(|| {
            self.err_at(
                pos,
                "this value cannot depend on `time` or `frame` (only transformations can be animated)",
            )
        })?;
        if !v.is_finite() {
            return Err(self.err_at(
                pos,
                format!("the expression's value is not a finite number ({v})"),
            ));
        }
        Ok(v)
    }

    /// An `IExpr`: a constant truncated toward zero, as rayshade's `(int)`.
    pub(super) fn iexpr(&mut self, ctx: &str) -> PResult<i32> {
        self.iexpr_of(None, ctx)
    }

    pub(super) fn iexpr_of(&mut self, name: Option<&str>, ctx: &str) -> PResult<i32> {
        let pos = self.pos();
        let v = self.expr_of(name, ctx)?;
        if v.abs() > i32::MAX as f64 {
            return Err(self.err_at(pos, format!("{v} is too large for a whole number")));
        }
        Ok(v as i32)
    }

    pub(super) fn vector(&mut self, ctx: &str) -> PResult<Vec3> {
        self.vector_of(None, ctx)
    }
    pub(super) fn vector_of(&mut self, name: Option<&str>, ctx: &str) -> PResult<Vec3> {
        let [x, y, z] = self.numbers_of(name, ctx)?;
        Ok(vec3(x, y, z))
    }
    pub(super) fn color(&mut self, ctx: &str) -> PResult<Color> {
        self.color_of(None, ctx)
    }
    pub(super) fn color_of(&mut self, name: Option<&str>, ctx: &str) -> PResult<Color> {
        let [r, g, b] = self.numbers_of(name, ctx)?;
        Ok(rgb(r, g, b))
    }
    pub(super) fn vec2_of(&mut self, name: Option<&str>, ctx: &str) -> PResult<Vec2> {
        let [u, v] = self.numbers_of(name, ctx)?;
        Ok(Vec2 { u, v })
    }

    /// `N` values read by `expr_of` one after the other: those written
    /// plainly without tokens (`plain_numbers`), the rest by `expr_of`.
    fn numbers_of<const N: usize>(&mut self, name: Option<&str>, ctx: &str) -> PResult<[f64; N]> {
        let mut values = [0.0; N];
        let plain = self.plain_numbers(&mut values);
        for v in &mut values[plain..] {
            *v = self.expr_of(name, ctx)?;
        }
        Ok(values)
    }
    /// One value for all three channels, or three.
    pub(super) fn intensity(&mut self, ctx: &str) -> PResult<Color> {
        let r = self.expr(ctx)?;
        if starts_expr(self.peek()) {
            Ok(rgb(r, self.expr(ctx)?, self.expr(ctx)?))
        } else {
            Ok(Color::gray(r))
        }
    }

    pub(super) fn paren_expr(&mut self) -> PResult<Expr> {
        self.expect_punct('(', "")?;
        self.animated_ops = 0;
        let e = self.m_expr(0)?;
        self.expect_punct(')', "the expression")?;
        Ok(e.folded())
    }

    /// Expression inside parentheses, by precedence climbing:
    /// `+ -` < `* / %` < unary `- +` < `^` (right associative).
    pub(super) fn m_expr(&mut self, depth: usize) -> PResult<Expr> {
        if depth > 200 {
            return Err(self.err_at(self.pos(), "expression nested too deeply"));
        }
        let mut lhs = self.m_term(depth)?;
        loop {
            let op = match self.peek() {
                Tok::Punct('+') => BinOp::Add,
                Tok::Punct('-') => BinOp::Sub,
                _ => return Ok(lhs),
            };
            self.bump();
            let rhs = self.m_term(depth)?;
            lhs = self.combine(op, lhs, rhs)?;
        }
    }
    pub(super) fn m_term(&mut self, depth: usize) -> PResult<Expr> {
        let mut lhs = self.m_unary(depth)?;
        loop {
            let op = match self.peek() {
                Tok::Punct('*') => BinOp::Mul,
                Tok::Punct('/') => BinOp::Div,
                Tok::Punct('%') => BinOp::Mod,
                _ => return Ok(lhs),
            };
            self.bump();
            let rhs = self.m_unary(depth)?;
            lhs = self.combine(op, lhs, rhs)?;
        }
    }
    /// `lhs op rhs`, folded at once when both are numbers: a sum of a
    /// million terms is then a running total, not a tree a million deep
    /// (evaluated left to right either way, so the value is the same).
    /// The operations kept as a tree (they depend on `time` or `frame`)
    /// are counted over the whole expression, and bounded.
    pub(super) fn combine(&mut self, op: BinOp, lhs: Expr, rhs: Expr) -> PResult<Expr> {
        if let (Expr::Num(a), Expr::Num(b)) = (&lhs, &rhs) {
            return Ok(Expr::Num(crate::model::expr::binop(op, *a, *b)));
        }
        self.animated_ops += 1;
        if self.animated_ops > MAX_ANIMATED_OPS {
            return Err(self.err_at(
                self.pos(),
                format!(
                    "expression too long: more than {MAX_ANIMATED_OPS} operations on `time` or `frame`"
                ),
            ));
        }
        Ok(Expr::Binary(op, Box::new(lhs), Box::new(rhs)))
    }
    pub(super) fn m_unary(&mut self, depth: usize) -> PResult<Expr> {
        if depth > 200 {
            return Err(self.err_at(self.pos(), "expression nested too deeply"));
        }
        if self.eat_punct('-') {
            return Ok(Expr::Neg(Box::new(self.m_unary(depth + 1)?)));
        }
        if self.eat_punct('+') {
            return self.m_unary(depth + 1);
        }
        let base = self.m_primary(depth)?;
        if self.eat_punct('^') {
            let exp = self.m_unary(depth + 1)?;
            return Ok(Expr::Binary(BinOp::Pow, Box::new(base), Box::new(exp)));
        }
        Ok(base)
    }
    pub(super) fn m_primary(&mut self, depth: usize) -> PResult<Expr> {
        let pos = self.pos();
        match *self.peek() {
            Tok::Num(v) => {
                self.bump();
                Ok(Expr::Num(v))
            }
            Tok::Punct('(') => {
                self.bump();
                let e = self.m_expr(depth + 1)?;
                self.expect_punct(')', "the expression")?;
                Ok(e)
            }
            Tok::Name(name) => {
                self.bump();
                if *self.peek() == Tok::Punct('(') {
                    let f = Func::by_name(name).ok_or_else(|| {
                        self.err_at(pos, format!("`{name}` is not a built-in function"))
                    })?;
                    self.bump();
                    let mut args = vec![self.m_expr(depth + 1)?];
                    while self.eat_punct(',') {
                        args.push(self.m_expr(depth + 1)?);
                    }
                    self.expect_punct(')', "the function's arguments")?;
                    if args.len() != f.arity() {
                        return Err(self.err_at(
                            pos,
                            format!(
                                "`{name}` takes {} argument(s), {} given",
                                f.arity(),
                                args.len()
                            ),
                        ));
                    }
                    return Ok(Expr::Call(f, args));
                }
                if let Some(e) = self.symbols.get(name) {
                    return Ok(e.clone());
                }
                if Func::by_name(name).is_some() {
                    return Err(
                        self.err_at(pos, format!("`{name}` is a function: write `{name}(...)`"))
                    );
                }
                Err(self.err_at(pos, format!("symbol `{name}` is not defined")))
            }
            Tok::Kw(k) => {
                // Keywords are never symbols, but say so clearly.
                Err(self.err_at(pos, format!("`{}` is a keyword, not a value", k.text())))
            }
            _ => Err(self.expected("a number, a name or `(`", "")),
        }
    }
}
