//! Shapes, transforms, instances and deep specular recursion, through whole scenes.
use crate::common;
use common::*;
use distray::geometry::Ray;
use distray::integrator::Scratch;
use distray::render::{Rect, render_tile};
use distray::scene::{Camera, load_scene};
use glam::Vec3;

/// Two infinite parallel mirrors facing each other across z = 0, in a blue sky.
fn corridor() -> String {
    let mirror = "material = \"mirror\"";
    scene_file(1, 1, 1, &["integrator = \"whitted\"", "max_depth = 5000"])
        .material("mirror", "mirror", &["reflectance = [1, 1, 1]"])
        .object(
            "plane",
            &["point = [0, 0, -1]", "normal = [0, 0, 1]", mirror],
        )
        .object(
            "plane",
            &["point = [0, 0, 1]", "normal = [0, 0, -1]", mirror],
        )
        .environment("[0.25, 0.5, 1.0]")
        .text()
}

/// The samples `0..1` of the `w`×`h` tile at the image's corner, pixel sums in row order.
fn corner_tile(
    scene: &distray::scene::Scene,
    cam: &Camera,
    settings: &distray::render::Settings,
    (w, h): (u32, u32),
) -> distray::render::TileResult {
    let rect = Rect { x: 0, y: 0, w, h };
    render_tile(scene, cam, settings, rect, 0..1, &mut Scratch::default())
}

#[test]
fn a_thousand_bounce_mirror_corridor_needs_no_recursion() {
    // The camera ray runs between two infinite parallel mirrors: it never escapes, so it is
    // reflected until max_depth, one explicit-stack branch at a time.
    let p = write_scene(
        "corridor",
        &corridor(),
        &camera([0.0, 0.0, 0.0], [1.0, 0.0, 0.9], 0.001),
    );
    let loaded = load_scene(&p, None).unwrap();
    let settings = distray::render::Settings::from_scene(&loaded.defaults);
    let cam = Camera::new(&loaded.camera, 1, 1).unwrap();
    let r = corner_tile(&loaded.scene, &cam, &settings, (1, 1));
    assert_eq!(r.rays, 5000, "every segment up to max_depth is traced");
    assert_eq!(r.nan_samples, 0);
    // Perfect mirrors and no light but the (unreached) environment: black.
    assert_eq!(r.pixels[0].sum, [0.0; 3]);
    // With a shallower limit nothing changes but the ray count.
    let mut s2 = settings;
    s2.max_depth = 1000;
    let r2 = corner_tile(&loaded.scene, &cam, &s2, (1, 1));
    assert_eq!(r2.rays, 1000);
}

/// The closest hit of the ray from world point `o` along `d`, with its point in world space.
fn cast(
    loaded: &distray::scene::LoadedScene,
    o: Vec3,
    d: Vec3,
) -> Option<distray::scene::SurfaceHit> {
    let mut h = loaded
        .scene
        .intersect(&Ray::new(loaded.to_render(o), d, f32::INFINITY))?;
    h.p = loaded.to_world(h.p);
    h.t /= loaded.render_length(1.0);
    Some(h)
}

