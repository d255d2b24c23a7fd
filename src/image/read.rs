//! Reading image files for image textures.
//!
//! Formats are recognised by content, not by name: Utah RLE (magic 52 cc),
//! whatever the image crate recognises (PNG, JPEG, TIFF, PBM/PGM/PPM/PAM,
//! OpenEXR), and otherwise rayshade's generic "mtv" format.

use std::io::Cursor;
use std::path::Path;

use image::{DynamicImage, ImageReader, Limits};

use super::ImageError;
use super::rle::{self, MAX_SAMPLES};

/// A texture image with samples scaled to [0, 1] (8- and 16-bit sources;
/// floating-point sources such as EXR keep their values).
///
/// Layout: `data[(y * width + x) * channels + c]`.
///
/// **Row order: `y = 0` is the bottom row of the picture.** That is what
/// rayshade's `ImageRead` builds and what `ImageIndex(ix, iy)` assumes when
/// the texture computes `iy = v * height`, so `v = 0` is the bottom:
/// * RLE: `y = 0` is the first scanline in the file (the toolkit stores
///   pictures bottom to top);
/// * mtv: `y = 0` is the first row in the file (rayshade writes its
///   scanlines bottom first, so its own files read back upright);
/// * PNG, JPEG, TIFF, PNM, EXR (stored top to bottom): `y = 0` is the last
///   row of the file, so pictures keep the orientation they display with.
///
/// Channels: 1 = grey, 2 = grey + alpha, 3 = RGB, 4 = RGBA. **Alpha, when
/// present, is always the last channel** (rayshade's buffer puts it first;
/// the texture must map its channel numbers accordingly).
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    pub data: Vec<f32>,
}

impl Raster {
    /// Sample `c` of the pixel at column `x`, row `y` (0 = bottom).
    /// Indices past the edge are clamped to the last column, row or channel
    /// rather than panicking (texture coordinates of exactly 1.0 happen).
    pub fn get(&self, x: usize, y: usize, c: usize) -> f32 {
        let x = x.min(self.width.saturating_sub(1));
        let y = y.min(self.height.saturating_sub(1));
        let c = c.min(self.channels.saturating_sub(1));
        self.data
            .get((y * self.width + x) * self.channels + c)
            .copied()
            .unwrap_or(0.0)
    }

    /// Whether the last channel is alpha (2 or 4 channels).
    pub fn has_alpha(&self) -> bool {
        self.channels == 2 || self.channels == 4
    }

    /// Number of colour channels: 1 (grey) or 3 (RGB).
    pub fn color_channels(&self) -> usize {
        self.channels - usize::from(self.has_alpha())
    }
}

/// Largest image file read as a texture.
const MAX_FILE_BYTES: u64 = 1 << 31;

/// Read an image file for use as a texture. Errors name the file and say
/// what is wrong with it.
pub fn read_raster(path: &Path) -> Result<Raster, ImageError> {
    let bytes =
        crate::fileio::read_bounded(path, MAX_FILE_BYTES).map_err(|source| ImageError::Read {
            path: path.to_path_buf(),
            source,
        })?;
    decode(&bytes).map_err(|e| ImageError::InFile {
        path: path.to_path_buf(),
        source: Box::new(e),
    })
}

/// Decode an image held in memory (format recognised by content).
pub fn decode(bytes: &[u8]) -> Result<Raster, ImageError> {
    if bytes.is_empty() {
        return Err(ImageError::EmptyFile);
    }
    if bytes.starts_with(&[0x52, 0xCC]) {
        return from_rle(bytes);
    }
    if image::guess_format(bytes).is_ok() {
        return from_image_crate(bytes);
    }
    from_mtv(bytes)
}

fn from_rle(bytes: &[u8]) -> Result<Raster, ImageError> {
    let img = rle::decode(bytes)?;
    if img.ncolors != 1 && img.ncolors != 3 {
        return Err(ImageError::Unsupported {
            format: "RLE".to_string(),
            detail: format!(
                "{} colour channels; image textures need 1 or 3",
                img.ncolors
            ),
        });
    }
    Ok(Raster {
        width: img.width,
        height: img.height,
        channels: img.channels(),
        data: img.data.iter().map(|&b| f32::from(b) / 255.0).collect(),
    })
}

