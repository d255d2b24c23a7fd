//! MTL material libraries, and how a material becomes a rayshade surface
//! (the table is in the module documentation of `convert::obj`).

use std::collections::HashMap;
use std::sync::Arc;

use super::scan::{Scanner, Token};
use super::warn::Warnings;
use crate::lang::diag::{Diagnostic, Location};

pub type Rgb = [f64; 3];

/// A material as its library gives it: only what was written is `Some`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Material {
    pub name: String,
    /// Where `newmtl` named it.
    pub defined_at: Option<Location>,
    pub ka: Option<Rgb>,
    pub kd: Option<Rgb>,
    pub ks: Option<Rgb>,
    /// Transmission filter, the colour of light passing through.
    pub tf: Option<Rgb>,
    pub ns: Option<f64>,
    /// Dissolve (1 is opaque) and its complement `Tr`.
    pub d: Option<f64>,
    pub tr: Option<f64>,
    pub ni: Option<(f64, Location)>,
    pub illum: Option<u32>,
}

/// A surface component as rayshade writes it: keyword and values.
pub type Component = (&'static str, Vec<f64>);

impl Material {
    /// How much light passes through: `1 - d`, else `Tr`, else none.
    pub fn transparency(&self) -> f64 {
        match (self.d, self.tr) {
            (Some(d), _) => 1.0 - d,
            (None, Some(tr)) => tr,
            (None, None) => 0.0,
        }
    }

    /// The rayshade surface components of this material, in the order
    /// they are written. Warnings are about values rayshade cannot take
    /// as they are.
    pub fn surface(&self, warnings: &mut Warnings) -> Vec<Component> {
        let illum = self.illum.unwrap_or(2);
        let rgb = |c: Rgb| c.to_vec();
        let mut out = Vec::new();
        if illum == 0 {
            // Constant colour: rayshade's ambient term under its default
            // white ambient light, and nothing else.
            if let Some(kd) = self.kd {
                out.push(("ambient", rgb(kd)));
            }
        } else {
            if let Some(ka) = self.ka {
                out.push(("ambient", rgb(ka)));
            }
            if let Some(kd) = self.kd {
                out.push(("diffuse", rgb(kd)));
            }
            if illum != 1 {
                if let Some(ks) = self.ks {
                    out.push(("specular", rgb(ks)));
                }
                if let Some(ns) = self.ns {
                    out.push(("specpow", vec![ns]));
                }
            }
            // Reflection on (rayshade weights the reflected ray by the
            // specular colour times `reflect`, as MTL does by Ks).
            if (3..=8).contains(&illum) {
                out.push(("reflect", vec![1.0]));
            }
        }
        let transp = self.transparency();
        if transp > 0.0 {
            out.push(("transp", vec![transp]));
            if let Some(tf) = self.tf {
                out.push(("body", rgb(tf)));
            }
            match &self.ni {
                Some((ni, _)) if *ni > 0.0 => out.push(("index", vec![*ni])),
                Some((ni, loc)) => warnings.add("Ni not positive", || {
                    (
                        Some(loc.clone()),
                        format!(
                            "index of refraction {ni} of transparent material `{}` is not positive: rayshade's 1 is used",
                            self.name
                        ),
                        "{n} transparent materials have an index of refraction that is not positive: rayshade's 1 is used".into(),
                    )
                }),
                None => {}
            }
        }
        if out.is_empty() {
            warnings.add("no colours", || {
                (
                    self.defined_at.clone(),
                    format!(
                        "material `{}` has no colours (Ka, Kd, Ks): it gets rayshade's default surface",
                        self.name
                    ),
                    "{n} materials have no colours (Ka, Kd, Ks): they get rayshade's default surface".into(),
                )
            });
            out = vec![
                ("ambient", vec![0.1; 3]),
                ("diffuse", vec![0.6; 3]),
                ("specular", vec![0.5; 3]),
                ("specpow", vec![12.0]),
            ];
        }
        out
    }
}

/// What a library defined, in order, and where each name is.
#[derive(Default)]
pub struct Library {
    pub materials: Vec<Material>,
    pub by_name: HashMap<String, usize>,
}

/// Statements of MTL files that this converter reads but cannot carry
/// over: rayshade surfaces have no texture maps, emission or PBR terms.
fn unsupported(keyword: &[u8]) -> Option<&'static str> {
    Some(match keyword {
        b"Ke" => "emission (`Ke`) has no rayshade equivalent",
        b"sharpness" => "reflection sharpness (`sharpness`) has no rayshade equivalent",
        b"Pr" | b"Pm" | b"Ps" | b"Pc" | b"Pcr" | b"aniso" | b"anisor" => {
            "physically based parameters (`Pr`, `Pm`, ...) have no rayshade equivalent"
        }
        b"bump" | b"disp" | b"decal" | b"refl" | b"norm" => {
            "texture maps are not converted (rayshade textures belong to objects)"
        }
        k if k.starts_with(b"map_") => {
            "texture maps are not converted (rayshade textures belong to objects)"
        }
        _ => return None,
    })
}

