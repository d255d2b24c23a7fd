//! Loading a scene: preprocessing and parsing, the part of the pipeline a
//! library user calls first.

use crate::lang::cpp::{self, CppOptions, Preprocessed};
use std::borrow::Cow;
use std::sync::{Arc, OnceLock};

use crate::lang::diag::{Diagnostic, Location};
use crate::lang::lexer::{Pos, SourceMap};
use crate::lang::parser::{self, ParseOptions, Parsed};

/// How the input goes through the C preprocessor.
#[derive(Clone, Debug)]
pub enum Preprocessor {
    /// The built-in one (the default).
    Builtin(CppOptions),
    /// An external program (`--cpp`), given -D/-U/-I options and the file.
    External(String, CppOptions),
    /// None (`-u`).
    Off,
}

impl Default for Preprocessor {
    fn default() -> Preprocessor {
        Preprocessor::Builtin(CppOptions::default())
    }
}

/// The language a scene file is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum InputFormat {
    /// Rayshade 4.0's own.
    Ray,
    /// Eric Haines' Neutral File Format, converted as rayshade's
    /// `nff2shade.awk` converted it (`convert::nff`).
    Nff,
    /// Rayshade 3.0, converted to 4.0 first (`convert::rs3`).
    Rs3,
}

impl InputFormat {
    /// Every format, in the order the command line lists them.
    pub const ALL: &[InputFormat] = &[InputFormat::Ray, InputFormat::Nff, InputFormat::Rs3];

    /// The name `--input` takes.
    pub fn name(self) -> &'static str {
        match self {
            InputFormat::Ray => "ray",
            InputFormat::Nff => "nff",
            InputFormat::Rs3 => "rs3",
        }
    }

    pub fn from_name(name: &str) -> Option<InputFormat> {
        InputFormat::ALL.iter().copied().find(|f| f.name() == name)
    }

    /// The format a file's name says: `.nff` (in any case) is NFF, any
    /// other name (standard input's `-` too) rayshade's language.
    pub fn of_file(name: &str) -> InputFormat {
        let ext = std::path::Path::new(name)
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("");
        if ext.eq_ignore_ascii_case("nff") {
            InputFormat::Nff
        } else {
            InputFormat::Ray
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    pub preprocessor: Preprocessor,
    pub parse: ParseOptions,
    /// The scene's language; `None` goes by the file name
    /// (`InputFormat::of_file`).
    pub format: Option<InputFormat>,
}

impl SourceMap for Preprocessed {
    fn location(&self, pos: Pos) -> Location {
        Preprocessed::location(self, pos.line, pos.col, pos.len)
    }
}

/// Text parsed as it is, its lines those of the file `name`: no copy of
/// it is made, and where its lines start is only worked out for the first
/// message.
struct Plain<'t> {
    name: Arc<str>,
    text: &'t str,
    line_starts: OnceLock<Vec<usize>>,
}

impl SourceMap for Plain<'_> {
    fn location(&self, pos: Pos) -> Location {
        let starts = self.line_starts.get_or_init(|| cpp::line_starts(self.text));
        Location {
            file: self.name.clone(),
            line: pos.line,
            col: pos.col,
            len: pos.len.max(1),
            text: cpp::line_text(self.text, starts, pos.line),
        }
    }
}

/// No `#`, `//`, `__`, or backslash at a line's end: nothing for the
/// preprocessor to do.
fn nothing_to_preprocess(text: &str) -> bool {
    // Scenes to which this applies can be large: two fast scans, for one
    // byte and then for the first bytes of the pairs.
    let b = text.as_bytes();
    if memchr::memchr(b'#', b).is_some() {
        return false;
    }
    !memchr::memchr3_iter(b'/', b'_', b'\\', b).any(|i| {
        matches!(
            (b[i], b.get(i + 1)),
            (b'/', Some(b'/')) | (b'_', Some(b'_')) | (b'\\', Some(b'\n' | b'\r'))
        )
    })
}

/// Preprocesses and parses scene `text`; `name` is the file name used in
/// messages and for resolving `#include` ("-" for standard input). Warnings
/// of both stages are in the result. A scene in another format (by
/// `opts.format`, else by the name) is converted first, and its messages
/// point into its own text.
pub fn load_scene(name: &str, text: &str, opts: &LoadOptions) -> Result<Parsed, Diagnostic> {
    // Editors on some systems start UTF-8 files with a byte-order mark.
    let text = text.strip_prefix(BOM).unwrap_or(text);
    load_text(name, Cow::Borrowed(text), opts)
}

const BOM: char = '\u{feff}';

