//! Tiles merged into the frames they are bands of (`rayshade-merge`).
//!
//! Everything that can be checked from the tiles' headers is checked
//! before any picture is written ([`plan`]): that the tiles were rendered
//! from the same scene with the same settings, that no two hold the same
//! rows, that every frame has all its tiles (the missing ones are named),
//! and that the frame's refinement ended soon enough for every tile's
//! margin to keep it exact (see `render::band`). Then each frame's pixels
//! are read into place and the frame is written by the same writers, with
//! the same options, as the whole frame's render: the picture is the same
//! bytes (but for the date an RLE header records).

use std::collections::BTreeMap;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rayon::prelude::*;
use thiserror::Error;

use crate::image::{Format, FrameSink, ImageError, Picture, WriteOptions, frame_path};
use crate::render::RenderStats;
use crate::render::band::Band;
use crate::render::checkpoint::black_rgba;

use super::output::{OutputError, choose_output};
use super::run::sample_map;
use super::settings::alpha_for;
use super::tile::{self, EXTENSION, TileError, TileInfo, TileSpec, tile_path};

/// What to merge, and where to.
#[derive(Clone, Debug, Default)]
pub struct MergeRequest {
    /// Tile files, and folders whose tile files (`*.rstile`) are all taken.
    pub inputs: Vec<PathBuf>,
    /// The picture's name (numbered per frame as the render would have);
    /// `-` is standard output; `None` is the name the tiles were rendered
    /// for.
    pub output: Option<String>,
    pub format: Option<Format>,
    /// Only these frames (else every frame of the run).
    pub frames: Option<RangeInclusive<i32>>,
}

/// Why tiles could not be merged. Nothing was written.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MergeError {
    #[error("no tile files to merge (give tile files, or folders holding *.{EXTENSION} files)")]
    NoTiles,
    #[error("cannot read the folder {}: {source}", path.display())]
    Folder {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Tile(#[from] TileError),
    /// Two tiles of different renders.
    #[error(
        "the tiles disagree: {} and {} were rendered {what}\n  {}: {}\n  {}: {}",
        first.display(), other.display(),
        first.display(), command(first_command),
        other.display(), command(other_command)
    )]
    Disagree {
        first: PathBuf,
        other: PathBuf,
        what: &'static str,
        first_command: Vec<String>,
        other_command: Vec<String>,
    },
    /// Two tiles with the same rows of a frame.
    #[error(
        "the tiles overlap: {} and {} both hold tile {} of {} of frame {frame} (rows {} to {})",
        first.display(), other.display(), tile.index, tile.count, rows.0, rows.1
    )]
    Overlap {
        first: PathBuf,
        other: PathBuf,
        frame: i32,
        tile: TileSpec,
        rows: (usize, usize),
    },
    /// Holes: tiles that are not there.
    #[error("{}", missing_list(missing))]
    Missing { missing: Vec<Missing> },
    /// The frame's refinement lasted longer than some tiles' margins keep
    /// them exact.
    #[error(
        "frame {frame} cannot be merged exactly: its refinement went on until pass {passes} (in {}), \
         longer than the margins of {} keep a tile exact; render {} again with --tile-margin {} (or more)",
        longest.display(),
        list(short), if short.len() == 1 { "it" } else { "them" },
        Band::margin_needed(*passes)
    )]
    Margin {
        frame: i32,
        passes: u32,
        longest: PathBuf,
        /// The tiles whose margins are too small.
        short: Vec<PathBuf>,
    },
    #[error("--frames {} to {} is not within the run's frames {first} to {last}", asked.start(), asked.end())]
    Frames {
        asked: RangeInclusive<i32>,
        first: i32,
        last: i32,
    },
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Write(#[from] ImageError),
}

/// A tile a frame lacks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Missing {
    pub frame: i32,
    pub tile: TileSpec,
    /// Where it would be, as the render names it.
    pub path: PathBuf,
}

/// Missing tiles shown at most, one a line.
const MISSING_SHOWN: usize = 12;

fn missing_list(missing: &[Missing]) -> String {
    let n = missing.len();
    let mut s = format!(
        "cannot merge: {n} tile{} missing",
        if n == 1 { " is" } else { "s are" }
    );
    for m in missing.iter().take(MISSING_SHOWN) {
        s += &format!(
            "\n  frame {}: tile {} of {} ({})",
            m.frame,
            m.tile.index,
            m.tile.count,
            m.path.display()
        );
    }
    if n > MISSING_SHOWN {
        s += &format!("\n  ... and {} more", n - MISSING_SHOWN);
    }
    s
}

