//! `distray serve`: the TCP server.
use super::args::{TcpArgs, seconds_flag};
use super::job::{Job, JobArgs};
use crate::dist::serve;
use crate::dist::tcp::TcpServer;
use anyhow::Result;

#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    #[command(flatten)]
    pub job: JobArgs,
    /// Address to listen on, HOST:PORT (port 0 picks a free port, printed on stderr). Any
    /// address but loopback needs a token.
    #[arg(long, default_value = "127.0.0.1:7878")]
    pub listen: String,
    #[command(flatten)]
    pub tcp: TcpArgs,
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
    let (config, root) = a.tcp.resolve()?;
    let job = Job::prepare_in(&a.job, Some(root.clone()))?;
    let load = job.load_message()?;
    let mut tcp = TcpServer::bind(&a.listen, config).map_err(anyhow::Error::msg)?;
    eprintln!("distray: listening on {}", tcp.local_addr());
    let watch = job.watch();
    let mut opts = watch.options(a.wait_workers);
    opts.task_timeout = task_timeout;
    opts.worker_wait = (!worker_wait.is_zero()).then_some(worker_wait);
    opts.send_files = Some(root);
    let (film, report) = serve(&mut tcp, &load, &opts)?;
    watch.bar.finish_and_clear();
    job.finish(&film, &report)
}
