//! An interrupted frame (`Checkpoint`), and its file, from which `-c`
//! continues.
//!
//! The file holds everything `Renderer::render_frame_resumable` needs to
//! finish the frame exactly as an uninterrupted render would, plus a
//! fingerprint of the scene and settings so a different scene is refused,
//! and ends with a checksum of all before it, so a damaged file is too.

use std::path::{Path, PathBuf};

use super::{CheckpointError, Done, Frame, PixState, Pixel, RenderStats};
use crate::math::rgb;

/// The state of a frame in progress: enough to finish it later exactly as
/// an uninterrupted render would.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    pub frame: i32,
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<Pixel>,
    pub states: Vec<PixState>,
    /// 0 during the first pass, then the number of the refinement pass.
    pub round: u32,
    /// Pixels of the current refinement pass still to sample, in order.
    pub todo: Vec<u32>,
    pub stats: RenderStats,
}

impl Checkpoint {
    pub fn new(frame: i32, width: usize, height: usize) -> Checkpoint {
        Checkpoint {
            frame,
            width,
            height,
            pixels: black_pixels(width * height),
            states: vec![PixState::Todo; width * height],
            round: 0,
            todo: Vec::new(),
            stats: RenderStats::default(),
        }
    }

    /// Stores the pixels that were finished (`None`: not done).
    pub(super) fn absorb(&mut self, results: Vec<Option<Done>>) {
        for (i, p, st) in results.into_iter().flatten() {
            self.pixels[i] = p;
            self.states[i] = st;
        }
    }

    /// Share of the first pass done, for messages.
    pub fn progress(&self) -> f64 {
        let done = self.states.iter().filter(|s| **s != PixState::Todo).count();
        done as f64 / self.states.len().max(1) as f64
    }

    /// The frame as far as it is rendered (black where nothing is yet).
    pub fn partial_frame(&self) -> Frame {
        Frame {
            width: self.width,
            height: self.height,
            pixels: self.pixels.clone(),
            supersampled: self.states.iter().map(|s| *s == PixState::Super).collect(),
        }
    }
}

/// `n` default (black, transparent) pixels, from memory the system hands
/// over already zeroed: the pages are then first touched by the threads
/// that render into them, in parallel, rather than filled here on one
/// (and are offered for huge pages, so that they are touched in few
/// faults).
pub(crate) fn black_pixels(n: usize) -> Vec<Pixel> {
    const { assert!(std::mem::size_of::<Pixel>() == 4 * std::mem::size_of::<f64>()) };
    let Ok(layout) = std::alloc::Layout::array::<Pixel>(n) else {
        return vec![Pixel::default(); n];
    };
    if layout.size() == 0 {
        return Vec::new();
    }
    // SAFETY: a Pixel is four f64s (checked above), and all-zero bytes
    // are 0.0 in each, which is `Pixel::default()`; the allocation has
    // the layout of `n` pixels, as `from_raw_parts` requires, and is
    // checked for failure.
    unsafe {
        let p = std::alloc::alloc_zeroed(layout).cast::<Pixel>();
        if p.is_null() {
            std::alloc::handle_alloc_error(layout);
        }
        let pixels = Vec::from_raw_parts(p, n, n);
        crate::room::offer_huge_pages_for(&pixels);
        pixels
    }
}

/// `n` transparent black RGBA values, as `black_pixels` makes them: the
/// merge's frames, read into place by several threads.
pub(crate) fn black_rgba(n: usize) -> Vec<[f64; 4]> {
    let Ok(layout) = std::alloc::Layout::array::<[f64; 4]>(n) else {
        return vec![[0.0; 4]; n];
    };
    if layout.size() == 0 {
        return Vec::new();
    }
    // SAFETY: all-zero bytes are 0.0 in each f64; the allocation has the
    // layout of `n` arrays, as `from_raw_parts` requires, and is checked
    // for failure.
    unsafe {
        let p = std::alloc::alloc_zeroed(layout).cast::<[f64; 4]>();
        if p.is_null() {
            std::alloc::handle_alloc_error(layout);
        }
        let pixels = Vec::from_raw_parts(p, n, n);
        crate::room::offer_huge_pages_for(&pixels);
        pixels
    }
}

