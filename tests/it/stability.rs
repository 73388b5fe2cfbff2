//! The extreme-case suite (first cases): each asserts a finite image, zero discarded
//! samples, and the right answer where one is known.
use crate::common;
use common::*;
use distray::image::RgbImage;
use distray::render::Settings;
use distray::scene::desc::IntegratorKind;
use distray::study::reference::against_reference;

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
        let textures = format!("[textures.huge]\ntype = \"{kind}\"\nscale = 1e7\n");
        let scene = sky_square("\"huge\"", &textures);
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
    let scene = &scene_file(32, 32, 1, &["integrator = \"whitted\""])
        .diffuse("m", "[0.5, 0.5, 0.5]")
        .plane("[0, 0, 1]", "m")
        .point_light("[0, 0, 1e-6]", "[1, 1, 1]")
        .point_light("[0.5, 0.5, 1]", "[1e8, 1e8, 1e8]")
        .point_light("[-0.5, 0.5, 1]", "[1e-8, 1e-8, 1e-8]")
        .text();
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
    let scene = &scene_file(48, 48, 16, &["integrator = \"path\"", "max_depth = 6"])
        .floor("m", "[0.7, 0.7, 0.7]")
        .dielectric("glass", "1.5")
        .sphere("[0, 1, 0]", "1", "glass")
        // 89.99° from the plane's normal at the origin: 1e4 away, 1.745 above.
        .point_light("[10000, 1.745, 0]", "[1e8, 1e8, 1e8]")
        .text();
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
    let image = film.image(s.spp).unwrap();
    assert_finite(&image, tag);
    image
}

/// Asserts that two renders of one image agree within noise in 4×4 blocks: no block off by 5σ,
/// and a mean z² under 2.
fn assert_agree(
    (sa, a): (&Settings, &distray::render::Film),
    (sb, b): (&Settings, &distray::render::Film),
) {
    let ((worst, ..), z2) = block_agreement(
        sa.width,
        sa.height,
        4,
        |i, c| mean_and_var(a, sa.spp, i, c),
        |i, c| mean_and_var(b, sb.spp, i, c),
    );
    assert!(
        worst.abs() < 5.0 && z2 < 2.0,
        "worst z {worst}, mean z² {z2}"
    );
}

fn rel_mse(a: &RgbImage, b: &RgbImage) -> f64 {
    against_reference(a, b).unwrap().rel_mse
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
    let (w, r) = (2.0 * half, reflectance);
    let (u, v) = (format!("[{w}, 0, 0]"), format!("[0, {w}, 0]"));
    let (near, far) = (
        format!("[-{half}, -{half}, 0]"),
        format!("[-{half}, -{half}, 1]"),
    );
    scene_file(48, 16, 4, &["max_depth = 1000"])
        .environment("[1, 1, 1]")
        .material(
            "mirror",
            "mirror",
            &[&format!("reflectance = [{r}, {r}, {r}]")],
        )
        .diffuse("white", "[0.8, 0.8, 0.8]")
        .quad(&near, &u, &v, "mirror", &[])
        .quad(&far, &u, &v, "mirror", &[])
        .sphere("[-3, 0, 0.5]", "0.3", "white")
        .point_light("[-3, 1, 0.5]", "[2, 2, 2]")
        .text()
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
            .unwrap()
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
        image_total(&film, s.spp, 0)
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
    let bricks = format!("file = \"{ROOT}/scenes/assets/seed/bricks_normal.png\"");
    let scene = scene_file(32, 32, 4, &["integrator = \"whitted\""])
        .table("[textures.bricks]", &["type = \"image\"", &bricks])
        .table("[materials.m]", &[material])
        .object("mesh", &[&format!("file = \"{name}\""), "material = \"m\""])
        .point_light("[0.3, 0.2, 2]", "[3, 3, 3]")
        .text();
    let path = write_scene(tag, &scene, &camera([0.0, 0.0, 2.0], [0.0; 3], 60.0));
    std::fs::write(path.parent().unwrap().join(name), mesh).unwrap();
    path
}

