//! PLY: ASCII, `binary_little_endian` and `binary_big_endian`.
//!
//! # Why our own reader rather than ply-rs-bw
//! ply-rs-bw is a good general PLY library, but for loading meshes it falls short in ways
//! that matter here (each checked against ply-rs-bw 4.0.1):
//! - its ASCII grammar accepts only plain decimals: `nan`, `inf`, `.5` or `1.` are syntax
//!   errors, so a NaN coordinate cannot be reported as what it is, and lenient files fail;
//!   a blank line in the payload or the header also fails;
//! - it reads the header with `read_line` into a `String`, so a Latin-1 comment (common
//!   from Windows tools) fails the whole load with "stream did not contain valid UTF-8" and
//!   no line;
//! - its header is an `IndexMap` keyed by name: a duplicated property name is merged
//!   silently, which shifts every following value (we saw wrong coordinates load without
//!   an error), and a duplicated element name gives a misleading error;
//! - it builds a generic record per element before we can look at it and reports a line at
//!   best, while we want the element index and, in binary files, the byte offset, and to
//!   stream straight into [`MeshData`].
//!
//! The format is small (a text header, then fixed-layout records), so this module reads it
//! directly: about the size of the glue ply-rs-bw would need. The integration tests still
//! cross-check this reader against ply-rs-bw on the real model files.
//!
//! # What is read
//! `x, y, z` (any numeric type) from the `vertex` element; `nx, ny, nz` when all three are
//! there; UVs from the first complete pair of `u, v` / `s, t` / `texture_u, texture_v` /
//! `texcoord_u, texcoord_v`. A partial set (say `nx` without `nz`) is ignored like any other
//! property (colours, `confidence`, `intensity`, per-face `texcoord` lists...). Faces come
//! from the `face` element's `vertex_indices` (or `vertex_index`) list, with any integer
//! count and index types; polygons are cut into triangles by [`super::polygon`] (a fan where
//! it stays inside, ear clipping where it would not; a fan if the faces come before the vertices in the file),
//! faces with fewer than 3 vertices are an error naming the face. Other elements are skipped; data after the `face` and
//! `vertex` elements is not read at all.
//!
//! # Robustness
//! Nothing here panics or allocates from an unchecked count: before anything is reserved,
//! every element count in the header is checked against the bytes left in the file (each
//! binary record has a known minimum size, each ASCII value takes at least two bytes), so a
//! header claiming 4 billion vertices in a 200-byte file fails at once; list lengths are
//! checked against the bytes left too; the header is capped at 1 MiB.
use super::{DataProblem, IndexKind, Location, MeshData, MeshError};
use glam::{Vec2, Vec3};
use std::io::{BufRead, ErrorKind, Read};
use std::path::Path;

/// Longest header accepted, in bytes.
const MAX_HEADER_BYTES: u64 = 1 << 20;

/// Opens and loads a PLY file.
pub(super) fn load(path: &Path) -> Result<MeshData, MeshError> {
    let (file, len) = crate::os::files::open(path).map_err(|e| MeshError::io(path, e))?;
    read(path, file, len)
}

/// Loads PLY data of `len` bytes from `reader`; `path` is only used in errors.
pub(super) fn read<R: BufRead>(path: &Path, reader: R, len: u64) -> Result<MeshData, MeshError> {
    let mut input = Input {
        r: reader,
        pos: 0,
        line: 0,
        len,
        buf: Vec::new(),
        complete_line: false,
    };
    let header = read_header(path, &mut input)?;
    let layout = Layout::new(path, &header)?;
    check_sizes(path, &header, input.len.saturating_sub(input.pos))?;
    let vertex_count = layout.vertex.map_or(0, |i| header.elements[i].count);
    let face_count = layout.face.map_or(0, |i| header.elements[i].count);
    if face_count == 0 {
        return Err(MeshError::NoFaces {
            path: path.to_path_buf(),
            vertices: vertex_count,
        });
    }
    // Counts are now known to fit the file, so these reservations are bounded by its size.
    let mut mesh = MeshData::reserve(
        path,
        vertex_count,
        layout.has_normals,
        layout.has_uvs,
        face_count,
    )?;
    let last_needed = layout.vertex.max(layout.face).unwrap_or(0);
    let mut reader = Reader {
        path,
        header: &header,
        input,
        values: [0.0; SLOTS],
        indices: Vec::new(),
    };
    let (mut corners, mut polygon) = (Vec::new(), Vec::new());
    for (e, element) in header.elements.iter().enumerate().take(last_needed + 1) {
        let plan = &layout.plans[e];
        if element.props.is_empty() {
            continue; // nothing stored per element: nothing to read
        }
        for i in 0..element.count {
            let place = reader.element(e, i, plan)?;
            let invalid = |problem| MeshError::invalid(path, place.location(&header), problem);
            if Some(e) == layout.vertex {
                let v = &reader.values;
                let p = Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
                // Non-finite values are kept for the repair step, which skips (and
                // counts) the triangles on a bad position.
                if !super::position_in_range(p) && mesh.repairs.first_non_finite.is_none() {
                    mesh.repairs.first_non_finite = Some((place.location(&header), i));
                }
                mesh.positions.push(p);
                if let Some(normals) = mesh.normals.as_mut() {
                    normals.push(Vec3::new(v[3] as f32, v[4] as f32, v[5] as f32));
                }
                if let Some(uvs) = mesh.uvs.as_mut() {
                    uvs.push(Vec2::new(v[6] as f32, v[7] as f32));
                }
            } else if Some(e) == layout.face {
                let idx = &reader.indices;
                if idx.len() < 3 {
                    return Err(invalid(DataProblem::TooFewFaceVertices {
                        count: idx.len(),
                    }));
                }
                if let Some(&bad) = idx
                    .iter()
                    .find(|&&k| k < 0 || k as u64 >= vertex_count as u64)
                {
                    return Err(invalid(DataProblem::IndexOutOfRange {
                        kind: IndexKind::Vertex,
                        index: bad,
                        available: vertex_count,
                        before_line: false,
                    }));
                }
                // In range, so each fits in a u32.
                if idx.len() == 3 || mesh.positions.len() < vertex_count {
                    // A triangle, or faces stored before the vertices: a fan.
                    let first = idx[0] as u32;
                    for pair in idx[1..].windows(2) {
                        mesh.triangles.push([first, pair[0] as u32, pair[1] as u32]);
                    }
                } else {
                    corners.clear();
                    corners.extend(idx.iter().map(|&k| mesh.positions[k as usize]));
                    polygon.clear();
                    super::polygon::triangulate(&corners, &mut polygon);
                    mesh.triangles
                        .extend(polygon.iter().map(|t| t.map(|c| idx[c] as u32)));
                }
            }
        }
    }
    Ok(mesh)
}

