//! Wavefront OBJ, through tobj, behind a line-numbered check of our own.
//!
//! tobj (with `triangulate` and `single_index`) does the real work: it resolves relative
//! (negative) indices and turns each distinct `v/vt/vn` triple
//! into one vertex. But it reports no line numbers, happily loads NaN positions, turns a
//! face of one or two vertices into a degenerate triangle, and can overflow on wild
//! indices. So the text is first scanned here, line by line: every `v`, `vt`, `vn` and `f`
//! line is checked and the first bad one is reported with its line number. The scan also
//! writes the cleaned copy that tobj parses, holding only `v x y z`, `vt u v`, `vn x y z`,
//! `f ...`, `o` and `g` lines, with every polygon already cut into triangles
//! ([`super::polygon`]: a fan where the fan stays inside, ear clipping where it would not).
//!
//! Choices, each tested below:
//! - Vertex colours (`v x y z r g b`) are ignored and never parsed, so a NaN colour, as in
//!   `nancolor.obj`, loads fine. A NaN (or infinite) position, normal or UV is passed on to
//!   the repair step ([`super::repair`]): triangles on a bad position are skipped and counted,
//!   with the first bad line in the warning, and only a file with nothing left is refused.
//! - `v x y z w` is divided by `w` (as tobj does); `w = 0` is an error.
//! - `l` (polyline) and `p` (point) elements are not surfaces and are ignored: a file with
//!   only those has no faces ([`MeshError::NoFaces`]).
//! - `mtllib` and `usemtl` are recorded here (as [`MeshParts`]: the library, the material
//!   names and each triangle's name) and dropped before tobj sees them. No `.mtl` file is
//!   opened while loading: the scene opens it ([`super::mtl`]) only when an object takes its
//!   materials, so a missing one (`notenoughindices.obj` names a `surface.mtl` that does not
//!   exist) fails nothing that does not need it.
//! - Every model (`o`/`g`) of the file is merged into one [`MeshData`], with indices offset.
//!   Normals (and separately UVs) are kept only when every face vertex of every model has
//!   them; if any face vertex lacks one, the attribute is dropped for the whole mesh rather
//!   than invented, and the renderer falls back to geometric normals (or no texture).
//! - Vertices are tobj's single-index vertices: one per distinct `v/vt/vn` triple, in order
//!   of first use. `v` lines that no face uses are left out.
//! - Any index out of range (including a `vt` or `vn` index in a file that has none, index
//!   0, or a reference to a vertex defined later) is an error naming the line.
//! - A line ending in a backslash continues on the next (the format's line continuation);
//!   errors name the line a continued line starts on.
//! - Inline `#` comments are allowed; invalid UTF-8 is replaced (it can only matter in
//!   names, which are unused).
use super::{DataProblem, IndexKind, Location, MeshData, MeshError, MeshParts, shown};
use glam::{Vec2, Vec3};
use std::fmt::Write as _;
use std::path::Path;

/// Reads and loads an OBJ file.
pub(super) fn load(path: &Path) -> Result<MeshData, MeshError> {
    let bytes = crate::os::files::read(path).map_err(|e| MeshError::io(path, e))?;
    parse(path, &String::from_utf8_lossy(&bytes))
}

/// Loads OBJ text; `path` is only used in errors.
pub(super) fn parse(path: &Path, text: &str) -> Result<MeshData, MeshError> {
    // Some Windows tools start the file with a byte-order mark.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let scanned = scan(path, text)?;
    if scanned.faces == 0 {
        return Err(MeshError::NoFaces {
            path: path.to_path_buf(),
            vertices: scanned.positions,
        });
    }
    // Triangulate, one index per vertex, ignore points and lines: exactly tobj's GPU preset,
    // which also stays valid whichever of tobj's optional features are enabled.
    let options = tobj::GPU_LOAD_OPTIONS;
    let mut reader = scanned.text.as_bytes();
    // The cleaned text has no `mtllib`, so this loader is never called; it must exist.
    let (models, _no_materials) = tobj::load_obj_buf(&mut reader, &options, |_: &Path| {
        tobj::load_mtl_buf(&mut std::io::empty())
    })
    .map_err(|e| {
        MeshError::parse(
            path,
            Location::file(),
            format!("tobj failed to load it: {e}"),
        )
    })?;
    let mut mesh = merge(path, &models)?;
    mesh.repairs.first_non_finite = scanned.first_non_finite;
    if !scanned.parts.names.is_empty() {
        if scanned.parts.of_triangle.len() != mesh.triangles.len() {
            return Err(MeshError::parse(
                path,
                Location::file(),
                "tobj triangulated the faces differently from the material scan",
            ));
        }
        mesh.parts = Some(Box::new(scanned.parts));
    }
    Ok(mesh)
}

