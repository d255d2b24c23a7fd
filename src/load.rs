//! Loading a scene: preprocessing and parsing, the part of the pipeline a
//! library user calls first.

use crate::lang::cpp::{self, CppOptions, Preprocessed};
use crate::lang::diag::Diagnostic;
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

#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    pub preprocessor: Preprocessor,
    pub parse: ParseOptions,
}

impl SourceMap for Preprocessed {
    fn location(&self, pos: Pos) -> crate::lang::diag::Location {
        Preprocessed::location(self, pos.line, pos.col, pos.len)
    }
}

/// Preprocesses and parses scene `text`; `name` is the file name used in
/// messages and for resolving `#include` ("-" for standard input). Warnings
/// of both stages are in the result.
pub fn load_scene(name: &str, text: &str, opts: &LoadOptions) -> Result<Parsed, Diagnostic> {
    let (pre, mut warnings) = match &opts.preprocessor {
        Preprocessor::Builtin(c) => cpp::preprocess(name, text, c)?,
        Preprocessor::External(prog, c) => {
            if name == "-" {
                return Err(Diagnostic::error(
                    "an external preprocessor needs the scene in a file, not on standard input",
                    None,
                ));
            }
            (cpp::preprocess_external(prog, std::path::Path::new(name), c)?, Vec::new())
        }
        Preprocessor::Off => (Preprocessed::identity(name, text.to_string()), Vec::new()),
    };
    let mut parsed = parser::parse(&pre.text, &pre, &opts.parse)?;
    warnings.append(&mut parsed.warnings);
    parsed.warnings = warnings;
    Ok(parsed)
}
