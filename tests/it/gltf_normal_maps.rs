//! glTF normal maps: `normalTexture.scale` scales the map's tilt, and the TANGENT attribute
//! frames the map: its xyz is the map's +u, its `w` the
//! handedness of the bitangent, in place of the UVs' ∂p/∂u; it follows instanced and baked
//! placements as a direction (a mirror flips the handedness). The bent normal is probed at a
//! hit, straight down onto the quad.
use crate::common;
use common::gltf_quad::{Attr, plain_uvs, png_uri, quad_gltf};
use common::*;
use distray::geometry::Ray;
use distray::scene::{LoadedScene, load_scene};
use glam::Vec3;
use serde_json::json;

/// A 1×1 normal map tilting 30° towards the map's +u, and one towards its +v.
const TILT_U: [u8; 3] = [191, 128, 238];
const TILT_V: [u8; 3] = [128, 191, 238];

/// The tangent-space normal of a texel.
fn local(texel: [u8; 3]) -> Vec3 {
    Vec3::from(texel.map(|c| c as f32 / 255.0)) * 2.0 - 1.0
}

/// The normal the map bends +z to in the frame (t, b, +z).
fn expect(t: Vec3, b: Vec3, texel: [u8; 3]) -> Vec3 {
    let l = local(texel);
    (t * l.x + b * l.y + Vec3::Z * l.z).normalize()
}

/// Four vertices' TANGENT, all `t`.
fn tangents(t: [f32; 4]) -> Attr {
    Attr::new("TANGENT", "VEC4", &[t, t, t, t].concat())
}

/// Loads the quad with `attrs` and normal map `texel` placed by `nodes`.
fn load(tag: &str, attrs: &[Attr], texel: [u8; 3], nodes: serde_json::Value) -> LoadedScene {
    load_scaled(tag, attrs, texel, nodes, json!({"index": 0}))
}

/// [`load`] with the material's `normalTexture` object.
fn load_scaled(
    tag: &str,
    attrs: &[Attr],
    texel: [u8; 3],
    nodes: serde_json::Value,
    normal_texture: serde_json::Value,
) -> LoadedScene {
    let material = json!({ "normalTexture": normal_texture });
    let text = quad_gltf(attrs, material, Some(&png_uri(1, 1, &texel)), nodes);
    let d = TempDir::new(tag);
    let p = d.write("quad.gltf", text.as_bytes());
    let loaded = load_scene(&p, None).unwrap_or_else(|e| panic!("{tag}: {e}"));
    assert_eq!(loaded.scene.info.normal_maps, 1, "{tag}");
    assert!(
        loaded.warnings.iter().all(|w| !w.contains("not read")),
        "{tag}: {:?}",
        loaded.warnings
    );
    loaded
}

/// The shading normal where a ray straight down (−z) meets the scene above world (x, y).
fn probe(loaded: &LoadedScene, x: f32, y: f32) -> Vec3 {
    let o = loaded.to_render(Vec3::new(x, y, 1.0));
    let hit = loaded
        .scene
        .intersect(&Ray::new(o, -Vec3::Z, f32::INFINITY))
        .expect("the ray meets the quad");
    hit.ns
}

fn one_node() -> serde_json::Value {
    json!([{"mesh": 0}])
}

#[track_caller]
fn assert_near(got: Vec3, want: Vec3, what: &str) {
    // The probe is exact arithmetic on the same texel: 1e-4 is rounding.
    assert!((got - want).length() < 1e-4, "{what}: {got} vs {want}");
}

#[test]
fn a_normal_textures_scale_scales_its_tilt() {
    let at = |scale: f32| {
        let loaded = load_scaled(
            "nt-scale",
            &[plain_uvs()],
            TILT_U,
            one_node(),
            json!({"index": 0, "scale": scale}),
        );
        probe(&loaded, 0.5, 0.5)
    };
    // Scale 0 is flat; 2 doubles the map's x and y before normalising (the spec's
    // scaledNormal); 1 is the map.
    assert_near(at(0.0), Vec3::Z, "scale 0");
    let l = local(TILT_U) * Vec3::new(2.0, 2.0, 1.0);
    assert_near(at(2.0), l.normalize(), "scale 2");
    assert_near(at(1.0), expect(Vec3::X, Vec3::Y, TILT_U), "scale 1");
}

