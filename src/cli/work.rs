//! `distray work`: a TCP worker.
use super::args::{TcpArgs, ThreadsArg, seconds_flag};
use crate::dist::cache::{Cache, DEFAULT_LIMIT};
use crate::dist::tcp::TcpLink;
use crate::dist::worker::SceneSource;
use crate::dist::{Fetching, FromDisk, run_worker};
use anyhow::{Result, anyhow};
use std::path::PathBuf;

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
    /// Where the scene files received from servers are kept, by hash, for later renders
    /// [default: $XDG_CACHE_HOME/distray, else ~/.cache/distray, else .distray-cache in the
    /// working directory].
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Most bytes the cache folder may hold: least recently used entries make room, and a
    /// server cannot make this worker store more.
    #[arg(long, value_name = "BYTES", default_value_t = DEFAULT_LIMIT)]
    pub cache_limit: u64,
    /// Use only this machine's copy of the scene's files: refuse, naming the file, when one
    /// is missing or differs from the server's, instead of fetching it.
    #[arg(long)]
    pub no_fetch: bool,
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
    let source: Box<dyn SceneSource> = if a.no_fetch {
        Box::new(FromDisk { root: Some(root) })
    } else {
        Box::new(Fetching {
            root,
            cache: Cache::new(a.cache.unwrap_or_else(Cache::default_dir), a.cache_limit),
            server: a.connect.clone(),
            max_frame: config.max_frame,
        })
    };
    run_worker(&mut link, &tx, &rx, &*source, threads)
        .map_err(|e| anyhow!("worker for {}: {e}", a.connect))
}
