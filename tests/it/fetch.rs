//! TCP workers without the scene's files: they fetch what they lack from the server, keep it
//! in their cache by hash, reuse it, fetch a damaged entry again, take the server's version
//! of a file that differs, and refuse a hostile server's chunks and paths with a clear error.
use crate::common;
use common::*;
use distray::dist::frame::{read_frame, read_message, write_frame, write_message};
use distray::dist::handshake::{MAX_HANDSHAKE_FRAME, ServerHandshake};
use distray::dist::protocol::{FileChunk, FileHash, Load, Message};
use distray::render::Settings;
use distray::scene::desc::IntegratorKind;
use sha2::{Digest, Sha256};
use std::net::{TcpListener, TcpStream};
use std::path::Path;

const TEXTURED: &str = "scenes/dist_texture_test.toml";
const GLTF: &str = "scenes/cornell.gltf";
const SMALL: [&str; 4] = ["--size", "48x36", "--spp", "2"];

/// One TCP render of `scene` (from the repository) by one worker started in `dir` with
/// `--cache cache` and `extra` flags. Returns the worker's stderr and the server's stats.
fn fetch_render(
    scene: &str,
    out: &Path,
    dir: &Path,
    cache: &Path,
    extra: &[&str],
) -> (String, serde_json::Value) {
    let stats = out.with_extension("json");
    let mut args = SMALL.to_vec();
    args.extend([
        "-o",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ]);
    let server = Server::start(Path::new(ROOT), scene, &args);
    let mut flags = vec!["--threads", "2", "--cache", cache.to_str().unwrap()];
    flags.extend(extra);
    let (ok, err) = finish(server.worker(dir, &flags));
    let (served, log) = server.wait();
    assert!(ok && served, "{scene}: worker: {err}\nserver: {log}");
    let json = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    (err, json)
}

/// The worker's summary line: (fetched, from the cache, local) and the chunks received.
fn summary(err: &str) -> (u64, u64, u64, u64) {
    let line = err
        .lines()
        .find(|l| l.contains(" fetched from "))
        .unwrap_or_else(|| panic!("no summary line: {err}"));
    let num = |after: &str| -> u64 {
        let at = line
            .find(after)
            .unwrap_or_else(|| panic!("{after}: {line}"))
            + after.len();
        let digits: String = line[at..]
            .chars()
            .take_while(char::is_ascii_digit)
            .collect();
        digits.parse().unwrap_or_else(|_| panic!("{after}: {line}"))
    };
    let before = |word: &str| -> u64 {
        let at = line.find(word).unwrap_or_else(|| panic!("{word}: {line}"));
        let head = line[..at].trim_end();
        let digits: String = head
            .chars()
            .rev()
            .take_while(char::is_ascii_digit)
            .collect();
        digits.chars().rev().collect::<String>().parse().unwrap()
    };
    (
        before(" fetched from "),
        before(" from the cache "),
        before(" local"),
        num("bytes in "),
    )
}

fn local_render(scene: &str, out: &Path) {
    cli_render(scene, out, &SMALL);
}

