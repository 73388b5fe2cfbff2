//! Load: 32 TCP workers of one thread each against one server on loopback, rendering the
//! Cornell box on however few cores the machine has. Nothing may be lost: the image is
//! byte-identical to a local render, every worker is accounted for, and the server's CPU
//! share and peak memory are reported (`scripts/bench-load.sh` gives the figures at full size).
use crate::common;
use common::*;
use std::path::Path;

const WORKERS: usize = 32;
const ARGS: [&str; 4] = ["--size", "128x96", "--spp", "64"];

#[test]
fn thirty_two_workers_lose_nothing() {
    let dir = temp_dir("load32");
    let want = dir.join("ref.exr");
    cli_render("scenes/cornell.toml", &want, &ARGS);
    let out = dir.join("out.exr");
    let st = dir.join("stats.json");
    let mut args = ARGS.to_vec();
    let wait = WORKERS.to_string();
    args.extend([
        "-o",
        out.to_str().unwrap(),
        "--stats",
        st.to_str().unwrap(),
        "--wait-workers",
        &wait,
    ]);
    let server = Server::start(Path::new(ROOT), "scenes/cornell.toml", &args);
    let workers: Vec<_> = (0..WORKERS)
        .map(|_| server.worker(Path::new(ROOT), &["--threads", "1"]))
        .collect();
    let (ok, log) = server.wait();
    assert!(ok, "{log}");
    for w in workers {
        let (ok, err) = finish(w);
        assert!(ok, "a worker failed: {err}");
    }
    assert!(read(&out) == read(&want), "32 workers gave another image");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&st).unwrap()).unwrap();
    let workers = s["workers"].as_array().unwrap();
    assert_eq!(workers.len(), WORKERS, "every worker is accounted for");
    assert!(s["dropped_workers"].as_array().unwrap().is_empty(), "{s}");
    assert_eq!(s["requeued_tasks"], 0);
    let pixels: u64 = workers.iter().map(|w| w["pixels"].as_u64().unwrap()).sum();
    assert_eq!(pixels, 128 * 96, "each pixel rendered exactly once");
    let cpu = s["server_cpu_seconds"].as_f64().unwrap();
    let secs = s["seconds"].as_f64().unwrap();
    let rss = s["server_peak_rss_bytes"].as_u64().unwrap();
    eprintln!(
        "32 workers: {secs:.2} s, {} tasks, server CPU {cpu:.3} s ({:.2}% of the render), peak RSS {:.1} MiB",
        s["tasks"],
        100.0 * cpu / secs,
        rss as f64 / (1 << 20) as f64
    );
    assert!(rss < 256 << 20, "server peak RSS {rss} bytes");
}
