//! Procedural solid noise for textures: Ken Perlin's improved noise (SIGGRAPH 2002),
//! `turbulence` (a sum of |noise| over octaves) and a classic `marble` built on it.
//!
//! The 256-entry permutation that hashes lattice points is not Perlin's published table and is
//! not drawn from a thread-local or time-seeded generator: it is shuffled by Fisher–Yates from a
//! PCG32 stream whose state is a pure function of the scene seed. Every rank of a distributed
//! render (every machine, every thread) therefore builds the same table from the same scene and
//! evaluates the same field bit for bit, which is what the original system could not do for its
//! textures ("REQUIRES RANDOM DATA"); a different seed gives a different, independent field.
//! Only `next_u32` words and our own bounded draw are used, so the table does not depend on how
//! a `rand` version maps words to ranges.
//!
//! Lattice coordinates are floored in `f64` and wrapped modulo 256 (the permutation's period, as
//! pbrt-v4 wraps its noise coordinates), so any finite `f32` input, however large or negative,
//! gives an index in range and a fractional part in `[0, 1)`; non-finite input gives 0.
use crate::math::rng::{STREAM, mix64};
use glam::Vec3;
use rand::Rng;
use rand_pcg::Pcg32;

/// XORed into the seed before hashing, so the permutation's stream is unrelated to any other
/// stream that a renderer derives from the same scene seed.
const DOMAIN: u64 = 0x6e6f_6973_6550_6572; // "noisePer"

/// The most octaves `turbulence` sums; beyond 16 the terms are below 2^-16 of the first and
/// `2^i p` starts to lose every fractional bit of `p`.
pub const MAX_OCTAVES: u32 = 16;

/// An unbiased integer uniform in `0..n` (`n >= 1`) by rejection from 32-bit words.
#[inline]
fn below(rng: &mut Pcg32, n: u32) -> u32 {
    // The largest multiple of n that fits: words below it map uniformly onto 0..n.
    let limit = (u32::MAX / n) * n;
    loop {
        let w = rng.next_u32();
        if w < limit {
            return w % n;
        }
    }
}

/// Quintic fade 6t^5 - 15t^4 + 10t^3: zero first and second derivatives at 0 and 1.
#[inline]
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// Linear interpolation written out (no fused multiply-add), so it rounds identically everywhere.
#[inline]
fn lerp(t: f32, a: f32, b: f32) -> f32 {
    a + t * (b - a)
}

/// Dot product of the offset `(x, y, z)` with one of the 12 edge directions of a cube
/// (`(±1, ±1, 0)`, `(±1, 0, ±1)`, `(0, ±1, ±1)`), picked by the low four bits of `hash`; the
/// four extra codes 12..15 repeat `(1, 1, 0)`, `(-1, 1, 0)`, `(0, -1, 1)`, `(0, -1, -1)` as in
/// Perlin's paper.
#[inline]
fn grad(hash: u8, x: f32, y: f32, z: f32) -> f32 {
    let h = hash & 15;
    let u = if h < 8 { x } else { y };
    let v = if h < 4 {
        y
    } else if h == 12 || h == 14 {
        x
    } else {
        z
    };
    let u = if h & 1 == 0 { u } else { -u };
    let v = if h & 2 == 0 { v } else { -v };
    u + v
}

/// Splits one coordinate into its lattice index modulo 256 and its fraction in `[0, 1)`.
/// The caller guarantees `x` is finite.
#[inline]
fn split(x: f32) -> (usize, f32) {
    let xd = f64::from(x);
    let cell = xd.floor();
    // Exact for f32 input: every f32 is an f64 and floor/rem of it are exact.
    let index = cell.rem_euclid(256.0) as usize & 255;
    // `x - floor(x)` rounds to 1.0 for tiny negative x (-1e-30 → 1 - 1e-30); keep it below 1.
    let frac = ((xd - cell) as f32).min(1.0 - f32::EPSILON / 2.0);
    (index, frac)
}

/// Ken Perlin's improved gradient noise over a seeded permutation.
///
/// 512 bytes, no heap, no interior mutability: `Send + Sync`, cloned by one 512-byte copy.
/// Share it in an `Arc` or embed it in a material by value.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Perlin {
    /// The permutation of 0..=255 twice over, so `perm[perm[x] + y]` needs no wrap.
    perm: [u8; 512],
}