/// Loads `path` and asserts that it gives one warning, which ends with `ending`.
fn assert_one_warning(path: &std::path::Path, ending: &str) {
    let loaded = distray::scene::load_scene(path, None).unwrap();
    assert_eq!(loaded.warnings.len(), 1, "{:?}", loaded.warnings);
    assert!(
        loaded.warnings[0].ends_with(ending),
        "{:?}",
        loaded.warnings
    );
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
    assert_one_warning(
        &path,
        "m.ply: replaced 2 zero-length, NaN or infinite vertex normals by the geometric normal",
    );
    assert_eq!(checked_image("normals", &path, |_| {}).pixels, clean.pixels);

    // UVs that make no tangent under a normal map: the map's frame falls back to one built
    // from the normal there, with a warning.
    let uvs = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0.5 0.5\nvt 0.7 0.2\nvt 0.1 0.9\n\
               f 1/1 2/1 3/1\nf 1/1 3/2 4/3\n";
    let mapped = "type = \"diffuse\"\nalbedo = [0.6, 0.6, 0.6]\nnormal_map = \"bricks\"";
    let path = mesh_scene("uvs", "m.obj", uvs, mapped);
    assert_one_warning(
        &path,
        "m.obj: 1 triangles have texture coordinates of zero area (no tangent): their normal map is applied in a frame built from the normal",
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

/// Asserts that every pixel of a lossless furnace scene is the environment's 0.5: the image
/// mean within 4σ, and each Whitted pixel within 1% (its branches below 1e-3 are dropped).
fn assert_invisible(tag: &str, scene: &str, cam: &str) {
    let path = write_scene(tag, scene, cam);
    let (_, s, film, stats) = render(&path, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0, "{tag}");
    let (mean, sigma) = image_mean(&film, s.spp, 0);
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
        let glass = furnace(200)
            .dielectric("glass", &ior.to_string())
            .object("sphere", &["radius = 1", "material = \"glass\""]);
        assert_invisible(&format!("ior {ior}"), &glass.text(), &cam);
    }
    // A slab 1e-5 thick (two facing quads), seen at 30°, in a scene of size 1.
    let slab = pane(furnace(200).dielectric("glass", "1.5"), "0.00001", "0");
    assert_invisible(
        "slab",
        &slab.text(),
        &camera([0.0, 2.0, 3.464], [0.0; 3], 20.0),
    );

    // IOR 1.0 changes nothing: a lit floor with and without the sphere agree block by block.
    let lit = |with_sphere: bool| {
        let s = scene_file(32, 32, 256, &["max_depth = 8"])
            .dielectric("air", "1.0")
            .floor("white", "[0.7, 0.7, 0.7]")
            .quad(
                "[-0.5, 2, -0.5]",
                "[1, 0, 0]",
                "[0, 0, 1]",
                "white",
                &["emission = [4, 4, 4]"],
            );
        if with_sphere {
            s.sphere("[0, 0.6, 0]", "0.5", "air").text()
        } else {
            s.text()
        }
    };
    let cam = camera([0.0, 1.0, 3.0], [0.0, 0.3, 0.0], 50.0);
    let with = write_scene("air", &lit(true), &cam);
    let without = write_scene("noair", &lit(false), &cam);
    let (_, s, a, sa) = render(&with, 2, |_| {});
    let (_, _, b, _) = render(&without, 2, |s| s.seed = 9);
    assert_eq!(sa.dist.nan_samples, 0);
    assert_agree((&s, &a), (&s, &b));
}

/// A right prism of glass: its hypotenuse face in z = 0 facing +z, its apex edge at z = -1.
/// Light entering the hypotenuse head-on meets each leg at 45°.
const PRISM: &str = "v -1 -1 0\nv 1 -1 0\nv 0 -1 -1\nv -1 1 0\nv 1 1 0\nv 0 1 -1\n\
                     f 1 2 5 4\nf 2 3 6 5\nf 3 1 4 6\nf 1 3 2\nf 4 5 6\n";

/// A glass pane of two facing quads over [-1,1]², its front face at z = `front` facing +z, its
/// back at z = `back`.
fn pane(s: SceneText, front: &str, back: &str) -> SceneText {
    let (front, back) = (format!("[-1, -1, {front}]"), format!("[-1, -1, {back}]"));
    s.quad(&front, "[2, 0, 0]", "[0, 2, 0]", "glass", &[]).quad(
        &back,
        "[0, 2, 0]",
        "[2, 0, 0]",
        "glass",
        &[],
    )
}

/// A square image of `size`, Whitted at `depth`, with a glass of index `ior` and a black
/// material (for the emitter).
fn glass_and_black(size: u32, spp: u32, depth: u32, ior: &str) -> SceneText {
    let whitted = ["integrator = \"whitted\"", &format!("max_depth = {depth}")];
    scene_file(size, size, spp, &whitted)
        .dielectric("glass", ior)
        .diffuse("black", "[0, 0, 0]")
}

/// The emitter behind the glass: a black quad of radiance 1, 10×10 at z = −3.
fn backdrop(s: SceneText) -> SceneText {
    let emission = ["emission = [1, 1, 1]"];
    s.quad(
        "[-5, -5, -3]",
        "[10, 0, 0]",
        "[0, 10, 0]",
        "black",
        &emission,
    )
}

/// Case 3, total internal reflection: through a glass prism's hypotenuse, an emitter behind it
/// is hidden by two total internal reflections at 45° (past the critical angle, 41.8°, of IOR
/// 1.5), and seen at IOR 1.0. And a light through 50 stacked panes.
#[test]
fn total_internal_reflection_and_fifty_panes() {
    let scene = |ior: f32| {
        let prism = ["file = \"prism.obj\"", "material = \"glass\""];
        backdrop(glass_and_black(16, 16, 50, &ior.to_string()).object("mesh", &prism)).text()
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
    let mut panes = glass_and_black(4, 1, 1000, "1.5");
    for i in 0..50 {
        let z = -(i as f32) * 0.02;
        panes = pane(panes, &z.to_string(), &(z - 0.01).to_string());
    }
    let scene = backdrop(panes).text();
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
    let (mean, sigma) = image_mean(&film, s.spp, 0);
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
        let scene = scene_file(24, 24, 16, &[&format!("integrator = \"{integrator}\"")])
            .environment("[0.5, 0.5, 0.5]")
            .table(
                "[textures.tilt]",
                &["type = \"image\"", &format!("file = \"{}\"", map.display())],
            )
            .material(
                "m",
                "diffuse",
                &["albedo = [0.7, 0.7, 0.7]", "normal_map = \"tilt\""],
            )
            .object("quad", &["material = \"m\""])
            .point_light("[0.5, 0.5, 1]", "[1, 1, 1]")
            .text();
        let px = finite_render(
            "grazing-map",
            &scene,
            &camera([0.3, 0.2, 2.0], [0.0; 3], 60.0),
        );
        assert!(px.iter().any(|p| p[0] > 0.0), "{integrator}: black");
    }
    for roughness in [1e-4f32, 1.0] {
        let metal = [
            "reflectance = [0.9, 0.9, 0.9]",
            &format!("roughness = {roughness}"),
        ];
        let scene = scene_file(16, 16, 256, &["max_depth = 16"])
            .environment("[1, 1, 1]")
            .material("metal", "metal", &metal)
            .object("sphere", &["radius = 1", "material = \"metal\""])
            .text();
        let path = write_scene("metal", &scene, &camera([0.0, 0.0, 1.8], [0.0; 3], 40.0));
        let (_, s, film, stats) = render(&path, 2, |_| {});
        assert_eq!(stats.dist.nan_samples, 0);
        let img = film.image(s.spp).unwrap();
        assert!(img.pixels.iter().flatten().all(|v| v.is_finite()));
        let (mean, sigma) = image_mean(&film, s.spp, 0);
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
        scene_file(24, 24, 16, &["integrator = \"whitted\""])
            .floor("white", "[0.7, 0.7, 0.7]")
            // Facing +z, its lower edge on the floor.
            .quad(
                "[-0.5, 0, 0]",
                "[1, 0, 0]",
                "[0, 1, 0]",
                "white",
                &["emission = [2, 2, 2]", &format!("samples = {samples}")],
            )
            .text()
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
    assert_agree((&s, &a), (&sb, &b));
}

/// Render space is scale-free: the Cornell box scaled by powers of two from 2^-40 to 2^40
/// (small and large, odd and even exponents), with its camera alike, renders the same bytes
/// as at unit scale (render space's power-of-two scale undoes the factor exactly).
#[test]
fn cornell_box_scaled_by_powers_of_two_renders_the_same_bytes() {
    let small = |s: &mut Settings| (s.width, s.height, s.spp) = (32, 32, 4);
    let bits =
        |im: &RgbImage| -> Vec<u32> { im.pixels.iter().flatten().map(|v| v.to_bits()).collect() };
    let unit = cornell_transformed("pow2-unit", "", 1.0, 0.0);
    let a = bits(&checked_image("pow2-unit", &unit, small));
    for k in [-40, -29, -20, -7, -3, -1, 1, 2, 5, 10, 11, 20, 33, 40] {
        let s = 2f32.powi(k);
        let tag = format!("pow2-{k}");
        let ops = format!("{{ scale = {:e} }}", s as f64);
        let path = cornell_transformed(&tag, &ops, s, 0.0);
        let b = bits(&checked_image(&tag, &path, small));
        let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "{tag}: {differ} of {} values differ", a.len());
    }
}

/// The point lights, a noise bump map and glass under Whitted are scale-free too: a scene of
/// them scaled by 2^k (lengths by 2^k, point-light intensities by 4^k, the noise's world
/// frequency by 2^-k and its bump height by 2^k) renders the same bytes as at k = 0, from
/// 2^-40 to 2^40. Every number is exact in binary, so the files scale exactly.
#[test]
fn lit_bumps_and_glass_scaled_by_powers_of_two_render_the_same_bytes() {
    let small = |s: &mut Settings| (s.width, s.height, s.spp) = (32, 24, 2);
    let bits =
        |im: &RgbImage| -> Vec<u32> { im.pixels.iter().flatten().map(|v| v.to_bits()).collect() };
    let scene = |k: i32| {
        let l = |v: f64| format!("{:?}", v * 2f64.powi(k));
        let v3 = |[x, y, z]: [f64; 3]| format!("[{}, {}, {}]", l(x), l(y), l(z));
        let i3 = |[r, g, b]: [f64; 3]| {
            let a = 4f64.powi(k);
            format!("[{:?}, {:?}, {:?}]", r * a, g * a, b * a)
        };
        let text = scene_file(32, 24, 2, &["integrator = \"whitted\"", "max_depth = 6"])
            .table(
                "[textures.noise]",
                &[
                    "type = \"turbulence\"",
                    &format!("scale = {:?}", 2.0 * 2f64.powi(-k)),
                    "octaves = 4",
                ],
            )
            .material(
                "bumpy",
                "diffuse",
                &[
                    "albedo = [0.75, 0.5, 0.25]",
                    "bump = \"noise\"",
                    &format!("bump_strength = {}", l(0.25)),
                ],
            )
            .dielectric("glass", "1.5")
            .floor("ground", "[0.5, 0.5, 0.5]")
            .sphere(&v3([0.0, 0.75, 0.0]), &l(0.75), "glass")
            .sphere(&v3([1.5, 0.5, -1.0]), &l(0.5), "bumpy")
            .point_light(&v3([-2.0, 3.0, 2.0]), &i3([8.0, 8.0, 8.0]))
            .point_light(&v3([2.0, 2.5, 1.0]), &i3([4.0, 5.0, 6.0]))
            .text();
        let cam = format!(
            "position = {}\nlook_at = {}\nup = [0, 1, 0]\nfov = 40\n",
            v3([0.0, 1.0, 4.0]),
            v3([0.0, 0.75, 0.0])
        );
        let tag = format!("pow2-lit{k}");
        let path = write_scene(&tag, &text, &cam);
        bits(&checked_image(&tag, &path, small))
    };
    let a = scene(0);
    assert!(a.iter().any(|&v| v != 0), "the scene is lit");
    for k in [-40, -13, -2, 3, 17, 40] {
        let b = scene(k);
        let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "2^{k}: {differ} of {} values differ", a.len());
    }
}

