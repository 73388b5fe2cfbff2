//! glTF 2.0 scenes: every real file in `tests/data/models/gltf/` loads and renders finite, the
//! Cornell box as glTF agrees with the TOML one, a glTF object in a TOML scene is placed and its
//! materials overridden, distributed renders give the local bytes, and bad files are refused
//! with the file and the JSON location.
use crate::common;
use common::*;
use distray::dist::render_local;
use distray::render::Settings;
use distray::scene::{Camera, load_scene, load_scene_with};
use std::path::{Path, PathBuf};

fn model(name: &str) -> PathBuf {
    Path::new(ROOT).join("tests/data/models/gltf").join(name)
}

/// Renders a loaded scene at `size`² and `spp` on two threads.
fn render_loaded(
    loaded: &distray::scene::LoadedScene,
    size: u32,
    spp: u32,
) -> distray::render::Film {
    let mut s = Settings::from_scene(&loaded.defaults);
    s.width = size;
    s.height = size;
    s.spp = spp;
    let cam = Camera::new(&loaded.camera, s.width, s.height).unwrap();
    render_local(&loaded.scene, &cam, &s, 2, &|_| {})
        .expect("renders")
        .0
}

#[test]
fn every_shared_gltf_file_loads_and_renders_finite() {
    // (file, triangles rendered, materials, instances)
    let cases: [(&str, usize, usize, usize); 11] = [
        ("AlphaBlendModeTest.glb", 61, 6, 0),
        ("BoxInterleaved.glb", 12, 1, 0),
        ("BoxTextured.glb", 12, 1, 0),
        ("Mesh_PrimitiveMode_04.gltf", 2, 1, 0),
        ("TestScene.gltf", 1100, 5, 2),
        ("cube.glb", 12, 1, 0),
        ("cubevc.glb", 48, 1, 0),
        ("monkey.glb", 968, 1, 0),
        ("rgb_cube_with_primitives.gltf", 12, 3, 0),
        ("simple_pole.glb", 596, 3, 0),
        ("testplate.glb", 262, 1, 0),
    ];
    for (file, triangles, materials, instances) in cases {
        let loaded = load_scene(&model(file), None).unwrap_or_else(|e| panic!("{file}: {e}"));
        let info = &loaded.scene.info;
        assert_eq!(info.instanced_triangles, triangles, "{file}: {info:?}");
        assert_eq!(
            info.materials.len(),
            materials,
            "{file}: {:?}",
            info.materials
        );
        assert_eq!(info.instances, instances, "{file}");
        let film = render_loaded(&loaded, 24, 2);
        let image = film.image(2).unwrap();
        assert_finite(&image, file);
        let first = image.get(0, 0);
        let varied = (0..24).any(|y| (0..24).any(|x| image.get(x, y) != first));
        let furnace = ["Mesh_PrimitiveMode_04.gltf", "testplate.glb"];
        if furnace.contains(&file) {
            // White (the spec's default material: metallic 1, roughness 1) under the white sky
            // that an unlit file gets: a furnace. The image stays under white (the material
            // makes no light) and near it (single-scattering GGX at roughness 1 loses up to a
            // third at grazing angles, nothing near normal incidence).
            let mut sum = 0.0f64;
            for y in 0..24 {
                for x in 0..24 {
                    sum += image.get(x, y).iter().map(|&c| c as f64).sum::<f64>();
                }
            }
            let mean = sum / (24.0 * 24.0 * 3.0);
            assert!((0.6..=1.01).contains(&mean), "{file}: mean {mean}");
        } else {
            assert!(varied, "{file}: a uniform image");
        }
        if file == "cubevc.glb" {
            // Its colour is all in COLOR_0 (a white material): the image is not grey.
            let mut c = [0.0f32; 3];
            for y in 0..24 {
                for x in 0..24 {
                    let p = image.get(x, y);
                    (0..3).for_each(|k| c[k] += p[k]);
                }
            }
            let spread = (c[0] - c[1]).abs().max((c[1] - c[2]).abs());
            assert!(spread > 0.05 * c[0].max(c[1]), "{file}: {c:?}");
        }
    }
}

