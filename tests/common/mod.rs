//! Shared helpers for integration tests: scenes written to fresh temporary folders.
#![allow(dead_code)]
use distray::render::{Film, RenderStats, Settings, render_local};
use distray::scene::{Camera, LoadedScene, load_scene};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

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

/// Writes `scene.toml` and `camera.toml` into a fresh folder; returns the scene path.
pub fn write_scene(tag: &str, scene: &str, camera: &str) -> PathBuf {
    let d = temp_dir(tag);
    std::fs::write(d.join("camera.toml"), camera).unwrap();
    let p = d.join("scene.toml");
    std::fs::write(&p, format!("camera = \"camera.toml\"\n{scene}")).unwrap();
    p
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
    let (film, stats) = render_local(&loaded.scene, &cam, &s, threads, &|_| {});
    (loaded, s, film, stats)
}

/// Per-pixel mean and variance of the mean, channel `c`.
pub fn mean_and_var(film: &Film, spp: u32, i: usize, c: usize) -> (f64, f64) {
    let p = &film.pixels[i];
    let n = spp as f64;
    let m = p.sum[c] / n;
    let var = ((p.sum_sq[c] / n - m * m).max(0.0)) * n / (n - 1.0).max(1.0);
    (m, var / n)
}
