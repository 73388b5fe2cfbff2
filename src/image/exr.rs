//! OpenEXR encoding and decoding.
//!
//! Written files hold one layer (no layer name) with the channels R, G and B as 32-bit
//! floats, scan lines in increasing order, ZIP compression in blocks of 16 lines. ZIP is
//! lossless, so every `f32` bit pattern (denormals, -0, infinities, NaN payloads, values
//! beyond the half range) comes back unchanged. The output is deterministic: the header
//! holds no timestamps or other varying attributes, compression runs on one thread with
//! a fixed level in pure Rust (`miniz_oxide`), so the same
//! image gives the same bytes on every run and machine for a given `Cargo.lock`.

use std::io::Cursor;
use std::path::Path;

use ::exr::prelude::{
    Blocks, Compression, Encoding, Image, Layer, LayerAttributes, LineOrder, ReadChannels,
    ReadLayers, SpecificChannels, Vec2, WritableImage,
};

use super::{ImageError, RgbImage};

/// The encoding every written file uses.
const ENCODING: Encoding = Encoding {
    compression: Compression::ZIP16,
    blocks: Blocks::ScanLines,
    line_order: LineOrder::Increasing,
};

/// Encodes `img` as EXR bytes; `path` only labels errors.
pub(crate) fn encode(path: &Path, img: &RgbImage) -> Result<Vec<u8>, ImageError> {
    img.check_pixel_count(Some(path))?;
    if img.width == 0 || img.height == 0 {
        return Err(ImageError::Dimensions {
            path: path.to_path_buf(),
            width: img.width.into(),
            height: img.height.into(),
            reason: "EXR images need at least one pixel",
        });
    }
    let width = img.width as usize;
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let [r, g, b] = img.pixels[y * width + x];
        (r, g, b)
    });
    let layer = Layer::new(
        (width, img.height as usize),
        LayerAttributes::default(),
        ENCODING,
        channels,
    );
    let image = Image::from_layer(layer);

    let mut out = Cursor::new(Vec::new());
    image
        .write()
        .non_parallel()
        .to_buffered(&mut out)
        .map_err(|source| ImageError::Exr {
            path: path.to_path_buf(),
            operation: "encoding",
            source,
        })?;
    Ok(out.into_inner())
}

