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
//!   for smooth surfaces (`wm` = the normal) this is the specification's
//!   `F(F0, F90, ·)` with `F0 = mix(F0_d, base_color, metallic)`,
//!   `F90 = mix(F90_d, 1, metallic)` (Schlick is linear in `F0` and `F90`);
//! - the dielectric base, weighted by `1 − max_rgb(F(F0_d, F90_d, c))` (the `fresnel_mix`
//!   of `KHR_materials_specular`) and by `1 − metallic`: `(1 − transmission) · base_color
//!   / π` (Lambert) plus `transmission ·` a refraction through the interface of index
//!   `ior`, tinted by `base_color`, with the radiance scaling `1 / η²` of [`Dielectric`]:
//!   GGX microfacet transmission (Walter et al. 2007, as pbrt-v4) for a rough surface,
//!   the base's Fresnel weight standing in for the microfacet's `1 − F`; Snell's direction
//!   for a smooth one (where refraction is impossible — total internal reflection from
//!   inside — the smooth share is a mirror reflection, untinted; a rough facet that
//!   reflects totally loses its share).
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
//! is used as it is (no clamp is needed: [`Ggx`] is stable down to 1e-4), for the
//! reflection and the transmission alike. A material is [`is_delta`](Pbr::is_delta) only
//! when every lobe is a delta: a smooth metal (`metallic = 1`, a Schlick mirror with
//! `F0 = base_color`) or a smooth fully transmissive dielectric (as [`Dielectric`], with
//! Schlick instead of the exact Fresnel). A smooth material with a diffuse part mixes delta
//! and non-delta lobes: `eval` and `pdf` cover the non-delta ones, and `sample` returns
//! delta samples flagged `delta` with the lobe's probability as `pdf`, which the path
//! tracer handles per sample.
//!
//! With `specular = 0` and `metallic = 0` (and no transmission) the material is exactly
//! [`Diffuse`](super::Diffuse) with `albedo = base_color`: the same `eval`, `pdf` and
//! `sample`, bit for bit (tested).
//!
//! # Sampling
//! One lobe is chosen by `uc` in proportion to its weight at `wo`: specular `max_rgb` of
//! its Fresnel at `c` (at least 1e-3 when the lobe exists), diffuse `max_rgb` of its
//! factor, transmission likewise. The specular lobe draws visible normals (Heitz 2018,
//! through [`Ggx::sample_reflection`]), the diffuse lobe a cosine-weighted direction, the
//! rough transmission a visible normal through which `wo` refracts; `pdf` is the mixture
//! `p_d · cos θi / π + p_s · D_wo(wm) / (4 wo·wm)` on `wo`'s side (the transmission's
//! `p_t D_wo(wm) |wi·wm| / d²` on the other) and the weight is `eval / pdf` of the
//! mixture (one-sample MIS of the lobes).
//!
//! Parameters are clamped into range (`metallic`, `roughness`, `specular`, `transmission`
//! and `base_color` to `[0, 1]`, `specular_color` to at least 0, `ior` as
//! [`Dielectric::eta`]); a NaN factor means 0 (`metallic`, `transmission`) or 1
//! (`roughness`, `specular`). The scene builder rejects such values before they get here;
//! the clamps guard textured values.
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
    /// The rough lobes' distribution (reflection and transmission); `None` when smooth.
    ggx: Option<Ggx>,
    /// Whether the specular lobe exists at all (`F0` or `F90` nonzero).
    specular: bool,
    /// `(1 − metallic)(1 − transmission) w base_color`, `w` the base's Fresnel weight.
    kd: Rgb,
    /// The transmitted direction of `wo`, its weight `(1 − metallic) transmission w
    /// base_color / η²` and `η²`; under total internal reflection the mirror direction,
    /// `(1 − metallic) transmission w` (untinted) and 1. `None` without transmission.
    transmitted: Option<(Vec3, Rgb, f32)>,
    /// `(1 − metallic) transmission w base_color`, the rough transmission's factor.
    kt: Rgb,
    /// `η = η_t / η_i` across the surface as seen from `wo` (`ior` from outside).
    eta: f32,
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

/// A rough transmission pair and its `η²`.
struct Transmission {
    pair: Pair,
    eta2: f32,
}

