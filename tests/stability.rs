//! The extreme-case suite (first cases): each asserts a finite image, zero discarded
//! samples, and the right answer where one is known.
mod common;
use common::*;
use distray::image::RgbImage;
use distray::render::Settings;
use distray::render::error::error_against;
use distray::scene::desc::IntegratorKind;

/// Renders `scene` (with the camera) and checks what every case needs: no NaN or infinite
/// sample discarded and every pixel finite. Returns the image.
fn finite_render(tag: &str, scene: &str, cam: &str) -> Vec<[f32; 3]> {
    checked_image(tag, &write_scene(tag, scene, cam), |_| {}).pixels
}

fn distinct(pixels: &[[f32; 3]]) -> usize {
    let mut v: Vec<[u32; 3]> = pixels.iter().map(|p| p.map(f32::to_bits)).collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}

/// Case 7, procedural noise at huge coordinates (a world frequency of 1e7, so lattice coordinates
/// up to 1e7): finite and not constant.
#[test]
fn noise_at_huge_coordinates_is_finite_and_varies() {
    for kind in ["turbulence", "marble"] {
        let scene = format!(
            r#"
[render]
width = 32
height = 32
spp = 4
integrator = "path"
max_depth = 2

[environment]
radiance = [1, 1, 1]

[textures.huge]
type = "{kind}"
scale = 1e7

[materials.m]
type = "diffuse"
albedo = "huge"

[[objects]]
type = "quad"
corner = [-1, -1, 0]
edge_u = [2, 0, 0]
edge_v = [0, 2, 0]
material = "m"
"#
        );
        let px = finite_render(kind, &scene, &camera([0.0, 0.0, 1.0], [0.0; 3], 90.0));
        let n = distinct(&px);
        assert!(n > 500, "{kind} at 1e7: only {n} distinct pixels of 1024");
    }
}

/// Case 5, singular lights: a point light 1e-6 above a plane, and a light of intensity 1e8 beside
/// one of 1e-8. Finite everywhere; far from the near light the plane has the closed-form
/// radiance ρ/π · I cos θ / r² of the bright light.
#[test]
fn singular_point_lights_stay_finite() {
    let scene = r#"
[render]
width = 32
height = 32
spp = 1
integrator = "whitted"

[materials.m]
type = "diffuse"
albedo = [0.5, 0.5, 0.5]

[[objects]]
type = "plane"
normal = [0, 0, 1]
material = "m"

[[lights]]
type = "point"
position = [0, 0, 1e-6]
intensity = [1, 1, 1]

[[lights]]
type = "point"
position = [0.5, 0.5, 1]
intensity = [1e8, 1e8, 1e8]

[[lights]]
type = "point"
position = [-0.5, 0.5, 1]
intensity = [1e-8, 1e-8, 1e-8]
"#;
    let px = finite_render("singular", scene, &camera([0.0, 0.0, 2.0], [0.0; 3], 60.0));
    assert!(px.iter().flatten().all(|v| *v < f32::MAX), "no overflow");
    // The pixel over (0.5, 0.5, 0), right under the bright light (the camera's half-width at
    // the plane is 2 tan 30°): ρ/π · I / 1², within the pixel's 0.1% spread of r².
    let half = 2.0 * 30f32.to_radians().tan();
    let x = ((0.5 / half + 1.0) / 2.0 * 32.0) as usize;
    let y = ((1.0 - 0.5 / half) / 2.0 * 32.0) as usize;
    let exact = 0.5 / std::f32::consts::PI * 1e8;
    let got = px[y * 32 + x][0];
    assert!((got / exact - 1.0).abs() < 0.01, "{got} against {exact}");
}

/// Case 4, grazing: camera rays tangent to a sphere (its silhouette) and a plane lit at 89.99°.
#[test]
fn grazing_rays_and_light_stay_finite() {
    let scene = r#"
[render]
width = 48
height = 48
spp = 16
integrator = "path"
max_depth = 6

[materials.m]
type = "diffuse"
albedo = [0.7, 0.7, 0.7]

[materials.glass]
type = "dielectric"
ior = 1.5

[[objects]]
type = "plane"
normal = [0, 1, 0]
material = "m"

[[objects]]
type = "sphere"
center = [0, 1, 0]
radius = 1
material = "glass"

# 89.99° from the plane's normal at the origin: 1e4 away, 1.745 above.
[[lights]]
type = "point"
position = [10000, 1.745, 0]
intensity = [1e8, 1e8, 1e8]
"#;
    // The camera looks along the sphere's silhouette: the image's middle column of rays
    // grazes it.
    let px = finite_render(
        "grazing",
        scene,
        &camera([1.0, 1.0, 6.0], [1.0, 1.0, 0.0], 30.0),
    );
    assert!(distinct(&px) > 100);
}

