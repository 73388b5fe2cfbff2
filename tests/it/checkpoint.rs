//! Checkpoint and resume through the binary: a render killed with SIGKILL (over TCP and over
//! MPI) or stopped by SIGUSR1, once or several times, resumes to the same bytes as a render
//! that never stopped; a checkpoint of another render, or a damaged one, is refused.
use crate::common;
use common::*;
use std::path::{Path, PathBuf};
use std::time::Duration;

const SCENE: &str = "scenes/cornell.toml";
/// About 2 s on one thread: long enough to be stopped halfway.
const ARGS: [&str; 4] = ["--size", "96x96", "--spp", "384"];

fn reference(dir: &Path, extra: &[&str]) -> Vec<u8> {
    let out = dir.join("ref.exr");
    let mut args = ARGS.to_vec();
    args.extend(extra);
    cli_render(SCENE, &out, &args);
    read(&out)
}

#[test]
fn tcp_server_killed_twice_resumes_to_the_same_bytes() {
    let dir = temp_dir("ckpt-tcp");
    let want = reference(&dir, &[]);
    let out = dir.join("out.exr");
    let ck = dir.join("out.ckpt");
    let (o, c) = (out.to_str().unwrap(), ck.to_str().unwrap());
    let mut args = ARGS.to_vec();
    args.extend(["-o", o, "--checkpoint", c, "--checkpoint-every", "0.2"]);
    let mut last = None;
    for round in 0..3 {
        let mut a = args.clone();
        if round > 0 {
            a.extend(["--resume", c]);
        }
        let server = Server::start(Path::new(ROOT), SCENE, &a);
        let worker = server.worker(Path::new(ROOT), &["--threads", "1"]);
        if round < 2 {
            // SIGKILL after a fresh checkpoint: nothing gets to clean up.
            wait_for_checkpoint(&ck, last);
            last = modified(&ck);
            signal_children(server.child.id(), "-KILL");
            let (ok, _) = server.wait();
            assert!(!ok);
            let _ = finish(worker);
            assert!(
                !out.exists(),
                "round {round}: the render finished before the kill"
            );
        } else {
            let (ok, log) = server.wait();
            assert!(ok, "{log}");
            assert!(finish(worker).0);
        }
    }
    assert!(read(&out) == want, "the resumed image differs");
    assert!(
        !ck.exists(),
        "the checkpoint is removed once the image is written"
    );
}

#[test]
fn sigusr1_stops_a_progressive_render_which_resumes_at_its_pass() {
    let dir = temp_dir("ckpt-usr1");
    // Passes of 4, 8, ..., 256 spp, none meeting the target: every pass runs.
    let progressive = ["--target-error", "1e-12"];
    let want = reference(&dir, &progressive);
    let out = dir.join("out.exr");
    let ck = PathBuf::from(format!("{}.ckpt", out.display()));
    for round in 0..3 {
        let mut c = distray_cmd(120);
        c.current_dir(ROOT)
            .args(["render", SCENE, "--quiet", "--threads", "1"])
            .args(ARGS)
            .args(progressive)
            .arg("-o")
            .arg(&out)
            .stderr(std::process::Stdio::piped());
        if round > 0 {
            c.arg("--resume").arg(&ck);
        }
        let child = c.spawn().unwrap();
        if round < 2 {
            std::thread::sleep(Duration::from_millis(500));
            signal_children(child.id(), "-USR1");
            let o = child.wait_with_output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(3), "{err}");
            assert!(
                err.contains("stopped by a signal at") && err.contains("--resume"),
                "{err}"
            );
            let ckpt = distray::dist::checkpoint::Checkpoint::read(&ck).unwrap();
            assert_eq!(ckpt.pass_ends, [4, 8, 16, 32, 64, 128, 256, 384]);
        } else {
            let o = child.wait_with_output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
    }
    assert!(read(&out) == want, "the resumed image differs");
}

#[cfg(feature = "mpi")]
#[test]
fn mpi_rank_0_killed_resumes_to_the_same_bytes() {
    let dir = temp_dir("ckpt-mpi");
    let want = reference(&dir, &[]);
    let out = dir.join("out.exr");
    let ck = dir.join("out.ckpt");
    let (o, c) = (out.to_str().unwrap(), ck.to_str().unwrap());
    let mut job = mpi_checkpointing(3, SCENE, &ARGS, &out, &ck);
    let rank0 = find_rank(0, o);
    kill(rank0, "-KILL");
    let st = job.wait().unwrap();
    assert!(!st.success(), "mpirun reports the lost rank");
    assert!(!out.exists());
    mpi_render_ok(
        3,
        SCENE,
        &out,
        &[
            "--threads",
            "1",
            "--size",
            "96x96",
            "--spp",
            "384",
            "--checkpoint",
            c,
            "--resume",
            c,
        ],
    );
    assert!(read(&out) == want, "the resumed image differs");
}

