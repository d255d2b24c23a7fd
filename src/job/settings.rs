//! Every setting of a run, merged in one place: the command line over the
//! scene file over the defaults. The render's own settings are
//! `render::settings`'s; this adds what the run decides around the render:
//! how much it says, where the pictures go, the report's file, alpha.

use std::ops::Range;

use crate::image::Format;
use crate::render::band::DEFAULT_MARGIN;
use crate::render::settings::{Overrides, RenderSettings};
use crate::scene::FileSettings;

use super::output::{Output, choose_output};
use super::tile::TileSpec;
use super::{JobError, UsageError};

/// What the command line asked for, as plain data: the command's parser
/// fills it, another program can too (`Default` asks for nothing). Like
/// `Overrides`, it holds what was given, not what it comes to.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CommandLine {
    /// What concerns the render itself.
    pub render: Overrides,
    /// `-O`: the output's name, `-` for standard output.
    pub output: Option<String>,
    /// `--format`.
    pub format: Option<Format>,
    /// `-q`.
    pub quiet: bool,
    /// `-v`.
    pub verbose: bool,
    /// `-V`: the report's file (which makes the run verbose too).
    pub report_file: Option<String>,
    /// How often `-a` was given: each toggles alpha.
    pub alpha_toggles: u32,
    /// `-m`: alpha shows which pixels were supersampled.
    pub samplemap: bool,
    /// `-c`: continue an interrupted render.
    pub resume: bool,
    /// `--continue-if-saved`: continue an interrupted render if its state
    /// was saved and is this render's, else start afresh.
    pub resume_if_saved: bool,
    /// `--tile I/N`: render tile I of N of each frame.
    pub tile: Option<TileSpec>,
    /// `--tiles N`: with `task`, each frame is cut into N tiles.
    pub tiles: Option<usize>,
    /// `--task K`: render only the K-th (from 0) of the run's frames, or
    /// of its tiles, frame by frame.
    pub task: Option<u64>,
    /// `--tile-margin`: rows rendered beyond each side of a tile.
    pub tile_margin: Option<usize>,
}

impl CommandLine {
    /// Whether the run is quiet. Asked on its own as soon as the scene is
    /// parsed: its warnings are printed, or not, before the other settings
    /// are resolved (and any of them found wrong).
    pub fn quiet(&self, file: &FileSettings) -> bool {
        self.quiet || file.report.quiet
    }
}

/// The settings of a run, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct JobSettings {
    pub render: RenderSettings,
    /// No warnings, no progress, no closing line.
    pub quiet: bool,
    /// Rayshade's report: settings before the render, statistics after.
    pub verbose: bool,
    pub output: Output,
    /// Where the report and the progress lines go (else standard error).
    pub report_file: Option<String>,
    /// Whether the pictures have an alpha channel.
    pub alpha: bool,
    pub samplemap: bool,
    /// How often `-a` was given (a tile records it: the merged picture's
    /// format decides the alpha it toggles).
    pub alpha_toggles: u32,
    pub resume: bool,
    pub resume_if_saved: bool,
    pub work: Work,
}

/// What part of the run this process renders: the run's frames, or one of
/// them (a task of an array job), each whole or one tile of it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Work {
    /// The frames rendered.
    pub frames: Range<i32>,
    /// The task that picked them, if one did: its files are then its own
    /// (the resume file too), so that tasks never share one.
    pub task: Option<u64>,
    /// The tile of each frame rendered; `None` for whole frames.
    pub tile: Option<TileSpec>,
    /// Rows rendered beyond each side of a tile.
    pub margin: usize,
}

impl Work {
    /// The run's frames, whole.
    pub fn all(render: &RenderSettings) -> Work {
        Work {
            frames: render.start_frame..render.start_frame + render.frames,
            task: None,
            tile: None,
            margin: DEFAULT_MARGIN,
        }
    }

    /// Picks the work from what the command line asked: `--task` picks a
    /// frame (and the tile, with `--tiles`), `--tile` a tile of each frame.
    fn resolve(
        cli: &CommandLine,
        render: &RenderSettings,
        output: &Output,
    ) -> Result<Work, UsageError> {
        let mut work = Work {
            margin: cli.tile_margin.unwrap_or(DEFAULT_MARGIN),
            tile: cli.tile,
            ..Work::all(render)
        };
        let count = cli.tile.map(|t| t.count).or(cli.tiles);
        if let Some(count) = count {
            let rows = render.height();
            if count == 0 || count > rows {
                return Err(UsageError::TooManyTiles { tiles: count, rows });
            }
            if output.file.is_none() {
                return Err(UsageError::TileNeedsFile);
            }
        }
        if let Some(task) = cli.task {
            let tiles = count.unwrap_or(1) as u64;
            let total = render.frames as u64 * tiles;
            if task >= total {
                return Err(UsageError::TaskOutOfRange {
                    task,
                    frames: render.frames as u64,
                    tiles,
                });
            }
            if output.file.is_none() {
                return Err(UsageError::TaskNeedsFile);
            }
            if count.is_none() && output.format.holds_animation() && render.frames > 1 {
                return Err(UsageError::TaskInOneFile);
            }
            let frame = render.start_frame + (task / tiles) as i32;
            work.frames = frame..frame + 1;
            work.task = Some(task);
            if let Some(count) = cli.tiles {
                work.tile = Some(TileSpec {
                    index: (task % tiles) as usize + 1,
                    count,
                });
            }
        }
        Ok(work)
    }
}