#[test]
fn the_cornell_box_as_gltf_agrees_with_the_toml_one() {
    let toml = load_scene(Path::new(&format!("{ROOT}/scenes/cornell.toml")), None).unwrap();
    let gltf = load_scene(Path::new(&format!("{ROOT}/scenes/cornell.gltf")), None).unwrap();
    assert!(gltf.warnings.is_empty(), "{:?}", gltf.warnings);
    assert_eq!(gltf.scene.info.area_lights, 1);
    assert_eq!(
        gltf.scene.info.unique_triangles,
        toml.scene.info.unique_triangles
    );
    let (size, spp) = (32u32, 64u32);
    let render = |l: &distray::scene::LoadedScene, seed: u64| {
        let mut s = Settings::from_scene(&l.defaults);
        (s.width, s.height, s.spp, s.seed, s.max_depth) = (size, size, spp, seed, 8);
        s.integrator = distray::scene::desc::IntegratorKind::Path;
        let cam = Camera::new(&l.camera, size, size).unwrap();
        render_local(&l.scene, &cam, &s, 2, &|_| {}).unwrap().0
    };
    // Different seeds, so that the comparison is one of noise.
    let a = render(&toml, 1);
    let b = render(&gltf, 2);
    let agreement = block_agreement(
        size,
        size,
        4,
        |i, c| mean_and_var(&a, spp, i, c),
        |i, c| mean_and_var(&b, spp, i, c),
    );
    assert_blocks_agree("cornell.gltf against cornell.toml", agreement);
    // And it can fail: the glTF with its walls swapped does not agree.
    let text = std::fs::read_to_string(format!("{ROOT}/scenes/cornell.gltf")).unwrap();
    let swapped = text.replace("\"green-wall\",\n   \"mesh\"", "\"x\",\n   \"mesh\"");
    let d = TempDir::new("gltf-cornell-swap");
    std::fs::copy(format!("{ROOT}/scenes/cornell.bin"), d.path("cornell.bin")).unwrap();
    // Green material on the red wall: primitives of mesh 5 (red-wall) take material 2 (green).
    let swapped = swapped.replacen("\"material\": 1", "\"material\": 2", 1);
    let p = d.write("cornell.gltf", swapped.as_bytes());
    let c = render(&load_scene(&p, None).unwrap(), 2);
    let ((z, ..), _) = block_agreement(
        size,
        size,
        4,
        |i, ch| mean_and_var(&a, spp, i, ch),
        |i, ch| mean_and_var(&c, spp, i, ch),
    );
    assert!(
        z.abs() > 5.0,
        "a swapped wall colour went unnoticed (worst z {z})"
    );
}

#[test]
fn a_gltf_object_is_placed_by_its_transform_and_its_materials_are_overridden_by_name() {
    let d = TempDir::new("gltf-object");
    std::fs::copy(model("rgb_cube_with_primitives.gltf"), d.path("cube.gltf")).unwrap();
    std::fs::write(
        d.path("camera.toml"),
        camera([0.0, 0.0, 8.0], [0.0, 0.0, 0.0], 40.0),
    )
    .unwrap();
    let scene = |extra: &str| {
        format!(
            "camera = \"camera.toml\"\n[environment]\nradiance = [1, 1, 1]\n{extra}\n[[objects]]\ntype = \"gltf\"\nfile = \"cube.gltf\"\ntransform = [{{ translate = [1.5, 0, 0] }}]\n"
        )
    };
    let p = d.write("scene.toml", scene("").as_bytes());
    let loaded = load_scene(&p, None).unwrap();
    assert_eq!(loaded.scene.info.materials, ["Green", "Blue", "Red"]);
    assert!(
        loaded.files.iter().any(|f| f.ends_with("cube.gltf")),
        "{:?}",
        loaded.files
    );
    // The cube (±1) moved to x = 1.5: a ray at x = 1.5 hits it, one at x = -1.5 misses.
    let hits = |x: f32| {
        let o = loaded.to_render(glam::Vec3::new(x, 0.0, 5.0));
        let ray = distray::geometry::Ray::new(o, glam::Vec3::NEG_Z, f32::INFINITY);
        loaded.scene.intersect(&ray).is_some()
    };
    assert!(hits(1.5) && !hits(-1.5));
    // A scene material of the same name replaces the glTF's.
    let p = d.write(
        "scene.toml",
        scene("[materials.Red]\ntype = \"mirror\"\nreflectance = [1, 1, 1]").as_bytes(),
    );
    let loaded = load_scene(&p, None).unwrap();
    let red = loaded
        .scene
        .info
        .materials
        .iter()
        .position(|m| m == "Red")
        .unwrap();
    assert!(
        matches!(
            loaded.scene.materials[red],
            distray::material::Material::Mirror(_)
        ),
        "{:?}",
        loaded.scene.materials
    );
    // Keys that do not apply are errors at the object's line.
    let p = d.write(
        "scene.toml",
        scene("")
            .replace("type = \"gltf\"", "type = \"gltf\"\nmaterial = \"x\"")
            .as_bytes(),
    );
    let e = load_scene(&p, None).err().unwrap().to_string();
    assert!(e.contains("scene.toml:5:") && e.contains("material"), "{e}");
}

