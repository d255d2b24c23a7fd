//! A read mesh as rayshade 4.0 text: a comment naming what is where, the
//! optional camera and lights (`--scene`), the surfaces, one named object
//! per group, the named whole and its instance.
//!
//! Meshes reuse each vertex in about six triangles, so the text of every
//! vertex, normal and texture coordinate is made once and copied where it
//! is used; the output goes out in chunks of about a megabyte.

use std::collections::HashSet;
use std::io;

use super::mtl::Component;
use super::number::{TextTable, push_number};
use super::{Corner, Mesh, NONE, ObjError, geometric_normal};
use crate::cancel::Cancel;
use crate::lang::diag::Diagnostic;
use crate::lang::keywords::Keyword;
use crate::math::{Vec3, vec3};

/// How the output is laid out.
#[derive(Clone, Debug)]
pub struct WriteOptions {
    /// Add a camera, a light and ambient light framing the mesh, seen from
    /// the front with `up` up, so the output renders as it is.
    pub scene: bool,
    /// The mesh's up axis, for `scene`.
    pub up: Axis,
    /// End with `object MESH`, an instance of the whole mesh; without it
    /// the output only names things, for a scene that `#include`s it.
    pub instance: bool,
    /// The whole mesh's object name (default: from the file's name).
    pub name: Option<String>,
    /// Group objects as `grid N N N` instead of `list` (for rayshade 4.0,
    /// where lists are slow; this project builds a hierarchy for both).
    pub grid: Option<u32>,
    pub cancel: Cancel,
}

impl Default for WriteOptions {
    fn default() -> WriteOptions {
        WriteOptions {
            scene: false,
            up: Axis::Y,
            instance: true,
            name: None,
            grid: None,
            cancel: Cancel::default(),
        }
    }
}

/// A coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
}

/// Bytes gathered before they are written out.
const CHUNK: usize = 1 << 20;

/// Rayshade names for the OBJ file's names.
#[derive(Default)]
struct Names {
    taken: HashSet<String>,
}

impl Names {
    /// A unique rayshade name for `original`: letters, digits and `_`
    /// (runs of `_` made one, so no name looks like a predefined macro to
    /// the preprocessor), starting with a letter (else `prefix` comes
    /// first), not a keyword.
    fn make(&mut self, original: &str, prefix: &str) -> String {
        let mut name = String::with_capacity(original.len());
        for c in original.chars() {
            let c = if c.is_ascii_alphanumeric() { c } else { '_' };
            if !(c == '_' && name.ends_with('_')) {
                name.push(c);
            }
        }
        if !name.starts_with(|c: char| c.is_ascii_alphabetic()) {
            name = format!("{prefix}{}", name.trim_start_matches('_'));
        }
        if Keyword::from_text(&name).is_some() {
            name.push('_');
        }
        let mut unique = name.clone();
        let mut n = 2;
        let sep = if name.ends_with('_') { "" } else { "_" };
        while !self.taken.insert(unique.clone()) {
            unique = format!("{name}{sep}{n}");
            n += 1;
        }
        unique
    }
}

/// Text safe inside a `/* */` comment (no `*`), and one that leaves the
/// output plain for the preprocessor (no `#`, `//`, `__`, `\` or control
/// characters).
fn comment_text(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        let c = if c.is_control() || matches!(c, '#' | '*' | '\\') {
            '?'
        } else {
            c
        };
        if !(matches!(c, '_' | '/') && out.ends_with(c)) {
            out.push(c);
        }
    }
    out
}

fn plural(n: u64, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

struct Out<'o> {
    buf: Vec<u8>,
    sink: &'o mut dyn io::Write,
    cancel: &'o Cancel,
}

impl Out<'_> {
    fn line(&mut self, parts: &[&[u8]]) {
        for p in parts {
            self.buf.extend_from_slice(p);
        }
        self.buf.push(b'\n');
    }

    fn flush_if_full(&mut self) -> Result<(), ObjError> {
        if self.buf.len() >= CHUNK {
            if self.cancel.is_set() {
                return Err(ObjError::Interrupted);
            }
            self.sink.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }

    fn finish(self) -> Result<(), ObjError> {
        self.sink.write_all(&self.buf)?;
        self.sink.flush()?;
        Ok(())
    }
}

