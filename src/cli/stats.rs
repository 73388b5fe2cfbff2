//! Render statistics: the summary line and the `--stats` JSON.
use crate::dist::report::DistReport;
use crate::image::DiffReport;
use crate::render::Settings;

/// Figures of one render: the settings and rates, and the server's account of it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RenderStats {
    pub load_seconds: f64,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub camera_samples: u64,
    pub samples_per_second: f64,
    pub rays_per_second: f64,
    pub integrator: String,
    pub max_depth: u32,
    pub seed: u64,
    pub bvh_build_seconds: f64,
    /// The instruction-set level of this process's tile kernel (`DISTRAY_ISA`).
    pub isa: String,
    /// The server's CPU time as a share of the render's wall time.
    pub server_cpu_share: f64,
    /// The render's own estimate of its relMSE (see [`crate::render::film`]).
    pub est_rel_mse: f64,
    /// With `--reference`: the true `rmse` and `rel_mse`.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceError>,
    /// Render seconds, rays, NaN samples, transport, ranks, server CPU, bytes and the
    /// per-worker figures (see [`DistReport`]), at the top level of the JSON.
    #[serde(flatten)]
    pub dist: DistReport,
    /// The scene's load warnings (skipped triangles, repaired normals, ...), counted.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// The true errors of a render against its `--reference`, from its [`DiffReport`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ReferenceError {
    /// Root mean square error over pixels and channels.
    pub rmse: f64,
    /// Mean over pixels and channels of (image − reference)² / (reference² + ε).
    pub rel_mse: f64,
}

impl From<&DiffReport> for ReferenceError {
    fn from(d: &DiffReport) -> Self {
        ReferenceError {
            rmse: d.rmse,
            rel_mse: d.rel_mse,
        }
    }
}

impl RenderStats {
    pub fn new(settings: &Settings, r: &DistReport) -> Self {
        // A progressive render may stop before all of `settings.spp`.
        let spp = if r.spp > 0 { r.spp } else { settings.spp };
        let camera_samples = settings.width as u64 * settings.height as u64 * spp as u64;
        let per = |n: f64| if r.seconds > 0.0 { n / r.seconds } else { 0.0 };
        RenderStats {
            load_seconds: 0.0,
            width: settings.width,
            height: settings.height,
            spp,
            camera_samples,
            samples_per_second: per(camera_samples as f64),
            rays_per_second: per(r.rays as f64),
            integrator: settings.integrator.name().into(),
            max_depth: settings.max_depth,
            seed: settings.seed,
            bvh_build_seconds: 0.0,
            isa: crate::render::isa::current().name().into(),
            server_cpu_share: per(r.server_cpu_seconds),
            est_rel_mse: r.est_rel_mse,
            reference: None,
            dist: r.clone(),
            warnings: Vec::new(),
        }
    }

    /// The one-line summary printed after every render.
    pub fn summary(&self) -> String {
        let d = &self.dist;
        let mut s = format!(
            "rendered {}x{} at {} spp ({}) in {:.3} s: {} rays, {:.3} M samples/s, {} NaN/Inf samples discarded",
            self.width,
            self.height,
            self.spp,
            self.integrator,
            d.seconds,
            d.rays,
            self.samples_per_second / 1e6,
            d.nan_samples
        );
        s += &format!("; est. relMSE {:.3e}", self.est_rel_mse);
        if d.stopped_by != crate::dist::Stopped::Samples {
            s += &format!(" (stopped by {})", d.stopped_by.name());
        }
        if let Some(e) = &self.reference {
            s += &format!(
                ", against the reference: relMSE {:.3e}, RMSE {:.3e}",
                e.rel_mse, e.rmse
            );
        }
        if d.transport != "local" {
            s += &format!(
                "; {} tasks over {} with {} workers, {} threads; server CPU {:.2}%",
                d.tasks,
                d.transport,
                d.workers.iter().filter(|w| w.tasks > 0).count(),
                d.threads,
                100.0 * self.server_cpu_share
            );
        }
        s
    }
}
