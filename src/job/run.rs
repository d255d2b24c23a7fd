//! The frames of a run rendered and written: checked before any work
//! (`Job::prepare`), then rendered one after the other (`Job::run`), an
//! interrupted frame saved so that `-c` can finish it, and continued from
//! there.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use rayon::ThreadPool;

use crate::image::{self, Format, FrameSink, ImageError, Picture, WriteOptions, frame_path};
use crate::lang::parser::Parsed;
use crate::render::checkpoint::{self, Checkpoint};
use crate::render::{
    Frame, Observer, Pixel, Progress, RenderStats, Renderer, Steering, frame_to_picture,
};

use super::checks::{check_memory, check_not_inputs};
use super::output::partial_path;
use super::tile::{self, TileInfo, TileSpec, tile_path};
use super::{Interrupted, JobError, JobSettings, Saved, UsageError};

/// The scene a job renders, as it was read and parsed.
#[derive(Clone, Copy)]
pub struct Source<'s> {
    /// The scene's file; `None` for standard input.
    pub file: Option<&'s Path>,
    /// The hash of the text as read (`render::checkpoint::text_hash`;
    /// `load::load_scene_owned` takes it): with the settings and the files
    /// the scene read, it tells an interrupted render's scene from another
    /// (`-c`), and a tile's scene from another's. The text itself need not
    /// be kept while the scene renders.
    pub text_hash: u64,
    pub parsed: &'s Parsed,
}

/// What a job tells its caller as it goes, from any thread.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event<'p> {
    /// A frame, by number, is about to be rendered.
    FrameStarted(i32),
    /// The frame's render has got this far.
    Progress(Progress),
    /// These pixels of the frame, from index `first` on (row by row from
    /// the top), have their value (see `render::Observer::pixels`).
    Pixels { first: usize, pixels: &'p [Pixel] },
    /// The frame's render is over (done or interrupted), before it is
    /// written.
    FrameFinished(i32),
    /// Something the user should hear of, the run going on (a saved state
    /// that is not this render's, ignored by `--continue-if-saved`).
    Notice(&'p str),
}

/// The renderer's observer, telling a job's caller.
struct Events<'e>(&'e (dyn Fn(Event<'_>) + Sync));

impl Observer for Events<'_> {
    fn progress(&self, progress: Progress) {
        (self.0)(Event::Progress(progress))
    }
    fn pixels(&self, first: usize, pixels: &[Pixel]) {
        (self.0)(Event::Pixels { first, pixels })
    }
}

/// What a finished run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Summary {
    /// The counts of all frames rendered in this run.
    pub stats: RenderStats,
    /// Time spent rendering.
    pub render: Duration,
    /// Time spent converting and writing the pictures.
    pub write: Duration,
    /// The whole frame loop (rayshade's "total render time").
    pub total: Duration,
}

/// A run, checked and ready to render.
pub struct Job<'s> {
    source: Source<'s>,
    settings: &'s JobSettings,
    renderer: Renderer<'s>,
    write: WriteOptions,
    report: Option<File>,
}

