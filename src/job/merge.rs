//! Tiles merged into the frames they are bands of (`rayshade-merge`).
//!
//! Everything that can be checked from the tiles' headers is checked
//! before any picture is written ([`plan`]): that the tiles were rendered
//! from the same scene with the same settings, that no two hold the same
//! rows, and that every frame has all its tiles (the missing ones are
//! named). Then each frame's pixels are read into place and the frame is
//! written by the same writers, with the same options, as the whole
//! frame's render: the picture is the same bytes (but for the date an RLE
//! header records).
//!
//! The tiles hold their frame's final pixels when its refinement ended
//! soon enough for every tile's margin (see `render::band`). When it did
//! not, they hold the frame as one of its refinement passes left it, and
//! the merge goes on from there with the scene's renderer, which the
//! caller provides ([`Plan::continues`]).

use std::collections::BTreeMap;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rayon::prelude::*;
use thiserror::Error;

use crate::image::{Format, FrameSink, ImageError, Picture, WriteOptions, frame_path};
use crate::math::rgb;
use crate::render::band::{Band, frame_is_final};
use crate::render::checkpoint::black_rgba;
use crate::render::{Checkpoint, Frame, Pixel, RenderStats};

use super::UsageError;
use super::checks::check_not_inputs;
use super::output::{OutputError, choose_output};
use super::run::{picture, sample_map};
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
    /// The tiles of a frame hold it as different passes of its
    /// refinement left it (different margins), and its refinement may go
    /// on past them.
    #[error(
        "frame {frame} cannot be merged: its tiles hold it as different passes of its refinement \
         left it ({}), and the refinement may go on from there; render them with the same --tile-margin",
        levels.iter().map(|(p, l)| format!("{}: {l}", p.display())).collect::<Vec<_>>().join(", ")
    )]
    Levels {
        frame: i32,
        levels: Vec<(PathBuf, String)>,
    },
    /// A picture would be written over one of the tiles.
    #[error("refusing to write {}: it is the tile {}", picture.display(), tile.display())]
    OverTile { picture: PathBuf, tile: PathBuf },
    /// `Plan::write` was not given the renderer a frame needs.
    #[error("frame {frame}'s refinement goes on past pass {level}: merging it needs its scene")]
    NeedsScene { frame: i32, level: u32 },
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

/// How a frame's tiles make the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ending {
    /// They hold its final pixels.
    Final,
    /// They hold it as refinement pass `L` left it; the refinement goes on.
    After(u32),
}

/// A frame's tiles, in order.
#[derive(Clone, Debug)]
struct FrameTiles {
    tiles: Vec<Part>,
    ending: Ending,
}

/// Continues a frame's render from the checkpoint its tiles make: the
/// frame's number and the checkpoint in, the frame and the statistics of
/// that work out (`Renderer::render_frame_resumable` with the scene's
/// renderer).
pub type Continue<'c> = &'c (dyn Fn(i32, Checkpoint) -> (Frame, RenderStats) + Sync);

