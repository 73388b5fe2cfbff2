//! The film: per-pixel sums and sums of squares of the samples, in f64.
use crate::image::RgbImage;
use crate::render::tile::Rect;

/// Accumulated samples of one pixel.
///
/// `sum_sq` is not the sum of squared samples but each task's [`super::error::task_spread`],
/// summed: an estimate of the sum of the samples' variances from second differences of
/// neighbouring strata, so that the variance estimate is right for stratified samples as well
/// as for independent ones. It costs the same bytes as a sum of squares.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelSum {
    pub sum: [f64; 3],
    pub sum_sq: [f64; 3],
}

/// How a task's spread (`sum_sq`) joins the pixel's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpreadMerge {
    /// Added: each task's spread estimates the variance of its own sum, and the tasks of a
    /// pixel are independent.
    Add,
    /// The task is a whole progressive pass of `len` samples of its pixels, after `earlier`
    /// samples in earlier passes; the pixel's spread becomes [`batch_spread`] of the two
    /// batches. For stratified samples, whose own spread can only be bounded from above.
    PassAgainstEarlier { earlier: u32, len: u32 },
}

/// Batch means: an estimate of the variance of the sum of two independent, unbiased batches,
/// the `earlier` samples summing to `s_e` and the `len` samples summing to `s_l`, from their
/// means' difference. E[(m_l − m_e)²] = Var[m_l] + Var[m_e], so with batches of equal size
/// `(s_l − s_e)²` is unbiased for Var[s_l + s_e] whatever each batch's stratification; for
/// unequal sizes the weights assume each batch's variance falls as 1/n (conservative for
/// stratified batches, whose variance falls faster).
pub fn batch_spread(s_e: f64, earlier: u32, s_l: f64, len: u32) -> f64 {
    if earlier == 0 || len == 0 {
        return 0.0;
    }
    let (ne, nl) = (earlier as f64, len as f64);
    let d = s_l * ne - s_e * nl;
    d * d / (ne * nl)
}

/// A whole image of pixel sums.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<PixelSum>,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Self {
        Film {
            width,
            height,
            pixels: vec![PixelSum::default(); width as usize * height as usize],
        }
    }

    /// Adds a task's sums as the wire carries them (f32, row-major in `rect`), its spreads
    /// merged as `merge` says. Every render path, local or distributed, goes through here, so
    /// all give the same bits.
    pub fn add_traced(
        &mut self,
        rect: Rect,
        sum: &[[f32; 3]],
        sum_sq: &[[f32; 3]],
        merge: SpreadMerge,
    ) {
        let w = rect.w as usize;
        for y in 0..rect.h as usize {
            let row = (rect.y as usize + y) * self.width as usize + rect.x as usize;
            let dst = &mut self.pixels[row..row + w];
            for ((d, s), q) in dst.iter_mut().zip(&sum[y * w..]).zip(&sum_sq[y * w..]) {
                for c in 0..3 {
                    let (s, q) = (s[c] as f64, q[c] as f64);
                    d.sum_sq[c] = match merge {
                        SpreadMerge::Add => d.sum_sq[c] + q,
                        SpreadMerge::PassAgainstEarlier { earlier, len } => {
                            batch_spread(d.sum[c], earlier, s, len)
                        }
                    };
                    d.sum[c] += s;
                }
            }
        }
    }

    /// The mean of `spp` samples per pixel.
    pub fn image(&self, spp: u32) -> RgbImage {
        let inv = 1.0 / spp as f64;
        RgbImage {
            width: self.width,
            height: self.height,
            pixels: self
                .pixels
                .iter()
                .map(|p| p.sum.map(|s| (s * inv) as f32))
                .collect(),
        }
    }

    /// Each pixel's estimated variance of its mean over `spp` samples (see
    /// [`super::error::mean_and_variance`]).
    pub fn variance_image(&self, spp: u32) -> RgbImage {
        RgbImage {
            width: self.width,
            height: self.height,
            pixels: self
                .pixels
                .iter()
                .map(|p| super::error::mean_and_variance(p, spp).1.map(|v| v as f32))
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::SampleRng;

    #[test]
    fn a_pass_replaces_the_spread_by_batch_means_and_sums_still_add() {
        let rect = Rect {
            x: 1,
            y: 0,
            w: 1,
            h: 1,
        };
        let mut f = Film::new(2, 1);
        f.add_traced(rect, &[[4.0; 3]], &[[9.0; 3]], SpreadMerge::Add);
        f.add_traced(rect, &[[1.0; 3]], &[[2.0; 3]], SpreadMerge::Add);
        assert_eq!(f.pixels[1].sum, [5.0; 3]);
        assert_eq!(f.pixels[1].sum_sq, [11.0; 3]);
        // Five samples summing to 5 (mean 1), then a pass of five summing to 10 (mean 2):
        // (10·5 − 5·5)² / 25 = 25, the variance of the sum of ten at a mean difference of 1.
        let merge = SpreadMerge::PassAgainstEarlier { earlier: 5, len: 5 };
        f.add_traced(rect, &[[10.0; 3]], &[[7.0; 3]], merge);
        assert_eq!(f.pixels[1].sum, [15.0; 3]);
        assert_eq!(f.pixels[1].sum_sq, [25.0; 3]);
        assert_eq!(f.pixels[0], PixelSum::default());
        assert_eq!(batch_spread(3.0, 0, 1.0, 4), 0.0);
    }

    /// Two independent batches of a stratified integrand (a step, 16 strata per batch):
    /// batch means estimate the variance of their total sum without bias.
    #[test]
    fn batch_means_are_unbiased_for_stratified_batches() {
        let batch = |rng: &mut SampleRng| -> f64 {
            (0..16)
                .map(|k| {
                    let x = (k as f32 + rng.uniform()) / 16.0;
                    if x > 0.37 { 1.0 } else { 0.0 }
                })
                .sum()
        };
        let mut rng = SampleRng::new(5, 0, 0, 0);
        let (n, mut est, mut sums) = (40_000, 0.0, Vec::new());
        for _ in 0..n {
            let (a, b) = (batch(&mut rng), batch(&mut rng));
            est += batch_spread(a, 16, b, 16);
            sums.push(a + b);
        }
        let mean = sums.iter().sum::<f64>() / n as f64;
        let var = sums.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let est = est / n as f64;
        assert!((est / var - 1.0).abs() < 0.05, "{est} vs {var}");
    }
}