/// Rayshade's generic image: a text line "W H", then W*H RGB byte triples.
fn from_mtv(bytes: &[u8]) -> Result<Raster, ImageError> {
    const FORMAT: &str = "mtv";
    // Rayshade reads the header with fgets into a small buffer.
    let head = &bytes[..bytes.len().min(100)];
    let Some(nl) = head.iter().position(|&b| b == b'\n') else {
        return Err(ImageError::UnknownFormat { first_line: None });
    };
    let line = String::from_utf8_lossy(&head[..nl]);
    let mut fields = line.split_whitespace().map(str::parse::<usize>);
    let (w, h) = match (fields.next(), fields.next()) {
        (Some(Ok(w)), Some(Ok(h))) => (w, h),
        _ => {
            return Err(ImageError::UnknownFormat {
                first_line: Some(line.chars().take(40).collect()),
            });
        }
    };
    if w == 0 || h == 0 {
        return Err(ImageError::Empty {
            format: FORMAT.to_string(),
            width: w,
            height: h,
        });
    }
    let n = w
        .checked_mul(h)
        .and_then(|n| n.checked_mul(3))
        .filter(|&n| n <= MAX_SAMPLES)
        .ok_or_else(|| ImageError::TooLarge {
            format: FORMAT.to_string(),
            width: w,
            height: h,
            channels: None,
        })?;
    let pixels = &bytes[nl + 1..];
    if pixels.len() < n {
        return Err(ImageError::Truncated {
            format: FORMAT.to_string(),
            detail: format!(
                "a {w}x{h} image needs {n} bytes of pixels, the file has {}",
                pixels.len()
            ),
        });
    }
    Ok(Raster {
        width: w,
        height: h,
        channels: 3,
        data: pixels[..n].iter().map(|&b| f32::from(b) / 255.0).collect(),
    })
}

fn from_image_crate(bytes: &[u8]) -> Result<Raster, ImageError> {
    let reader = || {
        let mut r = ImageReader::new(Cursor::new(bytes)).with_guessed_format()?;
        let mut limits = Limits::default();
        limits.max_alloc = Some((MAX_SAMPLES * 4) as u64);
        r.limits(limits);
        Ok::<_, ImageError>(r)
    };
    let kind = reader()?
        .format()
        .map(|f| format!("{f:?}"))
        .unwrap_or_else(|| "image".to_string());
    let codec = |source| ImageError::Codec {
        format: kind.clone(),
        source,
    };
    let (w, h) = reader()?.into_dimensions().map_err(codec)?;
    let (w, h) = (w as usize, h as usize);
    if w == 0 || h == 0 {
        return Err(ImageError::Empty {
            format: kind,
            width: w,
            height: h,
        });
    }
    if w.checked_mul(h).is_none_or(|n| n > MAX_SAMPLES / 4) {
        return Err(ImageError::TooLarge {
            format: kind,
            width: w,
            height: h,
            channels: None,
        });
    }
    let img = reader()?.decode().map_err(codec)?;
    let (channels, data) = samples(&img);
    Ok(flip_rows(Raster {
        width: img.width() as usize,
        height: img.height() as usize,
        channels,
        data,
    }))
}

fn samples(img: &DynamicImage) -> (usize, Vec<f32>) {
    let color = img.color();
    match (color.has_color(), color.has_alpha()) {
        (true, true) => (4, img.to_rgba32f().into_raw()),
        (true, false) => (3, img.to_rgb32f().into_raw()),
        (false, true) => (2, img.to_luma_alpha32f().into_raw()),
        (false, false) => (1, img.to_luma32f().into_raw()),
    }
}

