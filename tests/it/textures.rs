//! Textures in whole renders: exact colours where the estimator has no variance, bad names and
//! keys rejected with the file and line, and noise that is the same on every path.
use crate::common;
use common::*;
use std::path::Path;

fn square_camera() -> String {
    camera([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 90.0)
}

fn srgb(v: u8) -> f32 {
    let c = v as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

#[test]
fn an_image_texture_gives_its_decoded_texels() {
    // Two texels: red on the left (u < 0.5), green on the right.
    let scene = write_scene(
        "imgtex",
        &sky_square(
            "\"halves\"",
            "[textures.halves]\ntype = \"image\"\nfile = \"two halves.png\"\nwrap = \"clamp\"",
        ),
        &square_camera(),
    );
    let dir = scene.parent().unwrap();
    let img = image::RgbImage::from_raw(2, 1, vec![200, 0, 0, 0, 150, 0]).unwrap();
    img.save(dir.join("two halves.png")).unwrap();
    let (loaded, s, film, stats) = render(&scene, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0);
    assert_eq!(
        loaded.scene.info.textures,
        vec!["halves (image)".to_string()]
    );
    assert!(
        loaded.files.iter().any(|f| f.ends_with("two halves.png")),
        "the image is an asset of the scene, hashed for workers"
    );
    let image = film.image(s.spp).unwrap();
    let px = |x: u32, y: u32| image.pixels[(y * 32 + x) as usize];
    // Image x runs along +x world (the quad's u), pixel rows top to bottom.
    for y in [4, 16, 27] {
        let left = px(4, y);
        let right = px(27, y);
        assert!(
            (left[0] - srgb(200)).abs() < 1e-4 && left[1].abs() < 1e-6,
            "{left:?}"
        );
        assert!(
            (right[1] - srgb(150)).abs() < 1e-4 && right[0].abs() < 1e-6,
            "{right:?}"
        );
    }
}

#[test]
fn a_checker_alternates_on_the_uvs() {
    let scene = write_scene(
        "checker",
        &sky_square(
            "\"board\"",
            "[textures.board]\ntype = \"checker\"\neven = [0.9, 0.9, 0.9]\nodd = [0.1, 0.2, 0.3]\nscale = 2",
        ),
        &square_camera(),
    );
    let (_, s, film, _) = render(&scene, 1, |_| {});
    let image = film.image(s.spp).unwrap();
    let px = |x: u32, y: u32| image.pixels[(y * 32 + x) as usize];
    // Four squares: bottom-left (u, v < 0.5) is even.
    let bottom_left = px(6, 26);
    let top_left = px(6, 6);
    let top_right = px(26, 6);
    assert!((bottom_left[0] - 0.9).abs() < 1e-5, "{bottom_left:?}");
    assert!((top_left[2] - 0.3).abs() < 1e-5, "{top_left:?}");
    assert!((top_right[0] - 0.9).abs() < 1e-5, "{top_right:?}");
}

#[test]
fn turbulence_is_the_same_on_every_path_and_follows_its_seed() {
    let marble = |seed: u64| {
        sky_square(
            "\"stone\"",
            &format!(
                "[textures.stone]\ntype = \"marble\"\nscale = 3\nfrequency = 4\nseed = {seed}"
            ),
        )
    };
    let a = write_scene("marble-a", &marble(1), &square_camera());
    let b = write_scene("marble-b", &marble(2), &square_camera());
    let (_, _, fa1, _) = render(&a, 1, |_| {});
    let (_, _, fa2, _) = render(&a, 2, |_| {});
    let (_, _, fb, _) = render(&b, 2, |_| {});
    assert_eq!(fa1.pixels, fa2.pixels);
    assert_ne!(fa1.pixels, fb.pixels, "the noise seed changes nothing");
    // The marble varies across the square (it is not a constant).
    let img = fa1.image(4).unwrap();
    let reds: Vec<f32> = img.pixels.iter().map(|p| p[0]).collect();
    let (lo, hi) = reds
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    assert!(hi - lo > 0.3, "marble range {lo}..{hi}");
}

fn load_err(tag: &str, scene: &str) -> String {
    load_error(tag, scene, &square_camera())
}

#[test]
fn bad_textures_are_named_with_file_and_line() {
    let e = load_err("tex-unknown", &sky_square("\"nope\"", ""));
    assert!(
        e.contains("scene.toml:") && e.contains("unknown texture `nope`"),
        "{e}"
    );
    // Texture `t` of the albedo: its table, and what the error must say (with the file and
    // line where `at_line`).
    for (tag, texture, needle, at_line) in [
        (
            "tex-key",
            "[textures.t]\ntype = \"checker\"\nfile = \"x.png\"",
            "`file` does not apply",
            true,
        ),
        (
            "tex-missing",
            "[textures.t]\ntype = \"image\"\nfile = \"missing.png\"",
            "missing.png",
            true,
        ),
        (
            "tex-octaves",
            "[textures.t]\ntype = \"turbulence\"\noctaves = 40",
            "octaves",
            false,
        ),
        (
            "tex-colour",
            "[textures.t]\ntype = \"checker\"\neven = [2, 0, 0]",
            "`even` must be in [0, 1]",
            false,
        ),
    ] {
        let e = load_err(tag, &sky_square("\"t\"", texture));
        assert!(
            (!at_line || e.contains("scene.toml:")) && e.contains(needle),
            "{e}"
        );
    }
}

#[test]
fn unused_textures_are_not_loaded() {
    // A texture no material names, pointing at a file that does not exist: never opened.
    let scene = write_scene(
        "tex-unused",
        &sky_square(
            "[0.5, 0.5, 0.5]",
            "[textures.ghost]\ntype = \"image\"\nfile = \"does not exist.png\"",
        ),
        &square_camera(),
    );
    let loaded = distray::scene::load_scene(&scene, None).unwrap();
    assert!(loaded.scene.info.textures.is_empty());
    assert!(loaded.scene.textures.is_empty());
    assert!(
        !Path::new(&scene)
            .with_file_name("does not exist.png")
            .exists()
    );
}
