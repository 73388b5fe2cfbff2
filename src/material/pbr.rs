//! `pbr`: the glTF 2.0 metallic-roughness material (the glTF specification's Appendix B)
//! with the extensions `KHR_materials_specular`, `KHR_materials_ior` and
//! `KHR_materials_transmission`. Two-sided like the other opaque materials; the
//! transmitted lobe reads the side from the sign of `wo.z` as [`Dielectric`] does.
//!
//! # The BSDF
//! With `α = roughness²` (GGX width), `c = |cos θo|` and Schlick's
//! `F(F0, F90, cos) = F0 + (F90 − F0)(1 − cos)⁵`:
//!
//! - dielectric `F0_d = min(((ior − 1)/(ior + 1))² · specular_color, 1) · specular`,
//!   `F90_d = specular` (0.04 and 1 for the defaults, as the core specification);
//! - `F0 = mix(F0_d, base_color, metallic)`, `F90 = mix(F90_d, 1, metallic)`;
//! - specular: the GGX microfacet BRDF of [`Ggx`] (height-correlated Smith `G2`) times
//!   the Fresnel `(1 − metallic) F(F0_d, F90_d, c) + metallic F(base_color, 1, wo·wm)`;
//!   at normal incidence and for smooth surfaces this is the specification's
//!   `F(F0, F90, ·)` with `F0 = mix(F0_d, base_color, metallic)`,
//!   `F90 = mix(F90_d, 1, metallic)` (Schlick is linear in `F0` and `F90`);
//! - the dielectric base, weighted by `1 − max_rgb(F(F0_d, F90_d, c))` (the `fresnel_mix`
//!   of `KHR_materials_specular`) and by `1 − metallic`: `(1 − transmission) · base_color
//!   / π` (Lambert) plus `transmission ·` a smooth refraction through the interface of
//!   index `ior`, tinted by `base_color` (weight `base_color / η²`, the radiance scaling
//!   of [`Dielectric`]; where refraction is impossible — total internal reflection from
//!   inside — that share is a mirror reflection, untinted).
//!
//! **Where the dielectric Fresnel is evaluated.** The specification evaluates
//! `fresnel_mix` at `V·H`, `H` the half vector of `wo` and `wi`, for the specular layer
//! and the diffuse base alike. That form gains energy at grazing incidence: a smooth white
//! dielectric at 87° reflects about 0.78 specularly while the `V·H`-weighted Lambert base
//! still returns about 0.95. This material evaluates the dielectric Fresnel at the macro
//! normal, `c`, for both the base's weight and the dielectric specular layer, so that a
//! white dielectric returns `F_d E + (1 − max F_d) ≤ 1` exactly (`E ≤ 1` is the GGX
//! lobe's white albedo); keeping `V·H` in the layer alone still gains about 0.1% at
//! moderate roughness (Jensen: `F` is convex), which the white furnace test caught. The
//! metal part, which has no base under it, keeps `F` at `wo·wm` as specified. The base's
//! weight depends on `wo` only, so the diffuse part is not reciprocal (an albedo-scaling
//! approximation, as in Mitsuba's and Blender's principled BSDFs).
//!
//! **Smooth and rough.** A roughness below 0.01 (`α` below [`Ggx::MIN_ALPHA`] = 1e-4) is
//! smooth: the specular lobe is a delta mirror weighted by its Fresnel at `c`. Otherwise `α`
//! is used as it is (no clamp is needed: [`Ggx`] is stable down to 1e-4). The transmitted
//! lobe is always smooth: **roughness does not blur transmission** (rough refraction is
//! not implemented). A material is [`is_delta`](Pbr::is_delta) only when every lobe is a
//! delta: a smooth metal (`metallic = 1`, a Schlick mirror with `F0 = base_color`) or a
//! smooth fully transmissive dielectric (as [`Dielectric`], with Schlick instead of the
//! exact Fresnel). Otherwise delta and non-delta lobes mix: `eval` and `pdf` cover the
//! non-delta ones, and `sample` returns delta samples flagged `delta` with the lobe's
//! probability as `pdf`, which the path tracer handles per sample.
//!
//! With `specular = 0` and `metallic = 0` (and no transmission) the material is exactly
//! [`Diffuse`](super::Diffuse) with `albedo = base_color`: the same `eval`, `pdf` and
//! `sample`, bit for bit (tested).
//!
//! # Sampling
//! One lobe is chosen by `uc` in proportion to its weight at `wo`: specular
//! `max_rgb` of its Fresnel at `c` (at least 1e-3 when the lobe exists), diffuse `max_rgb` of its
//! factor, transmission likewise. The specular lobe draws visible normals (Heitz 2018,
//! through [`Ggx::sample_reflection`]), the diffuse lobe a cosine-weighted direction; `pdf`
//! is the mixture `p_d · cos θi / π + p_s · D_wo(wm) / (4 wo·wm)` and the weight is
//! `eval / pdf` of the mixture (one-sample MIS of the two).
//!
//! Parameters are clamped into range (`metallic`, `roughness`, `specular`, `transmission`
//! to `[0, 1]`, colours to `[0, 1]`, `ior` as [`Dielectric::eta`]); NaN means the default.
//!
//! ```toml
//! [materials.plastic]
//! type = "pbr"
//! base_color = [0.8, 0.1, 0.1]
//! metallic = 0.0
//! roughness = 0.4
//! ```
use super::dielectric::{Dielectric, refract};
use super::microfacet::Ggx;
use super::{Branches, BsdfSample, fresnel, reflect, same_side};
use crate::math::Rgb;
use crate::math::sampling::{cos_hemisphere, cos_hemisphere_pdf};
use glam::{Vec2, Vec3};

