//! The film: per-pixel sums of the samples and of their spread, in f64, and the statistics
//! read from them: each pixel's mean, the variance of that mean, and the render's own
//! estimate of its relMSE.
//!
//! relMSE follows the convention of the denoising and path-guiding literature (e.g. Müller et
//! al. 2017, Rousselle et al. 2011): the mean over pixels and channels of
//! `error² / (reference² + ε)` with [`REL_MSE_EPSILON`] (ε = 1e-2, the one of
//! [`crate::image::diff`]), which keeps dark pixels from dominating. The estimate replaces
//! error² by each pixel's variance of its mean and the reference by the pixel's own mean: for
//! an unbiased estimator its expectation is the true relMSE to first order.
//!
//! The variance of the mean comes from second differences of neighbouring samples. A task's
//! samples are put in [`super::tile::pairing_order`] (the Whitted integrator's strata in
//! boustrophedon order, so consecutive samples lie in neighbouring strata; independent
//! samples as they come), and each pixel keeps, per task of L samples, the sum of
//! `L / (6(L − 2)) · (x[k−1] − 2x[k] + x[k+1])²` over its L − 2 consecutive triples
//! ([`task_spread`]). For independent samples `E[(x[k−1] − 2x[k] + x[k+1])²] = 6σ²`; for one
//! sample in each of L equal strata it is `σ²[k−1] + 4σ²[k] + σ²[k+1]` plus the square of the
//! second difference of the strata's means, which cancels any linear trend across the pixel.
//! So the kept sum estimates Σσ² over the samples either way, and `Var[mean] ≈ sum / n²`,
//! whatever the tasks and passes the samples came in. Treating stratified samples as
//! independent (the sample variance over n) counts the spread *between* strata, which
//! stratification removes: on the Whitted integrator's 6×6 grids that overstated the error by
//! up to 12×.
//!
//! Second differences still count a jump between neighbouring strata (an edge, a bump) as
//! noise, so for one stratified set they are an upper bound. A progressive Whitted render
//! does better: each pass is an independent stratified set as large as all the earlier ones
//! together, and the film replaces a pixel's spread by the batch means of the two
//! ([`batch_spread`]), which is unbiased whatever the integrand.
use crate::image::RgbImage;
use crate::image::diff::REL_MSE_EPSILON;
use crate::os::alloc::{self, OutOfMemory};

/// A pixel rectangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Rect {
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
}

impl Rect {
    pub fn pixel_count(&self) -> u64 {
        self.w as u64 * self.h as u64
    }
}

/// Accumulated samples of one pixel.
///
/// `sum_sq` is not the sum of squared samples but each task's [`task_spread`],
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

