//! `distray serve`: the TCP server.
use super::job::{Job, JobArgs, seconds_flag};
use crate::dist::protocol::DEFAULT_MAX_FRAME;
use crate::dist::serve;
use crate::dist::tcp::{TcpConfig, TcpServer};
use crate::dist::token::Token;
use crate::scene::Root;
use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    #[command(flatten)]
    pub job: JobArgs,
    /// Address to listen on, HOST:PORT (port 0 picks a free port, printed on stderr). Any
    /// address but loopback needs a token.
    #[arg(long, default_value = "127.0.0.1:7878")]
    pub listen: String,
    /// The shared secret workers must prove they hold (at least 16 bytes; surrounding
    /// whitespace is ignored) [default: $DISTRAY_TOKEN, if set].
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// Hand out no task before this many workers are ready (by default rendering starts with
    /// the first; workers may join at any time either way).
    #[arg(long, default_value_t = 1)]
    pub wait_workers: usize,
    /// A worker that holds tasks and sends nothing for this many seconds is stalled: its
    /// tasks go to others, and its late results are ignored [default: 10 median task times,
    /// at least 30 s].
    #[arg(long)]
    pub task_timeout: Option<f64>,
    /// With no worker connected for this many seconds, stop with an error (and a checkpoint
    /// to resume from); 0 waits for ever.
    #[arg(long, default_value_t = 600.0)]
    pub worker_wait: f64,
    /// Seconds a connection has for its handshake, and a frame for its bytes once it has
    /// started; slower peers are dropped.
    #[arg(long, default_value_t = 30.0)]
    pub peer_timeout: f64,
    /// Read only the scene, camera and assets inside this folder, and name them to workers
    /// relative to it [default: the working directory].
    #[arg(long)]
    pub root: Option<PathBuf>,
    /// Largest frame accepted from a worker, in bytes.
    #[arg(long, default_value_t = DEFAULT_MAX_FRAME)]
    pub max_frame: usize,
}

pub fn run(a: ServeArgs) -> Result<()> {
    if a.wait_workers == 0 {
        anyhow::bail!("--wait-workers must be at least 1");
    }
    let task_timeout = match a.task_timeout {
        Some(t) if t <= 0.0 => anyhow::bail!("--task-timeout must be positive, not {t}"),
        Some(t) => Some(seconds_flag("--task-timeout", t)?),
        None => None,
    };
    let worker_wait = seconds_flag("--worker-wait", a.worker_wait)?;
    let peer_timeout = seconds_flag("--peer-timeout", a.peer_timeout)?;
    if peer_timeout.is_zero() {
        anyhow::bail!("--peer-timeout must be positive");
    }
    let token = Token::from_args(a.token_file.as_deref()).map_err(anyhow::Error::msg)?;
    let root = Root::from_flag(a.root.as_deref()).map_err(anyhow::Error::msg)?;
    let job = Job::prepare_in(&a.job, Some(root))?;
    let load = job.load_message()?;
    let config = TcpConfig {
        max_frame: a.max_frame,
        token,
        peer_timeout,
    };
    let mut tcp = TcpServer::bind(&a.listen, config).map_err(anyhow::Error::msg)?;
    eprintln!("distray: listening on {}", tcp.local_addr());
    let watch = job.watch();
    let mut opts = watch.options(a.wait_workers);
    opts.task_timeout = task_timeout;
    opts.worker_wait = (!worker_wait.is_zero()).then_some(worker_wait);
    let (film, report) = serve(&mut tcp, &load, &opts)?;
    watch.bar.finish_and_clear();
    job.finish(&film, &report)
}
