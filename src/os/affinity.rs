//! Which CPUs this process may run on, and widening that set when a launcher bound a rank
//! more narrowly than its node's share.
//!
//! Open MPI binds each rank to one core when a job has two ranks or fewer (and to a socket or
//! NUMA domain above that). `mpirun -np 2 distray render ...` on a workstation then leaves its
//! one worker rank a single core while rank 0, the server, idles on the other. An MPI rank
//! compares its own set with the union of the sets of every rank on its node (the CPUs the
//! launcher gave the job there, which stays inside any cgroup or Slurm allocation), and a
//! worker whose set is smaller than its fair share of that union widens itself to the union
//! ([`plan`] decides, [`widen_to`] does it). The render threads, started afterwards, inherit it.
//!
//! Only Linux has the calls (through nix's safe wrappers); elsewhere [`current`] is `None`
//! and nothing changes.

/// A set of CPUs as a bit mask: bit `i % 64` of word `i / 64` is CPU `i`.
pub type CpuMask = [u64; WORDS];

/// Words in a [`CpuMask`]: 1024 CPUs, the size of glibc's `cpu_set_t`.
pub const WORDS: usize = 16;

/// The CPUs in `mask`.
pub fn count(mask: &CpuMask) -> usize {
    mask.iter().map(|w| w.count_ones() as usize).sum()
}

/// The CPUs the calling thread may run on, or `None` when the OS does not say.
#[cfg(target_os = "linux")]
pub fn current() -> Option<CpuMask> {
    use nix::sched::{CpuSet, sched_getaffinity};
    use nix::unistd::Pid;
    let set = sched_getaffinity(Pid::from_raw(0)).ok()?;
    let mut mask = [0u64; WORDS];
    for cpu in 0..CpuSet::count().min(WORDS * 64) {
        if set.is_set(cpu).unwrap_or(false) {
            mask[cpu / 64] |= 1 << (cpu % 64);
        }
    }
    (count(&mask) > 0).then_some(mask)
}

#[cfg(not(target_os = "linux"))]
pub fn current() -> Option<CpuMask> {
    None
}

/// Lets the calling thread (and the threads it starts afterwards) run on the CPUs of `mask`.
#[cfg(target_os = "linux")]
pub fn widen_to(mask: &CpuMask) -> Result<(), String> {
    use nix::sched::{CpuSet, sched_setaffinity};
    use nix::unistd::Pid;
    let mut set = CpuSet::new();
    for cpu in 0..WORDS * 64 {
        if mask[cpu / 64] >> (cpu % 64) & 1 == 1 {
            set.set(cpu).map_err(|e| format!("CPU {cpu}: {e}"))?;
        }
    }
    sched_setaffinity(Pid::from_raw(0), &set).map_err(|e| e.to_string())
}

#[cfg(not(target_os = "linux"))]
pub fn widen_to(_: &CpuMask) -> Result<(), String> {
    Err("CPU affinity is not supported on this OS".into())
}

/// Whether a worker rank bound to `own` CPUs should widen its binding to the `node` CPUs its
/// node's ranks are bound to together, shared with `workers_here - 1` other worker ranks:
/// `Some(share)`, its fair share of the node's CPUs, when its own set is smaller than that.
pub fn plan(own: usize, node: usize, workers_here: usize) -> Option<usize> {
    let share = node / workers_here.max(1);
    (own < share).then_some(share)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lone_worker_bound_to_one_of_two_cores_widens_to_both() {
        // mpirun -np 2 on two cores: rank 0 on core 0, the worker on core 1.
        assert_eq!(plan(1, 2, 1), Some(2));
        // Two workers and rank 0 on two cores (oversubscribed): one core each is their share.
        assert_eq!(plan(1, 2, 2), None);
        // One worker per socket of 16 cores, each bound to its socket.
        assert_eq!(plan(16, 32, 2), None);
        // Bound to one core of a 32-core node shared by 4 workers: 8 each.
        assert_eq!(plan(1, 32, 4), Some(8));
        // Unbound already.
        assert_eq!(plan(8, 8, 1), None);
    }

    #[test]
    fn masks_count_their_cpus() {
        let mut m = [0u64; WORDS];
        assert_eq!(count(&m), 0);
        m[0] = 0b1011;
        m[15] = 1 << 63;
        assert_eq!(count(&m), 4);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn this_thread_has_a_mask_and_can_set_it_again() {
        // On a thread of its own, so the test's binding does not leak into other tests.
        std::thread::spawn(|| {
            let m = current().expect("Linux reports an affinity mask");
            assert!(count(&m) >= 1);
            // A cgroup's CPU quota may lower available_parallelism below the mask.
            assert!(std::thread::available_parallelism().unwrap().get() <= count(&m));
            widen_to(&m).unwrap();
            assert_eq!(current(), Some(m));
        })
        .join()
        .unwrap();
    }
}