/// What the scan found: the cleaned text for tobj and a few counts.
struct Scanned {
    text: String,
    /// Number of `v` lines.
    positions: usize,
    /// Number of `f` lines (all with at least 3 vertices).
    faces: usize,
    /// `mtllib`, `usemtl` and the material of every triangle.
    parts: MeshParts,
    /// The first `v` line with a NaN, infinite or huge position, and its vertex number.
    first_non_finite: Option<(Location, usize)>,
}

/// How many `v`, `vt`, `vn` lines there are (in the whole file, or so far).
#[derive(Clone, Copy, Default)]
struct Counts {
    v: usize,
    vt: usize,
    vn: usize,
}

/// The part of a line before any `#` comment.
fn strip_comment(line: &str) -> &str {
    line.split_once('#').map_or(line, |(before, _)| before)
}

/// The logical lines of `text` with the 1-based number of the physical line each starts on:
/// a line ending in a backslash continues on the next one (the OBJ format's line
/// continuation), joined with a space in place of the backslash.
fn logical_lines(text: &str) -> impl Iterator<Item = (usize, std::borrow::Cow<'_, str>)> {
    let mut lines = text.lines().enumerate();
    std::iter::from_fn(move || {
        let (i, first) = lines.next()?;
        let Some(head) = first.trim_end().strip_suffix('\\') else {
            return Some((i + 1, std::borrow::Cow::Borrowed(first)));
        };
        let mut joined = head.to_string();
        for (_, next) in lines.by_ref() {
            joined.push(' ');
            match next.trim_end().strip_suffix('\\') {
                Some(more) => joined.push_str(more),
                None => {
                    joined.push_str(next);
                    break;
                }
            }
        }
        Some((i + 1, std::borrow::Cow::Owned(joined)))
    })
}

/// How many `v`, `vt` and `vn` lines the whole text has (only needed for messages).
fn count_all(text: &str) -> Counts {
    let mut total = Counts::default();
    for (_, line) in logical_lines(text) {
        match strip_comment(&line).split_ascii_whitespace().next() {
            Some("v") => total.v += 1,
            Some("vt") => total.vt += 1,
            Some("vn") => total.vn += 1,
            _ => {}
        }
    }
    total
}

/// Appends `words` to `out` separated by spaces, then a line end.
fn push_line<'a>(out: &mut String, words: impl IntoIterator<Item = &'a str>) {
    for (i, w) in words.into_iter().enumerate() {
        if i > 0 {
            out.push(' ');
        }
        out.push_str(w);
    }
    out.push('\n');
}

