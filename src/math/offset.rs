//! Robust ray origins for rays that leave a surface.
//!
//! Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection", Ray Tracing
//! Gems (2019), chapter 6: the origin is pushed along the geometric normal by a fixed number of
//! float ulps of its own coordinates, with a small absolute offset near the origin where ulps
//! vanish. The offset scales with the magnitude of the hit point, so there is no scene epsilon.
use glam::Vec3;

const ORIGIN: f32 = 1.0 / 32.0;
const FLOAT_SCALE: f32 = 1.0 / 65536.0;
const INT_SCALE: f32 = 256.0;

#[inline]
fn nudge(p: f32, n: f32) -> f32 {
    let of_i = (INT_SCALE * n) as i32;
    let moved = f32::from_bits((p.to_bits() as i32 + if p < 0.0 { -of_i } else { of_i }) as u32);
    if p.abs() < ORIGIN {
        p + FLOAT_SCALE * n
    } else {
        moved
    }
}

/// Moves `p` off the surface with geometric normal `n`, to the side `n` points to.
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    Vec3::new(nudge(p.x, n.x), nudge(p.y, n.y), nudge(p.z, n.z))
}

/// Moves `p` off the surface to the side that `dir` leaves towards.
#[inline]
pub fn spawn_origin(p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
    if ng.dot(dir) >= 0.0 {
        offset_ray_origin(p, ng)
    } else {
        offset_ray_origin(p, -ng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_moves_to_the_normal_side_at_every_scale() {
        let n = Vec3::new(0.3, -0.8, 0.52).normalize();
        for scale in [1e-6f32, 1e-2, 1.0, 1e3, 1e6] {
            let p = Vec3::new(0.7, -1.3, 2.1) * scale;
            let q = offset_ray_origin(p, n);
            assert!((q - p).dot(n) > 0.0, "scale {scale}");
            let r = offset_ray_origin(p, -n);
            assert!((r - p).dot(n) < 0.0, "scale {scale}");
            // The push is a handful of ulps, not a scene epsilon.
            assert!((q - p).length() <= 1e-3 * scale.max(1.0 / 32.0));
        }
    }
}