pub(super) fn write(
    mesh: &Mesh,
    opts: &WriteOptions,
    sink: &mut dyn io::Write,
) -> Result<(), ObjError> {
    let mut out = Out {
        buf: Vec::with_capacity(CHUNK + (CHUNK >> 2)),
        sink,
        cancel: &opts.cancel,
    };
    let layout = Layout::of(mesh, opts);
    header(&mut out, mesh, &layout, opts);
    if opts.scene {
        scene(&mut out, mesh, opts)?;
    }
    surfaces(&mut out, &layout);
    out.flush_if_full()?;
    triangles(&mut out, mesh, &layout, opts)?;
    if !layout.single {
        out.line(&[b"name ", layout.whole.as_bytes(), b" list"]);
        for g in layout.groups.iter().filter(|g| g.triangles > 0) {
            out.line(&[b"object ", g.name.as_bytes()]);
        }
        out.line(&[b"end"]);
    }
    if opts.instance {
        out.line(&[b"object ", layout.whole.as_bytes()]);
    }
    out.finish()
}

struct GroupOut {
    name: String,
    triangles: u64,
    /// Its runs (indices of `Mesh::runs`), those without a surface first.
    runs: Vec<usize>,
}

/// The names and order of everything written.
struct Layout {
    groups: Vec<GroupOut>,
    whole: String,
    /// Per library material: its surface name and components.
    surfaces: Vec<(String, Vec<Component>)>,
    /// Per used material: the library material's index, if one defines it.
    used_surface: Vec<Option<usize>>,
    /// One group only: its object is the whole mesh.
    single: bool,
}

impl Layout {
    fn of(mesh: &Mesh, opts: &WriteOptions) -> Layout {
        let mut groups: Vec<GroupOut> = mesh
            .groups
            .iter()
            .map(|_| GroupOut {
                name: String::new(),
                triangles: 0,
                runs: Vec::new(),
            })
            .collect();
        let used_surface: Vec<Option<usize>> = mesh
            .used
            .iter()
            .map(|u| mesh.library.by_name.get(&u.name).copied())
            .collect();
        for (i, r) in mesh.runs.iter().enumerate() {
            let end = mesh.runs.get(i + 1).map_or(mesh.tris.len(), |n| n.start);
            let g = &mut groups[r.group as usize];
            g.triangles += (end - r.start) as u64;
            g.runs.push(i);
        }
        // Within a group, triangles without a surface come first (no
        // `applysurf` before them), then each material's in turn.
        let surface_of = |run: usize| {
            let m = mesh.runs[run].material;
            if m == NONE {
                None
            } else {
                used_surface[m as usize]
            }
        };
        for g in &mut groups {
            g.runs.sort_by_key(|&r| surface_of(r).map_or(0, |s| s + 1));
        }
        // The whole mesh is named first, so that it keeps the plain name
        // (`object teapot`) when a group has the same.
        let stem = opts.name.clone().unwrap_or_else(|| {
            std::path::Path::new(&mesh.source)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .filter(|s| s != "-" && !s.is_empty())
                .unwrap_or_else(|| "mesh".into())
        });
        let mut object_names = Names::default();
        let whole = object_names.make(&stem, "mesh_");
        let written = groups.iter().filter(|g| g.triangles > 0).count();
        for (g, original) in groups.iter_mut().zip(&mesh.groups) {
            if g.triangles > 0 {
                // A mesh of one group is that group.
                g.name = if written == 1 {
                    whole.clone()
                } else {
                    object_names.make(original, "g_")
                };
            }
        }
        let mut surface_names = Names::default();
        let surfaces = mesh
            .library
            .materials
            .iter()
            .zip(&mesh.surfaces)
            .map(|(m, components)| (surface_names.make(&m.name, "m_"), components.clone()))
            .collect();
        Layout {
            groups,
            whole,
            surfaces,
            used_surface,
            single: written == 1,
        }
    }
}

