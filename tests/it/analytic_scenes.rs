//! The analytic scenes of `scenes/analytic/` against their closed forms
//! (`distray::study::analytic`): every render agrees with the exact image within 4σ of its own
//! estimated noise, block by block and over the whole image, for each integrator the case
//! allows. And `distray converge --analytic` uses that exact image. Two scenes written here
//! need no noise bound: a sphere in a furnace is exact to 1e-5 at any depth, and Whitted's
//! area-light samples are stratified.
use crate::common;
use common::*;
use distray::render::{Film, Settings};
use distray::scene::desc::IntegratorKind;
use distray::scene::{Camera, load_scene};
use distray::study::analytic::exact_image;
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
    let (film, report) =
        distray::dist::render_local(&loaded.scene, &cam, &s, 2, &|_| {}).expect("renders");
    assert_eq!(report.nan_samples, 0);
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

/// A diffuse sphere in a coloured furnace, filling the view of a camera at (0, 0, 4) with a
/// 20° field of view: every pixel is ρ·L exactly once a bounce can escape.
fn furnace_scene() -> String {
    scene_file(32, 32, 16, &["integrator = \"path\"", "max_depth = 2"])
        .environment("[1.0, 0.5, 2.0]")
        .diffuse("grey", "[0.8, 0.6, 0.25]")
        .sphere("[0, 0, 0]", "1", "grey")
        .text()
}

#[test]
fn a_diffuse_sphere_in_a_furnace_is_albedo_times_environment() {
    let path = write_scene(
        "furnace",
        &furnace_scene(),
        &camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 20.0),
    );
    for depth in [2, 3, 8, 64] {
        let (_, s, film, _) = render(&path, 2, |s| s.max_depth = depth);
        // fov 20° at distance 4 spans ±0.705: every pixel sees the sphere.
        let img = film.image(s.spp).unwrap();
        for p in &img.pixels {
            let expect = [0.8f32, 0.3, 0.5]; // ρ·L per channel
            for c in 0..3 {
                assert!((p[c] - expect[c]).abs() < 1e-5, "depth {depth}: {p:?}");
            }
        }
    }
    // At depth 1 the sphere itself (not emissive) is black.
    let (_, s, film, _) = render(&path, 1, |s| s.max_depth = 1);
    assert!(
        film.image(s.spp)
            .unwrap()
            .pixels
            .iter()
            .all(|p| *p == [0.0, 0.0, 0.0])
    );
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
    // The sphere fills the centre; the corner is sky.
    assert_eq!(exact.pixels[centre], [0.6, 0.375, 0.15]);
    assert_eq!(exact.pixels[0], [0.75; 3]);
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
    assert_succeeds(
        distray_cmd(120)
            .current_dir(ROOT)
            .args([
                "converge",
                "scenes/analytic/interior_sphere.toml",
                "--analytic",
            ])
            .args(["--spp", "4,16", "--threads", "2", "-o"])
            .arg(&csv),
        "converge --analytic",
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

/// A unit-radiance 2×2 square light facing down at height 1 over a diffuse floor, one pixel
/// with 1024 light samples.
fn quad_light_scene() -> String {
    scene_file(1, 1, 1, &["integrator = \"whitted\""])
        .floor("half", "[0.5, 0.5, 0.5]")
        .quad(
            "[-1, 1, -1]",
            "[2, 0, 0]",
            "[0, 0, 2]",
            "half",
            &["emission = [1, 1, 1]", "samples = 1024"],
        )
        .text()
}

#[test]
fn whitted_stratifies_area_light_samples() {
    // A unit-radiance 2×2 square light facing down at height 1 over a diffuse plane. Below
    // its centre the irradiance is E = 4·L·k·atan(k) with k = a/√(a²+h²) = 1/√2, so the
    // plane's radiance is ρE/π. The camera sees only that point (fov 0.001°).
    // Over 16 seeds, 1024 light samples on a 32×32 grid miss by about 0.1% RMS; 1024
    // independent samples would miss by about 1.6%, so the 0.5% bound fails if the light
    // samples are not stratified. The mean over seeds must also be unbiased (4σ).
    let path = write_scene(
        "quad-light",
        &quad_light_scene(),
        &camera([0.0, 0.5, 0.0], [0.0, 0.0, 0.0], 0.001),
    );
    let k = 1.0f64 / 2f64.sqrt();
    let exact = 0.5 / std::f64::consts::PI * 4.0 * k * k.atan();
    let errors: Vec<f64> = (0..16)
        .map(|seed| {
            let (_, s, film, _) = render(&path, 1, |s| s.seed = seed);
            (mean_and_var(&film, s.spp, 0, 0).0 - exact) / exact
        })
        .collect();
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    eprintln!("stratified light samples: rms relative error {rms:.2e}, mean {mean:.2e}");
    assert!(rms < 5e-3, "rms relative error {rms}: {errors:?}");
    let sigma = rms / (errors.len() as f64).sqrt();
    assert!(mean.abs() < 4.0 * sigma, "biased: mean {mean}, rms {rms}");
}
