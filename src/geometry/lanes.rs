//! Lane-wise `min` and `max` with one fixed NaN rule, for kernels written over `[f32; N]`
//! lanes. They compile to `minps`/`maxps` on every x86 level (SSE2, AVX2, AVX-512), whose
//! result is the second operand when either is NaN, and mean exactly that on every other
//! target, so a kernel gives the same bytes whatever width the compiler picks.

/// `a` if `a < b`, else `b` (so `b` when either is NaN).
#[inline(always)]
pub fn min(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

/// `a` if `a > b`, else `b` (so `b` when either is NaN).
#[inline(always)]
pub fn max(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_takes_the_second_operand() {
        assert_eq!(min(f32::NAN, 2.0), 2.0);
        assert!(min(2.0, f32::NAN).is_nan());
        assert_eq!(max(f32::NAN, 2.0), 2.0);
        assert!(max(2.0, f32::NAN).is_nan());
        assert_eq!(min(1.0, 2.0), 1.0);
        assert_eq!(max(1.0, 2.0), 2.0);
        assert_eq!(min(f32::NEG_INFINITY, f32::INFINITY), f32::NEG_INFINITY);
    }
}
