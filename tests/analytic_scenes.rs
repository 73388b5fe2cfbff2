//! The analytic scenes of `scenes/analytic/` against their closed forms
//! (`distray::render::analytic`): every render agrees with the exact image within 4σ of its own
//! estimated noise, block by block and over the whole image, for each integrator the case
//! allows. And `distray converge --analytic` uses that exact image.
mod common;
use common::*;
use distray::render::analytic::exact_image;
use distray::render::{Film, Settings};
use distray::scene::desc::IntegratorKind;
use distray::scene::{Camera, load_scene};
use std::path::Path;

/// f32 accumulation of a zero-variance pixel (every sample the same value) still rounds:
/// allow 1e-6 of the value besides the noise.
const ROUNDING: f64 = 1e-6;

/// Renders `name` with `integrator` and compares it with its exact image: per 8×8 block and
/// channel, and over the whole image, |mean − exact| < 4σ.
fn check(name: &str, integrator: IntegratorKind, spp: u32) -> (Vec<[f32; 3]>, Film, Settings) {
    let path = format!("{ROOT}/scenes/analytic/{name}.toml");
    let loaded = load_scene(Path::new(&path), None).unwrap_or_else(|e| panic!("{e}"));
    let mut s = Settings::from_scene(&loaded.defaults);
    s.integrator = integrator;
    s.spp = spp;
    let cam = Camera::new(&loaded.camera, s.width, s.height).unwrap();
    let exact = exact_image(&loaded.scene, loaded.analytic.unwrap(), &cam, &s).unwrap();
    let (film, stats) =
        distray::dist::render_local(&loaded.scene, &cam, &s, 2, &|_| {}).expect("renders");
    assert_eq!(stats.dist.nan_samples, 0);
    let mut all = [(0.0f64, 0.0f64); 3];
    for by in (0..s.height).step_by(8) {
        for bx in (0..s.width).step_by(8) {
            for (c, total) in all.iter_mut().enumerate() {
                let (mut diff, mut var) = (0.0, 0.0);
                for y in by..(by + 8).min(s.height) {
                    for x in bx..(bx + 8).min(s.width) {
                        let i = (y * s.width + x) as usize;
                        let (m, v) = mean_and_var(&film, s.spp, i, c);
                        let e = exact.pixels[i][c] as f64;
                        diff += m - e;
                        var += v + (ROUNDING * e).powi(2);
                    }
                }
                total.0 += diff;
                total.1 += var;
                assert!(
                    diff.abs() <= 4.0 * var.sqrt(),
                    "{name} ({integrator:?}): block ({bx}, {by}) channel {c}: off by {diff:.3e}, σ {:.3e}",
                    var.sqrt()
                );
            }
        }
    }
    for (c, (diff, var)) in all.iter().enumerate() {
        assert!(
            diff.abs() <= 4.0 * var.sqrt(),
            "{name} ({integrator:?}) channel {c}: image off by {diff:.3e}, σ {:.3e}",
            var.sqrt()
        );
    }
    (exact.pixels, film, s)
}

#[test]
fn furnace_is_rho_times_the_environment() {
    let (exact, ..) = check("furnace", IntegratorKind::Path, 64);
    // The sphere fills the centre; the corner is sky.
    assert_eq!(exact[32 * 64 + 32], [0.6, 0.375, 0.15]);
    assert_eq!(exact[0], [0.75; 3]);
}

#[test]
fn point_lights_over_a_plane() {
    for integrator in [IntegratorKind::Path, IntegratorKind::Whitted] {
        check("point_over_plane", integrator, 16);
    }
}

#[test]
fn sphere_light_over_a_plane() {
    for integrator in [IntegratorKind::Path, IntegratorKind::Whitted] {
        check("sphere_light", integrator, 64);
    }
}

#[test]
fn interior_sphere_is_one_up_to_the_depth_cut() {
    // Path, max_depth 12: 11 terms of 0.5 + 0.25 + ... = 1 − 0.5^11 everywhere.
    let (exact, ..) = check("interior_sphere", IntegratorKind::Path, 64);
    let want = 1.0 - 0.5f64.powi(11);
    for p in &exact {
        assert!((p[0] as f64 - want).abs() < 1e-6, "{p:?}");
    }
    // Whitted: direct light only, 0.5.
    let (exact, ..) = check("interior_sphere", IntegratorKind::Whitted, 4);
    assert!(exact.iter().all(|p| (p[0] - 0.5).abs() < 1e-6));
}

