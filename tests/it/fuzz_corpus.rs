//! Replays every committed fuzz input (`fuzz/corpus/<target>/*` and
//! `fuzz/regressions/<target>/*`) through the same `distray::fuzzing` functions that the
//! cargo-fuzz targets call, so CI exercises them without cargo-fuzz or a nightly toolchain.
//! A panic in a target fails the test, naming the input.
//!
//! `cargo test --features fuzzing --test it -- --ignored fuzz_corpus::write_protocol_seeds` regenerates the
//! protocol seeds (one encoded message of each kind) in `fuzz/corpus/{frame,message}/`, and
//! the chunk streams of `fuzz/corpus/receive/`.
use distray::dist::frame::write_message;
use distray::dist::protocol::{
    Fetch, FileChunk, FileHash, Load, Loaded, Message, Task, TaskStats, Traced,
};
use distray::fuzzing::TARGETS;
use distray::render::{Rect, Settings};
use distray::scene::desc::IntegratorKind;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

/// The files of `dir`, sorted; none if it does not exist.
fn files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = entries
        .map(|e| e.expect("read_dir entry").path())
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| n != "README.md"))
        .collect();
    out.sort();
    out
}

#[test]
fn every_corpus_and_regression_input_runs_without_panicking() {
    let mut failures = Vec::new();
    let mut total = 0;
    for &(name, target) in TARGETS {
        let corpus = files(&fuzz_dir().join("corpus").join(name));
        assert!(
            !corpus.is_empty(),
            "fuzz/corpus/{name}/ is empty or missing: every target needs a committed corpus"
        );
        let regressions = files(&fuzz_dir().join("regressions").join(name));
        for path in corpus.iter().chain(&regressions) {
            let data = std::fs::read(path).expect("read a corpus file");
            total += 1;
            if let Err(panic) = catch_unwind(AssertUnwindSafe(|| target(&data))) {
                let msg = panic
                    .downcast_ref::<String>()
                    .map(String::as_str)
                    .or_else(|| panic.downcast_ref::<&str>().copied())
                    .unwrap_or("(no message)");
                failures.push(format!("{name}: {}: {msg}", path.display()));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {total} inputs panicked:\n{}",
        failures.len(),
        failures.join("\n")
    );
    eprintln!("replayed {total} fuzz inputs");
}

#[test]
fn every_target_has_a_cargo_fuzz_binary() {
    let manifest = std::fs::read_to_string(fuzz_dir().join("Cargo.toml")).unwrap();
    for &(name, _) in TARGETS {
        let src = fuzz_dir().join("fuzz_targets").join(format!("{name}.rs"));
        let text =
            std::fs::read_to_string(&src).unwrap_or_else(|e| panic!("{}: {e}", src.display()));
        assert!(
            text.contains(&format!("distray::fuzzing::{name}(")),
            "{}",
            src.display()
        );
        assert!(
            manifest.contains(&format!("name = \"{name}\"")),
            "fuzz/Cargo.toml has no [[bin]] {name}"
        );
    }
}

/// The in-memory entry points that the targets use behave as the file loaders do.
#[test]
fn in_memory_loads_match_the_file_loaders() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let models = root.join("tests/data/models");
    let mut n = 0;
    for entry in std::fs::read_dir(&models).unwrap() {
        let path = entry.unwrap().path();
        if !matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("obj" | "ply")
        ) {
            continue;
        }
        let bytes = std::fs::read(&path).unwrap();
        let from_file = distray::mesh::load_mesh(&path).map_err(|e| e.to_string());
        let from_bytes = distray::mesh::load_mesh_bytes(&path, &bytes).map_err(|e| e.to_string());
        assert_eq!(from_file, from_bytes, "{}", path.display());
        n += 1;
    }
    assert!(n >= 10, "{n} mesh files");
    let scene = root.join("scenes/analytic/sphere_light.toml");
    let camera = root.join("cameras/analytic/sphere_light.toml");
    let from_file = distray::scene::load_scene(&scene, Some(&camera)).unwrap();
    let from_str = distray::scene::build::load_scene_str(
        &scene,
        &std::fs::read_to_string(&scene).unwrap(),
        &camera,
        &std::fs::read_to_string(&camera).unwrap(),
    )
    .unwrap();
    assert_eq!(from_file.files, from_str.files);
    assert_eq!(from_file.origin, from_str.origin);
    assert_eq!(
        format!("{:?}", from_file.camera),
        format!("{:?}", from_str.camera)
    );
    assert_eq!(from_file.warnings, from_str.warnings);
}

