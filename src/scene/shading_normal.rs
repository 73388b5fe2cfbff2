//! Normal and bump mapping: bending a hit's shading normal, robustly.
//!
//! Only materials with a map reach this code; the scene checks one per-material tag per hit.
//!
//! - The tangent frame is built from the surface's tangent (a mesh's TANGENT attribute where
//!   it has one, else ∂p/∂u), made orthogonal to the shading normal; the bitangent is
//!   `n × t` times the handedness (TANGENT's `w`, else 1). When the tangent is zero or parallel to the normal (no UVs, degenerate UVs, a sphere's
//!   pole), the frame is built from the normal alone (Duff et al.), never from NaN.
//! - A normal map texel `c` in [0,1]³ is the tangent-space normal `2c − 1`, its x and y
//!   multiplied by the map's scale (glTF's `normalTexture.scale`: `(2c − 1) · (s, s, 1)`,
//!   normalised).
//! - A bump map's height `h` (the texture's luminance) bends the normal by its differences
//!   along the tangent and bitangent: `n − strength · (∂h/∂t · t + ∂h/∂b · b)`.
//! - The result must face the viewer on the same side as the geometric normal. A bent normal
//!   that faces away from the incoming ray is tilted towards the viewer until it faces it by a
//!   small margin, as Mitsuba 3 and Blender do, so it never makes black pixels or light leaks.
use crate::math::Rgb;
use crate::math::frame::Frame;
use crate::texture::Texture;
use glam::{Vec2, Vec3};

/// What bends a material's shading normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalMod {
    None,
    /// A tangent-space normal map: an image texture index and the scale of its x and y.
    Map(u32, f32),
    /// A bump map: a texture index and the strength.
    Bump(u32, f32),
}

/// The step of the bump map's finite differences, in UV and in render-space units (render
/// space puts the camera 1 to 2 from its look-at point, so the step is scale-free).
const BUMP_STEP: f32 = 1e-3;
/// How much a bent normal must face the viewer, at least (a cosine).
const MIN_FACING: f32 = 0.01;

fn luminance(c: Rgb) -> f32 {
    c.dot(Rgb::new(0.2126, 0.7152, 0.0722))
}

