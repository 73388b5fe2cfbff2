//! Spot and directional lights (glTF's `KHR_lights_punctual`) against their closed forms on
//! a diffuse plane, with both integrators; their shadows; their TOML keys; and their scale
//! freedom (a scene scaled by a power of two renders the same bytes).
//!
//! Direct light from a delta light is noise-free for Whitted and, with one light and
//! max_depth 2, for the path tracer, so each probe is compared with its formula to 1e-4.
use crate::common;
use common::*;
use distray::image::RgbImage;
use distray::render::Settings;
use distray::scene::desc::IntegratorKind;
use glam::DVec3;
use std::f64::consts::PI;

const ALBEDO: [f64; 3] = [0.5, 0.6, 0.7];

/// The scene: a diffuse plane y = 0 under the `lights` tables (and `extra` objects).
fn plane_under(lights: &str, extra: &str) -> String {
    scene_file(2, 2, 4, &["max_depth = 2"])
        .diffuse("ground", &format!("{ALBEDO:?}"))
        .plane("[0, 1, 0]", "ground")
        .raw(extra)
        .raw(lights)
        .text()
}

/// The radiance of the plane at `target` as rendered by `integrator`: a 2×2 image seen from
/// just above it through a 0.01° field of view, over which the radiance does not change.
fn radiance_at(scene: &str, target: DVec3, integrator: IntegratorKind) -> [f64; 3] {
    let eye = target + DVec3::new(0.2, 1.0, 0.1);
    let cam = format!(
        "position = {:?}\nlook_at = {:?}\nup = [0, 1, 0]\nfov = 0.01\n",
        eye.to_array(),
        target.to_array()
    );
    let path = write_scene("punctual", scene, &cam);
    let (_, s, film, stats) = render(&path, 1, |s| {
        s.integrator = integrator;
    });
    assert_eq!(stats.dist.nan_samples, 0);
    let img = film.image(s.spp).unwrap();
    let mut m = [0.0; 3];
    for p in &img.pixels {
        for c in 0..3 {
            m[c] += p[c] as f64 / img.pixels.len() as f64;
        }
    }
    m
}

fn assert_close(got: [f64; 3], want: [f64; 3], what: &str) {
    for c in 0..3 {
        let tol = 1e-4 * want[c].abs() + 1e-7;
        assert!(
            (got[c] - want[c]).abs() <= tol,
            "{what}: channel {c}: {got:?}, want {want:?}"
        );
    }
}

#[test]
fn a_spot_is_a_point_light_inside_its_inner_cone_dark_beyond_its_outer_and_t_squared_between() {
    let pos = DVec3::new(0.1, 2.0, -0.2);
    let aim = DVec3::new(0.5, 0.0, 0.2);
    let intensity = [4.0, 2.0, 1.0];
    let (inner, outer) = (20.0f64, 40.0f64);
    let lights = format!(
        "[[lights]]\ntype = \"spot\"\nposition = {:?}\nlook_at = {:?}\nintensity = {intensity:?}\ninner_cone = {inner}\nouter_cone = {outer}\n",
        pos.to_array(),
        aim.to_array()
    );
    let scene = plane_under(&lights, "");
    let axis = (aim - pos).normalize();
    let (ci, co) = (inner.to_radians().cos(), outer.to_radians().cos());
    let mut regions = [0; 3];
    for (x, z) in [
        (0.5, 0.2),
        (0.9, 0.0),
        (0.2, 0.6),
        (1.3, 0.4),
        (-0.3, 0.9),
        (1.8, 0.2),
        (-0.8, -0.6),
        (2.6, 0.2),
        (-1.5, -1.0),
    ] {
        let p = DVec3::new(x, 0.0, z);
        let l = pos - p;
        let r2 = l.length_squared();
        let cos_incidence = l.y / r2.sqrt();
        let cd = axis.dot(-l.normalize());
        // The extension's falloff, written out: t = (cd − cos outer) / (cos inner − cos outer).
        let t = ((cd - co) / (ci - co)).clamp(0.0, 1.0);
        regions[if cd >= ci {
            0
        } else if cd > co {
            1
        } else {
            2
        }] += 1;
        let want = [0, 1, 2].map(|c| ALBEDO[c] / PI * intensity[c] * t * t * cos_incidence / r2);
        for integrator in [IntegratorKind::Whitted, IntegratorKind::Path] {
            let got = radiance_at(&scene, p, integrator);
            assert_close(
                got,
                want,
                &format!("{integrator:?} at ({x}, {z}), cos {cd:.4}"),
            );
            if cd <= co {
                assert_eq!(got, [0.0; 3], "beyond the outer cone");
            }
        }
    }
    assert!(
        regions.iter().all(|&n| n >= 2),
        "probes in each region: {regions:?}"
    );
}

