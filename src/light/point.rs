//! Point lights.
//!
//! ```toml
//! [[lights]]
//! type = "point"
//! position = [0, 4, 0]
//! intensity = [10, 10, 10]   # W/sr
//! ```
use super::LightSample;
use crate::math::Rgb;
use glam::Vec3;

/// An isotropic point light of radiant intensity `intensity`.
pub struct PointLight {
    pub position: Vec3,
    pub intensity: Rgb,
}

impl PointLight {
    pub fn sample(&self, p_ref: Vec3) -> Option<LightSample> {
        let d = self.position - p_ref;
        let d2 = d.length_squared();
        if d2 <= 0.0 || d2.is_nan() {
            return None;
        }
        let dist = d2.sqrt();
        Some(LightSample {
            p: self.position,
            n: Vec3::ZERO,
            wi: d / dist,
            dist,
            li: self.intensity / d2,
            pdf: 1.0,
            delta: true,
        })
    }
}
