//! Integrators: radiance along one camera ray. They know nothing of tiles, threads or
//! distribution; the renderer calls [`Integrator::radiance`] once per camera sample.
pub mod direct;
pub mod path;
pub mod whitted;

use crate::geometry::Ray;
use crate::math::Rgb;
use crate::math::rng::SampleRng;
use crate::scene::Scene;
pub use crate::scene::desc::IntegratorKind;

/// Per-thread counters.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counters {
    /// Every ray traced: camera, bounce and shadow rays.
    pub rays: u64,
}

/// Per-thread scratch memory, reused across samples.
#[derive(Default)]
pub struct Scratch {
    pub stack: Vec<whitted::Branch>,
}

/// A configured integrator. The benchmark's `IntegratorKind::Constant` traces no ray and is
/// not one: the tile kernel fills its tiles itself.
#[derive(Clone, Copy, Debug)]
pub enum Integrator {
    /// Whitted-style ray tracing, `max_depth` path segments at most (counted as Mitsuba 3
    /// does: 1 = emitters seen directly, 2 = direct lighting only).
    Whitted { max_depth: u32 },
    /// Unidirectional path tracing, `max_depth` path segments at most (counted as above).
    Path { max_depth: u32 },
}

impl Integrator {
    /// Radiance arriving along `ray` (unit direction) from the scene.
    #[inline(always)]
    pub fn radiance(
        &self,
        scene: &Scene,
        ray: Ray,
        rng: &mut SampleRng,
        scratch: &mut Scratch,
        counters: &mut Counters,
    ) -> Rgb {
        match *self {
            Integrator::Whitted { max_depth } => {
                whitted::radiance(scene, ray, max_depth, rng, scratch, counters)
            }
            Integrator::Path { max_depth } => path::radiance(scene, ray, max_depth, rng, counters),
        }
    }
}