fn header(out: &mut Out, mesh: &Mesh, layout: &Layout, opts: &WriteOptions) {
    let st = &mesh.stats;
    let mut lines = vec![format!(
        "/* Converted from {} by obj2shade:",
        comment_text(&mesh.source)
    )];
    lines.push(format!(
        " * {} read, {} written ({} left out as degenerate);",
        plural(st.faces, "face", "faces"),
        plural(st.triangles, "triangle", "triangles"),
        st.degenerate
    ));
    lines.push(format!(
        " * {}, {}.",
        plural(st.groups as u64, "group", "groups"),
        plural(st.materials as u64, "material", "materials")
    ));
    let instanced = if opts.instance {
        ", instanced at the end"
    } else {
        ""
    };
    lines.push(if layout.single {
        format!(" * The mesh is object {}{instanced}:", layout.whole)
    } else {
        format!(
            " * The whole mesh is object {}{instanced}; each group is an object:",
            layout.whole
        )
    });
    for (g, original) in layout.groups.iter().zip(&mesh.groups) {
        if g.triangles > 0 {
            lines.push(format!(
                " *   {} (OBJ group `{}`): {}",
                g.name,
                comment_text(original),
                plural(g.triangles, "triangle", "triangles")
            ));
        }
    }
    for ((name, _), m) in layout.surfaces.iter().zip(&mesh.library.materials) {
        if *name != m.name {
            lines.push(format!(
                " * Surface {name} is material `{}`.",
                comment_text(&m.name)
            ));
        }
    }
    if mesh.scale_exp != 0 {
        lines.push(format!(
            " * Its triangles are too small for rayshade at its own size: the\n * coordinates are written {} times larger, exactly, and each group\n * object is scaled back by as much.",
            mesh.stats.scale
        ));
    }
    for line in &lines {
        out.line(&[line.as_bytes()]);
    }
    out.line(&[b" */"]);
}

