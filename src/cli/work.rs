//! `distray work`: a TCP worker.
use super::job::threads_flag;
use crate::dist::protocol::DEFAULT_MAX_FRAME;
use crate::dist::tcp::TcpLink;
use crate::dist::{FromDisk, launch, run_worker};
use anyhow::{Result, anyhow};
use std::time::Duration;

#[derive(clap::Args, Debug)]
pub struct WorkArgs {
    /// The server's address, HOST:PORT.
    #[arg(long)]
    pub connect: String,
    /// Render threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Keep trying to connect for this many seconds (for a server that is still starting).
    #[arg(long, default_value_t = 0.0)]
    pub retry: f64,
    /// Largest frame accepted from the server, in bytes.
    #[arg(long, default_value_t = DEFAULT_MAX_FRAME)]
    pub max_frame: usize,
}

pub fn run(a: WorkArgs) -> Result<()> {
    // SIGUSR1 and SIGTERM are the server's cue to checkpoint; a worker waits for its Quit.
    let _ = super::job::interrupt_flag();
    let threads = threads_flag(a.threads)?.unwrap_or_else(launch::all_cores);
    if !(a.retry.is_finite() && a.retry >= 0.0) {
        return Err(anyhow!(
            "--retry must be a number of seconds, not {}",
            a.retry
        ));
    }
    let (tx, rx) = std::sync::mpsc::channel();
    let mut link = TcpLink::connect(
        &a.connect,
        tx.clone(),
        a.max_frame,
        Duration::from_secs_f64(a.retry),
    )
    .map_err(anyhow::Error::msg)?;
    run_worker(&mut link, &tx, &rx, &FromDisk, threads)
        .map_err(|e| anyhow!("worker for {}: {e}", a.connect))
}
