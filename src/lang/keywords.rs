//! The keyword list of the scene language (rayshade's `lex.l`, plus the
//! synonym `samples` the quick reference uses).
//!
//! One table: each keyword's variant, its spelling and any synonyms. The
//! enum, the lookup from text, the spelling and the list of all keywords
//! follow from it, so a keyword cannot be declared and then not recognised.

macro_rules! keywords {
    ($($(#[cfg($cfg:meta)])? $variant:ident => $text:literal $(| $synonym:literal)*,)*) => {
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Keyword {
            $($(#[cfg($cfg)])? $variant,)*
        }

        impl Keyword {
            /// Every keyword, in the table's order.
            pub const ALL: &[Keyword] = &[$($(#[cfg($cfg)])? Keyword::$variant,)*];

            pub fn from_text(s: &str) -> Option<Keyword> {
                Some(match s {
                    $($(#[cfg($cfg)])? $text $(| $synonym)* => Keyword::$variant,)*
                    _ => return None,
                })
            }

            /// The keyword as written (its main spelling).
            pub fn text(self) -> &'static str {
                match self {
                    $($(#[cfg($cfg)])? Keyword::$variant => $text,)*
                }
            }
        }
    };
}

keywords! {
    Ambient => "ambient",
    Aperture => "aperture",
    Applysurf => "applysurf",
    Area => "area",
    Atmosphere => "atmosphere",
    Background => "background",
    Blob => "blob",
    Blotch => "blotch",
    Body => "body",
    Box => "box",
    Bump => "bump",
    Checker => "checker",
    Cloud => "cloud",
    Cone => "cone",
    Component => "component",
    Contrast => "contrast",
    Crop => "crop",
    Cursurf => "cursurf",
    Cutoff => "cutoff",
    Cylinder => "cylinder",
    Cylindrical => "cylindrical",
    Define => "define",
    Diffuse => "diffuse",
    Difference => "difference",
    Directional => "directional",
    Disc => "disc",
    End => "end",
    Extended => "extended",
    Extinct => "extinct",
    Eyep => "eyep",
    Eyesep => "eyesep",
    Filter => "filter",
    Fbm => "fbm",
    Fbmbump => "fbmbump",
    Focaldist => "focaldist",
    Fog => "fog",
    Fogdeck => "fogdeck",
    Fov => "fov",
    Framelength => "framelength",
    Frames => "frames",
    Gauss => "gauss",
    Gloss => "gloss",
    Grid => "grid",
    Heightfield => "heightfield",
    Image => "image",
    Index => "index",
    Intersect => "intersect",
    Jitter => "jitter",
    Light => "light",
    List => "list",
    Lookp => "lookp",
    Map => "map",
    Marble => "marble",
    Maxdepth => "maxdepth",
    Mount => "mount",
    Mist => "mist",
    Name => "name",
    Nojitter => "nojitter",
    Noshadow => "noshadow",
    Object => "object",
    Outfile => "outfile",
    Plane => "plane",
    Planar => "planar",
    // ARCHITECTURE.md's worked example of adding a primitive (tests only).
    #[cfg(test)]
    Parallelogram => "parallelogram",
    Point => "point",
    Poly => "poly" | "polygon",
    Print => "print",
    Quiet => "quiet",
    Range => "range",
    Reflect => "reflect" | "reflective",
    Report => "report",
    Rotate => "rotate",
    Sample => "sample" | "samples",
    Scale => "scale",
    Screen => "screen" | "resolution",
    Shadowtransp => "shadowtransp",
    Shutter => "shutter",
    Sky => "sky",
    Smooth => "smooth",
    Sphere => "sphere",
    Spherical => "spherical",
    Specular => "specular",
    Specpow => "specpow",
    Spot => "spot",
    Starttime => "starttime",
    Stripe => "stripe",
    Surface => "surface",
    Textsurf => "textsurf",
    Texture => "texture",
    Tile => "tile",
    Torus => "torus",
    Transform => "transform",
    Translate => "translate",
    Translu => "translu" | "translucency",
    Transp => "transp" | "transparent",
    Triangle => "triangle",
    Triangleuv => "triangleuv",
    Union => "union",
    Up => "up",
    Uv => "uv",
    Verbose => "verbose",
    Window => "window",
    Windy => "windy",
    Wood => "wood",
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synonyms_map_to_one_keyword() {
        assert_eq!(Keyword::from_text("samples"), Some(Keyword::Sample));
        assert_eq!(Keyword::from_text("polygon"), Some(Keyword::Poly));
        assert_eq!(Keyword::from_text("resolution"), Some(Keyword::Screen));
        assert_eq!(Keyword::from_text("spheres"), None);
        assert_eq!(Keyword::Triangleuv.text(), "triangleuv");
    }

    #[test]
    fn every_keyword_reads_back_from_its_spelling() {
        for &k in Keyword::ALL {
            assert_eq!(Keyword::from_text(k.text()), Some(k));
        }
    }
}
