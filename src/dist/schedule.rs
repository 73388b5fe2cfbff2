//! Guided scheduling: the queue of tasks that workers pull.
//!
//! A task is a whole worker's work, not one thread's: the server keeps each worker two tasks
//! ahead whatever its thread count, and the worker cuts each task into pieces for its own
//! render threads ([`super::pieces`]). So the server's message rate grows with the number of
//! workers (ranks), not with the number of threads.
//!
//! The frame is cut lazily, in scanline order of 8-row bands, into rectangles whose size is a
//! share of the work left: a worker of `t` threads gets `t × remaining / (4 × render
//! threads)` pixels, clamped to `t` times a per-thread minimum that keeps the per-message cost
//! small and `t` times a per-thread maximum that lets workers joining late find work. Tasks are
//! therefore large at the start and shrink towards the end, so no worker finishes last by much.
//! The divisor is twice the server's two tasks in flight per worker: the first round of tasks
//! hands out half the frame, not all of it, and what is left rebalances.
//!
//! The per-thread bounds are in camera samples (4,096 to 65,536) until the first results
//! arrive; then they are in seconds of a render thread's time, converted with the mean cost
//! per sample measured so far: at least 5 ms and at most 250 ms, raised with the worker count
//! so that the results arriving (workers / task time per second) stay under half of what one
//! server can take (one result per 20 µs, measured at 8–17 µs). A thousand workers thus get
//! tasks of at least 40 ms of their threads' time, whatever their thread counts, and the server
//! stays below half its capacity however many join. Because the first results come from one
//! region of the frame, whose cost may be far from the mean, no new task gives a thread more
//! than twice the largest share of a thread in a finished one.
//! Tasks of a departed worker go back to the front of the queue under new ids (a late answer
//! for the old id is recognised and ignored).
//!
//! Task shapes never change the image: a pixel's value depends only on (seed, pixel, sample).
use super::protocol::Task;
use crate::render::Rect;
use std::collections::VecDeque;
use std::ops::Range;

/// A fresh task aims, per thread of its worker, at the pixels left over this many times the
/// render threads.
const SHARE: u64 = 4;
/// Band height: tasks narrower than the frame are this many rows tall.
pub const BAND: u32 = 8;
/// Task widths are multiples of this (except at the frame's right edge).
const STEP: u32 = 8;
/// Camera samples a task carries at least (unless the frame is smaller) ...
const MIN_SAMPLES: u64 = 1 << 12;
/// ... and at most, before any cost is measured.
const MAX_SAMPLES: u64 = 1 << 16;
/// Never more pixels than this in one task: its result is a 24 MiB frame, well under the
/// transports' 64 MiB default limit.
pub const MAX_TASK_PIXELS: u64 = 1 << 20;
/// Once costs are measured: the shortest task, in thread seconds ...
const MIN_TASK_SECONDS: f64 = 0.005;
/// ... and the longest (before the thread count raises both).
const MAX_TASK_SECONDS: f64 = 0.25;
/// The server's time for one result, with margin: the worker count times this, twice over,
/// is the shortest task that keeps the server under half its capacity.
const SERVER_SECONDS_PER_TASK: f64 = 20e-6;

/// The ready workers and their render threads, which size the tasks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crew {
    pub workers: u32,
    pub threads: u32,
}

impl Crew {
    /// `workers` workers of `threads_each` threads.
    pub fn uniform(workers: u32, threads_each: u32) -> Crew {
        Crew {
            workers,
            threads: workers * threads_each,
        }
    }
}

/// The queue of work for one frame.
#[derive(Debug)]
pub struct Scheduler {
    width: u32,
    height: u32,
    samples: Range<u32>,
    /// Next unassigned pixel of the scanline-of-bands order.
    x: u32,
    y: u32,
    requeued: VecDeque<(Rect, Range<u32>)>,
    remaining_pixels: u64,
    next_id: u64,
    /// Measured thread seconds and camera samples of finished tasks.
    busy_seconds: f64,
    busy_samples: u64,
    /// The largest share of one thread in a finished task, in pixels (its pixels over its
    /// worker's threads): no new task gives a thread more than twice that.
    largest_done: u64,
}

