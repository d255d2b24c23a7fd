//! Colormaps: 256 lines of `r g b` integers (0..255) in a text file.

use std::path::Path;
use std::sync::Arc;

use super::TextureError;
use crate::math::{Color, rgb};

pub const COLORMAP_SIZE: usize = 256;

/// A 256-entry colour table, shared between the textures that use it.
#[derive(Clone, Debug, PartialEq)]
pub struct Colormap {
    entries: Arc<[Color]>,
}

impl Colormap {
    /// Reads a colormap file. Lines after the 256th are ignored, as rayshade
    /// ignores them; a missing file, a line that does not start with three
    /// integers, or fewer than 256 lines is an error.
    pub fn read(path: &Path) -> Result<Colormap, TextureError> {
        // 256 short lines: anything near this size is not a colormap.
        let bytes = crate::fileio::read_bounded(path, 1 << 24).map_err(|source| {
            TextureError::ColormapRead {
                path: path.to_path_buf(),
                source,
            }
        })?;
        Colormap::parse(path, &bytes)
    }

    /// The colormap in `bytes`, read from `path` (named in the errors).
    fn parse(path: &Path, bytes: &[u8]) -> Result<Colormap, TextureError> {
        let mut entries = Vec::with_capacity(COLORMAP_SIZE);
        // `split` yields one empty piece after a final newline; it is not
        // a line (it is only looked at when fewer than 256 lines precede it).
        let mut lines = bytes.split(|&b| b == b'\n').peekable();
        while entries.len() < COLORMAP_SIZE {
            let Some(line) = lines.next() else { break };
            if line.is_empty() && lines.peek().is_none() {
                break;
            }
            let [r, g, b] = scan_three_ints(line).ok_or_else(|| TextureError::ColormapLine {
                path: path.to_path_buf(),
                line: entries.len() + 1,
            })?;
            // Rayshade scales by a precomputed 1/255, not by division.
            let s = 1.0 / 255.0;
            entries.push(rgb(r as f64 * s, g as f64 * s, b as f64 * s));
        }
        if entries.len() < COLORMAP_SIZE {
            return Err(TextureError::ColormapShort {
                path: path.to_path_buf(),
                lines: entries.len(),
            });
        }
        Ok(Colormap {
            entries: entries.into(),
        })
    }

    /// Builds a colormap from exactly 256 colours.
    pub fn from_colors(colors: Vec<Color>) -> Result<Colormap, TextureError> {
        if colors.len() != COLORMAP_SIZE {
            return Err(TextureError::ColormapEntries {
                entries: colors.len(),
            });
        }
        Ok(Colormap {
            entries: colors.into(),
        })
    }

    /// Entry `index`, clamped into 0..=255.
    pub fn get(&self, index: i64) -> Color {
        self.entries[index.clamp(0, COLORMAP_SIZE as i64 - 1) as usize]
    }
}