/// A scalar type of the PLY header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// Decodes `self.size()` bytes.
    fn decode(self, b: &[u8], big_endian: bool) -> f64 {
        fn bytes<const N: usize>(b: &[u8]) -> [u8; N] {
            let mut a = [0; N];
            a.copy_from_slice(&b[..N]);
            a
        }
        macro_rules! num {
            ($t:ty) => {
                if big_endian {
                    <$t>::from_be_bytes(bytes(b))
                } else {
                    <$t>::from_le_bytes(bytes(b))
                }
            };
        }
        match self {
            Scalar::I8 => f64::from(num!(i8)),
            Scalar::U8 => f64::from(num!(u8)),
            Scalar::I16 => f64::from(num!(i16)),
            Scalar::U16 => f64::from(num!(u16)),
            Scalar::I32 => f64::from(num!(i32)),
            Scalar::U32 => f64::from(num!(u32)),
            Scalar::F32 => f64::from(num!(f32)),
            Scalar::F64 => num!(f64),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PropType {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Property {
    name: String,
    ty: PropType,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
    /// Header line of the `element` statement.
    line: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    Binary { big_endian: bool },
}

#[derive(Debug)]
struct Header {
    format: Format,
    elements: Vec<Element>,
}

/// The byte stream with its position, for messages and size checks.
struct Input<R> {
    r: R,
    /// Bytes consumed so far.
    pos: u64,
    /// Lines consumed so far (text parts only).
    line: usize,
    /// File length in bytes.
    len: u64,
    buf: Vec<u8>,
    /// Whether the last line read ended with a line break (rather than a limit or EOF).
    complete_line: bool,
}

impl<R: BufRead> Input<R> {
    /// Reads the next line (without its end) into `self.buf`, at most `limit` bytes;
    /// `false` at the end of the file.
    fn next_line(&mut self, limit: u64) -> std::io::Result<bool> {
        self.buf.clear();
        let n = (&mut self.r).take(limit).read_until(b'\n', &mut self.buf)?;
        self.pos += n as u64;
        if n == 0 {
            return Ok(false);
        }
        self.line += 1;
        self.complete_line = self.buf.last() == Some(&b'\n');
        while matches!(self.buf.last(), Some(b'\n' | b'\r')) {
            self.buf.pop();
        }
        Ok(true)
    }
}

fn read_header<R: BufRead>(path: &Path, input: &mut Input<R>) -> Result<Header, MeshError> {
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let limit = MAX_HEADER_BYTES.saturating_sub(input.pos);
        let more = input.next_line(limit).map_err(|e| MeshError::io(path, e))?;
        // At the end of the file, point just past the last line.
        let line_no = if more { input.line } else { input.line + 1 };
        let err = |message: String| MeshError::parse(path, Location::line(line_no), message);
        if !more || (!input.complete_line && input.pos >= MAX_HEADER_BYTES) {
            return Err(if input.pos >= MAX_HEADER_BYTES {
                err(format!(
                    "the header is longer than {MAX_HEADER_BYTES} bytes without `end_header`"
                ))
            } else {
                err("unexpected end of file in the header (no `end_header` line)".into())
            });
        }
        // Comments may be in any 8-bit encoding: they are skipped anyway.
        let text = String::from_utf8_lossy(&input.buf);
        let words: Vec<&str> = text.split_ascii_whitespace().collect();
        if line_no == 1 {
            if text.trim_start_matches('\u{feff}').trim() != "ply" {
                return Err(err("not a PLY file: the first line must be `ply`".into()));
            }
            continue;
        }
        match words.as_slice() {
            [] => {}
            ["comment" | "obj_info", ..] => {}
            ["format", encoding, _version] => {
                let f = match *encoding {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Binary { big_endian: false },
                    "binary_big_endian" => Format::Binary { big_endian: true },
                    other => return Err(err(format!("unknown PLY format `{}`", shown(other)))),
                };
                if format.replace(f).is_some() {
                    return Err(err("a second `format` line".into()));
                }
            }
            ["element", name, count] => {
                check_name(name).map_err(&err)?;
                let count = count
                    .parse::<usize>()
                    .map_err(|_| err(format!("invalid element count `{}`", shown(count))))?;
                if elements.iter().any(|e| e.name == *name) {
                    return Err(err(format!("element `{}` is declared twice", shown(name))));
                }
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                    line: line_no,
                });
            }
            ["property", rest @ ..] => {
                let (ty, name) = match rest {
                    [ty, name] => (Scalar::from_name(ty).map(PropType::Scalar), name),
                    ["list", count, item, name] => (
                        Scalar::from_name(count)
                            .zip(Scalar::from_name(item))
                            .map(|(count, item)| PropType::List { count, item }),
                        name,
                    ),
                    _ => {
                        return Err(err(format!(
                            "malformed property line `{}`",
                            shown(text.trim())
                        )));
                    }
                };
                let ty =
                    ty.ok_or_else(|| err(format!("unknown type in `{}`", shown(text.trim()))))?;
                check_name(name).map_err(&err)?;
                if let PropType::List { count, .. } = ty
                    && !count.is_integer()
                {
                    return Err(err(format!(
                        "the length of list `{}` must have an integer type",
                        shown(name)
                    )));
                }
                let Some(element) = elements.last_mut() else {
                    return Err(err("a property before any element".into()));
                };
                if element.props.iter().any(|p| p.name == *name) {
                    return Err(err(format!(
                        "property `{}` is declared twice in element `{}`",
                        shown(name),
                        element.name
                    )));
                }
                element.props.push(Property {
                    name: name.to_string(),
                    ty,
                });
            }
            ["end_header"] => break,
            [keyword @ ("format" | "element"), ..] => {
                return Err(err(format!(
                    "malformed `{keyword}` line `{}`",
                    shown(text.trim())
                )));
            }
            [keyword, ..] => {
                return Err(err(format!(
                    "unexpected header line starting with `{}`",
                    shown(keyword)
                )));
            }
        }
    }
    let format = format.ok_or_else(|| {
        MeshError::parse(
            path,
            Location::line(input.line),
            "the header has no `format` line",
        )
    })?;
    Ok(Header { format, elements })
}

