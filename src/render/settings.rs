//! Render settings: the command line over the scene file over rayshade's
//! defaults, resolved as rayshade's options.c, setup.c and the grammar's
//! "if not set on the command line" rules do.

use super::RenderError;
use crate::math::{Color, rgb};
use crate::scene::{FileSettings, FilterKind};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stereo {
    Left,
    Right,
}

/// What the command line said. Toggles count how often the flag was given,
/// since rayshade's flags flip a value each time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    pub resolution: Option<(i32, i32)>,
    pub samples: Option<i32>,
    pub jitter_toggles: u32,
    pub contrast: Option<Color>,
    pub cutoff: Option<Color>,
    pub maxdepth: Option<i32>,
    pub eyesep: Option<f64>,
    pub frames: Option<i32>,
    pub start_frame: Option<i32>,
    pub window: Option<[i32; 4]>,
    pub crop: Option<[f64; 4]>,
    pub gamma: Option<f64>,
    pub gauss_toggles: u32,
    pub no_shadow_toggles: u32,
    pub shadowtransp_toggles: u32,
    pub cache_toggles: u32,
    pub stereo: Option<Stereo>,
    pub report_freq: Option<i32>,
    /// `-p`: no shadows, depth 0, one jittered sample.
    pub preview: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub xres: i32,
    pub yres: i32,
    /// Rendered region, inclusive pixel bounds (window then crop).
    pub minx: i32,
    pub maxx: i32,
    pub miny: i32,
    pub maxy: i32,
    pub samples: i32,
    pub jitter: bool,
    pub gaussian: bool,
    pub filterwidth: f64,
    pub contrast: Color,
    pub cutoff: Color,
    pub maxdepth: i32,
    pub no_shadows: bool,
    pub shadowtransp: bool,
    pub cache: bool,
    /// Display gamma as given with -G (pixel values are raised to 1/gamma
    /// when written).
    pub gamma: f64,
    pub frames: i32,
    pub start_frame: i32,
    pub starttime: f64,
    pub framelength: f64,
    pub shutter: f64,
    pub eyesep: Option<f64>,
    pub stereo: Option<Stereo>,
    pub report_freq: i32,
}

/// The largest image we agree to allocate, in pixels.
pub const MAX_PIXELS: i64 = 1 << 28;
/// Memory a render takes at its peak, per pixel of the picture: the frame
/// (32), the pixel states and sample map (3), the list of pixels to
/// supersample (up to 4), and the picture's bytes and the encoder's
/// buffers (4 to 12; OpenEXR the most). Measured: 35 bytes a pixel for a
/// 4096 x 4096 PNG, 49 for OpenEXR.
pub const PEAK_BYTES_PER_PIXEL: u64 = 50;

/// What a render of `width` x `height` needs at its peak, in bytes.
pub fn peak_memory(width: usize, height: usize) -> u64 {
    (width as u64)
        .saturating_mul(height as u64)
        .saturating_mul(PEAK_BYTES_PER_PIXEL)
}
/// Rayshade's sample tables stop at 8x8 per pixel.
pub const MAX_SAMPLES: i32 = 8;
/// Frames in one run.
pub const MAX_FRAMES: i32 = 1_000_000;
/// Ray tree depth; each level takes stack space in the shading recursion
/// (the render threads get enough for this many).
pub const MAX_DEPTH: i32 = 1000;

/// Whether a picture of `xres` x `yres` can be rendered at all: both sides
/// at least 1, and at most MAX_PIXELS pixels.
pub fn check_resolution(xres: i32, yres: i32) -> Result<(), RenderError> {
    if xres < 1 || yres < 1 {
        return Err(RenderError::ResolutionTooSmall { xres, yres });
    }
    if xres as i64 * yres as i64 > MAX_PIXELS {
        return Err(RenderError::ResolutionTooLarge { xres, yres });
    }
    Ok(())
}

fn odd(n: u32) -> bool {
    n % 2 == 1
}

