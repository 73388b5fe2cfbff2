//! The extreme-case suite (first cases): each asserts a finite image, zero discarded
//! samples, and the right answer where one is known.
mod common;
use common::*;

/// Renders `scene` (with the camera) and checks what every case needs: no NaN or infinite
/// sample discarded and every pixel finite. Returns the image.
fn finite_render(tag: &str, scene: &str, cam: &str) -> Vec<[f32; 3]> {
    let path = write_scene(tag, scene, cam);
    let (_, s, film, stats) = render(&path, 2, |_| {});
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
    image.pixels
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