#[test]
fn a_directional_light_gives_albedo_over_pi_times_irradiance_times_cosine() {
    let dir = DVec3::new(0.3, -1.0, 0.2);
    let e = [2.0, 3.0, 4.0];
    let lights = format!(
        "[[lights]]\ntype = \"directional\"\ndirection = {:?}\nirradiance = {e:?}\n",
        dir.to_array()
    );
    let cos = -dir.normalize().y;
    let want = [0, 1, 2].map(|c| ALBEDO[c] / PI * e[c] * cos);
    let scene = plane_under(&lights, "");
    for integrator in [IntegratorKind::Whitted, IntegratorKind::Path] {
        for (x, z) in [(0.0, 0.0), (3.0, -2.0), (-40.0, 25.0)] {
            let got = radiance_at(&scene, DVec3::new(x, 0.0, z), integrator);
            assert_close(got, want, &format!("{integrator:?} at ({x}, {z})"));
        }
    }
}

#[test]
fn a_directional_light_is_shadowed_from_infinitely_far() {
    // A small sphere 60 units up the light's path shadows the origin, and nothing else.
    let dir = DVec3::new(0.3, -1.0, 0.2).normalize();
    let c = -dir * 60.0;
    let lights = format!(
        "[[lights]]\ntype = \"directional\"\ndirection = {:?}\nirradiance = [1, 1, 1]\n",
        dir.to_array()
    );
    let blocker = format!(
        "[[objects]]\ntype = \"sphere\"\ncenter = {:?}\nradius = 0.5\nmaterial = \"ground\"\n",
        c.to_array()
    );
    let scene = plane_under(&lights, &blocker);
    for integrator in [IntegratorKind::Whitted, IntegratorKind::Path] {
        assert_eq!(radiance_at(&scene, DVec3::ZERO, integrator), [0.0; 3]);
        let lit = radiance_at(&scene, DVec3::new(2.0, 0.0, 0.0), integrator);
        let want = ALBEDO.map(|a| a / PI * -dir.y);
        assert_close(lit, want, &format!("{integrator:?}"));
    }
}

#[test]
fn light_keys_that_do_not_apply_or_are_missing_are_errors_at_the_table() {
    let cam = camera([0.0, 1.0, 5.0], [0.0, 0.0, 0.0], 40.0);
    // Line 1 is the `camera = ...` line that write_scene puts first.
    for (lights, needles) in [
        (
            "[[lights]]\ntype = \"spot\"\nposition = [0, 2, 0]\ndirection = [0, -1, 0]\nintensity = [1, 1, 1]\nirradiance = [1, 1, 1]\n",
            &["scene.toml:2:", "spot", "`irradiance`"][..],
        ),
        (
            "[[lights]]\ntype = \"directional\"\ndirection = [0, -1, 0]\nirradiance = [1, 1, 1]\nposition = [0, 1, 0]\n",
            &["scene.toml:2:", "directional", "`position`"],
        ),
        (
            "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = [1, 1, 1]\nouter_cone = 30\n",
            &["scene.toml:2:", "point", "`outer_cone`"],
        ),
        (
            "[[lights]]\ntype = \"directional\"\ndirection = [0, -1, 0]\n",
            &["scene.toml:2:", "`irradiance`"],
        ),
        (
            "[[lights]]\ntype = \"spot\"\nposition = [0, 2, 0]\nintensity = [1, 1, 1]\n",
            &["scene.toml:2:", "`direction` or `look_at`"],
        ),
        (
            "[[lights]]\ntype = \"spot\"\nposition = [0, 2, 0]\ndirection = [0, -1, 0]\nlook_at = [0, 0, 0]\nintensity = [1, 1, 1]\n",
            &["scene.toml:2:", "not both"],
        ),
        (
            "[[lights]]\ntype = \"spot\"\nposition = [0, 2, 0]\ndirection = [0, -1, 0]\nintensity = [1, 1, 1]\ninner_cone = 50\n",
            &["scene.toml:2:", "inner_cone < outer_cone"],
        ),
        (
            "[[lights]]\ntype = \"spot\"\nposition = [0, 2, 0]\ndirection = [0, -1, 0]\nintensity = [1, 1, 1]\nouter_cone = 95\n",
            &["scene.toml:2:", "90 degrees"],
        ),
        (
            "[[lights]]\ntype = \"directional\"\ndirection = [0, 0, 0]\nirradiance = [1, 1, 1]\n",
            &["scene.toml:2:", "non-zero direction"],
        ),
    ] {
        let msg = load_error("lightkeys", lights, &cam);
        assert!(
            needles.iter().all(|n| msg.contains(n)),
            "{needles:?}: {msg}"
        );
    }
}