fn list(paths: &[PathBuf]) -> String {
    let shown: Vec<String> = paths
        .iter()
        .take(6)
        .map(|p| p.display().to_string())
        .collect();
    let more = paths.len().saturating_sub(6);
    if more > 0 {
        format!("{} and {more} more", shown.join(", "))
    } else {
        shown.join(", ")
    }
}

fn command(args: &[String]) -> String {
    args.join(" ")
}

/// One tile file, its header read.
#[derive(Clone, Debug)]
struct Part {
    path: PathBuf,
    info: TileInfo,
    header_len: usize,
}

/// Tiles checked and ready to be merged.
pub struct Plan {
    /// The tiles of each frame merged, in order of frame then tile.
    frames: BTreeMap<i32, Vec<Part>>,
    output: Option<PathBuf>,
    format: Format,
    write: WriteOptions,
    samplemap: bool,
    /// The run's frames, for numbering the pictures.
    run_frames: usize,
    width: usize,
    height: usize,
}

/// What a merge did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MergeSummary {
    pub frames: usize,
    pub tiles: usize,
    /// The tiles' work summed (margins included), but for the number of
    /// supersampled pixels, which is the frames' own.
    pub stats: RenderStats,
    /// Reading and assembling the tiles.
    pub read: Duration,
    /// Converting and writing the pictures.
    pub write: Duration,
}

/// The tile files of `inputs`: files as given, folders' `*.rstile`.
fn tile_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, MergeError> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let folder_error = |source| MergeError::Folder {
                path: input.clone(),
                source,
            };
            let mut found: Vec<PathBuf> = std::fs::read_dir(input)
                .map_err(folder_error)?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == EXTENSION) && p.is_file())
                .collect();
            found.sort();
            files.extend(found);
        } else {
            files.push(input.clone());
        }
    }
    if files.is_empty() {
        return Err(MergeError::NoTiles);
    }
    Ok(files)
}

/// Reads the tiles' headers and checks that they make whole frames.
pub fn plan(request: &MergeRequest) -> Result<Plan, MergeError> {
    let files = tile_files(&request.inputs)?;
    let mut parts = Vec::with_capacity(files.len());
    for path in files {
        let (info, header_len) = tile::read_info(&path)?;
        parts.push(Part {
            path,
            info,
            header_len,
        });
    }
    let first = parts[0].clone();
    for p in &parts[1..] {
        agree(&first, p)?;
    }
    let run = &first.info;
    let last_frame = run.first_frame + (run.frames - 1);
    let wanted = match &request.frames {
        Some(r) => {
            if *r.start() < run.first_frame || *r.end() > last_frame || r.start() > r.end() {
                return Err(MergeError::Frames {
                    asked: r.clone(),
                    first: run.first_frame,
                    last: last_frame,
                });
            }
            r.clone()
        }
        None => run.first_frame..=last_frame,
    };
    let mut frames: BTreeMap<i32, Vec<Part>> = wanted.clone().map(|f| (f, Vec::new())).collect();
    for p in parts {
        if let Some(tiles) = frames.get_mut(&p.info.frame) {
            tiles.push(p);
        }
    }
    let count = run.tile.count;
    let nframes = run.frames as usize;
    let mut missing = Vec::new();
    for (&frame, tiles) in frames.iter_mut() {
        tiles.sort_by_key(|p| p.info.tile.index);
        for pair in tiles.windows(2) {
            if pair[0].info.tile == pair[1].info.tile {
                let info = &pair[1].info;
                return Err(MergeError::Overlap {
                    first: pair[0].path.clone(),
                    other: pair[1].path.clone(),
                    frame,
                    tile: info.tile,
                    rows: (info.rows.start, info.rows.end - 1),
                });
            }
        }
        let mut have = tiles.iter().map(|p| p.info.tile.index).peekable();
        for index in 1..=count {
            if have.next_if_eq(&index).is_none() {
                let tile = TileSpec { index, count };
                let picture = frame_path(Path::new(&run.picture), frame as usize, nframes);
                missing.push(Missing {
                    frame,
                    tile,
                    path: tile_path(&picture, tile),
                });
            }
        }
    }
    if !missing.is_empty() {
        return Err(MergeError::Missing { missing });
    }
    for (&frame, tiles) in &frames {
        check_margins(frame, tiles)?;
    }
    let output = choose_output(
        request.output.as_deref(),
        Some(&run.picture),
        request.format,
        frames.len(),
    )?;
    let write = WriteOptions {
        gamma: run.gamma,
        alpha: alpha_for(output.format, run.alpha_toggles, run.samplemap),
        command_line: rendering_command(&run.command),
        origin: run.origin,
    };
    Ok(Plan {
        frames,
        output: output.file,
        format: output.format,
        write,
        samplemap: run.samplemap,
        run_frames: nframes,
        width: run.width,
        height: run.height,
    })
}

