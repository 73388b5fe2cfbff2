//! How a worker cuts one task into pieces for its render threads.
//!
//! The server sends a worker its threads' worth of work as one task ([`super::schedule`]); the
//! worker renders the task's rectangle as several smaller rectangles, one at a time per
//! thread, and answers with one result for the whole task. A pixel's value depends only on
//! (seed, pixel, sample), so the pieces change nothing in the result's bytes.
//!
//! Pieces are 8-row bands of the task's rectangle (grouped when there are more bands than
//! pieces wanted), or column runs of those bands in multiples of 8 columns: 8-pixel-high
//! tiles keep a piece's rays coherent.
use super::schedule::BAND;
use crate::render::Rect;

/// Pieces wanted per render thread: with four, a thread that drew expensive pixels is
/// caught up by the others on the rest of the task.
pub const PER_THREAD: u32 = 4;
/// No piece is cut smaller than this many pixels (unless the task is).
pub const MIN_PIXELS: u64 = 64;
/// Columns of a piece are a multiple of this, except at the task's right edge.
const STEP: u32 = 8;

/// The number of pieces for a task of `rect` on `threads` threads.
pub fn count(rect: Rect, threads: usize) -> u32 {
    let wanted = PER_THREAD as u64 * threads.max(1) as u64;
    wanted.min(rect.pixel_count() / MIN_PIXELS).max(1) as u32
}

/// `rect` cut into about `n` rectangles that cover it exactly once, in scanline order.
pub fn split(rect: Rect, n: u32) -> Vec<Rect> {
    let bands = rect.h.div_ceil(BAND);
    if n <= 1 || rect.pixel_count() == 0 {
        return vec![rect];
    }
    let band = |i: u32| {
        let y = rect.y + i * BAND;
        (y, BAND.min(rect.y + rect.h - y))
    };
    if bands >= n {
        // Groups of whole bands, as even as the band count allows.
        return (0..n)
            .map(|k| (k * bands / n, (k + 1) * bands / n))
            .filter(|(a, b)| a < b)
            .map(|(a, b)| {
                let (y, _) = band(a);
                let (y_last, h_last) = band(b - 1);
                Rect {
                    x: rect.x,
                    y,
                    w: rect.w,
                    h: y_last + h_last - y,
                }
            })
            .collect();
    }
    // Each band in column runs.
    let per_band = n.div_ceil(bands);
    let cols = rect.w.div_ceil(per_band).div_ceil(STEP).max(1) * STEP;
    let mut out = Vec::with_capacity((bands * per_band) as usize);
    for i in 0..bands {
        let (y, h) = band(i);
        let mut x = rect.x;
        while x < rect.x + rect.w {
            let w = cols.min(rect.x + rect.w - x);
            out.push(Rect { x, y, w, h });
            x += w;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_cover_the_task_exactly_once() {
        let rects = [
            Rect {
                x: 0,
                y: 0,
                w: 1,
                h: 1,
            },
            Rect {
                x: 8,
                y: 16,
                w: 88,
                h: 8,
            },
            Rect {
                x: 0,
                y: 40,
                w: 3840,
                h: 64,
            },
            Rect {
                x: 5,
                y: 3,
                w: 37,
                h: 21,
            },
            Rect {
                x: 0,
                y: 0,
                w: 7,
                h: 1000,
            },
            Rect {
                x: 100,
                y: 0,
                w: 1,
                h: 5,
            },
        ];
        for r in rects {
            for threads in [1, 2, 3, 8, 64] {
                let n = count(r, threads);
                assert!(n >= 1 && n <= PER_THREAD * threads as u32);
                let pieces = split(r, n);
                assert!(
                    pieces.len() as u32 <= 2 * n,
                    "{r:?} in {n}: {}",
                    pieces.len()
                );
                let mut seen = vec![0u8; r.pixel_count() as usize];
                for p in &pieces {
                    assert!(p.w > 0 && p.h > 0, "{p:?} of {r:?}");
                    assert!(p.x >= r.x && p.y >= r.y, "{p:?} of {r:?}");
                    assert!(
                        p.x + p.w <= r.x + r.w && p.y + p.h <= r.y + r.h,
                        "{p:?} of {r:?}"
                    );
                    for y in p.y..p.y + p.h {
                        for x in p.x..p.x + p.w {
                            seen[((y - r.y) * r.w + (x - r.x)) as usize] += 1;
                        }
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "{r:?} on {threads} threads");
            }
        }
    }

    #[test]
    fn small_tasks_stay_whole_and_large_ones_give_each_thread_several_pieces() {
        let small = Rect {
            x: 0,
            y: 0,
            w: 8,
            h: 8,
        };
        assert_eq!(count(small, 8), 1);
        assert_eq!(split(small, 1), vec![small]);
        let band = Rect {
            x: 0,
            y: 0,
            w: 1024,
            h: 8,
        };
        assert_eq!(count(band, 8), 32);
        let pieces = split(band, 32);
        assert_eq!(pieces.len(), 32);
        assert!(pieces.iter().all(|p| p.w == 32 && p.h == 8));
        let tall = Rect {
            x: 0,
            y: 0,
            w: 512,
            h: 512,
        };
        let pieces = split(tall, count(tall, 2));
        assert_eq!(pieces.len(), 8);
        assert!(pieces.iter().all(|p| p.w == 512 && p.h == 64));
    }
}
