//! `image`: an image file mapped onto the surface, modulating one surface
//! component or bumping the normal.

use std::path::Path;
use std::sync::Arc;

use super::{
    ShadePoint, Syntax, TextSpace, Texture, TextureError, make_bump,
    mapping::{Mapping, text_to_uv},
    surface_blend,
};
use crate::image::read::{Raster, read_raster};
use crate::math::Vec3;
use crate::model::surface::Surface;
use crate::model::syntax::Param;

/// The surface component an image texture modifies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Component {
    /// Ambient, diffuse and specular colours (the default).
    #[default]
    Color,
    Ambient,
    Diffuse,
    Specular,
    Body,
    Reflect,
    Transp,
    Specpow,
    Bump,
    Index,
}

impl Component {
    /// The `component` keyword's names.
    pub fn by_name(name: &str) -> Option<Component> {
        Some(match name {
            "ambient" => Component::Ambient,
            "diffuse" => Component::Diffuse,
            "specular" => Component::Specular,
            "body" => Component::Body,
            "reflect" => Component::Reflect,
            "transp" => Component::Transp,
            "specpow" => Component::Specpow,
            "bump" => Component::Bump,
            "index" => Component::Index,
            _ => return None,
        })
    }

    fn takes_color(self) -> bool {
        matches!(
            self,
            Component::Color
                | Component::Ambient
                | Component::Diffuse
                | Component::Specular
                | Component::Body
        )
    }
}

/// The keyword options of `texture image`, with rayshade's defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageOptions {
    /// `component NAME`; `None` when not given (colour, unchecked).
    pub component: Option<Component>,
    /// `tile U V`.
    pub tileu: f64,
    pub tilev: f64,
    /// `textsurf SURFACE`: base surface for the colour component.
    pub surf: Option<Surface>,
    /// `range HI LO`.
    pub hi: f64,
    pub lo: f64,
    /// `smooth`: bilinear interpolation (wrapping at the edges).
    pub smooth: bool,
    pub mapping: Mapping,
}

impl Default for ImageOptions {
    fn default() -> ImageOptions {
        ImageOptions {
            component: None,
            tileu: 0.0,
            tilev: 0.0,
            surf: None,
            hi: 1.0,
            lo: 0.0,
            smooth: false,
            mapping: Mapping::uv(),
        }
    }
}

#[derive(Clone)]
pub struct ImageTexture {
    name: String,
    image: Arc<Raster>,
    /// Colour channels (without alpha).
    chan: usize,
    has_alpha: bool,
    component: Component,
    opts: ImageOptions,
}

impl std::fmt::Debug for ImageTexture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ImageTexture")
            .field("name", &self.name)
            .field(
                "size",
                &(self.image.width, self.image.height, self.image.channels),
            )
            .field("component", &self.component)
            .field("opts", &self.opts)
            .finish()
    }
}

/// Whether a point lies outside the tiled area (the `tile` option):
/// 0 repeats forever along that axis, a positive count limits the repeats
/// to [0, n], a negative one repeats everywhere except there.
fn outside_tiles(tileu: f64, tilev: f64, u: f64, v: f64) -> bool {
    let zero = |t: f64| t < 0.001 && t > -0.001;
    if zero(tileu) && zero(tilev) {
        return false;
    }
    if tileu < -0.001 && tilev < -0.001 && (u > -tileu || u < 0.0 || v > -tilev || v < 0.0) {
        return false;
    }
    if tileu > 0.001 && (u > tileu || u < 0.0) {
        return true;
    }
    if tilev > 0.001 && (v > tilev || v < 0.0) {
        return true;
    }
    if tileu < -0.001 && u < -tileu && u > 0.0 {
        return true;
    }
    if tilev < -0.001 && v < -tilev && v > 0.0 {
        return true;
    }
    false
}

/// The double rayshade computes for a pixel (`byte / 255.0`). The raster
/// keeps single precision, so when a value is the rounded copy of a byte
/// fraction the exact double is recovered; other values are used as stored.
fn exact_value(v: f32) -> f64 {
    let byte = (v as f64 * 255.0).round();
    let exact = byte / 255.0;
    if exact as f32 == v { exact } else { v as f64 }
}