impl Perlin {
    /// The noise field of `seed`: a Fisher–Yates shuffle of 0..=255 driven by a PCG32 whose
    /// state is a hash of `seed` on a fixed stream. The same seed gives the same field on every
    /// machine; different seeds give different fields.
    pub fn new(seed: u64) -> Self {
        let mut rng = Pcg32::new(mix64(seed ^ DOMAIN), STREAM);
        let mut table = [0u8; 256];
        for (i, v) in table.iter_mut().enumerate() {
            *v = i as u8;
        }
        for i in (1..256usize).rev() {
            let j = below(&mut rng, i as u32 + 1) as usize;
            table.swap(i, j);
        }
        Self::from_table(&table)
    }

    /// The field of a given permutation of 0..=255 (used by `new`, and by the tests to check
    /// the algorithm against Perlin's published table).
    fn from_table(table: &[u8; 256]) -> Self {
        let mut perm = [0u8; 512];
        perm[..256].copy_from_slice(table);
        perm[256..].copy_from_slice(table);
        Perlin { perm }
    }

    /// The permutation entry for lattice index `i` (`0..512`).
    #[inline]
    fn p(&self, i: usize) -> usize {
        usize::from(self.perm[i])
    }

    /// Improved noise at `p`, in `[-1, 1]` (the extremes are reached only at rare points; most
    /// values lie well inside), zero at every integer lattice point, continuous with continuous
    /// first and second derivatives, and periodic with period 256 on each axis.
    ///
    /// Any finite input is safe: the cell is floored in `f64` and wrapped modulo 256, so the
    /// index never overflows. Where `|x| >= 2^23` an `f32` has no fractional bits, so the
    /// noise there is 0 along that axis. If any coordinate is infinite or NaN the result is 0.0.
    pub fn noise(&self, p: Vec3) -> f32 {
        if !p.is_finite() {
            return 0.0;
        }
        let (xi, x) = split(p.x);
        let (yi, y) = split(p.y);
        let (zi, z) = split(p.z);
        let (u, v, w) = (fade(x), fade(y), fade(z));

        // Hashes of the eight cube corners; every index stays below 512.
        let a = self.p(xi) + yi;
        let aa = self.p(a) + zi;
        let ab = self.p(a + 1) + zi;
        let b = self.p(xi + 1) + yi;
        let ba = self.p(b) + zi;
        let bb = self.p(b + 1) + zi;
        let h = |i: usize| self.perm[i];

        let (x1, y1, z1) = (x - 1.0, y - 1.0, z - 1.0);
        let z0 = lerp(
            v,
            lerp(u, grad(h(aa), x, y, z), grad(h(ba), x1, y, z)),
            lerp(u, grad(h(ab), x, y1, z), grad(h(bb), x1, y1, z)),
        );
        let z1v = lerp(
            v,
            lerp(u, grad(h(aa + 1), x, y, z1), grad(h(ba + 1), x1, y, z1)),
            lerp(u, grad(h(ab + 1), x, y1, z1), grad(h(bb + 1), x1, y1, z1)),
        );
        // The field's extremes are ±1 (e.g. a cell centre whose eight gradients all point at
        // it); clamp so that f32 rounding never steps past them.
        lerp(w, z0, z1v).clamp(-1.0, 1.0)
    }

    /// Turbulence: `Σ_{i < octaves} |noise(2^i p)| / 2^i`, with `octaves` clamped to
    /// [`MAX_OCTAVES`]. Non-negative, non-decreasing in `octaves`, and below
    /// `2 · max|noise|` (< 2). Zero octaves give 0; non-finite `p` gives 0.
    pub fn turbulence(&self, p: Vec3, octaves: u32) -> f32 {
        let mut sum = 0.0f32;
        let mut scale = 1.0f32;
        for _ in 0..octaves.min(MAX_OCTAVES) {
            sum += self.noise(p * scale).abs() / scale;
            scale *= 2.0;
        }
        sum
    }

