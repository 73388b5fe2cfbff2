//! Integration tests of image output and comparison through the public API.

use crate::common::TempDir;
use distray::image::*;
use std::fs;
use std::path::Path;

fn bits(img: &RgbImage) -> Vec<[u32; 3]> {
    img.pixels.iter().map(|p| p.map(f32::to_bits)).collect()
}

/// An image holding awkward values, including ones a half-float or an sRGB path would lose.
fn tricky_image() -> RgbImage {
    let values = [
        0.0,
        -0.0,
        1e-30,
        -1e-30,
        1e-42, // subnormal
        65504.5,
        -65504.5,
        3.4e38,
        -3.4e38,
        f32::MAX,
        f32::MIN_POSITIVE,
        -2.5,
        0.1,
        1.0 / 3.0,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
    ];
    let n = values.len();
    RgbImage::from_fn(9, 4, |x, y| {
        let i = (y * 9 + x) as usize;
        [values[i % n], values[(i + 5) % n], values[(i * 7 + 3) % n]]
    })
}

fn gradient(width: u32, height: u32) -> RgbImage {
    RgbImage::from_fn(width, height, |x, y| {
        let u = x as f32 / (width - 1) as f32;
        let v = y as f32 / (height - 1) as f32;
        [u, v, 2.0 * u * v - 0.25]
    })
}

#[test]
fn exr_round_trip_is_bit_exact() {
    let dir = TempDir::new("exr-rt");
    let img = tricky_image();
    for name in ["t.exr", "T.EXR", "mixed.Exr"] {
        let path = dir.path(name);
        write_image(&path, &img).unwrap();
        let back = read_image(&path).unwrap();
        assert_eq!((back.width, back.height), (img.width, img.height));
        assert_eq!(bits(&back), bits(&img), "{name}");
    }
}

#[test]
fn writing_twice_gives_identical_bytes() {
    let dir = TempDir::new("det");
    for (ext, img) in [
        ("exr", tricky_image()),
        ("png", gradient(64, 40)),
        ("exr", gradient(64, 40)),
    ] {
        let a = dir.path(&format!("a.{ext}"));
        let b = dir.path(&format!("b.{ext}"));
        write_image(&a, &img).unwrap();
        write_image(&b, &img.clone()).unwrap();
        assert_eq!(fs::read(&a).unwrap(), fs::read(&b).unwrap(), "{ext}");
        // Overwriting an existing file gives the same bytes again.
        write_image(&a, &img).unwrap();
        assert_eq!(fs::read(&a).unwrap(), fs::read(&b).unwrap(), "{ext}");
    }
    // No temporary files are left behind.
    assert_eq!(dir.names(), ["a.exr", "a.png", "b.exr", "b.png"]);
}

/// FNV-1a, to pin the exact bytes without storing whole files.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn output_bytes_are_pinned() {
    // If this fails, the bytes written for the same image changed, which breaks the
    // promise that every machine writes the same file: most likely an `exr`, `image`,
    // `png`, `fdeflate` or `miniz_oxide` upgrade in Cargo.lock. Check that the change is
    // intended, then update the hashes.
    let dir = TempDir::new("pinned");
    let img = gradient(32, 20);
    let exr = dir.path("p.exr");
    let png = dir.path("p.png");
    write_image(&exr, &img).unwrap();
    write_image(&png, &img).unwrap();
    let exr_bytes = fs::read(&exr).unwrap();
    let png_bytes = fs::read(&png).unwrap();
    assert_eq!(
        (exr_bytes.len(), fnv1a(&exr_bytes)),
        (EXR_LEN, EXR_HASH),
        "EXR bytes changed"
    );
    assert_eq!(
        (png_bytes.len(), fnv1a(&png_bytes)),
        (PNG_LEN, PNG_HASH),
        "PNG bytes changed"
    );
}
const EXR_LEN: usize = 3355;
const EXR_HASH: u64 = 15850224223661107769;
const PNG_LEN: usize = 696;
const PNG_HASH: u64 = 11377603937891436626;

/// The raw 8-bit values of a PNG file, as any decoder sees them.
fn png_bytes_of(path: &Path) -> Vec<[u8; 3]> {
    let decoded = ::image::open(path).unwrap();
    assert_eq!(decoded.color(), ::image::ColorType::Rgb8);
    decoded.into_rgb8().pixels().map(|p| p.0).collect()
}

