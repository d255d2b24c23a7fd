//! Tile files: one band of rows of a frame (`render::band`), as
//! `rayshade --tile I/N` writes it and `rayshade-merge` reads it.
//!
//! A tile file starts with a header of text lines, readable with `head`,
//! that says which scene, settings, frame and rows it holds; a line
//! `pixels N` ends it. Then come the band's N pixels as the renderer left
//! them (four little-endian f64 each: red, green, blue, alpha), one byte
//! per pixel for its state (1: supersampled, 2 + slot: one sample, in
//! that slot of the sample grid), and a checksum of all before it (8
//! bytes). The values are the renderer's own, so a merged frame is written
//! exactly as the whole frame's render would be, in any format and with
//! any gamma; with the states they are also a checkpoint of the frame's
//! render, from which the merge can continue its refinement (see
//! `render::band`).
//!
//! ```text
//! rayshade-tile 2
//! scene "scene.ray"
//! scene-hash 3f6c0b1d22a4e987
//! settings-hash 91b2c3d4e5f60718
//! command "rayshade" "--tile" "2/4" "-O" "out.png" "scene.ray"
//! folder "/home/me/scenes"
//! picture "out.png"
//! frames 0 1
//! frame 0
//! size 640 480
//! tile 2 4
//! rows 120 240
//! margin 16
//! settled 5
//! gamma 1
//! origin 0 0
//! alpha-toggles 0
//! samplemap 0
//! stats 76800 153600 ... (the counts of `RenderStats`, in `STATS` order)
//! pixels 76800
//! ```
//!
//! Strings are quoted, with `\\`, `\"`, `\n`, `\t`, `\r` and `\xHH` for
//! other control characters. A header that cannot be read is reported at
//! its line and column, as a scene's errors are.

use std::fmt::Write as _;
use std::io::{self, Read, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use thiserror::Error;

use crate::fileio::ReadError;
use crate::lang::diag::{Diagnostic, Location};
use crate::math::rgb;
use crate::render::band::Band;
use crate::render::checkpoint::ContentHash as Checksum;
use crate::render::settings::MAX_PIXELS;
use crate::render::{PixState, Pixel, RenderStats};

/// The first line of every tile file. Version 2: the scene hash is of
/// the text's `checkpoint::text_hash`, not of the text itself.
const MAGIC: &str = "rayshade-tile 2";

/// The header is read at most this far (command lines can be long).
pub const HEADER_LIMIT: u64 = 1 << 20;

/// Bytes per pixel after the header: four f64 and the state.
const BYTES_PER_PIXEL: u64 = 4 * 8 + 1;

/// The extension of tile files.
pub const EXTENSION: &str = "rstile";

/// Tile `index` (from 1) of `count` of each frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileSpec {
    pub index: usize,
    pub count: usize,
}

/// Why `--tile I/N` could not be read.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum TileSpecError {
    #[error("expected I/N (tile I of N, from 1), not `{0}`")]
    Syntax(String),
    #[error("tile {index} of {count} does not exist: tiles are numbered 1 to {count}")]
    Range { index: usize, count: usize },
}

impl TileSpec {
    /// Reads `I/N`.
    pub fn parse(text: &str) -> Result<TileSpec, TileSpecError> {
        let syntax = || TileSpecError::Syntax(text.to_string());
        let (i, n) = text.split_once('/').ok_or_else(syntax)?;
        let number = |s: &str| s.trim().parse::<usize>().map_err(|_| syntax());
        let (index, count) = (number(i)?, number(n)?);
        if index == 0 || index > count {
            return Err(TileSpecError::Range { index, count });
        }
        Ok(TileSpec { index, count })
    }

    /// The band this tile is of a frame `height` rows high.
    pub fn band(&self, height: usize, margin: usize) -> Band {
        Band::nth(height, self.index - 1, self.count, margin)
    }

    /// `2-of-4`, zero-padded to the width of the count, so that names sort.
    fn tag(&self) -> String {
        let digits = self.count.to_string().len();
        format!("tile-{:0digits$}-of-{}", self.index, self.count)
    }
}

/// The tile file of `spec` for the picture `frame_file` (a frame's own
/// file name): `anim.0003.png` gives `anim.0003.tile-2-of-4.rstile`.
pub fn tile_path(frame_file: &Path, spec: TileSpec) -> PathBuf {
    let stem = match (frame_file.file_stem(), frame_file.extension()) {
        (Some(stem), Some(_)) => stem.to_string_lossy().into_owned(),
        _ => frame_file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
    };
    frame_file.with_file_name(format!("{stem}.{}.{EXTENSION}", spec.tag()))
}

