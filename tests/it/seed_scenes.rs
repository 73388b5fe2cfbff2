//! The seven scenes of the original system (`scenes/<name>.toml`) at 64×48: finite, with no
//! sample discarded, not blank, and the same bytes whatever the threads or the transport
//! (render threads, TCP workers, `mpirun -np 3`); and sensible with the path tracer too.
use crate::common;
use common::*;
use distray::render::Settings;
use distray::scene::desc::IntegratorKind;
use std::path::{Path, PathBuf};

const SEED_SCENES: [&str; 7] = [
    "dist_texture_test",
    "cube_reflect",
    "ply",
    "cube_area",
    "bump_sphere",
    "plexi_bump",
    "area_sphere",
];

/// 64×48 at 4 samples per pixel (2×2 strata for Whitted).
const SMALL: [&str; 4] = ["--size", "64x48", "--spp", "4"];

fn scene_path(name: &str) -> PathBuf {
    Path::new(ROOT).join(format!("scenes/{name}.toml"))
}

fn small(s: &mut Settings) {
    s.width = 64;
    s.height = 48;
    s.spp = 4;
}

/// The mean of all channels, and the number of distinct pixel values.
fn summary(pixels: &[[f32; 3]]) -> (f64, usize) {
    let mean = pixels
        .iter()
        .flat_map(|p| p.iter())
        .map(|&v| v as f64)
        .sum::<f64>()
        / (3 * pixels.len()) as f64;
    let mut bits: Vec<[u32; 3]> = pixels.iter().map(|p| p.map(f32::to_bits)).collect();
    bits.sort_unstable();
    bits.dedup();
    (mean, bits.len())
}

#[test]
fn every_seed_scene_is_finite_not_blank_and_the_same_on_one_or_two_threads() {
    for name in SEED_SCENES {
        let path = scene_path(name);
        let (loaded, s, one, st1) = render(&path, 1, small);
        let (_, _, two, st2) = render(&path, 2, small);
        assert_eq!(
            loaded.defaults.width,
            Some(1024),
            "{name}: 1024×768 by default"
        );
        assert_eq!(loaded.defaults.height, Some(768), "{name}");
        assert_eq!(
            loaded.defaults.spp,
            Some(36),
            "{name}: 6×6 samples by default"
        );
        assert_eq!(
            loaded.defaults.integrator,
            Some(IntegratorKind::Whitted),
            "{name}: Whitted by default"
        );
        assert_eq!(st1.dist.nan_samples + st2.dist.nan_samples, 0, "{name}");
        for (a, b) in one.pixels.iter().zip(&two.pixels) {
            for c in 0..3 {
                assert_eq!(
                    a.sum[c].to_bits(),
                    b.sum[c].to_bits(),
                    "{name}: threads differ"
                );
                assert_eq!(a.sum_sq[c].to_bits(), b.sum_sq[c].to_bits(), "{name}");
            }
        }
        let image = one.image(s.spp).unwrap();
        assert_finite(&image, name);
        let (mean, distinct) = summary(&image.pixels);
        eprintln!("{name}: mean {mean:.4}, {distinct} distinct pixels");
        assert!(
            mean > 0.02 && distinct > 1000,
            "{name}: looks blank (mean {mean}, {distinct} distinct pixels of 3072)"
        );
    }
}

#[test]
fn every_seed_scene_gives_the_same_bytes_through_tcp_and_mpi() {
    let d = temp_dir("seed-transports");
    for name in SEED_SCENES {
        let scene = format!("scenes/{name}.toml");
        let out = |tag: &str| d.join(format!("{name}-{tag}.exr"));
        let reference = out("t1");
        cli_render(
            &scene,
            &reference,
            &[&SMALL[..], &["--threads", "1"]].concat(),
        );
        let mut others = vec![];
        let tcp = out("tcp");
        tcp_render(&scene, &tcp, &SMALL, 2);
        others.push(("serve with 2 TCP workers", tcp));
        #[cfg(feature = "mpi")]
        {
            let mpi = out("mpi3");
            mpi_render_ok(3, &scene, &mpi, &SMALL);
            others.push(("mpirun -np 3", mpi));
        }
        assert_same_bytes(name, &reference, &others);
    }
}

#[test]
fn every_seed_scene_renders_sensibly_with_the_path_tracer() {
    for name in SEED_SCENES {
        let path = scene_path(name);
        let (_, s, whitted, _) = render(&path, 2, small);
        let (_, sp, film, stats) = render(&path, 2, |s| {
            small(s);
            s.spp = 16;
            s.integrator = IntegratorKind::Path;
        });
        assert_eq!(stats.dist.nan_samples, 0, "{name}");
        let image = film.image(sp.spp).unwrap();
        assert!(
            image.pixels.iter().flatten().all(|v| v.is_finite()),
            "{name}"
        );
        let (path_mean, distinct) = summary(&image.pixels);
        let (whitted_mean, _) = summary(&whitted.image(s.spp).unwrap().pixels);
        let ratio = path_mean / whitted_mean;
        eprintln!("{name}: path/whitted mean {ratio:.3}");
        // Both see the same direct light; the path tracer adds indirect light (and glossy
        // interreflection) that Whitted leaves out, so it is brighter, but not wildly.
        assert!(
            (0.8..4.0).contains(&ratio) && distinct > 1000,
            "{name}: path tracer mean {path_mean} against Whitted's {whitted_mean}"
        );
    }
}
