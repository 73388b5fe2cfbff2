//! OBJ `.mtl` materials: `Kd` and `map_Kd` (with a space in the file name, as trimesh's
//! `fuze.obj` has it), per-triangle parts on merged and instanced meshes, overrides by the
//! scene, and every bad library rejected with the file and line.
use crate::common;
use common::*;
use distray::geometry::Ray;
use distray::material::Material;
use distray::scene::load_scene;
use glam::Vec3;
use std::path::{Path, PathBuf};

fn models() -> PathBuf {
    Path::new(ROOT).join("tests/data/models")
}

/// Copies fuze.obj, its library and its texture into `dir`.
fn copy_fuze(dir: &Path) {
    for f in ["fuze.obj", "fuze.obj.mtl", "fuze uv.jpg"] {
        std::fs::copy(models().join(f), dir.join(f)).unwrap();
    }
}

/// The fuze bottle seen from the front under a white sky, rendered noise-free (path tracer at
/// max_depth 2: every sample is the albedo where the bottle does not shadow itself).
fn fuze_scene(object_extra: &str, extra: &str) -> String {
    scene_file(40, 40, 4, &["integrator = \"path\"", "max_depth = 2"])
        .environment("[1, 1, 1]")
        .object("mesh", &["file = \"fuze.obj\"", object_extra])
        .raw(extra)
        .text()
}

fn fuze_camera() -> String {
    camera([0.0, 0.1, 0.35], [0.0, 0.1, 0.0], 40.0)
}

fn pixels(scene: &Path) -> Vec<[f32; 3]> {
    let (_, s, film, stats) = render(scene, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0);
    film.image(s.spp).unwrap().pixels
}

#[test]
fn map_kd_with_a_space_in_its_name_equals_the_same_texture_given_by_the_scene() {
    let from_mtl = write_scene("mtl-fuze", &fuze_scene("", ""), &fuze_camera());
    copy_fuze(from_mtl.parent().unwrap());
    let loaded = load_scene(&from_mtl, None).unwrap_or_else(|e| panic!("{e}"));
    let info = &loaded.scene.info;
    assert_eq!(
        info.materials,
        vec!["fuze.obj:a-super-duper-material (from its .mtl)".to_string()]
    );
    assert_eq!(info.textures.len(), 1, "{:?}", info.textures);
    assert!(info.textures[0].starts_with("fuze uv.jpg (image, map_Kd"));
    for f in ["fuze.obj.mtl", "fuze uv.jpg"] {
        assert!(
            loaded.files.iter().any(|p| p.ends_with(f)),
            "{f} is an asset, hashed for workers: {:?}",
            loaded.files
        );
    }

    let explicit = write_scene(
        "mtl-fuze-explicit",
        &fuze_scene(
            "material = \"label\"",
            "[materials.label]\ntype = \"diffuse\"\nalbedo = \"fuze\"\n\n\
             [textures.fuze]\ntype = \"image\"\nfile = \"fuze uv.jpg\"",
        ),
        &fuze_camera(),
    );
    copy_fuze(explicit.parent().unwrap());
    let a = pixels(&from_mtl);
    let b = pixels(&explicit);
    assert_eq!(
        a, b,
        "the .mtl material is exactly Kd 1 times the sRGB image"
    );
    // And the image is really textured: the label has several distinct colours.
    let mut distinct: Vec<[u32; 3]> = a.iter().map(|p| p.map(f32::to_bits)).collect();
    distinct.sort();
    distinct.dedup();
    assert!(distinct.len() > 50, "{} distinct pixels", distinct.len());
}

