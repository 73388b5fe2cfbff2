//! What the server checks before it believes a worker: a worker claims a sane number of
//! threads, and a result answers a task that worker holds, covers exactly that task's pixels
//! and samples, and carries finite, non-negative sums. Each check gives the reason the worker
//! is dropped for.
use super::peer::Peer;
use super::protocol::{Loaded, Traced};

/// Most render threads a worker may claim (a group leader claims its group's): more is a lie
/// that would hand it too much of the frame.
pub const MAX_WORKER_THREADS: u32 = 1 << 16;

/// A worker's `Loaded`.
pub fn check_loaded(l: &Loaded) -> Result<(), String> {
    if l.threads > MAX_WORKER_THREADS {
        return Err(format!(
            "it claims {} render threads (at most {MAX_WORKER_THREADS})",
            l.threads
        ));
    }
    Ok(())
}

/// A result from `peer`, against the task it was given.
pub fn check_traced(peer: &Peer, t: &Traced) -> Result<(), String> {
    let id = t.task.id;
    let Some(given) = peer.in_flight.get(&id) else {
        return Err(if peer.returned.contains(&id) {
            format!("a second result for task {id}")
        } else {
            format!("a result for task {id}, which it was not given")
        });
    };
    check_answer(&given.task, t)
}

/// A result against the task `want` it answers (same id): its pixels, samples and sums.
pub fn check_answer(want: &super::protocol::Task, t: &Traced) -> Result<(), String> {
    let (got, id) = (&t.task, t.task.id);
    if got.rect != want.rect {
        return Err(format!(
            "a result for task {id} covers {}x{} pixels at ({}, {}), the task {}x{} at ({}, {})",
            got.rect.w,
            got.rect.h,
            got.rect.x,
            got.rect.y,
            want.rect.w,
            want.rect.h,
            want.rect.x,
            want.rect.y
        ));
    }
    if got.samples != want.samples {
        return Err(format!(
            "a result for task {id} has samples {}..{}, the task {}..{}",
            got.samples.start, got.samples.end, want.samples.start, want.samples.end
        ));
    }
    // The wire's decoder already refuses this; the in-process transport carries no bytes.
    let n = got.rect.pixel_count();
    if t.sum.len() as u64 != n || t.sum_sq.len() as u64 != n {
        return Err(format!(
            "a result for task {id} has {} sums and {} spreads, its {}x{} rectangle needs {n}",
            t.sum.len(),
            t.sum_sq.len(),
            got.rect.w,
            got.rect.h
        ));
    }
    check_colours(t)
}

/// NaN, infinite or negative sums cannot be merged: a renderer's samples are finite and
/// non-negative (the worker replaces bad ones by zero and counts them).
fn check_colours(t: &Traced) -> Result<(), String> {
    if all_finite_non_negative(&t.sum) && all_finite_non_negative(&t.sum_sq) {
        return Ok(());
    }
    let bad = |v: &[f32; 3]| v.iter().any(|c| !c.is_finite() || *c < 0.0);
    let at = (t.sum.iter().position(bad))
        .or_else(|| t.sum_sq.iter().position(bad))
        .expect("a bad value was found");
    let rect = t.task.rect;
    let w = rect.w.max(1) as usize;
    let (x, y) = (rect.x as usize + at % w, rect.y as usize + at / w);
    let v = if bad(&t.sum[at]) {
        t.sum[at]
    } else {
        t.sum_sq[at]
    };
    Err(format!(
        "a result for task {} has the colour {v:?} at pixel ({x}, {y})",
        t.task.id
    ))
}

/// Whether every value is finite and not below zero (−0 is fine), tested on the bits without
/// an early exit, so that the loop vectorises: the server checks every pixel it receives.
fn all_finite_non_negative(v: &[[f32; 3]]) -> bool {
    let bad = v.as_flattened().iter().fold(0u32, |bad, c| {
        let b = c.to_bits();
        // NaN or ±∞ (exponent all ones), or a negative number other than −0.
        bad | u32::from(b & 0x7fff_ffff >= 0x7f80_0000) | u32::from(b > 0x8000_0000)
    });
    bad == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bit_test_agrees_with_the_float_test() {
        let specials = [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            f32::from_bits(1),
            f32::from_bits(0x8000_0001),
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
        ];
        let mut s = 99u32;
        let random = (0..10_000).map(|_| {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            f32::from_bits(s)
        });
        for v in specials.into_iter().chain(random) {
            let want = v.is_finite() && v >= 0.0;
            assert_eq!(all_finite_non_negative(&[[1.0, v, 2.0]]), want, "{v:?}");
        }
        assert!(all_finite_non_negative(&[]));
    }
}
