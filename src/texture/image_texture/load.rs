//! Loading an [`ImageTexture`] from a file, and [`TextureError`], which names the file.
use super::{ColorSpace, ImageTexture, MAX_SIDE};
use crate::image::{ReadError, read_bytes, read_file};
use std::path::{Path, PathBuf};

impl ImageTexture {
    /// Decodes the image at `path` (PNG or JPEG, recognised by content, else by extension).
    ///
    /// Alpha is dropped and grayscale is replicated to the three channels. With
    /// [`ColorSpace::Srgb`] each sample is decoded with the exact sRGB curve; with
    /// [`ColorSpace::Linear`] it is divided by 255 (8-bit) or 65535 (16-bit).
    ///
    /// # Errors
    /// A [`TextureError`] naming `path` if the file cannot be read ([`TextureError::Io`]), is
    /// not a supported or valid image, or is truncated ([`TextureError::Decode`]), has a zero
    /// side ([`TextureError::Empty`]) or a side over [`MAX_SIDE`] ([`TextureError::TooLarge`]).
    pub fn load(path: &Path, space: ColorSpace) -> Result<ImageTexture, TextureError> {
        load_named(path, path, space)
    }
}

/// Loads `open` (the file actually read), naming `name` (the path as the user wrote it) in
/// errors.
pub(super) fn load_named(
    open: &Path,
    name: &Path,
    space: ColorSpace,
) -> Result<ImageTexture, TextureError> {
    texture_of(name, read_file(open, space, MAX_SIDE))
}

/// Decodes the PNG or JPEG `bytes` (an image inside a glTF file), naming `name` in errors.
pub(super) fn load_bytes(
    name: &Path,
    bytes: &[u8],
    space: ColorSpace,
) -> Result<ImageTexture, TextureError> {
    texture_of(name, read_bytes(bytes, space, MAX_SIDE))
}

/// The texture of a decode, or its error naming `name`.
fn texture_of(
    name: &Path,
    decoded: Result<crate::image::RgbImage, ReadError>,
) -> Result<ImageTexture, TextureError> {
    let path = name.to_path_buf();
    let image = decoded.map_err(|e| match e {
        ReadError::Io(source) => TextureError::Io { path, source },
        ReadError::Decode(source) => TextureError::Decode { path, source },
        ReadError::Empty { width, height } => TextureError::Empty {
            path,
            width,
            height,
        },
        ReadError::TooLarge { width, height } => TextureError::TooLarge {
            path,
            width,
            height,
        },
        ReadError::OutOfMemory(source) => TextureError::OutOfMemory { path, source },
    })?;
    Ok(ImageTexture {
        width: image.width,
        height: image.height,
        texels: image.pixels,
    })
}

/// Why a texture could not be loaded. The `Display` form always starts with the file path.
#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    /// The file could not be found, opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file, as given.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not an image in a supported format (PNG, JPEG), or it is corrupt or
    /// truncated.
    #[error("{}: cannot decode image: {source}", path.display())]
    Decode {
        /// The file, as given.
        path: PathBuf,
        /// The decoder's error.
        source: ::image::ImageError,
    },
    /// A side of the image is larger than [`MAX_SIDE`].
    #[error(
        "{}: image is {width}×{height}, larger than the {MAX_SIDE}×{MAX_SIDE} limit",
        path.display()
    )]
    TooLarge {
        /// The file, as given.
        path: PathBuf,
        /// Width in the file's header.
        width: u32,
        /// Height in the file's header.
        height: u32,
    },
    /// The image has a zero width or height.
    #[error("{}: image is {width}×{height}, it has no texels", path.display())]
    Empty {
        /// The file, as given.
        path: PathBuf,
        /// Width in the file's header.
        width: u32,
        /// Height in the file's header.
        height: u32,
    },
    /// The decoded image does not fit in memory: the message says what needed how much.
    #[error("{}: {source}", path.display())]
    OutOfMemory {
        /// The file, as given.
        path: PathBuf,
        /// The allocation that failed.
        source: crate::os::OutOfMemory,
    },
}

