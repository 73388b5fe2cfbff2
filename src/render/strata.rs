//! Where a task's samples fall in the pixel, and what their spread says about the variance of
//! the pixel's mean.
//!
//! The path tracer's samples are independent and uniform in the pixel. The Whitted
//! integrator's are stratified (the original system's N×N primary samples), and a stratified
//! set's spread cannot be read off as if its samples were independent: the spread between
//! strata is exactly what stratification removes. So a task of an even number L of Whitted
//! samples is laid out as two independent stratified halves, each on its own grid of L/2
//! cells over the whole pixel. Each half's sum S₀, S₁ has the same expectation, and they are
//! independent, so E[(S₀ − S₁)²] = Var[S₀] + Var[S₁] = Var[S₀ + S₁]: the squared difference of
//! the halves is an unbiased estimate of the variance of the task's sum, whatever the
//! integrand, edges and bump maps included. A pixel adds it over its tasks (passes), and
//! Var[mean] = Σ / n² ([`super::error::mean_and_variance`]).
//!
//! Tasks of an odd number of Whitted samples keep one ⌊√L⌋² grid and estimate from second
//! differences of neighbouring strata (conservative: a jump between strata counts as noise);
//! independent samples use the same second differences, which for them are unbiased.

use crate::math::rng::stratified;
use glam::Vec2;

/// How the L samples of one task are placed in each pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TaskStrata {
    /// Independent, uniform in the pixel.
    Uniform { len: u32 },
    /// One stratified set: a `grid`×`grid` grid, the samples past it uniform.
    Grid { len: u32, grid: u32 },
    /// Two independent stratified halves of `half` samples each (samples `0..half`, then
    /// `half..2·half`), each on a `cols`×`rows` grid, its samples past the grid uniform.
    Halves { half: u32, cols: u32, rows: u32 },
}

impl TaskStrata {
    /// Independent samples, as the path tracer takes them.
    pub fn uniform(len: u32) -> Self {
        TaskStrata::Uniform { len }
    }

    /// The stratified layout of a Whitted task of `len` samples.
    pub fn stratified(len: u32) -> Self {
        if len >= 2 && len % 2 == 0 {
            let half = len / 2;
            let (cols, rows) = grid_for(half);
            TaskStrata::Halves { half, cols, rows }
        } else {
            TaskStrata::Grid {
                len,
                grid: (len as f32).sqrt() as u32,
            }
        }
    }