/// Checks every line (see the module doc) and builds the cleaned copy for tobj.
fn scan(path: &Path, text: &str) -> Result<Scanned, MeshError> {
    let mut seen = Counts::default();
    let mut faces = 0;
    let mut out = String::with_capacity(text.len() / 2);
    let mut parts = MeshParts::default();
    // The current `usemtl`, as an index into `parts.names`.
    let mut current = MeshParts::UNTAGGED;
    let mut first_non_finite = None;
    // Every position so far, for triangulating polygons.
    let mut positions: Vec<Vec3> = Vec::new();
    let mut corners: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[usize; 3]> = Vec::new();
    for (line_no, line) in logical_lines(text) {
        let content = strip_comment(&line);
        let mut words = content.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        let parse_err = |message: String| MeshError::parse(path, Location::line(line_no), message);
        let invalid = |problem| MeshError::invalid(path, Location::line(line_no), problem);
        // At most the first 8 values of a line matter; `n` counts them all.
        let mut vals = [""; 8];
        let mut n = 0;
        if matches!(keyword, "v" | "vt" | "vn") {
            for w in words.clone() {
                if let Some(slot) = vals.get_mut(n) {
                    *slot = w;
                }
                n += 1;
            }
        }
        let number = |s: &str| {
            s.parse::<f32>().map_err(|_| {
                parse_err(format!(
                    "`{}` is not a number (in a `{keyword}` line)",
                    shown(s)
                ))
            })
        };
        match keyword {
            "v" => {
                if n < 3 {
                    return Err(parse_err(format!(
                        "a `v` line needs 3 coordinates, found {n}"
                    )));
                }
                let mut p = Vec3::new(number(vals[0])?, number(vals[1])?, number(vals[2])?);
                match n {
                    4 => {
                        let w = number(vals[3])?;
                        if w == 0.0 || !w.is_finite() {
                            return Err(parse_err(format!(
                                "homogeneous weight w = {w} in a `v` line: it must be finite and non-zero"
                            )));
                        }
                        p /= w;
                    }
                    5 => {
                        return Err(parse_err(
                            "a `v` line with 5 values: expected `x y z`, `x y z w` or `x y z r g b`"
                                .to_string(),
                        ));
                    }
                    _ => {} // 3 values, or 6+ with a colour, which is ignored
                }
                if !super::position_in_range(p) && first_non_finite.is_none() {
                    // Kept: the triangles that use it are skipped later, and counted.
                    first_non_finite = Some((Location::line(line_no), seen.v));
                }
                if n == 4 || !p.is_finite() {
                    // f32 Display is the shortest string that parses back to the same value.
                    let _ = writeln!(out, "v {} {} {}", p.x, p.y, p.z);
                } else {
                    push_line(&mut out, ["v", vals[0], vals[1], vals[2]]);
                }
                positions.push(p);
                seen.v += 1;
            }
            "vt" => {
                if n < 1 {
                    return Err(parse_err("a `vt` line needs at least 1 value".to_string()));
                }
                let v = if n >= 2 { vals[1] } else { "0" };
                // Checked to be numbers; NaN or infinity is repaired later.
                number(vals[0])?;
                number(v)?;
                push_line(&mut out, ["vt", vals[0], v]);
                seen.vt += 1;
            }
            "vn" => {
                if n < 3 {
                    return Err(parse_err(format!("a `vn` line needs 3 values, found {n}")));
                }
                for w in &vals[..3] {
                    number(w)?;
                }
                push_line(&mut out, ["vn", vals[0], vals[1], vals[2]]);
                seen.vn += 1;
            }
            "f" => {
                let mut count = 0;
                for w in words.clone() {
                    check_face_vertex(w, seen).map_err(|e| match e {
                        FaceVertexError::Syntax(message) => parse_err(message),
                        FaceVertexError::Range { kind, index, seen } => {
                            let total = count_all(text);
                            let total = match kind {
                                IndexKind::Vertex => total.v,
                                IndexKind::TexCoord => total.vt,
                                IndexKind::Normal => total.vn,
                            };
                            // Past the whole file, or only past the lines before this one.
                            let past_end = index == 0 || (index > 0 && index as u64 > total as u64);
                            invalid(DataProblem::IndexOutOfRange {
                                kind,
                                index,
                                available: if past_end { total } else { seen },
                                before_line: !past_end,
                            })
                        }
                    })?;
                    count += 1;
                }
                if count < 3 {
                    return Err(invalid(DataProblem::TooFewFaceVertices { count }));
                }
                if count == 3 {
                    push_line(&mut out, std::iter::once("f").chain(words));
                } else {
                    // Checked above: each names a vertex before this line.
                    corners.clear();
                    corners.extend(words.clone().map(|w| positions[vertex_of(w, seen.v)]));
                    triangles.clear();
                    super::polygon::triangulate(&corners, &mut triangles);
                    let w: Vec<&str> = words.collect();
                    for t in &triangles {
                        push_line(&mut out, ["f", w[t[0]], w[t[1]], w[t[2]]]);
                    }
                }
                faces += 1;
                if current == MeshParts::UNTAGGED && parts.first_untagged_line.is_none() {
                    parts.first_untagged_line = Some(line_no);
                }
                parts
                    .of_triangle
                    .extend(std::iter::repeat_n(current, count - 2));
            }
            "o" | "g" => {
                out.push_str(content.trim());
                out.push('\n');
            }
            "mtllib" => {
                let name = content.trim()["mtllib".len()..].trim();
                if parts.library.is_none() && !name.is_empty() {
                    parts.library = Some((name.to_string(), line_no));
                }
            }
            "usemtl" => {
                let name = content.trim()["usemtl".len()..].trim();
                current = match parts.names.iter().position(|(n, _)| n == name) {
                    Some(k) => k as u32,
                    None => {
                        parts.names.push((name.to_string(), line_no));
                        parts.names.len() as u32 - 1
                    }
                };
            }
            // `l`, `p`, `s`, curves and anything unknown: not needed.
            _ => {}
        }
    }
    Ok(Scanned {
        text: out,
        positions: seen.v,
        faces,
        parts,
        first_non_finite,
    })
}