/// A render's image, with its discarded-sample count checked (zero) and every pixel finite.
fn checked_image(tag: &str, path: &std::path::Path, tweak: impl FnOnce(&mut Settings)) -> RgbImage {
    let (_, s, film, stats) = render(path, 2, tweak);
    assert_eq!(stats.dist.nan_samples, 0, "{tag}: discarded samples");
    let image = film.image(s.spp);
    assert!(
        image
            .pixels
            .iter()
            .flatten()
            .all(|v| v.is_finite() && *v >= 0.0),
        "{tag}: a pixel is not finite"
    );
    image
}

fn rel_mse(a: &RgbImage, b: &RgbImage) -> f64 {
    error_against(a, b).unwrap().rel_mse
}

/// The Cornell box scene with every object's transform set to `ops` (TOML inline tables), and
/// its camera moved alike (`scale` then `offset`).
fn cornell_transformed(tag: &str, ops: &str, scale: f32, offset: f32) -> std::path::PathBuf {
    let text = std::fs::read_to_string(format!("{ROOT}/scenes/cornell.toml")).unwrap();
    let text = text
        .replace("camera = \"../cameras/cornell.toml\"\n", "")
        .replace(
            "file = \"assets/",
            &format!("file = \"{ROOT}/scenes/assets/"),
        )
        .replace(
            "[[objects]]\n",
            &format!("[[objects]]\ntransform = [{ops}]\n"),
        );
    let p = |v: f32| v * scale + offset;
    let cam = format!(
        "position = [{}, {}, {}]\nlook_at = [{}, {}, {}]\nup = [0, 1, 0]\nfov = 39.3077\nfov_axis = \"smaller\"\n",
        p(0.0),
        p(0.0),
        p(3.9),
        p(0.0),
        p(0.0),
        p(0.0)
    );
    write_scene(tag, &text, &cam)
}

/// Case 1, scale: the Cornell box scaled by 1e-4 and 1e4, and translated by 1e5, with the
/// camera alike, equals the unit-scale render within noise: its relMSE against a unit render
/// is at most twice that between two unit renders with different seeds.
#[test]
fn cornell_box_at_extreme_scales_matches_unit_scale() {
    let small = |s: &mut Settings| {
        (s.width, s.height, s.spp) = (64, 64, 64);
    };
    let seeded = |seed: u64| {
        move |s: &mut Settings| {
            small(s);
            s.seed = seed;
        }
    };
    let unit = cornell_transformed("unit", "", 1.0, 0.0);
    let a = checked_image("unit", &unit, seeded(1));
    let b = checked_image("unit", &unit, seeded(2));
    let noise = rel_mse(&b, &a);
    assert!(noise > 0.0);
    for (tag, ops, scale, offset) in [
        ("1e-4", "{ scale = 1e-4 }", 1e-4, 0.0),
        ("1e4", "{ scale = 1e4 }", 1e4, 0.0),
        ("translated", "{ translate = [1e5, 1e5, 1e5] }", 1.0, 1e5),
    ] {
        let path = cornell_transformed(tag, ops, scale, offset);
        let img = checked_image(tag, &path, seeded(3));
        let e = rel_mse(&img, &a);
        assert!(
            e <= 2.0 * noise,
            "{tag}: relMSE {e:.3e} against the unit render; two unit renders differ by {noise:.3e}"
        );
        // No light leaks: the ceiling's corners (top row) stay as dark as at unit scale.
        let top = |im: &RgbImage| (0..64).map(|x| im.get(x, 0)[0] as f64).sum::<f64>();
        assert!(
            top(&img) < 1.5 * top(&a) + 1e-3,
            "{tag}: the top row brightened"
        );
    }
}

