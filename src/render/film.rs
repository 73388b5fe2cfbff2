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

    /// Adds a task's sums as the wire carries them (f32, row-major in `rect`). Every render
    /// path, local or distributed, goes through here, so all give the same bits.
    pub fn add_traced(&mut self, rect: Rect, sum: &[[f32; 3]], sum_sq: &[[f32; 3]]) {
        let w = rect.w as usize;
        for y in 0..rect.h as usize {
            let row = (rect.y as usize + y) * self.width as usize + rect.x as usize;
            let dst = &mut self.pixels[row..row + w];
            for ((d, s), q) in dst.iter_mut().zip(&sum[y * w..]).zip(&sum_sq[y * w..]) {
                for c in 0..3 {
                    d.sum[c] += s[c] as f64;
                    d.sum_sq[c] += q[c] as f64;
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
