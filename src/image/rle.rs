//! Utah Raster Toolkit RLE images, the format rayshade wrote when built
//! with the toolkit.
//!
//! Layout (all 16-bit values little-endian): magic 0xCC52; x/y position and
//! x/y size; flags, colour count, bits per pixel, colour-map count and
//! log2 length; the background colour padded to an odd byte count (or one
//! filler byte); the colour map; the comments (16-bit length, NUL-separated
//! strings, padded to even); then two-byte instructions, scanlines from
//! the bottom of the picture up, ending with an EOF instruction. An
//! animation is several such images one after another.

use std::io::Write;
use std::time::{SystemTime, UNIX_EPOCH};

use super::quantize::{Quantizer, format_g};
use super::{ImageError, Picture, WriteOptions};

const MAGIC: [u8; 2] = [0x52, 0xCC];
const H_CLEARFIRST: u8 = 0x1;
const H_NO_BACKGROUND: u8 = 0x2;
const H_ALPHA: u8 = 0x4;
const H_COMMENT: u8 = 0x8;

const OP_SKIP_LINES: u8 = 1;
const OP_SET_COLOR: u8 = 2;
const OP_SKIP_PIXELS: u8 = 3;
const OP_BYTE_DATA: u8 = 5;
const OP_RUN_DATA: u8 = 6;
const OP_EOF: u8 = 7;
/// Flag in the opcode byte: the operand is the following 16-bit word.
const LONG: u8 = 0x40;
/// Channel number of the alpha channel in a SetColor instruction.
const ALPHA_CHANNEL: u8 = 255;

/// Sizes are stored in signed 16-bit fields by most readers.
pub(crate) const MAX_SIDE: usize = 32767;

/// Whether a picture of this size fits the format's 16-bit header fields
/// (callers check before rendering, the encoder again).
pub fn check_size(width: usize, height: usize) -> Result<(), ImageError> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(ImageError::RleSize { width, height });
    }
    Ok(())
}
/// Decoded images larger than this many samples are refused before any
/// allocation (a 16-byte header can claim 65535 x 65535 x 255 channels).
pub(crate) const MAX_SAMPLES: usize = 1 << 28;

/// Writes one or more frames to a single RLE stream, as rayshade does for
/// animations: each frame is a complete image (header, rows, EOF).
pub struct RleWriter<W: Write> {
    out: W,
    quant: Quantizer,
    alpha: bool,
    origin: (i32, i32),
    comments: Vec<String>,
    frames: usize,
}

impl<W: Write> RleWriter<W> {
    /// The header comments (gamma, command-line history) are fixed here, so
    /// every frame of an animation carries the same ones.
    pub fn new(out: W, opts: &WriteOptions) -> RleWriter<W> {
        RleWriter {
            out,
            quant: Quantizer::new(opts.gamma),
            alpha: opts.alpha,
            origin: opts.origin,
            comments: header_comments(opts, SystemTime::now()),
            frames: 0,
        }
    }

    /// Append one frame.
    pub fn write_frame(&mut self, pic: &Picture) -> Result<(), ImageError> {
        let bytes = self.encode(pic)?;
        self.out.write_all(&bytes)?;
        self.frames += 1;
        Ok(())
    }

    /// Number of frames written so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Flush and hand back the underlying writer.
    pub fn finish(mut self) -> Result<W, ImageError> {
        self.out.flush()?;
        Ok(self.out)
    }

