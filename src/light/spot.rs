//! Spot lights, as glTF's `KHR_lights_punctual` defines them: a point that emits radiant
//! intensity `intensity` along its axis, in a cone whose brightness falls off between the
//! inner and the outer cone angle.
//!
//! ```toml
//! [[lights]]
//! type = "spot"
//! position = [0, 4, 0]
//! direction = [0, -1, 0]     # or look_at = [0, 0, 0]
//! intensity = [10, 10, 10]   # W/sr on the axis
//! inner_cone = 0             # degrees; default 0
//! outer_cone = 45            # degrees; default 45
//! ```
//!
//! The falloff is the extension's reference code: with `cd` the cosine of the angle between
//! the axis and the direction from the light to the point,
//! `scale = 1 / max(0.001, cos inner − cos outer)`, `t = clamp((cd − cos outer) · scale, 0, 1)`
//! and the attenuation is `t²`. Within the inner cone the light is a point light of intensity
//! `intensity`, beyond the outer cone it is dark.
use super::LightSample;
use crate::math::Rgb;
use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, TAU};

/// A spot light (see the module doc).
#[derive(Clone, Debug)]
pub struct SpotLight {
    /// The light's position.
    pub position: Vec3,
    /// The unit axis of the cone: the direction the light shines in.
    pub direction: Vec3,
    /// Radiant intensity on the axis (and within the inner cone), W/sr per channel.
    pub intensity: Rgb,
    /// cos of the inner cone angle.
    cos_inner: f32,
    /// cos of the outer cone angle.
    cos_outer: f32,
    /// The extension's `lightAngleScale`: 1 / max(0.001, cos inner − cos outer).
    angle_scale: f32,
}

impl SpotLight {
    /// A spot light with cone angles `inner` and `outer` in radians. `Err` unless
    /// 0 ≤ inner < outer ≤ π/2 (the extension's ranges), the direction is non-zero and
    /// every number finite, with a non-negative intensity.
    pub fn new(
        position: Vec3,
        direction: Vec3,
        intensity: Rgb,
        inner: f32,
        outer: f32,
    ) -> Result<Self, String> {
        if !position.is_finite() || !intensity.is_finite() || intensity.min_element() < 0.0 {
            return Err(
                "a spot light needs a finite position and a finite, non-negative intensity".into(),
            );
        }
        let direction = direction
            .try_normalize()
            .ok_or("a spot light needs a finite, non-zero direction")?;
        if !(inner >= 0.0 && inner < outer && outer <= FRAC_PI_2) {
            return Err(format!(
                "a spot light needs 0 <= inner_cone < outer_cone <= 90 degrees, not {} and {}",
                inner.to_degrees(),
                outer.to_degrees()
            ));
        }
        let (cos_inner, cos_outer) = (libm::cosf(inner), libm::cosf(outer));
        Ok(SpotLight {
            position,
            direction,
            intensity,
            cos_inner,
            cos_outer,
            angle_scale: 1.0 / (cos_inner - cos_outer).max(0.001),
        })
    }

    /// The angular attenuation towards unit direction `w` from the light (see the module doc).
    #[inline]
    pub fn falloff(&self, w: Vec3) -> f32 {
        let cd = self.direction.dot(w);
        let t = ((cd - self.cos_outer) * self.angle_scale).clamp(0.0, 1.0);
        t * t
    }

    /// The light arriving at `p_ref`; `None` outside the outer cone or at the light itself.
    #[inline]
    pub fn sample(&self, p_ref: Vec3) -> Option<LightSample> {
        let d = self.position - p_ref;
        let d2 = d.length_squared();
        if d2 <= 0.0 || d2.is_nan() {
            return None;
        }
        let dist = d2.sqrt();
        let wi = d / dist;
        let a = self.falloff(-wi);
        if a <= 0.0 {
            return None;
        }
        Some(LightSample {
            p: self.position,
            n: Vec3::ZERO,
            wi,
            dist,
            li: self.intensity * (a / d2),
            pdf: 1.0,
            delta: true,
        })
    }

