//! Hostile peers against a real `distray serve` rendering the Cornell box over loopback, while
//! an honest worker renders: garbage, oversized and truncated frames, wrong tokens, a replayed
//! handshake, an old protocol version, every message-validation case (fetching files
//! included), 200 idle connections
//! and slowloris drips. The honest render must end byte-identical to a clean one, with the
//! server's memory bounded.
use crate::common;
use common::cli::ROOT;
use common::{Server, distray_cmd, finish, temp_dir};
use distray::dist::frame::{read_frame, read_message, write_frame, write_message};
use distray::dist::handshake::{MAX_HANDSHAKE_FRAME, WorkerHandshake};
use distray::dist::protocol::{Fetch, Load, Loaded, Message, Task, Traced, VERSION};
use distray::dist::token::Token;
use distray::dist::worker::trace;
use distray::scene::{Camera, load_scene};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const TOKEN: &str = "hostile-peer-test-token-0123456789abcdef";
/// Long enough that the attacks all happen while the honest worker renders.
const RENDER: [&str; 4] = ["--size", "160x120", "--spp", "1024"];

fn token_file(dir: &Path) -> PathBuf {
    let p = dir.join("token");
    std::fs::write(&p, format!("{TOKEN}\n")).unwrap();
    p
}

fn token() -> Token {
    Token::new(TOKEN.as_bytes().to_vec(), "test").unwrap()
}

/// A raw client connection.
struct Client {
    s: TcpStream,
}

impl Client {
    fn connect(addr: &str) -> Client {
        let s = TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        Client { s }
    }

    fn frame(&mut self) -> Vec<u8> {
        read_frame(&mut self.s, MAX_HANDSHAKE_FRAME).unwrap()
    }

    fn send_frame(&mut self, payload: &[u8]) {
        write_frame(&mut self.s, payload).unwrap();
    }

    /// An honest handshake; returns the reply it sent (for replaying).
    fn handshake(addr: &str, token: Option<&Token>) -> (Client, Result<(), String>, Vec<u8>) {
        let mut c = Client::connect(addr);
        let hello = c.frame();
        let (hs, reply) = WorkerHandshake::on_hello(token, &hello).unwrap();
        c.send_frame(&reply);
        let answer = read_frame(&mut c.s, MAX_HANDSHAKE_FRAME).map_err(|e| e.to_string());
        let ok = answer.and_then(|a| hs.on_answer(&a).map_err(|e| e.to_string()));
        (c, ok, reply)
    }

    /// Authenticated and ready with one thread: returns the `Load` and the first task.
    fn join(addr: &str) -> (Client, Load, Task) {
        let (mut c, ok, _) = Client::handshake(addr, Some(&token()));
        ok.unwrap();
        let load = match c.message() {
            Message::Load(l) => *l,
            m => panic!("expected Load, got {m:?}"),
        };
        c.send(&Message::Loaded(Loaded {
            threads: 1,
            host: "hostile".into(),
        }));
        let task = match c.message() {
            Message::Trace(t) => t,
            m => panic!("expected Trace, got {m:?}"),
        };
        (c, load, task)
    }

    fn message(&mut self) -> Message {
        read_message(&mut self.s, 64 << 20).unwrap().0
    }

    fn send(&mut self, m: &Message) {
        write_message(&mut self.s, m).unwrap();
    }

    /// Whether the server closes the connection (after any frames still in flight).
    fn dropped(&mut self) -> bool {
        let t0 = Instant::now();
        let mut buf = [0u8; 4096];
        while t0.elapsed() < Duration::from_secs(30) {
            match self.s.read(&mut buf) {
                Ok(0) => return true,
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => return true,
                Err(_) => return false,
            }
        }
        false
    }
}

/// A correct result for `task`, rendered as an honest worker would.
fn honest_result(load: &Load, task: Task) -> Traced {
    let root = Path::new(ROOT);
    let loaded = load_scene(&root.join(&load.scene), Some(&root.join(&load.camera))).unwrap();
    let s = &load.settings;
    let camera = Camera::new(&loaded.camera, s.width, s.height).unwrap();
    trace(&loaded.scene, &camera, s, task, &mut Default::default())
}

/// A result of the task's shape, all zeros (a lie, but a well-formed one).
fn zeros(t: &Task) -> Traced {
    let n = t.rect.pixel_count() as usize;
    Traced {
        task: t.clone(),
        sum: vec![[0.0; 3]; n],
        sum_sq: vec![[0.0; 3]; n],
        stats: Default::default(),
    }
}