#[test]
fn png_encodes_known_values() {
    let dir = TempDir::new("png-known");
    let path = dir.path("known.png");
    let img = RgbImage {
        width: 3,
        height: 2,
        pixels: vec![
            [0.0, 1.0, 0.5],
            [0.0031308, 0.18, 0.2158605],
            [1e-4, 2e-4, 0.04],
            [1.5, -0.5, f32::NAN],
            [f32::INFINITY, f32::NEG_INFINITY, 1e30],
            [-0.0, 0.999, 0.001],
        ],
    };
    write_image(&path, &img).unwrap();
    let got = png_bytes_of(&path);
    assert_eq!(
        got,
        vec![
            // 0 -> 0, 1 -> 255, 0.5 -> 255 * 0.735357 = 187.52 -> 188.
            [0, 255, 188],
            // 12.92 * 0.0031308 * 255 = 10.31 -> 10; 0.18 -> 117.65 -> 118; 128's own value.
            [10, 118, 128],
            // 0.33 -> 0, 0.66 -> 1; 0.04 -> 255 * 0.220 = 56.2 -> 56.
            [0, 1, 56],
            // Clamping: above 1 -> 255, negative -> 0, NaN -> 0.
            [255, 0, 0],
            [255, 0, 255],
            // -0 -> 0; 0.999 -> 255 * 0.99957 = 254.89 -> 255; 0.001 -> 3.29 -> 3.
            [0, 255, 3],
        ]
    );
}

#[test]
fn png_round_trip_is_within_quantization() {
    let dir = TempDir::new("png-rt");
    let path = dir.path("g.PNG");
    let img = gradient(17, 9);
    write_image(&path, &img).unwrap();
    let back = read_image(&path).unwrap();
    assert_eq!((back.width, back.height), (17, 9));
    for (p, q) in img.pixels.iter().zip(&back.pixels) {
        for c in 0..3 {
            let want = p[c].clamp(0.0, 1.0);
            let (e_want, e_got) = (srgb_encode(want), srgb_encode(q[c]));
            // Within half an 8-bit step in the encoded domain.
            assert!(
                (e_want - e_got).abs() <= 0.5 / 255.0 + 1e-6,
                "{} vs {}",
                p[c],
                q[c]
            );
        }
    }
}

#[test]
fn jpeg_is_read_and_linearized() {
    let dir = TempDir::new("jpeg");
    let path = dir.path("flat.JPG");
    // A flat mid-grey JPEG decodes to the same byte everywhere (or within 1).
    let buf = ::image::RgbImage::from_pixel(16, 16, ::image::Rgb([128, 128, 128]));
    buf.save_with_format(&path, ::image::ImageFormat::Jpeg)
        .unwrap();
    let img = read_image(&path).unwrap();
    assert_eq!((img.width, img.height), (16, 16));
    let want = srgb_decode(128.0 / 255.0);
    let tol = srgb_decode(129.0 / 255.0) - want;
    for p in &img.pixels {
        for v in p {
            assert!((v - want).abs() <= tol + 1e-6, "{v} vs {want}");
        }
    }
}

#[test]
fn srgb_encode_and_decode_are_inverse() {
    let n = 200_000;
    let mut worst = 0.0f32;
    for i in 0..=n {
        let x = i as f32 / n as f32;
        worst = worst
            .max((srgb_decode(srgb_encode(x)) - x).abs())
            .max((srgb_encode(srgb_decode(x)) - x).abs());
    }
    assert!(worst <= 1e-6, "worst round-trip error {worst:e}");
    // Both ends of the linear segment (the standard's two segments meet to within 3e-8,
    // and the f32 nearest 0.0031308 lies just past the break).
    assert!((srgb_encode(0.0031308) - 0.040_449_936).abs() < 1e-7);
    assert!((srgb_decode(0.04045) - 0.003_130_805).abs() < 1e-9);
}

#[test]
fn diff_of_a_file_with_itself() {
    let dir = TempDir::new("diff-self");
    let path = dir.path("self.exr");
    write_image(&path, &gradient(8, 8)).unwrap();
    let r = diff_files(&path, &path).unwrap();
    assert_eq!((r.width, r.height), (8, 8));
    assert_eq!((r.rmse, r.rel_mse, r.max_abs_diff), (0.0, 0.0, 0.0));
    assert_eq!((r.nan_a, r.inf_a, r.nan_b, r.inf_b), (0, 0, 0, 0));
    assert!(r.bit_identical);

    // A copy is identical too; the same pixels in another format are not bit-identical.
    let copy = dir.path("copy.exr");
    fs::copy(&path, &copy).unwrap();
    assert!(diff_files(&path, &copy).unwrap().bit_identical);
    let img = RgbImage::from_fn(8, 8, |x, _| [x as f32 / 7.0; 3]);
    let (png_a, exr_b) = (dir.path("q.png"), dir.path("q.exr"));
    write_image(&png_a, &img).unwrap();
    write_image(&exr_b, &read_image(&png_a).unwrap()).unwrap();
    let r = diff_files(&png_a, &exr_b).unwrap();
    assert_eq!(r.rmse, 0.0);
    assert!(!r.bit_identical);
}

