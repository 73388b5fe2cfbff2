//! Lights: the closed set of point, spot, directional and area lights and the environment
//! map, plus light selection.
//!
//! Area lights are emissive shapes (quads, spheres, meshes) sampled uniformly by area. Each
//! light carries a sample count used by the Whitted integrator, which stratifies its samples.
//! Point, spot and directional lights are delta lights (glTF's `KHR_lights_punctual`). An
//! emitting environment map is a light at infinity ([`EnvLight`]), sampled by its pixels.
pub mod area;
#[cfg(test)]
mod area_chi2;
pub mod directional;
pub mod distribution;
pub mod distribution2d;
pub mod environment;
pub mod envmap;
pub mod lanes;
pub mod point;
pub mod spot;

pub use area::{AreaLight, EmitterShape};
pub use directional::DirectionalLight;
pub use distribution::Distribution1D;
pub use distribution2d::Distribution2D;
pub use environment::{EnvLight, Environment};
pub use envmap::EnvMap;
pub use point::PointLight;
pub use spot::SpotLight;

use crate::math::Rgb;
use glam::{Vec2, Vec3};

/// The light types.
pub enum Light {
    Point(PointLight),
    Area(AreaLight),
    Spot(SpotLight),
    Directional(DirectionalLight),
    /// An emitting environment map.
    Environment(EnvLight),
}

/// A sampled light point as seen from a reference point.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// The point on the light (its position for point lights; for a light at infinity, whose
    /// `dist` is infinite, the direction `wi`).
    pub p: Vec3,
    /// The light's unit surface normal at `p` (zero for point lights).
    pub n: Vec3,
    /// Unit direction from the reference point to `p`.
    pub wi: Vec3,
    /// Distance to `p`; infinite for a light at infinity (the environment, a directional
    /// light, whose `p` is the reference point itself), whose shadow ray has no end.
    pub dist: f32,
    /// Incident radiance (area), intensity / dist² (point, times the falloff for spot) or
    /// irradiance (directional).
    pub li: Rgb,
    /// Solid-angle density of this sample; 1 for delta lights.
    pub pdf: f32,
    pub delta: bool,
}

impl Light {
    /// Samples the light from `p_ref` with the square sample `u`. `None` when the sample
    /// carries no light (the back of a one-sided emitter, a degenerate configuration).
    #[inline(always)]
    pub fn sample(&self, p_ref: Vec3, u: Vec2) -> Option<LightSample> {
        match self {
            Light::Point(l) => l.sample(p_ref),
            Light::Area(l) => l.sample(p_ref, u),
            Light::Spot(l) => l.sample(p_ref),
            Light::Directional(l) => l.sample(p_ref),
            Light::Environment(l) => l.sample(u),
        }
    }

    /// Approximate emitted power, for choosing lights in proportion to it.
    pub fn power(&self) -> f32 {
        match self {
            Light::Point(l) => 4.0 * std::f32::consts::PI * l.intensity.element_sum() / 3.0,
            Light::Area(l) => l.power(),
            Light::Spot(l) => l.power(),
            Light::Directional(l) => l.power(),
            Light::Environment(l) => l.power,
        }
    }

    /// Samples per shading point for the Whitted integrator.
    pub fn whitted_samples(&self) -> u32 {
        match self {
            Light::Point(_) | Light::Spot(_) | Light::Directional(_) => 1,
            Light::Area(l) => l.samples,
            Light::Environment(l) => l.samples,
        }
    }
}
