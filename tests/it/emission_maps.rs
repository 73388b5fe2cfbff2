//! Emission maps (`emission_map`, glTF's emissiveTexture): the emitted radiance is the
//! emission times the texture at the surface's UV, the same where a ray hits the light and
//! where next-event estimation samples it. A constant map equals a scaled emission exactly;
//! a half-black map lights as the white half alone; the path tracer (MIS of both estimators)
//! agrees with Whitted (light sampling only); a glTF emissiveTexture becomes the map.
use crate::common;
use common::gltf_quad::{plain_uvs, png_uri, quad_gltf};
use common::*;
use distray::light::Light;
use distray::render::Film;
use distray::scene::load_scene;
use glam::{Vec2, Vec3};

/// A 64×2 image whose left half (u < 1/2) is black and right half white.
const HALF: &str = "[textures.half]\ntype = \"image\"\nfile = \"half.png\"\nwrap = \"clamp\"";

fn half_png() -> Vec<u8> {
    (0..2 * 64)
        .flat_map(|i| [if i % 64 < 32 { 0u8 } else { 255 }; 3])
        .collect()
}

/// A diffuse floor [-2,2]² at z = 0 under a square light [-1,1]² at z = 1 facing down (its
/// u along +y, v along +x), of `light` lines (emission, map), with `textures`; `integrator`.
fn lit_floor(integrator: &str, spp: u32, light: &[&str], textures: &str) -> String {
    scene_file(
        16,
        16,
        spp,
        &[&format!("integrator = \"{integrator}\""), "max_depth = 2"],
    )
    .diffuse("floor", "[0.5, 0.5, 0.5]")
    .diffuse("black", "[0, 0, 0]")
    .raw(textures)
    .quad("[-2, -2, 0]", "[4, 0, 0]", "[0, 4, 0]", "floor", &[])
    .raw(&light.join("\n"))
    .text()
}

/// The light's object table: `corner`, `edge_u`, then `extra` lines.
fn light(corner: &str, edge_u: &str, extra: &[&str]) -> String {
    format!(
        "[[objects]]\ntype = \"quad\"\ncorner = {corner}\nedge_u = {edge_u}\nedge_v = [2, 0, 0]\nmaterial = \"black\"\n{}\n",
        extra.join("\n")
    )
}

/// Renders `scene` from `camera` (with the half-black image beside it); the film and spp.
fn render_in(tag: &str, scene: &str, camera: &str) -> (Film, u32) {
    let path = write_scene(tag, scene, camera);
    image::RgbImage::from_raw(64, 2, half_png())
        .unwrap()
        .save(path.parent().unwrap().join("half.png"))
        .unwrap();
    let (_, s, film, stats) = render(&path, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0, "{tag}");
    (film, s.spp)
}

/// Looking down at the floor from under the light.
fn floor_cam() -> String {
    camera([0.0, 0.0, 0.9], [0.0, 0.0, 0.0], 90.0)
}

#[test]
fn a_constant_map_equals_the_emission_times_its_value() {
    let c = "[textures.c]\ntype = \"checker\"\neven = [0.25, 0.5, 0.75]\nodd = [0.25, 0.5, 0.75]";
    for integrator in ["path", "whitted"] {
        let mapped = light(
            "[-1, -1, 1]",
            "[0, 2, 0]",
            &["emission = [1, 1, 1]", "emission_map = \"c\""],
        );
        let scaled = light(
            "[-1, -1, 1]",
            "[0, 2, 0]",
            &["emission = [0.25, 0.5, 0.75]"],
        );
        let (a, spp) = render_in(
            "em-const",
            &lit_floor(integrator, 16, &[&mapped], c),
            &floor_cam(),
        );
        let (b, _) = render_in(
            "em-scaled",
            &lit_floor(integrator, 16, &[&scaled], ""),
            &floor_cam(),
        );
        // The same radiance everywhere, the same power, the same random numbers: the same bits.
        assert_eq!(
            a.image(spp).unwrap().pixels,
            b.image(spp).unwrap().pixels,
            "{integrator}"
        );
    }
}

/// The sums over the image's rows with world y > 0 and y < 0 (the camera's up is +y: the
/// top rows), channel 0, each with its variance.
fn halves(film: &Film, spp: u32) -> [(f64, f64); 2] {
    let mut out = [(0.0, 0.0); 2];
    for i in 0..film.pixels.len() {
        let (m, v) = mean_and_var(film, spp, i, 0);
        let k = usize::from(i / 16 >= 8);
        out[k].0 += m;
        out[k].1 += v;
    }
    out
}

#[track_caller]
fn assert_agree(a: (f64, f64), b: (f64, f64), what: &str) {
    let sigma = (a.1 + b.1).sqrt();
    assert!(
        (a.0 - b.0).abs() < 4.0 * sigma + 1e-3 * b.0.abs(),
        "{what}: {} vs {} (σ {sigma})",
        a.0,
        b.0
    );
}

