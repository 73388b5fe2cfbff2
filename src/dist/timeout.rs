//! The task timeout: a worker that holds tasks and says nothing for this long is stalled, and
//! its tasks go to other workers. Unless one is given, it follows the median task time.
use std::time::Duration;

/// The task timeout when none is given: this many median task times, and at least
/// [`MIN_TASK_TIMEOUT`].
const TIMEOUT_TASKS: f64 = 10.0;
pub const MIN_TASK_TIMEOUT: Duration = Duration::from_secs(30);

/// Task times kept for the median.
const TASK_TIMES: usize = 1024;

/// The timeout, and the recent task times it follows (the worker's busy time, capped by the
/// time since the task was sent).
pub struct TaskTimeout {
    given: Option<Duration>,
    times: Vec<f32>,
    seen: u64,
    current: Duration,
}

impl TaskTimeout {
    /// `given`, or [`TIMEOUT_TASKS`] median task times and at least [`MIN_TASK_TIMEOUT`].
    pub fn new(given: Option<Duration>) -> Self {
        TaskTimeout {
            given,
            times: Vec::new(),
            seen: 0,
            current: given.unwrap_or(MIN_TASK_TIMEOUT),
        }
    }

    pub fn get(&self) -> Duration {
        self.current
    }

    /// Records a task's time, and every 64 tasks recomputes the timeout from the median
    /// (unless one was given).
    pub fn observe(&mut self, seconds: f64) {
        let v = seconds as f32;
        if self.times.len() < TASK_TIMES {
            self.times.push(v);
        } else {
            self.times[(self.seen % TASK_TIMES as u64) as usize] = v;
        }
        self.seen += 1;
        if self.given.is_none() && self.seen % 64 == 1 {
            let mut t = self.times.clone();
            let mid = t.len() / 2;
            let (_, median, _) = t.select_nth_unstable_by(mid, f32::total_cmp);
            let auto = Duration::from_secs_f64(TIMEOUT_TASKS * *median as f64);
            self.current = auto.max(MIN_TASK_TIMEOUT);
        }
    }
}
