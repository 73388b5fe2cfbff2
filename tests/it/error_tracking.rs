//! Every render reports its error: the estimated relMSE from its own noise, the true error
//! against `--reference`, and progressive renders that stop at a target error or a time
//! limit, with the same bytes through every transport.
use crate::common;
use common::*;
use std::path::Path;

const CORNELL: &str = "scenes/cornell.toml";
const SMALL: [&str; 2] = ["--size", "48x48"];

fn stats(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `render` of the Cornell box at [`SMALL`] with `args`, writing `out` and its statistics
/// beside it (`out` as `.json`); returns the statistics.
fn render_stats(out: &Path, args: &[&str]) -> serde_json::Value {
    let st = out.with_extension("json");
    cli_render(
        CORNELL,
        out,
        &[&SMALL[..], args, &["--stats", st.to_str().unwrap()]].concat(),
    );
    stats(&st)
}

fn f(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number `{key}` in {v}"))
}

#[test]
fn the_estimate_tracks_the_true_error_against_a_reference() {
    let d = temp_dir("reference");
    let reference = d.join("ref.exr");
    cli_render(
        CORNELL,
        &reference,
        &[&SMALL[..], &["--spp", "2048", "--seed", "1"]].concat(),
    );
    let r = reference.to_str().unwrap();
    let s = render_stats(&d.join("a.exr"), &["--spp", "16", "--reference", r]);
    let (est, rel, rmse) = (f(&s, "est_rel_mse"), f(&s, "rel_mse"), f(&s, "rmse"));
    eprintln!("est {est:.4e}, true {rel:.4e}, rmse {rmse:.4e}");
    assert!(est > 0.0 && rmse > 0.0);
    // The true relMSE is the estimate's expectation plus the reference's own (1/128 as
    // large): over 6912 pixel-channels the two agree well.
    assert!((0.6..1.6).contains(&(rel / est)), "est {est}, true {rel}");
    assert_eq!(s["stopped_by"], "samples");
    // Four times the samples: about a quarter of the error, both estimated and true.
    let s4 = render_stats(&d.join("b.exr"), &["--spp", "64", "--reference", r]);
    let (est4, rel4) = (f(&s4, "est_rel_mse"), f(&s4, "rel_mse"));
    assert!((0.15..0.4).contains(&(est4 / est)), "{est4} / {est}");
    assert!((0.15..0.45).contains(&(rel4 / rel)), "{rel4} / {rel}");
}

#[test]
fn a_reference_of_another_size_or_a_bad_flag_is_refused_before_rendering() {
    let d = temp_dir("reference-bad");
    let reference = d.join("ref.exr");
    cli_render(CORNELL, &reference, &["--size", "16x16", "--spp", "1"]);
    for (args, needle) in [
        (
            vec!["--reference", reference.to_str().unwrap()],
            "the reference is 16x16 but the render is 48x48",
        ),
        (vec!["--reference", "/no/such.exr"], "/no/such.exr"),
        (
            vec!["--target-error=-1"],
            "--target-error must be a positive",
        ),
        (
            vec!["--target-error", "0"],
            "--target-error must be a positive",
        ),
        (
            vec!["--time-limit", "NaN"],
            "--time-limit must be a positive",
        ),
    ] {
        let mut cmd = distray_cmd(60);
        cmd.current_dir(ROOT)
            .args(["render", CORNELL, "--quiet", "-o"])
            .arg(d.join("x.png"))
            .args(SMALL)
            .args(&args);
        assert_fails_saying(&mut cmd, needle, &format!("{args:?}"));
    }
}

#[test]
fn a_target_error_stops_at_the_same_pass_through_every_transport() {
    let d = temp_dir("target");
    // A plain render tells which target stops between passes: aim between the estimates
    // after 16 and 32 samples.
    let probe = render_stats(
        &d.join("probe.exr"),
        &["--spp", "256", "--time-limit", "1e9"],
    );
    let passes = probe["passes"].as_array().unwrap().clone();
    let spps: Vec<u64> = passes.iter().map(|p| p["spp"].as_u64().unwrap()).collect();
    assert_eq!(spps, vec![4, 8, 16, 32, 64, 128, 256]);
    let est = |k: usize| passes[k]["est_rel_mse"].as_f64().unwrap();
    assert!(est(3) < est(2), "the estimate falls with samples");
    let target = ((est(2) * est(3)).sqrt()).to_string();
    let t: f64 = target.parse().unwrap();
    assert!(
        est(0) > t && est(1) > t && est(2) > t && est(3) <= t,
        "the passes' estimates {passes:?} must cross the target {t} between 16 and 32 spp"
    );

    let args = |st: &Path| -> Vec<String> {
        [
            &SMALL[..],
            &["--spp", "256", "--target-error", &target, "--stats"],
            &[st.to_str().unwrap()],
        ]
        .concat()
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let one = d.join("t1.exr");
    let st1 = d.join("t1.json");
    let a = args(&st1);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    cli_render(CORNELL, &one, &[&a[..], &["--threads", "1"]].concat());
    let s = stats(&st1);
    assert_eq!(s["stopped_by"], "target_error");
    assert_eq!(s["spp"], 32);
    assert!(f(&s, "est_rel_mse") <= target.parse::<f64>().unwrap());

    let mut others = vec![];
    let two = d.join("t2.exr");
    cli_render(CORNELL, &two, &[&a[..], &["--threads", "2"]].concat());
    others.push(("--threads 2", two));
    let tcp = d.join("tcp.exr");
    let st_tcp = d.join("tcp.json");
    let at = args(&st_tcp);
    let at: Vec<&str> = at.iter().map(String::as_str).collect();
    tcp_render(CORNELL, &tcp, &at, 2);
    assert_eq!(stats(&st_tcp)["spp"], 32);
    others.push(("serve with 2 TCP workers", tcp));
    #[cfg(feature = "mpi")]
    {
        let mpi = d.join("mpi.exr");
        mpi_render_ok(3, CORNELL, &mpi, &a);
        others.push(("mpirun -np 3", mpi));
    }
    assert_same_bytes("target error", &one, &others);

    // The progressive image is the plain 32-spp render, up to the f32 rounding of each
    // pass's sums.
    let plain = d.join("plain.exr");
    cli_render(CORNELL, &plain, &[&SMALL[..], &["--spp", "32"]].concat());
    let p = distray::image::read_image(&plain).unwrap();
    let q = distray::image::read_image(&one).unwrap();
    for (a, b) in p.pixels.iter().zip(&q.pixels) {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 1e-5 * a[c].abs().max(1e-3),
                "{a:?} {b:?}"
            );
        }
    }
}