/// Refuses a tile of another render than `first`'s.
fn agree(first: &Part, other: &Part) -> Result<(), MergeError> {
    let (a, b) = (&first.info, &other.info);
    let what = if a.scene_hash != b.scene_hash {
        "from different scenes (or data files that changed)"
    } else if a.settings_hash != b.settings_hash
        || (a.width, a.height) != (b.width, b.height)
        || a.gamma != b.gamma
        || a.origin != b.origin
    {
        "with different settings"
    } else if (a.first_frame, a.frames) != (b.first_frame, b.frames) {
        "for different frames (-A, -N)"
    } else if a.tile.count != b.tile.count {
        "as different numbers of tiles"
    } else if (a.alpha_toggles % 2, a.samplemap) != (b.alpha_toggles % 2, b.samplemap) {
        "with a different alpha channel (-a, -m)"
    } else {
        return Ok(());
    };
    Err(MergeError::Disagree {
        first: first.path.clone(),
        other: other.path.clone(),
        what,
        first_command: a.command.clone(),
        other_command: b.command.clone(),
    })
}

/// Whether the frame's refinement ended early enough for every tile's
/// margin (the module notes of `render::band` say why it must).
fn check_margins(frame: i32, tiles: &[Part]) -> Result<(), MergeError> {
    let Some(longest) = tiles.iter().max_by_key(|p| p.info.passes) else {
        return Ok(());
    };
    let passes = longest.info.passes;
    let short: Vec<PathBuf> = tiles
        .iter()
        .filter(|p| !p.info.band().margin_keeps(passes))
        .map(|p| p.path.clone())
        .collect();
    if short.is_empty() {
        return Ok(());
    }
    Err(MergeError::Margin {
        frame,
        passes,
        longest: longest.path.clone(),
        short,
    })
}

/// The tile's command without the options that made it a tile: how the
/// whole picture is rendered (recorded in an RLE file's history).
fn rendering_command(command: &[String]) -> Vec<String> {
    const WITH_VALUE: [&str; 4] = ["--tile", "--tiles", "--task", "--tile-margin"];
    let mut out = Vec::with_capacity(command.len());
    let mut args = command.iter();
    while let Some(a) = args.next() {
        if WITH_VALUE.contains(&a.as_str()) {
            args.next();
        } else if a == "--continue-if-saved"
            || WITH_VALUE.iter().any(|o| a.starts_with(&format!("{o}=")))
        {
        } else {
            out.push(a.clone());
        }
    }
    out
}

