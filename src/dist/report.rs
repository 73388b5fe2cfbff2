//! What the server measured of a distributed render.

/// One worker's figures.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct WorkerStats {
    /// Host and connection or rank, as the server names it.
    pub name: String,
    pub threads: u32,
    pub tasks: u64,
    pub pixels: u64,
    pub rays: u64,
    /// Thread time spent rendering, summed over the worker's threads.
    pub busy_seconds: f64,
    /// Thread time from `Loaded` to the end of the render not spent rendering.
    pub idle_seconds: f64,
}

/// One finished task, as the server saw it: the input of the scaling model.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct TaskRecord {
    pub id: u64,
    pub worker: String,
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
    pub samples: u32,
    /// The worker's time rendering it.
    pub busy_seconds: f64,
    /// Seconds since the first worker was ready, when the result arrived.
    pub done_at: f64,
    /// The result's encoded size.
    pub bytes: u64,
}

impl TaskRecord {
    pub const CSV_HEADER: &'static str = "id,worker,x,y,w,h,samples,busy_seconds,done_at,bytes";

    pub fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{:.9},{:.9},{}",
            self.id,
            self.worker.replace(',', ";"),
            self.x,
            self.y,
            self.w,
            self.h,
            self.samples,
            self.busy_seconds,
            self.done_at,
            self.bytes
        )
    }
}

/// The server's account of a render.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct DistReport {
    /// Samples per pixel rendered: all that were asked for, or where a progressive render
    /// stopped.
    #[serde(skip)]
    pub spp: u32,
    /// What ended the render.
    pub stopped_by: super::passes::Stopped,
    /// The estimated relMSE of the final film.
    #[serde(skip)]
    pub est_rel_mse: f64,
    /// Every pass: samples per pixel, seconds and estimated relMSE at its end.
    pub passes: Vec<super::passes::PassRecord>,
    pub transport: String,
    /// Processes taking part, server included.
    pub ranks: usize,
    /// Render time: from the first ready worker (or the `--wait-workers`-th) to the last
    /// result, loading excluded.
    pub seconds: f64,
    /// From the start of serving to the first ready worker (workers loading the scene).
    pub wait_seconds: f64,
    pub rays: u64,
    pub nan_samples: u64,
    /// Render threads over all workers that took part.
    pub threads: usize,
    /// CPU time of the server: its loop and the transport's threads.
    pub server_cpu_seconds: f64,
    pub bytes_sent: u64,
    pub bytes_received: u64,
    /// Scene files sent to workers that lacked them, and their bytes (TCP; in `bytes_sent`
    /// too).
    pub files_sent: u64,
    pub file_bytes_sent: u64,
    pub tasks: u64,
    /// Tasks handed out again because their worker left, failed, broke the protocol or
    /// stalled past the task timeout.
    pub requeued_tasks: u64,
    /// Workers dropped: they failed, left mid-render or broke the protocol.
    pub dropped_workers: Vec<String>,
    /// Workers whose tasks were reassigned after the task timeout (once per stall).
    pub stalled_workers: Vec<String>,
    /// Results that came for tasks already reassigned: ignored, never merged twice.
    pub late_results: u64,
    /// TCP connections refused before they were workers (failed or timed-out handshakes).
    pub refused_connections: u64,
    /// The server process's peak resident memory, in bytes.
    pub server_peak_rss_bytes: u64,
    pub workers: Vec<WorkerStats>,
    /// Every finished task (written by `--task-log`, not part of `--stats`).
    #[serde(skip)]
    pub task_log: Vec<TaskRecord>,
}