impl Scheduler {
    /// Every pixel of a `width`×`height` frame, for sample indices `samples`.
    pub fn new(width: u32, height: u32, samples: Range<u32>) -> Self {
        Scheduler {
            width,
            height,
            samples,
            x: 0,
            y: 0,
            requeued: VecDeque::new(),
            remaining_pixels: width as u64 * height as u64,
            next_id: 1,
            busy_seconds: 0.0,
            busy_samples: 0,
            largest_done: 0,
        }
    }

    /// The pixels not `done` (row-major) of a frame, for sample indices `samples`: a resumed
    /// render's queue. Each 8-row band whose rows agree becomes band-high runs, any other
    /// band row-high runs; all are handed out before anything else.
    pub fn resume(width: u32, height: u32, samples: Range<u32>, done: &[bool]) -> Self {
        let mut s = Scheduler::new(width, height, samples.clone());
        s.y = height;
        s.remaining_pixels = 0;
        let w = width as usize;
        let row = |y: u32| &done[y as usize * w..(y as usize + 1) * w];
        let runs = |y: u32, h: u32, s: &mut Scheduler| {
            let r = row(y);
            let mut x = 0;
            while x < w {
                if r[x] {
                    x += 1;
                    continue;
                }
                let start = x;
                while x < w && !r[x] {
                    x += 1;
                }
                let rect = Rect {
                    x: start as u32,
                    y,
                    w: (x - start) as u32,
                    h,
                };
                s.remaining_pixels += rect.pixel_count();
                s.requeued.push_back((rect, samples.clone()));
            }
        };
        for y0 in (0..height).step_by(BAND as usize) {
            let h = BAND.min(height - y0);
            if (y0 + 1..y0 + h).all(|y| row(y) == row(y0)) {
                runs(y0, h, &mut s);
            } else {
                for y in y0..y0 + h {
                    runs(y, 1, &mut s);
                }
            }
        }
        s
    }

    /// Every pixel again, for the sample indices of the next pass. What finished tasks cost
    /// is kept (it sizes the next tasks), and ids go on from where they were.
    pub fn next_pass(&mut self, samples: Range<u32>) {
        debug_assert!(self.is_empty() && self.requeued.is_empty());
        self.samples = samples;
        self.x = 0;
        self.y = 0;
        self.remaining_pixels = self.width as u64 * self.height as u64;
    }

    /// Pixels not yet handed out (re-queued ones included).
    pub fn remaining_pixels(&self) -> u64 {
        self.remaining_pixels
    }

    pub fn is_empty(&self) -> bool {
        self.remaining_pixels == 0
    }

    /// Records what a finished task cost (`busy_seconds` of its worker's `threads` threads),
    /// to size the next ones.
    pub fn observe(&mut self, pixels: u64, samples: u32, busy_seconds: f64, threads: u32) {
        if busy_seconds.is_finite() && busy_seconds > 0.0 {
            self.busy_seconds += busy_seconds;
            self.busy_samples += pixels * samples as u64;
            self.largest_done = self.largest_done.max(pixels / threads.max(1) as u64);
        }
    }

