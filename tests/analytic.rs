//! Analytic checks of the integrators: scenes whose radiance is known in closed form. Each
//! compares the render with the exact value within a tolerance derived from the render's own
//! estimated noise (|mean − exact| < 4σ), not a fixed number.
mod common;
use common::*;
use distray::geometry::Ray;
use distray::scene::Camera;
use glam::{Vec2, Vec3};
use std::f64::consts::PI;

const PLANE_SCENE: &str = r#"
[render]
width = 24
height = 16
spp = 64

[materials.grey]
type = "diffuse"
albedo = [0.7, 0.5, 0.3]

[[objects]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "grey"

[[lights]]
type = "point"
position = [0.3, 2.0, -0.2]
intensity = [5.0, 4.0, 3.0]
"#;

/// L = ρ/π · I cosθ / r² on a diffuse plane under a point light.
fn plane_radiance(p: Vec3, c: usize) -> f64 {
    let light = Vec3::new(0.3, 2.0, -0.2);
    let rho = [0.7, 0.5, 0.3][c];
    let i = [5.0, 4.0, 3.0][c];
    let d = light - p;
    let r2 = d.length_squared() as f64;
    let cos = d.y as f64 / r2.sqrt();
    rho / PI * i * cos / r2
}

#[test]
fn diffuse_plane_under_a_point_light_matches_the_closed_form() {
    let path = write_scene(
        "plane",
        PLANE_SCENE,
        &camera([0.0, 1.5, 3.0], [0.0, 0.0, 0.0], 50.0),
    );
    for integrator in ["path", "whitted"] {
        let (loaded, s, film, stats) = render(&path, 2, |s| {
            s.integrator = if integrator == "path" {
                distray::scene::desc::IntegratorKind::Path
            } else {
                distray::scene::desc::IntegratorKind::Whitted
            };
        });
        assert_eq!(stats.dist.nan_samples, 0);
        let cam = Camera::new(&loaded.camera, s.width, s.height).unwrap();
        // The exact pixel value is the box-filtered radiance: average the closed form over a
        // fine grid in each pixel.
        let (mut sum_err, mut sum_var) = (0.0f64, 0.0f64);
        for y in 0..s.height {
            for x in 0..s.width {
                let idx = (y * s.width + x) as usize;
                for c in 0..3 {
                    let n = 12;
                    let mut exact = 0.0;
                    for k in 0..n * n {
                        let f = Vec2::new(
                            x as f32 + ((k % n) as f32 + 0.5) / n as f32,
                            y as f32 + ((k / n) as f32 + 0.5) / n as f32,
                        );
                        let d = cam.direction(f);
                        // The camera sits at render space's origin; the closed form is in world space.
                        let ray = Ray::new(loaded.origin, d, f32::INFINITY);
                        let t = -ray.o.y / ray.d.y;
                        exact += if t > 0.0 {
                            plane_radiance(ray.at(t).into(), c)
                        } else {
                            0.0
                        };
                    }
                    exact /= (n * n) as f64;
                    let (m, var) = mean_and_var(&film, s.spp, idx, c);
                    sum_err += m - exact;
                    sum_var += var + (1e-6 * exact).powi(2);
                    // Every pixel on its own, at a looser 6σ plus float rounding.
                    assert!(
                        (m - exact).abs() <= 6.0 * var.sqrt() + 1e-5 * exact.abs() + 1e-7,
                        "{integrator}: pixel ({x},{y}) channel {c}: {m} vs {exact} (σ {})",
                        var.sqrt()
                    );
                }
            }
        }
        assert!(
            sum_err.abs() < 4.0 * sum_var.sqrt() + 1e-6,
            "{integrator}: total error {sum_err}, σ {}",
            sum_var.sqrt()
        );
    }
}

const FURNACE: &str = r#"
[render]
width = 32
height = 32
spp = 16
integrator = "path"
max_depth = 2

[environment]
radiance = [1.0, 0.5, 2.0]

[materials.grey]
type = "diffuse"
albedo = [0.8, 0.6, 0.25]

[[objects]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "grey"
"#;

#[test]
fn a_diffuse_sphere_in_a_furnace_is_albedo_times_environment() {
    let path = write_scene(
        "furnace",
        FURNACE,
        &camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 20.0),
    );
    for depth in [2, 3, 8, 64] {
        let (_, s, film, _) = render(&path, 2, |s| s.max_depth = depth);
        // fov 20° at distance 4 spans ±0.705: every pixel sees the sphere.
        let img = film.image(s.spp);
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
            .pixels
            .iter()
            .all(|p| *p == [0.0, 0.0, 0.0])
    );
}

const INTERIOR: &str = r#"
[render]
width = 8
height = 8
spp = 256
integrator = "path"
max_depth = 200

[materials.half]
type = "diffuse"
albedo = [0.5, 0.5, 0.5]

[[objects]]
type = "sphere"
radius = 1
material = "half"

[[lights]]
type = "point"
position = [0, 0, 0]
intensity = [3.14159265, 3.14159265, 3.14159265]
"#;

#[test]
fn the_inside_of_a_diffuse_sphere_lit_from_its_centre_has_radiance_one() {
    // Direct: E = I/r² = π, L₁ = ρE/π = 0.5. Each further bounce inside the sphere sees a
    // uniform radiance and adds ρ times it: L = 0.5 + 0.25 + ... = 1.
    let path = write_scene(
        "interior",
        INTERIOR,
        &camera([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 60.0),
    );
    let (_, s, film, _) = render(&path, 2, |_| {});
    let (mut sum, mut var) = (0.0, 0.0);
    for i in 0..film.pixels.len() {
        let (m, v) = mean_and_var(&film, s.spp, i, 1);
        sum += m;
        var += v;
    }
    let n = film.pixels.len() as f64;
    let (mean, sigma) = (sum / n, var.sqrt() / n);
    assert!((mean - 1.0).abs() < 4.0 * sigma + 1e-6, "{mean} ± {sigma}");
}

const QUAD_LIGHT: &str = r#"
[render]
width = 1
height = 1
spp = 1
integrator = "whitted"

[materials.half]
type = "diffuse"
albedo = [0.5, 0.5, 0.5]

[[objects]]
type = "plane"
normal = [0, 1, 0]
material = "half"

[[objects]]
type = "quad"
corner = [-1, 1, -1]
edge_u = [2, 0, 0]
edge_v = [0, 0, 2]
material = "half"
emission = [1, 1, 1]
samples = 1024
"#;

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
        QUAD_LIGHT,
        &camera([0.0, 0.5, 0.0], [0.0, 0.0, 0.0], 0.001),
    );
    let k = 1.0f64 / 2f64.sqrt();
    let exact = 0.5 / PI * 4.0 * k * k.atan();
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
