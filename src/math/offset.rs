//! Robust ray origins for rays that leave a surface.
//!
//! Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection", Ray Tracing
//! Gems (2019), chapter 6: the origin is pushed along the geometric normal by a fixed number of
//! float ulps of its own coordinates, with a small absolute offset near the origin where ulps
//! vanish. The offset scales with the magnitude of the hit point, so there is no scene epsilon.
//!
//! The paper pushes by 256 ulps, sized for hit points computed as `o + t·d`. distray's hit
//! points are rebuilt on the surface (barycentric interpolation, the quad's parametric point,
//! the sphere's radius, the plane's projection), accurate to a few ulps, so 32 ulps keep an
//! eightfold margin. 256 ulps pushed a refracted ray right through a glass slab 1e-5 thick
//! 3.5 units from the camera (256 ulps of 3.5 are 6e-5); both are tested in
//! `tests/it/stability.rs`.
use glam::{IVec4, Vec3, Vec4};

const ORIGIN: f32 = 1.0 / 32.0;
/// The absolute push below [`ORIGIN`]: the integer push's size at `ORIGIN` itself
/// (`INT_SCALE` ulps of 2^-5), so the offset is continuous there; the paper's 2^-16 is
/// 128 times that.
const FLOAT_SCALE: f32 = INT_SCALE / (1u32 << 28) as f32;
/// The push in ulps of each coordinate, times the normal's component (see the module doc).
const INT_SCALE: f32 = 32.0;
const MAGIC: f32 = 12_582_912.0;

#[inline(always)]
fn bits_of(v: Vec4) -> IVec4 {
    IVec4::from_array(v.to_array().map(|x| x.to_bits() as i32))
}

/// Moves `p` off the surface with geometric normal `n`, to the side `n` points to.
///
/// All three coordinates at once and without branches: the integer push is applied away from
/// zero by flipping its sign with the sign bit of `p` (`-0.0` and the other tiny coordinates
/// take the absolute offset instead), and the two candidates are selected per lane. The
/// integer push is `INT_SCALE · n` rounded to nearest rather than truncated (at most one ulp
/// more), which the float trick below gets without a saturating conversion per coordinate.
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    let p4 = p.extend(0.0);
    let n4 = n.extend(0.0);
    // `round(INT_SCALE * n)` exactly (|INT_SCALE * n| <= 256): adding 1.5 * 2^23 leaves the
    // rounded integer in the low mantissa bits, with no saturating float-to-int conversion.
    let magic = Vec4::splat(MAGIC);
    let of_i = bits_of(n4 * INT_SCALE + magic).wrapping_sub(bits_of(magic));
    let bits = bits_of(p4);
    let sign: IVec4 = bits >> 31i32;
    let pushed = bits.wrapping_add((of_i ^ sign).wrapping_sub(sign));
    let moved = Vec4::from_array(pushed.to_array().map(|b| f32::from_bits(b as u32)));
    let near = p4 + n4 * FLOAT_SCALE;
    Vec4::select(p4.abs().cmplt(Vec4::splat(ORIGIN)), near, moved).truncate()
}

/// Moves `p` off the surface to the side that `dir` leaves towards.
#[inline]
pub fn spawn_origin(p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
    let side = if ng.dot(dir) >= 0.0 { 1.0 } else { -1.0 };
    offset_ray_origin(p, ng * side)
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