/// The Cornell box with every object translated by `offset` and its camera moved alike, the
/// numbers written in full (f64) so that the files carry the fractions f32 would lose.
fn cornell_translated(tag: &str, offset: [f64; 3]) -> std::path::PathBuf {
    let ops = format!(
        "{{ translate = [{:?}, {:?}, {:?}] }}",
        offset[0], offset[1], offset[2]
    );
    let path = cornell_transformed(tag, &ops, 1.0, 0.0);
    let [x, y, z] = offset;
    let cam = format!(
        "position = [{:?}, {:?}, {:?}]\nlook_at = [{x:?}, {y:?}, {z:?}]\nup = [0, 1, 0]\nfov = 39.3077\nfov_axis = \"smaller\"\n",
        x,
        y,
        z + 3.9,
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text.strip_prefix("camera = \"camera.toml\"\n").unwrap();
    write_scene(tag, text, &cam)
}

/// Far from the origin: the Cornell box translated by (1e7, −3e6, 2e7) and by about 1e9 on
/// each axis, with its camera moved alike, renders within noise of the untranslated box. Its
/// points are read and composed with the shift into render space in f64 and rounded once, so
/// f32's spacing there (2 at 2e7, 64 at 1e9) does not move the geometry: the relMSE against
/// the untranslated render at the same seed stays under 1.5× that between two seeds, and the
/// mean brightness agrees within 3× the seed-to-seed difference (or 0.5%).
#[test]
fn cornell_box_far_from_the_origin_renders_within_noise() {
    let seeded = |seed: u64| {
        move |s: &mut Settings| {
            (s.width, s.height, s.spp) = (64, 64, 16);
            s.seed = seed;
        }
    };
    let mean = |im: &RgbImage| {
        im.pixels.iter().flatten().map(|&v| v as f64).sum::<f64>() / im.pixels.len() as f64
    };
    let home = cornell_translated("far-home", [0.0; 3]);
    let a = checked_image("far-home", &home, seeded(0));
    let b = checked_image("far-home", &home, seeded(1));
    let noise = rel_mse(&b, &a);
    assert!(noise > 0.0);
    let mean_noise = (mean(&b) - mean(&a)).abs().max(0.005 * mean(&a) / 3.0);
    for (tag, offset) in [
        ("far-1e7", [1e7, -3e6, 2e7]),
        ("far-1e9", [1.1e9, -0.9e9, 1.3e9]),
    ] {
        let path = cornell_translated(tag, offset);
        let img = checked_image(tag, &path, seeded(0));
        let e = rel_mse(&img, &a);
        assert!(
            e < 1.5 * noise,
            "{tag}: relMSE {e:.3e} against the untranslated render; two seeds differ by {noise:.3e}"
        );
        let (m, m0) = (mean(&img), mean(&a));
        assert!(
            (m - m0).abs() <= 3.0 * mean_noise,
            "{tag}: mean {m:.5} against {m0:.5}; two seeds differ by {mean_noise:.5}"
        );
    }
}