impl JobSettings {
    /// Resolves the settings of a run. `warn` is told (unless the run is
    /// quiet) where the command line overrules the file in a way worth
    /// saying, as it is found: before a later setting may turn out wrong.
    pub fn resolve(
        file: &FileSettings,
        cli: &CommandLine,
        warn: &mut dyn FnMut(&str),
    ) -> Result<JobSettings, JobError> {
        let quiet = cli.quiet(file);
        let render = RenderSettings::resolve(file, &cli.render).map_err(UsageError::Render)?;
        if let (Some(_), Some(f), false) = (&cli.output, &file.outfile, quiet) {
            warn(&format!(
                "warning: ignoring output file name \"{f}\" (-O given)"
            ));
        }
        let output = choose_output(
            cli.output.as_deref(),
            file.outfile.as_deref(),
            cli.format,
            render.frames as usize,
        )
        .map_err(UsageError::Output)?;
        let alpha = alpha_for(output.format, cli.alpha_toggles, cli.samplemap);
        let work = Work::resolve(cli, &render, &output)?;
        Ok(JobSettings {
            render,
            quiet,
            verbose: cli.verbose || cli.report_file.is_some() || file.report.verbose,
            report_file: cli.report_file.clone().or_else(|| file.report.file.clone()),
            output,
            alpha,
            samplemap: cli.samplemap,
            alpha_toggles: cli.alpha_toggles,
            resume: cli.resume,
            resume_if_saved: cli.resume_if_saved,
            work,
        })
    }
}

/// Whether pictures in `format` have an alpha channel when `-a` was given
/// `toggles` times (and `-m` asks for the sample map, which is alpha).
pub fn alpha_for(format: Format, toggles: u32, samplemap: bool) -> bool {
    samplemap || default_alpha(format) ^ (toggles % 2 == 1)
}

