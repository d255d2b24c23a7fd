//! Wavefront OBJ meshes to rayshade 4.0 text (the `obj2shade` command).
//!
//! [`read`] takes the whole file and checks all of it before anything is
//! written: every index is resolved and every number read when the
//! statement is, so a bad face is an error with its file, line, column and
//! a caret, and a mesh that reads is written in full.
//!
//! # Geometry
//!
//! `v`, `vn` and `vt`, and faces `f` of any number of corners in every
//! index form (`v`, `v/vt`, `v//vn`, `v/vt/vn`; negative indices count
//! back from the last one defined). A face of n corners becomes the n - 2
//! triangles of a fan around its first corner, which is right for convex
//! faces (what exporters write) and may fold a concave one over itself.
//! Each triangle is written as
//!
//! - `triangleuv P N UV P N UV P N UV` when every corner of its face has a
//!   texture coordinate (with the face's `vn`, or its geometric normal at
//!   each corner when it has none, which shades it flat);
//! - `triangle P N P N P N` (a Phong triangle) when every corner has a
//!   normal;
//! - `triangle P P P` otherwise.
//!
//! Rayshade drops a triangle as degenerate when the cross product of its
//! edges is shorter than 1e-5. A triangle whose corners are collinear (up
//! to rounding) or coincide is left out here instead, and counted in a
//! warning that names the first face, so that the output parses without
//! warnings. One that is merely small is kept: a mesh of such triangles
//! (a million of them over a metre measure about 1e-6) is written 2^k
//! times larger, exactly, with `scale 2^-k` on its objects, so that it
//! renders at its own size (see `rescale`). A vertex normal shorter than
//! 1e-5, which rayshade would refuse, makes its face flat (counted too).
//! Nothing else is dropped: every face arrives as triangles.
//!
//! # Groups
//!
//! Faces after `g NAME` or `o NAME` (whichever came last; `default`
//! before either, and the names of a `g` with several joined) belong to
//! the group of that name, wherever in the file they are. Each group
//! becomes a named `list` (or `grid`) of its triangles, and a last named
//! list holds an instance of each group, so that the whole mesh is
//! `object MESH` and a part is `object GROUP`. Names are made rayshade
//! names: letters, digits and `_`, starting with a letter, not a keyword,
//! unique (`Cube.001` becomes `Cube_001`); the output's first comment
//! lists them with the original names.
//!
//! # Materials
//!
//! `mtllib` files are read relative to the OBJ file's folder (the current
//! folder for standard input); a missing one is a warning. Each material
//! becomes a rayshade `surface`, and `usemtl` applies it (`applysurf`) to
//! the triangles that follow in their group. Faces without a material (or
//! with one no library defines, a warning) get no surface, so that an
//! instance's surface (`object red MESH`) or rayshade's default applies.
//!
//! | MTL | rayshade | notes |
//! | --- | --- | --- |
//! | `Ka r g b` | `ambient r g b` | one value stands for three, as in MTL |
//! | `Kd r g b` | `diffuse r g b` | |
//! | `Ks r g b` | `specular r g b` | not written for `illum 0` and `1` |
//! | `Ns x` | `specpow x` | as `Ks` |
//! | `d x` | `transp 1-x` | clamped to 0..1; `d` wins over `Tr` |
//! | `Tr x` | `transp x` | when there is no `d` |
//! | `Tf r g b` | `body r g b` | transparent materials only |
//! | `Ni x` | `index x` | transparent materials only; must be positive |
//! | `illum 0` | `ambient` = Kd, nothing else | a constant colour under rayshade's white ambient light |
//! | `illum 1` | no specular | |
//! | `illum 2`, none | as written | |
//! | `illum 3` to `8` | `reflect 1` | rayshade weights reflections by the specular colour, as MTL does by Ks; Fresnel terms are not modelled |
//! | `illum 9` | no reflection | |
//! | `illum 10`, others | as `illum 2` | a warning |
//!
//! A material with none of `Ka`, `Kd`, `Ks`, `d`, `Tr` is given rayshade's
//! default surface (ambient 0.1, diffuse 0.6, specular 0.5, specpow 12)
//! instead of black. Texture maps (`map_Kd`, `bump`, ...), `Ke`, PBR terms
//! and spectral colours are reported, once each, and not converted.
//!
//! # Everything else
//!
//! Statements that have no rayshade equivalent (points `p`, lines `l`,
//! free-form curves and surfaces, smoothing groups `s` other than `s off`,
//! `mg`, `lod`, ...) and unknown ones are reported once each, with their
//! count and first line, and skipped. Numbers are written in the shortest
//! form that reads back as the same double.
//!
//! # Why the reader is the project's own
//!
//! The OBJ crates read meshes well but cannot report as rayshade does:
//! `tobj`'s errors name a kind (`FaceParseError`) and no place, `obj`'s a
//! line and no column; `obj` stops at statements it does not know and
//! `tobj` passes over them without a word, where a converter should warn
//! once and go on. The scanner here (`scan`) is a few hundred lines over
//! bytes, gives each error its line, column and caret, and reads a million
//! faces in under a second.