fn entries(cache: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(cache)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// A worker in an empty folder renders the OBJ/MTL/PNG/PLY scene and the glTF scene to the
/// local bytes, fetching every file (in many chunks under a small `--max-frame`) and writing
/// nothing but its cache; a second render fetches nothing and gives the same bytes.
#[test]
fn a_worker_in_an_empty_folder_fetches_the_scene_then_reuses_its_cache() {
    let d = TempDir::new("fetch-empty");
    let (empty, cache) = (d.path("empty"), d.path("cache"));
    std::fs::create_dir(&empty).unwrap();
    for (scene, files, frame) in [(TEXTURED, 7, "65536"), (GLTF, 2, "67108864")] {
        let name = Path::new(scene).file_stem().unwrap().to_str().unwrap();
        let want = d.path(&format!("{name}-local.png"));
        local_render(scene, &want);
        let first = d.path(&format!("{name}-first.png"));
        let (err, json) = fetch_render(scene, &first, &empty, &cache, &["--max-frame", frame]);
        assert!(
            read(&first) == read(&want),
            "{scene}: the fetched render differs"
        );
        let (fetched, cached, local, chunks) = summary(&err);
        assert_eq!((fetched, cached, local), (files, 0, 0), "{err}");
        assert_eq!(json["files_sent"], files, "{json}");
        let bytes = json["file_bytes_sent"].as_u64().unwrap();
        if scene == TEXTURED {
            // 1.16 MB in chunks of under 64 KiB.
            assert!(bytes > 1_000_000 && chunks > bytes / 65536, "{err}");
        }
        assert!(
            std::fs::read_dir(&empty).unwrap().next().is_none(),
            "the worker wrote into its folder"
        );
        let second = d.path(&format!("{name}-second.png"));
        let (err, json) = fetch_render(scene, &second, &empty, &cache, &[]);
        assert!(
            read(&second) == read(&want),
            "{scene}: the cached render differs"
        );
        assert_eq!(summary(&err), (0, files, 0, 0), "{err}");
        assert_eq!(json["files_sent"], 0, "{json}");
        assert_eq!(json["file_bytes_sent"], 0, "{json}");
    }
    // One entry per file, named by its hash.
    let names = entries(&cache);
    assert_eq!(names.len(), 9, "{names:?}");
    let bunny = read(&Path::new(ROOT).join("scenes/assets/seed/bunny.ply"));
    assert!(names.contains(&hex(&Sha256::digest(&bunny).into())));
}

fn hex(d: &[u8; 32]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// A cache entry damaged on disk is found by its hash, removed and fetched again.
#[test]
fn a_damaged_cache_entry_is_fetched_again() {
    let d = TempDir::new("fetch-damaged");
    let (empty, cache) = (d.path("empty"), d.path("cache"));
    std::fs::create_dir(&empty).unwrap();
    let want = d.path("local.png");
    local_render(TEXTURED, &want);
    fetch_render(TEXTURED, &d.path("first.png"), &empty, &cache, &[]);
    let tiles = read(&Path::new(ROOT).join("scenes/assets/seed/tiles.png"));
    let entry = cache.join(hex(&Sha256::digest(&tiles).into()));
    let mut bytes = read(&entry);
    bytes[1000] ^= 0x40;
    std::fs::write(&entry, &bytes).unwrap();
    let out = d.path("again.png");
    let (err, json) = fetch_render(TEXTURED, &out, &empty, &cache, &[]);
    assert!(read(&out) == read(&want), "the render differs");
    assert_eq!(summary(&err), (1, 6, 0, 1), "{err}");
    assert!(err.contains("1 damaged there, fetched again"), "{err}");
    assert!(
        err.contains("scenes/assets/seed/tiles.png") && err.contains("is damaged"),
        "{err}"
    );
    assert_eq!(json["file_bytes_sent"], tiles.len(), "{json}");
    assert!(read(&entry) == tiles, "the entry was not repaired");
}

/// A worker whose copy of a mesh differs from the server's renders with the server's, which
/// lands in its cache; its own file is left alone. With `--no-fetch` it is refused instead.
#[test]
fn a_worker_whose_copy_differs_gets_the_servers_version() {
    let d = TempDir::new("fetch-differs");
    let (mine, cache) = (d.path("mine"), d.path("cache"));
    for sub in ["scenes/assets/cornell", "cameras"] {
        std::fs::create_dir_all(mine.join(sub)).unwrap();
    }
    for f in ["scenes/cornell.toml", "cameras/cornell.toml"] {
        std::fs::copy(Path::new(ROOT).join(f), mine.join(f)).unwrap();
    }
    for e in std::fs::read_dir(Path::new(ROOT).join("scenes/assets/cornell")).unwrap() {
        let e = e.unwrap();
        let to = mine.join("scenes/assets/cornell").join(e.file_name());
        std::fs::copy(e.path(), to).unwrap();
    }
    // Another box: moved by 0.2 along x, so a render with it differs.
    let mesh = mine.join("scenes/assets/cornell/large-box.obj");
    let text = std::fs::read_to_string(&mesh).unwrap();
    let edited: String = text
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(xyz) => {
                let v: Vec<f64> = xyz.split_whitespace().map(|c| c.parse().unwrap()).collect();
                format!("v {} {} {}\n", v[0] + 0.2, v[1], v[2])
            }
            None => format!("{l}\n"),
        })
        .collect();
    std::fs::write(&mesh, &edited).unwrap();
    let scene = "scenes/cornell.toml";
    let want = d.path("local.png");
    local_render(scene, &want);
    // The edit shows: rendered locally from `mine`, the image differs.
    let theirs = d.path("mine.png");
    let st = distray_cmd(300)
        .current_dir(&mine)
        .args(["render", scene, "--quiet", "-o"])
        .arg(&theirs)
        .args(SMALL)
        .status()
        .unwrap();
    assert!(st.success());
    assert!(
        read(&theirs) != read(&want),
        "the edited mesh renders the same"
    );
    let out = d.path("tcp.png");
    let (err, json) = fetch_render(scene, &out, &mine, &cache, &[]);
    assert!(read(&out) == read(&want), "the render is not the server's");
    let (fetched, cached, local, _) = summary(&err);
    assert_eq!((fetched, cached), (1, 0), "{err}");
    assert!(local >= 3, "{err}");
    assert!(err.contains("(1 here differ from the server's)"), "{err}");
    assert_eq!(json["files_sent"], 1, "{json}");
    assert_eq!(std::fs::read_to_string(&mesh).unwrap(), edited);
    // --no-fetch: refused, the file named, as before fetching existed.
    let mut args = SMALL.to_vec();
    let o = d.path("refused.png");
    args.extend(["-o", o.to_str().unwrap(), "--worker-wait", "1"]);
    let server = Server::start(Path::new(ROOT), scene, &args);
    let (ok, err) = finish(server.worker(&mine, &["--no-fetch", "--cache", "/nonexistent"]));
    assert!(!ok, "--no-fetch fetched");
    assert!(
        err.contains("large-box.obj") && err.contains("differs"),
        "{err}"
    );
    let (served, _) = server.wait();
    assert!(!served);
}

