//! Distributed rendering: the same bytes through every transport and rank count, workers that
//! join late or whose files differ, and peers that send garbage.
use crate::common;
use common::*;
use std::path::{Path, PathBuf};

/// A small render: 64x48 at 9 spp.
const SMALL: [&str; 4] = ["--size", "64x48", "--spp", "9"];
const CORNELL: &str = "scenes/cornell.toml";

fn render(out: &Path, extra: &[&str]) {
    cli_render(CORNELL, out, &[&SMALL[..], extra].concat());
}

/// `distray serve` with `workers` TCP workers, every one of which takes part (`--wait-workers`;
/// a worker joining mid-render has its own test below: this render is too short for one).
fn render_tcp(out: &Path, extra: &[&str], workers: usize) -> String {
    tcp_render(CORNELL, out, &[&SMALL[..], extra].concat(), workers)
}

/// `mpirun -np N distray render` of the small Cornell render to `out`, with `extra` flags.
#[cfg(feature = "mpi")]
fn mpi_render_small(
    np: usize,
    out: &Path,
    extra: &[&str],
    envs: &[(&str, &str)],
) -> std::process::Output {
    mpi_render(np, CORNELL, out, &[&SMALL[..], extra].concat(), envs)
}

#[cfg(feature = "mpi")]
fn render_mpi(np: usize, out: &Path, extra: &[&str]) {
    mpi_render_ok(np, CORNELL, out, &[&SMALL[..], extra].concat());
}

#[test]
fn every_transport_and_rank_count_gives_the_same_bytes() {
    let d = temp_dir("transports");
    for integrator in ["path", "whitted"] {
        for ext in ["exr", "png"] {
            let out = |tag: &str| d.join(format!("{integrator}-{tag}.{ext}"));
            let flags = ["--integrator", integrator];
            let reference: PathBuf = out("t1");
            render(&reference, &[&flags[..], &["--threads", "1"]].concat());
            let mut others = vec![];
            let t2 = out("t2");
            render(&t2, &[&flags[..], &["--threads", "2"]].concat());
            others.push(("render --threads 2", t2));
            for workers in 1..=3 {
                let p = out(&format!("tcp{workers}"));
                render_tcp(&p, &flags, workers);
                others.push(("serve", p));
            }
            #[cfg(feature = "mpi")]
            for np in [2, 3, 4] {
                let p = out(&format!("mpi{np}"));
                render_mpi(np, &p, &flags);
                others.push(("mpirun", p));
            }
            assert_same_bytes(&format!("{integrator} {ext}"), &reference, &others);
        }
    }
    // A different seed changes the bytes, so the comparison above can fail.
    let other = d.join("seed.exr");
    render(&other, &["--seed", "7", "--integrator", "whitted"]);
    assert_ne!(read(&other), read(&d.join("whitted-t1.exr")));
}

/// Groups of ranks under leaders (`--group-size`) give the bytes of a local render, for both
/// integrators and with the ranks of no group beside the groups; rank 0 then serves the
/// leaders, not every rank.
#[cfg(feature = "mpi")]
#[test]
fn mpi_groups_give_the_same_bytes_as_a_local_render() {
    let d = temp_dir("groups");
    for integrator in ["path", "whitted"] {
        let reference = d.join(format!("{integrator}-local.exr"));
        render(&reference, &["--integrator", integrator, "--threads", "1"]);
        // np 8 in groups of 3: leaders 1 and 4, rank 7 alone; np 16 in pairs: 7 leaders and 15.
        for (np, size, served) in [(8, "3", 3), (16, "2", 8)] {
            let out = d.join(format!("{integrator}-np{np}-g{size}.exr"));
            let stats = d.join(format!("{integrator}-np{np}-g{size}.json"));
            let o = mpi_render_small(
                np,
                &out,
                &[
                    "--integrator",
                    integrator,
                    "--group-size",
                    size,
                    "--stats",
                    stats.to_str().unwrap(),
                ],
                &[],
            );
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(o.status.success(), "np {np}, groups of {size}: {err}");
            assert!(err.contains(&format!("in groups of {size}")), "{err}");
            assert!(
                read(&out) == read(&reference),
                "{integrator}: np {np} in groups of {size} differs from the local render"
            );
            let json: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
            assert_eq!(json["ranks"], np, "{json}");
            let workers = json["workers"].as_array().unwrap();
            assert_eq!(workers.len(), served, "{json}");
            let groups = workers.iter().filter(|w| {
                let name = w["name"].as_str().unwrap();
                name.contains("group of rank")
            });
            assert_eq!(groups.count(), served - 1, "{json}");
        }
    }
}