/// Two parallel mirrors, 1 apart and `2 half` wide, a diffuse sphere between them under a point
/// light, and a constant environment beyond their edges.
fn mirror_corridor(reflectance: f32, half: f32) -> String {
    let w = 2.0 * half;
    format!(
        r#"
[render]
width = 48
height = 16
spp = 4
max_depth = 1000

[environment]
radiance = [1, 1, 1]

[materials.mirror]
type = "mirror"
reflectance = [{reflectance}, {reflectance}, {reflectance}]

[materials.white]
type = "diffuse"
albedo = [0.8, 0.8, 0.8]

[[objects]]
type = "quad"
corner = [-{half}, -{half}, 0]
edge_u = [{w}, 0, 0]
edge_v = [0, {w}, 0]
material = "mirror"

[[objects]]
type = "quad"
corner = [-{half}, -{half}, 1]
edge_u = [{w}, 0, 0]
edge_v = [0, {w}, 0]
material = "mirror"

[[objects]]
type = "sphere"
center = [-3, 0, 0.5]
radius = 0.3
material = "white"

[[lights]]
type = "point"
position = [-3, 1, 0.5]
intensity = [2, 2, 2]
"#
    )
}

/// Case 2, depth: at max_depth 1000 both integrators terminate with finite images, and seen
/// through n reflections the environment falls exactly as reflectanceⁿ (Whitted follows every
/// mirror bounce deterministically). The camera looks down the corridor at a slant, so its
/// rays bounce 330-1000 times before they leave it.
#[test]
fn mirror_corridor_at_depth_1000_falls_as_reflectance_to_the_n() {
    let cam = camera([0.0, 0.0, 0.5], [1.0, 0.0, 0.5 + 1.0 / 1.3], 0.5);
    // One sample per pixel, so that each pixel has one bounce count.
    let whitted = |s: &mut Settings| {
        s.integrator = IntegratorKind::Whitted;
        s.spp = 1;
    };
    let path = |s: &mut Settings| s.integrator = IntegratorKind::Path;
    let r = 0.995f32;
    let lossy = write_scene("corridor", &mirror_corridor(r, 1000.0), &cam);
    let perfect = write_scene("corridor1", &mirror_corridor(1.0, 1000.0), &cam);
    let w = checked_image("whitted", &lossy, whitted);
    let w1 = checked_image("whitted r=1", &perfect, whitted);
    let mut bounces = Vec::new();
    for (p, p1) in w.pixels.iter().zip(&w1.pixels) {
        assert!(
            (p1[0] - 1.0).abs() < 1e-4,
            "a perfect corridor is lossless: {}",
            p1[0]
        );
        let n = (p[0] as f64 / p1[0] as f64).ln() / (r as f64).ln();
        bounces.push(n);
    }
    // f32 products of ~800 factors drift by ~1e-4 relative, 0.01 of a bounce.
    let off = bounces
        .iter()
        .map(|n| (n - n.round()).abs())
        .fold(0.0, f64::max);
    assert!(
        off < 0.05,
        "a pixel is {off} bounces from a whole power of the reflectance"
    );
    let max = bounces.iter().cloned().fold(0.0, f64::max);
    let min = bounces.iter().cloned().fold(f64::MAX, f64::min);
    assert!(min > 100.0 && max < 1000.0, "bounces {min}..{max}");
    // The path tracer terminates too. Its Russian roulette (from 5 segments, survival at most
    // 0.95) almost never follows 750 bounces, so its energy is checked on a corridor 40 wide
    // (about 15 bounces): the whole image's mean agrees with Whitted's within 4σ.
    let (_, s, film, stats) = render(&lossy, 2, path);
    assert_eq!(stats.dist.nan_samples, 0);
    assert!(
        film.image(s.spp)
            .pixels
            .iter()
            .flatten()
            .all(|v| v.is_finite())
    );
    let short = write_scene("corridor40", &mirror_corridor(r, 20.0), &cam);
    let total = |integrator: IntegratorKind, spp: u32| {
        let (_, s, film, stats) = render(&short, 2, |s| {
            s.integrator = integrator;
            s.spp = spp;
        });
        assert_eq!(stats.dist.nan_samples, 0);
        (0..film.pixels.len()).fold((0.0, 0.0), |(m, v), i| {
            let (mi, vi) = mean_and_var(&film, s.spp, i, 0);
            (m + mi, v + vi)
        })
    };
    let (wm, wv) = total(IntegratorKind::Whitted, 64);
    let (pm, pv) = total(IntegratorKind::Path, 256);
    let z = (pm - wm) / (pv + wv).sqrt();
    assert!(z.abs() < 4.0, "path {pm} against Whitted {wm}: z = {z}");
    // And it is reflectance^n: the same corridor with perfect mirrors is brighter by 1/r^n,
    // with n about 15.
    let (_, s, film, _) = render(
        &write_scene("corridor40-1", &mirror_corridor(1.0, 20.0), &cam),
        2,
        |s| {
            s.integrator = IntegratorKind::Whitted;
            s.spp = 64;
        },
    );
    let perfect: f64 = (0..film.pixels.len())
        .map(|i| mean_and_var(&film, s.spp, i, 0).0)
        .sum();
    let n = (wm / perfect).ln() / (r as f64).ln();
    assert!((10.0..20.0).contains(&n), "about 15 bounces, not {n}");
}