    /// The smallest and largest pixel counts of one thread's share of a fresh task, with
    /// `crew` at work.
    pub fn bounds(&self, crew: Crew) -> (u64, u64) {
        let spp = self.samples.len().max(1) as u64;
        if self.busy_samples == 0 {
            let min = (MIN_SAMPLES / spp).max(64);
            return (min, (MAX_SAMPLES / spp).max(min).min(MAX_TASK_PIXELS));
        }
        let per_pixel = self.busy_seconds / self.busy_samples as f64 * spp as f64;
        let min_t = MIN_TASK_SECONDS.max(2.0 * crew.workers as f64 * SERVER_SECONDS_PER_TASK);
        let max_t = MAX_TASK_SECONDS.max(8.0 * min_t);
        // The first results come from one corner of the frame and may be far cheaper than the
        // rest: sizes grow at most twofold per generation of results, so a biased early
        // estimate cannot make tasks many times too long.
        let cap = (2 * self.largest_done).clamp(64, MAX_TASK_PIXELS) as f64;
        let px = |t: f64| ((t / per_pixel).min(cap) as u64).max(64);
        (px(min_t), px(max_t))
    }

    /// The pixel count the next fresh task for a worker of `threads` threads aims for, with
    /// `crew` at work.
    pub fn target_pixels(&self, crew: Crew, threads: u32) -> u64 {
        let (min, max) = self.bounds(crew);
        let share = (self.remaining_pixels / (SHARE * crew.threads.max(1) as u64)).clamp(min, max);
        (share * threads.max(1) as u64).min(MAX_TASK_PIXELS)
    }

    /// The next task for a worker of `threads` threads, with `crew` at work, or `None` when
    /// every pixel has been handed out.
    pub fn next(&mut self, crew: Crew, threads: u32) -> Option<Task> {
        let (rect, samples) = match self.requeued.pop_front() {
            Some(t) => t,
            None => (
                self.cut(self.target_pixels(crew, threads))?,
                self.samples.clone(),
            ),
        };
        self.remaining_pixels -= rect.pixel_count();
        let id = self.next_id;
        self.next_id += 1;
        Some(Task { id, rect, samples })
    }

    /// Puts a task back; it is handed out again first, under a new id.
    pub fn requeue(&mut self, task: Task) {
        self.remaining_pixels += task.rect.pixel_count();
        self.requeued.push_back((task.rect, task.samples));
    }

