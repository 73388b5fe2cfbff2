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

/// The server's account of a render.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct DistReport {
    pub transport: String,
    /// Processes taking part, server included.
    pub ranks: usize,
    /// From the first ready worker to the last result.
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
    pub tasks: u64,
    /// Tasks handed out again because their worker left or failed.
    pub requeued_tasks: u64,
    /// Workers dropped: they failed, left mid-render or broke the protocol.
    pub dropped_workers: Vec<String>,
    pub workers: Vec<WorkerStats>,
}