impl RenderSettings {
    pub fn resolve(file: &FileSettings, cli: &Overrides) -> Result<RenderSettings, RenderError> {
        let (xres, yres) = cli.resolution.or(file.resolution).unwrap_or((512, 512));
        check_resolution(xres, yres)?;
        let samples = if cli.preview { Some(1) } else { cli.samples }
            .or(file.samples)
            .unwrap_or(3)
            .max(1);
        if samples > MAX_SAMPLES {
            return Err(RenderError::Samples { samples });
        }
        // Jitter: default on; -j flips it and then the file cannot change it.
        let jitter = if cli.preview {
            true
        } else if cli.jitter_toggles > 0 {
            !odd(cli.jitter_toggles)
        } else {
            file.jitter.unwrap_or(true)
        };
        let mut gaussian = odd(cli.gauss_toggles);
        let mut filterwidth = None;
        if let Some((kind, width)) = file.filter {
            // The file's `filter` is read after the command line and wins.
            gaussian = kind == FilterKind::Gauss;
            filterwidth = width;
        }
        let filterwidth = filterwidth.unwrap_or(if gaussian { 1.8 } else { 1.0 });
        let maxdepth = if cli.preview { Some(0) } else { cli.maxdepth }
            .or(file.maxdepth)
            .unwrap_or(5)
            .max(0);
        if maxdepth > MAX_DEPTH {
            return Err(RenderError::Depth { maxdepth });
        }
        let no_shadows = cli.preview || odd(cli.no_shadow_toggles);
        // Rayshade starts with transparent shadows on; `-o` and the file's
        // `shadowtransp` each flip it.
        let shadowtransp = !odd(cli.shadowtransp_toggles + file.shadowtransp_toggles);
        let gamma = cli.gamma.unwrap_or(1.0);
        let frames = cli.frames.or(file.frames).unwrap_or(1);
        if !(1..=MAX_FRAMES).contains(&frames) {
            return Err(RenderError::Frames { frames });
        }
        let start_frame = cli.start_frame.unwrap_or(0);
        if start_frame.checked_add(frames).is_none() {
            return Err(RenderError::FrameNumbers {
                start: start_frame,
                frames,
            });
        }
        let starttime = file.starttime.unwrap_or(0.0);
        let framelength = file.framelength.unwrap_or(1.0);
        let shutter = file.shutter.unwrap_or(0.0);
        // Each value is finite (the parser sees to that), but the times of
        // the frames rendered may still overflow.
        let last = start_frame as f64 + (frames - 1) as f64;
        let end = starttime + last.max(0.0) * framelength + shutter;
        let first = starttime + (start_frame as f64).min(0.0) * framelength;
        if !end.is_finite() || !first.is_finite() {
            return Err(RenderError::FrameTimes {
                starttime,
                framelength,
                shutter,
                start: start_frame,
                frames,
            });
        }
        let (minx, maxx, miny, maxy) = window(
            xres,
            yres,
            cli.window.or(file.window),
            cli.crop.or(file.crop),
        )?;
        Ok(RenderSettings {
            xres,
            yres,
            minx,
            maxx,
            miny,
            maxy,
            samples,
            jitter,
            gaussian,
            filterwidth,
            contrast: cli
                .contrast
                .or(file.contrast)
                .unwrap_or(rgb(0.2, 0.15, 0.3)),
            cutoff: cli.cutoff.or(file.cutoff).unwrap_or(Color::gray(0.002)),
            maxdepth,
            no_shadows,
            shadowtransp,
            cache: !odd(cli.cache_toggles),
            gamma,
            frames,
            start_frame,
            starttime,
            framelength,
            shutter,
            eyesep: cli.eyesep.or(file.eyesep),
            stereo: cli.stereo,
            report_freq: cli.report_freq.or(file.report.freq).unwrap_or(10).max(1),
        })
    }

    pub fn width(&self) -> usize {
        (self.maxx - self.minx + 1) as usize
    }
    pub fn height(&self) -> usize {
        (self.maxy - self.miny + 1) as usize
    }
}