/// `image FILE [component NAME] [tile U V] [textsurf SURFACE] [range HI LO]
/// [smooth] [map ...]`, the options in any order; the last of a repeated
/// one counts.
pub const SYNTAX: Syntax = Syntax {
    keyword: "image",
    params: &[
        Param::File("the image file"),
        Param::Options(&[
            (
                "component",
                &[Param::Word(&[
                    "ambient", "diffuse", "body", "specular", "reflect", "transp", "specpow",
                    "bump", "index",
                ])],
            ),
            (
                "tile",
                &[Param::Number("the u tiling"), Param::Number("the v tiling")],
            ),
            ("textsurf", &[Param::Surface("the base surface")]),
            (
                "range",
                &[
                    Param::Number("the high value"),
                    Param::Number("the low value"),
                ],
            ),
            ("smooth", &[]),
            ("map", &[Param::Mapping]),
        ]),
    ],
    build: |a, images| {
        let file = a.file();
        let mut opts = ImageOptions::default();
        while let Some(option) = a.option() {
            match option {
                "component" => {
                    opts.component = Some(match a.word() {
                        "ambient" => Component::Ambient,
                        "diffuse" => Component::Diffuse,
                        "body" => Component::Body,
                        "specular" => Component::Specular,
                        "reflect" => Component::Reflect,
                        "transp" => Component::Transp,
                        "specpow" => Component::Specpow,
                        "bump" => Component::Bump,
                        _ => Component::Index,
                    })
                }
                "tile" => (opts.tileu, opts.tilev) = (a.number(), a.number()),
                "textsurf" => opts.surf = Some(a.surface()),
                "range" => (opts.hi, opts.lo) = (a.number(), a.number()),
                "smooth" => opts.smooth = true,
                _ => opts.mapping = Mapping::from_spec(a.mapping())?,
            }
        }
        let raster = images.get(&file)?;
        ImageTexture::from_raster(raster, file, opts).map(Texture::Image)
    },
};

impl ImageTexture {
    /// `texture image FILE options...`.
    pub fn new(path: &Path, opts: ImageOptions) -> Result<ImageTexture, TextureError> {
        let image = read_raster(path)?;
        ImageTexture::from_raster(Arc::new(image), path.display().to_string(), opts)
    }

    /// An image texture on an already-read image (so several textures can
    /// share one), checking that the component suits its channel count.
    pub fn from_raster(
        image: Arc<Raster>,
        name: String,
        opts: ImageOptions,
    ) -> Result<ImageTexture, TextureError> {
        // Alpha, when present, is the last channel of the raster.
        let (chan, has_alpha) = match image.channels {
            1 => (1, false),
            2 => (1, true),
            3 => (3, false),
            4 => (3, true),
            channels => return Err(TextureError::ImageChannels { name, channels }),
        };
        if image.width == 0 || image.height == 0 {
            return Err(TextureError::EmptyImage { name });
        }
        // Rayshade checks the channels only when a component is named.
        if let Some(c) = opts.component {
            if c.takes_color() && chan != 1 && chan != 3 {
                let needs = "1 or 3 channels";
                return Err(TextureError::ComponentChannels { name, needs });
            }
            if !c.takes_color() && chan != 1 {
                let needs = "1 channel";
                return Err(TextureError::ComponentChannels { name, needs });
            }
        }
        Ok(ImageTexture {
            name,
            component: opts.component.unwrap_or_default(),
            image,
            chan,
            has_alpha,
            opts,
        })
    }