#[test]
fn a_distributed_gltf_render_gives_the_local_bytes() {
    let d = temp_dir("gltf-tcp");
    let args = ["--size", "32x32", "--spp", "4"];
    let local = d.join("local.exr");
    cli_render("scenes/cornell.gltf", &local, &args);
    let tcp = d.join("tcp.exr");
    tcp_render("scenes/cornell.gltf", &tcp, &args, 1);
    assert_same_bytes("cornell.gltf", &local, &[("TCP", tcp)]);
    // Its camera by node name: the same camera, so the same bytes.
    let named = d.join("named.exr");
    tcp_render(
        "scenes/cornell.gltf",
        &named,
        &[&args[..], &["--camera-node", "camera"]].concat(),
        1,
    );
    assert_same_bytes("--camera-node", &local, &[("TCP", named)]);
    #[cfg(feature = "mpi")]
    {
        let mpi = d.join("mpi.exr");
        mpi_render_ok(
            3,
            "scenes/cornell.gltf",
            &mpi,
            &[&args[..], &["--camera-node", "camera"]].concat(),
        );
        assert_same_bytes("cornell.gltf", &local, &[("mpirun -np 3", mpi)]);
    }
}

/// A minimal glTF (one triangle, positions in a data URI) with `edit` applied to its JSON.
fn triangle_gltf(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    mesh_gltf(
        &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        &[0, 1, 2],
        edit,
    )
}

/// A glTF of one mesh with these positions (xyz each) and u16 indices, in a data URI.
fn mesh_gltf(
    positions: &[f32],
    indices: &[u16],
    edit: impl FnOnce(&mut serde_json::Value),
) -> String {
    use base64::Engine;
    let mut bytes = Vec::new();
    for v in positions {
        bytes.extend(v.to_le_bytes());
    }
    let index_at = bytes.len();
    for i in indices {
        bytes.extend(i.to_le_bytes());
    }
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bytes)
    );
    let mut doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": positions.len() / 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 1]},
            {"bufferView": 1, "componentType": 5123, "count": indices.len(), "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": index_at},
            {"buffer": 0, "byteOffset": index_at, "byteLength": bytes.len() - index_at}
        ],
        "buffers": [{"uri": uri, "byteLength": bytes.len()}]
    });
    edit(&mut doc);
    doc.to_string()
}

