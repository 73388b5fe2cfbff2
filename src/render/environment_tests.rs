//! Renders under environment maps, through the scene builder and the tile kernel: a constant
//! map is the constant environment's furnace (ρ·L on a diffuse sphere) for both integrators,
//! and a small bright sun converges far faster with the map's importance sampling than with
//! BSDF sampling alone.
use super::{Rect, Settings, render_tile};
use crate::image::{RgbImage, diff_images, write_image};
use crate::integrator::{IntegratorKind, Scratch};
use crate::light::Environment;
use crate::scene::build::load_scene_str;
use crate::scene::{Camera, LoadedScene};
use std::path::Path;

/// Loads `scene` as `dir/scene.toml` (so its files resolve in `dir`) with camera `camera`.
pub(crate) fn load(dir: &Path, scene: &str, camera: &str) -> LoadedScene {
    load_scene_str(
        &dir.join("scene.toml"),
        scene,
        &dir.join("camera.toml"),
        camera,
    )
    .unwrap()
}

/// The mean of `spp` samples per pixel of a `size × size` frame.
fn render(
    loaded: &LoadedScene,
    integrator: IntegratorKind,
    spp: u32,
    max_depth: u32,
    size: u32,
    seed: u64,
) -> RgbImage {
    let settings = Settings {
        width: size,
        height: size,
        spp,
        integrator,
        max_depth,
        seed,
    };
    let camera = Camera::new(&loaded.camera, size, size).unwrap();
    let rect = Rect {
        x: 0,
        y: 0,
        w: size,
        h: size,
    };
    let tile = render_tile(
        &loaded.scene,
        &camera,
        &settings,
        rect,
        0..spp,
        &mut Scratch::default(),
    );
    assert_eq!(tile.nan_samples, 0);
    let pixels = tile
        .pixels
        .iter()
        .map(|p| p.sum.map(|s| (s / spp as f64) as f32))
        .collect();
    RgbImage {
        width: size,
        height: size,
        pixels,
    }
}

const SPHERE: &str = "[materials.white]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n\n\
    [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"white\"\n";
const FRONT: &str = "position = [0, 0, 4]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\nfov = 40\n";

#[test]
fn a_constant_map_is_the_constant_furnace() {
    let dir = crate::os::temp_dir("envmap-furnace");
    write_image(
        &dir.join("flat.exr"),
        &RgbImage::from_fn(16, 8, |_, _| [0.5; 3]),
    )
    .unwrap();
    let constant = load(
        &dir,
        &format!("[environment]\nradiance = [0.5, 0.5, 0.5]\n\n{SPHERE}"),
        FRONT,
    );
    let map = load(
        &dir,
        &format!("[environment]\nfile = \"flat.exr\"\nsamples = 16\n\n{SPHERE}"),
        FRONT,
    );
    let size = 16;
    // Each integrator with the same seed and sample count under the constant too: the camera
    // rays are the same. Under the constant the path tracer gives ρ·L = 0.25 exactly where
    // every ray hits the sphere (a diffuse BSDF sample weighs ρ, and every bounce escapes),
    // and Whitted 0 (it does not light diffuse surfaces from a constant); both give L = 0.5
    // where every ray misses.
    for (kind, spp, inside_value) in [
        (IntegratorKind::Path, 64, 0.25),
        (IntegratorKind::Whitted, 64, 0.0),
    ] {
        let reference = render(&constant, kind, spp, 2, size, 1);
        let inside: Vec<usize> = (0..reference.pixels.len())
            .filter(|&i| {
                reference.pixels[i]
                    .iter()
                    .all(|c| (c - inside_value).abs() < 1e-6)
            })
            .collect();
        let outside: Vec<usize> = (0..reference.pixels.len())
            .filter(|&i| reference.pixels[i] == [0.5; 3])
            .collect();
        assert!(inside.len() > 60 && outside.len() > 60);
        let img = render(&map, kind, spp, 2, size, 1);
        // Rays that miss see the map's 0.5 exactly.
        for &i in &outside {
            assert_eq!(img.pixels[i], [0.5; 3], "{kind:?} pixel {i}");
        }
        let mean =
            inside.iter().map(|&i| img.pixels[i][1] as f64).sum::<f64>() / inside.len() as f64;
        let worst = inside
            .iter()
            .map(|&i| (img.pixels[i][1] as f64 / 0.25 - 1.0).abs())
            .fold(0.0, f64::max);
        println!(
            "{kind:?} under a constant map, {spp} spp: mean {mean:.5} (ρL = 0.25), worst pixel off by {worst:.3}"
        );
        assert!((mean / 0.25 - 1.0).abs() < 0.01, "{kind:?}: mean {mean}");
        assert!(worst < 0.15, "{kind:?}: a pixel is off by {worst}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn importance_sampling_a_small_sun_beats_bsdf_sampling() {
    let dir = crate::os::temp_dir("envmap-sun");
    // A 64×32 sky of 0.1 with one pixel of 1e4, 48° from the zenith towards +x.
    let sky = RgbImage::from_fn(64, 32, |x, y| {
        if (x, y) == (16, 8) {
            [1e4; 3]
        } else {
            [0.1; 3]
        }
    });
    write_image(&dir.join("sun.exr"), &sky).unwrap();
    let scene = "[environment]\nfile = \"sun.exr\"\n\n\
        [materials.white]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n\n\
        [[objects]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nmaterial = \"white\"\n";
    let camera = "position = [0, 2, 2]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\nfov = 40\n";
    let sampled = load(&dir, scene, camera);
    // The same scene with the map left out of the lights: BSDF sampling only.
    let mut bsdf_only = load(&dir, scene, camera);
    bsdf_only.scene.lights.clear();
    bsdf_only.scene.light_pick = None;
    let Some(Environment::Map { light, .. }) = &mut bsdf_only.scene.environment else {
        panic!("the scene has a map");
    };
    *light = None;
    let (size, spp) = (16, 16);
    let reference = render(&sampled, IntegratorKind::Path, 1024, 2, size, 7);
    let is = render(&sampled, IntegratorKind::Path, spp, 2, size, 1);
    let bsdf = render(&bsdf_only, IntegratorKind::Path, spp, 2, size, 1);
    let rel = |img: &RgbImage| diff_images(img, &reference).unwrap().rel_mse;
    let (rel_is, rel_bsdf) = (rel(&is), rel(&bsdf));
    println!(
        "small sun, {spp} spp, relMSE against 1024 spp: importance sampling {rel_is:.3e}, BSDF sampling only {rel_bsdf:.3e}"
    );
    assert!(rel_is * 20.0 < rel_bsdf, "{rel_is} vs {rel_bsdf}");
    // The reference is right: a plane lit by the sun's irradiance and the sky's.
    let sun = (2.0 * std::f64::consts::PI / 64.0)
        * ((8.0 * std::f64::consts::PI / 32.0).cos() - (9.0 * std::f64::consts::PI / 32.0).cos());
    let cos = (8.5 * std::f64::consts::PI / 32.0).cos();
    let expected = 0.5 / std::f64::consts::PI * (1e4 * sun * cos + 0.1 * std::f64::consts::PI);
    let mean =
        reference.pixels.iter().map(|p| p[0] as f64).sum::<f64>() / reference.pixels.len() as f64;
    println!("plane radiance {mean:.4}, expected about {expected:.4}");
    assert!((mean / expected - 1.0).abs() < 0.02, "{mean} vs {expected}");
    std::fs::remove_dir_all(&dir).unwrap();
}