#[test]
fn diff_of_known_images() {
    let dir = TempDir::new("diff-known");
    // Differences: 0.5, 0, 0 | 0, -1, 0 over b = 1, 2, 3 | 0, 1, 0.
    let a = RgbImage {
        width: 1,
        height: 2,
        pixels: vec![[1.5, 2.0, 3.0], [0.0, 0.0, 0.0]],
    };
    let b = RgbImage {
        width: 1,
        height: 2,
        pixels: vec![[1.0, 2.0, 3.0], [0.0, 1.0, 0.0]],
    };
    let (pa, pb) = (dir.path("a.exr"), dir.path("b.exr"));
    write_image(&pa, &a).unwrap();
    write_image(&pb, &b).unwrap();
    let r = diff_files(&pa, &pb).unwrap();
    // mean of squares = (0.25 + 1) / 6
    let rmse = (1.25f64 / 6.0).sqrt();
    // rel = (0.25 / (1 + 0.01) + 1 / (1 + 0.01)) / 6 = 1.25 / 1.01 / 6
    let rel = 1.25 / 1.01 / 6.0;
    assert!((r.rmse - rmse).abs() < 1e-15, "{}", r.rmse);
    assert!((r.rel_mse - rel).abs() < 1e-15, "{}", r.rel_mse);
    assert_eq!(r.max_abs_diff, 1.0);
    assert!(!r.bit_identical);
    // The in-memory comparison agrees.
    let m = diff_images(&a, &b).unwrap();
    assert_eq!(
        (m.rmse, m.rel_mse, m.max_abs_diff),
        (r.rmse, r.rel_mse, r.max_abs_diff)
    );
    // The report prints as one block, and as JSON.
    let text = r.to_string();
    assert!(
        text.contains("1x2") && text.contains("bit-identical: no"),
        "{text}"
    );
    let json: serde_json::Value = serde_json::to_value(&r).unwrap();
    assert_eq!(json["max_abs_diff"], 1.0);
    assert_eq!(json["width"], 1);
}

#[test]
fn diff_counts_nan_and_inf() {
    let dir = TempDir::new("diff-nan");
    let a = RgbImage {
        width: 2,
        height: 1,
        pixels: vec![[f32::NAN, f32::INFINITY, 1.0], [f32::NAN, 2.0, 0.0]],
    };
    let b = RgbImage {
        width: 2,
        height: 1,
        pixels: vec![[1.0, 1.0, f32::NEG_INFINITY], [0.0, 2.0, 0.25]],
    };
    let (pa, pb) = (dir.path("a.exr"), dir.path("b.exr"));
    write_image(&pa, &a).unwrap();
    write_image(&pb, &b).unwrap();
    let r = diff_files(&pa, &pb).unwrap();
    assert_eq!((r.nan_a, r.inf_a, r.nan_b, r.inf_b), (2, 1, 0, 1));
    // Only (2, 2) and (0, 0.25) are compared.
    assert!((r.rmse - (0.0625f64 / 2.0).sqrt()).abs() < 1e-15);
    assert!((r.rel_mse - 0.0625 / (0.0625 + 0.01) / 2.0).abs() < 1e-15);
    assert_eq!(r.max_abs_diff, 0.25);
}

#[test]
fn diff_size_mismatch_names_files_and_sizes() {
    let dir = TempDir::new("diff-size");
    let (pa, pb) = (dir.path("small.exr"), dir.path("wide.png"));
    write_image(&pa, &RgbImage::new(4, 3)).unwrap();
    write_image(&pb, &RgbImage::new(5, 3)).unwrap();
    let err = diff_files(&pa, &pb).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, ImageError::SizeMismatch { .. }), "{msg}");
    assert!(msg.contains("4x3") && msg.contains("5x3"), "{msg}");
    assert!(
        msg.contains("small.exr") && msg.contains("wide.png"),
        "{msg}"
    );

    let err = diff_images(&RgbImage::new(1, 2), &RgbImage::new(2, 1)).unwrap_err();
    assert!(
        err.to_string().contains("1x2") && err.to_string().contains("2x1"),
        "{err}"
    );
}