/// Tiles checked and ready to be merged.
pub struct Plan {
    /// The tiles of each frame merged, in order of frame then tile.
    frames: BTreeMap<i32, FrameTiles>,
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
    /// Frames whose refinement the merge went on with.
    pub continued: usize,
    /// The tiles' work summed (margins included), but for the number of
    /// supersampled pixels, which is the frames' own.
    pub stats: RenderStats,
    /// Reading and assembling the tiles.
    pub read: Duration,
    /// Going on with the refinement of frames whose tiles did not end it.
    pub refine: Duration,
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
    let mut ended = BTreeMap::new();
    for (frame, tiles) in frames {
        let ending = ending(frame, &tiles)?;
        ended.insert(frame, FrameTiles { tiles, ending });
    }
    let frames = ended;
    let output = choose_output(
        request.output.as_deref(),
        Some(&run.picture),
        request.format,
        frames.len(),
    )?;
    if let Some(out) = &output.file {
        // No picture may be written over a tile it is made of.
        let pictures: Vec<PathBuf> = if output.format.holds_animation() {
            vec![out.clone()]
        } else {
            frames
                .keys()
                .map(|&f| frame_path(out, f as usize, nframes))
                .collect()
        };
        let tiles: Vec<PathBuf> = frames
            .values()
            .flat_map(|t| t.tiles.iter().map(|p| p.path.clone()))
            .collect();
        if let Err(UsageError::SameFile { output, input }) = check_not_inputs(&pictures, &tiles) {
            return Err(MergeError::OverTile {
                picture: output,
                tile: input,
            });
        }
    }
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

/// How a frame's tiles make it (the module notes of `render::band` say
/// why): its final pixels when its refinement ended early enough for every
/// tile's margin, else the frame as the latest pass at which every tile
/// holds it left it.
fn ending(frame: i32, tiles: &[Part]) -> Result<Ending, MergeError> {
    let bands: Vec<Band> = tiles.iter().map(|p| p.info.band()).collect();
    let quiet: Vec<(&Band, Option<u32>)> = bands
        .iter()
        .zip(tiles.iter().map(|p| p.info.settled))
        .collect();
    if frame_is_final(&quiet) {
        return Ok(Ending::Final);
    }
    // A tile holds the frame as any pass from its quiet one to its level
    // left it (only at its level if refinement was never quiet in it); a
    // tile of the whole frame, as any pass from its end on.
    let span = |(band, settled): &(&Band, Option<u32>)| match band.level() {
        Some(level) => (settled.map_or(level, |t| t.min(level)), level),
        None => (settled.unwrap_or(u32::MAX), u32::MAX),
    };
    let (first, last) = quiet
        .iter()
        .map(span)
        .fold((0, u32::MAX), |(lo, hi), (a, b)| (lo.max(a), hi.min(b)));
    if first <= last {
        return Ok(Ending::After(last));
    }
    Err(MergeError::Levels {
        frame,
        levels: tiles
            .iter()
            .zip(&quiet)
            .map(|(p, q)| {
                let (a, b) = span(q);
                let l = if b == u32::MAX {
                    format!("passes {a} to the end")
                } else if a == b {
                    format!("pass {b}")
                } else {
                    format!("passes {a} to {b}")
                };
                (p.path.clone(), l)
            })
            .collect(),
    })
}

/// The tile's command without the options that made it a tile: how the
/// whole picture is rendered (recorded in an RLE file's history, and read
/// again to go on with a frame's refinement).
pub fn rendering_command(command: &[String]) -> Vec<String> {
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

    /// When some frame's refinement goes on past what its tiles hold: a
    /// tile, whose header says how the scene was rendered (its command and
    /// folder, and the hashes the scene and settings must have), and the
    /// frames with the pass from which each goes on. `write` then needs a
    /// renderer of that scene.
    pub fn continues(&self) -> Option<(&TileInfo, Vec<(i32, u32)>)> {
        let frames: Vec<(i32, u32)> = self
            .frames
            .iter()
            .filter_map(|(&f, t)| match t.ending {
                Ending::After(level) => Some((f, level)),
                Ending::Final => None,
            })
            .collect();
        let first = self.frames.values().next()?.tiles.first()?;
        (!frames.is_empty()).then_some((&first.info, frames))
    }

    /// Makes the tiles' and the output's names absolute, so that the
    /// caller may change the working folder (to load the scene).
    pub fn make_paths_absolute(&mut self) {
        let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        for t in self.frames.values_mut() {
            for part in &mut t.tiles {
                part.path = absolute(&part.path);
            }
        }
        if let Some(out) = &self.output {
            self.output = Some(absolute(out));
        }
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
    /// each; a frame whose refinement goes on is continued with
    /// `continue_render` (see `continues`). Call it on the thread pool that
    /// should do the work.
    pub fn write(
        &self,
        continue_render: Option<Continue<'_>>,
        done: &mut dyn FnMut(i32),
    ) -> Result<MergeSummary, MergeError> {
        let mut sink = FrameSink::new(
            self.output.as_deref(),
            self.format,
            self.run_frames,
            &self.write,
        )?;
        let mut summary = MergeSummary::default();
        let (w, h) = (self.width, self.height);
        for (&frame_no, FrameTiles { tiles, ending }) in &self.frames {
            if let (Ending::After(level), None) = (ending, continue_render) {
                return Err(MergeError::NeedsScene {
                    frame: frame_no,
                    level: *level,
                });
            }
            let start = Instant::now();
            let mut pixels = black_rgba(w * h);
            let mut states = vec![0u8; w * h];
            // Each tile's rows of the frame, filled in parallel.
            let mut places = Vec::with_capacity(tiles.len());
            let (mut rest_p, mut rest_f) = (&mut pixels[..], &mut states[..]);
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
            summary.read += start.elapsed();
            let pic = match (ending, continue_render) {
                (Ending::After(level), Some(go_on)) => {
                    // The tiles make the frame's checkpoint after pass
                    // `level`, from which its render goes on.
                    let ck = Checkpoint {
                        frame: frame_no,
                        width: w,
                        height: h,
                        pixels: pixels
                            .into_iter()
                            .map(|[r, g, b, a]| Pixel {
                                color: rgb(r, g, b),
                                alpha: a,
                            })
                            .collect(),
                        states: states.into_iter().map(tile::pixel_state).collect(),
                        round: level + 1,
                        todo: Vec::new(),
                        stats: RenderStats::default(),
                    };
                    let start = Instant::now();
                    let (frame, stats) = go_on(frame_no, ck);
                    summary.refine += start.elapsed();
                    summary.stats.shade.add(&stats.shade);
                    summary.continued += 1;
                    summary.stats.supersampled +=
                        frame.supersampled.iter().filter(|&&s| s).count() as u64;
                    picture(frame, self.samplemap)
                }
                _ => {
                    // The tiles' own counts include their margins'.
                    let flags: Vec<bool> = states.iter().map(|&s| s == 1).collect();
                    summary.stats.supersampled += flags.iter().filter(|&&s| s).count() as u64;
                    if self.samplemap {
                        sample_map(&mut pixels, &flags);
                    }
                    Picture {
                        width: w,
                        height: h,
                        pixels,
                    }
                }
            };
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
    fn part(index: usize, margin: usize, settled: Option<u32>) -> Part {
        let tile = TileSpec { index, count: 4 };
        let band = tile.band(100, margin);
        Part {
            path: PathBuf::from(format!("t{index}.rstile")),
            info: TileInfo {
                scene: "s.ray".into(),
                scene_hash: 1,
                settings_hash: 2,
                command: vec!["rayshade".into()],
                folder: "/".into(),
                picture: "p.png".into(),
                first_frame: 0,
                frames: 1,
                frame: 0,
                width: 10,
                height: 100,
                tile,
                rows: band.rows,
                margin,
                settled,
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
    fn the_tiles_make_the_final_frame_or_a_pass_from_which_it_goes_on() {
        // Refinement quiet everywhere early enough: final.
        let tiles = [
            part(1, 20, Some(9)),
            part(2, 20, Some(1)),
            part(3, 20, Some(4)),
            part(4, 20, Some(1)),
        ];
        assert_eq!(ending(0, &tiles).unwrap(), Ending::Final);
        // Tile 3's 6 passes need 14 rows from every tile; tile 2 holds the
        // frame as pass 5 or 6 (its level) left it, the others from their
        // quiet pass to their level: pass 6 for all.
        let tiles = [
            part(1, 32, Some(3)),
            part(2, 12, Some(5)),
            part(3, 32, Some(6)),
            part(4, 20, Some(2)),
        ];
        assert_eq!(ending(0, &tiles).unwrap(), Ending::After(6));
        // Tile 3 quiet only at pass 9, past tile 2's level: no pass holds.
        let tiles = [
            part(1, 32, Some(3)),
            part(2, 12, Some(5)),
            part(3, 32, Some(9)),
            part(4, 20, Some(2)),
        ];
        assert!(matches!(ending(0, &tiles), Err(MergeError::Levels { .. })));
        // No tile quiet by its level: the frame goes on after it.
        let tiles = [
            part(1, 8, None),
            part(2, 8, None),
            part(3, 8, Some(2)),
            part(4, 8, None),
        ];
        assert_eq!(ending(0, &tiles).unwrap(), Ending::After(4));
        // Levels that do not meet.
        let tiles = [
            part(1, 8, None),
            part(2, 12, None),
            part(3, 8, None),
            part(4, 8, None),
        ];
        let e = ending(0, &tiles).unwrap_err();
        assert_eq!(
            e.to_string(),
            "frame 0 cannot be merged: its tiles hold it as different passes of its refinement left it \
             (t1.rstile: pass 4, t2.rstile: pass 6, t3.rstile: pass 4, t4.rstile: pass 4), \
             and the refinement may go on from there; render them with the same --tile-margin"
        );
        // Tiles that hold the whole frame are its end.
        let whole = [
            part(1, 100, Some(40)),
            part(2, 100, Some(40)),
            part(3, 100, Some(40)),
            part(4, 100, Some(40)),
        ];
        assert_eq!(ending(0, &whole).unwrap(), Ending::Final);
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
