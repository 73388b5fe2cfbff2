//! Image output and comparison.
//!
//! The renderer's film ends up as an [`RgbImage`]: linear RGB, `f32` per channel,
//! row-major from the top-left pixel. This module writes it to disk and reads it back:
//!
//! - **EXR** (`.exr`) is the reference format: linear `f32` R, G, B in one layer,
//!   written losslessly with ZIP compression, so a round trip is bit-exact.
//! - **PNG** (`.png`) is the preview format: 8-bit sRGB, each channel clamped to
//!   `[0, 1]`, encoded with the exact sRGB curve and rounded to nearest.
//! - PNG and JPEG (`.jpg`, `.jpeg`) files can also be read, and are converted from
//!   sRGB to linear with [`srgb_decode`] (exactly rounded, from a table). Image textures
//!   are decoded by the same code, in either [`ColorSpace`].
//!
//! Every writer is deterministic (the same image gives the same bytes on every run and
//! every machine) and atomic: the bytes go to a temporary file in the destination folder,
//! which is then renamed over the final name, so a failed write never leaves a partial
//! file under that name.
//!
//! [`diff`] compares two images (`distray diff A B`).
//!
//! Inside this module the `image` crate is shadowed by the module itself, so it is always
//! spelled `::image`.

mod decode;
pub mod diff;
mod exr;
mod png;

use std::fs;
use std::path::{Path, PathBuf};

pub use decode::ColorSpace;
pub(crate) use decode::{ReadError, read_bytes, read_file};
pub use diff::{DiffReport, diff_files, diff_images};

/// A linear RGB image, row-major from the top-left pixel.
///
/// Pixel `(x, y)` is `pixels[y * width + x]`, and `pixels.len()` must equal
/// `width * height` for the image to be written or compared.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` linear RGB values, row by row from the top-left pixel.
    pub pixels: Vec<[f32; 3]>,
}

impl RgbImage {
    /// A black (all-zero) image of the given size.
    pub fn new(width: u32, height: u32) -> Self {
        Self::from_fn(width, height, |_, _| [0.0; 3])
    }

    /// An image whose pixel `(x, y)` is `f(x, y)`, evaluated in row-major order.
    pub fn from_fn(width: u32, height: u32, mut f: impl FnMut(u32, u32) -> [f32; 3]) -> Self {
        let mut pixels = Vec::with_capacity(width as usize * height as usize);
        for y in 0..height {
            for x in 0..width {
                pixels.push(f(x, y));
            }
        }
        Self {
            width,
            height,
            pixels,
        }
    }

    /// The pixel at `(x, y)`. Panics if it is outside the image.
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) is outside the image"
        );
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Checks that `pixels.len() == width * height`; `path` only labels the error.
    fn check_pixel_count(&self, path: Option<&Path>) -> Result<(), ImageError> {
        let expected = self.width as u64 * self.height as u64;
        if self.pixels.len() as u64 == expected {
            Ok(())
        } else {
            Err(ImageError::PixelCount {
                path: path.map(Path::to_path_buf),
                width: self.width,
                height: self.height,
                len: self.pixels.len(),
            })
        }
    }
}

