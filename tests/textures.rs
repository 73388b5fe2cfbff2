//! Textures in whole renders: exact colours where the estimator has no variance, bad names and
//! keys rejected with the file and line, and noise that is the same on every path.
mod common;
use common::*;
use std::path::Path;

/// A diffuse square [-1,1]² at z = 0 facing a camera at z = 1 with a 90° field of view, so it
/// fills the image, under a constant white environment. With the path tracer at max_depth 2
/// each sample of a pixel is exactly the albedo there (cosine sampling of a constant sky), so
/// the rendered pixel is the texture's value, with no noise.
fn square_scene(albedo: &str, textures: &str) -> String {
    format!(
        r#"
[render]
width = 32
height = 32
spp = 4
integrator = "path"
max_depth = 2

[environment]
radiance = [1, 1, 1]

[materials.m]
type = "diffuse"
albedo = {albedo}

{textures}

[[objects]]
type = "quad"
corner = [-1, -1, 0]
edge_u = [2, 0, 0]
edge_v = [0, 2, 0]
material = "m"
"#
    )
}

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
        &square_scene(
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
    let image = film.image(s.spp);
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
        &square_scene(
            "\"board\"",
            "[textures.board]\ntype = \"checker\"\neven = [0.9, 0.9, 0.9]\nodd = [0.1, 0.2, 0.3]\nscale = 2",
        ),
        &square_camera(),
    );
    let (_, s, film, _) = render(&scene, 1, |_| {});
    let image = film.image(s.spp);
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
        square_scene(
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
    let img = fa1.image(4);
    let reds: Vec<f32> = img.pixels.iter().map(|p| p[0]).collect();
    let (lo, hi) = reds
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    assert!(hi - lo > 0.3, "marble range {lo}..{hi}");
}

fn load_err(tag: &str, scene: &str) -> String {
    let p = write_scene(tag, scene, &square_camera());
    match distray::scene::load_scene(&p, None) {
        Ok(_) => panic!("{tag}: accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_textures_are_named_with_file_and_line() {
    let e = load_err("tex-unknown", &square_scene("\"nope\"", ""));
    assert!(
        e.contains("scene.toml:") && e.contains("unknown texture `nope`"),
        "{e}"
    );
    let e = load_err(
        "tex-key",
        &square_scene(
            "\"t\"",
            "[textures.t]\ntype = \"checker\"\nfile = \"x.png\"",
        ),
    );
    assert!(
        e.contains("scene.toml:") && e.contains("`file` does not apply"),
        "{e}"
    );
    let e = load_err(
        "tex-missing",
        &square_scene(
            "\"t\"",
            "[textures.t]\ntype = \"image\"\nfile = \"missing.png\"",
        ),
    );
    assert!(
        e.contains("scene.toml:") && e.contains("missing.png"),
        "{e}"
    );
    let e = load_err(
        "tex-octaves",
        &square_scene("\"t\"", "[textures.t]\ntype = \"turbulence\"\noctaves = 40"),
    );
    assert!(e.contains("octaves"), "{e}");
    let e = load_err(
        "tex-colour",
        &square_scene(
            "\"t\"",
            "[textures.t]\ntype = \"checker\"\neven = [2, 0, 0]",
        ),
    );
    assert!(e.contains("`even` must be in [0, 1]"), "{e}");
}

#[test]
fn unused_textures_are_not_loaded() {
    // A texture no material names, pointing at a file that does not exist: never opened.
    let scene = write_scene(
        "tex-unused",
        &square_scene(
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