/// Version 2 added the checksum; version 3 made it and the fingerprint
/// the word-wise `ContentHash` (with the scene's text in the fingerprint
/// by its `text_hash`).
const MAGIC: &[u8; 16] = b"rayshade-resume\x03";

/// Bytes per pixel: four f64 channels, a u16 state, and at most one u32
/// entry in the list of pixels still to supersample.
const BYTES_PER_PIXEL: u64 = 4 * 8 + 2 + 4;

/// The largest resume file a frame of `width` x `height` can have: what
/// is read of one at most, so a huge file or a link to a device is refused
/// rather than read.
pub fn max_len(width: usize, height: usize) -> u64 {
    let header = (MAGIC.len() + 8 + 4 + 8 + 8 + 4 + 8 + 8) as u64;
    (width as u64)
        .saturating_mul(height as u64)
        .saturating_mul(BYTES_PER_PIXEL)
        .saturating_add(header)
}

/// Where the resume state for an output file is kept.
pub fn resume_path(output: &Path) -> PathBuf {
    let mut name = output
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".rayshade-resume");
    output.with_file_name(name)
}

/// A fast hash of a stream of bytes: 8-byte words in four independent
/// lanes, each word mixed in by a rotation, an exclusive or and one
/// multiply. Data hashed here is large (a scene's text, a tile of a
/// poster, a frame's resume state): a bytewise hash, or one lane waiting
/// on its multiplications, would cost a tenth of a second per hundred
/// megabytes. Each step is a bijection of a lane's state for a given
/// word, so a change of any one word always changes the hash.
#[derive(Clone, Copy)]
pub struct ContentHash {
    lanes: [u64; 4],
    /// Bytes not yet making a block of four words.
    tail: [u8; 32],
    filled: usize,
}

fn mix(hash: u64, word: u64) -> u64 {
    (hash.rotate_left(5) ^ word).wrapping_mul(0x517c_c1b7_2722_0a95)
}

impl Default for ContentHash {
    fn default() -> ContentHash {
        ContentHash::new()
    }
}

impl ContentHash {
    pub fn new() -> ContentHash {
        ContentHash {
            lanes: [
                0x243f_6a88_85a3_08d3,
                0x1319_8a2e_0370_7344,
                0xa409_3822_299f_31d0,
                0x082e_fa98_ec4e_6c89,
            ],
            tail: [0; 32],
            filled: 0,
        }
    }

    fn block(&mut self, block: &[u8]) {
        for (lane, word) in self.lanes.iter_mut().zip(block.chunks_exact(8)) {
            *lane = mix(*lane, u64::from_le_bytes(word.try_into().expect("8 bytes")));
        }
    }

    pub fn update(&mut self, mut bytes: &[u8]) {
        if self.filled > 0 {
            let take = (32 - self.filled).min(bytes.len());
            self.tail[self.filled..self.filled + take].copy_from_slice(&bytes[..take]);
            self.filled += take;
            bytes = &bytes[take..];
            if self.filled < 32 {
                return;
            }
            let tail = self.tail;
            self.block(&tail);
            self.filled = 0;
        }
        let mut blocks = bytes.chunks_exact(32);
        for b in &mut blocks {
            self.block(b);
        }
        let rest = blocks.remainder();
        self.tail[..rest.len()].copy_from_slice(rest);
        self.filled = rest.len();
    }

    pub fn finish(mut self) -> u64 {
        self.tail[self.filled..].fill(0);
        let tail = self.tail;
        self.block(&tail);
        // The length of the tail counts, so that trailing zeros do too.
        let mut hash = mix(0x9e37_79b9_7f4a_7c15, self.filled as u64);
        for lane in self.lanes {
            hash = mix(hash, lane);
        }
        hash
    }

    /// The hash of `bytes` alone.
    pub fn of(bytes: &[u8]) -> u64 {
        let mut h = ContentHash::new();
        h.update(bytes);
        h.finish()
    }
}

/// What a scene's text contributes to a resume file's fingerprint and a
/// tile's scene hash. Taken once, as the text is loaded
/// (`load::load_scene_owned`), so that the text need not be kept while
/// the scene renders.
pub fn text_hash(text: &str) -> u64 {
    ContentHash::of(text.as_bytes())
}