/// Everything that can go wrong reading, writing or comparing images.
///
/// The `Display` message of every variant that concerns a file names that file's path.
/// The two variants that can come from comparing in-memory images ([`diff_images`]),
/// `PixelCount` and `SizeMismatch`, carry an optional path: [`diff_files`] fills it in,
/// and without one the message says "image A" / "image B".
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// The path's extension is not one this operation handles.
    #[error(
        "{}: unsupported image file extension {extension}; {operation} accepts {accepted}",
        path.display()
    )]
    UnsupportedExtension {
        /// The offending path.
        path: PathBuf,
        /// The extension as found, with its dot (e.g. `".tiff"`), or `"(none)"`.
        extension: String,
        /// `"writing"` or `"reading"`.
        operation: &'static str,
        /// The accepted extensions, e.g. `".exr, .png"`.
        accepted: &'static str,
    },
    /// Creating, writing, renaming or reading a file failed.
    #[error("{}: cannot {operation} file: {source}", path.display())]
    Io {
        /// The image path the operation was for (the final name, not the temporary one).
        path: PathBuf,
        /// What was being done, e.g. `"write"` or `"read"`.
        operation: &'static str,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The EXR library failed to encode or decode the file.
    #[error("{}: EXR {operation} failed: {source}", path.display())]
    Exr {
        /// The file.
        path: PathBuf,
        /// `"encoding"` or `"decoding"`.
        operation: &'static str,
        /// The underlying error.
        #[source]
        source: ::exr::error::Error,
    },
    /// The decoded image does not fit in memory.
    #[error("{}: {source}", path.display())]
    OutOfMemory {
        /// The file.
        path: PathBuf,
        /// What needed how much.
        #[source]
        source: crate::os::OutOfMemory,
    },
    /// The `image` crate failed to encode or decode a PNG or JPEG.
    #[error("{}: {format} {operation} failed: {source}", path.display())]
    Codec {
        /// The file.
        path: PathBuf,
        /// `"PNG"` or `"JPEG"`.
        format: &'static str,
        /// `"encoding"` or `"decoding"`.
        operation: &'static str,
        /// The underlying error.
        #[source]
        source: ::image::ImageError,
    },
    /// An EXR file has no layer with all of the channels R, G and B.
    #[error(
        "{}: EXR file has no layer with channels R, G and B (channels found: {})",
        path.display(),
        if found.is_empty() { "none".to_string() } else { found.join(", ") }
    )]
    MissingChannels {
        /// The file.
        path: PathBuf,
        /// Every channel name found in the file, in file order.
        found: Vec<String>,
    },
    /// An image has zero width or height, or is too large for this format.
    #[error("{}: cannot store a {width}x{height} image: {reason}", path.display())]
    Dimensions {
        /// The file.
        path: PathBuf,
        /// Width in pixels.
        width: u64,
        /// Height in pixels.
        height: u64,
        /// Why the size is refused.
        reason: &'static str,
    },
    /// An [`RgbImage`] whose `pixels.len()` is not `width * height`.
    #[error(
        "{}: image claims {width}x{height} = {} pixels but holds {len}",
        label(path, "image"),
        *width as u64 * *height as u64
    )]
    PixelCount {
        /// The file being written or compared, if any.
        path: Option<PathBuf>,
        /// The claimed width.
        width: u32,
        /// The claimed height.
        height: u32,
        /// The actual number of pixels.
        len: usize,
    },
    /// Two images compared by [`diff_images`] / [`diff_files`] differ in size.
    #[error(
        "image sizes differ: {} is {a_width}x{a_height} but {} is {b_width}x{b_height}",
        label(a_path, "image A"),
        label(b_path, "image B")
    )]
    SizeMismatch {
        /// Path of image A, when it came from a file.
        a_path: Option<PathBuf>,
        /// Width of image A.
        a_width: u32,
        /// Height of image A.
        a_height: u32,
        /// Path of image B, when it came from a file.
        b_path: Option<PathBuf>,
        /// Width of image B.
        b_width: u32,
        /// Height of image B.
        b_height: u32,
    },
}

/// The path as text, or `fallback` when there is none.
fn label(path: &Option<PathBuf>, fallback: &str) -> String {
    match path {
        Some(p) => p.display().to_string(),
        None => fallback.to_string(),
    }
}

/// Extensions [`write_image`] accepts.
const WRITE_ACCEPTED: &str = ".exr, .png";
/// Extensions [`read_image`] accepts.
const READ_ACCEPTED: &str = ".exr, .png, .jpg, .jpeg";

/// The formats this module knows, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Exr,
    Png,
    Jpeg,
}

/// The format named by `path`'s extension (case-insensitive), if any.
fn format_of(path: &Path) -> Option<Format> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "exr" => Some(Format::Exr),
        "png" => Some(Format::Png),
        "jpg" | "jpeg" => Some(Format::Jpeg),
        _ => None,
    }
}

fn unsupported_extension(
    path: &Path,
    operation: &'static str,
    accepted: &'static str,
) -> ImageError {
    let extension = match path.extension() {
        Some(ext) => format!(".{}", ext.to_string_lossy()),
        None => "(none)".to_string(),
    };
    ImageError::UnsupportedExtension {
        path: path.to_path_buf(),
        extension,
        operation,
        accepted,
    }
}

/// Writes `img` to `path`, choosing the format from the extension (case-insensitive):
///
/// - `.exr`: linear `f32` R, G, B, one layer, lossless ZIP compression (bit-exact);
/// - `.png`: 8-bit sRGB, each channel clamped to `[0, 1]`, NaN written as 0.
///
/// Any other extension is an [`ImageError::UnsupportedExtension`] naming it and the
/// accepted ones. The same image always gives the same bytes. The file is written to a
/// temporary name in the same folder and then renamed, so on error nothing is left under
/// `path` (an existing file there stays as it was).
pub fn write_image(path: &Path, img: &RgbImage) -> Result<(), ImageError> {
    let bytes = match format_of(path) {
        Some(Format::Exr) => exr::encode(path, img)?,
        Some(Format::Png) => png::encode(path, img)?,
        _ => return Err(unsupported_extension(path, "writing", WRITE_ACCEPTED)),
    };
    write_atomically(path, &bytes)
}