/// A scene of one mesh file `mesh` (written beside it as `name`) with `material`, under a
/// point light, seen head-on; returns the scene path.
fn mesh_scene(tag: &str, name: &str, mesh: &str, material: &str) -> std::path::PathBuf {
    let scene = format!(
        r#"
[render]
width = 32
height = 32
spp = 4
integrator = "whitted"

[textures.bricks]
type = "image"
file = "{ROOT}/scenes/assets/seed/bricks_normal.png"

[materials.m]
{material}

[[objects]]
type = "mesh"
file = "{name}"
material = "m"

[[lights]]
type = "point"
position = [0.3, 0.2, 2]
intensity = [3, 3, 3]
"#
    );
    let path = write_scene(tag, &scene, &camera([0.0, 0.0, 2.0], [0.0; 3], 60.0));
    std::fs::write(path.parent().unwrap().join(name), mesh).unwrap();
    path
}

const DIFFUSE: &str = "type = \"diffuse\"\nalbedo = [0.6, 0.6, 0.6]";
/// A unit square in z = 0 of two triangles.
const SQUARE: &str = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3\nf 1 3 4\n";

/// Case 6, degenerate input: zero-area, collinear and NaN/Inf-vertex triangles are skipped with
/// counted warnings, zero-length and NaN normals and zero-tangent UVs are repaired with counted
/// warnings, and the rest renders exactly as the clean mesh does.
#[test]
fn degenerate_mesh_input_is_skipped_with_counted_warnings() {
    let clean = checked_image(
        "clean",
        &mesh_scene("clean", "m.obj", SQUARE, DIFFUSE),
        |_| {},
    );
    let broken = format!(
        "{SQUARE}v 0 0 0\nv 0.5 0.5 0\nv 1 1 0\nv nan 0 0\nv 0 inf 0\nv 0 0 -1e39\n\
         f 5 5 6\nf 5 6 7\nf 5 6 8\nf 5 6 9\nf 8 9 10\n"
    );
    let path = mesh_scene("broken", "m.obj", &broken, DIFFUSE);
    let loaded = distray::scene::load_scene(&path, None).unwrap();
    let file = path.parent().unwrap().join("m.obj");
    assert_eq!(
        loaded.warnings,
        [
            format!(
                "{}: skipped 3 of 7 triangles: they use 3 vertices with a NaN, infinite or huge (beyond ±1e12) position, the first is vertex 7 (line 10)",
                file.display()
            ),
            format!(
                "{}: skipped 2 zero-area (degenerate or collinear) triangles",
                file.display()
            ),
        ]
    );
    assert_eq!(loaded.scene.info.skipped_triangles, 5);
    assert_eq!(checked_image("broken", &path, |_| {}).pixels, clean.pixels);

    // PLY normals: one zero-length, one NaN, both replaced by the face's normal (+z), which is
    // what the others are.
    let ply = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
               property float z\nproperty float nx\nproperty float ny\nproperty float nz\n\
               element face 2\nproperty list uchar int vertex_indices\nend_header\n\
               -1 -1 0 0 0 1\n1 -1 0 0 0 0\n1 1 0 nan 0 1\n-1 1 0 0 0 1\n3 0 1 2\n3 0 2 3\n";
    let path = mesh_scene("normals", "m.ply", ply, DIFFUSE);
    let loaded = distray::scene::load_scene(&path, None).unwrap();
    assert_eq!(loaded.warnings.len(), 1, "{:?}", loaded.warnings);
    assert!(
        loaded.warnings[0].ends_with(
            "m.ply: replaced 2 zero-length, NaN or infinite vertex normals by the geometric normal"
        ),
        "{:?}",
        loaded.warnings
    );
    assert_eq!(checked_image("normals", &path, |_| {}).pixels, clean.pixels);

    // UVs that make no tangent under a normal map: the map's frame falls back to one built
    // from the normal there, with a warning.
    let uvs = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0.5 0.5\nvt 0.7 0.2\nvt 0.1 0.9\n\
               f 1/1 2/1 3/1\nf 1/1 3/2 4/3\n";
    let mapped = "type = \"diffuse\"\nalbedo = [0.6, 0.6, 0.6]\nnormal_map = \"bricks\"";
    let path = mesh_scene("uvs", "m.obj", uvs, mapped);
    let loaded = distray::scene::load_scene(&path, None).unwrap();
    assert_eq!(loaded.warnings.len(), 1, "{:?}", loaded.warnings);
    assert!(
        loaded.warnings[0].ends_with(
            "m.obj: 1 triangles have texture coordinates of zero area (no tangent): their normal map is applied in a frame built from the normal"
        ),
        "{:?}",
        loaded.warnings
    );
    // Finite, and the other triangle still shows the bricks.
    let img = checked_image("uvs", &path, |_| {});
    assert!(distinct(&img.pixels) > 100);

    // trimesh's nancolor.obj: its NaN is a vertex colour, which is ignored: no warning.
    let text = std::fs::read_to_string(format!("{ROOT}/tests/data/models/nancolor.obj")).unwrap();
    let path = mesh_scene("nancolor", "nancolor.obj", &text, DIFFUSE);
    let loaded = distray::scene::load_scene(&path, None).unwrap();
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    let img = checked_image("nancolor", &path, |_| {});
    assert!(distinct(&img.pixels) > 50);
}

