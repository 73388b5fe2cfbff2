//! Faults over TCP, through the binary: a worker killed mid-task, a worker stopped past the
//! task timeout whose late results must not be merged, workers that join late or leave and
//! rejoin, and every worker gone; and over MPI, a rank that dies. Each TCP case ends
//! byte-identical to an uninterrupted render.
use crate::common;
use common::*;
use std::path::Path;
use std::time::{Duration, Instant};

const SCENE: &str = "scenes/cornell.toml";
/// About 3 s on two threads.
const ARGS: [&str; 4] = ["--size", "128x96", "--spp", "512"];

fn reference(dir: &Path) -> Vec<u8> {
    let out = dir.join("ref.exr");
    cli_render(SCENE, &out, &ARGS);
    read(&out)
}

fn stats(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Waits until the server has accepted `n` results (its task count in the stats is not live,
/// so count the worker's progress in the log... here: until `n` seconds of rendering).
fn wait_until(server: &Server, cond: impl Fn(&str) -> bool, what: &str) {
    let t0 = Instant::now();
    while !cond(&server.log()) {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "never saw {what}: {}",
            server.log()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `serve` with stats, in the repository root.
fn serve(dir: &Path, extra: &[&str]) -> (Server, std::path::PathBuf, std::path::PathBuf) {
    let out = dir.join("out.exr");
    let st = dir.join("stats.json");
    let mut args = ARGS.to_vec();
    args.extend(["-o", out.to_str().unwrap(), "--stats", st.to_str().unwrap()]);
    args.extend(extra);
    let server = Server::start(Path::new(ROOT), SCENE, &args);
    (server, out, st)
}

fn cpu_seconds(pid: u32) -> f64 {
    // utime + stime of the distray under `timeout`, in clock ticks (100 Hz on Linux).
    let children = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap();
    let child: u32 = children.split_whitespace().next().unwrap().parse().unwrap();
    let stat = std::fs::read_to_string(format!("/proc/{child}/stat")).unwrap();
    let fields: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap()
        .split_whitespace()
        .collect();
    (fields[11].parse::<f64>().unwrap() + fields[12].parse::<f64>().unwrap()) / 100.0
}

#[test]
fn a_worker_killed_mid_task_loses_nothing() {
    let dir = temp_dir("fault-kill");
    let want = reference(&dir);
    let (server, out, st) = serve(&dir, &["--wait-workers", "2"]);
    let a = server.worker(Path::new(ROOT), &["--threads", "1"]);
    let b = server.worker(Path::new(ROOT), &["--threads", "1"]);
    std::thread::sleep(Duration::from_millis(1500));
    signal_children(a.id(), "-KILL");
    let (ok, log) = server.wait();
    assert!(ok, "{log}");
    assert!(finish(b).0);
    let _ = finish(a);
    assert!(
        read(&out) == want,
        "the image differs after a worker was killed"
    );
    let s = stats(&st);
    assert!(s["requeued_tasks"].as_u64().unwrap() >= 1, "{s}");
    let dropped = s["dropped_workers"].to_string();
    assert!(dropped.contains("it closed the connection"), "{dropped}");
}

#[test]
fn a_stalled_worker_is_bypassed_and_its_late_results_ignored() {
    let dir = temp_dir("fault-stop");
    let want = reference(&dir);
    let (server, out, st) = serve(&dir, &["--wait-workers", "2", "--task-timeout", "1"]);
    let a = server.worker(Path::new(ROOT), &["--threads", "1"]);
    let b = server.worker(Path::new(ROOT), &["--threads", "1"]);
    std::thread::sleep(Duration::from_millis(800));
    signal_children(a.id(), "-STOP");
    wait_until(&server, |l| l.contains("no answer for"), "the stall");
    std::thread::sleep(Duration::from_millis(300));
    signal_children(a.id(), "-CONT");
    let (ok, log) = server.wait();
    assert!(ok, "{log}");
    assert!(finish(b).0);
    assert!(finish(a).0, "the woken worker ends cleanly");
    assert!(read(&out) == want, "the image differs after a stall");
    let s = stats(&st);
    assert!(s["late_results"].as_u64().unwrap() >= 1, "{s}\n{log}");
    assert!(s["requeued_tasks"].as_u64().unwrap() >= 1, "{s}");
    assert_eq!(s["stalled_workers"].as_array().unwrap().len(), 1, "{s}");
    assert!(log.contains("late result for task"), "{log}");
}

#[test]
fn workers_joining_late_leaving_and_rejoining_lose_nothing() {
    let dir = temp_dir("fault-rejoin");
    let want = reference(&dir);
    let (server, out, _) = serve(&dir, &[]);
    let a = server.worker(Path::new(ROOT), &["--threads", "1"]);
    std::thread::sleep(Duration::from_millis(700));
    let b = server.worker(Path::new(ROOT), &["--threads", "1"]);
    std::thread::sleep(Duration::from_millis(700));
    signal_children(a.id(), "-KILL");
    let _ = finish(a);
    std::thread::sleep(Duration::from_millis(300));
    let a2 = server.worker(Path::new(ROOT), &["--threads", "1"]);
    let (ok, log) = server.wait();
    assert!(ok, "{log}");
    assert!(finish(b).0 && finish(a2).0);
    assert!(
        read(&out) == want,
        "the image differs after leaving and rejoining"
    );
}

#[test]
fn with_every_worker_gone_the_server_waits_then_stops_with_a_checkpoint() {
    let dir = temp_dir("fault-gone");
    let want = reference(&dir);
    let ck = dir.join("out.ckpt");
    let c = ck.to_str().unwrap().to_string();
    let (server, out, _) = serve(
        &dir,
        &[
            "--worker-wait",
            "2",
            "--checkpoint",
            &c,
            "--checkpoint-every",
            "0.2",
        ],
    );
    let a = server.worker(Path::new(ROOT), &["--threads", "1"]);
    wait_for_checkpoint(&ck, None);
    signal_children(a.id(), "-KILL");
    let _ = finish(a);
    wait_until(&server, |l| l.contains("dropped"), "the worker leave");
    // Waiting costs nothing: no spinning.
    let cpu0 = cpu_seconds(server.child.id());
    std::thread::sleep(Duration::from_millis(1000));
    let cpu1 = cpu_seconds(server.child.id());
    let t0 = Instant::now();
    let (ok, log) = server.wait();
    assert!(!ok, "the server succeeded without workers: {log}");
    assert!(t0.elapsed() < Duration::from_secs(10), "it hung");
    assert!(
        cpu1 - cpu0 < 0.1,
        "the waiting server used {} s of CPU",
        cpu1 - cpu0
    );
    assert!(
        log.contains("no worker for 2 s (--worker-wait); the checkpoint")
            && log.contains(&format!("--resume {c}")),
        "{log}"
    );
    assert!(!out.exists());
    // Resumed with a new worker: the same bytes.
    let (server, out, _) = serve(&dir, &["--checkpoint", &c, "--resume", &c]);
    let a = server.worker(Path::new(ROOT), &["--threads", "2"]);
    let (ok, log) = server.wait();
    assert!(ok, "{log}");
    assert!(finish(a).0);
    assert!(read(&out) == want, "the resumed image differs");
}

#[cfg(feature = "mpi")]
#[test]
fn an_mpi_rank_that_dies_ends_the_job_clearly_and_leaves_a_checkpoint() {
    let dir = temp_dir("fault-mpi");
    let want = reference(&dir);
    let out = dir.join("out.exr");
    let ck = dir.join("out.ckpt");
    let (o, c) = (out.to_str().unwrap(), ck.to_str().unwrap());
    let job = mpi_checkpointing(3, SCENE, &ARGS, &out, &ck);
    let rank1 = find_rank(1, o);
    kill(rank1, "-KILL");
    let t0 = Instant::now();
    let (ok, err) = finish(job);
    assert!(!ok, "mpirun reports the lost rank");
    assert!(t0.elapsed() < Duration::from_secs(60), "the job hung");
    // The launcher names the rank and how it died; rank 0 says where the render is.
    assert!(
        err.contains("rank 1") && err.contains("signal 9"),
        "the message does not name the dead rank: {err}"
    );
    assert!(
        err.contains(&format!("resume it with --resume {c}")),
        "rank 0 does not say how to resume: {err}"
    );
    assert!(!out.exists());
    assert!(ck.exists(), "no checkpoint to resume from: {err}");
    mpi_render_ok(
        3,
        SCENE,
        &out,
        &[
            &["--threads", "1", "--checkpoint", c, "--resume", c][..],
            &ARGS[..],
        ]
        .concat(),
    );
    assert!(read(&out) == want, "the resumed image differs");
}
