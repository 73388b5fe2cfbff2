//! OBJ and PLY loaders: one [`load_mesh`] call turns a mesh file into a [`MeshData`].
//!
//! What a successful load guarantees, whatever the format (the loaders check it, so the
//! rest of the renderer need not):
//! - there is at least one triangle, and at least one of them has a non-zero area;
//! - every index in [`MeshData::triangles`] is smaller than `positions.len()`, which fits
//!   in a `u32`;
//! - every position, normal and UV is finite, and every coordinate of a position lies within
//!   ±[`MAX_COORDINATE`];
//! - `normals` and `uvs`, when present, have exactly one entry per position;
//! - normals have unit length. Files often store them unnormalised (`fuze.obj` writes
//!   normals of length 2π), so the loader normalises them; a zero-length normal in the file
//!   is replaced by the area-weighted average of the geometric normals of the triangles
//!   around that vertex, and stays zero only for a vertex that no non-degenerate triangle
//!   uses (so it is never shaded).
//!
//! OBJ `mtllib`/`usemtl` are recorded in [`MeshData::parts`]; the library itself is read
//! later, by [`load_materials`], only for objects that take their materials from it. Nothing
//! else is read: colours, per-face attributes and any other property are ignored. Positions and UVs are exactly as in the file (no axis swap, no flip of v).
//! Degenerate (zero-area) triangles are kept, in file order, so triangle indices match the
//! file; the BVH leaves them out.
//!
//! Every [`MeshError`] names the file, and the line (OBJ, ASCII PLY) or element and byte
//! (binary PLY) where it can, e.g.
//! `fandisk.obj:12: face index 99 out of range (file has 40 vertices)`.
use glam::{DVec3, Vec2, Vec3};
use std::fmt;
use std::path::{Path, PathBuf};

pub mod mtl;
mod obj;
mod ply;
mod polygon;
mod repair;

pub use repair::MeshRepairs;

/// The largest magnitude of a position's coordinate. A vertex beyond it counts as non-finite
/// (its triangles are skipped, see [`MeshRepairs`]): the BVH builder's surface areas and
/// costs, products of two box extents summed over the tree, would overflow `f32` and make
/// obvhs index out of bounds.
pub const MAX_COORDINATE: f32 = 1e12;

/// Whether a position is finite and within ±[`MAX_COORDINATE`].
pub(crate) fn position_in_range(p: Vec3) -> bool {
    p.is_finite() && p.abs().max_element() <= MAX_COORDINATE
}

/// Triangle mesh data as read from a file, in the file's own coordinates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Unit shading normals, one per vertex (same length as `positions`), when the file has
    /// them for every vertex.
    pub normals: Option<Vec<Vec3>>,
    /// Texture coordinates, one per vertex, when the file has them for every vertex.
    pub uvs: Option<Vec<Vec2>>,
    /// Linear RGB vertex colours in [0, 1], one per vertex (glTF's COLOR_0), which multiply
    /// the material's colour; OBJ and PLY files give none.
    pub colors: Option<Vec<[f32; 3]>>,
    /// Tangents, one per vertex (glTF's TANGENT): xyz the tangent (zero where unknown), w the
    /// handedness ±1 (the bitangent is `w · n × t`). They frame normal maps in place of the
    /// UVs' ∂p/∂u; OBJ and PLY files give none.
    pub tangents: Option<Vec<[f32; 4]>>,
    /// Triangles as indices into `positions`, counter-clockwise as in the file. Polygons
    /// are cut into triangles (a fan where it stays inside, else ear clipping: [`polygon`]), so a
    /// face of n vertices gives n - 2 triangles in a row.
    pub triangles: Vec<[u32; 3]>,
    /// OBJ materials (`usemtl`), when the file names any.
    pub parts: Option<Box<MeshParts>>,
    /// What the load repaired or skipped (NaN vertices, zero-area triangles, ...).
    pub repairs: MeshRepairs,
}

/// An OBJ's material assignment: which `usemtl` name each triangle falls under.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshParts {
    /// The first `mtllib` file name, as written (relative to the OBJ), and its line.
    pub library: Option<(String, usize)>,
    /// The `usemtl` names in order of first use, each with the line of that first use.
    pub names: Vec<(String, usize)>,
    /// Per triangle: an index into `names`, or [`MeshParts::UNTAGGED`] for faces before the
    /// first `usemtl`.
    pub of_triangle: Vec<u32>,
    /// The line of the first face before any `usemtl`, if there is one.
    pub first_untagged_line: Option<usize>,
}