    fn encode(&self, pic: &Picture) -> Result<Vec<u8>, ImageError> {
        check_size(pic.width, pic.height)?;
        let pos = |v: i32| i16::try_from(v).map_err(|_| ImageError::RlePosition(v));
        let mut buf = Vec::new();
        buf.extend_from_slice(&MAGIC);
        put16(&mut buf, pos(self.origin.0)? as u16);
        put16(&mut buf, pos(self.origin.1)? as u16);
        put16(&mut buf, pic.width as u16);
        put16(&mut buf, pic.height as u16);
        // Clear-to-background with a black background, as the toolkit's
        // default header that rayshade fills in.
        let mut flags = H_CLEARFIRST;
        if self.alpha {
            flags |= H_ALPHA;
        }
        if !self.comments.is_empty() {
            flags |= H_COMMENT;
        }
        buf.extend_from_slice(&[flags, 3, 8, 0, 8]);
        buf.extend_from_slice(&[0, 0, 0]); // background, 3 colours: already odd
        if !self.comments.is_empty() {
            let total: usize = self.comments.iter().map(|c| c.len() + 1).sum();
            put16(&mut buf, total as u16);
            for c in &self.comments {
                buf.extend_from_slice(c.as_bytes());
                buf.push(0);
            }
            if total % 2 == 1 {
                buf.push(0);
            }
        }

        let w = pic.width;
        let nchan = if self.alpha { 4 } else { 3 };
        // Channel planes of one row, alpha first because that is the order
        // the toolkit writes them in (channel 255, then 0, 1, 2).
        let mut planes = vec![vec![0u8; w]; nchan];
        let mut pending_lines = 0usize;
        for line in 0..pic.height {
            let row = pic.row(pic.height - 1 - line);
            for (x, px) in row.iter().enumerate() {
                let [r, g, b] = self.quant.rgb(px);
                let mut k = 0;
                if self.alpha {
                    planes[0][x] = self.quant.alpha(px[3]);
                    k = 1;
                }
                planes[k][x] = r;
                planes[k + 1][x] = g;
                planes[k + 2][x] = b;
            }
            let segments = foreground_segments(&planes, w);
            if !segments.is_empty() {
                if pending_lines > 0 {
                    put_op(&mut buf, OP_SKIP_LINES, pending_lines);
                    pending_lines = 0;
                }
                for (k, plane) in planes.iter().enumerate() {
                    let channel = if self.alpha {
                        if k == 0 { ALPHA_CHANNEL } else { (k - 1) as u8 }
                    } else {
                        k as u8
                    };
                    buf.extend_from_slice(&[OP_SET_COLOR, channel]);
                    let mut x = 0;
                    for &(start, end) in &segments {
                        if start > x {
                            put_op(&mut buf, OP_SKIP_PIXELS, start - x);
                        }
                        encode_span(&mut buf, &plane[start..end]);
                        x = end;
                    }
                }
            }
            pending_lines += 1;
        }
        buf.extend_from_slice(&[OP_EOF, 0]);
        Ok(buf)
    }
}

/// Spans of the row that are not background (all channels zero), with
/// gaps of one or two pixels absorbed: a skip costs as much as they do.
fn foreground_segments(planes: &[Vec<u8>], w: usize) -> Vec<(usize, usize)> {
    let is_bg = |x: usize| planes.iter().all(|p| p[x] == 0);
    let mut segs: Vec<(usize, usize)> = Vec::new();
    let mut x = 0;
    while x < w {
        if is_bg(x) {
            x += 1;
            continue;
        }
        let start = x;
        while x < w && !is_bg(x) {
            x += 1;
        }
        match segs.last_mut() {
            Some(last) if start - last.1 <= 2 => last.1 = x,
            _ => segs.push((start, x)),
        }
    }
    segs
}

/// Runs of four or more equal bytes become RunData, the rest ByteData.
fn encode_span(buf: &mut Vec<u8>, data: &[u8]) {
    let mut literal_start = 0;
    let mut i = 0;
    while i < data.len() {
        let mut j = i + 1;
        while j < data.len() && data[j] == data[i] {
            j += 1;
        }
        if j - i >= 4 {
            put_bytes(buf, &data[literal_start..i]);
            put_run(buf, j - i, data[i]);
            literal_start = j;
        }
        i = j;
    }
    put_bytes(buf, &data[literal_start..]);
}

fn put16(buf: &mut Vec<u8>, v: u16) {
    buf.extend_from_slice(&v.to_le_bytes());
}

