//! Golden images of two seed scenes: `cube_reflect` (image texture, normal map, three point
//! lights, a mirror corridor) and `bump_sphere` (a normal-mapped sphere under two area
//! lights), at 96×72 against references of 1024 samples per pixel with another seed
//! (`tests/data/golden/<name>.exr`, the variance of each pixel's mean beside it in
//! `<name>_var.exr`).
//!
//! A 16-spp render is compared in 8×8-pixel blocks: each block's mean difference must lie
//! within 5σ, and the mean z² over blocks must stay under 2 (it is near 1, or below for
//! stratified samples, when nothing changed). σ² adds both renders' variances of the mean.
//! The render's own is taken from its sums of squares, but never below the reference's
//! scaled to 16 samples: 16 samples that all miss a rare bright event (a sliver of the sphere's
//! rim in a black pixel) estimate a variance of zero, while the reference's 1024 samples
//! see it. So the tolerance comes from the noise, and any change to textures, maps, lights or
//! mirrors that moves a block by a few σ fails.
//!
//! Regenerate the references (after a deliberate change to what the scenes should look like)
//! with `cargo test --profile ci --test it seed_golden:: -- --ignored`.
use crate::common;
use common::*;
use distray::image::{read_image, write_image};
use distray::render::Settings;
use std::path::{Path, PathBuf};

const GOLDEN: [&str; 2] = ["cube_reflect", "bump_sphere"];
const BLOCK: u32 = 8;
const REFERENCE_SPP: u32 = 1024;
const TEST_SPP: u32 = 16;

/// Worst block z and mean z² of `film` (at `TEST_SPP`) against a reference.
fn compare(
    film: &distray::render::Film,
    reference: &distray::image::RgbImage,
    ref_var: &distray::image::RgbImage,
) -> ((f64, u32, u32, usize), f64) {
    let scale = REFERENCE_SPP as f64 / TEST_SPP as f64;
    block_agreement(
        reference.width,
        reference.height,
        BLOCK,
        |i, c| {
            let (m, v) = mean_and_var(film, TEST_SPP, i, c);
            (m, v.max(ref_var.pixels[i][c] as f64 * scale))
        },
        |i, c| (reference.pixels[i][c] as f64, ref_var.pixels[i][c] as f64),
    )
}

fn size(s: &mut Settings) {
    s.width = 96;
    s.height = 72;
}

fn golden(name: &str) -> (PathBuf, PathBuf) {
    let d = Path::new(ROOT).join("tests/data/golden");
    (
        d.join(format!("{name}.exr")),
        d.join(format!("{name}_var.exr")),
    )
}

fn scene(name: &str) -> PathBuf {
    Path::new(ROOT).join(format!("scenes/{name}.toml"))
}

#[test]
fn seed_scenes_match_their_golden_images_within_noise() {
    for name in GOLDEN {
        let (img, var) = golden(name);
        let reference = read_image(&img).unwrap_or_else(|e| panic!("{e}"));
        let ref_var = read_image(&var).unwrap_or_else(|e| panic!("{e}"));
        let (_, s, film, stats) = render(&scene(name), 2, |s| {
            size(s);
            s.spp = TEST_SPP;
        });
        assert_eq!(stats.dist.nan_samples, 0);
        assert_eq!((s.width, s.height), (reference.width, reference.height));
        let (worst, mean_z2) = compare(&film, &reference, &ref_var);
        eprintln!(
            "{name}: mean block z² {mean_z2:.3}, worst z {:.2} at block ({}, {}) channel {}",
            worst.0, worst.1, worst.2, worst.3
        );
        assert_blocks_agree(name, (worst, mean_z2));
    }
}

/// The comparison can fail: `cube_reflect` with a plain grey cube instead of its brick
/// texture is far outside the noise.
#[test]
fn a_changed_scene_fails_the_comparison() {
    let (img, var) = golden("cube_reflect");
    let reference = read_image(&img).unwrap();
    let ref_var = read_image(&var).unwrap();
    let text = std::fs::read_to_string(scene("cube_reflect")).unwrap();
    let flat = text.replace("albedo = \"brick colour\"", "albedo = [0.5, 0.5, 0.5]");
    assert_ne!(flat, text);
    let dir = Path::new(ROOT).join("scenes");
    let path = dir.join(format!(".cube_reflect_grey_{}.toml", std::process::id()));
    std::fs::write(&path, flat).unwrap();
    let result = std::panic::catch_unwind(|| {
        render(&path, 2, |s| {
            size(s);
            s.spp = TEST_SPP;
        })
    });
    std::fs::remove_file(&path).unwrap();
    let (_, s, film, _) = result.unwrap();
    assert_eq!(s.spp, TEST_SPP);
    let (worst, mean_z2) = compare(&film, &reference, &ref_var);
    eprintln!(
        "without the brick texture: worst z {:.2}, mean z² {mean_z2:.2}",
        worst.0
    );
    assert!(worst.0.abs() > 5.0 || mean_z2 > 2.0);
}

#[test]
#[ignore = "writes the golden images: run only after a deliberate change"]
fn regenerate_golden_images() {
    for name in GOLDEN {
        let (_, s, film, stats) = render(&scene(name), 2, |s| {
            size(s);
            s.spp = REFERENCE_SPP;
            s.seed = 1;
        });
        assert_eq!(stats.dist.nan_samples, 0);
        let (img, var) = golden(name);
        std::fs::create_dir_all(img.parent().unwrap()).unwrap();
        write_image(&img, &film.image(s.spp).unwrap()).unwrap();
        write_image(&var, &film.variance_image(s.spp)).unwrap();
        eprintln!("wrote {} and {}", img.display(), var.display());
    }
}
