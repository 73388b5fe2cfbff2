//! How far a render is from the truth: its own estimate from the per-pixel noise, and, given a
//! reference image, the true error.
//!
//! relMSE follows the convention of the denoising and path-guiding literature (e.g. Müller et
//! al. 2017, Rousselle et al. 2011): the mean over pixels and channels of
//! `error² / (reference² + ε)` with ε = 1e-2, which keeps dark pixels from dominating.
//! The estimate replaces error² by each pixel's variance of its mean and the reference by
//! the pixel's own mean: for an unbiased estimator its expectation is the true relMSE to
//! first order.
//!
//! The variance of the mean comes from second differences of neighbouring samples. A task's
//! samples are put in [`super::tile::pairing_order`] (the Whitted integrator's strata in
//! boustrophedon order, so consecutive samples lie in neighbouring strata; independent
//! samples as they come), and each pixel keeps, per task of L samples, the sum of
//! `L / (6(L − 2)) · (x[k−1] − 2x[k] + x[k+1])²` over its L − 2 consecutive triples
//! ([`task_spread`]). For independent samples E[(x[k−1] − 2x[k] + x[k+1])²] = 6σ²; for one sample
//! in each of L equal strata it is σ²[k−1] + 4σ²[k] + σ²[k+1] plus the square of the second
//! difference of the strata's means, which cancels any linear trend across the pixel. So the
//! kept sum estimates Σσ² over the samples either way, and Var[mean] ≈ sum / n², whatever the
//! tasks and passes the samples came in. Treating stratified samples as independent (the
//! sample variance over n) counts the spread *between* strata, which stratification removes:
//! on the Whitted integrator's 6×6 grids that overstated the error by up to 12×.
//!
//! Second differences still count a jump between neighbouring strata (an edge, a bump) as
//! noise, so for one stratified set they are an upper bound. A progressive Whitted render
//! does better: each pass is an independent stratified set as large as all the earlier ones
//! together, and the film replaces a pixel's spread by the batch means of the two
//! ([`super::film::batch_spread`]), which is unbiased whatever the integrand.

use super::film::{Film, PixelSum};
use crate::image::RgbImage;

/// The ε of relMSE's denominator.
pub const REL_EPSILON: f64 = 1e-2;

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

/// The estimated relMSE of `film` at `spp` samples per pixel: mean over pixels and channels
/// of Var[mean] / (mean² + ε).
pub fn estimated_rel_mse(film: &Film, spp: u32) -> f64 {
    if film.pixels.is_empty() {
        return 0.0;
    }
    let total: f64 = film
        .pixels
        .iter()
        .map(|p| {
            let (m, v) = mean_and_variance(p, spp);
            (0..3)
                .map(|c| v[c] / (m[c] * m[c] + REL_EPSILON))
                .sum::<f64>()
        })
        .sum();
    total / (3 * film.pixels.len()) as f64
}

/// True errors of an image against a reference of the same size.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ErrorAgainst {
    /// Root mean square error over pixels and channels.
    pub rmse: f64,
    /// Mean over pixels and channels of (image − reference)² / (reference² + ε).
    pub rel_mse: f64,
}

/// The error of `image` against `reference`.
///
/// # Errors
/// The sizes differ, or the reference holds a NaN or infinite value.
pub fn error_against(image: &RgbImage, reference: &RgbImage) -> Result<ErrorAgainst, String> {
    check_reference(image, reference)?;
    let (mut se, mut rel) = (0.0f64, 0.0f64);
    for (a, r) in image.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let (a, r) = (a[c] as f64, r[c] as f64);
            se += (a - r) * (a - r);
            rel += (a - r) * (a - r) / (r * r + REL_EPSILON);
        }
    }
    let n = (3 * image.pixels.len()).max(1) as f64;
    Ok(ErrorAgainst {
        rmse: (se / n).sqrt(),
        rel_mse: rel / n,
    })
}

/// The noise part of the relMSE of each of two independent renders `a` and `b` of one frame
/// at the same sample count: half the mean of (a − b)² / (reference² + ε). E[(a − b)²] is the
/// sum of their variances, so this measures the true error of a render without assuming how
/// the reference's own noise falls with its sample count (a stratified reference's falls
/// faster than 1/n).
///
/// # Errors
/// The sizes differ, or the reference holds a NaN or infinite value.
pub fn pair_rel_mse(a: &RgbImage, b: &RgbImage, reference: &RgbImage) -> Result<f64, String> {
    check_reference(a, reference)?;
    check_reference(b, reference)?;
    let mut rel = 0.0f64;
    for ((a, b), r) in a.pixels.iter().zip(&b.pixels).zip(&reference.pixels) {
        for c in 0..3 {
            let (d, r) = (a[c] as f64 - b[c] as f64, r[c] as f64);
            rel += d * d / (r * r + REL_EPSILON);
        }
    }
    Ok(rel / (2 * 3 * a.pixels.len()).max(1) as f64)
}

/// An image and a reference it can be measured against.
fn check_reference(image: &RgbImage, reference: &RgbImage) -> Result<(), String> {
    if (image.width, image.height) != (reference.width, reference.height) {
        return Err(format!(
            "the reference is {}x{} but the render is {}x{}",
            reference.width, reference.height, image.width, image.height
        ));
    }
    if let Some(i) = reference
        .pixels
        .iter()
        .position(|p| p.iter().any(|v| !v.is_finite()))
    {
        let (x, y) = (i as u32 % reference.width, i as u32 / reference.width);
        return Err(format!(
            "the reference has a NaN or infinite value at pixel ({x}, {y})"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pixels of one task each, samples already in pairing order.
    fn film_of(samples: &[&[f32]]) -> Film {
        let mut f = Film::new(samples.len() as u32, 1);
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
        let want = (0.0 + 0.25 / (0.25 + REL_EPSILON)) / 2.0;
        assert!((estimated_rel_mse(&f, 2) - want).abs() < 1e-12);
    }

    #[test]
    fn the_pair_error_is_half_the_mean_squared_difference() {
        let img = |v: f32| RgbImage {
            width: 2,
            height: 1,
            pixels: vec![[v; 3], [1.0; 3]],
        };
        let reference = img(0.0);
        let got = pair_rel_mse(&img(0.3), &img(0.1), &reference).unwrap();
        let want = 0.5 * (0.2f64 * 0.2 / REL_EPSILON) / 2.0;
        assert!((got / want - 1.0).abs() < 1e-5, "{got} vs {want}");
        let small = RgbImage {
            width: 1,
            height: 1,
            pixels: vec![[0.0; 3]],
        };
        assert!(pair_rel_mse(&small, &img(0.1), &reference).is_err());
    }

    #[test]
    fn true_error_against_a_reference() {
        let img = RgbImage {
            width: 2,
            height: 1,
            pixels: vec![[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]],
        };
        let mut reference = img.clone();
        reference.pixels[1] = [0.1, 0.1, 0.1];
        let e = error_against(&img, &reference).unwrap();
        assert!((e.rmse - (0.01f64 / 2.0).sqrt()).abs() < 1e-6);
        let rel = 0.01 / (0.01 + REL_EPSILON) / 2.0;
        assert!((e.rel_mse - rel).abs() < 1e-6);
        let small = RgbImage {
            width: 1,
            height: 1,
            pixels: vec![[0.0; 3]],
        };
        assert!(error_against(&img, &small).unwrap_err().contains("1x1"));
        reference.pixels[0][2] = f32::NAN;
        assert!(
            error_against(&img, &reference)
                .unwrap_err()
                .contains("(0, 0)")
        );
    }
}