/// A one-operand instruction, in the long form when the operand exceeds a byte.
fn put_op(buf: &mut Vec<u8>, op: u8, arg: usize) {
    debug_assert!(arg <= u16::MAX as usize);
    if arg > 255 {
        buf.extend_from_slice(&[op | LONG, 0]);
        put16(buf, arg as u16);
    } else {
        buf.extend_from_slice(&[op, arg as u8]);
    }
}

fn put_run(buf: &mut Vec<u8>, n: usize, value: u8) {
    put_op(buf, OP_RUN_DATA, n - 1);
    buf.extend_from_slice(&[value, 0]);
}

fn put_bytes(buf: &mut Vec<u8>, data: &[u8]) {
    for chunk in data.chunks(u16::MAX as usize) {
        put_op(buf, OP_BYTE_DATA, chunk.len() - 1);
        buf.extend_from_slice(chunk);
        if chunk.len() % 2 == 1 {
            buf.push(0);
        }
    }
}

/// The comments rayshade puts in its RLE header: the display gamma, then
/// the toolkit's history entry with the command line and the date.
pub(crate) fn header_comments(opts: &WriteOptions, now: SystemTime) -> Vec<String> {
    let exponent = Quantizer::new(opts.gamma).exponent();
    let mut v = vec![format!("display_gamma={}", format_g(1.0 / exponent))];
    if !opts.command_line.is_empty() {
        let mut h = String::from("HISTORY=");
        for arg in &opts.command_line {
            h.push_str(arg);
            h.push(' ');
        }
        h.push_str("on ");
        h.push_str(&ctime(now));
        h.push('\t');
        // Readers keep the comment block length in a signed 16-bit field.
        let room = 32000usize.saturating_sub(v[0].len() + 2);
        if h.len() > room {
            let mut cut = room;
            while !h.is_char_boundary(cut) {
                cut -= 1;
            }
            h.truncate(cut);
        }
        v.push(h);
    }
    v
}

/// C's ctime() layout, "Thu Nov 24 18:22:48 1986\n", in UTC (there is no
/// time-zone database here).
pub(crate) fn ctime(t: SystemTime) -> String {
    let secs = match t.duration_since(UNIX_EPOCH) {
        Ok(d) => d.as_secs() as i64,
        Err(e) => -(e.duration().as_secs() as i64),
    };
    let days = secs.div_euclid(86400);
    let tod = secs.rem_euclid(86400);
    let (year, month, day) = civil_from_days(days);
    const WDAY: [&str; 7] = ["Sun", "Mon", "Tue", "Wed", "Thu", "Fri", "Sat"];
    const MON: [&str; 12] = [
        "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
    ];
    // 1970-01-01 was a Thursday.
    let wday = WDAY[(days + 4).rem_euclid(7) as usize];
    format!(
        "{wday} {}{day:3} {:02}:{:02}:{:02} {year}\n",
        MON[(month - 1) as usize],
        tod / 3600,
        tod / 60 % 60,
        tod % 60
    )
}

/// Proleptic Gregorian date of a day count from 1970-01-01 (the usual
/// era-based conversion).
fn civil_from_days(z: i64) -> (i64, i64, i64) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// The first image of an RLE file, decoded.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RleImage {
    pub width: usize,
    pub height: usize,
    pub ncolors: usize,
    pub alpha: bool,
    pub origin: (i16, i16),
    pub comments: Vec<String>,
    /// Interleaved samples, colour channels then alpha; row 0 is the first
    /// scanline of the file (the bottom of the picture).
    pub data: Vec<u8>,
}

impl RleImage {
    pub fn channels(&self) -> usize {
        self.ncolors + usize::from(self.alpha)
    }
}

/// The decoder's name for its format in errors.
const FORMAT: &str = "RLE";

fn malformed(detail: String) -> ImageError {
    ImageError::Malformed {
        format: FORMAT.to_string(),
        detail,
    }
}