/// A server that authenticates, sends `load`, and answers the worker's `Fetch` with
/// `answer(fetch)`; returns whether the worker succeeded, its stderr and what it sent.
fn hostile_server(
    dir: &Path,
    cache: &Path,
    extra: &[&str],
    load: Load,
    answer: impl FnOnce(&mut TcpStream, Message),
) -> (bool, String) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    // A worker waits for Quit through SIGTERM: `-k` kills one that hangs.
    let worker = std::process::Command::new("timeout")
        .args(["-k", "5", "60", env!("CARGO_BIN_EXE_distray")])
        .current_dir(dir)
        .args(["work", "--connect", &addr, "--threads", "1", "--cache"])
        .arg(cache)
        .args(extra)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (mut s, _) = listener.accept().unwrap();
    let (hs, hello) = ServerHandshake::start(None).unwrap();
    write_frame(&mut s, &hello).unwrap();
    let reply = read_frame(&mut s, MAX_HANDSHAKE_FRAME).unwrap();
    write_frame(&mut s, &hs.on_reply(&reply).unwrap()).unwrap();
    write_message(&mut s, &Message::Load(Box::new(load))).unwrap();
    let first = read_message(&mut s, 1 << 20).unwrap().0;
    let fetched = matches!(first, Message::Fetch(_));
    answer(&mut s, first);
    // After a Fetch: its acknowledgements, until it says why it stops. Then Quit.
    s.set_read_timeout(Some(std::time::Duration::from_secs(30)))
        .unwrap();
    if fetched {
        while let Ok((Message::ChunkAck { .. }, _)) = read_message(&mut s, 1 << 20) {}
    }
    let _ = write_message(&mut s, &Message::Quit);
    finish(worker)
}

fn load_of(files: &[(&str, &[u8])]) -> Load {
    Load {
        scene: files[0].0.into(),
        camera: files[0].0.into(),
        camera_node: String::new(),
        settings: Settings {
            width: 8,
            height: 8,
            spp: 1,
            integrator: IntegratorKind::Path,
            max_depth: 2,
            seed: 0,
        },
        files: files
            .iter()
            .map(|(p, b)| FileHash {
                path: p.to_string(),
                sha256: Sha256::digest(b).into(),
            })
            .collect(),
    }
}

fn chunk(index: u32, offset: u64, total: u64, bytes: &[u8]) -> Message {
    Message::FileChunk(FileChunk {
        index,
        offset,
        total,
        bytes: bytes.to_vec(),
    })
}

