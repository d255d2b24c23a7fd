//! Statements: the settings, camera and definitions of the top level, and
//! what may also stand inside an aggregate (objects, `surface`,
//! `applysurf`, `name`).

use std::sync::Arc;

use super::{PResult, Parser, starts_expr};
use crate::lang::keywords::Keyword as K;
use crate::lang::lexer::Tok;
use crate::lang::warnings::Warning;
use crate::model::expr::Func;
use crate::model::surface::Surface;
use crate::scene::FilterKind;

impl Parser<'_> {
    pub(super) fn items(&mut self) -> PResult<()> {
        loop {
            let pos = self.pos();
            let t = *self.peek();
            match t {
                Tok::Eof => return Ok(()),
                Tok::Kw(k) if self.starts_parallel_run(&self.world, k) => {
                    let mut world = std::mem::take(&mut self.world);
                    self.parallel_run(&mut world);
                    self.world = world;
                }
                Tok::Kw(k) => {
                    if !self.top_item(k)? && !self.agg_item(k, true)? {
                        return Err(self
                            .err_at(pos, format!("`{}` cannot start a statement here", k.text())));
                    }
                }
                _ => return Err(self.expected("a keyword (an object, a light, a setting...)", "")),
            }
        }
    }

    /// Items allowed at top level only. Returns false if `k` is not one.
    pub(super) fn top_item(&mut self, k: K) -> PResult<bool> {
        let ctx = k.text();
        match k {
            K::Eyep => {
                self.bump();
                self.parts.camera.eyep = self.vector(ctx)?;
                // Rayshade's grammar accepts transformations here and ignores them.
                let _ = self.transforms()?;
            }
            K::Lookp => {
                self.bump();
                self.parts.camera.lookp = self.vector(ctx)?;
            }
            K::Up => {
                self.bump();
                self.parts.camera.up = self.vector(ctx)?;
            }
            K::Fov => {
                self.bump();
                self.parts.camera.hfov = self.expr(ctx)?;
                self.parts.camera.vfov = if starts_expr(self.peek()) {
                    Some(self.expr(ctx)?)
                } else {
                    None
                };
            }
            K::Screen => {
                self.bump();
                let pos = self.pos();
                let x = self.iexpr(ctx)?;
                let y = self.iexpr(ctx)?;
                // Checked here too, so that the message names the line.
                crate::render::settings::check_resolution(x, y)
                    .map_err(|e| self.err_at(pos, e.to_string()))?;
                self.parts.settings.resolution = Some((x, y));
            }
            K::Window => {
                self.bump();
                let mut w = [0; 4];
                for v in &mut w {
                    *v = self.iexpr(ctx)?;
                }
                self.parts.settings.window = Some(w);
            }
            K::Crop => {
                self.bump();
                let mut c = [0.0; 4];
                for v in &mut c {
                    *v = self.expr(ctx)?;
                }
                self.parts.settings.crop = Some(c);
            }
            K::Report => {
                self.bump();
                if self.eat_kw(K::Verbose) {
                    self.parts.settings.report.verbose = true;
                }
                if self.eat_kw(K::Quiet) {
                    self.parts.settings.report.quiet = true;
                }
                if starts_expr(self.peek()) {
                    self.parts.settings.report.freq = Some(self.iexpr(ctx)?);
                }
                if matches!(self.peek(), Tok::Name(_) | Tok::FileName(_)) {
                    let f = self.filename(ctx)?;
                    self.parts.settings.report.file.get_or_insert(f);
                }
            }
            K::Aperture => {
                self.bump();
                self.parts.camera.aperture = self.expr(ctx)?;
            }
            K::Focaldist => {
                self.bump();
                self.parts.camera.focaldist = Some(self.expr(ctx)?);
            }
            K::Eyesep => {
                self.bump();
                self.parts.settings.eyesep = Some(self.expr(ctx)?);
            }
            K::Maxdepth => {
                self.bump();
                self.parts.settings.maxdepth = Some(self.iexpr(ctx)?);
            }
            K::Sample => {
                self.bump();
                let pos = self.pos();
                let n = self.iexpr(ctx)?;
                // Rayshade stops here too ("Sorry, 0 rays/pixel not supported").
                if n < 1 {
                    return Err(
                        self.err_at(pos, format!("{n} samples per pixel: at least 1 is needed"))
                    );
                }
                self.parts.settings.samples = Some(n);
                if self.eat_kw(K::Jitter) {
                    self.parts.settings.jitter = Some(true);
                } else if self.eat_kw(K::Nojitter) {
                    self.parts.settings.jitter = Some(false);
                }
            }
            K::Filter => {
                self.bump();
                let kind = if self.eat_kw(K::Box) {
                    FilterKind::Box
                } else if self.eat_kw(K::Gauss) {
                    FilterKind::Gauss
                } else {
                    return Err(self.expected("`box` or `gauss`", ctx));
                };
                let width = if starts_expr(self.peek()) {
                    Some(self.expr(ctx)?)
                } else {
                    None
                };
                self.parts.settings.filter = Some((kind, width));
            }
            K::Contrast => {
                self.bump();
                self.parts.settings.contrast = Some(self.color(ctx)?);
            }
            K::Cutoff => {
                self.bump();
                self.parts.settings.cutoff = Some(self.intensity(ctx)?);
            }
            K::Background => {
                self.bump();
                self.parts.background = self.color(ctx)?;
            }
            K::Shadowtransp => {
                self.bump();
                self.parts.settings.shadowtransp_toggles += 1;
            }
            K::Light => {
                self.bump();
                self.light()?;
            }
            K::Outfile => {
                self.bump();
                self.parts.settings.outfile = Some(self.filename(ctx)?);
            }
            K::Atmosphere => {
                self.bump();
                self.atmosphere_def()?;
            }
            K::Define => {
                self.bump();
                let npos = self.pos();
                let name = self.name(ctx)?;
                let e = self.anim_expr(ctx)?;
                if self.symbols.contains_key(&name) || Func::by_name(&name).is_some() {
                    return Err(self.err_at(npos, format!("symbol `{name}` redefined")));
                }
                self.symbols.insert(name, e);
            }
            K::Frames => {
                self.bump();
                self.parts.settings.frames = Some(self.iexpr(ctx)?);
            }
            K::Starttime => {
                self.bump();
                self.parts.settings.starttime = Some(self.expr(ctx)?);
            }
            K::Shutter => {
                self.bump();
                self.parts.settings.shutter = Some(self.expr(ctx)?);
            }
            K::Framelength => {
                self.bump();
                self.parts.settings.framelength = Some(self.expr(ctx)?);
            }
            K::Print => {
                self.bump();
                let v = self.expr(ctx)?;
                self.prints.push(v);
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// Items allowed both at top level and inside aggregates: objects,
    /// `surface`, `applysurf`, `name`. Returns false if `k` is not one.
    pub(super) fn agg_item(&mut self, k: K, top: bool) -> PResult<bool> {
        let ctx = k.text();
        match k {
            K::Surface => {
                let pos = self.bump().pos;
                let npos = self.pos();
                let name = self.name(ctx)?;
                let s = match self.opt_surface()? {
                    Some(s) => (*s).clone(),
                    None => Surface::default(),
                };
                if s.transp > crate::math::EPSILON && s.index <= 0.0 {
                    return Err(self.err_at(npos, "index of refraction must be positive"));
                }
                if self.surfaces.contains_key(&name) {
                    self.warn_at(pos, Warning::SurfaceRedefined(name.clone()));
                }
                self.surfaces.insert(name, Arc::new(s));
                self.last_surface = None;
            }
            K::Applysurf => self.applysurf()?,
            K::Name => {
                self.bump();
                let name = self.name(ctx)?;
                if let Some(mut obj) = self.trans_text_obj()? {
                    obj.name = Some(name.as_str().into());
                    self.objects.insert(name, Arc::new(obj));
                }
            }
            _ => {
                if !Self::starts_object(k) {
                    return Ok(false);
                }
                if let Some(obj) = self.trans_text_obj()? {
                    if top {
                        self.world.push(obj);
                    } else {
                        return Err(
                            self.err_at(self.pos(), "internal: object outside an aggregate")
                        );
                    }
                }
            }
        }
        Ok(true)
    }

    /// Whether `k` starts an object: a primitive, an aggregate, CSG or an
    /// instance.
    pub(super) fn starts_object(k: K) -> bool {
        matches!(
            k,
            K::List | K::Grid | K::Union | K::Intersect | K::Difference | K::Object
        ) || super::args::primitive(k).is_some()
    }
}