/// The glTF metallic-roughness material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pbr {
    /// Linear RGB: the diffuse albedo, the metal's `F0`, the transmission tint.
    pub base_color: Rgb,
    /// 0 dielectric, 1 metal; values between mix the two.
    pub metallic: f32,
    /// Perceptual roughness; the GGX width is its square.
    pub roughness: f32,
    /// `KHR_materials_specular` factor: scales the dielectric Fresnel (0 = no specular).
    pub specular: f32,
    /// `KHR_materials_specular` colour: tints the dielectric `F0`.
    pub specular_color: Rgb,
    /// `KHR_materials_ior`: the dielectric's index of refraction.
    pub ior: f32,
    /// `KHR_materials_transmission`: the share of the dielectric base that refracts.
    pub transmission: f32,
}

/// The smallest selection weight of an existing specular lobe, so that directions where
/// `F(c)` vanishes (a black metal seen head-on) are still sampled where `eval` is not zero.
const MIN_SPECULAR_WEIGHT: f32 = 1e-3;

/// Mirrors a direction through the surface plane.
#[inline]
fn flip_z(w: Vec3) -> Vec3 {
    Vec3::new(w.x, w.y, -w.z)
}

#[inline]
fn max_rgb(c: Rgb) -> f32 {
    c.max_element()
}

/// A parameter clamped to `[0, 1]`, NaN replaced by `default`.
#[inline]
fn unit(x: f32, default: f32) -> f32 {
    if x.is_nan() {
        default
    } else {
        x.clamp(0.0, 1.0)
    }
}

/// A colour clamped to `[0, 1]` per channel (NaN channels become 0).
#[inline]
fn unit_rgb(c: Rgb) -> Rgb {
    c.max(Rgb::ZERO).min(Rgb::ONE)
}

