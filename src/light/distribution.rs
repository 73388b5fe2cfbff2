//! A piecewise-constant 1D distribution for choosing among weighted items.

/// Chooses index `i` with probability `w[i] / Σw`.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    cdf: Vec<f64>,
    total: f64,
}

impl Distribution1D {
    /// `None` when there is nothing with positive weight.
    pub fn new(weights: impl IntoIterator<Item = f32>) -> Option<Self> {
        let mut cdf = Vec::new();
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
        if self.cdf.len() == 1 {
            // What the general case computes for one item, without the search: `(u·w)/w`
            // rounds back to `u` in f64.
            return (0, 1.0, (u as f64).clamp(0.0, 1.0 - 1e-7) as f32);
        }
        let x = u as f64 * self.total;
        let i = self
            .cdf
            .partition_point(|&c| c <= x)
            .min(self.cdf.len() - 1);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let w = self.cdf[i] - lo;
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
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        ((self.cdf[i] - lo) / self.total) as f32
    }

    pub fn len(&self) -> usize {
        self.cdf.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cdf.is_empty()
    }
}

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
}
