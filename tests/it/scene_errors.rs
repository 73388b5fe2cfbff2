//! Bad scene and camera files are rejected with the file, the line and what is wrong.
use crate::common;
use common::*;
use distray::scene::load_scene;

fn error_of(scene: &str) -> String {
    let cam = camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0);
    let msg = load_error("err", scene, &cam);
    assert!(
        msg.contains("scene.toml"),
        "the message names the file: {msg}"
    );
    msg
}

const MAT: &str = "[materials.m]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n";

/// Each scene must be refused with an error that names every one of its needles (a
/// `scene.toml:N:` needle is the line).
fn assert_refused(cases: &[(&str, &[&str])]) {
    for (scene, needles) in cases {
        let msg = error_of(scene);
        assert!(
            needles.iter().all(|n| msg.contains(n)),
            "{needles:?}: {msg}"
        );
    }
}

#[test]
fn unknown_and_misplaced_keys_name_their_line() {
    // Line numbers count the `camera = ...` line that write_scene puts first.
    assert_refused(&[
        (
            &format!(
                "{MAT}[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"m\"\nradus = 2\n"
            ),
            &["scene.toml:9:", "radus"],
        ),
        (
            &format!(
                "{MAT}[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"m\"\ncorner = [0, 0, 0]\n"
            ),
            &["scene.toml:5:", "corner"],
        ),
        (
            "[materials.m]\ntype = \"diffuse\"\nroughness = 0.5\n[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"m\"\n",
            &["scene.toml:2:", "roughness"],
        ),
        ("[render]\nwidht = 3\n", &["scene.toml:3:", "widht"]),
    ]);
}

#[test]
fn bad_references_and_values_are_named() {
    assert_refused(&[
        (
            "[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"nope\"\n",
            &["scene.toml:2:", "nope"],
        ),
        (
            &format!("{MAT}[[objects]]\ntype = \"sphere\"\nradius = -1\nmaterial = \"m\"\n"),
            &["scene.toml:5:", "radius"],
        ),
        (
            &format!(
                "{MAT}[[objects]]\ntype = \"mesh\"\nfile = \"missing.obj\"\nmaterial = \"m\"\n"
            ),
            &["scene.toml:5:", "missing.obj"],
        ),
        (
            "[materials.m]\ntype = \"diffuse\"\nalbedo = [1.5, 0, 0]\n[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"m\"\n",
            &["albedo"],
        ),
        (
            &format!(
                "{MAT}[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"m\"\ntransform = [{{ scale = [1, 0, 1] }}]\n"
            ),
            &["singular"],
        ),
        (
            &format!(
                "{MAT}[[objects]]\ntype = \"plane\"\nnormal = [0, 1, 0]\nmaterial = \"m\"\nemission = [1, 1, 1]\n"
            ),
            &["plane"],
        ),
        (
            "[render]\nintegrator = \"bdpt\"\n",
            &["scene.toml:3:", "bdpt"],
        ),
    ]);
}

#[test]
fn camera_files_are_checked_too() {
    let scene = write_scene(
        "camera-err",
        &format!("{MAT}[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"m\"\n"),
        "position = [0, 0, 5]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\nfov = 40\nfov_axes = \"x\"\n",
    );
    let msg = load_scene(&scene, None).err().expect("error").to_string();
    assert!(
        msg.contains("camera.toml:5:") && msg.contains("fov_axes"),
        "{msg}"
    );
    let d = scene.parent().unwrap();
    let msg = load_scene(&scene, Some(&d.join("nocamera.toml")))
        .err()
        .expect("error")
        .to_string();
    assert!(msg.contains("nocamera.toml"), "{msg}");
}

#[test]
fn the_cli_reports_errors_without_panicking() {
    let bin = env!("CARGO_BIN_EXE_distray");
    let p = write_scene(
        "cli-err",
        "[[objects]]\ntype = \"cube\"\n",
        &camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0),
    );
    let out = std::process::Command::new(bin)
        .args(["render", "--quiet"])
        .arg(&p)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("scene.toml:3:") && err.contains("cube") && !err.contains("panicked"),
        "{err}"
    );
    // An unwritable output path.
    let scene = &cornell_path();
    let out = std::process::Command::new(bin)
        .args(["render", scene, "--quiet"])
        .args(TINY)
        .args(["-o", "/nonexistent-dir/x.png"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/nonexistent-dir/x.png") && !err.contains("panicked"),
        "{err}"
    );
    // Bad flags.
    for args in [
        vec!["--size", "0x4"],
        vec!["--size", "65536x65536"],
        vec!["--size", "12x"],
        vec!["--max-depth", "0"],
        vec!["--integrator", "bdpt"],
        vec!["--spp", "0"],
        vec!["--threads", "0"],
        vec!["-o", "x.tiff"],
    ] {
        let out = std::process::Command::new(bin)
            .args(["render", scene, "--quiet"])
            .args(&args)
            .output()
            .unwrap();
        assert_ne!(out.status.code(), Some(0), "{args:?}");
        assert!(
            !String::from_utf8_lossy(&out.stderr).contains("panicked"),
            "{args:?}"
        );
    }
}

/// Every cause is printed once, in full: the exact text of a few errors.
#[test]
fn the_cli_prints_each_cause_once() {
    let bin = env!("CARGO_BIN_EXE_distray");
    let mesh_scene = |file: &str| {
        format!(
            "{MAT}[meshes.a]\nfile = \"{file}\"\n[[objects]]\ntype = \"mesh\"\nmesh = \"a\"\nmaterial = \"m\"\n"
        )
    };
    let p = write_scene(
        "once-empty",
        &mesh_scene("empty.obj"),
        &camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0),
    );
    let dir = p.parent().unwrap();
    std::fs::write(dir.join("empty.obj"), "v 0 0 0\nv 1 0 0\n").unwrap();
    let run = |scene: &std::path::Path| {
        let out = std::process::Command::new(bin)
            .current_dir(scene.parent().unwrap())
            .args(["render", "--quiet", "scene.toml", "-o", "x.png"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        String::from_utf8_lossy(&out.stderr).trim_end().to_string()
    };
    assert_eq!(
        run(&p),
        "distray: error: scene.toml:7: empty.obj: the mesh has no faces (a point cloud or \
         empty file; 2 vertices): nothing to render"
    );
    for missing in ["missing.obj", "missing.ply"] {
        let p = write_scene(
            &format!("once-{missing}"),
            &mesh_scene(missing),
            &camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0),
        );
        assert_eq!(
            run(&p),
            format!(
                "distray: error: scene.toml:7: {missing}: No such file or directory (os error 2)"
            )
        );
    }
    let p = write_scene(
        "once-texture",
        "[textures.t]\ntype = \"image\"\nfile = \"none.png\"\n[materials.m]\ntype = \"diffuse\"\nalbedo = \"t\"\n[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"m\"\n",
        &camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0),
    );
    let err = run(&p);
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
    assert!(err.contains("none.png"), "{err}");
}
