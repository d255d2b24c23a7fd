//! Lights and the atmosphere.

use super::{PResult, Parser, args, starts_expr};
use crate::lang::keywords::Keyword as K;
use crate::lang::lexer::Tok;
use crate::light::syntax::Made;
use crate::model::syntax::{Args, check_octaves};
use crate::scene::atmosphere::Effect;

impl Parser<'_> {
    /// `light INTENSITY TYPE ...`, the type's arguments as its description
    /// (`light::syntax`) gives them.
    pub(super) fn light(&mut self) -> PResult<()> {
        let color = self.intensity("light")?;
        let kpos = self.pos();
        let syntax = match self.peek() {
            Tok::Kw(k) => args::light(*k),
            _ => None,
        };
        let Some(syntax) = syntax else {
            return Err(self.expected(
                "a light type (point, directional, spot, extended, area, ambient)",
                "light",
            ));
        };
        self.bump();
        let mut args = Args::reuse(std::mem::take(&mut self.args));
        self.read_params(syntax.params, syntax.keyword, kpos, &mut args)?;
        let made = (syntax.build)(&mut args, color);
        debug_assert!(args.all_taken(), "{} leaves values", syntax.keyword);
        self.args = args;
        match made.map_err(|e| self.err_at(kpos, e.0))? {
            Made::Ambient(c) => self.parts.ambient = c,
            Made::Lights(lights) => self.parts.lights.extend(lights),
        }
        Ok(())
    }

    pub(super) fn atmosphere_def(&mut self) -> PResult<()> {
        if starts_expr(self.peek()) {
            // Rayshade reads the index as a whole number (IExpr).
            let ipos = self.pos();
            let index = self.iexpr("atmosphere")?;
            if index <= 0 {
                return Err(self.err_at(ipos, "index of refraction must be positive"));
            }
            self.parts.atmosphere.index = index as f64;
        }
        let mut effects = Vec::new();
        while let Tok::Kw(k) = self.peek().clone() {
            let ctx = k.text();
            let e = match k {
                K::Fog => {
                    self.bump();
                    Effect::fog(self.color(ctx)?, self.color(ctx)?)
                }
                K::Mist => {
                    self.bump();
                    let c = self.color(ctx)?;
                    let t = self.color(ctx)?;
                    let zero = self.expr(ctx)?;
                    let scale = self.expr(ctx)?;
                    Effect::mist(c, t, zero, scale)
                }
                K::Fogdeck => {
                    self.bump();
                    let (alt, offset, scale, chaoscale) = (
                        self.expr(ctx)?,
                        self.expr(ctx)?,
                        self.vector(ctx)?,
                        self.expr(ctx)?,
                    );
                    let opos = self.pos();
                    let octaves = self.iexpr(ctx)?;
                    check_octaves(octaves).map_err(|m| self.err_at(opos, m.to_string()))?;
                    Effect::Fogdeck {
                        alt,
                        offset,
                        scale,
                        chaoscale,
                        octaves,
                        color: self.color(ctx)?,
                        trans: self.color(ctx)?,
                    }
                }
                _ => break,
            };
            effects.push(e);
        }
        // Rayshade links each new effect in front of the others.
        effects.reverse();
        self.parts.atmosphere.effects = effects;
        Ok(())
    }
}
