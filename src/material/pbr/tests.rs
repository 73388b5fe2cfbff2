//! The `pbr` material's tests: exact Lambertian equivalence, the Fresnel of the extensions,
//! the smooth limits, sampling consistency, chi-square fits and the white furnace.
use super::*;
use crate::material::{Diffuse, Material};
use crate::math::chi2::{Binning, Pcg32, chi2_test, sidak};
use crate::math::frame::Frame;

const RED: Rgb = Rgb::new(0.9, 0.3, 0.1);

fn dir(c: f32, phi: f32) -> Vec3 {
    let s = (1.0 - c * c).max(0.0).sqrt();
    Vec3::new(s * phi.cos(), s * phi.sin(), c)
}

/// Outgoing directions: normal, ~46°, ~73°, ~87°, and one on the back side.
fn wos() -> [Vec3; 5] {
    [
        dir(1.0, 0.0),
        dir(0.7, 0.3),
        dir(0.3, 2.0),
        dir(0.05, -1.0),
        -dir(0.6, 0.7),
    ]
}

fn pbr(base: Rgb, metallic: f32, roughness: f32, transmission: f32) -> Material {
    Material::Pbr(Pbr {
        transmission,
        ..Pbr::new(base, metallic, roughness)
    })
}

fn draw(m: &Material, wo: Vec3, n: usize, rng: &mut Pcg32) -> Vec<BsdfSample> {
    (0..n)
        .filter_map(|_| m.sample(wo, rng.next_f32(), rng.next_vec2()))
        .collect()
}

/// `specular = 0`, `metallic = 0`: eval, pdf and every sample are Diffuse's, bit for bit,
/// for any roughness, base colour (black too) and `ior`.
#[test]
fn specular_zero_is_exactly_lambertian() {
    let mut rng = Pcg32::new(41, 1);
    for base in [RED, Rgb::ONE, Rgb::ZERO, Rgb::new(0.5, 0.5, 0.5)] {
        for (r, ior) in [(0.0, 1.5), (0.005, 1.5), (0.3, 2.4), (1.0, 1.0)] {
            let m = Material::Pbr(Pbr {
                specular: 0.0,
                ior,
                ..Pbr::new(base, 0.0, r)
            });
            let d = Material::Diffuse(Diffuse::new(base));
            assert!(!m.is_delta() && m.specular_branches(Vec3::Z).is_empty());
            for _ in 0..20_000 {
                let (wo, wi) = (rng.next_dir(), rng.next_dir());
                assert_eq!(m.eval(wo, wi), d.eval(wo, wi), "{base} {r} {wo} {wi}");
                assert_eq!(m.pdf(wo, wi), d.pdf(wo, wi), "{base} {r} {wo} {wi}");
                let (uc, u) = (rng.next_f32(), rng.next_vec2());
                assert_eq!(m.sample(wo, uc, u), d.sample(wo, uc, u), "{base} {r} {wo}");
            }
            for wo in [Vec3::X, Vec3::Z, -Vec3::Z] {
                for u in [Vec2::ZERO, Vec2::ONE, Vec2::new(1.0, 0.0)] {
                    assert_eq!(m.sample(wo, 1.0, u), d.sample(wo, 1.0, u));
                }
            }
        }
    }
}

