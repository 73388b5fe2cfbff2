//! Operating-system plumbing that several domains share and none owns: the folder a render
//! may read from, facts about the process and host, how the process was launched, the atomic
//! file write, and the fallible allocation of large buffers.
//!
//! - [`root`] confines every file a TCP render reads to a folder, symlinks followed;
//! - [`host`] reads CPU clocks, the host name and peak memory;
//! - [`affinity`] reads and widens the CPUs a launcher bound the process to;
//! - [`launch`] tells a plain start from an MPI launcher's and picks thread counts;
//! - [`files`] reads scene files from disk or from in-memory copies (an MPI broadcast);
//! - [`atomic`] writes a file so that a crash never leaves it half written;
//! - [`alloc`] allocates the buffers whose size the user picks, with an error when memory is short.
//!
//! It imports nothing else of distray.
pub mod affinity;
pub mod alloc;
pub mod atomic;
pub mod files;
pub mod host;
pub mod launch;
pub mod root;

pub use alloc::OutOfMemory;
pub use atomic::write_atomically;
pub use root::Root;

/// A fresh, empty folder under the system's temporary folder, unique to this test run.
#[cfg(test)]
pub(crate) fn temp_dir(tag: &str) -> std::path::PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    let dir = std::env::temp_dir().join(format!(
        "distray-unit-{}-{}-{}",
        tag,
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
