//! Turns what the parser read (`spec`) into geometry and textures.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use super::spec::{ImageTextureSpec, MappingSpec, PrimSpec, TextureSpec};
use super::warnings::Warning;
use crate::geom::{BuildError, MetaBall, Prim};
use crate::image::{Raster, read_raster};
use crate::texture::{
    Blotch, Bump, Checker, Cloud, Fbm, FbmBump, Gloss, ImageOptions, ImageTexture, Mapping, Marble,
    Mount, Sky, Stripe, Texture, Windy, Wood,
};

/// Builds a primitive, with the warning rayshade gives about one it builds
/// but changes.
pub fn prim(spec: PrimSpec, flip: bool) -> Result<(Prim, Option<Warning>), BuildError> {
    // Under -f rayshade reverses the vertex normals and never compares them
    // with the vertex order.
    let smooth = matches!(
        spec,
        PrimSpec::PhongTriangle { .. } | PrimSpec::TriangleUv { .. }
    ) && !flip;
    let prim = match spec {
        PrimSpec::Sphere { radius, center } => Prim::sphere(radius, center)?,
        PrimSpec::Box { a, b } => Prim::aabox(a, b)?,
        PrimSpec::Plane { point, normal } => Prim::plane(point, normal)?,
        PrimSpec::Disc {
            radius,
            center,
            normal,
        } => Prim::disc(radius, center, normal)?,
        PrimSpec::Cylinder { radius, base, apex } => Prim::cylinder(radius, base, apex)?,
        PrimSpec::Cone {
            base_radius,
            base,
            apex_radius,
            apex,
        } => Prim::cone(base_radius, base, apex_radius, apex)?,
        PrimSpec::Torus {
            major,
            minor,
            center,
            normal,
        } => Prim::torus(major, minor, center, normal)?,
        PrimSpec::Blob { threshold, balls } => {
            let balls: Vec<MetaBall> = balls
                .into_iter()
                .map(|(strength, radius, center)| MetaBall {
                    strength,
                    radius,
                    center,
                })
                .collect();
            Prim::blob(threshold, &balls)?
        }
        PrimSpec::Triangle { p } => Prim::triangle(p, flip)?,
        PrimSpec::PhongTriangle { p, n } => Prim::phong_triangle(p, n, flip)?,
        PrimSpec::TriangleUv { p, n, uv } => Prim::triangle_uv(p, n, uv, flip)?,
        PrimSpec::Polygon { points } => Prim::polygon(&points, flip)?,
        PrimSpec::HeightField { file } => Prim::height_field(Path::new(&file))?,
    };
    let turned = smooth && matches!(&prim, Prim::Triangle(t) if t.against_winding());
    Ok((prim, turned.then_some(Warning::InconsistentNormals)))
}

/// Images read so far, by file name: rayshade reads each image once even
/// when several textures use it.
#[derive(Default)]
pub struct ImageCache {
    images: HashMap<String, Arc<Raster>>,
    /// Memory the decoded images take, in bytes.
    bytes: u64,
}

/// Most memory all of a scene's image textures may take once decoded (four
/// bytes a sample: an 8192 x 8192 RGB image is 805 MB). A small file can
/// decode to a huge picture, so the bound is on what it decodes to.
pub const MAX_TEXTURE_BYTES: u64 = 2 << 30;

fn mapping(m: MappingSpec) -> Result<Mapping, crate::texture::TextureError> {
    match m {
        MappingSpec::Uv => Ok(Mapping::uv()),
        MappingSpec::Spherical(a) => Mapping::spherical(a.map(|t| t.0), a.map(|t| (t.1, t.2))),
        MappingSpec::Cylindrical(a) => Mapping::cylindrical(a.map(|t| t.0), a.map(|t| (t.1, t.2))),
        MappingSpec::Planar(a) => Mapping::planar(a.map(|t| t.0), a.map(|t| (t.1, t.2))),
    }
}

fn image_texture(spec: ImageTextureSpec, cache: &mut ImageCache) -> Result<ImageTexture, String> {
    let raster = match cache.images.get(&spec.file) {
        Some(r) => r.clone(),
        None => {
            let r = Arc::new(read_raster(Path::new(&spec.file))?);
            let bytes = (r.data.len() * std::mem::size_of::<f32>()) as u64;
            if cache.bytes + bytes > MAX_TEXTURE_BYTES {
                return Err(format!(
                    "image {} ({}x{}) would bring the scene's image textures to {} MB; \
                     at most {} MB are allowed",
                    spec.file,
                    r.width,
                    r.height,
                    (cache.bytes + bytes) >> 20,
                    MAX_TEXTURE_BYTES >> 20
                ));
            }
            cache.bytes += bytes;
            cache.images.insert(spec.file.clone(), r.clone());
            r
        }
    };
    let mut opts = ImageOptions {
        // Rayshade keeps the last `component` given.
        component: spec.components.last().copied(),
        ..Default::default()
    };
    if let Some((u, v)) = spec.tile {
        opts.tileu = u;
        opts.tilev = v;
    }
    opts.surf = spec.textsurf;
    if let Some((hi, lo)) = spec.range {
        opts.hi = hi;
        opts.lo = lo;
    }
    opts.smooth = spec.smooth;
    if let Some(m) = spec.mapping {
        opts.mapping = mapping(m)?;
    }
    Ok(ImageTexture::from_raster(raster, spec.file, opts)?)
}