impl<'s> Job<'s> {
    /// Checks all that can be checked before any work, and opens the
    /// report's file. `command_line` is recorded in the pictures that keep
    /// one (RLE).
    pub fn prepare(
        source: Source<'s>,
        settings: &'s JobSettings,
        command_line: &[String],
    ) -> Result<Job<'s>, JobError> {
        let s = &settings.render;
        let format = settings.output.format;
        // A tile holds its band and margins only.
        let rows = match settings.work.tile {
            Some(t) => t.band(s.height(), settings.work.margin).held().len(),
            None => s.height(),
        };
        check_memory(s.width(), rows)?;
        if format == Format::Rle {
            image::check_rle_size(s.width(), s.height()).map_err(UsageError::PictureSize)?;
        }
        // No file the scene was read from may be written over: the
        // pictures, their resume file and the report are checked before
        // any is opened.
        let inputs: Vec<PathBuf> = source
            .file
            .map(Path::to_path_buf)
            .into_iter()
            .chain(source.parsed.inputs.iter().cloned())
            .collect();
        check_not_inputs(&outputs(settings), &inputs)?;
        let report = match &settings.report_file {
            // A report that cannot be made is a mistake in what was asked,
            // found before any work (status 3 is for the picture).
            Some(f) => Some(File::create(f).map_err(|source| UsageError::ReportFile {
                path: f.clone(),
                source,
            })?),
            None => None,
        };
        let renderer = Renderer::new(&source.parsed.scene, s).map_err(UsageError::Render)?;
        Ok(Job {
            source,
            settings,
            renderer,
            write: WriteOptions {
                gamma: s.gamma,
                alpha: settings.alpha,
                command_line: command_line.to_vec(),
                origin: (s.minx, s.yres - 1 - s.maxy),
            },
            report,
        })
    }

    /// Where the report and the progress lines go: the report's file, else
    /// standard error.
    pub fn report(&self) -> Box<dyn Write + Send> {
        match self.report.as_ref().and_then(|f| f.try_clone().ok()) {
            Some(f) => Box::new(f),
            None => Box::new(std::io::stderr()),
        }
    }

    /// Renders and writes every frame on `pool`'s threads, continuing an
    /// interrupted render if asked (`-c`); stops soon after `interrupted`
    /// is set, saving the frame's part so far.
    pub fn run(
        &self,
        pool: &ThreadPool,
        interrupted: &AtomicBool,
        events: &(dyn Fn(Event<'_>) + Sync),
    ) -> Result<Summary, JobError> {
        self.run_steered(pool, interrupted, events, None)
    }

    /// `run`, rendering first what `steering` asks as it changes (see
    /// `render::steer`); the pictures are the same.
    pub fn run_steered(
        &self,
        pool: &ThreadPool,
        interrupted: &AtomicBool,
        events: &(dyn Fn(Event<'_>) + Sync),
        steering: Option<&Steering>,
    ) -> Result<Summary, JobError> {
        if let Some(spec) = self.settings.work.tile {
            return self.run_tiles(pool, interrupted, events, spec);
        }
        let s = &self.settings.render;
        let format = self.settings.output.format;
        let nframes = s.frames as usize;
        let out_file = self.settings.output.file.as_deref();
        // Before anything is rendered: a missing or read-only folder is
        // found now.
        let mut sink =
            FrameSink::new(out_file, format, nframes, &self.write).map_err(JobError::Output)?;
        let mut resume = self.resume_state(events)?;
        let mut summary = Summary::default();
        let started = Instant::now();
        let renderer = &self.renderer;
        for frame_no in self.settings.work.frames.clone() {
            // Frames before the interrupted one were written by the first
            // run.
            if resume.as_ref().is_some_and(|ck| frame_no < ck.frame) {
                continue;
            }
            let ck = resume.take();
            events(Event::FrameStarted(frame_no));
            let render_start = Instant::now();
            let result = pool.install(|| {
                renderer.render_frame_steered(frame_no, &Events(events), interrupted, ck, steering)
            });
            summary.render += render_start.elapsed();
            events(Event::FrameFinished(frame_no));
            let (frame, stats) = result.map_err(|ck| self.save_interrupted(&ck))?;
            summary.stats.add(&stats);
            let write_start = Instant::now();
            let pic = picture(frame, self.settings.samplemap);
            // In the pool: the conversion to bytes runs on its threads.
            pool.install(|| sink.write_frame(frame_no as usize, &pic))
                .map_err(JobError::Output)?;
            summary.write += write_start.elapsed();
            // The part an interrupted run showed is superseded by the frame.
            if let Some(out) = self.resumable_output() {
                let _ = std::fs::remove_file(partial_path(&frame_path(
                    out,
                    frame_no as usize,
                    nframes,
                )));
            }
        }
        let finish = Instant::now();
        sink.finish().map_err(JobError::Output)?;
        summary.write += finish.elapsed();
        if let Some(state) = self.resume_file() {
            let _ = std::fs::remove_file(state);
        }
        summary.total = started.elapsed();
        Ok(summary)
    }

    /// Renders one tile of each frame and writes it to its tile file.
    fn run_tiles(
        &self,
        pool: &ThreadPool,
        interrupted: &AtomicBool,
        events: &(dyn Fn(Event<'_>) + Sync),
        spec: TileSpec,
    ) -> Result<Summary, JobError> {
        let s = &self.settings.render;
        let work = &self.settings.work;
        let Some(out) = self.settings.output.file.as_deref() else {
            return Err(UsageError::TileNeedsFile.into());
        };
        let band = spec.band(s.height(), work.margin);
        // Before anything is rendered: a missing or read-only folder is
        // found now.
        image::check_writable(&self.tile_file(out, work.frames.start, spec))
            .map_err(JobError::Output)?;
        let mut resume = self.resume_state(events)?;
        let (scene_hash, settings_hash) = (
            scene_hash(self.source.text_hash, self.source.parsed),
            settings_hash(s),
        );
        // Where the scene's relative names start, for a merge that goes on
        // with the frame's refinement.
        let folder = std::env::current_dir()
            .map(|d| d.display().to_string())
            .unwrap_or_default();
        let mut summary = Summary::default();
        let started = Instant::now();
        for frame_no in work.frames.clone() {
            if resume.as_ref().is_some_and(|ck| frame_no < ck.frame) {
                continue;
            }
            let ck = resume.take();
            events(Event::FrameStarted(frame_no));
            let render_start = Instant::now();
            let result = pool.install(|| {
                self.renderer
                    .render_band(frame_no, &band, &Events(events), interrupted, ck)
            });
            summary.render += render_start.elapsed();
            events(Event::FrameFinished(frame_no));
            let (done, stats) = result.map_err(|ck| self.save_interrupted(&ck))?;
            summary.stats.add(&stats);
            let write_start = Instant::now();
            let info = TileInfo {
                scene: self
                    .source
                    .file
                    .map_or_else(|| "-".to_string(), |f| f.display().to_string()),
                scene_hash,
                settings_hash,
                command: self.write.command_line.clone(),
                folder: folder.clone(),
                picture: out.display().to_string(),
                first_frame: s.start_frame,
                frames: s.frames,
                frame: frame_no,
                width: s.width(),
                height: s.height(),
                tile: spec,
                rows: band.rows.clone(),
                margin: work.margin,
                settled: done.settled,
                gamma: s.gamma,
                origin: self.write.origin,
                alpha_toggles: self.settings.alpha_toggles,
                samplemap: self.settings.samplemap,
                stats,
            };
            let path = self.tile_file(out, frame_no, spec);
            image::write_atomically(&path, |f| {
                tile::write_tile(f, &info, &done.pixels, &done.states).map_err(ImageError::Io)
            })
            .map_err(|e| JobError::Output(e.writing(&path)))?;
            summary.write += write_start.elapsed();
        }
        if let Some(state) = self.resume_file() {
            let _ = std::fs::remove_file(state);
        }
        summary.total = started.elapsed();
        Ok(summary)
    }

    /// The tile file of frame `frame` (named after the frame's picture).
    fn tile_file(&self, out: &Path, frame: i32, spec: TileSpec) -> PathBuf {
        let nframes = self.settings.render.frames as usize;
        tile_path(&frame_path(out, frame as usize, nframes), spec)
    }

    /// The output file, if its frames can be continued part-way: a single
    /// RLE file holding an animation cannot (its tiles can).
    fn resumable_output(&self) -> Option<&'s Path> {
        let out = &self.settings.output;
        out.file.as_deref().filter(|_| {
            self.settings.work.tile.is_some()
                || !(out.format.holds_animation() && self.settings.render.frames > 1)
        })
    }

    /// Where this run keeps the state of an interrupted frame for `-c`:
    /// beside the output, named after what this process writes (a task's
    /// own frame or tile, so that the tasks of an array job never share
    /// one).
    fn resume_file(&self) -> Option<PathBuf> {
        let out = self.resumable_output()?;
        let work = &self.settings.work;
        let nframes = self.settings.render.frames as usize;
        let own = match (work.task, work.tile) {
            (Some(_), Some(spec)) => self.tile_file(out, work.frames.start, spec),
            (Some(_), None) => frame_path(out, work.frames.start as usize, nframes),
            (None, Some(spec)) => tile_path(out, spec),
            (None, None) => out.to_path_buf(),
        };
        Some(checkpoint::resume_path(&own))
    }

    /// The state to continue from: `-c` insists on one; with
    /// `--continue-if-saved` a state that is missing starts the render
    /// afresh, and so does one that is not this render's (with a notice).
    fn resume_state(
        &self,
        events: &(dyn Fn(Event<'_>) + Sync),
    ) -> Result<Option<Checkpoint>, JobError> {
        if self.settings.resume {
            return self.load_resume().map(Some);
        }
        if !self.settings.resume_if_saved {
            return Ok(None);
        }
        match self.resume_file() {
            Some(path) if path.exists() => match self.load_resume() {
                Ok(ck) => Ok(Some(ck)),
                Err(e) => {
                    events(Event::Notice(&format!("{e}; starting afresh")));
                    Ok(None)
                }
            },
            _ => Ok(None),
        }
    }

    /// What the picture depends on: the scene's text (by its hash), the
    /// settings, and the contents of every file the scene read (a texture
    /// image changed between the interrupt and `-c` would otherwise give a
    /// picture of two images). Only made when continuing or interrupted:
    /// reading and hashing large images is not free.
    fn fingerprint(&self) -> u64 {
        let data: Vec<Vec<u8>> = self
            .source
            .parsed
            .inputs
            .iter()
            .map(|p| std::fs::read(p).unwrap_or_default())
            .collect();
        let mut settings = format!("{:?}", self.settings.render);
        if let Some(t) = self.settings.work.tile {
            // A tile's state holds its band and margins.
            settings += &format!(" tile {t:?} margin {}", self.settings.work.margin);
        }
        let text = self.source.text_hash.to_le_bytes();
        let mut parts = vec![&text[..], settings.as_bytes()];
        parts.extend(data.iter().map(Vec::as_slice));
        checkpoint::fingerprint(&parts)
    }

    /// The state an earlier, interrupted run left for `-c`.
    fn load_resume(&self) -> Result<Checkpoint, JobError> {
        let (Some(out), Some(path)) = (self.resumable_output(), self.resume_file()) else {
            return Err(UsageError::NotResumable.into());
        };
        let s = &self.settings.render;
        let rows = match self.settings.work.tile {
            Some(t) => t.band(s.height(), self.settings.work.margin).held().len(),
            None => s.height(),
        };
        let limit = checkpoint::max_len(s.width(), rows);
        let bytes = match crate::fileio::read_bounded(&path, limit) {
            Ok(b) => b,
            Err(source) => {
                return Err(UsageError::NothingToContinue {
                    output: out.to_path_buf(),
                    path,
                    source,
                }
                .into());
            }
        };
        checkpoint::decode(&bytes, self.fingerprint(), s.width(), rows)
            .map_err(|source| UsageError::Resume { path, source }.into())
    }

    /// Saves what an interrupted frame has so far: its picture beside the
    /// frame's, and the state `-c` continues from.
    fn save_interrupted(&self, ck: &Checkpoint) -> JobError {
        let stopped = |saved| {
            JobError::Interrupted(Box::new(Interrupted {
                frame: ck.frame,
                tile: self.settings.work.tile,
                done: how_far(ck),
                saved,
            }))
        };
        let (Some(out), Some(state_file)) = (self.resumable_output(), self.resume_file()) else {
            return stopped(Saved::Nothing);
        };
        let save_state = || {
            let state = checkpoint::encode(ck, self.fingerprint());
            image::write_atomically(&state_file, |f| {
                f.write_all(&state).map_err(image::ImageError::Io)
            })
        };
        if self.settings.work.tile.is_some() {
            // A tile's part is no picture; its state is all there is.
            return stopped(match save_state() {
                Ok(()) => Saved::State(state_file.clone()),
                Err(e) => Saved::Failed(e),
            });
        }
        let nframes = self.settings.render.frames as usize;
        let part = partial_path(&frame_path(out, ck.frame as usize, nframes));
        let pic = picture(ck.partial_frame(), self.settings.samplemap);
        let format = self.settings.output.format;
        let saved =
            image::write_picture(&part, format, &pic, &self.write).and_then(|()| save_state());
        stopped(match saved {
            Ok(()) => Saved::Part(part),
            Err(e) => Saved::Failed(e),
        })
    }
}

/// What a tile records of its scene: a hash of the text's hash
/// (`render::checkpoint::text_hash`) and of the contents of the files it
/// read.
pub fn scene_hash(text_hash: u64, parsed: &Parsed) -> u64 {
    let data: Vec<Vec<u8>> = parsed
        .inputs
        .iter()
        .map(|p| std::fs::read(p).unwrap_or_default())
        .collect();
    let text = text_hash.to_le_bytes();
    let mut parts = vec![&text[..]];
    parts.extend(data.iter().map(Vec::as_slice));
    checkpoint::fingerprint(&parts)
}

/// What a tile records of the settings that decide its pixels.
pub fn settings_hash(render: &crate::render::settings::RenderSettings) -> u64 {
    checkpoint::fingerprint(&[format!("{render:?}").as_bytes()])
}

/// Every file a run may write, to be checked against its inputs: the
/// report, and for an output file the resume files and each frame's
/// picture and partial picture, or its tile.
fn outputs(settings: &JobSettings) -> Vec<PathBuf> {
    let s = &settings.render;
    let work = &settings.work;
    let mut outputs: Vec<PathBuf> = settings.report_file.iter().map(PathBuf::from).collect();
    if let Some(p) = &settings.output.file {
        outputs.push(checkpoint::resume_path(p));
        let nframes = s.frames as usize;
        if let Some(spec) = work.tile {
            outputs.push(checkpoint::resume_path(&tile_path(p, spec)));
            for f in work.frames.clone() {
                let file = tile_path(&frame_path(p, f as usize, nframes), spec);
                outputs.push(checkpoint::resume_path(&file));
                outputs.push(file);
            }
        } else if settings.output.format.holds_animation() {
            outputs.push(p.clone());
        } else {
            for f in work.frames.clone() {
                let file = frame_path(p, f as usize, nframes);
                outputs.push(checkpoint::resume_path(&file));
                outputs.push(partial_path(&file));
                outputs.push(file);
            }
        }
    }
    outputs
}

/// How far an interrupted frame had got, in words.
fn how_far(ck: &Checkpoint) -> String {
    let refined = |n: u32| match n {
        1 => "1 refinement pass".to_string(),
        n => format!("{n} refinement passes"),
    };
    match (ck.round, ck.todo.len()) {
        (0, _) => format!("{:.0}% of the first pass", 100.0 * ck.progress()),
        (1, 0) => "the first pass".to_string(),
        (r, 0) => format!("the first pass and {}", refined(r - 1)),
        (r, n) => format!(
            "the first pass and {} (pass {r} has {n} pixels left)",
            refined(r - 1)
        ),
    }
}

/// The frame as the image writers take it; with `samplemap`, its alpha is
/// rayshade's sample map: opaque where the pixel was supersampled.
pub(crate) fn picture(mut frame: Frame, samplemap: bool) -> Picture {
    let supersampled = std::mem::take(&mut frame.supersampled);
    let mut pic = frame_to_picture(frame);
    if samplemap {
        sample_map(&mut pic.pixels, &supersampled);
    }
    pic
}

/// Rayshade's sample map (`-m`) in the alpha channel: opaque where the
/// pixel was supersampled.
pub(crate) fn sample_map(pixels: &mut [[f64; 4]], supersampled: &[bool]) {
    for (p, s) in pixels.iter_mut().zip(supersampled) {
        p[3] = if *s { 1.0 } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::CommandLine;
    use crate::load::{LoadOptions, load_scene};
    use crate::render::CheckpointError;

    const SCENE: &str = "screen 24 16\nlight 1 point 5 -5 5\nsphere 1 0 0 0\n";

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("rayshade-job-run-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn settings(parsed: &Parsed, out: &Path, resume: bool) -> JobSettings {
        let cli = CommandLine {
            output: Some(out.to_string_lossy().into_owned()),
            resume,
            ..Default::default()
        };
        JobSettings::resolve(&parsed.scene.settings, &cli, &mut |_| {}).unwrap()
    }

    #[test]
    fn a_job_writes_its_picture_and_says_what_it_took() {
        let dir = scratch("whole");
        let out = dir.join("a.png");
        let parsed = load_scene("s.ray", SCENE, &LoadOptions::default()).unwrap();
        let settings = settings(&parsed, &out, false);
        let source = Source {
            file: None,
            text_hash: checkpoint::text_hash(SCENE),
            parsed: &parsed,
        };
        let job = Job::prepare(source, &settings, &[]).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let frames = std::sync::Mutex::new(Vec::new());
        let summary = job
            .run(&pool, &AtomicBool::new(false), &|e| {
                if let Event::FrameStarted(f) | Event::FrameFinished(f) = e {
                    frames.lock().unwrap().push(f);
                }
            })
            .unwrap();
        assert_eq!(frames.into_inner().unwrap(), [0, 0]);
        assert!(summary.stats.shade.eye_rays >= 24 * 16);
        assert!(summary.total >= summary.render);
        assert!(out.is_file());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_pixels_told_as_they_go_end_as_the_frame() {
        let dir = scratch("told");
        let out = dir.join("a.png");
        // Sharp edges, so that refinement passes supersample some pixels.
        let scene = "screen 24 16\nsample 3\ncontrast .01 .01 .01\nlight 1 point 5 -5 5\n\
                     sphere 1 0 0 0\nplane 0 0 -1 0 0 1\n";
        let parsed = load_scene("s.ray", scene, &LoadOptions::default()).unwrap();
        let settings = settings(&parsed, &out, false);
        let (w, h) = (settings.render.width(), settings.render.height());
        let told = std::sync::Mutex::new(vec![None; w * h]);
        let refined = std::sync::atomic::AtomicUsize::new(0);
        let renderer = Renderer::new(&parsed.scene, &settings.render).unwrap();
        let (frame, stats) = renderer
            .render_frame_resumable(
                0,
                &Events(&|e| {
                    if let Event::Pixels { first, pixels } = e {
                        if pixels.len() == 1 {
                            refined.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        }
                        let mut t = told.lock().unwrap();
                        for (k, p) in pixels.iter().enumerate() {
                            t[first + k] = Some(*p);
                        }
                    }
                }),
                &AtomicBool::new(false),
                None,
            )
            .unwrap();
        let told: Vec<Pixel> = told
            .into_inner()
            .unwrap()
            .into_iter()
            .map(Option::unwrap)
            .collect();
        assert_eq!(told, frame.pixels);
        // Refinement passes told their pixels one by one (the border's
        // full sampling in the first pass counts as supersampled too).
        let refined = refined.into_inner() as u64;
        assert!(refined > 0 && refined <= stats.supersampled);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_interrupted_job_saves_its_part_and_continues_to_the_same_picture() {
        let dir = scratch("resume");
        let parsed = load_scene("s.ray", SCENE, &LoadOptions::default()).unwrap();
        let source = Source {
            file: None,
            text_hash: checkpoint::text_hash(SCENE),
            parsed: &parsed,
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let whole = dir.join("whole.png");
        let s = settings(&parsed, &whole, false);
        let job = Job::prepare(source, &s, &[]).unwrap();
        job.run(&pool, &AtomicBool::new(false), &|_| {}).unwrap();

        let out = dir.join("out.png");
        let s = settings(&parsed, &out, false);
        let job = Job::prepare(source, &s, &[]).unwrap();
        let e = job.run(&pool, &AtomicBool::new(true), &|_| {}).unwrap_err();
        let JobError::Interrupted(i) = &e else {
            panic!("{e}")
        };
        assert_eq!((i.frame, i.done.as_str()), (0, "0% of the first pass"));
        let part = dir.join("out.partial.png");
        assert!(matches!(&i.saved, Saved::Part(p) if *p == part), "{e}");
        assert!(checkpoint::resume_path(&out).is_file() && !out.exists());

        let s = settings(&parsed, &out, true);
        let job = Job::prepare(source, &s, &[]).unwrap();
        job.run(&pool, &AtomicBool::new(false), &|_| {}).unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&whole).unwrap());
        assert!(!part.exists() && !checkpoint::resume_path(&out).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn continuing_needs_the_same_scene_and_a_resume_file() {
        let dir = scratch("refusals");
        let parsed = load_scene("s.ray", SCENE, &LoadOptions::default()).unwrap();
        let source = Source {
            file: None,
            text_hash: checkpoint::text_hash(SCENE),
            parsed: &parsed,
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let out = dir.join("out.png");
        let s = settings(&parsed, &out, true);
        let job = Job::prepare(source, &s, &[]).unwrap();
        let e = job
            .run(&pool, &AtomicBool::new(false), &|_| {})
            .unwrap_err();
        assert!(
            matches!(&e, JobError::Usage(UsageError::NothingToContinue { output, .. }) if *output == out),
            "{e:?}"
        );
        let s = settings(&parsed, &out, false);
        let job = Job::prepare(source, &s, &[]).unwrap();
        job.run(&pool, &AtomicBool::new(true), &|_| {}).unwrap_err();
        // Another scene's text: its fingerprint differs.
        let other = Source {
            text_hash: checkpoint::text_hash(
                "screen 24 16\nlight 1 point 5 -5 5\nsphere 2 0 0 0\n",
            ),
            ..source
        };
        let s = settings(&parsed, &out, true);
        let job = Job::prepare(other, &s, &[]).unwrap();
        let e = job
            .run(&pool, &AtomicBool::new(false), &|_| {})
            .unwrap_err();
        assert!(
            matches!(
                &e,
                JobError::Usage(UsageError::Resume {
                    source: CheckpointError::Fingerprint,
                    ..
                })
            ),
            "{e:?}"
        );
        assert!(e.to_string().starts_with("cannot continue from "), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn how_far_a_frame_got_is_said_in_words() {
        let mut ck = Checkpoint::new(0, 2, 2);
        ck.states[0] = crate::render::PixState::Super;
        assert_eq!(how_far(&ck), "25% of the first pass");
        ck.round = 1;
        assert_eq!(how_far(&ck), "the first pass");
        ck.round = 2;
        assert_eq!(how_far(&ck), "the first pass and 1 refinement pass");
        ck.round = 3;
        ck.todo = vec![1, 2];
        assert_eq!(
            how_far(&ck),
            "the first pass and 2 refinement passes (pass 3 has 2 pixels left)"
        );
    }
}