/// What a tile file says of itself: everything but its pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct TileInfo {
    /// The scene's file as it was named (`-` for standard input).
    pub scene: String,
    /// Of the scene's text and the contents of the files it read.
    pub scene_hash: u64,
    /// Of the render's settings.
    pub settings_hash: u64,
    /// The command that rendered the tile.
    pub command: Vec<String>,
    /// The folder it ran in (where the scene's relative names start).
    pub folder: String,
    /// The picture the tiles make (as `-O` named it; numbered per frame
    /// when the run has several).
    pub picture: String,
    /// The run's first frame and number of frames.
    pub first_frame: i32,
    pub frames: i32,
    pub frame: i32,
    pub width: usize,
    pub height: usize,
    pub tile: TileSpec,
    pub rows: Range<usize>,
    pub margin: usize,
    /// The refinement pass that found nothing left to refine in the rows
    /// exact then, if one did by the band's level (see `render::band`).
    pub settled: Option<u32>,
    pub gamma: f64,
    /// The picture's lower left corner on the screen (RLE's header).
    pub origin: (i32, i32),
    pub alpha_toggles: u32,
    pub samplemap: bool,
    /// The tile's work, margins included.
    pub stats: RenderStats,
}

impl TileInfo {
    pub fn band(&self) -> Band {
        Band {
            frame_height: self.height,
            rows: self.rows.clone(),
            margin: self.margin,
        }
    }

    /// Pixels in the file.
    pub fn pixel_count(&self) -> usize {
        self.width * self.rows.len()
    }

    /// "tile 2 of 4 of frame 0".
    pub fn describe(&self) -> String {
        format!(
            "tile {} of {} of frame {}",
            self.tile.index, self.tile.count, self.frame
        )
    }
}

/// A whole tile file.
#[derive(Clone, Debug, PartialEq)]
pub struct Tile {
    pub info: TileInfo,
    pub pixels: Vec<Pixel>,
    pub states: Vec<PixState>,
}

/// Why a tile file could not be read.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TileError {
    #[error("cannot read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: ReadError,
    },
    /// Its header is not a tile's (at a line and column).
    #[error("{0}")]
    Header(Box<Diagnostic>),
    /// Its pixels are not what the header announces.
    #[error("{name}: {problem}")]
    Data { name: String, problem: DataProblem },
}

/// What is wrong with the pixels after a tile's header.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum DataProblem {
    #[error("the file is cut short: {found} bytes of pixels where the header announces {expected}")]
    Truncated { expected: u64, found: u64 },
    #[error("{extra} bytes more than the header announces follow the pixels")]
    TooLong { extra: u64 },
    #[error("the file is damaged (its checksum does not match)")]
    Checksum,
    #[error("pixel {index}'s state is {value}, not 1 (supersampled) or 2 to 65 (a sample slot)")]
    State { index: usize, value: u8 },
}

/// The order of the counts on the `stats` line.
const STATS: [&str; 12] = [
    "eye_rays",
    "shadow_rays",
    "shadow_hits",
    "reflect_rays",
    "refract_rays",
    "hit_rays",
    "cache_hits",
    "cache_misses",
    "prim_tests",
    "prim_hits",
    "bv_tests",
    "supersampled",
];

fn stats_values(s: &RenderStats) -> [u64; 12] {
    let h = &s.shade;
    [
        h.eye_rays,
        h.shadow_rays,
        h.shadow_hits,
        h.reflect_rays,
        h.refract_rays,
        h.hit_rays,
        h.cache_hits,
        h.cache_misses,
        h.trace.prim_tests,
        h.trace.prim_hits,
        h.trace.bv_tests,
        s.supersampled,
    ]
}

fn stats_from(v: [u64; 12]) -> RenderStats {
    let mut s = RenderStats::default();
    let h = &mut s.shade;
    [
        h.eye_rays,
        h.shadow_rays,
        h.shadow_hits,
        h.reflect_rays,
        h.refract_rays,
        h.hit_rays,
        h.cache_hits,
        h.cache_misses,
        h.trace.prim_tests,
        h.trace.prim_hits,
        h.trace.bv_tests,
    ] = [
        v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10],
    ];
    s.supersampled = v[11];
    s
}

/// The checksum a tile file ends with, of all the bytes before it.
pub fn checksum(body: &[u8]) -> u64 {
    Checksum::of(body)
}

/// `s` quoted for the header.
fn quote(s: &str) -> String {
    let mut q = String::with_capacity(s.len() + 2);
    q.push('"');
    for c in s.chars() {
        match c {
            '"' => q.push_str("\\\""),
            '\\' => q.push_str("\\\\"),
            '\n' => q.push_str("\\n"),
            '\t' => q.push_str("\\t"),
            '\r' => q.push_str("\\r"),
            c if (c as u32) < 0x20 || c == '\u{7f}' => {
                let _ = write!(q, "\\x{:02x}", c as u32);
            }
            c => q.push(c),
        }
    }
    q.push('"');
    q
}

