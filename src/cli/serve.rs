//! `distray serve`: the TCP server.
use super::job::{Job, JobArgs};
use crate::dist::protocol::DEFAULT_MAX_FRAME;
use crate::dist::serve;
use crate::dist::tcp::TcpServer;
use anyhow::Result;

#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    #[command(flatten)]
    pub job: JobArgs,
    /// Address to listen on, HOST:PORT (port 0 picks a free port, printed on stderr).
    #[arg(long, default_value = "127.0.0.1:7878")]
    pub listen: String,
    /// Hand out no task before this many workers are ready (by default rendering starts with
    /// the first; workers may join at any time either way).
    #[arg(long, default_value_t = 1)]
    pub wait_workers: usize,
    /// Largest frame accepted from a worker, in bytes.
    #[arg(long, default_value_t = DEFAULT_MAX_FRAME)]
    pub max_frame: usize,
}

pub fn run(a: ServeArgs) -> Result<()> {
    if a.wait_workers == 0 {
        anyhow::bail!("--wait-workers must be at least 1");
    }
    let job = Job::prepare(&a.job)?;
    let load = job.load_message()?;
    let mut tcp = TcpServer::bind(&a.listen, a.max_frame).map_err(anyhow::Error::msg)?;
    eprintln!("distray: listening on {}", tcp.local_addr());
    if !tcp.local_addr().ip().is_loopback() {
        eprintln!(
            "distray: warning: {} is reachable from other machines and workers are not \
             authenticated; serve only on a trusted network",
            tcp.local_addr()
        );
    }
    let watch = job.watch();
    let (film, report) = serve(&mut tcp, &load, &watch.options(a.wait_workers))?;
    watch.bar.finish_and_clear();
    job.finish(&film, &report)
}