/// Element and property names are kept short, so messages quoting them stay short.
fn check_name(name: &str) -> Result<(), String> {
    const MAX_NAME: usize = 100;
    if name.len() > MAX_NAME {
        return Err(format!(
            "the name `{}` is longer than {MAX_NAME} bytes",
            shown(name)
        ));
    }
    Ok(())
}

/// Slots of [`Reader::values`]: position 0..3, normal 3..6, UV 6..8.
const SLOTS: usize = 8;

/// What to do with one property of an element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Use {
    Skip,
    Slot(usize),
    Indices,
}

/// Where the vertex and face data are, and what to do with each property.
struct Layout {
    vertex: Option<usize>,
    face: Option<usize>,
    has_normals: bool,
    has_uvs: bool,
    /// Per element, per property.
    plans: Vec<Vec<Use>>,
}

const UV_NAMES: [[&str; 2]; 4] = [
    ["u", "v"],
    ["s", "t"],
    ["texture_u", "texture_v"],
    ["texcoord_u", "texcoord_v"],
];

impl Layout {
    fn new(path: &Path, header: &Header) -> Result<Self, MeshError> {
        let find = |name: &str| header.elements.iter().position(|e| e.name == name);
        let (vertex, face) = (find("vertex"), find("face"));
        let mut plans: Vec<Vec<Use>> = header
            .elements
            .iter()
            .map(|e| vec![Use::Skip; e.props.len()])
            .collect();
        let scalar = |e: &Element, name: &str| {
            e.props
                .iter()
                .position(|p| p.name == name && matches!(p.ty, PropType::Scalar(_)))
        };
        let (mut has_normals, mut has_uvs) = (false, false);
        if let Some(v) = vertex {
            let e = &header.elements[v];
            for (slot, name) in ["x", "y", "z"].into_iter().enumerate() {
                let Some(p) = scalar(e, name) else {
                    return Err(MeshError::parse(
                        path,
                        Location::line(e.line),
                        format!("the `vertex` element has no scalar `{name}` property"),
                    ));
                };
                plans[v][p] = Use::Slot(slot);
            }
            if let [Some(x), Some(y), Some(z)] = ["nx", "ny", "nz"].map(|n| scalar(e, n)) {
                has_normals = true;
                plans[v][x] = Use::Slot(3);
                plans[v][y] = Use::Slot(4);
                plans[v][z] = Use::Slot(5);
            }
            for pair in UV_NAMES {
                if let [Some(u), Some(w)] = pair.map(|n| scalar(e, n)) {
                    has_uvs = true;
                    plans[v][u] = Use::Slot(6);
                    plans[v][w] = Use::Slot(7);
                    break;
                }
            }
        }
        if let Some(f) = face {
            let e = &header.elements[f];
            let list = ["vertex_indices", "vertex_index"]
                .iter()
                .find_map(|n| e.props.iter().position(|p| p.name == *n));
            match list.map(|p| (p, e.props[p].ty)) {
                Some((p, PropType::List { item, .. })) if item.is_integer() => {
                    plans[f][p] = Use::Indices;
                }
                Some((p, _)) => {
                    return Err(MeshError::parse(
                        path,
                        Location::line(e.line),
                        format!(
                            "the face property `{}` must be a list of integers",
                            e.props[p].name
                        ),
                    ));
                }
                None if e.count > 0 => {
                    return Err(MeshError::parse(
                        path,
                        Location::line(e.line),
                        "the `face` element has no `vertex_indices` (or `vertex_index`) list",
                    ));
                }
                None => {}
            }
        }
        Ok(Layout {
            vertex,
            face,
            has_normals,
            has_uvs,
            plans,
        })
    }
}

/// Fails if the header declares more data than `available` bytes can hold.
fn check_sizes(path: &Path, header: &Header, available: u64) -> Result<(), MeshError> {
    let mut needed: u64 = 0;
    for e in &header.elements {
        let per_element: u64 = match header.format {
            // Every value is at least one character and one separator or line end.
            Format::Ascii => 2 * e.props.len() as u64,
            Format::Binary { .. } => e
                .props
                .iter()
                .map(|p| match p.ty {
                    PropType::Scalar(s) => s.size() as u64,
                    PropType::List { count, .. } => count.size() as u64,
                })
                .sum(),
        };
        needed = needed.saturating_add(per_element.saturating_mul(e.count as u64));
        // The last ASCII value of the file may lack its line end.
        let slack = u64::from(header.format == Format::Ascii);
        if needed > available.saturating_add(slack) {
            return Err(MeshError::invalid(
                path,
                Location::line(e.line),
                DataProblem::CountExceedsFile {
                    element: e.name.clone(),
                    count: e.count,
                    needed,
                    available,
                },
            ));
        }
    }
    Ok(())
}

/// Why reading one element failed, before it gets a location.
enum Fail {
    Io(std::io::Error),
    Eof,
    Syntax(String),
}

impl From<std::io::Error> for Fail {
    fn from(e: std::io::Error) -> Self {
        if e.kind() == ErrorKind::UnexpectedEof {
            Fail::Eof
        } else {
            Fail::Io(e)
        }
    }
}

/// Where an element was read; turned into a [`Location`] only when there is an error.
#[derive(Clone, Copy)]
struct Place {
    element: usize,
    index: usize,
    line: Option<usize>,
    byte: Option<u64>,
}

impl Place {
    fn location(&self, header: &Header) -> Location {
        Location {
            line: self.line,
            element: Some((header.elements[self.element].name.clone(), self.index)),
            byte: self.byte,
        }
    }
}

/// Reads elements one at a time into `values` (slots) and `indices` (the face list).
struct Reader<'a, R> {
    path: &'a Path,
    header: &'a Header,
    input: Input<R>,
    values: [f64; SLOTS],
    indices: Vec<i64>,
}

