//! `distray work`: a TCP worker.
use super::args::{TcpArgs, ThreadsArg, seconds_flag};
use crate::dist::tcp::TcpLink;
use crate::dist::{FromDisk, run_worker};
use anyhow::{Result, anyhow};

#[derive(clap::Args, Debug)]
pub struct WorkArgs {
    /// The server's address, HOST:PORT.
    #[arg(long)]
    pub connect: String,
    #[command(flatten)]
    pub threads: ThreadsArg,
    /// Keep trying to connect for this many seconds (for a server that is still starting).
    #[arg(long, default_value_t = 0.0)]
    pub retry: f64,
    #[command(flatten)]
    pub tcp: TcpArgs,
}

pub fn run(a: WorkArgs) -> Result<()> {
    // SIGUSR1 and SIGTERM are the server's cue to checkpoint; a worker waits for its Quit.
    let _ = super::job::interrupt_flag();
    let threads = a.threads.or_all_cores()?;
    let retry = seconds_flag("--retry", a.retry)?;
    let (config, root) = a.tcp.resolve()?;
    let (tx, rx) = std::sync::mpsc::channel();
    let mut link =
        TcpLink::connect(&a.connect, tx.clone(), &config, retry).map_err(anyhow::Error::msg)?;
    let source = FromDisk { root: Some(root) };
    run_worker(&mut link, &tx, &rx, &source, threads)
        .map_err(|e| anyhow!("worker for {}: {e}", a.connect))
}
