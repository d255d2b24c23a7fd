//! Image output (the rendered picture) and input (image textures).
//!
//! Output: a [`Picture`] holds linear RGBA as rendered, row 0 at the top.
//! Every 8-bit writer converts with [`Quantizer`], which reproduces
//! rayshade's gamma, clamping and truncation. Files are written through a
//! temporary file and renamed, so a failed write never leaves a partial
//! image. Animations go to one RLE stream ([`RleWriter`] / [`FrameSink`])
//! or to numbered files ([`frame_path`]).
//!
//! Input: [`read_raster`] loads textures; see [`Raster`] for its row order.

mod atomic;
mod encode;
mod error;
pub mod quantize;
pub mod read;
mod rle;

use std::io::Write;
use std::path::{Path, PathBuf};

pub use atomic::{AtomicFile, check_writable, write_atomically};
pub use error::ImageError;
pub use quantize::{Quantizer, correct};
pub use read::{Raster, read_raster};
pub use rle::RleWriter;
pub use rle::check_size as check_rle_size;

/// A rendered picture: linear RGBA, row 0 at the top, `pixels[y * width + x]`.
///
/// Values are kept in f64 (not f32) so the 8-bit conversion truncates exactly
/// the values the renderer computed, as rayshade does.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<[f64; 4]>,
}

impl Picture {
    /// A transparent black picture. Fails on a zero size or when memory for
    /// it cannot be had (a resolution typed on the command line can be absurd).
    pub fn new(width: usize, height: usize) -> Result<Picture, ImageError> {
        if width == 0 || height == 0 {
            return Err(ImageError::EmptyPicture { width, height });
        }
        let n = width
            .checked_mul(height)
            .ok_or(ImageError::PictureTooLarge { width, height })?;
        let mut pixels = Vec::new();
        pixels
            .try_reserve_exact(n)
            .map_err(|_| ImageError::PictureMemory { width, height })?;
        pixels.resize(n, [0.0; 4]);
        Ok(Picture {
            width,
            height,
            pixels,
        })
    }

    /// Pixel at column `x`, row `y` (0 = top).
    pub fn get(&self, x: usize, y: usize) -> [f64; 4] {
        self.pixels[y * self.width + x]
    }

    pub fn set(&mut self, x: usize, y: usize, rgba: [f64; 4]) {
        self.pixels[y * self.width + x] = rgba;
    }

    /// Row `y`, counted from the top.
    pub fn row(&self, y: usize) -> &[[f64; 4]] {
        &self.pixels[y * self.width..(y + 1) * self.width]
    }

    pub fn row_mut(&mut self, y: usize) -> &mut [[f64; 4]] {
        let w = self.width;
        &mut self.pixels[y * w..(y + 1) * w]
    }

    /// Row counted from the bottom, i.e. rayshade's scanline number
    /// (scanline 0 is the bottom of the screen).
    pub fn scanline_mut(&mut self, line: usize) -> &mut [[f64; 4]] {
        let y = self.height - 1 - line;
        self.row_mut(y)
    }
}

/// Output file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    Png,
    Ppm,
    /// Rayshade's generic format ("W H\n" then RGB bytes, bottom row first).
    Mtv,
    /// Utah Raster Toolkit RLE.
    Rle,
    /// OpenEXR, linear 32-bit float.
    Exr,
}

impl Format {
    /// By file extension, ignoring case: png, ppm/pnm, mtv, rle, exr.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?;
        Format::from_name(ext)
    }

    /// By name, ignoring case; also accepts "generic" for the mtv format.
    pub fn from_name(name: &str) -> Option<Format> {
        match name.to_ascii_lowercase().as_str() {
            "png" => Some(Format::Png),
            "ppm" | "pnm" => Some(Format::Ppm),
            "mtv" | "generic" => Some(Format::Mtv),
            "rle" => Some(Format::Rle),
            "exr" => Some(Format::Exr),
            _ => None,
        }
    }

    /// The usual file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Ppm => "ppm",
            Format::Mtv => "mtv",
            Format::Rle => "rle",
            Format::Exr => "exr",
        }
    }

    /// Whether several frames can share one file (only RLE).
    pub fn holds_animation(self) -> bool {
        self == Format::Rle
    }
}

/// How to write a picture.
#[derive(Clone, Debug, PartialEq)]
pub struct WriteOptions {
    /// Display gamma as given with `-G` (colours are raised to 1/gamma).
    pub gamma: f64,
    /// Write the alpha channel (PNG RGBA, RLE alpha channel, EXR RGBA).
    pub alpha: bool,
    /// The command line, recorded in the RLE history comment (none if empty).
    pub command_line: Vec<String>,
    /// Lower-left screen position of the picture (RLE header; set by `-W`).
    pub origin: (i32, i32),
}

