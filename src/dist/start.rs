//! Where a frame's render begins: from nothing, or where a checkpoint left it. The film and
//! the done flags are the frame's largest buffers, so they are allocated here, fallibly.
use super::checkpoint::CheckpointPlan;
use super::schedule::Scheduler;
use crate::os::alloc::{self, OutOfMemory};
use crate::render::{Film, Settings};

/// The work of the runs before a resume (none for a fresh render), counted in the report.
#[derive(Clone, Copy, Default)]
pub(super) struct Before {
    pub(super) seconds: f64,
    pub(super) rays: u64,
    pub(super) nan_samples: u64,
    pub(super) tasks: u64,
}

/// Where a frame's render begins: from nothing, or where a checkpoint left it.
pub(super) struct Start {
    pub(super) pass: usize,
    pub(super) film: Film,
    pub(super) sched: Scheduler,
    /// With checkpoints: the pixels done in this pass.
    pub(super) done: Vec<bool>,
    pub(super) before: Before,
}

impl Start {
    pub(super) fn new(
        s: &Settings,
        pass_ends: &[u32],
        checkpoint: Option<&CheckpointPlan>,
    ) -> Result<Start, OutOfMemory> {
        let Some(ck) = checkpoint.and_then(|c| c.resume.as_ref()) else {
            let pixels = s.width as usize * s.height as usize;
            return Ok(Start {
                pass: 0,
                film: Film::new(s.width, s.height)?,
                sched: Scheduler::new(s.width, s.height, 0..pass_ends[0]),
                done: match checkpoint {
                    Some(_) => alloc::try_filled(pixels, false, || {
                        format!("the done flags of {pixels} pixels (for checkpoints)")
                    })?,
                    None => Vec::new(),
                },
                before: Before::default(),
            });
        };
        let pass = ck.pass as usize;
        let start = if pass == 0 { 0 } else { pass_ends[pass - 1] };
        Ok(Start {
            pass,
            film: ck.film.try_clone()?,
            sched: Scheduler::resume(s.width, s.height, start..pass_ends[pass], &ck.done),
            done: ck.done.clone(),
            before: Before {
                seconds: ck.seconds,
                rays: ck.rays,
                nan_samples: ck.nan_samples,
                tasks: ck.tasks,
            },
        })
    }
}