/// The spot, directional and point lights, glass and a diffuse floor, with a pinhole, a
/// thin-lens or an orthographic camera, scaled by 2^k (lengths by 2^k, point and spot
/// intensities by 4^k, the directional irradiance unchanged: it has no distance falloff)
/// render the same bytes as at k = 0, from 2^-40 to 2^40, with both integrators.
#[test]
fn punctual_lights_and_cameras_scaled_by_powers_of_two_render_the_same_bytes() {
    let bits =
        |im: &RgbImage| -> Vec<u32> { im.pixels.iter().flatten().map(|v| v.to_bits()).collect() };
    let image = |k: i32, integrator: &str, camera: &str| {
        let l = |v: f64| format!("{:?}", v * 2f64.powi(k));
        let v3 = |[x, y, z]: [f64; 3]| format!("[{}, {}, {}]", l(x), l(y), l(z));
        let i3 = |[r, g, b]: [f64; 3]| {
            let a = 4f64.powi(k);
            format!("[{:?}, {:?}, {:?}]", r * a, g * a, b * a)
        };
        let text = scene_file(
            24,
            16,
            4,
            &[&format!("integrator = \"{integrator}\""), "max_depth = 4"],
        )
        .diffuse("warm", "[0.75, 0.5, 0.25]")
        .dielectric("glass", "1.5")
        .floor("ground", "[0.5, 0.5, 0.5]")
        .sphere(&v3([0.0, 0.75, 0.0]), &l(0.75), "glass")
        .sphere(&v3([1.5, 0.5, -1.0]), &l(0.5), "warm")
        .point_light(&v3([2.0, 2.5, 1.0]), &i3([1.0, 1.5, 2.0]))
        .table(
            "[[lights]]",
            &[
                "type = \"spot\"",
                &format!("position = {}", v3([-2.0, 3.0, 2.0])),
                &format!("look_at = {}", v3([0.5, 0.0, -0.5])),
                &format!("intensity = {}", i3([8.0, 8.0, 6.0])),
                "inner_cone = 15",
                "outer_cone = 35",
            ],
        )
        .table(
            "[[lights]]",
            &[
                "type = \"directional\"",
                "direction = [-0.5, -1, -0.25]",
                "irradiance = [0.5, 0.6, 0.8]",
            ],
        )
        .text();
        let lens = match camera {
            "thin_lens" => format!(
                "aperture_radius = {}\nfocus_distance = {}\nfov = 40\n",
                l(0.125),
                l(3.0)
            ),
            "orthographic" => format!("type = \"orthographic\"\nxmag = {}\n", l(2.5)),
            _ => "fov = 40\n".to_string(),
        };
        let cam = format!(
            "position = {}\nlook_at = {}\nup = [0, 1, 0]\n{lens}",
            v3([0.0, 1.5, 4.0]),
            v3([0.0, 0.5, 0.0])
        );
        let tag = format!("pow2-punctual{k}");
        let path = write_scene(&tag, &text, &cam);
        let (_, s, film, stats) = render(&path, 2, |_: &mut Settings| {});
        assert_eq!(stats.dist.nan_samples, 0, "{tag}");
        bits(&film.image(s.spp).unwrap())
    };
    for integrator in ["whitted", "path"] {
        for camera in ["pinhole", "thin_lens", "orthographic"] {
            let a = image(0, integrator, camera);
            assert!(
                a.iter().filter(|&&v| v != 0).count() > a.len() / 2,
                "{integrator} {camera}: the scene is lit"
            );
            for k in [-40, -13, 3, 40] {
                let b = image(k, integrator, camera);
                let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
                assert_eq!(
                    differ,
                    0,
                    "{integrator} {camera} 2^{k}: {differ} of {} differ",
                    a.len()
                );
            }
        }
    }
}