/// The hash of the pieces that decide the picture, each with its length
/// (so that `["a", "bc"]` and `["ab", "c"]` differ).
pub fn fingerprint(parts: &[&[u8]]) -> u64 {
    let mut h = ContentHash::new();
    for p in parts {
        h.update(&(p.len() as u64).to_le_bytes());
        h.update(p);
    }
    h.finish()
}

pub fn encode(ck: &Checkpoint, fingerprint: u64) -> Vec<u8> {
    let n = ck.width * ck.height;
    let mut out = Vec::with_capacity(64 + n * 34 + ck.todo.len() * 4);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&fingerprint.to_le_bytes());
    out.extend_from_slice(&ck.frame.to_le_bytes());
    out.extend_from_slice(&(ck.width as u64).to_le_bytes());
    out.extend_from_slice(&(ck.height as u64).to_le_bytes());
    out.extend_from_slice(&ck.round.to_le_bytes());
    for p in &ck.pixels {
        for v in [p.color.r, p.color.g, p.color.b, p.alpha] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    for s in &ck.states {
        let code: u16 = match s {
            PixState::Todo => 0,
            PixState::Super => 1,
            PixState::Single(slot) => 2 + *slot as u16,
        };
        out.extend_from_slice(&code.to_le_bytes());
    }
    out.extend_from_slice(&(ck.todo.len() as u64).to_le_bytes());
    for t in &ck.todo {
        out.extend_from_slice(&t.to_le_bytes());
    }
    let sum = ContentHash::of(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], CheckpointError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.b.len())
            .ok_or(CheckpointError::Truncated)?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u64(&mut self) -> Result<u64, CheckpointError> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn u32(&mut self) -> Result<u32, CheckpointError> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn f64(&mut self) -> Result<f64, CheckpointError> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
}

