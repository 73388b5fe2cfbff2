//! Alpha-cut surfaces (`alpha_mode`): a masked quad is invisible below its cutoff and opaque
//! above it, for camera and shadow rays alike; a blended one shows in proportion to its
//! coverage; bad keys are errors at the material's line.
use crate::common;
use common::*;

/// A red quad in front of a green one under a white sky, the red quad's material given
/// `alpha` keys; the mean colour of the image (path tracing, depth 1: what the camera sees).
fn seen_through(alpha: &str, spp: u32) -> [f64; 3] {
    let scene = format!(
        "[environment]\nradiance = [1, 1, 1]\n\
         [materials.red]\ntype = \"diffuse\"\nalbedo = [1, 0, 0]\n{alpha}\n\
         [materials.green]\ntype = \"diffuse\"\nalbedo = [0, 1, 0]\n\
         [[objects]]\ntype = \"quad\"\nmaterial = \"red\"\nemission = [1, 1, 1]\ntransform = [{{ scale = 4 }}, {{ translate = [0, 0, 1] }}]\n\
         [[objects]]\ntype = \"quad\"\nmaterial = \"green\"\nemission = [0, 1, 0]\ntransform = [{{ scale = 4 }}]\n"
    );
    let p = write_scene(
        "alpha",
        &scene,
        &camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 20.0),
    );
    let (_, s, film, _) = render(&p, 2, |s| {
        (s.width, s.height, s.spp, s.max_depth) = (8, 8, spp, 1);
    });
    std::array::from_fn(|c| image_mean(&film, s.spp, c).0)
}

#[test]
fn a_masked_surface_vanishes_below_its_cutoff_and_a_blended_one_shows_in_proportion() {
    // Depth 1: the camera sees emission only; the red quad emits white, the green one green.
    let opaque = seen_through("", 4);
    assert_eq!(opaque, [1.0, 1.0, 1.0]);
    let masked = seen_through("alpha_mode = \"mask\"\nalpha = 0.3", 4);
    assert_eq!(masked, [0.0, 1.0, 0.0]);
    let kept = seen_through("alpha_mode = \"mask\"\nalpha = 0.3\nalpha_cutoff = 0.2", 4);
    assert_eq!(kept, [1.0, 1.0, 1.0]);
    // Blend at coverage 0.25: a quarter of the rays stop at the white quad.
    let spp = 256;
    let blended = seen_through("alpha_mode = \"blend\"\nalpha = 0.25", spp);
    let sigma = (0.25f64 * 0.75 / (64.0 * spp as f64)).sqrt();
    assert!((blended[0] - 0.25).abs() < 5.0 * sigma, "{blended:?}");
    assert_eq!(blended[1], 1.0);
}

#[test]
fn a_masked_occluder_casts_no_shadow() {
    // A point light over a diffuse floor, a quad in between: opaque it darkens the floor's
    // centre, masked away it does not.
    let floor = |alpha: &str| {
        let scene = format!(
            "[materials.white]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n\
             [materials.cut]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n{alpha}\n\
             [[objects]]\ntype = \"quad\"\nmaterial = \"white\"\ntransform = [{{ scale = 2 }}]\n\
             [[objects]]\ntype = \"quad\"\nmaterial = \"cut\"\ntransform = [{{ scale = 0.5 }}, {{ translate = [0, 0, 1] }}]\n\
             [[lights]]\ntype = \"point\"\nposition = [0, 0, 2]\nintensity = [4, 4, 4]\n"
        );
        // Looking up at the floor from below would see the quad's back; look from the side.
        let p = write_scene(
            "alpha-shadow",
            &scene,
            &camera([0.0, -3.0, 4.0], [0.0, 0.0, 0.0], 10.0),
        );
        let (_, s, film, _) = render(&p, 2, |s| {
            (s.width, s.height, s.spp, s.max_depth) = (8, 8, 4, 2);
            s.integrator = distray::scene::desc::IntegratorKind::Whitted;
        });
        image_mean(&film, s.spp, 0).0
    };
    let none = floor("alpha_mode = \"mask\"\nalpha = 0");
    let opaque = floor("");
    assert!(
        opaque < 0.8 * none,
        "the opaque occluder should shade: {opaque} vs {none}"
    );
    // The masked quad neither shows nor shadows: the floor alone, lit directly.
    let floor_only = {
        let scene = "[materials.white]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n\
             [[objects]]\ntype = \"quad\"\nmaterial = \"white\"\ntransform = [{ scale = 2 }]\n\
             [[lights]]\ntype = \"point\"\nposition = [0, 0, 2]\nintensity = [4, 4, 4]\n";
        let p = write_scene(
            "alpha-floor",
            scene,
            &camera([0.0, -3.0, 4.0], [0.0, 0.0, 0.0], 10.0),
        );
        let (_, s, film, _) = render(&p, 2, |s| {
            (s.width, s.height, s.spp, s.max_depth) = (8, 8, 4, 2);
            s.integrator = distray::scene::desc::IntegratorKind::Whitted;
        });
        image_mean(&film, s.spp, 0).0
    };
    assert!(
        (none - floor_only).abs() <= 1e-6 * floor_only,
        "{none} vs {floor_only}"
    );
}

#[test]
fn bad_alpha_keys_are_errors_at_the_material_line() {
    let cam = camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 20.0);
    for (keys, needle) in [
        ("alpha = 0.5", "need `alpha_mode`"),
        ("alpha_mode = \"fade\"", "\"mask\" or \"blend\""),
        (
            "alpha_mode = \"mask\"\nalpha = 2",
            "`alpha` must be in [0, 1]",
        ),
        ("alpha_mode = \"blend\"\nalpha_cutoff = 0.5", "mask"),
        (
            "alpha_mode = \"mask\"\nalpha_map = \"checks\"",
            "must name an image texture",
        ),
    ] {
        let scene = format!(
            "[materials.m]\ntype = \"diffuse\"\n{keys}\n[textures.checks]\ntype = \"checker\"\n\
             [[objects]]\ntype = \"sphere\"\nmaterial = \"m\"\n"
        );
        let e = load_error("alpha-bad", &scene, &cam);
        assert!(
            e.contains("scene.toml:2:") && e.contains(needle),
            "{keys}: {e}"
        );
    }
}
