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
}

pub fn run(a: RenderArgs) -> Result<()> {
    let threads = a.threads.given()?;
    if launch::is_mpi_launch() {
        return super::mpi_run::run(&a.job, threads);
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