/// Reads an image, choosing the format from the extension (case-insensitive):
///
/// - `.exr`: the first layer that has channels R, G and B, read as linear `f32`
///   (half, float and uint channels are accepted; A and other channels are ignored;
///   the image is the layer's data window at its largest resolution level);
///   a file without R, G and B is an [`ImageError::MissingChannels`];
/// - `.png`, `.jpg`, `.jpeg`: decoded (grey is expanded, alpha dropped, 16-bit PNGs keep
///   their precision) and converted from sRGB to linear with [`srgb_decode`]. Gamma and
///   ICC chunks are ignored: the data is taken to be sRGB.
pub fn read_image(path: &Path) -> Result<RgbImage, ImageError> {
    read_with_bytes(path).map(|(img, _)| img)
}

/// Decodes `bytes` as `format`; `path` only labels errors.
fn decode(path: &Path, format: Format, bytes: &[u8]) -> Result<RgbImage, ImageError> {
    match format {
        Format::Exr => exr::decode(path, bytes),
        Format::Png => decode::decode(path, bytes, ::image::ImageFormat::Png, "PNG"),
        Format::Jpeg => decode::decode(path, bytes, ::image::ImageFormat::Jpeg, "JPEG"),
    }
}

/// Reads and decodes `path`, also returning its raw bytes (which [`diff_files`] hashes).
fn read_with_bytes(path: &Path) -> Result<(RgbImage, Vec<u8>), ImageError> {
    let format =
        format_of(path).ok_or_else(|| unsupported_extension(path, "reading", READ_ACCEPTED))?;
    let bytes = fs::read(path).map_err(|source| ImageError::Io {
        path: path.to_path_buf(),
        operation: "read",
        source,
    })?;
    let img = decode(path, format, &bytes)?;
    Ok((img, bytes))
}

/// Encodes linear light as sRGB with the exact piecewise curve of IEC 61966-2-1:
/// `12.92 * l` for `l <= 0.0031308`, else `1.055 * l^(1/2.4) - 0.055`.
///
/// No clamping: negative inputs follow the linear segment, inputs above 1 the power
/// segment, and NaN stays NaN. Computed in `f64` and rounded once to `f32`.
pub fn srgb_encode(linear: f32) -> f32 {
    srgb_encode_f64(f64::from(linear)) as f32
}

/// Decodes sRGB to linear light, the inverse of [`srgb_encode`]:
/// `e / 12.92` for `e <= 0.04045`, else `((e + 0.055) / 1.055)^2.4`.
///
/// No clamping: negative inputs follow the linear segment, and NaN stays NaN. Computed in
/// `f64` and rounded once to `f32`.
pub fn srgb_decode(encoded: f32) -> f32 {
    srgb_decode_f64(f64::from(encoded)) as f32
}

fn srgb_encode_f64(l: f64) -> f64 {
    if l <= 0.0031308 {
        12.92 * l
    } else {
        1.055 * libm::pow(l, 1.0 / 2.4) - 0.055
    }
}

fn srgb_decode_f64(e: f64) -> f64 {
    if e <= 0.04045 {
        e / 12.92
    } else {
        libm::pow((e + 0.055) / 1.055, 2.4)
    }
}