/// The default dielectric reflects `F0 = 0.04` at normal incidence (ior 1.5, specular
/// 1); `ior` and `specular_color` scale it, `specular` scales both `F0` and `F90`.
#[test]
fn fresnel_follows_the_extensions() {
    let mirror = |p: Pbr, wo: Vec3| p.specular_branches(wo).as_slice()[0].1;
    let p = Pbr::new(RED, 0.0, 0.0);
    assert!((mirror(p, Vec3::Z) - Rgb::splat(0.04)).abs().max_element() < 1e-7);
    let grazing = dir(1e-3, 0.0);
    assert!(mirror(p, grazing).min_element() > 0.99);
    let half = Pbr { specular: 0.5, ..p };
    assert!(
        (mirror(half, Vec3::Z) - Rgb::splat(0.02))
            .abs()
            .max_element()
            < 1e-7
    );
    assert!(
        (mirror(half, grazing) - Rgb::splat(0.5))
            .abs()
            .max_element()
            < 1e-2
    );
    let f0 = ((2.4f32 - 1.0) / 3.4).powi(2);
    let tinted = Pbr {
        ior: 2.4,
        specular_color: Rgb::new(1.0, 0.5, 100.0),
        ..p
    };
    let got = mirror(tinted, Vec3::Z);
    let want = Rgb::new(f0, 0.5 * f0, 1.0); // min(F0 · colour, 1)
    assert!((got - want).abs().max_element() < 1e-6, "{got}");
    // Metal: F0 = base colour; metallic 0.5 mixes.
    let metal = Pbr::new(RED, 1.0, 0.0);
    assert_eq!(mirror(metal, Vec3::Z), RED);
    let mixed = mirror(Pbr::new(RED, 0.5, 0.0), Vec3::Z);
    assert!((mixed - (RED + Rgb::splat(0.04)) * 0.5).abs().max_element() < 1e-6);
}

/// Metallic 1, roughness 0: exactly a mirror with Schlick's Fresnel, `F0 = base_color`.
#[test]
fn smooth_metal_is_a_schlick_mirror() {
    let m = pbr(RED, 1.0, 0.0, 0.0);
    assert!(m.is_delta());
    let mut rng = Pcg32::new(42, 1);
    for i in 0..2000 {
        let wo = if i < 5 { wos()[i] } else { rng.next_dir() };
        if wo.z == 0.0 {
            continue;
        }
        let s = m.sample(wo, rng.next_f32(), rng.next_vec2()).unwrap();
        assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z));
        let f = fresnel::schlick(RED, wo.z.abs());
        assert!((s.weight - f).abs().max_element() < 1e-6, "{wo}: {s:?}");
        assert!(s.delta && s.pdf == 1.0 && s.eta2 == 1.0);
        assert_eq!(m.eval(wo, s.wi), Rgb::ZERO);
        assert_eq!(m.pdf(wo, s.wi), 0.0);
        assert_eq!(m.specular_branches(wo).as_slice(), &[(s.wi, s.weight)]);
    }
    assert_eq!(m.sample(Vec3::Z, 0.3, Vec2::ZERO).unwrap().weight, RED);
    let w = m.sample(dir(0.01, 0.0), 0.3, Vec2::ZERO).unwrap().weight;
    assert!(w.min_element() > 0.95, "towards white at grazing: {w}");
    assert!(m.sample(Vec3::X, 0.3, Vec2::ZERO).is_none());
    // Any roughness or metallic below 1 is not a pure delta.
    assert!(!pbr(RED, 1.0, 0.2, 0.0).is_delta());
    assert!(!pbr(RED, 0.99, 0.0, 0.0).is_delta());
}