/// Loads `objects` in a scene beside two copies of a square mesh `tri.obj` and `other.obj`
/// (the first also as the mesh `square`), of a diffuse material `m`.
fn load_mesh_scene(objects: &str) -> distray::scene::LoadedScene {
    let d = temp_dir("mesh");
    std::fs::write(
        d.join("tri.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    std::fs::copy(d.join("tri.obj"), d.join("other.obj")).unwrap();
    std::fs::write(
        d.join("camera.toml"),
        camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0),
    )
    .unwrap();
    let scene = format!(
        "camera = \"camera.toml\"\n[materials.m]\ntype = \"diffuse\"\n[meshes.square]\nfile = \"tri.obj\"\n{objects}"
    );
    let p = d.join("scene.toml");
    std::fs::write(&p, scene).unwrap();
    load_scene(&p, None).unwrap()
}

/// The objects of a [`load_mesh_scene`]: the square twice as an instance of `square` and once
/// from its own file, each with its transform (a TOML array).
fn squares(transforms: [&str; 3]) -> String {
    let sources = [
        "mesh = \"square\"",
        "mesh = \"square\"",
        "file = \"other.obj\"",
    ];
    let objects = sources
        .iter()
        .zip(transforms)
        .fold(SceneText::default(), |s, (source, t)| {
            s.object(
                "mesh",
                &[source, "material = \"m\"", &format!("transform = {t}")],
            )
        });
    objects.text()
}

#[test]
fn instances_share_one_mesh_and_are_transformed() {
    let loaded = load_mesh_scene(&squares([
        "[{ translate = [-3, 0, 0] }]",
        "[{ scale = 0.5 }, { rotate = { axis = [0, 1, 0], degrees = 90 } }, { translate = [3, 0, 0] }]",
        "[{ translate = [0, 0, -2] }]",
    ]));
    let i = &loaded.scene.info;
    assert_eq!(
        (i.distinct_meshes, i.instanced_meshes, i.instances),
        (2, 1, 2)
    );
    assert_eq!((i.unique_triangles, i.instanced_triangles), (4, 6));
    let s = &loaded;
    // The first instance: the square moved to x = -3, facing +z.
    let h = cast(s, Vec3::new(-3.5, 0.5, 5.0), Vec3::new(0.0, 0.0, -1.0)).unwrap();
    assert!((h.t - 5.0).abs() < 1e-5 && (h.ng - Vec3::Z).length() < 1e-6);
    // The second: half size, turned to face +x, at x = 3. Seen edge-on from +z it is missed
    // at y = 0.6 (outside its half size) and hit from +x.
    assert!(cast(s, Vec3::new(3.0, 0.6, 5.0), Vec3::new(0.0, 0.0, -1.0)).is_none());
    let h = cast(s, Vec3::new(10.0, 0.2, 0.2), Vec3::new(-1.0, 0.0, 0.0)).unwrap();
    assert!(
        (h.t - 7.0).abs() < 1e-5 && (h.ng - Vec3::X).length() < 1e-5,
        "{h:?}"
    );
    // The single-use mesh is baked in world space, at z = -2.
    let h = cast(s, Vec3::new(0.0, 0.0, 5.0), Vec3::new(0.0, 0.0, -1.0)).unwrap();
    assert!((h.t - 7.0).abs() < 1e-5);
    assert_eq!(s.scene.objects[h.object as usize].name, "mesh#2");
}

#[test]
fn every_shape_takes_a_transform() {
    let loaded = load_mesh_scene(
        r#"
[[objects]]
type = "sphere"
radius = 1
material = "m"
transform = [{ scale = [2, 1, 1] }, { translate = [0, 5, 0] }]

[[objects]]
type = "quad"
material = "m"
transform = [{ rotate = { axis = [1, 0, 0], degrees = -90 } }, { translate = [0, -5, 0] }]

[[objects]]
type = "plane"
normal = [0, 0, 1]
material = "m"
transform = [{ matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -10], [0, 0, 0, 1]] }]
"#,
    );
    let s = &loaded;
    // The ellipsoid reaches x = ±2 at y = 5.
    let h = cast(s, Vec3::new(10.0, 5.0, 0.0), Vec3::new(-1.0, 0.0, 0.0)).unwrap();
    assert!((h.t - 8.0).abs() < 1e-5);
    // The quad [-1,1]² turned to face +y, at y = -5.
    let h = cast(s, Vec3::new(0.5, 0.0, 0.5), Vec3::new(0.0, -1.0, 0.0)).unwrap();
    assert!(
        (h.t - 5.0).abs() < 1e-5 && (h.ng - Vec3::Y).length() < 1e-5,
        "{h:?}"
    );
    // The plane moved to z = -10.
    let h = cast(s, Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, -1.0)).unwrap();
    assert!((h.t - 10.0).abs() < 1e-5);
}

