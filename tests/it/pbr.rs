//! The glTF `pbr` material in whole renders: with `specular = 0` it renders exactly as
//! `diffuse` of the same albedo (the sampling is identical draw for draw, so the images agree
//! bit for bit, not only within noise); its metallic-roughness texture multiplies roughness
//! and metallic; and its keys are checked at their line.
use crate::common;
use common::*;

/// A small lit scene around material `m` (given as the lines of its table): a sphere of `m`
/// on a diffuse floor, under an area light, a point light and a dim sky, path traced or
/// Whitted at 24×24.
fn scene(material: &[&str], integrator: &str, textures: &str) -> String {
    let integrator = format!("integrator = \"{integrator}\"");
    scene_file(24, 24, 8, &[&integrator, "max_depth = 4"])
        .environment("[0.1, 0.1, 0.1]")
        .raw(textures)
        .table("[materials.m]", material)
        .sphere("[0, 1, 0]", "1", "m")
        .floor("floor", "[0.6, 0.6, 0.6]")
        .diffuse("lamp", "[0, 0, 0]")
        .quad(
            "[-1, 3, -1]",
            "[0, 0, 2]",
            "[2, 0, 0]",
            "lamp",
            &["emission = [4, 4, 4]"],
        )
        .point_light("[3, 3, 3]", "[5, 5, 5]")
        .text()
}

fn cam() -> String {
    camera([0.0, 1.5, 5.0], [0.0, 1.0, 0.0], 40.0)
}

fn pixels(tag: &str, scene_text: &str) -> Vec<[f32; 3]> {
    let path = write_scene(tag, scene_text, &cam());
    let (_, s, film, stats) = render(&path, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0, "{tag}");
    film.image(s.spp).unwrap().pixels
}

#[test]
fn specular_zero_renders_exactly_as_diffuse() {
    for integrator in ["path", "whitted"] {
        let diffuse = pixels(
            "pbr-diffuse",
            &scene(
                &["type = \"diffuse\"", "albedo = [0.7, 0.4, 0.2]"],
                integrator,
                "",
            ),
        );
        let pbr = pixels(
            "pbr-spec0",
            &scene(
                &[
                    "type = \"pbr\"",
                    "base_color = [0.7, 0.4, 0.2]",
                    "metallic = 0",
                    "roughness = 0.5",
                    "specular = 0",
                ],
                integrator,
                "",
            ),
        );
        assert!(diffuse.iter().any(|p| p[0] > 0.05), "the sphere is lit");
        assert!(
            pbr == diffuse,
            "{integrator}: {}",
            max_difference(&pbr, &diffuse)
        );
        // With its specular layer the same material is visibly different.
        let glossy = pixels(
            "pbr-spec1",
            &scene(
                &[
                    "type = \"pbr\"",
                    "base_color = [0.7, 0.4, 0.2]",
                    "metallic = 0",
                    "roughness = 0.5",
                ],
                integrator,
                "",
            ),
        );
        assert!(max_difference(&glossy, &diffuse) > 1e-2, "{integrator}");
    }
}

/// The largest difference between two images, per channel.
fn max_difference(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs()))
        .fold(0.0, f32::max)
}

