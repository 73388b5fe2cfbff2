//! PNG and JPEG decoding to linear RGB, for images read back ([`super::read_image`]) and for
//! image textures alike.
//!
//! Any 8- or 16-bit grayscale, grayscale-alpha, RGB, RGBA or palette image the `image` crate
//! reads is accepted: grey is replicated to the three channels and alpha is dropped. A sample
//! `c` of an image whose largest sample value is `max` (255 or 65535) becomes
//! `curve(c / max)`, computed in `f64` and rounded once to `f32`, where the curve is the exact
//! sRGB decoding curve ([`ColorSpace::Srgb`], [`super::srgb_decode`]) or the identity
//! ([`ColorSpace::Linear`]). The values come from a table of every sample value, so each
//! file costs one table, not one `powf` per sample. Gamma and ICC chunks and EXIF orientation
//! are ignored: samples are used as stored.
use std::fmt;
use std::path::Path;

use super::{ImageError, RgbImage, srgb_decode_f64};

/// How the numbers stored in an image file map to linear values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ColorSpace {
    /// Colour images (renders, albedo, emission): samples are sRGB-encoded and decoded with the
    /// exact piecewise sRGB curve.
    Srgb,
    /// Data images (normal and height maps): samples are linear and only normalised to
    /// `[0, 1]` (divided by 255, or 65535 for 16-bit images).
    Linear,
}

impl fmt::Display for ColorSpace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ColorSpace::Srgb => "sRGB",
            ColorSpace::Linear => "linear",
        })
    }
}

/// Why [`read_file`] failed; the caller names the file.
#[derive(Debug)]
pub(crate) enum ReadError {
    /// The file could not be found, opened or read.
    Io(std::io::Error),
    /// The file is not a PNG or JPEG, or it is corrupt or truncated.
    Decode(::image::ImageError),
    /// The header gives a zero width or height.
    Empty { width: u32, height: u32 },
    /// The header gives a side larger than the caller's limit.
    TooLarge { width: u32, height: u32 },
}

/// Decodes the PNG or JPEG file `path` (recognised by content, else by extension) to linear
/// RGB in `space`. The size is checked from the header, before any pixel is allocated: a zero
/// side or one over `max_side` is refused.
pub(crate) fn read_file(
    path: &Path,
    space: ColorSpace,
    max_side: u32,
) -> Result<RgbImage, ReadError> {
    let mut reader = ::image::ImageReader::open(path)
        .map_err(ReadError::Io)?
        .with_guessed_format()
        .map_err(ReadError::Io)?;
    // The size is checked below instead; the crate's default allocation limit (512 MiB)
    // would refuse images we accept.
    reader.no_limits();
    let decoder = reader.into_decoder().map_err(ReadError::Decode)?;
    let (width, height) = ::image::ImageDecoder::dimensions(&decoder);
    if width == 0 || height == 0 {
        return Err(ReadError::Empty { width, height });
    }
    if width > max_side || height > max_side {
        return Err(ReadError::TooLarge { width, height });
    }
    let image = ::image::DynamicImage::from_decoder(decoder).map_err(ReadError::Decode)?;
    Ok(to_linear_rgb(image, space))
}

/// Decodes PNG or JPEG bytes (sRGB) to linear RGB; `path` and `name` only label errors.
pub(crate) fn decode(
    path: &Path,
    bytes: &[u8],
    format: ::image::ImageFormat,
    name: &'static str,
) -> Result<RgbImage, ImageError> {
    let decoded = ::image::load_from_memory_with_format(bytes, format).map_err(|source| {
        ImageError::Codec {
            path: path.to_path_buf(),
            format: name,
            operation: "decoding",
            source,
        }
    })?;
    Ok(to_linear_rgb(decoded, ColorSpace::Srgb))
}

