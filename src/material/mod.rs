//! Materials (BSDFs): the closed set [`Material`] with one `match` per operation.
//!
//! Types, one per file: [`Diffuse`] (Lambertian), [`Mirror`] (ideal specular),
//! [`Metal`] (GGX conductor, smooth when `roughness` is 0) and [`Dielectric`] (smooth
//! glass with exact Fresnel) and [`Pbr`] (the glTF 2.0 metallic-roughness material);
//! [`fresnel`] and [`microfacet`] hold the shared terms.
//!
//! ```toml
//! [materials.white]
//! type = "diffuse"
//! albedo = [0.8, 0.8, 0.8]
//!
//! [materials.gold]
//! type = "metal"
//! reflectance = [1.0, 0.78, 0.34]
//! roughness = 0.2
//!
//! [materials.glass]
//! type = "dielectric"
//! ior = 1.5
//!
//! [materials.plastic]
//! type = "pbr"
//! base_color = [0.8, 0.1, 0.1]
//! metallic = 0.0
//! roughness = 0.4
//! ```
//!
//! # Conventions
//! Every direction is a unit vector in the local shading frame (`z` = shading normal)
//! and **both point away from the surface**: `wo` towards the viewer / previous vertex,
//! `wi` towards the next vertex / light. Opaque materials are two-sided: for `wo.z < 0`
//! they behave as if the frame were flipped, and `wi` strictly on the other side of the
//! surface from `wo` (or exactly in it) gets zero. The dielectric reads the side from
//! the sign of `wo.z` (positive: arriving from outside). An exactly grazing `wo`
//! (`wo.z == 0`) scatters nothing: `sample` returns `None`, `eval` and `pdf` zero.
//!
//! No function returns NaN or infinity for unit (or nearly unit) inputs.
use crate::math::Rgb;
use glam::{Vec2, Vec3};

pub mod dielectric;
pub mod diffuse;
pub mod fresnel;
pub mod metal;
pub mod microfacet;
pub mod mirror;
pub mod pbr;

pub use dielectric::Dielectric;
pub use diffuse::Diffuse;
pub use metal::Metal;
pub use mirror::Mirror;
pub use pbr::Pbr;

/// The closed set of materials; dispatch is one `match` here.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    Diffuse(Diffuse),
    Mirror(Mirror),
    Metal(Metal),
    Dielectric(Dielectric),
    Pbr(Pbr),
}

impl Material {
    /// The same material with its colour (albedo, reflectance or tint) replaced: how a
    /// texture's value reaches the BSDF.
    pub fn with_color(&self, c: Rgb) -> Material {
        match self {
            Material::Diffuse(_) => Material::Diffuse(Diffuse { albedo: c }),
            Material::Mirror(_) => Material::Mirror(Mirror { reflectance: c }),
            Material::Metal(m) => Material::Metal(Metal {
                reflectance: c,
                roughness: m.roughness,
            }),
            Material::Dielectric(d) => Material::Dielectric(Dielectric {
                ior: d.ior,
                tint: c,
            }),
            Material::Pbr(p) => Material::Pbr(Pbr {
                base_color: c,
                ..*p
            }),
        }
    }

    /// The same material with its roughness and metallic factors multiplied by `roughness`
    /// and `metallic` (a glTF metallic-roughness texture's G and B); only [`Pbr`] has them,
    /// every other material is returned unchanged.
    pub fn with_metallic_roughness(&self, roughness: f32, metallic: f32) -> Material {
        match self {
            Material::Pbr(p) => Material::Pbr(p.with_metallic_roughness(roughness, metallic)),
            m => *m,
        }
    }
}