/// The whole image's sum of pixel means in channel 0, and its variance.
fn image_total(film: &distray::render::Film, spp: u32) -> (f64, f64) {
    (0..film.pixels.len()).fold((0.0, 0.0), |(m, v), i| {
        let (mi, vi) = mean_and_var(film, spp, i, 0);
        (m + mi, v + vi)
    })
}

/// `objects` in a constant environment of radiance 0.5, path traced to depth 200.
fn furnace(objects: &str) -> String {
    format!(
        r#"
[render]
width = 16
height = 16
spp = 64
max_depth = 200

[environment]
radiance = [0.5, 0.5, 0.5]

{objects}
"#
    )
}

/// Asserts that every pixel of a lossless furnace scene is the environment's 0.5: the image
/// mean within 4σ, and each Whitted pixel within 1% (its branches below 1e-3 are dropped).
fn assert_invisible(tag: &str, scene: &str, cam: &str) {
    let path = write_scene(tag, scene, cam);
    let (_, s, film, stats) = render(&path, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0, "{tag}");
    let (sum, var) = image_total(&film, s.spp);
    let n = film.pixels.len() as f64;
    let (mean, sigma) = (sum / n, var.sqrt() / n);
    assert!(
        (mean - 0.5).abs() < 4.0 * sigma + 1e-4,
        "{tag} path: {mean} ± {sigma}"
    );
    let img = checked_image(tag, &path, |s| s.integrator = IntegratorKind::Whitted);
    for p in img.pixels {
        assert!((p[0] - 0.5).abs() < 0.005, "{tag} whitted: {p:?}");
    }
}

