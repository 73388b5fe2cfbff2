//! `diffuse`: the Lambertian reflector `f = albedo / π`, two-sided, sampled with a
//! cosine-weighted hemisphere (`cos_hemisphere`) so that every sample's weight is
//! exactly `albedo`.
//!
//! Parameter: `albedo`, the linear-RGB directional-hemispherical reflectance
//! (each channel in `[0, 1]` for energy conservation).
//!
//! ```toml
//! [materials.white]
//! type = "diffuse"
//! albedo = [0.8, 0.8, 0.8]
//! ```
use super::{BsdfSample, same_side};
use crate::math::Rgb;
use crate::math::sampling::{cos_hemisphere, cos_hemisphere_pdf};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// A Lambertian surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diffuse {
    pub albedo: Rgb,
}

impl Diffuse {
    pub fn new(albedo: Rgb) -> Self {
        Diffuse { albedo }
    }

    /// `f · |cos θi| = albedo |cos θi| / π` when `wo` and `wi` are strictly on the same side.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if same_side(wo, wi) {
            self.albedo * (wi.z.abs() * FRAC_1_PI)
        } else {
            Rgb::ZERO
        }
    }

    /// `|cos θi| / π` on `wo`'s side, zero elsewhere.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if same_side(wo, wi) {
            cos_hemisphere_pdf(wi.z.abs())
        } else {
            0.0
        }
    }

    /// A cosine-weighted direction on `wo`'s side; weight `albedo`.
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let mut wi = cos_hemisphere(u);
        if wo.z < 0.0 {
            wi.z = -wi.z;
        }
        let pdf = self.pdf(wo, wi);
        if pdf <= 0.0 {
            // On the disk's rim cos_hemisphere returns a horizontal direction.
            return None;
        }
        Some(BsdfSample {
            wi,
            weight: self.albedo,
            pdf,
            delta: false,
            eta2: 1.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{Material, same_side};
    use crate::math::chi2::{Binning, Pcg32, chi2_test, integrate_cells, sidak};
    use std::f64::consts::PI;

    fn mat() -> Material {
        Material::Diffuse(Diffuse::new(Rgb::new(0.8, 0.5, 0.2)))
    }

    fn wos() -> [Vec3; 4] {
        [
            Vec3::Z,
            Vec3::new(0.6, 0.0, 0.8),
            Vec3::new(-0.3, 0.9, 0.1).normalize(),
            Vec3::new(0.5, 0.5, -0.7).normalize(),
        ]
    }

    /// Stratified uniform-hemisphere quadrature of `∫ f |cos| dω` gives the albedo.
    #[test]
    fn eval_integrates_to_albedo() {
        let m = mat();
        let n = 256;
        for wo in wos() {
            let mut sum = glam::DVec3::ZERO;
            for i in 0..n {
                for j in 0..n {
                    // Uniform on wo's hemisphere: z = cos θ stratified in (0, 1], φ in [0, 2π).
                    let z = (i as f32 + 0.5) / n as f32;
                    let phi = 2.0 * std::f32::consts::PI * (j as f32 + 0.5) / n as f32;
                    let s = (1.0 - z * z).sqrt();
                    let wi = Vec3::new(s * phi.cos(), s * phi.sin(), z.copysign(wo.z));
                    sum += m.eval(wo, wi).as_dvec3();
                }
            }
            let integral = sum * (2.0 * PI / (n * n) as f64);
            let err = (integral - Rgb::new(0.8, 0.5, 0.2).as_dvec3())
                .abs()
                .max_element();
            assert!(err < 1e-4, "wo {wo}: {integral}");
        }
    }

    #[test]
    fn pdf_integrates_to_one_and_weight_is_albedo() {
        let m = mat();
        let mut rng = Pcg32::new(1, 2);
        for wo in wos() {
            let total = integrate_cells(Binning::CosTheta, (10, 20), 4, &mut |wi| {
                m.pdf(wo, wi) as f64
            });
            assert!((total - 1.0).abs() < 1e-6, "wo {wo}: ∫pdf = {total}");
            for _ in 0..10_000 {
                let s = m.sample(wo, rng.next_f32(), rng.next_vec2()).unwrap();
                assert!(!s.delta && same_side(wo, s.wi));
                assert!((s.wi.length() - 1.0).abs() < 1e-5);
                assert_eq!(s.pdf, m.pdf(wo, s.wi));
                let ratio = m.eval(wo, s.wi) / s.pdf;
                assert!((ratio - s.weight).abs().max_element() < 1e-5);
                assert_eq!(s.weight, Rgb::new(0.8, 0.5, 0.2));
            }
        }
    }

    #[test]
    fn opposite_sides_and_grazing_give_zero() {
        let m = mat();
        let wo = Vec3::new(0.0, 0.6, 0.8);
        assert_eq!(m.eval(wo, Vec3::new(0.0, 0.6, -0.8)), Rgb::ZERO);
        assert_eq!(m.pdf(wo, -wo), 0.0);
        assert_eq!(m.eval(wo, Vec3::X), Rgb::ZERO);
        assert_eq!(m.eval(Vec3::X, Vec3::Z), Rgb::ZERO);
        assert!(m.sample(Vec3::X, 0.5, Vec2::splat(0.5)).is_none());
        // Two-sided: the back face behaves like the front.
        let back = m.eval(-wo, Vec3::new(0.3, 0.0, -0.9539392));
        let front = m.eval(wo, Vec3::new(0.3, 0.0, 0.9539392));
        assert_eq!(back, front);
        assert!(!m.is_delta() && m.specular_branches(wo).is_empty());
    }

    /// Pearson chi-square of 200k samples against `pdf` on 20×40 (cos θ, φ) cells of the
    /// sphere, per `wo` at Šidák-corrected significance 0.01.
    #[test]
    fn chi_square_goodness_of_fit() {
        let m = mat();
        let configs = wos();
        let alpha = sidak(0.01, configs.len());
        let mut rng = Pcg32::new(3, 4);
        for wo in configs {
            let n = 200_000;
            let samples: Vec<Vec3> = (0..n)
                .filter_map(|_| m.sample(wo, rng.next_f32(), rng.next_vec2()))
                .map(|s| s.wi)
                .collect();
            let r = chi2_test(
                Binning::CosTheta,
                (20, 40),
                &samples,
                n,
                &mut |wi| m.pdf(wo, wi) as f64,
                4,
            );
            r.assert_passes(&format!("diffuse chi2 wo={wo}"), alpha);
        }
    }

    /// Negative control: uniform-hemisphere samples are rejected against the cosine pdf,
    /// so the chi-square machinery can actually fail.
    #[test]
    fn chi_square_rejects_a_wrong_sampler() {
        let m = mat();
        let mut rng = Pcg32::new(5, 6);
        let n = 200_000;
        let samples: Vec<Vec3> = (0..n)
            .map(|_| {
                let w = rng.next_dir();
                Vec3::new(w.x, w.y, w.z.abs())
            })
            .collect();
        let r = chi2_test(
            Binning::CosTheta,
            (20, 40),
            &samples,
            n,
            &mut |wi| m.pdf(Vec3::Z, wi) as f64,
            4,
        );
        println!("diffuse negative control: {r:?}");
        assert!(!r.passes(0.01) && r.p_value < 1e-10);
    }
}
