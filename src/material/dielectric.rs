//! `dielectric`: a smooth interface between the outside (index 1) and a medium of
//! index `ior`, such as glass or water. Both lobes are Dirac deltas: specular
//! reflection with the exact unpolarised Fresnel reflectance `F` (not Schlick) and
//! refraction by Snell's law with `1 − F`; beyond the critical angle from inside there
//! is total internal reflection. The side is read from the sign of `wo.z`: positive
//! means the ray arrives from outside and refracts into the medium.
//!
//! Sampling picks reflection with probability `F` and refraction with `1 − F`, so the
//! sample weights are `1` for reflection and `tint / η²` for refraction.
//!
//! **Radiance scaling.** `η = η_t / η_i` is the relative index across the interface in
//! the direction the light travels, as seen from `wo` (`ior` when `wo` is outside,
//! `1 / ior` inside). Radiance is not invariant across an interface, `L / n²` is, so
//! transmitted *radiance* is multiplied by `1 / η²` (as pbrt-v4 and Mitsuba 3 do in
//! radiance mode). Entering glass of index 1.5 from a camera ray, the weight is
//! `tint / 2.25`; on the way out it is `2.25 tint`, and a straight pass through a slab
//! scales by `tint²` only. Energy (power) is conserved: `F + (1 − F) = 1` once the
//! solid-angle compression `cos θt dωt / (cos θo dωo) = 1 / η²` is accounted for.
//!
//! Parameters: `ior` (relative to the outside; clamped to `[0.01, 100]`, non-finite
//! values mean 1) and `tint`, a linear-RGB factor on transmission only.
//!
//! ```toml
//! [materials.glass]
//! type = "dielectric"
//! ior = 1.5
//! tint = [1.0, 1.0, 1.0]
//! ```
use super::{Branches, BsdfSample, fresnel, reflect};
use crate::math::Rgb;
use glam::Vec3;

/// A smooth dielectric interface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dielectric {
    pub ior: f32,
    pub tint: Rgb,
}