/// Case 3, dielectrics: a lossless sphere of IOR 1.0001, 1.5 and 2.42 and a glass slab
/// 1e-5 thick are invisible in a furnace (every pixel the environment, whatever the number of
/// internal reflections), and a sphere of IOR 1.0 vanishes from a lit scene.
#[test]
fn dielectrics_conserve_energy_at_extreme_indices_and_thickness() {
    let cam = camera([0.0, 0.0, 4.0], [0.0; 3], 25.0);
    for ior in [1.0001, 1.5, 2.42] {
        let glass = format!(
            "[materials.glass]\ntype = \"dielectric\"\nior = {ior}\n\n\
             [[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"glass\"\n"
        );
        assert_invisible(&format!("ior {ior}"), &furnace(&glass), &cam);
    }
    // A slab 1e-5 thick (two facing quads), seen at 30°, in a scene of size 1.
    let slab = "[materials.glass]\ntype = \"dielectric\"\nior = 1.5\n\n\
                [[objects]]\ntype = \"quad\"\ncorner = [-1, -1, 0.00001]\nedge_u = [2, 0, 0]\n\
                edge_v = [0, 2, 0]\nmaterial = \"glass\"\n\n\
                [[objects]]\ntype = \"quad\"\ncorner = [-1, -1, 0]\nedge_u = [0, 2, 0]\n\
                edge_v = [2, 0, 0]\nmaterial = \"glass\"\n";
    assert_invisible(
        "slab",
        &furnace(slab),
        &camera([0.0, 2.0, 3.464], [0.0; 3], 20.0),
    );

    // IOR 1.0 changes nothing: a lit floor with and without the sphere agree block by block.
    let lit = |with_sphere: bool| {
        let sphere = if with_sphere {
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0.6, 0]\nradius = 0.5\nmaterial = \"air\"\n"
        } else {
            ""
        };
        format!(
            r#"
[render]
width = 32
height = 32
spp = 256
max_depth = 8

[materials.air]
type = "dielectric"
ior = 1.0

[materials.white]
type = "diffuse"
albedo = [0.7, 0.7, 0.7]

[[objects]]
type = "plane"
normal = [0, 1, 0]
material = "white"

[[objects]]
type = "quad"
corner = [-0.5, 2, -0.5]
edge_u = [1, 0, 0]
edge_v = [0, 0, 1]
material = "white"
emission = [4, 4, 4]

{sphere}
"#
        )
    };
    let cam = camera([0.0, 1.0, 3.0], [0.0, 0.3, 0.0], 50.0);
    let with = write_scene("air", &lit(true), &cam);
    let without = write_scene("noair", &lit(false), &cam);
    let (_, s, a, sa) = render(&with, 2, |_| {});
    let (_, _, b, _) = render(&without, 2, |s| s.seed = 9);
    assert_eq!(sa.dist.nan_samples, 0);
    let ((worst, ..), z2) = block_agreement(
        s.width,
        s.height,
        4,
        |i, c| mean_and_var(&a, s.spp, i, c),
        |i, c| mean_and_var(&b, s.spp, i, c),
    );
    assert!(
        worst.abs() < 5.0 && z2 < 2.0,
        "worst z {worst}, mean z² {z2}"
    );
}

/// A right prism of glass: its hypotenuse face in z = 0 facing +z, its apex edge at z = -1.
/// Light entering the hypotenuse head-on meets each leg at 45°.
const PRISM: &str = "v -1 -1 0\nv 1 -1 0\nv 0 -1 -1\nv -1 1 0\nv 1 1 0\nv 0 1 -1\n\
                     f 1 2 5 4\nf 2 3 6 5\nf 3 1 4 6\nf 1 3 2\nf 4 5 6\n";