/// The same with rank 0 serving group leaders (`--group-size 3` on 8 ranks): the checkpoint
/// holds every task the groups finished, and the resumed image is the uninterrupted one.
#[cfg(feature = "mpi")]
#[test]
fn mpi_groups_rank_0_killed_resume_to_the_same_bytes() {
    let dir = temp_dir("ckpt-mpi-groups");
    let want = reference(&dir, &[]);
    let out = dir.join("out.exr");
    let ck = dir.join("out.ckpt");
    let (o, c) = (out.to_str().unwrap(), ck.to_str().unwrap());
    let mut job = mpi_checkpointing(
        8,
        SCENE,
        &[&ARGS[..], &["--group-size", "3"]].concat(),
        &out,
        &ck,
    );
    let rank0 = find_rank(0, o);
    kill(rank0, "-KILL");
    let st = job.wait().unwrap();
    assert!(!st.success(), "mpirun reports the lost rank");
    assert!(!out.exists());
    let mut args = ARGS.to_vec();
    args.extend([
        "--threads",
        "1",
        "--group-size",
        "3",
        "--checkpoint",
        c,
        "--resume",
        c,
    ]);
    mpi_render_ok(8, SCENE, &out, &args);
    assert!(read(&out) == want, "the resumed image differs");
}

#[test]
fn another_render_or_a_damaged_checkpoint_is_refused() {
    let dir = temp_dir("ckpt-refuse");
    let out = dir.join("out.exr");
    let ck = PathBuf::from(format!("{}.ckpt", out.display()));
    let run = |extra: &[&str]| {
        distray_cmd(120)
            .current_dir(ROOT)
            .args(["render", SCENE, "--quiet", "--threads", "1"])
            .args(extra)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap()
    };
    let child = distray_cmd(120)
        .current_dir(ROOT)
        .args(["render", SCENE, "--quiet", "--threads", "1"])
        .args(ARGS)
        .arg("-o")
        .arg(&out)
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(400));
    signal_children(child.id(), "-TERM");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(3));
    let c = ck.to_str().unwrap();
    let refused = |extra: &[&str], want: &str| {
        let o = run(extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(want),
            "{extra:?}: {err}"
        );
    };
    refused(
        &["--size", "96x96", "--spp", "512", "--resume", c],
        "the settings differ: spp 384 in the checkpoint, 512 now",
    );
    refused(
        &[
            "--size", "96x96", "--spp", "384", "--seed", "5", "--resume", c,
        ],
        "seed 0 in the checkpoint, 5 now",
    );
    // Another scene: the same file names, one changed.
    let text = std::fs::read_to_string(format!("{ROOT}/{SCENE}")).unwrap();
    let scene = text.replace("0.570068", "0.570069").replace(
        "file = \"assets/",
        &format!("file = \"{ROOT}/scenes/assets/"),
    );
    std::fs::write(dir.join("cornell.toml"), scene).unwrap();
    let other = distray_cmd(60)
        .current_dir(ROOT)
        .args(["render"])
        .arg(dir.join("cornell.toml"))
        .args([
            "--camera",
            "cameras/cornell.toml",
            "--quiet",
            "--size",
            "96x96",
            "--spp",
            "384",
        ])
        .args(["--resume", c, "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&other.stderr);
    assert!(
        !other.status.success() && err.contains("the scene hash differs"),
        "{err}"
    );
    // Damaged: truncated, and one byte flipped.
    let bytes = read(&ck);
    let bad = dir.join("bad.ckpt");
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    let b = bad.to_str().unwrap();
    refused(
        &["--size", "96x96", "--spp", "384", "--resume", b],
        "truncated",
    );
    let mut flipped = bytes.clone();
    flipped[bytes.len() - 100] ^= 1;
    std::fs::write(&bad, &flipped).unwrap();
    refused(
        &["--size", "96x96", "--spp", "384", "--resume", b],
        "checksum",
    );
    // The right render resumes.
    let o = run(&["--size", "96x96", "--spp", "384", "--resume", c]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