/// Converts a decoded image to linear RGB, dropping alpha.
fn to_linear_rgb(image: ::image::DynamicImage, space: ColorSpace) -> RgbImage {
    use ::image::DynamicImage as D;
    let (width, height) = (image.width(), image.height());
    let pixels = match image {
        D::ImageLuma8(b) => expand(b.as_raw(), 1, &table(255, space)),
        D::ImageLumaA8(b) => expand(b.as_raw(), 2, &table(255, space)),
        D::ImageRgb8(b) => expand(b.as_raw(), 3, &table(255, space)),
        D::ImageRgba8(b) => expand(b.as_raw(), 4, &table(255, space)),
        D::ImageLuma16(b) => expand(b.as_raw(), 1, &table(65535, space)),
        D::ImageLumaA16(b) => expand(b.as_raw(), 2, &table(65535, space)),
        D::ImageRgb16(b) => expand(b.as_raw(), 3, &table(65535, space)),
        D::ImageRgba16(b) => expand(b.as_raw(), 4, &table(65535, space)),
        // Float images (not produced by the PNG and JPEG decoders) are taken as normalised.
        other => {
            let curve = |c: f32| match space {
                ColorSpace::Srgb => srgb_decode_f64(f64::from(c.max(0.0))) as f32,
                ColorSpace::Linear => c,
            };
            other
                .to_rgb32f()
                .pixels()
                .map(|p| [curve(p.0[0]), curve(p.0[1]), curve(p.0[2])])
                .collect()
        }
    };
    debug_assert_eq!(pixels.len(), width as usize * height as usize);
    RgbImage {
        width,
        height,
        pixels,
    }
}

/// Linear value of every sample value `0..=max`.
fn table(max: u16, space: ColorSpace) -> Vec<f32> {
    (0..=max)
        .map(|c| {
            let c = f64::from(c) / f64::from(max);
            match space {
                ColorSpace::Srgb => srgb_decode_f64(c) as f32,
                ColorSpace::Linear => c as f32,
            }
        })
        .collect()
}

/// Turns interleaved samples with `channels` per pixel (1 or 2: gray and alpha; 3 or 4: RGB
/// and alpha) into linear RGB through `table`.
fn expand<T: Copy + Into<usize>>(samples: &[T], channels: usize, table: &[f32]) -> Vec<[f32; 3]> {
    let value = |c: T| table[c.into()];
    samples
        .chunks_exact(channels)
        .map(|p| {
            if channels < 3 {
                [value(p[0]); 3]
            } else {
                [value(p[0]), value(p[1]), value(p[2])]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `image` encoded as PNG and decoded again by [`decode`].
    fn png_round_trip(image: ::image::DynamicImage) -> RgbImage {
        let mut bytes = Vec::new();
        image
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                ::image::ImageFormat::Png,
            )
            .unwrap();
        decode(Path::new("t.png"), &bytes, ::image::ImageFormat::Png, "PNG").unwrap()
    }

    #[test]
    fn decodes_16_bit_png_with_full_precision() {
        let data: Vec<u16> = vec![0, 32768, 65535, 1, 2, 3];
        let buf =
            ::image::ImageBuffer::<::image::Rgb<u16>, _>::from_raw(2, 1, data.clone()).unwrap();
        let img = png_round_trip(::image::DynamicImage::ImageRgb16(buf));
        let flat: Vec<f32> = img.pixels.iter().flatten().copied().collect();
        for (got, &raw) in flat.iter().zip(&data) {
            // Exactly rounded: curve(raw / 65535) in f64, rounded once.
            let want = srgb_decode_f64(f64::from(raw) / 65535.0) as f32;
            assert_eq!(*got, want, "sample {raw}");
        }
    }

    #[test]
    fn decodes_grey_and_alpha() {
        // Grey+alpha 8-bit: grey is copied to R, G, B; alpha is dropped.
        let buf =
            ::image::ImageBuffer::<::image::LumaA<u8>, _>::from_raw(2, 1, vec![255, 0, 128, 255])
                .unwrap();
        let img = png_round_trip(::image::DynamicImage::ImageLumaA8(buf));
        // Exactly rounded: the quotient 128/255 is taken in f64, not rounded to f32 first.
        let half = srgb_decode_f64(128.0 / 255.0) as f32;
        assert_eq!(img.pixels, vec![[1.0; 3], [half; 3]]);
    }

    #[test]
    fn garbage_png_names_the_path() {
        let err = decode(
            Path::new("bad.png"),
            b"nope",
            ::image::ImageFormat::Png,
            "PNG",
        )
        .unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("bad.png") && msg.contains("PNG"), "{msg}");
    }
}
