//! Path confinement over TCP: `serve` reads nothing outside its `--root`, and `work` resolves
//! every path from the server inside its own `--root`, refusing absolute paths, `..` and
//! symlinks leading out, even from a server that authenticated.
use crate::common;
use common::*;
use distray::dist::frame::{read_frame, read_message, write_frame, write_message};
use distray::dist::handshake::{MAX_HANDSHAKE_FRAME, ServerHandshake};
use distray::dist::protocol::{FileHash, Load, Message};
use distray::render::Settings;
use distray::scene::desc::IntegratorKind;
use std::net::TcpListener;
use std::path::Path;

const MESH: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

/// `root/` with a scene and camera; `outside.obj` beside it, and a symlink in it leading out.
fn tree(tag: &str, mesh_line: &str) -> std::path::PathBuf {
    let base = temp_dir(tag);
    let root = base.join("root");
    std::fs::create_dir_all(&root).unwrap();
    std::fs::write(base.join("outside.obj"), MESH).unwrap();
    std::fs::write(root.join("inside.obj"), MESH).unwrap();
    std::os::unix::fs::symlink(base.join("outside.obj"), root.join("link.obj")).unwrap();
    std::fs::write(
        root.join("camera.toml"),
        camera([0.5, 0.5, 3.0], [0.5, 0.5, 0.0], 40.0),
    )
    .unwrap();
    std::fs::write(
        root.join("scene.toml"),
        format!(
            "camera = \"camera.toml\"\n[materials.m]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n\
             [[lights]]\ntype = \"point\"\nposition = [0, 0, 3]\nintensity = [1, 1, 1]\n\
             [[objects]]\ntype = \"mesh\"\n{mesh_line}\nmaterial = \"m\"\n"
        ),
    )
    .unwrap();
    root
}

fn serve(root: &Path) -> (bool, String) {
    let out = distray_cmd(60)
        .current_dir(root)
        .args(["serve", "scene.toml", "--quiet", "--listen", "127.0.0.1:0"])
        .args(["--worker-wait", "1", "--no-checkpoint", "-o"])
        .arg(root.join("out.png"))
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Serves a [`tree`] whose mesh is `mesh_line`: `serve` must fail, saying every one of
/// `needles`. Returns the tree's root.
fn assert_serve_fails(tag: &str, mesh_line: &str, needles: &[&str]) -> std::path::PathBuf {
    let root = tree(tag, mesh_line);
    let (ok, err) = serve(&root);
    assert!(!ok, "{tag}: served");
    assert!(needles.iter().all(|n| err.contains(n)), "{tag}: {err}");
    root
}

#[test]
fn serve_reads_nothing_outside_its_root() {
    let outside = "outside the served folder";
    assert_serve_fails(
        "confine-dotdot",
        "file = \"../outside.obj\"",
        &["scene.toml:", outside],
    );
    assert_serve_fails(
        "confine-link",
        "file = \"link.obj\"",
        &[outside, "resolves to"],
    );
    let root = assert_serve_fails("confine-abs", "file = \"/etc/hostname\"", &[outside]);
    // The same scene outside `serve` is the user's own business: `render` reads it.
    let st = distray_cmd(60)
        .current_dir(&root)
        .args(["render", "scene.toml", "--quiet"])
        .args(TINY)
        .arg("-o")
        .arg(root.join("r.png"))
        .status()
        .unwrap();
    assert!(!st.success(), "/etc/hostname is not a mesh");
    // Inside the root, `serve` starts (and stops for want of workers).
    assert_serve_fails(
        "confine-ok",
        "file = \"inside.obj\"",
        &["no worker for 1 s"],
    );
}

/// A fake server that authenticates properly and then sends `load`; returns the worker's
/// answer and its stderr.
fn hostile_server(root: &Path, load: Load) -> (Message, String) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let worker = distray_cmd(60)
        .args(["work", "--connect", &addr, "--threads", "1", "--root"])
        .arg(root)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (mut s, _) = listener.accept().unwrap();
    let (hs, hello) = ServerHandshake::start(None).unwrap();
    write_frame(&mut s, &hello).unwrap();
    let reply = read_frame(&mut s, MAX_HANDSHAKE_FRAME).unwrap();
    write_frame(&mut s, &hs.on_reply(&reply).unwrap()).unwrap();
    write_message(&mut s, &Message::Load(Box::new(load))).unwrap();
    let answer = read_message(&mut s, 1 << 20).unwrap().0;
    write_message(&mut s, &Message::Quit).unwrap();
    let (ok, err) = finish(worker);
    assert!(!ok, "the worker accepted the load");
    (answer, err)
}

fn load(scene: &str, camera: &str) -> Load {
    Load {
        scene: scene.into(),
        camera: camera.into(),
        camera_node: String::new(),
        settings: Settings {
            width: 8,
            height: 8,
            spp: 1,
            integrator: IntegratorKind::Path,
            max_depth: 2,
            seed: 0,
        },
        files: vec![FileHash {
            path: scene.into(),
            sha256: [0; 32],
        }],
    }
}

#[test]
fn work_resolves_paths_inside_its_root_only() {
    let root = tree("confine-worker", "file = \"inside.obj\"");
    let outside = root.parent().unwrap().join("outside.obj");
    for (scene, want) in [
        (outside.to_str().unwrap(), "an absolute path is refused"),
        ("../outside.obj", "a `..` path is refused"),
        ("sub/../../outside.obj", "a `..` path is refused"),
        ("link.obj", "outside the served folder"),
    ] {
        let (answer, err) = hostile_server(&root, load(scene, "camera.toml"));
        match answer {
            Message::Failed { reason } => assert!(reason.contains(want), "{scene}: {reason}"),
            m => panic!("{scene}: expected Failed, got {m:?}"),
        }
        assert!(err.contains(want), "{scene}: {err}");
    }
    // A camera path that escapes is refused too, before any file is read.
    let (answer, _) = hostile_server(&root, load("scene.toml", "/etc/passwd"));
    assert!(
        matches!(&answer, Message::Failed { reason } if reason.contains("absolute path")),
        "{answer:?}"
    );
}