/// A metallic-roughness texture of G = 0, B = 255 turns a rough metal into a smooth one: the
/// render equals `metal` with roughness 0 (the same Schlick mirror) up to rounding (the
/// filtered texel is 1 within an ulp, so a 1e-7 diffuse share may remain).
#[test]
fn the_metallic_roughness_texture_multiplies_roughness_and_metallic() {
    let png = |dir: &std::path::Path| {
        image::RgbImage::from_raw(1, 1, vec![255, 0, 255])
            .unwrap()
            .save(dir.join("mr.png"))
            .unwrap();
    };
    let tex = "[textures.mr]\ntype = \"image\"\nfile = \"mr.png\"";
    let text = scene(
        &[
            "type = \"pbr\"",
            "base_color = [0.9, 0.7, 0.3]",
            "metallic = 1",
            "roughness = 0.8",
            "metallic_roughness = \"mr\"",
        ],
        "whitted",
        tex,
    );
    let path = write_scene("pbr-mr", &text, &cam());
    png(path.parent().unwrap());
    let (loaded, s, film, _) = render(&path, 2, |_| {});
    assert_eq!(
        loaded.scene.material_metallic_roughness,
        vec![Some(0), None, None]
    );
    let textured = film.image(s.spp).unwrap().pixels;
    let metal = pixels(
        "pbr-metal",
        &scene(
            &[
                "type = \"metal\"",
                "reflectance = [0.9, 0.7, 0.3]",
                "roughness = 0",
            ],
            "whitted",
            "",
        ),
    );
    let d = max_difference(&textured, &metal);
    assert!(d < 1e-5, "textured pbr vs smooth metal: {d}");
    let rough = pixels(
        "pbr-rough",
        &scene(
            &[
                "type = \"pbr\"",
                "base_color = [0.9, 0.7, 0.3]",
                "metallic = 1",
                "roughness = 0.8",
            ],
            "whitted",
            "",
        ),
    );
    assert!(max_difference(&rough, &metal) > 1e-2);
}

#[test]
fn bad_pbr_keys_are_refused_at_their_line() {
    let cases: [(&str, &str); 7] = [
        (
            "albedo = [0.5, 0.5, 0.5]",
            "key `albedo` does not apply to a pbr material",
        ),
        ("metallic = 1.5", "`metallic` must be in [0, 1], not 1.5"),
        ("roughness = -0.1", "`roughness` must be in [0, 1]"),
        ("transmission = 2", "`transmission` must be in [0, 1]"),
        (
            "specular_color = [-1, 0, 0]",
            "`specular_color` must be finite and at least 0",
        ),
        ("ior = 0", "`ior` must be positive"),
        (
            "transmission = 0.5\ntwo_sided = false",
            "a transmissive material must be two-sided",
        ),
    ];
    let cam = camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0);
    for (line, needle) in cases {
        let text = format!(
            "[materials.m]\ntype = \"pbr\"\n{line}\n[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"m\"\n"
        );
        let msg = load_error("pbr-err", &text, &cam);
        assert!(
            msg.contains("scene.toml:2:") && msg.contains(needle),
            "{line}: {msg}"
        );
    }
    let text = "[textures.c]\ntype = \"checker\"\n[materials.m]\ntype = \"pbr\"\nmetallic_roughness = \"c\"\n[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"m\"\n";
    let msg = load_error("pbr-err-tex", text, &cam);
    assert!(
        msg.contains("scene.toml:4:")
            && msg.contains("`metallic_roughness` must name an image texture"),
        "{msg}"
    );
}

/// Glassy, glossy and metallic `pbr` spheres (rough and smooth transmission, a smooth
/// plastic mixing delta and non-delta lobes) render without a NaN or a negative value
/// under both integrators, and not black.
#[test]
fn transmissive_and_mixed_materials_render_finite() {
    for integrator in ["path", "whitted"] {
        for material in [
            &[
                "type = \"pbr\"",
                "metallic = 0",
                "roughness = 0",
                "transmission = 1",
            ][..],
            &[
                "type = \"pbr\"",
                "metallic = 0",
                "roughness = 0.3",
                "transmission = 1",
                "ior = 1.33",
            ],
            &[
                "type = \"pbr\"",
                "base_color = [0.2, 0.5, 0.8]",
                "metallic = 0",
                "roughness = 0",
            ],
            &[
                "type = \"pbr\"",
                "metallic = 0.5",
                "roughness = 0.2",
                "transmission = 0.5",
            ],
        ] {
            let img = pixels("pbr-finite", &scene(material, integrator, ""));
            assert!(
                img.iter().flatten().all(|v| v.is_finite() && *v >= 0.0),
                "{integrator} {material:?}"
            );
            assert!(img.iter().any(|p| p[0] > 0.01), "{integrator} {material:?}");
        }
    }
}