/// Case 3, total internal reflection: through a glass prism's hypotenuse, an emitter behind it
/// is hidden by two total internal reflections at 45° (past the critical angle, 41.8°, of IOR
/// 1.5), and seen at IOR 1.0. And a light through 50 stacked panes.
#[test]
fn total_internal_reflection_and_fifty_panes() {
    let scene = |ior: f32| {
        format!(
            r#"
[render]
width = 16
height = 16
spp = 16
integrator = "whitted"
max_depth = 50

[materials.glass]
type = "dielectric"
ior = {ior}

[materials.black]
type = "diffuse"
albedo = [0, 0, 0]

[[objects]]
type = "mesh"
file = "prism.obj"
material = "glass"

[[objects]]
type = "quad"
corner = [-5, -5, -3]
edge_u = [10, 0, 0]
edge_v = [0, 10, 0]
material = "black"
emission = [1, 1, 1]
"#
        )
    };
    let cam = camera([0.0, 0.0, 5.0], [0.0; 3], 4.0);
    let centre = |ior: f32| {
        let path = write_scene("prism", &scene(ior), &cam);
        std::fs::write(path.parent().unwrap().join("prism.obj"), PRISM).unwrap();
        let img = checked_image("prism", &path, |_| {});
        // The central 8×8 pixels look through the hypotenuse, away from the apex edge.
        let mut sum = 0.0;
        for y in 4..12 {
            for x in [2, 3, 4, 5, 10, 11, 12, 13] {
                sum += img.get(x, y)[0] as f64;
            }
        }
        sum / 64.0
    };
    let open = centre(1.0);
    let tir = centre(1.5);
    assert!((open - 1.0).abs() < 1e-3, "IOR 1.0 hides nothing: {open}");
    assert!(tir < 1e-3, "total internal reflection leaks {tir}");

    // 50 panes 0.01 thick, 0.02 apart, between the camera and an emitter of radiance 1. Each
    // face transmits 0.96 head-on. Summed over all interreflections the stack transmits
    // (1 − R) / (1 + (2m − 1) R) = 0.1935 (Stokes, m = 50 plates, R = 0.04); the path tracer
    // must find that. Whitted drops branches whose weight falls below 1e-3, which a twice
    // reflected branch does within a few panes, so it gives little more than the direct term
    // 0.96^100 = 0.0169.
    let mut panes = String::new();
    for i in 0..50 {
        let z = -(i as f32) * 0.02;
        panes += &format!(
            "[[objects]]\ntype = \"quad\"\ncorner = [-1, -1, {z}]\nedge_u = [2, 0, 0]\nedge_v = [0, 2, 0]\nmaterial = \"glass\"\n\n\
             [[objects]]\ntype = \"quad\"\ncorner = [-1, -1, {}]\nedge_u = [0, 2, 0]\nedge_v = [2, 0, 0]\nmaterial = \"glass\"\n\n",
            z - 0.01
        );
    }
    let scene = format!(
        r#"
[render]
width = 4
height = 4
spp = 1
integrator = "whitted"
max_depth = 1000

[materials.glass]
type = "dielectric"
ior = 1.5

[materials.black]
type = "diffuse"
albedo = [0, 0, 0]

{panes}
[[objects]]
type = "quad"
corner = [-5, -5, -3]
edge_u = [10, 0, 0]
edge_v = [0, 10, 0]
material = "black"
emission = [1, 1, 1]
"#
    );
    let path = write_scene("panes", &scene, &camera([0.0, 0.0, 2.0], [0.0; 3], 2.0));
    let img = checked_image("panes", &path, |_| {});
    let direct = 0.96f64.powi(100);
    for p in img.pixels {
        let v = p[0] as f64;
        assert!(
            v > direct * 0.999 && v < 0.1935,
            "{v}: not in [{direct}, 0.1935]"
        );
    }
    let (_, s, film, stats) = render(&path, 2, |s| {
        s.integrator = IntegratorKind::Path;
        s.spp = 1024;
    });
    assert_eq!(stats.dist.nan_samples, 0);
    let (sum, var) = image_total(&film, s.spp);
    let (mean, sigma) = (sum / 16.0, var.sqrt() / 16.0);
    let stokes = 0.96 / (1.0 + 99.0 * 0.04);
    assert!(
        (mean - stokes).abs() < 4.0 * sigma,
        "path: {mean} ± {sigma} against Stokes' {stokes}"
    );
}

