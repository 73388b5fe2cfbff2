//! Facts about this process and machine: CPU clocks (for the server's CPU share) and the host name.
use nix::time::{ClockId, clock_gettime};

fn seconds(id: ClockId) -> f64 {
    clock_gettime(id).map_or(0.0, |t| t.tv_sec() as f64 + t.tv_nsec() as f64 * 1e-9)
}

/// CPU time of the calling thread.
pub fn thread_seconds() -> f64 {
    seconds(ClockId::CLOCK_THREAD_CPUTIME_ID)
}

/// CPU time of the whole process, every thread included.
pub fn process_seconds() -> f64 {
    seconds(ClockId::CLOCK_PROCESS_CPUTIME_ID)
}

/// This machine's host name, or `"?"`.
pub fn host_name() -> String {
    nix::unistd::gethostname()
        .ok()
        .and_then(|h| h.into_string().ok())
        .unwrap_or_else(|| "?".into())
}

/// The process's peak resident memory so far (getrusage's maxrss), in bytes.
pub fn peak_rss_bytes() -> u64 {
    nix::sys::resource::getrusage(nix::sys::resource::UsageWho::RUSAGE_SELF)
        .map_or(0, |u| u.max_rss().max(0) as u64 * 1024)
}
