//! Single-image encoders: PNG, binary PPM, rayshade's generic "mtv" format
//! and OpenEXR. (RLE, which also carries animations, lives in `rle`.)

use std::io::{Cursor, Write};

use image::codecs::openexr::OpenExrEncoder;
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};

use super::quantize::Quantizer;
use super::{ImageError, Picture, WriteOptions};

fn dims(pic: &Picture) -> Result<(u32, u32), ImageError> {
    match (u32::try_from(pic.width), u32::try_from(pic.height)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 => Ok((w, h)),
        _ => Err(ImageError::CannotEncode {
            width: pic.width,
            height: pic.height,
        }),
    }
}

/// 8-bit RGB, or RGBA when alpha is requested; top row first.
pub(crate) fn png(
    out: &mut dyn Write,
    pic: &Picture,
    opts: &WriteOptions,
) -> Result<(), ImageError> {
    let (w, h) = dims(pic)?;
    let q = Quantizer::new(opts.gamma);
    let mut bytes = Vec::new();
    q.extend_bytes(&mut bytes, &pic.pixels, opts.alpha);
    let color = if opts.alpha {
        ExtendedColorType::Rgba8
    } else {
        ExtendedColorType::Rgb8
    };
    PngEncoder::new(out)
        .write_image(&bytes, w, h, color)
        .map_err(|source| ImageError::Encode {
            format: "PNG",
            source,
        })
}

/// Binary PPM (P6), 8-bit RGB, top row first; PPM has no alpha.
pub(crate) fn ppm(
    out: &mut dyn Write,
    pic: &Picture,
    opts: &WriteOptions,
) -> Result<(), ImageError> {
    dims(pic)?;
    let q = Quantizer::new(opts.gamma);
    let mut buf = format!("P6\n{} {}\n255\n", pic.width, pic.height).into_bytes();
    q.extend_bytes(&mut buf, &pic.pixels, false);
    Ok(out.write_all(&buf)?)
}

/// Rayshade's generic format: "W H\n", then RGB byte triples. Rayshade
/// emits scanlines as it renders them, bottom of the picture first, so the
/// rows here run bottom to top too.
pub(crate) fn mtv(
    out: &mut dyn Write,
    pic: &Picture,
    opts: &WriteOptions,
) -> Result<(), ImageError> {
    dims(pic)?;
    let q = Quantizer::new(opts.gamma);
    let mut buf = format!("{} {}\n", pic.width, pic.height).into_bytes();
    buf.reserve(pic.width * pic.height * 3);
    for y in (0..pic.height).rev() {
        q.extend_bytes(&mut buf, pic.row(y), false);
    }
    Ok(out.write_all(&buf)?)
}

/// Linear 32-bit float RGB(A), no gamma, no clamping; top row first.
pub(crate) fn exr(
    out: &mut dyn Write,
    pic: &Picture,
    opts: &WriteOptions,
) -> Result<(), ImageError> {
    let (w, h) = dims(pic)?;
    let n = if opts.alpha { 4 } else { 3 };
    let mut bytes = Vec::with_capacity(pic.pixels.len() * n * 4);
    for p in &pic.pixels {
        for &v in &p[..n] {
            bytes.extend_from_slice(&(v as f32).to_ne_bytes());
        }
    }
    let color = if opts.alpha {
        ExtendedColorType::Rgba32F
    } else {
        ExtendedColorType::Rgb32F
    };
    // The EXR encoder seeks, so it writes to memory first.
    let mut mem = Cursor::new(Vec::new());
    OpenExrEncoder::new(&mut mem)
        .write_image(&bytes, w, h, color)
        .map_err(|source| ImageError::Encode {
            format: "OpenEXR",
            source,
        })?;
    Ok(out.write_all(mem.get_ref())?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Picture {
        // 2x2: top row red, green; bottom row blue, half grey (alpha .5).
        let mut p = Picture::new(2, 2).expect("pic");
        p.set(0, 0, [1.0, 0.0, 0.0, 1.0]);
        p.set(1, 0, [0.0, 1.0, 0.0, 1.0]);
        p.set(0, 1, [0.0, 0.0, 1.0, 1.0]);
        p.set(1, 1, [0.5, 0.5, 0.5, 0.5]);
        p
    }

    #[test]
    fn mtv_is_bottom_row_first() {
        let mut out = Vec::new();
        mtv(&mut out, &sample(), &WriteOptions::default()).expect("mtv");
        let mut expect = b"2 2\n".to_vec();
        expect.extend_from_slice(&[0, 0, 255, 127, 127, 127, 255, 0, 0, 0, 255, 0]);
        assert_eq!(out, expect);
    }

    #[test]
    fn ppm_is_top_row_first() {
        let mut out = Vec::new();
        ppm(&mut out, &sample(), &WriteOptions::default()).expect("ppm");
        let mut expect = b"P6\n2 2\n255\n".to_vec();
        expect.extend_from_slice(&[255, 0, 0, 0, 255, 0, 0, 0, 255, 127, 127, 127]);
        assert_eq!(out, expect);
    }

    #[test]
    fn png_decodes_to_the_same_bytes() {
        let opts = WriteOptions {
            alpha: true,
            gamma: 2.0,
            ..WriteOptions::default()
        };
        let mut out = Vec::new();
        png(&mut out, &sample(), &opts).expect("png");
        let img = image::load_from_memory(&out).expect("decode").to_rgba8();
        assert_eq!(img.dimensions(), (2, 2));
        // Gamma 2: 0.5^(1/2) = 0.7071 -> 180; alpha 0.5 -> 127 uncorrected.
        assert_eq!(img.get_pixel(1, 1).0, [180, 180, 180, 127]);
        assert_eq!(img.get_pixel(0, 0).0, [255, 0, 0, 255]);
    }

    #[test]
    fn exr_keeps_linear_floats() {
        let mut p = sample();
        p.set(0, 0, [2.5, -0.25, 0.125, 1.0]);
        let mut out = Vec::new();
        exr(&mut out, &p, &WriteOptions::default()).expect("exr");
        let img = image::load_from_memory(&out).expect("decode").to_rgb32f();
        assert_eq!(img.get_pixel(0, 0).0, [2.5, -0.25, 0.125]);
        assert_eq!(img.get_pixel(1, 1).0, [0.5, 0.5, 0.5]);
    }
}