/// Decodes EXR bytes: the first layer with channels R, G and B, as `f32`.
pub(crate) fn decode(path: &Path, bytes: &[u8]) -> Result<RgbImage, ImageError> {
    let exr_err = |source| ImageError::Exr {
        path: path.to_path_buf(),
        operation: "decoding",
        source,
    };

    // Look at the channel names first, so that a file without R, G, B gets a clear error.
    let meta =
        ::exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false).map_err(exr_err)?;
    let has_rgb = meta.headers.iter().any(|header| {
        ["R", "G", "B"].iter().all(|wanted| {
            header
                .channels
                .list
                .iter()
                .any(|c| c.name.to_string() == *wanted)
        })
    });
    if !has_rgb {
        let found = meta
            .headers
            .iter()
            .flat_map(|h| h.channels.list.iter().map(|c| c.name.to_string()))
            .collect();
        return Err(ImageError::MissingChannels {
            path: path.to_path_buf(),
            found,
        });
    }

    let image = ::exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |resolution: Vec2<usize>, _channels: &_| {
                (
                    resolution.width(),
                    vec![[0.0f32; 3]; resolution.width() * resolution.height()],
                )
            },
            |(width, pixels): &mut (usize, Vec<[f32; 3]>),
             Vec2(x, y): Vec2<usize>,
             (r, g, b): (f32, f32, f32)| {
                pixels[y * *width + x] = [r, g, b];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_buffered(Cursor::new(bytes))
        .map_err(exr_err)?;

    let layer = image.layer_data;
    let size = layer.size;
    let (width, height) = match (u32::try_from(size.width()), u32::try_from(size.height())) {
        (Ok(w), Ok(h)) => (w, h),
        _ => {
            return Err(ImageError::Dimensions {
                path: path.to_path_buf(),
                width: size.width() as u64,
                height: size.height() as u64,
                reason: "width and height must fit in 32 bits",
            });
        }
    };
    let (_, pixels) = layer.channel_data.pixels;
    Ok(RgbImage {
        width,
        height,
        pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tricky_values() -> Vec<f32> {
        vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1e-30,
            -1e-30,
            1e-40, // subnormal
            f32::from_bits(1),
            f32::MIN_POSITIVE,
            65504.0,
            65504.5, // above the half range: must not go through f16
            -65504.5,
            3.4e38,
            -3.4e38,
            f32::MAX,
            f32::MIN,
            1.0 + f32::EPSILON,
            0.1,
            std::f32::consts::PI,
            -123_456.79,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::from_bits(0x7fc0_1234), // NaN with a payload
            f32::from_bits(0xffc0_0001), // negative NaN
        ]
    }

    /// An image using every tricky value in every channel position.
    pub(super) fn tricky_image() -> RgbImage {
        let v = tricky_values();
        let n = v.len();
        RgbImage::from_fn(7, 5, |x, y| {
            let i = (y * 7 + x) as usize;
            [v[i % n], v[(i * 3 + 1) % n], v[(i * 5 + 2) % n]]
        })
    }

    fn bits(img: &RgbImage) -> Vec<[u32; 3]> {
        img.pixels
            .iter()
            .map(|p| [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()])
            .collect()
    }

    #[test]
    fn round_trip_is_bit_exact_in_memory() {
        let img = tricky_image();
        let bytes = encode(Path::new("mem.exr"), &img).unwrap();
        let back = decode(Path::new("mem.exr"), &bytes).unwrap();
        assert_eq!((back.width, back.height), (img.width, img.height));
        assert_eq!(bits(&back), bits(&img));
    }

    #[test]
    fn encoding_is_deterministic() {
        let img = tricky_image();
        let a = encode(Path::new("a.exr"), &img).unwrap();
        let b = encode(Path::new("b.exr"), &img.clone()).unwrap();
        assert_eq!(a, b);
        // A single bit of difference changes the output.
        let mut other = img.clone();
        other.pixels[3][1] = f32::from_bits(other.pixels[3][1].to_bits() ^ 1);
        assert_ne!(encode(Path::new("c.exr"), &other).unwrap(), a);
    }

    #[test]
    fn header_says_zip_rgb_f32_one_layer() {
        let img = tricky_image();
        let bytes = encode(Path::new("h.exr"), &img).unwrap();
        let meta = ::exr::meta::MetaData::read_from_buffered(Cursor::new(&bytes), true).unwrap();
        assert_eq!(meta.headers.len(), 1);
        let header = &meta.headers[0];
        assert_eq!(header.compression, Compression::ZIP16);
        let names: Vec<String> = header
            .channels
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        // EXR stores channels sorted by name.
        assert_eq!(names, ["B", "G", "R"]);
        for c in &header.channels.list {
            assert_eq!(c.sample_type, ::exr::meta::attribute::SampleType::F32);
        }
        assert_eq!(header.layer_size, Vec2(7, 5));
    }

    #[test]
    fn large_image_spanning_many_blocks_round_trips() {
        // 61 rows = several 16-line ZIP blocks plus a partial one.
        let img = RgbImage::from_fn(37, 61, |x, y| {
            let t = (x * 61 + y) as f32;
            [t.sin() * 1e3, (t * 0.37).cos(), -t / 7.0]
        });
        let bytes = encode(Path::new("big.exr"), &img).unwrap();
        let back = decode(Path::new("big.exr"), &bytes).unwrap();
        assert_eq!(bits(&back), bits(&img));
    }

    #[test]
    fn reads_half_rgba_files() {
        use ::exr::prelude::f16;
        // RGBA, half floats, another compression: as written by other tools.
        let (w, h) = (5usize, 3usize);
        let value = |x: usize, y: usize| (x as f32 * 0.25, y as f32 - 1.0, 1000.0 + x as f32, 0.5);
        let channels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
            let (r, g, b, a) = value(x, y);
            (
                f16::from_f32(r),
                f16::from_f32(g),
                f16::from_f32(b),
                f16::from_f32(a),
            )
        });
        let image = Image::from_encoded_channels((w, h), Encoding::FAST_LOSSLESS, channels);
        let mut out = Cursor::new(Vec::new());
        image.write().non_parallel().to_buffered(&mut out).unwrap();

        let back = decode(Path::new("half.exr"), out.get_ref()).unwrap();
        assert_eq!((back.width, back.height), (5, 3));
        for y in 0..h {
            for x in 0..w {
                let (r, g, b, _) = value(x, y);
                // All these values are exact in half precision.
                assert_eq!(back.get(x as u32, y as u32), [r, g, b], "pixel ({x}, {y})");
            }
        }
    }

    #[test]
    fn missing_rgb_channels_is_an_error_listing_channels() {
        use ::exr::prelude::{AnyChannel, AnyChannels, FlatSamples, SmallVec};
        let (w, h) = (2usize, 2usize);
        let y_channel = AnyChannel::new("Y", FlatSamples::F32(vec![0.5; w * h]));
        let r_channel = AnyChannel::new("R", FlatSamples::F32(vec![0.25; w * h]));
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![y_channel, r_channel]));
        let image = Image::from_encoded_channels((w, h), Encoding::UNCOMPRESSED, channels);
        let mut out = Cursor::new(Vec::new());
        image.write().non_parallel().to_buffered(&mut out).unwrap();

        let err = decode(Path::new("gray.exr"), out.get_ref()).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, ImageError::MissingChannels { .. }), "{msg}");
        assert!(msg.contains("gray.exr"), "{msg}");
        assert!(msg.contains("R, Y"), "{msg}");
    }

    #[test]
    fn garbage_is_a_decoding_error_naming_the_path() {
        let err = decode(Path::new("junk.exr"), b"definitely not an exr file").unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, ImageError::Exr { .. }), "{msg}");
        assert!(msg.contains("junk.exr"), "{msg}");
        // A truncated real file is an error too, not a panic.
        let bytes = encode(Path::new("t.exr"), &tricky_image()).unwrap();
        let err = decode(Path::new("trunc.exr"), &bytes[..bytes.len() / 2]).unwrap_err();
        assert!(err.to_string().contains("trunc.exr"), "{err}");
    }
}