/// Decodes a resume file, checking it belongs to the same scene and
/// settings (`fingerprint`) and to a frame of `width` x `height`.
pub fn decode(
    bytes: &[u8],
    fingerprint: u64,
    width: usize,
    height: usize,
) -> Result<Checkpoint, CheckpointError> {
    if !bytes.starts_with(MAGIC) {
        return Err(CheckpointError::BadMagic);
    }
    let Some((body, sum)) = bytes.split_last_chunk::<8>() else {
        return Err(CheckpointError::Truncated);
    };
    if ContentHash::of(body) != u64::from_le_bytes(*sum) {
        return Err(CheckpointError::Checksum);
    }
    let mut r = Reader {
        b: body,
        at: MAGIC.len(),
    };
    if r.u64()? != fingerprint {
        return Err(CheckpointError::Fingerprint);
    }
    let frame = r.u32()? as i32;
    let (w, h) = (r.u64()? as usize, r.u64()? as usize);
    if (w, h) != (width, height) {
        return Err(CheckpointError::Size {
            found_width: w,
            found_height: h,
            width,
            height,
        });
    }
    let round = r.u32()?;
    let n = w * h;
    // Sizes are checked against the file before anything is allocated.
    if body.len() < r.at + n * 34 {
        return Err(CheckpointError::Truncated);
    }
    let mut pixels = Vec::with_capacity(n);
    for _ in 0..n {
        let (cr, cg, cb, a) = (r.f64()?, r.f64()?, r.f64()?, r.f64()?);
        pixels.push(Pixel {
            color: rgb(cr, cg, cb),
            alpha: a,
        });
    }
    let mut states = Vec::with_capacity(n);
    for _ in 0..n {
        let c = u16::from_le_bytes(r.take(2)?.try_into().expect("2 bytes"));
        states.push(match c {
            0 => PixState::Todo,
            1 => PixState::Super,
            s => PixState::Single(u8::try_from(s - 2).map_err(|_| CheckpointError::PixelState(s))?),
        });
    }
    let len = r.u64()? as usize;
    if len > n || body.len() < r.at + len * 4 {
        return Err(CheckpointError::Truncated);
    }
    let mut todo = Vec::with_capacity(len);
    for _ in 0..len {
        let t = r.u32()?;
        if t as usize >= n {
            return Err(CheckpointError::Corrupt);
        }
        todo.push(t);
    }
    Ok(Checkpoint {
        frame,
        width: w,
        height: h,
        pixels,
        states,
        round,
        todo,
        stats: Default::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_checkpoint_is_black_and_untouched() {
        let ck = Checkpoint::new(0, 7, 5);
        assert_eq!(ck.pixels.len(), 35);
        assert!(ck.pixels.iter().all(|p| *p == Pixel::default()));
        assert!(ck.states.iter().all(|s| *s == PixState::Todo));
        assert!(black_pixels(0).is_empty());
        assert!(black_rgba(3).iter().all(|p| *p == [0.0; 4]) && black_rgba(0).is_empty());
    }

    #[test]
    fn round_trip_and_refusals() {
        let mut ck = Checkpoint::new(3, 4, 2);
        ck.pixels[5].color = rgb(0.25, 0.5, 0.125);
        ck.pixels[5].alpha = 1.0;
        ck.states[5] = PixState::Single(7);
        ck.states[6] = PixState::Super;
        ck.round = 2;
        ck.todo = vec![1, 2];
        let bytes = encode(&ck, 42);
        assert!(bytes.len() as u64 <= max_len(4, 2));
        assert_eq!(decode(&bytes, 42, 4, 2).unwrap(), ck);
        // One flipped bit anywhere, pixel data included, is found.
        for at in [20, 60, 100, bytes.len() - 20] {
            let mut damaged = bytes.clone();
            damaged[at] ^= 4;
            let e = decode(&damaged, 42, 4, 2).unwrap_err();
            assert_eq!(e, CheckpointError::Checksum, "byte {at}");
            assert!(e.to_string().contains("damaged"), "byte {at}: {e}");
        }
        let e = decode(&bytes, 43, 4, 2).unwrap_err();
        assert_eq!(e, CheckpointError::Fingerprint, "another scene's file");
        assert!(e.to_string().contains("differ"), "{e}");
        assert_eq!(
            decode(&bytes, 42, 2, 4).unwrap_err(),
            CheckpointError::Size {
                found_width: 4,
                found_height: 2,
                width: 2,
                height: 4
            }
        );
        // A file cut short loses its checksum...
        assert_eq!(
            decode(&bytes[..bytes.len() - 3], 42, 4, 2).unwrap_err(),
            CheckpointError::Checksum
        );
        // ... and one cut short with a checksum made for what is left is
        // truncated, wherever it was cut.
        let body = &bytes[..bytes.len() - 8];
        for cut in [MAGIC.len() + 4, 60, body.len() - 6] {
            let mut short = body[..cut].to_vec();
            let sum = ContentHash::of(&short);
            short.extend_from_slice(&sum.to_le_bytes());
            assert_eq!(
                decode(&short, 42, 4, 2).unwrap_err(),
                CheckpointError::Truncated,
                "cut at {cut}"
            );
        }
        assert_eq!(
            decode(b"garbage", 42, 4, 2).unwrap_err(),
            CheckpointError::BadMagic
        );
    }

    #[test]
    fn resume_file_sits_beside_the_output() {
        assert_eq!(
            resume_path(Path::new("/a/b/out.png")),
            Path::new("/a/b/out.png.rayshade-resume")
        );
        assert_ne!(fingerprint(&[b"a", b"bc"]), fingerprint(&[b"ab", b"c"]));
    }

    #[test]
    fn the_content_hash_covers_every_byte_and_the_length() {
        let mut split = ContentHash::new();
        split.update(b"abc");
        split.update(b"defghijklm");
        assert_eq!(split.finish(), ContentHash::of(b"abcdefghijklm"));
        assert_ne!(ContentHash::of(b"abc"), ContentHash::of(b"abc\0"));
        assert_ne!(ContentHash::of(&[0; 8]), ContentHash::of(&[0; 16]));
        assert_ne!(ContentHash::of(&[0; 32]), ContentHash::of(&[]));
        // One changed byte anywhere in a long text changes the hash.
        let text: Vec<u8> = (0..1000u32).map(|i| (i * 7 % 251) as u8).collect();
        let whole = ContentHash::of(&text);
        for at in [0, 31, 32, 500, 999] {
            let mut other = text.clone();
            other[at] ^= 1;
            assert_ne!(ContentHash::of(&other), whole, "byte {at}");
        }
        assert_eq!(
            text_hash("sphere 1 0 0 0\n"),
            ContentHash::of(b"sphere 1 0 0 0\n")
        );
    }
}