/// The header's text, `pixels N` line included.
fn header_text(info: &TileInfo) -> String {
    let mut h = String::new();
    let mut line = |key: &str, value: String| {
        h.push_str(key);
        if !value.is_empty() {
            h.push(' ');
            h.push_str(&value);
        }
        h.push('\n');
    };
    line(MAGIC, String::new());
    line("scene", quote(&info.scene));
    line("scene-hash", format!("{:016x}", info.scene_hash));
    line("settings-hash", format!("{:016x}", info.settings_hash));
    line(
        "command",
        info.command
            .iter()
            .map(|a| quote(a))
            .collect::<Vec<_>>()
            .join(" "),
    );
    line("folder", quote(&info.folder));
    line("picture", quote(&info.picture));
    line("frames", format!("{} {}", info.first_frame, info.frames));
    line("frame", info.frame.to_string());
    line("size", format!("{} {}", info.width, info.height));
    line("tile", format!("{} {}", info.tile.index, info.tile.count));
    line("rows", format!("{} {}", info.rows.start, info.rows.end));
    line("margin", info.margin.to_string());
    line(
        "settled",
        info.settled
            .map_or_else(|| "-".to_string(), |t| t.to_string()),
    );
    // Rust writes the shortest text that reads back as the same f64.
    line("gamma", info.gamma.to_string());
    line("origin", format!("{} {}", info.origin.0, info.origin.1));
    line("alpha-toggles", info.alpha_toggles.to_string());
    line("samplemap", u8::from(info.samplemap).to_string());
    line(
        "stats",
        stats_values(&info.stats)
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(" "),
    );
    line("pixels", info.pixel_count().to_string());
    h
}

/// Writes a tile file: the header, the pixels and flags, the checksum.
pub fn write_tile(
    out: &mut dyn Write,
    info: &TileInfo,
    pixels: &[Pixel],
    states: &[PixState],
) -> io::Result<()> {
    debug_assert_eq!(pixels.len(), info.pixel_count());
    debug_assert_eq!(states.len(), pixels.len());
    let mut sum = Checksum::new();
    let mut put = |out: &mut dyn Write, bytes: &[u8]| {
        sum.update(bytes);
        out.write_all(bytes)
    };
    put(out, header_text(info).as_bytes())?;
    // In pieces: a tile of a poster is gigabytes.
    let mut buf = Vec::with_capacity(1 << 16);
    for run in pixels.chunks(2048) {
        buf.clear();
        for p in run {
            for v in [p.color.r, p.color.g, p.color.b, p.alpha] {
                buf.extend_from_slice(&v.to_le_bytes());
            }
        }
        put(out, &buf)?;
    }
    for run in states.chunks(1 << 16) {
        buf.clear();
        buf.extend(run.iter().map(|&s| state_byte(s)));
        put(out, &buf)?;
    }
    out.write_all(&sum.finish().to_le_bytes())
}

/// A pixel's state as a tile stores it; a tile has no pixel left to do.
fn state_byte(s: PixState) -> u8 {
    match s {
        PixState::Todo => 0,
        PixState::Super => 1,
        PixState::Single(slot) => 2u8.saturating_add(slot),
    }
}

/// The state a tile's byte stands for (see `read_pixels`).
pub fn pixel_state(byte: u8) -> PixState {
    match byte {
        1 => PixState::Super,
        b => PixState::Single(b.saturating_sub(2)),
    }
}

/// The largest state byte: slot 63 of an 8 x 8 grid.
const LAST_STATE: u8 = 2 + 63;