impl TextureError {
    /// The file the error is about, as given by the caller.
    pub fn path(&self) -> &Path {
        match self {
            TextureError::Io { path, .. }
            | TextureError::Decode { path, .. }
            | TextureError::TooLarge { path, .. }
            | TextureError::Empty { path, .. }
            | TextureError::OutOfMemory { path, .. } => path,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::TextureCache;
    use super::super::Wrap;
    use super::super::test_files::{TempDir, png, write_quad};
    use super::*;
    use crate::image::srgb_decode;
    use ::image::{ImageBuffer, Luma, LumaA, Rgb, Rgba};
    use glam::Vec2;

    #[test]
    fn srgb_and_linear_decoding() {
        let dir = TempDir::new("srgb");
        let path = dir.join("gray128.png");
        ::image::RgbImage::from_pixel(1, 1, Rgb([128, 0, 255]))
            .save(&path)
            .unwrap();
        let srgb = ImageTexture::load(&path, ColorSpace::Srgb).unwrap();
        let [r, g, b] = srgb.texels()[0];
        assert!((r - 0.215_861).abs() < 1e-5, "{r}");
        assert_eq!((g, b), (0.0, 1.0));
        let linear = ImageTexture::load(&path, ColorSpace::Linear).unwrap();
        assert_eq!(linear.texels()[0], [128.0 / 255.0, 0.0, 1.0]);
    }

    #[test]
    fn jpeg_loads() {
        let dir = TempDir::new("jpeg");
        let path = dir.join("flat.jpg");
        ::image::RgbImage::from_pixel(16, 8, Rgb([128, 128, 128]))
            .save(&path)
            .unwrap();
        let t = ImageTexture::load(&path, ColorSpace::Srgb).unwrap();
        assert_eq!((t.width(), t.height()), (16, 8));
        for texel in t.texels() {
            for c in texel {
                assert!((c - 0.2158).abs() < 0.01, "{c}");
            }
        }
        // Content, not the extension, picks the decoder: a PNG named .jpg loads.
        let disguised = dir.join("really png.jpg");
        write_quad(&disguised);
        assert_eq!(
            ImageTexture::load(&disguised, ColorSpace::Linear)
                .unwrap()
                .width(),
            2
        );
    }

    #[test]
    fn sixteen_bit_gray_and_alpha_files_load() {
        let dir = TempDir::new("formats");
        let rgb16 = dir.join("rgb16.png");
        ImageBuffer::<Rgb<u16>, _>::from_pixel(3, 2, Rgb([65535, 32768, 0]))
            .save(&rgb16)
            .unwrap();
        let t = ImageTexture::load(&rgb16, ColorSpace::Linear).unwrap();
        assert_eq!((t.width(), t.height()), (3, 2));
        assert_eq!(t.texels()[5], [1.0, 32768.0 / 65535.0, 0.0]);
        let t = ImageTexture::load(&rgb16, ColorSpace::Srgb).unwrap();
        assert!((t.texels()[0][1] - srgb_decode(32768.0 / 65535.0)).abs() < 1e-7);

        let rgba16 = dir.join("rgba16.png");
        ImageBuffer::<Rgba<u16>, _>::from_pixel(1, 1, Rgba([0, 65535, 0, 1]))
            .save(&rgba16)
            .unwrap();
        let t = ImageTexture::load(&rgba16, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[0.0, 1.0, 0.0]]);

        let gray = dir.join("gray.png");
        ::image::GrayImage::from_pixel(2, 1, Luma([51]))
            .save(&gray)
            .unwrap();
        let t = ImageTexture::load(&gray, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[0.2; 3], [0.2; 3]]);
        assert!((t.sample_scalar(Vec2::new(0.3, 0.3), Wrap::Repeat) - 0.2).abs() < 1e-6);

        let gray16 = dir.join("gray16.png");
        ImageBuffer::<Luma<u16>, _>::from_pixel(1, 1, Luma([65535]))
            .save(&gray16)
            .unwrap();
        let t = ImageTexture::load(&gray16, ColorSpace::Srgb).unwrap();
        assert_eq!(t.texels(), &[[1.0; 3]]);

        let gray_alpha = dir.join("gray_alpha.png");
        ImageBuffer::<LumaA<u8>, _>::from_pixel(1, 1, LumaA([255, 0]))
            .save(&gray_alpha)
            .unwrap();
        let t = ImageTexture::load(&gray_alpha, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[1.0; 3]]);

