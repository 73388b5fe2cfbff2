//! `metal`: a conductor, two-sided. Rough metals are an isotropic GGX
//! (Trowbridge–Reitz) microfacet BRDF (Walter et al. 2007)
//!
//! `f(wo, wi) = D(wm) G2(wo, wi) F(wo·wm) / (4 cos θo cos θi)`, `wm = normalize(wo + wi)`,
//!
//! with the **height-correlated** Smith masking-shadowing `G2` (Heitz 2014; as pbrt-v4)
//! and Schlick's Fresnel with `F0 = reflectance`. Directions are drawn from the
//! distribution of visible normals (Heitz 2018, with Dupuy & Benyoub's 2023 spherical
//! caps), so `pdf = D_wo(wm) / (4 |wo·wm|)` and the weight is `F G2 / G1(wo)`;
//! reflections that end below the horizon are lost (the sampler returns `None`, so
//! `pdf` integrates to less than one over the sphere).
//!
//! Parameters: `reflectance` (linear RGB F0 in `[0, 1]`) and `roughness`, the GGX
//! `alpha` (as Mitsuba's `alpha`, *not* squared), clamped to at most 1. A roughness
//! below [`Ggx::MIN_ALPHA`] (1e-4), including 0, makes a smooth metal: a delta mirror
//! weighted by Schlick's Fresnel at `|cos θo|`.
//!
//! ```toml
//! [materials.gold]
//! type = "metal"
//! reflectance = [1.0, 0.78, 0.34]
//! roughness = 0.2
//! ```
use super::microfacet::Ggx;
use super::{Branches, BsdfSample, fresnel, reflect};
use crate::math::Rgb;
use glam::{Vec2, Vec3};

/// A GGX conductor with Schlick Fresnel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metal {
    pub reflectance: Rgb,
    pub roughness: f32,
}

/// Mirrors a direction through the surface plane.
#[inline]
fn flip_z(w: Vec3) -> Vec3 {
    Vec3::new(w.x, w.y, -w.z)
}

/// `f|cos θi|`, its sampling density and their ratio, for one pair of directions.
struct Lobe {
    value: Rgb,
    pdf: f32,
    weight: Rgb,
}

impl Metal {
    pub fn new(reflectance: Rgb, roughness: f32) -> Self {
        Metal {
            reflectance,
            roughness,
        }
    }

    /// The GGX distribution, or `None` when the metal is smooth (a delta mirror).
    #[inline]
    pub fn distribution(&self) -> Option<Ggx> {
        (self.roughness >= Ggx::MIN_ALPHA).then(|| Ggx::new(self.roughness))
    }

    pub fn is_delta(&self) -> bool {
        self.distribution().is_none()
    }

    /// Evaluates the rough lobe for strictly same-side directions (`None` otherwise).
    ///
    /// With `R(w) = sqrt(cos² + α² sin²)` (see [`Ggx::smith_root`]) the height-correlated
    /// terms simplify to `f|cos θi| = D F ci / (2 (ci Ro + co Ri))`,
    /// `pdf = D / (2 (co + Ro))` and `weight = F ci (co + Ro) / (ci Ro + co Ri)`, all with
    /// positive denominators for `co, ci > 0`; the weight is computed in closed form.
    fn lobe(&self, ggx: &Ggx, wo: Vec3, wi: Vec3) -> Option<Lobe> {
        // Two-sided: mirror both into the upper hemisphere when wo is below.
        let (wo, wi) = if wo.z < 0.0 {
            (flip_z(wo), flip_z(wi))
        } else {
            (wo, wi)
        };
        let r = ggx.reflection(wo, wi)?;
        let f = fresnel::schlick(self.reflectance, wo.dot(r.wm));
        let value = f * r.value;
        let pdf = r.pdf;
        let weight = f * r.weight;
        (pdf > 0.0 && pdf.is_finite() && value.is_finite() && weight.is_finite()).then_some(Lobe {
            value,
            pdf,
            weight,
        })
    }

