//! Shared helpers for integration tests: scenes written to fresh temporary folders.
use distray::cli::stats::RenderStats;
use distray::dist::render_local;
use distray::render::{Film, Settings};
use distray::scene::{Camera, LoadedScene, load_scene};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

pub mod cli;
pub mod fixtures;
pub mod gltf_quad;
#[allow(unused_imports)]
pub use cli::*;
#[allow(unused_imports)]
pub use fixtures::*;

/// A fresh, empty folder for one test.
pub fn temp_dir(tag: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    let d = std::env::temp_dir().join(format!(
        "distray-test-{}-{}-{}",
        tag,
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A fresh, empty folder ([`temp_dir`]) that is removed again when the guard drops.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        TempDir(temp_dir(tag))
    }

    /// The path of `name` in the folder.
    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Writes `bytes` to `name` in the folder; returns its path.
    pub fn write(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let path = self.path(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    /// The names of the files in the folder, sorted.
    pub fn names(&self) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes `scene.toml` and `camera.toml` into a fresh folder; returns the scene path.
pub fn write_scene(tag: &str, scene: &str, camera: &str) -> PathBuf {
    let d = temp_dir(tag);
    std::fs::write(d.join("camera.toml"), camera).unwrap();
    let p = d.join("scene.toml");
    std::fs::write(&p, format!("camera = \"camera.toml\"\n{scene}")).unwrap();
    p
}

/// Writes a scene (as [`write_scene`]) that must be refused; returns the error's text.
pub fn load_error(tag: &str, scene: &str, camera: &str) -> String {
    match load_scene(&write_scene(tag, scene, camera), None) {
        Ok(_) => panic!("{tag}: accepted:\n{scene}"),
        Err(e) => e.to_string(),
    }
}

/// A camera at `pos` looking at `at`, +y up unless looking along y.
pub fn camera(pos: [f32; 3], at: [f32; 3], fov: f32) -> String {
    let up = if (pos[0] - at[0]).abs() < 1e-6 && (pos[2] - at[2]).abs() < 1e-6 {
        "[0, 0, -1]"
    } else {
        "[0, 1, 0]"
    };
    format!("position = {pos:?}\nlook_at = {at:?}\nup = {up}\nfov = {fov}\n")
}

/// Loads and renders with the scene's settings changed by `tweak`.
pub fn render(
    path: &Path,
    threads: usize,
    tweak: impl FnOnce(&mut Settings),
) -> (LoadedScene, Settings, Film, RenderStats) {
    let loaded = load_scene(path, None).unwrap_or_else(|e| panic!("{e}"));
    let mut s = Settings::from_scene(&loaded.defaults);
    tweak(&mut s);
    let cam = Camera::new(&loaded.camera, s.width, s.height).unwrap();
    let (film, report) =
        render_local(&loaded.scene, &cam, &s, threads, &|_| {}).expect("the render finishes");
    (loaded, s, film, RenderStats::new(&s, &report))
}

/// Per-pixel mean and variance of the mean, channel `c` (the library's estimate).
pub fn mean_and_var(film: &Film, spp: u32, i: usize, c: usize) -> (f64, f64) {
    let (m, v) = distray::render::film::mean_and_variance(&film.pixels[i], spp);
    (m[c], v[c])
}

/// Asserts that every pixel of `image` is finite and not negative.
pub fn assert_finite(image: &distray::image::RgbImage, what: &str) {
    assert!(
        image
            .pixels
            .iter()
            .flatten()
            .all(|v| v.is_finite() && *v >= 0.0),
        "{what}: a pixel is not finite"
    );
}

/// The whole image's sum of pixel means in channel `c`, and its variance.
pub fn image_total(film: &Film, spp: u32, c: usize) -> (f64, f64) {
    (0..film.pixels.len()).fold((0.0, 0.0), |(m, v), i| {
        let (mi, vi) = mean_and_var(film, spp, i, c);
        (m + mi, v + vi)
    })
}

/// The image's mean in channel `c` (over its pixels' means), and the standard deviation of
/// that mean.
pub fn image_mean(film: &Film, spp: u32, c: usize) -> (f64, f64) {
    let (sum, var) = image_total(film, spp, c);
    let n = film.pixels.len() as f64;
    (sum / n, var.sqrt() / n)
}

/// Agreement of two estimates of one image, in `block`×`block` pixel blocks: for every block
/// and channel, z = (mean of A − mean of B) / σ, with σ² from both estimates' variances of the
/// mean. Returns (the worst |z| with its block and channel, the mean z²).
/// `a` and `b` give each pixel's (mean, variance of the mean) for a channel.
pub fn block_agreement(
    width: u32,
    height: u32,
    block: u32,
    a: impl Fn(usize, usize) -> (f64, f64),
    b: impl Fn(usize, usize) -> (f64, f64),
) -> ((f64, u32, u32, usize), f64) {
    let mut worst = (0.0f64, 0, 0, 0);
    let (mut z2, mut n_blocks) = (0.0f64, 0usize);
    for by in (0..height).step_by(block as usize) {
        for bx in (0..width).step_by(block as usize) {
            for c in 0..3 {
                let (mut diff, mut var, mut n) = (0.0f64, 0.0f64, 0.0f64);
                for y in by..(by + block).min(height) {
                    for x in bx..(bx + block).min(width) {
                        let i = (y * width + x) as usize;
                        let (ma, va) = a(i, c);
                        let (mb, vb) = b(i, c);
                        diff += ma - mb;
                        var += va + vb;
                        n += 1.0;
                    }
                }
                let z = if var > 0.0 {
                    diff / var.sqrt()
                } else if diff.abs() < 1e-9 * n {
                    0.0
                } else {
                    f64::INFINITY
                };
                z2 += z * z;
                n_blocks += 1;
                if z.abs() > worst.0.abs() {
                    worst = (z, bx, by, c);
                }
            }
        }
    }
    (worst, z2 / n_blocks as f64)
}

/// Asserts that a [`block_agreement`] finds two images alike: no block off by 5σ, and a mean
/// z² under 2 (unbiased agreement gives about 1; a systematic error anywhere inflates it).
pub fn assert_blocks_agree(what: &str, (worst, mean_z2): ((f64, u32, u32, usize), f64)) {
    let (z, bx, by, c) = worst;
    assert!(
        z.abs() < 5.0,
        "{what}: block ({bx}, {by}) channel {c} differs by {z:.2}σ"
    );
    assert!(mean_z2 < 2.0, "{what}: mean block z² {mean_z2:.3}");
}

/// `timeout SECS distray ...`, without the MPI and Slurm variables of any job this test runs
/// in, so the child decides for itself whether it is an MPI rank.
pub fn distray_cmd(timeout_secs: u32) -> std::process::Command {
    let mut c = std::process::Command::new("timeout");
    c.arg(timeout_secs.to_string())
        .arg(env!("CARGO_BIN_EXE_distray"));
    strip_launcher_env(&mut c);
    c
}

/// Removes `OMPI_*`, `PMIX_*`, `PMI_*` and `SLURM_*` from a child's environment.
pub fn strip_launcher_env(c: &mut std::process::Command) {
    for (k, _) in std::env::vars_os() {
        let k = k.to_string_lossy().into_owned();
        if ["OMPI_", "PMIX_", "PMI_", "SLURM_"]
            .iter()
            .any(|p| k.starts_with(p))
        {
            c.env_remove(k);
        }
    }
}

/// A `distray serve` child on a free loopback port; its stderr is collected.
pub struct Server {
    pub child: std::process::Child,
    pub addr: String,
    stderr: std::sync::Arc<std::sync::Mutex<String>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    /// Starts `distray serve SCENE --listen 127.0.0.1:0 ARGS` in `dir` and waits for its address.
    pub fn start(dir: &Path, scene: &str, args: &[&str]) -> Server {
        use std::io::BufRead;
        let mut child = distray_cmd(300)
            .current_dir(dir)
            .args(["serve", scene, "--quiet", "--listen", "127.0.0.1:0"])
            .args(args)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let stderr = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
        let (tx, rx) = std::sync::mpsc::channel();
        let pipe = child.stderr.take().unwrap();
        let log = stderr.clone();
        let reader = std::thread::spawn(move || {
            for line in std::io::BufReader::new(pipe).lines() {
                let Ok(line) = line else { break };
                if let Some(a) = line.strip_prefix("distray: listening on ") {
                    let _ = tx.send(a.trim().to_string());
                }
                let mut l = log.lock().unwrap();
                l.push_str(&line);
                l.push('\n');
            }
        });
        let addr = rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("the server never listened: {}", stderr.lock().unwrap()));
        Server {
            child,
            addr,
            stderr,
            reader: Some(reader),
        }
    }

    /// Starts `distray work --connect ADDR ARGS` in `dir`.
    pub fn worker(&self, dir: &Path, args: &[&str]) -> std::process::Child {
        distray_cmd(300)
            .current_dir(dir)
            .args(["work", "--connect", &self.addr])
            .args(args)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    }

    /// What the server has printed so far.
    pub fn log(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// Waits for the server to exit; returns whether it succeeded and all it printed.
    pub fn wait(mut self) -> (bool, String) {
        let st = self.child.wait().unwrap();
        if let Some(r) = self.reader.take() {
            r.join().unwrap();
        }
        (st.success(), self.log())
    }
}

/// Runs `cmd`, which must succeed; `what` names the case. Returns its output.
pub fn assert_succeeds(cmd: &mut std::process::Command, what: &str) -> std::process::Output {
    let o = cmd.output().unwrap();
    assert!(
        o.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Runs `cmd`, which must fail with `needle` in its stderr; `what` names the case.
pub fn assert_fails_saying(cmd: &mut std::process::Command, needle: &str, what: &str) {
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{what} succeeded");
    assert!(err.contains(needle), "{what}: {err}");
}

/// Waits for a child and returns whether it succeeded, and its stderr.
pub fn finish(child: std::process::Child) -> (bool, String) {
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

pub fn modified(p: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

/// Waits (at most 60 s) until `p` exists and differs in time from `after`.
pub fn wait_for_checkpoint(p: &Path, after: Option<std::time::SystemTime>) {
    let start = std::time::Instant::now();
    while modified(p).is_none() || modified(p) == after {
        assert!(
            start.elapsed() < std::time::Duration::from_secs(60),
            "no checkpoint at {}",
            p.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Sends `signal` to the children of `pid` (the distray under `timeout`).
pub fn signal_children(pid: u32, signal: &str) {
    let st = std::process::Command::new("pkill")
        .args([signal, "-P", &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "pkill {signal} -P {pid}");
}
