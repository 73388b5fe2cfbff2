//! PNG encoding (decoding is in `decode.rs`).
//!
//! Written files are 8-bit RGB. Each linear channel value `v` becomes the byte
//! `round(255 * srgb_encode(clamp(v, 0, 1)))` with the exact piecewise sRGB curve
//! (NaN counts as 0, +inf as 1). The rounding is done by comparing `v` with a fixed
//! table of the 255 decision thresholds instead of evaluating `powf`, so the bytes do not
//! depend on the platform's math library. Compression is fixed (fdeflate, adaptive
//! filtering, no ancillary chunks: no time, gamma or text), so the same image gives the
//! same bytes on every run and machine for a given `Cargo.lock`.

use std::path::Path;

use ::image::ImageEncoder;
use ::image::codecs::png::{CompressionType, FilterType, PngEncoder};

use super::{ImageError, RgbImage};

/// `THRESHOLDS[k]` is the smallest `f32` whose sRGB encoding is at least `(k + 0.5) / 255`,
/// i.e. the smallest linear value that rounds to byte `k + 1` or above. Computed in `f64`
/// from the inverse curve and checked by the `thresholds_match_the_curve` test; every
/// threshold is at least `2.8e-11` (relative) away from the neighbouring `f32`, far more
/// than the `f64` rounding error, so the table is exact.
const THRESHOLDS: [f32; 255] = {
    const BITS: [u32; 255] = [
        0x391f22b4, 0x39eeb40e, 0x3a46eb61, 0x3a8b3e5e, 0x3ab3070b, 0x3adacfb8, 0x3b014c33,
        0x3b153089, 0x3b2914df, 0x3b3cf936, 0x3b50f2d1, 0x3b65fb9b, 0x3b7c3403, 0x3b89d060,
        0x3b962333, 0x3ba314bd, 0x3bb0a731, 0x3bbedcb7, 0x3bcdb76d, 0x3bdd3967, 0x3bed64af,
        0x3bfe3b46, 0x3c07df91, 0x3c10f91b, 0x3c1a6b32, 0x3c2436c8, 0x3c2e5cc7, 0x3c38de1a,
        0x3c43bba4, 0x3c4ef648, 0x3c5a8ee4, 0x3c668654, 0x3c72dd71, 0x3c7f950f, 0x3c865702,
        0x3c8d148f, 0x3c940396, 0x3c9b247c, 0x3ca277a6, 0x3ca9fd78, 0x3cb1b653, 0x3cb9a298,
        0x3cc1c2a9, 0x3cca16e3, 0x3cd29fa4, 0x3cdb5d4b, 0x3ce45032, 0x3ced78b5, 0x3cf6d72e,
        0x3d0035fc, 0x3d051bb4, 0x3d0a1cec, 0x3d0f39d0, 0x3d14728a, 0x3d19c745, 0x3d1f382c,
        0x3d24c567, 0x3d2a6f22, 0x3d303584, 0x3d3618b7, 0x3d3c18e4, 0x3d423632, 0x3d4870ca,
        0x3d4ec8d2, 0x3d553e73, 0x3d5bd1d3, 0x3d628318, 0x3d69526a, 0x3d703fee, 0x3d774bca,
        0x3d7e7624, 0x3d82df90, 0x3d869372, 0x3d8a56cb, 0x3d8e29ab, 0x3d920c27, 0x3d95fe4f,
        0x3d9a0035, 0x3d9e11ec, 0x3da23384, 0x3da66510, 0x3daaa6a0, 0x3daef847, 0x3db35a15,
        0x3db7cc1b, 0x3dbc4e6b, 0x3dc0e114, 0x3dc58429, 0x3dca37b9, 0x3dcefbd6, 0x3dd3d08f,
        0x3dd8b5f5, 0x3dddac19, 0x3de2b30a, 0x3de7cad9, 0x3decf395, 0x3df22d50, 0x3df77817,
        0x3dfcd3fc, 0x3e012087, 0x3e03dfae, 0x3e06a77b, 0x3e0977f6, 0x3e0c5126, 0x3e0f3314,
        0x3e121dc5, 0x3e151143, 0x3e180d95, 0x3e1b12c2, 0x3e1e20d1, 0x3e2137cb, 0x3e2457b6,
        0x3e278099, 0x3e2ab27d, 0x3e2ded68, 0x3e313161, 0x3e347e70, 0x3e37d49c, 0x3e3b33ec,
        0x3e3e9c67, 0x3e420e15, 0x3e4588fb, 0x3e490d22, 0x3e4c9a90, 0x3e50314c, 0x3e53d15d,
        0x3e577aca, 0x3e5b2d9a, 0x3e5ee9d4, 0x3e62af7e, 0x3e667e9f, 0x3e6a573e, 0x3e6e3962,
        0x3e722511, 0x3e761a52, 0x3e7a192c, 0x3e7e21a5, 0x3e8119e2, 0x3e8327c7, 0x3e853a86,
        0x3e875222, 0x3e896e9d, 0x3e8b8ffc, 0x3e8db641, 0x3e8fe170, 0x3e92118b, 0x3e944696,
        0x3e968095, 0x3e98bf89, 0x3e9b0377, 0x3e9d4c62, 0x3e9f9a4c, 0x3ea1ed38, 0x3ea4452b,
        0x3ea6a226, 0x3ea9042e, 0x3eab6b44, 0x3eadd76d, 0x3eb048aa, 0x3eb2bf00, 0x3eb53a71,
        0x3eb7bb00, 0x3eba40b1, 0x3ebccb85, 0x3ebf5b81, 0x3ec1f0a7, 0x3ec48af9, 0x3ec72a7c,
        0x3ec9cf32, 0x3ecc791e, 0x3ecf2842, 0x3ed1dca2, 0x3ed49641, 0x3ed75521, 0x3eda1946,
        0x3edce2b2, 0x3edfb168, 0x3ee2856a, 0x3ee55ebd, 0x3ee83d63, 0x3eeb215d, 0x3eee0ab1,
        0x3ef0f95f, 0x3ef3ed6b, 0x3ef6e6d8, 0x3ef9e5a8, 0x3efce9de, 0x3efff37e, 0x3f018145,
        0x3f030b82, 0x3f049877, 0x3f062827, 0x3f07ba92, 0x3f094fb9, 0x3f0ae79f, 0x3f0c8244,
        0x3f0e1faa, 0x3f0fbfd2, 0x3f1162be, 0x3f13086e, 0x3f14b0e4, 0x3f165c22, 0x3f180a29,
        0x3f19bafa, 0x3f1b6e96, 0x3f1d24ff, 0x3f1ede36, 0x3f209a3c, 0x3f225913, 0x3f241abc,
        0x3f25df38, 0x3f27a689, 0x3f2970af, 0x3f2b3dad, 0x3f2d0d83, 0x3f2ee032, 0x3f30b5bd,
        0x3f328e24, 0x3f346968, 0x3f36478b, 0x3f38288f, 0x3f3a0c73, 0x3f3bf33a, 0x3f3ddce5,
        0x3f3fc975, 0x3f41b8eb, 0x3f43ab48, 0x3f45a08f, 0x3f4798bf, 0x3f4993db, 0x3f4b91e3,
        0x3f4d92d8, 0x3f4f96bd, 0x3f519d92, 0x3f53a758, 0x3f55b411, 0x3f57c3be, 0x3f59d65f,
        0x3f5bebf7, 0x3f5e0486, 0x3f60200e, 0x3f623e90, 0x3f64600c, 0x3f668485, 0x3f68abfb,
        0x3f6ad670, 0x3f6d03e5, 0x3f6f345a, 0x3f7167d2, 0x3f739e4d, 0x3f75d7cc, 0x3f781451,
        0x3f7a53dd, 0x3f7c9671, 0x3f7edc0e,
    ];
    let mut out = [0.0f32; 255];
    let mut i = 0;
    while i < 255 {
        out[i] = f32::from_bits(BITS[i]);
        i += 1;
    }
    out
};