fn gltf_error(tag: &str, text: &[u8], args: (Option<&str>, Option<&str>)) -> String {
    let d = TempDir::new(tag);
    let p = d.write("model.gltf", text);
    match load_scene_with(&p, args.0.map(Path::new), args.1, None) {
        Ok(_) => panic!("{tag}: accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_gltf_files_are_refused_naming_the_file_and_the_json_location() {
    // The minimal file itself loads.
    let d = TempDir::new("gltf-ok");
    let ok = d.write("model.gltf", triangle_gltf(|_| {}).as_bytes());
    load_scene(&ok, None).unwrap();
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "accessor past its buffer view",
            triangle_gltf(|d| d["accessors"][0]["count"] = 30.into()),
            "/meshes/0/primitives/0/attributes/POSITION (/accessors/0): 30 elements",
        ),
        (
            "a POSITION accessor that does not exist",
            triangle_gltf(|d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 9.into()),
            "/meshes/0/primitives/0/attributes/POSITION: index out of range",
        ),
        (
            "a node cycle",
            triangle_gltf(|d| {
                d["nodes"] = serde_json::json!([{"mesh": 0, "children": [1]}, {"children": [0]}])
            }),
            "/nodes/0: the node is its own ancestor",
        ),
        (
            "a mesh index out of range",
            triangle_gltf(|d| d["nodes"][0]["mesh"] = 5.into()),
            "/nodes/0/mesh: index out of range",
        ),
        (
            "a buffer shorter than its byteLength",
            triangle_gltf(|d| d["buffers"][0]["byteLength"] = 4400.into()),
            "/buffers/0/byteLength",
        ),
        (
            "a missing buffer file",
            triangle_gltf(|d| d["buffers"][0]["uri"] = "missing.bin".into()),
            "/buffers/0/uri: ",
        ),
        (
            "a missing image",
            triangle_gltf(|d| {
                d["images"] = serde_json::json!([{"uri": "missing.png"}]);
                d["textures"] = serde_json::json!([{"source": 0}]);
                d["materials"] = serde_json::json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
                d["meshes"][0]["primitives"][0]["material"] = 0.into();
            }),
            "missing.png",
        ),
        (
            "not JSON",
            "{\"asset\": ".to_string(),
            "not valid glTF JSON",
        ),
    ];
    for (what, text, needle) in cases {
        let e = gltf_error("gltf-bad", text.as_bytes(), (None, None));
        assert!(
            e.contains("model.gltf") && e.contains(needle),
            "{what}: {e}"
        );
    }
    // An index out of range.
    let e = gltf_error(
        "gltf-index",
        mesh_gltf(&[0.0; 9], &[0, 1, 7], |_| {}).as_bytes(),
        (None, None),
    );
    assert!(
        e.contains("index 7") && e.contains("/meshes/0/primitives/0/indices"),
        "{e}"
    );
    // A camera node that does not exist.
    let e = gltf_error(
        "gltf-node",
        triangle_gltf(|_| {}).as_bytes(),
        (None, Some("nope")),
    );
    assert!(e.contains("no node is named `nope`"), "{e}");
    // A truncated .glb.
    let glb = std::fs::read(model("BoxTextured.glb")).unwrap();
    let d = TempDir::new("gltf-trunc");
    let p = d.write("box.glb", &glb[..glb.len() / 2]);
    let e = load_scene(&p, None).err().unwrap().to_string();
    assert!(e.contains("box.glb") && e.contains(".glb"), "{e}");
    // A GLB header declaring fewer bytes than itself.
    let mut short = glb.clone();
    short[8..12].copy_from_slice(&0u32.to_le_bytes());
    let p = d.write("short.glb", &short);
    let e = load_scene(&p, None).err().unwrap().to_string();
    assert!(
        e.contains("short.glb") && e.contains("fewer than the 12-byte header"),
        "{e}"
    );
    // A NaN or huge position is repaired with a counted warning: its triangle is skipped.
    let mut positions = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0];
    for bad in [f32::NAN, 1e30] {
        positions[9] = bad;
        let p = d.write(
            "nan.gltf",
            mesh_gltf(&positions, &[0, 1, 2, 1, 3, 2], |_| {}).as_bytes(),
        );
        let loaded = load_scene(&p, None).unwrap();
        assert_eq!(loaded.scene.info.skipped_triangles, 1, "{bad}");
        assert!(
            loaded
                .warnings
                .iter()
                .any(|w| w.contains("skipped 1 of 2 triangles")),
            "{bad}: {:?}",
            loaded.warnings
        );
    }
}