    pub fn len(&self) -> u32 {
        match *self {
            TaskStrata::Uniform { len } | TaskStrata::Grid { len, .. } => len,
            TaskStrata::Halves { half, .. } => 2 * half,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The position in the pixel square of the task's sample `k`, from its uniform `jitter`.
    #[inline]
    pub fn offset(&self, k: u32, jitter: Vec2) -> Vec2 {
        match *self {
            TaskStrata::Uniform { .. } => jitter,
            TaskStrata::Grid { grid, .. } => {
                if k < grid * grid {
                    stratified(k, grid, jitter)
                } else {
                    jitter
                }
            }
            TaskStrata::Halves { half, cols, rows } => {
                let i = k % half;
                if i < cols * rows {
                    let cell = Vec2::new((i % cols) as f32, (i / cols) as f32);
                    let size = Vec2::new(cols as f32, rows as f32);
                    ((cell + jitter) / size).min(Vec2::splat(1.0 - f32::EPSILON / 2.0))
                } else {
                    jitter
                }
            }
        }
    }

    /// What the task adds to a pixel's `sum_sq`: an estimate of the variance of the sum of
    /// its samples `values` (in sample order).
    pub fn spread(&self, values: &[[f64; 3]]) -> [f64; 3] {
        match *self {
            TaskStrata::Halves { half, .. } => {
                let (a, b) = values.split_at(half as usize);
                let sum = |v: &[[f64; 3]]| {
                    v.iter().fold([0.0f64; 3], |s, x| std::array::from_fn(|c| s[c] + x[c]))
                };
                let (sa, sb) = (sum(a), sum(b));
                std::array::from_fn(|c| (sa[c] - sb[c]) * (sa[c] - sb[c]))
            }
            TaskStrata::Uniform { .. } => second_differences(values),
            TaskStrata::Grid { len, grid } => {
                let order = pairing_order(len, grid);
                let mut walk = vec![[0.0f64; 3]; values.len()];
                for (v, &at) in values.iter().zip(&order) {
                    walk[at as usize] = *v;
                }
                second_differences(&walk)
            }
        }
    }
}

/// A grid of `n` cells as near square as a factorisation of `n` gives, wider than tall, no
/// more than four times as wide; else the largest square grid under `n` (the rest uniform).
fn grid_for(n: u32) -> (u32, u32) {
    let root = (n as f64).sqrt() as u32;
    let rows = (1..=root).rev().find(|r| n % r == 0).unwrap_or(1);
    let cols = n / rows;
    if cols <= 4 * rows {
        (cols, rows)
    } else {
        (root, root)
    }
}

/// The position of each of a task's `n` samples in the walk whose differences estimate its
/// spread. The first `grid²` samples (one per stratum of the `grid`×`grid` grid, row by row)
/// come first in boustrophedon order, so consecutive samples lie in neighbouring strata; the
/// independent samples past the grid follow in index order.
pub fn pairing_order(n: u32, grid: u32) -> Vec<u32> {
    (0..n)
        .map(|k| {
            if k < grid * grid {
                let (row, col) = (k / grid, k % grid);
                row * grid + if row % 2 == 0 { col } else { grid - 1 - col }
            } else {
                k
            }
        })
        .collect()
}

/// An estimate of the sum of the variances of L samples from their second differences along
/// a walk: `L / (6(L − 2)) · Σ (x[k−1] − 2x[k] + x[k+1])²`. For independent samples
/// E[(x[k−1] − 2x[k] + x[k+1])²] = 6σ²; for one sample in each of L strata it is
/// σ²[k−1] + 4σ²[k] + σ²[k+1] plus the square of the second difference of the strata's means,
/// which cancels any linear trend. With two samples, their squared difference; with fewer,
/// nothing.
fn second_differences(v: &[[f64; 3]]) -> [f64; 3] {
    let l = v.len();
    let mut q = [0.0f64; 3];
    match l {
        0 | 1 => {}
        2 => {
            for (c, q) in q.iter_mut().enumerate() {
                let d = v[0][c] - v[1][c];
                *q = d * d;
            }
        }
        _ => {
            for w in v.windows(3) {
                for (c, q) in q.iter_mut().enumerate() {
                    let d = w[0][c] - 2.0 * w[1][c] + w[2][c];
                    *q += d * d;
                }
            }
            let scale = l as f64 / (6.0 * (l - 2) as f64);
            for q in &mut q {
                *q *= scale;
            }
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::SampleRng;

    #[test]
    fn grids_are_near_square_factorisations() {
        assert_eq!(grid_for(18), (6, 3));
        assert_eq!(grid_for(32), (8, 4));
        assert_eq!(grid_for(512), (32, 16));
        assert_eq!(grid_for(2), (2, 1));
        assert_eq!(grid_for(1), (1, 1));
        // 17 is prime: a 4×4 grid and one uniform sample, not seventeen strips.
        assert_eq!(grid_for(17), (4, 4));
    }

    #[test]
    fn each_half_puts_one_sample_in_each_of_its_cells() {
        for len in [2u32, 8, 18, 36, 64, 34] {
            let s = TaskStrata::stratified(len);
            let TaskStrata::Halves { half, cols, rows } = s else {
                panic!("{len}: {s:?}");
            };
            for h in 0..2 {
                let mut seen = vec![0; (cols * rows) as usize];
                for i in 0..half {
                    let o = s.offset(h * half + i, Vec2::splat(0.5));
                    assert!(o.cmpge(Vec2::ZERO).all() && o.cmplt(Vec2::ONE).all());
                    if i < cols * rows {
                        let cell = (o.y * rows as f32) as u32 * cols + (o.x * cols as f32) as u32;
                        seen[cell as usize] += 1;
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "{len} half {h}: {seen:?}");
            }
        }
        assert_eq!(TaskStrata::stratified(9), TaskStrata::Grid { len: 9, grid: 3 });
        assert_eq!(TaskStrata::stratified(36).len(), 36);
    }

    /// Mean over many pixels of the estimated Var[mean], against the true variance of the
    /// stratified mean (measured from the same pixels' spread of means), for an integrand with
    /// an edge: the halves are unbiased; treating the samples as independent overstates.
    #[test]
    fn halves_estimate_the_variance_of_a_stratified_mean_without_bias() {
        let f = |p: Vec2| if p.x + 0.3 * p.y > 0.55 { 1.0 } else { 0.0 };
        let len = 36u32;
        let strata = TaskStrata::stratified(len);
        let (pixels, mut est, mut means, mut iid) = (20_000, 0.0, Vec::new(), 0.0);
        for px in 0..pixels {
            let values: Vec<[f64; 3]> = (0..len)
                .map(|k| {
                    let mut rng = SampleRng::new(11, px, 0, k);
                    [f(strata.offset(k, rng.uniform2())); 3]
                })
                .collect();
            let n = len as f64;
            est += strata.spread(&values)[0] / (n * n);
            iid += TaskStrata::uniform(len).spread(&values)[0] / (n * n);
            means.push(values.iter().map(|v| v[0]).sum::<f64>() / n);
        }
        let mean = means.iter().sum::<f64>() / pixels as f64;
        let truth = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (pixels - 1) as f64;
        let (est, iid) = (est / pixels as f64, iid / pixels as f64);
        assert!((est / truth - 1.0).abs() < 0.05, "halves {est} vs {truth}");
        assert!(iid / truth > 2.0, "independent {iid} vs {truth}");
    }

    #[test]
    fn second_differences_cancel_a_trend_along_the_walk() {
        let walk: Vec<[f64; 3]> = (0..6).map(|i| [i as f64; 3]).collect();
        assert_eq!(TaskStrata::uniform(6).spread(&walk), [0.0; 3]);
        assert_eq!(TaskStrata::uniform(2).spread(&walk[..2]), [1.0; 3]);
        // Odd Whitted tasks walk their grid in boustrophedon order: consecutive samples are
        // neighbouring strata.
        let order = pairing_order(9, 3);
        assert_eq!(order, vec![0, 1, 2, 5, 4, 3, 6, 7, 8]);
    }
}
