//! Normal and bump maps in whole renders: a flat map changes nothing, a tilted one scales the
//! light by the cosine, degenerate UVs give no NaN, and bumps are finite and visible.
use crate::common;
use common::*;

/// A diffuse square [-1,1]² at z = 0 seen from z = 1 with a 90° field of view (it fills the
/// image), under a point light at (0, 0, 2). Whitted with one sample per pixel: the only
/// randomness is the pixel jitter, identical between renders with the same seed.
fn lit_square(extra_material: &str, textures: &str) -> String {
    let material = [
        "type = \"diffuse\"",
        "albedo = [0.8, 0.8, 0.8]",
        extra_material,
    ];
    scene_file(24, 24, 1, &["integrator = \"whitted\"", "max_depth = 2"])
        .table("[materials.m]", &material)
        .raw(textures)
        .quad("[-1, -1, 0]", "[2, 0, 0]", "[0, 2, 0]", "m", &[])
        .point_light("[0, 0, 2]", "[4, 4, 4]")
        .text()
}

fn cam() -> String {
    camera([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 90.0)
}

/// Renders with a 1×1 PNG normal map of the given bytes; returns the image.
fn with_map(tag: &str, texel: [u8; 3]) -> Vec<[f32; 3]> {
    with_scaled_map(tag, texel, "")
}

/// [`with_map`] with more material lines (`normal_scale = 2`).
fn with_scaled_map(tag: &str, texel: [u8; 3], scale: &str) -> Vec<[f32; 3]> {
    let scene = write_scene(
        tag,
        &lit_square(
            &format!("normal_map = \"n\"\n{scale}"),
            "[textures.n]\ntype = \"image\"\nfile = \"normal map.png\"",
        ),
        &cam(),
    );
    image::RgbImage::from_raw(1, 1, texel.to_vec())
        .unwrap()
        .save(scene.parent().unwrap().join("normal map.png"))
        .unwrap();
    let (loaded, s, film, stats) = render(&scene, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0);
    assert_eq!(loaded.scene.info.normal_maps, 1);
    film.image(s.spp).unwrap().pixels
}

fn plain() -> Vec<[f32; 3]> {
    let scene = write_scene("nm-plain", &lit_square("", ""), &cam());
    let (_, s, film, _) = render(&scene, 2, |_| {});
    film.image(s.spp).unwrap().pixels
}

#[test]
fn a_flat_normal_map_renders_as_no_map() {
    let flat = with_map("nm-flat", [128, 128, 255]);
    let none = plain();
    // 8 bits cannot encode 0.5: 128 is a tilt of 0.22°, which moves no pixel by 1%.
    for (a, b) in flat.iter().zip(&none) {
        assert!(b[0] > 0.0);
        assert!((a[0] / b[0] - 1.0).abs() < 0.01, "{a:?} vs {b:?}");
    }
}

/// The summed red of the four centre pixels, which see the light along the geometric normal.
fn centre(img: &[[f32; 3]]) -> f32 {
    [(11, 11), (12, 11), (11, 12), (12, 12)]
        .iter()
        .map(|&(x, y)| img[y * 24 + x][0])
        .sum::<f32>()
}

#[test]
fn a_tilted_normal_map_scales_the_light_by_the_cosine() {
    // 30° towards +u: (sin 30°, 0, cos 30°) → bytes (191, 128, 238).
    let tilted = with_map("nm-tilt", [191, 128, 238]);
    let none = plain();
    let n = glam::Vec3::new(191.0, 128.0, 238.0) / 255.0 * 2.0 - 1.0;
    let cos = n.normalize().z;
    let ratio = centre(&tilted) / centre(&none);
    assert!((ratio - cos).abs() < 0.02, "ratio {ratio}, cos {cos}");
}

#[test]
fn normal_scale_scales_the_maps_tilt_as_gltf_does() {
    // The 30° map of the test above at scale 0 is flat; at scale 2 the light falls by the
    // cosine of normalize((2x, 2y, z)) (the glTF spec's scaledNormal), 0.64 against 0.87.
    let texel = [191, 128, 238];
    let none = plain();
    let flat = with_scaled_map("nm-scale0", texel, "normal_scale = 0");
    let ratio = centre(&flat) / centre(&none);
    assert!((ratio - 1.0).abs() < 0.005, "scale 0: ratio {ratio}");
    let n = glam::Vec3::new(191.0, 128.0, 238.0) / 255.0 * 2.0 - 1.0;
    let cos2 = (n * glam::Vec3::new(2.0, 2.0, 1.0)).normalize().z;
    let doubled = with_scaled_map("nm-scale2", texel, "normal_scale = 2");
    let ratio = centre(&doubled) / centre(&none);
    assert!(
        (ratio - cos2).abs() < 0.02,
        "scale 2: ratio {ratio}, cos {cos2}"
    );
    assert!(
        (ratio - n.normalize().z).abs() > 0.1,
        "scale 2 differs from scale 1"
    );
    // Scale 1 is the plain map, bit for bit.
    assert_eq!(
        with_scaled_map("nm-scale1", texel, "normal_scale = 1"),
        with_map("nm-scale1b", texel)
    );
}

#[test]
fn degenerate_uvs_and_bumps_stay_finite() {
    // A mesh whose UVs are all the same point: no tangent, so the frame comes from the normal.
    let dir = temp_dir("nm-degenerate");
    std::fs::write(
        dir.join("flat.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0.5 0.5\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\nf 1/1/1 3/1/1 4/1/1\n",
    )
    .unwrap();
    image::RgbImage::from_raw(1, 1, vec![200, 90, 230])
        .unwrap()
        .save(dir.join("n.png"))
        .unwrap();
    std::fs::write(dir.join("camera.toml"), cam()).unwrap();
    let scene = dir.join("scene.toml");
    let body = lit_square(
        "normal_map = \"n\"",
        "[textures.n]\ntype = \"image\"\nfile = \"n.png\"",
    )
    .replace(
        "type = \"quad\"\ncorner = [-1, -1, 0]\nedge_u = [2, 0, 0]\nedge_v = [0, 2, 0]",
        "type = \"mesh\"\nfile = \"flat.obj\"",
    );
    std::fs::write(&scene, format!("camera = \"camera.toml\"\n{body}")).unwrap();
    let (_, s, film, stats) = render(&scene, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0);
    let img = film.image(s.spp).unwrap();
    assert!(img.pixels.iter().all(|p| p.iter().all(|c| c.is_finite())));
    assert!(img.pixels.iter().any(|p| p[0] > 0.0));

    // A marble bump on the square, under both integrators.
    let bumped = lit_square(
        "bump = \"b\"\nbump_strength = 0.05",
        "[textures.b]\ntype = \"marble\"\nscale = 4\nfrequency = 6",
    );
    let scene = write_scene("nm-bump", &bumped, &cam());
    let none = plain();
    use distray::scene::desc::IntegratorKind;
    for integrator in [IntegratorKind::Whitted, IntegratorKind::Path] {
        // Whitted keeps the plain render's 1 spp (same jitter), so only the bump differs.
        let (_, s, film, stats) = render(&scene, 2, |s| {
            s.integrator = integrator;
            if integrator == IntegratorKind::Path {
                s.spp = 4;
            }
        });
        assert_eq!(stats.dist.nan_samples, 0, "{integrator:?}");
        let img = film.image(s.spp).unwrap();
        assert!(
            img.pixels
                .iter()
                .all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0))
        );
        if integrator == IntegratorKind::Whitted {
            let differ = img
                .pixels
                .iter()
                .zip(&none)
                .filter(|(a, b)| (a[0] - b[0]).abs() > 1e-3)
                .count();
            assert!(differ > 100, "the bump changed only {differ} pixels");
        }
    }
}

#[test]
fn bad_normal_maps_are_rejected_with_the_line() {
    let load = |tag: &str, mat: &str, tex: &str| load_error(tag, &lit_square(mat, tex), &cam());
    let e = load(
        "nm-not-image",
        "normal_map = \"c\"",
        "[textures.c]\ntype = \"checker\"",
    );
    assert!(
        e.contains("scene.toml:") && e.contains("must name an image texture"),
        "{e}"
    );
    let e = load(
        "nm-both",
        "normal_map = \"c\"\nbump = \"c\"",
        "[textures.c]\ntype = \"checker\"",
    );
    assert!(e.contains("not both"), "{e}");
    let e = load("nm-strength", "bump_strength = 2", "");
    assert!(e.contains("`bump_strength` needs `bump`"), "{e}");
    let e = load("nm-scale-alone", "normal_scale = 2", "");
    assert!(
        e.contains("scene.toml:") && e.contains("`normal_scale` needs `normal_map`"),
        "{e}"
    );
    let e = load(
        "nm-scale-nan",
        "normal_map = \"n\"\nnormal_scale = nan",
        "[textures.n]\ntype = \"image\"\nfile = \"n.png\"",
    );
    assert!(e.contains("`normal_scale` must be finite"), "{e}");
}
