//! Deterministic random numbers: every stream is a pure function of
//! (seed, pixel x, pixel y, sample index).
//!
//! The four values are hashed into the *state* of one PCG32 generator on a fixed stream. The
//! pixel is deliberately not used as the PCG stream id: rand_pcg's documentation warns that
//! streams differing only in their increment can be correlated.
use glam::Vec2;
use rand::Rng;
use rand_pcg::Pcg32;

/// The fixed PCG increment shared by every sample stream and the noise permutation's shuffle
/// (PCG's default stream).
pub const STREAM: u64 = 0xda3e_39cb_94b9_5bdb;

/// A stateless 64-bit mixer (SplitMix64's finaliser, Stafford's variant 13).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hashes a sequence of words so that every word affects every output bit.
#[inline]
pub fn hash_words(words: &[u64]) -> u64 {
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for &w in words {
        h = mix64(h ^ mix64(w.wrapping_add(0x9e37_79b9_7f4a_7c15)));
    }
    h
}

/// The random stream of one camera sample.
pub struct SampleRng {
    pcg: Pcg32,
}

impl SampleRng {
    /// The stream for sample `index` of pixel `(x, y)` under `seed`.
    pub fn new(seed: u64, x: u32, y: u32, index: u32) -> Self {
        let state = hash_words(&[seed, ((x as u64) << 32) | y as u64, index as u64]);
        SampleRng {
            pcg: Pcg32::new(state, STREAM),
        }
    }

    /// A raw 32-bit word.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        self.pcg.next_u32()
    }

    /// A float uniform in `[0, 1)`, built from the top 24 bits of one word so that every value
    /// is exactly representable and 1.0 never occurs.
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Two uniform floats.
    #[inline]
    pub fn uniform2(&mut self) -> Vec2 {
        let a = self.uniform();
        Vec2::new(a, self.uniform())
    }
}

/// Jittered point in stratum `index` of an `n × n` grid over the unit square.
#[inline]
pub fn stratified(index: u32, n: u32, jitter: Vec2) -> Vec2 {
    let cell = Vec2::new((index % n) as f32, (index / n) as f32);
    ((cell + jitter) / n as f32).min(Vec2::splat(1.0 - f32::EPSILON / 2.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_pure_functions_of_their_key() {
        let a: Vec<u32> = (0..8)
            .map(|_| 0)
            .scan(SampleRng::new(7, 3, 4, 5), |r, _| Some(r.next_u32()))
            .collect();
        let b: Vec<u32> = (0..8)
            .map(|_| 0)
            .scan(SampleRng::new(7, 3, 4, 5), |r, _| Some(r.next_u32()))
            .collect();
        assert_eq!(a, b);
        for other in [
            SampleRng::new(8, 3, 4, 5),
            SampleRng::new(7, 4, 3, 5),
            SampleRng::new(7, 3, 4, 6),
        ] {
            let mut o = other;
            assert_ne!(a[0], o.next_u32());
        }
    }

    #[test]
    fn uniform_floats_stay_in_the_half_open_interval() {
        let mut r = SampleRng::new(1, 0, 0, 0);
        let mut sum = 0.0f64;
        for _ in 0..100_000 {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            sum += u as f64;
        }
        assert!((sum / 100_000.0 - 0.5).abs() < 0.01);
        assert!((((u32::MAX >> 8) as f32) * (1.0 / (1u32 << 24) as f32)) < 1.0);
    }

    #[test]
    fn stratified_points_fill_their_cells() {
        let p = stratified(5, 3, Vec2::new(0.5, 0.5));
        assert!((p - Vec2::new(2.5 / 3.0, 1.5 / 3.0)).length() < 1e-6);
        assert!(stratified(8, 3, Vec2::splat(0.9999999)).max_element() < 1.0);
    }
}