/// The header of the tile file `path`, and its length in bytes; the file's
/// size is checked against it, the pixels are not read.
pub fn read_info(path: &Path) -> Result<(TileInfo, usize), TileError> {
    let read_error = |source: ReadError| TileError::Read {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(|e| read_error(e.into()))?;
    let len = file.metadata().map_err(|e| read_error(e.into()))?.len();
    let mut head = Vec::new();
    file.take(HEADER_LIMIT)
        .read_to_end(&mut head)
        .map_err(|e| read_error(e.into()))?;
    let name = path.display().to_string();
    let (info, header_len) = parse_header(&name, &head)?;
    check_length(&name, &info, header_len, len)?;
    Ok((info, header_len))
}

/// The bytes a tile file has after a header of `header_len` bytes.
fn data_len(info: &TileInfo) -> u64 {
    (info.pixel_count() as u64)
        .saturating_mul(BYTES_PER_PIXEL)
        .saturating_add(8)
}

fn check_length(name: &str, info: &TileInfo, header_len: usize, len: u64) -> Result<(), TileError> {
    let expected = data_len(info);
    let found = len.saturating_sub(header_len as u64);
    let problem = if found < expected {
        DataProblem::Truncated { expected, found }
    } else if found > expected {
        DataProblem::TooLong {
            extra: found - expected,
        }
    } else {
        return Ok(());
    };
    Err(TileError::Data {
        name: name.to_string(),
        problem,
    })
}

/// Reads the pixels of the tile file `path`, whose header `read_info`
/// gave, into `pixels` (RGBA) and `states` (the tile's rows of its frame;
/// 1 is supersampled, 2 + slot one sample, see `pixel_state`). The file
/// is read in pieces, straight into place.
pub fn read_pixels(
    path: &Path,
    info: &TileInfo,
    header_len: usize,
    pixels: &mut [[f64; 4]],
    states: &mut [u8],
) -> Result<(), TileError> {
    let io = |e: io::Error| TileError::Read {
        path: path.to_path_buf(),
        source: e.into(),
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let name = path.display().to_string();
    check_length(&name, info, header_len, file.metadata().map_err(io)?.len())?;
    let mut header = vec![0; header_len];
    file.read_exact(&mut header).map_err(io)?;
    let mut sum = Checksum::new();
    sum.update(&header);
    read_data(&name, &mut file, sum, pixels, states, &io)
}

/// The bytes of RGBA values, to be read into (see `read_data`).
fn bytes_of(values: &mut [[f64; 4]]) -> &mut [u8] {
    // SAFETY: `[f64; 4]` is 32 bytes without padding, every byte is a
    // valid u8 and every 8 bytes a valid f64, and the view borrows
    // `values` mutably for as long as it lives.
    unsafe { std::slice::from_raw_parts_mut(values.as_mut_ptr().cast::<u8>(), values.len() * 32) }
}

/// Reads the pixels and states after the header from `input` in pieces,
/// checking the checksum (`sum` has had the header); a bad state is told
/// only once the checksum says that the file is not merely damaged.
fn read_data(
    name: &str,
    input: &mut dyn Read,
    mut sum: Checksum,
    pixels: &mut [[f64; 4]],
    states: &mut [u8],
    io: &dyn Fn(io::Error) -> TileError,
) -> Result<(), TileError> {
    const RUN: usize = 1 << 15;
    for run in pixels.chunks_mut(RUN) {
        // The file's little-endian f64s are read straight into the values
        // (and turned round on a big-endian machine).
        let bytes = bytes_of(run);
        input.read_exact(bytes).map_err(io)?;
        sum.update(bytes);
        if cfg!(target_endian = "big") {
            for v in run.iter_mut().flatten() {
                *v = f64::from_bits(u64::from_le(v.to_bits()));
            }
        }
    }
    input.read_exact(states).map_err(io)?;
    sum.update(states);
    let bad_state = states
        .iter()
        .position(|&b| !(1..=LAST_STATE).contains(&b))
        .map(|index| DataProblem::State {
            index,
            value: states[index],
        });
    let mut stored = [0u8; 8];
    input.read_exact(&mut stored).map_err(io)?;
    let problem = |problem| TileError::Data {
        name: name.to_string(),
        problem,
    };
    if sum.finish() != u64::from_le_bytes(stored) {
        return Err(problem(DataProblem::Checksum));
    }
    match bad_state {
        Some(p) => Err(problem(p)),
        None => Ok(()),
    }
}

/// Reads a whole tile file from its bytes; `name` is what messages call it.
pub fn decode(name: &str, bytes: &[u8]) -> Result<Tile, TileError> {
    let (info, header_len) = parse_header(name, bytes)?;
    check_length(name, &info, header_len, bytes.len() as u64)?;
    let n = info.pixel_count();
    let mut rgba = vec![[0.0; 4]; n];
    let mut state_bytes = vec![0u8; n];
    let mut sum = Checksum::new();
    sum.update(&bytes[..header_len]);
    // The length was checked: reading from memory cannot fail.
    let io = |e: io::Error| TileError::Read {
        path: PathBuf::from(name),
        source: e.into(),
    };
    read_data(
        name,
        &mut &bytes[header_len..],
        sum,
        &mut rgba,
        &mut state_bytes,
        &io,
    )?;
    let pixels = rgba
        .into_iter()
        .map(|[r, g, b, a]| Pixel {
            color: rgb(r, g, b),
            alpha: a,
        })
        .collect();
    Ok(Tile {
        info,
        pixels,
        states: state_bytes.into_iter().map(pixel_state).collect(),
    })
}

/// One word of a header line, where it is (in characters, from 1).
struct Word {
    text: String,
    col: u32,
    len: u32,
    quoted: bool,
}

/// A header line being read: its place, for messages.
struct Line<'h> {
    name: &'h str,
    number: u32,
    text: String,
}

impl Line<'_> {
    fn error(&self, message: impl Into<String>, col: u32, len: u32) -> TileError {
        TileError::Header(Box::new(Diagnostic::error(
            message,
            Some(Location {
                file: Arc::from(self.name),
                line: self.number,
                col,
                len,
                text: Some(Arc::from(self.text.as_str())),
            }),
        )))
    }

    fn at(&self, word: &Word, message: impl Into<String>) -> TileError {
        self.error(message, word.col, word.len)
    }

    /// The line's words: bare ones end at a space, quoted ones at their
    /// closing quote.
    fn words(&self) -> Result<Vec<Word>, TileError> {
        let mut words = Vec::new();
        let mut chars = self.text.chars().peekable();
        let mut col = 0u32;
        while let Some(&c) = chars.peek() {
            if c == ' ' {
                chars.next();
                col += 1;
                continue;
            }
            let start = col + 1;
            let mut text = String::new();
            let quoted = c == '"';
            if quoted {
                chars.next();
                col += 1;
                loop {
                    let Some(c) = chars.next() else {
                        return Err(self.error("a string without its closing quote", start, 1));
                    };
                    col += 1;
                    match c {
                        '"' => break,
                        '\\' => {
                            let escape = chars.next();
                            col += 1;
                            text.push(match escape {
                                Some('\\') => '\\',
                                Some('"') => '"',
                                Some('n') => '\n',
                                Some('t') => '\t',
                                Some('r') => '\r',
                                Some('x') => {
                                    let hex: String = chars.by_ref().take(2).collect();
                                    col += hex.chars().count() as u32;
                                    match u8::from_str_radix(&hex, 16) {
                                        Ok(b) if hex.len() == 2 && b < 0x80 => b as char,
                                        _ => {
                                            return Err(self.error(
                                                "`\\x` takes two hexadecimal digits, 00 to 7f",
                                                col - 3,
                                                4,
                                            ));
                                        }
                                    }
                                }
                                _ => {
                                    return Err(self.error("an unknown escape", col - 1, 2));
                                }
                            });
                        }
                        c => text.push(c),
                    }
                }
            } else {
                while let Some(&c) = chars.peek() {
                    if c == ' ' {
                        break;
                    }
                    text.push(c);
                    chars.next();
                    col += 1;
                }
            }
            words.push(Word {
                text,
                col: start,
                len: col + 1 - start,
                quoted,
            });
        }
        Ok(words)
    }
}