impl MeshParts {
    /// The part of faces that come before any `usemtl`.
    pub const UNTAGGED: u32 = u32::MAX;
}

/// The library of `parts` (the `mtllib` of the OBJ at `obj`) and its materials, one per
/// name in `parts.names`.
///
/// # Errors
/// Names the OBJ and its line when the file has faces before any `usemtl`, names no
/// `mtllib`, or uses a name that the library lacks; the library and its line when the
/// library is unreadable or malformed.
pub fn load_materials(
    obj: &Path,
    parts: &MeshParts,
    root: Option<&crate::os::Root>,
) -> Result<(PathBuf, Vec<mtl::MtlMaterial>), MeshError> {
    let at_line =
        |line: usize, message: String| MeshError::parse(obj, Location::line(line), message);
    if let Some(line) = parts.first_untagged_line {
        return Err(at_line(
            line,
            "this face comes before any `usemtl`, so it has no material: give the object a `material`".into(),
        ));
    }
    let Some((library, line)) = &parts.library else {
        let (name, line) = &parts.names[0];
        return Err(at_line(
            *line,
            format!(
                "`usemtl {}` but the file names no `mtllib`: give the object a `material`",
                shown(name)
            ),
        ));
    };
    let lib_path = obj.parent().unwrap_or(Path::new("")).join(library);
    if let Some(r) = root {
        r.check(&lib_path).map_err(|m| at_line(*line, m))?;
    }
    let all = mtl::load(&lib_path).map_err(|e| match e {
        MeshError::Io { source, .. } => at_line(
            *line,
            format!(
                "cannot read the material library {}: {source}",
                lib_path.display()
            ),
        ),
        other => other,
    })?;
    let used = parts
        .names
        .iter()
        .map(|(name, line)| {
            all.iter()
                .find(|m| &m.name == name)
                .cloned()
                .ok_or_else(|| {
                    at_line(
                        *line,
                        format!(
                            "`usemtl {}`: {} defines no such material",
                            shown(name),
                            lib_path.display()
                        ),
                    )
                })
        })
        .collect::<Result<_, _>>()?;
    Ok((lib_path, used))
}

/// Loads an OBJ or PLY mesh, chosen by the extension (`.obj` or `.ply`, any case).
///
/// # Errors
/// A [`MeshError`] naming the file, and where possible the line or element, if the file
/// cannot be read, cannot be parsed, has no faces or holds invalid data.
pub fn load_mesh(path: &Path) -> Result<MeshData, MeshError> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let mesh = match extension.as_deref() {
        Some("obj") => obj::load(path)?,
        Some("ply") => ply::load(path)?,
        _ => {
            return Err(MeshError::UnsupportedExtension {
                path: path.to_path_buf(),
            });
        }
    };
    finish(path, mesh)
}

/// [`load_mesh`] on bytes already in memory, as if read from `path`, whose extension picks
/// the format and which names errors; nothing is read from disk. For tests and fuzzing.
///
/// # Errors
/// As [`load_mesh`], but never [`MeshError::Io`].
pub fn load_mesh_bytes(path: &Path, bytes: &[u8]) -> Result<MeshData, MeshError> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let mesh = match extension.as_deref() {
        Some("obj") => obj::parse(path, &String::from_utf8_lossy(bytes))?,
        Some("ply") => ply::read(path, bytes, bytes.len() as u64)?,
        _ => {
            return Err(MeshError::UnsupportedExtension {
                path: path.to_path_buf(),
            });
        }
    };
    finish(path, mesh)
}

/// Why a mesh could not be loaded. The `Display` form always starts with the file path.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file is not valid OBJ or PLY syntax (a malformed line, a bad header, a
    /// truncated binary payload...).
    #[error("{}{at}: {message}", path.display())]
    Parse {
        path: PathBuf,
        /// Boxed to keep `Result<_, MeshError>` small.
        at: Box<Location>,
        message: String,
    },
    /// The extension is neither `.obj` nor `.ply`.
    #[error(
        "{}: unsupported mesh file extension (expected .obj or .ply, any case)",
        path.display()
    )]
    UnsupportedExtension { path: PathBuf },
    /// The file parses but has no faces: an empty file, a header only, a point cloud or an
    /// OBJ wireframe (`l` lines).
    #[error(
        "{}: the mesh has no faces (a point cloud or empty file; {vertices} vertices): nothing to render",
        path.display()
    )]
    NoFaces { path: PathBuf, vertices: usize },
    /// The syntax is fine but the data cannot be rendered: see [`DataProblem`].
    #[error("{}{at}: {problem}", path.display())]
    InvalidData {
        path: PathBuf,
        /// Boxed to keep `Result<_, MeshError>` small.
        at: Box<Location>,
        problem: DataProblem,
    },
    /// The mesh's arrays did not fit in memory.
    #[error("{}: {source}", path.display())]
    OutOfMemory {
        path: PathBuf,
        source: crate::os::OutOfMemory,
    },
}

