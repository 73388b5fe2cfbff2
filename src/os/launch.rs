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

/// What [`fit_binding`] did.
#[derive(Debug, PartialEq)]
pub enum Binding {
    /// The rank's CPUs were its share of the node already (or the OS does not say).
    Kept,
    /// The launcher bound the rank to `from` CPUs; it now runs on the node's `to`.
    Widened { from: usize, to: usize },
    /// Widening was needed but the OS refused it.
    Refused {
        from: usize,
        share: usize,
        why: String,
    },
}

/// Widens a worker rank's CPU binding to its node's when the launcher left it fewer CPUs
/// than its fair share of them (`node`: the CPUs the node's ranks are bound to together;
/// `workers_here`: the worker ranks sharing them). Call it before starting render threads,
/// which inherit the binding.
pub fn fit_binding(node: Option<super::affinity::CpuMask>, workers_here: usize) -> Binding {
    use super::affinity;
    let (Some(node), Some(own)) = (node, affinity::current()) else {
        return Binding::Kept;
    };
    let from = affinity::count(&own);
    let Some(share) = affinity::plan(from, affinity::count(&node), workers_here) else {
        return Binding::Kept;
    };
    match affinity::widen_to(&node) {
        Ok(()) => Binding::Widened {
            from,
            to: affinity::count(&node),
        },
        Err(why) => Binding::Refused { from, share, why },
    }
}

/// What to tell the user about a [`Binding`], or `None` when there is nothing to say.
pub fn binding_note(b: &Binding, rank: i32, workers_here: usize) -> Option<String> {
    const HOW: &str = "to choose the binding yourself, pass `--bind-to none` to mpirun or \
                       `--cpus-per-task=N` to srun";
    match b {
        Binding::Kept => None,
        Binding::Widened { from, to } => Some(format!(
            "rank {rank}: the launcher bound this rank to {from} CPU(s) of the {to} its node's \
             {workers_here} worker rank(s) share; it now runs on all {to}. To avoid this note, {HOW}"
        )),
        Binding::Refused { from, share, why } => Some(format!(
            "rank {rank}: the launcher bound this rank to {from} CPU(s), fewer than its share \
             of {share}, and widening it failed ({why}): it renders on {from}. To fix it, {HOW}"
        )),
    }
}