/// Everything that depends on `wo` only: the lobes' factors and selection probabilities.
struct Lobes {
    /// `(1 − metallic) F(F0_d, F90_d, c)`: the dielectric part of the specular Fresnel.
    fd: Rgb,
    /// `metallic` and `base_color`: the metal part is `metallic F(base_color, 1, wo·wm)`.
    metallic: f32,
    base: Rgb,
    /// The rough specular lobe's distribution; `None` when smooth (a delta mirror).
    ggx: Option<Ggx>,
    /// Whether the specular lobe exists at all (`F0` or `F90` nonzero).
    specular: bool,
    /// `(1 − metallic)(1 − transmission) w base_color`, `w` the base's Fresnel weight.
    kd: Rgb,
    /// The transmitted direction of `wo`, its weight `(1 − metallic) transmission w
    /// base_color / η²` and `η²`; under total internal reflection the mirror direction,
    /// `(1 − metallic) transmission w` (untinted) and 1. `None` without transmission.
    transmitted: Option<(Vec3, Rgb, f32)>,
    /// Selection probabilities of the specular, diffuse and transmitted lobes.
    p_s: f32,
    p_d: f32,
    p_t: f32,
}

impl Lobes {
    /// The specular lobe's Fresnel for a microfacet at `cos_om = wo·wm`.
    #[inline]
    fn fresnel(&self, cos_om: f32) -> Rgb {
        self.fd + fresnel::schlick(self.base, cos_om) * self.metallic
    }
}

/// `f|cos θi|`, the mixture density and their ratio for a non-delta pair.
struct Pair {
    value: Rgb,
    pdf: f32,
    weight: Rgb,
}

impl Pbr {
    /// A material with the extensions at their defaults (`specular` 1, `specular_color`
    /// white, `ior` 1.5, no transmission).
    pub fn new(base_color: Rgb, metallic: f32, roughness: f32) -> Self {
        Pbr {
            base_color,
            metallic,
            roughness,
            specular: 1.0,
            specular_color: Rgb::ONE,
            ior: 1.5,
            transmission: 0.0,
        }
    }

    /// The same material with roughness and metallic multiplied by a texture's G and B
    /// channels (the glTF `metallicRoughnessTexture` convention).
    pub fn with_metallic_roughness(&self, roughness: f32, metallic: f32) -> Self {
        Pbr {
            roughness: self.roughness * roughness,
            metallic: self.metallic * metallic,
            ..*self
        }
    }

    /// The index actually used for Fresnel and refraction (as [`Dielectric::eta`]).
    #[inline]
    fn eta(&self) -> f32 {
        Dielectric::new(self.ior, Rgb::ONE).eta()
    }

    /// The GGX width `roughness²`, or `None` when smooth (below [`Ggx::MIN_ALPHA`]).
    #[inline]
    fn distribution(&self) -> Option<Ggx> {
        let r = unit(self.roughness, 1.0);
        let alpha = r * r;
        (alpha >= Ggx::MIN_ALPHA).then(|| Ggx::new(alpha))
    }

    /// The dielectric `F0_d` and `F90_d`.
    #[inline]
    fn dielectric_f0_f90(&self) -> (Rgb, f32) {
        let eta = self.eta();
        let r = (eta - 1.0) / (eta + 1.0);
        let s = unit(self.specular, 1.0);
        // The colour may exceed 1 (`KHR_materials_specular`); the product is clamped.
        let color = self.specular_color.max(Rgb::ZERO).min(Rgb::splat(f32::MAX));
        let f0 = (color * (r * r)).min(Rgb::ONE) * s;
        (f0, s)
    }

    /// True when every lobe is a Dirac delta: no diffuse lobe (metallic or fully
    /// transmissive) and a smooth or absent specular lobe.
    pub fn is_delta(&self) -> bool {
        let m = unit(self.metallic, 0.0);
        let t = unit(self.transmission, 0.0);
        let diffuse = (1.0 - m) * (1.0 - t) > 0.0;
        let (f0_d, f90_d) = self.dielectric_f0_f90();
        let specular = m > 0.0 || max_rgb(f0_d) > 0.0 || f90_d > 0.0;
        let rough_specular = specular && self.distribution().is_some();
        !(diffuse || rough_specular)
    }