#[test]
fn a_tangent_attribute_frames_the_normal_map_in_place_of_the_uvs() {
    let (x, y) = (Vec3::X, Vec3::Y);
    // Without TANGENT, the UVs' ∂p/∂u (+x) is the map's +u.
    let uv = load("tan-none", &[plain_uvs()], TILT_U, one_node());
    assert_near(probe(&uv, 0.5, 0.5), expect(x, y, TILT_U), "UV frame");
    // TANGENT +y overrides it: the map's +u is +y, its +v is n × t = −x.
    let rotated = load(
        "tan-rot",
        &[plain_uvs(), tangents([0., 1., 0., 1.])],
        TILT_U,
        one_node(),
    );
    let n = probe(&rotated, 0.5, 0.5);
    assert_near(n, expect(y, -x, TILT_U), "TANGENT +y");
    assert!((n - probe(&uv, 0.5, 0.5)).length() > 0.5, "{n}");
    // ... as the UVs rotated to put +u along +y would: distray (u, v) = (y, 1 − x), stored
    // as glTF's (u, 1 − v) = (y, x).
    let rotated_uvs = Attr::new("TEXCOORD_0", "VEC2", &[0., 0., 0., 1., 1., 1., 1., 0.]);
    let by_uvs = load("tan-rot-uv", &[rotated_uvs], TILT_U, one_node());
    assert_near(probe(&by_uvs, 0.5, 0.5), n, "rotated UVs");
    // w = −1 mirrors the bitangent: a map tilting towards +v tilts towards −y.
    let mirrored = load(
        "tan-w",
        &[plain_uvs(), tangents([1., 0., 0., -1.])],
        TILT_V,
        one_node(),
    );
    assert_near(probe(&mirrored, 0.5, 0.5), expect(x, -y, TILT_V), "w = −1");
    let plain = load("tan-w-none", &[plain_uvs()], TILT_V, one_node());
    assert_near(probe(&plain, 0.5, 0.5), expect(x, y, TILT_V), "w = 1");
    // Tangents that cancel (zero) fall back to the UVs' frame.
    let zero = load(
        "tan-zero",
        &[plain_uvs(), tangents([0., 0., 0., 1.])],
        TILT_U,
        one_node(),
    );
    assert_near(probe(&zero, 0.5, 0.5), expect(x, y, TILT_U), "zero tangent");
}

#[test]
fn tangents_follow_instanced_and_baked_placements_as_directions() {
    let (x, y) = (Vec3::X, Vec3::Y);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let attrs = || [plain_uvs(), tangents([1., 0., 0., 1.])];
    // A mirror (x → 3 − x) maps the tangent to −x and flips the handedness, so the
    // bitangent stays +y: the map is mirrored with the surface, not turned over.
    let mirror = json!({"mesh": 0, "translation": [3.0, 0.0, 0.0], "scale": [-1.0, 1.0, 1.0]});
    for texel in [TILT_U, TILT_V] {
        let instanced = load("tan-inst", &attrs(), texel, json!([{"mesh": 0}, mirror]));
        assert_eq!(instanced.scene.info.instances, 2);
        assert_near(probe(&instanced, 0.5, 0.5), expect(x, y, texel), "instance");
        assert_near(
            probe(&instanced, 2.5, 0.5),
            expect(-x, y, texel),
            "mirrored instance",
        );
        let baked = load("tan-baked", &attrs(), texel, json!([mirror]));
        assert_eq!(baked.scene.info.instances, 0);
        assert_near(
            probe(&baked, 2.5, 0.5),
            expect(-x, y, texel),
            "mirrored, baked",
        );
    }
    // A quarter turn about z takes the tangent to +y (the quad to x in [−1, 0]).
    let turned = json!([{"mesh": 0, "rotation": [0.0, 0.0, s, s]}]);
    let baked = load("tan-turn", &attrs(), TILT_U, turned.clone());
    assert_near(
        probe(&baked, -0.5, 0.5),
        expect(y, -x, TILT_U),
        "turned, baked",
    );
    let twice = json!([turned[0], {"mesh": 0, "translation": [5.0, 0.0, 0.0]}]);
    let instanced = load("tan-turn-inst", &attrs(), TILT_U, twice);
    assert_near(
        probe(&instanced, -0.5, 0.5),
        expect(y, -x, TILT_U),
        "turned instance",
    );
    // A stretch along x maps a diagonal tangent as a direction, (2, 1) (the inverse
    // transpose would give (1, 2)).
    let diagonal = [plain_uvs(), tangents([s, s, 0., 1.])];
    let stretch = json!([{"mesh": 0, "scale": [2.0, 1.0, 1.0]}]);
    let baked = load("tan-stretch", &diagonal, TILT_U, stretch);
    let t = Vec3::new(2.0, 1.0, 0.0).normalize();
    assert_near(
        probe(&baked, 1.0, 0.5),
        expect(t, Vec3::Z.cross(t), TILT_U),
        "stretched",
    );
}