impl Plan {
    /// The frames merged, in order.
    pub fn frames(&self) -> impl Iterator<Item = i32> + '_ {
        self.frames.keys().copied()
    }

    /// The picture's file (`None`: standard output) and format.
    pub fn output(&self) -> (Option<&Path>, Format) {
        (self.output.as_deref(), self.format)
    }

    /// The frames' width and height.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The file frame `frame` is written to (`None`: standard output).
    pub fn frame_file(&self, frame: i32) -> Option<PathBuf> {
        let out = self.output.as_deref()?;
        Some(if self.format.holds_animation() {
            out.to_path_buf()
        } else {
            frame_path(out, frame as usize, self.run_frames)
        })
    }

    /// Reads each frame's tiles and writes the frame, calling `done` after
    /// each. Call it on the thread pool that should do the work.
    pub fn write(&self, done: &mut dyn FnMut(i32)) -> Result<MergeSummary, MergeError> {
        let mut sink = FrameSink::new(
            self.output.as_deref(),
            self.format,
            self.run_frames,
            &self.write,
        )?;
        let mut summary = MergeSummary::default();
        let (w, h) = (self.width, self.height);
        for (&frame_no, tiles) in &self.frames {
            let start = Instant::now();
            let mut pixels = black_rgba(w * h);
            let mut flags = vec![false; w * h];
            // Each tile's rows of the frame, filled in parallel.
            let mut places = Vec::with_capacity(tiles.len());
            let (mut rest_p, mut rest_f) = (&mut pixels[..], &mut flags[..]);
            for part in tiles {
                let n = part.info.pixel_count();
                let (p, more_p) = rest_p.split_at_mut(n);
                let (f, more_f) = rest_f.split_at_mut(n);
                (rest_p, rest_f) = (more_p, more_f);
                places.push((part, p, f));
            }
            places
                .into_par_iter()
                .with_max_len(1)
                .try_for_each(|(part, p, f)| {
                    tile::read_pixels(&part.path, &part.info, part.header_len, p, f)
                })?;
            for part in tiles {
                summary.stats.shade.add(&part.info.stats.shade);
            }
            summary.tiles += tiles.len();
            // The tiles' own counts include their margins'.
            summary.stats.supersampled += flags.iter().filter(|&&s| s).count() as u64;
            if self.samplemap {
                sample_map(&mut pixels, &flags);
            }
            let pic = Picture {
                width: w,
                height: h,
                pixels,
            };
            summary.read += start.elapsed();
            let start = Instant::now();
            sink.write_frame(frame_no as usize, &pic)?;
            summary.write += start.elapsed();
            summary.frames += 1;
            done(frame_no);
        }
        let start = Instant::now();
        sink.finish()?;
        summary.write += start.elapsed();
        Ok(summary)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rendering_command_drops_the_tile_options() {
        let args = |s: &str| s.split(' ').map(String::from).collect::<Vec<_>>();
        assert_eq!(
            rendering_command(&args(
                "rayshade -N 3 --tiles 4 --task 7 --tile-margin=20 --continue-if-saved -O a.rle s.ray"
            )),
            args("rayshade -N 3 -O a.rle s.ray")
        );
        assert_eq!(
            rendering_command(&args("rayshade --tile 2/4 s.ray")),
            args("rayshade s.ray")
        );
    }

    /// Tile `index` of 4 of a frame 100 rows high.
    fn part(index: usize, margin: usize, passes: u32) -> Part {
        let tile = TileSpec { index, count: 4 };
        let band = tile.band(100, margin);
        Part {
            path: PathBuf::from(format!("t{index}.rstile")),
            info: TileInfo {
                scene: "s.ray".into(),
                scene_hash: 1,
                settings_hash: 2,
                command: vec!["rayshade".into()],
                picture: "p.png".into(),
                first_frame: 0,
                frames: 1,
                frame: 0,
                width: 10,
                height: 100,
                tile,
                rows: band.rows,
                margin,
                passes,
                gamma: 1.0,
                origin: (0, 0),
                alpha_toggles: 0,
                samplemap: false,
                stats: RenderStats::default(),
            },
            header_len: 0,
        }
    }

    #[test]
    fn the_longest_refinement_of_a_frame_decides_for_every_tile() {
        // Each tile's own refinement fits its margin...
        let tiles = [
            part(1, 32, 3),
            part(2, 12, 5),
            part(3, 32, 9),
            part(4, 20, 2),
        ];
        for t in &tiles {
            assert!(t.info.band().margin_keeps(t.info.passes));
        }
        // ... but tile 3's 9 passes need 20 rows from every tile.
        let e = check_margins(0, &tiles).unwrap_err();
        let MergeError::Margin {
            passes,
            longest,
            short,
            ..
        } = &e
        else {
            panic!("{e:?}")
        };
        assert_eq!((*passes, longest.as_path()), (9, Path::new("t3.rstile")));
        assert_eq!(short, &[PathBuf::from("t2.rstile")]);
        assert_eq!(
            e.to_string(),
            "frame 0 cannot be merged exactly: its refinement went on until pass 9 (in t3.rstile), \
             longer than the margins of t2.rstile keep a tile exact; render it again with --tile-margin 20 (or more)"
        );
        let fine = [
            part(1, 20, 9),
            part(2, 20, 1),
            part(3, 20, 4),
            part(4, 20, 1),
        ];
        assert!(check_margins(0, &fine).is_ok());
        // A tile holding the whole frame is exact whatever its margin; the
        // others still need theirs.
        let whole = [
            part(1, 100, 40),
            part(2, 100, 40),
            part(3, 100, 40),
            part(4, 100, 40),
        ];
        assert!(check_margins(0, &whole).is_ok());
    }

    #[test]
    fn missing_tiles_are_listed_a_line_each() {
        let m = |frame, index| Missing {
            frame,
            tile: TileSpec { index, count: 4 },
            path: PathBuf::from(format!("a.{frame:04}.tile-{index}-of-4.rstile")),
        };
        let e = MergeError::Missing {
            missing: vec![m(0, 3)],
        };
        assert_eq!(
            e.to_string(),
            "cannot merge: 1 tile is missing\n  frame 0: tile 3 of 4 (a.0000.tile-3-of-4.rstile)"
        );
        let many: Vec<Missing> = (0..20).map(|f| m(f, 1)).collect();
        let e = MergeError::Missing { missing: many }.to_string();
        assert!(e.starts_with("cannot merge: 20 tiles are missing\n"), "{e}");
        assert!(e.ends_with("\n  ... and 8 more"), "{e}");
    }
}
