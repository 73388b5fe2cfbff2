//! A piecewise-constant 2D distribution over a grid of cells: a row is chosen by the marginal
//! (a [`Distribution1D`] over the row totals), then a cell within it by the row's conditional
//! running sums, as pbrt-v4's `PiecewiseConstant2D`. The conditionals are one flat array,
//! allocated fallibly: an environment map's grid has as many cells as the image has pixels.
use super::Distribution1D;
use crate::os::alloc::{self, OutOfMemory};
use glam::Vec2;

/// Chooses cell `(x, y)` of a `width × height` grid with probability `w(x, y) / Σw`.
#[derive(Clone, Debug)]
pub struct Distribution2D {
    width: usize,
    height: usize,
    /// Per row, the running sums of its cells' weights (row-major, `width` per row).
    cdf: Vec<f64>,
    /// Chooses a row in proportion to its total.
    rows: Distribution1D,
}

impl Distribution2D {
    /// The distribution of the weights `weight(x, y)`; `Ok(None)` when no cell has a positive
    /// weight. Weights that are negative, NaN or infinite count as zero.
    pub fn new(
        width: usize,
        height: usize,
        weight: impl Fn(usize, usize) -> f32,
    ) -> Result<Option<Self>, OutOfMemory> {
        let n = width.saturating_mul(height);
        let mut cdf = alloc::try_with_capacity(n, || {
            format!("the sampling table of a {width}×{height} environment map")
        })?;
        let mut totals = alloc::try_with_capacity(height, || "the row totals".to_string())?;
        for y in 0..height {
            let mut sum = 0.0f64;
            for x in 0..width {
                let w = weight(x, y);
                if w.is_finite() && w > 0.0 {
                    sum += w as f64;
                }
                cdf.push(sum);
            }
            totals.push(sum as f32);
        }
        Ok(Distribution1D::new(totals).map(|rows| Distribution2D {
            width,
            height,
            cdf,
            rows,
        }))
    }

    /// The cell for `u ∈ [0,1)²` and the continuous point in the unit square it maps to
    /// (`x` across the row, `y` down the rows), uniform within the chosen cell.
    #[inline]
    pub fn sample(&self, u: Vec2) -> ((usize, usize), Vec2) {
        let (y, _, v) = self.rows.sample(u.y);
        let row = self.row(y);
        let total = row[self.width - 1];
        let t = u.x as f64 * total;
        let x = row.partition_point(|&c| c <= t).min(self.width - 1);
        let lo = if x == 0 { 0.0 } else { row[x - 1] };
        let w = row[x] - lo;
        let rest = if w > 0.0 {
            ((t - lo) / w).clamp(0.0, 1.0 - 1e-7)
        } else {
            0.0
        };
        let p = Vec2::new(
            (x as f32 + rest as f32) / self.width as f32,
            (y as f32 + v) / self.height as f32,
        );
        ((x, y), p)
    }

    /// Density of [`Distribution2D::sample`]'s points with respect to area in the unit square,
    /// on cell `(x, y)`: `w(x, y) / Σw · width · height`.
    #[inline]
    pub fn pdf(&self, x: usize, y: usize) -> f32 {
        let row = self.row(y);
        let total = row[self.width - 1];
        if total <= 0.0 {
            return 0.0;
        }
        let lo = if x == 0 { 0.0 } else { row[x - 1] };
        let conditional = ((row[x] - lo) / total) as f32;
        conditional * self.rows.pmf(y) * (self.width * self.height) as f32
    }

    /// The running sums of row `y`.
    #[inline]
    fn row(&self, y: usize) -> &[f64] {
        &self.cdf[y * self.width..(y + 1) * self.width]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_chosen_in_proportion_and_zero_cells_never() {
        // Weights 1 0 / 0 3: cell (0, 0) a quarter of the time, (1, 1) the rest.
        let d = Distribution2D::new(2, 2, |x, y| [[1.0, 0.0], [0.0, 3.0]][y][x])
            .unwrap()
            .unwrap();
        assert_eq!(d.pdf(0, 0), 0.25 * 4.0);
        assert_eq!(d.pdf(1, 1), 0.75 * 4.0);
        assert_eq!(d.pdf(1, 0), 0.0);
        let n = 64;
        let mut counts = [[0u32; 2]; 2];
        for i in 0..n * n {
            let u = Vec2::new(
                ((i % n) as f32 + 0.5) / n as f32,
                ((i / n) as f32 + 0.5) / n as f32,
            );
            let ((x, y), p) = d.sample(u);
            counts[y][x] += 1;
            // The point lies in its cell.
            assert_eq!(((p.x * 2.0) as usize, (p.y * 2.0) as usize), (x, y));
        }
        assert_eq!(counts, [[1024, 0], [0, 3072]]);
        assert!(Distribution2D::new(3, 2, |_, _| 0.0).unwrap().is_none());
    }
}