/// Rayshade writes alpha in its RLE files by default (and `-a` toggles
/// it); formats that are usually viewed directly (PNG, PPM, mtv) have none
/// by default, so the background shows as rendered.
fn default_alpha(format: Format) -> bool {
    matches!(format, Format::Rle | Format::Exr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::OutputError;
    use crate::render::RenderError;
    use crate::scene::ReportSpec;

    fn resolve(file: &FileSettings, cli: &CommandLine) -> (JobSettings, Vec<String>) {
        let mut warnings = Vec::new();
        let s = JobSettings::resolve(file, cli, &mut |w| warnings.push(w.to_string())).unwrap();
        (s, warnings)
    }

    fn to(name: &str) -> CommandLine {
        CommandLine {
            output: Some(name.into()),
            ..Default::default()
        }
    }

    #[test]
    fn quiet_and_verbose_come_from_either() {
        let file = FileSettings::default();
        let (s, _) = resolve(&file, &to("a.png"));
        assert!(!s.quiet && !s.verbose);
        let loud = FileSettings {
            report: ReportSpec {
                quiet: true,
                verbose: true,
                ..Default::default()
            },
            ..Default::default()
        };
        let (s, _) = resolve(&loud, &to("a.png"));
        assert!(s.quiet && s.verbose, "the file's report asks for both");
        let cli = CommandLine {
            quiet: true,
            verbose: true,
            ..to("a.png")
        };
        let (s, _) = resolve(&file, &cli);
        assert!(s.quiet && s.verbose, "so does the command line");
    }

    #[test]
    fn the_command_line_report_wins_and_makes_the_run_verbose() {
        let file = FileSettings {
            report: ReportSpec {
                file: Some("file.txt".into()),
                ..Default::default()
            },
            ..Default::default()
        };
        let (s, _) = resolve(&file, &to("a.png"));
        assert_eq!(s.report_file.as_deref(), Some("file.txt"));
        assert!(!s.verbose, "the file's report name alone is not -v");
        let cli = CommandLine {
            report_file: Some("cli.txt".into()),
            ..to("a.png")
        };
        let (s, _) = resolve(&file, &cli);
        assert_eq!(s.report_file.as_deref(), Some("cli.txt"));
        assert!(s.verbose, "-V is verbose");
    }

    #[test]
    fn the_command_line_output_wins_with_a_warning_unless_quiet() {
        let file = FileSettings {
            outfile: Some("file.rle".into()),
            ..Default::default()
        };
        let (s, w) = resolve(&file, &CommandLine::default());
        assert_eq!(s.output.file.as_deref(), Some("file.rle".as_ref()));
        assert!(w.is_empty());
        let (s, w) = resolve(&file, &to("cli.ppm"));
        assert_eq!(
            (s.output.file.as_deref(), s.output.format),
            (Some("cli.ppm".as_ref()), Format::Ppm)
        );
        assert_eq!(
            w,
            ["warning: ignoring output file name \"file.rle\" (-O given)"]
        );
        let quiet = CommandLine {
            quiet: true,
            ..to("cli.ppm")
        };
        assert!(resolve(&file, &quiet).1.is_empty());
    }

    #[test]
    fn alpha_defaults_by_format_and_toggles() {
        let alpha = |name: &str, toggles: u32, samplemap: bool| {
            let cli = CommandLine {
                alpha_toggles: toggles,
                samplemap,
                ..to(name)
            };
            resolve(&FileSettings::default(), &cli).0.alpha
        };
        assert!(!alpha("a.png", 0, false) && !alpha("a.ppm", 0, false));
        assert!(alpha("a.rle", 0, false) && alpha("a.exr", 0, false));
        assert!(alpha("a.png", 1, false) && !alpha("a.rle", 1, false));
        assert!(!alpha("a.png", 2, false), "two toggles cancel");
        assert!(alpha("a.rle", 1, true), "the sample map needs alpha");
    }

    #[test]
    fn a_task_picks_a_frame_and_with_tiles_a_tile_of_it() {
        let cli = |task, tiles| CommandLine {
            render: Overrides {
                start_frame: Some(5),
                frames: Some(3),
                ..Default::default()
            },
            task: Some(task),
            tiles,
            ..to("a.png")
        };
        let (s, _) = resolve(&FileSettings::default(), &cli(6, Some(4)));
        assert_eq!(s.work.frames, 6..7, "task 6 of 3 frames x 4 tiles");
        assert_eq!(s.work.tile, Some(TileSpec { index: 3, count: 4 }));
        assert_eq!(
            (s.render.start_frame, s.render.frames),
            (5, 3),
            "the run's frames stay"
        );
        let (s, _) = resolve(&FileSettings::default(), &cli(2, None));
        assert_eq!((s.work.frames, s.work.tile), (7..8, None));
        let e = JobSettings::resolve(&FileSettings::default(), &cli(12, Some(4)), &mut |_| {})
            .unwrap_err();
        assert!(
            matches!(
                &e,
                JobError::Usage(UsageError::TaskOutOfRange {
                    task: 12,
                    frames: 3,
                    tiles: 4
                })
            ),
            "{e:?}"
        );
        let rle = CommandLine {
            output: Some("a.rle".into()),
            ..cli(1, None)
        };
        let e = JobSettings::resolve(&FileSettings::default(), &rle, &mut |_| {}).unwrap_err();
        assert!(
            matches!(&e, JobError::Usage(UsageError::TaskInOneFile)),
            "{e:?}"
        );
        let all = CommandLine {
            tile: Some(TileSpec { index: 2, count: 2 }),
            tile_margin: Some(8),
            ..to("a.png")
        };
        let (s, _) = resolve(&FileSettings::default(), &all);
        assert_eq!((s.work.frames, s.work.margin), (0..1, 8));
    }

    #[test]
    fn a_wrong_setting_is_a_usage_error() {
        let cli = CommandLine {
            render: Overrides {
                resolution: Some((0, 10)),
                ..Default::default()
            },
            ..to("a.png")
        };
        let e = JobSettings::resolve(&FileSettings::default(), &cli, &mut |_| {}).unwrap_err();
        assert!(
            matches!(
                &e,
                JobError::Usage(UsageError::Render(RenderError::ResolutionTooSmall {
                    xres: 0,
                    yres: 10
                }))
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("invalid resolution"), "{e}");
        let e =
            JobSettings::resolve(&FileSettings::default(), &to("a.img"), &mut |_| {}).unwrap_err();
        assert!(
            matches!(&e, JobError::Usage(UsageError::Output(OutputError::UnknownFormat(n))) if n == "a.img"),
            "{e:?}"
        );
        assert!(e.to_string().contains("image format"), "{e}");
    }
}