mod mtl;
mod number;
mod scan;
mod warn;
mod write;

use std::collections::HashMap;
use std::io;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::cancel::Cancel;
use crate::fileio::{ReadError, read_bounded};
use crate::geom::Triangle;
use crate::lang::diag::{Diagnostic, Location};
use crate::math::{EPSILON, Vec2, Vec3, vec3};
use scan::{Scanner, Token, parse_index};
use warn::Warnings;

pub use write::{Axis, WriteOptions};

/// Largest material library read.
pub const MAX_MTL_BYTES: u64 = 256 << 20;

/// Where the files that `mtllib` names come from.
pub trait MtlFiles {
    /// The contents of library `name`, as the OBJ file wrote it, and the
    /// name messages give the file.
    fn read(&mut self, name: &str) -> Result<(String, Vec<u8>), ReadError>;
}

/// Libraries read from a folder, the OBJ file's, remembering which were
/// read (so that a caller can refuse to write over one).
pub struct MtlFolder {
    folder: PathBuf,
    read: Vec<PathBuf>,
}

impl MtlFolder {
    /// Libraries in `folder` (the current folder for an empty path).
    pub fn new(folder: impl Into<PathBuf>) -> MtlFolder {
        MtlFolder {
            folder: folder.into(),
            read: Vec::new(),
        }
    }

    /// The folder of the OBJ file `obj` (the current one for a bare name).
    pub fn beside(obj: &Path) -> MtlFolder {
        MtlFolder::new(obj.parent().unwrap_or(Path::new("")))
    }

    /// The libraries read so far.
    pub fn files_read(&self) -> &[PathBuf] {
        &self.read
    }
}

impl MtlFiles for MtlFolder {
    fn read(&mut self, name: &str) -> Result<(String, Vec<u8>), ReadError> {
        let path = self.folder.join(name);
        let bytes = read_bounded(&path, MAX_MTL_BYTES)?;
        let shown = path.display().to_string();
        self.read.push(path);
        Ok((shown, bytes))
    }
}

/// Libraries from a function of the name (tests, fuzzing, a caller with
/// its files in memory).
impl<F: FnMut(&str) -> Result<(String, Vec<u8>), ReadError>> MtlFiles for F {
    fn read(&mut self, name: &str) -> Result<(String, Vec<u8>), ReadError> {
        self(name)
    }
}

#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ObjError {
    /// Bad input: the message points into the OBJ or MTL file.
    #[error("{0}")]
    Input(Box<Diagnostic>),
    #[error("{}", crate::cancel::INTERRUPTED)]
    Interrupted,
    #[error("cannot write the output: {0}")]
    Write(#[from] io::Error),
}

impl From<Diagnostic> for ObjError {
    fn from(d: Diagnostic) -> ObjError {
        ObjError::Input(Box::new(d))
    }
}

/// No index (a corner without a texture coordinate or normal).
const NONE: u32 = u32::MAX;

/// A corner of a triangle: indices of its vertex, texture coordinate and
/// normal (or NONE). The three corners of a triangle have texture
/// coordinates and normals alike.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Corner {
    v: u32,
    vt: u32,
    vn: u32,
}

/// Triangles from `start` up to the next run's start share a group and a
/// material (an index of `Mesh::used`, or NONE).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Run {
    group: u32,
    material: u32,
    start: usize,
}

/// What went in and what comes out.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// Faces read (`f` statements).
    pub faces: u64,
    /// Triangles written.
    pub triangles: u64,
    /// Triangles left out as degenerate.
    pub degenerate: u64,
    pub vertices: usize,
    pub normals: usize,
    pub texcoords: usize,
    /// Groups with triangles (each a named object).
    pub groups: usize,
    /// Materials defined by the libraries (each a surface).
    pub materials: usize,
    /// How many times larger the mesh is written (a power of two; 1 unless
    /// its triangles are too small for rayshade: see `convert::obj`).
    pub scale: f64,
}

/// A material named by `usemtl`.
struct Used {
    name: String,
    first: Location,
}

