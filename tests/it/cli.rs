//! `distray info` and `distray diff` through the binary.
use crate::common;
use common::*;
use std::process::Command;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_distray"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn info_reports_what_the_scene_uses() {
    let scene = &cornell_path();
    let (code, out, err) = run(&["info", scene, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["objects"], 8);
    assert_eq!(v["mesh_objects"], 8);
    assert_eq!(v["unique_triangles"], 36); // 6 quads of 2 and 2 boxes of 12
    assert_eq!(v["area_lights"], 1);
    assert_eq!(v["point_lights"], 0);
    assert_eq!(v["materials"].as_array().unwrap().len(), 3);
    assert!(v["load_seconds"].as_f64().unwrap() >= 0.0);
    let rss = v["resident_bytes"].as_u64().unwrap();
    assert!(rss > 1 << 20 && rss < 1 << 32, "resident {rss}");
    assert!(v["textures"].as_array().unwrap().is_empty());
    let (code, out, _) = run(&["info", scene]);
    assert_eq!(code, 0);
    assert!(out.contains("36 stored") && out.contains("1 area"), "{out}");
}

#[test]
fn info_shows_a_point_lit_sphere_pays_for_nothing_else() {
    let scene = write_scene(
        "info-sphere",
        "[materials.m]\ntype = \"diffuse\"\n\n[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"m\"\n\n[[lights]]\ntype = \"point\"\nposition = [0, 3, 0]\nintensity = [5, 5, 5]\n",
        &camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 40.0),
    );
    let (code, out, err) = run(&["info", scene.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["distinct_meshes"], 0);
    assert_eq!(v["unique_triangles"], 0);
    assert_eq!(v["area_lights"], 0);
    assert!(v["textures"].as_array().unwrap().is_empty());
    let left: Vec<&str> = v["left_out"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    for what in [
        "triangle BVH",
        "area-light sampling tables",
        "textures",
        "normal and bump maps",
    ] {
        assert!(left.contains(&what), "{what} not left out: {left:?}");
    }
    // The Cornell box needs its triangle BVH and its area light's tables.
    let (_, out, _) = run(&["info", &cornell_path(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let left = v["left_out"].to_string();
    assert!(
        !left.contains("triangle BVH") && !left.contains("area-light"),
        "{left}"
    );
}

#[test]
fn preview_renders_a_quarter_size_with_few_samples() {
    let scene = &cornell_path();
    let d = temp_dir("cli-preview");
    let stats = d.join("p.json");
    let out = d.join("p.png");
    // `render --preview ARGS`, which must succeed; returns its statistics.
    let preview = |args: &[&str]| -> serde_json::Value {
        let (o, st) = (out.to_str().unwrap(), stats.to_str().unwrap());
        let all = [
            &["render", scene, "--preview"],
            args,
            &["--quiet", "-o", o, "--stats", st],
        ];
        let (code, _, err) = run(&all.concat());
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap()
    };
    let v = preview(&[]);
    let (w, h, spp) = (
        v["width"].as_u64().unwrap(),
        v["height"].as_u64().unwrap(),
        v["spp"].as_u64().unwrap(),
    );
    // A quarter of the scene's own size, and at most 4 spp.
    let full: toml::Value = toml::from_str(&std::fs::read_to_string(scene).unwrap()).unwrap();
    let r = &full["render"];
    assert_eq!(w, r["width"].as_integer().unwrap() as u64 / 4);
    assert_eq!(h, r["height"].as_integer().unwrap() as u64 / 4);
    assert_eq!(spp, 4.min(r["spp"].as_integer().unwrap() as u64));
    // An explicit --spp still wins.
    assert_eq!(preview(&["--spp", "2"])["spp"], 2);
}

#[test]
fn diff_compares_renders_and_files() {
    let scene = &cornell_path();
    let d = temp_dir("cli-diff");
    let a = d.join("a.exr");
    let b = d.join("b.exr");
    let stats = d.join("stats.json");
    for (out, seed) in [(&a, "1"), (&b, "2")] {
        let (code, _, err) = run(&[
            "render",
            scene,
            "--quiet",
            "--size",
            "32x32",
            "--spp",
            "4",
            "--seed",
            seed,
            "--stats",
            stats.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        assert!(
            err.contains("M samples/s") && err.contains("NaN/Inf samples discarded"),
            "{err}"
        );
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    for key in [
        "seconds",
        "load_seconds",
        "width",
        "height",
        "spp",
        "camera_samples",
        "rays",
        "samples_per_second",
        "nan_samples",
        "threads",
        "transport",
        "integrator",
    ] {
        assert!(s.get(key).is_some(), "stats lack {key}");
    }
    assert_eq!(s["camera_samples"], 32 * 32 * 4);
    assert_eq!(s["transport"], "local");
    let (code, out, _) = run(&["diff", a.to_str().unwrap(), a.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["bit_identical"], true);
    assert_eq!(v["rmse"], 0.0);
    let (code, out, _) = run(&["diff", a.to_str().unwrap(), b.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["bit_identical"], false);
    assert!(v["rmse"].as_f64().unwrap() > 0.0 && v["rel_mse"].as_f64().unwrap() > 0.0);
    let (code, _, err) = run(&["diff", a.to_str().unwrap(), "/nonexistent.exr"]);
    assert_eq!(code, 1);
    assert!(err.contains("/nonexistent.exr"), "{err}");
}

/// Renders `scene` under an address-space limit of `kib` KiB; returns the exit code and stderr,
/// having checked that no image was written and nothing panicked or aborted.
fn render_under_ulimit(scene: &std::path::Path, kib: u64, args: &[&str]) -> (Option<i32>, String) {
    let out = temp_dir("ulimit").join("out.png");
    let mut c = Command::new("sh");
    c.args(["-c", &format!("ulimit -v {kib} && exec \"$@\""), "sh"])
        .arg(env!("CARGO_BIN_EXE_distray"))
        .arg("render")
        .arg(scene)
        .args(args)
        .args(["--spp", "1", "--quiet", "--threads", "1", "-o"])
        .arg(&out);
    strip_launcher_env(&mut c);
    let o = c.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        !err.contains("panicked") && !err.contains("memory allocation"),
        "{err}"
    );
    assert!(!out.exists());
    (o.status.code(), err)
}

#[test]
fn a_frame_too_large_for_memory_is_an_error_not_an_abort() {
    // Under an address-space limit of 8 GB, the film of a 16384×16384 frame (48 bytes a pixel,
    // 12 GiB) cannot be allocated: the render must say so and exit, not abort with a backtrace.
    let scene = std::path::PathBuf::from(cornell_path());
    let (code, err) = render_under_ulimit(&scene, 8_000_000, &["--size", "16384x16384"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(
            "not enough memory for the film of 16384×16384 pixels: it needs 12.0 GiB \
             (12884901888 bytes)"
        ),
        "{err}"
    );
}

#[test]
fn a_mesh_too_large_for_memory_is_an_error_not_an_abort() {
    // 4,000,000 triangles (one, repeated: a small file) need 2 GiB of room for their BVH's
    // build; under a limit of 1 GB the scene says so, and what needed how much.
    let scene = scene_file(16, 16, 1, &[])
        .diffuse("m", "[0.5, 0.5, 0.5]")
        .object("mesh", &["file = \"many.ply\"", "material = \"m\""])
        .environment("[1, 1, 1]")
        .text();
    let path = write_scene("oom-mesh", &scene, &camera([0.0, 0.0, 2.0], [0.0; 3], 60.0));
    let faces = 4_000_000;
    let mut ply = format!(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nelement face {faces}\nproperty list uchar int vertex_indices\n\
         end_header\n0 0 0\n1 0 0\n0 1 0\n"
    );
    ply.push_str(&"3 0 1 2\n".repeat(faces));
    std::fs::write(path.with_file_name("many.ply"), ply).unwrap();
    let (code, err) = render_under_ulimit(&path, 1_000_000, &[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "{}: the scene's single-use meshes: not enough memory for the BVH of a mesh of \
             4000000 triangles: it needs 1.9 GiB (2048000000 bytes)",
            path.display()
        )),
        "{err}"
    );
}

#[test]
fn a_texture_too_large_for_memory_is_an_error_naming_the_file() {
    // A 16384×16384 grey PNG (small on disk: one value) decodes to 256 MiB of samples and 3 GiB
    // of linear RGB texels. Under an address-space limit of 2.5 GB the texels cannot be
    // allocated: the render names the file and what needed how much, and does not abort.
    let scene = scene_file(16, 16, 1, &[])
        .table(
            "[textures.huge]",
            &["type = \"image\"", "file = \"huge.png\""],
        )
        .diffuse("m", "\"huge\"")
        .quad("[-1, -1, 0]", "[2, 0, 0]", "[0, 2, 0]", "m", &[])
        .environment("[1, 1, 1]")
        .text();
    let path = write_scene(
        "oom-texture",
        &scene,
        &camera([0.0, 0.0, 2.0], [0.0; 3], 60.0),
    );
    let side = 16384u32;
    let grey = ::image::GrayImage::from_pixel(side, side, ::image::Luma([128]));
    grey.save(path.with_file_name("huge.png")).unwrap();
    drop(grey);
    let (code, err) = render_under_ulimit(&path, 2_500_000, &[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(
            "huge.png: not enough memory for the linear RGB texels of a 16384×16384 image: \
             it needs 3.0 GiB (3221225472 bytes)"
        ),
        "{err}"
    );
}