impl Default for WriteOptions {
    fn default() -> WriteOptions {
        WriteOptions {
            gamma: 1.0,
            alpha: false,
            command_line: Vec::new(),
            origin: (0, 0),
        }
    }
}

/// Encode one picture to any writer (e.g. standard output).
pub fn write_to<W: Write>(
    mut out: W,
    format: Format,
    pic: &Picture,
    opts: &WriteOptions,
) -> Result<(), ImageError> {
    match format {
        Format::Png => encode::png(&mut out, pic, opts)?,
        Format::Ppm => encode::ppm(&mut out, pic, opts)?,
        Format::Mtv => encode::mtv(&mut out, pic, opts)?,
        Format::Exr => encode::exr(&mut out, pic, opts)?,
        Format::Rle => {
            let mut w = RleWriter::new(&mut out, opts);
            w.write_frame(pic)?;
            w.finish()?;
        }
    }
    Ok(out.flush()?)
}

/// Write one picture to `path`, all or nothing.
pub fn write_picture(
    path: &Path,
    format: Format,
    pic: &Picture,
    opts: &WriteOptions,
) -> Result<(), ImageError> {
    write_atomically(path, |f| write_to(f, format, pic, opts)).map_err(|e| e.writing(path))
}

/// File name of one frame of an animation written as separate files:
/// `out.png` becomes `out.0007.png` (at least four digits, more when
/// `nframes` needs them). A single-frame render keeps the name unchanged.
pub fn frame_path(path: &Path, frame: usize, nframes: usize) -> PathBuf {
    if nframes <= 1 {
        return path.to_path_buf();
    }
    let digits = nframes
        .saturating_sub(1)
        .max(frame)
        .to_string()
        .len()
        .max(4);
    with_tag(path, &format!("{frame:0digits$}"))
}

/// `path` with `tag` put before its extension: `out.png` and `7` give
/// `out.7.png`, a name without an extension gets `.tag` at its end.
pub fn with_tag(path: &Path, tag: &str) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    let name = match (stem, path.extension()) {
        (Some(stem), Some(ext)) => format!("{stem}.{tag}.{}", ext.to_string_lossy()),
        (Some(stem), None) => format!("{stem}.{tag}"),
        (None, _) => tag.to_string(),
    };
    path.with_file_name(name)
}

/// Destination for the frames of a render: one file (or standard output)
/// holding every frame for RLE, numbered files for the other formats.
/// Each file appears complete or not at all.
pub struct FrameSink {
    format: Format,
    opts: WriteOptions,
    path: Option<PathBuf>,
    nframes: usize,
    rle: Option<RleWriter<RleOut>>,
}

enum RleOut {
    File(AtomicFile),
    Stdout(std::io::Stdout),
}

impl Write for RleOut {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        match self {
            RleOut::File(f) => f.write(b),
            RleOut::Stdout(s) => s.write(b),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            RleOut::File(f) => f.flush(),
            RleOut::Stdout(s) => s.flush(),
        }
    }
}

impl FrameSink {
    /// `path` None means standard output (frames are concatenated there).
    /// Fails at once, before anything is rendered, when the file could not
    /// be written.
    pub fn new(
        path: Option<&Path>,
        format: Format,
        nframes: usize,
        opts: &WriteOptions,
    ) -> Result<FrameSink, ImageError> {
        if let Some(p) = path {
            // Numbered files for one-picture formats; the name itself is
            // just as good for finding out whether the folder takes files.
            let first = if format.holds_animation() {
                p.to_path_buf()
            } else {
                frame_path(p, 0, nframes)
            };
            atomic::check_writable(&first)?;
        }
        let rle = if format == Format::Rle {
            let out = match path {
                Some(p) => RleOut::File(AtomicFile::create(p)?),
                None => RleOut::Stdout(std::io::stdout()),
            };
            Some(RleWriter::new(out, opts))
        } else {
            None
        };
        Ok(FrameSink {
            format,
            opts: opts.clone(),
            path: path.map(Path::to_path_buf),
            nframes,
            rle,
        })
    }

    /// Write frame number `frame` (used to name numbered files).
    pub fn write_frame(&mut self, frame: usize, pic: &Picture) -> Result<(), ImageError> {
        if let Some(w) = self.rle.as_mut() {
            return w.write_frame(pic).map_err(|e| match &self.path {
                Some(p) => e.writing(p),
                None => e.on_stdout(),
            });
        }
        match &self.path {
            Some(p) => write_picture(
                &frame_path(p, frame, self.nframes),
                self.format,
                pic,
                &self.opts,
            ),
            None => write_to(std::io::stdout().lock(), self.format, pic, &self.opts)
                .map_err(ImageError::on_stdout),
        }
    }