#[test]
fn under_a_root_a_gltf_uri_may_not_leave_it() {
    let d = TempDir::new("gltf-root");
    std::fs::create_dir_all(d.path("served")).unwrap();
    std::fs::copy(model("Mesh_PrimitiveMode_04.bin"), d.path("outside.bin")).unwrap();
    let text = std::fs::read_to_string(model("Mesh_PrimitiveMode_04.gltf")).unwrap();
    let p = d.write(
        "served/model.gltf",
        text.replace("Mesh_PrimitiveMode_04.bin", "../outside.bin")
            .as_bytes(),
    );
    let root = distray::os::Root::new(&d.path("served")).unwrap();
    let e = load_scene_with(&p, None, None, Some(&root))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("`..`") && e.contains("/buffers/0/uri"), "{e}");
    // Without a root the same file loads.
    load_scene(&p, None).unwrap();
}

#[test]
fn spot_and_directional_lights_and_an_orthographic_camera_come_from_the_file() {
    // A spot at (0, 0, 2) shining down −z (a node's −z), and a sun shining along −y (the node
    // rotated −90° about x), each of 683 units: 1 W/sr and 1 W/m² (683 lm/W).
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let text = triangle_gltf(|d| {
        d["extensionsUsed"] = serde_json::json!(["KHR_lights_punctual"]);
        d["extensions"] = serde_json::json!({"KHR_lights_punctual": {"lights": [
            {"type": "spot", "intensity": 683.0, "color": [1.0, 0.5, 0.25],
             "spot": {"innerConeAngle": 0.25, "outerConeAngle": 0.5}},
            {"type": "directional", "intensity": 1366.0}
        ]}});
        d["cameras"] = serde_json::json!([{"type": "orthographic",
            "orthographic": {"xmag": 2.0, "ymag": 1.0, "znear": 0.01, "zfar": 100.0}}]);
        d["scenes"][0]["nodes"] = serde_json::json!([0, 1, 2, 3]);
        d["nodes"] = serde_json::json!([
            {"mesh": 0},
            {"translation": [0.0, 0.0, 2.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"rotation": [-s, 0.0, 0.0, s], "extensions": {"KHR_lights_punctual": {"light": 1}}},
            {"name": "eye", "camera": 0, "translation": [0.3, 0.3, 5.0]}
        ]);
    });
    let d = TempDir::new("gltf-lights");
    let p = d.write("lit.gltf", text.as_bytes());
    let loaded = load_scene(&p, None).unwrap();
    assert!(
        loaded.warnings.iter().all(|w| !w.contains("white sky")),
        "{:?}",
        loaded.warnings
    );
    let scale = loaded.scale as f32;
    let (mut spots, mut suns) = (0, 0);
    for l in &loaded.scene.lights {
        match l {
            distray::light::Light::Spot(sp) => {
                spots += 1;
                // Intensity scales as a length squared into render space.
                let want = glam::Vec3::new(1.0, 0.5, 0.25) * scale * scale;
                assert!(
                    (sp.intensity - want).length() < 1e-5 * want.length(),
                    "{:?}",
                    sp.intensity
                );
                assert!((sp.direction - glam::Vec3::NEG_Z).length() < 1e-6);
            }
            distray::light::Light::Directional(sun) => {
                suns += 1;
                assert!((sun.irradiance - glam::Vec3::splat(2.0)).length() < 1e-5);
                assert!(
                    (sun.direction - glam::Vec3::NEG_Y).length() < 1e-6,
                    "{:?}",
                    sun.direction
                );
            }
            _ => {}
        }
    }
    assert_eq!((spots, suns), (1, 1));
    // The orthographic camera: its kind, its half-height in render space, and the default
    // size from xmag / ymag.
    assert_eq!(
        loaded.camera.kind,
        distray::scene::desc::CameraKind::Orthographic
    );
    assert_eq!(loaded.camera.ymag, Some(scale));
    assert_eq!(
        (loaded.defaults.width, loaded.defaults.height),
        (Some(1024), Some(512))
    );
    let film = render_loaded(&loaded, 16, 2);
    assert_finite(&film.image(2).unwrap(), "lit.gltf");
}