/// A scene loaded by `load_scene_owned`: what was parsed, and the hash of
/// the text it was parsed from (`render::checkpoint::text_hash`), which
/// is what a resume file or a tile keeps of the text.
#[derive(Debug)]
pub struct Loaded {
    pub parsed: Parsed,
    pub text_hash: u64,
}

/// `load_scene` for a text it may free as soon as it is done with it:
/// before the World's hierarchy is built (and, when the text goes
/// through the preprocessor, before the preprocessor's output is parsed),
/// the moment when loading a large generated scene needs the most memory.
/// The hash of the text, all that a render needs of it afterwards, is
/// taken first.
pub fn load_scene_owned(
    name: &str,
    mut text: String,
    opts: &LoadOptions,
) -> Result<Loaded, Diagnostic> {
    let text_hash = crate::render::checkpoint::text_hash(&text);
    if text.starts_with(BOM) {
        text.drain(..BOM.len_utf8());
    }
    let parsed = load_text(name, Cow::Owned(text), opts)?;
    Ok(Loaded { parsed, text_hash })
}

/// Loads `text` (without a byte-order mark) in its format, dropping an
/// owned text as soon as it is no longer needed.
fn load_text(name: &str, text: Cow<'_, str>, opts: &LoadOptions) -> Result<Parsed, Diagnostic> {
    match opts.format.unwrap_or_else(|| InputFormat::of_file(name)) {
        InputFormat::Ray => load_ray(name, text, opts),
        InputFormat::Nff => load_nff(name, text, opts),
        InputFormat::Rs3 => load_rs3(name, text, opts),
    }
}

/// NFF converted to rayshade text, which is parsed as it is: NFF has no
/// preprocessor, and the converter writes nothing for one to do.
fn load_nff(name: &str, text: Cow<'_, str>, opts: &LoadOptions) -> Result<Parsed, Diagnostic> {
    let converted = crate::convert::nff::convert(name, &text, &opts.parse.cancel)?;
    let map = converted.source_map(name, &text);
    let unbuilt = parser::parse_unbuilt(&converted.text, &map, &opts.parse)?;
    drop(map);
    let mut warnings = converted.warnings;
    drop((converted.text, text));
    let mut parsed = unbuilt.build()?;
    warnings.append(&mut parsed.warnings);
    parsed.warnings = warnings;
    Ok(parsed)
}

fn load_ray(name: &str, text: Cow<'_, str>, opts: &LoadOptions) -> Result<Parsed, Diagnostic> {
    let plain = match &opts.preprocessor {
        // Text with nothing for the preprocessor to do (no directive, no
        // `//` comment, no line splice, no predefined macro, no -D) is passed
        // through as is: generated scenes are often large and plain.
        Preprocessor::Builtin(c) => c.defines.is_empty() && nothing_to_preprocess(&text),
        Preprocessor::External(..) => false,
        Preprocessor::Off => true,
    };
    if plain {
        let map = Plain {
            name: name.into(),
            text: &text,
            line_starts: OnceLock::new(),
        };
        let unbuilt = parser::parse_unbuilt(&text, &map, &opts.parse)?;
        drop(map);
        drop(text);
        return unbuilt.build();
    }
    // The text is dropped once preprocessed; an owned one is kept by the
    // preprocessor, for its messages, without a copy.
    let (mut pre, mut warnings) = match (&opts.preprocessor, text) {
        (Preprocessor::Builtin(c), Cow::Owned(text)) => cpp::preprocess_owned(name, text, c)?,
        (Preprocessor::Builtin(c), Cow::Borrowed(text)) => cpp::preprocess(name, text, c)?,
        (Preprocessor::External(prog, c), _) => {
            if name == "-" {
                return Err(Diagnostic::error(
                    "an external preprocessor needs the scene in a file, not on standard input",
                    None,
                ));
            }
            (
                cpp::preprocess_external(prog, std::path::Path::new(name), c)?,
                Vec::new(),
            )
        }
        (Preprocessor::Off, _) => unreachable!("plain text is parsed above"),
    };
    let unbuilt = parser::parse_unbuilt(&pre.text, &pre, &opts.parse)?;
    let includes = std::mem::take(&mut pre.includes);
    drop(pre);
    let mut parsed = unbuilt.build()?;
    warnings.append(&mut parsed.warnings);
    parsed.warnings = warnings;
    let data_files = std::mem::take(&mut parsed.inputs);
    parsed.inputs = includes;
    parsed.inputs.extend(data_files);
    Ok(parsed)
}

