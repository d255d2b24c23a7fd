//! Surfaces: named, current (`cursurf`), or written out component by
//! component.

use std::sync::Arc;

use super::{PResult, Parser, is_surf_component};
use crate::fasthash::FastMap;
use crate::lang::keywords::Keyword as K;
use crate::lang::lexer::{Pos, Tok};
use crate::model::surface::Surface;

/// Surfaces written out component by component, shared between identical
/// ones: a molecule from VMD writes the same few surfaces before each of
/// its hundreds of thousands of objects. Surfaces are compared bit for bit
/// (shading reads their values only, never their addresses, so sharing
/// changes no picture), and only so many are remembered, so that a scene
/// of all different surfaces does not fill a table.
#[derive(Default)]
pub(super) struct SharedSurfaces {
    known: FastMap<[u64; SURFACE_WORDS], Arc<Surface>>,
}

/// The words of `SharedSurfaces`' key: every field of a surface.
const SURFACE_WORDS: usize = 23;

/// The most distinct surfaces `SharedSurfaces` remembers.
const MAX_SHARED_SURFACES: usize = 4096;

impl SharedSurfaces {
    /// Whether no surface has been written yet.
    pub(super) fn is_empty(&self) -> bool {
        self.known.is_empty()
    }

    /// `s`, or a surface identical to it made before.
    pub(super) fn share(&mut self, s: Surface) -> Arc<Surface> {
        let key = Self::key(&s);
        if let Some(known) = self.known.get(&key) {
            return known.clone();
        }
        let s = Arc::new(s);
        if self.known.len() < MAX_SHARED_SURFACES {
            self.known.insert(key, s.clone());
        }
        s
    }

    /// Whether `s` is the surface kept for its values, which `share`
    /// gives for every surface identical to it.
    pub(super) fn is_kept(&self, s: &Arc<Surface>) -> bool {
        self.known
            .get(&Self::key(s))
            .is_some_and(|k| Arc::ptr_eq(k, s))
    }

    fn key(s: &Surface) -> [u64; SURFACE_WORDS] {
        // Destructured, so that a field added to `Surface` cannot be left
        // out of the comparison.
        let Surface {
            amb,
            diff,
            spec,
            translu,
            body,
            srexp,
            stexp,
            statten,
            index,
            reflect,
            transp,
            translucency,
            noshadow,
        } = s;
        let mut key = [0u64; SURFACE_WORDS];
        let values = [amb, diff, spec, translu, body]
            .into_iter()
            .flat_map(|c| [c.r, c.g, c.b])
            .chain([
                *srexp,
                *stexp,
                *statten,
                *index,
                *reflect,
                *transp,
                *translucency,
            ]);
        for (k, v) in key.iter_mut().zip(values) {
            *k = v.to_bits();
        }
        key[SURFACE_WORDS - 1] = u64::from(*noshadow);
        key
    }
}

/// The `applysurf` lines read so far that wrote a surface out on one
/// line, by the text of their components, with the surface each made: a
/// molecule from VMD writes one before each of its objects, mostly the
/// same few. The same text makes the same surface (its values are plain
/// numbers or constant expressions, and a symbol cannot be defined
/// again), so a line read before is not read again (`applied_again`).
#[derive(Default)]
pub(super) struct AppliedLines {
    known: FastMap<Box<[u8]>, Arc<Surface>>,
}

/// The most lines `AppliedLines` remembers.
const MAX_APPLIED_LINES: usize = 4096;

impl<'a> Parser<'a> {
    /// `applysurf SURFACE`, at its keyword.
    pub(super) fn applysurf(&mut self) -> PResult<()> {
        let s = match self.applied_again() {
            Some(s) => s,
            None => {
                let line = self.components_line();
                self.bump();
                let s = self.surface("applysurf")?;
                // Remembered when it ended with its line (the next token,
                // after blanks only, is on a line after it) and others
                // identical to it get it too. A comment could go on past
                // the line: such lines are read each time.
                let text = self.lexer.text().as_bytes();
                let next = self.lexer.second_last_start();
                if let Some(range) = line
                    && next >= range.end
                    && text[range.end..next].iter().all(u8::is_ascii_whitespace)
                    && !text[range.clone()].contains(&b'/')
                    && self.lex_error.is_none()
                    && !self.interrupted
                    && self.applied_lines.known.len() < MAX_APPLIED_LINES
                    && self.written_surfaces.is_kept(&s)
                {
                    self.applied_lines
                        .known
                        .insert(text[range].into(), s.clone());
                }
                s
            }
        };
        if let Some(top) = self.cursurf.last_mut() {
            *top = Some(s);
        }
        Ok(())
    }

    /// The text of the line after `applysurf` (the current token), from
    /// the next token to the line's end included, when that token is a
    /// surface's component.
    fn components_line(&self) -> Option<std::ops::Range<usize>> {
        if self.cur.tok != Tok::Kw(K::Applysurf)
            || !is_surf_component(&self.next.tok)
            || self.lex_error.is_some()
        {
            return None;
        }
        let start = self.lexer.last_start();
        let text = self.lexer.text().as_bytes();
        let end = start + memchr::memchr(b'\n', &text[start..])?;
        Some(start..end + 1)
    }

    /// The surface of the `applysurf` line at the current token when the
    /// same line was read before (`AppliedLines`), the parser then past
    /// it as if it had read it; `None` with nothing read otherwise, or
    /// when what follows the line goes on with the surface.
    fn applied_again(&mut self) -> Option<Arc<Surface>> {
        #[cfg(test)]
        if super::plain::GENERAL_ONLY.get() {
            return None;
        }
        if self.applied_lines.known.is_empty() || self.interrupted {
            return None;
        }
        let range = self.components_line()?;
        let text = &self.lexer.text().as_bytes()[range.clone()];
        let s = self.applied_lines.known.get(text)?.clone();
        let line = self.next.pos.line;
        let mark = self.mark();
        self.lexer.seek(range.end, line + 1);
        // As many values as a line holds, for the cancel flag's checks.
        self.numbers_read += 8;
        self.fill_lookahead();
        if is_surf_component(&self.cur.tok) || self.lex_error.is_some() || self.interrupted {
            self.rewind(mark);
            return None;
        }
        #[cfg(test)]
        super::plain::FAST_READS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Some(s)
    }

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
        Ok(Some(self.written_surfaces.share(s)))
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