fn wait_for_log(server: &Server, needle: &str) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(30) {
        if server.log().contains(needle) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

#[test]
fn hostile_peers_are_refused_while_honest_workers_render_the_same_bytes() {
    let d = temp_dir("hostile");
    let tok = token_file(&d);
    let out = d.join("h.exr");
    let stats = d.join("h.json");
    let mut args = RENDER.to_vec();
    let (tok_s, out_s, stats_s) = (
        tok.to_str().unwrap(),
        out.to_str().unwrap(),
        stats.to_str().unwrap(),
    );
    args.extend([
        "-o",
        out_s,
        "--stats",
        stats_s,
        "--token-file",
        tok_s,
        "--peer-timeout",
        "2",
        "--no-checkpoint",
    ]);
    let server = Server::start(Path::new(ROOT), "scenes/cornell.toml", &args);
    let addr = server.addr.clone();
    let honest = server.worker(Path::new(ROOT), &["--threads", "1", "--token-file", tok_s]);
    assert!(wait_for_log(&server, "listening"));

    // 200 idle connections, held through everything below.
    let idle: Vec<TcpStream> = (0..200)
        .map(|_| TcpStream::connect(&addr).unwrap())
        .collect();

    // Frames that are not a handshake.
    let mut garbage = Client::connect(&addr);
    garbage.s.write_all(&[0, 0, 0, 5, 1, 2, 3, 4, 5]).unwrap();
    let mut huge = Client::connect(&addr);
    huge.s.write_all(&u32::MAX.to_be_bytes()).unwrap();
    let mut truncated = Client::connect(&addr);
    truncated.s.write_all(&[0, 0, 1, 0, 1, 0]).unwrap();
    truncated.s.shutdown(std::net::Shutdown::Write).unwrap();
    for c in [&mut garbage, &mut huge, &mut truncated] {
        assert!(c.dropped());
    }

    // A wrong token, and none.
    let wrong = Token::new(b"not-the-token-0123456789".to_vec(), "t").unwrap();
    let (_c, ok, _) = Client::handshake(&addr, Some(&wrong));
    let e = ok.unwrap_err();
    assert!(e.contains("authentication failed"), "{e}");
    let (_c, ok, _) = Client::handshake(&addr, None);
    assert!(ok.unwrap_err().contains("requires a token"));

    // A recorded handshake, replayed on a new connection.
    let (_c, ok, recorded) = Client::handshake(&addr, Some(&token()));
    ok.unwrap();
    drop(_c);
    let mut replay = Client::connect(&addr);
    let _fresh_hello = replay.frame();
    replay.send_frame(&recorded);
    let answer = String::from_utf8_lossy(&replay.frame()).into_owned();
    assert!(answer.contains("authentication failed"), "{answer}");
    assert!(replay.dropped());

    // An old protocol version.
    let mut old = Client::connect(&addr);
    let _ = old.frame();
    let mut reply = b"DRW1".to_vec();
    reply.extend_from_slice(&(VERSION - 1).to_le_bytes());
    reply.extend_from_slice(&[0u8; 65]);
    old.send_frame(&reply);
    let answer = String::from_utf8_lossy(&old.frame()).into_owned();
    assert!(
        answer.contains(&format!("worker version {}", VERSION - 1)),
        "{answer}"
    );
    assert!(old.dropped());

    // Slowloris: one byte of a handshake, then another every 300 ms.
    let drip = |mut s: TcpStream, bytes: Vec<u8>| {
        std::thread::spawn(move || {
            for b in bytes {
                if s.write_all(&[b]).is_err() {
                    return true; // closed on us
                }
                std::thread::sleep(Duration::from_millis(300));
            }
            false
        })
    };
    let mut loris = Client::connect(&addr);
    let _ = loris.frame();
    let loris_hs = drip(
        loris.s.try_clone().unwrap(),
        vec![0, 0, 0, 70, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12],
    );

    // Message validation: each of these authenticated peers is dropped for its lie.
    let (mut c, _, t) = Client::join(&addr);
    let mut lie = zeros(&t);
    lie.task.id += 1_000_000;
    c.send(&Message::Traced(Box::new(lie)));
    assert!(c.dropped(), "a result for a task never given");

    let (mut c, load, t) = Client::join(&addr);
    let good = honest_result(&load, t.clone());
    c.send(&Message::Traced(Box::new(good.clone())));
    c.send(&Message::Traced(Box::new(good)));
    assert!(c.dropped(), "a duplicate result");

    let (mut c, _, t) = Client::join(&addr);
    let mut lie = zeros(&t);
    lie.task.rect.x += 1;
    c.send(&Message::Traced(Box::new(lie)));
    assert!(c.dropped(), "coordinates outside the task");

    let (mut c, _, t) = Client::join(&addr);
    let mut short = zeros(&t);
    short.sum.pop();
    short.sum_sq.pop();
    c.send(&Message::Traced(Box::new(short)));
    assert!(c.dropped(), "a pixel count that does not match");

    let (mut c, _, t) = Client::join(&addr);
    let mut nan = zeros(&t);
    let n = nan.sum.len();
    nan.sum[n / 2] = [0.5, f32::NAN, 0.5];
    c.send(&Message::Traced(Box::new(nan)));
    assert!(c.dropped(), "a NaN colour");

    let (mut c, _, t) = Client::join(&addr);
    let mut inf = zeros(&t);
    inf.sum_sq[0] = [f32::INFINITY, 0.0, 0.0];
    c.send(&Message::Traced(Box::new(inf)));
    assert!(c.dropped(), "an infinite colour");

    let (mut c, _, t) = Client::join(&addr);
    c.send(&Message::Trace(t));
    assert!(c.dropped(), "an unexpected message kind");

    let (mut c, _, _) = Client::join(&addr);
    c.send(&Message::Loaded(Loaded {
        threads: 1,
        host: "again".into(),
    }));
    assert!(c.dropped(), "Loaded twice");

    // Fetching: a file the scene does not have, an acknowledgement of a chunk never sent,
    // and a Fetch once rendering.
    let (mut c, ok, _) = Client::handshake(&addr, Some(&token()));
    ok.unwrap();
    let Message::Load(load) = c.message() else {
        panic!("expected Load");
    };
    c.send(&Message::Fetch(Fetch {
        max_chunk: 1 << 20,
        files: vec![load.files.len() as u32],
    }));
    assert!(c.dropped(), "a Fetch of a file the scene does not have");
    let (mut c, ok, _) = Client::handshake(&addr, Some(&token()));
    ok.unwrap();
    let _load = c.message();
    c.send(&Message::Fetch(Fetch {
        max_chunk: Fetch::MIN_CHUNK,
        files: vec![0],
    }));
    match c.message() {
        Message::FileChunk(first) => assert_eq!((first.index, first.offset), (0, 0)),
        m => panic!("expected a chunk, got {m:?}"),
    }
    c.send(&Message::ChunkAck {
        index: 0,
        offset: 12345,
    });
    assert!(c.dropped(), "an acknowledgement of a chunk never sent");
    let (mut c, _, _) = Client::join(&addr);
    c.send(&Message::Fetch(Fetch {
        max_chunk: 1 << 20,
        files: vec![0],
    }));
    assert!(c.dropped(), "a Fetch once rendering");

    // A peer that claims a huge machine, to be handed the frame.
    let (mut c, ok, _) = Client::handshake(&addr, Some(&token()));
    ok.unwrap();
    let _load = c.message();
    c.send(&Message::Loaded(Loaded {
        threads: u32::MAX,
        host: "greedy".into(),
    }));
    assert!(c.dropped(), "four billion threads");

    // An authenticated slowloris: a frame that starts and never ends.
    let (mut c, _, _) = Client::join(&addr);
    let mut frame = Vec::new();
    write_message(
        &mut frame,
        &Message::Failed {
            reason: "x".repeat(40),
        },
    )
    .unwrap();
    let loris_frame = drip(c.s.try_clone().unwrap(), frame);
    assert!(c.dropped(), "a frame dripped byte by byte");
    let _ = loris_frame.join();
    assert!(loris.dropped(), "a handshake dripped byte by byte");
    let _ = loris_hs.join();

    // The attacks are over; the render is still going and the honest worker still in it.
    let alive = server.log();
    assert!(
        server_running(&server),
        "the render ended before the attacks did: lengthen RENDER\n{alive}"
    );
    drop(idle);
    let (ok, log) = server.wait();
    assert!(ok, "{log}");
    let (wok, wlog) = finish(honest);
    assert!(wok, "the honest worker failed: {wlog}");

    // Each refusal and each drop was logged with its reason.
    for needle in [
        "does not speak the distray protocol",
        "exceeds the limit",
        "closed inside a frame",
        "authentication failed",
        "requires a token",
        "worker version",
        "no complete frame within 2.0 s",
        "which it was not given",
        "a second result for task",
        "covers",
        "needs",
        "has the colour [0.5, NaN, 0.5]",
        "has the colour [inf, 0.0, 0.0]",
        "unexpected Trace message",
        "unexpected Loaded message",
        "claims 4294967295 render threads",
        "but the scene has",
        "which is not the next chunk it was sent",
        "unexpected Fetch message",
    ] {
        assert!(log.contains(needle), "`{needle}` is not in the log:\n{log}");
    }

    // Byte-identical to a clean render.
    let clean = d.join("clean.exr");
    let st = distray_cmd(300)
        .current_dir(ROOT)
        .args(["render", "scenes/cornell.toml", "--quiet", "-o"])
        .arg(&clean)
        .args(RENDER)
        .status()
        .unwrap();
    assert!(st.success());
    assert!(
        std::fs::read(&out).unwrap() == std::fs::read(&clean).unwrap(),
        "the attacked render differs from a clean one"
    );

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let refused = json["refused_connections"].as_u64().unwrap();
    let dropped = json["dropped_workers"].as_array().unwrap().len();
    let rss = json["server_peak_rss_bytes"].as_u64().unwrap();
    eprintln!(
        "hostile suite: {refused} connections refused, {dropped} workers dropped, server peak RSS {:.1} MiB",
        rss as f64 / (1 << 20) as f64
    );
    assert!(refused >= 200 + 8, "{refused} refused");
    assert!(dropped >= 10, "{:?}", json["dropped_workers"]);
    assert!(rss > 0 && rss < 256 << 20, "peak RSS {rss} bytes");
}

fn server_running(server: &Server) -> bool {
    std::fs::read_to_string(format!("/proc/{}/status", server.child.id()))
        .is_ok_and(|s| !s.contains("State:\tZ"))
}

#[test]
fn serving_beyond_loopback_needs_a_token() {
    // `distray serve` of the Cornell box on every interface.
    let serve = || {
        let mut c = distray_cmd(60);
        c.current_dir(ROOT).args([
            "serve",
            "scenes/cornell.toml",
            "--listen",
            "0.0.0.0:0",
            "--quiet",
        ]);
        c
    };
    let out = serve().env_remove("DISTRAY_TOKEN").output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("refusing to listen on 0.0.0.0:") && err.contains("--token-file"),
        "{err}"
    );
    // With a token it listens (and is stopped by its worker wait).
    let d = temp_dir("beyond");
    let tok = token_file(&d);
    let out = serve()
        .args(["--worker-wait", "1", "--no-checkpoint", "-o"])
        .arg(d.join("x.png"))
        .arg("--token-file")
        .arg(&tok)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("listening on 0.0.0.0:"), "{err}");
    assert!(err.contains("no worker for 1 s (--worker-wait)"), "{err}");
    assert!(!out.status.success());
}

