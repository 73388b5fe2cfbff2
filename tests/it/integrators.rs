//! The two integrators estimate the same image where they should: a diffuse-only scene at
//! max_depth 2 (direct light only), here the Cornell box with its mesh area light. And a
//! lossless glass sphere in a furnace is invisible.
use crate::common;
use common::*;
use distray::scene::desc::IntegratorKind;

#[test]
fn whitted_and_path_agree_on_direct_light() {
    let scene = &std::path::PathBuf::from(cornell_path());
    // 64×64 at `spp` and `max_depth`, with `integrator`.
    let small = |spp: u32, max_depth: u32, integrator: IntegratorKind| {
        render(scene, 2, move |s| {
            (s.width, s.height, s.spp, s.max_depth) = (64, 64, spp, max_depth);
            s.integrator = integrator;
        })
    };
    let (_, sw, whitted, ws) = small(36, 2, IntegratorKind::Whitted);
    let (_, sp, path, ps) = small(64, 2, IntegratorKind::Path);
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
    assert_blocks_agree("whitted vs path", (worst, mean_z2));
    // The test can fail: one more bounce for the path tracer is visibly brighter.
    let (_, sp3, path3, _) = small(64, 3, IntegratorKind::Path);
    let (worst, _) = block_agreement(
        64,
        64,
        8,
        |i, c| mean_and_var(&whitted, sw.spp, i, c),
        |i, c| mean_and_var(&path3, sp3.spp, i, c),
    );
    assert!(worst.0.abs() > 5.0);
}

#[test]
fn a_lossless_glass_sphere_in_a_furnace_is_invisible() {
    let path = write_scene(
        "glass-furnace",
        &furnace(64)
            .dielectric("glass", "1.5")
            .object("sphere", &["radius = 1", "material = \"glass\""])
            .text(),
        &camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 25.0),
    );
    // Path tracing: radiance is conserved along every path (η² in, 1/η² out), so each pixel
    // is the environment's 0.5, up to paths cut at max_depth (trapped by total internal
    // reflection: rare, and only ever darkening).
    let (_, s, film, stats) = render(&path, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0);
    let (mean, sigma) = image_mean(&film, s.spp, 0);
    assert!(
        (mean - 0.5).abs() < 4.0 * sigma + 1e-4,
        "path: {mean} ± {sigma}"
    );
    // Whitted follows both branches deterministically with weights F and (1 − F); only
    // branches below the 1e-3 weight threshold or beyond max_depth are lost, so every pixel
    // is within a few thousandths of 0.5.
    let (_, s, film, _) = render(&path, 2, |s| s.integrator = IntegratorKind::Whitted);
    for p in film.image(s.spp).unwrap().pixels {
        assert!(p[0] <= 0.5 + 1e-4 && p[0] > 0.49, "whitted: {p:?}");
    }
}