/// A Rayshade 3.0 scene: converted, then loaded as 4.0 under the same
/// name (so that `#include` finds its files), with the conversion's
/// warnings first. Messages of the conversion point into the 3.0 file;
/// those of the 4.0 text say where it came from.
fn load_rs3(name: &str, text: Cow<'_, str>, opts: &LoadOptions) -> Result<Parsed, Diagnostic> {
    let converted = crate::convert::rs3::convert(name, &text)?;
    drop(text);
    let opts = LoadOptions {
        format: Some(InputFormat::Ray),
        ..opts.clone()
    };
    let mut parsed = load_text(name, Cow::Owned(converted.text), &opts).map_err(|mut d| {
        d.note = Some(format!(
            "in the 4.0 text converted from the 3.0 scene (`rsconvert {name}` shows it)"
        ));
        d
    })?;
    let mut warnings = converted.warnings;
    warnings.append(&mut parsed.warnings);
    parsed.warnings = warnings;
    Ok(parsed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rayshade_3_0_scenes_are_converted_first() {
        let old = "surface red .1 0 0 .8 0 0 0 0 0 0 0 0 1\nsphere red 1 0 0 0 rotate 0 0 1 90\nadaptive 9\n";
        let opts = LoadOptions {
            format: Some(InputFormat::Rs3),
            ..Default::default()
        };
        let parsed = load_scene("old.ray", old, &opts).unwrap();
        assert_eq!(parsed.scene.world_children().len(), 1);
        let w = &parsed.warnings[0];
        assert_eq!(w.loc.as_ref().map(|l| l.line), Some(3), "{w}");
        let e = load_scene("old.ray", "sphere red 1 0 0 eyep\n", &opts).unwrap_err();
        assert_eq!(e.loc.unwrap().line, 1, "the 3.0 file's line");
        // Read as 4.0, the same text fails.
        assert!(load_scene("old.ray", old, &LoadOptions::default()).is_err());
    }

    /// A text handed over (and freed before the hierarchy is built) loads
    /// as the same text lent does, in every format, with the same
    /// warnings and errors, and the hash of the text as it was given.
    #[test]
    fn an_owned_text_loads_as_a_lent_one() {
        let opts = LoadOptions::default();
        let rs3 = LoadOptions {
            format: Some(InputFormat::Rs3),
            ..Default::default()
        };
        for (name, text, opts) in [
            (
                "a.ray",
                "sphere 1 0 0 0\nbox 0 0 0 1 1 1\nsurface s\nsurface s\n",
                &opts,
            ),
            (
                "b.ray",
                "#define R 2\nsphere R 0 0 0 // c\ntriangle 0 0 0 1 0 0 0 1 0\n",
                &opts,
            ),
            ("c.nff", "l 1 2 3\ns 0 0 0 1\n", &opts),
            ("d.ray", "\u{feff}sphere 1 0 0 0\n", &opts),
            (
                "e.ray",
                "surface red .1 0 0 .8 0 0 0 0 0 0 0 0 1\nsphere red 1 0 0 0\n",
                &rs3,
            ),
        ] {
            let lent = load_scene(name, text, opts).unwrap();
            let owned = load_scene_owned(name, text.to_string(), opts).unwrap();
            assert_eq!(owned.text_hash, crate::render::checkpoint::text_hash(text));
            let p = &owned.parsed;
            assert_eq!(
                p.scene.world.prim_count(),
                lent.scene.world.prim_count(),
                "{name}"
            );
            assert_eq!(p.scene.world.bounds(), lent.scene.world.bounds(), "{name}");
            assert_eq!(p.scene.lights.len(), lent.scene.lights.len(), "{name}");
            let said = |w: &[Diagnostic]| w.iter().map(|d| d.to_string()).collect::<Vec<_>>();
            assert_eq!(said(&p.warnings), said(&lent.warnings), "{name}");
            assert_eq!(p.inputs, lent.inputs, "{name}");
        }
        for (name, text) in [
            ("f.ray", "light 1 point 0 0 1\n\n"),
            ("g.ray", "#define X\nlight 1 point 0 0 1\n"),
            ("h.ray", "sphere 1 0 0 0\nbox 1 2\n"),
        ] {
            let lent = load_scene(name, text, &opts).unwrap_err();
            let owned = load_scene_owned(name, text.to_string(), &opts).unwrap_err();
            assert_eq!(owned.to_string(), lent.to_string(), "{name}");
            assert!(owned.loc.is_some(), "{name}: {owned}");
        }
    }

    #[test]
    fn plain_text_skips_the_preprocessor_with_the_same_result() {
        assert!(nothing_to_preprocess("sphere 1 0 0 0 /* c */\n"));
        assert!(nothing_to_preprocess(
            "sphere my_surf 1 0 0 0 /* a/b */ _x\\y\n"
        ));
        for busy in [
            "#define X 1\n",
            "sphere 1 0 0 0 // c\n",
            "sph\\\nere\n",
            "sph\\\r\nere\n",
            "sphere (__LINE__) 0 0 0\n",
            "sphere 1 0 0 0 /* a */ __\n",
        ] {
            assert!(!nothing_to_preprocess(busy), "{busy:?}");
        }
        let opts = LoadOptions::default();
        let a = load_scene("a.ray", "sphere 1 0 0 0 /* c */\nbox 0 0 0 1 1 1\n", &opts).unwrap();
        assert_eq!(a.scene.world_children().len(), 2);
        let bom = load_scene("a.ray", "\u{feff}sphere 1 0 0 0\n", &opts).unwrap();
        assert_eq!(
            bom.scene.world_children().len(),
            1,
            "a byte-order mark is skipped"
        );
        let e = load_scene("a.ray", "sphere 1 0 0 0\n\nbox 1 2\n", &opts).unwrap_err();
        assert_eq!(e.loc.unwrap().line, 4, "positions still map to the file");
    }

    #[test]
    fn a_set_cancel_flag_stops_both_stages() {
        use crate::cancel::{Cancel, INTERRUPTED};
        use std::sync::Arc;
        use std::sync::atomic::AtomicBool;
        let cancel = Cancel::new(Arc::new(AtomicBool::new(true)));
        let scene: String = "sphere 1 0 0 0\n".repeat(10_000);
        let parse = ParseOptions {
            cancel: cancel.clone(),
            ..Default::default()
        };
        // Plain text goes straight to the parser.
        let plain = LoadOptions {
            parse: parse.clone(),
            ..Default::default()
        };
        let e = load_scene("a.ray", &scene, &plain).unwrap_err();
        assert_eq!(e.message, INTERRUPTED);
        // A directive sends it through the preprocessor first.
        let cpp = LoadOptions {
            preprocessor: Preprocessor::Builtin(CppOptions {
                cancel,
                ..Default::default()
            }),
            ..Default::default()
        };
        let e = load_scene("a.ray", &format!("#define R 1\n{scene}"), &cpp).unwrap_err();
        assert_eq!(e.message, INTERRUPTED);
        // Unset, the same scene loads.
        assert!(load_scene("a.ray", &scene, &LoadOptions::default()).is_ok());
    }

    #[test]
    fn input_formats_go_by_name_unless_given() {
        for (name, format) in [
            ("a.nff", InputFormat::Nff),
            ("dir/B.NFF", InputFormat::Nff),
            ("a.ray", InputFormat::Ray),
            ("a.nff.ray", InputFormat::Ray),
            ("nff", InputFormat::Ray),
            ("-", InputFormat::Ray),
        ] {
            assert_eq!(InputFormat::of_file(name), format, "{name}");
        }
        for &f in InputFormat::ALL {
            assert_eq!(InputFormat::from_name(f.name()), Some(f));
        }
        assert_eq!(InputFormat::from_name("obj"), None);

        let nff = "l 1 2 3\ns 0 0 0 1\n";
        let by_name = load_scene("a.nff", nff, &LoadOptions::default()).unwrap();
        assert_eq!(by_name.scene.lights.len(), 1);
        assert_eq!(by_name.scene.world_children().len(), 1);
        let nff_opts = LoadOptions {
            format: Some(InputFormat::Nff),
            ..Default::default()
        };
        let stdin = load_scene("-", nff, &nff_opts).unwrap();
        assert_eq!(stdin.scene.lights.len(), 1);
        // Read as rayshade's language, NFF is a syntax error.
        let ray = LoadOptions {
            format: Some(InputFormat::Ray),
            ..Default::default()
        };
        assert!(load_scene("a.nff", nff, &ray).is_err());
    }

    #[test]
    fn nff_messages_point_into_the_nff_file() {
        let e = load_scene(
            "a.nff",
            "\u{feff}s 0 0 0 1\nsphere 1\n",
            &LoadOptions::default(),
        )
        .unwrap_err();
        let loc = e.loc.unwrap();
        assert_eq!((&*loc.file, loc.line, loc.col), ("a.nff", 2, 1));
        assert_eq!(e.message, "unknown NFF entity `sphere`");
        // A warning of the parser's, on an object it dropped.
        let p = load_scene("a.nff", "s 0 0 0 1\n\ns 1 1 1 0\n", &LoadOptions::default()).unwrap();
        assert_eq!(p.scene.world_children().len(), 1);
        let loc = p.warnings[0].loc.as_ref().unwrap();
        assert_eq!((loc.line, loc.text.as_deref()), (3, Some("s 1 1 1 0")));
    }
}