    /// The emitted power (mean over channels), exact for the t² falloff when the cones are
    /// more than the 0.001 guard apart: the intensity integrated over the cone's solid angle,
    /// 2π ∫ I·att d(cos θ) = 2π I [(1 − cos inner) + (cos inner − cos outer) / 3], since `t`
    /// is linear in cos θ and ∫₀¹ t² dt = 1/3. pbrt-v4's spot light has the same form with
    /// its smoothstep's 1/2.
    pub fn power(&self) -> f32 {
        let solid = TAU * ((1.0 - self.cos_inner) + (self.cos_inner - self.cos_outer) / 3.0);
        solid * self.intensity.element_sum() / 3.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spot() -> SpotLight {
        SpotLight::new(
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(0.0, -3.0, 0.0),
            Rgb::new(4.0, 2.0, 1.0),
            20f32.to_radians(),
            40f32.to_radians(),
        )
        .unwrap()
    }

    #[test]
    fn inside_the_inner_cone_it_is_a_point_light_and_beyond_the_outer_cone_dark() {
        let s = spot();
        let ls = s.sample(Vec3::new(0.3, 0.0, 0.2)).unwrap();
        let d2 = 0.3f32 * 0.3 + 0.2 * 0.2 + 4.0;
        assert!((ls.li - Rgb::new(4.0, 2.0, 1.0) / d2).abs().max_element() < 1e-6);
        assert!(ls.delta && ls.pdf == 1.0);
        // 2·tan 41° = 1.74 off axis is beyond the outer cone.
        assert!(s.sample(Vec3::new(1.74, 0.0, 0.0)).is_none());
        // Behind the light.
        assert!(s.sample(Vec3::new(0.0, 3.0, 0.0)).is_none());
    }

    #[test]
    fn between_the_cones_the_falloff_is_t_squared_in_the_cosine() {
        let s = spot();
        let (ci, co) = (20f32.to_radians().cos(), 40f32.to_radians().cos());
        for deg in [21.0f32, 25.0, 30.0, 35.0, 39.0] {
            let th = deg.to_radians();
            let w = Vec3::new(th.sin(), -th.cos(), 0.0);
            let t = (th.cos() - co) / (ci - co);
            assert!((s.falloff(w) - t * t).abs() < 1e-5, "{deg}°");
        }
        assert_eq!(s.falloff(Vec3::new(0.0, -1.0, 0.0)), 1.0);
    }

    #[test]
    fn bad_cones_and_directions_are_errors() {
        let mk = |d: Vec3, i: f32, o: f32| SpotLight::new(Vec3::ZERO, d, Rgb::ONE, i, o);
        assert!(mk(Vec3::Y, 0.5, 0.5).is_err());
        assert!(mk(Vec3::Y, 0.6, 0.5).is_err());
        assert!(mk(Vec3::Y, -0.1, 0.5).is_err());
        assert!(mk(Vec3::Y, 0.0, 1.6).is_err());
        assert!(mk(Vec3::ZERO, 0.0, 0.5).is_err());
        assert!(mk(Vec3::Y, 0.0, FRAC_PI_2).is_ok());
    }

    #[test]
    fn the_power_is_the_intensity_over_the_cone() {
        // Integrate the falloff numerically over the sphere of directions.
        let s = spot();
        let n = 200_000;
        let mut sum = 0.0f64;
        for k in 0..n {
            let cos = -1.0 + 2.0 * (k as f64 + 0.5) / n as f64;
            let sin = (1.0 - cos * cos).sqrt() as f32;
            sum += s.falloff(Vec3::new(sin, -(cos as f32), 0.0)) as f64;
        }
        let solid = sum * 2.0 / n as f64 * std::f64::consts::TAU;
        let want = solid as f32 * 7.0 / 3.0;
        assert!(
            (s.power() - want).abs() < 1e-4 * want,
            "{} {want}",
            s.power()
        );
    }
}