/// Octaves of noise beyond this add nothing visible (each halves the
/// detail again) and would only make the render crawl.
const MAX_OCTAVES: i32 = 100;

pub(super) fn check_octaves(octaves: i32) -> Result<(), String> {
    if octaves > MAX_OCTAVES {
        return Err(format!(
            "{octaves} octaves of noise are too many (at most {MAX_OCTAVES})"
        ));
    }
    Ok(())
}

pub fn texture(spec: TextureSpec, cache: &mut ImageCache) -> Result<Texture, String> {
    if let TextureSpec::Fbm { octaves, .. }
    | TextureSpec::FbmBump { octaves, .. }
    | TextureSpec::Cloud { octaves, .. }
    | TextureSpec::Sky { octaves, .. }
    | TextureSpec::Windy { octaves, .. } = &spec
    {
        check_octaves(*octaves)?;
    }
    let file = |f: &Option<String>| f.as_ref().map(|s| Path::new(s.as_str()).to_path_buf());
    Ok(match spec {
        TextureSpec::Checker(s) => Texture::Checker(Checker::new(s)),
        TextureSpec::Blotch { mix, surf } => Texture::Blotch(Blotch::new(mix, surf)),
        TextureSpec::Bump { scale } => Texture::Bump(Bump::new(scale)),
        TextureSpec::Marble { colormap } => {
            Texture::Marble(Marble::from_file(file(&colormap).as_deref())?)
        }
        TextureSpec::Fbm {
            offset,
            scale,
            h,
            lambda,
            octaves,
            thresh,
            colormap,
        } => Texture::Fbm(Fbm::from_file(
            offset,
            scale,
            h,
            lambda,
            octaves,
            thresh,
            file(&colormap).as_deref(),
        )?),
        TextureSpec::FbmBump {
            offset,
            scale,
            h,
            lambda,
            octaves,
        } => Texture::FbmBump(FbmBump::new(offset, scale, h, lambda, octaves)),
        TextureSpec::Wood => Texture::Wood(Wood::new()),
        TextureSpec::Gloss { glossiness } => Texture::Gloss(Gloss::new(glossiness)),
        TextureSpec::Cloud {
            scale,
            h,
            lambda,
            octaves,
            cthresh,
            lthresh,
            tscale,
        } => Texture::Cloud(Cloud::new(
            scale, h, lambda, octaves, cthresh, lthresh, tscale,
        )),
        TextureSpec::Sky {
            scale,
            h,
            lambda,
            octaves,
            cthresh,
            othresh,
        } => Texture::Sky(Sky::new(scale, h, lambda, octaves, cthresh, othresh)),
        TextureSpec::Stripe {
            surf,
            width,
            bump,
            mapping: m,
        } => Texture::Stripe(Stripe::new(surf, width, bump, mapping(m)?)),
        TextureSpec::Windy {
            scale,
            wscale,
            cscale,
            bscale,
            octaves,
            tscale,
            hscale,
            offset,
        } => Texture::Windy(Windy::new(
            scale, wscale, cscale, bscale, octaves, tscale, hscale, offset,
        )),
        TextureSpec::Mount {
            colormap,
            turb,
            slope,
        } => Texture::Mount(Mount::from_file(Path::new(&colormap), turb, slope)?),
        TextureSpec::Image(spec) => Texture::Image(image_texture(*spec, cache)?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_textures_share_one_memory_bound() {
        let file = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/scenes/features/tile.mtv"
        );
        let spec = || ImageTextureSpec {
            file: file.to_string(),
            ..Default::default()
        };
        // 8 x 8 RGB: 768 bytes decoded. Near the bound, it no longer fits.
        let mut cache = ImageCache::default();
        assert!(image_texture(spec(), &mut cache).is_ok());
        assert_eq!(cache.bytes, 768);
        let mut full = ImageCache {
            bytes: MAX_TEXTURE_BYTES - 100,
            ..Default::default()
        };
        let e = image_texture(spec(), &mut full).err().unwrap();
        assert!(
            e.contains("tile.mtv (8x8)") && e.contains("at most 2048 MB"),
            "{e}"
        );
        // An image already read costs nothing more.
        assert!(image_texture(spec(), &mut cache).is_ok());
        assert_eq!(cache.bytes, 768);
    }
}