        let rgba = dir.join("rgba.png");
        ::image::RgbaImage::from_pixel(1, 2, Rgba([255, 0, 51, 0]))
            .save(&rgba)
            .unwrap();
        let t = ImageTexture::load(&rgba, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[1.0, 0.0, 0.2], [1.0, 0.0, 0.2]]);
    }

    #[test]
    fn palette_pngs_load() {
        let dir = TempDir::new("palette");
        let palette = [255, 0, 0, 0, 0, 255];
        // 8-bit indices: one row, filter byte 0, pixels 1 0.
        let path = dir.join("palette8.png");
        std::fs::write(&path, png(2, 1, 8, 3, &palette, &[0, 1, 0])).unwrap();
        let t = ImageTexture::load(&path, ColorSpace::Srgb).unwrap();
        assert_eq!(t.texels(), &[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]);
        // 1-bit indices: 0b0100_0000 is pixels 0 1.
        let path = dir.join("palette1.png");
        std::fs::write(&path, png(2, 1, 1, 3, &palette, &[0, 0b0100_0000])).unwrap();
        let t = ImageTexture::load(&path, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        // 2-bit grayscale is expanded to 8 bits: 0b11 is white.
        let path = dir.join("gray2.png");
        std::fs::write(&path, png(1, 1, 2, 0, &[], &[0, 0b1100_0000])).unwrap();
        let t = ImageTexture::load(&path, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[1.0; 3]]);
    }

    #[test]
    fn a_path_with_a_space_loads() {
        let dir = TempDir::new("space");
        let path = dir.join("fuze uv.png");
        write_quad(&path);
        let t = ImageTexture::load(&path, ColorSpace::Srgb).unwrap();
        assert_eq!((t.width(), t.height()), (2, 2));
        let mut cache = TextureCache::new();
        assert_eq!(cache.get(&path, ColorSpace::Srgb).unwrap().width(), 2);
    }

    /// `load` and `TextureCache::get` fail on `path` with an error whose message starts
    /// with the path; returns the error.
    fn expect_error(path: &Path) -> TextureError {
        let err = ImageTexture::load(path, ColorSpace::Srgb).unwrap_err();
        let message = err.to_string();
        assert!(
            message.starts_with(&format!("{}: ", path.display())),
            "{message}"
        );
        assert_eq!(err.path(), path);
        let cached = TextureCache::new()
            .get(path, ColorSpace::Linear)
            .unwrap_err();
        assert_eq!(cached.path(), path);
        assert_eq!(
            std::mem::discriminant(&cached),
            std::mem::discriminant(&err)
        );
        err
    }

    #[test]
    fn bad_files_give_errors_naming_the_file() {
        let dir = TempDir::new("bad");
        let missing = dir.join("no such file.png");
        assert!(matches!(expect_error(&missing), TextureError::Io { .. }));

        let text = dir.join("notes.png");
        std::fs::write(&text, "this is not an image\n").unwrap();
        assert!(matches!(expect_error(&text), TextureError::Decode { .. }));

        let empty_file = dir.join("empty.jpg");
        std::fs::write(&empty_file, b"").unwrap();
        assert!(matches!(
            expect_error(&empty_file),
            TextureError::Decode { .. }
        ));

        let unknown = dir.join("texture.xyz");
        std::fs::write(&unknown, "?").unwrap();
        assert!(matches!(
            expect_error(&unknown),
            TextureError::Decode { .. }
        ));

        let folder = dir.join("folder.png");
        std::fs::create_dir(&folder).unwrap();
        expect_error(&folder);

        let good = dir.join("good.png");
        ::image::RgbImage::from_fn(64, 64, |x, y| Rgb([x as u8, y as u8, 7]))
            .save(&good)
            .unwrap();
        let bytes = std::fs::read(&good).unwrap();
        for cut in [8, 20, 33, bytes.len() / 2, bytes.len() - 13] {
            let truncated = dir.join(format!("truncated {cut}.png"));
            std::fs::write(&truncated, &bytes[..cut]).unwrap();
            assert!(matches!(
                expect_error(&truncated),
                TextureError::Decode { .. }
            ));
        }

        let jpeg = dir.join("good.jpg");
        ::image::RgbImage::from_fn(64, 64, |x, y| Rgb([x as u8, y as u8, 7]))
            .save(&jpeg)
            .unwrap();
        let bytes = std::fs::read(&jpeg).unwrap();
        for cut in [2, 100] {
            let truncated = dir.join(format!("truncated {cut}.jpg"));
            std::fs::write(&truncated, &bytes[..cut]).unwrap();
            expect_error(&truncated);
        }

        // Zero-sized headers: the PNG decoder itself refuses them.
        for (w, h) in [(0, 1), (1, 0), (0, 0)] {
            let zero = dir.join(format!("zero {w}x{h}.png"));
            std::fs::write(&zero, png(w, h, 8, 2, &[], &[0])).unwrap();
            expect_error(&zero);
        }

        // Huge headers are refused before any pixel is allocated.
        for (w, h) in [(MAX_SIDE + 1, 1), (1, MAX_SIDE + 1), (1 << 30, 1 << 30)] {
            let huge = dir.join(format!("huge {w}x{h}.png"));
            std::fs::write(&huge, png(w, h, 8, 2, &[], &[0, 1, 2, 3])).unwrap();
            let err = expect_error(&huge);
            assert!(
                matches!(err, TextureError::TooLarge { width, height, .. } if (width, height) == (w, h)),
                "{err}"
            );
        }
        // The limit itself is accepted (the header is read; decoding the short data fails).
        let edge = dir.join("edge.png");
        std::fs::write(&edge, png(MAX_SIDE, 1, 8, 0, &[], &[0, 1])).unwrap();
        assert!(matches!(expect_error(&edge), TextureError::Decode { .. }));
    }

    #[test]
    fn error_messages_read_well() {
        let path = Path::new("textures/wood grain.png");
        let err = TextureError::Empty {
            path: path.to_path_buf(),
            width: 0,
            height: 16,
        };
        assert_eq!(
            err.to_string(),
            "textures/wood grain.png: image is 0×16, it has no texels"
        );
        let err = TextureError::TooLarge {
            path: path.to_path_buf(),
            width: 20000,
            height: 10,
        };
        assert_eq!(
            err.to_string(),
            "textures/wood grain.png: image is 20000×10, larger than the 16384×16384 limit"
        );
    }
}
