//! Surfaces: named, current (`cursurf`), or written out component by
//! component.

use std::sync::Arc;

use super::{PResult, Parser, is_surf_component};
use crate::lang::keywords::Keyword as K;
use crate::lang::lexer::{Pos, Tok};
use crate::model::surface::Surface;

impl<'a> Parser<'a> {
    pub(super) fn current_surf(&self) -> Option<Arc<Surface>> {
        self.cursurf.last().cloned().flatten()
    }

    pub(super) fn named_surface(&mut self, name: &'a str, pos: Pos) -> PResult<Arc<Surface>> {
        // Generated scenes name the same surface object after object.
        if let Some((last, s)) = &self.last_surface
            && *last == name
        {
            return Ok(s.clone());
        }
        let found = self.surfaces.get(name).cloned();
        if let Some(s) = &found {
            self.last_surface = Some((name, s.clone()));
        }
        found.ok_or_else(|| {
            let hint = if self.symbols.contains_key(name) {
                format!(" (`{name}` is a defined value: write `({name})` to use it as a number)")
            } else {
                String::new()
            };
            self.err_at(pos, format!("undefined surface `{name}`{hint}"))
        })
    }

    /// A `Surface` if one starts here (a name, `cursurf`, or components),
    /// else `None`.
    pub(super) fn opt_surface(&mut self) -> PResult<Option<Arc<Surface>>> {
        let pos = self.pos();
        let base = match *self.peek() {
            Tok::Name(n) => {
                self.bump();
                self.named_surface(n, pos)?
            }
            Tok::Kw(K::Cursurf) => {
                self.bump();
                self.current_surf()
                    .unwrap_or_else(|| Arc::new(Surface::fallback()))
            }
            t if is_surf_component(&t) => Arc::new(Surface::default()),
            _ => return Ok(None),
        };
        if !is_surf_component(self.peek()) {
            return Ok(Some(base));
        }
        let mut s = (*base).clone();
        while is_surf_component(self.peek()) {
            self.surf_component(&mut s)?;
        }
        Ok(Some(Arc::new(s)))
    }

    pub(super) fn surface(&mut self, ctx: &str) -> PResult<Arc<Surface>> {
        match self.opt_surface()? {
            Some(s) => Ok(s),
            None => Err(self.expected("a surface", ctx)),
        }
    }

    pub(super) fn surf_component(&mut self, s: &mut Surface) -> PResult<()> {
        let t = self.bump();
        let Tok::Kw(k) = t.tok else {
            unreachable!("checked by is_surf_component")
        };
        let ctx = k.text();
        match k {
            K::Ambient => s.amb = self.color(ctx)?,
            K::Diffuse => s.diff = self.color(ctx)?,
            K::Specular => s.spec = self.color(ctx)?,
            K::Body => s.body = self.color(ctx)?,
            K::Specpow => s.srexp = self.expr(ctx)?,
            K::Reflect => s.reflect = self.expr(ctx)?,
            K::Transp => s.transp = self.expr(ctx)?,
            K::Extinct => s.statten = self.expr(ctx)?,
            K::Index => s.index = self.expr(ctx)?,
            K::Translu => {
                s.translucency = self.expr(ctx)?;
                s.translu = self.color(ctx)?;
                s.stexp = self.expr(ctx)?;
            }
            K::Noshadow => s.noshadow = true,
            _ => unreachable!("checked by is_surf_component"),
        }
        Ok(())
    }
}
