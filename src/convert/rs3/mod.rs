//! Rayshade 3.0 scenes to Rayshade 4.0 (the `rsconvert` of rayshade 4.0's
//! distribution, and `rayshade --input rs3`).
//!
//! The 3.0 file is read whole into a tree (its grammar is 3.0's
//! `input_yacc.y`), then written as 4.0 text that renders what the 3.0
//! scene meant. Comments, blank lines and preprocessor lines are kept
//! where they were; the preprocessor itself does not run (4.0 runs it on
//! the output). A 3.0 construct that 4.0 lacks gets a warning naming its
//! place when the conversion can go on, and an error otherwise; none is
//! dropped without a word.
//!
//! | 3.0 | 4.0 |
//! | --- | --- |
//! | `eyep v`, `lookp v`, `up v`, `fov h [v]`, `aperture r`, `focaldist d`, `background c`, `maxdepth n`, `cutoff t`, `outfile f` | the same |
//! | `eyep v TRANSFORMS` | `eyep` at the transformed point (4.0 ignores transformations there) |
//! | `screen x y`, `resolution x y` | `screen x y` |
//! | `adaptive N` (pixels halved up to N times) | `sample 2^N` (at most 5, the 4.0 maximum, with a warning) |
//! | `jittered` (every pixel `samples`² jittered rays) | `contrast 0 0 0`, so that 4.0's adaptive sampler takes every sample |
//! | `samples N` with `jittered` | `sample N` |
//! | `samples N` without (extended lights' sampling) | a comment and a warning: no 4.0 setting |
//! | `adaptive`, `contrast` with `jittered` | a comment and a warning: no effect in 3.0 either |
//! | `contrast r g b` | the same |
//! | `light I point v`, `light I directional v` | the same |
//! | `light I extended v r` | `light I extended r v` |
//! | `surface NAME amb diff spec coef refl transp index [translu stcoef]` | `surface NAME` with `ambient`, `diffuse`, `specular`, `specpow`, `reflect`, `transp`, `index`, `translu` (zero parts left out) |
//! | … its `refl` | 4.0 multiplies reflections by the specular colour: `reflect refl/s` for a grey specular colour s; `specular 1 1 1 specpow 0` when there were no highlights; a warning when the colour is not grey |
//! | … its specular power 0 | no highlights (4.0's default power is 15, so it is not left out) |
//! | … its `translu stcoef` | `translu translu DIFFUSE stcoef`, and `body SPECULAR` (3.0 used those colours); warnings where 4.0's translucency differs |
//! | `sphere S r c` | the same |
//! | `box S c h` (centre, half-size) | `box S c-h c+h` (two corners) |
//! | `plane S n p` | `plane S p n` |
//! | `cylinder S b a r` (closed) | `list cylinder S r b a disc S r b b-a disc S r a a-b end` |
//! | `cone S b a rb ra` (closed) | `list cone S rb b ra a` with discs closing its ends `end` |
//! | `triangle S p1 p2 p3`, `triangle S p1 n1 p2 n2 p3 n3`, `poly S p...`, `heightfield S f` | the same |
//! | `superq S c h p` | power 2: `sphere S 1 0 0 0 scale h translate c`; other powers: a `list` of smooth triangles on the surface, with a warning |
//! | `translate v`, `scale v` | the same |
//! | `rotate axis θ` | `rotate axis -θ` (4.0 turns the other way) |
//! | `transform` with 9 or 12 numbers (columns) | `transform` with the 3x3 matrix transposed (rows), translation kept |
//! | `texture checker S`, `blotch m S`, `bump s`, `marble [map]`, `fbm o s H λ n t [map]`, `fbmbump o s H λ n`, `wood`, `gloss g` | the same |
//! | a primitive with transformations and textures | `list PRIM TEXTURES end TRANSFORMS`: 3.0 evaluated textures before the primitive's transformations, 4.0 after |
//! | textures on an instance or a definition whose contents are transformed | kept, with a warning: 3.0 evaluated them in each primitive's own coordinates |
//! | `define N ... defend [TEXTURES]` | `name N list ... end [TEXTURES]`, or `name N grid x y z ... end` when the block said `grid x y z` |
//! | `list`, `grid x y z` inside a definition | the aggregate's type, above |
//! | `list`, `grid x y z` outside one (the World's type) | a comment (a warning for `grid`): 4.0 has no such setting, and the picture is the same |
//! | `object N TRANSFORMS TEXTURES` | the same (with the `list` above when it has both) |
//! | `fog thinness c` | `atmosphere fog c thinness thinness thinness` |
//! | `mist c trans zero scale` | `atmosphere mist c trans zero scale` |
//! | both | one `atmosphere mist ... fog ...` (each `atmosphere` replaces the last in 4.0, and 4.0 applies the later effect first); earlier ones, which 3.0 replaced too, become comments |
//! | `endfile` | a comment (no effect in 3.0 either) |
//! | names that are 4.0 keywords (`body`, `tile`, ...) or hold characters 4.0 names cannot (`/`) | renamed everywhere, with a warning |
//! | 3.0's defaults where 4.0's differ | written at the top when the file does not set them: `eyep 0 20 0`, `maxdepth 3`, `cutoff 0.001`, `contrast 0.25 0.2 0.4` and `sample 2` (3.0's `adaptive 1`), or `sample 4` with `jittered`; `shadowtransp` when a surface is transparent (3.0's shadows ignored transparency); `light 0 directional 0 0 1` when there is no light (4.0 would add one) |
//! | `/* comments */`, blank lines, `#` lines | kept where they were; a `#` line inside a statement is moved after that part of it, with a warning |
//! | `#include "file"` | kept, with a warning: the file is not converted (convert it too if it is 3.0) |
//! | a macro name where a number belongs | kept for the preprocessor (in formulas where a value is computed: `(X - 1)`); a macro of several tokens defined in the file is expanded there; a macro with arguments is an error (run `cpp -P` first) |
//!
//! What cannot follow: 3.0's noise was seeded differently, so marble, wood,
//! fbm and friends show other patterns of the same character; 3.0's
//! adaptive subdivision sampled pixel corners on a grid where 4.0 jitters
//! samples inside each pixel.

mod emit;
mod lexer;
mod numbers;
mod parser;
mod superq;

use crate::lang::diag::Diagnostic;

/// A converted scene.
#[derive(Debug)]
pub struct Converted {
    /// Rayshade 4.0 text.
    pub text: String,
    /// What the conversion could not carry over exactly, in file order.
    pub warnings: Vec<Diagnostic>,
}

/// Converts the Rayshade 3.0 scene `text`; `name` is the file name for
/// messages ("-" for standard input). The error is the first construct
/// that could not be converted, with its place.
pub fn convert(name: &str, text: &str) -> Result<Converted, Diagnostic> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let source = lexer::Source::new(name, text);
    let tokens = lexer::tokenize(&source, text)?;
    let file = parser::parse(&source, tokens)?;
    let mut out = emit::Emitter::new(&source);
    out.file(&file)?;
    let (text, mut warnings) = out.finish();
    warnings.sort_by_key(|w| w.loc.as_ref().map(|l| (l.line, l.col)));
    Ok(Converted { text, warnings })
}

#[cfg(test)]
mod tests;