/// One sampled scattering direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// The sampled direction, unit, in the shading frame, pointing away from the surface.
    pub wi: Vec3,
    /// `f · |cos θi| / pdf` (for delta lobes: the lobe's weight over its probability).
    pub weight: Rgb,
    /// Solid-angle density for non-delta lobes; for delta lobes the discrete probability
    /// of having chosen this lobe. Always `> 0`.
    pub pdf: f32,
    /// The direction comes from a Dirac delta lobe (`eval` / `pdf` would return zero).
    pub delta: bool,
    /// `η²` for a refraction, whose weight carries the radiance scaling `1 / η²`; 1 for
    /// everything else. Russian roulette multiplies it back, so that light crossing into
    /// glass is not culled for a factor that crossing out again undoes (as pbrt-v4 does).
    pub eta2: f32,
}

/// The deterministic specular continuations at a point (at most two), for Whitted
/// ray tracing: `(wi, weight)` pairs where the weight includes the lobe's share (e.g.
/// `F` and `(1 − F)` for a dielectric).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Branches {
    items: [(Vec3, Rgb); 2],
    len: usize,
}

impl Branches {
    /// No branches.
    pub const fn new() -> Self {
        Branches {
            items: [(Vec3::ZERO, Rgb::ZERO); 2],
            len: 0,
        }
    }

    /// Appends a branch; a third one is ignored (no material produces it).
    pub fn push(&mut self, wi: Vec3, weight: Rgb) {
        debug_assert!(self.len < 2, "at most two specular branches");
        if self.len < 2 {
            self.items[self.len] = (wi, weight);
            self.len += 1;
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn as_slice(&self) -> &[(Vec3, Rgb)] {
        &self.items[..self.len]
    }

    pub fn iter(&self) -> std::slice::Iter<'_, (Vec3, Rgb)> {
        self.as_slice().iter()
    }
}

impl<'a> IntoIterator for &'a Branches {
    type Item = &'a (Vec3, Rgb);
    type IntoIter = std::slice::Iter<'a, (Vec3, Rgb)>;

    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

/// Mirror reflection about the shading normal: `(−w.x, −w.y, w.z)`.
#[inline]
pub fn reflect(w: Vec3) -> Vec3 {
    Vec3::new(-w.x, -w.y, w.z)
}

/// Strictly on the same side of the surface (a direction in the plane is on neither).
#[inline]
pub fn same_side(a: Vec3, b: Vec3) -> bool {
    (a.z > 0.0 && b.z > 0.0) || (a.z < 0.0 && b.z < 0.0)
}

impl From<Diffuse> for Material {
    fn from(m: Diffuse) -> Self {
        Material::Diffuse(m)
    }
}

impl From<Mirror> for Material {
    fn from(m: Mirror) -> Self {
        Material::Mirror(m)
    }
}

impl From<Metal> for Material {
    fn from(m: Metal) -> Self {
        Material::Metal(m)
    }
}

impl From<Dielectric> for Material {
    fn from(m: Dielectric) -> Self {
        Material::Dielectric(m)
    }
}

impl From<Pbr> for Material {
    fn from(m: Pbr) -> Self {
        Material::Pbr(m)
    }
}

impl Material {
    /// `f(wo, wi) · |cos θi|`; zero for delta lobes and impossible pairs.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        match self {
            Material::Diffuse(m) => m.eval(wo, wi),
            Material::Metal(m) => m.eval(wo, wi),
            Material::Pbr(m) => m.eval(wo, wi),
            Material::Mirror(_) | Material::Dielectric(_) => Rgb::ZERO,
        }
    }