/// The 0-based position index of a checked face vertex word (`v`, `v/vt`, `v//vn`, ...),
/// negative indices counting back from the `seen` positions.
fn vertex_of(word: &str, seen: usize) -> usize {
    let k: i64 = word
        .split('/')
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    if k > 0 {
        k as usize - 1
    } else {
        (seen as i64 + k) as usize
    }
}

enum FaceVertexError {
    Syntax(String),
    /// `index` is 0 or reaches past the `seen` lines of its kind defined so far.
    Range {
        kind: IndexKind,
        index: i64,
        seen: usize,
    },
}

/// Checks one `v`, `v/vt`, `v//vn` or `v/vt/vn` of an `f` line against the counts defined
/// so far (`seen`).
fn check_face_vertex(word: &str, seen: Counts) -> Result<(), FaceVertexError> {
    let mut parts = word.split('/');
    let refs = [
        (parts.next(), IndexKind::Vertex, seen.v),
        (parts.next(), IndexKind::TexCoord, seen.vt),
        (parts.next(), IndexKind::Normal, seen.vn),
    ];
    if parts.next().is_some() {
        return Err(FaceVertexError::Syntax(format!(
            "face vertex `{}` has more than 3 `/`-separated indices",
            shown(word)
        )));
    }
    for (k, (part, kind, seen)) in refs.into_iter().enumerate() {
        let part = part.unwrap_or("");
        if part.is_empty() {
            if k == 0 {
                return Err(FaceVertexError::Syntax(format!(
                    "face vertex `{}` has no position index",
                    shown(word)
                )));
            }
            continue;
        }
        let index: i64 = part.parse().map_err(|_| {
            FaceVertexError::Syntax(format!(
                "face vertex `{}` is not made of indices",
                shown(word)
            ))
        })?;
        // A relative index reaching before the first line of its kind, a forward
        // reference or one past the end of the file.
        if index == 0 || index.unsigned_abs() > seen as u64 {
            return Err(FaceVertexError::Range { kind, index, seen });
        }
    }
    Ok(())
}

