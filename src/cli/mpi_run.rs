//! `distray render` under mpirun or srun: rank 0 serves, the other ranks work.
use super::job::JobArgs;
use anyhow::Result;

#[cfg(not(feature = "mpi"))]
pub fn run(_: &JobArgs, _: Option<usize>, _: Option<u32>) -> Result<()> {
    anyhow::bail!(
        "started by an MPI launcher with {} ranks, but this distray was built without MPI; \
         rebuild with `cargo build --release --features mpi` (or run it without mpirun to render locally)",
        crate::os::launch::launched_ranks().unwrap_or(0)
    )
}

#[cfg(feature = "mpi")]
pub fn run(args: &JobArgs, threads: Option<usize>, group_size: Option<u32>) -> Result<()> {
    use super::job::Job;
    use crate::dist::groups::{Groups, Role};
    use crate::dist::mpi::Mpi;
    use crate::dist::relay::{RelayError, run_relay};
    use crate::dist::transport::Peers;
    use crate::dist::worker::SceneSource;
    use crate::dist::{FromCopies, FromDisk, Message, WorkerError, bundle, run_worker, serve};
    use crate::os::launch;

    let mpi = Mpi::init().map_err(anyhow::Error::msg)?;
    // Every rank parses the same command line: a bad size ends them all alike.
    let groups = Groups::new(mpi.size(), group_size)?;
    let role = groups.role(mpi.rank() as u32);
    if mpi.rank() == 0 {
        let mut server = mpi.server_for(groups.top());
        if groups.any() {
            eprintln!(
                "distray: {} worker ranks in groups of {}: rank 0 serves {} of them (the leaders, \
                 and the ranks of no group)",
                mpi.size() - 1,
                groups.size(),
                groups.top().len()
            );
        }
        let prepared = Job::prepare(args).and_then(|job| Ok((job.load_message()?, job)));
        // Workers wait for messages until told to quit: release them before reporting an error
        // (a group's leader releases its ranks).
        let top = groups.top();
        let release = |server: &mut crate::dist::mpi::MpiServer<'_>| {
            for &r in &top {
                let _ = server.send(r, &Message::Quit);
            }
        };
        // The scene's files, read here once, reach every rank by broadcast (an empty bundle
        // when the job cannot start or a file cannot be read: workers then read their disks).
        // `DISTRAY_MPI_LOAD=disk` has every rank read its own copy, to measure the difference.
        let from_disk = std::env::var("DISTRAY_MPI_LOAD").is_ok_and(|v| v == "disk");
        let bundle = match &prepared {
            Ok(_) if from_disk => Vec::new(),
            Ok((load, _)) => bundle::read_files(load).unwrap_or_else(|e| {
                eprintln!("distray: the workers read the scene's files themselves: {e}");
                Vec::new()
            }),
            Err(_) => Vec::new(),
        };
        drop(mpi.broadcast(Some(bundle)));
        let (load, job) = match prepared {
            Ok(x) => x,
            Err(e) => {
                release(&mut server);
                return Err(e);
            }
        };
        let watch = job.watch();
        let result = serve(&mut server, &load, &watch.options(1));
        watch.bar.finish_and_clear();
        if result.is_err() {
            release(&mut server);
        }
        let (film, report) = result?;
        drop(server);
        job.finish(&film, &report)
    } else {
        // A job's SIGUSR1 or SIGTERM is for the server (rank 0) to checkpoint; a worker
        // must outlive it until told to quit.
        let _ = super::job::interrupt_flag();
        let binding = launch::fit_binding(mpi.node_cpus(), mpi.workers_here());
        if mpi.first_worker_here()
            && let Some(note) = launch::binding_note(&binding, mpi.rank(), mpi.workers_here())
        {
            eprintln!("distray: {note}");
        }
        let threads = threads.unwrap_or_else(|| launch::default_threads(mpi.workers_here()));
        let received = mpi.broadcast(None);
        let source: Box<dyn SceneSource> = if received.is_empty() {
            Box::new(FromDisk { root: None })
        } else {
            match bundle::decode(&received) {
                Ok(files) => Box::new(FromCopies::new(files)),
                Err(e) => {
                    eprintln!(
                        "distray: rank {}: {e}; reading the files from disk",
                        mpi.rank()
                    );
                    Box::new(FromDisk { root: None })
                }
            }
        };
        drop(received);
        let server = match role {
            Role::Leader { members } => {
                // A leader renders nothing: it serves its ranks, for rank 0.
                drop(source);
                let name = format!("group of rank {}", mpi.rank());
                return match run_relay(&mut mpi.relay(), &members, &name) {
                    Ok(()) => Ok(()),
                    Err(RelayError::Refused(reason)) => {
                        eprintln!(
                            "distray: rank {}'s group takes no part: {reason}",
                            mpi.rank()
                        );
                        Ok(())
                    }
                    Err(e) => {
                        eprintln!("distray: rank {}: {e}; aborting the MPI job", mpi.rank());
                        mpi.abort(1)
                    }
                };
            }
            Role::Worker { server } => server,
            Role::Server => unreachable!("rank 0 serves"),
        };
        let mut link = mpi.link_to(server);
        let (tx, rx) = std::sync::mpsc::channel();
        match run_worker(&mut link, &tx, &rx, source.as_ref(), threads) {
            Ok(()) => Ok(()),
            // Rank 0 has reported it and renders on without this rank. Exit 0: a non-zero
            // status would make mpirun kill the whole job, rank 0's render with it.
            Err(WorkerError::Refused(reason)) => {
                eprintln!("distray: rank {} takes no part: {reason}", mpi.rank());
                Ok(())
            }
            Err(e) => {
                eprintln!("distray: rank {}: {e}; aborting the MPI job", mpi.rank());
                mpi.abort(1)
            }
        }
    }
}