/// Roughness 0, transmission 1: a smooth dielectric with Schlick's Fresnel. Reflection is
/// picked with probability `F`, refraction follows Snell with weight `base / η²`.
#[test]
fn smooth_transmission_is_a_dielectric() {
    let m = pbr(Rgb::new(0.8, 0.9, 1.0), 0.0, 0.0, 1.0);
    assert!(m.is_delta());
    let mut rng = Pcg32::new(43, 1);
    for wo in wos() {
        let f = fresnel::schlick(Rgb::splat(0.04), wo.z.abs()).x;
        let eta = if wo.z > 0.0 { 1.5f32 } else { 1.0 / 1.5 };
        let Some((wt, _)) = refract(wo, 1.5) else {
            continue; // total internal reflection: below
        };
        let b = m.specular_branches(wo);
        assert_eq!(b.len(), 2);
        assert!((b.as_slice()[0].1 - Rgb::splat(f)).abs().max_element() < 1e-6);
        let t = Rgb::new(0.8, 0.9, 1.0) * ((1.0 - f) / (eta * eta));
        assert_eq!(b.as_slice()[1].0, wt);
        assert!((b.as_slice()[1].1 - t).abs().max_element() < 1e-6);
        let n = 100_000;
        let mut reflected = 0;
        for s in draw(&m, wo, n, &mut rng) {
            assert!(s.delta);
            if same_side(s.wi, wo) {
                reflected += 1;
                assert!((s.weight - Rgb::ONE).abs().max_element() < 1e-5);
            } else {
                assert_eq!(s.wi, wt);
                assert!((s.eta2 - eta * eta).abs() < 1e-6);
                let want = Rgb::new(0.8, 0.9, 1.0) / (eta * eta);
                assert!((s.weight - want).abs().max_element() < 1e-5, "{s:?}");
            }
        }
        let freq = reflected as f64 / n as f64;
        let sigma = (f as f64 * (1.0 - f as f64) / n as f64).sqrt();
        assert!(
            (freq - f as f64).abs() < 5.0 * sigma + 1e-4,
            "{wo}: {freq} vs {f}"
        );
    }
    // Beyond the critical angle from inside, the transmitted share is reflected.
    let wo = -dir(0.3, 0.0);
    assert!(refract(wo, 1.5).is_none());
    let b = m.specular_branches(wo);
    assert_eq!(b.len(), 1);
    assert!((b.as_slice()[0].1 - Rgb::ONE).abs().max_element() < 1e-6);
    for s in draw(&m, wo, 1000, &mut rng) {
        assert_eq!(s.wi, reflect(wo));
    }
}

/// Sampled directions: `weight = eval · |cos| / pdf` (eval includes the cosine), the
/// returned pdf is `pdf()`, the direction is unit and on `wo`'s side unless it is a
/// delta refraction.
#[test]
fn sample_weight_is_eval_over_pdf() {
    let mut rng = Pcg32::new(44, 1);
    for (r, metallic, t) in [
        (0.3, 0.0, 0.0),
        (0.3, 1.0, 0.0),
        (0.7, 0.5, 0.0),
        (0.1, 0.0, 0.0),
        (0.05, 0.2, 0.5),
        (0.0, 0.0, 0.0),
        (1.0, 0.0, 1.0),
    ] {
        let m = pbr(RED, metallic, r, t);
        for wo in wos() {
            let (mut rough, mut smooth) = (0, 0);
            for s in draw(&m, wo, 20_000, &mut rng) {
                assert!((s.wi.length() - 1.0).abs() < 1e-4);
                assert!(s.weight.is_finite() && s.weight.min_element() >= 0.0);
                if s.delta {
                    smooth += 1;
                    continue;
                }
                rough += 1;
                assert!(same_side(wo, s.wi) || t > 0.0);
                if !same_side(wo, s.wi) {
                    let eta = if wo.z > 0.0 { 1.5f32 } else { 1.0 / 1.5 };
                    assert!((s.eta2 - eta * eta).abs() < 1e-6);
                }
                assert_eq!(s.pdf, m.pdf(wo, s.wi));
                let ratio = m.eval(wo, s.wi) / s.pdf;
                let err = (ratio - s.weight).abs().max_element();
                assert!(err <= 1e-4 * s.weight.max_element().max(1.0), "{r}: {s:?}");
            }
            let (has_rough, has_smooth) = (r >= 0.01 || t < 1.0, r < 0.01);
            assert_eq!(rough > 0, has_rough, "{r} {metallic} {t} {wo}");
            assert_eq!(smooth > 0, has_smooth, "{r} {metallic} {t} {wo}");
        }
    }
}

