//! The isotropic GGX (Trowbridge–Reitz) microfacet distribution that backs the rough
//! `metal` material: the normal distribution `D`, Smith's masking `G1` and the
//! height-correlated masking-shadowing `G2` (Heitz 2014, "Understanding the
//! Masking-Shadowing Function"), and sampling of the distribution of visible normals
//! with the spherical-cap method of Dupuy & Benyoub 2023 ("Sampling Visible GGX
//! Normals with Spherical Caps"), which draws exactly Heitz 2018's VNDF
//! `D_wo(wm) = G1(wo) max(0, wo·wm) D(wm) / cos θo`.
//!
//! Its one parameter is `alpha`, the GGX width (Mitsuba's `alpha`, pbrt's
//! `alpha_x = alpha_y`), which the scene calls `roughness`:
//!
//! ```toml
//! [materials.brushed]
//! type = "metal"
//! reflectance = [0.9, 0.9, 0.9]
//! roughness = 0.3   # GGX alpha
//! ```
//!
//! Every function works in the local shading frame (`z` = macro normal) and expects
//! the directions on the `z >= 0` side; callers flip two-sided configurations first.
//! The formulas are arranged so that no quotient has a vanishing denominator: e.g.
//! `G1(w) / cos θ = 2 / (cos θ + sqrt(cos²θ + α² sin²θ))` stays finite at grazing.
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// One reflection pair's microfacet terms without the Fresnel factor (see
/// [`Ggx::reflection`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reflection {
    /// The half vector, `normalize(wo + wi)`.
    pub wm: Vec3,
    /// `D G2 / (4 co ci) · ci`.
    pub value: f32,
    /// The density of [`Ggx::sample_reflection`] at `wi`.
    pub pdf: f32,
    /// `value / pdf = G2 / G1(wo)`.
    pub weight: f32,
}

/// An isotropic GGX distribution with `alpha` in `[MIN_ALPHA, MAX_ALPHA]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx {
    alpha: f32,
}

impl Ggx {
    /// Smallest width used for a rough lobe; below it a material should be a delta.
    pub const MIN_ALPHA: f32 = 1e-4;
    /// Largest width; wider GGX lobes are clamped (alpha = 1 is already very rough).
    pub const MAX_ALPHA: f32 = 1.0;

    /// Clamps `alpha` into `[MIN_ALPHA, MAX_ALPHA]` (NaN becomes `MIN_ALPHA`).
    pub fn new(alpha: f32) -> Self {
        let alpha = if alpha.is_nan() {
            Self::MIN_ALPHA
        } else {
            alpha.clamp(Self::MIN_ALPHA, Self::MAX_ALPHA)
        };
        Ggx { alpha }
    }

    /// The width actually used.
    #[inline]
    pub fn alpha(&self) -> f32 {
        self.alpha
    }