    /// Cuts the next rectangle of about `n` pixels from the unassigned part of the frame.
    fn cut(&mut self, n: u64) -> Option<Rect> {
        if self.y >= self.height {
            return None;
        }
        let band = BAND.min(self.height - self.y);
        let w = self.width as u64;
        if self.x == 0 && n >= w * band as u64 {
            // Whole bands: full-width rows.
            let bands = (n / (w * BAND as u64)).max(1) as u32;
            let rows = (bands * BAND).min(self.height - self.y);
            let r = Rect {
                x: 0,
                y: self.y,
                w: self.width,
                h: rows,
            };
            self.y += rows;
            return Some(r);
        }
        let cols = n.div_ceil(band as u64).div_ceil(STEP as u64) * STEP as u64;
        let mut cols = cols.min((self.width - self.x) as u64) as u32;
        // Never leave a sliver narrower than STEP at the end of a band.
        if self.width - self.x - cols < STEP {
            cols = self.width - self.x;
        }
        let r = Rect {
            x: self.x,
            y: self.y,
            w: cols,
            h: band,
        };
        self.x += cols;
        if self.x >= self.width {
            self.x = 0;
            self.y += band;
        }
        Some(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every task, for one-thread workers making up `threads` threads.
    fn drain(s: &mut Scheduler, threads: u32) -> Vec<Task> {
        std::iter::from_fn(|| s.next(Crew::uniform(threads, 1), 1)).collect()
    }

    fn assert_exact_cover(width: u32, height: u32, tasks: &[Task]) {
        let mut seen = vec![0u8; (width * height) as usize];
        for t in tasks {
            let r = t.rect;
            assert!(r.x + r.w <= width && r.y + r.h <= height, "{r:?}");
            for y in r.y..r.y + r.h {
                for x in r.x..r.x + r.w {
                    seen[(y * width + x) as usize] += 1;
                }
            }
        }
        assert!(seen.iter().all(|&c| c == 1), "every pixel exactly once");
    }

    #[test]
    fn a_resumed_queue_covers_exactly_the_pixels_not_done() {
        for (w, h) in [(37u32, 21u32), (64, 64), (1, 9)] {
            // Finish some tasks of a fresh frame, then resume from what they covered.
            let mut s = Scheduler::new(w, h, 0..4);
            let tasks = drain(&mut s, 3);
            let mut done = vec![false; (w * h) as usize];
            for t in tasks.iter().step_by(2) {
                for y in t.rect.y..t.rect.y + t.rect.h {
                    for x in t.rect.x..t.rect.x + t.rect.w {
                        done[(y * w + x) as usize] = true;
                    }
                }
            }
            // And a few stray pixels, as no task shape makes them.
            done[(w * h / 2) as usize] = true;
            let mut r = Scheduler::resume(w, h, 4..8, &done);
            let left = done.iter().filter(|d| !**d).count() as u64;
            assert_eq!(r.remaining_pixels(), left);
            let rest = drain(&mut r, 3);
            let mut seen: Vec<u8> = done.iter().map(|d| u8::from(*d)).collect();
            for t in &rest {
                assert_eq!(t.samples, 4..8);
                for y in t.rect.y..t.rect.y + t.rect.h {
                    for x in t.rect.x..t.rect.x + t.rect.w {
                        seen[(y * w + x) as usize] += 1;
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "{w}x{h}");
            assert!(r.is_empty());
        }
    }

    #[test]
    fn tasks_cover_every_pixel_exactly_once() {
        for &(w, h, spp, threads) in &[
            (512, 512, 16, 2),
            (1, 1, 1, 1),
            (37, 5, 1, 7),
            (1000, 3, 64, 3),
            (3840, 2160, 4, 64),
            (9, 1000, 1024, 1),
        ] {
            let mut s = Scheduler::new(w, h, 0..spp);
            let tasks = drain(&mut s, threads);
            assert_exact_cover(w, h, &tasks);
            assert!(s.is_empty());
            let ids: std::collections::HashSet<_> = tasks.iter().map(|t| t.id).collect();
            assert_eq!(ids.len(), tasks.len());
        }
    }

    #[test]
    fn task_sizes_shrink_towards_the_end() {
        let mut s = Scheduler::new(1920, 1080, 0..16);
        let tasks = drain(&mut s, 8);
        let first = tasks[0].rect.pixel_count();
        let last = tasks.last().unwrap().rect.pixel_count();
        assert!(first >= 8 * last, "first {first}, last {last}");
        // Never below the minimum, except the frame's ragged edges.
        assert!(
            tasks
                .iter()
                .all(|t| t.rect.pixel_count() >= 8 * 8 || t.rect.x + t.rect.w == 1920)
        );
    }

    #[test]
    fn measured_costs_set_the_bounds_in_seconds() {
        let mut s = Scheduler::new(3840, 2160, 0..64);
        assert_eq!(s.bounds(Crew::uniform(8, 1)), (64, 1024));
        // 1 µs per sample: 64 µs per pixel; results of 100 pixels cap new tasks at 200.
        s.observe(100, 64, 100.0 * 64.0 * 1e-6, 1);
        assert_eq!(s.bounds(Crew::uniform(8, 1)), (78, 200));
        s.observe(10_000, 64, 10_000.0 * 64.0 * 1e-6, 1);
        let (min, max) = s.bounds(Crew::uniform(8, 1));
        assert_eq!((min, max), ((0.005 / 64e-6) as u64, (0.25 / 64e-6) as u64));
        // 32768 workers: tasks of at least 2 × 32768 × 20 µs = 1.31 s, once results that
        // large have been seen.
        assert_eq!(s.bounds(Crew::uniform(32768, 1)), (20_000, 20_000));
        s.observe(100_000, 64, 100_000.0 * 64.0 * 1e-6, 1);
        let (min, max) = s.bounds(Crew::uniform(32768, 1));
        assert_eq!(min, (2.0 * 32768.0 * 20e-6 / 64e-6) as u64);
        assert_eq!(max, (8.0 * 2.0 * 32768.0 * 20e-6 / 64e-6) as u64);
        // Tasks of measured cost still cover the frame exactly once.
        let tasks = drain(&mut s, 32768);
        assert_exact_cover(3840, 2160, &tasks);
        // A nearly free integrator still never makes a result frame over the limit.
        let mut s = Scheduler::new(8192, 8192, 0..1);
        s.observe(1 << 20, 1, 1e-9, 1);
        assert_eq!(s.bounds(Crew::uniform(2, 1)).1, MAX_TASK_PIXELS);
        assert!(
            drain(&mut s, 2)
                .iter()
                .all(|t| t.rect.pixel_count() <= MAX_TASK_PIXELS)
        );
    }

    #[test]
    fn requeued_tasks_come_back_first_with_new_ids() {
        let mut s = Scheduler::new(64, 64, 0..4);
        let a = s.next(Crew::uniform(1, 1), 1).unwrap();
        let b = s.next(Crew::uniform(1, 1), 1).unwrap();
        let left = s.remaining_pixels();
        s.requeue(a.clone());
        assert_eq!(s.remaining_pixels(), left + a.rect.pixel_count());
        let again = s.next(Crew::uniform(1, 1), 1).unwrap();
        assert_eq!(
            (again.rect, again.samples.clone()),
            (a.rect, a.samples.clone())
        );
        assert!(again.id > b.id);
        let mut rest = drain(&mut s, 1);
        rest.push(again);
        rest.push(b);
        assert_exact_cover(64, 64, &rest);
    }

    /// A worker's task is its threads' worth of work, and the shortest task grows with the
    /// number of workers, not of threads: 1024 workers of 8 threads are held to the message
    /// rate of 1024 one-thread workers, with tasks 8 times as large.
    #[test]
    fn tasks_are_sized_per_worker_and_the_message_bound_counts_workers() {
        let mut s = Scheduler::new(3840, 2160, 0..64);
        let crew = Crew::uniform(1024, 8);
        // Before any result: a thread's share within the sample bounds, times the threads.
        assert_eq!(s.bounds(crew), (64, 1024));
        let share = s.remaining_pixels() / (4 * 8192);
        assert_eq!(s.target_pixels(crew, 8), 8 * share);
        assert_eq!(s.target_pixels(crew, 1), share);
        // 1 µs per sample: 64 µs per pixel. A finished 8-thread task of 8 × 10,000 pixels lets
        // a thread's share grow to 20,000 pixels.
        s.observe(80_000, 64, 80_000.0 * 64.0 * 1e-6, 8);
        let per_pixel = 64e-6;
        let min_t = 2.0 * 1024.0 * 20e-6;
        // Within one pixel: the measured cost is a quotient of sums.
        let near = |got: u64, want: f64| assert!((got as f64 - want).abs() <= 1.0, "{got} {want}");
        let (min, max) = s.bounds(crew);
        near(min, min_t / per_pixel);
        near(max, 8.0 * min_t / per_pixel);
        // The same threads as 8192 one-thread workers: eight times the shortest task.
        near(s.bounds(Crew::uniform(8192, 1)).0, 8.0 * min_t / per_pixel);
        // A fresh task is its worker's threads times a thread's share, within the bounds.
        let share = (s.remaining_pixels() / (4 * 8192)).clamp(min, max);
        assert_eq!(s.target_pixels(crew, 8), 8 * share);
        assert_eq!(s.target_pixels(crew, 3), 3 * share);
        // And a frame cut for workers of mixed sizes is still covered exactly once.
        let mut tasks = Vec::new();
        let mut k = 0u32;
        while let Some(t) = s.next(crew, [1, 8, 3][k as usize % 3]) {
            tasks.push(t);
            k += 1;
        }
        assert_exact_cover(3840, 2160, &tasks);
    }
}
