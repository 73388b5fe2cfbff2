//! Fuzz targets: one function per `cargo fuzz` target in `fuzz/fuzz_targets/`, also replayed
//! over the committed corpora by `tests/it/fuzz_corpus.rs`, so CI runs them without cargo-fuzz.
//! Test code, not the product: compiled only with the cargo feature `fuzzing`.
//!
//! Each takes any bytes and must never panic: errors are the expected outcome and are
//! discarded. A failed `assert!` here is a real bug (a broken round trip or a violated
//! documented invariant), as is any panic, timeout or runaway allocation in the code under
//! test.
//!
//! To add a target `NAME`: a `pub fn NAME(data: &[u8])` here and in [`TARGETS`], a
//! `fuzz/fuzz_targets/NAME.rs` calling it plus a `[[bin]]` in `fuzz/Cargo.toml` (copy
//! `frame`'s), and seed files in `fuzz/corpus/NAME/`.
use crate::dist::frame;
use crate::dist::protocol::Message;
use crate::geometry::Mesh;
use crate::mesh::{MeshData, load_mesh_bytes};
use crate::scene::Camera;
use crate::scene::build::load_scene_str;
use crate::scene::desc::{CameraFile, SceneDesc};
use crate::scene::parse::{Parsed, parse_str};
use glam::{Vec2, Vec3A};
use std::path::Path;

/// A target: any bytes in, nothing out; it panics only on a bug.
pub type Target = fn(&[u8]);

/// Every target by name, for the corpus replay test.
pub const TARGETS: &[(&str, Target)] = &[
    ("frame", frame),
    ("message", message),
    ("scene_toml", scene_toml),
    ("camera_toml", camera_toml),
    ("ply", ply),
    ("obj", obj),
    ("handshake", handshake),
    ("gltf", gltf),
    ("receive", receive),
];

/// Frame limit for the `frame` target: small, so oversized prefixes are exercised too.
const FRAME_LIMIT: usize = 1 << 20;

/// A folder that does not exist: files that a fuzzed scene names relative to it are missing.
const FAKE_DIR: &str = "/nonexistent/distray-fuzz";

/// Reads frames from `data` until the first error (the end of the data included).
pub fn frame(data: &[u8]) {
    let mut r = data;
    while let Ok((msg, len)) = frame::read_message(&mut r, FRAME_LIMIT) {
        assert_eq!(len, msg.encoded_len() + 4, "frame length of {msg:?}");
    }
}

/// Decodes one payload; a decoded message must re-encode to the same bytes (the encoding is
/// canonical) and decode again to an equal message.
pub fn message(data: &[u8]) {
    let Ok(msg) = Message::decode(data) else {
        return;
    };
    let bytes = msg.encode();
    assert_eq!(bytes.len(), msg.encoded_len(), "encoded_len of {msg:?}");
    assert_eq!(bytes, data, "re-encoding {msg:?}");
    let again = Message::decode(&bytes).expect("a re-encoded message decodes");
    // Compare encodings, not messages: NaN pixel sums are not equal to themselves.
    assert_eq!(again.encode(), bytes, "round trip of {msg:?}");
}