    /// Finish: for RLE this is when the file appears under its name.
    pub fn finish(self) -> Result<(), ImageError> {
        let Some(w) = self.rle else { return Ok(()) };
        match w.finish()? {
            RleOut::File(f) => f.commit(),
            RleOut::Stdout(mut s) => Ok(s.flush()?),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;
    use std::io;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rayshade-image-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).expect("scratch");
        d
    }

    fn gradient(w: usize, h: usize) -> Picture {
        let mut p = Picture::new(w, h).expect("pic");
        for y in 0..h {
            for x in 0..w {
                let v = (x + 3 * y) as f64 / (w + 3 * h) as f64;
                p.set(x, y, [v, 1.0 - v, 0.25, 1.0]);
            }
        }
        p
    }

    #[test]
    fn picture_rows() {
        let mut p = Picture::new(3, 2).expect("pic");
        p.scanline_mut(0)[1] = [1.0, 2.0, 3.0, 4.0];
        // Scanline 0 is the bottom, i.e. row 1 from the top.
        assert_eq!(p.get(1, 1), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(p.row(0), &[[0.0; 4]; 3]);
        let e = Picture::new(0, 5).unwrap_err();
        assert!(matches!(
            e,
            ImageError::EmptyPicture {
                width: 0,
                height: 5
            }
        ));
        assert_eq!(e.to_string(), "picture size 0x5 is empty");
        let e = Picture::new(usize::MAX, 2).unwrap_err();
        assert!(matches!(e, ImageError::PictureTooLarge { .. }) && e.is_limit());
    }

    #[test]
    fn format_names() {
        assert_eq!(Format::from_path(Path::new("a/b.PNG")), Some(Format::Png));
        assert_eq!(Format::from_path(Path::new("x.rle")), Some(Format::Rle));
        assert_eq!(Format::from_path(Path::new("x.mtv")), Some(Format::Mtv));
        assert_eq!(Format::from_path(Path::new("x.ppm")), Some(Format::Ppm));
        assert_eq!(Format::from_path(Path::new("x.exr")), Some(Format::Exr));
        assert_eq!(Format::from_path(Path::new("x.jpg")), None);
        assert_eq!(Format::from_path(Path::new("noext")), None);
        assert_eq!(Format::from_name("generic"), Some(Format::Mtv));
        assert_eq!(Format::from_name("Exr"), Some(Format::Exr));
        assert_eq!(Format::from_name("bmp"), None);
    }

    #[test]
    fn frame_paths() {
        let p = Path::new("dir/out.png");
        assert_eq!(frame_path(p, 1, 1), PathBuf::from("dir/out.png"));
        assert_eq!(frame_path(p, 1, 10), PathBuf::from("dir/out.0001.png"));
        assert_eq!(
            frame_path(p, 12345, 20000),
            PathBuf::from("dir/out.12345.png")
        );
        assert_eq!(frame_path(p, 7, 20000), PathBuf::from("dir/out.00007.png"));
        assert_eq!(
            frame_path(Path::new("anim"), 3, 5),
            PathBuf::from("anim.0003")
        );
    }

    #[test]
    fn write_picture_every_format_round_trips() {
        let dir = scratch("formats");
        let pic = gradient(9, 7);
        let q = Quantizer::new(1.0);
        for f in [
            Format::Png,
            Format::Ppm,
            Format::Mtv,
            Format::Rle,
            Format::Exr,
        ] {
            let path = dir.join(format!("out.{}", f.extension()));
            write_picture(&path, f, &pic, &WriteOptions::default()).expect("write");
            let r = read_raster(&path).expect("read back");
            assert_eq!((r.width, r.height, r.channels), (9, 7, 3), "{f:?}");
            for y in 0..7 {
                for x in 0..9 {
                    // Raster y = 0 is the bottom row of the picture.
                    let px = pic.get(x, 6 - y);
                    for (c, &v) in px[..3].iter().enumerate() {
                        let want = if f == Format::Exr {
                            v as f32
                        } else {
                            f32::from(q.color(v)) / 255.0
                        };
                        assert_eq!(r.get(x, y, c), want, "{f:?} {x},{y},{c}");
                    }
                }
            }
        }
        // Only the five images: no temporary files left.
        assert_eq!(fs::read_dir(&dir).expect("dir").count(), 5);
        fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn write_picture_errors() {
        let pic = gradient(2, 2);
        let missing = Path::new("/nonexistent-rayshade-folder/out.png");
        let e = write_picture(missing, Format::Png, &pic, &WriteOptions::default())
            .expect_err("missing folder");
        // Named once: the file's own error already says which file.
        let ImageError::Write { path, source } = &e else {
            panic!("{e:?}")
        };
        assert_eq!(path, missing);
        assert!(
            matches!(**source, ImageError::CreateIn { .. }),
            "{source:?}"
        );
        assert!(e.is_io());
        assert!(
            e.to_string().starts_with(
                "cannot write /nonexistent-rayshade-folder/out.png: \
                 cannot create a file in /nonexistent-rayshade-folder: "
            ),
            "{e}"
        );
        assert!(!missing.exists());
        // An encoder's refusal gets the file's name put before it.
        let dir = scratch("too-wide");
        let out = dir.join("wide.rle");
        let e = write_picture(
            &out,
            Format::Rle,
            &Picture::new(40000, 1).unwrap(),
            &WriteOptions::default(),
        )
        .expect_err("too wide for RLE");
        assert!(matches!(e.cause(), ImageError::RleSize { .. }) && e.is_limit());
        assert_eq!(
            e.to_string(),
            format!(
                "cannot write {}: RLE images must be 1 to 32767 pixels a side, not 40000x1",
                out.display()
            )
        );
        let e = FrameSink::new(Some(&dir), Format::Png, 1, &WriteOptions::default())
            .err()
            .expect("a folder");
        assert!(matches!(e.cause(), ImageError::IsFolder), "{e:?}");
        assert_eq!(
            e.to_string(),
            format!("cannot write {}: it is a folder", dir.display())
        );
        fs::remove_dir_all(&dir).ok();
    }

    /// Accepts `limit` bytes, then fails like a full disk.
    struct FullAfter {
        limit: usize,
        written: usize,
    }
    impl Write for FullAfter {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            if self.written + b.len() > self.limit {
                return Err(io::Error::new(io::ErrorKind::StorageFull, "disk full"));
            }
            self.written += b.len();
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn write_errors_are_reported_for_every_format() {
        let pic = gradient(40, 30);
        for f in [
            Format::Png,
            Format::Ppm,
            Format::Mtv,
            Format::Rle,
            Format::Exr,
        ] {
            let out = FullAfter {
                limit: 20,
                written: 0,
            };
            let e = write_to(out, f, &pic, &WriteOptions::default()).expect_err("must fail");
            assert!(e.is_io(), "{f:?}: {e:?}");
            assert!(e.to_string().contains("disk full"), "{f:?}: {e}");
        }
    }

    #[test]
    fn dev_full_is_an_error() {
        // Linux's /dev/full fails every write with ENOSPC.
        let Ok(f) = fs::OpenOptions::new().write(true).open("/dev/full") else {
            return;
        };
        let e = write_to(
            io::BufWriter::new(f),
            Format::Ppm,
            &gradient(4, 4),
            &WriteOptions::default(),
        )
        .expect_err("ENOSPC");
        assert!(matches!(&e, ImageError::Io(io) if io.kind() == io::ErrorKind::StorageFull));
        assert!(e.to_string().to_lowercase().contains("space"), "{e}");
    }

    #[test]
    fn frame_sink_rle_and_numbered() {
        let dir = scratch("sink");
        let a = gradient(5, 4);
        let mut b = gradient(5, 4);
        b.set(0, 0, [0.0; 4]);
        let rle = dir.join("anim.rle");
        let mut s =
            FrameSink::new(Some(&rle), Format::Rle, 2, &WriteOptions::default()).expect("sink");
        s.write_frame(0, &a).expect("frame 0");
        s.write_frame(1, &b).expect("frame 1");
        assert!(!rle.exists(), "RLE appears only when finished");
        s.finish().expect("finish");
        // The first image of the file is frame 0.
        let r = read_raster(&rle).expect("read");
        assert_eq!(r.get(0, 3, 0), f32::from(correct(a.get(0, 0)[0])) / 255.0);

        let png = dir.join("anim.png");
        let mut s =
            FrameSink::new(Some(&png), Format::Png, 2, &WriteOptions::default()).expect("sink");
        s.write_frame(0, &a).expect("frame 0");
        s.write_frame(1, &b).expect("frame 1");
        s.finish().expect("finish");
        assert!(dir.join("anim.0000.png").exists());
        assert!(dir.join("anim.0001.png").exists());
        fs::remove_dir_all(&dir).ok();
    }
}