/// Merges tobj's models into one mesh (see the module doc for the attribute rule).
fn merge(path: &Path, models: &[tobj::Model]) -> Result<MeshData, MeshError> {
    let meshes: Vec<&tobj::Mesh> = models
        .iter()
        .map(|m| &m.mesh)
        .filter(|m| !m.indices.is_empty())
        .collect();
    let vertex_count = |m: &tobj::Mesh| m.positions.len() / 3;
    let has_normals = meshes.iter().all(|m| m.normals.len() == m.positions.len());
    let has_uvs = meshes
        .iter()
        .all(|m| m.texcoords.len() == 2 * vertex_count(m));
    let total: usize = meshes.iter().map(|m| vertex_count(m)).sum();
    let triangles = meshes.iter().map(|m| m.indices.len() / 3).sum();
    let mut mesh = MeshData::reserve(path, total, has_normals, has_uvs, triangles)?;
    for m in meshes {
        if m.indices.len() % 3 != 0 || m.positions.len() % 3 != 0 {
            return Err(MeshError::parse(
                path,
                Location::file(),
                "tobj returned a mesh that is not made of triangles",
            ));
        }
        let base = mesh.positions.len() as u32;
        mesh.positions
            .extend(m.positions.chunks_exact(3).map(Vec3::from_slice));
        if let Some(normals) = mesh.normals.as_mut() {
            normals.extend(m.normals.chunks_exact(3).map(Vec3::from_slice));
        }
        if let Some(uvs) = mesh.uvs.as_mut() {
            uvs.extend(m.texcoords.chunks_exact(2).map(Vec2::from_slice));
        }
        mesh.triangles.extend(
            m.indices
                .chunks_exact(3)
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_str(text: &str) -> Result<MeshData, MeshError> {
        parse(Path::new("test.obj"), text)
            .and_then(|m| super::super::finish(Path::new("test.obj"), m))
    }

    fn line_of(e: &MeshError) -> Option<usize> {
        e.location().and_then(|l| l.line)
    }

    /// The line that the error of loading `text` names (it must fail).
    fn error_line(text: &str) -> Option<usize> {
        line_of(&load_str(text).unwrap_err())
    }

    const CUBE_ABSOLUTE: &str = "\
v 1 1 -1\nv 1 -1 -1\nv 1 1 1\nv 1 -1 1\nv -1 1 -1\nv -1 -1 -1\nv -1 1 1\nv -1 -1 1
vt 0.625 0.5\nvt 0.875 0.5\nvt 0.875 0.75\nvt 0.625 0.75
vn 0 1 0\nvn 0 0 1
f 1/1/1 5/2/1 7/3/1 3/4/1
f 4/1/2 3/2/2 7/3/2 8/4/2
";
    /// The same cube with every index written relative to the end of the lists.
    const CUBE_RELATIVE: &str = "\
v 1 1 -1\nv 1 -1 -1\nv 1 1 1\nv 1 -1 1\nv -1 1 -1\nv -1 -1 -1\nv -1 1 1\nv -1 -1 1
vt 0.625 0.5\nvt 0.875 0.5\nvt 0.875 0.75\nvt 0.625 0.75
vn 0 1 0\nvn 0 0 1
f -8/-4/-2 -4/-3/-2 -2/-2/-2 -6/-1/-2
f -5/-4/-1 -6/-3/-1 -2/-2/-1 -1/-1/-1
";

    #[test]
    fn relative_indices_equal_absolute_ones() {
        let a = load_str(CUBE_ABSOLUTE).unwrap();
        let r = load_str(CUBE_RELATIVE).unwrap();
        assert_eq!(a, r);
        assert_eq!(a.triangles.len(), 4);
        assert_eq!(a.positions.len(), 8);
        assert_eq!(a.normals.as_ref().unwrap().len(), 8);
        assert_eq!(a.uvs.as_ref().unwrap().len(), 8);
        // The first quad 1 5 7 3 fans into (1 5 7) (1 7 3).
        let p = |i: u32| a.positions[i as usize];
        let t0 = a.triangles[0].map(p);
        let t1 = a.triangles[1].map(p);
        assert_eq!(
            t0,
            [
                Vec3::new(1., 1., -1.),
                Vec3::new(-1., 1., -1.),
                Vec3::new(-1., 1., 1.)
            ]
        );
        assert_eq!(
            t1,
            [
                Vec3::new(1., 1., -1.),
                Vec3::new(-1., 1., 1.),
                Vec3::new(1., 1., 1.)
            ]
        );
        assert_eq!(
            a.uvs.as_ref().unwrap()[a.triangles[0][1] as usize],
            Vec2::new(0.875, 0.5)
        );
    }

    #[test]
    fn a_trailing_backslash_continues_the_line() {
        let m = load_str(
            "v 0 0 0\nv 1 0 0 \\\n\nv 1 1 0\nf 1 \\\n 2 \\\n3\n# after\nv 0 1 0\nf 1 3 4\n",
        );
        // `v 1 0 0 \` joins the blank line after it: still a vertex of three coordinates.
        let m = m.unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        // Errors name the line a continued line starts on.
        let e = load_str("v 0 0 0\nv 1 \\\n0 x\nv 0 1 0\nf 1 2 3\n").unwrap_err();
        assert_eq!(line_of(&e), Some(2), "{e}");
    }

    #[test]
    fn concave_polygons_are_ear_clipped() {
        use crate::mesh::polygon::tests::{L_SHAPE, NOTCHED_WALL, check_cover};
        for shape in [&L_SHAPE[..], &NOTCHED_WALL[..]] {
            let mut text = String::new();
            for p in shape {
                text += &format!("v {} {} {}\n", p[0], p[1], p[2]);
            }
            // Relative indices, split over two lines.
            text += "f";
            for k in 0..shape.len() {
                text += &format!(" -{}", shape.len() - k);
                if k == 2 {
                    text += " \\\n";
                }
            }
            text += "\n";
            let m = load_str(&text).unwrap();
            let tris: Vec<[usize; 3]> = m.triangles.iter().map(|t| t.map(|i| i as usize)).collect();
            assert_eq!(tris.len(), shape.len() - 2);
            let vertices: Vec<[f32; 3]> = m.positions.iter().map(|p| p.to_array()).collect();
            check_cover(shape, &vertices, &tris);
        }
    }

    #[test]
    fn polygon_is_fan_triangulated() {
        let m = load_str("v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4 5\n").unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
        assert_eq!(m.normals, None);
        assert_eq!(m.uvs, None);
    }

    #[test]
    fn nan_position_skips_its_triangles_and_names_the_line() {
        let m = load_str("v 0 0 0\nv 1 0 0\nv 1 1 0\nv nan 1 0\nf 1 2 3\nf 1 3 4\n").unwrap();
        assert_eq!(m.triangles.len(), 1);
        assert_eq!(m.repairs.dropped_triangles, 1);
        let w = m.repairs.warnings(Path::new("q.obj"), 1, false);
        assert_eq!(
            w,
            [
                "q.obj: skipped 1 of 2 triangles: they use 1 vertices with a NaN, infinite or huge (beyond ±1e12) position, the first is vertex 3 (line 4)"
            ]
        );
    }

    #[test]
    fn nan_position_everywhere_is_an_error_naming_the_line() {
        use crate::mesh::Attribute;
        let e = load_str("v 0 0 0\nv 1 0 0\n# c\nv nan 1 0\nf 1 2 3\n").unwrap_err();
        assert!(
            matches!(
                e,
                MeshError::InvalidData {
                    problem: DataProblem::NonFinite {
                        attribute: Attribute::Position,
                        vertex: 2
                    },
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(line_of(&e), Some(4));
        assert!(
            e.to_string().starts_with("test.obj:4: non-finite position"),
            "{e}"
        );
        assert_eq!(
            error_line("v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n"),
            Some(2)
        );
        // Beyond f32 range parses as infinity.
        assert_eq!(
            error_line("v 0 0 0\nv 1 0 0\nv 0 1e39 0\nf 1 2 3\n"),
            Some(3)
        );
    }

    #[test]
    fn nan_in_colour_columns_is_ignored() {
        let m =
            load_str("v 0 0 0 0.1 0.2 0.3\nv 1 0 0 nan nan nan\nv 0 1 0 1 1 1\nf 1 2 3\n").unwrap();
        assert_eq!(m.positions, vec![Vec3::ZERO, Vec3::X, Vec3::Y]);
        // Mixed: some vertices coloured, some not (tobj alone would fail on this).
        let m = load_str("v 0 0 0 0.1 0.2 0.3\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert_eq!(m.positions.len(), 3);
    }

    #[test]
    fn nan_normal_and_uv_are_repaired_and_counted() {
        let m = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn nan 0 1\nf 1//1 2//2 3//1\n")
            .unwrap();
        assert_eq!(m.repairs.replaced_normals, 1);
        assert_eq!(m.normals.unwrap()[1], Vec3::Z);
        let m = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt inf 0\nvt 1 0\nf 1/1 2/2 3/2\n").unwrap();
        assert_eq!(m.repairs.replaced_uvs, 1);
        // Two UVs equal: the triangle's UVs span no area.
        assert_eq!(m.repairs.zero_tangent_triangles, 1);
    }

    #[test]
    fn homogeneous_w_divides_and_zero_w_fails() {
        let m = load_str("v 2 4 6 2\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert_eq!(m.positions[0], Vec3::new(1.0, 2.0, 3.0));
        let e = load_str("v 0 0 0\nv 1 0 0 0\nv 0 1 0\nf 1 2 3\n").unwrap_err();
        assert!(matches!(e, MeshError::Parse { .. }), "{e}");
        assert_eq!(line_of(&e), Some(2));
    }

    #[test]
    fn short_faces_are_errors_naming_the_line() {
        let e = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1// 2//\n").unwrap_err();
        assert!(
            matches!(
                e,
                MeshError::InvalidData {
                    problem: DataProblem::TooFewFaceVertices { count: 2 },
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "test.obj:5: face has 2 vertices, a face needs at least 3"
        );
        assert_eq!(error_line("v 0 0 0\nf 1\n"), Some(2));
        assert_eq!(error_line("v 0 0 0\nf\n"), Some(2));
    }

    #[test]
    fn out_of_range_indices_name_the_line() {
        let e = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "test.obj:4: face index 99 out of range (file has 3 vertices)"
        );
        let e = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "test.obj:4: face index -4 out of range (only 3 vertices defined before this line)"
        );
        let e = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n").unwrap_err();
        assert!(matches!(
            e,
            MeshError::InvalidData {
                problem: DataProblem::IndexOutOfRange { index: 0, .. },
                ..
            }
        ));
        // Forward reference: vertex 3 is defined after the face.
        let e = load_str("v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n").unwrap_err();
        assert_eq!(line_of(&e), Some(3));
        assert!(
            e.to_string()
                .contains("only 2 vertices defined before this line"),
            "{e}"
        );
        // Texture and normal indices are checked too, even where the file has none.
        let e = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n").unwrap_err();
        assert!(
            e.to_string().ends_with(
                "texture coordinate index 2 out of range (file has 1 texture coordinates)"
            ),
            "{e}"
        );
        let e = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2//1 3//1\n").unwrap_err();
        assert!(
            e.to_string()
                .contains("normal index 1 out of range (file has 0 normals)"),
            "{e}"
        );
        // Wild values must not overflow anywhere (tobj computes `vt * 2 + 1`).
        let e = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/-9223372036854775808 2/1 3/1\n")
            .unwrap_err();
        assert_eq!(line_of(&e), Some(5));
        let e = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n").unwrap_err();
        assert!(matches!(e, MeshError::Parse { .. }), "{e}");
        assert_eq!(line_of(&e), Some(4));
    }

    #[test]
    fn syntax_errors_name_the_line() {
        for (text, line) in [
            ("v 0 0\n", 1),
            ("v 0 0 0\nv 1 zero 0\n", 2),
            ("v 0 0 0\nv 1 0 0 1 1\n", 2),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n", 4),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf /1 2 3\n", 4),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", 4),
            ("vn 0 0\n", 1),
            ("\n\nvt\n", 3),
        ] {
            let e = load_str(text).unwrap_err();
            assert!(matches!(e, MeshError::Parse { .. }), "{text:?}: {e}");
            assert_eq!(line_of(&e), Some(line), "{text:?}: {e}");
            assert!(
                e.to_string().starts_with(&format!("test.obj:{line}: ")),
                "{e}"
            );
        }
    }

    #[test]
    fn no_faces_cases() {
        for text in [
            "",
            "# only a comment\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\nl 3 1\np 1 2\n",
        ] {
            let e = load_str(text).unwrap_err();
            assert!(matches!(e, MeshError::NoFaces { .. }), "{text:?}: {e}");
        }
        let e = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\n").unwrap_err();
        assert!(matches!(e, MeshError::NoFaces { vertices: 3, .. }));
    }

    #[test]
    fn polylines_do_not_become_triangles() {
        // tobj parses `l 1 2 3` like a face; the scan drops it.
        let m = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nl 1 2 4\nf 1 2 3\n").unwrap();
        assert_eq!(m.triangles.len(), 1);
        assert_eq!(m.positions.len(), 3);
    }

    #[test]
    fn models_are_merged_with_offsets() {
        let text = "\
mtllib does_not_exist.mtl
o first
v 0 0 0\nv 1 0 0\nv 0 1 0
usemtl missing_material
f 1 2 3
o second
v 0 0 1\nv 1 0 1\nv 0 1 1
usemtl\tother
f 4 5 6
g third
f -3 -1 -2
";
        let m = load_str(text).unwrap();
        assert_eq!(m.positions.len(), 6 + 3);
        assert_eq!(m.triangles.len(), 3);
        assert_eq!(m.triangles[0], [0, 1, 2]);
        assert_eq!(m.triangles[1], [3, 4, 5]);
        assert_eq!(m.triangles[2], [6, 7, 8]);
        assert_eq!(m.positions[m.triangles[1][0] as usize], Vec3::Z);
        assert_eq!(
            m.positions[m.triangles[2][1] as usize],
            Vec3::new(0., 1., 1.)
        );
    }

    #[test]
    fn attributes_kept_only_when_complete() {
        let base = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\nvt 0 0\nvt 1 0\n";
        // Every face vertex has vt and vn: both kept.
        let m = load_str(&format!("{base}f 1/1/1 2/2/1 3/1/1\nf 1/1/1 2/2/1 4/2/1\n")).unwrap();
        assert_eq!(m.normals.as_ref().map(Vec::len), Some(m.positions.len()));
        assert_eq!(m.uvs.as_ref().map(Vec::len), Some(m.positions.len()));
        // Second face without normals: normals dropped for the whole mesh, UVs kept.
        let m = load_str(&format!("{base}f 1/1/1 2/2/1 3/1/1\nf 1/1 2/2 4/2\n")).unwrap();
        assert_eq!(m.normals, None);
        assert_eq!(m.uvs.as_ref().map(Vec::len), Some(m.positions.len()));
        // Same across models.
        let m = load_str(&format!("{base}o a\nf 1//1 2//1 3//1\no b\nf 1 2 4\n")).unwrap();
        assert_eq!(m.normals, None);
        assert_eq!(m.uvs, None);
        assert_eq!(m.triangles.len(), 2);
    }

    #[test]
    fn corrupted_text_never_panics() {
        // Overwrites 1-4 characters per trial with OBJ-ish ones.
        let mut rng = crate::mesh::tests::XorShift(0x2545_F491_4F6C_DD1D);
        let alphabet = b"0123456789-+/ .\n\tvfntlgo#eE";
        for base in [CUBE_ABSOLUTE, CUBE_RELATIVE] {
            for _ in 0..3000 {
                let mut bytes = base.as_bytes().to_vec();
                rng.corrupt(&mut bytes, |r| {
                    alphabet[(r % alphabet.len() as u64) as usize]
                });
                let text = String::from_utf8(bytes).unwrap();
                if let Ok(m) = load_str(&text) {
                    let n = m.positions.len();
                    assert!(
                        m.triangles.iter().flatten().all(|&i| (i as usize) < n),
                        "{text}"
                    );
                }
            }
        }
    }

    #[test]
    fn load_options_are_as_documented() {
        let o = tobj::GPU_LOAD_OPTIONS;
        assert!(o.triangulate && o.single_index && o.ignore_points && o.ignore_lines);
    }

    #[test]
    fn byte_order_mark_is_skipped() {
        let m = load_str("\u{feff}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert_eq!(m.positions.len(), 3);
    }

    #[test]
    fn comments_crlf_and_odd_spacing() {
        let m = load_str(
            "# header\r\nv 0 0 0 # origin\r\n  v\t1 0 0\r\nv 0 1 0\r\nvt 0.5\r\n\r\nf 1/1 2/1 3/1 # tri\r\n",
        )
        .unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert_eq!(m.uvs.unwrap()[0], Vec2::new(0.5, 0.0));
    }

    #[test]
    fn normals_come_out_unit_length() {
        let m = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 6.283185\nf 1//1 2//1 3//1\n").unwrap();
        for n in m.normals.unwrap() {
            assert!((n.length() - 1.0).abs() < 1e-6);
        }
    }
}