/// Refracts `w` (on `n`'s side, `w·n > 0`) through a facet of normal `n` into the medium of
/// relative index `eta = η_t / η_i`; `None` under total internal reflection or when the
/// result does not leave through the other side of the macro surface.
fn refract_about(w: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = w.dot(n);
    if cos_i.is_nan() || cos_i <= 0.0 {
        return None;
    }
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t.is_nan() || sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let wt = (n * (cos_i / eta - cos_t) - w / eta).try_normalize()?;
    (wt.z < 0.0).then_some(wt)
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
        let transmits = (1.0 - m) * t > 0.0;
        let rough = self.distribution().is_some();
        !(diffuse || rough && (specular || transmits))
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
        let kt = base * share;
        let ggx = self.distribution();
        let eta = if wo.z > 0.0 {
            self.eta()
        } else {
            1.0 / self.eta()
        };
        let smooth = ggx.is_none();
        let transmitted = (share > 0.0 && smooth).then(|| match refract(wo, self.eta()) {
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
        let w_t = match transmitted {
            Some((_, k, eta2)) => max_rgb(k) * eta2,
            None if share > 0.0 => max_rgb(kt),
            None => 0.0,
        };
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
            ggx,
            specular,
            kd,
            transmitted,
            kt,
            eta,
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

    /// The rough transmission for `wo` above and `wi` below the surface (Walter et al.
    /// 2007, as pbrt-v4's dielectric BTDF): with the generalised half vector
    /// `wm ∝ wo + η wi` (facing up) and `d = wi·wm + wo·wm / η`,
    /// `f|cos θi| = kt D G2 |wi·wm| (wo·wm) / (cos θo d²) / η²` (`kt` in place of the
    /// microfacet's `1 − F`, and the radiance scaling `1 / η²`), sampled as visible normals
    /// refracted: `pdf = p_t D_wo(wm) |wi·wm| / d²`.
    fn transmission(&self, l: &Lobes, wo: Vec3, wi: Vec3) -> Option<Transmission> {
        let ggx = l.ggx.as_ref()?;
        if !(l.p_t > 0.0 && wo.z > 0.0 && wi.z < 0.0) {
            return None;
        }
        let eta = l.eta;
        let wm = (wo + wi * eta).try_normalize()?;
        let wm = if wm.z < 0.0 { -wm } else { wm };
        let (cos_om, cos_im) = (wo.dot(wm), wi.dot(wm));
        if !(cos_om > 0.0 && cos_im < 0.0) {
            return None; // a back-facing microfacet
        }
        let den = cos_im + cos_om / eta;
        let den2 = den * den;
        if den2.is_nan() || den2 <= 0.0 {
            return None;
        }
        let eta2 = eta * eta;
        let f = ggx.d(wm) * ggx.g2(wo, wi) * (-cos_im * cos_om) / (wo.z * den2) / eta2;
        let value = l.kt * f;
        let pdf = l.p_t * ggx.pdf_visible(wo, wm) * (-cos_im) / den2;
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let weight = value / pdf;
        (value.is_finite() && weight.is_finite()).then_some(Transmission {
            pair: Pair { value, pdf, weight },
            eta2,
        })
    }

    /// The non-delta lobes for any `wo`, `wi`: the reflection side (diffuse, rough
    /// specular) or the rough transmission, in the frame mirrored so that `wo` is above.
    fn non_delta(&self, wo: Vec3, wi: Vec3) -> Option<Pair> {
        if wo.z == 0.0 || wi.z == 0.0 || wo.is_nan() || wi.is_nan() {
            return None;
        }
        let l = self.lobes(wo);
        let (o, i) = if wo.z < 0.0 {
            (flip_z(wo), flip_z(wi))
        } else {
            (wo, wi)
        };
        if i.z > 0.0 {
            self.pair(&l, o, i)
        } else {
            self.transmission(&l, o, i).map(|t| t.pair)
        }
    }

    /// `f(wo, wi) |cos θi|` of the non-delta lobes (diffuse, rough specular, rough
    /// transmission).
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        self.non_delta(wo, wi).map_or(Rgb::ZERO, |p| p.value)
    }

    /// The density with which [`Pbr::sample`] returns `wi` from its non-delta lobes.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.non_delta(wo, wi).map_or(0.0, |p| p.pdf)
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
        } else if uc < l.p_s + l.p_t {
            if let Some((wt, k, eta2)) = l.transmitted {
                return delta(wt, k / l.p_t, l.p_t, eta2);
            }
            let wm = l.ggx.as_ref()?.sample_visible(wo_up, u)?;
            let wi_up = refract_about(wo_up, wm, l.eta)?;
            let t = self.transmission(&l, wo_up, wi_up)?;
            return Some(BsdfSample {
                wi: back(wi_up),
                weight: t.pair.weight,
                pdf: t.pair.pdf,
                delta: false,
                eta2: t.eta2,
            });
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
mod tests;
