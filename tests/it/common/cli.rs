//! Renders through the binary: `render` in-process threads, `serve` + `work` over TCP and
//! `mpirun`, each of any scene of the repository, for byte-for-byte comparisons.
use super::{Server, distray_cmd, finish};
use std::path::{Path, PathBuf};

/// The repository root: scene paths are relative to it.
pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The smallest render worth a run: 8×8 at one sample per pixel.
pub const TINY: [&str; 4] = ["--size", "8x8", "--spp", "1"];

/// The Cornell box scene's full path.
pub fn cornell_path() -> String {
    format!("{ROOT}/scenes/cornell.toml")
}

pub fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Asserts that each of `others` (how it was rendered, its file) holds the bytes of
/// `reference`, rendered with `render --threads 1`; `what` names the case.
pub fn assert_same_bytes(what: &str, reference: &Path, others: &[(&str, PathBuf)]) {
    let want = read(reference);
    for (how, p) in others {
        assert!(
            read(p) == want,
            "{what}: {how} ({}) differs from render --threads 1",
            p.display()
        );
    }
}

/// `distray render SCENE --quiet ARGS -o OUT`.
pub fn cli_render(scene: &str, out: &Path, args: &[&str]) {
    let st = distray_cmd(300)
        .current_dir(ROOT)
        .args(["render", scene, "--quiet"])
        .args(args)
        .arg("-o")
        .arg(out)
        .status()
        .unwrap();
    assert!(st.success(), "render {scene} {args:?}");
}

/// `distray serve SCENE ARGS -o OUT` with `workers` TCP workers of one thread, every one of
/// which takes part (`--wait-workers`). Returns the server's log.
pub fn tcp_render(scene: &str, out: &Path, args: &[&str], workers: usize) -> String {
    let mut all: Vec<&str> = args.to_vec();
    let n = workers.to_string();
    all.extend(["--wait-workers", &n]);
    let o = out.to_str().unwrap();
    all.extend(["-o", o]);
    let server = Server::start(Path::new(ROOT), scene, &all);
    let mut children = Vec::new();
    for _ in 0..workers {
        children.push(server.worker(Path::new(ROOT), &["--threads", "1"]));
    }
    let (ok, log) = server.wait();
    assert!(ok, "serve {scene} failed: {log}");
    for c in children {
        let (ok, err) = finish(c);
        assert!(ok, "a worker failed: {err}");
    }
    log
}

/// `timeout SECS mpirun --oversubscribe -np N distray ARGS` in the repository root, allowed
/// to run as root, without the launcher variables of any job this test runs in.
#[cfg(feature = "mpi")]
fn mpirun_cmd(timeout_secs: u32, np: usize, args: &[&str]) -> std::process::Command {
    let mut c = std::process::Command::new("timeout");
    super::strip_launcher_env(&mut c);
    c.current_dir(ROOT)
        .arg(timeout_secs.to_string())
        .args(["mpirun", "--oversubscribe", "-np", &np.to_string()])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .arg(env!("CARGO_BIN_EXE_distray"))
        .args(args);
    c
}

/// `timeout 300 mpirun --oversubscribe -np N distray ARGS` in the repository root.
#[cfg(feature = "mpi")]
pub fn mpirun(np: usize, args: &[&str], envs: &[(&str, &str)]) -> std::process::Output {
    let mut c = mpirun_cmd(300, np, args);
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().unwrap()
}

/// `mpirun -np N distray render SCENE --quiet ARGS -o OUT`.
#[cfg(feature = "mpi")]
pub fn mpi_render(
    np: usize,
    scene: &str,
    out: &Path,
    args: &[&str],
    envs: &[(&str, &str)],
) -> std::process::Output {
    let mut all = vec!["render", scene, "--quiet"];
    all.extend(args);
    all.extend(["-o", out.to_str().unwrap()]);
    mpirun(np, &all, envs)
}

/// [`mpi_render`], which must succeed.
#[cfg(feature = "mpi")]
pub fn mpi_render_ok(np: usize, scene: &str, out: &Path, args: &[&str]) {
    let o = mpi_render(np, scene, out, args, &[]);
    assert!(
        o.status.success(),
        "mpirun -np {np} {scene}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The pid of the distray that is MPI rank `rank` of the job whose command line holds `marker`.
#[cfg(feature = "mpi")]
pub fn find_rank(rank: u32, marker: &str) -> u32 {
    let want = format!("OMPI_COMM_WORLD_RANK={rank}");
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .find(|pid| {
            let env = std::fs::read(format!("/proc/{pid}/environ")).unwrap_or_default();
            let exe = std::fs::read_link(format!("/proc/{pid}/exe")).unwrap_or_default();
            exe.ends_with("distray")
                && env.split(|b| *b == 0).any(|v| v == want.as_bytes())
                && std::fs::read_to_string(format!("/proc/{pid}/cmdline"))
                    .unwrap_or_default()
                    .contains(marker)
        })
        .unwrap_or_else(|| panic!("rank {rank} is not running"))
}

/// `timeout 120 mpirun --oversubscribe -np N distray ARGS` in the repository root, started
/// in the background with its stderr piped.
#[cfg(feature = "mpi")]
pub fn mpirun_spawn(np: usize, args: &[&str]) -> std::process::Child {
    mpirun_cmd(120, np, args)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// `mpirun -np N distray render SCENE --quiet --threads 1 ARGS -o OUT --checkpoint CK
/// --checkpoint-every 0.2`, started in the background ([`mpirun_spawn`]); returns once its
/// first checkpoint is written.
#[cfg(feature = "mpi")]
pub fn mpi_checkpointing(
    np: usize,
    scene: &str,
    args: &[&str],
    out: &Path,
    ck: &Path,
) -> std::process::Child {
    let (o, c) = (out.to_str().unwrap(), ck.to_str().unwrap());
    let mut all = vec!["render", scene, "--quiet", "--threads", "1"];
    all.extend(args);
    all.extend(["-o", o, "--checkpoint", c, "--checkpoint-every", "0.2"]);
    let job = mpirun_spawn(np, &all);
    super::wait_for_checkpoint(ck, None);
    job
}

/// `kill SIGNAL PID`, which must succeed (the MPI fault tests kill ranks).
#[cfg(feature = "mpi")]
pub fn kill(pid: u32, signal: &str) {
    let st = std::process::Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill {signal} {pid}");
}