#[test]
fn a_time_limit_stops_at_the_first_pass_boundary_after_it() {
    let d = temp_dir("time-limit");
    let s = render_stats(
        &d.join("s.exr"),
        &["--spp", "4096", "--time-limit", "0.000001"],
    );
    assert_eq!(s["stopped_by"], "time_limit");
    assert_eq!(s["spp"], 4, "the first pass always completes");
    assert_eq!(s["passes"].as_array().unwrap().len(), 1);
}

/// The render's own error estimate against the truth (a reference of another seed, corrected
/// for its own noise), for a path-traced and a stratified Whitted render. Before the estimate
/// used second differences of neighbouring strata, the Whitted ratio was 8–12.
#[test]
fn the_estimate_tracks_the_true_error_for_both_integrators() {
    // The truth is half the relMSE between two renders of different seeds (`pair_rel_mse`),
    // which holds no reference noise. Progressive Whitted renders (what `--target-error`
    // runs) estimate by batch means, unbiased for stratified samples: over groups of 8
    // renders at this size the ratio spreads with a standard deviation of about 0.13 around
    // 0.96 (40 renders, measured), so [0.55, 1.6] is more than 3 of them away. The path
    // tracer's independent samples: 2 renders, within [0.7, 1.4] as before.
    let d = common::temp_dir("estimate");
    for (scene, integrator, size, repeats, progressive, lo, hi) in [
        ("scenes/cornell.toml", "path", "32x32", "2", false, 0.7, 1.4),
        (
            "scenes/bump_sphere.toml",
            "whitted",
            "32x24",
            "8",
            true,
            0.55,
            1.6,
        ),
    ] {
        let csv = d.join(format!("{integrator}.csv"));
        let mut cmd = common::distray_cmd(600);
        cmd.current_dir(common::cli::ROOT)
            .args([
                "converge",
                scene,
                "--integrator",
                integrator,
                "--size",
                size,
            ])
            .args([
                "--reference-spp",
                "2048",
                "--spp",
                "64",
                "--repeats",
                repeats,
            ]);
        if progressive {
            cmd.arg("--progressive");
        }
        assert_succeeds(cmd.arg("-o").arg(&csv), &format!("converge {scene}"));
        let text = std::fs::read_to_string(&csv).unwrap();
        let (mut est, mut truth, mut pairs) = (0.0, 0.0, 0.0);
        for row in text.lines().skip(1) {
            let f: Vec<&str> = row.split(',').collect();
            est += f[4].parse::<f64>().unwrap();
            if !f[7].is_empty() {
                truth += f[7].parse::<f64>().unwrap();
                pairs += 1.0;
            }
        }
        let rows = text.lines().count() as f64 - 1.0;
        assert_eq!(pairs * 2.0, rows, "a pair error for every second render");
        let ratio = (est / rows) / (truth / pairs);
        assert!(
            (lo..=hi).contains(&ratio),
            "{scene} {integrator}: estimate / truth = {ratio:.3}, outside [{lo}, {hi}]"
        );
    }
}
