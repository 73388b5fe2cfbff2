//! A piecewise-constant 1D distribution for choosing among weighted items.

/// Chooses index `i` with probability `w[i] / Σw`.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    /// `0, w₀, w₀ + w₁, …, Σw`: one more entry than items, so that item `i` spans
    /// `cdf[i]..cdf[i + 1]` without a test for the first.
    cdf: Vec<f64>,
    total: f64,
}

impl Distribution1D {
    /// `None` when there is nothing with positive weight.
    pub fn new(weights: impl IntoIterator<Item = f32>) -> Option<Self> {
        let mut cdf = vec![0.0];
        let mut total = 0.0f64;
        for w in weights {
            total += if w.is_finite() && w > 0.0 {
                w as f64
            } else {
                0.0
            };
            cdf.push(total);
        }
        (total > 0.0).then_some(Distribution1D { cdf, total })
    }

    /// The index for `u ∈ [0,1)`, its probability, and `u` remapped to `[0,1)` within the
    /// chosen interval (so one number serves both choices).
    #[inline]
    pub fn sample(&self, u: f32) -> (usize, f32, f32) {
        let n = self.len();
        if n == 1 {
            // What the general case computes for one item, without the search: `(u·w)/w`
            // rounds back to `u` in f64.
            return (0, 1.0, (u as f64).clamp(0.0, 1.0 - 1e-7) as f32);
        }
        let x = u as f64 * self.total;
        let ends = &self.cdf[1..];
        // The first interval whose end exceeds `x`: the number of ends at or below it, the
        // sums being non-decreasing. Counted without branches for a few items (a random
        // pick mispredicts half of a search's branches), searched for many.
        let below = if n <= SCAN {
            ends.iter().map(|&c| (c <= x) as usize).sum()
        } else {
            ends.partition_point(|&c| c <= x)
        };
        let i = below.min(n - 1);
        let lo = self.cdf[i];
        let w = self.cdf[i + 1] - lo;
        let rest = if w > 0.0 {
            ((x - lo) / w).clamp(0.0, 1.0 - 1e-7)
        } else {
            0.0
        };
        (i, (w / self.total) as f32, rest as f32)
    }

    /// Probability of index `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        ((self.cdf[i + 1] - self.cdf[i]) / self.total) as f32
    }

    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Distributions of up to this many items are scanned rather than searched.
const SCAN: usize = 16;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_in_proportion_and_skips_zero_weights() {
        let d = Distribution1D::new([1.0, 0.0, 3.0]).unwrap();
        assert_eq!(d.sample(0.1).0, 0);
        assert_eq!(d.sample(0.3).0, 2);
        assert!((d.pmf(2) - 0.75).abs() < 1e-6 && d.pmf(1) == 0.0);
        let (i, p, rest) = d.sample(0.625);
        assert_eq!(i, 2);
        assert!((p - 0.75).abs() < 1e-6 && (rest - 0.5).abs() < 1e-6);
        assert!(Distribution1D::new([0.0, f32::NAN]).is_none());
    }

    #[test]
    fn the_scan_picks_what_the_search_picks() {
        // Zero weights make equal sums, where the first interval ending above `x` must win.
        let weights: Vec<f32> = (0..SCAN).map(|i| [0.0, 1.0, 2.5, 0.0][i % 4]).collect();
        let d = Distribution1D::new(weights).unwrap();
        let ends = &d.cdf[1..];
        for k in 0..=4096 {
            let u = (k as f32 / 4096.0).min(1.0 - f32::EPSILON / 2.0);
            let x = u as f64 * d.total;
            let searched = ends.partition_point(|&c| c <= x).min(d.len() - 1);
            assert_eq!(d.sample(u).0, searched, "u = {u}");
            assert!(d.pmf(searched) > 0.0, "u = {u} picked a zero weight");
        }
    }
}