/// Case 4, grazing: a normal map whose normals lie in the surface (tilted a full 90°), and
/// rough metal at roughness 1e-4 and 1.0. Finite everywhere; in a furnace the near-mirror
/// metal shows its reflectance, and neither roughness creates energy.
#[test]
fn grazing_normal_maps_and_extreme_roughness_stay_finite() {
    let dir = temp_dir("grazing-map");
    // (255, 128, 128) decodes to the tangent-space normal (1, 0, 0): in the surface.
    let map = dir.join("flat_out.png");
    image::RgbImage::from_pixel(4, 4, image::Rgb([255, 128, 128]))
        .save(&map)
        .unwrap();
    for integrator in ["path", "whitted"] {
        let scene = format!(
            r#"
[render]
width = 24
height = 24
spp = 16
integrator = "{integrator}"

[environment]
radiance = [0.5, 0.5, 0.5]

[textures.tilt]
type = "image"
file = "{}"

[materials.m]
type = "diffuse"
albedo = [0.7, 0.7, 0.7]
normal_map = "tilt"

[[objects]]
type = "quad"
material = "m"

[[lights]]
type = "point"
position = [0.5, 0.5, 1]
intensity = [1, 1, 1]
"#,
            map.display()
        );
        let px = finite_render(
            "grazing-map",
            &scene,
            &camera([0.3, 0.2, 2.0], [0.0; 3], 60.0),
        );
        assert!(px.iter().any(|p| p[0] > 0.0), "{integrator}: black");
    }
    for roughness in [1e-4f32, 1.0] {
        let scene = format!(
            r#"
[render]
width = 16
height = 16
spp = 256
max_depth = 16

[environment]
radiance = [1, 1, 1]

[materials.metal]
type = "metal"
reflectance = [0.9, 0.9, 0.9]
roughness = {roughness}

[[objects]]
type = "sphere"
radius = 1
material = "metal"
"#
        );
        let path = write_scene("metal", &scene, &camera([0.0, 0.0, 1.8], [0.0; 3], 40.0));
        let (_, s, film, stats) = render(&path, 2, |_| {});
        assert_eq!(stats.dist.nan_samples, 0);
        let img = film.image(s.spp);
        assert!(img.pixels.iter().flatten().all(|v| v.is_finite()));
        let (sum, var) = image_total(&film, s.spp);
        let n = film.pixels.len() as f64;
        let (mean, sigma) = (sum / n, var.sqrt() / n);
        // The camera sees only the sphere. A convex metal sphere under a furnace of 1
        // reflects at most its reflectance 0.9. At roughness (GGX alpha) 1 single scattering
        // loses much: the directional albedo head-on is 1 − ln 2 = 0.307 (the unit test
        // `metal::white_furnace` checks it), somewhat more towards the rim.
        assert!(
            mean < 0.9 * (1.0 + 1e-4) + 4.0 * sigma,
            "roughness {roughness}: {mean} ± {sigma}"
        );
        if roughness < 1e-3 {
            assert!(
                (mean - 0.9).abs() < 4.0 * sigma + 1e-3,
                "near-mirror: {mean} ± {sigma}"
            );
        } else {
            assert!(mean > 0.25, "roughness 1: {mean}");
        }
    }
}

/// Case 5, singular area lights: a square light standing on a floor (touching it along an
/// edge, where the irradiance integrand diverges), and a light of 1000 samples per shading
/// point for Whitted, which must agree with one sample at equal total work.
#[test]
fn area_light_touching_a_surface_and_a_thousand_samples() {
    let scene = |samples: u32| {
        format!(
            r#"
[render]
width = 24
height = 24
spp = 16
integrator = "whitted"

[materials.white]
type = "diffuse"
albedo = [0.7, 0.7, 0.7]

[[objects]]
type = "plane"
normal = [0, 1, 0]
material = "white"

# Facing +z, its lower edge on the floor.
[[objects]]
type = "quad"
corner = [-0.5, 0, 0]
edge_u = [1, 0, 0]
edge_v = [0, 1, 0]
material = "white"
emission = [2, 2, 2]
samples = {samples}
"#
        )
    };
    let cam = camera([0.0, 1.0, 2.0], [0.0, 0.0, 0.3], 60.0);
    let one = write_scene("touch1", &scene(1), &cam);
    let many = write_scene("touch1000", &scene(1000), &cam);
    for integrator in [IntegratorKind::Path, IntegratorKind::Whitted] {
        let img = checked_image("touching", &one, |s| s.integrator = integrator);
        assert!(
            img.pixels.iter().flatten().all(|v| *v < 1e3),
            "no blow-up near the edge"
        );
    }
    // 16 camera samples of 1000 light samples each against 1024 of one: the same image
    // within noise, block by block.
    let (_, s, a, stats) = render(&many, 2, |s| s.spp = 16);
    assert_eq!(stats.dist.nan_samples, 0);
    let (_, sb, b, _) = render(&one, 2, |s| s.spp = 1024);
    let ((worst, ..), z2) = block_agreement(
        s.width,
        s.height,
        4,
        |i, c| mean_and_var(&a, s.spp, i, c),
        |i, c| mean_and_var(&b, sb.spp, i, c),
    );
    assert!(
        worst.abs() < 5.0 && z2 < 2.0,
        "worst z {worst}, mean z² {z2}"
    );
}