    /// Solid-angle density with which [`Material::sample`] returns `wi`, for non-delta
    /// lobes; zero for delta lobes.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            Material::Diffuse(m) => m.pdf(wo, wi),
            Material::Metal(m) => m.pdf(wo, wi),
            Material::Pbr(m) => m.pdf(wo, wi),
            Material::Mirror(_) | Material::Dielectric(_) => 0.0,
        }
    }

    /// Samples a direction: `uc ∈ [0,1)` picks a lobe, `u ∈ [0,1)²` the direction.
    /// `None` when nothing is scattered (grazing `wo`, a microfacet reflection below
    /// the horizon, or the measure-zero edge of a warp).
    pub fn sample(&self, wo: Vec3, uc: f32, u: Vec2) -> Option<BsdfSample> {
        match self {
            Material::Diffuse(m) => m.sample(wo, u),
            Material::Mirror(m) => m.sample(wo),
            Material::Metal(m) => m.sample(wo, u),
            Material::Dielectric(m) => m.sample(wo, uc),
            Material::Pbr(m) => m.sample(wo, uc, u),
        }
    }

    /// True when every lobe is a Dirac delta (mirror, dielectric, smooth metal, a `pbr`
    /// smooth metal or smooth fully transmissive dielectric). A `pbr` material can also mix
    /// delta and non-delta lobes: it is then not delta, and flags its delta samples.
    pub fn is_delta(&self) -> bool {
        match self {
            Material::Diffuse(_) => false,
            Material::Mirror(_) | Material::Dielectric(_) => true,
            Material::Metal(m) => m.is_delta(),
            Material::Pbr(m) => m.is_delta(),
        }
    }

    /// The deterministic specular branches for the Whitted integrator: one reflection
    /// for a mirror (weight `reflectance`) and a smooth metal (Schlick Fresnel);
    /// reflection (`F`) and refraction (`(1 − F) tint / η²`) for a dielectric, or only the
    /// reflection (weight 1) under total internal reflection; for `pbr`, its delta lobes
    /// (a smooth specular mirror, the transmission), even when it also has non-delta ones;
    /// none otherwise.
    pub fn specular_branches(&self, wo: Vec3) -> Branches {
        match self {
            Material::Diffuse(_) => Branches::new(),
            Material::Mirror(m) => m.specular_branches(wo),
            Material::Metal(m) => m.specular_branches(wo),
            Material::Dielectric(m) => m.specular_branches(wo),
            Material::Pbr(m) => m.specular_branches(wo),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::chi2::Pcg32;

    fn zoo() -> Vec<Material> {
        let c = Rgb::new(0.9, 0.6, 0.3);
        let mut v = vec![
            Diffuse::new(c).into(),
            Diffuse::new(Rgb::ONE).into(),
            Mirror::new(c).into(),
        ];
        for r in [0.0, 5e-5, 1e-4, 2e-4, 1e-3, 0.05, 0.3, 1.0, 7.0, f32::NAN] {
            v.push(Metal::new(c, r).into());
            v.push(Metal::new(Rgb::ONE, r).into());
        }
        for ior in [
            1.0,
            1.0001,
            1.5,
            2.4,
            0.6,
            0.0,
            1e-9,
            1e9,
            f32::INFINITY,
            f32::NAN,
        ] {
            v.push(Dielectric::new(ior, c).into());
        }
        for r in [0.0, 0.005, 0.01, 0.3, 1.0, f32::NAN] {
            for m in [0.0, 0.5, 1.0] {
                v.push(Pbr::new(c, m, r).into());
                v.push(
                    Pbr {
                        transmission: 1.0,
                        ..Pbr::new(Rgb::ONE, m, r)
                    }
                    .into(),
                );
            }
            v.push(
                Pbr {
                    specular: 0.0,
                    ..Pbr::new(c, 0.0, r)
                }
                .into(),
            );
            v.push(
                Pbr {
                    transmission: 0.5,
                    ior: 2.4,
                    specular_color: Rgb::new(2.0, 0.0, 1.0),
                    ..Pbr::new(Rgb::ZERO, 0.2, r)
                }
                .into(),
            );
        }
        v
    }

    /// A material whose samples (and eval, pdf) may reach through the surface.
    fn transmits(m: &Material) -> bool {
        matches!(m, Material::Dielectric(_))
            || matches!(m, Material::Pbr(p) if p.transmission > 0.0)
    }

    /// A material that may mix delta and non-delta lobes (a smooth `pbr` with a diffuse
    /// part): its samples' `delta` flag need not equal `is_delta`.
    fn mixes_delta(m: &Material) -> bool {
        matches!(m, Material::Pbr(_))
    }

    /// Unit directions including every edge case the integrators can produce.
    fn directions(rng: &mut Pcg32) -> Vec<Vec3> {
        let mut v = vec![
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            -Vec3::X,
            Vec3::Y,
            Vec3::new(0.6, 0.8, 0.0),
            Vec3::new(1.0, 0.0, 1e-7).normalize(),
            Vec3::new(1.0, 0.0, -1e-7).normalize(),
            Vec3::new(1.0, 0.0, 1e-20),
            Vec3::new(0.0, 1.0, -1e-30),
            Vec3::new(1e-7, 0.0, 1.0).normalize(),
            Vec3::new(0.0, -1e-20, -1.0),
            Vec3::new(0.6, 0.8, 1e-4),
        ];
        for _ in 0..150 {
            v.push(rng.next_dir());
        }
        v
    }

    fn assert_finite_rgb(c: Rgb, what: &str) {
        assert!(c.is_finite() && c.cmpge(Rgb::ZERO).all(), "{what}: {c}");
    }

    /// No function may return NaN or infinity (or negative values) for any unit input:
    /// random and edge-case pairs, `wi == wo`, `wi == −wo`, `wi` = mirror of `wo`,
    /// `wi.z == 0`, exactly grazing `wo`, and `u`, `uc` at the ends of `[0, 1]`.
    #[test]
    fn degenerate_inputs_never_produce_nan() {
        let mut rng = Pcg32::new(99, 7);
        let dirs = directions(&mut rng);
        let us = [
            Vec2::ZERO,
            Vec2::ONE,
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.5, 0.5),
            Vec2::new(0.999_999_9, 0.999_999_9),
            Vec2::new(0.25, 1.0),
            Vec2::new(0.5, 0.0),
        ];
        let mut checked = 0usize;
        for m in zoo() {
            for &wo in &dirs {
                let mut wis = vec![
                    wo,
                    -wo,
                    reflect(wo),
                    Vec3::new(wo.y, -wo.x, 0.0).normalize(),
                ];
                wis.extend(dirs.iter().step_by(7));
                for wi in wis {
                    if !wi.is_finite() {
                        continue;
                    }
                    assert_finite_rgb(m.eval(wo, wi), &format!("eval {m:?} {wo} {wi}"));
                    let p = m.pdf(wo, wi);
                    assert!(p.is_finite() && p >= 0.0, "pdf {m:?} {wo} {wi}: {p}");
                    if !same_side(wo, wi) && !transmits(&m) {
                        assert_eq!(m.eval(wo, wi), Rgb::ZERO, "{m:?} {wo} {wi}");
                        assert_eq!(p, 0.0);
                    }
                    checked += 1;
                }
                let mut samples: Vec<(f32, Vec2)> = us.iter().map(|&u| (0.5, u)).collect();
                samples.extend([0.0, 1.0, 0.999_999_9, 0.04].map(|uc| (uc, Vec2::splat(0.3))));
                samples.extend((0..20).map(|_| (rng.next_f32(), rng.next_vec2())));
                for (uc, u) in samples {
                    if let Some(s) = m.sample(wo, uc, u) {
                        let what = format!("sample {m:?} {wo} {uc} {u}: {s:?}");
                        assert!(
                            s.wi.is_finite() && (s.wi.length() - 1.0).abs() < 1e-3,
                            "{what}"
                        );
                        assert_finite_rgb(s.weight, &what);
                        assert!(s.pdf.is_finite() && s.pdf > 0.0, "{what}");
                        if mixes_delta(&m) {
                            assert!(s.delta || !m.is_delta(), "{what}");
                        } else {
                            assert_eq!(s.delta, m.is_delta(), "{what}");
                        }
                        assert!(wo.z != 0.0, "{what}");
                        if !transmits(&m) {
                            assert!(same_side(wo, s.wi), "{what}");
                        }
                        if !s.delta {
                            assert_eq!(s.pdf, m.pdf(wo, s.wi), "{what}");
                        }
                    }
                }
                let b = m.specular_branches(wo);
                assert!(b.len() <= 2);
                if mixes_delta(&m) {
                    assert!(!m.is_delta() || wo.z == 0.0 || !b.is_empty(), "{m:?} {wo}");
                } else {
                    assert_eq!(b.is_empty(), !m.is_delta() || wo.z == 0.0, "{m:?} {wo}");
                }
                for &(wi, w) in &b {
                    assert!(wi.is_finite() && (wi.length() - 1.0).abs() < 1e-3);
                    assert_finite_rgb(w, &format!("branch {m:?} {wo}"));
                }
            }
        }
        assert!(checked > 10_000);
    }

    /// The same checks on 20k random (wo, wi, uc, u) per material, with a third of the
    /// directions pushed to within 1e-6 of the horizon.
    #[test]
    fn random_inputs_never_produce_nan() {
        let mut rng = Pcg32::new(100, 7);
        let graze = |rng: &mut Pcg32| {
            let mut w = rng.next_dir();
            if rng.next_f32() < 0.33 {
                w.z *= 1e-6;
                w = w.normalize();
            }
            w
        };
        for m in zoo() {
            for _ in 0..20_000 {
                let (wo, wi) = (graze(&mut rng), graze(&mut rng));
                assert_finite_rgb(m.eval(wo, wi), &format!("eval {m:?} {wo} {wi}"));
                assert!(m.pdf(wo, wi).is_finite());
                if let Some(s) = m.sample(wo, rng.next_f32(), rng.next_vec2()) {
                    let what = format!("sample {m:?} {wo}: {s:?}");
                    assert!(
                        s.wi.is_finite() && (s.wi.length() - 1.0).abs() < 1e-3,
                        "{what}"
                    );
                    assert_finite_rgb(s.weight, &what);
                    assert!(s.pdf.is_finite() && s.pdf > 0.0, "{what}");
                }
                for &(wi, w) in &m.specular_branches(wo) {
                    assert!(wi.is_finite());
                    assert_finite_rgb(w, "branch");
                }
            }
        }
    }

    #[test]
    fn branches_collect_and_iterate() {
        let mut b = Branches::new();
        assert!(b.is_empty() && b.iter().next().is_none());
        b.push(Vec3::Z, Rgb::ONE);
        b.push(-Vec3::Z, Rgb::splat(0.5));
        assert_eq!(b.len(), 2);
        let weights: Vec<f32> = (&b).into_iter().map(|&(_, w)| w.x).collect();
        assert_eq!(weights, vec![1.0, 0.5]);
        assert_eq!(Branches::default(), Branches::new());
    }

    #[test]
    fn dispatch_matches_the_variants() {
        let c = Rgb::new(0.9, 0.6, 0.3);
        assert!(!Material::from(Diffuse::new(c)).is_delta());
        assert!(Material::from(Mirror::new(c)).is_delta());
        assert!(Material::from(Metal::new(c, 0.0)).is_delta());
        assert!(!Material::from(Metal::new(c, 0.2)).is_delta());
        assert!(Material::from(Dielectric::new(1.5, c)).is_delta());
        let wo = Vec3::new(0.0, 0.6, 0.8);
        assert_eq!(
            Material::from(Dielectric::new(1.5, c))
                .specular_branches(wo)
                .len(),
            2
        );
        assert_eq!(
            Material::from(Metal::new(c, 0.0))
                .specular_branches(wo)
                .len(),
            1
        );
        assert_eq!(
            Material::from(Metal::new(c, 0.5))
                .specular_branches(wo)
                .len(),
            0
        );
    }
}
