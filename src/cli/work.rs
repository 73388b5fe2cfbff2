//! `distray work`: a TCP worker.
use super::job::{seconds_flag, threads_flag};
use crate::dist::protocol::DEFAULT_MAX_FRAME;
use crate::dist::tcp::{TcpConfig, TcpLink};
use crate::dist::token::Token;
use crate::dist::{FromDisk, launch, run_worker};
use crate::scene::Root;
use anyhow::{Result, anyhow};
use std::path::PathBuf;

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
    /// The shared secret, as the server's (at least 16 bytes) [default: $DISTRAY_TOKEN, if
    /// set].
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// Read only files inside this folder: the server's paths are taken relative to it, and
    /// absolute paths, `..` and symlinks leading out are refused [default: the working
    /// directory].
    #[arg(long)]
    pub root: Option<PathBuf>,
    /// Seconds the server has to complete the handshake.
    #[arg(long, default_value_t = 30.0)]
    pub peer_timeout: f64,
    /// Largest frame accepted from the server, in bytes.
    #[arg(long, default_value_t = DEFAULT_MAX_FRAME)]
    pub max_frame: usize,
}

pub fn run(a: WorkArgs) -> Result<()> {
    // SIGUSR1 and SIGTERM are the server's cue to checkpoint; a worker waits for its Quit.
    let _ = super::job::interrupt_flag();
    let threads = threads_flag(a.threads)?.unwrap_or_else(launch::all_cores);
    let retry = seconds_flag("--retry", a.retry)?;
    let peer_timeout = seconds_flag("--peer-timeout", a.peer_timeout)?;
    if peer_timeout.is_zero() {
        anyhow::bail!("--peer-timeout must be positive");
    }
    let root = Root::from_flag(a.root.as_deref()).map_err(anyhow::Error::msg)?;
    let config = TcpConfig {
        max_frame: a.max_frame,
        token: Token::from_args(a.token_file.as_deref()).map_err(anyhow::Error::msg)?,
        peer_timeout,
    };
    let (tx, rx) = std::sync::mpsc::channel();
    let mut link =
        TcpLink::connect(&a.connect, tx.clone(), &config, retry).map_err(anyhow::Error::msg)?;
    let source = FromDisk { root: Some(root) };
    run_worker(&mut link, &tx, &rx, &source, threads)
        .map_err(|e| anyhow!("worker for {}: {e}", a.connect))
}
