//! Lights and the atmosphere, their types and effects read as their
//! descriptions give them.

use super::{PResult, Parser, args, starts_expr};
use crate::lang::lexer::Tok;
use crate::light::syntax::Made;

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
        let mut args = self.read_args(syntax.params, syntax.keyword, kpos)?;
        let made = (syntax.build)(&mut args, color);
        match self
            .give_back(args, syntax.keyword, made)
            .map_err(|e| self.err_at(kpos, e.0))?
        {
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
        while let Tok::Kw(k) = self.peek()
            && let Some(syntax) = args::effect(*k)
        {
            let kpos = self.pos();
            self.bump();
            let mut args = self.read_args(syntax.params, syntax.keyword, kpos)?;
            let made = Ok::<_, std::convert::Infallible>((syntax.build)(&mut args));
            let Ok(effect) = self.give_back(args, syntax.keyword, made);
            effects.push(effect);
        }
        // Rayshade links each new effect in front of the others.
        effects.reverse();
        self.parts.atmosphere.effects = effects;
        Ok(())
    }
}