#[test]
fn a_worker_with_the_wrong_token_or_none_is_told_why() {
    let d = temp_dir("wrongtoken");
    let tok = token_file(&d);
    let bad = d.join("bad");
    std::fs::write(&bad, "another-token-0123456789abcdef").unwrap();
    let out = d.join("w.png");
    let server = Server::start(
        Path::new(ROOT),
        "scenes/cornell.toml",
        &[
            "--size",
            "32x24",
            "--spp",
            "4",
            "-o",
            out.to_str().unwrap(),
            "--token-file",
            tok.to_str().unwrap(),
        ],
    );
    let (ok, err) =
        finish(server.worker(Path::new(ROOT), &["--token-file", bad.to_str().unwrap()]));
    assert!(!ok);
    assert!(
        err.contains("the server refused the handshake: authentication failed"),
        "{err}"
    );
    let mut none = server.worker(Path::new(ROOT), &[]);
    let st = none.wait().unwrap();
    assert!(!st.success());
    let good = server.worker(Path::new(ROOT), &["--token-file", tok.to_str().unwrap()]);
    let (ok, log) = server.wait();
    assert!(ok, "{log}");
    assert!(finish(good).0);
    assert!(
        log.contains("authentication failed") && log.contains("requires a token"),
        "{log}"
    );
}
