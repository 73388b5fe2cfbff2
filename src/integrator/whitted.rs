//! The Whitted integrator, the original system's kind: at each non-specular hit, direct light
//! from every light, point, spot, directional and area (area lights with their own stratified
//! sample counts); perfect specular reflection and refraction followed on an explicit stack
//! while a branch's weight stays above [`MIN_WEIGHT`] and its depth within `max_depth`. No
//! recursion, so a thousand-bounce mirror corridor needs no call stack.
//!
//! Rough metal receives direct light only; glossy interreflection needs the path tracer. The
//! environment is seen by rays that leave the scene. A constant environment does not light
//! diffuse surfaces; an environment map does, as a light in the list (its `samples`
//! stratified as an area light's).
use super::direct::{ShadowOrigins, emitted, sides_agree};
use super::{Counters, Scratch};
use crate::geometry::Ray;
use crate::light::lanes::LANES;
use crate::light::{Environment, LightSample};
use crate::math::Rgb;
use crate::math::frame::Frame;
use crate::math::offset::spawn_origin;
use crate::math::rng::{SampleRng, stratified};
use crate::scene::{Scene, SurfaceHit};

/// Branches whose weight falls to this (in every channel) are dropped.
pub const MIN_WEIGHT: f32 = 1e-3;

/// A pending specular branch.
#[derive(Clone, Copy, Debug)]
pub struct Branch {
    ray: Ray,
    weight: Rgb,
    depth: u32,
}

/// Radiance along `ray` by Whitted ray tracing.
#[inline]
pub fn radiance(
    scene: &Scene,
    ray: Ray,
    max_depth: u32,
    rng: &mut SampleRng,
    scratch: &mut Scratch,
    counters: &mut Counters,
) -> Rgb {
    let stack = &mut scratch.stack;
    stack.clear();
    stack.push(Branch {
        ray,
        weight: Rgb::ONE,
        depth: 1,
    });
    let mut l = Rgb::ZERO;
    while let Some(b) = stack.pop() {
        counters.rays += 1;
        let Some(hit) = scene.intersect(&b.ray) else {
            match &scene.environment {
                Some(Environment::Constant(env)) => l += b.weight * *env,
                Some(env) => l += b.weight * env.radiance(glam::Vec3::from(b.ray.d)),
                None => {}
            }
            continue;
        };
        let wo_world = -glam::Vec3::from(b.ray.d);
        if let Some((_, le)) = emitted(scene, &hit, wo_world) {
            l += b.weight * le;
        }
        let mat = scene.material_at(&hit);
        let frame = Frame::from_normal(hit.ns);
        let wo = frame.to_local(wo_world);
        if !scene.scatters_from(hit.object, wo.z) {
            continue;
        }
        if !mat.is_delta() {
            l += b.weight * direct_light(scene, &hit, &frame, wo_world, wo, rng, counters);
        }
        if b.depth >= max_depth {
            continue;
        }
        for &(wi, bw) in mat.specular_branches(wo).iter() {
            let weight = b.weight * bw;
            if weight.max_element() <= MIN_WEIGHT {
                continue;
            }
            let wi_world = frame.to_world(wi);
            if !sides_agree(hit.ng, wo_world, wi_world, wo.z, wi.z) {
                continue;
            }
            stack.push(Branch {
                ray: Ray::new(
                    spawn_origin(hit.p, hit.ng, wi_world),
                    wi_world,
                    f32::INFINITY,
                ),
                weight,
                depth: b.depth + 1,
            });
        }
    }
    l
}

/// Direct light from every light, each with its own stratified sample count, drawn
/// [`LANES`] at a time (the same values, in the same order, as one at a time).
fn direct_light(
    scene: &Scene,
    hit: &SurfaceHit,
    frame: &Frame,
    wo_world: glam::Vec3,
    wo: glam::Vec3,
    rng: &mut SampleRng,
    counters: &mut Counters,
) -> Rgb {
    let mat = scene.material_at(hit);
    let origins = ShadowOrigins::new(hit);
    // One sample's share, before the division by the light's sample count.
    let mut contribution = |ls: &LightSample| {
        let wi = frame.to_local(ls.wi);
        let f = mat.eval(wo, wi);
        if f == Rgb::ZERO || !sides_agree(hit.ng, wo_world, ls.wi, wo.z, wi.z) {
            return Rgb::ZERO;
        }
        counters.rays += 1;
        if origins.unoccluded(scene, ls) {
            f * ls.li / ls.pdf
        } else {
            Rgb::ZERO
        }
    };
    let mut sum = Rgb::ZERO;
    for light in &scene.lights {
        let n = light.whitted_samples();
        let mut acc = Rgb::ZERO;
        if n == 1 {
            // Point, spot and directional lights: one sample, no lanes.
            let u = stratified(0, 1, rng.uniform2());
            if let Some(ls) = light.sample(hit.p, u) {
                acc += contribution(&ls);
            }
        } else {
            let grid = (n as f32).sqrt() as u32;
            let mut u = [glam::Vec2::ZERO; LANES];
            let mut samples = [None; LANES];
            for first in (0..n).step_by(LANES) {
                let count = (n - first).min(LANES as u32) as usize;
                for (k, u) in u[..count].iter_mut().enumerate() {
                    let s = first + k as u32;
                    let j = rng.uniform2();
                    *u = if s < grid * grid {
                        stratified(s, grid, j)
                    } else {
                        j
                    };
                }
                light.sample_lanes(hit.p, &u[..count], &mut samples);
                for ls in samples.iter().flatten() {
                    acc += contribution(ls);
                }
            }
        }
        sum += acc / n as f32;
    }
    sum
}
