//! Pixel buffers used again: a result's decoded sums and spreads, given back once merged.
//!
//! A result of a large task carries megabytes of pixels. Decoded into fresh vectors, each
//! message cost the server's reader threads a page fault and a zeroed page every 4 KiB, and
//! the server loop the unmapping when it dropped them: in a capacity run (two workers of a
//! 4096² frame over TCP, `perf`), about a fifth of the server's CPU in the render. Buffers
//! decoded from here and handed back after the merge ([`give`]) keep their pages.
//!
//! The pool is process-wide and small: at most [`KEPT`] buffers, each of at least [`SMALLEST`]
//! pixels (smaller ones are cheap to allocate). Which buffer a message gets never changes a
//! value, only where it lives.
use std::sync::Mutex;

/// Buffers kept at most: two per result in flight for a handful of workers.
const KEPT: usize = 16;
/// Buffers of fewer pixels are not kept.
const SMALLEST: usize = 1 << 12;

type Pixels = Vec<[f32; 3]>;

/// A pool of pixel buffers.
struct Pool(Mutex<Vec<Pixels>>);

static POOL: Pool = Pool(Mutex::new(Vec::new()));

/// An empty buffer with room for `n` pixels: a kept one if any is large enough.
pub fn take(n: usize) -> Pixels {
    POOL.take(n)
}

/// Gives back a buffer for a later [`take`] (dropped if the pool is full or it is small).
pub fn give(v: Pixels) {
    POOL.give(v)
}

/// Gives back a result's two buffers once its pixels are merged or sent.
pub fn give_traced(t: super::protocol::Traced) {
    give(t.sum);
    give(t.sum_sq);
}

impl Pool {
    fn take(&self, n: usize) -> Pixels {
        if n >= SMALLEST {
            let mut pool = self.0.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(i) = pool.iter().position(|v| v.capacity() >= n) {
                return pool.swap_remove(i);
            }
        }
        Vec::with_capacity(n)
    }

    fn give(&self, mut v: Pixels) {
        if v.capacity() < SMALLEST {
            return;
        }
        v.clear();
        let mut pool = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if pool.len() < KEPT {
            pool.push(v);
        } else if let Some(smallest) = pool.iter_mut().min_by_key(|p| p.capacity())
            && smallest.capacity() < v.capacity()
        {
            // Keep the larger: a pool of small buffers would never serve a large result.
            *smallest = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_given_buffer_is_taken_again_empty_and_small_ones_are_not_kept() {
        let pool = Pool(Mutex::new(Vec::new()));
        let mut v = pool.take(SMALLEST * 3);
        v.resize(SMALLEST * 3, [1.0; 3]);
        let ptr = v.as_ptr();
        pool.give(v);
        // Too large for the kept buffer: a fresh one.
        assert!(pool.take(SMALLEST * 4).capacity() >= SMALLEST * 4);
        let again = pool.take(SMALLEST * 2);
        assert!(again.is_empty());
        assert_eq!(again.as_ptr(), ptr, "the kept buffer is reused");
        assert!(pool.0.lock().unwrap().is_empty());
        pool.give(again);
        // Small buffers are neither kept nor served from the pool.
        pool.give(Vec::with_capacity(8));
        assert_eq!(pool.0.lock().unwrap().len(), 1);
        assert!(pool.take(16).capacity() < SMALLEST);
        // A full pool keeps the largest buffers.
        for k in 0..KEPT + 4 {
            pool.give(Vec::with_capacity(SMALLEST + k));
        }
        let kept = pool.0.lock().unwrap();
        assert_eq!(kept.len(), KEPT);
        assert!(
            kept.iter()
                .all(|v| v.capacity() >= SMALLEST * 3 || v.capacity() >= SMALLEST + 4)
        );
    }
}