    /// Samples every channel at pixel (ix, iy), colour channels first and
    /// alpha last; `smooth` blends with the next pixels, wrapping around.
    fn sample(&self, ix: usize, iy: usize, fx: f64, fy: f64, out: &mut [f64; 4]) {
        let img = &*self.image;
        let px = |x: usize, y: usize, c: usize| exact_value(img.get(x, y, c));
        for (c, o) in out.iter_mut().enumerate().take(img.channels) {
            *o = if self.opts.smooth {
                let x1 = if ix == img.width - 1 { 0 } else { ix + 1 };
                let y1 = if iy == img.height - 1 { 0 } else { iy + 1 };
                px(ix, iy, c) * (1.0 - fx) * (1.0 - fy)
                    + px(x1, iy, c) * fx * (1.0 - fy)
                    + px(ix, y1, c) * (1.0 - fx) * fy
                    + px(x1, y1, c) * fx * fy
            } else {
                px(ix, iy, c)
            };
        }
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3, space: &TextSpace) {
        let want_derivs = self.component == Component::Bump;
        let (uv, (dpdu, dpdv)) = text_to_uv(
            &self.opts.mapping,
            pt.prim,
            pos,
            pt.gnorm,
            space,
            want_derivs,
        );
        if outside_tiles(self.opts.tileu, self.opts.tilev, uv.u, uv.v) {
            return;
        }
        let (w, h) = (self.image.width, self.image.height);
        let fx = (uv.u - uv.u.floor()) * w as f64;
        let fy = (uv.v - uv.v.floor()) * h as f64;
        // The wrapped coordinate can round up to exactly 1; rayshade then
        // reads past the row, here the last pixel is used.
        let ix = (fx as usize).min(w - 1);
        let iy = (fy as usize).min(h - 1);
        let fx = fx - (fx as usize) as f64;
        let fy = fy - (fy as usize) as f64;

        let r = 0;
        let (g, b) = if self.chan == 1 { (0, 0) } else { (1, 2) };
        let alpha_chan = self.chan;

        let mut val = [0.0; 4];
        self.sample(ix, iy, fx, fy, &mut val);
        let alpha = if self.has_alpha { val[alpha_chan] } else { 1.0 };
        if self.has_alpha && alpha < 0.001 {
            return;
        }

        let (lo, hi) = (self.opts.lo, self.opts.hi);
        let interp = |v: f64| lo + v * (hi - lo);
        let mut tmp = match (&self.opts.surf, self.component) {
            (Some(s), Component::Color) => s.clone(),
            _ => pt.surf.clone(),
        };
        let scale = |c: &mut crate::math::Color, f: &dyn Fn(f64) -> f64| {
            c.r *= f(val[r]);
            c.g *= f(val[g]);
            c.b *= f(val[b]);
        };
        match self.component {
            Component::Color => {
                let raw = |v: f64| v;
                scale(&mut tmp.spec, &raw);
                scale(&mut tmp.diff, &raw);
                scale(&mut tmp.amb, &raw);
            }
            Component::Ambient => scale(&mut tmp.amb, &interp),
            Component::Diffuse => scale(&mut tmp.diff, &interp),
            Component::Specular => scale(&mut tmp.spec, &interp),
            Component::Body => scale(&mut tmp.body, &interp),
            Component::Reflect => tmp.reflect *= interp(val[r]),
            Component::Transp => tmp.transp *= interp(val[r]),
            Component::Specpow => tmp.srexp *= interp(val[r]),
            Component::Index => tmp.index *= interp(val[r]),
            Component::Bump => {
                let mut vu = [0.0; 4];
                let mut vv = [0.0; 4];
                let xn = if ix == w - 1 { 0 } else { ix + 1 };
                let yn = if iy == h - 1 { 0 } else { iy + 1 };
                self.sample(xn, iy, fx, fy, &mut vu);
                self.sample(ix, yn, fx, fy, &mut vv);
                let fu = interp(vu[r] - val[r]);
                let fv = interp(vv[r] - val[r]);
                make_bump(&mut pt.norm, dpdu, dpdv, fu, fv);
                return;
            }
        }
        if self.has_alpha && alpha < 0.999 {
            // Partial coverage blends the modified surface in.
            surface_blend(&mut pt.surf, &tmp, 1.0 - alpha, alpha);
        } else {
            pt.surf = tmp;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Sphere;
    use crate::image::ImageError;
    use crate::math::{Color, Ray, Transform, rgb, vec3};
    use crate::model::expr::Instant;
    use crate::random::Drand48;
    use crate::texture::{Texture, TextureInstance, apply};

    /// A raster from rows listed bottom (y = 0) first, channels interleaved.
    fn raster(width: usize, height: usize, channels: usize, data: &[f32]) -> Arc<Raster> {
        assert_eq!(data.len(), width * height * channels);
        Arc::new(Raster {
            width,
            height,
            channels,
            data: data.to_vec(),
        })
    }

    fn planar(opts: ImageOptions) -> ImageOptions {
        ImageOptions {
            mapping: Mapping::planar(None, None).unwrap(),
            ..opts
        }
    }

    /// Shades model point (x, y, 0) with normal +z on a white surface.
    fn shade(tex: ImageTexture, x: f64, y: f64) -> (Surface, Vec3) {
        let prim = crate::geom::Prim::Sphere(Sphere::new(1.0, Vec3::ZERO).unwrap());
        let mut rng = Drand48::new(1);
        let mut pt = ShadePoint {
            prim: &prim,
            ray: Ray::new(vec3(0.0, 0.0, 5.0), vec3(0.0, 0.0, -1.0), 0.0),
            pos: vec3(x, y, 0.0),
            norm: vec3(0.0, 0.0, 1.0),
            gnorm: vec3(0.0, 0.0, 1.0),
            surf: Surface {
                amb: Color::WHITE,
                diff: Color::WHITE,
                spec: Color::WHITE,
                ..Surface::default()
            },
            prim2model: Transform::IDENTITY,
            world2model: Transform::IDENTITY,
            now: Instant::default(),
            rng: &mut rng,
        };
        let list = vec![TextureInstance {
            texture: Texture::Image(tex),
            xform: None,
        }];
        apply(&list, &mut pt);
        (pt.surf, pt.norm)
    }

    /// 2x2 RGB: bottom row red, green; top row blue, white.
    fn rgb_2x2() -> Arc<Raster> {
        raster(
            2,
            2,
            3,
            &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0],
        )
    }

    #[test]
    fn color_component_picks_the_pixel() {
        let tex = ImageTexture::from_raster(rgb_2x2(), "t".into(), planar(ImageOptions::default()))
            .unwrap();
        // u = .25 -> ix 0, v = .75 -> iy 1: blue. Whole units wrap.
        let (s, _) = shade(tex.clone(), 0.25, 0.75);
        assert_eq!(
            (s.diff, s.amb, s.spec),
            (rgb(0.0, 0.0, 1.0), rgb(0.0, 0.0, 1.0), rgb(0.0, 0.0, 1.0))
        );
        let (s, _) = shade(tex, 3.75, -1.75);
        assert_eq!(s.diff, rgb(0.0, 1.0, 0.0));
    }

    #[test]
    fn smooth_blends_four_pixels() {
        let opts = planar(ImageOptions {
            smooth: true,
            ..ImageOptions::default()
        });
        let tex = ImageTexture::from_raster(rgb_2x2(), "t".into(), opts).unwrap();
        // u = v = .25: ix = iy = 0, fx = fy = .5: the mean of all four.
        let (s, _) = shade(tex.clone(), 0.25, 0.25);
        assert_eq!(s.diff, rgb(0.5, 0.5, 0.5));
        // u = .75: ix = 1 wraps to column 0 for its neighbour.
        let (s, _) = shade(tex, 0.875, 0.0);
        // fx = .75: green * .25 + red * .75 (row 0 only, fy = 0).
        assert_eq!(s.diff, rgb(0.75, 0.25, 0.0));
    }

    #[test]
    fn tiling_leaves_points_outside_alone() {
        let opts = planar(ImageOptions {
            tileu: 1.0,
            tilev: 1.0,
            ..ImageOptions::default()
        });
        let tex = ImageTexture::from_raster(rgb_2x2(), "t".into(), opts).unwrap();
        assert_eq!(shade(tex.clone(), 1.5, 0.25).0.diff, Color::WHITE);
        assert_eq!(shade(tex, 0.25, 0.25).0.diff, rgb(1.0, 0.0, 0.0));
    }

    #[test]
    fn range_and_textsurf() {
        // Grey image; diffuse scaled by lo + v (hi - lo) with hi 2, lo 1.
        let grey = raster(1, 1, 1, &[0.4]);
        let opts = planar(ImageOptions {
            component: Some(Component::Diffuse),
            hi: 2.0,
            lo: 1.0,
            ..ImageOptions::default()
        });
        let tex = ImageTexture::from_raster(grey.clone(), "g".into(), opts).unwrap();
        let (s, _) = shade(tex, 0.5, 0.5);
        assert_eq!(s.diff, Color::gray(1.0 + 0.4 * (2.0 - 1.0)));
        assert_eq!(s.amb, Color::WHITE);
        // textsurf replaces the base surface for the colour component.
        let base = Surface {
            diff: rgb(0.5, 0.5, 0.5),
            ..Surface::default()
        };
        let opts = planar(ImageOptions {
            surf: Some(base),
            ..ImageOptions::default()
        });
        let tex = ImageTexture::from_raster(grey, "g".into(), opts).unwrap();
        let (s, _) = shade(tex, 0.5, 0.5);
        assert_eq!(s.diff, Color::gray(0.5 * 0.4));
        assert_eq!(s.amb, Color::BLACK);
    }

    #[test]
    fn alpha_blends_partial_coverage() {
        // RGBA red at half coverage over white: white * .5 + red * .5.
        let img = raster(1, 1, 4, &[1.0, 0.0, 0.0, 0.5]);
        let tex =
            ImageTexture::from_raster(img, "a".into(), planar(ImageOptions::default())).unwrap();
        let (s, _) = shade(tex, 0.5, 0.5);
        assert_eq!(s.diff, rgb(1.0, 0.5, 0.5));
        // Zero alpha: nothing changes.
        let img = raster(1, 1, 4, &[1.0, 0.0, 0.0, 0.0]);
        let tex =
            ImageTexture::from_raster(img, "a".into(), planar(ImageOptions::default())).unwrap();
        assert_eq!(shade(tex, 0.5, 0.5).0.diff, Color::WHITE);
    }

    #[test]
    fn bump_component_tilts_the_normal() {
        // Grey 2x2: (0,0) = 0, (1,0) = .4, (0,1) = .2, (1,1) = 0. At u = v =
        // .25: fu = .4 - 0, fv = .2 - 0; with dpdu = x, dpdv = y, normal z:
        // z + .4 (z cross y) - .2 (z cross x) = (-.4, -.2, 1), normalized.
        let img = raster(2, 2, 1, &[0.0, 0.4, 0.2, 0.0]);
        let opts = planar(ImageOptions {
            component: Some(Component::Bump),
            ..ImageOptions::default()
        });
        let tex = ImageTexture::from_raster(img, "b".into(), opts).unwrap();
        let (s, n) = shade(tex, 0.25, 0.25);
        assert!(
            (n - vec3(-0.4, -0.2, 1.0).normalized()).length() < 1e-12,
            "{n:?}"
        );
        assert_eq!(s.diff, Color::WHITE);
    }

    #[test]
    fn components_check_channels() {
        let e = ImageTexture::from_raster(
            rgb_2x2(),
            "pic.mtv".into(),
            ImageOptions {
                component: Some(Component::Reflect),
                ..ImageOptions::default()
            },
        )
        .unwrap_err();
        assert!(
            matches!(&e, TextureError::ComponentChannels { name, .. } if name == "pic.mtv"),
            "{e:?}"
        );
        assert_eq!(e.to_string(), "Image pic.mtv must have 1 channel");
        assert!(
            ImageTexture::from_raster(
                rgb_2x2(),
                "pic".into(),
                ImageOptions {
                    component: Some(Component::Specular),
                    ..ImageOptions::default()
                },
            )
            .is_ok()
        );
        let missing = ImageTexture::new(Path::new("/nonexistent/pic.mtv"), ImageOptions::default());
        // The image layer's error comes through, still an I/O error.
        let e = missing.unwrap_err();
        assert!(
            matches!(&e, TextureError::Image(i) if matches!(i, ImageError::Read { .. })),
            "{e:?}"
        );
        assert!(e.is_io());
        assert!(
            e.to_string()
                .starts_with("cannot read image /nonexistent/pic.mtv: "),
            "{e}"
        );
    }

    #[test]
    fn tiling_follows_rayshades_table() {
        // Zero/zero repeats everywhere.
        assert!(!outside_tiles(0.0, 0.0, -5.0, 9.0));
        // Positive u count: only 0 <= u <= n.
        assert!(!outside_tiles(2.0, 0.0, 1.5, 40.0));
        assert!(outside_tiles(2.0, 0.0, 2.5, 0.5));
        assert!(outside_tiles(2.0, 0.0, -0.1, 0.5));
        // Negative u count: a band with a hole in 0 < u < n.
        assert!(outside_tiles(-2.0, 0.0, 1.0, 0.5));
        assert!(!outside_tiles(-2.0, 0.0, 3.0, 0.5));
        // Both negative: a rectangular hole.
        assert!(outside_tiles(-2.0, -1.0, 1.0, 0.5));
        assert!(!outside_tiles(-2.0, -1.0, 3.0, 0.5));
    }
}
