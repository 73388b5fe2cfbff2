//! The two integrators estimate the same image where they should: a diffuse-only scene at
//! max_depth 2 (direct light only), here the Cornell box with its mesh area light. And a
//! lossless glass sphere in a furnace is invisible.
mod common;
use common::*;
use distray::scene::desc::IntegratorKind;

#[test]
fn whitted_and_path_agree_on_direct_light() {
    let scene = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell.toml"));
    let (_, sw, whitted, ws) = render(scene, 2, |s| {
        s.width = 64;
        s.height = 64;
        s.spp = 36;
        s.max_depth = 2;
        s.integrator = IntegratorKind::Whitted;
    });
    let (_, sp, path, ps) = render(scene, 2, |s| {
        s.width = 64;
        s.height = 64;
        s.spp = 64;
        s.max_depth = 2;
        s.integrator = IntegratorKind::Path;
    });
    assert_eq!(ws.dist.nan_samples + ps.dist.nan_samples, 0);
    let (worst, mean_z2) = block_agreement(
        64,
        64,
        8,
        |i, c| mean_and_var(&whitted, sw.spp, i, c),
        |i, c| mean_and_var(&path, sp.spp, i, c),
    );
    eprintln!(
        "whitted vs path, direct light: worst z {:.2}, mean z² {mean_z2:.3}",
        worst.0
    );
    assert!(
        worst.0.abs() < 5.0,
        "block ({}, {}) channel {} differs by {:.2}σ",
        worst.1,
        worst.2,
        worst.3,
        worst.0
    );
    assert!(mean_z2 < 2.0, "mean z² {mean_z2}");
    // The test can fail: one more bounce for the path tracer is visibly brighter.
    let (_, sp3, path3, _) = render(scene, 2, |s| {
        s.width = 64;
        s.height = 64;
        s.spp = 64;
        s.max_depth = 3;
    });
    let (worst, _) = block_agreement(
        64,
        64,
        8,
        |i, c| mean_and_var(&whitted, sw.spp, i, c),
        |i, c| mean_and_var(&path3, sp3.spp, i, c),
    );
    assert!(worst.0.abs() > 5.0);
}

const GLASS_FURNACE: &str = r#"
[render]
width = 16
height = 16
spp = 64
max_depth = 64

[environment]
radiance = [0.5, 0.5, 0.5]

[materials.glass]
type = "dielectric"
ior = 1.5

[[objects]]
type = "sphere"
radius = 1
material = "glass"
"#;

#[test]
fn a_lossless_glass_sphere_in_a_furnace_is_invisible() {
    let path = write_scene(
        "glass-furnace",
        GLASS_FURNACE,
        &camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 25.0),
    );
    // Path tracing: radiance is conserved along every path (η² in, 1/η² out), so each pixel
    // is the environment's 0.5, up to paths cut at max_depth (trapped by total internal
    // reflection: rare, and only ever darkening).
    let (_, s, film, stats) = render(&path, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0);
    let (mut sum, mut var) = (0.0, 0.0);
    for i in 0..film.pixels.len() {
        let (m, v) = mean_and_var(&film, s.spp, i, 0);
        sum += m;
        var += v;
    }
    let n = film.pixels.len() as f64;
    let (mean, sigma) = (sum / n, var.sqrt() / n);
    assert!(
        (mean - 0.5).abs() < 4.0 * sigma + 1e-4,
        "path: {mean} ± {sigma}"
    );
    // Whitted follows both branches deterministically with weights F and (1 − F); only
    // branches below the 1e-3 weight threshold or beyond max_depth are lost, so every pixel
    // is within a few thousandths of 0.5.
    let (_, s, film, _) = render(&path, 2, |s| s.integrator = IntegratorKind::Whitted);
    for p in film.image(s.spp).pixels {
        assert!(p[0] <= 0.5 + 1e-4 && p[0] > 0.49, "whitted: {p:?}");
    }
}