/// The values of one header field: its words after the key.
struct Field<'h> {
    line: Line<'h>,
    words: Vec<Word>,
}

impl Field<'_> {
    /// Exactly `n` values, said as `what` in the message.
    fn values(&self, n: usize, what: &str) -> Result<&[Word], TileError> {
        let values = &self.words[1..];
        if values.len() == n {
            return Ok(values);
        }
        let key = &self.words[0];
        let (col, len) = match (values.get(n), self.words.last()) {
            (Some(extra), _) => (extra.col, extra.len),
            // Where the missing value would go.
            (None, Some(last)) => (last.col + last.len + 1, 1),
            (None, None) => (1, 1),
        };
        Err(self
            .line
            .error(format!("`{}` takes {what}", key.text), col, len))
    }

    fn number<T: std::str::FromStr>(&self, word: &Word, what: &str) -> Result<T, TileError> {
        if word.quoted {
            return Err(self
                .line
                .at(word, format!("expected {what}, found a string")));
        }
        word.text.parse().map_err(|_| {
            self.line
                .at(word, format!("expected {what}, found `{}`", word.text))
        })
    }

    fn one<T: std::str::FromStr>(&self, what: &str) -> Result<T, TileError> {
        let v = self.values(1, what)?;
        self.number(&v[0], what)
    }

    fn two<T: std::str::FromStr>(&self, what: &str) -> Result<(T, T), TileError> {
        let v = self.values(2, &format!("two numbers ({what})"))?;
        Ok((self.number(&v[0], what)?, self.number(&v[1], what)?))
    }

    fn string(&self) -> Result<String, TileError> {
        let v = self.values(1, "one quoted string")?;
        self.strings_of(v).map(|mut s| s.remove(0))
    }

    fn strings(&self) -> Result<Vec<String>, TileError> {
        self.strings_of(&self.words[1..])
    }

    fn strings_of(&self, words: &[Word]) -> Result<Vec<String>, TileError> {
        words
            .iter()
            .map(|w| {
                if w.quoted {
                    Ok(w.text.clone())
                } else {
                    Err(self.line.at(w, "expected a quoted string"))
                }
            })
            .collect()
    }

    /// A pass number, or `-` for none.
    fn settled(&self) -> Result<Option<u32>, TileError> {
        let v = self.values(1, "a pass number or `-`")?;
        if v[0].text == "-" && !v[0].quoted {
            return Ok(None);
        }
        self.number(&v[0], "a pass number or `-`").map(Some)
    }

    fn hash(&self) -> Result<u64, TileError> {
        let v = self.values(1, "a hash of 16 hexadecimal digits")?;
        let w = &v[0];
        match u64::from_str_radix(&w.text, 16) {
            Ok(h) if w.text.len() == 16 && !w.quoted => Ok(h),
            _ => Err(self.line.at(w, "expected a hash of 16 hexadecimal digits")),
        }
    }
}

const FIELDS: [&str; 19] = [
    "scene",
    "scene-hash",
    "settings-hash",
    "command",
    "folder",
    "picture",
    "frames",
    "frame",
    "size",
    "tile",
    "rows",
    "margin",
    "settled",
    "gamma",
    "origin",
    "alpha-toggles",
    "samplemap",
    "stats",
    "pixels",
];