impl MeshData {
    /// The arrays of a mesh of `vertices` vertices (with normals and UVs if it has them) and
    /// `triangles` triangles, reserved, or the error saying how much they needed. More
    /// vertices than a `u32` index reaches are refused before anything is allocated.
    pub(crate) fn reserve(
        path: &Path,
        vertices: usize,
        normals: bool,
        uvs: bool,
        triangles: usize,
    ) -> Result<MeshData, MeshError> {
        use crate::os::alloc::try_with_capacity;
        if vertices > u32::MAX as usize {
            return Err(MeshError::invalid(
                path,
                Location::file(),
                DataProblem::TooManyVertices {
                    count: vertices as u64,
                },
            ));
        }
        let what = || format!("a mesh of {vertices} vertices and {triangles} triangles");
        let oom = |source| MeshError::OutOfMemory {
            path: path.to_path_buf(),
            source,
        };
        Ok(MeshData {
            positions: try_with_capacity(vertices, what).map_err(oom)?,
            normals: normals
                .then(|| try_with_capacity(vertices, what))
                .transpose()
                .map_err(oom)?,
            uvs: uvs
                .then(|| try_with_capacity(vertices, what))
                .transpose()
                .map_err(oom)?,
            colors: None,
            tangents: None,
            triangles: try_with_capacity(triangles, what).map_err(oom)?,
            parts: None,
            repairs: Default::default(),
        })
    }
}

impl MeshError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            MeshError::Io { path, .. }
            | MeshError::Parse { path, .. }
            | MeshError::UnsupportedExtension { path }
            | MeshError::NoFaces { path, .. }
            | MeshError::InvalidData { path, .. }
            | MeshError::OutOfMemory { path, .. } => path,
        }
    }

    /// Where in the file the error is, when known.
    pub fn location(&self) -> Option<&Location> {
        match self {
            MeshError::Parse { at, .. } | MeshError::InvalidData { at, .. } => Some(at.as_ref()),
            _ => None,
        }
    }

    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        MeshError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn parse(path: &Path, at: Location, message: impl Into<String>) -> Self {
        MeshError::Parse {
            path: path.to_path_buf(),
            at: Box::new(at),
            message: message.into(),
        }
    }

    pub(crate) fn invalid(path: &Path, at: Location, problem: DataProblem) -> Self {
        MeshError::InvalidData {
            path: path.to_path_buf(),
            at: Box::new(at),
            problem,
        }
    }
}

/// A place in a mesh file. Displayed as a suffix of the path: `:12` for a line,
/// `: face 7` for an element, `: face 7 (byte 1234)` in a binary file, or nothing.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Location {
    /// 1-based line (OBJ, PLY header, ASCII PLY payload).
    pub line: Option<usize>,
    /// PLY element name and 0-based index within that element (`vertex 3`, `face 12`).
    pub element: Option<(String, usize)>,
    /// Byte offset from the start of the file (binary PLY payload).
    pub byte: Option<u64>,
}

impl Location {
    /// No location: the error is about the file as a whole.
    pub fn file() -> Self {
        Location::default()
    }

    /// A 1-based line.
    pub fn line(line: usize) -> Self {
        Location {
            line: Some(line),
            ..Location::default()
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        match (&self.element, self.byte) {
            (Some((name, index)), Some(byte)) => write!(f, ": {name} {index} (byte {byte})"),
            (Some((name, index)), None) => write!(f, ": {name} {index}"),
            (None, Some(byte)) => write!(f, ": byte {byte}"),
            (None, None) => Ok(()),
        }
    }
}

/// A per-vertex attribute, for messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Attribute {
    Position,
    Normal,
    Uv,
    Color,
    Tangent,
}

impl fmt::Display for Attribute {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Attribute::Position => "position",
            Attribute::Normal => "normal",
            Attribute::Uv => "texture coordinate",
            Attribute::Color => "vertex colour",
            Attribute::Tangent => "tangent",
        })
    }
}