/// `--group-size 1` names no leader and is refused on every rank; outside MPI the flag has no
/// ranks to group and is refused too.
#[test]
fn a_group_size_that_cannot_be_used_is_refused() {
    let d = temp_dir("groups-bad");
    let out = d.join("x.exr");
    let o = distray_cmd(60)
        .current_dir(ROOT)
        .args(["render", CORNELL, "--quiet", "--group-size", "2", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--group-size"), "{err}");
    #[cfg(feature = "mpi")]
    {
        let o = mpi_render_small(3, &out, &["--group-size", "1"], &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{err}");
        assert!(err.contains("--group-size 1: use 0"), "{err}");
    }
    assert!(!out.exists());
}

#[test]
fn a_worker_joining_mid_render_takes_work() {
    let d = temp_dir("late");
    let out = d.join("late.exr");
    let stats = d.join("late.json");
    // About 2 s of work for one thread.
    let args = [
        "--size",
        "160x120",
        "--spp",
        "128",
        "-o",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ];
    let server = Server::start(Path::new(ROOT), "scenes/cornell.toml", &args);
    let first = server.worker(Path::new(ROOT), &["--threads", "1"]);
    // Wait until the first worker is rendering, then join.
    let t0 = std::time::Instant::now();
    while !server.log().contains("waiting for workers") && t0.elapsed().as_secs() < 30 {
        std::thread::yield_now();
    }
    std::thread::sleep(std::time::Duration::from_millis(400));
    let second = server.worker(Path::new(ROOT), &["--threads", "1"]);
    let (ok, log) = server.wait();
    assert!(ok, "{log}");
    assert!(finish(first).0 && finish(second).0);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let workers = json["workers"].as_array().unwrap();
    assert_eq!(workers.len(), 2, "{json}");
    for w in workers {
        assert!(
            w["tasks"].as_u64().unwrap() > 0,
            "a worker did nothing: {json}"
        );
    }
    assert_eq!(json["transport"], "tcp");
    assert_eq!(json["ranks"], 3);
    assert!(json["server_cpu_seconds"].as_f64().unwrap() > 0.0);
    // Every pixel came back once at least, 18 bytes each (an RGB sum in f32, a spread in bf16).
    assert!(json["bytes_received"].as_u64().unwrap() >= 160 * 120 * 18);
    // And the image is the local one.
    let local = d.join("local.exr");
    cli_render(CORNELL, &local, &["--size", "160x120", "--spp", "128"]);
    assert!(read(&local) == read(&out), "the late-join render differs");
}

/// Copies the Cornell scene, camera and meshes under `dir`, keeping their relative layout.
fn copy_cornell(dir: &Path) {
    for sub in ["scenes/assets/cornell", "cameras"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    for f in ["scenes/cornell.toml", "cameras/cornell.toml"] {
        std::fs::copy(Path::new(ROOT).join(f), dir.join(f)).unwrap();
    }
    for e in std::fs::read_dir(Path::new(ROOT).join("scenes/assets/cornell")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(
            e.path(),
            dir.join("scenes/assets/cornell").join(e.file_name()),
        )
        .unwrap();
    }
}

#[test]
fn a_worker_whose_files_differ_is_refused_and_the_file_named() {
    let (server_dir, bad_dir) = cornell_copies("hash");
    let out = server_dir.join("out.exr");
    let mut args = SMALL.to_vec();
    args.extend(["-o", out.to_str().unwrap()]);
    let server = Server::start(&server_dir, "scenes/cornell.toml", &args);
    // With --no-fetch: a worker that fetches takes the server's version (tests/it/fetch.rs).
    let (ok, err) = finish(server.worker(&bad_dir, &["--threads", "1", "--no-fetch"]));
    assert!(!ok, "the worker with different files rendered");
    assert!(
        err.contains("scenes/assets/cornell/large-box.obj") && err.contains("differs"),
        "the worker does not name the file: {err}"
    );
    // The server said which worker and which file, and is still waiting for a good one.
    let t0 = std::time::Instant::now();
    while !server.log().contains("dropped") && t0.elapsed().as_secs() < 30 {
        std::thread::yield_now();
    }
    let log = server.log();
    assert!(
        log.contains("worker") && log.contains("large-box.obj") && log.contains("differs"),
        "{log}"
    );
    let good = server.worker(&server_dir, &["--threads", "2"]);
    let (ok, log) = server.wait();
    assert!(ok, "{log}");
    assert!(finish(good).0);
    assert!(out.exists());
}

#[test]
fn work_without_a_server_fails_with_a_clear_message() {
    // A port nobody listens on: bind, note the port, close.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let out = distray_cmd(60)
        .args(["work", "--connect", &format!("127.0.0.1:{port}")])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot connect to 127.0.0.1:"), "{err}");
}

#[cfg(not(feature = "mpi"))]
#[test]
fn an_mpi_launch_of_a_build_without_mpi_says_how_to_fix_it() {
    let out = distray_cmd(60)
        .current_dir(ROOT)
        .env("OMPI_COMM_WORLD_SIZE", "3")
        .args(["render", "scenes/cornell.toml", "-o", "/dev/null.png"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--features mpi"), "{err}");
}

#[cfg(all(feature = "mpi", feature = "test-hooks"))]
#[test]
fn a_panic_on_a_rank_aborts_the_whole_job() {
    let d = temp_dir("panic");
    let out = d.join("p.exr");
    let t0 = std::time::Instant::now();
    let o = mpi_render_small(3, &out, &[], &[("DISTRAY_TEST_PANIC_TASK", "2")]);
    assert!(!o.status.success());
    assert_ne!(o.status.code(), Some(124), "the job hung until the timeout");
    assert!(t0.elapsed().as_secs() < 120);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("task 2 panics"), "{err}");
    assert!(err.contains("aborting the MPI job"), "{err}");
    assert!(!out.exists());
}

/// Copies the Cornell scene into two folders, the second with one mesh changed by a comment.
fn cornell_copies(tag: &str) -> (PathBuf, PathBuf) {
    let good = temp_dir(&format!("{tag}-good"));
    let bad = temp_dir(&format!("{tag}-bad"));
    copy_cornell(&good);
    copy_cornell(&bad);
    let mesh = bad.join("scenes/assets/cornell/large-box.obj");
    let text = std::fs::read_to_string(&mesh).unwrap();
    std::fs::write(&mesh, format!("{text}# edited\n")).unwrap();
    (good, bad)
}

/// A rank that reads its own disk (`DISTRAY_MPI_LOAD=disk`) and finds a file different from
/// rank 0's is refused, named, and the render goes on without it. With the broadcast (the
/// default) the rank's disk does not matter: it takes part and the image is the same.
#[cfg(feature = "mpi")]
#[test]
fn an_mpi_rank_whose_files_differ_is_refused_and_the_render_goes_on() {
    let (good, bad) = cornell_copies("mpihash");
    let out = good.join("o.exr");
    let stats = good.join("o.json");
    let reference = good.join("r.exr");
    render(&reference, &[]);
    let mut args = vec!["render", "scenes/cornell.toml", "--quiet"];
    args.extend(SMALL);
    args.extend([
        "-o",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ]);
    for load in ["disk", "broadcast"] {
        // Two app contexts: ranks 0 and 1 in the good copy, rank 2 in the bad one.
        let mut c = std::process::Command::new("timeout");
        strip_launcher_env(&mut c);
        c.args(["300", "mpirun", "--oversubscribe", "-np", "2", "-wdir"])
            .arg(&good)
            .arg(env!("CARGO_BIN_EXE_distray"))
            .args(&args)
            .args([":", "-np", "1", "-wdir"])
            .arg(&bad)
            .arg(env!("CARGO_BIN_EXE_distray"))
            .args(&args)
            .env("DISTRAY_MPI_LOAD", load)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
        let o = c.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{load}: {err}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let dropped = json["dropped_workers"].as_array().map_or(0, Vec::len);
        if load == "disk" {
            assert!(
                err.contains("worker rank 2 dropped")
                    && err.contains("scenes/assets/cornell/large-box.obj")
                    && err.contains("differs"),
                "the server does not name the rank and the file: {err}"
            );
            assert_eq!(dropped, 1, "{json}");
        } else {
            assert_eq!(dropped, 0, "{json}\n{err}");
            assert_eq!(json["workers"].as_array().unwrap().len(), 2, "{json}");
        }
        assert!(
            read(&reference) == read(&out),
            "{load}: the render differs from the local one"
        );
    }
}

/// Under a group leader, a rank whose files differ is left out as rank 0 leaves one out: the
/// leader names the rank and the file, and its group renders on without it.
#[cfg(feature = "mpi")]
#[test]
fn a_rank_whose_files_differ_is_left_out_of_its_group() {
    let (good, bad) = cornell_copies("mpihash-group");
    let out = good.join("o.exr");
    let reference = good.join("r.exr");
    render(&reference, &[]);
    let mut args = vec![
        "render",
        "scenes/cornell.toml",
        "--quiet",
        "--group-size",
        "3",
    ];
    args.extend(SMALL);
    args.extend(["-o", out.to_str().unwrap()]);
    // Ranks 0-2 in the good copy, rank 3 (the second of rank 1's group) in the bad one.
    let mut c = std::process::Command::new("timeout");
    strip_launcher_env(&mut c);
    c.args(["300", "mpirun", "--oversubscribe", "-np", "3", "-wdir"])
        .arg(&good)
        .arg(env!("CARGO_BIN_EXE_distray"))
        .args(&args)
        .args([":", "-np", "1", "-wdir"])
        .arg(&bad)
        .arg(env!("CARGO_BIN_EXE_distray"))
        .args(&args)
        .env("DISTRAY_MPI_LOAD", "disk")
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    let o = c.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("rank 3 takes no part")
            && err.contains("scenes/assets/cornell/large-box.obj")
            && err.contains("differs"),
        "the leader does not name the rank and the file: {err}"
    );
    assert!(
        read(&reference) == read(&out),
        "the render differs from the local one"
    );
}

/// The scene's files are read by rank 0 alone and broadcast: worker ranks started in an empty
/// folder render the local bytes (OBJ, MTL, PNG textures and PLY; glTF with its buffer).
#[cfg(feature = "mpi")]
#[test]
fn mpi_workers_in_an_empty_folder_get_the_files_from_rank_0() {
    let d = temp_dir("mpibcast");
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    for scene in [
        CORNELL,
        "scenes/dist_texture_test.toml",
        "scenes/cornell.gltf",
    ] {
        let local = d.join("local.exr");
        cli_render(scene, &local, &SMALL);
        let out = d.join("mpi.exr");
        let stats = d.join("mpi.json");
        let args = [
            &["render", scene, "--quiet", "-o", out.to_str().unwrap()][..],
            &SMALL[..],
            &["--stats", stats.to_str().unwrap()][..],
        ]
        .concat();
        let mut c = std::process::Command::new("timeout");
        strip_launcher_env(&mut c);
        let bin = env!("CARGO_BIN_EXE_distray");
        c.arg("300")
            .args(["mpirun", "--oversubscribe", "-np", "1", "--wdir", ROOT, bin])
            .args(&args)
            .args([":", "-np", "2", "--wdir", empty.to_str().unwrap(), bin])
            .args(&args)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
        let o = c.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{scene}: {err}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let workers = json["workers"].as_array().unwrap();
        assert_eq!(workers.len(), 2, "{scene}: {json}\n{err}");
        assert!(
            json["dropped_workers"]
                .as_array()
                .is_none_or(|d| d.is_empty()),
            "{json}"
        );
        assert_same_bytes(
            scene,
            &local,
            &[("mpirun, workers in an empty folder", out.clone())],
        );
    }
}

/// `mpirun -np 2` on a workstation: Open MPI binds its two ranks to one core each, so the one
/// worker would render on one core while rank 0 idles on the other. The worker widens its
/// binding to the node's cores, says so, and renders on all of them.
#[cfg(feature = "mpi")]
#[test]
fn mpirun_np_2_renders_on_every_core_despite_a_one_core_binding() {
    let d = temp_dir("mpibind");
    let out = d.join("b.exr");
    let stats = d.join("b.json");
    // Bind to cores explicitly: what Open MPI does by default for two ranks.
    let env = [("OMPI_MCA_hwloc_base_binding_policy", "core")];
    let o = mpi_render_small(2, &out, &["--stats", stats.to_str().unwrap()], &env);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let cores = std::thread::available_parallelism().unwrap().get();
    let workers = json["workers"].as_array().unwrap();
    assert_eq!(workers.len(), 1);
    assert_eq!(workers[0]["threads"], cores, "{json}\n{err}");
    if cores > 1 {
        assert!(
            err.contains("rank 1: the launcher bound this rank to 1 CPU(s)")
                && err.contains(&format!("it now runs on all {cores}"))
                && err.contains("--bind-to none"),
            "{err}"
        );
    }
    // Unbound, nothing is said.
    let env = [("OMPI_MCA_hwloc_base_binding_policy", "none")];
    let o = mpi_render_small(2, &out, &[], &env);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && !err.contains("launcher bound"),
        "{err}"
    );
}

#[cfg(feature = "mpi")]
#[test]
fn mpi_stats_name_the_transport_ranks_and_workers() {
    let d = temp_dir("mpistats");
    let out = d.join("s.exr");
    let stats = d.join("s.json");
    let o = mpi_render_small(3, &out, &["--stats", stats.to_str().unwrap()], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(json["transport"], "mpi");
    assert_eq!(json["ranks"], 3);
    let workers = json["workers"].as_array().unwrap();
    assert_eq!(workers.len(), 2);
    // Two ranks share two cores: one render thread each by default.
    assert!(workers.iter().all(|w| w["threads"] == 1), "{json}");
    let pixels: u64 = workers.iter().map(|w| w["pixels"].as_u64().unwrap()).sum();
    assert_eq!(pixels, 64 * 48);
}

#[test]
fn in_process_workers_give_the_film_of_one() {
    use distray::dist::{render_local, render_local_workers};
    use distray::render::Settings;
    use distray::scene::{Camera, load_scene};
    let loaded = load_scene(&Path::new(ROOT).join("scenes/cornell.toml"), None).unwrap();
    let mut s = Settings::from_scene(&loaded.defaults);
    s.width = 48;
    s.height = 40;
    s.spp = 5;
    let cam = Camera::new(&loaded.camera, s.width, s.height).unwrap();
    let (one, _) = render_local(&loaded.scene, &cam, &s, 1, &|_| {}).unwrap();
    // Any number of threads gives the same sums and sums of squares, bit for bit.
    let (threads, _) = render_local(&loaded.scene, &cam, &s, 3, &|_| {}).unwrap();
    assert!(
        one.pixels == threads.pixels,
        "sums and sums of squares must match bit for bit"
    );
    let (three, report) = render_local_workers(
        &loaded.scene,
        &cam,
        &s,
        &[1, 2, 1],
        &distray::dist::ServeOptions::plain(&|_, _| {}),
    )
    .unwrap();
    assert_eq!(one.pixels, three.pixels);
    assert_eq!(report.workers.len(), 3);
    assert_eq!(
        report.workers.iter().map(|w| w.pixels).sum::<u64>(),
        48 * 40
    );
}
