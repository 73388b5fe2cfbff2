//! How this process was started: alone, or as one rank of an MPI job (mpirun or srun); and
//! how many render threads a rank should run.

/// The number of ranks the launcher started, from its environment: Open MPI's `mpirun`
/// (`OMPI_COMM_WORLD_SIZE`), PMI/PMIx launchers such as MPICH's and `srun --mpi=...`
/// (`PMI_SIZE`, `PMIX_RANK` with Slurm's task count), or `srun` itself (`SLURM_STEP_NUM_TASKS`).
pub fn launched_ranks() -> Option<usize> {
    let var = |k: &str| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
    };
    var("OMPI_COMM_WORLD_SIZE")
        .or_else(|| var("PMI_SIZE"))
        .or_else(|| {
            std::env::var_os("SLURM_STEP_ID")
                .and(var("SLURM_STEP_NUM_TASKS").or_else(|| var("SLURM_NTASKS")))
        })
}

/// Whether to run as an MPI job: started by a launcher with more than one rank.
pub fn is_mpi_launch() -> bool {
    launched_ranks().is_some_and(|n| n > 1)
}

/// Render threads for one rank when `--threads` is not given: Slurm's `--cpus-per-task` if
/// set, else this process's cores shared among the `workers_here` worker ranks on this node.
pub fn default_threads(workers_here: usize) -> usize {
    if let Some(n) = std::env::var("SLURM_CPUS_PER_TASK")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
    {
        return n;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (cores / workers_here.max(1)).max(1)
}

/// All cores of this process.
pub fn all_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