/// What a face index points into, for messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IndexKind {
    /// A vertex position (OBJ `v`, PLY `vertex`).
    Vertex,
    /// An OBJ `vt`.
    TexCoord,
    /// An OBJ `vn`.
    Normal,
}

impl IndexKind {
    fn plural(self) -> &'static str {
        match self {
            IndexKind::Vertex => "vertices",
            IndexKind::TexCoord => "texture coordinates",
            IndexKind::Normal => "normals",
        }
    }
}

impl fmt::Display for IndexKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            IndexKind::Vertex => "face",
            IndexKind::TexCoord => "texture coordinate",
            IndexKind::Normal => "normal",
        })
    }
}

/// Data that parses but cannot be rendered.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DataProblem {
    /// A NaN or infinite coordinate (or one too large for `f32`). `vertex` counts from 0
    /// in file order (for OBJ: the n-th `v`, `vn` or `vt` line).
    /// For a position, also one beyond ±[`MAX_COORDINATE`].
    #[error(
        "non-finite {attribute} (NaN, infinity or beyond f32 range; a position must lie within ±1e12) for vertex {vertex}"
    )]
    NonFinite { attribute: Attribute, vertex: usize },
    /// A face refers past the data. `index` is as written in the file (OBJ: 1-based or
    /// negative; PLY: 0-based). `available` is the count in the file, or, when
    /// `before_line` is true, the count defined before this OBJ line (relative indices and
    /// forward references).
    #[error(
        "{kind} index {index} out of range ({})",
        available_note(*.kind, *.available, *.before_line)
    )]
    IndexOutOfRange {
        kind: IndexKind,
        index: i64,
        available: usize,
        before_line: bool,
    },
    /// A face with fewer than three vertices.
    #[error("face has {count} vertices, a face needs at least 3")]
    TooFewFaceVertices { count: usize },
    /// Every triangle has zero area, so nothing would be hit.
    #[error("all {triangles} triangles are degenerate (zero area): nothing to render")]
    DegenerateOnly { triangles: usize },
    /// A per-vertex attribute whose length differs from the number of positions.
    #[error("{count} {attribute} values for {expected} vertices")]
    AttributeCount {
        attribute: Attribute,
        count: usize,
        expected: usize,
    },
    /// More vertices than a `u32` index can address.
    #[error("{count} vertices: more than a 32-bit index can address")]
    TooManyVertices { count: u64 },
    /// A PLY header declares more elements than the file has bytes for (a truncated file
    /// or a header that lies), caught before anything is allocated.
    #[error(
        "the header declares {count} `{element}` elements, needing at least {needed} bytes, but only {available} bytes follow the header (truncated file or wrong count)"
    )]
    CountExceedsFile {
        element: String,
        count: usize,
        needed: u64,
        available: u64,
    },
}

/// A word from a file, cut to at most 40 characters for a message.
fn shown(word: &str) -> String {
    const MAX: usize = 40;
    match word.char_indices().nth(MAX) {
        Some((cut, _)) => format!("{}...", &word[..cut]),
        None => word.to_string(),
    }
}

fn available_note(kind: IndexKind, available: usize, before_line: bool) -> String {
    if before_line {
        format!(
            "only {available} {} defined before this line",
            kind.plural()
        )
    } else {
        format!("file has {available} {}", kind.plural())
    }
}

/// Checks the invariants listed in the module doc that do not need a file position, and
/// normalises the normals. Both loaders end here.
pub(crate) fn finish(path: &Path, mut mesh: MeshData) -> Result<MeshData, MeshError> {
    if mesh.triangles.is_empty() {
        return Err(MeshError::NoFaces {
            path: path.to_path_buf(),
            vertices: mesh.positions.len(),
        });
    }
    validate(&mesh).map_err(|problem| MeshError::invalid(path, Location::file(), problem))?;
    if !repair::repair(&mut mesh) {
        // Every triangle used a non-finite vertex: refuse, naming the first.
        let (at, vertex) = mesh
            .repairs
            .first_non_finite
            .clone()
            .unwrap_or((Location::file(), 0));
        return Err(MeshError::invalid(
            path,
            at,
            DataProblem::NonFinite {
                attribute: Attribute::Position,
                vertex,
            },
        ));
    }
    let area = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
        (b - a).cross(c - a)
    };
    if !mesh
        .triangles
        .iter()
        .any(|t| area(t).length_squared() > 0.0)
    {
        return Err(MeshError::invalid(
            path,
            Location::file(),
            DataProblem::DegenerateOnly {
                triangles: mesh.triangles.len(),
            },
        ));
    }
    if let Some(normals) = mesh.normals.as_mut() {
        normalise_normals(normals, &mesh.positions, &mesh.triangles);
    }
    Ok(mesh)
}

