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

            /// Every spelling with its keyword, synonyms included.
            const SPELLINGS: &[(&str, Keyword)] = &[
                $($(#[cfg($cfg)])? ($text, Keyword::$variant),)*
                $($(($synonym, Keyword::$variant),)*)*
            ];

            /// The keyword as written (its main spelling).
            pub fn text(self) -> &'static str {
                match self {
                    $($(#[cfg($cfg)])? Keyword::$variant => $text,)*
                }
            }
        }
    };
}

/// Spellings by length and first letter: a name is compared with the
/// few keywords that could be it (every name the lexer reads is looked up).
struct Buckets(Vec<Vec<(&'static str, Keyword)>>);

const MAX_LEN: usize = 15;

fn bucket(len: usize, first: u8) -> usize {
    (len << 5) | (first & 31) as usize
}

fn buckets() -> &'static Buckets {
    static B: std::sync::OnceLock<Buckets> = std::sync::OnceLock::new();
    B.get_or_init(|| {
        let mut b = vec![Vec::new(); (MAX_LEN + 1) << 5];
        for &(text, k) in Keyword::SPELLINGS {
            assert!(text.len() <= MAX_LEN && text.bytes().all(|c| c.is_ascii_lowercase()));
            b[bucket(text.len(), text.as_bytes()[0])].push((text, k));
        }
        Buckets(b)
    })
}

impl Keyword {
    pub fn from_text(s: &str) -> Option<Keyword> {
        let b = s.as_bytes();
        if b.is_empty() || b.len() > MAX_LEN || !b[0].is_ascii_lowercase() {
            return None;
        }
        buckets().0[bucket(b.len(), b[0])]
            .iter()
            .find(|(text, _)| *text == s)
            .map(|&(_, k)| k)
    }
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
        for &(text, k) in Keyword::SPELLINGS {
            assert_eq!(Keyword::from_text(text), Some(k));
        }
        for other in [
            "",
            "Sphere",
            "spher",
            "spheress",
            "x",
            "surfaces",
            "é",
            "abcdefghijklmnopq",
        ] {
            assert_eq!(Keyword::from_text(other), None, "{other}");
        }
    }
}