/// A mesh read from an OBJ file and its libraries, ready to be written.
pub struct Mesh {
    source: String,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    tris: Vec<[Corner; 3]>,
    runs: Vec<Run>,
    groups: Vec<String>,
    used: Vec<Used>,
    library: mtl::Library,
    /// Per library material, its surface's components.
    surfaces: Vec<Vec<mtl::Component>>,
    /// The text of every position, normal and texture coordinate.
    texts: [number::TextTable; 3],
    /// Positions are written 2^scale_exp times larger (see `rescale`).
    scale_exp: i32,
    stats: Stats,
    warnings: Vec<Diagnostic>,
}

impl Mesh {
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// The warnings, each kind once (with its count when it recurred).
    pub fn warnings(&self) -> &[Diagnostic] {
        &self.warnings
    }

    /// Writes the mesh as rayshade text.
    pub fn write(&self, out: &mut dyn io::Write, opts: &WriteOptions) -> Result<(), ObjError> {
        write::write(self, opts, out)
    }
}

/// Reads and converts in one go: the rayshade text and the mesh (for its
/// statistics and warnings).
pub fn convert(
    file: &str,
    src: &[u8],
    mtl: &mut dyn MtlFiles,
    opts: &WriteOptions,
) -> Result<(Vec<u8>, Mesh), ObjError> {
    let mesh = read(file, src, mtl, &opts.cancel)?;
    let mut out = Vec::new();
    mesh.write(&mut out, opts)?;
    Ok((out, mesh))
}

/// How many statements are read between looks at the cancel flag.
const CANCEL_EVERY: u32 = 1 << 16;

/// Reads OBJ text; `file` names it in messages (and in the output's
/// comment).
pub fn read(
    file: &str,
    src: &[u8],
    mtl: &mut dyn MtlFiles,
    cancel: &Cancel,
) -> Result<Mesh, ObjError> {
    let src = without_bom(src);
    if let Some(at) = memchr::memchr(0, src) {
        return Err(binary_error(file, src, at).into());
    }
    let mut r = Reader {
        s: Scanner::new(file.into(), src),
        mtl,
        mesh: Mesh {
            source: file.to_string(),
            positions: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            tris: Vec::new(),
            runs: Vec::new(),
            groups: vec!["default".into()],
            used: Vec::new(),
            library: mtl::Library::default(),
            surfaces: Vec::new(),
            texts: Default::default(),
            scale_exp: 0,
            stats: Stats::default(),
            warnings: Vec::new(),
        },
        warnings: Warnings::default(),
        short_normals: Vec::new(),
        group_ids: HashMap::from([("default".to_string(), 0)]),
        material_ids: HashMap::new(),
        libraries_read: Vec::new(),
        group: 0,
        material: NONE,
        corners: Vec::new(),
        smallest: f64::INFINITY,
    };
    let mut n = 0u32;
    while let Some(k) = r.s.next_statement() {
        n = n.wrapping_add(1);
        if n.is_multiple_of(CANCEL_EVERY) && cancel.is_set() {
            return Err(ObjError::Interrupted);
        }
        r.statement(k)?;
    }
    r.finish()
}

/// The text after a UTF-8 byte-order mark, which some editors put first.
fn without_bom(src: &[u8]) -> &[u8] {
    src.strip_prefix(b"\xef\xbb\xbf").unwrap_or(src)
}

/// The message for a file with a NUL byte: not text, so not OBJ.
fn binary_error(file: &str, src: &[u8], at: usize) -> Diagnostic {
    let line_start = src[..at]
        .iter()
        .rposition(|&c| c == b'\n')
        .map_or(0, |i| i + 1);
    let line = src[..at].iter().filter(|&&c| c == b'\n').count() as u32 + 1;
    let s = Scanner::new(file.into(), src);
    s.error(
        Token {
            start: at,
            end: at + 1,
            line,
            line_start,
        },
        "a NUL byte: this is not an OBJ text file",
    )
}

struct Reader<'a, 'm> {
    s: Scanner<'a>,
    mtl: &'m mut dyn MtlFiles,
    mesh: Mesh,
    warnings: Warnings,
    /// Per normal: whether rayshade would refuse it (shorter than 1e-5).
    short_normals: Vec<bool>,
    group_ids: HashMap<String, u32>,
    material_ids: HashMap<String, u32>,
    libraries_read: Vec<String>,
    group: u32,
    material: u32,
    /// The corners of the face being read, with their tokens.
    corners: Vec<(Corner, Token)>,
    /// The smallest size (`rayshade_shape`) of a triangle too small for
    /// rayshade at the mesh's own scale, or infinity.
    smallest: f64,
}