/// Refracts `wo` (pointing away from the surface, either side) through the interface
/// with relative index `eta = η_inside / η_outside`. Returns the transmitted direction
/// (on the other side, pointing away from the surface) and `η = η_t / η_i` along the
/// light path, or `None` under total internal reflection or for grazing `wo`.
pub fn refract(wo: Vec3, eta: f32) -> Option<(Vec3, f32)> {
    let cos_o = wo.z;
    if cos_o == 0.0 {
        return None;
    }
    let eta = if cos_o > 0.0 { eta } else { 1.0 / eta };
    let sin2_o = (1.0 - cos_o * cos_o).max(0.0);
    let sin2_t = sin2_o / (eta * eta);
    if sin2_t >= 1.0 || sin2_t.is_nan() {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let wt = Vec3::new(-wo.x / eta, -wo.y / eta, -cos_t.copysign(cos_o)).try_normalize()?;
    Some((wt, eta))
}

/// The two delta lobes seen from one `wo`.
struct Lobes {
    /// Fresnel reflectance, which is also the probability of sampling reflection
    /// (1 under total internal reflection).
    f: f32,
    reflected: Vec3,
    /// The transmitted direction, its weight `tint / η²` and `η²`; `None` under TIR.
    refracted: Option<(Vec3, Rgb, f32)>,
}

impl Dielectric {
    pub fn new(ior: f32, tint: Rgb) -> Self {
        Dielectric { ior, tint }
    }

    /// The index actually used: `ior` clamped to `[0.01, 100]`, 1 if not finite.
    #[inline]
    pub fn eta(&self) -> f32 {
        if self.ior.is_finite() {
            self.ior.clamp(0.01, 100.0)
        } else {
            1.0
        }
    }

    /// Fresnel reflectance seen from `wo` (1 under total internal reflection).
    pub fn fresnel(&self, wo: Vec3) -> f32 {
        fresnel::dielectric(wo.z, self.eta())
    }

    /// Both lobes as seen from `wo`; `None` for exactly grazing `wo`.
    fn lobes(&self, wo: Vec3) -> Option<Lobes> {
        if wo.z == 0.0 {
            return None;
        }
        let refracted = refract(wo, self.eta()).map(|(wt, eta)| {
            let eta2 = eta * eta;
            (wt, self.tint / eta2, eta2)
        });
        let f = if refracted.is_some() {
            self.fresnel(wo)
        } else {
            1.0
        };
        Some(Lobes {
            f,
            reflected: reflect(wo),
            refracted,
        })
    }

    /// Reflection with probability `F` (weight 1), else refraction (weight `tint / η²`).
    pub fn sample(&self, wo: Vec3, uc: f32) -> Option<BsdfSample> {
        let l = self.lobes(wo)?;
        let pick_reflection = l.f >= 1.0 || (l.f > 0.0 && uc < l.f);
        match l.refracted {
            Some((wi, weight, eta2)) if !pick_reflection => Some(BsdfSample {
                wi,
                weight,
                pdf: 1.0 - l.f,
                delta: true,
                eta2,
            }),
            _ => Some(BsdfSample {
                wi: l.reflected,
                weight: Rgb::ONE,
                pdf: l.f,
                delta: true,
                eta2: 1.0,
            }),
        }
    }

    /// Reflection weighted by `F`, refraction by `(1 − F) tint / η²`; only the
    /// reflection (weight 1) under total internal reflection.
    pub fn specular_branches(&self, wo: Vec3) -> Branches {
        let mut b = Branches::new();
        if let Some(l) = self.lobes(wo) {
            b.push(l.reflected, Rgb::splat(l.f));
            if let Some((wt, weight, _)) = l.refracted {
                b.push(wt, weight * (1.0 - l.f));
            }
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;
    use crate::math::chi2::Pcg32;
    use glam::Vec2;

    fn glass() -> Material {
        Material::Dielectric(Dielectric::new(1.5, Rgb::ONE))
    }

    fn dir(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    }

    #[test]
    fn fresnel_at_normal_and_grazing_incidence() {
        for ior in [1.33f32, 1.5, 2.4] {
            let d = Dielectric::new(ior, Rgb::ONE);
            let f0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
            assert!((d.fresnel(Vec3::Z) - f0).abs() < 1e-6);
            assert!((d.fresnel(-Vec3::Z) - f0).abs() < 1e-6);
            let b = d.specular_branches(Vec3::Z);
            assert!((b.as_slice()[0].1.x - f0).abs() < 1e-6);
            // Towards grazing F → 1 monotonically.
            let mut last = 0.0;
            for k in 0..=1000 {
                let theta = (k as f32 / 1000.0) * (std::f32::consts::FRAC_PI_2 - 1e-4);
                let f = d.fresnel(dir(theta, 0.3));
                assert!(f >= last - 1e-6);
                last = f;
            }
            assert!(last > 0.99, "{last}");
        }
    }

    #[test]
    fn total_internal_reflection_beyond_the_critical_angle() {
        let m = glass();
        let crit = (1.0f32 / 1.5).asin();
        for k in 1..50 {
            let theta = crit + (std::f32::consts::FRAC_PI_2 - crit) * k as f32 / 50.0;
            let wo = -dir(theta, 1.0); // inside the glass
            let b = m.specular_branches(wo);
            assert_eq!(b.len(), 1, "θ {theta}");
            assert_eq!(b.as_slice()[0], (Vec3::new(-wo.x, -wo.y, wo.z), Rgb::ONE));
            for uc in [0.0, 0.5, 0.999_999_9, 1.0] {
                let s = m.sample(wo, uc, Vec2::ZERO).unwrap();
                assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z));
                assert!(s.pdf == 1.0 && s.weight == Rgb::ONE && s.delta);
            }
        }
        // Just inside the critical angle, refraction still exists.
        assert_eq!(m.specular_branches(-dir(crit - 0.01, 0.0)).len(), 2);
        // Outside there is never TIR.
        assert_eq!(m.specular_branches(dir(1.5, 0.0)).len(), 2);
    }

    #[test]
    fn refraction_obeys_snell() {
        let mut rng = Pcg32::new(31, 1);
        for ior in [1.33f32, 1.5, 2.4, 0.7] {
            for _ in 0..2000 {
                let wo = rng.next_dir();
                let Some((wt, eta)) = refract(wo, ior) else {
                    // Only total internal reflection may fail.
                    let n_i = if wo.z > 0.0 { 1.0 } else { ior };
                    let n_t = if wo.z > 0.0 { ior } else { 1.0 };
                    assert!(n_i * (1.0 - wo.z * wo.z).sqrt() >= n_t * 0.9999 || wo.z == 0.0);
                    continue;
                };
                let (n_i, n_t) = if wo.z > 0.0 { (1.0, ior) } else { (ior, 1.0) };
                assert!((eta - n_t / n_i).abs() < 1e-6);
                // n_i sin θi = n_t sin θt, opposite side, unit length.
                let (si, st) = (wo.truncate().length(), wt.truncate().length());
                assert!((n_i * si - n_t * st).abs() < 1e-5, "{wo} -> {wt}");
                assert!(wt.z * wo.z < 0.0 && (wt.length() - 1.0).abs() < 1e-5);
                // In the plane of incidence, on the far side of the normal.
                assert!(wo.cross(wt).z.abs() < 1e-5);
                assert!(wo.truncate().dot(wt.truncate()) <= 1e-6);
                // Reversibility: refracting the transmitted direction gives wo back.
                // (Near the critical angle dθo/dθt blows up and f32 cannot resolve wo.)
                let (back, _) = refract(wt, ior).unwrap();
                if wo.z.abs() > 1e-2 {
                    assert!((back - wo).length() < 1e-4, "{ior} {wo} {wt} {back}");
                }
            }
        }
        let (wt, _) = refract(Vec3::Z, 1.5).unwrap();
        assert_eq!(wt, -Vec3::Z);
        let (wt, _) = refract(dir(0.5, 0.0), 1.5).unwrap();
        assert!((wt.x + 0.5f32.sin() / 1.5).abs() < 1e-6 && wt.y.abs() < 1e-7);
    }

    /// Energy: with tint 1, `F + (1 − F) η² · (tint / η²) = 1` from either side, and the
    /// radiance factor `1/η²` equals the solid-angle ratio `cos θt dωt / (cos θo dωo)`
    /// measured by finite differences, which is what makes the power balance exact.
    #[test]
    fn energy_is_conserved_with_radiance_scaling() {
        let m = glass();
        for k in 0..85 {
            for side in [1.0f32, -1.0] {
                let theta = (k as f32).to_radians();
                let wo = dir(theta, 0.4) * Vec3::new(1.0, 1.0, side);
                let b = m.specular_branches(wo);
                let eta = if side > 0.0 { 1.5f32 } else { 1.0 / 1.5 };
                let (r, t) = (
                    b.as_slice()[0].1.x,
                    b.as_slice().get(1).map_or(0.0, |x| x.1.x),
                );
                assert!((r + t * eta * eta - 1.0).abs() < 1e-5, "θ {k} side {side}");
                if b.len() == 2 {
                    assert!((t - (1.0 - r) / (eta * eta)).abs() < 1e-6);
                }
            }
        }
        // Étendue: d(cos θ dω) transforms by 1/η² (in f64 finite differences).
        let ior = 1.5f64;
        for k in [5.0f64, 20.0, 40.0, 60.0, 80.0] {
            let (t, p, h) = (k.to_radians(), 0.3f64, 1e-5);
            let w =
                |t: f64, p: f64| glam::DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
            let refr = |v: glam::DVec3| {
                let st2 = (1.0 - v.z * v.z) / (ior * ior);
                glam::DVec3::new(-v.x / ior, -v.y / ior, -(1.0 - st2).sqrt())
            };
            let proj = |f: &dyn Fn(f64, f64) -> glam::DVec3| {
                let dt = (f(t + h, p) - f(t - h, p)) / (2.0 * h);
                let dp = (f(t, p + h) - f(t, p - h)) / (2.0 * h);
                dt.cross(dp).length() * f(t, p).z.abs()
            };
            let ratio = proj(&|t, p| refr(w(t, p))) / proj(&w);
            assert!((ratio - 1.0 / (ior * ior)).abs() < 1e-6, "{k}°: {ratio}");
            // And the material's weight / (1 − F) is exactly that ratio.
            let wo = w(t, p).as_vec3();
            let b = m.specular_branches(wo);
            let weight_over_t = b.as_slice()[1].1.x / (1.0 - b.as_slice()[0].1.x);
            assert!((weight_over_t as f64 - ratio).abs() < 1e-5);
        }
        // Through a parallel slab: direction restored, weights multiply to tint².
        let tinted = Dielectric::new(1.5, Rgb::new(0.9, 0.5, 0.2));
        let wo = dir(0.7, 1.2);
        let enter = tinted.specular_branches(wo).as_slice()[1];
        // The bottom face's frame is the top one with z mirrored (its normal points down).
        let mirror_z = |v: Vec3| Vec3::new(v.x, v.y, -v.z);
        let wo_bottom = mirror_z(-enter.0);
        assert!(wo_bottom.z < 0.0, "arrives from inside");
        let exit = tinted.specular_branches(wo_bottom).as_slice()[1];
        assert!(
            (mirror_z(exit.0) + wo).length() < 1e-5,
            "leaves parallel to the camera ray"
        );
        let f_in = tinted.fresnel(wo);
        let f_out = tinted.fresnel(wo_bottom);
        assert!((f_in - f_out).abs() < 1e-5, "Fresnel is symmetric");
        let expected = Rgb::new(0.81, 0.25, 0.04) * (1.0 - f_in) * (1.0 - f_out);
        assert!((enter.1 * exit.1 - expected).abs().max_element() < 1e-5);
    }

    #[test]
    fn sampling_picks_reflection_with_frequency_f() {
        let m = Material::Dielectric(Dielectric::new(1.5, Rgb::new(0.8, 0.9, 1.0)));
        let mut rng = Pcg32::new(32, 1);
        for &(theta, side) in &[
            (0.0f32, 1.0f32),
            (1.0, 1.0),
            (1.45, 1.0),
            (0.5, -1.0),
            (0.7, -1.0),
        ] {
            let wo = dir(theta, 0.2) * Vec3::new(1.0, 1.0, side);
            let f = match &m {
                Material::Dielectric(d) => d.fresnel(wo),
                _ => unreachable!(),
            };
            let eta = if side > 0.0 { 1.5f32 } else { 1.0 / 1.5 };
            let n = 200_000;
            let mut reflected = 0usize;
            for _ in 0..n {
                let s = m.sample(wo, rng.next_f32(), rng.next_vec2()).unwrap();
                assert!(s.delta);
                if s.wi.z * wo.z > 0.0 {
                    reflected += 1;
                    assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z));
                    assert_eq!(s.weight, Rgb::ONE);
                    assert!((s.pdf - f).abs() < 1e-7);
                } else {
                    let expected = Rgb::new(0.8, 0.9, 1.0) / (eta * eta);
                    assert!((s.weight - expected).abs().max_element() < 1e-6);
                    assert!((s.pdf - (1.0 - f)).abs() < 1e-7);
                }
            }
            let freq = reflected as f64 / n as f64;
            let sigma = ((f * (1.0 - f)) as f64 / n as f64).sqrt();
            println!("dielectric θ {theta} side {side}: F {f:.5}, reflected {freq:.5}");
            assert!(
                (freq - f as f64).abs() < 5.0 * sigma + 1e-4,
                "F {f} freq {freq}"
            );
        }
        assert!(m.is_delta());
        assert_eq!(m.eval(Vec3::Z, -Vec3::Z), Rgb::ZERO);
        assert_eq!(m.pdf(Vec3::Z, Vec3::Z), 0.0);
    }

    #[test]
    fn tint_only_affects_transmission_and_ior_one_is_invisible() {
        let d = Dielectric::new(1.0, Rgb::new(0.5, 0.6, 0.7));
        let wo = dir(0.8, 0.1);
        let b = d.specular_branches(wo);
        assert!(b.as_slice()[0].1.x.abs() < 1e-6, "no reflection at ior 1");
        assert!((b.as_slice()[1].0 + wo).length() < 1e-6, "straight through");
        assert!(
            (b.as_slice()[1].1 - Rgb::new(0.5, 0.6, 0.7))
                .abs()
                .max_element()
                < 1e-6
        );
        let tinted = Dielectric::new(1.5, Rgb::new(0.5, 0.6, 0.7));
        let clear = Dielectric::new(1.5, Rgb::ONE);
        assert_eq!(
            tinted.specular_branches(wo).as_slice()[0],
            clear.specular_branches(wo).as_slice()[0]
        );
        assert!(tinted.sample(Vec3::X, 0.5).is_none());
        assert!(tinted.specular_branches(Vec3::Y).is_empty());
        assert_eq!(Dielectric::new(f32::NAN, Rgb::ONE).eta(), 1.0);
        assert_eq!(Dielectric::new(0.0, Rgb::ONE).eta(), 0.01);
    }
}
