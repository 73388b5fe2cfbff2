//! Shared pieces of light transport: shadow rays and light lookups.
use crate::geometry::Ray;
use crate::light::{Light, LightSample};
use crate::math::Rgb;
use crate::math::offset::{offset_ray_origin, spawn_origin};
use crate::scene::{Scene, SurfaceHit};
use glam::Vec3;

/// Shortening of shadow rays relative to their length, as pbrt-v4's `ShadowEpsilon`: the end
/// point is already pushed off the light by the robust offset, this only absorbs rounding in
/// `o + 1·d`.
const SHADOW_EPSILON: f32 = 1e-4;

/// True when nothing blocks the segment from `hit` to the light sample (the whole ray, for a
/// light at infinity).
#[inline]
pub fn unoccluded(scene: &Scene, hit: &SurfaceHit, ls: &LightSample) -> bool {
    unoccluded_from(scene, spawn_origin(hit.p, hit.ng, ls.wi), ls)
}

/// The two origins of shadow rays from one hit, one on each side of its surface, for a hit
/// that sends many: [`spawn_origin`] for each direction, computed once.
pub struct ShadowOrigins {
    ng: Vec3,
    front: Vec3,
    back: Vec3,
}

impl ShadowOrigins {
    #[inline]
    pub fn new(hit: &SurfaceHit) -> Self {
        ShadowOrigins {
            ng: hit.ng,
            front: offset_ray_origin(hit.p, hit.ng * 1.0),
            back: offset_ray_origin(hit.p, hit.ng * -1.0),
        }
    }

    /// [`unoccluded`], from the origin on the sample's side.
    #[inline]
    pub fn unoccluded(&self, scene: &Scene, ls: &LightSample) -> bool {
        let o = if self.ng.dot(ls.wi) >= 0.0 {
            self.front
        } else {
            self.back
        };
        unoccluded_from(scene, o, ls)
    }
}

/// True when nothing blocks the segment from `o` to the light sample.
#[inline]
fn unoccluded_from(scene: &Scene, o: Vec3, ls: &LightSample) -> bool {
    if ls.dist == f32::INFINITY {
        return !scene.occluded(&Ray::new(o, ls.wi, f32::INFINITY));
    }
    let target = if ls.delta {
        ls.p
    } else if ls.n.dot(-ls.wi) >= 0.0 {
        offset_ray_origin(ls.p, ls.n)
    } else {
        offset_ray_origin(ls.p, -ls.n)
    };
    let d = target - o;
    !scene.occluded(&Ray::new(o, d, 1.0 - SHADOW_EPSILON))
}

/// True when `wi` and `wo` lie on the geometric sides that the shading frame claims:
/// the same side for reflection, opposite sides for transmission. Shading normals that
/// disagree with the geometry otherwise leak light through surfaces.
#[inline]
pub fn sides_agree(ng: Vec3, wo_world: Vec3, wi_world: Vec3, wo_z: f32, wi_z: f32) -> bool {
    let geo = ng.dot(wo_world) * ng.dot(wi_world);
    let shade = wo_z * wi_z;
    (geo > 0.0) == (shade > 0.0) && geo != 0.0
}

/// Radiance emitted by the surface at `hit` towards `w` (unit), and the light's index.
#[inline]
pub fn emitted(scene: &Scene, hit: &SurfaceHit, w: Vec3) -> Option<(u32, Rgb)> {
    let li = scene.objects[hit.object as usize].light?;
    match &scene.lights[li as usize] {
        Light::Area(a) => Some((li, a.emitted(hit.ng, w, hit.uv, hit.p))),
        Light::Point(_) | Light::Spot(_) | Light::Directional(_) | Light::Environment(_) => None,
    }
}