/// The files the `receive` target's worker asks for: (index in `Load`, contents).
pub const RECEIVED: [(u32, &[u8]); 3] = [
    (1, b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
    (4, b""),
    (9, b"x"),
];

/// Most bytes the `receive` target's worker may store.
const RECEIVE_BUDGET: u64 = 64;

/// Feeds the frames of `data` to a worker's chunk checker as a server's answers to a fetch of
/// [`RECEIVED`], in chunks of at most 16 bytes. Beyond never panicking: no more than the
/// budget is taken, a chunk is taken only where the file's bytes so far left off, and a file
/// is complete only with exactly its bytes.
pub fn receive(data: &[u8]) {
    use crate::dist::receive::{Receiving, Wanted};
    use sha2::{Digest, Sha256};
    let wanted = RECEIVED
        .iter()
        .map(|&(index, bytes)| Wanted {
            index,
            path: format!("f{index}"),
            sha256: Sha256::digest(bytes).into(),
        })
        .collect();
    let mut rx = Receiving::new(wanted, 16, RECEIVE_BUDGET);
    let mut r = data;
    let (mut file, mut bytes) = (0, Vec::new());
    while let Ok((msg, _)) = frame::read_message(&mut r, FRAME_LIMIT) {
        let Message::FileChunk(c) = msg else {
            continue;
        };
        let Ok(taken) = rx.on_chunk(&c) else {
            return;
        };
        assert_eq!((c.index, c.offset), (RECEIVED[file].0, bytes.len() as u64));
        bytes.extend_from_slice(&c.bytes);
        assert!(rx.received().0 <= RECEIVE_BUDGET, "past the budget");
        if taken.last {
            assert_eq!(
                bytes, RECEIVED[file].1,
                "file {file} completed with other bytes"
            );
            file += 1;
            bytes.clear();
        }
    }
}

/// The camera that `scene_toml` pairs every fuzzed scene with.
const CAMERA: &str = "position = [0, 1, 5]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\nfov = 40\n";

/// The scene that `camera_toml` pairs every fuzzed camera with.
const SCENE: &str = "[materials.m]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n\n\
    [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"m\"\n\n\
    [[lights]]\ntype = \"point\"\nposition = [0, 4, 0]\nintensity = [10, 10, 10]\n";

/// Parses a scene, and builds the render scene from it when it names no absolute path (the
/// fuzzer must not read the machine's files); every file it names relative to the made-up
/// folder is missing, which must be an error.
pub fn scene_toml(data: &[u8]) {
    let Some(parsed) = parse_fuzzed::<SceneDesc>(data, "scene.toml") else {
        return;
    };
    if names_absolute_path(&parsed.desc) {
        return;
    }
    let camera = Path::new(FAKE_DIR).join("camera.toml");
    if let Ok(loaded) = load_scene_str(&parsed.path, &parsed.text, &camera, CAMERA) {
        let (w, h) = (
            loaded.defaults.width.unwrap_or(64),
            loaded.defaults.height.unwrap_or(48),
        );
        if let Ok(cam) = Camera::new(&loaded.camera, w.clamp(1, 1 << 16), h.clamp(1, 1 << 16)) {
            trace_one(&loaded.scene, &cam);
        }
    }
}

/// Parses a camera, builds cameras for a few image sizes and loads a small scene with it.
pub fn camera_toml(data: &[u8]) {
    let Some(parsed) = parse_fuzzed::<CameraFile>(data, "camera.toml") else {
        return;
    };
    for (w, h) in [(64, 48), (1, 1), (1, 4096), (4096, 1)] {
        if let Ok(cam) = Camera::new(&parsed.desc.to_desc(), w, h) {
            let _ = cam.direction(Vec2::new(w as f32 * 0.5, h as f32 * 0.5));
        }
    }
    let scene = Path::new(FAKE_DIR).join("scene.toml");
    if let Ok(loaded) = load_scene_str(&scene, SCENE, &parsed.path, &parsed.text)
        && let Ok(cam) = Camera::new(&loaded.camera, 64, 48)
    {
        trace_one(&loaded.scene, &cam);
    }
}

/// `data` as the file `name` of the made-up folder, parsed; `None` if it is not UTF-8 or does
/// not parse.
fn parse_fuzzed<T: serde::de::DeserializeOwned>(data: &[u8], name: &str) -> Option<Parsed<T>> {
    let text = std::str::from_utf8(data).ok()?;
    parse_str(&Path::new(FAKE_DIR).join(name), text.to_string()).ok()
}

/// Loads a PLY file from memory, checks the loader's guarantees and builds its BVH.
pub fn ply(data: &[u8]) {
    mesh_target("fuzz.ply", data);
}

/// Loads an OBJ file from memory (its `mtllib` is recorded, never read), checks the
/// loader's guarantees and builds its BVH.
pub fn obj(data: &[u8]) {
    mesh_target("fuzz.obj", data);
}

/// Reads a glTF file (`.gltf` JSON or `.glb`) from memory (files it names are missing), checks
/// each mesh group as the mesh targets do and builds its BVH.
pub fn gltf(data: &[u8]) {
    let path = Path::new(FAKE_DIR).join("fuzz.glb");
    let Ok(scene) = crate::gltf::load_bytes(&path, data, None) else {
        return;
    };
    for (m, placed) in &scene.placements {
        assert!(*m < scene.meshes.len() && placed.world.is_finite());
    }
    for group in scene.meshes.into_iter().flatten().flatten() {
        let parts = group
            .data
            .parts
            .as_deref()
            .expect("glTF groups name their materials");
        assert_eq!(parts.of_triangle.len(), group.data.triangles.len());
        assert!(
            parts
                .of_triangle
                .iter()
                .all(|&p| (p as usize) < group.materials.len())
        );
        assert!(group.materials.iter().all(|&m| m < scene.materials.len()));
        check_mesh(&group.data);
        if BUILD_BVH {
            let _ = Mesh::new(group.data);
        }
    }
}

fn mesh_target(name: &str, data: &[u8]) {
    let path = Path::new(FAKE_DIR).join(name);
    let Ok(mesh) = load_mesh_bytes(&path, data) else {
        return;
    };
    check_mesh(&mesh);
    if BUILD_BVH {
        let Ok(mesh) = Mesh::new(mesh) else {
            return;
        };
        let _ = mesh.intersect(Vec3A::new(0.0, 0.0, -10.0), Vec3A::Z, f32::INFINITY);
        let _ = mesh.occluded(Vec3A::new(0.1, 0.2, 10.0), -Vec3A::Z, f32::INFINITY);
    }
}

/// Whether the mesh targets build the BVH: under cargo-fuzz (whose profile turns obvhs's debug
/// assertions off) and in release builds, not in debug builds, where obvhs's debug-only
/// validation refuses trees deeper than its own traversal stack (32) that distray's traversal
/// handles (see fuzz/Cargo.toml).
const BUILD_BVH: bool = cfg!(any(fuzzing, not(debug_assertions)));

/// The guarantees of a successful load, as the `mesh` module documents them.
fn check_mesh(mesh: &MeshData) {
    let n = mesh.positions.len();
    assert!(!mesh.triangles.is_empty(), "no triangles");
    assert!(u32::try_from(n).is_ok(), "{n} positions");
    for t in &mesh.triangles {
        assert!(
            t.iter().all(|&i| (i as usize) < n),
            "index out of range: {t:?} of {n}"
        );
    }
    assert!(
        mesh.triangles.iter().any(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
            (b - a).cross(c - a).length_squared() > 0.0
        }),
        "only zero-area triangles"
    );
    assert!(
        mesh.positions
            .iter()
            .all(|p| p.is_finite() && p.abs().max_element() <= crate::mesh::MAX_COORDINATE),
        "non-finite or huge position"
    );
    if let Some(normals) = &mesh.normals {
        assert_eq!(normals.len(), n, "normal count");
        for v in normals {
            let len = v.as_dvec3().length();
            assert!(
                v.is_finite() && (len == 0.0 || (len - 1.0).abs() < 1e-5),
                "normal {v:?} of length {len}"
            );
        }
    }
    if let Some(uvs) = &mesh.uvs {
        assert_eq!(uvs.len(), n, "UV count");
        assert!(uvs.iter().all(|t| t.is_finite()), "non-finite UV");
    }
    if let Some(parts) = &mesh.parts {
        assert_eq!(
            parts.of_triangle.len(),
            mesh.triangles.len(),
            "parts per triangle"
        );
    }
}

