//! Fresnel reflectance: Schlick's approximation for conductors ([`schlick`], used by
//! the `metal` material with `F0 = reflectance`) and the exact unpolarised Fresnel
//! equations for a dielectric interface ([`dielectric`], used by the `dielectric`
//! material).
//!
//! Neither function is a material by itself; they back these scene entries:
//!
//! ```toml
//! [materials.copper]
//! type = "metal"
//! reflectance = [0.95, 0.64, 0.54]   # Schlick F0
//! roughness = 0.0
//!
//! [materials.glass]
//! type = "dielectric"
//! ior = 1.5                          # exact Fresnel with eta = 1.5
//! ```
use crate::math::Rgb;

/// Schlick's approximation `F0 + (1 - F0)(1 - cos θ)^5`.
///
/// `cos_theta` is the cosine between the incident direction and the (micro)normal;
/// it is clamped to `[0, 1]`, so any finite input gives a finite result.
#[inline]
pub fn schlick(f0: Rgb, cos_theta: f32) -> Rgb {
    let m = (1.0 - cos_theta).clamp(0.0, 1.0);
    let m2 = m * m;
    let m5 = m2 * m2 * m;
    f0 + (Rgb::ONE - f0) * m5
}

/// Schlick's approximation with a grazing reflectance `f90`:
/// `F0 + (F90 − F0)(1 − cos θ)^5` (the glTF material's form, where the dielectric `F90` is
/// the `specular` factor). `cos_theta` is clamped to `[0, 1]` as in [`schlick`].
#[inline]
pub fn schlick_f90(f0: Rgb, f90: f32, cos_theta: f32) -> Rgb {
    let m = (1.0 - cos_theta).clamp(0.0, 1.0);
    let m2 = m * m;
    let m5 = m2 * m2 * m;
    f0 + (Rgb::splat(f90) - f0) * m5
}

/// Exact unpolarised Fresnel reflectance `(R_s + R_p) / 2` of a smooth dielectric
/// interface (pbrt-v4's `FrDielectric`).
///
/// `cos_theta_i` is the signed cosine of the incident direction with the normal:
/// positive when it lies on the side the normal points to (the *outside*), negative
/// inside. `eta = η_inside / η_outside` is the relative index of refraction. Returns 1
/// under total internal reflection and at exactly grazing incidence.
pub fn dielectric(cos_theta_i: f32, eta: f32) -> f32 {
    let mut cos_i = cos_theta_i.clamp(-1.0, 1.0);
    let mut eta = eta;
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
    }
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 || sin2_t.is_nan() {
        // Total internal reflection (or a degenerate eta).
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let par_den = eta * cos_i + cos_t;
    let perp_den = cos_i + eta * cos_t;
    if !(par_den > 0.0 && perp_den > 0.0) {
        return 1.0;
    }
    let r_par = (eta * cos_i - cos_t) / par_den;
    let r_perp = (cos_i - eta * cos_t) / perp_den;
    (0.5 * (r_par * r_par + r_perp * r_perp)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schlick_limits_and_monotonicity() {
        let f0 = Rgb::new(1.0, 0.78, 0.34);
        assert!((schlick(f0, 1.0) - f0).abs().max_element() < 1e-7);
        assert!((schlick(f0, 0.0) - Rgb::ONE).abs().max_element() < 1e-7);
        let mut last = schlick(f0, 1.0);
        for i in (0..100).rev() {
            let f = schlick(f0, i as f32 / 100.0);
            assert!(
                f.cmpge(last - 1e-7).all(),
                "Schlick must grow towards grazing"
            );
            last = f;
        }
        // Out-of-range cosines are clamped, never extrapolated.
        assert_eq!(schlick(f0, 2.0), schlick(f0, 1.0));
        assert_eq!(schlick(f0, -1.0), schlick(f0, 0.0));
    }

    #[test]
    fn dielectric_normal_incidence_matches_closed_form() {
        for eta in [1.0f32, 1.33, 1.5, 2.4] {
            let expected = ((eta - 1.0) / (eta + 1.0)).powi(2);
            assert!((dielectric(1.0, eta) - expected).abs() < 1e-6, "eta {eta}");
            // From inside at normal incidence: same value.
            assert!((dielectric(-1.0, eta) - expected).abs() < 1e-6, "eta {eta}");
        }
        assert!((dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
    }

    /// Compares with the independent sine/tangent form of the Fresnel equations,
    /// `R_s = sin²(θi−θt)/sin²(θi+θt)`, `R_p = tan²(θi−θt)/tan²(θi+θt)`, in f64.
    #[test]
    fn dielectric_matches_sine_tangent_form() {
        for eta in [1.2f64, 1.5, 2.4] {
            for k in 1..89 {
                let ti = (k as f64).to_radians();
                let tt = (ti.sin() / eta).asin();
                let rs = ((ti - tt).sin() / (ti + tt).sin()).powi(2);
                let rp = ((ti - tt).tan() / (ti + tt).tan()).powi(2);
                let expected = 0.5 * (rs + rp);
                let got = dielectric(ti.cos() as f32, eta as f32) as f64;
                assert!(
                    (got - expected).abs() < 2e-5,
                    "eta {eta} θ {k}°: {got} vs {expected}"
                );
            }
        }
        // Brewster's angle for 1.5: R_p = 0 so F = R_s / 2 ≈ 0.0740.
        let brewster = 1.5f32.atan();
        assert!((dielectric(brewster.cos(), 1.5) - 0.07396).abs() < 1e-4);
    }

    #[test]
    fn dielectric_grazing_and_total_internal_reflection() {
        assert_eq!(dielectric(0.0, 1.5), 1.0);
        assert!(dielectric(1e-4, 1.5) > 0.999);
        // Critical angle from inside glass: asin(1/1.5) ≈ 41.81°.
        let crit = (1.0f32 / 1.5).asin();
        assert_eq!(dielectric(-(crit + 0.01).cos(), 1.5), 1.0);
        assert!(dielectric(-(crit - 0.01).cos(), 1.5) < 1.0);
        // Reciprocity: F is the same seen from both sides of a refracted pair.
        for k in 0..80 {
            let ti = (k as f32).to_radians();
            let tt = (ti.sin() / 1.5).asin();
            let a = dielectric(ti.cos(), 1.5);
            let b = dielectric(-tt.cos(), 1.5);
            assert!((a - b).abs() < 1e-5, "{k}°: {a} vs {b}");
        }
    }

    #[test]
    fn dielectric_is_finite_for_odd_inputs() {
        for eta in [1e-3f32, 0.5, 1.0, 1.5, 1e3] {
            for c in [-1.0f32, -0.5, -1e-30, 0.0, 1e-30, 0.5, 1.0, 1.5, -1.5] {
                let f = dielectric(c, eta);
                assert!(
                    f.is_finite() && (0.0..=1.0).contains(&f),
                    "{c} {eta} -> {f}"
                );
            }
        }
    }
}