/// One message of each kind, as the protocol's own tests build them.
fn one_of_each() -> Vec<(&'static str, Message)> {
    let rect = Rect {
        x: 8,
        y: 16,
        w: 3,
        h: 2,
    };
    vec![
        (
            "load",
            Message::Load(Box::new(Load {
                scene: "scenes/cornell.toml".into(),
                camera: "cameras/cornell.toml".into(),
                camera_node: String::new(),
                settings: Settings {
                    width: 64,
                    height: 48,
                    spp: 9,
                    integrator: IntegratorKind::Path,
                    max_depth: 6,
                    seed: 0xdead_beef,
                },
                files: vec![
                    FileHash {
                        path: "scenes/cornell.toml".into(),
                        sha256: [7; 32],
                    },
                    FileHash {
                        path: "cameras/cornell.toml".into(),
                        sha256: [1; 32],
                    },
                ],
            })),
        ),
        (
            "trace",
            Message::Trace(Task {
                id: 42,
                rect,
                samples: 0..16,
            }),
        ),
        ("quit", Message::Quit),
        (
            "loaded",
            Message::Loaded(Loaded {
                threads: 8,
                host: "node17".into(),
            }),
        ),
        (
            "traced",
            Message::Traced(Box::new(Traced {
                task: Task {
                    id: 42,
                    rect,
                    samples: 0..16,
                },
                sum: (0..6).map(|i| [i as f32, 0.5, -0.0]).collect(),
                sum_sq: (0..6).map(|i| [1e-30, i as f32 * 3.0, f32::NAN]).collect(),
                stats: TaskStats {
                    rays: 1234,
                    busy_seconds: 0.25,
                    nan_samples: 1,
                },
            })),
        ),
        (
            "failed",
            Message::Failed {
                reason: "scenes/cornell.toml: content differs".into(),
            },
        ),
        (
            "fetch",
            Message::Fetch(Fetch {
                max_chunk: 1 << 20,
                files: vec![0, 3, 4],
            }),
        ),
        ("file-chunk", chunk(3, 4096, 4101, b"tail\n")),
        (
            "chunk-ack",
            Message::ChunkAck {
                index: 3,
                offset: 4096,
            },
        ),
    ]
}

fn chunk(index: u32, offset: u64, total: u64, bytes: &[u8]) -> Message {
    Message::FileChunk(FileChunk {
        index,
        offset,
        total,
        bytes: bytes.to_vec(),
    })
}

/// Streams of chunks for the `receive` target: its files whole in chunks of up to 16 bytes,
/// and the same with a fault (a byte changed, a file cut short, a chunk out of order).
fn receive_seeds() -> Vec<(&'static str, Vec<Message>)> {
    let mut whole = Vec::new();
    for (index, bytes) in distray::fuzzing::RECEIVED {
        let total = bytes.len() as u64;
        if bytes.is_empty() {
            whole.push(chunk(index, 0, 0, b""));
        }
        for (i, part) in bytes.chunks(16).enumerate() {
            whole.push(chunk(index, 16 * i as u64, total, part));
        }
    }
    let mut flipped = whole.clone();
    if let Message::FileChunk(c) = &mut flipped[1] {
        c.bytes[0] ^= 1;
    }
    let mut cut = whole.clone();
    cut.remove(1);
    let mut swapped = whole.clone();
    swapped.swap(0, 1);
    vec![
        ("whole", whole),
        ("flipped", flipped),
        ("cut", cut),
        ("swapped", swapped),
    ]
}

#[test]
#[ignore = "writes the protocol seed files; run by hand"]
fn write_protocol_seeds() {
    let dir = |t: &str| {
        let d = fuzz_dir().join("corpus").join(t);
        std::fs::create_dir_all(&d).unwrap();
        d
    };
    let (message, frame) = (dir("message"), dir("frame"));
    let mut stream = Vec::new();
    for (name, msg) in one_of_each() {
        std::fs::write(message.join(format!("seed-{name}")), msg.encode()).unwrap();
        let mut one = Vec::new();
        write_message(&mut one, &msg).unwrap();
        std::fs::write(frame.join(format!("seed-{name}")), &one).unwrap();
        stream.extend_from_slice(&one);
    }
    std::fs::write(frame.join("seed-all-kinds"), &stream).unwrap();
    // A prefix over the limit, and a frame cut short.
    std::fs::write(frame.join("seed-oversized"), u32::MAX.to_be_bytes()).unwrap();
    std::fs::write(frame.join("seed-truncated"), &stream[..stream.len() - 5]).unwrap();
    let receive = dir("receive");
    for (name, msgs) in receive_seeds() {
        let mut stream = Vec::new();
        for m in &msgs {
            write_message(&mut stream, m).unwrap();
        }
        std::fs::write(receive.join(format!("seed-{name}")), &stream).unwrap();
    }
}
