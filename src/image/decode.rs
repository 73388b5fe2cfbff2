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
use crate::os::alloc::{self, OutOfMemory};

/// How the numbers stored in an image file map to linear values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ColorSpace {
    /// Colour images (renders, albedo, emission): samples are sRGB-encoded and decoded with the
    /// exact piecewise sRGB curve.
    Srgb,
    /// Data images (normal and height maps): samples are linear and only normalised to
    /// `[0, 1]` (divided by 255, or 65535 for 16-bit images).
    Linear,
    /// Coverage: the alpha channel, normalised as [`ColorSpace::Linear`] and copied to the
    /// three channels (1 for an image without alpha). For alpha-masked and blended surfaces.
    Alpha,
}

impl fmt::Display for ColorSpace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ColorSpace::Srgb => "sRGB",
            ColorSpace::Linear => "linear",
            ColorSpace::Alpha => "alpha",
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
    /// The decoded samples or the texels do not fit in memory.
    OutOfMemory(OutOfMemory),
}

/// Why decoding failed once the header was read.
enum Failure {
    Decode(::image::ImageError),
    OutOfMemory(OutOfMemory),
}

impl From<Failure> for ReadError {
    fn from(f: Failure) -> Self {
        match f {
            Failure::Decode(e) => ReadError::Decode(e),
            Failure::OutOfMemory(e) => ReadError::OutOfMemory(e),
        }
    }
}

/// Decodes the PNG or JPEG file `path` (recognised by content, else by extension) to linear
/// RGB in `space`. The size is checked from the header, before any pixel is allocated: a zero
/// side or one over `max_side` is refused, and the buffers are allocated fallibly.
pub(crate) fn read_file(
    path: &Path,
    space: ColorSpace,
    max_side: u32,
) -> Result<RgbImage, ReadError> {
    let (file, _) = crate::os::files::open(path).map_err(ReadError::Io)?;
    let mut reader = ::image::ImageReader::new(file);
    if let Ok(format) = ::image::ImageFormat::from_path(path) {
        reader.set_format(format);
    }
    let reader = reader.with_guessed_format().map_err(ReadError::Io)?;
    read_from(reader, space, max_side)
}

/// [`read_file`] for PNG or JPEG bytes in memory (an image inside a glTF file).
pub(crate) fn read_bytes(
    bytes: &[u8],
    space: ColorSpace,
    max_side: u32,
) -> Result<RgbImage, ReadError> {
    let reader = ::image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(ReadError::Io)?;
    read_from(reader, space, max_side)
}

/// The rest of [`read_file`] and [`read_bytes`], once the format is known.
fn read_from<R: std::io::BufRead + std::io::Seek>(
    mut reader: ::image::ImageReader<R>,
    space: ColorSpace,
    max_side: u32,
) -> Result<RgbImage, ReadError> {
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
    Ok(to_linear_rgb(decoder, space)?)
}

/// Decodes PNG or JPEG bytes (sRGB) to linear RGB; `path` and `name` only label errors.
pub(crate) fn decode(
    path: &Path,
    bytes: &[u8],
    format: ::image::ImageFormat,
    name: &'static str,
) -> Result<RgbImage, ImageError> {
    let codec = |source| ImageError::Codec {
        path: path.to_path_buf(),
        format: name,
        operation: "decoding",
        source,
    };
    let mut reader = ::image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    reader.no_limits();
    let decoder = reader.into_decoder().map_err(codec)?;
    to_linear_rgb(decoder, ColorSpace::Srgb).map_err(|f| match f {
        Failure::Decode(e) => codec(e),
        Failure::OutOfMemory(source) => ImageError::OutOfMemory {
            path: path.to_path_buf(),
            source,
        },
    })
}