    /// Classic marble (Perlin 1985): veins of `sin` along x, perturbed by turbulence,
    /// `0.5 + 0.5 · sin(frequency · p.x + amplitude · turbulence(p, octaves))`, in `[0, 1]`.
    /// `frequency` sets the vein spacing (2π / frequency along x), `amplitude` how far
    /// turbulence bends them (0 gives straight bands). If `p` is not finite, or the phase is not
    /// (non-finite parameters or overflow), the result is 0.5.
    pub fn marble(&self, p: Vec3, frequency: f32, octaves: u32, amplitude: f32) -> f32 {
        if !p.is_finite() {
            return 0.5;
        }
        let phase = frequency * p.x + amplitude * self.turbulence(p, octaves);
        if !phase.is_finite() {
            return 0.5;
        }
        (0.5 + 0.5 * libm::sinf(phase)).clamp(0.0, 1.0)
    }

    /// Central-difference gradient of [`Perlin::noise`] with step `eps` on each axis, for bump
    /// mapping. `eps` should be small against a lattice cell (1e-3 is typical) but large
    /// against the spacing of `f32` at `p`; a non-positive or non-finite `eps` gives zero.
    pub fn gradient(&self, p: Vec3, eps: f32) -> Vec3 {
        if !(eps > 0.0 && eps.is_finite()) {
            return Vec3::ZERO;
        }
        let d = |axis: Vec3| {
            let step = axis * eps;
            // Divide by the step actually taken, which rounding at large |p| may change.
            let (hi, lo) = (p + step, p - step);
            let h = (hi - lo).dot(axis);
            if h > 0.0 {
                (self.noise(hi) - self.noise(lo)) / h
            } else {
                0.0
            }
        };
        Vec3::new(d(Vec3::X), d(Vec3::Y), d(Vec3::Z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A test point stream independent of the permutation's.
    fn points(seed: u64, n: usize, scale: f32) -> Vec<Vec3> {
        let mut rng = Pcg32::new(seed, 1);
        let mut u = move || (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32;
        (0..n)
            .map(|_| Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * (2.0 * scale))
            .collect()
    }

    #[test]
    fn permutation_is_a_permutation() {
        let n = Perlin::new(7);
        let mut seen = [false; 256];
        for &v in &n.perm[..256] {
            seen[v as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(n.perm[..256], n.perm[256..]);
        // A shuffle, not the identity.
        assert!(
            n.perm[..256]
                .iter()
                .enumerate()
                .filter(|&(i, &v)| i == v as usize)
                .count()
                < 10
        );
    }

    #[test]
    fn zero_at_lattice_points() {
        let n = Perlin::new(1);
        for x in -5..=5 {
            for y in -5..=5 {
                for z in -5..=5 {
                    let p = Vec3::new(x as f32, y as f32, z as f32) * 37.0;
                    assert_eq!(n.noise(p), 0.0, "{p}");
                }
            }
        }
    }

    #[test]
    fn bounded_and_not_degenerate() {
        for seed in [0, 1, 42] {
            let n = Perlin::new(seed);
            let (mut max, mut sum2) = (0.0f32, 0.0f64);
            let pts = points(seed + 100, 200_000, 50.0);
            for &p in &pts {
                let v = n.noise(p);
                assert!(v.abs() <= 1.0, "noise({p}) = {v}");
                max = max.max(v.abs());
                sum2 += f64::from(v * v);
            }
            let rms = (sum2 / pts.len() as f64).sqrt();
            // A real field: it reaches well past 0.5 and has a sizeable spread.
            assert!(max > 0.7, "max {max}");
            assert!(rms > 0.1 && rms < 0.5, "rms {rms}");
        }
    }

    #[test]
    fn mean_near_zero() {
        let n = Perlin::new(3);
        let pts = points(5, 200_000, 100.0);
        let mean: f64 = pts.iter().map(|&p| f64::from(n.noise(p))).sum::<f64>() / pts.len() as f64;
        assert!(mean.abs() < 0.05, "mean {mean}");
    }

    #[test]
    fn continuous() {
        let n = Perlin::new(9);
        let dirs = points(11, 2_000, 1.0);
        for (&p, &d) in points(10, 2_000, 20.0).iter().zip(&dirs) {
            let d = d.normalize_or(Vec3::X);
            let a = n.noise(p);
            let b = n.noise(p + d * 1e-3);
            assert!((a - b).abs() < 1e-2, "jump {a} -> {b} at {p}");
        }
        // Across cell faces in particular, including at negative coordinates.
        for k in -3..=3 {
            let c = k as f32;
            for &o in &[Vec3::new(0.3, 0.6, 0.1), Vec3::new(0.9, 0.2, 0.7)] {
                for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                    let base = o + (c - o.dot(axis)) * axis; // on the face `axis · p = c`
                    let lo = n.noise(base - axis * 1e-4);
                    let hi = n.noise(base + axis * 1e-4);
                    assert!((lo - hi).abs() < 2e-3, "face {c}: {lo} vs {hi}");
                }
            }
        }
    }

    #[test]
    fn periodic_with_256() {
        let n = Perlin::new(4);
        let p = Vec3::new(3.25, -7.5, 11.125);
        let v = n.noise(p);
        assert_ne!(v, 0.0);
        for shift in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE, -Vec3::ONE] {
            assert_eq!(n.noise(p + shift * 256.0).to_bits(), v.to_bits());
            assert_eq!(n.noise(p + shift * 1024.0).to_bits(), v.to_bits());
        }
    }

    #[test]
    fn deterministic_per_seed() {
        let pts = points(12, 1_000, 30.0);
        let (a, b) = (Perlin::new(2024), Perlin::new(2024));
        assert_eq!(a, b);
        for &p in &pts {
            assert_eq!(a.noise(p).to_bits(), b.noise(p).to_bits());
        }
        // Neighbouring and distant seeds give different fields.
        for other in [2025, 0, u64::MAX] {
            let c = Perlin::new(other);
            assert_ne!(a.perm, c.perm);
            let differ = pts.iter().filter(|&&p| a.noise(p) != c.noise(p)).count();
            let gap: f32 = pts
                .iter()
                .map(|&p| (a.noise(p) - c.noise(p)).abs())
                .sum::<f32>()
                / pts.len() as f32;
            assert!(differ > 950, "seed {other}: only {differ} differ");
            assert!(gap > 0.1, "seed {other}: mean |difference| {gap}");
        }
    }

    /// The permutation of Perlin's reference implementation (2002).
    const PERLIN_TABLE: [u8; 256] = [
        151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30,
        69, 142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94,
        252, 219, 203, 117, 35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171,
        168, 68, 175, 74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60,
        211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1,
        216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188, 159, 86,
        164, 100, 109, 198, 173, 186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118,
        126, 255, 82, 85, 212, 207, 206, 59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170,
        213, 119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43, 172, 9, 129, 22, 39,
        253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104, 218, 246, 97, 228, 251, 34,
        242, 193, 238, 210, 144, 12, 191, 179, 162, 241, 81, 51, 145, 235, 249, 14, 239, 107, 49,
        192, 214, 31, 181, 199, 106, 157, 184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254,
        138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180,
    ];

    #[test]
    #[allow(clippy::approx_constant)] // 3.14 is Perlin's test point, not π
    fn matches_perlins_reference() {
        // Perlin's Java ImprovedNoise.noise(3.14, 42, 7) = 0.13691995878400012 (in f64).
        let n = Perlin::from_table(&PERLIN_TABLE);
        let v = n.noise(Vec3::new(3.14, 42.0, 7.0));
        assert!((v - 0.136_919_96).abs() < 1e-5, "{v}");
    }

    #[test]
    fn golden_values() {
        // Pinned once: any change to the shuffle, the hash or the interpolation shows here.
        let n = Perlin::new(0);
        assert_eq!(n.perm[..8], [235, 123, 198, 240, 34, 118, 144, 57]);
        let v = n.noise(Vec3::new(1.25, -2.5, 3.75));
        assert_eq!(
            v.to_bits(),
            0x3e8a_5070,
            "golden noise {v} = {:#x}",
            v.to_bits()
        );
        let t = n.turbulence(Vec3::new(0.3, 0.7, -0.2), 6);
        assert_eq!(
            t.to_bits(),
            0x3f39_3180,
            "golden turbulence {t} = {:#x}",
            t.to_bits()
        );
    }

    #[test]
    fn huge_and_non_finite_inputs() {
        let n = Perlin::new(5);
        for c in [
            1e7f32,
            1e20,
            -1e30,
            1e30,
            f32::MAX,
            f32::MIN,
            1e6 + 0.5,
            -1e-30,
            -0.0,
        ] {
            for p in [
                Vec3::splat(c),
                Vec3::new(c, 0.5, -0.25),
                Vec3::new(0.1, c, 2.7),
            ] {
                let v = n.noise(p);
                assert!(v.is_finite() && v.abs() <= 1.0, "noise({p}) = {v}");
                let t = n.turbulence(p, 8);
                assert!(t.is_finite() && t >= 0.0, "turbulence({p}) = {t}");
                let m = n.marble(p, 5.0, 8, 4.0);
                assert!((0.0..=1.0).contains(&m), "marble({p}) = {m}");
                assert!(n.gradient(p, 1e-3).is_finite());
            }
        }
        for bad in [f32::INFINITY, f32::NEG_INFINITY, f32::NAN] {
            for p in [Vec3::splat(bad), Vec3::new(0.5, bad, 0.25)] {
                assert_eq!(n.noise(p), 0.0);
                assert_eq!(n.turbulence(p, 4), 0.0);
                assert_eq!(n.marble(p, 1.0, 4, 1.0), 0.5);
                assert_eq!(n.gradient(p, 1e-3), Vec3::ZERO);
            }
        }
        // Beyond 2^23 an f32 has no fraction: exactly on the lattice, hence 0.
        assert_eq!(n.noise(Vec3::new(1e20, 0.5, 0.5)), 0.0);
        // Just below 0 the fraction is kept below 1 and the value meets the value at 0.
        assert!(
            (n.noise(Vec3::new(-1e-30, 0.3, 0.6)) - n.noise(Vec3::new(0.0, 0.3, 0.6))).abs() < 1e-6
        );
    }

    #[test]
    fn turbulence_nonnegative_monotone_bounded() {
        let n = Perlin::new(6);
        let mut grew = 0;
        for &p in &points(13, 2_000, 10.0) {
            assert_eq!(n.turbulence(p, 0), 0.0);
            assert_eq!(n.turbulence(p, 1), n.noise(p).abs());
            let mut prev = 0.0;
            for o in 1..=MAX_OCTAVES + 4 {
                let t = n.turbulence(p, o);
                assert!(t >= prev, "octave {o}: {t} < {prev}");
                assert!(t < 2.0, "turbulence {t}");
                if o > 1 && t > prev {
                    grew += 1;
                }
                prev = t;
            }
            // Octaves past the clamp add nothing.
            assert_eq!(n.turbulence(p, MAX_OCTAVES), n.turbulence(p, u32::MAX));
        }
        assert!(grew > 2_000 * 10, "extra octaves rarely add detail: {grew}");
    }

    #[test]
    fn marble_in_unit_interval_and_varied() {
        let n = Perlin::new(8);
        let (mut lo, mut hi) = (1.0f32, 0.0f32);
        for &p in &points(14, 20_000, 10.0) {
            let m = n.marble(p, 4.0, 6, 5.0);
            assert!((0.0..=1.0).contains(&m), "marble({p}) = {m}");
            lo = lo.min(m);
            hi = hi.max(m);
        }
        assert!(lo < 0.01 && hi > 0.99, "range [{lo}, {hi}]");
        // No turbulence: plain bands along x.
        let p = Vec3::new(0.7, 3.0, -2.0);
        assert!((n.marble(p, 2.0, 6, 0.0) - (0.5 + 0.5 * (1.4f32).sin())).abs() < 1e-6);
    }

    #[test]
    fn gradient_matches_differences() {
        let n = Perlin::new(15);
        for &p in &points(16, 500, 10.0) {
            let g = n.gradient(p, 1e-3);
            let d = Vec3::new(0.6, -0.48, 0.64);
            let h = 1e-3;
            let fd = (n.noise(p + d * h) - n.noise(p - d * h)) / (2.0 * h);
            assert!((g.dot(d) - fd).abs() < 2e-2, "{} vs {fd} at {p}", g.dot(d));
            assert!(g.length() < 10.0);
        }
        assert_eq!(n.gradient(Vec3::ONE, 0.0), Vec3::ZERO);
        assert_eq!(n.gradient(Vec3::ONE, -1.0), Vec3::ZERO);
    }

    #[test]
    fn send_sync_and_shareable() {
        fn assert_send_sync<T: Send + Sync + Clone + 'static>() {}
        assert_send_sync::<Perlin>();
        let shared = std::sync::Arc::new(Perlin::new(1));
        let p = Vec3::new(0.3, 0.4, 0.5);
        let expect = shared.noise(p);
        let s = shared.clone();
        let got = std::thread::spawn(move || s.noise(p)).join().unwrap();
        assert_eq!(got.to_bits(), expect.to_bits());
    }
}