/// The 8-bit sRGB value of a linear channel value: clamped to `[0, 1]` (NaN as 0),
/// encoded with the exact sRGB curve and rounded to nearest.
pub(crate) fn linear_to_srgb8(v: f32) -> u8 {
    if v.is_nan() {
        return 0;
    }
    // The number of thresholds not above `v`; 0 for v < THRESHOLDS[0] (including
    // negatives and -inf), 255 for v >= THRESHOLDS[254] (including values above 1).
    THRESHOLDS.partition_point(|&t| t <= v) as u8
}

/// Encodes `img` as PNG bytes; `path` only labels errors.
pub(crate) fn encode(path: &Path, img: &RgbImage) -> Result<Vec<u8>, ImageError> {
    img.check_pixel_count(Some(path))?;
    if img.width == 0
        || img.height == 0
        || img.width > i32::MAX as u32
        || img.height > i32::MAX as u32
    {
        return Err(ImageError::Dimensions {
            path: path.to_path_buf(),
            width: img.width.into(),
            height: img.height.into(),
            reason: "PNG width and height must be between 1 and 2^31 - 1",
        });
    }
    let data: Vec<u8> = img
        .pixels
        .iter()
        .flat_map(|p| p.map(linear_to_srgb8))
        .collect();
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(
            &data,
            img.width,
            img.height,
            ::image::ExtendedColorType::Rgb8,
        )
        .map_err(|source| ImageError::Codec {
            path: path.to_path_buf(),
            format: "PNG",
            operation: "encoding",
            source,
        })?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact byte for `v`, computed in `f64` straight from the definition.
    fn reference(v: f32) -> u8 {
        if v.is_nan() {
            return 0;
        }
        let l = f64::from(v).clamp(0.0, 1.0);
        (super::super::srgb_encode_f64(l) * 255.0).round() as u8
    }

    fn next_up(x: f32) -> f32 {
        f32::from_bits(x.to_bits() + 1)
    }

    fn next_down(x: f32) -> f32 {
        f32::from_bits(x.to_bits() - 1)
    }

    #[test]
    fn thresholds_match_the_curve() {
        for (k, &t) in THRESHOLDS.iter().enumerate() {
            let y = (k as f64 + 0.5) / 255.0;
            // Inverse of the encode curve at the midpoint between bytes k and k+1.
            let exact = if y <= 12.92 * 0.0031308 {
                y / 12.92
            } else {
                ((y + 0.055) / 1.055).powf(2.4)
            };
            assert!(f64::from(t) >= exact, "threshold {k} too small");
            assert!(f64::from(next_down(t)) < exact, "threshold {k} too large");
            // And the quantizer switches exactly there.
            assert_eq!(reference(t), k as u8 + 1, "k = {k}");
            assert_eq!(reference(next_down(t)), k as u8, "k = {k}");
        }
        assert!(THRESHOLDS.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn quantizer_matches_the_definition() {
        // Right at and beside every threshold ...
        for &t in &THRESHOLDS {
            for v in [
                next_down(next_down(t)),
                next_down(t),
                t,
                next_up(t),
                next_up(next_up(t)),
            ] {
                assert_eq!(linear_to_srgb8(v), reference(v), "v = {v:e}");
            }
        }
        // ... and on a dense sweep of [-0.1, 1.1].
        let n = 1_000_000;
        for i in 0..=n {
            let v = -0.1 + 1.2 * (i as f32 / n as f32);
            assert_eq!(linear_to_srgb8(v), reference(v), "v = {v:e}");
        }
    }

    #[test]
    fn known_values() {
        assert_eq!(linear_to_srgb8(0.0), 0);
        assert_eq!(linear_to_srgb8(1.0), 255);
        // 1.055 * 0.5^(1/2.4) - 0.055 = 0.735357; * 255 = 187.52 -> 188.
        assert_eq!(linear_to_srgb8(0.5), 188);
        // The end of the linear segment: 12.92 * 0.0031308 * 255 = 10.31 -> 10.
        assert_eq!(linear_to_srgb8(0.0031308), 10);
        // 0.18 (middle grey): 0.461356 * 255 = 117.65 -> 118.
        assert_eq!(linear_to_srgb8(0.18), 118);
        // sRGB byte 128 is linear 0.2158605; it must come back as 128.
        assert_eq!(linear_to_srgb8(0.215_860_5), 128);
        // Tiny values: 12.92 * 1e-4 * 255 = 0.33 -> 0; 2e-4 -> 0.66 -> 1.
        assert_eq!(linear_to_srgb8(1e-4), 0);
        assert_eq!(linear_to_srgb8(2e-4), 1);
    }

    #[test]
    fn clamping_and_non_finite() {
        assert_eq!(linear_to_srgb8(1.0001), 255);
        assert_eq!(linear_to_srgb8(7.5), 255);
        assert_eq!(linear_to_srgb8(f32::MAX), 255);
        assert_eq!(linear_to_srgb8(f32::INFINITY), 255);
        assert_eq!(linear_to_srgb8(-0.0), 0);
        assert_eq!(linear_to_srgb8(-1e-30), 0);
        assert_eq!(linear_to_srgb8(-3.0), 0);
        assert_eq!(linear_to_srgb8(f32::NEG_INFINITY), 0);
        assert_eq!(linear_to_srgb8(f32::NAN), 0);
        assert_eq!(linear_to_srgb8(-f32::NAN), 0);
    }

    #[test]
    fn every_byte_decodes_and_re_encodes_to_itself() {
        for b in 0..=255u8 {
            let linear = super::super::srgb_decode(f32::from(b) / 255.0);
            assert_eq!(linear_to_srgb8(linear), b);
        }
    }

    #[test]
    fn encode_decode_png_in_memory() {
        let img = RgbImage::from_fn(4, 3, |x, y| [x as f32 / 3.0, y as f32 / 2.0, 0.5]);
        let bytes = encode(Path::new("m.png"), &img).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let raw = ::image::load_from_memory_with_format(&bytes, ::image::ImageFormat::Png).unwrap();
        assert_eq!(raw.color(), ::image::ColorType::Rgb8);
        let raw = raw.into_rgb8();
        for (p, q) in img.pixels.iter().zip(raw.pixels()) {
            assert_eq!(q.0, p.map(linear_to_srgb8));
        }
        // Decoding gives back the linear values to within the 8-bit quantization.
        let back = super::super::decode::decode(
            Path::new("m.png"),
            &bytes,
            ::image::ImageFormat::Png,
            "PNG",
        )
        .unwrap();
        for (p, q) in img.pixels.iter().zip(&back.pixels) {
            for c in 0..3 {
                assert_eq!(linear_to_srgb8(q[c]), linear_to_srgb8(p[c]));
            }
        }
        // Deterministic.
        assert_eq!(encode(Path::new("n.png"), &img).unwrap(), bytes);
    }
}
