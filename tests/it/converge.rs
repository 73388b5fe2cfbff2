//! Convergence: `distray converge` writes one CSV row per render and an SVG plot, and the
//! path tracer's MSE on the Cornell box falls as 1/spp.
use crate::common;
use common::*;
use distray::dist::{ServeOptions, render_local_workers};
use distray::render::Settings;
use distray::scene::{Camera, load_scene};
use distray::study::convergence::log_log_slope;
use distray::study::reference::against_reference;
use std::path::Path;

const CORNELL: &str = "scenes/cornell.toml";

#[test]
fn converge_writes_a_row_per_render_and_a_plot() {
    let d = temp_dir("converge");
    let csv = d.join("conv.csv");
    let svg = d.join("conv.svg");
    let o = distray_cmd(300)
        .current_dir(ROOT)
        .args([
            "converge",
            CORNELL,
            "--size",
            "32x32",
            "--reference-spp",
            "512",
        ])
        .args(["--spp", "4,16,64", "--repeats", "2", "-o"])
        .arg(&csv)
        .arg("--plot")
        .arg(&svg)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("fitted slope"), "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("spp,seconds,rmse,rel_mse,est_rel_mse,integrator,seed,pair_rel_mse")
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), 6, "{text}");
    let num = |r: &Vec<String>, k: usize| r[k].parse::<f64>().unwrap();
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], ["4", "16", "64"][i / 2]);
        assert_eq!(r[5], "path");
        assert_eq!(r[6], (i % 2).to_string(), "repeats use seeds 0, 1");
        assert!(num(r, 1) > 0.0 && num(r, 2) > 0.0 && num(r, 3) > 0.0 && num(r, 4) > 0.0);
    }
    // Sixteen times the samples: far less error, true and estimated.
    let mean = |k: usize, a: usize| (num(&rows[a], k) + num(&rows[a + 1], k)) / 2.0;
    assert!(mean(3, 4) < 0.2 * mean(3, 0), "{text}");
    assert!(mean(4, 4) < 0.2 * mean(4, 0), "{text}");
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg"));
    assert!(plot.contains("ideal slope -1") && plot.contains("estimated relMSE"));
}

#[test]
fn converge_refuses_bad_input_clearly() {
    let d = temp_dir("converge-bad");
    let small = d.join("small.exr");
    cli_render(CORNELL, &small, &["--size", "8x8", "--spp", "1"]);
    let small = small.to_str().unwrap().to_string();
    for (args, needle) in [
        (
            vec!["--reference", &small, "--spp", "1,2"],
            "the reference is 8x8 but the renders are 32x32",
        ),
        (vec!["--reference-spp", "8", "--spp", "1,0"], "--spp needs"),
        (vec!["--spp", "1,2"], "--reference"),
        (
            vec!["--reference-spp", "8", "--spp", "4", "--repeats", "0"],
            "--repeats must be at least 1",
        ),
    ] {
        let mut cmd = distray_cmd(60);
        cmd.current_dir(ROOT)
            .args(["converge", CORNELL, "--size", "32x32", "-o"])
            .arg(d.join("x.csv"))
            .args(&args);
        assert_fails_saying(&mut cmd, needle, &format!("{args:?}"));
    }
}

/// The slope of log MSE against log spp over 4–256 spp on the Cornell box (path) lies in
/// [−1.15, −0.85], against a 4096-spp reference of another seed, at 64×64 with two seeds
/// per sample count. The reference's own noise
/// (the mean of its variance of the mean) is subtracted from each MSE, as it adds the same
/// floor to every point.
#[test]
fn the_path_tracers_mse_falls_as_one_over_spp() {
    let loaded = load_scene(&Path::new(ROOT).join(CORNELL), None).unwrap();
    let mut s = Settings::from_scene(&loaded.defaults);
    (s.width, s.height) = (64, 64);
    let cam = Camera::new(&loaded.camera, s.width, s.height).unwrap();
    let render = |spp: u32, seed: u64| {
        let mut t = s;
        t.spp = spp;
        t.seed = seed;
        render_local_workers(&loaded.scene, &cam, &t, &[2], &ServeOptions::quiet())
            .unwrap()
            .0
    };
    let reference = render(4096, 99);
    let ref_image = reference.image(4096).unwrap();
    let ref_var = reference.variance_image(4096);
    let floor: f64 = ref_var
        .pixels
        .iter()
        .flatten()
        .map(|&v| v as f64)
        .sum::<f64>()
        / (3 * ref_var.pixels.len()) as f64;
    let mut points = Vec::new();
    for spp in [4, 8, 16, 32, 64, 128, 256] {
        // Two seeds per point: path-traced MSE is heavy-tailed (caustic fireflies).
        let mse = (0..2)
            .map(|seed| {
                let film = render(spp, seed);
                let rmse = against_reference(&film.image(spp).unwrap(), &ref_image)
                    .unwrap()
                    .rmse;
                rmse * rmse
            })
            .sum::<f64>()
            / 2.0
            - floor;
        eprintln!("{spp} spp: MSE {mse:.4e} (reference floor {floor:.2e})");
        points.push((spp as f64, mse));
    }
    let slope = log_log_slope(&points).unwrap();
    eprintln!("slope {slope:.3}");
    assert!((-1.15..=-0.85).contains(&slope), "slope {slope}");
}