#[test]
fn diff_of_a_missing_file_names_it() {
    let dir = TempDir::new("diff-missing");
    let present = dir.path("here.exr");
    write_image(&present, &RgbImage::new(1, 1)).unwrap();
    let missing = dir.path("gone.exr");
    let err = diff_files(&present, &missing).unwrap_err();
    assert!(err.to_string().contains("gone.exr"), "{err}");
    let err = diff_files(&missing, &present).unwrap_err();
    assert!(err.to_string().contains("gone.exr"), "{err}");
}

#[test]
fn unwritable_path_names_the_path() {
    let dir = TempDir::new("unwritable");
    let img = gradient(4, 4);
    for name in ["out.exr", "out.png"] {
        let path = dir.path("no/such/dir").join(name);
        let err = write_image(&path, &img).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, ImageError::Io { .. }), "{msg}");
        assert!(msg.contains(&path.display().to_string()), "{msg}");
    }
    // The destination exists but is a directory: the write fails, the directory and its
    // contents stay, and no temporary file is left.
    let blocker = dir.path("taken.exr");
    fs::create_dir(&blocker).unwrap();
    fs::write(blocker.join("inside"), b"keep").unwrap();
    let err = write_image(&blocker, &img).unwrap_err();
    assert!(err.to_string().contains("taken.exr"), "{err}");
    assert_eq!(dir.names(), ["taken.exr"]);
    assert_eq!(fs::read(blocker.join("inside")).unwrap(), b"keep");
}

#[test]
fn failed_write_keeps_the_old_file() {
    let dir = TempDir::new("keep-old");
    let path = dir.path("keep.png");
    write_image(&path, &gradient(4, 4)).unwrap();
    let before = fs::read(&path).unwrap();
    // An invalid image fails before anything is written.
    let broken = RgbImage {
        width: 4,
        height: 4,
        pixels: vec![[0.0; 3]; 3],
    };
    let err = write_image(&path, &broken).unwrap_err();
    assert!(err.to_string().contains("keep.png"), "{err}");
    assert_eq!(fs::read(&path).unwrap(), before);
    assert_eq!(dir.names(), ["keep.png"]);
}

#[test]
fn unknown_extension_is_an_error() {
    let dir = TempDir::new("ext");
    let img = RgbImage::new(2, 2);
    for name in ["out.tif", "out.jpeg", "out", "out.exr.bak"] {
        let path = dir.path(name);
        let err = write_image(&path, &img).unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(err, ImageError::UnsupportedExtension { .. }),
            "{msg}"
        );
        assert!(msg.contains(name), "{msg}");
        assert!(msg.contains(".exr") && msg.contains(".png"), "{msg}");
        assert!(!path.exists());
    }
    let err = write_image(&dir.path("x.tif"), &img).unwrap_err();
    assert!(err.to_string().contains("extension .tif;"), "{err}");
    let err = read_image(&dir.path("y.webp")).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("y.webp") && msg.contains(".webp"), "{msg}");
    assert!(msg.contains(".jpg"), "{msg}");
}

#[test]
fn corrupt_files_are_errors_naming_the_path() {
    let dir = TempDir::new("corrupt");
    for name in ["bad.exr", "bad.png", "bad.jpg"] {
        let path = dir.path(name);
        fs::write(&path, b"this is not an image").unwrap();
        let err = read_image(&path).unwrap_err();
        assert!(err.to_string().contains(name), "{err}");
    }
}

#[test]
fn exr_without_rgb_is_an_error() {
    use ::exr::prelude::*;
    let dir = TempDir::new("no-rgb");
    let path = dir.path("depth.exr");
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new(
        "Z",
        FlatSamples::F32(vec![1.0; 6]),
    )]));
    Image::from_channels((3, 2), channels)
        .write()
        .non_parallel()
        .to_file(&path)
        .unwrap();
    let err = read_image(&path).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, ImageError::MissingChannels { .. }), "{msg}");
    assert!(msg.contains("depth.exr") && msg.contains('Z'), "{msg}");
}

#[test]
fn exr_rgba_half_is_read() {
    use ::exr::prelude::*;
    let dir = TempDir::new("rgba-half");
    let path = dir.path("rgba.exr");
    Image::from_channels(
        (4, 2),
        SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
            (
                f16::from_f32(x as f32),
                f16::from_f32(y as f32 * 0.5),
                f16::from_f32(-0.125),
                f16::from_f32(0.25),
            )
        }),
    )
    .write()
    .non_parallel()
    .to_file(&path)
    .unwrap();
    let img = read_image(&path).unwrap();
    assert_eq!((img.width, img.height), (4, 2));
    assert_eq!(img.get(3, 1), [3.0, 0.5, -0.125]);
    assert_eq!(img.get(0, 0), [0.0, 0.0, -0.125]);
}
