//! `mirror`: an ideal specular reflector, two-sided. The reflected direction of `wo`
//! about the shading normal is `(−wo.x, −wo.y, wo.z)` and its weight is `reflectance`,
//! independent of angle (no Fresnel; use `metal` with `roughness = 0` for that).
//!
//! Parameter: `reflectance`, linear RGB in `[0, 1]`.
//!
//! ```toml
//! [materials.silvered]
//! type = "mirror"
//! reflectance = [0.95, 0.95, 0.95]
//! ```
use super::{Branches, BsdfSample, reflect};
use crate::math::Rgb;
use glam::Vec3;

/// A perfect mirror.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mirror {
    pub reflectance: Rgb,
}

impl Mirror {
    pub fn new(reflectance: Rgb) -> Self {
        Mirror { reflectance }
    }

    /// The single delta lobe; `None` for exactly grazing `wo`.
    pub fn sample(&self, wo: Vec3) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        Some(BsdfSample {
            wi: reflect(wo),
            weight: self.reflectance,
            pdf: 1.0,
            delta: true,
            eta2: 1.0,
        })
    }

    pub fn specular_branches(&self, wo: Vec3) -> Branches {
        let mut b = Branches::new();
        if wo.z != 0.0 {
            b.push(reflect(wo), self.reflectance);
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

    #[test]
    fn reflects_exactly() {
        let m = Material::Mirror(Mirror::new(Rgb::new(0.9, 0.8, 0.7)));
        let mut rng = Pcg32::new(9, 9);
        for _ in 0..1000 {
            let wo = rng.next_dir();
            if wo.z == 0.0 {
                continue;
            }
            let s = m.sample(wo, rng.next_f32(), rng.next_vec2()).unwrap();
            assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z));
            // Angle in = angle out, in the plane of incidence.
            let n = Vec3::Z * wo.z.signum();
            assert!((s.wi.dot(n) - wo.dot(n)).abs() < 1e-7);
            assert!(s.wi.cross(wo).dot(n).abs() < 1e-6);
            assert_eq!(s.weight, Rgb::new(0.9, 0.8, 0.7));
            assert!(s.delta && s.pdf == 1.0);
            assert_eq!(m.eval(wo, s.wi), Rgb::ZERO);
            assert_eq!(m.pdf(wo, s.wi), 0.0);
            let b = m.specular_branches(wo);
            assert_eq!(b.as_slice(), &[(s.wi, s.weight)]);
        }
        assert!(m.is_delta());
        let wo = Vec3::new(0.6, 0.0, 0.8);
        assert_eq!(
            m.sample(wo, 0.3, Vec2::ZERO).unwrap().wi,
            Vec3::new(-0.6, 0.0, 0.8)
        );
        assert!(m.sample(Vec3::X, 0.3, Vec2::ZERO).is_none());
        assert!(m.specular_branches(Vec3::Y).is_empty());
    }
}