/// Length, finiteness and index checks on a complete mesh.
fn validate(mesh: &MeshData) -> Result<(), DataProblem> {
    let n = mesh.positions.len();
    if n > u32::MAX as usize {
        return Err(DataProblem::TooManyVertices { count: n as u64 });
    }
    // Each per-vertex attribute, where there is one, has one value per position.
    for (attribute, count) in [
        (Attribute::Normal, mesh.normals.as_ref().map(Vec::len)),
        (Attribute::Uv, mesh.uvs.as_ref().map(Vec::len)),
        (Attribute::Color, mesh.colors.as_ref().map(Vec::len)),
        (Attribute::Tangent, mesh.tangents.as_ref().map(Vec::len)),
    ] {
        if let Some(count) = count
            && count != n
        {
            return Err(DataProblem::AttributeCount {
                attribute,
                count,
                expected: n,
            });
        }
    }
    if let Some(&bad) = mesh.triangles.iter().flatten().find(|&&i| i as usize >= n) {
        return Err(DataProblem::IndexOutOfRange {
            kind: IndexKind::Vertex,
            index: i64::from(bad),
            available: n,
            before_line: false,
        });
    }
    Ok(())
}

/// Makes every normal unit length; zero-length ones take the area-weighted geometric
/// normal of the vertex's triangles (or stay zero if the vertex is on no proper triangle).
fn normalise_normals(normals: &mut [Vec3], positions: &[Vec3], triangles: &[[u32; 3]]) {
    let mut zero = Vec::new();
    for (i, n) in normals.iter_mut().enumerate() {
        let d = n.as_dvec3();
        let len = d.length();
        if len > 0.0 {
            *n = (d / len).as_vec3();
        } else {
            zero.push(i);
        }
    }
    if zero.is_empty() {
        return;
    }
    let mut sum = vec![DVec3::ZERO; normals.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize].as_dvec3());
        let g = (b - a).cross(c - a);
        for &i in t {
            sum[i as usize] += g;
        }
    }
    for i in zero {
        normals[i] = sum[i].try_normalize().unwrap_or(DVec3::ZERO).as_vec3();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic xorshift stream, for the loaders' corruption tests.
    pub(in crate::mesh) struct XorShift(pub u64);

    impl XorShift {
        pub fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }

        /// Overwrites one to four bytes of `bytes`, at random places, each with `byte` of a
        /// fresh draw.
        pub fn corrupt(&mut self, bytes: &mut [u8], byte: impl Fn(u64) -> u8) {
            for _ in 0..=(self.next() % 4) {
                let at = (self.next() % bytes.len() as u64) as usize;
                bytes[at] = byte(self.next());
            }
        }
    }

    fn quad() -> MeshData {
        MeshData {
            parts: None,
            repairs: Default::default(),
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            normals: None,
            uvs: None,
            colors: None,
            tangents: None,
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn location_display_forms() {
        assert_eq!(Location::file().to_string(), "");
        assert_eq!(Location::line(12).to_string(), ":12");
        let elem = Location {
            element: Some(("face".into(), 7)),
            ..Location::default()
        };
        assert_eq!(elem.to_string(), ": face 7");
        let bin = Location {
            element: Some(("face".into(), 7)),
            byte: Some(1234),
            ..Location::default()
        };
        assert_eq!(bin.to_string(), ": face 7 (byte 1234)");
        let both = Location {
            line: Some(30),
            element: Some(("vertex".into(), 2)),
            byte: None,
        };
        assert_eq!(both.to_string(), ":30: vertex 2");
    }

    #[test]
    fn error_messages_start_with_the_path() {
        let e = MeshError::invalid(
            Path::new("fandisk.obj"),
            Location::line(12),
            DataProblem::IndexOutOfRange {
                kind: IndexKind::Vertex,
                index: 99,
                available: 40,
                before_line: false,
            },
        );
        assert_eq!(
            e.to_string(),
            "fandisk.obj:12: face index 99 out of range (file has 40 vertices)"
        );
        let e = MeshError::invalid(
            Path::new("a.obj"),
            Location::line(3),
            DataProblem::IndexOutOfRange {
                kind: IndexKind::Normal,
                index: -9,
                available: 8,
                before_line: true,
            },
        );
        assert_eq!(
            e.to_string(),
            "a.obj:3: normal index -9 out of range (only 8 normals defined before this line)"
        );
        let e = MeshError::NoFaces {
            path: "points_ascii.ply".into(),
            vertices: 5,
        };
        assert!(
            e.to_string().starts_with(
                "points_ascii.ply: the mesh has no faces (a point cloud or empty file"
            )
        );
        assert!(e.to_string().ends_with("nothing to render"));
        let e = load_mesh(Path::new("model.stl")).unwrap_err();
        assert!(matches!(e, MeshError::UnsupportedExtension { .. }));
        assert!(e.to_string().starts_with("model.stl: unsupported"));
        let e = load_mesh(Path::new("no_extension")).unwrap_err();
        assert!(matches!(e, MeshError::UnsupportedExtension { .. }));
    }

    #[test]
    fn missing_file_is_io_error_naming_the_path() {
        let e = load_mesh(Path::new("/nonexistent/dir/missing.OBJ")).unwrap_err();
        assert!(matches!(e, MeshError::Io { .. }), "{e}");
        assert!(e.to_string().starts_with("/nonexistent/dir/missing.OBJ: "));
        assert!(std::error::Error::source(&e).is_some());
        let e = load_mesh(Path::new("/nonexistent/dir/missing.Ply")).unwrap_err();
        assert!(matches!(e, MeshError::Io { .. }), "{e}");
    }

    #[test]
    fn finish_accepts_a_valid_quad() {
        let m = finish(Path::new("q.obj"), quad()).unwrap();
        assert_eq!(m, quad());
    }

    #[test]
    fn finish_rejects_no_faces_and_degenerate_only() {
        let mut m = quad();
        m.triangles.clear();
        let e = finish(Path::new("q.obj"), m).unwrap_err();
        assert!(matches!(e, MeshError::NoFaces { vertices: 4, .. }), "{e}");

        let mut m = quad();
        m.triangles = vec![[0, 0, 1], [0, 1, 1]];
        let e = finish(Path::new("q.ply"), m).unwrap_err();
        assert!(
            matches!(
                e,
                MeshError::InvalidData {
                    problem: DataProblem::DegenerateOnly { triangles: 2 },
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().starts_with("q.ply: all 2 triangles"));

        // Collinear but distinct vertices are degenerate too.
        let mut m = quad();
        m.positions[2] = Vec3::new(2.0, 0.0, 0.0);
        m.triangles = vec![[0, 1, 2]];
        assert!(finish(Path::new("q.ply"), m).is_err());
    }

    #[test]
    fn validate_catches_wrong_counts_and_values() {
        let mut m = quad();
        m.normals = Some(vec![Vec3::Z; 3]);
        assert_eq!(
            validate(&m),
            Err(DataProblem::AttributeCount {
                attribute: Attribute::Normal,
                count: 3,
                expected: 4
            })
        );
        let mut m = quad();
        m.uvs = Some(vec![Vec2::ZERO; 5]);
        assert!(matches!(
            validate(&m),
            Err(DataProblem::AttributeCount {
                attribute: Attribute::Uv,
                ..
            })
        ));
        let mut m = quad();
        m.triangles.push([0, 1, 4]);
        assert!(matches!(
            validate(&m),
            Err(DataProblem::IndexOutOfRange { index: 4, .. })
        ));
        let e = finish(Path::new("x.obj"), m).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("x.obj: face index 4 out of range")
        );
    }

    #[test]
    fn normals_are_normalised_and_zero_ones_rebuilt() {
        let mut m = quad();
        m.normals = Some(vec![
            Vec3::new(0.0, 0.0, std::f32::consts::TAU),
            Vec3::ZERO,
            Vec3::new(0.0, 3.0, 4.0),
            Vec3::ZERO,
        ]);
        m.positions.push(Vec3::splat(5.0)); // on no triangle
        m.normals.as_mut().unwrap().push(Vec3::ZERO);
        let m = finish(Path::new("q.ply"), m).unwrap();
        let n = m.normals.unwrap();
        assert!((n[0] - Vec3::Z).length() < 1e-6);
        assert!((n[1] - Vec3::Z).length() < 1e-6, "rebuilt from the winding");
        assert!((n[2] - Vec3::new(0.0, 0.6, 0.8)).length() < 1e-6);
        assert!((n[3] - Vec3::Z).length() < 1e-6);
        assert_eq!(n[4], Vec3::ZERO);
    }
}
