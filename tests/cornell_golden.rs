//! The Cornell box against Mitsuba 3.9's `path` integrator (llvm_ad_rgb, box filter, 8192 spp:
//! `tests/data/cornell_mitsuba.exr`, with the variance of its mean in
//! `cornell_mitsuba_var.exr`; `scripts/peers/mitsuba_cornell.py` made both).
//!
//! A fast render is compared in 16×16-pixel blocks: each block's mean difference must lie
//! within 5σ, where σ² combines our per-pixel variance of the mean (from the sums of squares)
//! with the reference's. Block means are near-Gaussian by the central limit theorem even
//! where single pixels are heavy-tailed, so the bound is derived from the noise, not tuned.
mod common;
use common::*;
use distray::image::read_image;

const BLOCK: u32 = 16;

#[test]
fn the_cornell_box_matches_mitsuba_within_noise() {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/");
    let reference = read_image(&std::path::Path::new(data).join("cornell_mitsuba.exr")).unwrap();
    let ref_var = read_image(&std::path::Path::new(data).join("cornell_mitsuba_var.exr")).unwrap();
    let scene = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell.toml"));
    let spp: u32 = std::env::var("DISTRAY_GOLDEN_SPP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(32);
    let (_, s, film, stats) = render(scene, 2, |s| s.spp = spp);
    assert_eq!((s.width, s.height), (reference.width, reference.height));
    assert_eq!(stats.dist.nan_samples, 0);

    let (worst, mean_z2) = block_agreement(
        s.width,
        s.height,
        BLOCK,
        |i, c| mean_and_var(&film, s.spp, i, c),
        |i, c| (reference.pixels[i][c] as f64, ref_var.pixels[i][c] as f64),
    );
    let mut rel_mse = 0.0f64;
    for (p, r) in film.image(s.spp).pixels.iter().zip(&reference.pixels) {
        for (&a, &b) in p.iter().zip(r) {
            let b = b as f64;
            rel_mse += (a as f64 - b).powi(2) / (b * b + 1e-2);
        }
    }
    rel_mse /= (s.width * s.height * 3) as f64;
    eprintln!(
        "cornell vs mitsuba at {spp} spp: relMSE {rel_mse:.3e}, mean block z² {mean_z2:.3}, worst z {:.2} at block ({}, {}) channel {}",
        worst.0, worst.1, worst.2, worst.3
    );
    assert!(
        worst.0.abs() < 5.0,
        "a block differs from Mitsuba by {:.2}σ",
        worst.0
    );
    // Unbiased agreement gives a mean z² near 1; a systematic error anywhere inflates it.
    assert!(mean_z2 < 2.0, "mean block z² {mean_z2:.3}");
}
