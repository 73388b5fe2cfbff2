//! The environment: the radiance of rays that leave the scene, a constant or an
//! equirectangular map ([`EnvMap`], whose module documents the directions).
//!
//! A constant environment is only looked up (the integrators add it where a ray escapes, as
//! they always have). A map that emits is also a light, [`EnvLight`], in the scene's light
//! list: the path tracer picks it for next-event estimation like any light and weighs it
//! against BSDF sampling by multiple importance sampling; the Whitted integrator samples it
//! `samples` times per shading point, stratified.
use super::LightSample;
use super::envmap::EnvMap;
use crate::math::Rgb;
use crate::math::sampling::uniform_sphere;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;
use std::sync::Arc;

/// What rays that leave the scene see.
#[derive(Clone, Debug)]
pub enum Environment {
    /// The same radiance in every direction.
    Constant(Rgb),
    /// An equirectangular map, and its index in the scene's light list (`None` when the map
    /// is black, so not a light).
    Map {
        map: Arc<EnvMap>,
        light: Option<u32>,
    },
}

impl Environment {
    /// The radiance arriving from world direction `d`.
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Rgb {
        match self {
            Environment::Constant(c) => *c,
            Environment::Map { map, .. } => map.radiance(d),
        }
    }

    /// A direction towards the environment, its radiance and solid-angle density: uniform on
    /// the sphere for a constant, by the map's distribution for a map. (The integrators do
    /// not sample a constant environment; this is for completeness and tests.)
    pub fn sample(&self, u: Vec2) -> Option<(Vec3, Rgb, f32)> {
        match self {
            Environment::Constant(c) => Some((uniform_sphere(u), *c, 0.25 / PI)),
            Environment::Map { map, .. } => map.sample(u).map(|s| (s.wi, s.li, s.pdf)),
        }
    }

    /// Solid-angle density of [`Environment::sample`] for direction `d`.
    pub fn pdf(&self, d: Vec3) -> f32 {
        match self {
            Environment::Constant(_) => 0.25 / PI,
            Environment::Map { map, .. } => map.pdf(d),
        }
    }

    /// The radiance of a constant environment.
    pub fn constant(&self) -> Option<Rgb> {
        match self {
            Environment::Constant(c) => Some(*c),
            Environment::Map { .. } => None,
        }
    }
}

/// An emitting environment map as a light at infinity.
#[derive(Clone, Debug)]
pub struct EnvLight {
    pub map: Arc<EnvMap>,
    /// Samples per shading point for the Whitted integrator.
    pub samples: u32,
    /// Approximate power, for choosing among lights: `4π² R² L̄`, the flux that radiance
    /// `L̄` (the map's mean, as the channel mean) sends into a sphere of radius `R` (the
    /// scene's bounding sphere in render space), as pbrt-v4's `ImageInfiniteLight::Phi`. It
    /// is an area light's `π · area · L` for the sphere's area.
    pub power: f32,
}

impl EnvLight {
    /// The map as a light for a scene of bounding radius `radius` (render space).
    pub fn new(map: Arc<EnvMap>, samples: u32, radius: f32) -> Self {
        let power = 4.0 * PI * PI * radius * radius * map.mean().element_sum() / 3.0;
        EnvLight {
            map,
            samples: samples.max(1),
            power,
        }
    }

    /// A sample towards the environment, the same from every point: its distance is
    /// infinite, so the shadow ray has no end ([`LightSample::dist`]).
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<LightSample> {
        let s = self.map.sample(u)?;
        if s.li == Rgb::ZERO {
            return None;
        }
        Some(LightSample {
            p: s.wi,
            n: -s.wi,
            wi: s.wi,
            dist: f32::INFINITY,
            li: s.li,
            pdf: s.pdf,
            delta: false,
        })
    }
}