/// What one task adds to a pixel's `sum_sq`: an estimate of the sum of its L samples'
/// variances from their second differences, `samples` in pairing order (see the module doc).
/// With two samples, their squared difference; with fewer, nothing.
pub fn task_spread(samples: &[[f64; 3]]) -> [f64; 3] {
    let l = samples.len();
    let mut q = [0.0f64; 3];
    match l {
        0 | 1 => {}
        2 => {
            for (c, q) in q.iter_mut().enumerate() {
                let d = samples[0][c] - samples[1][c];
                *q = d * d;
            }
        }
        _ => {
            for w in samples.windows(3) {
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

/// The reciprocals a pixel's live relative error is computed with, at `n` samples a pixel:
/// the quotients of [`mean_and_variance`] as products, summed over the channels (a progress
/// figure, computed for every pixel the server merges, so without a division by `n`).
#[derive(Clone, Copy, Debug)]
pub struct LiveScale {
    inv_n: f64,
    inv_n2: f64,
}

impl LiveScale {
    pub fn new(n: u32) -> Self {
        let inv_n = 1.0 / n.max(1) as f64;
        LiveScale {
            inv_n,
            inv_n2: if n < 2 { 0.0 } else { inv_n * inv_n },
        }
    }

    /// The pixel's figure: Σ over channels of variance / (mean² + ε).
    #[inline(always)]
    fn of(self, px: &PixelSum) -> f64 {
        let mut rel = 0.0;
        for c in 0..3 {
            let m = px.sum[c] * self.inv_n;
            rel += px.sum_sq[c].max(0.0) * self.inv_n2 / (m * m + REL_MSE_EPSILON);
        }
        rel
    }
}

/// A whole image of pixel sums.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<PixelSum>,
}

impl Film {
    /// A black film, or the error saying how much memory it needed: its size is the user's.
    pub fn new(width: u32, height: u32) -> Result<Self, OutOfMemory> {
        let n = width as usize * height as usize;
        Ok(Film {
            width,
            height,
            pixels: alloc::try_filled(n, PixelSum::default(), || {
                format!("the film of {width}×{height} pixels")
            })?,
        })
    }

    /// A copy (a checkpoint's snapshot), or the error when memory is short.
    pub fn try_clone(&self) -> Result<Self, OutOfMemory> {
        let mut pixels = alloc::try_with_capacity(self.pixels.len(), || {
            format!("a copy of the {}×{} film", self.width, self.height)
        })?;
        pixels.extend_from_slice(&self.pixels);
        Ok(Film { pixels, ..*self })
    }

    /// Adds a task's sums as the wire carries them (f32, row-major in `rect`), its spreads
    /// merged as `merge` says. Every render path, local or distributed, goes through here, so
    /// all give the same bits. Returns the sum of `live`'s figure over the merged pixels, taken
    /// in the same pass (the server's progress estimate, which would otherwise read the
    /// rectangle again).
    pub fn add_traced(
        &mut self,
        rect: Rect,
        sum: &[[f32; 3]],
        sum_sq: &[[f32; 3]],
        merge: SpreadMerge,
        live: LiveScale,
    ) -> f64 {
        let w = rect.w as usize;
        let mut rel = 0.0;
        for y in 0..rect.h as usize {
            let row = (rect.y as usize + y) * self.width as usize + rect.x as usize;
            let dst = &mut self.pixels[row..row + w];
            let pixels = dst.iter_mut().zip(&sum[y * w..]).zip(&sum_sq[y * w..]);
            // One loop per rule, so that the common one (adding) has no branch inside.
            match merge {
                SpreadMerge::Add => {
                    for ((d, s), q) in pixels {
                        for c in 0..3 {
                            d.sum_sq[c] += q[c] as f64;
                            d.sum[c] += s[c] as f64;
                        }
                        rel += live.of(d);
                    }
                }
                SpreadMerge::PassAgainstEarlier { earlier, len } => {
                    for ((d, s), _) in pixels {
                        for c in 0..3 {
                            let s = s[c] as f64;
                            d.sum_sq[c] = batch_spread(d.sum[c], earlier, s, len);
                            d.sum[c] += s;
                        }
                        rel += live.of(d);
                    }
                }
            }
        }
        rel
    }

    /// The mean of `spp` samples per pixel, or the error when memory is short: the render's
    /// output, which must not abort after hours of work.
    pub fn image(&self, spp: u32) -> Result<RgbImage, OutOfMemory> {
        let mut pixels = alloc::try_with_capacity(self.pixels.len(), || {
            format!("the {}×{} image", self.width, self.height)
        })?;
        let inv = 1.0 / spp as f64;
        pixels.extend(self.pixels.iter().map(|p| p.sum.map(|s| (s * inv) as f32)));
        Ok(RgbImage {
            width: self.width,
            height: self.height,
            pixels,
        })
    }

    /// Each pixel's estimated variance of its mean over `spp` samples (see
    /// [`mean_and_variance`]).
    pub fn variance_image(&self, spp: u32) -> RgbImage {
        RgbImage {
            width: self.width,
            height: self.height,
            pixels: self
                .pixels
                .iter()
                .map(|p| mean_and_variance(p, spp).1.map(|v| v as f32))
                .collect(),
        }
    }
}

/// A pixel's mean and the variance of that mean over `spp` samples, `spread / n²` (see the
/// module doc); zero below two samples.
pub fn mean_and_variance(p: &PixelSum, spp: u32) -> ([f64; 3], [f64; 3]) {
    let n = spp as f64;
    let mean = p.sum.map(|s| s / n);
    let var = std::array::from_fn(|c| {
        if spp < 2 {
            0.0
        } else {
            p.sum_sq[c].max(0.0) / (n * n)
        }
    });
    (mean, var)
}

/// A pixel's Var[mean] / (mean² + ε) at `spp` samples, summed over its channels.
pub fn rel_variance(p: &PixelSum, spp: u32) -> f64 {
    let (m, v) = mean_and_variance(p, spp);
    (0..3).map(|c| v[c] / (m[c] * m[c] + REL_MSE_EPSILON)).sum()
}

/// The estimated relMSE of `film` at `spp` samples per pixel: mean over pixels and channels
/// of Var[mean] / (mean² + ε).
pub fn estimated_rel_mse(film: &Film, spp: u32) -> f64 {
    if film.pixels.is_empty() {
        return 0.0;
    }
    let total: f64 = film.pixels.iter().map(|p| rel_variance(p, spp)).sum();
    total / (3 * film.pixels.len()) as f64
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
        let mut f = Film::new(2, 1).unwrap();
        f.add_traced(
            rect,
            &[[4.0; 3]],
            &[[9.0; 3]],
            SpreadMerge::Add,
            LiveScale::new(1),
        );
        let live = f.add_traced(
            rect,
            &[[1.0; 3]],
            &[[2.0; 3]],
            SpreadMerge::Add,
            LiveScale::new(2),
        );
        // Mean 2.5, variance 11/4 a channel: 3 × 2.75 / (6.25 + ε).
        assert!(
            (live - 3.0 * 2.75 / (6.25 + REL_MSE_EPSILON)).abs() < 1e-12,
            "{live}"
        );
        assert_eq!(f.pixels[1].sum, [5.0; 3]);
        assert_eq!(f.pixels[1].sum_sq, [11.0; 3]);
        // Five samples summing to 5 (mean 1), then a pass of five summing to 10 (mean 2):
        // (10·5 − 5·5)² / 25 = 25, the variance of the sum of ten at a mean difference of 1.
        let merge = SpreadMerge::PassAgainstEarlier { earlier: 5, len: 5 };
        f.add_traced(rect, &[[10.0; 3]], &[[7.0; 3]], merge, LiveScale::new(10));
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

    /// Pixels of one task each, samples already in pairing order.
    fn film_of(samples: &[&[f32]]) -> Film {
        let mut f = Film::new(samples.len() as u32, 1).unwrap();
        for (p, s) in f.pixels.iter_mut().zip(samples) {
            let v: Vec<[f64; 3]> = s.iter().map(|&x| [x as f64; 3]).collect();
            for x in &v {
                for (sum, x) in p.sum.iter_mut().zip(x) {
                    *sum += x;
                }
            }
            p.sum_sq = task_spread(&v);
        }
        f
    }

    #[test]
    fn variance_of_the_mean_comes_from_second_differences() {
        // Triples (1,2,3) and (2,3,5): second differences 0 and 1, scaled by 4 / (6·2):
        // spread 1/3, Var[mean] = (1/3) / 16.
        let f = film_of(&[&[1.0, 2.0, 3.0, 5.0]]);
        let (m, v) = mean_and_variance(&f.pixels[0], 4);
        assert_eq!(m[0], 2.75);
        assert!((v[1] - 1.0 / 48.0).abs() < 1e-12, "{v:?}");
        assert_eq!(mean_and_variance(&f.pixels[0], 1).1, [0.0; 3]);
        // A linear trend (strata along a gradient) has no spread at all.
        let f = film_of(&[&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]]);
        assert_eq!(mean_and_variance(&f.pixels[0], 6).1, [0.0; 3]);
        // Two samples: their squared difference.
        let f = film_of(&[&[1.0, 3.0]]);
        assert_eq!(mean_and_variance(&f.pixels[0], 2).1, [1.0; 3]);
    }

    /// For independent samples the estimate is unbiased: its mean over many pixels is σ²/n.
    #[test]
    fn second_differences_are_unbiased_for_independent_samples() {
        let mut rng = crate::math::rng::SampleRng::new(3, 0, 0, 0);
        let (pixels, n) = (20_000, 8);
        let mut total = 0.0;
        for _ in 0..pixels {
            let s: Vec<f32> = (0..n).map(|_| rng.uniform()).collect();
            let f = film_of(&[&s]);
            total += mean_and_variance(&f.pixels[0], n as u32).1[0];
        }
        // Uniform samples: σ² = 1/12.
        let want = 1.0 / 12.0 / n as f64;
        assert!(
            (total / pixels as f64 / want - 1.0).abs() < 0.03,
            "{}",
            total / pixels as f64 / want
        );
    }

    #[test]
    fn estimated_rel_mse_averages_pixels_and_channels() {
        // A constant pixel contributes 0; the other Var/(m² + ε), Var = 1 / 2².
        let f = film_of(&[&[0.5, 0.5], &[0.0, 1.0]]);
        let want = (0.0 + 0.25 / (0.25 + REL_MSE_EPSILON)) / 2.0;
        assert!((estimated_rel_mse(&f, 2) - want).abs() < 1e-12);
    }
}