/// Reads the header at the start of `bytes`; returns it and its length.
fn parse_header(name: &str, bytes: &[u8]) -> Result<(TileInfo, usize), TileError> {
    let mut fields: Vec<Option<Field>> = (0..FIELDS.len()).map(|_| None).collect();
    let mut at = 0;
    let mut number = 0u32;
    let header_end = loop {
        number += 1;
        let rest = &bytes[at..];
        let Some(end) = rest.iter().position(|&b| b == b'\n') else {
            let line = Line {
                name,
                number,
                text: String::from_utf8_lossy(&rest[..rest.len().min(200)]).into_owned(),
            };
            let message = if number == 1 {
                "not a tile file: it has no header line"
            } else {
                "the header ends without its `pixels` line"
            };
            return Err(line.error(message, 0, 1));
        };
        let raw = &rest[..end];
        at += end + 1;
        let line = Line {
            name,
            number,
            text: String::from_utf8_lossy(raw).into_owned(),
        };
        if std::str::from_utf8(raw).is_err() {
            return Err(line.error("the header is not text", 0, 1));
        }
        if number == 1 {
            if line.text != MAGIC {
                return Err(line.error(
                    format!("not a tile file (it does not start with `{MAGIC}`)"),
                    1,
                    line.text.chars().count().clamp(1, 20) as u32,
                ));
            }
            continue;
        }
        let words = line.words()?;
        let Some(key) = words.first() else {
            return Err(line.error("an empty line in the header", 0, 1));
        };
        let Some(slot) = FIELDS.iter().position(|f| *f == key.text) else {
            return Err(line.at(key, format!("unknown field `{}`", key.text)));
        };
        if fields[slot].is_some() {
            return Err(line.at(key, format!("`{}` is given twice", key.text)));
        }
        let last = key.text == "pixels";
        fields[slot] = Some(Field { line, words });
        if last {
            break at;
        }
    };
    let get = |key: &str| -> Result<&Field, TileError> {
        let slot = FIELDS
            .iter()
            .position(|f| *f == key)
            .expect("a known field");
        fields[slot].as_ref().ok_or_else(|| {
            let pixels = fields[FIELDS.len() - 1]
                .as_ref()
                .expect("the last line read");
            pixels
                .line
                .error(format!("the header has no `{key}` line"), 0, 1)
        })
    };
    let (first_frame, frames) =
        get("frames")?.two::<i32>("the first frame and the number of frames")?;
    let frame_field = get("frame")?;
    let frame: i32 = frame_field.one("a frame number")?;
    let size = get("size")?;
    let (width, height) = size.two::<usize>("the frame's width and height")?;
    let tile_field = get("tile")?;
    let (index, count) = tile_field.two::<usize>("the tile and the number of tiles")?;
    let rows_field = get("rows")?;
    let (start, end) = rows_field.two::<usize>("the first row and the row after the last")?;
    let stats_field = get("stats")?;
    let counts = stats_field.values(STATS.len(), &format!("{} counts", STATS.len()))?;
    let mut stats = [0u64; 12];
    for (s, w) in stats.iter_mut().zip(counts) {
        *s = stats_field.number(w, "a count")?;
    }
    let pixels_field = get("pixels")?;
    let pixel_count: u64 = pixels_field.one("the number of pixels")?;
    let first_value = |f: &Field| f.words.get(1).map_or((0, 1), |w| (w.col, w.len));
    // What the numbers must agree on.
    let whole = |f: &Field, message: String| {
        let (col, _) = first_value(f);
        let len = f.line.text.chars().count() as u32 + 1 - col.max(1);
        f.line.error(message, col, len)
    };
    if width == 0 || height == 0 {
        return Err(whole(
            size,
            format!("a frame of {width} x {height} pixels is empty"),
        ));
    }
    if (width as u128 * height as u128) > MAX_PIXELS as u128 {
        return Err(whole(
            size,
            format!(
                "a frame of {width} x {height} pixels is larger than rayshade renders ({MAX_PIXELS} pixels)"
            ),
        ));
    }
    if !(1..=count).contains(&index) {
        return Err(whole(
            tile_field,
            format!("tile {index} of {count} does not exist: tiles are numbered 1 to {count}"),
        ));
    }
    if frames < 1 || frame < first_frame || frame as i64 >= first_frame as i64 + frames as i64 {
        return Err(whole(
            frame_field,
            format!(
                "frame {frame} is not among the run's frames ({first_frame} and the {} after it)",
                frames.max(1) - 1
            ),
        ));
    }
    let band = Band::nth(height, index - 1, count, 0);
    if (start..end) != band.rows {
        return Err(whole(
            rows_field,
            format!(
                "tile {index} of {count} of a frame {height} rows high holds rows {} to {}, not {start} to {end}",
                band.rows.start, band.rows.end
            ),
        ));
    }
    if pixel_count != (width as u64).saturating_mul(band.rows.len() as u64) {
        return Err(whole(
            pixels_field,
            format!(
                "rows {start} to {end} of a frame {width} pixels wide have {} pixels, not {pixel_count}",
                width as u64 * band.rows.len() as u64
            ),
        ));
    }
    let samplemap_field = get("samplemap")?;
    let samplemap = match samplemap_field.one::<u8>("0 or 1")? {
        0 => false,
        1 => true,
        _ => {
            let w = &samplemap_field.words[1];
            return Err(samplemap_field.line.at(w, "expected 0 or 1"));
        }
    };
    let gamma_field = get("gamma")?;
    let gamma: f64 = gamma_field.one("a number")?;
    if !gamma.is_finite() {
        return Err(whole(
            gamma_field,
            "the gamma must be a finite number".into(),
        ));
    }
    let info = TileInfo {
        scene: get("scene")?.string()?,
        scene_hash: get("scene-hash")?.hash()?,
        settings_hash: get("settings-hash")?.hash()?,
        command: get("command")?.strings()?,
        folder: get("folder")?.string()?,
        picture: get("picture")?.string()?,
        first_frame,
        frames,
        frame,
        width,
        height,
        tile: TileSpec { index, count },
        rows: band.rows,
        margin: get("margin")?.one("a number of rows")?,
        settled: get("settled")?.settled()?,
        gamma,
        origin: get("origin")?.two("the picture's lower left corner")?,
        alpha_toggles: get("alpha-toggles")?.one("a count")?,
        samplemap,
        stats: stats_from(stats),
    };
    Ok((info, header_end))
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn sample_info() -> TileInfo {
        TileInfo {
            scene: "a \"b\"\\c\n.ray".into(),
            scene_hash: 0x0123_4567_89ab_cdef,
            settings_hash: 42,
            command: vec![
                "rayshade".into(),
                "--tile".into(),
                "2/3".into(),
                "x y".into(),
            ],
            folder: "/home/me".into(),
            picture: "out/anim.png".into(),
            first_frame: 2,
            frames: 3,
            frame: 4,
            width: 3,
            height: 7,
            tile: TileSpec { index: 2, count: 3 },
            rows: 2..4,
            margin: 16,
            settled: Some(5),
            gamma: 2.2,
            origin: (0, -3),
            alpha_toggles: 1,
            samplemap: true,
            stats: stats_from([1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]),
        }
    }

    fn sample_tile() -> (TileInfo, Vec<Pixel>, Vec<PixState>) {
        let info = sample_info();
        let pixels: Vec<Pixel> = (0..6)
            .map(|i| Pixel {
                color: rgb(i as f64 / 7.0, f64::NAN, -0.0),
                alpha: 1.0 / (i as f64 + 1.0),
            })
            .collect();
        let flags = vec![
            PixState::Super,
            PixState::Single(0),
            PixState::Single(8),
            PixState::Super,
            PixState::Super,
            PixState::Single(63),
        ];
        (info, pixels, flags)
    }

    fn encode(info: &TileInfo, pixels: &[Pixel], flags: &[PixState]) -> Vec<u8> {
        let mut out = Vec::new();
        write_tile(&mut out, info, pixels, flags).unwrap();
        out
    }

    fn header_error(bytes: &[u8]) -> String {
        match decode("t.rstile", bytes) {
            Err(TileError::Header(d)) => d.to_string(),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_tile_reads_back_bit_for_bit() {
        let (info, pixels, flags) = sample_tile();
        let bytes = encode(&info, &pixels, &flags);
        let tile = decode("t.rstile", &bytes).unwrap();
        assert_eq!(tile.info, info);
        assert_eq!(tile.states, flags);
        let bits = |p: &[Pixel]| -> Vec<u64> {
            p.iter()
                .flat_map(|p| [p.color.r, p.color.g, p.color.b, p.alpha].map(f64::to_bits))
                .collect()
        };
        assert_eq!(bits(&tile.pixels), bits(&pixels), "NaN and -0 too");
        let text = String::from_utf8_lossy(&bytes);
        assert!(text.starts_with("rayshade-tile 2\nscene \"a \\\"b\\\"\\\\c\\n.ray\"\n"));
        assert!(text.contains("\ngamma 2.2\n") && text.contains("\npixels 6\n"));
    }

    #[test]
    fn damage_anywhere_is_found() {
        let (info, pixels, flags) = sample_tile();
        let bytes = encode(&info, &pixels, &flags);
        let header_len = header_text(&info).len();
        for at in [header_len, header_len + 100, bytes.len() - 3] {
            let mut bad = bytes.clone();
            bad[at] ^= 0x10;
            let e = decode("t.rstile", &bad).unwrap_err();
            assert!(
                matches!(
                    &e,
                    TileError::Data {
                        problem: DataProblem::Checksum,
                        ..
                    }
                ),
                "{at}: {e:?}"
            );
            assert_eq!(
                e.to_string(),
                "t.rstile: the file is damaged (its checksum does not match)"
            );
        }
        let e = decode("t.rstile", &bytes[..bytes.len() - 1]).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "t.rstile: the file is cut short: {} bytes of pixels where the header announces {}",
                6 * 33 + 7,
                6 * 33 + 8
            )
        );
        let mut long = bytes.clone();
        long.push(0);
        assert!(
            decode("t.rstile", &long)
                .unwrap_err()
                .to_string()
                .contains("1 bytes more")
        );
    }

    #[test]
    fn a_bad_header_is_shown_at_its_line_and_column() {
        let (info, pixels, flags) = sample_tile();
        let good = String::from_utf8_lossy(&encode(&info, &pixels, &flags)).into_owned();
        let swap = |from: &str, to: &str| good.replacen(from, to, 1).into_bytes();
        let e = header_error(&swap("\nmargin 16\n", "\nmargin sixteen\n"));
        assert!(
            e.starts_with("t.rstile:13:8: error: expected a number of rows, found `sixteen`"),
            "{e}"
        );
        assert!(
            e.ends_with("   13 | margin sixteen\n      |        ^^^^^^^"),
            "{e}"
        );
        let e = header_error(&swap("\nrows 2 4\n", "\nrows 2 5\n"));
        assert!(
            e.contains(
                ":12:6: error: tile 2 of 3 of a frame 7 rows high holds rows 2 to 4, not 2 to 5"
            ),
            "{e}"
        );
        let e = header_error(&swap("\nframe 4\n", "\nframe 5\n"));
        assert!(
            e.contains("frame 5 is not among the run's frames (2 and the 2 after it)"),
            "{e}"
        );
        let e = header_error(&swap("\nsize 3 7\n", "\nsize 18446744073709551615 7\n"));
        assert!(
            e.contains(":10:6: error: a frame of 18446744073709551615 x 7 pixels is larger than rayshade renders"),
            "{e}"
        );
        let e = header_error(&swap("\nsize 3 7\n", "\nsize 3\n"));
        assert!(e.contains(":10:8: error: `size` takes two numbers"), "{e}");
        let e = header_error(&swap("\nmargin 16\n", "\nmargin 16\nmargin 17\n"));
        assert!(e.contains(":14:1: error: `margin` is given twice"), "{e}");
        let e = header_error(&swap("\nsettled 5\n", "\n\n"));
        assert!(e.contains("error: an empty line in the header"), "{e}");
        let e = header_error(&swap("\nsettled 5\n", "\nspeed 5\n"));
        assert!(e.contains(":14:1: error: unknown field `speed`"), "{e}");
        let e = header_error(&swap("\nsettled 5\n", "\nsettled never\n"));
        assert!(
            e.contains(":14:9: error: expected a pass number or `-`, found `never`"),
            "{e}"
        );
        let e = header_error(&swap("\npicture \"out/anim.png\"\n", "\npicture \"out\n"));
        assert!(
            e.contains(":7:9: error: a string without its closing quote"),
            "{e}"
        );
        let e = header_error(&swap("\npicture \"out/anim.png\"\n", "\npicture out\n"));
        assert!(e.contains(":7:9: error: expected a quoted string"), "{e}");
        let e = header_error(b"P6\n3 2\n255\n");
        assert!(e.starts_with("t.rstile:1:1: error: not a tile file"), "{e}");
        let e = header_error(b"rayshade-tile 2\nscene \"s\"\n");
        assert!(
            e.contains(":3: error: the header ends without its `pixels` line"),
            "{e}"
        );
        let e = header_error(b"rayshade-tile 2\npixels 0\n");
        assert!(
            e.contains(":2: error: the header has no `frames` line"),
            "{e}"
        );
        assert!(header_error(b"").contains("no header line"));
    }

    #[test]
    fn tiles_are_named_after_the_frame_and_sort() {
        let spec = TileSpec {
            index: 3,
            count: 12,
        };
        assert_eq!(
            tile_path(Path::new("out/anim.0002.png"), spec),
            Path::new("out/anim.0002.tile-03-of-12.rstile")
        );
        assert_eq!(
            tile_path(Path::new("pic"), TileSpec { index: 1, count: 2 }),
            Path::new("pic.tile-1-of-2.rstile")
        );
        assert_eq!(TileSpec::parse("2/4"), Ok(TileSpec { index: 2, count: 4 }));
        assert_eq!(
            TileSpec::parse("5/4"),
            Err(TileSpecError::Range { index: 5, count: 4 })
        );
        assert!(TileSpec::parse("0/4").is_err() && TileSpec::parse("2").is_err());
        assert!(
            TileSpec::parse("a/b")
                .unwrap_err()
                .to_string()
                .contains("I/N")
        );
    }

    #[test]
    fn the_checksum_covers_every_byte_and_the_length() {
        let sum = |b: &[u8]| {
            let mut c = Checksum::new();
            c.update(b);
            c.finish()
        };
        let mut split = Checksum::new();
        split.update(b"abc");
        split.update(b"defghijklm");
        assert_eq!(split.finish(), sum(b"abcdefghijklm"));
        assert_ne!(sum(b"abc"), sum(b"abc\0"));
        assert_ne!(sum(&[0; 8]), sum(&[0; 16]));
        assert_eq!(STATS.len(), stats_values(&RenderStats::default()).len());
    }
}