    /// The normal distribution `D(wm)` (normalised so that `∫ D cos θm dωm = 1`);
    /// zero for `wm.z <= 0`. Written as `1 / (π α² (sin²θ/α² + cos²θ)²)`, which is
    /// bounded by `1 / (π α²)` and never divides by zero.
    #[inline]
    pub fn d(&self, wm: Vec3) -> f32 {
        if wm.z <= 0.0 || wm.z.is_nan() {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let x = (wm.x * wm.x + wm.y * wm.y) / a2 + wm.z * wm.z;
        1.0 / (PI * a2 * x * x)
    }

    /// `sqrt(cos²θ + α² sin²θ) = cos θ (1 + 2 Λ(w))`, the building block of the Smith terms.
    #[inline]
    pub fn smith_root(&self, w: Vec3) -> f32 {
        let a2 = self.alpha * self.alpha;
        (w.z * w.z + a2 * (w.x * w.x + w.y * w.y)).sqrt()
    }

    /// Smith's `Λ(w) = (sqrt(1 + α² tan²θ) − 1) / 2`; infinite at grazing.
    pub fn lambda(&self, w: Vec3) -> f32 {
        let c = w.z.abs();
        if c == 0.0 {
            return f32::INFINITY;
        }
        0.5 * (self.smith_root(w) / c - 1.0).max(0.0)
    }

    /// Smith's masking `G1(w) = 1 / (1 + Λ(w))`, zero at grazing.
    #[inline]
    pub fn g1(&self, w: Vec3) -> f32 {
        let c = w.z.abs();
        let den = c + self.smith_root(w);
        if den > 0.0 { 2.0 * c / den } else { 0.0 }
    }

    /// Height-correlated masking-shadowing `G2 = 1 / (1 + Λ(wo) + Λ(wi))`, written as
    /// `2 co ci / (ci Ro + co Ri)` with `R = smith_root`; zero if either is grazing.
    #[inline]
    pub fn g2(&self, wo: Vec3, wi: Vec3) -> f32 {
        let (co, ci) = (wo.z.abs(), wi.z.abs());
        let den = ci * self.smith_root(wo) + co * self.smith_root(wi);
        if den > 0.0 { 2.0 * co * ci / den } else { 0.0 }
    }

    /// Density of visible normals `D_wo(wm) = G1(wo) max(0, wo·wm) D(wm) / cos θo`, with
    /// respect to solid angle of `wm`. `wo.z` must be `>= 0`; zero for `wm.z <= 0`.
    pub fn pdf_visible(&self, wo: Vec3, wm: Vec3) -> f32 {
        let cos_om = wo.dot(wm);
        if cos_om <= 0.0 || cos_om.is_nan() || wo.z < 0.0 {
            return 0.0;
        }
        // G1(wo) / cos θo = 2 / (cos θo + smith_root(wo)), finite even at grazing.
        2.0 * cos_om * self.d(wm) / (wo.z + self.smith_root(wo))
    }

    /// The reflection lobe without its Fresnel factor, for `wo` and `wi` strictly above
    /// the surface (`None` otherwise, or for opposite grazing directions whose half vector
    /// is undefined): the half vector `wm`, `value = D G2 / (4 co ci) · ci`, the density
    /// `pdf = D_wo(wm) / (4 wo·wm)` of [`Ggx::sample_reflection`], and `weight =
    /// value / pdf`, all in closed forms with positive denominators. With `R =
    /// smith_root`: `value = D ci / (2 (ci Ro + co Ri))`, `pdf = D / (2 (co + Ro))`,
    /// `weight = ci (co + Ro) / (ci Ro + co Ri) = G2 / G1(wo)`. A BRDF multiplies
    /// `value` and `weight` by its Fresnel term at `wo·wm`.
    #[inline]
    pub fn reflection(&self, wo: Vec3, wi: Vec3) -> Option<Reflection> {
        if !(wo.z > 0.0 && wi.z > 0.0) {
            return None;
        }
        let h = wo + wi;
        let len2 = h.length_squared();
        if len2 <= 1e-12 {
            return None;
        }
        let wm = h / len2.sqrt();
        let d = self.d(wm);
        let (co, ci) = (wo.z, wi.z);
        let (ro, ri) = (self.smith_root(wo), self.smith_root(wi));
        let shadow_den = ci * ro + co * ri;
        Some(Reflection {
            wm,
            value: d * ci / (2.0 * shadow_den),
            pdf: d / (2.0 * (co + ro)),
            weight: ci * (co + ro) / shadow_den,
        })
    }

    /// Samples a reflected direction for `wo` (with `wo.z > 0`): a visible normal, then
    /// the mirror direction about it. `None` when it ends below the horizon (such samples
    /// carry no energy) or on the measure-zero edge of the domain.
    #[inline]
    pub fn sample_reflection(&self, wo: Vec3, u: Vec2) -> Option<Vec3> {
        let wm = self.sample_visible(wo, u)?;
        let wi = (2.0 * wo.dot(wm) * wm - wo).try_normalize()?;
        (wi.z > 0.0).then_some(wi)
    }

    /// Draws a visible normal for `wo` (with `wo.z >= 0`) from `u ∈ [0,1)²`, distributed
    /// as [`Ggx::pdf_visible`]. `None` only on the measure-zero boundary of the domain.
    pub fn sample_visible(&self, wo: Vec3, u: Vec2) -> Option<Vec3> {
        let a = self.alpha;
        // Warp to the hemisphere configuration (alpha = 1).
        let wo_std = Vec3::new(wo.x * a, wo.y * a, wo.z.max(0.0)).try_normalize()?;
        // Sample the spherical cap z ∈ (−wo_std.z, 1] uniformly; c + wo_std is then a
        // visible normal of the unit hemisphere (Dupuy & Benyoub 2023, listing 3).
        let phi = 2.0 * PI * u.x;
        let z = (1.0 - u.y) * (1.0 + wo_std.z) - wo_std.z;
        let sin_theta = (1.0 - z * z).clamp(0.0, 1.0).sqrt();
        let (sin_phi, cos_phi) = libm::sincosf(phi);
        let c = Vec3::new(sin_theta * cos_phi, sin_theta * sin_phi, z);
        let h = c + wo_std;
        // Warp back to the ellipsoid configuration (normals scale by alpha in x, y).
        let wm = Vec3::new(h.x * a, h.y * a, h.z).try_normalize()?;
        (wm.z > 0.0).then_some(wm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::chi2::{Pcg32, integrate_hemisphere};

    const ALPHAS: [f32; 5] = [0.01, 0.05, 0.3, 0.7, 1.0];

    fn dir(cos_theta: f32, phi: f32) -> Vec3 {
        let s = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        Vec3::new(s * phi.cos(), s * phi.sin(), cos_theta)
    }

    /// `∫ D(wm) cos θm dωm = 1`: D is a normalised distribution of microfacet area.
    #[test]
    fn d_is_normalised() {
        for &a in &ALPHAS {
            let g = Ggx::new(a);
            let v = integrate_hemisphere(64, |wm| (g.d(wm) * wm.z) as f64);
            assert!((v - 1.0).abs() < 2e-3, "alpha {a}: ∫D cos = {v}");
        }
    }

    /// `∫ G1(wo) max(0, wo·wm) D(wm) dωm = cos θo` (the projected microsurface area
    /// equals the projected macro area), i.e. the VNDF integrates to one.
    #[test]
    fn visible_normals_are_normalised() {
        for &a in &ALPHAS {
            let g = Ggx::new(a);
            for &c in &[1.0f32, 0.7, 0.3, 0.05] {
                let wo = dir(c, 0.4);
                let v = integrate_hemisphere(64, |wm| g.pdf_visible(wo, wm) as f64);
                assert!((v - 1.0).abs() < 1e-3, "alpha {a} cos {c}: ∫D_wo = {v}");
            }
        }
    }

    #[test]
    fn smith_terms_are_consistent() {
        let mut rng = Pcg32::new(7, 1);
        for &a in &ALPHAS {
            let g = Ggx::new(a);
            for _ in 0..200 {
                let wo = dir(
                    rng.next_f32().max(1e-3),
                    std::f32::consts::TAU * rng.next_f32(),
                );
                let wi = dir(
                    rng.next_f32().max(1e-3),
                    std::f32::consts::TAU * rng.next_f32(),
                );
                let g1 = 1.0 / (1.0 + g.lambda(wo));
                assert!((g.g1(wo) - g1).abs() < 1e-5);
                let g2 = 1.0 / (1.0 + g.lambda(wo) + g.lambda(wi));
                assert!((g.g2(wo, wi) - g2).abs() < 1e-5);
                // Height correlation: G1·G1 <= G2 <= min(G1, G1).
                assert!(g.g2(wo, wi) + 1e-6 >= g.g1(wo) * g.g1(wi));
                assert!(g.g2(wo, wi) <= g.g1(wo).min(g.g1(wi)) + 1e-6);
            }
            assert_eq!(g.g1(Vec3::X), 0.0);
            assert_eq!(g.g2(Vec3::X, Vec3::Z), 0.0);
            assert_eq!(g.g2(Vec3::X, Vec3::Y), 0.0);
            assert!((g.g1(Vec3::Z) - 1.0).abs() < 1e-6);
        }
    }

    /// Sampled normals follow `pdf_visible`: the mean of any test function matches its
    /// quadrature. Here the function is the indicator of `wm.z > 0.9` and `wm.x`.
    #[test]
    fn visible_normal_samples_match_their_density() {
        let mut rng = Pcg32::new(11, 3);
        for &a in &[0.05f32, 0.3, 1.0] {
            let g = Ggx::new(a);
            for &c in &[1.0f32, 0.5, 0.1] {
                let wo = dir(c, 1.1);
                let n = 100_000;
                let (mut hits, mut mean_x) = (0.0f64, 0.0f64);
                for _ in 0..n {
                    let wm = g
                        .sample_visible(wo, Vec2::new(rng.next_f32(), rng.next_f32()))
                        .unwrap();
                    assert!((wm.length() - 1.0).abs() < 1e-4 && wm.z > 0.0);
                    hits += f64::from(wm.z > 0.99);
                    mean_x += wm.x as f64;
                }
                let p = integrate_hemisphere(64, |wm| {
                    if wm.z > 0.99 {
                        g.pdf_visible(wo, wm) as f64
                    } else {
                        0.0
                    }
                });
                let ex = integrate_hemisphere(64, |wm| (wm.x * g.pdf_visible(wo, wm)) as f64);
                let sigma = (p * (1.0 - p) / n as f64).sqrt();
                assert!(
                    (hits / n as f64 - p).abs() < 5.0 * sigma + 2e-3,
                    "a {a} c {c}"
                );
                assert!((mean_x / n as f64 - ex).abs() < 1e-2, "a {a} c {c}");
            }
        }
    }

    #[test]
    fn alpha_is_clamped() {
        assert_eq!(Ggx::new(0.0).alpha(), Ggx::MIN_ALPHA);
        assert_eq!(Ggx::new(f32::NAN).alpha(), Ggx::MIN_ALPHA);
        assert_eq!(Ggx::new(5.0).alpha(), 1.0);
        assert_eq!(Ggx::new(0.25).alpha(), 0.25);
        let g = Ggx::new(Ggx::MIN_ALPHA);
        assert!(g.d(Vec3::Z).is_finite() && g.d(Vec3::X) == 0.0);
        assert!(g.d(Vec3::new(1.0, 0.0, 1e-6).normalize()).is_finite());
    }
}