/// [`crate::os::write_atomically`], its error naming `path`.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), ImageError> {
    crate::os::write_atomically(path, bytes).map_err(|source| ImageError::Io {
        path: path.to_path_buf(),
        operation: "write",
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::os::temp_dir;

    #[test]
    fn srgb_round_trip_within_1e_6() {
        let n = 100_000;
        for i in 0..=n {
            let x = i as f32 / n as f32;
            let enc_dec = srgb_decode(srgb_encode(x));
            let dec_enc = srgb_encode(srgb_decode(x));
            assert!(
                (enc_dec - x).abs() <= 1e-6,
                "decode(encode({x})) = {enc_dec}"
            );
            assert!(
                (dec_enc - x).abs() <= 1e-6,
                "encode(decode({x})) = {dec_enc}"
            );
        }
    }

    #[test]
    fn srgb_known_values() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert_eq!(srgb_encode(1.0), 1.0);
        assert_eq!(srgb_decode(0.0), 0.0);
        assert_eq!(srgb_decode(1.0), 1.0);
        // Linear segment.
        assert!((srgb_encode(0.001) - 0.01292).abs() < 1e-9);
        assert!((srgb_decode(0.04) - 0.04 / 12.92).abs() < 1e-9);
        assert!((srgb_decode_f64(10.0 / 255.0) - 10.0 / 255.0 / 12.92).abs() < 1e-12);
        // The two pieces meet.
        let (below, above) = (srgb_decode_f64(0.04045), srgb_decode_f64(0.040_450_001));
        assert!((below - above).abs() < 1e-6);
        // Power segment: 1.055 * 0.5^(1/2.4) - 0.055 = 0.735356...
        assert!((srgb_encode(0.5) - 0.735_356_6).abs() < 1e-6);
        // sRGB 0.5 is about 21.4% linear.
        assert!((srgb_decode(0.5) - 0.214_041_1).abs() < 1e-6);
        assert!(srgb_encode(f32::NAN).is_nan());
        assert!(srgb_decode(f32::NAN).is_nan());
        // Monotonic over [0, 1].
        let mut prev = -1.0;
        for i in 0..=10_000 {
            let e = srgb_encode(i as f32 / 10_000.0);
            assert!(e > prev);
            prev = e;
        }
    }

    #[test]
    fn extension_is_case_insensitive() {
        assert_eq!(format_of(Path::new("a.EXR")), Some(Format::Exr));
        assert_eq!(format_of(Path::new("a.Png")), Some(Format::Png));
        assert_eq!(format_of(Path::new("a.JPEG")), Some(Format::Jpeg));
        assert_eq!(format_of(Path::new("a.jpg")), Some(Format::Jpeg));
        assert_eq!(format_of(Path::new("a.tiff")), None);
        assert_eq!(format_of(Path::new("exr")), None);
    }

    #[test]
    fn unknown_extension_names_it_and_the_accepted_ones() {
        let img = RgbImage::new(1, 1);
        let err = write_image(Path::new("out.tiff"), &img).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, ImageError::UnsupportedExtension { .. }));
        assert!(msg.contains("out.tiff") && msg.contains(".tiff"), "{msg}");
        assert!(msg.contains(".exr") && msg.contains(".png"), "{msg}");

        let err = write_image(Path::new("no_extension"), &img).unwrap_err();
        assert!(err.to_string().contains("(none)"), "{err}");

        // JPEG can be read but not written.
        let err = write_image(Path::new("x.jpg"), &img).unwrap_err();
        assert!(
            matches!(err, ImageError::UnsupportedExtension { .. }),
            "{err}"
        );

        let err = read_image(Path::new("in.bmp")).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("in.bmp") && msg.contains(".jpg"), "{msg}");
    }

    #[test]
    fn a_failed_write_names_the_file() {
        let path = Path::new("/nonexistent-distray-folder/taken.png");
        let err = write_image(path, &RgbImage::new(1, 1)).unwrap_err();
        assert!(err.to_string().contains("taken.png"), "{err}");
    }

    /// Writes `img` as EXR and as PNG into a fresh folder: each write must fail, naming its
    /// file and leaving no file behind. Returns the errors.
    fn refused_writes(tag: &str, img: &RgbImage) -> Vec<ImageError> {
        let dir = temp_dir(tag);
        let errors = ["x.exr", "x.png"].map(|name| {
            let path = dir.join(name);
            let err = write_image(&path, img).unwrap_err();
            assert!(err.to_string().contains(name), "{err}");
            assert!(!path.exists());
            err
        });
        fs::remove_dir_all(&dir).unwrap();
        errors.into()
    }

    #[test]
    fn pixel_count_is_checked() {
        let img = RgbImage {
            width: 2,
            height: 2,
            pixels: vec![[0.0; 3]; 3],
        };
        for err in refused_writes("count", &img) {
            assert!(matches!(err, ImageError::PixelCount { .. }), "{err}");
        }
    }

    #[test]
    fn zero_sized_images_are_refused_with_the_path() {
        for (w, h) in [(0, 0), (0, 3), (3, 0)] {
            for err in refused_writes("empty", &RgbImage::new(w, h)) {
                assert!(matches!(err, ImageError::Dimensions { .. }), "{err}");
            }
        }
    }

    #[test]
    fn from_fn_is_row_major() {
        let img = RgbImage::from_fn(3, 2, |x, y| [x as f32, y as f32, 0.0]);
        assert_eq!(img.pixels.len(), 6);
        assert_eq!(img.pixels[4], [1.0, 1.0, 0.0]);
        assert_eq!(img.get(2, 1), [2.0, 1.0, 0.0]);
    }

    #[test]
    fn errors_are_send_sync_static() {
        fn check<T: Send + Sync + 'static + std::error::Error>() {}
        check::<ImageError>();
    }
}
