//! The Cornell box against Mitsuba 3.9's `path` integrator (llvm_ad_rgb, box filter, 8192 spp:
//! `tests/data/cornell_mitsuba.exr`, with the variance of its mean in
//! `cornell_mitsuba_var.exr`; `scripts/peers/mitsuba_cornell.py` made both).
//!
//! A fast render is compared in 16×16-pixel blocks: each block's mean difference must lie
//! within 5σ, where σ² combines our per-pixel variance of the mean (from the sums of squares)
//! with the reference's. Block means are near-Gaussian by the central limit theorem even
//! where single pixels are heavy-tailed, so the bound is derived from the noise, not tuned.
use crate::common;
use common::*;
use distray::image::read_image;

const BLOCK: u32 = 16;

#[test]
fn the_cornell_box_matches_mitsuba_within_noise() {
    let data = std::path::Path::new(ROOT).join("tests/data");
    let reference = read_image(&data.join("cornell_mitsuba.exr")).unwrap();
    let ref_var = read_image(&data.join("cornell_mitsuba_var.exr")).unwrap();
    let scene = &std::path::PathBuf::from(cornell_path());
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
    for (p, r) in film
        .image(s.spp)
        .unwrap()
        .pixels
        .iter()
        .zip(&reference.pixels)
    {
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
    assert_blocks_agree("against Mitsuba", (worst, mean_z2));
}