/// Decodes the image behind `decoder` into a buffer of its own and converts it to linear RGB,
/// dropping alpha. Both the decoded samples and the texels are allocated fallibly.
fn to_linear_rgb(
    decoder: impl ::image::ImageDecoder,
    space: ColorSpace,
) -> Result<RgbImage, Failure> {
    let (width, height) = decoder.dimensions();
    let color = decoder.color_type();
    let oom = Failure::OutOfMemory;
    let samples = || format!("the decoded samples of a {width}×{height} image");
    let total = usize::try_from(decoder.total_bytes()).map_err(|_| {
        oom(OutOfMemory {
            what: samples(),
            bytes: decoder.total_bytes(),
        })
    })?;
    let mut raw = alloc::try_filled(total, 0u8, samples).map_err(oom)?;
    decoder.read_image(&mut raw).map_err(Failure::Decode)?;
    let n = width as usize * height as usize;
    let mut pixels = alloc::try_with_capacity(n, || {
        format!("the linear RGB texels of a {width}×{height} image")
    })
    .map_err(oom)?;
    let channels = usize::from(color.channel_count());
    // Samples are in native byte order: 1 byte (8-bit), 2 (16-bit) or 4 (float, which the
    // PNG and JPEG decoders do not produce; taken as normalised).
    match usize::from(color.bytes_per_pixel()) / channels {
        1 => {
            let table = table(255, space);
            expand(
                &raw,
                channels,
                1,
                |b| table[usize::from(b[0])],
                space,
                &mut pixels,
            );
        }
        2 => {
            let table = table(65535, space);
            let value = |b: &[u8]| table[usize::from(u16::from_ne_bytes([b[0], b[1]]))];
            expand(&raw, channels, 2, value, space, &mut pixels);
        }
        _ => {
            let value = |b: &[u8]| {
                let c = f32::from_ne_bytes([b[0], b[1], b[2], b[3]]);
                match space {
                    ColorSpace::Srgb => srgb_decode_f64(f64::from(c.max(0.0))) as f32,
                    ColorSpace::Linear | ColorSpace::Alpha => c,
                }
            };
            expand(&raw, channels, 4, value, space, &mut pixels);
        }
    }
    debug_assert_eq!(pixels.len(), n);
    Ok(RgbImage {
        width,
        height,
        pixels,
    })
}

/// Linear value of every sample value `0..=max`.
fn table(max: u16, space: ColorSpace) -> Vec<f32> {
    (0..=max)
        .map(|c| {
            let c = f64::from(c) / f64::from(max);
            match space {
                ColorSpace::Srgb => srgb_decode_f64(c) as f32,
                ColorSpace::Linear | ColorSpace::Alpha => c as f32,
            }
        })
        .collect()
}

/// Appends to `out` the linear RGB of interleaved samples of `size` bytes with `channels` per
/// pixel (1 or 2: gray and alpha; 3 or 4: RGB and alpha), each sample mapped by `value`; for
/// [`ColorSpace::Alpha`], the alpha sample (1 without one) in all three channels.
fn expand(
    raw: &[u8],
    channels: usize,
    size: usize,
    value: impl Fn(&[u8]) -> f32,
    space: ColorSpace,
    out: &mut Vec<[f32; 3]>,
) {
    let has_alpha = channels == 2 || channels == 4;
    out.extend(raw.chunks_exact(channels * size).map(|p| {
        let c = |i: usize| value(&p[i * size..(i + 1) * size]);
        if space == ColorSpace::Alpha {
            [if has_alpha { c(channels - 1) } else { 1.0 }; 3]
        } else if channels < 3 {
            [c(0); 3]
        } else {
            [c(0), c(1), c(2)]
        }
    }));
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
    fn the_alpha_space_reads_the_alpha_channel_and_one_without_it() {
        let mut bytes = Vec::new();
        let buf = ::image::ImageBuffer::<::image::Rgba<u8>, _>::from_raw(
            2,
            1,
            vec![255, 0, 0, 51, 0, 0, 0, 255],
        )
        .unwrap();
        ::image::DynamicImage::ImageRgba8(buf)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                ::image::ImageFormat::Png,
            )
            .unwrap();
        let alpha = read_bytes(&bytes, ColorSpace::Alpha, 16).unwrap();
        assert_eq!(alpha.pixels, vec![[0.2; 3], [1.0; 3]]);
        let rgb = read_bytes(&bytes, ColorSpace::Linear, 16).unwrap();
        assert_eq!(rgb.pixels, vec![[1.0, 0.0, 0.0], [0.0; 3]]);
        // Without an alpha channel every texel is opaque.
        let mut bytes = Vec::new();
        ::image::DynamicImage::ImageRgb8(
            ::image::ImageBuffer::from_raw(1, 1, vec![10u8, 20, 30]).unwrap(),
        )
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            ::image::ImageFormat::Png,
        )
        .unwrap();
        assert_eq!(
            read_bytes(&bytes, ColorSpace::Alpha, 16).unwrap().pixels,
            vec![[1.0; 3]]
        );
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