/// What an index of a face refers to, for messages.
#[derive(Clone, Copy)]
enum Refers {
    Vertex,
    TexCoord,
    Normal,
}

impl Refers {
    fn what(self) -> (&'static str, &'static str) {
        match self {
            Refers::Vertex => ("vertex", "vertices"),
            Refers::TexCoord => ("texture coordinate", "texture coordinates"),
            Refers::Normal => ("normal", "normals"),
        }
    }
}

impl Reader<'_, '_> {
    fn statement(&mut self, k: Token) -> Result<(), Diagnostic> {
        match self.s.bytes(k) {
            b"v" => self.vertex(k),
            b"vn" => {
                let n = self.vector(1, ["the normal's x", "the normal's y", "the normal's z"])?;
                self.s.finish("vn")?;
                // Rayshade's own test: `normalize` gives 0 for what it refuses.
                let mut unit = n;
                self.short_normals.push(unit.normalize() == 0.0);
                self.mesh.normals.push(n);
                check_count(&self.s, k, self.mesh.normals.len(), "normals")
            }
            b"vt" => self.texcoord(k),
            b"f" | b"fo" => self.face(k),
            b"g" => {
                let name = self.s.rest().map_or_else(|| "default".into(), |(_, n)| n);
                self.set_group(name);
                Ok(())
            }
            b"o" => {
                let name = self.s.rest().map_or_else(|| "default".into(), |(_, n)| n);
                self.set_group(name);
                Ok(())
            }
            b"usemtl" => {
                let Some((first, name)) = self.s.rest() else {
                    return Err(self
                        .s
                        .error_after(k, "expected a material name after `usemtl`"));
                };
                let next = self.mesh.used.len() as u32;
                self.material = *self.material_ids.entry(name.clone()).or_insert(next);
                if self.material == next {
                    let first = self.s.location(first);
                    self.mesh.used.push(Used { name, first });
                }
                Ok(())
            }
            b"mtllib" => self.mtllib(k),
            b"s" => {
                let arg = self.s.token();
                let off = arg.is_none_or(|t| matches!(self.s.bytes(t), b"off" | b"0"));
                if !off {
                    self.warnings.add("s", || {
                        (
                            Some(self.s.location(k)),
                            "smoothing group ignored: faces without normals are flat".into(),
                            "{n} smoothing groups ignored: faces without normals are flat".into(),
                        )
                    });
                }
                Ok(())
            }
            keyword => {
                let name = self.s.text(k);
                match unsupported(keyword) {
                    Some(why) => self.warnings.add(&format!("obj {name}"), || {
                        (
                            Some(self.s.location(k)),
                            format!("`{name}` ignored: {why}"),
                            format!("{{n}} `{name}` statements ignored: {why}"),
                        )
                    }),
                    None => self
                        .warnings
                        .unknown_statement("OBJ", &name, || self.s.location(k)),
                }
                Ok(())
            }
        }
    }

    /// Three numbers, their text added to the text table `table`.
    fn vector(&mut self, table: usize, what: [&str; 3]) -> Result<Vec3, Diagnostic> {
        let text = self.mesh.texts[table].bytes();
        let x = self.s.number_text(what[0], Some(text))?;
        text.push(b' ');
        let y = self.s.number_text(what[1], Some(text))?;
        text.push(b' ');
        let z = self.s.number_text(what[2], Some(text))?;
        self.mesh.texts[table].end_item();
        Ok(vec3(x, y, z))
    }

    /// `v x y z`, with an optional weight `w` or colour `r g b` (MeshLab,
    /// ZBrush), which rayshade has no use for.
    fn vertex(&mut self, k: Token) -> Result<(), Diagnostic> {
        let p = self.vector(
            0,
            ["the x coordinate", "the y coordinate", "the z coordinate"],
        )?;
        let mut extra = [0.0; 4];
        let mut n = 0;
        let mut last = k;
        while let Some(t) = self.s.token() {
            if n == extra.len() {
                return Err(self.s.error(
                    t,
                    format!(
                        "unexpected `{}` after a vertex (x y z, then an optional w or r g b)",
                        self.s.text(t)
                    ),
                ));
            }
            extra[n] = self.s.number_of(t, "a vertex's weight or colour")?;
            n += 1;
            last = t;
        }
        match n {
            0 => {}
            1 if extra[0] == 1.0 => {}
            1 => self.warnings.add("w", || {
                (
                    Some(self.s.location(last)),
                    "vertex weight ignored (it applies to free-form geometry only)".into(),
                    "{n} vertex weights ignored (they apply to free-form geometry only)".into(),
                )
            }),
            3 | 4 => self.warnings.add("colour", || {
                (
                    Some(self.s.location(k)),
                    "vertex colour ignored: rayshade has no per-vertex colours".into(),
                    "{n} vertex colours ignored: rayshade has no per-vertex colours".into(),
                )
            }),
            _ => {
                return Err(self.s.error_after(
                    last,
                    "expected a vertex: x y z, then an optional w or r g b",
                ));
            }
        }
        self.mesh.positions.push(p);
        check_count(&self.s, k, self.mesh.positions.len(), "vertices")
    }

