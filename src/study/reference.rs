//! A render's true error against a reference image: the reference checked, then
//! [`crate::image::diff`]'s RMSE and relMSE, and the noise of a pair of renders.
use crate::image::diff::REL_MSE_EPSILON;
use crate::image::{DiffReport, RgbImage, diff_images};

/// The error of `image` against `reference` ([`DiffReport::rmse`] and
/// [`DiffReport::rel_mse`]), once [`check_reference`] has accepted the reference.
///
/// # Errors
/// The sizes differ, or the reference holds a NaN or infinite value.
pub fn against_reference(image: &RgbImage, reference: &RgbImage) -> Result<DiffReport, String> {
    check_reference(image, reference)?;
    diff_images(image, reference).map_err(|e| e.to_string())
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
            rel += d * d / (r * r + REL_MSE_EPSILON);
        }
    }
    Ok(rel / (2 * 3 * a.pixels.len()).max(1) as f64)
}

/// Whether `image` can be measured against `reference`: the same size, and a reference with
/// no NaN or infinite value (which [`diff_images`] would skip rather than refuse).
///
/// # Errors
/// The sizes differ, or the reference holds a NaN or infinite value, at the pixel named.
pub fn check_reference(image: &RgbImage, reference: &RgbImage) -> Result<(), String> {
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

    #[test]
    fn the_pair_error_is_half_the_mean_squared_difference() {
        let img = |v: f32| RgbImage {
            width: 2,
            height: 1,
            pixels: vec![[v; 3], [1.0; 3]],
        };
        let reference = img(0.0);
        let got = pair_rel_mse(&img(0.3), &img(0.1), &reference).unwrap();
        let want = 0.5 * (0.2f64 * 0.2 / REL_MSE_EPSILON) / 2.0;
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
        let e = against_reference(&img, &reference).unwrap();
        assert!((e.rmse - (0.01f64 / 2.0).sqrt()).abs() < 1e-6);
        let rel = 0.01 / (0.01 + REL_MSE_EPSILON) / 2.0;
        assert!((e.rel_mse - rel).abs() < 1e-6);
        let small = RgbImage {
            width: 1,
            height: 1,
            pixels: vec![[0.0; 3]],
        };
        assert!(against_reference(&img, &small).unwrap_err().contains("1x1"));
        reference.pixels[0][2] = f32::NAN;
        assert!(
            against_reference(&img, &reference)
                .unwrap_err()
                .contains("(0, 0)")
        );
    }
}
