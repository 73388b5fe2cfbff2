//! `distray render`: in-process, or as an MPI job when started by mpirun or srun.
use super::args::ThreadsArg;
use super::job::{Job, JobArgs};
use crate::os::launch;
use anyhow::Result;

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub job: JobArgs,
    #[command(flatten)]
    pub threads: ThreadsArg,
    /// Under MPI: ranks in groups of this many, each led by its first rank, which hands out
    /// the group's work and merges its results, so that rank 0 serves the groups, not every
    /// rank; 0 for no groups. The image is the same either way [default: groups of 16 above
    /// 4096 worker ranks, else none].
    #[arg(long, value_name = "RANKS")]
    pub group_size: Option<u32>,
}

pub fn run(a: RenderArgs) -> Result<()> {
    let threads = a.threads.given()?;
    if launch::is_mpi_launch() {
        return super::mpi_run::run(&a.job, threads, a.group_size);
    }
    if a.group_size.is_some() {
        anyhow::bail!("--group-size groups MPI ranks: it applies under mpirun or srun only");
    }
    let job = Job::prepare(&a.job)?;
    let threads = threads.unwrap_or_else(launch::all_cores);
    let watch = job.watch();
    let (film, report) = crate::dist::render_local_workers(
        &job.loaded.scene,
        &job.camera,
        &job.settings,
        &[threads],
        &watch.options(1),
    )?;
    watch.bar.finish_and_clear();
    job.finish(&film, &report)
}