    /// `vt u [v [w]]`; `w` (for 3D textures) has no use here.
    fn texcoord(&mut self, k: Token) -> Result<(), Diagnostic> {
        let text = self.mesh.texts[2].bytes();
        let u = self.s.number_text("the u coordinate", Some(text))?;
        text.push(b' ');
        let mut v = 0.0;
        match self.s.token() {
            None => text.push(b'0'),
            Some(t) => v = self.s.number_of_text(t, "the v coordinate", Some(text))?,
        }
        self.mesh.texts[2].end_item();
        if let Some(t) = self.s.token() {
            let w = self.s.number_of(t, "the w coordinate")?;
            if w != 0.0 {
                self.warnings.add("vt w", || {
                    (
                        Some(self.s.location(t)),
                        "third texture coordinate ignored: rayshade's are (u, v)".into(),
                        "{n} third texture coordinates ignored: rayshade's are (u, v)".into(),
                    )
                });
            }
            self.s.finish("vt")?;
        }
        self.mesh.uvs.push(Vec2 { u, v });
        check_count(&self.s, k, self.mesh.uvs.len(), "texture coordinates")
    }

    fn set_group(&mut self, name: String) {
        let next = self.mesh.groups.len() as u32;
        self.group = *self.group_ids.entry(name.clone()).or_insert(next);
        if self.group == next {
            self.mesh.groups.push(name);
        }
    }

    /// The index `text` (part of a corner token `t`, from byte `offset`)
    /// resolved against the `count` items defined so far.
    fn resolve(
        &self,
        t: Token,
        offset: usize,
        text: &[u8],
        count: usize,
        refers: Refers,
    ) -> Result<u32, Diagnostic> {
        let index = parse_index(text);
        match index {
            Some(i) if i > 0 && i as u64 <= count as u64 => return Ok((i - 1) as u32),
            Some(i) if i < 0 && i.unsigned_abs() <= count as u64 => {
                return Ok((count as i64 + i) as u32);
            }
            _ => {}
        }
        let part = Token {
            start: t.start + offset,
            end: t.start + offset + text.len(),
            ..t
        };
        let (one, many) = refers.what();
        let defined = match count {
            0 => format!("no {many} are defined before this face"),
            1 => format!("only 1 {one} is defined before this face"),
            n => format!("only {n} {many} are defined before this face"),
        };
        match index {
            Some(0) => Err(self.s.error(
                part,
                format!("{one} index 0: indices start at 1 (or count back from -1)"),
            )),
            Some(i) if i > 0 => Err(self
                .s
                .error(part, format!("there is no {one} {i}: {defined}"))),
            Some(i) => Err(self.s.error(
                part,
                format!("{one} index {i} counts back past the first {one}: {defined}"),
            )),
            None => Err(self.s.error(
                part,
                format!(
                    "expected a {one} index (a whole number), found `{}`",
                    String::from_utf8_lossy(text)
                ),
            )),
        }
    }

    /// A corner `v`, `v/vt`, `v//vn` or `v/vt/vn`.
    fn corner(&self, t: Token) -> Result<Corner, Diagnostic> {
        let b = self.s.bytes(t);
        let malformed = || {
            self.s.error(
                t,
                format!(
                    "expected a face corner (v, v/vt, v//vn or v/vt/vn), found `{}`",
                    self.s.text(t)
                ),
            )
        };
        let mut parts = b.splitn(3, |&c| c == b'/');
        let v = parts.next().unwrap_or_default();
        let vt = parts.next();
        let vn = parts.next();
        if v.is_empty()
            || vn.is_some_and(|vn| vn.is_empty() || vn.contains(&b'/'))
            || (vt == Some(&[]) && vn.is_none())
        {
            return Err(malformed());
        }
        let m = &self.mesh;
        let mut c = Corner {
            v: self.resolve(t, 0, v, m.positions.len(), Refers::Vertex)?,
            vt: NONE,
            vn: NONE,
        };
        let mut offset = v.len() + 1;
        if let Some(vt) = vt {
            if !vt.is_empty() {
                c.vt = self.resolve(t, offset, vt, m.uvs.len(), Refers::TexCoord)?;
            }
            offset += vt.len() + 1;
        }
        if let Some(vn) = vn {
            c.vn = self.resolve(t, offset, vn, m.normals.len(), Refers::Normal)?;
        }
        Ok(c)
    }

