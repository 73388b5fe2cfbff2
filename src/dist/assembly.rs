//! A task's result put together from the results of its pieces ([`super::pieces`]): by a
//! worker from its render threads' tiles, and by a group leader from its ranks' results.
use super::protocol::{Task, TaskStats, Traced, wire_spread};
use crate::render::{Rect, TileResult};

/// A task's result, filled in as its pieces finish.
pub struct Assembly {
    traced: Traced,
    /// Pieces not yet in.
    left: usize,
}

impl Assembly {
    /// The result of `task`, to come in `pieces` pieces.
    pub fn new(task: Task, pieces: usize) -> Self {
        let n = task.rect.pixel_count() as usize;
        let zeros = || {
            let mut v = super::recycle::take(n);
            v.resize(n, [0.0; 3]);
            v
        };
        Assembly {
            traced: Traced {
                task,
                sum: zeros(),
                sum_sq: zeros(),
                stats: TaskStats::default(),
            },
            left: pieces,
        }
    }

    /// The task being put together.
    pub fn task(&self) -> &Task {
        &self.traced.task
    }

    /// Puts a render thread's tile of `piece` (a rectangle inside the task's) in place, with
    /// the thread seconds it took; the finished result once this was the last piece.
    pub fn put_tile(&mut self, piece: Rect, r: &TileResult, seconds: f64) -> Option<Traced> {
        debug_assert_eq!(r.pixels.len(), piece.pixel_count() as usize);
        let stats = TaskStats {
            rays: r.rays,
            busy_seconds: seconds,
            nan_samples: r.nan_samples,
        };
        // Rounded to the wire's precision straight into place.
        let (task, w) = (self.traced.task.rect, piece.w as usize);
        for (row, y) in (piece.y..piece.y + piece.h).enumerate() {
            let at = ((y - task.y) * task.w + (piece.x - task.x)) as usize;
            let src = &r.pixels[row * w..][..w];
            for (d, p) in self.traced.sum[at..at + w].iter_mut().zip(src) {
                *d = p.sum.map(|v| v as f32);
            }
            for (d, p) in self.traced.sum_sq[at..at + w].iter_mut().zip(src) {
                *d = p.sum_sq.map(wire_spread);
            }
        }
        self.finish_piece(&stats)
    }

    /// Puts a rank's result for `piece` in place (its sums already in the wire's precision);
    /// the finished result once this was the last piece.
    pub fn put_traced(&mut self, piece: &Traced) -> Option<Traced> {
        self.put(piece.task.rect, &piece.sum, &piece.sum_sq, &piece.stats)
    }

    fn put(
        &mut self,
        piece: Rect,
        sum: &[[f32; 3]],
        sum_sq: &[[f32; 3]],
        stats: &TaskStats,
    ) -> Option<Traced> {
        let task = self.traced.task.rect;
        let w = piece.w as usize;
        for (row, y) in (piece.y..piece.y + piece.h).enumerate() {
            let at = ((y - task.y) * task.w + (piece.x - task.x)) as usize;
            self.traced.sum[at..at + w].copy_from_slice(&sum[row * w..][..w]);
            self.traced.sum_sq[at..at + w].copy_from_slice(&sum_sq[row * w..][..w]);
        }
        self.finish_piece(stats)
    }

    /// Counts a piece in; the finished result once it was the last.
    fn finish_piece(&mut self, stats: &TaskStats) -> Option<Traced> {
        let st = &mut self.traced.stats;
        st.rays += stats.rays;
        st.nan_samples += stats.nan_samples;
        st.busy_seconds += stats.busy_seconds;
        self.left -= 1;
        (self.left == 0).then(|| std::mem::replace(&mut self.traced, spent()))
    }
}

/// What is left in an assembly once its result went out.
fn spent() -> Traced {
    Traced {
        task: Task {
            id: 0,
            rect: Rect {
                x: 0,
                y: 0,
                w: 0,
                h: 0,
            },
            samples: 0..0,
        },
        sum: Vec::new(),
        sum_sq: Vec::new(),
        stats: TaskStats::default(),
    }
}