/// The bent shading normal. `ns` and `ng` are unit and on the same side, `dpdu` the world
/// tangent (may be zero) and `sign` the frame's handedness (±1: the bitangent is
/// `sign · ns × t`), `wo` the unit direction towards the viewer.
#[allow(clippy::too_many_arguments)]
pub fn bend(
    m: NormalMod,
    textures: &[Texture],
    ns: Vec3,
    ng: Vec3,
    dpdu: Vec3,
    sign: f32,
    uv: Vec2,
    p: Vec3,
    wo: Vec3,
) -> Vec3 {
    let t = dpdu - ns * ns.dot(dpdu);
    let (t, b) = match t.try_normalize() {
        Some(t) => (t, ns.cross(t) * sign),
        None => {
            let f = Frame::from_normal(ns);
            (f.s, f.t)
        }
    };
    let n = match m {
        NormalMod::None => return ns,
        NormalMod::Map(i, scale) => {
            let c = textures[i as usize].eval(uv, p);
            let local = (c * 2.0 - Vec3::ONE) * Vec3::new(scale, scale, 1.0);
            t * local.x + b * local.y + ns * local.z
        }
        NormalMod::Bump(i, strength) => {
            let tex = &textures[i as usize];
            let h = |duv: Vec2, dp: Vec3| luminance(tex.eval(uv + duv, p + dp));
            let h0 = h(Vec2::ZERO, Vec3::ZERO);
            let dh_t = (h(Vec2::new(BUMP_STEP, 0.0), t * BUMP_STEP) - h0) / BUMP_STEP;
            let dh_b = (h(Vec2::new(0.0, BUMP_STEP), b * BUMP_STEP) - h0) / BUMP_STEP;
            ns - (t * dh_t + b * dh_b) * strength
        }
    };
    let Some(mut n) = n.try_normalize() else {
        return ns;
    };
    // Keep the bent normal on the geometric normal's side ...
    if n.dot(ng) <= 0.0 {
        n = (n - ng * (n.dot(ng) - MIN_FACING)).normalize_or(ns);
    }
    // ... and facing the viewer there, when the viewer is on that side.
    let side = ng.dot(wo).signum();
    let facing = n.dot(wo) * side;
    if facing < MIN_FACING {
        n = (n + wo * side * (MIN_FACING - facing)).normalize_or(ns);
    }
    if n.is_finite() { n } else { ns }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::image_texture::ImageTexture;
    use std::sync::Arc;

    fn map(c: [f32; 3]) -> Vec<Texture> {
        vec![Texture::Image {
            image: Arc::new(ImageTexture::from_texels(1, 1, vec![c])),
            wrap: crate::texture::image_texture::Wrap::Repeat,
            scale: 1.0,
            tint: Rgb::ONE,
        }]
    }

    /// [`bend`] by the one-texel normal map `texel`, on a surface whose shading and geometric
    /// normals are +z, at uv (0, 0) and the origin.
    fn bend_by_map(texel: [f32; 3], dpdu: Vec3, wo: Vec3) -> Vec3 {
        bend_scaled(texel, 1.0, dpdu, 1.0, wo)
    }

    /// [`bend_by_map`] with the map's `scale` and the frame's handedness `sign`.
    fn bend_scaled(texel: [f32; 3], scale: f32, dpdu: Vec3, sign: f32, wo: Vec3) -> Vec3 {
        bend(
            NormalMod::Map(0, scale),
            &map(texel),
            Vec3::Z,
            Vec3::Z,
            dpdu,
            sign,
            Vec2::ZERO,
            Vec3::ZERO,
            wo,
        )
    }

    #[test]
    fn a_flat_map_keeps_the_normal_and_a_tilted_one_tilts_it() {
        let (dpdu, wo) = (Vec3::X * 3.0, Vec3::Z);
        let n = bend_by_map([0.5, 0.5, 1.0], dpdu, wo);
        assert!((n - Vec3::Z).length() < 1e-6, "{n}");
        // 30° towards +u.
        let (s, c) = (30f32.to_radians().sin(), 30f32.to_radians().cos());
        let texel = [0.5 + s / 2.0, 0.5, 0.5 + c / 2.0];
        let n = bend_by_map(texel, dpdu, wo);
        assert!((n - Vec3::new(s, 0.0, c)).length() < 1e-5, "{n}");
    }

    #[test]
    fn a_maps_scale_multiplies_its_tangent_plane_components() {
        // A texel tilting 30° towards +u and 20° towards +v: (2c − 1) = (a, b, c).
        let local = Vec3::new(0.4, 0.25, 0.8);
        let texel = ((local + Vec3::ONE) / 2.0).to_array();
        let (dpdu, wo) = (Vec3::X, Vec3::Z);
        // Scale 0 leaves the normal unbent.
        let n = bend_scaled(texel, 0.0, dpdu, 1.0, wo);
        assert!((n - Vec3::Z).length() < 1e-6, "{n}");
        // Scale 2: normalize((2a, 2b, c)), as the glTF spec's scaledNormal.
        let n = bend_scaled(texel, 2.0, dpdu, 1.0, wo);
        let want = (local * Vec3::new(2.0, 2.0, 1.0)).normalize();
        assert!((n - want).length() < 1e-5, "{n} vs {want}");
        assert!(
            n.x / n.z > 1.9 * local.x / local.z,
            "{n} tilts twice as far"
        );
        // Scale 1 is the plain map, bit for bit.
        assert_eq!(
            bend_scaled(texel, 1.0, dpdu, 1.0, wo),
            bend_by_map(texel, dpdu, wo)
        );
    }

    #[test]
    fn the_handedness_flips_the_bitangent() {
        // A texel tilting towards +v (the bitangent): with sign −1, towards −y.
        let local = Vec3::new(0.0, 0.5, 0.75f32.sqrt());
        let texel = ((local + Vec3::ONE) / 2.0).to_array();
        let n = bend_scaled(texel, 1.0, Vec3::X, 1.0, Vec3::Z);
        assert!((n - local).length() < 1e-5, "{n}");
        let n = bend_scaled(texel, 1.0, Vec3::X, -1.0, Vec3::Z);
        assert!(
            (n - local * Vec3::new(1.0, -1.0, 1.0)).length() < 1e-5,
            "{n}"
        );
        // A tangent along +y (rotated 90°) puts the map's +u there and its +v along −x.
        let n = bend_scaled(texel, 1.0, Vec3::Y, 1.0, Vec3::Z);
        assert!((n - Vec3::new(-0.5, 0.0, local.z)).length() < 1e-5, "{n}");
    }

    #[test]
    fn degenerate_tangents_fall_back_to_a_frame_from_the_normal() {
        for dpdu in [Vec3::ZERO, Vec3::Z * 2.0, Vec3::splat(f32::NAN)] {
            let n = bend_by_map([0.7, 0.3, 0.9], dpdu, Vec3::Z);
            assert!(
                n.is_finite() && (n.length() - 1.0).abs() < 1e-5,
                "{dpdu}: {n}"
            );
            assert!(n.z > 0.5);
        }
    }

    #[test]
    fn bent_normals_never_face_away_from_the_viewer() {
        // A map tilting the normal 80° away from a grazing viewer.
        let (s, c) = (80f32.to_radians().sin(), 80f32.to_radians().cos());
        let wo = Vec3::new(0.9, 0.0, 0.1).normalize();
        let n = bend_by_map([0.5 - s / 2.0, 0.5, 0.5 + c / 2.0], Vec3::X, wo);
        assert!(n.dot(wo) >= MIN_FACING * 0.99, "{n} · {wo}");
        assert!(n.dot(Vec3::Z) > 0.0);
        // A map pointing below the surface is brought back to the geometric side.
        let n = bend_by_map([0.5, 0.5, 0.0], Vec3::X, Vec3::Z);
        assert!(n.z > 0.0 && n.is_finite(), "{n}");
    }

    #[test]
    fn a_bump_ramp_tilts_against_its_slope() {
        // Height rising along u: a checker is flat almost everywhere, so use a tiny image ramp.
        let ramp = vec![Texture::Image {
            image: Arc::new(ImageTexture::from_texels(
                2,
                1,
                vec![[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]],
            )),
            wrap: crate::texture::image_texture::Wrap::Clamp,
            scale: 1.0,
            tint: Rgb::ONE,
        }];
        let n = bend(
            NormalMod::Bump(0, 0.1),
            &ramp,
            Vec3::Z,
            Vec3::Z,
            Vec3::X,
            1.0,
            Vec2::new(0.5, 0.5),
            Vec3::ZERO,
            Vec3::Z,
        );
        // dh/du = 2 between the texel centres: n ∝ (-0.2, 0, 1).
        assert!(
            (n - Vec3::new(-0.2, 0.0, 1.0).normalize()).length() < 1e-3,
            "{n}"
        );
    }
}
