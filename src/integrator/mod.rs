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

/// A configured integrator.
#[derive(Clone, Copy, Debug)]
pub struct Integrator {
    pub kind: IntegratorKind,
    /// Maximum path segments, counted as Mitsuba 3 does: 1 = emitters seen directly,
    /// 2 = direct lighting only.
    pub max_depth: u32,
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
        match self.kind {
            IntegratorKind::Whitted => {
                whitted::radiance(scene, ray, self.max_depth, rng, scratch, counters)
            }
            IntegratorKind::Path => path::radiance(scene, ray, self.max_depth, rng, counters),
            IntegratorKind::Constant => Rgb::ONE,
        }
    }
}