    /// The lobes seen from `wo` (any side, `wo.z != 0`).
    fn lobes(&self, wo: Vec3) -> Lobes {
        let base = unit_rgb(self.base_color);
        let m = unit(self.metallic, 0.0);
        let t = unit(self.transmission, 0.0);
        let c = wo.z.abs();
        let (f0_d, f90_d) = self.dielectric_f0_f90();
        let f0 = f0_d * (1.0 - m) + base * m;
        let f90 = f90_d * (1.0 - m) + m;
        let specular = max_rgb(f0) > 0.0 || f90 > 0.0;
        // The dielectric base's share: 1 − max F_d(c), then the metal's and transmission's.
        let f_d = fresnel::schlick_f90(f0_d, f90_d, c);
        let w = 1.0 - max_rgb(f_d);
        let fd = f_d * (1.0 - m);
        let kd = base * ((1.0 - m) * (1.0 - t) * w);
        let share = (1.0 - m) * t * w;
        let transmitted = (share > 0.0).then(|| match refract(wo, self.eta()) {
            Some((wt, eta)) => {
                let eta2 = eta * eta;
                (wt, base * (share / eta2), eta2)
            }
            None => (reflect(wo), Rgb::splat(share), 1.0),
        });
        let w_s = if specular {
            max_rgb(fd + fresnel::schlick(base, c) * m).max(MIN_SPECULAR_WEIGHT)
        } else {
            0.0
        };
        let w_d = max_rgb(kd);
        // The transmitted lobe's weight before the radiance scaling 1/η².
        let w_t = transmitted.map_or(0.0, |(_, k, eta2)| max_rgb(k) * eta2);
        let sum = w_s + w_d + w_t;
        let (p_s, p_d, p_t) = if sum > 0.0 && sum.is_finite() {
            (w_s / sum, w_d / sum, w_t / sum)
        } else {
            // Nothing scatters: sample the (zero) diffuse lobe, as a black Lambertian does.
            (0.0, 1.0, 0.0)
        };
        Lobes {
            fd,
            metallic: m,
            base,
            ggx: self.distribution(),
            specular,
            kd,
            transmitted,
            p_s,
            p_d,
            p_t,
        }
    }

    /// The non-delta lobes for `wo`, `wi` both strictly above the surface.
    ///
    /// The diffuse value is `kd · cos θi / π` and the weight `kd (pd / pdf) + spec / pdf`,
    /// so that without a specular lobe (`p_d = 1`) they are exactly those of a Lambertian.
    fn pair(&self, l: &Lobes, wo: Vec3, wi: Vec3) -> Option<Pair> {
        if !(wo.z > 0.0 && wi.z > 0.0) {
            return None;
        }
        let pd = cos_hemisphere_pdf(wi.z);
        let mut value = l.kd * pd;
        let mut pdf = 0.0;
        if l.p_d > 0.0 {
            pdf += l.p_d * pd;
        }
        let mut spec = None;
        if l.specular
            && l.p_s > 0.0
            && let Some(ggx) = &l.ggx
            && let Some(r) = ggx.reflection(wo, wi)
        {
            let s = l.fresnel(wo.dot(r.wm)) * r.value;
            value += s;
            pdf += l.p_s * r.pdf;
            spec = Some(s);
        }
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let mut weight = l.kd * (pd / pdf);
        if let Some(s) = spec {
            weight += s / pdf;
        }
        (value.is_finite() && weight.is_finite()).then_some(Pair { value, pdf, weight })
    }

    /// `wo` and `wi` mirrored into the upper hemisphere when `wo` is below (two-sided);
    /// `None` unless they are strictly on the same side.
    #[inline]
    fn upper(wo: Vec3, wi: Vec3) -> Option<(Vec3, Vec3)> {
        if !same_side(wo, wi) {
            return None;
        }
        Some(if wo.z < 0.0 {
            (flip_z(wo), flip_z(wi))
        } else {
            (wo, wi)
        })
    }