/// A camera that frames the bounding box of the triangles written, from
/// the front, to the right and above (with Y up, OBJ's convention, the
/// front is +Z; with Z up, -Y; with X up, +Z); a
/// light from above on the right, and dim ambient
/// light (exporters often write `Ka 1 1 1`, which full ambient light would
/// turn white).
fn scene(out: &mut Out, mesh: &Mesh, opts: &WriteOptions) -> Result<(), ObjError> {
    let mut lo = vec3(f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    for t in &mesh.tris {
        for c in t {
            let p = mesh.positions[c.v as usize];
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    // Halves first, and the length scaled, so that no step overflows short
    // of the largest doubles.
    let centre = lo * 0.5 + hi * 0.5;
    let half = hi * 0.5 - lo * 0.5;
    let largest = half.x.max(half.y).max(half.z);
    let radius = if largest > 0.0 {
        ((half * (1.0 / largest)).length() * largest).max(1e-3)
    } else {
        1e-3
    };
    let fov: f64 = 45.0;
    let distance = radius / (fov.to_radians() * 0.5).sin() * 1.05;
    // In the mesh's frame: to the right, up, to the front.
    let (up, front) = match opts.up {
        Axis::X => (vec3(1.0, 0.0, 0.0), vec3(0.0, 0.0, 1.0)),
        Axis::Y => (vec3(0.0, 1.0, 0.0), vec3(0.0, 0.0, 1.0)),
        Axis::Z => (vec3(0.0, 0.0, 1.0), vec3(0.0, -1.0, 0.0)),
    };
    let right = up.cross(front);
    let towards = |r: f64, u: f64, f: f64| (right * r + up * u + front * f).normalized();
    let eye = centre + towards(0.6, 0.45, 1.0) * distance;
    let light = towards(0.7, 1.0, 0.45);
    let vector = |v: Vec3| {
        let mut b = Vec::new();
        for (i, x) in [v.x, v.y, v.z].into_iter().enumerate() {
            if i > 0 {
                b.push(b' ');
            }
            push_number(&mut b, x);
        }
        b
    };
    if !(eye.is_finite() && centre.is_finite()) {
        return Err(ObjError::from(Diagnostic::error(
            "the mesh is too large for --scene to frame it (its coordinates are near the largest numbers)",
            None,
        )));
    }
    out.line(&[b"/* --scene: a view of the mesh's bounding box */"]);
    out.line(&[b"eyep ", &vector(eye)]);
    out.line(&[b"lookp ", &vector(centre)]);
    out.line(&[b"up ", &vector(up)]);
    out.line(&[b"fov 45"]);
    out.line(&[b"light 1 directional ", &vector(light)]);
    out.line(&[b"light 0.2 ambient"]);
    Ok(())
}

fn surfaces(out: &mut Out, layout: &Layout) {
    for (name, components) in &layout.surfaces {
        let mut b = Vec::new();
        b.extend_from_slice(b"surface ");
        b.extend_from_slice(name.as_bytes());
        for (keyword, values) in components {
            b.push(b' ');
            b.extend_from_slice(keyword.as_bytes());
            for &v in values {
                b.push(b' ');
                push_number(&mut b, v);
            }
        }
        out.line(&[&b]);
    }
}

fn triangles(
    out: &mut Out,
    mesh: &Mesh,
    layout: &Layout,
    opts: &WriteOptions,
) -> Result<(), ObjError> {
    let scale = 2f64.powi(mesh.scale_exp);
    let rescaled;
    let positions = if mesh.scale_exp == 0 {
        &mesh.texts[0]
    } else {
        // Multiplying by a power of two is exact.
        let mut t = TextTable::default();
        for p in &mesh.positions {
            let p = *p * scale;
            if p.is_finite() {
                t.push_numbers(&[p.x, p.y, p.z]);
            } else {
                // A vertex of no triangle (the scale is bounded by those
                // of triangles), whose text is never written.
                t.push_numbers(&[0.0; 3]);
            }
        }
        rescaled = t;
        &rescaled
    };
    let [_, normals, uvs] = &mesh.texts;
    let aggregate = match opts.grid {
        Some(n) => format!(" grid {n} {n} {n}"),
        None => " list".into(),
    };
    let end = if mesh.scale_exp == 0 {
        b"end".to_vec()
    } else {
        let mut e = b"end scale".to_vec();
        for _ in 0..3 {
            e.push(b' ');
            push_number(&mut e, 1.0 / scale);
        }
        e
    };
    let mut normal_text = Vec::new();
    for g in layout.groups.iter().filter(|g| g.triangles > 0) {
        out.line(&[b"name ", g.name.as_bytes(), aggregate.as_bytes()]);
        let mut current = None;
        for &r in &g.runs {
            let run = mesh.runs[r];
            let surface = if run.material == NONE {
                None
            } else {
                layout.used_surface[run.material as usize]
            };
            if surface != current
                && let Some(s) = surface
            {
                out.line(&[b"applysurf ", layout.surfaces[s].0.as_bytes()]);
                current = surface;
            }
            let end = mesh.runs.get(r + 1).map_or(mesh.tris.len(), |n| n.start);
            for tri in &mesh.tris[run.start..end] {
                triangle(out, mesh, tri, [positions, normals, uvs], &mut normal_text);
                out.flush_if_full()?;
            }
        }
        out.line(&[&end]);
    }
    Ok(())
}

fn triangle(
    out: &mut Out,
    mesh: &Mesh,
    tri: &[Corner; 3],
    [positions, normals, uvs]: [&TextTable; 3],
    normal_text: &mut Vec<u8>,
) {
    let b = &mut out.buf;
    let uv = tri[0].vt != NONE;
    let smooth = tri[0].vn != NONE;
    if uv && !smooth {
        let [p0, p1, p2] = tri.map(|c| mesh.positions[c.v as usize]);
        let n = geometric_normal(p0, p1, p2);
        normal_text.clear();
        for (i, x) in [n.x, n.y, n.z].into_iter().enumerate() {
            if i > 0 {
                normal_text.push(b' ');
            }
            push_number(normal_text, x);
        }
    }
    b.extend_from_slice(if uv { b"triangleuv" } else { b"triangle" });
    for c in tri {
        b.push(b' ');
        b.extend_from_slice(positions.get(c.v));
        if smooth {
            b.push(b' ');
            b.extend_from_slice(normals.get(c.vn));
        } else if uv {
            b.push(b' ');
            b.extend_from_slice(normal_text);
        }
        if uv {
            b.push(b' ');
            b.extend_from_slice(uvs.get(c.vt));
        }
    }
    b.push(b'\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_rayshade_names() {
        let mut n = Names::default();
        assert_eq!(n.make("Cube.001", "g_"), "Cube_001");
        assert_eq!(n.make("Cube 001", "g_"), "Cube_001_2");
        assert_eq!(n.make("2nd part", "g_"), "g_2nd_part");
        assert_eq!(n.make("__FILE__", "g_"), "g_FILE_");
        assert_eq!(n.make("sphere", "g_"), "sphere_");
        assert_eq!(n.make("", "g_"), "g_");
        assert_eq!(n.make("ÄÖ", "g_"), "g_2");
        assert_eq!(n.make("ÄÖ", "g_"), "g_3");
    }

    #[test]
    fn comments_stay_comments() {
        assert_eq!(
            comment_text("a */ b // c # d\n__x/y"),
            "a ?/ b / c ? d?_x/y"
        );
    }
}