/// The checks can fail: the furnace's closed form against a render with a darker sphere.
#[test]
fn a_wrong_albedo_is_caught() {
    let path = format!("{ROOT}/scenes/analytic/furnace.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("../../cameras", &format!("{ROOT}/cameras"));
    let wrong = write_scene(
        "wrong",
        &text
            .replace("camera = ", "# camera = ")
            .replace("[0.8, 0.5, 0.2]", "[0.79, 0.5, 0.2]"),
        &std::fs::read_to_string(format!("{ROOT}/cameras/analytic/furnace.toml")).unwrap(),
    );
    let right = load_scene(Path::new(&path), None).unwrap();
    let loaded = load_scene(&wrong, None).unwrap();
    let s = Settings::from_scene(&loaded.defaults);
    let cam = Camera::new(&loaded.camera, s.width, s.height).unwrap();
    let exact = exact_image(&right.scene, right.analytic.unwrap(), &cam, &s).unwrap();
    let (film, _) = distray::dist::render_local(&loaded.scene, &cam, &s, 2, &|_| {}).unwrap();
    let centre = (32 * 64 + 32) as usize;
    let (m, v) = mean_and_var(&film, s.spp, centre, 0);
    let e = exact.pixels[centre][0] as f64;
    assert!((m - e).abs() > 4.0 * (v + (ROUNDING * e).powi(2)).sqrt());
}

#[test]
fn cases_refuse_scenes_they_do_not_describe() {
    let path = format!("{ROOT}/scenes/analytic/furnace.toml");
    let loaded = load_scene(Path::new(&path), None).unwrap();
    let mut s = Settings::from_scene(&loaded.defaults);
    s.integrator = IntegratorKind::Whitted;
    let cam = Camera::new(&loaded.camera, s.width, s.height).unwrap();
    let e = exact_image(&loaded.scene, loaded.analytic.unwrap(), &cam, &s).unwrap_err();
    assert!(e.contains("path tracer"), "{e}");
    // A sphere light dipping below the plane's horizon is not covered.
    let text = std::fs::read_to_string(format!("{ROOT}/scenes/analytic/sphere_light.toml"))
        .unwrap()
        .replace("camera = ", "# camera = ")
        .replace("center = [0, 1.5, 0]", "center = [0, 0.3, 0]");
    let low = write_scene(
        "low",
        &text,
        &std::fs::read_to_string(format!("{ROOT}/cameras/analytic/sphere_light.toml")).unwrap(),
    );
    let loaded = load_scene(&low, None).unwrap();
    let s = Settings::from_scene(&loaded.defaults);
    let cam = Camera::new(&loaded.camera, s.width, s.height).unwrap();
    let e = exact_image(&loaded.scene, loaded.analytic.unwrap(), &cam, &s).unwrap_err();
    assert!(e.contains("horizon"), "{e}");
}

#[test]
fn converge_analytic_writes_its_rows_and_refuses_other_scenes() {
    let dir = temp_dir("conv-analytic");
    let csv = dir.join("conv.csv");
    let out = distray_cmd(120)
        .current_dir(ROOT)
        .args([
            "converge",
            "scenes/analytic/interior_sphere.toml",
            "--analytic",
        ])
        .args(["--spp", "4,16", "--threads", "2", "-o"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(5).map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 2);
    // relMSE against the closed form falls roughly as 1/spp, and tracks the estimate.
    assert!(rows[1][3] < rows[0][3] / 2.0, "{text}");
    for r in &rows {
        assert!(r[3] < 3.0 * r[4] && r[4] < 3.0 * r[3], "{text}");
    }
    let out = distray_cmd(60)
        .current_dir(ROOT)
        .args([
            "converge",
            "scenes/cornell.toml",
            "--analytic",
            "--spp",
            "1",
            "-o",
        ])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("scenes/cornell.toml: --analytic needs a scene with an [analytic] table"),
        "{err}"
    );
}
