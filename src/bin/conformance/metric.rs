//! The comparison metric of the conformance README: PSNR over all channels
//! and the share of 4x4 blocks whose mean differs by more than 0.1 in some
//! channel. Both images are taken as RGB scaled to [0, 1] (alpha ignored).

use std::path::Path;

/// Block side in pixels.
pub const BLOCK: usize = 4;
/// A block is bad when a channel mean differs by more than this.
pub const BLOCK_TOLERANCE: f64 = 0.1;
/// A case passes when at most this share of blocks is bad.
pub const MAX_BAD_SHARE: f64 = 0.01;
/// PSNR reported for identical images.
pub const PSNR_IDENTICAL: f64 = 99.0;

/// An RGB image, `data[(y * width + x) * 3 + c]`, values in [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Rgb {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f64>,
}

impl Rgb {
    pub fn at(&self, x: usize, y: usize, c: usize) -> f64 {
        self.data[(y * self.width + x) * 3 + c]
    }
}

/// Read an image as RGB in [0, 1], exactly `v / 255` for 8-bit files.
pub fn load_rgb(path: &Path) -> Result<Rgb, String> {
    let img = image::open(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    use image::ColorType::*;
    let data: Vec<f64> = match img.color() {
        L8 | La8 | Rgb8 | Rgba8 => img
            .to_rgb8()
            .into_raw()
            .into_iter()
            .map(|v| f64::from(v) / 255.0)
            .collect(),
        L16 | La16 | Rgb16 | Rgba16 => img
            .to_rgb16()
            .into_raw()
            .into_iter()
            .map(|v| f64::from(v) / 65535.0)
            .collect(),
        _ => img
            .to_rgb32f()
            .into_raw()
            .into_iter()
            .map(f64::from)
            .collect(),
    };
    Ok(Rgb {
        width: w,
        height: h,
        data,
    })
}

/// 10 log10(1 / MSE) over every channel of every pixel; 99 when identical.
/// The images must have the same size.
pub fn psnr(a: &Rgb, b: &Rgb) -> f64 {
    debug_assert_eq!((a.width, a.height), (b.width, b.height));
    if a.data.is_empty() {
        return PSNR_IDENTICAL;
    }
    let sum: f64 = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| (x - y) * (x - y))
        .sum();
    let mse = sum / a.data.len() as f64;
    if mse == 0.0 {
        PSNR_IDENTICAL
    } else {
        10.0 * (1.0 / mse).log10()
    }
}

/// Share (0 to 1) of complete 4x4 blocks whose per-channel means differ by
/// more than 0.1 in some channel; a partial last row/column is dropped.
pub fn bad_block_share(a: &Rgb, b: &Rgb) -> f64 {
    debug_assert_eq!((a.width, a.height), (b.width, b.height));
    let (bw, bh) = (a.width / BLOCK, a.height / BLOCK);
    if bw == 0 || bh == 0 {
        return 0.0;
    }
    let n = (BLOCK * BLOCK) as f64;
    let mut bad = 0usize;
    for by in 0..bh {
        for bx in 0..bw {
            let mut diff = [0.0f64; 3];
            for y in by * BLOCK..(by + 1) * BLOCK {
                for x in bx * BLOCK..(bx + 1) * BLOCK {
                    for (c, d) in diff.iter_mut().enumerate() {
                        *d += a.at(x, y, c) - b.at(x, y, c);
                    }
                }
            }
            if diff.iter().any(|d| (d / n).abs() > BLOCK_TOLERANCE) {
                bad += 1;
            }
        }
    }
    bad as f64 / (bw * bh) as f64
}

/// |a - b| per channel times `gain`, as an 8-bit image for eyeballing.
pub fn diff_image(a: &Rgb, b: &Rgb, gain: f64) -> image::RgbImage {
    let bytes: Vec<u8> = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| (((x - y).abs() * gain).min(1.0) * 255.0).round() as u8)
        .collect();
    image::RgbImage::from_raw(a.width as u32, a.height as u32, bytes)
        .unwrap_or_else(|| image::RgbImage::new(a.width as u32, a.height as u32))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(w: usize, h: usize, v: f64) -> Rgb {
        Rgb {
            width: w,
            height: h,
            data: vec![v; w * h * 3],
        }
    }

    #[test]
    fn identical_images() {
        let a = flat(10, 9, 0.3);
        assert_eq!(psnr(&a, &a), 99.0);
        assert_eq!(bad_block_share(&a, &a), 0.0);
    }

    #[test]
    fn uniform_offset() {
        // Every value off by 0.1: MSE = 0.01 -> PSNR = 10 log10(100) = 20 dB.
        // Off by 0.125 (exact in binary, clear of the 0.1 threshold):
        // MSE = 1/64 -> PSNR = 10 log10(64) = 18.06 dB, and every block is bad.
        let a = flat(8, 8, 0.25);
        let b = flat(8, 8, 0.35);
        assert!((psnr(&a, &b) - 20.0).abs() < 1e-9);
        let c = flat(8, 8, 0.375);
        assert!((psnr(&a, &c) - 10.0 * 64f64.log10()).abs() < 1e-9);
        assert_eq!(bad_block_share(&a, &c), 1.0);
    }

    #[test]
    fn one_bright_pixel() {
        // 8x8 image (4 blocks), one pixel's red channel raised by 1.0.
        // MSE = 1 / (8*8*3) = 1/192 -> PSNR = 10 log10(192) = 22.833 dB.
        // Its block's red mean moves by 1/16 = 0.0625 <= 0.1: not bad.
        let a = flat(8, 8, 0.0);
        let mut b = a.clone();
        b.data[(5 * 8 + 6) * 3] = 1.0;
        assert!((psnr(&a, &b) - 10.0 * 192f64.log10()).abs() < 1e-9);
        assert_eq!(bad_block_share(&a, &b), 0.0);
        // Two such pixels in the same block: mean moves by 0.125 > 0.1,
        // so 1 of 4 blocks is bad; MSE 2/192 -> 10 log10(96).
        b.data[(4 * 8 + 7) * 3] = 1.0;
        assert_eq!(bad_block_share(&a, &b), 0.25);
        assert!((psnr(&a, &b) - 10.0 * 96f64.log10()).abs() < 1e-9);
    }

    #[test]
    fn partial_blocks_are_dropped() {
        // 6x5: only one complete block (x 0..4, y 0..4). A difference in
        // column 5 or row 4 is outside every block.
        let a = flat(6, 5, 0.0);
        let mut b = a.clone();
        for y in 0..5 {
            b.data[(y * 6 + 5) * 3] = 1.0;
        }
        for x in 0..6 {
            b.data[(4 * 6 + x) * 3 + 1] = 1.0;
        }
        assert_eq!(bad_block_share(&a, &b), 0.0);
        assert!(psnr(&a, &b) < 99.0);
        // Too small for any block at all.
        assert_eq!(bad_block_share(&flat(3, 3, 0.0), &flat(3, 3, 1.0)), 0.0);
    }

    #[test]
    fn diff_is_amplified_and_clamped() {
        let a = flat(1, 1, 0.5);
        let b = Rgb {
            width: 1,
            height: 1,
            data: vec![0.5, 0.55, 0.0],
        };
        // |0.05| * 8 = 0.4 -> 102; |0.5| * 8 clamps to 255.
        assert_eq!(diff_image(&a, &b, 8.0).get_pixel(0, 0).0, [0, 102, 255]);
    }
}