    fn face(&mut self, k: Token) -> Result<(), Diagnostic> {
        let mut corners = std::mem::take(&mut self.corners);
        corners.clear();
        let result = self.face_corners(k, &mut corners);
        self.corners = corners;
        result
    }

    fn face_corners(
        &mut self,
        k: Token,
        corners: &mut Vec<(Corner, Token)>,
    ) -> Result<(), Diagnostic> {
        let mut last = k;
        while let Some(t) = self.s.token() {
            corners.push((self.corner(t)?, t));
            last = t;
        }
        if corners.len() < 3 {
            return Err(self.s.error_after(
                last,
                format!(
                    "a face needs at least 3 corners; this one has {}",
                    corners.len()
                ),
            ));
        }
        let with_uv = corners.iter().filter(|(c, _)| c.vt != NONE).count();
        let with_normal = corners.iter().filter(|(c, _)| c.vn != NONE).count();
        let mixed = |n: usize| n != 0 && n != corners.len();
        if mixed(with_uv) || mixed(with_normal) {
            self.warnings.add("mixed corners", || {
                (
                    Some(self.s.location(k)),
                    "face whose corners differ in form (some with texture coordinates or normals, some without): it gets only what all have".into(),
                    "{n} faces whose corners differ in form (some with texture coordinates or normals, some without): each gets only what all have".into(),
                )
            });
        }
        let uv = with_uv == corners.len();
        let mut normals = with_normal == corners.len();
        if normals
            && let Some((_, t)) = corners
                .iter()
                .find(|(c, _)| self.short_normals[c.vn as usize])
        {
            let t = *t;
            self.warnings.add("short normal", || {
                (
                    Some(self.s.location(t)),
                    "face with a vertex normal shorter than 1e-5, which rayshade refuses: written without normals".into(),
                    "{n} faces with a vertex normal shorter than 1e-5, which rayshade refuses: written without normals".into(),
                )
            });
            normals = false;
        }
        for (c, _) in corners.iter_mut() {
            if !uv {
                c.vt = NONE;
            }
            if !normals {
                c.vn = NONE;
            }
        }
        self.mesh.stats.faces += 1;
        let run = Run {
            group: self.group,
            material: self.material,
            start: self.mesh.tris.len(),
        };
        let p = |c: &Corner| self.mesh.positions[c.v as usize];
        let mut kept = Vec::with_capacity(corners.len() - 2);
        let mut degenerate = 0u64;
        for i in 1..corners.len() - 1 {
            let tri = [corners[0].0, corners[i].0, corners[i + 1].0];
            let [a, b, c] = tri.map(|c| p(&c));
            match rayshade_shape(a, b, c) {
                Shape::Fine => {}
                Shape::Small(size) => self.smallest = self.smallest.min(size),
                Shape::Degenerate => {
                    degenerate += 1;
                    continue;
                }
            }
            if uv && !normals && !geometric_normal(a, b, c).is_finite() {
                return Err(self.s.error(
                    k,
                    "this face is too large for its normal to be computed (its coordinates overflow)",
                ));
            }
            kept.push(tri);
        }
        if degenerate > 0 {
            self.mesh.stats.degenerate += degenerate;
            for _ in 0..degenerate {
                self.warnings.add("degenerate", || {
                    (
                        Some(self.s.location(k)),
                        "degenerate triangle left out (its corners are collinear or coincide)".into(),
                        "{n} degenerate triangles left out (their corners are collinear or coincide)".into(),
                    )
                });
            }
        }
        if kept.is_empty() {
            return Ok(());
        }
        let last = self.mesh.runs.last();
        if last.is_none_or(|l| (l.group, l.material) != (run.group, run.material)) {
            self.mesh.runs.push(run);
        }
        self.mesh.stats.triangles += kept.len() as u64;
        self.mesh.tris.extend(kept);
        Ok(())
    }

