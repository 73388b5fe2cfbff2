//! A worker as the server keeps it: its tasks in flight, the tasks it returned or lost, and
//! its figures for the report.
use super::protocol::Task;
use super::report::WorkerStats;
use super::upload::Upload;
use std::collections::{HashMap, HashSet};
use std::time::Instant;

/// A task handed out and not yet back.
pub struct InFlight {
    pub task: Task,
    /// When it was sent.
    pub sent: Instant,
}

/// One worker the server knows.
pub struct Peer {
    pub name: String,
    pub threads: u32,
    pub ready_at: Option<Instant>,
    /// Tasks handed out and not yet back, by id.
    pub in_flight: HashMap<u64, InFlight>,
    pub stats: WorkerStats,
    /// When it last sent anything, or was given work while it had none.
    pub last_heard: Instant,
    /// It held tasks and said nothing for the task timeout: they went to others, and it gets
    /// no more until it speaks again.
    pub stalled: bool,
    /// Tasks taken from it when it stalled: a result for one is late, ignored and counted.
    pub taken: HashSet<u64>,
    /// Tasks whose results it returned: a second result for one is a protocol violation.
    pub returned: HashSet<u64>,
    /// The scene's files it lacks, being sent to it (after its `Fetch`).
    pub upload: Option<Upload>,
}

impl Peer {
    /// A worker that just joined: not ready, nothing given.
    pub fn new(name: String) -> Peer {
        Peer {
            name,
            threads: 0,
            ready_at: None,
            in_flight: HashMap::new(),
            stats: WorkerStats::default(),
            last_heard: Instant::now(),
            stalled: false,
            taken: HashSet::new(),
            returned: HashSet::new(),
            upload: None,
        }
    }

    /// How many tasks it is kept ahead: two, each its threads' worth of work (it cuts them
    /// into pieces for its threads), so that its threads go on to the second while the
    /// first's result travels and the next task comes back.
    pub fn target(&self) -> usize {
        2
    }

    /// Its figures; its idle time counts from when it was ready or the render started
    /// (`--wait-workers`), whichever is later.
    pub fn finish_stats(self, start: Instant, end: Instant) -> WorkerStats {
        let mut st = self.stats;
        st.name = self.name;
        st.threads = self.threads;
        if let Some(t) = self.ready_at {
            let span =
                end.saturating_duration_since(t.max(start)).as_secs_f64() * self.threads as f64;
            st.idle_seconds = (span - st.busy_seconds).max(0.0);
        }
        st
    }
}