/// Top-to-bottom file order to the bottom-first order of `Raster`.
fn flip_rows(mut r: Raster) -> Raster {
    let stride = r.width * r.channels;
    let h = r.height;
    for y in 0..h / 2 {
        let (top, rest) = r.data.split_at_mut((h - 1 - y) * stride);
        top[y * stride..(y + 1) * stride].swap_with_slice(&mut rest[..stride]);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::{Format, Picture, WriteOptions, write_to};

    fn byte(b: u8) -> f32 {
        f32::from(b) / 255.0
    }

    #[test]
    fn reads_the_conformance_pattern() {
        // pattern.mtv: header "64 48"; its first row in the file starts with
        // (0,0,40) (4,0,40) and ends with (255,0,255); its last row starts
        // with (0,255,255) (bytes checked with a hex dump).
        let Some(path) = crate::corpus::find(
            "reads_the_conformance_pattern",
            "scenes/features/pattern.mtv",
        ) else {
            return;
        };
        let r = read_raster(&path).expect("pattern.mtv");
        assert_eq!((r.width, r.height, r.channels), (64, 48, 3));
        assert_eq!(
            [r.get(0, 0, 0), r.get(0, 0, 1), r.get(0, 0, 2)],
            [0.0, 0.0, byte(40)]
        );
        assert_eq!(r.get(1, 0, 0), byte(4));
        assert_eq!(
            [r.get(63, 0, 0), r.get(63, 0, 1), r.get(63, 0, 2)],
            [1.0, 0.0, 1.0]
        );
        assert_eq!(
            [r.get(0, 47, 0), r.get(0, 47, 1), r.get(0, 47, 2)],
            [0.0, 1.0, 1.0]
        );
        assert_eq!(r.get(0, 1, 1), byte(5));
    }

    #[test]
    fn mtv_by_hand_and_errors() {
        let mut f = b"2 1\n".to_vec();
        f.extend_from_slice(&[1, 2, 3, 4, 5, 6]);
        let r = decode(&f).expect("mtv");
        assert_eq!(r.get(1, 0, 2), byte(6));
        let e = decode(&f[..f.len() - 1]).expect_err("truncated");
        assert!(matches!(e, ImageError::Truncated { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            "mtv: truncated: a 2x1 image needs 6 bytes of pixels, the file has 5"
        );
        let e = decode(b"100000000 100000000\n").expect_err("absurd");
        assert!(matches!(e, ImageError::TooLarge { channels: None, .. }) && e.is_limit());
        assert_eq!(e.to_string(), "mtv: absurd size 100000000x100000000");
        let e = decode(b"hello world\n").expect_err("garbage");
        assert!(
            matches!(
                e,
                ImageError::UnknownFormat {
                    first_line: Some(_)
                }
            ),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "unrecognised format (not RLE, PNG, JPEG, TIFF, PNM, EXR; \
             as mtv, bad header line \"hello world\")"
        );
        let e = decode(b"no newline").expect_err("garbage");
        assert_eq!(
            e.to_string(),
            "unrecognised format (not RLE, PNG, JPEG, TIFF, PNM, EXR, \
             nor an mtv file with a \"width height\" first line)"
        );
        let e = decode(b"0 3\n").expect_err("empty");
        assert_eq!(e.to_string(), "mtv: empty image (0x3)");
        let e = decode(b"").expect_err("empty");
        assert!(matches!(e, ImageError::EmptyFile), "{e:?}");
        assert_eq!(e.to_string(), "the file is empty");
    }

    #[test]
    fn errors_name_the_file() {
        // A missing file is an I/O error, with the path kept apart.
        let path = Path::new("/no/such/texture.rle");
        let e = read_raster(path).expect_err("missing");
        match &e {
            ImageError::Read {
                path: p,
                source: crate::fileio::ReadError::Io(io),
            } => {
                assert_eq!(p, path);
                assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
            }
            other => panic!("{other:?}"),
        }
        assert!(e.is_io() && !e.is_limit());
        assert!(
            e.to_string()
                .starts_with("cannot read image /no/such/texture.rle: "),
            "{e}"
        );
        // A damaged one is the decoder's error inside the file's name.
        let dir = std::env::temp_dir().join(format!("rayshade-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("bad.mtv");
        std::fs::write(&bad, b"2 2\n\x01").unwrap();
        let e = read_raster(&bad).expect_err("truncated");
        let ImageError::InFile { path: p, source } = &e else {
            panic!("{e:?}")
        };
        assert_eq!(p, &bad);
        assert!(
            matches!(**source, ImageError::Truncated { .. }),
            "{source:?}"
        );
        assert!(matches!(e.cause(), ImageError::Truncated { .. }) && !e.is_io());
        assert_eq!(
            e.to_string(),
            format!(
                "image {}: mtv: truncated: a 2x2 image needs 12 bytes of pixels, the file has 1",
                bad.display()
            )
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn png_rows_are_flipped_and_alpha_is_last() {
        // 1x2 PNG: top pixel red with alpha 1, bottom pixel blue with alpha 0.
        let mut p = Picture::new(1, 2).expect("pic");
        p.set(0, 0, [1.0, 0.0, 0.0, 1.0]);
        p.set(0, 1, [0.0, 0.0, 1.0, 0.0]);
        let opts = WriteOptions {
            alpha: true,
            ..WriteOptions::default()
        };
        let mut png = Vec::new();
        write_to(&mut png, Format::Png, &p, &opts).expect("png");
        let r = decode(&png).expect("decode");
        assert_eq!(r.channels, 4);
        assert!(r.has_alpha());
        assert_eq!(r.color_channels(), 3);
        // y = 0 is the bottom (blue, transparent) pixel.
        assert_eq!(
            (0..4).map(|c| r.get(0, 0, c)).collect::<Vec<_>>(),
            [0.0, 0.0, 1.0, 0.0]
        );
        assert_eq!(
            (0..4).map(|c| r.get(0, 1, c)).collect::<Vec<_>>(),
            [1.0, 0.0, 0.0, 1.0]
        );
        // Out-of-range indices clamp instead of panicking.
        assert_eq!(r.get(5, 9, 9), 1.0);
        let e = decode(&png[..png.len() / 2]).expect_err("truncated png");
        assert!(
            matches!(&e, ImageError::Codec { format, .. } if format == "Png"),
            "{e:?}"
        );
        assert!(e.to_string().starts_with("Png: "), "{e}");
    }

    #[test]
    fn rle_with_alpha_round_trip() {
        let mut p = Picture::new(3, 2).expect("pic");
        p.set(2, 0, [0.5, 0.25, 1.0, 0.75]);
        let opts = WriteOptions {
            alpha: true,
            ..WriteOptions::default()
        };
        let mut buf = Vec::new();
        write_to(&mut buf, Format::Rle, &p, &opts).expect("rle");
        let r = decode(&buf).expect("decode");
        assert_eq!((r.width, r.height, r.channels), (3, 2, 4));
        // Top-right pixel of the picture is row 1 of the raster.
        let got: Vec<f32> = (0..4).map(|c| r.get(2, 1, c)).collect();
        assert_eq!(got, [byte(127), byte(63), 1.0, byte(191)]);
        assert_eq!(r.get(2, 0, 3), 0.0);
        let e = decode(&buf[..buf.len() - 3]).expect_err("truncated rle");
        assert!(matches!(e, ImageError::Truncated { .. }), "{e:?}");
        assert!(e.to_string().starts_with("RLE: truncated: "), "{e}");
    }

    #[test]
    fn grey_images() {
        // A binary PGM (P5) 2x2: rows 0 64 / 128 255, top first.
        let mut f = b"P5\n2 2\n255\n".to_vec();
        f.extend_from_slice(&[0, 64, 128, 255]);
        let r = decode(&f).expect("pgm");
        assert_eq!(
            (r.channels, r.color_channels(), r.has_alpha()),
            (1, 1, false)
        );
        assert_eq!(r.get(0, 0, 0), byte(128));
        assert_eq!(r.get(1, 1, 0), byte(64));
    }

    #[test]
    fn rle_with_two_colours_is_refused() {
        let mut f = vec![0x52, 0xCC, 0, 0, 0, 0, 1, 0, 1, 0, 0x2, 2, 8, 0, 8, 0];
        f.extend_from_slice(&[7, 0]);
        let e = decode(&f).expect_err("2 channels");
        assert!(matches!(e, ImageError::Unsupported { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            "RLE: 2 colour channels; image textures need 1 or 3"
        );
    }
}