    /// `f(wo, wi) |cos θi|`; zero for smooth metals and for `wi` on the other side.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        self.distribution()
            .and_then(|g| self.lobe(&g, wo, wi))
            .map_or(Rgb::ZERO, |l| l.value)
    }

    /// `D_wo(wm) / (4 |wo·wm|)`; zero for smooth metals and for `wi` on the other side.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.distribution()
            .and_then(|g| self.lobe(&g, wo, wi))
            .map_or(0.0, |l| l.pdf)
    }

    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let Some(ggx) = self.distribution() else {
            return Some(BsdfSample {
                wi: reflect(wo),
                weight: fresnel::schlick(self.reflectance, wo.z.abs()),
                pdf: 1.0,
                delta: true,
                eta2: 1.0,
            });
        };
        let flip = wo.z < 0.0;
        let wo_up = if flip { flip_z(wo) } else { wo };
        // None when reflected below the horizon: such a sample carries no energy.
        let wi_up = ggx.sample_reflection(wo_up, u)?;
        let wi = if flip { flip_z(wi_up) } else { wi_up };
        let l = self.lobe(&ggx, wo, wi)?;
        Some(BsdfSample {
            wi,
            weight: l.weight,
            pdf: l.pdf,
            delta: false,
            eta2: 1.0,
        })
    }

    /// Smooth metals: the mirror direction weighted by Schlick's Fresnel. Rough: none.
    pub fn specular_branches(&self, wo: Vec3) -> Branches {
        let mut b = Branches::new();
        if self.is_delta() && wo.z != 0.0 {
            b.push(reflect(wo), fresnel::schlick(self.reflectance, wo.z.abs()));
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{Material, same_side};
    use crate::math::chi2::{Binning, Pcg32, chi2_test, integrate_cells, sidak};
    use crate::math::frame::Frame;

    const ROUGHNESS: [f32; 3] = [0.05, 0.3, 1.0];

    /// Outgoing directions: normal, ~46°, ~73°, ~87°, and one on the back side.
    fn wos() -> [Vec3; 5] {
        let d = |c: f32, phi: f32| {
            let s = (1.0 - c * c).sqrt();
            Vec3::new(s * phi.cos(), s * phi.sin(), c)
        };
        [
            d(1.0, 0.0),
            d(0.7, 0.3),
            d(0.3, 2.0),
            d(0.05, -1.0),
            -d(0.6, 0.7),
        ]
    }

    fn metal(reflectance: Rgb, r: f32) -> Material {
        Material::Metal(Metal::new(reflectance, r))
    }

    fn gold(r: f32) -> Material {
        metal(Rgb::new(1.0, 0.78, 0.34), r)
    }

    /// `∫ f dω` over the sphere on 20×40 (cos θ, φ) cells with 32×32 nodes each; the
    /// horizon is a cell edge so the jump of `pdf` / `eval` there costs no accuracy.
    fn integrate(f: &mut dyn FnMut(Vec3) -> f64) -> f64 {
        integrate_cells(Binning::CosTheta, (20, 40), 8, f)
    }

    /// The frame around the mirror direction, where glossy lobes peak.
    fn lobe_frame(wo: Vec3) -> Frame {
        Frame::from_normal(reflect(wo))
    }

    fn draw(m: &Material, wo: Vec3, n: usize, rng: &mut Pcg32) -> Vec<BsdfSample> {
        (0..n)
            .filter_map(|_| m.sample(wo, rng.next_f32(), rng.next_vec2()))
            .collect()
    }

    /// (1) `∫ pdf dω` over the sphere equals `1 −` the fraction of samples lost below
    /// the horizon (measured by sampling), and never exceeds one. At normal incidence
    /// the VNDF is `D cos θm`, whose CDF is `tan²θm / (α² + tan²θm)`, and `wi` is below
    /// the horizon iff `θm > 45°`: so `∫ pdf = 1 / (1 + α²)` exactly.
    #[test]
    fn pdf_integrates_to_one_minus_lost_mass() {
        let mut rng = Pcg32::new(21, 1);
        for r in ROUGHNESS {
            let m = gold(r);
            for wo in wos() {
                let total = integrate(&mut |wi| m.pdf(wo, wi) as f64);
                let n = 200_000;
                let kept = draw(&m, wo, n, &mut rng).len() as f64 / n as f64;
                let sigma = (kept * (1.0 - kept) / n as f64).sqrt();
                println!(
                    "metal r={r} wo.z={:+.3}: ∫pdf {total:.5}, kept {kept:.5}",
                    wo.z
                );
                assert!(total <= 1.0 + 1e-4, "r {r} wo {wo}: ∫pdf = {total}");
                assert!(
                    (total - kept).abs() < 5.0 * sigma + 1e-4,
                    "r {r} wo {wo}: ∫pdf = {total}, kept fraction {kept}"
                );
                if wo == Vec3::Z {
                    let exact = 1.0 / (1.0 + (r as f64).powi(2));
                    assert!((total - exact).abs() < 1e-4, "r {r}: {total} vs {exact}");
                }
                if r <= 0.05 && wo.z.abs() > 0.5 {
                    assert!(total > 0.99, "r {r} wo {wo}: little should be lost");
                }
            }
        }
    }

    /// (2) Sampled directions: weight = eval / pdf, the returned pdf equals `pdf()`, the
    /// direction is on `wo`'s side and unit.
    #[test]
    fn sample_is_consistent_with_eval_and_pdf() {
        let mut rng = Pcg32::new(22, 1);
        for r in ROUGHNESS.into_iter().chain([1e-4, 0.01]) {
            let m = gold(r);
            for wo in wos() {
                for s in draw(&m, wo, 20_000, &mut rng) {
                    assert!(!s.delta);
                    assert!(same_side(wo, s.wi) && (s.wi.length() - 1.0).abs() < 1e-4);
                    let pdf = m.pdf(wo, s.wi);
                    assert_eq!(s.pdf, pdf);
                    let ratio = m.eval(wo, s.wi) / pdf;
                    let err = (ratio - s.weight).abs().max_element();
                    assert!(
                        err <= 1e-4 * s.weight.max_element().max(1.0),
                        "r {r}: {s:?}"
                    );
                    // F G2 / G1 <= F <= 1 for reflectance <= 1.
                    assert!(s.weight.max_element() <= 1.0 + 1e-5);
                }
            }
        }
    }

    /// (3) Pearson chi-square of 200k samples against `pdf`, twice per configuration:
    /// on 20×40 (cos θ, φ) cells of the shading frame and on 20×20 cells around the
    /// mirror direction (finer near the peak, which matters for narrow lobes). All 30
    /// tests together have significance 0.01 (Šidák correction).
    #[test]
    fn chi_square_goodness_of_fit() {
        let configs: Vec<(f32, Vec3)> = ROUGHNESS
            .iter()
            .flat_map(|&r| wos().into_iter().map(move |wo| (r, wo)))
            .collect();
        let alpha = sidak(0.01, 2 * configs.len());
        let mut rng = Pcg32::new(23, 5);
        for (r, wo) in configs {
            let m = gold(r);
            let n = 200_000;
            let samples: Vec<Vec3> = draw(&m, wo, n, &mut rng).iter().map(|s| s.wi).collect();
            for (name, binning, res) in [
                ("cos", Binning::CosTheta, (20, 40)),
                ("lobe", Binning::Lobe(lobe_frame(wo)), (20, 20)),
            ] {
                let t = chi2_test(binning, res, &samples, n, &mut |wi| m.pdf(wo, wi) as f64, 8);
                t.assert_passes(&format!("metal chi2 r={r} wo={wo} {name}"), alpha);
            }
        }
    }

    /// Negative control: samples of alpha = 0.3 against the pdf of alpha = 0.33 fail.
    #[test]
    fn chi_square_rejects_a_mismatched_pdf() {
        let (a, b) = (gold(0.3), gold(0.33));
        let wo = wos()[1];
        let mut rng = Pcg32::new(24, 5);
        let n = 200_000;
        let samples: Vec<Vec3> = draw(&a, wo, n, &mut rng).iter().map(|s| s.wi).collect();
        let binning = Binning::Lobe(lobe_frame(wo));
        let t = chi2_test(
            binning,
            (20, 20),
            &samples,
            n,
            &mut |wi| b.pdf(wo, wi) as f64,
            8,
        );
        println!("metal negative control: {t:?}");
        assert!(t.p_value < 1e-6);
    }

    /// (4) Reciprocity: `eval(wo, wi)/|cos θi| == eval(wi, wo)/|cos θo|`.
    #[test]
    fn reciprocity() {
        let mut rng = Pcg32::new(25, 5);
        for r in ROUGHNESS.into_iter().chain([1e-3]) {
            let m = gold(r);
            for _ in 0..20_000 {
                let wo = rng.next_dir();
                let mut wi = rng.next_dir();
                if wi.z * wo.z < 0.0 {
                    wi.z = -wi.z;
                }
                if wo.z.abs() < 1e-2 || wi.z.abs() < 1e-2 {
                    continue;
                }
                let a = m.eval(wo, wi) / wi.z.abs();
                let b = m.eval(wi, wo) / wo.z.abs();
                let scale = a.max_element().max(b.max_element()).max(1e-30);
                assert!(
                    (a - b).abs().max_element() <= 1e-4 * scale,
                    "{wo} {wi}: {a} {b}"
                );
                assert!(a.max_element() > 0.0 || r < 0.01);
            }
        }
    }

    /// (5) White furnace: with reflectance 1 the directional albedo `∫ f |cos θi| dω` is
    /// at most one (single scattering loses energy, never gains), close to one for low
    /// roughness, and equal to the Monte Carlo estimate `E[weight]` of the sampler. Away
    /// from grazing it decreases with roughness (at grazing incidence a smooth surface
    /// shadows more, so the order can flip). At normal incidence with alpha = 1,
    /// `D = 1/π` and `G2 = 1/(1 + Λ(wi))` give `∫ = 2 ∫_0^{π/4} cos 2θ tan θ dθ = 1 − ln 2`.
    #[test]
    fn white_furnace() {
        let mut rng = Pcg32::new(26, 5);
        for wo in wos() {
            let mut last = f64::INFINITY;
            for r in ROUGHNESS {
                let m = metal(Rgb::ONE, r);
                let albedo = integrate(&mut |wi| m.eval(wo, wi).x as f64);
                let n = 200_000;
                let mc: f64 = draw(&m, wo, n, &mut rng)
                    .iter()
                    .map(|s| s.weight.x as f64)
                    .sum::<f64>()
                    / n as f64;
                println!(
                    "metal furnace r={r} wo.z={:+.3}: {albedo:.5} (MC {mc:.5})",
                    wo.z
                );
                assert!(albedo <= 1.0 + 1e-4, "r {r} wo {wo}: albedo {albedo}");
                assert!(
                    (albedo - mc).abs() < 3e-3,
                    "r {r} wo {wo}: {albedo} vs MC {mc}"
                );
                if wo.z.abs() >= 0.3 {
                    assert!(albedo < last, "r {r} wo {wo}: rougher must lose more");
                }
                last = albedo;
                if r == 1.0 && wo == Vec3::Z {
                    let exact = 1.0 - std::f64::consts::LN_2;
                    assert!((albedo - exact).abs() < 1e-4, "{albedo} vs 1 − ln 2");
                }
                if r <= 0.05 && wo.z.abs() > 0.2 {
                    assert!(albedo > 0.98, "r {r} wo {wo}: albedo {albedo}");
                }
            }
        }
    }

    #[test]
    fn smooth_metal_is_a_fresnel_mirror() {
        for r in [0.0f32, 5e-5, -1.0, f32::NAN] {
            let m = gold(r);
            assert!(m.is_delta(), "roughness {r}");
            for wo in wos() {
                let s = m.sample(wo, 0.5, Vec2::new(0.3, 0.7)).unwrap();
                assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z));
                let f = fresnel::schlick(Rgb::new(1.0, 0.78, 0.34), wo.z.abs());
                assert_eq!(s.weight, f);
                assert!(s.delta && s.pdf == 1.0);
                assert_eq!(m.eval(wo, s.wi), Rgb::ZERO);
                assert_eq!(m.pdf(wo, s.wi), 0.0);
                assert_eq!(m.specular_branches(wo).as_slice(), &[(s.wi, f)]);
            }
        }
        // Schlick: F0 at normal incidence, white towards grazing.
        let s = gold(0.0).sample(Vec3::Z, 0.0, Vec2::ZERO).unwrap();
        assert_eq!(s.weight, Rgb::new(1.0, 0.78, 0.34));
        let g = Vec3::new(0.9999, 0.0, 0.01414).normalize();
        assert!(
            gold(0.0)
                .sample(g, 0.0, Vec2::ZERO)
                .unwrap()
                .weight
                .min_element()
                > 0.9
        );
        assert!(!gold(1e-4).is_delta() && gold(1e-4).specular_branches(Vec3::Z).is_empty());
    }

    #[test]
    fn two_sided_and_opposite_sides() {
        let m = gold(0.3);
        let wo = Vec3::new(0.3, 0.4, 0.8660254);
        let wi = Vec3::new(-0.5, 0.1, 0.8602325);
        let front = m.eval(wo, wi);
        assert!(front.max_element() > 0.0);
        assert_eq!(m.eval(-wo, -wi), front);
        assert_eq!(m.pdf(-wo, -wi), m.pdf(wo, wi));
        assert_eq!(m.eval(wo, -wi), Rgb::ZERO);
        assert_eq!(m.pdf(-wo, wi), 0.0);
        assert_eq!(m.eval(wo, Vec3::new(1.0, 0.0, 0.0)), Rgb::ZERO);
        assert_eq!(m.eval(Vec3::X, wi), Rgb::ZERO);
        assert!(m.sample(Vec3::Y, 0.5, Vec2::splat(0.5)).is_none());
        // The back side samples the z-mirror image of the front side, draw for draw.
        let mut rng = Pcg32::new(27, 5);
        for _ in 0..1000 {
            let (uc, u) = (rng.next_f32(), rng.next_vec2());
            let (a, b) = (m.sample(wo, uc, u), m.sample(flip_z(wo), uc, u));
            assert_eq!(a.is_some(), b.is_some());
            if let (Some(a), Some(b)) = (a, b) {
                assert_eq!(flip_z(a.wi), b.wi);
                assert_eq!((a.weight, a.pdf), (b.weight, b.pdf));
            }
        }
    }
}