/// Pearson chi-square of 200k samples against `pdf` (its non-delta part; delta samples
/// are left out and `pdf` integrates to less than one accordingly), on 20×40
/// (cos θ, φ) cells of the shading frame and 20×20 cells around the mirror direction.
/// All tests together have significance 0.01 (Šidák correction).
#[test]
fn chi_square_goodness_of_fit() {
    let configs = [
        (0.3, 0.0, 0.0),
        (0.3, 1.0, 0.0),
        (0.7, 0.5, 0.0),
        (0.1, 0.0, 0.0),
        (0.4, 0.0, 0.6),
        (0.2, 0.3, 1.0),
    ];
    let alpha = sidak(0.01, 2 * configs.len() * wos().len());
    let mut rng = Pcg32::new(45, 5);
    for (r, metallic, t) in configs {
        // A white base makes the diffuse lobe and the Fresnel weights comparable.
        let m = pbr(Rgb::new(0.9, 0.9, 0.8), metallic, r, t);
        for wo in wos() {
            let n = 200_000;
            let samples: Vec<Vec3> = draw(&m, wo, n, &mut rng)
                .iter()
                .filter(|s| !s.delta)
                .map(|s| s.wi)
                .collect();
            for (name, binning, res) in [
                ("cos", Binning::CosTheta, (20, 40)),
                (
                    "lobe",
                    Binning::Lobe(Frame::from_normal(reflect(wo))),
                    (20, 20),
                ),
            ] {
                if name == "cos" && r * r < 0.04 {
                    continue; // too narrow a lobe for the quadrature of cosine cells
                }
                let c = chi2_test(binning, res, &samples, n, &mut |wi| m.pdf(wo, wi) as f64, 8);
                c.assert_passes(
                    &format!("pbr chi2 r={r} m={metallic} t={t} wo={wo} {name}"),
                    alpha,
                );
            }
        }
    }
}

/// Negative control: the samples of roughness 0.3 fail against the pdf of 0.33.
#[test]
fn chi_square_rejects_a_mismatched_pdf() {
    let (a, b) = (pbr(RED, 0.7, 0.3, 0.0), pbr(RED, 0.7, 0.33, 0.0));
    let wo = wos()[1];
    let mut rng = Pcg32::new(46, 5);
    let n = 200_000;
    let samples: Vec<Vec3> = draw(&a, wo, n, &mut rng).iter().map(|s| s.wi).collect();
    let binning = Binning::Lobe(Frame::from_normal(reflect(wo)));
    let c = chi2_test(
        binning,
        (20, 20),
        &samples,
        n,
        &mut |wi| b.pdf(wo, wi) as f64,
        8,
    );
    println!("pbr negative control: {c:?}");
    assert!(c.p_value < 1e-6);
}

/// White furnace: with a white base the directional albedo `E[weight · η²]` (η² undoes
/// the radiance scaling of refraction, leaving the power) is at most one plus noise, at
/// every wo, roughness, metallic, transmission and specular; a smooth white dielectric
/// conserves energy exactly, a smooth white metal too.
#[test]
fn white_furnace() {
    let mut rng = Pcg32::new(47, 5);
    let n = 100_000;
    for r in [0.0, 0.05, 0.3, 0.6, 1.0] {
        for metallic in [0.0, 0.5, 1.0] {
            for (t, specular) in [(0.0, 1.0), (0.0, 0.5), (0.5, 1.0), (1.0, 1.0)] {
                let m = Material::Pbr(Pbr {
                    transmission: t,
                    specular,
                    ..Pbr::new(Rgb::ONE, metallic, r)
                });
                for wo in wos().into_iter().chain([dir(0.01, 0.5), dir(0.15, 1.0)]) {
                    let e: Vec<f64> = (0..n)
                        .map(|_| {
                            m.sample(wo, rng.next_f32(), rng.next_vec2())
                                .map_or(0.0, |s| (s.weight.max_element() * s.eta2) as f64)
                        })
                        .collect();
                    let mean = e.iter().sum::<f64>() / n as f64;
                    let var = e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
                    let sigma = (var / n as f64).sqrt();
                    println!(
                        "pbr furnace r={r} m={metallic} t={t} s={specular} wo.z={:+.3}: {mean:.5} ± {sigma:.5}",
                        wo.z
                    );
                    assert!(
                        mean <= 1.0 + 5.0 * sigma + 1e-4,
                        "r {r} m {metallic} t {t} {wo}: {mean}"
                    );
                    if r == 0.0 && specular == 1.0 && (metallic == 1.0 || t == 1.0) {
                        let tir = wo.z < 0.0 && refract(wo, 1.5).is_none();
                        assert!(
                            metallic == 1.0 || tir || (mean - 1.0).abs() < 1e-4,
                            "{mean}"
                        );
                    }
                }
            }
        }
    }
}

