//! Image comparison, as used by `distray diff A B [--json]`.
//!
//! Image B is the reference. The statistics run over every pixel and each of its three
//! channels, pairing `a = A[i][c]` with `b = B[i][c]`. A pair in which either value is
//! non-finite (NaN or ±infinity) is skipped; such values are counted instead, per
//! image, in `nan_a`, `inf_a`, `nan_b` and `inf_b`. Over the `n` remaining pairs:
//!
//! - `rmse = sqrt(sum((a - b)^2) / n)`
//! - `rel_mse = sum((a - b)^2 / (b^2 + 1e-2)) / n` (relative to B, epsilon `1e-2`)
//! - `max_abs_diff = max |a - b|`
//!
//! All arithmetic is in `f64` (so squares of large `f32` values cannot overflow), summed
//! in one fixed order (row-major, then R, G, B), so a report is the same on every run and
//! machine. When no pair is compared (`n = 0`: an image that is entirely non-finite),
//! all three statistics are 0 and the non-finite counts say why.

use std::fmt;
use std::path::Path;

use super::{ImageError, RgbImage, read_with_bytes};

/// The epsilon in the denominator of [`DiffReport::rel_mse`].
pub const REL_MSE_EPSILON: f64 = 1e-2;

/// The result of comparing image A against reference image B.
///
/// See the [module documentation](self) for the exact definitions. Serializes to JSON
/// (for `distray diff --json`) as an object with exactly these field names.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DiffReport {
    /// Width of both images in pixels.
    pub width: u32,
    /// Height of both images in pixels.
    pub height: u32,
    /// Root-mean-square difference: `sqrt(mean((a - b)^2))` over the finite pairs.
    pub rmse: f64,
    /// Relative mean squared error: `mean((a - b)^2 / (b^2 + 1e-2))` over the finite pairs.
    pub rel_mse: f64,
    /// Largest absolute difference `|a - b|` over the finite pairs.
    pub max_abs_diff: f64,
    /// Number of NaN channel values in A.
    pub nan_a: u64,
    /// Number of ±infinite channel values in A.
    pub inf_a: u64,
    /// Number of NaN channel values in B.
    pub nan_b: u64,
    /// Number of ±infinite channel values in B.
    pub inf_b: u64,
    /// Whether the two files are byte-for-byte identical. [`diff_images`] sets this when
    /// the two pixel buffers are identical bit for bit (there are no files to compare).
    pub bit_identical: bool,
}

/// Reads two image files (any format [`read_image`](super::read_image) accepts) and
/// compares them with [`diff_images`], A against reference B.
///
/// `bit_identical` is true exactly when the two files' bytes are equal. Errors name the
/// file concerned; a size mismatch names both files and both sizes.
pub fn diff_files(a: &Path, b: &Path) -> Result<DiffReport, ImageError> {
    let (img_a, bytes_a) = read_with_bytes(a)?;
    let (img_b, bytes_b) = read_with_bytes(b)?;
    let mut report = diff_images(&img_a, &img_b).map_err(|err| match err {
        ImageError::SizeMismatch {
            a_width,
            a_height,
            b_width,
            b_height,
            ..
        } => ImageError::SizeMismatch {
            a_path: Some(a.to_path_buf()),
            a_width,
            a_height,
            b_path: Some(b.to_path_buf()),
            b_width,
            b_height,
        },
        other => other,
    })?;
    report.bit_identical = bytes_a == bytes_b;
    Ok(report)
}

/// Compares image A against reference image B (see the [module documentation](self) for
/// the definitions).
///
/// Images of different sizes are an [`ImageError::SizeMismatch`] naming both sizes; an
/// image whose pixel buffer does not hold `width * height` pixels is an
/// [`ImageError::PixelCount`]. `bit_identical` is true when every channel value of A has
/// the same bit pattern as in B.
pub fn diff_images(a: &RgbImage, b: &RgbImage) -> Result<DiffReport, ImageError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(ImageError::SizeMismatch {
            a_path: None,
            a_width: a.width,
            a_height: a.height,
            b_path: None,
            b_width: b.width,
            b_height: b.height,
        });
    }
    a.check_pixel_count(None)?;
    b.check_pixel_count(None)?;

    let mut report = DiffReport {
        width: a.width,
        height: a.height,
        rmse: 0.0,
        rel_mse: 0.0,
        max_abs_diff: 0.0,
        nan_a: 0,
        inf_a: 0,
        nan_b: 0,
        inf_b: 0,
        bit_identical: true,
    };
    let mut compared: u64 = 0;
    let mut sum_sq = 0.0f64;
    let mut sum_rel = 0.0f64;

    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let (va, vb) = (pa[c], pb[c]);
            if va.to_bits() != vb.to_bits() {
                report.bit_identical = false;
            }
            count_non_finite(va, &mut report.nan_a, &mut report.inf_a);
            count_non_finite(vb, &mut report.nan_b, &mut report.inf_b);
            if !(va.is_finite() && vb.is_finite()) {
                continue;
            }
            let (va, vb) = (f64::from(va), f64::from(vb));
            let d = va - vb;
            let sq = d * d;
            sum_sq += sq;
            sum_rel += sq / (vb * vb + REL_MSE_EPSILON);
            report.max_abs_diff = report.max_abs_diff.max(d.abs());
            compared += 1;
        }
    }

    if compared > 0 {
        let n = compared as f64;
        report.rmse = (sum_sq / n).sqrt();
        report.rel_mse = sum_rel / n;
    }
    Ok(report)
}

