//! Alpha-tested and alpha-blended surfaces (glTF's `alphaMode` MASK and BLEND): where a
//! material's coverage says so, a ray goes through the surface as if it were not there, without
//! counting a bounce. Both closest-hit and shadow rays see through it, so a cut-out leaf casts a
//! cut-out shadow.
//!
//! Coverage is `factor × texel` of the alpha channel of an image (or `factor` alone). MASK
//! lets a ray through where coverage is below the cutoff. BLEND lets it through with probability
//! `1 − coverage`, decided by a hash of the ray and the hit distance: the ray is a function of
//! the sample's own random stream (seed, pixel, sample index), so the choice is as
//! deterministic as the rest of the image, and two rays never share it.
use crate::geometry::Ray;
use crate::texture::Texture;
use glam::{Vec2, Vec3};

/// How coverage is used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// Through where coverage is below this cutoff.
    Mask(f32),
    /// Through with probability `1 − coverage`.
    Blend,
}

/// A material's coverage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaCut {
    /// A texture in [`crate::image::ColorSpace::Alpha`] (coverage in every channel).
    pub texture: Option<u32>,
    pub factor: f32,
    pub mode: AlphaMode,
}

/// The most surfaces a ray passes through before it counts the next as a hit (a guard against
/// a ray that would step through coincident surfaces forever).
pub const MAX_PASSES: u32 = 64;

impl AlphaCut {
    /// Whether `ray` goes through the surface it hits at distance `t`, point `p`, UV `uv`.
    pub fn passes(&self, textures: &[Texture], uv: Vec2, p: Vec3, ray: &Ray, t: f32) -> bool {
        let coverage = match self.texture {
            Some(i) => self.factor * textures[i as usize].eval(uv, p).x,
            None => self.factor,
        };
        match self.mode {
            AlphaMode::Mask(cutoff) => coverage < cutoff,
            AlphaMode::Blend => {
                coverage < 1.0 && (coverage <= 0.0 || unit_hash(ray, t) >= coverage)
            }
        }
    }
}

/// A number in [0, 1) from the bits of the ray and the hit distance (splitmix64 finalisers).
fn unit_hash(ray: &Ray, t: f32) -> f32 {
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for v in [ray.o.x, ray.o.y, ray.o.z, ray.d.x, ray.d.y, ray.d.z, t] {
        h ^= u64::from(v.to_bits());
        h = h.wrapping_add(0x9e37_79b9_7f4a_7c15);
        h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        h ^= h >> 31;
    }
    (h >> 40) as f32 / (1u64 << 24) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_cuts_at_the_cutoff_and_blend_passes_in_proportion() {
        let ray = Ray::new(Vec3::ZERO, Vec3::Z, f32::INFINITY);
        let cut = |factor, mode| AlphaCut {
            texture: None,
            factor,
            mode,
        };
        let at = |c: AlphaCut, t: f32| c.passes(&[], Vec2::ZERO, Vec3::ZERO, &ray, t);
        assert!(at(cut(0.4, AlphaMode::Mask(0.5)), 1.0));
        assert!(!at(cut(0.5, AlphaMode::Mask(0.5)), 1.0));
        assert!(!at(cut(1.0, AlphaMode::Blend), 1.0));
        assert!(at(cut(0.0, AlphaMode::Blend), 1.0));
        // Coverage 0.3 lets about 70% through, over many distinct hits.
        let n = 100_000;
        let through = (0..n)
            .filter(|&i| at(cut(0.3, AlphaMode::Blend), 1.0 + i as f32 * 1e-3))
            .count();
        let share = through as f64 / n as f64;
        // σ = sqrt(0.21 / n) ≈ 0.0014.
        assert!((share - 0.7).abs() < 0.007, "{share}");
    }
}