/// Reads one MTL file into `lib`. Materials defined again (here or in an
/// earlier library) keep their first definition, with a warning.
pub fn parse(
    file: Arc<str>,
    src: &[u8],
    lib: &mut Library,
    warnings: &mut Warnings,
) -> Result<(), Diagnostic> {
    let mut s = Scanner::new(file, src);
    // The material being read; None before the first `newmtl`, or while a
    // repeated definition is skipped.
    let mut current: Option<Material> = None;
    let mut skipping = false;
    while let Some(k) = s.next_statement() {
        let keyword = s.bytes(k);
        if keyword == b"newmtl" {
            if let Some(m) = current.take() {
                lib.by_name.insert(m.name.clone(), lib.materials.len());
                lib.materials.push(m);
            }
            let Some((first, name)) = s.rest() else {
                return Err(s.error_after(k, "expected a material name after `newmtl`"));
            };
            skipping = lib.by_name.contains_key(&name);
            if skipping {
                let first_def = lib.materials[lib.by_name[&name]].defined_at.clone();
                warnings.add(&format!("material {name} again"), || {
                    let at = first_def.map_or(String::new(), |l| format!(" at {l}"));
                    (
                        Some(s.location(first)),
                        format!("material `{name}` defined again: the first definition{at} is used"),
                        format!("material `{name}` defined {{n}} more times: the first definition{at} is used"),
                    )
                });
            } else {
                current = Some(Material {
                    name,
                    defined_at: Some(s.location(first)),
                    ..Material::default()
                });
            }
            continue;
        }
        if skipping {
            continue;
        }
        let Some(m) = current.as_mut() else {
            warnings.add("before newmtl", || {
                (
                    Some(s.location(k)),
                    "statement before any `newmtl` ignored".into(),
                    "{n} statements before any `newmtl` ignored".into(),
                )
            });
            continue;
        };
        match keyword {
            b"Ka" | b"Kd" | b"Ks" | b"Tf" => {
                let Some(c) = colour(&mut s, k, warnings)? else {
                    continue;
                };
                let slot = match keyword {
                    b"Ka" => &mut m.ka,
                    b"Kd" => &mut m.kd,
                    b"Ks" => &mut m.ks,
                    _ => &mut m.tf,
                };
                *slot = Some(c);
            }
            b"Ns" => m.ns = Some(one_number(&mut s, k, "the specular exponent")?),
            b"Ni" => {
                let v = one_number(&mut s, k, "the index of refraction")?;
                m.ni = Some((v, s.location(k)));
            }
            b"d" | b"Tr" => {
                let mut first = s.token();
                if first.is_some_and(|t| s.bytes(t) == b"-halo") {
                    warnings.add("halo", || {
                        (
                            Some(s.location(k)),
                            "`d -halo` (dissolve by angle) is read as a plain dissolve".into(),
                            "{n} `d -halo` statements (dissolve by angle) are read as a plain dissolve".into(),
                        )
                    });
                    first = s.token();
                }
                let what = if keyword == b"d" {
                    "the dissolve"
                } else {
                    "the transparency"
                };
                let Some(t) = first else {
                    return Err(s.error_after(
                        k,
                        format!("expected a number ({what}), found the end of the line"),
                    ));
                };
                let mut v = s.number_of(t, what)?;
                s.finish(&s.text(k))?;
                if !(0.0..=1.0).contains(&v) {
                    warnings.add("dissolve range", || {
                        (
                            Some(s.location(t)),
                            format!("{what} {v} is outside 0 to 1: it is clamped"),
                            "{n} dissolve or transparency values outside 0 to 1 are clamped".into(),
                        )
                    });
                    v = v.clamp(0.0, 1.0);
                }
                if keyword == b"d" {
                    m.d = Some(v);
                } else {
                    m.tr = Some(v);
                }
            }
            b"illum" => {
                let Some(t) = s.token() else {
                    return Err(
                        s.error_after(k, "expected an illumination model (0 to 10) after `illum`")
                    );
                };
                let n = s.text(t).parse::<u32>().map_err(|_| {
                    s.error(
                        t,
                        format!(
                            "expected an illumination model (0 to 10), found `{}`",
                            s.text(t)
                        ),
                    )
                })?;
                s.finish("illum")?;
                let supported = n <= 9;
                if !supported {
                    warnings.add(&format!("illum {n}"), || {
                        (
                            Some(s.location(t)),
                            format!("illumination model {n} has no rayshade equivalent: model 2 (highlights) is used"),
                            format!("illumination model {n} ({{n}} materials) has no rayshade equivalent: model 2 (highlights) is used"),
                        )
                    });
                }
                m.illum = Some(if supported { n } else { 2 });
            }
            _ => {
                let name = s.text(k);
                match unsupported(keyword) {
                    Some(why) => warnings.add(&format!("mtl {name}"), || {
                        (
                            Some(s.location(k)),
                            format!("`{name}` ignored: {why}"),
                            format!("{{n}} `{name}` statements ignored: {why}"),
                        )
                    }),
                    None => warnings.unknown_statement("MTL", &name, || s.location(k)),
                }
            }
        }
    }
    if let Some(m) = current.take() {
        lib.by_name.insert(m.name.clone(), lib.materials.len());
        lib.materials.push(m);
    }
    Ok(())
}