/// Two-sided: the back side is the z-mirror image of the front, draw for draw (without
/// transmission, which reads the side).
#[test]
fn two_sided() {
    let m = pbr(RED, 0.3, 0.4, 0.0);
    let mut rng = Pcg32::new(48, 5);
    for _ in 0..2000 {
        let (wo, wi) = (rng.next_dir(), rng.next_dir());
        assert_eq!(m.eval(wo, wi), m.eval(flip_z(wo), flip_z(wi)));
        assert_eq!(m.pdf(wo, wi), m.pdf(flip_z(wo), flip_z(wi)));
        let (uc, u) = (rng.next_f32(), rng.next_vec2());
        let (a, b) = (m.sample(wo, uc, u), m.sample(flip_z(wo), uc, u));
        assert_eq!(a.map(|s| flip_z(s.wi)), b.map(|s| s.wi));
        assert_eq!(a.map(|s| (s.weight, s.pdf)), b.map(|s| (s.weight, s.pdf)));
    }
    let wo = dir(0.6, 0.2);
    assert_eq!(m.eval(wo, -wo), Rgb::ZERO);
    assert_eq!(m.pdf(wo, flip_z(wo)), 0.0);
    assert!(m.sample(Vec3::X, 0.5, Vec2::splat(0.5)).is_none());
    assert_eq!(m.eval(Vec3::X, Vec3::Z), Rgb::ZERO);
}

/// The texture hooks: `with_color` replaces the base colour, `with_metallic_roughness`
/// multiplies roughness (G) and metallic (B); other materials ignore the latter.
#[test]
fn texture_hooks() {
    let m = Material::Pbr(Pbr::new(RED, 0.8, 0.5));
    let Material::Pbr(p) = m.with_color(Rgb::ONE).with_metallic_roughness(0.5, 0.25) else {
        panic!("still pbr");
    };
    assert_eq!(p.base_color, Rgb::ONE);
    assert_eq!((p.roughness, p.metallic), (0.25, 0.2));
    let d = Material::Diffuse(Diffuse::new(RED));
    assert_eq!(d.with_metallic_roughness(0.5, 0.5), d);
}

/// Rough transmission narrows to the smooth refraction as roughness falls: the transmitted
/// samples of roughness 0.1 (α = 0.01) mostly lie within 2.6° of Snell's direction, and
/// their power `E[weight η²]` is the transmitted share, less the little lost to shadowing.
#[test]
fn rough_transmission_tends_to_the_refraction() {
    let m = pbr(Rgb::ONE, 0.0, 0.1, 1.0);
    let mut rng = Pcg32::new(49, 5);
    for wo in [dir(1.0, 0.0), dir(0.7, 0.3), -dir(0.9, 1.0)] {
        let (wt, _) = refract(wo, 1.5).unwrap();
        let n = 20_000;
        let (mut power, mut near, mut through) = (0.0f64, 0usize, 0usize);
        for s in draw(&m, wo, n, &mut rng) {
            if !same_side(s.wi, wo) {
                through += 1;
                near += usize::from(s.wi.dot(wt) > 0.999);
                power += (s.weight.x * s.eta2) as f64;
            }
        }
        let share = 1.0 - fresnel::schlick(Rgb::splat(0.04), wo.z.abs()).x as f64;
        let power = power / n as f64;
        let near = near as f64 / through as f64;
        assert!(
            near > 0.9,
            "{wo}: {near} of the samples near Snell's direction"
        );
        assert!(
            power <= share + 1e-3 && power > share - 0.03,
            "{wo}: {power} vs {share}"
        );
    }
}
