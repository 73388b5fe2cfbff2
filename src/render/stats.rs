//! Render statistics: the summary line and the `--stats` JSON.
use super::settings::Settings;

/// Figures of one render.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RenderStats {
    /// Render time, excluding loading.
    pub seconds: f64,
    pub load_seconds: f64,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub camera_samples: u64,
    pub rays: u64,
    pub samples_per_second: f64,
    pub rays_per_second: f64,
    pub nan_samples: u64,
    pub threads: usize,
    pub transport: String,
    pub integrator: String,
    pub max_depth: u32,
    pub seed: u64,
    pub bvh_build_seconds: f64,
}

impl RenderStats {
    pub fn new(
        settings: &Settings,
        seconds: f64,
        rays: u64,
        nan_samples: u64,
        threads: usize,
    ) -> Self {
        let camera_samples = settings.width as u64 * settings.height as u64 * settings.spp as u64;
        let per = |n: u64| {
            if seconds > 0.0 {
                n as f64 / seconds
            } else {
                0.0
            }
        };
        RenderStats {
            seconds,
            load_seconds: 0.0,
            width: settings.width,
            height: settings.height,
            spp: settings.spp,
            camera_samples,
            rays,
            samples_per_second: per(camera_samples),
            rays_per_second: per(rays),
            nan_samples,
            threads,
            transport: "local".into(),
            integrator: settings.integrator.name().into(),
            max_depth: settings.max_depth,
            seed: settings.seed,
            bvh_build_seconds: 0.0,
        }
    }

    /// The one-line summary printed after every render.
    pub fn summary(&self) -> String {
        format!(
            "rendered {}x{} at {} spp ({}) in {:.3} s: {} rays, {:.3} M samples/s, {} NaN/Inf samples discarded",
            self.width,
            self.height,
            self.spp,
            self.integrator,
            self.seconds,
            self.rays,
            self.samples_per_second / 1e6,
            self.nan_samples
        )
    }
}