    /// `mtllib FILE...`: each library is read once, when first named. A
    /// name with spaces is tried whole before it is split.
    fn mtllib(&mut self, k: Token) -> Result<(), Diagnostic> {
        let mut tokens = Vec::new();
        while let Some(t) = self.s.token() {
            tokens.push(t);
        }
        let Some(&first) = tokens.first() else {
            return Err(self.s.error_after(k, "expected a file name after `mtllib`"));
        };
        if tokens.len() > 1 {
            let whole = Token {
                end: tokens[tokens.len() - 1].end,
                ..first
            };
            let name = self.s.text(whole);
            if self.libraries_read.contains(&name) {
                return Ok(());
            }
            if !name.contains('\n')
                && let Ok(found) = self.mtl.read(&name)
            {
                return self.library(whole, name, Ok(found));
            }
        }
        for t in tokens {
            let name = self.s.text(t);
            if self.libraries_read.contains(&name) {
                continue;
            }
            let found = self.mtl.read(&name);
            self.library(t, name, found)?;
        }
        Ok(())
    }

    fn library(
        &mut self,
        t: Token,
        name: String,
        found: Result<(String, Vec<u8>), ReadError>,
    ) -> Result<(), Diagnostic> {
        self.libraries_read.push(name.clone());
        match found {
            Ok((file, bytes)) => {
                let bytes = without_bom(&bytes);
                if let Some(at) = memchr::memchr(0, bytes) {
                    return Err(binary_error(&file, bytes, at));
                }
                mtl::parse(
                    file.into(),
                    bytes,
                    &mut self.mesh.library,
                    &mut self.warnings,
                )
            }
            Err(e) => {
                self.warnings.add(&format!("mtllib {name}"), || {
                    (
                        Some(self.s.location(t)),
                        format!("cannot read the material library `{name}`: {e}; its materials are undefined"),
                        format!("cannot read the material library `{name}` (named {{n}} times): {e}; its materials are undefined"),
                    )
                });
                Ok(())
            }
        }
    }

    fn finish(mut self) -> Result<Mesh, ObjError> {
        let m = &mut self.mesh;
        m.surfaces = m
            .library
            .materials
            .iter()
            .map(|mat| mat.surface(&mut self.warnings))
            .collect();
        // One warning for all undefined materials: a mesh written without
        // its library names hundreds.
        let undefined: Vec<&Used> = m
            .used
            .iter()
            .filter(|u| !m.library.by_name.contains_key(&u.name))
            .collect();
        if let Some(first) = undefined.first() {
            let message = match undefined.len() {
                1 => format!(
                    "material `{}` is not defined by any material library: its faces get no surface",
                    first.name
                ),
                n => format!(
                    "{n} materials (`{}`, `{}`{}) are not defined by any material library: their faces get no surface; the first is named",
                    first.name,
                    undefined[1].name,
                    if n > 2 { ", ..." } else { "" }
                ),
            };
            self.warnings.add("undefined materials", || {
                (Some(first.first.clone()), message, String::new())
            });
        }
        m.stats.vertices = m.positions.len();
        m.stats.normals = m.normals.len();
        m.stats.texcoords = m.uvs.len();
        m.stats.materials = m.library.materials.len();
        let mut has_triangles = vec![false; m.groups.len()];
        for r in &m.runs {
            has_triangles[r.group as usize] = true;
        }
        m.stats.groups = has_triangles.iter().filter(|&&t| t).count();
        if self.smallest < EPSILON {
            rescale(m, self.smallest, &mut self.warnings);
        }
        m.stats.scale = 2f64.powi(m.scale_exp);
        if m.tris.is_empty() {
            let message = if m.stats.faces == 0 {
                format!("{} has no faces: there is nothing to convert", m.source)
            } else {
                format!(
                    "all {} triangles of {} are degenerate: there is nothing to convert",
                    m.stats.degenerate, m.source
                )
            };
            return Err(Diagnostic::error(message, None).into());
        }
        self.mesh.warnings = self.warnings.finish();
        Ok(self.mesh)
    }
}

/// How rayshade takes a triangle.
enum Shape {
    Fine,
    /// Rayshade would drop it as degenerate (the cross product of its
    /// edges, whose length is given, is shorter than 1e-5), but at a larger
    /// scale it is a triangle.
    Small(f64),
    /// Its corners are collinear, up to rounding, or coincide: no scale
    /// makes it a triangle.
    Degenerate,
}

/// Below this sine of the angle between its edges (up to rounding of
/// collinear corners' coordinates), a triangle is a line.
const COLLINEAR: f64 = 1e-10;

fn rayshade_shape(a: Vec3, b: Vec3, c: Vec3) -> Shape {
    // Rayshade's own test, on the very numbers it will read back.
    if Triangle::flat(a, b, c, false).is_ok() {
        return Shape::Fine;
    }
    let (e0, e1) = (b - a, c - b);
    let size = e0.cross(e1).length();
    if size > COLLINEAR * e0.length() * e1.length() {
        Shape::Small(size)
    } else {
        Shape::Degenerate
    }
}

