//! Lights and the atmosphere.

use super::{PResult, Parser, starts_expr};
use crate::lang::keywords::Keyword as K;
use crate::lang::lexer::Tok;
use crate::light::Light;
use crate::model::syntax::check_octaves;
use crate::scene::atmosphere::Effect;

impl Parser<'_> {
    pub(super) fn light(&mut self) -> PResult<()> {
        let color = self.intensity("light")?;
        let kpos = self.pos();
        const WHAT: &str = "a light type (point, directional, spot, extended, area, ambient)";
        let Tok::Kw(k @ (K::Ambient | K::Point | K::Directional | K::Extended | K::Spot | K::Area)) =
            self.peek().clone()
        else {
            return Err(self.expected(WHAT, "light"));
        };
        self.bump();
        let ctx = k.text();
        let bad = |p: &Self, e: crate::light::LightError| p.err_at(kpos, e.0);
        let light = match k {
            K::Ambient => {
                self.parts.ambient = color;
                return Ok(());
            }
            K::Point => Light::point(color, self.vector(ctx)?),
            K::Directional => {
                let d = self.vector(ctx)?;
                Light::directional(color, d).map_err(|e| bad(self, e))?
            }
            K::Extended => {
                let r = self.expr(ctx)?;
                Light::extended(color, r, self.vector(ctx)?)
            }
            K::Spot => {
                let from = self.vector(ctx)?;
                let to = self.vector(ctx)?;
                let coef = self.expr(ctx)?;
                let (inner, outer) = if starts_expr(self.peek()) {
                    (self.expr(ctx)?, self.expr(ctx)?)
                } else {
                    (0.0, 0.0)
                };
                Light::spot(color, from, to, coef, inner, outer).map_err(|e| bad(self, e))?
            }
            K::Area => {
                let corner = self.vector(ctx)?;
                let u = self.vector(ctx)?;
                let usamp = self.iexpr(ctx)?;
                let v = self.vector(ctx)?;
                let vsamp = self.iexpr(ctx)?;
                let shadow = !self.eat_kw(K::Noshadow);
                if (usamp as i64) * (vsamp as i64) > 1 << 20 {
                    return Err(self.err_at(
                        kpos,
                        format!("area light with {usamp} x {vsamp} samples is too many (at most 1048576 in all)"),
                    ));
                }
                let cells = Light::area(color, corner, u, usamp, v, vsamp, shadow)
                    .map_err(|e| bad(self, e))?;
                self.parts.lights.extend(cells);
                return Ok(());
            }
            _ => unreachable!("light types are checked above"),
        };
        let mut light = light;
        if self.eat_kw(K::Noshadow) {
            light.shadow = false;
        }
        self.parts.lights.push(light);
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
                    check_octaves(octaves).map_err(|m| self.err_at(opos, m))?;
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
