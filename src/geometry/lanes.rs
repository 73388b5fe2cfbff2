//! `min` and `max` with one fixed NaN rule, for scalars and four-lane vectors: the result is
//! the second operand when either is NaN. That is what `minps`/`maxps` do on every x86 level
//! (SSE2, AVX2, AVX-512), which glam's `Vec4::min`/`max` use there; other targets (where glam
//! follows `f32::min` or NEON, which treat NaN otherwise) get the same rule lane by lane, so
//! a kernel gives the same bytes on every CPU.
use glam::Vec4;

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

/// Lane-wise [`min`].
#[inline(always)]
pub fn min4(a: Vec4, b: Vec4) -> Vec4 {
    #[cfg(any(target_arch = "x86_64", target_arch = "x86"))]
    {
        a.min(b)
    }
    #[cfg(not(any(target_arch = "x86_64", target_arch = "x86")))]
    {
        Vec4::new(min(a.x, b.x), min(a.y, b.y), min(a.z, b.z), min(a.w, b.w))
    }
}

/// Lane-wise [`max`].
#[inline(always)]
pub fn max4(a: Vec4, b: Vec4) -> Vec4 {
    #[cfg(any(target_arch = "x86_64", target_arch = "x86"))]
    {
        a.max(b)
    }
    #[cfg(not(any(target_arch = "x86_64", target_arch = "x86")))]
    {
        Vec4::new(max(a.x, b.x), max(a.y, b.y), max(a.z, b.z), max(a.w, b.w))
    }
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
        let (a, b) = (
            Vec4::new(f32::NAN, 1.0, 3.0, f32::NAN),
            Vec4::new(2.0, f32::NAN, 4.0, f32::NAN),
        );
        for (v, want) in [
            (min4(a, b), [2.0, f32::NAN, 3.0, f32::NAN]),
            (max4(a, b), [2.0, f32::NAN, 4.0, f32::NAN]),
        ] {
            let bits = |x: [f32; 4]| x.map(|f| if f.is_nan() { u32::MAX } else { f.to_bits() });
            assert_eq!(bits(v.to_array()), bits(want));
        }
    }
}
