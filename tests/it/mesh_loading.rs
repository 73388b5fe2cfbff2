//! Loads the real model files in `tests/data/models/` (from the trimesh project, see the
//! README there) through `distray::mesh::load_mesh`, plus small PLY files written here.
use crate::common::TempDir;
use distray::mesh::{DataProblem, MeshData, MeshError, load_mesh};
use glam::Vec3;
use std::path::{Path, PathBuf};

fn model(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/models")
        .join(name)
}

/// Asserts that `e` is invalid data whose problem matches `problem`, and that its message
/// contains `text`.
macro_rules! assert_invalid {
    ($e:expr, $problem:pat, $text:expr) => {{
        let e = &$e;
        assert!(
            matches!(
                e,
                MeshError::InvalidData {
                    problem: $problem,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains($text), "{e}");
    }};
}

fn load(name: &str) -> MeshData {
    load_mesh(&model(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn load_err(name: &str) -> MeshError {
    match load_mesh(&model(name)) {
        Ok(m) => panic!(
            "{name} loaded ({} triangles), expected an error",
            m.triangles.len()
        ),
        Err(e) => {
            let file = Path::new(name).file_name().unwrap().to_str().unwrap();
            assert!(
                e.to_string().contains(file),
                "{name}: message lacks the file name: {e}"
            );
            assert!(
                e.to_string()
                    .starts_with(&model(name).display().to_string()),
                "{e}"
            );
            e
        }
    }
}

/// Loads model `name` and checks its counts of positions, triangles, normals and UVs (`None`:
/// it has none) and the invariants of every load.
fn load_counted(
    name: &str,
    positions: usize,
    triangles: usize,
    normals: Option<usize>,
    uvs: Option<usize>,
) -> MeshData {
    let m = load(name);
    assert_eq!(m.positions.len(), positions, "{name}: positions");
    assert_eq!(m.triangles.len(), triangles, "{name}: triangles");
    assert_eq!(m.normals.as_ref().map(Vec::len), normals, "{name}: normals");
    assert_eq!(m.uvs.as_ref().map(Vec::len), uvs, "{name}: UVs");
    check_invariants(name, &m);
    m
}

/// Asserts that the OBJ model `name`, loaded as `m`, has the triangles of
/// [`obj_reference_triangles`].
fn assert_reference_triangles(name: &str, m: &MeshData) {
    let text = std::fs::read_to_string(model(name)).unwrap();
    assert_eq!(
        triangles_as_positions(m),
        obj_reference_triangles(&text),
        "{name}"
    );
}

/// Checks the invariants `load_mesh` promises.
fn check_invariants(name: &str, m: &MeshData) {
    let n = m.positions.len();
    assert!(m.positions.iter().all(|p| p.is_finite()), "{name}");
    assert!(
        m.triangles.iter().flatten().all(|&i| (i as usize) < n),
        "{name}: index out of range"
    );
    if let Some(normals) = &m.normals {
        assert_eq!(normals.len(), n, "{name}");
        for (i, v) in normals.iter().enumerate() {
            assert!(
                (v.length() - 1.0).abs() < 1e-5,
                "{name}: normal {i} = {v} not unit"
            );
        }
    }
    if let Some(uvs) = &m.uvs {
        assert_eq!(uvs.len(), n, "{name}");
        assert!(uvs.iter().all(|t| t.is_finite()), "{name}");
    }
}

/// The triangles of an OBJ file as position triples, by a deliberately simple parser
/// written independently of the loader (relative indices, fan triangulation).
fn obj_reference_triangles(text: &str) -> Vec<[Vec3; 3]> {
    let mut v = Vec::new();
    let mut tris = Vec::new();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first() {
            Some(&"v") => v.push(Vec3::new(
                w[1].parse().unwrap(),
                w[2].parse().unwrap(),
                w[3].parse().unwrap(),
            )),
            Some(&"f") => {
                let idx: Vec<usize> = w[1..]
                    .iter()
                    .map(|c| {
                        let i: i64 = c.split('/').next().unwrap().parse().unwrap();
                        if i < 0 {
                            (v.len() as i64 + i) as usize
                        } else {
                            i as usize - 1
                        }
                    })
                    .collect();
                for k in 1..idx.len() - 1 {
                    tris.push([v[idx[0]], v[idx[k]], v[idx[k + 1]]]);
                }
            }
            _ => {}
        }
    }
    tris
}

fn triangles_as_positions(m: &MeshData) -> Vec<[Vec3; 3]> {
    m.triangles
        .iter()
        .map(|t| t.map(|i| m.positions[i as usize]))
        .collect()
}

// ---- PLY files that load -------------------------------------------------------------

#[test]
fn bunny_ply_counts() {
    // 16301 triangular faces; confidence and intensity are not normals.
    let m = load_counted("bunny.ply", 8171, 16301, None, None);
    assert_eq!(m.positions[0], Vec3::new(-0.036872, 0.127727, 0.00440925));
    assert_eq!(m.triangles[0], [1541, 2416, 1103]);
}

#[test]
fn suzanne_ply_has_normals_and_uvs() {
    // 468 quads and 32 triangles.
    let m = load_counted("suzanne.ply", 1966, 468 * 2 + 32, Some(1966), Some(1966));
    // First vertex line: 0.468750 1.510122 0.714372 0.664993 -0.200752 0.719363 0.890955 0.590063
    assert_eq!(
        m.uvs.as_ref().unwrap()[0],
        glam::Vec2::new(0.890955, 0.590063)
    );
    let n0 = m.normals.as_ref().unwrap()[0];
    assert!((n0 - Vec3::new(0.664993, -0.200752, 0.719363)).length() < 1e-5);
    // Face 0 is the quad `4 0 1 2 3`.
    assert_eq!(&m.triangles[..2], &[[0, 1, 2], [0, 2, 3]]);
}

#[test]
fn cube_blender_uv_ply() {
    // 6 quads.
    let m = load_counted("cube_blender_uv.ply", 24, 12, Some(24), Some(24));
    // Every triangle's shading normals agree with its winding (outward cube).
    let normals = m.normals.as_ref().unwrap();
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let g = (b - a).cross(c - a).normalize();
        for &i in t {
            assert!(g.dot(normals[i as usize]) > 0.99, "{t:?}");
        }
    }
}

#[test]
fn box_textured_ply_uses_s_t() {
    let m = load("BoxTextured.ply");
    assert_eq!(m.positions.len(), 24);
    assert_eq!(m.triangles.len(), 12);
    let uvs = m.uvs.as_ref().expect("s, t are UVs");
    assert_eq!(
        uvs[0],
        glam::Vec2::new(6.0, 1.0),
        "tiled UVs kept as in the file"
    );
    assert_eq!(m.normals.as_ref().map(Vec::len), Some(24));
    check_invariants("BoxTextured.ply", &m);
}

#[test]
fn fuze_ascii_ply_ignores_colours_and_face_texcoords() {
    // No UVs: its UVs are per-corner in the face element, not read.
    let m = load_counted("fuze_ascii.ply", 502, 1000, None, None);
    assert_eq!(m.positions[0], Vec3::new(0.002047, -0.002871, 0.004031));
    assert_eq!(m.triangles[0], [0, 5, 1]);
}

/// An independent parser (ply-rs-bw) agrees on positions and faces.
#[test]
fn ply_files_agree_with_ply_rs_bw() {
    use ply_rs_bw::parser::Parser;
    use ply_rs_bw::ply::{DefaultElement, Property};
    for name in [
        "bunny.ply",
        "suzanne.ply",
        "cube_blender_uv.ply",
        "BoxTextured.ply",
        "fuze_ascii.ply",
    ] {
        let m = load(name);
        let mut f = std::fs::File::open(model(name)).unwrap();
        let ply = Parser::<DefaultElement>::new().read_ply(&mut f).unwrap();
        let float = |p: &Property| match p {
            Property::Float(x) => *x,
            other => panic!("{other:?}"),
        };
        let vertices = &ply.payload["vertex"];
        assert_eq!(vertices.len(), m.positions.len(), "{name}");
        for (v, p) in vertices.iter().zip(&m.positions) {
            assert_eq!(
                Vec3::new(float(&v["x"]), float(&v["y"]), float(&v["z"])),
                *p,
                "{name}"
            );
        }
        let mut tris = Vec::new();
        for face in &ply.payload["face"] {
            let idx = face["vertex_indices"].to_u32_list().unwrap();
            for k in 1..idx.len() - 1 {
                tris.push([idx[0], idx[k], idx[k + 1]]);
            }
        }
        assert_eq!(tris, m.triangles, "{name}");
    }
}

// ---- OBJ files that load -------------------------------------------------------------

#[test]
fn fuze_obj_textured() {
    // 502 `v`, 664 `vt`, 502 `vn`: 664 distinct v/vt/vn triples, 1000 triangles. Its
    // normals are written with length 2π; they come out unit length.
    let m = load_counted("fuze.obj", 664, 1000, Some(664), Some(664));
    assert_reference_triangles("fuze.obj", &m);
}

#[test]
fn fandisk_obj() {
    let m = load_counted("fandisk.obj", 2877, 5750, Some(2877), None);
    assert_reference_triangles("fandisk.obj", &m);
}

#[test]
fn nancolor_obj_loads_because_colours_are_ignored() {
    // The NaNs are in the optional per-vertex colour columns, not in the positions.
    let m = load("nancolor.obj");
    assert_eq!(m.positions.len(), 8);
    assert_eq!(m.triangles.len(), 12);
    check_invariants("nancolor.obj", &m);
    assert!(
        m.positions.contains(&Vec3::new(0.5, 0.5, -0.5)),
        "the vertex with NaN colour"
    );
}

#[test]
fn polygonfaces_obj_fan_triangulates() {
    let m = load("polygonfaces.obj");
    assert_eq!(m.positions.len(), 5);
    assert_eq!(
        m.triangles,
        vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]],
        "one pentagon: 3 triangles"
    );
    assert_eq!(m.normals, None);
    check_invariants("polygonfaces.obj", &m);
}

#[test]
fn negative_indices_obj_matches_absolute_equivalent() {
    let m = load("negative_indices.obj");
    assert_eq!(m.triangles.len(), 12, "6 quads");
    assert_eq!(m.positions.len(), 24, "24 distinct v/vt/vn triples");
    assert!(m.normals.is_some() && m.uvs.is_some());
    check_invariants("negative_indices.obj", &m);

    // Rewrite every relative index as absolute and load that file too.
    let text = std::fs::read_to_string(model("negative_indices.obj")).unwrap();
    let (mut nv, mut nt, mut nn) = (0i64, 0i64, 0i64);
    let mut absolute = String::new();
    for line in text.lines() {
        match line.split_whitespace().next() {
            Some("v") => nv += 1,
            Some("vt") => nt += 1,
            Some("vn") => nn += 1,
            _ => {}
        }
        if let Some(face) = line.strip_prefix("f ") {
            let counts = [nv, nt, nn];
            let verts: Vec<String> = face
                .split_whitespace()
                .map(|c| {
                    c.split('/')
                        .zip(counts)
                        .map(|(i, n)| {
                            let i: i64 = i.parse().unwrap();
                            assert!(i < 0, "the file uses only relative indices");
                            (n + i + 1).to_string()
                        })
                        .collect::<Vec<_>>()
                        .join("/")
                })
                .collect();
            absolute.push_str(&format!("f {}\n", verts.join(" ")));
        } else {
            absolute.push_str(line);
            absolute.push('\n');
        }
    }
    assert!(absolute.contains("f 1/2/1 5/3/1 7/3/1 3/4/1"), "{absolute}");
    let dir = TempDir::new("negidx");
    let abs = load_mesh(&dir.write("absolute_indices.obj", absolute.as_bytes())).unwrap();
    assert_eq!(m, abs);
    assert_eq!(triangles_as_positions(&m), obj_reference_triangles(&text));
}

#[test]
fn missing_mtllib_is_not_an_error() {
    // polygonfaces.obj and notenoughindices.obj name a surface.mtl that does not exist;
    // fuze.obj names one that does. Neither matters.
    assert!(!model("surface.mtl").exists());
    load("polygonfaces.obj");
    load("fuze.obj");
}

// ---- files that must fail --------------------------------------------------------------

#[test]
fn notenoughindices_obj_names_line_9() {
    let e = load_err("notenoughindices.obj");
    let text = "notenoughindices.obj:9: face has 2 vertices, a face needs at least 3";
    assert_invalid!(e, DataProblem::TooFewFaceVertices { count: 2 }, text);
    assert!(e.to_string().ends_with(text), "{e}");
}

#[test]
fn empty_and_point_files_have_no_faces() {
    for (name, vertices) in [
        ("empty.obj", 0),
        ("empty.ply", 0),
        ("points_ascii.ply", 5),
        ("points_bin.ply", 5),
        ("emptyIO/obj_empty.obj", 0),
        ("emptyIO/obj_points.obj", 8),
        ("emptyIO/obj_wireframe.obj", 8),
        ("emptyIO/ply_empty_ascii.ply", 0),
        ("emptyIO/ply_empty_bin.ply", 0),
        ("emptyIO/ply_empty_header.ply", 0),
        ("emptyIO/ply_points_ascii.ply", 8),
        ("emptyIO/ply_points_bin.ply", 8),
    ] {
        let e = load_err(name);
        assert!(
            matches!(e, MeshError::NoFaces { vertices: v, .. } if v == vertices),
            "{name}: {e}"
        );
        assert!(e.to_string().contains("the mesh has no faces"), "{e}");
        assert!(e.to_string().ends_with("nothing to render"), "{e}");
    }
    let e = load_err("points_ascii.ply");
    assert!(
        e.to_string().ends_with("points_ascii.ply: the mesh has no faces (a point cloud or empty file; 5 vertices): nothing to render"),
        "{e}"
    );
}

#[test]
fn unsupported_extension_and_missing_file() {
    let e = load_err("fuze uv.jpg");
    assert!(matches!(e, MeshError::UnsupportedExtension { .. }), "{e}");
    let e = load_err("fuze.obj.mtl");
    assert!(matches!(e, MeshError::UnsupportedExtension { .. }), "{e}");
    let e = load_err("no_such_file.obj");
    assert!(matches!(e, MeshError::Io { .. }), "{e}");
    let e = load_err("no_such_file.ply");
    assert!(matches!(e, MeshError::Io { .. }), "{e}");
}

#[test]
fn extension_is_case_insensitive() {
    let dir = TempDir::new("case");
    let ply = dir.write(
        "CUBE.PLY",
        &std::fs::read(model("cube_blender_uv.ply")).unwrap(),
    );
    assert_eq!(load_mesh(&ply).unwrap(), load("cube_blender_uv.ply"));
    let obj = dir.write(
        "Poly.Obj",
        &std::fs::read(model("polygonfaces.obj")).unwrap(),
    );
    assert_eq!(load_mesh(&obj).unwrap(), load("polygonfaces.obj"));
}

/// Loads `bytes` written to a file `name` in a fresh folder.
fn load_written(name: &str, bytes: &[u8]) -> Result<MeshData, MeshError> {
    load_mesh(&TempDir::new("written").write(name, bytes))
}

#[test]
fn nan_position_obj_names_the_line() {
    let e = load_written(
        "nanpos.obj",
        b"# a triangle\nv 0 0 0\nv 1 0 0\nv 0 NaN 0\nf 1 2 3\n",
    )
    .unwrap_err();
    assert_invalid!(
        e,
        DataProblem::NonFinite { .. },
        "nanpos.obj:4: non-finite position"
    );
}

#[test]
fn out_of_range_obj_index_names_the_line() {
    let e = load_written(
        "range.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 3\nf 1 2 99\n",
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .ends_with("range.obj:6: face index 99 out of range (file has 3 vertices)"),
        "{e}"
    );
}

#[test]
fn degenerate_only_mesh_is_an_error() {
    let e = load_written("line.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n").unwrap_err();
    assert_invalid!(e, DataProblem::DegenerateOnly { triangles: 2 }, "line.obj");
}

// ---- binary PLY written here -------------------------------------------------------------

const TETRA_POSITIONS: [[f32; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]];
const TETRA_FACES: [[i32; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

/// The same tetrahedron as `ascii`, `binary_little_endian` or `binary_big_endian`, with an
/// ignored colour and a quad-free face list of `uchar` counts and `uint` indices.
fn tetra_ply(format: &str) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment tetrahedron\nelement vertex 4\n\
         property float x\nproperty float y\nproperty float z\nproperty uchar red\n\
         element face 4\nproperty list uchar uint vertex_indices\nend_header\n"
    )
    .into_bytes();
    let big = format == "binary_big_endian";
    let f32b = |x: f32| {
        if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    let u32b = |x: u32| {
        if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    for p in TETRA_POSITIONS {
        if format == "ascii" {
            out.extend_from_slice(format!("{} {} {} 255\n", p[0], p[1], p[2]).as_bytes());
        } else {
            for c in p {
                out.extend_from_slice(&f32b(c));
            }
            out.push(255);
        }
    }
    for f in TETRA_FACES {
        if format == "ascii" {
            out.extend_from_slice(format!("3 {} {} {}\n", f[0], f[1], f[2]).as_bytes());
        } else {
            out.push(3);
            for i in f {
                out.extend_from_slice(&u32b(i as u32));
            }
        }
    }
    out
}

#[test]
fn tetrahedron_ascii_le_be_load_identically() {
    let dir = TempDir::new("tetra");
    let meshes: Vec<MeshData> = ["ascii", "binary_little_endian", "binary_big_endian"]
        .iter()
        .map(|f| load_mesh(&dir.write(&format!("tetra_{f}.ply"), &tetra_ply(f))).unwrap())
        .collect();
    assert_eq!(
        meshes[0].positions,
        TETRA_POSITIONS.map(Vec3::from).to_vec()
    );
    assert_eq!(
        meshes[0].triangles,
        TETRA_FACES.map(|f| f.map(|i| i as u32)).to_vec()
    );
    assert_eq!(meshes[0], meshes[1], "ascii vs little endian");
    assert_eq!(meshes[0], meshes[2], "ascii vs big endian");
    // The two binary files really differ byte for byte.
    assert_ne!(
        tetra_ply("binary_little_endian"),
        tetra_ply("binary_big_endian")
    );
}

#[test]
fn truncated_binary_ply_is_an_error() {
    let dir = TempDir::new("truncated");
    for format in ["binary_little_endian", "binary_big_endian"] {
        let full = tetra_ply(format);
        for cut in [1, 3, 13, 30, full.len() / 2] {
            let name = format!("cut{cut}_{format}.ply");
            let path = dir.write(&name, &full[..full.len() - cut]);
            let e = load_mesh(&path).unwrap_err();
            assert!(
                matches!(
                    e,
                    MeshError::Parse { .. }
                        | MeshError::InvalidData {
                            problem: DataProblem::CountExceedsFile { .. },
                            ..
                        }
                ),
                "{name}: {e}"
            );
            assert!(e.to_string().contains(&name), "{e}");
        }
        // Cut inside the last face: the reader runs out and says where.
        let path = dir.write("lastface.ply", &full[..full.len() - 2]);
        let e = load_mesh(&path).unwrap_err();
        assert!(e.to_string().contains("lastface.ply: face 3 (byte"), "{e}");
        assert!(e.to_string().contains("unexpected end of file"), "{e}");
    }
}

#[test]
fn lying_header_count_is_an_error_not_an_allocation() {
    let dir = TempDir::new("lying");
    let bytes = String::from_utf8_lossy(&tetra_ply("ascii"))
        .replace("element vertex 4", "element vertex 4000000000")
        .into_bytes();
    let path = dir.write("lying_ascii.ply", &bytes);
    let e = load_mesh(&path).unwrap_err();
    assert_invalid!(
        e,
        DataProblem::CountExceedsFile { .. },
        "lying_ascii.ply:4: the header declares 4000000000 `vertex` elements"
    );

    let mut bytes = tetra_ply("binary_little_endian");
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let at = text.find("element face 4").unwrap();
    bytes.splice(
        at..at + "element face 4".len(),
        b"element face 4294967295".iter().copied(),
    );
    let path = dir.write("lying_bin.ply", &bytes);
    assert!(
        bytes.len() < 400,
        "a few hundred bytes claiming 4 billion faces"
    );
    let e = load_mesh(&path).unwrap_err();
    assert_invalid!(e, DataProblem::CountExceedsFile { .. }, "lying_bin.ply:9:");
}