#[test]
fn the_scene_overrides_library_materials_by_name_and_objects_override_all() {
    let override_mat =
        "[materials.\"a-super-duper-material\"]\ntype = \"diffuse\"\nalbedo = [0.2, 0.3, 0.4]";
    let by_name = write_scene("mtl-by-name", &fuze_scene("", override_mat), &fuze_camera());
    copy_fuze(by_name.parent().unwrap());
    let loaded = load_scene(&by_name, None).unwrap();
    assert!(
        loaded.scene.info.textures.is_empty(),
        "the map is not loaded"
    );
    assert!(!loaded.files.iter().any(|p| p.ends_with("fuze uv.jpg")));
    let flat = pixels(&by_name);
    assert!(
        flat.iter()
            .any(|p| (p[2] - 0.4).abs() < 1e-6 && (p[0] - 0.2).abs() < 1e-6)
    );

    // An object's own material: the library is never opened, so a missing one is fine.
    let own = write_scene(
        "mtl-own",
        &fuze_scene(
            "material = \"grey\"",
            "[materials.grey]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]",
        ),
        &fuze_camera(),
    );
    let dir = own.parent().unwrap();
    std::fs::copy(models().join("fuze.obj"), dir.join("fuze.obj")).unwrap();
    let loaded = load_scene(&own, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(loaded.scene.info.materials, vec!["grey".to_string()]);
    assert!(!loaded.files.iter().any(|p| p.ends_with(".mtl")));
}

/// A unit square in z = 0 made of two triangles with different `usemtl` materials: the left
/// triangle (x + y < 0) is `red`, the right one `blue`.
const TWO_PARTS_OBJ: &str = "mtllib two parts.mtl\n\
v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
usemtl red\nf 1 2 4\nusemtl blue\nf 2 3 4\n";
const TWO_PARTS_MTL: &str = "newmtl red\nKd 0.8 0.1 0.1\n\nnewmtl blue\nKd 0.1 0.1 0.8\n";

/// The albedo where the ray from world point `o` down the z axis hits.
fn albedo_at(loaded: &distray::scene::LoadedScene, o: Vec3) -> Vec3 {
    let scene = &loaded.scene;
    let hit = scene
        .intersect(&Ray::new(
            loaded.to_render(o),
            Vec3::new(0.0, 0.0, -1.0),
            f32::INFINITY,
        ))
        .expect("the ray hits the square");
    match scene.material_at(&hit) {
        Material::Diffuse(d) => d.albedo,
        m => panic!("{m:?}"),
    }
}

#[test]
fn each_triangle_takes_its_part_on_merged_and_instanced_meshes() {
    // Two objects share `square` (one BVH, instanced) and one has a file of its own (merged
    // into the world-space BVH).
    let scene = write_scene(
        "mtl-parts",
        r#"
[meshes.square]
file = "two parts.obj"

[[objects]]
type = "mesh"
mesh = "square"
transform = [{ translate = [-3, 0, 0] }]

[[objects]]
type = "mesh"
mesh = "square"
transform = [{ rotate = { axis = [0, 0, 1], degrees = 180 } }, { translate = [3, 0, 0] }]

[[objects]]
type = "mesh"
file = "copy.obj"
transform = [{ translate = [0, 5, 0] }]

[[lights]]
type = "point"
position = [0, 0, 5]
intensity = [1, 1, 1]
"#,
        &camera([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 60.0),
    );
    let dir = scene.parent().unwrap();
    std::fs::write(dir.join("two parts.obj"), TWO_PARTS_OBJ).unwrap();
    std::fs::write(dir.join("copy.obj"), TWO_PARTS_OBJ).unwrap();
    std::fs::write(dir.join("two parts.mtl"), TWO_PARTS_MTL).unwrap();
    let loaded = load_scene(&scene, None).unwrap_or_else(|e| panic!("{e}"));
    let s = &loaded;
    assert_eq!(s.scene.info.instances, 2);
    assert_eq!(
        s.scene.info.materials.len(),
        4,
        "two per file: {:?}",
        s.scene.info.materials
    );
    let red = Vec3::new(0.8, 0.1, 0.1);
    let blue = Vec3::new(0.1, 0.1, 0.8);
    let z = 1.0;
    // Instance 1, translated: left-bottom triangle red, right-top blue.
    assert_eq!(albedo_at(s, Vec3::new(-3.5, -0.5, z)), red);
    assert_eq!(albedo_at(s, Vec3::new(-2.5, 0.5, z)), blue);
    // Instance 2, rotated by 180°: the red triangle is now top-right.
    assert_eq!(albedo_at(s, Vec3::new(3.5, 0.5, z)), red);
    assert_eq!(albedo_at(s, Vec3::new(2.5, -0.5, z)), blue);
    // The merged copy.
    assert_eq!(albedo_at(s, Vec3::new(-0.5, 4.5, z)), red);
    assert_eq!(albedo_at(s, Vec3::new(0.5, 5.5, z)), blue);
}

fn load_error(obj: &str, mtl: Option<&str>, object_extra: &str) -> String {
    let scene = write_scene(
        "mtl-bad",
        &format!(
            "[[objects]]\ntype = \"mesh\"\nfile = \"m.obj\"\n{object_extra}\n\n[[lights]]\ntype = \"point\"\nposition = [0, 0, 5]\nintensity = [1, 1, 1]\n"
        ),
        &camera([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 60.0),
    );
    let dir = scene.parent().unwrap();
    std::fs::write(dir.join("m.obj"), obj).unwrap();
    if let Some(mtl) = mtl {
        std::fs::write(dir.join("m.mtl"), mtl).unwrap();
    }
    match load_scene(&scene, None) {
        Ok(_) => panic!("loaded: {obj:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_libraries_are_errors_naming_the_file_and_line() {
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    for (obj, mtl, needles) in [
        (
            format!("mtllib m.mtl\n{tri}f 1 2 3\nusemtl a\nf 1 2 3\n"),
            Some("newmtl a\n"),
            vec!["m.obj:5:", "before any `usemtl`"],
        ),
        (
            format!("{tri}usemtl a\nf 1 2 3\n"),
            None,
            vec!["m.obj:4:", "no `mtllib`"],
        ),
        (
            format!("mtllib m.mtl\n{tri}usemtl a\nf 1 2 3\n"),
            None,
            vec!["m.obj:1:", "cannot read the material library", "m.mtl"],
        ),
        (
            format!("mtllib m.mtl\n{tri}usemtl b\nf 1 2 3\n"),
            Some("newmtl a\nKd 1 1 1\n"),
            vec!["m.obj:5:", "`usemtl b`", "no such material"],
        ),
        (
            format!("mtllib m.mtl\n{tri}usemtl a\nf 1 2 3\n"),
            Some("newmtl a\nKd 1 1 2\n"),
            vec!["m.mtl:2:", "[0, 1]"],
        ),
        (
            format!("mtllib m.mtl\n{tri}usemtl a\nf 1 2 3\n"),
            Some("newmtl a\nmap_Kd no such image.png\n"),
            vec![
                "scene.toml:",
                "m.mtl:2: material `a`: map_Kd",
                "no such image.png",
            ],
        ),
        (
            format!("{tri}f 1 2 3\n"),
            None,
            vec!["scene.toml:", "names no OBJ materials", "needs `material`"],
        ),
    ] {
        let e = load_error(&obj, mtl, "");
        for n in &needles {
            assert!(e.contains(n), "{obj:?}: `{n}` not in: {e}");
        }
    }
    // A sphere without a material.
    let scene = write_scene(
        "mtl-sphere",
        "[[objects]]\ntype = \"sphere\"\nradius = 1\n",
        &camera([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 60.0),
    );
    let e = load_scene(&scene, None).err().unwrap().to_string();
    assert!(
        e.contains("scene.toml:") && e.contains("needs `material`"),
        "{e}"
    );
}
