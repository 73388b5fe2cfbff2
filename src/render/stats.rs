//! Render statistics: the summary line and the `--stats` JSON.
use super::settings::Settings;
use crate::dist::report::{DistReport, WorkerStats};

/// Figures of one render.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RenderStats {
    /// Render time: from the first ready worker to the last result, loading excluded.
    pub seconds: f64,
    pub load_seconds: f64,
    /// Time the server waited for the first worker to load the scene.
    pub wait_seconds: f64,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub camera_samples: u64,
    pub rays: u64,
    pub samples_per_second: f64,
    pub rays_per_second: f64,
    pub nan_samples: u64,
    /// Render threads over all workers.
    pub threads: usize,
    /// `"local"`, `"tcp"` or `"mpi"`.
    pub transport: String,
    /// Processes taking part, server included.
    pub ranks: usize,
    pub integrator: String,
    pub max_depth: u32,
    pub seed: u64,
    pub bvh_build_seconds: f64,
    /// CPU time of the server (its loop and its transport's threads) ...
    pub server_cpu_seconds: f64,
    /// ... as a share of the render's wall time.
    pub server_cpu_share: f64,
    /// Bytes the server sent and received (encoded messages, plus frame headers on TCP).
    pub bytes_sent: u64,
    pub bytes_received: u64,
    pub tasks: u64,
    pub requeued_tasks: u64,
    pub dropped_workers: Vec<String>,
    pub workers: Vec<WorkerStats>,
}

impl RenderStats {
    pub fn new(settings: &Settings, r: &DistReport) -> Self {
        let camera_samples = settings.width as u64 * settings.height as u64 * settings.spp as u64;
        let seconds = r.seconds;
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
            wait_seconds: r.wait_seconds,
            width: settings.width,
            height: settings.height,
            spp: settings.spp,
            camera_samples,
            rays: r.rays,
            samples_per_second: per(camera_samples),
            rays_per_second: per(r.rays),
            nan_samples: r.nan_samples,
            threads: r.threads,
            transport: r.transport.clone(),
            ranks: r.ranks,
            integrator: settings.integrator.name().into(),
            max_depth: settings.max_depth,
            seed: settings.seed,
            bvh_build_seconds: 0.0,
            server_cpu_seconds: r.server_cpu_seconds,
            server_cpu_share: if seconds > 0.0 {
                r.server_cpu_seconds / seconds
            } else {
                0.0
            },
            bytes_sent: r.bytes_sent,
            bytes_received: r.bytes_received,
            tasks: r.tasks,
            requeued_tasks: r.requeued_tasks,
            dropped_workers: r.dropped_workers.clone(),
            workers: r.workers.clone(),
        }
    }

    /// The one-line summary printed after every render.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "rendered {}x{} at {} spp ({}) in {:.3} s: {} rays, {:.3} M samples/s, {} NaN/Inf samples discarded",
            self.width,
            self.height,
            self.spp,
            self.integrator,
            self.seconds,
            self.rays,
            self.samples_per_second / 1e6,
            self.nan_samples
        );
        if self.transport != "local" {
            s += &format!(
                "; {} tasks over {} with {} workers, {} threads; server CPU {:.2}%",
                self.tasks,
                self.transport,
                self.workers.iter().filter(|w| w.tasks > 0).count(),
                self.threads,
                100.0 * self.server_cpu_share
            );
        }
        s
    }
}