/// The rendered region: the sub-window (pixels), then the crop window
/// (fractions of the sub-window), as rayshade's ViewingSetup computes it.
fn window(
    xres: i32,
    yres: i32,
    win: Option<[i32; 4]>,
    crop: Option<[f64; 4]>,
) -> Result<(i32, i32, i32, i32), RenderError> {
    let [wx0, wx1, wy0, wy1] = win.unwrap_or([0, xres - 1, 0, yres - 1]);
    let [mut cx0, mut cx1, mut cy0, mut cy1] = crop.unwrap_or([0.0, 1.0, 0.0, 1.0]);
    if cx0 > cx1 {
        std::mem::swap(&mut cx0, &mut cx1);
    }
    if cy0 > cy1 {
        std::mem::swap(&mut cy0, &mut cy1);
    }
    let cx0 = cx0.max(0.0);
    let cy0 = cy0.max(0.0);
    let cx1 = cx1.min(1.0);
    let cy1 = cy1.min(1.0);
    let xw = (wx1 - wx0) as f64;
    let yw = (wy1 - wy0) as f64;
    let minx = (wx0 as f64 + cx0 * xw) as i32;
    let maxx = (wx0 as f64 + cx1 * xw) as i32;
    let miny = (wy0 as f64 + cy0 * yw) as i32;
    let maxy = (wy0 as f64 + cy1 * yw) as i32;
    if minx < 0 || miny < 0 || maxx >= xres || maxy >= yres || minx > maxx || miny > maxy {
        return Err(RenderError::Window {
            minx,
            maxx,
            miny,
            maxy,
            xres,
            yres,
        });
    }
    Ok((minx, maxx, miny, maxy))
}