impl<R: BufRead> Reader<'_, R> {
    /// Reads element `i` of element type `e`; returns its location for later messages.
    fn element(&mut self, e: usize, i: usize, plan: &[Use]) -> Result<Place, MeshError> {
        let header = self.header;
        let element = &header.elements[e];
        self.values = [0.0; SLOTS];
        self.indices.clear();
        let mut place = Place {
            element: e,
            index: i,
            line: None,
            byte: None,
        };
        let result = match header.format {
            Format::Ascii => {
                let result = self.ascii_element(element, plan);
                // At the end of the file, the last line read is not where data is missing.
                if !matches!(result, Err(Fail::Eof)) {
                    place.line = Some(self.input.line);
                }
                result
            }
            Format::Binary { big_endian } => {
                place.byte = Some(self.input.pos);
                self.binary_element(element, plan, big_endian)
            }
        };
        let at = || place.location(header);
        match result {
            Ok(()) => Ok(place),
            Err(Fail::Io(source)) => Err(MeshError::io(self.path, source)),
            Err(Fail::Eof) => Err(self.eof(at(), element, i)),
            Err(Fail::Syntax(message)) => Err(MeshError::parse(self.path, at(), message)),
        }
    }

    fn eof(&self, at: Location, element: &Element, i: usize) -> MeshError {
        MeshError::parse(
            self.path,
            at,
            format!(
                "unexpected end of file: the header declares {} `{}` elements but the data \
                 stops at element {i} (the file has {} bytes)",
                element.count, element.name, self.input.len
            ),
        )
    }

    fn ascii_element(&mut self, element: &Element, plan: &[Use]) -> Result<(), Fail> {
        loop {
            if !self.input.next_line(u64::MAX)? {
                return Err(Fail::Eof);
            }
            if self.input.buf.iter().any(|b| !b.is_ascii_whitespace()) {
                break;
            }
        }
        let line = std::str::from_utf8(&self.input.buf)
            .map_err(|_| Fail::Syntax("the line is not text".into()))?;
        let mut words = line.split_ascii_whitespace();
        let mut next = |what: &str| {
            words.next().ok_or_else(|| {
                Fail::Syntax(format!(
                    "the line ends before `{what}`: expected all the properties of `{}`",
                    element.name
                ))
            })
        };
        for (prop, &usage) in element.props.iter().zip(plan) {
            match prop.ty {
                PropType::Scalar(ty) => {
                    let word = next(&prop.name)?;
                    if let Use::Slot(slot) = usage {
                        self.values[slot] = ascii_number(word, ty, &prop.name)?;
                    }
                }
                PropType::List { count, item } => {
                    let len = ascii_number(next(&prop.name)?, count, &prop.name)?;
                    if len < 0.0 {
                        return Err(Fail::Syntax(format!(
                            "list `{}` has a negative length",
                            prop.name
                        )));
                    }
                    // Bounded by the words on this line, so no allocation from the count.
                    for _ in 0..len as u64 {
                        let word = next(&prop.name)?;
                        if usage == Use::Indices {
                            self.indices
                                .push(ascii_number(word, item, &prop.name)? as i64);
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn binary_element(&mut self, element: &Element, plan: &[Use], big: bool) -> Result<(), Fail> {
        let mut scratch = [0u8; 8];
        for (prop, &usage) in element.props.iter().zip(plan) {
            match prop.ty {
                PropType::Scalar(ty) => {
                    let b = &mut scratch[..ty.size()];
                    self.read_exact(b)?;
                    if let Use::Slot(slot) = usage {
                        self.values[slot] = ty.decode(b, big);
                    }
                }
                PropType::List { count, item } => {
                    let b = &mut scratch[..count.size()];
                    self.read_exact(b)?;
                    let len = count.decode(b, big);
                    if len < 0.0 {
                        return Err(Fail::Syntax(format!(
                            "list `{}` has a negative length",
                            prop.name
                        )));
                    }
                    let bytes = len as u64 * item.size() as u64;
                    if bytes > self.input.len.saturating_sub(self.input.pos) {
                        return Err(Fail::Eof);
                    }
                    if usage == Use::Indices {
                        for _ in 0..len as u64 {
                            let b = &mut scratch[..item.size()];
                            self.read_exact(b)?;
                            self.indices.push(item.decode(b, big) as i64);
                        }
                    } else {
                        let skipped = std::io::copy(
                            &mut (&mut self.input.r).take(bytes),
                            &mut std::io::sink(),
                        )?;
                        self.input.pos += skipped;
                        if skipped < bytes {
                            return Err(Fail::Eof);
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn read_exact(&mut self, b: &mut [u8]) -> Result<(), Fail> {
        self.input.r.read_exact(b)?;
        self.input.pos += b.len() as u64;
        Ok(())
    }
}

/// `word`, cut to a length fit for a message.
fn shown(word: &str) -> String {
    super::shown(word)
}

/// Parses an ASCII value of type `ty`. Floats accept anything Rust does (`nan`, `inf`, `.5`,
/// `1e-3`); integers must be integers (or floats with no fraction, which some writers use).
fn ascii_number(word: &str, ty: Scalar, name: &str) -> Result<f64, Fail> {
    let bad = || Fail::Syntax(format!("`{}` is not a valid `{name}` value", shown(word)));
    if ty.is_integer() {
        if let Ok(i) = word.parse::<i64>() {
            return Ok(i as f64);
        }
        match word.parse::<f64>() {
            Ok(x) if x.is_finite() && x.fract() == 0.0 => Ok(x),
            _ => Err(bad()),
        }
    } else {
        word.parse::<f64>().map_err(|_| bad())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One value of a test record.
    #[derive(Clone, Copy)]
    enum V {
        F(f32),
        D(f64),
        B(u8),
        I(i32),
        U(u32),
        H(u16),
    }

    /// Encodes `rows` (one per element) after `header` (without its `format` and
    /// `end_header` lines) as `format` ("ascii", "binary_little_endian"...).
    fn encode(format: &str, header: &str, rows: &[Vec<V>]) -> Vec<u8> {
        let mut out = format!("ply\nformat {format} 1.0\n{header}end_header\n").into_bytes();
        let big = format == "binary_big_endian";
        for row in rows {
            if format == "ascii" {
                let words: Vec<String> = row
                    .iter()
                    .map(|v| match *v {
                        V::F(x) => x.to_string(),
                        V::D(x) => x.to_string(),
                        V::B(x) => x.to_string(),
                        V::I(x) => x.to_string(),
                        V::U(x) => x.to_string(),
                        V::H(x) => x.to_string(),
                    })
                    .collect();
                out.extend_from_slice(words.join(" ").as_bytes());
                out.push(b'\n');
            } else {
                for v in row {
                    macro_rules! put {
                        ($x:expr) => {
                            if big {
                                out.extend_from_slice(&$x.to_be_bytes())
                            } else {
                                out.extend_from_slice(&$x.to_le_bytes())
                            }
                        };
                    }
                    match *v {
                        V::F(x) => put!(x),
                        V::D(x) => put!(x),
                        V::B(x) => out.push(x),
                        V::I(x) => put!(x),
                        V::U(x) => put!(x),
                        V::H(x) => put!(x),
                    }
                }
            }
        }
        out
    }

    const TETRA_HEADER: &str = "\
comment a tetrahedron with extra properties to skip
element vertex 4
property float x
property float y
property float z
property uchar red
property float nx
property float ny
property float nz
property double confidence
property float s
property float t
element face 4
property list uchar int vertex_indices
property ushort flags
";
    const TETRA_POS: [[f32; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]];
    const TETRA_FACES: [[u32; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

    fn tetra_rows() -> Vec<Vec<V>> {
        let mut rows = Vec::new();
        for (i, p) in TETRA_POS.iter().enumerate() {
            let n = Vec3::from(*p) - Vec3::splat(0.25);
            rows.push(vec![
                V::F(p[0]),
                V::F(p[1]),
                V::F(p[2]),
                V::B(200),
                V::F(n.x),
                V::F(n.y),
                V::F(n.z),
                V::D(0.5),
                V::F(i as f32 * 0.25),
                V::F(1.0 - i as f32 * 0.125),
            ]);
        }
        for f in TETRA_FACES {
            rows.push(vec![
                V::B(3),
                V::I(f[0] as i32),
                V::I(f[1] as i32),
                V::I(f[2] as i32),
                V::H(7),
            ]);
        }
        rows
    }

    fn tetra(format: &str) -> Vec<u8> {
        encode(format, TETRA_HEADER, &tetra_rows())
    }

    const FORMATS: [&str; 3] = ["ascii", "binary_little_endian", "binary_big_endian"];

    fn load_bytes(bytes: &[u8]) -> Result<MeshData, MeshError> {
        read(Path::new("test.ply"), bytes, bytes.len() as u64)
    }

    fn problem(e: &MeshError) -> Option<&DataProblem> {
        match e {
            MeshError::InvalidData { problem, .. } => Some(problem),
            _ => None,
        }
    }

    #[test]
    fn tetrahedron_loads_identically_in_all_encodings() {
        let meshes: Vec<MeshData> = FORMATS
            .iter()
            .map(|f| load_bytes(&tetra(f)).unwrap())
            .collect();
        let m = &meshes[0];
        assert_eq!(m.positions, TETRA_POS.map(Vec3::from).to_vec());
        assert_eq!(m.triangles, TETRA_FACES.to_vec());
        let normals = m.normals.as_ref().unwrap();
        assert_eq!(normals[1], Vec3::new(0.75, -0.25, -0.25));
        let uvs = m.uvs.as_ref().unwrap();
        assert_eq!(uvs[2], Vec2::new(0.5, 0.75));
        assert_eq!(meshes[0], meshes[1]);
        assert_eq!(meshes[0], meshes[2]);
    }

    #[test]
    fn faces_before_vertices() {
        let header = "element face 1\nproperty list uchar int vertex_indices\n\
                      element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
        let rows = vec![
            vec![V::B(3), V::I(0), V::I(1), V::I(2)],
            vec![V::F(0.), V::F(0.), V::F(0.)],
            vec![V::F(1.), V::F(0.), V::F(0.)],
            vec![V::F(0.), V::F(1.), V::F(0.)],
        ];
        for format in FORMATS {
            let m = load_bytes(&encode(format, header, &rows)).unwrap();
            assert_eq!(m.triangles, vec![[0, 1, 2]]);
            assert_eq!(m.positions[2], Vec3::Y);
        }
    }

    #[test]
    fn every_list_and_index_type_works() {
        for (count, item) in [
            ("uchar", "int"),
            ("uchar", "uint"),
            ("uint8", "uint32"),
            ("int", "int"),
            ("ushort", "ushort"),
            ("char", "uchar"),
            ("uint", "short"),
        ] {
            for name in ["vertex_indices", "vertex_index"] {
                let header = format!(
                    "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                     element face 1\nproperty list {count} {item} {name}\n"
                );
                let mut rows: Vec<Vec<V>> =
                    TETRA_POS.iter().map(|p| p.map(V::F).to_vec()).collect();
                let c = |n: u32| match count {
                    "uchar" | "uint8" | "char" => V::B(n as u8),
                    "ushort" => V::H(n as u16),
                    "int" => V::I(n as i32),
                    _ => V::U(n),
                };
                let i = |n: u32| match item {
                    "uchar" => V::B(n as u8),
                    "ushort" | "short" => V::H(n as u16),
                    "int" => V::I(n as i32),
                    _ => V::U(n),
                };
                rows.push(vec![c(4), i(0), i(1), i(2), i(3)]);
                for format in FORMATS {
                    let m = load_bytes(&encode(format, &header, &rows))
                        .unwrap_or_else(|e| panic!("{count} {item} {name} {format}: {e}"));
                    assert_eq!(
                        m.triangles,
                        vec![[0, 1, 2], [0, 2, 3]],
                        "{count} {item} {format}"
                    );
                    assert_eq!(m.normals, None);
                    assert_eq!(m.uvs, None);
                }
            }
        }
    }

    #[test]
    fn polygons_fan_and_mixed_sizes() {
        let header = "element vertex 6\nproperty double x\nproperty double y\nproperty double z\n\
                      element face 2\nproperty list uchar uint vertex_indices\n";
        let mut rows: Vec<Vec<V>> = (0..6)
            .map(|k| vec![V::D(f64::from(k)), V::D(f64::from(k * k)), V::D(0.0)])
            .collect();
        rows.push(vec![V::B(5), V::U(0), V::U(1), V::U(2), V::U(3), V::U(4)]);
        rows.push(vec![V::B(3), V::U(5), V::U(4), V::U(3)]);
        for format in FORMATS {
            let m = load_bytes(&encode(format, header, &rows)).unwrap();
            assert_eq!(
                m.triangles,
                vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [5, 4, 3]]
            );
            assert_eq!(m.positions[3], Vec3::new(3.0, 9.0, 0.0));
        }
    }

    #[test]
    fn concave_polygons_are_ear_clipped() {
        use crate::mesh::polygon::tests::{L_SHAPE, NOTCHED_WALL, check_cover};
        for shape in [&L_SHAPE[..], &NOTCHED_WALL[..]] {
            let header = format!(
                "element vertex {}\nproperty double x\nproperty double y\nproperty double z\n\
                 element face 1\nproperty list uchar uint vertex_indices\n",
                shape.len()
            );
            let mut rows: Vec<Vec<V>> = shape
                .iter()
                .map(|p| p.iter().map(|&c| V::D(f64::from(c))).collect())
                .collect();
            let mut face = vec![V::B(shape.len() as u8)];
            face.extend((0..shape.len() as u32).map(V::U));
            rows.push(face);
            for format in FORMATS {
                let m = load_bytes(&encode(format, &header, &rows)).unwrap();
                let tris: Vec<[usize; 3]> =
                    m.triangles.iter().map(|t| t.map(|i| i as usize)).collect();
                assert_eq!(tris.len(), shape.len() - 2);
                let vertices: Vec<[f32; 3]> = m.positions.iter().map(|p| p.to_array()).collect();
                check_cover(shape, &vertices, &tris);
            }
        }
    }

    #[test]
    fn uv_name_variants_and_partial_sets() {
        for (u, v) in [
            ("u", "v"),
            ("s", "t"),
            ("texture_u", "texture_v"),
            ("texcoord_u", "texcoord_v"),
        ] {
            let header = format!(
                "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
                 property float {u}\nproperty float {v}\nproperty float nx\nproperty float ny\n\
                 element face 1\nproperty list uchar int vertex_indices\n"
            );
            let mut rows: Vec<Vec<V>> = (0..3)
                .map(|k| {
                    let k = k as f32;
                    vec![
                        V::F(k),
                        V::F(k * k),
                        V::F(1.0),
                        V::F(k / 4.0),
                        V::F(0.5),
                        V::F(1.0),
                        V::F(0.0),
                    ]
                })
                .collect();
            rows.push(vec![V::B(3), V::I(0), V::I(1), V::I(2)]);
            let m = load_bytes(&encode("ascii", &header, &rows)).unwrap();
            assert_eq!(m.uvs.unwrap()[2], Vec2::new(0.5, 0.5), "{u} {v}");
            // nx, ny without nz: not normals.
            assert_eq!(m.normals, None);
        }
    }

    #[test]
    fn short_faces_name_the_face() {
        let mut rows = tetra_rows();
        rows[6] = vec![V::B(2), V::I(0), V::I(1), V::H(7)];
        for format in FORMATS {
            let e = load_bytes(&encode(format, TETRA_HEADER, &rows)).unwrap_err();
            assert_eq!(
                problem(&e),
                Some(&DataProblem::TooFewFaceVertices { count: 2 }),
                "{e}"
            );
            let at = e.location().unwrap();
            assert_eq!(at.element, Some(("face".to_string(), 2)), "{e}");
            if format == "ascii" {
                // 18 header lines + 4 vertices + faces 0, 1 before it.
                assert_eq!(at.line, Some(18 + 4 + 3));
                assert!(
                    e.to_string()
                        .starts_with("test.ply:25: face 2: face has 2 vertices"),
                    "{e}"
                );
            } else {
                let header_len = encode(format, TETRA_HEADER, &[]).len() as u64;
                let vertex_size = 4 * 3 + 1 + 4 * 3 + 8 + 4 * 2;
                let face_size = 1 + 3 * 4 + 2;
                assert_eq!(at.byte, Some(header_len + 4 * vertex_size + 2 * face_size));
                assert!(e.to_string().starts_with("test.ply: face 2 (byte "), "{e}");
            }
        }
        rows[6] = vec![V::B(0), V::H(7)];
        let e = load_bytes(&encode("binary_little_endian", TETRA_HEADER, &rows)).unwrap_err();
        assert_eq!(
            problem(&e),
            Some(&DataProblem::TooFewFaceVertices { count: 0 })
        );
    }

    #[test]
    fn out_of_range_indices_are_errors() {
        for bad in [4, -1, i32::MAX, i32::MIN] {
            let mut rows = tetra_rows();
            rows[7] = vec![V::B(3), V::I(1), V::I(bad), V::I(3), V::H(7)];
            for format in FORMATS {
                let e = load_bytes(&encode(format, TETRA_HEADER, &rows)).unwrap_err();
                assert_eq!(
                    problem(&e),
                    Some(&DataProblem::IndexOutOfRange {
                        kind: IndexKind::Vertex,
                        index: i64::from(bad),
                        available: 4,
                        before_line: false
                    }),
                    "{format}: {e}"
                );
                assert!(e.to_string().contains("face 3"), "{e}");
                assert!(
                    e.to_string().contains(&format!(
                        "face index {bad} out of range (file has 4 vertices)"
                    )),
                    "{e}"
                );
            }
        }
    }

    #[test]
    fn non_finite_values_are_repaired_and_counted() {
        let finish = |bytes: &[u8]| {
            load_bytes(bytes).and_then(|m| super::super::finish(Path::new("test.ply"), m))
        };
        // Huge finite coordinates too: beyond ±1e12 the BVH builder's costs overflow (found by
        // fuzzing: obvhs indexed out of bounds on a PLY with coordinates near 1e38).
        for x in [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            2e12,
            -1e30,
            f32::MAX,
        ] {
            for format in FORMATS {
                // Vertex 2 is on three of the four faces: only [1, 0, 3]'s face is left.
                let mut rows = tetra_rows();
                rows[2][1] = V::F(x);
                let m = finish(&encode(format, TETRA_HEADER, &rows)).unwrap();
                assert_eq!(m.triangles, vec![[0, 1, 3]], "{format}");
                assert_eq!(m.repairs.dropped_triangles, 3);
                assert_eq!(m.repairs.non_finite_positions, 1);
                let (at, vertex) = m.repairs.first_non_finite.clone().unwrap();
                assert_eq!((at.element, vertex), (Some(("vertex".into(), 2)), 2));
                assert!(m.positions.iter().all(|p| p.is_finite()));
                let w = m
                    .repairs
                    .warnings(Path::new("t.ply"), m.triangles.len(), false);
                assert_eq!(w.len(), 1);
                assert!(
                    w[0].starts_with("t.ply: skipped 3 of 4 triangles: they use 1 vertices with a NaN, infinite or huge (beyond ±1e12) position, the first is vertex 2 ("),
                    "{w:?}"
                );
                // A bad normal is replaced by the geometric one, a bad UV by (0, 0); huge
                // ones are fine.
                if x.is_finite() {
                    continue;
                }
                let mut rows = tetra_rows();
                rows[2][5] = V::F(x);
                rows[1][9] = V::F(x);
                let m = finish(&encode(format, TETRA_HEADER, &rows)).unwrap();
                assert_eq!(m.triangles.len(), 4);
                assert_eq!(m.repairs.replaced_normals, 1);
                assert_eq!(m.repairs.replaced_uvs, 1);
                let n = m.normals.as_ref().unwrap()[2];
                assert!((n.length() - 1.0).abs() < 1e-6, "{n}");
                assert_eq!(m.uvs.as_ref().unwrap()[1], Vec2::ZERO);
            }
        }
        // Doubles too large for f32 on every vertex: nothing left, so refused, naming the
        // first.
        let mut rows = tetra_rows();
        let header = TETRA_HEADER.replacen("float x", "double x", 1);
        for row in rows.iter_mut().take(4) {
            row[0] = V::D(1e300);
        }
        let e = finish(&encode("binary_big_endian", &header, &rows)).unwrap_err();
        assert!(
            matches!(problem(&e), Some(DataProblem::NonFinite { vertex: 0, .. })),
            "{e}"
        );
        assert_eq!(e.location().unwrap().element, Some(("vertex".into(), 0)));
    }

    #[test]
    fn lying_counts_fail_before_allocating() {
        for format in FORMATS {
            for (vertices, faces) in [
                (4_294_967_295_u64, 1_u64),
                (4, 4_000_000_000),
                (u64::MAX, 1),
            ] {
                let mut bytes = tetra(format);
                let text = String::from_utf8_lossy(&bytes).into_owned();
                let header_end = text.find("end_header").unwrap();
                let header = text[..header_end]
                    .replace("element vertex 4", &format!("element vertex {vertices}"))
                    .replace("element face 4", &format!("element face {faces}"));
                let mut data = header.into_bytes();
                data.extend_from_slice(&bytes.split_off(header_end));
                let e = load_bytes(&data).unwrap_err();
                assert!(
                    matches!(problem(&e), Some(DataProblem::CountExceedsFile { .. })),
                    "{format} {vertices} {faces}: {e}"
                );
                assert!(e.to_string().starts_with("test.ply:"), "{e}");
            }
        }
        // Same with a tiny file: 4 billion vertices in ~100 bytes.
        let tiny = b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\0\0\0\0";
        let e = load_bytes(tiny).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("test.ply:3: the header declares 4000000000 `vertex` elements"),
            "{e}"
        );
    }

    #[test]
    fn lying_list_lengths_fail_cleanly() {
        for len in [255u8, 200, 4] {
            let mut rows = tetra_rows();
            rows[7][0] = V::B(len);
            for format in ["binary_little_endian", "binary_big_endian", "ascii"] {
                let e = load_bytes(&encode(format, TETRA_HEADER, &rows)).unwrap_err();
                assert!(matches!(e, MeshError::Parse { .. }), "{format} {len}: {e}");
                assert!(e.to_string().contains("face 3"), "{e}");
            }
        }
        // A list that is not the face list, claiming 4 billion floats.
        let header = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
                      property list uint float junk\nelement face 1\nproperty list uchar int vertex_indices\n";
        let rows = vec![
            vec![V::F(0.), V::F(0.), V::F(0.), V::U(u32::MAX)],
            vec![V::F(1.), V::F(0.), V::F(0.), V::U(0)],
            vec![V::F(0.), V::F(1.), V::F(0.), V::U(0)],
            vec![V::B(3), V::I(0), V::I(1), V::I(2)],
        ];
        let e = load_bytes(&encode("binary_little_endian", header, &rows)).unwrap_err();
        assert!(e.to_string().contains("unexpected end of file"), "{e}");
        assert_eq!(e.location().unwrap().element, Some(("vertex".into(), 0)));
    }

    #[test]
    fn truncation_at_every_byte_errors_without_panic() {
        for format in FORMATS {
            let full = tetra(format);
            let whole = load_bytes(&full).unwrap();
            for cut in 0..full.len() {
                match load_bytes(&full[..cut]) {
                    Err(e) => assert!(e.to_string().starts_with("test.ply"), "{e}"),
                    // ASCII cut inside the final newline, or after the last needed value.
                    Ok(m) => {
                        assert_eq!(format, "ascii", "binary cut at {cut} loaded");
                        assert_eq!(m, whole);
                    }
                }
            }
        }
        // A truncated binary file whose header counts still fit: the reader hits the end.
        let full = tetra("binary_little_endian");
        let e = load_bytes(&full[..full.len() - 3]).unwrap_err();
        assert!(matches!(e, MeshError::Parse { .. }), "{e}");
        assert!(e.to_string().contains("face 3 (byte"), "{e}");
        assert!(e.to_string().contains("unexpected end of file"), "{e}");
    }

    #[test]
    fn corrupted_bytes_never_panic() {
        // Overwrites 1-4 bytes per trial anywhere in the file.
        let mut rng = crate::mesh::tests::XorShift(0x9E37_79B9_7F4A_7C15);
        for format in FORMATS {
            let full = tetra(format);
            for _ in 0..3000 {
                let mut bytes = full.clone();
                rng.corrupt(&mut bytes, |r| r as u8);
                let loaded =
                    load_bytes(&bytes).and_then(|m| super::super::finish(Path::new("test.ply"), m));
                if let Ok(m) = loaded {
                    let n = m.positions.len();
                    assert!(m.triangles.iter().flatten().all(|&i| (i as usize) < n));
                    assert!(m.positions.iter().all(|p| p.is_finite()));
                }
            }
        }
    }

    #[test]
    fn header_errors_name_the_line() {
        let vertex = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
        for (text, line) in [
            ("plx\nformat ascii 1.0\nend_header\n".to_string(), 1),
            ("".to_string(), 1),
            ("ply\nelement vertex 0\nend_header\n".to_string(), 3),
            ("ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n".to_string(), 3),
            ("ply\nformat utf8 1.0\nend_header\n".to_string(), 2),
            ("ply\nformat ascii 1.0\nproperty float x\nend_header\n".to_string(), 3),
            ("ply\nformat ascii 1.0\nelement vertex -1\nend_header\n".to_string(), 3),
            (format!("ply\nformat ascii 1.0\nelement {} 1\nend_header\n", "v".repeat(5000)), 3),
            (format!("ply\nformat ascii 1.0\n{vertex}property float {}\nend_header\n", "w".repeat(5000)), 7),
            ("ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\nend_header\n".to_string(), 3),
            (format!("ply\nformat ascii 1.0\n{vertex}property float x\nend_header\n"), 7),
            (format!("ply\nformat ascii 1.0\n{vertex}element vertex 1\nend_header\n"), 7),
            (format!("ply\nformat ascii 1.0\n{vertex}property half w\nend_header\n"), 7),
            (format!("ply\nformat ascii 1.0\n{vertex}property list float int w\nend_header\n"), 7),
            (format!("ply\nformat ascii 1.0\n{vertex}property list int\nend_header\n"), 7),
            (format!("ply\nformat ascii 1.0\n{vertex}"), 7),
            (format!("ply\nformat ascii 1.0\n{vertex}bogus line\nend_header\n"), 7),
            ("ply\nformat ascii\nend_header\n".to_string(), 2),
            ("ply\nformat ascii 1.0\nelement vertex\nend_header\n".to_string(), 3),
            // Vertex without z; face element without an index list; float index list.
            ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n".to_string(), 3),
            (format!("ply\nformat ascii 1.0\n{vertex}element face 1\nproperty int flags\nend_header\n"), 7),
            (format!("ply\nformat ascii 1.0\n{vertex}element face 1\nproperty list uchar float vertex_indices\nend_header\n"), 7),
            (format!("ply\nformat ascii 1.0\n{vertex}element face 1\nproperty int vertex_indices\nend_header\n"), 7),
        ] {
            let e = load_bytes(text.as_bytes()).unwrap_err();
            assert!(matches!(e, MeshError::Parse { .. }), "{text:?}: {e}");
            assert_eq!(e.location().unwrap().line, Some(line), "{text:?}: {e}");
            assert!(e.to_string().starts_with(&format!("test.ply:{line}: ")), "{e}");
            assert!(e.to_string().len() < 200, "messages quote at most a short excerpt: {e}");
        }
        // A header without end_header, longer than the cap.
        let mut huge = b"ply\nformat ascii 1.0\n".to_vec();
        huge.resize(3 << 20, b'a');
        let e = load_bytes(&huge).unwrap_err();
        assert!(e.to_string().contains("longer than"), "{e}");
    }

    #[test]
    fn no_faces() {
        let vertex = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
        for (text, vertices) in [
            ("ply\nformat ascii 1.0\nend_header\n".to_string(), 0),
            (
                format!("ply\nformat ascii 1.0\n{vertex}end_header\n0 0 0\n1 0 0\n0 1 0\n"),
                3,
            ),
            (
                format!(
                    "ply\nformat ascii 1.0\n{vertex}element face 0\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
                ),
                3,
            ),
            // No face element at all, and the vertex data left unread.
            (
                format!(
                    "ply\nformat binary_big_endian 1.0\n{vertex}end_header\n{}",
                    "\0".repeat(36)
                ),
                3,
            ),
        ] {
            let e = load_bytes(text.as_bytes()).unwrap_err();
            assert!(
                matches!(e, MeshError::NoFaces { vertices: v, .. } if v == vertices),
                "{text:?}: {e}"
            );
        }
    }

    #[test]
    fn lenient_ascii() {
        // Latin-1 comment, CRLF, blank lines, tabs, `.5`, `1.`, `1e0`, extra values after a
        // face (fuze_ascii.ply has those), integral floats as list entries, skipped elements
        // before the vertices and after the faces.
        let mut text = b"ply\r\nformat ascii 1.0\r\ncomment Cr\xe9\xe9 par un outil\r\n".to_vec();
        text.extend_from_slice(
            b"element material 1\r\nproperty list uchar float diffuse\r\n\
              element vertex 3\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n\
              element face 1\r\nproperty list uchar int vertex_indices\r\n\
              element edge 1000\r\nproperty int a\r\nproperty int b\r\n\
              end_header\r\n\
              3 .5 .5 .5\r\n\r\n0 0 0\r\n\t1. 0 0  \r\n\r\n  0 1e0 -0\r\n3 0 1 2.0 9 9 9\r\n",
        );
        text.extend_from_slice(&b"0 1\n".repeat(1000));
        let m = load_bytes(&text).unwrap();
        assert_eq!(m.positions, vec![Vec3::ZERO, Vec3::X, Vec3::Y]);
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        // ASCII `nan` parses as a number, and so is reported as data, not syntax.
        let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                    property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                    end_header\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n";
        let e = load_bytes(text.as_bytes())
            .and_then(|m| super::super::finish(Path::new("test.ply"), m))
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("test.ply:11: vertex 1: non-finite position"),
            "{e}"
        );
    }

    #[test]
    fn ascii_syntax_errors_name_line_and_element() {
        let head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                    property uchar z\nelement face 1\nproperty list uchar int vertex_indices\n\
                    end_header\n";
        for (body, line, element) in [
            ("0 0 0\n1 0\n0 1 0\n3 0 1 2\n", 11, ("vertex", 1)),
            ("0 0 0\n1 0 x\n0 1 0\n3 0 1 2\n", 11, ("vertex", 1)),
            ("0 0 0\n1 0 0.5\n0 1 0\n3 0 1 2\n", 11, ("vertex", 1)),
            ("0 0 0\n1 0 0\n0 1 0\n3 0 1\n", 13, ("face", 0)),
            ("0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n", 13, ("face", 0)),
            ("0 0 0\n1 0 0\n0 1 0\nthree 0 1 2\n", 13, ("face", 0)),
            ("0 0 0\n1 0 0\n0 1 0\n3 0 1 2.5\n", 13, ("face", 0)),
        ] {
            let e = load_bytes(format!("{head}{body}").as_bytes()).unwrap_err();
            assert!(matches!(e, MeshError::Parse { .. }), "{body:?}: {e}");
            let at = e.location().unwrap();
            assert_eq!(at.line, Some(line), "{body:?}: {e}");
            assert_eq!(at.element, Some((element.0.to_string(), element.1)), "{e}");
        }
        // Too short for the header's counts: caught before reading.
        let e = load_bytes(format!("{head}0 0 0\n1 0 0\n").as_bytes()).unwrap_err();
        assert!(
            matches!(problem(&e), Some(DataProblem::CountExceedsFile { .. })),
            "{e}"
        );
        // Long enough for the counts, but the data stops early: caught while reading.
        let e = load_bytes(format!("{head}0.000000 0.000000 0\n1.000000 0.000000 0\n").as_bytes())
            .unwrap_err();
        assert!(matches!(e, MeshError::Parse { .. }), "{e}");
        assert!(e.to_string().contains("unexpected end of file"), "{e}");
        assert_eq!(
            e.location().unwrap().element,
            Some(("vertex".into(), 2)),
            "{e}"
        );
    }
}