#[test]
fn a_half_black_map_lights_as_its_white_half_alone() {
    let mapped = light(
        "[-1, -1, 1]",
        "[0, 2, 0]",
        &["emission = [1, 1, 1]", "emission_map = \"half\""],
    );
    // The white half: u in [1/2, 1], that is y in [0, 1].
    let white = light("[-1, 0, 1]", "[0, 1, 0]", &["emission = [1, 1, 1]"]);
    let mut totals = Vec::new();
    for (integrator, spp) in [("path", 256), ("whitted", 64)] {
        let (a, s) = render_in(
            "em-half",
            &lit_floor(integrator, spp, &[&mapped], HALF),
            &floor_cam(),
        );
        let (b, _) = render_in(
            "em-white",
            &lit_floor(integrator, spp, &[&white], ""),
            &floor_cam(),
        );
        let (ha, hb) = (halves(&a, s), halves(&b, s));
        println!("{integrator}: mapped {ha:?}, white half {hb:?}");
        assert_agree(ha[0], hb[0], &format!("{integrator}, under the white half"));
        assert_agree(ha[1], hb[1], &format!("{integrator}, under the black half"));
        // The floor under the white half is brighter, by far more than the noise.
        assert!(ha[0].0 > 1.5 * ha[1].0, "{integrator}: {ha:?}");
        totals.push(image_total(&a, s, 0));
    }
    // The path tracer (MIS of hits and light samples) and Whitted (light samples only) agree.
    println!("path {:?}, whitted {:?}", totals[0], totals[1]);
    assert_agree(totals[0], totals[1], "path vs whitted");
    // Looking up at the light: its white half shows the emission, its black half nothing.
    let up = camera([0.0, 0.0, 0.5], [0.0, 0.0, 1.0], 60.0);
    for integrator in ["path", "whitted"] {
        let (film, s) = render_in("em-look", &lit_floor(integrator, 4, &[&mapped], HALF), &up);
        let img = film.image(s).unwrap().pixels;
        for row in [1, 14] {
            for x in 2..14 {
                let v = img[row * 16 + x][0];
                let want = if row < 8 { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 1e-4, "{integrator} ({x}, {row}): {v}");
            }
        }
    }
}

#[test]
fn a_gltf_emissive_texture_is_the_lights_map() {
    // Left half (u < 1/2) black, right half white, × emissiveFactor × emissive_strength 2.
    let png = png_uri(64, 2, &half_png());
    let material = serde_json::json!({
        "emissiveFactor": [1.0, 0.5, 0.25],
        "emissiveTexture": {"index": 0},
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}}
    });
    let nodes = serde_json::json!([{"mesh": 0}]);
    let d = TempDir::new("em-gltf");
    let text = quad_gltf(&[plain_uvs()], material.clone(), Some(&png), nodes.clone());
    let loaded = load_scene(&d.write("glow.gltf", text.as_bytes()), None).unwrap();
    assert!(
        loaded
            .warnings
            .iter()
            .all(|w| !w.contains("emissiveTexture")),
        "{:?}",
        loaded.warnings
    );
    let lights: Vec<_> = loaded
        .scene
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Area(a) => Some(a),
            _ => None,
        })
        .collect();
    assert_eq!(lights.len(), 1);
    let a = lights[0];
    assert!(a.has_map());
    let at = |u: f32| a.emitted(Vec3::Z, Vec3::Z, Vec2::new(u, 0.5), Vec3::ZERO);
    assert_eq!(at(0.1), Vec3::ZERO);
    assert!(
        (at(0.9) - Vec3::new(2.0, 1.0, 0.5)).length() < 1e-6,
        "{}",
        at(0.9)
    );
    // Without TEXCOORD_0 the texture cannot apply: a warning, and uniform emission.
    let text = quad_gltf(&[], material, Some(&png), nodes);
    let loaded = load_scene(&d.write("bare.gltf", text.as_bytes()), None).unwrap();
    assert!(
        loaded
            .warnings
            .iter()
            .any(|w| w.contains("/meshes/0/primitives/0") && w.contains("needs TEXCOORD_0")),
        "{:?}",
        loaded.warnings
    );
    let Some(Light::Area(a)) = loaded.scene.lights.first() else {
        panic!("no area light")
    };
    assert!(!a.has_map());
}

#[test]
fn bad_emission_maps_are_refused_with_the_line() {
    let floor = |obj: &str, tex: &str| lit_floor("path", 1, &[obj], tex);
    let e = load_error(
        "em-no-emission",
        &floor(
            &light("[-1, -1, 1]", "[0, 2, 0]", &["emission_map = \"half\""]),
            HALF,
        ),
        &floor_cam(),
    );
    assert!(
        e.contains("scene.toml:") && e.contains("apply only to emitters"),
        "{e}"
    );
    let e = load_error(
        "em-unknown",
        &floor(
            &light(
                "[-1, -1, 1]",
                "[0, 2, 0]",
                &["emission = [1, 1, 1]", "emission_map = \"nope\""],
            ),
            "",
        ),
        &floor_cam(),
    );
    assert!(e.contains("unknown texture `nope`"), "{e}");
}