/// Three integers as `sscanf("%d %d %d")` reads them: each may be preceded
/// by white space and carries an optional sign; anything may follow the
/// third.
fn scan_three_ints(line: &[u8]) -> Option<[i64; 3]> {
    let mut rest = line;
    let mut out = [0i64; 3];
    for slot in &mut out {
        let start = rest.iter().position(|b| !b.is_ascii_whitespace())?;
        rest = &rest[start..];
        let mut len = 0;
        let neg = match rest.first() {
            Some(b'-') => {
                len = 1;
                true
            }
            Some(b'+') => {
                len = 1;
                false
            }
            _ => false,
        };
        let digits = rest[len..]
            .iter()
            .take_while(|b| b.is_ascii_digit())
            .count();
        if digits == 0 {
            return None;
        }
        let mut v: i64 = 0;
        for &d in &rest[len..len + digits] {
            v = v.saturating_mul(10).saturating_add((d - b'0') as i64);
        }
        *slot = if neg { -v } else { v };
        rest = &rest[len + digits..];
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fileio::ReadError;
    use std::io::Write;

    fn temp_file(name: &str, contents: &[u8]) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("rayshade-colormap-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::File::create(&path)
            .unwrap()
            .write_all(contents)
            .unwrap();
        path
    }

    fn ramp(lines: usize) -> String {
        (0..lines)
            .map(|i| format!("{} {} {}\n", i % 256, 255 - i % 256, 7))
            .collect()
    }

    #[test]
    fn reads_a_ramp() {
        let path = temp_file("ramp.map", ramp(256).as_bytes());
        let map = Colormap::read(&path).unwrap();
        // Entry i is (i, 255 - i, 7) scaled by 1/255.
        let s = 1.0 / 255.0;
        assert_eq!(map.get(0), rgb(0.0, 255.0 * s, 7.0 * s));
        assert_eq!(map.get(100), rgb(100.0 * s, 155.0 * s, 7.0 * s));
        assert_eq!(map.get(255), rgb(255.0 * s, 0.0, 7.0 * s));
        // Out-of-range indices clamp.
        assert_eq!(map.get(-5), map.get(0));
        assert_eq!(map.get(1000), map.get(255));
    }

    #[test]
    fn tolerates_what_sscanf_tolerates() {
        // Extra lines, trailing words, tabs, signs, no final newline.
        let mut text = String::from("\t1  2 3 trailing words\n+4 5 6\n");
        text.push_str(&ramp(254));
        text.push_str("9 9 9");
        let path = temp_file("loose.map", text.as_bytes());
        let map = Colormap::read(&path).unwrap();
        let s = 1.0 / 255.0;
        assert_eq!(map.get(0), rgb(s, 2.0 * s, 3.0 * s));
        assert_eq!(map.get(1), rgb(4.0 * s, 5.0 * s, 6.0 * s));
    }

    #[test]
    fn missing_file_is_an_error() {
        let path = std::env::temp_dir().join("rayshade-no-such-colormap.map");
        let e = Colormap::read(&path).unwrap_err();
        // An I/O error, with the path kept apart.
        match &e {
            TextureError::ColormapRead {
                path: p,
                source: ReadError::Io(io),
            } => {
                assert_eq!(p, &path);
                assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
            }
            other => panic!("{other:?}"),
        }
        assert!(e.is_io());
        assert_eq!(
            e.to_string(),
            format!(
                "Cannot open colormap file \"{}\": No such file or directory (os error 2).",
                path.display()
            )
        );
    }

    #[test]
    fn endless_file_is_a_limit_not_an_io_error() {
        let e = Colormap::read(Path::new("/dev/zero")).unwrap_err();
        assert!(
            matches!(
                &e,
                TextureError::ColormapRead {
                    source: ReadError::StreamTooLarge { .. },
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(!e.is_io());
    }

    #[test]
    fn short_file_is_an_error() {
        let path = temp_file("short.map", ramp(200).as_bytes());
        let e = Colormap::read(&path).unwrap_err();
        assert!(
            matches!(&e, TextureError::ColormapShort { path: p, lines: 200 } if p == &path),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            format!(
                "{}, only 200 lines: a colormap needs 256 lines of \"r g b\".",
                path.display()
            )
        );
    }

    #[test]
    fn malformed_line_is_an_error_naming_the_line() {
        let mut text = ramp(10);
        text.push_str("12 oops 3\n");
        text.push_str(&ramp(245));
        let path = temp_file("bad.map", text.as_bytes());
        let e = Colormap::read(&path).unwrap_err();
        assert!(
            matches!(&e, TextureError::ColormapLine { path: p, line: 11 } if p == &path),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            format!(
                "{}, line 11: Bad color specification (expected three integers \"r g b\").",
                path.display()
            )
        );
        // A blank line is malformed too.
        let path = temp_file("blank.map", format!("1 2 3\n\n{}", ramp(254)).as_bytes());
        let e = Colormap::read(&path).unwrap_err();
        assert!(
            matches!(e, TextureError::ColormapLine { line: 2, .. }),
            "{e:?}"
        );
    }

    #[test]
    fn reads_the_conformance_colormaps() {
        // The scenes' own colormaps have exactly 256 valid lines.
        for name in ["examples/planet.map", "features/fire.map"] {
            let Some(path) =
                crate::corpus::find("reads_the_conformance_colormaps", &format!("scenes/{name}"))
            else {
                return;
            };
            assert!(Colormap::read(&path).is_ok(), "{name}");
        }
    }
}