/// Byte cursor that reports truncation with the offset.
struct Input<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Input<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], ImageError> {
        if self.bytes.len() - self.pos < n {
            return Err(ImageError::Truncated {
                format: FORMAT.to_string(),
                detail: format!(
                    "file ends at byte {} while reading {what}",
                    self.bytes.len()
                ),
            });
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u8(&mut self, what: &str) -> Result<u8, ImageError> {
        Ok(self.take(1, what)?[0])
    }
    fn u16(&mut self, what: &str) -> Result<u16, ImageError> {
        let s = self.take(2, what)?;
        Ok(u16::from_le_bytes([s[0], s[1]]))
    }
    fn at_end(&self) -> bool {
        self.pos >= self.bytes.len()
    }
}

/// Decode the first image in `bytes` the way the toolkit's row reader
/// fills rayshade's texture buffer.
pub(crate) fn decode(bytes: &[u8]) -> Result<RleImage, ImageError> {
    let mut inp = Input { bytes, pos: 0 };
    let magic = inp.take(2, "the magic number")?;
    if magic != MAGIC {
        return Err(malformed(format!(
            "not a Utah RLE file (magic {:02x} {:02x}, expected 52 cc)",
            magic[0], magic[1]
        )));
    }
    let xpos = inp.u16("the header")? as i16;
    let ypos = inp.u16("the header")? as i16;
    let width = inp.u16("the header")? as usize;
    let height = inp.u16("the header")? as usize;
    let flags = inp.u8("the header")?;
    let ncolors = inp.u8("the header")? as usize;
    let pixelbits = inp.u8("the header")?;
    let ncmap = inp.u8("the header")? as usize;
    let cmaplen = inp.u8("the header")?;
    if pixelbits != 8 {
        return Err(ImageError::Unsupported {
            format: FORMAT.to_string(),
            detail: format!("{pixelbits} bits per pixel (only 8 is supported)"),
        });
    }
    if width == 0 || height == 0 {
        return Err(ImageError::Empty {
            format: FORMAT.to_string(),
            width,
            height,
        });
    }
    let alpha = flags & H_ALPHA != 0;
    let nchan = ncolors + usize::from(alpha);
    if nchan == 0 {
        return Err(malformed("no colour channels".to_string()));
    }
    let samples = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(nchan))
        .filter(|&n| n <= MAX_SAMPLES)
        .ok_or_else(|| ImageError::TooLarge {
            format: FORMAT.to_string(),
            width,
            height,
            channels: Some(nchan),
        })?;

    let mut bg = vec![0u8; ncolors];
    let has_bg = flags & H_NO_BACKGROUND == 0 && ncolors > 0;
    if has_bg {
        let b = inp.take(1 + (ncolors / 2) * 2, "the background colour")?;
        bg.copy_from_slice(&b[..ncolors]);
    } else {
        inp.take(1, "the header filler byte")?;
    }
    // Only a clear-to-background header asks for the stated colour; the
    // other modes start from zero (overlay would keep whatever was in the
    // frame buffer, which for a fresh texture is nothing).
    let fill = if flags & H_NO_BACKGROUND == 0 && flags & H_CLEARFIRST != 0 {
        bg
    } else {
        vec![0u8; ncolors]
    };
    if ncmap > 0 {
        // Rayshade uses the raw channel values and ignores any colour map.
        if cmaplen > 16 {
            return Err(malformed(format!(
                "colour map length 2^{cmaplen} is absurd"
            )));
        }
        inp.take(ncmap * (1usize << cmaplen) * 2, "the colour map")?;
    }
    let mut comments = Vec::new();
    if flags & H_COMMENT != 0 {
        let len = inp.u16("the comment length")? as usize;
        let block = inp.take((len + 1) & !1, "the comments")?;
        comments = block[..len]
            .split(|&b| b == 0)
            .filter(|s| !s.is_empty())
            .map(|s| String::from_utf8_lossy(s).into_owned())
            .collect();
    }

    let mut data = Vec::new();
    data.try_reserve_exact(samples)
        .map_err(|_| ImageError::OutOfMemory {
            format: FORMAT.to_string(),
            width,
            height,
        })?;
    for _ in 0..width * height {
        data.extend_from_slice(&fill);
        if alpha {
            data.push(0);
        }
    }

