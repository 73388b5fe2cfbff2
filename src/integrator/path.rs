//! The unit path tracer: next-event estimation of every light, combined with BSDF sampling by
//! multiple importance sampling (power heuristic) for area lights, and Russian roulette from
//! depth 5. `max_depth` counts path segments as Mitsuba 3 does.
//!
//! An environment map is one more light: chosen for next-event estimation in proportion to
//! its power, and where a BSDF-sampled ray escapes its radiance is weighed against the map's
//! density times its pick probability. A constant environment is added unweighted, as before.
//!
//! Russian roulette keeps a path with probability min(1, max β·η²), where η² undoes the
//! radiance scaling of refractions, as pbrt-v4 does. A lossless path (a mirror, clear glass)
//! is therefore never culled: light through 50 glass panes takes some 150 segments, and
//! Mitsuba's cap at 0.95 keeps only 0.95^145 ≈ 6e-4 of them, at weight 1700.
use super::Counters;
use super::direct::{emitted, sides_agree, unoccluded};
use crate::geometry::Ray;
use crate::light::{Environment, Light};
use crate::math::Rgb;
use crate::math::frame::Frame;
use crate::math::offset::spawn_origin;
use crate::math::rng::SampleRng;
use crate::math::sampling::power_heuristic;
use crate::scene::Scene;

/// Russian roulette starts once a path has this many segments (Mitsuba 3's `rr_depth`).
pub const RR_DEPTH: u32 = 5;

/// Radiance along `ray` by path tracing.
#[inline]
pub fn radiance(
    scene: &Scene,
    mut ray: Ray,
    max_depth: u32,
    rng: &mut SampleRng,
    counters: &mut Counters,
) -> Rgb {
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    // The product of the η² of the refractions so far (see the module doc).
    let mut eta_scale = 1.0f32;
    let mut depth = 0u32;
    let mut prev_pdf = 0.0f32;
    let mut prev_delta = true;
    while depth < max_depth {
        counters.rays += 1;
        let Some(hit) = scene.intersect(&ray) else {
            match &scene.environment {
                Some(Environment::Constant(env)) => l += beta * *env,
                Some(Environment::Map { map, light }) => {
                    let d = glam::Vec3::from(ray.d);
                    let w = match light {
                        Some(li) if !prev_delta => {
                            let pick = scene
                                .light_pick
                                .as_ref()
                                .map_or(0.0, |p| p.pmf(*li as usize));
                            power_heuristic(prev_pdf, pick * map.pdf(d))
                        }
                        _ => 1.0,
                    };
                    l += beta * map.radiance(d) * w;
                }
                None => {}
            }
            break;
        };
        depth += 1;
        let wo_world = -glam::Vec3::from(ray.d);
        if let Some((li, le)) = emitted(scene, &hit, wo_world)
            && le != Rgb::ZERO
        {
            let w = if prev_delta {
                1.0
            } else {
                let Light::Area(area) = &scene.lights[li as usize] else {
                    unreachable!()
                };
                let pick = scene
                    .light_pick
                    .as_ref()
                    .map_or(0.0, |p| p.pmf(li as usize));
                power_heuristic(prev_pdf, pick * area.pdf(hit.t, hit.ng.dot(wo_world)))
            };
            l += beta * le * w;
        }
        if depth >= max_depth {
            break;
        }
        let mat = scene.material_at(&hit);
        let frame = Frame::from_normal(hit.ns);
        let wo = frame.to_local(wo_world);
        if !scene.scatters_from(hit.object, wo.z) {
            break;
        }

        // Next-event estimation.
        if !mat.is_delta()
            && let Some(pick) = &scene.light_pick
        {
            let (li, pmf, _) = pick.sample(rng.uniform());
            let u = rng.uniform2();
            let light = &scene.lights[li];
            if let Some(ls) = light.sample(hit.p, u) {
                let wi = frame.to_local(ls.wi);
                let f = mat.eval(wo, wi);
                if f != Rgb::ZERO && sides_agree(hit.ng, wo_world, ls.wi, wo.z, wi.z) {
                    counters.rays += 1;
                    if unoccluded(scene, &hit, &ls) {
                        let pdf = ls.pdf * pmf;
                        let w = if ls.delta {
                            1.0
                        } else {
                            power_heuristic(pdf, mat.pdf(wo, wi))
                        };
                        l += beta * f * ls.li * (w / pdf);
                    }
                }
            }
        }

        // BSDF sampling.
        let uc = rng.uniform();
        let u = rng.uniform2();
        let Some(bs) = mat.sample(wo, uc, u) else {
            break;
        };
        let wi_world = frame.to_world(bs.wi);
        if !sides_agree(hit.ng, wo_world, wi_world, wo.z, bs.wi.z) {
            break;
        }
        beta *= bs.weight;
        eta_scale *= bs.eta2;
        prev_pdf = bs.pdf;
        prev_delta = bs.delta;
        if beta.max_element() <= 0.0 {
            break;
        }
        if depth >= RR_DEPTH {
            let q = (beta.max_element() * eta_scale).min(1.0);
            if q < 1.0 {
                if rng.uniform() >= q {
                    break;
                }
                beta /= q;
            }
        }
        ray = Ray::new(
            spawn_origin(hit.p, hit.ng, wi_world),
            wi_world,
            f32::INFINITY,
        );
    }
    l
}
