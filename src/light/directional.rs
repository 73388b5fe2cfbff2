//! Directional lights, as glTF's `KHR_lights_punctual` defines them: light from infinitely
//! far away, arriving along one direction with the same irradiance everywhere.
//!
//! ```toml
//! [[lights]]
//! type = "directional"
//! direction = [0, -1, -0.5]   # the direction the light travels
//! irradiance = [3, 3, 3]      # W/m² on a surface facing the light (glTF: lux)
//! ```
//!
//! A sample has `wi = −direction`, an infinite `dist` (shadow rays run to infinity) and
//! `li` = the irradiance, so a diffuse surface of albedo ρ has radiance ρ/π · E cos θ.
use super::LightSample;
use crate::math::Rgb;
use glam::Vec3;
use std::f32::consts::PI;

/// A directional light (see the module doc).
#[derive(Clone, Debug)]
pub struct DirectionalLight {
    /// The unit direction the light travels in.
    pub direction: Vec3,
    /// Irradiance on a surface facing the light, W/m² per channel.
    pub irradiance: Rgb,
    /// The radius of a sphere bounding the scene, which sets [`DirectionalLight::power`];
    /// set by the scene builder once the scene's bounds are known.
    pub scene_radius: f32,
}

impl DirectionalLight {
    /// `Err` unless the direction is finite and non-zero and the irradiance finite and
    /// non-negative. The scene radius starts at 1.
    pub fn new(direction: Vec3, irradiance: Rgb) -> Result<Self, String> {
        let direction = direction
            .try_normalize()
            .ok_or("a directional light needs a finite, non-zero direction")?;
        if !irradiance.is_finite() || irradiance.min_element() < 0.0 {
            return Err("a directional light needs a finite, non-negative irradiance".into());
        }
        Ok(DirectionalLight {
            direction,
            irradiance,
            scene_radius: 1.0,
        })
    }

    /// The light arriving at `p_ref`: from `−direction`, at an infinite distance (`p` is
    /// `p_ref` itself, as there is no finite point on the light).
    #[inline]
    pub fn sample(&self, p_ref: Vec3) -> Option<LightSample> {
        Some(LightSample {
            p: p_ref,
            n: Vec3::ZERO,
            wi: -self.direction,
            dist: f32::INFINITY,
            li: self.irradiance,
            pdf: 1.0,
            delta: true,
        })
    }

    /// The power (mean over channels) that falls on the scene, as pbrt-v4's distant light:
    /// the irradiance times the cross-section π r² of the scene's bounding sphere.
    pub fn power(&self) -> f32 {
        PI * self.scene_radius * self.scene_radius * self.irradiance.element_sum() / 3.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_comes_from_against_the_direction_from_infinitely_far() {
        let l = DirectionalLight::new(Vec3::new(0.0, -2.0, 0.0), Rgb::new(1.0, 2.0, 3.0)).unwrap();
        let ls = l.sample(Vec3::new(5.0, 1.0, -2.0)).unwrap();
        assert_eq!(ls.wi, Vec3::Y);
        assert_eq!(ls.dist, f32::INFINITY);
        assert_eq!(ls.li, Rgb::new(1.0, 2.0, 3.0));
        assert!(ls.delta && ls.pdf == 1.0);
        assert!((l.power() - PI * 2.0).abs() < 1e-6);
        assert!(DirectionalLight::new(Vec3::ZERO, Rgb::ONE).is_err());
        assert!(DirectionalLight::new(Vec3::Y, Rgb::new(-1.0, 0.0, 0.0)).is_err());
        assert!(DirectionalLight::new(Vec3::Y, Rgb::splat(f32::NAN)).is_err());
    }
}