/// One number and the end of the statement.
fn one_number(s: &mut Scanner, k: Token, what: &str) -> Result<f64, Diagnostic> {
    let v = s.number(what)?;
    s.finish(&s.text(k))?;
    Ok(v)
}

/// `r g b`, or one value for all three; `None` for the spectral and CIE
/// forms, which are reported and skipped.
fn colour(s: &mut Scanner, k: Token, warnings: &mut Warnings) -> Result<Option<Rgb>, Diagnostic> {
    let name = s.text(k);
    let Some(first) = s.token() else {
        return Err(s.error_after(
            k,
            format!("expected a colour (r g b) after `{name}`, found the end of the line"),
        ));
    };
    if matches!(s.bytes(first), b"spectral" | b"xyz") {
        let form = s.text(first);
        warnings.add(&format!("colour {form}"), || {
            (
                Some(s.location(first)),
                format!("`{name} {form}` ignored: only r g b colours are converted"),
                format!("{{n}} `{form}` colours ignored: only r g b colours are converted"),
            )
        });
        s.skip_statement();
        return Ok(None);
    }
    let r = s.number_of(first, "the red component")?;
    let Some(t) = s.token() else {
        return Ok(Some([r, r, r]));
    };
    let g = s.number_of(t, "the green component")?;
    let b = s.number("the blue component")?;
    s.finish(&name)?;
    Ok(Some([r, g, b]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> (Library, Vec<Diagnostic>) {
        let mut lib = Library::default();
        let mut w = Warnings::default();
        parse("m.mtl".into(), text.as_bytes(), &mut lib, &mut w).unwrap();
        (lib, w.finish())
    }

    fn surface(m: &Material) -> Vec<Component> {
        m.surface(&mut Warnings::default())
    }

    #[test]
    fn materials_and_their_surfaces() {
        let (lib, w) = read(
            "# a library\nnewmtl red\nKa 0.1 0 0\nKd 0.8 0 0\nKs 0.5\nNs 40\nillum 2\n\
             newmtl glass pane\nKd 0 0 0\nKs 1 1 1\nd 0.1\nTf 0.9 1 0.9\nNi 1.5\nillum 6\n\
             newmtl flat\nKa 1 1 1\nKd 0.2 0.4 0.6\nKs 1 1 1\nillum 0\n",
        );
        assert!(w.is_empty(), "{w:?}");
        let names: Vec<&str> = lib.materials.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["red", "glass pane", "flat"]);
        assert_eq!(
            surface(&lib.materials[0]),
            [
                ("ambient", vec![0.1, 0.0, 0.0]),
                ("diffuse", vec![0.8, 0.0, 0.0]),
                ("specular", vec![0.5, 0.5, 0.5]),
                ("specpow", vec![40.0]),
            ]
        );
        let glass = surface(&lib.materials[1]);
        assert_eq!(
            glass[1..3],
            [("specular", vec![1.0; 3]), ("reflect", vec![1.0])]
        );
        assert_eq!(
            glass[3..],
            [
                ("transp", vec![1.0 - 0.1]),
                ("body", vec![0.9, 1.0, 0.9]),
                ("index", vec![1.5]),
            ]
        );
        // illum 0: the diffuse colour, unlit.
        assert_eq!(
            surface(&lib.materials[2]),
            [("ambient", vec![0.2, 0.4, 0.6])]
        );
    }

    #[test]
    fn illumination_models() {
        let m = |illum| Material {
            kd: Some([1.0; 3]),
            ks: Some([0.5; 3]),
            ns: Some(10.0),
            illum: Some(illum),
            ..Material::default()
        };
        let keywords = |illum| -> Vec<&str> { surface(&m(illum)).iter().map(|c| c.0).collect() };
        assert_eq!(keywords(1), ["diffuse"]);
        assert_eq!(keywords(2), ["diffuse", "specular", "specpow"]);
        for reflecting in [3, 4, 5, 6, 7, 8] {
            assert_eq!(
                keywords(reflecting),
                ["diffuse", "specular", "specpow", "reflect"]
            );
        }
        assert_eq!(keywords(9), ["diffuse", "specular", "specpow"]);
        // Without illum, highlights are on when Ks is given.
        let plain = Material {
            illum: None,
            ..m(0)
        };
        assert_eq!(surface(&plain).len(), 3);
    }

    #[test]
    fn transparency_from_d_or_tr() {
        let (lib, w) = read("newmtl a\nTr 0.25\nnewmtl b\nd 0.5\nTr 0.9\nnewmtl c\nd -halo 2\n");
        assert_eq!(lib.materials[0].transparency(), 0.25);
        assert_eq!(lib.materials[1].transparency(), 0.5, "d wins over Tr");
        assert_eq!(lib.materials[2].transparency(), 0.0, "clamped to 1, opaque");
        let w: Vec<String> = w.iter().map(|d| d.to_string()).collect();
        assert!(w[0].contains("`d -halo` (dissolve by angle)"), "{w:?}");
        assert!(w[1].contains("the dissolve 2 is outside 0 to 1"), "{w:?}");
    }

    #[test]
    fn unsupported_and_unknown_statements_are_reported_once() {
        let (lib, w) = read(
            "Kd 1 1 1\nnewmtl a\nmap_Kd a.png\nmap_Kd b.png\nKe 1 1 1\nKd spectral x.rfl\nfoo 1\nillum 10\n\
             newmtl a\nKd 0 1 0\n",
        );
        assert_eq!(lib.materials.len(), 1);
        assert_eq!(
            lib.materials[0].kd, None,
            "spectral skipped; second `a` ignored"
        );
        assert_eq!(lib.materials[0].illum, Some(2));
        let w: Vec<String> = w.iter().map(|d| d.to_string()).collect();
        assert_eq!(w.len(), 7, "{w:#?}");
        assert!(w[0].starts_with("m.mtl:1:1: warning: statement before any `newmtl` ignored"));
        assert!(
            w[1].starts_with("warning: 2 `map_Kd` statements ignored: texture maps"),
            "{}",
            w[1]
        );
        assert!(w[2].contains("`Ke` ignored: emission"));
        assert!(w[3].contains("`Kd spectral` ignored"));
        assert!(w[4].contains("unknown MTL statement `foo` ignored"));
        assert!(w[5].contains("illumination model 10 has no rayshade equivalent"));
        assert!(
            w[6].contains("material `a` defined again: the first definition at m.mtl:2:8 is used"),
            "{}",
            w[6]
        );
    }

    #[test]
    fn a_transparent_material_needs_a_positive_index() {
        let (lib, _) = read("newmtl a\nd 0.5\nNi 0\n");
        let mut w = Warnings::default();
        let s = lib.materials[0].surface(&mut w);
        assert_eq!(s, [("transp", vec![0.5])]);
        let w = w.finish();
        assert!(w[0].to_string().starts_with(
            "m.mtl:3:1: warning: index of refraction 0 of transparent material `a` is not positive"
        ));
    }

    #[test]
    fn bad_values_are_located_errors() {
        for (text, want) in [
            (
                "newmtl a\nKd 1 x 1\n",
                "m.mtl:2:6: error: expected a number (the green component), found `x`",
            ),
            (
                "newmtl a\nKd 1 1\n",
                "m.mtl:2:7: error: expected a number (the blue component), found the end of the line",
            ),
            (
                "newmtl a\nNs\n",
                "m.mtl:2:3: error: expected a number (the specular exponent)",
            ),
            (
                "newmtl a\nillum 2.5\n",
                "m.mtl:2:7: error: expected an illumination model (0 to 10), found `2.5`",
            ),
            (
                "newmtl a\nd 1 2\n",
                "m.mtl:2:5: error: unexpected `2` at the end of `d`",
            ),
            (
                "newmtl\n",
                "m.mtl:1:7: error: expected a material name after `newmtl`",
            ),
            (
                "newmtl a\nNi 1e999\n",
                "m.mtl:2:4: error: `1e999` (the index of refraction) is out of range",
            ),
        ] {
            let mut lib = Library::default();
            let e = parse(
                "m.mtl".into(),
                text.as_bytes(),
                &mut lib,
                &mut Warnings::default(),
            )
            .unwrap_err()
            .to_string();
            assert!(e.starts_with(want), "{text:?}: {e}");
        }
    }
}