pub fn human_bytes(b: f64) -> String {
    let units = ["B", "KB", "MB", "GB", "TB", "PB", "EB", "ZB"];
    let mut v = b;
    let mut i = 0;
    while v >= 1000.0 && i < units.len() - 1 {
        v /= 1000.0;
        i += 1;
    }
    format!("{v:.0} {}", units[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_rayshades() {
        let s = RenderSettings::resolve(&FileSettings::default(), &Overrides::default()).unwrap();
        assert_eq!((s.xres, s.yres, s.samples, s.maxdepth), (512, 512, 3, 5));
        assert_eq!(s.contrast, rgb(0.2, 0.15, 0.3));
        assert_eq!(s.cutoff, Color::gray(0.002));
        assert!(s.jitter && s.shadowtransp && s.cache && !s.no_shadows);
        assert_eq!((s.minx, s.maxx, s.miny, s.maxy), (0, 511, 0, 511));
        assert_eq!(s.filterwidth, 1.0);
    }

    #[test]
    fn command_line_beats_file_and_toggles_flip() {
        let file = FileSettings {
            resolution: Some((100, 50)),
            samples: Some(2),
            jitter: Some(true),
            shadowtransp_toggles: 1,
            ..Default::default()
        };
        let cli = Overrides {
            resolution: Some((20, 10)),
            jitter_toggles: 1,
            shadowtransp_toggles: 1,
            ..Default::default()
        };
        let s = RenderSettings::resolve(&file, &cli).unwrap();
        assert_eq!((s.xres, s.yres, s.samples), (20, 10, 2));
        assert!(!s.jitter);
        assert!(s.shadowtransp, "two flips cancel");
    }

    #[test]
    fn preview_and_window_and_crop() {
        let cli = Overrides {
            preview: true,
            window: Some([10, 19, 0, 9]),
            crop: Some([0.5, 1.0, 0.0, 0.5]),
            ..Default::default()
        };
        let s = RenderSettings::resolve(&FileSettings::default(), &cli).unwrap();
        assert_eq!(
            (s.samples, s.maxdepth, s.no_shadows, s.jitter),
            (1, 0, true, true)
        );
        // Crop halves of a 10-pixel-wide window: rayshade truncates 14.5.
        assert_eq!((s.minx, s.maxx, s.miny, s.maxy), (14, 19, 0, 4));
    }

    #[test]
    fn frame_times_that_overflow_are_refused() {
        let file = FileSettings {
            framelength: Some(1e308),
            frames: Some(3),
            ..Default::default()
        };
        let e = RenderSettings::resolve(&file, &Overrides::default()).unwrap_err();
        assert!(
            matches!(e, RenderError::FrameTimes { start: 0, frames: 3, framelength, .. } if framelength == 1e308),
            "{e:?}"
        );
        assert!(e.to_string().contains("not finite"), "{e}");
        // One frame of the same length is fine: its time is the start time.
        let one = FileSettings {
            framelength: Some(1e308),
            ..Default::default()
        };
        assert!(RenderSettings::resolve(&one, &Overrides::default()).is_ok());
    }

    #[test]
    fn absurd_sizes_are_refused() {
        let cli = Overrides {
            resolution: Some((1_000_000_000, 1_000_000_000)),
            ..Default::default()
        };
        let e = RenderSettings::resolve(&FileSettings::default(), &cli).unwrap_err();
        assert!(
            matches!(
                e,
                RenderError::ResolutionTooLarge {
                    xres: 1_000_000_000,
                    yres: 1_000_000_000
                }
            ),
            "{e:?}"
        );
        let m = e.to_string();
        assert!(m.contains("50 EB") && m.contains("50 bytes a pixel"), "{m}");
        let bad_window = Overrides {
            window: Some([0, 600, 0, 10]),
            ..Default::default()
        };
        let e = RenderSettings::resolve(&FileSettings::default(), &bad_window).unwrap_err();
        assert!(
            matches!(
                e,
                RenderError::Window {
                    minx: 0,
                    maxx: 600,
                    xres: 512,
                    ..
                }
            ),
            "{e:?}"
        );
        // A crop window wholly right of the picture leaves nothing.
        let bad_crop = Overrides {
            crop: Some([1.5, 2.0, 0.0, 1.0]),
            ..Default::default()
        };
        let e = RenderSettings::resolve(&FileSettings::default(), &bad_crop).unwrap_err();
        assert!(matches!(e, RenderError::Window { .. }), "{e:?}");
    }

    #[test]
    fn each_refusal_has_its_variant() {
        let resolve = |cli: Overrides| RenderSettings::resolve(&FileSettings::default(), &cli);
        let e = check_resolution(0, 10).unwrap_err();
        assert!(
            matches!(e, RenderError::ResolutionTooSmall { xres: 0, yres: 10 }),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "invalid resolution 0 x 10 (both must be at least 1)"
        );
        assert!(check_resolution(1 << 14, 1 << 14).is_ok());
        assert!(matches!(
            check_resolution(1 << 14, (1 << 14) + 1),
            Err(RenderError::ResolutionTooLarge { .. })
        ));
        let e = resolve(Overrides {
            samples: Some(9),
            ..Default::default()
        })
        .unwrap_err();
        assert!(matches!(e, RenderError::Samples { samples: 9 }), "{e:?}");
        let e = resolve(Overrides {
            maxdepth: Some(MAX_DEPTH + 1),
            ..Default::default()
        })
        .unwrap_err();
        assert!(matches!(e, RenderError::Depth { maxdepth } if maxdepth == MAX_DEPTH + 1));
        let e = resolve(Overrides {
            frames: Some(0),
            ..Default::default()
        })
        .unwrap_err();
        assert!(matches!(e, RenderError::Frames { frames: 0 }), "{e:?}");
        let e = resolve(Overrides {
            frames: Some(2),
            start_frame: Some(i32::MAX),
            ..Default::default()
        })
        .unwrap_err();
        assert!(
            matches!(
                e,
                RenderError::FrameNumbers {
                    start: i32::MAX,
                    frames: 2
                }
            ),
            "{e:?}"
        );
    }
}