/// Whether the scene names a file by an absolute path (or the camera file at all: it is
/// ignored here, the fixed camera is used).
fn names_absolute_path(desc: &SceneDesc) -> bool {
    let abs = |p: &str| Path::new(p).has_root() || p.starts_with('~');
    desc.meshes.values().any(|m| abs(&m.get_ref().file))
        || desc
            .textures
            .values()
            .any(|t| t.get_ref().file.as_deref().is_some_and(abs))
        || desc
            .objects
            .iter()
            .any(|o| o.get_ref().file.as_deref().is_some_and(abs))
}

/// Traces the centre pixel's ray through the scene.
fn trace_one(scene: &crate::scene::Scene, cam: &Camera) {
    let d = cam.direction(Vec2::new(0.5, 0.5));
    let ray = crate::geometry::Ray::new(cam.position, d, f32::INFINITY);
    if let Some(hit) = scene.intersect(&ray) {
        let _ = scene.material_at(&hit);
    }
    let _ = scene.occluded(&ray);
}

/// The token both sides of the `handshake` target hold.
const FUZZ_TOKEN: &[u8] = b"fuzz-token-0123456789abcdef";

/// Drives both sides of the TCP handshake with fuzzed bytes: the server checking a worker's
/// reply, and a worker reading a server's hello and then its answer. Beyond never panicking,
/// neither side may accept anything but the one correct message: a reply is accepted only if
/// it is the reply an honest worker with that nonce would send, and an answer only if it is
/// the honest server's.
pub fn handshake(data: &[u8]) {
    use crate::dist::handshake::{ServerHandshake, WorkerHandshake};
    use crate::dist::token::Token;
    let token = Token::new(FUZZ_TOKEN.to_vec(), "fuzz").expect("a valid token");
    for server_token in [Some(&token), None] {
        let (server, hello) = ServerHandshake::with_nonce(server_token, [7; 32]);
        if let Ok(accept) = server.on_reply(data) {
            // Only an honest reply: rebuild it from the nonce the data carries.
            let nonce: [u8; 32] = data[7..39].try_into().expect("a reply's length");
            let (worker, honest) =
                WorkerHandshake::on_hello_with_nonce(server_token, &hello, nonce)
                    .expect("the server's own hello");
            // Byte 6 (whether the worker has a token) only words the refusals.
            assert!(
                honest[..6] == data[..6] && honest[7..] == data[7..],
                "the server accepted a forged reply"
            );
            worker
                .on_answer(&accept)
                .expect("the honest worker accepts");
        }
        // The worker's side: the data as a hello, then as the answer to its reply.
        if let Ok((worker, _reply)) =
            WorkerHandshake::on_hello_with_nonce(server_token, data, [9; 32])
            && worker.on_answer(data).is_ok()
        {
            panic!("a worker accepted its server's hello as the server's proof");
        }
        let (worker, _) = WorkerHandshake::on_hello_with_nonce(server_token, &hello, [9; 32])
            .expect("the server's own hello");
        let _ = worker.on_answer(data);
    }
}