fn count_non_finite(v: f32, nan: &mut u64, inf: &mut u64) {
    if v.is_nan() {
        *nan += 1;
    } else if v.is_infinite() {
        *inf += 1;
    }
}

impl fmt::Display for DiffReport {
    /// A human-readable block, one quantity per line (no trailing newline).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "size:          {}x{}", self.width, self.height)?;
        writeln!(f, "rmse:          {:.6e}", self.rmse)?;
        writeln!(f, "rel_mse:       {:.6e}", self.rel_mse)?;
        writeln!(f, "max_abs_diff:  {:.6e}", self.max_abs_diff)?;
        writeln!(f, "non-finite A:  {} NaN, {} Inf", self.nan_a, self.inf_a)?;
        writeln!(f, "non-finite B:  {} NaN, {} Inf", self.nan_b, self.inf_b)?;
        write!(
            f,
            "bit-identical: {}",
            if self.bit_identical { "yes" } else { "no" }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(width: u32, height: u32, values: &[[f32; 3]]) -> RgbImage {
        RgbImage {
            width,
            height,
            pixels: values.to_vec(),
        }
    }

    #[test]
    fn identical_images_give_zeros() {
        let a = img(2, 1, &[[0.1, 0.2, 0.3], [4.0, -5.0, 6.0]]);
        let r = diff_images(&a, &a.clone()).unwrap();
        assert_eq!((r.width, r.height), (2, 1));
        assert_eq!((r.rmse, r.rel_mse, r.max_abs_diff), (0.0, 0.0, 0.0));
        assert_eq!((r.nan_a, r.inf_a, r.nan_b, r.inf_b), (0, 0, 0, 0));
        assert!(r.bit_identical);
    }

    #[test]
    fn hand_computed_statistics() {
        // Differences (a - b): 1, 0, 0 | 0, 0, -2 ; b values: 0, 0, 0 | 1, 1, 1.
        let a = img(2, 1, &[[1.0, 0.0, 0.0], [1.0, 1.0, -1.0]]);
        let b = img(2, 1, &[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]);
        let r = diff_images(&a, &b).unwrap();
        // mean of squares = (1 + 4) / 6
        assert!((r.rmse - (5.0f64 / 6.0).sqrt()).abs() < 1e-15, "{}", r.rmse);
        // rel = (1 / (0 + 0.01) + 4 / (1 + 0.01)) / 6 = (100 + 3.960396...) / 6
        let rel = (1.0 / 0.01 + 4.0 / 1.01) / 6.0;
        assert!((r.rel_mse - rel).abs() < 1e-12, "{}", r.rel_mse);
        assert_eq!(r.max_abs_diff, 2.0);
        assert!(!r.bit_identical);
    }

    #[test]
    fn rel_mse_is_relative_to_b() {
        let a = img(1, 1, &[[2.0, 2.0, 2.0]]);
        let b = img(1, 1, &[[1.0, 1.0, 1.0]]);
        let ab = diff_images(&a, &b).unwrap();
        let ba = diff_images(&b, &a).unwrap();
        assert!((ab.rel_mse - 1.0 / 1.01).abs() < 1e-15);
        assert!((ba.rel_mse - 1.0 / 4.01).abs() < 1e-15);
        assert_eq!(ab.rmse, ba.rmse);
    }

    #[test]
    fn non_finite_values_are_counted_and_skipped() {
        let inf = f32::INFINITY;
        let nan = f32::NAN;
        let a = img(2, 1, &[[nan, 1.0, inf], [-inf, 3.0, 0.0]]);
        let b = img(2, 1, &[[0.0, nan, 1.0], [5.0, 3.0, 0.5]]);
        let r = diff_images(&a, &b).unwrap();
        assert_eq!((r.nan_a, r.inf_a), (1, 2));
        assert_eq!((r.nan_b, r.inf_b), (1, 0));
        // Compared pairs: (3, 3) and (0, 0.5) only.
        assert!((r.rmse - (0.25f64 / 2.0).sqrt()).abs() < 1e-15);
        assert!((r.rel_mse - (0.25 / (0.25 + 0.01)) / 2.0).abs() < 1e-15);
        assert_eq!(r.max_abs_diff, 0.5);
        assert!(r.rmse.is_finite() && r.rel_mse.is_finite());
    }

    #[test]
    fn all_non_finite_gives_zero_statistics() {
        let a = img(1, 1, &[[f32::NAN; 3]]);
        let b = img(1, 1, &[[1.0; 3]]);
        let r = diff_images(&a, &b).unwrap();
        assert_eq!((r.rmse, r.rel_mse, r.max_abs_diff), (0.0, 0.0, 0.0));
        assert_eq!(r.nan_a, 3);
        assert!(!r.bit_identical);
        // Same NaN bits on both sides are bit-identical even though NaN != NaN.
        let r = diff_images(&a, &a.clone()).unwrap();
        assert!(r.bit_identical);
        assert_eq!((r.nan_a, r.nan_b), (3, 3));
    }

    #[test]
    fn extreme_values_do_not_overflow() {
        let a = img(1, 1, &[[f32::MAX, -f32::MAX, 0.0]]);
        let b = img(1, 1, &[[-f32::MAX, f32::MAX, 0.0]]);
        let r = diff_images(&a, &b).unwrap();
        let d = 2.0 * f64::from(f32::MAX);
        assert_eq!(r.max_abs_diff, d);
        assert!(r.rmse.is_finite());
        assert!((r.rmse / (d * (2.0f64 / 3.0).sqrt()) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn negative_zero_is_not_bit_identical_but_has_no_difference() {
        let a = img(1, 1, &[[0.0, 0.0, 0.0]]);
        let b = img(1, 1, &[[-0.0, 0.0, 0.0]]);
        let r = diff_images(&a, &b).unwrap();
        assert_eq!(r.rmse, 0.0);
        assert!(!r.bit_identical);
    }

    #[test]
    fn size_mismatch_names_both_sizes() {
        let a = RgbImage::new(2, 3);
        let b = RgbImage::new(3, 2);
        let err = diff_images(&a, &b).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, ImageError::SizeMismatch { .. }));
        assert!(msg.contains("2x3") && msg.contains("3x2"), "{msg}");
        assert!(msg.contains("image A") && msg.contains("image B"), "{msg}");
    }

    #[test]
    fn bad_pixel_count_is_an_error() {
        let a = RgbImage {
            width: 2,
            height: 2,
            pixels: vec![[0.0; 3]; 5],
        };
        let err = diff_images(&a, &RgbImage::new(2, 2)).unwrap_err();
        assert!(
            matches!(err, ImageError::PixelCount { len: 5, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("2x2"), "{err}");
    }

    #[test]
    fn display_is_one_block() {
        let a = img(1, 1, &[[1.0, 0.0, 0.0]]);
        let b = img(1, 1, &[[0.0, 0.0, 0.0]]);
        let text = diff_images(&a, &b).unwrap().to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 7, "{text}");
        assert_eq!(lines[0], "size:          1x1");
        assert!(
            lines[1].starts_with("rmse:") && lines[1].contains("5.773503e-1"),
            "{text}"
        );
        assert_eq!(lines[3], "max_abs_diff:  1.000000e0");
        assert_eq!(lines[6], "bit-identical: no");
        assert!(!text.ends_with('\n'));
    }

    #[test]
    fn json_has_exactly_the_documented_fields() {
        let a = img(1, 1, &[[1.0, f32::NAN, 0.0]]);
        let r = diff_images(&a, &a.clone()).unwrap();
        let value = serde_json::to_value(&r).unwrap();
        let obj = value.as_object().unwrap();
        let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "bit_identical",
                "height",
                "inf_a",
                "inf_b",
                "max_abs_diff",
                "nan_a",
                "nan_b",
                "rel_mse",
                "rmse",
                "width"
            ]
        );
        assert_eq!(obj["nan_a"], 1);
        assert_eq!(obj["rmse"], 0.0);
        assert_eq!(obj["bit_identical"], true);
    }
}