fn emitter_scene(two_sided: bool) -> std::path::PathBuf {
    let emission = ["emission = [2, 3, 4]", &format!("two_sided = {two_sided}")];
    let body = scene_file(4, 4, 1, &["max_depth = 1"])
        .material("m", "diffuse", &[])
        .quad("[-1, 0, -1]", "[0, 0, 2]", "[2, 0, 0]", "m", &emission)
        .text();
    write_scene(
        "emitter",
        &body,
        &camera([0.0, 5.0, 0.1], [0.0, 0.0, 0.0], 5.0),
    )
}

#[test]
fn emission_is_one_sided_unless_asked() {
    // edge_u × edge_v = (0,0,2) × (2,0,0) = (0,4,0): the front faces +y, towards the camera.
    let front = |two_sided: bool, from_below: bool| {
        let p = emitter_scene(two_sided);
        let loaded = load_scene(&p, None).unwrap();
        let below = loaded.to_render(Vec3::new(0.0, -5.0, 0.1));
        let mut desc = loaded.camera;
        if from_below {
            desc.position = below.into();
        }
        let settings = distray::render::Settings::from_scene(&loaded.defaults);
        let cam = Camera::new(&desc, 4, 4).unwrap();
        let r = corner_tile(&loaded.scene, &cam, &settings, (4, 4));
        r.pixels.iter().map(|p| p.sum).collect::<Vec<_>>()
    };
    assert!(front(false, false).iter().all(|s| *s == [2.0, 3.0, 4.0]));
    assert!(front(false, true).iter().all(|s| *s == [0.0; 3]));
    assert!(front(true, true).iter().all(|s| *s == [2.0, 3.0, 4.0]));
}

#[test]
fn mirroring_transforms_keep_the_front_face_for_baked_and_instanced_meshes() {
    let loaded = load_mesh_scene(&squares([
        "[{ scale = [-1, 1, 1] }, { translate = [-3, 0, 0] }]",
        "[{ translate = [3, 0, 0] }]",
        "[{ scale = [-1, 1, 1] }]",
    ]));
    let s = &loaded;
    for x in [-3.0, 0.0, 3.0] {
        let h = cast(s, Vec3::new(x + 0.2, 0.3, 5.0), Vec3::new(0.0, 0.0, -1.0)).unwrap();
        assert!((h.ng - Vec3::Z).length() < 1e-6, "x = {x}: {:?}", h.ng);
    }
}

#[test]
fn one_sided_materials_are_black_from_behind() {
    // A diffuse quad whose front faces +y, lit and seen from below (its back): a two-sided
    // material reflects, a one-sided one is black.
    let scene = |two_sided: bool| {
        let albedo = [
            "albedo = [0.5, 0.5, 0.5]",
            &format!("two_sided = {two_sided}"),
        ];
        scene_file(2, 2, 1, &["max_depth = 2"])
            .material("m", "diffuse", &albedo)
            .quad("[-1, 0, -1]", "[0, 0, 2]", "[2, 0, 0]", "m", &[])
            .point_light("[0, -1, 0]", "[1, 1, 1]")
            .text()
    };
    let sums = |two_sided: bool| {
        let p = write_scene(
            "one-sided",
            &scene(two_sided),
            &camera([0.0, -5.0, 0.1], [0.0, 0.0, 0.0], 5.0),
        );
        let loaded = load_scene(&p, None).unwrap();
        let settings = distray::render::Settings::from_scene(&loaded.defaults);
        let cam = Camera::new(&loaded.camera, 2, 2).unwrap();
        let r = corner_tile(&loaded.scene, &cam, &settings, (2, 2));
        r.pixels.iter().map(|p| p.sum[0]).collect::<Vec<_>>()
    };
    assert!(sums(true).iter().all(|&v| v > 0.1), "{:?}", sums(true));
    assert!(sums(false).iter().all(|&v| v == 0.0), "{:?}", sums(false));
}