    // Destination slot of the current channel, None when the file talks
    // about a channel the header did not declare (its data is skipped).
    let slot = |c: u8| -> Option<usize> {
        if c == ALPHA_CHANNEL {
            alpha.then_some(ncolors)
        } else {
            ((c as usize) < ncolors).then_some(c as usize)
        }
    };
    let mut y = 0usize;
    let mut x = 0usize;
    let mut chan = slot(0);
    let put = |data: &mut Vec<u8>, chan: Option<usize>, x: usize, y: usize, v: u8| {
        if let Some(c) = chan
            && x < width
            && y < height
        {
            data[(y * width + x) * nchan + c] = v;
        }
    };
    // An image that simply stops (no EOF instruction) is what an interrupted
    // render leaves; the toolkit treats the missing rows as background.
    while !inp.at_end() {
        let at = inp.pos;
        let inst = inp.take(2, "an instruction")?;
        let (op, long, datum) = (inst[0] & !LONG, inst[0] & LONG != 0, inst[1]);
        let operand = |inp: &mut Input| -> Result<usize, ImageError> {
            if long {
                Ok(inp.u16("a long instruction")? as usize)
            } else {
                Ok(datum as usize)
            }
        };
        match op {
            OP_SKIP_LINES => {
                y = y.saturating_add(operand(&mut inp)?);
                x = 0;
                chan = slot(0);
            }
            OP_SET_COLOR => {
                chan = slot(datum);
                x = 0;
            }
            OP_SKIP_PIXELS => x = x.saturating_add(operand(&mut inp)?),
            OP_BYTE_DATA => {
                let n = operand(&mut inp)? + 1;
                let bytes = inp.take(n.div_ceil(2) * 2, "pixel data")?;
                for (i, &v) in bytes[..n].iter().enumerate() {
                    put(&mut data, chan, x + i, y, v);
                }
                x += n;
            }
            OP_RUN_DATA => {
                let n = operand(&mut inp)? + 1;
                let v = inp.u16("a run value")? as u8;
                for i in 0..n.min(width.saturating_sub(x)) {
                    put(&mut data, chan, x + i, y, v);
                }
                x += n;
            }
            OP_EOF => break,
            other => {
                return Err(malformed(format!(
                    "unknown RLE opcode {other} at byte {at}"
                )));
            }
        }
    }
    Ok(RleImage {
        width,
        height,
        ncolors,
        alpha,
        origin: (xpos, ypos),
        comments,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn header(w: u16, h: u16, flags: u8, ncolors: u8, bg: &[u8]) -> Vec<u8> {
        let mut v = MAGIC.to_vec();
        for n in [0u16, 0, w, h] {
            v.extend_from_slice(&n.to_le_bytes());
        }
        v.extend_from_slice(&[flags, ncolors, 8, 0, 8]);
        v.extend_from_slice(bg);
        v
    }

    #[test]
    fn ctime_layout() {
        // 2024-03-05 07:08:09 UTC was a Tuesday (epoch seconds 1709622489).
        let t = UNIX_EPOCH + Duration::from_secs(1_709_622_489);
        assert_eq!(ctime(t), "Tue Mar  5 07:08:09 2024\n");
        assert_eq!(ctime(UNIX_EPOCH), "Thu Jan  1 00:00:00 1970\n");
        // 2000-02-29 (leap day) 23:59:59 = 951868799, a Tuesday.
        let t = UNIX_EPOCH + Duration::from_secs(951_868_799);
        assert_eq!(ctime(t), "Tue Feb 29 23:59:59 2000\n");
    }

    #[test]
    fn header_comments_as_rayshade() {
        let opts = WriteOptions {
            gamma: 2.2,
            command_line: vec!["rayshade".into(), "-G".into(), "2.2".into(), "x.ray".into()],
            ..WriteOptions::default()
        };
        let c = header_comments(&opts, UNIX_EPOCH);
        assert_eq!(
            c,
            vec![
                "display_gamma=2.2".to_string(),
                "HISTORY=rayshade -G 2.2 x.ray on Thu Jan  1 00:00:00 1970\n\t".to_string()
            ]
        );
        let plain = header_comments(&WriteOptions::default(), UNIX_EPOCH);
        assert_eq!(plain, vec!["display_gamma=1".to_string()]);
    }

    #[test]
    fn writer_header_bytes() {
        // 2x1 black picture, no alpha, no history: the header is magic,
        // pos 0 0, size 2 1, flags CLEARFIRST|COMMENT, 3 colours, 8 bits,
        // no map (cmaplen 8), background 0 0 0, then "display_gamma=1\0"
        // (16 bytes, even), then only the EOF: black rows are skipped.
        let pic = Picture::new(2, 1).expect("pic");
        let mut w = RleWriter::new(Vec::new(), &WriteOptions::default());
        w.write_frame(&pic).expect("frame");
        let bytes = w.finish().expect("finish");
        let mut expect = header(2, 1, H_CLEARFIRST | H_COMMENT, 3, &[0, 0, 0]);
        expect.extend_from_slice(&16u16.to_le_bytes());
        expect.extend_from_slice(b"display_gamma=1\0");
        expect.extend_from_slice(&[OP_EOF, 0]);
        assert_eq!(bytes, expect);
    }

    #[test]
    fn writer_row_encoding() {
        // One row of 6 pixels, red channel only lit: 10 20 20 20 20 30.
        // Expected: SetColor 0, ByteData(1) [10], Run(4) 20, ByteData [30];
        // green/blue channels are zero across the lit span: a run of 6 zeros.
        let mut pic = Picture::new(6, 1).expect("pic");
        for (x, v) in [10u8, 20, 20, 20, 20, 30].iter().enumerate() {
            pic.set(x, 0, [f64::from(*v) / 255.0 + 1e-9, 0.0, 0.0, 0.0]);
        }
        let w = RleWriter {
            out: Vec::new(),
            quant: Quantizer::new(1.0),
            alpha: false,
            origin: (0, 0),
            comments: vec![],
            frames: 0,
        };
        let bytes = w.encode(&pic).expect("encode");
        let body = &bytes[header(6, 1, 0, 3, &[0, 0, 0]).len()..];
        #[rustfmt::skip]
        let expect = [
            OP_SET_COLOR, 0, OP_BYTE_DATA, 0, 10, 0, OP_RUN_DATA, 3, 20, 0, OP_BYTE_DATA, 0, 30, 0,
            OP_SET_COLOR, 1, OP_RUN_DATA, 5, 0, 0,
            OP_SET_COLOR, 2, OP_RUN_DATA, 5, 0, 0,
            OP_EOF, 0,
        ];
        assert_eq!(body, expect);
    }

    #[test]
    fn decode_hand_built_single_channel() {
        // 4x3 grey image, clear-to-background with background 9.
        // Row 0: skip 1 pixel, bytes [1 2 3] (odd count: one pad byte).
        // SkipLines 2 -> row 2: run of 4 x 7 (long form of the count).
        // Row 1 is never written and keeps the background.
        let mut f = header(4, 3, H_CLEARFIRST, 1, &[9]);
        f.extend_from_slice(&[
            OP_SET_COLOR,
            0,
            OP_SKIP_PIXELS,
            1,
            OP_BYTE_DATA,
            2,
            1,
            2,
            3,
            0,
        ]);
        f.extend_from_slice(&[OP_SKIP_LINES, 2]);
        f.extend_from_slice(&[OP_RUN_DATA | LONG, 0, 3, 0, 7, 0]);
        f.extend_from_slice(&[OP_EOF, 0]);
        let img = decode(&f).expect("decode");
        assert_eq!(
            (img.width, img.height, img.ncolors, img.alpha),
            (4, 3, 1, false)
        );
        assert_eq!(img.data, vec![9, 1, 2, 3, 9, 9, 9, 9, 7, 7, 7, 7]);
    }

    #[test]
    fn decode_alpha_and_no_background() {
        // 2x1 RGB + alpha, H_NO_BACKGROUND (one filler byte, start at 0).
        // Alpha is channel 255 and ends up last in each pixel.
        let mut f = header(2, 1, H_NO_BACKGROUND | H_ALPHA, 3, &[0]);
        f.extend_from_slice(&[OP_SET_COLOR, 255, OP_BYTE_DATA, 1, 200, 100]);
        f.extend_from_slice(&[OP_SET_COLOR, 0, OP_RUN_DATA, 1, 50, 0]);
        f.extend_from_slice(&[OP_SET_COLOR, 2, OP_SKIP_PIXELS, 1, OP_BYTE_DATA, 0, 60, 0]);
        f.extend_from_slice(&[OP_EOF, 0]);
        let img = decode(&f).expect("decode");
        assert_eq!(img.channels(), 4);
        assert_eq!(img.data, vec![50, 0, 0, 200, 50, 0, 60, 100]);
    }

    #[test]
    fn decode_skips_undeclared_channels_and_comments() {
        // 1 colour declared, data for channel 1 present (must be ignored),
        // overlay mode (bg given but not used), comments "a\0bc\0" (5, pad 1),
        // a 2-entry colour map of 1 channel (cmaplen 1: 4 bytes).
        let mut f = MAGIC.to_vec();
        for n in [3u16, 4, 3, 1] {
            f.extend_from_slice(&n.to_le_bytes());
        }
        f.extend_from_slice(&[H_COMMENT, 1, 8, 1, 1, 77]);
        f.extend_from_slice(&[0, 0, 255, 255]);
        f.extend_from_slice(&5u16.to_le_bytes());
        f.extend_from_slice(b"a\0bc\0\0");
        f.extend_from_slice(&[OP_SET_COLOR, 1, OP_BYTE_DATA, 2, 5, 5, 5, 0]);
        f.extend_from_slice(&[OP_SET_COLOR, 0, OP_SKIP_PIXELS, 2, OP_BYTE_DATA, 0, 4, 0]);
        // No EOF: the file just ends, which the toolkit accepts.
        let img = decode(&f).expect("decode");
        assert_eq!(img.origin, (3, 4));
        assert_eq!(img.comments, vec!["a".to_string(), "bc".to_string()]);
        assert_eq!(img.data, vec![0, 0, 4]);
    }

    #[test]
    fn decode_clips_data_past_the_row_end() {
        let mut f = header(2, 1, H_CLEARFIRST, 1, &[0]);
        f.extend_from_slice(&[
            OP_SET_COLOR,
            0,
            OP_BYTE_DATA,
            2,
            1,
            2,
            3,
            0,
            OP_RUN_DATA,
            9,
            8,
            0,
        ]);
        f.extend_from_slice(&[OP_EOF, 0]);
        assert_eq!(decode(&f).expect("decode").data, vec![1, 2]);
    }

    #[test]
    fn decode_errors() {
        let good = {
            let mut f = header(2, 2, H_CLEARFIRST, 1, &[0]);
            f.extend_from_slice(&[OP_SET_COLOR, 0, OP_BYTE_DATA, 1, 1, 2, OP_EOF, 0]);
            f
        };
        assert!(decode(&good).is_ok());
        let e = decode(&good[..good.len() - 5]).expect_err("cut inside data");
        assert!(
            matches!(&e, ImageError::Truncated { format, .. } if format == "RLE"),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "RLE: truncated: file ends at byte 19 while reading an instruction"
        );
        let e = decode(&good[..10]).expect_err("cut inside header");
        assert!(matches!(e, ImageError::Truncated { .. }), "{e:?}");
        assert!(!e.is_io() && !e.is_limit());
        let e = decode(b"P6\n1 1\n255\n\0\0\0").expect_err("magic");
        assert!(matches!(e, ImageError::Malformed { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            "RLE: not a Utah RLE file (magic 50 36, expected 52 cc)"
        );
        let mut bad_op = good.clone();
        let n = bad_op.len();
        bad_op[n - 2] = 0x0f;
        let e = decode(&bad_op).expect_err("opcode");
        assert!(matches!(e, ImageError::Malformed { .. }), "{e:?}");
        assert!(e.to_string().contains("opcode 15"), "{e}");
        // 65535 x 65535 x 255 channels from a 16-byte header: refused.
        let huge = header(65535, 65535, H_NO_BACKGROUND, 255, &[0]);
        let e = decode(&huge).expect_err("huge");
        assert!(
            matches!(
                e,
                ImageError::TooLarge {
                    width: 65535,
                    height: 65535,
                    channels: Some(255),
                    ..
                }
            ) && e.is_limit(),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "RLE: absurd size 65535x65535 with 255 channels (limit 268435456 samples)"
        );
        let zero = header(0, 5, H_NO_BACKGROUND, 3, &[0]);
        let e = decode(&zero).expect_err("empty");
        assert!(
            matches!(
                e,
                ImageError::Empty {
                    width: 0,
                    height: 5,
                    ..
                }
            ),
            "{e:?}"
        );
        assert_eq!(e.to_string(), "RLE: empty image (0x5)");
        let mut deep = header(1, 1, H_NO_BACKGROUND, 3, &[0]);
        deep[12] = 16;
        let e = decode(&deep).expect_err("16 bits");
        assert!(matches!(e, ImageError::Unsupported { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            "RLE: 16 bits per pixel (only 8 is supported)"
        );
    }

    #[test]
    fn sizes_beyond_the_header_are_a_limit() {
        let e = check_size(40000, 10).expect_err("too wide");
        assert!(
            matches!(
                e,
                ImageError::RleSize {
                    width: 40000,
                    height: 10
                }
            ) && e.is_limit()
        );
        assert_eq!(
            e.to_string(),
            "RLE images must be 1 to 32767 pixels a side, not 40000x10"
        );
        let opts = WriteOptions {
            origin: (40000, 0),
            ..WriteOptions::default()
        };
        let mut w = RleWriter::new(Vec::new(), &opts);
        let e = w
            .write_frame(&Picture::new(1, 1).unwrap())
            .expect_err("origin");
        assert!(matches!(e, ImageError::RlePosition(40000)), "{e:?}");
        assert_eq!(
            e.to_string(),
            "RLE image position 40000 does not fit 16 bits"
        );
    }

    #[test]
    fn round_trip_rgb_alpha_and_frames() {
        // A picture with black gaps (skips), runs and varied data.
        let (w, h) = (37, 5);
        let mut pic = Picture::new(w, h).expect("pic");
        for y in 0..h {
            for x in 0..w {
                // Black gaps of one pixel and of four (skipped) pixels.
                let lit = (x + y) % 7 != 0 && !(20..24).contains(&x);
                let v = ((x * 7 + y * 13) % 256) as f64 / 255.0;
                let a = ((x * 3) % 256) as f64 / 255.0;
                let g = if x > 25 { 0.5 } else { v };
                if lit {
                    pic.set(x, y, [v, g, 1.0 - v, a]);
                }
            }
        }
        let opts = WriteOptions {
            alpha: true,
            ..WriteOptions::default()
        };
        let mut wr = RleWriter::new(Vec::new(), &opts);
        wr.write_frame(&pic).expect("frame 1");
        wr.write_frame(&pic).expect("frame 2");
        assert_eq!(wr.frames(), 2);
        let bytes = wr.finish().expect("finish");
        let img = decode(&bytes).expect("decode");
        assert_eq!((img.width, img.height, img.channels()), (w, h, 4));
        let q = Quantizer::new(1.0);
        for y in 0..h {
            for x in 0..w {
                // RLE row 0 is the bottom row of the picture.
                let px = pic.get(x, h - 1 - y);
                let got = &img.data[(y * w + x) * 4..(y * w + x) * 4 + 4];
                assert_eq!(got, q.rgba(&px), "pixel {x},{y}");
            }
        }
        // The second frame is a complete image of its own.
        let first_len = bytes.len() / 2;
        assert_eq!(decode(&bytes[first_len..]).expect("frame 2"), img);
    }
}