/// Hostile chunks and paths: each refused with the file and the reason, never a panic, and
/// nothing is left in the cache or the worker's folder.
#[test]
fn a_hostile_servers_chunks_and_paths_are_refused() {
    let d = TempDir::new("fetch-hostile");
    let dir = d.path("dir");
    std::fs::create_dir(&dir).unwrap();
    const SCENE: &[u8] = b"camera = \"c.toml\"\n";
    let scene = SCENE;
    let files: &[(&str, &[u8])] = &[("s.toml", scene), ("big.obj", &[b'v'; 3000])];
    type Answer = Box<dyn FnOnce(&mut TcpStream, Message)>;
    let cases: Vec<(&str, &[&str], Answer, &str)> = vec![
        (
            "a chunk of a file not asked for",
            &[],
            Box::new(|s, _| {
                write_message(s, &chunk(7, 0, 4, b"abcd"))
                    .map(drop)
                    .unwrap()
            }),
            "file #7, which this worker did not ask for",
        ),
        (
            "a chunk past the announced size",
            &[],
            Box::new(|s, _| {
                write_message(s, &chunk(0, 0, 18, SCENE)).unwrap();
                // Past the 10 bytes the file's first chunk announced.
                write_message(s, &chunk(1, 0, 10, &[b'v'; 4])).unwrap();
                write_message(s, &chunk(1, 4, 12, &[b'v'; 8])).unwrap();
            }),
            "`big.obj`: its size changed from 10 to 12",
        ),
        (
            "bytes past a chunk's own size",
            &[],
            Box::new(|s, _| {
                // Encoded by hand: the decoder refuses it as a frame.
                let mut m = chunk(0, 0, 2, b"").encode();
                m.truncate(m.len() - 4);
                m.extend(18u32.to_le_bytes());
                m.extend(SCENE);
                write_frame(s, &m).unwrap();
            }),
            "a chunk of 18 bytes at 0 of a file of 2",
        ),
        (
            "a wrong final hash",
            &[],
            Box::new(|s, _| {
                write_message(s, &chunk(0, 0, 18, SCENE)).unwrap();
                write_message(s, &chunk(1, 0, 3000, &[b'w'; 3000])).unwrap();
            }),
            "`big.obj`: the bytes received have sha256",
        ),
        (
            "more than the cache may hold",
            &["--cache-limit", "2000"],
            Box::new(|s, _| {
                write_message(s, &chunk(0, 0, 18, SCENE)).unwrap();
                write_message(s, &chunk(1, 0, 3000, &[b'v'; 1000])).unwrap();
            }),
            "`big.obj`: 3000 bytes, more than the 1982 this worker may still store",
        ),
        (
            "a server that cannot send a file",
            &[],
            Box::new(|s, _| {
                let reason = "cannot send `s.toml`: it changed on the server".to_string();
                write_message(s, &Message::Failed { reason }).unwrap();
            }),
            "the server cannot send it: cannot send `s.toml`",
        ),
    ];
    for (n, (what, extra, answer, want)) in cases.into_iter().enumerate() {
        // A cache of its own: what one case stored would spare the next a fetch.
        let cache = d.path(&format!("cache-{n}"));
        let mut asked = None;
        let (ok, err) = hostile_server(&dir, &cache, extra, load_of(files), |s, m| {
            asked = Some(m.clone());
            answer(s, m)
        });
        assert!(!ok, "{what}: the worker went on");
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert!(err.contains(want), "{what}: {err}");
        assert!(
            err.contains("from 127.0.0.1:"),
            "{what}: the server is not named: {err}"
        );
        match asked {
            Some(Message::Fetch(f)) => assert_eq!(f.files, [0, 1], "{what}"),
            m => panic!("{what}: {m:?}"),
        }
        // Only whole, checked files are kept: the scene file when it came before the fault.
        for name in entries(&cache) {
            assert_eq!(name, hex(&Sha256::digest(scene).into()), "{what}: {name}");
        }
        assert!(std::fs::read_dir(&dir).unwrap().next().is_none(), "{what}");
    }
    // A path leading out of the root is refused before anything is fetched.
    for path in ["../escape.obj", "/etc/passwd"] {
        let mut asked = None;
        let load = load_of(&[("s.toml", scene), (path, b"x")]);
        let cache = d.path("cache-paths");
        let (ok, err) = hostile_server(&dir, &cache, &[], load, |_, m| asked = Some(m));
        assert!(!ok);
        assert!(
            err.contains("is refused") && err.contains(path),
            "{path}: {err}"
        );
        assert!(
            matches!(asked, Some(Message::Failed { .. })),
            "{path}: {asked:?}"
        );
    }
}