/// Largest coordinate a rescaled mesh may have.
const MAX_RESCALED: f64 = 1e50;

/// A mesh of triangles too small for rayshade (a million over a metre are
/// about 1e-6 in rayshade's measure, which it drops below 1e-5) is
/// written 2^k times larger, k the least that makes the smallest one
/// (`smallest`) a triangle with a margin, and its objects carry
/// `scale 2^-k`: powers of two scale every coordinate exactly, and the
/// triangles' own cross products by exactly 4^k, so what rayshade computes
/// at that scale is what it would at the mesh's own with a smaller EPSILON.
/// The scale is bounded (MAX_RESCALED for the largest coordinate of a
/// triangle); triangles still too small then are left out as degenerate.
fn rescale(m: &mut Mesh, smallest: f64, warnings: &mut Warnings) {
    // The triangles' vertices: the others are never written.
    let mut largest: f64 = 0.0;
    for t in &m.tris {
        for c in t {
            let p = m.positions[c.v as usize];
            largest = largest.max(p.x.abs()).max(p.y.abs()).max(p.z.abs());
        }
    }
    let mut k = 0;
    while k < 1000 && smallest * 4f64.powi(k) < 2.0 * EPSILON {
        k += 1;
    }
    while k > 0 && largest * 2f64.powi(k) > MAX_RESCALED {
        k -= 1;
    }
    m.scale_exp = k;
    let scale = 2f64.powi(k);
    let fits = |t: &[Corner; 3]| {
        let [a, b, c] = t.map(|c| m.positions[c.v as usize] * scale);
        Triangle::flat(a, b, c, false).is_ok()
    };
    let dropped = m.tris.iter().filter(|t| !fits(t)).count() as u64;
    if dropped == 0 {
        return;
    }
    // Rebuild the runs around the triangles that stay.
    let mut tris = Vec::with_capacity(m.tris.len());
    let mut runs: Vec<Run> = Vec::with_capacity(m.runs.len());
    for (i, r) in m.runs.iter().enumerate() {
        let end = m.runs.get(i + 1).map_or(m.tris.len(), |n| n.start);
        let start = tris.len();
        tris.extend(m.tris[r.start..end].iter().copied().filter(|t| fits(t)));
        let same = runs
            .last()
            .is_some_and(|l| (l.group, l.material) == (r.group, r.material));
        if tris.len() > start && !same {
            runs.push(Run { start, ..*r });
        }
    }
    m.tris = tris;
    m.runs = runs;
    m.stats.triangles -= dropped;
    m.stats.degenerate += dropped;
    let groups = m
        .runs
        .iter()
        .map(|r| r.group)
        .collect::<std::collections::HashSet<_>>();
    m.stats.groups = groups.len();
    warnings.add("too small", || {
        (
            None,
            format!("{dropped} triangles left out as degenerate: they are too small for rayshade even when the mesh is scaled up by 2^{k}"),
            String::new(),
        )
    });
}

/// The unit normal of a triangle's vertex order, from the cross product of
/// its edges as rayshade's triangle computes it, divided by its largest
/// component first so that the length cannot overflow (a triangle 1e200
/// across would get a zero normal, which rayshade refuses). Not finite
/// when the cross product itself overflows.
fn geometric_normal(a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let n = (b - a).cross(c - b);
    let largest = n.x.abs().max(n.y.abs()).max(n.z.abs());
    (n * (1.0 / largest)).normalized()
}

fn check_count(s: &Scanner, k: Token, count: usize, what: &str) -> Result<(), Diagnostic> {
    if count >= NONE as usize {
        return Err(s.error(
            k,
            format!("too many {what}: at most {} are supported", NONE - 1),
        ));
    }
    Ok(())
}

/// OBJ statements read but not converted, with the reason.
fn unsupported(keyword: &[u8]) -> Option<&'static str> {
    Some(match keyword {
        b"p" => "points are not surfaces",
        b"l" => "lines are not surfaces",
        b"vp" | b"cstype" | b"deg" | b"bmat" | b"step" | b"curv" | b"curv2" | b"surf" | b"parm"
        | b"trim" | b"hole" | b"scrv" | b"sp" | b"end" | b"con" => {
            "free-form curves and surfaces are not converted"
        }
        b"mg" => "merging groups are not converted",
        b"lod" | b"bevel" | b"c_interp" | b"d_interp" | b"ctech" | b"stech" | b"shadow_obj"
        | b"trace_obj" | b"maplib" | b"usemap" => "display and render attributes are not converted",
        _ => return None,
    })
}

#[cfg(test)]
mod tests;