    /// `f(wo, wi) |cos θi|` of the non-delta lobes (diffuse and rough specular).
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        Self::upper(wo, wi)
            .and_then(|(o, i)| self.pair(&self.lobes(wo), o, i))
            .map_or(Rgb::ZERO, |p| p.value)
    }

    /// The density with which [`Pbr::sample`] returns `wi` from its non-delta lobes.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        Self::upper(wo, wi)
            .and_then(|(o, i)| self.pair(&self.lobes(wo), o, i))
            .map_or(0.0, |p| p.pdf)
    }

    /// Picks a lobe with `uc` and draws its direction with `u`.
    pub fn sample(&self, wo: Vec3, uc: f32, u: Vec2) -> Option<BsdfSample> {
        if wo.z == 0.0 || wo.is_nan() {
            return None;
        }
        let l = self.lobes(wo);
        let flip = wo.z < 0.0;
        let wo_up = if flip { flip_z(wo) } else { wo };
        let back = |w: Vec3| if flip { flip_z(w) } else { w };
        let delta = |wi: Vec3, weight: Rgb, pdf: f32, eta2: f32| {
            (weight.is_finite() && pdf > 0.0).then_some(BsdfSample {
                wi,
                weight,
                pdf,
                delta: true,
                eta2,
            })
        };
        let wi_up = if uc < l.p_s {
            match &l.ggx {
                None => {
                    let f = l.fresnel(wo_up.z);
                    return delta(reflect(wo), f / l.p_s, l.p_s, 1.0);
                }
                Some(ggx) => ggx.sample_reflection(wo_up, u)?,
            }
        } else if uc < l.p_s + l.p_t
            && let Some((wt, k, eta2)) = l.transmitted
        {
            return delta(wt, k / l.p_t, l.p_t, eta2);
        } else {
            cos_hemisphere(u)
        };
        let p = self.pair(&l, wo_up, wi_up)?;
        Some(BsdfSample {
            wi: back(wi_up),
            weight: p.weight,
            pdf: p.pdf,
            delta: false,
            eta2: 1.0,
        })
    }

    /// The delta lobes with their full weights (not divided by a probability): the
    /// smooth specular mirror (`F(F0, F90, c)`) and the transmission; a transmission
    /// under total internal reflection joins the mirror branch. None for exactly grazing
    /// `wo`.
    pub fn specular_branches(&self, wo: Vec3) -> Branches {
        let mut b = Branches::new();
        if wo.z == 0.0 || wo.is_nan() {
            return b;
        }
        let l = self.lobes(wo);
        let mut mirror = (l.specular && l.ggx.is_none()).then(|| l.fresnel(wo.z.abs()));
        let mut refracted = None;
        match l.transmitted {
            // Total internal reflection: the transmitted share is reflected.
            Some((wt, k, _)) if same_side(wt, wo) => {
                mirror = Some(mirror.unwrap_or(Rgb::ZERO) + k);
            }
            Some((wt, k, _)) => refracted = Some((wt, k)),
            None => {}
        }
        if let Some(f) = mirror {
            b.push(reflect(wo), f);
        }
        if let Some((wt, k)) = refracted {
            b.push(wt, k);
        }
        b
    }
}

#[cfg(test)]
mod tests {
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
                    assert!(same_side(wo, s.wi));
                    assert_eq!(s.pdf, m.pdf(wo, s.wi));
                    let ratio = m.eval(wo, s.wi) / s.pdf;
                    let err = (ratio - s.weight).abs().max_element();
                    assert!(err <= 1e-4 * s.weight.max_element().max(1.0), "{r}: {s:?}");
                }
                let (has_rough, has_smooth) = (r >= 0.01 || t < 1.0, r < 0.01 || t > 0.0);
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
}
